"""Physical parameters of the ROLLERBLADER (paper, Section V)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from rollerblader_ocp.errors import InputError, shown
from rollerblader_ocp.limits import MAX_MAGNITUDE

MIN_PARAMETER = 1e-12
"""Smallest physical parameter accepted [kg, kg m^2, m] (1e-300 is refused: the mass
matrix would be singular to working precision)."""


@dataclass(frozen=True)
class Parameters:
    """Physical parameters, defaulting to the paper's values.

    Parameters
    ----------
    m : float
        Mass of each skate [kg] (no rotational inertia).
    M : float
        Mass of the central platform [kg].
    Ic : float
        Rotational inertia of the platform about its centre [kg m^2].
    Ip : float
        Rotational inertia of each (massless) leg about its joint [kg m^2].
    b : float
        Distance from the platform centre to each leg joint [m].

    Raises
    ------
    InputError
        If any value is not a finite number in ``[MIN_PARAMETER, MAX_MAGNITUDE]`` =
        ``[1e-12, 1e6]`` (SI units; a ``ValueError``).
    """

    m: float = 2.0
    M: float = 25.0
    Ic: float = 20.0
    Ip: float = 10.0
    b: float = 0.05

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"parameter {f.name!r} must be a number, got {shown(value)}")
            try:
                value = float(value)
            except OverflowError:
                value = math.inf
            if not (math.isfinite(value) and MIN_PARAMETER <= value <= MAX_MAGNITUDE):
                raise InputError(f"parameter {f.name!r} must be finite and in "
                                 f"[{MIN_PARAMETER:g}, {MAX_MAGNITUDE:g}] (SI units), "
                                 f"got {shown(value)}")
            object.__setattr__(self, f.name, value)

    def as_dict(self) -> dict[str, float]:
        """Return the parameters as a plain dictionary."""
        return asdict(self)
