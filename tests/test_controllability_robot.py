"""Controllability of described robots: the rollerblader's description against the paper's
hand-written model, the snakeboard's ranks, the sleigh without inputs, the CLI."""

from __future__ import annotations

import pytest

from rollerblader_ocp.cli import main
from rollerblader_ocp.controllability.report import to_markdown
from rollerblader_ocp.controllability.robot import robot_report
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.paper.controllability import rollerblader_report
from rollerblader_ocp.robot.registry import load_robot


@pytest.mark.parametrize("model", ["full", "reduced"])
def test_the_described_rollerblader_gets_the_hand_written_verdict(model):
    shape = (0.4, 0.12, -0.4, 0.12)
    ours = robot_report(load_robot("rollerblader"), shape, model, 4)
    theirs = rollerblader_report(shape, model, 4)
    assert ours["rank_by_degree"] == theirs["rank_by_degree"]
    assert ours["verdict"] == theirs["verdict"]
    assert ours["state_names"] == theirs["state_names"]
    # the posings differ (the oracle's by hand); their physical readings agree exactly
    assert ours["physical_reading"] == theirs["physical_reading"]


def test_snakeboard_with_turned_wheels_is_stlc_at_degree_4():
    rep = robot_report(load_robot("snakeboard"), (0.0, 0.3, -0.3), "full", 4)
    assert rep["rank_by_degree"] == [3, 6, 7, 10]  # state (q, v): 6 + 4
    assert rep["verdict"] == "STLC"


def test_snakeboard_with_straight_wheels_needs_higher_brackets():
    # with both axles straight the board can only roll along itself: y and theta are
    # reached by brackets of degree 6 only
    rep = robot_report(load_robot("snakeboard"), (0.0, 0.0, 0.0), "full", 5)
    assert rep["rank_by_degree"] == [3, 6, 7, 8, 8]
    assert set(rep["missing_directions"]) == {"y", "theta"}


def test_the_sleigh_has_no_inputs_and_is_not_accessible():
    rep = robot_report(load_robot("chaplygin_sleigh"), (), "full", 4)
    assert rep["verdict"] == "not accessible" and "no inputs" in rep["reason"]
    assert "not accessible" in to_markdown([rep])


def test_a_shape_of_the_wrong_length_is_refused():
    with pytest.raises(InputError, match="needs a shape of 3 numbers"):
        robot_report(load_robot("snakeboard"), (0.0, 0.1), "full", 3)


def test_controllability_of_a_robot_from_the_cli(tmp_path, capsys):
    out = tmp_path / "report.md"
    assert main(["controllability", "--robot", "snakeboard", "--degree", "4",
                 "--shape", "0,0.3,-0.3", "--out", str(out)]) == 0
    text = out.read_text()
    assert text.startswith("# snakeboard controllability report")
    assert "## snakeboard: shape (psi = 0, phi_f = 0.3, phi_b = -0.3), full model" in text
    capsys.readouterr()
    assert main(["controllability", "--robot", "snakeboard", "--shape", "1,2"]) == 2
    assert "--shape: robot 'snakeboard' needs 3 numbers" in capsys.readouterr().err
    assert main(["controllability", "--robot", "chaplygin_sleigh"]) == 0
    assert "not accessible" in capsys.readouterr().out
    assert main(["controllability", "--robot", "snakeboard", "--velocity", "0.1,0"]) == 2
    assert "--velocity: robot 'snakeboard' needs 4 numbers" in capsys.readouterr().err
    assert main(["controllability", "--robot", "snakeboard", "--velocity", "0.1,0,0,0"]) == 2
    assert "--velocity:" in capsys.readouterr().err  # not an equilibrium: one line, exit 2


def test_the_sleigh_with_a_rotor_is_accessible_but_only_forward():
    # the rotor turns the sleigh, the skate turns the spin into speed: v' = a w^2 >= 0 for
    # every input, so the sleigh can never slow down (no rest-to-rest motion exists): LARC
    # holds, STLC fails with the drift along +xi_x
    import numpy as np

    from rollerblader_ocp.model.mechanics import MechanicalModel

    robot = load_robot("sleigh_rotor")
    model = MechanicalModel(robot)
    a = dict(robot.parameters)["a"]
    rng = np.random.default_rng(5)
    for _ in range(5):
        z, u = rng.normal(size=7), rng.normal(size=1)
        vdot = np.asarray(model.ode(z, u), dtype=float).ravel()[4:]
        assert vdot[0] == pytest.approx(a * z[5] ** 2, rel=1e-12)  # xi_x' = a xi_theta^2
    rep = robot_report(robot, (0.0,), "full", 6)
    assert rep["rank_by_degree"][-1] == 7  # LARC: the whole state (q, v) of dimension 7
    assert rep["verdict"] == "not STLC" and "+(xi_x)" in rep["reason"]


def test_the_roller_racer_is_accessible_at_degree_8_and_drifts_forward():
    # one input (the joint): the brackets span the 6-dimensional state at degree 8 only; at
    # rest the bad bracket [f1,[f0,f1]] pushes along +xi_x, so it is not STLC
    rep = robot_report(load_robot("roller_racer"), (0.3,), "full", 8)
    assert rep["rank_by_degree"] == [1, 2, 3, 4, 4, 5, 5, 6]
    assert rep["verdict"] == "not STLC" and "xi_x" in rep["reason"]


def test_the_roller_walker_is_driftless_and_stlc_on_its_kinematic_model():
    # seven free shape rates span their seven directions at degree 1; their brackets add the
    # pose's three and d1 (slaved): rank 11 = dim (g, r) at degree 2, Chow's condition
    shape = (0.1, 0.15, -0.1, 0.15, 0.2, 0.15, -0.2, 0.15)
    rep = robot_report(load_robot("roller_walker_4"), shape, "kinematic", 2)
    assert rep["rank_by_degree"] == [7, 11]
    assert rep["verdict"] == "STLC"
    assert rep["driftless"] and "Chow" in rep["reason"]


def test_the_kinematic_posing_is_refused_where_the_contacts_leave_a_fiber():
    with pytest.raises(InputError, match="fiber dimension"):
        robot_report(load_robot("snakeboard"), (0.0, 0.3, -0.3), "kinematic", 2)


@pytest.mark.parametrize("model", ["reduced", "kinematic"])
def test_a_model_the_sleigh_does_not_have_is_refused_before_its_missing_inputs(model):
    with pytest.raises(InputError, match="fiber dimension"):
        robot_report(load_robot("chaplygin_sleigh"), (), model, 2)


def test_a_robot_report_is_replaced_by_a_rerun_but_a_foreign_file_is_not(tmp_path, capsys):
    # the ownership check reads the report's own head, whichever robot it names
    out = tmp_path / "report.md"
    argv = ["controllability", "--robot", "chaplygin_sleigh", "--out", str(out)]
    assert main(argv) == 0
    first = out.read_text()
    assert first.startswith("# chaplygin_sleigh controllability report\n\nGenerated by")
    assert main(argv) == 0  # over its own earlier report: no --force needed
    assert out.read_text() == first
    foreign = tmp_path / "notes.md"
    foreign.write_text("# chaplygin_sleigh controllability report\n\nmy own notes\n")
    capsys.readouterr()
    assert main(["controllability", "--robot", "chaplygin_sleigh", "--out", str(foreign)]) == 2
    assert "--force" in capsys.readouterr().err
    assert foreign.read_text().endswith("my own notes\n")


def test_the_symmetrization_groups_the_permutations_exactly():
    """The m! permutations of a bad bracket's symmetrization are grouped by the inputs the
    bracket uses: the grouped copies, weighted by their count, are the m! terms."""
    import itertools
    import math
    from collections import Counter

    from rollerblader_ocp.controllability.hall import degrees, hall_basis, relabel
    from rollerblader_ocp.controllability.neutralization import _permuted

    m = 4
    for b in hall_basis(m + 1, 5):
        d = degrees(b, m)
        brute = Counter()
        for perm in itertools.permutations(range(1, m + 1)):
            tree = relabel(b, {0: 0, **{i + 1: perm[i] for i in range(m)}})
            brute[(tree, tuple((perm[i], d[i + 1]) for i in range(m) if d[i + 1]))] += 1
        grouped = Counter()
        for perm, tree, copies in _permuted(b, d, m):
            grouped[(tree, tuple((perm[i], d[i + 1]) for i in range(m) if d[i + 1]))] += copies
        assert grouped == brute and sum(grouped.values()) == math.factorial(m)


def test_eight_inputs_at_degree_two_take_seconds_not_minutes():
    """Hostile campaign (issue 22): ``controllability --robot roller_walker_4 --degree 2``
    (8 inputs, 45 brackets, far under the bracket limits) ran past 5 minutes: the
    symmetrization walked all 8! permutations and the certificate was recomputed for each
    of the 3^7 diagonal scalings.  Now it takes seconds."""
    import time

    start = time.perf_counter()
    rep = robot_report(load_robot("roller_walker_4"), (0.0, 0.1) * 4, "full", 2)
    assert time.perf_counter() - start < 60.0
    assert rep["rank_by_degree"] == [7, 14]
    assert rep["verdict"].startswith("not accessible up to degree 2")


@pytest.mark.parametrize("velocity", [(1.0,) * 14, (0.5, 0.0)])
def test_a_robot_without_inputs_still_checks_the_velocity(velocity):
    """Hostile campaign: ``controllability --robot chaplygin_sleigh --velocity`` with 14
    numbers (it has 2 velocities), or a non-zero one (no equilibrium), reported "not
    accessible" as if at rest."""
    with pytest.raises(InputError, match="--velocity"):
        robot_report(load_robot("chaplygin_sleigh"), (), "full", 1, velocity)
    assert robot_report(load_robot("chaplygin_sleigh"), (), "full", 1,
                        (0.0, 0.0))["verdict"] == "not accessible"


@pytest.mark.parametrize(("argv", "flag"), [
    (["--robot", "trailer", "--model", "reduced"], "--model reduced"),
    (["--robot", "snakeboard", "--model", "kinematic"], "--model kinematic"),
    (["--robot", "rollerblader", "--model", "reduced"],
     "--model reduced at the default shape 0,0.1,0,0.1"),
])
def test_a_model_the_robot_lacks_is_refused_naming_flag_and_file(capsys, argv, flag):
    """Hostile campaign (issue 28 item 8): "the reduced model needs a constrained fiber of
    dimension 1 ..." named the robot file but not ``--model``; a default shape on the
    singular set did not name ``--shape`` (and said ``(|xi_Q| = 0)`` twice)."""
    assert main(["controllability", *argv, "--degree", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and flag in err and f"robots/{argv[1]}.toml" in err, err
    assert err.count("|xi_Q|") <= 1


def test_a_default_shape_on_the_singular_set_is_named_as_the_default(capsys):
    # hostile campaign: `controllability --model reduced` (no --shape) was refused naming
    # "--shape 0,0.1,0,0.1", a flag the user never gave
    assert main(["controllability", "--model", "reduced", "--degree", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--shape 0" not in err
    assert ("rollerblader.toml: --model reduced at the default shape 0,0.1,0,0.1 (each joint "
            "coordinate nearest 0 within its bounds; give another with --shape): shape (0.0, "
            "0.1, 0.0, 0.1) is on the reduced model's singular set") in err


def test_a_roundoff_quadratic_form_is_no_obstruction():
    """``controllability --robot three_skate --degree 4 --shape=-0.033,-0.263,-0.07`` ended
    with "inconsistent brackets ... the tolerances cannot separate them" and no report: the
    brackets ``[f_i,[f0,f_j]]`` (size ~1e2) lie in S_1 (the inputs drive every velocity),
    and their 1e-14 remainder outside it, scaled to unit size, gave a "definite" form of
    eigenvalue 7.5e-16.  Cross-check: the kinematic model (driftless) has LARC at degree 2,
    and the full model at rest, whose inputs span every velocity, is STLC with it."""
    import re

    shape = (-0.033, -0.263, -0.07)
    rep = robot_report(load_robot("three_skate"), shape, "full", 4)
    assert rep["verdict"] == "STLC" and rep["rank_by_degree"] == [3, 6, 6, 9]  # (q, v): 6 + 3
    (cond,) = rep["conditions"]
    assert cond["status"] == "holds", cond
    residual = float(re.search(r"largest residual ([0-9.e+-]+)\)", cond["detail"]).group(1))
    assert residual < 1e-14
    kin = robot_report(load_robot("three_skate"), shape, "kinematic", 2)
    assert kin["verdict"] == "STLC" and kin["rank_by_degree"] == [3, 6]


def test_a_default_shape_on_the_singular_set_is_flagged(tmp_path, capsys):
    """The paper's start (its default shape, skates parallel) is on the constraints' singular
    set, by the simulator's measure (singular values' ratio 0 < 1e-4): the report says so,
    and that it is the default; a regular shape gets no flag."""
    import json

    out = tmp_path / "report.md"
    assert main(["controllability", "--degree", "2", "--out", str(out)]) == 0
    capsys.readouterr()
    text = out.read_text()
    assert ("- **on the constraints' singular set**: the contacts' group block loses rank at "
            "this shape (singular values' ratio 0 < 0.0001)") in text
    assert "it is the default shape (each joint coordinate nearest 0 within its bounds)" in text
    assert main(["controllability", "--degree", "2", "--json", "--shape", "0,0.1,0,0.1",
                 "--shape", "0.3,0.11,-0.5,0.13"]) == 0
    first, second = json.loads(capsys.readouterr().out)["reports"]
    assert first["singular_set"] == {"ratio": 0.0, "tolerance": 1e-4}
    assert first["default_shape"] is False and second["singular_set"] is None


def test_every_shape_is_refused_before_any_bracket_is_computed(capsys, monkeypatch):
    """A reduced-model shape on the singular set after a regular one was refused only after
    the first shape's brackets (its work lost); a kinematic shape on the constraints'
    singular set (three_skate with every leg along x: the skates' normals parallel) gave a
    report with components of 2e10 and a verdict of garbage."""
    import rollerblader_ocp.controllability.robot as robot_module

    calls = []
    real = robot_module.check
    monkeypatch.setattr(robot_module, "check", lambda *a, **k: calls.append(a) or real(*a, **k))
    assert main(["controllability", "--model", "reduced", "--degree", "2",
                 "--shape", "0.3,0.11,-0.5,0.13", "--shape", "0,0.1,0,0.1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--shape 0,0.1,0,0.1" in err and not calls
    third = 1.0471975511965976  # pi / 3
    assert main(["controllability", "--robot", "three_skate", "--model", "kinematic",
                 "--degree", "2", "--shape", "0,0,0", f"--shape=0,{third},{-third}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and not calls
    assert "the shape is on the constraints' singular set" in err
    assert "singular values' ratio 6.3e-12 < 0.0001" in err and "use the full model" in err


def test_a_shape_whose_check_fails_still_leaves_the_report(tmp_path, capsys, monkeypatch):
    """An unexpected error at one shape (a bug: exit 3, one line) no longer loses the others:
    the report is written with that shape marked not checked."""
    import rollerblader_ocp.controllability.robot as robot_module

    real = robot_module.check

    def failing(system, x0, max_degree):
        if x0[3] == 0.3:
            raise RuntimeError("a bug at this shape")
        return real(system, x0, max_degree)

    monkeypatch.setattr(robot_module, "check", failing)
    out = tmp_path / "report.md"
    assert main(["controllability", "--robot", "snakeboard", "--degree", "2", "--shape",
                 "0,0.3,-0.3", "--shape", "0.3,0.3,-0.3", "--shape", "0,0,0",
                 "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error" in err
    text = out.read_text()
    assert text.count("### Verdict") == 3
    assert ("**not checked**: the check failed: RuntimeError: 'a bug at this shape' (an "
            "internal error).") in text
    assert text.count("**not accessible up to degree 2**") == 2  # the other two were checked
