"""A plan file: a library, a start and a goal pose, keep-out disks and the search's settings."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.files.table import Table
from rollerblader_ocp.inputs.ocp_file import keep_out_disks
from rollerblader_ocp.ocp.constraint import KeepOut
from rollerblader_ocp.planning.search import Query

MIN_LATTICE = (1e-3, 1e-3)
"""Finest lattice [m, rad]: a finer one merges almost nothing, and the search then grows with
its budget alone."""
MAX_BUDGET = 2_000_000
"""Most nodes a search may expand (each holds a pose and a parent: about 200 bytes)."""


@dataclass(frozen=True)
class PlanSpec:
    """A parsed plan file: the library's name, the query (disks without their bodies
    resolved), the disks as :class:`KeepOut` and whether to refine."""

    name: str
    path: Path
    library: str
    query: Query
    keep_out: tuple[KeepOut, ...]
    refine: bool = True
    description: str = ""


def _pose(root: Table, key: str, required: bool) -> tuple[float, float, float]:
    table = root.table(key, required=required)
    if table is None:
        return (0.0, 0.0, 0.0)
    pose = tuple(table.number(k, 0.0) for k in ("x", "y", "theta"))
    if required and not any(table.has(k) for k in ("x", "y", "theta")):
        raise table.fail("x", "a pose x, y, theta (missing)")
    if abs(pose[2]) > 4 * math.pi:
        raise table.fail("theta", "a heading within [-4 pi, 4 pi] rad", pose[2])
    table.finish()
    return pose


def _search(root: Table) -> dict:
    table = root.table("search", required=False) or Table(root.source, {}, "search.")
    lattice = table.numbers("lattice", 2, (0.02, 0.05))
    if not all(v >= lo for v, lo in zip(lattice, MIN_LATTICE, strict=True)):
        raise table.fail("lattice", f"[position, heading] of at least {MIN_LATTICE[0]:g} m and "
                         f"{MIN_LATTICE[1]:g} rad (a finer lattice merges nothing)", list(lattice))
    budget = table.integer("budget", 200000)
    if budget > MAX_BUDGET:
        raise table.fail("budget", f"at most {MAX_BUDGET} expanded nodes", budget)
    cost = (table.number("effort", 1.0, lo=0.0), table.number("time", 0.0, lo=0.0))
    if max(cost) == 0.0:
        raise table.fail("effort", "weights of effort and time >= 0, not both zero", list(cost))
    table.finish()
    return {"lattice": lattice, "budget": budget, "cost": cost}


def parse_plan(data: dict, path: Path) -> PlanSpec:
    """The :class:`PlanSpec` of a parsed plan file.

    Raises
    ------
    ProblemFileError
        Unknown, missing or ill-typed keys, naming the file and the key.
    """
    root = Table(path, data)
    description = root.string("description", "")
    library = root.string("library")
    start, goal = _pose(root, "start", False), _pose(root, "goal", True)
    tol = root.table("tolerance", required=False) or Table(path, {}, "tolerance.")
    tolerance = (tol.number("position", 0.05, lo=1e-6), tol.number("heading", 0.1, lo=1e-6))
    tol.finish()
    search = _search(root)
    keep_out = keep_out_disks(root, None)  # bodies checked against the library's robot
    refine = root.table("refine", required=False)
    enabled = True
    if refine is not None:
        enabled = refine.boolean("enabled", True)
        refine.finish()
    root.finish()
    try:
        query = Query(start, goal, tolerance, (), search["lattice"], search["cost"],
                      search["budget"])
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    return PlanSpec(path.stem, path, library, query, keep_out, enabled, description)


__all__ = ["MAX_BUDGET", "MIN_LATTICE", "PlanSpec", "parse_plan"]
