"""Independent check of the optima of ``keep_out`` and ``fast_point_to_point`` with rockit.

Each problem is posed again from its numbers alone, in rockit (``rockit.Ocp``,
``rockit.MultipleShooting(N, M=2, intg="rk")``, ``rockit.FreeTime`` for the free final
time), with the full model's ODE ``FullModel(Parameters()).ode`` (``z = (q, v)``, 12
states, 4 inputs) as the only piece taken from rollerblader-ocp: none of the project's
transcription, guesses or solver code is used.

* ``keep_out``: rest to rest from the origin to ``x = 0.6`` in ``T = 4`` s, minimum effort
  ``int u^T u dt`` (``grid="control"``: ``sum_k h u_k^T u_k``, exact for piecewise-constant
  inputs), platform centre outside the disk ``(x - 0.3)^2 + y^2 >= 0.1^2`` at every node
  ``k = 0..N`` (rockit's ``include_first``/``include_last`` both ``True``), ``N = 80``.
* ``fast_point_to_point``: rest to rest from the origin to ``(0.3, 0.2, pi/2)``, minimise
  ``T`` in ``[0.5, 10]`` s, ``|tau_gamma| <= 300`` N m, ``|f_d| <= 300`` N, ``N = 50``.

Both fix the start and end states (at rest at the shape ``(0, 0.1, 0, 0.1)``) and bound the
shape, ``|gamma| <= 0.8``, ``0.1 <= d <= 0.15``, at the interior nodes (the end nodes are fixed
inside the bounds; bounding them too would only duplicate active constraints).  Ipopt runs
with ``tol = 1e-8``, ``mu_strategy = adaptive``.  Each problem is solved from several initial
guesses of this script's own (straight-line pose interpolation at rest with zero inputs,
random perturbations of it with fixed seeds, and for ``keep_out`` paths bowing above and below
the disk, for ``fast_point_to_point`` several initial T), and the best optimum is compared
with the project's reported one (``keep_out`` effort 4470.69, ``fast_point_to_point``
T* = 3.66636 s): the project's optimum should be no worse than rockit's best, within 1e-6
relative.

Usage (the ``bench`` extra provides rockit)::

    .venv/bin/pip install -e '.[bench]'
    .venv/bin/python benchmarks/independent_optimum.py [--problem keep_out|fast_point_to_point]
        [--quick]
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from rollerblader_ocp.paper.oracle import FullModel
from rollerblader_ocp.paper.parameters import Parameters

NX, NU = 12, 4
SHAPE0 = np.array([0.0, 0.1, 0.0, 0.1])  # gamma1, d1, gamma2, d2
SHAPE_LB = np.array([-0.8, 0.1, -0.8, 0.1])
SHAPE_UB = np.array([0.8, 0.15, 0.8, 0.15])
IPOPT = {"tol": 1e-8, "mu_strategy": "adaptive", "max_iter": 3000, "print_level": 0,
         "sb": "yes"}
REL_TOL = 1e-6


@dataclass(frozen=True)
class Problem:
    """The numbers of one problem."""

    name: str
    intervals: int
    pose_end: tuple[float, float, float]
    project_optimum: float
    horizon: float | None = None  # fixed T, or None for a free T in t_bounds
    t_bounds: tuple[float, float] = (0.5, 10.0)
    u_bound: float | None = None
    disk: tuple[float, float, float] | None = None  # (cx, cy, R)
    steps: int = 2


PROBLEMS = {
    "keep_out": Problem("keep_out", 80, (0.6, 0.0, 0.0), 4470.69, horizon=4.0,
                        disk=(0.3, 0.0, 0.1)),
    "fast_point_to_point": Problem("fast_point_to_point", 50, (0.3, 0.2, math.pi / 2),
                                   3.66636, u_bound=300.0),
}


@dataclass
class Guess:
    """An initial guess: node states (NX, N+1), inputs (NU, N) and T."""

    name: str
    Z: np.ndarray
    U: np.ndarray
    T: float


@dataclass
class Result:
    """The outcome of one solve."""

    guess: str
    status: str
    success: bool
    iterations: int
    objective: float
    wall: float
    T: float
    Z: np.ndarray = field(repr=False)
    U: np.ndarray = field(repr=False)
    clearance: float = math.nan  # smallest node clearance |p - c| - R [m]
    clearance_fine: float = math.nan  # the same on the RK4 sub-steps
    y_at_disk: tuple[float, ...] = ()  # platform y where x crosses the disk centre
    max_u: float = math.nan


def rest_state(pose, shape=SHAPE0) -> np.ndarray:
    """The state ``z = (q, 0)`` at rest."""
    return np.concatenate([np.asarray(pose, float), shape, np.zeros(5)])


def straight(pb: Problem, T: float, name: str = "straight", bow: float = 0.0) -> Guess:
    """Pose interpolated from the start to the end at rest, zero inputs.

    ``bow`` adds ``bow * sin(pi s)`` to y (``s = t/T``): with the disk at mid-way, the guess
    passes at ``y = bow`` where ``x`` crosses the centre.
    """
    s = np.linspace(0.0, 1.0, pb.intervals + 1)
    Z = np.tile(rest_state((0.0, 0.0, 0.0))[:, None], (1, s.size))
    for i in range(3):
        Z[i] = s * pb.pose_end[i]
    Z[1] += bow * np.sin(np.pi * s)
    return Guess(name, Z, np.zeros((NU, pb.intervals)), T)


def perturbed(pb: Problem, T: float, seed: int) -> Guess:
    """The straight guess with random pose, shape, velocity and input perturbations
    (interior nodes only; the shapes stay inside their bounds)."""
    rng = np.random.default_rng(seed)
    g = straight(pb, T, f"random seed={seed}")
    n = pb.intervals - 1
    inner = slice(1, pb.intervals)
    g.Z[0, inner] += rng.normal(0.0, 0.03, n)
    g.Z[1, inner] += rng.normal(0.0, 0.03, n)
    g.Z[2, inner] += rng.normal(0.0, 0.2, n)
    g.Z[3:7, inner] = rng.uniform(SHAPE_LB, SHAPE_UB, (n, 4)).T
    g.Z[7:12, inner] = rng.normal(0.0, 0.05, (5, n))
    g.U = rng.normal(0.0, 30.0, (NU, pb.intervals))
    if pb.u_bound is not None:
        g.U = np.clip(g.U, -pb.u_bound, pb.u_bound)
    return g


def sinusoidal(pb: Problem, T: float, strokes: int) -> Guess:
    """The straight guess with this script's own shape oscillation: ``gamma_1 = -gamma_2 =
    0.6 sin(2 pi k s)``, ``d_i = 0.125 - 0.025 cos(2 pi k s)`` (``k`` strokes, zero at the
    ends), the gamma rates in ``v`` to match, pose velocities and inputs zero."""
    g = straight(pb, T, f"sinusoid {strokes} strokes T0={T:g}")
    s = np.linspace(0.0, 1.0, pb.intervals + 1)
    w = 2.0 * np.pi * strokes
    g.Z[3] = 0.6 * np.sin(w * s)
    g.Z[5] = -g.Z[3]
    g.Z[4] = g.Z[6] = 0.125 - 0.025 * np.cos(w * s)
    g.Z[10] = 0.6 * w / T * np.cos(w * s)
    g.Z[11] = -g.Z[10]
    g.Z[10:12, [0, -1]] = 0.0
    return g


def guesses(pb: Problem, quick: bool) -> list[Guess]:
    """This script's own initial guesses for ``pb``."""
    if pb.disk is not None:
        cy, r = pb.disk[1], pb.disk[2]
        above = straight(pb, pb.horizon, "above (y=+0.15 at x=0.3)", bow=cy + r + 0.05)
        below = straight(pb, pb.horizon, "below (y=-0.15 at x=0.3)", bow=cy - r - 0.05)
        if quick:
            return [above, below]
        return [straight(pb, pb.horizon), above, below,
                *(perturbed(pb, pb.horizon, seed) for seed in (0, 1, 2)),
                sinusoidal(pb, pb.horizon, 4)]
    if quick:
        return [straight(pb, 3.0, "straight T0=3")]
    return [*(straight(pb, T0, f"straight T0={T0:g}") for T0 in (1.0, 3.0, 6.0)),
            *(perturbed(pb, 3.0, seed) for seed in (0, 1, 2)),
            sinusoidal(pb, 3.0, 3)]


def solve(pb: Problem, g: Guess, ode: ca.Function) -> Result:
    """Pose ``pb`` in rockit, solve from ``g``."""
    import rockit

    start = time.perf_counter()
    free = pb.horizon is None
    ocp = rockit.Ocp(t0=0, T=rockit.FreeTime(g.T) if free else pb.horizon)
    z = ocp.state(NX)
    u = ocp.control(NU)
    ocp.set_der(z, ode(z, u))
    if free:
        ocp.add_objective(ocp.T)
        ocp.subject_to(pb.t_bounds[0] <= (ocp.T <= pb.t_bounds[1]))
    else:
        ocp.add_objective(ocp.integral(ca.sumsqr(u), grid="control"))
    ocp.subject_to(ocp.at_t0(z) == rest_state((0.0, 0.0, 0.0)))
    ocp.subject_to(ocp.at_tf(z) == rest_state(pb.pose_end))
    for j in range(4):  # shape bounds at the interior nodes (the end nodes are fixed)
        ocp.subject_to(SHAPE_LB[j] <= (z[3 + j] <= SHAPE_UB[j]),
                       include_first=False, include_last=False)
    if pb.u_bound is not None:  # piecewise-constant inputs: one bound per interval
        ocp.subject_to(-pb.u_bound <= (u <= pb.u_bound), include_last=False)
    if pb.disk is not None:
        cx, cy, r = pb.disk
        ocp.subject_to((z[0] - cx) ** 2 + (z[1] - cy) ** 2 >= r**2,
                       grid="control", include_first=True, include_last=True)
    ocp.set_initial(z, g.Z)
    ocp.set_initial(u, g.U)
    ocp.solver("ipopt", {"print_time": False, "ipopt": dict(IPOPT)})
    ocp.method(rockit.MultipleShooting(N=pb.intervals, M=pb.steps, intg="rk"))
    sol = ocp.solve_limited()
    wall = time.perf_counter() - start
    stats = sol.stats
    _, Z = sol.sample(z, grid="control")
    _, U = sol.sample(u, grid="control")
    T = float(sol.value(ocp.T))
    res = Result(g.name, str(stats["return_status"]), bool(stats["success"]),
                 int(stats["iter_count"]), float(sol.value(ocp.objective)), wall, T,
                 np.asarray(Z).T, np.asarray(U).T[:, :-1])
    res.max_u = float(np.max(np.abs(res.U)))
    if pb.disk is not None:
        cx, cy, r = pb.disk
        res.clearance = float(np.min(np.hypot(res.Z[0] - cx, res.Z[1] - cy)) - r)
        _, Zf = sol.sample(z, grid="integrator", refine=10)
        Zf = np.asarray(Zf)
        res.clearance_fine = float(np.min(np.hypot(Zf[:, 0] - cx, Zf[:, 1] - cy)) - r)
        res.y_at_disk = crossings(res.Z[0], res.Z[1], cx)
    return res


def crossings(x: np.ndarray, y: np.ndarray, xc: float) -> tuple[float, ...]:
    """y, linearly interpolated between nodes, wherever x crosses ``xc``."""
    out = []
    for k in range(len(x) - 1):
        a, b = x[k] - xc, x[k + 1] - xc
        if a == 0.0:
            out.append(float(y[k]))
        elif a * b < 0.0:
            s = a / (a - b)
            out.append(float(y[k] + s * (y[k + 1] - y[k])))
    return tuple(out)


def report(pb: Problem, results: list[Result]) -> None:
    """Print the table and the verdict for ``pb``."""
    what = "T [s]" if pb.horizon is None else "effort"
    print(f"\n== {pb.name} (N = {pb.intervals}, M = {pb.steps}, rockit MultipleShooting rk)")
    head = f"{'guess':28s} {'status':26s} {'iter':>5s} {what:>14s} {'wall [s]':>9s}"
    if pb.disk is not None:
        head += f" {'clear node':>11s} {'clear fine':>11s}  y at x=0.3"
    else:
        head += f" {'max|u|':>8s}"
    print(head)
    for r in results:
        line = (f"{r.guess:28s} {r.status:26s} {r.iterations:5d} {r.objective:14.8f} "
                f"{r.wall:9.1f}")
        if pb.disk is not None:
            ys = ", ".join(f"{v:+.4f}" for v in r.y_at_disk)
            line += f" {r.clearance:11.2e} {r.clearance_fine:11.2e}  {ys}"
        else:
            line += f" {r.max_u:8.2f}"
        print(line, flush=True)
    ok = [r for r in results if r.success]
    if not ok:
        print("verdict: no guess converged; nothing to compare")
        return
    best = min(ok, key=lambda r: r.objective)
    ref = pb.project_optimum
    rel = (ref - best.objective) / abs(best.objective)
    print(f"best rockit optimum: {best.objective:.10g} (guess {best.guess!r})", end="")
    if pb.disk is not None:
        side = "above" if all(v > 0 for v in best.y_at_disk) else (
            "below" if all(v < 0 for v in best.y_at_disk) else "mixed")
        print(f", y at x=0.3: {', '.join(f'{v:+.6f}' for v in best.y_at_disk)} ({side}),"
              f" node clearance {best.clearance:.3e} m", end="")
    print()
    print(f"project optimum: {ref:.10g}; (project - rockit best) / rockit best = {rel:+.3e}")
    # the project's figure is quoted to 6 significant digits: allow its rounding as well
    slack = max(REL_TOL, 0.5 * 10.0 ** (math.floor(math.log10(abs(ref))) - 5) / abs(ref))
    if rel <= slack:
        print(f"verdict: the project's optimum is no worse than rockit's best "
              f"(within {slack:.1e} relative)")
    else:
        print(f"verdict: rockit found a BETTER local optimum, by {rel:.3e} relative")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", choices=sorted(PROBLEMS), action="append",
                        help="the problem to check (repeatable; default both)")
    parser.add_argument("--quick", action="store_true",
                        help="one or two guesses per problem instead of seven")
    parser.add_argument("--guess", metavar="TEXT",
                        help="only the guesses whose name contains TEXT")
    args = parser.parse_args()
    ode = FullModel(Parameters()).ode
    start = time.perf_counter()
    for name in args.problem or ["keep_out", "fast_point_to_point"]:
        pb = PROBLEMS[name]
        results = []
        for g in guesses(pb, args.quick):
            if args.guess and args.guess not in g.name:
                continue
            r = solve(pb, g, ode)
            print(f"[{pb.name}] {r.guess}: {r.status}, {r.iterations} it, "
                  f"objective {r.objective:.10g}, {r.wall:.1f} s", flush=True)
            results.append(r)
        report(pb, results)
    print(f"\ntotal wall time {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
