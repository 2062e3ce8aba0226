"""One trajectory type for simulations, optimal motions, verification and figures.

A :class:`Trajectory` holds what was computed (times, ``q``, ``qdot`` and the inputs, if
any) and the model it belongs to.  Everything else (the body velocity, the momentum,
skate positions, constraint forces, power, energy, the robot's drawing geometry) is
derived through the model's CasADi Functions, so that no caller re-implements them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from rollerblader_ocp.core import se2
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.model.lagrangian import ConstrainedLagrangian
from rollerblader_ocp.model.reduced import ReducedModel

TIME_TOL = 1e-9
"""Relative tolerance on the ends of the time grid for :meth:`Trajectory.sample`."""


def _mapped(fn, n: int, *args) -> list[np.ndarray]:
    """Evaluate a CasADi Function on ``n`` columns; each output as an (n, ...) numpy array."""
    out = fn.map(n)(*args)
    out = out if isinstance(out, tuple) else (out,)
    return [np.asarray(o, dtype=float) for o in out]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A motion of the ROLLERBLADER on a time grid.

    Parameters
    ----------
    t : (n,) array
        Strictly increasing times [s], n >= 2.
    q, qdot : (n, nq) arrays
        Configuration and velocity, in the order of the model's ``layout`` (the paper's
        robot: :data:`rollerblader_ocp.core.layout.Q`).
    u : (n - 1, 4) array or None
        Inputs ``(tau_gamma1, f_d1, tau_gamma2, f_d2)``, constant on ``[t_k, t_k+1)``;
        None for a driven-shape motion (the paper's Section V).
    model : ConstrainedLagrangian
        The model the motion belongs to (parameters and Functions).

    Raises
    ------
    InputError
        If the arrays have inconsistent shapes or the times do not increase.
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    u: np.ndarray | None
    model: ConstrainedLagrangian

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).ravel()
        n = len(t)
        q, qdot = np.asarray(self.q, dtype=float), np.asarray(self.qdot, dtype=float)
        if n < 2 or np.any(~(np.diff(t) > 0.0)):
            raise InputError("a trajectory needs at least 2 strictly increasing times")
        nq, nu = len(self.model.layout), self.model.u.numel()
        for name, arr in (("q", q), ("qdot", qdot)):
            if arr.shape != (n, nq):
                raise InputError(f"trajectory {name} has shape {arr.shape}, expected {(n, nq)}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "qdot", qdot)
        if self.u is not None:
            u = np.asarray(self.u, dtype=float)
            if u.shape != (n - 1, nu):
                raise InputError(f"trajectory u has shape {u.shape}, expected {(n - 1, nu)}")
            object.__setattr__(self, "u", u)

    # ------------------------------------------------------------------ coordinates
    @property
    def n(self) -> int:
        """Number of grid points."""
        return len(self.t)

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def pose(self) -> np.ndarray:
        """``g = (x, y, theta)``, (n, 3)."""
        return self.model.layout.take(self.q, "pose")

    @property
    def shape(self) -> np.ndarray:
        """``r`` (the paper's ``(gamma1, d1, gamma2, d2)``), (n, nr)."""
        return self.model.layout.take(self.q, "shape")

    @property
    def shape_rate(self) -> np.ndarray:
        """``rdot``, (n, nr)."""
        return self.model.layout.take(self.qdot, "shape")

    @property
    def is_finite(self) -> bool:
        """Whether every number of the trajectory is finite."""
        arrays = [self.t, self.q, self.qdot] + ([self.u] if self.u is not None else [])
        return all(bool(np.isfinite(a).all()) for a in arrays)

    def final(self) -> dict[str, float]:
        """Final time and pose."""
        x, y, theta = (float(v) for v in self.pose[-1])
        return {"t": float(self.t[-1]), "x": x, "y": y, "theta": theta}

    def inputs_at_nodes(self) -> np.ndarray:
        """``u`` at every node, (n, 4): the last node repeats the last input.

        Raises
        ------
        InputError
            For a driven-shape motion, which has no inputs.
        """
        if self.u is None:
            raise InputError("this trajectory has no inputs (the shape is driven directly)")
        return np.vstack([self.u, self.u[-1:]])

    # ------------------------------------------------------------------ derived (model)
    @cached_property
    def reduced(self) -> ReducedModel:
        """The reduced model of :attr:`model` (built on first use)."""
        return ReducedModel(self.model)

    def xi(self) -> np.ndarray:
        """Body velocity ``xi`` (eq. 5), (n, 3); finite on the singular set too."""
        return se2.body_velocity(self.pose, self.model.layout.take(self.qdot, "pose"))

    def p(self) -> np.ndarray:
        """Generalized momentum ``p = (dL/dqdot) . xi_Q`` (eq. 13), (n,)."""
        return _mapped(self.reduced.momentum, self.n, self.q.T, self.qdot.T)[0].ravel()

    def kinetic_energy(self) -> np.ndarray:
        """Kinetic energy ``L(q, qdot)`` (eq. 2), (n,)."""
        return _mapped(self.model.lagrangian, self.n, self.q.T, self.qdot.T)[0].ravel()

    def constraint_residual(self) -> np.ndarray:
        """``|W(q) qdot|_inf`` at every node (eq. 6-7), (n,)."""
        W = _mapped(self.model.constraint_forms, self.n, self.q.T)[0]
        W = W.reshape(self.model.nk, self.model.nq, self.n, order="F")
        return np.max(np.abs(np.einsum("ijk,kj->ki", W, self.qdot)), axis=1)

    def skate_positions(self) -> tuple[np.ndarray, ...]:
        """Contact positions (the paper's ``(s1, s2)``), each (n, 2)."""
        fn = getattr(self.model, "skate_positions", None) or self.model.contact_positions
        return tuple(s.T for s in _mapped(fn, self.n, self.q.T))

    def power(self) -> np.ndarray:
        """Input power ``u . (S qdot)`` (the paper's ``u . rdot``) at the left end of each
        interval, (n - 1,)."""
        u = self.inputs_at_nodes()[:-1]
        S = np.asarray(ca.DM(self.model.S), dtype=float)
        return np.einsum("ij,ij->i", u, self.qdot[:-1] @ S.T)

    def dissipated_power(self) -> np.ndarray:
        """Power taken by rolling resistance, ``c_roll sum_i (sdot_i . e_i)^2`` >= 0, (n,).

        Notes
        -----
        Power balance: ``dT/dt = u . rdot - D`` (zero for the frictionless model).
        """
        return _mapped(self.model.rolling_resistance, self.n, self.q.T, self.qdot.T)[1].ravel()

    def constraint_forces(self) -> np.ndarray:
        """Lateral skate forces ``lambda`` [N] (KKT dynamics) at each interval's left node.

        Returns
        -------
        numpy.ndarray
            (n - 1, 2): the ground's force on skate i along its unit normal
            ``(-sin(theta + gamma_i), cos(theta + gamma_i))``.
        """
        u = self.inputs_at_nodes()[:-1]
        m = self.n - 1
        _, lam = _mapped(self.model.kkt_dynamics, m, self.q[:-1].T, self.qdot[:-1].T, u.T)
        return lam.T

    def sample(self, times) -> np.ndarray:
        """Configurations at ``times``, linear between grid points, (len(times), 7).

        Raises
        ------
        InputError
            If an instant lies outside ``[t[0], t[-1]]``.
        """
        times = np.atleast_1d(np.asarray(times, dtype=float))
        t0, t1 = float(self.t[0]), float(self.t[-1])
        tol = TIME_TOL * max(1.0, abs(t1))
        if np.any(~np.isfinite(times)) or np.any(times < t0 - tol) or np.any(times > t1 + tol):
            raise InputError(f"sample times must lie in [{t0}, {t1}]")
        times = np.clip(times, t0, t1)
        return np.column_stack([np.interp(times, self.t, self.q[:, k])
                                for k in range(self.q.shape[1])])

    def geometry(self, q: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The robot's drawing geometry at ``q`` (default: every grid point), from the model.

        Returns
        -------
        dict
            Arrays of shape (n, 2) keyed ``centre``, ``heading``, ``lateral``, ``joint1``,
            ``joint2``, ``tip1``, ``tip2`` (the skate positions), ``roll1``, ``roll2``
            (rolling directions); see :attr:`FullModel.drawing_geometry`.
        """
        q = self.q if q is None else np.atleast_2d(np.asarray(q, dtype=float))
        return robot_geometry(self.model, q)


def robot_geometry(model: ConstrainedLagrangian, q: np.ndarray) -> dict[str, np.ndarray]:
    """:attr:`FullModel.drawing_geometry` evaluated on the rows of ``q`` (n, 7)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    fn = model.drawing_geometry
    values = _mapped(fn, len(q), q.T)
    return {fn.name_out(k): v.T for k, v in enumerate(values)}


__all__ = ["Trajectory", "robot_geometry"]
