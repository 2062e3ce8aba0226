"""Drawing helpers shared by the simulation figures and the solution figures.

Every figure is a :class:`matplotlib.figure.Figure` on an Agg canvas, so nothing is
registered with ``pyplot``, no window is ever opened and the figures can be drawn on
headless machines whatever the configured backend.

The robot is drawn from its *drawing geometry*, the points and directions computed by
the model's :attr:`~rollerblader_ocp.model.mechanics.MechanicalModel.drawing_geometry`
Function (see :func:`rollerblader_ocp.motion.trajectory.robot_geometry`), by a drawing
strategy chosen from its description
(:func:`rollerblader_ocp.figures.robot_drawing.drawing_for`); :func:`film_strip` lays out
the panels for any strategy.

A failed solve may carry NaN or inf: the axis limits are computed from finite values
only (with a fallback when there are none), and configurations that are not finite
are not drawn.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch

from rollerblader_ocp.motion.trajectory import Trajectory, robot_geometry

Geometry = Mapping[str, np.ndarray]
"""Drawing geometry: arrays keyed as the outputs of ``FullModel.drawing_geometry``."""

DPI = 130
"""Resolution of the saved PNG files."""

GREY = "0.55"
"""Colour of the ghost robot and of the skate traces."""


# --------------------------------------------------------------------------- figures
def new_figure(figsize: tuple[float, float], nrows: int = 1) -> tuple[Figure, np.ndarray]:
    """A constrained-layout figure on an Agg canvas with ``nrows`` axes sharing x.

    Parameters
    ----------
    figsize : tuple of float
        Width and height [in].
    nrows : int
        Number of rows of axes (one column); with more than one they share the x axis.

    Returns
    -------
    tuple
        The figure and a 1-D array of its axes.
    """
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, 1, sharex=nrows > 1, squeeze=False)[:, 0]
    return fig, axes


def save(fig: Figure, path: str | Path | None) -> Figure:
    """Save ``fig`` as a PNG at :data:`DPI` when ``path`` is given; return ``fig``.

    The figure is not managed by ``pyplot``, so there is nothing to close.
    """
    if path is not None:
        fig.savefig(Path(path), dpi=DPI, format="png")
    return fig


def finite(values) -> np.ndarray:
    """``values`` as floats with every non-finite entry replaced by NaN.

    Matplotlib leaves gaps at NaN and ignores them when it autoscales, while an
    infinite value would break the axis limits.
    """
    values = np.asarray(values, dtype=float)
    return np.where(np.isfinite(values), values, np.nan)


def finite_points(points: np.ndarray) -> np.ndarray:
    """The rows of ``points`` (n, 2) whose two coordinates are finite."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return points[np.isfinite(points).all(axis=1)]


def finite_range(values, fallback: tuple[float, float] = (0.0, 1.0)) -> tuple[float, float]:
    """``(min, max)`` of the finite entries of ``values``; ``fallback`` if there are none."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return fallback
    return float(values.min()), float(values.max())


def time_axis(ax: Axes, t: np.ndarray) -> None:
    """Label the time axis and fit it to ``[t[0], t[-1]]``."""
    ax.set_xlabel("t [s]")
    ax.set_xlim(float(t[0]), float(t[-1]))


# --------------------------------------------------------------------------- robot
def configuration(geometry: Geometry, k: int) -> dict[str, np.ndarray]:
    """The geometry of the ``k``-th configuration of a geometry of n configurations."""
    return {key: np.asarray(value, dtype=float).reshape(-1, 2)[k]
            for key, value in geometry.items()}


def draw_obstacles(ax: Axes, obstacles: Sequence[tuple[Sequence[float], float]]) -> None:
    """Draw keep-out disks ``(center, radius)`` as hatched red circles (gid ``"keep_out"``)."""
    for center, radius in obstacles:
        ax.add_patch(Circle(tuple(center), radius, facecolor=(0.85, 0.1, 0.1, 0.12),
                            edgecolor="C3", hatch="///", linewidth=1.0, zorder=0.5,
                            gid="keep_out"))


def film_strip(
    trajectory: Trajectory,
    times: Sequence[float] | np.ndarray,
    title: str,
    path: str | Path | None = None,
    *,
    trace_times: Sequence[float] | np.ndarray | None = None,
    title_color: str | None = None,
    obstacles: Sequence[tuple[Sequence[float], float]] = (),
    drawing,
) -> Figure:
    """Film strip of a motion, one panel per instant (at most 5 panels per row).

    Parameters
    ----------
    trajectory : Trajectory
        The motion; ``q`` is linear between its grid points.
    times : array_like
        Snapshot instants [s] inside the time grid, in panel order.
    title : str
        Suptitle of the figure.
    path : str or Path, optional
        Where to save the figure as a PNG.
    trace_times : array_like, optional
        Instants at which the traces are sampled (default: the grid points).
    title_color : str, optional
        Colour of the suptitle (default: the text colour).
    obstacles : sequence of (center, radius)
        Keep-out disks to draw.
    drawing : drawing strategy
        How to draw the robot
        (:func:`rollerblader_ocp.figures.robot_drawing.drawing_for`).

    Returns
    -------
    matplotlib.figure.Figure
        Panels with the same x/y limits [m] (every finite robot part over the whole
        motion fits) and equal aspect, titled ``"t = 0.31 s"``.  Each shows the robot
        at its instant with its body x axis (gid
        ``"body_x"``), a grey ghost of the robot at the start (gid ``"ghost"``), and
        up to that instant the platform-centre path (gid ``"centre_path"``, black)
        and the skate traces (gids ``"trace1"``, ``"trace2"``, grey); ``theta`` in the
        lower-left corner.  One legend below the panels explains the glyphs.  A
        configuration that is not finite is not drawn.
    """
    times = np.atleast_1d(np.asarray(times, dtype=float))
    if trace_times is None:
        t, q = trajectory.t, trajectory.q
    else:
        t = np.asarray(trace_times, dtype=float)
        q = trajectory.sample(t)
    geo = robot_geometry(trajectory.model, q)
    qs = trajectory.sample(times)
    now_all = robot_geometry(trajectory.model, qs)
    n = len(times)
    fig, (lo, hi), (nrows, ncols) = _strip_figure(drawing.extent(geo), n)
    ghost = configuration(geo, 0)
    for k, (tk, qk) in enumerate(zip(times, qs, strict=True)):
        ax = fig.add_subplot(nrows, ncols, k + 1)
        _strip_panel(ax, drawing, geo, t < tk, ghost, configuration(now_all, k),
                     float(qk[2]))
        draw_obstacles(ax, obstacles)
        left, bottom = k % ncols == 0, k + ncols >= n  # outer panels carry the axis labels
        ax.set(title=f"t = {tk:.3g} s", xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), aspect="equal",
               xlabel="x [m]" * bottom, ylabel="y [m]" * left)
        ax.tick_params(labelsize="small", labelleft=left, labelbottom=bottom)
        ax.grid(True, linewidth=0.4, alpha=0.5)
    fig.suptitle(title, color=title_color, wrap=True)  # a long title wraps, never clipped
    fig.legend(handles=_strip_legend(float(t[0]), drawing.labels, obstacles=bool(obstacles)),
               loc="outside lower center", ncols=3,
               frameon=False, fontsize="small")
    return save(fig, path)


def _strip_figure(extent: tuple[np.ndarray, np.ndarray], n: int):
    """Figure of :func:`film_strip` for ``n`` panels; the padded limits and the grid."""
    lo, hi = extent
    pad = 0.04 * float(np.max(hi - lo))
    lo, hi = lo - pad, hi + pad
    nrows = -(-n // 5)
    ncols = -(-n // nrows)
    width, ratio = 2.5, (hi[1] - lo[1]) / (hi[0] - lo[0])  # panel width [in], height / width
    fig = Figure(figsize=(ncols * width + 0.6, nrows * (width * ratio + 0.5) + 1.0),
                 layout="constrained")
    FigureCanvasAgg(fig)
    return fig, (lo, hi), (nrows, ncols)


def _strip_panel(ax: Axes, drawing, geo: Geometry, upto: np.ndarray, ghost: Geometry,
                 now: Geometry, theta: float, colour: str = "C0") -> None:
    """One panel of :func:`film_strip`: ghost, traces so far, robot, body axis, theta."""
    if drawing.drawable(ghost):
        artists = drawing.draw(ax, ghost, alpha=0.45, color=GREY, linewidth=1.0, zorder=1.0)
        for artist in artists:
            artist.set_gid("ghost")
    traces = [(key, f"trace{i + 1}", GREY, 0.7) for i, key in enumerate(drawing.traces)]
    for key, gid, col, lw in (*traces, ("centre", "centre_path", "k", 1.2)):
        xy = finite(np.vstack([geo[key][upto], now[key]]))
        ax.plot(xy[:, 0], xy[:, 1], "-", color=col, linewidth=lw, zorder=1.5, gid=gid)
    if drawing.drawable(now):
        drawing.draw(ax, now, color=colour, linewidth=1.3, zorder=3.0)
        reach = drawing.axis_length
        axis = np.vstack([now["centre"], now["centre"] + reach * now["heading"]])
        ax.plot(axis[:, 0], axis[:, 1], "-", color=colour, linewidth=0.9, zorder=3.05,
                gid="body_x")
    ax.text(0.03, 0.03, rf"$\theta$ = {round(theta, 2) + 0.0:.2f} rad",
            transform=ax.transAxes, fontsize="x-small")


def _strip_legend(t0: float, labels: Sequence[str], colour: str = "C0",
                  obstacles: bool = False) -> list:
    extra = [Patch(facecolor=(0.85, 0.1, 0.1, 0.12), edgecolor="C3", hatch="///",
                   label="keep-out disk")] if obstacles else []
    robot, bars, traces = labels
    centre = "body-centre path so far"
    return extra + [
        Line2D([], [], color=colour, linewidth=1.3, label=robot),
        Line2D([], [], color=colour, linewidth=0.9, marker=">", markersize=7,
               label="triangle and thin line = heading (body x axis)"),
        Line2D([], [], color=colour, linewidth=4.0, solid_capstyle="butt", label=bars),
        Line2D([], [], color=GREY, alpha=0.45, linewidth=1.0, label=f"robot at t = {t0:g} s"),
        Line2D([], [], color="k", linewidth=1.2, label=centre),
        Line2D([], [], color=GREY, linewidth=0.7, label=traces),
    ]


# --------------------------------------------------------------------------- shape
__all__ = [
    "DPI", "GREY", "Geometry", "configuration", "draw_obstacles", "film_strip", "finite",
    "finite_points", "finite_range", "new_figure", "save", "time_axis",
]
