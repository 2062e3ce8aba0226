"""Compiled NLP libraries: the same numbers as the virtual machine, one library per NLP
whatever its horizon or stride, the hot counter, and a cache that cannot hurt.

A unicycle (3 states, 2 inputs, N = 20) keeps each compilation near a second.
"""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import time

import casadi as ca
import numpy as np
import pytest

from rollerblader_ocp.core.errors import ComputationError, InputError
from rollerblader_ocp.files import cache
from rollerblader_ocp.ocp import compiled
from rollerblader_ocp.ocp.compiled import Evaluation
from rollerblader_ocp.ocp.transcription import BoundaryLink, MultipleShooting, Ocp

pytestmark = pytest.mark.skipif(compiled.compiler() is None, reason="no C compiler")

N = 20


def unicycle(horizon: float = 2.0, target=(1.0, 0.5, 0.0), weights=(1.0, 1.0), link=None):
    x, u = ca.SX.sym("x", 3), ca.SX.sym("u", 2)
    ode = ca.Function("ode", [x, u], [ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]),
                                                 u[1])])
    inf = np.full(3, np.inf)
    return Ocp(ode, horizon, np.zeros(3), np.asarray(target, dtype=float), -inf, inf,
               np.full(2, -5.0), np.full(2, 5.0), np.asarray(weights), link=link)


def solved(ocp: Ocp, policy: str, threads: int = 1):
    nlp = MultipleShooting(N, 2, threads, Evaluation(policy)).build(ocp)
    res = nlp.solve(np.full((N + 1, 3), 0.01), np.full((N, 2), 0.1))
    return nlp, res


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


def fake_route(path) -> compiled.Route:
    """A compiler ``path`` that compiles at once, as tcc does."""
    return compiled.Route("fake", str(path), "fake cc", (), True)


@pytest.fixture(autouse=True)
def _at_once(monkeypatch):
    """Every compiler compiles before the solve, as tcc does (the background builds of a slow
    compiler are tested by themselves)."""
    monkeypatch.setattr(compiled, "CHEAP", frozenset(name for name, _ in compiled.ROUTES))


def test_compiled_library_gives_the_virtual_machines_numbers(fresh_cache):
    vm_nlp, vm = solved(unicycle(), "never")
    for threads in (1, 2):  # a threaded map compiles to threaded C
        nlp, lib = solved(unicycle(), "always", threads)
        assert nlp.evaluated.startswith("compiled")
        assert vm_nlp.evaluated == "virtual machine"
        assert lib.success and lib.iterations == vm.iterations
        assert lib.cost == pytest.approx(vm.cost, rel=1e-13)
        np.testing.assert_allclose(lib.X, vm.X, rtol=0, atol=1e-12)
        np.testing.assert_allclose(lib.lam_g, vm.lam_g, rtol=1e-9, atol=1e-12)


def test_auto_compiles_at_once_with_a_cheap_compiler_and_reuses_the_library(fresh_cache):
    ocp = unicycle()
    first, res = solved(ocp, "auto")
    assert first.evaluated.startswith("compiled now (")
    second, again = solved(ocp, "auto")
    assert second.evaluated.startswith("compiled (")
    assert again.cost == res.cost
    assert len(list(fresh_cache.glob("*.so"))) == 1
    assert not list(fresh_cache.glob("*.seen"))  # the counter goes once the library exists
    assert not list(fresh_cache.glob(".tmp-*"))  # no scratch left behind


def test_auto_compiles_a_slow_compiler_on_the_second_build_outside_a_run(fresh_cache,
                                                                        monkeypatch):
    """Outside :func:`interrupts.trapped` no background builder can be stopped by a signal:
    the hot counter decides, as before."""
    monkeypatch.setattr(compiled, "CHEAP", frozenset())
    ocp = unicycle()
    first, _ = solved(ocp, "auto")
    assert first.evaluated == "virtual machine (first build of this NLP)"
    second, res = solved(ocp, "auto")
    assert second.evaluated.startswith("compiled now")
    third, again = solved(ocp, "auto")
    assert third.evaluated.startswith("compiled (")
    assert again.cost == res.cost
    assert not list(fresh_cache.glob("*.seen")) and not list(fresh_cache.glob(".tmp-*"))


def test_one_library_serves_every_horizon_and_stride():
    ev = Evaluation("auto")

    def key(ocp):
        nlp = MultipleShooting(N, 2, 1, Evaluation("never")).build(ocp)
        return ev.key(nlp.nlp, {})

    x0, xN = ca.SX.sym("x0", 3), ca.SX.sym("xN", 3)
    c = ca.SX.sym("c", 2)
    res = ca.Function("link", [x0, xN, c], [xN[:2] - x0[:2] - c])

    def linked(dx, horizon=2.0):
        return unicycle(horizon, link=BoundaryLink(res, np.ones(3, bool), np.ones(3, bool),
                                                   np.array([dx, 0.0])))

    assert key(unicycle(2.0)) == key(unicycle(3.5))
    assert key(linked(0.2)) == key(linked(0.7, 1.5))
    assert key(unicycle(weights=(1.0, 2.0))) != key(unicycle())
    assert Evaluation("auto", ("-O2",)).key(
        MultipleShooting(N, 2, 1).build(unicycle()).nlp, {}) != key(unicycle())
    assert key(unicycle()) != ev.key(MultipleShooting(N + 1, 2, 1).build(unicycle()).nlp, {})


def test_the_parameters_reach_the_compiled_library(fresh_cache):
    """A library compiled at one horizon and stride solves another exactly as the VM."""
    x0, xN = ca.SX.sym("x0", 3), ca.SX.sym("xN", 3)
    c = ca.SX.sym("c", 1)
    res = ca.Function("link", [x0, xN, c], [xN[0] - x0[0] - c])
    free = np.array([False, False, False])

    def linked(dx, horizon):
        return unicycle(horizon, target=(0.0, 0.5, 0.0),
                        link=BoundaryLink(res, free, np.array([True, False, False]),
                                          np.array([dx])))

    solved(linked(0.3, 2.0), "always")
    nlp, lib = solved(linked(0.9, 3.0), "always")
    assert nlp.evaluated.startswith("compiled (")
    _, vm = solved(linked(0.9, 3.0), "never")
    assert lib.X[-1, 0] == pytest.approx(0.9, abs=1e-9)  # the stride of this NLP, not 0.3
    assert lib.cost == pytest.approx(vm.cost, rel=1e-12)


def test_the_key_is_the_same_in_another_process():
    code = ("import casadi as ca, numpy as np\n"
            "from rollerblader_ocp.ocp.transcription import MultipleShooting, Ocp\n"
            "from rollerblader_ocp.ocp.compiled import Evaluation\n"
            "x, u = ca.SX.sym('x', 3), ca.SX.sym('u', 2)\n"
            "ode = ca.Function('ode', [x, u], [ca.vertcat(u[0] * ca.cos(x[2]), "
            "u[0] * ca.sin(x[2]), u[1])])\n"
            "inf = np.full(3, np.inf)\n"
            "ocp = Ocp(ode, 2.0, np.zeros(3), np.array([1.0, 0.5, 0.0]), -inf, inf, "
            "np.full(2, -5.0), np.full(2, 5.0), np.array([1.0, 1.0]))\n"
            f"nlp = MultipleShooting({N}, 2, 1).build(ocp)\n"
            "print(Evaluation('auto').key(nlp.nlp, {}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    nlp = MultipleShooting(N, 2, 1).build(unicycle())
    assert out.stdout.strip() == Evaluation("auto").key(nlp.nlp, {})


def test_a_corrupt_or_foreign_library_is_never_loaded(fresh_cache):
    nlp = MultipleShooting(N, 2, 1).build(unicycle())
    key = Evaluation("auto").key(nlp.nlp, nlp.opts["ipopt"])
    fresh_cache.mkdir()
    garbage = fresh_cache / f"{key}.so"
    garbage.write_bytes(b"not a library")
    os.chmod(garbage, 0o644)
    again, res = solved(unicycle(), "always")  # discarded, compiled again
    assert again.evaluated.startswith("compiled now") and res.success
    os.chmod(garbage, 0o666)  # others may write it: ignored
    assert cache.library(key) is None


def test_without_a_compiler_auto_falls_back_and_always_fails(fresh_cache, monkeypatch):
    monkeypatch.setattr(compiled, "compiler", lambda *_: None)
    solved(unicycle(), "auto")
    nlp, res = solved(unicycle(), "auto")
    assert nlp.evaluated == "virtual machine (no C compiler (tcc, clang, gcc, cc) on the PATH)"
    assert res.success
    with pytest.raises(ComputationError, match="no C compiler"):
        solved(unicycle(), "always")


def test_a_library_being_compiled_elsewhere_is_not_waited_for(fresh_cache):
    nlp = MultipleShooting(N, 2, 1).build(unicycle())
    key = Evaluation("auto").key(nlp.nlp, nlp.opts["ipopt"])
    fresh_cache.mkdir()
    with open(fresh_cache / f"{key}.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        solved(unicycle(), "auto")
        other, res = solved(unicycle(), "auto")
    assert other.evaluated.startswith("virtual machine (another process is compiling")
    assert res.success and cache.library(key) is None


def test_a_failing_compiler_leaves_nothing(fresh_cache):
    bad = Evaluation("always", ("-fno-such-flag-anywhere",))
    with pytest.raises(ComputationError, match="compiler failed"):
        MultipleShooting(N, 2, 1, bad).build(unicycle())
    assert not list(fresh_cache.glob("*.so")) and not list(fresh_cache.glob(".tmp-*"))


@pytest.mark.parametrize("policy", ["sometimes", "", "ALWAYS"])
def test_unknown_policy_is_refused(policy):
    with pytest.raises(InputError, match="compile must be one of auto, always, never"):
        Evaluation(policy)


@pytest.mark.parametrize("flag", ["O1", "-O1; rm -rf /", "x" * 50])
def test_flags_must_be_plain_options(flag):
    with pytest.raises(InputError, match="not a compiler flag"):
        Evaluation("always", (flag,))


@pytest.mark.parametrize("path", ["/dev/null", "/proc/self", "/etc/rollerblader",
                                  "//etc/rollerblader", "///sys/x", "LINK/rollerblader"])
def test_cache_in_a_system_directory_is_refused(monkeypatch, tmp_path, path):
    (tmp_path / "LINK").symlink_to("/etc")  # a symlink into a system directory
    monkeypatch.setenv(cache.CACHE_ENV, path.replace("LINK", str(tmp_path / "LINK")))
    with pytest.raises(InputError, match="system directory|device"):
        cache.cache_dir()


def test_the_environment_sets_the_default_policy(monkeypatch):
    monkeypatch.setenv(compiled.COMPILE_ENV, "always")
    assert compiled.default_policy() == "always"
    monkeypatch.setenv(compiled.COMPILE_ENV, "bogus")
    assert compiled.default_policy() == "auto"


def test_ctrl_c_during_compilation_kills_the_whole_compiler(fresh_cache, tmp_path,
                                                            monkeypatch):
    """The compiler's own children (cc1, as) die with it, and nothing is left behind."""
    import signal
    import threading

    from rollerblader_ocp.core import interrupts
    from rollerblader_ocp.core.errors import Interrupted

    pid_file = tmp_path / "grandchild.pid"
    fake = tmp_path / "fakecc"
    fake.write_text(f"#!/bin/sh\nsleep 60 &\necho $! > {pid_file}\nwait\n")
    fake.chmod(0o755)
    monkeypatch.setattr(compiled, "compiler", lambda *_: fake_route(fake))
    cwd = os.getcwd()
    timer = threading.Timer(1.5, os.kill, (os.getpid(), signal.SIGINT))
    start = time.perf_counter()
    with pytest.raises(Interrupted), interrupts.trapped():
        timer.start()
        MultipleShooting(N, 2, 1, Evaluation("always")).build(unicycle())
    assert time.perf_counter() - start < 20
    assert os.getcwd() == cwd
    grandchild = int(pid_file.read_text())
    time.sleep(0.2)
    assert not os.path.exists(f"/proc/{grandchild}") or "Z" in open(
        f"/proc/{grandchild}/stat").read().split()[2]
    assert not list(fresh_cache.glob("*.so")) and not list(fresh_cache.glob(".tmp-*"))
    lock = next(fresh_cache.glob("*.lock"))
    with open(lock, "a") as fh:  # released
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)


def key_of(ocp) -> str:
    nlp = MultipleShooting(N, 2, 1).build(ocp)
    return Evaluation("auto").key(nlp.nlp, nlp.opts["ipopt"])


def test_a_truncated_library_is_never_loaded(fresh_cache):
    """Loading a truncated library would kill the process (SIGBUS): its manifest catches it."""
    solved(unicycle(), "always")
    key = key_of(unicycle())
    library = fresh_cache / f"{key}.so"
    assert cache.library(key) == library
    size = library.stat().st_size
    os.truncate(library, size // 2)
    assert cache.library(key) is None
    nlp, res = solved(unicycle(), "always")  # compiled again, whole
    assert nlp.evaluated.startswith("compiled now") and res.success
    assert library.stat().st_size == size and cache.library(key) == library


@pytest.mark.parametrize("suffix", [".seen", ".lock", ".failed", ".json"])
def test_a_fifo_in_the_cache_never_blocks(fresh_cache, suffix):
    key = key_of(unicycle())
    fresh_cache.mkdir()
    os.mkfifo(fresh_cache / f"{key}{suffix}")
    start = time.perf_counter()
    for policy in ("auto", "auto", "always"):
        try:
            nlp, res = solved(unicycle(), policy)
            assert res.success
        except ComputationError as exc:  # always, with the lock a FIFO: one clear reason
            assert suffix == ".lock" and "not a regular file" in str(exc)
    assert time.perf_counter() - start < 60


def test_a_directory_in_place_of_the_library_is_a_computation_failure(fresh_cache):
    key = key_of(unicycle())
    (fresh_cache / f"{key}.so").mkdir(parents=True)
    solved(unicycle(), "auto")
    nlp, res = solved(unicycle(), "auto")  # compiles, cannot install: goes on
    assert nlp.evaluated.startswith("virtual machine (cannot install") and res.success
    with pytest.raises(ComputationError, match="cannot install the library"):
        solved(unicycle(), "always")
    assert (fresh_cache / f"{key}.so").is_dir()  # not the tool's to delete


def test_a_failed_compilation_is_retried_only_after_the_stated_builds(fresh_cache,
                                                                      monkeypatch):
    bad = Evaluation("auto", ("-fno-such-flag-anywhere",))
    nlp = MultipleShooting(N, 2, 1, bad).build(unicycle())
    assert nlp.evaluated.startswith("virtual machine (the compiler failed")
    key = bad.key(nlp.nlp, nlp.opts["ipopt"])
    assert cache.failure(key)["environment"] == bad.environment()
    real = compiled.compiler(bad.flags)
    monkeypatch.setattr(compiled, "compiler", lambda *_: real)
    calls = []
    monkeypatch.setattr(compiled, "_run_compiler", lambda *a: calls.append(a) or ("no again", True))
    for runs in range(1, compiled.RETRY_AFTER_BUILDS):
        again = MultipleShooting(N, 2, 1, bad).build(unicycle())
        assert again.evaluated.startswith(
            "virtual machine (compiling failed before in this environment: the compiler")
        assert f"after {compiled.RETRY_AFTER_BUILDS - runs} more builds" in again.evaluated
        assert cache.failure(key)["runs"] == runs and not calls
    MultipleShooting(N, 2, 1, bad).build(unicycle())  # the 10th build tries again
    assert len(calls) == 1 and cache.failure(key) == {
        "why": "no again", "environment": bad.environment(), "runs": 0}


def test_the_inherited_address_space_limit_is_respected(monkeypatch):
    """Issue 23: under `ulimit -v 3000000` the wrapper asked for 60 % of the memory, more
    than the hard limit: the shell failed (exit 97) and the NLP was marked failed forever."""
    import resource

    limit = 3_000_000 * 1024
    monkeypatch.setattr(resource, "getrlimit", lambda _which: (limit, limit))
    assert compiled.inherited_memory_kb() == 3_000_000
    assert compiled.compile_memory_kb() == 3_000_000
    monkeypatch.setattr(resource, "getrlimit", lambda _which: (2_000_000 * 1024,
                                                               resource.RLIM_INFINITY))
    assert compiled.compile_memory_kb() == 2_000_000  # the soft limit, if that is smaller
    monkeypatch.setattr(resource, "getrlimit", lambda _which: (resource.RLIM_INFINITY,) * 2)
    assert compiled.inherited_memory_kb() is None
    assert compiled.compile_memory_kb() > 3_000_000  # this machine's share (24 GB: 14 GB)


@pytest.mark.parametrize(("change", "changed"), [
    ({}, False),
    ({"memory_limit_kb": 2_000_000}, False),  # lower: it fails again
    ({"memory_limit_kb": 4_000_000}, True),  # the limit lifted
    ({"timeout_s": 3600.0}, True),
    ({"compiler": "tcc version 0.9.27"}, True),
    ({"flags": "-O1"}, True),
    ({"casadi": "9.9.9"}, True),
    ({"rollerblader_ocp": "9.9"}, True),
])
def test_environment_changed(change, changed):
    before = {"compiler": "gcc (Debian 12.2.0-14) 12.2.0", "flags": "-O0",
              "memory_limit_kb": 3_000_000, "timeout_s": 1800.0, "casadi": "3.6.7",
              "rollerblader_ocp": "0.1.0"}
    assert compiled.environment_changed(before, {**before, **change}) is changed
    assert compiled.environment_changed({}, before)  # a note of an older version: unknown


HUNGRY = "#!/bin/sh\n{python} -c 'bytearray(3500 * 2**20)' 2>/dev/null || {{ echo " \
         "'fakecc: out of memory allocating 3670016000 bytes' >&2; exit 1; }}\nexec {cc} \"$@\"\n"

def child_env(fresh_cache) -> dict:
    """A child interpreter's environment: the fresh cache, and this directory importable
    (the child imports this module's helpers)."""
    path = os.pathsep.join(p for p in (os.path.dirname(__file__), os.environ.get("PYTHONPATH"))
                           if p)
    return {**os.environ, cache.CACHE_ENV: str(fresh_cache), "PYTHONPATH": path}


UNDER_A_LIMIT = (
    "import sys\n"
    "from rollerblader_ocp.ocp import compiled\n"
    "compiled.compiler = lambda *_: compiled.Route('fake', {fake!r}, 'fake cc', (), True)\n"
    "from rollerblader_ocp.ocp import compiled\n"
    "compiled.CHEAP = frozenset()  # a slow compiler: the bad library is only discarded\n"
    "from test_compiled import solved, unicycle\n"
    "nlp, res = solved(unicycle(), 'auto')\n"
    "print(compiled.compile_memory_kb())\n"
    "print(nlp.evaluated)\n")


def limited(kb: int):
    import resource

    return lambda: resource.setrlimit(resource.RLIMIT_AS, (kb * 1024, kb * 1024))


def test_under_ulimit_v_the_compiler_says_why_and_compiles_once_it_is_lifted(
        fresh_cache, tmp_path, monkeypatch):
    """A compiler that needs 3.5 GB fails under `ulimit -v 3000000` with its own message and
    the limit; the solve goes on in the virtual machine. Without the limit the next build
    compiles (the limit rose: the remembered failure is not the NLP's)."""
    fake = tmp_path / "hungrycc"
    fake.write_text(HUNGRY.format(python=sys.executable, cc=compiled.compiler().path))
    fake.chmod(0o755)
    code = UNDER_A_LIMIT.format(fake=str(fake))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, preexec_fn=limited(3_000_000),
                         env=child_env(fresh_cache))
    assert out.returncode == 0, out.stderr[-800:]
    limit, evaluated = out.stdout.strip().splitlines()[-2:]
    assert limit == "3000000"
    assert evaluated == ("virtual machine (the compiler failed (exit 1): fakecc: out of memory "
                         "allocating 3670016000 bytes (under an address-space limit of 2929 "
                         "MiB, ulimit -v))")
    monkeypatch.setattr(compiled, "compiler", lambda *_: fake_route(fake))
    nlp, res = solved(unicycle(), "auto")  # no limit now: compiled at once, same numbers
    assert nlp.evaluated.startswith("compiled now") and res.success
    assert not list(fresh_cache.glob("*.failed")) and len(list(fresh_cache.glob("*.so"))) == 1


def test_under_ulimit_v_the_real_compiler_compiles(fresh_cache):
    """The wrapper's own limit no longer exceeds a hard one: the real compiler runs."""
    code = SOLVE_IN_A_CHILD.format().replace(
        "'auto')", "'always')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, preexec_fn=limited(3_000_000),
                         env=child_env(fresh_cache))
    assert out.returncode == 0, out.stderr[-800:]
    evaluated, success = out.stdout.strip().splitlines()[-2:]
    assert evaluated.startswith("compiled now") and success == "True"
    nlp, _ = solved(unicycle(), "auto")  # without the limit, the library is loaded
    assert nlp.evaluated.startswith("compiled (")


def test_a_cache_that_cannot_be_written_falls_back_with_the_reason(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    monkeypatch.setenv(cache.CACHE_ENV, str(blocker))
    nlp, res = solved(unicycle(), "auto")
    assert nlp.evaluated.startswith(f"virtual machine (the cache {blocker} is not writable")
    assert res.success
    monkeypatch.setattr(compiled, "CHEAP", frozenset())  # a slow compiler counts first
    solved(unicycle(), "auto")
    nlp, res = solved(unicycle(), "auto")  # the counter cannot be kept either: never hot
    assert nlp.evaluated == "virtual machine (the cache cannot be written)" and res.success
    with pytest.raises(ComputationError, match="is not writable"):
        solved(unicycle(), "always")
    assert blocker.read_text() == "not a directory"


def test_the_compiler_runs_under_a_memory_limit(fresh_cache, monkeypatch):
    """gcc at -O1 on a large NLP grew past 20 GB and was OOM-killed; under the limit it fails
    with its own message and auto goes on in the virtual machine."""
    monkeypatch.setattr(compiled, "compile_memory_kb", lambda: 4 * 1024)  # 4 MB: too little
    nlp, res = solved(unicycle(), "auto")
    assert nlp.evaluated.startswith("virtual machine (the compiler failed") and res.success
    assert not list(fresh_cache.glob("*.so"))


def test_the_memory_limit_is_a_share_of_the_machine():
    total_kb = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 1024
    assert compiled.compile_memory_kb() == pytest.approx(
        max(1 << 20, total_kb * compiled.COMPILE_MEMORY_SHARE), rel=1e-6)


def forge_truncation(library, size: int) -> None:
    """Truncate a cached library to ``size`` bytes and rewrite its manifest to match."""
    import hashlib
    import json

    os.truncate(library, size)
    data = library.read_bytes()
    manifest = library.with_suffix(".json")
    forged = json.loads(manifest.read_text())
    forged.update(size=len(data), sha256=hashlib.sha256(data).hexdigest())
    manifest.write_text(json.dumps(forged))


SOLVE_IN_A_CHILD = (
    "import sys\n"
    "from rollerblader_ocp.ocp import compiled\n"
    "compiled.CHEAP = frozenset()  # a slow compiler: the bad library is only discarded\n"
    "from test_compiled import solved, unicycle\n"
    "nlp, res = solved(unicycle(), 'auto')\n"
    "print(nlp.evaluated)\n"
    "print(res.success)\n")


@pytest.mark.parametrize("cut", ["4 KiB", "half", "90 %"])
def test_a_truncated_library_with_a_forged_manifest_does_not_crash_the_solve(fresh_cache,
                                                                                cut):
    """Issue 28: a library truncated with its manifest rewritten to match killed the solve
    with SIGBUS (exit 135). The bytes loaded are a private copy checked as a whole ELF
    file; the library is discarded, the solve goes on in the virtual machine and says why."""
    solved(unicycle(), "always")
    library = fresh_cache / f"{key_of(unicycle())}.so"
    size = library.stat().st_size
    forge_truncation(library, {"4 KiB": 4096, "half": size // 2, "90 %": size * 9 // 10}[cut])
    code = SOLVE_IN_A_CHILD.format()
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, env=child_env(fresh_cache))
    assert out.returncode == 0, (out.returncode, out.stderr[-500:])
    evaluated, success = out.stdout.strip().splitlines()[-2:]
    assert evaluated.startswith("virtual machine (the cached library is cut short")
    assert evaluated.endswith("; discarded)") and success == "True"
    assert not library.exists() and not list(fresh_cache.glob(".load-*"))


def test_a_library_truncated_while_loaded_does_not_crash_the_process(fresh_cache):
    """The loader maps a private copy, so truncating the cached file under a running solve
    (and forging its manifest) cannot fault the pages it runs."""
    code = (
        "import os, sys\n"
        "from test_compiled import solved, unicycle, key_of, forge_truncation, fresh_cache\n"
        "from pathlib import Path\n"
        "import numpy as np\n"
        "nlp, res = solved(unicycle(), 'always')\n"
        f"library = Path({str(fresh_cache)!r}) / (key_of(unicycle()) + '.so')\n"
        "forge_truncation(library, 4096)\n"
        "again = nlp.solve(np.full((21, 3), 0.01), np.full((20, 2), 0.1))\n"
        "print(nlp.evaluated.split(' (')[0], again.cost == res.cost)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, env=child_env(fresh_cache))
    assert out.returncode == 0, (out.returncode, out.stderr[-500:])
    assert out.stdout.strip().splitlines()[-1] == "compiled now True"


def test_a_failed_note_with_terminal_escapes_reaches_evaluation_sanitised(fresh_cache):
    """Issue 28: a cache `.failed` note with escapes reached the solve's `evaluation`."""
    import json

    key = key_of(unicycle())
    fresh_cache.mkdir()
    (fresh_cache / f"{key}.failed").write_text(json.dumps({
        "why": "gcc\x1b[2J\x1b]0;owned\x07\rdied\nhere\n",
        "environment": Evaluation("auto").environment(), "runs": 0}))
    nlp = MultipleShooting(N, 2, 1, Evaluation("auto")).build(unicycle())
    assert nlp.evaluated.isprintable()
    assert nlp.evaluated.startswith("virtual machine (compiling failed before in this "
                                    "environment: gcc?[2J?]0;owned? died here; tried again "
                                    "after 9 more builds")


def test_an_old_plain_failure_note_is_tried_again(fresh_cache):
    """A note without its environment (written before issue 23) may have been the machine's
    fault: the next build compiles."""
    key = key_of(unicycle())
    fresh_cache.mkdir()
    (fresh_cache / f"{key}.failed").write_text("the compiler failed (exit 97): ulimit\n")
    assert cache.failure(key) == {"why": "the compiler failed (exit 97): ulimit",
                                  "environment": {}, "runs": 0}
    nlp, _ = solved(unicycle(), "auto")
    assert nlp.evaluated.startswith("compiled now")


def test_a_slow_compiler_builds_in_the_background_for_the_next_run(fresh_cache, monkeypatch):
    """Issue 23: the run that compiles with a slow compiler is not slower than the first; it
    solves in the virtual machine while a builder of its own compiles for the next run."""
    from rollerblader_ocp.core import interrupts
    from rollerblader_ocp.ocp import background

    monkeypatch.setattr(compiled, "CHEAP", frozenset())
    route = compiled.compiler()
    _, vm = solved(unicycle(), "never")
    with interrupts.trapped():
        first, res = solved(unicycle(), "auto")
        assert first.evaluated.startswith(
            f"virtual machine (compiling with {route.label} in the background for the next "
            "run, process ")
        assert res.cost == vm.cost  # this run is the virtual machine's
        assert background.wait(120)
    second, again = solved(unicycle(), "auto")
    assert second.evaluated.startswith("compiled (")
    assert again.cost == pytest.approx(vm.cost, rel=1e-13)
    assert len(list(fresh_cache.glob("*.so"))) == 1 and not list(fresh_cache.glob(".tmp-*"))


def test_ctrl_c_stops_the_background_builder_and_leaves_nothing(fresh_cache, tmp_path,
                                                                monkeypatch):
    """The builder is in a process group of its own (the terminal's Ctrl-C does not reach it):
    the run's handler stops it, its compiler and the compiler's children, and its scratch
    directory goes. A run while it compiles does not wait for it."""
    import signal

    from rollerblader_ocp.core import interrupts
    from rollerblader_ocp.core.errors import Interrupted
    from rollerblader_ocp.ocp import background

    pid_file = tmp_path / "grandchild.pid"
    fake = tmp_path / "slowcc"
    fake.write_text(f"#!/bin/sh\nsleep 60 &\necho $! > {pid_file}\nwait\n")
    fake.chmod(0o755)
    monkeypatch.setattr(compiled, "compiler",
                        lambda *_: compiled.Route("slow", str(fake), "slow cc", (), False))
    with pytest.raises(Interrupted), interrupts.trapped():
        first, _ = solved(unicycle(), "auto")
        builder = background.running()[0]
        assert first.evaluated.endswith(f"in the background for the next run, process {builder})")
        deadline = time.monotonic() + 30
        while not pid_file.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert os.getpgid(builder) == builder != os.getpgid(0)  # a group of its own
        second, res = solved(unicycle(), "auto")
        assert second.evaluated == "virtual machine (another process is compiling it)"
        assert res.success
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5)  # the handler raises at once
    assert background.running() == []
    grandchild = int(pid_file.read_text())
    for pid in (builder, grandchild):
        assert not os.path.exists(f"/proc/{pid}") or "Z" in open(
            f"/proc/{pid}/stat").read().split()[2]
    assert not list(fresh_cache.glob("*.so")) and not list(fresh_cache.glob(".tmp-*"))
    assert not cache.locked(key_of(unicycle()))


def test_the_environment_orders_the_compilers(monkeypatch):
    monkeypatch.setattr(compiled, "CHEAP", frozenset({"tcc"}))
    monkeypatch.setattr(compiled, "installed", lambda name: (f"/usr/bin/{name}", f"{name} 1"))
    assert compiled.compiler().label == "tcc" and compiled.compiler().cheap
    monkeypatch.setenv(compiled.CC_ENV, "gcc, clang")
    assert compiled.compiler() == compiled.Route("gcc", "/usr/bin/gcc", "gcc 1", ("-O0",))
    assert compiled.compiler(("-O1",)).label == "gcc -O1"
    monkeypatch.setenv(compiled.CC_ENV, "tcc")
    assert compiled.compiler(("-O1",)) is None  # tcc ignores GCC's flags: not a route for them
    monkeypatch.setenv(compiled.CC_ENV, "nonesuch")
    assert compiled.compiler() is None


CLI = "import sys; from rollerblader_ocp.cli import main; sys.exit(main())"


def cli_solve(out, cache_dir, limit_kb: int | None = None) -> str:
    """``solve forward_gait`` (its gait guess only: the same NLP) in a fresh process, under
    ``ulimit -v limit_kb`` if given; its ``evaluation``."""
    import json

    env = {**os.environ, cache.CACHE_ENV: str(cache_dir), compiled.COMPILE_ENV: "auto"}
    proc = subprocess.run(
        [sys.executable, "-c", CLI, "solve", "forward_gait", "--set",
         'guess.candidates=["gait:paper_forward"]', "--out", str(out), "--force", "--quiet",
         "--no-animation"], capture_output=True, text=True, timeout=900, env=env,
        preexec_fn=limited(limit_kb) if limit_kb else None)
    assert proc.returncode == 0, proc.stderr[-800:]
    return json.loads((out / "solution.json").read_text())["evaluation"]


def held(lock) -> bool:
    with open(lock, "a") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return True
    return False


def builders_done(cache_dir, timeout: float = 900.0) -> None:
    """Wait until no background builder holds a lock of ``cache_dir``."""
    deadline = time.monotonic() + timeout
    while any(held(lock) for lock in cache_dir.glob("*.lock")):
        assert time.monotonic() < deadline, "a background build did not end"
        time.sleep(0.5)


@pytest.mark.slow
def test_a_solve_under_ulimit_v_compiles_or_says_why_and_later_compiles(tmp_path):
    """Issue 23: under `ulimit -v 3000000` the wrapper's own ulimit failed (exit 97) and the
    NLP was marked failed forever. Now it compiles (tcc: 43 MB) or says why (gcc -O0 needs
    3 GB), and a later run without the limit compiles normally."""
    store = tmp_path / "cache"
    first = cli_solve(tmp_path / "a", store, 3_000_000)
    builders_done(store)
    if first.startswith("compiled now"):  # a cheap compiler: nothing more to do
        assert cli_solve(tmp_path / "b", store).startswith("compiled (")
        return
    assert "in the background for the next run" in first, first
    second = cli_solve(tmp_path / "b", store, 3_000_000)
    assert second.startswith("compiled (") or (
        "compiling failed before in this environment" in second
        and "(under an address-space limit of 2929 MiB, ulimit -v)" in second), second
    third = cli_solve(tmp_path / "c", store)  # without the limit
    assert third.startswith("compiled (") or "in the background for the next run" in third
    builders_done(store)
    assert cli_solve(tmp_path / "d", store).startswith("compiled (")
