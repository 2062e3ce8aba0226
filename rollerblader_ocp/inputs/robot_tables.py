"""The robot-specific tables of an OCP file, keyed by the description's names (every robot).

``[start]`` and ``[end]`` give the pose and every joint coordinate by name (the end may give a
displacement ``dx, dy, dtheta`` instead of a pose, each value defaulting to the start's);
``kind = "gait"`` takes a state from a gait file of the same robot at ``time`` (then the other
end gives its pose and shape in full); ``[start] kind = "periodic"`` gives the start pose only
and ``[end]`` the stride per period ``dx, dy, dtheta`` (a steady periodic gait, which needs the
robot's ``c_roll > 0``).  ``[bounds]`` bounds any coordinate or input by name, or a family of
them by the name without its trailing digits (``gamma`` for ``gamma1`` and ``gamma2``;
defaults: the description's joint bounds, free inputs).  Every value must lie in its joint's
physical domain (:func:`~rollerblader_ocp.robot.description.coordinate_domain`): an extension
whose joint has a positive lower bound stays > 0, an angle the description bounds inside
``(-pi, pi)`` stays inside it.
"""

from __future__ import annotations

import math

from rollerblader_ocp.core.errors import InputError, ProblemFileError, shown
from rollerblader_ocp.core.se2 import compose
from rollerblader_ocp.files.table import Table
from rollerblader_ocp.ocp.problem import (
    Bounds,
    GaitBoundary,
    PeriodicEnd,
    PeriodicStart,
    RobotState,
    bound_error,
)
from rollerblader_ocp.robot.description import (
    DISPLACEMENT_NAMES,
    POSE_NAMES,
    RobotDescription,
    coordinate_domain,
)

FREE = (-math.inf, math.inf)


def _coordinates(table: Table, robot: RobotDescription, defaults=None) -> tuple[float, ...]:
    """Every joint coordinate of ``robot`` from ``table`` (required unless defaulted), each
    inside its joint's physical domain."""
    out = []
    for i, link in enumerate(robot.links):
        name, joint = link.joint.coordinate, link.joint
        value = table.number(name, None if defaults is None else defaults[i])
        lo, hi = coordinate_domain(joint.kind, joint.bounds[0])
        if _limited_angle(joint) and not lo < value < hi:
            raise table.fail(name, "an angle in (-pi, pi)", value)
        if joint.kind == "prismatic" and lo == 0.0 and not value > 0.0:
            raise table.fail(name, "a leg extension > 0 (its joint's lower bound is positive)",
                             value)
        out.append(value)
    return tuple(out)


def frictionless_periodic(source, robot: RobotDescription) -> str:
    """The one-line refusal of a periodic problem for ``robot`` without rolling resistance."""
    return (f"{source}: key 'start.kind': a periodic problem needs rolling resistance, but "
            f"robot {robot.name!r} has c_roll = 0 (its description's value and the file's "
            "[parameters]): without dissipation it coasts through any stride at zero effort, "
            "so the minimum is not a gait; set [parameters] c_roll > 0 (N s/m)")


def robot_start(root: Table, robot: RobotDescription, load_gait=None
                ) -> RobotState | GaitBoundary | PeriodicStart:
    """``[start]``: at rest at the pose and the joint coordinates given (pose default 0); or
    ``kind = "gait"`` (a gait file of the robot at ``time``, through ``load_gait``); or
    ``kind = "periodic"``: the pose only (shape, shape rates and velocities free)."""
    table = root.table("start")
    kind = table.string("kind", "rest", choices=("rest", "gait", "periodic"))
    if kind == "gait":
        state: RobotState | GaitBoundary | PeriodicStart = gait_boundary(table, load_gait, robot)
    elif kind == "periodic":
        if robot.c_roll == 0.0:
            raise ProblemFileError(frictionless_periodic(table.source, robot))
        state = PeriodicStart(tuple(table.number(k, 0.0) for k in POSE_NAMES))
    else:
        pose = tuple(table.number(k, 0.0) for k in POSE_NAMES)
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


def robot_end(root: Table, robot: RobotDescription,
              start: RobotState | GaitBoundary | PeriodicStart, load_gait=None
              ) -> RobotState | GaitBoundary | PeriodicEnd:
    """``[end]``: at rest, a pose or a displacement in the start's body frame, and the joint
    coordinates (each defaults to the start's); or ``kind = "gait"``; after a periodic start,
    the stride."""
    if isinstance(start, PeriodicStart):
        return robot_periodic_end(root)
    table = root.table("end")
    if table.string("kind", "rest", choices=("rest", "gait")) == "gait":
        state: RobotState | GaitBoundary = gait_boundary(table, load_gait, robot)
        table.finish()
        return state
    absolute = any(table.has(k) for k in POSE_NAMES)
    relative = any(table.has(k) for k in DISPLACEMENT_NAMES)
    if absolute and relative:
        raise ProblemFileError(f"{table.source}: [end] gives both a pose (x, y, theta) and a "
                               "displacement (dx, dy, dtheta); use one")
    if isinstance(start, GaitBoundary):
        _need_absolute_end(table, robot, relative)
    q0 = start.q if isinstance(start, RobotState) else None
    if relative:
        dg = tuple(table.number(k, 0.0) for k in DISPLACEMENT_NAMES)
        pose = compose(q0[:3], dg)
        origin = f"rest, displaced by ({dg[0]:g}, {dg[1]:g}, {dg[2]:g}) in the start's body frame"
    else:
        pose = tuple(table.number(k, None if q0 is None else q0[i])
                     for i, k in enumerate(POSE_NAMES))
        origin = "rest"
    state = RobotState((*pose, *_coordinates(table, robot, None if q0 is None else q0[3:])),
                       origin=origin)
    table.finish()
    return state


def _need_absolute_end(table: Table, robot: RobotDescription, relative: bool) -> None:
    """After a gait start, ``[end]`` at rest must give its pose and shape in full."""
    names = (*POSE_NAMES, *robot.coordinates)
    why = ("the start state comes from a gait and is known only after integration; "
           f"give {', '.join(names)}")
    if relative:
        key = next(k for k in DISPLACEMENT_NAMES if table.has(k))
        raise ProblemFileError(f"{table.source}: key 'end.{key}': a displacement needs "
                               f"[start] kind = \"rest\"; {why}")
    for key in names:
        if not table.has(key):
            raise table.fail(key, f"a number (missing: {why})")


def robot_gait(table: Table, key: str, name: str, load_gait, robot: RobotDescription):
    """The gait ``name`` that ``key`` refers to, a gait file of ``robot``; a failure names the
    file and the key."""
    if load_gait is None:
        raise table.fail(key, "a gait here (no gait files can be read)", name)
    try:
        gait = load_gait(name)
    except InputError as exc:
        raise table.fail(key, f"a gait (simulation) problem; gait {shown(name)}: {exc}") \
            from None
    if gait.robot.layout_key != robot.layout_key:  # by the descriptions, not their names
        raise table.fail(key, f"a gait file of robot {robot.name!r}; gait {shown(name)} drives "
                         f"{_robot_text(gait.robot, robot)}", name)
    return gait


def _robot_text(other: RobotDescription, robot: RobotDescription) -> str:
    """``other`` for a message about a gait of ``other`` used for ``robot``: its name, and
    its file, coordinates and contacts when it has ``robot``'s name."""
    if other.name != robot.name:
        return f"robot {other.name!r}"
    return (f"another robot {other.name!r} ({other.where}: coordinates "
            f"{', '.join(other.coordinates) or 'none'}; {other.contacts_text()})")


def gait_boundary(table: Table, load_gait, robot: RobotDescription) -> GaitBoundary:
    """``kind = "gait"``: the gait and the time, not integrated (no numerics while reading)."""
    name = table.string("gait")
    time = table.number("time", lo=0.0)
    gait = robot_gait(table, "gait", name, load_gait, robot)
    return GaitBoundary(gait, time, f"gait {name} at t = {time:g} s")


def robot_bounds(root: Table, robot: RobotDescription) -> Bounds:
    """``[bounds]``: ``<coordinate> = [lo, hi]`` and ``<input> = [lo, hi]``, or a family of
    them by the name without its trailing digits (``gamma = [lo, hi]`` for ``gamma1`` and
    ``gamma2``); each inside its joint's physical domain."""
    table = root.table("bounds", required=False)
    table = table if table is not None else Table(root.source, {}, "bounds.")
    shape = tuple(_bound(table, lk.joint.coordinate, robot.coordinates, lk.joint.bounds,
                         lk.joint) for lk in robot.links)
    inputs = tuple(_bound(table, name, robot.inputs, FREE) for name in robot.inputs)
    table.finish()
    return Bounds(shape, inputs, robot.coordinates, robot.inputs, physical=False)


def _bound(table: Table, name: str, names: tuple[str, ...], default, joint=None):
    """The bound on ``name``: its own key, else its family's (``name`` without its trailing
    digits, when the family holds more than one name), else ``default``."""
    family = name.rstrip("0123456789")
    if family == name or sum(n.rstrip("0123456789") == family for n in names) < 2 \
            or family in names:
        family = None
    if family is not None and table.has(name) and table.has(family):
        raise ProblemFileError(f"{table.source}: [bounds] sets both '{family}' and '{name}'")
    key = family if family is not None and table.has(family) else name
    box = table.interval(name, table.interval(family, default) if family else default)
    problem = bound_error(name, box, physical=False) or (
        _domain_error(joint, box) if joint is not None else None)
    if problem:
        raise ProblemFileError(f"{table.source}: key 'bounds.{key}': {problem}")
    return box


def _limited_angle(joint) -> bool:
    """A revolute joint whose description bounds it inside ``(-pi, pi)`` (a leg, an axle; a
    rotor bounded beyond is not)."""
    return joint.kind == "revolute" and -math.pi < joint.bounds[0] and joint.bounds[1] < math.pi


def _domain_error(joint, box) -> str | None:
    """Why a bound leaves the joint's physical domain (None when it does not)."""
    lo, hi = (float(v) for v in box)
    low, high = coordinate_domain(joint.kind, joint.bounds[0])
    if _limited_angle(joint) and not (low < lo and hi < high):
        return f"an angle needs bounds inside (-pi, pi), got [{lo:g}, {hi:g}]"
    if joint.kind == "prismatic" and low == 0.0 and not lo > 0.0:
        return f"a leg extension needs lo > 0, got [{lo:g}, {hi:g}]"
    return None


__all__ = ["frictionless_periodic", "gait_boundary", "robot_bounds", "robot_end", "robot_gait",
           "robot_periodic_end", "robot_start"]
