"""Sinusoidal gaits of eq. (23) and the closed-form quadratures of Section V."""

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
    """A shape trajectory ``r(t) = (gamma1, d1, gamma2, d2)(t)`` built from eq. (23).

    Raises
    ------
    InputError
        If a channel is not a :class:`Channel`, a leg extension can reach 0
        (``offset - |amplitude| <= 0``) or a leg angle can reach +-pi
        (``|offset| + |amplitude| >= pi``).
    """

    gamma1: Channel
    d1: Channel
    gamma2: Channel
    d2: Channel

    def __post_init__(self) -> None:
        for name, ch in zip(R_NAMES, self.channels, strict=True):
            if not isinstance(ch, Channel):
                raise InputError(f"gait channel {name} must be a Channel, got {shown(ch)}")
            reach = abs(ch.amplitude)
            if name.startswith("d") and not ch.offset - reach > 0.0:
                raise InputError(f"gait channel {name}: offset - |amplitude| must be > 0 (a "
                                 f"leg extension), got {ch.offset:g} - {reach:g}")
            if name.startswith("gamma") and not abs(ch.offset) + reach < math.pi:
                raise InputError(f"gait channel {name}: |offset| + |amplitude| must be < pi, "
                                 f"got {abs(ch.offset):g} + {reach:g}")

    @property
    def channels(self) -> tuple[Channel, Channel, Channel, Channel]:
        """The four channels in the order of ``R_NAMES``."""
        return (self.gamma1, self.d1, self.gamma2, self.d2)

    def evaluate(self, t):
        """Return ``(r, rdot, rddot)`` at time(s) ``t``.

        Parameters
        ----------
        t : float, numpy.ndarray or CasADi symbol
            Time(s).  For an array of length n, each output has shape (n, 4).

        Returns
        -------
        tuple
            Shape, shape velocity and shape acceleration.
        """
        parts = [c.expressions(t) for c in self.channels]
        if isinstance(t, ca.SX | ca.MX | ca.DM):
            return tuple(ca.vertcat(*[p[k] for p in parts]) for k in range(3))
        return tuple(np.stack([np.asarray(p[k], dtype=float) for p in parts], axis=-1)
                     for k in range(3))

    def symmetry(self, tol: float = 1e-12) -> str | None:
        """Classify the gait: ``"symmetric"`` (eq. 18), ``"antisymmetric"`` (eq. 22) or None."""
        same_d = self.d1 == self.d2
        g1, g2 = self.gamma1, self.gamma2
        same_timing = g1.period == g2.period and abs(g1.phase - g2.phase) <= tol
        if same_d and same_timing:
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
        gamma1 = gait.gamma1.expressions(t)[0]
        d1dot = gait.d1.expressions(t)[1]
        return -d1dot / np.sin(gamma1)

    panels = max(64, int(math.ceil(64 * duration)))
    t, w = gauss_panels(0.0, duration, panels, order=20)
    integral = float(np.sum(w * rate(t)))
    x0, y0, th0 = g0
    if kind == "symmetric":
        return compose(g0, (integral, 0.0, 0.0))
    return (x0, y0, th0 + integral / b)


__all__ = ["Channel", "Gait", "R_NAMES", "closed_form_pose"]
