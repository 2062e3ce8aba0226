"""The ``geometry`` command: the reduced (or kinematic) model's connection over a slice of
shape space."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rollerblader_ocp.app import console
from rollerblader_ocp.app.run import flag_robot, output_dir
from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.core.limits import Limits, check_grid
from rollerblader_ocp.inputs import problem_file
from rollerblader_ocp.model import ReducedModel
from rollerblader_ocp.model.geometry import (
    GROUP_NAMES,
    MASK_RADIUS,
    ConnectionModel,
    GeometryField,
    ShapePath,
    ShapeSlice,
    ShapeSpace,
    SliceGeometry,
    sample,
    shape_space,
    show_singular_set,
)
from rollerblader_ocp.model.kinematic import KinematicModel
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.model.reduced import fiber_dimensions, fiber_phrase
from rollerblader_ocp.motion.holonomy import LoopCheck, ShapeLoop, check_loop
from rollerblader_ocp.results import directory as results
from rollerblader_ocp.robot.description import RobotDescription, naming_robot
from rollerblader_ocp.robot.registry import DEFAULT_ROBOT, load_robot, named_robots


@dataclass(frozen=True)
class GeometryReport:
    """What :func:`geometry_report` produced: the sampled fields, the summary, where it went.

    Attributes
    ----------
    field : GeometryField
        The connection, curvature and sigma block on the slice grid.
    check : LoopCheck
        The small-loop check and the momentum comparison.
    summary : dict
        The contents of ``geometry.json`` (also printed by ``--json``).
    result_dir : Path
        Where the figures, ``fields.json`` and ``geometry.json`` were written.
    """

    field: GeometryField
    check: LoopCheck
    summary: dict
    result_dir: Path


GAIT_SAMPLES = 401
"""Points of a gait's shape path over its duration."""


MAX_RESULT_PATHS = 10
"""Most ``--result`` directories one geometry run draws."""


LOOP_RADIUS = {"rad": 0.02, "m": 0.002}
"""Default radius of the small loop along an angle axis [rad] and a length axis [m]."""


def geometry_model(robot: RobotDescription, limits: Limits | None = None) -> ConnectionModel:
    """The reduced model of ``robot`` (or, for three contacts, its kinematic model), or a
    one-line refusal naming what it lacks.

    Raises
    ------
    InputError
        The robot has neither a reduced model (a constrained fiber of generic dimension 1
        from two contacts) nor a kinematic model of three contacts (generic dimension 0), or
        fewer than two shape coordinates; the message names the robots in ``robots/`` that
        have both.
    """
    full = MechanicalModel(robot)
    model = _connection_model(full)
    if model is None:
        lacks = (f"no reduced or kinematic connection ({full.nk} contact(s), "
                 f"{fiber_phrase(full)}; the reduction needs two contacts and dimension 1, "
                 "the kinematic connection three contacts and dimension 0)")
    elif len(robot.links) < 2:
        lacks = f"one shape coordinate ({robot.coordinates[0]}); a slice needs two"
    else:
        return model
    raise InputError(f"--robot {robot.name}: geometry needs a reduced or kinematic model and "
                     f"two shape coordinates; {robot.name} has {lacks}; robots that have "
                     f"both: {', '.join(geometry_robots(limits))}")


def _connection_model(full: MechanicalModel) -> ConnectionModel | None:
    """The reduced model (two contacts, generic fiber 1), the kinematic one (three contacts,
    generic fiber 0), or None."""
    dimension = min(fiber_dimensions(full))
    if full.nk == 2 and dimension == 1:
        return ReducedModel(full)
    if full.nk == 3 and dimension == 0:
        return KinematicModel(full)
    return None


def geometry_robots(limits: Limits | None = None) -> list[str]:
    """The named robots (``robots/*.toml``) the ``geometry`` command can draw."""
    names = []
    for name in named_robots():
        try:
            robot = load_robot(name, limits)
            if len(robot.links) >= 2 and _connection_model(MechanicalModel(robot)) is not None:
                names.append(name)
        except InputError:
            continue
    return names


def geometry_slice(space: ShapeSpace, axes: Sequence[str] | None = None,
                   fixed: Mapping[str, float] | None = None,
                   ranges: Mapping[str, Sequence[float]] | None = None, grid: int = 81,
                   mask_radius: float | None = None) -> ShapeSlice:
    """The :class:`ShapeSlice` a user names: two axes, the other coordinates, the ranges.

    Parameters
    ----------
    space : ShapeSpace
        The robot's shape coordinates.
    axes : sequence of str, optional
        Two shape coordinates (``--axes``; default ``space.axes``).
    fixed : mapping, optional
        Values of non-axis coordinates (``--fix``); the others take ``space.defaults``.
    ranges : mapping, optional
        ``(lo, hi)`` of an axis (``--range``); the others take their default range.
    grid : int
        Points per axis (``--grid``).
    mask_radius : float, optional
        ``--mask`` (default :data:`~rollerblader_ocp.model.geometry.MASK_RADIUS`).

    Raises
    ------
    InputError
        Naming the flag: an unknown or repeated axis, a fixed value for an axis or an
        unknown coordinate, a range for a coordinate that is not an axis, an unphysical
        value, a grid too small.
    """
    axes = tuple(space.axes if axes is None else axes)
    fixed, ranges = dict(fixed or {}), dict(ranges or {})
    shape = tuple(fixed.get(n, space.default(n)) if n not in axes else space.default(n)
                  for n in space.names)
    spans = tuple(tuple(ranges.get(a, space.default_range(a) if a in space.names
                                   else (0.0, 1.0))) for a in axes)
    try:  # ShapeSlice's messages start with the name of the flag that set the value
        shape_slice = ShapeSlice(space, axes, shape, spans, grid,
                                 MASK_RADIUS if mask_radius is None else mask_radius)
    except InputError as exc:
        raise InputError(f"--{exc}") from None
    for flag, names, allowed, what in (
            ("--fix", fixed, [n for n in space.names if n not in axes],
             "the non-axis coordinates"),
            ("--range", ranges, list(axes), "the axes")):
        for name in names:
            if name not in allowed:
                raise InputError(f"{flag} {shown(name)}: expected one of {', '.join(allowed)} "
                                 f"({what} of the slice {','.join(axes)})")
    return shape_slice


def _default_loop(shape_slice: ShapeSlice, loop: Sequence[float] | None) -> ShapeLoop:
    """The small loop: ``(a0, b0[, rho_a, rho_b])`` given, or the default of the slice."""
    space = shape_slice.space
    if loop is None:
        centre = []
        for name, (lo, hi) in zip(shape_slice.axes, shape_slice.ranges, strict=True):
            value, radius = space.default(name), LOOP_RADIUS[space.unit(name)]
            centre.append(value if lo + radius <= value <= hi - radius else 0.5 * (lo + hi))
        loop = centre
    try:
        values = [float(v) for v in loop]
    except (TypeError, ValueError):
        raise InputError(f"--loop {shown(loop)}: expected numbers A0,B0[,RA,RB]") from None
    if len(values) not in (2, 4):
        raise InputError(f"--loop: expected A0,B0 or A0,B0,RA,RB, got {len(values)} numbers")
    if any(not r > 0.0 for r in values[2:]):  # nan too; a sign would reverse the loop
        raise InputError(f"--loop {shown(loop)}: the radii RA,RB must be > 0 (the check runs "
                         "the loop both ways itself)")
    radii = values[2:] or [LOOP_RADIUS[space.unit(a)] for a in shape_slice.axes]
    try:
        return ShapeLoop(shape_slice, tuple(values[:2]), tuple(radii))
    except InputError as exc:
        raise InputError(f"--{exc}") from None


def _gait_paths(robot: RobotDescription, space: ShapeSpace, limits: Limits) -> list[ShapePath]:
    """The shape paths of the robot's ``[geometry] gaits`` over their durations."""
    paths = []
    for name in robot.geometry.gaits:
        source = problem_file.resolve(name, limits)
        with problem_file.attributed(source):
            problem = problem_file.load_simulation(source, limits)
        owner = getattr(getattr(problem, "robot", None), "name", DEFAULT_ROBOT)
        if owner != robot.name:
            raise InputError(f"robot {robot.name!r}: key 'geometry.gaits': {name} is a "
                             f"problem of robot {owner!r}")
        t = np.linspace(0.0, problem.duration, GAIT_SAMPLES)
        r = problem.gait.evaluate(t)[0]
        names = getattr(problem.gait, "names", space.names)
        if tuple(names) != space.names:  # the coordinates the gait leaves alone stay put
            full = np.tile(np.asarray(space.defaults, dtype=float), (len(t), 1))
            for name_k, value, *_ in getattr(problem, "undriven", ()):
                full[:, space.names.index(name_k)] = value
            for k, name_k in enumerate(names):
                full[:, space.names.index(name_k)] = r[:, k]
            r = full
        paths.append(ShapePath(name, r, problem_file.display_path(source.path)))
    return paths


def _result_paths(result_dirs: Sequence[Path], space: ShapeSpace) -> list[ShapePath]:
    if len(result_dirs) > MAX_RESULT_PATHS:
        raise InputError(f"--result: {len(result_dirs)} directories given; at most "
                         f"{MAX_RESULT_PATHS} are drawn")
    paths = []
    for where in result_dirs:
        try:
            owner = results.recorded_robot(Path(where))
            if owner is not None and owner != space.robot:
                raise InputError(f"{where}: a result of robot {owner!r}, not of "
                                 f"{space.robot!r} (geometry draws the results of its own "
                                 "robot only)")
            paths.append(results.read_shape_path(Path(where), space.names))
        except InputError as exc:
            raise InputError(f"--result {exc}") from None
    return paths


def geometry_summary(field: GeometryField, check: LoopCheck, paths: Sequence[ShapePath],
                     target: Path, messages: Sequence[str],
                     parameters: Mapping[str, float] | None = None,
                     model: str = "reduced") -> dict:
    """``geometry.json``: the slice, the field extremes, the loop check, the overlays;
    ``model`` is ``"reduced"`` or ``"kinematic"`` (no momentum, no sigma)."""
    sl = field.slice
    finite = {name: field.F[k][np.isfinite(field.F[k])] for k, name in enumerate(GROUP_NAMES)}
    sign = field.sigma_sign
    return {
        "kind": "geometry",
        "robot": sl.space.robot,
        "model": model,
        "slice": {"axes": list(sl.axes), "fixed": sl.fixed_values(),
                  "ranges": {a: list(r) for a, r in zip(sl.axes, sl.ranges, strict=True)},
                  "grid": sl.grid, "mask_radius": sl.mask_radius,
                  "masked_points": int(field.mask.sum()),
                  "singular_set": sl.singular.as_dict()},
        "max_abs_curvature": {n: float(np.max(np.abs(v))) if v.size else None
                              for n, v in finite.items()},
        "max_connection_length": {n: float(np.nanmax(field.magnitude(k)))
                                  if np.isfinite(field.magnitude(k)).any() else None
                                  for k, n in enumerate(GROUP_NAMES)},
        "sigma_sign_counts": {"positive_definite": int(np.sum(sign == 1.0)),
                              "negative_definite": int(np.sum(sign == -1.0)),
                              "indefinite": int(np.sum(sign == 0.0))},
        "loop_check": check.as_dict(),
        "paths": [{"name": p.name, "source": p.source} for p in paths],
        "parameters": dict(parameters or {}),
        "versions": results.software_versions(),
        "result_dir": str(target),
        "solver_messages": list(messages),
    }


def _geometry_figures(field: GeometryField, paths: Sequence[ShapePath],
                      loop: ShapeLoop) -> Callable[[Path], list[Path]]:
    def write(directory: Path) -> list[Path]:
        from rollerblader_ocp.figures.geometry import write_geometry_figures

        return write_geometry_figures(field, paths, loop, directory)

    return write


def geometry_report(
    axes: Sequence[str] | None = None, *, robot: str | None = None,
    fixed: Mapping[str, float] | None = None,
    ranges: Mapping[str, Sequence[float]] | None = None, grid: int = 81,
    mask_radius: float | None = None, loop: Sequence[float] | None = None,
    result_dirs: Sequence[Path] = (), out: Path | None = None, force: bool = False,
    limits: Limits | None = None,
) -> GeometryReport:
    """Sample a robot's reduced (or kinematic) geometry over a slice of shape space and write
    its figures.

    Parameters
    ----------
    axes, fixed, ranges, grid, mask_radius
        The slice (see :func:`geometry_slice`); a default range is widened to show the
        singular set (:func:`~rollerblader_ocp.model.geometry.show_singular_set`).
    robot : str, optional
        A robot name or file (``--robot``; default the paper's robot).
    loop : sequence of float, optional
        ``(a0, b0)`` or ``(a0, b0, rho_a, rho_b)`` of the small-loop check (default: the
        robot's default shape, radii :data:`LOOP_RADIUS`).
    result_dirs : sequence of Path
        Saved results of the same robot whose shape paths are drawn (``--result``).
    out : Path, optional
        Output directory (default ``results/geometry`` for the paper's robot,
        ``results/geometry_<robot>`` for another).
    force : bool
        Replace ``out`` even if it is not a result of this tool.
    limits : Limits, optional
        ``geometry_grid`` bounds ``grid``.

    Returns
    -------
    GeometryReport
        The fields, the loop check and the summary written as ``geometry.json``.

    Raises
    ------
    InputError
        A robot without a reduced or kinematic connection, a bad slice or loop, a grid
        beyond the limit, an unusable or foreign result directory or output location.
    ComputationError
        A loop integration failed.
    """
    limits = limits or Limits()
    with interrupts.trapped():
        description = flag_robot(DEFAULT_ROBOT if robot is None else robot, limits)
        with naming_robot(description):
            reduced = geometry_model(description, limits)
        space = shape_space(reduced)
        shape_slice = geometry_slice(space, axes, fixed, ranges, grid, mask_radius)
        check_grid(shape_slice.grid, limits)
        free = tuple(a not in (ranges or {}) for a in shape_slice.axes)
        shape_slice = show_singular_set(reduced, shape_slice, free)
        small_loop = _default_loop(shape_slice, loop)
        with naming_robot(description):
            gaits = _gait_paths(description, space, limits)
        paths = [*gaits, *_result_paths(result_dirs, space)]
        name = "geometry" if description.name == DEFAULT_ROBOT else f"geometry_{description.name}"
        target = output_dir(out, name, force, results.GEOMETRY_SUMMARY)
        with console.captured() as messages:
            geometry = SliceGeometry(reduced, shape_slice.axes)
            field = sample(geometry, shape_slice)
            check = check_loop(reduced, geometry, small_loop)
        summary = geometry_summary(field, check, paths, target, messages,
                                   dict(description.parameters),
                                   "reduced" if isinstance(reduced, ReducedModel) else "kinematic")
        with console.captured():
            results.write_geometry(target, summary, field.as_dict(),
                                   _geometry_figures(field, paths, small_loop))
        return GeometryReport(field, check, summary, target)


__all__ = [
    "GAIT_SAMPLES", "GeometryReport", "LOOP_RADIUS", "MAX_RESULT_PATHS", "geometry_model",
    "geometry_report", "geometry_robots", "geometry_slice", "geometry_summary"
]
