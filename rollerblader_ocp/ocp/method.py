"""The method of a solve: which transcription, and its settings (data, apart from the problem)."""

from __future__ import annotations

import os
from dataclasses import dataclass

from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.ocp.collocation import DirectCollocation
from rollerblader_ocp.ocp.compiled import Evaluation, default_policy
from rollerblader_ocp.ocp.transcription import MultipleShooting

MAP_THREADS_ENV = "ROLLERBLADER_MAP_THREADS"

TRANSCRIPTIONS = ("multiple_shooting", "collocation")
MAX_REFINEMENTS = 6
"""At most this many refinement rounds: each doubles N or M, so 2**6 = 64 times the grid."""


@dataclass(frozen=True)
class MethodSpec:
    """How to transcribe an :class:`~rollerblader_ocp.ocp.problem.OcpProblem`.

    Parameters
    ----------
    transcription : str
        ``"multiple_shooting"`` (uses ``steps_per_interval``) or ``"collocation"``
        (Legendre points; uses ``collocation_degree``).
    intervals : int
        Number of intervals N.
    steps_per_interval : int
        Explicit RK4 steps per interval M (multiple shooting).
    collocation_degree : int
        Collocation points per interval (collocation).
    refinements : int
        The most rounds of mesh refinement after an optimum whose re-simulation misses
        (0 to :data:`MAX_REFINEMENTS`; 0 switches refinement off;
        :mod:`rollerblader_ocp.ocp.refinement`).

    Raises
    ------
    InputError
        An unknown transcription or a setting that is not an integer >= 1.
    """

    transcription: str = "multiple_shooting"
    intervals: int = 50
    steps_per_interval: int = 2
    collocation_degree: int = 3
    refinements: int = 3

    def __post_init__(self) -> None:
        if self.transcription not in TRANSCRIPTIONS:
            raise InputError(f"transcription must be one of {', '.join(TRANSCRIPTIONS)}, "
                             f"got {shown(self.transcription)}")
        for key in ("intervals", "steps_per_interval", "collocation_degree"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InputError(f"{key} must be an integer >= 1, got {shown(value)}")
        value = self.refinements
        if (isinstance(value, bool) or not isinstance(value, int)
                or not 0 <= value <= MAX_REFINEMENTS):
            raise InputError(f"refinements must be an integer from 0 to {MAX_REFINEMENTS}, "
                             f"got {shown(value)}")

    def build(self, threads: int | None = None, evaluation=None):
        """The transcription strategy object (``MultipleShooting`` or ``DirectCollocation``).

        ``threads`` (evaluating the intervals' ``map``) defaults to :func:`map_threads`;
        ``evaluation`` (an :class:`~rollerblader_ocp.ocp.compiled.Evaluation`) to the
        policy of :func:`~rollerblader_ocp.ocp.compiled.default_policy`.
        """
        threads = map_threads() if threads is None else threads
        evaluation = Evaluation(default_policy()) if evaluation is None else evaluation
        if self.transcription == "multiple_shooting":
            return MultipleShooting(self.intervals, self.steps_per_interval, threads,
                                    evaluation)
        return DirectCollocation(self.intervals, self.collocation_degree, threads, evaluation)


def map_threads() -> int:
    """Threads for the interval ``map``: ``$ROLLERBLADER_MAP_THREADS`` (1 to 64), else 2.

    A sweep's worker processes set it to 1, one single-threaded solve per core.
    """
    text = os.environ.get(MAP_THREADS_ENV, "")
    return int(text) if text.isascii() and text.isdigit() and 1 <= int(text) <= 64 else 2


__all__ = ["MAP_THREADS_ENV", "MAX_REFINEMENTS", "TRANSCRIPTIONS", "MethodSpec", "map_threads"]
