"""Robot descriptions by name (``robots/*.toml``) or by path, read and validated."""

from __future__ import annotations

import os
from pathlib import Path

from rollerblader_ocp.core.errors import ProblemFileError, shown
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.files.locations import check_problem_name, cut, named_files, robots_dir
from rollerblader_ocp.files.reader import data_depth, read_toml
from rollerblader_ocp.robot.description import RobotDescription
from rollerblader_ocp.robot.schema import DEFAULT_ROBOT, robot_description


def named_robots() -> dict[str, Path]:
    """Map of robot name to path for every ``*.toml`` with a valid name in :func:`robots_dir`."""
    return named_files(robots_dir())


def robot_path(name_or_file: str, relative_to: Path | None = None) -> Path:
    """The file of a robot given by name or by path (a path relative to ``relative_to``).

    Raises
    ------
    ProblemFileError
        An unknown name or a missing file.
    """
    if not isinstance(name_or_file, str) or not name_or_file or len(name_or_file) > 4096 \
            or "\0" in name_or_file:
        raise ProblemFileError(f"{shown(name_or_file)}: not a robot name or file")
    if name_or_file.endswith(".toml") or os.sep in name_or_file:
        path = Path(name_or_file)
        if relative_to is not None and not path.is_absolute():
            path = relative_to / path
        if not path.exists():
            raise ProblemFileError(f"{cut(name_or_file)}: no such robot file")
        return path
    known = named_robots()
    if name_or_file not in known:
        raise ProblemFileError(f"unknown robot {cut(name_or_file)!r} (known: "
                               f"{', '.join(known) or 'none'})")
    return known[name_or_file]


def robot_reference(robot: RobotDescription) -> str:
    """How a generated problem file names ``robot``: by name when it is the named robot's own
    file, else by its file's absolute path (a robot is recognised by its description: a
    file ``rollerblader.toml`` elsewhere is not the named ``rollerblader``)."""
    named = named_robots().get(robot.name)
    if not robot.source or (named is not None
                            and Path(named).resolve() == Path(robot.source).resolve()):
        return robot.name
    return str(Path(robot.source).resolve())


def load_robot(name_or_file: str = DEFAULT_ROBOT, limits: Limits | None = None,
               relative_to: Path | None = None) -> RobotDescription:
    """Read and validate a robot description given by name or by path.

    Returns
    -------
    RobotDescription

    Raises
    ------
    ProblemFileError
        Unknown name, unreadable, oversized or invalid TOML, or a bad description (naming
        the file and the key).
    """
    limits = limits or Limits()
    path = robot_path(name_or_file, relative_to)
    check_problem_name(path.stem, str(path), "robot")
    _, data = read_toml(path, limits, "robot file")
    if data_depth(data) > limits.nesting + 1:
        raise ProblemFileError(f"{path}: tables nested deeper than {limits.nesting} levels")
    return robot_description(path.stem, path, data)


_DEFAULT: list[RobotDescription] = []


def default_robot() -> RobotDescription:
    """The default robot's description (:data:`DEFAULT_ROBOT`, ``robots/rollerblader.toml``),
    read once: what a problem, a simulation or a result names when it names no robot.

    Raises
    ------
    ProblemFileError
        The description cannot be found or is invalid.
    """
    if not _DEFAULT:
        _DEFAULT.append(load_robot(DEFAULT_ROBOT))
    return _DEFAULT[0]


__all__ = ["DEFAULT_ROBOT", "default_robot", "load_robot", "named_robots", "robot_path",
           "robot_reference"]
