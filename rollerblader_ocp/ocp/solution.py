"""The result objects of an optimal-control solve, built on one :class:`Trajectory`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.ocp.attempt import Attempt
from rollerblader_ocp.ocp.history import IterationHistory
from rollerblader_ocp.ocp.refinement import Refinement
from rollerblader_ocp.ocp.verify import Verification


@dataclass(frozen=True, eq=False)
class MotionRecord:
    """What the figures need of a solved motion; built from a solution or read from disk.

    Attributes
    ----------
    name : str
        Problem name.
    trajectory : Trajectory
        Nodes ``t``, ``q``, ``qdot`` and the piecewise-constant inputs ``u``.
    cost : float
        Objective value of the optimum.
    baseline : dict or None
        ``{"gait": ..., "effort": ...}`` of the reference gait, if any.
    ok : bool
        Solved and verified.
    fine : Trajectory or None
        The re-simulated motion on the fine grid (row ``refine * k`` is node ``k``), which
        the figures sample between the nodes; None if there is none.
    history : IterationHistory or None
        Ipopt's per-iteration history of the winning attempt, if recorded.
    """

    name: str
    trajectory: Trajectory
    cost: float
    baseline: dict | None
    ok: bool
    obstacles: tuple[tuple[tuple[float, float], float], ...] = ()
    fine: Trajectory | None = None
    history: IterationHistory | None = None


@dataclass(frozen=True, eq=False)
class OcpSolution:
    """An optimal motion: the winning attempt, its verification and the comparison baseline.

    Attributes
    ----------
    name, model : str
        Problem and control-model names.
    trajectory : Trajectory
        The optimum at the nodes, in full coordinates ``(q, qdot)``, with its inputs.
    X : (N+1, nx) array
        The node states in the model's own coordinates.
    winner : Attempt
        The attempt kept (solved and verified first, then lowest cost).
    verification : Verification
        Re-simulation errors of the winner.
    attempts : tuple of Attempt
        Every initial guess tried.
    build_time_s : float
        Time to transcribe the problem and create the solver [s].
    baseline : dict or None
        The effort of a reference gait (the paper's), with its description.
    evaluation : str
        How the NLP's functions were evaluated (virtual machine or compiled library,
        :mod:`rollerblader_ocp.ocp.compiled`).
    jobs : int
        Candidate guesses solved at once (:mod:`rollerblader_ocp.ocp.pool`).
    refinement : Refinement, optional
        The grids tried until the winner verified (:mod:`rollerblader_ocp.ocp.refinement`):
        the first is the grid as posed, the last solved one is the grid of
        :attr:`trajectory`.
    """

    name: str
    model: str
    trajectory: Trajectory
    X: np.ndarray
    winner: Attempt
    verification: Verification
    attempts: tuple[Attempt, ...]
    build_time_s: float
    baseline: dict | None = None
    obstacles: tuple[tuple[tuple[float, float], float], ...] = ()
    evaluation: str = "virtual machine"
    jobs: int = 1
    refinement: Refinement | None = None

    @property
    def cost(self) -> float:
        """Objective value of the winner."""
        return self.winner.result.cost

    @property
    def status(self) -> str:
        """Ipopt's return status for the winner."""
        return self.winner.result.status

    @property
    def success(self) -> bool:
        """Whether Ipopt converged for the winner."""
        return self.winner.result.success

    @property
    def iterations(self) -> int:
        """Ipopt iterations of the winner."""
        return self.winner.result.iterations

    @property
    def guess(self) -> str:
        """Name of the winning initial guess."""
        return self.winner.guess

    @property
    def wall_time_s(self) -> float:
        """Solver time summed over every attempt and refinement round [s]."""
        refined = self.refinement.wall_time_s if self.refinement is not None else 0.0
        return sum(a.result.wall_time_s for a in self.attempts) + refined

    @property
    def ok(self) -> bool:
        """Solved and verified."""
        return self.success and self.verification.verified

    @property
    def fine(self) -> Trajectory | None:
        """The winner's re-simulation on the fine grid (:attr:`Verification.fine`), if any."""
        return self.verification.fine

    @property
    def history(self) -> IterationHistory | None:
        """Ipopt's per-iteration history of the winner (``NlpResult.history``), if recorded."""
        return self.winner.result.history

    @property
    def t(self) -> np.ndarray:
        """Node times."""
        return self.trajectory.t

    @property
    def q(self) -> np.ndarray:
        """Configuration at the nodes, (N+1, 7)."""
        return self.trajectory.q

    @property
    def qdot(self) -> np.ndarray:
        """Velocity at the nodes, (N+1, 7)."""
        return self.trajectory.qdot

    @property
    def U(self) -> np.ndarray:
        """Piecewise-constant inputs, (N, 4)."""
        return self.trajectory.u

    def record(self) -> MotionRecord:
        """The :class:`MotionRecord` of this solution."""
        return MotionRecord(self.name, self.trajectory, self.cost, self.baseline, self.ok,
                            obstacles=self.obstacles, fine=self.fine, history=self.history)

    def summary(self) -> dict:
        """JSON-ready summary (without the trajectories).

        ``"history"`` holds :meth:`IterationHistory.as_dict` of the winner, or None.
        """
        final = self.trajectory.final()
        history = self.history
        return {
            "name": self.name,
            "model": self.model,
            "success": self.success,
            "verified": self.verification.verified,
            "status": self.status,
            "cost": self.cost,
            "iterations": self.iterations,
            "wall_time_s": self.wall_time_s,
            "build_time_s": self.build_time_s,
            "evaluation": self.evaluation,
            "jobs": self.jobs,
            "final": {k: final[k] for k in ("x", "y", "theta")},
            "guess": self.guess,
            "verification": self.verification.as_dict(),
            "attempts": [a.as_dict() for a in self.attempts],
            "baseline": self.baseline,
            "parameters": self.trajectory.model.parameter_values(),
            **self.trajectory.model.identity(),
            "solver_stats": self.winner.result.stats,
            "horizon_s": self.trajectory.duration,
            "nodes": self.trajectory.n,
            "keep_out": [{"center": list(c), "radius": r} for c, r in self.obstacles],
            "history": history.as_dict() if history is not None else None,
            **({"refinement": self.refinement.as_dict()} if self.refinement else {}),
        }


__all__ = ["MotionRecord", "OcpSolution"]
