"""Work done in the background for the next run: a forked process of its own session.

A compiler slower than the solve (gcc or clang on the rollerblader's NLP: tens of seconds)
would make the run that compiles slower than one that does not. So ``auto`` forks a builder
that compiles the library while this process solves in CasADi's virtual machine
(:mod:`rollerblader_ocp.ocp.compiled`). The builder

* runs in a session and process group of its own, at the lowest priority (``nice 19``), its
  standard streams on ``/dev/null``: the terminal's Ctrl-C does not reach it, it takes only
  the cores the solve leaves idle, and it holds no pipe of the caller open;
* goes on after this process ends normally, and installs its library by an atomic rename
  (:func:`rollerblader_ocp.files.cache.install`), so the next run loads it;
* is stopped when this process receives SIGINT or SIGTERM inside
  :func:`rollerblader_ocp.core.interrupts.trapped`: SIGTERM to its group, on which it kills
  its compiler's process group (the compiler, cc1, as, ld) and removes its scratch directory;
  SIGKILL after :data:`STOP_GRACE_S` if it has not ended (it had not started a compiler: it
  answers within a CasADi call at most), and the ``cleanup`` given to :func:`start` removes
  what it left. Nothing is half installed.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Callable

from rollerblader_ocp.core import interrupts

STOP_GRACE_S = 10.0
"""How long a stopped builder may take to clean up before it is killed."""

_running: dict[int, Callable[[int], None]] = {}
"""The builders started by this process that may still run, with their cleanups."""

_IN_BUILDER = {"value": False}
"""Whether this process is a builder (it starts no builder of its own)."""


def in_builder() -> bool:
    """Whether this process is a background builder."""
    return _IN_BUILDER["value"]


def possible() -> bool:
    """Whether a builder can be started and stopped by a signal: ``fork`` exists, this is
    the main thread inside :func:`~rollerblader_ocp.core.interrupts.trapped`, and this
    process is not a builder itself."""
    return (hasattr(os, "fork") and not in_builder() and interrupts.trapping()
            and threading.current_thread() is threading.main_thread())


def start(build: Callable[[], object], cleanup: Callable[[int], None]) -> int | None:
    """Fork a builder that runs ``build()`` and exits; its pid, or None if it cannot start.

    ``cleanup(pid)`` removes what the builder ``pid`` may leave behind when it had to be
    killed (its scratch directory).
    """
    if not possible():
        return None
    reap()
    try:
        pid = os.fork()
    except OSError:
        return None
    if pid == 0:  # pragma: no cover - the child never returns (coverage cannot see it)
        _child(build)
    _running[pid] = cleanup
    interrupts.on_signal(stop_all)
    return pid


def _terminated(signum: int, _frame) -> None:
    raise SystemExit(128 + signum)


def _child(build: Callable[[], object]) -> None:
    """The builder: its own session, lowest priority, quiet; ``build()``, then exit."""
    code = 1
    try:
        signal.signal(signal.SIGTERM, _terminated)
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the terminal's: the parent's to pass on
        os.setsid()
        _IN_BUILDER["value"] = True
        _running.clear()
        with contextlib.suppress(OSError):
            os.nice(19)
        null = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):
            os.dup2(null, fd)
        build()
        code = 0
    except BaseException:  # noqa: BLE001 - whatever happens, the child only exits
        code = 1
    finally:
        os._exit(code)


def reap() -> list[int]:
    """Collect the builders that have ended; their pids."""
    ended = []
    for pid in list(_running):
        try:
            done, _ = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            done = pid
        if done:
            ended.append(pid)
            _running.pop(pid, None)
    return ended


def running() -> list[int]:
    """The builders of this process still running."""
    reap()
    return list(_running)


def wait(timeout: float) -> bool:
    """Wait up to ``timeout`` seconds for every builder to end; whether they all did."""
    deadline = time.monotonic() + timeout
    while running():
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.05)
    return True


def stop_all(_signum: int = signal.SIGTERM) -> None:
    """Stop every builder of this process: SIGTERM to its group, SIGKILL after
    :data:`STOP_GRACE_S`, then its ``cleanup``."""
    pids = list(_running)
    for pid in pids:
        _signal(pid, signal.SIGTERM)
    deadline = time.monotonic() + STOP_GRACE_S
    for pid in pids:
        cleanup = _running.get(pid)
        while pid in _running and time.monotonic() < deadline:
            reap()
            time.sleep(0.02)
        if pid in _running:
            _signal(pid, signal.SIGKILL)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)
            _running.pop(pid, None)
        if cleanup is not None:
            with contextlib.suppress(OSError):
                cleanup(pid)


def _signal(pid: int, signum: int) -> None:
    """``signum`` to the builder's group, and to the builder itself (before its setsid)."""
    for send in (os.killpg, os.kill):
        with contextlib.suppress(OSError):
            send(pid, signum)


__all__ = ["STOP_GRACE_S", "in_builder", "possible", "reap", "running", "start", "stop_all",
           "wait"]
