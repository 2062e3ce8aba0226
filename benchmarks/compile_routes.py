"""Benchmark: C compilers and flags for the NLP's library, on the shipped problems.

For each problem the NLP is built once (virtual machine), its C is generated once, and each
route compiles that same file under ``/usr/bin/time`` (wall time, the peak resident memory of
the largest process: cc1, clang or tcc). The library is then loaded and every candidate guess
of the problem solved with it, one map thread, beside the virtual machine in the same run.
Each line of ``--out`` (JSON) is one route on one problem, written as soon as it is measured,
so an interrupted run keeps what it measured.

Routes whose compiler is not installed are skipped (``gcc``; Debian's ``clang-16`` and
``tcc``; the ``ziglang`` wheel's ``zig cc``).

``--libraries DIR`` skips compiling: the libraries ``DIR/<route>.so`` (kept by ``--keep DIR``
from an earlier run) solve the problem's first guess in ``--repeat`` interleaved rounds beside
the virtual machine, best of the rounds, so that every route sees the same load.

Usage::

    .venv/bin/python benchmarks/compile_routes.py [--problem forward_gait ...]
        [--route gcc-O0 ...] [--out compile_routes.jsonl] [--timeout 900] [--keep DIR]
    .venv/bin/python benchmarks/compile_routes.py --problem forward_gait --libraries DIR
        [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca

from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.inputs import problem_file
from rollerblader_ocp.ocp.boundary import resolve_boundaries
from rollerblader_ocp.ocp.compiled import Evaluation
from rollerblader_ocp.ocp.control_model import control_model
from rollerblader_ocp.ocp.solve import _guess, build_ocp

ZIG = [sys.executable, "-m", "ziglang", "cc"]
ROUTES = {
    "tcc": (["tcc"], []),
    "gcc-O0": (["gcc"], ["-O0"]),
    "clang-O0": (["clang-16"], ["-O0"]),
    "zig-O0": (ZIG, ["-O0"]),
    "gcc-O1": (["gcc"], ["-O1"]),
    "clang-O1": (["clang-16"], ["-O1"]),
    "zig-O1": (ZIG, ["-O1"]),
    "gcc-O2": (["gcc"], ["-O2"]),
    "clang-O2": (["clang-16"], ["-O2"]),
}


def available(route: str) -> bool:
    command = ROUTES[route][0]
    if command is ZIG:
        return subprocess.run([*ZIG, "--version"], capture_output=True).returncode == 0
    return shutil.which(command[0]) is not None


def built(name: str):
    """The problem's NLP in the virtual machine (one map thread) and its guesses."""
    source = problem_file.resolve(name, Limits())
    problem, gaits = problem_file.load_ocp_problem(source, Limits())
    problem = resolve_boundaries(problem)
    model = control_model(problem.model, problem.params, problem.robot)
    method = problem.method.build(threads=1, evaluation=Evaluation("never"))
    nlp = method.build(build_ocp(problem, model), dict(problem.ipopt), None)
    t = method.grid(problem.horizon)
    starts = [(g, *_guess(problem, model, t, g, gaits, {})) for g in problem.guesses]
    return nlp, starts


def solved(nlp, solver, starts) -> list[dict]:
    nlp.solver = solver
    out = []
    for guess, X0, U0 in starts:
        res = nlp.solve(X0, U0)
        out.append({"guess": guess, "solve_s": round(res.wall_time_s, 3), "cost": res.cost,
                    "iterations": res.iterations, "success": res.success})
    return out


def compiled(route: str, source: Path, timeout: float) -> dict:
    command, flags = ROUTES[route]
    library = source.with_name(f"{route}.so")
    argv = ["/usr/bin/time", "-f", "%e %M", *command, "-fPIC", "-shared", "-pthread", *flags,
            str(source), "-o", str(library), "-lm"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        _, err = proc.communicate(timeout=timeout)
    except BaseException:  # the time ran out, or Ctrl-C: the compiler's children too
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        if not isinstance(sys.exc_info()[1], subprocess.TimeoutExpired):
            raise
        return {"error": f"over {timeout:.0f} s"}
    if proc.returncode != 0:
        return {"error": err.strip().splitlines()[-2:]}
    wall, peak_kb = err.strip().splitlines()[-1].split()
    return {"compile_s": float(wall), "peak_mb": int(peak_kb) // 1024,
            "library_mb": round(library.stat().st_size / 2**20, 1), "library": str(library)}


def interleaved(name: str, libraries: Path, repeat: int) -> None:
    """Best-of-``repeat`` solve times of the first guess, every route in each round."""
    nlp, starts = built(name)
    solvers = {"virtual machine": nlp.solver}
    for path in sorted(libraries.glob("*.so")):
        solvers[path.stem] = ca.nlpsol(path.stem.replace("-", "_"), "ipopt", str(path),
                                      nlp.opts)
    best: dict[str, float] = {}
    for _ in range(repeat):
        for route, solver in solvers.items():
            (row,) = solved(nlp, solver, starts[:1])
            best[route] = min(best.get(route, float("inf")), row["solve_s"])
            print(json.dumps({"problem": name, "route": route, **row}), flush=True)
    vm = best["virtual machine"]
    for route, wall in best.items():
        print(f"{name:20s} {route:16s} best {wall:7.3f} s  {vm / wall:5.2f}x the virtual machine")


def table(rows: list[dict]) -> str:
    """The Markdown table of docs/compiled.md from the JSON lines of a run."""
    vm = {r["problem"]: r["solves"] for r in rows if r["route"] == "virtual machine"}
    out = ["| problem | route | compile [s] | peak memory [MB] | library [MB] | solve per guess "
           "[s] | x the virtual machine |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        if "compile_s" not in r:
            continue
        solves = " / ".join(f"{s['solve_s']:.2f}" for s in r["solves"])
        ratio = sum(s["solve_s"] for s in vm[r["problem"]]) / sum(
            s["solve_s"] for s in r["solves"])
        out.append(f"| {r['problem']} | {r['route']} | {r['compile_s']:.1f} | {r['peak_mb']} | "
                   f"{r['library_mb']} | {solves} | {ratio:.1f} |")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", action="append")
    parser.add_argument("--route", action="append")
    parser.add_argument("--out", default="compile_routes.jsonl")
    parser.add_argument("--timeout", type=float, default=900.0)
    parser.add_argument("--keep", type=Path, help="keep the libraries in this directory")
    parser.add_argument("--libraries", type=Path, help="solve with these libraries only")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--table", type=Path, help="print the table of a run's JSON lines")
    args = parser.parse_args()
    if args.table is not None:
        print(table([json.loads(line) for line in args.table.read_text().splitlines()]))
        return
    if args.libraries is not None:
        for name in args.problem or ["forward_gait"]:
            interleaved(name, args.libraries / name, args.repeat)
        return
    work = Path(tempfile.mkdtemp(prefix="rollerblader-routes-"))
    with open(args.out, "a") as log:
        def record(row: dict) -> None:
            print(json.dumps(row), flush=True)
            log.write(json.dumps(row) + "\n")
            log.flush()

        for name in args.problem or ["forward_gait", "snakeboard_forward"]:
            nlp, starts = built(name)
            vm = nlp.solver
            record({"problem": name, "route": "virtual machine",
                    "solves": solved(nlp, vm, starts)})
            source = work / name / "nlp.c"
            source.parent.mkdir()
            cwd = os.getcwd()
            os.chdir(source.parent)
            start = time.perf_counter()
            vm.generate_dependencies(source.name)
            os.chdir(cwd)
            record({"problem": name, "route": "generate C",
                    "seconds": round(time.perf_counter() - start, 2),
                    "source_mb": round(source.stat().st_size / 2**20, 1)})
            for route in args.route or list(ROUTES):
                if not available(route):
                    record({"problem": name, "route": route, "error": "not installed"})
                    continue
                row = {"problem": name, "route": route, **compiled(route, source, args.timeout)}
                if "library" in row:
                    row["solves"] = solved(nlp, ca.nlpsol(name, "ipopt", row.pop("library"),
                                                          nlp.opts), starts)
                record(row)
    if args.keep is not None:
        shutil.copytree(work, args.keep, dirs_exist_ok=True)
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
