"""Problem-file parsing, validation and atomic result directories."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from rollerblader_ocp import io as rio
from rollerblader_ocp import results

ROOT = Path(__file__).resolve().parent.parent


def load(path: Path):
    return rio.load_gait_problem(rio.resolve(str(path)))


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
    assert fwd.gait.gamma1.amplitude == -0.8 and fwd.gait.gamma2.amplitude == 0.8
    assert rot.gait.gamma1.amplitude == 0.8
    assert fwd.gait.d1.phase == pytest.approx(1.5 * math.pi, abs=1e-14)
    r0, _, _ = fwd.gait.evaluate(0.0)
    assert r0 == pytest.approx([0.0, 0.1, 0.0, 0.1], abs=1e-15)  # paper's initial shape
    assert (fwd.g0, fwd.p0, fwd.duration) == ((0.0, 0.0, 0.0), 0.0, 1.0)
    assert fwd.params.as_dict() == {"m": 2.0, "M": 25.0, "Ic": 20.0, "Ip": 10.0, "b": 0.05}


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("p = 0.0 ", "# p removed ", "key 'initial.p': expected a number (missing)"),
        ("period = 1.0\nphase = 4.71", 'period = "one"\nphase = 4.71', "key 'gait.d1.period'"),
        ("duration = 1.0", "duration = -1.0", "key 'simulation.duration': expected a number > 0"),
        ("b = 0.05", "b = 0.05\nc = 1.0", "unknown key 'parameters.c'"),
        ("[gait.d2]", "[gait.d3]", "key 'gait.d2': expected a table"),
        ("theta = 0.0", "theta = true", "key 'initial.theta': expected a number, got True"),
        ("M = 25.0", "M = 0", "key 'parameters.M': expected a number > 0"),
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
    results.write_result(target, lambda d: (d / "a.txt").write_text("first"))
    with pytest.raises(RuntimeError):
        with results.atomic_directory(target) as d:
            (d / "a.txt").write_text("half")
            raise RuntimeError("interrupted")
    assert (target / "a.txt").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no temporary leftovers
    results.write_result(target, lambda d: (d / "b.txt").write_text("second"))
    assert sorted(p.name for p in target.iterdir()) == ["b.txt"]
