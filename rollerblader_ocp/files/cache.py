"""The on-disk cache of compiled NLP libraries: the only files written outside a result.

Each entry is named by a key, the SHA-256 of everything that determines the library (see
:mod:`rollerblader_ocp.ocp.compiled`):

* ``<key>.so`` - the compiled library, installed by an atomic rename, so a reader never
  sees half of one;
* ``<key>.json`` - its manifest: size and SHA-256 of the library, and the compiler. Every
  load copies the library privately and checks the copy against the manifest and as a
  whole ELF file (a manifest can be rewritten to match a truncated library, and loading a
  truncated library kills the process with a bus error), see :func:`private_copy`;
* ``<key>.failed`` - why compiling it failed, in which environment (compiler, flags, memory
  limit, versions) and how many builds since, so that ``auto`` tries again only when the
  environment changes or after a stated number of builds (JSON; see
  :mod:`rollerblader_ocp.ocp.compiled`);
* ``<key>.seen`` - one byte per time the NLP was built without a library (the hot counter
  of the ``auto`` policy);
* ``<key>.lock`` - held (``flock``) by the one process compiling the library; another
  process that finds it held does not wait but evaluates in CasADi's virtual machine.

The directory is ``$ROLLERBLADER_CACHE`` if set, else ``$XDG_CACHE_HOME/rollerblader-ocp``,
else ``~/.cache/rollerblader-ocp``. Nothing in it is ever needed: deleting it only costs
compile time. Its libraries are bounded (``$ROLLERBLADER_CACHE_MB``, default
:data:`DEFAULT_SIZE_MB`): each install evicts the least recently used ones beyond it
(:func:`prune`); a load marks a library used (its manifest's modification time).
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
import struct
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import InputError, printable, shown
from rollerblader_ocp.files.paths import refuse_system_path
from rollerblader_ocp.files.writer import write_text_atomic

CACHE_ENV = "ROLLERBLADER_CACHE"
"""Environment variable naming the cache directory."""

MAX_SIGHTINGS = 1000
"""The hot counter stops growing here."""

SIZE_ENV = "ROLLERBLADER_CACHE_MB"
"""Environment variable: the most MiB of libraries the cache keeps."""

DEFAULT_SIZE_MB = 2048
"""The default bound: about 80 libraries of ``forward_gait``'s size (26 MB)."""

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


def size_limit_mb() -> int:
    """The cache's bound [MiB]: ``$ROLLERBLADER_CACHE_MB``, else :data:`DEFAULT_SIZE_MB`.

    Raises
    ------
    InputError
        ``$ROLLERBLADER_CACHE_MB`` is not a whole number from 1 to 10^7.
    """
    text = os.environ.get(SIZE_ENV, "").strip()
    if not text:
        return DEFAULT_SIZE_MB
    if not (text.isascii() and text.isdigit()) or not 1 <= int(text) <= 10**7:
        raise InputError(f"${SIZE_ENV} must be a whole number of MiB from 1 to 10000000, "
                         f"got {shown(text)}")
    return int(text)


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


def _manifest(key: str) -> tuple[object, object] | None:
    """``(size, sha256)`` from the manifest of ``key``, or None."""
    try:
        manifest = json.loads(_read(_entry(key, ".json")) or "null")
    except ValueError:
        return None
    if not isinstance(manifest, dict):
        return None
    return manifest.get("size"), manifest.get("sha256")


def _owned(info: os.stat_result) -> bool:
    """A regular file of this user that nobody else may write."""
    return (stat.S_ISREG(info.st_mode) and info.st_uid == os.getuid()
            and not info.st_mode & 0o022)


def elf_incomplete(path: Path) -> str:
    """Why the shared library at ``path`` is not a whole ELF file, or "".

    A manifest can be rewritten together with the library it describes, so its SHA-256 alone
    does not prove that the library is whole. The loader maps every segment from its file
    offset; a segment past the end of the file faults (SIGBUS) when touched. So the ELF
    header, the program headers, every segment's bytes and the section-header table must
    lie within the file.
    """
    try:
        fd = _open(path, os.O_RDONLY)
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    with os.fdopen(fd, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        head = fh.read(64)
        if len(head) < 52 or head[:4] != b"\x7fELF" or head[4] not in (1, 2) \
                or head[5] not in (1, 2):
            return "is not an ELF file"
        wide, order = head[4] == 2, "<" if head[5] == 1 else ">"
        if wide and len(head) < 64:
            return "is not an ELF file"
        if wide:
            phoff, shoff = struct.unpack_from(order + "QQ", head, 32)
            phentsize, phnum, shentsize, shnum = struct.unpack_from(order + "HHHH", head, 54)
        else:
            phoff, shoff = struct.unpack_from(order + "II", head, 28)
            phentsize, phnum, shentsize, shnum = struct.unpack_from(order + "HHHH", head, 42)
        if phnum == 0 or phentsize < (56 if wide else 32):
            return "has no program headers"
        if phoff + phnum * phentsize > size:
            return f"is cut short: its program headers end past its {size} bytes"
        if shoff + shnum * shentsize > size:
            return f"is cut short: its section headers end past its {size} bytes"
        fh.seek(phoff)
        table = fh.read(phnum * phentsize)
        for i in range(phnum):
            at = i * phentsize
            if wide:
                offset, filesz = (struct.unpack_from(order + "Q", table, at + 8)[0],
                                  struct.unpack_from(order + "Q", table, at + 32)[0])
            else:
                offset, filesz = (struct.unpack_from(order + "I", table, at + 4)[0],
                                  struct.unpack_from(order + "I", table, at + 16)[0])
            if offset + filesz > size:
                return f"is cut short: segment {i} ends at byte {offset + filesz} of {size}"
    return ""


def library(key: str) -> Path | None:
    """The installed library of ``key``, or None.

    A library is loaded into the process, so one that is not a regular file owned by this
    user, that others may write, that does not match its manifest (size and SHA-256) or
    that is not a whole ELF file is ignored, and replaced when compiled again. Load it
    through :func:`private_copy`, never from this path.
    """
    path = _entry(key, ".so")
    try:
        info = os.lstat(path)
    except OSError:
        return None
    if not _owned(info):
        return None
    try:
        if _manifest(key) != _digest(path):
            return None
    except OSError:
        return None
    return None if elf_incomplete(path) else path


@contextlib.contextmanager
def private_copy(key: str) -> Iterator[tuple[Path | None, str]]:
    """A private copy of the library of ``key`` to load: ``(path, "")``, or ``(None, why)``.

    The loader maps the file it opens; if that file changed afterwards (truncated by
    another process, or replaced together with its manifest) the process would die of a
    bus error. So the library is copied, in one read, into a directory only this process
    uses, and the copy - the bytes that are then loaded - is checked: its size and SHA-256
    against the manifest, and that it is a whole ELF file (:func:`elf_incomplete`). The
    copy is removed when the block ends; a library already loaded stays mapped.
    """
    scratch: list[Path] = []
    try:
        copy, why = _copied(key, scratch)
        yield copy, why
    finally:
        for directory in scratch:
            shutil.rmtree(directory, ignore_errors=True)


def _copied(key: str, scratch: list[Path]) -> tuple[Path | None, str]:
    """Copy the library of ``key`` into a new directory (appended to ``scratch``) and check
    the copy; ``(copy, "")`` or ``(None, why)``."""
    source = _entry(key, ".so")
    try:
        fd = _open(source, os.O_RDONLY)
    except OSError as exc:
        return None, f"cannot be read ({exc.strerror or exc})"
    try:
        with os.fdopen(fd, "rb") as fh:
            if not _owned(os.fstat(fh.fileno())):
                return None, "is not a file of this user that only this user may write"
            scratch.append(Path(tempfile.mkdtemp(
                prefix=f".load-{key[:12]}-{os.getpid()}-", dir=source.parent)))
            copy = scratch[-1] / "nlp.so"
            digest, size = hashlib.sha256(), 0
            with open(copy, "wb") as out:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    digest.update(block)
                    out.write(block)
                    size += len(block)
    except OSError as exc:
        return None, f"cannot be copied ({exc.strerror or exc})"
    if _manifest(key) != (size, digest.hexdigest()):
        return None, "does not match its manifest"
    why = elf_incomplete(copy)
    return (None, why) if why else (copy, "")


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
    """Why compiling ``key`` failed before, or None (:func:`failure`'s ``why``)."""
    record = failure(key)
    return record["why"] if record is not None else None


def failure(key: str) -> dict | None:
    """The remembered failure of ``key``: ``{"why": str, "environment": dict, "runs": int}``,
    or None.

    ``why`` is sanitised (it is shown to the user: no terminal escapes). A note in the older
    plain-text form has an empty ``environment`` (unknown) and ``runs`` 0.
    """
    text = _read(_entry(key, ".failed"), 4096)
    if not text or not text.strip():
        return None
    try:
        record = json.loads(text)
    except ValueError:
        record = {"why": text}
    if not isinstance(record, dict):
        record = {"why": text}
    environment, runs = record.get("environment"), record.get("runs")
    return {"why": printable(" ".join(str(record.get("why", "")).split()))[:300],
            "environment": environment if isinstance(environment, dict) else {},
            "runs": runs if isinstance(runs, int) and not isinstance(runs, bool) else 0}


def record_failure(key: str, why: str, environment: dict | None = None, runs: int = 0) -> None:
    """Remember that compiling ``key`` failed, in ``environment``, ``runs`` builds ago (best
    effort)."""
    record = {"why": why[:300], "environment": environment or {}, "runs": int(runs)}
    with contextlib.suppress(OSError):
        write_text_atomic(_entry(key, ".failed"), json.dumps(record) + "\n")


def lock(key: str) -> tuple[int | None, str]:
    """Take the compile lock of ``key`` (``flock``, not waited for): ``(descriptor, "")``, or
    ``(None, why)`` when another process holds it or the cache cannot be written.

    The lock lasts while any copy of the descriptor is open: a forked builder that inherits
    it holds it after its parent closed its own copy.
    """
    try:
        _ensure()
        fd = _open(_entry(key, ".lock"), os.O_RDWR | os.O_CREAT)
    except OSError as exc:
        return None, f"the cache {cache_dir()} is not writable ({exc.strerror or exc})"
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None, "another process is compiling it"
    return fd, ""


@contextlib.contextmanager
def compiling(key: str, held: int | None = None) -> Iterator[tuple[Path | None, str]]:
    """Hold the compile lock of ``key`` (:func:`lock`, or the descriptor ``held`` already
    locked, closed at the end); yield ``(scratch directory, "")``, or ``(None, why)`` when
    another process holds the lock or the cache cannot be written.

    The scratch directory and its files are removed when the block ends, whatever happens.
    """
    fd, why = (held, "") if held is not None else lock(key)
    if fd is None:
        yield None, why
        return
    try:
        scratch = Path(tempfile.mkdtemp(prefix=f".tmp-{key[:12]}-{os.getpid()}-",
                                        dir=cache_dir()))
        try:
            yield scratch, ""
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
    finally:
        os.close(fd)


def locked(key: str) -> bool:
    """Whether another process holds the compile lock of ``key`` now."""
    try:
        fd = _open(_entry(key, ".lock"), os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)  # closing releases a lock taken here
    return False


def remove_scratch(key: str, pid: int) -> None:
    """Remove the scratch directories of ``key`` that process ``pid`` left (it was killed
    before it could remove them)."""
    if not _KEY.match(key):
        raise InputError(f"not a cache key: {shown(key)}")
    for path in cache_dir().glob(f".tmp-{key[:12]}-{int(pid)}-*"):
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)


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
    with contextlib.suppress(OSError, InputError):
        prune(keep=key)
    return target, ""


@dataclass(frozen=True)
class Entry:
    """One library in the cache.

    Attributes
    ----------
    key : str
        Its key.
    size : int
        Bytes of the library and its manifest.
    used : float
        When it was last installed or loaded (seconds since the epoch).
    compiler : str
        The compiler that built it, from its manifest.
    """

    key: str
    size: int
    used: float
    compiler: str


def entries() -> list[Entry]:
    """The libraries in the cache, the most recently used first."""
    try:
        paths = list(cache_dir().glob("*.so"))
    except OSError:
        return []
    found = []
    for path in paths:
        key = path.name[:-3]
        try:
            info = os.lstat(path)
        except OSError:
            continue
        if not _KEY.match(key) or not stat.S_ISREG(info.st_mode):
            continue
        used, size = info.st_mtime, info.st_size
        with contextlib.suppress(OSError):
            manifest = os.lstat(_entry(key, ".json"))
            used, size = manifest.st_mtime, size + manifest.st_size
        try:
            compiler = json.loads(_read(_entry(key, ".json")) or "{}").get("compiler", "")
        except (ValueError, AttributeError):
            compiler = ""
        found.append(Entry(key, size, used, printable(" ".join(str(compiler).split()))[:120]))
    return sorted(found, key=lambda e: e.used, reverse=True)


def touch(key: str) -> None:
    """Mark the library of ``key`` used now (best effort)."""
    with contextlib.suppress(OSError):
        os.utime(_entry(key, ".json"))


def prune(keep: str | None = None, limit_mb: int | None = None) -> list[str]:
    """Evict the least recently used libraries until the rest fit in ``limit_mb`` MiB
    (default :func:`size_limit_mb`); never ``keep``. The keys evicted."""
    limit = (size_limit_mb() if limit_mb is None else limit_mb) << 20
    listed = entries()
    total = sum(e.size for e in listed)
    evicted = []
    for entry in reversed(listed):  # the least recently used first
        if total <= limit:
            break
        if entry.key == keep:
            continue
        discard(entry.key)
        for suffix in (".seen", ".failed"):
            with contextlib.suppress(OSError):
                _entry(entry.key, suffix).unlink()
        total -= entry.size
        evicted.append(entry.key)
    return evicted


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def clear() -> tuple[int, int]:
    """Remove every library, manifest, note and counter of the cache, the locks nobody
    holds, and the scratch directories of processes that are gone; ``(files, bytes)``
    removed. What a running compilation holds stays."""
    directory = cache_dir()
    files = freed = 0
    try:
        listed = list(directory.iterdir())
    except OSError:
        return 0, 0
    for path in listed:
        name = path.name
        scratch = re.match(r"^\.(?:tmp|load)-[0-9a-f]{12}-(\d+)-", name)
        if scratch and path.is_dir() and not path.is_symlink():
            if not _alive(int(scratch.group(1))):
                shutil.rmtree(path, ignore_errors=True)
                files += 1
            continue
        key, _, suffix = name.partition(".")
        if not _KEY.match(key) or suffix not in ("so", "json", "failed", "seen", "lock"):
            continue
        if suffix == "lock" and locked(key):
            continue
        try:
            info = os.lstat(path)
            if stat.S_ISDIR(info.st_mode):
                continue
            path.unlink()
        except OSError:
            continue
        files += 1
        freed += info.st_size
    return files, freed


def discard(key: str) -> None:
    """Remove the library of ``key`` and its manifest (one that fails to load)."""
    for suffix in (".so", ".json"):
        with contextlib.suppress(OSError):
            path = _entry(key, suffix)
            if path.is_file() or path.is_symlink():
                path.unlink()


__all__ = ["CACHE_ENV", "DEFAULT_SIZE_MB", "MAX_SIGHTINGS", "SIZE_ENV", "Entry", "cache_dir",
           "clear", "compiling", "discard", "elf_incomplete", "entries", "failed", "failure",
           "install", "library", "lock", "locked", "private_copy", "prune", "record_failure",
           "remove_scratch", "sighted", "size_limit_mb", "touch"]
