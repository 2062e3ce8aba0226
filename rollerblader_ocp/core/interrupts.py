"""SIGINT and SIGTERM: stop a run at once, and never in the middle of a commit.

Inside :func:`trapped`, both signals raise :class:`~rollerblader_ocp.core.errors.Interrupted`
at the next Python bytecode, so the ``finally`` and ``except BaseException`` clauses of
the result writer remove their temporary directory and leave the previous result as it
was.  A signal that arrives inside a long CasADi evaluation surfaces as CasADi's own
``RuntimeError``; any error raised after a signal arrived leaves :func:`trapped` as
:class:`~rollerblader_ocp.core.errors.Interrupted`.  Two kinds of section change that:

* :func:`native` marks a call into compiled code that calls back into Python (Ipopt
  with its iteration callback).  An exception raised inside such a callback would be
  swallowed by the solver, so there the signal is only recorded; the callback asks
  Ipopt to stop (:func:`requested`), and :func:`check` raises once the call returns.
* :func:`deferred` marks the few renames that commit a result directory: a signal
  received there raises right after it, so a commit is never half done; a signal received
  earlier and lost by some library's ``except`` raises before the commit starts.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

from rollerblader_ocp.core.errors import Interrupted

SIGNALS = (signal.SIGINT, signal.SIGTERM)

_state = {"received": None, "native": 0, "deferred": 0}


def _handler(signum: int, _frame) -> None:
    _state["received"] = signum
    if not _state["native"] and not _state["deferred"]:
        raise Interrupted(signum)


def requested() -> bool:
    """Whether a signal arrived and the run should stop."""
    return _state["received"] is not None


def check() -> None:
    """Raise :class:`Interrupted` if a signal arrived (outside :func:`native`/`deferred`)."""
    signum = _state["received"]
    if signum is not None and not _state["native"] and not _state["deferred"]:
        raise Interrupted(signum)


@contextlib.contextmanager
def trapped() -> Iterator[None]:
    """Install the handlers for SIGINT and SIGTERM for the duration of the block.

    Outside the main thread (where Python cannot install handlers) this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    _state.update(received=None, native=0, deferred=0)
    for s in SIGNALS:
        signal.signal(s, _handler)
    try:
        yield
    except Exception:
        # CasADi polls for signals inside its own long evaluations (a driven simulation's
        # sweep, CVODES) and turns the handler's exception into a RuntimeError: once a
        # signal has arrived, whatever error it caused is the interruption.
        signum = _state["received"]
        if signum is not None:
            raise Interrupted(signum) from None
        raise
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        _state.update(received=None, native=0, deferred=0)


@contextlib.contextmanager
def native() -> Iterator[None]:
    """A call into compiled code with Python callbacks: record signals, raise afterwards."""
    _state["native"] += 1
    try:
        yield
    finally:
        _state["native"] -= 1
    check()


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A critical section (a commit): a signal received inside raises right after it.

    A signal already received (one some library code caught and dropped) raises before the
    section starts, so a run that was interrupted never commits.
    """
    check()
    _state["deferred"] += 1
    try:
        yield
    finally:
        _state["deferred"] -= 1
    check()


__all__ = ["SIGNALS", "check", "deferred", "native", "requested", "trapped"]
