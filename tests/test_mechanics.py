"""Robots built from their descriptions, each against an independent truth.

* the rollerblader against the hand-written oracle (model/full.py, model/reduced.py);
* the Chaplygin sleigh against its classical closed-form solution;
* the snakeboard against the classic coupled-steering equations (Ostrowski et al. 1994).
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from conftest import random_q

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.layout import FULL_STATE, REDUCED_STATE, Q, U, V
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.model.reduced import ReducedModel
from rollerblader_ocp.ocp.control_model import FullControlModel
from rollerblader_ocp.paper.model import paper_model
from rollerblader_ocp.paper.oracle import FullModel
from rollerblader_ocp.paper.parameters import Parameters
from rollerblader_ocp.robot.registry import load_robot

ROUND_OFF = 1e-12
"""Relative agreement of two derivations of the same expression."""


def ev(fun, *args):
    out = fun(*args)
    if isinstance(out, tuple):
        return tuple(np.asarray(o, dtype=float) for o in out)
    return np.asarray(out, dtype=float)


def close(a, b, tol=ROUND_OFF) -> bool:
    a, b = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    return float(np.max(np.abs(a - b))) <= tol * max(1.0, float(np.max(np.abs(b))))


@pytest.fixture(scope="module")
def described():
    return MechanicalModel(load_robot("rollerblader"))


@pytest.fixture(scope="module")
def sleigh():
    return MechanicalModel(load_robot("chaplygin_sleigh"))


@pytest.fixture(scope="module")
def snakeboard():
    return MechanicalModel(load_robot("snakeboard"))


# ---------------------------------------------------------------- rollerblader vs oracle
def test_rollerblader_names_match_the_oracle(described):
    assert described.layout.names == Q.names
    assert described.velocity_layout.names == V.names
    assert described.input_layout.names == U.names
    assert described.choice.frame == "world"
    assert described.choice.slaved_names == ("d1dot", "d2dot")


@pytest.mark.parametrize("c_roll", [0.0, 3.0])
def test_rollerblader_full_model_matches_the_oracle(described, rng, c_roll):
    if c_roll:
        described = MechanicalModel(load_robot("rollerblader").with_parameters({"c_roll": c_roll}))
    oracle = FullModel(Parameters(c_roll=c_roll))
    for _ in range(10):
        q, qd = random_q(rng), rng.normal(size=7)
        v, u, rdd = rng.normal(size=5), rng.normal(size=4), rng.normal(size=4)
        pairs = [
            (described.lagrangian(q, qd), oracle.lagrangian(q, qd)),
            (described.mass_matrix(q), oracle.mass_matrix(q)),
            (described.coriolis(q, qd), oracle.coriolis(q, qd)),
            (described.constraint_forms(q), oracle.constraint_forms(q)),
            (described.distribution_basis(q), oracle.distribution_basis(q)),
            (described.ode(np.r_[q, v], u), oracle.ode(np.r_[q, v], u)),
            *zip(described.kkt_dynamics(q, qd, u), oracle.kkt_dynamics(q, qd, u), strict=True),
            *zip(described.rolling_resistance(q, qd), oracle.rolling_resistance(q, qd),
                 strict=True),
            *zip(described.contact_positions(q), oracle.skate_positions(q), strict=True),
        ]
        pairs += list(zip(described.prescribed_shape_dynamics(q, qd, rdd),
                          oracle.prescribed_shape_dynamics(q, qd, rdd), strict=True))
        for k, (a, b) in enumerate(pairs):  # the same expression graph: bit for bit
            assert np.array_equal(np.asarray(a), np.asarray(b)), k


def test_rollerblader_parameters_override_like_the_oracle(rng):
    values = {"m": 3.0, "M": 20.0, "Ic": 15.0, "Ip": 7.0, "b": 0.08}
    described = MechanicalModel(load_robot("rollerblader").with_parameters(values))
    oracle = FullModel(Parameters(**values))
    q, v, u = random_q(rng), rng.normal(size=5), rng.normal(size=4)
    assert np.array_equal(np.asarray(described.ode(np.r_[q, v], u)),
                          np.asarray(oracle.ode(np.r_[q, v], u)))


def test_the_paper_model_is_the_description_with_the_papers_names(rng):
    # what every command runs for the paper's robot: its description, bit for bit the oracle,
    # with the oracle's instruction count (the same expression graph)
    paper, oracle = paper_model(Parameters(c_roll=2.0)), FullModel(Parameters(c_roll=2.0))
    assert paper.robot.name == "rollerblader" and paper.params == Parameters(c_roll=2.0)
    assert FullControlModel(paper).layout == FULL_STATE  # the state's names, by construction
    assert paper.ode.n_instructions() == oracle.ode.n_instructions()
    assert ReducedModel(paper).ode.n_instructions() == ReducedModel(oracle).ode.n_instructions()
    q, v, u = random_q(rng), rng.normal(size=5), rng.normal(size=4)
    for fn in ("skate_positions", "drawing_geometry"):
        assert getattr(paper, fn).name_out() == getattr(oracle, fn).name_out()
        for a, b in zip(getattr(paper, fn)(q), getattr(oracle, fn)(q), strict=True):
            assert np.array_equal(np.asarray(a), np.asarray(b)), fn
    assert np.array_equal(np.asarray(paper.ode(np.r_[q, v], u)),
                          np.asarray(oracle.ode(np.r_[q, v], u)))


def test_rollerblader_automatic_velocity_choice_is_the_papers():
    robot = replace(load_robot("rollerblader"), slaved=())
    choice = MechanicalModel(robot).choice
    assert choice.frame == "world"
    assert choice.slaved_names == ("d1dot", "d2dot")
    assert choice.min_det == pytest.approx(1.0, abs=1e-12)  # the d columns are diag(-1, 1)


def test_rollerblader_drawing_points_match_the_oracle(described, rng):
    oracle = FullModel()
    q = random_q(rng)
    ours = dict(zip(described.drawing_geometry.name_out(), ev(described.drawing_geometry, q),
                    strict=True))
    theirs = dict(zip(oracle.drawing_geometry.name_out(), ev(oracle.drawing_geometry, q),
                      strict=True))
    for mine, oracle_name in (("centre", "centre"), ("leg1:anchor", "joint1"),
                              ("leg2:anchor", "joint2"), ("skate1:point", "tip1"),
                              ("skate2:point", "tip2"), ("skate1:roll", "roll1"),
                              ("skate2:roll", "roll2")):
        assert close(ours[mine], theirs[oracle_name]), mine


def test_rollerblader_reduced_model_matches_the_oracle(described, reduced, rng):
    ours = ReducedModel(described)
    assert ours.state_layout == REDUCED_STATE
    for _ in range(10):  # bit for bit: the same graph as the oracle's
        q = random_q(rng)
        r, rd, p, u = q[3:], rng.normal(size=4), rng.normal(), rng.normal(size=4)
        z = np.r_[q, rd, p]
        for fn in ("connection", "inverse_locked_inertia", "sigma", "shape_inertia",
                   "coriolis_tensor"):
            mine, theirs = getattr(ours, fn)(r), getattr(reduced, fn)(r)
            if not isinstance(mine, tuple):
                mine, theirs = (mine,), (theirs,)
            for a, b in zip(mine, theirs, strict=True):
                assert np.array_equal(np.asarray(a), np.asarray(b)), fn
        assert np.array_equal(np.asarray(ours.momentum_rate(r, rd, p)),
                              np.asarray(reduced.momentum_rate(r, rd, p)))
        assert np.array_equal(np.asarray(ours.ode(z, u)), np.asarray(reduced.ode(z, u)))


# ---------------------------------------------------------------- Chaplygin sleigh
def test_sleigh_has_no_reduced_model_and_says_why(sleigh):
    with pytest.raises(InputError, match="fiber dimension 2"):
        ReducedModel(sleigh)


def test_sleigh_velocities_are_forward_speed_and_yaw_rate(sleigh):
    assert sleigh.choice.frame == "body"
    assert sleigh.velocity_layout.names == ("xi_x", "xi_theta")


def sleigh_constants(sleigh):
    P = dict(sleigh.robot.parameters)
    return P["m"], P["I"] + P["m"] * P["a"] ** 2, P["a"]


def test_sleigh_equations_are_the_classical_ones(sleigh, rng):
    # v' = a w^2 and w' = -m a v w / (I + m a^2), v the speed along the skate, w the yaw rate
    m, J, a = sleigh_constants(sleigh)
    for _ in range(10):
        z = np.r_[rng.normal(size=3), rng.normal(size=2)]
        v, w = z[3:]
        vdot = ev(sleigh.ode, z, np.zeros(0)).ravel()[3:]
        assert close(vdot, [a * w**2, -m * a * v * w / J])


def test_sleigh_straightens_out_along_the_closed_form(sleigh):
    # energy E is conserved and v(t) = V tanh(k V t + atanh(v0 / V)), V = sqrt(2E/m), k = m a / J
    m, J, a = sleigh_constants(sleigh)
    v0, w0 = 0.2, 3.0
    E = 0.5 * m * v0**2 + 0.5 * J * w0**2
    V, k = math.sqrt(2 * E / m), m * a / J
    times = np.linspace(0.0, 5.0, 11)
    z = ca.SX.sym("z", 5)
    ode = {"x": z, "ode": sleigh.ode(z, ca.DM.zeros(0))}
    F = ca.integrator("sleigh", "cvodes", ode, 0.0, times[1:],
                      {"abstol": 1e-12, "reltol": 1e-12})
    path = np.asarray(F(x0=[0, 0, 0, v0, w0])["xf"], dtype=float).T
    v, w = path[:, 3], path[:, 4]
    energy = 0.5 * m * v**2 + 0.5 * J * w**2
    assert np.max(np.abs(energy - E)) < 1e-9 * E
    assert np.max(np.abs(v - V * np.tanh(k * V * times[1:] + math.atanh(v0 / V)))) < 1e-8
    assert abs(w[-1]) < 1e-3 * abs(w0)  # it straightens out: the spin has gone into speed


# ---------------------------------------------------------------- snakeboard
def snake_constants(snakeboard):
    P = dict(snakeboard.robot.parameters)
    return P["m"], P["l"], P["Jr"]


def test_snakeboard_satisfies_the_classic_inertia_assumption(snakeboard):
    P = dict(snakeboard.robot.parameters)
    assert P["J"] + P["Jr"] + 2 * P["Jw"] == pytest.approx(P["m"] * P["l"] ** 2, abs=1e-14)


def test_snakeboard_velocities_are_regular_in_the_steering_bounds(snakeboard):
    # slaving (xi_y, xi_theta): the block's determinant is -2 l cos(phi_f) cos(phi_b)
    assert snakeboard.choice.frame == "body"
    assert snakeboard.choice.slaved_names == ("xi_y", "xi_theta")
    _, ell, _ = snake_constants(snakeboard)
    assert snakeboard.choice.min_det == pytest.approx(2 * ell * math.cos(1.0) ** 2, rel=1e-9)


@pytest.mark.parametrize("phi, psid, phid, p", [(0.3, 0.7, -0.4, 0.2), (-0.8, 1.1, 0.9, -0.5),
                                                (0.95, -2.0, 0.3, 1.4)])
def test_snakeboard_reduced_model_is_the_classic_one(snakeboard, phi, psid, phid, p):
    # coupled steering phi_b = -phi_f = -phi, J + J_r + 2 J_w = m l^2 (Ostrowski et al.):
    # xi_1 = (p - J_r sin 2phi psidot) / (2 m l), xi_2 = 0, xi_3 = tan(phi) xi_1 / l,
    # pdot = 2 J_r cos^2(phi) psidot phidot - tan(phi) p phidot
    m, ell, Jr = snake_constants(snakeboard)
    red = ReducedModel(snakeboard)
    r, rd = np.array([0.4, phi, -phi]), np.array([psid, phid, -phid])
    xi1 = (p - Jr * math.sin(2 * phi) * psid) / (2 * m * ell)
    assert close(red.body_velocity(r, rd, p), [xi1, 0.0, math.tan(phi) * xi1 / ell])
    pdot = 2 * Jr * math.cos(phi) ** 2 * psid * phid - math.tan(phi) * p * phid
    assert close(red.momentum_rate(r, rd, p), pdot)


def test_snakeboard_momentum_is_the_classic_one(snakeboard, rng):
    # p = 2 m l xi_1 + J_r sin(2 phi) psidot on a coupled, constraint-satisfying velocity
    m, ell, Jr = snake_constants(snakeboard)
    red = ReducedModel(snakeboard)
    phi, psid, phid, xi1 = 0.6, 0.8, -0.3, 0.25
    q = np.array([0.3, -0.2, 0.7, 0.1, phi, -phi])
    xi = np.array([xi1, 0.0, math.tan(phi) * xi1 / ell])
    c, s = math.cos(q[2]), math.sin(q[2])
    qdot = np.r_[c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[2], psid, phid, -phid]
    assert np.max(np.abs(ev(snakeboard.constraint_forms, q) @ qdot)) < 1e-14
    expected = 2 * m * ell * xi1 + Jr * math.sin(2 * phi) * psid
    assert float(red.momentum(q, qdot)) == pytest.approx(expected, rel=1e-12)


def test_snakeboard_full_dynamics_follow_the_classic_equations(snakeboard):
    # An independent route: the full model's Lagrange-d'Alembert equations with multipliers,
    # the shape driven along a coupled drive gait from rest, against the classic reduced
    # equations integrated alone.
    m, ell, Jr = snake_constants(snakeboard)
    t = ca.SX.sym("t")
    a_psi, a_phi, w = 1.0, 0.5, 2 * math.pi
    psi, phi = a_psi * ca.sin(w * t), a_phi * ca.sin(w * t)
    dpsi, dphi = ca.jacobian(psi, t), ca.jacobian(phi, t)
    r = ca.vertcat(psi, phi, -phi)
    rd = ca.vertcat(dpsi, dphi, -dphi)
    rdd = ca.jacobian(rd, t)
    x = ca.SX.sym("x", 6)
    gdd = snakeboard.prescribed_shape_dynamics(ca.vertcat(x[0:3], r), ca.vertcat(x[3:6], rd),
                                               rdd)[0]
    y = ca.SX.sym("y", 4)  # classic: (x, y, theta, p)
    xi1 = (y[3] - Jr * ca.sin(2 * phi) * dpsi) / (2 * m * ell)
    classic = ca.vertcat(xi1 * ca.cos(y[2]), xi1 * ca.sin(y[2]), ca.tan(phi) * xi1 / ell,
                         2 * Jr * ca.cos(phi) ** 2 * dpsi * dphi - ca.tan(phi) * y[3] * dphi)
    opts = {"abstol": 1e-11, "reltol": 1e-11}
    full = ca.integrator("full", "cvodes", {"x": x, "t": t, "ode": ca.vertcat(x[3:6], gdd)},
                         0.0, 3.0, opts)
    ref = ca.integrator("classic", "cvodes", {"x": y, "t": t, "ode": classic}, 0.0, 3.0, opts)
    g_full = np.asarray(full(x0=np.zeros(6))["xf"], dtype=float).ravel()[:3]
    g_ref = np.asarray(ref(x0=np.zeros(4))["xf"], dtype=float).ravel()[:3]
    assert np.max(np.abs(g_full - g_ref)) < 1e-7
    assert g_ref[0] > 0.5  # the in-phase drive gait pumps momentum: a net forward motion


# ---------------------------------------------------------------- Roller Racer (issue 12)
def test_roller_racer_against_its_hand_derivation(rng):
    # front wheels under the front body's centre (xi_y = 0), hitch d1 behind, rear wheels and
    # rear centre of mass d2 behind the hitch, rear heading theta + pi + phi
    robot = load_robot("roller_racer")
    model = MechanicalModel(robot)
    P = dict(robot.parameters)
    d1, d2 = P["d1"], P["d2"]
    for _ in range(5):
        q, qd = np.r_[rng.normal(size=3), rng.uniform(-1.0, 1.0)], rng.normal(size=4)
        th, phi = q[2], q[3]
        W = ev(model.constraint_forms, q)
        rear = [-math.sin(th + phi), math.cos(th + phi), -(d1 * math.cos(phi) + d2), -d2]
        assert close(W[0], [-math.sin(th), math.cos(th), 0.0, 0.0])
        assert close(-W[1], rear)  # the rear wheels roll along -x of the rear frame
        c2dot = qd[:2] + d1 * qd[2] * np.array([math.sin(th), -math.cos(th)]) \
            + d2 * (qd[2] + qd[3]) * np.array([math.sin(th + phi), -math.cos(th + phi)])
        T = 0.5 * (P["m1"] * qd[:2] @ qd[:2] + P["I1"] * qd[2] ** 2
                   + P["m2"] * c2dot @ c2dot + P["I2"] * (qd[2] + qd[3]) ** 2)
        assert float(model.lagrangian(q, qd)) == pytest.approx(T, rel=1e-13)


def test_roller_racer_reduced_kinematics_are_the_classic_ones():
    # xi_y = 0 and theta' = -(xi_x sin(phi) + d2 phi') / (d1 cos(phi) + d2) for any momentum
    robot = load_robot("roller_racer")
    red = ReducedModel(MechanicalModel(robot))
    P = dict(robot.parameters)
    for phi, phid, p in [(0.4, 0.3, 0.5), (-0.9, -1.2, -0.2), (0.0, 0.7, 0.0)]:
        xi = ev(red.body_velocity, [phi], [phid], p).ravel()
        assert abs(xi[1]) < 1e-15
        expected = -(xi[0] * math.sin(phi) + P["d2"] * phid) / (P["d1"] * math.cos(phi) + P["d2"])
        assert xi[2] == pytest.approx(expected, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("name", ["q", "qdot", "u", "v", "centre", "front_wheels_roll",
                                  "rotor_origin", "front_axle_anchor"])
def test_element_names_cannot_clash_with_derived_or_argument_names(name):
    # issue 22: a contact named like a Function argument (q) or like another element's
    # derived name (front_wheels_roll beside front_wheels) was "Duplicate IO name" (exit 3)
    from rollerblader_ocp.figures.robot_drawing import DescribedDrawing
    from rollerblader_ocp.motion.trajectory import robot_geometry

    robot = load_robot("snakeboard")
    contacts = (robot.contacts[0], replace(robot.contacts[1], name=name))
    model = MechanicalModel(replace(robot, contacts=contacts))
    keys = model.drawing_geometry.name_out()
    assert len(set(keys)) == len(keys) and f"{name}:point" in keys
    assert model.contact_positions.name_out() == ["front_wheels:point", f"{name}:point"]
    geo = robot_geometry(model, np.zeros((1, model.nq)))
    drawing = DescribedDrawing(model)
    assert drawing.drawable(geo) and all(k in geo for pair in model.segments for k in pair)
    assert close(geo[f"{name}:point"], [-0.4, 0.0])
