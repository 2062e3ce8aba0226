"""Solve an :class:`OcpProblem`: transcribe, try each initial guess, verify, compare."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping

import numpy as np

from rollerblader_ocp.ocp.baseline import gait_effort
from rollerblader_ocp.ocp.collocation import DirectCollocation
from rollerblader_ocp.ocp.dynamics import ControlModel, control_model
from rollerblader_ocp.ocp.guess import gait_guess, straight_guess
from rollerblader_ocp.ocp.problem import OcpProblem
from rollerblader_ocp.ocp.solution import Attempt, OcpSolution
from rollerblader_ocp.ocp.transcription import MultipleShooting, Ocp
from rollerblader_ocp.ocp.verify import verify
from rollerblader_ocp.simulation import GaitProblem


def build_ocp(problem: OcpProblem, model: ControlModel) -> Ocp:
    """The continuous-time OCP of ``problem`` in the coordinates of ``model``.

    Raises
    ------
    ValueError
        If a boundary state violates the constraints or (reduced model) lies on the
        singular set.
    """
    x0 = model.encode(problem.start, "start")
    xf = model.encode(problem.end, "end")
    x_lb, x_ub = np.full(model.nx, -np.inf), np.full(model.nx, np.inf)
    x_lb[3:7] = [b[0] for b in problem.bounds.shape]
    x_ub[3:7] = [b[1] for b in problem.bounds.shape]
    u_lb = np.array([b[0] for b in problem.bounds.inputs])
    u_ub = np.array([b[1] for b in problem.bounds.inputs])
    return Ocp(model.ode, problem.horizon, x0, xf, x_lb, x_ub, u_lb, u_ub,
               np.asarray(problem.weights))


def _winner(attempts: list[Attempt]) -> int:
    """Index of the best attempt: solved and verified first, then solved, then lowest cost.

    Costs equal to 1e-9 (relative) are ties, won by the guess listed first.
    """
    def tier(a: Attempt) -> int:
        return 0 if a.success and a.verified else (1 if a.success else 2)

    top = min(tier(a) for a in attempts)
    group = [k for k, a in enumerate(attempts) if tier(a) == top]
    costs = [attempts[k].cost if np.isfinite(attempts[k].cost) else np.inf for k in group]
    best = min(costs)
    return next(k for k, c in zip(group, costs, strict=True)
                if c <= best + 1e-9 * abs(best) + 1e-12)


def solve(
    problem: OcpProblem,
    gaits: Mapping[str, GaitProblem] | None = None,
    progress: Callable[[str], None] | None = None,
    method=None,
) -> OcpSolution:
    """Solve ``problem`` from each of its initial guesses and keep the best verified optimum.

    Parameters
    ----------
    problem : OcpProblem
        What to solve.
    gaits : mapping of str to GaitProblem, optional
        The gaits that ``"gait:<name>"`` guesses and the baseline refer to.
    progress : callable, optional
        Receives short progress lines.
    method : transcription strategy, optional
        Defaults to the problem's: :class:`MultipleShooting` (N, M) or
        :class:`~rollerblader_ocp.ocp.collocation.DirectCollocation` (N, degree).

    Returns
    -------
    OcpSolution
        The winning attempt (solved and verified before merely solved, then lowest cost).

    Notes
    -----
    The problem has several local optima, so every listed guess is solved and the
    attempts are reported; ``OcpSolution.guess`` names the winner.
    """
    gaits = dict(gaits or {})
    report = progress or (lambda _line: None)
    model = control_model(problem.model, problem.params)
    ocp = build_ocp(problem, model)
    if method is None:
        method = (MultipleShooting(problem.intervals, problem.steps_per_interval)
                  if problem.transcription == "multiple_shooting"
                  else DirectCollocation(problem.intervals, problem.collocation_degree))
    start = time.perf_counter()
    nlp = method.build(ocp, dict(problem.ipopt), progress)
    build_time = time.perf_counter() - start
    t = method.grid(problem.horizon)
    attempts, results = [], []
    for name in problem.guesses:
        if name == "straight":
            X0, U0 = straight_guess(problem, model, t)
        else:
            X0, U0 = gait_guess(problem, model, t, gaits[name.removeprefix("gait:")])
        report(f"{problem.name}: solving from guess {name!r}")
        res = nlp.solve(X0, U0)
        finite = np.isfinite(res.X).all() and np.isfinite(res.U).all()
        ver = verify(problem, model, res.X, res.U) if finite else None
        attempt = Attempt(name, res.status, res.success, res.cost, res.iterations,
                          res.wall_time_s, bool(ver is not None and ver.verified))
        report(f"{problem.name}: guess {name!r}: {res.status}, cost {res.cost:.6g}, "
               f"{res.iterations} iterations, {res.wall_time_s:.2f} s")
        attempts.append(attempt)
        results.append((res, ver))
    best = _winner(attempts)
    res, ver = results[best]
    if ver is None:
        ver = verify(problem, model, np.nan_to_num(res.X), np.nan_to_num(res.U))
    q, qdot = model.to_full(res.X)
    baseline = None
    if problem.baseline is not None:
        gait = gaits[problem.baseline]
        baseline = {
            "gait": problem.baseline,
            "effort": gait_effort(gait, problem.weights, problem.horizon),
            "duration_s": problem.horizon,
            "note": "inputs that drive the gait's shape path exactly, over one cycle from "
                    "its start; the gait does not start or stop at rest",
        }
    return OcpSolution(
        name=problem.name, model=problem.model, t=res.t, X=res.X, q=q, qdot=qdot, U=res.U,
        cost=res.cost, status=res.status, success=res.success, iterations=res.iterations,
        wall_time_s=sum(a.wall_time_s for a in attempts), build_time_s=build_time,
        stats=res.stats, guess=attempts[best].guess, verification=ver,
        attempts=tuple(attempts), baseline=baseline, params=problem.params,
    )
