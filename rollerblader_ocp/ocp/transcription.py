"""Transcriptions of a continuous-time OCP into an NLP, solved by Ipopt.

The model-agnostic :class:`Ocp` says what to solve; a transcription strategy says how:
:class:`MultipleShooting` here, :class:`~rollerblader_ocp.ocp.collocation.DirectCollocation`
beside it.  A strategy has ``grid(T)`` and ``build(ocp, ipopt, progress)``, which returns an
:class:`IpoptNlp`; ``IpoptNlp.solve(X0, U0)`` returns an :class:`NlpResult`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollerblader_ocp import interrupts
from rollerblader_ocp.errors import ComputationError, InputError
from rollerblader_ocp.integrators import rk4

DEFAULT_IPOPT = {"max_iter": 3000, "tol": 1e-8, "print_level": 0, "sb": "yes"}


@dataclass(frozen=True)
class Ocp:
    """Minimum-effort OCP: ``min int_0^T u^T W u dt`` s.t. ``zdot = ode(z, u)`` and bounds.

    Parameters
    ----------
    ode : casadi.Function
        ``(z, u) -> zdot``.
    horizon : float
        T [s].
    x0, xf : numpy.ndarray
        Fixed initial and final states.
    x_lb, x_ub, u_lb, u_ub : numpy.ndarray
        Box bounds on states (at the nodes) and controls (``+-inf`` allowed).
    weights : numpy.ndarray
        Diagonal of W.
    """

    ode: ca.Function
    horizon: float
    x0: np.ndarray
    xf: np.ndarray
    x_lb: np.ndarray
    x_ub: np.ndarray
    u_lb: np.ndarray
    u_ub: np.ndarray
    weights: np.ndarray

    @property
    def nx(self) -> int:
        """State dimension."""
        return int(self.ode.size1_in(0))

    @property
    def nu(self) -> int:
        """Control dimension."""
        return int(self.ode.size1_in(1))


@dataclass(frozen=True)
class NlpResult:
    """What one Ipopt run returned, on the transcription's grid."""

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    cost: float
    status: str
    success: bool
    iterations: int
    wall_time_s: float
    stats: dict


class IterationMonitor(ca.Callback):
    """Ipopt iteration callback: a progress line every ``every`` iterations (if ``report``),
    and a stop request once SIGINT or SIGTERM has arrived (:mod:`rollerblader_ocp.interrupts`).
    """

    def __init__(self, nw: int, ng: int, lbg, ubg, report: Callable[[str], None] | None,
                 every: int):
        ca.Callback.__init__(self)
        self.nw, self.ng, self.report, self.every = nw, ng, report, every
        self.lbg, self.ubg = np.asarray(lbg).ravel(), np.asarray(ubg).ravel()
        self.iteration = 0
        self.construct("progress", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nw)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        if interrupts.requested():
            return [1]  # a non-zero return asks Ipopt to stop (User_Requested_Stop)
        if self.report is not None and self.iteration % self.every == 0:
            g = np.asarray(arg[ca.nlpsol_out().index("g")]).ravel()
            inf = float(np.max(np.maximum(self.lbg - g, g - self.ubg), initial=0.0))
            f = float(arg[ca.nlpsol_out().index("f")])
            self.report(f"  iter {self.iteration:5d}  objective {f:13.6e}  inf_pr {inf:9.2e}")
        self.iteration += 1
        return [0]


class MultipleShooting:
    """Direct multiple shooting with explicit RK4 and piecewise-constant controls.

    Parameters
    ----------
    intervals : int
        Number of shooting intervals N.
    steps_per_interval : int
        RK4 steps M per interval.

    threads : int
        Worker threads for evaluating the N intervals (``map`` with ``"thread"``).

    Notes
    -----
    Decision variables: the states ``X_0..X_N`` at the nodes and the controls
    ``U_0..U_{N-1}``.  Constraints: continuity ``F(X_k, U_k) = X_{k+1}`` where ``F``
    is M RK4 steps; fixed ``X_0`` and ``X_N`` and the box bounds enter as variable
    bounds.  Cost: ``sum_k h U_k^T W U_k`` (exact for piecewise-constant controls).
    The interval map ``F`` is an SX Function (RK4 of the SX model), called on MX
    decision variables through ``F.map(N)``: CasADi then builds the exact Hessian
    of the Lagrangian as a map of per-interval SX derivative functions.  Expanding
    the whole NLP into one SX graph instead gives the same iterations but takes
    about 35 s to build (see ``benchmarks/README.md``).
    """

    def __init__(self, intervals: int, steps_per_interval: int, threads: int = 2) -> None:
        if intervals < 1 or steps_per_interval < 1 or threads < 1:
            raise InputError("intervals, steps_per_interval and threads must be >= 1")
        self.intervals = intervals
        self.steps_per_interval = steps_per_interval
        self.threads = threads

    def grid(self, horizon: float) -> np.ndarray:
        """Node times ``t_0..t_N``."""
        return np.linspace(0.0, horizon, self.intervals + 1)

    def build(self, ocp: Ocp, ipopt: dict | None = None, progress=None) -> IpoptNlp:
        """Transcribe ``ocp`` and create the Ipopt solver.

        Parameters
        ----------
        ocp : Ocp
            The problem.
        ipopt : dict, optional
            Ipopt options (without the ``ipopt.`` prefix), merged over the defaults.
        progress : callable, optional
            Called with one line of text every 20 iterations.
        """
        N = self.intervals
        F = rk4(ocp.ode, ocp.horizon / N, self.steps_per_interval)
        X = ca.MX.sym("X", ocp.nx, N + 1)
        U = ca.MX.sym("U", ocp.nu, N)
        g = ca.vec(mapped(F, N, self.threads)(X[:, :N], U) - X[:, 1:])
        empty = (np.zeros(0), np.zeros(0))
        return IpoptNlp(ocp, self.grid(ocp.horizon), X, U, ca.MX(0, 1), empty, g,
                        ipopt or {}, progress)


class IpoptNlp:
    """An NLP over node states ``X`` (nx x N+1), controls ``U`` (nu x N) and extra variables.

    Transcription strategies build the constraints and call this to create the Ipopt
    solver; the node states and controls come first in the decision vector so that
    every strategy returns the same :class:`NlpResult`.

    Parameters
    ----------
    ocp : Ocp
        The problem (bounds, boundary states and weights).
    t : numpy.ndarray
        Node times.
    X, U : casadi.MX
        Node states and controls.
    extra : casadi.MX
        Additional variables (a column; may be empty).
    extra_bounds : tuple of numpy.ndarray
        Bounds of the extra variables.
    g : casadi.MX
        Equality constraints ``g = 0``.
    ipopt : dict
        Ipopt options over :data:`DEFAULT_IPOPT`.
    progress : callable or None
        Progress reporter.
    extra_guess : callable, optional
        ``(X0, U0) -> initial values of the extra variables`` (default: none).
    """

    def __init__(self, ocp: Ocp, t, X, U, extra, extra_bounds, g, ipopt: dict, progress,
                 extra_guess: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
                 ) -> None:
        N = U.shape[1]
        self.t, self.N, self.nx, self.nu = t, N, ocp.nx, ocp.nu
        h = ocp.horizon / N
        f = h * ca.sum2(ca.mtimes(ca.DM(ocp.weights).T, U**2))
        w = ca.vertcat(ca.vec(X), ca.vec(U), extra)
        lbx = np.tile(ocp.x_lb[:, None], (1, N + 1))
        ubx = np.tile(ocp.x_ub[:, None], (1, N + 1))
        lbx[:, 0] = ubx[:, 0] = ocp.x0
        lbx[:, N] = ubx[:, N] = ocp.xf
        self.lbw = np.concatenate([lbx.ravel(order="F"), np.tile(ocp.u_lb, N), extra_bounds[0]])
        self.ubw = np.concatenate([ubx.ravel(order="F"), np.tile(ocp.u_ub, N), extra_bounds[1]])
        self.ng = int(g.numel())
        opts = {"print_time": False, "show_eval_warnings": False,
                "ipopt": {**DEFAULT_IPOPT, **ipopt}}
        self.monitor = IterationMonitor(w.numel(), self.ng, np.zeros(self.ng),
                                        np.zeros(self.ng), progress, every=20)
        opts["iteration_callback"] = self.monitor
        self.extra_guess = extra_guess or (lambda X0, U0: np.zeros(0))
        self.solver = ca.nlpsol("rollerblader", "ipopt", {"x": w, "f": f, "g": g}, opts)

    def solve(self, X0: np.ndarray, U0: np.ndarray) -> NlpResult:
        """Solve from the guess ``X0`` (N+1, nx) and ``U0`` (N, nu)."""
        X0, U0 = np.asarray(X0, dtype=float), np.asarray(U0, dtype=float)
        w0 = np.concatenate([X0.ravel(), U0.ravel(), self.extra_guess(X0, U0)])
        w0 = np.clip(w0, self.lbw, self.ubw)
        self.monitor.iteration = 0
        start = time.perf_counter()
        with interrupts.native():  # a signal stops Ipopt through the monitor, raises after
            try:
                sol = self.solver(x0=w0, lbx=self.lbw, ubx=self.ubw, lbg=0.0, ubg=0.0)
            except RuntimeError as exc:  # raised inside CasADi/Ipopt (std::bad_alloc, ...)
                raise ComputationError(f"Ipopt failed inside CasADi: {native_reason(exc)}") \
                    from None
        wall = time.perf_counter() - start
        stats = self.solver.stats()
        w = np.asarray(sol["x"], dtype=float).ravel()
        nX, nU = self.nx * (self.N + 1), self.nu * self.N
        X = w[:nX].reshape(self.N + 1, self.nx)
        U = w[nX:nX + nU].reshape(self.N, self.nu)
        keep = ("return_status", "success", "iter_count", "t_wall_total", "t_proc_total",
                "n_call_nlp_f", "n_call_nlp_grad_f", "n_call_nlp_hess_l", "n_call_nlp_jac_g")
        clean = {}
        for key in keep:
            if key in stats:
                value = stats[key]
                clean[key] = value if isinstance(value, bool | int | float | str) else str(value)
        return NlpResult(
            t=self.t, X=X, U=U, cost=float(sol["f"]), status=str(stats.get("return_status")),
            success=bool(stats.get("success", False)), iterations=int(stats.get("iter_count", 0)),
            wall_time_s=wall, stats=clean,
        )


def native_reason(exc: BaseException) -> str:
    """The informative last line of an error raised inside CasADi's compiled code."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    text = lines[-1] if lines else type(exc).__name__
    if "bad_alloc" in str(exc):
        text = "out of memory (std::bad_alloc); lower the problem size or the --limit values"
    return text[:200]


def mapped(F: ca.Function, N: int, threads: int) -> ca.Function:
    """``F`` mapped over ``N`` columns, evaluated by ``threads`` threads when more than one."""
    return F.map(N, "thread", threads) if threads > 1 else F.map(N)
