"""Figures of any described robot, drawn from its description and its model's kinematics.

:class:`DescribedDrawing` is the drawing strategy of :func:`rollerblader_ocp.figures.figure.
film_strip` and the animations for a :class:`~rollerblader_ocp.model.mechanics.
MechanicalModel`: the body as the description's ``box`` with a heading triangle, every
link as the segments of :attr:`MechanicalModel.segments`, a skate as a thick bar along its
rolling direction and a wheel pair as two short bars on its axle.  The shape and input
figures group the channels by joint kind (angles [rad], lengths [m]; torques [N m],
forces [N]).
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib as mpl
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon

from rollerblader_ocp.figures.figure import (
    Geometry,
    finite,
    finite_points,
    finite_range,
    new_figure,
)
from rollerblader_ocp.figures.geometry import tex
from rollerblader_ocp.model.mechanics import MechanicalModel, point_key, roll_key

CONTACT_FRACTION = 0.3
"""Drawn length of a skate or a wheel, as a fraction of the larger side of the body box."""
AXIS_FRACTION = 0.8
"""Drawn length of the body x axis in film strips, as a fraction of the larger side."""
UNITS = {"revolute": ("rad", "N m"), "prismatic": ("m", "N")}


class DescribedDrawing:
    """How figures draw a described robot (the drawing strategy of every robot).

    Parameters
    ----------
    model : MechanicalModel
        The robot's model: its description (box, contacts) and drawing geometry.
    """

    def __init__(self, model: MechanicalModel) -> None:
        robot = model.robot
        self.robot = robot
        self.length, self.width = robot.box
        scale = max(self.length, self.width, 1e-3)
        self.contact_length = CONTACT_FRACTION * scale
        self.axis_length = AXIS_FRACTION * scale
        self.reach = 0.75 * scale
        self.segments = model.segments
        self.contacts = tuple((c.name, c.kind) for c in robot.contacts)
        self.traces = tuple(point_key(name) for name, _ in self.contacts)
        self.keys = tuple(model.drawing_geometry.name_out())
        kinds = sorted({kind for _, kind in self.contacts})
        bars = " and ".join({"skate": "skates", "wheel": "wheel pairs"}[k] for k in kinds)
        self.labels = ("robot: body and links", f"thick bars = {bars}",
                       "contact traces so far")

    def drawable(self, geometry: Geometry) -> bool:
        """Whether every point of one configuration is finite."""
        return all(bool(np.isfinite(np.asarray(geometry[k], dtype=float)).all())
                   for k in self.keys)

    def _body(self, geo: Geometry, points) -> np.ndarray:
        pts = np.asarray(points, dtype=float)
        return geo["centre"] + pts[:, :1] * geo["heading"] + pts[:, 1:] * geo["lateral"]

    def _contact_bars(self, geo: Geometry) -> list[np.ndarray]:
        """Segments (2 x 2 arrays) of every contact: one per skate, two per wheel pair."""
        bars, half = [], 0.5 * self.contact_length
        for name, kind in self.contacts:
            point = np.asarray(geo[point_key(name)], float)
            roll = np.asarray(geo[roll_key(name)], float)
            normal = np.array([-roll[1], roll[0]])
            offsets = (0.0,) if kind == "skate" else (-0.5 * self.width, 0.5 * self.width)
            scale = 1.0 if kind == "skate" else 0.6
            for off in offsets:
                mid = point + off * normal
                bars.append(np.array([mid - scale * half * roll, mid + scale * half * roll]))
        return bars

    def _axles(self, geo: Geometry) -> list[np.ndarray]:
        """The axle of every wheel pair: a segment joining its two wheels."""
        out = []
        for name, kind in self.contacts:
            if kind == "wheel":
                point = np.asarray(geo[point_key(name)], float)
                roll = np.asarray(geo[roll_key(name)], float)
                normal = 0.5 * self.width * np.array([-roll[1], roll[0]])
                out.append(np.array([point - normal, point + normal]))
        return out

    def draw(self, ax: Axes, geometry: Geometry, alpha: float = 1.0, color="C0", *,
             linewidth: float = 1.5, zorder: float = 2.0) -> tuple[Artist, ...]:
        """Draw one configuration: body box, heading, centre, links, contacts."""
        geo = {k: np.asarray(v, dtype=float).ravel() for k, v in geometry.items()}
        a, w = 0.5 * self.length, 0.5 * self.width
        out: list[Artist] = [ax.add_patch(Polygon(
            self._body(geo, [(a, w), (-a, w), (-a, -w), (a, -w)]), closed=True,
            facecolor=mpl.colors.to_rgba(color, 0.08 * alpha),
            edgecolor=mpl.colors.to_rgba(color, alpha), linewidth=linewidth, zorder=zorder,
            gid="body"))]
        tip = 0.35 * min(self.length, self.width) + 1e-3
        out.append(ax.add_patch(Polygon(
            self._body(geo, [(a, 0.5 * tip), (a, -0.5 * tip), (a + tip, 0.0)]), closed=True,
            facecolor=color, edgecolor=color, linewidth=0.5 * linewidth, alpha=alpha,
            zorder=zorder + 0.1, gid="heading")))
        out.append(ax.add_line(Line2D([geo["centre"][0]], [geo["centre"][1]], marker="o",
                                      markersize=2.0 + linewidth, color=color, alpha=alpha,
                                      linestyle="none", zorder=zorder + 0.1, gid="centre")))
        for p, q in self.segments:
            xy = np.vstack([geo[p], geo[q]])
            if np.hypot(*(xy[1] - xy[0])) > 1e-12:
                out.append(ax.add_line(Line2D(xy[:, 0], xy[:, 1], color=color, alpha=alpha,
                                              linewidth=linewidth, solid_capstyle="round",
                                              zorder=zorder + 0.2, gid="link")))
        for axle in self._axles(geo):
            out.append(ax.add_line(Line2D(axle[:, 0], axle[:, 1], color=color, alpha=alpha,
                                          linewidth=0.8 * linewidth, zorder=zorder + 0.25,
                                          gid="axle")))
        for bar in self._contact_bars(geo):
            out.append(ax.add_line(Line2D(bar[:, 0], bar[:, 1], color=color, alpha=alpha,
                                          linewidth=2.5 * linewidth, solid_capstyle="butt",
                                          zorder=zorder + 0.3, gid="contact")))
        return tuple(out)

    def extent(self, geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
        """Corners of every drawn part over the finite rows of ``geometry``."""
        rows = [np.asarray(geometry[k], dtype=float).reshape(-1, 2) for k in self.keys
                if not k.endswith(roll_key("")) and k not in ("heading", "lateral")]
        centre = np.asarray(geometry["centre"], dtype=float).reshape(-1, 2)
        heading = np.asarray(geometry["heading"], dtype=float).reshape(-1, 2)
        body = np.hypot(self.length, self.width) / 2 + 0.5 * self.contact_length
        pts = finite_points(np.vstack([*rows, centre - body, centre + body,
                                       centre + self.axis_length * heading,
                                       *(r + s * self.reach for r in rows[1:] for s in
                                         (-0.3, 0.3))]))
        if len(pts) == 0:
            return np.full(2, -self.reach), np.full(2, self.reach)
        return pts.min(axis=0), pts.max(axis=0)


def drawing_for(model: MechanicalModel) -> DescribedDrawing:
    """The drawing strategy of ``model``, from its description (every robot's)."""
    return DescribedDrawing(model)


def _groups(model: MechanicalModel, which: str) -> list[tuple[str, list[int], list[str]]]:
    """``(kind, columns, names)`` of the shape (``"shape"``) or the inputs (``"inputs"``)."""
    robot, out = model.robot, []
    for kind in ("revolute", "prismatic"):
        if which == "shape":
            cols = [k for k, lk in enumerate(robot.links) if lk.joint.kind == kind]
            names = [robot.links[k].joint.coordinate for k in cols]
        else:
            actuated = [lk for lk in robot.links if lk.joint.input]
            cols = [k for k, lk in enumerate(actuated) if lk.joint.kind == kind]
            names = [actuated[k].joint.input for k in cols]
        if cols:
            out.append((kind, cols, names))
    return out


def described_shape_figure(model: MechanicalModel, t: np.ndarray, r: np.ndarray,
                           nodes: tuple[np.ndarray, np.ndarray] | None = None
                           ) -> tuple[Figure, Sequence[Axes]]:
    """Joint coordinates against time: one row per joint kind (angles, then lengths).

    Lines carry the coordinate names as gids; with ``nodes = (t_nodes, r_nodes)`` the
    nodes are marked too (gids ``"<name>_nodes"``).  A robot without joints gets one
    empty row.
    """
    groups = _groups(model, "shape")
    fig, axes = new_figure((6.4, 2.0 + 2.4 * max(1, len(groups))), nrows=max(1, len(groups)))
    r = finite(r)
    for ax, (kind, cols, names) in zip(axes, groups, strict=False):
        for j, (col, name) in enumerate(zip(cols, names, strict=True)):
            style = ("-", "--", ":", "-.")[j % 4]
            ax.plot(t, r[:, col], style, color=f"C{j}", gid=name, label=f"${tex(name)}$")
            if nodes is not None:
                ax.plot(nodes[0], finite(nodes[1])[:, col], linestyle="none", marker="o",
                        markersize=2.5, color=f"C{j}", gid=f"{name}_nodes")
        ax.set_ylabel(f"{kind} joints [{UNITS[kind][0]}]")
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.legend(fontsize="small", loc="best")
    return fig, axes


def described_inputs_figure(model: MechanicalModel, t: np.ndarray, u: np.ndarray
                            ) -> tuple[Figure, Sequence[Axes]]:
    """Piecewise-constant inputs as step plots, one row per joint kind (torques, forces)."""
    groups = _groups(model, "inputs")
    fig, axes = new_figure((6.4, 2.0 + 2.4 * max(1, len(groups))), nrows=max(1, len(groups)))
    u = finite(u)
    for ax, (kind, cols, names) in zip(axes, groups, strict=False):
        for j, (col, name) in enumerate(zip(cols, names, strict=True)):
            ax.stairs(u[:, col], t, color=f"C{j}", linestyle=("-", "--", ":", "-.")[j % 4],
                      linewidth=1.3, baseline=None, gid=name, label=name)
        lo, hi = finite_range(u[:, cols], fallback=(0.0, 0.0))
        if lo < 0.0 < hi:
            ax.axhline(0.0, color="0.3", linewidth=0.6)
        ax.set_ylabel(f"{'torques' if kind == 'revolute' else 'forces'} "
                      f"[{UNITS[kind][1]}]")
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.legend(fontsize="small", loc="best")
    return fig, axes


__all__ = ["DescribedDrawing", "described_inputs_figure", "described_shape_figure",
           "drawing_for"]
