"""The command-line interface, in-process and as a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rollerblader_ocp.cli import main

ROOT = Path(__file__).resolve().parent.parent


def test_simulate_forward_json(tmp_path, capsys):
    out = tmp_path / "fwd"
    assert main(["simulate", "paper_forward", "--json", "--out", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["t"] == pytest.approx(1.0)
    assert data["x"] == pytest.approx(0.207443, abs=5e-7)
    assert abs(data["y"]) < 1e-12 and abs(data["theta"]) < 1e-12 and abs(data["p"]) < 1e-12
    assert data["closed_form_error"] < 1e-8
    for name in ("simulation.json", "trajectory.csv", "snapshots.png", "path.png", "shape.png"):
        assert (out / name).stat().st_size > 0
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "x", "y", "theta"] and "p" in header


def test_simulate_rotary_duration_override(tmp_path, capsys):
    assert main(["simulate", "paper_rotary", "--duration", "0.5", "--json",
                 "--out", str(tmp_path / "r")]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["t"] == pytest.approx(0.5)
    assert data["theta"] == pytest.approx(data["closed_form"]["theta"], abs=1e-8)
    assert data["theta"] == pytest.approx(-4.14886 / 2, abs=1e-5)  # half the turn per period


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["simulate", "nope"], "unknown problem 'nope'"),
        (["simulate", "paper_forward", "--duration", "-2"],
         "--duration: expected a finite number > 0"),
        (["simulate"], "the following arguments are required"),
        (["frobnicate"], "invalid choice"),
        (["solve", "forward_gait", "--jobs", "0"], "--jobs must be an integer from 1 to 64"),
        (["solve", "forward_gait", "--jobs", "65"], "--jobs must be an integer from 1 to 64"),
        (["solve", "forward_gait", "--jobs", "x"], "invalid int value: 'x'"),
        (["solve", "forward_gait", "--compile", "sometimes"], "invalid choice: 'sometimes'"),
        (["sweep", "friction", "--compile", "O3"], "invalid choice: 'O3'"),
    ],
)
def test_bad_input_exit_2_one_line(tmp_path, capsys, argv, fragment):
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "x").exists()


def test_singular_start_with_momentum_fails_with_exit_1(tmp_path, capsys):
    text = (ROOT / "problems" / "paper_forward.toml").read_text().replace("p = 0.0 ", "p = 0.3 ")
    path = tmp_path / "moving.toml"
    path.write_text(text)
    assert main(["simulate", str(path), "--out", str(tmp_path / "res")]) == 1
    err = capsys.readouterr().err
    assert "singular set" in err and err.count("\n") == 1 and str(path) in err
    assert not (tmp_path / "res").exists()


def test_list_names_the_problems(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "paper_forward" in out and "paper_rotary" in out


def test_subprocess_malformed_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "problems" / "paper_forward.toml").read_text()
                   .replace("amplitude = 0.025", 'amplitude = "big"', 1))
    proc = subprocess.run(
        [sys.executable, "-m", "rollerblader_ocp.cli", "simulate", str(bad), "--out",
         str(tmp_path / "o")], capture_output=True, text=True, cwd=tmp_path,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        f"rollerblader-ocp: error: {bad}: key 'gait.d1.amplitude': expected a number, got 'big'"
    )
    assert proc.stdout == ""


def test_subprocess_console_script_json(tmp_path):
    exe = Path(sys.executable).with_name("rollerblader-ocp")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "rollerblader_ocp.cli"]
    proc = subprocess.run(
        [*cmd, "simulate", str(ROOT / "problems" / "paper_rotary.toml"), "--json"],
        capture_output=True, text=True, cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["theta"] == pytest.approx(-4.14886, abs=5e-6)
    assert (tmp_path / "results" / "paper_rotary" / "simulation.json").is_file()


SMALL_OCP = """
description = "tiny stride for CLI tests"
[ocp]
horizon = 1.0
intervals = 10
steps_per_interval = 2
[start]
gamma1 = 0.4
d1 = 0.12
gamma2 = -0.4
d2 = 0.12
[end]
dx = 0.02
[guess]
candidates = ["straight"]
[ipopt]
mu_strategy = "adaptive"
"""


def write_small(tmp_path: Path, extra: str = "", name: str = "tiny") -> Path:
    path = tmp_path / f"{name}.toml"
    text = SMALL_OCP
    if extra:
        text = text.replace("[ipopt]\n", extra + "\n[ipopt]\n")
    path.write_text(text)
    return path


def test_solve_writes_verified_result(tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["solve", str(write_small(tmp_path)), "--json", "--quiet", "--out", str(out),
                 "--no-animation"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("name", "success", "status", "cost", "iterations", "wall_time_s", "final",
                "result_dir", "problem_sha256", "versions", "verification"):
        assert key in data
    assert data["success"] and data["verified"] and data["final"]["x"] == pytest.approx(0.02)
    lines = (out / "trajectory.csv").read_text().splitlines()
    assert lines[0] == ("t,x,y,theta,gamma1,d1,gamma2,d2,xdot,ydot,thetadot,gamma1dot,d1dot,"
                        "gamma2dot,d2dot,tau_gamma1,f_d1,tau_gamma2,f_d2")
    rows = [[float(v) for v in line.split(",")] for line in lines[1:]]
    assert len(rows) == 11 and rows[-1][15:] == rows[-2][15:]  # last row repeats last control
    saved = json.loads((out / "solution.json").read_text())
    assert saved["cost"] == data["cost"] and not (out / "FAILED").exists()
    assert saved["evaluation"] == "virtual machine" and saved["jobs"] == 1  # the tests' policy
    for fig in ("motion.png", "shape.png", "inputs.png", "effort.png"):
        assert (out / fig).stat().st_size > 0
    # plot redraws from the saved result
    (out / "inputs.png").unlink()
    assert main(["plot", str(out), "--no-animation"]) == 0
    assert (out / "inputs.png").stat().st_size > 0


def test_failed_solve_is_kept_and_marked(tmp_path, capsys):
    path = write_small(tmp_path, name="short")
    path.write_text(path.read_text() + "max_iter = 2\n")
    out = tmp_path / "res"
    assert main(["solve", str(path), "--json", "--quiet", "--out", str(out),
                 "--no-animation"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert not data["success"] and "Maximum_Iterations_Exceeded" in data["status"]
    assert "did not converge" in (out / "FAILED").read_text()
    assert json.loads((out / "solution.json").read_text())["success"] is False


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (("[ocp]\n", "[ocp]\nmodel = \"reduced\"\n"), None),
        (("gamma1 = 0.4", "gamma1 = 0.9"),
         "key 'start.gamma1': the start state violates the shape bounds"),
        (("dx = 0.02", "dx = 0.02\nx = 1.0"), "gives both a pose"),
        (("[ipopt]\n", "[ipopt]\nno_such_option = 3\n"), "key 'ipopt.no_such_option': refused"),
        (('candidates = ["straight"]', 'candidates = ["gait:nope"]'),
         "key 'guess.candidates': expected a gait (simulation) problem; gait 'nope'"),
        (("horizon = 1.0", "horizon = 1.0\nfoo = 2"), "unknown key 'ocp.foo'"),
        (("intervals = 10", "intervals = 0"), "key 'ocp.intervals': expected an integer in [1, "),
        (("horizon = 1.0", 'horizon = 1.0\ntranscription = "pseudospectral"'),
         "key 'ocp.transcription': expected one of multiple_shooting, collocation"),
    ],
)
def test_solve_bad_input_exit_2(tmp_path, capsys, edit, fragment):
    path = write_small(tmp_path)
    text = path.read_text()
    assert edit[0] in text
    text = text.replace(edit[0], edit[1], 1)
    if fragment is None:  # reduced model at a singular start shape
        text = text.replace("gamma1 = 0.4", "gamma1 = 0.0").replace("gamma2 = -0.4",
                                                                      "gamma2 = 0.0")
        fragment = "key 'start': model 'reduced' (key 'ocp.model') cannot pose the start"
    path.write_text(text)
    out = tmp_path / "res"
    assert main(["solve", str(path), "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_solve_refuses_simulation_file_and_plot_refuses_non_result(tmp_path, capsys):
    assert main(["solve", "paper_forward"]) == 2
    assert "use 'simulate'" in capsys.readouterr().err
    assert main(["simulate", "forward_gait"]) == 2
    assert "use 'solve'" in capsys.readouterr().err
    assert main(["plot", str(tmp_path)]) == 2
    assert "not a solve result" in capsys.readouterr().err


def test_list_shows_every_named_problem(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("forward_gait", "rotary_gait", "sideways", "point_to_point",
                 "forward_paper_cycle", "paper_forward", "paper_rotary"):
        assert name in out


def test_controllability_json_and_markdown(tmp_path, capsys):
    out = tmp_path / "report.md"
    assert main(["controllability", "--shape", "0.3,0.11,-0.5,0.13", "--model", "reduced",
                 "--degree", "4", "--json", "--out", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["rank_by_degree"] == [4, 8, 9, 12] and data["state_dim"] == 12
    assert data["larc"] is True and data["verdict"] == "STLC"
    assert data["missing_directions"] == []
    assert data["certificate"]["complete"] and data["certificate"]["needed_degree"] == 3
    assert data["dilations"] == 1 and [c["status"] for c in data["conditions"]] == ["holds"]
    text = out.read_text()
    for part in ("### Configuration", "### Rank by degree", "### Homogeneity", "### Bad brackets",
                 "### Certificate at every degree", "### Necessary conditions", "### Verdict",
                 "### Physical reading"):
        assert part in text


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--shape", "1,2"], "--shape: robot 'rollerblader' needs 4 numbers (gamma1, d1,"),
        (["--degree", "0"], "--degree: expected an integer >= 1"),
        (["--model", "lagrangian"], "--model: expected full or reduced or kinematic"),
        (["--model", "reduced"], "singular set"),
        (["--velocity", "0,0,0,1,0"], "--velocity: "),
        (["--shape", "0,-0.1,0,0.1"], "d1 = -0.1: a prismatic coordinate must be in (0, 1]"),
        (["--shape", "4,0.1,0,0.1"], "--shape: gamma1 = 4: an angle must satisfy |gamma1| < pi"),
    ],
)
def test_controllability_bad_input(tmp_path, capsys, argv, fragment):
    out = tmp_path / "r.md"
    assert main(["controllability", "--degree", "2", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1
    assert not out.exists()


def test_a_bug_exits_3_with_one_line_and_the_traceback_on_request(monkeypatch, capsys):
    from rollerblader_ocp.app import listing

    def broken():
        raise KeyError("oops")  # not an InputError or ComputationError: a bug

    monkeypatch.setattr(listing, "list_problems", broken)
    assert main(["list"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error" in err and "KeyError" in err
    assert "Traceback" not in err
    assert main(["--debug", "list"]) == 3
    assert "Traceback (most recent call last)" in capsys.readouterr().err


def test_a_value_error_from_a_bug_is_not_reported_as_bad_input(monkeypatch, capsys):
    from rollerblader_ocp.app import listing

    def broken():
        raise ValueError("math domain error")  # a plain ValueError is a bug, not exit 2

    monkeypatch.setattr(listing, "list_problems", broken)
    assert main(["list"]) == 3
    assert "internal error" in capsys.readouterr().err


def test_a_refused_cache_is_said_before_anything_is_built(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("ROLLERBLADER_CACHE", "//etc/rollerblader")
    for argv in (["solve", "forward_gait", "--compile", "auto"],
                 ["sweep", "friction", "--compile", "always"]):
        assert main([*argv, "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err
        assert err == ("rollerblader-ocp: error: $ROLLERBLADER_CACHE '//etc/rollerblader': "
                       "refusing to write in a system directory, even with --force\n")
    assert not (tmp_path / "x").exists()


# The console script's own start-up (issue 28): what the installed ``rollerblader-ocp``
# runs, its entry point from pyproject.toml, with a signal sent while the CLI's modules
# load (an import hook signals the process when ``module`` is first imported).
STARTUP = """\
import importlib, os, signal, sys, tomllib
entry = tomllib.load(open(sys.argv[1], "rb"))["project"]["scripts"]["rollerblader-ocp"]
module_name, attr = entry.split(":")
signum, target = int(sys.argv[2]), sys.argv[3]
class Hook:
    def find_spec(self, name, path=None, target_module=None):
        if name == target:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signum)
        return None
sys.meta_path.insert(0, Hook())
sys.argv = ["rollerblader-ocp", "list"]
main = getattr(importlib.import_module(module_name), attr)  # as the console script does
sys.exit(main())
"""


@pytest.mark.parametrize("module", ["argparse", "rollerblader_ocp.core.limits",
                                    "rollerblader_ocp.app.listing"])
@pytest.mark.parametrize(("signum", "code"), [(2, 130), (15, 143)])
def test_a_signal_while_the_program_loads_ends_it_with_one_line(tmp_path, module, signum,
                                                               code):
    proc = subprocess.run([sys.executable, "-c", STARTUP, str(ROOT / "pyproject.toml"),
                           str(signum), module], capture_output=True, text=True, cwd=tmp_path,
                          timeout=120)
    assert "Traceback" not in proc.stderr
    assert (proc.returncode, proc.stderr) == (code, "rollerblader-ocp: interrupted; nothing "
                                                    "written\n")
    assert proc.stdout == ""


def test_paths_with_control_characters_never_reach_the_terminal_raw(tmp_path, capsys):
    # issue 28 item 7, on the newest surfaces: a result directory or a problem file in a
    # directory whose name holds an escape sequence was echoed raw on success and refusal
    evil = tmp_path / "d\x1b]0;owned\x07"
    evil.mkdir()
    bad = evil / "bad.toml"
    bad.write_text((ROOT / "problems" / "paper_forward.toml").read_text()
                   .replace("amplitude = 0.025", 'amplitude = "big"', 1))
    assert main(["simulate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "\x1b" not in err and "\x07" not in err and err.count("\n") == 1
    assert "d?]0;owned?/bad.toml: key 'gait.d1.amplitude'" in err
    assert main(["simulate", "paper_rotary", "--duration", "0.1", "--out", str(evil / "o")]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\x07" not in out and "d?]0;owned?/o/" in out


def test_the_program_traps_the_signals_before_it_imports_anything_heavy():
    # issue 28: the window of Python's own KeyboardInterrupt is what runs before
    # rollerblader_ocp.__main__.main: the package's __init__ and the entry module import
    # only os, signal (and what signal needs), nothing of the CLI (argparse, json, pathlib,
    # importlib, the package's modules)
    probe = ("import sys; before = set(sys.modules); import rollerblader_ocp.__main__; "
             "print(' '.join(sorted(set(sys.modules) - before)))")
    new = subprocess.run([sys.executable, "-S", "-c", probe], capture_output=True, text=True,
                         env={"PYTHONPATH": str(ROOT)}, check=True).stdout.split()
    ours = [m for m in new if m.startswith("rollerblader_ocp")]
    assert ours == ["rollerblader_ocp", "rollerblader_ocp.__main__"]
    for heavy in ("argparse", "json", "pathlib", "importlib", "re", "dataclasses", "warnings"):
        assert heavy not in new, heavy
