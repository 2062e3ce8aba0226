"""Benchmark: Lie brackets of the 12-state, 4-input ROLLERBLADER (full model) up to degree K.

Compares, in one run, the checker's bracket engine (P. Hall basis, brackets memoized and
built from Jacobian-vector products) with a naive one (every word of the free magma over
the five fields up to degree K, each bracket built from scratch with full symbolic
Jacobians).  Usage::

    .venv/bin/python benchmarks/controllability.py [--naive-degree 4]
"""

from __future__ import annotations

import argparse
import itertools
import time

import casadi as ca
import numpy as np

from rollerblader_ocp.controllability import check
from rollerblader_ocp.controllability.hall import hall_basis
from rollerblader_ocp.controllability.system import BracketEvaluator
from rollerblader_ocp.paper.controllability import equilibrium, full_system


def naive_values(system, x0, max_degree):
    """Every left-nested word [f_a1,[f_a2,[...,f_ak]]], each rebuilt with full Jacobians."""
    x, fields = system.x, system.fields
    exprs = []
    for k in range(1, max_degree + 1):
        for word in itertools.product(range(len(fields)), repeat=k):
            v = fields[word[-1]]
            for a in reversed(word[:-1]):
                f = fields[a]
                v = ca.mtimes(ca.jacobian(v, x), f) - ca.mtimes(ca.jacobian(f, x), v)
            exprs.append(v)
    fun = ca.Function("naive", [x], [ca.horzcat(*exprs)])
    return np.asarray(fun(x0)), len(exprs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--naive-degree", type=int, default=4)
    args = parser.parse_args()
    system = full_system()
    x0 = equilibrium((0.3, 0.11, -0.5, 0.13))
    rows = []
    for K in range(2, args.naive_degree + 1):
        t = time.perf_counter()
        V = BracketEvaluator(system).values(hall_basis(5, K), x0)
        ours = time.perf_counter() - t
        t = time.perf_counter()
        W, nwords = naive_values(system, x0, K)
        naive = time.perf_counter() - t
        same = np.linalg.matrix_rank(V, 1e-8 * np.abs(V).max()) == np.linalg.matrix_rank(
            W, 1e-8 * np.abs(W).max())
        rows.append((K, V.shape[1], ours, nwords, naive, same))
    print(f"{'K':>2s} {'Hall':>6s} {'ours [s]':>9s} {'words':>6s} {'naive [s]':>10s} "
          f"{'ratio':>7s}  same rank")
    for K, nh, ours, nw, naive, same in rows:
        print(f"{K:2d} {nh:6d} {ours:9.3f} {nw:6d} {naive:10.3f} {naive / ours:7.1f}  {same}")
    for K in (5, 6):
        t = time.perf_counter()
        res = check(system, x0, K)
        print(f"full check (LARC + Sussmann search) to degree {K}: "
              f"{time.perf_counter() - t:.2f} s, verdict {res.verdict}")


if __name__ == "__main__":
    main()
