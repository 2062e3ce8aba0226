"""OCP problem files: parsed TOML (a dictionary) to :class:`OcpProblem`.

No file access here: named gaits are obtained through the ``load_gait`` callable
that the I/O layer provides.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from rollerblader_ocp.model.full import U_NAMES
from rollerblader_ocp.ocp.problem import (
    MODELS,
    SHAPE_NAMES,
    TRANSCRIPTIONS,
    BoundaryState,
    Bounds,
    OcpProblem,
)
from rollerblader_ocp.schema import ProblemFileError, Table, read_parameters
from rollerblader_ocp.simulation import GaitProblem, gait_state

GaitLoader = Callable[[str], GaitProblem]

DEFAULT_SHAPE_BOUNDS = ((-0.8, 0.8), (0.1, 0.15), (-0.8, 0.8), (0.1, 0.15))
FREE = (-math.inf, math.inf)


def _gait_boundary(table: Table, load_gait: GaitLoader) -> BoundaryState:
    name = table.string("gait")
    time = table.number("time", lo=0.0)
    gait = load_gait(name)
    q, qdot = gait_state(gait, time)
    return BoundaryState(tuple(q), tuple(qdot), f"gait {name} at t = {time:g} s")


def _start(root: Table, load_gait: GaitLoader) -> BoundaryState:
    table = root.table("start")
    kind = table.string("kind", "rest", choices=("rest", "gait"))
    if kind == "gait":
        state = _gait_boundary(table, load_gait)
    else:
        pose = [table.number(k, 0.0) for k in ("x", "y", "theta")]
        shape = [table.number(k) for k in SHAPE_NAMES]
        state = BoundaryState((*pose, *shape), origin="rest")
    table.finish()
    return state


def _end(root: Table, start: BoundaryState, load_gait: GaitLoader) -> BoundaryState:
    table = root.table("end")
    kind = table.string("kind", "rest", choices=("rest", "gait"))
    if kind == "gait":
        state = _gait_boundary(table, load_gait)
        table.finish()
        return state
    absolute = any(table.has(k) for k in ("x", "y", "theta"))
    relative = any(table.has(k) for k in ("dx", "dy", "dtheta"))
    if absolute and relative:
        raise ProblemFileError(
            f"{table.source}: [end] gives both a pose (x, y, theta) and a displacement "
            "(dx, dy, dtheta); use one"
        )
    x0, y0, th0 = start.q[:3]
    if relative:
        dx, dy, dth = (table.number(k, 0.0) for k in ("dx", "dy", "dtheta"))
        pose = (x0 + math.cos(th0) * dx - math.sin(th0) * dy,
                y0 + math.sin(th0) * dx + math.cos(th0) * dy, th0 + dth)
        origin = f"rest, displaced by ({dx:g}, {dy:g}, {dth:g}) in the start's body frame"
    else:
        pose = tuple(table.number(k, v) for k, v in zip(("x", "y", "theta"), (x0, y0, th0),
                                                       strict=True))
        origin = "rest"
    shape = tuple(table.number(k, v) for k, v in zip(SHAPE_NAMES, start.q[3:], strict=True))
    table.finish()
    return BoundaryState((*pose, *shape), origin=origin)


def _bounds(root: Table) -> Bounds:
    table = root.table("bounds", required=False)
    if table is None:
        return Bounds(DEFAULT_SHAPE_BOUNDS, (FREE,) * 4)

    def channel(name: str, family: str, default):
        if table.has(name) and table.has(family):
            raise ProblemFileError(f"{table.source}: [bounds] sets both '{family}' and '{name}'")
        return table.interval(name, table.interval(family, default))

    shape = tuple(channel(n, n.rstrip("12"), d)
                  for n, d in zip(SHAPE_NAMES, DEFAULT_SHAPE_BOUNDS, strict=True))
    inputs = tuple(channel(n, n.rstrip("12"), FREE) for n in U_NAMES)
    table.finish()
    return Bounds(shape, inputs)


def ocp_problem(name: str, path: Path, data: dict, load_gait: GaitLoader) -> OcpProblem:
    """Build an :class:`OcpProblem` from a parsed OCP file.

    Parameters
    ----------
    name : str
        Problem name.
    path : Path
        The file (for messages only).
    data : dict
        Parsed TOML.
    load_gait : callable
        ``name -> GaitProblem`` for gaits referenced by ``[start]``, ``[end]``,
        ``[guess]`` and ``[ocp] baseline``.

    Raises
    ------
    ProblemFileError
        Missing, unknown, ill-typed or inconsistent keys.
    """
    root = Table(path, data)
    if "ocp" not in data:
        raise ProblemFileError(f"{path}: not an optimal-control problem (no [ocp] table)")
    description = root.string("description", "")
    ocp = root.table("ocp")
    model = ocp.string("model", "full", choices=MODELS)
    horizon = ocp.number("horizon", positive=True)
    intervals = ocp.integer("intervals", 50)
    steps = ocp.integer("steps_per_interval", 2)
    baseline = ocp.string("baseline", "") or None
    transcription = ocp.string("transcription", "multiple_shooting", choices=TRANSCRIPTIONS)
    degree = ocp.integer("collocation_degree", 3)
    ocp.finish()
    params = read_parameters(root)
    start = _start(root, load_gait)
    end = _end(root, start, load_gait)
    bounds = _bounds(root)
    cost = root.table("cost", required=False)
    weights = (1.0, 1.0, 1.0, 1.0)
    if cost is not None:
        weights = cost.numbers("weights", 4, weights)
        if min(weights) < 0 or max(weights) == 0:
            raise cost.fail("weights", "4 numbers >= 0, not all zero", list(weights))
        cost.finish()
    guess = root.table("guess", required=False)
    guesses = ("straight",)
    if guess is not None:
        guesses = guess.strings("candidates", guesses)
        for g in guesses:
            if g != "straight" and not g.startswith("gait:"):
                raise guess.fail("candidates", "entries 'straight' or 'gait:<name>'", g)
        guess.finish()
    ipopt_table = root.table("ipopt", required=False)
    ipopt = ipopt_table.scalars() if ipopt_table is not None else ()
    root.finish()
    for g in guesses:
        if g.startswith("gait:"):
            load_gait(g.removeprefix("gait:"))  # fail early on an unknown gait
    if baseline is not None:
        load_gait(baseline)
    try:
        return OcpProblem(
            name=name, start=start, end=end, horizon=horizon, intervals=intervals,
            steps_per_interval=steps, model=model, bounds=bounds, weights=weights,
            guesses=guesses, ipopt=ipopt, params=params, description=description,
            baseline=baseline, transcription=transcription, collocation_degree=degree,
        )
    except ValueError as exc:
        raise ProblemFileError(f"{path}: {exc}") from None
