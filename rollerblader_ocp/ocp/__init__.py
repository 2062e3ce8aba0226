"""Optimal control of the ROLLERBLADER: problems, transcriptions and solutions."""

from rollerblader_ocp.ocp.problem import BoundaryState, Bounds, OcpProblem

__all__ = ["Bounds", "BoundaryState", "OcpProblem"]
