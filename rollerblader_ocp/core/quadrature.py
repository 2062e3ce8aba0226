"""Lagrange polynomials on a set of nodes, and composite Gauss-Legendre quadrature.

Shared by the Gauss-Legendre integrator, direct collocation, the closed-form gait
quadratures and the baseline efforts, so that each is written once.
"""

from __future__ import annotations

import numpy as np


def lagrange_polynomial(nodes: np.ndarray, j: int) -> np.poly1d:
    """The Lagrange basis polynomial ``l_j`` on ``nodes``: ``l_j(nodes[k]) = delta_jk``."""
    nodes = np.asarray(nodes, dtype=float)
    others = np.delete(nodes, j)
    return np.poly1d(np.poly(others) / np.prod(nodes[j] - others))


def lagrange_weights(nodes: np.ndarray, tau: float) -> np.ndarray:
    """``(l_0(tau), ..., l_s(tau))``: the weights interpolating values at ``nodes`` at ``tau``."""
    nodes = np.asarray(nodes, dtype=float)
    weights = np.empty(len(nodes))
    for j in range(len(nodes)):
        others = np.delete(nodes, j)
        weights[j] = np.prod(tau - others) / np.prod(nodes[j] - others)
    return weights


def gauss_panels(t0: float, t1: float, panels: int, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of composite Gauss-Legendre quadrature on ``[t0, t1]``.

    Parameters
    ----------
    t0, t1 : float
        The interval.
    panels : int
        Number of equal panels.
    order : int
        Gauss-Legendre nodes per panel (exact for polynomials of degree ``2 order - 1``).

    Returns
    -------
    tuple of numpy.ndarray
        ``t`` and ``w`` (each ``panels * order``), panel by panel, such that
        ``sum(w * f(t))`` approximates ``int_{t0}^{t1} f dt``.

    Notes
    -----
    Every node lies strictly inside its panel, so integrands with removable
    singularities at the panel ends (the paper's gaits at ``gamma = 0``) are never
    evaluated there.  A node is placed as ``t_k + h/2 (x + 1)`` from its panel's left
    end ``t_k``: the inputs that drive the paper's rotary gait are sensitive to the last
    bit of t (a change of one ulp moves them by up to 5e-5 relative), and this placement
    keeps its committed baseline effort bit for bit.
    """
    x, wq = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(t0, t1, panels + 1)
    half = 0.5 * np.diff(edges)
    t = (edges[:-1, None] + half[:, None] * (x[None, :] + 1.0)).ravel()
    w = (half[:, None] * wq[None, :]).ravel()
    return t, w


__all__ = ["gauss_panels", "lagrange_polynomial", "lagrange_weights"]
