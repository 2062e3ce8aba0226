"""Certificates that Sussmann's condition, checked up to degree K, holds at every degree."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rollerblader_ocp.controllability import ControlAffineSystem, check
from rollerblader_ocp.controllability.hall import degrees, hall_basis, witt_multidegree
from rollerblader_ocp.paper.controllability import equilibrium, full_system


def affine(xdot_of, n, m):
    x, u = ca.SX.sym("x", n), ca.SX.sym("u", m)
    return ControlAffineSystem.from_dynamics(x, u, xdot_of(x, u), [f"x{i + 1}" for i in range(n)])


@pytest.mark.parametrize("generators", [2, 3])
def test_generalised_witt_counts_hall_elements_by_multidegree(generators):
    counts = {}
    for b in hall_basis(generators, 6):
        d = degrees(b, generators - 1)
        counts[d] = counts.get(d, 0) + 1
    assert all(witt_multidegree(d) == c for d, c in counts.items())
    assert witt_multidegree((3, 0)) == 0 and witt_multidegree((2, 2)) == 1  # [[0,1],[... ]]


def test_generic_rollerblader_shape_certificate_at_every_degree():
    # mechanical homogeneity at rest: bad brackets with two inputs have one drift, so the
    # four [f_i,[f0,f_i]] are all Sussmann's condition needs
    res = check(full_system(), equilibrium((0.3, 0.11, -0.5, 0.13)), 4)
    assert res.verdict == "STLC"
    cert = res.certificate
    assert cert["complete"] and cert["theta"] == 0.0 and cert["needed_degree"] == 3
    assert sorted(map(tuple, cert["required"])) == [(1, 0, 0, 0, 2), (1, 0, 0, 2, 0),
                                                    (1, 0, 2, 0, 0), (1, 2, 0, 0, 0)]
    assert cert["spanning_degree"] == 2.0


def test_theta_positive_when_no_dilation_helps():
    # no dilation: with theta = 0 infinitely many bad brackets have input degree 2; with
    # theta = 1, ad_f1^3 f0 (theta-degree 4) spans x2 and only (1, 2) must be checked
    system = affine(lambda x, u: ca.vertcat(u[0], ca.sin(x[0]) ** 3 + x[1] ** 2), 2, 1)
    res = check(system, [0.0, 0.0], 4)
    assert res.dilations == 0 and res.verdict == "STLC"
    assert res.theta > 0 and res.certificate["complete"]


def test_bounded_verdict_when_the_needed_degree_is_not_checked():
    # the same system with K = 3: LARC needs degree 4, so nothing is claimed beyond K
    system = affine(lambda x, u: ca.vertcat(u[0], ca.sin(x[0]) ** 3 + x[1] ** 2), 2, 1)
    res = check(system, [0.0, 0.0], 3)
    assert res.verdict == "not accessible up to degree 3"


def test_graded_system_not_accessible_at_every_degree():
    # x3' = x1 x2 - ... : x1' = u, x2' = x1, x3' = x1 x2 makes x3 - x2^2 / 2 constant; every
    # field has degree -1 under weights (1, 2, 4), so no bracket above degree 4 is non-zero
    system = affine(lambda x, u: ca.vertcat(u[0], x[0], x[0] * x[1]), 3, 1)
    res = check(system, np.zeros(3), 5)
    assert res.verdict == "not accessible"
    assert res.missing_directions == ["x3"]


@pytest.mark.slow
def test_paper_start_certificate_at_every_degree():
    # rank 12 first at degree 6; with theta = 0 the good brackets span at input degree 3, and
    # homogeneity leaves the four degree-3 bad brackets: the verdict holds at every degree
    res = check(full_system(), equilibrium((0, 0.1, 0, 0.1)), 6, thetas=(0.0,), scales=(1.0,))
    assert res.verdict == "STLC"
    cert = res.certificate
    assert cert["complete"] and cert["spanning_degree"] == 3.0 and cert["needed_degree"] == 3
