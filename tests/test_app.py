"""The application layer: the functions the CLI, Python users and sweeps call alike."""

from __future__ import annotations

import json
import time

import pytest

from rollerblader_ocp.app import controllability, simulate, solve
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.results import directory as results
from tests.test_cli import write_small


def test_solve_problem_reports_provenance_and_writes_a_marked_result(tmp_path):
    lines = []
    report = solve.solve_problem(str(write_small(tmp_path)), out=tmp_path / "res",
                                       progress=lines.append, animation=False)
    s = report.summary
    assert report.ok and report.reason == "solved and verified"
    assert s["nodes"] == 11 and s["horizon_s"] == pytest.approx(1.0)
    assert len(s["problem_sha256"]) == 64 and set(s["versions"]) == {"casadi", "ipopt"}
    assert (report.result_dir / results.MARKER).is_file()
    assert any("solving from guess" in line for line in lines)
    # the re-simulated end pose is reported, and it reaches the target
    assert report.solution.verification.final_pose[0] == pytest.approx(0.02, abs=1e-6)
    record = results.read_solution(report.result_dir)
    assert record.cost == pytest.approx(s["cost"], rel=1e-15)


def test_resolving_is_byte_identical(tmp_path):
    a = solve.solve_problem(str(write_small(tmp_path)), out=tmp_path / "a",
                                  animation=False)
    b = solve.solve_problem(str(write_small(tmp_path)), out=tmp_path / "b",
                                  animation=False)
    assert (a.result_dir / "trajectory.csv").read_bytes() == \
        (b.result_dir / "trajectory.csv").read_bytes()
    ja, jb = (json.loads((r.result_dir / "solution.json").read_text()) for r in (a, b))
    assert ja["cost"] == jb["cost"] and ja["iterations"] == jb["iterations"]


def test_a_foreign_out_directory_is_refused_before_solving(tmp_path):
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("precious")
    lines = []
    start = time.perf_counter()
    with pytest.raises(InputError, match="did not write; refusing"):
        solve.solve_problem(str(write_small(tmp_path)), out=out, progress=lines.append)
    assert time.perf_counter() - start < 5.0 and lines == []  # nothing was computed
    assert (out / "chapter1.tex").read_text() == "precious"
    report = solve.solve_problem(str(write_small(tmp_path)), out=out, force=True,
                                       animation=False)
    assert report.ok and not (out / "chapter1.tex").exists()


def test_limits_are_checked_before_anything_is_built(tmp_path):
    path = write_small(tmp_path)
    path.write_text(path.read_text().replace("intervals = 10", "intervals = 100000"))
    with pytest.raises(InputError, match=r"intervals.*--limit intervals="):
        solve.solve_problem(str(path), out=tmp_path / "x")
    assert not (tmp_path / "x").exists()
    with pytest.raises(InputError, match="--limit"):
        controllability.controllability_report([[0.0, 0.1, 0.0, 0.1]], degree=7)
    raised = Limits().with_overrides(["intervals=200000", "integration_steps=1000000",
                                      "nlp_variables=10000000"])
    assert raised.intervals == 200000


def test_simulate_problem_matches_the_closed_form(tmp_path):
    report = simulate.simulate_problem("paper_forward", out=tmp_path / "pf", duration=0.5)
    s = report.summary
    assert s["closed_form_error"] < 1e-8
    assert s["x"] == pytest.approx(report.result.trajectory.final()["x"], rel=1e-15)
    assert (report.result_dir / "simulation.json").is_file()


def _robot_copy(tmp_path, name: str, old: str, new: str):
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "robots" / f"{name}.toml").read_text()
    assert old in text
    path = tmp_path / "my_robot.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def test_a_refusal_of_a_robot_files_model_names_the_file(tmp_path, capsys):
    """Issue 28 item 8 (hostile campaign): ``controllability --robot FILE`` over a robot
    whose free motion moves no mass said "robot 'my_robot': the mass matrix ... is singular",
    naming no file; ``geometry --robot FILE`` over a renamed snakeboard named neither file
    nor key of its ``[geometry] gaits``."""
    from rollerblader_ocp.cli import main

    massless = _robot_copy(tmp_path, "sleigh_rotor", "m = 10.0", "m = 5e-324")
    assert main(["controllability", "--robot", str(massless), "--degree", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(massless) in err and "mass matrix" in err, err
    renamed = _robot_copy(tmp_path, "snakeboard", "summary", "summary")
    assert main(["geometry", "--robot", str(renamed), "--grid", "9", "--out",
                 str(tmp_path / "g")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(renamed) in err and "key 'geometry.gaits'" in err, err
    assert not (tmp_path / "g").exists()


@pytest.mark.parametrize("command", [["controllability", "--degree", "1"],
                                     ["geometry", "--grid", "9"]])
@pytest.mark.parametrize("robot", ["zz_nope", ""])
def test_a_bad_robot_flag_is_refused_naming_the_flag(tmp_path, capsys, command, robot):
    """Hostile campaign (issue 28 item 8): ``--robot zz_nope`` said "unknown robot 'zz_nope'",
    naming no flag; ``controllability --robot ''`` reported on the paper's robot."""
    from rollerblader_ocp.cli import main

    assert main([*command, "--robot", robot, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--robot" in err, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("flags", "named"), [
    (["--duration", "1e308"], "--duration 1e+308"),
    (["--duration", "1e-9"], "--duration 1e-09"),
    (["--steps-per-second", "1000000000"], "--steps-per-second 1000000000"),
])
def test_a_simulation_too_long_names_the_flag_that_made_it(tmp_path, capsys, flags, named):
    """Hostile campaign (issue 28 item 8): ``simulate snakeboard_drive --duration 1e308``
    was refused as the file's "key 'simulation.duration'", which says 4.0."""
    from rollerblader_ocp.cli import main

    assert main(["simulate", "snakeboard_drive", *flags, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and named in err, err
    assert not (tmp_path / "o").exists()
