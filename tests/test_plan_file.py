"""Plan and library files: one line naming the file and the key, exit 2 (inputs.plan_file,
inputs.library_file, the plan and library commands)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from rollerblader_ocp.cli import main
from rollerblader_ocp.core.errors import ProblemFileError
from rollerblader_ocp.inputs.library_file import parse_library
from rollerblader_ocp.inputs.plan_file import parse_plan

PLAN = """
library = "snakeboard"
[goal]
x = 1.0
"""
LIBRARY = """
base = "snakeboard_forward"
[[primitive]]
name = "stride"
set = { "end.dx" = 0.5 }
"""


def _plan(text: str):
    return parse_plan(tomllib.loads(text), Path("p.toml"))


def _library(text: str):
    return parse_library(tomllib.loads(text), Path("l.toml"), lambda base: base)


def test_a_plan_file_gives_its_query_with_defaults():
    spec = _plan(PLAN + "[[keep_out]]\ncenter = [0.5, 0.1]\nradius = 0.1\nbody = 'all'\n")
    q = spec.query
    assert q.start == (0.0, 0.0, 0.0) and q.goal == (1.0, 0.0, 0.0)
    assert q.tolerance == (0.05, 0.1) and q.lattice == (0.02, 0.05) and q.cost == (1.0, 0.0)
    assert spec.keep_out[0].body == "all" and spec.refine


@pytest.mark.parametrize("extra, key", [
    ("colour = 1\n", "goal.colour"),
    ("[search]\nlattice = [1e-4, 0.05]\n", "search.lattice"),
    ("[search]\nbudget = 3000000\n", "search.budget"),
    ("[search]\neffort = 0.0\n", "search.effort"),
    ("[tolerance]\nposition = -1.0\n", "tolerance.position"),
    ("[[keep_out]]\nradius = 0.1\n", r"keep_out\[0\].center"),
    ("[refine]\nenabled = 'yes'\n", "refine.enabled"),
])
def test_a_bad_plan_file_is_refused_naming_the_key(extra, key):
    with pytest.raises(ProblemFileError, match=rf"p.toml: (unknown )?key '{key}'"):
        _plan(PLAN + extra)


def test_a_plan_without_a_goal_or_a_library_is_refused():
    with pytest.raises(ProblemFileError, match="key 'goal'"):
        _plan('library = "x"\n')
    with pytest.raises(ProblemFileError, match="key 'library'"):
        _plan("[goal]\nx = 1.0\n")


def test_a_library_file_lists_its_primitives_as_overrides_of_its_base():
    spec = _library('symmetries = ["mirror"]\n' + LIBRARY + '[set]\n"ocp.baseline" = ""\n')
    assert spec.base == "snakeboard_forward" and spec.primitives[0].name == "stride"
    assert spec.primitives[0].overrides == ['ocp.baseline=""', "end.dx=0.5"]


@pytest.mark.parametrize("text, key", [
    ('base = "snakeboard_forward"\n', "primitive"),                    # an empty library
    ('base = "snakeboard_forward"\nprimitive = []\n', "primitive"),
    (LIBRARY + '[[primitive]]\nname = "stride"\n', r"primitive\[1\].name"),  # twice
    ('symmetries = ["flip"]\n' + LIBRARY, "symmetries"),
    ('size = 1\n' + LIBRARY, "size"),
    (LIBRARY.replace('name = "stride"', 'name = "a b"'), r"primitive\[0\].name"),
])
def test_a_bad_library_file_is_refused_naming_the_key(text, key):
    with pytest.raises(ProblemFileError, match=rf"l.toml: (unknown )?key '{key}'"):
        _library(text)


@pytest.mark.parametrize("command", ["plan", "library"])
def test_an_unknown_plan_or_library_is_one_line_and_exit_2(command, capsys):
    assert main([command, "no_such_thing"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no such" in err[0] and "no_such_thing" in err[0]


def test_a_plan_naming_an_unknown_library_is_refused(tmp_path, capsys):
    plan = tmp_path / "p.toml"
    plan.write_text(PLAN.replace("snakeboard", "no_library"))
    assert main(["plan", str(plan), "--out", str(tmp_path / "out")]) == 2
    assert "no_library: no such library file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
