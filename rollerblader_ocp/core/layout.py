"""State layouts: the names and index groups of every vector the toolkit passes around.

One :class:`Layout` per vector (configuration ``q``, inputs ``u``, the state of each
control model), so that no module reaches into a vector by a bare slice.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rollerblader_ocp.core.errors import InputError


@dataclass(frozen=True)
class Layout:
    """Names of the entries of a vector and named groups of indices.

    Parameters
    ----------
    names : tuple of str
        Entry names, in order.
    groups : dict of str to tuple of int
        Named index groups (for example ``"shape"``).

    Raises
    ------
    InputError
        If names repeat or a group index is out of range.
    """

    names: tuple[str, ...]
    groups: dict[str, tuple[int, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(set(self.names)) != len(self.names):
            raise InputError(f"layout names repeat: {self.names}")
        for key, idx in self.groups.items():
            if any(not 0 <= i < len(self.names) for i in idx):
                raise InputError(f"layout group {key!r} indexes outside 0..{len(self.names) - 1}")

    def __len__(self) -> int:
        return len(self.names)

    def index(self, group: str) -> list[int]:
        """Indices of ``group``, or of the single entry named ``group``."""
        if group in self.groups:
            return list(self.groups[group])
        if group in self.names:
            return [self.names.index(group)]
        raise KeyError(f"no group or entry {group!r} in layout {self.names}")

    def group_names(self, group: str) -> tuple[str, ...]:
        """Entry names of ``group``."""
        return tuple(self.names[i] for i in self.index(group))

    def take(self, values, group: str) -> np.ndarray:
        """The entries of ``group`` along the last axis of ``values``.

        A group of consecutive entries is taken as a slice (a view, as ``z[:, 7:12]``
        would be), any other as a copy.
        """
        idx = self.index(group)
        if not idx:  # an empty group (a robot without joints has no shape)
            return np.asarray(values)[..., :0]
        if idx == list(range(idx[0], idx[-1] + 1)):
            return np.asarray(values)[..., idx[0]:idx[-1] + 1]
        return np.asarray(values)[..., idx]

    def renamed(self, suffix: str) -> Layout:
        """The same layout with ``suffix`` appended to every name (``"dot"`` for rates)."""
        return Layout(tuple(f"{n}{suffix}" for n in self.names), dict(self.groups))


Q = Layout(
    ("x", "y", "theta", "gamma1", "d1", "gamma2", "d2"),
    {"pose": (0, 1, 2), "position": (0, 1), "shape": (3, 4, 5, 6), "gamma": (3, 5),
     "d": (4, 6), "free": (0, 1, 2, 3, 5), "slaved": (4, 6)},
)
"""The configuration ``q = (g, r)``: pose ``g = (x, y, theta)`` and shape ``r``.

``free`` are the coordinates whose velocities are independent; the velocities of the
``slaved`` ones (``d1``, ``d2``) are fixed by the skate constraints (eq. 6-7).
"""

QDOT = Q.renamed("dot")
"""The velocity ``qdot``, grouped like ``q``."""

R = Layout(("gamma1", "d1", "gamma2", "d2"), {"gamma": (0, 2), "d": (1, 3)})
"""The shape ``r``."""

XI = Layout(("xi_x", "xi_y", "xi_theta"), {"linear": (0, 1), "angular": (2,)})
"""The body velocity ``xi`` (eq. 5)."""

V = Layout(("xdot", "ydot", "thetadot", "gamma1dot", "gamma2dot"), {"pose": (0, 1, 2)})
"""The minimal velocities ``v`` of the full model, ``qdot = B(q) v``."""

U = Layout(("tau_gamma1", "f_d1", "tau_gamma2", "f_d2"), {"tau": (0, 2), "f": (1, 3)})
"""The inputs, acting on ``(gamma1, d1, gamma2, d2)``."""

FULL_STATE = Layout(
    Q.names + V.names,
    {"q": tuple(range(7)), "pose": (0, 1, 2), "shape": (3, 4, 5, 6), "v": tuple(range(7, 12))},
)
"""State ``z = (q, v)`` of the full (minimal-velocity) control model."""

REDUCED_STATE = Layout(
    Q.names + R.renamed("dot").names + ("p",),
    {"q": tuple(range(7)), "pose": (0, 1, 2), "shape": (3, 4, 5, 6),
     "rdot": (7, 8, 9, 10), "p": (11,)},
)
"""State ``z = (g, r, rdot, p)`` of the reduced control model (eq. 15-17)."""

__all__ = ["FULL_STATE", "Layout", "Q", "QDOT", "R", "REDUCED_STATE", "U", "V", "XI"]
