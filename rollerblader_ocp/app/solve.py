"""The ``solve`` command: an optimal-control problem solved, verified and written."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from rollerblader_ocp.app import console
from rollerblader_ocp.app.run import output_dir, provenance
from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import ComputationError, InputError
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.inputs import problem_file
from rollerblader_ocp.ocp.refinement import grid_text
from rollerblader_ocp.ocp.size import check_ocp
from rollerblader_ocp.ocp.solution import OcpSolution
from rollerblader_ocp.ocp.verify import INPUT_TOL, KEEP_OUT_TOL
from rollerblader_ocp.results import directory as results


@dataclass(frozen=True)
class SolveReport:
    """What :func:`solve_problem` produced.

    Attributes
    ----------
    solution : OcpSolution
        The winning attempt, its verification and every attempt.
    summary : dict
        The contents of ``solution.json`` (also printed by ``--json``).
    result_dir : Path
        Where the result was written.
    """

    solution: OcpSolution
    summary: dict
    result_dir: Path

    @property
    def ok(self) -> bool:
        """Solved and verified."""
        return self.solution.ok

    @property
    def reason(self) -> str:
        """``"solved and verified"`` or why not."""
        return self.summary["reason"]


def solution_figures(solution: OcpSolution, animation: bool, motion=None,
                      strip: bool = False) -> Callable[[Path], list[Path]]:
    def write(directory: Path) -> list[Path]:
        from rollerblader_ocp.figures.solution import write_solution_figures

        paths = write_solution_figures(solution.record(), directory, animation=animation)
        if motion is not None:
            from rollerblader_ocp.figures.periodic import write_periodic_figures

            paths += write_periodic_figures(motion, solution.name, solution.ok, directory,
                                            strip=strip)
        return paths

    return write


def stiffness_hint(problem) -> str:
    """Why a solve with strong rolling resistance may fail: the fixed RK4 step is unstable.

    Notes
    -----
    A glide with parallel skates decays at ``n_contacts c_roll / m_total`` (``2 c_roll /
    (M + 2 m)`` for the paper's robot, docs/model.md); explicit
    RK4 is stable only while the step times that rate stays below about 2.8, and the
    skates' own motion decays faster still.
    """
    robot = problem.robot
    mass = sum(robot.value(part.mass) for part in
               (robot.body, *(lk.inertial for lk in robot.links), *robot.contacts))
    rate = len(robot.contacts) * robot.c_roll / max(mass, 1e-300)
    h = problem.horizon / (problem.intervals * problem.steps_per_interval)
    if problem.transcription != "multiple_shooting" or rate * h < 0.5:
        return ""
    return (f"; with c_roll = {robot.c_roll:g} N s/m the dynamics are stiff (a glide decays at "
            f"{rate:.3g} 1/s, and h = {h:.3g} s RK4 steps need h x rate well below 2.8): raise "
            "ocp.steps_per_interval or use ocp.transcription = \"collocation\"")


def failure_reason(solution: OcpSolution, problem=None) -> str:
    """Why a solution is not ok: Ipopt did not converge, or the re-simulation misses.

    With the ``problem``, a failure under strong rolling resistance says why it may happen
    (:func:`stiffness_hint`).
    """
    if not solution.success:
        hint = stiffness_hint(problem) if problem is not None else ""
        return f"Ipopt did not converge ({solution.status}){hint}"
    v = solution.verification
    if v.min_keep_out_clearance is not None and v.min_keep_out_clearance < -KEEP_OUT_TOL:
        return (f"the re-simulation enters a keep-out disk by {-v.min_keep_out_clearance:.3g} m "
                "between the nodes")
    if v.max_input_violation > INPUT_TOL:
        return f"the inputs leave their bounds by {v.max_input_violation:.3g} (relative)"
    rounds = len(solution.refinement.rounds) - 1 if solution.refinement is not None else 0
    refined = (f" after {rounds} refinement round(s), on {grid_text(solution.refinement.final)}"
               if rounds else "")
    return (f"re-simulation misses the target (final pose error {v.final_pose_error:.3g}, "
            f"state error {v.final_state_error:.3g}){refined}")



def solve_problem(
    problem: str, *, out: Path | None = None, force: bool = False,
    progress: Callable[[str], None] | None = None, animation: bool = True,
    limits: Limits | None = None, overrides: Sequence[str] = (), guesses: Sequence[str] = (),
    periods: int | None = None, jobs: int | None = None, compile_policy: str | None = None,
) -> SolveReport:
    """Solve an optimal-control file, verify the optimum and write its result directory.

    Parameters
    ----------
    problem : str
        A problem name or a path to a ``.toml`` OCP file.
    out : Path, optional
        Result directory (default ``results/<name>``).
    force : bool
        Replace ``out`` even if it is not a result of this tool.
    progress : callable, optional
        Receives progress lines.
    animation : bool
        Also write ``motion.gif``.
    limits : Limits, optional
        Size limits checked before anything is built (default :class:`Limits`()).
    overrides : sequence of str
        ``KEY=VALUE`` items applied to the file's tables before they are checked (the
        CLI's ``--set``; see :func:`problem_file.apply_overrides`).
    guesses : sequence of str
        Initial-guess specs appended to ``guess.candidates`` after ``overrides`` (the
        CLI's ``--guess``; checked by the OCP spec like the file's own).
    periods : int, optional
        For a periodic problem, also write a K-period re-simulation (``periods.csv`` and
        the film strip ``periods.png``); the comparison figure ``periodic.png`` shows
        ``periods`` periods (default :data:`COMPARISON_PERIODS`).  Refused for a problem
        that is not periodic.
    jobs : int, optional
        Candidate guesses solved at once (the CLI's ``--jobs``; default: the free cores
        over the interval map's threads, see :func:`.ocp.pool.resolve_jobs`).
    compile_policy : str, optional
        ``"auto"``, ``"always"`` or ``"never"`` (the CLI's ``--compile``; default
        ``$ROLLERBLADER_COMPILE``, else ``auto``): evaluate the NLP from a compiled, cached
        library (:mod:`.ocp.compiled`).

    Returns
    -------
    SolveReport
        Also for a failed or unverified solve, whose result is written and marked
        ``FAILED``; check :attr:`SolveReport.ok`.

    Raises
    ------
    InputError
        Bad problem, bad override, a size beyond the limits, a problem the model cannot
        pose, an unusable output location.
    """
    limits = limits or Limits()
    with interrupts.trapped():
        source = problem_file.resolve(problem, limits, overrides=overrides, guesses=guesses)
        with problem_file.attributed(source):
            if problem_file.problem_kind(source) != "ocp":
                raise InputError(f"{source.path} is a simulation problem; use 'simulate'")
            ocp_problem, gaits = problem_file.load_ocp_problem(source, limits)
            check_ocp(ocp_problem, limits, source.path)
            periods = _check_periods(ocp_problem, periods, limits)
        target = output_dir(out, ocp_problem.name, force, "solution.json")
        evaluator, jobs = evaluation(compile_policy, jobs)
        from rollerblader_ocp.ocp.solve import solve

        warm = _warm_starts(ocp_problem.guesses, source.path.parent)
        with problem_file.attributed(source):
            solution, messages = _solved(solve, ocp_problem, gaits, progress, source.path, warm,
                                         jobs=jobs, evaluation=evaluator, limits=limits)
        if solution.refinement is not None:  # the grid of the optimum kept
            ocp_problem = replace(ocp_problem, method=solution.refinement.final)
        with console.captured():  # a failed optimum's re-simulation makes CasADi talk
            motion = (_periodic(ocp_problem, gaits, solution, periods, limits)
                      if ocp_problem.periodic else None)
        summary = write_solved(solution, ocp_problem, source, target, messages, animation,
                               motion, periods)
        return SolveReport(solution, summary, target)


def write_solved(solution: OcpSolution, problem, source: problem_file.ProblemSource,
                 target: Path, messages=(), animation: bool = True, motion=None,
                 periods: int | None = None) -> dict:
    """Write a solution's result directory (``solution.json``, the CSVs, the figures, and
    ``FAILED`` unless it is solved and verified); returns the summary written.

    ``source`` is the problem file the solution was posed by (its provenance); ``motion``
    and ``periods`` the several-period re-simulation of a periodic problem."""
    summary = _solve_summary(solution, problem, source, target, messages, motion)
    with console.captured():
        r = solution.winner.result
        results.write_solution(target, solution.trajectory, summary,
                               solution_figures(solution, animation, motion,
                                                 periods is not None),
                               None if solution.ok else summary["reason"],
                               fine=solution.fine,
                               point={"w": r.w, "lam_x": r.lam_x, "lam_g": r.lam_g},
                               periods=motion.optimum if periods and motion else None)
    return summary


def _solve_summary(solution: OcpSolution, problem, source: problem_file.ProblemSource, target: Path,
                   messages, motion) -> dict:
    """``solution.json``: the solution, provenance, versions, reason and, for a periodic
    problem, the several-period re-simulation's poses and efforts."""
    summary = {
        **solution.summary(),
        "problem_file": problem_file.display_path(source.path),
        **provenance(source),
        "versions": results.software_versions(),
        "result_dir": str(target),
        "reason": "solved and verified" if solution.ok else failure_reason(solution, problem),
        "tolerances": problem.tolerances.as_dict(),
        "solver_messages": list(messages),
    }
    if motion is not None:
        summary["periods"] = motion.summary()
    return summary


COMPARISON_PERIODS = 3
"""Periods that ``periodic.png`` shows when ``--periods`` is not given."""


def _check_periods(problem, periods: int | None, limits: Limits) -> int | None:
    """``periods`` checked: a periodic problem, 1..MAX_PERIODS, within ``integration_steps``."""
    if periods is None:
        return None
    if not problem.periodic:
        raise InputError(f"--periods needs a periodic problem ([start] kind = \"periodic\"); "
                         f"{problem.name!r} is not one")
    from rollerblader_ocp.ocp.periods import check_periods

    check_periods(periods)
    if periods > _periods_allowed(problem, limits):
        raise InputError(f"--periods {periods}: the re-simulation takes "
                         f"{_period_steps(problem) * periods} steps, beyond the limit of "
                         f"{limits.integration_steps} (raise it with --limit "
                         "integration_steps=N)")
    return periods


def _period_steps(problem) -> int:
    """Steps of one re-simulated period: the optimum's fine grid and the baseline gait's."""
    from rollerblader_ocp.ocp.periods import GAIT_STEPS_PER_SECOND
    from rollerblader_ocp.ocp.verify import REFINE

    gait = math.ceil(problem.horizon * GAIT_STEPS_PER_SECOND) if problem.baseline else 0
    return max(problem.intervals * REFINE, gait)


def _periods_allowed(problem, limits: Limits) -> int:
    return limits.integration_steps // max(1, _period_steps(problem))


def _periodic(problem, gaits: dict, solution: OcpSolution, periods: int | None,
              limits: Limits):
    """K periods of the optimum and of the baseline's steady cycle (None if not finite, or if
    not even one period fits the ``integration_steps`` limit)."""
    periods = periods or min(COMPARISON_PERIODS, _periods_allowed(problem, limits))
    if periods < 1 or not (np.isfinite(solution.X).all() and np.isfinite(solution.U).all()):
        return None
    return periodic_motion_of(problem, gaits, solution.X[0], solution.U, solution.baseline,
                              periods)


def periodic_motion_of(problem, gaits: dict, z0: np.ndarray, U: np.ndarray,
                       baseline: dict | None, periods: int):
    """K periods of a periodic problem's optimum (from its start state ``z0`` and controls
    ``U``) beside the baseline's steady cycle: what ``periodic.png`` and ``periods.png``
    show, for ``solve`` and for ``plot``; None for an unusable optimum (its figures say so).
    """
    from rollerblader_ocp.ocp.control_model import control_model
    from rollerblader_ocp.ocp.periods import periodic_motion

    gait = gaits.get(problem.baseline) if problem.baseline else None
    gait = replace(gait, robot=problem.robot) if gait is not None else None
    model = control_model(problem.model, problem.robot)
    try:
        return periodic_motion(model, z0, U, problem.horizon, periods, problem.weights, gait,
                               problem.start.pose, baseline)
    except ComputationError:
        return None


def _warm_starts(guesses: Sequence[str], base: Path) -> dict:
    """The saved results of the ``result:<dir>`` guesses (read and validated now): a relative
    ``<dir>`` beside the problem file (``base``) when one is there, else from the working
    directory."""
    from rollerblader_ocp.ocp.warm_start import WarmStart

    warm = {}
    for spec in guesses:
        if spec.startswith("result:"):
            where = Path(spec.removeprefix("result:"))
            if not where.is_absolute() and (base / where).is_dir():
                where = base / where
            try:
                warm[spec] = WarmStart(results.read_solution(where, warm_start=True),
                                       results.read_warm_start(where))
            except InputError as exc:
                raise InputError(f"guess {spec!r}: {exc}") from None
    return warm


def evaluation(policy: str | None, jobs: int | None):
    """The checked ``(Evaluation, jobs)`` of ``--compile`` and ``--jobs``."""
    from rollerblader_ocp.ocp.compiled import evaluation_for
    from rollerblader_ocp.ocp.pool import check_jobs

    if jobs is not None:
        try:
            check_jobs(jobs)
        except InputError as exc:
            raise InputError(f"--{exc}") from None
    return evaluation_for(policy), jobs


def _solved(
    solve: Callable[..., OcpSolution], ocp_problem, gaits: dict,
    progress: Callable[[str], None] | None, path: Path, warm: dict, **options,
) -> tuple[OcpSolution, console.Messages]:
    """``solve(...)`` with the solver's output captured; errors name ``path``."""
    try:
        with console.captured() as messages:
            solution = solve(ocp_problem, gaits, progress=progress, warm=warm, **options)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    except ComputationError as exc:
        raise ComputationError(f"{path}: {exc}") from None
    return solution, messages


__all__ = [
    "COMPARISON_PERIODS", "SolveReport", "evaluation", "failure_reason", "periodic_motion_of",
    "solution_figures", "solve_problem", "stiffness_hint", "write_solved",
]
