"""A plan as one motion: its primitives placed one after the other from the start pose."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rollerblader_ocp.core.se2 import compose, rotate
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.planning.primitive import Primitive, placed


@dataclass(frozen=True, eq=False)
class Composition:
    """Primitives chained from ``start``: each begins where the last one stopped, at rest.

    Attributes
    ----------
    primitives : tuple of Primitive
        In order.
    start : (float, float, float)
        The first one's start pose.
    """

    primitives: tuple[Primitive, ...]
    start: tuple[float, float, float]

    @property
    def poses(self) -> tuple[tuple[float, float, float], ...]:
        """The start pose of each primitive, then the end pose (``g_{k+1} = g_k d_k``)."""
        out = [tuple(float(v) for v in self.start)]
        for p in self.primitives:
            out.append(compose(out[-1], p.displacement))
        return tuple(out)

    @property
    def effort(self) -> float:
        """The sum of the primitives' efforts."""
        return float(sum(p.effort for p in self.primitives))

    @property
    def duration(self) -> float:
        """The sum of their durations [s]."""
        return float(sum(p.duration for p in self.primitives))

    def trajectory(self) -> Trajectory:
        """The chained motion at the primitives' nodes (a shared stop counted once), with
        the inputs of each primitive's intervals in turn."""
        ts, qs, qdots, us, offset = [], [], [], [], 0.0
        for k, (p, pose) in enumerate(zip(self.primitives, self.poses, strict=False)):
            q, qdot = placed(pose, p.trajectory.q, p.trajectory.qdot)
            first = 0 if k == 0 else 1
            ts.append(p.trajectory.t[first:] + offset)
            qs.append(q[first:])
            qdots.append(qdot[first:])
            us.append(p.trajectory.u)
            offset += p.duration
        model = self.primitives[0].trajectory.model
        return Trajectory(np.concatenate(ts), np.vstack(qs), np.vstack(qdots), np.vstack(us),
                          model)

    def swept(self, element: str) -> list[np.ndarray]:
        """The path (n, 2) of ``element`` (``"body"`` or a contact) in each placed primitive."""
        out = []
        for p, (x, y, theta) in zip(self.primitives, self.poses, strict=False):
            out.append(rotate(theta, p.swept[element]) + np.array([x, y]))
        return out


__all__ = ["Composition"]
