"""Turn gait boundaries into fixed states: the numerics that reading a problem file defers."""

from __future__ import annotations

from dataclasses import replace

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.limits import GAIT_STATE_STEPS_PER_SECOND
from rollerblader_ocp.motion.simulation import gait_state
from rollerblader_ocp.ocp.problem import GaitBoundary, OcpProblem, RobotState


def boundary_state(boundary: RobotState | GaitBoundary) -> RobotState:
    """The fixed state of ``boundary``: itself, or its gait integrated to its time.

    Parameters
    ----------
    boundary : RobotState or GaitBoundary
        A boundary of an :class:`OcpProblem`.

    Returns
    -------
    RobotState
        ``(q, qdot)`` of the gait at ``boundary.time`` (velocities included), with the
        boundary's ``origin``.
    """
    if isinstance(boundary, RobotState):
        return boundary
    q, qdot = gait_state(boundary.gait, boundary.time,
                         steps_per_second=GAIT_STATE_STEPS_PER_SECOND)
    return RobotState(tuple(q), tuple(qdot), boundary.origin)


def resolve_boundaries(problem: OcpProblem) -> OcpProblem:
    """``problem`` with every :class:`GaitBoundary` replaced by its fixed :class:`RobotState`.

    Parameters
    ----------
    problem : OcpProblem
        A problem as read from a file (boundaries possibly taken from gaits).

    Returns
    -------
    OcpProblem
        The same problem with fixed boundary states (``problem`` itself when both already
        are).

    Raises
    ------
    InputError
        When a resolved state violates the problem's shape bounds; the message names the
        boundary and where it came from.
    """
    if problem.resolved:
        return problem
    states = {}
    for which in ("start", "end"):
        state = boundary_state(getattr(problem, which))
        bad = problem.bounds.violation_message(state, which)
        if bad:
            raise InputError(f"{bad} (the {which} state is {state.origin})")
        states[which] = state
    return replace(problem, **states)


__all__ = ["boundary_state", "resolve_boundaries"]
