"""Issue 27: SIGINT and SIGTERM at several instants of every command and route.

Each case writes a previous result that differs from what the interrupted run would
write, times one uninterrupted run, then sends the signal at fractions of that time
(start-up, inside the numerics, while writing) and checks: exit 130/143 (or the run
finished first: the previous result is put back and the next instant tried), the previous
result byte-identical, no ``.tmp-*`` left anywhere below the test's directory, no process
left that the run started (found by a tag in the environment, which children inherit).
The helpers are shared with ``tests/interrupt_campaign.py`` (the hand run of the issue).
"""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TAG = "ROLLERBLADER_INTERRUPT_TAG"
DONE = "rollerblader-ocp: interrupted; nothing written"

TINY_SWEEP = """\
description = "two snakeboard points (issue 27's interrupt tests)"
base = "snakeboard_forward"
set = {{ "ocp.intervals" = 40, "guess.candidates" = ["wave"] }}
[[axis]]
key = "end.dx"
values = [0.5, {second}]
"""


# ------------------------------------------------------------------------------ helpers
def listing(target: Path) -> dict[str, bytes]:
    """Every file below ``target`` (or ``target`` itself, a file) with its bytes."""
    if target.is_file():
        return {"": target.read_bytes()}
    return {str(p.relative_to(target)): p.read_bytes()
            for p in sorted(target.rglob("*")) if p.is_file()}


def restore(target: Path, files: dict[str, bytes]) -> None:
    """Put a :func:`listing` back at ``target`` (after a run that finished first)."""
    if target.is_dir():
        shutil.rmtree(target)
    elif target.exists():
        target.unlink()
    if set(files) == {""}:
        target.write_bytes(files[""])
        return
    for name, data in files.items():
        (target / name).parent.mkdir(parents=True, exist_ok=True)
        (target / name).write_bytes(data)


def temporaries(root: Path) -> list[Path]:
    return [p for p in root.rglob(".tmp-*")]


def tagged(tag: str) -> list[int]:
    """Processes whose environment holds ``TAG=tag`` (a run's children inherit it)."""
    needle = f"{TAG}={tag}".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if needle in (entry / "environ").read_bytes().split(b"\0"):
                found.append(int(entry.name))
        except OSError:  # gone, or not ours
            continue
    return found


def leftovers(tag: str, grace: float = 3.0) -> list[int]:
    """The tagged processes still alive ``grace`` s after the run exited (then killed)."""
    deadline = time.monotonic() + grace
    while (pids := tagged(tag)) and time.monotonic() < deadline:
        time.sleep(0.1)
    for pid in pids:  # do not let one failure spoil the next case
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    return pids


_SCRIPT = Path(sys.executable).with_name("rollerblader-ocp")
PROGRAM = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "rollerblader_ocp"]
"""What a user runs: the console script (its start-up is interrupted too), else the same
entry point by ``python -m``."""


def start(args: list[str], cwd: Path, tag: str) -> subprocess.Popen:
    env = dict(os.environ, **{TAG: tag})
    env.setdefault("ROLLERBLADER_COMPILE", "never")  # no gcc in these runs
    return subprocess.Popen([*PROGRAM, *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            cwd=cwd, env=env)


def run(args: list[str], cwd: Path) -> tuple[int, float, str]:
    tick = time.perf_counter()
    proc = start(args, cwd, uuid.uuid4().hex)
    _, err = proc.communicate(timeout=300)
    return proc.returncode, time.perf_counter() - tick, err


@dataclass(frozen=True)
class Case:
    """A command over a previous result: ``{out}`` and ``{dir}`` fill the arguments."""

    name: str
    previous: tuple[str, ...]
    run: tuple[str, ...]
    out: str = "res"
    files: dict[str, str] = field(default_factory=dict)  # written to {dir} first
    check: Callable[[Path, dict[str, bytes], dict[str, bytes]], str | None] | None = None

    def args(self, which: tuple[str, ...], directory: Path) -> list[str]:
        return [a.format(out=directory / self.out, dir=directory) for a in which]


def sweep_kept(out: Path, before: dict[str, bytes], after: dict[str, bytes]) -> str | None:
    """A ``sweep --resume`` over an earlier sweep of other points: the point it keeps is
    byte-identical, each other point is the previous one or a complete new one, and
    ``sweep.csv`` is a whole table whose ``ok`` rows have their directory."""
    kept = {k: v for k, v in before.items() if k.startswith("points/p0000/")}
    if {k: after.get(k) for k in kept} != kept:
        return "the point the resumed sweep keeps changed"
    point = "points/p0001/"
    new = {k: v for k, v in after.items() if k.startswith(point)}
    old = {k: v for k, v in before.items() if k.startswith(point)}
    names = {k[len(point):] for k in new}
    if new != old and not {".rollerblader-result", "solution.json",
                           "trajectory.csv"} <= names:
        return f"a point directory is neither the previous one nor complete: {sorted(names)}"
    rows = list(csv.DictReader((out / "sweep.csv").read_text().splitlines()))
    if [r["label"] for r in rows] != ["p0000", "p0001"]:
        return "sweep.csv is not a whole table"
    for row in rows:
        if row["status"] == "ok" and not (out / "points" / row["label"] /
                                          "solution.json").is_file():
            return f"{row['label']} is ok in sweep.csv but has no solution.json"
    return None


SOLVE = ("solve", "snakeboard_forward", "--out", "{out}", "--no-animation")
SWEEP_FILES = {"old.toml": TINY_SWEEP.format(second=0.4),
               "new.toml": TINY_SWEEP.format(second=0.3)}
CASES = {c.name: c for c in (
    Case("simulate-full", ("simulate", "sleigh_coast", "--duration", "1", "--out", "{out}"),
         ("simulate", "sleigh_coast", "--out", "{out}")),
    Case("simulate-kinematic",
         ("simulate", "roller_walker_skate", "--duration", "1", "--out", "{out}"),
         ("simulate", "roller_walker_skate", "--out", "{out}")),
    Case("simulate-reduced",
         ("simulate", "snakeboard_drive", "--duration", "2", "--out", "{out}"),
         ("simulate", "snakeboard_drive", "--out", "{out}")),
    Case("solve", (*SOLVE, "--set", "ocp.intervals=20"), (*SOLVE, "--set", "ocp.intervals=40")),
    Case("sweep-serial",
         ("sweep", "{dir}/old.toml", "--serial", "--out", "{out}"),
         ("sweep", "{dir}/new.toml", "--serial", "--resume", "--out", "{out}"),
         files=SWEEP_FILES, check=sweep_kept),
    Case("sweep-dask",
         ("sweep", "{dir}/old.toml", "--serial", "--out", "{out}"),
         ("sweep", "{dir}/new.toml", "--workers", "1", "--resume", "--out", "{out}"),
         files=SWEEP_FILES, check=sweep_kept),
    Case("geometry", ("geometry", "--grid", "9", "--out", "{out}"),
         ("geometry", "--grid", "15", "--out", "{out}")),
    Case("controllability",
         ("controllability", "--degree", "3", "--out", "{out}"),
         ("controllability", "--degree", "4", "--out", "{out}"), out="report.md"),
)}


@dataclass
class Baseline:
    """A case's previous result (bytes) and the duration of one uninterrupted run."""

    before: dict[str, bytes]
    duration: float


def baseline(case: Case, directory: Path) -> Baseline:
    """Write the previous result in ``directory`` and time one uninterrupted run (into a
    scratch copy), which must write something else."""
    directory.mkdir(parents=True, exist_ok=True)
    for name, text in case.files.items():
        (directory / name).write_text(text)
    code, _, err = run(case.args(case.previous, directory), directory)
    assert code in (0, 1), err  # a solve may write a FAILED result: still a result
    out = directory / case.out
    before = listing(out)
    scratch = directory / "scratch"
    scratch.mkdir()
    for name, text in case.files.items():
        (scratch / name).write_text(text)
    restore(scratch / case.out, before)
    code, duration, err = run(case.args(case.run, scratch), scratch)
    assert code == 0, err
    assert listing(scratch / case.out) != before, "the run would write the previous result"
    shutil.rmtree(scratch)
    return Baseline(before, duration)


@dataclass
class Outcome:
    code: int
    changed: str | None  # what changed in the previous result, if anything
    temporaries: list[Path]
    children: list[int]
    stderr: str


def interrupt(case: Case, directory: Path, base: Baseline, at: float, signum: int) -> Outcome:
    """One run of ``case`` over its previous result, signalled ``at`` s after its start."""
    out = directory / case.out
    tag = uuid.uuid4().hex
    tick = time.perf_counter()
    proc = start(case.args(case.run, directory), directory, tag)
    time.sleep(max(0.0, at - (time.perf_counter() - tick)))
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=300)
    after = listing(out) if out.exists() else {}
    if proc.returncode == 0:
        changed = None
    elif case.check is not None:
        changed = case.check(out, base.before, after)
    else:
        changed = None if after == base.before else (
            "changed: " + ", ".join(sorted(k for k in set(after) | set(base.before)
                                           if after.get(k) != base.before.get(k))))
    outcome = Outcome(proc.returncode, changed, temporaries(directory), leftovers(tag), err)
    if after != base.before:  # finished first, or a sweep that went on: start again
        restore(out, base.before)
    return outcome


# -------------------------------------------------------------------------------- tests
_BASELINES: dict[str, tuple[Path, Baseline]] = {}


def _prepared(name: str, factory) -> tuple[Case, Path, Baseline]:
    case = CASES[name]
    if name not in _BASELINES:
        directory = factory.mktemp(name)
        _BASELINES[name] = directory, baseline(case, directory)
    return case, *_BASELINES[name]


SIGNALS = [(signal.SIGINT, (0.1, 0.45, 0.85)), (signal.SIGTERM, (0.25, 0.65, 0.95))]
"""Each signal at three instants, the two sets interleaved: start-up, numerics, writing."""


def _check(name: str, factory, signum: int, fractions: tuple[float, ...]) -> None:
    case, directory, base = _prepared(name, factory)
    interrupted = 0
    for fraction in fractions:
        got = interrupt(case, directory, base, fraction * base.duration, signum)
        where = f"{name}, {signal.Signals(signum).name} at {fraction:.2f} of the run"
        assert "Traceback" not in got.stderr, where
        assert got.temporaries == [], f"{where}: left {got.temporaries}"
        assert got.children == [], f"{where}: processes left {got.children}"
        if got.code == 0:
            continue
        assert got.changed is None, f"{where}: exit {got.code}, previous result {got.changed}"
        if got.code == -signum:  # before the handlers were installed: a shell's 128 + signum
            interrupted += 1
            continue
        assert got.code == 128 + signum, f"{where}: exit {got.code}\n{got.stderr}"
        assert got.stderr.strip().splitlines()[-1] == DONE, where
        assert got.changed is None, f"{where}: previous result {got.changed}"
        interrupted += 1
    # a run's duration varies with the machine's load, so a later instant may come after the
    # end (exit 0, checked above); at least one instant must interrupt it, or the test is void
    assert interrupted >= 1, f"{name}: no instant interrupted the run"


@pytest.mark.parametrize(("signum", "fractions"), SIGNALS)
@pytest.mark.parametrize("name", ["simulate-full", "simulate-kinematic", "controllability"])
def test_an_interrupted_command_keeps_the_previous_result(
        tmp_path_factory, name, signum, fractions):
    _check(name, tmp_path_factory, signum, fractions)


@pytest.mark.slow
@pytest.mark.parametrize(("signum", "fractions"), SIGNALS)
@pytest.mark.parametrize("name", ["solve", "geometry", "sweep-serial", "sweep-dask"])
def test_an_interrupted_long_command_keeps_the_previous_result(
        tmp_path_factory, name, signum, fractions):
    _check(name, tmp_path_factory, signum, fractions)
