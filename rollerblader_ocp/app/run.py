"""What every command shares: the output location and the provenance of a run."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.limits import MAX_MAGNITUDE
from rollerblader_ocp.inputs import problem_file
from rollerblader_ocp.results import directory as results


def output_dir(out: Path | None, name: str, force: bool, summary: str) -> Path:
    target = Path(out) if out is not None else Path("results") / name
    return results.check_output(target, force=force, summary=summary,
                                flag="--out" if out else "result directory")


def check_shape(shape: Sequence[float], flag: str) -> None:
    """Refuse an unphysical shape: leg extensions must be > 0 and ``|gamma| < pi``.

    Raises
    ------
    InputError
        Naming ``flag`` and the offending value.
    """
    values = [float(v) for v in shape]
    if len(values) != 4 or not all(np.isfinite(values)):
        raise InputError(f"{flag}: expected 4 finite numbers (gamma1, d1, gamma2, d2)")
    gamma1, d1, gamma2, d2 = values
    for name, d in (("d1", d1), ("d2", d2)):
        if not 0.0 < d <= MAX_MAGNITUDE:
            raise InputError(f"{flag}: {name} = {d:g}: a leg extension must be > 0 [m]")
    for name, g in (("gamma1", gamma1), ("gamma2", gamma2)):
        if not abs(g) < np.pi:
            raise InputError(f"{flag}: {name} = {g:g}: expected |gamma| < pi [rad]")


def provenance(source: problem_file.ProblemSource) -> dict:
    """The summary keys naming the problem: its hashes and the overrides, in order.

    ``problem_sha256`` covers the file and the overrides (the file's SHA-256 alone when
    there are none); ``problem_file_sha256`` is the file's.
    """
    return {
        "problem_sha256": source.sha256,
        "problem_file_sha256": source.file_sha256,
        "overrides": problem_file.recorded_overrides(source),
    }


__all__ = ["check_shape", "output_dir", "provenance"]
