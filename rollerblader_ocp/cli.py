"""Command-line interface: ``rollerblader-ocp {list,simulate,solve,plot,controllability,...}``.

The CLI parses the arguments, calls one function of :mod:`rollerblader_ocp.app.application`,
prints, and maps error classes to exit codes: 0 success; 1 the computation failed
(:class:`~rollerblader_ocp.core.errors.ComputationError`; a failed solve is kept and marked);
2 bad input (:class:`~rollerblader_ocp.core.errors.InputError`); 3 a bug (anything else; the
traceback only with ``--debug``); 130 / 143 interrupted by SIGINT / SIGTERM (nothing
written).  Every message is one line on stderr.
"""

from __future__ import annotations

import argparse
import errno
import json
import math
import os
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

from rollerblader_ocp import __version__
from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import (
    EXIT_BAD_INPUT,
    EXIT_BUG,
    EXIT_FAILED,
    EXIT_OK,
    ComputationError,
    InputError,
    Interrupted,
    printable,
    shown,
)
from rollerblader_ocp.core.limits import Limits

PROG = "rollerblader-ocp"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit code 2, a long echoed value cut short
        raise InputError(message if len(message) <= 300 else message[:300] + "...")


def _common(parser: argparse.ArgumentParser, out_help: str) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument("--out", type=Path, help=out_help)
    parser.add_argument("--force", action="store_true",
                        help="replace --out even if this tool did not write it")


def _overrides(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--set", action="append", default=[], dest="overrides",
                        metavar="KEY=VALUE",
                        help="override a key of the problem file, e.g. ocp.horizon=1.5 or "
                             "bounds.gamma=[-0.6,0.6] (VALUE is TOML; repeatable)")


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the traceback of a bug")
    parser.add_argument("--limit", action="append", default=[], metavar="NAME=VALUE",
                        help="raise a size limit (see docs/limits.md), e.g. intervals=5000")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sub.add_parser("list", help="list the named problems")
    rob = sub.add_parser("robots", help="list the robot descriptions (robots/*.toml), or "
                                        "describe one")
    rob.add_argument("robot", nargs="?", metavar="NAME_OR_FILE")
    sim = sub.add_parser("simulate", help="simulate a gait file (shape driven by eq. 23)")
    sim.add_argument("problem", metavar="NAME_OR_FILE")
    sim.add_argument("--duration", type=float, help="override [simulation] duration [s]")
    _overrides(sim)
    _common(sim, "result directory (default results/<name>)")
    sim.add_argument("--steps-per-second", type=int, default=None, help=argparse.SUPPRESS)
    sol = sub.add_parser("solve", help="solve an optimal-control problem with Ipopt")
    sol.add_argument("problem", metavar="NAME_OR_FILE")
    _overrides(sol)
    sol.add_argument("--guess", action="append", default=[], dest="guesses", metavar="SPEC",
                     help="also solve from this initial guess (appended to [guess] "
                          "candidates; repeatable), e.g. gait:paper_forward")
    _common(sol, "result directory (default results/<name>)")
    sol.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    sol.add_argument("--no-animation", action="store_true", help="skip motion.gif")
    sol.add_argument("--periods", type=int, metavar="K",
                     help="periodic problems: also write a K-period re-simulation "
                          "(periods.csv, periods.png)")
    sol.add_argument("--jobs", type=int, metavar="K",
                     help="candidate guesses solved at once in forked processes (default: "
                          "free cores / map threads; 1 = one after another)")
    _compile_option(sol)
    plot = sub.add_parser("plot", help="redraw the figures of a saved solve")
    plot.add_argument("result_dir", metavar="RESULT_DIR", type=Path)
    plot.add_argument("--no-animation", action="store_true", help="skip motion.gif")
    ctl = sub.add_parser("controllability", help="Lie-bracket LARC / STLC report at a shape")
    ctl.add_argument("--robot", metavar="NAME_OR_FILE",
                     help="a described robot (robots/*.toml or a file); default the paper's")
    ctl.add_argument("--shape", action="append", metavar="R1,R2,...",
                     help="joint coordinates in link order (repeat for several): gamma1,d1,"
                          "gamma2,d2 for the paper's robot (default 0,0.1,0,0.1, its start), "
                          "or those of --robot (default each coordinate nearest 0 in its bounds)")
    ctl.add_argument("--model", default="full",
                     help="full (default), reduced, or kinematic (a described robot whose "
                     "contacts fix its body velocity)")
    ctl.add_argument("--degree", type=int, default=5, help="largest bracket degree K (default 5)")
    ctl.add_argument("--velocity", metavar="V1,V2,...",
                     help="velocity part of the state, the independent velocities v "
                          "(`robots NAME` lists them; default 0: at rest)")
    _common(ctl, "also write the Markdown report to FILE")
    _geometry_parser(sub)
    return parser


def _geometry_parser(sub) -> None:
    geo = sub.add_parser(
        "geometry", help="connection, constraint curvature and sigma_rr over a shape slice",
        description="Sample a robot's reduced model over a plane of shape space: the "
                    "connection -A(r) as vector fields, the constraint curvature F, the sigma_rr "
                    "block of eq. (16); draw connection.png, curvature.png, sigma.png with the "
                    "robot's gaits (and --result paths) projected on the slice and its singular "
                    "set found from the model; check a small loop against its curvature flux "
                    "and against the dynamics with momentum (docs/geometry.md).")
    geo.add_argument("--robot", metavar="NAME_OR_FILE",
                     help="a robot with a reduced model (robots/NAME.toml or a file; default "
                          "the paper's rollerblader); see `rollerblader-ocp robots`")
    geo.add_argument("--axes", metavar="A,B",
                     help="the two varying shape coordinates, by the robot's names (default "
                          "the two the singular set depends on, e.g. gamma1,gamma2 or "
                          "phi_f,phi_b)")
    geo.add_argument("--fix", metavar="NAME=VALUE,...",
                     help="values of the other coordinates (default the robot's [geometry] "
                          "shape, else the middle of the joint bounds)")
    geo.add_argument("--range", metavar="NAME=LO:HI,...",
                     help="range of an axis (default the joint bounds widened by an eighth of "
                          "their width, and to the singular set if it lies near), e.g. "
                          "gamma1=-0.8:0.8")
    geo.add_argument("--grid", type=int, default=81, metavar="N",
                     help="grid points per axis (default 81; see --limit geometry_grid)")
    geo.add_argument("--mask", type=float, metavar="R",
                     help="mask the points within R of the singular set, in the axes' units "
                          "(default 0.08)")
    geo.add_argument("--loop", metavar="A0,B0[,RA,RB]",
                     help="centre (and radii) of the small-loop check in the slice coordinates "
                          "(default the robot's default shape, radii 0.02 rad / 0.002 m; write "
                          "--loop=-0.5,0.4 when A0 is negative)")
    geo.add_argument("--result", action="append", default=[], type=Path, metavar="DIR",
                     dest="results", help="also draw the shape path of a saved result of the "
                                          "same robot (its trajectory.csv; repeatable)")
    _common(geo, "output directory (default results/geometry, results/geometry_ROBOT for "
                 "another robot)")
    lib = sub.add_parser("library", help="solve and verify a robot's motion primitives "
                                         "(a library file, docs/plan.md)")
    lib.add_argument("library", metavar="NAME_OR_FILE",
                     help="a named library (problems/libraries/NAME.toml) or a library file")
    lib.add_argument("--scheduler", metavar="ADDRESS",
                     help="solve the primitives on an existing Dask cluster")
    lib.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    _compile_option(lib)
    _common(lib, "library directory (default results/libraries/<name>)")
    pln = sub.add_parser("plan", help="plan a route by composing a library's primitives, "
                                      "then refine it by one OCP (docs/plan.md)")
    pln.add_argument("plan", metavar="NAME_OR_FILE",
                     help="a named plan (problems/plans/NAME.toml) or a plan file")
    pln.add_argument("--no-animation", action="store_true", help="skip the refined GIF")
    pln.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    _compile_option(pln)
    _common(pln, "plan directory (default results/plans/<name>)")
    cch = sub.add_parser("cache", help="list or clear the compiled NLP libraries "
                                       "(docs/compiled.md)")
    cch.add_argument("action", nargs="?", choices=("list", "clear"), default="list")
    cch.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    swp = sub.add_parser("sweep", help="solve a family of problems (a sweep file) on Dask")
    swp.add_argument("sweep", metavar="NAME_OR_FILE",
                     help="a named sweep (problems/sweeps/NAME.toml) or a sweep file")
    swp.add_argument("--scheduler", metavar="ADDRESS",
                     help="run on an existing Dask cluster, e.g. tcp://host:8786")
    swp.add_argument("--workers", type=int, metavar="K",
                     help="worker processes of the local cluster (default: one per core)")
    swp.add_argument("--serial", action="store_true",
                     help="solve in this process, one point after the other (no Dask)")
    swp.add_argument("--resume", action="store_true",
                     help="keep the points already solved and verified in --out")
    swp.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    _compile_option(swp)
    _common(swp, "sweep directory (default results/sweeps/<name>)")


def _compile_option(sub) -> None:
    sub.add_argument("--compile", choices=("auto", "always", "never"), dest="compile_policy",
                     help="evaluate the NLP from a compiled C library cached on disk: auto "
                          "(default; compile when the same NLP is built a second time), "
                          "always, never (docs/compiled.md)")


def _progress(quiet: bool):
    stream = sys.stderr  # bound now: the application captures the solver's own output later
    return None if quiet else (lambda line: print(line, file=stream, flush=True))


def _cmd_list(args, limits: Limits) -> int:
    from rollerblader_ocp.app import listing  # numerics load here, with signals trapped

    for name, description in listing.list_problems():
        print(f"{name:22s} {printable(description)}")  # read from a file
    return EXIT_OK


def _cmd_robots(args, limits: Limits) -> int:
    from rollerblader_ocp.app import listing

    if args.robot is not None:
        _print_robot(listing.robot_capabilities(args.robot, limits))
        return EXIT_OK
    for item in listing.list_robots(limits):
        if isinstance(item, tuple):
            print(f"{item[0]:18s} (unusable: {printable(_one_line(item[1]))})")
            continue
        print(f"{item.name:18s} {item.dof:2d} dof {len(item.inputs):2d} inputs "
              f"{len(item.contacts):2d} contacts  fiber {printable(item.fiber_text)}  "
              f"{', '.join(item.models):26s} {printable(item.summary)}")  # from a file
    return EXIT_OK


def _print_robot(c) -> None:
    print(f"{c.name}: {printable(c.summary)}")  # read from a file
    rows = [("coordinates q", ", ".join(c.coordinates)),
            ("inputs u", ", ".join(c.inputs) or "(none)"), ("contacts", ", ".join(c.contacts)),
            ("velocities v", f"{', '.join(c.velocities)} (slaved: {', '.join(c.slaved)})"),
            ("fiber dimension", c.fiber_statement(" over the joint bounds"))]
    if c.singular_text:
        rows.append(("singular set", c.singular_text))
    rows.append(("models", ", ".join(c.models)))
    if c.bounds:
        rows.insert(1, ("joint bounds", ", ".join(
            f"{n} [{lo:g}, {hi:g}]" for n, (lo, hi) in zip(c.coordinates[3:], c.bounds,
                                                         strict=True))))
        rows.insert(3, ("passive joints", ", ".join(c.passive) or "(none)"))
    if c.kinematic_slaved:
        rows.append(("shape-velocity", f"{len(c.kinematic_slaved)} constraint(s): the kinematic "
                     f"route slaves {', '.join(c.kinematic_slaved)} (no gait channel for it)"))
    rows += [("not available", why) for why in c.refusals]
    rows += [("geometry" if k == 0 else "", line) for k, line in enumerate(c.geometry)]
    for key, value in rows:
        print(f"  {key:16s} {printable(value)}")


def _cmd_simulate(args, limits: Limits) -> int:
    from rollerblader_ocp.app import simulate

    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise InputError(f"--duration: expected a finite number > 0, got {args.duration!r}")
    report = simulate.simulate_problem(
        args.problem, duration=args.duration, out=args.out, force=args.force,
        steps_per_second=args.steps_per_second, limits=limits, overrides=args.overrides)
    s = report.summary
    if args.json:
        print(json.dumps(s))
        return EXIT_OK
    momentum = f", p = {s['p']:.3g}" if "p" in s else ""
    print(f"{s['name']}: t = {s['t']:.6g} s, x = {s['x']:.9g} m, y = {s['y']:.3g} m, "
          f"theta = {s['theta']:.9g} rad{momentum}")
    if "closed_form_error" in s:
        print(f"  closed-form quadrature agrees to {s['closed_form_error']:.2e}")
    if s["singular_crossings"]:
        times = ", ".join(f"{c['t']:.6g}" for c in s["singular_crossings"])
        print(f"  crossed the constraints' singular set at t = {times} s (removable: the body "
              "velocity has a finite limit there; integrated through)")
    print(f"  wrote {printable(report.result_dir)}/ ({', '.join(s['figures'])}, "
          "trajectory.csv)")
    return EXIT_OK


def _cmd_solve(args, limits: Limits) -> int:
    from rollerblader_ocp.app import solve

    report = solve.solve_problem(
        args.problem, out=args.out, force=args.force, progress=_progress(args.quiet),
        animation=not args.no_animation, limits=limits, overrides=args.overrides,
        guesses=args.guesses, periods=args.periods, jobs=args.jobs,
        compile_policy=args.compile_policy)
    solution, s = report.solution, report.summary
    code = EXIT_OK if report.ok else EXIT_FAILED
    if not report.ok:
        print(f"{PROG}: failed: {printable(args.problem)}: {report.reason} (result kept in "
              f"{printable(report.result_dir)}/, marked FAILED)", file=sys.stderr)
    if args.json:
        print(json.dumps(s))
        return code
    v = solution.verification
    print(f"{solution.name}: " + ("solved and verified" if report.ok
                                  else "FAILED: " + report.reason))
    print(f"  cost {solution.cost:.6g}, {solution.iterations} iterations, "
          f"{solution.wall_time_s:.2f} s (+ {solution.build_time_s:.2f} s set-up), "
          f"guess {solution.guess!r}; {printable(solution.evaluation)}")
    if solution.refinement is not None and solution.refinement.line():
        print(f"  {solution.refinement.line()}")
    x, y, theta = v.final_pose
    print(f"  re-simulated final pose x = {x:.6g} m, y = {y:.6g} m, theta = {theta:.6g} rad;"
          f" pose error {v.final_pose_error:.2e}, state error {v.final_state_error:.2e}")
    if not v.bounds_hold_between_nodes:
        print(f"  note: the shape leaves its bounds between nodes by up to "
              f"{v.max_bound_violation:.3g} rad or m (the bounds hold at the nodes only; more "
              "ocp.intervals hold them closer in between)")
    if solution.baseline is not None:
        kind, effort = solution.baseline.get("kind"), solution.baseline["effort"]
        print(f"  baseline {solution.baseline['gait']}: effort "
              + ("not available" if effort is None else f"{effort:.6g}")
              + (f" ({kind})" if kind else ""))
    if v.periodic is not None:
        print(f"  periodic to {v.periodic['periodicity_error']:.2e}; a second period with the "
              f"same controls strays by {v.periodic['second_period_deviation']:.2e}")
    print(f"  wrote {printable(report.result_dir)}/")
    return code


def _cmd_plot(args, limits: Limits) -> int:
    from rollerblader_ocp.app import plot

    name, paths = plot.plot_result(args.result_dir, animation=not args.no_animation,
                                   limits=limits)
    name = printable(name, 100)  # read from a file
    print(f"{name}: wrote {', '.join(p.name for p in paths)} in "
          f"{printable(args.result_dir)}/")
    return EXIT_OK


def _cmd_sweep(args, limits: Limits) -> int:
    if args.scheduler is not None:
        from rollerblader_ocp.inputs.sweep_file import scheduler_address

        scheduler_address(args.scheduler)  # a malformed address, at parse time
    from rollerblader_ocp.app import sweep

    if args.scheduler is not None and args.serial:
        raise InputError("--scheduler and --serial exclude each other")
    report = sweep.run_sweep(
        args.sweep, out=args.out, scheduler=args.scheduler, workers=args.workers,
        serial=args.serial, resume=args.resume, force=args.force,
        progress=_progress(args.quiet), limits=limits, compile_policy=args.compile_policy)
    s = report.summary
    if args.json:
        print(json.dumps(s))
    else:
        print(f"{s['name']}: {s['solved']} of {s['points']} points solved and verified "
              f"in {s['wall_time_s']:.1f} s on {s['engine']}")
        for f in s["failed"]:
            print(f"  {f['label']}: {f['status']}: {f['reason']}")
        print(f"  wrote {printable(report.target)}/ (sweep.csv, sweep.json, "
              f"{', '.join(s.get('figures', []))}, points/)")
    if report.failed:  # the one line on stderr every failed computation gives
        print(f"{PROG}: failed: {printable(args.sweep)}: {report.failed} of {s['points']} "
              f"points not solved and verified (table kept in "
              f"{printable(report.target)}/sweep.csv)",
              file=sys.stderr)
    return EXIT_OK if report.failed == 0 else EXIT_FAILED


def _numbers(text: str, count: int | None, flag: str) -> list[float]:
    """``count`` comma-separated finite numbers (any number of them for None; "" is none)."""
    try:
        values = [float(v) for v in text.split(",")] if text.strip() or count else []
    except ValueError:
        values = None
    if values is None or (count is not None and len(values) != count) \
            or not all(math.isfinite(v) for v in values):
        what = f"{count} comma-separated numbers" if count else "comma-separated numbers"
        raise InputError(f"{flag}: expected {what}, got {shown(text)}")
    return values


def _cmd_controllability(args, limits: Limits) -> int:
    from rollerblader_ocp.app import controllability

    shapes = [_numbers(s, None, "--shape") for s in (args.shape or [])] or None
    velocity = _numbers(args.velocity, None, "--velocity") if args.velocity else None
    report = controllability.controllability_report(
        shapes, args.model, args.degree, velocity, out=args.out, force=args.force,
        limits=limits, robot=args.robot)
    if args.json:
        reports = report.reports
        print(json.dumps(reports[0] if len(reports) == 1 else {"reports": reports}))
    else:
        print(report.markdown)
    return EXIT_OK


def _assignments(text: str | None, flag: str, parse) -> dict:
    """``NAME=VALUE,...`` of ``flag`` as ``{NAME: parse(VALUE)}`` (each name once)."""
    out: dict = {}
    for item in ([] if text is None else text.split(",")):
        name, sep, value = (part.strip() for part in item.partition("="))
        if not (sep and name and value):
            raise InputError(f"{flag}: expected NAME=VALUE items separated by commas, got "
                             f"{shown(text)}")
        if name in out:
            raise InputError(f"{flag}: {shown(name)} given twice")
        out[name] = parse(value, f"{flag} {shown(name)}")
    return out


def _number(text: str, flag: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise InputError(f"{flag}: expected a finite number, got {shown(text)}")
    return value


def _interval(text: str, flag: str) -> tuple[float, float]:
    lo, sep, hi = text.partition(":")
    if not sep:
        raise InputError(f"{flag}: expected LO:HI, got {shown(text)}")
    return _number(lo, flag), _number(hi, flag)


def _cmd_geometry(args, limits: Limits) -> int:
    from rollerblader_ocp.app import geometry

    axes = None if args.axes is None else [a.strip() for a in args.axes.split(",")]
    loop = None if args.loop is None else _numbers(args.loop, len(args.loop.split(",")),
                                                   "--loop")
    report = geometry.geometry_report(
        axes, robot=args.robot, fixed=_assignments(args.fix, "--fix", _number),
        ranges=_assignments(args.range, "--range", _interval), grid=args.grid,
        mask_radius=args.mask, loop=loop, result_dirs=args.results, out=args.out,
        force=args.force, limits=limits)
    s = report.summary
    if args.json:
        print(json.dumps(s))
        return EXIT_OK
    _print_geometry(s, report.result_dir)
    return EXIT_OK


def _triple(values: dict) -> str:
    return "(" + ", ".join("-" if v is None else f"{v:.4g}" for v in values.values()) + ")"


def _print_geometry(s: dict, result_dir: Path) -> None:
    sl, c = s["slice"], s["loop_check"]
    fixed = ", ".join(f"{n} = {v:g}" for n, v in sl["fixed"].items()) or "no other coordinates"
    singular = sl["singular_set"]
    found = (f"{len(singular['points'])} point(s), {len(singular['curves'])} curve(s)"
             if singular["points"] or singular["curves"] else "not met by the slice")
    print(f"{s['robot']} geometry over {','.join(sl['axes'])} ({fixed}): {sl['grid']} x "
          f"{sl['grid']} grid, {sl['masked_points']} points masked within "
          f"{sl['mask_radius']:g} of the singular set ({found})")
    kinematic = s.get("model") == "kinematic"
    sigma = ("the kinematic model: no momentum, no sigma_rr" if kinematic else
             f"sigma_rr block: {s['sigma_sign_counts']['indefinite']} indefinite, "
             f"{s['sigma_sign_counts']['positive_definite']} positive, "
             f"{s['sigma_sign_counts']['negative_definite']} negative definite")
    print(f"  max |F| (xi_x, xi_y, xi_theta) = {_triple(s['max_abs_curvature'])}; {sigma}")
    centre = ", ".join(f"{n} = {v:g}" for n, v in c["centre"].items())
    print(f"  small loop at {centre}: kinematic (p = 0) {_triple(c['kinematic'])}, curvature "
          f"flux {_triple(c['curvature_flux'])}, relative difference "
          f"{c['flux_relative_error']:.2e}")
    if not kinematic:
        print(f"  with momentum from rest: {_triple(c['driven'])}, p(T) = {c['p_end']:.3g}; "
              f"(driven - kinematic) / kinematic = {_triple(c['momentum_effect_ratio'])}; "
              f"twice as slow: same to {c['twice_the_period']['max_difference']:.1e}")
    print(f"  wrote {printable(result_dir)}/ ({', '.join(s['figures'])}, {s['fields_file']}, "
          "geometry.json)")


def _cmd_cache(args, limits: Limits) -> int:
    from rollerblader_ocp.app.cache import cache_listing, clear_cache

    s = cache_listing() if args.action == "list" else clear_cache()
    if args.json:
        print(json.dumps(s))
    elif args.action == "clear":
        print(f"removed {s['removed']} files ({s['freed_mb']:g} MiB) from "
              f"{printable(s['directory'])}")
    else:
        for lib in s["libraries"]:
            print(f"{lib['key'][:12]}  {lib['size_mb']:7.1f} MiB  {lib['last_used']}  "
                  f"{lib['compiler']}")
        count = len(s["libraries"])
        print(f"{count} {'library' if count == 1 else 'libraries'}, {s['total_mb']:g} of "
              f"{s['limit_mb']} MiB ($ROLLERBLADER_CACHE_MB), in {printable(s['directory'])}")
    return EXIT_OK


def _cmd_library(args, limits: Limits) -> int:
    from rollerblader_ocp.app.library import build_library

    report = build_library(args.library, out=args.out, scheduler=args.scheduler,
                           force=args.force, progress=_progress(args.quiet), limits=limits,
                           compile_policy=args.compile_policy)
    summary = report.library.as_dict()
    if args.json:
        print(json.dumps(summary))
        return EXIT_OK
    print(f"{printable(report.spec.name)}: {len(report.library.primitives)} primitives verified "
          f"({len(report.rows)} solved now), {len(report.library.rejected)} left out")
    for p in report.library.primitives:
        d = p.as_dict()
        print(f"  {printable(p.name, 60)}: dx {d['dx']:.4g} m, dy {d['dy']:.4g} m, dtheta "
              f"{d['dtheta']:.4g} rad in {d['duration_s']:.3g} s, effort {d['effort']:.5g}")
    for r in report.library.rejected:
        print(f"  left out {printable(r['name'], 60)}: {printable(r['reason'], 200)}")
    print(f"  wrote {printable(report.target)}/")
    return EXIT_OK


def _cmd_plan(args, limits: Limits) -> int:
    from rollerblader_ocp.app.plan import run_plan

    report = run_plan(args.plan, out=args.out, force=args.force,
                      progress=_progress(args.quiet), limits=limits,
                      animation=not args.no_animation, compile_policy=args.compile_policy)
    s = report.summary
    if args.json:
        print(json.dumps(s))
        return EXIT_OK if report.ok else EXIT_FAILED
    c, r = s["composed"], s["refined"]
    seq = printable(" -> ".join(p["name"] for p in s["primitives"]))  # names from files
    print(f"{printable(s['name'])}: {len(s['primitives'])} primitives ({seq}); "
          f"{s['search']['expanded']} nodes expanded in {s['search']['seconds']:.2f} s")
    ex, ey, eth = c["displacement_error"]
    print(f"  composed: effort {c['effort']:.6g} over {c['duration_s']:.3g} s, ends "
          f"{math.hypot(ex, ey):.3g} m and {abs(eth):.3g} rad from the goal; re-simulated as a "
          "whole, " + ("verified" if c["verified"]
                       else f"NOT verified (pose error {c['final_pose_error']:.3g})"))
    if r is not None:
        print(f"  refined: effort {r['effort']:.6g}, "
              + ("solved and verified" if r["verified"] else f"FAILED: {r['reason']}"))
    print(f"  wrote {printable(report.target)}/")
    if not report.ok:
        print(f"{PROG}: failed: {printable(args.plan)}: the refinement is not solved and "
              f"verified (plan kept in {printable(report.target)}/)", file=sys.stderr)
    return EXIT_OK if report.ok else EXIT_FAILED


COMMANDS = {"list": _cmd_list, "library": _cmd_library, "plan": _cmd_plan,
            "robots": _cmd_robots, "simulate": _cmd_simulate, "solve": _cmd_solve,
            "plot": _cmd_plot, "controllability": _cmd_controllability,
            "geometry": _cmd_geometry, "sweep": _cmd_sweep, "cache": _cmd_cache}


def _one_line(text: str) -> str:
    """One line for the terminal: whitespace runs collapsed, any other control character
    (ESC of a path's escape sequence, BEL) shown as ``?``."""
    return printable(" ".join(str(text).split())) or "(no message)"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return its exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; ``sys.argv[1:]`` if omitted.
    """
    program = argv is None  # the process ends when this returns
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        with interrupts.trapped(program=program):  # also while the libraries load
            args = _build_parser().parse_args(argv)
            limits = Limits().with_overrides(args.limit)
            return COMMANDS[args.command](args, limits)
    except InputError as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ComputationError as exc:
        print(f"{PROG}: failed: {_one_line(exc)}", file=sys.stderr)
        return EXIT_FAILED
    except (Interrupted, KeyboardInterrupt) as exc:
        code = exc.exit_code if isinstance(exc, Interrupted) else 130
        print(f"{PROG}: interrupted; nothing written", file=sys.stderr)
        if program:  # the run is over and cleaned up: end without the interpreter's
            _end_now(code)  # finalization, where a library's threads have aborted it
        return code
    except OSError as exc:  # the file system refused: a full disk fails, a bad path is input
        where = shown(str(exc.filename), 120) if exc.filename else "a file"
        text = f"{where}: {exc.strerror or exc}"
        if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EROFS):
            print(f"{PROG}: failed: cannot write {text}; the previous result is kept",
                  file=sys.stderr)
            return EXIT_FAILED
        print(f"{PROG}: error: {text}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # noqa: BLE001 - a bug: one line, the traceback on request
        if debug:
            traceback.print_exc()
        print(f"{PROG}: internal error (a bug, please report it): {type(exc).__name__}: "
              f"{_one_line(shown(str(exc), 200))} (run with --debug for the traceback)",
              file=sys.stderr)
        return EXIT_BUG


def _end_now(code: int) -> None:
    """End the process with ``code`` after flushing its streams, skipping the interpreter's
    finalization (``os._exit``).

    Notes
    -----
    After a SIGINT or SIGTERM the interpreter's shutdown has aborted the process (SIGABRT,
    "PyThreadState_Get: the function must be called with the GIL held") in a few runs of the
    interrupt campaign: a library thread (CasADi's, Dask's) still running while the runtime
    finalizes.  Everything the run owns is already committed or removed when this is called
    (atomic directories, Dask clusters and background builds are closed on the way out), so
    nothing is lost by skipping it, and the documented exit code is kept.
    """
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more can be said
            pass
    os._exit(code)


if __name__ == "__main__":
    sys.exit(main())
