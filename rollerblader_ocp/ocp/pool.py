"""Candidate guesses solved concurrently, each in a forked process of its own.

A solve tries every listed initial guess on the same NLP. The attempts are independent, so
on a machine with free cores they can run side by side: :func:`run_attempts` forks one
process per guess (at most ``jobs`` at a time), each inheriting the NLP already built by the
parent, and collects the attempts in the order the guesses are listed. One attempt computes
the same numbers in a child as in the parent, so the winner is the same as with
``jobs = 1``.

A signal (Ctrl-C, SIGTERM) reaches the children too: each asks Ipopt to stop, and the parent
terminates them and raises :class:`~rollerblader_ocp.core.errors.Interrupted`.
"""

from __future__ import annotations

import contextlib
import io
import multiprocessing
import os
import sys
from collections.abc import Callable, Sequence
from multiprocessing.connection import wait

from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import ComputationError, InputError, Interrupted, shown

MAX_JOBS = 64
"""The most candidate processes one solve may run at once."""

_ERRORS = {"InputError": InputError, "ComputationError": ComputationError}


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity), at least 1."""
    with contextlib.suppress(AttributeError, OSError):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def free_cores() -> int:
    """Cores not busy with other work: the available cores less the 1-minute load of others.

    The load average counts this process as well, so one unit of it is taken as ours.
    """
    try:
        others = max(0.0, os.getloadavg()[0] - 1.0)
    except OSError:
        others = 0.0
    return max(1, available_cores() - int(others))


def resolve_jobs(jobs: int | None, candidates: int, threads: int = 1) -> int:
    """The number of candidate processes: ``jobs`` if given, else the free cores divided by
    the ``threads`` each solve's interval map uses (at least 1).

    Never more than there are candidates; 1 means the guesses are solved one after another
    in this process.

    Notes
    -----
    A solve already spreads its interval evaluations over ``threads`` cores, and the
    guesses of one problem take unequal times (``forward_gait``: 16 and 142 iterations).
    Two candidates on two single-threaded processes then take as long as the slower one
    alone, longer than both in turn with two threads each (50.6 s against 33.5 s measured,
    benchmarks/README.md), so by default only cores beyond those the map uses run more
    candidates.
    """
    if jobs is None:
        jobs = min(MAX_JOBS, max(1, free_cores() // max(1, threads)))
    return max(1, min(check_jobs(jobs), candidates))


def check_jobs(jobs: int) -> int:
    """``jobs`` if it is an integer from 1 to :data:`MAX_JOBS`, else InputError."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or not 1 <= jobs <= MAX_JOBS:
        raise InputError(f"jobs must be an integer from 1 to {MAX_JOBS}, got {shown(jobs)}")
    return jobs


def run_attempts(names: Sequence[str], attempt: Callable[[int], object], jobs: int) -> list:
    """``[attempt(i) for i in range(len(names))]``, with up to ``jobs`` running at once.

    Parameters
    ----------
    names : sequence of str
        The candidates' names (for messages).
    attempt : callable
        ``attempt(i)`` solves candidate ``i`` and returns a picklable result.
    jobs : int
        1: one after another in this process; more: forked child processes.

    Raises
    ------
    Interrupted
        A signal arrived; every child has been stopped.
    InputError, ComputationError
        What a candidate raised, or a child that died without an answer.
    """
    if jobs <= 1 or len(names) <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        out = []
        for i in range(len(names)):
            out.append(attempt(i))
            interrupts.check()
        return out
    return _forked(names, attempt, jobs)


def _forked(names: Sequence[str], attempt: Callable[[int], object], jobs: int) -> list:
    context = multiprocessing.get_context("fork")
    results: dict[int, object] = {}
    running: dict[object, tuple[int, object]] = {}
    queue = list(range(len(names)))
    try:
        while queue or running:
            while queue and len(running) < jobs:
                i = queue.pop(0)
                receive, send = context.Pipe(duplex=False)
                child = context.Process(target=_child, args=(attempt, i, send), daemon=True)
                child.start()
                send.close()
                running[receive] = (i, child)
            for receive in wait(list(running)):
                i, child = running.pop(receive)
                results[i] = _answer(names[i], receive, child)
    finally:
        for receive, (_i, child) in running.items():
            _stop(child)
            receive.close()
    return [results[i] for i in range(len(names))]


def _child(attempt: Callable[[int], object], i: int, send) -> None:
    """Run one candidate; send ``("ok", result, printed)`` or ``("error", kind, text, printed)``."""
    buffer = io.StringIO()
    try:
        with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer):
            result = attempt(i)
            interrupts.check()
        send.send(("ok", result, buffer.getvalue()))
    except Interrupted as exc:
        send.send(("error", "Interrupted", str(exc.signum), buffer.getvalue()))
    except BaseException as exc:  # noqa: BLE001 - every failure goes back to the parent
        send.send(("error", type(exc).__name__, str(exc), buffer.getvalue()))
    finally:
        send.close()


def _answer(name: str, receive, child) -> object:
    try:
        message = receive.recv()
    except EOFError:
        child.join()
        raise ComputationError(f"guess {name!r}: its solver process died "
                               f"(exit code {child.exitcode})") from None
    finally:
        receive.close()
    child.join()
    if message[-1]:  # what the child printed goes where the parent's output goes
        sys.stdout.write(message[-1])
    if message[0] == "ok":
        return message[1]
    kind, text = message[1], message[2]
    if kind == "Interrupted":
        raise Interrupted(int(text))
    if kind in _ERRORS:
        raise _ERRORS[kind](text)
    raise RuntimeError(f"guess {name!r}: {kind}: {text}")


def _stop(child) -> None:
    if child.is_alive():
        child.terminate()
        child.join(5.0)
    if child.is_alive():
        child.kill()
        child.join()


__all__ = ["MAX_JOBS", "available_cores", "check_jobs", "free_cores", "resolve_jobs",
           "run_attempts"]
