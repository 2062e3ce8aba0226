"""The kinematic model with more contacts than the group has dimensions: the Roller Walker.

Four skates on a platform: the body velocity is fixed by the shape velocity and the shape
velocity obeys one shape-velocity constraint.  Checked against a hand derivation of the
skate constraints, a closed-form quadrature of the symmetric skating gait, and the
Lagrange-d'Alembert equations with multipliers (a second route).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.quadrature import gauss_panels
from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.model.kinematic import KinematicModel
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.model.velocities import body_constraints
from rollerblader_ocp.motion.gait import Channel, Gait
from rollerblader_ocp.motion.simulation import SimulationProblem, simulate
from rollerblader_ocp.robot import registry

ROOT = Path(__file__).resolve().parent.parent
A, W = 0.2, 0.12  # robots/roller_walker_4.toml: hips at (+-a, +-w)
HIPS = ((A, -W), (A, W), (-A, -W), (-A, W))
ZERO = ((0.6, -0.8), (0.6, 0.8), (-0.6, -0.8), (-0.6, 0.8))  # legs' directions at gamma = 0


def walker() -> MechanicalModel:
    return MechanicalModel(registry.load_robot("roller_walker_4"))


def leg(i: int, gamma: float) -> np.ndarray:
    """Leg i's unit direction in the body frame: its zero direction turned by gamma."""
    c, s = math.cos(gamma), math.sin(gamma)
    x, y = ZERO[i]
    return np.array([c * x - s * y, s * x + c * y])


def hand_row(i: int, r: np.ndarray) -> np.ndarray:
    """Skate i's constraint on (xi, rdot), by hand: no velocity along the leg.

    The foot is at ``p = hip + d u`` with ``u`` the leg's direction; its body-frame velocity
    is ``xi_lin + xi_theta J p + ddot u + d gammadot J u``, and the skate rolls across the
    leg, so ``u . (that) = 0``: ``u . xi_lin + xi_theta (u x p) + ddot = 0``.
    """
    gamma, d = r[2 * i], r[2 * i + 1]
    u = leg(i, gamma)
    p = np.array(HIPS[i]) + d * u
    row = np.zeros(11)
    row[0:2] = u
    row[2] = u[0] * p[1] * -1.0 + u[1] * p[0]
    row[3 + 2 * i + 1] = 1.0
    return row


def test_the_skate_constraints_are_the_hand_derived_ones():
    # each row of W_b(r) is the hand row up to the sign and scale of its one-form
    model = walker()
    Wb = body_constraints(model.W, model.q, 8)
    rng = np.random.default_rng(3)
    for _ in range(5):
        r = np.empty(8)
        r[0::2] = rng.uniform(-0.5, 0.5, 4)
        r[1::2] = rng.uniform(0.1, 0.2, 4)
        built = np.asarray(Wb(r), dtype=float)
        for i in range(4):
            row = built[i] / built[i, 3 + 2 * i + 1]
            assert np.max(np.abs(row - hand_row(i, r))) < 1e-12


def test_four_skates_slave_one_shape_rate_and_every_motion_is_compatible():
    kin = KinematicModel(walker())
    assert kin.slaved == ("d1",)
    assert kin.free == ("gamma1", "gamma2", "d2", "gamma3", "d3", "gamma4", "d4")
    rng = np.random.default_rng(5)
    for _ in range(5):
        r = np.empty(8)
        r[0::2] = rng.uniform(-0.5, 0.5, 4)
        r[1::2] = rng.uniform(0.1, 0.2, 4)
        rdot_f = rng.normal(size=7)
        xi = np.asarray(kin.body_velocity(r, rdot_f), dtype=float).ravel()
        rdot = np.insert(rdot_f, 1, float(kin.slaved_rates(r, rdot_f)))
        hand = np.array([hand_row(i, r) for i in range(4)])
        assert np.max(np.abs(hand @ np.r_[xi, rdot])) < 1e-12  # all four skates roll
        C = np.asarray(kin.shape_constraints(r), dtype=float)
        assert C.shape == (1, 8) and abs((C @ rdot)[0]) < 1e-12
        off = rdot + np.eye(8)[1] * 0.1  # d1's rate off the constraint
        assert abs((C @ off)[0]) > 1e-3


def symmetric_skate():
    return rio.load_simulation(rio.resolve(str(ROOT / "problems" / "roller_walker_skate.toml")))


def test_the_symmetric_skating_gait_goes_straight_by_the_closed_form():
    # mirror symmetry: xi = (v, 0, 0) and leg 2's skate gives v = -d2dot / u2_x (the hand
    # row with xi_y = xi_theta = 0), a quadrature independent of the model
    problem = symmetric_skate()
    sim = simulate(problem)
    q = sim.trajectory.q
    assert np.max(np.abs(q[:, 1])) < 1e-10 and np.max(np.abs(q[:, 2])) < 1e-10
    assert np.max(np.abs(q[:, 4] - q[:, 6])) < 1e-8  # d1 follows d2 exactly

    def v(t):
        omega = 2.0 * math.pi
        gamma2 = -0.3 * np.sin(omega * t)
        d2dot = 0.04 * omega * np.cos(omega * t - math.pi / 2)
        u2x = 0.6 * np.cos(gamma2) - 0.8 * np.sin(gamma2)
        return -d2dot / u2x

    nodes, weights = gauss_panels(0.0, 4.0, 64, 8)
    x_closed = float(weights @ v(nodes))
    assert abs(q[-1, 0] - x_closed) < 1e-7
    assert x_closed > 0.35  # it skates forward, about 0.41 m in four strokes


def test_the_multiplier_equations_with_d1_free_follow_the_kinematic_route():
    # with d1 undriven (no input) the Lagrange-d'Alembert equations have a unique solution,
    # and the four skates leave it no freedom: the same motion, from a second derivation
    problem = symmetric_skate()
    kin = simulate(problem)
    full = simulate(SimulationProblem(
        "f", problem.gait, problem.duration, route="full",
        xi0=(None, None, None), undriven=(("d1", 0.11, None),), robot=problem.robot))
    assert np.max(np.abs(kin.trajectory.q - full.trajectory.q)) < 1e-6


def test_an_asymmetric_gait_turns_the_platform_and_every_skate_still_rolls():
    robot = registry.load_robot("roller_walker_4")
    channels = (Channel(0.0, 0.3, 1.0, 0.0), Channel(0.1, 0.2, 1.0, 1.0),
                Channel(0.15, 0.03, 1.0, 0.5), Channel(0.0, 0.25, 0.8, 2.0),
                Channel(0.15, 0.04, 1.0, 2.5), Channel(-0.1, 0.2, 1.0, 0.3),
                Channel(0.15, 0.02, 0.5, 0.0))
    gait = Gait(("gamma1", "gamma2", "d2", "gamma3", "d3", "gamma4", "d4"), channels)
    sim = simulate(SimulationProblem("a", gait, 2.0, route="kinematic",
                                                undriven=(("d1", 0.15, None),), robot=robot))
    traj = sim.trajectory
    assert abs(traj.q[-1, 2]) > 1e-3  # it turns
    worst = 0.0
    for k in range(0, traj.n, 20):
        th = traj.q[k, 2]
        R = np.array([[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]])
        xi = np.r_[R @ traj.qdot[k, :2], traj.qdot[k, 2]]
        hand = np.array([hand_row(i, traj.q[k, 3:]) for i in range(4)])
        worst = max(worst, float(np.max(np.abs(hand @ np.r_[xi, traj.qdot[k, 3:]]))))
    assert worst < 1e-8


def test_driving_every_joint_of_four_skates_is_refused_with_the_reason():
    problem = symmetric_skate()
    channels = (*problem.gait.channels[:1], Channel(0.15, 0.0, 1.0, 0.0),
                *problem.gait.channels[1:])
    gait = Gait(problem.robot.coordinates, channels)
    with pytest.raises(InputError, match="shape-velocity constraints .* fix d1"):
        simulate(SimulationProblem("k", gait, 1.0,
                                              route="kinematic", robot=problem.robot))
    with pytest.raises(InputError, match=r"key 'gait': robot .* has 4 contacts \('skate1', "
                                         r"'skate2', 'skate3', 'skate4'\): .* statically "
                                         "indeterminate"):
        simulate(SimulationProblem("f", gait, 1.0, route="full", robot=problem.robot))


def test_the_committed_optimum_rolls_on_all_four_skates_by_the_hand_rows():
    # results/roller_walker_forward: the re-simulated (CVODES) fine trajectory of the
    # minimum-effort solve, read back; every skate's hand-derived constraint holds along it
    path = ROOT / "results" / "roller_walker_forward" / "trajectory_fine.csv"
    data = np.genfromtxt(path, delimiter=",", names=True)
    names = data.dtype.names
    q = np.column_stack([data[n] for n in names[1:12]])
    qdot = np.column_stack([data[n] for n in names[12:23]])
    worst = 0.0
    for qk, qdk in zip(q, qdot, strict=True):
        th = qk[2]
        R = np.array([[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]])
        xi = np.r_[R @ qdk[:2], qdk[2]]
        hand = np.array([hand_row(i, qk[3:]) for i in range(4)])
        worst = max(worst, float(np.max(np.abs(hand @ np.r_[xi, qdk[3:]]))))
    assert worst < 1e-9
    assert abs(q[-1, 0] - 0.2) < 1e-4 and abs(q[-1, 1]) < 1e-4 and abs(q[-1, 2]) < 1e-4
    assert np.max(np.abs(qdot[-1])) < 1e-3  # back at rest


def test_legs_whose_lines_meet_in_one_point_are_refused_with_the_shape():
    # at gamma = +-0.38686 every leg points at the platform's centre (atan(w/a) = 0.5404
    # from the body's x axis, 0.9273 - 0.5404 = 0.3869 from its zero direction): the four
    # skates would let it turn about that point, so the shape does not fix the motion
    from rollerblader_ocp.core.errors import ComputationError

    robot = registry.load_robot("roller_walker_4")
    g = math.atan2(0.8, 0.6) - math.atan2(W, A)  # 0.38686 rad
    channels = (Channel(g, 0.0, 1.0, 0.0), Channel(-g, 0.0, 1.0, 0.0),
                Channel(0.15, 0.04, 1.0, -math.pi / 2), Channel(-g, 0.0, 1.0, 0.0),
                Channel(0.15, -0.04, 1.0, -math.pi / 2), Channel(g, 0.0, 1.0, 0.0),
                Channel(0.15, -0.04, 1.0, -math.pi / 2))
    gait = Gait(("gamma1", "gamma2", "d2", "gamma3", "d3", "gamma4", "d4"), channels)
    with pytest.raises(ComputationError, match="singular set"):
        simulate(SimulationProblem("s", gait, 1.0, route="kinematic",
                                              undriven=(("d1", 0.11, None),), robot=robot))
