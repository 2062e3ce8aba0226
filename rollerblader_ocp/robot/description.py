"""Robot descriptions: a planar rigid body carrying links and rolling contacts, as data.

A :class:`RobotDescription` is what a file in ``robots/`` declares (docs/robots.md): the
body's mass and inertia, a tree of links (each on the body or on another link, through a
revolute or a prismatic joint, actuated or passive), and contacts (skates, wheel pairs)
that forbid velocity across their rolling direction.  It holds numbers and names only;
:class:`rollerblader_ocp.model.mechanics.MechanicalModel` derives the equations from it.

Every length, mass and inertia may be a number or the name of one of the description's
``parameters`` (optionally with a leading ``-``), so that a problem file can change a
parameter (``[parameters] b = 0.08``) without copying the robot.
"""

from __future__ import annotations

import contextlib
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field, replace

from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.core.layout import XI, Q
from rollerblader_ocp.core.limits import MAX_MAGNITUDE

Value = float | str
"""A number, or a parameter name with an optional leading ``-``."""

IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,31}")
"""Names of robots, parameters, links, coordinates, inputs and contacts."""

POSE_NAMES = tuple(Q.names[i] for i in Q.index("pose"))
"""The pose ``x, y, theta``: keys of a problem's ``[start]``, ``[end]``, ``[bounds]`` and
``[initial]``, and columns of ``trajectory.csv``."""

DISPLACEMENT_NAMES = tuple(f"d{n}" for n in POSE_NAMES)
"""``[end]``'s displacement ``dx, dy, dtheta`` in the start's body frame."""

BOUNDARY_KEYS = ("kind", "gait", "time")
"""The other keys of ``[start]`` and ``[end]``: ``kind = "rest" | "gait" | "periodic"``, and a
gait boundary's gait and time."""

BODY_VELOCITY_NAMES = XI.names
"""The body velocity ``xi_x, xi_y, xi_theta``: keys of ``[initial]`` and ``[velocities]``
``slaved``, columns of a simulation's ``trajectory.csv``."""

TIME_NAME, MOMENTUM_NAME = "t", "p"
"""The time column of ``trajectory.csv``; the momentum (column, and ``[initial] p``)."""

KEEP_OUT_GROUPS = ("body", "contacts", "all")
"""What ``[[keep_out]] body`` may name besides a contact."""

RATE_SUFFIX = "dot"
"""A coordinate's rate is ``<coordinate>dot``: a column of ``trajectory.csv`` and a key of
``[initial]`` (:func:`rate_name`)."""

RESERVED = (*POSE_NAMES, *DISPLACEMENT_NAMES, *BOUNDARY_KEYS, TIME_NAME, MOMENTUM_NAME,
            *KEEP_OUT_GROUPS, *BODY_VELOCITY_NAMES)
"""Names a link, coordinate, input or contact may not take: every key the problem and
simulation files read besides the robot's own names, and every column ``trajectory.csv``
writes besides them. The readers (``inputs``) and writers (``results``) use these
constants, so the set cannot fall behind them."""


def rate_name(name: str) -> str:
    """The rate of coordinate ``name``: ``<name>dot``."""
    return f"{name}{RATE_SUFFIX}"


def name_clash(name: str, coordinates: tuple[str, ...]) -> str:
    """Why a link, coordinate, input or contact may not be called ``name`` on a robot with
    these joint ``coordinates``, or "": a reserved name, or the rate ``<q>dot`` of the pose
    or of a coordinate (a duplicate column of ``trajectory.csv``, an ambiguous
    ``[initial]`` key)."""
    if name in RESERVED:
        return (f"{name!r} is reserved (a problem-file key or a trajectory.csv column: "
                f"{', '.join(RESERVED)})")
    for q in (*POSE_NAMES, *coordinates):
        if name == rate_name(q):
            return (f"{name!r} is the rate of {q!r} (its trajectory.csv column and "
                    f"[initial] key)")
    return ""

JOINTS = ("revolute", "prismatic")
CONTACTS = ("skate", "wheel")
MAX_LINKS = 16
MAX_CONTACTS = 16
"""Largest numbers of links and contacts: the symbolic derivation grows quickly with both."""

C_ROLL = "c_roll"
"""The reserved parameter of viscous rolling resistance at every contact [N s/m]."""


def check_name(name: object, what: str) -> str:
    """``name`` if it is an identifier of at most 32 characters, else :class:`InputError`."""
    if not isinstance(name, str) or not IDENTIFIER.fullmatch(name):
        raise InputError(f"{what} must be an identifier (a letter or _, then letters, digits "
                         f"or _, at most 32 characters), got {shown(name)}")
    return name


def _number(value: object, what: str, *, lo: float = -MAX_MAGNITUDE) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{what} must be a number, got {shown(value)}")
    try:
        out = float(value)
    except OverflowError:
        out = math.inf
    if not (math.isfinite(out) and lo <= out <= MAX_MAGNITUDE):
        raise InputError(f"{what} must be a finite number in [{lo:g}, {MAX_MAGNITUDE:g}], "
                         f"got {shown(value)}")
    return out


@dataclass(frozen=True)
class Inertial:
    """Mass properties of a rigid element.

    Parameters
    ----------
    mass : Value
        Mass [kg], >= 0.
    inertia : Value
        Rotational inertia about the centre of mass [kg m^2], >= 0.
    com : tuple of Value
        Centre of mass in the element's frame [m].
    """

    mass: Value = 0.0
    inertia: Value = 0.0
    com: tuple[Value, Value] = (0.0, 0.0)


@dataclass(frozen=True)
class Joint:
    """The joint of a link to its parent.

    Parameters
    ----------
    kind : str
        ``"revolute"`` (the coordinate is an angle [rad]) or ``"prismatic"`` (a length [m]).
    coordinate : str
        Name of the joint coordinate (a shape variable, e.g. ``"gamma1"``).
    anchor : tuple of Value
        Joint position in the parent frame [m].
    direction : tuple of float
        Revolute: the link's x axis in the parent frame at coordinate 0 (its zero
        direction).  Prismatic: the sliding axis in the parent frame; the link frame is
        the parent's, translated by ``anchor + coordinate * direction``.  A unit vector.
    input : str or None
        Name of the actuator's input (a torque [N m] or a force [N]), None if passive.
    bounds : tuple of float
        Default bounds on the coordinate (problems and the reduced model's region).
    sense : int
        ``1`` (default): a positive revolute coordinate turns the link counter-clockwise
        (about +z), a positive prismatic one slides it along ``direction``; ``-1``: the
        opposite sense (rotation about -z, or sliding along ``-direction``).  The input is
        the generalised force of the coordinate, so its sense follows.
    """

    kind: str
    coordinate: str
    anchor: tuple[Value, Value] = (0.0, 0.0)
    direction: tuple[float, float] = (1.0, 0.0)
    input: str | None = None
    bounds: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    sense: int = 1


@dataclass(frozen=True)
class Link:
    """A rigid link: its parent (``"body"`` or a link), its joint and its mass properties."""

    name: str
    parent: str
    joint: Joint
    inertial: Inertial = field(default_factory=Inertial)


@dataclass(frozen=True)
class Contact:
    """A rolling contact on the body or a link: no velocity across ``direction``.

    Parameters
    ----------
    name : str
        Name (e.g. ``"skate1"``).
    parent : str
        ``"body"`` or a link name.
    kind : str
        ``"skate"`` or ``"wheel"`` (a wheel pair on an axle); both impose the same
        constraint, they are drawn differently.
    point : tuple of Value
        Contact point in the parent frame [m].
    direction : tuple of float
        Rolling direction in the parent frame (a unit vector).
    mass : Value
        A point mass at the contact [kg] (the skate), >= 0.
    """

    name: str
    parent: str
    kind: str = "skate"
    point: tuple[Value, Value] = (0.0, 0.0)
    direction: tuple[float, float] = (1.0, 0.0)
    mass: Value = 0.0


@dataclass(frozen=True)
class GeometryDefaults:
    """What ``rollerblader-ocp geometry`` shows of this robot unless told otherwise.

    Parameters
    ----------
    axes : tuple of str
        Two joint coordinates: the default slice (empty: chosen from the model).
    shape : tuple of (str, float)
        Default values of joint coordinates: the fixed values of a slice and the centre of
        the small-loop check (the others: the middle of their joint bounds).
    gaits : tuple of str
        Named simulation problems of this robot whose shape paths every geometry figure
        draws.
    """

    axes: tuple[str, ...] = ()
    shape: tuple[tuple[str, float], ...] = ()
    gaits: tuple[str, ...] = ()


@dataclass(frozen=True)
class RobotDescription:
    """A planar robot: a body, links and contacts, with named parameters.

    Parameters
    ----------
    name : str
        Robot name (the file stem).
    body : Inertial
        The body's mass properties (its frame is the pose ``(x, y, theta)``).
    links : tuple of Link
        In file order; the joint coordinates, in this order, are the shape ``r``.
    contacts : tuple of Contact
        The rolling constraints, one each.
    parameters : tuple of (str, float)
        Named values the other fields may refer to; ``c_roll`` (rolling resistance at every
        contact [N s/m], default 0) is always present.
    slaved : tuple of str
        Velocities fixed by the constraints, named in the file (joint coordinates or
        ``xi_x``, ``xi_y``, ``xi_theta``); empty for an automatic choice.
    box : tuple of float
        Drawing hint: the body's length and width [m].
    summary : str
        One line saying what the robot is.
    reference : str
        Where its design and values come from.
    source : str
        The file it was read from (for result summaries; empty when built in code).
    geometry : GeometryDefaults
        The ``[geometry]`` table: defaults of the ``geometry`` command (docs/geometry.md).

    Raises
    ------
    InputError
        Bad names, repeated names, unknown parents or parameters, a parent cycle, too many
        links or contacts, a zero direction, or a value out of range.
    """

    name: str
    body: Inertial
    links: tuple[Link, ...] = ()
    contacts: tuple[Contact, ...] = ()
    parameters: tuple[tuple[str, float], ...] = ()
    slaved: tuple[str, ...] = ()
    box: tuple[float, float] = (0.3, 0.2)
    summary: str = ""
    reference: str = ""
    source: str = ""
    geometry: GeometryDefaults = GeometryDefaults()

    def __post_init__(self) -> None:
        check_name(self.name, "robot name")
        params = dict(self.parameters)
        if len(params) != len(self.parameters):
            raise InputError(f"robot {self.name!r}: parameter names repeat")
        for key, value in self.parameters:
            check_name(key, "a parameter name")
            _number(value, f"parameter {key!r}", lo=0.0)
        params.setdefault(C_ROLL, 0.0)
        object.__setattr__(self, "parameters", tuple(params.items()))
        if len(self.links) > MAX_LINKS or len(self.contacts) > MAX_CONTACTS:
            raise InputError(f"robot {self.name!r}: at most {MAX_LINKS} links and "
                             f"{MAX_CONTACTS} contacts, got {len(self.links)} and "
                             f"{len(self.contacts)}")
        if not self.contacts:
            raise InputError(f"robot {self.name!r}: needs at least one contact (without one "
                             "nothing is nonholonomic)")
        self._check_names()
        self._check_tree()
        self._check_values()
        self._check_geometry()

    # ------------------------------------------------------------------ validation
    def _check_names(self) -> None:
        seen: dict[str, str] = {}
        entries = [(lk.name, "link") for lk in self.links]
        entries += [(lk.joint.coordinate, f"the coordinate of link {lk.name!r}")
                    for lk in self.links]
        entries += [(lk.joint.input, f"the input of link {lk.name!r}")
                    for lk in self.links if lk.joint.input]
        entries += [(c.name, "contact") for c in self.contacts]
        for name, what in entries:
            check_name(name, f"{what} name" if what.startswith("the") else f"a {what} name")
            clash = name_clash(name, self.coordinates)
            if clash:
                raise InputError(f"robot {self.name!r}: {what} name {clash}")
            if name in seen:
                raise InputError(f"robot {self.name!r}: name {name!r} is used twice "
                                 f"({seen[name]} and {what})")
            seen[name] = what
        allowed = set(self.coordinates) | set(BODY_VELOCITY_NAMES)
        for name in self.slaved:
            if name not in allowed:
                raise InputError(f"robot {self.name!r}: slaved velocity {shown(name)} is not "
                                 f"a coordinate or xi_x, xi_y, xi_theta")
        if len(set(self.slaved)) != len(self.slaved):
            raise InputError(f"robot {self.name!r}: slaved velocities repeat")
        if self.slaved and len(self.slaved) != len(self.contacts):
            raise InputError(f"robot {self.name!r}: name one slaved velocity per contact "
                             f"({len(self.contacts)}), got {len(self.slaved)}")

    def _check_geometry(self) -> None:
        geo = self.geometry
        if geo.axes and (len(geo.axes) != 2 or geo.axes[0] == geo.axes[1]):
            raise InputError(f"robot {self.name!r}: [geometry] axes: expected two different "
                             f"coordinates, got {shown(list(geo.axes))}")
        for name in (*geo.axes, *(n for n, _ in geo.shape)):
            if name not in self.coordinates:
                raise InputError(f"robot {self.name!r}: [geometry]: {shown(name)} is not a "
                                 f"joint coordinate ({', '.join(self.coordinates)})")
        for name, value in geo.shape:
            _number(value, f"[geometry] shape {name!r}")

    def _check_tree(self) -> None:
        names = {lk.name: lk for lk in self.links}
        for lk in self.links:
            if lk.joint.kind not in JOINTS:
                raise InputError(f"link {lk.name!r}: joint must be one of {', '.join(JOINTS)}, "
                                 f"got {shown(lk.joint.kind)}")
            chain, node = [lk.name], lk.parent
            while node != "body":
                if node not in names:
                    raise InputError(f"link {chain[-1]!r}: unknown parent {shown(node)} "
                                     "(expected body or a link)")
                if node in chain:
                    raise InputError(f"links {' -> '.join(chain + [node])}: a parent cycle")
                chain.append(node)
                node = names[node].parent
        for c in self.contacts:
            if c.parent != "body" and c.parent not in names:
                raise InputError(f"contact {c.name!r}: unknown parent {shown(c.parent)}")
            if c.kind not in CONTACTS:
                raise InputError(f"contact {c.name!r}: kind must be one of "
                                 f"{', '.join(CONTACTS)}, got {shown(c.kind)}")

    def _check_values(self) -> None:
        checks = [("body mass", self.body.mass, 0.0), ("body inertia", self.body.inertia, 0.0)]
        checks += [(f"body com[{i}]", v, -MAX_MAGNITUDE) for i, v in enumerate(self.body.com)]
        for lk in self.links:
            j, m = lk.joint, lk.inertial
            checks += [(f"link {lk.name!r} mass", m.mass, 0.0),
                       (f"link {lk.name!r} inertia", m.inertia, 0.0)]
            checks += [(f"link {lk.name!r} {key}[{i}]", v, -MAX_MAGNITUDE)
                       for key, pair in (("com", m.com), ("anchor", j.anchor))
                       for i, v in enumerate(pair)]
            _unit(j.direction, f"link {lk.name!r} direction")
            lo, hi = (_number(v, f"link {lk.name!r} bounds") for v in j.bounds)
            if not lo < hi:
                raise InputError(f"link {lk.name!r}: bounds need lo < hi, got {shown(j.bounds)}")
            if isinstance(j.sense, bool) or j.sense not in (1, -1):
                raise InputError(f"link {lk.name!r}: sense must be 1 or -1, got "
                                 f"{shown(j.sense)}")
        for c in self.contacts:
            checks.append((f"contact {c.name!r} mass", c.mass, 0.0))
            checks += [(f"contact {c.name!r} point[{i}]", v, -MAX_MAGNITUDE)
                       for i, v in enumerate(c.point)]
            _unit(c.direction, f"contact {c.name!r} direction")
        for what, value, lo in checks:
            resolved = self.value(value, what)
            if resolved < lo:
                raise InputError(f"{what} must be >= {lo:g}, got {resolved:g}")
        if not self.value(self.body.mass, "body mass") > 0.0:
            raise InputError(f"robot {self.name!r}: the body mass must be > 0")
        box = tuple(_number(v, "box", lo=0.0) for v in self.box)
        if len(box) != 2:
            raise InputError(f"robot {self.name!r}: box needs [length, width]")

    # ------------------------------------------------------------------ access
    def value(self, value: Value, what: str = "value") -> float:
        """The number ``value`` stands for: itself, or a parameter's value (negated for ``-name``).

        Raises
        ------
        InputError
            ``value`` names no parameter, or is neither a number nor a string.
        """
        if isinstance(value, str):
            sign, key = (-1.0, value[1:]) if value.startswith("-") else (1.0, value)
            params = dict(self.parameters)
            if key not in params:
                raise InputError(f"{what}: unknown parameter {shown(value)} (parameters: "
                                 f"{', '.join(params)})")
            return sign * params[key]
        return _number(value, what)

    def pair(self, values: tuple[Value, Value], what: str = "point") -> tuple[float, float]:
        """Both entries of a point resolved by :meth:`value`."""
        a, b = values
        return self.value(a, what), self.value(b, what)

    @property
    def where(self) -> str:
        """The robot in a message: its file, or ``robot 'NAME'`` for one built in code."""
        return self.source or f"robot {self.name!r}"

    @property
    def layout_key(self) -> tuple:
        """What a gait, guess or boundary state of one description needs of another to apply
        to it: the links (name, parent, joint kind, coordinate, input) and the contacts (name,
        parent, kind), in order.  Not the robot's name or file (a robot is recognised by its
        description), nor its numbers (parameters, points, bounds)."""
        return (tuple((lk.name, lk.parent, lk.joint.kind, lk.joint.coordinate, lk.joint.input)
                      for lk in self.links),
                tuple((c.name, c.parent, c.kind) for c in self.contacts))

    def contacts_text(self) -> str:
        """``contacts 'a', 'b'``: every contact by name, for a robot-wide message."""
        names = ", ".join(repr(c.name) for c in self.contacts)
        return f"contact{'s' if len(self.contacts) != 1 else ''} {names}"

    @property
    def coordinates(self) -> tuple[str, ...]:
        """The joint coordinates, in link order: the shape ``r``."""
        return tuple(lk.joint.coordinate for lk in self.links)

    @property
    def inputs(self) -> tuple[str, ...]:
        """The actuators' inputs, in link order."""
        return tuple(lk.joint.input for lk in self.links if lk.joint.input)

    @property
    def actuated(self) -> tuple[str, ...]:
        """The coordinates driven by an input, in link order."""
        return tuple(lk.joint.coordinate for lk in self.links if lk.joint.input)

    @property
    def c_roll(self) -> float:
        """The rolling-resistance coefficient at every contact [N s/m]."""
        return dict(self.parameters)[C_ROLL]

    def with_parameters(self, values: dict[str, float]) -> RobotDescription:
        """The same robot with some parameters changed.

        Raises
        ------
        InputError
            A name that is not one of the robot's parameters.
        """
        params = dict(self.parameters)
        unknown = sorted(set(values) - set(params))
        if unknown:
            raise InputError(f"robot {self.name!r} has no parameter {shown(unknown[0])} "
                             f"(parameters: {', '.join(params)})")
        params.update({k: float(v) for k, v in values.items()})
        return replace(self, parameters=tuple(params.items()))

    def with_bounds(self, bounds: dict[str, tuple[float, float]]) -> RobotDescription:
        """The same robot with the default bounds of some joint coordinates replaced.

        Raises
        ------
        InputError
            A name that is not a joint coordinate, or bounds that are not ``lo < hi``.
        """
        unknown = sorted(set(bounds) - set(self.coordinates))
        if unknown:
            raise InputError(f"robot {self.name!r} has no joint coordinate "
                             f"{shown(unknown[0])} (coordinates: {', '.join(self.coordinates)})")
        links = tuple(replace(lk, joint=replace(lk.joint, bounds=tuple(
            float(v) for v in bounds[lk.joint.coordinate])))
            if lk.joint.coordinate in bounds else lk for lk in self.links)
        return replace(self, links=links)


def _unit(direction: tuple[float, float], what: str) -> None:
    """Refuse a direction that is not a unit vector (to 1e-6; the builder normalizes it)."""
    if len(direction) != 2:
        raise InputError(f"{what} needs two numbers, got {shown(direction)}")
    dx, dy = (_number(v, what) for v in direction)
    if abs(math.hypot(dx, dy) - 1.0) > 1e-6:
        raise InputError(f"{what} must be a unit vector, got {shown(direction)} "
                         f"(length {math.hypot(dx, dy):.6g})")



MAX_EXTENSION = 1.0
"""Farthest a prismatic coordinate may reach as a shape asked for [m] (the paper's legs are
0.1 to 0.15 m)."""


def coordinate_domain(kind: str, lower: float) -> tuple[float, float]:
    """The physical values of a joint coordinate: ``(-pi, pi)`` for a revolute joint; for a
    prismatic one ``(0, MAX_EXTENSION]`` when its lower bound is positive (a leg's
    extension), else ``[-MAX_EXTENSION, MAX_EXTENSION]``."""
    if kind == "revolute":
        return -math.pi, math.pi
    return (0.0 if lower > 0.0 else -MAX_EXTENSION), MAX_EXTENSION


def check_coordinate(name: str, kind: str, lower: float, value: float, what: str) -> None:
    """Refuse ``value`` of the coordinate ``name`` outside :func:`coordinate_domain`.

    Raises
    ------
    InputError
        Naming ``what`` (the flag or key), the coordinate and the allowed range.
    """
    lo, hi = coordinate_domain(kind, lower)
    if kind == "revolute":
        if not lo < value < hi:
            raise InputError(f"{what} {name} = {value:g}: an angle must satisfy "
                             f"|{name}| < pi [rad]")
        return
    if not (lo < value <= hi if lo == 0.0 else lo <= value <= hi):
        where = (f"(0, {MAX_EXTENSION:g}]" if lo == 0.0
                 else f"[-{MAX_EXTENSION:g}, {MAX_EXTENSION:g}]")
        raise InputError(f"{what} {name} = {value:g}: a prismatic coordinate must be in "
                         f"{where} m")

@contextlib.contextmanager
def naming_robot(robot: RobotDescription) -> Iterator[None]:
    """Re-raise an :class:`InputError` of the block naming the robot it comes from: its file
    (:attr:`RobotDescription.where`), unless the message names it already.

    For the refusals of a robot's model (dependent constraints, a massless free motion, a
    model the contacts do not allow): what ``simulate``, ``solve``, ``robots``,
    ``controllability --robot`` and ``geometry --robot`` print names the robot file as well
    as the problem file or the flag.  The exception keeps its class.
    """
    try:
        yield
    except InputError as exc:
        message = str(exc)
        if robot.where not in message:
            exc.args = (f"{robot.where}: {message}",)
        raise


__all__ = ["BODY_VELOCITY_NAMES", "BOUNDARY_KEYS", "C_ROLL", "DISPLACEMENT_NAMES",
           "KEEP_OUT_GROUPS", "MAX_EXTENSION", "MOMENTUM_NAME", "POSE_NAMES", "RATE_SUFFIX",
           "RESERVED", "TIME_NAME", "Contact", "GeometryDefaults", "Inertial", "Joint", "Link",
           "RobotDescription", "check_coordinate", "check_name", "coordinate_domain",
           "name_clash", "naming_robot", "rate_name"]
