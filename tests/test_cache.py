"""The cache of compiled libraries bounded (least recently used evicted) and the ``cache``
command (list, clear). Libraries are stand-ins of known sizes: no compiler runs."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys

import pytest

from rollerblader_ocp.cli import main
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.files import cache

MIB = 2**20


@pytest.fixture
def store(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.delenv(cache.SIZE_ENV, raising=False)
    (tmp_path / "cache").mkdir()
    return tmp_path / "cache"


def installed(store, n: int, mib: int, used: float) -> str:
    """Install a stand-in library ``n`` of ``mib`` MiB, last used at ``used``."""
    key = hashlib.sha256(str(n).encode()).hexdigest()
    built = store / f"built-{n}.so"
    built.write_bytes(b"\x7fELF" + bytes(mib * MIB - 4))
    path, why = cache.install(built, key, f"cc {n}")
    assert path is not None, why
    os.utime(store / f"{key}.json", (used, used))
    return key


def test_the_least_recently_used_libraries_go_first(store, monkeypatch):
    keys = [installed(store, n, 3, 1000.0 + n) for n in range(4)]  # 12 MiB, oldest first
    cache.touch(keys[0])  # loaded now: the most recent
    assert [e.key for e in cache.entries()][:1] == [keys[0]]
    assert cache.prune(limit_mb=7) == [keys[1], keys[2]]
    assert sorted(e.key for e in cache.entries()) == sorted([keys[0], keys[3]])
    assert not (store / f"{keys[1]}.so").exists() and not (store / f"{keys[1]}.json").exists()
    monkeypatch.setenv(cache.SIZE_ENV, "4")  # an install prunes to the bound, keeping itself
    new = installed(store, 9, 5, 2000.0)
    assert [e.key for e in cache.entries()] == [new]
    assert cache.entries()[0].size == 5 * MIB + (store / f"{new}.json").stat().st_size
    assert cache.entries()[0].compiler == "cc 9"


@pytest.mark.parametrize("text", ["0", "-5", "1.5", "lots", "99999999",
                                  # str.isdigit is true for these: '²' ended in an internal
                                  # error (int() refuses it), Arabic-Indic digits were taken
                                  "\u00b2", "\u0661\u0662", "\uff11"])
def test_a_bad_bound_is_refused(monkeypatch, text):
    monkeypatch.setenv(cache.SIZE_ENV, text)
    with pytest.raises(InputError, match=r"\$ROLLERBLADER_CACHE_MB must be a whole number"):
        cache.size_limit_mb()


def test_the_default_bound(monkeypatch):
    monkeypatch.delenv(cache.SIZE_ENV, raising=False)
    assert cache.size_limit_mb() == cache.DEFAULT_SIZE_MB == 2048


def test_cache_list_and_clear_on_the_command_line(store, capsys):
    old = installed(store, 1, 2, 1_700_000_000.0)
    new = installed(store, 2, 1, 1_800_000_000.0)
    (store / f"{old}.failed").write_text("{}")
    (store / f"{new}.seen").write_text("..")
    (store / "mine.txt").write_text("not the cache's")
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    (store / f".tmp-{old[:12]}-{dead}-x").mkdir()  # left by a killed process
    (store / f".tmp-{old[:12]}-{os.getpid()}-y").mkdir()  # a running compilation's
    assert main(["cache"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == [f"{new[:12]}      1.0 MiB  2027-01-15T08:00:00Z  cc 2",
                     f"{old[:12]}      2.0 MiB  2023-11-14T22:13:20Z  cc 1",
                     f"2 libraries, 3 of 2048 MiB ($ROLLERBLADER_CACHE_MB), in {store}"]
    assert main(["cache", "list", "--json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert [lib["key"] for lib in listing["libraries"]] == [new, old]
    assert listing["total_mb"] == 3.0 and listing["limit_mb"] == 2048
    assert main(["cache", "clear"]) == 0
    assert capsys.readouterr().out.startswith(f"removed 7 files (3 MiB) from {store}")
    assert sorted(p.name for p in store.iterdir()) == [
        f".tmp-{old[:12]}-{os.getpid()}-y", "mine.txt"]
    assert main(["cache", "list", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["libraries"] == []


def test_cache_command_errors_are_bad_input(store, monkeypatch, capsys):
    assert main(["cache", "prune"]) == 2
    assert "invalid choice: 'prune'" in capsys.readouterr().err
    monkeypatch.setenv(cache.SIZE_ENV, "none")
    assert main(["cache"]) == 2
    monkeypatch.setenv(cache.CACHE_ENV, "/etc/rollerblader")
    assert main(["cache", "clear"]) == 2
    assert "system directory" in capsys.readouterr().err
