"""Strict validation of a parsed robot description file (a plain dictionary; no file access).

The format is documented in docs/robots.md; every failure is one line naming the file and
the key (:class:`~rollerblader_ocp.inputs.schema.ProblemFileError`, exit code 2).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path

from rollerblader_ocp.core.errors import InputError, ProblemFileError, shown
from rollerblader_ocp.files.table import Table, bounded, is_number
from rollerblader_ocp.robot.description import (
    C_ROLL,
    CONTACTS,
    JOINTS,
    MAX_CONTACTS,
    MAX_LINKS,
    Contact,
    GeometryDefaults,
    Inertial,
    Joint,
    Link,
    RobotDescription,
    Value,
    check_name,
    coordinate_domain,
    name_clash,
)

QUANTITY = "a number or a parameter name (optionally -name)"
MIN_POSITIVE = 1e-12
"""Smallest positive parameter value a problem file may set [SI units]; below it a value is
0 to working precision (a mass of 1e-300 would make the mass matrix singular)."""
DEFAULT_ROBOT = "rollerblader"
"""The robot of a problem file without ``robot = ...``: the paper's, with its hand-written
model (:class:`~rollerblader_ocp.paper.oracle.FullModel`)."""


def quantity(table: Table, key: str, default: Value | None = None) -> Value:
    """A number, or a string naming a parameter (checked later against ``[parameters]``)."""
    table.used.add(key)
    if key not in table.data:
        if default is None:
            raise table.fail(key, f"{QUANTITY} (missing)")
        return default
    value = table.data[key]
    if isinstance(value, str) and 0 < len(value) <= 33:
        return value
    if is_number(value) and bounded(value):
        return float(value)
    raise table.fail(key, QUANTITY, value)


def quantity_pair(table: Table, key: str, default: tuple[Value, Value]) -> tuple[Value, Value]:
    """A list of two quantities (a point in a frame)."""
    table.used.add(key)
    if key not in table.data:
        return default
    value = table.data[key]
    if not (isinstance(value, list) and len(value) == 2):
        raise table.fail(key, f"a list of two entries, each {QUANTITY}", value)
    inner = Table(table.source, {f"{key}[{i}]": v for i, v in enumerate(value)}, table.prefix)
    return (quantity(inner, f"{key}[0]"), quantity(inner, f"{key}[1]"))


def _tables(root: Table, key: str, limit: int) -> list[Table]:
    """The array of tables ``[[key]]``, each as a :class:`Table` prefixed ``key[i].``."""
    root.used.add(key)
    items = root.data.get(key, [])
    if not isinstance(items, list) or not all(isinstance(v, dict) for v in items):
        raise root.fail(key, f"an array of tables ([[{key}]])", items)
    if len(items) > limit:
        raise root.fail(key, f"at most {limit} entries", f"{len(items)} entries")
    return [Table(root.source, v, f"{root.prefix}{key}[{i}].") for i, v in enumerate(items)]


def _inertial(table: Table) -> Inertial:
    return Inertial(quantity(table, "mass", 0.0), quantity(table, "inertia", 0.0),
                    quantity_pair(table, "com", (0.0, 0.0)))


def _sense(table: Table) -> int:
    """``sense = 1`` (default) or ``-1``: the joint coordinate's positive sense."""
    table.used.add("sense")
    value = table.data.get("sense", 1)
    if isinstance(value, bool) or not isinstance(value, int) or value not in (1, -1):
        raise table.fail("sense", "1 or -1 (the coordinate's positive sense: -1 turns the "
                         "link clockwise, or slides it along -direction)", value)
    return int(value)


def _link(table: Table) -> Link:
    kind = table.string("joint", choices=JOINTS)
    if kind == "prismatic" and not table.has("bounds"):
        raise table.fail("bounds", "[lo, hi] in metres (a prismatic joint has no default "
                         "range; missing)")
    bounds = table.interval("bounds", (-1.5707963267948966, 1.5707963267948966))
    if table.has("input") and table.data["input"] == "":
        raise table.fail("input", "an input name (leave the key out for a passive joint)", "")
    joint = Joint(kind, table.string("coordinate"), quantity_pair(table, "anchor", (0.0, 0.0)),
                  table.numbers("direction", 2, (1.0, 0.0)),
                  table.string("input", "") or None, bounds, _sense(table))
    link = Link(table.string("name"), table.string("parent", "body"), joint, _inertial(table))
    table.finish()
    return link


def _contact(table: Table) -> Contact:
    contact = Contact(table.string("name"), table.string("parent", "body"),
                      table.string("kind", "skate", choices=CONTACTS),
                      quantity_pair(table, "point", (0.0, 0.0)),
                      table.numbers("direction", 2, (1.0, 0.0)), quantity(table, "mass", 0.0))
    table.finish()
    return contact


def _check_names(links: list[Table], contacts: list[Table],
                 coordinates: tuple[str, ...]) -> None:
    """Refuse, naming the key, a name that is not an identifier or that clashes with a
    problem-file key or a derived column
    (:func:`~rollerblader_ocp.robot.description.name_clash`)."""
    keyed = [(t, k) for t in links for k in ("name", "coordinate", "input") if t.has(k)]
    keyed += [(t, "name") for t in contacts if t.has("name")]
    seen: dict[str, str] = {}
    for table, key in keyed:
        value = table.data[key]
        if isinstance(value, str) and value in seen:
            raise ProblemFileError(f"{table.source}: key '{table.prefix}{key}': name "
                                   f"{shown(value)} is used already (key '{seen[value]}')")
        seen[value] = f"{table.prefix}{key}"
        try:
            check_name(value, "a name")
        except InputError as exc:
            raise ProblemFileError(f"{table.source}: key '{table.prefix}{key}': {exc}") \
                from None
        clash = name_clash(value, coordinates)
        if clash:
            raise ProblemFileError(f"{table.source}: key '{table.prefix}{key}': {clash}")


_ELEMENT_KEY = re.compile(r"^(link|contact) '([^']*)':? (mass|inertia|com\[\d\]|anchor\[\d\]|"
                          r"point\[\d\]|direction|bounds|joint|kind|unknown parent)")
_ROBOT_KEY = {"body mass": "body.mass", "body inertia": "body.inertia", "box": "body.box",
              "the body mass": "body.mass", "parameter names": "parameters",
              "a parameter name": "parameters",
              "slaved velocit": "velocities.slaved", "name one slaved": "velocities.slaved",
              "[geometry] axes": "geometry.axes", "[geometry]": "geometry",
              "needs at least one contact": "contacts", "at most": "links"}


def _key_of(message: str, links, link_tables, contacts, contact_tables) -> str | None:
    """The robot-file key a refusal of :class:`RobotDescription` is about, if one is."""
    found = _ELEMENT_KEY.match(message)
    if found:
        kind, name, what = found.groups()
        elements, tables = (links, link_tables) if kind == "link" else (contacts,
                                                                        contact_tables)
        index = next((k for k, e in enumerate(elements) if e.name == name), None)
        if index is not None:
            key = "parent" if what == "unknown parent" else what
            return f"{tables[index].prefix}{key}"
    body = re.sub(r"^robot '[^']*':? ", "", message)
    body = re.sub(r"^body (com\[\d\])", r"body.\1", body)
    if body.startswith("body.com["):
        return body.split(" ")[0]
    return next((key for start, key in _ROBOT_KEY.items() if body.startswith(start)), None)


def robot_description(name: str, path: Path, data: dict) -> RobotDescription:
    """Build a :class:`RobotDescription` from a parsed robot file.

    Parameters
    ----------
    name : str
        Robot name (the file stem).
    path : Path
        The file it came from (for messages only).
    data : dict
        Parsed TOML.

    Raises
    ------
    ProblemFileError
        On any missing, unknown or ill-typed key, or a description the robot refuses
        (unknown parent or parameter, repeated name, cycle, ...), naming the file.
    """
    root = Table(path, data)
    summary, reference = root.string("summary", ""), root.string("reference", "")
    ptable = root.table("parameters", required=False)
    params = ()
    if ptable is not None:
        params = tuple((k, ptable.number(k, lo=0.0)) for k in list(ptable.data))
        ptable.finish()
    body = root.table("body")
    inertial = _inertial(body)
    box = body.numbers("box", 2, (0.3, 0.2))
    body.finish()
    vel = root.table("velocities", required=False)
    slaved: tuple[str, ...] = ()
    if vel is not None:
        slaved = vel.strings("slaved", ())
        vel.finish()
    link_tables = _tables(root, "links", MAX_LINKS)
    links = tuple(_link(t) for t in link_tables)
    contact_tables = _tables(root, "contacts", MAX_CONTACTS)
    contacts = tuple(_contact(t) for t in contact_tables)
    geometry = _geometry(root)
    root.finish()
    _check_names(link_tables, contact_tables, tuple(lk.joint.coordinate for lk in links))
    try:
        robot = RobotDescription(name, inertial, links, contacts, params, slaved, box,
                                 summary, reference, str(Path(path).resolve()), geometry)
    except InputError as exc:
        key = _key_of(str(exc), links, link_tables, contacts, contact_tables)
        raise ProblemFileError(f"{path}: {f'key {key!r}: ' if key else ''}{exc}") from None
    _check_passive_links(path, robot)
    return robot


def _check_passive_links(path: Path, robot: RobotDescription) -> None:
    """Refuse a passive link that carries no mass and no inertia (itself, the links below it
    and their contacts' point masses): no input and no inertia, its coordinate has no
    dynamics (a constraint may still fix its rate, but nothing else does)."""
    carried: dict[str, float] = {}
    for link in robot.links:
        carried[link.name] = (abs(robot.value(link.inertial.mass))
                              + abs(robot.value(link.inertial.inertia)))
    for contact in robot.contacts:
        if contact.parent in carried:
            carried[contact.parent] += abs(robot.value(contact.mass))
    children: dict[str, list[str]] = {}
    for link in robot.links:
        children.setdefault(link.parent, []).append(link.name)

    def total(name: str) -> float:
        return carried[name] + sum(total(child) for child in children.get(name, []))

    for i, link in enumerate(robot.links):
        if link.joint.input is None and total(link.name) == 0.0:
            raise ProblemFileError(
                f"{path}: key 'links[{i}]': passive link {link.name!r} (coordinate "
                f"{link.joint.coordinate!r}, no input) carries no mass and no inertia, so its "
                "coordinate has no dynamics; give it a mass or an inertia, or an input")


def _geometry(root: Table) -> GeometryDefaults:
    """The optional ``[geometry]`` table: ``axes``, ``shape`` and ``gaits``."""
    table = root.table("geometry", required=False)
    if table is None:
        return GeometryDefaults()
    axes = table.strings("axes", ())
    if axes and len(axes) != 2:
        raise table.fail("axes", "two joint coordinates", list(axes))
    shape_table = table.table("shape", required=False)
    shape: tuple[tuple[str, float], ...] = ()
    if shape_table is not None:
        shape = tuple((k, shape_table.number(k)) for k in list(shape_table.data))
        shape_table.finish()
    gaits = table.strings("gaits", ())
    table.finish()
    return GeometryDefaults(axes, shape, gaits)


def _joint_bounds(root: Table, robot: RobotDescription) -> RobotDescription:
    """``[joint_bounds]``: ``coordinate = [lo, hi]`` replaces the description's default
    bounds of that joint coordinate (the models' sampled region, and a problem's default
    ``[bounds]``)."""
    table = root.table("joint_bounds", required=False)
    if table is None:
        return robot
    values = {}
    for key in list(table.data):
        if key not in robot.coordinates:
            raise table.fail(key, f"a joint coordinate of robot {robot.name!r} "
                             f"({', '.join(robot.coordinates)})")
        lo, hi = table.interval(key, (0.0, 0.0))
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise table.fail(key, "[lo, hi] with finite lo < hi", [lo, hi])
        kind = robot.links[robot.coordinates.index(key)].joint.kind
        d_lo, d_hi = coordinate_domain(kind, lo)
        if lo < d_lo or hi > d_hi:
            raise table.fail(key, f"bounds inside the coordinate's domain [{d_lo:g}, {d_hi:g}]",
                             [lo, hi])
        values[key] = (lo, hi)
    table.finish()
    return robot.with_bounds(values)


def problem_robot(root: Table, load_robot: Callable[[str], RobotDescription]
                  ) -> RobotDescription:
    """``robot = "<name or file>"`` (by default :data:`DEFAULT_ROBOT`): the description with
    the file's ``[parameters]`` applied.

    Notes
    -----
    Values are numbers >= 0; one that leaves a passive link without mass or inertia is
    refused here, and one that makes the mass matrix singular when the model is built
    (:class:`~rollerblader_ocp.model.mechanics.MechanicalModel`).
    """
    name = root.string("robot", DEFAULT_ROBOT)
    try:
        robot = _joint_bounds(root, load_robot(name))
    except InputError as exc:
        if isinstance(exc, ProblemFileError):
            raise
        raise root.fail("robot", f"a robot name or file ({exc})", name) from None
    table = root.table("parameters", required=False)
    if table is None:
        return robot
    values = {k: table.number(k, lo=0.0) for k in list(table.data)}
    for k, value in values.items():
        if 0.0 < value < MIN_POSITIVE:  # a denormal: 0 to working precision, not a value
            what = "0 (frictionless)" if k == C_ROLL else "0"
            raise table.fail(k, f"{what} or a number >= {MIN_POSITIVE:g} (SI units)", value)
    table.finish()
    try:
        changed = robot.with_parameters(values)
    except InputError as exc:
        raise ProblemFileError(f"{root.source}: [parameters]: {exc}") from None
    try:  # a parameter set to 0 can leave a passive link without mass or inertia
        _check_passive_links(Path(robot.source or robot.name), changed)
    except ProblemFileError as exc:
        raise ProblemFileError(f"{root.source}: [parameters]: {exc}") from None
    return changed


__all__ = ["DEFAULT_ROBOT", "problem_robot", "robot_description"]
