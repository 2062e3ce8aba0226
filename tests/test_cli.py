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
        (["simulate", "paper_forward", "--duration", "-2"], "--duration: expected a number > 0"),
        (["simulate"], "the following arguments are required"),
        (["frobnicate"], "invalid choice"),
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
    assert "singular set" in err and err.count("\n") == 1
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
