"""The error taxonomy of rollerblader-ocp: every error the library raises on purpose.

Three classes of failure, each with its own exit code in the CLI:

* :class:`InputError` (exit 2): the user's input is wrong.  The message is one line that
  names the file (or flag), the key and what was expected.
* :class:`ComputationError` (exit 1): a well-posed computation failed: Ipopt did not
  converge, the verification missed the target, an integration failed.
* :class:`Interrupted` (exit 128 + signal number: 130 for SIGINT, 143 for SIGTERM): the
  run was stopped by a signal; nothing was written.

Anything else that escapes the library is a bug (exit 3).

Both :class:`InputError` and :class:`ComputationError` also derive from the built-in
class a Python user would expect (``ValueError`` and ``RuntimeError``), so library code
that catches those keeps working; the CLI never catches the built-ins.  :class:`Interrupted`
derives from ``BaseException`` (as ``KeyboardInterrupt`` does), so no ``except Exception``
in the library or below it swallows a signal.
"""

from __future__ import annotations

import signal

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_BUG = 3

MAX_VALUE_CHARS = 60
"""Longest echo of a user's value in a message; longer values are elided."""


class RollerbladerError(Exception):
    """Base class of every error raised deliberately by rollerblader-ocp."""

    exit_code = EXIT_BUG


class InputError(RollerbladerError, ValueError):
    """The user's input is wrong (CLI exit code 2)."""

    exit_code = EXIT_BAD_INPUT


class ProblemFileError(InputError):
    """A problem, robot or sweep file is missing, malformed or holds a wrong value (exit 2)."""


class ComputationError(RollerbladerError, RuntimeError):
    """A well-posed computation failed (CLI exit code 1)."""

    exit_code = EXIT_FAILED


class Interrupted(BaseException):
    """The run was stopped by SIGINT or SIGTERM (CLI exit code 128 + signal number).

    Parameters
    ----------
    signum : int
        The signal received.

    Notes
    -----
    A ``BaseException``, like ``KeyboardInterrupt``: a library's ``except Exception`` (as
    matplotlib's optional imports have) must not swallow it and let the run go on to replace
    the previous result.
    """

    def __init__(self, signum: int = signal.SIGINT) -> None:
        self.signum = int(signum)
        self.exit_code = 128 + self.signum
        super().__init__(f"interrupted by {signal.Signals(self.signum).name}; nothing written")


def shown(value: object, limit: int = MAX_VALUE_CHARS) -> str:
    """``repr(value)`` cut to ``limit`` characters, so a message never echoes a huge value.

    Parameters
    ----------
    value : object
        The value to show.
    limit : int
        Largest length of the result.

    Returns
    -------
    str
        The representation, elided in the middle with ``...`` when too long.
    """
    text = repr(value)
    if len(text) <= limit:
        return text
    half = (limit - 5) // 2
    return f"{text[:half]} ... {text[-half:]} ({len(text)} characters)"


def printable(text: object, limit: int | None = None) -> str:
    """``text`` safe for a terminal: every character that is not printable (ESC of an
    escape sequence, CR, BEL, a newline, ...) becomes ``?``; cut to ``limit`` characters.

    The one sanitiser for names, summaries and notes read from files before they are
    printed (``plot``'s result name, ``robots``' summaries, a cache note in ``evaluation``).
    """
    out = "".join(c if c.isprintable() else "?" for c in str(text))
    return out if limit is None else out[:limit]


__all__ = [
    "EXIT_BAD_INPUT", "EXIT_BUG", "EXIT_FAILED", "EXIT_OK", "ComputationError", "InputError",
    "Interrupted", "ProblemFileError", "RollerbladerError", "printable", "shown",
]
