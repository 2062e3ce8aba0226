"""What a small closed loop of the shape nets: kinematically, by its curvature, and dynamically.

A :class:`ShapeLoop` is an ellipse in the plane of a
:class:`~rollerblader_ocp.model.geometry.ShapeSlice`, traversed once counterclockwise
with a smooth time law.  Three routes give the net pose (as exponential coordinates
``z = log(g(T))``, :func:`~rollerblader_ocp.model.geometry.se2_log`):

* :func:`kinematic_holonomy`: the reconstruction ``g' = g hat(xi)`` with
  ``xi = -A(r) rdot`` (eq. 15 with the momentum held at ``p = 0``), by CVODES;
* :func:`curvature_flux`: ``iint F da db`` over the enclosed ellipse (polar
  Gauss-Legendre quadrature), equal to the kinematic holonomy up to ``O(eps^3)``;
* :func:`driven_holonomy`: the reduced dynamics with the shape prescribed
  (:attr:`~rollerblader_ocp.model.reduced.ReducedModel.driven_ode`, eq. 15, 16 and 5)
  from rest ``p = 0``, so that the momentum builds up by eq. (16).

:func:`momentum_leading_order` is the ``O(eps^2)`` closed form of what the momentum adds
(docs/geometry.md).  A kinematic model (three contacts, no momentum) has no driven route of
its own: its driven holonomy is the kinematic one and the momentum adds nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import ComputationError, InputError, shown
from rollerblader_ocp.core.integrators import cvodes
from rollerblader_ocp.core.layout import XI
from rollerblader_ocp.core.quadrature import gauss_panels
from rollerblader_ocp.model.geometry import (
    MIN_GRID,
    ConnectionModel,
    ShapeSlice,
    SliceGeometry,
    se2_log,
)
from rollerblader_ocp.model.reduced import ReducedModel

TIME_LAWS = ("smooth", "uniform")
"""``smooth``: ``s = 2 pi (tau - sin(2 pi tau) / (2 pi))``, at rest at both ends;
``uniform``: ``s = 2 pi tau`` (``tau = t / T``)."""

INTEGRATION_TOL = 1e-12
"""CVODES relative and absolute tolerance of the loop integrations."""

FLUX_NODES = (24, 48)
"""Gauss-Legendre nodes in the radius and trapezoidal nodes in the angle of the flux."""


@dataclass(frozen=True)
class ShapeLoop:
    """An ellipse in a slice plane, ``a = a0 + rho_a cos s``, ``b = b0 + rho_b sin s``.

    Parameters
    ----------
    shape_slice : ShapeSlice
        The plane (its axes and fixed coordinates; its grid is not used).
    centre : tuple of float
        ``(a0, b0)``.
    radii : tuple of float
        ``(rho_a, rho_b)``, nonzero, in the units of each axis; the loop runs
        counterclockwise when ``rho_a rho_b > 0`` and clockwise otherwise.
    period : float
        Time of one traversal ``T`` [s].
    time_law : str
        One of :data:`TIME_LAWS`: how the phase ``s`` runs from 0 to ``2 pi``.

    Raises
    ------
    InputError
        A radius that is zero or not finite, a period that is not a finite number > 0, an
        unknown time law, or an ellipse that leaves the physical shapes or comes within the
        slice's ``mask_radius`` of the singular set.
    """

    shape_slice: ShapeSlice
    centre: tuple[float, float]
    radii: tuple[float, float]
    period: float = 1.0
    time_law: str = "smooth"

    def __post_init__(self) -> None:
        values = (*self.centre, *self.radii, self.period)
        if len(values) != 5 or not all(isinstance(v, int | float) and not isinstance(v, bool)
                                       and math.isfinite(v) for v in values):
            raise InputError(f"loop {shown(values)}: expected a finite centre (a0, b0), radii "
                             "(rho_a, rho_b) and period")
        if 0.0 in self.radii or self.period <= 0.0:
            raise InputError(f"loop {shown(values)}: the radii must be nonzero and the period "
                             "> 0")
        if self.time_law not in TIME_LAWS:
            raise InputError(f"loop time law {shown(self.time_law)}: expected one of "
                             f"{', '.join(TIME_LAWS)}")
        for key in ("centre", "radii"):
            object.__setattr__(self, key, tuple(float(v) for v in getattr(self, key)))
        object.__setattr__(self, "period", float(self.period))
        where = f"loop {self.centre[0]:g},{self.centre[1]:g},{self.radii[0]:g},{self.radii[1]:g}"
        try:
            replace(self.shape_slice, ranges=self._bounding_box(), grid=MIN_GRID, mask_radius=0.0)
        except InputError as exc:
            raise InputError(f"{where}: leaves the physical shapes ({exc})") from None
        s = np.linspace(0.0, 2.0 * math.pi, 721)
        a, b = (np.asarray(v, dtype=float) for v in self.points(s))
        (a0, b0) = self.centre
        near = min(float(np.min(self.shape_slice.distance_to_singular(
            a0 + f * (a - a0), b0 + f * (b - b0)))) for f in np.linspace(0.0, 1.0, 41))
        if near < max(self.shape_slice.mask_radius, 1e-3):  # the disc, not only its rim
            sl = self.shape_slice
            masked = (f" (closer than --mask {sl.mask_radius:g})"
                      if near >= 1e-3 else "")
            raise InputError(f"{where}: encloses or comes within {near:.3g}{masked} of the "
                             f"{sl.space.robot}'s singular set "
                             f"{sl.singular.describe(sl.axes)}, where the connection is "
                             "undefined; choose another centre or smaller radii")

    def _bounding_box(self) -> tuple[tuple[float, float], tuple[float, float]]:
        (a0, b0), (ra, rb) = self.centre, (abs(v) for v in self.radii)
        return (a0 - ra, a0 + ra), (b0 - rb, b0 + rb)

    @property
    def area(self) -> float:
        """The signed enclosed area ``pi rho_a rho_b`` (negative when clockwise)."""
        return math.pi * self.radii[0] * self.radii[1]

    def points(self, s) -> tuple[np.ndarray, np.ndarray]:
        """Slice coordinates ``(a, b)`` at the phases ``s``."""
        (a0, b0), (ra, rb) = self.centre, self.radii
        s = np.asarray(s, dtype=float)
        return a0 + ra * np.cos(s), b0 + rb * np.sin(s)

    def phase(self, t):
        """``(s, sdot)`` at time ``t`` (float, array or CasADi), by the time law."""
        w = 2.0 * math.pi / self.period
        sin, cos = (ca.sin, ca.cos) if isinstance(t, ca.SX | ca.MX) else (np.sin, np.cos)
        if self.time_law == "uniform":
            return w * t, w + 0.0 * t
        return w * t - sin(w * t), w * (1.0 - cos(w * t))

    def shape(self, t):
        """``(r, rdot)`` at a CasADi time ``t``: the full shape on the ellipse and its rate."""
        s, sdot = self.phase(t)
        (a0, b0), (ra, rb) = self.centre, self.radii
        ia, ib = self.shape_slice.index
        r = [ca.SX(v) for v in self.shape_slice.fixed]
        rdot = [ca.SX(0.0) for _ in r]
        r[ia], r[ib] = a0 + ra * ca.cos(s), b0 + rb * ca.sin(s)
        rdot[ia], rdot[ib] = -ra * ca.sin(s) * sdot, rb * ca.cos(s) * sdot
        return ca.vertcat(*r), ca.vertcat(*rdot)


@dataclass(frozen=True)
class LoopMotion:
    """The end of one traversal started at the identity.

    Attributes
    ----------
    pose : tuple of float
        ``g(T) = (x, y, theta)`` [m, m, rad].
    z : tuple of float
        Its exponential coordinates ``log g(T)`` (:func:`se2_log`).
    p : float
        The generalized momentum at ``T`` (0 for the kinematic route).
    """

    pose: tuple[float, float, float]
    z: tuple[float, float, float]
    p: float


def _integrate(rhs: ca.SX, t: ca.SX, x: ca.SX, period: float, size: int) -> np.ndarray:
    dae = {"x": x, "t": t, "ode": rhs}
    F = cvodes("loop", dae, period, INTEGRATION_TOL, 200000)
    try:
        xf = np.asarray(F(x0=ca.DM.zeros(size))["xf"], dtype=float).ravel()
    except RuntimeError as exc:
        raise ComputationError(f"the loop integration failed ({exc})") from None
    if not np.isfinite(xf).all():
        raise ComputationError("the loop integration did not stay finite")
    return xf


def kinematic_holonomy(reduced: ConnectionModel, loop: ShapeLoop) -> LoopMotion:
    """One traversal with the momentum held at ``p = 0``: ``g' = g hat(-A(r) rdot)``.

    Returns
    -------
    LoopMotion
        Pose from the identity, its exponential coordinates and ``p = 0``.

    Raises
    ------
    ComputationError
        CVODES failed or the pose is not finite.

    Notes
    -----
    ``xi = ReducedModel.body_velocity(r, rdot, 0)`` (eq. 15 with ``p = 0``) and
    ``gdot = ReducedModel.reconstruction(g, xi)`` (eq. 5 inverted), tolerance
    :data:`INTEGRATION_TOL`.
    """
    t, g = ca.SX.sym("t"), ca.SX.sym("g", 3)
    r, rdot = loop.shape(t)
    if isinstance(reduced, ReducedModel):
        gdot = reduced.reconstruction(g, reduced.body_velocity(r, rdot, 0.0))
    else:  # the kinematic model: xi = -A(r) rdot, eq. (5)
        gdot = reduced.driven_ode(g, r, rdot)[0]
    pose = _integrate(gdot, t, g, loop.period, 3)
    return LoopMotion(tuple(pose), tuple(se2_log(pose)), 0.0)


def driven_holonomy(reduced: ConnectionModel, loop: ShapeLoop) -> LoopMotion:
    """One traversal of the reduced dynamics with the shape prescribed, from ``p = 0``.

    Notes
    -----
    ``z = (x, y, theta, p)`` by :attr:`ReducedModel.driven_ode`: ``xi = -A rdot +
    I~^{-1} p`` (eq. 15), ``pdot = 1/2 rdot^T sigma_rr rdot + p sigma_pr rdot`` (eq. 16;
    with the dissipation terms when the model has ``c_roll > 0``) and eq. (5), from
    ``(g, p) = (e, 0)``, tolerance :data:`INTEGRATION_TOL`.
    """
    if not isinstance(reduced, ReducedModel):
        return kinematic_holonomy(reduced, loop)  # no momentum to build up
    t, z = ca.SX.sym("t"), ca.SX.sym("z", 4)
    r, rdot = loop.shape(t)
    out = _integrate(reduced.driven_ode(z, r, rdot), t, z, loop.period, 4)
    return LoopMotion(tuple(out[:3]), tuple(se2_log(out[:3])), float(out[3]))


def curvature_flux(geometry: SliceGeometry, loop: ShapeLoop,
                   nodes: tuple[int, int] = FLUX_NODES) -> np.ndarray:
    """``iint_D F da db`` over the ellipse of ``loop`` (3 components).

    Notes
    -----
    In the coordinates ``a = a0 + rho_a u cos phi``, ``b = b0 + rho_b u sin phi`` the
    area element is ``rho_a rho_b u du dphi``; Gauss-Legendre in ``u`` on ``[0, 1]`` and
    the trapezoidal rule in the periodic ``phi`` converge spectrally for the smooth ``F``.
    """
    nu, nphi = nodes
    u, wu = gauss_panels(0.0, 1.0, 1, nu)
    phi = 2.0 * math.pi * np.arange(nphi) / nphi
    uu, pp = np.meshgrid(u, phi)
    (a0, b0), (ra, rb) = loop.centre, loop.radii
    a, b = a0 + ra * uu * np.cos(pp), b0 + rb * uu * np.sin(pp)
    r = loop.shape_slice.shape(a, b)
    F = np.asarray(geometry.curvature.map(r.shape[0])(r.T)[0], dtype=float)
    weights = (ra * rb * uu * wu[None, :] * (2.0 * math.pi / nphi)).ravel()
    return F @ weights


def momentum_leading_order(reduced: ConnectionModel, loop: ShapeLoop,
                           nodes: int = 400) -> tuple[float, np.ndarray]:
    """The ``O(eps^2)`` momentum of one traversal and the displacement it adds.

    Returns
    -------
    tuple
        ``p(T)`` and ``I~^{-1}(r0) int_0^T p dt`` with ``p(t) = 1/2 int_0^t rdot^T
        sigma_rr(r0) rdot`` (``r0`` the centre): the leading terms as ``eps -> 0`` of the
        momentum at the end and of the difference driven minus kinematic holonomy.

    Notes
    -----
    ``p = O(eps^2)`` while ``rdot = O(eps)``, so ``p sigma_pr rdot`` and the variation of
    ``sigma_rr`` and ``I~^{-1}`` over the loop only enter at ``O(eps^3)``.
    """
    if not isinstance(reduced, ReducedModel):
        return 0.0, np.zeros(3)  # a kinematic model has no momentum
    t = np.linspace(0.0, loop.period, nodes + 1)
    s, sdot = loop.phase(t)
    ia, ib = loop.shape_slice.index
    r0 = loop.shape_slice.shape(*(np.atleast_1d(c) for c in loop.centre))[0]
    rdot = np.zeros((len(t), len(loop.shape_slice.fixed)))
    rdot[:, ia] = -loop.radii[0] * np.sin(s) * sdot
    rdot[:, ib] = loop.radii[1] * np.cos(s) * sdot
    sigma = np.asarray(reduced.sigma(r0)[0], dtype=float)
    pdot = 0.5 * np.einsum("ni,ij,nj->n", rdot, sigma, rdot)
    p = np.concatenate([[0.0], np.cumsum(0.5 * (pdot[1:] + pdot[:-1]) * np.diff(t))])
    impulse = float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t)))
    inv = np.asarray(reduced.inverse_locked_inertia(r0), dtype=float).ravel()
    return float(p[-1]), inv * impulse


@dataclass(frozen=True)
class LoopCheck:
    """The three routes around one loop, and how the momentum changes the outcome.

    Attributes
    ----------
    loop : ShapeLoop
        The loop (counterclockwise, smooth time law, from rest).
    kinematic, flux : (3,) arrays
        :func:`kinematic_holonomy` (exponential coordinates) and :func:`curvature_flux`.
    driven : LoopMotion
        :func:`driven_holonomy` of the loop.
    slower : LoopMotion
        The same loop traversed in twice the time.
    uniform : tuple of LoopMotion
        Kinematic and driven holonomy with the uniform time law.
    reversed : tuple of LoopMotion
        Kinematic and driven holonomy of the loop run clockwise.
    leading : tuple
        :func:`momentum_leading_order` of the loop.
    """

    loop: ShapeLoop
    kinematic: np.ndarray
    flux: np.ndarray
    driven: LoopMotion
    slower: LoopMotion
    uniform: tuple[LoopMotion, LoopMotion]
    reversed: tuple[LoopMotion, LoopMotion]
    leading: tuple[float, np.ndarray]

    @property
    def momentum_effect(self) -> np.ndarray:
        """Driven minus kinematic holonomy (exponential coordinates)."""
        return np.asarray(self.driven.z) - self.kinematic

    def as_dict(self) -> dict:
        """JSON-ready numbers, keyed by group direction (see docs/geometry.md)."""
        loop, names = self.loop, XI.names

        def by_name(values) -> dict[str, float | None]:  # a ratio 0/0 is null
            return {n: float(v) if math.isfinite(v) else None
                    for n, v in zip(names, values, strict=True)}

        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = self.momentum_effect / self.kinematic
            ratio_uniform = (np.subtract(self.uniform[1].z, self.uniform[0].z)
                             / np.asarray(self.uniform[0].z))
        axes = loop.shape_slice.axes
        return {
            "centre": dict(zip(axes, loop.centre, strict=True)),
            "radii": dict(zip(axes, loop.radii, strict=True)),
            "period_s": loop.period, "time_law": loop.time_law, "area": loop.area,
            "kinematic": by_name(self.kinematic),
            "curvature_flux": by_name(self.flux),
            "flux_relative_error": float(np.linalg.norm(self.kinematic - self.flux)
                                         / np.linalg.norm(self.flux)),
            "driven": by_name(self.driven.z), "p_end": self.driven.p,
            "momentum_effect": by_name(self.momentum_effect),
            "momentum_effect_ratio": by_name(ratio),
            "leading_order": {"p_end": self.leading[0],
                              "momentum_effect": by_name(self.leading[1])},
            "twice_the_period": {"driven": by_name(self.slower.z),
                                 "p_end_times_2": 2.0 * self.slower.p,
                                 "max_difference": float(np.max(np.abs(
                                     np.subtract(self.slower.z, self.driven.z))))},
            "uniform_time_law": {"kinematic": by_name(self.uniform[0].z),
                                 "driven": by_name(self.uniform[1].z),
                                 "p_end": self.uniform[1].p,
                                 "momentum_effect_ratio": by_name(ratio_uniform)},
            "clockwise": {"kinematic": by_name(self.reversed[0].z),
                          "driven": by_name(self.reversed[1].z),
                          "momentum_effect": by_name(np.subtract(self.reversed[1].z,
                                                                 self.reversed[0].z))},
        }


def check_loop(reduced: ConnectionModel, geometry: SliceGeometry, loop: ShapeLoop) -> LoopCheck:
    """Every route around ``loop`` and its variants (slower, uniform time law, clockwise).

    Raises
    ------
    ComputationError
        An integration failed.
    """
    slower = replace(loop, period=2.0 * loop.period)
    uniform = replace(loop, time_law="uniform")
    clockwise = replace(loop, radii=(loop.radii[0], -loop.radii[1]))
    kinematic = kinematic_holonomy(reduced, loop)
    return LoopCheck(
        loop, np.asarray(kinematic.z), curvature_flux(geometry, loop),
        driven_holonomy(reduced, loop), driven_holonomy(reduced, slower),
        (kinematic_holonomy(reduced, uniform), driven_holonomy(reduced, uniform)),
        (kinematic_holonomy(reduced, clockwise), driven_holonomy(reduced, clockwise)),
        momentum_leading_order(reduced, loop))


__all__ = ["FLUX_NODES", "TIME_LAWS", "LoopCheck", "LoopMotion", "ShapeLoop", "check_loop",
           "curvature_flux", "driven_holonomy", "kinematic_holonomy", "momentum_leading_order"]
