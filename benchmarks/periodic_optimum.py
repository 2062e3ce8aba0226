"""Independent check of the optima of ``periodic_forward`` and ``periodic_rotary`` with rockit.

Each problem is posed again from its numbers alone, in rockit (``rockit.Ocp``,
``rockit.MultipleShooting(N=50, M=2, intg="rk")``, RK4, ``T = 1`` s fixed), with the full
model's ODE ``FullModel(Parameters(c_roll=10.0)).ode`` (``z = (x, y, theta, gamma1, d1,
gamma2, d2, xdot, ydot, thetadot, gamma1dot, gamma2dot)``, ``xdot, ydot`` in the world frame;
``u = (tau_gamma1, f_d1, tau_gamma2, f_d2)``; ``c_roll = 10`` N s/m viscous rolling resistance)
as the only piece taken from rollerblader-ocp: none of the project's transcription, guesses or
solver code is used.

The NLP, for both problems:

* minimise the effort ``int u^T u dt`` with ``grid="control"`` (``sum_k h u_k^T u_k``, exact
  for piecewise-constant inputs), inputs unbounded;
* start pose fixed, ``x(0) = y(0) = theta(0) = 0``; the rest of the start state is free;
* shape bounds ``|gamma_i| <= 0.8``, ``0.1 <= d_i <= 0.15`` at the nodes ``k = 0..N-1``
  (node ``N`` has the shape of node 0 by periodicity; bounding it too would only duplicate
  active constraints);
* periodicity: the end state is the start state carried by the stride ``(dx, dy, dtheta)``
  given in the start's body frame, ``x(T) = x(0) + cos(th0) dx - sin(th0) dy``,
  ``y(T) = y(0) + sin(th0) dx + cos(th0) dy``, ``theta(T) = theta(0) + dtheta``; the shape
  ``(gamma1, d1, gamma2, d2)`` and the rates ``gamma1dot, gamma2dot`` equal at both ends, and
  the body-frame velocity ``R(theta)^T (xdot, ydot)`` and ``thetadot`` equal at both ends;
* ``periodic_forward``: ``(dx, dy, dtheta) = (0.207443, 0, 0)``, project optimum 3289.67;
* ``periodic_rotary``: ``(dx, dy, dtheta) = (0, 0, -4.14886)``, project optimum 17877.86
  (from its guess ``gait:rotary_lag``, added after this script found that optimum; the
  project's other guesses end at the local optima 18408.8 and 18553.1).

Ipopt runs with ``tol = 1e-8``, ``mu_strategy = adaptive``, ``max_iter = 3000``.  The
per-interval RK4 map is expanded to SX (``MultipleShooting(..., expand=True)``: the same
transcription, only evaluated faster; ``--no-expand`` keeps rockit's MX default).  Each
problem is solved from this script's own initial guesses: a constant-body-velocity coast along
the stride at the mid-bounds shape with zero inputs; sinusoidal shape strokes on top of the coast
(``gamma1 = -gamma2`` mirror-symmetric, ``gamma1 = gamma2``, a quarter-period phase lag or
lead, unequal biased strokes; several amplitudes, stroke counts and ``d`` phases; gamma rates
to match); and random
perturbations of the coast with fixed seeds.  Every optimum is re-checked outside rockit (own
RK4 defects, periodicity and bound residuals, effort recomputed from the inputs).  The best
optimum is compared with the project's: the project's should be no worse than rockit's best,
within 1e-6 relative (plus the rounding of its quoted figure).  If rockit finds a better
rotary optimum, its node states and inputs are saved to ``/tmp/rotary_best.npz`` (``X``
``(N+1, 12)``, ``U`` ``(N, 4)``).

Usage (the ``bench`` extra provides rockit)::

    .venv/bin/pip install -e '.[bench]'
    .venv/bin/python benchmarks/periodic_optimum.py [--problem periodic_forward|periodic_rotary]
        [--quick] [--guess TEXT] [--no-expand]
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
C_ROLL = 10.0
SHAPE_MID = np.array([0.0, 0.125, 0.0, 0.125])  # gamma1, d1, gamma2, d2
SHAPE_LB = np.array([-0.8, 0.1, -0.8, 0.1])
SHAPE_UB = np.array([0.8, 0.15, 0.8, 0.15])
IPOPT = {"tol": 1e-8, "mu_strategy": "adaptive", "max_iter": 3000, "print_level": 0,
         "sb": "yes"}
REL_TOL = 1e-6
ROTARY_FILE = "/tmp/rotary_best.npz"


@dataclass(frozen=True)
class Problem:
    """The numbers of one periodic problem."""

    name: str
    stride: tuple[float, float, float]  # (dx, dy, dtheta) in the start's body frame
    project_optimum: float
    other_optima: tuple[float, ...] = ()
    horizon: float = 1.0
    intervals: int = 50
    steps: int = 2


PROBLEMS = {
    "periodic_forward": Problem("periodic_forward", (0.207443, 0.0, 0.0), 3289.67),
    "periodic_rotary": Problem("periodic_rotary", (0.0, 0.0, -4.14886), 17877.86,
                               other_optima=(18408.8, 18553.1)),
}


@dataclass
class Guess:
    """An initial guess: node states (NX, N+1) and inputs (NU, N)."""

    name: str
    Z: np.ndarray
    U: np.ndarray


@dataclass
class Result:
    """The outcome of one solve."""

    guess: str
    status: str
    success: bool
    iterations: int
    objective: float
    wall: float
    Z: np.ndarray = field(repr=False)  # (NX, N+1)
    U: np.ndarray = field(repr=False)  # (NU, N)
    effort: float = math.nan  # sum_k h u_k^T u_k recomputed here
    defect: float = math.nan  # largest |own RK4(z_k, u_k) - z_{k+1}|
    periodic: float = math.nan  # largest periodicity residual
    bounds: float = math.nan  # largest shape-bound violation (>= 0)


# ---------------------------------------------------------------------------- SE(2)
def rot(th: float) -> np.ndarray:
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s], [s, c]])


def twist(stride: tuple[float, float, float]) -> np.ndarray:
    """The body twist ``(vx, vy, w)`` whose flow for unit time is the displacement ``stride``."""
    dx, dy, w = stride
    if abs(w) < 1e-12:
        return np.array([dx, dy, 0.0])
    a, b = math.sin(w) / w, (1.0 - math.cos(w)) / w
    V = np.array([[a, -b], [b, a]])  # (dx, dy) = V (vx, vy)
    return np.array([*np.linalg.solve(V, [dx, dy]), w])


def flow(xi: np.ndarray, t: float) -> np.ndarray:
    """The pose reached from the origin after time ``t`` at constant body twist ``xi``."""
    vx, vy, w = xi
    if abs(w) < 1e-12:
        return np.array([vx * t, vy * t, 0.0])
    th = w * t
    a, b = math.sin(th) / w, (1.0 - math.cos(th)) / w
    return np.array([a * vx - b * vy, b * vx + a * vy, th])


# ---------------------------------------------------------------------------- guesses
def coast(pb: Problem, name: str = "coast") -> Guess:
    """Constant body velocity along the stride, mid-bounds shape, zero rates, zero inputs."""
    n, T = pb.intervals, pb.horizon
    xi = twist(pb.stride) / T
    Z = np.zeros((NX, n + 1))
    for k, t in enumerate(np.linspace(0.0, T, n + 1)):
        pose = flow(xi, t)
        Z[0:3, k] = pose
        Z[3:7, k] = SHAPE_MID
        Z[7:9, k] = rot(pose[2]) @ xi[:2]  # world-frame xdot, ydot
        Z[9, k] = xi[2]
    return Guess(name, Z, np.zeros((NU, n)))


def strokes(pb: Problem, amp: float, k: int, mode: str, d_phase: float = 0.5 * math.pi,
            d_amp: float = 0.02, amp2: float | None = None, bias1: float = 0.0,
            bias2: float = 0.0) -> Guess:
    """The coast with ``k`` sinusoidal shape strokes per period.

    ``gamma1 = bias1 + amp sin(w t)``, ``gamma2 = bias2 + s amp2 sin(w t + lag)`` with
    ``s = -1`` for ``mode = "mirror"`` (``gamma1 = -gamma2``), ``s = 1`` for ``"same"``
    (``gamma1 = gamma2``) and ``"lag"``/``"lead"`` (asymmetric: ``gamma2`` a quarter period
    behind/ahead); ``amp2 = amp`` by default; ``d_i = 0.125 + d_amp sin(w t + lag_i + d_phase)``
    (``lag_1 = 0``, ``lag_2 = lag``); gamma rates to match.
    """
    amp2 = amp if amp2 is None else amp2
    name = f"{mode} A={amp:g}" + (f"/{amp2:g}" if amp2 != amp else "") + f" k={k}"
    if bias1 or bias2:
        name += f" bias={bias1:+g}/{bias2:+g}"
    name += f" dphi={d_phase / math.pi:g}pi"
    g = coast(pb, name)
    t = np.linspace(0.0, pb.horizon, pb.intervals + 1)
    w = 2.0 * math.pi * k / pb.horizon
    lag = {"mirror": 0.0, "same": 0.0, "lag": -0.5 * math.pi, "lead": 0.5 * math.pi}[mode]
    sign = -1.0 if mode == "mirror" else 1.0
    g.Z[3] = bias1 + amp * np.sin(w * t)
    g.Z[5] = bias2 + sign * amp2 * np.sin(w * t + lag)
    g.Z[10] = amp * w * np.cos(w * t)
    g.Z[11] = sign * amp2 * w * np.cos(w * t + lag)
    g.Z[4] = 0.125 + d_amp * np.sin(w * t + d_phase)
    g.Z[6] = 0.125 + d_amp * np.sin(w * t + lag + d_phase)
    return g


def perturbed(pb: Problem, seed: int) -> Guess:
    """The coast with random shape, velocity, pose and input perturbations (fixed seed; the
    shapes stay inside their bounds)."""
    rng = np.random.default_rng(seed)
    g = coast(pb, f"random seed={seed}")
    m = pb.intervals + 1
    g.Z[0:2] += rng.normal(0.0, 0.02, (2, m))
    g.Z[2] += rng.normal(0.0, 0.1, m)
    g.Z[3:7] = rng.uniform(SHAPE_LB + [0.2, 0.005, 0.2, 0.005],
                           SHAPE_UB - [0.2, 0.005, 0.2, 0.005], (m, 4)).T
    g.Z[7:12] += rng.normal(0.0, 0.1, (5, m))
    g.U = rng.normal(0.0, 20.0, (NU, pb.intervals))
    return g


def guesses(pb: Problem, quick: bool) -> list[Guess]:
    """This script's own initial guesses for ``pb``."""
    rotary = abs(pb.stride[2]) > 0.0
    main, other = ("same", "mirror") if rotary else ("mirror", "same")
    if quick:
        return [coast(pb), strokes(pb, 0.6, 1, main)]
    # one leg's stroke smaller and biased (for the rotary problem, towards the turn)
    biased = (strokes(pb, 0.35, 1, "same", amp2=0.5, bias1=-0.3, d_phase=-0.5 * math.pi)
              if rotary
              else strokes(pb, 0.4, 1, "mirror", amp2=0.6, bias1=0.2))
    return [coast(pb),
            strokes(pb, 0.3, 1, main),
            strokes(pb, 0.6, 1, main),
            strokes(pb, 0.6, 1, main, d_phase=0.0),
            strokes(pb, 0.75, 1, main, d_phase=-0.5 * math.pi),
            strokes(pb, 0.5, 2, main),
            strokes(pb, 0.5, 1, other),
            strokes(pb, 0.6, 1, "lag"),
            strokes(pb, 0.6, 1, "lead"),
            biased,
            *(perturbed(pb, seed) for seed in (0, 1, 2))]


# ---------------------------------------------------------------------------- rockit
def carried(stride, pose0):
    """The start pose ``pose0`` carried by ``stride`` (given in the start's body frame)."""
    dx, dy, dth = stride
    x0, y0, th0 = pose0[0], pose0[1], pose0[2]
    return (x0 + ca.cos(th0) * dx - ca.sin(th0) * dy,
            y0 + ca.sin(th0) * dx + ca.cos(th0) * dy,
            th0 + dth)


def body_velocity(z):
    """``(R(theta)^T (xdot, ydot), thetadot)``."""
    th, xd, yd = z[2], z[7], z[8]
    return (ca.cos(th) * xd + ca.sin(th) * yd, -ca.sin(th) * xd + ca.cos(th) * yd, z[9])


def solve(pb: Problem, g: Guess, ode: ca.Function, expand: bool) -> Result:
    """Pose ``pb`` in rockit, solve from ``g``."""
    import rockit

    start = time.perf_counter()
    ocp = rockit.Ocp(t0=0, T=pb.horizon)
    z = ocp.state(NX)
    u = ocp.control(NU)
    ocp.set_der(z, ode(z, u))
    ocp.add_objective(ocp.integral(ca.sumsqr(u), grid="control"))
    z0, zT = ocp.at_t0(z), ocp.at_tf(z)
    ocp.subject_to(z0[0:3] == 0.0)
    xT, yT, thT = carried(pb.stride, z0[0:3])
    ocp.subject_to(zT[0] == xT)
    ocp.subject_to(zT[1] == yT)
    ocp.subject_to(zT[2] == thT)
    ocp.subject_to(zT[3:7] == z0[3:7])  # shape
    ocp.subject_to(zT[10:12] == z0[10:12])  # gamma rates
    for a, b in zip(body_velocity(zT), body_velocity(z0), strict=True):
        ocp.subject_to(a == b)
    for j in range(4):  # nodes 0..N-1; node N equals node 0 in shape
        ocp.subject_to(SHAPE_LB[j] <= (z[3 + j] <= SHAPE_UB[j]),
                       include_first=True, include_last=False)
    ocp.set_initial(z, g.Z)
    ocp.set_initial(u, g.U)
    ocp.solver("ipopt", {"print_time": False, "ipopt": dict(IPOPT)})
    ocp.method(rockit.MultipleShooting(N=pb.intervals, M=pb.steps, intg="rk", expand=expand))
    try:
        sol = ocp.solve_limited()
    except RuntimeError:  # Ipopt stopped without an acceptable point (e.g. local infeasibility)
        sol = ocp.non_converged_solution
    wall = time.perf_counter() - start
    stats = sol.stats
    _, Z = sol.sample(z, grid="control")
    _, U = sol.sample(u, grid="control")
    res = Result(g.name, str(stats["return_status"]), bool(stats["success"]),
                 int(stats["iter_count"]), float(sol.value(ocp.objective)), wall,
                 np.asarray(Z).T, np.asarray(U).T[:, :-1])
    verify(pb, res, ode)
    return res


# ---------------------------------------------------------------------------- checks
def rk4(ode: ca.Function, z: np.ndarray, u: np.ndarray, h: float, steps: int) -> np.ndarray:
    dt = h / steps
    for _ in range(steps):
        k1 = np.asarray(ode(z, u)).ravel()
        k2 = np.asarray(ode(z + dt / 2 * k1, u)).ravel()
        k3 = np.asarray(ode(z + dt / 2 * k2, u)).ravel()
        k4 = np.asarray(ode(z + dt * k3, u)).ravel()
        z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return z


def verify(pb: Problem, r: Result, ode: ca.Function) -> None:
    """Re-check the optimum outside rockit: RK4 defects, periodicity, bounds, effort."""
    h = pb.horizon / pb.intervals
    Z, U = r.Z, r.U
    r.effort = float(h * np.sum(U**2))
    r.defect = max(float(np.max(np.abs(rk4(ode, Z[:, k], U[:, k], h, pb.steps) - Z[:, k + 1])))
                   for k in range(pb.intervals))
    z0, zT = Z[:, 0], Z[:, -1]
    pose = np.array([float(v) for v in carried(pb.stride, z0[0:3])])
    res = [*z0[0:3], *(zT[0:3] - pose), *(zT[3:7] - z0[3:7]), *(zT[10:12] - z0[10:12]),
           *(np.array([float(v) for v in body_velocity(zT)])
             - np.array([float(v) for v in body_velocity(z0)]))]
    r.periodic = float(np.max(np.abs(res)))
    shape = Z[3:7, :-1]
    r.bounds = float(max(0.0, np.max(SHAPE_LB[:, None] - shape), np.max(shape - SHAPE_UB[:, None])))


def shape_summary(r: Result) -> list[str]:
    """The optimal shape trajectory: ranges, and a fit ``mean + amp sin(2 pi t / T + phase)``
    of its first harmonic (with the size of the rest), plus symmetry measures."""
    g1, d1, g2, d2 = r.Z[3], r.Z[4], r.Z[5], r.Z[6]
    lines = []
    for nm, v in (("gamma1", g1), ("d1", d1), ("gamma2", g2), ("d2", d2)):
        c = np.fft.rfft(v[:-1]) / (v.size - 1)
        amp, phase = 2.0 * abs(c[1]), float(np.angle(c[1])) + 0.5 * math.pi
        rest = np.sqrt(2.0 * np.sum(np.abs(c[2:]) ** 2))
        phase = (phase + math.pi) % (2.0 * math.pi) - math.pi
        lines.append(f"  {nm:6s}: range [{v.min():+.4f}, {v.max():+.4f}]; "
                     f"~ {c[0].real:+.4f} + {amp:.4f} sin(2 pi t/T {phase:+.3f}), "
                     f"higher harmonics rms {rest:.4f}")
    lines.append(f"  max|gamma1 + gamma2| = {np.max(np.abs(g1 + g2)):.4f}, "
                 f"max|gamma1 - gamma2| = {np.max(np.abs(g1 - g2)):.4f}, "
                 f"max|d1 - d2| = {np.max(np.abs(d1 - d2)):.4f}")
    at = [f"{nm} at {lim:g} on {int(np.sum(np.abs(v[:-1] - lim) < 1e-6))} nodes"
          for nm, v in (("d1", d1), ("d2", d2)) for lim in (0.1, 0.15)]
    at += [f"|{nm}| at 0.8 on {int(np.sum(np.abs(v[:-1]) > 0.8 - 1e-6))} nodes"
           for nm, v in (("gamma1", g1), ("gamma2", g2))]
    lines.append("  active bounds: " + ", ".join(at))
    lines.append(f"  max |u| per input: {', '.join(f'{m:.1f}' for m in np.max(np.abs(r.U), 1))}")
    return lines


def report(pb: Problem, results: list[Result]) -> None:
    """Print the table and the verdict for ``pb``."""
    print(f"\n== {pb.name} (stride {pb.stride}, T = {pb.horizon:g} s, N = {pb.intervals}, "
          f"M = {pb.steps}, rockit MultipleShooting rk)")
    w = max([5, *(len(r.guess) for r in results)])
    print(f"{'guess':{w}s} {'status':27s} {'iter':>5s} {'effort':>14s} {'wall [s]':>9s} "
          f"{'RK4 defect':>10s} {'periodic':>9s} {'bounds':>9s}")
    for r in results:
        print(f"{r.guess:{w}s} {r.status:27s} {r.iterations:5d} {r.objective:14.6f} "
              f"{r.wall:9.1f} {r.defect:10.1e} {r.periodic:9.1e} {r.bounds:9.1e}", flush=True)
    ok = [r for r in results if r.success]
    if not ok:
        print("verdict: no guess converged; nothing to compare")
        return
    best = min(ok, key=lambda r: r.objective)
    optima = sorted({round(r.objective, 3) for r in ok})
    print(f"distinct local optima found (rounded): {', '.join(f'{v:.3f}' for v in optima)}")
    ref = pb.project_optimum
    rel = (ref - best.objective) / abs(best.objective)
    print(f"best rockit optimum: {best.objective:.10g} (guess {best.guess!r}; recomputed "
          f"effort {best.effort:.10g})")
    print(f"project optimum: {ref:.10g}; (project - rockit best) / rockit best = {rel:+.3e}")
    # the project's figure is quoted to 6 significant digits: allow its rounding as well
    slack = max(REL_TOL, 0.5 * 10.0 ** (math.floor(math.log10(abs(ref))) - 5) / abs(ref))
    if rel <= slack:
        print(f"verdict: OK, the project's optimum is no worse than rockit's best "
              f"(within {slack:.1e} relative)")
        return
    print(f"verdict: rockit found a BETTER local optimum, by {rel:.3e} relative; its shape:")
    print("\n".join(shape_summary(best)))
    near = [r for r in ok if abs(r.objective - ref) <= slack * abs(ref)]
    if near:
        print(f"for comparison, rockit's optimum at the project's {ref:g} "
              f"(guess {near[0].guess!r}, effort {near[0].objective:.10g}):")
        print("\n".join(shape_summary(near[0])))
    if pb.name == "periodic_rotary":
        np.savez(ROTARY_FILE, X=best.Z.T, U=best.U.T)
        print(f"saved its node states X {best.Z.T.shape} and inputs U {best.U.T.shape} "
              f"to {ROTARY_FILE}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", choices=sorted(PROBLEMS), action="append",
                        help="the problem to check (repeatable; default both)")
    parser.add_argument("--quick", action="store_true",
                        help="two guesses per problem instead of thirteen")
    parser.add_argument("--guess", metavar="TEXT",
                        help="only the guesses whose name contains TEXT")
    parser.add_argument("--no-expand", action="store_true",
                        help="keep rockit's MX interval map (slower; same NLP)")
    args = parser.parse_args()
    ode = FullModel(Parameters(c_roll=C_ROLL)).ode
    start = time.perf_counter()
    for name in args.problem or ["periodic_forward", "periodic_rotary"]:
        pb = PROBLEMS[name]
        results = []
        for g in guesses(pb, args.quick):
            if args.guess and args.guess not in g.name:
                continue
            r = solve(pb, g, ode, expand=not args.no_expand)
            print(f"[{pb.name}] {r.guess}: {r.status}, {r.iterations} it, "
                  f"effort {r.objective:.10g}, {r.wall:.1f} s", flush=True)
            results.append(r)
        report(pb, results)
    print(f"\ntotal wall time {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
