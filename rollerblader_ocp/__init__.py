"""rollerblader-ocp: optimal control of planar nonholonomic robots on skates and wheels.

The public API (:mod:`rollerblader_ocp.api`) is re-exported here and loaded on first use:
``load_robot``, ``robot_model``, ``load_problem``, ``solve``, ``simulate``,
``controllability_report`` and ``sweep``.  :class:`Parameters` are the paper's robot's parameters.
"""

from __future__ import annotations

from importlib import import_module

__version__ = "0.1.0"

_API = ("controllability_report", "load_problem", "load_robot", "robot_model", "simulate", "solve",
        "sweep")
_LAZY = {**{name: "rollerblader_ocp.api" for name in _API},
         "Parameters": "rollerblader_ocp.paper.parameters"}


def __getattr__(name: str):
    """Load a public name on first use (PEP 562), keeping ``import rollerblader_ocp`` cheap."""
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'rollerblader_ocp' has no attribute {name!r}")


__all__ = ["Parameters", "__version__", *_API]
