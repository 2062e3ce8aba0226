"""The allow-list of Ipopt options a problem may set in its ``[ipopt]`` table.

Ipopt accepts hundreds of options; some write files (``output_file``), read files
(``option_file_name``), load shared libraries (``hsllib``) or flood standard output
(``print_level``).  A problem file is untrusted input, so only the options below pass,
each with its type and range; everything else is refused with the reason.

The linear solvers allowed are those the Ipopt bundled with CasADi actually loads:
checked with a one-variable ``nlpsol``, ``mumps`` and ``spral`` solve, while ``ma27``,
``ma57``, ``ma77``, ``ma86``, ``ma97``, ``pardiso``, ``pardisomkl`` and ``wsmp`` fail.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from rollerblader_ocp.core.errors import InputError, shown

MAX_MAGNITUDE = 1e6
"""Largest finite number (and integer) any option may take."""


@dataclass(frozen=True)
class OptionSpec:
    """Type and range of one allowed Ipopt option.

    Parameters
    ----------
    kind : str
        ``"real"``, ``"int"`` or ``"choice"``.
    lo, hi : float
        Closed range of a number (``"real"`` and ``"int"``).
    positive : bool
        Whether a real must be strictly > ``lo`` (an open lower end).
    choices : tuple of str
        The allowed strings of a ``"choice"``.
    """

    kind: str
    lo: float = 0.0
    hi: float = MAX_MAGNITUDE
    positive: bool = False
    choices: tuple[str, ...] = ()

    def describe(self) -> str:
        """What the option expects, for messages."""
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices)
        what = "an integer" if self.kind == "int" else "a finite number"
        left = "(" if self.positive else "["
        return f"{what} in {left}{self.lo:g}, {self.hi:g}]"


def _real(lo: float = 0.0, hi: float = MAX_MAGNITUDE, positive: bool = True) -> OptionSpec:
    return OptionSpec("real", lo, hi, positive)


def _int(lo: int = 0, hi: int = 1_000_000) -> OptionSpec:
    return OptionSpec("int", lo, hi)


def _choice(*choices: str) -> OptionSpec:
    return OptionSpec("choice", choices=choices)


YES_NO = _choice("yes", "no")

ALLOWED: dict[str, OptionSpec] = {
    # termination
    "tol": _real(),
    "acceptable_tol": _real(),
    "acceptable_iter": _int(),
    "acceptable_constr_viol_tol": _real(),
    "acceptable_dual_inf_tol": _real(),
    "acceptable_compl_inf_tol": _real(),
    "acceptable_obj_change_tol": _real(positive=False),
    "constr_viol_tol": _real(),
    "dual_inf_tol": _real(),
    "compl_inf_tol": _real(),
    "max_iter": _int(),
    "max_wall_time": _real(),
    "max_cpu_time": _real(),
    # barrier parameter
    "mu_strategy": _choice("monotone", "adaptive"),
    "mu_oracle": _choice("quality-function", "probing", "loqo"),
    "mu_init": _real(),
    "mu_min": _real(),
    "mu_max": _real(),
    "mu_target": _real(positive=False),
    # scaling and initialization
    "nlp_scaling_method": _choice("none", "gradient-based"),
    "nlp_scaling_max_gradient": _real(),
    "bound_push": _real(),
    "bound_frac": _real(hi=0.5),
    "bound_relax_factor": _real(positive=False),
    "honor_original_bounds": YES_NO,
    "fixed_variable_treatment": _choice("make_parameter", "make_parameter_nodual",
                                        "make_constraint", "relax_bounds"),
    "warm_start_init_point": YES_NO,
    "warm_start_bound_push": _real(),
    "warm_start_bound_frac": _real(hi=0.5),
    "warm_start_mult_bound_push": _real(),
    # Hessian and derivatives
    "hessian_approximation": _choice("exact", "limited-memory"),
    "limited_memory_max_history": _int(hi=1000),
    "jac_c_constant": YES_NO,
    "jac_d_constant": YES_NO,
    "hessian_constant": YES_NO,
    "check_derivatives_for_naninf": YES_NO,
    # linear solver (only those the bundled Ipopt loads)
    "linear_solver": _choice("mumps", "spral"),
    "mumps_pivtol": _real(hi=1.0, positive=False),
    # line search and restoration
    "max_soc": _int(hi=1000),
    "watchdog_shortened_iter_trigger": _int(hi=1000),
    "accept_every_trial_step": YES_NO,
    "expect_infeasible_problem": YES_NO,
    "start_with_resto": YES_NO,
    "recalc_y": YES_NO,
    # banner
    "sb": YES_NO,
}
"""Option name to its :class:`OptionSpec`."""

_WRITES = "writes a file"
_PRINTS = "floods standard output"
REFUSED: dict[str, str] = {
    "output_file": _WRITES,
    "file_print_level": _WRITES,
    "file_append": _WRITES,
    "option_file_name": "reads a file",
    "hsllib": "loads a shared library",
    "pardisolib": "loads a shared library",
    "print_level": _PRINTS,
    "print_user_options": _PRINTS,
    "print_options_documentation": _PRINTS,
    "print_options_mode": _PRINTS,
    "print_advanced_options": _PRINTS,
    "print_timing_statistics": _PRINTS,
    "print_info_string": _PRINTS,
    "print_frequency_iter": _PRINTS,
    "print_frequency_time": _PRINTS,
    "print_eval_error": _PRINTS,
    "derivative_test": _PRINTS,
    "derivative_test_print_all": _PRINTS,
}
"""Well-known options refused, with the reason."""


def _where(source: str, prefix: str, name: str) -> str:
    key = name if len(name) <= 60 else shown(name)
    return f"{source}: key '{prefix}{key}'"


def check_option(name: str, value: object, source: str = "ipopt options",
                 prefix: str = "ipopt.") -> str | int | float:
    """Check one Ipopt option against the allow-list.

    Parameters
    ----------
    name : str
        The option name.
    value : object
        Its value (a string, an int or a float).
    source : str
        The file (or other input) it came from, for the message.
    prefix : str
        Prepended to ``name`` in the message (the table, ``"ipopt."``).

    Returns
    -------
    str, int or float
        The value, normalised (reals as float).

    Raises
    ------
    InputError
        Refused, unknown, ill-typed or out-of-range option.
    """
    where = _where(source, prefix, str(name))
    if not isinstance(name, str):
        raise InputError(f"{where}: expected an option name (a string)")
    if name in REFUSED:
        raise InputError(f"{where}: refused: {REFUSED[name]}")
    spec = ALLOWED.get(name)
    if spec is None:
        close = difflib.get_close_matches(name, ALLOWED, n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise InputError(f"{where}: refused: not an allowed Ipopt option{hint} "
                         "(the allowed options are listed in docs/ipopt.md)")
    checked = _checked_value(spec, value)
    if checked is None:
        raise InputError(f"{where}: expected {spec.describe()}, got {shown(value)}")
    return checked


def _checked_value(spec: OptionSpec, value: object) -> str | int | float | None:
    """``value`` normalised, or None when it does not fit ``spec``."""
    if spec.kind == "choice":
        return value if isinstance(value, str) and value in spec.choices else None
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    if spec.kind == "int":
        if not isinstance(value, int) or not spec.lo <= value <= spec.hi:
            return None
        return value
    number = float(value)
    if not math.isfinite(number) or not spec.lo <= number <= spec.hi:
        return None
    if spec.positive and number <= spec.lo:
        return None
    return number


def check_ipopt_options(
    options: Mapping[str, object] | Iterable[tuple[str, object]],
    source: str = "ipopt options", prefix: str = "ipopt.",
) -> tuple[tuple[str, str | int | float], ...]:
    """Check every option of ``options`` (see :func:`check_option`).

    Parameters
    ----------
    options : mapping or iterable of (name, value)
        The options, e.g. an ``OcpProblem.ipopt`` tuple.
    source : str
        The file (or other input), for messages.
    prefix : str
        Prepended to option names in messages.

    Returns
    -------
    tuple of (str, value)
        The options, values normalised, in the given order.

    Raises
    ------
    InputError
        On the first refused option, or when an entry is not a ``(name, value)`` pair.
    """
    items = options.items() if isinstance(options, Mapping) else options
    out = []
    for item in items:
        if not (isinstance(item, tuple | list) and len(item) == 2):
            raise InputError(f"{source}: Ipopt options: expected (name, value) pairs, got "
                             f"{shown(item)}")
        name, value = item
        out.append((name, check_option(name, value, source, prefix)))
    return tuple(out)


__all__ = ["ALLOWED", "REFUSED", "OptionSpec", "check_ipopt_options", "check_option"]
