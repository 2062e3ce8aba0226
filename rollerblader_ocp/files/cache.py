"""The on-disk cache of compiled NLP libraries: the only files written outside a result.

Each entry is named by a key, the SHA-256 of everything that determines the library (see
:mod:`rollerblader_ocp.ocp.compiled`):

* ``<key>.so`` - the compiled library, installed by an atomic rename, so a reader never
  sees half of one;
* ``<key>.json`` - its manifest: size and SHA-256 of the library, checked before every load
  (loading a truncated library kills the process with a bus error), and the compiler;
* ``<key>.failed`` - why compiling it failed, so that ``auto`` does not try again;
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
import hashlib
import json
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import InputError, shown
from rollerblader_ocp.files.paths import refuse_system_path
from rollerblader_ocp.files.writer import write_text_atomic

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


def _open(path: Path, flags: int) -> int:
    """``os.open`` that never blocks on a FIFO and never follows a symlink; the descriptor of
    a regular file, else OSError."""
    fd = os.open(path, flags | os.O_NONBLOCK | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0),
                 0o644)
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise OSError(f"{path} is not a regular file")
    return fd


def _read(path: Path, limit: int = 65536) -> str | None:
    """The text of a small regular file, or None."""
    try:
        fd = _open(path, os.O_RDONLY)
    except OSError:
        return None
    with os.fdopen(fd, "rb") as fh:
        return fh.read(limit).decode("utf-8", "replace")


def _digest(path: Path) -> tuple[int, str]:
    digest, size = hashlib.sha256(), 0
    fd = _open(path, os.O_RDONLY)
    with os.fdopen(fd, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
            size += len(block)
    return size, digest.hexdigest()


def library(key: str) -> Path | None:
    """The installed library of ``key``, or None.

    A library is loaded into the process, so one that is not a regular file owned by this
    user, that others may write, or that does not match its manifest (size and SHA-256) is
    ignored, and replaced when compiled again.
    """
    path = _entry(key, ".so")
    try:
        info = os.lstat(path)
    except OSError:
        return None
    if not stat.S_ISREG(info.st_mode) or info.st_uid != os.getuid() or info.st_mode & 0o022:
        return None
    try:
        manifest = json.loads(_read(_entry(key, ".json")) or "null")
        if not isinstance(manifest, dict):
            return None
        if (manifest.get("size"), manifest.get("sha256")) != _digest(path):
            return None
    except (OSError, ValueError):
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
        fd = _open(_entry(key, ".seen"), os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    except OSError:
        return 0
    with os.fdopen(fd, "ab") as fh:
        if fh.tell() < MAX_SIGHTINGS:
            fh.write(b".")
        return fh.tell()


def failed(key: str) -> str | None:
    """Why compiling ``key`` failed before, or None."""
    text = _read(_entry(key, ".failed"), 400)
    return text.strip() if text else None


def record_failure(key: str, why: str) -> None:
    """Remember that compiling ``key`` failed (best effort)."""
    with contextlib.suppress(OSError):
        write_text_atomic(_entry(key, ".failed"), why[:300] + "\n")


@contextlib.contextmanager
def compiling(key: str) -> Iterator[tuple[Path | None, str]]:
    """Hold the compile lock of ``key``; yield ``(scratch directory, "")``, or ``(None, why)``
    when another process holds the lock or the cache cannot be written.

    The scratch directory and its files are removed when the block ends, whatever happens.
    """
    try:
        directory = _ensure()
        fd = _open(_entry(key, ".lock"), os.O_RDWR | os.O_CREAT)
    except OSError as exc:
        yield None, f"the cache {cache_dir()} is not writable ({exc.strerror or exc})"
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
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
        os.close(fd)


def install(built: Path, key: str, compiler: str) -> tuple[Path | None, str]:
    """Move the compiled library ``built`` into the cache as ``<key>.so`` with its manifest;
    ``(path, "")``, or ``(None, why)`` if the cache refuses it."""
    target, manifest = _entry(key, ".so"), _entry(key, ".json")
    try:
        size, sha256 = _digest(built)
        with interrupts.deferred():
            write_text_atomic(manifest, json.dumps({"size": size, "sha256": sha256,
                                         "compiler": compiler}) + "\n")
            os.replace(built, target)
    except OSError as exc:
        return None, f"cannot install the library in the cache ({exc.strerror or exc})"
    for stale in (".seen", ".failed"):
        with contextlib.suppress(OSError):
            _entry(key, stale).unlink()
    return target, ""


def discard(key: str) -> None:
    """Remove the library of ``key`` and its manifest (one that fails to load)."""
    for suffix in (".so", ".json"):
        with contextlib.suppress(OSError):
            path = _entry(key, suffix)
            if path.is_file() or path.is_symlink():
                path.unlink()


__all__ = ["CACHE_ENV", "MAX_SIGHTINGS", "cache_dir", "compiling", "discard", "failed",
           "install", "library", "record_failure", "sighted"]
