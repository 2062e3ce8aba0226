"""Problem-file reading (bounded, regular files only), parsing and validation."""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from pathlib import Path

import pytest

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.files import locations, reader
from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.results import directory as results

ROOT = Path(__file__).resolve().parent.parent


def load(path: Path):
    return rio.load_simulation(rio.resolve(str(path)))


def edited(tmp_path: Path, old: str, new: str, name: str = "edited.toml") -> Path:
    text = (ROOT / "problems" / "paper_forward.toml").read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


def test_named_paper_problems_have_the_paper_values():
    fwd = load(ROOT / "problems" / "paper_forward.toml")
    rot = load(ROOT / "problems" / "paper_rotary.toml")
    assert fwd.gait.symmetry() == "symmetric" and rot.gait.symmetry() == "antisymmetric"
    assert fwd.gait.channel("gamma1").amplitude == -0.8
    assert fwd.gait.channel("gamma2").amplitude == 0.8
    assert rot.gait.channel("gamma1").amplitude == 0.8
    assert fwd.gait.channel("d1").phase == pytest.approx(1.5 * math.pi, abs=1e-14)
    r0, _, _ = fwd.gait.evaluate(0.0)
    assert r0 == pytest.approx([0.0, 0.1, 0.0, 0.1], abs=1e-15)  # paper's initial shape
    assert (fwd.g0, fwd.p0, fwd.duration) == ((0.0, 0.0, 0.0), 0.0, 1.0)
    assert dict(fwd.robot.parameters) == {"m": 2.0, "M": 25.0, "Ic": 20.0, "Ip": 10.0,
                                          "b": 0.05, "c_roll": 0.0}  # the paper: frictionless
    assert fwd.robot.name == "rollerblader"


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("p = 0.0 ", "p = false ", "key 'initial.p': expected a number"),
        ("period = 1.0\nphase = 4.71", 'period = "one"\nphase = 4.71', "key 'gait.d1.period'"),
        ("duration = 1.0", "duration = -1.0", "key 'simulation.duration': expected a number > 0"),
        ("b = 0.05", "b = 0.05\nc = 1.0", "robot 'rollerblader' has no parameter 'c'"),
        ("[gait.d2]", "[gait.d3]", "key 'gait.d2': expected a table"),
        ("theta = 0.0", "theta = true", "key 'initial.theta': expected a number, got True"),
        ("M = 25.0", "M = 0", "[parameters]: robot 'rollerblader': the body mass must be > 0"),
        ("x = 0.0", "x = [0.0]", "key 'initial.x': expected a number"),
    ],
)
def test_bad_files_name_file_and_key(tmp_path, old, new, message):
    path = edited(tmp_path, old, new)
    with pytest.raises(rio.ProblemFileError) as info:
        load(path)
    text = str(info.value)
    assert message in text and str(path) in text and "\n" not in text


def test_invalid_toml_and_unknown_name(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("[simulation\nduration = 1")
    with pytest.raises(rio.ProblemFileError, match="not valid TOML"):
        rio.resolve(str(bad))
    with pytest.raises(rio.ProblemFileError, match=r"unknown problem 'nope' \(known: .*paper_"):
        rio.resolve("nope")
    with pytest.raises(rio.ProblemFileError, match="no such problem file"):
        rio.resolve(str(tmp_path / "missing.toml"))


def test_atomic_directory_keeps_old_result_on_failure(tmp_path):
    target = tmp_path / "res"
    with results.atomic_directory(target) as d:
        (d / "a.txt").write_text("first")
    with pytest.raises(RuntimeError):
        with results.atomic_directory(target) as d:
            (d / "a.txt").write_text("half")
            raise RuntimeError("interrupted")
    assert (target / "a.txt").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no temporary leftovers
    with results.atomic_directory(target) as d:
        (d / "b.txt").write_text("second")
    assert "a.txt" not in {p.name for p in target.iterdir()}
    assert (target / "b.txt").read_text() == "second"


# --- bounded reading --------------------------------------------------------------------


def refused(call, *args) -> str:
    """The message of the InputError that ``call(*args)`` raises (one line)."""
    with pytest.raises(InputError) as info:
        call(*args)
    text = str(info.value)
    assert "\n" not in text and len(text) < 400
    return text


@pytest.mark.parametrize("name", [f.name for f in sorted((ROOT / "problems").glob("*.toml"))])
def test_shipped_problems_still_load(name):
    source = rio.resolve(str(ROOT / "problems" / name))
    raw = (ROOT / "problems" / name).read_bytes()
    assert source.sha256 == hashlib.sha256(raw).hexdigest()
    if rio.problem_kind(source) == "ocp":
        problem, _ = rio.load_ocp_problem(source)
        assert problem.ipopt == (("mu_strategy", "adaptive"),)
    else:
        rio.load_simulation(source)


def test_fifo_problem_file_is_refused_at_once(tmp_path):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    start = time.monotonic()
    text = refused(rio.resolve, str(fifo))
    assert str(fifo) in text and "not a regular file (a FIFO)" in text
    text = refused(reader.read_bounded_text, fifo, 100, "solution file")
    assert "solution file is not a regular file" in text
    assert time.monotonic() - start < 1.0


def test_directories_and_devices_are_refused(tmp_path):
    assert "(a directory)" in refused(reader.read_bounded_text, tmp_path, 100, "problem file")
    assert "(a device)" in refused(reader.read_bounded_text, "/dev/zero", 100, "problem file")
    assert "cannot read" in refused(reader.read_bounded_text, tmp_path / "none", 100, "file")


def test_oversized_file_is_refused_naming_the_limit(tmp_path):
    big = tmp_path / "big.toml"
    big.write_bytes(b"# padding\n" * 200_000)  # 2 MB
    text = refused(rio.resolve, str(big))
    assert isinstance(_error(rio.resolve, str(big)), rio.ProblemFileError)
    assert str(big) in text and "1048576 bytes" in text and "--limit file_bytes=N" in text
    assert reader.read_bounded_text(big, 3 << 20, "file").startswith("# padding")
    exact = tmp_path / "exact.txt"
    exact.write_bytes(b"x" * 100)
    assert reader.read_bounded_text(exact, 100, "file") == "x" * 100
    assert "larger than 99 bytes" in refused(reader.read_bounded_text, exact, 99, "file")


def test_non_utf8_file_is_refused(tmp_path):
    bad = tmp_path / "latin.toml"
    bad.write_bytes(b"description = '\xe9'\n")
    assert "not UTF-8" in refused(rio.resolve, str(bad))


def _error(call, *args) -> Exception:
    with pytest.raises(InputError) as info:
        call(*args)
    return info.value


@pytest.mark.parametrize("text", [
    "a = " + "[" * 900 + "]" * 900,
    "a = " + "{b = " * 900 + "1" + "}" * 900,
    "[x]\na = 1\nb = " + "[" * 33 + "]" * 33,
])
def test_deep_nesting_is_refused_before_parsing(tmp_path, text):
    path = tmp_path / "deep.toml"
    path.write_text(text)
    message = refused(rio.resolve, str(path))
    assert str(path) in message and "nested deeper than 32" in message
    assert "--limit nesting=N" in message


def test_deep_dotted_tables_are_refused_after_parsing(tmp_path):
    path = tmp_path / "dotted.toml"
    path.write_text("a" + ".a" * 100 + " = 1\n")
    assert "tables nested deeper than 32" in refused(rio.resolve, str(path))


def test_nesting_scan_skips_strings_and_comments():
    brackets = "[" * 100
    text = (f'a = "{brackets}\\" {brackets}"\nb = \'{brackets}\'\n# {brackets}\n'
            f'c = """\n{brackets}\n"""\nd = \'\'\'{brackets}\'\'\'\ne = [[1], [2]]\n')
    reader.check_nesting(text, 2, "t.toml")
    assert "line 8" in refused(reader.check_nesting, text, 1, "t.toml")  # e = [[1], ...]
    reader.check_nesting(json.dumps({"k": ["]]]" + brackets, {"x": [1]}]}), 4, "s.json")
    assert "s.json" in refused(reader.check_nesting, "[" * 33 + "]" * 33, 32, "s.json")
    reader.check_nesting("[" * 32 + "]" * 32, 32, "s.json")


def test_problems_env_must_be_a_directory(tmp_path, monkeypatch):
    monkeypatch.setenv(locations.PROBLEMS_ENV, str(tmp_path / "missing"))
    text = refused(rio.resolve, "paper_forward")
    assert text == f"ROLLERBLADER_PROBLEMS={tmp_path / 'missing'}: not a directory"
    afile = tmp_path / "file"
    afile.write_text("")
    monkeypatch.setenv(locations.PROBLEMS_ENV, str(afile))
    assert "not a directory" in refused(locations.named_problems)


@pytest.mark.parametrize("name", ["x" * 300, "x" * 101, "a b", "caf\u00e9", "semi;colon"])
def test_bad_problem_names_are_refused(tmp_path, name):
    text = refused(rio.resolve, name)
    assert "problem name" in text
    assert "problem name" in refused(rio.resolve, str(tmp_path / f"{name}.toml"))


def test_long_valid_names_still_resolve(tmp_path):
    name = "a" * 100
    path = tmp_path / f"{name}.toml"
    path.write_text((ROOT / "problems" / "paper_forward.toml").read_text())
    assert rio.resolve(str(path)).name == name
