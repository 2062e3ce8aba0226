"""Benchmark: one 16-point sweep run serially, on a local Dask cluster, and on a TCP cluster.

All three runs happen in one invocation on the same machine, so their ratio is meaningful on a
shared, noisy machine. The TCP cluster is a real ``dask scheduler`` and two ``dask worker``
processes started by this script and addressed over TCP, to show the ``--scheduler`` path works
end to end. The three tables must agree (costs to 1e-9, same statuses).

It also runs the serial sweep with ``continuation = true`` (each point warm-started from its
solved neighbour along the last axis) and reports total Ipopt iterations and wall time with and
without it.

Usage::

    .venv/bin/python benchmarks/sweep.py [--points-per-axis 4] [--intervals 16]
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rollerblader_ocp.app.sweep_runner import run_sweep

ROOT = Path(__file__).resolve().parent.parent

SWEEP = """
description = "benchmark sweep: forward_gait over stride and horizon"
base = "{base}"
[set]
"ocp.intervals" = {intervals}
"guess.candidates" = ["gait:paper_forward"]
"ocp.baseline" = ""
[[axis]]
key = "end.dx"
range = [0.1, 0.25, {n}]
[[axis]]
key = "ocp.horizon"
range = [0.8, 1.4, {n}]
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _table(path: Path) -> list[dict]:
    with (path / "sweep.csv").open() as fh:
        return list(csv.DictReader(fh))


def _same(a: list[dict], b: list[dict]) -> bool:
    return all(ra["status"] == rb["status"] and (
        ra["status"] != "ok" or math.isclose(float(ra["cost"]), float(rb["cost"]), rel_tol=1e-9))
        for ra, rb in zip(a, b, strict=True))


def _tcp_cluster(workers: int) -> tuple[str, list[subprocess.Popen], float]:
    """``dask scheduler`` and ``workers`` ``dask worker`` processes on this machine; the
    address, the processes and the seconds until every worker had connected."""
    import distributed

    start = time.perf_counter()
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).with_name("dask"))
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    procs += [subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--nworkers", "1",
                                "--no-dashboard"], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL) for _ in range(workers)]
    for _ in range(300):
        try:
            client = distributed.Client(address, timeout="2s")
            break
        except (OSError, TimeoutError):
            time.sleep(0.2)
    client.wait_for_workers(workers, timeout=120)
    client.close()
    return address, procs, time.perf_counter() - start


def _engines(sweep: Path, work: Path, runs, policy: str, tag: str = ""):
    """Run the sweep on each engine; return wall times and tables."""
    times, tables = {}, {}
    for label, kwargs in runs:
        out = work / f"{tag}{label.split()[0]}"
        start = time.perf_counter()
        report = run_sweep(str(sweep), out=out, force=True, compile_policy=policy, **kwargs)
        times[label] = time.perf_counter() - start
        tables[label] = _table(out)
        print(f"{tag}{label:40s} {times[label]:7.1f} s  {report.summary['solved']}/"
              f"{report.summary['points']} verified", flush=True)
    return times, tables


def _report(times: dict, tables: dict, reference: str, what: str, workers: int) -> None:
    """Speed-ups, and how much of each engine's time the points themselves took: the sum of
    the points' own wall times over the workers is what a perfect engine would take."""
    busy = {label: sum(float(r["wall_time_s"] or 0) for r in tables[label]) for label in times}
    for label in times:
        if label != reference:
            ideal = busy[label] / workers
            print(f"{what}: speed-up of {label} over {reference}: "
                  f"{times[reference] / times[label]:.2f}x; same table: "
                  f"{_same(tables[reference], tables[label])}; points took "
                  f"{busy[label] / busy[reference] - 1:+.0%} longer than serially (two "
                  f"solves at once), engine overhead {times[label] - ideal:.1f} s "
                  f"(the wall time less the points' time over {workers} workers)")


def _continuation(chained: Path, work: Path, serial: float, table: list[dict]) -> None:
    out = work / "chained"
    start = time.perf_counter()
    run_sweep(str(chained), out=out, force=True, serial=True, compile_policy="never")
    chained_time, chained_rows = time.perf_counter() - start, _table(out)
    iters = sum(int(r["iterations"] or 0) for r in table)
    iters_c = sum(int(r["iterations"] or 0) for r in chained_rows)
    warm = sum(r["warm_start"] == "true" for r in chained_rows)
    rel = [float(c["cost"]) / float(r["cost"]) - 1 for r, c in zip(table, chained_rows,
                                                                     strict=True)
           if r["status"] == c["status"] == "ok"]
    for r, c in zip(table, chained_rows, strict=True):
        if r["status"] != c["status"]:
            print(f"  {r['label']}: {r['status']} without, {c['status']} with continuation "
                  f"({c['reason'][:120]})")
    print(f"continuation (serial): {chained_time:.1f} s and {iters_c} Ipopt iterations "
          f"against {serial:.1f} s and {iters} without; {warm} of {len(chained_rows)} points "
          f"won from the warm start; costs equal to 1e-9: {_same(table, chained_rows)}; "
          f"cost ratio - 1 from {min(rel):+.2e} to {max(rel):+.2e}")


def _best(sweep: Path, work: Path, runs, rounds: int):
    """Best of ``rounds`` interleaved runs of each engine (the tables of the last round)."""
    times, tables = {}, {}
    for k in range(rounds):
        t, tab = _engines(sweep, work, runs, "never", f"round {k + 1}: ")
        for label in t:
            times[label] = min(times.get(label, float("inf")), t[label])
        tables.update(tab)
    return times, tables


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points-per-axis", type=int, default=4)
    parser.add_argument("--intervals", type=int, default=16)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=2,
                        help="interleaved rounds of serial and local Dask (best of each)")
    parser.add_argument("--no-compiled", action="store_true",
                        help="skip the runs with the compiled library")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="sweep-bench-"))
    os.environ["ROLLERBLADER_CACHE"] = str(work / "cache")  # inherited by the TCP workers
    sweep, chained = work / "bench.toml", work / "chained.toml"
    text = SWEEP.format(base=ROOT / "problems" / "forward_gait.toml",
                        intervals=args.intervals, n=args.points_per_axis)
    sweep.write_text(text)
    chained.write_text("continuation = true\n" + text)
    runs = [("serial", {"serial": True}), ("local Dask", {"workers": args.workers})]
    times, tables = _best(sweep, work, runs, args.rounds)
    address, procs, startup = _tcp_cluster(args.workers)  # only now: idle, it would load the rest
    print(f"TCP cluster up in {startup:.1f} s", flush=True)
    label = f"TCP cluster ({address})"
    try:
        t, tab = _engines(sweep, work, [(label, {"scheduler": address})], "never")
        times.update(t)
        tables.update(tab)
        if not args.no_compiled:
            start = time.perf_counter()  # the library, built once for every point
            run_sweep(str(sweep), out=work / "build", force=True, serial=True,
                      compile_policy="always")
            print(f"compiled the library (and solved the sweep once): "
                  f"{time.perf_counter() - start:.1f} s", flush=True)
            ctimes, ctables = _engines(sweep, work, runs, "auto", "compiled ")
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    print(f"TCP cluster including its start-up: {times[label] + startup:.1f} s")
    _report(times, tables, "serial", "virtual machine", args.workers)
    if not args.no_compiled:
        _report(ctimes, ctables, "serial", "compiled", args.workers)
        for name in ctimes:
            print(f"{name}: virtual machine / compiled = {times[name] / ctimes[name]:.2f}x; "
                  f"same table: {_same(tables['serial'], ctables[name])}")
    _continuation(chained, work, times["serial"], tables["serial"])
    shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
