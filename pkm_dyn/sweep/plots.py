"""The sweep's figures: the workspace map and the parameter sensitivity.

- ``workspace_map.png``: one panel per actuator over the grid of start points (the grid's two
  task coordinates), colour = peak |F_a| of the motion from that point; with parameters varied,
  the largest over their values (the design load at that point). Points where no case ran
  (unreachable, singular) are grey with an x.
- ``sensitivity.png``: one panel per varied parameter: the peak |F_a| of each actuator over the
  grid points where every case ran (the largest over them and over the other parameters)
  against the parameter's value.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .study import Study


def _peak_columns(columns: Sequence[str]) -> list[str]:
    return [c for c in columns if c.startswith("peak |F_a")]


def _edges(ticks: Sequence[float]) -> np.ndarray:
    t = np.asarray(ticks, dtype=float)
    if t.size == 1:
        return np.array([t[0] - 0.5, t[0] + 0.5]) if t[0] == 0 else np.array([t[0] * 0.95, t[0] * 1.05])
    mid = 0.5 * (t[1:] + t[:-1])
    return np.concatenate([[t[0] - (mid[0] - t[0])], mid, [t[-1] + (t[-1] - mid[-1])]])


def workspace_grid(study: Study, rows: Sequence[dict[str, Any]], column: str) -> np.ndarray:
    """(count_a, count_b) array of the largest ``column`` over the ok cases at each grid point; NaN where none ran."""
    shape = (len(study.grid.ticks[0]), len(study.grid.ticks[1]))
    grid = np.full(shape, np.nan)
    for row in rows:
        value = row.get(column)
        if row["status"] != "ok" or not isinstance(value, float) or math.isnan(value):
            continue
        i, j = int(row["grid_i"]), int(row["grid_j"])
        grid[i, j] = value if np.isnan(grid[i, j]) else max(grid[i, j], value)
    return grid


def common_points(rows: Sequence[dict[str, Any]]) -> set[tuple[int, int]]:
    """Grid points where every case ran: a sensitivity over them compares like with like (a point
    reached under one parameter value but not another would otherwise tilt the curve)."""
    points: dict[tuple[int, int], bool] = {}
    for row in rows:
        key = (int(row["grid_i"]), int(row["grid_j"]))
        points[key] = points.get(key, True) and row["status"] == "ok"
    return {key for key, ok in points.items() if ok}


def plot_workspace_map(study: Study, rows: Sequence[dict[str, Any]], columns: Sequence[str], task_names: Sequence[str],
                       path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    peaks = _peak_columns(columns)
    a, b = study.grid.axes
    fig, axes = plt.subplots(1, len(peaks), figsize=(4.2 * len(peaks), 3.8), squeeze=False, constrained_layout=True)
    xe, ye = _edges(study.grid.ticks[0]), _edges(study.grid.ticks[1])
    X, Y = np.meshgrid(study.grid.ticks[0], study.grid.ticks[1], indexing="ij")
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.85")
    for ax, column in zip(axes[0], peaks):
        grid = workspace_grid(study, rows, column)
        mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(grid).T, cmap=cmap, shading="flat")
        missing = np.isnan(grid)
        if missing.any():
            ax.scatter(X[missing], Y[missing], marker="x", color="0.35", s=25)
        label, unit = column.split(" [")[0], column.split(" [")[-1].rstrip("]")
        fig.colorbar(mesh, ax=ax, label=f"{label.replace('peak ', 'peak ')} [{unit}]")
        ax.set_xlabel(f"start {task_names[a]} [m]")
        ax.set_ylabel(f"start {task_names[b]} [m]")
        ax.set_aspect("equal")
        ax.set_title(label, fontsize=9)
    motion = study.motion
    what = (f"circle r = {motion.radius_m:g} m" if motion.type == "circle" else f"move by {list(motion.displacement_m)} m")
    fixed = ", ".join(f"{task_names[k]} = {v:g} m" for k, v in enumerate(study.grid.center) if k not in (a, b))
    extra = " (largest over the varied parameters)" if study.parameters else ""
    fig.suptitle(f"{study.name}: peak actuator force of a {motion.law} {what} from each point{extra}\n"
                 f"v <= {motion.speed_m_s:g} m/s, a <= {motion.acceleration_m_s2:g} m/s^2" + (f"; {fixed}" if fixed else "")
                 + "; grey x: not run (unreachable or singular)", fontsize=9)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_sensitivity(study: Study, rows: Sequence[dict[str, Any]], columns: Sequence[str], path: Path) -> Path | None:
    """The sensitivity figure, or None when the study varies no parameter."""
    if not study.parameters:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    peaks = _peak_columns(columns)
    points = common_points(rows)
    fig, axes = plt.subplots(1, len(study.parameters), figsize=(max(6.5, 5.0 * len(study.parameters)), 4.2),
                             squeeze=False, constrained_layout=True)
    for ax, parameter in zip(axes[0], study.parameters):
        for column in peaks:
            values = []
            for v in parameter.values:
                hits = [r[column] for r in rows if r["status"] == "ok" and r[parameter.name] == v
                        and (int(r["grid_i"]), int(r["grid_j"])) in points]
                values.append(max(hits) if hits else np.nan)
            ax.plot(parameter.values, values, marker="o", label=column.replace("peak ", ""))
        ax.set_xlabel(f"{parameter.name} ({'factor of the description value' if parameter.relative else 'value'})\n"
                      f"{parameter.kind}: {parameter.path}", fontsize=8)
        ax.set_ylabel("largest peak |F_a| [N or N m]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{study.name}: peak actuator forces against each parameter\n(largest over the {len(points)} start "
                 "points where every case ran)", fontsize=9)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
