"""The ROLLERBLADER posed as a control-affine system, in two ways."""

from __future__ import annotations

import casadi as ca
import numpy as np

from rollerblader_ocp.controllability.report import group_reading
from rollerblader_ocp.controllability.robot import momentum_reading
from rollerblader_ocp.controllability.stlc import check
from rollerblader_ocp.controllability.system import ControlAffineSystem
from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.layout import FULL_STATE, REDUCED_STATE, U
from rollerblader_ocp.core.se2 import rotation
from rollerblader_ocp.model.reduced import R_NAMES, ReducedModel
from rollerblader_ocp.paper.model import paper_model
from rollerblader_ocp.paper.parameters import Parameters

SHAPE_ACCEL = ("gamma1ddot", "d1ddot", "gamma2ddot", "d2ddot")


def reduced_system(params: Parameters | None = None) -> ControlAffineSystem:
    """Reduced model with the shape accelerations as inputs.

    Notes
    -----
    State ``(x, y, theta, r, rdot, p)`` (12); ``gdot = (R(theta) (xi_x, xi_y), xi_theta)`` with
    xi from eq. (15), ``d/dt r = rdot``, ``d/dt rdot = a`` (the input), ``pdot`` from eq. (16).
    This is the paper's Section V assumption (shape driven directly) made exact: any
    shape acceleration can be produced by the torques through eq. (17), since
    ``M~`` is invertible.  Singular where ``sin(gamma1) = sin(gamma2) = 0``.
    """
    red = ReducedModel(paper_model(params))
    z = ca.SX.sym("z", 12)
    a = ca.SX.sym("a", 4)
    sub = [red.r, red.rdot, red.p]
    val = [z[REDUCED_STATE.index(k)] for k in ("shape", "rdot", "p")]
    xi = ca.substitute([red.xi_expr], sub, val)[0]
    pdot = ca.substitute([red.G], sub, val)[0]
    gdot = ca.vertcat(ca.mtimes(rotation(z[2]), xi[0:2]), xi[2])
    xdot = ca.vertcat(gdot, z[REDUCED_STATE.index("rdot")], a, pdot)
    return ControlAffineSystem.from_dynamics(z, a, xdot, REDUCED_STATE.names, SHAPE_ACCEL)


def full_system(params: Parameters | None = None) -> ControlAffineSystem:
    """Full torque-driven model in minimal velocities.

    Notes
    -----
    State ``(q, v)`` (12) with ``v = (xdot, ydot, thetadot, gamma1dot, gamma2dot)`` and
    ``qdot = B(q) v``; inputs ``(tau_gamma1, f_d1, tau_gamma2, f_d2)``
    (the ``ode`` of :func:`~rollerblader_ocp.paper.model.paper_model`, affine in u).
    Regular everywhere.
    """
    full = paper_model(params)
    z = ca.SX.sym("z", 12)
    u = ca.SX.sym("u", 4)
    return ControlAffineSystem.from_dynamics(z, u, full.ode(z, u), FULL_STATE.names, U.names)


def equilibrium(shape, pose=(0.0, 0.0, 0.0)) -> np.ndarray:
    """State at rest (zero velocities, zero momentum) at ``shape``; the same layout for both."""
    shape = tuple(float(v) for v in shape)
    if len(shape) != 4:
        raise InputError(f"shape needs 4 numbers (gamma1, d1, gamma2, d2), got {len(shape)}")
    return np.concatenate([pose, shape, np.zeros(5)])


def rollerblader_report(
    shape, model: str = "full", max_degree: int = 5, velocity=None,
    params: Parameters | None = None,
) -> dict:
    """Controllability of the ROLLERBLADER at a shape, as a JSON-ready dictionary.

    Parameters
    ----------
    shape : sequence of float
        ``(gamma1, d1, gamma2, d2)``.
    model : {"full", "reduced"}
        How the robot is posed (see :mod:`.rollerblader`).
    max_degree : int
        Largest bracket degree K.
    velocity : sequence of float, optional
        The velocity part of the state (5 numbers; zero by default).  A non-zero
        value is not an equilibrium and is refused by :func:`check`.
    params : Parameters, optional
        Physical parameters.

    Raises
    ------
    InputError
        Bad shape, degree or model; the reduced model on its singular set; not an
        equilibrium.
    """
    params = params or Parameters()
    if model not in ("full", "reduced"):
        raise InputError(f"model must be 'full' or 'reduced', got {model!r}")
    x0 = equilibrium(shape)
    if velocity is not None:
        velocity = [float(v) for v in velocity]
        if len(velocity) != 5:
            raise InputError(f"velocity needs 5 numbers, got {len(velocity)}")
        x0[FULL_STATE.index("v")] = velocity
    if model == "reduced":
        ReducedModel(paper_model(params)).check_regular(x0[REDUCED_STATE.index("shape")])
        system = reduced_system(params)
    else:
        system = full_system(params)
    result = check(system, x0, max_degree)
    out = {
        "configuration": dict(zip(R_NAMES, (float(v) for v in shape), strict=True)),
        "model": model,
        **result.as_dict(),
        "physical_reading": {
            **group_reading(system, x0, max_degree),
            "momentum": momentum_reading(paper_model(params), shape),
        },
    }
    return out


__all__ = ["equilibrium", "full_system", "reduced_system", "rollerblader_report"]
