"""Command-line overrides: ``--set KEY=VALUE`` and ``--guess SPEC``."""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from rollerblader_ocp.app import simulate
from rollerblader_ocp.cli import main
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.inputs import problem_file as rio
from tests.test_cli import write_small

ROOT = Path(__file__).resolve().parent.parent
FORWARD = ROOT / "problems" / "paper_forward.toml"


def file_sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize(
    ("item", "key", "value"),
    [
        ("ocp.horizon=1.5", "ocp.horizon", 1.5),
        ("ocp.intervals=20", "ocp.intervals", 20),
        ("bounds.gamma=[-0.6,0.6]", "bounds.gamma", [-0.6, 0.6]),
        ("bounds.gamma=[-0.6, 0.6]", "bounds.gamma", [-0.6, 0.6]),
        ('ipopt.mu_strategy="adaptive"', "ipopt.mu_strategy", "adaptive"),
        ("ipopt.mu_strategy=adaptive", "ipopt.mu_strategy", "adaptive"),  # a bare word
        ("ocp.model=reduced", "ocp.model", "reduced"),
        ("guess.candidates=gait:paper_forward", "guess.candidates", "gait:paper_forward"),
        ('guess.candidates=["straight"]', "guess.candidates", ["straight"]),
        ("x=true", "x", True),
        ("gait.d1.amplitude=0.03", "gait.d1.amplitude", 0.03),
        ("gait.d1={ offset = 0.1, period = 2.0 }", "gait.d1", {"offset": 0.1, "period": 2.0}),
        ("bounds.tau_gamma=[-inf, inf]", "bounds.tau_gamma", [-math.inf, math.inf]),
        ("  end.dx = 0.03   # a comment ", "end.dx", 0.03),
        ('description="a=b"', "description", "a=b"),  # split at the first "="
    ],
)
def test_values_are_toml(item, key, value):
    assert rio.parse_override(item) == (key, value)


@pytest.mark.parametrize(
    ("item", "fragment"),
    [
        ("ocp.horizon", "expected KEY=VALUE"),
        ("=1", "KEY a dotted path"),
        ("a..b=1", "KEY a dotted path"),
        (".a=1", "KEY a dotted path"),
        ("ocp.horizon[0]=1", "KEY a dotted path"),
        ('"ocp".horizon=1', "KEY a dotted path"),
        ("ocp.horizon=", "expected a TOML value"),
        ("ocp.horizon=1.5.", "expected a TOML value"),
        ("bounds.gamma=[-0.6,0.6", "expected a TOML value"),
        ("ocp.model=two words", "expected a TOML value"),
        ("ocp.horizon=1\nintervals = 2", "expected a single TOML value"),
        ("ocp.horizon=1\n[ocp]\nintervals = 2", "expected a single TOML value"),
        ("ocp.horizon=1979-05-27", "not a date or time"),
        ("ocp.horizon=[07:32:00]", "not a date or time"),
        ("x" * 201 + "=1", "KEY is 201 characters long; at most 200"),
        ("ocp.horizon=" + "1" * 10_001, "VALUE is 10001 characters long; at most 10000"),
        ("ocp.horizon=" + "[" * 40 + "]" * 40, "nested deeper than 32 levels"),
    ],
)
def test_bad_items_name_the_flag(item, fragment):
    with pytest.raises(InputError, match=r"^--set") as info:
        rio.parse_override(item)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_lengths_at_the_bounds_are_accepted():
    key = "k." * 99 + "kk"
    assert len(key) == 200 and rio.parse_override(f"{key}=1")[0] == key
    value = "[" + ",".join(["1"] * 4999) + "]"
    assert len(value) <= 10_000 and len(rio.parse_override(f"a={value}")[1]) == 4999


@pytest.mark.parametrize(
    ("items", "fragment"),
    [
        ([f"parameters.Ip={i}" for i in range(101)], "101 overrides given; at most 100"),
        (["ocp.horizon=1", "ocp.horizon=2"], "conflicts with --set ocp.horizon"),
        (["bounds=1", "bounds.gamma=[0,1]"], "--set bounds.gamma: conflicts with --set bounds"),
        (["bounds.gamma=[0,1]", "bounds={}"], "--set bounds: conflicts with --set bounds.gamma"),
    ],
)
def test_too_many_twice_or_nested_overrides_are_refused(items, fragment):
    with pytest.raises(InputError, match=r"^--set") as info:
        rio.parse_overrides(items)
    assert fragment in str(info.value)


def test_similar_prefixes_do_not_conflict():
    pairs = rio.parse_overrides(["bounds.gamma=[0, 1]", "bounds.gamma1=[0, 1]"])
    assert list(pairs) == ["bounds.gamma", "bounds.gamma1"]


def test_apply_returns_a_new_dict_and_creates_missing_tables():
    data = {"ocp": {"horizon": 1.0}, "end": {"dx": 0.02}}
    new = rio.apply_overrides(data, ["ocp.horizon=1.5", "bounds.tau_gamma=[-300,300]",
                                     "gait.d1.amplitude=0.03"], "f.toml")
    assert data == {"ocp": {"horizon": 1.0}, "end": {"dx": 0.02}}  # unchanged
    assert new == {"ocp": {"horizon": 1.5}, "end": {"dx": 0.02},
                   "bounds": {"tau_gamma": [-300, 300]}, "gait": {"d1": {"amplitude": 0.03}}}


@pytest.mark.parametrize("item", ["end.dx.y=1", "end.dx.y.z=1", "description.x=1"])
def test_a_key_inside_a_value_is_refused(item):
    data = {"description": "d", "end": {"dx": 0.02}}
    with pytest.raises(InputError, match=r"^--set .*f\.toml: key '(end\.dx|description)' is "
                                         r".*not a table"):
        rio.apply_overrides(data, [item], "f.toml")


def test_guesses_are_appended_once():
    data = {"guess": {"candidates": ["straight"]}}
    new, candidates = rio.append_guesses(data, ["gait:paper_forward", "straight",
                                                "result:results/x"], "f.toml")
    assert candidates == ["straight", "gait:paper_forward", "result:results/x"]
    assert new["guess"]["candidates"] == candidates and data["guess"]["candidates"] == ["straight"]
    # without [guess], the spec's default comes first
    assert rio.append_guesses({}, ["gait:x"], "f.toml")[1] == ["straight", "gait:x"]


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ({"guess": 3}, "key 'guess': expected a table"),
        ({"guess": {"candidates": "straight"}}, "key 'guess.candidates': expected an array"),
    ],
)
def test_guesses_need_a_candidate_array(data, fragment):
    with pytest.raises(InputError, match=r"^--guess: f\.toml") as info:
        rio.append_guesses(data, ["straight"], "f.toml")
    assert fragment in str(info.value)


def test_guess_bounds():
    with pytest.raises(InputError, match="--guess: 101 candidates given; at most 100"):
        rio.append_guesses({}, [f"gait:g{i}" for i in range(101)], "f.toml")
    with pytest.raises(InputError, match="--guess: SPEC is 10001 characters long"):
        rio.append_guesses({}, ["g" * 10_001], "f.toml")


def test_the_default_guesses_are_the_spec_default(tmp_path):
    path = write_small(tmp_path)
    path.write_text(path.read_text().replace('[guess]\ncandidates = ["straight"]\n', ""))
    problem, _ = rio.load_ocp_problem(rio.resolve(str(path)))
    assert problem.guesses == rio.DEFAULT_GUESSES
    source = rio.resolve(str(path), guesses=["gait:paper_forward"])
    problem, gaits = rio.load_ocp_problem(source)
    assert problem.guesses == ("straight", "gait:paper_forward") and "paper_forward" in gaits
    assert source.overrides == {"guess.candidates": ["straight", "gait:paper_forward"]}


def test_the_hash_covers_the_overrides_and_is_the_file_hash_without():
    plain = rio.resolve(str(FORWARD))
    assert plain.sha256 == plain.file_sha256 == file_sha(FORWARD) and plain.overrides == {}
    a = rio.resolve(str(FORWARD), overrides=["simulation.duration=0.5", "parameters.Ip=5"])
    b = rio.resolve(str(FORWARD), overrides=["parameters.Ip=5", "simulation.duration=0.5"])
    c = rio.resolve(str(FORWARD), overrides=["parameters.Ip=5.5", "simulation.duration=0.5"])
    assert a.file_sha256 == file_sha(FORWARD) != a.sha256
    assert a.sha256 == b.sha256 != c.sha256  # independent of the order, not of the values
    canonical = b'{"parameters.Ip":5,"simulation.duration":0.5}'
    assert a.sha256 == hashlib.sha256(FORWARD.read_bytes() + b"\0" + canonical).hexdigest()
    assert list(a.overrides) == ["simulation.duration", "parameters.Ip"]  # the order given
    assert a.data["simulation"]["duration"] == 0.5 and plain.data["simulation"]["duration"] == 1


def test_non_finite_values_are_recorded_as_strict_json():
    source = rio.resolve(str(FORWARD), overrides=["bounds.tau_gamma=[-inf, inf]", "x=nan"])
    recorded = rio.recorded_overrides(source)
    assert recorded == {"bounds.tau_gamma": ["-inf", "inf"], "x": "nan"}
    json.dumps(recorded, allow_nan=False)
    assert source.sha256 != rio.resolve(str(FORWARD), overrides=[
        'bounds.tau_gamma=["-inf", "inf"]', 'x="nan"']).sha256


@pytest.mark.parametrize(
    ("flags", "fragments"),
    [
        (["--set", "ocp.intervals=0"],
         ["key 'ocp.intervals': expected an integer in [1, ", "(from --set ocp.intervals)"]),
        (["--set", "ocp.intervals=1000000"],
         ["key 'ocp.intervals'", "exceeds the limit", "(from --set ocp.intervals)"]),
        (["--set", "ocp.horizn=1"], ["unknown key 'ocp.horizn'", "(from --set ocp.horizn)"]),
        (["--set", "ocp.transcription=pseudospectral"],
         ["key 'ocp.transcription': expected one of", "(from --set ocp.transcription)"]),
        (["--set", "end={dx=0.02, x=1.0}"], ["gives both a pose", "(with --set end)"]),
        (["--set", "ipopt.no_such_option=3"],
         ["key 'ipopt.no_such_option': refused", "(from --set ipopt.no_such_option)"]),
        (["--set", "end.dx.y=1"], ["--set end.dx.y:", "key 'end.dx' is 0.02, not a table"]),
        (["--set", "ocp.horizon=1.5."], ["--set ocp.horizon='1.5.': expected a TOML value"]),
        (["--guess", "gait:nope"], ["key 'guess.candidates'", "gait 'nope'", "(from --guess)"]),
        (["--set", "guess.candidates=[\"gait:nope\"]"],
         ["key 'guess.candidates'", "(from --set guess.candidates)"]),
    ],
)
def test_a_bad_override_exits_2_naming_the_file_and_key(tmp_path, capsys, flags, fragments):
    path = write_small(tmp_path)
    out = tmp_path / "res"
    assert main(["solve", str(path), *flags, "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err
    assert str(path) in err or "error: --set ocp.horizon=" in err  # the file, or the flag
    assert not out.exists()


def test_limits_apply_to_overrides_and_can_be_raised(tmp_path, capsys):
    path = write_small(tmp_path)
    argv = ["solve", str(path), "--set", "ocp.intervals=6000", "--quiet",
            "--out", str(tmp_path / "res")]
    assert main(argv) == 2
    assert "raise it with --limit intervals=N" in capsys.readouterr().err


def test_overrides_change_the_solve_and_are_recorded(tmp_path, capsys):
    path = write_small(tmp_path)
    out = tmp_path / "res"
    assert main(["solve", str(path), "--set", "end.dx=0.03", "--set", "ocp.intervals=8",
                 "--guess", "straight", "--json", "--quiet", "--no-animation",
                 "--out", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["verified"] and data["final"]["x"] == pytest.approx(0.03)
    assert data["nodes"] == 9
    assert data["overrides"] == {"end.dx": 0.03, "ocp.intervals": 8,
                                 "guess.candidates": ["straight"]}
    assert data["problem_file_sha256"] == file_sha(path) != data["problem_sha256"]
    assert data["problem_sha256"] == rio.resolve(
        str(path), overrides=["end.dx=0.03", "ocp.intervals=8"], guesses=["straight"]).sha256
    saved = json.loads((out / "solution.json").read_text())
    assert saved["overrides"] == data["overrides"]
    assert saved["problem_sha256"] == data["problem_sha256"]
    assert main(["plot", str(out), "--no-animation"]) == 0  # the result reads back


def test_simulate_with_overrides_and_without(tmp_path, capsys):
    assert main(["simulate", "paper_forward", "--set", "simulation.duration=0.5", "--json",
                 "--out", str(tmp_path / "half")]) == 0
    half = json.loads(capsys.readouterr().out)
    assert half["t"] == pytest.approx(0.5) and half["overrides"] == {"simulation.duration": 0.5}
    assert half["problem_file_sha256"] == file_sha(FORWARD) != half["problem_sha256"]
    assert json.loads((tmp_path / "half" / "simulation.json").read_text())["overrides"] == \
        {"simulation.duration": 0.5}
    # --duration is applied after the overrides
    report = simulate.simulate_problem("paper_forward", duration=0.25,
                                          overrides=["simulation.duration=0.5"],
                                          out=tmp_path / "quarter")
    assert report.result.t[-1] == pytest.approx(0.25)
    plain = simulate.simulate_problem("paper_forward", duration=0.25, out=tmp_path / "p")
    s = plain.summary
    assert s["problem_sha256"] == s["problem_file_sha256"] == file_sha(FORWARD)
    assert s["overrides"] == {}


def test_simulate_refuses_an_ocp_override(tmp_path, capsys):
    assert main(["simulate", "paper_forward", "--set", "ocp.horizon=1",
                 "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "use 'solve' (with --set ocp.horizon)" in err and not (tmp_path / "x").exists()


def test_subprocess_set(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "rollerblader_ocp.cli", "simulate", "paper_forward",
         "--set", "simulation.duration=0.25", "--set", "parameters.Ip=5", "--json",
         "--out", str(tmp_path / "o")], capture_output=True, text=True, cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["t"] == pytest.approx(0.25) and data["parameters"]["Ip"] == 5.0
    assert list(data["overrides"].items()) == [("simulation.duration", 0.25),
                                               ("parameters.Ip", 5)]
    proc = subprocess.run(
        [sys.executable, "-m", "rollerblader_ocp.cli", "simulate", "paper_forward",
         "--set", "parameters.Ip=-5", "--out", str(tmp_path / "bad")],
        capture_output=True, text=True, cwd=tmp_path,
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "key 'parameters.Ip'" in proc.stderr and "(from --set parameters.Ip)" in proc.stderr
