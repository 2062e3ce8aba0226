"""Figures and animation of an optimal motion (a :class:`MotionRecord`).

Same conventions as :mod:`rollerblader_ocp.figures.simulation` (helpers in
:mod:`rollerblader_ocp.figures.figure`): every figure is a :class:`matplotlib.figure.Figure` on
an Agg canvas (no ``pyplot``, no window), saved as a PNG at
:data:`~rollerblader_ocp.figures.figure.DPI` when a path is given.  The inputs
``u[k] = (tau_gamma1, f_d1, tau_gamma2, f_d2)`` are constant on ``[t_k, t_k+1)``.

Between the nodes the motion is the re-simulated one (``record.fine``, CVODES on a grid
10 times finer than the nodes) when the record has it; without it, ``q`` is linear
between the nodes.  Node markers stay at the optimised nodes.

A failed solve may carry NaN or inf in ``q`` or ``u``: the figures are still drawn,
with limits from the finite values, gaps at the others and no robot where its
configuration is not finite.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.figures.figure import (
    GREY,
    configuration,
    draw_obstacles,
    film_strip,
    finite,
    finite_points,
    new_figure,
    save,
    time_axis,
)
from rollerblader_ocp.figures.robot_drawing import (
    described_inputs_figure,
    described_shape_figure,
    drawing_for,
)
from rollerblader_ocp.motion.trajectory import Trajectory, robot_geometry

if TYPE_CHECKING:  # the figures only read attributes; no import of the solver at run time
    from rollerblader_ocp.ocp.solution import MotionRecord

SOLUTION_FIGURES = ("motion", "shape", "inputs", "effort", "convergence")
"""Base names of the PNG files written by :func:`write_solution_figures`."""

N_SNAPSHOTS = 6
"""Number of panels (robot snapshots) of :func:`plot_motion`."""

MAX_FRAMES = 120
"""Largest number of frames of :func:`write_animation`."""

_FAILED = "NOT VERIFIED / FAILED"
_SUBSTEPS = 8  # linear sub-samples per interval for the skate traces
_GIF_DPI = 80


# --------------------------------------------------------------------------- helpers
def fine_motion(record: MotionRecord) -> Trajectory | None:
    """The record's fine (re-simulated) motion if it has a finite one over the same horizon."""
    fine, traj = getattr(record, "fine", None), record.trajectory
    if fine is None or not fine.is_finite:
        return None
    tol = 1e-9 * max(1.0, abs(float(traj.t[-1])))
    same = abs(fine.t[0] - traj.t[0]) <= tol and abs(fine.t[-1] - traj.t[-1]) <= tol
    return fine if same else None


def _heading(record: MotionRecord, text: str) -> tuple[str, str | None]:
    """Title ``"<name>: <text>"`` and its colour: prefixed in red by the failure flag unless ok."""
    if record.ok:
        return f"{record.name}: {text}", None
    return f"{_FAILED}\n{record.name}: {text}", "red"


def _title(ax: Axes, record: MotionRecord, text: str) -> None:
    label, colour = _heading(record, text)
    ax.set_title(label, **({"color": colour} if colour else {}))


def _num(value: float) -> str:
    """Compact number: thousands separators for large values, round-off shown as ~0."""
    if value == 0.0:
        return "0"
    if abs(value) < 1e-12:
        return f"~0 ({value:.0e})"
    return f"{value:,.0f}" if 1e3 <= abs(value) < 1e9 else f"{value:.4g}"


def snapshot_instants(record: MotionRecord, count: int = N_SNAPSHOTS) -> np.ndarray:
    """The ``count`` evenly spaced snapshot instants of :func:`plot_motion`.

    Parameters
    ----------
    record : MotionRecord
        Motion to depict.
    count : int
        Number of instants (at least 2; the start and end of the horizon included).

    Returns
    -------
    numpy.ndarray
        ``linspace(t[0], t[-1], count)`` [s]; on a uniform grid of N intervals they
        are nodes when ``count - 1`` divides N.

    Raises
    ------
    InputError
        If ``count`` is below 2.
    """
    if count < 2:
        raise InputError(f"count must be at least 2, got {count!r}")
    t = record.trajectory.t
    return np.linspace(float(t[0]), float(t[-1]), count)


# --------------------------------------------------------------------------- figures
def plot_motion(record: MotionRecord, path: str | Path | None = None) -> Figure:
    """Film strip of the motion, one panel per instant of :func:`snapshot_instants`.

    Parameters
    ----------
    record : MotionRecord
        Motion to depict.
    path : str or Path, optional
        Where to save the figure as a PNG.

    Returns
    -------
    matplotlib.figure.Figure
        The panels of :func:`rollerblader_ocp.figures.figure.film_strip` (shared limits,
        equal aspect, robot, ghost at the start, centre path and skate traces so far,
        same gids as :func:`rollerblader_ocp.figures.simulation.plot_snapshots`).  The robots and
        the traces follow :func:`fine_motion` (every fine grid point) when there is one;
        otherwise ``q`` is linear between nodes and the traces are sampled
        :data:`_SUBSTEPS` times per interval.  The suptitle gives the net
        ``(dx, dy, dtheta)`` of the nodes and, in red, ``NOT VERIFIED / FAILED`` unless
        ``record.ok`` (then also the re-simulated net motion, which is what is drawn).
    """
    traj = record.trajectory
    t = traj.t
    fine = fine_motion(record)
    pose = traj.pose
    dx, dy, dth = (_num(float(v)) for v in pose[-1] - pose[0])
    text = f"motion over {t[-1] - t[0]:.3g} s, net dx = {dx} m, dy = {dy} m, d$\\theta$ = {dth} rad"
    if fine is not None and not record.ok:  # the robots drawn are the re-simulation's
        rx, ry, rth = (_num(float(v)) for v in fine.pose[-1] - fine.pose[0])
        text = (f"optimum's nodes: net dx = {dx} m, dy = {dy} m, d$\\theta$ = {dth} rad;\n"
                f"drawn, re-simulated: dx = {rx} m, dy = {ry} m, d$\\theta$ = {rth} rad")
    title, colour = _heading(record, text)
    drawing = drawing_for(traj.model)
    if fine is not None:
        return film_strip(fine, snapshot_instants(record), title, path, title_color=colour,
                          obstacles=record.obstacles, drawing=drawing)
    sub = t[:-1, None] + np.diff(t)[:, None] * np.linspace(0.0, 1.0, _SUBSTEPS, endpoint=False)
    dense = np.append(sub.ravel(), t[-1])  # smooth skate traces between the nodes
    return film_strip(traj, snapshot_instants(record), title, path, trace_times=dense,
                      title_color=colour, obstacles=record.obstacles, drawing=drawing)


def plot_shape_history(record: MotionRecord, path: str | Path | None = None) -> Figure:
    """Shape variables against time, with markers at the nodes.

    Parameters
    ----------
    record : MotionRecord
        Motion to depict.
    path : str or Path, optional
        Where to save the figure as a PNG.

    Returns
    -------
    matplotlib.figure.Figure
        Two rows sharing the time axis: ``gamma1, gamma2`` [rad] and ``d1, d2`` [m]
        (gids ``"gamma1"`` ...); leg 2 dashed.  With a :func:`fine_motion` the curves
        are the fine motion and the node markers separate (gids ``"gamma1_nodes"`` ...);
        otherwise the curves join the marked nodes.
    """
    traj = record.trajectory
    fine = fine_motion(record)
    motion = fine if fine is not None else traj
    fig, axes = described_shape_figure(traj.model, motion.t, motion.shape,
                                       nodes=(traj.t, traj.shape))
    time_axis(axes[-1], traj.t)
    _title(axes[0], record, "joint coordinates")
    return save(fig, path)


def plot_inputs(record: MotionRecord, path: str | Path | None = None) -> Figure:
    """Piecewise-constant inputs as step plots.

    Parameters
    ----------
    record : MotionRecord
        Motion to depict.
    path : str or Path, optional
        Where to save the figure as a PNG.

    Returns
    -------
    matplotlib.figure.Figure
        Rows: torques ``tau_gamma1, tau_gamma2`` [N m], forces ``f_d1, f_d2`` [N];
        each an ``ax.stairs`` StepPatch (edges ``t``, values ``u[:, j]``, gid its name;
        non-finite values are NaN, i.e. gaps).  Without inputs the rows are empty.
    """
    t, u = record.trajectory.t, record.trajectory.u
    model = record.trajectory.model
    u = np.full((len(t) - 1, model.u.numel()), np.nan) if u is None else u
    fig, axes = described_inputs_figure(model, t, u)
    time_axis(axes[-1], t)
    _title(axes[0], record, "inputs (constant on each interval)")
    return save(fig, path)


def plot_effort(record: MotionRecord, path: str | Path | None = None) -> Figure:
    r"""Effort :math:`\int u^T W u\,dt` of the optimum against the baseline gait's.

    Parameters
    ----------
    record : MotionRecord
        Motion to depict.
    path : str or Path, optional
        Where to save the figure as a PNG.

    Returns
    -------
    matplotlib.figure.Figure
        Labelled bars (gids ``"optimum"``, and ``"baseline"`` if ``record.baseline``
        has an ``"effort"``), the ratio and the baseline's note (default: the paper
        gait does not start or stop at rest) in the title; log axis if ratio > 20.
    """
    base = record.baseline or {}
    names, values, colours, gids = ["optimum"], [float(record.cost)], ["C0"], ["optimum"]
    if base.get("effort") is not None:
        dur = f", {base['duration_s']:g} s" if base.get("duration_s") is not None else ""
        names.insert(0, f"baseline\n{base.get('gait', 'gait')}{dur}")
        values.insert(0, float(base["effort"]))
        colours.insert(0, "C7")
        gids.insert(0, "baseline")
    fig, (ax,) = new_figure((6.4, 2.2 + 0.7 * len(values)))
    widths = [v if np.isfinite(v) else 0.0 for v in values]  # nan / inf: an empty bar
    bars = ax.barh(names, widths, color=colours, height=0.6)
    for patch, gid in zip(bars.patches, gids, strict=True):
        patch.set_gid(gid)
    ax.bar_label(bars, labels=[_num(v) for v in values], padding=3, fontsize="small")
    lines, log = ["effort"], False
    if len(values) == 2:
        ratio = values[0] / values[1] if values[1] != 0.0 else np.inf
        ratio = ratio if np.isfinite(values).all() else np.nan  # failed solve: no ratio
        lines[0] += f", baseline / optimum = {ratio:.3g}"
        log = bool(ratio > 20.0) and min(values) > 0.0
        note = base.get("note") or ("the paper gait does not start or stop at rest, "
                                    "so the comparison is indicative only")
        lines += textwrap.wrap(f"Note: {note}", 80)
    usable = [v for v in values if np.isfinite(v)]  # a failed solve may carry nan / inf
    if log and len(usable) == 2:  # bars start a decade below the smaller value: both visible
        ax.set_xscale("log")
        ax.set_xlim(min(usable) / 10.0, max(usable) * 4.0)
    else:
        ax.set_xlim(0.0, max([*usable, 1e-300]) * 1.18)
    ax.set_xlabel(r"$\int u^T W u\, dt$" + " (log scale)" * log)
    ax.grid(True, axis="x", linewidth=0.4, alpha=0.5)
    _title(ax, record, "\n".join(lines))
    ax.title.set_fontsize("small")
    return save(fig, path)


def _positive(values) -> np.ndarray:
    """``values`` with every entry that a log axis cannot show (<= 0, nan, inf) as NaN."""
    values = np.asarray(values, dtype=float)
    return np.where(np.isfinite(values) & (values > 0.0), values, np.nan)


def _convergence_series(ax_f: Axes, ax_i: Axes, history) -> str:
    """Draw the series of a non-empty history; the title text of the final iteration."""
    k = np.arange(len(history))
    last = int(k[-1])
    rows = ((ax_f, "objective", "objective", "C0", "-"),
            (ax_i, "inf_pr", "primal infeasibility inf_pr", "C3", "-"),
            (ax_i, "inf_du", "dual infeasibility inf_du", "C2", "--"),
            (ax_i, "mu", r"barrier parameter $\mu$", "0.5", ":"))
    shown_any = {ax_f: False, ax_i: False}
    for ax, name, label, colour, style in rows:
        values = _positive(getattr(history, name))
        shown_any[ax] |= bool(np.isfinite(values).any())
        ax.plot(k, values, style, color=colour, linewidth=1.2, gid=name, label=label)
        ax.plot([last], values[-1:], "o", color=colour, markersize=5, gid=f"{name}_final")
    for ax in (ax_f, ax_i):
        if not shown_any[ax]:  # nothing a log axis can show: fixed limits, no warning
            ax.set_ylim(1e-10, 1.0)
        ax.set_xlim(0.0, 1.04 * max(last, 1) + 0.5)  # the final-iteration line visible
        ax.axvline(last, color="k", linewidth=0.8, linestyle="-.", gid="final",
                   label=f"final iteration {last}" if ax is ax_f else None)
    return (f"final iteration {last}: objective {_num(history.objective[-1])}, "
            f"inf_pr {history.inf_pr[-1]:.2g}, inf_du {history.inf_du[-1]:.2g}")


def plot_convergence(record: MotionRecord, path: str | Path | None = None) -> Figure:
    """Ipopt's convergence: objective and infeasibilities against the iteration.

    Parameters
    ----------
    record : MotionRecord
        Motion whose ``history`` (an :class:`~rollerblader_ocp.ocp.history.IterationHistory`
        or None) to depict.
    path : str or Path, optional
        Where to save the figure as a PNG.

    Returns
    -------
    matplotlib.figure.Figure
        Two rows sharing the iteration axis, both with a log y axis: the objective (gid
        ``"objective"``) above the primal and dual infeasibilities (gids ``"inf_pr"``,
        ``"inf_du"``) and the barrier parameter (gid ``"mu"``).  A vertical line (gid
        ``"final"``) and markers (gids ``"<name>_final"``) mark the final iteration,
        whose values the title gives.  Values a log axis cannot show (zero, NaN) leave
        gaps.  Without a history the axes are empty and the title says so.
    """
    history = getattr(record, "history", None)
    fig, (ax_f, ax_i) = new_figure((6.4, 5.0), nrows=2)
    if history is not None and len(history) > 0:
        text = _convergence_series(ax_f, ax_i, history)
    else:
        text = "no iteration history recorded"
        for ax in (ax_f, ax_i):
            ax.set(xlim=(0.0, 1.0), ylim=(1e-10, 1.0))
    for ax, ylabel in ((ax_f, "objective"), (ax_i, "infeasibility, $\\mu$")):
        ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="major", linewidth=0.4, alpha=0.5)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="small", loc="best")
    ax_i.set_xlabel("Ipopt iteration")
    _title(ax_f, record, f"Ipopt convergence\n{text}")
    ax_f.title.set_fontsize("small")
    return save(fig, path)


# --------------------------------------------------------------------------- animation
def _animation_axes(record: MotionRecord, geo: dict[str, np.ndarray], drawing):
    """Figure, canvas and axes of :func:`write_animation`, fitted to every finite frame."""
    reach = drawing.reach  # body and heading around the centre
    centre, tips = geo["centre"], tuple(geo[key] for key in drawing.traces)
    length = drawing.contact_length
    pts = finite_points(np.vstack([centre - reach, centre + reach,
                                   *(s + k * length for s in tips for k in (-1.0, 1.0))]))
    if len(pts) == 0:  # nothing finite to draw: a box around the origin
        pts = np.array([[-reach, -reach], [reach, reach]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05 * float(np.max(hi - lo))
    ratio = float(np.clip((hi[1] - lo[1]) / (hi[0] - lo[0]), 0.4, 1.6))  # height / width
    fig = Figure(figsize=(5.0, 0.9 + 4.2 * ratio), dpi=_GIF_DPI, layout="constrained")
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set(xlim=(lo[0] - pad, hi[0] + pad), ylim=(lo[1] - pad, hi[1] + pad), aspect="equal",
           xlabel="x [m]", ylabel="y [m]")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    draw_obstacles(ax, record.obstacles)
    _title(ax, record, "motion")
    return fig, canvas, ax


def _frames(record: MotionRecord, fps: int):
    """Frame times, their geometry and the trace geometry (with its times) of an animation."""
    traj = record.trajectory
    t0, t1 = float(traj.t[0]), float(traj.t[-1])
    n = int(np.clip(round(fps * (t1 - t0)) + 1, 2, MAX_FRAMES))
    times = np.linspace(t0, t1, n)
    fine = fine_motion(record)
    motion = fine if fine is not None else traj
    geo = robot_geometry(traj.model, motion.sample(times))
    if motion is traj:  # no fine motion: the traces join the frames
        return times, geo, times, geo
    return times, geo, motion.t, robot_geometry(traj.model, motion.q)


def write_animation(record: MotionRecord, path: str | Path, fps: int = 20) -> Path:
    """Write a GIF of the robot moving.

    Parameters
    ----------
    record : MotionRecord
        Motion to animate.
    path : str or Path
        Output ``.gif`` file.
    fps : int
        Wanted frame rate: ``fps * T + 1`` frames (2 to :data:`MAX_FRAMES`), played in
        real time.  The frames sample :func:`fine_motion` (and the traces follow its
        every grid point) when there is one, else ``q`` linear between nodes.

    Returns
    -------
    Path
        ``path``.  Frames whose configuration is not finite show no robot.
    """
    traj = record.trajectory
    times, geo, trace_t, trace_geo = _frames(record, fps)
    n = len(times)
    drawing = drawing_for(traj.model)
    both = {key: np.vstack([geo[key], trace_geo[key]]) for key in geo}
    fig, canvas, ax = _animation_axes(record, both, drawing)
    keys = (*drawing.traces, "centre")
    traces = [ax.plot([], [], "-", color=c, linewidth=w, animated=True)[0]
              for c, w in [(GREY, 0.8)] * len(drawing.traces) + [("k", 1.0)]]
    paths = [finite(trace_geo[key]) for key in keys]
    label = ax.text(0.02, 0.96, "", transform=ax.transAxes, va="top", animated=True)
    # Blitting: the static part (axes, ticks, title) is rendered once, each frame only
    # draws the moving artists over it (a full redraw per frame is ~20 times slower).
    canvas.draw()
    fig.set_layout_engine("none")
    background = canvas.copy_from_bbox(fig.bbox)
    tol = 1e-9 * max(1.0, abs(float(times[-1])))
    images = []
    for i in range(n):
        canvas.restore_region(background)
        now = configuration(geo, i)
        upto = trace_t <= times[i] + tol
        for line, xy, key in zip(traces, paths, keys, strict=True):
            xy = np.vstack([xy[upto], finite(now[key])])  # the trace ends at the robot
            line.set_data(xy[:, 0], xy[:, 1])
            ax.draw_artist(line)
        if drawing.drawable(now):
            for artist in drawing.draw(ax, now, color="C0", linewidth=1.3):
                ax.draw_artist(artist)
                artist.remove()
        label.set_text(f"t = {times[i]:.2f} s")
        ax.draw_artist(label)
        images.append(Image.fromarray(np.array(canvas.buffer_rgba())[..., :3]))
    path = Path(path)
    duration_ms = 1000.0 * (times[-1] - times[0]) / (n - 1)  # real-time playback
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=max(20, round(duration_ms)), loop=0)
    return path


def write_solution_figures(
    record: MotionRecord, outdir: str | Path, animation: bool = True
) -> list[Path]:
    """Write every figure of a solved motion.

    Parameters
    ----------
    record : MotionRecord
        Motion to depict.
    outdir : str or Path
        Existing output directory.
    animation : bool
        Also write ``motion.gif``.

    Returns
    -------
    list of Path
        ``motion.png``, ``shape.png``, ``inputs.png``, ``effort.png``,
        ``convergence.png`` [, ``motion.gif``].

    Raises
    ------
    FileNotFoundError
        If ``outdir`` is not an existing directory.
    """
    outdir = Path(outdir)
    if not outdir.is_dir():
        raise FileNotFoundError(f"output directory {outdir} does not exist")
    paths = [outdir / f"{name}.png" for name in SOLUTION_FIGURES]
    plots = (plot_motion, plot_shape_history, plot_inputs, plot_effort, plot_convergence)
    for plot, p in zip(plots, paths, strict=True):
        plot(record, p)
    if animation:
        paths.append(write_animation(record, outdir / "motion.gif"))
    return paths


__all__ = [
    "MAX_FRAMES", "N_SNAPSHOTS", "SOLUTION_FIGURES", "fine_motion", "plot_convergence",
    "plot_effort", "plot_inputs", "plot_motion", "plot_shape_history", "snapshot_instants",
    "write_animation", "write_solution_figures",
]
