"""TOML text from plain data: literals for ``--set`` and whole documents (generated problem
files), the inverse of :mod:`tomllib` for the types the project writes."""

from __future__ import annotations

from rollerblader_ocp.core.errors import InputError


def toml_value(value: object) -> str:
    """``value`` as a TOML literal (floats round-trip through ``repr``; tables inline)."""
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{toml_key(k)} = {toml_value(v)}" for k, v in value.items()) \
            + " }"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value) if value == value and abs(value) != float("inf") else \
            ("nan" if value != value else ("inf" if value > 0 else "-inf"))
    if isinstance(value, str):
        return '"' + "".join(_escaped(c) for c in value) + '"'
    raise InputError(f"cannot write {type(value).__name__} as TOML")


_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n",
            "\f": "\\f", "\r": "\\r"}


def _escaped(c: str) -> str:
    """``c`` inside a TOML basic string: the short escapes, ``\\uXXXX`` for any other
    control character (which TOML does not allow raw: ESC, BEL, DEL, ...; a sweep's string
    value with one made a ``--set`` item that was no TOML)."""
    if c in _ESCAPES:
        return _ESCAPES[c]
    return f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F else c


def toml_key(key: str) -> str:
    """A bare key when it is one, else a quoted one."""
    bare = key and all(c.isalnum() or c in "_-" for c in key) and key.isascii()
    return key if bare else toml_value(key)


def toml_document(data: dict) -> str:
    """A TOML document: top-level values, then ``[table]`` sections, then ``[[array]]``
    tables (nested tables inside a section are written inline)."""
    lines, sections = [], []
    for key, value in data.items():
        if isinstance(value, dict):
            sections.append(f"\n[{toml_key(key)}]")
            sections += [f"{toml_key(k)} = {toml_value(v)}" for k, v in value.items()]
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for item in value:
                sections.append(f"\n[[{toml_key(key)}]]")
                sections += [f"{toml_key(k)} = {toml_value(v)}" for k, v in item.items()]
        else:
            lines.append(f"{toml_key(key)} = {toml_value(value)}")
    return "\n".join(lines + sections) + "\n"


__all__ = ["toml_document", "toml_key", "toml_value"]
