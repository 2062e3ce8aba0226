"""Benchmark: ``rollerblader-ocp solve forward_gait`` end to end, today's code against older code.

The older code (by default commit 55bcb8e, the last one before the sweep issue) is unpacked
from git beside this checkout and run from there. Every configuration is a fresh CLI process
that does the whole job: load, build, every candidate guess, the re-simulation, the baseline,
every figure and the GIF. The runs are interleaved, ``--repeat`` rounds of:

``old``
    the older code;
``new, virtual machine``
    this code with ``--compile never``;
``new, first build``
    this code, default policy, with an empty cache (hashes the NLP, counts it, evaluates
    in the virtual machine): a user's first run;
``new, compiled``
    this code, default policy, with the library in the cache: every later run.

The compilation itself (the second run's extra cost) is measured once, before the rounds.
The script checks that every run returns the same optimum as the older code and prints
the best wall time of each configuration and its ratio to the older code.

Usage::

    .venv/bin/python benchmarks/solve_end_to_end.py [--repeat 3] [--rev 55bcb8e]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def unpack(rev: str, into: Path) -> Path:
    """The package and problems of ``rev``, extracted (no change to this checkout)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "rollerblader_ocp",
                              "problems"], capture_output=True, check=True).stdout
    into.mkdir(parents=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def run(code: Path, out: Path, env: dict, *extra: str) -> tuple[float, dict]:
    """Wall time of one whole ``solve forward_gait`` in a fresh process, and its summary."""
    cmd = [sys.executable, "-c", "import sys; from rollerblader_ocp.cli import main; "
           "sys.exit(main())", "solve", "forward_gait", "--out", str(out), "--force",
           "--quiet", *extra]
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=code, env={**env, "PYTHONPATH": str(code)},
                          capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(extra) or 'run'} failed: {proc.stderr.strip()}")
    return wall, json.loads((out / "solution.json").read_text())


def nodes(out: Path) -> list[list[float]]:
    with (out / "trajectory.csv").open() as fh:
        return [[float(v) for v in row] for row in list(csv.reader(fh))[1:]]


def difference(a: Path, b: Path) -> float:
    """Largest absolute difference between two ``trajectory.csv`` files."""
    return max(abs(x - y) for ra, rb in zip(nodes(a), nodes(b), strict=True)
               for x, y in zip(ra, rb, strict=True))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--rev", default="55bcb8e", help="the older code (a git revision)")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="rollerblader-e2e-"))
    old = unpack(args.rev, work / "old")
    base = {k: v for k, v in os.environ.items() if not k.startswith("ROLLERBLADER_")}
    warm = {**base, "ROLLERBLADER_CACHE": str(work / "warm-cache")}
    wall, summary = run(ROOT, work / "compile", warm, "--compile", "always")
    print(f"compile run (--compile always, empty cache): {wall:.1f} s, "
          f"{summary['evaluation']}", flush=True)
    configs = {
        "old": (old, base, ()),
        "new, virtual machine": (ROOT, base, ("--compile", "never")),
        "new, first build": (ROOT, None, ()),
        "new, compiled": (ROOT, warm, ()),
    }
    times: dict[str, list[float]] = {name: [] for name in configs}
    reference = None
    for k in range(args.repeat):
        for name, (code, env, extra) in configs.items():
            if env is None:  # a cache of its own, empty every round
                env = {**base, "ROLLERBLADER_CACHE": str(work / f"cold-{k}")}
            out = work / f"{name.replace(', ', '-').replace(' ', '_')}-{k}"
            wall, summary = run(code, out, env, *extra)
            times[name].append(wall)
            if reference is None:
                reference = (out, summary["cost"])
            same = abs(summary["cost"] - reference[1]) <= 1e-9 * abs(reference[1])
            print(f"round {k + 1} {name:22s} {wall:7.2f} s  cost {summary['cost']:.10g}  "
                  f"same optimum: {same}  |trajectory diff| {difference(out, reference[0]):.1e}"
                  f"  [{summary.get('evaluation', 'virtual machine')}]", flush=True)
            if not same:
                raise SystemExit(f"{name}: a different optimum")
    print(f"\n{'configuration':22s} {'best [s]':>9s} {'median [s]':>11s} {'old / this':>11s}")
    best_old = min(times["old"])
    for name, values in times.items():
        ordered = sorted(values)
        print(f"{name:22s} {ordered[0]:9.2f} {ordered[len(ordered) // 2]:11.2f} "
              f"{best_old / ordered[0]:11.2f}")


if __name__ == "__main__":
    main()
