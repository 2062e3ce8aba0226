"""The paper's robot as the toolkit runs it: built from ``robots/rollerblader.toml``.

:func:`paper_model` is the model every command uses for the ROLLERBLADER: a
:class:`~rollerblader_ocp.model.mechanics.MechanicalModel` of its description with the
paper's :class:`~rollerblader_ocp.paper.parameters.Parameters` applied, plus the paper's names
for figures and summaries (:class:`PaperModel`).  The equations are the builder's; the
hand-written :class:`~rollerblader_ocp.paper.oracle.FullModel` is kept only as the test oracle
it agrees with to round-off (tests/test_mechanics.py).
"""

from __future__ import annotations

from functools import cached_property, lru_cache

import casadi as ca

from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.paper.parameters import Parameters
from rollerblader_ocp.robot import registry
from rollerblader_ocp.robot.description import RobotDescription

PAPER_ROBOT = "rollerblader"
"""The description of the paper's robot, in ``robots/``."""


class PaperModel(MechanicalModel):
    """The ROLLERBLADER built from its description, with the paper's parameters and names.

    Parameters
    ----------
    params : Parameters
        The paper's parameters (``m, M, Ic, Ip, b, c_roll``), applied to the description.
    robot : RobotDescription
        ``robots/rollerblader.toml``.
    """

    singular_set = "sin(gamma1) = sin(gamma2) = 0"
    """Where the reduced model is singular, for messages."""

    def __init__(self, params: Parameters, robot: RobotDescription) -> None:
        super().__init__(robot.with_parameters(params.as_dict()))
        self.params = params

    def parameter_values(self) -> dict[str, float]:
        """The physical parameters, by name (for result summaries)."""
        return self.params.as_dict()

    def identity(self) -> dict:
        """Summary keys naming the robot: none for the paper's (the default robot)."""
        return {}

    @cached_property
    def skate_positions(self) -> ca.Function:
        """``(q) -> (s1, s2)``: the skate positions (the contacts ``skate1``, ``skate2``)."""
        return ca.Function("skate_positions", [self.q], self.points, ["q"], ["s1", "s2"])

    @cached_property
    def skate_velocities(self) -> ca.Function:
        """``(q, qdot) -> (s1dot, s2dot)``: eq. (3)."""
        return ca.Function("skate_velocities", [self.q, self.qdot], self.point_rates,
                           ["q", "qdot"], ["s1dot", "s2dot"])

    @cached_property
    def drawing_geometry(self) -> ca.Function:
        """``(q) -> (centre, heading, lateral, joint1, joint2, tip1, tip2, roll1, roll2)``.

        Notes
        -----
        The points and directions the paper's figures draw, from the description's frames:
        the platform centre and axes, the leg joints (the legs' anchors), the leg tips
        (the skates) and the skates' rolling directions.
        """
        body = self.frames["body"]
        joints = [body.point(self.robot.pair(lk.joint.anchor))
                  for lk in self.robot.links if lk.parent == "body"]
        outs = [body.origin, body.axes[:, 0], body.axes[:, 1], *joints, *self.points,
                *self.directions]
        names = ["centre", "heading", "lateral", "joint1", "joint2", "tip1", "tip2", "roll1",
                 "roll2"]
        return ca.Function("drawing_geometry", [self.q], outs, ["q"], names)


_DESCRIPTION: list[RobotDescription] = []


def paper_description() -> RobotDescription:
    """``robots/rollerblader.toml``, read once by the I/O layer.

    Raises
    ------
    InputError
        The description cannot be found or is invalid.
    """
    if not _DESCRIPTION:

        _DESCRIPTION.append(registry.load_robot(PAPER_ROBOT))
    return _DESCRIPTION[0]


@lru_cache(maxsize=32)
def paper_model(params: Parameters | None = None) -> PaperModel:
    """The ROLLERBLADER for ``params`` (the paper's values by default), built from its
    description; one model per parameter set (their Functions are shared)."""
    return PaperModel(params if params is not None else Parameters(), paper_description())


__all__ = ["PAPER_ROBOT", "PaperModel", "paper_description", "paper_model"]
