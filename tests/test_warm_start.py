"""Warm starts from a saved result (guess "result:<dir>")."""

from __future__ import annotations

import json

import pytest

from rollerblader_ocp.cli import main
from tests.test_cli import write_small


def solve_json(capsys, argv) -> dict:
    code = main(["solve", *argv, "--json", "--quiet", "--no-animation"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0, data.get("reason")
    return data


def test_warm_start_from_the_own_optimum_converges_in_at_most_3_iterations(tmp_path, capsys):
    path = write_small(tmp_path)
    first = solve_json(capsys, [str(path), "--out", str(tmp_path / "a")])
    assert (tmp_path / "a" / "warm_start.json").is_file()
    again = solve_json(capsys, [str(path), "--out", str(tmp_path / "b"),
                                "--set", f'guess.candidates=["result:{tmp_path / "a"}"]'])
    assert again["guess"] == f"result:{tmp_path / 'a'}"
    assert again["iterations"] <= 3 < first["iterations"]
    assert again["cost"] == pytest.approx(first["cost"], rel=1e-9)


def test_warm_start_onto_a_finer_grid_resamples_the_saved_optimum(tmp_path, capsys):
    path = write_small(tmp_path)
    first = solve_json(capsys, [str(path), "--out", str(tmp_path / "a")])
    finer = solve_json(capsys, [str(path), "--out", str(tmp_path / "c"),
                                "--set", "ocp.intervals=20",
                                "--set", f'guess.candidates=["result:{tmp_path / "a"}"]'])
    assert finer["nodes"] == 21 and finer["verified"]
    # the same motion on a finer grid (N = 10 -> 20 moves this optimum by about 6 %)
    assert finer["cost"] == pytest.approx(first["cost"], rel=0.1)
    assert finer["iterations"] < first["iterations"]


def test_a_bad_result_guess_is_refused(tmp_path, capsys):
    path = write_small(tmp_path)
    assert main(["solve", str(path), "--quiet", "--out", str(tmp_path / "x"),
                 "--set", f'guess.candidates=["result:{tmp_path / "nowhere"}"]']) == 2
    err = capsys.readouterr().err
    assert "guess 'result:" in err and err.count("\n") == 1
