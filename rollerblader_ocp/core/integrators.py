"""Fixed-step integrators built as CasADi Functions."""

from __future__ import annotations

import casadi as ca
import numpy as np

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.quadrature import lagrange_polynomial, lagrange_weights


def gauss_legendre_tableau(s: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Butcher tableau ``(A, b, c)`` of the s-stage Gauss-Legendre method (order 2s).

    Notes
    -----
    The nodes ``c`` are the roots of the shifted Legendre polynomial, all strictly
    inside (0, 1); ``A_ij = int_0^{c_i} l_j`` and ``b_j = int_0^1 l_j`` with ``l_j``
    the Lagrange basis on the nodes.
    """
    if s < 1:
        raise InputError(f"number of stages must be >= 1, got {s}")
    x, _ = np.polynomial.legendre.leggauss(s)
    c = 0.5 * (x + 1.0)
    A = np.zeros((s, s))
    b = np.zeros(s)
    for j in range(s):
        Lj = np.polyint(lagrange_polynomial(c, j))
        b[j] = Lj(1.0) - Lj(0.0)
        A[:, j] = Lj(c) - Lj(0.0)
    return A, b, c


def gauss_legendre_step(f: ca.Function, nz: int, s: int = 3) -> ca.Function:
    """One implicit Gauss-Legendre step ``(t, z, h) -> (z_next, K)`` of ``zdot = f(t, z)``.

    Parameters
    ----------
    f : casadi.Function
        Right-hand side with inputs ``(t, z)`` and one output ``zdot``.
    nz : int
        State dimension.
    s : int
        Number of stages (the method has order 2s).

    Returns
    -------
    casadi.Function
        Inputs ``t, z, h``; outputs ``z_next``, the stage derivatives ``K``
        (an ``nz x s`` matrix) from which the collocation polynomial follows, and
        the infinity norm of the stage residual (a failed Newton solve shows here).

    Notes
    -----
    The right-hand side is evaluated only at the interior nodes
    ``t + c_i h``, never at the step ends.  The stage equations
    ``K_i = f(t + c_i h, z + h sum_j A_ij K_j)`` are solved by Newton's method
    started from the explicit Euler guess ``K_i = f(t + c_i h, z)``.
    """
    A, b, c = gauss_legendre_tableau(s)
    t = ca.SX.sym("t")
    h = ca.SX.sym("h")
    z = ca.SX.sym("z", nz)
    K = ca.SX.sym("K", nz, s)
    resid = []
    for i in range(s):
        zi = z + h * ca.mtimes(K, ca.DM(A[i, :]))
        resid.append(K[:, i] - f(t + c[i] * h, zi))
    G = ca.Function("G", [ca.vec(K), ca.vertcat(t, z, h)], [ca.vertcat(*resid)])
    opts = {"abstol": 1e-12, "abstolStep": 1e-14, "max_iter": 50, "error_on_fail": False}
    solver = ca.rootfinder("gl_stages", "newton", G, opts)
    guess = ca.horzcat(*[f(t + c[i] * h, z) for i in range(s)])
    Kval = ca.reshape(solver(ca.vec(guess), ca.vertcat(t, z, h)), nz, s)
    z_next = z + h * ca.mtimes(Kval, ca.DM(b))
    residual = ca.norm_inf(G(ca.vec(Kval), ca.vertcat(t, z, h)))
    return ca.Function(
        "gl_step", [t, z, h], [z_next, Kval, residual], ["t", "z", "h"], ["z_next", "K", "residual"]
    )


def collocation_derivative(K: np.ndarray, tau: float, s: int = 3) -> np.ndarray:
    """Derivative of the collocation polynomial at the normalized time ``tau`` in [0, 1].

    Parameters
    ----------
    K : numpy.ndarray
        Stage derivatives (``nz x s``) of one Gauss-Legendre step.
    tau : float
        Position inside the step, 0 at its start and 1 at its end.
    s : int
        Number of stages.

    Notes
    -----
    The collocation polynomial's derivative interpolates the stage derivatives at
    the nodes; this gives the state derivative at a step end without evaluating
    the right-hand side there (useful where it has a removable singularity).
    """
    _, _, c = gauss_legendre_tableau(s)
    return np.asarray(K) @ lagrange_weights(c, tau)


def rk4(ode: ca.Function, h: float, steps: int) -> ca.Function:
    """Explicit RK4 over one interval of length ``h`` in ``steps`` equal steps.

    Parameters
    ----------
    ode : casadi.Function
        ``(x, u) -> xdot``.
    h : float
        Interval length [s].
    steps : int
        Number of RK4 steps (the "M" of multiple shooting).

    Returns
    -------
    casadi.Function
        ``(x, u) -> x_next`` as an SX Function, with ``u`` held constant.
    """
    x = ca.SX.sym("x", ode.size1_in(0))
    u = ca.SX.sym("u", ode.size1_in(1))
    return ca.Function("rk4", [x, u], [rk4_steps(ode, x, u, h / steps, steps)], ["x", "u"],
                       ["x_next"])


def rk4_steps(ode: ca.Function, x, u, dt, steps: int):
    """``steps`` classical RK4 steps of length ``dt`` from ``x`` with ``u`` held constant."""
    xk = x
    for _ in range(steps):
        k1 = ode(xk, u)
        k2 = ode(xk + 0.5 * dt * k1, u)
        k3 = ode(xk + 0.5 * dt * k2, u)
        k4 = ode(xk + dt * k3, u)
        xk = xk + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return xk


def rk4_scaled(ode: ca.Function, steps: int) -> ca.Function:
    """Explicit RK4 over one interval whose length ``h`` is an input (a free final time).

    Parameters
    ----------
    ode : casadi.Function
        ``(x, u) -> xdot``.
    steps : int
        Number of RK4 steps per interval.

    Returns
    -------
    casadi.Function
        ``(x, u, h) -> x_next`` as an SX Function, with ``u`` held constant.
    """
    h = ca.SX.sym("h")
    x = ca.SX.sym("x", ode.size1_in(0))
    u = ca.SX.sym("u", ode.size1_in(1))
    return ca.Function("rk4_scaled", [x, u, h], [rk4_steps(ode, x, u, h / steps, steps)],
                       ["x", "u", "h"], ["x_next"])


def cvodes(name: str, dae: dict, tf, tol: float, max_steps: int) -> ca.Function:
    """The one wrapper of SUNDIALS' CVODES: ``dae`` integrated from 0 to ``tf``.

    Parameters
    ----------
    name : str
        The Function's name.
    dae : dict
        CasADi's ``{"x": ..., "ode": ...}`` (with ``"t"`` or ``"p"`` as needed).
    tf : float or sequence of float
        Final time, or an increasing output grid (then ``xf`` has one column per time).
    tol : float
        Absolute and relative tolerance.
    max_steps : int
        CVODES's ``max_num_steps`` per output interval.
    """
    opts = {"abstol": tol, "reltol": tol, "max_num_steps": max_steps}
    return ca.integrator(name, "cvodes", dae, 0.0, tf, opts)
