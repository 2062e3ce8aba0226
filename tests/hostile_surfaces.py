"""Hostile inputs on the newest surfaces (issue 22 item 6): robot files, described-robot
problems, sweep files and engines, geometry, ``controllability --robot``, the compile cache,
and ``simulate``/``solve``/``plot`` flags.

Cases are generated systematically, not drawn at random: every key of a shipped file
(robots/*.toml, problems/*.toml of a described robot, a small sweep file) gets every
mutation that fits it (deleted; a value of the wrong type; NaN, +-inf, huge, zero, negative;
an empty or hostile string with ESC, CR, BEL and newlines; a name that clashes with another
element, a coordinate, a problem key or a derived column), every table an unknown key, and
every flag of geometry, controllability and sweep a list of bad values.  Each case is one
:class:`hostile_inputs.CliCase` and runs as a subprocess under a time and memory limit; the
contract is :func:`hostile_inputs.violations` plus :func:`extra_violations` (exit code one
of the documented ones, no "internal error", and no file changed outside what the command
owns).

Standalone::

    nice -n 10 python tests/hostile_surfaces.py --out /tmp/surfaces.md
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import math
import os
import shlex
import shutil
import socket
import sys
import tempfile
import time
import tomllib
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path

import hostile_inputs as hi

ROOT = hi.ROOT
ROBOTS = ROOT / "robots"
MEMORY_LIMIT = 3 * 1024**3
DOCUMENTED_EXITS = {0, 1, 2, 130, 143}
HOSTILE_TEXT = "a\x1b[31mred\x1b[0m\rCR\nNL\x07bel"
NAME_CLASHES = ["q", "x", "dx", "kind", "xdot", "body", "t", "p", "u", "theta", "time"]
ENV = {"ROLLERBLADER_COMPILE": "never", "MPLBACKEND": "Agg"}

# the described robots and a problem of each that simulates cheaply
DRIVES = {
    "snakeboard": "snakeboard_drive", "trailer": "trailer_stroke",
    "chaplygin_sleigh": "sleigh_coast", "roller_racer": "roller_racer_swing",
    "wheeled_skater": "wheeled_skater_stroke", "three_skate": "three_skate_wave",
    "sleigh_rotor": "sleigh_rotor_spin", "roller_walker_4": "roller_walker_skate",
}
SOLVES = ["snakeboard_forward", "wheeled_skater_forward", "trailer_forward"]
REDUCED = ["snakeboard", "rollerblader", "wheeled_skater"]
NO_LINKS = {"chaplygin_sleigh"}


# ---------------------------------------------------------------------------------------------
# Paths into TOML data (tables and arrays of tables) and mutations
# ---------------------------------------------------------------------------------------------


def load(path: Path) -> dict:
    return tomllib.loads(path.read_text(encoding="utf-8"))


def leaf_paths(data, prefix: tuple = ()) -> list[tuple]:
    """Every non-table value's path, through arrays of tables (integer steps)."""
    out = []
    items = data.items() if isinstance(data, dict) else enumerate(data)
    for k, v in items:
        if isinstance(v, dict):
            out.extend(leaf_paths(v, (*prefix, k)))
        elif isinstance(v, list) and v and all(isinstance(e, dict) for e in v):
            out.extend(leaf_paths(v, (*prefix, k)))
        else:
            out.append((*prefix, k))
    return out


def table_paths(data, prefix: tuple = ()) -> list[tuple]:
    """Every table's path, the root included."""
    out = [prefix] if isinstance(data, dict) else []
    items = data.items() if isinstance(data, dict) else enumerate(data)
    for k, v in items:
        if isinstance(v, dict) or (isinstance(v, list) and v and
                                   all(isinstance(e, dict) for e in v)):
            out.extend(table_paths(v, (*prefix, k)))
    return out


def at(data, path: tuple):
    for k in path:
        data = data[k]
    return data


def dotted(path: tuple) -> str:
    text = ""
    for k in path:
        text += f"[{k}]" if isinstance(k, int) else (f".{k}" if text else str(k))
    return text


def mutations(value, key: str) -> list[tuple[str, object, str]]:
    """``(tag, new value or DELETE, expectation)`` for one value."""
    out: list[tuple[str, object, str]] = [("delete", DELETE, hi.MAYBE)]
    if isinstance(value, bool):
        out += [("string", "yes", hi.INVALID), ("int", 1, hi.INVALID)]
    elif isinstance(value, int | float):
        out += [("string", "big", hi.INVALID), ("bool", True, hi.INVALID),
                ("list", [value], hi.INVALID), ("table", {"a": 1}, hi.INVALID),
                ("nan", math.nan, hi.INVALID), ("inf", math.inf, hi.MAYBE),
                ("-inf", -math.inf, hi.MAYBE), ("huge", 1e308, hi.MAYBE),
                ("-huge", -1e308, hi.MAYBE), ("zero", 0.0, hi.MAYBE),
                ("negative", -1.0, hi.MAYBE), ("tiny", 5e-324, hi.MAYBE),
                ("bigint", 10**30, hi.MAYBE)]
    elif isinstance(value, str):
        # a robot file's strings are often expressions that a number may replace
        out += [("number", 1.0, hi.INVALID if key in WORDS else hi.MAYBE), ("empty", "", hi.MAYBE),
                ("hostile", HOSTILE_TEXT, hi.MAYBE), ("long", "n" * 5000, hi.MAYBE),
                ("list", [value], hi.INVALID), ("table", {"a": value}, hi.INVALID)]
    elif isinstance(value, list):
        out += [("empty-list", [], hi.MAYBE), ("string", "x", hi.INVALID),
                ("doubled", value + value, hi.MAYBE), ("nan-first", [math.nan, *value[1:]],
                                                        hi.INVALID if value else hi.MAYBE),
                ("strings", ["a"] * max(1, len(value)), hi.MAYBE),
                ("nested", [value], hi.MAYBE)]
    if key in ("name", "coordinate", "input", "parent"):
        out += [(f"name={n}", n, hi.MAYBE) for n in NAME_CLASHES]
    return out


DELETE = object()
WORDS = {"name", "parent", "coordinate", "input", "joint", "kind", "robot", "route", "model",
         "transcription", "description", "summary", "reference", "base", "key", "scale"}


def mutate(data: dict, path: tuple, value) -> dict:
    new = copy.deepcopy(data)
    parent = at(new, path[:-1])
    if value is DELETE:
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    return new


def name_clashes(data: dict) -> list[tuple[tuple, str]]:
    """Every name-like leaf set to every other name in the file: ``(path, name)``."""
    named = [p for p in leaf_paths(data) if p[-1] in ("name", "coordinate", "input")]
    names = sorted({at(data, p) for p in named if isinstance(at(data, p), str)})
    return [(p, n) for p in named for n in names if at(data, p) != n]


def file_mutations(data: dict, free: tuple[tuple, ...] = ()) -> list[tuple[str, dict, str]]:
    """``(label, mutated data, expectation)`` for every key and table of ``data``; a table in
    ``free`` takes any identifier as a key (a robot file's ``[parameters]``)."""
    out = []
    for path in leaf_paths(data):
        for tag, value, expect in mutations(at(data, path), str(path[-1])):
            out.append((f"{dotted(path)} {tag}", mutate(data, path, value), expect))
    for path in table_paths(data):
        unknown = hi.MAYBE if path in free else hi.INVALID  # a new, unused parameter
        for key, expect in (("zz_unknown", unknown), ("a\x1b[2Jb", hi.INVALID)):
            new = copy.deepcopy(data)
            at(new, path)[key] = 1
            out.append((f"{dotted(path) or '<root>'} unknown key {key!r}", new, expect))
    for path, name in name_clashes(data):
        out.append((f"{dotted(path)} clash={name}", mutate(data, path, name), hi.MAYBE))
    return out


def spread(items: Sequence, n: int) -> list:
    """``n`` items spread evenly over ``items`` (all of them when fewer)."""
    if len(items) <= n:
        return list(items)
    step = len(items) / n
    return [items[int(k * step)] for k in range(n)]


# ---------------------------------------------------------------------------------------------
# Fixtures
# ---------------------------------------------------------------------------------------------


def _write(path: Path, data: dict) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(hi.dumps(data), encoding="utf-8")
    return str(path)


def _short_simulation(data: dict) -> dict:
    data = copy.deepcopy(data)
    sim = data.get("simulation")
    if isinstance(sim, dict) and isinstance(sim.get("duration"), int | float) \
            and not isinstance(sim.get("duration"), bool):
        sim["duration"] = min(sim["duration"], 0.5) if sim["duration"] > 0 else sim["duration"]
    return data


def cheap_ocp(data: dict) -> dict:
    data = hi.cheapen(data)
    if isinstance(data.get("ocp"), dict):
        data["ocp"]["model"] = data["ocp"].get("model", "full")
    return data


def robot_case(robot: str, label: str, data: dict, expect: str, command: str) -> hi.CliCase:
    drive = DRIVES.get(robot)

    def prepare(work: Path) -> hi.Prepared:
        path = _write(work / "my_robot.toml", data)
        out = work / "outparent" / "out"
        if command == "robots" or drive is None:
            argv = ["robots", path]
        elif command == "simulate":
            problem = _short_simulation(load(ROOT / "problems" / f"{drive}.toml"))
            problem["robot"] = "my_robot.toml"
            argv = ["simulate", _write(work / "drive.toml", problem), "--out", str(out)]
        elif command == "controllability":
            argv = ["controllability", "--robot", path, "--degree", "2"]
        else:
            argv = ["geometry", "--robot", path, "--grid", "9", "--out", str(out)]
        names = [path, str(work / "drive.toml"), "--robot"]
        return hi.Prepared(argv, out=out if "--out" in argv else None, names=names,
                           env=dict(ENV), expect=expect)
    return hi.CliCase(f"robot {robot}: {label} [{command}]", prepare, inprocess=False)


def robot_cases(per_robot: int) -> list[hi.CliCase]:
    commands = ("robots", "simulate", "controllability", "geometry")
    out = []
    for path in sorted(ROBOTS.glob("*.toml")):
        muts = spread(file_mutations(load(path), free=(("parameters",),)), per_robot)
        for k, (label, data, expect) in enumerate(muts):
            out.append(robot_case(path.stem, label, data, expect, commands[k % 4]))
    return out


def problem_case(name: str, label: str, data: dict, expect: str) -> hi.CliCase:
    def prepare(work: Path) -> hi.Prepared:
        new = copy.deepcopy(data)
        robot = new.get("robot")
        if isinstance(robot, str) and robot in {p.stem for p in ROBOTS.glob("*.toml")}:
            new["robot"] = str(ROBOTS / f"{robot}.toml")
        path = _write(work / "problem.toml", new)
        out = work / "outparent" / "out"
        command = "solve" if "ocp" in load(ROOT / "problems" / f"{name}.toml") else "simulate"
        quiet = ["--quiet", "--no-animation"] if command == "solve" else []
        return hi.Prepared([command, path, "--out", str(out), *quiet], out=out, names=[path],
                           env=dict(ENV), expect=expect, timeout=40.0)
    return hi.CliCase(f"problem {name}: {label}", prepare, inprocess=False)


def problem_cases(per_problem: int) -> list[hi.CliCase]:
    out = []
    for name in [*DRIVES.values(), *SOLVES]:
        base = load(ROOT / "problems" / f"{name}.toml")
        base = cheap_ocp(base) if "ocp" in base else _short_simulation(base)
        for label, data, expect in spread(file_mutations(base), per_problem):
            if "ocp" not in base:
                data = _short_simulation(data)
            out.append(problem_case(name, label, data, expect))
    return out


# ---------------------------------------------------------------------------------------------
# Sweep files and engines
# ---------------------------------------------------------------------------------------------


def _sweep_base(work: Path) -> str:
    """A cheap base problem for sweeps (forward_gait, 8 intervals, 3 Ipopt iterations)."""
    return _write(work / "base.toml", cheap_ocp(load(ROOT / "problems" / "forward_gait.toml")))


SWEEP = {"description": "hostile sweep", "base": "BASE",
         "set": {"ocp.intervals": 8, "ocp.baseline": ""},
         "axis": [{"key": "end.dx", "values": [0.15]}],
         "mark": {"label": "x", "end.dx": 0.15}}


def _finished_sweep(target: Path) -> dict[Path, bytes]:
    """A finished sweep as the tool leaves one; its files' bytes."""
    (target / "points" / "p0000").mkdir(parents=True)
    (target / ".rollerblader-sweep").write_text("rollerblader-ocp sweep directory\n")
    (target / "sweep.csv").write_text("index,status\n0,ok\n")
    (target / "points" / "p0000" / "solution.json").write_text('{"cost": 1.0}\n')
    return {p: p.read_bytes() for p in target.rglob("*") if p.is_file()}


def sweep_case(label: str, data: dict, expect: str, flags: Sequence[str] = (),
               over_old: bool = False, timeout: float = 45.0) -> hi.CliCase:
    def prepare(work: Path) -> hi.Prepared:
        new = copy.deepcopy(data)
        if new.get("base") == "BASE":
            new["base"] = _sweep_base(work)
        path = _write(work / "sweep.toml", new)
        out = work / "outparent" / "out"
        survive = _finished_sweep(out) if over_old else {}
        argv = ["sweep", path, *flags, "--out", str(out), "--quiet"]
        if "--scheduler" not in flags and "--workers" not in flags:
            argv.insert(2, "--serial")
        return hi.Prepared(argv, out=None if over_old else out, names=[path, *flags, "--out"],
                           env=dict(ENV), survive=survive, expect=expect, timeout=timeout)
    return hi.CliCase(f"sweep: {label}", prepare, inprocess=False)


def sweep_cases(n: int) -> list[hi.CliCase]:
    out = [sweep_case(label, data, expect)
           for label, data, expect in spread(file_mutations(SWEEP), n)]
    extra = [
        ("axis key unknown", {"key": "ocp.bogus", "values": [1]}),
        ("axis key robot", {"key": "robot", "values": ["snakeboard"]}),
        ("axis range reversed", {"key": "end.dx", "range": [0.3, 0.1, 3]}),
        ("axis range 10**9 points", {"key": "end.dx", "range": [0.1, 0.3, 10**9]}),
        ("axis log of negatives", {"key": "end.dx", "range": [-1.0, 1.0, 3], "scale": "log"}),
        ("axis values and range", {"key": "end.dx", "values": [0.1], "range": [0, 1, 2]}),
        ("axis values hostile", {"key": "end.dx", "values": [HOSTILE_TEXT]}),
        ("axis key hostile", {"key": HOSTILE_TEXT, "values": [1]}),
        ("axis parameters.m negative", {"key": "parameters.m", "values": [-1.0]}),
        ("axis ipopt option", {"key": "ipopt.print_level", "values": [12]}),
    ]
    for label, axis in extra:
        data = copy.deepcopy(SWEEP)
        data["axis"] = [axis]
        out.append(sweep_case(label, data, hi.INVALID))
    two = copy.deepcopy(SWEEP)
    two["axis"] = [{"key": "end.dx", "values": [0.1]}, {"key": "end.dx", "values": [0.2]}]
    out.append(sweep_case("the same axis twice", two, hi.INVALID))
    for label, base in (("base missing", "zz_nope"), ("base a gait", "paper_forward"),
                        ("base /dev/zero", "/dev/zero"), ("base hostile", HOSTILE_TEXT),
                        ("base a directory", "/tmp")):
        data = copy.deepcopy(SWEEP)
        data["base"] = base
        out.append(sweep_case(label, data, hi.INVALID))
    return out + engine_cases()


class SilentScheduler:
    """A TCP port that takes connections (the kernel's backlog) and never speaks Dask."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"


_SILENT: list[SilentScheduler] = []


def _silent_address() -> str:
    if not _SILENT:
        _SILENT.append(SilentScheduler())
    return _SILENT[0].address


def engine_cases() -> list[hi.CliCase]:
    bad_schedulers = ["garbage", "tcp://", "tcp://127.0.0.1:0", "tcp://127.0.0.1:99999",
                      "tcp://:1", "udp://127.0.0.1:1", "tcp://127.0.0.1:1", "tcp://[::1]:1",
                      "tcp://256.256.256.256:1", "tcp://no-such-host.invalid:8786",
                      HOSTILE_TEXT, "", "tcp://127.0.0.1:1/path", "tcp://127.0.0.1:-1"]
    out = []
    for address in bad_schedulers:
        for over_old in (False, True):
            force = ("--force",) if over_old else ()
            label = f"--scheduler {address!r}" + (" --force over a sweep" if over_old else "")
            out.append(sweep_case(label, SWEEP, hi.INVALID, ("--scheduler", address, *force),
                                  over_old=over_old))
    for workers in ("0", "-1", "1000000", "1.5", "x", ""):
        out.append(sweep_case(f"--workers {workers!r}", SWEEP, hi.INVALID, ("--workers", workers)))
    out.append(sweep_case("over an old sweep without --force or --resume", SWEEP, hi.INVALID,
                          (), over_old=True))

    def silent(work: Path) -> hi.Prepared:
        case = sweep_case("silent", SWEEP, hi.INVALID,
                          ("--scheduler", _silent_address(), "--force"), over_old=True)
        return case.prepare(work)
    out.append(hi.CliCase("sweep: --scheduler that never answers, --force over a sweep",
                          silent, inprocess=False))
    out.append(sweep_case("--resume --force over a sweep", SWEEP, hi.MAYBE,
                          ("--resume", "--force")))
    return out


# ---------------------------------------------------------------------------------------------
# Flags: geometry, controllability --robot, the cache, simulate / solve / plot
# ---------------------------------------------------------------------------------------------


def _flag_case(label: str, argv: Sequence[str], expect: str = hi.INVALID, out: bool = True,
               env: dict | None = None, timeout: float = hi.TIMEOUT_S,
               setup: Callable[[Path], dict] | None = None) -> hi.CliCase:
    flags = [a for a in argv if a.startswith("--")]

    def prepare(work: Path) -> hi.Prepared:
        target = work / "outparent" / "out"
        extra_env = {**ENV, **(env or {})}
        survive = {}
        if setup is not None:
            got = setup(work)
            extra_env.update(got.get("env", {}))
            survive = got.get("survive", {})
        full = [a.replace("$W", str(work)) for a in argv]
        if out:
            full += ["--out", str(target)]
        if "solve" in full:
            full += ["--quiet", "--no-animation"]
        names = [*flags, *(k for k in extra_env if k.startswith("ROLLERBLADER_"))]
        if "--guess" in flags:  # the guess's own words: "guess 'result:DIR': ..."
            names.append("guess '")
        return hi.Prepared(full, out=target if out else None, names=names, env=extra_env,
                           survive=survive, expect=expect, timeout=timeout)
    return hi.CliCase(label, prepare, inprocess=False)


NUMBERS = ["nan", "inf", "-inf", "1e308", "-1", "0", "x", "", "1e400", HOSTILE_TEXT]


def geometry_cases() -> list[hi.CliCase]:
    out = []
    for robot in ("snakeboard", "rollerblader"):
        a, b = ("phi_f", "phi_b") if robot == "snakeboard" else ("gamma1", "gamma2")
        other = "psi" if robot == "snakeboard" else "d1"
        base = ["geometry", "--robot", robot, "--grid", "9"]
        values = {
            "--axes": [f"{a},{a}", "x,y", f"{a}", "", "zz,qq", f"{a},{b},{other}", HOSTILE_TEXT,
                       f"{a},theta"],
            "--fix": [f"{other}=nan", "zz=1", f"{other}=1e308", f"{other}", f"{a}=0.1",
                      f"{other}=1,{other}=2", HOSTILE_TEXT + "=1"],
            "--range": [f"{a}=1:0", f"{a}=nan:1", f"{a}=-1e308:1e308", f"{a}=0:0", "zz=0:1",
                        f"{a}=0", f"{a}=a:b", f"{other}=0:1"],
            "--grid": ["0", "1", "2", "-1", "1000000000", "x", "2.5"],
            "--mask": ["-1", "nan", "1e308", "inf", "x"],
            "--loop": ["nan,0", "0,0,0,0", "0,0,1e308,1e308", "0,0,-0.1,0.1", "1,2,3",
                       "0,0,inf,0.1", "x,y"],
            "--result": ["$W/nowhere", "$W", "/dev/null", "/proc/self"],
            # robots without a geometry: no reduced or kinematic connection (the sleigh),
            # one shape coordinate (the roller racer; three_skate has one since the kinematic
            # geometry of three contacts)
            "--robot": ["zz_nope", "/dev/zero", "$W", "chaplygin_sleigh", "roller_racer",
                        HOSTILE_TEXT],
        }
        for flag, vals in values.items():
            for v in vals:
                argv = [*base[:1], *(base[1:3] if flag != "--robot" else []), *base[3:],
                        flag, v]
                if flag == "--grid":
                    argv = ["geometry", "--robot", robot, "--grid", v]
                out.append(_flag_case(f"geometry --robot {robot} {flag} {v!r}", argv))
    return out


def controllability_cases() -> list[hi.CliCase]:
    out = []
    robots = sorted(p.stem for p in ROBOTS.glob("*.toml"))
    for robot in robots:
        base = ["controllability", "--robot", robot]
        for flag, vals in (("--shape", ["nan", "1e308,0", "x", "", "0,0,0,0,0,0,0,0,0"]),
                           ("--degree", ["0", "-1", "x", "100"]),
                           ("--model", ["bogus", "kinematic", "reduced"]),
                           ("--velocity", ["nan", "1,2,3,4,5,6,7,8,9,10,11,12,13,14", "x"])):
            for v in vals:
                argv = [*base, flag, v]
                if flag != "--degree":
                    argv += ["--degree", "1"]
                expect = hi.MAYBE if flag == "--model" and v != "bogus" else hi.INVALID
                if robot in NO_LINKS and (flag, v) in (("--shape", ""), ("--degree", "100")):
                    expect = hi.MAYBE  # no coordinates, so no shape; no inputs, no brackets
                out.append(_flag_case(f"controllability --robot {robot} {flag} {v!r}", argv,
                                      expect=expect, out=False))
    for v in ("zz_nope", "/dev/zero", "$W", "", HOSTILE_TEXT, "../robots/snakeboard"):
        out.append(_flag_case(f"controllability --robot {v!r}",
                              ["controllability", "--robot", v], out=False))
    return out


def _cache_setup(kind: str) -> Callable[[Path], dict]:
    def setup(work: Path) -> dict:
        cache = work / "cache"
        if kind == "file":
            cache.write_bytes(b"not a directory\n")
            return {"env": {"ROLLERBLADER_CACHE": str(cache)},
                    "survive": {cache: cache.read_bytes()}}
        if kind in ("/proc", "/dev/null", "/"):
            return {"env": {"ROLLERBLADER_CACHE": kind}}
        cache.mkdir()
        key = "0" * 64
        if kind == "garbage":
            (cache / f"{key}.so").write_bytes(os.urandom(4096))
            (cache / f"{key}.json").write_text("{not json")
            (cache / f"{key}.failed").write_text(HOSTILE_TEXT)
            (cache / f"{key}.seen").write_bytes(b"x" * 10**6)
            (cache / "zz.txt").write_text("mine\n")
        elif kind == "read-only":
            cache.chmod(0o500)
        elif kind == "symlink-loop":
            cache.rmdir()
            cache.symlink_to(cache)
        survive = {p: p.read_bytes() for p in cache.glob("zz*")} if cache.is_dir() else {}
        return {"env": {"ROLLERBLADER_CACHE": str(cache)}, "survive": survive}
    return setup


def cache_cases() -> list[hi.CliCase]:
    out = []
    for kind in ("file", "/proc", "/dev/null", "/", "garbage", "read-only", "symlink-loop"):
        for policy in ("auto", "never"):
            out.append(_flag_case(f"cache {kind}, solve --compile {policy}",
                                  ["solve", "$W/cheap.toml", "--compile", policy],
                                  expect=hi.MAYBE, setup=_both(_cache_setup(kind), _cheap),
                                  env={"ROLLERBLADER_COMPILE": policy}, timeout=40.0))
    for policy in ("bogus", "", HOSTILE_TEXT, "ALWAYS"):
        out.append(_flag_case(f"--compile {policy!r}",
                              ["solve", "$W/cheap.toml", "--compile", policy],
                              setup=_cheap, timeout=40.0))
        out.append(_flag_case(f"ROLLERBLADER_COMPILE={policy!r}", ["solve", "$W/cheap.toml"],
                              expect=hi.MAYBE, setup=_cheap,
                              env={"ROLLERBLADER_COMPILE": policy}, timeout=40.0))
    return out


def _cheap(work: Path) -> dict:
    _write(work / "cheap.toml", cheap_ocp(load(ROOT / "problems" / "forward_gait.toml")))
    return {}


def _both(*setups: Callable[[Path], dict]) -> Callable[[Path], dict]:
    def setup(work: Path) -> dict:
        merged: dict = {"env": {}, "survive": {}}
        for s in setups:
            got = s(work)
            merged["env"].update(got.get("env", {}))
            merged["survive"].update(got.get("survive", {}))
        return merged
    return setup


def command_cases() -> list[hi.CliCase]:
    out = []
    for name in ("snakeboard_drive", "sleigh_coast", "trailer_stroke"):
        for flag, vals in (("--duration", NUMBERS), ("--steps-per-second", NUMBERS[:8]),
                           ("--route", ["bogus", "reduced", "full", "kinematic", ""])):
            for v in vals:
                expect = hi.MAYBE if flag == "--route" and v in ("reduced", "full",
                                                                 "kinematic") else hi.INVALID
                if flag == "--duration" and v in ("0", "1e308", "-1"):
                    expect = hi.INVALID
                out.append(_flag_case(f"simulate {name} {flag} {v!r}",
                                      ["simulate", name, flag, v, *(("--duration", "0.3")
                                       if flag != "--duration" else ())], expect=expect))
    for flag, vals in (("--set", ["zz=1", "ocp.intervals=nan", "ocp.intervals=0",
                                  "keep_out=[{center=[0.25,0.0],radius=-1}]", "=1", "a",
                                  HOSTILE_TEXT + "=1", "robot='trailer'", "ocp.model='bogus'",
                                  "end.dx=1e308", "start.kind='periodic'"]),
                       ("--guess", ["result:$W/nowhere", "result:/dev/null", "gait:zz",
                                    "shape:zz", "bogus", "", "result:$W"]),
                       ("--jobs", ["0", "-1", "x", "100000"]),
                       ("--limit", ["zz=1", "intervals=-1", "intervals=x", "intervals"])):
        for v in vals:
            argv = ["solve", "$W/cheap.toml", flag, v]
            if flag == "--limit":
                argv = ["--limit", v, "solve", "$W/cheap.toml"]
            out.append(_flag_case(f"solve {flag} {v!r}", argv, setup=_cheap, timeout=40.0,
                                  expect=hi.MAYBE if v == "start.kind='periodic'" else
                                  hi.INVALID))
    for name in ("snakeboard_forward", "trailer_forward", "wheeled_skater_forward"):
        for kind in ("missing-robot", "foreign-robot", "csv-nan", "csv-columns", "json-robot"):
            out.append(hi.CliCase(f"plot {name}: {kind}", _plot_robot(name, kind),
                                  inprocess=False))
    return out


def _plot_robot(name: str, kind: str) -> Callable[[Path], hi.Prepared]:
    def prepare(work: Path) -> hi.Prepared:
        import json

        src = ROOT / "results" / name
        rd = work / "result"
        shutil.copytree(src, rd)
        summary_path = rd / "solution.json"
        summary = json.loads(summary_path.read_text())
        traj = rd / "trajectory.csv"
        if kind == "missing-robot":
            summary["robot_file"] = str(work / "nowhere.toml")
            summary["robot"] = "zz_nope"
        elif kind == "foreign-robot":
            summary["robot"] = "chaplygin_sleigh"
        elif kind == "json-robot":
            summary["robot"] = {"name": HOSTILE_TEXT}
        elif kind == "csv-nan":
            lines = traj.read_text().splitlines(keepends=True)
            lines[3] = ",".join(["nan"] * len(lines[3].split(","))) + "\n"
            traj.write_text("".join(lines))
        elif kind == "csv-columns":
            lines = traj.read_text().splitlines(keepends=True)
            lines[0] = lines[0].replace(lines[0].split(",")[1], "zz", 1)
            traj.write_text("".join(lines))
        summary_path.write_text(json.dumps(summary))
        # plot owns the figures it redraws (the committed ones may come from older code);
        # everything else of the result must stay as it was
        before = {p: p.read_bytes() for p in rd.iterdir()
                  if p.is_file() and p.suffix not in (".png", ".gif")}
        return hi.Prepared(["plot", str(rd), "--no-animation"], names=[str(rd)],
                           survive=before, unchanged_dirs=[rd], env=dict(ENV),
                           expect=hi.MAYBE)
    return prepare


# ---------------------------------------------------------------------------------------------
# All cases, the extra contract, the campaign
# ---------------------------------------------------------------------------------------------


def all_cases(per_robot: int = 40, per_problem: int = 22, sweeps: int = 70) -> list[hi.CliCase]:
    """Every surface's cases, in a fixed order."""
    return [*robot_cases(per_robot), *problem_cases(per_problem), *sweep_cases(sweeps),
            *geometry_cases(), *controllability_cases(), *cache_cases(), *command_cases()]


def _snapshot(work: Path, skip: Sequence[Path]) -> dict[str, str]:
    seen = {}
    for path in work.rglob("*"):
        if any(path == s or s in path.parents for s in skip) or path.name.startswith(".tmp-"):
            continue
        if path.is_file() and not path.is_symlink():
            try:
                seen[str(path.relative_to(work))] = hashlib.sha256(path.read_bytes()).hexdigest()
            except OSError:
                continue
    return seen


def key_named(label: str, stderr: str) -> bool:
    """Whether a refusal of a file-mutation case names the mutated key (any of its parts)."""
    if ": " not in label:
        return True
    if label.startswith("plot "):  # a damaged result: its key or its CSV column
        return "key '" in stderr or "column" in stderr
    where = label.split(": ", 1)[1].split(" ")[0]
    if where.startswith("--"):
        return where in stderr
    parts = [p for p in where.replace("[", ".").replace("]", "").split(".")
             if p and not p.isdigit() and p != "<root>"]
    return not parts or "key '" in stderr or any(p in stderr for p in parts)


_SHIPPED: dict[tuple[str, str], str] = {}


def shipped_refusal(label: str, stderr: str, scratch: Path) -> bool:
    """Whether a robot case's refusal is the one the shipped robot file gets from the same
    command (``geometry`` of a robot with no reduced model, ...): it does not come from the
    mutation, so it need not name the mutated key.  The shipped file runs once per robot
    and command, in the same fixture layout (paths replaced by ``WORK``)."""
    head, _, rest = label.partition(": ")
    if not head.startswith("robot ") or not rest.endswith("]"):
        return False
    robot, command = head.removeprefix("robot "), rest.rsplit("[", 1)[1][:-1]
    if (robot, command) not in _SHIPPED:
        work = scratch / f"shipped-{robot}-{command}"
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
        case = robot_case(robot, "shipped", load(ROBOTS / f"{robot}.toml"), hi.MAYBE, command)
        p = case.prepare(work)
        got = hi.run_subprocess(p.argv, work, p.env, timeout=p.timeout)
        _SHIPPED[robot, command] = got.stderr.replace(str(work), "WORK") if got.code == 2 else ""
        shutil.rmtree(work, ignore_errors=True)
    shipped = _SHIPPED[robot, command]
    return bool(shipped) and _normalised(stderr) == _normalised(shipped)


def _normalised(stderr: str) -> str:
    """A refusal with its fixture directory (``.../runNNNN`` or ``WORK``) as ``WORK``."""
    return " ".join(part if "/run" not in part and not part.startswith("WORK") else
                    "WORK" + part.rsplit("/", 1)[-1] for part in stderr.split())


def extra_violations(outcome: hi.Outcome) -> list[str]:
    found = []
    if outcome.code is not None and outcome.code >= 0 and outcome.code not in DOCUMENTED_EXITS:
        found.append(f"undocumented exit code {outcome.code}")
    if "internal error" in outcome.stderr:
        found.append("internal error")
    if outcome.maxrss_kb > MEMORY_LIMIT // 1024:
        found.append("over 3 GB")
    return found


def run_one(case: hi.CliCase, work: Path) -> tuple[hi.Outcome, list[str], bool]:
    """Run ``case`` in ``work``: its outcome, its violations, whether a refusal names its key."""
    skip = [work / "outparent", work / "cache", work / "result"]
    p = case.prepare(work)
    if p.out is not None:
        p.out.parent.mkdir(parents=True, exist_ok=True)
    before_dirs = {d: {x.name for x in d.iterdir()} for d in p.unchanged_dirs}
    before = _snapshot(work, skip)
    outcome = hi.run_subprocess(p.argv, work, p.env, timeout=p.timeout)
    command = p.argv[0] if p.argv else ""
    if command == "sweep":  # a failed sweep (exit 1) keeps its table, as a failed solve does
        command = "solve"
    problems = hi.violations(outcome, p.expect, command, p.names, p.out, p.survive,
                             before_dirs, timeout=p.timeout)
    problems += extra_violations(outcome)
    after = _snapshot(work, skip)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    if changed:
        problems.append(f"changed a file it does not own ({changed[0]})")
    named = (outcome.code != 2 or key_named(case.label, outcome.stderr)
             or shipped_refusal(case.label, outcome.stderr, work.parent))
    return outcome, problems, named


def campaign(cases: Sequence[hi.CliCase], scratch: Path, report: Path) -> dict[str, int]:
    """Run every case, one at a time; write a Markdown report; return the counts."""
    hi.MEMORY_LIMIT = MEMORY_LIMIT
    rows = []
    start = time.monotonic()
    for i, case in enumerate(cases):
        work = scratch / f"run{i:04d}"
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
        try:
            outcome, problems, named = run_one(case, work)
        except Exception as exc:  # noqa: BLE001 - a fixture failed: report it and go on
            outcome, problems, named = hi.Outcome([], None, "", "", 0.0), [f"harness: {exc}"], True
        rows.append((i, case.label, outcome, problems, named))
        mark = "FAIL" if problems else ("nokey" if not named else "ok")
        print(f"[{i + 1}/{len(cases)}] {mark:5s} {outcome.code!s:>4} {outcome.wall_s:5.1f}s "
              f"{case.label[:100]!r}", file=sys.stderr, flush=True)
        if not problems:
            shutil.rmtree(work, ignore_errors=True)
    counts = _counts(rows)
    report.parent.mkdir(parents=True, exist_ok=True)
    report.write_text(_report(rows, counts, time.monotonic() - start), encoding="utf-8",
                      errors="backslashreplace")
    return counts


def _counts(rows) -> dict[str, int]:
    outs = [r[2] for r in rows]
    return {
        "cases": len(rows), "breaking the contract": sum(bool(r[3]) for r in rows),
        "internal errors": sum("internal error" in o.stderr for o in outs),
        "tracebacks": sum("Traceback" in o.stderr for o in outs),
        "hangs (timed out)": sum(o.timed_out for o in outs),
        "invalid accepted (exit 0)": sum(any(p.startswith("exit code 0") for p in r[3])
                                         for r in rows),
        "multi-line refusals": sum(any("stderr has" in p for p in r[3]) for r in rows),
        "refusals not naming the file or flag": sum(any("name the file" in p for p in r[3])
                                                    for r in rows),
        "refusals not naming the key": sum(not r[4] for r in rows),
        "files changed outside what the command owns": sum(
            any(p.startswith(("changed", "destroyed", "wrote", "left")) for p in r[3])
            for r in rows),
        "over 3 GB": sum(any("3 GB" in p or "memory" in p for p in r[3]) for r in rows),
        "refused (exit 2)": sum(o.code == 2 for o in outs),
        "accepted (exit 0)": sum(o.code == 0 for o in outs),
        "failed computations (exit 1)": sum(o.code == 1 for o in outs),
    }


def _report(rows, counts: dict[str, int], seconds: float) -> str:
    lines = ["# Hostile surfaces campaign", "",
             f"{len(rows)} cases, one at a time, each a subprocess under a 3 GB address-space "
             f"limit and a 30-45 s timeout; {seconds:.0f} s in all.", "",
             "| measure | count |", "|---|---|",
             *[f"| {k} | {v} |" for k, v in counts.items()], "",
             "## Cases breaking the contract", ""]
    for i, label, o, problems, _ in rows:
        if problems:
            lines.append(f"* run{i:04d} `{label[:120]!r}`: exit {o.code}; "
                         f"{'; '.join(problems)}; stderr `{o.stderr.strip()[:300]!r}`")
    lines += ["", "## Refusals not naming the key", ""]
    for i, label, o, _, named in rows:
        if not named:
            lines.append(f"* run{i:04d} `{label[:120]!r}`: `{o.stderr.strip()[:300]!r}`")
    by_surface = Counter(label.split(":")[0].split(" ")[0] for _, label, *_ in rows)
    lines += ["", "## Cases by surface", "", *[f"* {k}: {v}" for k, v in by_surface.items()],
              ""]
    return "\n".join(lines)


def _main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="hostile surfaces campaign")
    parser.add_argument("--out", type=Path, required=True, help="Markdown report to write")
    parser.add_argument("--scratch", type=Path, help="work directory (default: under /tmp)")
    parser.add_argument("--only", help="run only the cases whose label contains this")
    parser.add_argument("--list", action="store_true", help="print the labels and stop")
    parser.add_argument("--labels", type=Path, help="run only the cases labelled in this file")
    args = parser.parse_args(argv)
    cases = all_cases()
    if args.only:
        cases = [c for c in cases if args.only in c.label]
    if args.labels:
        wanted = set(args.labels.read_text(encoding="utf-8").splitlines())
        cases = [c for c in cases if repr(c.label) in wanted or c.label in wanted]
    if args.list:
        for c in cases:
            print(shlex.quote(c.label))
        print(f"{len(cases)} cases", file=sys.stderr)
        return 0
    scratch = args.scratch or Path(tempfile.mkdtemp(prefix="hostile-surfaces-"))
    counts = campaign(cases, scratch, args.out)
    print(f"wrote {args.out} (work in {scratch}): {counts}", file=sys.stderr)
    return 1 if counts["breaking the contract"] else 0


if __name__ == "__main__":
    sys.exit(_main())
