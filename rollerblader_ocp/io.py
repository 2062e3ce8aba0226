"""File I/O: problem files (TOML), named-problem lookup and atomic result directories.

This is the only module besides :mod:`rollerblader_ocp.cli` that touches files.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import tempfile
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rollerblader_ocp import schema
from rollerblader_ocp.ocp.problem import OcpProblem
from rollerblader_ocp.ocp.solution import TRAJECTORY_COLUMNS, MotionRecord
from rollerblader_ocp.ocp.spec import ocp_problem
from rollerblader_ocp.parameters import Parameters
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


def software_versions() -> dict[str, str]:
    """Versions of CasADi and of the Ipopt library bundled with it."""
    import casadi

    libs = sorted(Path(casadi.__file__).parent.glob("libipopt.so.*.*.*"))
    ipopt = libs[-1].name.removeprefix("libipopt.so.") if libs else "unknown"
    return {"casadi": casadi.__version__, "ipopt": ipopt}


def read_record(result_dir: Path) -> MotionRecord:
    """Read ``solution.json`` and ``trajectory.csv`` of a saved solve.

    Raises
    ------
    ProblemFileError
        If the directory is not a complete result.
    """
    result_dir = Path(result_dir)
    try:
        summary = json.loads((result_dir / "solution.json").read_text(encoding="utf-8"))
        lines = (result_dir / "trajectory.csv").read_text(encoding="utf-8").splitlines()
    except (OSError, json.JSONDecodeError) as exc:
        raise ProblemFileError(f"{result_dir}: not a solve result ({exc})") from None
    header = lines[0].split(",") if lines else []
    if tuple(header) != TRAJECTORY_COLUMNS:
        raise ProblemFileError(f"{result_dir}/trajectory.csv: unexpected columns")
    try:
        data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
        params = Parameters(**summary["parameters"])
        return MotionRecord(
            name=summary["name"], t=data[:, 0], q=data[:, 1:8], qdot=data[:, 8:15],
            U=data[:-1, 15:19], cost=float(summary["cost"]), baseline=summary.get("baseline"),
            params=params, ok=bool(summary["success"] and summary["verified"]),
        )
    except (KeyError, ValueError, IndexError, TypeError) as exc:
        raise ProblemFileError(f"{result_dir}: malformed result ({exc})") from None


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


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary sibling file and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".tmp-{path.name}-", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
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
