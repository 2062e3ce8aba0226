"""Models of planar robots on skates and wheels, built from their descriptions."""

from rollerblader_ocp.model.reduced import ReducedModel, SingularConfigurationError

__all__ = ["ReducedModel", "SingularConfigurationError"]
