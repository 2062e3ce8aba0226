"""Printed equations of the paper against the symbolic derivation (see docs/errata.md).

Each test pins down either an agreement or the exact form of a discrepancy, so a
wrong derivation and a wrong claim of erratum both fail.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_q

from rollerblader_ocp.paper import printed


def ev(fun, *args):
    return np.asarray(fun(*args), dtype=float)


def body_to_qdot(q, xi, rdot):
    th = q[2]
    c, s = np.cos(th), np.sin(th)
    return np.array([c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[2], *rdot])


def test_eq3_skate_velocities_agree(full, rng):
    for _ in range(5):
        q, qd = random_q(rng), rng.normal(size=7)
        x, y, th, g1, d1, g2, d2 = q
        xd, yd, thd, g1d, d1d, g2d, d2d = qd
        b = full.params.b
        printed_v1 = [
            xd + b * np.cos(th) * thd + d1 * np.cos(th + g1) * (thd + g1d) + d1d * np.sin(th + g1),
            yd + b * np.sin(th) * thd + d1 * np.sin(th + g1) * (thd + g1d) - d1d * np.cos(th + g1),
        ]
        printed_v2 = [
            xd - b * np.cos(th) * thd - d2 * np.cos(th + g2) * (thd + g2d) - d2d * np.sin(th + g2),
            yd - b * np.sin(th) * thd - d2 * np.sin(th + g2) * (thd + g2d) + d2d * np.cos(th + g2),
        ]
        v1, v2 = (np.asarray(v, dtype=float).ravel() for v in full.skate_velocities(q, qd))
        np.testing.assert_allclose(v1, printed_v1, atol=1e-13)
        np.testing.assert_allclose(v2, printed_v2, atol=1e-13)


def test_eq4_differs_by_two_skate_terms(full, rng):
    # Erratum 1: eq. (4) has +2 d2dot sin(gamma2) xi_x (should be -) and lacks -2 d1dot
    # cos(gamma1) xi_y.  Printed - derived = m (2 d2dot sin(gamma2) xi_x + d1dot cos(gamma1) xi_y).
    m = full.params.m
    for _ in range(10):
        q = random_q(rng)
        xi, rdot = rng.normal(size=3), rng.normal(size=4)
        L_true = float(full.lagrangian(q, body_to_qdot(q, xi, rdot)))
        L_printed = printed.lagrangian_eq4(q[3:], rdot, xi, full.params)
        g1, g2 = q[3], q[5]
        expected = m * (2 * rdot[3] * np.sin(g2) * xi[0] + rdot[1] * np.cos(g1) * xi[1])
        assert L_printed - L_true == pytest.approx(expected, abs=1e-12)
        assert abs(expected) > 1e-4


def test_eq4_is_right_when_the_extension_rates_vanish(full, rng):
    q = random_q(rng)
    xi, rdot = rng.normal(size=3), rng.normal(size=4)
    rdot[[1, 3]] = 0.0
    L_true = float(full.lagrangian(q, body_to_qdot(q, xi, rdot)))
    assert printed.lagrangian_eq4(q[3:], rdot, xi, full.params) == pytest.approx(L_true, abs=1e-12)


def test_eq6_and_eq7_agree(full, rng):
    for _ in range(10):
        q = random_q(rng)
        W = ev(full.constraint_forms, q)
        np.testing.assert_allclose(W[0], printed.constraint_eq6(q, full.params), atol=1e-14)
        np.testing.assert_allclose(W[1], printed.constraint_eq7(q, full.params), atol=1e-14)


def test_printed_omega2_has_wrong_sign_on_dtheta(full, rng):
    # Erratum 2: omega_q^2 is printed with -b sin(gamma2) dtheta; eq. (7) and the derivation
    # give +b sin(gamma2) dtheta.  The printed form is not even annihilated by xi_Q^5 of eq. (8).
    for _ in range(5):
        q = random_q(rng)
        diff = printed.one_form_omega2(q, full.params) - ev(full.constraint_forms, q)[1]
        expected = np.zeros(7)
        expected[2] = -2 * full.params.b * np.sin(q[5])
        np.testing.assert_allclose(diff, expected, atol=1e-14)
        xi5 = printed.distribution_basis_eq8(q, full.params)[:, 4]
        assert abs(printed.one_form_omega2(q, full.params) @ xi5) > 1e-4


def test_eq8_basis_lies_in_D_but_degenerates_on_gamma1_equal_gamma2(full, rng):
    # Correct where defined; but xi_Q^1 and xi_Q^3 divide by sin(gamma1 - gamma2), so the printed
    # set is no basis on gamma1 = gamma2 (the whole rotary gait), although D_q stays 5-dimensional.
    for _ in range(10):
        q = random_q(rng)
        if abs(np.sin(q[3] - q[5])) < 1e-2:
            continue
        Bp = printed.distribution_basis_eq8(q, full.params)
        assert np.max(np.abs(ev(full.constraint_forms, q) @ Bp)) < 1e-13
        assert np.linalg.matrix_rank(Bp, tol=1e-10) == 5
    q = np.array([0, 0, 0.3, 0.4, 0.12, 0.4, 0.12])
    assert not np.all(np.isfinite(printed.distribution_basis_eq8(q, full.params)))
    assert np.linalg.matrix_rank(ev(full.distribution_basis, q), tol=1e-10) == 5


def test_eq8_a_vector_matches_derived_generator(full, reduced, rng):
    for _ in range(10):
        q = random_q(rng)
        np.testing.assert_allclose(
            ev(reduced.constrained_fiber, q).ravel(),
            printed.distribution_basis_eq8(q, full.params)[:, 4], atol=1e-15)


def test_rotation_centre_has_wrong_sign(reduced, full, rng):
    # Erratum 3: the centre of rotation is (-a2/a3, a1/a3) relative to the platform centre,
    # not (a2/a3, a1/a3).  Symmetric check: gamma2 = -gamma1 puts it at (-b tan(gamma1), 0).
    for _ in range(5):
        g, th = rng.uniform(0.2, 0.7), 0.0
        q = np.array([0, 0, th, g, 0.12, -g, 0.12])
        _, c = reduced.angular_momentum_icr(q, np.zeros(7))
        c = np.asarray(c, dtype=float).ravel()
        np.testing.assert_allclose(c, [-full.params.b * np.tan(g), 0.0], atol=1e-14)
        np.testing.assert_allclose(printed.rotation_centre(q, full.params), -c * [1, -1],
                                   atol=1e-14)


def test_printed_p_prime_omits_the_skates(reduced, full, rng):
    # Erratum 4: p = a3 p' only if p' includes the skates' angular momentum about the centre
    # of rotation; the printed p' has the platform and the legs only.
    for _ in range(8):
        q, qd = random_q(rng), rng.normal(size=7)
        a3 = np.sin(q[3] - q[5])
        if abs(a3) < 1e-2:
            continue
        p = float(reduced.momentum(q, qd))
        p_full = float(np.asarray(reduced.angular_momentum_icr(q, qd)[0]).item())
        p_printed = printed.angular_momentum_p_prime(q, qd, full.params)
        assert p == pytest.approx(a3 * p_full, abs=1e-12)
        assert abs(p - a3 * p_printed) > 1e-3
        assert abs(p_printed - p_full) > 1e-4


def test_p_prime_with_massless_skates_matches_print(rng):
    # With m -> 0 the printed p' is right: the discrepancy is exactly the skate terms.
    from rollerblader_ocp.model import ReducedModel
    from rollerblader_ocp.paper.oracle import FullModel
    from rollerblader_ocp.paper.parameters import Parameters

    params = Parameters(m=1e-12)
    red = ReducedModel(FullModel(params))
    q, qd = random_q(rng), rng.normal(size=7)
    p_full = float(np.asarray(red.angular_momentum_icr(q, qd)[0]).item())
    assert printed.angular_momentum_p_prime(q, qd, params) == pytest.approx(p_full, abs=1e-9)

