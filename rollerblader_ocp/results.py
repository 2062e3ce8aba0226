"""Result directories: their layout, atomic writing and reading back.

This module and :mod:`rollerblader_ocp.io` (problem files) are the only ones that touch files.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from rollerblader_ocp.model.full import FullModel
from rollerblader_ocp.ocp.solution import TRAJECTORY_COLUMNS, MotionRecord
from rollerblader_ocp.parameters import Parameters
from rollerblader_ocp.schema import ProblemFileError
from rollerblader_ocp.trajectory import Trajectory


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
        trajectory = Trajectory(data[:, 0], data[:, 1:8], data[:, 8:15], data[:-1, 15:19],
                                FullModel(params))
        return MotionRecord(
            name=summary["name"], trajectory=trajectory, cost=float(summary["cost"]),
            baseline=summary.get("baseline"), ok=bool(summary["success"] and summary["verified"]),
        )
    except (KeyError, ValueError, IndexError, TypeError) as exc:
        raise ProblemFileError(f"{result_dir}: malformed result ({exc})") from None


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
