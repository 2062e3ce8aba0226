"""SIGINT and SIGTERM: in-process semantics and a real interrupted solve."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import Interrupted
from rollerblader_ocp.files.writer import atomic_directory

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_raises_interrupted_with_its_exit_code(signum, code):
    before = signal.getsignal(signum)
    with pytest.raises(Interrupted) as info, interrupts.trapped():
        os.kill(os.getpid(), signum)
        time.sleep(1.0)  # the handler runs at the next bytecode
    assert info.value.exit_code == code
    assert signal.getsignal(signum) is before  # the previous handler is restored


def test_deferred_and_native_sections_raise_only_at_their_end():
    order = []
    with pytest.raises(Interrupted), interrupts.trapped():
        with interrupts.deferred():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.2)
            order.append("commit finished")
        order.append("not reached")
    assert order == ["commit finished"]
    with pytest.raises(Interrupted), interrupts.trapped():
        with interrupts.native():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.2)
            assert interrupts.requested()
            order.append("native call returned")
    assert order[-1] == "native call returned"


def _solve(out: Path, tmp_path: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "rollerblader_ocp.cli", "solve",
         str(ROOT / "problems" / "forward_gait.toml"), "--out", str(out), "--no-animation"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path)


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_ipopt_stops_the_solve_and_keeps_the_previous_result(
        tmp_path, signum, code):
    out = tmp_path / "res"
    out.mkdir()
    (out / "solution.json").write_text('{"previous": true}')
    (out / "trajectory.csv").write_text("t\n")
    proc = _solve(out, tmp_path)
    for line in proc.stderr:  # wait until Ipopt runs
        if "solving from guess" in line:
            break
    time.sleep(0.5)
    start = time.perf_counter()
    proc.send_signal(signum)
    rest = proc.stderr.read()
    assert proc.wait(timeout=30) == code
    assert time.perf_counter() - start < 10.0
    assert rest.strip().splitlines()[-1] == "rollerblader-ocp: interrupted; nothing written"
    assert "Traceback" not in rest
    assert (out / "solution.json").read_text() == '{"previous": true}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no temporary left


def test_an_error_raised_after_a_signal_is_the_interruption():
    # CasADi polls for signals inside its long evaluations and reports the handler's
    # exception as a RuntimeError of its own; once a signal arrived, that is the interruption
    with pytest.raises(Interrupted) as info, interrupts.trapped():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)
        except Interrupted:
            raise RuntimeError("Error in Function::call for 'sweep': KeyboardInterrupt") \
                from None
    assert info.value.exit_code == 130
    with pytest.raises(RuntimeError), interrupts.trapped():  # no signal: the error itself
        raise RuntimeError("a real failure")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_inside_a_long_casadi_sweep_exits_as_interrupted(tmp_path, signum):
    # a driven simulation is one long CasADi call (the Gauss-Legendre sweep)
    proc = subprocess.Popen(
        [sys.executable, "-m", "rollerblader_ocp.cli", "simulate", "paper_forward",
         "--duration", "150", "--out", str(tmp_path / "res")],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    time.sleep(4.0)  # well inside the sweep (150 000 steps take about 10 s)
    proc.send_signal(signum)
    err = proc.stderr.read()
    assert proc.wait(timeout=60) == 128 + signum
    assert err.strip() == "rollerblader-ocp: interrupted; nothing written"
    assert not (tmp_path / "res").exists()


def _listing(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def test_a_swallowed_signal_is_not_swallowed_and_never_reaches_the_commit(tmp_path):
    # a library's catch-all (matplotlib's optional imports have one) cannot eat the signal
    target = tmp_path / "res"
    target.mkdir()
    (target / "solution.json").write_text("previous")
    went_on = []
    with pytest.raises(Interrupted), interrupts.trapped():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)
        except Exception:  # noqa: BLE001 - what a careless library does
            went_on.append(True)
    assert went_on == []
    # one that catches everything: the pending signal stops the run before its commit
    with pytest.raises(Interrupted), interrupts.trapped():
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1.0)
        except BaseException:  # noqa: BLE001
            went_on.append(True)
        with atomic_directory(target) as tmp:
            (tmp / "solution.json").write_text("new")
    assert went_on == [True]
    assert (target / "solution.json").read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


def _simulate(out: Path, cwd: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "rollerblader_ocp.cli", "simulate", "snakeboard_drive",
         "--out", str(out), *extra],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=cwd)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_interrupting_a_described_robot_simulation_keeps_the_previous_result(tmp_path, signum):
    # issue 27: the previous result differs from what the run would write, so any
    # replacement shows; the signal arrives at several instants across the whole run
    out = tmp_path / "res"
    start = time.perf_counter()
    assert _simulate(out, ROOT, "--duration", "2").wait(timeout=120) == 0
    full = time.perf_counter() - start
    before = _listing(out)
    interrupted = 0
    for fraction in (0.3, 0.6, 0.8, 0.9, 0.97):
        proc = _simulate(out, ROOT)
        time.sleep(fraction * full)
        proc.send_signal(signum)
        err = proc.stderr.read()
        code = proc.wait(timeout=120)
        assert "Traceback" not in err
        assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp-")]
        if code == 0:  # it finished first: put the previous result back and go on
            assert _simulate(out, ROOT, "--duration", "2").wait(timeout=120) == 0
            assert _listing(out) == before
            continue
        assert code in (128 + signum, -signum), err  # -signum: before the handlers existed
        if code == 128 + signum:
            assert err.strip().splitlines()[-1] == \
                "rollerblader-ocp: interrupted; nothing written"
        assert _listing(out) == before, f"previous result changed at {fraction:.2f} of the run"
        interrupted += 1
    assert interrupted >= 2  # under a varying load a later instant may come after the end


def test_a_signal_after_the_result_is_committed_no_longer_interrupts(tmp_path, monkeypatch):
    # exit 130/143 promises "nothing written": once the result is in place (or while it is
    # being put there), the run has finished and a signal cannot make it say otherwise
    target = tmp_path / "res"
    with interrupts.trapped():
        with atomic_directory(target, final=True) as tmp:
            (tmp / "solution.json").write_text("new")
        assert interrupts.finished()
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.2)
    from rollerblader_ocp.files import writer

    commit = writer._commit

    def signalled_commit(tmp, target):
        os.kill(os.getpid(), signal.SIGINT)  # during the commit (deferred)
        time.sleep(0.2)
        commit(tmp, target)

    monkeypatch.setattr(writer, "_commit", signalled_commit)
    with interrupts.trapped():
        with atomic_directory(target, final=True) as tmp:
            (tmp / "solution.json").write_text("newer")
    assert (target / "solution.json").read_text() == "newer"
    assert not interrupts.finished()  # the next run starts afresh
    # a commit that is not the run's result (a cache entry, a sweep's table) does not
    with pytest.raises(Interrupted), interrupts.trapped():
        with atomic_directory(tmp_path / "cache"):
            pass
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1.0)


def test_a_sweep_point_committed_does_not_finish_the_sweep(tmp_path):
    with pytest.raises(Interrupted), interrupts.trapped(), interrupts.incremental():
        with atomic_directory(tmp_path / "p0000", final=True) as tmp:
            (tmp / "solution.json").write_text("point")
        assert not interrupts.finished()
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(1.0)


def test_an_inner_trapped_block_keeps_a_signal_the_outer_one_received(tmp_path):
    # the command line traps around each command's own trapped(): a signal some library
    # swallowed during start-up must still stop the run before its commit
    target = tmp_path / "res"
    target.mkdir()
    (target / "solution.json").write_text("previous")
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(Interrupted), interrupts.trapped():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)
        except BaseException:  # noqa: BLE001 - a careless library during start-up
            pass
        with interrupts.trapped():
            assert signal.getsignal(signal.SIGINT) is not before
            with atomic_directory(target, final=True) as tmp:
                (tmp / "solution.json").write_text("new")
    assert (target / "solution.json").read_text() == "previous"
    assert signal.getsignal(signal.SIGINT) is before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


def test_ctrl_c_stops_a_solve_and_its_background_compiler_leaving_nothing(tmp_path):
    """Issue 23: with a slow compiler, ``auto`` compiles in a builder of its own process group
    while the solve runs in the virtual machine. Ctrl-C stops the solve and the builder with
    its compiler's children: the previous result stays, the cache keeps no scratch, no lock."""
    bin_dir, cache_dir = tmp_path / "bin", tmp_path / "cache"
    bin_dir.mkdir()
    pid_file = tmp_path / "compiler-child.pid"
    fake = bin_dir / "gcc"  # answers --version, then compiles for a minute
    fake.write_text('#!/bin/sh\n[ "$1" = --version ] && { echo "slow gcc 1"; exit 0; }\n'
                    f"sleep 60 &\necho $! > {pid_file}\nwait\n")
    fake.chmod(0o755)
    out = tmp_path / "res"
    out.mkdir()
    (out / "solution.json").write_text('{"previous": true}')
    env = {**os.environ, "PATH": f"{bin_dir}:{os.environ['PATH']}", "ROLLERBLADER_CC": "gcc",
           "ROLLERBLADER_COMPILE": "auto", "ROLLERBLADER_CACHE": str(cache_dir)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "rollerblader_ocp.cli", "solve",
         str(ROOT / "problems" / "forward_gait.toml"), "--out", str(out), "--no-animation"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=env)
    for line in proc.stderr:  # Ipopt runs in the virtual machine, the builder compiles
        if "solving from guess" in line:
            break
    deadline = time.monotonic() + 60
    while not pid_file.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    grandchild = int(pid_file.read_text())
    assert os.getpgid(grandchild) != os.getpgid(proc.pid)  # not in the terminal's group
    proc.send_signal(signal.SIGINT)
    rest = proc.stderr.read()
    assert proc.wait(timeout=30) == 130
    assert rest.strip().splitlines()[-1] == "rollerblader-ocp: interrupted; nothing written"
    time.sleep(0.2)
    assert not os.path.exists(f"/proc/{grandchild}") or "Z" in open(
        f"/proc/{grandchild}/stat").read().split()[2]
    assert (out / "solution.json").read_text() == '{"previous": true}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bin", "cache",
                                                          "compiler-child.pid", "res"]
    assert not [p for p in cache_dir.iterdir() if p.name.startswith(".")]  # no scratch
    assert not list(cache_dir.glob("*.so")) and not list(cache_dir.glob("*.failed"))


@pytest.mark.parametrize("what", ["file", "directory"])
def test_a_signal_while_the_temporary_is_made_leaves_none(tmp_path, monkeypatch, what):
    # the interrupt campaign (issue 28): controllability left a .tmp-report.md-* file once;
    # a signal inside mkstemp / mkdtemp (the file made, its name not yet returned) landed
    # before the cleanup's try block
    import tempfile

    from rollerblader_ocp.files.writer import write_text_atomic

    name = "mkstemp" if what == "file" else "mkdtemp"
    real = getattr(tempfile, name)

    def made_then_signalled(*args, **kwargs):
        made = real(*args, **kwargs)
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.5)  # the handler runs here, at the next bytecode
        return made

    monkeypatch.setattr(tempfile, name, made_then_signalled)
    with pytest.raises(Interrupted), interrupts.trapped():
        if what == "file":
            write_text_atomic(tmp_path / "report.md", "text", final=True)
        else:
            with atomic_directory(tmp_path / "result") as d:
                (d / "a.txt").write_text("a")
    assert list(tmp_path.iterdir()) == []
