"""What every command shares: the output location and the provenance of a run."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.inputs import problem_file
from rollerblader_ocp.results import directory as results
from rollerblader_ocp.robot.description import RobotDescription, check_coordinate


def output_dir(out: Path | None, name: str, force: bool, summary: str) -> Path:
    target = Path(out) if out is not None else Path("results") / name
    return results.check_output(target, force=force, summary=summary,
                                flag="--out" if out else "result directory")


def flag_robot(name_or_file: str, limits=None, flag: str = "--robot") -> RobotDescription:
    """The robot a flag names (:func:`~rollerblader_ocp.robot.registry.load_robot`).

    Raises
    ------
    InputError
        As ``load_robot``, the message led by ``flag`` (``unknown robot 'x'`` named no flag).
    """
    from rollerblader_ocp.robot.registry import load_robot

    try:
        return load_robot(name_or_file, limits)
    except InputError as exc:
        raise InputError(f"{flag}: {exc}") from None


def check_shape(robot: RobotDescription, shape: Sequence[float], flag: str) -> None:
    """Refuse a shape the robot cannot take: one number per coordinate, each within its
    joint's physical values (:func:`~rollerblader_ocp.robot.description.check_coordinate`).

    Raises
    ------
    InputError
        Naming ``flag``, the coordinate and the offending value.
    """
    names = ", ".join(robot.coordinates) or "none"
    values = [float(v) for v in shape]
    if len(values) != len(robot.coordinates):
        raise InputError(f"{flag}: robot {robot.name!r} needs {len(robot.coordinates)} numbers "
                         f"({names}), got {len(values)}")
    if not all(np.isfinite(values)):
        raise InputError(f"{flag}: expected finite numbers ({names}), got "
                         f"{', '.join(f'{v:g}' for v in values)}")
    for link, value in zip(robot.links, values, strict=True):
        check_coordinate(link.joint.coordinate, link.joint.kind, link.joint.bounds[0], value,
                         f"{flag}:")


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
