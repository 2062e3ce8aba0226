"""Controllability of any described robot at rest: its full model (and reduced, if any) posed
as control-affine systems, checked like the paper's robot (:mod:`.report`)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollerblader_ocp.controllability.report import group_reading
from rollerblader_ocp.controllability.stlc import check, equilibrium_scale
from rollerblader_ocp.controllability.system import ControlAffineSystem
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.se2 import rotation
from rollerblader_ocp.model.kinematic import KinematicModel
from rollerblader_ocp.model.mechanics import MechanicalModel
from rollerblader_ocp.model.reduced import ReducedModel, fiber_dimensions
from rollerblader_ocp.motion import routes
from rollerblader_ocp.robot.description import RobotDescription


def full_robot_system(model: MechanicalModel) -> ControlAffineSystem:
    """The minimal-velocity model ``z = (q, v)``, inputs the actuators' (affine in u)."""
    z = ca.SX.sym("z", model.nq + model.v.numel())
    u = ca.SX.sym("u", model.u.numel())
    names = model.layout.names + model.velocity_layout.names
    return ControlAffineSystem.from_dynamics(z, u, model.ode(z, u), names,
                                             model.input_layout.names)


def reduced_robot_system(model: MechanicalModel) -> ControlAffineSystem:
    """The reduced model with the shape accelerations as inputs, ``z = (g, r, rdot, p)``.

    Notes
    -----
    As for the paper's robot: eq. (15) and (5) for the pose, ``d/dt r = rdot``,
    ``d/dt rdot = a`` and eq. (16) for p.  Every joint is then driven directly, which
    eq. (17) allows when every joint is actuated.
    """
    if len(model.robot.inputs) != len(model.robot.links):
        raise InputError(f"robot {model.robot.name!r} has passive joints: its shape "
                         "accelerations are not all inputs; use the full model")
    red = ReducedModel(model)
    layout = red.state_layout
    z = ca.SX.sym("z", len(layout))
    a = ca.SX.sym("a", red.nr)
    val = [z[layout.index(k)] for k in ("shape", "rdot", "p")]
    xi = ca.substitute([red.xi_expr], [red.r, red.rdot, red.p], val)[0]
    pdot = ca.substitute([red.G], [red.r, red.rdot, red.p], val)[0]
    gdot = ca.vertcat(ca.mtimes(rotation(z[2]), xi[0:2]), xi[2])
    xdot = ca.vertcat(gdot, z[layout.index("rdot")], a, pdot)
    names = tuple(f"{c}ddot" for c in model.robot.coordinates)
    return ControlAffineSystem.from_dynamics(z, a, xdot, layout.names, names)


def kinematic_robot_system(model: MechanicalModel) -> ControlAffineSystem:
    """The kinematic model, driftless: ``z = (g, r)``, inputs the free shape rates.

    Notes
    -----
    ``rdot_f = w``, ``rdot_s = -[W_g W_s]^{-1} W_f w`` (the shape-velocity constraints,
    none with three contacts) and ``gdot = T(theta) xi(r, w)`` (eq. 5).  With no drift,
    the Lie algebra rank condition is Chow's condition: it gives small-time local
    controllability of the configuration.
    """
    kin = KinematicModel(model)
    nr = len(kin.coordinates)
    z = ca.SX.sym("z", 3 + nr)
    w = ca.SX.sym("w", len(kin.free_index))
    xi, rdot_s = ca.substitute([kin.xi_expr, kin.rdot_slaved_expr], [kin.r, kin.rdot_free],
                               [z[3:], w])
    rdot = ca.SX.zeros(nr)
    for k, i in enumerate(kin.free_index):
        rdot[i] = w[k]
    for k, i in enumerate(kin.slaved_index):
        rdot[i] = rdot_s[k]
    gdot = ca.vertcat(ca.mtimes(rotation(z[2]), xi[0:2]), xi[2])
    return ControlAffineSystem.from_dynamics(z, w, ca.vertcat(gdot, rdot), model.layout.names,
                                             tuple(f"{c}dot" for c in kin.free))


def _check_velocity(robot: RobotDescription, full: MechanicalModel, velocity) -> list[float]:
    """``--velocity`` as numbers, one per independent velocity of the full model."""
    velocity = [float(v) for v in velocity]
    if len(velocity) != full.v.numel():
        raise InputError(f"--velocity: robot {robot.name!r} needs {full.v.numel()} numbers "
                         f"({', '.join(full.velocity_layout.names)}), got {len(velocity)}")
    return velocity


@dataclass(frozen=True)
class Posing:
    """A robot posed for the check at each of its shapes, every shape validated.

    :func:`posing` refuses any shape the model cannot pose before a bracket is computed, so
    that a run checks every shape it was given or none.  ``points[k]`` is shape ``k``'s
    ``x0`` (None for a robot without inputs), ``bases[k]`` its report's heading keys.
    """

    robot: RobotDescription
    full: MechanicalModel
    model: str
    system: ControlAffineSystem | None
    points: tuple
    bases: tuple

    def report(self, k: int, max_degree: int) -> dict:
        """The report at shape ``k``, as a JSON-ready dictionary (:func:`robot_report`)."""
        base, x0 = self.bases[k], self.points[k]
        if self.system is None:
            return {**base, "state_dim": 0, "verdict": "not accessible",
                    "reason": "the robot has no inputs: at rest its drift vanishes and "
                              "nothing can move it, so no configuration but the start is "
                              "reachable"}
        shape = tuple(base["configuration"].values())
        result = check(self.system, x0, max_degree)
        return {**base, **result.as_dict(), "reduced_model": has_reduced_model(self.full),
                "physical_reading": {**group_reading(self.system, x0, max_degree),
                                     "momentum": momentum_reading(self.full, shape)}}


def singular_reading(full: MechanicalModel, shape) -> dict | None:
    """Whether ``shape`` is on the constraints' singular set, by the simulator's measure.

    Returns
    -------
    dict or None
        ``{"ratio": r, "tolerance": SINGULAR_RATIO}`` when the contacts' group block's
        singular value of its generic rank is below :data:`~rollerblader_ocp.motion.routes.
        SINGULAR_RATIO` of the largest (:func:`~rollerblader_ocp.motion.routes.
        singular_ratio`), None at a regular shape or for a robot whose contacts leave the
        body free (generic rank 0).
    """
    if 3 - min(fiber_dimensions(full)) == 0:
        return None
    ratio = float(routes.singular_ratio(full, np.asarray([shape], dtype=float))[0])
    return {"ratio": ratio, "tolerance": routes.SINGULAR_RATIO} \
        if ratio < routes.SINGULAR_RATIO else None


def _system(robot: RobotDescription, full: MechanicalModel, model: str, velocity):
    """The control-affine system of ``model`` (None without inputs), the velocity checked."""
    if model not in ("full", "reduced", "kinematic"):
        raise InputError(f"model must be 'full', 'reduced' or 'kinematic', got {model!r}")
    try:
        if model == "reduced":
            ReducedModel(full)  # refuses a robot without a reduced model, with the reason
        elif model == "kinematic":
            KinematicModel(full)
    except InputError as exc:
        raise InputError(f"--model {model}: {exc}") from None
    if velocity is not None and model == "full":
        velocity = _check_velocity(robot, full, velocity)
    if not robot.inputs:
        if velocity is not None and any(float(v) != 0.0 for v in velocity):
            raise InputError(f"--velocity: robot {robot.name!r} has no inputs: at a non-zero "
                             "velocity it is not at an equilibrium, where STLC is defined")
        return None
    if velocity is not None and model != "full":
        raise InputError("--velocity: the reduced posing is checked at rest only"
                         if model == "reduced" else
                         "--velocity: the kinematic model has no velocity in its state")
    return {"full": full_robot_system, "reduced": reduced_robot_system,
            "kinematic": kinematic_robot_system}[model](full)


def _point(full: MechanicalModel, model: str, shape, velocity,
           default: bool = False) -> np.ndarray:
    """The state at rest (or at ``velocity``) at ``shape``, refused where ``model`` is
    singular: the reduced model's singular set, the constraints' for the kinematic one (the
    refusal names ``--shape``, or the default shape when the user gave none)."""
    text = ",".join(f"{v:g}" for v in shape)
    flag = (f"--model {model} at the default shape {text} (each joint coordinate nearest 0 "
            "within its bounds; give another with --shape)" if default else f"--shape {text}")
    if model == "reduced":
        try:
            ReducedModel(full).check_regular(shape)
        except InputError as exc:
            raise InputError(f"{flag}: {exc}") from None
        return np.concatenate([np.zeros(3), shape, np.zeros(len(shape) + 1)])
    if model == "kinematic":
        hit = singular_reading(full, shape)
        if hit is not None:
            raise InputError(
                f"{flag}: the shape is on the constraints' singular set (the "
                f"contacts' group block loses rank: singular values' ratio {hit['ratio']:.2g} "
                f"< {hit['tolerance']:g}), where the kinematic model is undefined; use the "
                "full model")
        return np.concatenate([np.zeros(3), shape])
    x0 = np.concatenate([np.zeros(3), shape, np.zeros(full.v.numel())])
    if velocity is not None:
        x0[3 + len(shape):] = [float(v) for v in velocity]
    return x0


def posing(robot: RobotDescription, shapes, model: str = "full", velocity=None,
           default: bool = False) -> Posing:
    """``robot`` posed as ``model`` at rest at each of ``shapes``, every shape validated.

    ``default`` marks the shapes as the command's default (not the user's choice), which the
    report says when such a shape is on the constraints' singular set.

    Raises
    ------
    InputError
        A shape of the wrong length, a model the robot does not have, a shape where the
        model is singular (the reduced model's singular set; the constraints' for the
        kinematic model), a bad velocity.
    NotAnEquilibriumError
        A velocity at which a shape is not an equilibrium.
    """
    full = MechanicalModel(robot)
    shapes = [tuple(float(v) for v in shape) for shape in shapes]
    for shape in shapes:
        if len(shape) != len(robot.coordinates):
            raise InputError(f"robot {robot.name!r} needs a shape of {len(robot.coordinates)} "
                             f"numbers ({', '.join(robot.coordinates) or 'none'}), got "
                             f"{len(shape)}")
    system = _system(robot, full, model, velocity)
    points, bases = [], []
    for shape in shapes:
        x0 = None if system is None else _point(full, model, shape, velocity, default)
        if x0 is not None:
            equilibrium_scale(system, x0)  # before any shape's brackets are computed
        points.append(x0)
        bases.append({"robot": robot.name, "model": model,
                      "configuration": dict(zip(robot.coordinates, shape, strict=True)),
                      "default_shape": default, "singular_set": singular_reading(full, shape)})
    return Posing(robot, full, model, system, tuple(points), tuple(bases))


def robot_report(robot: RobotDescription, shape, model: str = "full", max_degree: int = 5,
                 velocity=None) -> dict:
    """Controllability of a described robot at rest at ``shape``, as a JSON-ready dictionary.

    Parameters
    ----------
    robot : RobotDescription
        The robot.
    shape : sequence of float
        Its joint coordinates, in link order.
    model : {"full", "reduced", "kinematic"}
        How it is posed (the kinematic model: driftless, the configuration only).
    max_degree : int
        Largest bracket degree K.
    velocity : sequence of float, optional
        The velocity part of the full model's state (zero by default).

    Raises
    ------
    InputError
        As :func:`posing`.
    """
    return posing(robot, [shape], model, velocity).report(0, max_degree)


def has_reduced_model(full: MechanicalModel) -> bool:
    """Whether the robot's constrained fiber has dimension 1 (:class:`ReducedModel` exists)."""
    try:
        ReducedModel(full)
    except InputError:
        return False
    return True


def momentum_reading(full: MechanicalModel, shape) -> dict | None:
    """The reduced model's reading at ``shape`` (eq. 15-16): ``-A``, ``sigma_rr`` and its
    eigenvalues, ``sigma_pr``, ``sigma_pp``; None for a robot without a reduced model or at a
    shape on its singular set (where the connection is undefined)."""
    if not has_reduced_model(full):  # a fiber of another dimension: no momentum equation
        return None
    red = ReducedModel(full)
    if float(red.singularity_measure(np.asarray(shape, dtype=float))) < 1e-6:
        return None
    s_rr, s_pr, s_pp = (np.asarray(v, dtype=float) for v in red.sigma(shape))
    A = np.asarray(red.connection(shape), dtype=float)
    eig = np.linalg.eigvalsh(0.5 * (s_rr + s_rr.T))
    return {
        "connection_minus_A": (-A).tolist(),
        "sigma_rr": s_rr.tolist(),
        "sigma_rr_eigenvalues": eig.tolist(),
        "sigma_pr": s_pr.ravel().tolist(),
        "sigma_pp": float(s_pp.item()),
    }


__all__ = ["Posing", "full_robot_system", "kinematic_robot_system", "momentum_reading",
           "posing", "reduced_robot_system", "robot_report", "singular_reading"]
