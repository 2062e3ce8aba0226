"""Compiled NLP functions, cached on disk and shared by every solve of the same NLP.

CasADi evaluates the NLP's functions (objective, constraints, their Jacobian and the Hessian
of the Lagrangian) in its virtual machine. The same functions generated as C and compiled
run 4-5 times faster at -O0 or with tcc (docs/compiled.md). The library is kept in a cache
(:mod:`rollerblader_ocp.files.cache`) under the SHA-256 of everything that determines it:

* the NLP itself, as CasADi's serialization of ``(w, p) -> (f, g)``: the model and its
  parameters, the transcription, N, M, the objective, the path constraints. The horizon T
  is the NLP's parameter ``p``, not a constant, so every horizon shares one library;
* the CasADi version, the machine's architecture, the compiler flags given and the Hessian
  option of Ipopt. The compiler's identity is recorded in the library's manifest, not in the
  key: the routes of :data:`ROUTES` compute the same numbers, and a library stays usable on a
  machine without a compiler.

The compiler is the first installed of :data:`ROUTES` (tcc, clang -O0, gcc -O0, cc -O0;
``$ROLLERBLADER_CC`` orders and restricts them). Policies (``--compile``,
``$ROLLERBLADER_COMPILE``):

``never``
    always the virtual machine;
``always``
    use the library, compiling it now if it is not in the cache;
``auto`` (default)
    use the library if it is in the cache; else with a cheap compiler (tcc: half a second
    for the largest shipped NLP) compile it now; with a slow one solve in the virtual
    machine while a background builder (:mod:`.background`) compiles it for the next run,
    or, where no builder can be stopped by a signal, compile on the :data:`HOT_BUILDS`-th
    build. A failure is remembered with its environment and tried again when that changes
    or after :data:`RETRY_AFTER_BUILDS` builds.

Both routes evaluate the same expressions in the same order, so they return the same numbers.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import platform
import re
import resource
import shutil
import signal
import stat
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca

from rollerblader_ocp.core.errors import ComputationError, InputError, shown
from rollerblader_ocp.files import cache
from rollerblader_ocp.ocp import background

COMPILE_ENV = "ROLLERBLADER_COMPILE"
"""Environment variable with the default policy."""

POLICIES = ("auto", "always", "never")

HOT_BUILDS = 2
"""``auto`` compiles when the same NLP is built for this many times without a library."""

FLAGS: tuple[str, ...] = ()
"""No flags: the first installed compiler of :data:`ROUTES` with its own flags. Flags given
(GCC-style, such as ``("-O1",)``) choose the first of :data:`FLAGGED` instead."""

ROUTES = (("tcc", ()), ("clang", ("-O0",)), ("gcc", ("-O0",)), ("cc", ("-O0",)))
"""The default chain of compilers, the first installed one used (docs/compiled.md, measured
on ``forward_gait``'s 26 MB of C: tcc compiles it in 0.6 s with 43 MB, clang -O0 in 20 s with
1.9 GB, gcc -O0 in 43 s with 3 GB; the three libraries solve within 1-18 % of each other,
4.3-5.2x faster than the virtual machine)."""

FLAGGED = ("gcc", "clang", "cc")
"""The compilers that take GCC-style flags, in the order tried when flags are given."""

CHEAP = frozenset({"tcc"})
"""Compilers fast enough to compile before the first solve (under a second for the shipped
NLPs); ``auto`` compiles with the others in the background (:mod:`.background`)."""

_GENERATING = threading.Lock()
"""Held while the working directory is the scratch directory (one process, many threads)."""

_FLAG = re.compile(r"^-[A-Za-z0-9_=.,+-]{1,39}$")

COMPILE_MEMORY_SHARE = 0.6
"""The share of physical memory the compiler may use (address space, ``ulimit -v``; gcc
reserves more than it touches: the reduced model's NLP with M = 4 needs over 9.4 GB at
``-O0``)."""

COMPILE_TIMEOUT_S = 1800.0
"""A compilation still running after this long is stopped (then ``auto`` goes on in the
virtual machine; ``always`` fails)."""

RETRY_AFTER_BUILDS = 10
"""``auto`` compiles an NLP whose compilation failed again after this many builds of it in the
same environment (a failure may be the machine's, not the NLP's: memory taken by other work,
a load that ran it over the time limit); at once when the environment changes
(:func:`environment_changed`)."""


def default_policy() -> str:
    """``$ROLLERBLADER_COMPILE`` if it names a policy, else ``"auto"``."""
    text = os.environ.get(COMPILE_ENV, "").strip().lower()
    return text if text in POLICIES else "auto"


def evaluation_for(policy: str | None) -> Evaluation:
    """The :class:`Evaluation` of a ``--compile`` value (None: :func:`default_policy`).

    Raises
    ------
    InputError
        An unknown policy (``--compile must be one of ...``), or a ``$ROLLERBLADER_CACHE``
        that is refused, said before anything is built.
    """
    try:
        evaluation = Evaluation(default_policy() if policy is None else policy)
    except InputError as exc:
        raise InputError(f"--{exc}") from None
    if evaluation.policy != "never":
        cache.cache_dir()
        cache.size_limit_mb()
    return evaluation


@dataclass(frozen=True)
class Route:
    """One compiler and its flags.

    Attributes
    ----------
    name : str
        ``"tcc"``, ``"clang"``, ``"gcc"`` or ``"cc"``.
    path : str
        The executable.
    identity : str
        The first line of its version (recorded in the library's manifest).
    flags : tuple of str
        Its flags.
    cheap : bool
        Fast enough to compile before the first solve (:data:`CHEAP`).
    """

    name: str
    path: str
    identity: str
    flags: tuple[str, ...] = ()
    cheap: bool = False

    def command(self, source, library) -> list[str]:
        """The compiler's command line for ``source`` into the shared library ``library``."""
        return [self.path, "-pipe", "-fPIC", "-shared", "-pthread", *self.flags, str(source),
                "-o", str(library), "-lm"]

    @property
    def label(self) -> str:
        """``"tcc"``, ``"gcc -O0"``: what progress lines and ``evaluation`` say."""
        return " ".join((self.name, *self.flags))


@functools.cache
def installed(name: str) -> tuple[str, str] | None:
    """``(path, identity)`` of the compiler ``name`` on the PATH, or None."""
    path = shutil.which(name)
    if path is None:
        return None
    try:
        out = subprocess.run([path, "-v" if name == "tcc" else "--version"],
                             capture_output=True, text=True, timeout=30,
                             stdin=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return path, (out.stdout.splitlines() or [name])[0]


CC_ENV = "ROLLERBLADER_CC"
"""Environment variable: the compilers to try, in order, a comma-separated subset of the names
of :data:`ROUTES` (``gcc`` or ``clang,gcc``); unknown names are ignored."""


def compiler(flags: tuple[str, ...] = FLAGS) -> Route | None:
    """The compiler for ``flags``: without flags the first installed of :data:`ROUTES`,
    with flags the first installed of :data:`FLAGGED`, both in the order and within the names
    of ``$ROLLERBLADER_CC`` when it is set; None if there is none."""
    chain = ROUTES if not flags else tuple((name, tuple(flags)) for name in FLAGGED)
    wanted = [name.strip() for name in os.environ.get(CC_ENV, "").split(",") if name.strip()]
    if wanted:
        chain = tuple(route for name in wanted for route in chain if route[0] == name)
    for name, own in chain:
        found = installed(name)
        if found is not None:
            return Route(name, found[0], found[1], own, name in CHEAP)
    return None


@dataclass(frozen=True)
class Evaluation:
    """How an NLP's functions are evaluated: the compile policy and the compiler flags.

    Parameters
    ----------
    policy : str
        ``"auto"``, ``"always"`` or ``"never"`` (module docstring).
    flags : tuple of str
        Flags for the C compiler.

    Raises
    ------
    InputError
        An unknown policy or a flag that is not a plain ``-`` option.
    """

    policy: str = "auto"
    flags: tuple[str, ...] = FLAGS

    def __post_init__(self) -> None:
        if self.policy not in POLICIES:
            raise InputError(f"compile must be one of {', '.join(POLICIES)}, "
                             f"got {shown(self.policy)}")
        for flag in self.flags:
            if not isinstance(flag, str) or not _FLAG.match(flag):
                raise InputError(f"not a compiler flag: {shown(flag)}")

    def key(self, nlp: dict, ipopt: dict) -> str:
        """The cache key of the NLP ``{"x", "p", "f", "g"}`` solved with ``ipopt`` options."""
        digest = hashlib.sha256()
        for part in (ca.__version__, platform.machine(), " ".join(self.flags),
                     str(ipopt.get("hessian_approximation", "exact")),
                     ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]]).serialize()):
            digest.update(part.encode())
            digest.update(b"\0")
        return digest.hexdigest()

    def solver(self, name: str, nlp: dict, opts: dict, counted: bool = True,
               progress: Callable[[str], None] | None = None) -> tuple[ca.Function, str]:
        """An Ipopt ``nlpsol`` of ``nlp``, from the cached library where the policy says so.

        ``counted = False`` (a second solver of an NLP already built, with other Ipopt
        options) uses a cached library but neither counts nor compiles under ``auto``.
        ``progress`` hears a line before a compilation starts.

        Returns
        -------
        (casadi.Function, str)
            The solver, and how it evaluates (``"compiled"``, ``"compiled now (... s)"``
            or ``"virtual machine"``, with the reason).

        Raises
        ------
        ComputationError
            ``always``, and the library cannot be built or loaded.
        """
        if self.policy == "never":
            return ca.nlpsol(name, "ipopt", nlp, opts), "virtual machine"
        key = self.key(nlp, opts.get("ipopt", {}))
        solver, rejected = _load(name, opts, key)
        if solver is not None:
            return solver, f"compiled ({key[:12]})"
        vm = ca.nlpsol(name, "ipopt", nlp, opts)
        if self.policy == "auto" and (why := self._not_now(vm, key, rejected, counted)):
            return vm, f"virtual machine ({why})"
        route = compiler(self.flags)
        start = time.perf_counter()
        if progress is not None and route is not None:
            progress(f"compiling the NLP's functions once ({route.label}"
                     f"{'' if route.cheap else ', about a minute'}); later builds load them "
                     f"from {cache.cache_dir()}")
        built, why = self._compile(vm, key)
        if built is not None:
            solver, rejected = _load(name, opts, key)
            if solver is not None:
                return solver, (f"compiled now ({key[:12]}, {route.label}, "
                                f"{time.perf_counter() - start:.1f} s)")
            why = f"the library {rejected or 'did not load'}"
        if self.policy == "always":
            raise ComputationError(f"cannot compile the NLP: {why}")
        return vm, f"virtual machine ({why})"

    def _not_now(self, vm: ca.Function, key: str, rejected: str, counted: bool) -> str:
        """Why ``auto`` does not compile ``key`` before this solve, or "" (compile now).

        A cheap compiler (:data:`CHEAP`) compiles at once. Another one compiles in the
        background for the next run (:mod:`.background`) where it can, else on the
        :data:`HOT_BUILDS`-th build; either way this solve runs in the virtual machine."""
        route = compiler(self.flags)
        cheap = route is not None and route.cheap and counted
        if rejected and not cheap:  # counted: the next build compiles it again
            if counted:
                cache.sighted(key)
            return f"the cached library {rejected}; discarded"
        if before := self._remembered(key, counted):
            return before
        if not counted:
            return "no library yet"
        if route is None:
            return f"no C compiler ({', '.join(name for name, _ in ROUTES)}) on the PATH"
        if cheap:
            return ""
        if background.possible():
            held, why = cache.lock(key)  # taken here, so a next run sees it at once
            if held is None:
                return why
            try:
                pid = background.start(lambda: self._compile(vm, key, held),
                                       functools.partial(cache.remove_scratch, key))
            finally:
                os.close(held)  # the builder's copy holds the lock
            if pid is not None:
                return (f"compiling with {route.label} in the background for the next run, "
                        f"process {pid}")
        builds = cache.sighted(key)
        if builds == 0:
            return "the cache cannot be written"
        if builds < HOT_BUILDS:
            return "first build of this NLP" if builds == 1 else "no library yet"
        return ""

    def environment(self) -> dict:
        """What a compilation's success may depend on besides the NLP: the compiler, its
        flags, the memory limit and the time limit it runs under, and the versions of CasADi
        and of this tool (recorded with a failure, see :meth:`_remembered`)."""
        from rollerblader_ocp import __version__

        route = compiler(self.flags)
        return {"compiler": route.identity if route else None,
                "flags": " ".join(route.flags if route else self.flags),
                "memory_limit_kb": compile_memory_kb(), "timeout_s": COMPILE_TIMEOUT_S,
                "casadi": ca.__version__, "rollerblader_ocp": __version__}

    def _remembered(self, key: str, counted: bool) -> str:
        """Why ``auto`` does not compile ``key`` now: its compilation failed before in this
        same environment, fewer than :data:`RETRY_AFTER_BUILDS` builds ago; else "" (no
        failure, or it is time to try again). A counted build counts towards the retry."""
        record = cache.failure(key)
        if record is None or environment_changed(record["environment"], self.environment()):
            return ""
        runs = record["runs"] + (1 if counted else 0)
        if runs >= RETRY_AFTER_BUILDS:
            return ""
        if counted:
            cache.record_failure(key, record["why"], record["environment"], runs)
        return (f"compiling failed before in this environment: {record['why'][:200]}; tried "
                f"again after {RETRY_AFTER_BUILDS - runs} more builds, or at once when the "
                "compiler, its flags, CasADi or the tool change or the memory or time limit "
                "rises")

    def _compile(self, vm: ca.Function, key: str, held: int | None = None):
        """Generate and compile the library of ``vm``; ``(path, "")`` or ``(None, why)``.

        ``held``: the compile lock of ``key``, already taken (a background builder's). A
        failure of the compiler is remembered with the environment it ran in
        (:meth:`_remembered`)."""
        route = compiler(self.flags)
        if route is None:
            return None, f"no C compiler ({', '.join(name for name, _ in ROUTES)}) on the PATH"
        with cache.compiling(key, held) as (scratch, why):
            if scratch is None:
                return None, why
            source, library = scratch / "nlp.c", scratch / "nlp.so"
            with _GENERATING:  # generate_dependencies writes into the working directory
                try:
                    cwd = os.getcwd()
                except OSError:
                    return None, "the working directory no longer exists"
                try:
                    os.chdir(scratch)
                    vm.generate_dependencies(source.name)
                finally:
                    os.chdir(cwd)
            failure, remember = _run_compiler(route.command(source, library), scratch)
            if failure:
                if remember:
                    cache.record_failure(key, failure, self.environment())
                return None, failure
            return cache.install(library, key, f"{route.identity} ({route.label})")


def environment_changed(before: dict, now: dict) -> bool:
    """Whether a compilation that failed in the environment ``before`` may succeed ``now``.

    An unknown environment (a note of an older version) has changed; so has any entry of it,
    except the memory and time limits, which count only when they rise (a compiler that ran
    out of memory or time under a limit fails again under a lower one).
    """
    if not before:
        return True
    for name, value in now.items():
        old = before.get(name)
        if name in ("memory_limit_kb", "timeout_s"):
            if not isinstance(old, int | float) or value > old:
                return True
        elif old != value:
            return True
    return False


def compile_memory_kb() -> int:
    """The compiler's address-space limit [KiB]: :data:`COMPILE_MEMORY_SHARE` of the physical
    memory (gcc at ``-O1`` on the reduced model's NLP with M = 4 reached 23.7 GB and was
    killed by the kernel's OOM killer), or the limit this process already runs under
    (``ulimit -v``, soft or hard) if that is smaller: the compiler cannot be given more."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (OSError, ValueError):
        total = 8 << 30
    own = max(1 << 20, int(total * COMPILE_MEMORY_SHARE) >> 10)
    inherited = inherited_memory_kb()
    return own if inherited is None else min(own, inherited)


def inherited_memory_kb() -> int | None:
    """The address-space limit of this process [KiB], the smaller of soft and hard, or None
    when there is none."""
    limits = [value for value in resource.getrlimit(resource.RLIMIT_AS)
              if value != resource.RLIM_INFINITY and value >= 0]
    return min(limits) >> 10 if limits else None


def _run_compiler(command: list[str], scratch) -> tuple[str, bool]:
    """Run the compiler in its own process group (all of it is killed if this process is
    interrupted, a background builder included, or the time runs out),
    within :func:`compile_memory_kb` of address space, temporary files in ``scratch``.

    Returns ``("", False)``, or why it failed and whether to remember that (not when the
    compiler was stopped by SIGTERM or SIGINT from outside)."""
    env = {**os.environ, "TMPDIR": str(scratch)}
    limit_kb = compile_memory_kb()
    limited = ["/bin/sh", "-c", 'ulimit -v "$1" || exit 97; shift; exec "$@"', "sh",
               str(limit_kb), *command]  # ulimit is inherited by cc1, as and ld
    try:
        proc = subprocess.Popen(limited, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                stdin=subprocess.DEVNULL, text=True, env=env,
                                start_new_session=True)
    except OSError as exc:
        return f"the compiler did not run ({exc.strerror})", True
    try:
        _, err = proc.communicate(timeout=COMPILE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        _kill(proc)
        return f"the compiler ran over {COMPILE_TIMEOUT_S:.0f} s", True
    except BaseException:
        _kill(proc)
        raise
    if proc.returncode != 0:
        lines = err.strip().splitlines() or ["no message"]
        said = next((ln for ln in lines if "error" in ln.lower()), lines[-1])
        memory = ("memory" in err.lower() or proc.returncode in (-signal.SIGKILL, 137)
                  or proc.returncode == 97)
        limit = (f" (under an address-space limit of {limit_kb >> 10} MiB, ulimit -v)"
                 if memory else "")
        stopped = proc.returncode in (-signal.SIGTERM, -signal.SIGINT)  # from outside
        return (f"the compiler failed (exit {proc.returncode}): {said.strip()[:200]}{limit}",
                not stopped)
    return "", False


def _kill(proc: subprocess.Popen) -> None:
    """Kill the compiler and everything it started (cc1, as, ld)."""
    with contextlib.suppress(OSError):
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        proc.wait(timeout=30)


def _load(name: str, opts: dict, key: str) -> tuple[ca.Function | None, str]:
    """``nlpsol`` from the cached library of ``key``: ``(solver, "")``; ``(None, "")`` if
    there is none; ``(None, why)`` if it failed a check or did not load, and then it is
    discarded.

    The library is loaded from a private copy checked against its manifest and as a whole
    ELF file (:func:`rollerblader_ocp.files.cache.private_copy`): a library truncated, even
    with its manifest rewritten to match, or changed while loaded, would kill the process
    with a bus error.
    """
    try:  # no library, or something not the tool's to delete (a directory, a FIFO)
        if not stat.S_ISREG(os.lstat(cache.cache_dir() / f"{key}.so").st_mode):
            return None, ""
    except OSError:
        return None, ""
    with cache.private_copy(key) as (copy, why):
        if copy is not None:
            try:
                solver = ca.nlpsol(name, "ipopt", str(copy), opts)
                cache.touch(key)  # used: the last to be evicted
                return solver, ""
            except RuntimeError:
                why = "did not load"
    cache.discard(key)
    return None, why


__all__ = ["CC_ENV", "CHEAP", "COMPILE_ENV", "COMPILE_MEMORY_SHARE", "COMPILE_TIMEOUT_S", "FLAGGED",
           "FLAGS", "HOT_BUILDS", "POLICIES", "RETRY_AFTER_BUILDS", "ROUTES", "Evaluation",
           "Route", "installed", "compile_memory_kb", "compiler",
           "default_policy", "environment_changed", "evaluation_for", "inherited_memory_kb"]
