"""The full and kinematic routes of :func:`~rollerblader_ocp.motion.simulation.simulate`, and
the constraints' singular set along a driven shape path.

* ``full`` (any robot, e.g. the Chaplygin sleigh): the Lagrange-d'Alembert equations with
  multipliers (:meth:`~rollerblader_ocp.model.lagrangian.ConstrainedLagrangian.
  driven_dynamics`), state ``(g, r_u, gdot, rdot_u)``: a coordinate without a channel
  (a passive joint, the trailer's hitch) moves under the dynamics with no input;
* ``kinematic`` (contacts fixing the body's velocity, generic fiber dimension 0): eq. (5)
  with ``xi = -A(r) rdot`` (:class:`~rollerblader_ocp.model.kinematic.KinematicModel`),
  state ``g``; with more than three contacts the slaved shape coordinates are integrated
  too, by the shape-velocity constraints.

Both are integrated by CVODES (:func:`~rollerblader_ocp.core.integrators.cvodes`) to
:data:`TOLERANCE` (``[simulation] tolerance``) and sampled on the output grid, except where
a driven shape path (every joint driven, three contacts) crosses the constraints' singular
set (the kinematic snake's ``b1 + b2 = 0``).  There ``xi = -A(r) rdot`` reads 0/0 with a
finite limit (the crossing is
*removable*, :func:`~rollerblader_ocp.motion.simulation.simulate` checks it), and:

* the kinematic route takes the reduced route's fixed Gauss-Legendre steps
  (:func:`gauss_legendre_sweep`), whose nodes lie strictly inside each step and keep clear
  of every crossing (:func:`sweep_stages`), so the right-hand side is never evaluated on
  the set and the method keeps its order; the body velocity at a sample on the set is the
  collocation polynomial's (:func:`limit_velocities`);
* the full route integrates the multiplier equations by CVODES between the crossings and
  crosses each within one or two output steps by the kinematic route (:func:`_bridged`):
  near the set the multiplier equations' linear system becomes singular, and CVODES,
  whose steps shrink without end there, cannot step across it, although the motion
  itself (fixed by the constraints on both sides) has a limit.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import ComputationError, InputError
from rollerblader_ocp.core.integrators import (
    collocation_derivative,
    cvodes,
    gauss_legendre_step,
    gauss_legendre_tableau,
)
from rollerblader_ocp.core.se2 import body_to_world, body_velocity, world_velocity
from rollerblader_ocp.model.kinematic import KinematicModel
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.model.reduced import fiber_dimensions
from rollerblader_ocp.model.velocities import body_constraints

TOLERANCE = 1e-10
"""CVODES relative and absolute tolerance of the full and kinematic routes."""
SINGULAR_RATIO = 1e-4
"""A shape is on the constraints' singular set when the group block's singular value of its
generic rank falls below this fraction of the largest (the skating gaits shipped keep 0.025)."""
STAGES = 3
"""Stages of the Gauss-Legendre steps (order 6) where a driven path crosses the singular set."""
STAGE_TOL = 1e-8
"""Largest Gauss-Legendre stage residual a step may leave."""
NODE_CLEARANCE = 1e-3
"""A crossing closer than this fraction of a step to a Gauss-Legendre node (the 3-stage
method's middle node lies where a crossing at a simple fraction of the period falls with an
odd number of steps per period) makes :func:`sweep_stages` take another stage count."""
LIMIT_RATIO = 1e-6
"""At a sample whose singular-value ratio is below this, the body velocity is taken from the
collocation polynomial, not from eq. (15)'s 0/0."""


def singular_ratio(model: MechanicalModel, rs: np.ndarray) -> np.ndarray:
    """The singular-set measure at each row of ``rs`` (n, nr): the group block ``W_g(r)``'s
    singular value of its generic rank (3 minus the fiber dimension) over its largest."""
    generic = 3 - min(fiber_dimensions(model))
    Wb = body_constraints(model.W, model.q, len(model.robot.coordinates))
    rs = np.atleast_2d(np.asarray(rs, dtype=float))
    blocks = np.asarray(Wb.map(len(rs))(rs.T), dtype=float)  # (m, n * nq) side by side
    m, width = blocks.shape[0], blocks.shape[1] // len(rs)
    stacked = blocks.reshape(m, len(rs), width).transpose(1, 0, 2)[:, :, :3]
    sv = np.linalg.svd(stacked, compute_uv=False)
    top = sv[:, 0]
    return np.where(top > 0, sv[:, generic - 1] / np.where(top > 0, top, 1.0), 0.0)


def singular_shape(model: MechanicalModel, grid: np.ndarray, rs: np.ndarray):
    """The first ``(t, r, ratio)`` on the constraints' singular set, or None."""
    if 3 - min(fiber_dimensions(model)) == 0:
        return None
    ratio = singular_ratio(model, rs)
    hits = np.flatnonzero(ratio < SINGULAR_RATIO)
    if hits.size == 0:
        return None
    k = int(hits[0])
    return float(grid[k]), rs[k], float(ratio[k])


def singular_crossings(model: MechanicalModel, gait, grid: np.ndarray) -> list:
    """Every ``(t, r, ratio)`` where a driven shape path (every coordinate driven) meets or
    crosses the singular set.

    Notes
    -----
    The measure of :func:`singular_ratio` is evaluated on the grid, and each of its local
    minima below 0.05 is refined by a golden-section search between its neighbours, so a
    path that sweeps through the set between two samples is found as well as one that
    stays on it (then every sample on it is listed).
    """
    if 3 - min(fiber_dimensions(model)) == 0:
        return []
    rs = gait.evaluate(grid)[0]
    ratio = singular_ratio(model, rs)
    out = []
    for k in range(len(grid)):
        if ratio[k] < SINGULAR_RATIO:  # on the set at a sample
            out.append((float(grid[k]), rs[k], float(ratio[k])))
            continue
        left, right = ratio[max(k - 1, 0)], ratio[min(k + 1, len(grid) - 1)]
        if ratio[k] > 0.05 or ratio[k] > left or ratio[k] > right:
            continue
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        for _ in range(60):  # golden section on the measure along the path
            c, d = b - 0.618033988749895 * (b - a), a + 0.618033988749895 * (b - a)
            fc, fd = singular_ratio(model, gait.evaluate(np.array([c, d]))[0])
            a, b = (a, d) if fc < fd else (c, b)
        tm = 0.5 * (a + b)
        rm = gait.evaluate(np.array([tm]))[0][0]
        value = float(singular_ratio(model, rm[None, :])[0])
        if value < SINGULAR_RATIO:
            out.append((float(tm), rm, value))
    return out


def singular_text(model: MechanicalModel, hit) -> str:
    """The shape and time of a singular ``hit``, for a message."""
    t, r, ratio = hit
    shape = ", ".join(f"{c} = {v:.4g}" for c, v in zip(model.robot.coordinates, r, strict=True))
    return (f"at t = {t:.4g} s the shape ({shape}) is on the constraints' singular set (the "
            f"group block of {model.robot.contacts_text()} loses rank: singular values' ratio "
            f"{ratio:.2g} < "
            f"{SINGULAR_RATIO:g}, e.g. rolling directions that line up, or legs whose lines "
            "meet in one point)")


def driven_crossings(model: MechanicalModel, problem, grid: np.ndarray) -> list:
    """The crossings of the singular set that the kinematic and full routes integrate
    through: those of a driven path with every joint driven, for three contacts whose
    generic fiber dimension is 0 (empty otherwise: then :func:`singular_shape` refuses a
    path that comes near the set)."""
    if problem.undriven or model.nk != 3 or min(fiber_dimensions(model)) != 0:
        return []
    return singular_crossings(model, problem.gait, grid)


def sweep_stages(crossings, grid: np.ndarray, preferred: int = STAGES) -> int:
    """The Gauss-Legendre stage count whose nodes keep clear of every crossing.

    Notes
    -----
    ``preferred`` unless a crossing lies within :data:`NODE_CLEARANCE` of a step of one of
    its nodes; then the first of ``preferred + 1``, ``preferred - 1``, ``preferred + 2``
    whose nodes all keep clear (the sets of nodes of 3 and 4 stages are 0.043 of a step
    apart, so one of them keeps clear of any single crossing).
    """
    h = float(grid[1] - grid[0])
    fractions = np.array([((hit[0] - grid[0]) / h) % 1.0 for hit in crossings])

    def clearance(s: int) -> float:
        if fractions.size == 0:
            return 1.0
        c = gauss_legendre_tableau(s)[2]
        return float(np.min(np.abs(fractions[:, None] - c[None, :])))

    options = [preferred, preferred + 1, max(preferred - 1, 1), preferred + 2]
    clear = [s for s in options if clearance(s) > NODE_CLEARANCE]
    return clear[0] if clear else max(options, key=clearance)


def gauss_legendre_sweep(rhs: ca.Function, z0, grid: np.ndarray, stages: int = STAGES):
    """Fixed Gauss-Legendre steps of ``zdot = rhs(t, z)`` over the uniform ``grid``.

    Returns
    -------
    Z : (n + 1, nz) array
        The state at the grid times, ``z0`` first (at ``grid[0]``).
    K : (nz, stages, n) array
        Each step's stage derivatives (its collocation polynomial).
    residual : (n,) array
        Each step's stage residual (a failed Newton solve shows here).
    """
    nz = rhs.size1_in(1)
    step = gauss_legendre_step(rhs, nz, stages)
    n = len(grid) - 1
    h = float(grid[-1] - grid[0]) / n
    tz = ca.SX.sym("tz", nz + 1)
    z_next, K, residual = step(tz[0], tz[1:], h)
    F = ca.Function("F", [tz], [ca.vertcat(tz[0] + h, z_next), ca.vec(K), residual])
    traj, Ks, res = F.mapaccum("sweep", n)(ca.DM([float(grid[0]), *z0]))
    traj = np.asarray(traj, dtype=float)
    Z = np.vstack([np.asarray(z0, dtype=float), traj[1:].T])
    Ks = np.asarray(Ks, dtype=float).reshape(nz, stages, n, order="F")
    return Z, Ks, np.asarray(res, dtype=float).ravel()


def limit_velocities(xi: np.ndarray, g: np.ndarray, K: np.ndarray, on_set: np.ndarray,
                     stages: int) -> np.ndarray:
    """``xi`` (n, 3) with the rows ``on_set`` replaced by the collocation polynomial's body
    velocity at that sample (of the step ending there, or the first step at the start).

    Notes
    -----
    On the singular set eq. (15) reads 0/0; the polynomial's derivative interpolates the
    stage derivatives at the interior nodes, so the limit is taken without evaluating the
    right-hand side there (:func:`~rollerblader_ocp.core.integrators.collocation_derivative`).
    """
    xi = np.array(xi, dtype=float)
    for k in np.flatnonzero(on_set):
        step, tau = (k - 1, 1.0) if k > 0 else (0, 0.0)
        gdot = collocation_derivative(K[:3, :, step], tau, stages)
        xi[k] = body_velocity(g[k, :3], gdot)
    return xi


def integrate(name: str, x: ca.SX, t: ca.SX, rhs: ca.SX, x0, grid: np.ndarray,
              tolerance: float = TOLERANCE) -> np.ndarray:
    """``x`` on ``grid`` by CVODES (relative and absolute ``tolerance``) from ``x0`` at
    ``grid[0] = 0``."""
    F = cvodes(name, {"x": x, "t": t, "ode": rhs}, grid[1:], tolerance, 100000)
    try:
        out = np.asarray(F(x0=ca.DM(x0))["xf"], dtype=float).T
    except RuntimeError as exc:
        raise ComputationError(f"the integration failed ({str(exc).splitlines()[0][:120]})"
                               ) from None
    return np.vstack([np.asarray(x0, dtype=float), out])


def merge(model: MechanicalModel, driven, undriven, undriven_index):
    """Shape columns in link order from the driven (gait) and undriven (integrated) ones."""
    nr = len(model.robot.coordinates)
    out = ca.SX(nr, 1) if isinstance(driven, ca.SX) else np.zeros((driven.shape[0], nr))
    d = 0
    for i in range(nr):
        if i in undriven_index:
            col = undriven[undriven_index.index(i)] if isinstance(out, ca.SX) else \
                undriven[:, undriven_index.index(i)]
        else:
            col = driven[d] if isinstance(out, ca.SX) else driven[:, d]
            d += 1
        if isinstance(out, ca.SX):
            out[i] = col
        else:
            out[:, i] = col
    return out


def kinematic_route(model: MechanicalModel, problem, grid: np.ndarray, crossings=()):
    """``g`` (and the slaved shape) by eq. (5) with ``xi = -A(r) rdot``: no momentum.

    With ``crossings`` (:func:`driven_crossings`) the pose is integrated by
    :func:`kinematic_steps` instead of CVODES.
    """
    kinematic = KinematicModel(model)
    if problem.undriven_names != kinematic.slaved:
        raise InputError(_kinematic_split(model, kinematic))
    if crossings:
        g, gdot = kinematic_steps(kinematic, problem, grid, problem.g0,
                                  sweep_stages(crossings, grid))
        rs, rdots, _ = problem.gait.evaluate(grid)
        return g, gdot, rs, rdots
    index = kinematic.slaved_index
    t = ca.SX.sym("t")
    z = ca.SX.sym("z", 3 + len(index))
    r_f, rdot_f, _ = problem.gait.evaluate(t)
    r = merge(model, r_f, z[3:], index)
    gdot, rdot_s = kinematic.driven_ode(z[:3], r, rdot_f)
    z0 = [*problem.g0, *(u[1] for u in problem.undriven)]
    Z = integrate("kinematic_route", z, t, ca.vertcat(gdot, rdot_s), z0, grid,
                  problem.tolerance)
    rs_f, rdots_f, _ = problem.gait.evaluate(grid)
    rs = merge(model, rs_f, Z[:, 3:], index)
    xi = np.asarray(kinematic.body_velocity.map(len(grid))(rs.T, rdots_f.T), dtype=float).T
    slaved = np.asarray(kinematic.slaved_rates.map(len(grid))(rs.T, rdots_f.T),
                        dtype=float).T.reshape(len(grid), len(index))
    return Z[:, :3], world_velocity(Z[:, :3], xi), rs, merge(model, rdots_f, slaved, index)


def kinematic_steps(kinematic: KinematicModel, problem, grid: np.ndarray, g0,
                    stages: int = STAGES) -> tuple[np.ndarray, np.ndarray]:
    """``(g, gdot)`` on ``grid`` (from ``g0`` at ``grid[0]``) by Gauss-Legendre steps of
    eq. (5) with ``xi = -A(r) rdot``, every joint driven: through removable crossings.

    Raises
    ------
    ComputationError
        A step's stage equations were not solved (naming its time).
    """
    t = ca.SX.sym("t")
    z = ca.SX.sym("z", 3)
    r, rdot, _ = problem.gait.evaluate(t)
    rhs = ca.Function("rhs", [t, z], [kinematic.driven_ode(z, r, rdot)[0]])
    g, K, residual = gauss_legendre_sweep(rhs, g0, grid, stages)
    bad = np.flatnonzero(~(residual < STAGE_TOL) | ~np.isfinite(g[1:]).all(axis=1))
    if bad.size:
        k = int(bad[0])
        raise ComputationError(f"the Gauss-Legendre steps failed at t = {grid[k]:.6g} s "
                               f"(stage residual {residual[k]:.3g})")
    rs, rdots, _ = problem.gait.evaluate(grid)
    xi = np.asarray(kinematic.body_velocity.map(len(grid))(rs.T, rdots.T), dtype=float).T
    on_set = singular_ratio(kinematic.full, rs) < LIMIT_RATIO
    xi = limit_velocities(xi, g, K, on_set | ~np.isfinite(xi).all(axis=1), stages)
    return g, world_velocity(g, xi)


def _kinematic_split(model: MechanicalModel, kinematic: KinematicModel) -> str:
    slaved = ", ".join(kinematic.slaved)
    if not slaved:
        return ("the kinematic route drives every joint: give a [gait.<coordinate>] channel "
                f"for each of {', '.join(model.robot.coordinates)}")
    return (f"on the kinematic route the shape-velocity constraints of robot "
            f"{model.robot.name!r} fix {slaved}: give it an initial value in [initial] and "
            f"no gait channel, and a channel for every other coordinate")


def full_route(model: MechanicalModel, problem, grid: np.ndarray, crossings=()):
    """``(g, gdot, r, rdot)`` by the Lagrange-d'Alembert equations with multipliers.

    With ``crossings`` (:func:`driven_crossings`: every joint driven) the equations are
    integrated between them and each is crossed by :func:`_bridged`.
    """
    coords = model.robot.coordinates
    index = tuple(coords.index(c) for c in problem.undriven_names)
    if model.nk > 3 + len(index):
        raise InputError(f"key 'gait': robot {model.robot.where} has {model.nk} contacts "
                         f"({', '.join(repr(c.name) for c in model.robot.contacts)}): with "
                         f"only {len(index)} coordinate(s) left undriven its constraint forces "
                         "are "
                         "statically indeterminate and the gait over-determined; leave at "
                         f"least {model.nk - 3} coordinate(s) without a gait channel")
    q0, qdot0 = _initial_state(model, problem, index)
    nu = 3 + len(index)
    unknown = [0, 1, 2, *(3 + i for i in index)]
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 2 * nu)
    r_d, rdot_d, rddot_d = problem.gait.evaluate(t)
    q = ca.vertcat(x[0:3], merge(model, r_d, x[3:nu], index))
    qdot = ca.vertcat(x[nu:nu + 3], merge(model, rdot_d, x[nu + 3:], index))
    acc = model.driven_dynamics(tuple(3 + i for i in index))(q, qdot, rddot_d)[0]
    rhs, x0 = ca.vertcat(x[nu:], acc), np.r_[q0[unknown], qdot0[unknown]]
    X = _bridged(model, problem, (x, t, rhs), x0, grid, crossings) if crossings else \
        integrate("full_route", x, t, rhs, x0, grid, problem.tolerance)
    rs_d, rdots_d, _ = problem.gait.evaluate(grid)
    r = merge(model, rs_d, X[:, 3:nu], index)
    rdot = merge(model, rdots_d, X[:, nu + 3:], index)
    return X[:, :3], X[:, nu:nu + 3], r, rdot


def crossing_windows(grid: np.ndarray, times) -> list[tuple[int, int]]:
    """Index pairs ``(a, b)`` of the output samples around each crossing time: ``grid[a]``
    the last at least a quarter step before it, ``grid[b]`` the first a quarter step after;
    overlapping windows merged."""
    h, n = float(grid[1] - grid[0]), len(grid) - 1
    windows: list[tuple[int, int]] = []
    for tc in sorted(times):
        a = int(np.clip(np.floor((tc - 0.25 * h - grid[0]) / h), 0, n))
        b = int(np.clip(np.ceil((tc + 0.25 * h - grid[0]) / h), 0, n))
        a, b = min(a, max(b - 1, 0)), max(b, min(a + 1, n))
        if windows and a <= windows[-1][1]:
            windows[-1] = (windows[-1][0], max(b, windows[-1][1]))
        else:
            windows.append((a, b))
    return windows


def _bridged(model: MechanicalModel, problem, ode, x0, grid: np.ndarray, crossings):
    """The multiplier equations by CVODES between the crossings, each crossed by the
    kinematic route's Gauss-Legendre steps over its :func:`crossing_windows` window.

    Notes
    -----
    On both sides of a crossing the three contacts fix the body velocity, so across the
    window (one or two output steps) the state is the constraints' motion: the pose by
    :func:`kinematic_steps` from the pose CVODES reached, the velocity ``R(theta) xi`` with
    ``xi = -A(r) rdot`` (its limit on the set); CVODES restarts from the window's end.
    """
    x, t, rhs = ode
    kinematic = KinematicModel(model)
    X = np.empty((len(grid), len(x0)))
    X[0] = x0
    start = 0
    for a, b in [*crossing_windows(grid, [hit[0] for hit in crossings]), (len(grid) - 1, None)]:
        if a > start:
            shifted = ca.substitute(rhs, t, t + float(grid[start]))
            X[start:a + 1] = integrate("full_route", x, t, shifted, X[start],
                                       grid[start:a + 1] - grid[start], problem.tolerance)
        if b is None:
            break
        sub = grid[a:b + 1]
        g, gdot = kinematic_steps(kinematic, problem, sub, X[a, :3],
                                  sweep_stages(crossings, sub))
        X[a:b + 1, :3], X[a:b + 1, 3:] = g, gdot
        start = b
    return X


def _initial_state(model: MechanicalModel, problem,
                   index: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``(q0, qdot0)``: given values held, unknown rates of least kinetic energy."""
    r0_d, rdot0_d, _ = problem.gait.evaluate(np.zeros(1))
    r0 = merge(model, r0_d, np.array([[u[1] for u in problem.undriven]]), index)[0]
    rate = [u[2] for u in problem.undriven]
    rdot0 = merge(model, rdot0_d, np.array([[0.0 if v is None else v for v in rate]]),
                  index)[0]
    q0 = np.r_[problem.g0, r0]
    R = np.asarray(body_to_world(problem.g0[2]), dtype=float)
    xi = np.array([0.0 if v is None else v for v in problem.xi0])
    qdot0 = np.r_[R @ xi, rdot0]
    unknown = [k for k, v in enumerate(problem.xi0) if v is None]
    unknown += [3 + i for i, v in zip(index, rate, strict=True) if v is None]
    W = np.asarray(model.constraint_forms(q0), dtype=float).reshape(model.nk, -1)
    if unknown:
        qdot0 = _least_energy(model, q0, qdot0, W, unknown, R)
    residuals = np.abs(W @ qdot0)
    resid = float(np.max(residuals, initial=0.0))
    if resid > 1e-8:
        worst = model.robot.contacts[int(np.argmax(residuals))].name
        raise InputError(f"key 'initial': the initial velocity violates the rolling "
                         f"constraint of contact {worst!r} at the gait's start (residual "
                         f"{resid:.3g}): leave a component of [initial] unset to have it "
                         "solved from the constraints")
    return q0, qdot0


def _least_energy(model: MechanicalModel, q0, qdot0, W, unknown, R) -> np.ndarray:
    """``qdot0`` with the ``unknown`` components (body xi_* for 0-2) of least energy."""
    nq = model.nq
    T = np.eye(nq)  # qdot = T w with w = (xi, rdot): the unknowns are components of w
    T[:3, :3] = R
    w = np.linalg.solve(T, qdot0)
    Mw = T.T @ np.asarray(model.mass_matrix(q0), dtype=float) @ T
    Ww = W @ T
    known = [i for i in range(nq) if i not in unknown]
    K = np.block([[Mw[np.ix_(unknown, unknown)], Ww[:, unknown].T],
                  [Ww[:, unknown], np.zeros((model.nk, model.nk))]])
    rhs = np.r_[-Mw[np.ix_(unknown, known)] @ w[known], -Ww[:, known] @ w[known]]
    sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
    w[unknown] = sol[:len(unknown)]
    return T @ w


__all__ = ["LIMIT_RATIO", "SINGULAR_RATIO", "STAGES", "STAGE_TOL", "TOLERANCE",
           "crossing_windows", "driven_crossings", "full_route", "gauss_legendre_sweep",
           "integrate", "kinematic_route", "kinematic_steps", "limit_velocities", "merge",
           "singular_crossings", "singular_ratio", "singular_shape", "singular_text",
           "sweep_stages"]
