"""A sweep file: a base problem, axes over its keys, and how to visit the points (data only)."""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass

import numpy as np

from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.files.toml_text import toml_value

SCALES = ("linear", "log")
TOP_KEYS = {"description", "base", "set", "axis", "samples", "seed", "continuation", "mark",
            "pareto"}
AXIS_KEYS = {"key", "values", "range", "scale"}
MAX_AXES = 4
COLUMNS = ("index", "label", "status", "verified", "cost", "T", "dx", "speed", "baseline",
           "iterations", "wall_time_s", "guess", "warm_start", "path", "reason")
"""The columns of ``sweep.csv`` after the axis columns."""
NUMERIC_COLUMNS = ("cost", "T", "dx", "speed", "baseline", "iterations", "wall_time_s")
"""The columns a ``pareto`` front may name besides the axes'."""


@dataclass(frozen=True)
class Axis:
    """One swept key of the base problem.

    Attributes
    ----------
    key : str
        A dotted problem key, as for ``--set`` (``end.dx``, ``parameters.c_roll``).
    values : tuple
        The values of a grid axis (numbers, strings or booleans).
    bounds : tuple of float or None
        ``(lo, hi)`` of a ``range`` axis (used by Latin hypercube sampling).
    scale : str
        ``"linear"`` or ``"log"`` spacing of a ``range``.
    """

    key: str
    values: tuple
    bounds: tuple[float, float] | None = None
    scale: str = "linear"


@dataclass(frozen=True)
class SweepPoint:
    """One point: its index and the value of every axis."""

    index: int
    values: tuple[tuple[str, object], ...]
    fixed: tuple[tuple[str, object], ...] = ()

    @property
    def label(self) -> str:
        """Directory name under ``points/``: ``p0000``, ``p0001``, ..."""
        return f"p{self.index:04d}"

    @property
    def overrides(self) -> list[str]:
        """The ``--set`` items of this point: the sweep's fixed ones, then the axes'."""
        return [f"{k}={toml_value(v)}" for k, v in (*self.fixed, *self.values)]


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file.

    Attributes
    ----------
    base : str
        The base problem (a name or a path).
    fixed : tuple of (str, value)
        ``[set]``: overrides applied to every point before the axes'.
    axes : tuple of Axis
        One to :data:`MAX_AXES` axes; several form a grid, unless ``samples`` is set.
    samples : int or None
        Latin hypercube sample size over the ``range`` axes instead of the grid.
    seed : int
        Seed of the Latin hypercube.
    continuation : bool
        Visit the points along the last axis and warm-start each from its solved
        neighbour (falling back to the problem's own guesses).
    mark : dict
        Where the paper's gait lies in the swept space (``{key: value, "label": text}``),
        marked on the figures.
    pareto : tuple of str or None
        Two columns of ``sweep.csv`` whose Pareto front is drawn (both minimised, or a
        leading ``-`` to maximise: ``["-speed", "cost"]``).
    """

    name: str
    description: str
    base: str
    axes: tuple[Axis, ...]
    fixed: tuple[tuple[str, object], ...] = ()
    samples: int | None = None
    seed: int = 0
    continuation: bool = False
    mark: tuple[tuple[str, object], ...] = ()
    pareto: tuple[str, str] | None = None

    def points(self) -> list[SweepPoint]:
        """Every point, in visiting order (grid: the last axis fastest)."""
        if self.samples is not None:
            return _latin_hypercube(self.axes, self.samples, self.seed, self.fixed)
        grid = itertools.product(*(a.values for a in self.axes))
        return [SweepPoint(k, tuple(zip((a.key for a in self.axes), combo, strict=True)),
                           self.fixed) for k, combo in enumerate(grid)]

    @property
    def size(self) -> int:
        """Number of points."""
        return self.samples if self.samples is not None else math.prod(
            len(a.values) for a in self.axes)

    def chains(self) -> list[list[SweepPoint]]:
        """Continuation chains: the points that differ only in the last axis, in order.

        Without continuation every point is its own chain.  Chains are independent and run
        in parallel; inside one, each point is warm-started from the one before.
        """
        points = self.points()
        if not self.continuation or self.samples is not None:
            return [[p] for p in points]
        n_last = len(self.axes[-1].values)
        return [points[k:k + n_last] for k in range(0, len(points), n_last)]


def _number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{what}: expected a finite number, got {shown(value)}")
    return float(value)


def _count(value, what: str, top: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= top:
        raise InputError(f"{what}: expected an integer from 1 to {top}, got {shown(value)}")
    return value


def _spaced(lo: float, hi: float, n: int, scale: str, what: str) -> tuple[float, ...]:
    if not lo < hi:
        raise InputError(f"{what}: expected lo < hi, got [{lo:g}, {hi:g}]")
    if scale == "log":
        if lo <= 0:
            raise InputError(f"{what}: a log range needs lo > 0, got {lo:g}")
        vals = np.geomspace(lo, hi, n) if n > 1 else np.array([lo])
    else:
        vals = np.linspace(lo, hi, n) if n > 1 else np.array([lo])
    return tuple(float(v) for v in vals)


def parse_axis(item: object, k: int, max_points: int) -> Axis:
    """One ``[[axis]]`` table."""
    what = f"axis {k + 1}"
    if not isinstance(item, dict):
        raise InputError(f"{what}: expected a table with key and values or range")
    unknown = set(item) - AXIS_KEYS
    if unknown:
        raise InputError(f"{what}: unknown key {shown(sorted(unknown)[0])} "
                         f"(expected {', '.join(sorted(AXIS_KEYS))})")
    key = item.get("key")
    if not isinstance(key, str) or not key or len(key) > 100:
        raise InputError(f"{what}: key must be a dotted problem key such as 'end.dx', "
                         f"got {shown(key)}")
    scale = item.get("scale", "linear")
    if scale not in SCALES:
        raise InputError(f"{what} ({key}): scale must be linear or log, got {shown(scale)}")
    if ("values" in item) == ("range" in item):
        raise InputError(f"{what} ({key}): give exactly one of values or range")
    if "values" in item:
        values = item["values"]
        if not isinstance(values, list) or not 1 <= len(values) <= max_points:
            raise InputError(f"{what} ({key}): values must be a list of 1 to {max_points} "
                             "items")
        if not all(isinstance(v, bool | int | float | str) for v in values):
            raise InputError(f"{what} ({key}): values must be numbers, strings or booleans")
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                raise InputError(f"{what} ({key}): values must be finite, got {v!r}")
        seen: set = set()
        for v in values:  # the same point twice would be solved twice, one row each
            if (type(v), v) in seen:
                raise InputError(f"{what} ({key}): values repeat {shown(v)}")
            seen.add((type(v), v))
        return Axis(key, tuple(values), None, scale)
    rng = item["range"]
    if not isinstance(rng, list) or len(rng) != 3:
        raise InputError(f"{what} ({key}): range must be [lo, hi, n]")
    lo, hi = _number(rng[0], f"{what} ({key}) lo"), _number(rng[1], f"{what} ({key}) hi")
    n = _count(rng[2], f"{what} ({key}) n", max_points)
    return Axis(key, _spaced(lo, hi, n, scale, f"{what} ({key})"), (lo, hi), scale)


def parse_sweep(data: dict, name: str, max_points: int) -> SweepSpec:
    """A :class:`SweepSpec` from a parsed sweep file, with clear errors.

    Raises
    ------
    InputError
        Unknown or missing keys, bad axes, more than ``max_points`` points.
    """
    unknown = set(data) - TOP_KEYS
    if unknown:
        raise InputError(f"unknown key {shown(sorted(unknown)[0])} "
                         f"(expected {', '.join(sorted(TOP_KEYS))})")
    base = data.get("base")
    if not isinstance(base, str) or not base:
        raise InputError("base: expected the name or path of an OCP problem, "
                         f"got {shown(base)}")
    axes_data = data.get("axis")
    if not isinstance(axes_data, list) or not 1 <= len(axes_data) <= MAX_AXES:
        raise InputError(f"axis: expected 1 to {MAX_AXES} [[axis]] tables")
    axes = tuple(parse_axis(item, k, max_points) for k, item in enumerate(axes_data))
    if len({a.key for a in axes}) != len(axes):
        raise InputError("axis: the same key is swept twice")
    samples = data.get("samples")
    if samples is not None:
        samples = _count(samples, "samples", max_points)
        if any(a.bounds is None for a in axes):
            raise InputError("samples: a Latin hypercube needs every axis given as a range")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise InputError(f"seed: expected an integer from 0 to 2^32 - 1, got {shown(seed)}")
    continuation = data.get("continuation", False)
    if not isinstance(continuation, bool):
        raise InputError(f"continuation: expected true or false, got {shown(continuation)}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise InputError(f"description: expected a string, got {shown(description)}")
    spec = SweepSpec(name, description, base, axes,
                     _fixed(data.get("set", {}), axes), samples, seed, continuation,
                     _mark(data.get("mark", {}), axes), _pareto(data.get("pareto"), axes))
    if spec.size > max_points:
        raise InputError(f"the sweep has {spec.size} points, more than the limit of "
                         f"{max_points} (raise it with --limit sweep_points=N)")
    return spec


def _fixed(table: object, axes) -> tuple[tuple[str, object], ...]:
    if not isinstance(table, dict):
        raise InputError("set: expected a table of problem keys, e.g. "
                         "{ \"ocp.intervals\" = 30 }")
    swept = {a.key for a in axes}
    for key, value in table.items():
        if key in swept:
            raise InputError(f"set: {shown(key)} is also an axis")
        if not isinstance(value, bool | int | float | str | list):
            raise InputError(f"set.{key}: expected a number, string, boolean or list")
    return tuple(table.items())


def _mark(mark: object, axes) -> tuple[tuple[str, object], ...]:
    if not isinstance(mark, dict):
        raise InputError("mark: expected a table such as { label = \"paper gait\", "
                         "\"end.dx\" = 0.207 }")
    swept = [a.key for a in axes]
    for k, v in mark.items():
        if k == "label":
            if not isinstance(v, str):
                raise InputError(f"mark.label: expected a string, got {shown(v)}")
        elif k in swept:
            _number(v, f"mark.{k}")
        else:
            raise InputError(f"mark: unknown key {shown(k)} (expected label or a swept key: "
                             f"{', '.join(swept)})")
    return tuple(mark.items())


def _pareto(pareto: object, axes) -> tuple[str, str] | None:
    if pareto is None:
        return None
    if (not isinstance(pareto, list) or len(pareto) != 2
            or not all(isinstance(p, str) and p.lstrip("-") for p in pareto)):
        raise InputError("pareto: expected two column names, e.g. [\"-speed\", \"cost\"]")
    known = (*(a.key for a in axes), *NUMERIC_COLUMNS)
    for column in pareto:
        if column.removeprefix("-") not in known:
            raise InputError(f"pareto: no column {shown(column.removeprefix('-'))} in "
                             f"sweep.csv (expected a swept key or one of "
                             f"{', '.join(NUMERIC_COLUMNS)})")
    return (pareto[0], pareto[1])


def _latin_hypercube(axes, samples: int, seed: int, fixed=()) -> list[SweepPoint]:
    """``samples`` points, one per stratum of every axis, strata paired at random."""
    rng = np.random.default_rng(seed)
    cols = []
    for a in axes:
        u = (rng.permutation(samples) + rng.random(samples)) / samples
        lo, hi = a.bounds
        if a.scale == "log":
            cols.append(np.exp(np.log(lo) + u * (np.log(hi) - np.log(lo))))
        else:
            cols.append(lo + u * (hi - lo))
    return [SweepPoint(k, tuple((a.key, float(c[k])) for a, c in zip(axes, cols, strict=True)),
                       fixed) for k in range(samples)]


SCHEDULER_SCHEMES = ("tcp", "tls")
"""The Dask protocols ``--scheduler`` may name (``HOST:PORT`` alone is ``tcp``)."""

_SCHEDULER = re.compile(r"(?:(?P<scheme>[a-z]+)://)?(?P<host>\[[0-9A-Fa-f:.]+\]|"
                        r"[A-Za-z0-9](?:[A-Za-z0-9.-]{0,252}[A-Za-z0-9])?):(?P<port>[0-9]{1,5})")


def scheduler_address(text: str) -> tuple[str, str, int]:
    """``(scheme, host, port)`` of a ``--scheduler`` address ``[tcp|tls://]HOST:PORT``.

    Raises
    ------
    InputError
        Anything else (no port, a port outside 1 to 65535, another protocol, a path).
    """
    match = _SCHEDULER.fullmatch(text) if isinstance(text, str) else None
    scheme = (match.group("scheme") or "tcp") if match else ""
    port = int(match.group("port")) if match else 0
    if match is None or scheme not in SCHEDULER_SCHEMES or not 1 <= port <= 65535:
        raise InputError(f"--scheduler: expected tcp://HOST:PORT (or tls://, a port 1 to "
                         f"65535), got {shown(text)}")
    return scheme, match.group("host").strip("[]"), port
