"""The geometry of the reduced (or kinematic) model over a 2-D slice of shape space.

Locomotion is read off a reduced model through its geometry: the nonholonomic connection
``A(r)`` of eq. (15) as vector fields over shape space, the constraint curvature of the
connection (what a small shape loop nets), and the momentum-building form ``sigma_rr`` of
eq. (16).  Everything here is restricted to a plane of shape space (a
:class:`ShapeSlice`: two of a robot's shape coordinates vary, the others are fixed) and
computed from the CasADi expressions of
:class:`~rollerblader_ocp.model.reduced.ReducedModel`; derivatives are exact
(automatic differentiation), never finite differences.

Conventions (docs/geometry.md): the body velocity is ``xi = (v, w)`` with ``v = (xi_x,
xi_y)`` and ``w = xi_theta`` (eq. 5), the pose evolves by ``g' = g hat(xi)`` (the
reconstruction of :func:`rollerblader_ocp.core.se2.world_velocity`), and at ``p = 0`` eq. (15)
reads ``xi = omega_a adot + omega_b bdot`` with ``omega = -A`` restricted to the slice axes
``(a, b)``.  Any robot with a reduced model (a constrained fiber of dimension 1) and at least
two shape coordinates has this geometry (:func:`shape_space`); so has a robot with a
kinematic model of three contacts (a generic fiber of dimension 0: the kinematic snake),
``xi = -A(r) rdot`` with no momentum and no ``sigma_rr`` (its fields are NaN).  The singular
set is found from the model (:func:`find_singular_set`), never written down per robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.core.layout import XI
from rollerblader_ocp.model.kinematic import KinematicModel
from rollerblader_ocp.model.reduced import ReducedModel
from rollerblader_ocp.model.velocities import sample_shapes
from rollerblader_ocp.robot.description import check_coordinate, coordinate_domain

RANGE_MARGIN = 0.125
"""A default range is the joint bounds widened by this fraction of their width on each side."""

MIN_GRID = 5
"""Fewest grid points per slice axis."""

MASK_RADIUS = 0.08
"""Default radius of the masked neighbourhood of the singular set, in the slice's own
coordinates (rad for angles; docs/geometry.md)."""

MAX_MASK = 1e6
"""Largest ``--mask`` radius (the magnitude bound of every number; a radius beyond the
slice masks all of it, and the small loop is then refused naming ``--mask``)."""

MIN_MASK = 1e-6
"""Points this close to the singular set are masked whatever the mask radius (there
eq. 15 reads 0/0)."""

DEFINITE_TOL = 1e-9
"""Eigenvalues of the sigma block below this times its spectral radius count as zero."""

SINGULAR_TOL = 1e-10
"""``|xi_Q|`` below this times its typical size over the joint bounds counts as zero."""

SEARCH_SAMPLES = (41, 201)
"""Fewest and most samples per axis of the search for the singular set."""

GROUP_NAMES = XI.names
"""The group directions, in the order of the field components."""

ConnectionModel = ReducedModel | KinematicModel
"""A model with a connection over shape space: the reduced model (``xi = -A rdot + I~^-1 p``)
or the kinematic model of three contacts (``xi = -A rdot``)."""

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


# --------------------------------------------------------------------------- shape space
def _number(value, what: str) -> float:
    ok = isinstance(value, int | float | np.floating | np.integer) and not isinstance(value, bool)
    if not ok or not math.isfinite(float(value)):
        raise InputError(f"{what}: expected a finite number, got {shown(value)}")
    return float(value)


def shape_names(reduced: ConnectionModel) -> tuple[str, ...]:
    """The reduced model's shape coordinates ``r``, by the names of its model's layout."""
    names = reduced.full.layout.names
    return tuple(names[i] for i in reduced.full.shape_index)


@dataclass(frozen=True)
class ShapeSpace:
    """A robot's shape coordinates as the geometry sees them: names, units, bounds, defaults.

    Attributes
    ----------
    robot : str
        The robot's name.
    names : tuple of str
        The shape coordinates ``r`` (the description's joint coordinates, in link order).
    units : tuple of str
        ``rad`` (revolute joint) or ``m`` (prismatic joint) of each.
    bounds : tuple of (float, float)
        The joint bounds.
    defaults : tuple of float
        The value each coordinate takes when fixed: the description's ``[geometry] shape``,
        else the middle of its joint bounds.
    axes : tuple of str
        The default slice axes (:func:`shape_space` says how they are chosen).
    """

    robot: str
    names: tuple[str, ...]
    units: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    defaults: tuple[float, ...]
    axes: tuple[str, str]

    def unit(self, name: str) -> str:
        """The unit of the coordinate ``name``."""
        return self.units[self.names.index(name)]

    def kind(self, name: str) -> str:
        """The joint kind of ``name``: ``revolute`` or ``prismatic``."""
        return "revolute" if self.unit(name) == "rad" else "prismatic"

    def check(self, name: str, value: float, what: str) -> None:
        """Refuse a value outside the physical shapes (:func:`check_coordinate`).

        Raises
        ------
        InputError
            Naming ``what`` (the flag or key), the coordinate and the allowed range.
        """
        check_coordinate(name, self.kind(name), self.bounds[self.names.index(name)][0],
                         value, what)

    def domain(self, name: str) -> tuple[float, float]:
        """The physical shapes of ``name`` (:func:`coordinate_domain`)."""
        return coordinate_domain(self.kind(name), self.bounds[self.names.index(name)][0])

    def default_range(self, name: str) -> tuple[float, float]:
        """The joint bounds widened by :data:`RANGE_MARGIN` of their width on each side (an
        end that would leave the physical shapes stays at the bound)."""
        lo, hi = self.bounds[self.names.index(name)]
        margin = (hi - lo) * RANGE_MARGIN
        dlo, dhi = self.domain(name)
        wide_lo, wide_hi = lo - margin, hi + margin
        return (wide_lo if wide_lo > dlo else lo), (wide_hi if wide_hi < dhi else hi)

    def default(self, name: str) -> float:
        """The default value of ``name``."""
        return self.defaults[self.names.index(name)]


def shape_space(reduced: ConnectionModel) -> ShapeSpace:
    """The :class:`ShapeSpace` of a reduced model built from a robot description.

    Notes
    -----
    The default axes are the description's ``[geometry] axes`` or else chosen from the
    model: first the coordinates on which the constrained fiber ``xi_Q`` (hence the
    singular set) depends, then those on which the connection ``A`` depends, then the rest,
    each group in link order; the first two.  A dependence counts where the derivative,
    times the joint range, exceeds 1e-9 of the quantity's size over a sample of the bounds.

    Raises
    ------
    InputError
        The model has no description or fewer than two shape coordinates.
    """
    robot = getattr(reduced.full, "robot", None)
    names = shape_names(reduced)
    if robot is None or tuple(robot.coordinates) != names:
        raise InputError("the geometry needs a model built from a robot description")
    if len(names) < 2:
        raise InputError(f"robot {robot.name!r} has one shape coordinate ({names[0]}); a "
                         "slice of shape space needs two")
    units = tuple("rad" if lk.joint.kind == "revolute" else "m" for lk in robot.links)
    bounds = tuple((float(lo), float(hi)) for lo, hi in (lk.joint.bounds for lk in robot.links))
    given = dict(robot.geometry.shape)
    defaults = tuple(given[n] if n in given else 0.5 * (lo + hi)
                     for n, (lo, hi) in zip(names, bounds, strict=True))
    axes = tuple(robot.geometry.axes) or _model_axes(reduced, names, bounds)
    return ShapeSpace(robot.name, names, units, bounds, defaults, axes)


def _model_axes(reduced: ConnectionModel, names, bounds) -> tuple[str, str]:
    """The two coordinates the fiber (then the connection) depends on most directly."""
    r = reduced.r
    widths = np.array([hi - lo for lo, hi in bounds])
    samples = sample_shapes(list(bounds), 24)
    groups = []
    for expr in (reduced.singular_form, reduced.A):
        fn = ca.Function("dep", [r], [ca.vec(expr), ca.jacobian(ca.vec(expr), r)])
        size, slope = 0.0, np.zeros(len(names))
        for point in samples:
            value, jac = (np.asarray(v, dtype=float) for v in fn(point))
            size = max(size, float(np.max(np.abs(value))))
            slope = np.maximum(slope, np.max(np.abs(jac), axis=0) * widths)
        groups.append([n for n, s in zip(names, slope, strict=True) if s > 1e-9 * size])
    order = [*groups[0], *(n for n in groups[1] if n not in groups[0])]
    order += [n for n in names if n not in order]
    return order[0], order[1]


# --------------------------------------------------------------------------- the singular set
@dataclass(frozen=True, eq=False)
class SingularSet:
    """Where the reduced model's singular set meets a slice, as found from the model.

    Attributes
    ----------
    points : (n, 2) array
        Isolated singular points ``(a, b)``.
    curves : tuple of (m, 2) arrays
        Singular curves as polylines (where the set meets the slice along a line).
    """

    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    curves: tuple[np.ndarray, ...] = ()

    @property
    def empty(self) -> bool:
        """Whether the slice misses the singular set."""
        return len(self.points) == 0 and not self.curves

    def distance(self, a, b) -> np.ndarray:
        """Euclidean distance of the slice points ``(a, b)`` to the set, in the slice's own
        coordinates, shaped as ``a`` (infinite where the set is empty)."""
        a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
        x, y = a.ravel(), b.ravel()
        best = np.full(x.size, np.inf)
        for pa, pb in self.points:
            best = np.minimum(best, np.hypot(x - pa, y - pb))
        for curve in self.curves:
            for k in range(0, len(curve) - 1, 64):  # segments in chunks
                p1 = curve[k + 1:k + 65]
                p0 = curve[k:k + len(p1)]
                d = p1 - p0
                length2 = np.maximum(np.sum(d * d, axis=1), 1e-300)
                t = ((x[:, None] - p0[:, 0]) * d[:, 0] + (y[:, None] - p0[:, 1]) * d[:, 1]) \
                    / length2
                t = np.clip(t, 0.0, 1.0)
                dist = np.hypot(x[:, None] - p0[:, 0] - t * d[:, 0],
                                y[:, None] - p0[:, 1] - t * d[:, 1])
                best = np.minimum(best, dist.min(axis=1))
        return best.reshape(a.shape)

    def describe(self, axes: tuple[str, str]) -> str:
        """The set in words, for messages: its points, or where its curves run."""
        def pair(p) -> str:
            return f"({p[0]:.4g}, {p[1]:.4g})"
        parts = [pair(p) for p in self.points[:4]]
        if len(self.points) > 4:
            parts.append(f"{len(self.points) - 4} more")
        parts += [f"a curve from {pair(c[0])} to {pair(c[-1])}" for c in self.curves[:2]]
        where = ", ".join(parts) if parts else "nowhere in the slice"
        return f"at ({axes[0]}, {axes[1]}) = {where}" if parts else where

    def as_dict(self) -> dict:
        """JSON-ready: the points and each curve's ends and vertex count."""
        return {"points": [[float(a), float(b)] for a, b in self.points],
                "curves": [{"from": [float(v) for v in c[0]], "to": [float(v) for v in c[-1]],
                            "vertices": len(c)} for c in self.curves]}


def _search_box(shape_slice: ShapeSlice, widen: float) -> np.ndarray:
    """The slice's ranges widened by ``widen`` (in each axis's units), kept physical."""
    box = []
    for name, (lo, hi) in zip(shape_slice.axes, shape_slice.ranges, strict=True):
        dlo, dhi = shape_slice.space.domain(name)
        span = dhi - dlo
        box.append((max(lo - widen, dlo + 1e-9 * span), min(hi + widen, dhi - 1e-9 * span)))
    return np.array(box)


def singularity_scale(reduced: ConnectionModel, space: ShapeSpace) -> float:
    """The typical size of ``|xi_Q|`` over the joint bounds (the median of a sample)."""
    values = [float(reduced.singularity_measure(r)) for r in sample_shapes(list(space.bounds), 32)]
    return float(np.median(values)) or 1.0


def find_singular_set(reduced: ConnectionModel, shape_slice: ShapeSlice,
                      box: np.ndarray | None = None) -> SingularSet:
    """Locate the reduced model's singular set in a slice, from the model.

    Parameters
    ----------
    reduced : ReducedModel
        The model; its constrained fiber generator ``xi_Q(r)`` (the cross product of the two
        contacts' constraints on the body, :attr:`ReducedModel.a_e`).
    shape_slice : ShapeSlice
        The slice (its axes, fixed values and ranges).
    box : (2, 2) array, optional
        Where to search; default the ranges widened by the mask radius.

    Returns
    -------
    SingularSet
        Its points and curves in the box.

    Raises
    ------
    InputError
        The whole slice lies on the singular set.

    Notes
    -----
    Eq. (15) solves ``Omega(r) xi = (0, 0, p) - Psi(r) rdot`` with ``Omega`` the two
    constraint rows on the body and the momentum row ``(M_gg xi_Q)^T``;
    ``det Omega = +-xi_Q^T M_gg xi_Q`` (the locked inertia ``I~``), which vanishes exactly
    where ``xi_Q = 0``: where the two constraints on the body are parallel, the rank of
    their group block drops to 1 and the fiber becomes two-dimensional.  The search
    samples ``|xi_Q|`` over the box, refines every local minimum by Gauss-Newton on the
    three components of ``xi_Q`` in the two axis coordinates, keeps the zeros (``|xi_Q|``
    below :data:`SINGULAR_TOL` of its typical size), and classifies each by the rank of
    the 3 x 2 Jacobian: rank 2 an isolated point, rank 1 a curve, followed by
    predictor-corrector continuation along the Jacobian's null direction.
    """
    ia, ib = (shape_slice.space.names.index(n) for n in shape_slice.axes)
    r = reduced.r
    form = reduced.singular_form
    fn = ca.Function("singular_slice", [r], [form, ca.jacobian(form, r)[:, [ia, ib]]])
    box = _search_box(shape_slice, shape_slice.mask_radius) if box is None else np.asarray(box)
    widths = box[:, 1] - box[:, 0]
    scale = singularity_scale(reduced, shape_slice.space)
    n = int(np.clip(2 * (shape_slice.grid - 1) + 1, *SEARCH_SAMPLES))
    a, b = np.linspace(*box[0], n), np.linspace(*box[1], n)
    aa, bb = np.meshgrid(a, b)
    values = _mapped(fn, shape_slice.shape(aa.ravel(), bb.ravel()))[0]
    measure = np.sqrt(np.sum(values * values, axis=0)).reshape(n, n)
    if float(measure.max()) <= SINGULAR_TOL * scale:
        fixed = ", ".join(f"{k} = {v:g}" for k, v in shape_slice.fixed_values().items())
        raise InputError(f"fix {fixed}: the whole slice lies on the model's singular set (the "
                         "contacts' constraints on the body lose rank there)")
    padded = np.pad(measure, 1, constant_values=np.inf)
    neighbours = np.stack([padded[1 + dj:n + 1 + dj, 1 + di:n + 1 + di]
                           for dj in (-1, 0, 1) for di in (-1, 0, 1) if dj or di])
    minima = np.argwhere((measure <= neighbours.min(axis=0)) & (measure < 0.1 * scale))
    order = np.argsort(measure[minima[:, 0], minima[:, 1]])[:200]

    def evaluate(z):
        out = fn(shape_slice.shape(z[0:1], z[1:2])[0])
        return np.asarray(out[0], dtype=float).ravel(), np.asarray(out[1], dtype=float)

    def refine(z, normal=None):
        for _ in range(40):
            value, jac = evaluate(z)
            if normal is not None:  # along one line only (the corrector of the continuation)
                jn = jac @ normal
                step = -normal * float(jn @ value) / max(float(jn @ jn), 1e-300)
            else:
                step = np.linalg.lstsq(jac, -value, rcond=None)[0]
            z = z + step
            if np.all(np.abs(step) <= 1e-15 * widths):
                break
        value, jac = evaluate(z)
        return z, float(np.linalg.norm(value)), jac

    inside = (box[:, 0] - 1e-9 * widths, box[:, 1] + 1e-9 * widths)
    points, curves = [], []
    h = 0.5 / (n - 1)
    for j, i in minima[order]:
        z, size, jac = refine(np.array([a[i], b[j]]))
        if size > SINGULAR_TOL * scale or np.any(z < inside[0]) or np.any(z > inside[1]):
            continue
        u = (z - box[:, 0]) / widths
        if any(np.max(np.abs(u - (p - box[:, 0]) / widths)) < 1e-6 for p in points) or any(
                np.min(np.max(np.abs((c - box[:, 0]) / widths - u), axis=1)) < 2 * h
                for c in curves):
            continue
        sv = np.linalg.svd(jac * widths, compute_uv=False)
        if sv[0] == 0.0 or (sv.size > 1 and sv[1] > 1e-6 * sv[0]):  # a scalar form: a curve
            points.append(z)
        else:
            curves.append(_trace(z, evaluate, refine, box, h, scale))
    return SingularSet(np.array(points).reshape(-1, 2), tuple(curves))


def _trace(z0, evaluate, refine, box, h, scale) -> np.ndarray:
    """Follow a singular curve through ``z0`` both ways until it leaves the box."""
    widths = box[:, 1] - box[:, 0]
    halves = []
    for sign in (1.0, -1.0):
        z, path, previous = z0, [], None
        for _ in range(int(8.0 / h)):
            _, jac = evaluate(z)
            tangent = np.linalg.svd(jac * widths)[2][-1]  # in box units
            if previous is not None and tangent @ previous < 0:
                tangent = -tangent
            elif previous is None:
                tangent = sign * tangent
            previous = tangent
            guess = z + h * tangent * widths
            normal = np.array([-tangent[1], tangent[0]]) * widths
            z_new, size, _ = refine(guess, normal)
            if size > SINGULAR_TOL * scale:
                break
            z = z_new
            path.append(z)
            if np.any(z < box[:, 0]) or np.any(z > box[:, 1]):
                break
            if len(path) > 4 and np.max(np.abs((z - z0) / widths)) < h:
                break  # closed
        halves.append(path)
    return np.array([*halves[1][::-1], z0, *halves[0]])


# --------------------------------------------------------------------------- the slice
@dataclass(frozen=True)
class ShapeSlice:
    """A plane of shape space sampled on a grid: two axes vary, the other coordinates are fixed.

    Parameters
    ----------
    space : ShapeSpace
        The robot's shape coordinates (:func:`shape_space`).
    axes : tuple of str, optional
        The two varying shape coordinates ``(a, b)``; default ``space.axes``.
    fixed : tuple of float, optional
        A full shape (in ``space.names`` order) whose non-axis entries are the fixed values;
        the axis entries are ignored (see :meth:`shape`).  Default ``space.defaults``.
    ranges : tuple of (float, float), optional
        ``(lo, hi)`` of each axis, ``lo < hi``, within the physical shapes
        (:meth:`ShapeSpace.check`); default :meth:`ShapeSpace.default_range`.
    grid : int
        Grid points per axis, at least :data:`MIN_GRID` (the upper bound is a
        :class:`~rollerblader_ocp.core.limits.Limits` entry, checked by the application).
    mask_radius : float
        Points closer than this to the singular set (in the slice's own coordinates) are
        masked, >= 0 (those within :data:`MIN_MASK` always are).
    singular : SingularSet, optional
        Where the singular set meets the slice (:meth:`located`); None until located.

    Raises
    ------
    InputError
        An unknown or repeated axis, a non-finite or unphysical value, an empty range, a
        grid below :data:`MIN_GRID`.
    """

    space: ShapeSpace
    axes: tuple[str, str] | None = None
    fixed: tuple[float, ...] | None = None
    ranges: tuple[tuple[float, float], tuple[float, float]] | None = None
    grid: int = 61
    mask_radius: float = MASK_RADIUS
    singular: SingularSet | None = None

    def __post_init__(self) -> None:
        space = self.space
        names = space.names
        axes = tuple(space.axes if self.axes is None else self.axes)
        known = ", ".join(names)
        if len(axes) != 2:
            text = ",".join(axes) if all(isinstance(a, str) for a in axes) else axes
            raise InputError(f"axes {shown(text)}: expected two of {known}")
        for axis in axes:
            if axis not in names:
                raise InputError(f"axes {shown(axis)}: unknown shape coordinate of "
                                 f"{space.robot} (expected two of {known})")
        if axes[0] == axes[1]:
            raise InputError(f"axes {axes[0]},{axes[1]}: the two axes must differ")
        given = space.defaults if self.fixed is None else tuple(self.fixed)
        if len(given) != len(names):
            raise InputError(f"fix: expected a full shape ({known}), got {shown(self.fixed)}")
        fixed = tuple(_number(v, f"fix {n}") for n, v in zip(names, given, strict=True))
        for name, value in zip(names, fixed, strict=True):
            if name not in axes:
                space.check(name, value, "fix")
        spans = (tuple(space.default_range(a) for a in axes) if self.ranges is None
                 else tuple(self.ranges))
        if len(spans) != 2:
            raise InputError(f"range: expected one (lo, hi) per axis, got {shown(self.ranges)}")
        ranges = tuple(_checked_range(space, a, rng) for a, rng in zip(axes, spans, strict=True))
        grid = self.grid
        if isinstance(grid, bool) or not isinstance(grid, int | np.integer) or grid < MIN_GRID:
            raise InputError(f"grid {shown(grid)}: expected an integer >= {MIN_GRID}")
        radius = _number(self.mask_radius, "mask")
        if not 0.0 <= radius <= MAX_MASK:
            raise InputError(f"mask {radius:g}: expected a radius from 0 to {MAX_MASK:g}")
        for key, value in (("axes", axes), ("fixed", fixed), ("ranges", ranges),
                           ("grid", int(grid)), ("mask_radius", radius)):
            object.__setattr__(self, key, value)

    @property
    def index(self) -> tuple[int, int]:
        """Positions of the two axes in ``r``."""
        return self.space.names.index(self.axes[0]), self.space.names.index(self.axes[1])

    def located(self, reduced: ConnectionModel) -> ShapeSlice:
        """This slice with its :class:`SingularSet` found from ``reduced``
        (:func:`find_singular_set`)."""
        return replace(self, singular=find_singular_set(reduced, self))

    def shape(self, a, b) -> np.ndarray:
        """Shapes ``r`` (n, nr) of the slice points ``(a, b)`` (arrays of equal size)."""
        a, b = np.ravel(a), np.ravel(b)
        r = np.tile(np.asarray(self.fixed, dtype=float), (a.size, 1))
        ia, ib = self.index
        r[:, ia], r[:, ib] = a, b
        return r

    def project(self, r) -> tuple[np.ndarray, np.ndarray]:
        """The slice coordinates ``(a, b)`` of shapes ``r`` (n, nr) (the others dropped)."""
        r = np.atleast_2d(np.asarray(r, dtype=float))
        ia, ib = self.index
        return r[:, ia], r[:, ib]

    def axis_values(self) -> tuple[np.ndarray, np.ndarray]:
        """The grid values of each axis."""
        (a0, a1), (b0, b1) = self.ranges
        return np.linspace(a0, a1, self.grid), np.linspace(b0, b1, self.grid)

    def distance_to_singular(self, a, b) -> np.ndarray:
        """Distance of the slice points ``(a, b)`` to the singular set, shaped as ``a``.

        Raises
        ------
        ValueError
            The slice has not been :meth:`located`.
        """
        if self.singular is None:
            raise ValueError("the slice's singular set has not been located (ShapeSlice.located)")
        return self.singular.distance(a, b)

    def fixed_values(self) -> dict[str, float]:
        """The fixed coordinates by name."""
        return {n: v for n, v in zip(self.space.names, self.fixed, strict=True)
                if n not in self.axes}


def _checked_range(space: ShapeSpace, axis: str, rng) -> tuple[float, float]:
    if len(rng) != 2:
        raise InputError(f"range {axis}: expected lo:hi, got {shown(rng)}")
    lo, hi = (_number(v, f"range {axis}") for v in rng)
    if not lo < hi:
        raise InputError(f"range {axis} = {lo:g}:{hi:g}: expected lo < hi")
    for value in (lo, hi):
        space.check(axis, value, "range")
    return lo, hi


def show_singular_set(reduced: ConnectionModel, shape_slice: ShapeSlice,
                      free: tuple[bool, bool] = (True, True)) -> ShapeSlice:
    """Widen default ranges so that the slice shows its singular set, then locate it.

    Parameters
    ----------
    free : tuple of bool
        Which axes kept their default range (a range the user gave is never changed).

    Notes
    -----
    The singular set is searched in the joint bounds widened by their width on each side;
    a free axis whose range misses part of what is found there is widened to reach it
    plus :data:`RANGE_MARGIN` of the joint bounds' width, rounded outwards to a tenth of
    that width, and kept physical.
    """
    space = shape_slice.space
    wide = []
    for name in shape_slice.axes:
        lo, hi = space.bounds[space.names.index(name)]
        dlo, dhi = space.domain(name)
        span = dhi - dlo
        wide.append((max(lo - (hi - lo), dlo + 1e-9 * span),
                     min(hi + (hi - lo), dhi - 1e-9 * span)))
    found = find_singular_set(reduced, shape_slice, np.array(wide))
    parts = [found.points, *found.curves]
    ranges = list(shape_slice.ranges)
    if any(len(p) for p in parts) and any(free):
        every = np.concatenate([p for p in parts if len(p)])
        for k, name in enumerate(shape_slice.axes):
            if not free[k]:
                continue
            lo, hi = ranges[k]
            blo, bhi = space.bounds[space.names.index(name)]
            margin = RANGE_MARGIN * (bhi - blo)
            step = 10.0 ** math.floor(math.log10((bhi - blo) / 10))
            dlo, dhi = space.domain(name)
            need_lo = math.floor((every[:, k].min() - margin) / step) * step
            need_hi = math.ceil((every[:, k].max() + margin) / step) * step
            new_lo = lo if need_lo >= lo or need_lo <= dlo else round(need_lo, 12)
            new_hi = hi if need_hi <= hi or need_hi >= dhi else round(need_hi, 12)
            ranges[k] = (new_lo, new_hi)
    widened = replace(shape_slice, ranges=tuple(ranges))
    return widened.located(reduced)


@dataclass(frozen=True, eq=False)
class ShapePath:
    """A named shape path ``r(t)`` (a gait or a saved result), to draw over a slice.

    Attributes
    ----------
    name : str
        Legend label.
    r : (n, nr) array
        Shapes, in the order of the robot's shape coordinates, finite.
    source : str
        Where it came from (a problem file or a result directory).
    """

    name: str
    r: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        r = np.atleast_2d(np.asarray(self.r, dtype=float))
        if r.ndim != 2 or r.shape[0] < 1 or r.shape[1] < 2:
            raise InputError(f"{self.source or self.name}: a shape path needs rows of at least "
                             f"two shape coordinates, got an array of shape {r.shape}")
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

    def __init__(self, reduced: ConnectionModel, axes: tuple[str, str]) -> None:
        self.reduced = reduced
        self.axes = tuple(axes)
        names = shape_names(reduced)
        ia, ib = (names.index(a) for a in self.axes)
        r = reduced.r
        omega = -reduced.A
        self.omega_a, self.omega_b = omega[:, ia], omega[:, ib]
        self.d_omega = (ca.jacobian(self.omega_b, r)[:, ia]
                        - ca.jacobian(self.omega_a, r)[:, ib])
        self.bracket = se2_bracket(self.omega_a, self.omega_b)
        self.F = self.d_omega + self.bracket
        self.sigma_ab = None  # a kinematic model has no momentum
        if isinstance(reduced, ReducedModel):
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
        """``(r) -> sigma_ab``: the 2 x 2 block of ``sigma_rr`` on the slice axes (NaN for a
        kinematic model)."""
        if self.sigma_ab is None:
            return ca.Function("slice_sigma", [self.reduced.r], [ca.DM.nan(2, 2)], ["r"],
                               ["sigma_ab"])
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
        The distance to the singular set, in the slice's own coordinates.
    kinematic : bool
        Whether the fields are a kinematic model's (no momentum: ``sigma`` is NaN).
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
    kinematic: bool = False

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
            "axes": list(sl.axes), "units": {n: sl.space.unit(n) for n in sl.axes},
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
    if shape_slice.singular is None:
        shape_slice = shape_slice.located(geometry.reduced)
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
                         mask, distance, geometry.sigma_ab is None)


__all__ = [
    "GROUP_NAMES", "MASK_RADIUS", "MIN_GRID", "MIN_MASK", "RANGE_MARGIN",
    "GeometryField", "ShapePath", "ShapeSlice", "ShapeSpace", "SingularSet", "SliceGeometry",
    "definiteness", "find_singular_set", "sample", "se2_bracket", "se2_log", "shape_names",
    "shape_space", "show_singular_set", "singularity_scale",
]
