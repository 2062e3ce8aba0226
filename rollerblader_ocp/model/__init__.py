"""Symbolic CasADi models of the ROLLERBLADER."""

from rollerblader_ocp.model.full import FullModel, Q_NAMES, U_NAMES, V_NAMES
from rollerblader_ocp.model.reduced import ReducedModel, SingularConfigurationError

__all__ = [
    "FullModel",
    "ReducedModel",
    "SingularConfigurationError",
    "Q_NAMES",
    "U_NAMES",
    "V_NAMES",
]
