"""Figures of the reduced model's geometry over a slice of shape space (a :class:`GeometryField`).

Three figures, each with one panel per field and the same overlays: the shape paths
(gaits, saved results) projected onto the slice, the singular set (a cross, or a line)
and the masked neighbourhood around it (hatched).  Same conventions as
:mod:`rollerblader_ocp.figures.periodic`: Agg figures, saved as PNG at
:data:`~rollerblader_ocp.figures.figure.DPI` when a path is given.

* ``connection.png``: for each group direction ``k`` the field ``(-A_{k,a}, -A_{k,b})``,
  its length as colour and its direction as arrows;
* ``curvature.png``: the constraint curvature ``F_k`` on a symmetric diverging scale with
  its zero contour;
* ``sigma.png``: the trace of the sigma block and its definiteness, with the two null
  directions along which shape motion builds no momentum at ``p = 0``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.colors import BoundaryNorm, ListedColormap, Normalize, SymLogNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Ellipse, Patch
from matplotlib.ticker import FuncFormatter, NullLocator

from rollerblader_ocp.figures.figure import save
from rollerblader_ocp.model.geometry import GROUP_NAMES, MIN_MASK, GeometryField, ShapePath

FIGURE_NAMES = ("connection", "curvature", "sigma")
"""Base names of the files written by :func:`write_geometry_figures`."""

GREEK = ("alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota",
         "kappa", "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi",
         "chi", "psi", "omega")
"""Coordinate names written as Greek letters."""


def tex(name: str) -> str:
    """TeX of a coordinate name: ``gamma1`` -> ``\\gamma_1``, ``phi_f`` -> ``\\phi_f``,
    ``xi_theta`` -> ``\\xi_\\theta``, ``d`` -> ``d``."""
    match = re.fullmatch(r"([A-Za-z]+?)_?([0-9]+|(?<=_)[A-Za-z0-9]+)?", name)
    if match is None:
        return r"\mathrm{" + name.replace("_", r"\_") + "}"
    base, sub = match.group(1), match.group(2)
    base = "\\" + base if base in GREEK else base
    if sub:
        sub = "\\" + sub if sub in GREEK else sub
        return f"{base}_{sub}" if len(sub) == 1 or sub.startswith("\\") else f"{base}_{{{sub}}}"
    return base

SUB = {"xi_x": "x", "xi_y": "y", "xi_theta": r"\theta"}
"""Subscript of each group direction."""

GROUP_UNIT = {"xi_x": "m", "xi_y": "m", "xi_theta": "rad"}
"""Unit of the displacement along each group direction."""

PATH_STYLES = (("k", "-"), ("magenta", "-"), ("tab:orange", "-"), ("tab:green", "-"),
               ("tab:cyan", "-"), ("tab:brown", "-"), ("k", ":"), ("magenta", ":"),
               ("tab:orange", ":"), ("tab:green", ":"), ("tab:cyan", ":"), ("tab:brown", ":"))
"""Colour and line style of the overlaid paths, in order (cycled).  Solid lines first: a
gait runs over its path back and forth, so a dashed one would look solid."""

ARROWS = 15
"""Arrows per axis of the connection panels."""

GLYPHS = 11
"""Null-direction glyphs per axis of the definiteness panel."""

LINEAR_PERCENTILE = 20.0
"""The curvature colour scale is linear up to this percentile of ``|F|`` and logarithmic
beyond (``|F|`` spans four decades, and grows without bound towards the singular set)."""

MASK_COLOUR = "0.85"


def _tex(name: str) -> str:
    return f"${tex(name)}$"


def _per(field: GeometryField, top: str, a: str, b: str) -> str:
    """``top`` per unit of ``a`` times ``b`` (``a`` alone when ``b`` is empty)."""
    unit = field.slice.space.unit
    ua, ub = unit(a), unit(b) if b else ""
    below = ua if not ub else (f"{ua}$^2$" if ua == ub else f"{ua} {ub}")
    return f"{top}/{below}"


def _axis_labels(ax: Axes, field: GeometryField) -> None:
    a, b = field.slice.axes
    unit = field.slice.space.unit
    ax.set_xlabel(f"{_tex(a)} [{unit(a)}]")
    ax.set_ylabel(f"{_tex(b)} [{unit(b)}]")
    (a0, a1), (b0, b1) = field.slice.ranges
    ax.set(xlim=(a0, a1), ylim=(b0, b1))
    if unit(a) == unit(b):
        ax.set_aspect("equal")
    else:
        ax.set_box_aspect(1.0)


def _heat(ax: Axes, field: GeometryField, values: np.ndarray, cmap, norm):
    ax.set_facecolor(MASK_COLOUR)
    return ax.pcolormesh(field.a, field.b, values, cmap=cmap, norm=norm, shading="nearest",
                         rasterized=True)


def _overlay(ax: Axes, field: GeometryField, paths: Sequence[ShapePath]) -> None:
    """Mask (hatched), singular set (cross or line) and the projected paths."""
    sl = field.slice
    if field.mask.any():
        ax.contourf(field.a, field.b, field.mask.astype(float), levels=[0.5, 1.5],
                    colors="none", hatches=["////"])
        if sl.mask_radius > MIN_MASK:
            ax.contour(field.a, field.b, field.distance, levels=[sl.mask_radius], colors="0.4",
                       linewidths=0.6)
    (a0, a1), (b0, b1) = sl.ranges
    for a, b in sl.singular.points:
        if a0 <= a <= a1 and b0 <= b <= b1:
            ax.plot([a], [b], "x", color="red", markersize=9, markeredgewidth=2.2, zorder=6,
                    gid="singular_set")
    for curve in sl.singular.curves:
        ax.plot(curve[:, 0], curve[:, 1], "-", color="red", linewidth=1.5, zorder=6,
                gid="singular_set")
    for k, path in enumerate(paths):
        colour, style = PATH_STYLES[k % len(PATH_STYLES)]
        a, b = sl.project(path.r)
        width = path_width(k)
        stroke = [patheffects.withStroke(linewidth=width + 1.6, foreground="white")]
        ax.plot(a, b, style, color=colour, linewidth=width, path_effects=stroke,
                zorder=5 + 0.01 * k, gid=f"path_{path.name}")


def path_width(k: int) -> float:
    """Line width of the k-th overlaid path: each later one narrower and drawn on top, so
    paths that coincide in the slice (a gait and the optimum found from it) all stay visible."""
    return max(1.2, 4.0 - 0.6 * k)


def _legend(fig: Figure, field: GeometryField, paths: Sequence[ShapePath],
            extra: Sequence = ()) -> None:
    handles = [Line2D([], [], color=PATH_STYLES[k % len(PATH_STYLES)][0],
                      linestyle=PATH_STYLES[k % len(PATH_STYLES)][1], linewidth=path_width(k),
                      label=path.name) for k, path in enumerate(paths)]
    sl = field.slice
    (a0, a1), (b0, b1) = sl.ranges
    points = [p for p in sl.singular.points if a0 <= p[0] <= a1 and b0 <= p[1] <= b1]
    if points or sl.singular.curves:
        label = (r"singular set: constraints on the body lose rank, $\det W_g = 0$"
                 if field.kinematic else
                 r"singular set: constraints on the body parallel, $\xi_Q = 0$")
        handles.append(Line2D([], [], color="red", marker="x" if points else None,
                              linestyle="none" if points else "-", markeredgewidth=2.2,
                              label=label))
    if field.mask.any():
        a, b = sl.axes
        units = sorted({sl.space.unit(a), sl.space.unit(b)})
        handles.append(Patch(facecolor=MASK_COLOUR, edgecolor="0.4", hatch="////",
                             label=f"masked: within {sl.mask_radius:g} {'/'.join(units)} "
                                   "of it"))
    fig.legend(handles=[*handles, *extra], loc="outside lower center",
               ncols=min(4, len(handles) + len(extra)), frameon=False, fontsize="small")


def _slice_text(field: GeometryField) -> str:
    unit = field.slice.space.unit
    fixed = ", ".join(f"{_tex(n)} = {v:g} {unit(n)}" for n, v in field.slice.fixed_values()
                      .items())
    if not fixed:
        return f"{field.slice.space.robot}: the whole shape space, the paths drawn in it"
    return (f"{field.slice.space.robot}, slice {fixed}; paths projected onto it (their other "
            "coordinates vary)")


def _new_figure(panels: int) -> tuple[Figure, np.ndarray]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=(5.0 * panels + 0.6, 5.6), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, np.atleast_1d(fig.subplots(1, panels))


def _arrows(ax: Axes, field: GeometryField, k: int) -> None:
    """Unit arrows along ``(omega_a[k], omega_b[k])`` on a coarse grid (data directions)."""
    step = max(1, len(field.a) // ARROWS)
    i = slice(step // 2, None, step)
    a, b = np.meshgrid(field.a[i], field.b[i])
    u, v = field.omega_a[k][i, i], field.omega_b[k][i, i]
    (a0, a1), (b0, b1) = field.slice.ranges
    length = np.hypot(u / (a1 - a0), v / (b1 - b0))  # in fractions of the axes
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(length > 0, 0.045 / length, np.nan)
    ax.quiver(a, b, u * scale, v * scale, angles="xy", scale_units="xy", scale=1.0,
              color="white", edgecolor="k", linewidth=0.4, width=0.006, headwidth=3.5,
              zorder=4, gid=f"arrows_{GROUP_NAMES[k]}")


def plot_connection(field: GeometryField, paths: Sequence[ShapePath] = (),
                    path: str | Path | None = None) -> Figure:
    """The connection as three vector fields over the slice, one per group direction.

    Returns
    -------
    matplotlib.figure.Figure
        Panel ``k``: colour ``|(-A_{k,a}, -A_{k,b})|``, the body velocity ``xi_k`` per unit
        shape speed in the best direction; arrows (all of one length) point along that
        direction (``xi_k`` grows fastest moving the shape that way, at ``p = 0``).
    """
    fig, axes = _new_figure(3)
    a, b = field.slice.axes
    unit = field.slice.space.unit
    for k, (ax, name) in enumerate(zip(axes, GROUP_NAMES, strict=True)):
        size = field.magnitude(k)
        top = float(np.nanmax(size)) if np.isfinite(size).any() else 1.0
        mesh = _heat(ax, field, size, "viridis", Normalize(0.0, top))
        _arrows(ax, field, k)
        _overlay(ax, field, paths)
        _axis_labels(ax, field)
        units = (_per(field, GROUP_UNIT[name], a, "") if unit(a) == unit(b)
                 else f"{GROUP_UNIT[name]}/{unit(a)} and {GROUP_UNIT[name]}/{unit(b)}")
        fig.colorbar(mesh, ax=ax, shrink=0.8, label=f"length [{units}]")
        ax.set_title(rf"${tex(name)}$: $(-A_{{{SUB[name]}, {tex(a)}}}, "
                     rf"-A_{{{SUB[name]}, {tex(b)}}})$", fontsize="medium")
    what = (r"Kinematic connection (no momentum): $\xi = -A(r)\,\dot r$" if field.kinematic
            else r"Connection of eq. (15) at $p = 0$: $\xi = -A(r)\,\dot r$")
    fig.suptitle(f"{what} restricted to the slice\n{_slice_text(field)}", fontsize="medium")
    _legend(fig, field, paths, [Line2D([], [], color="k", marker=r"$\rightarrow$",
                                       markersize=10, linestyle="none",
                                       label="direction of fastest growth of the component")])
    return save(fig, path)


def _symlog_norm(values: np.ndarray) -> SymLogNorm:
    """Symmetric log scale: linear below :data:`LINEAR_PERCENTILE` of ``|values|``, to the max."""
    size = np.abs(values[np.isfinite(values)])
    size = size[size > 0]
    if size.size == 0:
        return SymLogNorm(1.0, vmin=-1.0, vmax=1.0)
    top = float(size.max())
    linear = min(float(np.percentile(size, LINEAR_PERCENTILE)), 0.1 * top)
    return SymLogNorm(linear, linscale=0.5, vmin=-top, vmax=top)


def _log_colorbar(fig: Figure, mesh, ax: Axes, label: str) -> None:
    """A colour bar of a :class:`SymLogNorm` with ticks at 0 and +-10^k (four decades at most)."""
    norm = mesh.norm
    low = math.ceil(math.log10(norm.linthresh))
    low += 10.0**low < 2.0 * norm.linthresh  # not crowding the label 0
    high = math.floor(math.log10(norm.vmax))
    decades = list(range(low, high + 1)) or [high]
    stride = max(1, math.ceil(len(decades) / 4))
    decades = decades[::-1][::stride][::-1]
    ticks = [-(10.0**k) for k in decades[::-1]] + [0.0] + [10.0**k for k in decades]

    def text(value: float, _pos=None) -> str:
        if value == 0.0:
            return "0"
        k = round(math.log10(abs(value)))
        return f"${'-' if value < 0 else ''}10^{{{k}}}$"

    bar = fig.colorbar(mesh, ax=ax, shrink=0.8, ticks=ticks, label=label)
    bar.ax.yaxis.set_major_formatter(FuncFormatter(text))
    bar.ax.yaxis.set_minor_locator(NullLocator())


def plot_curvature(field: GeometryField, paths: Sequence[ShapePath] = (),
                   loop=None, path: str | Path | None = None) -> Figure:
    """The constraint curvature ``F`` over the slice, one heat map per group direction.

    Parameters
    ----------
    loop : ShapeLoop, optional
        Drawn as a small ellipse: the loop of the small-loop check.

    Returns
    -------
    matplotlib.figure.Figure
        Panel ``k``: ``F_k = d_a omega_b,k - d_b omega_a,k + [omega_a, omega_b]_k`` on a
        symmetric diverging scale, linear near zero and logarithmic beyond (see
        :data:`LINEAR_PERCENTILE`), with the zero contour (black).  A small
        counterclockwise loop nets ``iint F da db``.
    """
    fig, axes = _new_figure(3)
    a, b = field.slice.axes
    extra = [Line2D([], [], color="k", linewidth=0.9, label="F = 0")]
    for k, (ax, name) in enumerate(zip(axes, GROUP_NAMES, strict=True)):
        mesh = _heat(ax, field, field.F[k], "RdBu_r", _symlog_norm(field.F[k]))
        if np.isfinite(field.F[k]).sum() > 3:
            ax.contour(field.a, field.b, field.F[k], levels=[0.0], colors="k", linewidths=0.9)
        _overlay(ax, field, paths)
        if loop is not None:
            ax.add_patch(Ellipse(loop.centre, 2 * abs(loop.radii[0]), 2 * abs(loop.radii[1]),
                                 fill=False, edgecolor="k", linewidth=1.2, zorder=7, gid="loop"))
            ax.plot(*loop.centre, "o", markersize=7, markerfacecolor="none", color="k",
                    zorder=7)
        _axis_labels(ax, field)
        _log_colorbar(fig, mesh, ax,
                      f"$F_{{{SUB[name]}}}$ [{_per(field, GROUP_UNIT[name], a, b)}]")
        ta, tb = tex(a), tex(b)
        ax.set_title(rf"$F_{{{SUB[name]}}} = \partial_{{{ta}}}\omega_{{{tb}}}"
                     rf" - \partial_{{{tb}}}\omega_{{{ta}}} + [\omega_{{{ta}}}, "
                     rf"\omega_{{{tb}}}]$", fontsize="medium")
    if loop is not None:
        extra.append(Line2D([], [], color="k", marker="o", markerfacecolor="none",
                            linestyle="none", label="small-loop check (geometry.json)"))
    omega = r"$\omega = -A$" if field.kinematic else r"$\omega = -A$, $p = 0$"
    fig.suptitle(rf"Constraint curvature ({omega}): a small counterclockwise "
                 r"loop nets $\iint F\,da\,db$ (symmetric log colour scale)"
                 f"\n{_slice_text(field)}", fontsize="medium")
    _legend(fig, field, paths, extra)
    return save(fig, path)


def _null_directions(ax: Axes, field: GeometryField) -> None:
    """Short segments along the two directions with ``rdot^T sigma rdot = 0`` (indefinite)."""
    step = max(1, len(field.a) // GLYPHS)
    i = slice(step // 2, None, step)
    (a0, a1), (b0, b1) = field.slice.ranges
    spans = np.array([a1 - a0, b1 - b0])
    sign = field.sigma_sign
    for j in range(len(field.b))[i]:
        for m in range(len(field.a))[i]:
            if sign[j, m] != 0.0:
                continue
            lam, vec = np.linalg.eigh(field.sigma[:, :, j, m])
            if not lam[0] < 0.0 < lam[1]:
                continue
            centre = np.array([field.a[m], field.b[j]])
            arms = [(vec[:, 0] * np.sqrt(lam[1]) + s * vec[:, 1] * np.sqrt(-lam[0]), "k",
                     0.03, "null_direction") for s in (-1.0, 1.0)]
            arms.append((vec[:, 1], "tab:red", 0.018, "gain_direction"))
            for d, colour, size, gid in arms:
                d = size * d / np.linalg.norm(d / spans)
                ends = np.array([centre - d, centre + d])
                ax.plot(ends[:, 0], ends[:, 1], "-", color=colour, linewidth=0.9 if gid[0] == "n"
                        else 1.6, zorder=4, gid=gid)


def plot_sigma(field: GeometryField, paths: Sequence[ShapePath] = (),
               path: str | Path | None = None) -> Figure:
    """``sigma_rr`` on the slice: the trace of its 2 x 2 block and its definiteness.

    Returns
    -------
    matplotlib.figure.Figure
        Left: ``sigma_aa + sigma_bb`` (symmetric log scale, zero contour).  Right:
        positive definite (every shape motion in the slice builds ``p > 0`` at ``p = 0``),
        negative definite, or indefinite; where indefinite, the two null directions
        (``pdot = 0``) as crossed segments.
    """
    fig, axes = _new_figure(2)
    a, b = field.slice.axes
    unit = field.slice.space.unit
    trace = field.sigma_trace
    mesh = _heat(axes[0], field, trace, "PuOr_r", _symlog_norm(trace))
    if np.isfinite(trace).sum() > 3:
        axes[0].contour(field.a, field.b, trace, levels=[0.0], colors="k", linewidths=0.9)
    units = ("kg m$^2$/" + ("rad$^2$" if unit(a) == "rad" else "m$^2$") if unit(a) == unit(b)
             else "mixed units")
    _log_colorbar(fig, mesh, axes[0], f"trace [{units}]")
    axes[0].set_title(rf"trace: $\sigma_{{{tex(a)}{tex(a)}}} + \sigma_{{{tex(b)}{tex(b)}}}$",
                      fontsize="medium")
    colours = ListedColormap(["tab:blue", "white", "tab:red"])
    _heat(axes[1], field, field.sigma_sign, colours, BoundaryNorm([-1.5, -0.5, 0.5, 1.5], 3))
    _null_directions(axes[1], field)
    counts = {v: int(np.sum(field.sigma_sign == v)) for v in (1.0, -1.0, 0.0)}
    verdict = (f"indefinite at all {counts[0.0]} points" if counts[0.0] == sum(counts.values())
               else f"{counts[1.0]} positive, {counts[-1.0]} negative definite")
    axes[1].set_title(rf"eigenvalue signs of the $\sigma_{{rr}}$ block: {verdict}",
                      fontsize="small")
    for ax in axes:
        _overlay(ax, field, paths)
        _axis_labels(ax, field)
    fig.suptitle(r"Momentum build-up at $p = 0$, eq. (16): $\dot p = \frac{1}{2}\,\dot r^T "
                 r"\sigma_{rr}\,\dot r$ for shape motion in the slice"
                 f"\n{_slice_text(field)}", fontsize="medium")
    extra = [Patch(facecolor="tab:red", label=f"positive definite ({counts[1.0]} points)"),
             Patch(facecolor="tab:blue", label=f"negative definite ({counts[-1.0]})"),
             Patch(facecolor="white", edgecolor="0.5", label=f"indefinite ({counts[0.0]})"),
             Line2D([], [], color="k", linewidth=0.9,
                    label=r"null directions: $\dot r^T\sigma\,\dot r = 0$"),
             Line2D([], [], color="tab:red", linewidth=1.6,
                    label=r"fastest gain of $p$ (top eigenvector)")]
    _legend(fig, field, paths, extra)
    return save(fig, path)


def write_geometry_figures(field: GeometryField, paths: Sequence[ShapePath], loop,
                           outdir: str | Path) -> list[Path]:
    """Write ``connection.png``, ``curvature.png`` and ``sigma.png`` into ``outdir`` (no
    ``sigma.png`` for a kinematic model, which has no momentum: its sigma is NaN)."""
    outdir = Path(outdir)
    files = [outdir / f"{name}.png" for name in FIGURE_NAMES]
    plot_connection(field, paths, files[0])
    plot_curvature(field, paths, loop, files[1])
    if not np.isfinite(field.sigma).any():
        return files[:2]
    plot_sigma(field, paths, files[2])
    return files


__all__ = ["FIGURE_NAMES", "plot_connection", "tex", "plot_curvature", "plot_sigma",
           "write_geometry_figures"]
