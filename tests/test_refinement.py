"""Mesh refinement until verified (rollerblader_ocp.ocp.refinement)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.ocp.attempt import Attempt
from rollerblader_ocp.ocp.compiled import Evaluation
from rollerblader_ocp.ocp.method import MethodSpec
from rollerblader_ocp.ocp.refinement import interpolated_nodes, next_method, refinable, refine
from rollerblader_ocp.ocp.solve import solve
from rollerblader_ocp.ocp.transcription import NlpResult
from rollerblader_ocp.ocp.verify import Verification


def _verification(pose: float, clearance: float | None = None, inputs: float = 0.0,
                  verified: bool = False) -> Verification:
    return Verification(pose, pose, pose, 0.0, 0.0, True, verified,
                        min_keep_out_clearance=clearance, max_input_violation=inputs)


def _attempt(pose: float, success: bool = True, verified: bool = False, n: int = 4,
             **kw) -> Attempt:
    t = np.linspace(0.0, 1.0, n + 1)
    X = np.column_stack([t, 2.0 * t])
    U = np.arange(n, dtype=float)[:, None]
    res = NlpResult(t, X, U, 1.0, "Solve_Succeeded" if success else "Infeasible", success,
                    5, 0.1, {})
    return Attempt("straight", res, _verification(pose, verified=verified, **kw))


def test_next_grid_doubles_rk4_steps_for_a_miss_and_intervals_for_a_keep_out_entry():
    ms = MethodSpec(intervals=20, steps_per_interval=2)
    finer, why = next_method(ms, _verification(3e-3))
    assert (finer.intervals, finer.steps_per_interval) == (20, 4)
    assert "RK4 steps per interval doubled" in why and "0.003" in why
    finer, why = next_method(ms, _verification(3e-3, clearance=-0.02))
    assert (finer.intervals, finer.steps_per_interval) == (40, 2)
    assert "keep-out disk entered by 0.02 m" in why
    col = MethodSpec(transcription="collocation", intervals=20)
    finer, _ = next_method(col, _verification(3e-3))
    assert (finer.intervals, finer.collocation_degree) == (40, 3)


def test_only_a_solved_optimum_that_misses_by_discretisation_is_refined():
    assert refinable(_attempt(1e-3))
    assert not refinable(_attempt(1e-3, success=False))          # Ipopt failed
    assert not refinable(_attempt(1e-6, verified=True))          # already verified
    assert not refinable(_attempt(1e-3, inputs=1e-3))            # an input bound left
    assert not refinable(_attempt(float("inf")))                 # CVODES gave up


def test_interpolated_nodes_are_exact_on_a_linear_motion_and_hold_each_input():
    X0, U0 = interpolated_nodes(_attempt(1e-3, n=4), 8)
    s = np.linspace(0.0, 1.0, 9)
    np.testing.assert_allclose(X0, np.column_stack([s, 2.0 * s]), atol=1e-15)
    np.testing.assert_array_equal(U0.ravel(), [0, 0, 1, 1, 2, 2, 3, 3])


def _problem(refinements: int = 3, **method):
    problem, _ = rio.load_ocp_problem(rio.resolve("snakeboard_forward"))
    return replace(problem, method=replace(problem.method, refinements=refinements, **method))


def _fake_solver(errors: list[float], success: list[bool] | None = None):
    """A solver whose k-th round misses by ``errors[k]`` (verified below 1e-4)."""
    calls = []

    def solver(problem, previous, nodes):
        k = len(calls)
        calls.append((problem.method, nodes is None))
        ok = True if success is None else success[k]
        return _attempt(errors[k], success=ok, verified=errors[k] < 1e-4)

    return solver, calls


def test_rounds_stop_when_verified_and_record_each_grid():
    solver, calls = _fake_solver([7e-4, 1e-5])
    problem, best, refinement = refine(_problem(), _attempt(6e-3), solver)
    assert [c[0].steps_per_interval for c in calls] == [4, 8]
    assert all(same for _, same in calls)  # N kept: warm-started from the primal-dual point
    assert best.verified and problem.method.steps_per_interval == 8
    d = refinement.as_dict()
    assert d["refined"] and d["grid"] == {"transcription": "multiple_shooting",
                                          "intervals": 80, "steps_per_interval": 8}
    assert [r["final_pose_error"] for r in d["rounds"]] == [6e-3, 7e-4, 1e-5]


def test_rounds_stop_at_the_limit_at_an_ipopt_failure_and_before_an_oversized_grid():
    solver, calls = _fake_solver([5e-3, 4e-3, 3e-3, 2e-3])
    problem, best, refinement = refine(_problem(refinements=2), _attempt(6e-3), solver)
    assert len(calls) == 2 and len(refinement.rounds) == 3 and not best.verified
    solver, calls = _fake_solver([5e-3, 1e-6], success=[False, True])
    problem, best, refinement = refine(_problem(), _attempt(6e-3), solver)
    assert len(calls) == 1 and problem.method.steps_per_interval == 2  # the solved one kept
    assert best.result.success and refinement.final.steps_per_interval == 2

    def check(p):
        if p.method.steps_per_interval > 4:
            raise InputError("too many steps")

    solver, calls = _fake_solver([5e-3, 1e-6])
    problem, best, refinement = refine(_problem(), _attempt(6e-3), solver, check)
    assert len(calls) == 1 and refinement.rounds[-1].attempt is None
    assert refinement.rounds[-1].note == "not posed: too many steps"
    solver, calls = _fake_solver([1e-6])
    refine(_problem(refinements=0), _attempt(6e-3), solver)
    assert calls == []


@pytest.fixture(scope="module")
def coarse():
    """The snakeboard's 0.5 m forward move on N = 20 intervals of one RK4 step each: the
    optimum of that grid misses its target by 5.8e-3 m when re-simulated."""
    problem = replace(_problem(intervals=20, steps_per_interval=1), guesses=("wave",))
    return problem, solve(problem, jobs=1, evaluation=Evaluation("never"))


def test_a_coarse_optimum_is_refined_until_its_re_simulation_verifies(coarse):
    problem, solution = coarse
    rounds = solution.refinement.rounds
    assert [r.method.steps_per_interval for r in rounds] == [1, 2, 4]
    errors = [r.attempt.verification.final_pose_error for r in rounds]
    assert errors[0] > 5e-3 and errors[-1] < 1e-4 and solution.ok
    # RK4's global error falls as h^4: each halving of h takes at least a factor 4 off
    assert errors[0] / errors[1] > 4 and errors[1] / errors[2] > 4
    assert solution.trajectory.n == 21  # the intervals are kept
    summary = solution.summary()["refinement"]
    assert summary["grid"]["steps_per_interval"] == 4 and summary["limit"] == 3
    # the M = 1 optimum is cheaper only because RK4 gets its effect wrong
    assert rounds[0].attempt.result.cost > 1.1 > solution.cost


def test_the_refined_optimum_is_the_optimum_of_the_finer_grid_solved_directly(coarse):
    problem, refined = coarse
    direct = solve(replace(problem, method=replace(problem.method, steps_per_interval=4,
                                                   refinements=0)),
                   jobs=1, evaluation=Evaluation("never"))
    assert direct.ok and len(direct.refinement.rounds) == 1
    assert refined.cost == pytest.approx(direct.cost, rel=1e-6)
    np.testing.assert_allclose(refined.X, direct.X, atol=1e-5)


def test_refinement_off_keeps_the_coarse_optimum_unverified(coarse):
    problem, _ = coarse
    off = solve(replace(problem, method=replace(problem.method, refinements=0)), jobs=1,
                evaluation=Evaluation("never"))
    assert not off.ok and off.success and len(off.refinement.rounds) == 1
    assert off.verification.final_pose_error > 5e-3


def test_the_refinements_key_reads_from_the_file_and_refuses_out_of_range_values():
    from rollerblader_ocp.core.limits import Limits

    source = rio.resolve("snakeboard_forward", Limits(), overrides=["ocp.refinements=0"])
    problem, _ = rio.load_ocp_problem(source)
    assert problem.method.refinements == 0
    assert rio.load_ocp_problem(rio.resolve("snakeboard_forward"))[0].method.refinements == 3
    for bad in ("7", "-1", "true", "1.5"):
        source = rio.resolve("snakeboard_forward", Limits(), overrides=[f"ocp.refinements={bad}"])
        with pytest.raises(InputError, match=r"snakeboard_forward.toml.*ocp.refinements"):
            rio.load_ocp_problem(source)


def test_verification_tolerances_are_keys_of_the_problem_file_and_decide_verified(coarse):
    from rollerblader_ocp.core.limits import Limits
    from rollerblader_ocp.ocp.control_model import control_model
    from rollerblader_ocp.ocp.tolerance import Tolerances
    from rollerblader_ocp.ocp.verify import verify

    source = rio.resolve("snakeboard_forward", Limits(),
                         overrides=["verification.pose=1e-2", "verification.state=5e-2"])
    problem, _ = rio.load_ocp_problem(source)
    assert problem.tolerances == Tolerances(pose=1e-2, state=5e-2, integrator=1e-10)
    assert rio.load_ocp_problem(rio.resolve("snakeboard_forward"))[0].tolerances == Tolerances()
    coarse_problem, solution = coarse
    first = solution.refinement.rounds[0].attempt  # misses by 5.8e-3 m: verified at 1e-2 only
    model = control_model(coarse_problem.model, coarse_problem.robot)
    r = first.result
    loose = verify(replace(coarse_problem, tolerances=Tolerances(pose=1e-2, state=5e-2)),
                   model, r.X, r.U, t=r.t)
    assert loose.verified and 5e-3 < loose.final_pose_error < 1e-2
    assert not verify(coarse_problem, model, r.X, r.U, t=r.t).verified
    for bad in ("verification.pose=1", "verification.integrator=1e-16",
                "verification.state=-1", "verification.colour=1"):
        with pytest.raises(InputError, match=r"snakeboard_forward.toml.*verification\."):
            rio.load_ocp_problem(rio.resolve("snakeboard_forward", Limits(), overrides=[bad]))


@pytest.mark.slow
def test_when_no_guess_converges_the_attempt_kept_is_the_nearest_to_its_target():
    """New-user trial finding: with every guess failed, the kept result was the one of least
    cost, a 'straight' guess stopped at once as infeasible (cost 0, nothing moved); now it
    is the attempt whose re-simulation ends nearest the target."""
    problem = _problem(intervals=10, steps_per_interval=1, refinements=0)
    solution = solve(problem, jobs=1, evaluation=Evaluation("never"))
    assert not any(a.result.success for a in solution.attempts)
    misses = {a.guess: a.verification.final_state_error for a in solution.attempts}
    assert solution.guess == min(misses, key=misses.get)
    assert solution.verification.final_state_error == min(misses.values())
