"""Initial guesses for the transcribed OCP, on the node grid."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from rollerblader_ocp.core.layout import Q
from rollerblader_ocp.core.se2 import compose
from rollerblader_ocp.motion.simulation import SimulationProblem, simulate
from rollerblader_ocp.ocp.baseline import gait_inputs, steady_period
from rollerblader_ocp.ocp.control_model import ControlModel, FullControlModel
from rollerblader_ocp.ocp.problem import OcpProblem


def guess_endpoints(problem: OcpProblem) -> tuple[np.ndarray, np.ndarray]:
    """The configurations a straight guess joins: the fixed ends, or for a periodic problem
    the start pose and its displacement, both at the middle of the shape bounds."""
    if not problem.periodic:
        return np.asarray(problem.start.q), np.asarray(problem.end.q)
    shape = [0.5 * (lo + hi) for lo, hi in problem.bounds.shape]
    pose0 = problem.start.pose
    return (np.array([*pose0, *shape]),
            np.array([*compose(pose0, problem.end.displacement), *shape]))


def straight_guess(problem: OcpProblem, model: ControlModel, t: np.ndarray):
    """Configuration interpolated linearly from start to end, velocities slaved, zero inputs.

    Returns
    -------
    tuple of numpy.ndarray
        ``X`` (len(t), nx) and ``U`` (len(t) - 1, 4).
    """
    q, qdot = _straight(problem, t)
    return _slaved(model, q, qdot), np.zeros((len(t) - 1, model.full.u.numel()))


def _straight(problem: OcpProblem, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``q`` interpolated linearly between :func:`guess_endpoints`, at constant ``qdot``."""
    s = (t / problem.horizon)[:, None]
    q0, q1 = guess_endpoints(problem)
    q = (1 - s) * q0 + s * q1
    return q, np.tile((q1 - q0) / problem.horizon, (len(t), 1))


def shape_guess(problem: OcpProblem, model: ControlModel, t: np.ndarray,
                gait: SimulationProblem):
    """The gait's shape path with the straight guess's pose, velocities slaved, zero inputs.

    Notes
    -----
    For a gait whose own displacement differs from the problem's (a shape cycle borrowed
    from another gait), the pose moves at constant rate from the start to the target and the
    shape and its rates follow the gait; ``d1dot, d2dot`` are then slaved to the skate
    constraints, so that each node is a consistent state.
    """
    q, qdot = _straight(problem, t)
    r, rdot, _ = gait.gait.evaluate(t)
    driven = [3 + gait.robot.coordinates.index(name) for name in gait.gait.names]
    q[:, driven], qdot[:, driven] = r, rdot
    return _slaved(model, q, qdot), np.zeros((len(t) - 1, model.full.u.numel()))


WAVE_FRACTION = 0.25
"""Amplitude of a ``"wave"`` guess's joint motion, as a fraction of each bound's width."""


def wave_guess(problem: OcpProblem, model: ControlModel, t: np.ndarray):
    """The straight guess with every joint coordinate waving once, phase-shifted, zero inputs.

    Notes
    -----
    Coordinate ``k`` adds ``a_k sin(pi t / T) sin(2 pi t / T + k pi / 2)`` to the straight
    line, with ``a_k`` a quarter of its bound's width (0.25 where unbounded), clipped to the
    bounds.  The envelope vanishes at both ends, so the boundary shapes are kept.  A
    nonholonomic robot moves its body only by a shape loop; from a guess with no shape
    motion (``"straight"``) the linearized constraints cannot reach a displacement, and Ipopt
    may report local infeasibility there.
    """
    q, qdot = _straight(problem, t)
    T = float(problem.horizon)
    envelope, rate = np.sin(np.pi * t / T), np.pi / T * np.cos(np.pi * t / T)
    omega = 2 * np.pi / T
    for k, (lo, hi) in enumerate(problem.bounds.shape):
        width = hi - lo if np.isfinite(hi - lo) else 1.0
        a, phase = WAVE_FRACTION * width, k * np.pi / 2
        wave = a * envelope * np.sin(omega * t + phase)
        q[:, 3 + k] = np.clip(q[:, 3 + k] + wave, lo, hi)
        qdot[:, 3 + k] += a * (rate * np.sin(omega * t + phase)
                               + omega * envelope * np.cos(omega * t + phase))
    return _slaved(model, q, qdot), np.zeros((len(t) - 1, model.full.u.numel()))


def _slaved(model: ControlModel, q: np.ndarray, qdot_free: np.ndarray) -> np.ndarray:
    """Model states of ``q`` with ``qdot_free``'s free velocities and the others slaved.

    Notes
    -----
    The slaved velocities (the description's choice) solve ``W(q) qdot = 0`` with the free
    ones held.  Where the choice is of world-frame rates and ``W``'s slaved columns form a
    diagonal block (the paper's robot: ``d1dot, d2dot`` each in one skate's row, entries
    +-1), each row is solved for its own slaved rate by one division, exactly; otherwise
    ``qdot = B(q) v`` with ``v`` the free velocities.
    """
    X = np.empty((len(q), model.nx))
    choice = model.full.choice
    slaved = list(choice.slaved)
    minimal = FullControlModel(model.full)
    for k in range(len(q)):
        W = np.asarray(model.full.constraint_forms(q[k]), dtype=float).reshape(len(slaved), -1) \
            if choice.frame == "world" and len(slaved) == model.full.nk else None
        block = W[:, slaved] if W is not None else None
        if block is not None and np.all((block != 0.0) == np.eye(len(slaved), dtype=bool)):
            qdot = np.array(qdot_free[k], dtype=float)
            qdot[slaved] = 0.0
            qdot[slaved] = -np.array([W[i] @ qdot / W[i, j] for i, j in enumerate(slaved)])
            X[k] = model.encode_loose(q[k], qdot)
            continue
        v = minimal.encode_loose(q[k], qdot_free[k])[len(q[k]):]  # the free velocities
        B = np.asarray(model.full.distribution_basis(q[k]), dtype=float)
        X[k] = model.encode_loose(q[k], B @ v)
    return X


def gait_guess(problem: OcpProblem, model: ControlModel, t: np.ndarray,
               gait: SimulationProblem):
    """The driven gait, started at the problem's start pose, sampled on the node grid.

    Notes
    -----
    The controls are the inverse-dynamics inputs that drive the gait, at the
    interval midpoints (never on the singular instants of the paper's gaits); a described
    robot's gait (:func:`robot_gait_guess`) starts with zero inputs.
    """
    if gait.route != "reduced" or gait.robot.actuated != gait.robot.coordinates:
        return robot_gait_guess(problem, model, t, gait)
    p0 = gait.p0
    if problem.periodic:  # start on the gait's steady cycle under the same friction
        start = problem.start.pose
        p0 = float(steady_period(replace(gait, robot=problem.robot), problem.horizon)[0].p[0])
    else:
        start = Q.take(problem.start.q, "pose")
    sim_problem = replace(gait, duration=problem.horizon, g0=tuple(start), p0=p0,
                          robot=problem.robot)
    sim = simulate(sim_problem, steps_per_second=max(400, 4 * len(t)))
    X = np.empty((len(t), model.nx))
    q, qdot = sim.trajectory.q, sim.trajectory.qdot
    for k, tk in enumerate(t):
        j = int(np.argmin(np.abs(sim.t - tk)))
        X[k] = model.encode_loose(q[j], qdot[j])
    mid = 0.5 * (t[:-1] + t[1:])
    U = gait_inputs(sim_problem, mid)
    return X, U


def robot_gait_guess(problem: OcpProblem, model: ControlModel, t: np.ndarray,
                     gait: SimulationProblem):
    """A described robot's gait simulated by its own route from the problem's start pose
    over the horizon, sampled on the node grid, with zero inputs.

    Notes
    -----
    Each node is a state the robot reaches under the gait (the constraints hold, the body
    moves as the shape drives it); the inputs that would drive it are left to Ipopt, as for
    the ``straight`` and ``wave`` guesses.
    """
    start = problem.start.pose if problem.periodic else tuple(problem.start.q[:3])
    sim = simulate(replace(gait, g0=tuple(float(v) for v in start),
                                 duration=problem.horizon),
                         steps_per_second=max(400, int(np.ceil(4 * len(t) / problem.horizon))))
    traj = sim.trajectory
    X = np.empty((len(t), model.nx))
    for k, tk in enumerate(t):
        j = int(np.argmin(np.abs(traj.t - tk)))
        X[k] = model.encode_loose(traj.q[j], traj.qdot[j])
    return X, np.zeros((len(t) - 1, model.full.u.numel()))
