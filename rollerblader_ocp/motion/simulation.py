"""The one simulator: a robot's joints follow a prescribed gait and its body moves.

The shape ``r(t)`` is prescribed channel by channel (eq. 23's form, one
:class:`~rollerblader_ocp.motion.gait.Channel` per driven joint coordinate) and the body's
motion is integrated along one of three routes:

* ``reduced`` (a robot whose constrained fiber has dimension 1: the paper's robot, the
  snakeboard): eq. (15) and (5) for the pose and eq. (16) for the momentum ``p``, state
  ``(x, y, theta, p)``, as the paper simulates its robot; every joint is driven.  Fixed
  implicit Gauss-Legendre steps, whose nodes lie strictly inside each step, carry the
  integration through the *removable* singularities where the path crosses the reduced
  model's singular set with a finite limit of the body velocity (the paper's start
  ``gamma1 = gamma2 = 0``, and every half period of its gaits); a crossing where that limit
  is infinite, or a path that stays on the set, is refused naming the shape and the time;
* ``full`` and ``kinematic``: :mod:`rollerblader_ocp.motion.routes` (CVODES; through a
  removable crossing of the singular set by the same Gauss-Legendre steps).

Every route checks the crossings of a driven path (:func:`_check_crossings`, the one check)
and lists them in :attr:`SimulationResult.crossings`.

Where several routes exist each checks the others (tests).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import ComputationError, InputError, shown
from rollerblader_ocp.core.integrators import cvodes
from rollerblader_ocp.core.layout import Q
from rollerblader_ocp.core.se2 import world_velocity
from rollerblader_ocp.model.kinematic import KinematicModel
from rollerblader_ocp.model.lagrangian import ConstrainedLagrangian
from rollerblader_ocp.model.mechanics import MechanicalModel, model_of
from rollerblader_ocp.model.reduced import ReducedModel
from rollerblader_ocp.motion import routes
from rollerblader_ocp.motion.gait import Gait
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.robot.description import RobotDescription, coordinate_domain
from rollerblader_ocp.robot.registry import default_robot

ROUTES = ("reduced", "full", "kinematic")
STAGE_TOL = routes.STAGE_TOL
"""Largest Gauss-Legendre stage residual a reduced-route step may leave."""


class SimulationError(ComputationError):
    """The integration of a driven-shape gait failed."""


@dataclass(frozen=True)
class SimulationProblem:
    """What to simulate: a robot whose joints follow ``gait``.

    Parameters
    ----------
    name : str
        Problem name (the output directory).
    gait : Gait
        The prescribed shape: the driven coordinates, in link order.
    duration : float
        Final time [s], > 0.
    g0 : tuple of float
        Initial pose ``(x, y, theta)``.
    p0 : float
        Initial momentum (eq. 13), reduced route; 0 means "starting from rest".
    robot : RobotDescription
        The robot, its parameters applied (by default the default robot,
        ``robots/rollerblader.toml``).
    route : str
        ``"reduced"`` (initial momentum ``p0``), ``"full"`` (initial body velocity ``xi0``) or
        ``"kinematic"`` (no initial velocity: the shape's motion fixes the body's).
    xi0 : tuple of float or None
        Initial body velocity ``(xi_x, xi_y, xi_theta)``, full route.  A component given as
        ``None`` is solved from the constraints (least kinetic energy).
    undriven : tuple of (str, float, float or None)
        The coordinates the gait does not drive, in link order, each with its initial
        value and (full route) initial rate, ``None`` to solve it from the constraints.
    steps_per_second : int
        Gauss-Legendre steps per second (reduced route, and the kinematic route through a
        crossing); output samples per second on the CVODES routes (default 1000).
    tolerance : float
        CVODES relative and absolute tolerance of the full and kinematic routes (default
        1e-10, from 1e-14 to 1e-6).

    Raises
    ------
    InputError
        A bad number, route or robot; a gait and undriven coordinates that do not cover
        the robot's coordinates once each in link order; a channel whose envelope
        ``offset +- |amplitude|`` leaves its coordinate's physical domain (a leg extension
        must stay > 0, an angle inside ``(-pi, pi)``).
    """

    name: str
    gait: Gait
    duration: float = 1.0
    g0: tuple[float, float, float] = (0.0, 0.0, 0.0)
    p0: float = 0.0
    robot: RobotDescription = field(default_factory=default_robot)
    route: str = "reduced"
    xi0: tuple[float | None, float | None, float | None] = (0.0, 0.0, 0.0)
    undriven: tuple[tuple[str, float, float | None], ...] = ()
    steps_per_second: int = 1000
    tolerance: float = 1e-10

    def __post_init__(self) -> None:
        sps, tol = self.steps_per_second, self.tolerance
        if isinstance(sps, bool) or not isinstance(sps, int) or sps < 1:
            raise InputError(f"steps_per_second must be an integer >= 1, got {shown(sps)}")
        if isinstance(tol, bool) or not isinstance(tol, int | float) or not 1e-14 <= tol <= 1e-6:
            raise InputError(f"tolerance must be a number in [1e-14, 1e-6], got {shown(tol)}")
        if not (isinstance(self.duration, int | float) and math.isfinite(self.duration)
                and self.duration > 0.0):
            raise InputError(f"duration must be finite and > 0, got {shown(self.duration)}")
        if not isinstance(self.robot, RobotDescription) or not isinstance(self.gait, Gait):
            raise InputError("a simulation needs a RobotDescription and a Gait")
        if self.route not in ROUTES:
            raise InputError(f"route must be one of {', '.join(ROUTES)}, got {shown(self.route)}")
        values = (*self.g0, self.p0, *(v for v in self.xi0 if v is not None),
                  *(v for u in self.undriven for v in u[1:] if v is not None))
        if len(self.g0) != 3 or len(self.xi0) != 3 or not all(math.isfinite(v) for v in values):
            raise InputError("g0 and xi0 need three finite numbers each, p0 and the undriven "
                             "coordinates finite numbers")
        self._check_cover()
        self._check_envelopes()

    def _check_cover(self) -> None:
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

    def _check_envelopes(self) -> None:
        for name, ch in zip(self.gait.names, self.gait.channels, strict=True):
            joint = self.robot.links[self.robot.coordinates.index(name)].joint
            lo, _ = coordinate_domain(joint.kind, joint.bounds[0])
            reach = abs(ch.amplitude)
            if joint.kind == "revolute" and not abs(ch.offset) + reach < math.pi:
                raise InputError(f"gait channel {name}: |offset| + |amplitude| must be < pi, "
                                 f"got {abs(ch.offset):g} + {reach:g}")
            if joint.kind == "prismatic" and lo == 0.0 and not ch.offset - reach > 0.0:
                raise InputError(f"gait channel {name}: offset - |amplitude| must be > 0 (a "
                                 f"leg extension), got {ch.offset:g} - {reach:g}")

    @property
    def undriven_names(self) -> tuple[str, ...]:
        """The coordinates without a gait channel."""
        return tuple(u[0] for u in self.undriven)


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A simulated motion: its problem, its :class:`Trajectory`, the body velocity and, on
    the reduced route, the integrated momentum.

    Attributes
    ----------
    problem : SimulationProblem
        What was simulated.
    trajectory : Trajectory
        The motion on the step grid (no inputs: the shape is driven).
    xi : (n, 3) array
        Body velocity (eq. 5; on the reduced route eq. 15, and on the singular set the limit
        value, from the collocation polynomial).
    p : (n,) array or None
        Generalized momentum, as integrated by eq. (16) on the reduced route (the
        trajectory's :meth:`~rollerblader_ocp.motion.trajectory.Trajectory.p` recomputes it
        from ``(q, qdot)`` by eq. (13), an independent check); None on the other routes.
    crossings : tuple of (float, tuple of float)
        Where the driven shape path crossed the constraints' singular set, integrated
        through as a removable singularity: ``(t, r)`` each, in time order.
    """

    problem: SimulationProblem
    trajectory: Trajectory
    xi: np.ndarray
    p: np.ndarray | None = None
    crossings: tuple[tuple[float, tuple[float, ...]], ...] = ()

    @property
    def t(self) -> np.ndarray:
        """Time grid [s], (n,)."""
        return self.trajectory.t

    @property
    def g(self) -> np.ndarray:
        """Pose ``(x, y, theta)``, (n, 3)."""
        return self.trajectory.pose

    @property
    def r(self) -> np.ndarray:
        """Shape, (n, nr)."""
        return self.trajectory.shape

    @property
    def rdot(self) -> np.ndarray:
        """Shape velocity, (n, nr)."""
        return self.trajectory.shape_rate

    def final(self) -> dict[str, float]:
        """Final time and pose (and momentum on the reduced route)."""
        out = self.trajectory.final()
        if self.p is not None:
            out["p"] = float(self.p[-1])
        return out


def simulate(problem: SimulationProblem, steps_per_second: int | None = None
             ) -> SimulationResult:
    """Integrate the body's motion under the prescribed shape (see the module notes).

    Parameters
    ----------
    problem : SimulationProblem
        What to simulate.
    steps_per_second : int, optional
        Gauss-Legendre steps per second on the reduced route; output samples per second on
        the others (CVODES chooses its own steps within); default
        ``problem.steps_per_second``.

    Raises
    ------
    InputError
        The reduced route for a robot without a reduced model; undriven coordinates that
        are not the kinematic model's slaved ones; an initial velocity that violates the
        constraints; a driven path that stays on the singular set or crosses it where the
        body velocity has no finite limit.
    ComputationError
        The integration failed (:class:`SimulationError` on the reduced route); on the
        kinematic and full routes, a path with undriven coordinates that comes near the
        singular set (its crossings are integrated through only with every joint driven).
    """
    model = model_of(problem.robot)
    steps_per_second = steps_per_second or problem.steps_per_second
    n = max(1, int(math.ceil(problem.duration * steps_per_second)))
    grid = np.linspace(0.0, problem.duration, n + 1)
    if problem.route == "reduced":
        return _reduced_route(model, problem, grid)
    crossings = routes.driven_crossings(model, problem, grid)
    if crossings:
        kinematic = KinematicModel(model)
        _check_crossings(model, problem, crossings, grid, lambda ts, rs, rdots: np.asarray(
            kinematic.body_velocity.map(len(ts))(rs.T, rdots.T), dtype=float))
    try:
        if problem.route == "kinematic":
            g, gdot, r, rdot = routes.kinematic_route(model, problem, grid, crossings)
        else:
            g, gdot, r, rdot = routes.full_route(model, problem, grid, crossings)
    except ComputationError as exc:
        raise ComputationError(f"{exc}{_singular_hint(model, problem, grid)}") from None
    hit = None if crossings else routes.singular_shape(model, grid, r)
    if hit is not None:
        raise ComputationError(f"the motion is not determined: "
                               f"{routes.singular_text(model, hit)}; {_held_fix(problem)}")
    trajectory = Trajectory(grid, np.hstack([g, r]), np.hstack([gdot, rdot]), None, model)
    return SimulationResult(problem, trajectory, trajectory.xi(), None, _listed(crossings))


def _listed(crossings) -> tuple[tuple[float, tuple[float, ...]], ...]:
    """``(t, r)`` of each crossing, in time order (the samples of one on the set once)."""
    out: list[tuple[float, tuple[float, ...]]] = []
    for t, r, _ in sorted(crossings, key=lambda hit: hit[0]):
        if not out or t - out[-1][0] > 1e-9 * max(1.0, abs(t)):
            out.append((float(t), tuple(float(v) for v in r)))
    return tuple(out)


def _held_fix(problem: SimulationProblem) -> str:
    """The fix of a kinematic- or full-route path near the singular set."""
    if problem.undriven:
        return (f"with {', '.join(problem.undriven_names)} undriven only a path that keeps "
                "away from the set is integrated (with every joint driven a crossing is "
                "integrated through): shift the gait's offsets or phases to avoid it")
    return "shift the gait's offsets or phases to avoid it"


def _singular_hint(model: MechanicalModel, problem: SimulationProblem,
                   grid: np.ndarray) -> str:
    """Where the driven shape path meets the singular set (undriven coordinates held at
    their initial values), as a clause to append to an integration failure."""
    index = tuple(model.robot.coordinates.index(c) for c in problem.undriven_names)
    rs_d, _, _ = problem.gait.evaluate(grid)
    held = np.tile([u[1] for u in problem.undriven], (len(grid), 1))
    hit = routes.singular_shape(model, grid, routes.merge(
        model, rs_d, held.reshape(len(grid), len(index)), index))
    return "" if hit is None else "; " + routes.singular_text(model, hit)


def _reduced_route(model: MechanicalModel, problem: SimulationProblem, grid: np.ndarray,
                   stages: int = routes.STAGES) -> SimulationResult:
    """Eq. (15), (16) and (5) by Gauss-Legendre steps of order ``2 stages``.

    Notes
    -----
    On the singular set eq. (15) reads 0/0 where ``xi`` has a finite limit (for the paper's
    forward gait ``xi_x -> -d1ddot(0) / gamma1dot(0)``): the right-hand side is then a
    smooth function of time with a removable singularity at that instant.  The method's
    nodes lie strictly inside each step (and clear of every crossing,
    :func:`~rollerblader_ocp.motion.routes.sweep_stages`), so eq. (15) is never evaluated at
    the singular instant and the method keeps its full order; :func:`_check_crossings`
    refuses the crossings that are not removable.
    """
    reduced = ReducedModel(model)
    t = ca.SX.sym("t")
    z = ca.SX.sym("z", 4)
    r, rdot, _ = problem.gait.evaluate(t)
    rhs = ca.Function("rhs", [t, z], [reduced.driven_ode(z, r, rdot)])
    crossings = routes.singular_crossings(model, problem.gait, grid)
    stages = routes.sweep_stages(crossings, grid, stages)
    zs, Ks, res = routes.gauss_legendre_sweep(rhs, [*problem.g0, problem.p0], grid, stages)
    h = problem.duration / (len(grid) - 1)
    bad = np.flatnonzero(~(res < STAGE_TOL) | ~np.isfinite(zs[1:]).all(axis=1))
    if bad.size:
        k = int(bad[0])
        p_before = float(zs[k, 3])
        near = [c for c in crossings if abs(c[0] - k * h) <= 2 * h]
        where = f"; {routes.singular_text(model, near[0])}" if near else (
            "; the shape path meets the singular set with p != 0 (also round-off in p, which "
            "grows at each crossing of a long drive) or has shape velocities the constraints "
            "cannot follow")
        raise SimulationError(f"integration failed at t = {k * h:.6g} s (stage residual "
                              f"{res[k]:.3g}, p = {p_before:.3g} before that step){where}")
    rs, rdots, _ = problem.gait.evaluate(grid)
    p = zs[:, 3]
    _check_crossings(model, problem, crossings, grid, lambda ts, rs_, rdots_: np.asarray(
        reduced.body_velocity.map(len(ts))(rs_.T, rdots_.T, np.interp(ts, grid, p)[None, :]),
        dtype=float), p)
    xi = np.asarray(reduced.body_velocity.map(len(grid))(rs.T, rdots.T, p), dtype=float).T
    on_set = np.asarray(reduced.singularity_measure.map(len(grid))(rs.T), dtype=float).ravel()
    xi = routes.limit_velocities(xi, zs[:, :3], Ks, on_set < 1e-6, stages)
    g = zs[:, :3]
    trajectory = Trajectory(grid, np.hstack([g, rs]), np.hstack([world_velocity(g, xi), rdots]),
                            None, model)
    return SimulationResult(problem, trajectory, xi, p, _listed(crossings))


POLE_GROWTH = 5.0
"""A crossing is not removable when ``|xi|`` grows by more than this factor from ``h / 10`` to
``h / 100`` of the singular instant (a simple pole grows 10-fold, a finite limit not at all)."""


def _check_crossings(model, problem, crossings, grid, velocity, p=None) -> None:
    """Refuse a path that stays on the singular set, or crosses it where ``xi`` has no
    finite limit, naming the shape, the time, why and the fix.

    Parameters
    ----------
    velocity : callable
        ``(ts, rs, rdots) -> xi`` (3, len(ts)): the route's body velocity off the set
        (eq. 15 with the momentum on the reduced route, ``-A(r) rdot`` on the others).
    p : (n,) array, optional
        The momentum on the grid (reduced route), for the message.
    """
    h = float(grid[1] - grid[0])
    for hit in crossings:
        t0 = hit[0]
        state = "" if p is None else f" (p = {float(np.interp(t0, grid, p)):.3g})"
        for side in (-1.0, 1.0):
            ts = t0 + side * h * np.array([1e-1, 1e-2])
            if ts.min() < grid[0] or ts.max() > grid[-1]:
                continue
            rs, rdots, _ = problem.gait.evaluate(ts)
            ratio = routes.singular_ratio(model, rs)
            if not ratio[0] > 3.0 * ratio[1]:  # a transversal crossing: 10-fold
                raise InputError(f"key 'gait': the driven shape stays on the singular set: "
                                 f"{routes.singular_text(model, hit)}, where the body's "
                                 "motion is not determined; shift the gait's offsets or "
                                 "phases so that the path leaves it (a path that crosses "
                                 "it is integrated through)")
            xi = velocity(ts, rs, rdots)
            near, nearer = np.linalg.norm(xi[:, 0]), np.linalg.norm(xi[:, 1])
            if not nearer <= POLE_GROWTH * near + 1e-9:
                raise InputError(f"key 'gait': the driven shape crosses the singular set "
                                 f"where the body velocity has no finite limit{state}: "
                                 f"{routes.singular_text(model, hit)}; |xi| grows "
                                 f"{nearer / near:.3g}-fold from {h / 10:.3g} s to "
                                 f"{h / 100:.3g} s of it (a pole: the shape velocity there "
                                 "is not one the contacts can follow); shift the gait's "
                                 "offsets or phases to avoid the set or to cross it with "
                                 "compatible rates")


def consistent_group_velocity(full: ConstrainedLagrangian, q: np.ndarray, rdot: np.ndarray,
                              p: float):
    """Group velocity ``gdot`` compatible with the constraints and momentum ``p`` at ``q``.

    Notes
    -----
    Solves ``W_g gdot = -W_r rdot`` (eq. 6-7) together with eq. (13) in world
    coordinates, using only full-model quantities.  Singular on the singular set.
    """
    reduced = ReducedModel(full)
    W = np.asarray(full.constraint_forms(q), dtype=float)
    qdot_r = np.zeros(7)
    qdot_r[Q.index("shape")] = rdot
    xi_Q = np.asarray(reduced.constrained_fiber(q), dtype=float).ravel()
    Mq = np.asarray(full.mass_matrix(q), dtype=float)
    g = Q.index("pose")
    lhs = np.vstack([W[:, g], (xi_Q @ Mq)[g]])
    rhs = np.concatenate([-W @ qdot_r, [p - xi_Q @ Mq @ qdot_r]])
    return np.linalg.solve(lhs, rhs)


def simulate_full_prescribed_shape(
    full: ConstrainedLagrangian, gait: Gait, g0, gdot0, duration: float, tol: float = 1e-12
) -> np.ndarray:
    """Integrate the full constrained dynamics with the shape driven by ``gait``.

    Parameters
    ----------
    full : ConstrainedLagrangian
        Model.
    gait : Gait
        Rheonomic shape drive ``r(t)``.
    g0, gdot0 : array_like
        Initial pose and world-frame group velocity.
    duration : float
        Final time [s].
    tol : float
        CVODES relative and absolute tolerance.

    Returns
    -------
    numpy.ndarray
        Final ``(g, gdot)``.

    Notes
    -----
    Uses :attr:`ConstrainedLagrangian.prescribed_shape_dynamics` (Lagrange-d'Alembert with
    multipliers), an independent route from the reduced equations.
    """
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 6)
    r, rdot, rddot = gait.evaluate(t)
    q = ca.vertcat(x[0:3], r)
    qdot = ca.vertcat(x[3:6], rdot)
    gdd = full.prescribed_shape_dynamics(q, qdot, rddot)[0]
    dae = {"x": x, "t": t, "ode": ca.vertcat(x[3:6], gdd)}
    F = cvodes("full_shape", dae, duration, tol, 200000)
    return np.asarray(F(x0=ca.DM([*g0, *gdot0]))["xf"], dtype=float).ravel()


DIVERGED = 1e8
"""A state entry beyond this magnitude ends :func:`simulate_ode` (the rest is NaN)."""


def simulate_ode(ode: ca.Function, z0, u, duration: float, tol: float = 1e-12,
                 max_steps: int = 200000) -> np.ndarray:
    """Integrate ``zdot = ode(z, u)`` with ``u`` piecewise constant, using CVODES.

    Parameters
    ----------
    ode : casadi.Function
        ``(z, u) -> zdot``.
    z0 : array_like
        Initial state.
    u : (N, nu) array
        Controls, applied on ``N`` equal intervals of ``[0, duration]``.
    duration : float
        Final time [s].
    tol : float
        CVODES tolerances.
    max_steps : int
        CVODES's ``max_num_steps`` per interval.

    Returns
    -------
    numpy.ndarray
        States at the N + 1 interval boundaries, shape (N + 1, nz).  Once a state is not
        finite or exceeds :data:`DIVERGED` in magnitude, the remaining rows are NaN.
    """
    u = np.atleast_2d(np.asarray(u, dtype=float))
    n = u.shape[0]
    z = ca.SX.sym("z", ode.size1_in(0))
    uu = ca.SX.sym("u", ode.size1_in(1))
    dae = {"x": z, "p": uu, "ode": ode(z, uu)}
    F = cvodes("piecewise", dae, duration / n, tol, max_steps)
    out = [np.asarray(z0, dtype=float).ravel()]
    for k in range(n):
        out.append(np.asarray(F(x0=out[-1], p=u[k])["xf"], dtype=float).ravel())
        if not (np.all(np.isfinite(out[-1])) and np.max(np.abs(out[-1])) <= DIVERGED):
            # a motion that blew up: the remaining intervals would only cost time
            out += [np.full_like(out[-1], np.nan)] * (n - k - 1)
            break
    return np.vstack(out)


def gait_state(problem: SimulationProblem, t: float, steps_per_second: int = 2000):
    """Full state ``(q, qdot)`` of a driven gait at time ``t`` (from its own start).

    Parameters
    ----------
    problem : SimulationProblem
        The gait, with its initial pose and momentum.
    t : float
        Time [s], >= 0.
    steps_per_second : int
        Integration steps per second.

    Returns
    -------
    tuple of numpy.ndarray
        ``q`` and ``qdot``.  On the singular set the group velocity is the limit value
        (see :func:`simulate`).
    """
    if not (math.isfinite(t) and t >= 0.0):
        raise InputError(f"gait time must be finite and >= 0, got {t!r}")
    duration = t if t > 0 else 1.0 / steps_per_second
    res = simulate(replace(problem, duration=duration), steps_per_second=steps_per_second)
    k = -1 if t > 0 else 0
    return res.trajectory.q[k], res.trajectory.qdot[k]


__all__ = ["ROUTES", "SimulationError", "SimulationProblem", "SimulationResult",
           "consistent_group_velocity", "gait_state", "simulate", "simulate_full_prescribed_shape",
           "simulate_ode"]
