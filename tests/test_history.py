"""Ipopt's per-iteration history: from CasADi's stats, in solution.json, in convergence.png."""

from __future__ import annotations

import json
import math

import casadi as ca
import numpy as np
import pytest

from rollerblader_ocp.cli import main
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.figures.solution import plot_convergence, write_solution_figures
from rollerblader_ocp.model.mechanics import model_of
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.ocp.history import IterationHistory
from rollerblader_ocp.ocp.solution import MotionRecord
from rollerblader_ocp.ocp.transcription import MultipleShooting, Ocp
from rollerblader_ocp.results import directory as results
from rollerblader_ocp.robot.registry import default_robot
from tests.test_cli import write_small

FIELDS = ("objective", "inf_pr", "inf_du", "alpha_pr", "mu")


@pytest.fixture(scope="module")
def double_integrator():
    """The rest-to-rest double integrator of test_ocp: its NLP and one solve."""
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    ode = ca.Function("ode", [x, u], [ca.vertcat(x[1], u)])
    T, N = 2.0, 20
    ocp = Ocp(ode, T, np.zeros(2), np.array([1.0, 0.0]), np.full(2, -np.inf), np.full(2, np.inf),
              np.array([-np.inf]), np.array([np.inf]), np.array([1.0]))
    nlp = MultipleShooting(N, 1, threads=1).build(ocp, {"mu_strategy": "monotone"})
    res = nlp.solve(np.full((N + 1, 2), 0.3), np.full((N, 1), 0.1))
    return nlp, res


def history(n: int = 4) -> IterationHistory:
    k = np.arange(n, dtype=float)
    return IterationHistory(tuple(10.0 - k), tuple(10.0 ** -k), tuple(10.0 ** (-2 * k)),
                            (0.0, *([1.0] * (n - 1))), tuple(0.1 * 0.2**k))


def record(hist: IterationHistory | None, ok: bool = True) -> MotionRecord:
    t = np.linspace(0.0, 1.0, 5)
    q = np.tile([0.0, 0.0, 0.0, 0.4, 0.12, -0.4, 0.12], (5, 1))
    traj = Trajectory(t, q, np.zeros_like(q), np.zeros((4, 4)), model_of(default_robot()))
    return MotionRecord("h", traj, 1.0, None, ok, history=hist)


def test_from_stats_of_a_real_solve(double_integrator):
    nlp, res = double_integrator
    assert res.success and res.iterations >= 1
    h = IterationHistory.from_stats(nlp.solver.stats())
    assert len(h) == res.iterations + 1 and h.iterations == res.iterations
    assert h.objective[-1] == pytest.approx(res.cost, rel=1e-12)
    assert h.inf_pr[-1] < 1e-8 and h.inf_pr[0] > 0.1  # infeasible guess, feasible optimum
    assert h.alpha_pr[0] == 0.0 and all(0.0 < a <= 1.0 for a in h.alpha_pr[1:])
    assert all(isinstance(v, float) for f in FIELDS for v in getattr(h, f))
    recorded = getattr(res, "history", None)  # NlpResult.history, set by IpoptNlp.solve
    if recorded is not None:
        assert recorded == h


def test_from_stats_without_iterations_is_empty():
    assert len(IterationHistory.from_stats({})) == 0
    assert IterationHistory.from_stats({"iterations": {}}).iterations == 0
    partial = IterationHistory.from_stats({"iterations": {"obj": [3.0, 2.0], "inf_pr": [1, 0]}})
    assert partial.objective == (3.0, 2.0) and partial.inf_pr == (1.0, 0.0)
    assert len(partial.mu) == 2 and all(math.isnan(v) for v in partial.mu)


def test_as_dict_round_trip_and_refusals():
    h = history()
    data = json.loads(json.dumps(h.as_dict()))
    assert set(data) == set(FIELDS) and IterationHistory.from_dict(data) == h
    bad = [
        "string",
        {k: v for k, v in data.items() if k != "mu"},
        {**data, "mu": data["mu"][:-1]},
        {**data, "objective": ["1.0"] * len(h)},
        {**data, "inf_pr": [True] * len(h)},
        {**data, "inf_du": 3.0},
    ]
    for value in bad:
        with pytest.raises(InputError, match="where"):
            IterationHistory.from_dict(value, "where")
    with pytest.raises(InputError, match="same length"):
        IterationHistory(objective=(1.0, 2.0), inf_pr=(1.0,))


def _log_axes(fig):
    return [ax for ax in fig.axes if ax.get_yscale() == "log"]


def test_convergence_figure_marks_the_final_iteration(tmp_path):
    h = history(6)
    fig = plot_convergence(record(h), tmp_path / "c.png")
    assert (tmp_path / "c.png").stat().st_size > 10_000
    ax_f, ax_i = fig.axes
    assert _log_axes(fig) == [ax_f, ax_i]
    assert "final iteration 5" in ax_f.get_title()
    for ax, names in ((ax_f, ("objective",)), (ax_i, ("inf_pr", "inf_du", "mu"))):
        (final,) = [line for line in ax.lines if line.get_gid() == "final"]
        assert np.all(np.asarray(final.get_xdata()) == 5)
        for name in names:
            (line,) = [line for line in ax.lines if line.get_gid() == name]
            np.testing.assert_array_equal(line.get_xdata(), np.arange(6))
            np.testing.assert_array_equal(line.get_ydata(), getattr(h, name))
            (end,) = [line for line in ax.lines if line.get_gid() == f"{name}_final"]
            assert end.get_xydata()[0] == pytest.approx([5, getattr(h, name)[-1]])


def test_convergence_without_history_and_with_zeros():
    for hist in (None, IterationHistory()):
        fig = plot_convergence(record(hist, ok=False))
        assert len(_log_axes(fig)) == 2 and "no iteration history" in fig.axes[0].get_title()
        assert "FAILED" in fig.axes[0].get_title()
    zeros = IterationHistory((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 1.0), (0.1, 0.1))
    ax_f, ax_i = plot_convergence(record(zeros)).axes  # nothing positive: gaps, fixed limits
    assert np.isfinite([*ax_f.get_ylim(), *ax_i.get_ylim()]).all()


def test_write_solution_figures_writes_convergence(tmp_path):
    paths = write_solution_figures(record(history()), tmp_path, animation=False)
    assert [p.name for p in paths][-1] == "convergence.png"
    assert "convergence.png" in results.KNOWN_FILES


def test_history_in_solution_json_and_plot_redraws_it(tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["solve", str(write_small(tmp_path)), "--json", "--quiet", "--out", str(out),
                 "--no-animation"]) == 0
    data = json.loads(capsys.readouterr().out)
    saved = json.loads((out / "solution.json").read_text())
    assert "convergence.png" in saved["figures"] and results.is_result_directory(out)
    if saved["history"] is None:
        pytest.skip("NlpResult.history is not recorded by this transcription yet")
    h = IterationHistory.from_dict(saved["history"])
    assert len(h) == data["iterations"] + 1
    assert h.objective[-1] == pytest.approx(data["cost"], rel=1e-12)
    assert results.read_solution(out).history == h
    (out / "convergence.png").unlink()
    assert main(["plot", str(out), "--no-animation"]) == 0
    assert (out / "convergence.png").stat().st_size > 10_000
    (out / "solution.json").write_text(json.dumps({**saved, "history": {"objective": [1.0]}}))
    assert main(["plot", str(out), "--no-animation"]) == 2
    assert "key 'history'" in capsys.readouterr().err
