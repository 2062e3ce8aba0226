"""Steady periodic gaits: problem files, periodicity, steady cycles and several periods."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import C_ROLL, paper_gait, with_method

from rollerblader_ocp.cli import main
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.se2 import compose, relative_pose
from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.model.reduced import R_NAMES
from rollerblader_ocp.motion.gait import Channel, Gait
from rollerblader_ocp.motion.simulation import SimulationProblem, simulate
from rollerblader_ocp.ocp.baseline import gait_inputs, steady_cycle
from rollerblader_ocp.ocp.control_model import control_model
from rollerblader_ocp.ocp.periods import check_periods, repeated_optimum
from rollerblader_ocp.ocp.problem import (
    BoundaryState,
    Bounds,
    OcpProblem,
    PeriodicEnd,
    PeriodicStart,
)
from rollerblader_ocp.ocp.solve import solve
from rollerblader_ocp.ocp.verify import carried
from rollerblader_ocp.robot.registry import default_robot

ROOT = Path(__file__).resolve().parent.parent
ROLL = default_robot().with_parameters({"c_roll": C_ROLL})
STRIDE = (0.05, 0.0, 0.0)
OFF_SINGULAR = Bounds(((-0.8, 0.8), (0.1, 0.15), (-0.8, -0.2), (0.1, 0.15)))  # gamma2 < 0


def small_periodic(model: str = "full", **kw) -> OcpProblem:
    """A short steady stride both models can pose: gamma2 <= -0.2 keeps off the singular set."""
    defaults = dict(horizon=1.0, intervals=20, steps_per_interval=2, model=model,
                    robot=ROLL, bounds=OFF_SINGULAR, ipopt=(("mu_strategy", "adaptive"),))
    defaults.update(kw)
    return OcpProblem("small_periodic", PeriodicStart((0.1, -0.2, 0.3)), PeriodicEnd(STRIDE),
                      **with_method(**defaults))


@pytest.fixture(scope="module")
def periodic_full():
    return solve(small_periodic("full"))


# ---------------------------------------------------------------- problems and files
def test_named_periodic_problems_read():
    for name, dg in (("periodic_forward", (0.207443, 0.0, 0.0)),
                     ("periodic_rotary", (0.0, 0.0, -4.14886))):
        problem, gaits = rio.load_ocp_problem(rio.resolve(name))
        assert problem.periodic and problem.robot.c_roll == 10.0
        assert problem.start.pose == (0.0, 0.0, 0.0) and problem.end.displacement == dg
        assert problem.intervals == 50 and problem.steps_per_interval == 2
        assert problem.baseline in gaits and any(g.startswith("gait:") for g in problem.guesses)


def edited(tmp_path: Path, old: str, new: str) -> Path:
    text = (ROOT / "problems" / "periodic_forward.toml").read_text()
    assert old in text
    path = tmp_path / "p.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(("old", "new", "fragment"), [
    ("c_roll = 10.0", "c_roll = 0.0", "coasts through any stride at zero effort"),
    ("c_roll = 10.0", "c_roll = -1.0", "key 'parameters.c_roll': expected a number >= 0"),
    ("c_roll = 10.0", "c_roll = 1e-320", "key 'parameters.c_roll': expected 0 (frictionless)"),
    ("dtheta = 0.0", "dtheta = 0.0\ngamma1 = 0.1", "key 'end.gamma1': a periodic end is the"),
    ("dtheta = 0.0", 'dtheta = 0.0\nkind = "rest"', "key 'end.kind': a periodic end"),
    ('kind = "periodic"', 'kind = "periodic"\ngamma1 = 0.2', "unknown key 'start.gamma1'"),
    ("horizon = 1.0", "horizon = [0.5, 2.0]", "key 'ocp.horizon': expected a fixed period T"),
    ("horizon = 1.0", "horizon = 0.75", "has period 1 s, which does not divide the cycle's"),
    ("horizon = 1.0", "horizon = 150.0", "a steady cycle of a gait takes 300000 steps"),
    ('model = "full"', 'model = "reduced"', "is on the reduced model's singular set"),
])
def test_bad_periodic_files_exit_2(tmp_path, capsys, old, new, fragment):
    path = edited(tmp_path, old, new)
    out = tmp_path / "res"
    assert main(["solve", str(path), "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_frictionless_periodic_refusal_says_why_and_how_as_a_subprocess(tmp_path):
    path = edited(tmp_path, "c_roll = 10.0", "c_roll = 0.0")
    proc = subprocess.run([sys.executable, "-m", "rollerblader_ocp.cli", "solve", str(path),
                           "--out", str(tmp_path / "o")], capture_output=True, text=True,
                          cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == ""
    line = proc.stderr.strip()
    assert "\n" not in line and "zero effort" in line and "c_roll > 0" in line


def test_periodic_problem_needs_both_ends_and_friction():
    rest = BoundaryState((0, 0, 0, 0.3, 0.1, -0.3, 0.1))
    with pytest.raises(InputError, match="periodic start needs a periodic end"):
        OcpProblem("x", PeriodicStart(), rest, robot=ROLL)
    with pytest.raises(InputError, match="periodic start needs a periodic end"):
        OcpProblem("x", rest, PeriodicEnd(STRIDE), robot=ROLL)
    with pytest.raises(InputError, match="coasts"):
        small_periodic(robot=default_robot())
    with pytest.raises(InputError, match="needs a fixed period"):
        small_periodic(horizon_bounds=(0.5, 2.0))


def test_periods_flag_is_checked(tmp_path, capsys):
    assert main(["solve", "forward_gait", "--periods", "3", "--out", str(tmp_path / "o")]) == 2
    assert "--periods needs a periodic problem" in capsys.readouterr().err
    assert main(["solve", "periodic_forward", "--set", "ocp.intervals=500", "--periods", "50",
                 "--out", str(tmp_path / "o")]) == 2  # 500 x 10 x 50 fine steps: too many
    err = capsys.readouterr().err
    assert "--periods 50: the re-simulation takes 250000 steps" in err and "--limit" in err
    assert not (tmp_path / "o").exists()
    for bad in (0, 101):
        with pytest.raises(InputError, match=r"--periods must be an integer in \[1, 100\]"):
            check_periods(bad)


# ---------------------------------------------------------------- periodicity
def test_periodic_link_vanishes_exactly_on_carried_states(full_roll, rng):
    for name in ("full", "reduced"):
        model = control_model(name, ROLL)
        link = model.periodic_link((0.2, -0.1, 0.7))
        q = np.array([0.3, -0.4, 1.1, 0.4, 0.12, -0.3, 0.13])
        qdot = np.asarray(full_roll.distribution_basis(q), dtype=float) @ rng.normal(size=5)
        qN, qdotN = carried(q, qdot, (0.2, -0.1, 0.7))
        z0, zN = model.encode_loose(q, qdot), model.encode_loose(qN, qdotN)
        assert np.max(np.abs(np.asarray(link.residual(z0, zN, link.constants)))) < 1e-12
        zN[-1] += 1e-3  # a different rate (full) or momentum (reduced)
        assert np.max(np.abs(np.asarray(link.residual(z0, zN, link.constants)))) > 5e-4
        assert not link.start_free[model.layout.index("pose")].any()
        assert link.start_free.sum() == model.nx - 3 and link.end_free.all()


def test_periodic_optimum_is_periodic_and_verified(periodic_full):
    sol = periodic_full
    assert sol.ok
    per = sol.verification.periodic
    assert per["periodicity_error"] < 1e-6 and sol.verification.final_pose_error < 1e-6
    np.testing.assert_allclose(per["displacement"], STRIDE, atol=1e-6)
    # the node states: the end is the start carried by the stride, exactly (constraints)
    q, qdot = sol.trajectory.q, sol.trajectory.qdot
    qN, qdotN = carried(q[0], qdot[0], STRIDE)
    np.testing.assert_allclose(q[-1], qN, atol=1e-9)
    np.testing.assert_allclose(qdot[-1], qdotN, atol=1e-9)
    np.testing.assert_allclose(q[0, :3], (0.1, -0.2, 0.3), atol=1e-12)
    assert np.max(np.abs(qdot[0])) > 1e-2  # a moving start, not rest
    assert sol.cost == pytest.approx(np.sum(sol.U**2) / 20, rel=1e-12)


def test_steady_period_puts_in_what_the_skates_dissipate(periodic_full):
    # over one steady period T(T) = T(0): int u . rdot dt = int c sum (sdot . e)^2 dt
    fine = periodic_full.fine
    work = np.sum(np.einsum("ij,ij->i", fine.u, np.diff(fine.shape, axis=0)))
    D = fine.dissipated_power()
    lost = np.sum(0.5 * (D[1:] + D[:-1]) * np.diff(fine.t))  # trapezoid on the fine grid
    energy = fine.kinetic_energy()
    assert abs(energy[-1] - energy[0]) < 1e-6
    assert work == pytest.approx(lost, rel=2e-3)
    assert lost > 1e-3


def test_full_and_reduced_models_agree_on_a_periodic_problem(periodic_full):
    red = solve(small_periodic("reduced"))
    assert red.ok
    assert red.cost == pytest.approx(periodic_full.cost, rel=1e-5)
    assert np.max(np.abs(red.q - periodic_full.q)) < 1e-5


def test_repeated_periods_are_the_first_carried(periodic_full):
    model = control_model("full", ROLL)
    traj = repeated_optimum(model, periodic_full.X[0], periodic_full.U, 1.0, 2)
    n = (len(traj.t) - 1) // 2
    first, second = slice(0, n + 1), slice(n, 2 * n + 1)
    g0, g1 = traj.pose[0], traj.pose[n]
    np.testing.assert_allclose(relative_pose(g0, g1), STRIDE, atol=1e-6)
    np.testing.assert_allclose(traj.shape[second], traj.shape[first], atol=1e-5)
    np.testing.assert_allclose(traj.pose[2 * n], compose(g1, STRIDE), atol=1e-5)


# ---------------------------------------------------------------- steady cycles
def test_paper_gaits_are_steady_from_their_first_period():
    for kind, stride in (("forward", (0.20744293, 0, 0)), ("rotary", (0, 0, -4.14885869))):
        frictionless = simulate(SimulationProblem(kind, paper_gait(kind), 1.0))
        cycle = steady_cycle(SimulationProblem(kind, paper_gait(kind), 1.0, robot=ROLL), 1.0)
        # p = 0 by symmetry: the motion is kinematic, the stride independent of friction
        assert cycle.periods == 1 and cycle.p0 == 0.0 and cycle.periodicity < 1e-10
        np.testing.assert_allclose(cycle.stride, stride, atol=1e-8)
        np.testing.assert_allclose(cycle.stride, relative_pose(frictionless.g[0],
                                                               frictionless.g[-1]), atol=1e-12)


def test_a_non_symmetric_gait_settles_into_a_steady_cycle():
    gait = Gait(R_NAMES, (Channel(0.4, 0.2, 1.0, 0.3), Channel(0.125, 0.02, 1.0, 1.0),
                Channel(-0.45, 0.15, 1.0, 2.0), Channel(0.125, 0.02, 0.5, 0.0)))
    problem = SimulationProblem("asym", gait, 1.0, robot=ROLL)
    cycle = steady_cycle(problem, 1.0)
    assert cycle.periodicity < 1e-10 and cycle.periods > 1 and abs(cycle.p0) > 1.0
    assert cycle.bounded and cycle.effort == pytest.approx(cycle.effort_reduced, rel=1e-9)
    # the fixed point is attracting: plain repetition from p = 0 approaches it
    p, gaps = 0.0, []
    for _ in range(3):
        p = float(simulate(SimulationProblem("asym", gait, 1.0, p0=p, robot=ROLL)).p[-1])
        gaps.append(abs(p - cycle.p0))
    assert gaps[2] < gaps[1] < gaps[0]
    with pytest.raises(InputError, match="does not divide"):
        steady_cycle(problem, 0.75)


def test_driving_the_paper_gait_exactly_under_friction_needs_unbounded_forces():
    # near a singular instant t* the extension force grows like 1 / |t - t*|, so the
    # effort of the exact drive diverges; without friction it is bounded
    rough = SimulationProblem("forward", paper_gait("forward"), 1.0, robot=ROLL)
    smooth = SimulationProblem("forward", paper_gait("forward"), 1.0)
    t = np.array([1e-3, 1e-4, 1e-5])
    f = gait_inputs(rough, t)[:, 1]
    np.testing.assert_allclose(f[1:] / f[:-1], 10.0, rtol=0.02)
    assert np.max(np.abs(gait_inputs(smooth, t))) < 100.0
    assert not steady_cycle(rough, 1.0).bounded and steady_cycle(smooth, 1.0).bounded


def test_divergence_coefficient_closed_form():
    # at the singular instant both legs lie along the body y axis: the skates' lateral forces
    # lambda_i have x components lambda_i sin(gamma_i) ~ lambda_i gammadot t, which alone can
    # balance the rolling resistance c |v_s| of each skate (v_s = xi_x + d gammadot, the skate's
    # speed), and the leg force carries lambda: |f_d| t -> k = c |v_s| / |gammadot|
    rough = SimulationProblem("forward", paper_gait("forward"), 1.0, robot=ROLL)
    gammadot, d, xi_x = -0.8 * 2 * np.pi, 0.1, np.pi / 16  # paper forward gait at t = 0
    k = C_ROLL * abs(xi_x + d * gammadot) / abs(gammadot)
    t = np.array([1e-4, 1e-5])  # |f| t = k + O(t): Richardson-extrapolated to t = 0
    ft = np.abs(gait_inputs(rough, t)[:, [1, 3]]) * t[:, None]
    limit = ft[1] + (ft[1] - ft[0]) / 9.0
    np.testing.assert_allclose(limit, k, rtol=1e-4)
    assert k == pytest.approx(0.609375, rel=1e-12)  # 10 (0.16 pi - pi/16) / (1.6 pi)


@pytest.mark.parametrize(("name", "stride"), [("periodic_forward", (0.207443, 0.0, 0.0)),
                                              ("periodic_rotary", (0.0, 0.0, -4.14886))])
def test_committed_periodic_results_resimulate_periodic(name, stride, full_roll):
    # the acceptance test: trajectory.csv re-simulated from its first row with the
    # friction law is periodic to 2e-3 and reaches the stride (CVODES, the CSV's inputs)
    from rollerblader_ocp.motion.simulation import simulate_ode

    path = ROOT / "results" / name / "trajectory.csv"
    header = path.read_text().splitlines()[0].split(",")
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    col = {h: i for i, h in enumerate(header)}
    q = rows[:, [col[k] for k in ("x", "y", "theta", "gamma1", "d1", "gamma2", "d2")]]
    qdot = rows[:, [col[k] for k in ("xdot", "ydot", "thetadot", "gamma1dot", "d1dot",
                                     "gamma2dot", "d2dot")]]
    U = rows[:-1, [col[k] for k in ("tau_gamma1", "f_d1", "tau_gamma2", "f_d2")]]
    z0 = np.concatenate([q[0], qdot[0, [0, 1, 2, 3, 5]]])
    Z = simulate_ode(full_roll.ode, z0, U, float(rows[-1, 0] - rows[0, 0]), tol=1e-10)
    qN = Z[-1, :7]
    qdotN = np.asarray(full_roll.distribution_basis(qN), dtype=float) @ Z[-1, 7:]
    target_q, target_qdot = carried(q[0], qdot[0], stride)
    assert np.max(np.abs(qN - target_q)) < 2e-3 and np.max(np.abs(qdotN - target_qdot)) < 2e-3
    np.testing.assert_allclose(relative_pose(q[0, :3], qN[:3]), stride, atol=1e-4)
    assert np.max(np.abs(qdot[0])) > 0.1  # a steady cycle in motion, not at rest


def test_simulate_with_rolling_resistance_from_the_cli(tmp_path, capsys):
    # the paper's symmetric gait keeps p = 0 under friction: the same stride, now with c_roll
    import json

    out = tmp_path / "f"
    assert main(["simulate", "paper_forward", "--set", "parameters.c_roll=10", "--json",
                 "--out", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["x"] == pytest.approx(0.20744293457954, abs=1e-10) and abs(data["p"]) < 1e-12
    saved = json.loads((out / "simulation.json").read_text())
    assert saved["parameters"]["c_roll"] == 10.0
    # a glide at a fixed shape decelerates (p decays) only with friction
    for c, decays in ((10.0, True), (0.0, False)):
        path = tmp_path / f"glide{c:g}.toml"
        text = (ROOT / "problems" / "paper_forward.toml").read_text()
        text = text.replace("amplitude = -0.8", "amplitude = 0.0").replace(
            "amplitude = 0.8", "amplitude = 0.0").replace("amplitude = 0.025", "amplitude = 0.0")
        text = text.replace("offset = 0.0\n", "offset = 0.3\n", 1).replace(
            "p = 0.0 ", "p = 1.0 ").replace("b = 0.05", f"b = 0.05\nc_roll = {c}")
        path.write_text(text)
        assert main(["simulate", str(path), "--json", "--out", str(tmp_path / f"g{c:g}")]) == 0
        p_end = json.loads(capsys.readouterr().out)["p"]
        assert (p_end < 0.99) if decays else p_end == pytest.approx(1.0, abs=1e-12)


def test_a_result_without_baseline_effort_reads_and_replots(tmp_path, capsys):
    # a pinned baseline that was not solved and verified is written as effort null (no NaN)
    import json
    import shutil

    target = tmp_path / "res"
    shutil.copytree(ROOT / "results" / "periodic_forward", target)
    path = target / "solution.json"
    data = json.loads(path.read_text())
    data["baseline"]["effort"] = None
    path.write_text(json.dumps(data))
    assert main(["plot", str(target), "--no-animation"]) == 0
    assert (target / "effort.png").stat().st_size > 0
    assert "Traceback" not in capsys.readouterr().err


def test_a_terminal_escape_in_a_gait_name_is_never_echoed_raw(tmp_path, capsys):
    assert main(["solve", "periodic_forward", "--guess", "shape:\x1b[31mRED",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "\x1b" not in err and "\\x1b[31mRED" in err and err.count("\n") == 1


def test_a_steady_cycle_stays_within_its_step_budget(monkeypatch):
    from rollerblader_ocp.core.errors import ComputationError
    from rollerblader_ocp.ocp import baseline

    gait = Gait(R_NAMES, (Channel(0.4, 0.2, 1.0, 0.3), Channel(0.125, 0.02, 1.0, 1.0),
                Channel(-0.45, 0.15, 1.0, 2.0), Channel(0.125, 0.02, 0.5, 0.0)))
    monkeypatch.setattr(baseline, "STEADY_STEP_BUDGET", 2 * 2000)  # two periods of 2000 steps
    with pytest.raises(ComputationError, match="within 2 periods of 1 s"):
        steady_cycle(SimulationProblem("asym", gait, 1.0, robot=ROLL), 1.0)


def test_strong_rolling_resistance_failure_says_why(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["solve", "periodic_forward", "--set", "parameters.c_roll=1e6", "--set",
                 "ocp.intervals=10", "--set", 'guess.candidates=["straight"]', "--quiet",
                 "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "the dynamics are stiff" in err and "steps_per_interval" in err
    assert err.count("\n") == 1 and (out / "FAILED").is_file()
    assert "not computed" in (out / "solution.json").read_text()  # no pinned NLP after that


# ---------------------------------------------------------------- described robots
DESCRIBED = (("snakeboard_periodic", "snakeboard", (0.25, 0.0, 0.0), 2.0),
             ("wheeled_skater_periodic", "wheeled_skater", (0.1, 0.0, 0.0), 1.0))


def test_described_periodic_problems_read():
    for name, robot, stride, period in DESCRIBED:
        problem, _ = rio.load_ocp_problem(rio.resolve(name))
        assert problem.periodic and problem.robot.name == robot
        assert problem.robot.c_roll == 1.0 and problem.frictionless is False  # [parameters]
        assert problem.start.pose == (0.0, 0.0, 0.0) and problem.end.displacement == stride
        assert problem.horizon == period and problem.baseline is None
        assert problem.guesses[:2] == ("wave", "straight")


def snakeboard_edited(tmp_path: Path, old: str, new: str) -> Path:
    text = (ROOT / "problems" / "snakeboard_periodic.toml").read_text()
    assert old in text
    path = tmp_path / "s.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(("old", "new", "fragment"), [
    ("c_roll = 1.0", "c_roll = 0.0", "key 'start.kind': a periodic problem needs rolling "
     "resistance, but robot 'snakeboard' has c_roll = 0"),
    ("c_roll = 1.0", "Jw = 0.01", "robot 'snakeboard' has c_roll = 0 (its description's"),
    ("dtheta = 0.0", "dtheta = 0.0\nphi_f = 0.1", "key 'end.phi_f': a periodic end is the "
     "start carried by the stride"),
    ("dtheta = 0.0", 'dtheta = 0.0\nkind = "rest"', "key 'end.kind': a periodic end"),
    ('kind = "periodic"', 'kind = "periodic"\nphi_f = 0.2', "unknown key 'start.phi_f'"),
    ("horizon = 2.0", "horizon = [1.0, 3.0]", "key 'ocp.horizon': expected a fixed period T"),
    ('model = "full"', 'model = "full"\nbaseline = "paper_forward"',
     "key 'ocp.baseline': expected a gait file of robot 'snakeboard'"),
])
def test_bad_described_periodic_files_exit_2(tmp_path, capsys, old, new, fragment):
    # one line naming the file and the key; nothing written
    path = snakeboard_edited(tmp_path, old, new)
    out = tmp_path / "res"
    assert main(["solve", str(path), "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and str(path) in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_a_small_snakeboard_periodic_gait_is_periodic_and_balances_its_energy():
    # a coarse version of snakeboard_periodic (N = 20, the wave guess), solved here
    from dataclasses import replace

    from rollerblader_ocp.ocp.method import MethodSpec

    problem, _ = rio.load_ocp_problem(rio.resolve("snakeboard_periodic"))
    problem = replace(problem, method=MethodSpec(intervals=20, steps_per_interval=2),
                      guesses=("wave",))
    sol = solve(problem, jobs=1)
    assert sol.ok and sol.success
    stride = problem.end.displacement
    q, qdot = sol.trajectory.q, sol.trajectory.qdot
    qN, qdotN = carried(q[0], qdot[0], stride)  # z_N = z_0 carried by the stride
    assert np.max(np.abs(q[-1] - qN)) < 1e-8 and np.max(np.abs(qdot[-1] - qdotN)) < 1e-8
    assert np.max(np.abs(q[0, :3])) == 0.0 and np.max(np.abs(qdot[0])) > 0.05  # moving
    per = sol.verification.periodic
    assert per["periodicity_error"] < 1e-5 and per["second_period_error"] < 1e-5
    np.testing.assert_allclose(per["displacement"], stride, atol=1e-6)
    # over one steady period the kinetic energy returns, so the input work is what the
    # wheels dissipate: int u . rdot dt = int c_roll sum (sdot . e)^2 dt
    fine = sol.fine
    work = np.sum(np.einsum("ij,ij->i", fine.u, np.diff(fine.shape, axis=0)))
    D = fine.dissipated_power()
    lost = np.sum(0.5 * (D[1:] + D[:-1]) * np.diff(fine.t))
    energy = fine.kinetic_energy()
    assert abs(energy[-1] - energy[0]) < 1e-6 and lost > 0.01
    assert work == pytest.approx(lost, rel=1e-3)


@pytest.mark.parametrize(("name", "robot", "stride", "period"), DESCRIBED)
def test_committed_described_periodic_results_repeat_their_stride(name, robot, stride,
                                                                  period):
    from rollerblader_ocp.motion.simulation import simulate_ode
    from rollerblader_ocp.results.directory import read_solution

    where = ROOT / "results" / name
    record = read_solution(where)
    tr = record.trajectory
    assert record.ok and not (where / "FAILED").exists()
    # the nodes: z_N is z_0 carried by the stride (the NLP's equality, to 1e-8)
    qN, qdotN = carried(tr.q[0], tr.qdot[0], stride)
    assert np.max(np.abs(tr.q[-1] - qN)) < 1e-8 and np.max(np.abs(tr.qdot[-1] - qdotN)) < 1e-8
    # periods.csv (4 periods, CVODES): the pose after k periods is the stride composed k times
    rows = np.loadtxt(where / "periods.csv", delimiter=",", skiprows=1)
    n = (len(rows) - 1) // 4
    assert rows[-1, 0] == pytest.approx(4 * period, abs=1e-12)
    # an independent re-simulation of trajectory.csv's inputs, repeated 4 times from its
    # first row: the same
    problem, _ = rio.load_ocp_problem(rio.resolve(name))
    model = control_model("full", problem.robot)
    Z = simulate_ode(model.ode, model.encode_loose(tr.q[0], tr.qdot[0]), np.tile(tr.u, (4, 1)),
                     4 * period, tol=1e-10)
    g = tuple(tr.q[0, :3])
    for k in range(1, 5):
        g = compose(g, stride)
        np.testing.assert_allclose(rows[k * n, 1:4], g, atol=1e-5)
        np.testing.assert_allclose(Z[k * len(tr.u), :3], g, atol=1e-5)
    assert np.max(np.abs(Z[-1, :3] - rows[-1, 1:4])) < 1e-6


@pytest.mark.parametrize("name", ["periodic_forward", "snakeboard_periodic"])
def test_plot_redraws_the_periodic_figures_as_solve_drew_them(tmp_path, capsys, name):
    # issue 21: `plot` redraws every figure a command wrote, periodic.png and periods.png too
    result = tmp_path / name
    shutil.copytree(ROOT / "results" / name, result)
    for figure in ("periodic.png", "periods.png"):
        (result / figure).unlink()
    assert main(["plot", str(result), "--no-animation"]) == 0
    assert "periodic.png" in capsys.readouterr().out
    for figure in ("periodic.png", "periods.png"):
        assert (result / figure).read_bytes() == (ROOT / "results" / name / figure).read_bytes()


def test_plot_refuses_a_periodic_result_whose_problem_changed(tmp_path, capsys):
    result = tmp_path / "snakeboard_periodic"
    shutil.copytree(ROOT / "results" / "snakeboard_periodic", result)
    summary = json.loads((result / "solution.json").read_text())
    summary["problem_sha256"] = "0" * 64  # as if the file had been edited since the solve
    (result / "solution.json").write_text(json.dumps(summary, indent=2) + "\n")
    before = (result / "periodic.png").read_bytes()
    assert main(["plot", str(result), "--no-animation"]) == 2
    err = capsys.readouterr().err
    assert "has changed since the solve" in err and err.count("\n") == 1
    assert (result / "periodic.png").read_bytes() == before
