"""``plan.png``: a plan on the plane, drawn from its directory alone (so ``plot`` redraws it).

The composed plan's re-simulated body path, one colour per primitive (with its name), its
contacts' traces, the robot at each stop, the keep-out disks, the refined plan's body path
over it, and start and goal.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rollerblader_ocp.figures.figure import GREY, draw_obstacles, finite, new_figure, save
from rollerblader_ocp.figures.robot_drawing import drawing_for
from rollerblader_ocp.motion.trajectory import robot_geometry

COLOURS = ("C0", "C2", "C4", "C1", "C5", "C6", "C8", "C9")


def _arrow(ax, pose, colour: str, label: str, reach: float) -> None:
    x, y, theta = pose
    ax.annotate("", xy=(x + reach * np.cos(theta), y + reach * np.sin(theta)), xytext=(x, y),
                arrowprops={"arrowstyle": "->", "color": colour, "lw": 1.6}, zorder=5)
    ax.plot([x], [y], "o", color=colour, markersize=5, zorder=5, label=label)


def plot_plan(plan: dict, composed, refined, path: Path):
    """Draw a plan (``plan.json`` as ``plan``; the composed and refined results as
    :class:`~rollerblader_ocp.ocp.solution.MotionRecord`, the refined one may be None) into
    ``path``."""
    motion = composed.fine if composed.fine is not None else composed.trajectory
    model = motion.model
    drawing = drawing_for(model)
    fig, axes = new_figure((8.0, 6.5))
    ax = axes[0]
    draw_obstacles(ax, [(d["center"], d["radius"]) for d in plan["keep_out"]])
    starts = np.cumsum([0.0] + [p["duration_s"] for p in plan["primitives"]])
    geo = robot_geometry(model, motion.q)
    for k, p in enumerate(plan["primitives"]):
        colour = COLOURS[k % len(COLOURS)]
        inside = (motion.t >= starts[k] - 1e-9) & (motion.t <= starts[k + 1] + 1e-9)
        xy = finite(motion.q[inside, :2])
        ax.plot(xy[:, 0], xy[:, 1], "-", color=colour, linewidth=2.0, zorder=2,
                label=f"{k + 1}. {p['name']}")
        for key in drawing.traces:
            trace = finite(geo[key][inside])
            ax.plot(trace[:, 0], trace[:, 1], "-", color=colour, linewidth=0.6, alpha=0.5,
                    zorder=1.5)
        stop = int(np.flatnonzero(inside)[0])
        now = {key: value[stop] for key, value in geo.items()}
        if drawing.drawable(now):
            drawing.draw(ax, now, alpha=0.6, color=GREY, linewidth=0.9, zorder=1.0)
    last = {key: value[-1] for key, value in geo.items()}
    if drawing.drawable(last):
        drawing.draw(ax, last, alpha=0.6, color=GREY, linewidth=0.9, zorder=1.0)
    if refined is not None:
        over = refined.fine if refined.fine is not None else refined.trajectory
        style = "k--" if refined.ok else "r:"
        ax.plot(over.q[:, 0], over.q[:, 1], style, linewidth=1.4, zorder=4,
                label="refined" + ("" if refined.ok else " (NOT VERIFIED)"))
    reach = 0.08 * max(np.ptp(motion.q[:, 0]), np.ptp(motion.q[:, 1]), 0.5)
    q = plan["query"]
    _arrow(ax, q["start"], "k", "start", reach)
    _arrow(ax, q["goal"], "C3", "goal", reach)
    ax.add_patch(_tolerance(q))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, linewidth=0.3)
    ax.legend(fontsize="x-small", loc="best")
    c = plan["composed"]
    text = (f"plan {plan['name']} ({plan['robot']}, library {plan['library']}): "
            f"{len(plan['primitives'])} primitives, {c['duration_s']:.3g} s; composed effort "
            f"{c['effort']:.4g}")
    if plan.get("refined"):
        r = plan["refined"]
        text += f", refined {r['effort']:.4g}" + ("" if r["verified"] else " (NOT VERIFIED)")
    ax.set_title(text, fontsize="small")
    return save(fig, path)


def _tolerance(query: dict):
    from matplotlib.patches import Circle

    gx, gy, _ = query["goal"]
    return Circle((gx, gy), query["tolerance"][0], fill=False, edgecolor="C3",
                  linestyle=":", linewidth=0.8, zorder=4)


__all__ = ["plot_plan"]
