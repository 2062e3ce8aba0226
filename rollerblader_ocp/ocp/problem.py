"""Problem specifications for optimal control (frozen dataclasses, validated on creation)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rollerblader_ocp.model.full import Q_NAMES, U_NAMES
from rollerblader_ocp.parameters import Parameters

MODELS = ("full", "reduced")
TRANSCRIPTIONS = ("multiple_shooting", "collocation")
SHAPE_NAMES = Q_NAMES[3:]


def _finite(name: str, values) -> tuple[float, ...]:
    out = tuple(float(v) for v in values)
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{name} must be finite, got {out!r}")
    return out


@dataclass(frozen=True)
class BoundaryState:
    """A full state ``(q, qdot)`` (7 + 7 numbers); ``qdot`` must satisfy the skate constraints.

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
            raise ValueError("a boundary state needs 7 coordinates and 7 velocities")

    @property
    def at_rest(self) -> bool:
        """Whether every velocity is zero."""
        return all(v == 0.0 for v in self.qdot)


@dataclass(frozen=True)
class Bounds:
    """Box bounds ``(lo, hi)`` on the shape and on the inputs, keyed by name."""

    shape: tuple[tuple[float, float], ...] = ((-0.8, 0.8), (0.1, 0.15), (-0.8, 0.8), (0.1, 0.15))
    inputs: tuple[tuple[float, float], ...] = ((-math.inf, math.inf),) * 4

    def __post_init__(self) -> None:
        for names, boxes in ((SHAPE_NAMES, self.shape), (U_NAMES, self.inputs)):
            if len(boxes) != 4:
                raise ValueError("bounds need one (lo, hi) pair per channel")
            for name, (lo, hi) in zip(names, boxes, strict=True):
                if math.isnan(lo) or math.isnan(hi) or lo > hi:
                    raise ValueError(f"bounds on {name}: need lo <= hi, got [{lo}, {hi}]")

    def violations(self, state: BoundaryState) -> list[str]:
        """Shape channels of ``state`` outside the bounds, as readable strings."""
        out = []
        for name, value, (lo, hi) in zip(SHAPE_NAMES, state.q[3:], self.shape, strict=True):
            if not lo - 1e-12 <= value <= hi + 1e-12:
                out.append(f"{name} = {value:g} outside [{lo:g}, {hi:g}]")
        return out


@dataclass(frozen=True)
class OcpProblem:
    """A minimum-effort optimal-control problem for the ROLLERBLADER.

    Parameters
    ----------
    name : str
        Problem name.
    start, end : BoundaryState
        Fixed initial and final states.
    horizon : float
        Duration T [s].
    intervals : int
        Number of shooting intervals N.
    steps_per_interval : int
        Explicit RK4 steps per interval M.
    model : str
        ``"full"`` (torque-driven, regular everywhere) or ``"reduced"``.
    bounds : Bounds
        Shape and input bounds.
    weights : tuple of float
        Diagonal of W in the effort ``int u^T W u dt``.
    guesses : tuple of str
        Initial-guess candidates: ``"straight"`` or ``"gait:<name>"``.
    ipopt : tuple of (str, value)
        Ipopt options passed through.
    params : Parameters
        Physical parameters.
    description : str
        One line for listings.
    baseline : str, optional
        Name of a gait whose effort is reported next to the optimum.
    transcription : str
        ``"multiple_shooting"`` (default; uses ``steps_per_interval``) or ``"collocation"``
        (Legendre points; uses ``collocation_degree``).
    collocation_degree : int
        Collocation points per interval.
    """

    name: str
    start: BoundaryState
    end: BoundaryState
    horizon: float = 1.0
    intervals: int = 50
    steps_per_interval: int = 2
    model: str = "full"
    bounds: Bounds = field(default_factory=Bounds)
    weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    guesses: tuple[str, ...] = ("straight",)
    ipopt: tuple[tuple[str, object], ...] = ()
    params: Parameters = field(default_factory=Parameters)
    description: str = ""
    baseline: str | None = None
    transcription: str = "multiple_shooting"
    collocation_degree: int = 3

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"model must be one of {', '.join(MODELS)}, got {self.model!r}")
        if not (math.isfinite(self.horizon) and self.horizon > 0):
            raise ValueError(f"horizon must be finite and > 0, got {self.horizon!r}")
        if self.transcription not in TRANSCRIPTIONS:
            raise ValueError(f"transcription must be one of {', '.join(TRANSCRIPTIONS)}, "
                             f"got {self.transcription!r}")
        for key in ("intervals", "steps_per_interval", "collocation_degree"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{key} must be an integer >= 1, got {value!r}")
        w = _finite("weights", self.weights)
        if len(w) != 4 or min(w) < 0 or max(w) == 0:
            raise ValueError(f"weights must be 4 numbers >= 0, not all zero, got {w!r}")
        object.__setattr__(self, "weights", w)
        if not self.guesses:
            raise ValueError("at least one initial guess is needed")
        for g in self.guesses:
            if g != "straight" and not g.startswith("gait:"):
                raise ValueError(f"guess must be 'straight' or 'gait:<name>', got {g!r}")
        for which, state in (("start", self.start), ("end", self.end)):
            bad = self.bounds.violations(state)
            if bad:
                raise ValueError(f"{which} state violates the shape bounds: {'; '.join(bad)}")
