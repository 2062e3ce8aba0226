"""Driven-shape simulation of a described robot: its joints follow sinusoids, the body moves.

The shape ``r(t)`` is prescribed channel by channel (eq. 23's form, one :class:`Channel`
per driven joint coordinate) and the body's motion is integrated by CVODES along one of
three routes:

* ``reduced`` (a robot whose constrained fiber has dimension 1, e.g. the snakeboard):
  eq. (15) and (5) for the pose and eq. (16) for the momentum ``p``, state
  ``(x, y, theta, p)``, as the paper simulates its robot; every joint is driven;
* ``full`` (any robot, e.g. the Chaplygin sleigh): the Lagrange-d'Alembert equations with
  multipliers (:meth:`~rollerblader_ocp.model.lagrangian.ConstrainedLagrangian.
  driven_dynamics`), state ``(g, r_u, gdot, rdot_u)``: a coordinate without a channel
  (a passive joint, the trailer's hitch) moves under the dynamics with no input;
* ``kinematic`` (contacts fixing the body's velocity, fiber dimension 0): eq. (5) with
  ``xi = -A(r) rdot`` (:class:`~rollerblader_ocp.model.kinematic.KinematicModel`), state
  ``g``; with more than three contacts the slaved shape coordinates are integrated too,
  by the shape-velocity constraints.

Where several routes exist each checks the others (tests).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import ComputationError, InputError, shown
from rollerblader_ocp.core.integrators import cvodes
from rollerblader_ocp.core.se2 import body_to_world, world_velocity
from rollerblader_ocp.model.kinematic import KinematicModel
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.model.reduced import ReducedModel, fiber_dimensions
from rollerblader_ocp.model.velocities import body_constraints
from rollerblader_ocp.motion.gait import Channel
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.robot.description import RobotDescription

ROUTES = ("reduced", "full", "kinematic")
TOLERANCE = 1e-10
"""CVODES relative and absolute tolerance of :func:`simulate_robot`."""


@dataclass(frozen=True)
class RobotGait:
    """A prescribed shape ``r(t)``: one :class:`Channel` per driven joint coordinate.

    ``names`` are the driven coordinates in link order; the others (if any) are left to the
    route: integrated by the dynamics (``full``) or by the shape-velocity constraints
    (``kinematic``).
    """

    names: tuple[str, ...]
    channels: tuple[Channel, ...]

    def __post_init__(self) -> None:
        if len(self.names) != len(self.channels):
            raise InputError("a gait needs one channel per driven joint coordinate")
        for name, ch in zip(self.names, self.channels, strict=True):
            if not isinstance(ch, Channel):
                raise InputError(f"gait channel {name} must be a Channel, got {shown(ch)}")

    def evaluate(self, t):
        """``(r, rdot, rddot)`` at ``t``: CasADi column vectors, or (n, nr) arrays."""
        parts = [c.expressions(t) for c in self.channels]
        if isinstance(t, ca.SX | ca.MX | ca.DM):
            return tuple(ca.vertcat(*[p[k] for p in parts]) if parts else ca.SX(0, 1)
                         for k in range(3))
        n = np.size(t)
        return tuple(np.stack([np.asarray(p[k], dtype=float) * np.ones(n) for p in parts],
                              axis=-1) if parts else np.zeros((n, 0)) for k in range(3))


@dataclass(frozen=True)
class RobotSimulationProblem:
    """What to simulate for a described robot.

    Parameters
    ----------
    name : str
        Problem name (the output directory).
    robot : RobotDescription
        The robot, parameters applied.
    gait : RobotGait
        The prescribed shape: the driven coordinates.
    duration : float
        Final time [s], > 0.
    g0 : tuple of float
        Initial pose ``(x, y, theta)``.
    route : str
        ``"reduced"`` (initial momentum ``p0``), ``"full"`` (initial body velocity ``xi0``) or
        ``"kinematic"`` (no initial velocity: the shape's motion fixes the body's).
    p0 : float
        Initial momentum (eq. 13), reduced route.
    xi0 : tuple of float or None
        Initial body velocity ``(xi_x, xi_y, xi_theta)``, full route.  A component given as
        ``None`` is solved from the constraints (see :func:`simulate_robot`).
    undriven : tuple of (str, float, float or None)
        The coordinates the gait does not drive, in link order, each with its initial
        value and (full route) initial rate, ``None`` to solve it from the constraints.
    """

    name: str
    robot: RobotDescription
    gait: RobotGait
    duration: float
    g0: tuple[float, float, float] = (0.0, 0.0, 0.0)
    route: str = "reduced"
    p0: float = 0.0
    xi0: tuple[float | None, float | None, float | None] = (0.0, 0.0, 0.0)
    undriven: tuple[tuple[str, float, float | None], ...] = ()

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration) and self.duration > 0.0):
            raise InputError(f"duration must be finite and > 0, got {self.duration!r}")
        if self.route not in ROUTES:
            raise InputError(f"route must be one of {', '.join(ROUTES)}, got {shown(self.route)}")
        names = set(self.gait.names) | {u[0] for u in self.undriven}
        order = [c for c in self.robot.coordinates if c in self.gait.names]
        if (names != set(self.robot.coordinates) or list(self.gait.names) != order
                or len(self.undriven) + len(order) != len(self.robot.coordinates)):
            raise InputError(f"the gait and the undriven coordinates must cover robot "
                             f"{self.robot.name!r}'s coordinates "
                             f"{', '.join(self.robot.coordinates) or '(none)'} once each, "
                             "in link order")
        if self.route == "reduced" and self.undriven:
            raise InputError(f"the reduced route drives every joint; "
                             f"{', '.join(u[0] for u in self.undriven)} has no gait channel "
                             "(the full route lets it move freely)")
        values = (*self.g0, self.p0, *(v for v in self.xi0 if v is not None),
                  *(v for u in self.undriven for v in u[1:] if v is not None))
        if len(self.g0) != 3 or len(self.xi0) != 3 or not all(math.isfinite(v) for v in values):
            raise InputError("g0 and xi0 need three finite numbers each, p0 and the undriven "
                             "coordinates finite numbers")

    @property
    def undriven_names(self) -> tuple[str, ...]:
        """The coordinates without a gait channel."""
        return tuple(u[0] for u in self.undriven)


@dataclass(frozen=True, eq=False)
class RobotSimulation:
    """A simulated motion: its problem, its :class:`Trajectory`, and ``p`` on the reduced route."""

    problem: RobotSimulationProblem
    trajectory: Trajectory
    p: np.ndarray | None

    @property
    def xi(self) -> np.ndarray:
        """Body velocity (eq. 5), (n, 3)."""
        return self.trajectory.xi()

    def final(self) -> dict[str, float]:
        """Final time and pose (and momentum on the reduced route)."""
        out = self.trajectory.final()
        if self.p is not None:
            out["p"] = float(self.p[-1])
        return out


def simulate_robot(problem: RobotSimulationProblem, steps_per_second: int = 200
                   ) -> RobotSimulation:
    """Integrate the body's motion under the prescribed shape (see the module notes).

    Parameters
    ----------
    problem : RobotSimulationProblem
        What to simulate.
    steps_per_second : int
        Output samples per second (CVODES chooses its own steps within).

    Raises
    ------
    InputError
        The reduced route for a robot without a reduced model; undriven coordinates that
        are not the kinematic model's slaved ones; an initial velocity that violates the
        constraints.
    ComputationError
        CVODES failed (the shape path meets the reduced model's singular set, say).

    Notes
    -----
    On the full route the initial velocity's unknown components (``None``) are those of
    least kinetic energy that satisfy the constraints with the given ones:
    ``min 1/2 qdot^T M qdot`` subject to ``W qdot = 0``, the gait's rates and the given
    components held.  For a fiber of dimension 0 this is the only consistent velocity.
    """
    model = MechanicalModel(problem.robot)
    n = max(1, int(math.ceil(problem.duration * steps_per_second)))
    grid = np.linspace(0.0, problem.duration, n + 1)
    p = None
    if problem.route == "reduced":  # the path is known before the integration: check it
        hit = _singular_crossing(model, problem.gait, grid)
        if hit is not None:
            raise InputError(f"the driven shape meets the singular set: "
                             f"{_singular_text(model, hit)}")
    try:
        if problem.route == "reduced":
            g, gdot, p = _reduced_route(model, problem, grid)
            r, rdot, _ = problem.gait.evaluate(grid)
        elif problem.route == "kinematic":
            g, gdot, r, rdot = _kinematic_route(model, problem, grid)
        else:
            g, gdot, r, rdot = _full_route(model, problem, grid)
    except ComputationError as exc:
        raise ComputationError(f"{exc}{_singular_hint(model, problem, grid)}") from None
    if problem.route != "reduced":  # the reduced route's ODE fails there by itself
        hit = _singular_shape(model, grid, r)
        if hit is not None:
            raise ComputationError(f"the motion is not determined: {_singular_text(model, hit)}")
    trajectory = Trajectory(grid, np.hstack([g, r]), np.hstack([gdot, rdot]), None, model)
    return RobotSimulation(problem, trajectory, p)


SINGULAR_RATIO = 1e-4
"""A shape is on the constraints' singular set when the group block's singular value of its
generic rank falls below this fraction of the largest (the skating gaits shipped keep 0.025)."""


def _singular_shape(model: MechanicalModel, grid: np.ndarray, rs: np.ndarray):
    """The first ``(t, r, ratio)`` on the constraints' singular set, or None.

    The group block ``W_g(r)`` has a generic rank over the joint bounds (3 minus the
    fiber dimension); where it drops, the routes' linear systems are singular, and near it
    the body's motion is not determined by the shape.
    """
    if 3 - min(fiber_dimensions(model)) == 0:
        return None
    ratio = _ratio(model, rs)
    hits = np.flatnonzero(ratio < SINGULAR_RATIO)
    if hits.size == 0:
        return None
    k = int(hits[0])
    return float(grid[k]), rs[k], float(ratio[k])


def _ratio(model: MechanicalModel, rs: np.ndarray) -> np.ndarray:
    """The singular-set measure of :func:`_singular_shape` at each row of ``rs`` (n, nr)."""
    generic = 3 - min(fiber_dimensions(model))
    Wb = body_constraints(model.W, model.q, len(model.robot.coordinates))
    rs = np.atleast_2d(np.asarray(rs, dtype=float))
    blocks = np.asarray(Wb.map(len(rs))(rs.T), dtype=float)  # (m, n * nq) side by side
    m, width = blocks.shape[0], blocks.shape[1] // len(rs)
    stacked = blocks.reshape(m, len(rs), width).transpose(1, 0, 2)[:, :, :3]
    sv = np.linalg.svd(stacked, compute_uv=False)
    top = sv[:, 0]
    return np.where(top > 0, sv[:, generic - 1] / np.where(top > 0, top, 1.0), 0.0)


def _singular_crossing(model: MechanicalModel, gait: RobotGait, grid: np.ndarray):
    """Where a driven shape path (every coordinate driven) meets or crosses the singular set:
    ``(t, r, ratio)`` or None.

    Notes
    -----
    The measure of :func:`_singular_shape` is evaluated on the output grid, and each of its
    local minima below 0.05 is refined by a golden-section search between its neighbours,
    so a path that sweeps through the set between two samples (the measure dips to 0 there
    and back) is found as well as one that stays on it.
    """
    if 3 - min(fiber_dimensions(model)) == 0:
        return None
    rs = gait.evaluate(grid)[0]
    ratio = _ratio(model, rs)
    for k in range(len(grid)):
        if ratio[k] < SINGULAR_RATIO:  # on the set at a sample
            return float(grid[k]), rs[k], float(ratio[k])
        left, right = ratio[max(k - 1, 0)], ratio[min(k + 1, len(grid) - 1)]
        if ratio[k] > 0.05 or ratio[k] > left or ratio[k] > right:
            continue
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        for _ in range(60):  # golden section on the measure along the path
            c, d = b - 0.618033988749895 * (b - a), a + 0.618033988749895 * (b - a)
            fc, fd = _ratio(model, gait.evaluate(np.array([c, d]))[0])
            a, b = (a, d) if fc < fd else (c, b)
        tm = 0.5 * (a + b)
        rm = gait.evaluate(np.array([tm]))[0][0]
        value = float(_ratio(model, rm[None, :])[0])
        if value < SINGULAR_RATIO:
            return float(tm), rm, value
    return None


def _singular_text(model: MechanicalModel, hit) -> str:
    t, r, ratio = hit
    shape = ", ".join(f"{c} = {v:.4g}" for c, v in zip(model.robot.coordinates, r, strict=True))
    return (f"at t = {t:.4g} s the shape ({shape}) is on the constraints' singular set (the "
            f"contacts' group block loses rank: singular values' ratio {ratio:.2g} < "
            f"{SINGULAR_RATIO:g}, e.g. rolling directions that line up, or legs whose lines "
            "meet in one point), where the body's motion is not determined; shift the gait's "
            "offsets or phases to avoid it")


def _singular_hint(model: MechanicalModel, problem: RobotSimulationProblem,
                   grid: np.ndarray) -> str:
    """Where the driven shape path meets the singular set (undriven coordinates held at
    their initial values), as a clause to append to an integration failure."""
    index = tuple(model.robot.coordinates.index(c) for c in problem.undriven_names)
    rs_d, _, _ = problem.gait.evaluate(grid)
    held = np.tile([u[1] for u in problem.undriven], (len(grid), 1))
    hit = _singular_shape(model, grid, _merge(model, rs_d, held.reshape(len(grid), len(index)),
                                              index))
    return "" if hit is None else "; " + _singular_text(model, hit)


def _integrate(name: str, x: ca.SX, t: ca.SX, rhs: ca.SX, x0, grid: np.ndarray) -> np.ndarray:
    F = cvodes(name, {"x": x, "t": t, "ode": rhs}, grid[1:], TOLERANCE, 100000)
    try:
        out = np.asarray(F(x0=ca.DM(x0))["xf"], dtype=float).T
    except RuntimeError as exc:
        raise ComputationError(f"the integration failed ({str(exc).splitlines()[0][:120]})"
                               ) from None
    return np.vstack([np.asarray(x0, dtype=float), out])


def _reduced_route(model: MechanicalModel, problem: RobotSimulationProblem, grid: np.ndarray):
    """``(x, y, theta, p)`` by eq. (15), (5) and (16); the world velocity from eq. (15)."""
    reduced = ReducedModel(model)
    t = ca.SX.sym("t")
    z = ca.SX.sym("z", 4)
    r, rdot, _ = problem.gait.evaluate(t)
    Z = _integrate("reduced_route", z, t, reduced.driven_ode(z, r, rdot),
                   [*problem.g0, problem.p0], grid)
    rs, rdots, _ = problem.gait.evaluate(grid)
    xi = np.asarray(reduced.body_velocity.map(len(grid))(rs.T, rdots.T, Z[:, 3]),
                    dtype=float).T
    return Z[:, :3], world_velocity(Z[:, :3], xi), Z[:, 3]


def _merge(model: MechanicalModel, driven, undriven, undriven_index):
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


def _kinematic_route(model: MechanicalModel, problem: RobotSimulationProblem,
                     grid: np.ndarray):
    """``g`` (and the slaved shape) by eq. (5) with ``xi = -A(r) rdot``: no momentum."""
    kinematic = KinematicModel(model)
    if problem.undriven_names != kinematic.slaved:
        raise InputError(_kinematic_split(model, kinematic))
    index = kinematic.slaved_index
    t = ca.SX.sym("t")
    z = ca.SX.sym("z", 3 + len(index))
    r_f, rdot_f, _ = problem.gait.evaluate(t)
    r = _merge(model, r_f, z[3:], index)
    gdot, rdot_s = kinematic.driven_ode(z[:3], r, rdot_f)
    z0 = [*problem.g0, *(u[1] for u in problem.undriven)]
    Z = _integrate("kinematic_route", z, t, ca.vertcat(gdot, rdot_s), z0, grid)
    rs_f, rdots_f, _ = problem.gait.evaluate(grid)
    rs = _merge(model, rs_f, Z[:, 3:], index)
    xi = np.asarray(kinematic.body_velocity.map(len(grid))(rs.T, rdots_f.T), dtype=float).T
    slaved = np.asarray(kinematic.slaved_rates.map(len(grid))(rs.T, rdots_f.T),
                        dtype=float).T.reshape(len(grid), len(index))
    return Z[:, :3], world_velocity(Z[:, :3], xi), rs, _merge(model, rdots_f, slaved, index)


def _kinematic_split(model: MechanicalModel, kinematic: KinematicModel) -> str:
    slaved = ", ".join(kinematic.slaved)
    if not slaved:
        return ("the kinematic route drives every joint: give a [gait.<coordinate>] channel "
                f"for each of {', '.join(model.robot.coordinates)}")
    return (f"on the kinematic route the shape-velocity constraints of robot "
            f"{model.robot.name!r} fix {slaved}: give it an initial value in [initial] and "
            f"no gait channel, and a channel for every other coordinate")


def _full_route(model: MechanicalModel, problem: RobotSimulationProblem, grid: np.ndarray):
    """``(g, gdot, r, rdot)`` by the Lagrange-d'Alembert equations with multipliers."""
    coords = model.robot.coordinates
    index = tuple(coords.index(c) for c in problem.undriven_names)
    if model.nk > 3 + len(index):
        raise InputError(f"robot {model.robot.name!r} has {model.nk} contacts: with only "
                         f"{len(index)} coordinate(s) left undriven its constraint forces are "
                         "statically indeterminate and the gait over-determined; leave at "
                         f"least {model.nk - 3} coordinate(s) without a gait channel")
    q0, qdot0 = _initial_state(model, problem, index)
    nu = 3 + len(index)
    unknown = [0, 1, 2, *(3 + i for i in index)]
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 2 * nu)
    r_d, rdot_d, rddot_d = problem.gait.evaluate(t)
    q = ca.vertcat(x[0:3], _merge(model, r_d, x[3:nu], index))
    qdot = ca.vertcat(x[nu:nu + 3], _merge(model, rdot_d, x[nu + 3:], index))
    acc = model.driven_dynamics(tuple(3 + i for i in index))(q, qdot, rddot_d)[0]
    X = _integrate("full_route", x, t, ca.vertcat(x[nu:], acc),
                   np.r_[q0[unknown], qdot0[unknown]], grid)
    rs_d, rdots_d, _ = problem.gait.evaluate(grid)
    r = _merge(model, rs_d, X[:, 3:nu], index)
    rdot = _merge(model, rdots_d, X[:, nu + 3:], index)
    return X[:, :3], X[:, nu:nu + 3], r, rdot


def _initial_state(model: MechanicalModel, problem: RobotSimulationProblem,
                   index: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``(q0, qdot0)``: given values held, unknown rates of least kinetic energy."""
    r0_d, rdot0_d, _ = problem.gait.evaluate(np.zeros(1))
    r0 = _merge(model, r0_d, np.array([[u[1] for u in problem.undriven]]), index)[0]
    rate = [u[2] for u in problem.undriven]
    rdot0 = _merge(model, rdot0_d, np.array([[0.0 if v is None else v for v in rate]]),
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
    resid = float(np.max(np.abs(W @ qdot0), initial=0.0))
    if resid > 1e-8:
        raise InputError(f"the initial velocity violates the rolling constraints at the "
                         f"gait's start (residual {resid:.3g}): leave a component of "
                         "[initial] unset to have it solved from the constraints")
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


__all__ = ["RobotGait", "RobotSimulation", "RobotSimulationProblem", "simulate_robot"]
