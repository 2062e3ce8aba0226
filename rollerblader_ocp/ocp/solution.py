"""The result object of an optimal-control solve."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rollerblader_ocp.model.full import Q_NAMES, U_NAMES, FullModel
from rollerblader_ocp.ocp.verify import Verification
from rollerblader_ocp.parameters import Parameters
from rollerblader_ocp.trajectory import Trajectory

TRAJECTORY_COLUMNS = (
    "t", *Q_NAMES, *(f"{n}dot" for n in Q_NAMES), *U_NAMES,
)
"""Columns of ``trajectory.csv``."""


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
    """

    name: str
    trajectory: Trajectory
    cost: float
    baseline: dict | None
    ok: bool


@dataclass(frozen=True)
class Attempt:
    """One initial guess tried, and how Ipopt fared from it."""

    guess: str
    status: str
    success: bool
    cost: float
    iterations: int
    wall_time_s: float
    verified: bool

    def as_dict(self) -> dict:
        """Plain dictionary for JSON."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class OcpSolution:
    """An optimal motion: the winning attempt, its verification and the comparison baseline.

    Attributes
    ----------
    t : (N+1,) array
        Node times.
    q, qdot : (N+1, 7) arrays
        Full configuration and velocity at the nodes (whichever model was used).
    U : (N, 4) array
        Piecewise-constant inputs ``(tau_gamma1, f_d1, tau_gamma2, f_d2)``.
    X : (N+1, nx) array
        The states in the model's own coordinates.
    cost : float
        Effort ``int u^T W u dt``.
    verification : Verification
        Re-simulation errors.
    attempts : tuple of Attempt
        Every initial guess tried; ``guess`` names the winner.
    baseline : dict or None
        The effort of a reference gait (the paper's) with its description.
    """

    name: str
    model: str
    t: np.ndarray
    X: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    U: np.ndarray
    cost: float
    status: str
    success: bool
    iterations: int
    wall_time_s: float
    build_time_s: float
    stats: dict
    guess: str
    verification: Verification
    attempts: tuple[Attempt, ...] = ()
    baseline: dict | None = None
    params: Parameters = field(default_factory=Parameters)
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Solved and verified."""
        return self.success and self.verification.verified

    def record(self) -> MotionRecord:
        """The :class:`MotionRecord` of this solution."""
        trajectory = Trajectory(self.t, self.q, self.qdot, self.U, FullModel(self.params))
        return MotionRecord(self.name, trajectory, self.cost, self.baseline, self.ok)

    def final(self) -> dict[str, float]:
        """Final pose of the optimised trajectory."""
        return {"x": float(self.q[-1, 0]), "y": float(self.q[-1, 1]),
                "theta": float(self.q[-1, 2])}

    def trajectory_rows(self) -> np.ndarray:
        """Rows of ``trajectory.csv``: the state at ``t_k`` and the control on ``[t_k, t_k+1)``.

        The last row repeats the last control.
        """
        U = np.vstack([self.U, self.U[-1:]])
        return np.column_stack([self.t, self.q, self.qdot, U])

    def summary(self) -> dict:
        """JSON-ready summary (without the trajectory)."""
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
            "final": self.final(),
            "guess": self.guess,
            "verification": self.verification.as_dict(),
            "attempts": [a.as_dict() for a in self.attempts],
            "baseline": self.baseline,
            "parameters": self.params.as_dict(),
            "solver_stats": self.stats,
            **self.extra,
        }
