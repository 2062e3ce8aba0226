"""Bad brackets at a point, and whether an input scaling and a theta neutralize them."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from rollerblader_ocp.controllability.hall import Bracket, degrees, hall_basis, name, relabel
from rollerblader_ocp.controllability.span import SPAN_TOL, orthonormal_basis, span_residual
from rollerblader_ocp.controllability.system import BracketEvaluator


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


def _permuted(bracket: Bracket, degs: tuple[int, ...], m: int
              ) -> list[tuple[tuple, Bracket, int]]:
    """The distinct copies of ``bracket`` over the permutations of the ``m`` inputs.

    A permutation acts only through the inputs the bracket contains, so the ``m!`` terms
    of the symmetrization fall into one per injective map of those inputs, each standing
    for ``(m - k)!`` permutations (``k`` inputs used): ``(perm, tree, copies)``, ``perm[i]``
    the image of input ``i + 1`` (``None`` when unused).  (All ``m!`` permutations one by
    one took minutes at 8 inputs: the four-legged Roller Walker at degree 2.)
    """
    used = [i for i in range(m) if degs[i + 1]]
    copies = math.factorial(m - len(used))
    out = []
    for images in itertools.permutations(range(1, m + 1), len(used)):
        perm = [None] * m
        for i, image in zip(used, images, strict=True):
            perm[i] = image
        tree = relabel(bracket, {0: 0, **{i + 1: perm[i] for i in used}})
        out.append((tuple(perm), tree, copies))
    return out


class BracketTable:
    """The P. Hall brackets of a system up to degree K, evaluated at x0, split good / bad.

    A bracket is *bad* when its degree in ``f0`` is odd and its degree in every ``f_i`` is
    even, *good* otherwise.  For each bad bracket the permuted copies needed by the
    symmetrization ``beta(B) = sum_pi B(f_pi(1), ..., f_pi(m))`` are evaluated too.
    """

    def __init__(self, ev: BracketEvaluator, x0, max_degree: int, atol: float) -> None:
        system = ev.system
        self.system, self.atol, self.max_degree = system, atol, max_degree
        m = system.m
        self.basis = hall_basis(m + 1, max_degree)
        self.V = ev.values(self.basis, x0)
        self.degs = [degrees(b, m) for b in self.basis]
        self.bad_idx = [k for k, d in enumerate(self.degs)
                        if d[0] % 2 == 1 and all(di % 2 == 0 for di in d[1:])]
        bad = set(self.bad_idx)
        self.good_idx = [k for k in range(len(self.basis)) if k not in bad]
        self.permuted: dict[int, list[tuple[tuple, Bracket, int]]] = {}
        trees: list[Bracket] = []
        for k in self.bad_idx:
            self.permuted[k] = _permuted(self.basis[k], self.degs[k], m)
            trees.extend(tree for _, tree, _ in self.permuted[k])
        self.tree_values = dict(zip(trees, ev.values(trees, x0).T, strict=True)) if trees else {}
        self.W = ev.values([(a, (0, b)) for a in range(1, m + 1) for b in range(1, m + 1)],
                           x0).T.reshape(m, m, system.n)

    def weight(self, theta: float) -> np.ndarray:
        """theta-degree ``theta n_0 + n_1 + ... + n_m`` of every bracket."""
        return np.array([theta * d[0] + sum(d[1:]) for d in self.degs])

    def lower(self, theta: float, below: float) -> np.ndarray:
        """Values of the good brackets of theta-degree below ``below``."""
        weight = self.weight(theta)
        return self.V[:, [j for j in self.good_idx if weight[j] < below - 1e-12]]

    def attempt(self, theta: float, t: tuple[float, ...]) -> list[BadBracket]:
        """Every bad bracket up to K, symmetrized with the diagonal scaling ``T = diag(1, *t)``."""
        weight = self.weight(theta)
        tt = (1.0, 1.0, *t)  # tt[0]: the drift, never scaled; tt[1] = 1 fixes the overall scale
        m, n, atol = self.system.m, self.system.n, self.atol
        out = []
        for k in self.bad_idx:
            d = self.degs[k]
            beta = np.zeros(n)
            for perm, tree, copies in self.permuted[k]:
                coef = copies * math.prod(tt[perm[i]] ** d[i + 1] for i in range(m)
                                          if d[i + 1])
                beta += coef * self.tree_values[tree]
            norm, bnorm = float(np.linalg.norm(self.V[:, k])), float(np.linalg.norm(beta))
            label = name(self.basis[k], self.system.field_names)
            if norm <= atol:
                out.append(BadBracket(label, d, norm, bnorm, 0.0, True, "vanishes at x0"))
                continue
            if bnorm <= atol:
                out.append(BadBracket(label, d, norm, bnorm, 0.0, True,
                                      "its symmetrization over the inputs vanishes at x0"))
                continue
            lower = self.V[:, [j for j in self.good_idx if weight[j] < weight[k] - 1e-12]]
            res = span_residual(beta, lower, atol)
            ok = res <= SPAN_TOL
            how = (f"symmetrized, in the span of {lower.shape[1]} good brackets of lower "
                   f"theta-degree (residual {res:.2e})" if ok else
                   "symmetrized, NOT in the span of the good brackets of lower theta-degree "
                   f"(residual {res:.2e})")
            out.append(BadBracket(label, d, norm, bnorm, res, ok, how))
        return out

    def solved_scaling(self, theta: float) -> tuple[float, ...] | None:
        """Diagonal scaling that neutralizes the degree-3 bad brackets ``[f_i,[f0,f_i]]``.

        Their symmetrization is linear in ``w = t^2``, so the condition is a non-negative
        least-squares problem in ``w >= 1`` (any ``w > 0`` rescales to that).
        """
        m, atol = self.system.m, self.atol
        Q = orthonormal_basis(self.lower(theta, theta + 2), atol)
        rows = []
        for k in self.bad_idx:
            if sum(self.degs[k]) != 3:
                continue
            i = next(j for j in range(1, m + 1) if self.degs[k][j] == 2)
            cols = np.zeros((self.system.n, m))
            for perm, tree, copies in self.permuted[k]:
                cols[:, perm[i - 1] - 1] += copies * self.tree_values[tree]
            rows.append(cols - Q @ (Q.T @ cols) if Q.shape[1] else cols)
        if not rows:
            return None
        C = np.vstack(rows)
        C = C / max(float(np.abs(C).max()), atol)
        ones = np.ones(m)
        w = ones + nnls(C, -C @ ones)
        if np.linalg.norm(C @ w) > 1e-9 * np.linalg.norm(w):
            return None
        return tuple(float(v) for v in np.sqrt(w / w[0]))

