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

A run is finished once its result is committed (``deferred(final=True)``, what the
writers of result directories and reports use): a signal that arrives later, or during
that commit, no longer interrupts it, since exit 130/143 promises that nothing was
written.  Inside :func:`incremental` (a sweep, whose points are results of their own) a
commit does not finish the run.  Blocks of :func:`trapped` nest: only the outermost one
installs and restores the handlers, so a signal that arrived in an outer block is not
forgotten by an inner one.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

from rollerblader_ocp.core.errors import Interrupted

SIGNALS = (signal.SIGINT, signal.SIGTERM)

_FRESH = {"received": None, "native": 0, "deferred": 0, "depth": 0, "incremental": 0,
          "finished": False}
_state = dict(_FRESH)


_callbacks: list = []
"""Called with the signal number when a signal arrives inside :func:`trapped`
(:func:`on_signal`)."""


def _handler(signum: int, _frame) -> None:
    _state["received"] = signum
    for callback in list(_callbacks):
        with contextlib.suppress(Exception):
            callback(signum)
    if not _state["native"] and not _state["deferred"] and not _state["finished"]:
        raise Interrupted(signum)


def on_signal(callback) -> None:
    """Call ``callback(signum)`` whenever SIGINT or SIGTERM arrives inside :func:`trapped`,
    before the run is interrupted (once per callback, however often it is registered): what
    stops the work a run started in processes of their own (a background compiler)."""
    if callback not in _callbacks:
        _callbacks.append(callback)


def trapping() -> bool:
    """Whether the signals are trapped (inside :func:`trapped` in the main thread)."""
    return _state["depth"] > 0 and threading.current_thread() is threading.main_thread()


def finished() -> bool:
    """Whether the run's result is committed (later signals no longer interrupt it)."""
    return _state["finished"]


def requested() -> bool:
    """Whether a signal arrived and the run should stop."""
    return _state["received"] is not None


def check() -> None:
    """Raise :class:`Interrupted` if a signal arrived (outside :func:`native`/`deferred`)."""
    signum = _state["received"]
    if (signum is not None and not _state["native"] and not _state["deferred"]
            and not _state["finished"]):
        raise Interrupted(signum)


@contextlib.contextmanager
def trapped(*, program: bool = False) -> Iterator[None]:
    """Install the handlers for SIGINT and SIGTERM for the duration of the block.

    Outside the main thread (where Python cannot install handlers) this does nothing.  A
    block inside another only shares it (the signal state is the outer block's).  With
    ``program`` (the command line, whose process ends right after), the signals are
    ignored after the outermost block instead of getting their previous handlers back, so
    a signal between the end of the run and the end of the process does not kill it with
    a code that says "interrupted" after a result was written.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    outermost = _state["depth"] == 0
    if outermost:
        previous = {s: signal.getsignal(s) for s in SIGNALS}
        _state.update(_FRESH)
        for s in SIGNALS:
            signal.signal(s, _handler)
    _state["depth"] += 1
    try:
        yield
    except Exception:
        # CasADi polls for signals inside its own long evaluations (a driven simulation's
        # sweep, CVODES) and turns the handler's exception into a RuntimeError: once a
        # signal has arrived, whatever error it caused is the interruption.
        signum = _state["received"]
        if signum is not None and not _state["finished"]:
            raise Interrupted(signum) from None
        raise
    finally:
        _state["depth"] -= 1
        if outermost:
            for s, h in previous.items():
                signal.signal(s, signal.SIG_IGN if program else h)
            _state.update(_FRESH)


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
def deferred(*, final: bool = False) -> Iterator[None]:
    """A critical section (a commit): a signal received inside raises right after it.

    A signal already received (one some library code caught and dropped) raises before the
    section starts, so a run that was interrupted never commits.  With ``final`` the section
    commits the run's result: once it completed (outside :func:`incremental`), the run is
    finished and neither a signal received inside nor a later one interrupts it.
    """
    check()
    _state["deferred"] += 1
    try:
        yield
        if final and not _state["incremental"] and _state["depth"]:
            _state["finished"] = True
    finally:
        _state["deferred"] -= 1
    check()


@contextlib.contextmanager
def incremental() -> Iterator[None]:
    """A run that commits results one after the other (a sweep's points): none of its
    commits finishes it, so a signal after one still stops the run."""
    _state["incremental"] += 1
    try:
        yield
    finally:
        _state["incremental"] -= 1


__all__ = ["SIGNALS", "check", "deferred", "finished", "incremental", "native", "on_signal",
           "requested", "trapped", "trapping"]
