"""Keep the solver's own chatter off the user's terminal.

CasADi, CVODES and Ipopt print warnings through Python's ``sys.stdout`` and
``sys.stderr`` (``CasADi - <date> WARNING(...)``), and numpy warns about overflow during
Ipopt's line searches.  On a terminal that breaks two promises of the CLI: ``--json``
prints exactly one object on stdout, and an error is exactly one line on stderr.
:func:`captured` collects all of it instead; the application layer stores the distinct
messages in the run's summary.
"""

from __future__ import annotations

import contextlib
import io
import re
import warnings
from collections.abc import Iterator

MAX_MESSAGES = 20
"""Most distinct messages kept."""

_STAMP = re.compile(r"^CasADi - \d{4}-\d\d-\d\d \d\d:\d\d:\d\d ")


class Messages(list):
    """The distinct messages captured by :func:`captured` (time stamps removed), in order."""

    def add(self, text: str) -> None:
        """Add each non-empty line of ``text`` once, up to :data:`MAX_MESSAGES`."""
        for line in text.splitlines():
            line = _STAMP.sub("CasADi: ", line.strip())
            if line and line not in self and len(self) < MAX_MESSAGES:
                self.append(line)


@contextlib.contextmanager
def captured() -> Iterator[Messages]:
    """Collect what is printed on stdout and stderr, and Python warnings, inside the block.

    Code that must still reach the terminal (progress lines) should write to a stream
    bound before the block is entered.
    """
    messages = Messages()
    buffer = io.StringIO()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer):
                yield messages
        finally:
            messages.add(buffer.getvalue())
            for w in caught:
                messages.add(f"{w.category.__name__}: {w.message}")


__all__ = ["MAX_MESSAGES", "Messages", "captured"]
