"""The ``list`` and ``robots`` commands: the named problems and the robot descriptions."""

from __future__ import annotations

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.files import locations
from rollerblader_ocp.inputs import problem_file
from rollerblader_ocp.robot import registry
from rollerblader_ocp.robot.description import naming_robot


def list_problems() -> list[tuple[str, str]]:
    """``(name, description)`` of every named problem (see :func:`locations.problems_dir`)."""
    named = locations.named_problems()
    return [(name, problem_file.describe(path)) for name, path in named.items()]


def list_robots(limits: Limits | None = None) -> list:
    """:class:`~rollerblader_ocp.model.capabilities.Capabilities` of every named robot.

    A description that cannot be read or built is listed by its error instead (a
    ``(name, message)`` pair), so that one bad file does not hide the others.
    """
    from rollerblader_ocp.model.capabilities import capabilities

    out = []
    for name in registry.named_robots():
        try:
            out.append(capabilities(registry.load_robot(name, limits)))
        except InputError as exc:
            out.append((name, str(exc)))
    return out


def robot_capabilities(name_or_file: str, limits: Limits | None = None):
    """:class:`~rollerblader_ocp.model.capabilities.Capabilities` of one robot (name or file).

    Raises
    ------
    InputError
        An unknown name, a bad file, or a description whose full model cannot be built.
    """
    from rollerblader_ocp.model.capabilities import capabilities

    robot = registry.load_robot(name_or_file, limits)
    with naming_robot(robot):  # the model's refusal: name the file it comes from
        return capabilities(robot)


__all__ = ["list_problems", "list_robots", "robot_capabilities"]
