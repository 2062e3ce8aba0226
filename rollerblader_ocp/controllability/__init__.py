"""Numerical Lie-bracket controllability checks (LARC, Sussmann's STLC condition)."""

from rollerblader_ocp.controllability.hall import hall_basis
from rollerblader_ocp.controllability.stlc import (
    ControllabilityResult,
    NotAnEquilibriumError,
    check,
)
from rollerblader_ocp.controllability.system import BracketEvaluator, ControlAffineSystem

__all__ = [
    "BracketEvaluator",
    "ControlAffineSystem",
    "ControllabilityResult",
    "NotAnEquilibriumError",
    "check",
    "hall_basis",
]
