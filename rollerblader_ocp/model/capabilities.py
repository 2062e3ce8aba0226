"""What a robot's description supports: its sizes, its velocities and which models exist.

:func:`capabilities` builds the full model of a description and reports, as a frozen
:class:`Capabilities`, what ``rollerblader-ocp robots`` prints: degrees of freedom, inputs,
contacts, the independent velocities, the constrained fiber's dimension over the joint
bounds, and which models exist (full and minimal always; reduced for a fiber of
dimension 1 with two contacts; kinematic for dimension 0 with three).
"""

from __future__ import annotations

from dataclasses import dataclass

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.model.kinematic import KinematicModel
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.model.reduced import ReducedModel, fiber_dimensions
from rollerblader_ocp.robot.description import RobotDescription


@dataclass(frozen=True)
class Capabilities:
    """A robot's sizes and models.

    Attributes
    ----------
    name, summary : str
        From the description.
    coordinates : tuple of str
        ``q``: the pose then the joint coordinates.
    inputs, contacts : tuple of str
        Input and contact names.
    velocities, slaved : tuple of str
        Independent velocities ``v`` and the velocities the constraints fix.
    fiber : tuple of int
        The dimensions of the constrained fiber seen over the joint bounds (generic first).
    models : tuple of str
        ``full`` (KKT with constraint forces), ``minimal`` (``qdot = B v``), and
        ``reduced`` or ``kinematic`` where they exist.
    refusals : tuple of str
        Why the other models do not exist, one line each.
    passive : tuple of str
        The joint coordinates without an input.
    bounds : tuple of (float, float)
        The joint bounds, in link order.
    kinematic_slaved : tuple of str
        With more than three contacts: the shape coordinates the kinematic model slaves
        by the shape-velocity constraints.
    geometry : tuple of str
        One line per body, link and contact: where it sits and what it weighs, numbers
        with the parameters applied.
    """

    name: str
    summary: str
    coordinates: tuple[str, ...]
    inputs: tuple[str, ...]
    contacts: tuple[str, ...]
    velocities: tuple[str, ...]
    slaved: tuple[str, ...]
    fiber: tuple[int, ...]
    models: tuple[str, ...]
    refusals: tuple[str, ...]
    passive: tuple[str, ...] = ()
    bounds: tuple[tuple[float, float], ...] = ()
    kinematic_slaved: tuple[str, ...] = ()
    geometry: tuple[str, ...] = ()

    @property
    def dof(self) -> int:
        """Degrees of freedom of the configuration (``len(q)``)."""
        return len(self.coordinates)


def capabilities(robot: RobotDescription) -> Capabilities:
    """Build the robot's full model and try its reduced and kinematic models.

    Raises
    ------
    InputError
        The full model itself cannot be built (see :class:`MechanicalModel`).
    """
    full = MechanicalModel(robot)
    models, refusals, kinematic_slaved = ["full", "minimal"], [], ()
    for name, build in (("reduced", ReducedModel), ("kinematic", KinematicModel)):
        try:
            built = build(full)
        except InputError as exc:
            refusals.append(f"{name}: {exc}")
        else:
            models.append(name)
            if name == "kinematic":
                kinematic_slaved = built.slaved
    dims = sorted(fiber_dimensions(full))
    geometry = _geometry(robot)
    return Capabilities(robot.name, robot.summary, full.layout.names, robot.inputs,
                        tuple(c.name for c in robot.contacts), full.choice.free_names,
                        full.choice.slaved_names, tuple(dims), tuple(models), tuple(refusals),
                        tuple(c for c in robot.coordinates if c not in robot.actuated),
                        tuple(tuple(lk.joint.bounds) for lk in robot.links), kinematic_slaved,
                        geometry)


def _geometry(robot: RobotDescription) -> tuple[str, ...]:
    """The description's geometry and inertia, one line per element, parameters applied."""
    def pair(values) -> str:
        x, y = robot.pair(values)
        return f"({x:.4g}, {y:.4g})"

    def mass(inertial) -> str:
        return (f"mass {robot.value(inertial.mass):.4g} kg, inertia "
                f"{robot.value(inertial.inertia):.4g} kg m^2, com {pair(inertial.com)}")

    lines = [f"body: {mass(robot.body)}"]
    for lk in robot.links:
        j = lk.joint
        lines.append(f"{lk.name}: {j.kind} {j.coordinate} on {lk.parent} at {pair(j.anchor)}, "
                     f"direction ({j.direction[0]:.4g}, {j.direction[1]:.4g}), "
                     f"{'sense -1, ' if j.sense == -1 else ''}"
                     f"{'input ' + j.input if j.input else 'passive'}; {mass(lk.inertial)}")
    for c in robot.contacts:
        lines.append(f"{c.name}: {c.kind} on {c.parent} at {pair(c.point)}, rolling along "
                     f"({c.direction[0]:.4g}, {c.direction[1]:.4g}), mass "
                     f"{robot.value(c.mass):.4g} kg")
    return tuple(lines)


__all__ = ["Capabilities", "capabilities"]
