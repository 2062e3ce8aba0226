"""Command-line interface: ``rollerblader-ocp {list,simulate,solve,plot,controllability}``.

Exit codes: 0 success; 1 the computation failed (the result, if any, is marked);
2 bad input (unknown name, malformed file, wrong value).  Every error is one line
on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np

from rollerblader_ocp import __version__, results
from rollerblader_ocp import io as rio
from rollerblader_ocp.gait import closed_form_pose
from rollerblader_ocp.model.reduced import SingularConfigurationError
from rollerblader_ocp.ocp.solution import TRAJECTORY_COLUMNS
from rollerblader_ocp.simulation import SimulationError, SimulationResult, simulate_gait

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class UsageError(Exception):
    """Bad command-line input (exit code 2)."""


class ComputationError(Exception):
    """The computation ran but failed (exit code 1)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit code 2
        raise UsageError(message)


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="rollerblader-ocp", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sub.add_parser("list", help="list the named problems")
    sim = sub.add_parser("simulate", help="simulate a gait file (shape driven by eq. 23)")
    sim.add_argument("problem", metavar="NAME_OR_FILE")
    sim.add_argument("--duration", type=float, help="override [simulation] duration [s]")
    sim.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    sim.add_argument("--out", type=Path, help="result directory (default results/<name>)")
    sim.add_argument("--steps-per-second", type=int, default=1000, help=argparse.SUPPRESS)
    sol = sub.add_parser("solve", help="solve an optimal-control problem with Ipopt")
    sol.add_argument("problem", metavar="NAME_OR_FILE")
    sol.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    sol.add_argument("--out", type=Path, help="result directory (default results/<name>)")
    sol.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    sol.add_argument("--no-animation", action="store_true", help="skip motion.gif")
    plot = sub.add_parser("plot", help="redraw the figures of a saved solve")
    plot.add_argument("result_dir", metavar="RESULT_DIR", type=Path)
    plot.add_argument("--no-animation", action="store_true", help="skip motion.gif")
    ctl = sub.add_parser("controllability", help="Lie-bracket LARC / STLC report at a shape")
    ctl.add_argument("--shape", action="append", metavar="G1,D1,G2,D2",
                     help="shape (repeat for several); default 0,0.1,0,0.1 (the paper's start)")
    ctl.add_argument("--model", default="full", help="full (default) or reduced")
    ctl.add_argument("--degree", type=int, default=5, help="largest bracket degree K (default 5)")
    ctl.add_argument("--velocity", metavar="V1,...,V5",
                     help="velocity part of the state (default 0: at rest)")
    ctl.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ctl.add_argument("--out", type=Path, help="also write the Markdown report to FILE")
    return parser


def _cmd_list(args) -> int:
    for name, path in rio.named_problems().items():
        print(f"{name:22s} {rio.describe(path)}")
    return EXIT_OK


def simulation_summary(result: SimulationResult, source: rio.ProblemSource) -> dict:
    """JSON-ready summary of a simulation, with the closed-form check when one exists."""
    prob = result.problem
    summary = {
        "name": prob.name,
        "kind": "simulation",
        "problem_file": rio.display_path(source.path),
        "problem_sha256": source.sha256,
        **result.final(),
        "gait_symmetry": prob.gait.symmetry(),
        "xi_initial": [float(v) for v in result.xi[0]],
        "max_abs_p": float(np.max(np.abs(result.p))),
        "steps": len(result.t) - 1,
        "parameters": prob.params.as_dict(),
        "casadi_version": ca.__version__,
    }
    if prob.gait.symmetry() is not None:
        ref = closed_form_pose(prob.gait, prob.duration, prob.params.b, prob.g0)
        summary["closed_form"] = {"x": ref[0], "y": ref[1], "theta": ref[2]}
        summary["closed_form_error"] = float(np.max(np.abs(np.asarray(ref) - result.g[-1])))
    return summary


def _write_simulation(tmp: Path, result: SimulationResult, summary: dict) -> None:
    from rollerblader_ocp.plots import write_simulation_figures

    header = ["t", "x", "y", "theta", "gamma1", "d1", "gamma2", "d2",
              "gamma1dot", "d1dot", "gamma2dot", "d2dot", "xi_x", "xi_y", "xi_theta", "p"]
    rows = np.column_stack([result.t, result.g, result.r, result.rdot, result.xi, result.p])
    results.write_csv(tmp / "trajectory.csv", header, rows)
    figures = write_simulation_figures(result, tmp)
    summary["figures"] = [p.name for p in figures]
    results.write_json(tmp / "simulation.json", summary)


def _cmd_simulate(args) -> int:
    source = rio.resolve(args.problem)
    if rio.problem_kind(source) != "simulation":
        raise UsageError(f"{source.path} is an optimal-control problem; use 'solve'")
    problem = rio.load_gait_problem(source)
    if args.duration is not None:
        if not (math.isfinite(args.duration) and args.duration > 0):
            raise UsageError(f"--duration: expected a number > 0, got {args.duration!r}")
        problem = replace(problem, duration=args.duration)
    if args.steps_per_second < 1:
        raise UsageError("--steps-per-second: expected an integer >= 1")
    try:
        result = simulate_gait(problem, steps_per_second=args.steps_per_second)
    except SimulationError as exc:
        raise ComputationError(f"{problem.name}: {exc}") from None
    summary = simulation_summary(result, source)
    out = args.out if args.out is not None else Path("results") / problem.name
    summary["result_dir"] = str(out)
    results.write_result(out, lambda tmp: _write_simulation(tmp, result, summary))
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"{problem.name}: t = {summary['t']:.6g} s, x = {summary['x']:.9g} m, "
            f"y = {summary['y']:.3g} m, theta = {summary['theta']:.9g} rad, "
            f"p = {summary['p']:.3g}"
        )
        if "closed_form_error" in summary:
            print(f"  closed-form quadrature agrees to {summary['closed_form_error']:.2e}")
        print(f"  wrote {out}/ ({', '.join(summary['figures'])}, trajectory.csv)")
    return EXIT_OK


def _write_solution(tmp: Path, solution, summary: dict, animation: bool) -> None:
    from rollerblader_ocp.ocp_plots import write_solution_figures

    results.write_csv(tmp / "trajectory.csv", list(TRAJECTORY_COLUMNS), solution.trajectory_rows())
    results.write_json(tmp / "solution.json", summary)
    figures = write_solution_figures(solution.record(), tmp, animation=animation)
    summary["figures"] = [p.name for p in figures]
    results.write_json(tmp / "solution.json", summary)
    if not solution.ok:
        (tmp / "FAILED").write_text(summary["reason"] + "\n", encoding="utf-8")


def _failure_reason(solution) -> str:
    if not solution.success:
        return f"Ipopt did not converge ({solution.status})"
    v = solution.verification
    return (f"re-simulation misses the target (final pose error {v.final_pose_error:.3g}, "
            f"state error {v.final_state_error:.3g})")


def _cmd_solve(args) -> int:
    from rollerblader_ocp.ocp.solve import solve

    source = rio.resolve(args.problem)
    if rio.problem_kind(source) != "ocp":
        raise UsageError(f"{source.path} is a simulation problem; use 'simulate'")
    problem, gaits = rio.load_ocp_problem(source)
    progress = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    try:
        solution = solve(problem, gaits, progress=progress)
    except SingularConfigurationError as exc:
        raise UsageError(f"{source.path}: model '{problem.model}' cannot pose it: {exc}") from None
    except ValueError as exc:
        raise UsageError(f"{source.path}: {exc}") from None
    except RuntimeError as exc:  # Ipopt refused an option, or similar set-up failure
        last = str(exc).strip().splitlines()[-1] if str(exc).strip() else "solver set-up failed"
        raise UsageError(f"{source.path}: solver set-up failed: {last}") from None
    out = args.out if args.out is not None else Path("results") / problem.name
    summary = {
        **solution.summary(),
        "problem_file": rio.display_path(source.path),
        "problem_sha256": source.sha256,
        "versions": results.software_versions(),
        "result_dir": str(out),
        "reason": "solved and verified" if solution.ok else _failure_reason(solution),
    }
    results.write_result(out, lambda tmp: _write_solution(tmp, solution, summary,
                                                      not args.no_animation))
    if args.json:
        print(json.dumps(summary))
    else:
        f = summary["final"]
        state = "solved and verified" if solution.ok else "FAILED: " + summary["reason"]
        print(f"{problem.name}: {state}")
        print(f"  cost {solution.cost:.6g}, {solution.iterations} iterations, "
              f"{solution.wall_time_s:.2f} s (+ {solution.build_time_s:.2f} s set-up), "
              f"guess {solution.guess!r}")
        print(f"  final pose x = {f['x']:.6g} m, y = {f['y']:.6g} m, theta = {f['theta']:.6g} rad;"
              f" re-simulation error {solution.verification.final_state_error:.2e}")
        if not solution.verification.bounds_hold_between_nodes:
            print(f"  note: the shape leaves its bounds between nodes by up to "
                  f"{solution.verification.max_bound_violation:.3g} (bounds hold at the nodes)")
        if solution.baseline is not None:
            print(f"  baseline {solution.baseline['gait']}: effort "
                  f"{solution.baseline['effort']:.6g}")
        print(f"  wrote {out}/")
    return EXIT_OK if solution.ok else EXIT_FAILED


def _cmd_plot(args) -> int:
    from rollerblader_ocp.ocp_plots import write_solution_figures

    record = results.read_record(args.result_dir)
    paths = write_solution_figures(record, args.result_dir, animation=not args.no_animation)
    print(f"{record.name}: wrote {', '.join(p.name for p in paths)} in {args.result_dir}/")
    return EXIT_OK


def _numbers(text: str, count: int, flag: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise UsageError(f"{flag}: expected {count} comma-separated numbers, got {text!r}")
    return values


def _cmd_controllability(args) -> int:
    from rollerblader_ocp.controllability.report import rollerblader_report, to_markdown

    if args.model not in ("full", "reduced"):
        raise UsageError(f"--model: expected full or reduced, got {args.model!r}")
    if args.degree < 1:
        raise UsageError(f"--degree: expected an integer >= 1, got {args.degree}")
    shapes = [_numbers(s, 4, "--shape") for s in (args.shape or ["0,0.1,0,0.1"])]
    velocity = _numbers(args.velocity, 5, "--velocity") if args.velocity else None
    reports = []
    for shape in shapes:
        try:
            reports.append(rollerblader_report(shape, args.model, args.degree, velocity))
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    text = to_markdown(reports)
    if args.out is not None:
        results.write_text_atomic(args.out, text)
    if args.json:
        print(json.dumps(reports[0] if len(reports) == 1 else {"reports": reports}))
    else:
        print(text)
    return EXIT_OK


COMMANDS = {"list": _cmd_list, "simulate": _cmd_simulate, "solve": _cmd_solve,
            "plot": _cmd_plot, "controllability": _cmd_controllability}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return its exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; ``sys.argv[1:]`` if omitted.
    """
    try:
        args = _build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except (UsageError, rio.ProblemFileError) as exc:
        print(f"rollerblader-ocp: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ComputationError as exc:
        print(f"rollerblader-ocp: failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except ValueError as exc:  # validation in dataclasses (parameters, gait channels)
        print(f"rollerblader-ocp: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("rollerblader-ocp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
