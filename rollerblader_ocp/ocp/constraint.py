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

SYNONYMS = {"platform": "body"}
"""Other names of the body frame's origin (the paper calls the body its platform)."""
KIND_GROUPS = {"skate": "skates", "wheel": "wheels"}
"""The name of every contact of one kind, for a robot that has contacts of that kind."""


def body_names(contacts: tuple[tuple[str, str], ...]) -> tuple[str, ...]:
    """What may keep out on a robot with these ``(name, kind)`` contacts, the default first:
    ``"body"`` (the body frame's origin; also ``"platform"``), each contact, ``"contacts"``
    (every contact), ``"skates"`` or ``"wheels"`` (every contact of that kind, where the robot
    has one) and ``"all"`` (the origin and every contact)."""
    kinds = {kind for _, kind in contacts}
    groups = tuple(group for kind, group in KIND_GROUPS.items() if kind in kinds)
    return ("body", *SYNONYMS, *(name for name, _ in contacts), "contacts", *groups, "all")


def kept_names(body: str, contacts: tuple[tuple[str, str], ...]) -> tuple[str, ...]:
    """The elements a keep-out ``body`` keeps out on a robot with these ``(name, kind)``
    contacts: ``"body"`` (the body frame's origin) and contact names, in that order."""
    body = SYNONYMS.get(body, body)
    kind = next((k for k, group in KIND_GROUPS.items() if group == body), None)
    origin = ("body",) if body in ("body", "all") else ()
    return origin + tuple(name for name, contact_kind in contacts
                          if body in ("contacts", "all", name) or contact_kind == kind)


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
        Which points keep out (:func:`body_names`): ``"body"`` (the body frame's origin, also
        ``"platform"``), a contact's name, ``"contacts"`` (every contact), ``"skates"`` or
        ``"wheels"`` (every contact of that kind) or ``"all"`` (the origin and every
        contact).  The model's names are checked when the points are formed.
    """

    center: tuple[float, float]
    radius: float
    body: str = "body"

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
        contacts = tuple((c.name, c.kind) for c in full.robot.contacts)
        names = body_names(contacts)
        if self.body not in names:
            raise InputError(f"keep_out: body must be one of {', '.join(names)}, got "
                             f"{self.body!r}")
        kept = kept_names(self.body, contacts)
        out = [q[full.layout.index("position")]] if "body" in kept else []
        positions = full.contact_positions.call([q])
        out += [s for (name, _), s in zip(contacts, positions, strict=True) if name in kept]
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


__all__ = ["KIND_GROUPS", "SYNONYMS", "KeepOut", "body_names", "kept_names"]
