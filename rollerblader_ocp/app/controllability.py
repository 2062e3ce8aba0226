"""The ``controllability`` command: Lie-bracket certificates at the shapes asked for."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from rollerblader_ocp.app import console
from rollerblader_ocp.app.run import check_shape, flag_robot
from rollerblader_ocp.controllability.hall import check_brackets
from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import InputError, RollerbladerError, shown
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.ocp.size import control_sizes
from rollerblader_ocp.results import directory as results
from rollerblader_ocp.robot import registry
from rollerblader_ocp.robot.description import naming_robot


@dataclass(frozen=True)
class ControllabilityReport:
    """The controllability reports (one per shape) and their Markdown rendering."""

    reports: list[dict]
    markdown: str
    out: Path | None


MAX_SHAPES = 10
"""Most ``--shape`` of one controllability report (each is a full bracket computation)."""


def controllability_report(
    shapes: Sequence[Sequence[float]] | None, model: str = "full", degree: int = 5,
    velocity: Sequence[float] | None = None, out: Path | None = None, force: bool = False,
    limits: Limits | None = None, robot: str | None = None,
) -> ControllabilityReport:
    """Controllability at rest at each shape (LARC, Sussmann's condition with its certificate,
    necessary conditions); Markdown written to ``out``.

    ``robot`` names a description (``robots/``) or a file, the paper's robot by default; every
    robot is posed the same way (:func:`~rollerblader_ocp.controllability.robot.robot_report`).
    ``shapes`` None is the shape nearest 0 within the joint bounds (the paper's start
    ``(0, 0.1, 0, 0.1)`` for its robot).

    Every shape is validated before any bracket is computed, so a refusal comes before the
    work.  A shape whose check then fails unexpectedly is reported as ``not checked`` and the
    report of every shape is still written before the error is raised again; a verdict the
    tolerances cannot decide is ``undecided at degree K`` (a report like any other).

    Raises
    ------
    InputError
        Bad model, degree beyond the bracket limit, a shape the robot cannot take or where
        the model is singular (the reduced model's singular set, the constraints' for the
        kinematic model), a non-equilibrium velocity, an unusable ``out``, a bad robot.
    """
    limits = limits or Limits()
    described = flag_robot(registry.DEFAULT_ROBOT if robot is None else robot, limits)
    with interrupts.trapped():
        default = shapes is None
        if default:  # each joint coordinate nearest 0 within its bounds
            shapes = [[min(max(0.0, lk.joint.bounds[0]), lk.joint.bounds[1])
                       for lk in described.links]]
        check_request(model, shapes, degree, ("full", "reduced", "kinematic"))
        for shape in shapes:
            check_shape(described, shape, "--shape")
        inputs = len(described.inputs) if model != "kinematic" else \
            len(described.coordinates) - max(len(described.contacts) - 3, 0)
        with naming_robot(described):
            state_dim = (3 + len(described.coordinates) if model == "kinematic"  # q alone
                         else control_sizes(described)[0])
        check_brackets(1 + inputs, degree, limits, state_dim=state_dim)
        if out is not None:
            results.check_output(Path(out), force=force, directory=False)
        with naming_robot(described):
            posed = _posing(described, shapes, model, velocity, default)
            return _reports(posed, degree, out)


def check_request(model: str, shapes, degree: int,
                   models: tuple[str, ...] = ("full", "reduced")) -> None:
    """The checks every controllability request passes: model, number of shapes, degree."""
    if model not in models:
        raise InputError(f"--model: expected {' or '.join(models)}, got {shown(model)}")
    if len(shapes) > MAX_SHAPES:
        raise InputError(f"--shape: at most {MAX_SHAPES} shapes per report, got {len(shapes)}")
    if isinstance(degree, bool) or not isinstance(degree, int) or degree < 1:
        raise InputError(f"--degree: expected an integer >= 1, got {degree!r}")


def _posing(described, shapes, model: str, velocity, default: bool):
    """Every shape posed and validated before any bracket is computed."""
    from rollerblader_ocp.controllability.robot import posing
    from rollerblader_ocp.controllability.stlc import NotAnEquilibriumError

    try:
        with console.captured():
            return posing(described, shapes, model, velocity, default)
    except NotAnEquilibriumError as exc:
        raise InputError(f"--velocity: {exc}") from None


def _reports(posed, degree: int, out: Path | None) -> ControllabilityReport:
    """One report per shape (solver output captured), their Markdown, written to ``out``.

    A shape whose check fails unexpectedly (a bug) is reported as not checked, the other
    shapes are still checked and the report is written; then the first such error is
    raised again (exit 3).  An interrupt writes nothing.
    """
    from rollerblader_ocp.controllability.report import to_markdown

    reports, failure = [], None
    for k in range(len(posed.points)):
        try:
            with console.captured():
                reports.append(posed.report(k, degree))
        except Exception as exc:  # noqa: BLE001 - re-raised once what was decided is written
            failure = failure or exc
            what = (f"{exc}" if isinstance(exc, RollerbladerError) else
                    f"{type(exc).__name__}: {shown(str(exc), 200)} (an internal error)")
            reports.append({**posed.bases[k], "state_dim": None, "verdict": "not checked",
                            "reason": f"the check failed: {' '.join(what.split())}"})
    text = to_markdown(reports)
    if out is not None:
        results.write_text_atomic(Path(out), text, final=True)
    if failure is not None:
        raise failure
    return ControllabilityReport(reports, text, Path(out) if out is not None else None)


__all__ = ["ControllabilityReport", "MAX_SHAPES", "check_request", "controllability_report"]
