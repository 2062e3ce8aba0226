"""Sweeps: the sweep file, its points, the runner (serial and Dask), resume, figures, CLI."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rollerblader_ocp.cli import main
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.figures.sweep import pareto_front
from rollerblader_ocp.inputs.problem_file import parse_override
from rollerblader_ocp.inputs.sweep_file import parse_sweep, toml_value

ROOT = Path(__file__).resolve().parent.parent
FORWARD = ROOT / "problems" / "forward_gait.toml"
TINY = """
description = "test sweep"
base = "{base}"
set = {{ "ocp.intervals" = 12, "guess.candidates" = ["gait:paper_forward"], "ocp.baseline" = "" }}
[[axis]]
key = "end.dx"
values = {values}
"""


def tiny(tmp_path: Path, values="[0.15, 0.2, 0.25]") -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY.format(base=FORWARD, values=values))
    return path


def grid(**extra):
    data = {"base": "periodic_forward", "axis": [
        {"key": "end.dx", "range": [0.05, 0.3, 5]},
        {"key": "ocp.horizon", "range": [0.5, 2.0, 4]}]}
    data.update(extra)
    return parse_sweep(data, "g", 100)


def test_grid_points_last_axis_fastest_and_chains():
    spec = grid(continuation=True)
    points = spec.points()
    assert spec.size == len(points) == 20
    assert points[0].values == (("end.dx", 0.05), ("ocp.horizon", 0.5))
    assert points[1].values == (("end.dx", 0.05), ("ocp.horizon", 1.0))
    assert [len(c) for c in spec.chains()] == [4] * 5  # along the last axis
    assert [len(c) for c in grid().chains()] == [1] * 20


def test_log_range_is_geometric():
    spec = parse_sweep({"base": "b", "axis": [{"key": "parameters.c_roll",
                                               "range": [1.0, 50.0, 8], "scale": "log"}]}, "f", 10)
    v = np.array(spec.axes[0].values)
    np.testing.assert_allclose(v[[0, -1]], [1.0, 50.0], rtol=1e-15)
    np.testing.assert_allclose(v[1:] / v[:-1], 50.0 ** (1 / 7), rtol=1e-12)


def test_latin_hypercube_has_one_point_per_stratum():
    spec = parse_sweep({"base": "b", "samples": 10, "seed": 3, "axis": [
        {"key": "a", "range": [0.0, 1.0, 1]},
        {"key": "b", "range": [1.0, 100.0, 1], "scale": "log"}]}, "l", 100)
    pts = np.array([[v for _, v in p.values] for p in spec.points()])
    assert sorted(np.floor(pts[:, 0] * 10).astype(int)) == list(range(10))
    assert sorted(np.floor(np.log10(pts[:, 1]) / 2 * 10).astype(int)) == list(range(10))


@pytest.mark.parametrize("value", [0.1, 1e-300, 1 / 3, 7, True, "adaptive", [0.5, "x"],
                                   # control characters (the hostile campaign's axis values)
                                   # made an override that was no TOML, so the refusal
                                   # blamed --set, not the value
                                   "a\x1b[31mred\x1b[0m\rCR\nNL\x07bel\x7f\t\b\f\\\"q\x00",
                                   ["\x1b", "\u2028 ok"]])
def test_values_round_trip_through_set(value):
    key, parsed = parse_override(f"a.b={toml_value(value)}")
    assert key == "a.b" and parsed == value


@pytest.mark.parametrize(("data", "fragment"), [
    ({"axis": [{"key": "a", "values": [1]}]}, "base"),
    ({"base": "b", "axis": []}, "axis"),
    ({"base": "b", "axis": [{"key": "a", "values": [1], "range": [0, 1, 2]}]}, "exactly one"),
    ({"base": "b", "axis": [{"key": "a", "range": [1, 0, 2]}]}, "lo < hi"),
    ({"base": "b", "axis": [{"key": "a", "range": [0, 1, 2], "scale": "log"}]}, "lo > 0"),
    ({"base": "b", "axis": [{"key": "a", "range": [0, 1, 10**6]}]}, "integer from 1"),
    ({"base": "b", "axis": [{"key": "a", "values": [math.nan]}]}, "finite"),
    ({"base": "b", "axis": [{"key": "a", "values": [1]}, {"key": "a", "values": [2]}]},
     "twice"),
    ({"base": "b", "samples": 3, "axis": [{"key": "a", "values": [1]}]}, "range"),
    ({"base": "b", "bogus": 1, "axis": [{"key": "a", "values": [1]}]}, "unknown key"),
    ({"base": "b", "axis": [{"key": "a", "range": [0, 1, 60]},
                            {"key": "c", "range": [0, 1, 60]}]}, "more than the limit"),
    ({"base": "b", "set": {"a": 1}, "axis": [{"key": "a", "values": [1]}]}, "also an axis"),
    # hostile campaign: the same point twice was solved twice, one row each
    ({"base": "b", "axis": [{"key": "a", "values": [0.1, 0.2, 0.1]}]}, "values repeat 0.1"),
])
def test_bad_sweeps_are_refused(data, fragment):
    with pytest.raises(InputError, match=fragment):
        parse_sweep(data, "bad", 1000)


@pytest.mark.parametrize(("extra", "fragment"), [
    ('pareto = ["-speeed", "cost"]', "pareto: no column 'speeed' in sweep.csv"),
    ('pareto = ["status", "cost"]', "pareto: no column 'status'"),
    ('[mark]\nlabel = "paper"\n"end.dy" = 0.1', "mark: unknown key 'end.dy'"),
    ('[mark]\nlabel = 3', "mark.label: expected a string"),
    ('[description]\ntext = "x"', "description: expected a string"),
])
def test_bad_pareto_mark_and_description_are_refused_naming_file_and_key(tmp_path, capsys,
                                                                          extra, fragment):
    # issue 22: each was accepted (pareto columns that do not exist, unknown keys and
    # non-string labels in [mark], a table as description)
    path = tiny(tmp_path)
    text = path.read_text().replace('description = "test sweep"\n', "")
    if extra.startswith("pareto"):  # a top-level key: before the first table
        path.write_text(extra + "\n" + text)
    else:
        path.write_text(text + extra + "\n")
    out = tmp_path / "o"
    assert main(["sweep", str(path), "--serial", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "tiny.toml" in err
    assert not out.exists()


def test_pareto_front_of_known_points():
    # maximise the first column, minimise the second
    v = np.array([[1.0, 1.0], [2.0, 3.0], [2.0, 2.0], [0.5, 0.5], [3.0, 10.0], [1.0, 2.0]])
    front = set(pareto_front(v, [-1.0, 1.0]).tolist())
    assert front == {0, 2, 3, 4}  # [2, 3] is dominated by [2, 2], [1, 2] by [1, 1]


def _table(path: Path) -> list[dict]:
    with (path / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        r.pop("wall_time_s")
    return rows


def test_serial_sweep_then_resume_and_cli(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(tiny(tmp_path)), "--serial", "--out", str(out), "--quiet"]) == 0
    rows = _table(out)
    assert [r["status"] for r in rows] == ["ok"] * 3
    costs = [float(r["cost"]) for r in rows]
    assert costs == sorted(costs)  # a longer stride costs more effort
    for r in rows:  # each point's own result directory holds the same optimum
        summary = __import__("json").loads((out / r["path"] / "solution.json").read_text())
        assert summary["cost"] == float(r["cost"]) and summary["verified"]
        assert summary["overrides"]["end.dx"] == float(r["end.dx"])
    assert (out / "cost.png").is_file()
    capsys.readouterr()
    # an existing sweep is not overwritten without --resume or --force
    assert main(["sweep", str(tiny(tmp_path)), "--serial", "--out", str(out)]) == 2
    assert "--resume continues it" in capsys.readouterr().err
    # resume with nothing left: the same table, nothing solved again
    assert main(["sweep", str(tiny(tmp_path)), "--serial", "--out", str(out), "--resume",
                 "--quiet"]) == 0
    assert _table(out) == rows


def test_resume_keeps_a_point_only_when_its_problem_hash_matches(tmp_path):
    # issue 22 (fast half): the stored point's problem_sha256 against the point's own now
    from rollerblader_ocp.app.sweep_runner import _resumed, check_points
    from rollerblader_ocp.core.limits import Limits
    from rollerblader_ocp.inputs import problem_file

    sweep = tiny(tmp_path, "[0.2, 0.25]")
    spec, _, base = problem_file.load_sweep(str(sweep), Limits())
    hashes = check_points(spec, base, Limits())
    assert len(set(hashes.values())) == 2
    point, second = spec.points()
    stored = tmp_path / "out" / "points" / point.label
    stored.mkdir(parents=True)

    def store(sha):
        (stored / "solution.json").write_text(json.dumps(
            {"success": True, "verified": True, "problem_sha256": sha, "cost": 1.5}))

    store(hashes[0])
    row, stale = _resumed(point, tmp_path / "out", hashes[0], base, Limits(), None)
    assert row["status"] == "ok" and row["cost"] == 1.5 and not stale
    for other in (hashes[1], None):  # another point's problem, or no hash recorded
        store(other)
        assert _resumed(point, tmp_path / "out", hashes[0], base, Limits(), None) \
            == (None, True)
    # a continuation point solved from its neighbour's result: the same NLP, kept
    neighbour = str(tmp_path / "out" / "points" / "p9999")
    warm = problem_file.resolve(base, Limits(), overrides=[
        o for o in point.overrides if not o.startswith("guess.candidates")]
        + [f'guess.candidates=["result:{neighbour}"]'])
    store(warm.sha256)
    assert _resumed(point, tmp_path / "out", hashes[0], base, Limits(), None) == (None, True)
    assert _resumed(point, tmp_path / "out", hashes[0], base, Limits(), neighbour)[0] \
        is not None


@pytest.mark.slow
def test_resume_solves_again_the_points_whose_problem_changed(tmp_path, capsys):
    # issue 22: --resume after the sweep's set (ocp.intervals) changed kept the old points,
    # so one table mixed two NLPs; a point is kept only when its problem_sha256 matches
    out, sweep = tmp_path / "out", tiny(tmp_path, "[0.2]")
    assert main(["sweep", str(sweep), "--serial", "--out", str(out), "--quiet"]) == 0
    first = json.loads((out / "points" / "p0000" / "solution.json").read_text())
    capsys.readouterr()
    assert main(["sweep", str(sweep), "--serial", "--out", str(out), "--resume"]) == 0
    err = capsys.readouterr().err
    assert "1 points, 0 to solve, on" in err and "again" not in err
    sweep.write_text(sweep.read_text().replace('"ocp.intervals" = 12', '"ocp.intervals" = 10'))
    assert main(["sweep", str(sweep), "--serial", "--out", str(out), "--resume"]) == 0
    err = capsys.readouterr().err
    assert "1 points, 1 to solve (1 solved again: their problem changed since)" in err
    again = json.loads((out / "points" / "p0000" / "solution.json").read_text())
    assert again["problem_sha256"] != first["problem_sha256"]
    assert again["overrides"]["ocp.intervals"] == 10
    assert _table(out)[0]["status"] == "ok"


def test_dask_local_cluster_gives_the_serial_table(tmp_path):
    serial, dask = tmp_path / "s", tmp_path / "d"
    sweep = str(tiny(tmp_path, "[0.15, 0.25]"))
    assert main(["sweep", sweep, "--serial", "--out", str(serial), "--quiet"]) == 0
    assert main(["sweep", sweep, "--workers", "2", "--out", str(dask), "--quiet"]) == 0
    a, b = _table(serial), _table(dask)
    assert [r["status"] for r in b] == ["ok", "ok"]
    for ra, rb in zip(a, b, strict=True):
        assert math.isclose(float(ra["cost"]), float(rb["cost"]), rel_tol=1e-9)


def test_killed_sweep_resumes_to_the_same_table(tmp_path):
    sweep = str(tiny(tmp_path))
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    assert main(["sweep", sweep, "--serial", "--out", str(whole), "--quiet"]) == 0
    cmd = [sys.executable, "-m", "rollerblader_ocp.cli", "sweep", sweep, "--serial", "--out",
           str(killed), "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    deadline = time.time() + 120
    while time.time() < deadline:
        table = killed / "sweep.csv"
        if table.is_file() and "ok" in [r["status"] for r in _table(killed)]:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    half = [r["status"] for r in _table(killed)]
    assert "ok" in half and "pending" in half  # stopped halfway, the table consistent
    assert main(["sweep", sweep, "--serial", "--out", str(killed), "--resume", "--quiet"]) == 0
    a, b = _table(whole), _table(killed)
    for ra, rb in zip(a, b, strict=True):
        assert ra["status"] == rb["status"] == "ok"
        assert math.isclose(float(ra["cost"]), float(rb["cost"]), rel_tol=1e-9)
        assert ra["end.dx"] == rb["end.dx"] and ra["iterations"] == rb["iterations"]


def test_a_failed_point_is_recorded_and_the_sweep_goes_on(tmp_path, capsys):
    # a stride of 5 m in 1 s on 12 intervals: RK4 gets it wrong, and with mesh refinement off
    # (with refinement the sweep verifies it) the re-simulation misses; the other point solves
    out = tmp_path / "f"
    path = tiny(tmp_path, "[0.2, 5.0]")
    path.write_text(path.read_text().replace('"ocp.baseline" = ""',
                                             '"ocp.baseline" = "", "ocp.refinements" = 0'))
    code = main(["sweep", str(path), "--serial", "--out", str(out), "--quiet"])
    assert code == 1
    rows = _table(out)
    assert [r["status"] for r in rows] == ["ok", "failed"] and rows[1]["reason"]
    captured = capsys.readouterr()
    assert "p0001: failed" in captured.out
    # exit 1 says so in one line on stderr, as solve does (empty with --quiet before)
    assert captured.err.count("\n") == 1, captured.err
    assert captured.err.startswith("rollerblader-ocp: failed: ") and "1 of 2 points" in captured.err


def test_cli_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "forward_gait"\n[[axis]]\nkey = "ocp.intervals"\nvalues = [-3]\n')
    assert main(["sweep", str(bad), "--serial", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "sweep point p0000 (ocp.intervals = -3)" in err and err.count("\n") == 1
    assert err.startswith(f"rollerblader-ocp: error: {bad}: ")  # the value's file (issue 28)
    assert not (tmp_path / "o").exists()  # refused before anything was written
    assert main(["sweep", "no_such_sweep"]) == 2
    assert main(["sweep", str(tiny(tmp_path)), "--scheduler", "tcp://x:1", "--serial"]) == 2
    assert main(["sweep", str(tiny(tmp_path)), "--workers", "0", "--out", str(tmp_path / "w")]) \
        == 2


def test_named_sweeps_parse_and_their_points_load():
    from rollerblader_ocp.app.sweep_runner import check_points
    from rollerblader_ocp.core.limits import Limits
    from rollerblader_ocp.inputs import problem_file as io

    for name, size in (("stride_period", 25), ("friction", 8)):
        spec, _, base = io.load_sweep(name)
        assert spec.size == size
        check_points(spec, base, Limits())


def test_subprocess_help_and_exit_code():
    run = subprocess.run([sys.executable, "-m", "rollerblader_ocp.cli", "sweep", "--help"],
                         capture_output=True, text=True, env={**os.environ}, timeout=60)
    assert run.returncode == 0 and "--resume" in run.stdout and "--scheduler" in run.stdout


def test_the_core_solve_does_not_import_dask():
    code = ("import sys; from rollerblader_ocp import cli; "
            "from rollerblader_ocp.app import solve as solve_command; "
            "from rollerblader_ocp.ocp import solve; "
            "print(any(m.split('.')[0] in ('dask', 'distributed') for m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert run.stdout.strip() == "False", run.stderr


def test_figures_for_every_kind_of_sweep(tmp_path):
    from rollerblader_ocp.figures.sweep import write_sweep_figures

    rng = np.random.default_rng(0)
    rows = [{"end.dx": float(a), "ocp.horizon": float(t), "status": "ok" if k else "failed",
             "cost": float(1e3 * a / t**2), "speed": float(a / t)}
            for k, (a, t) in enumerate(rng.uniform([0.05, 0.5], [0.3, 2.0], size=(12, 2)))]
    axes = [{"key": "end.dx", "values": [0.05, 0.3], "scale": "linear"},
            {"key": "ocp.horizon", "values": [0.5, 2.0], "scale": "linear"}]
    summary = {"name": "lhs", "axes": axes, "samples": 12, "pareto": ["-speed", "cost"],
               "mark": {"end.dx": 0.207443, "ocp.horizon": 1.0}}
    names = [p.name for p in write_sweep_figures(tmp_path, summary, rows)]
    assert names == ["cost_samples.png", "pareto.png"]
    assert all((tmp_path / n).stat().st_size > 10_000 for n in names)


def test_continuation_warm_starts_even_when_the_sweep_sets_the_guesses(tmp_path):
    """The sweep's own ``guess.candidates`` gives way to the neighbour's result (it once made
    every warm start an override conflict, and the point failed)."""
    from rollerblader_ocp.app.sweep_runner import run_sweep

    plain = tiny(tmp_path)
    chained = tmp_path / "chained.toml"
    chained.write_text("continuation = true\n" + plain.read_text())
    cold = run_sweep(str(plain), out=tmp_path / "cold", serial=True)
    warm = run_sweep(str(chained), out=tmp_path / "warm", serial=True)
    assert [r["status"] for r in warm.rows] == ["ok"] * 3
    assert [r["warm_start"] for r in warm.rows] == [False, True, True]
    assert all(str(r["guess"]).startswith("result:") for r in warm.rows[1:])
    for a, b in zip(cold.rows, warm.rows, strict=True):
        assert float(b["cost"]) == pytest.approx(float(a["cost"]), rel=1e-6)
    assert sum(int(r["iterations"]) for r in warm.rows[1:]) < sum(
        int(r["iterations"]) for r in cold.rows[1:])


@pytest.mark.parametrize("address", ["127.0.0.1", "tcp://", "tcp://127.0.0.1:99999",
                                     "tcp://127.0.0.1:0", "http://127.0.0.1:8786",
                                     "tcp://127.0.0.1:1/path", "tcp://a b:1", "tcp://:8786",
                                     "tcp://127.0.0.1:8786\x1b[2J"])
def test_a_malformed_scheduler_is_refused_at_parse_time(tmp_path, capsys, monkeypatch, address):
    """Issue 28: a malformed --scheduler (even a port of 99999) waited out Dask's 20 s
    connect time-out; now one line before anything is read or written."""
    from rollerblader_ocp.inputs import problem_file

    monkeypatch.setattr(problem_file, "load_sweep", lambda *a: pytest.fail("read the sweep"))
    out = tmp_path / "new"
    assert main(["sweep", str(tiny(tmp_path)), "--scheduler", address, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--scheduler: expected tcp://HOST:PORT" in err, err
    assert "\x1b" not in err and not out.exists()


def test_an_unreachable_scheduler_is_refused_quickly_and_writes_nothing(tmp_path, capsys):
    """Issue 28: an unreachable scheduler left a sweep directory of pending rows after a
    20 s wait; now it is probed (2 s) before the directory is made, and --force over a
    finished sweep leaves it byte-identical."""
    from rollerblader_ocp.results import directory as results

    sweep, new = str(tiny(tmp_path)), tmp_path / "new"
    start = time.perf_counter()
    assert main(["sweep", sweep, "--scheduler", "tcp://127.0.0.1:1", "--out", str(new)]) == 2
    elapsed = time.perf_counter() - start
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--scheduler 'tcp://127.0.0.1:1': cannot connect" in err
    assert elapsed < 5.0 and not new.exists()
    old = tmp_path / "old"  # a finished sweep, as the tool leaves one
    results.init_sweep(old)
    results.write_sweep_table(old, ("index", "status"), [{"index": 0, "status": "ok"}])
    (old / "points" / "p0000").mkdir()
    (old / "points" / "p0000" / "solution.json").write_text('{"cost": 1.0}\n')
    before = {p: p.read_bytes() for p in old.rglob("*") if p.is_file()}
    assert main(["sweep", sweep, "--force", "--scheduler", "tcp://127.0.0.1:1", "--out",
                 str(old)]) == 2
    assert "cannot connect" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in old.rglob("*") if p.is_file()} == before


def _finished_sweep(path: Path) -> dict:
    """A finished sweep as the tool leaves one, and its bytes by file."""
    from rollerblader_ocp.results import directory as results

    (path / "points" / "p0000").mkdir(parents=True)
    (path / results.SWEEP_MARKER).write_text("rollerblader-ocp sweep directory\n")
    results.write_sweep_table(path, ("index", "status"), [{"index": 0, "status": "ok"}])
    (path / "points" / "p0000" / "solution.json").write_text('{"cost": 1.0}\n')
    return _bytes(path)


def _bytes(path: Path) -> dict:
    return {p.relative_to(path): p.read_bytes() for p in path.rglob("*") if p.is_file()}


def _no_temporaries(parent: Path) -> bool:
    return not [p for p in parent.iterdir() if p.name.startswith(".tmp-")]


@pytest.mark.parametrize("failure", ["unreachable", "interrupt"])
def test_force_keeps_the_old_sweep_when_the_engine_does_not_start(tmp_path, capsys,
                                                                  monkeypatch, failure):
    """Issue 22 item 4: ``sweep --force`` removed the previous sweep before its engine had
    started, so a scheduler that took the probe's connection but never answered as Dask,
    Dask missing, or Ctrl-C while the cluster started, lost the old sweep.  The new sweep
    is now staged beside it and replaces it only once the engine is up."""
    from rollerblader_ocp.app import sweep_runner
    from rollerblader_ocp.core.errors import Interrupted

    def refuse(self, scheduler=None, workers=2):
        if failure == "interrupt":
            raise Interrupted(signal.SIGINT)
        raise InputError(f"--scheduler {scheduler}: cannot connect (timed out)")

    monkeypatch.setattr(sweep_runner.DaskExecutor, "__init__", refuse)
    monkeypatch.setattr(sweep_runner, "probe_scheduler", lambda address: None)
    old = tmp_path / "old"
    before = _finished_sweep(old)
    argv = ["sweep", str(tiny(tmp_path)), "--force", "--scheduler", "tcp://127.0.0.1:9",
            "--out", str(old)]
    assert main(argv) == (130 if failure == "interrupt" else 2)
    assert _bytes(old) == before and _no_temporaries(tmp_path)
    new = tmp_path / "new"  # nor is a new sweep directory of pending rows left
    assert main([*argv[:-1], str(new)]) in (2, 130)
    assert not new.exists() and _no_temporaries(tmp_path)
    capsys.readouterr()


def test_force_replaces_the_old_sweep_whole_once_started(tmp_path):
    """A started ``--force`` sweep replaces the old directory whole: no old point is left."""
    old = tmp_path / "old"
    _finished_sweep(old)
    (old / "points" / "p0099").mkdir()
    assert main(["sweep", str(tiny(tmp_path, "[0.15]")), "--serial", "--force", "--out",
                 str(old), "--quiet"]) == 0
    assert [r["status"] for r in _table(old)] == ["ok"]
    assert sorted(p.name for p in (old / "points").iterdir()) == ["p0000"]
    assert json.loads((old / "points" / "p0000" / "solution.json").read_text())["verified"]
    assert _no_temporaries(tmp_path)


def test_a_scheduler_that_never_speaks_is_refused_and_the_old_sweep_kept(tmp_path, capsys):
    """Hostile campaign (issue 22): a port that takes the TCP connection but never speaks
    Dask passed the probe, and Dask's client then waited for its handshake for ever (the
    sweep was killed after 45 s).  The probe now waits for the scheduler's handshake."""
    import socket

    from rollerblader_ocp.app.sweep_engine import probe_scheduler

    silent = socket.socket()
    silent.bind(("127.0.0.1", 0))
    silent.listen(4)  # the kernel completes the connection; nobody ever answers
    address = f"tcp://127.0.0.1:{silent.getsockname()[1]}"
    old = tmp_path / "old"
    before = _finished_sweep(old)
    start = time.perf_counter()
    try:
        code = main(["sweep", str(tiny(tmp_path)), "--force", "--scheduler", address,
                     "--out", str(old)])
    finally:
        silent.close()
    err = capsys.readouterr().err
    assert code == 2 and time.perf_counter() - start < 10.0
    assert err.count("\n") == 1 and "no Dask scheduler answered" in err, err
    assert _bytes(old) == before and _no_temporaries(tmp_path)
    distributed = pytest.importorskip("distributed")
    import logging

    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=":0",
                                  silence_logs=logging.ERROR) as cluster:
        probe_scheduler(cluster.scheduler_address)  # a real scheduler passes


@pytest.mark.parametrize("base", ["zz_nope", "/dev/zero", "/tmp"])
def test_a_bad_base_is_refused_naming_the_sweep_file_and_key(tmp_path, capsys, base):
    """Hostile campaign (issue 28 item 8): a base that is no problem file was refused as
    "sweep point p0000 (end.dx = 0.15): /dev/zero: ...", naming neither the sweep file nor
    its key."""
    bad = tmp_path / "bad.toml"
    bad.write_text(f'base = "{base}"\n[[axis]]\nkey = "end.dx"\nvalues = [0.1]\n')
    assert main(["sweep", str(bad), "--serial", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{bad}: key 'base': " in err, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("table", "key"), [
    # a string with control characters for a number: the override made of it was no TOML,
    # so the refusal blamed "--set end.dx=..." (which the user never gave) and no sweep key
    ('set = { "ocp.intervals" = 8 }\n', "axis[1].values"),
    ('set = { "ocp.steps_per_interval" = 0 }\n', "set"),
])
def test_a_refused_point_names_the_sweep_key_its_value_comes_from(tmp_path, capsys, table,
                                                                  key):
    bad = tmp_path / "bad.toml"
    bad.write_text(f'base = "snakeboard_forward"\n{table}[[axis]]\nkey = "ocp.horizon"\n'
                   'values = [4.0]\n[[axis]]\nkey = "end.dx"\n'
                   'values = [0.1, "a\\u001b[31mred"]\n')
    assert main(["sweep", str(bad), "--serial", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"rollerblader-ocp: error: {bad}: key '{key}': sweep point "), err
    assert err.count("\n") == 1 and "\x1b" not in err
    if key == "set":
        assert "key 'ocp.steps_per_interval': expected an integer in [1, " in err
    else:
        assert "(ocp.horizon = 4.0, end.dx = 'a\\x1b[31mred')" in err
        assert err.endswith("key 'end.dx': expected a number, got 'a\\x1b[31mred'\n")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("stem", ["e\x1b[31mvil", "my sweep", "n" * 101])
def test_a_sweep_name_follows_the_rules_of_problem_names(tmp_path, capsys, stem):
    # its stem names results/sweeps/<name> and leads the summary line: an escape sequence
    # in it reached the terminal raw, and a space passed where a problem's is refused
    path = tmp_path / f"{stem}.toml"
    path.write_text(tiny(tmp_path).read_text())
    assert main(["sweep", str(path), "--serial", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "\x1b" not in err and "sweep name " in err
    assert not (tmp_path / "o").exists()
