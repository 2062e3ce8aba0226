"""Simulation against closed forms and reduced against full dynamics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import C_ROLL, paper_gait

from rollerblader_ocp.model.reduced import R_NAMES
from rollerblader_ocp.motion.gait import Channel, Gait, closed_form_pose
from rollerblader_ocp.motion.simulation import (
    SimulationProblem,
    consistent_group_velocity,
    simulate,
    simulate_full_prescribed_shape,
    simulate_ode,
)
from rollerblader_ocp.robot.registry import default_robot


@pytest.fixture(scope="module")
def forward():
    return simulate(SimulationProblem("paper_forward", paper_gait("forward")))


@pytest.fixture(scope="module")
def rotary():
    return simulate(SimulationProblem("paper_rotary", paper_gait("rotary")))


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


@pytest.mark.parametrize("steps_per_second", [999, 1001])
def test_a_crossing_on_the_middle_node_of_a_step_keeps_the_methods_order(steps_per_second):
    # issue 24: the forward gait crosses the singular set at t = 0.5, the middle of a step
    # with an odd number of steps per period, where the 3-stage method's middle node would
    # evaluate eq. (15)'s 0/0 (x was off by 5e-7 at 999 and 2e-6 at 1001 steps/s); the sweep
    # then takes 4 stages, whose nodes miss it
    res = simulate(SimulationProblem("paper_forward", paper_gait("forward")),
                   steps_per_second=steps_per_second)
    x, _, _ = closed_form_pose(paper_gait("forward"), 1.0, 0.05)
    assert abs(res.g[-1, 0] - x) < 1e-12
    assert [t for t, _ in res.crossings] == pytest.approx([0.0, 0.5, 1.0], abs=1e-9)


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
    res = simulate(SimulationProblem("f3", paper_gait("forward"), duration=3.0))
    assert res.g[-1, 0] == pytest.approx(3 * forward.g[-1, 0], abs=1e-8)


def random_gait(rng) -> Gait:
    """A smooth non-symmetric shape path that stays off the singular set."""
    def ch(offset, amp):
        return Channel(offset, amp, rng.uniform(0.6, 1.4), rng.uniform(0, 2 * math.pi))
    return Gait(R_NAMES, (
        ch(rng.uniform(0.35, 0.5), rng.uniform(0.05, 0.25)),
        ch(0.125, rng.uniform(0.005, 0.025)),
        ch(-rng.uniform(0.35, 0.5), rng.uniform(0.05, 0.25)),
        ch(0.125, rng.uniform(0.005, 0.025)),
    ))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_reduced_equals_full_prescribed_shape(full, reduced, seed):
    rng = np.random.default_rng(seed)
    gait = random_gait(rng)
    g0 = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi))
    res = simulate(SimulationProblem("random", gait, duration=1.0, g0=g0), steps_per_second=400)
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


# ---------------------------------------------------------------- rolling resistance
ROLL = default_robot().with_parameters({"c_roll": C_ROLL})


def fixed_shape(r) -> Gait:
    return Gait(R_NAMES, tuple(Channel(v, 0.0, 1.0, 0.0) for v in r))


@pytest.mark.parametrize("r", [(0.3, 0.12, -0.5, 0.13), (0.6, 0.1, 0.2, 0.15)])
def test_glide_decays_at_the_closed_form_rate(reduced_roll, full_roll, r):
    # p(t) = p0 exp(kappa_p t); kappa_p from the ICR geometry (test_model), here integrated
    # by the reduced driven model and by the full model with the shape held by constraints
    from test_model import icr_decay_rate

    q0 = np.array([0.0, 0.0, 0.0, *r])
    rate = icr_decay_rate(full_roll, q0)
    res = simulate(SimulationProblem("glide", fixed_shape(r), 2.0, p0=1.5, robot=ROLL))
    np.testing.assert_allclose(res.p, 1.5 * np.exp(rate * res.t), rtol=1e-10)
    gdot0 = consistent_group_velocity(full_roll, q0, np.zeros(4), 1.5)
    xf = simulate_full_prescribed_shape(full_roll, fixed_shape(r), q0[:3], gdot0, 2.0)
    pT = float(reduced_roll.momentum(np.r_[xf[:3], r], np.r_[xf[3:], np.zeros(4)]))
    assert pT == pytest.approx(1.5 * math.exp(2.0 * rate), rel=1e-8)
    assert rate < -1e-3


def test_frictionless_glide_keeps_its_momentum():
    res = simulate(SimulationProblem("glide", fixed_shape((0.3, 0.12, -0.5, 0.13)), 2.0, p0=1.5))
    np.testing.assert_allclose(res.p, 1.5, rtol=1e-12)


@pytest.mark.parametrize("seed", [4, 5, 6])
def test_reduced_equals_full_prescribed_shape_with_rolling_resistance(full_roll, reduced_roll,
                                                                       seed):
    rng = np.random.default_rng(seed)
    gait = random_gait(rng)
    g0 = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi))
    p0 = rng.uniform(-1, 1)
    res = simulate(SimulationProblem("random", gait, 1.0, g0, p0, ROLL), steps_per_second=400)
    free = simulate(SimulationProblem("random", gait, 1.0, g0, p0), steps_per_second=400)
    r0, rdot0, _ = gait.evaluate(0.0)
    gdot0 = consistent_group_velocity(full_roll, np.concatenate([g0, r0]), rdot0, p0)
    xf = simulate_full_prescribed_shape(full_roll, gait, g0, gdot0, 1.0)
    assert np.max(np.abs(xf[:3] - res.g[-1])) < 1e-7
    rT, rdotT, _ = gait.evaluate(1.0)
    pT = float(reduced_roll.momentum(np.r_[xf[:3], rT], np.r_[xf[3:], rdotT]))
    assert pT == pytest.approx(res.p[-1], abs=1e-7)
    # and the friction really changes the motion
    assert np.max(np.abs(res.g[-1] - free.g[-1])) > 1e-4  # 1000x the agreement tolerance


def test_reduced_equals_full_torque_driven_with_rolling_resistance(full_roll, reduced_roll):
    rng = np.random.default_rng(8)
    g0, r0 = np.array([0.2, -0.1, 0.4]), np.array([0.4, 0.12, -0.5, 0.13])
    rdot0 = rng.normal(size=4) * 0.2
    gdot0 = consistent_group_velocity(full_roll, np.r_[g0, r0], rdot0, 0.8)
    u = rng.normal(size=(8, 4)) * np.array([2.0, 5.0, 2.0, 5.0])
    zf0 = np.concatenate([g0, r0, gdot0, rdot0[[0, 2]]])
    zr0 = np.concatenate([g0, r0, rdot0, [0.8]])
    full_traj = simulate_ode(full_roll.ode, zf0, u, 0.8)
    red_traj = simulate_ode(reduced_roll.ode, zr0, u, 0.8)
    assert np.max(np.abs(full_traj[:, :7] - red_traj[:, :7])) < 1e-7


def test_integrated_power_balance_with_rolling_resistance(full_roll):
    # T(tf) - T(0) = int u . rdot dt - int D dt, the integrals carried as extra CVODES states
    import casadi as ca

    f = full_roll
    z, u = ca.SX.sym("z", 12), ca.SX.sym("u", 4)
    zdot = f.ode(z, u)
    qdot = ca.mtimes(f.distribution_basis(z[:7]), z[7:])
    D = f.rolling_resistance(z[:7], qdot)[1]
    work = ca.dot(u, qdot[3:7])
    aug = ca.Function("aug", [ca.vertcat(z, ca.SX.sym("e", 2)), u],
                      [ca.vertcat(zdot, work, D)])
    rng = np.random.default_rng(12)
    z0 = np.concatenate([[0, 0, 0, 0.3, 0.12, -0.4, 0.11], rng.normal(size=5) * 0.3, [0, 0]])
    traj = simulate_ode(aug, z0, rng.normal(size=(10, 4)) * 3, 1.0)

    def energy(zz):
        B = np.asarray(f.distribution_basis(zz[:7]), dtype=float)
        return float(f.lagrangian(zz[:7], B @ zz[7:12]))

    W_in, E_lost = traj[-1, 12], traj[-1, 13]
    assert energy(traj[-1]) - energy(traj[0]) == pytest.approx(W_in - E_lost, abs=1e-9)
    assert E_lost > 1e-2


def test_a_diverging_motion_ends_the_re_simulation():
    import casadi as ca

    z, u = ca.SX.sym("z"), ca.SX.sym("u")
    ode = ca.Function("grow", [z, u], [z * 40.0])  # e^(40 t): 1e8 is passed at t = 0.46 s
    Z = simulate_ode(ode, [1.0], np.zeros((10, 1)), 1.0, tol=1e-8)
    assert Z.shape == (11, 1)
    assert np.isfinite(Z[:5]).all() and np.isnan(Z[6:]).all()
    np.testing.assert_allclose(Z[1, 0], np.exp(4.0), rtol=1e-5)


def test_simulation_accuracy_is_a_key_of_the_file_for_every_route():
    """[simulation] steps_per_second (fixed steps) and tolerance (CVODES routes): the
    defaults keep the committed results; a tighter tolerance moves the sleigh's final pose
    by no more than the default's own error (1e-10 local, ~1e-8 over its coast)."""
    from rollerblader_ocp.core.errors import InputError
    from rollerblader_ocp.core.limits import Limits
    from rollerblader_ocp.inputs import problem_file as pf

    def load(name, *items):
        return pf.load_simulation(pf.resolve(name, Limits(), overrides=list(items)), Limits())

    base = load("sleigh_coast")
    assert (base.steps_per_second, base.tolerance) == (1000, 1e-10)
    tight = load("sleigh_coast", "simulation.tolerance=1e-13")
    a, b = simulate(base), simulate(tight)
    gap = float(np.max(np.abs(a.trajectory.q[-1, :3] - b.trajectory.q[-1, :3])))
    assert 1e-12 < gap < 1e-7
    coarse = load("paper_forward", "simulation.steps_per_second=250")
    assert simulate(coarse).trajectory.n == 251
    for item in ("simulation.tolerance=1e-3", "simulation.steps_per_second=0",
                 "simulation.tolerance='tight'"):
        with pytest.raises(InputError, match=r"key 'simulation\.(tolerance|steps_per_second)'"):
            load("sleigh_coast", item)
