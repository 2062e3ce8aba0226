"""Independent checks of robots/sleigh_mass.toml (numpy only; run from anywhere).

Hand derivation: body frame at the sleigh's centre of mass, skate at (-a, 0) rolling along x
(so xi_y = a xi_theta), point mass mr at (c, s).  SE(2) Euler-Poincare in the body frame for
the momenta P_x, P_y, H (sleigh and mass together), the skate's lateral force lam at (-a, 0),
and Lagrange's equation for s with the rail force f.  Unknowns u', w', s'', lam.

1. results/sleigh_mass_shake: s = 0.1 cos(2 pi t) prescribed, RK4, against the tool's pose.
2. The bad bracket [f1,[f0,f1]] at rest, s = 0.05 (finite differences of this model), against
   the norm and push of `controllability --robot sleigh_mass --shape 0.05 --json`.
3. The second-order drift dP_x/dt = g(s) sdot^2 (closed form) against small fast wiggles.
"""
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
M, INERTIA, A, MR = 10.0, 0.5, 0.3, 2.0


def accelerations(u, w, s, sd, c, f=None, sdd=None):
    """(u', w', s'') with the force f given, or (u', w') with s'' prescribed."""
    px = (M + MR) * u - MR * s * w
    py = M * A * w + MR * ((A + c) * w + sd)
    mat = np.zeros((4, 4))
    rhs = np.zeros(4)
    mat[0] = [M + MR, -MR * s, 0, 0]
    rhs[0] = w * py + MR * sd * w
    mat[1] = [0, M * A + MR * (A + c), MR, -1]
    rhs[1] = -w * px
    mat[2] = [-MR * s, INERTIA + MR * (c * (A + c) + s * s), MR * c, A]
    rhs[2] = -(u * py - A * w * px) + MR * sd * u - 2 * MR * s * sd * w
    mat[3] = [0, MR * (A + c), MR, 0]
    if f is not None:
        rhs[3] = f - MR * w * (u - w * s)
        return np.linalg.solve(mat, rhs)[:3]
    mat[3] = [0, 0, 1, 0]
    rhs[3] = sdd
    return np.linalg.solve(mat, rhs)[:2]


def rk4(rate, z, t, h):
    k1 = rate(t, z)
    k2 = rate(t + h / 2, z + h / 2 * k1)
    k3 = rate(t + h / 2, z + h / 2 * k2)
    k4 = rate(t + h, z + h * k3)
    return z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def driven(shape, c=0.0):
    """Rate of (x, y, theta, u, w) with s(t) = shape(t) = (s, sdot, sddot)."""
    def rate(t, z):
        s, sd, sdd = shape(t)
        ud, wd = accelerations(z[3], z[4], s, sd, c, sdd=sdd)
        ct, st = np.cos(z[2]), np.sin(z[2])
        vy = A * z[4]
        return np.array([ct * z[3] - st * vy, st * z[3] + ct * vy, z[4], ud, wd])
    return rate


def check_shake(steps=20000, duration=5.0):
    w0 = 2 * np.pi
    rate = driven(lambda t: (0.1 * np.cos(w0 * t), -0.1 * w0 * np.sin(w0 * t),
                             -0.1 * w0**2 * np.cos(w0 * t)))
    z = np.zeros(5)
    h = duration / steps
    for k in range(steps):
        z = rk4(rate, z, k * h, h)
    tool = json.loads((ROOT / "results/sleigh_mass_shake/simulation.json").read_text())
    pose = np.array([tool["x"], tool["y"], tool["theta"]])
    print("shake: numpy", z[:3], "tool", pose, "max |diff|", np.abs(z[:3] - pose).max())


def field(z, f, c=0.0):
    _, _, th, s, u, w, sd = z
    ud, wd, sdd = accelerations(u, w, s, sd, c, f=f)
    ct, st = np.cos(th), np.sin(th)
    return np.array([ct * u - st * A * w, st * u + ct * A * w, w, sd, ud, wd, sdd])


def jacobian(g, z, h=1e-5):
    return np.column_stack([(g(z + h * e) - g(z - h * e)) / (2 * h) for e in np.eye(len(z))])


def bracket(g, k):
    """[g, k] = (dk/dz) g - (dg/dz) k, the report's convention."""
    return lambda z: jacobian(k, z) @ g(z) - jacobian(g, z) @ k(z)


def check_bracket(s0=0.05):
    def f0(z):
        return field(z, 0.0)

    def f1(z):
        return field(z, 1.0) - field(z, 0.0)

    value = bracket(f1, bracket(f0, f1))(np.array([0, 0, 0, s0, 0, 0, 0.0]))
    print(f"bracket at s = {s0}: [f1,[f0,f1]] velocity part", value[4:],
          "norm", np.linalg.norm(value), "(tool: 0.013596541308359, push -0.0127851 along xi_x)")


def drift_coefficient(s, c):
    """g(s): omega = k sdot to first order, with u = MR s w / (M + MR) lowering the inertia."""
    inertia_skate = INERTIA + M * A * A + MR * ((A + c) ** 2 + s * s)
    k = -MR * (A + c) / (inertia_skate - MR**2 * s * s / (M + MR))
    return k * ((M * A + MR * (A + c)) * k + MR)


def check_drift(eps=1e-3, om=10 * np.pi, steps=20000):
    for c in (0.0, 0.175):
        for s0 in (0.0, 0.1, 0.15):
            rate = driven(lambda t, s0=s0: (s0 + eps * np.sin(om * t) ** 2,
                                            eps * om * np.sin(2 * om * t),
                                            2 * eps * om**2 * np.cos(2 * om * t)), c)
            z = np.zeros(5)
            for k in range(steps):
                z = rk4(rate, z, k / steps, 1 / steps)
            simulated = (M + MR) * z[3] / ((eps * om) ** 2 / 2)
            print(f"drift c = {c}, s = {s0}: simulated {simulated:+.5f}, "
                  f"closed form {drift_coefficient(s0, c):+.5f}")


if __name__ == "__main__":
    np.set_printoptions(precision=12)
    check_shake()
    check_bracket()
    check_drift()
