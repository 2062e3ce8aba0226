"""The size of an optimal-control problem, checked against the :class:`Limits` before
anything is built: intervals, steps, NLP variables and the simulations a solve runs."""

from __future__ import annotations

import math
import os

from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.core.limits import (
    GAIT_GUESS_MIN_STEPS_PER_SECOND,
    GAIT_STATE_STEPS_PER_SECOND,
    MIN_DURATION_S,
    STEADY_CYCLE_STEPS_PER_SECOND,
    Limits,
    refusal,
    source_text,
)
from rollerblader_ocp.ocp.problem import OcpProblem
from rollerblader_ocp.robot.description import RobotDescription


def control_sizes(robot: RobotDescription) -> tuple[int, int]:
    """``(nx, nu)``: the state and input sizes of the control models of a problem's robot.

    Notes
    -----
    From the description, before any model is built: with ``n_q = 3 + n_joints``
    coordinates and one no-slip row per contact, the full model's state ``(q, v)`` has
    ``n_q + (n_q - n_contacts)`` entries, and the reduced model's ``(q, rdot, p)``
    (fiber of dimension 1: two contacts) ``n_q + (n_q - 3) + 1``, the same number (12 and 4
    for the paper's robot).  tests/test_limits.py checks both against the built control
    models of every robot in ``robots/``.
    """
    nq = 3 + len(robot.coordinates)
    return 2 * nq - len(robot.contacts), len(robot.inputs)


def nlp_variables(problem: OcpProblem) -> int:
    """Decision variables of the transcribed NLP of ``problem``.

    Notes
    -----
    Node states and controls, ``nx (N + 1) + nu N``, plus ``nx d N`` collocation states
    for direct collocation, with ``(nx, nu)`` from :func:`control_sizes`.
    """
    nx, nu = control_sizes(problem.robot)
    n = problem.intervals
    total = nx * (n + 1) + nu * n
    if problem.transcription == "collocation":
        total += nx * problem.collocation_degree * n
    return total


def check_ocp(problem: OcpProblem, limits: Limits, source: str | os.PathLike) -> None:
    """Refuse an OCP whose transcription or simulations would exceed ``limits``.

    Parameters
    ----------
    problem : OcpProblem
        The problem, as read (gait boundaries need not be resolved yet).
    limits : Limits
        The limits.
    source : str or path
        The problem file (or another name for the input), for the message.

    Raises
    ------
    InputError
        On the first size beyond its limit.
    """
    src = source_text(source)
    n = problem.intervals
    if problem.horizon < MIN_DURATION_S:
        raise InputError(f"{src}: key 'ocp.horizon': {shown(problem.horizon)} s is shorter than "
                         f"{MIN_DURATION_S:g} s")
    if n > limits.intervals:
        raise refusal(src, "ocp.intervals", n, limits.intervals, "intervals")
    longest = problem.horizon_bounds[1] if problem.horizon_bounds else problem.horizon
    if longest > limits.horizon_s:
        raise refusal(src, "ocp.horizon", longest, limits.horizon_s, "horizon_s",
                      "seconds")
    if problem.transcription == "collocation":
        if problem.collocation_degree > limits.collocation_degree:
            raise refusal(src, "ocp.collocation_degree", problem.collocation_degree,
                          limits.collocation_degree, "collocation_degree")
    else:
        m = problem.steps_per_interval
        if m > limits.steps_per_interval:
            raise refusal(src, "ocp.steps_per_interval", m, limits.steps_per_interval,
                          "steps_per_interval")
        if n * m > limits.shooting_steps:
            raise refusal(src, "ocp.steps_per_interval", m, limits.shooting_steps,
                          "shooting_steps", f"{n} intervals x {m} = {n * m} RK4 steps")
    variables = nlp_variables(problem)
    if variables > limits.nlp_variables:
        raise refusal(src, "ocp.intervals", n, limits.nlp_variables, "nlp_variables",
                      f"{variables} NLP variables")
    _check_simulated_parts(problem, limits, src)


def _check_simulated_parts(problem: OcpProblem, limits: Limits, src: str) -> None:
    """The gait-guess simulation and the gait boundary states of ``problem``."""
    if any(g.startswith("gait:") for g in problem.guesses):  # shape: guesses simulate nothing
        rate = max(GAIT_GUESS_MIN_STEPS_PER_SECOND, 4 * (problem.intervals + 1))
        steps = math.ceil(problem.horizon * rate)
        if steps > limits.integration_steps:
            raise refusal(src, "guess.candidates", "gait:...", limits.integration_steps,
                          "integration_steps",
                          f"the gait guess takes {steps} steps over {problem.horizon:g} s")
    steady = problem.periodic and (problem.baseline is not None
                                   or any(g.startswith("gait:") for g in problem.guesses))
    if steady:  # a steady cycle integrates whole periods of a gait, period after period
        steps = math.ceil(problem.horizon * STEADY_CYCLE_STEPS_PER_SECOND)
        if steps > limits.integration_steps:
            raise refusal(src, "ocp.horizon", problem.horizon, limits.integration_steps,
                          "integration_steps", f"a steady cycle of a gait takes {steps} "
                          f"steps per period of {problem.horizon:g} s")
    for which in ("start", "end"):
        boundary = getattr(problem, which)
        time = getattr(boundary, "time", None)
        if time is None:
            continue
        steps = math.ceil(time * GAIT_STATE_STEPS_PER_SECOND)
        if steps > limits.integration_steps:
            raise refusal(src, f"{which}.time", time, limits.integration_steps,
                          "integration_steps",
                          f"{steps} steps at {GAIT_STATE_STEPS_PER_SECOND} steps/s")


__all__ = ["check_ocp", "control_sizes", "nlp_variables"]
