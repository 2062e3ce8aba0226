"""Transcriptions of a continuous-time OCP into an NLP, solved by Ipopt.

The model-agnostic :class:`Ocp` says what to solve; a transcription strategy says how:
:class:`MultipleShooting` here, :class:`~rollerblader_ocp.ocp.collocation.DirectCollocation`
beside it.  A strategy has ``grid(T)`` and ``build(ocp, ipopt, progress)``, which returns an
:class:`IpoptNlp`; ``IpoptNlp.solve(X0, U0)`` returns an :class:`NlpResult`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import ComputationError, InputError
from rollerblader_ocp.core.integrators import rk4_scaled
from rollerblader_ocp.ocp.compiled import Evaluation
from rollerblader_ocp.ocp.history import IterationHistory
from rollerblader_ocp.ocp.objective import Effort, Term

DEFAULT_IPOPT = {"max_iter": 3000, "tol": 1e-8, "print_level": 0, "sb": "yes"}
WARM_START_IPOPT = {"warm_start_init_point": "yes", "warm_start_bound_push": 1e-9,
                    "warm_start_slack_bound_push": 1e-9, "warm_start_mult_bound_push": 1e-9,
                    "mu_init": 1e-9}
"""Ipopt options of a restart from a saved primal-dual point."""


@dataclass(frozen=True)
class PathConstraint:
    """``lb <= g(x_k) <= ub`` at every node ``k``; ``g`` maps a model state to a column."""

    g: ca.Function
    lb: np.ndarray
    ub: np.ndarray


@dataclass(frozen=True)
class BoundaryLink:
    """Boundary conditions that tie the two ends together: ``residual(X_0, X_N, c) = 0``.

    ``start_free`` and ``end_free`` (boolean masks of length nx) mark the entries of
    ``x0`` and ``xf`` that are decision variables within the state bounds instead of fixed.
    ``constants`` is the value of ``c`` (a periodic gait's displacement), which enters the
    NLP as a parameter.
    """

    residual: ca.Function
    start_free: np.ndarray
    end_free: np.ndarray
    constants: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass(frozen=True)
class Ocp:
    """A continuous-time OCP in a model's coordinates: ``min sum(terms)`` s.t. ``zdot =
    ode(z, u)``, fixed boundary states, box bounds and path constraints.

    Parameters
    ----------
    ode : casadi.Function
        ``(z, u) -> zdot``.
    horizon : float
        T [s]; with ``horizon_bounds`` the initial guess of the free final time.
    x0, xf : numpy.ndarray
        Fixed initial and final states.
    x_lb, x_ub, u_lb, u_ub : numpy.ndarray
        Box bounds on states (at the nodes) and controls (``+-inf`` allowed).
    weights : numpy.ndarray
        Diagonal of W of the default effort term.
    terms : tuple of Term, optional
        The objective terms; ``None`` means ``(Effort(weights),)``.
    path : tuple of PathConstraint
        Constraints at every node.
    horizon_bounds : (float, float), optional
        ``(lo, hi)`` of a free final time T; ``None`` fixes T = ``horizon``.
    link : BoundaryLink, optional
        Equality constraints between the end states (periodicity), which also frees the
        entries of ``x0`` and ``xf`` it marks.
    node_bounds : (lb, ub), optional
        Per-node state bounds, two (N+1, nx) arrays intersected with ``x_lb``, ``x_ub``
        (e.g. a shape path pinned at the nodes); applied before the fixed ends.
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
    terms: tuple[Term, ...] | None = None
    path: tuple[PathConstraint, ...] = ()
    horizon_bounds: tuple[float, float] | None = None
    link: BoundaryLink | None = None
    node_bounds: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def nx(self) -> int:
        """State dimension."""
        return int(self.ode.size1_in(0))

    @property
    def nu(self) -> int:
        """Control dimension."""
        return int(self.ode.size1_in(1))

    @property
    def objective(self) -> tuple[Term, ...]:
        """The objective terms (the effort with ``weights`` by default)."""
        return self.terms if self.terms is not None else (Effort(tuple(self.weights)),)

    @property
    def free_time(self) -> bool:
        """Whether T is a decision variable."""
        return self.horizon_bounds is not None


@dataclass(frozen=True)
class NlpResult:
    """What one Ipopt run returned, on the transcription's grid.

    ``T`` is the horizon (the optimum of a free final time); ``w``, ``lam_x`` and ``lam_g``
    are the whole primal-dual point, for warm starts.
    """

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    cost: float
    status: str
    success: bool
    iterations: int
    wall_time_s: float
    stats: dict
    T: float = float("nan")
    w: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lam_x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lam_g: np.ndarray = field(default_factory=lambda: np.zeros(0))
    history: IterationHistory | None = None


@dataclass(frozen=True)
class Dynamics:
    """What a transcription's hook adds: equality constraints ``g = 0`` and extra variables
    (a column, with bounds and a guess built from the node guess)."""

    g: ca.MX
    extra: ca.MX = field(default_factory=lambda: ca.MX(0, 1))
    extra_lb: np.ndarray = field(default_factory=lambda: np.zeros(0))
    extra_ub: np.ndarray = field(default_factory=lambda: np.zeros(0))
    extra_guess: Callable[[np.ndarray, np.ndarray], np.ndarray] = (
        lambda X0, U0: np.zeros(0))


class IterationMonitor(ca.Callback):
    """Ipopt iteration callback: a progress line every ``every`` iterations (if ``report``),
    and a stop request once SIGINT or SIGTERM has arrived (:mod:`rollerblader_ocp.core.interrupts`).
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


class Transcription:
    """A direct transcription: node states ``X_0..X_N``, piecewise-constant inputs
    ``U_0..U_{N-1}`` and, for a free final time, T.

    The base class builds what every transcription shares (variables, boundary states and
    box bounds, objective terms, path constraints at the nodes, a free T) and asks the
    hook :meth:`dynamics` only for the dynamics constraints and any extra variables.

    Parameters
    ----------
    intervals : int
        Number of intervals N.
    threads : int
        Worker threads for the interval map.
    evaluation : Evaluation, optional
        How the NLP's functions are evaluated: CasADi's virtual machine (the default,
        ``Evaluation("never")``) or a compiled library from the cache
        (:mod:`rollerblader_ocp.ocp.compiled`).
    """

    def __init__(self, intervals: int, threads: int = 2,
                 evaluation: Evaluation | None = None) -> None:
        if intervals < 1 or threads < 1:
            raise InputError("intervals and threads must be >= 1")
        self.intervals, self.threads = intervals, threads
        self.evaluation = evaluation or Evaluation("never")

    def grid(self, horizon: float) -> np.ndarray:
        """Node times ``t_0..t_N`` for horizon T."""
        return np.linspace(0.0, horizon, self.intervals + 1)

    def dynamics(self, ocp: Ocp, X: ca.MX, U: ca.MX, h) -> Dynamics:
        """The dynamics constraints for interval length ``h`` (a float, or MX for free T)."""
        raise NotImplementedError

    def build(self, ocp: Ocp, ipopt: dict | None = None, progress=None,
              counted: bool = True) -> IpoptNlp:
        """Transcribe ``ocp`` and create the Ipopt solver.

        Parameters
        ----------
        ocp : Ocp
            The problem.
        ipopt : dict, optional
            Ipopt options (without the ``ipopt.`` prefix), merged over the defaults.
        progress : callable, optional
            Called with one line of text every 20 iterations.
        counted : bool
            Whether this build counts towards compiling the NLP under the ``auto`` policy
            (False for a short auxiliary solve of the same NLP, such as a pinned baseline).
        """
        N = self.intervals
        X = ca.MX.sym("X", ocp.nx, N + 1)
        U = ca.MX.sym("U", ocp.nu, N)
        T = ca.MX.sym("T")  # a variable (free final time) or the NLP's parameter
        dyn = self.dynamics(ocp, X, U, T / N)
        values = [term.expression(T, X, U) for term in ocp.objective]
        f = values[0]
        for value in values[1:]:
            f = f + value
        ineq, lbg, ubg = [], [], []
        for pc in ocp.path:
            ineq.append(ca.vec(pc.g.map(N + 1)(X)))
            lbg.append(np.tile(pc.lb, N + 1))
            ubg.append(np.tile(pc.ub, N + 1))
        eq = dyn.g
        c = ca.MX.sym("c", 0 if ocp.link is None else len(ocp.link.constants))
        if ocp.link is not None:  # periodicity: residual(X_0, X_N, c) = 0
            eq = ca.vertcat(eq, ocp.link.residual(X[:, 0], X[:, N], c))
        g = ca.vertcat(eq, *ineq)
        ng_eq = int(eq.numel())
        lbg = np.concatenate([np.zeros(ng_eq), *lbg])
        ubg = np.concatenate([np.zeros(ng_eq), *ubg])
        extra, lo, hi, guess = dyn.extra, dyn.extra_lb, dyn.extra_ub, dyn.extra_guess
        constants = np.zeros(0) if ocp.link is None else ocp.link.constants
        p, p_value = ca.vertcat(T, c), np.concatenate([[ocp.horizon], constants])
        if ocp.free_time:  # T goes last, guessed as the problem's horizon
            extra = ca.vertcat(extra, T)
            lo = np.append(lo, ocp.horizon_bounds[0])
            hi = np.append(hi, ocp.horizon_bounds[1])
            guess = _with_horizon(guess, ocp.horizon)
            p, p_value = c, constants
        parts = NlpParts(X, U, extra, lo, hi, guess, f, g, lbg, ubg, p, p_value)
        return IpoptNlp(ocp, self, parts, ipopt or {}, progress, self.evaluation, counted)


def _with_horizon(guess, horizon: float):
    def extended(X0: np.ndarray, U0: np.ndarray) -> np.ndarray:
        return np.append(guess(X0, U0), horizon)

    return extended


class MultipleShooting(Transcription):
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
    Constraints: continuity ``F(X_k, U_k) = X_{k+1}`` where ``F`` is M RK4 steps; fixed
    ``X_0`` and ``X_N`` and the box bounds enter as variable bounds.  The interval map
    ``F`` is an SX Function (RK4 of the SX model), called on MX decision variables
    through ``F.map(N)``: CasADi then builds the exact Hessian of the Lagrangian as a map
    of per-interval SX derivative functions.  Expanding the whole NLP into one SX graph
    instead gives the same iterations but takes about 35 s to build (see
    ``benchmarks/README.md``).  With a free final time the step is ``h = T / N``, an
    input of ``F``.
    """

    def __init__(self, intervals: int, steps_per_interval: int, threads: int = 2,
                 evaluation: Evaluation | None = None) -> None:
        if steps_per_interval < 1:
            raise InputError("steps_per_interval must be >= 1")
        super().__init__(intervals, threads, evaluation)
        self.steps_per_interval = steps_per_interval

    def dynamics(self, ocp: Ocp, X: ca.MX, U: ca.MX, h: ca.MX) -> Dynamics:
        """Continuity of M RK4 steps per interval."""
        N, M = self.intervals, self.steps_per_interval
        F = rk4_scaled(ocp.ode, M)
        ends = mapped(F, N, self.threads)(X[:, :N], U, ca.repmat(h, 1, N))
        return Dynamics(ca.vec(ends - X[:, 1:]))


@dataclass(frozen=True)
class NlpParts:
    """The pieces of a transcribed NLP: variables, objective, constraints with bounds, and
    the parameter ``p`` with its value (the horizon T when it is fixed)."""

    X: ca.MX
    U: ca.MX
    extra: ca.MX
    extra_lb: np.ndarray
    extra_ub: np.ndarray
    extra_guess: Callable[[np.ndarray, np.ndarray], np.ndarray]
    f: ca.MX
    g: ca.MX
    lbg: np.ndarray
    ubg: np.ndarray
    p: ca.MX = field(default_factory=lambda: ca.MX(0, 1))
    p_value: np.ndarray = field(default_factory=lambda: np.zeros(0))


class IpoptNlp:
    """An NLP over node states ``X`` (nx x N+1), controls ``U`` (nu x N) and extra variables.

    The node states and controls come first in the decision vector, then the extra
    variables of the transcription, then T when it is free, so that every strategy
    returns the same :class:`NlpResult`.

    Parameters
    ----------
    ocp : Ocp
        The problem (bounds, boundary states).
    method : Transcription
        The transcription (its grid).
    parts : NlpParts
        Variables, objective and constraints.
    ipopt : dict
        Ipopt options over :data:`DEFAULT_IPOPT`.
    progress : callable or None
        Progress reporter.
    evaluation : Evaluation, optional
        Virtual machine or compiled library (:mod:`rollerblader_ocp.ocp.compiled`);
        :attr:`evaluated` says which one was used.
    counted : bool
        Whether this build counts towards compiling under ``auto``.
    """

    def __init__(self, ocp: Ocp, method: Transcription, parts: NlpParts, ipopt: dict,
                 progress, evaluation: Evaluation | None = None, counted: bool = True
                 ) -> None:
        N = parts.U.shape[1]
        self.ocp, self.method, self.parts = ocp, method, parts
        self.N, self.nx, self.nu = N, ocp.nx, ocp.nu
        w = ca.vertcat(ca.vec(parts.X), ca.vec(parts.U), parts.extra)
        lbx = np.tile(ocp.x_lb[:, None], (1, N + 1))
        ubx = np.tile(ocp.x_ub[:, None], (1, N + 1))
        if ocp.node_bounds is not None:
            lbx = np.maximum(lbx, np.asarray(ocp.node_bounds[0], dtype=float).T)
            ubx = np.minimum(ubx, np.asarray(ocp.node_bounds[1], dtype=float).T)
        for k, x, free in ((0, ocp.x0, "start_free"), (N, ocp.xf, "end_free")):
            fixed = (np.ones(self.nx, dtype=bool) if ocp.link is None
                     else ~np.asarray(getattr(ocp.link, free), dtype=bool))
            lbx[fixed, k] = ubx[fixed, k] = np.asarray(x)[fixed]
        self.lbw = np.concatenate([lbx.ravel(order="F"), np.tile(ocp.u_lb, N), parts.extra_lb])
        self.ubw = np.concatenate([ubx.ravel(order="F"), np.tile(ocp.u_ub, N), parts.extra_ub])
        self.ng = int(parts.g.numel())
        opts = {"print_time": False, "show_eval_warnings": False,
                "ipopt": {**DEFAULT_IPOPT, **ipopt}}
        self.monitor = IterationMonitor(w.numel(), self.ng, parts.lbg, parts.ubg, progress,
                                        every=20)
        opts["iteration_callback"] = self.monitor
        self.nlp, self.opts = {"x": w, "p": parts.p, "f": parts.f, "g": parts.g}, opts
        self.evaluation = evaluation or Evaluation("never")
        self.solver, self.evaluated = self.evaluation.solver("ocp", self.nlp, opts,
                                                             counted, progress)
        self._warm_solver = None

    def warm_solver(self):
        """The same NLP with Ipopt's warm-start options (built on first use).

        ``warm_start_init_point`` takes the given multipliers; the bound pushes and
        ``mu_init`` of 1e-9 keep Ipopt at the given point instead of moving it back into the
        interior, so a restart at an optimum converges in a few iterations.
        """
        if self._warm_solver is None:
            ipopt = {**self.opts["ipopt"], **WARM_START_IPOPT}
            self._warm_solver, _ = self.evaluation.solver(
                "rollerblader_warm", self.nlp, {**self.opts, "ipopt": ipopt}, counted=False)
        return self._warm_solver

    @property
    def t(self) -> np.ndarray:
        """Node times for the fixed (or initial) horizon."""
        return self.method.grid(self.ocp.horizon)

    def initial_point(self, X0: np.ndarray, U0: np.ndarray) -> np.ndarray:
        """The decision vector of the guess ``X0`` (N+1, nx), ``U0`` (N, nu), within bounds."""
        X0, U0 = np.asarray(X0, dtype=float), np.asarray(U0, dtype=float)
        w0 = np.concatenate([X0.ravel(), U0.ravel(), self.parts.extra_guess(X0, U0)])
        return np.clip(w0, self.lbw, self.ubw)

    def solve(self, X0: np.ndarray, U0: np.ndarray, warm: NlpResult | None = None
              ) -> NlpResult:
        """Solve from the guess ``X0``, ``U0``, or from a previous primal-dual point ``warm``.

        Parameters
        ----------
        X0, U0 : numpy.ndarray
            Node-state and input guesses (ignored where ``warm`` gives the whole point).
        warm : NlpResult, optional
            A result of this same NLP: its ``w``, ``lam_x`` and ``lam_g`` start Ipopt.
        """
        args, solver = {"x0": self.initial_point(X0, U0)}, self.solver
        if warm is not None and warm.w.shape == args["x0"].shape:
            args = {"x0": np.clip(warm.w, self.lbw, self.ubw), "lam_x0": warm.lam_x,
                    "lam_g0": warm.lam_g}
            solver = self.warm_solver()
        self.monitor.iteration = 0
        start = time.perf_counter()
        with interrupts.native():  # a signal stops Ipopt through the monitor, raises after
            try:
                sol = solver(**args, p=self.parts.p_value, lbx=self.lbw, ubx=self.ubw,
                             lbg=self.parts.lbg, ubg=self.parts.ubg)
            except RuntimeError as exc:  # raised inside CasADi/Ipopt (std::bad_alloc, ...)
                raise ComputationError(f"Ipopt failed inside CasADi: {native_reason(exc)}") \
                    from None
        return self._result(sol, time.perf_counter() - start, solver.stats())

    def _result(self, sol: dict, wall: float, stats: dict) -> NlpResult:
        w = np.asarray(sol["x"], dtype=float).ravel()
        nX, nU = self.nx * (self.N + 1), self.nu * self.N
        X = w[:nX].reshape(self.N + 1, self.nx)
        U = w[nX:nX + nU].reshape(self.N, self.nu)
        T = float(w[-1]) if self.ocp.free_time else float(self.ocp.horizon)
        keep = ("return_status", "success", "iter_count", "t_wall_total", "t_proc_total",
                "n_call_nlp_f", "n_call_nlp_grad_f", "n_call_nlp_hess_l", "n_call_nlp_jac_g")
        clean = {}
        for key in keep:
            if key in stats:
                value = stats[key]
                clean[key] = value if isinstance(value, bool | int | float | str) else str(value)
        t = self.method.grid(T if np.isfinite(T) else self.ocp.horizon)
        return NlpResult(
            t=t, X=X, U=U, cost=float(sol["f"]), status=str(stats.get("return_status")),
            success=bool(stats.get("success", False)), iterations=int(stats.get("iter_count", 0)),
            wall_time_s=wall, stats=clean, T=T, w=w,
            lam_x=np.asarray(sol["lam_x"], dtype=float).ravel(),
            lam_g=np.asarray(sol["lam_g"], dtype=float).ravel(),
            history=IterationHistory.from_stats(stats),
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
