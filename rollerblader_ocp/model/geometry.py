"""The geometry of the reduced model over a 2-D slice of shape space.

Locomotion is read off a reduced model through its geometry: the nonholonomic connection
``A(r)`` of eq. (15) as vector fields over shape space, the constraint curvature of the
connection (what a small shape loop nets), and the momentum-building form ``sigma_rr`` of
eq. (16).  Everything here is restricted to a plane of shape space (a
:class:`ShapeSlice`: two of the four shape coordinates vary, the other two are fixed) and
computed from the CasADi expressions of
:class:`~rollerblader_ocp.model.reduced.ReducedModel`; derivatives are exact
(automatic differentiation), never finite differences.

Conventions (docs/geometry.md): the body velocity is ``xi = (v, w)`` with ``v = (xi_x,
xi_y)`` and ``w = xi_theta`` (eq. 5), the pose evolves by ``g' = g hat(xi)`` (the
reconstruction of :func:`rollerblader_ocp.core.se2.world_velocity`), and at ``p = 0`` eq. (15)
reads ``xi = omega_a adot + omega_b bdot`` with ``omega = -A`` restricted to the slice axes
``(a, b)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.core.layout import XI, R
from rollerblader_ocp.model.reduced import ReducedModel

DEFAULT_AXES = ("gamma1", "gamma2")
"""The default slice: the two leg angles."""

DEFAULT_SHAPE = {"gamma1": 0.5, "d1": 0.125, "gamma2": -0.4, "d2": 0.125}
"""Values of the fixed coordinates unless given: the paper's mean leg extension 0.125 m and a
regular pair of leg angles (the centre of the default small loop)."""

DEFAULT_RANGES = {"gamma": (-1.0, 1.0), "d": (0.08, 0.17)}
"""Default range of a leg-angle axis [rad] and of a leg-extension axis [m]."""

MAX_EXTENSION = 1.0
"""Longest leg extension a slice may reach [m] (the paper's legs are 0.1 to 0.15 m)."""

MIN_GRID = 5
"""Fewest grid points per slice axis."""

MASK_RADIUS = 0.08
"""Default radius [rad] of the masked neighbourhood of the singular set (docs/geometry.md)."""

MIN_MASK = 1e-6
"""Points this close [rad] to the singular set are masked whatever the mask radius (there
eq. 15 reads 0/0)."""

DEFINITE_TOL = 1e-9
"""Eigenvalues of the sigma block below this times its spectral radius count as zero."""

GROUP_NAMES = XI.names
"""The group directions, in the order of the field components."""

J = np.array([[0.0, -1.0], [1.0, 0.0]])
"""The rotation by +pi/2, ``hat(w) = w J`` for a rotation rate ``w``."""


# --------------------------------------------------------------------------- se(2)
def se2_bracket(xi_a, xi_b):
    """The Lie bracket of se(2) in body-velocity coordinates ``xi = (v_x, v_y, w)``.

    Parameters
    ----------
    xi_a, xi_b : array_like or casadi.SX
        Two elements of se(2), each ``(v_x, v_y, w)``; numpy arrays may carry more axes
        after the first (one element per column).

    Returns
    -------
    numpy.ndarray or casadi.SX
        ``[xi_a, xi_b] = (w_a J v_b - w_b J v_a, 0)``.

    Notes
    -----
    With ``hat(v, w) = [[w J, v], [0, 0]]`` and ``J = [[0, -1], [1, 0]]`` the matrix
    commutator ``hat(xi_a) hat(xi_b) - hat(xi_b) hat(xi_a)`` is
    ``[[0, w_a J v_b - w_b J v_a], [0, 0]]`` (``J`` commutes with itself).
    """
    if isinstance(xi_a, ca.SX | ca.MX | ca.DM) or isinstance(xi_b, ca.SX | ca.MX | ca.DM):
        va, wa, vb, wb = xi_a[0:2], xi_a[2], xi_b[0:2], xi_b[2]
        lin = wa * ca.mtimes(ca.DM(J), vb) - wb * ca.mtimes(ca.DM(J), va)
        return ca.vertcat(lin, 0.0)
    a, b = np.asarray(xi_a, dtype=float), np.asarray(xi_b, dtype=float)
    jvb = np.stack([-b[1], b[0]])
    jva = np.stack([-a[1], a[0]])
    return np.concatenate([a[2] * jvb - b[2] * jva, np.zeros_like(a[2:3])])


def se2_log(g) -> np.ndarray:
    """Exponential coordinates ``(v_x, v_y, w)`` of a pose ``g = (x, y, theta)``.

    Parameters
    ----------
    g : array_like
        One pose; ``|theta| < pi``.

    Returns
    -------
    numpy.ndarray
        The ``xi`` with ``exp(hat(xi)) = g``: ``w = theta`` and ``v = V(w)^{-1} (x, y)``.

    Notes
    -----
    ``exp(hat(v, w)) = (V(w) v, w)`` with ``V(w) = (sin w / w) I + ((1 - cos w) / w) J``;
    the series ``1 - w^2/6`` and ``w/2 - w^3/24`` are used for ``|w| < 1e-4``.
    """
    x, y, w = (float(v) for v in g)
    if abs(w) < 1e-4:
        s, c = 1.0 - w * w / 6.0, w / 2.0 - w**3 / 24.0
    else:
        s, c = math.sin(w) / w, (1.0 - math.cos(w)) / w
    V = s * np.eye(2) + c * J
    return np.concatenate([np.linalg.solve(V, [x, y]), [w]])


def singular_distance(gamma1, gamma2) -> np.ndarray:
    """Distance [rad] from ``(gamma1, gamma2)`` to the singular set ``sin gamma1 = sin gamma2 = 0``.

    Notes
    -----
    The singular set is ``{gamma1, gamma2 in pi Z}`` for every ``(d1, d2)``, so the
    Euclidean distance in shape space is ``hypot(dist(gamma1, pi Z), dist(gamma2, pi Z))``
    whatever the leg extensions.
    """
    def wrap(g):
        g = np.asarray(g, dtype=float)
        return np.abs(g - np.pi * np.round(g / np.pi))

    return np.hypot(wrap(gamma1), wrap(gamma2))


# --------------------------------------------------------------------------- the slice
def _number(value, what: str) -> float:
    ok = isinstance(value, int | float | np.floating | np.integer) and not isinstance(value, bool)
    if not ok or not math.isfinite(float(value)):
        raise InputError(f"{what}: expected a finite number, got {shown(value)}")
    return float(value)


def check_coordinate(name: str, value: float, what: str) -> None:
    """Refuse an unphysical shape coordinate: ``|gamma| < pi``, ``0 < d <= MAX_EXTENSION``.

    Raises
    ------
    InputError
        Naming ``what`` (the flag or key), the coordinate and the allowed range.
    """
    if name.startswith("gamma") and not abs(value) < math.pi:
        raise InputError(f"{what} {name} = {value:g}: a leg angle must satisfy "
                         "|gamma| < pi [rad]")
    if name.startswith("d") and not 0.0 < value <= MAX_EXTENSION:
        raise InputError(f"{what} {name} = {value:g}: a leg extension must be in "
                         f"(0, {MAX_EXTENSION:g}] m")


def default_range(name: str) -> tuple[float, float]:
    """:data:`DEFAULT_RANGES` of the shape coordinate ``name``."""
    return DEFAULT_RANGES["gamma" if name.startswith("gamma") else "d"]


def unit(name: str) -> str:
    """The unit of a shape coordinate: ``rad`` for a leg angle, ``m`` for an extension."""
    return "rad" if name.startswith("gamma") else "m"


@dataclass(frozen=True)
class ShapeSlice:
    """A plane of shape space sampled on a grid: two axes vary, two coordinates are fixed.

    Parameters
    ----------
    axes : tuple of str
        The two varying shape coordinates ``(a, b)``, names of
        :data:`~rollerblader_ocp.core.layout.R` (``gamma1``, ``d1``, ``gamma2``, ``d2``).
    fixed : tuple of float
        The full shape ``(gamma1, d1, gamma2, d2)`` whose two non-axis entries are the
        fixed values; the axis entries are ignored (see :meth:`shape`).
    ranges : tuple of (float, float)
        ``(lo, hi)`` of each axis, ``lo < hi``, within ``|gamma| < pi`` and
        ``0 < d <= MAX_EXTENSION``.
    grid : int
        Grid points per axis, at least :data:`MIN_GRID` (the upper bound is a
        :class:`~rollerblader_ocp.core.limits.Limits` entry, checked by the application).
    mask_radius : float
        Points closer than this [rad] to the singular set are masked, >= 0 (those within
        :data:`MIN_MASK` always are).

    Raises
    ------
    InputError
        An unknown or repeated axis, a non-finite or unphysical value, an empty range, a
        grid below :data:`MIN_GRID`, or a slice that lies on the singular set.
    """

    axes: tuple[str, str] = DEFAULT_AXES
    fixed: tuple[float, float, float, float] = tuple(DEFAULT_SHAPE[n] for n in R.names)
    ranges: tuple[tuple[float, float], tuple[float, float]] = (DEFAULT_RANGES["gamma"],
                                                               DEFAULT_RANGES["gamma"])
    grid: int = 61
    mask_radius: float = MASK_RADIUS

    def __post_init__(self) -> None:
        axes = tuple(self.axes)
        known = ", ".join(R.names)
        if len(axes) != 2:
            text = ",".join(axes) if all(isinstance(a, str) for a in axes) else axes
            raise InputError(f"axes {shown(text)}: expected two of {known}")
        for axis in axes:
            if axis not in R.names:
                raise InputError(f"axes {shown(axis)}: unknown shape coordinate (expected two "
                                 f"of {known})")
        if axes[0] == axes[1]:
            raise InputError(f"axes {axes[0]},{axes[1]}: the two axes must differ")
        if len(self.fixed) != len(R.names):
            raise InputError(f"fix: expected a full shape ({known}), got {shown(self.fixed)}")
        fixed = tuple(_number(v, f"fix {n}") for n, v in zip(R.names, self.fixed, strict=True))
        for name, value in zip(R.names, fixed, strict=True):
            if name not in axes:
                check_coordinate(name, value, "fix")
        if len(self.ranges) != 2:
            raise InputError(f"range: expected one (lo, hi) per axis, got {shown(self.ranges)}")
        ranges = tuple(_checked_range(a, rng) for a, rng in zip(axes, self.ranges, strict=True))
        grid = self.grid
        if isinstance(grid, bool) or not isinstance(grid, int | np.integer) or grid < MIN_GRID:
            raise InputError(f"grid {shown(grid)}: expected an integer >= {MIN_GRID}")
        radius = _number(self.mask_radius, "mask")
        if radius < 0.0:
            raise InputError(f"mask {radius:g}: expected a radius >= 0 [rad]")
        for key, value in (("axes", axes), ("fixed", fixed), ("ranges", ranges),
                           ("grid", int(grid)), ("mask_radius", radius)):
            object.__setattr__(self, key, value)
        if not any(a.startswith("gamma") for a in axes) and \
                float(singular_distance(fixed[0], fixed[2])) == 0.0:
            raise InputError(f"fix gamma1 = {fixed[0]:g}, gamma2 = {fixed[2]:g}: the whole "
                             "slice lies on the singular set sin(gamma1) = sin(gamma2) = 0")

    @property
    def index(self) -> tuple[int, int]:
        """Positions of the two axes in ``r``."""
        return R.names.index(self.axes[0]), R.names.index(self.axes[1])

    def shape(self, a, b) -> np.ndarray:
        """Shapes ``r`` (n, 4) of the slice points ``(a, b)`` (arrays of equal size)."""
        a, b = np.ravel(a), np.ravel(b)
        r = np.tile(np.asarray(self.fixed, dtype=float), (a.size, 1))
        ia, ib = self.index
        r[:, ia], r[:, ib] = a, b
        return r

    def project(self, r) -> tuple[np.ndarray, np.ndarray]:
        """The slice coordinates ``(a, b)`` of shapes ``r`` (n, 4) (the other two dropped)."""
        r = np.atleast_2d(np.asarray(r, dtype=float))
        ia, ib = self.index
        return r[:, ia], r[:, ib]

    def axis_values(self) -> tuple[np.ndarray, np.ndarray]:
        """The grid values of each axis."""
        (a0, a1), (b0, b1) = self.ranges
        return np.linspace(a0, a1, self.grid), np.linspace(b0, b1, self.grid)

    def distance_to_singular(self, a, b) -> np.ndarray:
        """Distance [rad] of the slice points ``(a, b)`` to the singular set, shaped as ``a``."""
        r = self.shape(a, b)
        return singular_distance(r[:, 0], r[:, 2]).reshape(np.shape(a))

    def fixed_values(self) -> dict[str, float]:
        """The two fixed coordinates by name."""
        return {n: v for n, v in zip(R.names, self.fixed, strict=True) if n not in self.axes}

    def singular_set(self) -> tuple[list[tuple[float, float]], list[tuple[int, float]]]:
        """Where the singular set meets the slice, inside its ranges.

        Returns
        -------
        tuple
            Points ``(a, b)`` (both leg angles on the axes) and lines ``(axis, value)``
            (``axis`` 0 for ``a = value``, 1 for ``b = value``: one leg angle on an axis,
            the other fixed at a multiple of pi).
        """
        ranges = dict(zip(self.axes, self.ranges, strict=True))
        multiples = {n: [k * math.pi for k in range(-1, 2) if lo <= k * math.pi <= hi]
                     for n, (lo, hi) in ranges.items()}
        if set(self.axes) == {"gamma1", "gamma2"}:
            return [(a, b) for a in multiples[self.axes[0]] for b in multiples[self.axes[1]]], []
        lines = []
        for axis, name in enumerate(self.axes):
            if name.startswith("gamma"):
                other = self.fixed_values()["gamma2" if name == "gamma1" else "gamma1"]
                if float(singular_distance(other, 0.0)) == 0.0:
                    lines += [(axis, v) for v in multiples[name]]
        return [], lines


def _checked_range(axis: str, rng) -> tuple[float, float]:
    if len(rng) != 2:
        raise InputError(f"range {axis}: expected lo:hi, got {shown(rng)}")
    lo, hi = (_number(v, f"range {axis}") for v in rng)
    if not lo < hi:
        raise InputError(f"range {axis} = {lo:g}:{hi:g}: expected lo < hi")
    for value in (lo, hi):
        check_coordinate(axis, value, "range")
    return lo, hi


@dataclass(frozen=True, eq=False)
class ShapePath:
    """A named shape path ``r(t)`` (a gait or a saved result), to draw over a slice.

    Attributes
    ----------
    name : str
        Legend label.
    r : (n, 4) array
        Shapes ``(gamma1, d1, gamma2, d2)``, finite.
    source : str
        Where it came from (a problem file or a result directory).
    """

    name: str
    r: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        r = np.atleast_2d(np.asarray(self.r, dtype=float))
        if r.ndim != 2 or r.shape[1] != len(R.names) or r.shape[0] < 1:
            raise InputError(f"{self.source or self.name}: a shape path needs rows of "
                             f"{', '.join(R.names)}, got an array of shape {r.shape}")
        if not np.isfinite(r).all():
            raise InputError(f"{self.source or self.name}: the shape columns must be finite")
        object.__setattr__(self, "r", r)


# --------------------------------------------------------------------------- fields
class SliceGeometry:
    """The connection, its curvature and ``sigma_rr`` restricted to the axes of a slice.

    Parameters
    ----------
    reduced : ReducedModel
        The reduced model (its symbolic ``A`` and ``sigma_rr``).
    axes : tuple of str
        The slice axes ``(a, b)``.

    Notes
    -----
    With ``omega = -A`` (3 x 4) and ``omega_a``, ``omega_b`` its columns of the two axes,
    a motion inside the slice at ``p = 0`` has ``xi = omega_a adot + omega_b bdot``.  A
    small counterclockwise loop ``c`` in the ``(a, b)`` plane (enclosing the region ``D``)
    nets the pose ``g = exp(hat(z))`` with, by the Magnus expansion of ``g' = g hat(xi)``,

    .. math::

        z = \\oint_c \\omega + \\tfrac12 \\iint_{t_1 < t_2} [\\xi(t_1), \\xi(t_2)]
            \\,dt_1\\,dt_2 + O(\\epsilon^3)
          = \\iint_D F \\,da\\,db + O(\\epsilon^3),

    .. math::

        F = \\partial_a \\omega_b - \\partial_b \\omega_a + [\\omega_a, \\omega_b],

    the first term by Stokes' theorem, the second because the double integral of
    ``adot(t1) bdot(t2) - bdot(t1) adot(t2)`` over ``t1 < t2`` is twice the enclosed area.
    The bracket is :func:`se2_bracket`; the sign (earlier velocity on the left) is that of
    a right-multiplied (body-velocity) reconstruction ``g' = g hat(xi)``.  ``F`` is the
    constraint curvature ("height function"), one component per group direction;
    ``d_omega = partial_a omega_b - partial_b omega_a`` is its exterior-derivative part.
    Both derivatives are CasADi Jacobians of the symbolic connection.
    """

    def __init__(self, reduced: ReducedModel, axes: tuple[str, str] = DEFAULT_AXES) -> None:
        self.reduced = reduced
        self.axes = tuple(axes)
        ia, ib = (R.names.index(a) for a in self.axes)
        r = reduced.r
        omega = -reduced.A
        self.omega_a, self.omega_b = omega[:, ia], omega[:, ib]
        self.d_omega = (ca.jacobian(self.omega_b, r)[:, ia]
                        - ca.jacobian(self.omega_a, r)[:, ib])
        self.bracket = se2_bracket(self.omega_a, self.omega_b)
        self.F = self.d_omega + self.bracket
        sigma = reduced.sigma_rr
        self.sigma_ab = ca.vertcat(ca.horzcat(sigma[ia, ia], sigma[ia, ib]),
                                   ca.horzcat(sigma[ib, ia], sigma[ib, ib]))

    @cached_property
    def forms(self) -> ca.Function:
        """``(r) -> (omega_a, omega_b)``: the connection's columns of the two axes, negated."""
        return ca.Function("slice_connection", [self.reduced.r], [self.omega_a, self.omega_b],
                           ["r"], ["omega_a", "omega_b"])

    @cached_property
    def curvature(self) -> ca.Function:
        """``(r) -> (F, d_omega, bracket)``: the constraint curvature and its two parts."""
        return ca.Function("slice_curvature", [self.reduced.r],
                           [self.F, self.d_omega, self.bracket],
                           ["r"], ["F", "d_omega", "bracket"])

    @cached_property
    def sigma_block(self) -> ca.Function:
        """``(r) -> sigma_ab``: the 2 x 2 block of ``sigma_rr`` on the slice axes."""
        return ca.Function("slice_sigma", [self.reduced.r], [self.sigma_ab], ["r"],
                           ["sigma_ab"])


def definiteness(blocks: np.ndarray, tol: float = DEFINITE_TOL) -> np.ndarray:
    """Sign class of symmetric 2 x 2 matrices: +1 positive definite, -1 negative, 0 otherwise.

    Parameters
    ----------
    blocks : (n, 2, 2) array
        Symmetric matrices.
    tol : float
        Relative size below which an eigenvalue counts as zero (semi-definite counts 0).

    Returns
    -------
    (n,) numpy.ndarray
        ``+1`` if both eigenvalues are > 0, ``-1`` if both are < 0, ``0`` (indefinite or
        singular) otherwise.
    """
    eig = np.linalg.eigvalsh(np.asarray(blocks, dtype=float))
    scale = np.max(np.abs(eig), axis=-1, keepdims=True)
    big = np.abs(eig) > tol * np.where(scale > 0, scale, 1.0)
    pos = np.all((eig > 0) & big, axis=-1)
    neg = np.all((eig < 0) & big, axis=-1)
    return pos.astype(float) - neg.astype(float)


@dataclass(frozen=True, eq=False)
class GeometryField:
    """The sampled fields of a :class:`ShapeSlice`, on its ``grid x grid`` points.

    Every array is indexed ``[..., j, i]`` with ``i`` along axis a and ``j`` along axis b
    (rows are b, as an image); masked points hold NaN.

    Attributes
    ----------
    slice : ShapeSlice
        What was sampled.
    a, b : (grid,) arrays
        The axis values.
    omega_a, omega_b : (3, grid, grid) arrays
        ``-A_{k,a}``, ``-A_{k,b}`` for ``k`` = ``xi_x, xi_y, xi_theta``: the kinematic body
        velocity per unit velocity along each axis.
    F, d_omega, bracket : (3, grid, grid) arrays
        The constraint curvature and its exterior-derivative and bracket parts.
    sigma : (2, 2, grid, grid) array
        The block of ``sigma_rr`` on the two axes.
    mask : (grid, grid) bool array
        True where the point is within ``slice.mask_radius`` (and at least
        :data:`MIN_MASK`) of the singular set.
    distance : (grid, grid) array
        The distance [rad] to the singular set.
    """

    slice: ShapeSlice
    a: np.ndarray
    b: np.ndarray
    omega_a: np.ndarray
    omega_b: np.ndarray
    F: np.ndarray
    d_omega: np.ndarray
    bracket: np.ndarray
    sigma: np.ndarray
    mask: np.ndarray
    distance: np.ndarray

    @property
    def sigma_trace(self) -> np.ndarray:
        """``sigma_aa + sigma_bb`` on the grid."""
        return self.sigma[0, 0] + self.sigma[1, 1]

    @property
    def sigma_sign(self) -> np.ndarray:
        """:func:`definiteness` of the sigma block on the grid (NaN where masked)."""
        blocks = np.moveaxis(np.nan_to_num(self.sigma), (0, 1), (-2, -1))
        undefined = self.mask | ~np.isfinite(self.sigma).all(axis=(0, 1))
        return np.where(undefined, np.nan, definiteness(blocks))

    def magnitude(self, k: int) -> np.ndarray:
        """``|(omega_a[k], omega_b[k])|``, the length of the connection field of direction k."""
        return np.hypot(self.omega_a[k], self.omega_b[k])

    def as_dict(self) -> dict:
        """JSON-ready fields (NaN as null, 10 significant digits; see docs/geometry.md)."""
        sl = self.slice
        per_k = {name: k for k, name in enumerate(GROUP_NAMES)}
        return {
            "axes": list(sl.axes), "units": {n: unit(n) for n in sl.axes},
            "fixed": sl.fixed_values(), "grid": sl.grid, "indexing": "[j][i]: j along b, i along a",
            "a": _json_grid(self.a), "b": _json_grid(self.b),
            "mask_radius": sl.mask_radius, "mask": self.mask.tolist(),
            "connection": {n: {"a": _json_grid(self.omega_a[k]), "b": _json_grid(self.omega_b[k])}
                           for n, k in per_k.items()},
            "curvature": {n: _json_grid(self.F[k]) for n, k in per_k.items()},
            "bracket": {n: _json_grid(self.bracket[k]) for n, k in per_k.items()},
            "sigma": {"aa": _json_grid(self.sigma[0, 0]), "ab": _json_grid(self.sigma[0, 1]),
                      "bb": _json_grid(self.sigma[1, 1])},
            "sigma_trace": _json_grid(self.sigma_trace),
            "sigma_sign": _json_grid(self.sigma_sign),
        }


def _json_grid(values: np.ndarray) -> list:
    """Nested lists of ``values`` to 10 significant digits, NaN as None."""
    values = np.asarray(values, dtype=float)
    if values.ndim == 0:
        return None if np.isnan(values) else float(f"{float(values):.10g}")
    return [_json_grid(v) for v in values]


def _mapped(fn: ca.Function, r: np.ndarray) -> list[np.ndarray]:
    """Each output of ``fn`` at the shapes ``r`` (n, 4), as ``(rows, cols * n)`` arrays."""
    out = fn.map(r.shape[0])(r.T)
    return [np.asarray(o, dtype=float) for o in (out if isinstance(out, tuple) else (out,))]


def sample(geometry: SliceGeometry, shape_slice: ShapeSlice) -> GeometryField:
    """Evaluate the connection, the curvature and ``sigma_rr`` on the grid of a slice.

    Parameters
    ----------
    geometry : SliceGeometry
        Built on the slice's axes.
    shape_slice : ShapeSlice
        Where to sample.

    Returns
    -------
    GeometryField
        Masked points (within ``mask_radius`` of the singular set, where ``A`` is
        unbounded) are never evaluated and hold NaN.

    Raises
    ------
    InputError
        If ``geometry`` was built on other axes.
    """
    if tuple(geometry.axes) != tuple(shape_slice.axes):
        raise InputError(f"geometry on axes {geometry.axes} cannot sample a slice on "
                         f"{shape_slice.axes}")
    a, b = shape_slice.axis_values()
    aa, bb = np.meshgrid(a, b)  # [j, i]: rows along b
    n = shape_slice.grid
    distance = shape_slice.distance_to_singular(aa, bb)
    mask = distance < max(shape_slice.mask_radius, MIN_MASK)
    keep = np.flatnonzero(~mask.ravel())
    r = shape_slice.shape(aa.ravel()[keep], bb.ravel()[keep])

    def on_grid(values: np.ndarray) -> np.ndarray:  # (rows, len(keep)) -> (rows, n, n)
        out = np.full((values.shape[0], n * n), np.nan)
        out[:, keep] = values
        return out.reshape(-1, n, n)

    if keep.size:
        forms = _mapped(geometry.forms, r)
        curv = _mapped(geometry.curvature, r)
        blocks = _mapped(geometry.sigma_block, r)[0].reshape(2, keep.size, 2).transpose(0, 2, 1)
    else:
        forms, curv = [np.zeros((3, 0))] * 2, [np.zeros((3, 0))] * 3
        blocks = np.zeros((2, 2, 0))
    sigma = on_grid(blocks.reshape(4, -1)).reshape(2, 2, n, n)
    return GeometryField(shape_slice, a, b, *(on_grid(v) for v in (*forms, *curv)), sigma,
                         mask, distance)

__all__ = [
    "DEFAULT_AXES", "DEFAULT_RANGES", "DEFAULT_SHAPE", "GROUP_NAMES", "MASK_RADIUS",
    "MAX_EXTENSION", "MIN_GRID", "MIN_MASK", "GeometryField", "ShapePath", "ShapeSlice",
    "SliceGeometry",
    "check_coordinate", "default_range", "definiteness", "sample", "se2_bracket", "se2_log",
    "singular_distance", "unit",
]
