"""A motion primitive: a verified rest-to-rest motion that starts and ends at the same shape.

Such motions chain exactly: the end of one is the start of the next, carried by the SE(2)
left action (the dynamics of eq. (2)-(7) do not depend on the pose, so a motion that moves
the body by ``d`` from one pose moves it by ``d`` from every pose, in the body frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.se2 import relative_pose, rotate
from rollerblader_ocp.motion.trajectory import Trajectory

SHAPE_TOL = 1e-6
"""Largest difference [rad, m] between a primitive's start and end shapes and the library's
home shape (a verified optimum meets its boundary shape to Ipopt's tolerance, 1e-8)."""
REST_TOL = 1e-6
"""Largest velocity at a primitive's ends for it to count as starting and ending at rest."""


def wrap(angle: float) -> float:
    """``angle`` in ``(-pi, pi]``."""
    return float(math.pi - (math.pi - angle) % (2.0 * math.pi))


def in_frame(pose0, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(q, qdot)`` (n, nq) seen from the body frame of ``pose0``: poses ``pose0^-1 g``,
    world velocities turned by ``-theta0``; the shape and its rates unchanged."""
    q, qdot = np.array(q, dtype=float), np.array(qdot, dtype=float)
    q[:, :3] = np.array([relative_pose(pose0, g) for g in q[:, :3]])
    qdot[:, :2] = rotate(-float(pose0[2]), qdot[:, :2])
    return q, qdot


def placed(pose, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of :func:`in_frame`: a motion given from the origin, started at ``pose``."""
    q, qdot = np.array(q, dtype=float), np.array(qdot, dtype=float)
    x, y, theta = (float(v) for v in pose)
    q[:, :2] = rotate(theta, q[:, :2]) + np.array([x, y])
    q[:, 2] += theta
    qdot[:, :2] = rotate(theta, qdot[:, :2])
    return q, qdot


@dataclass(frozen=True, eq=False)
class Primitive:
    """A verified rest-to-rest motion from and to the home shape, seen from its start frame.

    Attributes
    ----------
    name : str
        Its name in the library (``forward``, ``forward~mirror``, ...).
    trajectory : Trajectory
        The motion at the transcription's nodes, starting at pose 0, with its inputs.
    swept : dict of str to (n, 2) arrays
        The path of the body frame's origin (``"body"``) and of every contact, on the fine
        re-simulation grid, in the start frame: what a keep-out check sweeps.
    effort : float
        Its cost (the objective of the solve that produced it) [N^2 m^2 s or N^2 s].
    origin : str
        ``"solved"``, or how it was derived (``"mirror of forward"``).
    """

    name: str
    trajectory: Trajectory
    swept: dict
    effort: float
    origin: str = "solved"

    @property
    def displacement(self) -> tuple[float, float, float]:
        """``(dx, dy, dtheta)``: where it ends, in its start frame (theta not wrapped)."""
        return tuple(float(v) for v in self.trajectory.q[-1, :3])

    @property
    def duration(self) -> float:
        """How long it takes [s]."""
        return float(self.trajectory.duration)

    @property
    def home(self) -> np.ndarray:
        """The shape it starts and ends at."""
        return self.trajectory.q[0, 3:]

    def as_dict(self) -> dict:
        """Plain data for ``library.json`` and ``plan.json``."""
        dx, dy, dtheta = self.displacement
        return {"name": self.name, "origin": self.origin, "dx": dx, "dy": dy, "dtheta": dtheta,
                "duration_s": self.duration, "effort": self.effort,
                "intervals": self.trajectory.n - 1}


def swept_points(trajectory: Trajectory) -> dict:
    """The body origin's and each contact's path (n, 2) along ``trajectory``."""
    model = trajectory.model
    out = {"body": np.array(trajectory.q[:, :2])}
    positions = trajectory.skate_positions()
    for contact, path in zip(model.robot.contacts, positions, strict=True):
        out[contact.name] = np.asarray(path, dtype=float)
    return out


def primitive_of(name: str, nodes: Trajectory, fine: Trajectory, effort: float,
                 home: np.ndarray, origin: str = "solved") -> Primitive:
    """A :class:`Primitive` from a verified motion (any start pose), checked to start and end
    at rest at ``home``.

    Raises
    ------
    InputError
        The motion does not start and end at rest at the home shape (it would not chain).
    """
    for where, k in (("start", 0), ("end", -1)):
        shape_gap = float(np.max(np.abs(nodes.q[k, 3:] - home)))
        speed = float(np.max(np.abs(nodes.qdot[k])))
        if not shape_gap <= SHAPE_TOL:
            raise InputError(f"primitive {name!r}: its {where} shape differs from the library's "
                             f"home shape by {shape_gap:.3g} (at most {SHAPE_TOL:g}): primitives "
                             "must start and end at the same shape to chain")
        if not speed <= REST_TOL:
            raise InputError(f"primitive {name!r}: it does not {where} at rest (largest "
                             f"velocity {speed:.3g})")
    pose0 = nodes.q[0, :3]
    q, qdot = in_frame(pose0, nodes.q, nodes.qdot)
    local = Trajectory(nodes.t - nodes.t[0], q, qdot, nodes.u, nodes.model)
    qf, qdotf = in_frame(pose0, fine.q, fine.qdot)
    swept = swept_points(Trajectory(fine.t - fine.t[0], qf, qdotf, None, fine.model))
    return Primitive(name, local, swept, float(effort), origin)


__all__ = ["REST_TOL", "SHAPE_TOL", "Primitive", "in_frame", "placed", "primitive_of",
           "swept_points", "wrap"]
