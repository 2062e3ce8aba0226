"""A* over SE(2) on sequences of motion primitives, duplicate poses merged on a lattice.

A primitive's displacement ``d`` is the same from every pose (left invariance), so a node is
a pose ``g`` and its successors are ``g d_i``.  A placed primitive is checked against the
keep-out disks along its whole swept path (body origin and contacts), not only at its ends.

Notes
-----
The heuristic is admissible: a sequence of ``n_i`` primitives ``i`` that moves the body from
``p`` to within ``tol`` of ``p_goal`` and turns it to within ``tol_theta`` of its heading
satisfies ``sum n_i a_i >= D = (|p_goal - p| - tol)^+`` and ``sum n_i b_i >= Theta =
(|theta_goal - theta| - tol_theta)^+``, with ``a_i = |(dx_i, dy_i)|`` and ``b_i = |dtheta_i|``
(the triangle inequality), so its cost ``sum n_i c_i`` is at least the optimum of that linear
programme over real ``n_i >= 0``.  By duality that optimum is ``max (D y_1 + Theta y_2)`` over
``y >= 0`` with ``a_i y_1 + b_i y_2 <= c_i`` for every ``i``, attained at a vertex of that
polygon; the vertices do not depend on the pose and are found once, so ``h`` is the largest
of a few linear functions of ``(D, Theta)``.  It is never below the bound of distance or of
heading alone (the vertices ``(min c_i / a_i, 0)`` and ``(0, min c_i / b_i)``) and is much
tighter when turning costs more than moving (the rollerblader's arcs cost 75 strides).
Merging poses that fall in one lattice cell (resolution
``lattice``) makes the search finite; a plan found is then optimal among those whose
intermediate poses are the first to reach their cells.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field

import numpy as np

from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.se2 import rotate
from rollerblader_ocp.planning.primitive import Primitive, wrap


@dataclass(frozen=True)
class Disk:
    """A keep-out disk and the swept elements it keeps out (``"body"`` or contact names)."""

    center: tuple[float, float]
    radius: float
    elements: tuple[str, ...] = ("body",)


@dataclass(frozen=True)
class Query:
    """What to plan: from a pose to a goal pose, past disks, at a cost.

    Parameters
    ----------
    start, goal : (float, float, float)
        Poses ``(x, y, theta)`` [m, rad].
    tolerance : (float, float)
        How close the plan's end must come to the goal: position [m] and heading [rad]
        (the refinement then reaches the goal exactly).
    disks : tuple of Disk
        Keep-out disks.
    lattice : (float, float)
        Resolution of the duplicate-pose lattice: position [m] and heading [rad].
    cost : (float, float)
        Weights of effort and duration in a primitive's cost ``w_e effort + w_t duration``.
    budget : int
        Most nodes expanded before the search gives up.
    """

    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    tolerance: tuple[float, float] = (0.05, 0.1)
    disks: tuple[Disk, ...] = ()
    lattice: tuple[float, float] = (0.02, 0.05)
    cost: tuple[float, float] = (1.0, 0.0)
    budget: int = 200000


@dataclass(frozen=True)
class SearchResult:
    """The sequence found (indices into the primitives), its poses and the search's statistics.

    ``found`` is False when no sequence reached the goal within the budget; ``sequence`` is
    then the one that ended closest to it (``closest`` its end pose)."""

    found: bool
    sequence: tuple[int, ...]
    poses: tuple[tuple[float, float, float], ...]
    cost: float
    expanded: int
    generated: int
    seconds: float
    closest: tuple[float, float, float]
    stats: dict = field(default_factory=dict)

    def as_dict(self, primitives: tuple[Primitive, ...]) -> dict:
        """Plain data for ``plan.json``."""
        return {"found": self.found, "sequence": [primitives[i].name for i in self.sequence],
                "poses": [list(p) for p in self.poses], "cost": self.cost,
                "expanded": self.expanded, "generated": self.generated,
                "seconds": self.seconds, "closest": list(self.closest)}


def primitive_cost(p: Primitive, weights: tuple[float, float]) -> float:
    """``w_e effort + w_t duration``."""
    return weights[0] * p.effort + weights[1] * p.duration


def heuristic_vertices(primitives: tuple[Primitive, ...], weights) -> np.ndarray:
    """The vertices ``(y_1, y_2)`` (k, 2) of the dual polygon ``y >= 0``,
    ``a_i y_1 + b_i y_2 <= c_i`` (module notes): ``h = max_k (D y_1k + Theta y_2k)``."""
    c = np.array([primitive_cost(p, weights) for p in primitives])
    a = np.array([math.hypot(*p.displacement[:2]) for p in primitives])
    b = np.array([abs(p.displacement[2]) for p in primitives])
    tiny = 1e-9
    candidates = [(0.0, 0.0)]
    if (a > tiny).any():
        candidates.append((float(np.min(c[a > tiny] / a[a > tiny])), 0.0))
    if (b > tiny).any():
        candidates.append((0.0, float(np.min(c[b > tiny] / b[b > tiny]))))
    for i in range(len(c)):
        for j in range(i + 1, len(c)):
            det = a[i] * b[j] - a[j] * b[i]
            if abs(det) > tiny * max(1.0, a[i] * b[j]):
                candidates.append(((c[i] * b[j] - c[j] * b[i]) / det,
                                   (a[i] * c[j] - a[j] * c[i]) / det))
    Y = np.array(candidates)
    ok = (Y >= -1e-12).all(axis=1) & (Y @ np.vstack([a, b]) <= c * (1 + 1e-9) + 1e-12).all(
        axis=1)
    return np.maximum(Y[ok], 0.0)


def clearance(primitive: Primitive, pose, disks: tuple[Disk, ...]) -> float:
    """Smallest distance [m] of a kept swept point outside its disk, the primitive placed at
    ``pose`` (negative inside; ``inf`` without disks)."""
    best = math.inf
    x, y, theta = pose
    for disk in disks:
        for name in disk.elements:
            path = rotate(theta, primitive.swept[name]) + np.array([x, y])
            d = float(np.min(np.hypot(path[:, 0] - disk.center[0],
                                      path[:, 1] - disk.center[1]))) - disk.radius
            best = min(best, d)
    return best


def _gap(pose, goal) -> tuple[float, float]:
    return (math.hypot(goal[0] - pose[0], goal[1] - pose[1]), abs(wrap(goal[2] - pose[2])))


def search(primitives: tuple[Primitive, ...], query: Query) -> SearchResult:
    """A* from ``query.start`` to ``query.goal`` over sequences of ``primitives``.

    Raises
    ------
    InputError
        No primitives, or a disk that a primitive's swept elements do not include.
    """
    if not primitives:
        raise InputError("the library has no primitives")
    names = set(primitives[0].swept)
    for disk in query.disks:
        unknown = [e for e in disk.elements if e not in names]
        if unknown:
            raise InputError(f"keep-out element {unknown[0]!r} is not swept by the library's "
                             f"primitives ({', '.join(sorted(names))})")
    started = time.perf_counter()
    vertices = heuristic_vertices(primitives, query.cost)
    tol_p, tol_th = query.tolerance
    res_p, res_th = query.lattice
    costs = [primitive_cost(p, query.cost) for p in primitives]

    def h(pose) -> float:
        dp, dth = _gap(pose, query.goal)
        return float(np.max(vertices @ (max(0.0, dp - tol_p), max(0.0, dth - tol_th))))

    def cell(pose) -> tuple[int, int, int]:
        return (round(pose[0] / res_p), round(pose[1] / res_p), round(wrap(pose[2]) / res_th))

    start = tuple(float(v) for v in query.start)
    D = np.array([p.displacement for p in primitives])  # (m, 3), in the body frame
    C = np.array(costs)
    parents: dict = {cell(start): (None, None, start, 0.0)}
    frontier = [(h(start), 0.0, 0, cell(start))]
    closed, expanded, generated, tie = set(), 0, 0, 1
    closest, closest_key = math.inf, cell(start)
    while frontier and expanded < query.budget:
        _, g_cost, _, key = heapq.heappop(frontier)
        if key in closed:
            continue
        closed.add(key)
        pose = parents[key][2]
        dp, dth = _gap(pose, query.goal)
        score = dp + dth * res_p / res_th
        if score < closest:
            closest, closest_key = score, key
        if dp <= tol_p and dth <= tol_th:
            return _result(True, key, parents, g_cost, expanded, generated, started, pose)
        expanded += 1
        if expanded % 256 == 0:
            interrupts.check()  # SIGINT or SIGTERM stops a long search within milliseconds
        c, s = math.cos(pose[2]), math.sin(pose[2])  # g d_i for every i at once
        news = np.column_stack([pose[0] + c * D[:, 0] - s * D[:, 1],
                                pose[1] + s * D[:, 0] + c * D[:, 1], pose[2] + D[:, 2]])
        wrapped = np.pi - np.mod(np.pi - news[:, 2], 2.0 * np.pi)
        cells = np.column_stack([np.round(news[:, 0] / res_p), np.round(news[:, 1] / res_p),
                                 np.round(wrapped / res_th)]).astype(np.int64)
        for i in range(len(primitives)):
            new_key = (int(cells[i, 0]), int(cells[i, 1]), int(cells[i, 2]))
            if new_key in closed:
                continue
            new_cost = g_cost + C[i]
            if new_key in parents and parents[new_key][3] <= new_cost:
                continue
            if query.disks and clearance(primitives[i], pose, query.disks) < 0.0:
                continue
            new = (float(news[i, 0]), float(news[i, 1]), float(news[i, 2]))
            generated += 1
            parents[new_key] = (key, i, new, float(new_cost))
            heapq.heappush(frontier, (new_cost + h(new), float(new_cost), tie, new_key))
            tie += 1
    pose = parents[closest_key][2]
    return _result(False, closest_key, parents, parents[closest_key][3], expanded, generated,
                   started, pose)


def _result(found, key, parents, cost, expanded, generated, started, pose) -> SearchResult:
    sequence, poses = [], []
    while key is not None:
        parent, i, p, _ = parents[key]
        poses.append(p)
        if i is not None:
            sequence.append(i)
        key = parent
    return SearchResult(found, tuple(reversed(sequence)), tuple(reversed(poses)), float(cost),
                        expanded, generated, time.perf_counter() - started, tuple(pose))


__all__ = ["Disk", "Query", "SearchResult", "clearance", "heuristic_vertices",
           "primitive_cost", "search"]
