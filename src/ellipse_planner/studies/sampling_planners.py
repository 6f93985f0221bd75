"""Notebook 06's data: the committed benchmark against OMPL's sampling planners.

``benchmarks/bench_ompl.py`` runs OMPL (RRTConnect, RRT*) and our planner on the paper
scenario and writes ``benchmarks/results_ompl.json``; OMPL is a benchmark peer, not a
dependency, so the notebook reads that file instead of running OMPL.
"""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["LABELS", "find_results", "label", "load_results"]

#: Table labels of the benchmark's planners.
LABELS = {"ours": "ours (cubic, certified)", "RRTConnect": "RRTConnect + simplify",
          "RRTstar": "RRT* + simplify"}


def label(entry):
    """``"RRT* + simplify, 5 s"`` and the like for a summary row or a run."""
    name = LABELS.get(entry["planner"], entry["planner"])
    return name + (f", {entry['budget']:g} s" if entry["budget"] else "")


def find_results(name="results_ompl.json", start=None):
    """The benchmark file: ``benchmarks/NAME`` next to this package's source tree, else in
    the current folder or one of its parents (a notebook copied elsewhere still finds it)."""
    here = Path(__file__).resolve()
    candidates = [here.parents[3] / "benchmarks" / name]
    start = Path.cwd() if start is None else Path(start)
    candidates += [p / "benchmarks" / name for p in (start, *start.resolve().parents)]
    for c in candidates:
        if c.is_file():
            return c
    raise FileNotFoundError(f"benchmarks/{name} not found (run `make bench` to create it)")


def load_results(path=None):
    """The benchmark's JSON (``find_results()`` by default) as a dict."""
    path = find_results() if path is None else Path(path)
    return json.loads(path.read_text(encoding="utf-8"))
