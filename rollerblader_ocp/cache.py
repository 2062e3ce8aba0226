"""The on-disk cache of compiled NLP libraries: the only files written outside a result.

Each entry is named by a key, the SHA-256 of everything that determines the library (see
:mod:`rollerblader_ocp.ocp.compiled`):

* ``<key>.so`` - the compiled library, installed by an atomic rename, so a reader never
  sees half of one;
* ``<key>.seen`` - one byte per time the NLP was built without a library (the hot counter
  of the ``auto`` policy);
* ``<key>.lock`` - held (``flock``) by the one process compiling the library; another
  process that finds it held does not wait but evaluates in CasADi's virtual machine.

The directory is ``$ROLLERBLADER_CACHE`` if set, else ``$XDG_CACHE_HOME/rollerblader-ocp``,
else ``~/.cache/rollerblader-ocp``. Nothing in it is ever needed: deleting it only costs
compile time.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from rollerblader_ocp import interrupts
from rollerblader_ocp.errors import InputError, shown
from rollerblader_ocp.paths import refuse_system_path

CACHE_ENV = "ROLLERBLADER_CACHE"
"""Environment variable naming the cache directory."""

MAX_SIGHTINGS = 1000
"""The hot counter stops growing here."""

_KEY = re.compile(r"^[0-9a-f]{64}$")


def cache_dir() -> Path:
    """The cache directory (not created here).

    Raises
    ------
    InputError
        ``$ROLLERBLADER_CACHE`` is a system directory or a device.
    """
    text = os.environ.get(CACHE_ENV, "")
    if text:
        path = Path(text)
        refuse_system_path(path, f"${CACHE_ENV}")
        return path
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rollerblader-ocp"


def _entry(key: str, suffix: str) -> Path:
    if not _KEY.match(key):
        raise InputError(f"not a cache key: {shown(key)}")
    return cache_dir() / f"{key}{suffix}"


def library(key: str) -> Path | None:
    """The installed library of ``key``, or None.

    A library is loaded into the process, so one that is not a regular file owned by this
    user, or that others may write, is ignored (and replaced when compiled again).
    """
    path = _entry(key, ".so")
    try:
        info = os.lstat(path)
    except OSError:
        return None
    if not stat.S_ISREG(info.st_mode) or info.st_uid != os.getuid() or info.st_mode & 0o022:
        return None
    return path


def _ensure() -> Path:
    directory = cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(exc.errno, f"cannot create the cache {directory}: {exc.strerror}") \
            from None
    return directory


def sighted(key: str) -> int:
    """Record one more build of ``key`` without a library; return the count, this one
    included (0 if the cache cannot be written)."""
    try:
        _ensure()
        path = _entry(key, ".seen")
        with path.open("ab") as fh:
            if fh.tell() < MAX_SIGHTINGS:
                fh.write(b".")
            return fh.tell()
    except OSError:
        return 0


@contextlib.contextmanager
def compiling(key: str) -> Iterator[tuple[Path | None, str]]:
    """Hold the compile lock of ``key``; yield ``(scratch directory, "")``, or ``(None, why)``
    when another process holds the lock or the cache cannot be written.

    The scratch directory and its files are removed when the block ends, whatever happens.
    """
    try:
        directory = _ensure()
        lock = _entry(key, ".lock").open("a")
    except OSError as exc:
        yield None, f"the cache {cache_dir()} is not writable ({exc.strerror or exc})"
        return
    try:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            yield None, "another process is compiling it"
            return
        scratch = Path(tempfile.mkdtemp(prefix=f".tmp-{key[:12]}-{os.getpid()}-",
                                        dir=directory))
        try:
            yield scratch, ""
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
    finally:
        lock.close()


def install(built: Path, key: str) -> Path:
    """Move the compiled library ``built`` into the cache as ``<key>.so`` (atomic rename)."""
    target = _entry(key, ".so")
    with interrupts.deferred():
        os.replace(built, target)
    with contextlib.suppress(OSError):
        _entry(key, ".seen").unlink()
    return target


def discard(key: str) -> None:
    """Remove the library of ``key`` (one that fails to load)."""
    with contextlib.suppress(OSError):
        _entry(key, ".so").unlink()


__all__ = ["CACHE_ENV", "MAX_SIGHTINGS", "cache_dir", "compiling", "discard", "install",
           "library", "sighted"]
