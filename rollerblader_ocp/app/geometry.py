"""The ``geometry`` command: the reduced model's connection over a slice of shape space."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rollerblader_ocp.app import console
from rollerblader_ocp.app.run import output_dir
from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.core.layout import R
from rollerblader_ocp.core.limits import Limits, check_grid
from rollerblader_ocp.inputs import problem_file
from rollerblader_ocp.model import ReducedModel
from rollerblader_ocp.model.geometry import (
    DEFAULT_SHAPE,
    GROUP_NAMES,
    MASK_RADIUS,
    GeometryField,
    ShapePath,
    ShapeSlice,
    SliceGeometry,
    default_range,
    sample,
)
from rollerblader_ocp.motion.holonomy import LoopCheck, ShapeLoop, check_loop
from rollerblader_ocp.paper.model import paper_model
from rollerblader_ocp.paper.parameters import Parameters
from rollerblader_ocp.results import directory as results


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


GEOMETRY_GAITS = ("paper_forward", "paper_rotary")
"""The gaits whose shape paths every geometry figure shows."""


GAIT_SAMPLES = 401
"""Points of a gait's shape path over its duration."""


MAX_RESULT_PATHS = 10
"""Most ``--result`` directories one geometry run draws."""


LOOP_RADIUS = {"gamma": 0.02, "d": 0.002}
"""Default radius of the small loop along a leg-angle axis [rad] and an extension axis [m]."""


def geometry_slice(axes: Sequence[str], fixed: Mapping[str, float] | None = None,
                   ranges: Mapping[str, Sequence[float]] | None = None, grid: int = 81,
                   mask_radius: float | None = None) -> ShapeSlice:
    """The :class:`ShapeSlice` a user names: two axes, the other coordinates, the ranges.

    Parameters
    ----------
    axes : sequence of str
        Two shape coordinates (``--axes``).
    fixed : mapping, optional
        Values of non-axis coordinates (``--fix``); the others take
        :data:`~rollerblader_ocp.model.geometry.DEFAULT_SHAPE`.
    ranges : mapping, optional
        ``(lo, hi)`` of an axis (``--range``); the others take their default range.
    grid : int
        Points per axis (``--grid``).
    mask_radius : float, optional
        ``--mask`` [rad] (default :data:`~rollerblader_ocp.model.geometry.MASK_RADIUS`).

    Raises
    ------
    InputError
        Naming the flag: an unknown or repeated axis, a fixed value for an axis or an
        unknown coordinate, a range for a coordinate that is not an axis, an unphysical
        value, a grid too small.
    """
    axes = tuple(axes)
    fixed, ranges = dict(fixed or {}), dict(ranges or {})
    shape = tuple(fixed.get(n, DEFAULT_SHAPE[n]) if n not in axes else DEFAULT_SHAPE[n]
                  for n in R.names)
    spans = tuple(tuple(ranges.get(a, default_range(a) if a in R.names else (0.0, 1.0)))
                  for a in axes)
    try:  # ShapeSlice's messages start with the name of the flag that set the value
        shape_slice = ShapeSlice(axes, shape, spans, grid,
                                 MASK_RADIUS if mask_radius is None else mask_radius)
    except InputError as exc:
        raise InputError(f"--{exc}") from None
    for flag, names, allowed, what in (
            ("--fix", fixed, [n for n in R.names if n not in axes], "the non-axis coordinates"),
            ("--range", ranges, list(axes), "the axes")):
        for name in names:
            if name not in allowed:
                raise InputError(f"{flag} {shown(name)}: expected one of {', '.join(allowed)} "
                                 f"({what} of the slice {','.join(axes)})")
    return shape_slice


def _default_loop(shape_slice: ShapeSlice, loop: Sequence[float] | None) -> ShapeLoop:
    """The small loop: ``(a0, b0[, rho_a, rho_b])`` given, or the default of the slice."""
    def kind(name: str) -> str:
        return "gamma" if name.startswith("gamma") else "d"

    if loop is None:
        centre = []
        for name, (lo, hi) in zip(shape_slice.axes, shape_slice.ranges, strict=True):
            value, radius = DEFAULT_SHAPE[name], LOOP_RADIUS[kind(name)]
            centre.append(value if lo + radius <= value <= hi - radius else 0.5 * (lo + hi))
        loop = centre
    try:
        values = [float(v) for v in loop]
    except (TypeError, ValueError):
        raise InputError(f"--loop {shown(loop)}: expected numbers A0,B0[,RA,RB]") from None
    if len(values) not in (2, 4):
        raise InputError(f"--loop: expected A0,B0 or A0,B0,RA,RB, got {len(values)} numbers")
    radii = values[2:] or [LOOP_RADIUS[kind(a)] for a in shape_slice.axes]
    try:
        return ShapeLoop(shape_slice, tuple(values[:2]), tuple(radii))
    except InputError as exc:
        raise InputError(f"--{exc}") from None


def _gait_paths(limits: Limits) -> list[ShapePath]:
    """The shape paths of :data:`GEOMETRY_GAITS` over their durations."""
    paths = []
    for name in GEOMETRY_GAITS:
        source = problem_file.resolve(name, limits)
        with problem_file.attributed(source):
            gait = problem_file.load_gait_problem(source)
        t = np.linspace(0.0, gait.duration, GAIT_SAMPLES)
        paths.append(ShapePath(name, gait.gait.evaluate(t)[0],
                               problem_file.display_path(source.path)))
    return paths


def _result_paths(result_dirs: Sequence[Path]) -> list[ShapePath]:
    if len(result_dirs) > MAX_RESULT_PATHS:
        raise InputError(f"--result: {len(result_dirs)} directories given; at most "
                         f"{MAX_RESULT_PATHS} are drawn")
    paths = []
    for where in result_dirs:
        try:
            paths.append(results.read_shape_path(Path(where)))
        except InputError as exc:
            raise InputError(f"--result {exc}") from None
    return paths


def geometry_summary(field: GeometryField, check: LoopCheck, paths: Sequence[ShapePath],
                     target: Path, messages: Sequence[str]) -> dict:
    """``geometry.json``: the slice, the field extremes, the loop check, the overlays."""
    sl = field.slice
    finite = {name: field.F[k][np.isfinite(field.F[k])] for k, name in enumerate(GROUP_NAMES)}
    sign = field.sigma_sign
    return {
        "kind": "geometry",
        "slice": {"axes": list(sl.axes), "fixed": sl.fixed_values(),
                  "ranges": {a: list(r) for a, r in zip(sl.axes, sl.ranges, strict=True)},
                  "grid": sl.grid, "mask_radius": sl.mask_radius,
                  "masked_points": int(field.mask.sum())},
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
        "parameters": Parameters().as_dict(),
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
    axes: Sequence[str] = ("gamma1", "gamma2"), *, fixed: Mapping[str, float] | None = None,
    ranges: Mapping[str, Sequence[float]] | None = None, grid: int = 81,
    mask_radius: float | None = None, loop: Sequence[float] | None = None,
    result_dirs: Sequence[Path] = (), out: Path | None = None, force: bool = False,
    limits: Limits | None = None,
) -> GeometryReport:
    """Sample the reduced model's geometry over a slice of shape space and write its figures.

    Parameters
    ----------
    axes, fixed, ranges, grid, mask_radius
        The slice (see :func:`geometry_slice`).
    loop : sequence of float, optional
        ``(a0, b0)`` or ``(a0, b0, rho_a, rho_b)`` of the small-loop check (default: the
        slice's default shape, radii :data:`LOOP_RADIUS`).
    result_dirs : sequence of Path
        Saved results whose shape paths are drawn (``--result``).
    out : Path, optional
        Output directory (default ``results/geometry``).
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
        A bad slice or loop, a grid beyond the limit, an unusable result directory or
        output location.
    ComputationError
        A loop integration failed.
    """
    limits = limits or Limits()
    with interrupts.trapped():
        shape_slice = geometry_slice(axes, fixed, ranges, grid, mask_radius)
        check_grid(shape_slice.grid, limits)
        small_loop = _default_loop(shape_slice, loop)
        paths = [*_gait_paths(limits), *_result_paths(result_dirs)]
        target = output_dir(out, "geometry", force, results.GEOMETRY_SUMMARY)
        with console.captured() as messages:
            reduced = ReducedModel(paper_model())
            geometry = SliceGeometry(reduced, shape_slice.axes)
            field = sample(geometry, shape_slice)
            check = check_loop(reduced, geometry, small_loop)
        summary = geometry_summary(field, check, paths, target, messages)
        with console.captured():
            results.write_geometry(target, summary, field.as_dict(),
                                   _geometry_figures(field, paths, small_loop))
        return GeometryReport(field, check, summary, target)


__all__ = [
    "GAIT_SAMPLES", "GEOMETRY_GAITS", "GeometryReport", "LOOP_RADIUS", "MAX_RESULT_PATHS",
    "geometry_report", "geometry_slice", "geometry_summary"
]
