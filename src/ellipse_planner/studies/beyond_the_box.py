"""Helpers of notebook 05 (beyond the box): safe-set areas over time and the planning study.

:func:`area_over_time` measures how much each safe set (:mod:`ellipse_planner.safe_sets`)
over-covers the exact uncertain set along the obstacles' trajectories;
:func:`safe_set_study` plans the same seeds against each safe set and summarises them;
:func:`tradeoff` repeats that as the uncertainty is scaled.
"""

from __future__ import annotations

import numpy as np

from ..geometry import uncertain_set_area
from ..robustness import scaled_scenario
from ..safe_sets import SAFE_SETS, get_safe_set, safe_set_area
from .ga_tuning import run_seeds

__all__ = ["area_over_time", "safe_set_study", "study_table", "tradeoff"]


def area_over_time(scenario, t, safe_sets=SAFE_SETS, *, n_psi=1024):
    """Areas of the exact uncertain set and of each safe set for every obstacle at times ``t``.

    Returns
    -------
    dict
        ``"true"`` (the exact uncertain set) and each safe set's name -> array
        ``(obstacles, len(t))`` [length^2].
        The true area is :func:`~ellipse_planner.geometry.uncertain_set_area`'s estimate.
    """
    safe_sets = [get_safe_set(s).name for s in safe_sets]
    t = np.asarray(t, dtype=float)
    out = {name: np.empty((len(scenario.obstacles), t.size)) for name in ("true", *safe_sets)}
    for i, o in enumerate(scenario.obstacles):
        theta = o.theta(t)
        for j, th in enumerate(theta):
            args = (o.a, o.b, float(th), o.h, o.k, o.theta_bound)
            out["true"][i, j] = uncertain_set_area(*args, n_psi=n_psi).area
            for s in safe_sets:
                out[s][i, j] = safe_set_area(*args, s, n_psi=4 * n_psi)
    return out


def safe_set_study(scenario, seeds, safe_sets=SAFE_SETS, *, executor=None, progress=None,
                   **plan_options):
    """``{safe_set: [plan(scenario, rng=seed, safe_set=safe_set, **plan_options) ...]}``.

    ``executor`` (e.g. a ``ProcessPoolExecutor``) runs the seeds in parallel; the results do
    not depend on it (:func:`~ellipse_planner.studies.ga_tuning.run_seeds`).  ``progress``
    (anything with ``update(n)``) is advanced by one per finished plan.
    """
    return {s: run_seeds(scenario, seeds, executor=executor, progress=progress,
                         safe_set=get_safe_set(s).name, **plan_options) for s in safe_sets}


def study_table(results):
    """Rows ``{safe_set, runs, certified, median_fun, best_fun, median_path_length,
    best_path_length}`` of :func:`safe_set_study`'s results (uncertified runs count as +inf
    in the medians, as in :func:`~ellipse_planner.studies.ga_tuning.summarise`)."""
    rows = []
    for s, runs in results.items():
        ok = np.array([bool(r.certified) for r in runs])
        fun = np.where(ok, [float(r.fun) for r in runs], np.inf)
        pl = np.where(ok, [float(r.path_length) for r in runs], np.inf)
        best = int(np.argmin(fun))
        rows.append({"safe_set": s, "runs": len(runs), "certified": int(ok.sum()),
                     "median_fun": float(np.median(fun)), "best_fun": float(fun[best]),
                     "median_path_length": float(np.median(pl)),
                     "best_path_length": float(pl[best]), "best_x": runs[best].x})
    return rows


def tradeoff(scenario, factors, seeds, safe_sets=("box", "hull"), *, executor=None,
             progress=None, **plan_options):
    """Median certified fitness per safe set as every obstacle's ``(h, k, theta_bound)`` is
    multiplied by each of ``factors``.  ``progress`` (anything with ``update(n)``) is
    advanced by one per finished plan: ``len(factors) * len(seeds) * len(safe_sets)``.

    Returns
    -------
    dict
        ``"factors"`` -> array, and each safe set -> array of median fitness (one per factor).
    """
    out = {"factors": np.asarray(factors, dtype=float)}
    for s in safe_sets:
        out[s] = np.empty(len(factors))
    for i, f in enumerate(factors):
        rows = study_table(safe_set_study(scaled_scenario(scenario, f), seeds, safe_sets,
                                          executor=executor, progress=progress,
                                          **plan_options))
        for r in rows:
            out[r["safe_set"]][i] = r["median_fun"]
    return out
