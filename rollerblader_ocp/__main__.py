"""The program ``rollerblader-ocp`` (the console script, and ``python -m rollerblader_ocp``).

The command-line interface (:mod:`rollerblader_ocp.cli`) and the libraries it loads take
tens of milliseconds to import.  A SIGINT in that time used to meet Python's own handler
and end the program with a ``KeyboardInterrupt`` traceback, and a SIGTERM killed it
without a word.  :func:`main` first installs a handler for both, then loads the CLI: until
the CLI traps the signals for its run (:func:`rollerblader_ocp.core.interrupts.trapped`),
nothing has been written, so a signal ends the program at once with one line and exit
130 / 143, as an interrupt of the run itself does.  This module imports only modules the
interpreter has already loaded (``os``, ``sys``) and ``signal``; nothing else may be
imported at its top.

Notes
-----
An interrupt before the interpreter reaches :func:`main` (while it starts up and runs its
``site`` module, before any code of the package) is out of the program's reach: SIGINT
there is Python's ``KeyboardInterrupt`` (a traceback), SIGTERM kills the process
(docs/limits.md gives the window's length).
"""

from __future__ import annotations

import os
import signal
import sys

INTERRUPTED = "rollerblader-ocp: interrupted; nothing written"


def _end_at_once(signum: int, _frame) -> None:
    """A signal before the run began: say so in one line and end with 128 + ``signum``.

    Python runs this between two bytecodes of the main thread, so ending here is safe; the
    process ends without the interpreter's finalization (a library's import may be half
    done, and nothing needs finalizing yet).
    """
    for other in (signal.SIGINT, signal.SIGTERM):  # a second signal must not cut this short
        signal.signal(other, signal.SIG_IGN)
    try:
        print(INTERRUPTED, file=sys.stderr, flush=True)
    except (OSError, ValueError):  # a closed pipe: nothing more can be said
        pass
    os._exit(128 + signum)


def main() -> int:
    """Trap SIGINT and SIGTERM, then load and run the CLI; return its exit code."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _end_at_once)
    from rollerblader_ocp import cli  # the CLI's modules load with the signals trapped

    return cli.main()


if __name__ == "__main__":
    sys.exit(main())
