"""rollerblader-ocp: optimal control of planar nonholonomic robots on skates and wheels.

The public API (:mod:`rollerblader_ocp.api`) is re-exported here and loaded on first use:
``load_robot``, ``robot_model``, ``load_problem``, ``solve``, ``simulate``,
``controllability_report`` and ``sweep``.  A robot's parameters are its description's
(``load_robot("rollerblader", {"c_roll": 2.0})``).
"""

from __future__ import annotations

__version__ = "0.1.0"

_API = ("controllability_report", "load_problem", "load_robot", "robot_model", "simulate", "solve",
        "sweep")
_LAZY = {name: "rollerblader_ocp.api" for name in _API}


def __getattr__(name: str):
    """Load a public name on first use (PEP 562), keeping ``import rollerblader_ocp`` cheap:
    it imports nothing, since the program's start-up runs it before the signals are trapped
    (:mod:`rollerblader_ocp.__main__`)."""
    if name in _LAZY:
        from importlib import import_module

        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'rollerblader_ocp' has no attribute {name!r}")


__all__ = ["__version__", *_API]
