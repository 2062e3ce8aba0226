"""Property-based hostile-input tests: malformed problem files and command lines.

The generators live in ``tests/hostile_inputs.py``.  Every run must exit 1 or 2 (0 for a
file that may still be valid), never with a traceback or a signal; on failure stderr is
one line ``rollerblader-ocp: ...`` naming the file; nothing is left under ``--out``
(except the kept result of a failed solve); a subprocess answers within its time limit
under a 2 GB address-space limit.

The default run calls ``rollerblader_ocp.cli.main`` in-process and starts a handful of
subprocesses.  ``pytest -m hostile`` runs the long campaign: many more generated files,
the expensive-if-accepted cases and every command-line case, all in subprocesses.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import tomllib
from pathlib import Path

import hostile_inputs as hi
import hostile_surfaces as hs
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

FAST = settings(derandomize=True, deadline=None, max_examples=120, database=None,
                suppress_health_check=list(HealthCheck))
LONG = settings(derandomize=True, deadline=None, max_examples=600, database=None,
                suppress_health_check=list(HealthCheck))
SUBPROCESS_LONG = settings(derandomize=True, deadline=None, max_examples=150, database=None,
                           suppress_health_check=list(HealthCheck))


def _scratch() -> Path:
    return Path(tempfile.mkdtemp(prefix="hostile-"))


def _check_file_case(case: hi.Case, subprocess_run: bool = False) -> None:
    work = _scratch()
    try:
        outcome, problems = hi.run_case(case, work, subprocess_run=subprocess_run)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    assert not problems, (
        f"{case.label}\n  command: {outcome.argv}\n  exit {outcome.code}; "
        f"{'; '.join(problems)}\n  stderr: {outcome.stderr[:600]!r}\n{outcome.exception}"
    )


def _check_cli_case(case: hi.CliCase, subprocess_run: bool, timeout: float | None = None):
    work = _scratch()
    try:
        try:
            outcome, problems = hi.run_cli_case(case, work, subprocess_run, timeout)
        except FileNotFoundError as exc:  # the committed result the plot cases copy
            pytest.skip(str(exc))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    assert not problems, (
        f"{case.label}\n  command: {outcome.argv}\n  exit {outcome.code}; "
        f"{'; '.join(problems)}\n  stderr: {outcome.stderr[:600]!r}\n{outcome.exception}"
    )


# ------------------------------------------------------------------------------------------
# The generators themselves
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(hi.shipped()))
def test_serialiser_round_trips_shipped_files(name):
    text, data = hi.shipped()[name]
    assert tomllib.loads(hi.dumps(data)) == data
    cheap = hi.cheapen(data)
    assert tomllib.loads(hi.dumps(cheap)) == cheap


_toml_scalars = st.one_of(
    st.text(), st.booleans(), st.integers(), st.floats(allow_nan=False),
    st.sampled_from(hi.DATETIMES),
)
_toml_values = st.recursive(
    _toml_scalars, lambda inner: st.lists(inner, max_size=3) | st.dictionaries(
        st.text(max_size=5), inner, max_size=3), max_leaves=8)


@settings(derandomize=True, deadline=None, max_examples=200, database=None)
@given(st.dictionaries(st.text(max_size=6), _toml_values, max_size=5))
def test_serialiser_round_trips_arbitrary_tables(data):
    assert tomllib.loads(hi.dumps(data)) == data


def test_serialiser_writes_non_finite_numbers():
    parsed = tomllib.loads(hi.dumps({"t": {"a": math.nan, "b": -math.inf, "c": [math.inf]}}))
    assert math.isnan(parsed["t"]["a"]) and parsed["t"]["b"] == -math.inf


# ------------------------------------------------------------------------------------------
# Fast, in-process (the default run)
# ------------------------------------------------------------------------------------------


@FAST
@given(hi.hostile_cases(cheap=True, allow_risky=False, invalid_ocp_only=True))
def test_hostile_problem_file_in_process(case):
    _check_file_case(case)


_INPROCESS_CLI = [c for c in hi.cli_cases() if c.inprocess and c.default]
_SUBPROCESS_CLI = [c for c in hi.cli_cases() if not c.inprocess and c.default]


@pytest.mark.parametrize("case", _INPROCESS_CLI, ids=[c.label for c in _INPROCESS_CLI])
def test_hostile_command_line_in_process(case):
    _check_cli_case(case, subprocess_run=False)


# ------------------------------------------------------------------------------------------
# A handful of subprocesses: real tracebacks, C++ aborts, signals, hangs
# ------------------------------------------------------------------------------------------

_SUBPROCESS_FILES = {
    "non-UTF-8 file name": hi.Case("paper_forward: non-UTF-8 file name", "simulate",
                                   b"[simulation\n", "bad\udcffname.toml", hi.INVALID),
    "newline in file name": hi.Case("paper_forward: newline in the file name", "simulate",
                                    b"[simulation\n", "bad\nname.toml", hi.INVALID),
    "300-character missing name": hi.Case("300-character missing file name", "simulate", b"",
                                          "n" * 300, hi.INVALID, create=False),
    "inline tables 900 deep": hi.Case(
        "paper_forward: initial.x = inline tables nested 900 deep", "simulate",
        hi.dumps({**hi.base_data("paper_forward", True),
                  "initial": {"x": hi.Raw("{a = " * 900 + "1" + "}" * 900), "y": 0.0,
                              "theta": 0.0, "p": 0.0}}).encode(), "deep.toml", hi.INVALID),
    "ipopt linear_solver ma57": hi.Case(
        "forward_gait: ipopt.linear_solver = 'ma57'", "solve",
        hi.dumps({**hi.base_data("forward_gait", True),
                  "ipopt": {"linear_solver": "ma57", "max_iter": 3}}).encode(),
        "ma57.toml", hi.INVALID),
}


@pytest.mark.parametrize("key", sorted(_SUBPROCESS_FILES))
def test_hostile_problem_file_subprocess(key):
    _check_file_case(_SUBPROCESS_FILES[key], subprocess_run=True)


@pytest.mark.parametrize("case", _SUBPROCESS_CLI, ids=[c.label for c in _SUBPROCESS_CLI])
def test_hostile_command_line_subprocess(case):
    _check_cli_case(case, subprocess_run=True, timeout=15.0)


# ------------------------------------------------------------------------------------------
# The long campaign: pytest -m hostile
# ------------------------------------------------------------------------------------------


@pytest.mark.hostile
@pytest.mark.slow
@LONG
@given(hi.hostile_cases(cheap=True, allow_risky=False, invalid_ocp_only=False))
def test_hostile_problem_file_in_process_long(case):
    _check_file_case(case)


@pytest.mark.hostile
@pytest.mark.slow
@SUBPROCESS_LONG
@given(hi.hostile_cases(cheap=True, allow_risky=True, invalid_ocp_only=False))
def test_hostile_problem_file_subprocess_long(case):
    _check_file_case(case, subprocess_run=True)


@pytest.mark.hostile
@pytest.mark.slow
@pytest.mark.parametrize("case", hi.risky_cases(), ids=[c.label for c in hi.risky_cases()])
def test_expensive_if_accepted_subprocess(case):
    _check_file_case(case, subprocess_run=True)


_ALL_CLI = hi.cli_cases()


@pytest.mark.hostile
@pytest.mark.slow
@pytest.mark.parametrize("case", _ALL_CLI, ids=[c.label for c in _ALL_CLI])
def test_hostile_command_line_subprocess_long(case):
    _check_cli_case(case, subprocess_run=True)


# ------------------------------------------------------------------------------------------
# The newest surfaces (tests/hostile_surfaces.py): robot files, described-robot problems,
# sweep files and engines, geometry, controllability --robot, the cache, command flags
# ------------------------------------------------------------------------------------------

_SURFACES = hs.all_cases()
_SURFACES_FAST = [c for c in _SURFACES if c.label.endswith("[robots]")][::12]


def _check_surface_case(case: hi.CliCase) -> None:
    hi.MEMORY_LIMIT = hs.MEMORY_LIMIT
    work = _scratch()
    try:
        outcome, problems, named = hs.run_one(case, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    assert not problems, (f"{case.label}\n  command: {outcome.argv}\n  exit {outcome.code}; "
                          f"{'; '.join(problems)}\n  stderr: {outcome.stderr[:600]!r}")
    assert named, f"{case.label}: the refusal names no key: {outcome.stderr[:300]!r}"


@pytest.mark.parametrize("case", _SURFACES_FAST, ids=[c.label for c in _SURFACES_FAST])
def test_hostile_surface_sample(case):
    _check_surface_case(case)


@pytest.mark.hostile
@pytest.mark.slow
@pytest.mark.parametrize("case", _SURFACES, ids=[c.label for c in _SURFACES])
def test_hostile_surface_long(case):
    _check_surface_case(case)
