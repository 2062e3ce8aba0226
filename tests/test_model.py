"""Analytic truths of the full and reduced models (Sections III and IV)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import random_q

from rollerblader_ocp.model import SingularConfigurationError
from rollerblader_ocp.model.reduced import reconstruct
from rollerblader_ocp.paper.oracle import group_action


def ev(fun, *args) -> np.ndarray:
    out = fun(*args)
    if isinstance(out, tuple):
        return tuple(np.asarray(o, dtype=float) for o in out)
    return np.asarray(out, dtype=float)


def consistent_qdot(full, q, rng) -> np.ndarray:
    """A random velocity in D_q, built from the basis B(q)."""
    return ev(full.distribution_basis, q) @ rng.normal(size=5)


# ---------------------------------------------------------------- full model
def test_lagrangian_is_se2_invariant(full, rng):
    for _ in range(10):
        q, qdot = random_q(rng), rng.normal(size=7)
        h = (rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi))
        qh, qdoth = group_action(h, q, qdot)
        assert abs(float(full.lagrangian(qh, qdoth)) - float(full.lagrangian(q, qdot))) < 1e-12


def test_lagrangian_is_not_invariant_under_shape_changes(full, rng):
    # guards the previous test against a Lagrangian that ignores q altogether
    q, qdot = random_q(rng), rng.normal(size=7)
    q2 = q.copy()
    q2[3] += 0.3
    assert abs(float(full.lagrangian(q2, qdot)) - float(full.lagrangian(q, qdot))) > 1e-3


@pytest.mark.parametrize("regular", [True, False])
def test_mass_matrix_symmetric_positive_definite(full, rng, regular):
    M = ev(full.mass_matrix, random_q(rng, regular))
    assert np.max(np.abs(M - M.T)) < 1e-14
    assert np.min(np.linalg.eigvalsh(M)) > 1e-3


def test_mass_matrix_entries_closed_form(full):
    # at gamma = 0, theta = 0: M_xx = M + 2m, M_thth = Ic + 2 Ip + m ((b+d1)^2 + (b+d2)^2)
    p = full.params
    d1, d2 = 0.11, 0.14
    M = ev(full.mass_matrix, [0, 0, 0, 0, d1, 0, d2])
    assert M[0, 0] == pytest.approx(p.M + 2 * p.m, abs=1e-12)
    expected = p.Ic + 2 * p.Ip + p.m * ((p.b + d1) ** 2 + (p.b + d2) ** 2)
    assert M[2, 2] == pytest.approx(expected, abs=1e-12)
    assert M[4, 4] == pytest.approx(p.m, abs=1e-12)


@pytest.mark.parametrize("regular", [True, False])
def test_distribution_basis_spans_kernel(full, rng, regular):
    q = random_q(rng, regular)
    W, B = ev(full.constraint_forms, q), ev(full.distribution_basis, q)
    assert np.max(np.abs(W @ B)) < 1e-14
    assert np.linalg.matrix_rank(B, tol=1e-10) == 5
    assert np.linalg.matrix_rank(W, tol=1e-10) == 2


def test_constraint_forms_match_geometric_no_slip(full, rng):
    # omega_i . qdot is the skate velocity along its leg: (ds_i/dd_i) . s_i_dot, up to sign
    for _ in range(5):
        q, qdot = random_q(rng), rng.normal(size=7)
        s1d, s2d = ev(full.skate_velocities, q, qdot)
        th, g1, g2 = q[2], q[3], q[5]
        leg1 = np.array([np.sin(th + g1), -np.cos(th + g1)])
        leg2 = -np.array([np.sin(th + g2), -np.cos(th + g2)])
        W = ev(full.constraint_forms, q)
        assert W[0] @ qdot == pytest.approx(-(leg1 @ s1d.ravel()), abs=1e-12)
        assert W[1] @ qdot == pytest.approx(leg2 @ s2d.ravel(), abs=1e-12)


@pytest.mark.parametrize("regular", [True, False])
def test_kkt_and_minimal_dynamics_agree(full, rng, regular):
    for _ in range(5):
        q = random_q(rng, regular)
        v, u = rng.normal(size=5), rng.normal(size=4)
        B = ev(full.distribution_basis, q)
        qdot = B @ v
        qdd_kkt, lam = ev(full.kkt_dynamics, q, qdot, u)
        qdot_m, vdot = ev(full.dynamics, q, v, u)
        # qddot = B vdot + (dB/dt) v; (dB/dt) v by a central difference along qdot
        eps = 1e-6
        Bdot = (ev(full.distribution_basis, q + eps * qdot)
                - ev(full.distribution_basis, q - eps * qdot)) / (2 * eps)
        assert np.max(np.abs(qdot_m.ravel() - qdot)) < 1e-13
        np.testing.assert_allclose(qdd_kkt.ravel(), B @ vdot.ravel() + Bdot @ v, atol=1e-7)
        # the constraint force lies in the span of the one-forms and keeps W qddot consistent
        W = ev(full.constraint_forms, q)
        assert np.all(np.isfinite(lam))
        assert np.max(np.abs(W @ (B @ vdot.ravel() + Bdot @ v) - W @ qdd_kkt.ravel())) < 1e-7


def test_power_balance_instantaneous(full, rng):
    # dT/dt = u . rdot: the constraint forces do no work on motions in D_q
    for regular in (True, False):
        q = random_q(rng, regular)
        qdot = consistent_qdot(full, q, rng)
        u = rng.normal(size=4)
        qdd, _ = ev(full.kkt_dynamics, q, qdot, u)
        M, c = ev(full.mass_matrix, q), ev(full.coriolis, q, qdot).ravel()
        eps = 1e-6
        dT_dq = np.array([
            (float(full.lagrangian(q + eps * e, qdot)) - float(full.lagrangian(q - eps * e, qdot)))
            / (2 * eps) for e in np.eye(7)
        ])
        dTdt = dT_dq @ qdot + (M @ qdot) @ qdd.ravel()
        assert np.isfinite(c).all()
        assert dTdt == pytest.approx(float(full.power(q, qdot, u)), abs=1e-7)


# ---------------------------------------------------------------- reduced model
def test_constrained_fiber_lies_in_D_and_V(full, reduced, rng):
    for _ in range(10):
        q = random_q(rng)
        xi_Q = ev(reduced.constrained_fiber, q).ravel()
        assert np.max(np.abs(ev(full.constraint_forms, q) @ xi_Q)) < 1e-15
        assert np.max(np.abs(xi_Q[3:])) == 0.0  # a fiber (group-only) direction
        assert np.linalg.norm(xi_Q) > 1e-3
        assert xi_Q[2] == pytest.approx(np.sin(q[3] - q[5]), abs=1e-15)  # a3, eq. (8)


def test_constrained_fiber_singular_set(full, reduced):
    # on sin(gamma1) = sin(gamma2) = 0 the generator vanishes and D_q cap V_q is 2-dimensional
    for g1, g2 in [(0.0, 0.0), (0.0, np.pi), (np.pi, 0.0)]:
        q = np.array([0.1, -0.2, 0.7, g1, 0.1, g2, 0.12])
        assert np.linalg.norm(ev(reduced.constrained_fiber, q)) < 1e-15
        Wg = ev(full.constraint_forms, q)[:, :3]
        assert np.linalg.matrix_rank(Wg, tol=1e-12) == 1
    with pytest.raises(SingularConfigurationError, match="singular set"):
        reduced.check_regular([0.0, 0.1, 0.0, 0.1])
    reduced.check_regular([0.0, 0.1, 0.3, 0.1])  # one leg turned: regular


def test_momentum_is_a3_times_angular_momentum_about_icr(reduced, rng):
    for _ in range(10):
        q, qdot = random_q(rng), rng.normal(size=7)
        p = float(reduced.momentum(q, qdot))
        p_prime, c = ev(reduced.angular_momentum_icr, q, qdot)
        a3 = np.sin(q[3] - q[5])
        if abs(a3) < 1e-3:
            continue
        assert p == pytest.approx(a3 * p_prime.item(), abs=1e-12)


def test_icr_is_intersection_of_leg_lines(reduced, full, rng):
    for _ in range(5):
        q = random_q(rng)
        if abs(np.sin(q[3] - q[5])) < 1e-2:
            continue
        _, c = ev(reduced.angular_momentum_icr, q, np.zeros(7))
        s1, s2 = ev(full.skate_positions, q)
        th = q[2]
        for s, g in ((s1.ravel(), q[3]), (s2.ravel(), q[5])):
            leg = np.array([np.sin(th + g), -np.cos(th + g)])
            rel = c.ravel() - s
            assert abs(rel[0] * leg[1] - rel[1] * leg[0]) < 1e-12  # c on the leg's line


def test_momentum_is_se2_invariant(reduced, rng):
    q, qdot = random_q(rng), rng.normal(size=7)
    qh, qdoth = group_action((0.4, -1.3, 2.1), q, qdot)
    assert float(reduced.momentum(qh, qdoth)) == pytest.approx(
        float(reduced.momentum(q, qdot)), abs=1e-12)


def test_momentum_equation_matches_full_dynamics(full, reduced, rng):
    # eq. (14) with eq. (12) versus d/dt of eq. (13) along the KKT accelerations
    for _ in range(8):
        q = random_q(rng)
        qdot = consistent_qdot(full, q, rng)
        u = rng.normal(size=4) * 5
        qdd, _ = ev(full.kkt_dynamics, q, qdot, u)
        eps = 1e-6
        pdot_fd = (float(reduced.momentum(q + eps * qdot, qdot + eps * qdd.ravel()))
                   - float(reduced.momentum(q - eps * qdot, qdot - eps * qdd.ravel()))) / (2 * eps)
        pdot14 = float(reduced.momentum_equation(q, qdot, u))
        assert pdot14 == pytest.approx(pdot_fd, abs=1e-7)


def test_input_term_of_momentum_equation_vanishes(reduced, rng):
    q, qdot = random_q(rng), np.zeros(7)
    assert abs(float(reduced.momentum_equation(q, qdot, rng.normal(size=4) * 100))) < 1e-12


def test_connection_solves_constraints_and_momentum(full, reduced, rng):
    for _ in range(8):
        r = random_q(rng)[3:]
        rdot, p = rng.normal(size=4), rng.normal()
        xi = ev(reduced.body_velocity, r, rdot, p).ravel()
        q_e = np.concatenate([[0, 0, 0], r])
        qdot_e = np.concatenate([xi, rdot])
        assert np.max(np.abs(ev(full.constraint_forms, q_e) @ qdot_e)) < 1e-12
        assert float(reduced.momentum(q_e, qdot_e)) == pytest.approx(p, abs=1e-12)


def test_inverse_locked_inertia_two_routes(reduced, rng):
    for _ in range(5):
        r = random_q(rng)[3:]
        I_tilde, a = ev(reduced.locked_inertia, r)
        np.testing.assert_allclose(
            ev(reduced.inverse_locked_inertia, r).ravel(), a.ravel() / I_tilde.item(), atol=1e-12)


def test_sigma_pp_vanishes_and_eq16_is_exact_quadratic(reduced, rng):
    for _ in range(8):
        r = random_q(rng)[3:]
        rdot, p = rng.normal(size=4), rng.normal()
        s_rr, s_pr, s_pp = ev(reduced.sigma, r)
        assert abs(s_pp.item()) < 1e-12
        quad = 0.5 * rdot @ s_rr @ rdot + p * (s_pr @ rdot).item() + s_pp.item() * p**2
        assert float(reduced.momentum_rate(r, rdot, p)) == pytest.approx(quad, abs=1e-10)


def test_symmetric_gait_closed_forms(reduced, rng):
    # eq. (18)-(21): sigma_pp = 0, rdot' sigma_rr rdot = 0, xi = (-d1dot / sin gamma1, 0, 0)
    for _ in range(6):
        g, d = rng.uniform(0.1, 0.8) * rng.choice([-1, 1]), rng.uniform(0.1, 0.15)
        gd, dd = rng.normal(size=2)
        r, rdot = np.array([g, d, -g, d]), np.array([gd, dd, -gd, dd])
        s_rr, s_pr, s_pp = ev(reduced.sigma, r)
        assert abs(rdot @ s_rr @ rdot) < 1e-10
        xi = ev(reduced.body_velocity, r, rdot, 0.0).ravel()
        np.testing.assert_allclose(xi, [-dd / np.sin(g), 0.0, 0.0], atol=1e-12)


def test_antisymmetric_gait_closed_forms(reduced, rng):
    b = reduced.full.params.b
    for _ in range(6):
        g, d = rng.uniform(0.1, 0.8) * rng.choice([-1, 1]), rng.uniform(0.1, 0.15)
        gd, dd = rng.normal(size=2)
        r, rdot = np.array([g, d, g, d]), np.array([gd, dd, gd, dd])
        s_rr = ev(reduced.sigma, r)[0]
        scale = np.max(np.abs(s_rr)) * rdot @ rdot
        assert abs(rdot @ s_rr @ rdot) < 1e-12 * max(scale, 1.0)
        xi = ev(reduced.body_velocity, r, rdot, 0.0).ravel()
        np.testing.assert_allclose(xi, [0.0, 0.0, -dd / (b * np.sin(g))], atol=1e-10)


def test_reduced_shape_inertia(reduced, rng):
    for _ in range(5):
        Mt, HMK = ev(reduced.shape_inertia, random_q(rng)[3:])
        assert np.max(np.abs(HMK)) < 1e-12  # no pdot term in eq. (17)
        assert np.max(np.abs(Mt - Mt.T)) < 1e-10
        assert np.min(np.linalg.eigvalsh(Mt)) > 1e-3


def test_coriolis_tensor_reproduces_velocity_terms(reduced, rng):
    r, rdot = random_q(rng)[3:], rng.normal(size=4)
    rCr, _ = ev(reduced.shape_forces, r, rdot, 0.0)
    C = ev(reduced.coriolis_tensor, r)
    np.testing.assert_allclose([rdot @ Cj @ rdot for Cj in C], rCr.ravel(), atol=1e-10)


def test_reduced_and_full_accelerations_agree(full, reduced, rng):
    # instantaneous check of eq. (15)-(17) against the KKT dynamics
    for _ in range(6):
        q = random_q(rng)
        r, g = q[3:], q[:3]
        rdot, p, u = rng.normal(size=4), rng.normal(), rng.normal(size=4)
        z = np.concatenate([g, r, rdot, [p]])
        zdot = ev(reduced.ode, z, u).ravel()
        qdot = np.concatenate([zdot[:3], rdot])
        assert np.max(np.abs(ev(full.constraint_forms, q) @ qdot)) < 1e-11
        assert float(reduced.momentum(q, qdot)) == pytest.approx(p, abs=1e-11)
        qdd, _ = ev(full.kkt_dynamics, q, qdot, u)
        np.testing.assert_allclose(zdot[7:11], qdd.ravel()[3:], atol=1e-9)
        assert zdot[11] == pytest.approx(float(reduced.momentum_equation(q, qdot, u)), abs=1e-9)


def test_reconstruction_inverts_eq5(reduced, rng):
    # eq. (5): xi = (R(theta)^T (xdot, ydot), thetadot); reconstruction maps it back
    for _ in range(5):
        g, gdot = rng.normal(size=3), rng.normal(size=3)
        th = g[2]
        xi = [np.cos(th) * gdot[0] + np.sin(th) * gdot[1],
              -np.sin(th) * gdot[0] + np.cos(th) * gdot[1], gdot[2]]
        np.testing.assert_allclose(ev(reduced.reconstruction, g, xi).ravel(), gdot, atol=1e-14)
        np.testing.assert_allclose(reconstruct(g, xi).ravel(), gdot, atol=1e-14)


# ---------------------------------------------------------------- rolling resistance
def test_rolling_resistance_is_minus_the_rayleigh_gradient(full_roll, rng):
    # independent route: Q = -dR/dqdot with R = c/2 sum_i (sdot_i . e_i)^2 (numerical gradient)
    c = full_roll.params.c_roll

    def rayleigh(q, qdot):
        s1d, s2d = (v.ravel() for v in ev(full_roll.skate_velocities, q, qdot))
        th, g1, g2 = q[2], q[3], q[5]
        e1 = np.array([np.cos(th + g1), np.sin(th + g1)])
        e2 = np.array([np.cos(th + g2), np.sin(th + g2)])
        return 0.5 * c * ((s1d @ e1) ** 2 + (s2d @ e2) ** 2)

    for _ in range(5):
        q, qdot = random_q(rng), rng.normal(size=7)
        Q, D = (v.ravel() for v in ev(full_roll.rolling_resistance, q, qdot))
        h = 1e-6
        grad = np.array([(rayleigh(q, qdot + h * e) - rayleigh(q, qdot - h * e)) / (2 * h)
                         for e in np.eye(7)])
        np.testing.assert_allclose(Q, -grad, rtol=1e-7, atol=1e-8)
        assert D[0] == pytest.approx(2 * rayleigh(q, qdot), rel=1e-12)
        assert float(Q @ qdot) == pytest.approx(-D[0], rel=1e-12, abs=1e-14)
        assert D[0] > 0.0


def test_frictionless_model_has_no_dissipation_term(full):
    # c_roll = 0 adds no term at all (the paper's model, bit for bit)
    assert full.Q_roll.is_zero()
    ref = ca.mtimes(full.S.T, full.u) - full.c
    assert ca.is_equal(ca.simplify(full.applied_forces(full.qdot) - ref), ca.SX.zeros(7), 5)


def test_power_balance_with_rolling_resistance(full_roll, rng):
    # instantaneous: dT/dt = u . rdot - c sum_i (sdot_i . e_i)^2, by the KKT accelerations
    f = full_roll
    a = ca.SX.sym("a", 7)
    dT = ca.Function("dT", [f.q, f.qdot, a],
                     [ca.jtimes(f.L, f.q, f.qdot) + ca.dot(ca.gradient(f.L, f.qdot), a)])
    for _ in range(5):
        q = random_q(rng)
        qdot, u = consistent_qdot(f, q, rng), rng.normal(size=4) * 5
        qdd, _ = ev(f.kkt_dynamics, q, qdot, u)
        D = float(f.rolling_resistance(q, qdot)[1])
        rate = float(dT(q, qdot, qdd))
        assert rate == pytest.approx(u @ qdot[3:] - D, rel=1e-10, abs=1e-10)
        assert D > 1e-3


def test_kkt_and_minimal_routes_agree_with_rolling_resistance(full_roll, rng):
    for _ in range(5):
        q = random_q(rng)
        v, u = rng.normal(size=5), rng.normal(size=4) * 5
        qdot = ev(full_roll.distribution_basis, q) @ v
        qdd, _ = ev(full_roll.kkt_dynamics, q, qdot, u)
        _, vdot = ev(full_roll.dynamics, q, v, u)
        np.testing.assert_allclose(qdd.ravel()[[0, 1, 2, 3, 5]], vdot.ravel(), atol=1e-9)


def icr_decay_rate(full, q) -> float:
    """-c (rho_1^2 + rho_2^2) / I_c from the geometry alone: rho_i = |s_i - c|, c where the
    leg lines meet (the perpendiculars to the rolling directions through the skates)."""
    P = full.params
    s1, s2 = (v.ravel() for v in ev(full.skate_positions, q))
    th, g1, g2 = q[2], q[3], q[5]
    n1 = np.array([-np.sin(th + g1), np.cos(th + g1)])
    n2 = np.array([-np.sin(th + g2), np.cos(th + g2)])
    t = np.linalg.solve(np.column_stack([n1, -n2]), s2 - s1)
    c = s1 + t[0] * n1
    rho1, rho2 = np.linalg.norm(s1 - c), np.linalg.norm(s2 - c)
    inertia = P.Ic + 2 * P.Ip + P.M * np.sum((q[:2] - c) ** 2) + P.m * (rho1**2 + rho2**2)
    return -P.c_roll * (rho1**2 + rho2**2) / inertia


def test_glide_decay_rate_closed_form(full_roll, reduced_roll, rng):
    for _ in range(5):
        q = random_q(rng)
        _, kappa_p = ev(reduced_roll.momentum_dissipation, q[3:])
        assert kappa_p.item() == pytest.approx(icr_decay_rate(full_roll, q), rel=1e-10)
    # parallel skates: a translation, decaying at 2 c / (M + 2 m)
    P = full_roll.params
    _, kappa_p = ev(reduced_roll.momentum_dissipation, [0.3, 0.12, 0.3, 0.13])
    assert kappa_p.item() == pytest.approx(-2 * P.c_roll / (P.M + 2 * P.m), rel=1e-12)
