"""The public Python API: as short as the command line, and returning what the CLI writes.

Every function here is one call of the application layer (the same checks, the same result
objects, the same result directories as the CLI) or of the robot and model layers, so a
script and a shell session give the same numbers::

    import rollerblader_ocp as ro

    report = ro.solve("forward_gait", out="/tmp/forward_gait")       # a SolveReport
    print(report.ok, report.summary["cost"])
    snake = ro.robot_model("snakeboard")                             # a MechanicalModel
    sim = ro.simulate("snakeboard_drive", out="/tmp/drive").result   # a robot simulation
    verdicts = ro.controllability_report([(0.0, 0.3, -0.3)], robot="snakeboard", degree=4)

Notes
-----
The package top (:mod:`rollerblader_ocp`) re-exports these names lazily, so ``import
rollerblader_ocp`` stays cheap and the numerics load on first use.  (``robot_model`` and
``controllability_report`` are not called ``model`` and ``controllability``: those are the
sub-packages' names.)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from rollerblader_ocp.app import controllability as controllability_command
from rollerblader_ocp.app.controllability import ControllabilityReport
from rollerblader_ocp.app.simulate import SimulationReport, simulate_problem
from rollerblader_ocp.app.solve import SolveReport, solve_problem
from rollerblader_ocp.app.sweep import run_sweep
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.inputs import problem_file
from rollerblader_ocp.model.mechanics import MechanicalModel, model_of
from rollerblader_ocp.robot import registry
from rollerblader_ocp.robot.description import RobotDescription


def load_robot(name_or_file: str = registry.DEFAULT_ROBOT,
               parameters: Mapping[str, float] | None = None) -> RobotDescription:
    """A robot description by name (``robots/NAME.toml``) or by path, validated.

    Parameters
    ----------
    name_or_file : str
        ``"snakeboard"``, ``"rollerblader"`` (the default) or a path to a ``.toml`` file.
    parameters : mapping, optional
        Values for the description's ``[parameters]`` (``{"c_roll": 0.5}``); unknown names
        are refused.

    Raises
    ------
    ProblemFileError
        Unknown name, unreadable or invalid file, or an unknown parameter.
    """
    robot = registry.load_robot(name_or_file)
    return robot.with_parameters(dict(parameters)) if parameters else robot


def robot_model(robot: str | RobotDescription = registry.DEFAULT_ROBOT,
                parameters: Mapping[str, float] | None = None) -> MechanicalModel:
    """The constrained-Lagrangian model of a robot (by name, path or description).

    Its CasADi Functions (``ode``, ``dynamics``, ``contact_positions``, ``constraints``, ...)
    are those every command uses; ``rollerblader_ocp.model.ReducedModel(model)`` reduces it
    when its fiber has dimension 1.
    """
    if isinstance(robot, RobotDescription):
        description = robot.with_parameters(dict(parameters)) if parameters else robot
    else:
        description = load_robot(robot, parameters)
    return model_of(description)


def load_problem(name_or_file: str, overrides: Sequence[str] = (),
                 limits: Limits | None = None):
    """The validated problem of a file: an ``OcpProblem`` (``[ocp]``) or a simulation problem.

    Parameters
    ----------
    name_or_file : str
        A named problem (``problems/NAME.toml``) or a path.
    overrides : sequence of str
        ``KEY=VALUE`` items, as ``--set`` (``"ocp.intervals=40"``).
    limits : Limits, optional
        Size limits (as ``--limit``).
    """
    source = problem_file.resolve(name_or_file, limits, overrides=overrides)
    if problem_file.problem_kind(source) == "ocp":
        return problem_file.load_ocp_problem(source, limits)[0]
    return problem_file.load_simulation(source, limits)


def solve(problem: str, *, out: str | Path | None = None, force: bool = False,
          overrides: Sequence[str] = (), guesses: Sequence[str] = (),
          progress: Callable[[str], None] | None = None, animation: bool = True,
          periods: int | None = None, jobs: int | None = None, compile: str | None = None,
          limits: Limits | None = None) -> SolveReport:
    """``rollerblader-ocp solve``: solve, verify by re-simulation and write the result.

    ``out`` defaults to ``results/NAME``, ``compile`` is ``"auto"``, ``"always"`` or
    ``"never"`` (``--compile``); the other arguments are the CLI's flags.
    """
    return solve_problem(problem, out=None if out is None else Path(out), force=force,
                         progress=progress, animation=animation, limits=limits,
                         overrides=overrides, guesses=guesses, periods=periods, jobs=jobs,
                         compile_policy=compile)


def simulate(problem: str, *, out: str | Path | None = None, force: bool = False,
             duration: float | None = None, overrides: Sequence[str] = (),
             limits: Limits | None = None) -> SimulationReport:
    """``rollerblader-ocp simulate``: simulate a gait file and write the result directory."""
    return simulate_problem(problem, duration=duration,
                            out=None if out is None else Path(out), force=force,
                            limits=limits, overrides=overrides)


def controllability_report(shapes: Sequence[Sequence[float]], *, robot: str | None = None,
                           model: str = "full", degree: int = 5,
                           velocity: Sequence[float] | None = None,
                           out: str | Path | None = None, force: bool = False,
                           limits: Limits | None = None) -> ControllabilityReport:
    """``rollerblader-ocp controllability``: the verdicts at rest at each shape.

    ``robot`` names a description or a file (the paper's robot by default); ``model`` is
    ``"full"``, ``"reduced"`` or ``"kinematic"``; ``out`` also writes the Markdown report.
    """
    return controllability_command.controllability_report(
        shapes, model=model, degree=degree, velocity=velocity,
        out=None if out is None else Path(out), force=force, limits=limits, robot=robot)


def sweep(name_or_file: str, *, out: str | Path | None = None, scheduler: str | None = None,
          workers: int | None = None, serial: bool = False, resume: bool = False,
          force: bool = False, progress: Callable[[str], None] | None = None,
          compile: str | None = None, limits: Limits | None = None):
    """``rollerblader-ocp sweep``: every point of a sweep file solved (Dask or serial)."""
    return run_sweep(name_or_file, out=None if out is None else Path(out),
                     scheduler=scheduler, workers=workers, serial=serial, resume=resume,
                     force=force, progress=progress, limits=limits, compile_policy=compile)


__all__ = ["controllability_report", "load_problem", "load_robot", "robot_model", "simulate",
           "solve", "sweep"]
