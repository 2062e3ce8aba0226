"""File I/O: problem files (TOML), named-problem lookup and atomic result directories.

This is the only module besides :mod:`rollerblader_ocp.cli` that touches files.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import shutil
import tempfile
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rollerblader_ocp.gait import Channel, Gait
from rollerblader_ocp.model.reduced import R_NAMES
from rollerblader_ocp.parameters import Parameters
from rollerblader_ocp.simulation import GaitProblem

PROBLEMS_ENV = "ROLLERBLADER_PROBLEMS"


class ProblemFileError(ValueError):
    """A problem file is missing, malformed or holds a wrong value (CLI exit code 2)."""


@dataclass(frozen=True)
class ProblemSource:
    """Where a problem came from: its name, its path and the SHA-256 of its bytes."""

    name: str
    path: Path
    sha256: str
    data: dict


def problems_dir() -> Path:
    """Directory of named problems.

    Notes
    -----
    ``$ROLLERBLADER_PROBLEMS`` if set, else ``./problems`` if it exists, else the
    ``problems/`` directory of the source checkout the package was installed from.
    """
    env = os.environ.get(PROBLEMS_ENV)
    if env:
        return Path(env)
    local = Path.cwd() / "problems"
    if local.is_dir():
        return local
    return Path(__file__).resolve().parent.parent / "problems"


def named_problems() -> dict[str, Path]:
    """Map of problem name to path for every ``*.toml`` in :func:`problems_dir`."""
    d = problems_dir()
    if not d.is_dir():
        return {}
    return {p.stem: p for p in sorted(d.glob("*.toml"))}


def resolve(name_or_file: str) -> ProblemSource:
    """Locate and parse a problem given by name or by path.

    Raises
    ------
    ProblemFileError
        Unknown name, unreadable file or invalid TOML.
    """
    candidate = Path(name_or_file)
    if candidate.suffix == ".toml" or candidate.exists() or os.sep in name_or_file:
        path = candidate
        if not path.is_file():
            raise ProblemFileError(f"{name_or_file}: no such problem file")
    else:
        known = named_problems()
        if name_or_file not in known:
            listing = ", ".join(known) or "none"
            raise ProblemFileError(f"unknown problem {name_or_file!r} (known: {listing})")
        path = known[name_or_file]
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ProblemFileError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ProblemFileError(f"{path}: not valid TOML ({exc})") from None
    return ProblemSource(path.stem, path, hashlib.sha256(raw).hexdigest(), data)


class Table:
    """Typed, strict access to one TOML table; every failure names file and key."""

    def __init__(self, source: Path, data: dict, prefix: str = "") -> None:
        self.source, self.data, self.prefix = source, data, prefix
        self.used: set[str] = set()

    def _key(self, key: str) -> str:
        return f"{self.prefix}{key}"

    def fail(self, key: str, expected: str, got: Any = None) -> ProblemFileError:
        """Build the one-line error for ``key``."""
        tail = "" if got is None else f", got {got!r}"
        return ProblemFileError(f"{self.source}: key '{self._key(key)}': expected {expected}{tail}")

    def has(self, key: str) -> bool:
        """Whether ``key`` is present."""
        return key in self.data

    def table(self, key: str, required: bool = True) -> Table | None:
        """Sub-table ``key``."""
        self.used.add(key)
        if key not in self.data:
            if required:
                raise self.fail(key, "a table")
            return None
        value = self.data[key]
        if not isinstance(value, dict):
            raise self.fail(key, "a table", value)
        return Table(self.source, value, f"{self._key(key)}.")

    def number(
        self, key: str, default: float | None = None, *, positive: bool = False,
        lo: float | None = None, hi: float | None = None,
    ) -> float:
        """A finite float (ints accepted), optionally required to be > 0 or in [lo, hi]."""
        self.used.add(key)
        if key not in self.data:
            if default is None:
                raise self.fail(key, "a number (missing)")
            return default
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, "a number", value)
        value = float(value)
        if not math.isfinite(value):
            raise self.fail(key, "a finite number", value)
        if positive and value <= 0.0:
            raise self.fail(key, "a number > 0", value)
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise self.fail(key, f"a number in [{lo}, {hi}]", value)
        return value

    def integer(self, key: str, default: int | None = None, *, minimum: int = 1) -> int:
        """An integer >= ``minimum``."""
        self.used.add(key)
        if key not in self.data:
            if default is None:
                raise self.fail(key, "an integer (missing)")
            return default
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.fail(key, f"an integer >= {minimum}", value)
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

    def finish(self) -> None:
        """Reject keys that were never read: unknown keys are errors."""
        for key in self.data:
            if key not in self.used:
                raise ProblemFileError(f"{self.source}: unknown key '{self._key(key)}'")


def read_parameters(root: Table) -> Parameters:
    """The optional ``[parameters]`` table (defaults: the paper's values)."""
    table = root.table("parameters", required=False)
    if table is None:
        return Parameters()
    defaults = Parameters()
    values = {k: table.number(k, getattr(defaults, k), positive=True) for k in ("m", "M", "Ic",
                                                                                "Ip", "b")}
    table.finish()
    return Parameters(**values)


def read_gait(root: Table, key: str = "gait") -> Gait:
    """A ``[gait.<channel>]`` set of tables holding eq. (23)'s coefficients."""
    table = root.table(key)
    channels = {}
    for name in R_NAMES:
        ch = table.table(name)
        channels[name] = Channel(
            offset=ch.number("offset"),
            amplitude=ch.number("amplitude"),
            period=ch.number("period", positive=True),
            phase=ch.number("phase"),
        )
        ch.finish()
    table.finish()
    return Gait(**channels)


def load_gait_problem(source: ProblemSource) -> GaitProblem:
    """Build a :class:`GaitProblem` from a simulation file.

    Raises
    ------
    ProblemFileError
        On any missing, unknown or ill-typed key.
    """
    root = Table(source.path, source.data)
    if "simulation" not in source.data:
        raise ProblemFileError(f"{source.path}: not a simulation problem (no [simulation] table)")
    root.string("description", "")
    sim = root.table("simulation")
    duration = sim.number("duration", positive=True)
    sim.finish()
    init = root.table("initial")
    g0 = (init.number("x"), init.number("y"), init.number("theta"))
    p0 = init.number("p")
    init.finish()
    gait = read_gait(root)
    params = read_parameters(root)
    root.finish()
    return GaitProblem(source.name, gait, duration, g0, p0, params)


def describe(path: Path) -> str:
    """One-line description of a problem file (its ``description`` key)."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
        return "(unreadable)"
    text = data.get("description", "")
    return text if isinstance(text, str) else ""


@contextlib.contextmanager
def atomic_directory(target: Path) -> Iterator[Path]:
    """Yield a temporary directory that replaces ``target`` only if the block succeeds.

    Notes
    -----
    The files are written into a sibling temporary directory, which is renamed onto
    ``target`` at the end, so an interrupted run never leaves a half-written
    ``target``.  A previous ``target`` is replaced only after the new one is
    complete.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{target.name}-", dir=target.parent))
    try:
        yield tmp
        old = None
        if target.exists():
            old = target.with_name(f".tmp-old-{target.name}-{os.getpid()}")
            target.rename(old)
        tmp.rename(target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_json(path: Path, obj: dict) -> None:
    """Write ``obj`` as indented JSON."""
    path.write_text(json.dumps(obj, indent=2, sort_keys=False) + "\n", encoding="utf-8")


def write_csv(path: Path, header: list[str], rows) -> None:
    """Write a CSV file with full float precision (``repr`` round-trips)."""
    with path.open("w", encoding="utf-8") as fh:
        fh.write(",".join(header) + "\n")
        for row in rows:
            fh.write(",".join(repr(float(v)) for v in row) + "\n")


def write_result(target: Path, writer: Callable[[Path], None]) -> Path:
    """Run ``writer(tmpdir)`` inside :func:`atomic_directory` and return ``target``."""
    with atomic_directory(target) as tmp:
        writer(tmp)
    return target
