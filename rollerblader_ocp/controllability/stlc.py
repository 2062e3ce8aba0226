"""LARC and Sussmann's sufficient condition for small-time local controllability (STLC)."""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from rollerblader_ocp.controllability.hall import Bracket, degrees, hall_basis, name, relabel
from rollerblader_ocp.controllability.system import BracketEvaluator, ControlAffineSystem
from rollerblader_ocp.errors import InputError

REL_TOL = 1e-8
"""Relative SVD tolerance for ranks and span membership (on unit-normalised brackets)."""

DEFAULT_THETAS = tuple(np.round(np.linspace(0.0, 1.0, 21), 4))
DEFAULT_SCALES = (1.0, 2.0, 0.5)


class NotAnEquilibriumError(InputError):
    """The point is not an equilibrium of the drift: STLC is undefined there."""


@dataclass(frozen=True)
class BadBracket:
    """A bad bracket and how (or whether) it is neutralized."""

    name: str
    degrees: tuple[int, ...]
    norm: float
    symmetrized_norm: float
    residual: float
    neutralized: bool
    how: str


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
    verdict : str
        ``"STLC"``, ``"not accessible up to degree K"``, ``"not STLC"`` or ``"inconclusive"``.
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
    sussmann: bool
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


def _unit_columns(V: np.ndarray, atol: float) -> np.ndarray:
    norms = np.linalg.norm(V, axis=0)
    keep = norms > atol
    return V[:, keep] / norms[keep]


def _rank(V: np.ndarray, atol: float) -> tuple[int, np.ndarray, np.ndarray]:
    U = _unit_columns(V, atol)
    if U.shape[1] == 0:
        return 0, np.zeros(0), np.eye(V.shape[0])
    left, s, _ = np.linalg.svd(U, full_matrices=True)
    r = int(np.sum(s > REL_TOL * s[0]))
    return r, s, left


def describe_direction(v: np.ndarray, names, tol: float = 1e-6) -> str:
    """A direction as a linear combination of state names, e.g. ``0.7071*d1 + 0.7071*d2``."""
    v = np.asarray(v, dtype=float)
    k = int(np.argmax(np.abs(v)))
    v = v / v[k] * abs(v[k]) / np.linalg.norm(v)  # largest coefficient positive, unit norm
    terms = []
    for c, n in zip(v, names, strict=True):
        if abs(c) > tol:
            coef = "" if abs(abs(c) - 1) < tol else f"{abs(c):.4g}*"
            terms.append(("- " if c < 0 else "+ ") + coef + n)
    text = " ".join(terms)
    return text[2:] if text.startswith("+ ") else "-" + text[2:]


def _in_span(v: np.ndarray, basis: np.ndarray, atol: float) -> float:
    """Relative residual of the least-squares projection of ``v`` on the columns of ``basis``."""
    U = _unit_columns(basis, atol)
    if U.shape[1] == 0:
        return 1.0
    left, s, _ = np.linalg.svd(U, full_matrices=False)
    Q = left[:, s > REL_TOL * s[0]]
    return float(np.linalg.norm(v - Q @ (Q.T @ v)) / np.linalg.norm(v))


def nnls(A: np.ndarray, b: np.ndarray, iters: int = 200) -> np.ndarray:
    """Non-negative least squares ``min |A s - b|, s >= 0`` (Lawson-Hanson active set)."""
    n = A.shape[1]
    s, passive = np.zeros(n), np.zeros(n, dtype=bool)
    for _ in range(iters):
        w = A.T @ (b - A @ s)
        if passive.all() or np.max(np.where(passive, -np.inf, w)) <= 1e-12 * (1 + abs(w).max()):
            break
        passive[int(np.argmax(np.where(passive, -np.inf, w)))] = True
        while True:
            z = np.zeros(n)
            z[passive] = np.linalg.lstsq(A[:, passive], b, rcond=None)[0]
            if np.all(z[passive] > 0):
                s = z
                break
            mask = passive & (z <= 0)
            alpha = np.min(s[mask] / (s[mask] - z[mask]))
            s = s + alpha * (z - s)
            passive &= s > 1e-14
    return s


def _solved_scaling(system, basis, degs, V, good_idx, bad_idx, permuted, tree_values, theta,
                    atol) -> tuple[float, ...] | None:
    """Diagonal scaling that neutralizes the degree-3 bad brackets ``[f_i,[f0,f_i]]``, if any.

    Their symmetrization is linear in ``w = t^2``, so the condition is a non-negative
    least-squares problem in ``w >= 1`` (any ``w > 0`` rescales to that).
    """
    m, n = system.m, system.n
    weight = np.array([theta * d[0] + sum(d[1:]) for d in degs])
    rows = []
    for k in bad_idx:
        if sum(degs[k]) != 3:
            continue
        i = next(j for j in range(1, m + 1) if degs[k][j] == 2)
        cols = np.zeros((n, m))
        for perm, tree in permuted[k]:
            cols[:, perm[i - 1] - 1] += tree_values[tree]
        lower = [j for j in good_idx if weight[j] < weight[k] - 1e-12]
        U = _unit_columns(V[:, lower], atol)
        if U.shape[1]:
            left, sv, _ = np.linalg.svd(U, full_matrices=False)
            Q = left[:, sv > REL_TOL * sv[0]]
            cols = cols - Q @ (Q.T @ cols)
        rows.append(cols)
    if not rows:
        return None
    C = np.vstack(rows)
    scale = max(float(np.abs(C).max()), atol)
    C = C / scale
    ones = np.ones(m)
    s = nnls(C, -C @ ones)
    w = ones + s
    if np.linalg.norm(C @ w) > 1e-9 * np.linalg.norm(w):
        return None
    return tuple(float(v) for v in np.sqrt(w / w[0]))


def check(
    system: ControlAffineSystem,
    x0,
    max_degree: int = 5,
    thetas=DEFAULT_THETAS,
    scales=DEFAULT_SCALES,
) -> ControllabilityResult:
    """Check LARC and Sussmann's sufficient condition at an equilibrium ``x0``.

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
        every ``t_i`` from ``scales``; in addition the scaling that neutralizes the
        degree-3 bad brackets, solved exactly (see :func:`_solved_scaling`), is tried first.

    Returns
    -------
    ControllabilityResult
        Ranks, singular values, bad brackets, verdict and reason.

    Raises
    ------
    NotAnEquilibriumError
        If ``|f0(x0)| > 1e-9`` (relative to the fields' scale).
    InputError
        If ``max_degree < 1``.

    Notes
    -----
    A bracket is *bad* when its degree in f0 is odd and its degree in every f_i is even,
    *good* otherwise.  Its theta-weighted degree is ``theta d_0 + d_1 + ... + d_m``.
    Sussmann's condition (1987, Thm. 7.3) holds when, for some theta, every bad
    bracket ``B``, symmetrized over the permutations of the input fields,
    ``beta(B) = sum_pi B(f_pi(1), ..., f_pi(m))``, lies at ``x0`` in the span of the good
    brackets of lower theta-weighted degree.  With LARC that gives STLC.  Brackets are
    limited to the P. Hall basis up to degree K, so "not neutralized" means "not within
    degree K".  For single-input systems the necessary condition
    ``[f1,[f0,f1]](x0) in span{ad_f0^k f1(x0)}`` (Sussmann 1983) decides "not STLC".
    """
    if isinstance(max_degree, bool) or not isinstance(max_degree, int) or max_degree < 1:
        raise InputError(f"degree must be an integer >= 1, got {max_degree!r}")
    start = time.perf_counter()
    x0 = np.asarray(x0, dtype=float).ravel()
    if x0.shape != (system.n,) or not np.all(np.isfinite(x0)):
        raise InputError(f"x0 must be {system.n} finite numbers")
    m, n = system.m, system.n
    ev = BracketEvaluator(system)
    scale = max(1.0, float(np.max(np.abs(ev.values(list(range(1, m + 1)), x0)))))
    atol = 1e-10 * scale
    drift = system.drift_at(x0)
    if np.max(np.abs(drift)) > 1e-9 * scale:
        worst = int(np.argmax(np.abs(drift)))
        raise NotAnEquilibriumError(
            f"x0 is not an equilibrium of the drift: f0(x0) has {system.state_names[worst]} "
            f"component {drift[worst]:.3g}; STLC is defined at equilibria only"
        )
    basis = hall_basis(m + 1, max_degree)
    V = ev.values(basis, x0)
    degs = [degrees(b, m) for b in basis]
    tot = np.array([sum(d) for d in degs])
    rank_by_degree = [_rank(V[:, tot <= d], atol)[0] for d in range(1, max_degree + 1)]
    r, s, left = _rank(V, atol)
    larc = r == n
    missing = [describe_direction(left[:, k], system.state_names) for k in range(r, n)]
    driftless = bool(ca.simplify(system.fields[0]).is_zero())

    bad_idx = [k for k, d in enumerate(degs) if d[0] % 2 == 1 and all(di % 2 == 0 for di in d[1:])]
    good_idx = [k for k in range(len(basis)) if k not in set(bad_idx)]
    perms = list(itertools.permutations(range(1, m + 1)))
    permuted: dict[int, list[tuple[tuple, Bracket]]] = {}
    trees = []
    for k in bad_idx:
        entries = []
        for perm in perms:
            mapping = {0: 0, **{i + 1: perm[i] for i in range(m)}}
            tree = relabel(basis[k], mapping)
            entries.append((perm, tree))
            trees.append(tree)
        permuted[k] = entries
    tree_values = dict(zip(trees, ev.values(trees, x0).T, strict=True)) if trees else {}

    def attempt(theta: float, t: tuple[float, ...]) -> list[BadBracket]:
        weight = np.array([theta * d[0] + sum(d[1:]) for d in degs])
        tt = (1.0, 1.0, *t)  # tt[0]: the drift, never scaled; tt[1] = 1 fixes the overall scale
        out = []
        for k in bad_idx:
            d = degs[k]
            beta = np.zeros(n)
            for perm, tree in permuted[k]:
                coef = math.prod(tt[perm[i]] ** d[i + 1] for i in range(m))
                beta += coef * tree_values[tree]
            norm, bnorm = float(np.linalg.norm(V[:, k])), float(np.linalg.norm(beta))
            label = name(basis[k], system.field_names)
            if norm <= atol:
                out.append(BadBracket(label, d, norm, bnorm, 0.0, True, "vanishes at x0"))
                continue
            if bnorm <= atol:
                out.append(BadBracket(label, d, norm, bnorm, 0.0, True,
                                      "its symmetrization over the inputs vanishes at x0"))
                continue
            lower = [j for j in good_idx if weight[j] < weight[k] - 1e-12]
            res = _in_span(beta, V[:, lower], atol)
            ok = res <= 1e-6
            how = (f"symmetrized, in the span of {len(lower)} good brackets of lower "
                   f"theta-degree (residual {res:.2e})" if ok else
                   f"symmetrized, NOT in the span of the good brackets of lower theta-degree "
                   f"(residual {res:.2e})")
            out.append(BadBracket(label, d, norm, bnorm, res, ok, how))
        return out

    best, best_theta, best_t, found = None, None, None, False
    candidates = [tuple(t) for t in itertools.product(scales, repeat=m - 1)]
    for theta in thetas:
        solved = _solved_scaling(system, basis, degs, V, good_idx, bad_idx, permuted,
                                 tree_values, float(theta), atol)
        if solved is not None and solved[1:] not in candidates:
            candidates.insert(0, solved[1:])
    for t in candidates:
        for theta in thetas:
            result = attempt(float(theta), tuple(t))
            score = sum(b.neutralized for b in result)
            if best is None or score > sum(b.neutralized for b in best):
                best, best_theta, best_t = result, float(theta), (1.0, *t)
            if score == len(result):
                best, best_theta, best_t, found = result, float(theta), (1.0, *t), True
                break
        if found:
            break
    best = best or []
    sussmann = found

    if not larc:
        verdict = f"not accessible up to degree {max_degree}"
        reason = (f"LARC fails: the brackets up to degree {max_degree} span {r} of {n} "
                  f"directions; missing: {'; '.join(missing)}")
    elif driftless:
        verdict, reason = "STLC", "driftless system satisfying LARC (Chow-Rashevskii)"
    elif sussmann:
        verdict = "STLC"
        reason = (f"LARC holds at degree {rank_by_degree.index(n) + 1} and every bad bracket up "
                  f"to degree {max_degree} is neutralized with theta = {best_theta:g}, "
                  f"T = diag{tuple(best_t)}")
    elif m == 1 and _single_input_fails(ev, x0, max_degree, atol):
        verdict = "not STLC"
        reason = ("single-input necessary condition fails: [f1,[f0,f1]](x0) is not in "
                  "span{ad_f0^k f1(x0)} (Sussmann 1983)")
    else:
        bad_names = [b.name for b in best if not b.neutralized]
        verdict = "inconclusive"
        reason = (f"LARC holds, but Sussmann's condition is not met within degree {max_degree} "
                  f"for any theta and diagonal input scaling tried; not neutralized: "
                  f"{', '.join(bad_names[:5])}")
    return ControllabilityResult(
        state_names=system.state_names, field_names=system.field_names, x0=tuple(x0.tolist()),
        max_degree=max_degree, n_brackets=len(basis), rank_by_degree=rank_by_degree,
        singular_values=[float(v) for v in s], rel_tol=REL_TOL, larc=larc,
        missing_directions=missing, driftless=driftless, bad_brackets=best,
        theta=best_theta if bad_idx else None, scaling=best_t if bad_idx else None,
        sussmann=sussmann, verdict=verdict, reason=reason,
        seconds=time.perf_counter() - start,
    )


def _single_input_fails(ev: BracketEvaluator, x0, max_degree: int, atol: float) -> bool:
    ad = [1]
    for _ in range(max(1, max_degree - 1)):
        ad.append((0, ad[-1]))
    target = (1, (0, 1))
    V = ev.values([*ad, target], x0)
    v = V[:, -1]
    if np.linalg.norm(v) <= atol:
        return False
    return _in_span(v, V[:, :-1], atol) > 1e-6
