"""The ``plot`` command: every figure of a result directory drawn again from its files."""

from __future__ import annotations

from pathlib import Path

from rollerblader_ocp.app import console
from rollerblader_ocp.app.sweep import plot_sweep
from rollerblader_ocp.core import interrupts
from rollerblader_ocp.results import directory as results


def plot_result(result_dir: Path, animation: bool = True) -> tuple[str, list[Path]]:
    """Redraw the figures of a saved solve (or sweep) in place; returns its name and files.

    Raises
    ------
    InputError
        If the directory is not a complete, consistent result of this tool.
    """
    from rollerblader_ocp.figures.solution import write_solution_figures

    if results.is_sweep_directory(Path(result_dir)):
        return plot_sweep(Path(result_dir))
    with interrupts.trapped():
        record = results.read_solution(result_dir)
        with console.captured():
            paths = write_solution_figures(record, Path(result_dir), animation=animation)
        return record.name, paths


__all__ = ["plot_result"]
