"""Symbolic CasADi models of the ROLLERBLADER."""

from rollerblader_ocp.model.full import Q_NAMES, U_NAMES, V_NAMES, FullModel
from rollerblader_ocp.model.reduced import ReducedModel, SingularConfigurationError

__all__ = [
    "FullModel",
    "ReducedModel",
    "SingularConfigurationError",
    "Q_NAMES",
    "U_NAMES",
    "V_NAMES",
]
