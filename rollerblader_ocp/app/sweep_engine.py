"""Running a sweep's points: one solve per point, serially or on a Dask cluster.

The unit of work is a *chain* of points (one point without continuation). A chain runs in one
process: each point is a full :func:`rollerblader_ocp.app.solve.solve_problem`, written to its
own result directory, and returns one row of ``sweep.csv``. Chains are independent, so a Dask
cluster runs them concurrently. Dask is imported here only, and only by a sweep.
"""

from __future__ import annotations

import contextlib
import os
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from rollerblader_ocp.app.solve import solve_problem
from rollerblader_ocp.core.errors import ComputationError, InputError, Interrupted, shown
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.inputs.sweep_file import COLUMNS, SweepPoint, scheduler_address
from rollerblader_ocp.ocp.method import MAP_THREADS_ENV


@dataclass(frozen=True)
class PointTask:
    """What a worker needs to solve one point (picklable)."""

    point: SweepPoint
    base: str
    out: str
    limits: tuple[str, ...] = ()
    compile_policy: str = "auto"


def point_row(point: SweepPoint, **values) -> dict:
    """A ``sweep.csv`` row of ``point``: its axis values, the given columns, the rest empty."""
    row = {c: "" for c in COLUMNS}
    row.update(dict(point.values))
    row.update(index=point.index, label=point.label, path=f"points/{point.label}")
    row.update(values)
    return row


@contextlib.contextmanager
def _single_threaded():
    """``$ROLLERBLADER_MAP_THREADS = 1`` for one point, restored after (a serial sweep runs in
    the caller's own process)."""
    before = os.environ.get(MAP_THREADS_ENV)
    os.environ[MAP_THREADS_ENV] = "1"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(MAP_THREADS_ENV, None)
        else:
            os.environ[MAP_THREADS_ENV] = before


def summary_row(point: SweepPoint, summary: dict, seconds: float) -> dict:
    """The ``sweep.csv`` row of a point from its ``solution.json``."""
    warm = str(summary.get("guess", "")).startswith("result:")
    verified = bool(summary.get("success") and summary.get("verified"))
    horizon = summary.get("horizon_s")
    dx = _stride(summary)
    baseline = (summary.get("baseline") or {}).get("effort")
    return point_row(point, status="ok" if verified else "failed", verified=verified,
                     cost=summary.get("cost"), T=horizon, dx=dx,
                     speed=(dx / horizon if dx is not None and horizon else ""),
                     baseline=baseline if baseline is not None else "",
                     iterations=summary.get("iterations"), wall_time_s=round(seconds, 3),
                     guess=summary.get("guess", ""), warm_start=warm,
                     reason=summary.get("reason", ""))


def _stride(summary: dict) -> float | None:
    """The x displacement asked of the point (periodic stride or final x)."""
    final = summary.get("final") or {}
    for key in ("dx", "x"):
        if isinstance(final.get(key), int | float):
            return float(final[key])
    return None


def solve_point(task: PointTask, warm_from: str | None = None) -> dict:
    """Solve one point and return its ``sweep.csv`` row; never raises for a bad point.

    Parameters
    ----------
    task : PointTask
        The point, the base problem file and the point's result directory.
    warm_from : str, optional
        A solved neighbour's result directory: the point is first solved from it alone
        (``guess.candidates = ["result:DIR"]``) and, if that is not solved and verified,
        from the problem's own guesses.

    Notes
    -----
    Runs with ``$ROLLERBLADER_MAP_THREADS = 1`` (one single-threaded solve per worker
    process), restored afterwards.  An :class:`InputError` or :class:`ComputationError`
    makes the row ``failed``; any other exception makes it ``crashed`` with the exception's
    last line.
    Interrupts propagate.
    """
    start = time.perf_counter()
    limits = Limits().with_overrides(task.limits)
    tries = _tries(task.point.overrides, warm_from)
    summary = None
    try:
        with _single_threaded():
            for k, overrides in enumerate(tries):
                try:
                    report = solve_problem(
                        task.base, out=Path(task.out), progress=None, animation=False,
                        limits=limits, overrides=overrides, jobs=1,
                        compile_policy=task.compile_policy)
                except (InputError, ComputationError):
                    if k + 1 < len(tries):  # the warm start failed: the listed guesses
                        continue
                    raise
                summary = report.summary
                if report.ok:
                    break
    except Interrupted:
        raise
    except (InputError, ComputationError) as exc:
        return point_row(task.point, status="failed", verified=False,
                         warm_start=bool(warm_from),
                         wall_time_s=round(time.perf_counter() - start, 3), reason=str(exc))
    except Exception as exc:  # a bug in one point must not stop the sweep
        last = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return point_row(task.point, status="crashed", verified=False,
                         wall_time_s=round(time.perf_counter() - start, 3), reason=last)
    return summary_row(task.point, summary, time.perf_counter() - start)


def _tries(overrides: Sequence[str], warm_from: str | None) -> list[list[str]]:
    """The override lists to try in turn: from the neighbour's result alone (replacing any
    ``guess.candidates`` of the sweep's own), then the point as it is."""
    own = list(overrides)
    if not warm_from:
        return [own]
    return [warm_overrides(own, warm_from), own]


def warm_overrides(overrides: Sequence[str], warm_from: str) -> list[str]:
    """A point's overrides warm-started from the result in ``warm_from`` (its sweep's own
    ``guess.candidates`` replaced): the problem a continuation point is first solved as."""
    others = [o for o in overrides if o.split("=", 1)[0].strip() != "guess.candidates"]
    return [*others, f'guess.candidates=["result:{warm_from}"]']


def solve_chain(tasks: Sequence[PointTask]) -> list[dict]:
    """Solve the points of a continuation chain in order, each warm-started from the last
    solved and verified one before it."""
    rows, warm = [], None
    for task in tasks:
        row = solve_point(task, warm)
        rows.append(row)
        if row["status"] == "ok":
            warm = task.out
    return rows


class SerialExecutor:
    """Every chain in this process, one after the other (the reference for benchmarks)."""

    description = "serial, in this process"

    def run(self, chains: Sequence[Sequence[PointTask]], done: Callable[[list[dict]], None]
            ) -> None:
        """Call ``done(rows)`` after each chain."""
        for chain in chains:
            done(solve_chain(chain))

    def close(self) -> None:
        """Nothing to release."""


SCHEDULER_PROBE_S = 2.0
"""How long ``--scheduler`` may take to accept a connection before the sweep is refused
(Dask's own client waits 20 s, and would do so after the sweep directory was made)."""


def probe_scheduler(address: str, timeout: float = SCHEDULER_PROBE_S) -> None:
    """Refuse a ``--scheduler`` that does not accept a TCP connection within ``timeout``.

    Raises
    ------
    InputError
        A malformed address, a host that does not resolve, a refused connection or no answer
        within ``timeout`` seconds.
    """
    import socket

    scheme, host, port = scheduler_address(address)
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            # a Dask scheduler sends its handshake at once; Dask's own client waits for it
            # without a time-out, so a port that takes the connection and stays silent hung
            # the sweep (tls: the handshake follows the TLS one, which the client opens)
            if not scheme.startswith("tls") and not sock.recv(1):
                raise InputError(f"--scheduler {shown(address)}: closed the connection "
                                 "without a Dask handshake; nothing written")
    except TimeoutError:
        raise InputError(f"--scheduler {shown(address)}: no Dask scheduler answered within "
                         f"{timeout:g} s; nothing written") from None
    except OSError as exc:
        raise InputError(f"--scheduler {shown(address)}: cannot connect "
                         f"({exc.strerror or exc}); nothing written") from None


class DaskExecutor:
    """Chains on a Dask distributed cluster: a local one, or one at a scheduler address.

    Parameters
    ----------
    scheduler : str, optional
        ``tcp://host:port`` of a running scheduler; by default a ``LocalCluster`` of
        ``workers`` single-threaded worker processes is started (and stopped at the end).
    workers : int
        Worker processes of the local cluster.
    """

    def __init__(self, scheduler: str | None = None, workers: int = 2) -> None:
        try:
            import distributed
        except ImportError:
            raise InputError("the sweep needs Dask: pip install 'dask[distributed]' (or "
                             "pip install -e '.[sweep]')") from None
        import logging

        self._cluster = None
        if scheduler is None:
            self._cluster = distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True,
                dashboard_address=":0", silence_logs=logging.ERROR)
            target = self._cluster
            self.description = f"local Dask cluster, {workers} single-threaded workers"
        else:
            target = scheduler
            self.description = f"Dask scheduler at {scheduler}"
        try:
            self._client = distributed.Client(target, timeout="20s")
        except (OSError, TimeoutError) as exc:
            self.close()
            raise InputError(f"--scheduler {scheduler}: cannot connect ({exc})") from None

    def run(self, chains: Sequence[Sequence[PointTask]], done: Callable[[list[dict]], None]
            ) -> None:
        """Submit every chain; call ``done(rows)`` as each completes (a lost worker makes
        its chain's rows ``crashed``)."""
        from distributed import as_completed

        futures = {self._client.submit(solve_chain, list(chain), pure=False): chain
                   for chain in chains}
        for future in as_completed(futures):
            chain = futures[future]
            try:
                rows = future.result()
            except Exception as exc:  # the worker died or the task could not run
                last = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                rows = [point_row(t.point, status="crashed", verified=False, reason=last)
                        for t in chain]
            done(rows)

    def close(self) -> None:
        """Close the client and any local cluster."""
        for thing in (getattr(self, "_client", None), self._cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:  # noqa: BLE001 - closing must not mask the result
                    pass
