"""Physical values must be physical: every refusal is an InputError naming file and key."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.model.reduced import R_NAMES
from rollerblader_ocp.motion.gait import Channel, Gait
from rollerblader_ocp.motion.simulation import SimulationProblem, gait_state
from rollerblader_ocp.ocp.boundary import resolve_boundaries
from rollerblader_ocp.ocp.problem import BoundaryState, Bounds, GaitBoundary, OcpProblem
from rollerblader_ocp.paper.parameters import Parameters

ROOT = Path(__file__).resolve().parent.parent


def edited(tmp_path: Path, problem: str, old: str, new: str) -> Path:
    text = (ROOT / "problems" / f"{problem}.toml").read_text()
    assert old in text, old
    path = tmp_path / f"{problem}.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def refusal(path: Path) -> str:
    """The one-line message of loading ``path``; asserts the class and the file name."""
    with pytest.raises(InputError) as info:
        source = rio.resolve(str(path))
        if rio.problem_kind(source) == "ocp":
            rio.load_ocp_problem(source)
        else:
            rio.load_simulation(source)
    assert isinstance(info.value, rio.ProblemFileError)
    text = str(info.value)
    assert text.startswith(f"{path}: ") and "\n" not in text and len(text) < 400
    return text


GAIT_CASES = [
    ("period = 1.0\nphase = 0.0", "period = 1e-300\nphase = 0.0",
     "key 'gait.gamma1.period': expected a period >= 0.02 s (at least 20 integration steps "
     "at the default 1000 steps/s)"),
    ("period = 1.0\nphase = 0.0", "period = 0.01\nphase = 0.0", "key 'gait.gamma1.period'"),
    ("offset = 0.125", "offset = 0.02", "key 'gait.d1': expected offset - |amplitude| > 0"),
    ("amplitude = 0.8\n", "amplitude = 3.5\n", "key 'gait.gamma2': expected |offset| + |ampl"),
    ("duration = 1.0", "duration = 1e300", "key 'simulation.duration': expected a finite"),
    ("duration = 1.0", "duration = inf", "key 'simulation.duration': expected a finite"),
    ("x = 0.0", "x = nan", "key 'initial.x': expected a finite number"),
    ("x = 0.0", "x = 1e7", "key 'initial.x': expected a finite number of magnitude <= 1e+06"),
    ("x = 0.0", "x = 1" + "0" * 30, "key 'initial.x': expected a finite number"),
    ("m = 2.0", "m = 2e7", "key 'parameters.m'"),
    ("b = 0.05", "b = -0.05", "key 'parameters.b': expected a number >= 0"),
]


@pytest.mark.parametrize(("old", "new", "expected"), GAIT_CASES)
def test_gait_files_refuse_unphysical_values(tmp_path, old, new, expected):
    assert expected in refusal(edited(tmp_path, "paper_forward", old, new))


def test_huge_values_are_never_echoed(tmp_path):
    path = edited(tmp_path, "paper_forward", "x = 0.0", 'x = "' + "9" * 500_000 + '"')
    text = refusal(path)
    assert "key 'initial.x': expected a number, got '9999" in text and "characters)" in text


OCP_CASES = [
    ("d1 = 0.1", "d1 = 0.0",
     "key 'start.d1': expected a leg extension > 0 (its joint's lower bound is positive)"),
    ("gamma1 = 0.0", "gamma1 = 4.0", "key 'start.gamma1': expected an angle in (-pi, pi)"),
    ("dtheta = 0.0\n", "dtheta = 0.0\nd2 = -0.1\n", "key 'end.d2': expected a leg extension"),
    ("d = [0.1, 0.15]", "d = [0.0, 0.15]", "key 'bounds.d': a leg extension needs lo > 0"),
    ("gamma = [-0.8, 0.8]", "gamma = [-4.0, 4.0]", "key 'bounds.gamma': an angle needs bounds"),
    ("gamma = [-0.8, 0.8]", "gamma1 = [-inf, inf]", "key 'bounds.gamma1': an angle needs"),
    ("d = [0.1, 0.15]", "d = [0.1, 0.15]\ntau_gamma = [-1e7, 1e7]", "key 'bounds.tau_gamma'"),
    ("d = [0.1, 0.15]", "d = [0.1, nan]", "key 'bounds.d': expected a pair [lo, hi]"),
    ("horizon = 1.0 ", "horizon = inf ", "key 'ocp.horizon': expected a finite number"),
    ("intervals = 50", "intervals = 1000000000000", "key 'ocp.intervals': expected an integer"),
    ("dx = 0.207443", "dx = 1e7", "key 'end.dx': expected a finite number of magnitude"),
    ("weights = [1.0, 1.0, 1.0, 1.0]", "weights = [1.0, nan, 1.0, 1.0]", "key 'cost.weights'"),
    ('mu_strategy = "adaptive"', "print_level = 12", "key 'ipopt.print_level': refused"),
    ('mu_strategy = "adaptive"', "max_iter = 1.5", "key 'ipopt.max_iter': expected an int"),
    ('mu_strategy = "adaptive"', "tol = nan", "key 'ipopt.tol': expected a finite number"),
]


@pytest.mark.parametrize(("old", "new", "expected"), OCP_CASES)
def test_ocp_files_refuse_unphysical_values(tmp_path, old, new, expected):
    assert expected in refusal(edited(tmp_path, "forward_gait", old, new))


def test_unbounded_inputs_stay_allowed(tmp_path):
    path = edited(tmp_path, "forward_gait", "d = [0.1, 0.15]",
                  "d = [0.1, 0.15]\ntau_gamma = [-inf, inf]\nf_d = [-1e5, 1e5]")
    problem, _ = rio.load_ocp_problem(rio.resolve(str(path)))
    assert problem.bounds.inputs[0] == (-math.inf, math.inf)
    assert problem.bounds.inputs[1] == (-1e5, 1e5)


def test_displacement_after_a_gait_start_is_refused(tmp_path):
    path = edited(tmp_path, "forward_paper_cycle", 'kind = "gait"\ngait = "paper_forward"\n'
                  "time = 1.0", "dx = 0.2")
    assert "key 'end.dx': a displacement needs [start] kind = \"rest\"" in refusal(path)
    path = edited(tmp_path, "forward_paper_cycle", 'kind = "gait"\ngait = "paper_forward"\n'
                  "time = 1.0", "x = 0.2")
    assert "key 'end.y': expected a number (missing: the start state" in refusal(path)


def test_end_pose_from_displacement_is_bit_identical_to_the_old_formula():
    for name in ("forward_gait", "rotary_gait", "sideways"):
        problem, _ = rio.load_ocp_problem(rio.resolve(name))
        data = rio.resolve(name).data["end"]
        x0, y0, th0 = problem.start.q[:3]
        dx, dy, dth = (float(data.get(k, 0.0)) for k in ("dx", "dy", "dtheta"))
        old = (x0 + math.cos(th0) * dx - math.sin(th0) * dy,
               y0 + math.sin(th0) * dx + math.cos(th0) * dy, th0 + dth)
        assert problem.end.q[:3] == old


def test_reading_runs_no_numerics_and_resolving_matches_gait_state():
    problem, gaits = rio.load_ocp_problem(rio.resolve("forward_paper_cycle"))
    assert isinstance(problem.start, GaitBoundary) and isinstance(problem.end, GaitBoundary)
    assert (problem.start.time, problem.end.time) == (0.0, 1.0) and not problem.resolved
    resolved = resolve_boundaries(problem)
    assert resolved.resolved and resolve_boundaries(resolved) is resolved
    for boundary, time in ((resolved.start, 0.0), (resolved.end, 1.0)):
        q, qdot = gait_state(gaits["paper_forward"], time)
        assert boundary.q == tuple(q) and boundary.qdot == tuple(qdot)
    assert resolved.end.origin == "gait paper_forward at t = 1 s"


def test_resolved_gait_boundary_is_checked_against_the_bounds():
    gait = rio.load_simulation(rio.resolve("paper_forward"))
    bounds = Bounds(((-0.5, 0.5), (0.1, 0.15), (-0.5, 0.5), (0.1, 0.15)))
    problem = OcpProblem("x", GaitBoundary(gait, 0.0), GaitBoundary(gait, 0.25), bounds=bounds)
    with pytest.raises(InputError) as info:
        resolve_boundaries(problem)
    text = str(info.value)
    assert text.startswith("key 'end.gamma1': the end state violates the shape bounds")
    assert "gamma1 = -0.8" in text and text.endswith(
        "(the end state is gait paper_forward at t = 0.25 s)")


@pytest.mark.parametrize("build", [
    lambda: BoundaryState((0, 0, 0, 0.0, 0.0, 0.0, 0.1)),
    lambda: BoundaryState((0, 0, 0, 3.5, 0.1, 0.0, 0.1)),
    lambda: BoundaryState((1e7, 0, 0, 0.0, 0.1, 0.0, 0.1)),
    lambda: Bounds(((-0.8, 0.8), (0.0, 0.15), (-0.8, 0.8), (0.1, 0.15))),
    lambda: Bounds(((-4.0, 0.8), (0.1, 0.15), (-0.8, 0.8), (0.1, 0.15))),
    lambda: Channel(0.0, 1.0, 1e-300, 0.0),
    lambda: Channel(0.0, 1e7, 1.0, 0.0),
    lambda: SimulationProblem("d", Gait(R_NAMES, (
        Channel(0, 0.8, 1, 0), Channel(0.1, 0.2, 1, 0), Channel(0, 0.8, 1, 0),
        Channel(0.125, 0.025, 1, 0)))),
    lambda: SimulationProblem("g", Gait(R_NAMES, (
        Channel(3.0, 0.2, 1, 0), Channel(0.125, 0.025, 1, 0), Channel(0, 0.8, 1, 0),
        Channel(0.125, 0.025, 1, 0)))),
    lambda: Parameters(m=1e7),
    lambda: Parameters(b=math.inf),
    lambda: GaitBoundary(rio.load_simulation(rio.resolve("paper_forward")), math.nan),
    lambda: OcpProblem("x", BoundaryState((0,) * 3 + (0, 0.1, 0, 0.1)),
                       BoundaryState((0,) * 3 + (0, 0.1, 0, 0.1)), horizon=math.inf),
])
def test_python_users_get_input_errors(build):
    with pytest.raises(InputError):
        build()


def test_gait_boundary_skips_the_shape_check_until_resolved():
    gait = rio.load_simulation(rio.resolve("paper_forward"))
    tight = Bounds(((-0.1, 0.1), (0.1, 0.15), (-0.1, 0.1), (0.1, 0.15)))
    problem = OcpProblem("x", GaitBoundary(gait, 0.0), GaitBoundary(gait, 0.25), bounds=tight)
    assert problem.start.origin == "gait paper_forward at t = 0 s"
    with pytest.raises(InputError, match="end state"):
        resolve_boundaries(problem)
    np.testing.assert_equal(problem.bounds.shape[0], (-0.1, 0.1))


def test_too_short_horizon_and_duration_in_files(tmp_path):
    path = edited(tmp_path, "paper_forward", "duration = 1.0", "duration = 1e-300")
    assert "key 'simulation.duration': expected a duration >= 0.001 s" in refusal(path)
    path = edited(tmp_path, "forward_gait", "horizon = 1.0 ", "horizon = 1e-300 ")
    assert "key 'ocp.horizon': expected a horizon >= 0.001 s" in refusal(path)
