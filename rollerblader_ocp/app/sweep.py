"""The ``sweep`` command: a parameter sweep, each point a ``solve`` (:mod:`.sweep_runner`)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from rollerblader_ocp.app import console
from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.results import directory as results


def run_sweep(sweep: str, *, out: Path | None = None, scheduler: str | None = None,
              workers: int | None = None, serial: bool = False, resume: bool = False,
              force: bool = False, progress: Callable[[str], None] | None = None,
              limits: Limits | None = None, compile_policy: str | None = None):
    """Solve every point of a sweep and draw its figures (see :func:`.sweep.runner.run_sweep`).

    Returns
    -------
    SweepReport
    """
    from rollerblader_ocp.app.sweep_runner import run_sweep as run
    from rollerblader_ocp.figures.sweep import write_sweep_figures

    def figures(directory: Path, report) -> list[Path]:
        with console.captured():
            return write_sweep_figures(directory, report.summary, report.rows)

    with interrupts.trapped():
        return run(sweep, out=out, scheduler=scheduler, workers=workers, serial=serial,
                   resume=resume, force=force, progress=progress, limits=limits,
                   figures=figures, compile_policy=compile_policy)


def plot_sweep(sweep_dir: Path) -> tuple[str, list[Path]]:
    """Redraw the figures of a sweep directory from ``sweep.json`` and ``sweep.csv``."""
    from rollerblader_ocp.figures.sweep import write_sweep_figures

    with interrupts.trapped():
        summary = results.read_sweep_summary(sweep_dir)
        _, rows = results.read_sweep_table(sweep_dir)
        with console.captured():
            paths = results.write_sweep_figures(
                Path(sweep_dir), lambda d: write_sweep_figures(d, summary, rows))
        return str(summary.get("name", "sweep")), paths


__all__ = ["plot_sweep", "run_sweep"]
