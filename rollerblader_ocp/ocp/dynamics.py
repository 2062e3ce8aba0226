"""The two control models an OCP can use, with maps to and from the full state (q, qdot)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollerblader_ocp.model.full import FREE_INDEX, V_NAMES, FullModel
from rollerblader_ocp.model.reduced import ReducedModel, reconstruct
from rollerblader_ocp.ocp.problem import BoundaryState
from rollerblader_ocp.parameters import Parameters

CONSTRAINT_TOL = 1e-8


def _check_constraints(full: FullModel, state: BoundaryState, which: str) -> None:
    W = np.asarray(full.constraint_forms(state.q), dtype=float)
    resid = float(np.max(np.abs(W @ np.asarray(state.qdot))))
    if resid > CONSTRAINT_TOL:
        raise ValueError(
            f"{which} velocity violates the skate constraints (eq. 6-7 residual {resid:.3g})"
        )


@dataclass(frozen=True)
class ControlModel:
    """A control-affine model ``zdot = ode(z, u)`` with its state layout.

    Attributes
    ----------
    name : str
        ``"full"`` or ``"reduced"``.
    ode : casadi.Function
        ``(z, u) -> zdot``; ``z[3:7]`` is the shape in both models.
    state_names : tuple of str
        Names of the entries of z.
    """

    name: str
    ode: ca.Function
    state_names: tuple[str, ...]
    full: FullModel
    reduced: ReducedModel | None

    @property
    def nx(self) -> int:
        """State dimension."""
        return len(self.state_names)

    def encode(self, state: BoundaryState, which: str = "state") -> np.ndarray:
        """The model state z of a full state ``(q, qdot)``.

        Raises
        ------
        ValueError
            If ``qdot`` violates the constraints, or (reduced model) the shape lies on
            the singular set.
        """
        _check_constraints(self.full, state, which)
        q, qdot = np.asarray(state.q), np.asarray(state.qdot)
        if self.name == "full":
            return np.concatenate([q, qdot[list(FREE_INDEX)]])
        self.reduced.check_regular(q[3:])
        p = float(self.reduced.momentum(q, qdot))
        return np.concatenate([q, qdot[3:], [p]])

    def to_full(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qdot)`` for each row of ``z`` (shape (n, nx)); returns two (n, 7) arrays."""
        z = np.atleast_2d(np.asarray(z, dtype=float))
        n = z.shape[0]
        q = z[:, :7]
        if self.name == "full":
            B = self.full.distribution_basis.map(n)
            Bs = np.asarray(B(q.T), dtype=float).reshape(7, 5, n, order="F")
            qdot = np.einsum("ijk,kj->ki", Bs, z[:, 7:12])
            return q, qdot
        xi = np.asarray(
            self.reduced.body_velocity.map(n)(z[:, 3:7].T, z[:, 7:11].T, z[:, 11]), dtype=float
        ).T
        return q, np.column_stack([reconstruct(z[:, 0:3], xi), z[:, 7:11]])


def control_model(name: str, params: Parameters) -> ControlModel:
    """Build the ``"full"`` or ``"reduced"`` control model for ``params``.

    Notes
    -----
    * full: ``z = (q, v)`` with ``v = (xdot, ydot, thetadot, gamma1dot, gamma2dot)``
      (:attr:`FullModel.ode`), regular everywhere.
    * reduced: ``z = (x, y, theta, r, rdot, p)`` (:attr:`ReducedModel.ode`, eq. 15-17),
      singular where ``sin(gamma1) = sin(gamma2) = 0``.
    """
    full = FullModel(params)
    if name == "full":
        names = ("x", "y", "theta", "gamma1", "d1", "gamma2", "d2", *V_NAMES)
        return ControlModel("full", full.ode, names, full, None)
    if name == "reduced":
        red = ReducedModel(full)
        names = ("x", "y", "theta", "gamma1", "d1", "gamma2", "d2",
                 "gamma1dot", "d1dot", "gamma2dot", "d2dot", "p")
        return ControlModel("reduced", red.ode, names, full, red)
    raise ValueError(f"unknown model {name!r} (expected full or reduced)")

