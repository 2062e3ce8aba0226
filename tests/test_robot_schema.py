"""Robot description files: strict schema, one clear line per defect, the robots command."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import three_skate_text

from rollerblader_ocp.cli import main
from rollerblader_ocp.core.errors import InputError, ProblemFileError
from rollerblader_ocp.model.kinematic import KinematicModel
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.robot.registry import load_robot
from rollerblader_ocp.robot.schema import robot_description

ROOT = Path(__file__).resolve().parent.parent
SLEIGH = (ROOT / "robots" / "chaplygin_sleigh.toml").read_text()
LEG = """
[[links]]
name = "leg"
joint = "revolute"
coordinate = "alpha"
input = "tau"
anchor = [0.1, 0.0]
inertia = 0.1
"""


def build(text: str, name: str = "probe"):
    return robot_description(name, Path(f"{name}.toml"), tomllib.loads(text))


@pytest.mark.parametrize("extra, match", [
    ("colour = 'red'\n", "unknown key 'contacts\\[0\\].colour'"),
    ("[velocities]\nslaved = ['x']\n", "slaved velocity 'x' is not a coordinate"),
    (LEG.replace('joint = "revolute"', 'joint = "ball"'), "key 'links\\[0\\].joint'"),
    (LEG.replace('coordinate = "alpha"', 'coordinate = "theta"'), "'theta' is reserved"),
    (LEG.replace('coordinate = "alpha"', 'coordinate = "skate"'),
     "key 'contacts\\[0\\].name': name 'skate' is used already \\(key 'links\\[0\\].coordinate'"),
    (LEG + 'parent = "nowhere"\n', "unknown parent 'nowhere'"),
    (LEG.replace("inertia = 0.1", 'inertia = "Jx"'), "unknown parameter 'Jx'"),
    (LEG.replace("inertia = 0.1", "inertia = -0.1"), "inertia must be >= 0"),
    (LEG + "direction = [1.0, 1.0]\n", "must be a unit vector"),
    (LEG + "bounds = [1.0, -1.0]\n", "lo <= hi"),
    (LEG + "mass = true\n", "key 'links\\[0\\].mass'"),
    (LEG.replace('name = "leg"', 'name = "bad name"'), "identifier"),
    (LEG.replace('"revolute"', '"prismatic"'), "a prismatic joint has no default range"),
    (LEG + LEG.replace('"leg"', '"arm"').replace('"tau"', '"tau2"'),
     "key 'links\\[1\\].coordinate': name 'alpha' is used already "
     "\\(key 'links\\[0\\].coordinate'\\)"),
])
def test_a_bad_description_gets_one_line_naming_the_key(extra, match):
    with pytest.raises(ProblemFileError, match=match) as info:
        build(SLEIGH + extra)
    assert "\n" not in str(info.value) and "probe.toml" in str(info.value)


def test_a_parent_cycle_is_refused():
    text = SLEIGH + LEG.replace("anchor", 'parent = "arm"\nanchor') + LEG.replace(
        '"leg"', '"arm"').replace('"alpha"', '"beta"').replace('"tau"', '"tau2"').replace(
        "anchor", 'parent = "leg"\nanchor')
    with pytest.raises(ProblemFileError, match="a parent cycle"):
        build(text)


def test_a_robot_without_contacts_or_with_too_many_links_is_refused():
    with pytest.raises(ProblemFileError, match="at least one contact"):
        build("[body]\nmass = 1.0\ninertia = 1.0\n")
    links = "".join(LEG.replace('"leg"', f'"l{k}"').replace('"alpha"', f'"a{k}"')
                    .replace('"tau"', f'"t{k}"') for k in range(17))
    with pytest.raises(ProblemFileError, match="at most 16"):
        build(SLEIGH + links)


def test_dependent_constraints_are_refused():
    twin = SLEIGH + '[[contacts]]\nname = "twin"\npoint = ["-a", 0.0]\n'
    with pytest.raises(InputError, match="dependent"):
        MechanicalModel(build(twin))


def test_no_regular_choice_of_slaved_velocities_names_the_contacts_and_bounds():
    # one constraint (r, 1 - r^2, 0, 0) over r in [-1, 1]: rank 1 everywhere, but xi_x's
    # column vanishes at the centre r = 0, xi_y's at the corners r = +-1 (both sampled) and
    # the others everywhere, so no fixed choice is regular
    import casadi as ca

    from rollerblader_ocp.model.velocities import choose_velocities

    r = ca.SX.sym("r", 1)
    W = ca.Function("W", [r], [ca.horzcat(r, 1 - r**2, 0, 0)])
    with pytest.raises(InputError) as info:
        choose_velocities(W, ("alpha",), [(-1.0, 1.0)], contacts=("skate",))
    assert str(info.value) == (
        "contacts 'skate': no choice of 1 slaved velocities is regular over the joint bounds "
        "(alpha in [-1, 1]) (best |det| = 0); narrow the joint bounds")


def test_a_free_motion_without_inertia_is_refused():
    massless = SLEIGH + LEG.replace("inertia = 0.1", "inertia = 0.0")
    with pytest.raises(InputError, match="singular at shape"):
        MechanicalModel(build(massless))


def test_parameters_override_and_refuse_unknown_names():
    robot = load_robot("chaplygin_sleigh")
    assert dict(robot.with_parameters({"a": 0.5}).parameters)["a"] == 0.5
    with pytest.raises(InputError, match="no parameter 'b'"):
        robot.with_parameters({"b": 1.0})


def test_a_chain_of_links_places_its_frames_by_forward_kinematics():
    # a prismatic slider on a revolute arm on a revolute arm: the tip's closed form
    text = SLEIGH + """
[[links]]
name = "upper"
joint = "revolute"
coordinate = "a1"
anchor = [0.2, 0.0]
direction = [0.0, 1.0]
inertia = 0.1
[[links]]
name = "lower"
parent = "upper"
joint = "revolute"
coordinate = "a2"
anchor = [0.3, 0.0]
inertia = 0.1
[[links]]
name = "slider"
parent = "lower"
joint = "prismatic"
coordinate = "s"
direction = [1.0, 0.0]
mass = 0.5
bounds = [0.1, 0.2]
[[contacts]]
name = "tip"
parent = "slider"
point = [0.05, 0.0]
"""
    model = MechanicalModel(build(text))
    x, y, th, a1, a2, s = 0.3, -0.2, 0.4, 0.5, -0.7, 0.15
    tip = np.asarray(model.contact_positions([x, y, th, a1, a2, s])[1], dtype=float).ravel()
    base = np.array([x, y]) + 0.2 * np.array([np.cos(th), np.sin(th)])
    phi1 = th + np.pi / 2 + a1
    elbow = base + 0.3 * np.array([np.cos(phi1), np.sin(phi1)])
    phi2 = phi1 + a2
    expected = elbow + (s + 0.05) * np.array([np.cos(phi2), np.sin(phi2)])
    assert np.max(np.abs(tip - expected)) < 1e-15


def test_kinematic_model_of_three_skates_solves_the_constraints():
    # three skates on three radial turning legs, rolling outwards, fix the body's velocity
    text = three_skate_text()
    model = MechanicalModel(build(text))
    kin = KinematicModel(model)
    rng = np.random.default_rng(3)
    for _ in range(5):
        r, rdot = rng.uniform(-0.5, 0.5, 3), rng.normal(size=3)
        xi = np.asarray(kin.body_velocity(r, rdot), dtype=float).ravel()
        W = np.asarray(model.constraint_forms(np.r_[0.0, 0.0, 0.0, r]), dtype=float)
        assert np.max(np.abs(W @ np.r_[xi, rdot])) < 1e-12


def test_robots_command_lists_every_description(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out.splitlines()
    names = [line.split()[0] for line in out]
    assert names == ["chaplygin_sleigh", "kinematic_snake", "roller_racer", "roller_walker_4",
                     "rollerblader", "sleigh_mass", "sleigh_rotor", "snakeboard", "three_skate",
                     "trailer", "two_trailer", "wheeled_skater"]
    assert "11 dof  8 inputs  4 contacts  fiber 0  full, minimal, kinematic" in out[3]
    assert "7 dof  4 inputs  2 contacts  fiber 1 (2 on a singular set met by the samples)  " \
        "full, minimal, reduced" in out[4]


def test_robots_command_describes_one_and_refuses_unknown(capsys):
    assert main(["robots", "snakeboard"]) == 0
    out = capsys.readouterr().out
    assert "slaved: xi_y, xi_theta" in out and "x, y, theta, psi, phi_f, phi_b" in out
    assert main(["robots", "unicycle"]) == 2
    assert "unknown robot 'unicycle'" in capsys.readouterr().err


def test_robots_command_as_a_subprocess(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("[body\n")
    proc = subprocess.run([sys.executable, "-m", "rollerblader_ocp.cli", "robots", str(bad)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "not valid TOML" in proc.stderr and "Traceback" not in proc.stderr


def test_a_structurally_sparse_connection_still_reduces():
    # a skate under the body's origin rolling along x makes xi_y = 0 structurally; the
    # reduced model must still build (found by a hostile-input run) and satisfy W at e
    from rollerblader_ocp.model.reduced import ReducedModel

    text = """
[body]
mass = 1.0
inertia = 1.0
[[links]]
name = "arm"
joint = "revolute"
coordinate = "a"
input = "ta"
anchor = [0.1, 0.0]
inertia = 0.01
[[links]]
name = "slide"
parent = "arm"
joint = "prismatic"
coordinate = "s"
input = "ts"
mass = 0.1
bounds = [0.1, 0.5]
[[contacts]]
name = "under"
[[contacts]]
name = "tip"
parent = "slide"
"""
    model = MechanicalModel(build(text))
    red = ReducedModel(model)
    r, rdot, p = np.array([0.4, 0.3]), np.array([0.2, -0.1]), 0.3
    xi = np.asarray(red.body_velocity(r, rdot, p), dtype=float).ravel()
    W = np.asarray(model.constraint_forms(np.r_[0.0, 0.0, 0.0, r]), dtype=float)
    assert np.max(np.abs(W @ np.r_[xi, rdot])) < 1e-12
    assert xi[1] == 0.0


def test_robots_name_prints_the_geometry_with_the_parameters_applied(capsys):
    # the paper's values: b = 0.05 m, Ip = 10 kg m^2, m = 2 kg
    assert main(["robots", "rollerblader"]) == 0
    out = capsys.readouterr().out
    assert "leg1: revolute gamma1 on body at (0, -0.05), direction (0, -1), input tau_gamma1; " \
           "mass 0 kg, inertia 10 kg m^2" in out
    assert "skate2: skate on extension2 at (0, 0), rolling along (0, -1), mass 2 kg" in out
    assert main(["robots", "trailer"]) == 0
    assert "cart: revolute beta on body at (-0.15, 0), direction (-1, 0), passive" in \
        capsys.readouterr().out


ARM = LEG.replace('"leg"', '"arm"').replace('"alpha"', '"phi_f"').replace('"tau"', '"tau_f"')


@pytest.mark.parametrize("extra, key", [
    *[(LEG.replace('coordinate = "alpha"', f'coordinate = "{name}"'), "links[0].coordinate")
      for name in ("dx", "dy", "dtheta", "kind", "x", "y", "theta", "time", "gait", "t", "p",
                   "xi_x", "xi_theta", "xdot", "thetadot", "all", "contacts")],
    (LEG.replace('input = "tau"', 'input = "kind"'), "links[0].input"),
    (LEG.replace('input = "tau"', 'input = "ydot"'), "links[0].input"),
    (ARM + LEG.replace('input = "tau"', 'input = "phi_fdot"'), "links[1].input"),
    (ARM + LEG.replace('coordinate = "alpha"', 'coordinate = "phi_fdot"'),
     "links[1].coordinate"),
    (LEG.replace('coordinate = "alpha"', 'coordinate = "q"') + ARM.replace(
        'name = "arm"', 'name = "qdot"'), "links[1].name"),
    (LEG.replace('input = "tau"', 'input = ""'), "links[0].input"),
    (LEG.replace('coordinate = "alpha"', 'coordinate = ""'), "links[0].coordinate"),
])
def test_a_name_that_clashes_with_a_problem_key_or_column_is_refused_naming_the_key(extra, key):
    """Issue 28: a coordinate `dx` was also [end]'s displacement, `kind` made every solve
    unposable, `xdot` or an input `phi_fdot` next to `phi_f` gave trajectory.csv duplicate
    headers, and `input = ""` made a joint passive; each is refused in one line naming the
    file and the key."""
    with pytest.raises(ProblemFileError) as info:
        build(SLEIGH + extra)
    text = str(info.value)
    assert "\n" not in text and text.startswith("probe.toml: ") and f"key '{key}'" in text


def test_a_clashing_name_is_refused_by_the_robots_command(tmp_path, capsys):
    bad = tmp_path / "clash.toml"
    bad.write_text(SLEIGH + LEG.replace('coordinate = "alpha"', 'coordinate = "kind"'))
    assert main(["robots", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "clash.toml" in err
    assert "key 'links[0].coordinate'" in err and "'kind' is reserved" in err


def test_the_reserved_names_are_the_readers_and_writers_names():
    """One place: the problem readers and the CSV writers use these constants."""
    from rollerblader_ocp.inputs import robot_tables, schema
    from rollerblader_ocp.robot import description as d

    assert robot_tables.POSE_NAMES is d.POSE_NAMES is schema.POSE_NAMES
    assert robot_tables.DISPLACEMENT_NAMES is d.DISPLACEMENT_NAMES
    assert set(d.RESERVED) >= {"x", "y", "theta", "dx", "dy", "dtheta", "kind", "gait", "time",
                               "t", "p", "xi_x", "xi_y", "xi_theta", "body"}
    for robot in ("snakeboard", "chaplygin_sleigh", "trailer", "rollerblader"):
        load_robot(robot)  # the committed robots keep their names


HOSTILE_TEXT = "evil\x1b]0;owned\x07\x1b[2J\rgone\nsecond line\x9b31m"


def test_a_summary_with_terminal_escapes_never_reaches_the_terminal_raw(tmp_path, capsys,
                                                                         monkeypatch):
    """Issue 28: a robot's summary with ESC sequences, CR, BEL or newlines went raw to
    stdout from `robots`; it is printed through core.errors.printable, as plot's names."""
    import json as _json

    from rollerblader_ocp.files.locations import ROBOTS_ENV

    robots = tmp_path / "robots"
    robots.mkdir()
    text = f"summary = {_json.dumps(HOSTILE_TEXT)}\n" + SLEIGH.replace("summary =", "#")
    (robots / "hostile.toml").write_text(text)
    assert build(text).summary == HOSTILE_TEXT  # the file is valid; only printing is guarded
    monkeypatch.setenv(ROBOTS_ENV, str(robots))
    for argv in (["robots"], ["robots", "hostile"], ["robots", str(robots / "hostile.toml")]):
        assert main(argv) == 0
        out = capsys.readouterr().out
        assert not any(c in out for c in "\x1b\x07\r\x9b"), (argv, out)
        line = next(ln for ln in out.splitlines() if ln.startswith("hostile"))
        assert "evil?]0;owned??[2J?gone?second line?31m" in line


def test_a_cache_note_with_terminal_escapes_is_sanitised(tmp_path, monkeypatch):
    """A `.failed` note read from the cache reaches `evaluation` (printed by solve) only
    through the same sanitiser."""
    from rollerblader_ocp.files import cache

    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))
    (tmp_path / "cache").mkdir()
    key = "0" * 64
    (tmp_path / "cache" / f"{key}.failed").write_text(HOSTILE_TEXT + "\n")
    note = cache.failed(key)
    assert note is not None and note.startswith("evil?]0;owned")
    assert note.isprintable()


def test_a_model_refusal_of_a_robot_file_names_the_file(tmp_path, capsys):
    # issue 28 item 8: two skates on one point make dependent constraints; the refusal
    # came without the file
    text = (ROOT / "robots" / "chaplygin_sleigh.toml").read_text()
    path = tmp_path / "two_skates.toml"
    path.write_text(text + '\n[[contacts]]\nname = "skate2"\nkind = "skate"\n'
                           'point = ["-a", 0.0]\ndirection = [1.0, 0.0]\n')
    assert main(["robots", str(path)]) == 2
    err = capsys.readouterr().err
    # and the key and the contacts involved (issue 28: robot-wide refusals name the elements)
    assert err == (f"rollerblader-ocp: error: {path.resolve()}: key 'contacts': the rolling "
                   "constraints of contacts 'skate', 'skate2' are dependent (rank 1 of 2): "
                   "one repeats the others' conditions; remove one of these contacts\n")


def test_a_singular_slaved_choice_names_the_key_and_the_contacts(tmp_path, capsys):
    # issue 28 item 8: the snakeboard's rotor psi enters neither wheel's constraint, so a
    # choice slaving psi is singular everywhere; the refusal named neither file nor key
    text = (ROOT / "robots" / "snakeboard.toml").read_text()
    path = tmp_path / "slaved.toml"
    path.write_text(text.replace('[[links]]\nname = "rotor"',
                                 '[velocities]\nslaved = ["psi", "phi_f"]\n\n[[links]]\n'
                                 'name = "rotor"', 1))
    assert main(["robots", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"rollerblader-ocp: error: {path.resolve()}: key "
                          "'velocities.slaved': slaved velocities psi, phi_f: their block of "
                          "the constraints of contacts 'front_wheels', 'back_wheels' is "
                          "singular at shape (psi = 0, phi_f = 0, phi_b = 0) (|det| = 0")
    assert err.count("\n") == 1


TWIN_SKATES = """
summary = "a body on two parallel skates, no joints"
[body]
mass = 10.0
inertia = 0.5
[[contacts]]
name = "front"
point = [0.3, 0.0]
[[contacts]]
name = "back"
point = [-0.3, 0.0]
"""


def test_a_robot_without_links_is_described_coasts_and_is_refused_by_solve(tmp_path, capsys):
    # issue 22: two parallel skates on the body (no links) failed with "Sparsities of v and
    # vdef must match" (exit 3) in robots, simulate and solve
    (tmp_path / "twin.toml").write_text(TWIN_SKATES)
    assert main(["robots", str(tmp_path / "twin.toml")]) == 0
    out = capsys.readouterr().out
    assert "inputs u         (none)" in out and "full, minimal, reduced" in out
    sim = tmp_path / "coast.toml"
    sim.write_text('robot = "twin.toml"\n[simulation]\nduration = 1.0\n[initial]\np = 1.0\n')
    assert main(["simulate", str(sim), "--out", str(tmp_path / "coast")]) == 0
    rows = np.genfromtxt(tmp_path / "coast" / "trajectory.csv", delimiter=",", names=True)
    # p = m |xi_Q| v: it coasts straight on at a constant speed
    assert rows["x"][-1] == pytest.approx(rows["xdot"][0], rel=1e-9)
    assert np.ptp(rows["y"]) == 0.0 and np.ptp(rows["theta"]) == 0.0
    ocp = tmp_path / "go.toml"
    ocp.write_text('robot = "twin.toml"\n[ocp]\nmodel = "full"\nhorizon = 1.0\nintervals = 10\n'
                   '[start]\nx = 0.0\ny = 0.0\ntheta = 0.0\n[end]\ndx = 0.5\ndy = 0.0\n'
                   'dtheta = 0.0\n')
    capsys.readouterr()
    assert main(["solve", str(ocp), "--out", str(tmp_path / "go")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "go.toml" in err and "has no inputs" in err
    assert not (tmp_path / "go").exists()


PASSIVE_ARM = """
[[links]]
name = "arm"
joint = "revolute"
coordinate = "alpha"
anchor = [0.3, 0.0]
"""
CASTER = """
[[contacts]]
name = "caster"
parent = "arm"
point = [-0.1, 0.0]
"""


def test_a_passive_link_without_mass_or_inertia_is_refused_naming_the_link():
    # issue 22: a massless, inertia-free passive caster was accepted and simulated
    for text in (SLEIGH + PASSIVE_ARM + CASTER, SLEIGH + PASSIVE_ARM):
        with pytest.raises(ProblemFileError, match="key 'links\\[0\\]': passive link 'arm' "
                           ".*no mass and no inertia") as info:
            build(text)
        assert "\n" not in str(info.value) and "probe.toml" in str(info.value)
    # what it carries counts: a point mass on its contact gives the coordinate dynamics
    build(SLEIGH + PASSIVE_ARM + CASTER + "mass = 0.1\n")
    build(SLEIGH + PASSIVE_ARM + "inertia = 0.01\n" + CASTER)


def test_a_problem_parameter_that_leaves_a_passive_link_without_mass_is_refused():
    from rollerblader_ocp.files.table import Table
    from rollerblader_ocp.robot.schema import problem_robot

    text = SLEIGH.replace("[parameters]", "[parameters]\nmc = 0.1") + PASSIVE_ARM \
        + 'mass = "mc"\n' + CASTER
    robot = build(text)
    root = Table(Path("p.toml"), {"robot": "probe", "parameters": {"mc": 0.0}})
    with pytest.raises(ProblemFileError, match="p.toml: \\[parameters\\]: .*passive link 'arm'"):
        problem_robot(root, lambda name: robot)
    root = Table(Path("p.toml"), {"robot": "probe", "parameters": {"mc": 0.2}})
    assert problem_robot(root, lambda name: robot).value("mc") == 0.2


_ROBOTS = Path(__file__).resolve().parent.parent / "robots"


@pytest.mark.parametrize(("robot", "old", "new", "key"), [
    ("rollerblader", 'name = "extension2"', 'name = "q2"', "contacts[1].parent"),
    ("rollerblader", 'name = "skate2"', 'name = "skate1"', "contacts[1].name"),
    ("snakeboard", 'name = "rotor"', 'name = "front_axle"', "links[1].name"),
    ("roller_racer", "m1 = 3.0", "m1 = 0.0", "body.mass"),
    ("trailer", "direction = [0.0, 1.0]", "direction = [1.0, 1.0]", "links[0].direction"),
])
def test_a_refused_description_names_the_key(tmp_path, capsys, robot, old, new, key):
    """Issue 28 item 8 (hostile campaign): the description's own refusals named an element
    but no key ("contact 'skate2': unknown parent 'extension2'", "the body mass must be >
    0", "name 'skate1' is used twice (contact and contact)")."""
    text = (_ROBOTS / f"{robot}.toml").read_text()
    assert old in text
    path = tmp_path / "my_robot.toml"
    path.write_text(text.replace(old, new, 1))
    assert main(["robots", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and f"key '{key}'" in err, err


SNAKEBOARD = (_ROBOTS / "snakeboard.toml").read_text()


def test_a_reversed_joint_sense_is_the_same_robot_with_that_coordinate_negated():
    """``sense = -1`` on the front axle: the Lagrangian and the constraints at ``phi_f`` are
    the original's at ``-phi_f`` (q' = P q, qdot' = P qdot with P flipping phi_f), and each
    constraint row picks up that sign on its phi_f column: W'(q) = W(P q) P."""
    import casadi as ca

    flipped = SNAKEBOARD.replace('coordinate = "phi_f"\n', 'coordinate = "phi_f"\nsense = -1\n')
    a, b = MechanicalModel(build(SNAKEBOARD)), MechanicalModel(build(flipped))
    assert b.robot.links[1].joint.sense == -1 and a.robot.links[1].joint.sense == 1
    P = np.diag([1.0, 1.0, 1.0, 1.0, -1.0, 1.0])
    rng = np.random.default_rng(7)
    L_a = ca.Function("La", [a.q, a.qdot], [a.L])
    L_b = ca.Function("Lb", [b.q, b.qdot], [b.L])
    W_a, W_b = ca.Function("Wa", [a.q], [a.W]), ca.Function("Wb", [b.q], [b.W])
    for _ in range(5):
        q, qdot = rng.uniform(-0.7, 0.7, 6), rng.normal(size=6)
        assert float(L_b(q, qdot)) == pytest.approx(float(L_a(P @ q, P @ qdot)), rel=1e-14)
        np.testing.assert_allclose(np.asarray(W_b(q)), np.asarray(W_a(P @ q)) @ P,
                                   atol=1e-14)
    from rollerblader_ocp.model.capabilities import capabilities

    assert "front_axle: revolute phi_f on body at (0.4, 0), direction (1, 0), sense -1, input" \
        in capabilities(b.robot).geometry[2]


@pytest.mark.parametrize("value", ["0", "2", "-1.0", "true", '"ccw"'])
def test_a_sense_other_than_plus_or_minus_one_is_refused_naming_the_key(value):
    text = SNAKEBOARD.replace('coordinate = "phi_f"\n', f'coordinate = "phi_f"\nsense = {value}\n')
    with pytest.raises(ProblemFileError, match=r"links\[1\]\.sense.*1 or -1"):
        build(text)


def test_joint_bounds_in_a_problem_file_replace_the_descriptions_bounds():
    from rollerblader_ocp.files.table import Table
    from rollerblader_ocp.robot.schema import problem_robot

    robot = build(SNAKEBOARD)
    root = Table(Path("p.toml"), {"robot": "probe", "joint_bounds": {"phi_b": [-0.5, 0.4]}})
    bent = problem_robot(root, lambda name: robot)
    assert bent.links[2].joint.bounds == (-0.5, 0.4)
    assert bent.links[1].joint.bounds == robot.links[1].joint.bounds == (-1.0, 1.0)
    assert MechanicalModel(bent).identity()["joint_bounds"]["phi_b"] == [-0.5, 0.4]
    for bad, match in [({"phi_x": [0, 1]}, r"joint_bounds.phi_x.*a joint coordinate of robot"),
                       ({"phi_b": [0.5, 0.5]}, r"joint_bounds.phi_b.*finite lo < hi"),
                       ({"phi_b": [-4.0, 1.0]}, r"joint_bounds.phi_b.*domain"),
                       ({"phi_b": "wide"}, r"joint_bounds.phi_b")]:
        root = Table(Path("p.toml"), {"robot": "probe", "joint_bounds": bad})
        with pytest.raises(ProblemFileError, match=r"p.toml.*" + match):
            problem_robot(root, lambda name: robot)


def test_a_bad_parameter_name_names_the_parameters_table():
    # hostile campaign (kinematic_snake): "a parameter name must be an identifier ..., got
    # 'a\x1b[2Jb'" named the file but no key
    text = SLEIGH.replace("[parameters]\n", '[parameters]\n"a\\u001b[2Jb" = 1.0\n', 1)
    with pytest.raises(ProblemFileError) as info:
        build(text)
    assert str(info.value).startswith("probe.toml: key 'parameters': a parameter name must be "
                                      "an identifier")
