"""A robot's full model built from its description (robots/*.toml), by first principles.

:class:`MechanicalModel` places a frame on the body and on every link (forward
kinematics of the link tree), sums the kinetic energy of every rigid element and point
mass, and states one no-slip condition per contact.  Everything else (``M``, ``c``,
``W``, rolling resistance, KKT and minimal-velocity dynamics) is derived by
:class:`~rollerblader_ocp.model.lagrangian.ConstrainedLagrangian`, exactly as for the
paper's robot.  For ``robots/rollerblader.toml`` it agrees with the hand-written
:class:`~rollerblader_ocp.paper.oracle.FullModel` to round-off (tests/test_mechanics.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.layout import Layout
from rollerblader_ocp.core.se2 import body_to_world
from rollerblader_ocp.model.lagrangian import ConstrainedLagrangian
from rollerblader_ocp.model.velocities import (
    VelocityChoice,
    body_constraints,
    choose_velocities,
    sample_shapes,
)
from rollerblader_ocp.robot.description import RobotDescription, naming_robot

POSE = ("x", "y", "theta")


@dataclass(frozen=True)
class Frame:
    """A frame of the robot: its origin and axes (columns) in the world.

    ``axes = R(angle) Z`` with ``angle`` the sum of the pose angle and the revolute joint
    angles down the tree (its rate is the frame's angular velocity) and ``Z`` the constant
    rotation of the zero directions.
    """

    origin: ca.SX
    angle_parts: tuple
    zero: ca.DM

    @property
    def angle(self) -> ca.SX:
        """The frame's angle, ``theta`` plus the revolute joint angles down the tree.

        A new expression at every use, as one writes ``theta + gamma1`` each time by hand:
        with the same expression graph the paper's robot evaluates bit for bit as the
        hand-written model.
        """
        total = self.angle_parts[0]
        for part in self.angle_parts[1:]:
            total = total + part
        return total

    def _terms(self, local, shared: bool = False) -> list[list[tuple[float, ca.SX]]]:
        """The world components of ``R(angle) Z local`` as signed terms ``(sign, body)``.

        Zero terms are dropped and unit factors not formed, so that an axis-aligned
        description builds exactly the expressions one writes by hand (the paper's
        ``x + b sin(theta) + d1 sin(theta + gamma1)``).
        """
        w0, w1 = (float(v) for v in np.asarray(ca.mtimes(self.zero, ca.DM(local))).ravel())
        if shared:  # a direction: one angle for both components
            angle = self.angle
            c, s = ca.cos(angle), ca.sin(angle)
        else:  # a point: each trigonometric factor of its own
            c, s = ca.cos(self.angle), ca.sin(self.angle)
        rows = [[(c, w0), (s, -w1)], [(s, w0), (c, w1)]]
        return [[(1.0 if k > 0 else -1.0, expr if abs(k) == 1.0 else abs(k) * expr)
                 for expr, k in row if k != 0.0] for row in rows]

    def displaced(self, base: ca.SX, local, scale: ca.SX | None = None) -> ca.SX:
        """``base + scale * R(angle) Z local`` (``scale`` 1 when None), term by term."""
        out = []
        for i, terms in enumerate(self._terms(local)):
            value = base[i]
            for sign, body in terms:
                body = body if scale is None else scale * body
                value = value + body if sign > 0 else value - body
            out.append(value)
        return ca.vertcat(*out)

    def turn(self, local) -> ca.SX:
        """``R(angle) Z local``: a vector given in this frame, in the world."""
        out = []
        for terms in self._terms(local, shared=True):
            if not terms:
                out.append(ca.SX(0.0))
                continue
            sign, value = terms[0]
            value = value if sign > 0 else -value
            for sign, body in terms[1:]:
                value = value + body if sign > 0 else value - body
            out.append(value)
        return ca.vertcat(*out)

    @cached_property
    def axes(self) -> ca.SX:
        """The frame's x and y axes in the world, as columns."""
        return ca.horzcat(self.turn((1.0, 0.0)), self.turn((0.0, 1.0)))

    def point(self, local) -> ca.SX:
        """The world position of a point given in this frame."""
        return self.displaced(self.origin, local)


class MechanicalModel(ConstrainedLagrangian):
    """The constrained Lagrangian model of a described robot on ``SE(2) x S``.

    Parameters
    ----------
    robot : RobotDescription
        The description (with any parameter overrides already applied).

    Raises
    ------
    InputError
        The constraints are dependent, no regular choice of independent velocities exists
        over the joint bounds, or the reduced mass matrix ``B^T M B`` is singular there
        (a free velocity that moves no mass).

    Notes
    -----
    ``q = (x, y, theta, r)`` with ``r`` the joint coordinates in link order.  A revolute
    link's frame sits at its anchor, its x axis the zero direction turned by the joint
    angle; a prismatic link's frame is its parent's, moved by ``anchor + s direction``.
    The kinetic energy is ``sum (m |v_com|^2 + I omega^2) / 2`` over the body, the links
    and the contacts' point masses.  Contact ``i`` at ``s_i`` rolling along ``e_i`` gives
    the one-form ``e_i x ds_i`` (row ``i`` of ``W``).
    """

    singular_set = "where the contacts' constraints on the body are parallel (|xi_Q| = 0)"
    """Where the reduced model is singular, for messages."""

    def __init__(self, robot: RobotDescription) -> None:
        self.robot = robot
        nr = len(robot.links)
        self.group_index = (0, 1, 2)
        self.shape_index = tuple(range(3, 3 + nr))
        self.q = ca.SX.sym("q", 3 + nr)
        self.qdot = ca.SX.sym("qdot", 3 + nr)
        self.u = ca.SX.sym("u", len(robot.inputs))
        self.frames = self._frames()
        points = [self.frames[c.parent].point(robot.pair(c.point, f"contact {c.name!r} point"))
                  for c in robot.contacts]
        rates = [ca.jtimes(point, self.q, self.qdot) for point in points]  # eq. (3)
        self.L = self._kinetic_energy(rates)
        directions = [self.frames[c.parent].turn(_unit(c.direction)) for c in robot.contacts]
        self.S = ca.SX.zeros(len(robot.inputs), 3 + nr)
        for k, coord in enumerate(robot.actuated):
            self.S[k, 3 + robot.coordinates.index(coord)] = 1.0
        self._derive(points, directions, robot.c_roll, rates)
        with naming_robot(robot):  # a robot-wide refusal names the robot's file
            self.choice = choose_velocities(body_constraints(self.W, self.q, nr),
                                            robot.coordinates, self.bounds, robot.slaved,
                                            tuple(c.name for c in robot.contacts))
            self.v = ca.SX.sym("v", len(self.choice.free))
            self.B = self._basis(self.choice)
            self._check_inertia()

    # ------------------------------------------------------------------ kinematics
    def _frames(self) -> dict[str, Frame]:
        """Forward kinematics of the link tree, parents before children."""
        robot, q = self.robot, self.q
        frames = {"body": Frame(q[0:2], (q[2],), ca.DM.eye(2))}
        pending = list(enumerate(robot.links))
        while pending:
            k, link = pending.pop(0)
            if link.parent not in frames:
                pending.append((k, link))
                continue
            parent, joint, s = frames[link.parent], link.joint, q[3 + k]
            s = -s if joint.sense == -1 else s  # the coordinate's sense (docs/robots.md)
            anchor = robot.pair(joint.anchor, f"link {link.name!r} anchor")
            direction = _unit(joint.direction)
            if joint.kind == "revolute":
                dx, dy = direction
                zero = ca.mtimes(parent.zero, ca.DM([[dx, -dy], [dy, dx]]))
                frames[link.name] = Frame(parent.point(anchor), (*parent.angle_parts, s), zero)
            else:  # origin = parent point at the anchor, moved by s along the axis
                origin = parent.displaced(parent.point(anchor), direction, s)
                frames[link.name] = Frame(origin, parent.angle_parts, parent.zero)
        return frames

    def _kinetic_energy(self, contact_rates: list[ca.SX]) -> ca.SX:
        """``T = (sum_e I_e omega_e^2 + sum_e m_e |v_e|^2) / 2`` over every element with mass.

        The rotational terms come first (body, then links), then the translational ones
        (body, links, then the contacts' point masses), summed left to right and halved
        once: eq. (2)'s own order, so that the paper's robot built from its description
        evaluates exactly as the hand-written :class:`~rollerblader_ocp.paper.oracle.FullModel`.
        """
        robot, q, qdot = self.robot, self.q, self.qdot
        elements = [("body", robot.body)] + [(lk.name, lk.inertial) for lk in robot.links]
        terms = []
        for name, inertial in elements:
            inertia = robot.value(inertial.inertia, f"{name} inertia")
            if inertia:
                terms.append(inertia * ca.jtimes(self.frames[name].angle, q, qdot) ** 2)
        for name, inertial in elements:
            mass = robot.value(inertial.mass, f"{name} mass")
            if mass:
                com = self.frames[name].point(robot.pair(inertial.com, f"{name} com"))
                v = ca.jtimes(com, q, qdot)
                terms.append(mass * ca.dot(v, v))
        for c, v in zip(robot.contacts, contact_rates, strict=True):
            mass = robot.value(c.mass, f"contact {c.name!r} mass")
            if mass:  # the contact's velocity, shared with its constraint (eq. 3)
                terms.append(mass * ca.dot(v, v))
        total = terms[0] if terms else ca.SX(0.0)
        for term in terms[1:]:
            total = total + term
        return 0.5 * total

    @property
    def bounds(self) -> list[tuple[float, float]]:
        """The joint coordinates' default bounds: the region of interest."""
        return [lk.joint.bounds for lk in self.robot.links]

    # ------------------------------------------------------------------ velocities
    def _basis(self, choice: VelocityChoice) -> ca.SX:
        """``B(q)`` with ``qdot = B v``: the slaved components solved from ``W``."""
        nq = self.nq
        if choice.frame == "world":
            T = ca.SX.eye(nq)
        else:
            T = ca.diagcat(body_to_world(self.q[2]), ca.SX.eye(nq - 3))
        Ww = ca.mtimes(self.W, T)
        free, slaved = list(choice.free), list(choice.slaved)
        solved = -ca.solve(Ww[:, slaved], Ww[:, free])
        rows = []
        for i in range(nq):
            if i in free:
                e = ca.SX.zeros(1, len(free))
                e[free.index(i)] = 1.0
                rows.append(e)
            else:
                rows.append(solved[slaved.index(i), :])
        return ca.simplify(ca.mtimes(T, ca.vertcat(*rows)))

    def _check_inertia(self) -> None:
        """Refuse a model whose ``B^T M B`` is singular at a sampled shape."""
        fn = ca.Function("Mr", [self.q], [ca.mtimes([self.B.T, self.M, self.B])])
        for r in sample_shapes(self.bounds, 16):
            Mr = np.asarray(fn(np.concatenate([[0.0, 0.0, 0.0], r])), dtype=float)
            eig, vec = np.linalg.eigh(0.5 * (Mr + Mr.T)) if Mr.size else (np.ones(1), None)
            if not eig.min() > 1e-12 * max(1.0, eig.max()):
                names = ", ".join(self.choice.free_names)
                raise InputError(f"{self._massless_key(vec[:, 0])}the mass matrix on the free "
                                 f"velocities ({names}) is singular at shape "
                                 f"{tuple(round(float(v), 4) for v in r)}: some free motion "
                                 "moves no mass or inertia; give it a mass or an inertia")

    def _massless_key(self, null: np.ndarray) -> str:
        """``key '...': ``: the robot-file tables of what a massless free motion ``null``
        (over the free velocities) moves: the links of its joint rates, else the body."""
        big = np.abs(null) > 0.1 * np.max(np.abs(null))
        moved = [n for n, b in zip(self.choice.free_names, big, strict=True) if b]
        links = [i for i, lk in enumerate(self.robot.links)
                 if f"{lk.joint.coordinate}dot" in moved]
        if not links:
            return "key 'body': "
        named = ", ".join(repr(self.robot.links[i].name) for i in links)
        keys = ", ".join(f"links[{i}]" for i in links)
        return f"key '{keys}' (link{'s' if len(links) > 1 else ''} {named}): "

    # ------------------------------------------------------------------ names
    @cached_property
    def layout(self) -> Layout:
        """``q``'s names and groups: ``pose``, ``position``, ``shape``, ``revolute``,
        ``prismatic``, ``actuated``, ``passive``."""
        robot = self.robot
        kinds = {kind: tuple(3 + k for k, lk in enumerate(robot.links) if lk.joint.kind == kind)
                 for kind in ("revolute", "prismatic")}
        actuated = tuple(3 + robot.coordinates.index(c) for c in robot.actuated)
        passive = tuple(i for i in self.shape_index if i not in actuated)
        return Layout(POSE + robot.coordinates,
                      {"pose": (0, 1, 2), "position": (0, 1), "shape": self.shape_index,
                       **kinds, "actuated": actuated, "passive": passive})

    @cached_property
    def velocity_layout(self) -> Layout:
        """``v``'s names (the free velocities)."""
        return Layout(self.choice.free_names)

    @cached_property
    def input_layout(self) -> Layout:
        """``u``'s names, one per actuated joint."""
        return Layout(self.robot.inputs)

    def parameter_values(self) -> dict[str, float]:
        """The description's parameters, by name (for result summaries)."""
        return dict(self.robot.parameters)

    def identity(self) -> dict:
        """Summary keys naming the robot: its name, the file it was read from, and its joint
        coordinates' bounds (a problem's ``[joint_bounds]`` may have changed them)."""
        return {"robot": self.robot.name, "robot_file": self.robot.source,
                "joint_bounds": {lk.joint.coordinate: [float(v) for v in lk.joint.bounds]
                                 for lk in self.robot.links}}

    # ------------------------------------------------------------------ Functions
    def angular_momentum_about(self, c: ca.SX) -> ca.SX:
        """Total angular momentum about the point ``c``, element by element."""
        robot, q, qdot = self.robot, self.q, self.qdot
        total = ca.SX(0.0)

        def moment(pos, mass):
            rel, vel = pos - c, ca.jtimes(pos, q, qdot)
            return mass * (rel[0] * vel[1] - rel[1] * vel[0])

        for name, inertial in [("body", robot.body)] + [(lk.name, lk.inertial)
                                                       for lk in robot.links]:
            frame = self.frames[name]
            total = total + robot.value(inertial.inertia) * ca.jtimes(frame.angle, q, qdot)
            total = total + moment(frame.point(robot.pair(inertial.com)),
                                   robot.value(inertial.mass))
        for contact, s in zip(robot.contacts, self.points, strict=True):
            total = total + moment(s, robot.value(contact.mass))
        return total

    @cached_property
    def contact_positions(self) -> ca.Function:
        """``(q) -> s_i``: every contact's position, named ``<contact>:point``.

        The output names contain ``:``, which no robot element's name can: a contact named
        like the argument (``q``) cannot clash with it."""
        return ca.Function("contact_positions", [self.q], self.points, ["q"],
                           [point_key(c.name) for c in self.robot.contacts])

    @cached_property
    def contact_velocities(self) -> ca.Function:
        """``(q, qdot) -> sdot_i``: eq. (3) for every contact."""
        return ca.Function("contact_velocities", [self.q, self.qdot], self.point_rates,
                           ["q", "qdot"], [f"{c.name}_dot" for c in self.robot.contacts])

    @cached_property
    def drawing_geometry(self) -> ca.Function:
        """``(q) -> (centre, heading, lateral, <link>:origin, <link>:anchor, ...,
        <contact>:point, <contact>:roll, ...)``.

        Notes
        -----
        Every name derived from a robot element contains ``:``, which an element's name (an
        identifier) cannot: no element can clash with another's derived name, with the body's
        three or with the argument ``q``.
        The points and unit directions a figure draws: the body frame, each link
        frame's origin and each contact with its rolling direction, all from the model's
        own kinematics.  :attr:`segments` says which points a figure joins.
        """
        body = self.frames["body"]
        outs = [body.origin, body.axes[:, 0], body.axes[:, 1]]
        names = ["centre", "heading", "lateral"]
        for link in self.robot.links:
            outs.append(self.frames[link.name].origin)
            names.append(origin_key(link.name))
            outs.append(self.frames[link.parent].point(self.robot.pair(link.joint.anchor)))
            names.append(anchor_key(link.name))
        for c, s, e in zip(self.robot.contacts, self.points, self.directions, strict=True):
            outs += [s, e]
            names += [point_key(c.name), roll_key(c.name)]
        return ca.Function("drawing_geometry", [self.q], outs, ["q"], names)

    @cached_property
    def segments(self) -> tuple[tuple[str, str], ...]:
        """Pairs of :attr:`drawing_geometry` points a figure joins with a line.

        Each link is drawn from its anchor to its origin (a prismatic link's extension)
        and from its origin to every child joint and contact it carries.
        """
        out = []
        children: dict[str, list[str]] = {}
        for link in self.robot.links:
            out.append((anchor_key(link.name), origin_key(link.name)))
            children.setdefault(link.parent, []).append(anchor_key(link.name))
        for c in self.robot.contacts:
            children.setdefault(c.parent, []).append(point_key(c.name))
        for link in self.robot.links:
            out += [(origin_key(link.name), child) for child in children.get(link.name, [])]
        out += [("centre", child) for child in children.get("body", [])]
        return tuple(out)


def point_key(contact: str) -> str:
    """The drawing-geometry key of a contact's position (``:`` is in no element's name)."""
    return f"{contact}:point"


def roll_key(contact: str) -> str:
    """The drawing-geometry key of a contact's rolling direction."""
    return f"{contact}:roll"


def origin_key(link: str) -> str:
    """The drawing-geometry key of a link frame's origin."""
    return f"{link}:origin"


def anchor_key(link: str) -> str:
    """The drawing-geometry key of a link's joint anchor in its parent."""
    return f"{link}:anchor"


def _unit(direction) -> tuple[float, float]:
    dx, dy = (float(v) for v in direction)
    n = float(np.hypot(dx, dy))
    return dx / n, dy / n




@lru_cache(maxsize=32)
def model_of(robot: RobotDescription) -> MechanicalModel:
    """The :class:`MechanicalModel` of ``robot`` (a description with its parameters applied),
    one per description: the models of equal descriptions share their CasADi Functions."""
    return MechanicalModel(robot)


__all__ = ["Frame", "MechanicalModel", "anchor_key", "model_of", "origin_key", "point_key",
           "roll_key"]
