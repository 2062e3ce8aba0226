"""The ``plan`` command: a route between obstacles composed of a library's primitives, then
refined by one OCP over the whole plan.

A plan directory holds ``plan.json`` and ``plan.png``; ``composed/``, the chained primitives
as one result (re-simulated as a whole, like every solve); ``refine.toml``, the OCP over the
whole plan (start and goal at rest at the home shape, the disks at every node, the composed
plan as its guess, the intermediate stops released); and ``refined/``, its solved result.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from rollerblader_ocp.app import console
from rollerblader_ocp.app.library import (
    Library,
    build_library,
    library_spec,
    library_target,
    load_library,
)
from rollerblader_ocp.app.run import output_dir
from rollerblader_ocp.app.solve import solve_problem, write_solved
from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import ComputationError, InputError
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.files.locations import plans_dir
from rollerblader_ocp.files.toml_text import toml_document
from rollerblader_ocp.files.writer import atomic_directory, write_text_atomic
from rollerblader_ocp.inputs import problem_file
from rollerblader_ocp.inputs.plan_file import PlanSpec, parse_plan
from rollerblader_ocp.ocp.constraint import body_names, kept_names
from rollerblader_ocp.planning.composition import Composition
from rollerblader_ocp.planning.primitive import wrap
from rollerblader_ocp.planning.search import Disk, SearchResult, search
from rollerblader_ocp.results import directory as results
from rollerblader_ocp.robot.registry import robot_reference


def plan_spec(name_or_file: str, limits: Limits | None = None) -> PlanSpec:
    """Read a plan file given by name (``problems/plans/NAME.toml``) or by path."""
    path, data = problem_file.read_named(name_or_file, plans_dir(), "plan", limits or Limits())
    return parse_plan(data, path)


def _disks(spec: PlanSpec, library: Library) -> tuple[Disk, ...]:
    """The plan's keep-out disks with their swept elements, the start and goal checked clear."""
    robot = library.primitives[0].trajectory.model.robot
    contacts = tuple((c.name, c.kind) for c in robot.contacts)
    allowed = body_names(contacts)
    disks = []
    for k, disk in enumerate(spec.keep_out):
        if disk.body not in allowed:
            raise InputError(f"{spec.path}: key 'keep_out[{k}].body': expected one of "
                             f"{', '.join(allowed)}, got {disk.body!r}")
        disks.append(Disk(disk.center, disk.radius, kept_names(disk.body, contacts)))
    home = library.primitives[0].swept  # row 0: the home configuration in its own frame
    for which, pose in (("start", spec.query.start), ("goal", spec.query.goal)):
        x, y, theta = pose
        c, s = math.cos(theta), math.sin(theta)
        for k, disk in enumerate(disks):
            for name in disk.elements:
                px, py = home[name][0]
                d = math.hypot(x + c * px - s * py - disk.center[0],
                               y + s * px + c * py - disk.center[1])
                if d < disk.radius:
                    raise InputError(f"{spec.path}: the robot at its {which} pose ({name}) is "
                                     f"inside keep_out[{k}] (distance {d:.3g} m < radius "
                                     f"{disk.radius:g} m)")
    return tuple(disks)


def _library(spec: PlanSpec, limits: Limits, progress) -> Library:
    """The plan's library, loaded; built first when a primitive has no result yet."""
    lib = library_spec(spec.library, limits)
    target = library_target(lib)
    if all((target / p.name / "solution.json").is_file() for p in lib.primitives):
        return load_library(lib, target, limits)
    return build_library(spec.library, progress=progress, limits=limits).library


def _interval(library: Library) -> float:
    """The interval length every primitive shares (a composed plan is on one grid)."""
    hs = [p.duration / (p.trajectory.n - 1) for p in library.primitives]
    if max(hs) - min(hs) > 1e-9 * max(hs):
        names = ", ".join(f"{p.name} {h:.6g} s" for p, h in zip(library.primitives, hs,
                                                                 strict=True))
        raise InputError(f"library {library.spec.name!r}: the primitives' intervals differ "
                         f"({names}); give every primitive the same horizon / intervals")
    return hs[0]


def refine_problem(spec: PlanSpec, library: Library, plan: Composition, limits: Limits) -> dict:
    """``refine.toml``: the library's base OCP from the plan's start to its goal, at rest at
    the home shape, over the composed duration and grid, past the disks, guessed from
    ``composed/`` (a result beside the file)."""
    base = problem_file.resolve(library.spec.base, limits)
    data = {k: v for k, v in base.data.items() if k not in ("start", "end", "keep_out",
                                                            "guess", "description")}
    robot = library.primitives[0].trajectory.model.robot
    reference = robot_reference(robot)  # the base's own (relative) key would not resolve here
    if reference != robot.name or "robot" in data:
        data["robot"] = reference
    coordinates = dict(zip(robot.coordinates, (float(v) for v in library.home), strict=True))
    ocp = {k: v for k, v in data.get("ocp", {}).items() if k != "baseline"}
    ocp.update(horizon=plan.duration, intervals=sum(p.trajectory.n - 1 for p in
                                                    plan.primitives))
    x, y, theta = spec.query.start
    gx, gy, gtheta = spec.query.goal
    out = {"description": f"refinement of plan {spec.name}: one OCP over the composed plan",
           **{k: v for k, v in data.items() if k not in ("ocp",)}, "ocp": ocp,
           "start": {"x": x, "y": y, "theta": theta, **coordinates},
           "end": {"x": gx, "y": gy, "theta": gtheta, **coordinates},
           "guess": {"candidates": ["result:composed"]}}
    if spec.keep_out:
        out["keep_out"] = [d.as_dict() for d in spec.keep_out]
    return out


def _composed_solution(plan: Composition, problem, name: str, home):
    """The composed plan as a solution of the refinement's problem: its controls
    re-simulated as a whole from the start (:func:`.ocp.verify.verify`) against where the
    primitives say it ends (at rest at the home shape, within the goal's tolerance)."""
    from rollerblader_ocp.ocp.attempt import Attempt
    from rollerblader_ocp.ocp.control_model import control_model
    from rollerblader_ocp.ocp.problem import RobotState
    from rollerblader_ocp.ocp.solution import OcpSolution
    from rollerblader_ocp.ocp.transcription import NlpResult
    from rollerblader_ocp.ocp.verify import verify

    model = control_model(problem.model, problem.robot)
    traj = plan.trajectory()
    X = np.vstack([model.encode_loose(traj.q[k], traj.qdot[k]) for k in range(traj.n)])
    own_end = replace(problem, end=RobotState(tuple(plan.poses[-1]) + tuple(home)))
    ver = verify(own_end, model, X, traj.u, t=traj.t)
    status = f"composed of {len(plan.primitives)} primitives"
    res = NlpResult(traj.t, X, traj.u, plan.effort, status, True, 0, 0.0, {})
    attempt = Attempt("composed", res, ver)
    return OcpSolution(name=name, model=problem.model, trajectory=traj, X=X, winner=attempt,
                       verification=ver, attempts=(attempt,), build_time_s=0.0,
                       obstacles=tuple((d.center, d.radius) for d in problem.keep_out))


@dataclass(frozen=True)
class PlanReport:
    """What :func:`run_plan` produced: ``plan.json`` as a dict, and where."""

    summary: dict
    target: Path

    @property
    def ok(self) -> bool:
        """Found, and (when refined) the refinement solved and verified."""
        return bool(self.summary["ok"])


def run_plan(name_or_file: str, *, out: Path | None = None, force: bool = False,
             progress: Callable[[str], None] | None = None, limits: Limits | None = None,
             animation: bool = True, compile_policy: str | None = None) -> PlanReport:
    """Search the plan, compose it, refine it, and write the plan directory.

    Raises
    ------
    InputError
        A bad plan or library file, a start or goal inside a disk, an unusable ``out``.
    ComputationError
        No sequence of primitives reaches the goal within the search budget (the closest
        pose found is in the message).
    """
    limits = limits or Limits()
    report = progress or (lambda _line: None)
    with interrupts.trapped(), interrupts.incremental():
        spec = plan_spec(name_or_file, limits)
        library = _library(spec, limits, report)
        disks = _disks(spec, library)
        _interval(library)
        target = output_dir(out or Path("results") / "plans" / spec.name, spec.name, force,
                            "plan.json")
        query = replace(spec.query, disks=disks)
        report(f"plan {spec.name}: searching {len(library.primitives)} primitives of "
               f"{library.spec.name}")
        found = search(library.primitives, query)
        report(f"plan {spec.name}: {'found' if found.found else 'not found'}, "
               f"{len(found.sequence)} primitives, {found.expanded} nodes expanded in "
               f"{found.seconds:.2f} s")
        if not found.found:
            gap = math.hypot(found.closest[0] - query.goal[0], found.closest[1] - query.goal[1])
            raise ComputationError(
                f"{spec.path}: no sequence of primitives reaches the goal within the search "
                f"budget ({found.expanded} nodes expanded); the closest pose found is "
                f"({found.closest[0]:.4g}, {found.closest[1]:.4g}, {found.closest[2]:.4g}), "
                f"{gap:.3g} m from the goal")
        plan = Composition(tuple(library.primitives[i] for i in found.sequence),
                           query.start)
        with atomic_directory(target, final=True) as tmp:
            summary = _write_plan(spec, library, plan, found, tmp, limits, report, animation,
                                  compile_policy)
        summary["result_dir"] = str(target)
        return PlanReport(summary, target)


def _write_plan(spec: PlanSpec, library: Library, plan: Composition, found: SearchResult,
                tmp: Path, limits: Limits, report, animation: bool, compile_policy) -> dict:
    """Everything of a plan directory, in ``tmp``."""
    started = time.perf_counter()
    write_text_atomic(tmp / "refine.toml", toml_document(refine_problem(spec, library, plan,
                                                                        limits)))
    source = problem_file.resolve(str(tmp / "refine.toml"), limits)
    with problem_file.attributed(source):
        problem, _ = problem_file.load_ocp_problem(source, limits)
    composed = _composed_solution(plan, problem, f"{spec.name}_composed", library.home)
    with console.captured():
        write_solved(composed, problem, source, tmp / "composed", animation=False)
    refined = None
    if spec.refine:
        report(f"plan {spec.name}: refining over {plan.duration:g} s, "
               f"{problem.intervals} intervals")
        refined = solve_problem(str(tmp / "refine.toml"), out=tmp / "refined",
                                progress=report, animation=animation, limits=limits, jobs=1,
                                compile_policy=compile_policy)
    summary = plan_summary(spec, library, plan, found, composed, refined)
    summary["seconds"] = time.perf_counter() - started + found.seconds
    results.write_json(tmp / "plan.json", summary)
    plan_figures(tmp)
    return summary


def plan_figures(directory: Path) -> list[Path]:
    """Draw ``plan.png`` of a plan directory from its files (``plan.json``, ``composed/``,
    ``refined/``): what ``solve`` drew and ``plot`` draws again."""
    import json

    from rollerblader_ocp.figures.plan import plot_plan

    directory = Path(directory)
    try:
        plan = json.loads((directory / "plan.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"{directory}/plan.json: not a plan summary ({exc})") from None
    composed = results.read_solution(directory / "composed")
    refined = (results.read_solution(directory / "refined")
               if (directory / "refined" / "solution.json").is_file() else None)
    with console.captured():
        plot_plan(plan, composed, refined, directory / "plan.png")
    return [directory / "plan.png"]


def plan_summary(spec: PlanSpec, library: Library, plan: Composition, found: SearchResult,
                 composed, refined) -> dict:
    """``plan.json``."""
    q = spec.query
    end = plan.poses[-1]
    error = [end[0] - q.goal[0], end[1] - q.goal[1], wrap(end[2] - q.goal[2])]
    v = composed.verification
    out = {
        "name": spec.name, "kind": "plan", "plan_file": problem_file.display_path(spec.path),
        "description": spec.description, "library": library.spec.name,
        "robot": library.robot_name,
        "query": {"start": list(q.start), "goal": list(q.goal),
                  "tolerance": list(q.tolerance), "lattice": list(q.lattice),
                  "cost": {"effort": q.cost[0], "time": q.cost[1]}, "budget": q.budget},
        "keep_out": [d.as_dict() for d in spec.keep_out],
        "search": found.as_dict(library.primitives),
        "primitives": [{**p.as_dict(), "pose": list(pose)}
                       for p, pose in zip(plan.primitives, plan.poses, strict=False)],
        "composed": {"effort": plan.effort, "duration_s": plan.duration,
                     "end_pose": list(end), "displacement_error": error,
                     "verified": bool(v.verified), "final_pose_error": v.final_pose_error,
                     "min_keep_out_clearance": v.min_keep_out_clearance},
        "refined": None,
    }
    ok = True
    if refined is not None:
        s = refined.summary
        out["refined"] = {"effort": s["cost"], "verified": refined.ok, "reason": s["reason"],
                          "final_pose_error": s["verification"]["final_pose_error"],
                          "min_keep_out_clearance":
                              s["verification"]["min_keep_out_clearance"],
                          "iterations": s["iterations"], "wall_time_s": s["wall_time_s"]}
        ok = refined.ok
    out["ok"] = ok
    return out


__all__ = ["PlanReport", "plan_figures", "plan_spec", "plan_summary", "refine_problem",
           "run_plan"]
