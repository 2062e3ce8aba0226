"""Effort of a driven-shape gait: the torques and forces the paper's gaits need."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from rollerblader_ocp.errors import InputError
from rollerblader_ocp.model.full import FullModel
from rollerblader_ocp.model.reduced import ReducedModel
from rollerblader_ocp.quadrature import gauss_panels
from rollerblader_ocp.simulation import GaitProblem, simulate_gait


def gait_inputs(problem: GaitProblem, t: np.ndarray, route: str = "full") -> np.ndarray:
    """Inputs ``u(t)`` that make the robot follow the gait's shape path exactly.

    Parameters
    ----------
    problem : GaitProblem
        The gait (its ``p0`` and parameters are used; the pose is irrelevant by symmetry).
    t : numpy.ndarray
        Times, none on the singular set.
    route : {"full", "reduced"}
        ``"full"``: inverse dynamics of the full model with the shape prescribed
        (:attr:`FullModel.prescribed_shape_dynamics`).  ``"reduced"``: eq. (17),
        ``u = M~ rddot + rdot^T C~ rdot + N~``.  The two are independent routes.

    Returns
    -------
    numpy.ndarray
        Shape (len(t), 4).

    Notes
    -----
    The body velocity comes from eq. (15) with ``p(t)`` from the driven simulation
    (identically 0 for the paper's gaits).  By SE(2) invariance the inputs do not
    depend on the pose, so the robot is placed at the identity.
    """
    t = np.asarray(t, dtype=float)
    full = FullModel(problem.params)
    red = ReducedModel(full)
    r, rdot, rddot = problem.gait.evaluate(t)
    if problem.gait.symmetry() is not None and problem.p0 == 0.0:
        p = np.zeros_like(t)
    else:
        sim = simulate_gait(replace(problem, duration=float(t.max())))
        p = np.interp(t, sim.t, sim.p)
    n = len(t)
    xi = np.asarray(red.body_velocity.map(n)(r.T, rdot.T, p), dtype=float)
    if route == "reduced":
        Mt = np.asarray(red.shape_inertia.map(n)(r.T)[0], dtype=float).reshape(4, 4, n, order="F")
        rCr, Nt = (np.asarray(v, dtype=float) for v in red.shape_forces.map(n)(r.T, rdot.T, p))
        return (np.einsum("ijk,kj->ki", Mt, rddot) + rCr.T + Nt.T)
    if route != "full":
        raise InputError(f"route must be 'full' or 'reduced', got {route!r}")
    q = np.vstack([np.zeros((3, n)), r.T])
    qdot = np.vstack([xi, rdot.T])
    u = full.prescribed_shape_dynamics.map(n)(q, qdot, rddot.T)[2]
    return np.asarray(u, dtype=float).T


def gait_effort(
    problem: GaitProblem, weights, duration: float, panels: int = 100, order: int = 8
) -> float:
    """``int_0^T u^T W u dt`` for the inputs that drive the gait (composite Gauss-Legendre).

    Parameters
    ----------
    problem : GaitProblem
        The gait.
    weights : array_like
        Diagonal of W (4 numbers).
    duration : float
        T [s].
    panels, order : int
        Quadrature panels and nodes per panel; the nodes are interior, so the
        singular instants of the paper's gaits are never evaluated.

    Returns
    -------
    float
        The effort.
    """
    t, w = gauss_panels(0.0, duration, panels, order)
    u = gait_inputs(problem, t)
    return float(np.sum(w * (u**2 @ np.asarray(weights, dtype=float))))
