"""Notebook 06's helpers: the benchmark file, its labels, and the comparison figures."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from ellipse_planner import paper_scenario  # noqa: E402
from ellipse_planner.studies.sampling_planners import find_results, label, load_results  # noqa: E402
from ellipse_planner.viz.comparison import plot_length_distributions, plot_planner_paths  # noqa: E402


def test_the_committed_benchmark_holds_every_planner_and_seed():
    res = load_results()
    assert find_results().name == "results_ompl.json"
    planners = {(r["planner"], r["budget"]) for r in res["runs"]}
    assert ("ours", 0.0) in planners and ("RRTstar", 5.0) in planners
    for key in planners:
        seeds = sorted(r["seed"] for r in res["runs"] if (r["planner"], r["budget"]) == key)
        assert seeds == list(range(20))
    ours = [r for r in res["runs"] if r["planner"] == "ours"]
    assert all(r["certify"]["certified"] and r["fine_grid"]["colliding"] == 0 for r in ours)
    assert label({"planner": "RRTstar", "budget": 5.0}) == "RRT* + simplify, 5 s"
    assert label({"planner": "ours", "budget": 0.0}) == "ours (cubic, certified)"


def test_find_results_from_a_copied_notebook_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert find_results().is_file()  # found next to the package's source, not the cwd
    with pytest.raises(FileNotFoundError, match="make bench"):
        find_results("no_such_file.json", start=tmp_path)


def test_planner_paths_draw_one_line_per_path():
    sc = paper_scenario()
    rows = {"a": [[0, 0, 0], [5, 0.5, 0.6], [9, 1, 1]], "b": [[0, 0, 0], [4, 1, 1]]}
    ax = plot_planner_paths(sc, rows, times=(1.0, 3.0))
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert "a" in labels and "b" in labels
    keys = [t.get_text() for t in ax.get_legend().get_texts()]
    assert keys[:2] == ["a", "b"] and len(keys) == 5  # and the dots, the boxes, the ellipses
    assert "robot at t = 1, 3 s" in keys[2] and "box at t = 1, 3 s (grey" in keys[3]
    with pytest.raises(ValueError, match="rows"):
        plot_planner_paths(sc, {"bad": [[0, 0], [1, 1]]})
    with pytest.raises(ValueError, match="at least one"):
        plot_planner_paths(sc, {})
    plt.close("all")


def test_length_distributions_one_box_per_planner():
    _, ax = plt.subplots()
    out = plot_length_distributions({"x": [1.44, 1.45], "y": [1.5, 1.6, 1.55]}, floor=np.sqrt(2),
                                    ax=ax)
    assert out is ax and [t.get_text() for t in ax.get_yticklabels()] == ["x", "y"]
    assert ax.get_xlabel() == "path length [length]"
    keys = [t.get_text() for t in ax.get_legend().get_texts()]
    assert keys[0].startswith("box: ") and "median" in keys and keys[-1].startswith("straight")
    assert any(k.startswith("circle: ") for k in keys)  # the outliers' marks explained
    plt.close("all")
