"""P. Hall basis of the free Lie algebra on the generators X_0 (drift), X_1, ..., X_m.

A bracket is a nested tuple: a generator is an int ``i``; ``(a, b)`` is ``[a, b]``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.limits import FLAG, Limits

Bracket = int | tuple


def degree(b: Bracket) -> int:
    """Total degree (number of leaves)."""
    return 1 if isinstance(b, int) else degree(b[0]) + degree(b[1])


def degrees(b: Bracket, m: int) -> tuple[int, ...]:
    """Degree in each generator X_0..X_m (number of leaves equal to each index)."""
    out = [0] * (m + 1)
    for leaf in leaves(b):
        out[leaf] += 1
    return tuple(out)


def leaves(b: Bracket) -> Iterator[int]:
    """Leaves from left to right."""
    if isinstance(b, int):
        yield b
    else:
        yield from leaves(b[0])
        yield from leaves(b[1])


def relabel(b: Bracket, mapping) -> Bracket:
    """The same tree with every leaf ``i`` replaced by ``mapping[i]``."""
    if isinstance(b, int):
        return mapping[b]
    return (relabel(b[0], mapping), relabel(b[1], mapping))


def name(b: Bracket, labels) -> str:
    """Readable form, e.g. ``[f1,[f0,f1]]``."""
    if isinstance(b, int):
        return labels[b]
    return f"[{name(b[0], labels)},{name(b[1], labels)}]"


def hall_basis(generators: int, max_degree: int) -> list[Bracket]:
    """P. Hall basis up to ``max_degree``, ordered by degree and then by construction.

    Parameters
    ----------
    generators : int
        Number of generators (drift plus inputs).
    max_degree : int
        Largest degree K >= 1.

    Notes
    -----
    Generators are Hall elements, ordered ``X_0 < X_1 < ...``; elements are ordered by
    degree first and then by the order in which they are generated.  ``[u, v]`` is a
    Hall element when ``u`` and ``v`` are, ``u < v``, and, if ``v = [x, y]``, then
    ``x <= u``.  The number of elements of degree n is Witt's formula
    ``(1/n) sum_{d | n} mu(d) m^(n/d)`` (checked in the tests).
    """
    if generators < 1 or max_degree < 1:
        raise InputError("need at least one generator and max_degree >= 1")
    order: list[Bracket] = list(range(generators))
    rank = {b: k for k, b in enumerate(order)}
    by_degree: dict[int, list[Bracket]] = {1: list(order)}
    for n in range(2, max_degree + 1):
        new = []
        for du in range(1, n):
            for u in by_degree[du]:
                for v in by_degree[n - du]:
                    if not rank[u] < rank[v]:
                        continue
                    if isinstance(v, tuple) and not rank[v[0]] <= rank[u]:
                        continue
                    new.append((u, v))
        by_degree[n] = new
        for b in new:
            rank[b] = len(order)
            order.append(b)
    return order


def witt_dimension(generators: int, n: int) -> int:
    """Dimension of the degree-n part of the free Lie algebra (Witt's formula)."""
    total = 0
    for d in range(1, n + 1):
        if n % d == 0:
            total += _mobius(d) * generators ** (n // d)
    return total // n


def witt_multidegree(multidegree) -> int:
    """Dimension of the part of the free Lie algebra with a given multidegree.

    Notes
    -----
    Generalised Witt formula: for ``n = (n_0, ..., n_m)`` with ``N = sum n_i``,
    ``dim = (1/N) sum_{d | gcd(n)} mu(d) (N/d)! / prod_i (n_i/d)!``.  It is the number of
    P. Hall elements of that multidegree (checked in the tests).
    """
    n = [int(v) for v in multidegree]
    total = sum(n)
    if total == 0 or min(n) < 0:
        return 0
    g = math.gcd(*n)
    acc = 0
    for d in range(1, g + 1):
        if g % d == 0:
            acc += _mobius(d) * math.factorial(total // d) // math.prod(
                math.factorial(v // d) for v in n)
    return acc // total


def _mobius(n: int) -> int:
    result, p = 1, 2
    while p * p <= n:
        if n % p == 0:
            n //= p
            if n % p == 0:
                return 0
            result = -result
        p += 1
    return -result if n > 1 else result



def hall_basis_size(generators: int, degree: int, stop: int | None = None) -> int:
    """Brackets of degree 1 to ``degree`` in the Hall basis on ``generators`` letters.

    Parameters
    ----------
    generators, degree : int
        Number of vector fields and largest bracket degree K.
    stop : int, optional
        Stop counting once the total exceeds ``stop`` (the result is then > ``stop``).

    Returns
    -------
    int
        ``sum(witt_dimension(generators, k) for k in 1..degree)``.
    """
    if generators <= 1:
        return max(generators, 0) if degree >= 1 else 0
    total = 0
    for k in range(1, degree + 1):
        total += witt_dimension(generators, k)
        if stop is not None and total > stop:
            break
    return total


def bracket_cost(generators: int, degree: int, state_dim: int, stop: int | None = None
                 ) -> int:
    """Estimated work of the brackets up to ``degree``: ``state_dim`` times the sum over the
    Hall basis of ``2**k`` for a bracket of degree ``k`` (its expression about doubles with
    each nesting: ``[X, Y] = DY X - DX Y``).  Counting stops once the total exceeds ``stop``.
    """
    if generators <= 1:
        return 2 * max(state_dim, 1) * max(generators, 0) if degree >= 1 else 0
    total = 0
    for k in range(1, degree + 1):
        total += max(state_dim, 1) * witt_dimension(generators, k) * 2 ** k
        if stop is not None and total > stop:
            break
    return total


def check_brackets(generators: int, degree: int, limits: Limits, *, state_dim: int) -> None:
    """Refuse a controllability check whose Hall basis exceeds ``limits.brackets`` or whose
    estimated work (:func:`bracket_cost`) exceeds ``limits.bracket_cost``.

    Parameters
    ----------
    generators : int
        Number of vector fields (drift and inputs).
    degree : int
        Largest bracket degree K (the ``--degree`` flag).
    limits : Limits
        The limits.
    state_dim : int
        Dimension of the state the fields live on (their size, the cost of each bracket).

    Raises
    ------
    InputError
        When the basis up to ``degree`` has more than ``limits.brackets`` elements, or its
        estimated work is more than ``limits.bracket_cost``.
    """
    size = hall_basis_size(generators, degree, stop=limits.brackets)
    if size > limits.brackets:
        raise InputError(
            f"--degree {degree}: the Hall basis on {generators} generators has more than "
            f"{limits.brackets} brackets, the limit (raise it with {FLAG} brackets=N)")
    cost = bracket_cost(generators, degree, state_dim, stop=limits.bracket_cost)
    if cost > limits.bracket_cost:
        raise InputError(
            f"--degree {degree}: the {size} brackets of {generators} fields on {state_dim} "
            f"states would cost more than {limits.bracket_cost} (state dimension x sum of "
            f"2^degree over the basis), the limit; lower --degree or raise it with {FLAG} "
            "bracket_cost=N")


__all__ = ["Bracket", "bracket_cost", "check_brackets", "degree", "degrees", "hall_basis",
           "hall_basis_size", "leaves", "name", "relabel", "witt_dimension", "witt_multidegree"]
