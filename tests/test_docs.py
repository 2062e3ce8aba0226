"""The documentation lists exactly what the code allows (it cannot drift)."""

from __future__ import annotations

import re
from dataclasses import fields
from pathlib import Path

import pytest

from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.ocp.ipopt_options import ALLOWED, REFUSED

DOCS = Path(__file__).resolve().parent.parent / "docs"


def table_names(text: str, heading: str) -> set[str]:
    part = text.split(heading, 1)[1].split("\n## ", 1)[0]
    return {line.split("`")[1] for line in part.splitlines() if line.startswith("| `")}


def test_ipopt_doc_lists_the_allow_list():
    text = (DOCS / "ipopt.md").read_text()
    assert table_names(text, "## Allowed") == set(ALLOWED)
    assert table_names(text, "## Refused") == set(REFUSED)
    for name, spec in ALLOWED.items():
        assert f"| `{name}` | {spec.describe()} |" in text


def test_limits_doc_lists_every_limit_with_its_default():
    text = (DOCS / "limits.md").read_text()
    defaults = Limits()
    for f in fields(Limits):
        assert f"| `{f.name}` | {getattr(defaults, f.name)} |" in text, f.name


def test_the_robot_tutorial_runs_as_written(tmp_path, monkeypatch, capsys):
    # every file of docs/robots.md's tutorial is written as shown and every command run
    import re
    import shlex

    from rollerblader_ocp.cli import main

    text = (DOCS / "robots.md").read_text().split("## Tutorial", 1)[1]
    for name, body in re.findall(r"<!-- file: (\S+) -->\n```toml\n(.*?)```", text, re.S):
        (tmp_path / name).write_text(body)
    commands = [line for block in re.findall(r"```sh\n(.*?)```", text, re.S)
                for line in block.splitlines() if line.startswith("rollerblader-ocp ")]
    assert len(commands) == 4 and (tmp_path / "scooter.toml").exists()
    monkeypatch.chdir(tmp_path)
    outputs = []
    for command in commands:
        assert main([*shlex.split(command)[1:], "--compile", "never"] if " solve " in command
                    else shlex.split(command)[1:]) == 0, command
        outputs.append(capsys.readouterr().out)
    assert "xi_x, psidot, steerdot (slaved: xi_y, xi_theta)" in outputs[0]
    assert "solved and verified" in outputs[2]
    assert "**STLC**" in outputs[3]
    assert (tmp_path / "forward" / "motion.png").exists()


@pytest.mark.slow
def test_the_readme_python_example_runs_as_written(tmp_path, capsys):
    # the README's only Python block, with its output directory moved into tmp_path
    readme = (DOCS.parent / "README.md").read_text()
    (block,) = re.findall(r"```python\n(.*?)```", readme, flags=re.S)
    assert 'out="/tmp/snakeboard_forward"' in block
    code = block.replace('out="/tmp/snakeboard_forward"', f'out="{tmp_path / "sb"}"')
    exec(compile(code, "README.md", "exec"), {})  # noqa: S102 - our own documentation
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("True 0.84343139")  # the committed optimum, 0.8434313912
    assert printed[-1] == "STLC"
    assert (tmp_path / "sb" / "solution.json").is_file()
