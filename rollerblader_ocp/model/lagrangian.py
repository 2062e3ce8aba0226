"""The constrained Lagrangian mechanics every planar robot shares, from L and its contacts.

:class:`ConstrainedLagrangian` takes a kinetic energy ``L(q, qdot)``, the contact points
``s_i(q)`` with their rolling directions ``e_i(q)``, the input map ``S`` and a basis of
the allowed velocities, and derives, by automatic differentiation only: the contact
velocities (eq. 3), the constraint one-forms ``W`` (eq. 6-7, from ``e_i x sdot_i = 0``),
the mass matrix, the Coriolis terms, rolling resistance, the KKT dynamics with constraint
forces, the minimal-velocity dynamics and the prescribed-shape dynamics.  The paper's
robot (:class:`~rollerblader_ocp.paper.oracle.FullModel`) and every robot built from a
description (:class:`~rollerblader_ocp.model.mechanics.MechanicalModel`) are subclasses.
"""

from __future__ import annotations

from functools import cached_property

import casadi as ca


class ConstrainedLagrangian:
    """Lagrange-d'Alembert mechanics on ``Q = SE(2) x S`` with rolling constraints.

    Subclasses set ``q``, ``qdot``, ``v``, ``u`` (SX symbols), ``L``, ``S`` (inputs to
    generalized forces), ``group_index`` and ``shape_index`` and then call
    :meth:`_derive` with the contact points, their rolling directions and ``c_roll``.

    Notes
    -----
    The equations of motion are

    .. math::

        M(q)\\ddot q + c(q,\\dot q) = S^T u + Q_{roll}(q, \\dot q) + W(q)^T \\lambda,
        \\qquad W(q)\\dot q = 0,

    with row ``i`` of ``W`` the one-form ``e_i x ds_i`` (no velocity of contact ``i``
    across its rolling direction ``e_i``) and ``Q_roll = sum_i (ds_i/dq)^T F_i``,
    ``F_i = -c_roll (sdot_i . e_i) e_i``.
    """

    q: ca.SX
    qdot: ca.SX
    v: ca.SX
    u: ca.SX
    L: ca.SX
    S: ca.SX
    group_index: tuple[int, ...]
    shape_index: tuple[int, ...]

    def _derive(self, points: list[ca.SX], directions: list[ca.SX], c_roll: float,
                rates: list[ca.SX] | None = None) -> None:
        """Contact velocities, ``M``, ``c``, ``W`` and rolling resistance (see class notes).

        ``rates`` are the contact velocities if the subclass has already formed them (so
        that ``L`` and ``W`` share one expression graph).
        """
        self.points, self.directions, self.c_roll = points, directions, c_roll
        # eq. (3): contact velocities by the chain rule.
        self.point_rates = rates if rates is not None else [
            ca.jtimes(s, self.q, self.qdot) for s in points]
        self.dL_dqdot = ca.gradient(self.L, self.qdot)
        self.M = ca.hessian(self.L, self.qdot)[0]
        # c(q, qdot) = d/dt(dL/dqdot) - dL/dq - M qddot
        self.c = ca.jtimes(self.dL_dqdot, self.q, self.qdot) - ca.gradient(self.L, self.q)
        # No slip across e_i: e_i x sdot_i = 0; eq. (6)-(7), linear in qdot.
        omega = ca.vertcat(*(sd[1] * e[0] - sd[0] * e[1]
                             for e, sd in zip(directions, self.point_rates, strict=True)))
        self.W = ca.jacobian(omega, self.qdot)
        self.roll_speeds = ca.vertcat(*(ca.dot(sd, e)
                                        for e, sd in zip(directions, self.point_rates,
                                                         strict=True)))
        if self.frictionless:
            self.Q_roll = ca.SX.zeros(self.q.numel())  # no term at all: bit for bit
        else:
            terms = [ca.jtimes(s, self.q, -c_roll * self.roll_speeds[i] * directions[i], True)
                     for i, s in enumerate(points)]
            self.Q_roll = terms[0]
            for term in terms[1:]:
                self.Q_roll = self.Q_roll + term
        self.dissipation = c_roll * ca.sumsqr(self.roll_speeds)  # -Q_roll . qdot >= 0

    @property
    def frictionless(self) -> bool:
        """Whether the contacts roll without resistance (``c_roll == 0``)."""
        return self.c_roll == 0.0

    @property
    def nq(self) -> int:
        """Number of generalized coordinates."""
        return self.q.numel()

    @property
    def nk(self) -> int:
        """Number of rolling constraints (rows of ``W``)."""
        return self.W.size1()

    def applied_forces(self, qdot: ca.SX) -> ca.SX:
        """``S^T u - c(q, qdot) + Q_roll(q, qdot)`` with ``qdot`` substituted.

        Notes
        -----
        The right-hand side of ``M qddot = S^T u - c + Q_roll + W^T lambda``.  Without
        rolling resistance it is exactly ``S^T u - c`` (no zero term is added).
        """
        forces = ca.mtimes(self.S.T, self.u) - ca.substitute(self.c, self.qdot, qdot)
        if not self.frictionless:
            forces = forces + ca.substitute(self.Q_roll, self.qdot, qdot)
        return forces

    # ------------------------------------------------------------------ Functions
    @cached_property
    def lagrangian(self) -> ca.Function:
        """``(q, qdot) -> L``: the kinetic energy (eq. 2 for the paper's robot)."""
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
        """``(q) -> W(q)``: one row per contact, the one-form ``e_i x ds_i`` (eq. 6-7)."""
        return ca.Function("W", [self.q], [self.W], ["q"], ["W"])

    @cached_property
    def distribution_basis(self) -> ca.Function:
        """``(q) -> B(q)``: a basis of D_q = ker W, ``qdot = B(q) v``."""
        return ca.Function("B", [self.q], [self.B], ["q"], ["B"])

    def _qddot_kkt(self) -> tuple[ca.SX, ca.SX]:
        Wdot_qdot = ca.jtimes(ca.mtimes(self.W, self.qdot), self.q, self.qdot)
        K = ca.blockcat([[self.M, -self.W.T], [self.W, ca.SX.zeros(self.nk, self.nk)]])
        rhs = ca.vertcat(self.applied_forces(self.qdot), -Wdot_qdot)
        sol = ca.solve(K, rhs)
        return sol[:self.nq], sol[self.nq:]

    @cached_property
    def kkt_dynamics(self) -> ca.Function:
        """``(q, qdot, u) -> (qddot, lambda)`` by the KKT system.

        Notes
        -----
        Solves ``M qddot - W^T lambda = S^T u - c + Q_roll`` together with the
        differentiated constraint ``W qddot + Wdot qdot = 0``.  ``lambda_i`` is the lateral
        force [N] exerted by the ground on contact i, along ``e_i`` rotated by +90 degrees.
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
        ``B^T M B vdot = B^T (S^T u - c + Q_roll - M Bdot v)``.
        """
        qdot, vdot = self._minimal
        return ca.Function(
            "dynamics", [self.q, self.v, self.u], [qdot, vdot], ["q", "v", "u"], ["qdot", "vdot"]
        )

    @cached_property
    def ode(self) -> ca.Function:
        """``(z, u) -> zdot`` with state ``z = (q, v)``."""
        z = ca.vertcat(self.q, self.v)
        qdot, vdot = self._minimal
        zdot = ca.cse(ca.vertcat(qdot, vdot))  # common subexpressions: ~16% fewer operations
        return ca.Function("ode", [z, self.u], [zdot], ["z", "u"], ["zdot"])

    @cached_property
    def power(self) -> ca.Function:
        """``(q, qdot, u) -> P``: input power ``u . (S qdot)``."""
        P = ca.dot(self.u, ca.mtimes(self.S, self.qdot))
        return ca.Function("power", [self.q, self.qdot, self.u], [P], ["q", "qdot", "u"], ["P"])

    @cached_property
    def rolling_resistance(self) -> ca.Function:
        """``(q, qdot) -> (Q_roll, D)``: generalized rolling-resistance force and dissipation.

        Notes
        -----
        ``D = c_roll sum_i (sdot_i . e_i)^2 = -Q_roll . qdot >= 0``, the power the ground
        takes, so that ``dT/dt = u . (S qdot) - D`` along any motion.
        """
        return ca.Function("rolling_resistance", [self.q, self.qdot],
                           [self.Q_roll, self.dissipation], ["q", "qdot"], ["Q_roll", "D"])

    @cached_property
    def prescribed_shape_dynamics(self) -> ca.Function:
        """``(q, qdot, rddot) -> (gddot, lambda, u)`` with the shape driven directly.

        Notes
        -----
        With ``r(t)`` prescribed (a rheonomic drive) the unknowns are the group
        accelerations, the constraint multipliers and the generalized forces on the
        shape.  The group rows of the Lagrange-d'Alembert equations and the differentiated
        constraints give a linear system in ``(gddot, lambda)``, square when there are
        as many constraints as shape-independent group directions.
        """
        rdd, qdd_u, lam, u = self._driven(())
        return ca.Function("prescribed_shape_dynamics", [self.q, self.qdot, rdd],
                           [qdd_u, lam, u], ["q", "qdot", "rddot"], ["gddot", "lambda", "u"])

    def driven_dynamics(self, free: tuple[int, ...]) -> ca.Function:
        """``(q, qdot, rddot_d) -> (qddot_u, lambda, u_d)``: some shape coordinates driven.

        Parameters
        ----------
        free : tuple of int
            Indices into ``q`` of the shape coordinates that are *not* driven: they move
            under the dynamics with no input (a passive joint, or an actuator left idle).

        Notes
        -----
        The unknowns are the accelerations ``qddot_u`` of the group and of the free
        coordinates (in ``q``'s order), the multipliers, and the generalized forces ``u_d``
        on the driven coordinates.  The rows of the Lagrange-d'Alembert equations of the
        unknown coordinates (no input there) and the differentiated constraints
        ``W qddot + Wdot qdot = 0`` give a linear system in ``(qddot_u, lambda)``.  It is
        square, and regular where the constraints on the unknown coordinates are
        independent: four skates with every joint driven are statically indeterminate,
        one free joint makes them determinate.  ``free = ()`` is
        :attr:`prescribed_shape_dynamics`.
        """
        rdd, qdd_u, lam, u = self._driven(free)
        return ca.Function("driven_dynamics", [self.q, self.qdot, rdd], [qdd_u, lam, u],
                           ["q", "qdot", "rddot_d"], ["qddot_u", "lambda", "u_d"])

    def _driven(self, free: tuple[int, ...]) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """``(rddot_d, qddot_u, lambda, u_d)``: the symbols of the driven accelerations and
        the solved unknowns of :meth:`driven_dynamics`."""
        unknown = sorted({*self.group_index, *free})
        driven = [i for i in self.shape_index if i not in unknown]
        rdd = ca.SX.sym("rddot", len(driven))
        udd = ca.SX.sym("qddot_u", len(unknown))
        lam = ca.SX.sym("lam", self.nk)
        qdd = ca.SX.zeros(self.nq)
        for k, i in enumerate(unknown):
            qdd[i] = udd[k]
        for k, i in enumerate(driven):
            qdd[i] = rdd[k]
        Wdot_qdot = ca.jtimes(ca.mtimes(self.W, self.qdot), self.q, self.qdot)
        resid = ca.mtimes(self.M, qdd) + self.c - ca.mtimes(self.W.T, lam)
        if not self.frictionless:
            resid = resid - self.Q_roll
        eqs = ca.vertcat(resid[unknown], ca.mtimes(self.W, qdd) + Wdot_qdot)
        unknowns = ca.vertcat(udd, lam)
        J = ca.jacobian(eqs, unknowns)
        sol = -ca.solve(J, ca.substitute(eqs, unknowns, ca.SX.zeros(unknowns.numel())))
        u = ca.substitute(resid[driven], unknowns, sol)
        return rdd, sol[:len(unknown)], sol[len(unknown):], u


__all__ = ["ConstrainedLagrangian"]
