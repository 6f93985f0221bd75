"""Figures that compare planners: our certified smooth paths beside a sampling planner's.

Used by notebook 06 and fed by ``benchmarks/results_ompl.json``; each function draws what it
is given (paths as ``[t, x, y]`` rows) and returns its Axes.
"""

from __future__ import annotations

import numpy as np

from ..geometry import ellipse_points
from .figures import box_corners, frame_domain

__all__ = ["plot_length_distributions", "plot_planner_paths"]


def plot_planner_paths(scenario, paths, *, times=(2.0, 4.0, 6.0), ax=None, colors=None):
    """Several planners' paths in the plane, with the obstacles' boxes at ``times`` [s].

    Parameters
    ----------
    scenario : Scenario
    paths : dict
        ``label -> rows`` with rows ``[t, x, y]`` (time [s], position [length]), e.g. one
        path of each planner for the same seed.
    times : sequence of float
        When to draw the boxes (grey, darker later) and each robot's position (a dot).
    colors : sequence, optional
        One matplotlib colour per path.
    """
    import matplotlib.pyplot as plt

    if not paths:
        raise ValueError("paths must hold at least one path")
    if ax is None:
        _, ax = plt.subplots(figsize=(6.8, 6.4))
    colors = list(colors) if colors is not None else [f"C{i}" for i in range(len(paths))]
    if len(colors) < len(paths):
        raise ValueError(f"colors must hold one colour per path ({len(paths)})")
    times = np.asarray(times, dtype=float)
    shades = np.linspace(0.75, 0.35, times.size)
    for tk, shade in zip(times, shades, strict=True):
        for o in scenario.obstacles:
            xc, yc, th, a_rb, b_rb = (float(np.ravel(v)[0]) for v in o.box(np.array([tk])))
            box = box_corners(a_rb, b_rb, th, xc, yc)
            ax.plot(box[:, 0], box[:, 1], color=str(shade), lw=0.9)
            e = ellipse_points(o.a, o.b, th, xc, yc)
            ax.fill(e[:, 0], e[:, 1], color=str(shade), alpha=0.25, lw=0)
    for (label, rows), col in zip(paths.items(), colors, strict=False):
        rows = np.asarray(rows, dtype=float)
        if rows.ndim != 2 or rows.shape[1] != 3:
            raise ValueError(f"paths[{label!r}] must be rows [t, x, y] (got shape {rows.shape})")
        ax.plot(rows[:, 1], rows[:, 2], color=col, lw=2.0, label=label)
        at = np.column_stack([np.interp(times, rows[:, 0], rows[:, 1]),
                              np.interp(times, rows[:, 0], rows[:, 2])])
        ax.plot(at[:, 0], at[:, 1], "o", color=col, mec="k", ms=5)
    ax.plot(*scenario.start, "ks", ms=7)
    ax.plot(*scenario.goal, "k*", ms=11)
    frame_domain(ax, scenario)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    when = ", ".join(f"{v:g}" for v in times)
    ax.set_title(f"Paths, with the robots and the obstacles at t = {when} s", fontsize=10)
    # A key for the marks that are not a planner's line: the dots and the grey boxes.
    handles, _ = ax.get_legend_handles_labels()
    handles += [Line2D([], [], ls="", marker="o", color="0.6", mec="k", ms=5,
                       label=f"robot at t = {when} s (dots, its path's colour)"),
                Patch(facecolor="none", edgecolor=str(shades[0]),
                      label=f"§3.1 box at t = {when} s (grey, darker later)"),
                Patch(facecolor=str(shades[0]), alpha=0.25, label="nominal ellipse inside it")]
    ax.legend(handles=handles, loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def plot_length_distributions(lengths, *, floor=None, ax=None):
    """Box plots of path lengths per planner (``label -> lengths``), with the straight-line
    floor as a dashed line and a key for the box plot's marks."""
    import matplotlib.pyplot as plt

    if not lengths:
        raise ValueError("lengths must hold at least one planner")
    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 4.0))
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    labels = list(lengths)
    ax.boxplot([np.asarray(lengths[k], dtype=float) for k in labels], orientation="horizontal",
               flierprops={"marker": "o", "markersize": 4})
    ax.set_yticks(np.arange(1, len(labels) + 1), labels, fontsize=8)
    handles = [Patch(facecolor="none", edgecolor="k", label="box: middle half of the seeds"),
               Line2D([], [], color="C1", label="median"),
               Line2D([], [], color="k", lw=1,
                      label="whiskers: to the last seed within 1.5 box widths"),
               Line2D([], [], ls="", marker="o", mfc="none", color="k", ms=4,
                      label="circle: a seed beyond the whiskers")]
    if floor is not None:
        ax.axvline(floor, color="k", ls="--", lw=1)
        handles.append(Line2D([], [], color="k", ls="--", lw=1,
                              label=f"straight line {floor:.4f}"))
    ax.legend(handles=handles, loc="lower right", fontsize=7)
    ax.set_xlabel("path length [length]")
    ax.set_title("Path length per planner, one per seed", fontsize=10)
    ax.grid(alpha=0.3, axis="x")
    return ax
