"""Drawing helpers shared by the simulation figures and the solution figures.

Every figure is a :class:`matplotlib.figure.Figure` on an Agg canvas, so nothing is
registered with ``pyplot``, no window is ever opened and the figures can be drawn on
headless machines whatever the configured backend.

The robot is drawn from its *drawing geometry*, the points and directions computed by
the model's :attr:`~rollerblader_ocp.paper.oracle.FullModel.drawing_geometry` Function
(see :func:`rollerblader_ocp.motion.trajectory.robot_geometry`): the platform centre ``(x, y)``
with the body x axis ``(cos theta, sin theta)`` (``heading``) and y axis (``lateral``),
the leg joints at the body points ``(0, -b)`` (leg 1) and ``(0, +b)`` (leg 2), the leg
tips ``tip1``, ``tip2`` (the skate positions) and the rolling directions
``(cos(theta + gamma_i), sin(theta + gamma_i))`` of the in-line skates, which are
fixed perpendicular to their legs.

A failed solve may carry NaN or inf: the axis limits are computed from finite values
only (with a fallback when there are none), and configurations that are not finite
are not drawn.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.layout import R
from rollerblader_ocp.motion.trajectory import Trajectory, robot_geometry

Geometry = Mapping[str, np.ndarray]
"""Drawing geometry: arrays keyed as the outputs of ``FullModel.drawing_geometry``."""

GEOMETRY_KEYS = ("centre", "heading", "lateral", "joint1", "joint2", "tip1", "tip2", "roll1",
                 "roll2")
"""Keys of a :data:`Geometry`."""

DPI = 130
"""Resolution of the saved PNG files."""

SKATE_LENGTH = 0.06
"""Drawn length of each in-line skate [m] (the paper gives no value)."""

PLATFORM_HALF_LENGTH = 0.8
"""Half-length of the drawn platform along the body x axis, in units of ``b``."""

BODY_AXIS_LENGTH = 2.0
"""Drawn length of the body x axis in the film strips, in units of ``b``."""

GREY = "0.55"
"""Colour of the ghost robot and of the skate traces."""


@dataclass(frozen=True)
class RobotArtists:
    """The artists drawn by :func:`draw_robot` for one snapshot.

    Attributes
    ----------
    platform : matplotlib.patches.Polygon
        Rectangle of the central platform (joints on its long sides).
    heading : matplotlib.patches.Polygon
        Triangle at the front of the platform, pointing along the body x axis.
    centre : matplotlib.lines.Line2D
        Marker at the platform centre ``(x, y)``.
    legs : tuple of Line2D
        Leg 1 and leg 2, each from its joint to its tip.
    skates : tuple of Line2D
        Skate 1 and skate 2: segments of length ``skate_length`` centred on the
        leg tips, along the rolling directions.
    """

    platform: Polygon
    heading: Polygon
    centre: Line2D
    legs: tuple[Line2D, Line2D]
    skates: tuple[Line2D, Line2D]

    def all(self) -> tuple[Artist, ...]:
        """Every artist, in drawing order: platform, heading, centre, legs, skates."""
        return (self.platform, self.heading, self.centre, *self.legs, *self.skates)


class PaperDrawing:
    """How figures draw the paper's robot: :func:`draw_robot` with the platform of size b.

    A drawing strategy: :func:`film_strip` and the animations call :meth:`draw`,
    :meth:`extent` and :meth:`drawable` and trace the points named :attr:`traces`; a
    described robot has its own (:class:`rollerblader_ocp.figures.robot_drawing.DescribedDrawing`).

    Parameters
    ----------
    b : float
        Joint offset [m] (``model.params.b``).
    """

    traces = ("tip1", "tip2")
    labels = ("robot: platform and legs", "thick bars = skates", "skate traces so far")

    def __init__(self, b: float) -> None:
        self.b = b
        self.axis_length = BODY_AXIS_LENGTH * b
        self.reach = 1.5 * b
        self.contact_length = SKATE_LENGTH

    def draw(self, ax: Axes, geometry: Geometry, alpha: float = 1.0, color="C0", *,
             linewidth: float = 1.5, zorder: float = 2.0) -> tuple[Artist, ...]:
        """Draw one configuration; the artists added (see :func:`draw_robot`)."""
        return draw_robot(ax, geometry, self.b, alpha, color, linewidth=linewidth,
                          zorder=zorder).all()

    def extent(self, geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
        """Corners of every drawn part of the finite rows (:func:`robot_extent`)."""
        return robot_extent(geometry, self.b)

    def drawable(self, geometry: Geometry) -> bool:
        """Whether one configuration is finite (:func:`is_drawable`)."""
        return is_drawable(geometry)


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


def is_drawable(geometry: Geometry) -> bool:
    """Whether every point and direction of ``geometry`` is finite."""
    return all(bool(np.isfinite(np.asarray(geometry[key], dtype=float)).all())
               for key in GEOMETRY_KEYS)


def _body_polygon(geo: Geometry, points: Sequence[tuple[float, float]]) -> np.ndarray:
    """Map body-frame points to the world frame."""
    pts = np.asarray(points, dtype=float)
    return geo["centre"] + pts[:, :1] * geo["heading"] + pts[:, 1:] * geo["lateral"]


def _checked(geometry: Geometry, alpha: float) -> dict[str, np.ndarray]:
    missing = [key for key in GEOMETRY_KEYS if key not in geometry]
    if missing:
        raise InputError(f"robot geometry lacks {', '.join(missing)}")
    geo = {key: np.asarray(geometry[key], dtype=float).ravel() for key in GEOMETRY_KEYS}
    if any(v.shape != (2,) for v in geo.values()):
        raise InputError("robot geometry must hold one configuration (2-vectors)")
    if not is_drawable(geo):
        raise InputError("robot geometry is not finite: the configuration cannot be drawn")
    if not 0.0 <= alpha <= 1.0:
        raise InputError(f"alpha must be in [0, 1], got {alpha!r}")
    return geo


def draw_robot(
    ax: Axes,
    geometry: Geometry,
    b: float,
    alpha: float = 1.0,
    color: str | tuple[float, ...] = "C0",
    *,
    linewidth: float = 1.5,
    skate_length: float = SKATE_LENGTH,
    zorder: float = 2.0,
) -> RobotArtists:
    """Draw one snapshot of the ROLLERBLADER.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes (world coordinates in metres).
    geometry : mapping
        Drawing geometry of one configuration (each value a 2-vector), for example
        ``robot_geometry(model, q)`` or :func:`configuration` of a trajectory's.
    b : float
        Joint offset [m] (``model.params.b``): the size of the platform.
    alpha : float
        Opacity of the snapshot, in [0, 1].
    color : matplotlib colour
        Colour of every part of the snapshot.
    linewidth : float
        Line width of the legs and platform outline; the skates are drawn 2.5
        times thicker.
    skate_length : float
        Drawn length of each skate [m].
    zorder : float
        Drawing order; later snapshots should get larger values.

    Returns
    -------
    RobotArtists
        The artists added to ``ax``.  Their ``gid`` are ``"platform"``,
        ``"heading"``, ``"centre"``, ``"leg1"``, ``"leg2"``, ``"skate1"`` and
        ``"skate2"``.

    Raises
    ------
    InputError
        If the geometry lacks a key, holds more than one configuration or a
        non-finite value, or if ``alpha`` is outside [0, 1].

    Notes
    -----
    The platform is a rectangle ``2 * 0.8 b`` long (body x) and ``2 b`` wide
    (body y), so the leg joints ``(0, -b)`` and ``(0, +b)`` lie on its long sides.
    Each skate segment is centred exactly on the leg tip (the model's skate
    position) along its rolling direction, perpendicular to the leg.
    """
    geo = _checked(geometry, alpha)
    platform, heading, centre = _draw_platform(ax, geo, b, alpha, color, linewidth, zorder)
    legs, skates = [], []
    for i in (1, 2):
        joint, tip, roll = geo[f"joint{i}"], geo[f"tip{i}"], geo[f"roll{i}"]
        leg = Line2D(
            [joint[0], tip[0]], [joint[1], tip[1]], color=color, alpha=alpha,
            linewidth=linewidth, solid_capstyle="round", zorder=zorder + 0.2, gid=f"leg{i}",
        )
        ends = np.array([tip - 0.5 * skate_length * roll, tip + 0.5 * skate_length * roll])
        skate = Line2D(
            ends[:, 0], ends[:, 1], color=color, alpha=alpha, linewidth=2.5 * linewidth,
            solid_capstyle="butt", zorder=zorder + 0.3, gid=f"skate{i}",
        )
        legs.append(ax.add_line(leg))
        skates.append(ax.add_line(skate))
    return RobotArtists(platform, heading, centre, (legs[0], legs[1]), (skates[0], skates[1]))


def _draw_platform(ax: Axes, geo: Geometry, b: float, alpha: float, color, linewidth: float,
                   zorder: float) -> tuple[Polygon, Polygon, Line2D]:
    """Platform rectangle, heading triangle and centre marker of :func:`draw_robot`."""
    a = PLATFORM_HALF_LENGTH * b
    body = _body_polygon(geo, [(a, b), (-a, b), (-a, -b), (a, -b)])
    platform = ax.add_patch(Polygon(
        body, closed=True, facecolor=mpl.colors.to_rgba(color, 0.08 * alpha),
        edgecolor=mpl.colors.to_rgba(color, alpha), linewidth=linewidth, zorder=zorder,
        gid="platform",
    ))
    tri = _body_polygon(geo, [(a, 0.35 * b), (a, -0.35 * b), (a + 0.6 * b, 0.0)])
    heading = ax.add_patch(Polygon(
        tri, closed=True, facecolor=color, edgecolor=color, linewidth=0.5 * linewidth,
        alpha=alpha, zorder=zorder + 0.1, gid="heading",
    ))
    centre = Line2D(
        [geo["centre"][0]], [geo["centre"][1]], marker="o", markersize=2.0 + linewidth,
        color=color, alpha=alpha, linestyle="none", zorder=zorder + 0.1, gid="centre",
    )
    ax.add_line(centre)
    return platform, heading, centre


def robot_extent(geometry: Geometry, b: float) -> tuple[np.ndarray, np.ndarray]:
    """Lower-left and upper-right corners of every drawn robot part of the finite rows.

    Covers the platform, the body x axis of :data:`BODY_AXIS_LENGTH` and the skates of
    :data:`SKATE_LENGTH`.  Without any finite configuration the box spans ``4 b``
    around the origin.
    """
    reach, body = BODY_AXIS_LENGTH * b, np.hypot(PLATFORM_HALF_LENGTH, 1.0) * b
    centre = np.asarray(geometry["centre"], dtype=float).reshape(-1, 2)
    heading = np.asarray(geometry["heading"], dtype=float).reshape(-1, 2)
    tips = [np.asarray(geometry[f"tip{i}"], dtype=float).reshape(-1, 2) for i in (1, 2)]
    pts = finite_points(np.vstack([centre - body, centre + body, centre + reach * heading,
                                   *(tip + s * SKATE_LENGTH for tip in tips for s in (-0.5, 0.5))]))
    if len(pts) == 0:
        return np.full(2, -2.0 * b), np.full(2, 2.0 * b)
    return pts.min(axis=0), pts.max(axis=0)


# --------------------------------------------------------------------------- film strip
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
    drawing=None,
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
    drawing : drawing strategy, optional
        How to draw the robot (default: :class:`PaperDrawing` of the model's ``b``).

    Returns
    -------
    matplotlib.figure.Figure
        Panels with the same x/y limits [m] (every finite robot part over the whole
        motion fits) and equal aspect, titled ``"t = 0.31 s"``.  Each shows the robot
        at its instant (gids of :func:`draw_robot`) with its body x axis (gid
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
    drawing = drawing if drawing is not None else PaperDrawing(trajectory.model.params.b)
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
    fig.legend(handles=_strip_legend(float(t[0]), obstacles=bool(obstacles),
                                     labels=drawing.labels),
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


def _strip_legend(t0: float, colour: str = "C0", obstacles: bool = False,
                  labels: Sequence[str] = PaperDrawing.labels) -> list:
    extra = [Patch(facecolor=(0.85, 0.1, 0.1, 0.12), edgecolor="C3", hatch="///",
                   label="keep-out disk")] if obstacles else []
    robot, bars, traces = labels
    centre = "platform-centre path so far" if robot == PaperDrawing.labels[0] else \
        "body-centre path so far"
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
def shape_figure(t: np.ndarray, r: np.ndarray, markers: bool,
                 nodes: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[Figure, Axes, Axes]:
    """Shape variables against time: ``gamma1, gamma2`` [rad] above ``d1, d2`` [m].

    Parameters
    ----------
    t : (n,) array
        Times [s].
    r : (n, 4) array
        Shape, in the order of :data:`rollerblader_ocp.core.layout.R`.
    markers : bool
        Mark the samples (circles for leg 1, squares for leg 2).
    nodes : tuple of arrays, optional
        ``(t_nodes, r_nodes)``: draw ``(t, r)`` as plain curves (a fine motion) and mark
        these points instead (gids ``"gamma1_nodes"`` ...); ``markers`` is then ignored.

    Returns
    -------
    tuple
        The figure and its two axes (sharing the time axis).  Leg 2 is dashed so that
        coincident curves stay visible; the lines carry gids ``"gamma1"``, ``"gamma2"``,
        ``"d1"``, ``"d2"``.  Non-finite values leave gaps.
    """
    fig, (ax_g, ax_d) = new_figure((6.4, 5.0), nrows=2)
    r = finite(r)
    for ax, group, sym, unit in ((ax_g, "gamma", r"\gamma", "rad"), (ax_d, "d", "d", "m")):
        handles = []
        for i, name, colour, style, mark in zip(R.index(group), R.group_names(group),
                                                ("C0", "C1"), ("-", "--"), ("o", "s"),
                                                strict=True):
            label = rf"${sym}_{name[-1]}$"
            with_marks = markers and nodes is None
            ax.plot(t, r[:, i], style, marker=mark if with_marks else None, color=colour,
                    markersize=3, gid=name)
            if nodes is not None:
                ax.plot(nodes[0], finite(nodes[1])[:, i], linestyle="none", marker=mark,
                        color=colour, markersize=3, gid=f"{name}_nodes")
            handles.append(Line2D([], [], linestyle=style, color=colour, markersize=3,
                                  marker=mark if (markers or nodes is not None) else None,
                                  label=label))
        ax.set_ylabel(rf"${sym}_1, {sym}_2$ [{unit}]")
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.legend(handles=handles, fontsize="small", loc="best")
    return fig, ax_g, ax_d


__all__ = [
    "BODY_AXIS_LENGTH", "DPI", "GEOMETRY_KEYS", "GREY", "PLATFORM_HALF_LENGTH", "SKATE_LENGTH",
    "Geometry", "PaperDrawing", "RobotArtists", "configuration", "draw_robot", "film_strip",
    "finite", "finite_points", "finite_range", "is_drawable", "new_figure", "robot_extent", "save",
    "shape_figure", "time_axis",
]
