"""The Trajectory type: derived quantities against independent routes."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.layout import FULL_STATE, Q
from rollerblader_ocp.motion.simulation import SimulationProblem, simulate, simulate_ode
from rollerblader_ocp.motion.trajectory import Trajectory
from tests.conftest import paper_gait, random_q


def torque_driven(full, rng, n=40, duration=0.4):
    """A full-model motion from a random regular state under random constant torques."""
    q0 = random_q(rng)
    v0 = rng.normal(scale=0.2, size=5)
    u = rng.normal(scale=2.0, size=(n, 4))
    Z = simulate_ode(full.ode, np.concatenate([q0, v0]), u, duration, tol=1e-11)
    q = FULL_STATE.take(Z, "q")
    Bs = np.asarray(full.distribution_basis.map(n + 1)(q.T)).reshape(7, 5, n + 1, order="F")
    qdot = np.einsum("ijk,kj->ki", Bs, FULL_STATE.take(Z, "v"))
    return Trajectory(np.linspace(0.0, duration, n + 1), q, qdot, u, full)


def test_momentum_of_the_paper_gait_matches_the_integrated_one():
    # p from (q, qdot) by eq. (13) against p integrated by eq. (16): two routes.
    gait = paper_gait("forward")
    sim = simulate(SimulationProblem("fwd", gait, 1.0, (0.0, 0.0, 0.0), 0.0))
    p = sim.trajectory.p()
    assert np.max(np.abs(p - sim.p)) < 1e-12
    # the body velocity from qdot equals eq. (15)'s (with its limits on the singular set)
    np.testing.assert_allclose(sim.trajectory.xi(), sim.xi, atol=1e-13)
    assert np.max(sim.trajectory.constraint_residual()) < 1e-12


def test_momentum_with_nonzero_p_matches(full):
    gait = paper_gait("forward")
    g = type(gait.channel("gamma1"))
    shifted = type(gait)(gait.names, (g(0.3, -0.3, 1.0, 0.0), gait.channel("d1"),
                                      g(-0.4, 0.2, 1.0, 0.5), gait.channel("d2")))
    sim = simulate(SimulationProblem("p", shifted, 0.5, (0.1, -0.2, 0.3), 0.7))
    assert np.max(np.abs(sim.trajectory.p() - sim.p)) < 1e-10
    assert abs(sim.p[-1] - 0.7) > 1e-3  # p really evolves, so the check is not vacuous


def test_constraint_forces_satisfy_the_minimal_velocity_route(full, rng):
    # lambda from the KKT system must close the Lagrange-d'Alembert equations written with
    # the accelerations of the minimal-velocity model, an independent route:
    # M qddot + c - S^T u = W^T lambda.
    traj = torque_driven(full, rng)
    lam = traj.constraint_forces()
    v = ca.SX.sym("v", 5)
    qdot = ca.mtimes(full.B, v)
    _, vdot = full.dynamics(full.q, v, full.u)
    qdd = ca.jtimes(qdot, full.q, qdot) + ca.mtimes(full.B, vdot)
    c = ca.substitute(full.c, full.qdot, qdot)
    resid = ca.mtimes(full.M, qdd) + c - ca.mtimes(full.S.T, full.u)
    R = ca.Function("R", [full.q, v, full.u], [resid, full.W.T])
    for k in (0, 7, 23):
        vk = traj.qdot[k][list(Q.index("free"))]
        r, WT = (np.asarray(a, dtype=float) for a in R(traj.q[k], vk, traj.u[k]))
        np.testing.assert_allclose(r.ravel(), WT @ lam[k], atol=1e-9)
    assert np.max(np.abs(lam)) > 1e-2  # the skates do push


def test_power_balance_along_a_torque_driven_motion(full, rng):
    # With u constant on [t_k, t_k+1), the work of interval k is exactly u_k . (r_k+1 - r_k),
    # so T(tf) - T(0) = sum_k u_k . (r_k+1 - r_k) (the constraint forces do no work).
    traj = torque_driven(full, rng, n=40, duration=0.4)
    T = traj.kinetic_energy()
    work = float(np.sum(np.einsum("ij,ij->i", traj.u, np.diff(traj.shape, axis=0))))
    assert work == pytest.approx(T[-1] - T[0], rel=1e-6)  # CVODES at 1e-11
    assert abs(T[-1] - T[0]) > 1e-3
    # the instantaneous power against the model's own Function
    P = np.asarray(full.power.map(40)(traj.q[:-1].T, traj.qdot[:-1].T, traj.u.T)).ravel()
    np.testing.assert_allclose(traj.power(), P, rtol=1e-13, atol=1e-15)


def test_geometry_is_the_models_kinematics(full, rng):
    traj = torque_driven(full, rng, n=5)
    geo = traj.geometry()
    s1, s2 = traj.skate_positions()
    np.testing.assert_array_equal(geo["tip1"], s1)
    np.testing.assert_array_equal(geo["tip2"], s2)
    b = full.params.b
    for i, tip in ((1, s1), (2, s2)):
        leg = tip - geo[f"joint{i}"]
        d = Q.take(traj.q, f"d{i}")[:, 0]
        np.testing.assert_allclose(np.linalg.norm(leg, axis=1), np.abs(d), rtol=1e-12)
        # skates are perpendicular to their legs
        np.testing.assert_allclose(np.einsum("ij,ij->i", leg, geo[f"roll{i}"]), 0.0, atol=1e-14)
        np.testing.assert_allclose(np.linalg.norm(geo[f"joint{i}"] - geo["centre"], axis=1), b,
                                   rtol=1e-12)


def test_sample_is_linear_and_refuses_outside(full, rng):
    traj = torque_driven(full, rng, n=4)
    mid = 0.5 * (traj.t[1] + traj.t[2])
    np.testing.assert_allclose(traj.sample([mid])[0], 0.5 * (traj.q[1] + traj.q[2]), rtol=1e-14)
    with pytest.raises(InputError, match="must lie in"):
        traj.sample([traj.t[-1] + 1.0])


def test_validation_and_driven_motions(full):
    t = np.array([0.0, 1.0])
    q = np.zeros((2, 7))
    with pytest.raises(InputError, match="strictly increasing"):
        Trajectory(np.array([0.0, 0.0]), q, q, None, full)
    with pytest.raises(InputError, match="shape"):
        Trajectory(t, np.zeros((2, 6)), q, None, full)
    with pytest.raises(InputError, match="u has shape"):
        Trajectory(t, q, q, np.zeros((2, 4)), full)
    driven = Trajectory(t, q, q, None, full)
    with pytest.raises(InputError, match="no inputs"):
        driven.power()
    assert driven.final() == {"t": 1.0, "x": 0.0, "y": 0.0, "theta": 0.0}
