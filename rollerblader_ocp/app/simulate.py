"""The ``simulate`` command: a gait problem simulated and written as a result directory."""

from __future__ import annotations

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
from rollerblader_ocp.motion.duration import check_simulation
from rollerblader_ocp.motion.gait import closed_form_pose
from rollerblader_ocp.motion.simulation import SimulationResult, simulate
from rollerblader_ocp.results import directory as results

STEPS_PER_SECOND = 1000
"""Gauss-Legendre steps per simulated second of :func:`simulate_problem` on the reduced
route, output samples per second on the others."""


@dataclass(frozen=True)
class SimulationReport:
    """What :func:`simulate_problem` produced: the simulation, its summary, where it went."""

    result: SimulationResult
    summary: dict
    result_dir: Path


def simulation_summary(result: SimulationResult, source: problem_file.ProblemSource) -> dict:
    """JSON-ready summary of a simulation, with the closed-form check when one exists (a
    symmetric or antisymmetric gait of eq. 23 from rest, Section V)."""
    prob = result.problem
    traj = result.trajectory
    summary = {
        "name": prob.name, "kind": "simulation", **traj.model.identity(),
        "problem_file": problem_file.display_path(source.path),
        **provenance(source), **result.final(), "route": prob.route,
        "gait_symmetry": prob.gait.symmetry(),
        "xi_initial": [float(v) for v in result.xi[0]],
        "max_constraint_residual": float(np.max(traj.constraint_residual())),
        "kinetic_energy": [float(traj.kinetic_energy()[0]), float(traj.kinetic_energy()[-1])],
        "steps": traj.n - 1, "parameters": dict(prob.robot.parameters),
        **({"tolerance": prob.tolerance} if prob.route != "reduced" else {}),
        "casadi_version": results.software_versions()["casadi"],
    }
    if result.p is not None:
        summary["max_abs_p"] = float(np.max(np.abs(result.p)))
    summary["singular_crossings"] = [
        {"t": t, "shape": dict(zip(prob.robot.coordinates, r, strict=True))}
        for t, r in result.crossings]
    if prob.gait.symmetry() is not None and prob.p0 == 0.0:
        b = float(np.hypot(*prob.robot.pair(prob.robot.links[0].joint.anchor)))  # joint offset
        ref = closed_form_pose(prob.gait, prob.duration, b, prob.g0)
        summary["closed_form"] = {"x": ref[0], "y": ref[1], "theta": ref[2]}
        summary["closed_form_error"] = float(np.max(np.abs(np.asarray(ref) - result.g[-1])))
    return summary


def simulate_problem(
    problem: str, *, duration: float | None = None, out: Path | None = None,
    force: bool = False, steps_per_second: int | None = None,
    limits: Limits | None = None, overrides: Sequence[str] = (),
) -> SimulationReport:
    """Simulate a gait file (shape driven by eq. 23) and write its result directory.

    Parameters
    ----------
    problem : str
        A problem name or a path to a ``.toml`` simulation file.
    duration : float, optional
        Overrides ``[simulation] duration`` [s] (also one given in ``overrides``).
    out : Path, optional
        Result directory (default ``results/<name>``).
    force : bool
        Replace ``out`` even if it is not a result of this tool.
    steps_per_second : int, optional
        Fixed integration steps per second (default the file's ``[simulation]
        steps_per_second``, 1000).
    limits : Limits, optional
        Size limits checked before anything is built (default :class:`Limits`()).
    overrides : sequence of str
        ``KEY=VALUE`` items applied to the file's tables before they are checked (the
        CLI's ``--set``; see :func:`problem_file.apply_overrides`).

    Raises
    ------
    InputError
        Bad problem, bad override, a size beyond the limits, an unusable output location.
    SimulationError
        The integration failed (the path meets the singular set with ``p != 0``).
    """
    limits = limits or Limits()
    with interrupts.trapped():
        source = problem_file.resolve(problem, limits, overrides=overrides)
        with problem_file.attributed(source):
            if problem_file.problem_kind(source) != "simulation":
                raise InputError(f"{source.path} is an optimal-control problem; use 'solve'")
            gait_problem = problem_file.load_simulation(source, limits)
        if duration is not None:
            gait_problem = _with_duration(gait_problem, duration)
        if steps_per_second is None:
            steps_per_second = gait_problem.steps_per_second  # [simulation] steps_per_second
        elif isinstance(steps_per_second, bool) or not isinstance(steps_per_second, int) \
                or steps_per_second < 1:
            raise InputError(f"--steps-per-second: expected an integer >= 1, "
                             f"got {steps_per_second!r}")
        try:
            with problem_file.attributed(source):
                check_simulation(gait_problem, steps_per_second, limits, source.path)
        except InputError as exc:
            raise _flagged(exc, duration, steps_per_second) from None
        target = output_dir(out, gait_problem.name, force, "simulation.json")
        try:
            with console.captured() as messages, problem_file.attributed(source):
                result = simulate(gait_problem, steps_per_second=steps_per_second)
        except ComputationError as exc:
            raise ComputationError(f"{source.path}: {exc}") from None
        summary = simulation_summary(result, source)
        summary["result_dir"] = str(target)
        summary["solver_messages"] = list(messages)
        with console.captured():
            results.write_simulation(target, result, summary, simulation_figures(result))
        return SimulationReport(result, summary, target)


def _flagged(exc: InputError, duration: float | None, steps_per_second: int) -> InputError:
    """A refusal of the simulation's length that names the flags it came from: ``--duration``
    overrides the key the message names, and ``--steps-per-second`` sets its step count."""
    message = str(exc)
    key = "key 'simulation.duration'"
    if duration is not None and key in message:
        message = message.replace(key, f"--duration {duration:g} (overriding {key})", 1)
    if steps_per_second != STEPS_PER_SECOND and "steps/s" in message:
        message += f" (--steps-per-second {steps_per_second})"
    return InputError(message)


def _with_duration(problem, duration: float):
    try:
        return replace(problem, duration=duration)
    except (InputError, ValueError) as exc:
        raise InputError(f"--duration: expected a finite number > 0, got {duration!r} "
                         f"({exc})") from None


def simulation_figures(result: SimulationResult) -> Callable[[Path], list[Path]]:
    def write(directory: Path) -> list[Path]:
        from rollerblader_ocp.figures.simulation import write_simulation_figures

        return write_simulation_figures(result, directory)

    return write


__all__ = [
    "STEPS_PER_SECOND", "SimulationReport", "simulate_problem", "simulation_figures",
    "simulation_summary"
]
