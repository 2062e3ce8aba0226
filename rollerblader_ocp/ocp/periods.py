"""Several periods of a steady gait: the optimum repeated, and a driven gait's steady cycle."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from rollerblader_ocp.core.errors import ComputationError, InputError
from rollerblader_ocp.core.limits import MAX_PERIODS
from rollerblader_ocp.motion.simulation import SimulationProblem, simulate, simulate_ode
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.ocp.baseline import gait_inputs, steady_period
from rollerblader_ocp.ocp.control_model import ControlModel
from rollerblader_ocp.ocp.verify import MAX_STEPS, REFINE

GAIT_STEPS_PER_SECOND = 400
"""Driven-simulation steps per second of a baseline gait's periods (its figure only)."""


@dataclass(frozen=True, eq=False)
class PeriodicMotion:
    """K periods of a steady gait, and of the baseline gait's steady cycle beside it.

    Attributes
    ----------
    periods : int
        K.
    optimum : Trajectory
        The optimal controls applied K times from the start that was found (CVODES,
        :data:`~rollerblader_ocp.ocp.verify.REFINE` sub-intervals per interval).
    baseline : Trajectory or None
        The baseline gait driven through K periods of its steady cycle, with the inputs
        that drive it at the interval midpoints; None without a baseline.
    baseline_gait : str or None
        The baseline gait's name.
    weights : tuple of float
        Diagonal of W, for the cumulative efforts.
    baseline_effort : float or None
        The baseline's quoted effort per period (``OcpSolution.baseline["effort"]``).
    baseline_kind : str
        ``"exact drive"`` (the cumulative effort of :attr:`baseline` is meaningful) or
        ``"pinned at the nodes"`` (the exact drive's effort diverges; the quoted effort is
        that of the problem's NLP with the gait's shapes imposed at the nodes).
    """

    periods: int
    optimum: Trajectory
    baseline: Trajectory | None
    baseline_gait: str | None
    weights: tuple[float, ...]
    baseline_effort: float | None = None
    baseline_kind: str = "exact drive"

    def summary(self) -> dict:
        """``{"count", "end_poses", "effort_per_period"}`` of the re-simulated optimum.

        The end pose of each period and the effort of each period show a cycle that drifts
        (open-loop controls repeated on an unstable cycle) at a glance.
        """
        traj, K = self.optimum, self.periods
        ends = np.linspace(0, len(traj.t) - 1, K + 1).round().astype(int)
        effort = self.cumulative_effort(traj)[ends]
        return {"count": K, "end_poses": [[float(v) for v in traj.pose[k]] for k in ends[1:]],
                "effort_per_period": [float(e) for e in np.diff(effort)]}

    def cumulative_effort(self, trajectory: Trajectory) -> np.ndarray:
        """``int_0^t u^T W u`` at the grid points of ``trajectory`` (inputs constant on
        each interval), (n,)."""
        h = np.diff(trajectory.t)
        density = trajectory.u**2 @ np.asarray(self.weights, dtype=float)
        return np.concatenate([[0.0], np.cumsum(h * density)])


def check_periods(periods: int) -> int:
    """``periods`` if it is an integer in ``[1, MAX_PERIODS]``; else :class:`InputError`."""
    if isinstance(periods, bool) or not isinstance(periods, int) \
            or not 1 <= periods <= MAX_PERIODS:
        raise InputError(f"--periods must be an integer in [1, {MAX_PERIODS}], got {periods!r}")
    return periods


def repeated_optimum(model: ControlModel, z0: np.ndarray, U: np.ndarray, period: float,
                     periods: int) -> Trajectory:
    """The controls ``U`` (N, 4) applied ``periods`` times from ``z0``, re-simulated.

    Raises
    ------
    ComputationError
        If CVODES fails or the motion is not finite.
    """
    U_fine = np.tile(np.repeat(np.asarray(U, dtype=float), REFINE, axis=0), (periods, 1))
    try:
        Z = simulate_ode(model.ode, z0, U_fine, period * periods, tol=1e-10,
                         max_steps=MAX_STEPS)
    except RuntimeError as exc:
        raise ComputationError(f"re-simulating {periods} periods failed: {exc}") from None
    if not np.isfinite(Z).all():
        raise ComputationError(f"re-simulating {periods} periods gave a motion that is not "
                               "finite")
    q, qdot = model.to_full(Z)
    t = np.linspace(0.0, period * periods, len(Z))
    return Trajectory(t, q, qdot, U_fine, model.full)


def gait_periods(gait: SimulationProblem, period: float, pose0, periods: int) -> Trajectory:
    """``gait`` driven through ``periods`` periods of its steady cycle from ``pose0``.

    Notes
    -----
    The inputs are those that drive the shape path exactly (:func:`gait_inputs`, full
    route) at the midpoints of the simulation steps, which never fall on the singular
    instants of the paper's gaits; the figure's cumulative effort is their midpoint rule.
    """
    p0 = float(steady_period(gait, period)[0].p[0])
    problem = replace(gait, duration=period * periods, g0=tuple(pose0), p0=p0)
    sim = simulate(problem, steps_per_second=GAIT_STEPS_PER_SECOND)
    t = sim.t
    u = gait_inputs(problem, 0.5 * (t[:-1] + t[1:]))
    tr = sim.trajectory
    return Trajectory(t, tr.q, tr.qdot, u, tr.model)


def periodic_motion(model: ControlModel, z0: np.ndarray, U: np.ndarray, period: float,
                    periods: int, weights, gait: SimulationProblem | None, pose0,
                    baseline: dict | None = None) -> PeriodicMotion:
    """K periods of the optimum and, if ``gait`` is given, of its steady cycle.

    Parameters
    ----------
    model : ControlModel
        The model the controls were optimised for.
    z0 : numpy.ndarray
        The start state that was found (model coordinates).
    U : numpy.ndarray
        The optimal controls (N, 4).
    period : float
        T [s].
    periods : int
        K, in ``[1, MAX_PERIODS]``.
    weights : array_like
        Diagonal of W.
    gait : SimulationProblem or None
        The baseline gait, with the problem's parameters (its friction).
    pose0 : tuple of float
        Where both motions start.
    baseline : dict, optional
        The solution's baseline report (its ``effort`` and ``kind``).
    """
    periods = check_periods(periods)
    optimum = repeated_optimum(model, z0, U, period, periods)
    report = baseline or {}
    motion = gait_periods(gait, period, pose0, periods) if gait is not None else None
    return PeriodicMotion(periods, optimum, motion, gait.name if gait is not None else None,
                          tuple(float(w) for w in weights), report.get("effort"),
                          report.get("kind", "exact drive"))


__all__ = ["PeriodicMotion", "check_periods", "gait_periods", "periodic_motion",
           "repeated_optimum"]
