"""File I/O: problem files (TOML), named-problem lookup and atomic result directories.

This is the only module besides :mod:`rollerblader_ocp.cli` that touches files.
"""

from __future__ import annotations

import hashlib
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

from rollerblader_ocp import schema
from rollerblader_ocp.ocp.problem import OcpProblem
from rollerblader_ocp.ocp.spec import ocp_problem
from rollerblader_ocp.schema import ProblemFileError
from rollerblader_ocp.simulation import GaitProblem

PROBLEMS_ENV = "ROLLERBLADER_PROBLEMS"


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


def display_path(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it, else absolute."""
    path = Path(path).resolve()
    try:
        return str(path.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def load_gait_problem(source: ProblemSource) -> GaitProblem:
    """Build a :class:`GaitProblem` from a resolved simulation file."""
    return schema.gait_problem(source.name, source.path, source.data)


def problem_kind(source: ProblemSource) -> str:
    """``"ocp"`` or ``"simulation"``, from the file's top-level tables."""
    if "ocp" in source.data:
        return "ocp"
    if "simulation" in source.data:
        return "simulation"
    raise ProblemFileError(f"{source.path}: neither an [ocp] nor a [simulation] problem")


def load_ocp_problem(source: ProblemSource) -> tuple[OcpProblem, dict[str, GaitProblem]]:
    """Build an :class:`OcpProblem` and load the gaits it refers to.

    Returns
    -------
    tuple
        The problem and a mapping from gait name to :class:`GaitProblem`.
    """
    gaits: dict[str, GaitProblem] = {}

    def load_gait(name: str) -> GaitProblem:
        if name not in gaits:
            try:
                ref = resolve(name)
                if problem_kind(ref) != "simulation":
                    raise ProblemFileError(f"{ref.path} is not a gait (simulation) file")
                gaits[name] = load_gait_problem(ref)
            except ProblemFileError as exc:
                raise ProblemFileError(f"{source.path}: gait {name!r}: {exc}") from None
        return gaits[name]

    return ocp_problem(source.name, source.path, source.data, load_gait), gaits


def describe(path: Path) -> str:
    """One-line description of a problem file (its ``description`` key)."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
        return "(unreadable)"
    text = data.get("description", "")
    return text if isinstance(text, str) else ""
