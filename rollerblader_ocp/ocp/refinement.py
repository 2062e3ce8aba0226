"""Mesh refinement until verified: a solved optimum whose re-simulation misses its target is
solved again on a finer grid, warm-started from the previous optimum.

The transcription integrates each interval with a fixed step (RK4, or the collocation
polynomial); the verification re-simulates the same piecewise-constant inputs with CVODES
(:mod:`rollerblader_ocp.ocp.verify`).  When Ipopt converged but the re-simulation misses,
the difference is the transcription's discretisation error, which an optimum may even
exploit (an input that is cheap only because RK4 gets its effect wrong).  Each round
refines the grid where that error arises:

* multiple shooting, the target missed: the RK4 steps per interval ``M`` are doubled.  The
  NLP keeps its variables and constraints, so the previous primal-dual point restarts Ipopt
  exactly where it stopped (:meth:`~rollerblader_ocp.ocp.transcription.Nlp.solve`'s
  ``warm``);
* a keep-out disk entered between the nodes, or collocation: the intervals ``N`` are
  doubled, the previous node states interpolated onto the new nodes and each input held on
  both halves of its interval.

Rounds stop when an optimum verifies, when Ipopt fails on the finer grid (the last solved
optimum is kept), when the next grid would pass the size limits, or after
``method.refinements`` rounds.  An optimum that leaves its input bounds is not refined:
that is not a discretisation error.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.ocp.attempt import Attempt
from rollerblader_ocp.ocp.method import MethodSpec
from rollerblader_ocp.ocp.problem import OcpProblem
from rollerblader_ocp.ocp.verify import INPUT_TOL, KEEP_OUT_TOL, Verification


def grid_of(method: MethodSpec) -> dict:
    """The grid of ``method`` as plain data: transcription, N and M (or the degree)."""
    out: dict = {"transcription": method.transcription, "intervals": method.intervals}
    if method.transcription == "multiple_shooting":
        out["steps_per_interval"] = method.steps_per_interval
    else:
        out["collocation_degree"] = method.collocation_degree
    return out


def grid_text(method: MethodSpec) -> str:
    """``N = 50, M = 8`` (multiple shooting) or ``N = 100, degree 3`` (collocation)."""
    if method.transcription == "multiple_shooting":
        return f"N = {method.intervals}, M = {method.steps_per_interval}"
    return f"N = {method.intervals}, degree {method.collocation_degree}"


def refinable(attempt: Attempt) -> bool:
    """Ipopt converged, the re-simulation is finite and misses, and not by an input bound."""
    v = attempt.verification
    return (attempt.result.success and v is not None and not v.verified
            and np.isfinite(v.final_state_error) and v.max_input_violation <= INPUT_TOL)


def next_method(method: MethodSpec, verification: Verification) -> tuple[MethodSpec, str]:
    """The finer grid after ``verification`` missed, and why it was chosen."""
    clearance = verification.min_keep_out_clearance
    if clearance is not None and clearance < -KEEP_OUT_TOL:
        return (replace(method, intervals=2 * method.intervals),
                f"a keep-out disk entered by {-clearance:.3g} m between the nodes: "
                f"intervals doubled")
    miss = (f"the re-simulation misses the target (pose error "
            f"{verification.final_pose_error:.3g}, state error "
            f"{verification.final_state_error:.3g})")
    if method.transcription == "multiple_shooting":
        return (replace(method, steps_per_interval=2 * method.steps_per_interval),
                f"{miss}: RK4 steps per interval doubled")
    return replace(method, intervals=2 * method.intervals), f"{miss}: intervals doubled"


def interpolated_nodes(attempt: Attempt, intervals: int) -> tuple[np.ndarray, np.ndarray]:
    """The optimum of ``attempt`` on ``intervals`` uniform intervals: node states linearly
    interpolated in normalised time, each input held over the new intervals it covers."""
    r = attempt.result
    s_old = np.linspace(0.0, 1.0, len(r.X))
    s_new = np.linspace(0.0, 1.0, intervals + 1)
    X0 = np.column_stack([np.interp(s_new, s_old, r.X[:, j]) for j in range(r.X.shape[1])])
    mid = 0.5 * (s_new[:-1] + s_new[1:])
    k = np.clip((mid * len(r.U)).astype(int), 0, len(r.U) - 1)
    return X0, np.asarray(r.U)[k]


@dataclass(frozen=True)
class Round:
    """One grid tried: the method, why it was chosen, and the attempt solved on it.

    ``attempt`` is None when the grid was not posed (``note`` says why)."""

    method: MethodSpec
    why: str
    attempt: Attempt | None
    note: str = ""

    def as_dict(self) -> dict:
        """Plain data for ``solution.json``."""
        out = {**grid_of(self.method), "why": self.why}
        if self.attempt is not None:
            r, v = self.attempt.result, self.attempt.verification
            out.update(status=r.status, success=r.success, cost=r.cost,
                       iterations=r.iterations, wall_time_s=r.wall_time_s,
                       verified=self.attempt.verified)
            if v is not None:
                out.update(final_pose_error=v.final_pose_error,
                           final_state_error=v.final_state_error,
                           max_node_state_error=v.max_node_state_error)
        if self.note:
            out["note"] = self.note
        return out


@dataclass(frozen=True)
class Refinement:
    """The rounds of a solve's refinement; the first is the grid as posed.

    Attributes
    ----------
    rounds : tuple of Round
        Every grid tried, in order.
    limit : int
        The most refinement rounds allowed (``ocp.refinements``; 0 switches it off).
    final : MethodSpec
        The grid of the optimum kept.
    """

    rounds: tuple[Round, ...]
    limit: int
    final: MethodSpec

    @property
    def iterations(self) -> int:
        """Ipopt iterations of the refined rounds (the first, as posed, excluded)."""
        return sum(r.attempt.result.iterations for r in self.rounds[1:]
                   if r.attempt is not None)

    @property
    def wall_time_s(self) -> float:
        """Solver time of the refined rounds (the first, as posed, excluded) [s]."""
        return sum(r.attempt.result.wall_time_s for r in self.rounds[1:]
                   if r.attempt is not None)

    def line(self) -> str:
        """One line: the grids tried and the one kept (empty when not refined)."""
        if len(self.rounds) == 1:
            return ""
        tried = " -> ".join(grid_text(r.method) for r in self.rounds)
        return (f"mesh refined in {len(self.rounds) - 1} round(s): {tried}; kept "
                f"{grid_text(self.final)} ({self.iterations} iterations in the refined "
                f"rounds, {self.rounds[0].attempt.result.iterations} as posed)")

    def as_dict(self) -> dict:
        """Plain data for ``solution.json``: the limit, the rounds and the grid kept."""
        return {"limit": self.limit, "refined": len(self.rounds) > 1,
                "grid": grid_of(self.final), "rounds": [r.as_dict() for r in self.rounds]}


Solver = Callable[[OcpProblem, Attempt, "tuple[np.ndarray, np.ndarray] | None"], Attempt]
"""``(problem on the finer grid, previous attempt, warm nodes or None) -> attempt``: builds
that grid's NLP, solves it and verifies the result."""


def refine(problem: OcpProblem, first: Attempt, solver: Solver,
           check: Callable[[OcpProblem], None] = lambda _p: None,
           report: Callable[[str], None] = lambda _line: None,
           ) -> tuple[OcpProblem, Attempt, Refinement]:
    """Refine the grid of ``problem`` until its optimum verifies (the module's rules).

    Parameters
    ----------
    problem : OcpProblem
        The problem as posed; ``problem.method.refinements`` bounds the rounds.
    first : Attempt
        The winner on the posed grid.
    solver : Solver
        Solves a problem on a finer grid from the previous attempt.
    check : callable
        Raises :class:`InputError` for a problem beyond the size limits.
    report : callable
        Receives a progress line per round.

    Returns
    -------
    (OcpProblem, Attempt, Refinement)
        The problem on the grid kept, its attempt, and every round.
    """
    rounds = [Round(problem.method, "as posed", first)]
    current, best = problem, first
    while refinable(best) and len(rounds) <= problem.method.refinements:
        method, why = next_method(current.method, best.verification)
        horizon = best.result.T if current.free_time else current.horizon
        candidate = replace(current, method=method, horizon=float(horizon))
        try:
            check(candidate)
        except InputError as exc:
            rounds.append(Round(method, why, None, f"not posed: {exc}"))
            break
        report(f"{problem.name}: refining: {why}")
        same = method.intervals == current.method.intervals
        attempt = solver(candidate, best, None if same else interpolated_nodes(
            best, method.intervals))
        rounds.append(Round(method, why, attempt))
        if not attempt.result.success:
            break
        current, best = candidate, attempt
    return current, best, Refinement(tuple(rounds), problem.method.refinements, current.method)


__all__ = ["Refinement", "Round", "Solver", "grid_of", "grid_text", "interpolated_nodes",
           "next_method",
           "refinable", "refine"]
