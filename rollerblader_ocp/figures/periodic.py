"""Figures of a steady periodic gait over several periods (a :class:`PeriodicMotion`).

Same conventions as :mod:`rollerblader_ocp.figures.solution`: Agg figures, saved as PNG at
:data:`~rollerblader_ocp.figures.figure.DPI` when a path is given.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from rollerblader_ocp.figures.figure import (
    GREY,
    configuration,
    film_strip,
    finite_points,
    save,
)
from rollerblader_ocp.figures.robot_drawing import drawing_for
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.ocp.periods import PeriodicMotion

OPTIMUM, BASELINE = "C0", "C3"
MIN_SPAN_M, MIN_SPAN_RAD = 0.1, 0.5
"""Smallest ranges of the x and theta axes (a pose that barely moves stays flat)."""


def _num(value: float) -> str:
    """``value`` to 4 digits, 0 for round-off below 1e-9."""
    return "0" if abs(value) < 1e-9 else f"{value:.4g}"


def _period_starts(traj: Trajectory, periods: int) -> np.ndarray:
    return np.linspace(traj.t[0], traj.t[-1], periods + 1)


def _plan(ax: Axes, traj: Trajectory, periods: int, colour: str, label: str, lims) -> None:
    """Centre path, contact traces and the robot at every period start (the robot drawn
    by its model's drawing strategy, :func:`~rollerblader_ocp.figures.robot_drawing.
    drawing_for`)."""
    geo = traj.geometry()
    drawing = drawing_for(traj.model)
    for key, style in (*((k, ":") for k in drawing.traces), ("centre", "-")):
        pts = geo[key]
        ax.plot(pts[:, 0], pts[:, 1], style, color=colour if key == "centre" else GREY,
                linewidth=1.2 if key == "centre" else 0.8, gid=f"{label}_{key}")
    starts = traj.sample(_period_starts(traj, periods))
    snap = traj.geometry(starts)
    for k in range(len(starts)):
        alpha = 0.35 + 0.65 * k / max(1, len(starts) - 1)
        drawing.draw(ax, configuration(snap, k), alpha=alpha, color=colour, linewidth=1.0,
                     zorder=2.0 + k)
    (lo, hi) = lims
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), aspect="equal", xlabel="x [m]",
           ylabel="y [m]")
    ax.grid(True, linewidth=0.4, alpha=0.5)


def _limits(trajectories: list[Trajectory]):
    los, his = [], []
    for traj in trajectories:
        lo, hi = drawing_for(traj.model).extent(traj.geometry())
        los.append(lo)
        his.append(hi)
    lo, hi = np.min(los, axis=0), np.max(his, axis=0)
    pad = 0.05 * float(np.max(hi - lo))
    return lo - pad, hi + pad


def _progress(ax: Axes, motion: PeriodicMotion) -> None:
    """x(t) and theta(t) of both motions (theta on the right axis)."""
    right = ax.twinx()
    for traj, colour, name in _motions(motion):
        ax.plot(traj.t, traj.pose[:, 0], "-", color=colour, gid=f"{name}_x")
        right.plot(traj.t, traj.pose[:, 2], "--", color=colour, gid=f"{name}_theta")
    ax.set(xlabel="t [s]", ylabel="x [m] (solid)", xlim=(motion.optimum.t[0],
                                                            motion.optimum.t[-1]))
    right.set_ylabel(r"$\theta$ [rad] (dashed)")
    for axis, span in ((ax, MIN_SPAN_M), (right, MIN_SPAN_RAD)):  # no axis blown up on noise
        lo, hi = axis.get_ylim()
        if hi - lo < span:
            mid = 0.5 * (lo + hi)
            axis.set_ylim(mid - 0.5 * span, mid + 0.5 * span)
    for t in _period_starts(motion.optimum, motion.periods):
        ax.axvline(t, color=GREY, linewidth=0.5, alpha=0.6)
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.set_title("pose: the same stride per period", fontsize="medium")


def _motions(motion: PeriodicMotion):
    out = [(motion.optimum, OPTIMUM, "optimum")]
    if motion.baseline is not None:
        out.append((motion.baseline, BASELINE, "baseline"))
    return out


def _efforts(ax: Axes, motion: PeriodicMotion) -> None:
    """Cumulative effort of both motions, log scale, with the per-period values."""
    for traj, colour, name in _motions(motion):
        if name == "baseline" and motion.baseline_kind != "exact drive":
            _pinned_effort(ax, motion, colour)
            continue
        effort = motion.cumulative_effort(traj)
        per = effort[-1] / motion.periods
        ax.plot(traj.t[1:], effort[1:], color=colour, gid=f"{name}_effort",
                label=f"{name}: {per:.4g} per period")
    ax.set_yscale("log")
    ax.set(xlabel="t [s]", ylabel=r"$\int_0^t u^T W u\, dt$",
           xlim=(motion.optimum.t[0], motion.optimum.t[-1]))
    ax.grid(True, which="both", linewidth=0.4, alpha=0.5)
    ax.legend(fontsize="small", loc="lower right")
    ax.set_title("cumulative effort", fontsize="medium")


def _pinned_effort(ax: Axes, motion: PeriodicMotion, colour: str) -> None:
    """The baseline's quoted effort at the period ends, when driving it exactly diverges."""
    per = motion.baseline_effort
    if per is None or not np.isfinite(per):
        return
    ends = _period_starts(motion.optimum, motion.periods)[1:]
    ax.plot(ends, per * np.arange(1, motion.periods + 1), "o--", color=colour,
            gid="baseline_effort",
            label=f"baseline, {motion.baseline_kind}: {per:.4g} per period\n"
                  "(driven exactly: unbounded)")


def plot_periodic_comparison(motion: PeriodicMotion, name: str, ok: bool = True,
                             path: str | Path | None = None) -> Figure:
    """The optimal steady gait beside the baseline gait's steady cycle, over K periods.

    Parameters
    ----------
    motion : PeriodicMotion
        Both motions.
    name : str
        Problem name, for the title.
    ok : bool
        Solved and verified; otherwise the title says NOT VERIFIED in red.
    path : str or Path, optional
        Where to save the PNG.

    Returns
    -------
    matplotlib.figure.Figure
        Top: the plan view of each motion (centre path, contact traces dotted, the robot
        at every period start, later periods darker), same limits; without a baseline the
        optimum's plan view spans the row.  Bottom: x(t) and
        theta(t) of both, and their cumulative efforts (log scale) with the effort per
        period in the legend.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=(11.0, 8.0), layout="constrained")
    FigureCanvasAgg(fig)
    if motion.baseline is None:  # the optimum's plan view alone, across the top row
        grid = fig.add_gridspec(2, 2)
        plans = [fig.add_subplot(grid[0, :])]
        bottom = [fig.add_subplot(grid[1, k]) for k in range(2)]
    else:
        axes = fig.subplots(2, 2)
        plans, bottom = list(axes[0]), list(axes[1])
    trajs = [traj for traj, _, _ in _motions(motion)]
    lims = _limits(trajs)
    for ax, (traj, colour, label) in zip(plans, _motions(motion), strict=True):
        _plan(ax, traj, motion.periods, colour, label, lims)
        what = "optimum" if label == "optimum" else f"baseline {motion.baseline_gait}"
        ax.set_title(f"{what}: {motion.periods} periods", fontsize="medium", color=colour)
    _progress(bottom[0], motion)
    _efforts(bottom[1], motion)
    c_roll = motion.optimum.model.c_roll
    title = (f"{name}: steady periodic gait, {motion.periods} periods, "
             f"rolling resistance c_roll = {c_roll:g} N s/m")
    fig.suptitle(title if ok else f"{title}  [NOT VERIFIED]", color=None if ok else "red")
    handles = [Line2D([], [], color=OPTIMUM, label="optimum (re-simulated, same controls "
                      "every period)")]
    if motion.baseline is not None:
        what = ("baseline gait: motion driven exactly (its steady cycle under the same "
                "friction)")
        if motion.baseline_kind != "exact drive":
            what += f"; effort {motion.baseline_kind}"
        handles.append(Line2D([], [], color=BASELINE, label=what))
    traces = drawing_for(motion.optimum.model).labels[2].removesuffix(" so far")
    handles.append(Line2D([], [], color=GREY, linestyle=":", label=traces))
    fig.legend(handles=handles, loc="outside lower center", ncols=2, frameon=False,
               fontsize="small")
    return save(fig, path)


def plot_periods(motion: PeriodicMotion, name: str, path: str | Path | None = None) -> Figure:
    """Film strip of the optimum over K periods: every period start and middle.

    Returns
    -------
    matplotlib.figure.Figure
        :func:`rollerblader_ocp.figures.figure.film_strip` of :attr:`PeriodicMotion.optimum` at
        ``k T / 2`` (at most 10 panels, evenly spread when K > 4).
    """
    traj = motion.optimum
    count = min(2 * motion.periods + 1, 10)
    times = np.linspace(traj.t[0], traj.t[-1], count)
    pose = traj.pose
    dx, dy, dth = (float(v) for v in pose[-1] - pose[0])
    title = (f"{name}: {motion.periods} periods re-simulated, net dx = {_num(dx)} m, "
             f"dy = {_num(dy)} m, " + r"d$\theta$" + f" = {_num(dth)} rad")
    if not finite_points(traj.q[:, :2]).size:
        title += "  [not finite]"
    return film_strip(traj, times, title, path, drawing=drawing_for(traj.model))


def write_periodic_figures(motion: PeriodicMotion, name: str, ok: bool, outdir: str | Path,
                           strip: bool = False) -> list[Path]:
    """Write ``periodic.png`` and, with ``strip``, ``periods.png`` into ``outdir``."""
    outdir = Path(outdir)
    paths = [outdir / "periodic.png"]
    plot_periodic_comparison(motion, name, ok, paths[0])
    if strip:
        paths.append(outdir / "periods.png")
        plot_periods(motion, name, paths[1])
    return paths


__all__ = ["plot_periodic_comparison", "plot_periods", "write_periodic_figures"]
