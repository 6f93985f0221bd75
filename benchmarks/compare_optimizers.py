"""Our MATLAB-faithful GA against scipy's and pymoo's optimisers on the paper's problem.

Problem: ``paper_scenario()`` (paper §4), six free spline coefficients in ``[0, 1)``
(``[0, nextafter(1, 0)]`` closed), seeds 0..19 for every optimiser, all in one run.

Optimisers
----------
- ``ours (paper)``: ``plan(sc, rng=seed, **PAPER_GA_OPTIONS)``; population 40, MATLAB's
  defaults, its own stall test.
- ``ours (tuned)``: ``plan(sc, rng=seed, **TUNED_GA_OPTIONS)`` (read from
  :mod:`ellipse_planner.studies.ga_tuning` at run time).
- ``scipy DE``: :func:`scipy.optimize.differential_evolution`, default strategy
  (best1bin, popsize 15 x 6 = 90, mutation (0.5, 1), recombination 0.7, Latin hypercube
  start), ``vectorized=True`` (hence ``updating="deferred"``, set explicitly), ``rng=seed``.
- ``pymoo GA``: :class:`pymoo.algorithms.soo.nonconvex.ga.GA` with its default operators
  (binary tournament, SBX, polynomial mutation, duplicate elimination, (mu + lambda)
  survival) at ``pop_size`` 40 (ours) and 100 (its default), ``seed=seed``.

Every optimiser runs through the same ``plan(sc, rng=seed, minimizer=..., **options)``:
the same margin-grown objective, bounds, repair step (the best 10 sample-safe members of the
final population certified in turn) and margin doubling, so the optimisers differ only in
the search.  scipy's DE is the registered ``minimizer="de"``
(:func:`ellipse_planner.minimizers.de_minimize`); pymoo's GA is wrapped here as a minimizer
with the same contract (:func:`pymoo_ga`).

Fairness
--------
- Budget (main tables, "equal evaluations"): the median number of individuals our paper GA
  evaluated over the 20 seeds (``plan``'s ``nfev``, which counts each individual once and
  includes any re-run with a doubled margin), call it ``B``; the peers run at ``B``, and
  again at the tuned GA's median ``B_tuned`` when that differs, so that each of our two
  settings is compared at its own budget.  DE gets ``max_nfev=B`` (``de_minimize``: the
  largest ``maxiter`` with ``90 (maxiter + 1) <= B``, ``tol=0``, no polish); pymoo stops at
  ``n_eval >= B`` (checked after each generation, so it may exceed ``B`` by less than one
  generation).  ``nfev`` is each run's own count of individuals.  Our GA stops by its own
  stall test, so its evaluations vary from seed to seed around ``B``; equal evaluations
  holds for the medians, not run by run.
- Variant ("own defaults"): DE with its defaults (``maxiter=1000, tol=0.01,
  polish=True``) and pymoo GA (100) with its default termination (ftol 1e-6 over 30
  generations, at most 100 000 evaluations), to show what each would do left alone.
- Time: wall clock of the whole ``plan`` call (building the objectives, the search,
  certifying candidates, re-runs with a doubled margin if none certifies), the same for
  every optimiser.  To keep load drift out of the ratios, the optimisers run interleaved,
  seed by seed, after one untimed warm-up each.
- Quality: ``fun`` is the paper objective of the returned ``x`` (margin 0), ``path_length``
  its length; ``certified`` is ``plan``'s certificate against the true boxes.  "p (fun vs
  ours)" is a two-sided Mann-Whitney U test of a peer's 20 fitness values against ours
  (paper settings): small means the difference in fitness is not seed luck.

Run: ``.venv/bin/python benchmarks/compare_optimizers.py`` (about two minutes on 2 cores;
progress on stderr; writes ``benchmarks/results_optimizers.json``).
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pymoo
import scipy
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.problem import Problem
from pymoo.optimize import minimize as pymoo_minimize
from pymoo.termination.max_eval import MaximumFunctionCallTermination
from scipy.optimize import OptimizeResult
from scipy.stats import mannwhitneyu

from ellipse_planner import paper_scenario, plan
from ellipse_planner.planner import DEFAULT_MARGIN
from ellipse_planner.studies.ga_tuning import PAPER_GA_OPTIONS, TUNED_GA_OPTIONS

HERE = Path(__file__).resolve().parent
SEEDS = range(20)


class PathProblem(Problem):
    """A vectorized minimizer objective for pymoo: ``X`` of shape (n_pop, n_var)."""

    def __init__(self, fun, bounds):
        lo, hi = np.asarray(bounds, dtype=float).T
        super().__init__(n_var=lo.size, n_obj=1, xl=lo, xu=hi)
        self.fun = fun

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.asarray(self.fun(X), dtype=float)[:, None]


def pymoo_ga(fun, bounds, *, rng=None, pop_size=40, max_nfev=None):
    """pymoo's GA with the minimizer contract of :mod:`ellipse_planner.minimizers`.

    pymoo takes an integer seed, drawn here from ``rng``; ``max_nfev`` stops it after the
    generation that reaches the budget (None: pymoo's default termination).
    """
    seed = int(np.random.default_rng(rng).integers(2**31 - 1))
    nfev = 0

    def counted(X):
        nonlocal nfev
        nfev += X.shape[0]
        return fun(X)

    term = None if max_nfev is None else MaximumFunctionCallTermination(int(max_nfev))
    res = pymoo_minimize(PathProblem(counted, bounds), GA(pop_size=int(pop_size)), term,
                         seed=seed, verbose=False)
    x = np.asarray(res.X, dtype=float).reshape(-1)
    return OptimizeResult(x=x, fun=float(np.ravel(res.F)[0]), nit=int(res.algorithm.n_gen),
                          nfev=nfev, message="pymoo GA finished",
                          population=res.pop.get("X"), population_fun=res.pop.get("F")[:, 0])


def run(scenario, seed, **options):
    """One ``plan`` call, timed, as a record."""
    t0 = time.perf_counter()
    r = plan(scenario, rng=seed, **options)
    seconds = time.perf_counter() - t0
    return {"x": r.x.tolist(), "fun": float(r.fun), "path_length": float(r.path_length),
            "nfev": int(r.nfev), "certified": bool(r.certified), "seconds": seconds,
            "attempts": int(r.attempts), "nit": int(r.nit)}


def _summary(name, recs, ref_recs, ref_ours, ref_tuned):
    """One table row; ``ref_recs`` are the runs of ours the p-value compares against."""
    secs = [r["seconds"] for r in recs]
    funs = [r["fun"] for r in recs]
    ref_funs = [r["fun"] for r in ref_recs]
    med_t = statistics.median(secs)
    # Two-sided Mann-Whitney U; the seeds drive different random streams in different
    # optimisers, so the samples are independent, not paired.
    p_value = 1.0 if recs is ref_recs else float(mannwhitneyu(funs, ref_funs).pvalue)
    return {
        "optimizer": name, "runs": len(recs),
        "median_seconds": med_t, "median_nfev": statistics.median(r["nfev"] for r in recs),
        "median_fun": statistics.median(funs), "best_fun": min(funs),
        "median_path_length": statistics.median(r["path_length"] for r in recs),
        "worst_fun": max(funs), "p_fun_vs_ours": p_value,
        "certified_rate": sum(r["certified"] for r in recs) / len(recs),
        "time_ratio_vs_ours_paper": med_t / ref_ours,
        "time_ratio_vs_ours_tuned": med_t / ref_tuned,
    }


def _table(rows):
    lines = ["| optimiser | median time [s] | median evals | median fun | best fun | worst fun "
             "| median path length | p (fun vs ours) | certified | time / ours (paper) "
             "| time / ours (tuned) |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for s in rows:
        lines.append(
            f"| {s['optimizer']} | {s['median_seconds']:.3f} | {s['median_nfev']:.0f} "
            f"| {s['median_fun']:.4f} | {s['best_fun']:.4f} | {s['worst_fun']:.4f} "
            f"| {s['median_path_length']:.4f} | {s['p_fun_vs_ours']:.2g} "
            f"| {s['certified_rate']:.0%} | {s['time_ratio_vs_ours_paper']:.2f} "
            f"| {s['time_ratio_vs_ours_tuned']:.2f} |")
    return "\n".join(lines)


def _peers(sc, budget):
    """The peers at ``budget`` evaluations, by name."""
    return {
        f"scipy DE (popsize 15 = 90) @ {budget}":
            lambda s: run(sc, s, minimizer="de", max_nfev=budget),
        f"pymoo GA (pop 40) @ {budget}":
            lambda s: run(sc, s, minimizer=pymoo_ga, pop_size=40, max_nfev=budget),
        f"pymoo GA (pop 100) @ {budget}":
            lambda s: run(sc, s, minimizer=pymoo_ga, pop_size=100, max_nfev=budget),
    }


def main():
    load_before = os.getloadavg()
    t_start = time.perf_counter()
    sc = paper_scenario()
    paper_opts, tuned_opts = dict(PAPER_GA_OPTIONS), dict(TUNED_GA_OPTIONS)

    # The budgets: our GA's median evaluations, paper and tuned settings (deterministic per
    # seed, so the timed runs below repeat these results exactly).
    nfev_paper = [plan(sc, rng=s, **paper_opts).nfev for s in SEEDS]
    nfev_tuned = [plan(sc, rng=s, **tuned_opts).nfev for s in SEEDS]
    budget = int(statistics.median(nfev_paper))
    budget_tuned = int(statistics.median(nfev_tuned))
    print(f"budget B = median nfev of ours (paper) = {budget}; of ours (tuned) = "
          f"{budget_tuned}", file=sys.stderr)

    groups = {"paper": {"ours (paper)": lambda s: run(sc, s, **paper_opts),
                        **_peers(sc, budget)}}
    groups["tuned"] = {"ours (tuned)": lambda s: run(sc, s, **tuned_opts)}
    if budget_tuned != budget:  # the tuned GA gets peers at its own budget too
        groups["tuned"].update(_peers(sc, budget_tuned))
    groups["defaults"] = {
        "scipy DE, own defaults (tol 0.01, polish)":
            lambda s: run(sc, s, minimizer="de", polish=True),
        "pymoo GA (pop 100), own default termination":
            lambda s: run(sc, s, minimizer=pymoo_ga, pop_size=100),
    }
    every = {name: fn for g in groups.values() for name, fn in g.items()}
    for fn in every.values():  # warm-up: imports, caches, first-call costs
        fn(0)

    records = {name: [] for name in every}
    for seed in SEEDS:
        for name, fn in every.items():
            rec = fn(seed)
            rec["seed"] = seed
            records[name].append(rec)
            print(f"seed {seed:2d}  {name:45s} {rec['seconds']:7.3f} s  nfev {rec['nfev']:6d}  "
                  f"fun {rec['fun']:.4f}  certified {rec['certified']}", file=sys.stderr)
    # The timed runs of ours are the ones that set the budgets.
    assert [r["nfev"] for r in records["ours (paper)"]] == nfev_paper
    assert [r["nfev"] for r in records["ours (tuned)"]] == nfev_tuned

    ours, tuned = records["ours (paper)"], records["ours (tuned)"]
    ref = statistics.median(r["seconds"] for r in ours)
    ref_t = statistics.median(r["seconds"] for r in tuned)
    refs = {"paper": ours, "tuned": tuned, "defaults": ours}
    tables = {g: [_summary(n, records[n], refs[g], ref, ref_t) for n in names]
              for g, names in groups.items()}
    load_after = os.getloadavg()

    print(f"paper_scenario(), seeds {SEEDS.start}..{SEEDS.stop - 1}; load average before "
          f"{load_before[0]:.2f}, after {load_after[0]:.2f} ({os.cpu_count()} cores); "
          f"total {time.perf_counter() - t_start:.0f} s\n")
    print(f"Equal evaluations, B = {budget} (median of ours, paper settings); "
          "p against ours (paper):\n")
    print(_table(tables["paper"]))
    print(f"\nEqual evaluations, B = {budget_tuned} (median of ours, tuned settings "
          f"{tuned_opts}); p against ours (tuned):\n")
    print(_table(tables["tuned"]))
    print("\nPeers at their own default stopping rules (different budgets); "
          "p against ours (paper):\n")
    print(_table(tables["defaults"]))

    out = {
        "benchmark": "optimisers on paper_scenario()",
        "seeds": list(SEEDS), "margin": DEFAULT_MARGIN,
        "budget_evaluations": {"paper": budget, "tuned": budget_tuned},
        "paper_ga_options": paper_opts, "tuned_ga_options": tuned_opts,
        "equal_evaluations_paper_budget": tables["paper"],
        "equal_evaluations_tuned_budget": tables["tuned"],
        "own_defaults": tables["defaults"],
        "runs": records,
        "load_average_before": load_before, "load_average_after": load_after,
        "cpu_count": os.cpu_count(), "python": sys.version.split()[0],
        "numpy": np.__version__, "scipy": scipy.__version__, "pymoo": pymoo.__version__,
        "platform": platform.platform(),
    }
    (HERE / "results_optimizers.json").write_text(json.dumps(out, indent=2, default=float) + "\n")


if __name__ == "__main__":
    main()
