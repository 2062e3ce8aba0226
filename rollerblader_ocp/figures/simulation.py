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
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from rollerblader_ocp.core.layout import XI, Q
from rollerblader_ocp.figures.figure import (
    DPI,
    film_strip,
    finite,
    finite_range,
    new_figure,
    save,
    time_axis,
)
from rollerblader_ocp.figures.robot_drawing import described_shape_figure, drawing_for
from rollerblader_ocp.motion.simulation import SimulationResult
from rollerblader_ocp.motion.trajectory import TIME_TOL

PAPER_FORWARD_TIMES = (0.0, 0.05, 0.31, 0.46, 0.51, 0.76, 0.96, 1.0)
"""Snapshot instants of Fig. 2 (forward gait) [s]."""

PAPER_ROTARY_TIMES = (0.0, 0.085, 0.26, 0.41, 0.58, 0.68, 0.76, 0.91, 0.99)
"""Snapshot instants of Fig. 4 (rotary gait) [s]."""

FIGURE_NAMES = ("snapshots", "path", "shape", "theta", "velocity")
"""Base names of the files written by :func:`write_simulation_figures`."""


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
    InputError
        If an instant lies outside the simulated interval.
    """
    return result.trajectory.sample(times)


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
    tol = TIME_TOL * max(1.0, abs(t1))
    times = [t for t in base if t0 - tol <= t <= t1 + tol]
    if not times or t1 - times[-1] > 0.02 * (t1 - t0):
        times.append(t1)
    return np.clip(np.array(times, dtype=float), t0, t1)


# --------------------------------------------------------------------------- helpers
def _min_span(ax: Axes, values: np.ndarray, span: float) -> None:
    """Give the y axis at least ``span`` of range, so round-off is not magnified.

    Only finite values count; without any the axis spans ``span`` around 0.
    """
    lo, hi = finite_range(values, fallback=(0.0, 0.0))
    if hi - lo < span:
        mid = 0.5 * (hi + lo)
        ax.set_ylim(mid - 0.5 * span, mid + 0.5 * span)


def _time_mean(t: np.ndarray, v: np.ndarray) -> float:
    """Time average of ``v`` by the trapezoidal rule (NaN if ``v`` is not finite)."""
    if not np.isfinite(v).all():
        return float("nan")
    if t[-1] <= t[0]:
        return float(v[0])
    return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)) / (t[-1] - t[0]))


def _mean_line(ax: Axes, mean: float, colour: str, label: str) -> None:
    """A dotted horizontal line at ``mean``, unless it is not finite."""
    if np.isfinite(mean):
        ax.axhline(mean, color=colour, linestyle=":", linewidth=1.0, label=label)


def _mark_crossings(ax: Axes, result: SimulationResult) -> None:
    """Grey dotted vertical lines (gid ``"crossing"``) at the instants where the shape path
    crossed the constraints' singular set, one legend entry for all."""
    for k, (t, _) in enumerate(result.crossings):
        ax.axvline(t, color="0.45", linestyle=(0, (1, 2)), linewidth=1.0, gid="crossing",
                   label="singular set crossed (removable)" if k == 0 else None)


def _fmt(value: float, floor: float = 1e-12) -> str:
    """Format a value, flagging round-off level values as such."""
    if abs(value) < floor:
        return f"~0 ({value:.0e})"
    return f"{value:.4g}"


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
        The panels of :func:`rollerblader_ocp.figures.figure.film_strip`: one per instant
        (at most 5 per row) with the same x/y limits [m] and equal aspect, each
        titled ``"t = 0.31 s"`` and showing the robot (its description's drawing),
        its body x axis (gid ``"body_x"``), a grey ghost of the robot at the start
        (gid ``"ghost"``), and up to that instant the platform-centre path (gid
        ``"centre_path"``) and the skate traces (gids ``"trace1"``, ``"trace2"``).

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
    return film_strip(result.trajectory, times, title, path,
                      drawing=drawing_for(result.trajectory.model))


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
    x, y = finite(Q.take(result.trajectory.q, "position")).T
    fig, (ax,) = new_figure((6.4, 4.2))
    ax.plot(x, y, "-", color="C0", linewidth=1.5, label="body centre")
    ax.plot([x[0]], [y[0]], "o", color="C2", markersize=11, markerfacecolor="none",
            markeredgewidth=2.0, label=f"start, t = {result.t[0]:g} s")
    ax.plot([x[-1]], [y[-1]], "s", color="C3", markersize=7,
            label=f"end, t = {result.t[-1]:g} s")
    if result.crossings:
        at = Q.take(result.trajectory.sample([t for t, _ in result.crossings]), "position")
        ax.plot(at[:, 0], at[:, 1], "x", color="0.3", markersize=7, gid="crossing",
                label="singular set crossed (removable)")
    ax.set_aspect("equal", adjustable="datalim")
    (x0, x1), (y0, y1) = finite_range(x, (0.0, 0.0)), finite_range(y, (0.0, 0.0))
    if max(x1 - x0, y1 - y0) < 1e-3:
        half = max(result.problem.robot.box)  # the body's size
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(cx - half, cx + half)
        ax.set_ylim(cy - half, cy + half)
    else:
        ax.margins(0.08)
    dx, dy = float(x[-1] - x[0]), float(y[-1] - y[0])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.set_title(f"{result.problem.name}: path of the body centre\n"
                 f"net displacement dx = {_fmt(dx)} m, dy = {_fmt(dy)} m")
    ax.legend(fontsize="small", loc="best")
    return save(fig, path)


def plot_shape(result: SimulationResult, path: str | Path | None = None) -> Figure:
    """Joint coordinates against time (paper Figs. 3(b) and 5(b) for the paper's robot).

    Parameters
    ----------
    result : SimulationResult
        Simulation to depict.
    path : str or Path, optional
        Where to save the figure as a PNG.

    Returns
    -------
    matplotlib.figure.Figure
        One row per joint kind (angles [rad], lengths [m]) sharing the time axis
        (:func:`~rollerblader_ocp.figures.robot_drawing.described_shape_figure`), the
        coordinates as gids.
    """
    model = result.trajectory.model
    fig, axes = described_shape_figure(model, result.t, result.r)
    time_axis(axes[-1], result.t)
    undriven = result.problem.undriven_names
    what = "joint coordinates (driven, eq. 23)" if not undriven else (
        f"joint coordinates ({', '.join(undriven)} by the {result.problem.route} route)")
    axes[0].set_title(f"{result.problem.name}: {what}")
    if result.crossings:
        for ax in axes:
            _mark_crossings(ax, result)
            ax.legend(fontsize="small", loc="best")
    return save(fig, path)


def plot_theta(result: SimulationResult, path: str | Path | None = None) -> Figure:
    """Body orientation against time (paper Fig. 5(a)).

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
    t, theta = result.t, finite(Q.take(result.trajectory.q, "theta")[:, 0])
    fig, (ax,) = new_figure((6.4, 3.8))
    ax.plot(t, theta, "-", color="C0")
    ax.plot([t[-1]], [theta[-1]], "s", color="C3", markersize=6)
    if result.crossings:
        _mark_crossings(ax, result)
        ax.legend(fontsize="small", loc="best")
    _min_span(ax, theta, 0.2)
    ax.set_ylabel(r"$\theta$ [rad]")
    time_axis(ax, t)
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.set_title(f"{result.problem.name}: body orientation\n"
                 rf"$\theta$({t[-1]:g} s) = {_fmt(float(theta[-1]))} rad")
    return save(fig, path)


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
        [kg m^2/s] with its largest magnitude in the legend (reduced route only).  Rows
        whose data are at round-off level are shown on a fixed minimum range.
    """
    t, xi = result.t, finite(result.xi)
    (xi_x, xi_y), xi_th = XI.take(xi, "linear").T, XI.take(xi, "angular")[:, 0]
    momentum = result.p is not None
    fig, axes = new_figure((6.4, 6.6 if momentum else 4.6), nrows=3 if momentum else 2)
    ax_v, ax_w = axes[:2]
    ax_v.plot(t, xi_x, "-", color="C0", label=r"$\xi_x$")
    ax_v.plot(t, xi_y, "--", color="C1", label=r"$\xi_y$")
    mean_x, mean_w = _time_mean(t, xi_x), _time_mean(t, xi_th)
    _mean_line(ax_v, mean_x, "C0", rf"time mean of $\xi_x$ = {_fmt(mean_x)} m/s")
    _min_span(ax_v, XI.take(xi, "linear"), 0.1)
    ax_v.set_ylabel(r"$\xi_x, \xi_y$ [m/s]")
    ax_w.plot(t, xi_th, "-", color="C2", label=r"$\xi_\theta$")
    _mean_line(ax_w, mean_w, "C2", rf"time mean of $\xi_\theta$ = {_fmt(mean_w)} rad/s")
    _min_span(ax_w, xi_th, 1.0)
    ax_w.set_ylabel(r"$\xi_\theta$ [rad/s]")
    if momentum:
        p = finite(result.p)
        p_max = finite_range(np.abs(p), (np.nan, np.nan))[1]
        axes[2].plot(t, p, "-", color="C3", label=rf"$p$ (max $|p|$ = {p_max:.2g})")
        _min_span(axes[2], p, 1.0)
        axes[2].set_ylabel(r"$p$ [kg m$^2$/s]")
    for ax in axes:
        _mark_crossings(ax, result)
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.legend(fontsize="small", loc="best")
    time_axis(axes[-1], t)
    ax_v.set_title(f"{result.problem.name}: body velocity"
                   + (" and generalized momentum" if momentum else f" ({result.problem.route} "
                      "route)"))
    return save(fig, path)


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
        ``snapshots.png`` (at :func:`snapshot_times`), ``path.png``, ``shape.png`` (for a
        robot with joints), ``theta.png`` and ``velocity.png`` inside ``outdir``.

    Raises
    ------
    FileNotFoundError
        If ``outdir`` is not an existing directory.
    """
    outdir = Path(outdir)
    if not outdir.is_dir():
        raise FileNotFoundError(f"output directory {outdir} does not exist")
    names = [n for n in FIGURE_NAMES if n != "shape" or result.trajectory.model.robot.coordinates]
    paths = {name: outdir / f"{name}.png" for name in names}  # no shape without joints
    plot_snapshots(result, snapshot_times(result), paths["snapshots"])
    plot_path(result, paths["path"])
    if "shape" in paths:
        plot_shape(result, paths["shape"])
    plot_theta(result, paths["theta"])
    plot_body_velocity(result, paths["velocity"])
    return list(paths.values())


__all__ = [
    "DPI", "FIGURE_NAMES", "PAPER_FORWARD_TIMES", "PAPER_ROTARY_TIMES", "interpolate_state",
    "plot_body_velocity", "plot_path",
    "plot_shape", "plot_snapshots", "plot_theta", "snapshot_times", "write_simulation_figures",
]
