"""Dilations that make a system homogeneous, and the brackets they force to vanish at x0."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rollerblader_ocp.controllability import ControlAffineSystem
from rollerblader_ocp.controllability.homogeneity import homogeneity
from rollerblader_ocp.controllability.system import BracketEvaluator
from rollerblader_ocp.paper.controllability import equilibrium, full_system, reduced_system
from rollerblader_ocp.paper.parameters import Parameters


def affine(xdot_of, n, m):
    x, u = ca.SX.sym("x", n), ca.SX.sym("u", m)
    return ControlAffineSystem.from_dynamics(x, u, xdot_of(x, u), [f"x{i + 1}" for i in range(n)])


def _normalised(h, k):
    row = h.basis[0]
    return row / row[k]


@pytest.mark.parametrize("posing", ["full", "reduced"])
def test_rollerblader_at_rest_is_mechanically_homogeneous(posing):
    # E = v . d/dv: drift of degree 1 (qdot = B v, vdot quadratic in v), inputs of degree -1
    system = full_system() if posing == "full" else reduced_system()
    h = homogeneity(system, equilibrium((0.3, 0.11, -0.5, 0.13)))
    assert h.dimension == 1 and h.residual < 1e-12
    row = _normalised(h, 7)  # first velocity coordinate weight 1
    np.testing.assert_allclose(row[:7], 0.0, atol=1e-9)
    np.testing.assert_allclose(row[7:12], 1.0, atol=1e-9)
    np.testing.assert_allclose(row[12:], [1.0, -1.0, -1.0, -1.0, -1.0], atol=1e-9)
    assert h.degree_bound is None  # the drift has positive degree: no bound on bracket degree
    # n0 - n_u in {0, -1}: two input fields, so one or two drifts
    assert h.drift_counts([2, 0, 0, 0]) == {1, 2}
    assert h.vanishes((1, 0, 0, 0, 0)) and h.vanishes((3, 2, 0, 0, 0))


def test_rolling_resistance_breaks_the_homogeneity():
    # a linear damping term in vdot has degree 0 where the quadratic terms have degree 1
    h = homogeneity(full_system(Parameters(c_roll=10.0)), equilibrium((0.3, 0.11, -0.5, 0.13)))
    assert h.dimension == 0 and h.drift_counts([2, 0, 0, 0]) is None


def test_predicted_vanishing_agrees_with_the_brackets():
    # x1' = u, x2' = x1^4: only f1 and the brackets with one drift and four f1 survive at 0
    system = affine(lambda x, u: ca.vertcat(u[0], x[0] ** 4), 2, 1)
    h = homogeneity(system, [0.0, 0.0])
    assert h.dimension == 2
    alive = [(n0, n1) for n0 in range(4) for n1 in range(7) if not h.vanishes((n0, n1))]
    assert alive == [(0, 1), (1, 4)]
    ev = BracketEvaluator(system)
    brackets = [(1, (0, 1)), (1, (1, (1, 0))), (1, (1, (1, (1, 0)))), (0, (1, (1, (1, (1, 0)))))]
    V = ev.values(brackets, [0.0, 0.0])
    np.testing.assert_allclose(V[:, :2], 0.0, atol=1e-12)  # (1, 2) and (1, 3): predicted zero
    np.testing.assert_allclose(V[:, 2], [0.0, 24.0], atol=1e-12)  # (1, 4): 4! along x2
    np.testing.assert_allclose(V[:, 3], 0.0, atol=1e-12)  # (2, 4): predicted zero


def test_degree_bound_of_a_graded_chain():
    # x1' = u, x2' = x1, x3' = x2^2: weights (1, 2, 5) with every field of degree -1, so no
    # bracket of degree > 5 is non-zero at 0 (and W_2, of degree 5, is: -2 along x3)
    system = affine(lambda x, u: ca.vertcat(u[0], x[0], x[1] ** 2), 3, 1)
    h = homogeneity(system, np.zeros(3))
    assert h.degree_bound == 5
    W2 = ((0, 1), (0, (0, 1)))
    np.testing.assert_allclose(BracketEvaluator(system).values([W2], np.zeros(3)).ravel(),
                               [0.0, 0.0, -2.0], atol=1e-12)


def test_no_dilation_for_a_generic_system():
    system = affine(lambda x, u: ca.vertcat(u[0] + x[1] ** 2, ca.sin(x[0]) ** 3 + x[1] ** 2),
                    2, 1)
    assert homogeneity(system, [0.0, 0.0]).dimension == 0


def test_linear_systems_have_only_one_input_brackets_at_x0():
    # weights 1, d0 = 0, d_i = -1: a bracket with k inputs has degree -k and is non-zero at x0
    # only if k = 1, so the Lie algebra at x0 is the Kalman subspace, at every degree
    linear = affine(lambda x, u: ca.vertcat(u[0], -x[1]), 2, 1)
    assert homogeneity(linear, [0.0, 0.0]).linear_span_exact
    chain = affine(lambda x, u: ca.vertcat(u[0], x[0], x[1] ** 2), 3, 1)
    assert not homogeneity(chain, np.zeros(3)).linear_span_exact  # W_2 reaches x3


def test_linear_uncontrollable_is_not_accessible_at_every_degree_even_at_low_k():
    from rollerblader_ocp.controllability import check

    # x1' = u, x2' = x1, x3' = -x3: Kalman subspace span{x1, x2}; at K = 1 only x1 is
    # spanned, but the verdict uses the exact Kalman rank, not the degree-1 rank
    system = affine(lambda x, u: ca.vertcat(u[0], x[0], -x[2]), 3, 1)
    res = check(system, np.zeros(3), 1)
    assert res.verdict == "not accessible" and "2 of 3 directions" in res.reason
    assert "missing: x3" in res.reason
    # a controllable chain checked at too low a degree is not called inaccessible
    chain = affine(lambda x, u: ca.vertcat(u[0], x[0], x[1]), 3, 1)
    assert check(chain, np.zeros(3), 2).verdict == "not accessible up to degree 2"
