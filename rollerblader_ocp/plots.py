"""Figures of the paper (Figs. 2-5) drawn from a driven-shape simulation.

All figures are built on :class:`matplotlib.figure.Figure` with an Agg canvas, so
nothing is registered with ``pyplot``, no window is ever opened and the module
works on headless machines whatever the configured backend.

Drawing conventions (paper, Section III and Fig. 1).  The configuration is
``q = (x, y, theta, gamma1, d1, gamma2, d2)``.  The platform centre is ``(x, y)``
and its heading (body x axis) is ``(cos theta, sin theta)``.  Leg 1 is jointed at
the body point ``(0, -b)``, leg 2 at ``(0, +b)``; the tip of leg ``i`` carries an
in-line skate fixed perpendicular to the leg, whose rolling direction is
``(cos(theta + gamma_i), sin(theta + gamma_i))``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon

from rollerblader_ocp.parameters import Parameters
from rollerblader_ocp.simulation import SimulationResult

PAPER_FORWARD_TIMES = (0.0, 0.05, 0.31, 0.46, 0.51, 0.76, 0.96, 1.0)
"""Snapshot instants of Fig. 2 (forward gait) [s]."""

PAPER_ROTARY_TIMES = (0.0, 0.085, 0.26, 0.41, 0.58, 0.68, 0.76, 0.91, 0.99)
"""Snapshot instants of Fig. 4 (rotary gait) [s]."""

DPI = 130
"""Resolution of the saved PNG files."""

SKATE_LENGTH = 0.06
"""Drawn length of each in-line skate [m] (the paper gives no value)."""

FIGURE_NAMES = ("snapshots", "path", "shape", "theta", "velocity")
"""Base names of the files written by :func:`write_simulation_figures`."""

_PLATFORM_HALF_LENGTH = 0.8  # platform half-length along body x, in units of b
_BODY_AXIS_LENGTH = 2.0  # drawn body x axis in the snapshots, in units of b
_TIME_TOL = 1e-9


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


def _geometry(q: np.ndarray, b: float) -> dict[str, np.ndarray]:
    """World-frame points and directions of the robot for ``q`` of shape (..., 7)."""
    q = np.asarray(q, dtype=float)
    x, y, th, g1, d1, g2, d2 = np.moveaxis(q, -1, 0)
    s, c = np.sin(th), np.cos(th)
    phi1, phi2 = th + g1, th + g2
    joint1 = np.stack([x + b * s, y - b * c], axis=-1)
    joint2 = np.stack([x - b * s, y + b * c], axis=-1)
    leg1 = np.stack([np.sin(phi1), -np.cos(phi1)], axis=-1)  # unit, joint -> tip
    leg2 = np.stack([-np.sin(phi2), np.cos(phi2)], axis=-1)
    return {
        "centre": np.stack([x, y], axis=-1),
        "heading": np.stack([c, s], axis=-1),
        "lateral": np.stack([-s, c], axis=-1),  # body y axis
        "joint1": joint1,
        "joint2": joint2,
        "tip1": joint1 + d1[..., None] * leg1,
        "tip2": joint2 + d2[..., None] * leg2,
        "roll1": np.stack([np.cos(phi1), np.sin(phi1)], axis=-1),
        "roll2": np.stack([np.cos(phi2), np.sin(phi2)], axis=-1),
    }


def _body_polygon(geo: dict[str, np.ndarray], points: Sequence[tuple[float, float]]) -> np.ndarray:
    """Map body-frame points to the world frame."""
    pts = np.asarray(points, dtype=float)
    return geo["centre"] + pts[:, :1] * geo["heading"] + pts[:, 1:] * geo["lateral"]


def draw_robot(
    ax: Axes,
    q: Sequence[float] | np.ndarray,
    params: Parameters,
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
    q : array_like, shape (7,)
        Configuration ``(x, y, theta, gamma1, d1, gamma2, d2)``.
    params : Parameters
        Physical parameters; only the joint offset ``b`` is used.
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
    ValueError
        If ``q`` does not have 7 finite entries or ``alpha`` is outside [0, 1].

    Notes
    -----
    The platform is a rectangle ``2 * 0.8 b`` long (body x) and ``2 b`` wide
    (body y), so the leg joints ``(0, -b)`` and ``(0, +b)`` lie on its long sides.
    Each skate segment is centred exactly on the leg tip given by the skate
    positions of Section III and is perpendicular to its leg.
    """
    q = np.asarray(q, dtype=float).ravel()
    if q.shape != (7,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q must have 7 finite entries, got {q!r}")
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be in [0, 1], got {alpha!r}")
    b = params.b
    geo = _geometry(q, b)
    a = _PLATFORM_HALF_LENGTH * b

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


def interpolate_state(result: SimulationResult, times: Sequence[float] | np.ndarray) -> np.ndarray:
    """Configurations ``q`` at the given instants, linearly interpolated on the grid.

    Parameters
    ----------
    result : SimulationResult
        Simulation to sample.
    times : array_like
        Instants [s] inside ``[result.t[0], result.t[-1]]``.

    Returns
    -------
    numpy.ndarray, shape (len(times), 7)
        ``(x, y, theta, gamma1, d1, gamma2, d2)`` at each instant.

    Raises
    ------
    ValueError
        If an instant lies outside the simulated interval.
    """
    return _interp(result.t, np.hstack([result.g, result.r]), times)


def _interp(t: np.ndarray, q: np.ndarray, times: Sequence[float] | np.ndarray) -> np.ndarray:
    """Rows of ``q`` (given on the grid ``t``) at ``times``, linear in between.

    Raises ``ValueError`` if an instant lies outside ``[t[0], t[-1]]``.
    """
    times = np.atleast_1d(np.asarray(times, dtype=float))
    t0, t1 = float(t[0]), float(t[-1])
    tol = _TIME_TOL * max(1.0, abs(t1))
    if np.any(~np.isfinite(times)) or np.any(times < t0 - tol) or np.any(times > t1 + tol):
        raise ValueError(f"times must lie in [{t0}, {t1}], got {times!r}")
    times = np.clip(times, t0, t1)
    return np.column_stack([np.interp(times, t, q[:, k]) for k in range(np.shape(q)[1])])


def snapshot_times(result: SimulationResult) -> np.ndarray:
    """Snapshot instants used by :func:`write_simulation_figures`.

    Parameters
    ----------
    result : SimulationResult
        Simulation to depict.

    Returns
    -------
    numpy.ndarray
        For a symmetric gait the instants of Fig. 2, for an anti-symmetric gait
        those of Fig. 4, in both cases restricted to the simulated interval and
        completed by the final time unless the last paper instant is already within
        2 % of the duration of it (e.g. 0.99 s for a 1 s run).  For any other gait,
        8 evenly spaced instants.
    """
    t0, t1 = float(result.t[0]), float(result.t[-1])
    kind = result.problem.gait.symmetry()
    if kind == "symmetric":
        base = PAPER_FORWARD_TIMES
    elif kind == "antisymmetric":
        base = PAPER_ROTARY_TIMES
    else:
        return np.linspace(t0, t1, 8)
    tol = _TIME_TOL * max(1.0, abs(t1))
    times = [t for t in base if t0 - tol <= t <= t1 + tol]
    if not times or t1 - times[-1] > 0.02 * (t1 - t0):
        times.append(t1)
    return np.clip(np.array(times, dtype=float), t0, t1)


# --------------------------------------------------------------------------- helpers
def _new_figure(figsize: tuple[float, float], nrows: int = 1) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, 1, sharex=nrows > 1, squeeze=False)[:, 0]
    return fig, axes


def _finish(fig: Figure, path: str | Path | None) -> Figure:
    """Save ``fig`` as a PNG when ``path`` is given (not managed by pyplot: nothing to close)."""
    if path is not None:
        fig.savefig(Path(path), dpi=DPI, format="png")
    return fig


def _min_span(ax: Axes, values: np.ndarray, span: float) -> None:
    """Give the y axis at least ``span`` of range, so round-off is not magnified."""
    values = np.asarray(values, dtype=float)
    lo, hi = float(np.min(values)), float(np.max(values))
    if hi - lo < span:
        mid = 0.5 * (hi + lo)
        ax.set_ylim(mid - 0.5 * span, mid + 0.5 * span)


def _time_mean(t: np.ndarray, v: np.ndarray) -> float:
    """Time average of ``v`` by the trapezoidal rule."""
    if t[-1] <= t[0]:
        return float(v[0])
    return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)) / (t[-1] - t[0]))


def _fmt(value: float, floor: float = 1e-12) -> str:
    """Format a value, flagging round-off level values as such."""
    if abs(value) < floor:
        return f"~0 ({value:.0e})"
    return f"{value:.4g}"


def _time_axis(ax: Axes, result: SimulationResult) -> None:
    ax.set_xlabel("t [s]")
    ax.set_xlim(float(result.t[0]), float(result.t[-1]))


def _film_strip(t: np.ndarray, q: np.ndarray, params: Parameters, times: np.ndarray, title: str,
                path: str | Path | None = None, *, title_color: str | None = None) -> Figure:
    """Film strip of the motion ``q`` (n, 7) on the grid ``t`` (n,), one panel per instant.

    Drawing of :func:`plot_snapshots` (which documents panels, gids and legend) and of
    :func:`rollerblader_ocp.ocp_plots.plot_motion`: ``q`` is linear between grid points,
    the ghost is ``q[0]``, the traces join the grid points before each instant, and
    ``title`` is the suptitle (in ``title_color``, default: the text colour).
    """
    t, q_all = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
    times = np.atleast_1d(np.asarray(times, dtype=float))
    qs, n = _interp(t, q_all, times), len(times)
    geo = _geometry(q_all, params.b)
    # Shared limits: every robot part over the whole run fits in every panel.
    reach, body = _BODY_AXIS_LENGTH * params.b, np.hypot(_PLATFORM_HALF_LENGTH, 1.0) * params.b
    pts = np.vstack([geo["centre"] - body, geo["centre"] + body,
                     geo["centre"] + reach * geo["heading"],
                     *(geo[f"tip{i}"] + s * SKATE_LENGTH for i in (1, 2) for s in (-0.5, 0.5))])
    pad = 0.04 * np.ptp(pts, axis=0).max()
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    nrows = -(-n // 5)
    ncols = -(-n // nrows)
    width, ratio = 2.5, (hi[1] - lo[1]) / (hi[0] - lo[0])  # panel width [in], height / width
    fig = Figure(figsize=(ncols * width + 0.6, nrows * (width * ratio + 0.5) + 1.0),
                 layout="constrained")
    FigureCanvasAgg(fig)
    colour, grey = "C0", "0.55"
    for k, (tk, q) in enumerate(zip(times, qs, strict=True)):
        ax = fig.add_subplot(nrows, ncols, k + 1)
        ghost = draw_robot(ax, q_all[0], params, alpha=0.45, color=grey, linewidth=1.0, zorder=1.0)
        for artist in (ghost.platform, ghost.heading, ghost.centre, *ghost.legs, *ghost.skates):
            artist.set_gid("ghost")
        upto, now = t < tk, _geometry(q, params.b)
        for key, gid, col, lw in (("tip1", "trace1", grey, 0.7), ("tip2", "trace2", grey, 0.7),
                                  ("centre", "centre_path", "k", 1.2)):
            xy = np.vstack([geo[key][upto], now[key]])
            ax.plot(xy[:, 0], xy[:, 1], "-", color=col, linewidth=lw, zorder=1.5, gid=gid)
        draw_robot(ax, q, params, color=colour, linewidth=1.3, zorder=3.0)
        axis = np.vstack([now["centre"], now["centre"] + reach * now["heading"]])
        ax.plot(axis[:, 0], axis[:, 1], "-", color=colour, linewidth=0.9, zorder=3.05, gid="body_x")
        ax.text(0.03, 0.03, rf"$\theta$ = {round(float(q[2]), 2) + 0.0:.2f} rad",
                transform=ax.transAxes, fontsize="x-small")
        left, bottom = k % ncols == 0, k + ncols >= n  # outer panels carry the axis labels
        ax.set(title=f"t = {tk:.3g} s", xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), aspect="equal",
               xlabel="x [m]" * bottom, ylabel="y [m]" * left)
        ax.tick_params(labelsize="small", labelleft=left, labelbottom=bottom)
        ax.grid(True, linewidth=0.4, alpha=0.5)
    fig.suptitle(title, color=title_color)
    handles = [
        Line2D([], [], color=colour, linewidth=1.3, label="robot: platform and legs"),
        Line2D([], [], color=colour, linewidth=0.9, marker=">", markersize=7,
               label="triangle and thin line = heading (body x axis)"),
        Line2D([], [], color=colour, linewidth=4.0, solid_capstyle="butt",
               label="thick bars = skates"),
        Line2D([], [], color=grey, alpha=0.45, linewidth=1.0, label=f"robot at t = {t[0]:g} s"),
        Line2D([], [], color="k", linewidth=1.2, label="platform-centre path so far"),
        Line2D([], [], color=grey, linewidth=0.7, label="skate traces so far"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=3, frameon=False,
               fontsize="small")
    return _finish(fig, path)


# --------------------------------------------------------------------------- figures
def plot_snapshots(
    result: SimulationResult,
    times: Sequence[float] | np.ndarray,
    path: str | Path | None = None,
) -> Figure:
    """Film strip of robot snapshots, one panel per instant (paper Figs. 2 and 4).

    Parameters
    ----------
    result : SimulationResult
        Simulation to depict.
    times : array_like
        Snapshot instants [s] inside the simulated interval, in panel order.
    path : str or Path, optional
        Where to save the figure as a PNG.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per instant (at most 5 per row) with the same x/y limits [m] and
        equal aspect.  Each panel, titled ``"t = 0.31 s"``, shows the robot at that
        instant (gids of :func:`draw_robot`) with its body x axis (gid
        ``"body_x"``), a grey ghost of the robot at the start (gid ``"ghost"``),
        and up to that instant the platform-centre path (gid ``"centre_path"``,
        black) and the skate traces (gids ``"trace1"``, ``"trace2"``, grey).  One
        legend below the panels explains the glyphs; each panel gives ``theta`` in
        its lower-left corner.

    Notes
    -----
    Because the skates roll without slipping, each drawn skate must be tangent
    to the grey trace of its own tip, which gives a visual check of the result.
    """
    times = np.atleast_1d(np.asarray(times, dtype=float))
    kind = result.problem.gait.symmetry()
    paper = kind is not None and np.array_equal(times, snapshot_times(result))
    title = f"{result.problem.name}: snapshots " + (
        f"at the paper's instants (cf. Fig. {2 if kind == 'symmetric' else 4})" if paper
        else "of the gait")
    return _film_strip(result.t, np.hstack([result.g, result.r]), result.problem.params, times,
                       title, path)


def plot_path(result: SimulationResult, path: str | Path | None = None) -> Figure:
    """Path of the platform centre in the plane (paper Fig. 3(a)).

    Parameters
    ----------
    result : SimulationResult
        Simulation to depict.
    path : str or Path, optional
        Where to save the figure as a PNG.

    Returns
    -------
    matplotlib.figure.Figure
        ``y`` against ``x`` with equal aspect, start and end markers and the net
        displacement in the title.  When the centre stays put (rotary gait) the
        view spans ``4 b`` around it instead of zooming on round-off.
    """
    x, y = result.g[:, 0], result.g[:, 1]
    fig, (ax,) = _new_figure((6.4, 4.2))
    ax.plot(x, y, "-", color="C0", linewidth=1.5, label="platform centre")
    ax.plot([x[0]], [y[0]], "o", color="C2", markersize=11, markerfacecolor="none",
            markeredgewidth=2.0, label=f"start, t = {result.t[0]:g} s")
    ax.plot([x[-1]], [y[-1]], "s", color="C3", markersize=7,
            label=f"end, t = {result.t[-1]:g} s")
    ax.set_aspect("equal", adjustable="datalim")
    span = max(float(np.ptp(x)), float(np.ptp(y)))
    if span < 1e-3:
        half = 2.0 * result.problem.params.b
        cx, cy = 0.5 * (x.min() + x.max()), 0.5 * (y.min() + y.max())
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(cx - half, cx + half)
        ax.set_ylim(cy - half, cy + half)
    else:
        ax.margins(0.08)
    dx, dy = float(x[-1] - x[0]), float(y[-1] - y[0])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.set_title(f"{result.problem.name}: path of the platform centre\n"
                 f"net displacement dx = {_fmt(dx)} m, dy = {_fmt(dy)} m")
    ax.legend(fontsize="small", loc="best")
    return _finish(fig, path)


def plot_shape(result: SimulationResult, path: str | Path | None = None) -> Figure:
    """Shape variables against time (paper Figs. 3(b) and 5(b)).

    Parameters
    ----------
    result : SimulationResult
        Simulation to depict.
    path : str or Path, optional
        Where to save the figure as a PNG.

    Returns
    -------
    matplotlib.figure.Figure
        Two rows sharing the time axis: ``gamma1, gamma2`` [rad] and ``d1, d2``
        [m].  Leg 2 is dashed so that coincident curves stay visible.
    """
    t, r = result.t, result.r
    fig, ax_g, ax_d = _shape_figure(t, r, markers=False)
    _time_axis(ax_d, result)
    ax_g.set_title(f"{result.problem.name}: shape variables (driven inputs, eq. 23)")
    return _finish(fig, path)


def _shape_figure(t: np.ndarray, r: np.ndarray, markers: bool):
    """Two rows sharing the time axis: gamma1, gamma2 [rad] and d1, d2 [m]; leg 2 dashed.

    ``r`` has columns ``(gamma1, d1, gamma2, d2)``; the lines carry gids ``"gamma1"`` etc.
    """
    fig, (ax_g, ax_d) = _new_figure((6.4, 5.0), nrows=2)
    for ax, (i1, i2), (n1, n2), unit in ((ax_g, (0, 2), ("gamma1", "gamma2"), "rad"),
                                          (ax_d, (1, 3), ("d1", "d2"), "m")):
        sym = "d" if n1.startswith("d") else r"\gamma"
        style1, style2 = ("o-", "s--") if markers else ("-", "--")
        ax.plot(t, r[:, i1], style1, color="C0", markersize=3, gid=n1, label=rf"${sym}_1$")
        ax.plot(t, r[:, i2], style2, color="C1", markersize=3, gid=n2, label=rf"${sym}_2$")
        ax.set_ylabel(rf"${sym}_1, {sym}_2$ [{unit}]")
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.legend(fontsize="small", loc="best")
    return fig, ax_g, ax_d


def plot_theta(result: SimulationResult, path: str | Path | None = None) -> Figure:
    """Platform orientation against time (paper Fig. 5(a)).

    Parameters
    ----------
    result : SimulationResult
        Simulation to depict.
    path : str or Path, optional
        Where to save the figure as a PNG.

    Returns
    -------
    matplotlib.figure.Figure
        ``theta(t)`` [rad] (unwrapped), with its final value in the title.
    """
    t, theta = result.t, result.g[:, 2]
    fig, (ax,) = _new_figure((6.4, 3.8))
    ax.plot(t, theta, "-", color="C0")
    ax.plot([t[-1]], [theta[-1]], "s", color="C3", markersize=6)
    _min_span(ax, theta, 0.2)
    ax.set_ylabel(r"$\theta$ [rad]")
    _time_axis(ax, result)
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.set_title(f"{result.problem.name}: platform orientation\n"
                 rf"$\theta$({t[-1]:g} s) = {_fmt(float(theta[-1]))} rad")
    return _finish(fig, path)


def plot_body_velocity(result: SimulationResult, path: str | Path | None = None) -> Figure:
    """Body velocity (eq. 5) and generalized momentum (eq. 13) against time.

    Parameters
    ----------
    result : SimulationResult
        Simulation to depict.
    path : str or Path, optional
        Where to save the figure as a PNG.

    Returns
    -------
    matplotlib.figure.Figure
        Three rows sharing the time axis: ``xi_x, xi_y`` [m/s] with the mean of
        ``xi_x`` dotted (the paper notes that ``xi_x`` is not constant for the
        forward gait), ``xi_theta`` [rad/s] with its mean dotted, and ``p``
        [kg m^2/s] with its largest magnitude in the legend.  Rows whose data are
        at round-off level are shown on a fixed minimum range.
    """
    t, xi, p = result.t, result.xi, result.p
    fig, (ax_v, ax_w, ax_p) = _new_figure((6.4, 6.6), nrows=3)
    ax_v.plot(t, xi[:, 0], "-", color="C0", label=r"$\xi_x$")
    ax_v.plot(t, xi[:, 1], "--", color="C1", label=r"$\xi_y$")
    mean_x, mean_w = _time_mean(t, xi[:, 0]), _time_mean(t, xi[:, 2])
    ax_v.axhline(mean_x, color="C0", linestyle=":", linewidth=1.0,
                 label=rf"time mean of $\xi_x$ = {_fmt(mean_x)} m/s")
    _min_span(ax_v, xi[:, :2], 0.1)
    ax_v.set_ylabel(r"$\xi_x, \xi_y$ [m/s]")
    ax_w.plot(t, xi[:, 2], "-", color="C2", label=r"$\xi_\theta$")
    ax_w.axhline(mean_w, color="C2", linestyle=":", linewidth=1.0,
                 label=rf"time mean of $\xi_\theta$ = {_fmt(mean_w)} rad/s")
    _min_span(ax_w, xi[:, 2], 1.0)
    ax_w.set_ylabel(r"$\xi_\theta$ [rad/s]")
    ax_p.plot(t, p, "-", color="C3", label=rf"$p$ (max $|p|$ = {np.max(np.abs(p)):.2g})")
    _min_span(ax_p, p, 1.0)
    ax_p.set_ylabel(r"$p$ [kg m$^2$/s]")
    for ax in (ax_v, ax_w, ax_p):
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.legend(fontsize="small", loc="best")
    _time_axis(ax_p, result)
    ax_v.set_title(f"{result.problem.name}: body velocity and generalized momentum")
    return _finish(fig, path)


def write_simulation_figures(result: SimulationResult, outdir: str | Path) -> list[Path]:
    """Write every figure of a simulation as PNG files.

    Parameters
    ----------
    result : SimulationResult
        Simulation to depict.
    outdir : str or Path
        Existing output directory.

    Returns
    -------
    list of Path
        ``snapshots.png`` (at :func:`snapshot_times`), ``path.png``,
        ``shape.png``, ``theta.png`` and ``velocity.png`` inside ``outdir``.

    Raises
    ------
    FileNotFoundError
        If ``outdir`` is not an existing directory.
    """
    outdir = Path(outdir)
    if not outdir.is_dir():
        raise FileNotFoundError(f"output directory {outdir} does not exist")
    paths = [outdir / f"{name}.png" for name in FIGURE_NAMES]
    plot_snapshots(result, snapshot_times(result), paths[0])
    plot_path(result, paths[1])
    plot_shape(result, paths[2])
    plot_theta(result, paths[3])
    plot_body_velocity(result, paths[4])
    return paths


__all__ = [
    "DPI", "FIGURE_NAMES", "PAPER_FORWARD_TIMES", "PAPER_ROTARY_TIMES", "SKATE_LENGTH",
    "RobotArtists", "draw_robot", "interpolate_state", "plot_body_velocity", "plot_path",
    "plot_shape", "plot_snapshots", "plot_theta", "snapshot_times", "write_simulation_figures",
]
