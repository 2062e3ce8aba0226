"""The ``library`` command: a robot's motion primitives solved, verified and indexed.

Each primitive of a library file is its base OCP with the primitive's changes, solved by
:func:`rollerblader_ocp.app.solve.solve_problem` (one result directory each, on the sweep
engine's executors: in this process, or on a Dask scheduler).  Its symmetric images
(:mod:`rollerblader_ocp.planning.symmetry`) are derived and re-simulated when the library is
loaded; ``library.json`` indexes all of them.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from rollerblader_ocp.app.sweep_engine import (
    DaskExecutor,
    PointTask,
    SerialExecutor,
    probe_scheduler,
)
from rollerblader_ocp.core import interrupts
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.limits import Limits
from rollerblader_ocp.files.locations import libraries_dir
from rollerblader_ocp.inputs import problem_file
from rollerblader_ocp.inputs.library_file import LibrarySpec, PrimitiveSpec, parse_library
from rollerblader_ocp.inputs.sweep_file import SweepPoint, scheduler_address
from rollerblader_ocp.ocp.compiled import evaluation_for
from rollerblader_ocp.planning.primitive import Primitive, primitive_of
from rollerblader_ocp.results import directory as results


def library_spec(name_or_file: str, limits: Limits | None = None) -> LibrarySpec:
    """Read a library file given by name (``problems/libraries/NAME.toml``) or by path."""
    limits = limits or Limits()
    path, data = problem_file.read_named(name_or_file, libraries_dir(), "library", limits)
    return parse_library(data, path, lambda base: problem_file.problem_named_in(base, path))


def library_target(spec: LibrarySpec, out: Path | None = None) -> Path:
    """Where a library's results live (default ``results/libraries/<name>``)."""
    return Path(out) if out is not None else Path("results") / "libraries" / spec.name


def _problem(spec: LibrarySpec, prim: PrimitiveSpec, limits: Limits):
    """The primitive's problem source and its :class:`OcpProblem` (checked, not solved)."""
    source = problem_file.resolve(spec.base, limits, overrides=prim.overrides)
    with problem_file.attributed(source):
        problem, _ = problem_file.load_ocp_problem(source, limits)
    return source, problem


def _current(target: Path, source) -> bool:
    """A verified result of exactly this problem is already in ``target``."""
    try:
        summary = json.loads((target / "solution.json").read_text())
    except (OSError, ValueError):
        return False
    return (isinstance(summary, dict) and summary.get("verified") is True
            and summary.get("success") is True
            and summary.get("problem_sha256") == source.sha256)


@dataclass(frozen=True)
class LibraryReport:
    """What :func:`build_library` did: the rows of the primitives solved, and the library."""

    spec: LibrarySpec
    target: Path
    rows: tuple[dict, ...]
    library: Library


def build_library(name_or_file: str, *, out: Path | None = None, scheduler: str | None = None,
                  force: bool = False, progress: Callable[[str], None] | None = None,
                  limits: Limits | None = None, compile_policy: str | None = None
                  ) -> LibraryReport:
    """Solve every primitive of a library that has no current verified result (all of them
    with ``force``), then load the library and write ``library.json``.

    Raises
    ------
    InputError
        A bad library file, a primitive whose problem is invalid, an unreachable scheduler.
    """
    limits = limits or Limits()
    if scheduler is not None:
        scheduler_address(scheduler)
    policy = evaluation_for(compile_policy).policy
    spec = library_spec(name_or_file, limits)
    target = library_target(spec, out)
    todo = []
    for k, prim in enumerate(spec.primitives):  # every problem checked before any solve
        try:
            source, _ = _problem(spec, prim, limits)
        except InputError as exc:
            raise InputError(f"{spec.path}: primitive {prim.name!r}: {exc}") from None
        if force or not _current(target / prim.name, source):
            point = SweepPoint(k, (), prim.values)
            todo.append(PointTask(point, spec.base, str(target / prim.name), (), policy))
    if scheduler is not None and todo:
        probe_scheduler(scheduler)
    executor = DaskExecutor(scheduler) if scheduler is not None and todo else SerialExecutor()
    rows: list[dict] = []
    report = progress or (lambda _line: None)
    report(f"library {spec.name}: {len(spec.primitives)} primitives, {len(todo)} to solve "
           f"on {executor.description}")
    try:
        with interrupts.trapped(), interrupts.incremental():
            target.mkdir(parents=True, exist_ok=True)

            def done(chain_rows: list[dict]) -> None:
                for row in chain_rows:
                    rows.append(row)
                    name = spec.primitives[row["index"]].name
                    report(f"  {name}: {row['status']} (cost {row['cost']}, "
                           f"{row['wall_time_s']} s)")

            executor.run([[t] for t in todo], done)
    finally:
        executor.close()
    library = load_library(spec, target, limits)
    return LibraryReport(spec, target, tuple(rows), library)


def _recorded(target: Path) -> dict:
    """The images ``library.json`` recorded, by name (empty when there is none to trust)."""
    try:
        data = json.loads((target / "library.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    items = data.get("derived") if isinstance(data, dict) else None
    if not isinstance(items, list):
        return {}
    return {d["name"]: d for d in items if isinstance(d, dict) and isinstance(d.get("name"),
                                                                              str)}


@dataclass(frozen=True, eq=False)
class Library:
    """A loaded library: its verified primitives (solved and derived) and what was left out.

    Attributes
    ----------
    spec : LibrarySpec
        The file.
    primitives : tuple of Primitive
        Every primitive that chains and verifies, the solved ones first.
    rejected : tuple of dict
        ``{"name", "reason"}`` of each primitive or image left out.
    home : tuple of float
        The shape every primitive starts and ends at.
    """

    spec: LibrarySpec
    primitives: tuple[Primitive, ...]
    rejected: tuple[dict, ...]
    home: tuple[float, ...]
    derived: tuple[dict, ...] = ()

    def as_dict(self) -> dict:
        """``library.json``."""
        return {"name": self.spec.name, "library_file": str(self.spec.path),
                "base": self.spec.base, "robot": self.robot_name,
                "home": list(self.home), "symmetries": list(self.spec.symmetries),
                "primitives": [p.as_dict() for p in self.primitives],
                "derived": list(self.derived), "rejected": list(self.rejected)}

    @property
    def robot_name(self) -> str:
        """The robot of the primitives."""
        return self.primitives[0].trajectory.model.robot.name if self.primitives else ""


def load_library(spec: LibrarySpec, target: Path, limits: Limits | None = None) -> Library:
    """Read a library's solved primitives from ``target``, derive their images, write
    ``library.json``.

    Raises
    ------
    InputError
        A primitive's result is missing (the library is not built), or none verifies.
    """
    from rollerblader_ocp.ocp.control_model import control_model
    from rollerblader_ocp.planning.symmetry import derive

    limits = limits or Limits()
    solved, rejected, derived, problems, hashes = [], [], [], {}, {}
    home = None
    for prim in spec.primitives:
        where = target / prim.name
        if not (where / "solution.json").is_file():
            raise InputError(f"library {spec.name!r}: primitive {prim.name!r} has no result "
                             f"in {where}/; build it with 'rollerblader-ocp library "
                             f"{spec.name}'")
        source, problem = _problem(spec, prim, limits)
        home = home if home is not None else problem.start.q[3:]
        record = results.read_solution(where)
        if not record.ok or record.fine is None:
            rejected.append({"name": prim.name, "reason": "not solved and verified"})
            continue
        try:
            solved.append(primitive_of(prim.name, record.trajectory, record.fine, record.cost,
                                       home))
        except InputError as exc:
            raise InputError(f"{spec.path}: {exc}") from None
        problems[prim.name] = problem
        hashes[prim.name] = source.sha256
    images, before = [], _recorded(target)
    for p in solved:
        model = control_model("full", p.trajectory.model.robot)
        for kind in spec.symmetries:
            stamp = {"source_sha256": hashes[p.name], "source_effort": p.effort}
            old = before.get(f"{p.name}~{kind}", {})
            recorded = old.get("verified") is True and all(old.get(k) == v
                                                          for k, v in stamp.items())
            d = derive(p, kind, problems[p.name], model, recorded=recorded)
            derived.append({**d.as_dict(), **stamp,
                            **({k: old[k] for k in ("final_pose_error", "final_state_error")
                                if k in old} if recorded else {})})
            if d.verified:
                images.append(d.primitive)
            else:
                rejected.append({"name": f"{p.name}~{kind}", "reason": d.note})
    if not solved:
        raise InputError(f"library {spec.name!r}: no primitive is solved and verified")
    library = Library(spec, tuple(solved + images), tuple(rejected), tuple(home),
                      tuple(derived))
    results.write_json(target / "library.json", library.as_dict())  # no timings: the
    # same library writes the same index
    return library


__all__ = ["Library", "LibraryReport", "build_library", "library_spec", "library_target",
           "load_library"]
