"""Solve an :class:`OcpProblem`: transcribe, try each initial guess, verify, compare."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import replace

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import ComputationError, InputError
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.model.reduced import SINGULAR_TOL, ReducedModel
from rollerblader_ocp.motion.simulation import SimulationProblem
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.ocp.attempt import Attempt
from rollerblader_ocp.ocp.baseline import gait_effort, steady_cycle
from rollerblader_ocp.ocp.boundary import resolve_boundaries
from rollerblader_ocp.ocp.compiled import Evaluation
from rollerblader_ocp.ocp.constraint import KeepOut
from rollerblader_ocp.ocp.control_model import ControlModel, control_model
from rollerblader_ocp.ocp.guess import gait_guess, shape_guess, straight_guess, wave_guess
from rollerblader_ocp.ocp.method import map_threads
from rollerblader_ocp.ocp.pool import resolve_jobs, run_attempts
from rollerblader_ocp.ocp.problem import OcpProblem
from rollerblader_ocp.ocp.refinement import Refinement, Round, refine
from rollerblader_ocp.ocp.size import check_ocp
from rollerblader_ocp.ocp.solution import OcpSolution
from rollerblader_ocp.ocp.transcription import Ocp, PathConstraint
from rollerblader_ocp.ocp.verify import verify
from rollerblader_ocp.ocp.warm_start import WarmStart

BASELINE_NOTE = ("inputs that drive the gait's shape path exactly, over one cycle from its "
                 "start; the gait does not start or stop at rest")
PINNED_NOTE = ("the gait driven exactly needs unbounded forces under rolling resistance "
               "(its effort diverges near the singular instants), so the baseline is the "
               "problem's own NLP with the gait's shapes imposed at the nodes off the singular "
               "set: the cheapest steady cycle of this transcription through the gait's "
               "shapes, under the same friction")
STEADY_NOTE = ("inputs that drive the gait's shape path exactly over one period of its "
               "steady cycle, under the problem's rolling resistance (c_roll); effort by the "
               "full model's inverse dynamics, checked against eq. (17)")


def build_ocp(problem: OcpProblem, model: ControlModel) -> Ocp:
    """The continuous-time OCP of ``problem`` in the coordinates of ``model``.

    Raises
    ------
    InputError
        If a boundary state violates the constraints or (reduced model) lies on the
        singular set.
    """
    link = None
    if problem.periodic:  # the start pose is fixed; the rest is tied by periodicity
        x0 = np.zeros(model.nx)
        x0[model.layout.index("pose")] = problem.start.pose
        xf = np.zeros(model.nx)
        link = model.periodic_link(problem.end.displacement)
    else:
        x0 = model.encode(problem.start, "start")
        xf = model.encode(problem.end, "end")
    x_lb, x_ub = np.full(model.nx, -np.inf), np.full(model.nx, np.inf)
    shape = model.layout.index("shape")
    x_lb[shape] = [b[0] for b in problem.bounds.shape]
    x_ub[shape] = [b[1] for b in problem.bounds.shape]
    u_lb = np.array([b[0] for b in problem.bounds.inputs])
    u_ub = np.array([b[1] for b in problem.bounds.inputs])
    return Ocp(model.ode, problem.horizon, x0, xf, x_lb, x_ub, u_lb, u_ub,
               np.asarray(problem.weights), terms=problem.terms,
               path=tuple(_path_constraint(model, k) for k in problem.keep_out),
               horizon_bounds=problem.horizon_bounds, link=link)


def _path_constraint(model: ControlModel, disk: KeepOut) -> PathConstraint:
    """A keep-out disk as a constraint on the model state (through its configuration q)."""
    g_q, lb, ub = disk.node_function(model.full)
    x = ca.SX.sym("x", model.nx)
    g = ca.Function("keep_out_x", [x], [g_q(x[model.layout.index("q")])])
    return PathConstraint(g, lb, ub)


def _tier(a: Attempt) -> int:
    return 0 if a.result.success and a.verified else (1 if a.result.success else 2)


def _winner(attempts: list[Attempt]) -> Attempt:
    """The best attempt: solved and verified first, then solved, then lowest cost; when Ipopt
    converged from no guess, the one whose re-simulation ends nearest its target (the cost
    of an infeasible point says nothing: a ``straight`` guess stopped at once costs 0).

    Costs equal to 1e-9 (relative) are ties, won by the guess listed first.
    """
    top = min(_tier(a) for a in attempts)
    group = [a for a in attempts if _tier(a) == top]
    if top == 2:
        def miss(a: Attempt) -> float:
            v = a.verification
            return v.final_state_error if v is not None and np.isfinite(
                v.final_state_error) else np.inf
        return min(group, key=miss)
    costs = [a.result.cost if np.isfinite(a.result.cost) else np.inf for a in group]
    best = min(costs)
    return next(a for a, c in zip(group, costs, strict=True)
                if c <= best + 1e-9 * abs(best) + 1e-12)


def _guess(problem, model, t, name: str, gaits: Mapping[str, SimulationProblem],
           warm: Mapping[str, WarmStart]):
    if name == "straight":
        return straight_guess(problem, model, t)
    if name == "wave":
        return wave_guess(problem, model, t)
    if name.startswith("result:"):
        if name not in warm:
            raise InputError(f"{problem.name}: guess {name!r}: the result was not loaded")
        try:
            return warm[name].nodes(model, t)
        except InputError as exc:
            raise InputError(f"key 'guess.candidates': guess {name!r}: {exc}") from None
    kind, gait = name.split(":", 1)
    if gait not in gaits:
        raise InputError(f"{problem.name}: guess {name!r}: gait {gait!r} was not loaded")
    try:
        if kind == "shape":
            return shape_guess(problem, model, t, gaits[gait])
        return gait_guess(problem, model, t, gaits[gait])
    except ComputationError as exc:
        raise ComputationError(f"key 'guess.candidates': guess {name!r}: {exc}") from None


def _baseline(problem: OcpProblem, gaits: Mapping[str, SimulationProblem], model: ControlModel,
              method, progress, solved: bool = True) -> dict | None:
    if problem.baseline is None:
        return None
    if problem.baseline not in gaits:
        raise InputError(f"{problem.name}: baseline gait {problem.baseline!r} was not loaded")
    gait = gaits[problem.baseline]
    if problem.periodic:  # like for like: the gait's steady cycle under the same friction
        return _steady_baseline(problem, replace(gait, robot=problem.robot), model, method,
                                progress, solved)
    effort = gait_effort(gait, problem.weights, problem.horizon)
    return {"gait": problem.baseline, "effort": effort, "duration_s": problem.horizon,
            "note": BASELINE_NOTE}


def _steady_baseline(problem: OcpProblem, gait: SimulationProblem, model: ControlModel, method,
                     progress, solved: bool = True) -> dict:
    """The gait's steady cycle: driven exactly if that effort is bounded, else pinned.

    Notes
    -----
    The exactly driven cycle (:func:`steady_cycle`) is reported in any case.  When its
    effort diverges (a gait through the singular set under rolling resistance), the
    quoted baseline is the same NLP as the problem's with the gait's shapes imposed at
    nodes ``0..N-1``: the cheapest steady cycle of this transcription that passes through
    the gait's shapes, a feasible point of the problem, so the optimum can cost no more.
    """
    cycle = steady_cycle(gait, problem.horizon, problem.weights)
    out = {"gait": gait.name, "duration_s": problem.horizon, "steady_cycle": cycle.as_dict()}
    if cycle.bounded:
        return {**out, "effort": cycle.effort, "kind": "exact drive", "note": STEADY_NOTE}
    if not solved:  # the pinned NLP is as hard as the problem: not tried after a failure
        return {**out, "effort": None, "kind": "pinned at the nodes",
                "note": f"{PINNED_NOTE}; not computed, because the problem itself was not "
                        "solved"}
    pinned = _pinned(problem, gait, model, method, progress)
    effort = pinned["effort"] if pinned["verified"] else None  # no number that is not one
    note = PINNED_NOTE if effort is not None else (
        f"{PINNED_NOTE}; that NLP was not solved and verified ({pinned['status']}), so there "
        "is no baseline effort")
    return {**out, "effort": effort, "kind": "pinned at the nodes", "pinned": pinned,
            "note": note}


def _pinned(problem: OcpProblem, gait: SimulationProblem, model: ControlModel, method,
            progress) -> dict:
    """Minimum effort of the problem's NLP with the gait's shape fixed at nodes 0..N-1.

    Nodes where the gait is on the singular set are left free: pinning the shape there, with
    the body moving, asks for the unbounded forces of the exact drive (a force of order 1/h
    on the adjacent intervals; Ipopt then does not converge)."""
    ocp = build_ocp(problem, model)
    t = method.grid(problem.horizon)
    lb = np.tile(ocp.x_lb, (len(t), 1))
    ub = np.tile(ocp.x_ub, (len(t), 1))
    shape = model.layout.index("shape")
    r = np.clip(gait.gait.evaluate(t)[0], ocp.x_lb[shape], ocp.x_ub[shape])  # round-off
    measure = np.asarray(ReducedModel(model.full).singularity_measure.map(len(t))(r.T),
                         dtype=float).ravel()
    pinned = measure >= SINGULAR_TOL  # nodes on the singular set stay free (docs/ocp.md)
    pinned[-1] = False  # node N follows by periodicity
    for k in np.flatnonzero(pinned):
        lb[k, shape] = ub[k, shape] = r[k]
    nlp = method.build(replace(ocp, node_bounds=(lb, ub)), dict(problem.ipopt), progress,
                       counted=False)  # a few iterations: never worth a compilation
    X0, U0 = gait_guess(problem, model, t, gait)
    res = nlp.solve(X0, U0)
    ver = verify(problem, model, res.X, res.U, t=res.t)
    return {"effort": res.cost if res.success else None, "status": res.status,
            "iterations": res.iterations, "verified": ver.verified,
            "pinned_nodes": int(pinned.sum()), "free_singular_nodes":
            [int(k) for k in np.flatnonzero(~pinned[:-1])],
            "periodic": ver.periodic, "final_state_error": ver.final_state_error}


def _attempt(problem: OcpProblem, model: ControlModel, nlp, start, warm, report,
             tagged: bool) -> Attempt:
    """Solve ``nlp`` from one guess ``(name, X0, U0)`` and re-simulate what it returns.

    ``tagged`` (concurrent attempts) ends each iteration line with the guess's name."""
    name, X0, U0 = start
    if tagged and nlp.monitor.report is not None:
        plain = nlp.monitor.report
        nlp.monitor.report = lambda line: plain(f"{line}  [{name}]")
    report(f"{problem.name}: solving from guess {name!r}")
    point = (warm or {}).get(name)
    point = point.primal_dual(len(nlp.lbw), nlp.ng) if point is not None else None
    res = nlp.solve(X0, U0, warm=point)
    finite = np.isfinite(res.X).all() and np.isfinite(res.U).all()
    ver = verify(problem, model, res.X, res.U, t=res.t) if finite else None
    report(f"{problem.name}: guess {name!r}: {res.status}, cost {res.cost:.6g}, "
           f"{res.iterations} iterations, {res.wall_time_s:.2f} s")
    return Attempt(name, res, ver)


def _detached(a: Attempt) -> Attempt:
    """``a`` with the fine re-simulation as plain arrays (CasADi objects do not pickle)."""
    fine = a.verification.fine if a.verification is not None else None
    if fine is None:
        return a
    arrays = (fine.t, fine.q, fine.qdot, fine.u)
    return replace(a, verification=replace(a.verification, fine=arrays))


def _attached(a: Attempt, model: ControlModel) -> Attempt:
    """The inverse of :func:`_detached`: the fine re-simulation as a Trajectory again."""
    fine = a.verification.fine if a.verification is not None else None
    if not isinstance(fine, tuple):
        return a
    return replace(a, verification=replace(a.verification,
                                           fine=Trajectory(*fine, model.full)))


def solve(
    problem: OcpProblem,
    gaits: Mapping[str, SimulationProblem] | None = None,
    progress: Callable[[str], None] | None = None,
    method=None,
    warm: Mapping[str, WarmStart] | None = None,
    jobs: int | None = None,
    evaluation: Evaluation | None = None,
    limits: Limits | None = None,
) -> OcpSolution:
    """Solve ``problem`` from each of its initial guesses and keep the best verified optimum.

    Parameters
    ----------
    problem : OcpProblem
        What to solve.
    gaits : mapping of str to SimulationProblem, optional
        The gaits that ``"gait:<name>"`` guesses and the baseline refer to.
    progress : callable, optional
        Receives short progress lines.
    method : transcription strategy, optional
        Defaults to the problem's method spec (``problem.method.build``).
    warm : mapping of str to WarmStart, optional
        The saved results that ``"result:<dir>"`` guesses refer to; a saved primal-dual
        point of the same NLP restarts Ipopt there.
    jobs : int, optional
        Candidate guesses solved at once, each in a forked process
        (:mod:`rollerblader_ocp.ocp.pool`); 1 solves them one after another here.  The
        default is the free cores over the interval map's threads
        (:func:`~rollerblader_ocp.ocp.pool.resolve_jobs`).  With more than one, the interval
        map gets ``map_threads() // jobs`` threads (at least 1), so that the processes
        share the cores instead of oversubscribing them.
    evaluation : Evaluation, optional
        Virtual machine or compiled library for the default method (default: the policy
        of ``$ROLLERBLADER_COMPILE``, else ``auto``; :mod:`rollerblader_ocp.ocp.compiled`).
    limits : Limits, optional
        Size limits that a refined grid must keep (default :class:`Limits`()).

    Returns
    -------
    OcpSolution
        The winning attempt (solved and verified before merely solved, then lowest cost).

    Raises
    ------
    InputError
        If the problem cannot be posed (boundary states, singular set, missing gait).
    Interrupted
        On SIGINT or SIGTERM (inside :func:`rollerblader_ocp.core.interrupts.trapped`).

    Notes
    -----
    The problem has several local optima, so every listed guess is solved and the
    attempts are reported; ``OcpSolution.guess`` names the winner.  Each attempt is the
    same computation in a child process as in this one, so ``jobs`` does not change the
    winner or any of its numbers.

    A winner that Ipopt solved but whose re-simulation misses is solved again on finer
    grids, up to ``problem.method.refinements`` rounds (:mod:`.refinement`), when the
    method is the problem's own (``method`` not given); the solution records every round
    and the grid kept.
    """
    gaits = dict(gaits or {})
    report = progress or (lambda _line: None)
    problem = resolve_boundaries(problem)
    model = control_model(problem.model, problem.robot)
    ocp = build_ocp(problem, model)
    jobs = resolve_jobs(jobs, len(problem.guesses), map_threads())
    threads = max(1, map_threads() // jobs)
    own_method = method is None
    if own_method:
        method = problem.method.build(threads=threads, evaluation=evaluation)
    start = time.perf_counter()
    nlp = method.build(ocp, dict(problem.ipopt), progress)
    build_time = time.perf_counter() - start
    t = method.grid(problem.horizon)
    starts = []
    for name in problem.guesses:  # every guess first: a bad one is refused before any solve
        X0, U0 = _guess(problem, model, t, name, gaits, warm or {})
        model.check_guess(X0, t, name)
        starts.append((name, X0, U0))
    def attempt(i: int) -> Attempt:  # without the model's Functions: it may be pickled
        return _detached(_attempt(problem, model, nlp, starts[i], warm, report, jobs > 1))

    attempts = [_attached(a, model) for a in
                run_attempts([name for name, _, _ in starts], attempt, jobs)]
    best = _winner(attempts)
    evaluated = nlp.evaluated
    if own_method:  # refinement rebuilds the problem's own method on finer grids
        evaluations = [evaluated]
        solver = _refined_solver(model, threads, evaluation, progress, evaluations)
        limits = limits or Limits()
        problem, best, refinement = refine(
            problem, best, solver, lambda p: check_ocp(p, limits, problem.name), report)
        method = problem.method.build(threads=threads, evaluation=evaluation)
        kept = [r.method for r in refinement.rounds if r.attempt is not None]
        evaluated = evaluations[kept.index(refinement.final)]
    else:
        refinement = Refinement((Round(problem.method, "as posed", best),), 0, problem.method)
    res = best.result
    ver = best.verification
    if ver is None:
        ver = verify(problem, model, np.nan_to_num(res.X), np.nan_to_num(res.U), t=res.t)
    q, qdot = model.to_full(res.X)
    trajectory = Trajectory(res.t, q, qdot, res.U, model.full)
    return OcpSolution(
        name=problem.name, model=problem.model, trajectory=trajectory, X=res.X, winner=best,
        verification=ver, attempts=tuple(attempts), build_time_s=build_time,
        baseline=_baseline(problem, gaits, model, method, progress, best.result.success),
        obstacles=tuple((disk.center, disk.radius) for disk in problem.keep_out),
        evaluation=evaluated, jobs=jobs, refinement=refinement,
    )


def _refined_solver(model: ControlModel, threads: int, evaluation: Evaluation | None,
                    progress, evaluations: list[str]):
    """Solve a problem on a finer grid from the previous attempt (:func:`.refinement.refine`):
    from its whole primal-dual point when the NLP keeps its size, else from ``nodes``.
    Each NLP's evaluation (virtual machine or library) is appended to ``evaluations``."""
    def solver(problem: OcpProblem, previous: Attempt, nodes) -> Attempt:
        strategy = problem.method.build(threads=threads, evaluation=evaluation)
        nlp = strategy.build(build_ocp(problem, model), dict(problem.ipopt), progress)
        evaluations.append(nlp.evaluated)
        r = previous.result
        X0, U0 = (r.X, r.U) if nodes is None else nodes
        res = nlp.solve(X0, U0, warm=r if nodes is None else None)
        finite = np.isfinite(res.X).all() and np.isfinite(res.U).all()
        ver = verify(problem, model, res.X, res.U, t=res.t) if finite else None
        return Attempt(previous.guess, res, ver)

    return solver

