"""A library file: the motion primitives of one robot, posed as overrides of a base OCP."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rollerblader_ocp.core.errors import ProblemFileError
from rollerblader_ocp.files.locations import NAME_PATTERN
from rollerblader_ocp.files.table import Table
from rollerblader_ocp.files.toml_text import toml_value
from rollerblader_ocp.planning.symmetry import SYMMETRIES

MAX_PRIMITIVES = 64
"""Most primitives a library may list (each is a solve)."""


@dataclass(frozen=True)
class PrimitiveSpec:
    """One primitive: its name and its ``(dotted key, value)`` changes of the base problem."""

    name: str
    values: tuple[tuple[str, object], ...]

    @property
    def overrides(self) -> list[str]:
        """The changes as ``--set`` items."""
        return [f"{k}={toml_value(v)}" for k, v in self.values]


@dataclass(frozen=True)
class LibrarySpec:
    """A parsed library file.

    Attributes
    ----------
    name : str
        The library's name (the file stem).
    path : Path
        The file.
    base : str
        The base OCP (a problem name, or an absolute path): every primitive is that problem
        with its overrides; its ``[start]`` shape is the home shape every primitive starts
        and ends at, at rest.
    primitives : tuple of PrimitiveSpec
        What to solve.
    symmetries : tuple of str
        Images derived from each solved primitive (``"mirror"``, ``"reversal"``), each kept
        only if its own re-simulation verifies.
    description : str
        One line.
    """

    name: str
    path: Path
    base: str
    primitives: tuple[PrimitiveSpec, ...]
    symmetries: tuple[str, ...] = ()
    description: str = ""


def _items(table: Table, key: str) -> tuple[tuple[str, object], ...]:
    """A table of ``"dotted.key" = value`` as pairs."""
    sub = table.table(key, required=False)
    if sub is None:
        return ()
    return tuple(sub.data.items())


def parse_library(data: dict, path: Path, base_of) -> LibrarySpec:
    """The :class:`LibrarySpec` of a parsed library file; ``base_of(base)`` resolves the base
    problem's name against the file.

    Raises
    ------
    ProblemFileError
        Unknown, missing or ill-typed keys, naming the file and the key.
    """
    root = Table(path, data)
    description = root.string("description", "")
    base = root.string("base")
    symmetries = root.data.get("symmetries", [])
    root.used.add("symmetries")
    if not isinstance(symmetries, list) or not set(symmetries) <= set(SYMMETRIES) or \
            len(set(symmetries)) != len(symmetries):
        raise root.fail("symmetries", f"a list of distinct names of {', '.join(SYMMETRIES)}",
                        symmetries)
    common = _items(root, "set")
    root.used.add("primitive")
    items = data.get("primitive")
    if not isinstance(items, list) or not items or not all(isinstance(i, dict) for i in items):
        raise root.fail("primitive", "an array of tables [[primitive]] (at least one)", items)
    if len(items) > MAX_PRIMITIVES:
        raise root.fail("primitive", f"at most {MAX_PRIMITIVES} primitives", len(items))
    primitives = []
    for k, item in enumerate(items):
        table = Table(path, item, f"primitive[{k}].")
        name = table.string("name")
        if not NAME_PATTERN.fullmatch(name) or any(p.name == name for p in primitives):
            raise table.fail("name", "a new name of letters, digits, '_' and '-'", name)
        primitives.append(PrimitiveSpec(name, common + _items(table, "set")))
        table.finish()
    root.finish()
    try:
        resolved = base_of(base)
    except ProblemFileError as exc:
        raise root.fail("base", f"an OCP problem ({exc})", base) from None
    return LibrarySpec(path.stem, path, resolved, tuple(primitives), tuple(symmetries),
                       description)


__all__ = ["MAX_PRIMITIVES", "LibrarySpec", "PrimitiveSpec", "parse_library"]
