"""Resource limits: defaults, --limit overrides and the checks run before building anything."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import pytest

import rollerblader_ocp as ro
from rollerblader_ocp.controllability.hall import check_brackets, hall_basis, hall_basis_size
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.layout import FULL_STATE, U
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.motion.duration import check_simulation
from rollerblader_ocp.ocp.control_model import control_model
from rollerblader_ocp.ocp.problem import BoundaryState, GaitBoundary, OcpProblem
from rollerblader_ocp.ocp.size import check_ocp, control_sizes, nlp_variables
from rollerblader_ocp.robot.registry import load_robot, named_robots
from tests.conftest import with_method

ROOT = Path(__file__).resolve().parent.parent
SRC = "problems/x.toml"
OCP_PROBLEMS = ("forward_gait", "rotary_gait", "sideways", "point_to_point",
                "forward_paper_cycle")


def small(**changes) -> OcpProblem:
    shape = (0.0, 0.1, 0.0, 0.1)
    return OcpProblem("x", BoundaryState((0, 0, 0, *shape)), BoundaryState((0.1, 0, 0, *shape)),
                      **with_method(**changes))


def message(call, *args, **kwargs) -> str:
    with pytest.raises(InputError) as info:
        call(*args, **kwargs)
    text = str(info.value)
    assert "\n" not in text
    return text


def test_defaults_are_documented_values():
    limits = Limits()
    assert limits.intervals == 2000 and limits.steps_per_interval == 20
    assert limits.shooting_steps == 20_000
    assert limits.collocation_degree == 9
    assert (limits.integration_steps, limits.nlp_variables) == (200_000, 40_000)
    assert (limits.horizon_s, limits.brackets) == (1000.0, 4000)
    assert (limits.file_bytes, limits.nesting) == (1 << 20, 32)
    with pytest.raises(dataclasses.FrozenInstanceError):
        limits.intervals = 5  # type: ignore[misc]


def test_shipped_problems_pass_the_default_limits():
    limits = Limits()
    for name in OCP_PROBLEMS:
        source = rio.resolve(name)
        problem, gaits = rio.load_ocp_problem(source)
        check_ocp(problem, limits, source.path)
        for gait in gaits.values():
            check_simulation(gait, 1000, limits, source.path)
    for name in ("paper_forward", "paper_rotary"):
        source = rio.resolve(name)
        check_simulation(rio.load_simulation(source), 1000, limits, source.path)


def test_too_many_intervals_names_file_key_value_limit_and_flag():
    text = message(check_ocp, small(intervals=1_000_000), Limits(), SRC)
    assert text == ("problems/x.toml: key 'ocp.intervals': 1000000 exceeds the limit of 2000 "
                    "(raise it with --limit intervals=N)")


def test_override_raises_a_limit():
    problem = small(intervals=3000)
    with pytest.raises(InputError):
        check_ocp(problem, Limits(), SRC)
    limits = Limits().with_overrides(["intervals=5000", "horizon_s=2e3", "nlp_variables=60000"])
    assert limits.intervals == 5000 and limits.horizon_s == 2000.0
    check_ocp(problem, limits, SRC)
    assert Limits().with_overrides([]) == Limits()


@pytest.mark.parametrize(("item", "expected"), [
    ("intervals", "--limit 'intervals': expected NAME=VALUE"),
    ("bogus=3", "unknown limit 'bogus' (known: intervals,"),
    ("intervals=1.5", "--limit intervals='1.5': expected an integer >= 1"),
    ("intervals=0", "expected an integer >= 1"),
    ("intervals=" + "9" * 5000, "expected an integer >= 1"),
    ("horizon_s=nan", "expected a finite number > 0"),
    ("horizon_s=-1", "expected a finite number > 0"),
])
def test_bad_overrides_name_the_flag(item, expected):
    text = message(Limits().with_overrides, [item])
    assert text.startswith("--limit") and expected in text and len(text) < 300


@pytest.mark.parametrize(("changes", "key", "limit"), [
    ({"steps_per_interval": 101}, "ocp.steps_per_interval", "steps_per_interval=N"),
    ({"intervals": 1000, "steps_per_interval": 21}, "ocp.steps_per_interval",
     "steps_per_interval=N"),
    ({"intervals": 1000, "steps_per_interval": 20}, None, None),
    ({"horizon": 1001.0}, "ocp.horizon", "horizon_s=N"),
    ({"transcription": "collocation", "collocation_degree": 10}, "ocp.collocation_degree",
     "collocation_degree=N"),
    ({"transcription": "collocation", "collocation_degree": 9, "intervals": 2000},
     "ocp.intervals", "nlp_variables=N"),
    ({"horizon": 100.0, "intervals": 600, "guesses": ("gait:paper_forward",)},
     "guess.candidates", "integration_steps=N"),
])
def test_each_ocp_size_is_limited(changes, key, limit):
    if key is None:  # exactly at the limits: accepted; one step less allowed: refused
        check_ocp(small(**changes), Limits(), SRC)
        key, limit = "ocp.steps_per_interval", "shooting_steps=N"
        text = message(check_ocp, small(**changes), Limits(shooting_steps=19_999), SRC)
        assert "(1000 intervals x 20 = 20000 RK4 steps)" in text
    else:
        text = message(check_ocp, small(**changes), Limits(), SRC)
    assert text.startswith(f"{SRC}: key '{key}': ") and f"--limit {limit}" in text


def test_gait_boundary_time_is_limited():
    gait = rio.load_simulation(rio.resolve("paper_forward"))
    shape = (0.0, 0.1, 0.0, 0.1)
    problem = OcpProblem("x", GaitBoundary(gait, 101.0), BoundaryState((0.1, 0, 0, *shape)))
    text = message(check_ocp, problem, Limits(), SRC)
    assert "key 'start.time': 101.0" in text and "integration_steps=N" in text


def test_nlp_variable_count():
    assert nlp_variables(small(intervals=50)) == 12 * 51 + 4 * 50
    assert nlp_variables(small(intervals=50, transcription="collocation",
                               collocation_degree=3)) == 12 * 51 + 4 * 50 + 12 * 3 * 50


@pytest.mark.parametrize("name", sorted(named_robots()))
def test_control_sizes_are_those_of_the_built_control_models(name):
    # the limit counts from the description; the built models are the independent truth
    robot = load_robot(name)
    nx, nu = control_sizes(robot)
    for kind in ("full", "reduced"):
        try:
            model = control_model(kind, robot)
        except InputError:  # no reduced model (fiber dimension 0 or 2)
            assert kind == "reduced"
            continue
        assert (model.nx, model.full.u.numel()) == (nx, nu), kind
    if name == "rollerblader":  # the paper's layouts (core.layout), an independent count
        assert (nx, nu) == (len(FULL_STATE), len(U)) == (12, 4)


def test_the_snakeboard_nlp_is_counted_with_its_own_sizes():
    problem = ro.load_problem("snakeboard_forward")  # N = 80; state (q, v) = 6 + 4, 3 inputs
    assert control_sizes(problem.robot) == (10, 3)
    assert nlp_variables(problem) == 10 * 81 + 3 * 80


def test_simulation_limits():
    gait = rio.load_simulation(rio.resolve("paper_forward"))
    long = dataclasses.replace(gait, duration=300.0)
    text = message(check_simulation, long, 1000, Limits(), SRC)
    assert "key 'simulation.duration': 300.0" in text and "integration_steps=N" in text
    check_simulation(long, 1000, Limits(integration_steps=400_000), SRC)
    assert "horizon_s=N" in message(check_simulation, dataclasses.replace(gait, duration=2e3),
                                    10, Limits(), SRC)
    text = message(check_simulation, gait, 10, Limits(), SRC)
    assert "key 'gait.gamma1.period'" in text and "20 integration steps at 10 steps/s" in text
    assert "steps per second" in message(check_simulation, gait, 0, Limits(), SRC)


def test_bracket_limit_admits_degree_6_and_refuses_degree_7():
    check_brackets(5, 6, Limits(), state_dim=12)  # as `make results` runs it
    text = message(check_brackets, 5, 7, Limits(), state_dim=12)
    assert text.startswith("--degree 7: ") and "--limit brackets=N" in text
    check_brackets(5, 7, Limits(brackets=20_000, bracket_cost=20_000_000), state_dim=12)
    start = time.monotonic()
    with pytest.raises(InputError):
        check_brackets(5, 10**9, Limits(), state_dim=12)
    with pytest.raises(InputError):  # past the cost, however large the basis limit
        check_brackets(5, 10**9, Limits(brackets=10**18), state_dim=12)
    check_brackets(1, 10**9, Limits(), state_dim=12)
    assert time.monotonic() - start < 1.0


# (generators, degree, state dimension) of every command of `make controllability`
MAKE_CONTROLLABILITY = {"rollerblader full 6": (5, 6, 12), "snakeboard 6": (4, 6, 10),
                        "chaplygin_sleigh 5": (1, 5, 6), "sleigh_rotor 6": (2, 6, 7),
                        "roller_racer 8": (2, 8, 6), "roller_walker_4 kinematic 3": (11, 3, 11),
                        "three_skate 4": (4, 4, 9), "trailer 4": (5, 4, 13),
                        "wheeled_skater 6": (3, 6, 8)}


def test_bracket_cost_counts_the_state_and_refuses_the_snakeboard_at_degree_7(capsys):
    # issue 22: the snakeboard at degree 7 (3304 brackets, under the basis limit) ran for
    # 28 s to over 60 s and 1.4 GB; the estimate counts the state size and the degree too
    for fields_, degree, n in MAKE_CONTROLLABILITY.values():
        check_brackets(fields_, degree, Limits(), state_dim=n)  # passes, as make runs it
    assert hall_basis_size(4, 7) < Limits().brackets
    text = message(check_brackets, 4, 7, Limits(), state_dim=10)
    assert text.startswith("--degree 7: ") and "--limit bracket_cost=N" in text
    assert "lower --degree" in text and "10 states" in text
    check_brackets(4, 7, Limits(bracket_cost=4_000_000), state_dim=10)
    # the command: refused in one line before any bracket is computed
    from rollerblader_ocp.cli import main

    assert main(["controllability", "--robot", "snakeboard", "--degree", "7"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--degree 7" in err and "bracket_cost=N" in err


def test_hall_basis_size_matches_the_basis():
    assert hall_basis_size(5, 6) == 3409 and hall_basis_size(5, 7) == 14569
    assert hall_basis_size(3, 4) == len(hall_basis(3, 4))


def test_too_short_durations_are_refused():
    gait = rio.load_simulation(rio.resolve("paper_forward"))
    text = message(check_simulation, dataclasses.replace(gait, duration=1e-300), 1000, Limits(),
                   SRC)
    assert "key 'simulation.duration': 1e-300 s is shorter than one integration step" in text
    text = message(check_ocp, small(horizon=1e-300), Limits(), SRC)
    assert text.startswith(f"{SRC}: key 'ocp.horizon': 1e-300 s is shorter than")
