"""Paths no command ever writes to, whatever the options."""

from __future__ import annotations

import os
import stat
from pathlib import Path

from rollerblader_ocp.core.errors import InputError, shown

SYSTEM_DIRS = ("/dev", "/proc", "/sys", "/boot", "/etc")
"""Directories a result is never written into, even with ``--force``."""


def refuse_system_path(target: Path, flag: str) -> None:
    """Refuse, even with ``--force``, a device, FIFO or socket, or anything in a system
    directory (``--out /dev/null --force`` once replaced the device by a directory)."""
    try:  # as written and with every symlink resolved; '//etc' is '/etc'
        forms = {_single_root(os.path.abspath(target)), _single_root(os.path.realpath(target))}
    except (OSError, ValueError):
        raise InputError(f"{flag} {shown(str(target))}: not a usable path") from None
    if any(f == "/" or any(f == d or f.startswith(d + "/") for d in SYSTEM_DIRS)
           for f in forms):
        raise InputError(f"{flag} {shown(str(target))}: refusing to write in a system "
                         "directory, even with --force")
    try:
        mode = os.lstat(target).st_mode
    except OSError:
        return
    if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode) or stat.S_ISLNK(mode)):
        raise InputError(f"{flag} {shown(str(target))}: is a device, FIFO or socket; refusing "
                         "to replace it, even with --force")


def _single_root(path: str) -> str:
    """``path`` with leading slashes collapsed to one (POSIX keeps a leading ``//``)."""
    return "/" + path.lstrip("/") if path.startswith("/") else path


__all__ = ["SYSTEM_DIRS", "refuse_system_path"]
