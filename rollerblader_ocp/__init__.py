"""rollerblader-ocp: optimal control of planar nonholonomic skating robots."""

from rollerblader_ocp.parameters import Parameters

__version__ = "0.1.0"
__all__ = ["Parameters", "__version__"]
