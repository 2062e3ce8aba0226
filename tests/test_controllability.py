"""The controllability checker on textbook systems with known answers."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rollerblader_ocp.controllability import (
    BracketEvaluator,
    ControlAffineSystem,
    NotAnEquilibriumError,
    check,
    hall_basis,
)
from rollerblader_ocp.controllability.hall import degree, witt_dimension


def affine(xdot_of, n, m, names=None):
    x, u = ca.SX.sym("x", n), ca.SX.sym("u", m)
    return ControlAffineSystem.from_dynamics(x, u, xdot_of(x, u),
                                             names or [f"x{i + 1}" for i in range(n)])


@pytest.mark.parametrize("m", [2, 3, 5])
def test_hall_basis_sizes_follow_witt(m):
    basis = hall_basis(m, 5)
    for n in range(1, 6):
        assert sum(1 for b in basis if degree(b) == n) == witt_dimension(m, n)
    assert witt_dimension(5, 5) == 624  # degree 5 with 5 fields: 624 Hall words, not 5^5 words


def test_bracket_sign_convention_on_linear_fields():
    # [f, g] = (dg/dx) f - (df/dx) g, so [A x, B x] = (B A - A B) x
    rng = np.random.default_rng(3)
    A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    x = ca.SX.sym("x", 3)
    sysm = ControlAffineSystem(x, (ca.mtimes(ca.DM(A), x), ca.mtimes(ca.DM(B), x)),
                               ("a", "b", "c"))
    x0 = rng.normal(size=3)
    v = BracketEvaluator(sysm).values([(0, 1)], x0).ravel()
    np.testing.assert_allclose(v, (B @ A - A @ B) @ x0, atol=1e-12)


def test_double_integrator_is_stlc():
    res = check(affine(lambda x, u: ca.vertcat(x[1], u[0]), 2, 1), [0, 0], 4)
    assert res.rank_by_degree[:2] == [1, 2] and res.larc and res.verdict == "STLC"


def test_x2_equals_x1_squared_is_not_stlc():
    res = check(affine(lambda x, u: ca.vertcat(u[0], x[0] ** 2), 2, 1), [0, 0], 4)
    assert res.larc and res.verdict == "not STLC"
    bad = {b.name: b for b in res.bad_brackets}
    assert not bad["[f1[u1],[f0,f1[u1]]]"].neutralized
    assert bad["[f1[u1],[f0,f1[u1]]]"].norm == pytest.approx(2.0)  # (0, -2): |.| = 2


def test_x2_equals_x1_cubed_is_stlc():
    res = check(affine(lambda x, u: ca.vertcat(u[0], x[0] ** 3), 2, 1), [0, 0], 5)
    assert res.rank_by_degree == [1, 1, 1, 2, 2]  # x2 only appears at degree 4
    assert res.verdict == "STLC"


def test_unicycle_and_brockett_integrator_driftless_stlc():
    uni = affine(lambda x, u: ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1]), 3, 2,
                 ["x", "y", "theta"])
    res = check(uni, [0.3, -0.2, 0.7], 3)
    assert res.driftless and res.rank_by_degree[:2] == [2, 3] and res.verdict == "STLC"
    brockett = affine(lambda x, u: ca.vertcat(u[0], u[1], x[0] * u[1] - x[1] * u[0]), 3, 2)
    res = check(brockett, [0, 0, 0], 3)
    assert res.rank_by_degree[:2] == [2, 3] and res.verdict == "STLC"


def rigid_body(h):
    """Planar rigid body (m = J = 1), thrust u1 along body x through the centre of mass and a
    lateral thrust u2 at distance h behind it (torque -h u2)."""
    def xdot(x, u):
        th = x[2]
        return ca.vertcat(x[3], x[4], x[5], u[0] * ca.cos(th) - u[1] * ca.sin(th),
                          u[0] * ca.sin(th) + u[1] * ca.cos(th), -h * u[1])
    return affine(xdot, 6, 2, ["x", "y", "theta", "vx", "vy", "omega"])


def test_planar_rigid_body_with_two_thrusters_is_stlc():
    res = check(rigid_body(0.5), [0.1, 0.2, 0.3, 0, 0, 0], 4)
    assert res.larc and res.verdict == "STLC"
    # the bad bracket [f2,[f0,f2]] = 2h f1 is neutralized by f1 itself
    bad = {b.name: b for b in res.bad_brackets}
    assert bad["[f2[u2],[f0,f2[u2]]]"].norm == pytest.approx(2 * 0.5)
    assert bad["[f2[u2],[f0,f2[u2]]]"].neutralized


def test_thrusters_through_the_centre_cannot_turn():
    res = check(rigid_body(0.0), [0, 0, 0, 0, 0, 0], 4)
    # weights (x, y: 2; vx, vy: 1; theta: 0; omega: -1) give every field degree -1, so no
    # bracket of degree > 2 is non-zero at x0: LARC fails at every degree, not only up to 4
    assert res.verdict == "not accessible"
    assert res.rank_by_degree[-1] == 4
    assert sorted(res.missing_directions) == ["omega", "theta"]


def test_refuses_a_point_that_is_not_an_equilibrium():
    with pytest.raises(NotAnEquilibriumError, match="not an equilibrium"):
        check(affine(lambda x, u: ca.vertcat(x[1], u[0]), 2, 1), [0, 1.0], 3)
    with pytest.raises(ValueError, match="degree"):
        check(affine(lambda x, u: ca.vertcat(x[1], u[0]), 2, 1), [0, 0], 0)


def test_non_affine_dynamics_are_refused():
    x, u = ca.SX.sym("x", 1), ca.SX.sym("u", 1)
    with pytest.raises(ValueError, match="not affine"):
        ControlAffineSystem.from_dynamics(x, u, u**2, ["x"])


# ---------------------------------------------------------------- the rollerblader
def test_rollerblader_two_posings_agree_at_a_generic_shape():
    from rollerblader_ocp.paper.controllability import (
        equilibrium,
        full_system,
        reduced_system,
    )

    x0 = equilibrium((0.3, 0.11, -0.5, 0.13))
    red, full = check(reduced_system(), x0, 4), check(full_system(), x0, 4)
    assert red.rank_by_degree == full.rank_by_degree == [4, 8, 9, 12]
    assert red.verdict == full.verdict == "STLC"


def test_reduced_bad_brackets_are_momentum_build_up():
    # [f_i,[f0,f_i]] = -(sigma_rr)_ii d/dp at rest: an independent closed form from eq. (16)
    from rollerblader_ocp.model import ReducedModel
    from rollerblader_ocp.paper.controllability import equilibrium, reduced_system
    from rollerblader_ocp.paper.model import paper_model

    shape = (0.3, 0.11, -0.5, 0.13)
    ev = BracketEvaluator(reduced_system())
    V = ev.values([(i, (0, i)) for i in range(1, 5)], equilibrium(shape))
    sigma_rr = np.asarray(ReducedModel(paper_model()).sigma(shape)[0], dtype=float)
    expected = np.zeros((12, 4))
    expected[11] = -np.diag(sigma_rr)
    np.testing.assert_allclose(V, expected, atol=1e-10)


def test_paper_start_needs_degree_6():
    # on the singular set the constraints force d1dot + d2dot = 0 to first order: that
    # direction is missing up to degree 5 and appears at degree 6
    from rollerblader_ocp.paper.controllability import equilibrium, full_system

    res = check(full_system(), equilibrium((0, 0.1, 0, 0.1)), 5, thetas=(0.0,), scales=(1.0,))
    assert res.rank_by_degree == [3, 6, 8, 11, 11]
    assert res.missing_directions == ["0.7071*d1 + 0.7071*d2"]
    assert res.verdict == "not accessible up to degree 5"


@pytest.mark.slow
def test_paper_start_is_stlc_at_degree_6():
    from rollerblader_ocp.paper.controllability import equilibrium, full_system

    res = check(full_system(), equilibrium((0, 0.1, 0, 0.1)), 6, thetas=(0.0,), scales=(1.0,))
    assert res.rank_by_degree[-1] == 12 and res.verdict == "STLC"
    assert res.singular_values[-1] > 0.1  # the 12th direction is not a near miss


def test_overflowing_velocity_is_not_an_equilibrium():
    from rollerblader_ocp.paper.controllability import equilibrium, full_system

    x0 = equilibrium((0.3, 0.11, -0.5, 0.13))
    x0[7] = 1e308  # the drift overflows to inf / nan: no equilibrium, not "at rest"
    with pytest.raises(NotAnEquilibriumError, match="not finite"):
        check(full_system(), x0, 1)


def quadratic_and_cubic(c: float) -> ControlAffineSystem:
    """``x1' = u1, x2' = u2, x3' = x1^3 + c (x1^2 + x2^2)``: for ``c > 0`` the quadratic part
    makes ``x3`` grow for small controls (not STLC); for ``c = 0`` the cubic is odd (STLC)."""
    return affine(lambda x, u: ca.vertcat(u[0], u[1], x[0] ** 3 + c * (x[0] ** 2 + x[1] ** 2)),
                  3, 2)


@pytest.mark.parametrize(("c", "verdict"), [(0.0, "STLC"), (1e-3, "not STLC"),
                                             (1e-11, "undecided at degree 4")])
def test_a_certificate_and_an_obstruction_within_the_tolerances_are_undecided(c, verdict):
    """The bad brackets ``[f_i,[f0,f_i]] = 2c d/dx3`` and the form ``Q_ell = 2c I`` (ell =
    x3) are the same numbers: at ``c = 1e-11`` the brackets are below the bracket tolerance
    (1e-10 times the fields' scale, 1 here), so Sussmann's condition holds with a complete
    certificate, while the multi-input condition, which is relative, fails.  That raised
    "inconsistent brackets" and no report was written; now the verdict says neither."""
    res = check(quadratic_and_cubic(c), [0, 0, 0], 4)
    assert res.verdict == verdict
    if c != 1e-11:
        return
    bad = {b.name: b for b in res.bad_brackets}
    for name in ("[f1[u1],[f0,f1[u1]]]", "[f2[u2],[f0,f2[u2]]]"):
        assert bad[name].norm == pytest.approx(2e-11, rel=1e-9)
        assert bad[name].neutralized and bad[name].how == "vanishes at x0"
    (cond,) = res.conditions
    assert cond.status == "fails" and cond.direction == "x3"
    assert cond.push == pytest.approx(2e-11, rel=1e-6)  # Q_ell = 2c I: drift towards +x3
    assert res.certificate["complete"]
    for text in ("`[f1[u1],[f0,f1[u1]]]` (1, 2, 0) vanishes at x0 (norm 2e-11 <= 1e-10)",
                 "`[f2[u2],[f0,f2[u2]]]` (1, 0, 2) vanishes at x0 (norm 2e-11 <= 1e-10)",
                 "gives a definite Q_ell (smallest eigenvalue 2e-11)", "towards +(x3)"):
        assert text in res.reason, res.reason
