"""Strict, typed access to the tables of a parsed TOML file (no file access).

Every failure is a :class:`~rollerblader_ocp.core.errors.ProblemFileError` naming the file
and the dotted key, what was expected and what was found.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from rollerblader_ocp.core.errors import ProblemFileError, shown
from rollerblader_ocp.core.limits import MAX_MAGNITUDE

MAX_INTEGER = 10**9
"""Largest integer a problem file may hold (sizes are further bounded by :mod:`limits`)."""


def key_text(key: str) -> str:
    """``key`` for a message, elided when a file uses an absurdly long key."""
    return key if len(key) <= 60 else shown(key)


def is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _float(value: float) -> float:
    """``float(value)``, NaN for an integer too large for a float."""
    try:
        return float(value)
    except OverflowError:
        return math.nan


def bounded(value: float) -> bool:
    """Finite and of magnitude <= :data:`MAX_MAGNITUDE`."""
    value = _float(value)
    return math.isfinite(value) and abs(value) <= MAX_MAGNITUDE


class Table:
    """Typed, strict access to one TOML table; every failure names file and key."""

    def __init__(self, source: Path, data: dict, prefix: str = "") -> None:
        self.source, self.data, self.prefix = source, data, prefix
        self.used: set[str] = set()

    def _key(self, key: str) -> str:
        return key_text(f"{self.prefix}{key}")

    def fail(self, key: str, expected: str, got: Any = None) -> ProblemFileError:
        """Build the one-line error for ``key`` (the value shown cut to 60 characters)."""
        tail = "" if got is None else f", got {shown(got)}"
        return ProblemFileError(f"{self.source}: key '{self._key(key)}': expected {expected}{tail}")

    def has(self, key: str) -> bool:
        """Whether ``key`` is present."""
        return key in self.data

    def table(self, key: str, required: bool = True) -> Table | None:
        """Sub-table ``key``."""
        self.used.add(key)
        if key not in self.data:
            if required:
                raise self.fail(key, "a table (missing)")
            return None
        value = self.data[key]
        if not isinstance(value, dict):
            raise self.fail(key, "a table", value)
        return Table(self.source, value, f"{self._key(key)}.")

    def number(
        self, key: str, default: float | None = None, *, positive: bool = False,
        lo: float | None = None, hi: float | None = None,
    ) -> float:
        """A finite float (ints accepted), optionally required to be > 0 or in [lo, hi].

        Every number has magnitude at most :data:`MAX_MAGNITUDE`.
        """
        self.used.add(key)
        if key not in self.data:
            if default is None:
                raise self.fail(key, "a number (missing)")
            return default
        value = self.data[key]
        if not is_number(value):
            raise self.fail(key, "a number", value)
        if not bounded(value):
            raise self.fail(key, f"a finite number of magnitude <= {MAX_MAGNITUDE:g}", value)
        value = float(value)
        if positive and value <= 0.0:
            raise self.fail(key, "a number > 0", value)
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            expected = (f"a number >= {lo:g}" if hi is None else f"a number <= {hi:g}"
                        if lo is None else f"a number in [{lo:g}, {hi:g}]")
            raise self.fail(key, expected, value)
        return value

    def integer(self, key: str, default: int | None = None, *, minimum: int = 1) -> int:
        """An integer in ``[minimum, MAX_INTEGER]``."""
        self.used.add(key)
        if key not in self.data:
            if default is None:
                raise self.fail(key, "an integer (missing)")
            return default
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, int) \
                or not minimum <= value <= MAX_INTEGER:
            raise self.fail(key, f"an integer in [{minimum}, {MAX_INTEGER}]", value)
        return value

    def boolean(self, key: str, default: bool) -> bool:
        """``true`` or ``false``."""
        self.used.add(key)
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            raise self.fail(key, "true or false", value)
        return value

    def string(self, key: str, default: str | None = None, choices=None) -> str:
        """A string, optionally one of ``choices``."""
        self.used.add(key)
        if key not in self.data:
            if default is None:
                raise self.fail(key, "a string (missing)")
            return default
        value = self.data[key]
        if not isinstance(value, str) or (choices is not None and value not in choices):
            expected = "a string" if choices is None else "one of " + ", ".join(choices)
            raise self.fail(key, expected, value)
        return value

    def interval(self, key: str, default: tuple[float, float]) -> tuple[float, float]:
        """A pair ``[lo, hi]`` with ``lo <= hi``: ``inf``, ``-inf`` or bounded finite numbers."""
        self.used.add(key)
        if key not in self.data:
            return default
        value = self.data[key]
        ok = (isinstance(value, list) and len(value) == 2 and all(is_number(v) for v in value)
              and all(math.isinf(_float(v)) or bounded(v) for v in value) and value[0] <= value[1])
        if not ok:
            raise self.fail(key, "a pair [lo, hi] of numbers with lo <= hi (finite ones of "
                            f"magnitude <= {MAX_MAGNITUDE:g}, or -inf, inf)", value)
        return (float(value[0]), float(value[1]))

    def numbers(self, key: str, length: int, default: tuple[float, ...]) -> tuple[float, ...]:
        """A list of ``length`` finite numbers."""
        self.used.add(key)
        if key not in self.data:
            return default
        value = self.data[key]
        ok = (isinstance(value, list) and len(value) == length
              and all(is_number(v) and bounded(v) for v in value))
        if not ok:
            raise self.fail(key, f"a list of {length} finite numbers of magnitude <= "
                            f"{MAX_MAGNITUDE:g}", value)
        return tuple(float(v) for v in value)

    def strings(self, key: str, default: tuple[str, ...]) -> tuple[str, ...]:
        """A non-empty list of strings."""
        self.used.add(key)
        if key not in self.data:
            return default
        value = self.data[key]
        if not (isinstance(value, list) and value and all(isinstance(v, str) for v in value)):
            raise self.fail(key, "a non-empty list of strings", value)
        return tuple(value)

    def scalars(self) -> tuple[tuple[str, object], ...]:
        """Every key of this table as ``(key, value)``; values must be strings or numbers."""
        out = []
        for key, value in self.data.items():
            self.used.add(key)
            if isinstance(value, bool) or not isinstance(value, str | int | float):
                raise self.fail(key, "a string or a number", value)
            out.append((key, value))
        return tuple(out)

    def finish(self) -> None:
        """Reject keys that were never read: unknown keys are errors."""
        for key in self.data:
            if key not in self.used:
                raise ProblemFileError(f"{self.source}: unknown key '{self._key(str(key))}'")


__all__ = ["MAX_INTEGER", "Table", "bounded", "is_number", "key_text"]
