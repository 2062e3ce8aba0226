"""Objective terms of an optimal-control problem: the cost is their sum.

Each term maps the transcribed decision variables (horizon ``T``, node states ``X``,
piecewise-constant inputs ``U``) to a scalar CasADi expression; a transcription adds them
up without knowing what they are, so a new term never touches a transcription.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import InputError


def _weight(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value >= 0.0):
        raise InputError(f"cost term {name!r}: weight must be finite and >= 0, got {value!r}")
    return value


class Term(ABC):
    """One objective term."""

    name: str

    @abstractmethod
    def expression(self, T, X: ca.MX, U: ca.MX) -> ca.MX:
        """The term's value for horizon ``T`` (float or MX), states ``X`` (nx x N+1) and
        inputs ``U`` (nu x N)."""

    @abstractmethod
    def value(self, T: float, U) -> float:
        """The same number evaluated on a solution (``U`` (N, nu) numpy)."""

    def as_dict(self) -> dict:
        """The term for reports."""
        return {"term": self.name, **{k: v for k, v in self.__dict__.items()}}


@dataclass(frozen=True)
class Effort(Term):
    """``int_0^T u^T W u dt = sum_k h U_k^T W U_k`` with ``h = T / N`` (exact for
    piecewise-constant inputs), ``W = diag(weights)``."""

    weights: tuple[float, ...]
    name = "effort"

    def __post_init__(self) -> None:
        w = tuple(_weight("effort", v) for v in self.weights)
        if not w or max(w) == 0.0:
            raise InputError("cost term 'effort': weights must not all be zero")
        object.__setattr__(self, "weights", w)

    def expression(self, T, X, U):
        """``h * sum_k W . U_k^2``."""
        h = T / U.shape[1]
        return h * ca.sum2(ca.mtimes(ca.DM(self.weights).T, U**2))

    def value(self, T, U):
        """The effort of ``U`` over ``T``."""
        U = np.asarray(U, dtype=float)
        return float(T / len(U) * np.sum(U**2 @ np.asarray(self.weights)))


@dataclass(frozen=True)
class Time(Term):
    """``weight * T``: with a free final time, the fastest motion."""

    weight: float
    name = "time"

    def __post_init__(self) -> None:
        object.__setattr__(self, "weight", _weight("time", self.weight))

    def expression(self, T, X, U):
        """``weight * T``."""
        return self.weight * T

    def value(self, T, U):
        """``weight * T``."""
        return self.weight * float(T)


@dataclass(frozen=True)
class InputRate(Term):
    """``weight * sum_k |U_k+1 - U_k|^2``: the change of the inputs between intervals.

    Notes
    -----
    A penalty on the jumps of the piecewise-constant inputs (in their own units squared),
    for smoother torques; it does not depend on T.
    """

    weight: float
    name = "input_rate"

    def __post_init__(self) -> None:
        object.__setattr__(self, "weight", _weight("input_rate", self.weight))

    def expression(self, T, X, U):
        """``weight * sumsqr(diff(U))``."""
        if U.shape[1] < 2:
            return ca.MX(0.0)
        return self.weight * ca.sumsqr(U[:, 1:] - U[:, :-1])

    def value(self, T, U):
        """The rate penalty of ``U``."""
        return self.weight * float(np.sum(np.diff(np.asarray(U, dtype=float), axis=0) ** 2))


__all__ = ["Effort", "InputRate", "Term", "Time"]
