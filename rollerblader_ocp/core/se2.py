"""The group SE(2) of planar poses ``g = (x, y, theta)``: rotations, body and world velocities.

The one place the planar rotation is written; CasADi and numpy versions share it.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def rotation(theta):
    """The 2x2 rotation ``R(theta)`` as a CasADi expression (``theta`` SX, MX or DM)."""
    c, s = ca.cos(theta), ca.sin(theta)
    return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))


def body_to_world(theta):
    """The 3x3 map ``diag(R(theta), 1)`` from ``xi`` to ``gdot`` (eq. 5 inverted), CasADi."""
    return ca.diagcat(rotation(theta), 1.0)


def rotate(theta, vectors) -> np.ndarray:
    """``R(theta) v`` row by row, numpy: ``theta`` (n,) or scalar, ``vectors`` (n, 2) or (2,)."""
    theta = np.asarray(theta, dtype=float)
    v = np.asarray(vectors, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


def world_velocity(g, xi) -> np.ndarray:
    """Eq. (5) inverted for arrays: ``gdot = (R(theta) (xi_x, xi_y), xi_theta)``, row by row.

    Parameters
    ----------
    g, xi : numpy.ndarray
        Poses and body velocities, shape (n, 3) (or (3,)).

    Returns
    -------
    numpy.ndarray
        World-frame group velocities, shaped like ``xi``.
    """
    g, xi = np.asarray(g, dtype=float), np.asarray(xi, dtype=float)
    lin = rotate(g[..., 2], xi[..., :2])
    return np.concatenate([lin, xi[..., 2:3]], axis=-1)


def body_velocity(g, gdot) -> np.ndarray:
    """Eq. (5): ``xi = (R(theta)^T (xdot, ydot), thetadot)``, row by row (numpy)."""
    g, gdot = np.asarray(g, dtype=float), np.asarray(gdot, dtype=float)
    lin = rotate(-g[..., 2], gdot[..., :2])
    return np.concatenate([lin, gdot[..., 2:3]], axis=-1)


def compose(g, dg) -> tuple[float, float, float]:
    """The pose ``g * dg``: ``dg`` given in the body frame of ``g`` (numpy, one pose)."""
    x, y, theta = (float(v) for v in g)
    dx, dy = rotate(theta, np.asarray(dg[:2], dtype=float))
    return (x + float(dx), y + float(dy), theta + float(dg[2]))


def relative_pose(g0, g1) -> tuple[float, float, float]:
    """``g0^{-1} g1``: the pose ``g1`` seen from the body frame of ``g0``.

    Notes
    -----
    The inverse of :func:`compose`: ``compose(g0, relative_pose(g0, g1)) == g1`` (angles
    not wrapped).
    """
    x0, y0, th0 = (float(v) for v in g0)
    dx, dy = rotate(-th0, np.array([float(g1[0]) - x0, float(g1[1]) - y0]))
    return (float(dx), float(dy), float(g1[2]) - th0)


__all__ = ["body_to_world", "body_velocity", "compose", "relative_pose", "rotate", "rotation",
           "world_velocity"]
