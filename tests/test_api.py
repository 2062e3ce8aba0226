"""The public API at the package top: the same objects and numbers as the layers it calls."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import rollerblader_ocp as ro
from rollerblader_ocp.core.errors import ProblemFileError
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.ocp.problem import OcpProblem
from rollerblader_ocp.paper.model import paper_model
from rollerblader_ocp.robot.registry import load_robot


def test_importing_the_package_loads_no_numerics():
    code = ("import sys, rollerblader_ocp; "
            "print(sorted(m for m in ('casadi', 'numpy', 'matplotlib') if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert run.stdout.strip() == "[]", run.stderr


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        _ = ro.nothing


def test_robot_model_is_the_builders_model_of_the_description():
    snake = ro.robot_model("snakeboard")
    assert isinstance(snake, MechanicalModel)
    theirs = MechanicalModel(load_robot("snakeboard"))
    q = np.array([0.3, -0.2, 0.7, 0.1, 0.25, -0.4])
    for ours, ref in zip(snake.contact_positions(q), theirs.contact_positions(q), strict=True):
        np.testing.assert_array_equal(np.asarray(ours), np.asarray(ref))
    # the wheel pairs sit 0.4 m ahead of and behind the board centre along its axis
    front, back = (np.asarray(p, dtype=float).ravel() for p in snake.contact_positions(q))
    axis = np.array([np.cos(0.7), np.sin(0.7)])
    np.testing.assert_allclose(front - q[:2], 0.4 * axis, atol=1e-12)
    np.testing.assert_allclose(back - q[:2], -0.4 * axis, atol=1e-12)


def test_the_rollerblader_through_the_api_is_the_paper_model_bit_for_bit():
    ours, paper = ro.robot_model("rollerblader"), paper_model()
    rng = np.random.default_rng(7)
    q = np.r_[rng.normal(size=3), 0.3, 0.12, -0.4, 0.11]
    v, u = rng.normal(size=5), rng.normal(size=4)
    for a, b in zip(ours.dynamics(q, v, u), paper.dynamics(q, v, u), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_parameters_are_applied_and_unknown_ones_refused():
    robot = ro.load_robot("rollerblader", {"c_roll": 0.5, "M": 30.0})
    values = dict(robot.parameters)
    assert values["c_roll"] == 0.5 and values["M"] == 30.0 and values["Ic"] == 20.0
    with pytest.raises(ValueError, match="has no parameter 'mass'"):
        ro.load_robot("snakeboard", {"mass": 1.0})
    with pytest.raises(ProblemFileError, match="unknown robot 'nonesuch'"):
        ro.robot_model("nonesuch")


def test_load_problem_applies_overrides():
    problem = ro.load_problem("snakeboard_forward", overrides=["ocp.intervals=40"])
    assert isinstance(problem, OcpProblem)
    assert problem.intervals == 40 and problem.horizon == 4.0
    assert problem.robot.name == "snakeboard"


def test_simulate_returns_what_the_cli_writes(tmp_path):
    sim = ro.simulate("paper_forward", out=tmp_path / "fwd", duration=0.5)
    written = json.loads((tmp_path / "fwd" / "simulation.json").read_text())
    assert sim.summary["x"] == written["x"] and sim.summary["theta"] == written["theta"]
    assert sim.summary["t"] == pytest.approx(0.5, abs=1e-12)


def test_controllability_report_of_a_described_robot():
    report = ro.controllability_report([(0.0, 0.3, -0.3)], robot="snakeboard", degree=4)
    (rep,) = report.reports
    assert rep["rank_by_degree"] == [3, 6, 7, 10] and rep["verdict"] == "STLC"
    assert report.markdown.startswith("# snakeboard controllability report")
