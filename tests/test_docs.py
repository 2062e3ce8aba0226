"""The documentation lists exactly what the code allows (it cannot drift)."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

from rollerblader_ocp.limits import Limits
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
