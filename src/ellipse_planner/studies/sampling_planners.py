"""Notebook 06's data: the committed benchmark against OMPL's sampling planners.

``benchmarks/bench_ompl.py`` runs OMPL (RRTConnect, RRT*) and our planner on the paper
scenario and writes ``benchmarks/results_ompl.json``; OMPL is a benchmark peer, not a
dependency, so the notebook reads that file instead of running OMPL.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.stats import mannwhitneyu

__all__ = ["GALLERY_RESULTS", "LABELS", "compare_lengths", "find_results", "gallery_lengths",
           "gallery_verdicts", "label", "lengths", "load_gallery_results", "load_results",
           "motion_checks"]

#: The gallery benchmark's file (``bench_ompl.py --gallery``, issue 19).
GALLERY_RESULTS = "results_ompl_gallery.json"

#: Table labels of the benchmark's planners.
LABELS = {"ours": "ours (cubic, certified)", "RRTConnect": "RRTConnect + simplify",
          "RRTstar": "RRT* + simplify",
          "paper-length": "paper's family, length (DE, certified)",
          "InformedRRTstar": "InformedRRT* + simplify"}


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


def load_gallery_results(path=None):
    """The gallery benchmark's JSON (``benchmarks/results_ompl_gallery.json``) as a dict:
    ``summary`` rows per scene and configuration, ``paired`` tests of ours against each OMPL
    configuration per scene (Wilcoxon signed-rank on the seeds both solved, with a
    ``verdict``), and every ``run``."""
    return load_results(find_results(GALLERY_RESULTS) if path is None else path)


def gallery_verdicts(results, against=("InformedRRTstar", 5.0)):
    """``scene -> "beats" | "ties" | "loses"`` of ours against one OMPL configuration, from
    the gallery results' paired tests (in the benchmark's scene order)."""
    out = {}
    for row in results["paired"]:
        if (row["planner"], row["budget"]) == tuple(against):
            out[row["scene"]] = row["verdict"]
    if not out:
        raise ValueError(f"{against!r} is not among the gallery results' paired tests")
    return out


def gallery_lengths(results, scene, *, certified_only=True):
    """``label -> lengths`` of every configuration on one gallery scene (certified runs by
    default), for :func:`~ellipse_planner.viz.comparison.plot_length_distributions`."""
    runs = [r for r in results["runs"] if r["scene"] == scene]
    if not runs:
        raise ValueError(f"scene {scene!r} is not in the gallery results")
    out = {}
    for r in runs:
        ok = r["success"] and (not certified_only or r["certify"]["certified"])
        out.setdefault(label(r), [])
        if ok:
            out[label(r)].append(r["length"])
    return out


def _runs(results, planner, budget):
    runs = [r for r in results["runs"] if r["planner"] == planner and r["budget"] == budget]
    if not runs:
        raise ValueError(f"planner {planner!r} with budget {budget!r} is not in the results")
    return runs


def lengths(results, planner, budget, *, certified_only=True):
    """Path lengths of one planner's runs in the benchmark's per-run data.

    Parameters
    ----------
    results : dict
        The benchmark's JSON (:func:`load_results`).
    planner : str
        ``"ours"``, ``"RRTConnect"`` or ``"RRTstar"``.
    budget : float
        The planner's time budget [s] (``0.0`` for ours).
    certified_only : bool
        Keep only the runs whose path ``certify`` accepted (default); else every run that
        found a path (a colliding path included).

    Returns
    -------
    numpy.ndarray
        The lengths, in seed order.
    """
    return np.array([r["length"] for r in _runs(results, planner, budget) if r["success"]
                     and (r["certify"]["certified"] or not certified_only)], dtype=float)


def compare_lengths(results, a=("ours", 0.0), b=("RRTstar", 5.0), *, certified_only=True):
    """Two planners' lengths side by side: spread and a two-sided Mann-Whitney U test.

    Parameters
    ----------
    results : dict
        The benchmark's JSON (:func:`load_results`).
    a, b : tuple of (str, float)
        ``(planner, budget)`` of the two planners.
    certified_only : bool
        Passed to :func:`lengths`.

    Returns
    -------
    dict
        ``"a"`` and ``"b"``: each a dict with ``n``, ``min``, ``q1``, ``median``, ``q3``,
        ``max`` of its lengths; ``"difference"``: median of b minus median of a;
        ``"u"``: the U statistic of a (``scipy.stats.mannwhitneyu``, two-sided);
        ``"p"``: its p-value.
    """
    la, lb = lengths(results, *a, certified_only=certified_only), lengths(
        results, *b, certified_only=certified_only)
    if len(la) == 0 or len(lb) == 0:
        raise ValueError("both planners need at least one run with a path")

    def spread(x):
        q = np.percentile(x, [0, 25, 50, 75, 100])
        names = ("min", "q1", "median", "q3", "max")
        return dict(n=len(x), **dict(zip(names, map(float, q), strict=True)))

    test = mannwhitneyu(la, lb, alternative="two-sided")
    sa, sb = spread(la), spread(lb)
    return {"a": sa, "b": sb, "difference": sb["median"] - sa["median"],
            "u": float(test.statistic), "p": float(test.pvalue)}


def motion_checks(results, planner, budget):
    """How many motions an OMPL planner checked while planning, and the time per check.

    The motion validator of ``benchmarks/bench_ompl.py`` is a Python callback, so the time
    per check is Python's, not native OMPL's.

    Parameters
    ----------
    results : dict
        The benchmark's JSON (:func:`load_results`).
    planner : str
        ``"RRTConnect"`` or ``"RRTstar"``.
    budget : float
        The planner's time budget [s].

    Returns
    -------
    checks : numpy.ndarray of int
        Motion checks during planning (simplifying excluded), in seed order.
    seconds_per_check : numpy.ndarray
        Each run's planning time divided by its motion checks [s].
    """
    runs = _runs(results, planner, budget)
    if any("motion_checks" not in r for r in runs):
        raise ValueError(f"planner {planner!r} records no motion checks")
    checks = np.array([r["motion_checks"]["plan"] for r in runs], dtype=int)
    seconds = np.array([r["plan_time"] for r in runs], dtype=float)
    return checks, seconds / checks
