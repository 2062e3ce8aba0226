"""Independent checks of robots/two_trailer.toml (numpy only; run from anywhere).

The kinematic model is derived by hand: the tractor's axle at the body origin rolling along x,
trailer 1 on a hitch h1 behind it (its x axis backwards at b1 = 0, axle L1 along it), trailer
2 on a hitch c1 along trailer 1 (axle L2 along it).  Each axle forbids the velocity of its
midpoint along its normal n_i, so W_g xi + W_r rdot = 0, xi = -W_g^{-1} W_r rdot.

1. results/two_trailer_loop: the gait integrated by RK4 against the tool's final pose.
2. results/two_trailer_forward: the optimum's shape path (cubic Hermite from b, bdot on the
   fine grid) driven through this model, against the tool's re-simulated poses.
3. The singular set: det W_g = 0 in closed form (a curve, tangent to b1 = b2 at 0).
"""
import csv
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
H1, L1, C1, L2 = 0.1, 0.3, 0.4, 0.3


def contacts(b1, b2):
    """Each axle's midpoint p, normal n and d p / d(b1, b2), in the body frame."""
    e1 = np.array([-np.cos(b1), -np.sin(b1)])
    e2 = np.array([-np.cos(b1 + b2), -np.sin(b1 + b2)])
    n1 = np.array([np.sin(b1), -np.cos(b1)])
    n2 = np.array([np.sin(b1 + b2), -np.cos(b1 + b2)])
    hitch1 = np.array([-H1, 0.0])
    hitch2 = hitch1 + C1 * e1
    jac1 = np.column_stack([L1 * n1, np.zeros(2)])
    jac2 = np.column_stack([C1 * n1 + L2 * n2, L2 * n2])
    return [
        (np.zeros(2), np.array([0.0, 1.0]), np.zeros((2, 2))),
        (hitch1 + L1 * e1, n1, jac1),
        (hitch2 + L2 * e2, n2, jac2),
    ]


def blocks(b1, b2):
    wg = np.zeros((3, 3))
    wr = np.zeros((3, 2))
    for i, (p, n, jac) in enumerate(contacts(b1, b2)):
        wg[i] = [n[0], n[1], p[0] * n[1] - p[1] * n[0]]
        wr[i] = n @ jac
    return wg, wr


def body_velocity(b, bdot):
    wg, wr = blocks(*b)
    return -np.linalg.solve(wg, wr @ bdot)


def singular(b1, b2):
    """det W_g up to sign: zero where the three axle lines meet in one point."""
    return (np.sin(b1) * (H1 * np.cos(b1 + b2) + C1 * np.cos(b2) + L2)
            - np.sin(b1 + b2) * (H1 * np.cos(b1) + L1))


def pose_rate(theta, xi):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[2]])


def rk4(rate, g, t, h):
    k1 = rate(t, g)
    k2 = rate(t + h / 2, g + h / 2 * k1)
    k3 = rate(t + h / 2, g + h / 2 * k2)
    k4 = rate(t + h, g + h * k3)
    return g + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def loop_gait(t):
    w = np.pi
    b = np.array([0.4 + 0.35 * np.sin(w * t), -0.4 + 0.35 * np.cos(w * t)])
    bdot = np.array([0.35 * w * np.cos(w * t), -0.35 * w * np.sin(w * t)])
    return b, bdot


def check_loop(steps=16000, duration=4.0):
    def rate(t, g):
        return pose_rate(g[2], body_velocity(*loop_gait(t)))

    g = np.zeros(3)
    h = duration / steps
    for k in range(steps):
        g = rk4(rate, g, k * h, h)
    tool = json.loads((ROOT / "results/two_trailer_loop/simulation.json").read_text())
    tool_pose = np.array([tool["x"], tool["y"], tool["theta"]])
    print("loop: numpy", g, "tool", tool_pose, "max |diff|", np.abs(g - tool_pose).max())


def hermite(b0, d0, b1, d1, h, tau):
    p = (2 * tau**3 - 3 * tau**2 + 1) * b0 + (tau**3 - 2 * tau**2 + tau) * h * d0 \
        + (-2 * tau**3 + 3 * tau**2) * b1 + (tau**3 - tau**2) * h * d1
    v = ((6 * tau**2 - 6 * tau) * b0 + (-6 * tau**2 + 6 * tau) * b1) / h \
        + (3 * tau**2 - 4 * tau + 1) * d0 + (3 * tau**2 - 2 * tau) * d1
    return p, v


def check_forward(sub=8):
    with open(ROOT / "results/two_trailer_forward/trajectory_fine.csv") as f:
        rows = list(csv.DictReader(f))
    col = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    t = col["t"]
    b = np.column_stack([col["b1"], col["b2"]])
    bd = np.column_stack([col["b1dot"], col["b2dot"]])
    poses = np.column_stack([col["x"], col["y"], col["theta"]])
    g = poses[0].copy()
    worst = 0.0
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]

        def rate(tau, gg, k=k, h=h):
            shape, rate_ = hermite(b[k], bd[k], b[k + 1], bd[k + 1], h, tau)
            return pose_rate(gg[2], body_velocity(shape, rate_)) * h

        for j in range(sub):
            g = rk4(rate, g, j / sub, 1 / sub)
        worst = max(worst, np.abs(g - poses[k + 1]).max())
    print("forward: numpy final", g, "tool", poses[-1], "max |diff| along the path", worst)
    crossings = np.where(np.diff(np.sign(singular(b[:, 0], b[:, 1]))) != 0)[0]
    print("forward: the optimum crosses the singular curve at t =", t[crossings])


def check_singular_curve():
    for b1, b2 in [(0.3, 0.1), (0.5, -0.4), (1.0, 0.7)]:
        assert abs(abs(np.linalg.det(blocks(b1, b2)[0])) - abs(singular(b1, b2))) < 1e-14
    grid = np.linspace(-1.2, 1.2, 24001)
    for b1 in (-0.8, -0.4, 0.1, 0.3, 0.4, 0.8):
        f = singular(b1, grid)
        roots = grid[np.where(np.diff(np.sign(f)) != 0)[0]]
        print(f"singular curve: b1 = {b1:+.1f} -> b2 = {roots}")


if __name__ == "__main__":
    np.set_printoptions(precision=12)
    check_singular_curve()
    check_loop()
    check_forward()
