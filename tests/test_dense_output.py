"""Dense output: the CVODES re-simulation on the fine grid, in trajectory_fine.csv and figures."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.figures.solution import (
    plot_motion,
    plot_shape_history,
    write_solution_figures,
)
from rollerblader_ocp.motion.simulation import simulate_ode
from rollerblader_ocp.ocp.control_model import control_model
from rollerblader_ocp.ocp.method import MethodSpec
from rollerblader_ocp.ocp.problem import BoundaryState, OcpProblem
from rollerblader_ocp.ocp.solve import solve
from rollerblader_ocp.ocp.verify import REFINE, refined_grid, verify
from rollerblader_ocp.results import directory as results

VERIFICATION_KEYS = {"max_node_state_error", "final_pose_error", "final_state_error",
                     "max_bound_violation", "max_constraint_residual",
                     "bounds_hold_between_nodes", "verified", "final_pose",
                     "min_keep_out_clearance", "max_input_violation", "periodic"}


def tiny_problem(model: str = "full") -> OcpProblem:
    """A short rest-to-rest stride off the singular set (both models can pose it)."""
    shape = (0.4, 0.12, -0.4, 0.12)
    return OcpProblem("tiny", BoundaryState((0, 0, 0, *shape)),
                      BoundaryState((0.02, 0, 0, *shape)), horizon=1.0,
                      method=MethodSpec(intervals=10, steps_per_interval=4), model=model,
                      ipopt=(("mu_strategy", "adaptive"),))


@pytest.fixture(scope="module")
def solution():
    sol = solve(tiny_problem())
    assert sol.ok
    return sol


def test_refined_grid_keeps_the_nodes():
    t = np.linspace(0.0, 0.7, 8)
    fine = refined_grid(t, 10)
    assert len(fine) == 71 and np.all(np.diff(fine) > 0.0)
    np.testing.assert_array_equal(fine[::10], t)


def test_fine_nodes_are_the_resimulated_states(solution):
    fine, v = solution.fine, solution.verification
    assert fine is v.fine and fine.n == REFINE * (solution.trajectory.n - 1) + 1
    np.testing.assert_array_equal(fine.t[::REFINE], solution.t)
    # An independent CVODES run of the same controls gives the same node states.
    model = control_model("full", tiny_problem().robot)
    Z = simulate_ode(model.ode, solution.X[0], np.repeat(solution.U, REFINE, axis=0), 1.0,
                     tol=1e-10)
    q, qdot = model.to_full(Z[::REFINE])
    np.testing.assert_allclose(fine.q[::REFINE], q, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(fine.qdot[::REFINE], qdot, rtol=0.0, atol=1e-12)
    # ... which differ from the optimised nodes by the reported node error, and barely.
    error = np.max(np.abs(Z[::REFINE] - solution.X))
    assert error == pytest.approx(v.max_node_state_error, rel=1e-9)
    assert v.max_node_state_error < 1e-5
    # The node control held on every fine interval; the end is the verified final pose.
    np.testing.assert_array_equal(fine.u, np.repeat(solution.U, REFINE, axis=0))
    np.testing.assert_array_equal(fine.pose[-1], v.final_pose)


def test_fine_motion_satisfies_the_skate_constraints(solution):
    fine = solution.fine
    resid = fine.constraint_residual()
    assert np.max(resid) < 1e-10 and np.max(resid) == solution.verification.max_constraint_residual
    # So each skate's trace is tangent to its rolling direction (what the figures show).
    geo = fine.geometry()
    for i in (1, 2):
        step = np.diff(geo[f"skate{i}:point"], axis=0)
        roll = 0.5 * (geo[f"skate{i}:roll"][1:] + geo[f"skate{i}:roll"][:-1])
        cross = step[:, 0] * roll[:, 1] - step[:, 1] * roll[:, 0]
        assert np.max(np.abs(cross)) < 1e-3 * np.max(np.linalg.norm(step, axis=1))


def test_verification_dict_is_unchanged_and_small(solution):
    data = solution.verification.as_dict()
    assert set(data) == VERIFICATION_KEYS
    assert len(json.dumps(data)) < 1000
    summary = solution.summary()
    assert set(summary["verification"]) == VERIFICATION_KEYS
    json.dumps(summary)


def test_unusable_controls_have_no_fine_motion(solution):
    problem = tiny_problem()
    model = control_model("full", problem.robot)
    U = solution.U.copy()
    U[3, 1] = np.nan
    v = verify(problem, model, solution.X, U)
    assert not v.verified and v.fine is None
    assert verify(problem, model, solution.X, solution.U, t=solution.t).fine.n == solution.fine.n


@pytest.mark.slow  # the reduced model's solve takes minutes
def test_reduced_model_fine_motion_is_in_full_coordinates():
    sol = solve(tiny_problem("reduced"))
    assert sol.ok and sol.fine.q.shape == (REFINE * 10 + 1, 7)
    assert np.max(np.abs(sol.fine.q[::REFINE] - sol.q)) < 1e-5


def _written(solution, tmp_path, fine=True):
    summary = solution.summary()
    return results.write_solution(tmp_path / "res", solution.trajectory, summary, lambda d: [],
                                  None, fine=solution.fine if fine else None), summary


def test_trajectory_fine_csv_round_trip(solution, tmp_path):
    res, summary = _written(solution, tmp_path)
    assert summary["fine_refine"] == REFINE
    assert json.loads((res / "solution.json").read_text())["fine_refine"] == REFINE
    lines = (res / "trajectory_fine.csv").read_text().splitlines()
    assert tuple(lines[0].split(",")) == results.SOLUTION_COLUMNS
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert len(rows) == REFINE * (solution.trajectory.n - 1) + 1
    np.testing.assert_array_equal(rows[-1, 15:], rows[-2, 15:])  # last row repeats the input
    record = results.read_solution(res)
    fine = record.fine
    for name in ("t", "q", "qdot", "u"):
        np.testing.assert_array_equal(getattr(fine, name), getattr(solution.fine, name))
    assert results.is_result_directory(res)


def test_result_without_fine_motion_reads_back(solution, tmp_path):
    res, summary = _written(solution, tmp_path, fine=False)
    assert "fine_refine" not in summary and not (res / "trajectory_fine.csv").exists()
    assert results.read_solution(res).fine is None


@pytest.mark.parametrize(
    ("damage", "fragment"),
    [
        ("truncate", "rows, but 10 \\* \\(11 nodes - 1\\) \\+ 1 = 101 expected"),
        ("refine", "rows, but 5 \\* "),
        ("no_refine", "key 'fine_refine'"),
        ("nan", "expected a finite number, got nan"),
        ("columns", "expected the columns"),
        ("off_nodes", "node time"),
    ],
)
def test_damaged_trajectory_fine_csv_is_refused(solution, tmp_path, damage, fragment):
    res, _ = _written(solution, tmp_path)
    csv, js = res / "trajectory_fine.csv", res / "solution.json"
    lines = csv.read_text().splitlines()
    summary = json.loads(js.read_text())
    if damage == "truncate":
        csv.write_text("\n".join(lines[:-7]) + "\n")
    elif damage == "refine":
        js.write_text(json.dumps({**summary, "fine_refine": 5}))
    elif damage == "no_refine":
        js.write_text(json.dumps({k: v for k, v in summary.items() if k != "fine_refine"}))
    elif damage == "nan":
        cells = lines[5].split(",")
        cells[2] = "nan"
        csv.write_text("\n".join([*lines[:5], ",".join(cells), *lines[6:]]) + "\n")
    elif damage == "columns":
        csv.write_text("\n".join(["t,x", *lines[1:]]) + "\n")
    else:  # shift every time: still increasing, but off the nodes
        shifted = [line.split(",") for line in lines[1:]]
        for cells in shifted:
            cells[0] = repr(float(cells[0]) * 1.01)
        csv.write_text("\n".join([lines[0], *(",".join(c) for c in shifted)]) + "\n")
    with pytest.raises(InputError, match=fragment):
        results.read_solution(res)


def test_figures_follow_the_fine_motion(solution, tmp_path):
    record = solution.record()
    assert record.fine is solution.fine and record.history is solution.history
    fig = plot_motion(record)
    fine = solution.fine
    tips = fine.geometry()["skate1:point"]
    last = fig.axes[-1]  # t = T: the trace is every fine point of skate 1
    (trace,) = [line for line in last.lines if line.get_gid() == "trace1"]
    np.testing.assert_allclose(trace.get_xydata(), tips, rtol=0.0, atol=1e-12)
    ax_g, _ = plot_shape_history(record).axes
    (line,) = [line for line in ax_g.lines if line.get_gid() == "gamma1"]
    (marks,) = [line for line in ax_g.lines if line.get_gid() == "gamma1_nodes"]
    np.testing.assert_array_equal(line.get_xdata(), fine.t)
    np.testing.assert_array_equal(line.get_ydata(), fine.q[:, 3])
    np.testing.assert_array_equal(marks.get_xdata(), solution.t)  # markers at the nodes
    np.testing.assert_array_equal(marks.get_ydata(), solution.q[:, 3])
    paths = write_solution_figures(record, tmp_path)
    assert [p.name for p in paths] == ["motion.png", "shape.png", "inputs.png", "effort.png",
                                       "convergence.png", "motion.gif"]
