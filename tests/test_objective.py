"""Objective terms and a free final time against closed forms on the double integrator."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.ocp.collocation import DirectCollocation
from rollerblader_ocp.ocp.objective import Effort, InputRate, Time
from rollerblader_ocp.ocp.transcription import MultipleShooting, Ocp

D = 1.0  # rest-to-rest distance [m]


def double_integrator(terms, horizon=2.0, bounds=None, a=np.inf):
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    ode = ca.Function("ode", [x, u], [ca.vertcat(x[1], u)])
    return Ocp(ode, horizon, np.zeros(2), np.array([D, 0.0]), np.full(2, -np.inf),
               np.full(2, np.inf), np.array([-a]), np.array([a]), np.array([1.0]),
               terms=terms, horizon_bounds=bounds)


def solve(ocp, N=20, method=None):
    method = method or MultipleShooting(N, 4, threads=1)
    t = np.linspace(0, ocp.horizon, N + 1)
    X0 = np.column_stack([D * t / ocp.horizon, np.full(N + 1, D / ocp.horizon)])
    return method.build(ocp).solve(X0, np.zeros((N, 1)))


@pytest.mark.parametrize("method", ["shooting", "collocation"])
def test_minimum_time_is_the_bang_bang_closed_form(method):
    # |u| <= a, rest to rest over D: accelerate then brake, T* = 2 sqrt(D / a); with an even
    # number of piecewise-constant intervals the switch at T*/2 is on the grid, so it is exact.
    a, N = 2.0, 20
    m = MultipleShooting(N, 4, threads=1) if method == "shooting" else \
        DirectCollocation(N, 3, threads=1)
    res = solve(double_integrator((Time(1.0),), 1.0, (0.1, 10.0), a), N, m)
    assert res.success
    assert res.T == pytest.approx(2 * np.sqrt(D / a), rel=1e-6)
    assert res.cost == pytest.approx(res.T, rel=1e-12)
    np.testing.assert_allclose(res.U[: N // 2, 0], a, rtol=1e-5)
    np.testing.assert_allclose(res.U[N // 2:, 0], -a, rtol=1e-5)
    np.testing.assert_allclose(res.t, np.linspace(0, res.T, N + 1))


def test_free_time_effort_takes_the_longest_horizon():
    # minimum energy 12 D^2 / T^3 * N^2 / (N^2 - 1) decreases with T: T* = hi
    N, hi = 20, 3.0
    res = solve(double_integrator((Effort((1.0,)),), 2.0, (1.0, hi)), N)
    assert res.T == pytest.approx(hi, rel=1e-7)
    assert res.cost == pytest.approx(12 * D**2 / hi**3 * N**2 / (N**2 - 1), rel=1e-7)


def test_time_plus_effort_balances_at_the_closed_form():
    # J(T) = w T + c / T^3 with c = 12 D^2 N^2 / (N^2 - 1): J'(T) = 0 at T* = (3 c / w)^(1/4)
    N, w = 20, 0.5
    c = 12 * D**2 * N**2 / (N**2 - 1)
    res = solve(double_integrator((Effort((1.0,)), Time(w)), 2.0, (0.5, 20.0)), N)
    T_star = (3 * c / w) ** 0.25
    assert res.T == pytest.approx(T_star, rel=1e-6)
    assert res.cost == pytest.approx(w * T_star + c / T_star**3, rel=1e-8)


def test_input_rate_smooths_and_is_counted_exactly():
    N = 20
    plain = solve(double_integrator((Effort((1.0,)),)), N)
    smooth = solve(double_integrator((Effort((1.0,)), InputRate(100.0))), N)
    assert plain.success and smooth.success
    jumps = [float(np.sum(np.diff(r.U[:, 0]) ** 2)) for r in (plain, smooth)]
    assert jumps[1] < 0.9 * jumps[0]  # rest to rest needs a sign change: a floor near 0.375
    value = Effort((1.0,)).value(2.0, smooth.U) + InputRate(100.0).value(2.0, smooth.U)
    assert smooth.cost == pytest.approx(value, rel=1e-12)
    assert smooth.cost > plain.cost  # the smoother optimum costs more effort


def test_warm_start_from_the_own_optimum_converges_at_once():
    ocp = double_integrator((Effort((1.0,)),))
    nlp = MultipleShooting(20, 4, threads=1).build(ocp)
    t = np.linspace(0, 2.0, 21)
    first = nlp.solve(np.column_stack([D * t / 2, np.full(21, D / 2)]), np.zeros((20, 1)))
    again = nlp.solve(first.X, first.U, warm=first)
    assert again.success and again.iterations <= 3
    assert again.cost == pytest.approx(first.cost, rel=1e-9)


def test_terms_validate_their_weights():
    with pytest.raises(InputError, match="weight must be finite and >= 0"):
        Time(-1.0)
    with pytest.raises(InputError, match="not all be zero"):
        Effort((0.0, 0.0))


def test_a_time_term_without_a_free_final_time_names_the_key(capsys):
    # issue 28 item 8: the refusal named the file only
    from rollerblader_ocp.cli import main
    from rollerblader_ocp.inputs.problem_file import resolve

    assert main(["solve", "snakeboard_forward", "--set", "cost.time=1.0", "--quiet",
                 "--out", "/nonexistent/never"]) == 2
    assert capsys.readouterr().err == (
        f"rollerblader-ocp: error: {resolve('snakeboard_forward').path}: key 'cost.time': a "
        "'time' cost term needs a free final time: [ocp] horizon = [lo, hi] (from --set "
        "cost.time)\n")
