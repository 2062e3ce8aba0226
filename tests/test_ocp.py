"""Optimal control: transcription against closed forms, the two models, and named problems."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from rollerblader_ocp.core.integrators import rk4
from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.motion.simulation import SimulationProblem
from rollerblader_ocp.ocp.baseline import gait_effort, gait_inputs
from rollerblader_ocp.ocp.control_model import control_model
from rollerblader_ocp.ocp.problem import BoundaryState, OcpProblem
from rollerblader_ocp.ocp.solve import solve
from rollerblader_ocp.ocp.transcription import MultipleShooting, Ocp
from rollerblader_ocp.ocp.verify import verify
from tests.conftest import with_method


def test_rk4_matches_matrix_exponential():
    A = np.array([[0.0, 1.0], [-4.0, -0.3]])
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    ode = ca.Function("ode", [x, u], [ca.mtimes(A, x) + ca.vertcat(0, u)])
    F = rk4(ode, 0.5, 50)
    w, V = np.linalg.eig(A)
    expA = (V @ np.diag(np.exp(0.5 * w)) @ np.linalg.inv(V)).real
    x0 = np.array([1.0, -0.5])
    np.testing.assert_allclose(np.asarray(F(x0, 0.0)).ravel(), expA @ x0, atol=1e-10)


def test_double_integrator_minimum_energy_closed_form():
    # min int u^2 dt, xddot = u, rest to rest over distance 1 in T: the exact optimum of the
    # piecewise-constant problem tends to the continuous optimum 12 / T^3 as N grows.
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    ode = ca.Function("ode", [x, u], [ca.vertcat(x[1], u)])
    T = 2.0
    ocp = Ocp(ode, T, np.zeros(2), np.array([1.0, 0.0]), np.full(2, -np.inf), np.full(2, np.inf),
              np.array([-np.inf]), np.array([np.inf]), np.array([1.0]))
    costs = {}
    for N in (20, 80):
        res = MultipleShooting(N, 1, threads=1).build(ocp).solve(np.zeros((N + 1, 2)),
                                                                np.zeros((N, 1)))
        assert res.success
        costs[N] = res.cost
        # the discrete optimum of a zero-order-hold double integrator is known exactly:
        # the continuous one sampled at the interval midpoints, and cost 12/T^3 * N^2/(N^2-1)
        assert res.cost == pytest.approx(12 / T**3 * N**2 / (N**2 - 1), rel=1e-8)
        mid = (res.t[:-1] + res.t[1:]) / 2
        np.testing.assert_allclose(res.U[:, 0], (6 / T**2 - 12 * mid / T**3) * N**2 / (N**2 - 1),
                                   atol=1e-7)
    assert costs[80] < costs[20]


def test_gait_inputs_two_routes_agree():
    gp = rio.load_simulation(rio.resolve("paper_forward"))
    t = np.array([0.013, 0.2, 0.31, 0.61, 0.9])  # off the singular instants 0, 0.5, 1
    np.testing.assert_allclose(gait_inputs(gp, t, "full"), gait_inputs(gp, t, "reduced"),
                               atol=1e-8)


def test_paper_forward_effort_converges():
    gp = rio.load_simulation(rio.resolve("paper_forward"))
    e1 = gait_effort(gp, np.ones(4), 1.0, panels=40)
    e2 = gait_effort(gp, np.ones(4), 1.0, panels=160)
    assert e1 == pytest.approx(e2, rel=1e-9)
    # independent estimate: the leg inertia dominates, tau_gamma_i ~ Ip * gamma_iddot with
    # gamma_i = 0.8 sin(2 pi t), so the effort ~ 2 * int (Ip 0.8 (2 pi)^2 sin)^2 dt
    # = (Ip 0.8 4 pi^2)^2 = 99 741; the skates' inertia and the d forces add under 2 %
    estimate = (10.0 * 0.8 * 4 * math.pi**2) ** 2
    assert e2 == pytest.approx(estimate, rel=0.02)


def small_problem(model: str = "full", **kw) -> OcpProblem:
    """A rest-to-rest stride away from the singular set: both models can pose it."""
    shape = (0.4, 0.12, -0.4, 0.12)
    defaults = dict(horizon=1.0, intervals=20, steps_per_interval=4, model=model,
                    ipopt=(("mu_strategy", "adaptive"),))
    defaults.update(kw)
    return OcpProblem("small", BoundaryState((0, 0, 0, *shape)),
                      BoundaryState((0.03, 0, 0, *shape)), **with_method(**defaults))


@pytest.fixture(scope="module")
def small_full():
    return solve(small_problem("full"))


def test_full_and_reduced_models_reach_the_same_optimum(small_full):
    red = solve(small_problem("reduced"))
    assert small_full.ok and red.ok
    assert red.cost == pytest.approx(small_full.cost, rel=1e-5)
    assert np.max(np.abs(red.q - small_full.q)) < 1e-5
    assert np.max(np.abs(red.U - small_full.U)) < 1e-3 * np.max(np.abs(small_full.U))


def test_solution_is_rest_to_rest_and_verified(small_full):
    sol = small_full
    np.testing.assert_allclose(sol.q[-1], [0.03, 0, 0, 0.4, 0.12, -0.4, 0.12], atol=1e-9)
    assert np.max(np.abs(sol.qdot[[0, -1]])) < 1e-9
    v = sol.verification
    assert v.verified and v.final_pose_error < 1e-6 and v.max_constraint_residual < 1e-12
    # shape bounds hold at the nodes
    assert np.all(sol.q[:, 4] >= 0.1 - 1e-8) and np.all(np.abs(sol.q[:, 3]) <= 0.8 + 1e-8)
    # cost equals the effort of the returned controls
    assert sol.cost == pytest.approx(np.sum(sol.U**2) / 20, rel=1e-12)


def test_verification_catches_wrong_controls(small_full):
    problem = small_problem("full")
    model = control_model("full", problem.robot)
    U = small_full.U * 1.01
    assert not verify(problem, model, small_full.X, U).verified
    assert verify(problem, model, small_full.X, small_full.U).verified


def test_reduced_model_refuses_the_singular_start():
    problem = OcpProblem("s", BoundaryState((0, 0, 0, 0, 0.1, 0, 0.1)),
                         BoundaryState((0.1, 0, 0, 0, 0.1, 0, 0.1)), model="reduced")
    with pytest.raises(ValueError, match="singular set"):
        solve(problem)


def test_inconsistent_boundary_velocity_is_refused():
    problem = OcpProblem("s", BoundaryState((0, 0, 0, 0, 0.1, 0, 0.1), (0, 0, 0, 0, 0.3, 0, 0)),
                         BoundaryState((0.1, 0, 0, 0, 0.1, 0, 0.1)))
    with pytest.raises(ValueError, match="key 'start': the start velocity violates the "
                                         "rolling constraints"):
        solve(problem)


@pytest.mark.slow
def test_forward_paper_cycle_costs_no_more_than_the_paper_gait():
    problem, gaits = rio.load_ocp_problem(rio.resolve("forward_paper_cycle"))
    sol = solve(problem, gaits)
    assert sol.ok
    assert sol.cost < sol.baseline["effort"]
    # the end state is the paper gait one period later: shifted by its stride, same velocity
    assert sol.q[-1, 0] == pytest.approx(0.207442935, abs=1e-8)
    np.testing.assert_allclose(sol.qdot[-1], sol.qdot[0], atol=1e-7)
    assert sol.qdot[0, 0] == pytest.approx(math.pi / 16, abs=1e-8)


@pytest.mark.slow
def test_forward_gait_named_problem():
    problem, gaits = rio.load_ocp_problem(rio.resolve("forward_gait"))
    problem = OcpProblem(**{**problem.__dict__, "guesses": ("gait:paper_forward",)})
    sol = solve(problem, gaits)
    assert sol.ok and sol.guess == "gait:paper_forward"
    assert sol.q[-1, 0] == pytest.approx(0.207443, abs=1e-9)
    assert sol.verification.final_pose_error < 1e-5
    assert np.max(np.abs(sol.q[:, [3, 5]])) <= 0.8 + 1e-8


def test_gait_guess_samples_the_gait():
    problem, gaits = rio.load_ocp_problem(rio.resolve("forward_gait"))
    model = control_model("full", problem.robot)
    from rollerblader_ocp.ocp.guess import gait_guess

    t = np.linspace(0, 1, 11)
    X, U = gait_guess(problem, model, t, gaits["paper_forward"])
    r, _, _ = gaits["paper_forward"].gait.evaluate(t)
    np.testing.assert_allclose(X[:, 3:7], r, atol=1e-12)
    assert X[-1, 0] == pytest.approx(0.207442935, abs=1e-6)
    assert U.shape == (10, 4) and np.all(np.isfinite(U))


def test_gait_problem_dataclass_is_frozen():
    gp = rio.load_simulation(rio.resolve("paper_forward"))
    assert isinstance(gp, SimulationProblem)
    with pytest.raises(AttributeError):
        gp.duration = 2.0


def test_frictionless_robot_coasts_at_zero_effort(full):
    # Why every shipped gait problem is rest to rest: with the legs at gamma = 0 the robot can
    # glide along x with u = 0, so a "periodic gait" with a free initial velocity costs nothing.
    from rollerblader_ocp.motion.simulation import simulate_ode

    z0 = np.array([0, 0, 0, 0, 0.1, 0, 0.1, 0.207443, 0, 0, 0, 0])
    traj = simulate_ode(full.ode, z0, np.zeros((1, 4)), 1.0)
    expected = z0.copy()
    expected[0] = 0.207443
    np.testing.assert_allclose(traj[-1], expected, atol=1e-10)


def test_collocation_double_integrator_closed_form():
    # Legendre collocation integrates the quadratic ZOH solution exactly: same closed form
    from rollerblader_ocp.ocp.collocation import DirectCollocation

    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    ode = ca.Function("ode", [x, u], [ca.vertcat(x[1], u)])
    T, N = 2.0, 20
    ocp = Ocp(ode, T, np.zeros(2), np.array([1.0, 0.0]), np.full(2, -np.inf), np.full(2, np.inf),
              np.array([-np.inf]), np.array([np.inf]), np.array([1.0]))
    res = DirectCollocation(N, 3, threads=1).build(ocp).solve(np.zeros((N + 1, 2)),
                                                               np.zeros((N, 1)))
    assert res.success
    assert res.cost == pytest.approx(12 / T**3 * N**2 / (N**2 - 1), rel=1e-8)


def test_collocation_and_multiple_shooting_agree(small_full):
    sol = solve(small_problem("full", transcription="collocation", collocation_degree=3))
    assert sol.ok
    assert sol.cost == pytest.approx(small_full.cost, rel=1e-5)
    assert np.max(np.abs(sol.q - small_full.q)) < 1e-5


def test_verification_of_unusable_controls_fails_cleanly(small_full):
    problem = small_problem("full")
    model = control_model("full", problem.robot)
    U = small_full.U.copy()
    U[3, 1] = np.nan  # CVODES cannot integrate this: reported as unverified, not raised
    v = verify(problem, model, small_full.X, U)
    assert not v.verified and v.final_pose_error == np.inf


def test_native_failures_are_named():
    from rollerblader_ocp.ocp.transcription import native_reason

    exc = RuntimeError("Error in Function::call for 'rollerblader' [IpoptInterface]\n"
                       "  std::bad_alloc")
    assert "out of memory" in native_reason(exc)
    assert native_reason(RuntimeError("a\n  last line  ")) == "last line"


# Refusals of an OCP file that name the file and the key (issue 28 item 8): they named the
# file only ("start state violates the shape bounds", "the reduced model needs ...", "the
# saved result moves q = ...", without the key, the robot file or the guess)
def _refusal(capsys, tmp_path, *args: str) -> str:
    from rollerblader_ocp.cli import main

    assert main(["solve", *args, "--quiet", "--no-animation",
                 "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and not (tmp_path / "out").exists()
    return err


def test_a_reduced_model_the_robot_lacks_names_the_key_robot_file_and_contacts(
        tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("ROLLERBLADER_COMPILE", "never")
    err = _refusal(capsys, tmp_path, "trailer_forward", "--set", 'ocp.model="reduced"')
    problem, robot = (rio.resolve("trailer_forward").path,
                      rio.resolve("trailer_forward").path.parent.parent / "robots/trailer.toml")
    assert err.startswith(f"rollerblader-ocp: error: {problem}: key 'ocp.model': {robot}: "
                          "contacts 'skate1', 'skate2', 'cart_wheels': the reduced model needs "
                          "a constrained fiber of dimension 1")
    assert err.endswith("(from --set ocp.model)\n")


def test_a_start_outside_the_bounds_names_its_key(tmp_path, capsys):
    err = _refusal(capsys, tmp_path, "snakeboard_forward", "--set", "start.phi_f=1.0")
    assert err == (f"rollerblader-ocp: error: {rio.resolve('snakeboard_forward').path}: key "
                   "'start.phi_f': the start state violates the shape bounds ([bounds], else "
                   "the joint's): phi_f = 1 outside [-0.8, 0.8] (from --set start.phi_f)\n")


def test_a_start_the_reduced_model_cannot_pose_names_both_keys(tmp_path, capsys):
    err = _refusal(capsys, tmp_path, "forward_gait", "--set", 'ocp.model="reduced"',
                   "--set", "start.gamma1=0.0", "--set", "start.gamma2=0.0")
    assert err.startswith(f"rollerblader-ocp: error: {rio.resolve('forward_gait').path}: key "
                          "'start': model 'reduced' (key 'ocp.model') cannot pose the start "
                          "state: shape (0.0, 0.1, 0.0, 0.1) is on the reduced model's "
                          "singular set")


def test_a_warm_start_from_another_robot_names_the_guess(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("ROLLERBLADER_COMPILE", "never")
    saved = rio.resolve("trailer_forward").path.parent.parent / "results" / "trailer_forward"
    err = _refusal(capsys, tmp_path, "snakeboard_forward", "--set", "ocp.intervals=10",
                   "--guess", f"result:{saved}")
    assert err.startswith(f"rollerblader-ocp: error: {rio.resolve('snakeboard_forward').path}:"
                          f" key 'guess.candidates': guess 'result:{saved}': the saved result "
                          "moves q = (x, y, theta, gamma1, d1, gamma2, d2, beta); this "
                          "problem's robot has q = (x, y, theta, psi, phi_f, phi_b)")
