"""The robots a new user wrote from the tutorial alone (issue 12), each against a truth of its own.

* ``wheeled_skater``: the rear wheel's constraint by hand, and the reduced route against the
  multiplier equations;
* ``trailer``: with its hinge free (no input), the power balance ``dT/dt = u_d . rdot_d`` of
  the driven joints, and mirror symmetry keeping the cart straight;
* ``three_skate``: the skates' constraints by hand, and the kinematic route against the
  multiplier equations.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.model.velocities import body_constraints
from rollerblader_ocp.motion.gait import Channel, Gait
from rollerblader_ocp.motion.simulation import SimulationProblem, simulate
from rollerblader_ocp.robot import registry

ROOT = Path(__file__).resolve().parent.parent


def shipped(name: str):
    return rio.load_simulation(rio.resolve(str(ROOT / "problems" / f"{name}.toml")))


def test_the_wheeled_skaters_rear_wheel_rolls_and_two_routes_agree():
    # rear wheel pair at (-xw, 0) rolling along the body: xi_y - xw xi_theta = 0 at the axle
    problem = shipped("wheeled_skater_stroke")
    reduced = simulate(problem)
    xw = dict(problem.robot.parameters)["xw"]
    xi = reduced.xi
    assert np.max(np.abs(xi[:, 1] - xw * xi[:, 2])) < 1e-10
    xi0 = tuple(float(v) for v in xi[0])
    full = simulate(SimulationProblem("f", problem.gait, problem.duration, route="full",
                                      xi0=xi0, robot=problem.robot))
    assert np.max(np.abs(reduced.trajectory.q - full.trajectory.q)) < 1e-6
    assert np.hypot(*reduced.trajectory.q[-1, :2]) > 0.5  # the stroke moves it about a metre


def _power_balance(sim) -> tuple[float, float]:
    """``T(end) - T(0)`` and ``int u_d . rdot_d dt`` along a full-route simulation."""
    traj, problem = sim.trajectory, sim.problem
    model = MechanicalModel(problem.robot)
    coords = problem.robot.coordinates
    free = tuple(3 + coords.index(c) for c in problem.undriven_names)
    driven = [3 + i for i, c in enumerate(coords) if c not in problem.undriven_names]
    dyn = model.driven_dynamics(free)
    _, _, rddot = problem.gait.evaluate(traj.t)
    power = np.array([float(np.dot(np.asarray(dyn(q, qd, a)[2], dtype=float).ravel(), qd[driven]))
                      for q, qd, a in zip(traj.q, traj.qdot, rddot, strict=True)])
    energy = [float(model.lagrangian(traj.q[k], traj.qdot[k])) for k in (0, -1)]
    work = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(traj.t)))
    return energy[1] - energy[0], work


def test_the_trailers_free_hinge_keeps_the_power_balance():
    # no input at the hinge, no friction: the kinetic energy changes only by the work of the
    # driven joints' forces (the constraint forces do none); trapezoidal work on 800 steps
    sim = simulate(shipped("trailer_stroke"))
    beta = sim.trajectory.q[:, sim.trajectory.model.robot.coordinates.index("beta") + 3]
    assert np.ptp(beta) > 0.5  # the cart swings out in the turn
    gained, work = _power_balance(sim)
    assert abs(gained - work) < 2e-4 * max(abs(work), 1e-3)
    assert float(np.max(sim.trajectory.constraint_residual())) < 1e-8


def test_a_mirror_symmetric_stroke_keeps_the_free_cart_straight():
    # gamma2 = -gamma1, d2 = d1: by symmetry the hinge never turns, and the motion is the
    # one with the hinge held at 0 (driven), a second route
    problem = shipped("trailer_stroke")
    ch = problem.gait.channels
    mirrored = (ch[0], ch[1], Channel(-ch[0].offset, -ch[0].amplitude, ch[0].period,
                                      ch[0].phase), ch[3])
    gait = Gait(problem.gait.names, mirrored)
    free = simulate(SimulationProblem("s", gait, 2.0, route="full", xi0=(None, None, None),
                                      undriven=(("beta", 0.0, None),), robot=problem.robot))
    held = simulate(SimulationProblem(
        "h", Gait((*gait.names, "beta"), (*mirrored, Channel(0, 0, 1, 0))),
        2.0, route="full", xi0=(None, None, None), robot=problem.robot))
    assert np.max(np.abs(free.trajectory.q[:, 7])) < 1e-7
    assert np.max(np.abs(free.trajectory.q - held.trajectory.q)) < 1e-6
    assert free.trajectory.q[-1, 0] > 0.5


def test_the_three_skates_constraints_are_the_hand_derived_ones():
    # hip i at 0.1 m, angle a_i = 0, 120, 240 deg, leg along (cos(a_i + gamma_i), ...), the
    # skate L along it rolling along the leg: no foot velocity across the leg
    model = MechanicalModel(registry.load_robot("three_skate"))
    L = dict(model.robot.parameters)["L"]
    Wb = body_constraints(model.W, model.q, 3)
    rng = np.random.default_rng(1)
    for _ in range(4):
        r = rng.uniform(-0.6, 0.6, 3)
        built = np.asarray(Wb(r), dtype=float)
        for i in range(3):
            a = 2.0 * math.pi * i / 3.0
            hip = 0.1 * np.array([math.cos(a), math.sin(a)])
            u = np.array([math.cos(a + r[i]), math.sin(a + r[i])])
            n = np.array([-u[1], u[0]])  # across the leg
            p = hip + L * u
            row = np.zeros(6)
            row[0:2] = n
            row[2] = n[0] * -p[1] + n[1] * p[0]
            row[3 + i] = L  # the hip's rate moves the foot across the leg by L
            scale = built[i, 3 + i] / L
            assert np.max(np.abs(built[i] / scale - row)) < 1e-9


def test_the_three_skates_wave_moves_kinematically_and_by_the_multiplier_equations():
    problem = shipped("three_skate_wave")
    kin = simulate(problem)
    xi0 = tuple(float(v) for v in kin.xi[0])
    full = simulate(SimulationProblem("f", problem.gait, problem.duration, route="full",
                                      xi0=xi0, robot=problem.robot))
    assert np.max(np.abs(kin.trajectory.q - full.trajectory.q)) < 1e-6
    assert abs(kin.trajectory.q[-1, 2]) > 0.5  # the travelling wave spins the platform


def _racer_coefficients(phi, m1, I1, m2, I2, d1, d2):
    """The Roller Racer's momentum ``p = k u + m phidot`` and ``p' = b p phidot + c phidot^2``.

    A hand derivation (sympy, then simplified): ``u = xi_x`` the front platform's speed,
    ``D = d1 cos phi + d2``, ``E = d1 + d2 cos phi``, ``K = (I1 + I2) sin^2 phi + m1 D^2 +
    m2 E^2``, ``J = I1 + I2 + m2 (d1^2 - d2^2)``; ``p`` is the momentum along the motion
    with the joint held, ``(cos theta, sin theta, -sin phi / D, 0)``.
    """
    s, c = math.sin(phi), math.cos(phi)
    D, E = d1 * c + d2, d1 + d2 * c
    K = (I1 + I2) * s * s + m1 * D * D + m2 * E * E
    J = I1 + I2 + m2 * (d1 * d1 - d2 * d2)
    k = K / D**2
    m = s * (I1 * d2 - I2 * d1 * c + m2 * d1 * d2 * E) / D**2
    b = E * J * s / (D * K)
    cc = (I1 * d2 * (m1 * d1 + (m1 + m2) * d2 * c + m2 * d1 * c * c)
          - I2 * d1 * (m2 * d2 + (m1 + m2) * d1 * c + m1 * d2 * c * c)
          + m1 * m2 * d1 * d2 * (d1 * d1 - d2 * d2) * s * s) / (D * K)
    return k, m, b, cc


def test_the_roller_racers_momentum_equation_against_the_kkt_accelerations():
    # p' from the full model's KKT accelerations (any torque) equals b p phidot + c phidot^2:
    # no p^2 term and no torque term (eq. 16's form for this robot)
    robot = registry.load_robot("roller_racer")
    values = dict(robot.parameters)
    pv = [values[k] for k in ("m1", "I1", "m2", "I2", "d1", "d2")]
    d1, d2 = pv[4], pv[5]
    model = MechanicalModel(robot)
    rng = np.random.default_rng(1)
    h = 1e-6
    worst = 0.0
    for _ in range(50):
        th, phi = rng.normal(), rng.uniform(-1.2, 1.2)
        u, phid, tau = rng.normal(size=3)
        om = -(u * math.sin(phi) + d2 * phid) / (d1 * math.cos(phi) + d2)
        q = np.array([rng.normal(), rng.normal(), th, phi])
        qd = np.array([u * math.cos(th), u * math.sin(th), om, phid])
        qdd = np.asarray(model.kkt_dynamics(q, qd, [tau])[0], dtype=float).ravel()
        udot = (math.cos(th) * qdd[0] + math.sin(th) * qdd[1]
                + om * (-math.sin(th) * qd[0] + math.cos(th) * qd[1]))
        k, m, b, c = _racer_coefficients(phi, *pv)
        kp, mp = _racer_coefficients(phi + h, *pv)[:2]
        km, mm = _racer_coefficients(phi - h, *pv)[:2]
        dk, dm = (kp - km) / (2 * h), (mp - mm) / (2 * h)
        p = k * u + m * phid
        pdot = dk * phid * u + k * udot + dm * phid**2 + m * qdd[3]
        worst = max(worst, abs(pdot - (b * p * phid + c * phid**2)) / (1.0 + abs(pdot)))
    assert worst < 1e-7  # the central differences' error


def test_the_described_roller_racer_can_never_return_to_rest():
    # w = exp(-B(phi)) p (B' = b) obeys w' = exp(-B) c(phi) phidot^2; with the description's
    # values c > 0 on the whole joint range (c(0) = (I1 d2 - I2 d1)/(d1 + d2)^2 > 0), so w
    # only grows from 0: no rest-to-rest motion exists.  A heavier rear platform
    # (I2 d1 > I1 d2, problems/roller_racer_forward.toml) makes c(0) < 0, and it does.
    values = dict(registry.load_robot("roller_racer").parameters)
    pv = [values[k] for k in ("m1", "I1", "m2", "I2", "d1", "d2")]
    I1, I2, d1, d2 = pv[1], pv[3], pv[4], pv[5]
    cs = [_racer_coefficients(phi, *pv)[3] for phi in np.linspace(-1.2, 1.2, 241)]
    assert min(cs) > 0.003
    assert abs(_racer_coefficients(0.0, *pv)[3] - (I1 * d2 - I2 * d1) / (d1 + d2) ** 2) < 1e-15
    # the reduced model's eq. (16) at phi = 0 (its p is -D times ours): sigma_rr = -2 D c(0)
    from rollerblader_ocp.model.reduced import ReducedModel

    reduced = ReducedModel(MechanicalModel(registry.load_robot("roller_racer")))
    sigma_rr = float(reduced.sigma([0.0])[0])
    assert abs(sigma_rr + 2.0 * (d1 + d2) * _racer_coefficients(0.0, *pv)[3]) < 1e-12
    heavier = [*pv[:3], 0.1, *pv[4:]]
    assert _racer_coefficients(0.0, *heavier)[3] < -0.01
    problem, _ = rio.load_ocp_problem(rio.resolve(str(ROOT / "problems" /
                                                      "roller_racer_forward.toml")))
    assert dict(problem.robot.parameters)["I2"] == 0.1


def test_the_three_skate_optimum_is_unstable_and_verified_by_the_strict_resimulation():
    # results/three_skate_forward: the optimum's open-loop motion amplifies CVODES's own
    # error, so its verification was repeated at 1e-12 (docs/ocp.md); the 1e-12 and 1e-13
    # runs agree far better than 1e-10 does with either, and the strict one hits the target
    import json

    from rollerblader_ocp.motion.simulation import simulate_ode
    from rollerblader_ocp.ocp.control_model import control_model

    directory = ROOT / "results" / "three_skate_forward"
    summary = json.loads((directory / "solution.json").read_text())
    assert summary["verified"] and summary["verification"]["resimulation_tolerance"] == 1e-12
    data = np.genfromtxt(directory / "trajectory.csv", delimiter=",", names=True)
    names = data.dtype.names
    q0 = np.array([data[n][0] for n in names[1:7]])
    qdot0 = np.array([data[n][0] for n in names[7:13]])
    U = np.column_stack([data[n][:-1] for n in names[13:16]])
    model = control_model("full", registry.load_robot("three_skate"))
    z0 = model.encode_loose(q0, qdot0)
    ends = {tol: simulate_ode(model.ode, z0, U, 4.0, tol=tol)[-1] for tol in (1e-10, 1e-12, 1e-13)}
    strict = float(np.max(np.abs(ends[1e-12] - ends[1e-13])))
    loose = float(np.max(np.abs(ends[1e-10] - ends[1e-13])))
    assert strict < 1e-5 < loose and loose > 20.0 * strict
    assert abs(ends[1e-13][0] - 0.1) < 1e-4 and abs(ends[1e-13][2]) < 1e-4


def test_the_sleigh_with_a_rotor_only_ever_speeds_up():
    # problems/sleigh_rotor_spin: xi_x' = a xi_theta^2 whatever the rotor does, so xi_x never
    # decreases and its gain is a int xi_theta^2 dt (trapezoid on the 200 Hz output)
    problem = shipped("sleigh_rotor_spin")
    sim = simulate(problem)
    a = dict(problem.robot.parameters)["a"]
    xi, t = sim.xi, sim.trajectory.t
    assert np.min(np.diff(xi[:, 0])) > -1e-12
    gain = a * float(np.sum(0.5 * (xi[1:, 2] ** 2 + xi[:-1, 2] ** 2) * np.diff(t)))
    assert abs((xi[-1, 0] - xi[0, 0]) - gain) < 1e-4 * gain
    assert xi[-1, 0] > 0.5  # six swings: over half a metre per second, never braking


def _newton_euler(P: dict, q: np.ndarray, qd: np.ndarray, tau: float) -> np.ndarray:
    """The Roller Racer's accelerations by Newton-Euler, body by body (no Lagrangian, no AD).

    Front body (mass and wheels at its axle) and rear body (mass and wheels d2 behind the
    hinge): force and moment balance of each with the lateral wheel forces ``lam_i n_i``,
    the hinge force ``F_H`` (equal and opposite), the joint torque (``-tau`` on the front,
    ``+tau`` on the rear) and rolling resistance ``-c (v . e) e`` at each axle; with the
    no-slip conditions differentiated once, eight linear equations in
    ``(xdd, ydd, thdd, phidd, lam1, lam2, F_Hx, F_Hy)``.
    """
    m1, I1, m2, I2, d1, d2, c = (P[k] for k in ("m1", "I1", "m2", "I2", "d1", "d2", "c_roll"))
    Jm = np.array([[0.0, -1.0], [1.0, 0.0]])
    th, ps = q[2], q[2] + q[3]
    thd, psd = qd[2], qd[2] + qd[3]
    e1 = np.array([math.cos(th), math.sin(th)])
    e2 = -np.array([math.cos(ps), math.sin(ps)])  # the rear body points backwards
    n1, n2 = Jm @ e1, Jm @ e2
    h, s2 = -d1 * e1, d2 * e2  # front axle -> hinge, hinge -> rear axle

    def point(r_th, r_ps):  # acceleration L qdd + kappa and velocity of base + r_th + r_ps
        L = np.zeros((2, 4))
        L[:, 0:2] = np.eye(2)
        L[:, 2] = Jm @ (r_th + r_ps)
        L[:, 3] = Jm @ r_ps
        return (L, -thd**2 * r_th - psd**2 * r_ps,
                qd[:2] + thd * (Jm @ r_th) + psd * (Jm @ r_ps))

    zero = np.zeros(2)
    L1, k1, v1 = point(zero, zero)
    L2, k2, v2 = point(h, s2)
    F1, F2 = -c * (v1 @ e1) * e1, -c * (v2 @ e2) * e2
    A, b = np.zeros((8, 8)), np.zeros(8)
    A[0:2, 0:4], A[0:2, 4], A[0:2, 6:8] = m1 * L1, -n1, -np.eye(2)
    b[0:2] = F1 - m1 * k1
    A[2, 2], A[2, 6:8], b[2] = I1, [h[1], -h[0]], -tau  # moments about the front axle
    A[3:5, 0:4], A[3:5, 5], A[3:5, 6:8] = m2 * L2, -n2, np.eye(2)
    b[3:5] = F2 - m2 * k2
    A[5, 2] = A[5, 3] = I2
    A[5, 6:8], b[5] = [s2[1], -s2[0]], tau  # about the rear axle: the hinge is at -s2
    A[6, 0:4], b[6] = n1 @ L1, -(n1 @ k1) - thd * ((Jm @ n1) @ v1)
    A[7, 0:4], b[7] = n2 @ L2, -(n2 @ k2) - psd * ((Jm @ n2) @ v2)
    return np.linalg.solve(A, b)[:4]


def test_the_roller_racer_by_newton_euler_matches_the_builders_lagrangian():
    # a second derivation by another method: the builder's KKT accelerations against the
    # bodies' force and moment balances, at random constrained states, with and without
    # rolling resistance (agreement 5e-14; a 1 mm change of d1 in the reference alone opens
    # a 4e-3 gap)
    base = registry.load_robot("roller_racer")
    rng = np.random.default_rng(0)
    for c_roll in (0.0, 0.7):
        robot = base.with_parameters({"c_roll": c_roll})
        P, f = dict(robot.parameters), MechanicalModel(robot).kkt_dynamics
        d1, d2 = P["d1"], P["d2"]
        worst = 0.0
        for _ in range(40):
            q = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-math.pi, math.pi),
                      rng.uniform(-1.1, 1.1)]
            u, phid, tau = rng.uniform(-2, 2), rng.uniform(-3, 3), rng.uniform(-1, 1)
            om = -(u * math.sin(q[3]) + d2 * phid) / (d1 * math.cos(q[3]) + d2)
            qd = np.array([u * math.cos(q[2]), u * math.sin(q[2]), om, phid])
            ours = np.asarray(f(q, qd, [tau])[0], dtype=float).ravel()
            ref = _newton_euler(P, q, qd, tau)
            worst = max(worst, float(np.max(np.abs(ours - ref))) / max(1.0, np.max(np.abs(ref))))
        assert worst < 1e-10


def test_a_generated_problem_names_a_robot_by_its_file_unless_it_is_the_named_one(tmp_path):
    # the plan's refine.toml kept the base's relative "rollerblader.toml" (resolved from
    # another directory) when a robot file had a named robot's name; a robot is recognised
    # by its description and file, never by its name
    assert registry.robot_reference(registry.load_robot("snakeboard")) == "snakeboard"
    impostor = tmp_path / "rollerblader.toml"
    impostor.write_text((Path(__file__).resolve().parent.parent / "robots" /
                         "snakeboard.toml").read_text())
    robot = registry.load_robot(str(impostor))
    assert robot.name == "rollerblader"
    assert registry.robot_reference(robot) == str(impostor.resolve())
    assert registry.load_robot(registry.robot_reference(robot)).coordinates == \
        ("psi", "phi_f", "phi_b")
