"""OCP problem files: parsed TOML (a dictionary) to :class:`OcpProblem`.

No file access here: named gaits are obtained through the ``load_gait`` callable
that the I/O layer provides.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from rollerblader_ocp.core.errors import InputError, ProblemFileError
from rollerblader_ocp.core.limits import MIN_DURATION_S
from rollerblader_ocp.files.table import Table
from rollerblader_ocp.inputs.robot_tables import (
    robot_bounds,
    robot_end,
    robot_gait,
    robot_start,
)
from rollerblader_ocp.motion.simulation import SimulationProblem
from rollerblader_ocp.ocp.baseline import check_shape_period
from rollerblader_ocp.ocp.constraint import KeepOut, body_names
from rollerblader_ocp.ocp.ipopt_options import check_ipopt_options
from rollerblader_ocp.ocp.method import MAX_REFINEMENTS, TRANSCRIPTIONS, MethodSpec
from rollerblader_ocp.ocp.objective import Effort, InputRate, Term, Time
from rollerblader_ocp.ocp.problem import (
    MODELS,
    BoundaryState,
    GaitBoundary,
    OcpProblem,
    PeriodicStart,
    is_guess,
)
from rollerblader_ocp.ocp.tolerance import RANGES, Tolerances
from rollerblader_ocp.robot import registry
from rollerblader_ocp.robot.description import (
    RobotDescription,
)
from rollerblader_ocp.robot.schema import problem_robot

GaitLoader = Callable[[str], SimulationProblem]
RobotLoader = Callable[[str], RobotDescription]
Boundary = BoundaryState | GaitBoundary



def _check_period(table: Table, key: str, gait: SimulationProblem, period: float) -> None:
    """A gait used for a steady cycle must have a shape that repeats after ``period``."""
    try:
        check_shape_period(gait, period)
    except InputError as exc:
        raise table.fail(key, f"a gait whose shape repeats after the period: {exc}") from None


def _ocp_settings(root: Table) -> dict:
    """The ``[ocp]`` table as :class:`OcpProblem` keyword arguments."""
    ocp = root.table("ocp")
    horizon, bounds = _horizon(ocp)
    model = ocp.string("model", "full", choices=MODELS)
    intervals = ocp.integer("intervals", 50)
    steps = ocp.integer("steps_per_interval", 2)
    baseline = ocp.string("baseline", "") or None
    method = MethodSpec(
        transcription=ocp.string("transcription", "multiple_shooting", choices=TRANSCRIPTIONS),
        intervals=intervals, steps_per_interval=steps,
        collocation_degree=ocp.integer("collocation_degree", 3),
        refinements=_refinements(ocp),
    )
    ocp.finish()
    return {"model": model, "horizon": horizon, "horizon_bounds": bounds, "baseline": baseline,
            "method": method}


def _refinements(ocp: Table) -> int:
    """``refinements``: the most mesh-refinement rounds, 0 (off) to ``MAX_REFINEMENTS``."""
    value = ocp.integer("refinements", 3, minimum=0)
    if value > MAX_REFINEMENTS:
        raise ocp.fail("refinements", f"an integer in [0, {MAX_REFINEMENTS}] (each round "
                       "doubles the grid)", value)
    return value


def _horizon(ocp: Table) -> tuple[float, tuple[float, float] | None]:
    """``horizon = T`` (fixed) or ``horizon = [lo, hi]`` (free, guessed at ``horizon_guess``,
    by default the middle of the range)."""
    if isinstance(ocp.data.get("horizon"), list):
        lo, hi = ocp.interval("horizon", (1.0, 1.0))
        if not (MIN_DURATION_S <= lo <= hi and hi < float("inf")):
            raise ocp.fail("horizon", f"a range [lo, hi] with {MIN_DURATION_S:g} s <= lo <= hi "
                           "< inf", [lo, hi])
        guess = ocp.number("horizon_guess", 0.5 * (lo + hi), lo=lo, hi=hi)
        return guess, (lo, hi)
    horizon = ocp.number("horizon", positive=True)
    if horizon < MIN_DURATION_S:
        raise ocp.fail("horizon", f"a horizon >= {MIN_DURATION_S:g} s", horizon)
    if ocp.has("horizon_guess"):
        raise ocp.fail("horizon_guess", "no guess with a fixed horizon (use horizon = [lo, hi])")
    return horizon, None


def _cost(root: Table, nu: int = 4) -> tuple[tuple[float, ...], tuple[Term, ...] | None]:
    """``[cost]``: ``weights`` (the effort's W, one per input), ``time`` and ``input_rate``.

    Only ``weights`` (or no ``[cost]``) means the effort alone, as before.
    """
    cost = root.table("cost", required=False)
    weights = (1.0,) * nu
    if cost is None:
        return weights, None
    weights = cost.numbers("weights", nu, weights)
    if min(weights) < 0 or max(weights) == 0:
        raise cost.fail("weights", f"{nu} numbers >= 0, not all zero", list(weights))
    extra = [k for k in ("time", "input_rate") if cost.has(k)]
    terms: list[Term] = [Effort(weights)] if cost.has("weights") or not extra else []
    if cost.has("time"):
        terms.append(Time(cost.number("time", lo=0.0)))
    if cost.has("input_rate"):
        terms.append(InputRate(cost.number("input_rate", lo=0.0)))
    cost.finish()
    return weights, (tuple(terms) if extra else None)


def _keep_out_bodies(robot: RobotDescription) -> tuple[str, ...]:
    """The names a ``keep_out`` body may take on the problem's robot, the default first."""
    return body_names(tuple((c.name, c.kind) for c in robot.contacts))


def keep_out_disks(root: Table, bodies: tuple[str, ...] | None) -> tuple[KeepOut, ...]:
    """``[[keep_out]]`` disks: ``center = [x, y]``, ``radius = R``, ``body`` (one of
    ``bodies``, by default the first; any name, by default ``"body"``, when ``bodies`` is
    None and the robot is not known yet)."""
    root.used.add("keep_out")
    items = root.data.get("keep_out", [])
    if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
        raise root.fail("keep_out", "an array of tables [[keep_out]]", items)
    disks = []
    for k, item in enumerate(items):
        table = Table(root.source, item, f"keep_out[{k}].")
        center = table.numbers("center", 2, (float("nan"),) * 2)
        if not table.has("center"):
            raise table.fail("center", "a pair [x, y] (missing)")
        disks.append(KeepOut(center, table.number("radius", positive=True),
                             table.string("body", bodies[0] if bodies else "body",
                                          choices=bodies)))
        table.finish()
    return tuple(disks)


def _tolerances(root: Table) -> Tolerances:
    """``[verification]``: ``pose``, ``state`` and ``integrator`` tolerances (each optional,
    in its range of :data:`~rollerblader_ocp.ocp.tolerance.RANGES`)."""
    table = root.table("verification", required=False)
    if table is None:
        return Tolerances()
    defaults = Tolerances()
    values = {key: table.number(key, getattr(defaults, key), lo=lo, hi=hi)
              for key, (lo, hi) in RANGES.items()}
    table.finish()
    return Tolerances(**values)


def _guesses(root: Table) -> tuple[str, ...]:
    """``[guess] candidates``: ``"straight"``, ``"gait:<name>"``, ``"shape:<name>"`` or
    ``"result:<dir>"``."""
    guess = root.table("guess", required=False)
    guesses = ("straight",)
    if guess is not None:
        guesses = guess.strings("candidates", guesses)
        for g in guesses:
            if not is_guess(g):
                raise guess.fail("candidates", "entries 'straight', 'wave', 'gait:<name>', "
                                 "'shape:<name>' or 'result:<dir>'", g)
        guess.finish()
    return guesses


def _check_gaits(path: Path, data: dict, settings: dict, guesses: tuple[str, ...],
                 periodic: bool, load_gait: GaitLoader,
                 robot: RobotDescription) -> None:
    """Fail early on an unknown gait in ``[guess]`` or ``[ocp] baseline``; for a periodic
    problem (fixed period only), on a gait whose shape does not repeat after the period."""
    ocp_table = Table(path, data["ocp"], "ocp.")
    if periodic and settings["horizon_bounds"] is not None:
        raise ocp_table.fail("horizon", "a fixed period T (a periodic problem has no free "
                             "final time)", data["ocp"].get("horizon"))
    guess_table = Table(path, data.get("guess", {}), "guess.")
    for g in guesses:
        if g.startswith(("gait:", "shape:")):
            gait = robot_gait(guess_table, "candidates", g.split(":", 1)[1], load_gait, robot)
            if periodic and g.startswith("gait:") and gait.route == "reduced":  # steady cycle
                _check_period(guess_table, "candidates", gait, settings["horizon"])
    if settings["baseline"] is not None:
        gait = robot_gait(ocp_table, "baseline", settings["baseline"], load_gait, robot)
        if gait.route != "reduced" or robot.actuated != robot.coordinates:
            raise ocp_table.fail("baseline", "a gait on the reduced route of a robot whose "
                                 "joints are all actuated (a baseline is the steady cycle of "
                                 "a driven gait and its inverse-dynamics effort)",
                                 settings["baseline"])
        if periodic:  # the baseline is the gait's steady cycle: its shape must repeat
            _check_period(ocp_table, "baseline", gait, settings["horizon"])


def _robot_tables(root: Table, robot: RobotDescription, load_gait: GaitLoader) -> dict:
    """Start, end and bounds, keyed by the robot's names (:mod:`.robot_tables`)."""
    try:
        start = robot_start(root, robot, load_gait)
        end = robot_end(root, robot, start, load_gait)
        bounds = robot_bounds(root, robot)
    except ProblemFileError:
        raise
    except InputError as exc:
        raise ProblemFileError(f"{root.source}: {exc}") from None
    return {"start": start, "end": end, "bounds": bounds}


def ocp_problem(name: str, path: Path, data: dict, load_gait: GaitLoader,
                load_robot: RobotLoader | None = None) -> OcpProblem:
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
        ``name -> SimulationProblem`` for gaits referenced by ``[start]``, ``[end]``,
        ``[guess]`` and ``[ocp] baseline``.
    load_robot : callable, optional
        ``name or file -> RobotDescription`` for ``robot = "..."`` (a described robot).

    Raises
    ------
    ProblemFileError
        Missing, unknown, ill-typed or inconsistent keys.
    """
    root = Table(path, data)
    if "ocp" not in data:
        raise ProblemFileError(f"{path}: not an optimal-control problem (no [ocp] table)")
    description = root.string("description", "")
    settings = _ocp_settings(root)
    robot = problem_robot(root, load_robot or registry.load_robot)
    if not robot.inputs:
        raise ProblemFileError(
            f"{path}: key 'robot': robot {robot.name!r} has no inputs (no actuated joint), so "
            "there is nothing to optimize; simulate its motion instead")
    tables = _robot_tables(root, robot, load_gait)
    start, end, bounds = (tables[k] for k in ("start", "end", "bounds"))
    weights, terms = _cost(root, len(bounds.input_names))
    keep_out = keep_out_disks(root, _keep_out_bodies(robot)) if "keep_out" in data else ()
    guesses = _guesses(root)
    tolerances = _tolerances(root)
    ipopt_table = root.table("ipopt", required=False)
    ipopt = ipopt_table.scalars() if ipopt_table is not None else ()
    try:
        ipopt = check_ipopt_options(ipopt, str(path), "ipopt.")
    except InputError as exc:
        raise ProblemFileError(str(exc)) from None
    root.finish()
    _check_gaits(path, data, settings, guesses, isinstance(start, PeriodicStart), load_gait,
                 robot)
    try:
        return OcpProblem(
            name=name, start=start, end=end, bounds=bounds, weights=weights, guesses=guesses,
            terms=terms, keep_out=keep_out, robot=robot, tolerances=tolerances,
            ipopt=ipopt, description=description, **settings,
        )
    except InputError as exc:  # from the dataclasses' own checks
        raise ProblemFileError(f"{path}: {exc}") from None
