"""Simulation against closed forms and reduced against full dynamics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import paper_gait

from rollerblader_ocp.gait import Channel, Gait, closed_form_pose
from rollerblader_ocp.simulation import (
    GaitProblem,
    consistent_group_velocity,
    simulate_full_prescribed_shape,
    simulate_gait,
    simulate_ode,
)


@pytest.fixture(scope="module")
def forward():
    return simulate_gait(GaitProblem("paper_forward", paper_gait("forward")))


@pytest.fixture(scope="module")
def rotary():
    return simulate_gait(GaitProblem("paper_rotary", paper_gait("rotary")))


def test_forward_gait_matches_quadrature(forward):
    x, y, th = closed_form_pose(paper_gait("forward"), 1.0, 0.05)
    assert forward.g[-1, 0] == pytest.approx(x, abs=1e-8)
    assert abs(forward.g[-1, 1]) < 1e-12 and abs(forward.g[-1, 2]) < 1e-12
    assert np.max(np.abs(forward.p)) < 1e-12  # eq. (21): p = 0 stays 0
    assert x == pytest.approx(0.207443, abs=5e-7)  # displacement per period quoted in the issue


def test_rotary_gait_matches_quadrature(rotary):
    x, y, th = closed_form_pose(paper_gait("rotary"), 1.0, 0.05)
    assert rotary.g[-1, 2] == pytest.approx(th, abs=1e-8)
    assert np.max(np.abs(rotary.g[:, :2])) < 1e-12  # turns in place
    assert np.max(np.abs(rotary.p)) < 1e-12
    assert th == pytest.approx(-4.14886, abs=5e-6)


def test_quadrature_against_series():
    # int_0^1 s / sin(k s) dt with s = sin(2 pi t): expand 1/sin(u) = sum c_n u^(2n-1)
    # and use mean(sin^(2n)) = binom(2n, n) / 4^n, an independent route to the closed form.
    k, amp = 0.8, 0.025 * 2 * math.pi
    coeffs = [1.0, 1 / 6, 7 / 360, 31 / 15120, 127 / 604800, 73 / 3421440, 1414477 / 653837184000]
    mean = sum(c * k ** (2 * n - 1) * math.comb(2 * n, n) / 4**n for n, c in enumerate(coeffs))
    x = closed_form_pose(paper_gait("forward"), 1.0, 0.05)[0]
    assert x == pytest.approx(amp * mean, abs=1e-9)


def test_initial_body_velocity_is_the_finite_limit(forward, rotary):
    # "from rest" is p = 0, not xi = 0: xi(0) = lim -d1dot / sin(gamma1) = pi/16 (forward)
    np.testing.assert_allclose(forward.xi[0], [math.pi / 16, 0, 0], atol=1e-7)
    np.testing.assert_allclose(rotary.xi[0], [0, 0, -5 * math.pi / 4], atol=1e-6)


def test_multiple_periods_scale(forward):
    res = simulate_gait(GaitProblem("f3", paper_gait("forward"), duration=3.0))
    assert res.g[-1, 0] == pytest.approx(3 * forward.g[-1, 0], abs=1e-8)


def random_gait(rng) -> Gait:
    """A smooth non-symmetric shape path that stays off the singular set."""
    def ch(offset, amp):
        return Channel(offset, amp, rng.uniform(0.6, 1.4), rng.uniform(0, 2 * math.pi))
    return Gait(
        ch(rng.uniform(0.35, 0.5), rng.uniform(0.05, 0.25)),
        ch(0.125, rng.uniform(0.005, 0.025)),
        ch(-rng.uniform(0.35, 0.5), rng.uniform(0.05, 0.25)),
        ch(0.125, rng.uniform(0.005, 0.025)),
    )


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_reduced_equals_full_prescribed_shape(full, reduced, seed):
    rng = np.random.default_rng(seed)
    gait = random_gait(rng)
    g0 = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi))
    res = simulate_gait(GaitProblem("random", gait, duration=1.0, g0=g0), steps_per_second=400)
    r0, rdot0, _ = gait.evaluate(0.0)
    gdot0 = consistent_group_velocity(full, np.concatenate([g0, r0]), rdot0, 0.0)
    xf = simulate_full_prescribed_shape(full, gait, g0, gdot0, 1.0)
    assert np.max(np.abs(xf[:3] - res.g[-1])) < 1e-7
    assert np.linalg.norm(res.g[-1] - np.asarray(g0)) > 1e-3  # the robot really moved
    # the momentum of the full solution equals the reduced p(T)
    rT, rdotT, _ = gait.evaluate(1.0)
    pT = float(reduced.momentum(np.concatenate([xf[:3], rT]), np.concatenate([xf[3:], rdotT])))
    assert pT == pytest.approx(res.p[-1], abs=1e-7)
    assert abs(res.p[-1]) > 1e-4  # non-symmetric gaits do build momentum


def test_reduced_equals_full_torque_driven(full, reduced):
    rng = np.random.default_rng(7)
    g0, r0 = np.array([0.2, -0.1, 0.4]), np.array([0.4, 0.12, -0.5, 0.13])
    u = rng.normal(size=(8, 4)) * np.array([2.0, 5.0, 2.0, 5.0])
    full_traj = simulate_ode(full.ode, np.concatenate([g0, r0, np.zeros(5)]), u, 0.8)
    red_traj = simulate_ode(reduced.ode, np.concatenate([g0, r0, np.zeros(5)]), u, 0.8)
    assert np.max(np.abs(full_traj[:, :7] - red_traj[:, :7])) < 1e-7
    assert np.max(np.abs(full_traj[-1, :3] - g0)) > 1e-3


def test_power_balance_along_trajectory(full):
    # T(t_f) - T(0) = sum_k u_k . (r(t_{k+1}) - r(t_k)) for piecewise-constant inputs
    rng = np.random.default_rng(11)
    z0 = np.concatenate([[0, 0, 0, 0.0, 0.1, 0.0, 0.1], rng.normal(size=5) * 0.3])
    u = rng.normal(size=(10, 4)) * 3
    traj = simulate_ode(full.ode, z0, u, 1.0)

    def energy(z):
        B = np.asarray(full.distribution_basis(z[:7]), dtype=float)
        return float(full.lagrangian(z[:7], B @ z[7:]))

    work = sum(u[k] @ (traj[k + 1, 3:7] - traj[k, 3:7]) for k in range(10))
    assert energy(traj[-1]) - energy(traj[0]) == pytest.approx(work, abs=1e-8)
    assert abs(work) > 1e-2
