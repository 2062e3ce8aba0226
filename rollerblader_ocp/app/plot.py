"""The ``plot`` command: every figure of a result directory drawn again from its files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rollerblader_ocp.app import console
from rollerblader_ocp.app.solve import periodic_motion_of
from rollerblader_ocp.app.sweep import plot_sweep
from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import InputError, ProblemFileError
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.files.locations import named_problems
from rollerblader_ocp.inputs import problem_file
from rollerblader_ocp.ocp.control_model import control_model
from rollerblader_ocp.ocp.solution import MotionRecord
from rollerblader_ocp.results import directory as results


def plot_result(result_dir: Path, animation: bool = True,
                limits: Limits | None = None) -> tuple[str, list[Path]]:
    """Redraw the figures of a saved solve (or sweep) in place; returns its name and files.

    A periodic solve's ``periodic.png`` (and, after ``--periods K``, ``periods.png``) are
    drawn again too: from the recorded start and controls re-simulated through the recorded
    problem (the same file and overrides, checked by their SHA-256), as ``solve`` drew them.

    Raises
    ------
    InputError
        If the directory is not a complete, consistent result of this tool, or a periodic
        result's problem file changed since the solve.
    """
    from rollerblader_ocp.figures.solution import write_solution_figures

    if results.is_sweep_directory(Path(result_dir)):
        return plot_sweep(Path(result_dir))
    if (Path(result_dir) / "plan.json").is_file():  # a plan: its plan.png, its two results
        from rollerblader_ocp.app.plan import plan_figures

        with interrupts.trapped():
            paths = plan_figures(Path(result_dir))
            for sub in ("composed", "refined"):
                if (Path(result_dir) / sub / "solution.json").is_file():
                    paths += plot_result(Path(result_dir) / sub, animation, limits)[1]
            return Path(result_dir).name, paths
    with interrupts.trapped():
        record = results.read_solution(result_dir)
        summary = results.read_summary(Path(result_dir))
        with console.captured():
            paths = write_solution_figures(record, Path(result_dir), animation=animation)
            paths += _periodic_figures(record, summary, Path(result_dir), limits or Limits())
        return record.name, paths


def _periodic_figures(record: MotionRecord, summary: dict, result_dir: Path,
                      limits: Limits) -> list[Path]:
    """``periodic.png`` and ``periods.png`` again, if the solve drew them."""
    from rollerblader_ocp.figures.periodic import write_periodic_figures

    figures = summary.get("figures", [])
    if "periodic.png" not in figures:
        return []
    recorded = summary.get("periods")
    periods = recorded.get("count") if isinstance(recorded, dict) else None
    if isinstance(periods, bool) or not isinstance(periods, int) or periods < 1:
        raise InputError(f"{result_dir}: key 'periods.count': expected the number of periods "
                         f"periodic.png shows, got {periods!r}")
    problem, gaits = _recorded_problem(summary, result_dir, limits)
    model = control_model(problem.model, problem.robot)
    traj = record.trajectory
    z0 = model.encode_loose(np.asarray(traj.q[0]), np.asarray(traj.qdot[0]))
    motion = periodic_motion_of(problem, gaits, z0, np.asarray(traj.u), record.baseline,
                                periods)
    if motion is None:
        return []
    return write_periodic_figures(motion, record.name, record.ok, result_dir,
                                  strip="periods.png" in figures)


def _recorded_problem(summary: dict, result_dir: Path, limits: Limits):
    """The problem the result was solved from: its file with its overrides, unchanged."""
    recorded = summary.get("problem_file")
    if not isinstance(recorded, str) or not recorded:
        raise InputError(f"{result_dir}: key 'problem_file': expected the problem's path")
    where = recorded if Path(recorded).exists() else \
        str(named_problems().get(Path(recorded).stem, recorded))
    try:
        source = problem_file.reopen(where, summary.get("overrides", {}), limits)
    except ProblemFileError as exc:
        raise InputError(f"{result_dir}: periodic.png is drawn through its problem: {exc}"
                         ) from None
    if source.sha256 != summary.get("problem_sha256"):
        raise InputError(f"{result_dir}: periodic.png is drawn through its problem "
                         f"{where}, which has changed since the solve (SHA-256 differs); "
                         "solve it again to draw it")
    return problem_file.load_ocp_problem(source, limits)


__all__ = ["plot_result"]
