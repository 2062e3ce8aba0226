"""Resource limits: every size a user's input can ask for is checked before anything is built.

A problem file (or a flag) can ask for a million shooting intervals, a degree-20 Lie-bracket
basis or a ten-hour simulation at a thousand steps per second.  None of that is wrong in
itself, but each would run for hours or exhaust memory, so the application layer checks the
request against a :class:`Limits` first and refuses it with a one-line
:class:`~rollerblader_ocp.core.errors.InputError` that names the file (or flag), the key, the
value, the limit and how to raise it.  The CLI exposes the overrides as a repeatable
``--limit NAME=VALUE`` flag (:meth:`Limits.with_overrides`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

from rollerblader_ocp.core.errors import InputError, shown

GAIT_GUESS_MIN_STEPS_PER_SECOND = 400
"""The gait-guess simulation runs at ``max(400, 4 * (intervals + 1) / horizon)`` steps/s."""
GAIT_STATE_STEPS_PER_SECOND = 2000
"""Steps per second of :func:`~rollerblader_ocp.motion.simulation.gait_state` for gait
boundaries."""
MIN_STEPS_PER_PERIOD = 20
"""A gait period must span at least this many integration steps to be resolved."""
STEADY_CYCLE_STEPS_PER_SECOND = 2000
"""Steps per second of a gait's steady cycle (``ocp.baseline.steady_cycle``)."""
MAX_PERIODS = 100
"""Most periods ``solve --periods K`` re-simulates (each is N x 10 CVODES intervals)."""
MIN_DURATION_S = 1e-3
"""Shortest OCP horizon or simulation duration [s] (one step at 1000 steps/s; shorter
ones leave the integrators steps so small that their Jacobians overflow)."""
FLAG = "--limit"
MAX_MAGNITUDE = 1e6
"""Largest magnitude of any finite number in a problem (bounds may also be +-inf)."""


@dataclass(frozen=True)
class Limits:
    """Upper bounds on what a problem may ask for.

    Parameters
    ----------
    intervals : int
        Shooting (or collocation) intervals N, key ``ocp.intervals``.
    steps_per_interval : int
        RK4 steps per shooting interval M, key ``ocp.steps_per_interval``.  The exact
        Hessian of one interval grows with M: about 45 MB per step (M = 20 peaks near
        1 GB, M = 100 at 4.5 GB).
    shooting_steps : int
        RK4 steps of the whole horizon, ``intervals * steps_per_interval`` (N = 2000 with
        M = 10 builds, solves one iteration and verifies in about 2 minutes).
    collocation_degree : int
        Collocation points per interval, key ``ocp.collocation_degree``.
    integration_steps : int
        Total fixed integration steps of one simulation: ``duration * steps_per_second``,
        ``horizon * steps_per_second`` for the gait-guess simulation and ``time * 2000`` for a
        gait boundary state.
    nlp_variables : int
        Decision variables of the transcribed NLP (collocation needs 10 to 21 kB of memory
        per variable, the most at degree 9: 49600 variables peaked at 1.05 GB, 124000 at
        2.3 GB; multiple shooting with N = 2000, 32000 variables, at 0.37 GB).
    horizon_s : float
        Longest OCP horizon or simulation duration [s].
    brackets : int
        Size of the Hall basis of the controllability check (all degrees up to K).  The
        default admits degree 6 with 5 generators (3409 brackets), not degree 7 (14569).
    bracket_cost : int
        Estimated work of the controllability check: the state dimension times the sum over
        the Hall basis of ``2**degree`` (a bracket's expression about doubles with each
        nesting).  The default admits the paper's robot at degree 6 (12 states, 2.25e6) and
        every robot of ``make controllability``, not the snakeboard at degree 7 (10 states,
        3.5e6; about 28 s and 1.4 GB per shape, as long as the paper's robot at degree 6).
    file_bytes : int
        Largest problem (or solution) file read, in bytes (1 MiB).
    nesting : int
        Deepest nesting of ``[`` / ``{`` (and of tables) in a file read.
    geometry_grid : int
        Grid points per axis of ``geometry --grid N`` (N^2 points sampled and written to
        ``fields.json``: 201 takes about 6 s and 210 MB and writes 9 MB).
    sweep_points : int
        Points of one sweep (each a full solve with its result directory, a few MB).
    sweep_workers : int
        Worker processes of the local Dask cluster of a sweep (``--workers``).
    """

    intervals: int = 2000
    steps_per_interval: int = 20
    shooting_steps: int = 20_000
    collocation_degree: int = 9
    integration_steps: int = 200_000
    nlp_variables: int = 40_000
    horizon_s: float = 1000.0
    brackets: int = 4000
    bracket_cost: int = 3_000_000
    file_bytes: int = 1 << 20
    nesting: int = 32
    geometry_grid: int = 201
    sweep_points: int = 2000
    sweep_workers: int = 64

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "horizon_s":
                ok = (isinstance(value, int | float) and not isinstance(value, bool)
                      and math.isfinite(value) and value > 0)
                if ok:
                    object.__setattr__(self, f.name, float(value))
                expected = "a finite number > 0"
            else:
                ok = isinstance(value, int) and not isinstance(value, bool) and value >= 1
                expected = "an integer >= 1"
            if not ok:
                raise InputError(f"{FLAG} {f.name}: expected {expected}, got {shown(value)}")

    def with_overrides(self, items: Sequence[str]) -> Limits:
        """A copy with ``NAME=VALUE`` overrides applied (the CLI's ``--limit`` flags).

        Parameters
        ----------
        items : sequence of str
            Strings such as ``"intervals=5000"`` or ``"horizon_s=2e3"``.

        Returns
        -------
        Limits
            The new limits.

        Raises
        ------
        InputError
            An item without ``=``, an unknown name or a value of the wrong type.
        """
        names = [f.name for f in fields(self)]
        changes: dict[str, int | float] = {}
        for item in items:
            name, sep, text = str(item).partition("=")
            name, text = name.strip(), text.strip()
            if not sep:
                raise InputError(f"{FLAG} {shown(item)}: expected NAME=VALUE")
            if name not in names:
                raise InputError(f"{FLAG} {shown(item)}: unknown limit {shown(name)} "
                                 f"(known: {', '.join(names)})")
            changes[name] = _parse_value(name, text)
        return replace(self, **changes)


def _parse_value(name: str, text: str) -> int | float:
    """The value of one ``--limit`` override."""
    try:
        if name == "horizon_s":
            value: int | float = float(text)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(text)
        else:
            value = int(text)
            if value < 1:
                raise ValueError(text)
    except ValueError:
        expected = "a finite number > 0" if name == "horizon_s" else "an integer >= 1"
        raise InputError(f"{FLAG} {name}={shown(text)}: expected {expected}") from None
    return value


def refusal(source: object, key: str, value: object, limit: object, name: str,
            what: str = "") -> InputError:
    """The one-line refusal of ``key = value`` beyond the limit ``name``."""
    detail = f" ({what})" if what else ""
    return InputError(f"{source}: key '{key}': {shown(value)}{detail} exceeds the limit of "
                      f"{limit} (raise it with {FLAG} {name}=N)")


def source_text(source: str | os.PathLike) -> str:
    return os.fspath(source) if isinstance(source, os.PathLike) else str(source)


def check_grid(grid: int, limits: Limits) -> None:
    """Refuse a geometry grid of more than ``limits.geometry_grid`` points per axis.

    Raises
    ------
    InputError
        Naming ``--grid``, the value, the limit and how to raise it.
    """
    if grid > limits.geometry_grid:
        raise InputError(f"--grid {grid}: exceeds the limit of {limits.geometry_grid} points "
                         f"per axis (raise it with {FLAG} geometry_grid=N)")


__all__ = ["FLAG", "MAX_MAGNITUDE", "MAX_PERIODS", "MIN_DURATION_S", "Limits", "check_grid",
           "refusal", "source_text"]
