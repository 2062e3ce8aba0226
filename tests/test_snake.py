"""The three-link kinematic snake (issue 24): GSP's closed-form connection, the circle stroke
through the singular set by every route the robot offers, and the crossing refusals.

The independent reference is the Geometric System Plotter's closed form of
``sysf_three_link_kinematic`` (``R = L = 1/6``, body frame on the middle link,
``xi = -A(alpha) alpha'``)::

    A = R / (R (sin a1 - sin a2) + L sin(a1 - a2)) [[R + L cos a2, R + L cos a1],
                                                    [0, 0],
                                                    [sin a2, sin a1]]

with GSP's ``a1 = -b1`` (GSP measures the middle link from the rear one, the description the
rear link from the middle one) and ``a2 = b2``.  :func:`magnus_pose` integrates it with
numpy alone: the fourth-order Magnus method on the two Gauss-Legendre nodes of each step
(never on the singular instants) and the exponential of se(2), nothing of the package.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace

import numpy as np
import pytest

from rollerblader_ocp.cli import main
from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.model.kinematic import KinematicModel
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.motion import routes
from rollerblader_ocp.motion.simulation import simulate
from rollerblader_ocp.robot.registry import load_robot, robot_path

AMPLITUDE, OMEGA = 1.0, 2.0 * math.pi
"""problems/kinematic_snake_circle.toml: a1 = A cos wt, a2 = A cos(wt + pi/2)."""
CROSSINGS = (0.375, 0.875)
"""Where it crosses a1 = a2 in its one period: cos wt = -sin wt."""


def gsp_connection(a1: float, a2: float, R: float = 1 / 6, L: float = 1 / 6) -> np.ndarray:
    """GSP's ``A(alpha)`` (3 x 2), its sign convention ``xi = -A alpha'``."""
    den = R * (math.sin(a1) - math.sin(a2)) + L * math.sin(a1 - a2)
    return R / den * np.array([[R + L * math.cos(a2), R + L * math.cos(a1)], [0.0, 0.0],
                               [math.sin(a2), math.sin(a1)]])


def stroke_velocity(t: float) -> np.ndarray:
    """GSP's body velocity along the circle stroke at time ``t`` (never on the set)."""
    a = AMPLITUDE * np.array([math.cos(OMEGA * t), math.cos(OMEGA * t + math.pi / 2)])
    rate = -AMPLITUDE * OMEGA * np.array([math.sin(OMEGA * t), math.sin(OMEGA * t + math.pi / 2)])
    return -gsp_connection(*a) @ rate


def se2_exp(v: np.ndarray) -> np.ndarray:
    """``exp(hat(v))`` as a pose ``(x, y, theta)``."""
    vx, vy, w = v
    a, b = (1 - w * w / 6, w / 2) if abs(w) < 1e-8 else (math.sin(w) / w, (1 - math.cos(w)) / w)
    return np.array([a * vx - b * vy, b * vx + a * vy, w])


def compose(g: np.ndarray, d: np.ndarray) -> np.ndarray:
    c, s = math.cos(g[2]), math.sin(g[2])
    return np.array([g[0] + c * d[0] - s * d[1], g[1] + s * d[0] + c * d[1], g[2] + d[2]])


def bracket(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The se(2) bracket ``(w_a J v_b - w_b J v_a, 0)``."""
    return np.array([-a[2] * b[1] + b[2] * a[1], a[2] * b[0] - b[2] * a[0], 0.0])


def magnus_pose(duration: float, steps: int) -> np.ndarray:
    """``g' = g hat(xi)`` from the identity by ``steps`` fourth-order Magnus steps."""
    h, g = duration / steps, np.zeros(3)
    c1, c2 = 0.5 - math.sqrt(3) / 6, 0.5 + math.sqrt(3) / 6
    for k in range(steps):
        x1, x2 = stroke_velocity((k + c1) * h), stroke_velocity((k + c2) * h)
        g = compose(g, se2_exp(0.5 * h * (x1 + x2) + math.sqrt(3) / 12 * h * h * bracket(x1, x2)))
    return g


@pytest.fixture(scope="module")
def reference() -> np.ndarray:
    fine, finer = magnus_pose(1.0, 2000), magnus_pose(1.0, 4000)
    assert np.max(np.abs(fine - finer)) < 1e-12  # fourth order: converged
    return finer


@pytest.fixture(scope="module")
def circle():
    return rio.load_simulation(rio.resolve("kinematic_snake_circle"))


def test_the_snakes_connection_is_gsps_closed_form_with_a1_equal_to_minus_b1():
    kinematic = KinematicModel(MechanicalModel(load_robot("kinematic_snake")))
    for b1, b2 in [(0.3, 0.2), (-0.7, 0.1), (1.2, -0.4), (-1.0, -0.9), (0.5, 1.4)]:
        ours = np.asarray(kinematic.connection([b1, b2]), dtype=float)
        gsp = gsp_connection(-b1, b2) @ np.diag([-1.0, 1.0])  # d(a1, a2) = diag(-1, 1) d(b1, b2)
        assert np.max(np.abs(ours - gsp)) < 1e-13 * max(1.0, np.max(np.abs(gsp))), (b1, b2)


def test_unequal_lengths_pin_gsps_R_to_the_outer_links_and_L_to_the_middle_one(tmp_path):
    # GSP's R is an outer link's joint-to-wheel length, L the middle link's half-length
    text = robot_path("kinematic_snake").read_text()
    text = text.replace('anchor = ["-l", 0.0]', 'anchor = ["-lm", 0.0]').replace(
        'anchor = ["l", 0.0]', 'anchor = ["lm", 0.0]').replace(
        'point = ["l", 0.0]', 'point = ["lo", 0.0]').replace(
        "[parameters]\n", "[parameters]\nlm = 0.25\nlo = 0.1\n")
    path = tmp_path / "long_middle.toml"
    path.write_text(text)
    kinematic = KinematicModel(MechanicalModel(load_robot(str(path))))
    for b1, b2 in [(0.3, 0.2), (-0.7, 0.1), (1.2, -0.4)]:
        ours = np.asarray(kinematic.connection([b1, b2]), dtype=float)
        gsp = gsp_connection(-b1, b2, R=0.1, L=0.25) @ np.diag([-1.0, 1.0])
        assert np.max(np.abs(ours - gsp)) < 1e-13 * max(1.0, np.max(np.abs(gsp)))


@pytest.mark.parametrize(("route", "tolerance"), [("kinematic", 1e-11), ("full", 1e-8)])
def test_the_circle_stroke_crosses_the_singular_set_and_agrees_with_gsp(circle, reference,
                                                                        route, tolerance):
    # every route the snake offers (it has no reduced model): the kinematic route by
    # Gauss-Legendre steps (measured 3e-13), the full route by CVODES at 1e-10 between the
    # crossings (measured 6e-9, its tolerance's drift over a period)
    problem = circle if route == "kinematic" else replace(circle, route="full",
                                                          xi0=(None, None, None))
    result = simulate(problem)
    assert np.max(np.abs(result.g[-1] - reference)) < tolerance
    times = [t for t, _ in result.crossings]
    assert np.allclose(times, CROSSINGS, atol=1e-9, rtol=0.0)
    for _, (b1, b2) in result.crossings:  # GSP's a1 = a2
        assert abs(b1 + b2) < 1e-9
    assert np.isfinite(result.xi).all() and np.max(np.abs(result.xi)) < 5.0
    k = int(np.argmin(np.abs(result.t - CROSSINGS[0])))  # a sample on the set: the limit
    assert np.max(np.abs(result.xi[k] - stroke_velocity(CROSSINGS[0] + 1e-7))) < 1e-5


@pytest.mark.slow
def test_a_crossing_in_the_middle_of_a_step_takes_four_stages(circle, reference):
    # at 500 steps/s the crossing t = 0.375 falls on the 3-stage method's middle node,
    # where eq. (15)'s 0/0 would be evaluated: the sweep takes 4 stages, whose nodes miss it
    grid = np.linspace(0.0, 1.0, 501)
    assert routes.sweep_stages(routes.driven_crossings(
        MechanicalModel(circle.robot), circle, grid), grid) == 4
    result = simulate(circle, steps_per_second=500)
    assert np.max(np.abs(result.g[-1] - reference)) < 1e-11


def test_the_full_route_crosses_within_one_or_two_output_steps():
    grid = np.linspace(0.0, 1.0, 1001)
    assert routes.crossing_windows(grid, [0.375, 0.8745]) == [(374, 376), (874, 875)]
    assert routes.crossing_windows(grid, [0.0, 1.0]) == [(0, 1), (999, 1000)]


@pytest.mark.slow
def test_simulate_names_the_crossings_in_its_summary_and_output(tmp_path, capsys):
    out = tmp_path / "circle"
    assert main(["simulate", "kinematic_snake_circle", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "crossed the constraints' singular set at t = 0.375, 0.875 s (removable" in printed
    summary = json.loads((out / "simulation.json").read_text())
    assert summary["route"] == "kinematic"
    assert [c["t"] for c in summary["singular_crossings"]] == pytest.approx(CROSSINGS, abs=1e-9)
    assert set(summary["singular_crossings"][0]["shape"]) == {"b1", "b2"}


def _gait_file(tmp_path, b1: str, b2: str, route: str = "kinematic") -> str:
    path = tmp_path / "bad.toml"
    path.write_text(f"""robot = "kinematic_snake"
[simulation]
duration = 1.0
route = "{route}"
[gait.b1]
{b1}
period = 1.0
[gait.b2]
{b2}
period = 1.0
""")
    return str(path)


@pytest.mark.parametrize("route", ["kinematic", "full"])
def test_a_crossing_where_the_velocity_has_no_limit_is_refused_with_shape_time_and_why(
        tmp_path, capsys, route):
    # b2 held straight while b1 swings through 0: at b1 = b2 = 0 the three axles are
    # parallel and b1' != b2', so the rear wheel would have to slide: xi has a pole
    path = _gait_file(tmp_path, "offset = 0.0\namplitude = 0.5\nphase = 1.0",
                      "offset = 0.0\namplitude = 0.0", route)
    assert main(["simulate", path, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.toml: key 'gait': the driven shape crosses the " \
        "singular set where the body velocity has no finite limit" in err, err
    t = float(re.search(r"at t = ([0-9.e+-]+) s", err).group(1))
    assert t == pytest.approx((math.pi - 1.0) / (2 * math.pi), abs=1e-4)
    assert "b2 = 0)" in err and "a pole" in err and "shift the gait's offsets or phases" in err
    assert not (tmp_path / "out").exists()


def test_a_path_held_on_the_singular_set_is_refused(tmp_path, capsys):
    path = _gait_file(tmp_path, "offset = 0.0\namplitude = 0.3", "offset = 0.0\namplitude = -0.3")
    assert main(["simulate", path]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "bad.toml: key 'gait': the driven shape stays on the singular set" in err


def test_robots_states_the_fiber_and_names_the_singular_set_once(capsys):
    assert main(["robots", "kinematic_snake"]) == 0
    out = capsys.readouterr().out
    assert "fiber dimension  0 over the joint bounds (1 on the singular set b1 + b2 = 0)" in out
    assert "singular set     b1 + b2 = 0: where the contacts' constraints" in out
    assert "models           full, minimal, kinematic\n" in out
    assert "fiber dimension 0 over its joint bounds (1 on the singular set b1 + b2 = 0); use " \
           "the kinematic model" in out  # the reduced model's refusal says the same
    assert "0, 1" not in out
    assert main(["robots"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines()
                if x.startswith("kinematic_snake"))
    assert "fiber 0 (1 on the singular set b1 + b2 = 0)  full, minimal, kinematic" in line


def ours_connection(b1: float, b2: float) -> np.ndarray:
    """GSP's connection in the description's coordinates: ``A(b) = A_gsp(-b1, b2) diag(-1, 1)``."""
    return gsp_connection(-b1, b2) @ np.diag([-1.0, 1.0])


def closed_form_curvature(b1: float, b2: float, h: float = 1e-5) -> np.ndarray:
    """``F = d_b1 omega_b2 - d_b2 omega_b1 + [omega_b1, omega_b2]``, ``omega = -A``, with the
    derivatives of the closed form by central differences (error ~ h^2)."""
    def omega(x, y):
        return -ours_connection(x, y)

    d1 = (omega(b1 + h, b2) - omega(b1 - h, b2)) / (2 * h)
    d2 = (omega(b1, b2 + h) - omega(b1, b2 - h)) / (2 * h)
    w = omega(b1, b2)
    return d1[:, 1] - d2[:, 0] + bracket(w[:, 0], w[:, 1])


def test_geometry_samples_gsps_connection_and_curvature():
    # the geometry command's own path (its model, slice and sampling), without figures
    from rollerblader_ocp.app.geometry import geometry_model, geometry_slice
    from rollerblader_ocp.model.geometry import (
        SliceGeometry,
        sample,
        shape_space,
        show_singular_set,
    )

    model = geometry_model(load_robot("kinematic_snake"))
    assert isinstance(model, KinematicModel)
    space = shape_space(model)
    field = sample(SliceGeometry(model, space.axes), show_singular_set(
        model, geometry_slice(space, grid=9)))
    assert field.kinematic and not np.isfinite(field.sigma).any()
    assert len(field.slice.singular.curves) == 1  # the line b1 + b2 = 0
    assert np.max(np.abs(np.sum(field.slice.singular.curves[0], axis=1))) < 1e-9
    checked = 0
    for j, b2 in enumerate(field.b):
        for i, b1 in enumerate(field.a):
            if field.mask[j, i]:
                continue
            omega = -ours_connection(b1, b2)
            assert np.max(np.abs(field.omega_a[:, j, i] - omega[:, 0])) < 1e-12
            assert np.max(np.abs(field.omega_b[:, j, i] - omega[:, 1])) < 1e-12
            F = closed_form_curvature(b1, b2)
            assert np.max(np.abs(field.F[:, j, i] - F)) < 1e-7 * max(1.0, np.max(np.abs(F)))
            checked += 1
    assert checked >= 60


@pytest.mark.slow
def test_the_geometry_command_writes_the_kinematic_fields_and_the_loop_check(tmp_path, capsys):
    out = tmp_path / "geometry"
    assert main(["geometry", "--robot", "kinematic_snake", "--grid", "9", "--out",
                 str(out)]) == 0
    printed = capsys.readouterr().out
    assert "the kinematic model: no momentum, no sigma_rr" in printed
    summary = json.loads((out / "geometry.json").read_text())
    assert summary["model"] == "kinematic"
    assert summary["figures"] == ["connection.png", "curvature.png"]  # no sigma
    loop = summary["loop_check"]  # the small loop nets the curvature's flux, to O(eps)
    assert loop["flux_relative_error"] < 1e-2 and loop["momentum_effect"]["xi_x"] == 0.0


def test_the_kinematic_snake_is_stlc_off_its_singular_set_and_refused_on_it(capsys):
    from rollerblader_ocp.controllability.robot import robot_report

    # two shape rates span two directions, their bracket a third, degree 3 the rest: Chow
    rep = robot_report(load_robot("kinematic_snake"), (0.5, 0.5), "kinematic", 3)
    assert rep["rank_by_degree"] == [2, 3, 5] and rep["verdict"] == "STLC"
    assert rep["driftless"] and "Chow" in rep["reason"]
    # the default shape (straight, every axle parallel) is on the set: refused, not a crash
    assert main(["controllability", "--robot", "kinematic_snake", "--model", "kinematic",
                 "--degree", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "robots/kinematic_snake.toml: --model kinematic at the " \
        "default shape 0,0 (each joint coordinate nearest 0 within its bounds; give another " \
        "with --shape): the shape is on the constraints' singular set" in err, err
    assert "use the full model" in err


@pytest.mark.parametrize("route", ["kinematic", "full"])
def test_a_gait_that_starts_straight_starts_on_the_set_with_the_limit_velocity(route):
    # b1 = b2 = 0.5 sin(2 pi t): straight (every axle parallel) at t = 0, 0.5 and 1, where
    # b1' = b2' (GSP's a1' + a2' = 0), so xi has a limit there, as the paper's robot's start
    from rollerblader_ocp.motion.gait import Channel, Gait
    from rollerblader_ocp.motion.simulation import SimulationProblem

    gait = Gait(("b1", "b2"), (Channel(0.0, 0.5, 1.0, 0.0), Channel(0.0, 0.5, 1.0, 0.0)))
    problem = SimulationProblem("bend", gait, 1.0, robot=load_robot("kinematic_snake"),
                                route=route, xi0=(None,) * 3 if route == "full" else (0.0,) * 3)
    result = simulate(problem)
    assert [t for t, _ in result.crossings] == pytest.approx([0.0, 0.5, 1.0], abs=1e-12)
    # GSP's limit at the start: xi -> -A(a) a' = (0, 0, -pi/2) as a1 = -a2 -> 0
    assert np.max(np.abs(result.xi[0] - [0.0, 0.0, -math.pi / 2])) < 1e-9
    assert np.max(np.abs(result.g[-1])) < 1e-12  # a reciprocal gait nets nothing
