"""Strict validation of parsed problem files (plain dictionaries; no file access)."""

from __future__ import annotations

import math
from pathlib import Path

from rollerblader_ocp.core.errors import InputError, ProblemFileError
from rollerblader_ocp.core.limits import MIN_DURATION_S, MIN_STEPS_PER_PERIOD
from rollerblader_ocp.files.table import Table
from rollerblader_ocp.motion.gait import Channel, Gait
from rollerblader_ocp.motion.simulation import SimulationProblem
from rollerblader_ocp.robot.description import (
    BODY_VELOCITY_NAMES,
    MOMENTUM_NAME,
    POSE_NAMES,
    RobotDescription,
    coordinate_domain,
    rate_name,
)
from rollerblader_ocp.robot.schema import DEFAULT_ROBOT

DEFAULT_STEPS_PER_SECOND = 1000
"""Steps per second of ``simulate`` by default; a gait period must span 20 of them."""
MIN_PERIOD = MIN_STEPS_PER_PERIOD / DEFAULT_STEPS_PER_SECOND


def _channel(gait_table: Table, coordinate: str, joint) -> Channel:
    """``[gait.<coordinate>]``: eq. (23)'s coefficients, the period resolved by the default
    steps and the envelope ``offset +- |amplitude|`` inside the coordinate's physical domain
    (:func:`~rollerblader_ocp.robot.description.coordinate_domain`)."""
    ch = gait_table.table(coordinate)
    offset, amplitude = ch.number("offset"), ch.number("amplitude")
    period, phase = ch.number("period", positive=True), ch.number("phase", 0.0)
    if period < MIN_PERIOD:
        raise ch.fail("period", f"a period >= {MIN_PERIOD:g} s (at least "
                      f"{MIN_STEPS_PER_PERIOD} integration steps at the default "
                      f"{DEFAULT_STEPS_PER_SECOND} steps/s)", period)
    ch.finish()
    lo, _ = coordinate_domain(joint.kind, joint.bounds[0])
    reach = abs(amplitude)
    if joint.kind == "prismatic" and lo == 0.0 and not offset - reach > 0.0:
        envelope = "offset - |amplitude| > 0 (the leg extension must stay positive)"
    elif joint.kind == "revolute" and not abs(offset) + reach < math.pi:
        envelope = "|offset| + |amplitude| < pi (the joint angle must stay in (-pi, pi))"
    else:
        envelope = None
    if envelope:
        raise gait_table.fail(coordinate, envelope,
                              f"offset {offset:g}, amplitude {amplitude:g}")
    try:
        return Channel(offset, amplitude, period, phase)
    except InputError as exc:
        raise ProblemFileError(f"{gait_table.source}: key 'gait.{coordinate}': {exc}") from None


def simulation_problem(name: str, path: Path, data: dict, robot: RobotDescription
                       ) -> SimulationProblem:
    """Build a :class:`~rollerblader_ocp.motion.simulation.SimulationProblem` from a parsed
    simulation file, for the robot it names (``robot = "..."``, by default the default robot;
    its ``[parameters]`` applied by the I/O layer).

    ``[gait.<coordinate>]`` gives a driven joint coordinate's channel (eq. 23); a coordinate
    without one takes its start from ``[initial] <coordinate>`` (and, on the full route, its
    rate from ``<coordinate>dot``) and moves by the route.  ``[simulation] route`` is
    ``"reduced"`` (the default with two contacts; ``[initial] p``), ``"kinematic"`` (the
    default with three or more; no initial velocity) or ``"full"`` (the default with a
    passive joint; ``[initial] xi_x, xi_y, xi_theta``, any left out solved from the
    constraints).  Every ``[initial]`` value defaults to 0.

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
    route = sim.string("route", _default_route(robot), choices=("reduced", "full", "kinematic"))
    contacts = len(robot.contacts)
    if (route == "reduced" and contacts != 2) or (route == "kinematic" and contacts < 3):
        need = "two contacts" if route == "reduced" else "three or more contacts"
        raise sim.fail("route", f"a route robot {robot.name!r} has: the {route} route needs "
                       f"{need}, it has {contacts} (the full route exists for every robot)",
                       route)
    steps = sim.integer("steps_per_second", DEFAULT_STEPS_PER_SECOND)
    tolerance = sim.number("tolerance", 1e-10, lo=1e-14, hi=1e-6)
    sim.finish()
    init = root.table("initial", required=False) or Table(path, {}, "initial.")
    g0 = tuple(init.number(k, 0.0) for k in POSE_NAMES)
    p0 = init.number(MOMENTUM_NAME, 0.0) if route == "reduced" else 0.0
    xi0 = tuple(init.number(k) if init.has(k) else None for k in BODY_VELOCITY_NAMES) \
        if route == "full" else (0.0, 0.0, 0.0)
    gait, undriven = _gait(root, init, robot, route)
    init.finish()
    root.table("parameters", required=False)  # applied to the robot by the I/O layer
    root.table("joint_bounds", required=False)  # likewise
    root.finish()
    try:
        return SimulationProblem(name, gait, duration, g0, p0, robot, route, xi0, undriven,
                                 steps, tolerance)
    except InputError as exc:
        raise ProblemFileError(f"{path}: {exc}") from None


def _gait(root: Table, init: Table, robot: RobotDescription, route: str):
    """The ``[gait]`` channels in link order and the undriven coordinates from ``[initial]``."""
    gait_table = root.table("gait", required=False) or Table(root.source, {}, "gait.")
    driven, channels, undriven = [], [], []
    for link in robot.links:
        coordinate = link.joint.coordinate
        if not gait_table.has(coordinate):
            if route == "reduced":
                raise gait_table.fail(coordinate, "a table: the reduced route drives every "
                                      "joint (on the full route a coordinate without a "
                                      "channel moves freely)", None)
            undriven.append(_undriven(init, coordinate, route, link.joint.bounds))
            continue
        if init.has(coordinate):
            raise init.fail(coordinate, f"no value: {coordinate} is driven by its "
                            f"[gait.{coordinate}] channel, which sets its start", None)
        channels.append(_channel(gait_table, coordinate, link.joint))
        driven.append(coordinate)
    gait_table.finish()
    return Gait(tuple(driven), tuple(channels)), tuple(undriven)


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
