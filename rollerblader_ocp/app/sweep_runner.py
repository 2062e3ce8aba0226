"""One sweep run: read the sweep, check every point, solve them, keep ``sweep.csv`` current."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from rollerblader_ocp.app.sweep_engine import (
    COLUMNS,
    DaskExecutor,
    PointTask,
    SerialExecutor,
    point_row,
    probe_scheduler,
    summary_row,
    warm_overrides,
)
from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.files import writer
from rollerblader_ocp.inputs import problem_file
from rollerblader_ocp.inputs.sweep_file import SweepPoint, SweepSpec, scheduler_address
from rollerblader_ocp.ocp.compiled import evaluation_for
from rollerblader_ocp.results import directory as results


@dataclass(frozen=True)
class SweepReport:
    """What :func:`run_sweep` produced: the spec, every row, and where it was written."""

    spec: SweepSpec
    columns: tuple[str, ...]
    rows: list[dict]
    target: Path
    summary: dict

    @property
    def failed(self) -> int:
        """Points not solved and verified."""
        return sum(r["status"] != "ok" for r in self.rows)


def check_points(spec: SweepSpec, base: str, limits: Limits) -> dict[int, str]:
    """Load every point's problem now, so a bad axis value fails before any solve.

    Returns
    -------
    dict
        Every point's problem hash (``problem_sha256``: the base file and the point's
        overrides, the sweep's ``set`` included), by index.
    """
    hashes = {}
    for point in spec.points():
        try:
            hashes[point.index] = _point_problem(base, point.overrides, limits)
        except InputError as exc:
            where = ", ".join(f"{k} = {v!r}" for k, v in point.values)
            raise InputError(f"{_culprit(spec, point, base, limits)}sweep point "
                             f"{point.label} ({where}): {exc}") from None
    return hashes


def _point_problem(base: str, overrides: Sequence[str], limits: Limits) -> str:
    """Load the base problem with ``overrides`` (no numerics); its ``problem_sha256``."""
    source = problem_file.resolve(base, limits, overrides=overrides)
    if problem_file.problem_kind(source) != "ocp":
        raise InputError("the base must be an optimal-control problem, not a gait")
    problem_file.load_ocp_problem(source, limits)
    return source.sha256


def _culprit(spec: SweepSpec, point: SweepPoint, base: str, limits: Limits) -> str:
    """``key 'set': `` or ``key 'axis[i].values': ``: the sweep-file key of what a refused
    point's problem fails by alone (the ``set`` items, else one axis's value with them);
    ``""`` when only their combination fails."""
    def fails(items: Sequence[tuple[str, object]]) -> bool:
        try:
            _point_problem(base, SweepPoint(point.index, (), tuple(items)).overrides, limits)
        except InputError:
            return True
        return False

    if point.fixed and fails(point.fixed):
        return "key 'set': "
    index = {a.key: i for i, a in enumerate(spec.axes)}
    for key, value in point.values:
        if fails((*point.fixed, (key, value))):
            return f"key 'axis[{index[key]}].values': "
    return ""


def _resumed(point: SweepPoint, target: Path, sha256: str, base: str, limits: Limits,
             warm_from: str | None) -> tuple[dict | None, bool]:
    """The row of a point whose verified result of the same problem exists, and whether a
    verified result was found but of another problem (a changed ``set``, ``base`` or base
    file: its ``problem_sha256`` differs, so it is solved again).

    A continuation point solved from its neighbour's result records the hash of that
    problem (the point's own but for ``guess.candidates``): that one counts as the same.
    """
    summary = results.point_summary(target / results.SWEEP_POINTS / point.label)
    if not summary or not (summary.get("success") and summary.get("verified")):
        return None, False
    recorded = summary.get("problem_sha256")
    same = recorded == sha256
    if not same and warm_from is not None and isinstance(recorded, str):
        try:
            warm = problem_file.resolve(base, limits,
                                        overrides=warm_overrides(point.overrides, warm_from))
            same = recorded == warm.sha256
        except InputError:
            same = False
    if not same:
        return None, True
    return summary_row(point, summary, float(summary.get("wall_time_s") or 0.0)), False


class _Progress:
    """Points done, failed and remaining, and the time left, after each chain."""

    def __init__(self, total: int, skipped: int, parallel: int,
                 say: Callable[[str], None] | None) -> None:
        self.total, self.done, self.failed = total, skipped, 0
        self.parallel, self.say, self.start = max(1, parallel), say, time.perf_counter()
        self.solved = 0

    def update(self, rows: Sequence[dict]) -> None:
        self.done += len(rows)
        self.solved += len(rows)
        self.failed += sum(r["status"] != "ok" for r in rows)
        if self.say is None:
            return
        left = self.total - self.done
        rate = (time.perf_counter() - self.start) / max(self.solved, 1)
        eta = rate * left
        self.say(f"sweep: {self.done}/{self.total} done ({self.failed} failed), {left} "
                 f"remaining, about {eta / 60:.1f} min left")


def run_sweep(
    sweep: str, *, out: Path | None = None, scheduler: str | None = None,
    workers: int | None = None, serial: bool = False, resume: bool = False,
    force: bool = False, progress: Callable[[str], None] | None = None,
    limits: Limits | None = None, figures: Callable | None = None,
    compile_policy: str | None = None,
) -> SweepReport:
    """Solve every point of a sweep file and write ``DIR/points/``, ``sweep.csv``, ``sweep.json``.

    Parameters
    ----------
    sweep : str
        A named sweep (``problems/sweeps/<name>.toml``) or a path.
    out : Path, optional
        The sweep directory (default ``results/sweeps/<name>``).
    scheduler : str, optional
        ``tcp://host:port`` of a running Dask scheduler; else a local cluster.
    workers : int, optional
        Worker processes of the local cluster (default: the number of cores).
    serial : bool
        Solve in this process, one point after the other, without Dask.
    resume : bool
        Keep the points whose verified result (with the same overrides) exists.
    figures : callable, optional
        ``figures(directory, report) -> list of Path``, drawn at the end.
    compile_policy : str, optional
        Every point's ``--compile`` policy (default ``$ROLLERBLADER_COMPILE``, else ``auto``):
        the points of one NLP share one compiled library, built once on this machine
        (:mod:`rollerblader_ocp.ocp.compiled`).

    Raises
    ------
    InputError
        A bad sweep file, a point whose problem is invalid, an unusable ``out``, Dask missing,
        a scheduler that cannot be reached.
    """
    import os

    limits = limits or Limits()
    if scheduler is not None:
        scheduler_address(scheduler)  # a malformed address, before anything is read
    policy = evaluation_for(compile_policy).policy  # refused before any point runs
    spec, path, base = problem_file.load_sweep(sweep, limits)
    workers = (os.cpu_count() or 1) if workers is None else workers
    if not 1 <= workers <= limits.sweep_workers:
        raise InputError(f"--workers {workers}: expected 1 to {limits.sweep_workers}")
    if scheduler is not None and not serial:  # before anything is made or removed
        probe_scheduler(scheduler)
    target = Path(out) if out is not None else Path("results") / "sweeps" / spec.name
    try:
        problem_file.resolve(base, limits)
    except InputError as exc:
        raise InputError(f"{path}: key 'base': {exc}") from None
    try:
        hashes = check_points(spec, base, limits)
    except InputError as exc:  # a point's value comes from the sweep file: name it too
        raise InputError(f"{path}: {exc}") from None
    in_place = results.prepare_sweep(target, resume=resume, force=force)
    rows = {p.index: _pending(p) for p in spec.points()}
    changed = 0
    if in_place:
        for chain in spec.chains():
            for k, p in enumerate(chain):
                warm_from = (str(target / results.SWEEP_POINTS / chain[k - 1].label)
                             if k > 0 else None)
                row, stale = _resumed(p, target, hashes[p.index], base, limits, warm_from)
                changed += stale
                if row is not None:
                    rows[p.index] = row
    todo = [[PointTask(p, base, str(target / results.SWEEP_POINTS / p.label),
                       tuple(_limit_items(limits)), policy) for p in chain
             if rows[p.index]["status"] != "ok"] for chain in spec.chains()]
    todo = [c for c in todo if c]
    columns = (*(a.key for a in spec.axes), *COLUMNS)
    executor = _started(target, in_place, columns, [rows[k] for k in sorted(rows)],
                        lambda: (SerialExecutor() if serial or not todo
                                 else DaskExecutor(scheduler, workers)))
    tracker = _Progress(spec.size, spec.size - sum(len(c) for c in todo),
                        1 if serial else workers, progress)
    start = time.perf_counter()
    try:
        if progress:
            again = (f" ({changed} solved again: their problem changed since)"
                     if changed else "")
            progress(f"sweep {spec.name}: {spec.size} points, {sum(len(c) for c in todo)} to "
                     f"solve{again}, on {executor.description}")

        def done(chain_rows: list[dict]) -> None:
            for row in chain_rows:
                rows[row["index"]] = row
            results.write_sweep_table(target, columns, [rows[k] for k in sorted(rows)])
            tracker.update(chain_rows)

        with interrupts.incremental():  # a point's result does not finish the sweep
            executor.run(todo, done)
    finally:
        executor.close()
        # a worker stopped with the cluster leaves the temporary of the point it was writing
        writer.remove_dead(target / results.SWEEP_POINTS)
    ordered = [rows[k] for k in sorted(rows)]
    summary = _summary(spec, path, base, executor.description, time.perf_counter() - start,
                       ordered, target)
    summary["compile"] = policy
    results.write_sweep_summary(target, summary)
    report = SweepReport(spec, columns, ordered, target, summary)
    if figures is not None:
        summary["figures"] = [p.name for p in results.write_sweep_figures(
            target, lambda d: figures(d, report))]
        results.write_sweep_summary(target, summary)
    return report


def _started(target: Path, in_place: bool, columns: Sequence[str], rows: Sequence[dict],
             start: Callable[[], SerialExecutor | DaskExecutor]
             ) -> SerialExecutor | DaskExecutor:
    """Write the sweep's first table and start its engine (``start()``).

    A new sweep (``--force`` over an old one, or a new ``--out``) is staged in a temporary
    sibling that replaces ``target`` only once the engine is up: an engine that cannot start
    (an unreachable scheduler, Dask missing) or an interrupt before then leaves ``target``
    as it was, byte for byte, and no temporary behind.  A resumed sweep (``in_place``)
    continues in ``target`` itself.
    """
    executor = None
    staging = (contextlib.nullcontext(target) if in_place
               else writer.atomic_directory(target, marker=False))
    try:
        with staging as directory:
            results.init_sweep(directory)
            results.write_sweep_table(directory, columns, rows)
            executor = start()
    except BaseException:
        if executor is not None:
            executor.close()
        raise
    return executor


def _pending(point: SweepPoint) -> dict:
    return point_row(point, status="pending", verified=False)


def _limit_items(limits: Limits) -> list[str]:
    from dataclasses import fields

    default = Limits()
    return [f"{f.name}={getattr(limits, f.name)}" for f in fields(limits)
            if getattr(limits, f.name) != getattr(default, f.name)]


def _summary(spec: SweepSpec, path: Path, base: str, engine: str, seconds: float,
             rows: list[dict], target: Path) -> dict:
    return {
        "name": spec.name, "description": spec.description, "sweep_file": str(path),
        "base": base, "axes": [{"key": a.key, "values": list(a.values), "scale": a.scale}
                               for a in spec.axes],
        "samples": spec.samples, "seed": spec.seed, "continuation": spec.continuation,
        "mark": dict(spec.mark), "pareto": list(spec.pareto) if spec.pareto else None,
        "engine": engine, "wall_time_s": seconds, "points": len(rows),
        "solved": sum(r["status"] == "ok" for r in rows),
        "failed": [{"label": r["label"], "status": r["status"], "reason": r["reason"]}
                   for r in rows if r["status"] != "ok"],
        "table": results.SWEEP_TABLE, "versions": results.software_versions(),
        "directory": str(target),
    }
