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

from rollerblader_ocp.layout import Q, U, V
from rollerblader_ocp.parameters import Parameters
from rollerblader_ocp.se2 import rotate, rotation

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


class FullModel:
    """Torque-driven constrained Lagrangian model on Q = SE(2) x S x R x S x R.

    Parameters
    ----------
    params : Parameters, optional
        Physical parameters; the paper's values by default.

    Notes
    -----
    The equations of motion are the Lagrange-d'Alembert equations

    .. math::

        M(q)\\ddot q + c(q,\\dot q) = S^T u + Q_{roll}(q, \\dot q) + W(q)^T \\lambda,
        \\qquad W(q)\\dot q = 0,

    with ``W`` the 2x7 matrix of the constraint one-forms (eq. 6-7) and
    ``S^T u = (0, 0, 0, tau_gamma1, f_d1, tau_gamma2, f_d2)`` and ``Q_roll`` the rolling
    resistance (zero for ``c_roll = 0``, the paper's model).  The mass matrix is
    positive definite and ``W`` has full row rank for every q (its d1, d2 columns
    are ``diag(-1, 1)``), so the model is regular everywhere, including
    gamma1 = gamma2 = 0 where the reduced model of Section IV is singular.

    Two independent routes to the accelerations are provided: the KKT system
    (which also yields the constraint forces ``lambda``) and the projection on
    the minimal velocities ``v = (xdot, ydot, thetadot, gamma1dot, gamma2dot)``
    with ``qdot = B(q) v``, the columns of ``B`` being a basis of D_q.
    """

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
        self.dL_dqdot = ca.gradient(self.L, self.qdot)
        self.M = ca.hessian(self.L, self.qdot)[0]
        # c(q, qdot) = d/dt(dL/dqdot) - dL/dq - M qddot
        self.c = ca.jtimes(self.dL_dqdot, self.q, self.qdot) - ca.gradient(self.L, self.q)

        # No-slip conditions, unexpanded form: ydot_i cos(phi_i) - xdot_i sin(phi_i) = 0.
        phi1, phi2 = th + g1, th + g2
        omega = ca.vertcat(
            self.s1dot[1] * ca.cos(phi1) - self.s1dot[0] * ca.sin(phi1),
            self.s2dot[1] * ca.cos(phi2) - self.s2dot[0] * ca.sin(phi2),
        )
        # eq. (6)-(7): the constraint one-forms are linear in qdot.
        self.W = ca.jacobian(omega, self.qdot)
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
        self.S = ca.SX.zeros(4, 7)
        for k, i in enumerate(SHAPE_INDEX):
            self.S[k, i] = 1.0

        self._rolling_resistance(phi1, phi2)

    def _rolling_resistance(self, phi1: ca.SX, phi2: ca.SX) -> None:
        """``Q_roll`` and the dissipated power ``D`` from the skate forces.

        Skate i rolls along ``e_i = (cos phi_i, sin phi_i)`` and the ground pushes back at its
        contact point with ``F_i = -c_roll (sdot_i . e_i) e_i``; the generalized force is
        ``Q_roll = sum_i (ds_i/dq)^T F_i`` (virtual work), linear in qdot.
        """
        c_roll = self.params.c_roll
        self.e1 = ca.vertcat(ca.cos(phi1), ca.sin(phi1))
        self.e2 = ca.vertcat(ca.cos(phi2), ca.sin(phi2))
        self.roll_speeds = ca.vertcat(ca.dot(self.s1dot, self.e1), ca.dot(self.s2dot, self.e2))
        if self.params.frictionless:
            self.Q_roll = ca.SX.zeros(7)  # no term at all: the paper's model, bit for bit
        else:
            F1 = -c_roll * self.roll_speeds[0] * self.e1
            F2 = -c_roll * self.roll_speeds[1] * self.e2
            self.Q_roll = (ca.jtimes(self.s1, self.q, F1, True)
                           + ca.jtimes(self.s2, self.q, F2, True))
        self.dissipation = c_roll * ca.sumsqr(self.roll_speeds)  # -Q_roll . qdot >= 0

    def applied_forces(self, qdot: ca.SX) -> ca.SX:
        """``S^T u - c(q, qdot) + Q_roll(q, qdot)`` with ``qdot`` substituted.

        Notes
        -----
        The right-hand side of ``M qddot = S^T u - c + Q_roll + W^T lambda``.  Without
        rolling resistance it is exactly ``S^T u - c`` (no zero term is added).
        """
        forces = ca.mtimes(self.S.T, self.u) - ca.substitute(self.c, self.qdot, qdot)
        if not self.params.frictionless:
            forces = forces + ca.substitute(self.Q_roll, self.qdot, qdot)
        return forces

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

    @cached_property
    def lagrangian(self) -> ca.Function:
        """``(q, qdot) -> L``: eq. (2), which is also the kinetic energy."""
        return ca.Function("L", [self.q, self.qdot], [self.L], ["q", "qdot"], ["L"])

    @cached_property
    def mass_matrix(self) -> ca.Function:
        """``(q) -> M(q)``, the Hessian of L in qdot."""
        return ca.Function("M", [self.q], [self.M], ["q"], ["M"])

    @cached_property
    def coriolis(self) -> ca.Function:
        """``(q, qdot) -> c``: Coriolis and centrifugal terms."""
        return ca.Function("c", [self.q, self.qdot], [self.c], ["q", "qdot"], ["c"])

    @cached_property
    def constraint_forms(self) -> ca.Function:
        """``(q) -> W(q)``: rows are the one-forms omega^1, omega^2 (eq. 6-7)."""
        return ca.Function("W", [self.q], [self.W], ["q"], ["W"])

    @cached_property
    def distribution_basis(self) -> ca.Function:
        """``(q) -> B(q)``: a 7x5 basis of D_q, regular for every q."""
        return ca.Function("B", [self.q], [self.B], ["q"], ["B"])

    def _qddot_kkt(self) -> tuple[ca.SX, ca.SX]:
        Wdot_qdot = ca.jtimes(ca.mtimes(self.W, self.qdot), self.q, self.qdot)
        K = ca.blockcat([[self.M, -self.W.T], [self.W, ca.SX.zeros(2, 2)]])
        rhs = ca.vertcat(self.applied_forces(self.qdot), -Wdot_qdot)
        sol = ca.solve(K, rhs)
        return sol[:7], sol[7:]

    @cached_property
    def kkt_dynamics(self) -> ca.Function:
        """``(q, qdot, u) -> (qddot, lambda)`` by the KKT system.

        Notes
        -----
        Solves ``M qddot - W^T lambda = S^T u - c`` together with the differentiated
        constraint ``W qddot + Wdot qdot = 0``.  ``lambda_i`` is the lateral force
        [N] exerted by the ground on skate i, along the unit normal
        ``(-sin(theta+gamma_i), cos(theta+gamma_i))``.
        """
        qdd, lam = self._qddot_kkt()
        return ca.Function(
            "kkt_dynamics", [self.q, self.qdot, self.u], [qdd, lam],
            ["q", "qdot", "u"], ["qddot", "lambda"],
        )

    @cached_property
    def _minimal(self) -> tuple[ca.SX, ca.SX]:
        qdot = ca.mtimes(self.B, self.v)
        M = self.M
        Bdot_v = ca.jtimes(qdot, self.q, qdot)  # (dB/dt) v with v held fixed
        Mr = ca.mtimes([self.B.T, M, self.B])
        rhs = ca.mtimes(self.B.T, self.applied_forces(qdot) - ca.mtimes(M, Bdot_v))
        vdot = ca.solve(Mr, rhs)
        return qdot, vdot

    @cached_property
    def dynamics(self) -> ca.Function:
        """``(q, v, u) -> (qdot, vdot)``: forward dynamics in minimal velocities.

        Notes
        -----
        With ``qdot = B v`` the Lagrange-d'Alembert principle projected on D_q gives
        ``B^T M B vdot = B^T (S^T u - c - M Bdot v)``.  ``B^T M B`` is positive
        definite for every q, so this 12-dimensional ODE is regular everywhere.
        """
        qdot, vdot = self._minimal
        return ca.Function(
            "dynamics", [self.q, self.v, self.u], [qdot, vdot], ["q", "v", "u"], ["qdot", "vdot"]
        )

    @cached_property
    def ode(self) -> ca.Function:
        """``(z, u) -> zdot`` with state ``z = (q, v)`` of dimension 12."""
        z = ca.vertcat(self.q, self.v)
        qdot, vdot = self._minimal
        zdot = ca.cse(ca.vertcat(qdot, vdot))  # common subexpressions: ~16% fewer operations
        return ca.Function("ode", [z, self.u], [zdot], ["z", "u"], ["zdot"])

    @cached_property
    def power(self) -> ca.Function:
        """``(q, qdot, u) -> P``: input power ``u . (gamma1dot, d1dot, gamma2dot, d2dot)``."""
        P = ca.dot(self.u, ca.mtimes(self.S, self.qdot))
        return ca.Function("power", [self.q, self.qdot, self.u], [P], ["q", "qdot", "u"], ["P"])

    @cached_property
    def rolling_resistance(self) -> ca.Function:
        """``(q, qdot) -> (Q_roll, D)``: generalized rolling-resistance force and dissipation.

        Notes
        -----
        ``Q_roll = sum_i (ds_i/dq)^T F_i`` with ``F_i = -c_roll (sdot_i . e_i) e_i``, and
        ``D = c_roll sum_i (sdot_i . e_i)^2 = -Q_roll . qdot >= 0``, the power the ground
        takes, so that ``dT/dt = u . rdot - D`` along any motion.  Both are zero when
        ``c_roll = 0``.
        """
        return ca.Function("rolling_resistance", [self.q, self.qdot],
                           [self.Q_roll, self.dissipation], ["q", "qdot"], ["Q_roll", "D"])

    @cached_property
    def prescribed_shape_dynamics(self) -> ca.Function:
        """``(q, qdot, rddot) -> (gddot, lambda, u)`` with the shape driven directly.

        Notes
        -----
        With ``r(t)`` prescribed (a rheonomic drive) the unknowns are the group
        accelerations, the two constraint multipliers and the four actuator
        efforts.  The group rows of the Lagrange-d'Alembert equations and the
        differentiated constraints give a 5x5 linear system in ``(gddot, lambda)``
        which is singular exactly where the group block of ``W`` loses rank, i.e.
        on the singular set sin(gamma1) = sin(gamma2) = 0.
        """
        g, r = list(GROUP_INDEX), list(SHAPE_INDEX)
        rdd = ca.SX.sym("rddot", 4)
        gdd = ca.SX.sym("gddot", 3)
        lam = ca.SX.sym("lam", 2)
        qdd = ca.SX.zeros(7)
        for k, i in enumerate(g):
            qdd[i] = gdd[k]
        for k, i in enumerate(r):
            qdd[i] = rdd[k]
        Wdot_qdot = ca.jtimes(ca.mtimes(self.W, self.qdot), self.q, self.qdot)
        resid = ca.mtimes(self.M, qdd) + self.c - ca.mtimes(self.W.T, lam)
        if not self.params.frictionless:
            resid = resid - self.Q_roll
        eqs = ca.vertcat(resid[g], ca.mtimes(self.W, qdd) + Wdot_qdot)
        unknowns = ca.vertcat(gdd, lam)
        J = ca.jacobian(eqs, unknowns)
        sol = -ca.solve(J, ca.substitute(eqs, unknowns, ca.SX.zeros(5)))
        u = ca.substitute(resid[r], unknowns, sol)
        return ca.Function(
            "prescribed_shape_dynamics", [self.q, self.qdot, rdd], [sol[:3], sol[3:], u],
            ["q", "qdot", "rddot"], ["gddot", "lambda", "u"],
        )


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
