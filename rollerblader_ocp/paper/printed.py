"""The paper's printed expanded equations, transcribed verbatim for the errata check only.

Nothing in the toolkit computes with these.  They exist so that a test can compare
each printed formula against the symbolic derivation in :mod:`.full` and
:mod:`.reduced` and pin down every discrepancy (see ``docs/errata.md``).
All functions take plain floats / numpy arrays.
"""

from __future__ import annotations

import numpy as np

from rollerblader_ocp.paper.parameters import Parameters


def lagrangian_eq4(r, rdot, xi, params: Parameters) -> float:
    """Eq. (4) as printed: L in body velocity ``xi = (xi_x, xi_y, xi_theta)``."""
    g1, d1, g2, d2 = r
    g1d, d1d, g2d, d2d = rdot
    xx, xy, xt = xi
    m, M, Ic, Ip, b = params.m, params.M, params.Ic, params.Ip, params.b
    w1, w2 = xt + g1d, xt + g2d
    return 0.5 * (
        (M + 2 * m) * xx**2
        + (M + 2 * m) * xy**2
        + Ip * w1**2
        + Ip * w2**2
        + (Ic + 2 * m * b**2) * xt**2
        + m * (
            d1d**2 + d2d**2 + d1**2 * w1**2 + d2**2 * w2**2
            + (2 * d1 * np.cos(g1) * w1 - 2 * d2 * np.cos(g2) * w2
               + 2 * d1d * np.sin(g1) + 2 * d2d * np.sin(g2)) * xx
            + 2 * b * d1 * xt * np.cos(g1) * w1
            + 2 * b * d2 * xt * np.cos(g2) * w2
            + (2 * b * d1d * np.sin(g1) + 2 * b * d2d * np.sin(g2)) * xt
            + (2 * d1 * np.sin(g1) * w1 - 2 * d2 * np.sin(g2) * w2 + 2 * d2d * np.cos(g2)) * xy
        )
    )


def constraint_eq6(q, params: Parameters) -> np.ndarray:
    """Eq. (6) as printed: coefficients of qdot."""
    _, _, th, g1, _, _, _ = q
    return np.array([-np.sin(th + g1), np.cos(th + g1), -params.b * np.sin(g1), 0, -1, 0, 0])


def constraint_eq7(q, params: Parameters) -> np.ndarray:
    """Eq. (7) as printed: coefficients of qdot."""
    _, _, th, _, _, g2, _ = q
    return np.array([-np.sin(th + g2), np.cos(th + g2), params.b * np.sin(g2), 0, 0, 0, 1])


def one_form_omega2(q, params: Parameters) -> np.ndarray:
    """The one-form omega_q^2 as printed after eq. (7)."""
    _, _, th, _, _, g2, _ = q
    return np.array([-np.sin(th + g2), np.cos(th + g2), -params.b * np.sin(g2), 0, 0, 0, 1])


def distribution_basis_eq8(q, params: Parameters) -> np.ndarray:
    """The printed basis xi_Q^1..xi_Q^5 of D_q with eq. (8), as columns of a 7x5 matrix."""
    _, _, th, g1, _, g2, _ = q
    s = np.sin(g1 - g2)
    b = params.b
    a1 = -b * (np.cos(g2 + th) * np.sin(g1) + np.cos(g1 + th) * np.sin(g2))
    a2 = -b * (np.sin(g2) * np.sin(g1 + th) + np.sin(g1) * np.sin(g2 + th))
    a3 = np.sin(g1 - g2)
    with np.errstate(divide="ignore", invalid="ignore"):
        cols = [
            [-np.cos(g1 + th) / s, -np.sin(g1 + th) / s, 0, 0, 0, 0, 1],
            [0, 0, 0, 0, 0, 1, 0],
            [-np.cos(g2 + th) / s, -np.sin(g2 + th) / s, 0, 0, 1, 0, 0],
            [0, 0, 0, 1, 0, 0, 0],
            [a1, a2, a3, 0, 0, 0, 0],
        ]
    return np.array(cols, dtype=float).T


def rotation_centre(q, params: Parameters) -> np.ndarray:
    """Centre of rotation as printed in Sec. IV-B: ``(a2/a3, a1/a3)`` relative to the platform."""
    a1, a2, a3 = distribution_basis_eq8(q, params)[0:3, 4]
    return np.array([a2 / a3, a1 / a3])


def angular_momentum_p_prime(q, qdot, params: Parameters) -> float:
    """``p'`` as printed in Sec. IV-B (platform and legs only)."""
    a1, a2, a3 = distribution_basis_eq8(q, params)[0:3, 4]
    xd, yd, thd, g1d, _, g2d, _ = qdot
    return (
        params.Ic * thd + params.M * xd * a1 / a3 + params.M * yd * a2 / a3
        + params.Ip * (thd + g1d) + params.Ip * (thd + g2d)
    )
