"""Figures of the benchmarks' results (``benchmarks/``): drawing only, from the JSON the
scripts write, so a figure can be redrawn without measuring again."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_scaling"]

#: (key in a row of results_scaling.json, label, colour) for each timed quantity.
_SCALING_SERIES = (
    ("objective", "one objective call (40 paths × 701 samples)", "tab:blue"),
    ("certify", "certify one path on [0, 10] s", "tab:orange"),
    ("robustness", "500-run robustness study", "tab:green"),
)


def _seconds(row, key):
    if key == "robustness":
        return row[key]["seconds_500"], bool(row[key]["capped"])
    return row[key]["median_ms"] / 1e3, False


def plot_scaling(results, ax=None):
    """Time against the number of obstacles, log-log, from ``results_scaling.json``.

    One line per quantity (:data:`_SCALING_SERIES`), with a dotted line of slope 1 through
    its smallest size (cost proportional to the obstacle count) for comparison; an open
    marker is a time scaled from fewer runs than 500 (see the benchmark's ``capped``), and the
    legend explains it only when there is one.

    Parameters
    ----------
    results : dict
        What ``benchmarks/bench_scaling.py`` writes (``rows``, each with ``obstacles`` and
        the three timings).
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    if ax is None:
        _, ax = plt.subplots(figsize=(7.0, 5.0))
    rows = sorted(results["rows"], key=lambda r: r["obstacles"])
    n = np.array([r["obstacles"] for r in rows], dtype=float)
    any_estimated = False
    for key, label, colour in _SCALING_SERIES:
        seconds, estimated = zip(*(_seconds(r, key) for r in rows), strict=True)
        any_estimated = any_estimated or any(estimated)
        seconds = np.array(seconds)
        ax.plot(n, seconds, "-", color=colour, label=label)
        for x, y, est in zip(n, seconds, estimated, strict=True):
            ax.plot(x, y, "o", color=colour, mfc="white" if est else colour, ms=7)
        ax.plot(n, seconds[0] * n / n[0], ":", color=colour, lw=1)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("obstacles (gallery crowd)")
    ax.set_ylabel("time [s]")
    ax.set_title("Cost against the number of obstacles")
    ax.grid(True, which="both", alpha=0.3)
    handles, _ = ax.get_legend_handles_labels()
    handles = handles + [
        Line2D([], [], ls=":", color="grey", label="proportional to the obstacle count")]
    if any_estimated:  # a key only for what is drawn
        handles.append(Line2D([], [], ls="", marker="o", color="grey", mfc="white",
                              label="scaled from fewer runs (memory cap)"))
    # Below the axes: the lines fill the plot from corner to corner.
    ax.legend(handles=handles, fontsize="small", loc="upper center", ncol=2,
              bbox_to_anchor=(0.5, -0.14))
    return ax
