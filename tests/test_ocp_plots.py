"""Tests of the figures and animation of an optimal motion (rollerblader_ocp.figures.solution)."""

from __future__ import annotations

import dataclasses
import struct
import warnings

import matplotlib as mpl
import numpy as np
import pytest
from matplotlib.patches import StepPatch
from PIL import Image

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.figures.robot_drawing import drawing_for
from rollerblader_ocp.figures.solution import (
    MAX_FRAMES,
    N_SNAPSHOTS,
    fine_motion,
    plot_effort,
    plot_inputs,
    plot_motion,
    plot_shape_history,
    snapshot_instants,
    write_animation,
    write_solution_figures,
)
from rollerblader_ocp.model.mechanics import model_of
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.ocp.solution import MotionRecord
from rollerblader_ocp.ocp.verify import REFINE, refined_grid
from rollerblader_ocp.paper.oracle import FullModel
from rollerblader_ocp.paper.parameters import Parameters
from rollerblader_ocp.robot.registry import default_robot

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
FIGURES = ["motion.png", "shape.png", "inputs.png", "effort.png", "convergence.png",
           "motion.gif"]
BASELINE = {"gait": "paper_forward", "effort": 100544.4, "duration_s": 1.0,
            "note": "the paper gait starts and ends with nonzero shape velocities"}


def _synthetic(t: np.ndarray, duration: float, U: np.ndarray) -> Trajectory:
    """Straight x motion with a shape oscillation, sampled at ``t``."""
    w = 2.0 * np.pi / duration
    g, d = 0.6 * np.sin(w * t), 0.125 + 0.025 * np.sin(w * t)
    gd, dd = 0.6 * w * np.cos(w * t), 0.025 * w * np.cos(w * t)
    q = np.column_stack([0.3 * t / duration, 0.0 * t, 0.1 * np.sin(w * t), -g, d, g, d])
    qdot = np.column_stack([np.full_like(t, 0.3 / duration), 0.0 * t, 0.1 * w * np.cos(w * t),
                            -gd, dd, gd, dd])
    return Trajectory(t, q, qdot, U, model_of(default_robot()))


def make_record(n: int = 20, duration: float = 1.0, cost: float = 1234.5, ok: bool = True,
                baseline: dict | None = BASELINE, seed: int = 7,
                fine: bool = False) -> MotionRecord:
    """Straight x motion with a shape oscillation and random inputs (and its fine motion)."""
    t = np.linspace(0.0, duration, n + 1)
    U = np.random.default_rng(seed).normal(scale=[5.0, 50.0, 5.0, 50.0], size=(n, 4))
    dense = (_synthetic(refined_grid(t, REFINE), duration, np.repeat(U, REFINE, axis=0))
             if fine else None)
    return MotionRecord("synthetic", _synthetic(t, duration, U), cost, baseline, ok, fine=dense)


@pytest.fixture(scope="module")
def record() -> MotionRecord:
    return make_record()


def _by_gid(artists, gid):
    return [a for a in artists if a.get_gid() == gid]


def test_write_solution_figures(record, tmp_path):
    paths = write_solution_figures(record, tmp_path)
    assert [p.name for p in paths] == FIGURES
    for p in paths[:5]:
        data = p.read_bytes()
        assert data[:8] == PNG_MAGIC and data[12:16] == b"IHDR"
        width, height = struct.unpack(">II", data[16:24])
        assert width > 400 and height > 200
        assert len(data) > 10_000
    gif = paths[5].read_bytes()
    assert gif[:6] in (b"GIF87a", b"GIF89a") and len(gif) > 10_000
    with Image.open(paths[5]) as im:
        assert im.n_frames == 21  # fps * T + 1 instants at 20 fps over 1 s


def test_write_solution_figures_without_animation(record, tmp_path):
    paths = write_solution_figures(record, tmp_path, animation=False)
    assert len(paths) == 5 and not (tmp_path / "motion.gif").exists()
    with pytest.raises(FileNotFoundError):
        write_solution_figures(record, tmp_path / "missing")


def test_animation_frame_cap_speed_and_motion(tmp_path):
    long = make_record(n=50, duration=10.0)
    out = write_animation(long, tmp_path / "long.gif", fps=20)  # speed: not a timed test
    with Image.open(out) as im:
        assert im.n_frames == MAX_FRAMES
        assert im.info["duration"] == pytest.approx(1000.0 * 10.0 / (MAX_FRAMES - 1), abs=10)
        frames = []
        for k in (0, MAX_FRAMES // 2, MAX_FRAMES - 1):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB"), dtype=int))
    # The robot moves (frames differ) over a fixed background (the borders do not).
    assert np.abs(frames[0] - frames[1]).sum() > 0 and np.abs(frames[1] - frames[2]).sum() > 0
    np.testing.assert_array_equal(frames[0][-5:], frames[2][-5:])


def test_inputs_are_steps_of_U(record):
    fig_axes = plot_inputs(record).axes
    for ax, names in zip(fig_axes, (("tau_gamma1", "tau_gamma2"), ("f_d1", "f_d2")), strict=True):
        for name in names:
            (step,) = _by_gid(ax.patches, name)
            assert isinstance(step, StepPatch)
            data = step.get_data()
            np.testing.assert_array_equal(data.edges, record.trajectory.t)
            j = ("tau_gamma1", "f_d1", "tau_gamma2", "f_d2").index(name)
            np.testing.assert_array_equal(data.values, record.trajectory.u[:, j])
    assert fig_axes[0].get_ylabel().endswith("[N m]") and fig_axes[1].get_ylabel().endswith("[N]")


@pytest.mark.parametrize("n", [20, 7])  # instants on nodes; between nodes
def test_motion_film_strip_matches_model(n):
    rec = make_record(n=n)
    fig = plot_motion(rec)
    instants = snapshot_instants(rec)
    np.testing.assert_allclose(instants, np.linspace(0.0, 1.0, N_SNAPSHOTS), rtol=0.0, atol=0.0)
    assert 6 <= N_SNAPSHOTS <= 8 and len(fig.axes) == len(instants)
    traj = rec.trajectory
    f = FullModel(Parameters()).skate_positions  # the hand-written oracle
    nodes = [[np.asarray(s, dtype=float).ravel() for s in f(qk)] for qk in traj.q]
    xlim, ylim = fig.axes[0].get_xlim(), fig.axes[0].get_ylim()
    for ax, tk in zip(fig.axes, instants, strict=True):
        q = np.array([np.interp(tk, traj.t, traj.q[:, j]) for j in range(7)])  # linear between
        assert ax.get_title() == f"t = {tk:.3g} s"
        assert ax.get_xlim() == xlim and ax.get_ylim() == ylim and ax.get_aspect() == 1.0
        assert [len(_by_gid(ax.patches, gid)) for gid in ("body", "heading")] == [1, 1]
        (centre,) = _by_gid(ax.lines, "centre")
        np.testing.assert_allclose(centre.get_xydata()[0], q[:2], rtol=0.0, atol=1e-12)
        passed = traj.t <= tk + 1e-12
        for i, s_model in enumerate(f(q), start=1):
            s_model = np.asarray(s_model, dtype=float).ravel()
            skate = _by_gid(ax.lines, "contact")[i - 1]
            np.testing.assert_allclose(skate.get_xydata().mean(axis=0), s_model, rtol=0.0,
                                       atol=1e-12)
            # The trace ends at the skate and passes through the skate at every node so far.
            (trace,) = _by_gid(ax.lines, f"trace{i}")
            xy = trace.get_xydata()
            np.testing.assert_allclose(xy[-1], s_model, rtol=0.0, atol=1e-12)
            for s_node in (node[i - 1] for node, p in zip(nodes, passed, strict=True) if p):
                assert np.min(np.linalg.norm(xy - s_node, axis=1)) < 1e-12
        (path,) = _by_gid(ax.lines, "centre_path")
        np.testing.assert_allclose(path.get_xydata()[[0, -1]], [traj.q[0, :2], q[:2]], atol=1e-12)
        # The grey ghost is the robot at the first node.
        ghost = [a.get_xydata().mean(axis=0) for a in _by_gid(ax.lines, "ghost")]
        assert all(min(np.linalg.norm(g - s0) for g in ghost) < 1e-12 for s0 in nodes[0])
    # Shared limits hold every skate at every node.
    tips = np.array([s for node in nodes for s in node])
    assert xlim[0] < tips[:, 0].min() and tips[:, 0].max() < xlim[1]
    assert ylim[0] < tips[:, 1].min() and tips[:, 1].max() < ylim[1]
    title = fig.get_suptitle()
    assert "synthetic" in title and "dx = 0.3 m" in title and "FAILED" not in title
    assert "dy = 0 m" in title and "d$\\theta$ = ~0" in title


def _suptitle(fig):
    (text,) = [t for t in fig.texts if t.get_text() == fig.get_suptitle()]
    return text


def test_failed_record_is_flagged_in_red():
    bad = make_record(ok=False)
    titles = [_suptitle(plot_motion(bad))]
    titles += [plot(bad).axes[0].title for plot in (plot_shape_history, plot_inputs, plot_effort)]
    for title in titles:
        assert "NOT VERIFIED / FAILED" in title.get_text()
        assert mpl.colors.same_color(title.get_color(), "red")
    assert not mpl.colors.same_color(_suptitle(plot_motion(make_record())).get_color(), "red")
    assert not mpl.colors.same_color(plot_inputs(make_record()).axes[0].title.get_color(), "red")


def test_shape_history_data(record):
    ax_g, ax_d = plot_shape_history(record).axes
    for ax, names in ((ax_g, ("gamma1", "gamma2")), (ax_d, ("d1", "d2"))):
        for name in names:
            (line,) = _by_gid(ax.lines, name)
            col = ("x", "y", "theta", "gamma1", "d1", "gamma2", "d2").index(name)
            np.testing.assert_array_equal(line.get_xdata(), record.trajectory.t)
            np.testing.assert_array_equal(line.get_ydata(), record.trajectory.q[:, col])
            (marks,) = _by_gid(ax.lines, f"{name}_nodes")  # the nodes, marked
            np.testing.assert_array_equal(marks.get_ydata(), record.trajectory.q[:, col])
            assert marks.get_marker() not in (None, "None", "")


def test_effort_bars(record):
    ax = plot_effort(record).axes[0]
    (opt,) = _by_gid(ax.patches, "optimum")
    (base,) = _by_gid(ax.patches, "baseline")
    assert opt.get_width() == pytest.approx(record.cost, rel=1e-12)
    assert base.get_width() == pytest.approx(BASELINE["effort"], rel=1e-12)
    assert ax.get_xscale() == "log"  # ratio ~ 81
    text = ax.get_title()
    assert f"{BASELINE['effort'] / record.cost:.3g}" in text
    assert "nonzero shape velocities" in text
    labels = sorted(float(t.get_text().replace(",", "")) for t in ax.texts)
    np.testing.assert_allclose(labels, [record.cost, BASELINE["effort"]], rtol=1e-3)
    assert ax.get_xlim()[0] <= record.cost / 5.0  # the short bar stays visible on log scale


def test_effort_linear_scale_and_without_baseline():
    close = make_record(cost=BASELINE["effort"] / 2.0)
    assert plot_effort(close).axes[0].get_xscale() == "linear"
    alone = plot_effort(make_record(baseline=None)).axes[0]
    assert [p.get_gid() for p in alone.patches] == ["optimum"]
    assert "baseline" not in alone.get_title() and "Note" not in alone.get_title()


def test_effort_of_failed_solve_with_nan_cost():
    ax = plot_effort(make_record(cost=float("nan"), ok=False)).axes[0]
    assert "NOT VERIFIED / FAILED" in ax.get_title() and "nan" in ax.get_title()


def test_default_note_and_count_check():
    nonote = {k: v for k, v in BASELINE.items() if k != "note"}
    assert "does not start or stop at rest" in plot_effort(
        make_record(baseline=nonote)).axes[0].get_title()
    with pytest.raises(InputError, match="count"):
        snapshot_instants(make_record(), count=1)


def _failed(q_nan_from: int | None = None, u_inf: bool = False, cost: float = 1234.5,
            n: int = 20) -> MotionRecord:
    """A record as a failed solve leaves it: NaN in q (and qdot) from a node on, inf in u."""
    rec = make_record(n=n, cost=cost, ok=False)
    traj = rec.trajectory
    q, qdot, u = traj.q.copy(), traj.qdot.copy(), traj.u.copy()
    if q_nan_from is not None:
        q[q_nan_from:], qdot[q_nan_from:] = np.nan, np.nan
    if u_inf:
        u[3, 0], u[5:9, 1], u[:, 3] = np.inf, -np.inf, np.inf  # f_d2 infinite throughout
    return dataclasses.replace(rec, trajectory=Trajectory(traj.t, q, qdot, u, traj.model))


def _write_quietly(record, outdir):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return write_solution_figures(record, outdir)


@pytest.mark.parametrize("start", [0, 1, 9, 20])
def test_figures_of_solve_with_nan_configurations(start, tmp_path):
    rec = _failed(q_nan_from=start, cost=float("nan"))
    paths = _write_quietly(rec, tmp_path)
    assert [p.name for p in paths] == FIGURES
    for p in paths[:5]:
        data = p.read_bytes()
        width, height = struct.unpack(">II", data[16:24])
        assert 400 < width < 3000 and 200 < height < 3000
    with Image.open(paths[5]) as im:
        assert im.n_frames == 21
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = plot_motion(rec)
    t = rec.trajectory.t
    for ax, tk in zip(fig.axes, snapshot_instants(rec), strict=True):
        assert np.isfinite([*ax.get_xlim(), *ax.get_ylim()]).all()
        # The robot is drawn while the configuration at the instant is finite.
        drawn = np.isfinite(rec.trajectory.sample([tk])).all()
        assert drawn == (start > 0 and tk <= t[start - 1] + 1e-12)
        assert len(_by_gid(ax.lines, "contact")) == 2 * int(drawn)
        assert len(_by_gid(ax.lines, "ghost")) == (7 if start > 0 else 0)  # centre, links, skates
        assert "NOT VERIFIED / FAILED" in fig.get_suptitle()
    if start > 1:  # the finite part of the motion still sets the shared limits
        traj = rec.trajectory
        dense = np.linspace(0.0, 1.0, 8 * 20 + 1)  # the traces: 8 samples per interval
        q = traj.sample(dense)
        lo, hi = drawing_for(traj.model).extent(traj.geometry(q[np.isfinite(q).all(axis=1)]))
        (xlim, ylim), pad = (fig.axes[0].get_xlim(), fig.axes[0].get_ylim()), 0.04 * max(hi - lo)
        np.testing.assert_allclose([xlim, ylim], [[lo[0] - pad, hi[0] + pad],
                                                  [lo[1] - pad, hi[1] + pad]], rtol=1e-12)
    ax_g, ax_d = plot_shape_history(rec).axes
    assert np.isfinite([*ax_g.get_ylim(), *ax_d.get_ylim()]).all()


def test_figures_of_solve_with_infinite_inputs(tmp_path):
    rec = _failed(u_inf=True, cost=float("inf"))
    paths = _write_quietly(rec, tmp_path)
    assert [p.name for p in paths][:4] == ["motion.png", "shape.png", "inputs.png", "effort.png"]
    assert all(p.is_file() and p.stat().st_size > 10_000 for p in paths)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ax_t, ax_f = plot_inputs(rec).axes
        effort = plot_effort(rec).axes[0]
    u = rec.trajectory.u
    (tau1,) = _by_gid(ax_t.patches, "tau_gamma1")
    values = tau1.get_data().values
    assert np.isnan(values[3]) and np.array_equal(values[:3], u[:3, 0])
    (f2,) = _by_gid(ax_f.patches, "f_d2")
    assert np.isnan(f2.get_data().values).all()
    # Limits come from the finite inputs only.
    finite_f = u[:, [1, 3]][np.isfinite(u[:, [1, 3]])]
    lo, hi = ax_f.get_ylim()
    assert np.isfinite([lo, hi]).all() and lo <= finite_f.min() and finite_f.max() <= hi
    assert hi - lo < 10.0 * np.ptp(finite_f)
    assert np.isfinite(effort.get_xlim()).all()
    assert effort.get_xlim()[1] == pytest.approx(1.18 * BASELINE["effort"], rel=1e-12)
    assert "baseline / optimum = nan" in effort.get_title()
    assert "NOT VERIFIED / FAILED" in effort.get_title()
    assert sorted(t.get_text() for t in effort.texts) == ["100,544", "inf"]


@pytest.mark.parametrize("n", [20, 7])  # instants on nodes; between nodes
def test_film_strip_and_shape_follow_the_fine_motion(n):
    rec = make_record(n=n, fine=True)
    fine = rec.fine
    assert fine_motion(rec) is fine
    geo = fine.geometry()
    fig = plot_motion(rec)
    for ax, tk in zip(fig.axes, snapshot_instants(rec), strict=True):
        now = fine.geometry(fine.sample([tk]))
        (centre,) = _by_gid(ax.lines, "centre")
        np.testing.assert_allclose(centre.get_xydata()[0], now["centre"][0], atol=1e-12)
        upto = fine.t < tk
        for i in (1, 2):  # the trace: every fine point so far, then the skate now
            (trace,) = _by_gid(ax.lines, f"trace{i}")
            expected = np.vstack([geo[f"skate{i}:point"][upto], now[f"skate{i}:point"]])
            np.testing.assert_allclose(trace.get_xydata(), expected, rtol=0.0, atol=1e-12)
    ax_g, ax_d = plot_shape_history(rec).axes
    for ax, name, col in ((ax_g, "gamma2", 5), (ax_d, "d1", 4)):
        (line,) = _by_gid(ax.lines, name)
        (marks,) = _by_gid(ax.lines, f"{name}_nodes")
        np.testing.assert_array_equal(line.get_xdata(), fine.t)
        np.testing.assert_array_equal(line.get_ydata(), fine.q[:, col])
        assert line.get_marker() in (None, "None", "")
        np.testing.assert_array_equal(marks.get_xdata(), rec.trajectory.t)
        np.testing.assert_array_equal(marks.get_ydata(), rec.trajectory.q[:, col])
        assert marks.get_linestyle() == "None" and marks.get_marker() not in (None, "None", "")
        assert [t.get_text() for t in ax.get_legend().get_texts()] == [
            rf"${name[:-1].replace('gamma', chr(92) + 'gamma')}_{k}$" for k in (1, 2)]


def test_animation_of_fine_motion(tmp_path):
    rec = make_record(fine=True)
    with Image.open(write_animation(rec, tmp_path / "fine.gif")) as im:
        assert im.n_frames == 21
    plain = write_animation(make_record(), tmp_path / "plain.gif")
    assert (tmp_path / "fine.gif").read_bytes() != plain.read_bytes()  # smoother traces


def test_unusable_fine_motion_is_ignored():
    rec = make_record(fine=True)
    q = rec.fine.q.copy()
    q[40:] = np.nan
    broken = Trajectory(rec.fine.t, q, rec.fine.qdot, rec.fine.u, rec.fine.model)
    assert fine_motion(dataclasses.replace(rec, fine=broken)) is None
    short = make_record(duration=0.5, fine=True).fine
    assert fine_motion(dataclasses.replace(rec, fine=short)) is None
    assert fine_motion(make_record()) is None
