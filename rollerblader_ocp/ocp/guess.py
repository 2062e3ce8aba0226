"""Initial guesses for the transcribed OCP, on the node grid."""

from __future__ import annotations

import numpy as np

from rollerblader_ocp.model.full import FREE_INDEX
from rollerblader_ocp.ocp.baseline import gait_inputs
from rollerblader_ocp.ocp.dynamics import ControlModel
from rollerblader_ocp.ocp.problem import OcpProblem
from rollerblader_ocp.simulation import GaitProblem, simulate_gait


def straight_guess(problem: OcpProblem, model: ControlModel, t: np.ndarray):
    """Configuration interpolated linearly from start to end, velocities slaved, zero inputs.

    Returns
    -------
    tuple of numpy.ndarray
        ``X`` (len(t), nx) and ``U`` (len(t) - 1, 4).
    """
    s = (t / problem.horizon)[:, None]
    q0, q1 = np.asarray(problem.start.q), np.asarray(problem.end.q)
    q = (1 - s) * q0 + s * q1
    qdot_const = (q1 - q0) / problem.horizon
    X = np.empty((len(t), model.nx))
    for k in range(len(t)):
        qdot = qdot_const.copy()
        W = np.asarray(model.full.constraint_forms(q[k]), dtype=float)
        qdot[[4, 6]] = 0.0  # slave d1dot, d2dot to the constraints (W's d-columns are +-1)
        qdot[[4, 6]] = -np.array([W[0] @ qdot / W[0, 4], W[1] @ qdot / W[1, 6]])
        X[k] = _encode_loose(model, q[k], qdot)
    return X, np.zeros((len(t) - 1, 4))


def _encode_loose(model: ControlModel, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """Model state of ``(q, qdot)`` without the checks of :meth:`ControlModel.encode`.

    A guess need not be consistent; for the reduced model p is taken as 0 near the
    singular set, where it is undefined.
    """
    if model.name == "full":
        return np.concatenate([q, qdot[list(FREE_INDEX)]])
    measure = float(model.reduced.singularity_measure(q[3:]))
    p = float(model.reduced.momentum(q, qdot)) if measure > 1e-6 else 0.0
    return np.concatenate([q, qdot[3:], [p]])


def gait_guess(problem: OcpProblem, model: ControlModel, t: np.ndarray, gait: GaitProblem):
    """The driven gait, started at the problem's start pose, sampled on the node grid.

    Notes
    -----
    The controls are the inverse-dynamics inputs that drive the gait, at the
    interval midpoints (never on the singular instants of the paper's gaits).
    """
    start = problem.start.q[:3]
    sim_problem = GaitProblem(gait.name, gait.gait, problem.horizon, tuple(start), gait.p0,
                              problem.params)
    sim = simulate_gait(sim_problem, steps_per_second=max(400, 4 * len(t)))
    X = np.empty((len(t), model.nx))
    q, qdot = sim.trajectory.q, sim.trajectory.qdot
    for k, tk in enumerate(t):
        j = int(np.argmin(np.abs(sim.t - tk)))
        X[k] = _encode_loose(model, q[j], qdot[j])
    mid = 0.5 * (t[:-1] + t[1:])
    U = gait_inputs(sim_problem, mid)
    return X, U
