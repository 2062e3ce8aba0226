"""Ipopt's per-iteration history: objective, infeasibilities, step size and barrier parameter.

CasADi's Ipopt interface records, in ``solver.stats()["iterations"]``, one entry per
iteration ``0..iter_count`` (iteration 0 is the initial point) for each of ``obj``,
``inf_pr``, ``inf_du``, ``mu``, ``d_norm``, ``alpha_pr``, ``alpha_du``,
``regularization_size`` (and more in some versions).  :class:`IterationHistory` keeps the
ones the convergence figure and ``solution.json`` need.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

from rollerblader_ocp.core.errors import InputError, shown

STATS_KEYS = {"objective": "obj", "inf_pr": "inf_pr", "inf_du": "inf_du",
              "alpha_pr": "alpha_pr", "mu": "mu"}
"""Field of :class:`IterationHistory` -> key of CasADi's ``stats()["iterations"]``."""


def _floats(values, what: str) -> tuple[float, ...]:
    """``values`` as a tuple of floats; :class:`InputError` naming ``what`` otherwise."""
    if isinstance(values, str | bytes | Mapping) or not hasattr(values, "__iter__"):
        raise InputError(f"{what}: expected a list of numbers, got {shown(values)}")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise InputError(f"{what}: expected a list of numbers, got the entry {shown(v)}")
        out.append(float(v))
    return tuple(out)


@dataclass(frozen=True)
class IterationHistory:
    """Ipopt's progress, one entry per iteration (entry 0 is the initial point).

    Attributes
    ----------
    objective : tuple of float
        Objective value (unscaled).
    inf_pr : tuple of float
        Primal infeasibility (largest constraint violation).
    inf_du : tuple of float
        Dual infeasibility (scaled, as Ipopt reports it).
    alpha_pr : tuple of float
        Primal step size of the step that led to the iterate (0 at iteration 0).
    mu : tuple of float
        Barrier parameter.

    Raises
    ------
    InputError
        If an entry is not a number or the tuples differ in length.
    """

    objective: tuple[float, ...] = ()
    inf_pr: tuple[float, ...] = ()
    inf_du: tuple[float, ...] = ()
    alpha_pr: tuple[float, ...] = ()
    mu: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _floats(getattr(self, f.name), f"history.{f.name}"))
        lengths = {f.name: len(getattr(self, f.name)) for f in fields(self)}
        if len(set(lengths.values())) > 1:
            raise InputError(f"history: every list must have the same length, got {lengths}")

    def __len__(self) -> int:
        return len(self.objective)

    @property
    def iterations(self) -> int:
        """Number of iterations (entries less the initial point; 0 if empty)."""
        return max(len(self) - 1, 0)

    @classmethod
    def from_stats(cls, stats: Mapping) -> IterationHistory:
        """The history in CasADi's ``solver.stats()``.

        Parameters
        ----------
        stats : mapping
            What ``casadi.Function.stats()`` returned after an Ipopt solve.

        Returns
        -------
        IterationHistory
            Empty if ``stats`` holds no ``"iterations"`` (Ipopt stopped before its first
            iterate); a missing series within it is filled with NaN.
        """
        table = stats.get("iterations") if isinstance(stats, Mapping) else None
        if not isinstance(table, Mapping) or not table:
            return cls()
        n = max((len(v) for v in table.values() if hasattr(v, "__len__")), default=0)
        values = {}
        for name, key in STATS_KEYS.items():
            series = [float(v) for v in table.get(key, ())]
            values[name] = tuple(series) if len(series) == n else (math.nan,) * n
        return cls(**values)

    @classmethod
    def from_dict(cls, data: Mapping, where: str = "history") -> IterationHistory:
        """Read back :meth:`as_dict` (e.g. from ``solution.json``).

        Raises
        ------
        InputError
            Naming ``where``, if ``data`` is not a table of the five equally long lists
            of numbers.
        """
        names = [f.name for f in fields(cls)]
        if not isinstance(data, Mapping) or set(data) != set(names):
            raise InputError(f"{where}: expected a table with the lists {names}, "
                             f"got {shown(data)}")
        values = {k: _floats(data[k], f"{where}.{k}") for k in names}
        if len({len(v) for v in values.values()}) > 1:
            raise InputError(f"{where}: every list must have the same length")
        return cls(**values)

    def as_dict(self) -> dict[str, list[float]]:
        """Plain dictionary of lists for JSON."""
        return {f.name: list(getattr(self, f.name)) for f in fields(self)}


__all__ = ["STATS_KEYS", "IterationHistory"]
