"""Independent verification of an optimal control by accurate re-simulation."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from rollerblader_ocp.core.se2 import compose, relative_pose, rotate
from rollerblader_ocp.motion.simulation import simulate_ode
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.ocp.control_model import ControlModel
from rollerblader_ocp.ocp.problem import OcpProblem
from rollerblader_ocp.ocp.tolerance import RESIM_TOL

BOUND_TOL = 1e-4
KEEP_OUT_TOL = 1e-3
INPUT_TOL = 1e-7
REFINE = 10
"""Fine re-simulation intervals per shooting interval."""
MAX_STEPS = 20000
"""CVODES steps allowed per fine interval (a diverging motion stops there, unverified)."""


def refined_grid(t: np.ndarray, refine: int = REFINE) -> np.ndarray:
    """``t`` with every interval cut into ``refine`` equal parts; ``t`` at every refine-th entry.

    Parameters
    ----------
    t : (n,) array
        Increasing times.
    refine : int
        Sub-intervals per interval, >= 1.

    Returns
    -------
    numpy.ndarray
        ``refine * (n - 1) + 1`` times; entry ``refine * k`` is exactly ``t[k]``.
    """
    t = np.asarray(t, dtype=float).ravel()
    sub = t[:-1, None] + np.diff(t)[:, None] * np.linspace(0.0, 1.0, refine, endpoint=False)
    return np.append(sub.ravel(), t[-1])


@dataclass(frozen=True)
class Verification:
    """Errors of the re-simulated solution (CVODES, tolerances 1e-10).

    Attributes
    ----------
    max_node_state_error : float
        Largest difference between the re-simulated and the optimised states at the
        nodes (model coordinates).
    final_pose_error : float
        Largest of ``|x - x_T|, |y - y_T|, |theta - theta_T|`` at ``t = T`` [m, rad].
    final_state_error : float
        Largest difference between the re-simulated final ``(q, qdot)`` and the target.
    max_bound_violation : float
        Largest excursion of the shape outside its bounds on a grid 10 times finer
        than the shooting grid.  The transcription imposes the bounds at the nodes
        only, so a small excursion between nodes is reported, not failed.
    max_constraint_residual : float
        Largest ``|W(q) qdot|`` along the re-simulation (0 up to round-off, by construction).
    bounds_hold_between_nodes : bool
        ``max_bound_violation <= 1e-4``.
    final_pose : tuple of float
        Where the re-simulation ends, ``(x, y, theta)`` at ``t = T``.
    verified : bool
        The re-simulation reaches the target: ``final_pose_error`` and
        ``final_state_error`` within the problem's tolerances (by default 1e-4 and 1e-3,
        :class:`~rollerblader_ocp.ocp.tolerance.Tolerances`).
    min_keep_out_clearance : float
        Smallest distance [m] of a kept point outside its keep-out disk on the fine grid
        (negative inside; None without disks); ``verified`` needs at least
        ``-KEEP_OUT_TOL`` (1e-3 m) between the nodes.
    max_input_violation : float
        Largest excursion of the inputs outside their bounds, relative to
        ``max(1, |bound|)``: at most ``INPUT_TOL`` (1e-7; Ipopt relaxes variable bounds by
        1e-8 relative) for ``verified``.
    periodic : dict or None
        For a periodic problem (the target is the found start carried by the
        displacement): ``displacement``, the re-simulated ``(dx, dy, dtheta)`` in the start's
        body frame; ``periodicity_error``, ``|s(z(T)) - s(z(0))|_inf`` of the invariant part
        ``s`` (shape, rates, body velocity); ``second_period_deviation``, how far a second
        period with the same controls, started where the first ended, strays from the first
        (invariant parts and relative poses, on the fine grid); ``second_period_error``, the
        periodicity error of that second period (it grows when the cycle is unstable).
    fine : Trajectory or None
        The re-simulated motion on the fine grid (:data:`REFINE` sub-intervals per
        shooting interval, full coordinates), each node control repeated on its
        sub-intervals; row ``REFINE * k`` is node ``k``.  None if CVODES failed or the
        motion is not finite.  Not part of :meth:`as_dict` and not compared.
    """

    max_node_state_error: float
    final_pose_error: float
    final_state_error: float
    max_bound_violation: float
    max_constraint_residual: float
    bounds_hold_between_nodes: bool
    verified: bool
    final_pose: tuple[float, float, float] = (float("nan"),) * 3
    min_keep_out_clearance: float | None = None
    max_input_violation: float = 0.0
    periodic: dict | None = None
    fine: Trajectory | None = field(default=None, repr=False, compare=False)
    tolerance: float = RESIM_TOL

    def as_dict(self) -> dict:
        """Plain dictionary for JSON (every field but :attr:`fine`; ``tolerance`` only when
        the strict re-simulation was needed)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)
               if f.name not in ("fine", "tolerance")}
        if self.tolerance != RESIM_TOL:
            out["resimulation_tolerance"] = self.tolerance
        return out


def verify(problem: OcpProblem, model: ControlModel, X: np.ndarray, U: np.ndarray,
           t: np.ndarray | None = None) -> Verification:
    """Re-simulate the piecewise-constant controls ``U`` and compare with ``X`` and the target.

    Parameters
    ----------
    problem : OcpProblem
        The problem (target state and bounds).
    model : ControlModel
        The model the controls were optimised for.
    X, U : numpy.ndarray
        Optimised states (N+1, nx) and controls (N, 4).
    t : numpy.ndarray, optional
        The N+1 node times, uniform from 0 (default ``linspace(0, problem.horizon, N+1)``,
        the grid of both transcriptions; pass the solved grid for a free final time).

    Returns
    -------
    Verification
        The errors, and the fine motion as :attr:`Verification.fine`.

    Notes
    -----
    The re-simulation uses CVODES (variable order, variable step, tolerances
    ``problem.tolerances.integrator``, by default 1e-10), which shares nothing with the
    transcription's fixed-step RK4.  When it misses the target it is repeated at
    ``problem.tolerances.strict`` (1e-12; :mod:`rollerblader_ocp.ocp.tolerance`), so that
    the integrator's own error, amplified along an unstable motion, is not taken for the
    optimum's; the stricter result is the one reported (with its ``resimulation_tolerance``).
    """
    tols = problem.tolerances
    first = _verify_at(problem, model, X, U, t, tols.integrator)
    if first.verified or not math.isfinite(first.final_state_error):
        return first
    return _verify_at(problem, model, X, U, t, tols.strict)


def _verify_at(problem: OcpProblem, model: ControlModel, X: np.ndarray, U: np.ndarray,
               t: np.ndarray | None, tol: float) -> Verification:
    """:func:`verify` with the re-simulation's CVODES tolerances ``tol``."""
    refine = REFINE
    t = np.linspace(0.0, problem.horizon, len(U) + 1) if t is None else np.asarray(t, float)
    U_fine = np.repeat(U, refine, axis=0)
    try:
        Z = simulate_ode(model.ode, X[0], U_fine, float(t[-1] - t[0]), tol=tol,
                         max_steps=MAX_STEPS)
    except RuntimeError:  # CVODES gave up: the controls do not produce a usable motion
        inf = float("inf")
        return Verification(inf, inf, inf, inf, inf, False, False, tolerance=tol)
    nodes = Z[::refine]
    q, qdot = model.to_full(Z)
    fine = refined_grid(t, refine)
    target_q, target_qdot = _target(problem, model, X[0])
    periodic = (_periodicity(problem, model, Z, U_fine, float(t[-1] - t[0]))
                if problem.periodic and np.isfinite(Z).all() else None)
    pose_err = float(np.max(np.abs(model.full.layout.take(q[-1] - target_q, "pose"))))
    state_err = float(max(np.max(np.abs(q[-1] - target_q)),
                          np.max(np.abs(qdot[-1] - target_qdot))))
    lo = np.array([b[0] for b in problem.bounds.shape])
    hi = np.array([b[1] for b in problem.bounds.shape])
    finite = bool(np.isfinite(Z).all())
    resim = Trajectory(fine, q, qdot, U_fine, model.full) if finite else None
    shape = model.full.layout.take(q, "shape")
    violation = float(np.max(np.maximum(np.maximum(lo - shape, shape - hi), 0.0)))
    resid = float(np.max(resim.constraint_residual())) if resim is not None else float("inf")
    clearance = None
    if problem.keep_out:
        clearance = (min(disk.clearance(model.full, q) for disk in problem.keep_out)
                     if finite else -1.0)
    u_lo = np.array([b[0] for b in problem.bounds.inputs])
    u_hi = np.array([b[1] for b in problem.bounds.inputs])
    scale = np.maximum(1.0, np.maximum(np.abs(np.where(np.isfinite(u_lo), u_lo, 0.0)),
                                       np.abs(np.where(np.isfinite(u_hi), u_hi, 0.0))))
    u_violation = float(np.max(np.maximum(np.maximum(u_lo - U, U - u_hi), 0.0) / scale))
    verified = (pose_err <= problem.tolerances.pose and state_err <= problem.tolerances.state
                and (clearance is None or clearance >= -KEEP_OUT_TOL)
                and u_violation <= INPUT_TOL)
    return Verification(
        max_node_state_error=float(np.max(np.abs(nodes - X))),
        final_pose_error=pose_err,
        final_state_error=state_err,
        max_bound_violation=violation,
        max_constraint_residual=resid,
        bounds_hold_between_nodes=bool(violation <= BOUND_TOL),
        verified=bool(verified and finite),
        final_pose=tuple(float(v) for v in model.full.layout.take(q[-1], "pose")),
        fine=resim,
        min_keep_out_clearance=clearance,
        max_input_violation=u_violation,
        periodic=periodic,
        tolerance=tol,
    )


def _target(problem: OcpProblem, model: ControlModel, z0: np.ndarray):
    """The end state ``(q, qdot)`` to reach: fixed, or the start ``z0`` carried (periodic)."""
    if not problem.periodic:
        return np.asarray(problem.end.q), np.asarray(problem.end.qdot)
    q0, qdot0 = (v[0] for v in model.to_full(z0))
    return carried(q0, qdot0, problem.end.displacement)


def carried(q: np.ndarray, qdot: np.ndarray, displacement) -> tuple[np.ndarray, np.ndarray]:
    """The state ``(q, qdot)`` moved rigidly so that its pose becomes ``g * displacement``.

    Notes
    -----
    The left action of eq. (1) by ``h = g dg g^{-1}``: the pose goes to ``g dg``, world-frame
    velocities turn by ``dtheta``, shape and shape rates are unchanged.
    """
    q_new, qdot_new = np.array(q, dtype=float), np.array(qdot, dtype=float)
    q_new[:3] = compose(q[:3], displacement)
    qdot_new[:2] = rotate(float(displacement[2]), np.asarray(qdot[:2], dtype=float))
    return q_new, qdot_new


def _periodicity(problem: OcpProblem, model: ControlModel, Z: np.ndarray, U_fine: np.ndarray,
                 duration: float) -> dict:
    """Displacement, periodicity and a second period with the same controls."""
    inv = model.invariant_state.map(len(Z))
    pose = model.layout.index("pose")
    S1 = np.asarray(inv(Z.T), dtype=float).T
    try:
        Z2 = simulate_ode(model.ode, Z[-1], U_fine, duration, tol=problem.tolerances.integrator,
                          max_steps=MAX_STEPS)
    except RuntimeError:
        Z2 = np.full_like(Z, np.nan)
    S2 = np.asarray(inv(Z2.T), dtype=float).T
    rel1 = np.array([relative_pose(Z[0, pose], z[pose]) for z in Z])
    rel2 = np.array([relative_pose(Z2[0, pose], z[pose]) for z in Z2])
    deviation = max(float(np.max(np.abs(S2 - S1))), float(np.max(np.abs(rel2 - rel1))))
    return {
        "displacement": list(relative_pose(Z[0, pose], Z[-1, pose])),
        "periodicity_error": float(np.max(np.abs(S1[-1] - S1[0]))),
        "second_period_deviation": deviation if np.isfinite(deviation) else float("inf"),
        "second_period_error": float(np.nan_to_num(np.max(np.abs(S2[-1] - S2[0])),
                                                   nan=np.inf)),
    }
