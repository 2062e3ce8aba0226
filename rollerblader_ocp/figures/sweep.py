"""Figures of a sweep: cost along one axis, a cost map over two, and a Pareto front."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.colors import LogNorm

from rollerblader_ocp.figures.figure import new_figure, save

LABELS = {"end.dx": "stride dx [m]", "ocp.horizon": "period T [s]",
          "parameters.c_roll": "rolling resistance c_roll [N s/m]", "cost": "effort",
          "speed": "mean speed dx / T [m/s]", "T": "T [s]", "dx": "dx [m]",
          "baseline": "paper gait (baseline) effort"}


def _label(key: str) -> str:
    return LABELS.get(key, key)


def _float(text) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        return math.nan
    return value if math.isfinite(value) else math.nan


def _column(rows, key) -> np.ndarray:
    return np.array([_float(r.get(key)) for r in rows])


def _ok(rows) -> np.ndarray:
    return np.array([r.get("status") == "ok" for r in rows])


def cost_curve(path: Path, axis: dict, rows: Sequence[dict], mark: dict, name: str) -> Path:
    """Effort against the one swept key; failed points marked; the paper gait marked."""
    key = axis["key"]
    x, cost, base, ok = _column(rows, key), _column(rows, "cost"), _column(rows, "baseline"), \
        _ok(rows)
    fig, (ax,) = new_figure((7, 4.5))
    order = np.argsort(x)
    ax.plot(x[order][ok[order]], cost[order][ok[order]], "o-", color="tab:blue",
            label="optimum (solved and verified)")
    if np.isfinite(base).any():
        ax.plot(x[order], base[order], "s--", color="k", markersize=4,
                label="paper gait, same problem (pinned baseline)")
    finite = cost[ok & np.isfinite(cost)]
    floor = finite.min() if finite.size else 1.0
    if (~ok).any():
        ax.plot(x[~ok], np.full((~ok).sum(), floor), "x", color="tab:red", markersize=10,
                mew=2, label="failed (see sweep.csv)")
    if key in mark:
        ax.axvline(float(mark[key]), color="tab:green", linestyle=":",
                   label=mark.get("label", "paper gait"))
    ax.set_yscale("log")
    if axis.get("scale") == "log":
        ax.set_xscale("log")
    ax.set(xlabel=_label(key), ylabel=_label("cost"), title=f"sweep {name}: {_label(key)}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, path)
    return path


def cost_map(path: Path, axes: Sequence[dict], rows: Sequence[dict], mark: dict,
             name: str) -> Path:
    """Effort over a grid of two keys: a log heat map with iso-lines, failed points marked."""
    ka, kb = axes[0]["key"], axes[1]["key"]
    a_vals, b_vals = np.array(axes[0]["values"], float), np.array(axes[1]["values"], float)
    grid = np.full((b_vals.size, a_vals.size), np.nan)
    a, b, cost, ok = _column(rows, ka), _column(rows, kb), _column(rows, "cost"), _ok(rows)
    for ai, bi, c, good in zip(a, b, cost, ok, strict=True):
        i, j = int(np.argmin(abs(a_vals - ai))), int(np.argmin(abs(b_vals - bi)))
        grid[j, i] = c if good else np.nan
    fig, (ax,) = new_figure((7, 5.5))
    ax.set_facecolor("0.85")
    finite = grid[np.isfinite(grid)]
    if finite.size:
        norm = LogNorm(finite.min(), finite.max()) if finite.min() > 0 else None
        mesh = ax.pcolormesh(a_vals, b_vals, grid, shading="nearest", cmap="viridis", norm=norm)
        fig.colorbar(mesh, ax=ax, label=_label("cost") + " (log scale)")
        if finite.size >= 4 and np.isfinite(grid).all():
            levels = np.geomspace(finite.min(), finite.max(), 8)[1:-1]
            cs = ax.contour(a_vals, b_vals, grid, levels=levels, colors="w", linewidths=0.8)
            ax.clabel(cs, fmt=lambda v: f"{v:.3g}", fontsize=7)
    _plane(ax, axes, a, b, ok, mark, f"sweep {name}: minimum effort")
    save(fig, path)
    return path


def _plane(ax, axes: Sequence[dict], a, b, ok, mark: dict, title: str) -> None:
    """What every two-key figure shares: failed points, the mark, labels, scales, legend."""
    ka, kb = axes[0]["key"], axes[1]["key"]
    if (~ok).any():
        ax.plot(a[~ok], b[~ok], "x", color="tab:red", markersize=11, mew=2.5,
                label="failed (see sweep.csv)")
    if ka in mark and kb in mark:
        ax.plot(float(mark[ka]), float(mark[kb]), "*", color="tab:orange", markersize=16,
                markeredgecolor="k", label=mark.get("label", "paper gait"))
    ax.set(xlabel=_label(ka), ylabel=_label(kb), title=title)
    if axes[0].get("scale") == "log":
        ax.set_xscale("log")
    if axes[1].get("scale") == "log":
        ax.set_yscale("log")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="upper left")


def cost_samples(path: Path, axes: Sequence[dict], rows: Sequence[dict], mark: dict,
                 name: str) -> Path:
    """Effort at scattered (Latin hypercube) points over the first two keys."""
    ka, kb = axes[0]["key"], axes[1]["key"]
    a, b, cost, ok = _column(rows, ka), _column(rows, kb), _column(rows, "cost"), _ok(rows)
    good = ok & np.isfinite(cost) & (cost > 0)
    fig, (ax,) = new_figure((7, 5.5))
    if good.any():
        sc = ax.scatter(a[good], b[good], c=cost[good], cmap="viridis", s=60,
                        norm=LogNorm(cost[good].min(), max(cost[good].max(),
                                                          cost[good].min() * 1.0001)))
        fig.colorbar(sc, ax=ax, label=_label("cost") + " (log scale)")
    _plane(ax, axes, a, b, ok, mark, f"sweep {name}: minimum effort ({len(rows)} samples)")
    save(fig, path)
    return path


def pareto_front(values: np.ndarray, signs: Sequence[float]) -> np.ndarray:
    """Indices of the non-dominated rows of ``values`` (n x 2), each column minimised after
    multiplying by its sign (-1 to maximise)."""
    v = values * np.asarray(signs, float)
    keep = []
    for i in range(len(v)):
        dominated = np.any(np.all(v <= v[i], axis=1) & np.any(v < v[i], axis=1))
        if not dominated:
            keep.append(i)
    return np.array(keep, dtype=int)


def pareto_plot(path: Path, objectives: Sequence[str], rows: Sequence[dict], mark: dict,
                name: str) -> Path:
    """The two objectives of every verified point, with their Pareto front."""
    keys = [o.lstrip("-") for o in objectives]
    signs = [-1.0 if o.startswith("-") else 1.0 for o in objectives]
    ok = _ok(rows)
    vals = np.column_stack([_column(rows, k) for k in keys])
    good = ok & np.isfinite(vals).all(axis=1)
    pts = vals[good]
    fig, (ax,) = new_figure((7, 4.5))
    ax.plot(pts[:, 0], pts[:, 1], "o", color="0.6", label="verified points")
    if len(pts):
        front = pts[pareto_front(pts, signs)]
        front = front[np.argsort(front[:, 0])]
        ax.plot(front[:, 0], front[:, 1], "o-", color="tab:red", label="Pareto front")
    if all(k in mark for k in keys):
        ax.plot(float(mark[keys[0]]), float(mark[keys[1]]), "*", color="tab:orange",
                markersize=15, markeredgecolor="k", label=mark.get("label", "paper gait"))
    ax.set_yscale("log")
    ax.set(xlabel=_label(keys[0]), ylabel=_label(keys[1]),
           title=f"sweep {name}: " + " vs ".join(("max " if s < 0 else "min ") + _label(k)
                                                for k, s in zip(keys, signs, strict=True)))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, path)
    return path


def write_sweep_figures(directory: Path, summary: dict, rows: Sequence[dict]) -> list[Path]:
    """Every figure that fits the sweep: 1 axis, a 2-axis grid, a Pareto pair."""
    directory = Path(directory)
    axes, mark, name = summary["axes"], summary.get("mark") or {}, summary["name"]
    out = []
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool)
                  for a in axes for v in a["values"])
    if numeric and len(axes) == 1:
        out.append(cost_curve(directory / "cost.png", axes[0], rows, mark, name))
    if numeric and len(axes) == 2 and not summary.get("samples"):
        out.append(cost_map(directory / "cost_map.png", axes, rows, mark, name))
    if numeric and len(axes) >= 2 and summary.get("samples"):
        out.append(cost_samples(directory / "cost_samples.png", axes, rows, mark, name))
    if summary.get("pareto"):
        out.append(pareto_plot(directory / "pareto.png", summary["pareto"], rows, mark, name))
    return out
