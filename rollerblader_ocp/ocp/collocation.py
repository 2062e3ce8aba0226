"""Direct collocation: a second transcription beside multiple shooting."""

from __future__ import annotations

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.quadrature import lagrange_polynomial
from rollerblader_ocp.ocp.transcription import Dynamics, Ocp, Transcription, mapped


def collocation_coefficients(degree: int, scheme: str = "legendre"):
    """Collocation times ``tau`` (with 0 first), derivative matrix ``C`` and end weights ``D``.

    Notes
    -----
    With Lagrange polynomials ``l_r`` on ``tau_0 = 0, tau_1..tau_d``, the state on an interval
    is ``x(t_k + tau h) = sum_r l_r(tau) X_{k,r}``; ``C[r, j] = l_r'(tau_j)`` and
    ``D[r] = l_r(1)``.
    """
    tau = np.append(0.0, ca.collocation_points(degree, scheme))
    C = np.zeros((degree + 1, degree + 1))
    D = np.zeros(degree + 1)
    for r in range(degree + 1):
        lr = lagrange_polynomial(tau, r)
        D[r] = lr(1.0)
        C[r] = np.polyder(lr)(tau)
    return tau, C, D


class DirectCollocation(Transcription):
    """Direct collocation with Legendre points and piecewise-constant controls.

    Parameters
    ----------
    intervals : int
        Number of intervals N.
    degree : int
        Collocation points per interval d (order 2d at the interval ends).
    threads : int
        Worker threads for the interval map.
    evaluation : Evaluation, optional
        Virtual machine or compiled library (:mod:`rollerblader_ocp.ocp.compiled`).

    Notes
    -----
    Extra decision variables: the collocation states ``X_{k,1..d}``.  Constraints: the
    collocation equations ``sum_r C[r, j] X_{k,r} = h f(X_{k,j}, U_k)`` and continuity
    ``sum_r D[r] X_{k,r} = X_{k+1}``.  The bounds apply at the nodes and at the
    collocation points.  Same :class:`Ocp`, same :class:`NlpResult` as
    :class:`~rollerblader_ocp.ocp.transcription.MultipleShooting`; ``h = T / N`` is an
    input of the interval function (T is the NLP's parameter, or a variable when free).
    """

    def __init__(self, intervals: int, degree: int = 3, threads: int = 2,
                 evaluation=None) -> None:
        if degree < 1:
            raise InputError("degree must be >= 1")
        super().__init__(intervals, threads, evaluation)
        self.degree = degree

    def dynamics(self, ocp: Ocp, X: ca.MX, U: ca.MX, h: ca.MX) -> Dynamics:
        """Collocation equations and continuity; the collocation states as extra variables."""
        N, d, nx, nu = self.intervals, self.degree, ocp.nx, ocp.nu
        tau, C, D = collocation_coefficients(d)
        xk, xc, uk = ca.SX.sym("xk", nx), ca.SX.sym("xc", nx, d), ca.SX.sym("uk", nu)
        hs = ca.SX.sym("h")
        pts = ca.horzcat(xk, xc)
        resid = [ca.mtimes(pts, ca.DM(C[:, j])) - hs * ocp.ode(xc[:, j - 1], uk)
                 for j in range(1, d + 1)]
        G = ca.Function("interval", [xk, ca.vec(xc), uk, hs],
                        [ca.vertcat(*resid), ca.mtimes(pts, ca.DM(D))])
        Xc = ca.MX.sym("Xc", nx * d, N)
        coll, xend = mapped(G, N, self.threads)(X[:, :N], Xc, U, ca.repmat(h, 1, N))

        def extra_guess(X0: np.ndarray, U0: np.ndarray) -> np.ndarray:
            # collocation states interpolated linearly between the guessed nodes
            s = tau[1:]
            return np.concatenate([(1 - sj) * X0[k] + sj * X0[k + 1]
                                   for k in range(N) for sj in s])

        return Dynamics(ca.vertcat(ca.vec(coll), ca.vec(xend - X[:, 1:])), ca.vec(Xc),
                        np.tile(ocp.x_lb, d * N), np.tile(ocp.x_ub, d * N), extra_guess)
