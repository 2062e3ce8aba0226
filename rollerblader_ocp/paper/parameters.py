"""Physical parameters of the ROLLERBLADER (paper, Section V)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.core.limits import MAX_MAGNITUDE

MIN_PARAMETER = 1e-12
"""Smallest physical parameter accepted [kg, kg m^2, m] (1e-300 is refused: the mass
matrix would be singular to working precision)."""

DISSIPATIVE = ("c_roll",)
"""Parameters that may be 0 (the frictionless model)."""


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
    c_roll : float
        Viscous rolling-resistance coefficient of each skate [N s/m]; the ground pushes
        back on skate i with ``F_i = -c_roll (sdot_i . e_i) e_i`` along its rolling
        direction ``e_i``.  0 (the default) is the paper's frictionless model.

    Raises
    ------
    InputError
        If a mass, inertia or length is not a finite number in ``[MIN_PARAMETER,
        MAX_MAGNITUDE]`` = ``[1e-12, 1e6]``, or ``c_roll`` is neither 0 nor in that range (SI
        units; a ``ValueError``).
    """

    m: float = 2.0
    M: float = 25.0
    Ic: float = 20.0
    Ip: float = 10.0
    b: float = 0.05
    c_roll: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            lowest = 0.0 if f.name in DISSIPATIVE else MIN_PARAMETER
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"parameter {f.name!r} must be a number, got {shown(value)}")
            try:
                value = float(value)
            except OverflowError:
                value = math.inf
            if f.name in DISSIPATIVE and 0.0 < value < MIN_PARAMETER:
                raise InputError(f"parameter {f.name!r} must be 0 or in [{MIN_PARAMETER:g}, "
                                 f"{MAX_MAGNITUDE:g}] (SI units), got {shown(value)}")
            if not (math.isfinite(value) and lowest <= value <= MAX_MAGNITUDE):
                raise InputError(f"parameter {f.name!r} must be finite and in "
                                 f"[{lowest:g}, {MAX_MAGNITUDE:g}] (SI units), "
                                 f"got {shown(value)}")
            object.__setattr__(self, f.name, value)

    @property
    def frictionless(self) -> bool:
        """Whether the skates roll without resistance (``c_roll == 0``, the paper's model)."""
        return self.c_roll == 0.0

    def as_dict(self) -> dict[str, float]:
        """Return the parameters as a plain dictionary."""
        return asdict(self)
