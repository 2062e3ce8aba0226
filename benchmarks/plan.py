"""Plan + refine against the direct single OCP, on random queries and the named plans.

For each query (a start at the origin, a goal pose and up to three keep-out disks from a seeded
generator, or a named plan), in one run:

* **plan + refine**: ``run_plan`` (search over the library's primitives, composition,
  refinement), end to end; the library is built once beforehand and its time reported apart;
* **direct**: the library's base OCP from the same start to the same goal past the same disks,
  over the plan's duration on the same grid, from the base problem's own guesses.

Both count only when solved and verified (re-simulation).  Prints a table and writes JSON.

    .venv/bin/python benchmarks/plan.py --library snakeboard --queries 20 --seed 1
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from rollerblader_ocp.app.library import build_library
from rollerblader_ocp.app.plan import plan_spec, run_plan
from rollerblader_ocp.app.solve import solve_problem
from rollerblader_ocp.core.errors import ComputationError, InputError
from rollerblader_ocp.files.locations import plans_dir
from rollerblader_ocp.files.toml_text import toml_document


def random_query(rng: np.random.Generator, library: str, reach: float) -> dict:
    """A plan file's tables: a goal within ``reach`` of the origin, up to three disks off the
    start and the goal (by at least their radius plus 0.3 m)."""
    r, phi = reach * math.sqrt(rng.uniform(0.2, 1.0)), rng.uniform(-math.pi, math.pi)
    goal = (r * math.cos(phi), r * math.sin(phi), rng.uniform(-math.pi / 2, math.pi / 2))
    disks = []
    for _ in range(int(rng.integers(0, 4))):
        for _try in range(50):
            c = rng.uniform(-reach, reach, 2)
            rad = rng.uniform(0.05, 0.15)
            if min(math.hypot(*c), math.hypot(c[0] - goal[0], c[1] - goal[1])) > rad + 0.3:
                disks.append({"center": [float(c[0]), float(c[1])], "radius": float(rad)})
                break
    return {"library": library, "goal": {"x": goal[0], "y": goal[1], "theta": goal[2]},
            "keep_out": disks}


def direct(plan_dir: Path, out: Path) -> dict:
    """The direct OCP: the plan's refine.toml with the base problem's own guesses."""
    import tomllib

    data = tomllib.loads((plan_dir / "refine.toml").read_text())
    data.pop("guess", None)  # the base problem's default candidates
    path = out / "direct.toml"
    path.write_text(toml_document(data))
    start = time.perf_counter()
    try:
        report = solve_problem(str(path), out=out / "direct", animation=False, jobs=1)
        ok, cost = report.ok, report.summary["cost"]
    except (InputError, ComputationError) as exc:
        ok, cost = False, None
        print(f"    direct: {exc}")
    return {"ok": ok, "cost": cost, "seconds": time.perf_counter() - start}


def one(name: str, plan_file: Path, work: Path) -> dict:
    """Plan + refine, then the direct OCP on the same query."""
    start = time.perf_counter()
    try:
        report = run_plan(str(plan_file), out=work / name, force=True, animation=False)
        s = report.summary
        planned = {"ok": report.ok, "found": True, "composed": s["composed"]["effort"],
                   "cost": s["refined"]["effort"] if s["refined"] else None,
                   "seconds": time.perf_counter() - start,
                   "search_s": s["search"]["seconds"], "primitives": len(s["primitives"])}
    except ComputationError as exc:  # no sequence within the budget
        return {"name": name, "plan": {"ok": False, "found": False, "reason": str(exc),
                                        "seconds": time.perf_counter() - start},
                "direct": None}
    return {"name": name, "plan": planned, "direct": direct(work / name, work / f"{name}_d")}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--library", default="snakeboard")
    ap.add_argument("--queries", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--reach", type=float, default=1.2, help="goal distance [m] at most")
    ap.add_argument("--named", action="store_true", help="also the named plans of the library")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    build_library(args.library)
    library_s = time.perf_counter() - t0
    rng = np.random.default_rng(args.seed)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        cases = []
        if args.named:
            for path in sorted(plans_dir().glob("*.toml")):
                if plan_spec(str(path)).library == args.library:
                    cases.append((path.stem, path))
        for k in range(args.queries):
            path = work / f"q{k:02d}.toml"
            path.write_text(toml_document(random_query(rng, args.library, args.reach)))
            cases.append((f"q{k:02d}", path))
        for name, path in cases:
            row = one(name, path, work)
            rows.append(row)
            print(json.dumps(row))
    _report(rows, library_s, args)


def _report(rows: list[dict], library_s: float, args) -> None:
    queries = [r for r in rows if r["name"].startswith("q")]
    ok_plan = sum(bool(r["plan"]["ok"]) for r in queries)
    both = [r for r in queries if r["plan"]["ok"] and r["direct"] and r["direct"]["ok"]]
    faster = sum(r["plan"]["seconds"] < r["direct"]["seconds"] for r in both)
    print(f"\nlibrary {args.library} built in {library_s:.1f} s")
    print("| query | plan + refine | effort (composed -> refined) | time [s] | direct | effort "
          "| time [s] |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        p, d = r["plan"], r["direct"] or {}
        eff = (f"{p['composed']:.4g} -> {p['cost']:.4g}" if p.get("cost") is not None
               else "-")
        print(f"| {r['name']} | {'verified' if p['ok'] else 'FAILED'} | {eff} | "
              f"{p['seconds']:.1f} | {'verified' if d.get('ok') else 'FAILED'} | "
              f"{d.get('cost') or '-'} | {d.get('seconds', 0):.1f} |")
    print(f"\nplan + refine verified on {ok_plan} of {len(queries)} random queries; of the "
          f"{len(both)} that the direct OCP also solves, plan + refine was faster on {faster}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"plan_{args.library}.json").write_text(json.dumps(
        {"library": args.library, "library_s": library_s, "seed": args.seed, "rows": rows},
        indent=1))


if __name__ == "__main__":
    main()
