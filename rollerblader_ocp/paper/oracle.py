"""Full constrained Lagrangian model of the ROLLERBLADER (paper, Section III).

Everything here is derived symbolically with CasADi from three ingredients only:
the skate positions (the definitions just before eq. (3)), the Lagrangian (eq. 2)
and the unexpanded no-slip conditions ``ydot_i cos(theta+gamma_i) - xdot_i
sin(theta+gamma_i) = 0``.  The skate velocities (eq. 3), the constraint one-forms
(eq. 6-7), the mass matrix, the Coriolis terms and a basis of the constraint
distribution are all obtained by automatic differentiation, never transcribed.
"""

from __future__ import annotations

from functools import cached_property

import casadi as ca
import numpy as np

from rollerblader_ocp.core.layout import Q, U, V
from rollerblader_ocp.core.se2 import rotate, rotation
from rollerblader_ocp.model.lagrangian import ConstrainedLagrangian
from rollerblader_ocp.model.velocities import VelocityChoice
from rollerblader_ocp.paper.parameters import Parameters

Q_NAMES = Q.names
"""Names of the generalized coordinates q."""

V_NAMES = V.names
"""Names of the minimal (independent) velocities v, with qdot = B(q) v."""

U_NAMES = U.names
"""Names of the inputs, acting on (gamma1, d1, gamma2, d2)."""

SHAPE_INDEX = tuple(Q.index("shape"))
GROUP_INDEX = tuple(Q.index("pose"))
FREE_INDEX = tuple(Q.index("free"))  # coordinates whose velocities are independent
SLAVED_INDEX = tuple(Q.index("slaved"))  # d1, d2: their velocities are fixed by the constraints


class FullModel(ConstrainedLagrangian):
    """Torque-driven constrained Lagrangian model on Q = SE(2) x S x R x S x R.

    The paper's robot written by hand (the skate positions, eq. 2 and the no-slip
    conditions); ``robots/rollerblader.toml`` describes the same robot as data, and this
    class is the oracle the description is tested against (tests/test_mechanics.py).

    Parameters
    ----------
    params : Parameters, optional
        Physical parameters; the paper's values by default.

    Notes
    -----
    The equations of motion are those of :class:`ConstrainedLagrangian` with ``W`` the
    2x7 matrix of the constraint one-forms (eq. 6-7) and
    ``S^T u = (0, 0, 0, tau_gamma1, f_d1, tau_gamma2, f_d2)``.  The mass matrix is
    positive definite and ``W`` has full row rank for every q (its d1, d2 columns
    are ``diag(-1, 1)``), so the model is regular everywhere, including
    gamma1 = gamma2 = 0 where the reduced model of Section IV is singular.

    Two independent routes to the accelerations are provided: the KKT system
    (which also yields the constraint forces ``lambda``) and the projection on
    the minimal velocities ``v = (xdot, ydot, thetadot, gamma1dot, gamma2dot)``
    with ``qdot = B(q) v``, the columns of ``B`` being a basis of D_q.
    """

    group_index = GROUP_INDEX
    shape_index = SHAPE_INDEX
    layout = Q
    velocity_layout = V
    input_layout = U
    bounds = ((-0.8, 0.8), (0.1, 0.15), (-0.8, 0.8), (0.1, 0.15))
    """The paper's envelope of the shape (Section V)."""
    singular_set = "sin(gamma1) = sin(gamma2) = 0"
    """Where the reduced model is singular, for messages."""
    choice = VelocityChoice("world", Q.renamed("dot").names, SLAVED_INDEX, 1.0, 0)
    """The independent velocities: every rate but ``d1dot, d2dot`` (the paper's choice)."""

    def __init__(self, params: Parameters | None = None) -> None:
        self.params = params if params is not None else Parameters()
        p = self.params
        self.q = ca.SX.sym("q", 7)
        self.qdot = ca.SX.sym("qdot", 7)
        self.v = ca.SX.sym("v", 5)
        self.u = ca.SX.sym("u", 4)
        x, y, th, g1, d1, g2, d2 = ca.vertsplit(self.q)

        # Skate positions in the inertial frame (definitions before eq. 3).
        self.s1 = ca.vertcat(
            x + p.b * ca.sin(th) + d1 * ca.sin(th + g1),
            y - p.b * ca.cos(th) - d1 * ca.cos(th + g1),
        )
        self.s2 = ca.vertcat(
            x - p.b * ca.sin(th) - d2 * ca.sin(th + g2),
            y + p.b * ca.cos(th) + d2 * ca.cos(th + g2),
        )
        # eq. (3): skate velocities by the chain rule.
        self.s1dot = ca.jtimes(self.s1, self.q, self.qdot)
        self.s2dot = ca.jtimes(self.s2, self.q, self.qdot)

        xd, yd, thd, g1d, _, g2d, _ = ca.vertsplit(self.qdot)
        # eq. (2): the Lagrangian (kinetic energy only; the motion is planar).
        self.L = 0.5 * (
            p.Ic * thd**2
            + p.Ip * (thd + g1d) ** 2
            + p.Ip * (thd + g2d) ** 2
            + p.M * (xd**2 + yd**2)
            + p.m * ca.dot(self.s1dot, self.s1dot)
            + p.m * ca.dot(self.s2dot, self.s2dot)
        )
        # Skate i rolls along e_i = (cos phi_i, sin phi_i): no-slip conditions
        # ydot_i cos(phi_i) - xdot_i sin(phi_i) = 0, eq. (6)-(7).
        phi1, phi2 = th + g1, th + g2
        self.e1 = ca.vertcat(ca.cos(phi1), ca.sin(phi1))
        self.e2 = ca.vertcat(ca.cos(phi2), ca.sin(phi2))
        self.S = ca.SX.zeros(4, 7)
        for k, i in enumerate(SHAPE_INDEX):
            self.S[k, i] = 1.0
        self._derive([self.s1, self.s2], [self.e1, self.e2], p.c_roll, [self.s1dot, self.s2dot])
        # Basis of D_q = ker W: free velocities v, slaved (d1dot, d2dot).
        W_free = self.W[:, list(FREE_INDEX)]
        W_slaved = self.W[:, list(SLAVED_INDEX)]
        slaved = -ca.solve(W_slaved, W_free)
        rows = []
        for i in range(7):
            if i in FREE_INDEX:
                e = ca.SX.zeros(1, 5)
                e[FREE_INDEX.index(i)] = 1.0
                rows.append(e)
            else:
                rows.append(slaved[SLAVED_INDEX.index(i), :])
        self.B = ca.simplify(ca.vertcat(*rows))

    def parameter_values(self) -> dict[str, float]:
        """The physical parameters, by name (for result summaries)."""
        return self.params.as_dict()

    def identity(self) -> dict:
        """Summary keys naming the robot: none for the paper's (the default robot)."""
        return {}

    def angular_momentum_about(self, c: ca.SX) -> ca.SX:
        """Total angular momentum about the point ``c`` [kg m^2/s], body by body.

        Notes
        -----
        The platform, the two legs and the two skates each contribute their spin and
        the moment of their linear momentum about ``c``; used to check eq. (13).
        """
        P, q, qdot = self.params, self.q, self.qdot

        def moment(pos, vel, mass):
            rel = pos - c
            return mass * (rel[0] * vel[1] - rel[1] * vel[0])

        thd = qdot[2]
        return (
            P.Ic * thd
            + P.Ip * (thd + qdot[3])
            + P.Ip * (thd + qdot[5])
            + moment(q[0:2], qdot[0:2], P.M)
            + moment(self.s1, self.s1dot, P.m)
            + moment(self.s2, self.s2dot, P.m)
        )

    # ------------------------------------------------------------------ Functions
    @cached_property
    def skate_positions(self) -> ca.Function:
        """``(q) -> (s1, s2)``: skate positions in the inertial frame."""
        return ca.Function("skate_positions", [self.q], [self.s1, self.s2], ["q"], ["s1", "s2"])

    @cached_property
    def skate_velocities(self) -> ca.Function:
        """``(q, qdot) -> (s1dot, s2dot)``: eq. (3)."""
        return ca.Function(
            "skate_velocities", [self.q, self.qdot], [self.s1dot, self.s2dot],
            ["q", "qdot"], ["s1dot", "s2dot"],
        )

    @cached_property
    def drawing_geometry(self) -> ca.Function:
        """``(q) -> (centre, heading, lateral, joint1, joint2, tip1, tip2, roll1, roll2)``.

        Notes
        -----
        The points and unit directions that figures draw, from the same kinematics as
        the model: the platform centre ``(x, y)``, the body x and y axes, the leg joints
        at the body points ``(0, -b)`` and ``(0, +b)``, the leg tips (the skate
        positions ``s1``, ``s2``) and the rolling directions
        ``(cos(theta + gamma_i), sin(theta + gamma_i))`` of the skates.
        """
        q, b = self.q, self.params.b
        th, g1, g2 = q[2], q[3], q[5]
        R = rotation(th)
        centre = q[0:2]
        outs = [
            centre, R[:, 0], R[:, 1],
            centre + ca.mtimes(R, ca.DM([0.0, -b])), centre + ca.mtimes(R, ca.DM([0.0, b])),
            self.s1, self.s2,
            ca.vertcat(ca.cos(th + g1), ca.sin(th + g1)),
            ca.vertcat(ca.cos(th + g2), ca.sin(th + g2)),
        ]
        names = ["centre", "heading", "lateral", "joint1", "joint2", "tip1", "tip2", "roll1",
                 "roll2"]
        return ca.Function("drawing_geometry", [q], outs, ["q"], names)


def group_action(h: tuple[float, float, float], q, qdot):
    """Apply the left SE(2) action Phi_h and its tangent map (eq. 1).

    Parameters
    ----------
    h : tuple of float
        Group element ``(x1, y1, alpha)``.
    q, qdot : array_like
        Configuration and velocity (length 7).

    Returns
    -------
    tuple of casadi.DM
        ``(Phi_h(q), T Phi_h qdot)``.
    """
    x1, y1, alpha = h
    q_new = np.array(q, dtype=float).ravel()
    qdot_new = np.array(qdot, dtype=float).ravel()
    q_new[0:2] = rotate(alpha, q_new[0:2]) + np.array([x1, y1])
    q_new[2] += alpha
    qdot_new[0:2] = rotate(alpha, qdot_new[0:2])
    return ca.DM(q_new), ca.DM(qdot_new)
