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


@pytest.fixture(scope="module")
def saved_optimum(tmp_path_factory):
    """One small solve to corrupt (module scope: solved once)."""
    import contextlib
    import io

    where = tmp_path_factory.mktemp("warm")
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["solve", str(write_small(where)), "--json", "--quiet", "--no-animation",
                     "--out", str(where / "a")]) == 0
    return where


def corrupt(saved, tmp_path, what: str):
    import shutil

    result = tmp_path / "bad"
    shutil.copytree(saved / "a", result)
    if what == "cost":
        summary = json.loads((result / "solution.json").read_text())
        summary["cost"] = float("nan")
        (result / "solution.json").write_text(json.dumps(summary))  # writes NaN
        return result
    path = result / "trajectory.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    row = lines[3].split(",")
    row[header.index("f_d1")] = what
    lines[3] = ",".join(row)
    path.write_text("\n".join(lines) + "\n")
    return result


@pytest.mark.parametrize("what, names", [
    ("nan", ("trajectory.csv", "column 'f_d1'", "row 3")),
    ("inf", ("trajectory.csv", "column 'f_d1'")),
    ("-inf", ("trajectory.csv", "column 'f_d1'")),
    ("cost", ("solution.json", "key 'cost'")),
])
def test_a_non_finite_input_or_cost_in_a_warm_start_is_refused_before_any_solve(
        saved_optimum, tmp_path, capsys, monkeypatch, what, names):
    """Issue 28: NaN or inf in the inputs column or "cost": NaN ran and failed in Ipopt
    (Invalid_Number_Detected); now it is refused like NaN in q, one line, exit 2."""
    from rollerblader_ocp.ocp import transcription

    result = corrupt(saved_optimum, tmp_path, what)
    monkeypatch.setattr(transcription.IpoptNlp, "solve",
                        lambda *a, **k: pytest.fail("solved with a corrupt warm start"))
    code = main(["solve", str(write_small(tmp_path)), "--quiet", "--no-animation",
                 "--out", str(tmp_path / "x"), "--set",
                 f'guess.candidates=["result:{result}"]'])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert "guess 'result:" in err and all(n in err for n in names), err
    assert not (tmp_path / "x").exists()
