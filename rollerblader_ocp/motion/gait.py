"""Sinusoidal gaits of eq. (23), one channel per driven coordinate, and the closed-form
quadratures of Section V."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.core.limits import MAX_MAGNITUDE
from rollerblader_ocp.core.quadrature import gauss_panels
from rollerblader_ocp.core.se2 import compose
from rollerblader_ocp.model.reduced import R_NAMES

MIN_CHANNEL_PERIOD = 1e-6
"""Shortest period a :class:`Channel` accepts [s] (files need one a simulation resolves)."""


@dataclass(frozen=True)
class Channel:
    """One shape channel of eq. (23): ``offset + amplitude * sin(2 pi t / period + phase)``.

    Raises
    ------
    InputError
        If a value is not a finite number of magnitude at most
        :data:`~rollerblader_ocp.core.limits.MAX_MAGNITUDE`, or ``period`` is shorter than
        :data:`MIN_CHANNEL_PERIOD` (a ``ValueError``).
    """

    offset: float
    amplitude: float
    period: float
    phase: float

    def __post_init__(self) -> None:
        for name in ("offset", "amplitude", "period", "phase"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"{name} must be a number, got {shown(value)}")
            try:
                value = float(value)
            except OverflowError:
                value = math.inf
            if not (math.isfinite(value) and abs(value) <= MAX_MAGNITUDE):
                raise InputError(f"{name} must be a finite number of magnitude <= "
                                 f"{MAX_MAGNITUDE:g}, got {shown(value)}")
            object.__setattr__(self, name, value)
        if self.period < MIN_CHANNEL_PERIOD:
            raise InputError(f"period must be >= {MIN_CHANNEL_PERIOD:g} s, got "
                             f"{shown(self.period)}")

    def expressions(self, t):
        """Return ``(value, rate, acceleration)`` at ``t`` (float, array or CasADi)."""
        w = 2.0 * math.pi / self.period
        if isinstance(t, ca.SX | ca.MX | ca.DM):
            sin, cos = ca.sin, ca.cos
        else:
            sin, cos = np.sin, np.cos
        arg = w * t + self.phase
        return (
            self.offset + self.amplitude * sin(arg),
            self.amplitude * w * cos(arg),
            -self.amplitude * w**2 * sin(arg),
        )


@dataclass(frozen=True)
class Gait:
    """A prescribed shape ``r(t)``: one :class:`Channel` of eq. (23) per driven coordinate.

    ``names`` are the driven joint coordinates in link order (every coordinate on the
    reduced route); the others are left to the route of the simulation.

    Raises
    ------
    InputError
        If the names and channels differ in number, a name repeats, or a channel is not a
        :class:`Channel`.
    """

    names: tuple[str, ...]
    channels: tuple[Channel, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "channels", tuple(self.channels))
        if len(self.names) != len(self.channels) or len(set(self.names)) != len(self.names):
            raise InputError("a gait needs one channel per driven joint coordinate, each once")
        for name, ch in zip(self.names, self.channels, strict=True):
            if not isinstance(ch, Channel):
                raise InputError(f"gait channel {name} must be a Channel, got {shown(ch)}")

    def channel(self, name: str) -> Channel:
        """The channel driving coordinate ``name``."""
        return self.channels[self.names.index(name)]

    def evaluate(self, t):
        """Return ``(r, rdot, rddot)`` at time(s) ``t``.

        Parameters
        ----------
        t : float, numpy.ndarray or CasADi symbol
            Time(s).  For an array of length n, each output has shape (n, nr); for a
            float, (nr,); for CasADi, column vectors.
        """
        parts = [c.expressions(t) for c in self.channels]
        if isinstance(t, ca.SX | ca.MX | ca.DM):
            return tuple(ca.vertcat(*[p[k] for p in parts]) if parts else ca.SX(0, 1)
                         for k in range(3))
        shape = np.shape(t)
        return tuple(np.stack([np.broadcast_to(np.asarray(p[k], dtype=float), shape)
                               for p in parts], axis=-1) if parts else np.zeros((*shape, 0))
                     for k in range(3))

    def symmetry(self, tol: float = 1e-12) -> str | None:
        """Classify a gait of the paper's coordinates :data:`R_NAMES`: ``"symmetric"``
        (eq. 18), ``"antisymmetric"`` (eq. 22) or None (also for any other coordinates)."""
        if self.names != R_NAMES:
            return None
        g1, d1, g2, d2 = self.channels
        same_timing = g1.period == g2.period and abs(g1.phase - g2.phase) <= tol
        if d1 == d2 and same_timing:
            if abs(g1.offset + g2.offset) <= tol and abs(g1.amplitude + g2.amplitude) <= tol:
                return "symmetric"
            if abs(g1.offset - g2.offset) <= tol and abs(g1.amplitude - g2.amplitude) <= tol:
                return "antisymmetric"
        return None


def closed_form_pose(
    gait: Gait, duration: float, b: float, g0: tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> tuple[float, float, float]:
    """Final pose of a symmetric or anti-symmetric gait started with p = 0.

    Parameters
    ----------
    gait : Gait
        A symmetric (eq. 18) or anti-symmetric (eq. 22) gait.
    duration : float
        Final time [s].
    b : float
        Leg-joint offset of the platform [m].
    g0 : tuple of float
        Initial pose ``(x, y, theta)``.

    Returns
    -------
    tuple of float
        ``(x, y, theta)`` at ``t = duration``.

    Raises
    ------
    ValueError
        If the gait is neither symmetric nor anti-symmetric.

    Notes
    -----
    With p = 0 the body velocity is ``xi = (-d1dot / sin(gamma1), 0, 0)`` for a
    symmetric gait and ``xi = (0, 0, -d1dot / (b sin(gamma1)))`` for an
    anti-symmetric one (Section V), so the pose follows from a scalar
    quadrature.  The integrand has removable singularities where
    ``sin(gamma1) = 0``; composite Gauss-Legendre nodes are interior and never hit
    them.
    """
    kind = gait.symmetry()
    if kind is None:
        raise InputError("closed form exists only for symmetric or anti-symmetric gaits")

    def rate(t: np.ndarray) -> np.ndarray:
        gamma1 = gait.channel("gamma1").expressions(t)[0]
        d1dot = gait.channel("d1").expressions(t)[1]
        return -d1dot / np.sin(gamma1)

    panels = max(64, int(math.ceil(64 * duration)))
    t, w = gauss_panels(0.0, duration, panels, order=20)
    integral = float(np.sum(w * rate(t)))
    x0, y0, th0 = g0
    if kind == "symmetric":
        return compose(g0, (integral, 0.0, 0.0))
    return (x0, y0, th0 + integral / b)


__all__ = ["Channel", "Gait", "R_NAMES", "closed_form_pose"]
