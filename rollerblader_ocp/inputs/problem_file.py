"""File I/O: problem files (TOML) and named-problem lookup.

Every file is read through :func:`read_bounded_text` (regular files only, at most a
limit of bytes, never blocking on a FIFO) and checked by :func:`check_nesting` before it
is parsed, so a hostile file cannot hang the program, exhaust its memory or overflow the
parser's recursion.  With :mod:`rollerblader_ocp.results.directory` (result directories) this is
the only module that opens files.

Command-line overrides (``--set KEY=VALUE``, ``--guess SPEC``) are applied to the parsed
tables here, before any validation (:func:`apply_overrides`, :func:`append_guesses`), and
the problem hash covers them (:func:`problem_sha256`).
"""

from __future__ import annotations

import datetime
import hashlib
import json
import math
import os
import re
import tomllib
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from rollerblader_ocp.core.errors import InputError, ProblemFileError, shown
from rollerblader_ocp.core.limits import FLAG, Limits
from rollerblader_ocp.files.locations import (
    MAX_NAME_CHARS,
    NAME_PATTERN,
    check_problem_name,
    cut,
    named_problems,
    sweeps_dir,
)
from rollerblader_ocp.files.reader import check_nesting, data_depth, read_bounded_text, read_toml
from rollerblader_ocp.inputs import schema
from rollerblader_ocp.inputs.ocp_file import ocp_problem
from rollerblader_ocp.inputs.sweep_file import parse_sweep
from rollerblader_ocp.motion.simulation import SimulationProblem
from rollerblader_ocp.ocp.problem import OcpProblem
from rollerblader_ocp.robot.registry import load_robot
from rollerblader_ocp.robot.schema import problem_robot

SET_FLAG = "--set"
GUESS_FLAG = "--guess"
MAX_OVERRIDES = 100
"""Most ``--set`` (and, separately, ``--guess``) items of one run."""
MAX_OVERRIDE_KEY_CHARS = 200
"""Longest ``KEY`` of ``--set KEY=VALUE``."""
MAX_OVERRIDE_VALUE_CHARS = 10_000
"""Longest ``VALUE`` of ``--set KEY=VALUE`` (and ``SPEC`` of ``--guess SPEC``)."""
DEFAULT_GUESSES = ("straight",)
"""``[guess] candidates`` when a file has none (as in :mod:`rollerblader_ocp.inputs.ocp_file`)."""
_KEY_PART = re.compile(r"[A-Za-z0-9_-]+")
"""A TOML bare key: one part of a dotted ``--set`` key."""
_BARE_WORD = re.compile(r"[A-Za-z][^\s\"'\[\]{},=#]*")
"""A ``--set`` value that is not TOML but is taken as a string (``reduced``, ``gait:x``)."""
_MESSAGE_KEY = re.compile(r"key '([^']*)'")


@dataclass(frozen=True)
class ProblemSource:
    """Where a problem came from: its name, its path, its tables and their hashes.

    Attributes
    ----------
    name : str
        The problem name (the file stem).
    path : Path
        The file.
    sha256 : str
        The problem hash: the file's SHA-256 without overrides, else
        :func:`problem_sha256` of its bytes and :attr:`overrides`.
    data : dict
        The parsed tables, overrides applied.
    overrides : dict
        ``KEY -> value`` of every ``--set`` in the order given, then
        ``guess.candidates`` (the whole list) when ``--guess`` was given.
    guesses : tuple of str
        The ``--guess`` candidates appended.
    file_sha256 : str
        The SHA-256 of the file's bytes alone (``sha256`` when empty).
    """

    name: str
    path: Path
    sha256: str
    data: dict
    overrides: dict = field(default_factory=dict)
    guesses: tuple[str, ...] = ()
    file_sha256: str = ""

    def __post_init__(self) -> None:
        if not self.file_sha256:
            object.__setattr__(self, "file_sha256", self.sha256)


def _locate(name_or_file: str) -> Path:
    """The path of a problem given by name or by path (names checked first)."""
    looks_like_path = name_or_file.endswith(".toml") or os.sep in name_or_file
    if looks_like_path:
        path = Path(name_or_file)
        check_problem_name(path.stem, name_or_file)
    else:
        check_problem_name(name_or_file, name_or_file)
        path = Path(name_or_file)
        if not path.exists():
            known = named_problems()
            if name_or_file not in known:
                listing = ", ".join(known) or "none"
                raise ProblemFileError(f"unknown problem {name_or_file!r} (known: {listing})")
            return known[name_or_file]
    if not path.exists():
        raise ProblemFileError(f"{cut(name_or_file)}: no such problem file")
    return path


def resolve(
    name_or_file: str, limits: Limits | None = None, *, overrides: Sequence[str] = (),
    guesses: Sequence[str] = (),
) -> ProblemSource:
    """Locate, read (bounded) and parse a problem given by name or by path.

    Parameters
    ----------
    name_or_file : str
        A problem name (a ``*.toml`` stem in :func:`problems_dir`) or a file.
    limits : Limits, optional
        ``file_bytes`` and ``nesting`` bound the file (defaults: 1 MiB, 32 levels).
    overrides : sequence of str
        ``KEY=VALUE`` items (``--set``) applied to the tables (see :func:`apply_overrides`).
    guesses : sequence of str
        Candidates appended to ``guess.candidates`` (``--guess``, see
        :func:`append_guesses`), after the overrides.

    Returns
    -------
    ProblemSource
        With the overrides applied and recorded, and the hash covering them.

    Raises
    ------
    ProblemFileError
        Bad or unknown name, unreadable, irregular or oversized file, too deep nesting or
        invalid TOML.
    InputError
        A bad ``--set`` or ``--guess`` item (naming the flag).
    """
    limits = limits or Limits()
    source, raw = _read_problem(name_or_file, limits)
    if not overrides and not guesses:
        return source
    return _overridden(source, raw, overrides, guesses, limits)


def reopen(name_or_file: str, recorded: Mapping[str, object],
           limits: Limits | None = None) -> ProblemSource:
    """A problem as a result recorded it: the file with the result's overrides applied.

    Parameters
    ----------
    name_or_file : str
        The problem file (``summary["problem_file"]``) or its name.
    recorded : mapping
        ``summary["overrides"]``: the ``--set`` pairs and, after ``--guess``,
        ``guess.candidates``, as :func:`resolve` recorded them.
    limits : Limits, optional
        Size limits.

    Returns
    -------
    ProblemSource
        Hashed as :func:`resolve` hashed it, so ``sha256`` equals the result's
        ``problem_sha256`` exactly when the file and the overrides are the same.
    """
    limits = limits or Limits()
    source, raw = _read_problem(name_or_file, limits)
    if not isinstance(recorded, Mapping) or not all(isinstance(k, str) for k in recorded):
        raise InputError(f"{source.path}: recorded overrides must be a table of keys, got "
                         f"{shown(recorded)}")
    pairs = dict(recorded)
    if not pairs:
        return source
    return _applied(source, raw, set_values(source.data, pairs, source.path), pairs, (), limits)


def _read_problem(name_or_file: str, limits: Limits) -> tuple[ProblemSource, bytes]:
    """The problem file as it is, and its bytes (see :func:`resolve`)."""
    path = _locate(name_or_file)
    text, data = read_toml(path, limits, "problem file")
    if data_depth(data) > limits.nesting + 1:
        raise ProblemFileError(f"{path}: tables nested deeper than {limits.nesting} levels, "
                               f"the limit (raise it with {FLAG} nesting=N)")
    raw = text.encode("utf-8")  # the file's bytes: UTF-8 decodes and encodes losslessly
    return ProblemSource(path.stem, path, problem_sha256(raw, {}), data), raw


def _overridden(source: ProblemSource, raw: bytes, overrides: Sequence[str],
                guesses: Sequence[str], limits: Limits) -> ProblemSource:
    """``source`` with ``--set`` and ``--guess`` applied, recorded and hashed."""
    pairs = parse_overrides(overrides, limits)
    data = set_values(source.data, pairs, source.path)
    if guesses:
        data, candidates = append_guesses(data, guesses, source.path)
        pairs["guess.candidates"] = candidates
    return _applied(source, raw, data, pairs, tuple(guesses), limits)


def _applied(source: ProblemSource, raw: bytes, data: dict, pairs: dict,
             guesses: tuple[str, ...], limits: Limits) -> ProblemSource:
    """``source`` with its tables replaced by ``data`` (``pairs`` applied), recorded and
    hashed."""
    if data_depth(data) > limits.nesting + 1:
        raise InputError(f"{SET_FLAG}: {source.path}: tables nested deeper than "
                         f"{limits.nesting} levels, the limit (raise it with {FLAG} nesting=N)")
    return ProblemSource(source.name, source.path, problem_sha256(raw, pairs), data, pairs,
                         guesses, source.sha256)


def parse_override(item: str, limits: Limits | None = None) -> tuple[str, object]:
    """Split one ``KEY=VALUE`` item of ``--set`` and parse its value as TOML.

    Parameters
    ----------
    item : str
        ``KEY=VALUE``: ``KEY`` a dotted path of TOML bare keys (``ocp.horizon``,
        ``gait.d1.amplitude``), ``VALUE`` a TOML value (``1.5``, ``[-0.6, 0.6]``,
        ``"adaptive"``, ``true``, ``{ offset = 0.1 }``).  Spaces around either are ignored.
    limits : Limits, optional
        ``nesting`` bounds the value's ``[`` / ``{`` nesting.

    Returns
    -------
    tuple
        The key and the value.  A value that is not TOML but a bare word (a letter, then
        no space, quote, bracket, brace, comma, ``=`` or ``#``: ``reduced``,
        ``gait:paper_forward``) is taken as that string.

    Raises
    ------
    InputError
        Naming ``--set``: no ``=``, a key or value too long, a malformed key, a value that
        is neither TOML nor a bare word, or a date or time.
    """
    text = str(item)
    key, sep, value = (part.strip() for part in text.partition("="))
    if not sep:
        raise InputError(f"{SET_FLAG} {shown(text)}: expected KEY=VALUE")
    if len(key) > MAX_OVERRIDE_KEY_CHARS:
        raise InputError(f"{SET_FLAG} {shown(key)}: KEY is {len(key)} characters long; at "
                         f"most {MAX_OVERRIDE_KEY_CHARS} are allowed")
    if len(value) > MAX_OVERRIDE_VALUE_CHARS:
        raise InputError(f"{SET_FLAG} {key}: VALUE is {len(value)} characters long; at most "
                         f"{MAX_OVERRIDE_VALUE_CHARS} are allowed")
    if not all(_KEY_PART.fullmatch(part) for part in key.split(".")):
        raise InputError(f"{SET_FLAG} {shown(text)}: expected KEY=VALUE with KEY a dotted "
                         "path of names (letters, digits, _ and -), e.g. ocp.horizon=1.5")
    return key, _toml_value(key, value, (limits or Limits()).nesting)


def _toml_value(key: str, text: str, max_depth: int) -> object:
    """``text`` parsed as one TOML value, or as a string when it is a bare word."""
    where = f"{SET_FLAG} {key}"
    check_nesting(text, max_depth, where)
    try:
        parsed = tomllib.loads(f"v = {text}")
    except (tomllib.TOMLDecodeError, RecursionError):
        if _BARE_WORD.fullmatch(text):
            return text
        raise InputError(f"{where}={shown(text)}: expected a TOML value (a number, true, "
                         "false, a quoted string, an array [...] or a table {...}) or a "
                         "bare word") from None
    if set(parsed) != {"v"}:
        raise InputError(f"{where}={shown(text)}: expected a single TOML value")
    if _holds_date(parsed["v"]):
        raise InputError(f"{where}={shown(text)}: expected a value that is not a date or time")
    return parsed["v"]


def _holds_date(value: object) -> bool:
    """Whether a parsed TOML value holds a date or time anywhere (iterative)."""
    stack = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, datetime.date | datetime.time):
            return True
        if isinstance(item, dict | list):
            stack.extend(item.values() if isinstance(item, dict) else item)
    return False


def parse_overrides(overrides: Sequence[str], limits: Limits | None = None) -> dict[str, object]:
    """``KEY -> value`` of ``--set`` items, in the order given (see :func:`parse_override`).

    Raises
    ------
    InputError
        Naming ``--set``: more than :data:`MAX_OVERRIDES` items, a bad item, a key given
        twice, or a key inside another one (``bounds`` and ``bounds.gamma``).
    """
    _check_items(overrides, "overrides")
    if len(overrides) > MAX_OVERRIDES:
        raise InputError(f"{SET_FLAG}: {len(overrides)} overrides given; at most "
                         f"{MAX_OVERRIDES} are allowed")
    pairs: dict[str, object] = {}
    for item in overrides:
        key, value = parse_override(item, limits)
        for other in pairs:
            if key == other or f"{key}.".startswith(f"{other}.") \
                    or f"{other}.".startswith(f"{key}."):
                raise InputError(f"{SET_FLAG} {key}: conflicts with {SET_FLAG} {other}; "
                                 "expected each key once, none inside another")
        pairs[key] = value
    return pairs


def _check_items(items: Sequence[str], what: str) -> None:
    """Refuse a bare string where a sequence of strings is expected (a caller's bug)."""
    if isinstance(items, str | bytes):
        raise TypeError(f"{what}: expected a sequence of strings, got the string {shown(items)}")


def set_values(data: dict, pairs: Mapping[str, object], source: str | os.PathLike) -> dict:
    """A copy of ``data`` with each dotted ``KEY`` set to its value.

    Missing intermediate tables are created.  ``data`` is not modified: the tables on
    each key's path are copied, the others shared.

    Raises
    ------
    InputError
        Naming ``--set``, the key and ``source``: a key inside a value that is not a table.
    """
    result = dict(data)
    for key, value in pairs.items():
        *parents, last = key.split(".")
        table = result
        for depth, part in enumerate(parents):
            child = table.get(part, {})
            if not isinstance(child, dict):
                where = ".".join(parents[:depth + 1])
                raise InputError(f"{SET_FLAG} {key}: {source}: key '{where}' is "
                                 f"{shown(child, 40)}, not a table; expected a table to set "
                                 f"'{key}' in")
            table[part] = dict(child)
            table = table[part]
        table[last] = value
    return result


def apply_overrides(data: dict, overrides: Sequence[str], source: str | os.PathLike,
                    limits: Limits | None = None) -> dict:
    """A copy of the parsed tables ``data`` with ``--set KEY=VALUE`` items applied.

    Parameters
    ----------
    data : dict
        The parsed problem file (not modified).
    overrides : sequence of str
        ``KEY=VALUE`` items (see :func:`parse_override` and :func:`parse_overrides`).
    source : str or path
        The file, for messages.
    limits : Limits, optional
        ``nesting`` bounds each value.

    Returns
    -------
    dict
        The new tables; validating them is the caller's business, so every check of a
        problem file applies to the overrides unchanged.

    Raises
    ------
    InputError
        A bad item, or a key inside a value that is not a table (naming ``--set``).
    """
    return set_values(data, parse_overrides(overrides, limits), source)


def append_guesses(data: dict, guesses: Sequence[str],
                   source: str | os.PathLike) -> tuple[dict, list]:
    """A copy of ``data`` with ``guesses`` appended to ``guess.candidates`` (``--guess``).

    A file without candidates starts from :data:`DEFAULT_GUESSES`; a candidate already
    listed is not repeated.  The strings are not checked here (the OCP spec does that).

    Returns
    -------
    tuple
        The new tables and the new candidate list.

    Raises
    ------
    InputError
        Naming ``--guess``: too many or too long candidates, ``guess`` not a table or
        ``guess.candidates`` not an array.
    """
    _check_items(guesses, "guesses")
    if len(guesses) > MAX_OVERRIDES:
        raise InputError(f"{GUESS_FLAG}: {len(guesses)} candidates given; at most "
                         f"{MAX_OVERRIDES} are allowed")
    table = data.get("guess", {})
    if not isinstance(table, dict):
        raise InputError(f"{GUESS_FLAG}: {source}: key 'guess': expected a table to append "
                         f"to, got {shown(table, 40)}")
    current = table.get("candidates", list(DEFAULT_GUESSES))
    if not isinstance(current, list):
        raise InputError(f"{GUESS_FLAG}: {source}: key 'guess.candidates': expected an array "
                         f"of strings to append to, got {shown(current, 40)}")
    candidates = list(current)
    for spec in (str(g) for g in guesses):
        if len(spec) > MAX_OVERRIDE_VALUE_CHARS:
            raise InputError(f"{GUESS_FLAG}: SPEC is {len(spec)} characters long; at most "
                             f"{MAX_OVERRIDE_VALUE_CHARS} are allowed")
        if spec not in candidates:
            candidates.append(spec)
    return set_values(data, {"guess.candidates": candidates}, source), candidates


def canonical_overrides(overrides: Mapping[str, object]) -> str:
    """The overrides as canonical JSON: keys sorted, no spaces, ASCII, ``Infinity``/``NaN``."""
    return json.dumps(dict(overrides), sort_keys=True, separators=(",", ":"),
                      ensure_ascii=True, allow_nan=True)


def problem_sha256(file_bytes: bytes, overrides: Mapping[str, object]) -> str:
    """The problem hash: the file's SHA-256, extended by the overrides when there are any.

    Parameters
    ----------
    file_bytes : bytes
        The problem file's bytes.
    overrides : mapping
        ``KEY -> value`` (:attr:`ProblemSource.overrides`).

    Returns
    -------
    str
        Without overrides ``sha256(file bytes)``, as always; with them
        ``sha256(file bytes + b"\0" + canonical_overrides(overrides) in ASCII)``.
    """
    if not overrides:
        return hashlib.sha256(file_bytes).hexdigest()
    return hashlib.sha256(file_bytes + b"\0" + canonical_overrides(overrides).encode())\
        .hexdigest()


def recorded_overrides(source: ProblemSource) -> dict:
    """The overrides for a summary: JSON-ready, ``inf`` / ``-inf`` / ``nan`` as strings."""
    return {key: _json_ready(value) for key, value in source.overrides.items()}


def _json_ready(value: object) -> object:
    """``value`` with non-finite floats spelled as TOML spells them (a strict JSON value)."""
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_ready(v) for v in value]
    return value


def override_note(message: str, source: ProblemSource) -> str:
    """What to append to an error about ``source`` that an override may have caused.

    Returns
    -------
    str
        ``" (from --set KEY)"`` (or ``" (from --guess)"``) when the message names an
        overridden key, a key inside it or one containing it; ``" (with --set K1, --set
        K2, ...)"`` when it names none but is about the file; else ``""``.
    """
    if not source.overrides:
        return ""
    named = _MESSAGE_KEY.findall(message)
    for key in source.overrides:
        if any(f"{k}.".startswith(f"{key}.") or f"{key}.".startswith(f"{k}.") for k in named):
            return f" (from {_flag(key, source)})"
    if not message.startswith(str(source.path)):
        return ""
    flags = [_flag(key, source) for key in source.overrides]
    return f" (with {', '.join(flags[:3])}{', ...' if len(flags) > 3 else ''})"


def _flag(key: str, source: ProblemSource) -> str:
    """``--set KEY``, or ``--guess`` for the candidates it extended."""
    return GUESS_FLAG if key == "guess.candidates" and source.guesses else f"{SET_FLAG} {key}"


@contextmanager
def attributed(source: ProblemSource) -> Iterator[None]:
    """Re-raise an :class:`InputError` raised while ``source`` is used, naming the file (when
    the message does not already) and with :func:`override_note` added: a refusal from the
    model or the simulator ("the mass matrix ... is singular") says which problem caused it."""
    try:
        yield
    except InputError as exc:
        message = str(exc)
        if str(source.path) not in message and display_path(source.path) not in message:
            message = f"{source.path}: {message}"
        exc.args = (f"{message}{override_note(message, source)}",)
        raise


def display_path(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it, else absolute."""
    path = Path(path).resolve()
    try:
        return str(path.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def load_simulation(source: ProblemSource, limits: Limits | None = None) -> SimulationProblem:
    """The :class:`~rollerblader_ocp.motion.simulation.SimulationProblem` of a resolved
    simulation file, for the robot it names (by default the default robot), its
    ``[parameters]`` applied."""
    root = schema.Table(source.path, source.data)
    robot = problem_robot(root, lambda name: load_robot(name, limits,
                                                        relative_to=source.path.parent))
    return schema.simulation_problem(source.name, source.path, source.data, robot)


def problem_kind(source: ProblemSource) -> str:
    """``"ocp"`` or ``"simulation"``, from the file's top-level tables."""
    if "ocp" in source.data:
        return "ocp"
    if "simulation" in source.data:
        return "simulation"
    raise ProblemFileError(f"{source.path}: neither an [ocp] nor a [simulation] problem")


def load_ocp_problem(
    source: ProblemSource, limits: Limits | None = None,
) -> tuple[OcpProblem, dict[str, SimulationProblem]]:
    """Build an :class:`OcpProblem` and load the gaits it refers to.

    Parameters
    ----------
    source : ProblemSource
        The resolved OCP file.
    limits : Limits, optional
        Bounds on the gait files read (see :func:`resolve`).

    Returns
    -------
    tuple
        The problem and a mapping from gait name to :class:`SimulationProblem`.
    """
    gaits: dict[str, SimulationProblem] = {}

    def load_gait(name: str) -> SimulationProblem:
        if name not in gaits:
            try:
                ref = resolve(name, limits)
                if problem_kind(ref) != "simulation":
                    raise ProblemFileError(f"{ref.path} is not a gait (simulation) file")
                gaits[name] = load_simulation(ref, limits)
            except InputError as exc:  # the parser adds the file and the key
                raise ProblemFileError(str(exc)) from None
        return gaits[name]

    def robot(name: str):
        return load_robot(name, limits, relative_to=source.path.parent)

    return ocp_problem(source.name, source.path, source.data, load_gait, robot), gaits


def describe(path: Path) -> str:
    """One-line description of a problem file (its ``description`` key)."""
    limits = Limits()
    try:
        text = read_bounded_text(path, limits.file_bytes, "problem file")
        check_nesting(text, limits.nesting, path)
        data = tomllib.loads(text)
    except (InputError, tomllib.TOMLDecodeError):
        return "(unreadable)"
    text = data.get("description", "")
    return text if isinstance(text, str) else ""


def read_named(name_or_file: str, directory: Path, what: str, limits: Limits
               ) -> tuple[Path, dict]:
    """A ``what`` file (sweep, library, plan) given by name (``directory/<name>.toml``) or by
    path, read bounded and parsed.

    Raises
    ------
    ProblemFileError
        Unknown name, unreadable, oversized, too deeply nested or invalid TOML.
    """
    if not name_or_file or len(name_or_file) > 4096 or "\0" in name_or_file:
        raise ProblemFileError(f"{cut(name_or_file)}: not a {what} name or file")
    named = directory / f"{name_or_file}.toml"
    is_name = len(name_or_file) <= MAX_NAME_CHARS and NAME_PATTERN.fullmatch(name_or_file)
    path = named if is_name and named.is_file() else Path(name_or_file)
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in directory.glob("*.toml"))) or "none"
        raise ProblemFileError(f"{cut(name_or_file)}: no such {what} file (named {what}s: "
                               f"{known})")
    check_problem_name(path.stem, name_or_file, what)  # it names the results, and is printed
    text = read_bounded_text(path, limits.file_bytes, f"{what} file")
    check_nesting(text, limits.nesting, path)
    try:
        return path, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProblemFileError(f"{path}: not valid TOML ({exc})") from None


def problem_named_in(base: str, path: Path) -> str:
    """``base`` as :func:`resolve` takes it: a problem name, or a path made absolute against
    the directory of the file ``path`` that names it."""
    if NAME_PATTERN.fullmatch(base) and base in named_problems():
        return base
    return str((path.parent / base).resolve())


def load_sweep(name_or_file: str, limits: Limits | None = None):
    """Read and parse a sweep file given by name (in :func:`sweeps_dir`) or by path.

    Returns
    -------
    (SweepSpec, Path, str)
        The sweep, its file, and its base problem as :func:`resolve` takes it: a problem
        name, or a path made absolute against the sweep file's directory.

    Raises
    ------
    ProblemFileError
        Unknown name, unreadable, oversized or invalid TOML.
    InputError
        A bad sweep (naming the file and the key).
    """
    limits = limits or Limits()
    path, data = read_named(name_or_file, sweeps_dir(), "sweep", limits)
    try:
        spec = parse_sweep(data, path.stem, limits.sweep_points)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    return spec, path, problem_named_in(spec.base, path)


