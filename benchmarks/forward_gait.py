"""Benchmark: solve ``forward_gait`` with rollerblader-ocp and with rockit, in one run.

Both solve the same NLP: the full torque-driven model (``FullModel.ode``), the effort
``int u^T W u dt``, the same boundary states, shape bounds, Ipopt options and initial
guess (the paper's forward gait sampled on the grid), by direct multiple shooting with
N = 50 intervals and M = 2 RK4 steps per interval.  The script checks that both reach
the same cost, then prints the wall-time ratio (set-up plus solve) measured in this run.

Usage::

    .venv/bin/pip install -e '.[bench]'
    .venv/bin/python benchmarks/forward_gait.py [--repeat 3] [--rockit-expand]
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np

from rollerblader_ocp.core.layout import FULL_STATE
from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.ocp.boundary import resolve_boundaries
from rollerblader_ocp.ocp.compiled import Evaluation
from rollerblader_ocp.ocp.control_model import control_model
from rollerblader_ocp.ocp.guess import gait_guess
from rollerblader_ocp.ocp.solve import build_ocp
from rollerblader_ocp.ocp.transcription import DEFAULT_IPOPT, MultipleShooting


def load():
    problem, gaits = rio.load_ocp_problem(rio.resolve("forward_gait"))
    problem = resolve_boundaries(problem)
    model = control_model(problem.model, problem.robot)
    ocp = build_ocp(problem, model)
    t = np.linspace(0.0, problem.horizon, problem.intervals + 1)
    X0, U0 = gait_guess(problem, model, t, gaits["paper_forward"])
    ipopt = {**DEFAULT_IPOPT, **dict(problem.ipopt)}
    return problem, ocp, X0, U0, ipopt


def run_ours(problem, ocp, X0, U0, ipopt, threads, policy="never"):
    start = time.perf_counter()
    nlp = MultipleShooting(problem.intervals, problem.steps_per_interval, threads,
                           Evaluation(policy)).build(ocp, dict(problem.ipopt))
    res = nlp.solve(X0, U0)
    return time.perf_counter() - start, res.cost, res.iterations, res.status


def run_rockit(problem, ocp, X0, U0, ipopt, expand):
    import rockit

    start = time.perf_counter()
    roc = rockit.Ocp(t0=0, T=problem.horizon)
    z = roc.state(ocp.nx)
    u = roc.control(ocp.nu)
    roc.set_der(z, ocp.ode(z, u))
    roc.add_objective(roc.integral(ca.mtimes([u.T, ca.diag(ocp.weights), u])))
    roc.subject_to(roc.at_t0(z) == ocp.x0)
    roc.subject_to(roc.at_tf(z) == ocp.xf)
    for i in FULL_STATE.index("shape"):
        roc.subject_to(ocp.x_lb[i] <= (z[i] <= ocp.x_ub[i]))
    roc.set_initial(z, X0.T)
    roc.set_initial(u, np.vstack([U0, U0[-1:]]).T[:, :-1])
    opts = {"print_time": False, "ipopt": ipopt}
    if expand:
        opts["expand"] = True
    roc.solver("ipopt", opts)
    roc.method(rockit.MultipleShooting(N=problem.intervals, M=problem.steps_per_interval,
                                       intg="rk"))
    sol = roc.solve()
    stats = sol.stats
    cost = float(sol.value(roc.objective))
    return time.perf_counter() - start, cost, int(stats["iter_count"]), stats["return_status"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--rockit-expand", action="store_true",
                        help="also run rockit with expand=True (SX expansion of its NLP)")
    parser.add_argument("--compiled", action="store_true",
                        help="also run the compiled library (cached; the first call compiles "
                             "it, outside the timed rounds)")
    args = parser.parse_args()
    problem, ocp, X0, U0, ipopt = load()
    rows = []
    if args.compiled:
        compile_time = run_ours(problem, ocp, X0, U0, ipopt, 2, "always")[0]
        print(f"compiled library ready after {compile_time:.1f} s (compiled now or cached)")
    for _ in range(args.repeat):
        rows.append(("rollerblader-ocp (2 threads)", *run_ours(problem, ocp, X0, U0, ipopt, 2)))
        rows.append(("rollerblader-ocp (serial)", *run_ours(problem, ocp, X0, U0, ipopt, 1)))
        if args.compiled:
            rows.append(("rollerblader-ocp (compiled)",
                         *run_ours(problem, ocp, X0, U0, ipopt, 2, "always")))
        rows.append(("rockit (default)", *run_rockit(problem, ocp, X0, U0, ipopt, False)))
        if args.rockit_expand:
            rows.append(("rockit (expand=True)", *run_rockit(problem, ocp, X0, U0, ipopt, True)))
    print(f"{'solver':30s} {'wall [s]':>9s} {'cost':>16s} {'iter':>5s}  status")
    for name, wall, cost, it, status in rows:
        print(f"{name:30s} {wall:9.2f} {cost:16.8g} {it:5d}  {status}")
    best = {}
    for name, wall, cost, *_ in rows:
        best[name] = min(best.get(name, (np.inf, cost)), (wall, cost))
    ours_t, ours_c = best["rollerblader-ocp (2 threads)"]
    for name, (wall, cost) in best.items():
        if name.startswith("rockit"):
            same = abs(cost - ours_c) <= 1e-6 * abs(ours_c)
            print(f"{name}: same cost as ours: {same} (|diff| = {abs(cost - ours_c):.3g}); "
                  f"wall-time ratio rockit / ours = {wall / ours_t:.1f}")
    serial_t, _ = best["rollerblader-ocp (serial)"]
    print(f"ours serial / ours 2 threads = {serial_t / ours_t:.2f}")
    if args.compiled:
        lib_t, lib_c = best["rollerblader-ocp (compiled)"]
        print(f"compiled: same cost {abs(lib_c - ours_c) <= 1e-9 * abs(ours_c)}; "
              f"ours 2 threads / compiled = {ours_t / lib_t:.2f}")
        for name, (wall, _cost) in best.items():
            if name.startswith("rockit"):
                print(f"{name}: wall-time ratio rockit / compiled = {wall / lib_t:.1f}")


if __name__ == "__main__":
    main()
