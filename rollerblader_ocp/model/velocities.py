"""The choice of independent velocities ``v`` with ``qdot = B(q) v`` for a built robot.

The constraints ``W(q) qdot = 0`` fix as many velocity components as there are contacts.
Which components to slave is a choice; a good one keeps the slaved block of ``W``
invertible over the whole region of interest.  Because the constraints are invariant
under SE(2), the block's determinant depends on the shape ``r`` only when the velocity
is written as ``(gdot, rdot)`` with only shape rates slaved (the paper's choice: ``d1dot``
and ``d2dot``), or as ``(xi, rdot)`` with body velocities slaved (``qdot = T(theta) w``,
``T = diag(R(theta), 1, I)``).  :func:`choose_velocities` scores every candidate set by
the smallest ``|det|`` over a sample of the shape bounds and keeps the best, preferring
the world-frame form when it is regular.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import InputError

BODY_VELOCITIES = ("xi_x", "xi_y", "xi_theta")
WORLD_VELOCITIES = ("xdot", "ydot", "thetadot")
REGULAR_DET = 1e-6
"""Smallest ``|det|`` of the slaved block, over the samples, for a regular choice."""
WELL_CONDITIONED = 0.1
"""A candidate is good when its score is at least this fraction of the best one."""
SAMPLES = 64
"""Random shapes drawn in the bounds (with the centre and the corners, up to 64 of them)."""


@dataclass(frozen=True)
class VelocityChoice:
    """Independent velocities of a robot.

    Attributes
    ----------
    frame : str
        ``"world"``: the pose part of the velocity is ``(xdot, ydot, thetadot)`` and only
        shape rates are slaved; ``"body"``: it is ``xi = (xi_x, xi_y, xi_theta)`` (eq. 5).
    names : tuple of str
        Every velocity component, pose part first, then ``<coordinate>dot``.
    slaved : tuple of int
        Indices into ``names`` fixed by the constraints.
    min_det : float
        Smallest ``|det|`` of the slaved block over the samples.
    samples : int
        Number of shapes checked.
    """

    frame: str
    names: tuple[str, ...]
    slaved: tuple[int, ...]
    min_det: float
    samples: int

    @property
    def free(self) -> tuple[int, ...]:
        """Indices into :attr:`names` of the independent velocities."""
        return tuple(i for i in range(len(self.names)) if i not in self.slaved)

    @property
    def free_names(self) -> tuple[str, ...]:
        """Names of the independent velocities ``v``."""
        return tuple(self.names[i] for i in self.free)

    @property
    def slaved_names(self) -> tuple[str, ...]:
        """Names of the slaved velocities."""
        return tuple(self.names[i] for i in self.slaved)


def sample_shapes(bounds: list[tuple[float, float]], count: int = SAMPLES) -> np.ndarray:
    """Shapes in the box ``bounds``: its centre, its corners (at most 16) and random points.

    Returns
    -------
    numpy.ndarray
        ``(n, len(bounds))``; a single empty row when there is no shape.
    """
    if not bounds:
        return np.zeros((1, 0))
    lo, hi = (np.array(v, dtype=float) for v in zip(*bounds, strict=True))
    points = [0.5 * (lo + hi)]
    corners = itertools.islice(itertools.product(*bounds), 16)
    points += [np.array(c) for c in corners]
    rng = np.random.default_rng(0)
    points += list(lo + (hi - lo) * rng.random((max(count - len(points), 0), len(bounds))))
    return np.array(points[:max(count, 1)])


def body_constraints(W: ca.SX, q: ca.SX, nr: int) -> ca.Function:
    """``(r) -> W_b(r)``: the constraint matrix acting on ``(xi, rdot)`` at the identity.

    Notes
    -----
    At ``g = e`` the world and body velocities coincide, so ``W_b(r) = W(0, 0, 0, r)``;
    by SE(2) invariance ``W(q) T(theta) = W_b(r)`` at every pose.
    """
    r = ca.SX.sym("r", nr)
    W_e = ca.substitute(W, q, ca.vertcat(ca.SX.zeros(3), r))
    return ca.Function("W_body", [r], [W_e])


def smallest_det(Wb: np.ndarray, columns: tuple[int, ...]) -> float:
    """Smallest ``|det|`` of the columns over the samples ``Wb`` (n, k, nq)."""
    return float(np.min(np.abs(np.linalg.det(Wb[:, :, list(columns)]))))


def choose_velocities(W_body: ca.Function, coordinates: tuple[str, ...],
                      bounds: list[tuple[float, float]], named: tuple[str, ...] = (),
                      contacts: tuple[str, ...] = ()) -> VelocityChoice:
    """Pick the slaved velocities (or check the ones ``named``) over the shape bounds.

    Parameters
    ----------
    W_body : casadi.Function
        ``(r) -> W_b(r)`` (:func:`body_constraints`), k x (3 + nr).
    coordinates : tuple of str
        The shape coordinates.
    bounds : list of (float, float)
        Their bounds: the region of interest.
    named : tuple of str
        Slaved velocities named in the description (coordinates or ``xi_*``), or empty.
    contacts : tuple of str
        The contacts' names, one per row of ``W_body`` (for messages; default ``#1``, ...).

    Returns
    -------
    VelocityChoice

    Raises
    ------
    InputError
        The constraints are dependent at a sampled shape, or the named choice is singular
        there (the message names the robot-file key, the contacts and the shape).
    """
    shapes = sample_shapes(bounds)
    k = W_body.size1_out(0)
    contacts = tuple(contacts) or tuple(f"#{i + 1}" for i in range(k))
    Wb = np.array([np.asarray(W_body(r), dtype=float).reshape(k, -1) for r in shapes])
    for r, Wr in zip(shapes, Wb, strict=True):
        rank = int(np.linalg.matrix_rank(Wr, tol=1e-9))
        if rank < k:
            involved = _dependent_rows(Wr, rank)
            raise InputError(f"key 'contacts': the rolling constraints of contacts "
                             f"{_listed(contacts[i] for i in involved)} are dependent"
                             f"{_at_shape(coordinates, r)} (rank {rank} of {k}): one repeats "
                             "the others' conditions; "
                             + ("narrow the joint bounds to exclude that shape, or "
                                if coordinates else "") + "remove one of these contacts")
    shape_cols = tuple(range(3, 3 + len(coordinates)))
    if named:
        frame = "body" if any(n in BODY_VELOCITIES for n in named) else "world"
        names = _names(frame, coordinates)
        cols = tuple(names.index(n if n in BODY_VELOCITIES else f"{n}dot") for n in named)
        det = smallest_det(Wb, cols)
        if not det > REGULAR_DET:
            worst = shapes[int(np.argmin(np.abs(np.linalg.det(Wb[:, :, list(cols)]))))]
            raise InputError(f"key 'velocities.slaved': slaved velocities "
                             f"{', '.join(named)}: their block of the constraints of contacts "
                             f"{_listed(contacts)} is singular{_at_shape(coordinates, worst)}"
                             f" (|det| = {det:.3g}); name others, or leave the choice "
                             "automatic")
        return VelocityChoice(frame, names, tuple(sorted(cols)), det, len(shapes))
    world = first_good([(c, smallest_det(Wb, c)) for c in itertools.combinations(shape_cols, k)])
    if world is not None and world[1] > REGULAR_DET:
        return VelocityChoice("world", _names("world", coordinates), world[0], world[1],
                              len(shapes))
    cols, det = first_good([(c, smallest_det(Wb, c))
                       for c in itertools.combinations(range(Wb.shape[2]), k)])
    if not det > REGULAR_DET:
        raise InputError(f"contacts {_listed(contacts)}: no choice of {k} slaved velocities "
                         f"is regular over the joint bounds {_bounds_text(coordinates, bounds)}"
                         f" (best |det| = {det:.3g}); narrow the joint bounds")
    return VelocityChoice("body", _names("body", coordinates), cols, det, len(shapes))


def first_good(scored: list[tuple[tuple[int, ...], float]]) -> tuple[tuple[int, ...], float] | None:
    """The first candidate within a factor :data:`WELL_CONDITIONED` of the best score.

    Taking the first good one rather than the best keeps the choice, and so the state's
    names, the same when a parameter changes the scores a little (a sweep over a length).
    """
    if not scored:
        return None
    best = max(score for _, score in scored)
    return next(item for item in scored if item[1] >= WELL_CONDITIONED * best)


def _names(frame: str, coordinates: tuple[str, ...]) -> tuple[str, ...]:
    pose = BODY_VELOCITIES if frame == "body" else WORLD_VELOCITIES
    return pose + tuple(f"{c}dot" for c in coordinates)


def _shape_text(coordinates: tuple[str, ...], r: np.ndarray) -> str:
    return "(" + ", ".join(f"{c} = {v:.4g}" for c, v in zip(coordinates, r, strict=True)) + ")"


def _at_shape(coordinates: tuple[str, ...], r: np.ndarray) -> str:
    """`` at shape (a = 1, ...)``, or nothing for a robot without joints."""
    return f" at shape {_shape_text(coordinates, r)}" if coordinates else ""


def _bounds_text(coordinates: tuple[str, ...], bounds) -> str:
    return "(" + (", ".join(f"{c} in [{lo:g}, {hi:g}]" for c, (lo, hi)
                            in zip(coordinates, bounds, strict=True)) or "no joints") + ")"


def _listed(names) -> str:
    return ", ".join(repr(n) for n in names)


def _dependent_rows(W: np.ndarray, rank: int) -> list[int]:
    """The rows of ``W`` (rank ``rank``) that lie in the span of the others: the contacts
    whose conditions repeat one another (removing any one keeps the rank)."""
    rows = [i for i in range(W.shape[0])
            if int(np.linalg.matrix_rank(np.delete(W, i, axis=0), tol=1e-9)) == rank]
    return rows or list(range(W.shape[0]))


__all__ = ["VelocityChoice", "body_constraints", "choose_velocities", "first_good",
           "sample_shapes", "smallest_det"]
