"""Effort of a driven-shape gait: the torques and forces the paper's gaits need."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from rollerblader_ocp.core.errors import ComputationError, InputError
from rollerblader_ocp.core.limits import STEADY_CYCLE_STEPS_PER_SECOND
from rollerblader_ocp.core.quadrature import gauss_panels
from rollerblader_ocp.core.se2 import relative_pose
from rollerblader_ocp.model.mechanics import model_of
from rollerblader_ocp.model.reduced import ReducedModel
from rollerblader_ocp.motion.simulation import SimulationProblem, simulate


def gait_inputs(problem: SimulationProblem, t: np.ndarray, route: str = "full") -> np.ndarray:
    """Inputs ``u(t)`` that make the robot follow the gait's shape path exactly.

    Parameters
    ----------
    problem : SimulationProblem
        The gait (its ``p0`` and parameters are used; the pose is irrelevant by symmetry).
    t : numpy.ndarray
        Times, none on the singular set.
    route : {"full", "reduced"}
        ``"full"``: inverse dynamics of the full model with the shape prescribed
        (:attr:`ConstrainedLagrangian.prescribed_shape_dynamics`).  ``"reduced"``: eq. (17),
        ``u = M~ rddot + rdot^T C~ rdot + N~ + N_roll`` (``N_roll`` the rolling
        resistance, :attr:`ReducedModel.shape_dissipation`).  The two are independent
        routes.

    Returns
    -------
    numpy.ndarray
        Shape (len(t), nr): the generalized force on every joint coordinate (the inputs of
        a robot whose joints are all actuated).

    Notes
    -----
    The body velocity comes from eq. (15) with ``p(t)`` from the driven simulation
    (identically 0 for the paper's gaits).  By SE(2) invariance the inputs do not
    depend on the pose, so the robot is placed at the identity.
    """
    robot = problem.robot
    if problem.route != "reduced" or robot.actuated != robot.coordinates:
        raise InputError(f"gait {problem.name!r}: inverse-dynamics inputs need the reduced "
                         f"route and every joint of robot {robot.name!r} actuated")
    t = np.asarray(t, dtype=float)
    full = model_of(robot)
    red = ReducedModel(full)
    r, rdot, rddot = problem.gait.evaluate(t)
    if problem.gait.symmetry() is not None and problem.p0 == 0.0:
        p = np.zeros_like(t)
    else:
        sim = simulate(replace(problem, duration=float(t.max())))
        p = np.interp(t, sim.t, sim.p)
    n = len(t)
    xi = np.asarray(red.body_velocity.map(n)(r.T, rdot.T, p), dtype=float)
    if route == "reduced":
        nr = r.shape[1]
        Mt = np.asarray(red.shape_inertia.map(n)(r.T)[0], dtype=float).reshape(nr, nr, n,
                                                                               order="F")
        rCr, Nt = (np.asarray(v, dtype=float) for v in red.shape_forces.map(n)(r.T, rdot.T, p))
        u = np.einsum("ijk,kj->ki", Mt, rddot) + rCr.T + Nt.T
        if problem.robot.c_roll != 0.0:  # rolling resistance: + N_roll = -H^T Q_roll
            u = u + np.asarray(red.shape_dissipation.map(n)(r.T, rdot.T, p), dtype=float).T
        return u
    if route != "full":
        raise InputError(f"route must be 'full' or 'reduced', got {route!r}")
    q = np.vstack([np.zeros((3, n)), r.T])
    qdot = np.vstack([xi, rdot.T])
    u = full.prescribed_shape_dynamics.map(n)(q, qdot, rddot.T)[2]
    return np.asarray(u, dtype=float).T


def gait_effort(
    problem: SimulationProblem, weights, duration: float, panels: int = 100, order: int = 8,
    route: str = "full",
) -> float:
    """``int_0^T u^T W u dt`` for the inputs that drive the gait (composite Gauss-Legendre).

    Parameters
    ----------
    problem : SimulationProblem
        The gait.
    weights : array_like
        Diagonal of W (4 numbers).
    duration : float
        T [s].
    panels, order : int
        Quadrature panels and nodes per panel; the nodes are interior, so the
        singular instants of the paper's gaits are never evaluated.
    route : {"full", "reduced"}
        How the inputs are computed (:func:`gait_inputs`).

    Returns
    -------
    float
        The effort.
    """
    t, w = gauss_panels(0.0, duration, panels, order)
    u = gait_inputs(problem, t, route)
    return float(np.sum(w * (u**2 @ np.asarray(weights, dtype=float))))


STEADY_TOL = 1e-10
"""Periodicity demanded of a steady cycle: ``|p(T) - p(0)|`` and ``|xi(T) - xi(0)|``."""
MAX_CYCLE_PERIODS = 60
"""Most periods integrated while looking for a steady cycle."""
STEADY_STEP_BUDGET = 1_000_000
"""Most driven-simulation steps spent on one steady cycle (all its periods together)."""


@dataclass(frozen=True)
class SteadyCycle:
    """The periodic motion a driven gait settles into, one period of it.

    Attributes
    ----------
    gait : str
        Gait name.
    period : float
        T [s].
    periods : int
        Periods integrated to find the cycle (the first is the one from the gait's start).
    p0 : float
        Momentum (eq. 13) at the start of the steady cycle.
    xi0 : tuple of float
        Body velocity (eq. 15) at the start of the steady cycle.
    stride : tuple of float
        ``(dx, dy, dtheta)`` per period, in the body frame of the period's start.
    periodicity : float
        ``max(|p(T) - p(0)|, |xi(T) - xi(0)|)`` over the steady period.
    effort, effort_reduced : float
        ``int_0^T u^T W u dt`` over the steady period, by the full model's inverse
        dynamics and by eq. (17) (two independent routes), with the default quadrature
        (100 panels of 8 Gauss nodes).
    effort_refined : float
        The full-route effort with 4 times as many panels.
    bounded : bool
        The two quadratures agree to 1e-6 (relative).  They do not when the inputs that
        drive the shape exactly are unbounded: with rolling resistance, a gait through
        the singular set needs forces that grow like ``1 / |t - t*|`` near each singular
        instant ``t*``, so its effort diverges (docs/ocp.md).
    """

    gait: str
    period: float
    periods: int
    p0: float
    xi0: tuple[float, float, float]
    stride: tuple[float, float, float]
    periodicity: float
    effort: float
    effort_reduced: float
    effort_refined: float = math.nan

    @property
    def bounded(self) -> bool:
        """Whether the effort converges under quadrature refinement (1e-6 relative)."""
        return abs(self.effort_refined - self.effort) <= 1e-6 * abs(self.effort)

    def as_dict(self) -> dict:
        """Plain dictionary for JSON."""
        return {"gait": self.gait, "period_s": self.period, "periods": self.periods,
                "p0": self.p0, "xi0": list(self.xi0), "stride": list(self.stride),
                "periodicity": self.periodicity, "effort": self.effort,
                "effort_reduced": self.effort_reduced, "effort_refined": self.effort_refined,
                "bounded": self.bounded,
                "route_difference": abs(self.effort - self.effort_reduced)
                / max(abs(self.effort), 1e-300)}


def check_shape_period(problem: SimulationProblem, period: float) -> None:
    """Raise :class:`InputError` unless every channel of the gait repeats after ``period``."""
    for name, ch in zip(problem.gait.names, problem.gait.channels, strict=True):
        ratio = period / ch.period
        if ch.amplitude != 0.0 and abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise InputError(f"gait {problem.name!r}: channel {name} has period {ch.period:g} s, "
                             f"which does not divide the cycle's period {period:g} s")


def _period_map(problem: SimulationProblem, period: float, p0: float, steps: int):
    return simulate(replace(problem, duration=period, g0=(0.0, 0.0, 0.0), p0=p0),
                         steps_per_second=steps)


def steady_period(problem: SimulationProblem, period: float,
                  steps_per_second: int = STEADY_CYCLE_STEPS_PER_SECOND):
    """Drive ``problem``'s shape period after period until the motion is periodic.

    Parameters
    ----------
    problem : SimulationProblem
        The gait, started at its ``p0`` (its parameters include ``c_roll``).
    period : float
        The cycle's period T [s]; every shape channel must repeat after T.
    steps_per_second : int
        Gauss-Legendre steps per second of the driven simulation.

    Returns
    -------
    tuple
        The steady period as a :class:`~rollerblader_ocp.motion.simulation.SimulationResult`
        (from the identity pose; its ``p[0]`` is the steady start momentum), and the number
        of periods integrated to find it.

    Raises
    ------
    InputError
        If the shape path is not T-periodic.
    ComputationError
        If no steady cycle is found to :data:`STEADY_TOL` within :data:`MAX_CYCLE_PERIODS`
        periods, or within :data:`STEADY_STEP_BUDGET` steps in all.

    Notes
    -----
    The shape repeats, so the state at the start of each period is the pose and the
    momentum p alone, and by SE(2) symmetry only p matters: the return map
    ``p -> Phi(p)`` is one driven period (eq. 15-16 with the dissipation term).  Periods are
    repeated from the gait's start; while ``|Phi(p) - p|`` exceeds the tolerance the next
    start is the secant estimate of the fixed point ``Phi(p*) = p*`` (which rolling
    resistance makes attracting, but slowly: the decay rate of a glide is of order
    ``c_roll / m``).  A gait that passes through the singular set, like the paper's, has
    ``p = 0`` there whatever came before, so its first period is already steady.
    """
    check_shape_period(problem, period)
    tol = STEADY_TOL
    sim = _period_map(problem, period, problem.p0, steps_per_second)
    history = [(problem.p0, float(sim.p[-1]))]
    steps = max(1, math.ceil(period * steps_per_second))
    most = max(2, min(MAX_CYCLE_PERIODS, STEADY_STEP_BUDGET // steps))
    while abs(sim.p[-1] - sim.p[0]) > tol or np.max(np.abs(sim.xi[-1] - sim.xi[0])) > tol:
        if len(history) >= most:
            raise ComputationError(f"gait {problem.name!r}: no steady cycle to {tol:g} within "
                                   f"{most} periods of {period:g} s (|p(T) - p(0)| = "
                                   f"{abs(sim.p[-1] - sim.p[0]):.3g})")
        p_next = _next_start(history)
        sim = _period_map(problem, period, p_next, steps_per_second)
        history.append((p_next, float(sim.p[-1])))
    return sim, len(history)


def steady_cycle(problem: SimulationProblem, period: float, weights=(1.0, 1.0, 1.0, 1.0),
                 steps_per_second: int = STEADY_CYCLE_STEPS_PER_SECOND) -> SteadyCycle:
    """The steady period of a driven gait (:func:`steady_period`), its stride and effort.

    Parameters
    ----------
    problem, period, steps_per_second
        As for :func:`steady_period`.
    weights : array_like
        Diagonal of W of the effort.

    Returns
    -------
    SteadyCycle
        The steady period, its stride and its effort by two routes and two resolutions.
    """
    sim, periods = steady_period(problem, period, steps_per_second)
    steady = replace(problem, duration=period, g0=(0.0, 0.0, 0.0), p0=float(sim.p[0]))
    gap = max(abs(sim.p[-1] - sim.p[0]), float(np.max(np.abs(sim.xi[-1] - sim.xi[0]))))
    return SteadyCycle(
        gait=problem.name, period=period, periods=periods, p0=float(sim.p[0]),
        xi0=tuple(float(v) for v in sim.xi[0]),
        stride=relative_pose(sim.g[0], sim.g[-1]), periodicity=float(gap),
        effort=gait_effort(steady, weights, period),
        effort_reduced=gait_effort(steady, weights, period, route="reduced"),
        effort_refined=gait_effort(steady, weights, period, panels=400),
    )


def _next_start(history: list[tuple[float, float]]) -> float:
    """The next period's start momentum: the last end, or the secant fixed point."""
    p_b, f_b = history[-1]
    if len(history) < 2 or history[-2][0] == p_b:
        return f_b  # repeat: start the next period where this one ended
    p_a, f_a = history[-2]
    slope = (f_b - f_a) / (p_b - p_a)
    if not math.isfinite(slope) or abs(slope - 1.0) < 1e-12:
        return f_b
    return p_b + (f_b - p_b) / (1.0 - slope)  # fixed point of the secant line
