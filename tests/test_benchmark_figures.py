"""The benchmarks' figures (ellipse_planner.viz.benchmark_figures) draw what they are given."""

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ellipse_planner.viz.benchmark_figures import plot_scaling  # noqa: E402

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results_scaling.json"


def row(n, capped=False):
    return {"obstacles": n, "objective": {"median_ms": 0.1 * n}, "certify": {"median_ms": n},
            "robustness": {"seconds_500": 0.01 * n, "capped": capped}}


def test_plot_scaling_draws_each_series_on_log_axes():
    results = {"rows": [row(200), row(5), row(1000, capped=True)]}
    ax = plot_scaling(results)
    try:
        assert ax.get_xscale() == ax.get_yscale() == "log"
        objective = ax.get_lines()[0]
        assert np.allclose(objective.get_xdata(), [5, 200, 1000])  # sorted by size
        assert np.allclose(objective.get_ydata(), [5e-4, 0.02, 0.1])  # [s]
        # The capped point is drawn open (white face), the others filled.
        faces = [line.get_markerfacecolor() for line in ax.get_lines() if line.get_marker() == "o"]
        assert faces.count("white") == 1 and len(faces) == 9
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert len(labels) == 5 and "500-run robustness study" in labels
    finally:
        plt.close(ax.figure)


def test_plot_scaling_reads_the_committed_results():
    ax = plot_scaling(json.loads(RESULTS.read_text()))
    try:
        sizes = sorted(r["obstacles"] for r in json.loads(RESULTS.read_text())["rows"])
        assert sizes == [5, 20, 50, 200, 1000]
    finally:
        plt.close(ax.figure)


def test_plot_scaling_keys_the_open_marker_only_when_one_is_drawn():
    # The legend explained open markers that were not there (issue 23, item 8).
    key = "scaled from fewer runs (memory cap)"
    for capped in (False, True):
        ax = plot_scaling({"rows": [row(5), row(50, capped=capped)]})
        try:
            labels = [t.get_text() for t in ax.get_legend().get_texts()]
            open_markers = [line for line in ax.get_lines()
                            if line.get_marker() == "o" and line.get_markerfacecolor() == "white"]
            assert (key in labels) == capped == bool(open_markers)
        finally:
            plt.close(ax.figure)
