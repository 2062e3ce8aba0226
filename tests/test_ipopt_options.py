"""The Ipopt option allow-list: shipped options pass, unsafe and malformed ones are refused."""

from __future__ import annotations

import math
import re
from pathlib import Path

import casadi as ca
import pytest

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.ocp.ipopt_options import ALLOWED, REFUSED, check_ipopt_options, check_option
from rollerblader_ocp.ocp.problem import BoundaryState, OcpProblem

ROOT = Path(__file__).resolve().parent.parent
SRC = "problems/x.toml"


def refusal(name: str, value: object) -> str:
    with pytest.raises(InputError) as info:
        check_option(name, value, SRC)
    text = str(info.value)
    assert text.startswith(f"{SRC}: key 'ipopt.") and "\n" not in text
    return text


def test_options_of_shipped_problems_and_benchmarks_are_allowed():
    used = set()
    for path in sorted((ROOT / "problems").glob("*.toml")):
        source = rio.resolve(str(path))
        used |= set(source.data.get("ipopt", {}))
        check_ipopt_options(source.data.get("ipopt", {}), str(path))
    for path in sorted((ROOT / "benchmarks").glob("*.py")):
        used |= set(re.findall(r'"ipopt\.([a-z_]+)"', path.read_text()))
    assert used and used <= set(ALLOWED)


@pytest.mark.parametrize(("name", "value"), [
    ("tol", 1e-10), ("tol", 1), ("max_iter", 0), ("max_iter", 5000), ("mu_strategy", "monotone"),
    ("hessian_approximation", "limited-memory"), ("linear_solver", "mumps"),
    ("bound_frac", 0.5), ("warm_start_init_point", "yes"), ("sb", "yes"),
])
def test_allowed_values_pass(name, value):
    assert check_option(name, value, SRC) == value


def test_reals_are_normalised_to_float():
    out = check_ipopt_options({"tol": 1, "max_iter": 7}, SRC)
    assert out == (("tol", 1.0), ("max_iter", 7)) and isinstance(out[0][1], float)


@pytest.mark.parametrize(("name", "reason"), [
    ("output_file", "refused: writes a file"),
    ("file_print_level", "refused: writes a file"),
    ("print_level", "refused: floods standard output"),
    ("print_user_options", "refused: floods standard output"),
    ("print_options_documentation", "refused: floods standard output"),
    ("print_timing_statistics", "refused: floods standard output"),
    ("option_file_name", "refused: reads a file"),
    ("hsllib", "refused: loads a shared library"),
    ("no_such_option", "refused: not an allowed Ipopt option"),
])
def test_unsafe_and_unknown_options_are_refused_with_a_reason(name, reason):
    assert refusal(name, "x").startswith(f"{SRC}: key 'ipopt.{name}': {reason}")


def test_exact_output_file_message():
    assert refusal("output_file", "/tmp/log") == f"{SRC}: key 'ipopt.output_file': refused: " \
        "writes a file"


@pytest.mark.parametrize(("name", "value"), [
    ("max_iter", True), ("max_iter", 1.5), ("max_iter", 3.0), ("max_iter", -1),
    ("max_iter", 10**30), ("tol", math.nan), ("tol", math.inf), ("tol", 0.0), ("tol", -1e-8),
    ("tol", "small"), ("tol", True), ("bound_frac", 0.9), ("mu_strategy", "fast"),
    ("linear_solver", "ma27"), ("linear_solver", "ma57"), ("linear_solver", "pardiso"),
    ("limited_memory_max_history", 10**6), ("mu_init", 1e300),
])
def test_bad_values_are_refused_naming_the_option(name, value):
    assert refusal(name, value).startswith(f"{SRC}: key 'ipopt.{name}': expected ")


def test_huge_values_are_not_echoed():
    text = refusal("mu_strategy", "a" * 1_000_000)
    assert len(text) < 300


def test_problem_file_with_a_refused_option(tmp_path):
    text = (ROOT / "problems" / "sideways.toml").read_text()
    path = tmp_path / "x.toml"
    path.write_text(text.replace('mu_strategy = "adaptive"', 'output_file = "/tmp/ipopt.out"'))
    with pytest.raises(rio.ProblemFileError) as info:
        rio.load_ocp_problem(rio.resolve(str(path)))
    assert str(info.value) == f"{path}: key 'ipopt.output_file': refused: writes a file"


def test_python_users_are_checked_too():
    shape = (0.0, 0.1, 0.0, 0.1)
    start, end = BoundaryState((0, 0, 0, *shape)), BoundaryState((0.1, 0, 0, *shape))
    with pytest.raises(InputError, match=r"key 'ipopt\.print_level': refused"):
        OcpProblem("x", start, end, ipopt=(("print_level", 5),))
    problem = OcpProblem("x", start, end, ipopt=(("tol", 1),))
    assert problem.ipopt == (("tol", 1.0),)


def test_no_option_is_both_allowed_and_refused():
    assert not set(ALLOWED) & set(REFUSED)


@pytest.mark.parametrize("solver", ALLOWED["linear_solver"].choices)
def test_allowed_linear_solvers_load_in_the_bundled_ipopt(solver):
    x = ca.SX.sym("x")
    opts = {"print_time": False, "ipopt": {"linear_solver": solver, "print_level": 0, "sb": "yes"}}
    nlp = ca.nlpsol("s", "ipopt", {"x": x, "f": (x - 1) ** 2}, opts)
    assert float(nlp(x0=0)["x"]) == pytest.approx(1.0)
    assert nlp.stats()["success"]
