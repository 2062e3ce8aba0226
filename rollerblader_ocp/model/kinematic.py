"""The purely kinematic model of a robot whose constrained fiber has generic dimension 0.

When the contacts constrain the body's three velocities independently (``rank W_g = 3``),
``S_q = {0}``: there is no momentum, and the body velocity is fixed by the shape velocity
alone, ``xi = -A(r) rdot`` (eq. 15 without its momentum term).

* **Three contacts**: ``A = W_g^{-1} W_r`` from the constraints at the identity,
  ``W_g xi + W_r rdot = 0``; every shape velocity is allowed.
* **More contacts** (``k > 3``, the Roller Walker's four skates): the ``k`` equations
  over-determine ``xi``, so the shape velocity must itself be compatible: with ``N(r)`` a
  basis of the left null space of ``W_g`` (``N^T W_g = 0``, ``k - 3`` rows), every motion
  obeys the shape-velocity constraints ``N^T W_r rdot = 0``.  The model slaves ``k - 3``
  shape rates ``rdot_s`` with the others ``rdot_f`` free:
  ``[W_g  W_s] (xi, rdot_s) = -W_f rdot_f``, a square system that the choice keeps regular
  over the joint bounds (the smallest ``|det|`` over a sample, as for the velocities of the
  full model).  The free shape rates are the model's inputs; a gait prescribes them and the
  slaved shape coordinates are integrated with the pose.

The model exists when the fiber's dimension is 0 over the joint bounds but for a singular
set, where it rises and ``A(r)`` is unbounded (the kinematic snake's three axles meeting in
one point, ``b1 + b2 = 0``; ``robots NAME`` names the set).  A driven path that crosses it
with compatible shape rates has a finite limit of ``xi`` there, and the simulation routes
integrate through (:mod:`rollerblader_ocp.motion.routes`).
"""

from __future__ import annotations

import itertools
from functools import cached_property
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.se2 import body_to_world
from rollerblader_ocp.model.reduced import fiber_dimensions, fiber_phrase, robot_wide
from rollerblader_ocp.model.velocities import (
    REGULAR_DET,
    body_constraints,
    first_good,
    sample_shapes,
    smallest_det,
)

if TYPE_CHECKING:
    from rollerblader_ocp.model.mechanics import MechanicalModel


class KinematicModel:
    """``xi = -A(r) rdot`` (and ``rdot_s``) for a robot whose contacts fix the body velocity.

    Parameters
    ----------
    full : MechanicalModel
        The robot's full model (its ``robot`` and ``bounds`` are used).
    slaved : tuple of str, optional
        With ``k > 3`` contacts: the ``k - 3`` shape coordinates whose rates the
        shape-velocity constraints fix.  Default: the first regular choice over the bounds.

    Raises
    ------
    InputError
        Fewer than three contacts, a generic fiber of dimension other than 0 over the bounds
        (the smallest dimension sampled: a singular set where it rises, the kinematic snake's
        ``b1 + b2 = 0``, is allowed, and ``A(r)`` is singular there), or no (or a named but
        singular) regular choice of slaved shape rates.

    Notes
    -----
    At the identity the constraints read ``W_g xi + W_r rdot = 0`` (eq. 6-7 in body
    velocities).  With the free and slaved shape rates split, ``(xi, rdot_s) =
    -[W_g  W_s]^{-1} W_f rdot_f``; for three contacts ``W_s`` is empty and this is
    ``xi = -A rdot`` with ``A = W_g^{-1} W_r`` (eq. 15 with ``p`` absent).
    """

    def __init__(self, full: MechanicalModel, slaved: tuple[str, ...] = ()) -> None:
        dims = fiber_dimensions(full)
        if full.nk < 3 or min(dims) != 0:
            other = ("the reduced model (or the full one)" if full.nk == 2 and min(dims) == 1
                     else "the full model")
            raise InputError(f"{robot_wide(full)}the kinematic model needs three or more "
                             f"contacts that fix the "
                             f"body's velocity (fiber dimension 0 over the joint bounds, "
                             f"higher only on a singular set); this robot has {full.nk} "
                             f"contact(s) and {fiber_phrase(full, dims)}: its contacts leave "
                             f"the body a free motion; use {other}")
        self.full = full
        self.coordinates = full.robot.coordinates
        nr = len(self.coordinates)
        self.r = ca.SX.sym("r", nr)
        q_e = ca.vertcat(ca.SX.zeros(3), self.r)
        W_e = ca.substitute(full.W, full.q, q_e)
        W_g, W_r = W_e[:, list(full.group_index)], W_e[:, list(full.shape_index)]
        self.slaved_index = self._choose(slaved)
        self.free_index = tuple(i for i in range(nr) if i not in self.slaved_index)
        self.rdot_free = ca.SX.sym("rdot_f", len(self.free_index))
        solved = ca.horzcat(W_g, W_r[:, list(self.slaved_index)])
        self.A = ca.solve(solved, W_r[:, list(self.free_index)])  # eq. (15) with p absent
        self.singular_form = ca.vertcat(ca.det(solved))  # zero on the singular set
        velocities = -ca.mtimes(self.A, self.rdot_free)
        self.xi_expr = velocities[:3]
        self.rdot_slaved_expr = velocities[3:]

    def _choose(self, named: tuple[str, ...]) -> tuple[int, ...]:
        """Indices of the slaved shape rates: ``k - 3`` of them, regular over the bounds."""
        extra = self.full.nk - 3
        if named and (len(named) != extra or not set(named) <= set(self.coordinates)):
            raise InputError(f"the kinematic model slaves {extra} shape coordinate(s) of "
                             f"{', '.join(self.coordinates)}; got {', '.join(named)}")
        if extra == 0:
            return ()
        fn = body_constraints(self.full.W, self.full.q, len(self.coordinates))
        Wb = np.array([np.asarray(fn(r), dtype=float) for r in sample_shapes(
            list(self.full.bounds))])
        candidates = [tuple(self.coordinates.index(n) for n in named)] if named else \
            list(itertools.combinations(range(len(self.coordinates)), extra))
        choice, det = first_good([(c, smallest_det(Wb, (0, 1, 2, *(3 + i for i in c))))
                                   for c in candidates])
        if not det > REGULAR_DET:
            raise InputError(f"{robot_wide(self.full)}no choice of {extra} slaved shape "
                             f"rate(s) keeps the shape-velocity constraints regular over the "
                             f"joint bounds (|det| = {det:.3g}); narrow the joint bounds")
        return choice

    @property
    def slaved(self) -> tuple[str, ...]:
        """Shape coordinates whose rates the shape-velocity constraints fix."""
        return tuple(self.coordinates[i] for i in self.slaved_index)

    @property
    def free(self) -> tuple[str, ...]:
        """Shape coordinates a gait prescribes: the model's inputs are their rates."""
        return tuple(self.coordinates[i] for i in self.free_index)

    @cached_property
    def singularity_measure(self) -> ca.Function:
        """``(r) -> |det [W_g W_s]|``: zero exactly where ``A`` is singular (three contacts:
        ``det W_g``, where the constraints on the body lose rank)."""
        return ca.Function("singularity", [self.r], [ca.fabs(self.singular_form)], ["r"],
                           ["measure"])

    @cached_property
    def connection(self) -> ca.Function:
        """``(r) -> A``: the ``3 + (k - 3)`` by ``nr - (k - 3)`` kinematic connection."""
        return ca.Function("A", [self.r], [self.A], ["r"], ["A"])

    @cached_property
    def body_velocity(self) -> ca.Function:
        """``(r, rdot_f) -> xi``: the body velocity fixed by the free shape rates."""
        return ca.Function("xi", [self.r, self.rdot_free], [self.xi_expr],
                           ["r", "rdot_f"], ["xi"])

    @cached_property
    def slaved_rates(self) -> ca.Function:
        """``(r, rdot_f) -> rdot_s``: the shape-velocity constraints solved (empty, k = 3)."""
        return ca.Function("rdot_s", [self.r, self.rdot_free], [self.rdot_slaved_expr],
                           ["r", "rdot_f"], ["rdot_s"])

    @cached_property
    def shape_constraints(self) -> ca.Function:
        """``(r) -> C``: the ``k - 3`` shape-velocity constraints ``C rdot = 0``.

        Notes
        -----
        ``C rdot = rdot_s - rdot_s(rdot_f)``: the slaved rates minus what the free ones
        imply.  Its rows span the same space as ``N^T W_r`` (``N^T W_g = 0``), so it
        vanishes exactly on the compatible shape velocities; ``k = 3`` gives no rows.
        """
        rdot = ca.SX.sym("rdot", len(self.coordinates))
        implied = ca.substitute(self.rdot_slaved_expr, self.rdot_free,
                                rdot[list(self.free_index)])
        C = ca.jacobian(rdot[list(self.slaved_index)] - implied, rdot)
        return ca.Function("shape_constraints", [self.r], [C], ["r"], ["C"])

    @cached_property
    def driven_ode(self) -> ca.Function:
        """``(g, r, rdot_f) -> (gdot, rdot_s)``: eq. (5) with the body velocity above."""
        g = ca.SX.sym("g", 3)
        gdot = ca.mtimes(body_to_world(g[2]), self.xi_expr)
        return ca.Function("kinematic_ode", [g, self.r, self.rdot_free],
                           [gdot, self.rdot_slaved_expr], ["g", "r", "rdot_f"],
                           ["gdot", "rdot_s"])


__all__ = ["KinematicModel"]
