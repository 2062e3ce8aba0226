"""Control-affine systems ``xdot = f0(x) + sum_i u_i f_i(x)`` and their Lie brackets."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollerblader_ocp.controllability.hall import Bracket
from rollerblader_ocp.core.errors import InputError


@dataclass(frozen=True)
class ControlAffineSystem:
    """``xdot = f0(x) + sum_i u_i f_i(x)`` as CasADi SX expressions.

    Parameters
    ----------
    x : casadi.SX
        State symbol (column, length n).
    fields : sequence of casadi.SX
        ``(f0, f1, ..., fm)``: the drift first, then the input fields, each n x 1.
    state_names : sequence of str
        Names of the state components (for reporting missing directions).
    field_names : sequence of str, optional
        Names of the fields; ``f0, f1, ...`` by default.
    """

    x: ca.SX
    fields: tuple
    state_names: tuple[str, ...]
    field_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = self.x.numel()
        if not self.x.is_column() or not self.x.is_valid_input():
            raise InputError("x must be a column of symbolic primitives")
        if len(self.fields) < 2:
            raise InputError("need a drift and at least one input field")
        for k, f in enumerate(self.fields):
            if f.shape != (n, 1):
                raise InputError(f"field {k} has shape {f.shape}, expected ({n}, 1)")
        if len(self.state_names) != n:
            raise InputError(f"need {n} state names, got {len(self.state_names)}")
        if not self.field_names:
            object.__setattr__(self, "field_names",
                               tuple(f"f{k}" for k in range(len(self.fields))))
        object.__setattr__(self, "fields", tuple(self.fields))
        object.__setattr__(self, "state_names", tuple(self.state_names))

    @property
    def n(self) -> int:
        """State dimension."""
        return int(self.x.numel())

    @property
    def m(self) -> int:
        """Number of inputs."""
        return len(self.fields) - 1

    @classmethod
    def from_dynamics(cls, x: ca.SX, u: ca.SX, xdot: ca.SX, state_names: Sequence[str],
                      input_names: Sequence[str] | None = None) -> ControlAffineSystem:
        """Split ``xdot(x, u)``, affine in ``u``, into drift and input fields.

        Raises
        ------
        ValueError
            If ``xdot`` is not affine in ``u``.
        """
        if ca.depends_on(ca.jacobian(xdot, u), u):
            raise InputError("xdot is not affine in u")
        zero = ca.DM.zeros(u.shape)
        f0 = ca.substitute(xdot, u, zero)
        G = ca.substitute(ca.jacobian(xdot, u), u, zero)
        names = ("f0", *(f"f{k + 1}[{n}]" for k, n in
                         enumerate(input_names or [f"u{k + 1}" for k in range(u.numel())])))
        return cls(x, (f0, *(G[:, k] for k in range(u.numel()))), tuple(state_names), names)

    def drift_at(self, x0) -> np.ndarray:
        """``f0(x0)``."""
        return _eval(self.fields[0], self.x, x0)


def _eval(expr: ca.SX, x: ca.SX, x0) -> np.ndarray:
    f = ca.Function("e", [x], [expr])
    return np.asarray(f(np.asarray(x0, dtype=float)), dtype=float).ravel()


class BracketEvaluator:
    """Iterated Lie brackets of a system, memoized symbolically and evaluated at a point.

    Notes
    -----
    Sign convention: ``[f, g] = (dg/dx) f - (df/dx) g``, so for linear fields
    ``f = A x``, ``g = B x`` one gets ``[f, g] = (B A - A B) x``.  Each bracket is built
    with two Jacobian-vector products (``casadi.jtimes``), exact automatic
    differentiation, and shared with every larger bracket that contains it.
    """

    def __init__(self, system: ControlAffineSystem) -> None:
        self.system = system
        self._expr: dict = {}

    def expression(self, b: Bracket) -> ca.SX:
        """Symbolic value of the bracket tree ``b``."""
        if b in self._expr:
            return self._expr[b]
        if isinstance(b, int):
            out = self.system.fields[b]
        else:
            f, g = self.expression(b[0]), self.expression(b[1])
            x = self.system.x
            out = ca.jtimes(g, x, f) - ca.jtimes(f, x, g)
        self._expr[b] = out
        return out

    def values(self, brackets: Sequence[Bracket], x0) -> np.ndarray:
        """Values at ``x0`` of each bracket, as the columns of an n x len(brackets) array."""
        exprs = [self.expression(b) for b in brackets]
        if not exprs:
            return np.zeros((self.system.n, 0))
        f = ca.Function("brackets", [self.system.x], [ca.horzcat(*exprs)])
        return np.asarray(f(np.asarray(x0, dtype=float)), dtype=float)
