"""Speed of the objective with each safe set: box, hull, exact, and an unpruned hull.

What is timed: one call ``Objective(paper_scenario(), dt=0.01, safe_set=S)(X)`` for a
population ``X`` of 40 paths (701 samples, 5 obstacles), for ``S`` in box / hull / exact,
and, side by side, the naive hull evaluation (:func:`naive_hull`): the full ``(P, O, T)``
margin function of :mod:`ellipse_planner.safe_sets` (every half-plane at every sample),
then CF from it.  The pruned objective tests the polygon's extra half-planes only on the
samples the box test says are inside (the box contains the hull); the naive one is checked
to give the same fitness before timing.

Populations: ``random`` (uniform in [0, 1)^6, the GA's first generation) and ``converged``
(sigma 0.01 around ``plan(paper_scenario(), rng=0, safe_set="hull").x``, the last
generations, where paths cut into the boxes).

Run: ``.venv/bin/python benchmarks/bench_safe_sets.py`` (writes
``benchmarks/results_safe_sets.json``).  Target: hull <= 3 ms per call.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import timeit
from pathlib import Path

import numpy as np

from ellipse_planner import Objective, paper_scenario, plan

HERE = Path(__file__).resolve().parent
P, DT, SIGMA = 40, 0.01, 0.01
TARGET_MS = 3.0


def naive_hull(obj, x):
    """Fitness from the full margin function (no pruning): PL + CF + ||x||."""
    cf = (obj.obstacle_values(x).max(axis=1) > 0).sum(axis=1)
    return obj.path_length(x) + cf + np.linalg.norm(x, axis=1)


def _time(fn, budget_s=0.2, repeat=21):
    timer = timeit.Timer(fn)
    number, _ = timer.autorange()
    number = max(1, int(budget_s / (timer.timeit(number) / number)))
    return [t / number for t in timer.repeat(repeat=repeat, number=number)]


def main():
    load_before = os.getloadavg()
    sc = paper_scenario()
    rng = np.random.default_rng(12345)
    centre = plan(sc, rng=0, safe_set="hull").x
    hi = np.nextafter(1.0, 0.0)
    pops = {"random": rng.uniform(0.0, 1.0, (P, 6)),
            "converged": np.clip(centre + SIGMA * rng.standard_normal((P, 6)), 0.0, hi)}
    objs = {s: Objective(sc, dt=DT, safe_set=s, cache=False) for s in ("box", "hull", "exact")}
    rows = []
    for name, X in pops.items():
        np.testing.assert_allclose(naive_hull(objs["hull"], X), objs["hull"](X), rtol=0,
                                   atol=1e-12)
        med = {}
        for s, obj in objs.items():
            med[s] = statistics.median(_time(lambda obj=obj, X=X: obj(X)))
        med["hull_naive"] = statistics.median(_time(lambda X=X: naive_hull(objs["hull"], X)))
        cf = {s: int(objs[s].collisions(X).sum()) for s in objs}
        rows.append({"population": name, **{f"{k}_median_ms": 1e3 * v for k, v in med.items()},
                     "hull_over_box": med["hull"] / med["box"],
                     "exact_over_box": med["exact"] / med["box"],
                     "naive_over_hull": med["hull_naive"] / med["hull"],
                     "colliding_samples": cf, "hull_within_target": 1e3 * med["hull"] <= TARGET_MS})
    load_after = os.getloadavg()
    print(f"Objective with each safe set: {P} paths x 701 samples x 5 obstacles; load "
          f"{load_before[0]:.2f} -> {load_after[0]:.2f} ({os.cpu_count()} cores)\n")
    print("| population | box [ms] | hull [ms] | exact [ms] | naive hull [ms] | hull / box "
          "| exact / box | naive / hull |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['population']} | {r['box_median_ms']:.3f} | {r['hull_median_ms']:.3f} "
              f"| {r['exact_median_ms']:.3f} | {r['hull_naive_median_ms']:.2f} "
              f"| {r['hull_over_box']:.2f} | {r['exact_over_box']:.2f} "
              f"| {r['naive_over_hull']:.0f} |")
    print(f"\nhull target <= {TARGET_MS} ms: "
          + ", ".join(f"{r['population']} {'met' if r['hull_within_target'] else 'MISSED'}"
                      for r in rows))
    out = {"benchmark": "objective per safe set, one call", "population_size": P,
           "samples": 701, "obstacles": 5, "dt": DT, "target_ms": TARGET_MS, "rows": rows,
           "converged_centre": centre.tolist(), "load_average_before": load_before,
           "load_average_after": load_after, "cpu_count": os.cpu_count(),
           "python": sys.version.split()[0], "numpy": np.__version__,
           "platform": platform.platform()}
    (HERE / "results_safe_sets.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
