"""Simulation of the ROLLERBLADER: driven-shape gaits (Section V) and full dynamics."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import ComputationError, InputError
from rollerblader_ocp.core.integrators import collocation_derivative, cvodes, gauss_legendre_step
from rollerblader_ocp.core.layout import Q
from rollerblader_ocp.core.se2 import body_velocity, world_velocity
from rollerblader_ocp.model.lagrangian import ConstrainedLagrangian
from rollerblader_ocp.model.mechanics import model_of
from rollerblader_ocp.model.reduced import ReducedModel
from rollerblader_ocp.motion.gait import Gait
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.robot.description import RobotDescription
from rollerblader_ocp.robot.registry import default_robot


class SimulationError(ComputationError):
    """The integration of a driven-shape gait failed."""


@dataclass(frozen=True)
class GaitProblem:
    """A driven-shape simulation: the shape follows ``gait``, the group and p are integrated.

    Parameters
    ----------
    name : str
        Problem name (used for output directories).
    gait : Gait
        Shape trajectory, eq. (23).
    duration : float
        Final time [s], > 0.
    g0 : tuple of float
        Initial pose ``(x, y, theta)``.
    p0 : float
        Initial generalized momentum (eq. 13); 0 means "starting from rest".
    robot : RobotDescription
        The robot, its parameters applied (by default the default robot's description,
        ``robots/rollerblader.toml``, whose coordinates the four channels drive).
    """

    name: str
    gait: Gait
    duration: float = 1.0
    g0: tuple[float, float, float] = (0.0, 0.0, 0.0)
    p0: float = 0.0
    robot: RobotDescription = field(default_factory=default_robot)

    def __post_init__(self) -> None:
        if not isinstance(self.robot, RobotDescription):
            raise InputError(f"robot must be a RobotDescription, got {type(self.robot).__name__}")
        if not (math.isfinite(self.duration) and self.duration > 0.0):
            raise InputError(f"duration must be finite and > 0, got {self.duration!r}")
        if len(self.g0) != 3 or not all(math.isfinite(v) for v in self.g0):
            raise InputError(f"g0 must be three finite numbers, got {self.g0!r}")
        if not math.isfinite(self.p0):
            raise InputError(f"p0 must be finite, got {self.p0!r}")


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A driven-shape simulation: its problem, its :class:`Trajectory` and the integrated p.

    Attributes
    ----------
    problem : GaitProblem
        What was simulated.
    trajectory : Trajectory
        The motion on the step grid (no inputs: the shape is driven).
    p : (n,) array
        Generalized momentum, as integrated by eq. (16) (the trajectory's
        :meth:`~rollerblader_ocp.motion.trajectory.Trajectory.p` recomputes it from
        ``(q, qdot)`` by eq. (13), an independent check).
    xi : (n, 3) array
        Body velocity by eq. (15); on the singular set it is the limit value, taken
        from the collocation polynomial.
    """

    problem: GaitProblem
    trajectory: Trajectory
    p: np.ndarray
    xi: np.ndarray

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
        """Shape ``(gamma1, d1, gamma2, d2)``, (n, 4)."""
        return self.trajectory.shape

    @property
    def rdot(self) -> np.ndarray:
        """Shape velocity, (n, 4)."""
        return self.trajectory.shape_rate

    def final(self) -> dict[str, float]:
        """Final time, pose and momentum."""
        return {**self.trajectory.final(), "p": float(self.p[-1])}


def simulate_gait(
    problem: GaitProblem, steps_per_second: int = 1000, stages: int = 3
) -> SimulationResult:
    """Integrate eq. (15), (16) and (5) with the shape driven by the gait.

    Parameters
    ----------
    problem : GaitProblem
        What to simulate.
    steps_per_second : int
        Fixed steps per second of simulated time.
    stages : int
        Gauss-Legendre stages (order ``2 * stages``).

    Returns
    -------
    SimulationResult
        Histories on the step grid.

    Raises
    ------
    SimulationError
        If a step's stage equations cannot be solved (residual above 1e-8), which
        happens when the path meets the singular set where xi is unbounded.

    Notes
    -----
    The paper's start ``gamma1 = gamma2 = 0`` lies on the singular set, where eq.
    (15) reads 0/0 although ``xi`` has a finite limit (for the forward gait
    ``xi_x -> -d1ddot(0) / gamma1dot(0)``).  The symmetric and rotary gaits return
    to the singular set at every half period.  The right-hand side is a smooth
    function of time along the trajectory with removable singularities at those
    instants, so it is integrated with an implicit Gauss-Legendre method, whose
    nodes lie strictly inside each step: eq. (15) is never evaluated at the
    singular instant and the method keeps its full order.
    """
    reduced = ReducedModel(model_of(problem.robot))
    t = ca.SX.sym("t")
    z = ca.SX.sym("z", 4)
    r, rdot, _ = problem.gait.evaluate(t)
    rhs = ca.Function("rhs", [t, z], [reduced.driven_ode(z, r, rdot)])
    step = gauss_legendre_step(rhs, 4, stages)

    n = max(1, int(math.ceil(problem.duration * steps_per_second)))
    h = problem.duration / n
    tz = ca.SX.sym("tz", 5)
    z_next, K, residual = step(tz[0], tz[1:], h)
    F = ca.Function("F", [tz], [ca.vertcat(tz[0] + h, z_next), ca.vec(K), residual])
    traj, Ks, res = F.mapaccum("sweep", n)(ca.DM([0.0, *problem.g0, problem.p0]))
    traj, res = np.asarray(traj, dtype=float), np.asarray(res, dtype=float).ravel()
    bad = np.flatnonzero(~(res < 1e-8) | ~np.isfinite(traj).all(axis=0))
    if bad.size:
        k = int(bad[0])
        p_before = float(traj[4, k - 1]) if k > 0 else float(problem.p0)
        raise SimulationError(
            f"integration failed at t = {k * h:.6g} s (stage residual {res[k]:.3g}, "
            f"p = {p_before:.3g} before that step); the shape path meets the singular set "
            "sin(gamma1) = sin(gamma2) = 0 with p != 0 (also round-off in p, which grows at "
            "each crossing of a long drive) or with shape velocities the constraints cannot "
            "follow"
        )
    Ks = np.asarray(Ks, dtype=float).reshape(4, stages, n, order="F")
    zs = np.vstack([np.array([0.0, *problem.g0, problem.p0]), traj.T])

    tgrid = np.linspace(0.0, problem.duration, n + 1)
    rs, rdots, _ = problem.gait.evaluate(tgrid)
    xi = _body_velocity_on_grid(reduced, zs[:, 1:], rs, rdots, Ks, stages)
    g = zs[:, 1:4]
    trajectory = Trajectory(tgrid, np.hstack([g, rs]), np.hstack([world_velocity(g, xi), rdots]),
                            None, reduced.full)
    return SimulationResult(problem, trajectory, zs[:, 4], xi)


def _body_velocity_on_grid(reduced, z, rs, rdots, Ks, stages, tol=1e-6) -> np.ndarray:
    n = len(rs)
    xi = np.asarray(
        reduced.body_velocity.map(n)(rs.T, rdots.T, z[:, 3]), dtype=float
    ).T
    measure = np.asarray(reduced.singularity_measure.map(n)(rs.T), dtype=float).ravel()
    for k in np.flatnonzero(measure < tol):
        # Removable singularity: use the collocation polynomial of an adjacent step.
        step, tau = (k - 1, 1.0) if k > 0 else (0, 0.0)
        gdot = collocation_derivative(Ks[:3, :, step], tau, stages)
        xi[k] = body_velocity(z[k, :3], gdot)
    return xi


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


def gait_state(problem: GaitProblem, t: float, steps_per_second: int = 2000):
    """Full state ``(q, qdot)`` of a driven gait at time ``t`` (from its own start).

    Parameters
    ----------
    problem : GaitProblem
        The gait, with its initial pose and momentum.
    t : float
        Time [s], >= 0.
    steps_per_second : int
        Integration steps per second.

    Returns
    -------
    tuple of numpy.ndarray
        ``q`` and ``qdot`` (7 each).  On the singular set the group velocity is
        the limit value (see :func:`simulate_gait`).
    """
    if not (math.isfinite(t) and t >= 0.0):
        raise InputError(f"gait time must be finite and >= 0, got {t!r}")
    duration = t if t > 0 else 1.0 / steps_per_second
    res = simulate_gait(
        GaitProblem(problem.name, problem.gait, duration, problem.g0, problem.p0, problem.robot),
        steps_per_second=steps_per_second,
    )
    k = -1 if t > 0 else 0
    return res.trajectory.q[k], res.trajectory.qdot[k]
