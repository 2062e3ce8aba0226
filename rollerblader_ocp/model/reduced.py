"""Reduced model of the ROLLERBLADER (paper, Section IV), derived from the full model.

The constrained fiber distribution, the generalized momentum, the momentum
equation, the nonholonomic connection and the reduced equations (15)-(17) are
all computed symbolically from :class:`~rollerblader_ocp.paper.oracle.FullModel`
(its Lagrangian and constraint one-forms); no printed expansion is used.
"""

from __future__ import annotations

from functools import cached_property

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.layout import XI, Layout, R
from rollerblader_ocp.core.se2 import body_to_world, world_velocity
from rollerblader_ocp.model.lagrangian import ConstrainedLagrangian
from rollerblader_ocp.model.velocities import sample_shapes

R_NAMES = R.names
"""Names of the shape variables r."""

XI_NAMES = XI.names
"""Names of the body-velocity components (eq. 5)."""

SINGULAR_TOL = 1e-6
"""``|xi_Q|`` below which a shape counts as on the singular set (m/rad scale)."""


class SingularConfigurationError(InputError):
    """Raised when the reduced model is evaluated on its singular set."""


def reconstruct(g: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """Eq. (5) inverted for arrays, row by row (see
    :func:`rollerblader_ocp.core.se2.world_velocity`)."""
    return np.atleast_2d(world_velocity(g, xi))


class ReducedModel:
    """BKMM reduction of the ROLLERBLADER with respect to SE(2).

    Parameters
    ----------
    full : ConstrainedLagrangian, optional
        The full model to reduce; the paper's robot with its default parameters if omitted.

    Notes
    -----
    * The fiber distribution is ``V_q = span{d/dx, d/dy, d/dtheta}``.
    * The constrained fiber distribution ``S_q = D_q \\cap V_q`` (eq. 11) is
      spanned by ``xi_Q^q = (a1, a2, a3, 0, 0, 0, 0)`` where ``(a1, a2, a3)`` is the
      cross product of the group blocks of the two one-forms, oriented so that
      ``a3 = sin(gamma1 - gamma2)`` as in eq. (8).  It vanishes, and ``S_q`` becomes
      two-dimensional, exactly on the singular set
      ``sin(gamma1) = sin(gamma2) = 0`` (both legs along the body y axis, so both
      skates impose the same constraint on the platform).  Within the paper's
      envelope ``|gamma_i| <= 0.8`` this is the single shape ``gamma1 = gamma2 = 0``.
    * The generalized momentum is ``p = (dL/dqdot) . xi_Q^q`` (eq. 13).
    * Evaluating the two constraints and the momentum at the identity gives the
      linear system ``Omega(r) xi + Psi(r) rdot = (0, 0, p)``, hence eq. (15),
      ``xi = -A(r) rdot + I~^{-1}(r) p`` with ``A = Omega^{-1} Psi`` and
      ``I~^{-1} = Omega^{-1} e3``.
    * Eq. (16) is the momentum equation (14) at the identity with eq. (15)
      substituted; it is a homogeneous quadratic in ``(rdot, p)``, so its Hessians
      are the exact ``sigma_rr``, ``sigma_pr`` and ``sigma_pp``.  Since the input
      one-form has no group components, ``tau~ = tau . xi_Q^q = 0`` identically.
    * Eq. (17) is the Lagrange-d'Alembert principle tested with the horizontal
      lifts ``H e_j`` of the shape directions (the elements of D_q with ``p = 0``).
      Because ``H^T M K = 0`` for the vertical vector ``K`` spanning S_q, no
      ``pdot`` term appears and ``M~ = H^T M H``.
    """

    def __init__(self, full: ConstrainedLagrangian) -> None:
        self.full = full
        f = self.full
        check_fiber(f)
        q, qdot = f.q, f.qdot
        nr = self.nr = len(f.shape_index)
        self.r = ca.SX.sym("r", nr)
        self.rdot = ca.SX.sym("rdot", nr)
        self.p = ca.SX.sym("p")
        self.xi = ca.SX.sym("xi", 3)

        # eq. (11): S_q is spanned by the kernel of the group block of W.
        w1, w2 = f.W[0, 0:3].T, f.W[1, 0:3].T
        self.a = ca.simplify(ca.cross(w2, w1))
        self.xi_Q = ca.vertcat(self.a, ca.SX.zeros(nr))
        # eq. (13): generalized momentum.
        self.p_expr = ca.dot(f.dL_dqdot, self.xi_Q)
        # eq. (12): generator of d(xi^q)/dt for the left action.
        adot = ca.jtimes(self.a, q, qdot)
        self.dxi_dt_Q = ca.vertcat(
            adot[0] + self.a[2] * qdot[1], adot[1] - self.a[2] * qdot[0], adot[2], ca.SX.zeros(nr)
        )
        # eq. (14): momentum equation (the input term is tau . xi_Q).
        tau = ca.mtimes(f.S.T, f.u)
        self.tau_tilde_expr = ca.dot(tau, self.xi_Q)
        self.pdot_expr = ca.dot(f.dL_dqdot, self.dxi_dt_Q) + self.tau_tilde_expr
        # Rolling resistance enters eq. (14) as the generalized force tested with xi_Q:
        # Q~ = Q_roll . xi_Q = -c_roll sum_i (sdot_i . e_i)(e_i . (ds_i/dq) xi_Q).
        self.Q_tilde_expr = ca.dot(f.Q_roll, self.xi_Q)
        if not f.frictionless:
            self.pdot_expr = self.pdot_expr + self.Q_tilde_expr

        # Evaluate at the identity g = e: q = (0, 0, 0, r), qdot = (xi, rdot) (eq. 5).
        q_e = ca.vertcat(ca.SX.zeros(3), self.r)
        qdot_e = ca.vertcat(self.xi, self.rdot)

        def at_e(expr: ca.SX) -> ca.SX:
            return ca.substitute([expr], [q, qdot], [q_e, qdot_e])[0]

        rows = ca.vertcat(at_e(ca.mtimes(f.W, qdot)), at_e(self.p_expr))
        self.Omega = ca.jacobian(rows, self.xi)
        self.Psi = ca.jacobian(rows, self.rdot)
        Omega_inv = ca.inv(self.Omega)
        self.A = ca.simplify(ca.mtimes(Omega_inv, self.Psi))  # connection, eq. (15)
        self.I_inv = ca.simplify(Omega_inv[:, 2])  # I~^{-1}, eq. (15)
        self.xi_expr = ca.densify(-ca.mtimes(self.A, self.rdot) + self.I_inv * self.p)  # (15)
        a_e = at_e(self.a)
        M_e = at_e(f.M)
        self.a_e = a_e
        vertical = ca.vertcat(a_e, ca.SX.zeros(nr))
        self.I_tilde = ca.mtimes([vertical.T, M_e, vertical])  # locked inertia along S_q

        # eq. (16): momentum equation at the identity with eq. (15) substituted.
        G = ca.substitute(at_e(self.pdot_expr - self.tau_tilde_expr), self.xi, self.xi_expr)
        self.G = G  # with rolling resistance, G also holds the linear term G_roll below
        # The dissipation term of eq. (16): Q~ at the identity with eq. (15) substituted,
        # linear in (rdot, p): G_roll = kappa_r . rdot + kappa_p p (both 0 for c_roll = 0).
        self.G_roll = ca.substitute(at_e(self.Q_tilde_expr), self.xi, self.xi_expr)
        self.sigma_rr = ca.hessian(G, self.rdot)[0]
        self.sigma_pr = ca.jacobian(ca.gradient(G, self.p), self.rdot)
        self.sigma_pp = 0.5 * ca.hessian(G, self.p)[0]
        self.kappa_r = ca.jacobian(self.G_roll, self.rdot)
        self.kappa_p = ca.jacobian(self.G_roll, self.p)
        self._shape_equations(q, qdot)

    def _shape_equations(self, q: ca.SX, qdot: ca.SX) -> None:
        """Eq. (17): ``M~``, the velocity terms and the rolling resistance ``N_roll``."""
        f = self.full

        # eq. (17): horizontal lifts H and vertical vector K as fields on Q.
        rq = q[list(f.shape_index)]
        nr = self.nr
        Rb = body_to_world(q[2])
        A_q = ca.substitute(self.A, self.r, rq)
        I_inv_q = ca.substitute(self.I_inv, self.r, rq)
        H = ca.vertcat(-ca.mtimes(Rb, A_q), ca.SX.eye(nr))
        K = ca.vertcat(ca.mtimes(Rb, I_inv_q), ca.SX.zeros(nr))
        # Dense: with no joints (nr = 0) the lift can have structural zeros (two parallel skates
        # on the body: xi = (p / m, 0, 0)), which substitute() refuses for the dense qdot.
        qdot_rp = ca.densify(ca.mtimes(H, self.rdot) + K * self.p)
        drift = ca.jtimes(qdot_rp, q, qdot_rp)  # Hdot rdot + Kdot p
        resid = ca.mtimes(f.M, drift) + ca.substitute(f.c, qdot, qdot_rp)
        at_id = {"x": q[0], "y": q[1], "theta": q[2]}
        zero_g = ca.vertcat(*at_id.values())

        def on_e(expr: ca.SX) -> ca.SX:
            out = ca.substitute(expr, zero_g, ca.SX.zeros(3))
            return ca.substitute(out, rq, self.r)

        self.M_tilde = on_e(ca.mtimes([H.T, f.M, H]))
        self.HMK = on_e(ca.mtimes([H.T, f.M, K]))
        self.N_total = on_e(ca.mtimes(H.T, resid))  # rdot^T C~ rdot + N~
        self.rCr = ca.substitute(self.N_total, self.p, ca.SX(0.0))
        self.N_tilde = self.N_total - self.rCr
        # Rolling resistance in eq. (17): the shape directions see -H^T Q_roll.
        self.N_roll = on_e(-ca.mtimes(H.T, ca.substitute(f.Q_roll, qdot, qdot_rp)))
        self.N_applied = (self.N_total if f.frictionless
                          else self.N_total + self.N_roll)
        self.C_tilde = [0.5 * ca.hessian(self.N_total[j], self.rdot)[0] for j in range(nr)]

    # ------------------------------------------------------------------ Functions
    def _fn(self, name, inputs, outputs, in_names, out_names) -> ca.Function:
        return ca.Function(name, inputs, outputs, in_names, out_names)

    @cached_property
    def constrained_fiber(self) -> ca.Function:
        """``(q) -> xi_Q``: the generator of S_q (eq. 11), ``(a1, a2, a3, 0, 0, 0, 0)``."""
        return self._fn("xi_Q", [self.full.q], [self.xi_Q], ["q"], ["xi_Q"])

    @cached_property
    def momentum(self) -> ca.Function:
        """``(q, qdot) -> p``: generalized momentum, eq. (13)."""
        f = self.full
        return self._fn("p", [f.q, f.qdot], [self.p_expr], ["q", "qdot"], ["p"])

    @cached_property
    def angular_momentum_icr(self) -> ca.Function:
        """``(q, qdot) -> (p_prime, c)``: angular momentum about the centre of rotation.

        Notes
        -----
        ``c`` is the instantaneous centre of the rigid motion generated by S_q,
        ``c = (x - a2/a3, y + a1/a3)``, where the two leg lines meet.  ``p'`` is the
        total angular momentum about ``c`` of the platform, the two legs and the
        two skates, computed body by body (not from eq. 13), so that the check
        ``p = a3 p'`` is independent.
        """
        f = self.full
        q, qdot = f.q, f.qdot
        a1, a2, a3 = ca.vertsplit(self.a)
        c = ca.vertcat(q[0] - a2 / a3, q[1] + a1 / a3)
        pp = f.angular_momentum_about(c)
        return self._fn("p_prime", [q, qdot], [pp, c], ["q", "qdot"], ["p_prime", "c"])

    @cached_property
    def momentum_equation(self) -> ca.Function:
        """``(q, qdot, u) -> pdot``: eq. (14) with eq. (12)."""
        f = self.full
        return self._fn(
            "pdot", [f.q, f.qdot, f.u], [self.pdot_expr], ["q", "qdot", "u"], ["pdot"]
        )

    @cached_property
    def connection(self) -> ca.Function:
        """``(r) -> A``: the 3x4 nonholonomic connection of eq. (15)."""
        return self._fn("A", [self.r], [self.A], ["r"], ["A"])

    @cached_property
    def inverse_locked_inertia(self) -> ca.Function:
        """``(r) -> I~^{-1}``: the 3-vector multiplying p in eq. (15)."""
        return self._fn("I_tilde_inv", [self.r], [self.I_inv], ["r"], ["I_tilde_inv"])

    @cached_property
    def locked_inertia(self) -> ca.Function:
        """``(r) -> I~``: the scalar ``<xi_Q, xi_Q>_M`` at the identity.

        Notes
        -----
        For a motion inside S_q, ``qdot = s xi_Q`` and ``p = s I~``, so that
        ``I~^{-1} = xi_Q^body / I~`` (an independent check of eq. 15).
        """
        return self._fn("I_tilde", [self.r], [self.I_tilde, self.a_e], ["r"], ["I_tilde", "a"])

    @cached_property
    def body_velocity(self) -> ca.Function:
        """``(r, rdot, p) -> xi``: eq. (15)."""
        return self._fn(
            "xi", [self.r, self.rdot, self.p], [self.xi_expr], ["r", "rdot", "p"], ["xi"]
        )

    @cached_property
    def reconstruction(self) -> ca.Function:
        """``(g, xi) -> gdot``: eq. (5) inverted, ``gdot = (R(theta) (xi_x, xi_y), xi_theta)``."""
        g = ca.SX.sym("g", 3)
        return self._fn("reconstruction", [g, self.xi], [ca.mtimes(body_to_world(g[2]), self.xi)],
                        ["g", "xi"], ["gdot"])

    @cached_property
    def sigma(self) -> ca.Function:
        """``(r) -> (sigma_rr, sigma_pr, sigma_pp)``: coefficients of eq. (16)."""
        return self._fn(
            "sigma", [self.r], [self.sigma_rr, self.sigma_pr, self.sigma_pp],
            ["r"], ["sigma_rr", "sigma_pr", "sigma_pp"],
        )

    @cached_property
    def momentum_rate(self) -> ca.Function:
        """``(r, rdot, p) -> pdot``: eq. (16) (``tau~ = 0``, see class notes)."""
        return self._fn(
            "pdot_reduced", [self.r, self.rdot, self.p], [self.G], ["r", "rdot", "p"], ["pdot"]
        )

    @cached_property
    def shape_inertia(self) -> ca.Function:
        """``(r) -> (M~, H^T M K)``: reduced mass matrix of eq. (17) and the coupling.

        The coupling ``H^T M K`` vanishes identically; it is returned for checking.
        """
        return self._fn("M_tilde", [self.r], [self.M_tilde, self.HMK], ["r"], ["M_tilde", "HMK"])

    @cached_property
    def shape_forces(self) -> ca.Function:
        """``(r, rdot, p) -> (rdot^T C~ rdot, N~)``: velocity terms of eq. (17)."""
        return self._fn(
            "shape_forces", [self.r, self.rdot, self.p], [self.rCr, self.N_tilde],
            ["r", "rdot", "p"], ["rCr", "N_tilde"],
        )

    @cached_property
    def shape_dissipation(self) -> ca.Function:
        """``(r, rdot, p) -> N_roll``: rolling resistance in eq. (17), ``-H^T Q_roll``.

        Notes
        -----
        Eq. (17) with rolling resistance reads ``M~ rddot + rdot^T C~ rdot + N~ + N_roll
        = u``; ``N_roll`` is linear in ``(rdot, p)`` and zero for ``c_roll = 0``.
        """
        return self._fn("shape_dissipation", [self.r, self.rdot, self.p], [self.N_roll],
                        ["r", "rdot", "p"], ["N_roll"])

    @cached_property
    def momentum_dissipation(self) -> ca.Function:
        """``(r) -> (kappa_r, kappa_p)``: the dissipation term of eq. (16).

        Notes
        -----
        With rolling resistance eq. (16) gains ``G_roll = kappa_r(r) . rdot + kappa_p(r) p``,
        the generalized force ``Q_roll . xi_Q`` at the identity with eq. (15) substituted.
        At a fixed shape the motion is a rotation about the instantaneous centre ``c``
        and ``kappa_p = -c_roll (rho_1^2 + rho_2^2) / I_c``, with ``rho_i`` the distance
        from ``c`` to skate i and ``I_c`` the inertia about ``c``: a glide decays as
        ``p(t) = p(0) exp(kappa_p t)`` (docs/model.md).
        """
        return self._fn("momentum_dissipation", [self.r], [self.kappa_r, self.kappa_p],
                        ["r"], ["kappa_r", "kappa_p"])

    @cached_property
    def coriolis_tensor(self) -> ca.Function:
        """``(r) -> (C~_1, ..., C~_4)``: ``(rdot^T C~ rdot)_j = rdot^T C~_j rdot``."""
        return self._fn(
            "C_tilde", [self.r], self.C_tilde, ["r"], [f"C{j + 1}" for j in range(self.nr)]
        )

    @cached_property
    def driven_ode(self) -> ca.Function:
        """``(z, r, rdot) -> zdot`` with ``z = (x, y, theta, p)``: shape driven directly.

        Notes
        -----
        Eq. (15) gives xi, eq. (5) reconstructs ``gdot = (R(theta) (xi_x, xi_y), xi_theta)``
        and eq. (16) gives pdot.  This is the paper's simulation model (Section V).
        """
        z = ca.SX.sym("z", 4)
        xi = ca.substitute(self.xi_expr, self.p, z[3])
        gdot = self.reconstruction(z[0:3], xi)
        pdot = ca.substitute(self.G, self.p, z[3])
        return self._fn(
            "driven_ode", [z, self.r, self.rdot], [ca.vertcat(gdot, pdot)],
            ["z", "r", "rdot"], ["zdot"],
        )

    @cached_property
    def ode(self) -> ca.Function:
        """``(z, u) -> zdot``, torque-driven reduced model, ``z = (g, r, rdot, p)``.

        Notes
        -----
        Eq. (15) and (5) for the group, eq. (17) solved for ``rddot`` and eq. (16)
        for ``pdot``.  Singular on the singular set of S_q.
        """
        f = self.full
        z = ca.SX.sym("z", len(self.state_layout))
        g, r, rd, p = (z[self.state_layout.index(k)] for k in ("pose", "shape", "rdot", "p"))
        sub = [self.r, self.rdot, self.p]
        val = [r, rd, p]
        xi = ca.substitute([self.xi_expr], sub, val)[0]
        rdd = ca.solve(
            ca.substitute([self.M_tilde], sub, val)[0],
            self.shape_forces_of_inputs() - ca.substitute([self.N_applied], sub, val)[0],
        )
        pdot = ca.substitute([self.G], sub, val)[0]
        zdot = ca.vertcat(self.reconstruction(g, xi), rd, rdd, pdot)
        return self._fn("reduced_ode", [z, f.u], [zdot], ["z", "u"], ["zdot"])

    def shape_forces_of_inputs(self) -> ca.SX:
        """``H^T S^T u``: the inputs' forces on the shape directions (eq. 17).

        ``H``'s shape block is the identity, so this is ``S_r^T u``: exactly ``u`` when
        every joint is actuated in order (the paper's robot), zero rows for passive joints.
        """
        f = self.full
        S_r = f.S[:, list(f.shape_index)]
        if S_r.shape == (self.nr, self.nr) and ca.is_equal(S_r, ca.SX.eye(self.nr)):
            return f.u
        return ca.mtimes(S_r.T, f.u)

    @property
    def singular_form(self) -> ca.SX:
        """``xi_Q(r)`` at the identity: it vanishes exactly on the singular set (the geometry
        locates the set from it)."""
        return self.a_e

    @cached_property
    def singularity_measure(self) -> ca.Function:
        """``(r) -> |xi_Q|``: zero exactly on the singular set sin(gamma1) = sin(gamma2) = 0."""
        return self._fn("singularity", [self.r], [ca.norm_2(self.a_e)], ["r"], ["measure"])

    def check_regular(self, r, tol: float = SINGULAR_TOL) -> None:
        """Raise :class:`SingularConfigurationError` if ``r`` is within ``tol`` of the singular set.

        Parameters
        ----------
        r : array_like
            Shape ``(gamma1, d1, gamma2, d2)``.
        tol : float
            Threshold on ``|xi_Q|`` [m/rad scale], default 1e-6.
        """
        measure = float(self.singularity_measure(np.asarray(r, dtype=float)))
        if measure < tol:
            raise SingularConfigurationError(
                f"shape {tuple(float(v) for v in r)} is on the reduced model's singular set "
                f"{self.full.singular_set}"
                f"{'' if '|xi_Q|' in self.full.singular_set else f' (|xi_Q| = {measure:.3g})'}"
                "; use the full model"
            )

    @cached_property
    def state_layout(self) -> Layout:
        """``z = (g, r, rdot, p)``'s names and groups (``REDUCED_STATE`` for the paper's robot)."""
        names = self.full.layout.names
        nq, nr = len(names), self.nr
        rates = tuple(f"{names[i]}dot" for i in self.full.shape_index)
        return Layout(names + rates + ("p",),
                      {"q": tuple(range(nq)), "pose": (0, 1, 2), "shape": self.full.shape_index,
                       "rdot": tuple(range(nq, nq + nr)), "p": (nq + nr,)})


def check_fiber(full: ConstrainedLagrangian) -> None:
    """Refuse a model whose constrained fiber distribution is not of dimension 1.

    Notes
    -----
    ``S_q = D_q cap V_q`` is the kernel of the group block ``W_g`` (k x 3) of the
    constraints, so ``dim S_q = 3 - rank W_g``.  The reduction of this module needs
    exactly two contacts with independent group blocks: generic dimension 1, the
    smallest over a sample of the shape bounds.  The dimension may rise on a singular
    set of measure zero (the paper's ``gamma1 = gamma2 = 0``), where
    :meth:`ReducedModel.check_regular` refuses the shape.

    Raises
    ------
    InputError
        Naming the dimension found and what the robot has instead.
    """
    dims = fiber_dimensions(full)
    if full.nk != 2 or min(dims) != 1:
        other = ("the kinematic model (or the full one)" if full.nk >= 3 and min(dims) == 0
                 else "the full model")
        raise InputError(f"{robot_wide(full)}the reduced model needs a constrained fiber of "
                         f"dimension 1 (two "
                         f"contacts whose constraints on the body are independent); this "
                         f"robot has {full.nk} contact(s) and {fiber_phrase(full, dims)}; "
                         f"use {other}")


RANK_TOL = 1e-9
"""Singular values of the constraints' group block below this count as zero."""


def fiber_samples(full: ConstrainedLagrangian, shapes: np.ndarray | None = None
                  ) -> list[tuple[np.ndarray, int]]:
    """``(r, 3 - rank W_g(r))`` at each sample of the shape bounds (or at ``shapes``)."""
    shapes = sample_shapes(list(full.bounds)) if shapes is None else np.atleast_2d(shapes)
    fn = ca.Function("W_group", [full.q], [full.W[:, list(full.group_index)]])
    out = []
    for r in shapes:
        Wg = np.asarray(fn(np.concatenate([np.zeros(3), r])), dtype=float)
        out.append((np.asarray(r, dtype=float), 3 - int(np.linalg.matrix_rank(Wg, tol=RANK_TOL))))
    return out


def robot_wide(full: ConstrainedLagrangian) -> str:
    """``FILE: contacts 'a', 'b': ``: what leads a refusal about all of a described robot's
    contacts (nothing for a model built without a description)."""
    robot = getattr(full, "robot", None)
    return "" if robot is None else f"{robot.where}: {robot.contacts_text()}: "


def fiber_dimensions(full: ConstrainedLagrangian) -> set[int]:
    """``3 - rank W_g(r)`` over a sample of the shape bounds (a set of the values seen)."""
    return {d for _, d in fiber_samples(full)}


def fiber_phrase(full: ConstrainedLagrangian, dims: set[int] | None = None) -> str:
    """``"fiber dimension 0 over its joint bounds (1 on the singular set b1 + b2 = 0)"``:
    the statement of ``robots NAME``, for a refusal."""
    dims = fiber_dimensions(full) if dims is None else dims
    return "fiber dimension " + fiber_statement(sorted(dims), singular_relations(full) if
                                                len(dims) > 1 else (), " over its joint bounds")


def fiber_statement(dims, relations: tuple[str, ...], where: str = "") -> str:
    """The generic fiber dimension ``dims[0]``, ``where``, then the others on the singular
    set (named by ``relations`` when there are any)."""
    if len(dims) == 1:
        return f"{dims[0]}{where}"
    raised = ", ".join(str(d) for d in dims[1:])
    named = (f"the singular set {' or '.join(relations)}" if relations
             else "a singular set met by the samples")
    return f"{dims[0]}{where} ({raised} on {named})"


def singular_relations(full: ConstrainedLagrangian, checks: int = 16) -> tuple[str, ...]:
    """The simple relations between joint coordinates that put a shape on the singular set.

    Returns
    -------
    tuple of str
        Each of ``"c = 0"``, ``"a = b"`` and ``"a + b = 0"`` (``a``, ``b`` joints of one
        kind) such that every one of ``checks`` random shapes of the bounds made to satisfy
        it has a fiber of more than the generic dimension; empty when none does (the set
        is then described by the samples that met it).

    Notes
    -----
    A sampled statement, like the fiber dimension itself: the kinematic snake's
    ``b1 + b2 = 0`` (its three axles meet in one point) is found, a set that needs several
    relations at once (three coordinates at 0) is not.
    """
    robot, bounds = full.robot, list(full.bounds)
    generic = min(fiber_dimensions(full))
    names, kinds = robot.coordinates, [lk.joint.kind for lk in robot.links]
    rng = np.random.default_rng(1)
    lo, hi = np.array(bounds, dtype=float).reshape(-1, 2).T
    base = lo + (hi - lo) * rng.random((checks, len(names)))
    candidates = [(f"{names[i]} = 0", i, None, 0.0) for i in range(len(names))]
    candidates += [(f"{names[i]} {'=' if s > 0 else '+'} {names[j]}{'' if s > 0 else ' = 0'}",
                    i, j, s) for i in range(len(names)) for j in range(i + 1, len(names))
                   if kinds[i] == kinds[j] for s in (1.0, -1.0)]
    found = []
    for text, i, j, s in candidates:
        shapes = base.copy()
        if j is None:
            shapes[:, i] = 0.0
        else:
            shapes[:, j] = s * shapes[:, i]
        keep = (shapes >= lo).all(axis=1) & (shapes <= hi).all(axis=1)
        if keep.sum() >= checks // 2 and all(
                d > generic for _, d in fiber_samples(full, shapes[keep])):
            found.append(text)
    return tuple(found)
