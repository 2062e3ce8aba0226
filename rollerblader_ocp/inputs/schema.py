"""Strict validation of parsed problem files (plain dictionaries; no file access)."""

from __future__ import annotations

import math
from pathlib import Path

from rollerblader_ocp.core.errors import InputError, ProblemFileError
from rollerblader_ocp.core.limits import MIN_DURATION_S, MIN_STEPS_PER_PERIOD
from rollerblader_ocp.files.table import Table
from rollerblader_ocp.model.reduced import R_NAMES
from rollerblader_ocp.motion.gait import Channel, Gait
from rollerblader_ocp.motion.robot_simulation import RobotGait, RobotSimulationProblem
from rollerblader_ocp.motion.simulation import GaitProblem
from rollerblader_ocp.robot.description import (
    BODY_VELOCITY_NAMES,
    MOMENTUM_NAME,
    POSE_NAMES,
    RobotDescription,
    rate_name,
)
from rollerblader_ocp.robot.schema import DEFAULT_ROBOT

DEFAULT_STEPS_PER_SECOND = 1000
"""Steps per second of ``simulate`` by default; a gait period must span 20 of them."""
MIN_PERIOD = MIN_STEPS_PER_PERIOD / DEFAULT_STEPS_PER_SECOND


def read_gait(root: Table, key: str = "gait") -> Gait:
    """A ``[gait.<channel>]`` set of tables holding eq. (23)'s coefficients."""
    table = root.table(key)
    channels = {}
    for name in R_NAMES:
        ch = table.table(name)
        offset, amplitude = ch.number("offset"), ch.number("amplitude")
        period, phase = ch.number("period", positive=True), ch.number("phase")
        if period < MIN_PERIOD:
            raise ch.fail("period", f"a period >= {MIN_PERIOD:g} s (at least "
                          f"{MIN_STEPS_PER_PERIOD} integration steps at the default "
                          f"{DEFAULT_STEPS_PER_SECOND} steps/s)", period)
        ch.finish()
        envelope = _envelope_error(name, offset, amplitude)
        if envelope:
            raise table.fail(name, envelope, f"offset {offset:g}, amplitude {amplitude:g}")
        channels[name] = Channel(offset, amplitude, period, phase)
    table.finish()
    return Gait(**channels)


def _envelope_error(name: str, offset: float, amplitude: float) -> str | None:
    """What the envelope ``offset +- amplitude`` of channel ``name`` must satisfy, if it fails."""
    reach = abs(amplitude)
    if name.startswith("d") and not offset - reach > 0.0:
        return "offset - |amplitude| > 0 (the leg extension must stay positive)"
    if name.startswith("gamma") and not abs(offset) + reach < math.pi:
        return "|offset| + |amplitude| < pi (the leg angle must stay in (-pi, pi))"
    return None


def gait_problem(name: str, path: Path, data: dict, robot: RobotDescription) -> GaitProblem:
    """Build a :class:`GaitProblem` from a parsed simulation file of eq. (23)'s gait family.

    Parameters
    ----------
    name : str
        Problem name.
    path : Path
        The file it came from (for error messages only).
    data : dict
        Parsed TOML.
    robot : RobotDescription
        The file's robot (``robot = "..."``, by default the default robot), its
        ``[parameters]`` applied; its coordinates are the gait family's channels.

    Raises
    ------
    ProblemFileError
        On any missing, unknown or ill-typed key.
    """
    root = Table(path, data)
    if "simulation" not in data:
        raise ProblemFileError(f"{path}: not a simulation problem (no [simulation] table)")
    root.string("description", "")
    root.string("robot", DEFAULT_ROBOT)
    sim = root.table("simulation")
    duration = sim.number("duration", positive=True)
    if duration < MIN_DURATION_S:
        raise sim.fail("duration", f"a duration >= {MIN_DURATION_S:g} s (one integration step "
                       f"at the default {DEFAULT_STEPS_PER_SECOND} steps/s)", duration)
    sim.finish()
    init = root.table("initial")
    g0 = (init.number("x"), init.number("y"), init.number("theta"))
    p0 = init.number("p")
    init.finish()
    gait = read_gait(root)
    root.table("parameters", required=False)  # applied to the robot by the I/O layer
    root.finish()
    try:
        return GaitProblem(name, gait, duration, g0, p0, robot)
    except InputError as exc:
        raise ProblemFileError(f"{path}: {exc}") from None


def robot_gait_problem(name: str, path: Path, data: dict, robot):
    """Build a :class:`~rollerblader_ocp.motion.robot_simulation.RobotSimulationProblem` from a
    parsed simulation file that names a described robot (``robot = "..."``).

    ``[gait.<coordinate>]`` gives a driven joint coordinate's channel; a coordinate without
    one takes its start from ``[initial] <coordinate>`` (and, on the full route, its rate
    from ``<coordinate>dot``) and moves by the route.  ``[simulation] route`` is
    ``"reduced"`` (the default with two contacts; ``[initial] p``), ``"kinematic"`` (the
    default with three or more; no initial velocity) or ``"full"`` (the default with a
    passive joint; ``[initial] xi_x, xi_y, xi_theta``, any left out solved from the
    constraints).

    Raises
    ------
    ProblemFileError
        On any missing, unknown or ill-typed key.
    """
    root = Table(path, data)
    root.string("description", "")
    root.string("robot")
    sim = root.table("simulation")
    duration = sim.number("duration", positive=True)
    route = sim.string("route", _default_route(robot), choices=("reduced", "full", "kinematic"))
    contacts = len(robot.contacts)
    if (route == "reduced" and contacts != 2) or (route == "kinematic" and contacts < 3):
        need = "two contacts" if route == "reduced" else "three or more contacts"
        raise sim.fail("route", f"a route robot {robot.name!r} has: the {route} route needs "
                       f"{need}, it has {contacts} (the full route exists for every robot)",
                       route)
    sim.finish()
    init = root.table("initial", required=False) or Table(path, {}, "initial.")
    g0 = tuple(init.number(k, 0.0) for k in POSE_NAMES)
    p0 = init.number(MOMENTUM_NAME, 0.0) if route == "reduced" else 0.0
    xi0 = tuple(init.number(k) if init.has(k) else None for k in BODY_VELOCITY_NAMES) \
        if route == "full" else (0.0, 0.0, 0.0)
    gait_table = root.table("gait", required=False) or Table(path, {}, "gait.")
    driven, channels, undriven = [], [], []
    for coordinate in robot.coordinates:
        if not gait_table.has(coordinate):
            if route == "reduced":
                raise gait_table.fail(coordinate, "a table: the reduced route drives every "
                                      "joint (on the full route a coordinate without a "
                                      "channel moves freely)", None)
            bounds = robot.links[robot.coordinates.index(coordinate)].joint.bounds
            undriven.append(_undriven(init, coordinate, route, bounds))
            continue
        if init.has(coordinate):
            raise init.fail(coordinate, f"no value: {coordinate} is driven by its "
                            f"[gait.{coordinate}] channel, which sets its start", None)
        ch = gait_table.table(coordinate)
        try:
            channels.append(Channel(ch.number("offset"), ch.number("amplitude"),
                                    ch.number("period", positive=True),
                                    ch.number("phase", 0.0)))
        except InputError as exc:
            raise ProblemFileError(f"{path}: key 'gait.{coordinate}': {exc}") from None
        ch.finish()
        driven.append(coordinate)
    gait_table.finish()
    init.finish()
    root.table("parameters", required=False)  # applied to the robot by the I/O layer
    root.finish()
    try:
        return RobotSimulationProblem(name, robot, RobotGait(tuple(driven), tuple(channels)),
                                      duration, g0, route, p0, xi0, tuple(undriven))
    except InputError as exc:
        raise ProblemFileError(f"{path}: {exc}") from None


def _default_route(robot) -> str:
    """``full`` with a passive joint, else by the number of contacts (2 reduced, 3+ kinematic)."""
    if len(robot.actuated) < len(robot.coordinates):
        return "full"
    return {0: "full", 1: "full", 2: "reduced"}.get(len(robot.contacts), "kinematic")


def _undriven(init: Table, coordinate: str, route: str, bounds: tuple[float, float]
              ) -> tuple[str, float, float | None]:
    """``(name, value, rate)`` of a coordinate without a gait channel, from ``[initial]``;
    its start must lie in the joint's bounds, the region the builder checked."""
    if not init.has(coordinate):
        raise init.fail(coordinate, f"a number: {coordinate} has no [gait.{coordinate}] "
                        "channel, so it needs its starting value here (it then moves freely "
                        "on the full route, by the shape-velocity constraints on the "
                        "kinematic one)")
    value = init.number(coordinate, lo=bounds[0], hi=bounds[1])
    rate_key = rate_name(coordinate)
    rate = init.number(rate_key) if route == "full" and init.has(rate_key) else None
    return coordinate, value, rate
