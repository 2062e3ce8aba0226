"""Tests of the figure module (paper Figs. 2-5)."""

from __future__ import annotations

import math
import struct
import warnings

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.figures.figure import configuration
from rollerblader_ocp.figures.robot_drawing import drawing_for
from rollerblader_ocp.figures.simulation import (
    FIGURE_NAMES,
    PAPER_FORWARD_TIMES,
    PAPER_ROTARY_TIMES,
    interpolate_state,
    plot_snapshots,
    snapshot_times,
    write_simulation_figures,
)
from rollerblader_ocp.model.mechanics import model_of
from rollerblader_ocp.model.reduced import R_NAMES
from rollerblader_ocp.motion.gait import Channel, Gait
from rollerblader_ocp.motion.simulation import SimulationProblem, SimulationResult, simulate
from rollerblader_ocp.motion.trajectory import Trajectory, robot_geometry
from rollerblader_ocp.paper.oracle import FullModel
from rollerblader_ocp.paper.parameters import Parameters
from rollerblader_ocp.robot.registry import default_robot

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
GHOST_ARTISTS = 9
"""Artists of one drawn rollerblader: body, heading, centre, four link segments, two skates."""
D = Channel(0.125, 0.025, 1.0, 3.0 * math.pi / 2.0)
FORWARD = Gait(R_NAMES, (Channel(0.0, -0.8, 1.0, 0.0), D, Channel(0.0, 0.8, 1.0, 0.0), D))
ROTARY = Gait(R_NAMES, (Channel(0.0, 0.8, 1.0, 0.0), D, Channel(0.0, 0.8, 1.0, 0.0), D))


@pytest.fixture(scope="module")
def forward():
    return simulate(SimulationProblem("paper_forward", FORWARD), steps_per_second=200)


@pytest.fixture(scope="module")
def rotary():
    return simulate(SimulationProblem("paper_rotary", ROTARY), steps_per_second=200)


def _axes():
    fig = Figure()
    FigureCanvasAgg(fig)
    return fig.add_subplot()


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == PNG_MAGIC
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


CONFIGS = [
    (0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.1),  # paper initial condition
    (0.3, -0.2, 1.1, -0.7, 0.12, 0.4, 0.14),
    (-1.0, 2.0, -4.149, 0.8, 0.15, 0.8, 0.15),
    (0.05, 0.07, 2.9, 2.5, 0.11, -1.9, 0.13),
]


@pytest.mark.parametrize("q", CONFIGS)
def test_paper_robot_drawn_from_its_description_matches_the_oracle(q):
    # the description's drawing of the rollerblader, checked against the hand-written model
    model, oracle = model_of(default_robot()), FullModel(Parameters())
    drawing = drawing_for(model)
    ax = _axes()
    artists = drawing.draw(ax, configuration(robot_geometry(model, q), 0), alpha=0.5,
                           color="C3")
    assert len(_by_gid(ax, "body")) == 1 and len(_by_gid(ax, "heading")) == 1
    bars = _by_gid(ax, "contact")
    assert len(bars) == 2 and set(bars) <= set(artists)
    x, y, th = q[:3]
    b = Parameters().b
    for i, s_model in enumerate(oracle.skate_positions(q), start=1):
        s_model = np.asarray(s_model, dtype=float).ravel()
        ends = bars[i - 1].get_xydata()
        np.testing.assert_allclose(ends.mean(axis=0), s_model, rtol=0.0, atol=1e-12)
        phi = th + q[1 + 2 * i]  # the skate rolls along (cos(th+g), sin(th+g))
        along = ends[1] - ends[0]
        assert abs(along[0] * math.sin(phi) - along[1] * math.cos(phi)) < 1e-12
        sign = -1.0 if i == 1 else 1.0  # joint i at the body point (0, -b) or (0, +b)
        joint = (x - sign * b * math.sin(th), y + sign * b * math.cos(th))
        links = [line.get_xydata() for line in _by_gid(ax, "link")]
        assert min(np.linalg.norm(xy[0] - joint) for xy in links) < 1e-12
        assert min(np.linalg.norm(xy[-1] - s_model) for xy in links) < 1e-12
    tip = _by_gid(ax, "heading")[0].get_xy()[2]  # the heading triangle ahead of the centre
    ahead = (tip[0] - x) * math.cos(th) + (tip[1] - y) * math.sin(th)
    lateral = -(tip[0] - x) * math.sin(th) + (tip[1] - y) * math.cos(th)
    assert ahead > 0.5 * default_robot().box[0] and abs(lateral) < 1e-12


def test_drawing_extent_uses_finite_rows_only():
    model = model_of(default_robot())
    drawing = drawing_for(model)
    q = np.array(CONFIGS[:2], dtype=float)
    lo, hi = drawing.extent(robot_geometry(model, q))
    bad = np.vstack([q, np.full(7, np.nan), [np.inf, 0.0, 0.0, 0.0, 0.1, 0.0, 0.1]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lo_bad, hi_bad = drawing.extent(robot_geometry(model, bad))
    np.testing.assert_array_equal(lo_bad, lo)
    np.testing.assert_array_equal(hi_bad, hi)
    assert np.all(lo <= q[:, :2].min(axis=0)) and np.all(hi >= q[:, :2].max(axis=0))


def test_interpolate_state(forward):
    q = interpolate_state(forward, forward.t[[0, 7, -1]])
    np.testing.assert_array_equal(q[:, :3], forward.g[[0, 7, -1]])
    np.testing.assert_array_equal(q[:, 3:], forward.r[[0, 7, -1]])
    np.testing.assert_allclose(q[0], (0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.1), atol=1e-15)
    with pytest.raises(InputError):
        interpolate_state(forward, [1.5])
    with pytest.raises(InputError):
        interpolate_state(forward, [-0.1])


def test_snapshot_times(forward, rotary):
    np.testing.assert_array_equal(snapshot_times(forward), PAPER_FORWARD_TIMES)
    # 0.99 s is within 2 % of the 1 s end, so no extra instant is added.
    np.testing.assert_array_equal(snapshot_times(rotary), PAPER_ROTARY_TIMES)
    short = simulate(SimulationProblem("short", FORWARD, duration=0.5), steps_per_second=50)
    np.testing.assert_array_equal(snapshot_times(short), (0.0, 0.05, 0.31, 0.46, 0.5))
    other = Gait(R_NAMES, (Channel(0.0, 0.5, 1.0, 0.0), D, Channel(0.1, 0.3, 1.0, 0.0), D))
    res = simulate(SimulationProblem("generic", other, duration=0.6), steps_per_second=50)
    np.testing.assert_allclose(snapshot_times(res), np.linspace(0.0, 0.6, 8))


def _by_gid(ax, gid):
    return [a for a in (*ax.lines, *ax.patches) if a.get_gid() == gid]


def test_plot_snapshots_one_panel_per_instant(forward):
    times = (0.0, 0.31, 0.76, 1.0)
    fig = plot_snapshots(forward, times)
    assert len(fig.axes) == len(times)
    skate_positions = FullModel(Parameters()).skate_positions
    q0 = interpolate_state(forward, [0.0])[0]
    ghost_skates = np.array([np.asarray(s, dtype=float).ravel() for s in skate_positions(q0)])
    xlim, ylim = fig.axes[0].get_xlim(), fig.axes[0].get_ylim()
    for ax, t, q in zip(fig.axes, times, interpolate_state(forward, times), strict=True):
        assert ax.get_title() == f"t = {t:.3g} s"
        assert ax.get_xlim() == xlim and ax.get_ylim() == ylim and ax.get_aspect() == 1.0
        assert len(_by_gid(ax, "body")) == 1 and len(_by_gid(ax, "heading")) == 1
        skates = _by_gid(ax, "contact")
        for i, s_model in enumerate(skate_positions(q), start=1):
            s_model = np.asarray(s_model, dtype=float).ravel()
            skate = skates[i - 1]
            np.testing.assert_allclose(skate.get_xydata().mean(axis=0), s_model, atol=1e-12)
            (trace,) = _by_gid(ax, f"trace{i}")
            np.testing.assert_allclose(trace.get_xydata()[-1], s_model, atol=1e-12)
        # The path runs from the start up to the platform centre at this instant only.
        (path,) = _by_gid(ax, "centre_path")
        xy = path.get_xydata()
        assert len(xy) == np.count_nonzero(forward.t < t) + 1
        np.testing.assert_allclose(xy[0], forward.g[0, :2], atol=1e-12)
        np.testing.assert_allclose(xy[-1], q[:2], atol=1e-12)
        # The grey ghost is the robot at t = 0 (its two skates among its lines).
        ghost = _by_gid(ax, "ghost")
        ghost_lines = [a.get_xydata().mean(axis=0) for a in ghost if a in ax.lines]
        for s0 in ghost_skates:
            assert min(np.linalg.norm(g - s0) for g in ghost_lines) < 1e-12
        assert len(ghost) == GHOST_ARTISTS and len(ghost_lines) == GHOST_ARTISTS - 2  # 2 polygons
    # Shared limits hold every skate over the whole run; only outer panels are labelled.
    model = np.hstack([forward.g, forward.r])
    tips = np.array([np.asarray(s, dtype=float).ravel() for q in model[::10]
                     for s in skate_positions(q)])
    assert xlim[0] < tips[:, 0].min() and tips[:, 0].max() < xlim[1]
    assert ylim[0] < tips[:, 1].min() and tips[:, 1].max() < ylim[1]
    assert [ax.get_xlabel() for ax in fig.axes] == ["x [m]"] * 4
    assert [ax.get_ylabel() for ax in fig.axes] == ["y [m]", "", "", ""]
    assert fig.get_suptitle() == "paper_forward: snapshots of the gait"
    (legend,) = fig.legends
    labels = " ".join(t.get_text() for t in legend.get_texts())
    assert "triangle" in labels and "heading" in labels and "thick bars = skates" in labels


@pytest.mark.parametrize(("which", "grid", "fig_no"), [("forward", (2, 4), 2),
                                                       ("rotary", (2, 5), 4)])
def test_plot_snapshots_paper_instants(which, grid, fig_no, request):
    result = request.getfixturevalue(which)
    times = snapshot_times(result)
    fig = plot_snapshots(result, times)
    assert len(fig.axes) == len(times)
    assert {ax.get_subplotspec().get_geometry()[:2] for ax in fig.axes} == {grid}
    assert fig.get_suptitle() == (
        f"{result.problem.name}: snapshots at the paper's instants (cf. Fig. {fig_no})")
    for ax, q in zip(fig.axes, interpolate_state(result, times), strict=True):
        # Body x axis: from the centre along (cos theta, sin theta), through the heading tip.
        (axis,) = _by_gid(ax, "body_x")
        start, end = axis.get_xydata()
        np.testing.assert_allclose(start, q[:2], atol=1e-12)
        along = (end - start) / np.linalg.norm(end - start)
        np.testing.assert_allclose(along, (math.cos(q[2]), math.sin(q[2])), atol=1e-12)
        (heading,) = _by_gid(ax, "heading")
        tip = heading.get_xy()[2] - start
        assert abs(tip[0] * along[1] - tip[1] * along[0]) < 1e-12
        assert 0.0 < np.dot(tip, along) < np.linalg.norm(end - start)
        assert ax.texts[0].get_text() == rf"$\theta$ = {round(float(q[2]), 2) + 0.0:.2f} rad"


@pytest.mark.parametrize("which", ["forward", "rotary"])
def test_write_simulation_figures(which, request, tmp_path):
    result = request.getfixturevalue(which)
    paths = write_simulation_figures(result, tmp_path)
    assert [p.name for p in paths] == [f"{n}.png" for n in FIGURE_NAMES]
    for p in paths:
        assert p.parent == tmp_path and p.is_file()
        data = p.read_bytes()
        width, height = _png_size(data)
        assert width > 400 and height > 300
        assert len(data) > 10_000
    assert sorted(tmp_path.iterdir()) == sorted(paths)


def test_write_simulation_figures_needs_existing_dir(forward, tmp_path):
    with pytest.raises(FileNotFoundError):
        write_simulation_figures(forward, tmp_path / "missing")


def _broken(result: SimulationResult, start: int) -> SimulationResult:
    """``result`` as a failed run would leave it: NaN from node ``start`` on, one inf."""
    traj = result.trajectory
    q, qdot, xi, p = traj.q.copy(), traj.qdot.copy(), result.xi.copy(), result.p.copy()
    for arr in (q, qdot, xi, p):
        arr[start:] = np.nan
    q[start // 2, 0] = np.inf
    return SimulationResult(result.problem, Trajectory(traj.t, q, qdot, None, traj.model),
                            xi=xi, p=p)


@pytest.mark.parametrize("start", [0, 37])
def test_figures_of_non_finite_simulation(forward, start, tmp_path):
    bad = _broken(forward, start)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        paths = write_simulation_figures(bad, tmp_path)
        fig = plot_snapshots(bad, (0.0, 0.1, 0.5))
    assert [p.name for p in paths] == [f"{n}.png" for n in FIGURE_NAMES]
    for p in paths:
        width, height = _png_size(p.read_bytes())
        assert 400 < width < 3000 and 300 < height < 3000
    w, h = fig.get_size_inches()
    assert np.isfinite([w, h]).all() and w > 0 and h > 0
    for ax, t in zip(fig.axes, (0.0, 0.1, 0.5), strict=True):
        assert np.isfinite([*ax.get_xlim(), *ax.get_ylim()]).all()
        drawn = forward.t[start] > t + 1e-12 and np.isfinite(interpolate_state(bad, [t])).all()
        assert len(_by_gid(ax, "contact")) == 2 * int(drawn)
        assert len(_by_gid(ax, "ghost")) == (GHOST_ARTISTS if start > 0 else 0)
    if start > 0:  # the finite start of the run still sets the limits
        model = forward.trajectory.model
        lo, hi = drawing_for(model).extent(robot_geometry(model, forward.trajectory.q[:2]))
        xlim = fig.axes[0].get_xlim()
        assert xlim[0] < lo[0] and hi[0] < xlim[1]
