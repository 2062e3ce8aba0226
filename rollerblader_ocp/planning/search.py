"""A* over SE(2) on sequences of motion primitives, duplicate poses merged on a lattice.

A primitive's displacement ``d`` is the same from every pose (left invariance), so a node is
a pose ``g`` and its successors are ``g d_i``.  A placed primitive is checked against the
keep-out disks along its whole swept path (body origin and contacts), not only at its ends.

Notes
-----
The heuristic is admissible: a sequence that moves the body from ``p`` to within ``tol`` of
``p_goal`` covers a distance of at least ``|p_goal - p| - tol``, and each primitive ``i``
covers ``|d_i|`` at a cost ``c_i >= c_d |d_i|`` with ``c_d = min_i c_i / |d_i|`` (over the
primitives that translate); likewise for the heading with ``c_theta = min_i c_i / |dtheta_i|``.
So ``h = max(c_d (|p_goal - p| - tol)^+, c_theta (|theta_goal - theta| - tol_theta)^+)``
never exceeds the cost to go.  Merging poses that fall in one lattice cell (resolution
``lattice``) makes the search finite; a plan found is then optimal among those whose
intermediate poses are the first to reach their cells.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field

import numpy as np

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


def heuristic_rates(primitives: tuple[Primitive, ...], weights) -> tuple[float, float]:
    """``(c_d, c_theta)``: the least cost per metre and per radian over the primitives."""
    costs = [primitive_cost(p, weights) for p in primitives]
    per_m = [c / math.hypot(*p.displacement[:2]) for c, p in zip(costs, primitives, strict=True)
             if math.hypot(*p.displacement[:2]) > 1e-9]
    per_rad = [c / abs(p.displacement[2]) for c, p in zip(costs, primitives, strict=True)
               if abs(p.displacement[2]) > 1e-9]
    return (min(per_m, default=0.0), min(per_rad, default=0.0))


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
    c_d, c_th = heuristic_rates(primitives, query.cost)
    tol_p, tol_th = query.tolerance
    res_p, res_th = query.lattice
    costs = [primitive_cost(p, query.cost) for p in primitives]

    def h(pose) -> float:
        dp, dth = _gap(pose, query.goal)
        return max(c_d * max(0.0, dp - tol_p), c_th * max(0.0, dth - tol_th))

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


__all__ = ["Disk", "Query", "SearchResult", "clearance", "heuristic_rates", "primitive_cost",
           "search"]
