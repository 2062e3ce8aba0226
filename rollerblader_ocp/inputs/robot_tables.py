"""The robot-specific tables of an OCP file for a described robot (``robot = "..."``).

The keys come from the description: ``[start]`` and ``[end]`` give the pose and every joint
coordinate by name (the end may give a displacement ``dx, dy, dtheta`` instead of a pose);
``[start] kind = "periodic"`` gives the start pose only and ``[end]`` the stride per period
``dx, dy, dtheta`` (a steady periodic gait, which needs the robot's ``c_roll > 0``);
``[bounds]`` bounds any coordinate or input by name (defaults: the joint bounds of the
description, free inputs), and ``[cost] weights`` has one weight per input.  The paper's
robot keeps its own tables (:mod:`rollerblader_ocp.inputs.ocp_file`).
"""

from __future__ import annotations

import math

from rollerblader_ocp.core.errors import ProblemFileError
from rollerblader_ocp.core.se2 import compose
from rollerblader_ocp.files.table import Table
from rollerblader_ocp.ocp.problem import Bounds, PeriodicEnd, PeriodicStart, RobotState
from rollerblader_ocp.robot.description import (
    DISPLACEMENT_NAMES,
    POSE_NAMES,
    RobotDescription,
)

FREE = (-math.inf, math.inf)


def _coordinates(table: Table, robot: RobotDescription, defaults=None) -> tuple[float, ...]:
    """Every joint coordinate of ``robot`` from ``table`` (required unless defaulted)."""
    return tuple(table.number(name, None if defaults is None else defaults[i])
                 for i, name in enumerate(robot.coordinates))


def frictionless_periodic(source, robot: RobotDescription) -> str:
    """The one-line refusal of a periodic problem for ``robot`` without rolling resistance."""
    return (f"{source}: key 'start.kind': a periodic problem needs rolling resistance, but "
            f"robot {robot.name!r} has c_roll = 0 (its description's value and the file's "
            "[parameters]): without dissipation it coasts through any stride at zero effort, "
            "so the minimum is not a gait; set [parameters] c_roll > 0 (N s/m)")


def robot_start(root: Table, robot: RobotDescription) -> RobotState | PeriodicStart:
    """``[start]``: at rest at the pose and the joint coordinates given (pose default 0); or
    ``kind = "periodic"``: the pose only (shape, shape rates and velocities free)."""
    table = root.table("start")
    kind = table.string("kind", "rest", choices=("rest", "periodic"))
    pose = tuple(table.number(k, 0.0) for k in POSE_NAMES)
    if kind == "periodic":
        if robot.c_roll == 0.0:
            raise ProblemFileError(frictionless_periodic(table.source, robot))
        state: RobotState | PeriodicStart = PeriodicStart(pose)
    else:
        state = RobotState((*pose, *_coordinates(table, robot)), origin="rest")
    table.finish()
    return state


def robot_periodic_end(root: Table) -> PeriodicEnd:
    """``[end]`` after a periodic start: the stride per period ``dx, dy, dtheta`` only."""
    table = root.table("end")
    for key in table.data:
        if key not in DISPLACEMENT_NAMES:
            raise ProblemFileError(
                f"{table.source}: key 'end.{key}': a periodic end is the start carried by the "
                "stride (dx, dy, dtheta); its shape and velocities are the start's")
    dg = tuple(table.number(k, 0.0) for k in DISPLACEMENT_NAMES)
    table.finish()
    return PeriodicEnd(dg)


def robot_end(root: Table, robot: RobotDescription, start: RobotState | PeriodicStart
              ) -> RobotState | PeriodicEnd:
    """``[end]``: at rest; a pose or a displacement in the start's body frame, and the joint
    coordinates (each defaults to the start's); after a periodic start, the stride."""
    if isinstance(start, PeriodicStart):
        return robot_periodic_end(root)
    table = root.table("end")
    table.string("kind", "rest", choices=("rest",))
    absolute = any(table.has(k) for k in POSE_NAMES)
    relative = any(table.has(k) for k in DISPLACEMENT_NAMES)
    if absolute and relative:
        raise ProblemFileError(f"{table.source}: [end] gives both a pose (x, y, theta) and a "
                               "displacement (dx, dy, dtheta); use one")
    if relative:
        dg = tuple(table.number(k, 0.0) for k in DISPLACEMENT_NAMES)
        pose = compose(start.q[:3], dg)
        origin = f"rest, displaced by ({dg[0]:g}, {dg[1]:g}, {dg[2]:g}) in the start's body frame"
    else:
        pose = tuple(table.number(k, start.q[i]) for i, k in enumerate(POSE_NAMES))
        origin = "rest"
    state = RobotState((*pose, *_coordinates(table, robot, start.q[3:])), origin=origin)
    table.finish()
    return state


def robot_bounds(root: Table, robot: RobotDescription) -> Bounds:
    """``[bounds]``: ``<coordinate> = [lo, hi]`` and ``<input> = [lo, hi]``."""
    table = root.table("bounds", required=False)
    table = table if table is not None else Table(root.source, {}, "bounds.")
    shape = tuple(table.interval(lk.joint.coordinate, lk.joint.bounds) for lk in robot.links)
    inputs = tuple(table.interval(name, FREE) for name in robot.inputs)
    table.finish()
    return Bounds(shape, inputs, robot.coordinates, robot.inputs, physical=False)


__all__ = ["frictionless_periodic", "robot_bounds", "robot_end", "robot_periodic_end",
           "robot_start"]
