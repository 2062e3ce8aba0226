"""Necessary conditions for small-time local controllability: proofs of "not STLC".

Each condition names a bracket ``B``, a space ``S`` that ``B(x0)`` must lie in for the system
to be STLC, and the theorem.  When ``B(x0)`` is not in ``S``, a linear form ``ell`` vanishing
on ``S`` has ``ell(B(x0)) != 0``: to the relevant order the state drifts along ``ell`` with one
sign whatever the control, which is the obstruction.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollerblader_ocp.controllability.hall import degrees, hall_basis, name
from rollerblader_ocp.controllability.homogeneity import Homogeneity
from rollerblader_ocp.controllability.span import (
    SPAN_TOL,
    complement,
    definite_combination,
    describe_direction,
    orthonormal_basis,
    span_residual,
)
from rollerblader_ocp.controllability.system import BracketEvaluator

QUADRATIC_MAX_K = 4
"""Largest k of the quadratic brackets W_k tried (degree 2k + 1 = 9)."""

STEFANI_MAX_K = 3
"""Largest k of Stefani's brackets ad_{f1}^{2k} f0 tried (degree 7)."""

STEFANI_MAX_DEGREE = 11
"""Largest bracket degree evaluated to build Stefani's span exactly."""


@dataclass(frozen=True)
class Condition:
    """One necessary condition, checked at x0.

    Attributes
    ----------
    theorem : str
        Where it is proved.
    bracket : str
        The bracket ``B`` (readable).
    status : str
        ``"fails"`` (the system is not STLC, in the sense of ``controls``), ``"holds"``
        (no obstruction from this condition), ``"undecided"`` or ``"not applicable"``
        (a hypothesis is not met).
    detail : str
        The space ``S``, the residual, or why it could not be decided.
    direction : str
        ``ell``, in the state's names (when it fails).
    push : float
        ``ell(d)`` with ``|ell| = 1``, where ``d`` is the vector the state drifts along to
        leading order whatever the control (when it fails): positive means the state is
        pushed towards ``+ell``.  With the bracket convention ``[f, g] = (dg/dx) f - (df/dx) g``
        the drift is along ``-W_k(x0)`` for the quadratic brackets, along
        ``+ad_f1^{2k} f0(x0)`` for Stefani's, and along ``-sum w_a w_b [f_a,[f0,f_b]](x0)``
        for the multi-input form (checked against ``x2' = x1^2``, ``x3' = x2^2``,
        ``x2' = x1^4`` and ``x3' = x1^2 + x2^2``, where the last coordinate only grows).
    controls : str
        The controls for which it is an obstruction: ``"bounded"`` or ``"W^{k,inf}-small"``.
    """

    theorem: str
    bracket: str
    status: str
    detail: str
    direction: str = ""
    push: float = 0.0
    controls: str = "bounded"

    @property
    def verdict(self) -> str:
        """The verdict this condition proves when it fails."""
        if self.controls == "bounded":
            return "not STLC"
        return f"not STLC with {self.controls} controls"


def krylov_span(system, x0, atol: float) -> np.ndarray:
    """Orthonormal basis of ``S_1(x0) = span{ad_f0^j f_i (x0)}`` (the linearization's reach).

    Notes
    -----
    Since ``f0(x0) = 0``, ``[f0, g](x0) = -Df0(x0) g(x0)`` for every field ``g``, so
    ``ad_f0^j f_i(x0) = (-A)^j b_i`` with ``A = Df0(x0)``: the span is the Kalman
    controllable subspace, exact after ``j = n - 1``.
    """
    x = system.x
    f = ca.Function("lin", [x], [ca.jacobian(system.fields[0], x), ca.horzcat(*system.fields[1:])])
    A, B = (np.asarray(v, dtype=float) for v in f(np.asarray(x0, dtype=float)))
    cols = [B]
    for _ in range(system.n - 1):
        cols.append(-A @ cols[-1])
    return orthonormal_basis(np.hstack(cols), atol)


def _failure(theorem, label, v, S, names, detail, controls, drift: float) -> Condition:
    """``drift``: +1 if the state drifts along ``+B(x0)``, -1 if along ``-B(x0)``."""
    w = v - S @ (S.T @ v) if S.shape[1] else v
    ell = w / np.linalg.norm(w)
    ell = ell * np.sign(ell[int(np.argmax(np.abs(ell)))])  # as printed: largest entry positive
    return Condition(theorem, label, "fails", detail, describe_direction(ell, names),
                     drift * float(ell @ v), controls)


def _ad(k: int, base: int = 1, by: int = 0):
    b = base
    for _ in range(k):
        b = (by, b)
    return b


def quadratic_conditions(ev: BracketEvaluator, x0, atol: float) -> list[Condition]:
    """Sussmann's ``W_1`` and the quadratic obstructions ``W_k`` (single input).

    Notes
    -----
    ``W_k = [ad_f0^{k-1} f1, ad_f0^k f1]`` (``W_1 = [f1,[f0,f1]]``).  Sussmann (1983,
    Prop. 6.3): if the system is STLC, ``W_1(x0) in S_1(x0)``.  Beauchard and Marbach
    (2018, "Quadratic obstructions to small-time local controllability for scalar-input
    systems", J. Differential Equations): if ``W_k(x0)`` is not in ``S_1(x0)`` plus the span
    of the brackets with two ``f1`` and fewer than ``2k - 1`` drifts (which contains
    ``W_1..W_{k-1}``), the system is not STLC with controls small in ``W^{2k-3,inf}``;
    ``k = 2`` is the case conjectured by Kawski.  The span used here holds every quadratic
    bracket of lower drift degree (a superset of what the theorem needs, so a failure
    reported here is one the theorem covers).  The first ``k`` that fails is reported.
    """
    system = ev.system
    S1 = krylov_span(system, x0, atol)
    quad = [b for b in hall_basis(2, 2 * QUADRATIC_MAX_K) if degrees(b, 1)[1] == 2]
    out = []
    for k in range(1, QUADRATIC_MAX_K + 1):
        W = (_ad(k - 1), _ad(k))
        label = name(W, system.field_names)
        lower = [b for b in quad if degrees(b, 1)[0] < 2 * k - 1]
        S = orthonormal_basis(np.hstack([S1, ev.values(lower, x0)]), atol) if lower else S1
        v = ev.values([W], x0).ravel()
        theorem = ("Sussmann 1983, Prop. 6.3" if k == 1 else
                   f"Beauchard & Marbach 2018 (quadratic obstruction W_{k})")
        controls = "bounded" if k == 1 else f"W^{{{2 * k - 3},inf}}-small"
        space = ("S_1 = span{ad_f0^j f1}" if k == 1 else
                 f"S_1 + quadratic brackets with < {2 * k - 1} drifts")
        if np.linalg.norm(v) <= atol:
            out.append(Condition(theorem, label, "holds", f"{label} vanishes at x0"))
            continue
        res = span_residual(v, S, atol) if S.shape[1] else 1.0
        if res <= SPAN_TOL:
            out.append(Condition(theorem, label, "holds", f"in {space} (residual {res:.1e})"))
            continue
        out.append(_failure(theorem, label, v, S, system.state_names,
                            f"is not in {space} (residual {res:.2e})", controls, drift=-1.0))
        break
    return out


def stefani_conditions(ev: BracketEvaluator, x0, homog: Homogeneity, atol: float
                       ) -> list[Condition]:
    """Stefani's condition on ``ad_f1^{2k} f0``, k >= 2 (single input).

    Notes
    -----
    Stefani (1986, "On the local controllability of a scalar-input control system"): if the
    system is STLC, ``ad_f1^{2k} f0(x0)`` lies in ``S_{2k-1}(x0)``, the span of all brackets
    with at most ``2k - 1`` factors ``f1`` (any number of drifts).  ``k = 1`` is Sussmann's
    ``W_1``.  That span involves infinitely many brackets.  It is computed exactly only when
    a dilation (:mod:`.homogeneity`) limits the drift counts of the brackets that can be
    non-zero at x0 to a finite set, all of degree <= :data:`STEFANI_MAX_DEGREE`; otherwise
    the condition is ``undecided``.
    """
    system = ev.system
    out = []
    for k in range(2, STEFANI_MAX_K + 1):
        B = _ad(2 * k, base=0, by=1)
        label = name(B, system.field_names)
        theorem = "Stefani 1986"
        v = ev.values([B], x0).ravel()
        if np.linalg.norm(v) <= atol:
            out.append(Condition(theorem, label, "holds", f"{label} vanishes at x0"))
            continue
        multidegrees = []
        for n1 in range(1, 2 * k):
            counts = homog.drift_counts([n1])
            if counts is None:
                out.append(Condition(theorem, label, "undecided",
                                     f"S_{2 * k - 1} involves brackets with any number of "
                                     "drifts and no dilation bounds them"))
                return out
            multidegrees += [(n0, n1) for n0 in counts]
        top = max((sum(md) for md in multidegrees), default=1)
        if top > STEFANI_MAX_DEGREE:
            out.append(Condition(theorem, label, "undecided",
                                 f"S_{2 * k - 1} needs brackets of degree {top}"))
            return out
        basis = [b for b in hall_basis(2, max(top, 1)) if degrees(b, 1) in set(multidegrees)]
        S = orthonormal_basis(ev.values(basis, x0), atol) if basis else np.zeros((system.n, 0))
        res = span_residual(v, S, atol) if S.shape[1] else 1.0
        detail = (f"S_{2 * k - 1}, spanned by the {len(basis)} brackets with at most {2 * k - 1} "
                  f"f1 that a dilation leaves non-zero at x0 (residual {res:.2e})")
        if res <= SPAN_TOL:
            out.append(Condition(theorem, label, "holds", "in " + detail))
            continue
        out.append(_failure(theorem, label, v, S, system.state_names, "is not in " + detail,
                            "bounded", drift=1.0))
        break
    return out


def multi_input_condition(ev: BracketEvaluator, x0, atol: float) -> Condition:
    """The first quadratic obstruction for several inputs (definite quadratic form).

    Notes
    -----
    With ``S_1`` the linearization's reach and ``[f_i, f_j](x0) in S_1(x0)`` for all i, j
    (the symmetric case; checked), the second-order part of the end point along any
    ``ell`` vanishing on ``S_1`` is the quadratic form
    ``Q_ell(w) = sum_ij w_i w_j ell([f_i,[f0,f_j]](x0))`` of the integrated controls.  If
    some ``ell`` makes ``Q_ell`` definite, ``ell(x(T))`` has one sign to second order and
    the system is not STLC (Gherdaoui 2024, "Quadratic obstructions to small-time local
    controllability for multi-input systems", first bracket; for one input it is Sussmann's
    ``W_1``).  The ``ell`` is searched by :func:`.span.definite_combination`, which scales
    the forms by their own size; a form found is kept only if its smallest eigenvalue
    exceeds ``m`` :data:`.span.SPAN_TOL` times the largest ``|[f_i,[f0,f_j]](x0)|``.  Below
    that, the brackets lie in ``S_1`` to roundoff (``holds``; a mechanical system at rest
    whose inputs drive every velocity, e.g. a three-link kinematic snake on the full model,
    gave a "definite" form of eigenvalue 6e-17 from brackets of size 123), or the condition is
    ``undecided``.  The threshold is the one Sussmann's condition meets: a symmetrization
    ``sum P_ab [f_a,[f0,f_b]]`` (``P = T T^T``) has residual at least
    ``lambda / (m max |[f_a,[f0,f_b]]|)`` outside ``S_1``, so a form kept here is never
    neutralized there.
    """
    system = ev.system
    m = system.m
    theorem = "Gherdaoui 2024 (multi-input quadratic obstruction, first order)"
    label = "[f_i,[f0,f_j]]"
    S1 = krylov_span(system, x0, atol)
    pairs = [(i, j) for i in range(1, m + 1) for j in range(i + 1, m + 1)]
    if pairs:
        P = ev.values(pairs, x0)
        worst = max((span_residual(P[:, k], S1, atol) if np.linalg.norm(P[:, k]) > atol else 0.0)
                    for k in range(len(pairs)))
        if worst > SPAN_TOL:
            return Condition(theorem, label, "not applicable",
                             f"some [f_i,f_j](x0) is not in S_1 (residual {worst:.1e})")
    L = complement(S1)
    if L.shape[1] == 0:
        return Condition(theorem, label, "holds", "S_1 is the whole space (linear test)")
    W = ev.values([(i, (0, j)) for i in range(1, m + 1) for j in range(1, m + 1)], x0)
    Wt = W.T.reshape(m, m, system.n)
    mats = [np.einsum("abn,n->ab", Wt, L[:, k]) for k in range(L.shape[1])]
    found = definite_combination(mats)
    if found is None:
        return Condition(theorem, label, "holds",
                         f"no definite Q_ell found over the {L.shape[1]} directions outside S_1")
    c, lam = found
    size = float(np.linalg.norm(W, axis=0).max())
    if lam <= m * SPAN_TOL * size:  # a form at roundoff level is no form (see Notes)
        res = max(span_residual(W[:, k], S1, atol) for k in range(W.shape[1])
                  if np.linalg.norm(W[:, k]) > atol)
        if res <= SPAN_TOL:
            return Condition(theorem, label, "holds",
                             f"every [f_i,[f0,f_j]](x0) is in S_1 (largest residual {res:.1e}), "
                             "so Q_ell vanishes")
        return Condition(theorem, label, "undecided",
                         f"a definite Q_ell has smallest eigenvalue {lam:.3g}, only "
                         f"{lam / size:.1e} of the brackets' size {size:.3g}: the tolerances "
                         "cannot tell it from zero")
    ell = L @ c
    sign = float(np.sign(ell[int(np.argmax(np.abs(ell)))]))  # the direction as printed
    # Q_ell > 0 and the drift is -sum w_a w_b W_ab: the state moves towards -ell
    return Condition(theorem, label, "fails",
                     f"gives a definite Q_ell (smallest eigenvalue {lam:.3g}) on the directions "
                     "outside S_1", describe_direction(ell, system.state_names),
                     -sign * float(lam), "bounded")
