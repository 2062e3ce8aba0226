"""The verification tolerances of a solve: when a re-simulated optimum counts as verified."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from rollerblader_ocp.core.errors import InputError, shown

POSE_TOL = 1e-4
"""Largest final pose error [m, rad] of a verified optimum."""
STATE_TOL = 1e-3
"""Largest final state error (coordinates and rates) of a verified optimum."""
RESIM_TOL = 1e-10
"""CVODES relative and absolute tolerance of the re-simulation."""
STRICT_TOL = 1e-12
"""Tolerances of the second re-simulation, run when the first misses the target.  The
integrator's own error is its local error times the motion's amplification: the three-skate
platform's optimum (issue 12) grows perturbations 6e4-fold in 4 s, so 1e-10 leaves 2.6e-4 in
its final pose, more than :data:`POSE_TOL`, while 1e-12 leaves 1e-6 (1e-13 agrees to 1e-6)."""

RANGES = {"pose": (1e-12, 1e-1), "state": (1e-12, 1.0), "integrator": (1e-14, 1e-6)}
"""Allowed values of each tolerance (a looser one would call a wrong motion verified, a
tighter one is below what CVODES can deliver in double precision)."""


@dataclass(frozen=True)
class Tolerances:
    """When the re-simulation of an optimum verifies it (``[verification]`` of a problem file).

    Parameters
    ----------
    pose : float
        Largest final pose error [m, rad] (default :data:`POSE_TOL`).
    state : float
        Largest final state error (default :data:`STATE_TOL`).
    integrator : float
        CVODES tolerance of the re-simulation (default :data:`RESIM_TOL`); a miss is
        re-simulated once more at ``min(STRICT_TOL, integrator / 100)``.

    Raises
    ------
    InputError
        A value that is not a number in its range of :data:`RANGES`.
    """

    pose: float = POSE_TOL
    state: float = STATE_TOL
    integrator: float = RESIM_TOL

    def __post_init__(self) -> None:
        for key, (lo, hi) in RANGES.items():
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not math.isfinite(value) or not lo <= value <= hi:
                raise InputError(f"{key} tolerance must be a number in [{lo:g}, {hi:g}], "
                                 f"got {shown(value)}")
            object.__setattr__(self, key, float(value))

    @property
    def strict(self) -> float:
        """The second re-simulation's tolerance."""
        return min(STRICT_TOL, self.integrator / 100)

    def as_dict(self) -> dict:
        """Plain data for ``solution.json``."""
        return asdict(self)


__all__ = ["POSE_TOL", "RANGES", "RESIM_TOL", "STATE_TOL", "STRICT_TOL", "Tolerances"]
