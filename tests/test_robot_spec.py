"""OCP files for described robots (``robot = "..."``): parsing, solving, reading back."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rollerblader_ocp.app.solve import solve_problem
from rollerblader_ocp.cli import main
from rollerblader_ocp.core.errors import ProblemFileError
from rollerblader_ocp.inputs import problem_file as io
from rollerblader_ocp.motion.simulation import simulate
from rollerblader_ocp.ocp.baseline import gait_inputs
from rollerblader_ocp.ocp.control_model import control_model
from rollerblader_ocp.ocp.guess import gait_guess, shape_guess
from rollerblader_ocp.ocp.method import MethodSpec
from rollerblader_ocp.ocp.problem import RobotState
from rollerblader_ocp.ocp.solve import solve
from rollerblader_ocp.results.directory import read_solution

ROOT = Path(__file__).resolve().parent.parent
SNAKE = (ROOT / "problems" / "snakeboard_forward.toml").read_text()


def problem_from(tmp_path: Path, text: str, name: str = "probe"):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return io.load_ocp_problem(io.resolve(str(path)))[0]


def test_a_snakeboard_file_names_its_robot_and_its_coordinates(tmp_path):
    problem = problem_from(tmp_path, SNAKE)
    assert problem.robot is not None and problem.robot.name == "snakeboard"
    assert isinstance(problem.start, RobotState) and len(problem.start.q) == 6
    assert problem.end.q[:3] == pytest.approx((0.5, 0.0, 0.0))
    assert problem.bounds.shape_names == ("psi", "phi_f", "phi_b")
    assert problem.bounds.shape == ((-3.0, 3.0), (-0.8, 0.8), (-0.8, 0.8))  # file over default
    assert problem.weights == (1.0, 1.0, 1.0)


def test_a_file_without_robot_is_the_papers_robot(tmp_path):
    text = (ROOT / "problems" / "point_to_point.toml").read_text()
    default = problem_from(tmp_path, text, "a")
    named = problem_from(tmp_path, 'robot = "rollerblader"\n' + text, "b")
    assert default.robot == named.robot and default.robot.name == "rollerblader"
    assert default.start == named.start and default.bounds == named.bounds


def test_parameters_of_a_described_robot_override_its_description(tmp_path):
    problem = problem_from(tmp_path, SNAKE + "\n[parameters]\nl = 0.5\n")
    assert dict(problem.robot.parameters)["l"] == 0.5


@pytest.mark.parametrize("edit, match", [
    (('robot = "snakeboard"', 'robot = "hoverboard"'), "unknown robot 'hoverboard'"),
    (("psi = 0.0\n", ""), "key 'start.psi'"),
    (("weights = [1.0, 1.0, 1.0]", "weights = [1.0, 1.0]"), "key 'cost.weights'"),
    (('candidates = ["wave", "straight"]', 'candidates = ["gait:paper_forward"]'),
     "gait 'paper_forward' drives robot 'rollerblader'"),
    (("phi_f = [-0.8, 0.8]", "gamma = [-0.8, 0.8]"), "unknown key 'bounds.gamma'"),
    (("[end]", "[end]\nd1 = 0.1"), "unknown key 'end.d1'"),
])
def test_a_bad_robot_problem_gets_one_line(tmp_path, edit, match):
    with pytest.raises(ProblemFileError, match=match) as info:
        problem_from(tmp_path, SNAKE.replace(*edit))
    assert "\n" not in str(info.value)


def test_an_unknown_parameter_is_refused(tmp_path):
    with pytest.raises(ProblemFileError, match="no parameter 'b'"):
        problem_from(tmp_path, SNAKE + "\n[parameters]\nb = 0.5\n")


@pytest.fixture(scope="module")
def snake_solution(tmp_path_factory):
    problem = problem_from(tmp_path_factory.mktemp("p"), SNAKE.replace(
        "intervals = 80", "intervals = 40"))
    return problem, solve(problem, jobs=1)


def test_snakeboard_forward_is_solved_and_verified(snake_solution):
    problem, sol = snake_solution
    assert sol.success and sol.verification.verified and sol.guess == "wave"
    assert sol.verification.final_pose_error < 1e-4
    assert sol.verification.max_constraint_residual < 1e-8
    q0, qN = sol.trajectory.q[0], sol.trajectory.q[-1]
    assert np.max(np.abs(qN[:3] - np.array([0.5, 0.0, 0.0]))) < 1e-6
    assert np.max(np.abs(qN[3:] - q0[3:])) < 1e-6


def test_snakeboard_optimum_agrees_with_collocation(snake_solution):
    # a second transcription of the same problem (Gauss-Legendre collocation) from the
    # first optimum finds the same minimum to within the discretisation error
    problem, sol = snake_solution
    from dataclasses import replace
    colloc = replace(problem, method=MethodSpec(transcription="collocation", intervals=40,
                                                collocation_degree=3))
    other = solve(colloc, jobs=1)
    assert other.success and other.verification.verified
    assert other.cost == pytest.approx(sol.cost, rel=0.01)  # 0.35 % apart at N = 40


def test_snakeboard_power_balance_along_the_optimum(snake_solution):
    # frictionless: the input work equals the change of kinetic energy; with u constant on
    # each fine interval the work there is exactly u . (r(t_k+1) - r(t_k))
    _, sol = snake_solution
    fine = sol.verification.fine
    pieces = np.einsum("ij,ij->i", fine.u, np.diff(fine.shape, axis=0))
    energy = fine.kinetic_energy()
    assert abs(float(np.sum(pieces)) - (energy[-1] - energy[0])) < 1e-6 * np.sum(np.abs(pieces))
    assert np.max(np.abs(energy[[0, -1]])) < 1e-9  # rest to rest


def test_solve_and_plot_a_described_robot_from_the_cli(tmp_path, capsys):
    src = tmp_path / "snake.toml"
    src.write_text(SNAKE.replace("intervals = 80", "intervals = 40"))
    out = tmp_path / "out"
    assert main(["solve", str(src), "--out", str(out), "--no-animation", "--quiet",
                 "--json", "--compile", "never"]) == 0
    summary = json.loads((out / "solution.json").read_text())
    assert summary["robot"] == "snakeboard" and summary["verified"]
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert header == ("t,x,y,theta,psi,phi_f,phi_b,xdot,ydot,thetadot,psidot,phi_fdot,"
                      "phi_bdot,tau_psi,tau_phi_f,tau_phi_b")
    record = read_solution(out)
    assert record.trajectory.model.robot.name == "snakeboard"
    assert record.cost == pytest.approx(summary["cost"], rel=1e-12)
    capsys.readouterr()
    assert main(["plot", str(out), "--no-animation"]) == 0
    for name in ("motion", "shape", "inputs", "effort", "convergence"):
        assert (out / f"{name}.png").stat().st_size > 10_000
    assert math.isfinite(summary["cost"])


def test_the_rollerblader_solves_the_same_through_its_description(tmp_path):
    # one rest-to-rest problem without a robot key (the default robot) and naming the
    # description's file: the same robot, iterations and optimum, bit for bit
    text = """
[ocp]
model = "full"
horizon = 1.0
intervals = 30
steps_per_interval = 2
[start]
gamma1 = 0.3
d1 = 0.12
gamma2 = -0.3
d2 = 0.12
[end]
dx = 0.03
[guess]
candidates = ["straight"]
[ipopt]
mu_strategy = "adaptive"
"""
    hand = problem_from(tmp_path, text, "hand")
    described = problem_from(tmp_path, f'robot = "{ROOT / "robots" / "rollerblader.toml"}"\n'
                             + text, "described")
    assert hand.robot == described.robot and hand.robot.name == "rollerblader"
    a, b = solve(hand, jobs=1), solve(described, jobs=1)
    assert a.verification.verified and b.verification.verified
    assert a.iterations == b.iterations
    assert b.cost == a.cost  # the same expression graph: the same optimum, bit for bit
    assert np.array_equal(a.trajectory.q, b.trajectory.q)
    assert np.array_equal(a.trajectory.u, b.trajectory.u)


# ------------------------------------------------------------------ keep-out disks
KEEP_Q = (0.1, -0.2, 0.7, 0.3, 0.2, -0.1)  # x, y, theta, psi, phi_f, phi_b


def test_a_keep_out_disk_on_a_described_robots_contact_is_its_hand_computed_clearance():
    from rollerblader_ocp.model.mechanics import MechanicalModel
    from rollerblader_ocp.ocp.constraint import KeepOut

    model = MechanicalModel(io.load_robot("snakeboard"))
    x, y, theta = KEEP_Q[:3]
    half, c, r = 0.4, (0.3, 0.1), 0.05  # axles at (+-l, 0) on the board (l = 0.4), wheels on them
    front = (x + half * math.cos(theta), y + half * math.sin(theta))
    back = (x - half * math.cos(theta), y - half * math.sin(theta))

    def g(p):
        return (p[0] - c[0]) ** 2 + (p[1] - c[1]) ** 2 - r**2

    for body, points in [("front_wheels", [front]), ("back_wheels", [back]),
                         ("body", [(x, y)]), ("contacts", [front, back]),
                         ("all", [(x, y), front, back])]:
        fn, lb, ub = KeepOut(c, r, body).node_function(model)
        assert np.asarray(fn(KEEP_Q), float).ravel() == pytest.approx(
            [g(p) for p in points], abs=1e-12)
        assert lb.tolist() == [0.0] * len(points) and np.isinf(ub).all()
    clearance = KeepOut(c, r, "front_wheels").clearance(model, np.array([KEEP_Q]))
    assert clearance == pytest.approx(math.dist(front, c) - r, abs=1e-12)


def test_a_keep_out_body_the_robot_lacks_is_refused_naming_its_bodies(tmp_path):
    disk = '\n[[keep_out]]\ncenter = [0.25, 0.0]\nradius = 0.05\nbody = "skates"\n'
    with pytest.raises(ProblemFileError) as info:
        problem_from(tmp_path, SNAKE + disk)
    assert str(info.value) == (
        f"{tmp_path / 'probe.toml'}: key 'keep_out[0].body': expected one of body, "
        "platform, front_wheels, back_wheels, contacts, wheels, all, got 'skates'")
    default = problem_from(tmp_path, SNAKE + disk.replace('body = "skates"\n', ""))
    assert [k.as_dict() for k in default.keep_out] == [
        {"center": [0.25, 0.0], "radius": 0.05, "body": "body"}]


def test_the_papers_platform_and_skates_keep_their_meaning(tmp_path):
    from rollerblader_ocp.ocp.constraint import KeepOut
    from rollerblader_ocp.paper.model import paper_model
    from rollerblader_ocp.paper.oracle import FullModel
    from rollerblader_ocp.paper.parameters import Parameters

    text = (ROOT / "problems" / "keep_out.toml").read_text()
    assert [k.body for k in problem_from(tmp_path, text).keep_out] == ["platform"]
    with pytest.raises(ProblemFileError, match="expected one of body, platform, skate1, "
                       "skate2, contacts, skates, all, got 'wheels'"):
        problem_from(tmp_path, text.replace('body = "platform"', 'body = "wheels"'))
    model, oracle = paper_model(), FullModel(Parameters())  # the hand-written skates
    q = np.array([0.1, -0.2, 0.7, 0.3, 0.12, -0.4, 0.14])
    c, r = (0.3, 0.1), 0.05
    s1, s2 = (np.asarray(s, float).ravel() for s in oracle.skate_positions(q))
    hand = {"platform": [q[:2]], "skates": [s1, s2], "skate2": [s2],
            "all": [q[:2], s1, s2]}
    for body, points in hand.items():
        g = np.asarray(KeepOut(c, r, body).node_function(model)[0](q), float).ravel()
        assert g == pytest.approx([np.sum((p - c) ** 2) - r**2 for p in points], abs=1e-12)
    for alias, name in [("platform", "body"), ("skates", "contacts")]:
        g_alias, g_name = (np.asarray(KeepOut(c, r, b).node_function(model)[0](q), float)
                           for b in (alias, name))
        assert np.array_equal(g_alias, g_name)


def test_a_described_robot_entering_a_disk_between_nodes_fails_verification(tmp_path):
    from types import SimpleNamespace

    from rollerblader_ocp.app.solve import failure_reason
    from rollerblader_ocp.ocp.control_model import control_model
    from rollerblader_ocp.ocp.verify import verify

    disk = '\n[[keep_out]]\ncenter = [0.25, 0.0]\nradius = 0.05\nbody = "all"\n'
    problem = problem_from(tmp_path, SNAKE + disk)
    model = control_model("full", problem.robot)
    data = np.genfromtxt(ROOT / "results" / "snakeboard_forward" / "trajectory.csv",
                         delimiter=",", skip_header=1)
    t, q, qdot, u = data[:, 0], data[:, 1:7], data[:, 7:13], data[:-1, 13:16]
    X = np.array([model.encode_loose(a, b) for a, b in zip(q, qdot, strict=True)])
    v = verify(problem, model, X, u, t=t)  # snakeboard_forward's optimum runs through it
    assert not v.verified and v.final_pose_error < 1e-4
    clear = np.hypot(v.fine.q[:, 0] - 0.25, v.fine.q[:, 1]).min() - 0.05  # the body origin
    assert v.min_keep_out_clearance == pytest.approx(clear, abs=1e-12)
    assert -0.05 <= v.min_keep_out_clearance < -0.049
    reason = failure_reason(SimpleNamespace(success=True, verification=v))
    assert reason.startswith("the re-simulation enters a keep-out disk by 0.05")


def test_snakeboard_keep_out_result_goes_around_its_disk():
    summary = json.loads((ROOT / "results" / "snakeboard_keep_out" / "solution.json")
                         .read_text())
    assert summary["verified"] and summary["keep_out"] == [{"center": [0.25, 0.0],
                                                            "radius": 0.06}]
    assert -1e-3 <= summary["verification"]["min_keep_out_clearance"] <= 0.0
    data = np.genfromtxt(ROOT / "results" / "snakeboard_keep_out" / "trajectory.csv",
                         delimiter=",", names=True)
    assert np.min(np.hypot(data["x"] - 0.25, data["y"]) - 0.06) >= -1e-6  # at the nodes
    assert np.max(np.abs(data["y"])) > 0.05  # the board centre detours


# ---------------------------------------------------------------- gait and shape guesses
def _snakeboard_with(guess: str):
    source = io.resolve("snakeboard_forward",
                        overrides=["ocp.intervals=20", f"guess.candidates=[\"{guess}\"]"])
    problem, gaits = io.load_ocp_problem(source)
    model = control_model(problem.model, problem.robot)
    t = np.linspace(0.0, problem.horizon, problem.intervals + 1)
    return problem, gaits, model, t


def test_a_shape_guess_follows_the_robots_own_gait_file_with_consistent_velocities():
    # shape:snakeboard_drive: psi = sin(2 pi t), phi_f = 0.5 sin(2 pi t), phi_b = -phi_f
    problem, gaits, model, t = _snakeboard_with("shape:snakeboard_drive")
    X, U = shape_guess(problem, model, t, gaits["snakeboard_drive"])
    assert X.shape == (21, model.nx) and U.shape == (20, 3) and not U.any()
    Q, QD = model.to_full(X)
    for k, tk in enumerate(t):
        q, qdot = Q[k], QD[k]
        s = np.sin(2 * np.pi * tk)
        np.testing.assert_allclose(q[3:], [s, 0.5 * s, -0.5 * s], atol=1e-12)
        np.testing.assert_allclose(q[:3], [0.5 * tk / 4.0, 0.0, 0.0], atol=1e-12)  # straight
        W = np.asarray(model.full.constraint_forms(q), dtype=float)
        np.testing.assert_allclose(W @ qdot, 0.0, atol=1e-12)  # the wheels roll


def test_a_gait_guess_is_the_robots_simulation_from_the_problems_start():
    problem, gaits, model, t = _snakeboard_with("gait:snakeboard_drive")
    # issue 21: the snakeboard's joints are all actuated and its gait is on the reduced route,
    # so its guess carries the inverse-dynamics inputs that drive the gait, as the paper's
    gait = gaits["snakeboard_drive"]
    X, U = gait_guess(problem, model, t, gait)
    sim = simulate(gait, steps_per_second=400)  # same start, rest
    mid = 0.5 * (t[:-1] + t[1:])
    driving = gait_inputs(replace(gait, duration=problem.horizon), mid)
    np.testing.assert_array_equal(U, driving)
    assert np.max(np.abs(U)) > 1e-3  # inputs that move the joints, not zeros
    Q, QD = model.to_full(X)
    for k, tk in enumerate(t):
        q, qdot = Q[k], QD[k]
        j = int(np.argmin(np.abs(sim.trajectory.t - tk)))
        np.testing.assert_allclose(q, sim.trajectory.q[j], atol=1e-9)
        W = np.asarray(model.full.constraint_forms(q), dtype=float)
        np.testing.assert_allclose(W @ qdot, 0.0, atol=1e-9)


@pytest.mark.parametrize(("guess", "owner"), [("gait:paper_forward", "rollerblader"),
                                              ("shape:wheeled_skater_stroke", "wheeled_skater")])
def test_a_gait_file_of_another_robot_is_refused_naming_both(capsys, guess, owner):
    assert main(["solve", "snakeboard_forward", "--set", "guess.candidates=[]",
                 "--guess", guess, "--out", "/nonexistent/never"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "key 'guess.candidates'" in err
    assert "a gait file of robot 'snakeboard'" in err and f"drives robot '{owner}'" in err


def _named_rollerblader(tmp_path: Path, candidates: str, ocp_extra: str = "") -> Path:
    """snakeboard_forward on a snakeboard description saved as ``rollerblader.toml``: a robot
    that has the paper robot's name and not its description."""
    (tmp_path / "rollerblader.toml").write_text((ROOT / "robots" / "snakeboard.toml")
                                                .read_text())
    path = tmp_path / "impostor.toml"
    path.write_text(SNAKE.replace('robot = "snakeboard"', 'robot = "rollerblader.toml"')
                    .replace('candidates = ["wave", "straight"]', f"candidates = {candidates}")
                    .replace("[ocp]\n", f"[ocp]\n{ocp_extra}"))
    return path


@pytest.mark.parametrize(("candidates", "extra", "key"), [
    ('["shape:paper_forward"]', "", "guess.candidates"),   # exit 3: IndexError
    ('["straight"]', 'baseline = "paper_forward"\n', "ocp.baseline"),  # exit 3: matmul
    ('["gait:paper_forward"]', "", "guess.candidates"),    # the simulation's message, no key
])
def test_a_gait_of_a_robot_with_the_same_name_and_another_description_is_refused(
        tmp_path, capsys, candidates, extra, key):
    # a robot is recognised by its description, never by its name: the check compared names
    path = _named_rollerblader(tmp_path, candidates, extra)
    assert main(["solve", str(path), "--quiet", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err == (f"rollerblader-ocp: error: {path}: key '{key}': expected a gait file of "
                   "robot 'rollerblader'; gait 'paper_forward' drives another robot "
                   f"'rollerblader' ({ROOT / 'robots' / 'rollerblader.toml'}: coordinates "
                   "gamma1, d1, gamma2, d2; contacts 'skate1', 'skate2'), got "
                   "'paper_forward'\n")
    assert not (tmp_path / "out").exists()


def test_a_gait_of_the_same_description_under_another_name_is_accepted(tmp_path):
    # the other side of the same rule: a copy of the snakeboard under another name takes
    # the snakeboard's gaits (refused before, by name)
    (tmp_path / "my_board.toml").write_text((ROOT / "robots" / "snakeboard.toml").read_text())
    path = tmp_path / "copy.toml"
    path.write_text(SNAKE.replace('robot = "snakeboard"', 'robot = "my_board.toml"')
                    .replace('candidates = ["wave", "straight"]',
                             'candidates = ["shape:snakeboard_drive"]'))
    problem, gaits = io.load_ocp_problem(io.resolve(str(path)))
    assert problem.robot.name == "my_board" and set(gaits) == {"snakeboard_drive"}
    assert gaits["snakeboard_drive"].robot.name == "snakeboard"


@pytest.mark.slow
def test_the_snakeboard_from_its_drive_gait_reaches_the_waves_optimum(tmp_path):
    report = solve_problem("snakeboard_forward", out=tmp_path / "sb", animation=False,
                           overrides=['guess.candidates=["shape:snakeboard_drive"]'])
    assert report.ok
    wave = json.loads((ROOT / "results" / "snakeboard_forward" / "solution.json").read_text())
    assert report.summary["cost"] == pytest.approx(wave["cost"], rel=1e-8)


def test_a_contact_kind_names_every_contact_of_that_kind():
    # the keep-out groups come from the description: the trailer has two skates and a wheel
    # pair (its cart), so "skates" keeps two points out and "wheels" one
    from rollerblader_ocp.model.mechanics import model_of
    from rollerblader_ocp.ocp.constraint import KeepOut, body_names
    from rollerblader_ocp.robot import registry

    robot = registry.load_robot("trailer")
    kinds = tuple((c.name, c.kind) for c in robot.contacts)
    names = body_names(kinds)
    assert names[0] == "body" and {"skates", "wheels", "contacts", "all"} <= set(names)
    model = model_of(robot)
    q = np.array([0.1, -0.2, 0.7, 0.3, 0.12, -0.4, 0.14, 0.2])
    positions = [np.asarray(p, float).ravel() for p in model.contact_positions(q)]
    for group, kind in (("skates", "skate"), ("wheels", "wheel")):
        expected = [p for p, (_, k) in zip(positions, kinds, strict=True) if k == kind]
        g = np.asarray(KeepOut((0.3, 0.1), 0.05, group).node_function(model)[0](q), float)
        assert len(expected) >= 1
        assert g.ravel() == pytest.approx([np.sum((p - (0.3, 0.1)) ** 2) - 0.05**2
                                           for p in expected], abs=1e-12)
