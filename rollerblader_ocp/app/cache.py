"""The ``cache`` command: list or clear the compiled NLP libraries (docs/compiled.md)."""

from __future__ import annotations

import time

from rollerblader_ocp.files import cache


def cache_listing() -> dict:
    """The cache's directory, bound and libraries, the most recently used first.

    Returns
    -------
    dict
        ``directory``, ``limit_mb``, ``total_mb`` and ``libraries``: each a ``key``,
        ``size_mb``, ``last_used`` (UTC, ISO 8601) and ``compiler``.

    Raises
    ------
    InputError
        ``$ROLLERBLADER_CACHE`` or ``$ROLLERBLADER_CACHE_MB`` is refused.
    """
    directory, limit = cache.cache_dir(), cache.size_limit_mb()
    listed = cache.entries()
    return {
        "directory": str(directory), "limit_mb": limit,
        "total_mb": round(sum(e.size for e in listed) / 2**20, 1),
        "libraries": [{"key": e.key, "size_mb": round(e.size / 2**20, 1),
                       "last_used": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(e.used)),
                       "compiler": e.compiler} for e in listed],
    }


def clear_cache() -> dict:
    """Remove the cache's libraries, manifests, notes and counters (not what a running
    compilation holds).

    Returns
    -------
    dict
        ``directory``, ``removed`` (files and directories) and ``freed_mb``.

    Raises
    ------
    InputError
        ``$ROLLERBLADER_CACHE`` is refused.
    """
    directory = cache.cache_dir()
    removed, freed = cache.clear()
    return {"directory": str(directory), "removed": removed,
            "freed_mb": round(freed / 2**20, 1)}


__all__ = ["cache_listing", "clear_cache"]
