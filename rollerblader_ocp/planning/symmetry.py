"""Primitives derived from solved ones by the symmetries of the dynamics, each verified.

* **Mirror** (y -> -y): the reflection ``(x, y, theta, r) -> (x, -y, -theta, R r)`` with
  ``R = -1`` on revolute coordinates and ``+1`` on prismatic ones, the inputs likewise (a
  torque turns sign, a force does not).  It maps motions to motions when the description is
  symmetric about the body's x axis under that map (the snakeboard, the rollerblader with its
  legs at the body's centre line); the home shape must be its own image.
* **Time reversal** (frictionless robots only, ``c_roll = 0``): ``q'(t) = q(T - t)``,
  ``qdot'(t) = -qdot(T - t)``, ``u'(t) = u(T - t)``.  The Lagrange-d'Alembert equations are
  invariant under it (the kinetic energy is quadratic in ``qdot``, the constraints linear and
  homogeneous in it), rolling resistance is not.  The displacement becomes ``d^{-1}`` and the
  effort is the same.

Neither is assumed to hold: a derived primitive counts only after its own re-simulation
(:func:`rollerblader_ocp.ocp.verify.verify`, the same test as every solve) reaches its target.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from rollerblader_ocp.core.se2 import rotate
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.ocp.control_model import ControlModel
from rollerblader_ocp.ocp.problem import OcpProblem, RobotState
from rollerblader_ocp.ocp.verify import Verification, verify
from rollerblader_ocp.planning.primitive import Primitive, in_frame, primitive_of

SYMMETRIES = ("mirror", "reversal")


def reflection(model: ControlModel) -> tuple[np.ndarray, np.ndarray]:
    """The signs ``(S_q, S_u)`` of the mirror on ``q`` (and ``qdot``) and on the inputs."""
    robot = model.full.robot
    shape = [-1.0 if lk.joint.kind == "revolute" else 1.0 for lk in robot.links]
    inputs = [-1.0 if lk.joint.kind == "revolute" else 1.0 for lk in robot.links
              if lk.joint.input]
    return np.array([1.0, -1.0, -1.0, *shape]), np.array(inputs)


@dataclass(frozen=True)
class Derived:
    """A candidate primitive (``name``) and the verification of its re-simulation."""

    name: str
    primitive: Primitive | None
    verification: Verification | None
    note: str

    @property
    def verified(self) -> bool:
        """Its re-simulation reaches its target (now, or when the library was built)."""
        return self.primitive is not None and (self.verification is None
                                               or self.verification.verified)

    def as_dict(self) -> dict:
        """Plain data for ``library.json``."""
        out = {"name": self.name, "note": self.note, "verified": self.verified}
        if self.primitive is not None:
            out.update(self.primitive.as_dict())
        if self.verification is not None:
            v = self.verification
            out.update(final_pose_error=v.final_pose_error,
                       final_state_error=v.final_state_error)
        return out


def mirrored(p: Primitive, model: ControlModel) -> tuple[np.ndarray, np.ndarray, np.ndarray] | str:
    """``(q, qdot, u)`` of the mirror image of ``p``, or why there is none."""
    s_q, s_u = reflection(model)
    if not np.allclose(s_q[3:] * p.home, p.home, atol=1e-12):
        return "the home shape is not its own mirror image"
    traj = p.trajectory
    return traj.q * s_q, traj.qdot * s_q, traj.u * s_u


def reversed_motion(p: Primitive) -> tuple[np.ndarray, np.ndarray, np.ndarray] | str:
    """``(q, qdot, u)`` of the time reversal of ``p`` from its start frame, or why none."""
    robot = p.trajectory.model.robot
    if robot.c_roll != 0.0:
        return (f"rolling resistance (c_roll = {robot.c_roll:g} N s/m) is not reversible")
    traj = p.trajectory
    q, qdot = in_frame(traj.q[-1, :3], traj.q[::-1], -traj.qdot[::-1])
    return q, qdot, traj.u[::-1]


def swept_image(p: Primitive, kind: str) -> dict:
    """The swept paths of ``p``'s image, by the symmetry applied to ``p``'s own: mirrored
    (``y -> -y``), or played backwards and seen from ``p``'s end frame."""
    if kind == "mirror":
        return {name: path * np.array([1.0, -1.0]) for name, path in p.swept.items()}
    x, y, theta = p.displacement
    return {name: rotate(-theta, path[::-1] - np.array([x, y]))
            for name, path in p.swept.items()}


def derive(p: Primitive, kind: str, problem: OcpProblem, model: ControlModel,
           recorded: bool = False) -> Derived:
    """The ``kind`` (``"mirror"`` or ``"reversal"``) image of ``p``, re-simulated.

    ``problem`` is the primitive's own OCP (bounds, weights, tolerances): its boundary
    states are replaced by the image's, at rest at the home shape.  With ``recorded`` (its
    re-simulation verified it when the library was built from this same result, as
    ``library.json`` says) the image is formed exactly without simulating it again, its swept
    paths the symmetry's image of ``p``'s."""
    motion = mirrored(p, model) if kind == "mirror" else reversed_motion(p)
    name = f"{p.name}~{kind}"
    if isinstance(motion, str):
        return Derived(name, None, None, f"no {kind}: {motion}")
    q, qdot, u = motion
    t = p.trajectory.t
    if recorded:
        nodes = Trajectory(t, q, qdot, u, p.trajectory.model)
        image = Primitive(name, nodes, swept_image(p, kind), p.effort, f"{kind} of {p.name}")
        return Derived(name, image, None, f"{kind} of {p.name}, verified when the library was "
                                          "built")
    X = np.vstack([model.encode_loose(q[k], qdot[k]) for k in range(len(t))])
    end = RobotState(tuple(q[-1, :3]) + tuple(p.home))
    target = replace(problem, name=name, start=RobotState(tuple(q[0])), end=end,
                     horizon=float(t[-1]), horizon_bounds=None, keep_out=())
    ver = verify(target, model, X, u, t=t)
    if not ver.verified or ver.fine is None:
        return Derived(name, None, ver, f"{kind} of {p.name}: the re-simulation misses (pose error "
                                  f"{ver.final_pose_error:.3g}): not a symmetry of this robot")
    nodes = Trajectory(t, q, qdot, u, p.trajectory.model)
    image = primitive_of(name, nodes, ver.fine, p.effort, p.home, f"{kind} of {p.name}")
    return Derived(name, image, ver, f"{kind} of {p.name}, verified")


__all__ = ["SYMMETRIES", "Derived", "derive", "mirrored", "reflection", "reversed_motion",
           "swept_image"]
