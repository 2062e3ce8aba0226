"""Problem specifications for optimal control (frozen dataclasses, validated on creation)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.core.layout import Q, U
from rollerblader_ocp.core.limits import MAX_MAGNITUDE
from rollerblader_ocp.motion.simulation import SimulationProblem
from rollerblader_ocp.ocp.constraint import KeepOut
from rollerblader_ocp.ocp.ipopt_options import check_ipopt_options
from rollerblader_ocp.ocp.method import MethodSpec
from rollerblader_ocp.ocp.objective import Effort, Term, Time
from rollerblader_ocp.ocp.tolerance import Tolerances
from rollerblader_ocp.robot.description import RobotDescription
from rollerblader_ocp.robot.registry import default_robot

MODELS = ("full", "reduced")
SHAPE_NAMES = Q.names[3:]


def _finite(name: str, values) -> tuple[float, ...]:
    """``values`` as floats, each finite and of magnitude at most :data:`MAX_MAGNITUDE`."""
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numbers, got {shown(values)}") from None
    if not all(math.isfinite(v) and abs(v) <= MAX_MAGNITUDE for v in out):
        raise InputError(f"{name} must be finite numbers of magnitude <= {MAX_MAGNITUDE:g}, "
                         f"got {shown(out)}")
    return out


def physical_shape_errors(shape) -> list[str]:
    """Why a shape ``(gamma1, d1, gamma2, d2)`` is not physical: d <= 0 or |gamma| >= pi.

    Returns
    -------
    list of str
        One entry per offending channel; empty when the shape is physical.
    """
    out = []
    for name, value in zip(SHAPE_NAMES, shape, strict=True):
        if name.startswith("d") and not value > 0.0:
            out.append(f"{name} = {value:g} must be > 0 (a leg extension)")
        if name.startswith("gamma") and not abs(value) < math.pi:
            out.append(f"{name} = {value:g} must lie in (-pi, pi)")
    return out


@dataclass(frozen=True)
class RobotState:
    """A full state ``(q, qdot)`` of a described robot; ``qdot`` must satisfy its constraints.

    Parameters
    ----------
    q : tuple of float
        The pose ``(x, y, theta)`` then the joint coordinates, in the description's order.
    qdot : tuple of float
        Velocities in the same order; empty means all zero (at rest).
    origin : str
        How the state was specified, for reports.
    """

    q: tuple[float, ...]
    qdot: tuple[float, ...] = ()
    origin: str = "rest"

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", _finite("q", self.q))
        object.__setattr__(self, "qdot", _finite("qdot", self.qdot or (0.0,) * len(self.q)))
        if len(self.q) < 3 or len(self.qdot) != len(self.q):
            raise InputError(f"a boundary state needs a pose and as many velocities as "
                             f"coordinates, got {len(self.q)} and {len(self.qdot)}")

    @property
    def at_rest(self) -> bool:
        """Whether every velocity is zero."""
        return all(v == 0.0 for v in self.qdot)


@dataclass(frozen=True)
class BoundaryState(RobotState):
    """A full state ``(q, qdot)`` of the paper's robot (7 + 7 numbers); ``qdot`` must satisfy
    the skate constraints.

    Parameters
    ----------
    q : tuple of float
        ``(x, y, theta, gamma1, d1, gamma2, d2)``.
    qdot : tuple of float
        Velocities in the same order; all zero for a state at rest.
    origin : str
        How the state was specified, for reports (e.g. ``"rest"`` or ``"gait paper_forward t=0"``).
    """

    q: tuple[float, ...]
    qdot: tuple[float, ...] = (0.0,) * 7
    origin: str = "rest"

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", _finite("q", self.q))
        object.__setattr__(self, "qdot", _finite("qdot", self.qdot))
        if len(self.q) != 7 or len(self.qdot) != 7:
            raise InputError("a boundary state needs 7 coordinates and 7 velocities")
        bad = physical_shape_errors(self.q[3:])
        if bad:
            raise InputError(f"boundary state ({shown(self.origin)}): {'; '.join(bad)}")


@dataclass(frozen=True)
class GaitBoundary:
    """A boundary state taken from a driven gait at a given time, not yet integrated.

    Parameters
    ----------
    gait : SimulationProblem
        The gait, with its initial pose and momentum.
    time : float
        Time on the gait [s], finite and >= 0.
    origin : str
        How the state was specified, for reports (e.g. ``"gait paper_forward at t = 0 s"``).

    Notes
    -----
    Reading a problem file runs no numerics; :func:`rollerblader_ocp.ocp.boundary.
    resolve_boundaries` integrates the gait and replaces this by a :class:`BoundaryState`.
    """

    gait: SimulationProblem
    time: float
    origin: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.gait, SimulationProblem):
            raise InputError(f"a gait boundary needs a SimulationProblem, got {shown(self.gait)}")
        t = self.time
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) \
                or not 0.0 <= t <= MAX_MAGNITUDE:
            raise InputError(f"gait time must be a finite number in [0, {MAX_MAGNITUDE:g}], "
                             f"got {shown(t)}")
        object.__setattr__(self, "time", float(t))
        if not self.origin:
            object.__setattr__(self, "origin", f"gait {self.gait.name} at t = {t:g} s")


@dataclass(frozen=True)
class PeriodicStart:
    """``[start] kind = "periodic"``: the start pose is fixed, the rest of the state is free.

    Parameters
    ----------
    pose : tuple of float
        ``(x, y, theta)`` of the start.

    Notes
    -----
    The shape, the shape rates and the body velocity of the start are decision variables
    (within the bounds); :class:`PeriodicEnd` ties the end state to them.
    """

    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    origin: str = "periodic"

    def __post_init__(self) -> None:
        pose = _finite("start pose", self.pose)
        if len(pose) != 3:
            raise InputError(f"a periodic start needs a pose (x, y, theta), got {shown(pose)}")
        object.__setattr__(self, "pose", pose)


@dataclass(frozen=True)
class PeriodicEnd:
    """The end of a periodic problem: the start state carried by a net displacement.

    Parameters
    ----------
    displacement : tuple of float
        ``(dx, dy, dtheta)`` in the body frame of the start.

    Notes
    -----
    The end has the start's shape, shape rates and body velocity ``xi`` (eq. 5), and the
    pose ``g(T) = g(0) * (dx, dy, dtheta)``: the motion can be repeated period after period.
    """

    displacement: tuple[float, float, float] = (0.0, 0.0, 0.0)
    origin: str = ""

    def __post_init__(self) -> None:
        dg = _finite("displacement", self.displacement)
        if len(dg) != 3:
            raise InputError(f"a periodic end needs (dx, dy, dtheta), got {shown(dg)}")
        object.__setattr__(self, "displacement", dg)
        if not self.origin:
            object.__setattr__(self, "origin", f"the start carried by ({dg[0]:g}, {dg[1]:g}, "
                               f"{dg[2]:g}) in its body frame")


Boundary = BoundaryState | GaitBoundary
"""A fixed boundary state, or one to be taken from a gait."""

FRICTIONLESS_PERIODIC = (
    "a periodic problem needs rolling resistance: with c_roll = 0 the frictionless robot "
    "coasts through any displacement at zero effort, so the minimum is not a gait; set "
    "[parameters] c_roll > 0 (N s/m, e.g. c_roll = 10)")


def bound_error(name: str, box, physical: bool = True) -> str | None:
    """Why ``box = (lo, hi)`` is not a valid bound on channel ``name`` (None when it is).

    Notes
    -----
    ``lo <= hi``, no NaN, finite ends of magnitude <= :data:`MAX_MAGNITUDE` (inputs may be
    unbounded); a leg extension ``d`` needs ``lo > 0``, an angle ``gamma`` bounds inside
    ``(-pi, pi)``.
    """
    try:
        lo, hi = (float(v) for v in box)
    except (TypeError, ValueError):
        return f"need a pair (lo, hi) of numbers, got {shown(box)}"
    if math.isnan(lo) or math.isnan(hi) or lo > hi:
        return f"need lo <= hi, got [{lo:g}, {hi:g}]"
    if any(math.isfinite(v) and abs(v) > MAX_MAGNITUDE for v in (lo, hi)):
        return f"finite ends must have magnitude <= {MAX_MAGNITUDE:g}, got [{lo:g}, {hi:g}]"
    if physical and name.startswith("d") and not lo > 0.0:
        return f"a leg extension needs lo > 0, got [{lo:g}, {hi:g}]"
    if physical and name.startswith("gamma") and not (-math.pi < lo and hi < math.pi):
        return f"an angle needs bounds inside (-pi, pi), got [{lo:g}, {hi:g}]"
    return None


@dataclass(frozen=True)
class Bounds:
    """Box bounds ``(lo, hi)`` on the shape and on the inputs, keyed by name.

    The names default to the paper's robot, whose leg extensions need ``lo > 0`` and leg
    angles bounds inside ``(-pi, pi)`` (``physical``); a described robot names its own
    coordinates and inputs, with no such rule.
    """

    shape: tuple[tuple[float, float], ...] = ((-0.8, 0.8), (0.1, 0.15), (-0.8, 0.8), (0.1, 0.15))
    inputs: tuple[tuple[float, float], ...] = ((-math.inf, math.inf),) * 4
    shape_names: tuple[str, ...] = SHAPE_NAMES
    input_names: tuple[str, ...] = U.names
    physical: bool = True

    def __post_init__(self) -> None:
        for names, boxes in ((self.shape_names, self.shape), (self.input_names, self.inputs)):
            if len(boxes) != len(names):
                raise InputError("bounds need one (lo, hi) pair per channel")
            for name, box in zip(names, boxes, strict=True):
                problem = bound_error(name, box, self.physical)
                if problem:
                    raise InputError(f"bounds on {name}: {problem}")

    def violations(self, state: RobotState) -> list[str]:
        """Shape channels of ``state`` outside the bounds, as readable strings."""
        return [f"{name} = {value:g} outside [{lo:g}, {hi:g}]"
                for name, value, (lo, hi) in self._outside(state)]

    def violation_message(self, state: RobotState, which: str) -> str | None:
        """The refusal of a ``which`` (``start`` or ``end``) state outside the bounds, naming
        the problem-file key of its first offending coordinate; None when it is inside."""
        bad = self._outside(state)
        if not bad:
            return None
        return (f"key '{which}.{bad[0][0]}': the {which} state violates the shape bounds "
                f"([bounds], else the joint's): {'; '.join(self.violations(state))}")

    def _outside(self, state: RobotState) -> list[tuple[str, float, tuple[float, float]]]:
        return [(name, value, (lo, hi)) for name, value, (lo, hi)
                in zip(self.shape_names, state.q[3:], self.shape, strict=True)
                if not lo - 1e-12 <= value <= hi + 1e-12]


def is_guess(spec: object) -> bool:
    """Whether ``spec`` names an initial guess: ``"straight"``, ``"wave"`` (the straight
    guess with the joints waving, :func:`~rollerblader_ocp.ocp.guess.wave_guess`),
    ``"gait:<name>"``, ``"shape:<name>"`` (a gait's shape path with the straight pose) or
    ``"result:<dir>"`` (a saved result, a warm start)."""
    return isinstance(spec, str) and (spec in ("straight", "wave") or spec.startswith("gait:")
                                      or (spec.startswith("shape:") and len(spec) > 6)
                                      or (spec.startswith("result:") and len(spec) > 7))


@dataclass(frozen=True)
class OcpProblem:
    """A minimum-effort optimal-control problem for a robot (by default the ROLLERBLADER).

    Parameters
    ----------
    name : str
        Problem name.
    start, end : BoundaryState or GaitBoundary, or PeriodicStart and PeriodicEnd
        Initial and final states: fixed, or taken from a gait (resolved by
        :func:`rollerblader_ocp.ocp.boundary.resolve_boundaries` before solving; the shape
        bounds are checked on construction for fixed states only); or, for a steady
        periodic gait, a free start and the start carried by a displacement (needs
        ``robot.c_roll > 0``).
    horizon : float
        Duration T [s] (with ``horizon_bounds``, the initial guess of a free T).
    model : str
        ``"full"`` (torque-driven, regular everywhere) or ``"reduced"``.
    bounds : Bounds
        Shape and input bounds.
    weights : tuple of float
        Diagonal of W in the effort ``int u^T W u dt``.
    guesses : tuple of str
        Initial-guess candidates: ``"straight"``, ``"gait:<name>"``, ``"shape:<name>"`` or
        ``"result:<dir>"``.
    ipopt : tuple of (str, value)
        Ipopt options passed through; only those of
        :data:`rollerblader_ocp.ocp.ipopt_options.ALLOWED` are accepted.
    description : str
        One line for listings.
    baseline : str, optional
        Name of a gait whose effort is reported next to the optimum.
    method : MethodSpec
        How to transcribe the problem (data apart from the problem itself).
    terms : tuple of Term, optional
        The objective terms; None means the effort with ``weights``.
    horizon_bounds : (float, float), optional
        ``(lo, hi)`` of a free final time.
    keep_out : tuple of KeepOut
        Disks to stay out of at every node.
    robot : RobotDescription
        The robot, its parameters applied (by default the default robot's description,
        ``robots/rollerblader.toml``): its coordinates and inputs name the bounds.
    tolerances : Tolerances
        When the re-simulated optimum counts as verified (:mod:`.tolerance`).
    """

    name: str
    start: BoundaryState | GaitBoundary | PeriodicStart
    end: BoundaryState | GaitBoundary | PeriodicEnd
    horizon: float = 1.0
    model: str = "full"
    bounds: Bounds = field(default_factory=Bounds)
    weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    guesses: tuple[str, ...] = ("straight",)
    ipopt: tuple[tuple[str, object], ...] = ()
    description: str = ""
    baseline: str | None = None
    method: MethodSpec = field(default_factory=MethodSpec)
    terms: tuple[Term, ...] | None = None
    horizon_bounds: tuple[float, float] | None = None
    keep_out: tuple[KeepOut, ...] = ()
    robot: RobotDescription = field(default_factory=default_robot)
    tolerances: Tolerances = field(default_factory=Tolerances)

    @property
    def intervals(self) -> int:
        """N of the method (a shorthand for ``method.intervals``)."""
        return self.method.intervals

    @property
    def steps_per_interval(self) -> int:
        """M of the method (``method.steps_per_interval``)."""
        return self.method.steps_per_interval

    @property
    def transcription(self) -> str:
        """The method's transcription (``method.transcription``)."""
        return self.method.transcription

    @property
    def collocation_degree(self) -> int:
        """The method's collocation degree (``method.collocation_degree``)."""
        return self.method.collocation_degree

    @property
    def objective(self) -> tuple[Term, ...]:
        """The objective terms (``terms``, or the effort with ``weights`` by default)."""
        return self.terms if self.terms is not None else (Effort(self.weights),)

    @property
    def free_time(self) -> bool:
        """Whether the final time is a decision variable in ``horizon_bounds``."""
        return self.horizon_bounds is not None

    def _check_time(self) -> None:
        if self.horizon_bounds is not None:
            lo, hi = (float(v) for v in self.horizon_bounds)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= self.horizon <= hi):
                raise InputError(f"horizon bounds must satisfy 0 < lo <= guess <= hi, got "
                                 f"[{lo:g}, {hi:g}] with guess {self.horizon:g}")
            object.__setattr__(self, "horizon_bounds", (lo, hi))
        terms = self.objective
        if not terms or not all(isinstance(t, Term) for t in terms):
            raise InputError("the objective needs at least one term (effort, time, input_rate)")
        if any(isinstance(t, Time) for t in terms) and not self.free_time:
            raise InputError("key 'cost.time': a 'time' cost term needs a free final time: "
                             "[ocp] horizon = [lo, hi]")
        if not all(isinstance(k, KeepOut) for k in self.keep_out):
            raise InputError("keep_out entries must be KeepOut disks")

    def __post_init__(self) -> None:
        self._check_time()
        if self.model not in MODELS:
            raise InputError(f"model must be one of {', '.join(MODELS)}, got {shown(self.model)}")
        h = self.horizon
        if isinstance(h, bool) or not isinstance(h, int | float) or not math.isfinite(h) \
                or not 0 < h <= MAX_MAGNITUDE:
            raise InputError(f"horizon must be a finite number in (0, {MAX_MAGNITUDE:g}], "
                             f"got {shown(h)}")
        if not isinstance(self.method, MethodSpec):
            raise InputError(f"method must be a MethodSpec, got {shown(self.method)}")
        if not isinstance(self.tolerances, Tolerances):
            raise InputError(f"tolerances must be Tolerances, got {shown(self.tolerances)}")
        w = _finite("weights", self.weights)
        nu = len(self.bounds.input_names)
        if len(w) != nu or min(w, default=0.0) < 0 or max(w, default=0.0) == 0:
            raise InputError(f"weights must be {nu} numbers >= 0, not all zero, got {shown(w)}")
        object.__setattr__(self, "weights", w)
        self._check_robot()
        self._check_guesses()
        source = f"problem {shown(self.name)}"
        object.__setattr__(self, "ipopt", check_ipopt_options(self.ipopt, source))
        self._check_periodic()
        for which, state in (("start", self.start), ("end", self.end)):
            if self.periodic:
                continue
            if not isinstance(state, RobotState | GaitBoundary):
                raise InputError(f"{which} must be a BoundaryState or a GaitBoundary, "
                                 f"got {shown(state)}")
            if isinstance(state, RobotState):
                bad = self.bounds.violation_message(state, which)
                if bad:
                    raise InputError(bad)

    def _check_robot(self) -> None:
        """The robot's names in the bounds, its sizes in the states, its own gaits."""
        robot = self.robot
        if not isinstance(robot, RobotDescription):
            raise InputError(f"robot must be a RobotDescription, got {shown(robot)}")
        if (self.bounds.shape_names, self.bounds.input_names) != (robot.coordinates,
                                                                  robot.inputs):
            raise InputError(f"the bounds must name robot {robot.name!r}'s coordinates and "
                             "inputs")
        if not robot.inputs:
            raise InputError(f"robot {robot.name!r} has no inputs: there is nothing to "
                             "optimise (simulate it instead)")
        for which in ("start", "end"):
            state = getattr(self, which)
            if isinstance(state, GaitBoundary) and \
                    state.gait.robot.layout_key != robot.layout_key:
                raise InputError(f"{which}: gait {state.gait.name!r} drives another robot "
                                 f"than {robot.name!r} ({state.gait.robot.where})")
            if isinstance(state, RobotState) and len(state.q) != 3 + len(robot.links):
                raise InputError(f"{which}: robot {robot.name!r} needs a state of "
                                 f"{3 + len(robot.links)} coordinates "
                                 f"({', '.join(('x', 'y', 'theta') + robot.coordinates)})")

    @property
    def frictionless(self) -> bool:
        """Whether the robot rolls without resistance (its ``c_roll`` is 0)."""
        return self.robot.c_roll == 0.0

    def _check_guesses(self) -> None:
        if not self.guesses:
            raise InputError("at least one initial guess is needed")
        for g in self.guesses:
            if not is_guess(g):
                raise InputError(f"guess must be 'straight', 'gait:<name>', 'shape:<name>' or "
                                 f"'result:<dir>', "
                                 f"got {shown(g)}")

    @property
    def periodic(self) -> bool:
        """Whether the problem asks for a steady periodic gait (:class:`PeriodicStart`)."""
        return isinstance(self.start, PeriodicStart)

    def _check_periodic(self) -> None:
        start_periodic = isinstance(self.start, PeriodicStart)
        if start_periodic != isinstance(self.end, PeriodicEnd):
            raise InputError("a periodic start needs a periodic end (the start carried by a "
                             "displacement) and the other way round")
        if start_periodic and self.frictionless:
            raise InputError(FRICTIONLESS_PERIODIC)
        if start_periodic and self.free_time:
            raise InputError("a periodic problem needs a fixed period: horizon = T")

    @property
    def resolved(self) -> bool:
        """Whether both boundaries are fixed states (no :class:`GaitBoundary` left)."""
        if self.periodic:
            return True
        return isinstance(self.start, RobotState) and isinstance(self.end, RobotState)
