"""Driven-shape simulation of described robots: two routes, classic closed forms, the CLI."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import three_skate_text

from rollerblader_ocp.cli import main
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.quadrature import gauss_panels
from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.motion.gait import Channel, Gait
from rollerblader_ocp.motion.simulation import SimulationProblem, simulate
from rollerblader_ocp.robot.registry import load_robot

ROOT = Path(__file__).resolve().parent.parent
A_PSI, A_PHI = 1.0, 0.5


def snake_gait(phase: float) -> Gait:
    """Rotor ``sin(2 pi t)``, steering ``+-0.5 sin(2 pi t + phase)`` (phi_b = -phi_f)."""
    robot = load_robot("snakeboard")
    return Gait(robot.coordinates, (Channel(0.0, A_PSI, 1.0, 0.0),
                                    Channel(0.0, A_PHI, 1.0, phase),
                                    Channel(0.0, -A_PHI, 1.0, phase)))


def run(route: str, phase: float, duration: float = 3.0, **kw):
    robot = load_robot("snakeboard")
    return simulate(SimulationProblem("s", snake_gait(phase), duration, route=route,
                                      robot=robot, **kw))


def test_reduced_and_full_routes_agree_on_the_drive_gait():
    # eq. (15)-(16) against the multiplier equations, from rest (phi(0) = 0: xi(0) = 0)
    a, b = run("reduced", 0.0), run("full", 0.0)
    assert np.max(np.abs(a.trajectory.q - b.trajectory.q)) < 1e-6
    assert np.max(np.abs(a.trajectory.qdot - b.trajectory.qdot)) < 1e-5
    assert float(np.max(a.trajectory.constraint_residual())) < 1e-10


def test_drive_gait_momentum_follows_the_classic_quadrature():
    # coupled steering, J + J_r + 2 J_w = m l^2: d/dt (p / cos phi) = 2 J_r cos(phi) phidot psidot
    sim = run("reduced", 0.0)
    Jr = dict(load_robot("snakeboard").parameters)["Jr"]
    w = 2 * math.pi
    t, wq = gauss_panels(0.0, 3.0, 60, order=10)
    phi, dphi, dpsi = A_PHI * np.sin(w * t), A_PHI * w * np.cos(w * t), A_PSI * w * np.cos(w * t)
    integral = float(np.sum(wq * np.cos(phi) * dphi * dpsi))
    expected = 2 * Jr * math.cos(A_PHI * math.sin(w * 3.0)) * integral
    assert sim.p[-1] == pytest.approx(expected, rel=1e-7)
    assert sim.p[-1] > 1.0 and sim.trajectory.q[-1, 0] > 2.0  # momentum pumped forward


def test_quadrature_gait_returns_its_momentum_and_drives_straight():
    # steering a quarter period behind: the momentum integral vanishes over each period and
    # the board translates along its axis without turning
    sim = run("reduced", math.pi / 2, duration=2.0)
    assert abs(sim.p[-1]) < 1e-9
    assert abs(sim.trajectory.q[-1, 1]) < 1e-8 and abs(sim.trajectory.q[-1, 2]) < 1e-8
    assert abs(sim.trajectory.q[-1, 0]) > 0.1


def test_the_reduced_route_is_refused_for_the_sleigh():
    robot = load_robot("chaplygin_sleigh")
    with pytest.raises(InputError, match="fiber dimension 2"):
        simulate(SimulationProblem("s", Gait((), ()), 1.0, robot=robot))


def test_an_initial_velocity_that_slips_is_refused():
    robot = load_robot("chaplygin_sleigh")
    with pytest.raises(InputError, match="key 'initial': .* rolling constraint of contact "
                                         "'skate'"):
        simulate(SimulationProblem("s", Gait((), ()), 1.0, route="full",
                                              xi0=(0.0, 1.0, 0.0), robot=robot))


def test_an_initial_velocity_that_slips_names_the_file_key_and_contact(capsys):
    # issue 28 item 8: xi_y = 0.5 with xi_theta = 3 breaks the skate's no-slip condition
    # xi_y = a xi_theta (a = 0.3); the refusal named no key and no contact
    assert main(["simulate", "sleigh_coast", "--set", "initial.xi_y=0.5",
                 "--out", "/nonexistent/never"]) == 2
    err = capsys.readouterr().err
    assert err == (f"rollerblader-ocp: error: {ROOT / 'problems' / 'sleigh_coast.toml'}: key "
                   "'initial': the initial velocity violates the rolling constraint of contact "
                   "'skate' at the gait's start (residual 0.4): leave a component of [initial] "
                   "unset to have it solved from the constraints (from --set initial.xi_y)\n")


def _robot_problem(tmp_path: Path, robot: str, problem: str, edit) -> Path:
    """A copy of ``problems/problem.toml`` on ``robots/robot.toml`` changed by ``edit``."""
    robot_path = tmp_path / f"my_{robot}.toml"
    robot_path.write_text(edit((ROOT / "robots" / f"{robot}.toml").read_text()))
    text = (ROOT / "problems" / f"{problem}.toml").read_text()
    path = tmp_path / "drive.toml"
    path.write_text(text.replace(f'robot = "{robot}"', f'robot = "{robot_path.name}"', 1))
    return path


def test_a_simulation_on_a_robot_with_dependent_contacts_names_both_files(tmp_path, capsys):
    # issue 28 item 8: the model's robot-wide refusal named the problem file only, not the
    # robot file or the contacts; both axles on one pivot repeat each other at phi_f = phi_b
    path = _robot_problem(tmp_path, "snakeboard", "snakeboard_drive",
                          lambda t: t.replace('anchor = ["-l", 0.0]', 'anchor = ["l", 0.0]'))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    robot = (tmp_path / "my_snakeboard.toml").resolve()
    assert err == (f"rollerblader-ocp: error: {path}: {robot}: key 'contacts': the rolling "
                   "constraints of contacts 'front_wheels', 'back_wheels' are dependent at "
                   "shape (psi = 0, phi_f = 0, phi_b = 0) (rank 1 of 2): one repeats the "
                   "others' conditions; narrow the joint bounds to exclude that shape, or "
                   "remove one of these contacts\n")
    assert not (tmp_path / "out").exists()


def test_a_massless_free_motion_names_the_robot_file_and_the_link(tmp_path, capsys):
    # issue 28 item 8: a rotor without inertia; the refusal named the robot, not its file
    # or the link
    path = _robot_problem(tmp_path, "snakeboard", "snakeboard_drive",
                          lambda t: t.replace('inertia = "Jr"', "inertia = 0.0"))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    robot = (tmp_path / "my_snakeboard.toml").resolve()
    assert err.startswith(f"rollerblader-ocp: error: {path}: {robot}: key 'links[0]' (link "
                          "'rotor'): the mass matrix on the free velocities (xi_x, psidot, "
                          "phi_fdot, phi_bdot) is singular at shape")
    assert err.count("\n") == 1


def test_simulate_the_shipped_robot_gaits_from_the_cli(tmp_path, capsys):
    out = tmp_path / "sleigh"
    assert main(["simulate", "sleigh_coast", "--out", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    P = dict(load_robot("chaplygin_sleigh").parameters)
    J = P["I"] + P["m"] * P["a"] ** 2
    energy = 0.5 * P["m"] * 0.2**2 + 0.5 * J * 3.0**2
    assert s["kinetic_energy"][1] == pytest.approx(energy, rel=1e-8)  # conserved
    v_limit = math.sqrt(2 * energy / P["m"])  # all the energy ends in forward speed
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header == ["t", "x", "y", "theta", "xdot", "ydot", "thetadot", "xi_x", "xi_y",
                      "xi_theta"]
    last = [float(v) for v in (out / "trajectory.csv").read_text().splitlines()[-1].split(",")]
    assert last[7] == pytest.approx(v_limit, rel=1e-4)
    out = tmp_path / "drive"
    assert main(["simulate", "snakeboard_drive", "--out", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["robot"] == "snakeboard" and s["route"] == "reduced" and s["x"] > 5.0
    assert s["max_constraint_residual"] < 1e-9
    assert sorted(s["figures"]) == ["path.png", "shape.png", "snapshots.png", "theta.png",
                                    "velocity.png"]


def test_three_skates_move_kinematically_and_the_full_route_agrees():
    # fiber dimension 0: xi = -A(r) rdot; the multiplier equations from the same initial
    # velocity follow the same path (a second route)
    import tomllib

    from rollerblader_ocp.model.kinematic import KinematicModel
    from rollerblader_ocp.model.mechanics import MechanicalModel
    from rollerblader_ocp.robot.schema import robot_description

    robot = robot_description("tri", Path("tri.toml"), tomllib.loads(three_skate_text()))
    gait = Gait(robot.coordinates, (Channel(0.0, 0.4, 1.0, 0.0),
                                         Channel(0.0, 0.3, 1.0, 1.0),
                                         Channel(0.1, 0.2, 0.5, 2.0)))
    kin = simulate(SimulationProblem("k", gait, 2.0, route="kinematic", robot=robot))
    r0, rdot0, _ = gait.evaluate(np.zeros(1))
    xi0 = np.asarray(KinematicModel(MechanicalModel(robot)).body_velocity(r0[0], rdot0[0]),
                     dtype=float).ravel()
    full = simulate(SimulationProblem("f", gait, 2.0, route="full",
                                                 xi0=tuple(xi0), robot=robot))
    assert np.max(np.abs(kin.trajectory.q - full.trajectory.q)) < 1e-6
    assert float(np.max(kin.trajectory.constraint_residual())) < 1e-10
    assert np.max(np.abs(kin.trajectory.q[-1, :3])) > 1e-3  # the shape loop moved the body


def test_an_undriven_joint_moves_freely_and_energy_is_conserved():
    # the roller racer coasting with its joint left free: no input, no friction, so the
    # kinetic energy is a constant of the multiplier equations; xi_y, xi_theta are solved
    # from the constraints at the start (the fiber has dimension 1 at phi != 0)
    from rollerblader_ocp.model.mechanics import MechanicalModel

    robot = load_robot("roller_racer")
    sim = simulate(SimulationProblem(
        "coast", Gait((), ()), 3.0, route="full", xi0=(0.5, None, None),
        undriven=(("phi", 0.3, 0.4),), robot=robot))
    traj = sim.trajectory
    model = MechanicalModel(robot)
    energy = np.array([float(model.lagrangian(q, qd)) for q, qd in zip(traj.q, traj.qdot,
                                                                       strict=True)])
    assert abs(traj.qdot[0, 3] - 0.4) < 1e-12 and abs(sim.xi[0, 0] - 0.5) < 1e-12
    assert float(np.max(traj.constraint_residual())) < 1e-8
    assert np.max(np.abs(energy - energy[0])) < 1e-8 * energy[0]
    assert np.ptp(traj.q[:, 3]) > 0.1  # the joint swung


def test_a_simulation_file_leaves_a_coordinate_without_a_channel_to_the_route(tmp_path):
    text = ('robot = "roller_racer"\n[simulation]\nduration = 1.0\nroute = "full"\n'
            '[initial]\nxi_x = 0.2\n')
    path = tmp_path / "coast.toml"
    path.write_text(text)
    assert main(["simulate", str(path), "--out", str(tmp_path / "a")]) == 2  # phi's start
    path.write_text(text + "phi = 0.2\n")
    assert main(["simulate", str(path), "--out", str(tmp_path / "b")]) == 0
    summary = json.loads((tmp_path / "b" / "simulation.json").read_text())
    assert summary["robot"] == "roller_racer"


@pytest.mark.parametrize("extra, message", [
    ("[initial]\nphi = 5.0\n", "initial.phi': expected a number in \\[-1.2, 1.2\\]"),
    ("[initial]\nphi = 0.1\n[gait.phi]\noffset = 0.0\namplitude = 0.1\nperiod = 1.0\n",
     "phi is driven by its \\[gait.phi\\] channel"),
    ("[gait.phi]\noffset = 0.0\namplitude = 0.1\nperiod = 1e-9\n",
     "key 'gait.phi.period': expected a period >= 0.02 s"),
])
def test_a_racer_gait_file_with_a_bad_start_is_refused_in_one_line(tmp_path, capsys, extra,
                                                                    message):
    import re

    path = tmp_path / "bad.toml"
    path.write_text('robot = "roller_racer"\n[simulation]\nduration = 1.0\nroute = "full"\n'
                    + extra)
    assert main(["simulate", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err)
    assert not (tmp_path / "o").exists()


def test_a_route_the_robot_cannot_have_is_named_by_its_contacts(tmp_path, capsys):
    path = tmp_path / "k.toml"
    path.write_text('robot = "snakeboard"\n[simulation]\nduration = 1.0\nroute = "kinematic"\n')
    assert main(["simulate", str(path)]) == 2
    assert "the kinematic route needs three or more contacts, it has 2" in capsys.readouterr().err


def test_a_refusal_by_the_model_names_the_problem_file(capsys):
    # found by the long hostile campaign: the model's own refusal named only the robot
    assert main(["simulate", "sleigh_coast", "--set", "parameters.m=1e-12",
                 "--out", "/nonexistent/never"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    robot = ROOT / "robots" / "chaplygin_sleigh.toml"
    assert f"problems/sleigh_coast.toml: {robot}: key 'body': the mass matrix" in err
    assert err.rstrip().endswith("(with --set parameters.m)")


def _snakeboard_gait_file(tmp_path, phi_f: str) -> str:
    path = tmp_path / "held.toml"
    path.write_text(f"""robot = "snakeboard"
[simulation]
duration = 1.0
route = "reduced"
[initial]
p = 0.0
[gait.psi]
offset = 0.0
amplitude = 0.5
period = 1.0
phase = 0.0
[gait.phi_f]
{phi_f}
period = 1.0
phase = 0.0
[gait.phi_b]
offset = -1.5707963267948966
amplitude = 0.0
period = 1.0
phase = 0.0
""")
    return str(path)


def test_a_reduced_route_held_on_the_singular_set_is_refused_with_shape_and_time(
        tmp_path, capsys):
    # issue 28: both axles across the board (phi_f = -phi_b = pi/2) make the wheels'
    # constraints parallel; a path that stays there leaves the body's motion undetermined
    assert main(["simulate", _snakeboard_gait_file(
        tmp_path, "offset = 1.5707963267948966\namplitude = 0.0"), "--out",
        str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "held.toml: key 'gait': the driven shape stays on the singular set" in err
    assert "the group block of contacts 'front_wheels', 'back_wheels' loses rank" in err
    t = float(re.search(r"at t = ([0-9.e+-]+) s", err).group(1))
    assert t == pytest.approx(0.0, abs=2e-3)
    assert "phi_f = 1.571, phi_b = -1.571" in err
    assert not (tmp_path / "out").exists()


def test_a_removable_crossing_of_the_singular_set_is_integrated_through(tmp_path, capsys):
    # issue 24: phi_f sweeps through pi/2 (1.3 + 0.4 sin(2 pi t)) with phi_b = -pi/2 held;
    # eq. (16) drives p to 0 there and xi has a finite limit, so the Gauss-Legendre steps
    # carry the motion through; CVODES on the same reduced equations (which never lands
    # on the singular instant) agrees to its tolerance
    import casadi as ca

    from rollerblader_ocp.model.mechanics import model_of
    from rollerblader_ocp.model.reduced import ReducedModel
    from rollerblader_ocp.motion import routes

    path = _snakeboard_gait_file(tmp_path, "offset = 1.3\namplitude = 0.4")
    assert main(["simulate", path, "--out", str(tmp_path / "out"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    problem = rio.load_simulation(rio.resolve(path))
    sim = simulate(problem)
    assert summary["x"] == sim.final()["x"]
    t_hit = math.asin((math.pi / 2 - 1.3) / 0.4) / (2 * math.pi)
    assert abs(np.interp(t_hit, sim.t, sim.p)) < 1e-2 * np.max(np.abs(sim.p)) + 1e-12
    reduced = ReducedModel(model_of(problem.robot))
    t, z = ca.SX.sym("t"), ca.SX.sym("z", 4)
    r, rdot, _ = problem.gait.evaluate(t)
    Z = routes.integrate("check", z, t, reduced.driven_ode(z, r, rdot), [0, 0, 0, 0],
                         sim.t[::10])
    assert np.max(np.abs(Z[:, :3] - sim.g[::10])) < 1e-7
    assert np.max(np.abs(sim.xi)) < 1.0  # bounded through the crossing
