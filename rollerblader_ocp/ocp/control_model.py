"""The control models an OCP can use: ``zdot = ode(z, u)``, with maps to and from ``(q, qdot)``.

:class:`ControlModel` is the common interface; :class:`FullControlModel` (minimal
velocities, regular everywhere) and :class:`ReducedControlModel` (eq. 15-17, singular
on ``sin(gamma1) = sin(gamma2) = 0``) implement it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from functools import cached_property

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.layout import Layout
from rollerblader_ocp.core.se2 import body_to_world, world_velocity
from rollerblader_ocp.model.lagrangian import ConstrainedLagrangian
from rollerblader_ocp.model.mechanics import model_of
from rollerblader_ocp.model.reduced import SINGULAR_TOL, ReducedModel
from rollerblader_ocp.ocp.problem import BoundaryState
from rollerblader_ocp.ocp.transcription import BoundaryLink
from rollerblader_ocp.robot.description import RobotDescription

CONSTRAINT_TOL = 1e-8
"""Largest ``|W(q) qdot|`` accepted for a boundary state (eq. 6-7)."""


class ControlModel(ABC):
    """A control-affine model ``zdot = ode(z, u)`` in its own state coordinates ``z``.

    Parameters
    ----------
    full : ConstrainedLagrangian
        The full model (parameters, constraints, kinematics).
    """

    name: str
    layout: Layout

    def __init__(self, full: ConstrainedLagrangian) -> None:
        self.full = full

    @property
    @abstractmethod
    def ode(self) -> ca.Function:
        """``(z, u) -> zdot``."""

    @property
    def nx(self) -> int:
        """State dimension."""
        return len(self.layout)

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the entries of z."""
        return self.layout.names

    def encode(self, state: BoundaryState, which: str = "state") -> np.ndarray:
        """The model state z of a boundary state ``(q, qdot)``.

        Raises
        ------
        InputError
            If ``qdot`` violates the skate constraints, or the model cannot represent
            the state (the reduced model on its singular set).
        """
        q, qdot = np.asarray(state.q, dtype=float), np.asarray(state.qdot, dtype=float)
        W = np.asarray(self.full.constraint_forms(q), dtype=float)
        resid = float(np.max(np.abs(W @ qdot)))
        if resid > CONSTRAINT_TOL:
            raise InputError(f"key '{which}': the {which} velocity violates the rolling "
                             f"constraints (eq. 6-7 residual {resid:.3g})")
        self.check_representable(q, which)
        return self.encode_loose(q, qdot)

    def check_representable(self, q: np.ndarray, which: str) -> None:
        """Raise :class:`InputError` if the model cannot represent configuration ``q``.

        The base model represents every configuration.
        """
        return None

    def check_guess(self, X: np.ndarray, t: np.ndarray, name: str) -> None:
        """Raise :class:`InputError` if a node of the guess ``X`` cannot be represented."""
        return None

    @abstractmethod
    def invariant(self, z: ca.SX) -> ca.SX:
        """The SE(2)-invariant part of the state ``z``: shape, shape rates, body velocity.

        Two states with the same invariant part differ by a rigid motion of the plane.
        """

    @cached_property
    def invariant_state(self) -> ca.Function:
        """``(z) -> s``: :meth:`invariant` as a Function."""
        z = ca.SX.sym("z", self.nx)
        return ca.Function("invariant_state", [z], [self.invariant(z)], ["z"], ["s"])

    def periodic_link(self, displacement) -> BoundaryLink:
        """The periodicity conditions of a steady gait: ``residual(z_0, z_N) = 0``.

        Parameters
        ----------
        displacement : tuple of float
            ``(dx, dy, dtheta)`` per period, in the body frame of the start.

        Returns
        -------
        BoundaryLink
            The residual ``(g_N - g_0 * dg, s(z_N) - s(z_0))`` with ``s`` the invariant
            part (:meth:`invariant`); everything but the start pose is free at both ends.
            ``dg`` is the residual's third input, the link's parameter (an NLP parameter,
            so that one compiled NLP serves every stride).

        Notes
        -----
        ``g_0 * dg = (x_0 + R(theta_0) (dx, dy), theta_0 + dtheta)`` (eq. 1).
        """
        z0, zN, dg = ca.SX.sym("z0", self.nx), ca.SX.sym("zN", self.nx), ca.SX.sym("dg", 3)
        pose = self.layout.index("pose")
        g0, gN = z0[pose], zN[pose]
        target = ca.vertcat(g0[0:2] + ca.mtimes(body_to_world(g0[2])[0:2, 0:2], dg[0:2]),
                            g0[2] + dg[2])
        residual = ca.vertcat(gN - target, self.invariant(zN) - self.invariant(z0))
        start_free = np.ones(self.nx, dtype=bool)
        start_free[pose] = False
        return BoundaryLink(ca.Function("periodicity", [z0, zN, dg], [residual]), start_free,
                            np.ones(self.nx, dtype=bool),
                            np.asarray(displacement, dtype=float).ravel())

    @abstractmethod
    def encode_loose(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """The model state of ``(q, qdot)`` without checks (for initial guesses)."""

    @abstractmethod
    def to_full(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qdot)`` for each row of ``z`` (n, nx): two (n, 7) arrays."""


class FullControlModel(ControlModel):
    """Torque-driven full model, ``z = (q, v)`` with ``qdot = B(q) v`` (:attr:`ode` of the
    full model); regular everywhere.  For the paper's robot ``v = (xdot, ydot, thetadot,
    gamma1dot, gamma2dot)``; a described robot's ``v`` is its velocity choice
    (:mod:`rollerblader_ocp.model.velocities`)."""

    name = "full"

    @cached_property
    def layout(self) -> Layout:
        """``z = (q, v)`` (equal to ``FULL_STATE`` for the paper's robot)."""
        q, v = self.full.layout, self.full.velocity_layout
        nq = len(q)
        return Layout(q.names + v.names,
                      {"q": tuple(range(nq)), "pose": (0, 1, 2), "shape": self.full.shape_index,
                       "v": tuple(range(nq, nq + len(v)))})

    @property
    def ode(self) -> ca.Function:
        """``(z, u) -> zdot``: the full model's minimal-velocity ODE."""
        return self.full.ode

    def invariant(self, z: ca.SX) -> ca.SX:
        """``(r, xi, free shape rates)``: the shape, the body velocity (eq. 5) and the free
        shape rates (the slaved rates follow from the constraints); with body velocities
        ``v`` itself is invariant."""
        q, v = z[self.layout.index("q")], z[self.layout.index("v")]
        r = q[list(self.full.shape_index)]
        if self.full.choice.frame == "body":
            return ca.vertcat(r, v)
        xi = ca.mtimes(body_to_world(q[2]).T, v[0:3])
        return ca.vertcat(r, xi, v[3:])

    def encode_loose(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """``z = (q, v)`` with ``v`` the free entries of ``qdot`` (or of ``(xi, rdot)``)."""
        q, w = np.asarray(q, dtype=float), np.array(qdot, dtype=float)
        if self.full.choice.frame == "body":
            c, s = np.cos(q[2]), np.sin(q[2])
            w[0:2] = (c * qdot[0] + s * qdot[1], -s * qdot[0] + c * qdot[1])
        return np.concatenate([q, w[list(self.full.choice.free)]])

    def to_full(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``q`` and ``qdot = B(q) v`` row by row."""
        z = np.atleast_2d(np.asarray(z, dtype=float))
        n = z.shape[0]
        q = self.layout.take(z, "q")
        v = self.layout.take(z, "v")
        Bs = np.asarray(self.full.distribution_basis.map(n)(q.T), dtype=float)
        qdot = np.einsum("ijk,kj->ki", Bs.reshape(q.shape[1], v.shape[1], n, order="F"), v)
        return q, qdot


class ReducedControlModel(ControlModel):
    """Torque-driven reduced model, ``z = (g, r, rdot, p)`` (:attr:`ReducedModel.ode`,
    eq. 15-17); singular where ``sin(gamma1) = sin(gamma2) = 0``."""

    name = "reduced"

    @cached_property
    def reduced(self) -> ReducedModel:
        """The reduced model."""
        return ReducedModel(self.full)

    @cached_property
    def layout(self) -> Layout:
        """``z = (g, r, rdot, p)``: ``REDUCED_STATE`` for the paper's robot."""
        return self.reduced.state_layout

    @property
    def ode(self) -> ca.Function:
        """``(z, u) -> zdot``: :attr:`ReducedModel.ode`."""
        return self.reduced.ode

    def check_guess(self, X: np.ndarray, t: np.ndarray, name: str) -> None:
        """Refuse a guess with a node on the singular set, where the reduced ODE is 0/0.

        A periodic problem's straight guess sits at the middle of the shape bounds, which
        is ``gamma1 = gamma2 = 0`` for bounds symmetric about 0.
        """
        shapes = self.layout.take(np.asarray(X, dtype=float), "shape")
        measure = np.asarray(self.reduced.singularity_measure.map(len(shapes))(shapes.T),
                             dtype=float).ravel()
        bad = np.flatnonzero(~(measure >= SINGULAR_TOL))
        if bad.size:
            k = int(bad[0])
            raise InputError(f"key 'guess.candidates': guess {name!r}: its node at t = "
                             f"{t[k]:.4g} s (shape "
                             f"{tuple(round(float(v), 6) for v in shapes[k])}) is on the "
                             f"reduced model's singular set {self.full.singular_set}; use "
                             "model = \"full\" or another guess")

    def check_representable(self, q: np.ndarray, which: str) -> None:
        """Refuse a shape on the singular set (InputError naming ``which``)."""
        try:
            self.reduced.check_regular(self.full.layout.take(q, "shape"))
        except InputError as exc:
            raise InputError(f"key '{which}': model 'reduced' (key 'ocp.model') cannot pose "
                             f"the {which} state: {exc}") from None

    def invariant(self, z: ca.SX) -> ca.SX:
        """``(r, rdot, p)``: the whole state but the pose (p is SE(2)-invariant)."""
        return ca.vertcat(*(z[self.layout.index(k)] for k in ("shape", "rdot", "p")))

    def encode_loose(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """``z = (q, rdot, p)``; p is taken as 0 near the singular set, where it is undefined."""
        measure = float(self.reduced.singularity_measure(self.full.layout.take(q, "shape")))
        p = float(self.reduced.momentum(q, qdot)) if measure > 1e-6 else 0.0
        return np.concatenate([q, np.asarray(qdot)[list(self.full.shape_index)], [p]])

    def to_full(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``q`` and ``qdot = (gdot, rdot)`` with ``gdot`` from eq. (15) and (5)."""
        z = np.atleast_2d(np.asarray(z, dtype=float))
        n = z.shape[0]
        q, rdot = self.layout.take(z, "q"), self.layout.take(z, "rdot")
        layout = self.full.layout
        xi = self.reduced.body_velocity.map(n)(layout.take(q, "shape").T, rdot.T,
                                               self.layout.take(z, "p").T)
        gdot = world_velocity(layout.take(q, "pose"), np.asarray(xi, dtype=float).T)
        return q, np.column_stack([gdot, rdot])


MODELS = {"full": FullControlModel, "reduced": ReducedControlModel}


def full_model(robot: RobotDescription) -> ConstrainedLagrangian:
    """The mechanical model of ``robot`` (a description with its parameters applied)."""
    return model_of(robot)


def control_model(name: str, robot: RobotDescription) -> ControlModel:
    """Build the ``"full"`` or ``"reduced"`` control model of ``robot``.

    Parameters
    ----------
    name : str
        ``"full"`` or ``"reduced"``.
    robot : RobotDescription
        The robot, its parameters applied.

    Raises
    ------
    InputError
        For any other name, or a robot whose reduced model does not exist.
    """
    if name not in MODELS:
        raise InputError(f"unknown model {name!r} (expected full or reduced)")
    model = MODELS[name](full_model(robot))
    if name == "reduced":
        try:
            model.reduced  # noqa: B018 - refuse a robot without a reduced model now
        except InputError as exc:  # the problem file's key chose the model
            raise InputError(f"key 'ocp.model': {exc}") from None
    return model


__all__ = ["ControlModel", "FullControlModel", "ReducedControlModel", "control_model",
           "full_model"]
