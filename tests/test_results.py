"""Result directories: marker, --out safety, atomic replacement, validated reading."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.paper.oracle import FullModel
from rollerblader_ocp.results import directory as results


def write_result(target, text="first"):
    with results.atomic_directory(target) as tmp:
        (tmp / "solution.json").write_text(text)
    return target


def test_marker_and_permissions_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        target = write_result(tmp_path / "r")
    finally:
        os.umask(old)
    assert (target / results.MARKER).is_file()
    assert stat.S_IMODE(target.stat().st_mode) == 0o750
    assert results.is_result_directory(target)


def test_replacement_is_atomic_and_leaves_no_temporaries(tmp_path):
    target = write_result(tmp_path / "r")
    with pytest.raises(RuntimeError), results.atomic_directory(target) as tmp:
        (tmp / "solution.json").write_text("second")
        raise RuntimeError("writer failed")
    assert (target / "solution.json").read_text() == "first"
    write_result(target, "third")
    assert (target / "solution.json").read_text() == "third"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_stale_temporaries_of_killed_runs_are_removed(tmp_path):
    dead = 2**22 + 12345  # above the default pid_max of 4194304: no such process
    stale = tmp_path / f".tmp-r-{dead}-abcd"
    stale.mkdir()
    (stale / "trajectory.csv").write_text("half")
    alive = tmp_path / f".tmp-r-{os.getpid()}-efgh"  # a concurrent run: left alone
    alive.mkdir()
    other = tmp_path / f".tmp-other-{dead}-ijkl"  # another target's: left alone
    other.mkdir()
    write_result(tmp_path / "r")
    assert not stale.exists() and alive.exists() and other.exists()


@pytest.mark.parametrize("kind", ["foreign_dir", "file", "symlink"])
def test_check_output_refuses_what_the_tool_did_not_write(tmp_path, kind):
    target = tmp_path / "out"
    if kind == "foreign_dir":
        target.mkdir()
        (target / "thesis.tex").write_text("precious")
    elif kind == "file":
        target.write_text("precious")
    else:
        (tmp_path / "elsewhere").mkdir()
        target.symlink_to(tmp_path / "elsewhere")
    with pytest.raises(InputError, match="did not write; refusing"):
        results.check_output(target)
    assert results.check_output(target, force=True) == target


def test_a_result_holding_a_file_of_the_users_is_not_replaced(tmp_path):
    target = write_result(tmp_path / "r")
    (target / "notes.txt").write_text("my observations")
    assert not results.is_result_directory(target)
    with pytest.raises(InputError, match="refusing"):
        results.check_output(target)


def test_check_output_accepts_own_and_legacy_results(tmp_path):
    assert results.check_output(write_result(tmp_path / "mine"))
    legacy = tmp_path / "legacy"
    legacy.mkdir()
    for name in ("solution.json", "trajectory.csv", "motion.png"):
        (legacy / name).write_text("x")
    assert results.is_result_directory(legacy)
    assert results.check_output(tmp_path / "new" / "deeper")  # nothing there yet


@pytest.mark.parametrize("where", ["below_file", "proc"])
def test_check_output_refuses_unwritable_locations(tmp_path, where):
    if where == "below_file":
        (tmp_path / "plain").write_text("x")
        target = tmp_path / "plain" / "out"
    else:
        target = Path("/proc/rollerblader-test/out")
    with pytest.raises(InputError, match="not a directory|cannot write|system directory"):
        results.check_output(target)


@pytest.mark.parametrize("target", ["/dev/null", "/dev/rollerblader-test", "/sys/x", "/",
                                    ".", "sub/..", "a\0b"])
def test_check_output_refuses_system_paths_even_forced(target):
    # --out /dev/null --force once replaced the device by a result directory
    with pytest.raises(InputError, match="system directory|current or parent|device"):
        results.check_output(Path(target), force=True)


def saved_solution(tmp_path, nodes=5, fine=None, **changes):
    t = np.linspace(0.0, 1.0, nodes)
    q = np.tile([0.0, 0.0, 0.0, 0.4, 0.12, -0.4, 0.12], (nodes, 1))
    traj = Trajectory(t, q, np.zeros_like(q), np.zeros((nodes - 1, 4)), FullModel())
    summary = {"name": "s", "cost": 1.0, "success": True, "verified": True, "nodes": nodes,
               "baseline": None, "parameters": traj.model.params.as_dict(), **changes}
    return results.write_solution(tmp_path / "res", traj, summary, lambda d: [], None,
                                  fine=fine)


def test_read_solution_round_trip(tmp_path):
    record = results.read_solution(saved_solution(tmp_path))
    assert record.name == "s" and record.ok and record.trajectory.n == 5
    np.testing.assert_array_equal(record.trajectory.q[:, 3], 0.4)


@pytest.mark.parametrize(
    ("damage", "fragment"),
    [
        ("truncate", "rows, but solution.json says 5 nodes"),
        ("columns", "expected the columns"),
        # the hostile campaign: which column, not only the whole expected header
        ("renamed", r"trajectory.csv: column 2 is 'zz', not 'x'; expected the columns t,x,y"),
        ("nan", "expected a finite number, got nan"),
        ("baseline", "key 'baseline'"),
        ("nested", "nest"),
        ("fifo", "not a regular file"),
        ("nodes", "key 'nodes'"),
    ],
)
def test_read_solution_refuses_damaged_results(tmp_path, damage, fragment):
    res = saved_solution(tmp_path)
    csv, js = res / "trajectory.csv", res / "solution.json"
    lines = csv.read_text().splitlines()
    summary = json.loads(js.read_text())
    if damage == "truncate":
        csv.write_text("\n".join(lines[:3]) + "\n")
    elif damage == "columns":
        csv.write_text("\n".join(["t,x"] + lines[1:]) + "\n")
    elif damage == "renamed":
        csv.write_text("\n".join([lines[0].replace(",x,", ",zz,", 1)] + lines[1:]) + "\n")
    elif damage == "nan":
        csv.write_text("\n".join(lines[:2] + [lines[2].replace("0.4", "nan", 1)] + lines[3:]))
    elif damage == "baseline":
        js.write_text(json.dumps({**summary, "baseline": "string"}))
    elif damage == "nested":
        js.write_text('{"a": ' + "[" * 900 + "]" * 900 + "}")
    elif damage == "fifo":
        csv.unlink()
        os.mkfifo(csv)
    else:
        js.write_text(json.dumps({**summary, "nodes": "5"}))
    with pytest.raises(InputError, match=fragment):
        results.read_solution(res)


def test_new_result_files_are_known():
    assert {"trajectory_fine.csv", "convergence.png"} <= results.KNOWN_FILES


def _fine(nodes: int, refine: int) -> Trajectory:
    n = refine * (nodes - 1) + 1
    t = np.linspace(0.0, 1.0, n)
    q = np.tile([0.0, 0.0, 0.0, 0.4, 0.12, -0.4, 0.12], (n, 1))
    return Trajectory(t, q, np.zeros_like(q), np.zeros((n - 1, 4)), FullModel())


def test_fine_trajectory_is_written_with_its_refinement(tmp_path):
    res = saved_solution(tmp_path, fine=_fine(5, 3))
    assert json.loads((res / "solution.json").read_text())["fine_refine"] == 3
    record = results.read_solution(res)
    assert record.fine.n == 13 and record.history is None
    with pytest.raises(InputError, match="does not refine"):
        saved_solution(tmp_path / "other", fine=_fine(4, 3))
    assert not (tmp_path / "other").exists()


def test_bad_history_is_refused(tmp_path):
    res = saved_solution(tmp_path, history={"objective": [1.0, 0.5]})
    with pytest.raises(InputError, match="key 'history'"):
        results.read_solution(res)
    good = {k: [1.0, 0.5] for k in ("objective", "inf_pr", "inf_du", "alpha_pr", "mu")}
    res = saved_solution(tmp_path / "good", history=good)
    assert results.read_solution(res).history.objective == (1.0, 0.5)


@pytest.mark.parametrize(("edit", "fragment"), [
    (lambda r: r.__setitem__(3, "big"), "row 3, column 'theta': expected a number, got 'big'"),
    (lambda r: r.__setitem__(5, "nan"), "row 3, column 'd1': expected a finite number, got nan"),
    (lambda r: r.__setitem__(0, "0.0"), "row 3, column 't': expected a time after"),
    (lambda r: r.pop(), "row 3: expected 19 numbers (the columns of the header), got 18"),
])
def test_a_corrupt_trajectory_csv_is_refused_naming_row_and_column(tmp_path, capsys, edit,
                                                                   fragment):
    # issue 28 item 8: plot's refusals of a result's CSV name the row and the column
    import shutil

    from rollerblader_ocp.cli import main

    result = tmp_path / "forward_gait"
    shutil.copytree(Path(__file__).resolve().parent.parent / "results" / "forward_gait", result)
    lines = (result / "trajectory.csv").read_text().splitlines()
    row = lines[3].split(",")
    edit(row)
    lines[3] = ",".join(row)
    (result / "trajectory.csv").write_text("\n".join(lines) + "\n")
    before = {p.name: p.read_bytes() for p in result.iterdir()}
    assert main(["plot", str(result), "--no-animation"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "trajectory.csv: " + fragment in err
    assert {p.name: p.read_bytes() for p in result.iterdir()} == before  # nothing redrawn
