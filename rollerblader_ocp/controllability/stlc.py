"""Small-time local controllability (STLC) at an equilibrium: certificates and obstructions.

:func:`check` combines LARC, Sussmann's sufficient condition with a certificate that says
whether it holds at every degree (:mod:`.certificate`, :mod:`.homogeneity`), a search over
input transformations (:mod:`.neutralization`, :mod:`.transformation`) and the necessary
conditions that prove "not STLC" (:mod:`.obstruction`).
"""

from __future__ import annotations

import itertools
import time
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from rollerblader_ocp.controllability.certificate import Certificate, certificate
from rollerblader_ocp.controllability.homogeneity import Homogeneity, homogeneity
from rollerblader_ocp.controllability.neutralization import BadBracket, BracketTable
from rollerblader_ocp.controllability.obstruction import (
    Condition,
    krylov_span,
    multi_input_condition,
    quadratic_conditions,
    stefani_conditions,
)
from rollerblader_ocp.controllability.span import (
    REL_TOL,
    SPAN_TOL,
    complement,
    describe_direction,
    rank,
)
from rollerblader_ocp.controllability.system import BracketEvaluator, ControlAffineSystem
from rollerblader_ocp.controllability.transformation import general_transformation, transformed
from rollerblader_ocp.core.errors import InputError

DEFAULT_THETAS = tuple(np.round(np.linspace(0.0, 1.0, 21), 4))
DEFAULT_SCALES = (1.0, 2.0, 0.5)


class NotAnEquilibriumError(InputError):
    """The point is not an equilibrium of the drift: STLC is undefined there."""


@dataclass(frozen=True)
class Attempt:
    """One theta and input transformation, with its bad brackets and certificate."""

    theta: float
    scaling: tuple[float, ...]
    transformation: np.ndarray | None
    bad_brackets: list[BadBracket]
    neutralized: bool
    certificate: Certificate | None

    @property
    def score(self) -> int:
        """Number of bad brackets neutralized."""
        return sum(b.neutralized for b in self.bad_brackets)


@dataclass(frozen=True)
class ControllabilityResult:
    """The evidence and the verdict of :func:`check`.

    Attributes
    ----------
    rank_by_degree : list of int
        Rank of the span of all Hall brackets of degree <= d, for d = 1..K.
    singular_values : list of float
        Singular values of the unit-normalised brackets of degree <= K.
    missing_directions : list of str
        Basis of the directions not spanned, in the state's own names.
    transformation : list of list of float or None
        A non-diagonal input transformation ``u = T v`` when one was needed.
    homogeneity : str
        The dilations found (:mod:`.homogeneity`).
    certificate : dict or None
        :class:`.Certificate` of the Sussmann attempt reported.
    conditions : list of Condition
        The necessary conditions checked.
    verdict : str
        ``"STLC"`` (a certificate valid at every degree), ``"STLC up to degree K"``,
        ``"not STLC"`` (a necessary condition fails, for bounded controls),
        ``"not STLC with W^{k,inf}-small controls"``, ``"not accessible up to degree K"``,
        ``"inconclusive up to degree K"`` or ``"undecided at degree K"`` (a complete
        certificate and a failing necessary condition for bounded controls: the tolerances
        decided both, and the reason names the brackets and their numbers).
    """

    state_names: tuple[str, ...]
    field_names: tuple[str, ...]
    x0: tuple[float, ...]
    max_degree: int
    n_brackets: int
    rank_by_degree: list[int]
    singular_values: list[float]
    rel_tol: float
    larc: bool
    missing_directions: list[str]
    driftless: bool
    bad_brackets: list[BadBracket]
    theta: float | None
    scaling: tuple[float, ...] | None
    transformation: list[list[float]] | None
    sussmann: bool
    homogeneity: str
    dilations: int
    certificate: dict | None
    conditions: list[Condition]
    verdict: str
    reason: str
    seconds: float

    @property
    def state_dim(self) -> int:
        """State dimension n."""
        return len(self.state_names)

    def as_dict(self) -> dict:
        """Plain dictionary for JSON."""
        out = asdict(self)
        out["state_dim"] = self.state_dim
        return out


def equilibrium_scale(system: ControlAffineSystem, x0) -> float:
    """The input fields' scale at ``x0`` (at least 1), once ``x0`` is checked to be an
    equilibrium of the drift.

    Raises
    ------
    NotAnEquilibriumError
        If the fields are not finite at ``x0`` or ``|f0(x0)| > 1e-9`` times that scale.
    """
    x0 = np.asarray(x0, dtype=float).ravel()
    ev = BracketEvaluator(system)
    scale = max(1.0, float(np.max(np.abs(ev.values(list(range(1, system.m + 1)), x0)))))
    drift = system.drift_at(x0)
    if not np.all(np.isfinite(drift)) or not np.isfinite(scale):
        raise NotAnEquilibriumError("the fields are not finite at x0 (overflow): not an "
                                    "equilibrium; STLC is defined at equilibria only")
    if np.max(np.abs(drift)) > 1e-9 * scale:
        worst = int(np.argmax(np.abs(drift)))
        raise NotAnEquilibriumError(
            f"x0 is not an equilibrium of the drift: f0(x0) has {system.state_names[worst]} "
            f"component {drift[worst]:.3g}; STLC is defined at equilibria only"
        )
    return scale


def _prepared(system: ControlAffineSystem, x0, max_degree) -> tuple[np.ndarray, float]:
    if isinstance(max_degree, bool) or not isinstance(max_degree, int) or max_degree < 1:
        raise InputError(f"degree must be an integer >= 1, got {max_degree!r}")
    x0 = np.asarray(x0, dtype=float).ravel()
    if x0.shape != (system.n,) or not np.all(np.isfinite(x0)):
        raise InputError(f"x0 must be {system.n} finite numbers")
    return x0, 1e-10 * equilibrium_scale(system, x0)


def _search(table: BracketTable, homog: Homogeneity, thetas, scales,
            transformation: np.ndarray | None = None) -> Attempt | None:
    """The best (theta, diagonal scaling): complete certificate > neutralized > most neutralized."""
    m = table.system.m
    if not table.bad_idx:
        return None
    candidates = [tuple(t) for t in itertools.product(scales, repeat=m - 1)]
    for theta in thetas:
        solved = table.solved_scaling(float(theta))
        if solved is not None and solved[1:] not in candidates:
            candidates.insert(0, solved[1:])
    bounded, partial = None, None
    certificates: dict[float, object] = {}  # the certificate depends on theta alone
    for t in candidates:
        for theta in thetas:
            bad = table.attempt(float(theta), t)
            if all(b.neutralized for b in bad):
                if float(theta) not in certificates:
                    certificates[float(theta)] = certificate(
                        float(theta), table.degs, table.V, table.good_idx, homog,
                        table.max_degree, m, table.atol)
                cert = certificates[float(theta)]
                att = Attempt(float(theta), (1.0, *t), transformation, bad, True, cert)
                if cert.complete:
                    return att
                bounded = bounded or att
            elif partial is None or sum(b.neutralized for b in bad) > partial.score:
                partial = Attempt(float(theta), (1.0, *t), transformation, bad, False, None)
    return bounded or partial


def _general_search(table: BracketTable, x0, thetas, atol: float) -> Attempt | None:
    """Sussmann's condition after a non-diagonal input transformation, if one helps."""
    tried = set()
    for theta in thetas:
        lower = table.lower(float(theta), float(theta) + 2)
        key = lower.shape[1]  # the lower set only grows with theta
        if key in tried:
            continue
        tried.add(key)
        T = general_transformation(table.W, lower, atol)
        if T is None or np.allclose(T, np.diag(np.diag(T))):
            continue
        system = transformed(table.system, T)
        other = BracketTable(BracketEvaluator(system), x0, table.max_degree, atol)
        att = _search(other, homogeneity(system, x0), thetas, (1.0,), transformation=T)
        if att is not None and att.neutralized:
            return att
    return None


def _conditions(ev: BracketEvaluator, x0, homog: Homogeneity, atol: float) -> list[Condition]:
    if ev.system.m == 1:
        return quadratic_conditions(ev, x0, atol) + stefani_conditions(ev, x0, homog, atol)
    return [multi_input_condition(ev, x0, atol)]


def _towards(c: Condition) -> str:
    """``+(x2)`` or ``-(x2)``, with the drift's component along the direction."""
    return f"{'+' if c.push > 0 else '-'}({c.direction}) (component {c.push:+.3g})"


def _transform_text(att: Attempt) -> str:
    if att.transformation is not None:
        rows = "; ".join(", ".join(f"{v:.4g}" for v in row) for row in att.transformation)
        return f"u = T v with T = [{rows}]"
    return f"u = T v with T = diag{tuple(round(t, 6) for t in att.scaling)}"


def _verdict(table, x0, homog, larc, missing, driftless, best: Attempt | None,
             conditions: list[Condition]) -> tuple[str, str]:
    K, n = table.max_degree, table.system.n
    ranks = _ranks(table)
    if not larc and homog.degree_bound is not None and homog.degree_bound <= K:
        return ("not accessible",
                f"LARC fails at every degree: a dilation gives every field a negative degree, "
                f"so no bracket of degree > {homog.degree_bound} is non-zero at x0, and those "
                f"up to degree {K} span {ranks[-1]} of {n} directions; missing: "
                f"{'; '.join(missing)}")
    if not larc and homog.linear_span_exact:
        S1 = krylov_span(table.system, x0, table.atol)
        if S1.shape[1] < n:
            gaps = [describe_direction(v, table.system.state_names) for v in complement(S1).T]
            return ("not accessible",
                    f"LARC fails at every degree: a dilation leaves only brackets with one "
                    f"input non-zero at x0, whose span is the linearization's reach "
                    f"span{{(-Df0)^j f_i}}, {S1.shape[1]} of {n} directions; missing: "
                    f"{'; '.join(gaps)}")
    if not larc:
        return (f"not accessible up to degree {K}",
                f"LARC fails: the brackets up to degree {K} span {ranks[-1]} of {n} "
                f"directions; missing: {'; '.join(missing)} (higher brackets may still "
                f"reach them: raise the degree)")
    at = ranks.index(n) + 1
    if driftless:
        return "STLC", (f"driftless system satisfying LARC at degree {at} (Chow-Rashevskii); "
                        "no bad brackets, so the verdict holds at every degree")
    hard = next((c for c in conditions if c.status == "fails" and c.controls == "bounded"), None)
    soft = next((c for c in conditions if c.status == "fails"), None)
    good = best is not None and best.neutralized
    if good and best.certificate.complete:
        if hard is not None:
            return _undecided(table, best, hard)
        return "STLC", (f"LARC holds at degree {at}; Sussmann's condition holds at every degree "
                        f"with theta = {best.theta:g}, {_transform_text(best)}: "
                        f"{best.certificate.argument}")
    if hard is not None:
        return hard.verdict, (f"{hard.theorem}: {hard.bracket} {hard.detail}; whatever the "
                              f"control, the state drifts towards {_towards(hard)}")
    if good:
        return f"STLC up to degree {K}", (
            f"LARC holds at degree {at} and every bad bracket up to degree {K} is neutralized "
            f"with theta = {best.theta:g}, {_transform_text(best)}; no certificate at every "
            f"degree: {best.certificate.argument}")
    if soft is not None:
        return soft.verdict, (f"{soft.theorem}: {soft.bracket} {soft.detail}; whatever the "
                              f"small control, the state drifts towards {_towards(soft)}")
    left = [b.name for b in (best.bad_brackets if best else []) if not b.neutralized]
    return f"inconclusive up to degree {K}", (
        f"LARC holds, but Sussmann's condition is not met within degree {K} for any theta "
        f"and input transformation tried, and no necessary condition fails; not neutralized: "
        f"{', '.join(left[:5])}")


def _margin(b: BadBracket, atol: float) -> float:
    """How far a neutralized bad bracket is from the tolerance that decided it (>= 1)."""
    if b.how == "vanishes at x0":
        return atol / b.norm if b.norm > 0 else np.inf
    if b.how.startswith("its symmetrization"):
        return atol / b.symmetrized_norm if b.symmetrized_norm > 0 else np.inf
    return SPAN_TOL / b.residual if b.residual > 0 else np.inf


def _closest_call(b: BadBracket, atol: float) -> str:
    """A neutralized bad bracket with the number that decided it."""
    where = f"`{b.name}` {tuple(b.degrees)}"
    if b.how == "vanishes at x0":
        return f"{where} vanishes at x0 (norm {b.norm:.3g} <= {atol:.3g})"
    if b.how.startswith("its symmetrization"):
        return (f"{where} symmetrizes to zero at x0 (norm {b.symmetrized_norm:.3g} <= "
                f"{atol:.3g})")
    return (f"{where} is in the span of the good brackets of lower theta-degree (residual "
            f"{b.residual:.3g} <= {SPAN_TOL:g})")


def _undecided(table: BracketTable, best: Attempt, hard: Condition) -> tuple[str, str]:
    """A complete certificate and a failing bounded-control condition: the tolerances decided
    both, so neither verdict is claimed; the brackets closest to their tolerances are named."""
    atol = table.atol
    calls = [b for b in sorted(best.bad_brackets, key=lambda b: _margin(b, atol))
             if np.isfinite(_margin(b, atol))][:3]
    nearest = ("the bad brackets nearest their tolerances: "
               + "; ".join(_closest_call(b, atol) for b in calls) if calls else
               "every bad bracket vanishes exactly or lies exactly in the span")
    return f"undecided at degree {table.max_degree}", (
        f"the tolerances cannot separate a certificate from an obstruction: Sussmann's "
        f"condition holds at every degree with theta = {best.theta:g}, "
        f"{_transform_text(best)} ({nearest}), but "
        f"{hard.theorem} fails: {hard.bracket} {hard.detail}, towards {_towards(hard)}; one "
        f"of them rests on values within the tolerances (bracket norms {atol:.3g}, span "
        f"residuals {SPAN_TOL:g}, ranks {REL_TOL:g} of the largest singular value), so "
        f"neither STLC nor not STLC is claimed")


def _ranks(table: BracketTable) -> list[int]:
    tot = np.array([sum(d) for d in table.degs])
    return [rank(table.V[:, tot <= d], table.atol)[0] for d in range(1, table.max_degree + 1)]


def check(
    system: ControlAffineSystem,
    x0,
    max_degree: int = 5,
    thetas=DEFAULT_THETAS,
    scales=DEFAULT_SCALES,
) -> ControllabilityResult:
    """Decide small-time local controllability at an equilibrium ``x0``, as far as possible.

    Parameters
    ----------
    system : ControlAffineSystem
        ``xdot = f0 + sum u_i f_i``.
    x0 : array_like
        The point; ``f0(x0)`` must vanish.
    max_degree : int
        K, the largest bracket degree.
    thetas : sequence of float
        Values of theta in [0, 1] tried for the theta-weighted degree.
    scales : sequence of float
        Diagonal input scalings ``u = T v`` tried: ``T = diag(1, t_2, ..., t_m)`` with
        every ``t_i`` from ``scales``; the scaling that neutralizes the degree-3 bad
        brackets, solved exactly, is tried first.  When no diagonal scaling works, a
        general invertible ``T`` is searched (:func:`.general_transformation`).

    Returns
    -------
    ControllabilityResult
        Ranks, singular values, bad brackets, certificate, necessary conditions, verdict.

    Raises
    ------
    NotAnEquilibriumError
        If ``|f0(x0)| > 1e-9`` (relative to the fields' scale).
    InputError
        If ``max_degree < 1`` or ``x0`` is malformed.

    Notes
    -----
    A bracket is *bad* when its degree in f0 is odd and its degree in every f_i is even,
    *good* otherwise; its theta-degree is ``theta n_0 + n_1 + ... + n_m``.  Sussmann's
    condition (1987, Thm. 7.3): if LARC holds and, for some theta, every bad bracket,
    symmetrized over the permutations of the inputs, lies at ``x0`` in the span of the good
    brackets of lower theta-degree, the system is STLC.  Brackets are evaluated up to
    degree K; :func:`.certificate` decides whether the finitely many bad brackets that the
    condition needs at every degree are all among them.  The verdict is plain ``STLC`` only
    then.  Otherwise necessary conditions (:mod:`.obstruction`) may prove "not STLC".
    """
    start = time.perf_counter()
    x0, atol = _prepared(system, x0, max_degree)
    ev = BracketEvaluator(system)
    table = BracketTable(ev, x0, max_degree, atol)
    r, s, left = rank(table.V, atol)
    larc = r == system.n
    missing = [describe_direction(left[:, k], system.state_names) for k in range(r, system.n)]
    driftless = bool(ca.simplify(system.fields[0]).is_zero())
    homog = homogeneity(system, x0)
    best = _search(table, homog, thetas, scales)
    if larc and not driftless and system.m >= 2 and (best is None or not best.neutralized):
        best = _general_search(table, x0, thetas, atol) or best
    conditions = [] if driftless or not larc else _conditions(ev, x0, homog, atol)
    verdict, reason = _verdict(table, x0, homog, larc, missing, driftless, best, conditions)
    return ControllabilityResult(
        state_names=system.state_names, field_names=system.field_names, x0=tuple(x0.tolist()),
        max_degree=max_degree, n_brackets=len(table.basis), rank_by_degree=_ranks(table),
        singular_values=[float(v) for v in s], rel_tol=REL_TOL, larc=larc,
        missing_directions=missing, driftless=driftless,
        bad_brackets=best.bad_brackets if best else [],
        theta=best.theta if best else None, scaling=best.scaling if best else None,
        transformation=(best.transformation.tolist() if best is not None
                        and best.transformation is not None else None),
        sussmann=bool(best and best.neutralized), homogeneity=homog.describe(system.state_names),
        dilations=homog.dimension,
        certificate=best.certificate.as_dict() if best and best.certificate else None,
        conditions=conditions, verdict=verdict, reason=reason,
        seconds=time.perf_counter() - start,
    )
