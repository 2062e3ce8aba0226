"""Where named files live: problems, sweeps and robots, and what a name may be."""

from __future__ import annotations

import os
import re
from pathlib import Path

from rollerblader_ocp.core.errors import InputError, ProblemFileError, shown

PROBLEMS_ENV = "ROLLERBLADER_PROBLEMS"


MAX_NAME_CHARS = 100
"""Longest problem name (a file stem; it also names the result directory)."""


NAME_PATTERN = re.compile(r"[A-Za-z0-9_.+-]+")
"""Characters a problem name may use."""


def cut(text: str, limit: int = 80) -> str:
    """``text`` for a message; a longer one, or one with control characters (a terminal
    escape), is shown as a cut repr (see :func:`errors.shown`)."""
    return text if len(text) <= limit and text.isprintable() else shown(text, limit)


def check_problem_name(name: str, source: str, what: str = "problem") -> None:
    """Refuse a problem, robot or sweep name (``what``: a file stem, which names its
    results and is printed) that is too long or uses other characters.

    Raises
    ------
    ProblemFileError
        Longer than :data:`MAX_NAME_CHARS` or outside ``[A-Za-z0-9_.+-]``.
    """
    if len(name) > MAX_NAME_CHARS:
        raise ProblemFileError(f"{cut(source)}: {what} name is {len(name)} characters long; "
                               f"at most {MAX_NAME_CHARS} are allowed")
    if not NAME_PATTERN.fullmatch(name):
        raise ProblemFileError(f"{cut(source)}: {what} name {shown(name)} may use only "
                               "letters, digits and _ . + -")


def problems_dir() -> Path:
    """Directory of named problems.

    Raises
    ------
    InputError
        ``$ROLLERBLADER_PROBLEMS`` is set but is not a directory.

    Notes
    -----
    ``$ROLLERBLADER_PROBLEMS`` if set, else ``./problems`` if it exists, else the
    ``problems/`` directory of the source checkout the package was installed from.
    """
    env = os.environ.get(PROBLEMS_ENV)
    if env:
        path = Path(env)
        if not path.is_dir():
            raise InputError(f"{PROBLEMS_ENV}={cut(env)}: not a directory")
        return path
    local = Path.cwd() / "problems"
    if local.is_dir():
        return local
    return Path(__file__).resolve().parents[2] / "problems"


def named_problems() -> dict[str, Path]:
    """Map of problem name to path for every ``*.toml`` with a valid name in the directory."""
    return named_files(problems_dir())


def named_files(d: Path) -> dict[str, Path]:
    """Stem to path of every ``*.toml`` in ``d`` whose stem is a valid name."""
    if not d.is_dir():
        return {}
    return {p.stem: p for p in sorted(d.glob("*.toml"))
            if len(p.stem) <= MAX_NAME_CHARS and NAME_PATTERN.fullmatch(p.stem)}


def sweeps_dir() -> Path:
    """Directory of named sweeps: ``sweeps/`` inside :func:`problems_dir`."""
    return problems_dir() / "sweeps"


def libraries_dir() -> Path:
    """Directory of named motion-primitive libraries: ``libraries/`` in :func:`problems_dir`."""
    return problems_dir() / "libraries"


def plans_dir() -> Path:
    """Directory of named plans: ``plans/`` inside :func:`problems_dir`."""
    return problems_dir() / "plans"


ROBOTS_ENV = "ROLLERBLADER_ROBOTS"


def robots_dir() -> Path:
    """Directory of named robots: ``$ROLLERBLADER_ROBOTS``, else ``robots/`` beside
    :func:`problems_dir` (the source checkout's ``robots/`` when that is the package's).

    Raises
    ------
    InputError
        ``$ROLLERBLADER_ROBOTS`` is set but is not a directory.
    """
    env = os.environ.get(ROBOTS_ENV)
    if env:
        if not Path(env).is_dir():
            raise InputError(f"{ROBOTS_ENV}={cut(env)}: not a directory")
        return Path(env)
    beside = problems_dir().parent / "robots"
    if beside.is_dir():
        return beside
    return Path(__file__).resolve().parents[2] / "robots"


__all__ = ["MAX_NAME_CHARS", "NAME_PATTERN", "check_problem_name", "cut", "named_files",
           "libraries_dir", "named_problems", "plans_dir", "problems_dir", "robots_dir",
           "sweeps_dir"]
