"""Bounded reading: every file is read whole, regular files only, within a byte limit.

:func:`read_bounded_text` never blocks on a FIFO and refuses a file larger than its limit;
:func:`check_nesting` refuses ``[``/``{`` nested too deeply before a parser recurses, so a
hostile file cannot hang the program, exhaust its memory or overflow the parser's recursion.
:func:`read_toml` combines them for the project's TOML files (problems, robots, sweeps).
"""

from __future__ import annotations

import os
import re
import stat
import tomllib
from pathlib import Path

from rollerblader_ocp.core.errors import InputError, ProblemFileError
from rollerblader_ocp.core.limits import FLAG, Limits

_TOKENS = re.compile(
    r'"""(?:[^"\\]|\\.|"(?!""))*"""'    # multi-line basic string (TOML)
    r"|'''.*?'''"                       # multi-line literal string (TOML)
    r'|"(?:[^"\\\n]|\\.)*"'             # basic string (TOML and JSON)
    r"|'[^'\n]*'"                       # literal string (TOML)
    r"|#[^\n]*"                         # comment (TOML)
    r"|[\[\]{}]",                       # a bracket
    re.DOTALL,
)


def read_bounded_bytes(path: str | os.PathLike, max_bytes: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path``, refused when larger than ``max_bytes``.

    Parameters
    ----------
    path : str or path
        The file.
    max_bytes : int
        Largest size accepted.
    what : str
        What the file is (``"problem file"``, ``"solution file"``), for messages.

    Returns
    -------
    bytes
        The whole file.

    Raises
    ------
    InputError
        Unreadable, not a regular file (a FIFO, a directory, a device) or too large.

    Notes
    -----
    The file is opened with ``O_NONBLOCK``, so opening a FIFO returns at once, and its
    type is taken from ``fstat`` of the open descriptor, so it cannot change in between.
    """
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise InputError(f"{path}: cannot read {what} ({exc.strerror})") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise InputError(f"{path}: {what} is not a regular file ({_kind(mode)})")
        chunks, size = [], 0
        while size <= max_bytes:
            chunk = os.read(fd, min(1 << 16, max_bytes + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise InputError(f"{path}: cannot read {what} ({exc.strerror})") from None
    finally:
        os.close(fd)
    if size > max_bytes:
        raise InputError(f"{path}: {what} is larger than {max_bytes} bytes, the limit "
                         f"(raise it with {FLAG} file_bytes=N)")
    return b"".join(chunks)


def _kind(mode: int) -> str:
    """What a non-regular file is, for messages."""
    kinds = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"),
             (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket"))
    return next((name for test, name in kinds if test(mode)), "a special file")


def read_bounded_text(path: str | os.PathLike, max_bytes: int, what: str = "file") -> str:
    """The UTF-8 text of the regular file ``path`` (see :func:`read_bounded_bytes`).

    Raises
    ------
    InputError
        As :func:`read_bounded_bytes`, or when the bytes are not UTF-8.
    """
    raw = read_bounded_bytes(path, max_bytes, what)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: {what} is not UTF-8 text (byte {exc.start})") from None


def check_nesting(text: str, max_depth: int, source: str | os.PathLike,
                  hint: str = f" (raise it with {FLAG} nesting=N)") -> None:
    """Refuse ``[`` / ``{`` nested deeper than ``max_depth``, before any parser recurses.

    Parameters
    ----------
    text : str
        TOML or JSON text.  Strings (basic, literal and triple-quoted, with escapes) and
        ``#`` comments are skipped; anything skipped that is not valid there makes the
        parser stop before it, so skipping it is safe for JSON too.
    max_depth : int
        Deepest nesting accepted.
    source : str or path
        The file, for the message.
    hint : str
        How to raise the limit, appended to the message.

    Raises
    ------
    InputError
        Naming the line where the nesting goes too deep.
    """
    depth = 0
    for match in _TOKENS.finditer(text):
        token = match.group()
        if token in "[{":
            depth += 1
            if depth > max_depth:
                line = text.count("\n", 0, match.start()) + 1
                raise InputError(f"{source}: line {line}: [ and {{ nested deeper than "
                                 f"{max_depth} levels, the limit{hint}")
        elif token in "]}":
            depth = max(0, depth - 1)


def data_depth(data: object) -> int:
    """Nesting depth of parsed tables and arrays (iterative: no recursion)."""
    deepest, stack = 0, [(data, 0)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, dict | list):
            depth += 1
            deepest = max(deepest, depth)
            stack.extend((v, depth) for v in (value.values() if isinstance(value, dict)
                                              else value))
    return deepest


def read_toml(path: Path, limits: Limits, what: str) -> tuple[str, dict]:
    """The text of a bounded, non-blocking, shallow-enough TOML file and its tables.

    Raises
    ------
    ProblemFileError
        Unreadable, irregular, oversized, too deeply nested or invalid TOML.
    """
    try:
        text = read_bounded_text(path, limits.file_bytes, what)
        check_nesting(text, limits.nesting, path)
    except ProblemFileError:
        raise
    except InputError as exc:
        raise ProblemFileError(str(exc)) from None
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProblemFileError(f"{path}: not valid TOML ({exc})") from None


__all__ = ["check_nesting", "data_depth", "read_bounded_bytes", "read_bounded_text",
           "read_toml"]
