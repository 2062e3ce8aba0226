"""Atomic writing: a file or a directory appears complete or not at all.

A result directory is written into a temporary sibling ``.tmp-<name>-<pid>-*`` and renamed
onto its target with signals deferred; a single file goes through a temporary sibling file
and :func:`os.replace`.  A run killed outright leaves its temporary behind, which the next
run into the same target removes (:func:`remove_stale`).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from rollerblader_ocp.core import interrupts

MARKER = ".rollerblader-result"
"""The file that marks a directory as a result this tool wrote."""

_TMP = re.compile(r"^\.tmp-(?:old-)?(?P<name>.+)-(?P<pid>\d+)-[^-]+$")

def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale(parent: Path, name: str) -> None:
    """Remove temporary siblings ``.tmp-[old-]<name>-<pid>-*`` left by killed runs."""
    with contextlib.suppress(OSError):
        for entry in Path(parent).iterdir():
            m = _TMP.match(entry.name)
            if m and m["name"] == name and not _pid_alive(int(m["pid"])):
                shutil.rmtree(entry, ignore_errors=True)


def remove_dead(parent: Path) -> None:
    """Remove every temporary ``.tmp-*-<pid>-*`` in ``parent`` whose process is gone (the
    worker processes of a stopped sweep die without their own clean-up)."""
    with contextlib.suppress(OSError):
        for entry in Path(parent).iterdir():
            m = _TMP.match(entry.name)
            if m and not _pid_alive(int(m["pid"])):
                if entry.is_dir() and not entry.is_symlink():
                    shutil.rmtree(entry, ignore_errors=True)
                else:
                    entry.unlink(missing_ok=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_directory(target: Path, *, final: bool = False, marker: bool = True
                     ) -> Iterator[Path]:
    """Yield a temporary directory that replaces ``target`` only if the block succeeds.

    Notes
    -----
    The files go to a sibling ``.tmp-<name>-<pid>-*`` directory, renamed onto ``target``
    at the end (the renames run with signals deferred), so an interrupted run never
    leaves a half-written ``target`` and removes its temporary directory; one killed
    outright is cleaned up by the next run into the same target.  The directory gets
    the usual permissions (``0777`` minus the umask) and, with ``marker``, the
    :data:`MARKER` file (a sweep directory has its own marker instead).
    With ``final`` the directory is the run's result: once it is in place, the run is
    finished and a later signal no longer interrupts it (:func:`interrupts.deferred`).
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale(target.parent, target.name)
    tmp = None
    try:
        with interrupts.deferred():  # a signal inside mkdtemp would leave its directory
            tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{target.name}-{os.getpid()}-",
                                        dir=target.parent))
        os.chmod(tmp, 0o777 & ~_umask())
        yield tmp
        if marker:
            (tmp / MARKER).write_text("rollerblader-ocp result directory\n", encoding="utf-8")
        with interrupts.deferred(final=final):
            _commit(tmp, target)
    except BaseException:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        raise


def _commit(tmp: Path, target: Path, attempts: int = 5) -> None:
    """Rename ``tmp`` onto ``target``, moving a previous ``target`` aside first.

    A concurrent run may commit between the two renames; then its result is moved aside in
    turn and the rename retried, so one complete result always ends up at ``target``.
    """
    for k in range(attempts):
        old = None
        if target.is_symlink() or target.is_file():
            target.unlink()
        elif target.exists():
            old = target.with_name(f".tmp-old-{target.name}-{os.getpid()}-{k}")
            with contextlib.suppress(FileNotFoundError):
                target.rename(old)
        try:
            tmp.rename(target)
        except OSError:
            if k == attempts - 1:
                raise
            continue
        finally:
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        return


def write_text_atomic(path: Path, text: str, *, final: bool = False) -> None:
    """Write ``text`` to ``path`` through a temporary sibling file and a rename (``final``:
    the file is the run's result, as for :func:`atomic_directory`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = None
    try:
        with interrupts.deferred():  # a signal inside mkstemp would leave its file behind
            fd, tmp = tempfile.mkstemp(prefix=f".tmp-{path.name}-{os.getpid()}-",
                                       dir=path.parent)
            fh = os.fdopen(fd, "w", encoding="utf-8")
        with fh:
            fh.write(text)
        os.chmod(tmp, 0o666 & ~_umask())
        with interrupts.deferred(final=final):
            os.replace(tmp, path)
    except BaseException:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise


__all__ = ["MARKER", "atomic_directory", "remove_dead", "remove_stale", "write_text_atomic"]
