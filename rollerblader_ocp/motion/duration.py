"""The length of a gait simulation, checked against the :class:`Limits` before it runs."""

from __future__ import annotations

import math
import os

from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.core.limits import (
    MIN_DURATION_S,
    MIN_STEPS_PER_PERIOD,
    Limits,
    refusal,
    source_text,
)
from rollerblader_ocp.motion.simulation import SimulationProblem


def check_simulation(problem: SimulationProblem, steps_per_second: int, limits: Limits,
                     source: str | os.PathLike) -> None:
    """Refuse a gait simulation that is too long or cannot resolve its gait.

    Parameters
    ----------
    problem : SimulationProblem
        The simulation.
    steps_per_second : int
        Integration steps per second it will run at.
    limits : Limits
        The limits.
    source : str or path
        The problem file, for the message.

    Raises
    ------
    InputError
        Too long or too short a duration (less than one step or :data:`MIN_DURATION_S`),
        too many steps, or a period shorter than
        :data:`MIN_STEPS_PER_PERIOD` steps.
    """
    src = source_text(source)
    if isinstance(steps_per_second, bool) or not isinstance(steps_per_second, int) \
            or steps_per_second < 1:
        raise InputError(f"{src}: steps per second: expected an integer >= 1, got "
                         f"{shown(steps_per_second)}")
    if problem.duration * steps_per_second < 1.0 or problem.duration < MIN_DURATION_S:
        raise InputError(f"{src}: key 'simulation.duration': {shown(problem.duration)} s is "
                         f"shorter than one integration step at {steps_per_second} steps/s "
                         f"or than {MIN_DURATION_S:g} s")
    if problem.duration > limits.horizon_s:
        raise refusal(src, "simulation.duration", problem.duration, limits.horizon_s,
                      "horizon_s", "seconds")
    steps = math.ceil(problem.duration * steps_per_second)
    if steps > limits.integration_steps:
        raise refusal(src, "simulation.duration", problem.duration, limits.integration_steps,
                      "integration_steps", f"{steps} steps at {steps_per_second} steps/s")
    for name, channel in zip(problem.gait.names, problem.gait.channels, strict=True):
        if channel.period * steps_per_second < MIN_STEPS_PER_PERIOD:
            raise InputError(
                f"{src}: key 'gait.{name}.period': {shown(channel.period)} s is shorter than "
                f"{MIN_STEPS_PER_PERIOD} integration steps at {steps_per_second} steps/s")


__all__ = ["check_simulation"]
