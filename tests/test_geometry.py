"""The geometry of the reduced model: connection, constraint curvature, sigma_rr, small loops.

The curvature is checked against independent truths: the pose a small loop actually nets
(CVODES on ``g' = g hat(xi)`` through the project's reconstruction), the Stokes line
integral of the connection, finite differences of the sampled connection, and the Magnus
second-order term for constant forms (the sign of the se(2) bracket).  The dynamics with
momentum are checked against their leading-order closed form and their time scaling.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from rollerblader_ocp.cli import main
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.model.geometry import (
    ShapeSlice,
    SliceGeometry,
    definiteness,
    find_singular_set,
    sample,
    se2_bracket,
    se2_log,
    shape_space,
)
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.model.reduced import ReducedModel
from rollerblader_ocp.motion.holonomy import (
    ShapeLoop,
    curvature_flux,
    driven_holonomy,
    kinematic_holonomy,
    momentum_leading_order,
)
from rollerblader_ocp.results.directory import read_shape_path
from rollerblader_ocp.robot.registry import load_robot

ROOT = Path(__file__).resolve().parent.parent
CENTRE = (0.5, -0.4)
"""A regular point of the default slice (gamma1, gamma2), d1 = d2 = 0.125."""
EPS = (0.04, 0.02, 0.01, 0.005)


@pytest.fixture(scope="module")
def reduced() -> ReducedModel:
    """The paper's robot built from robots/rollerblader.toml, as the geometry command runs it."""
    return ReducedModel(MechanicalModel(load_robot("rollerblader")))


@pytest.fixture(scope="module")
def space(reduced):
    return shape_space(reduced)


@pytest.fixture(scope="module")
def geometry(reduced) -> SliceGeometry:
    return SliceGeometry(reduced, ("gamma1", "gamma2"))


@pytest.fixture(scope="module")
def default_slice(reduced, space) -> ShapeSlice:
    return ShapeSlice(space).located(reduced)


def circle(shape_slice, eps, **kw) -> ShapeLoop:
    return ShapeLoop(shape_slice, CENTRE, (eps, eps), **kw)


def hat(xi) -> np.ndarray:
    v_x, v_y, w = xi
    return np.array([[0.0, -w, v_x], [w, 0.0, v_y], [0.0, 0.0, 0.0]])


# --------------------------------------------------------------------------- se(2)
def test_bracket_is_the_commutator_of_hat_matrices(rng):
    for _ in range(5):
        a, b = rng.normal(size=3), rng.normal(size=3)
        commutator = hat(a) @ hat(b) - hat(b) @ hat(a)
        assert np.allclose(hat(se2_bracket(a, b)), commutator, atol=1e-14)
        sym = ca.SX.sym("a", 3)
        f = ca.Function("br", [sym], [se2_bracket(sym, ca.DM(b))])
        assert np.allclose(np.asarray(f(a)).ravel(), se2_bracket(a, b), atol=1e-14)


def test_log_inverts_the_exponential(rng):
    def expm(m: np.ndarray) -> np.ndarray:  # Taylor series, scaled and squared
        m = m / 2**8
        out, term = np.eye(3), np.eye(3)
        for k in range(1, 20):
            term = term @ m / k
            out = out + term
        for _ in range(8):
            out = out @ out
        return out

    for xi in (rng.normal(size=3), np.array([0.2, -0.1, 3e-6]), np.array([1.0, 2.0, 0.0])):
        m = expm(hat(xi))
        g = (m[0, 2], m[1, 2], math.atan2(m[1, 0], m[0, 0]))
        assert np.allclose(se2_log(g), xi, rtol=1e-12, atol=1e-14)


def test_bracket_sign_is_the_magnus_term_of_the_reconstruction(reduced):
    """Constant forms around a circle: ``log g(T) = pi eps^2 [X1, X2] + O(eps^3)``."""
    x1, x2 = np.array([0.3, -0.2, 0.7]), np.array([-0.5, 0.4, 1.1])
    t, g, w = ca.SX.sym("t"), ca.SX.sym("g", 3), 2.0 * math.pi
    errors = []
    for eps in (0.05, 0.02):
        xi = ca.DM(x1) * (-eps * w * ca.sin(w * t)) + ca.DM(x2) * (eps * w * ca.cos(w * t))
        F = ca.integrator("b", "cvodes", {"x": g, "t": t, "ode": reduced.reconstruction(g, xi)},
                          0.0, 1.0, {"abstol": 1e-13, "reltol": 1e-13})
        z = se2_log(np.asarray(F(x0=0)["xf"]).ravel())
        predicted = math.pi * eps**2 * se2_bracket(x1, x2)
        errors.append(np.linalg.norm(z - predicted) / np.linalg.norm(predicted))
        # the other sign convention misses by twice the term
        assert np.linalg.norm(z + predicted) / np.linalg.norm(predicted) == pytest.approx(2.0,
                                                                                          abs=0.02)
    assert errors[0] < 0.04 and errors[1] < 0.015  # measured 0.035, 0.014: O(eps)
    assert errors[0] / errors[1] == pytest.approx(2.5, rel=0.05)


# --------------------------------------------------------------------------- curvature
def test_small_loop_nets_the_curvature_flux_to_third_order(reduced, geometry, default_slice):
    """Kinematic holonomy (p = 0 held) against iint F over the disc: error O(eps^3)."""
    errors, fluxes = [], []
    for eps in EPS:
        loop = circle(default_slice, eps)
        z = np.asarray(kinematic_holonomy(reduced, loop).z)
        flux = curvature_flux(geometry, loop)
        errors.append(np.linalg.norm(z - flux))
        fluxes.append(np.linalg.norm(flux))
    slope = np.polyfit(np.log(EPS), np.log(errors), 1)[0]
    assert slope == pytest.approx(3.0, abs=0.3)  # measured 2.997
    assert np.polyfit(np.log(EPS), np.log(fluxes), 1)[0] == pytest.approx(2.0, abs=0.01)
    relative = errors[-1] / fluxes[-1]
    assert relative < 2e-3  # measured 1.25e-3 at eps = 0.005 (0.25 eps)


def test_curvature_at_the_check_point(geometry):
    F, d_omega, bracket = (np.asarray(v).ravel() for v in geometry.curvature(
        [CENTRE[0], 0.125, CENTRE[1], 0.125]))
    assert np.allclose(F, [-0.00252477, -0.01556116, -0.0002024], rtol=1e-5)
    assert np.allclose(F, d_omega + bracket, atol=1e-15)


def test_leg_angle_columns_lie_along_s_q_so_the_bracket_vanishes(reduced, geometry, rng):
    """Turning a leg moves the platform only to keep p = 0: A[:, gamma_i] is parallel to I~^-1."""
    for _ in range(20):
        r = [rng.uniform(-1.0, 1.0), rng.uniform(0.08, 0.2), rng.uniform(-1.0, 1.0),
             rng.uniform(0.08, 0.2)]
        A = np.asarray(reduced.connection(r))
        u = np.asarray(reduced.inverse_locked_inertia(r)).ravel()
        for column in (A[:, 0], A[:, 2]):
            sine = np.linalg.norm(np.cross(column, u)) / (np.linalg.norm(column)
                                                          * np.linalg.norm(u))
            assert sine < 1e-12  # measured 4e-14
        bracket = np.asarray(geometry.curvature(r)[2]).ravel()
        assert np.max(np.abs(bracket)) < 1e-15


def test_exterior_derivative_equals_the_stokes_line_integral(geometry):
    """``oint omega`` over a circle of radius h is ``pi h^2 d_omega(centre) + O(h^4)``."""
    s = 2.0 * math.pi * np.arange(64) / 64
    d_omega = np.asarray(geometry.curvature([CENTRE[0], 0.125, CENTRE[1], 0.125])[1]).ravel()
    for h, tol in ((1e-2, 1e-3), (1e-3, 1e-5)):  # measured 7e-4 and 7e-6: O(h^2)
        r = np.column_stack([CENTRE[0] + h * np.cos(s), np.full(64, 0.125),
                             CENTRE[1] + h * np.sin(s), np.full(64, 0.125)])
        omega_a, omega_b = (np.asarray(v) for v in geometry.forms.map(64)(r.T))
        line = (omega_a * (-h * np.sin(s)) + omega_b * (h * np.cos(s))).sum(axis=1) * (
            2.0 * math.pi / 64)
        assert np.allclose(line / (math.pi * h * h), d_omega, rtol=tol)


def test_curvature_against_finite_differences_of_the_sampled_connection(geometry):
    """Central differences of the sampled omega at spacing h: d_omega to O(h^2)."""
    errors = []
    for half in (0.01, 0.005):  # h = 1e-3, 5e-4
        sl = ShapeSlice(shape_space(geometry.reduced),
                        ranges=((CENTRE[0] - half, CENTRE[0] + half),
                                (CENTRE[1] - half, CENTRE[1] + half)), grid=21)
        field = sample(geometry, sl)
        h = field.a[1] - field.a[0]
        d_b_omega_a = (field.omega_a[:, 2:, 1:-1] - field.omega_a[:, :-2, 1:-1]) / (2 * h)
        d_a_omega_b = (field.omega_b[:, 1:-1, 2:] - field.omega_b[:, 1:-1, :-2]) / (2 * h)
        exact = field.d_omega[:, 1:-1, 1:-1]
        scale = np.max(np.abs(exact), axis=(1, 2), keepdims=True)
        errors.append(np.max(np.abs(d_a_omega_b - d_b_omega_a - exact) / scale))
    assert errors[0] < 3e-5  # measured 1.5e-5
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.1)


# --------------------------------------------------------------------------- sampling
def test_mask_singular_set_and_fields(geometry, space):
    sl = ShapeSlice(space, grid=41, mask_radius=0.12)
    field = sample(geometry, sl)
    singular = field.slice.singular
    assert singular.points.tolist() == [[0.0, 0.0]] and singular.curves == ()
    assert sl.ranges == ((-1.0, 1.0), (-1.0, 1.0))  # the joint bounds +- 0.8 widened by 1/8
    assert np.array_equal(field.mask, field.distance < 0.12)
    assert field.mask.sum() == 21  # spacing 0.05: |(i, j)| < 2.4 grid steps from the origin
    for values in (field.omega_a, field.F, field.sigma):
        assert np.isnan(values[..., field.mask]).all()
        assert np.isfinite(values[..., ~field.mask]).all()
    j, i = 30, 12  # (gamma1, gamma2) = (-0.4, 0.5): rows along b
    r = sl.shape(field.a[i], field.b[j])[0]
    assert np.allclose(field.omega_b[:, j, i], -np.asarray(geometry.reduced.connection(r))[:, 2])
    data = json.loads(json.dumps(field.as_dict()))
    assert data["curvature"]["xi_x"][20][20] is None and data["mask"][20][20] is True
    assert data["a"][0] == -1.0 and len(data["sigma_sign"]) == 41


def test_singular_set_found_from_the_model(reduced, space):
    """The zeros of xi_Q: sin(gamma1) = sin(gamma2) = 0 for every extension (the paper)."""
    sl = ShapeSlice(space, ("gamma1", "d1"), (0.0, 0.1, 0.0, 0.125), grid=5).located(reduced)
    (line,) = sl.singular.curves  # gamma2 = 0 fixed: the line gamma1 = 0
    assert sl.singular.points.shape == (0, 2)
    assert np.max(np.abs(line[:, 0])) < 1e-12
    assert line[:, 1].min() <= 0.09375 and line[:, 1].max() >= 0.15625  # crosses the slice
    assert sl.distance_to_singular(np.array([0.3]), np.array([0.12])) == pytest.approx(0.3)
    off = ShapeSlice(space, ("gamma1", "d1"), (0.0, 0.1, 0.4, 0.125), grid=5).located(reduced)
    assert off.singular.empty  # gamma2 = 0.4: the slice misses the set
    assert ShapeSlice(space, ("d1", "d2")).located(reduced).singular.empty
    wide = ShapeSlice(space, ranges=((-3.0, 3.0), (-3.0, 0.5)), grid=41, mask_radius=0.0)
    points = find_singular_set(reduced, wide).points  # (+-pi, .) lie outside |gamma| < pi
    assert points.shape == (1, 2) and np.max(np.abs(points)) < 1e-12


def test_singular_set_is_where_omega_degenerates(reduced, rng):
    """det Omega = -+ I~ = -+ xi_Q^T M_gg xi_Q: zero exactly where xi_Q = 0."""
    det = ca.Function("det", [reduced.r], [ca.det(reduced.Omega)])
    for _ in range(5):
        r = [rng.uniform(-1, 1), rng.uniform(0.1, 0.15), rng.uniform(-1, 1), rng.uniform(0.1, 0.15)]
        inertia = float(reduced.locked_inertia(r)[0])
        assert abs(float(det(r))) == pytest.approx(inertia, rel=1e-12)


def test_definiteness_classes():
    blocks = np.array([[[2.0, 0.0], [0.0, 1.0]], [[-2.0, 0.5], [0.5, -1.0]],
                       [[1.0, 0.0], [0.0, -1.0]], [[1.0, 0.0], [0.0, 0.0]]])
    assert definiteness(blocks).tolist() == [1.0, -1.0, 0.0, 0.0]


def test_sigma_is_indefinite_over_the_default_slice_and_null_along_the_paper_gaits(geometry,
                                                                                   space):
    field = sample(geometry, ShapeSlice(space, grid=21))
    assert np.all(field.sigma_sign[~field.mask] == 0.0)
    for g in (0.3, 0.7):  # eq. (20): symmetric motion on gamma2 = -gamma1, antisymmetric on =
        for sign in (-1.0, 1.0):
            block = np.asarray(geometry.sigma_block([g, 0.125, sign * g, 0.125]))
            v = np.array([1.0, sign])
            assert abs(v @ block @ v) < 1e-12 * np.abs(block).max()


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"axes": ("gamma1", "gamma1")}, "the two axes must differ"),
        ({"axes": ("gamma1", "theta")}, "unknown shape coordinate"),
        ({"ranges": ((-4.0, 1.0), (-1.0, 1.0))}, "|gamma1| < pi"),
        ({"ranges": ((1.0, -1.0), (-1.0, 1.0))}, "expected lo < hi"),
        ({"grid": 2}, "expected an integer >= 5"),
        ({"fixed": (0.0, -0.1, 0.0, 0.125)}, "a prismatic coordinate must be in (0, 1] m"),
        ({"mask_radius": -1.0}, "expected a radius from 0 to 1e+06"),
    ],
)
def test_slice_refuses_bad_input(space, kwargs, fragment):
    with pytest.raises(InputError) as info:
        ShapeSlice(space, **kwargs)
    assert fragment in str(info.value)


def test_a_slice_on_the_singular_set_is_refused(reduced, space):
    sl = ShapeSlice(space, ("d1", "d2"), (0.0, 0.1, 0.0, 0.1), ((0.1, 0.2), (0.1, 0.2)))
    with pytest.raises(InputError, match="whole slice lies on the model's singular set"):
        sl.located(reduced)


def test_loop_refuses_the_singular_set(default_slice):
    with pytest.raises(InputError, match="singular set"):
        ShapeLoop(default_slice, (0.05, 0.0), (0.02, 0.02))
    with pytest.raises(InputError, match="leaves the physical shapes"):
        ShapeLoop(default_slice, (3.1, 0.5), (0.1, 0.1))


# --------------------------------------------------------------------------- momentum
def test_momentum_effect_is_of_the_order_of_the_flux(reduced, default_slice):
    """From rest, p builds up by eq. (16): xi_theta nets about 2.9 times the kinematic value."""
    ratios = []
    for eps in (0.02, 0.01, 0.005):
        loop = circle(default_slice, eps)
        kin = np.asarray(kinematic_holonomy(reduced, loop).z)
        driven = driven_holonomy(reduced, loop)
        effect = np.asarray(driven.z) - kin
        ratios.append(effect / kin)
        p_lead, effect_lead = momentum_leading_order(reduced, loop)
        assert driven.p == pytest.approx(p_lead, rel=2.0 * eps)  # measured 1.6 eps
        assert effect[2] == pytest.approx(effect_lead[2], rel=0.01)  # measured <= 0.3 %
    ratios = np.array(ratios)
    assert np.allclose(ratios[:, 2], 1.93, atol=0.02)  # measured 1.934, 1.933, 1.922
    assert np.all(np.abs(ratios[:, :2]) < 2e-3)  # x, y: 0.1 % and 0.06 %


def test_momentum_effect_does_not_fade_when_the_loop_is_slower(reduced, default_slice):
    """The frictionless equations are invariant under t -> c t: p scales as 1/T, g not at all."""
    runs = [driven_holonomy(reduced, circle(default_slice, 0.02, period=T))
            for T in (0.5, 1.0, 4.0)]
    for run, T in zip(runs, (0.5, 1.0, 4.0), strict=True):
        assert run.p * T == pytest.approx(runs[1].p, rel=1e-6)  # measured 3e-7
        assert np.allclose(run.z, runs[1].z, rtol=0.0, atol=1e-10)  # |z| ~ 2e-5, measured 5e-11
    kin = np.asarray(kinematic_holonomy(reduced, circle(default_slice, 0.02)).z)
    assert abs(runs[2].z[2] - kin[2]) > 1.9 * abs(kin[2])


def test_momentum_effect_depends_on_the_time_law_and_not_on_the_direction(reduced,
                                                                          default_slice):
    eps = 0.01
    smooth, uniform = circle(default_slice, eps), circle(default_slice, eps, time_law="uniform")
    clockwise = ShapeLoop(default_slice, CENTRE, (eps, -eps))
    kin_ccw = np.asarray(kinematic_holonomy(reduced, smooth).z)
    kin_cw = np.asarray(kinematic_holonomy(reduced, clockwise).z)
    assert np.allclose(kin_cw, -kin_ccw, rtol=1e-3)
    effect_ccw = driven_holonomy(reduced, smooth).z[2] - kin_ccw[2]
    effect_cw = driven_holonomy(reduced, clockwise).z[2] - kin_cw[2]
    assert effect_ccw < 0 and effect_cw < 0  # the momentum part does not reverse with the loop
    # uniform speed: p(T) = pi^2 eps^2 trace(sigma_ab) / T at leading order
    trace = np.trace(np.asarray(SliceGeometry(reduced, ("gamma1", "gamma2")).sigma_block(
        [CENTRE[0], 0.125, CENTRE[1], 0.125])))
    run = driven_holonomy(reduced, uniform)
    assert run.p == pytest.approx(math.pi**2 * eps**2 * trace, rel=0.05)
    ratio_uniform = (run.z[2] - kin_ccw[2]) / kin_ccw[2]
    assert -0.1 < ratio_uniform < -0.05  # measured -0.077, against +1.93 for the smooth law


# --------------------------------------------------------------------------- I/O and CLI
def test_read_shape_path_of_a_solve_and_of_a_simulation(tmp_path):
    path = read_shape_path(ROOT / "results" / "forward_gait")
    assert path.name == "forward_gait" and path.r.shape == (51, 4)
    sim = tmp_path / "sim"
    sim.mkdir()
    (sim / "trajectory.csv").write_text("t,x,gamma1,d1,gamma2,d2\n0,0,0.1,0.1,0.2,0.1\n"
                                        "1,0,0.2,0.11,0.3,0.1\n")
    assert read_shape_path(sim).r.tolist() == [[0.1, 0.1, 0.2, 0.1], [0.2, 0.11, 0.3, 0.1]]


GRID = ["--grid", "11"]


def test_geometry_cli_writes_figures_fields_and_summary(tmp_path, capsys):
    out = tmp_path / "geo"
    argv = ["geometry", *GRID, "--out", str(out), "--json",
            "--result", str(ROOT / "results" / "forward_gait")]
    assert main(argv) == 0
    s = json.loads(capsys.readouterr().out)
    for name in ("connection.png", "curvature.png", "sigma.png", "fields.json", "geometry.json"):
        assert (out / name).stat().st_size > 0
    assert s["figures"] == ["connection.png", "curvature.png", "sigma.png"]
    assert [p["name"] for p in s["paths"]] == ["paper_forward", "paper_rotary", "forward_gait"]
    c = s["loop_check"]
    assert c["flux_relative_error"] < 0.01  # measured 5.0e-3
    assert c["momentum_effect_ratio"]["xi_theta"] == pytest.approx(1.934, abs=0.01)
    assert c["twice_the_period"]["max_difference"] < 1e-9
    fields = json.loads((out / "fields.json").read_text())
    assert fields["axes"] == ["gamma1", "gamma2"] and fields["fixed"] == {"d1": 0.125,
                                                                          "d2": 0.125}
    assert len(fields["curvature"]["xi_theta"]) == 11 and fields["mask"][5][5] is True
    assert main([*argv[:-2]]) == 0  # its own directory is replaced
    capsys.readouterr()


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--axes", "gamma1,gamma1"], "--axes gamma1,gamma1: the two axes must differ"),
        (["--axes", "gamma1,phi"], "--axes 'phi': unknown shape coordinate"),
        (["--fix", "gamma1=0.2"], "--fix 'gamma1': expected one of d1, d2"),
        (["--range", "gamma1=-3.5:0"], "--range gamma1 = -3.5: an angle must satisfy"),
        (["--range", "gamma1=0:0"], "expected lo < hi"),
        (["--grid", "500"], "exceeds the limit of 201 points per axis"),
        (["--loop", "0.02,0.0"], "singular set"),
        # issue 22: a negative radius ran (the loop reversed)
        (["--loop", "0.5,-0.4,-0.02,0.02"], "--loop [0.5, -0.4, -0.02, 0.02]: the radii RA,RB "
                                            "must be > 0"),
        (["--loop", "0.5,-0.4,0.02,0"], "the radii RA,RB must be > 0"),
        (["--result", "/nonexistent/dir"], "--result /nonexistent/dir: not a result directory"),
    ],
)
def test_geometry_bad_input_exit_2_one_line(tmp_path, capsys, argv, fragment):
    assert main(["geometry", *argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "x").exists()


def test_geometry_result_without_shape_columns_and_foreign_out(tmp_path, capsys):
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "trajectory.csv").write_text("t,x,y\n0,0,0\n")
    assert main(["geometry", *GRID, "--result", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "no shape column gamma1, d1, gamma2, d2" in err and err.count("\n") == 1
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    assert main(["geometry", *GRID, "--out", str(mine)]) == 2
    assert "refusing to replace it" in capsys.readouterr().err
    assert (mine / "notes.txt").read_text() == "keep"


def test_geometry_subprocess_other_slice(tmp_path):
    out = tmp_path / "gd"
    proc = subprocess.run(
        [sys.executable, "-m", "rollerblader_ocp.cli", "geometry", "--axes", "gamma1,d1",
         "--fix", "gamma2=0", "--loop", "0.5,0.125", *GRID, "--out", str(out)],
        capture_output=True, text=True, cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("rollerblader geometry over gamma1,d1 (gamma2 = 0, d2 = 0.125)")
    summary = json.loads((out / "geometry.json").read_text())
    assert summary["slice"]["masked_points"] > 0  # the line gamma1 = 0 is singular
    assert summary["loop_check"]["flux_relative_error"] < 0.01


def test_geometry_out_never_replaces_its_input_or_a_solve(tmp_path, capsys):
    import shutil

    from rollerblader_ocp.cli import main

    solve = tmp_path / "R"
    shutil.copytree(Path(__file__).resolve().parent.parent / "results" / "forward_gait", solve)
    before = sorted(p.name for p in solve.iterdir())
    assert main(["geometry", "--grid", "11", "--result", str(solve), "--out", str(solve)]) == 2
    assert "holds another kind of result (solution.json)" in capsys.readouterr().err
    assert main(["geometry", "--grid", "11", "--out", str(solve)]) == 2
    assert "holds another kind of result" in capsys.readouterr().err
    assert sorted(p.name for p in solve.iterdir()) == before


def test_a_loop_enclosing_the_singular_point_is_refused(tmp_path, capsys):
    from rollerblader_ocp.cli import main

    assert main(["geometry", "--grid", "11", "--loop=0.1,0.1,0.3,0.3", "--out",
                 str(tmp_path / "g")]) == 2
    assert "encloses" in capsys.readouterr().err
    assert not (tmp_path / "g").exists()


# --------------------------------------------------------------------------- other robots
SNAKEBOARD = {"m": 5.0, "J": 0.58, "Jr": 0.2, "Jw": 0.01, "l": 0.4}


@pytest.fixture(scope="module")
def snakeboard() -> ReducedModel:
    return ReducedModel(MechanicalModel(load_robot("snakeboard")))


def snakeboard_connection(phi_f: float, phi_b: float) -> np.ndarray:
    """The snakeboard's connection by hand (Ostrowski et al. 1994; Bullo & Lewis 2003).

    At the identity the wheels at (+-l, 0) rolling along (cos phi, sin phi) allow
    ``-sin(phi) xi_x + cos(phi) (xi_y +- l xi_theta) = 0``; the body velocities allowed by
    both lie along ``a = w_f x w_b = (-2 l c_f c_b, -l sin(phi_f + phi_b), sin(phi_b -
    phi_f))``.  With ``T = m |v|^2 / 2 + J w^2 / 2 + Jr (w + psidot)^2 / 2 + Jw (w +
    phidot_f)^2 / 2 + Jw (w + phidot_b)^2 / 2`` the momentum along ``a`` is ``p = m (a_x
    xi_x + a_y xi_y) + a_theta (Jt xi_theta + Jr psidot + Jw (phidot_f + phidot_b))``, ``Jt = J
    + Jr + 2 Jw``; at ``p = 0`` with ``xi = s a``: ``xi = -A rdot``, ``A = a a_theta (Jr, Jw,
    Jw) / (m (a_x^2 + a_y^2) + Jt a_theta^2)``, columns in the order ``(psi, phi_f, phi_b)``.
    """
    m, J, Jr, Jw, arm = (SNAKEBOARD[k] for k in ("m", "J", "Jr", "Jw", "l"))
    a = np.array([-2.0 * arm * math.cos(phi_f) * math.cos(phi_b),
                  -arm * math.sin(phi_f + phi_b), math.sin(phi_b - phi_f)])
    D = m * (a[0] ** 2 + a[1] ** 2) + (J + Jr + 2.0 * Jw) * a[2] ** 2
    return np.outer(a * a[2] / D, [Jr, Jw, Jw])


def test_snakeboard_connection_against_its_closed_form(snakeboard, rng):
    points = [(0.5, -0.3), (0.0, 0.7), (-1.2, 0.4)]
    points += [tuple(rng.uniform(-1.4, 1.4, 2)) for _ in range(5)]
    for phi_f, phi_b in points:
        A = np.asarray(snakeboard.connection([0.37, phi_f, phi_b]))  # psi is cyclic
        assert np.allclose(A, snakeboard_connection(phi_f, phi_b), rtol=0.0, atol=1e-10)
    # the classic coupled snakeboard (phi_b = -phi_f) with J + Jr + 2 Jw = m l^2:
    # xi_theta = -(Jr / (m l^2)) sin^2(phi) psidot, xi_x = -(Jr / (2 m l)) sin(2 phi) psidot
    m, Jr, arm = SNAKEBOARD["m"], SNAKEBOARD["Jr"], SNAKEBOARD["l"]
    for phi in (0.2, 0.6, 1.0):
        A = np.asarray(snakeboard.connection([0.0, phi, -phi]))
        assert A[2, 0] == pytest.approx(Jr * math.sin(phi) ** 2 / (m * arm * arm), abs=1e-12)
        assert A[0, 0] == pytest.approx(Jr * math.sin(2 * phi) / (2 * m * arm), abs=1e-12)
        assert abs(A[1, 0]) < 1e-15


def test_snakeboard_curvature_by_ad_against_differences_of_its_closed_form(snakeboard):
    """F of (phi_f, phi_b) by CasADi AD vs central differences of the closed form (h = 1e-5)."""
    geometry = SliceGeometry(snakeboard, ("phi_f", "phi_b"))
    h = 1e-5
    for phi_f, phi_b in ((0.5, -0.3), (1.0, 0.8), (-0.4, 1.3)):
        def omega(a, b, k):
            return -snakeboard_connection(a, b)[:, k]
        d_a_omega_b = (omega(phi_f + h, phi_b, 2) - omega(phi_f - h, phi_b, 2)) / (2 * h)
        d_b_omega_a = (omega(phi_f, phi_b + h, 1) - omega(phi_f, phi_b - h, 1)) / (2 * h)
        expected = d_a_omega_b - d_b_omega_a + se2_bracket(omega(phi_f, phi_b, 1),
                                                           omega(phi_f, phi_b, 2))
        F = np.asarray(geometry.curvature([0.0, phi_f, phi_b])[0]).ravel()
        assert np.allclose(F, expected, rtol=1e-7, atol=1e-10)  # measured ~1e-11 absolute


def test_snakeboard_singular_set_from_its_model(snakeboard):
    """Both axles across the board (cos phi_f = cos phi_b = 0): the constraints coincide."""
    space = shape_space(snakeboard)
    assert space.names == ("psi", "phi_f", "phi_b") and space.axes == ("phi_f", "phi_b")
    assert space.units == ("rad",) * 3 and space.defaults == (0.0, 0.5, -0.3)
    sl = ShapeSlice(space, ranges=((-2.0, 2.0), (-2.0, 2.0)), grid=41).located(snakeboard)
    found = sorted(map(tuple, np.round(sl.singular.points / (math.pi / 2)).astype(int)))
    assert found == [(-1, -1), (-1, 1), (1, -1), (1, 1)] and sl.singular.curves == ()
    assert np.max(np.abs(np.abs(sl.singular.points) - math.pi / 2)) < 1e-12


def test_snakeboard_small_loop_and_cli(tmp_path, capsys, snakeboard):
    out = tmp_path / "gs"
    assert main(["geometry", "--robot", "snakeboard", "--grid", "21", "--out", str(out),
                 "--json", "--result", str(ROOT / "results" / "snakeboard_forward")]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["robot"] == "snakeboard" and s["slice"]["axes"] == ["phi_f", "phi_b"]
    assert s["slice"]["fixed"] == {"psi": 0.0}
    assert s["slice"]["ranges"] == {"phi_f": [-1.9, 1.9], "phi_b": [-1.9, 1.9]}  # to show it
    assert len(s["slice"]["singular_set"]["points"]) == 4
    assert [p["name"] for p in s["paths"]] == ["snakeboard_drive", "snakeboard_quadrature",
                                               "snakeboard_forward"]
    c = s["loop_check"]
    assert c["centre"] == {"phi_f": 0.5, "phi_b": -0.3}
    assert c["flux_relative_error"] < 1e-4  # measured 2.0e-5
    assert c["twice_the_period"]["max_difference"] < 1e-9
    fields = json.loads((out / "fields.json").read_text())
    assert fields["units"] == {"phi_f": "rad", "phi_b": "rad"}
    assert np.allclose(np.asarray(fields["connection"]["xi_theta"]["a"][10][10]),
                       -snakeboard_connection(0.0, 0.0)[2, 1], atol=1e-12)
    assert main(["geometry", "--robot", "snakeboard", "--grid", "11", "--loop=1.5,1.5,0.2,0.2",
                 "--out", str(tmp_path / "g2")]) == 2
    err = capsys.readouterr().err
    assert "encloses" in err and "snakeboard's singular set" in err and err.count("\n") == 1


def test_a_robot_without_a_reduced_model_is_refused(tmp_path, capsys):
    # issue 24: a kinematic model of three contacts has a connection too (no momentum)
    for robot, lacks in (("chaplygin_sleigh", "has no reduced or kinematic connection (1 "
                                              "contact(s), fiber dimension 2"),
                         ("roller_racer", "has one shape coordinate (phi)")):
        assert main(["geometry", "--robot", robot, "--out", str(tmp_path / robot)]) == 2
        err = capsys.readouterr().err
        assert f"--robot {robot}: geometry needs a reduced or kinematic model" in err, err
        assert lacks in err
        assert "robots that have both: kinematic_snake, rollerblader, snakeboard, three_skate, " \
               "trailer, two_trailer, wheeled_skater" in err
        assert err.count("\n") == 1 and not (tmp_path / robot).exists()


def test_a_result_of_another_robot_is_refused(tmp_path, capsys):
    cases = ((["--robot", "snakeboard"], "forward_gait", "'rollerblader', not of 'snakeboard'"),
             ([], "snakeboard_drive", "'snakeboard', not of 'rollerblader'"))
    for flags, result, both in cases:
        assert main(["geometry", *flags, "--grid", "11", "--result",
                     str(ROOT / "results" / result), "--out", str(tmp_path / "g")]) == 2
        err = capsys.readouterr().err
        assert f"a result of robot {both}" in err and err.count("\n") == 1
        assert not (tmp_path / "g").exists()


@pytest.mark.parametrize("mask", ["1e308", "1.7"])
def test_a_mask_too_large_is_refused_naming_the_mask(tmp_path, capsys, mask):
    """Hostile campaign (issue 28 item 8): ``--mask 1e308`` (or any radius that keeps the
    default loop from the singular set) was refused as "--loop 0.5,-0.3,...: encloses or
    comes within 1.64 of the singular set", naming a flag the user had not given."""
    from rollerblader_ocp.cli import main

    out = tmp_path / "g"
    assert main(["geometry", "--robot", "snakeboard", "--grid", "9", "--mask", mask,
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--mask" in err, err
    assert not out.exists()
