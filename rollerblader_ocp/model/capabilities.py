"""What a robot's description supports: its sizes, its velocities and which models exist.

:func:`capabilities` builds the full model of a description and reports, as a frozen
:class:`Capabilities`, what ``rollerblader-ocp robots`` prints: degrees of freedom, inputs,
contacts, the independent velocities, the constrained fiber's dimension over the joint
bounds and its singular set, and which models exist (full and minimal always; reduced for
a generic fiber of dimension 1 with two contacts; kinematic for generic dimension 0 with
three or more contacts).  Both hold for robots whose samples meet a singular set, where the
dimension rises (the paper's robot at ``gamma1 = gamma2 = 0``, the kinematic snake on
``b1 + b2 = 0``): the routes integrate through a removable crossing of it.
"""

from __future__ import annotations

from dataclasses import dataclass

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.model.kinematic import KinematicModel
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.model.reduced import (
    ReducedModel,
    fiber_samples,
    fiber_statement,
    robot_wide,
    singular_relations,
)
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
    singular_relations : tuple of str
        Simple relations of joint coordinates on the singular set (``"b1 + b2 = 0"``;
        :func:`~rollerblader_ocp.model.reduced.singular_relations`).
    singular_samples : tuple of tuple of float
        The samples of the bounds that lie on the singular set (where the fiber dimension
        exceeds its generic value).
    samples : int
        How many shapes of the bounds were sampled.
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
    singular_relations: tuple[str, ...] = ()
    singular_samples: tuple[tuple[float, ...], ...] = ()
    samples: int = 0

    @property
    def dof(self) -> int:
        """Degrees of freedom of the configuration (``len(q)``)."""
        return len(self.coordinates)

    @property
    def fiber_text(self) -> str:
        """The fiber dimension in one phrase, the same in every listing: the generic value,
        then the value on the singular set if the samples met one (``"0 (1 on the singular
        set b1 + b2 = 0)"``)."""
        return self.fiber_statement()

    def fiber_statement(self, where: str = "") -> str:
        """:attr:`fiber_text` with ``where`` after the generic value (``" over the joint
        bounds"``; :func:`~rollerblader_ocp.model.reduced.fiber_statement`)."""
        return fiber_statement(self.fiber, self.singular_relations, where)

    @property
    def singular_text(self) -> str:
        """Where the singular set is and what happens there, for ``robots NAME``."""
        if len(self.fiber) == 1:
            return ""
        joints = self.coordinates[3:]
        shown = "; ".join("(" + ", ".join(f"{n} = {v:.4g}" for n, v in zip(joints, r,
                                                                           strict=True)) + ")"
                          for r in self.singular_samples[:3])
        more = len(self.singular_samples) - 3
        relation = (f"{' or '.join(self.singular_relations)}: " if self.singular_relations
                    else "")
        return (f"{relation}where the contacts' constraints on the body lose rank (three "
                "contacts: the lines across their rolling directions meet in one point or are "
                f"parallel); {len(self.singular_samples)} of {self.samples} samples lie on it, "
                f"{shown}{f' and {more} more' if more > 0 else ''}; a driven path may cross "
                "it where the body velocity has a finite limit (simulate integrates through "
                "and lists the crossings), not stay on it")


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
        except InputError as exc:  # the description names the robot and its contacts
            refusals.append(f"{name}: {str(exc).removeprefix(robot_wide(full))}")
        else:
            models.append(name)
            if name == "kinematic":
                kinematic_slaved = built.slaved
    samples = fiber_samples(full)
    generic = min(d for _, d in samples)
    dims = [generic, *sorted({d for _, d in samples} - {generic})]
    on_set = tuple(tuple(float(v) for v in r) for r, d in samples if d > generic)
    relations = singular_relations(full) if on_set else ()
    geometry = _geometry(robot)
    return Capabilities(robot.name, robot.summary, full.layout.names, robot.inputs,
                        tuple(c.name for c in robot.contacts), full.choice.free_names,
                        full.choice.slaved_names, tuple(dims), tuple(models), tuple(refusals),
                        tuple(c for c in robot.coordinates if c not in robot.actuated),
                        tuple(tuple(lk.joint.bounds) for lk in robot.links), kinematic_slaved,
                        geometry, relations, on_set, len(samples))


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
