"""Candidate guesses in forked processes: the same attempts as one after another, errors
carried back by class, a dead child named, and Ctrl-C stopping every process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rollerblader_ocp.core.errors import ComputationError, InputError
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.inputs import problem_file as io
from rollerblader_ocp.ocp import pool
from rollerblader_ocp.ocp.method import MethodSpec
from rollerblader_ocp.ocp.solve import solve

ROOT = Path(__file__).resolve().parents[1]


def test_attempts_come_back_in_order_whatever_finishes_first():
    def attempt(i: int):
        time.sleep(0.3 * (3 - i))  # the last listed finishes first
        return {"i": i, "pid": os.getpid()}

    out = pool.run_attempts(["a", "b", "c"], attempt, jobs=3)
    assert [r["i"] for r in out] == [0, 1, 2]
    assert len({r["pid"] for r in out}) == 3 and os.getpid() not in {r["pid"] for r in out}
    serial = pool.run_attempts(["a", "b", "c"], attempt, jobs=1)
    assert [r["pid"] for r in serial] == [os.getpid()] * 3


def test_errors_come_back_with_their_class():
    def input_error(i: int):
        raise InputError(f"bad guess {i}")

    def computation_error(i: int):
        raise ComputationError("Ipopt failed")

    def bug(i: int):
        return {}["missing"]

    with pytest.raises(InputError, match="bad guess 1"):
        pool.run_attempts(["a", "b"], lambda i: 1 if i == 0 else input_error(i), 2)
    with pytest.raises(ComputationError, match="Ipopt failed"):
        pool.run_attempts(["a", "b"], computation_error, 2)
    with pytest.raises(RuntimeError, match="guess 'a': KeyError"):
        pool.run_attempts(["a", "b"], bug, 2)


def test_a_child_that_dies_is_named_and_the_others_are_stopped():
    def attempt(i: int):
        if i == 0:
            os._exit(7)
        time.sleep(60)

    start = time.perf_counter()
    with pytest.raises(ComputationError, match="guess 'first': its solver process died "
                                               r"\(exit code 7\)"):
        pool.run_attempts(["first", "slow"], attempt, 2)
    assert time.perf_counter() - start < 20  # the sleeping sibling was terminated


@pytest.mark.parametrize("jobs", [0, -1, 65, 1.5, True, "2"])
def test_jobs_out_of_range_are_refused(jobs):
    with pytest.raises(InputError, match="jobs must be an integer from 1 to 64"):
        pool.resolve_jobs(jobs, 2)


def test_default_jobs_leave_the_maps_threads_their_cores():
    assert pool.resolve_jobs(8, 2) == 2  # never more than there are candidates
    assert pool.resolve_jobs(None, 5, threads=pool.available_cores() + 1) == 1
    assert 1 <= pool.resolve_jobs(None, 64, threads=1) <= pool.available_cores()


def forward(intervals: int = 10):
    source = io.resolve("forward_gait", Limits())
    problem, gaits = io.load_ocp_problem(source, Limits())
    return replace(problem, method=MethodSpec(intervals=intervals), baseline=None), gaits


def test_concurrent_candidates_find_the_serial_optimum_bit_for_bit():
    problem, gaits = forward()
    one = solve(problem, gaits, jobs=1)
    two = solve(problem, gaits, jobs=2)
    assert one.jobs == 1 and two.jobs == 2
    assert [a.guess for a in two.attempts] == [a.guess for a in one.attempts]
    for a, b in zip(one.attempts, two.attempts, strict=True):
        assert a.result.cost == b.result.cost and a.result.iterations == b.result.iterations
        np.testing.assert_array_equal(a.result.X, b.result.X)
        np.testing.assert_array_equal(a.result.U, b.result.U)
    assert two.guess == one.guess and two.ok and one.ok
    np.testing.assert_array_equal(two.fine.q, one.fine.q)  # the re-simulation came back


def test_ctrl_c_stops_the_candidates_and_writes_nothing(tmp_path):
    out = tmp_path / "fg"
    cmd = [sys.executable, "-m", "rollerblader_ocp.cli", "solve", "forward_gait", "--jobs", "2",
           "--out", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    time.sleep(6.0)  # the model is built and both candidates are running
    children = _children(proc.pid)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err == "rollerblader-ocp: interrupted; nothing written\n"
    assert not out.exists() and not list(tmp_path.glob(".tmp-*"))
    time.sleep(0.5)
    assert not [c for c in children if Path(f"/proc/{c}").exists()
                and "Z" not in Path(f"/proc/{c}/stat").read_text().split()[2]]


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(c) for c in text.split()]


@pytest.mark.parametrize("text", ["\u00b2", "\u0661\u0662", "0", "65", "x", ""])
def test_a_bad_map_threads_value_falls_back_to_two(monkeypatch, text):
    # '²' passed str.isdigit and ended every solve in an internal error (int() refuses it)
    from rollerblader_ocp.ocp.method import MAP_THREADS_ENV, map_threads

    monkeypatch.setenv(MAP_THREADS_ENV, text)
    assert map_threads() == 2
