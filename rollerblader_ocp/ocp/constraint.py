"""Path constraints of an optimal-control problem, imposed at every node.

A path constraint gives, for the configuration ``q``, expressions ``g(q)`` with bounds
``lb <= g(q) <= ub``; the solver layer evaluates them on the model state's ``q`` at every
node, so a new constraint never touches a transcription.  The verification evaluates
:meth:`KeepOut.clearance` on the fine re-simulation grid, between the nodes too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.model.mechanics import MechanicalModel

BODIES = ("platform", "skates", "all")
"""The paper's robot's names: the platform centre (the body origin), both skates, the three."""
ALIASES = {"platform": "body", "skates": "contacts"}
"""The paper's names for the general ones."""


def body_names(contacts: tuple[str, ...], paper: bool = False) -> tuple[str, ...]:
    """What may keep out on a robot with these contact names: ``"body"`` (the body frame's
    origin), each contact, ``"contacts"`` (every contact) and ``"all"`` (the origin and every
    contact); the paper's robot also has ``"platform"`` and ``"skates"`` (:data:`ALIASES`)."""
    return (*(BODIES[:2] if paper else ()), "body", *contacts, "contacts", "all")


@dataclass(frozen=True)
class KeepOut:
    """A disk the robot must stay out of: ``|p - center| >= radius`` for each kept point.

    Parameters
    ----------
    center : tuple of float
        ``(x, y)`` of the disk [m].
    radius : float
        Its radius [m], > 0.
    body : str
        Which points keep out (:func:`body_names`): ``"body"`` (the body frame's origin,
        ``"platform"`` for the paper's robot), a contact's name, ``"contacts"`` (every
        contact, ``"skates"`` for the paper's robot) or ``"all"`` (the origin and every
        contact).  The model's names are checked when the points are formed.
    """

    center: tuple[float, float]
    radius: float
    body: str = "platform"

    def __post_init__(self) -> None:
        c = tuple(float(v) for v in self.center)
        if len(c) != 2 or not all(math.isfinite(v) for v in c):
            raise InputError(f"keep_out: center must be 2 finite numbers, got {self.center!r}")
        if not (math.isfinite(self.radius) and self.radius > 0.0):
            raise InputError(f"keep_out: radius must be finite and > 0, got {self.radius!r}")
        if not (isinstance(self.body, str) and self.body):
            raise InputError(f"keep_out: body must be a name, got {self.body!r}")
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "radius", float(self.radius))

    def points(self, full: MechanicalModel, q) -> list:
        """The kept points of configuration ``q`` (CasADi), each a 2-vector: the body
        origin from the model's layout, the contacts from its ``contact_positions``."""
        contacts = tuple(c.name for c in full.robot.contacts)
        body = ALIASES.get(self.body, self.body)
        if body not in body_names(contacts):
            raise InputError(f"keep_out: body must be one of {', '.join(body_names(contacts))}"
                             f", got {self.body!r}")
        out = []
        if body in ("body", "all"):
            out.append(q[full.layout.index("position")])
        positions = full.contact_positions.call([q])
        if body in ("contacts", "all"):
            out.extend(positions)
        elif body in contacts:
            out.append(positions[contacts.index(body)])
        return out

    def node_function(self, full: MechanicalModel) -> tuple[ca.Function, np.ndarray, np.ndarray]:
        """``(g(q), lb, ub)``: ``|p - c|^2 - R^2 >= 0`` for each kept point (smooth)."""
        q = ca.SX.sym("q", len(full.layout))
        c = ca.DM(self.center)
        g = ca.vertcat(*[ca.sumsqr(p - c) - self.radius**2 for p in self.points(full, q)])
        n = g.numel()
        return ca.Function("keep_out", [q], [g]), np.zeros(n), np.full(n, np.inf)

    def clearance(self, full: MechanicalModel, q: np.ndarray) -> float:
        """Smallest ``|p - c| - R`` over the kept points and the rows of ``q`` (n, nq) [m]."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        qs = ca.SX.sym("q", len(full.layout))
        d = ca.vertcat(*[ca.norm_2(p - ca.DM(self.center)) for p in self.points(full, qs)])
        values = np.asarray(ca.Function("distance", [qs], [d]).map(len(q))(q.T), dtype=float)
        return float(values.min() - self.radius)

    def as_dict(self) -> dict:
        """The constraint for reports."""
        return {"center": list(self.center), "radius": self.radius, "body": self.body}


__all__ = ["ALIASES", "BODIES", "KeepOut", "body_names"]
