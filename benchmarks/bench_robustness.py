"""How long the paper's 500-run Monte Carlo takes, fast against exact, per perturbation model.

The study of notebook 04 and ``python -m ellipse_planner robustness``: the robust path of
``plan(paper_scenario(), rng=0)``, ``robustness(sc, x, runs=500, perturbation=model,
rng=0)`` on the 1001-sample grid of [0, 10] s and the paper's five obstacles, for each of
the four models (issue 13's goal: at most 0.1 s for constant, iid and corners, 0.2 s for
smooth).  Each model is timed three ways, alternating in one process:

- ``fast``: the default (``curve_tolerance=CURVE_TOLERANCE``, curves kept, as notebook 04
  calls it);
- ``fast_no_curves``: ``keep_curves=False``, as the CLI calls it;
- ``exact``: ``curve_tolerance=numpy.inf``: every curve value exact, the bounds used only
  where a value cannot be a run's maximum: what Figure 3 asks for.

The reference for the speed-up is the exact signed distance on every candidate triple,
which is how the study worked before (issue 13: 0.52-0.59 s for constant, iid and corners,
1.4 s for smooth on this machine); ``exact`` is close to it but already uses the broad
phase.  Each is the best and the median of ``--repeat`` calls; the JSON also checks that
the three give the same maxima and collisions.  The machine's load is recorded.

Run: ``.venv/bin/python benchmarks/bench_robustness.py`` (about half a minute);
``--no-write`` prints without writing ``benchmarks/results_robustness.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from ellipse_planner import paper_scenario, plan
from ellipse_planner.robustness import PERTURBATIONS, robustness

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results_robustness.json"
RUNS = 500
GOAL_S = {"constant": 0.1, "iid": 0.1, "corners": 0.1, "smooth": 0.2}  # issue 13 [s]
BEFORE_S = {"constant": "0.52-0.59", "iid": "0.52-0.59", "corners": "0.52-0.59",
            "smooth": "1.4"}  # issue 13's measurement of the exact study [s]
WAYS = {
    "fast": {},
    "fast_no_curves": {"keep_curves": False},
    "exact": {"curve_tolerance": np.inf},
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="timed calls per model and way")
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args(argv)
    sc = paper_scenario()
    x = plan(sc, rng=0).x
    load_before = os.getloadavg()
    rows = []
    for model in PERTURBATIONS:
        times = {way: [] for way in WAYS}
        results = {}
        for way, kw in WAYS.items():  # once untimed
            results[way] = robustness(sc, x, runs=RUNS, perturbation=model, rng=0, **kw)
        for _ in range(args.repeat):
            for way, kw in WAYS.items():
                t0 = time.perf_counter()
                robustness(sc, x, runs=RUNS, perturbation=model, rng=0, **kw)
                times[way].append(time.perf_counter() - t0)
        same = all(np.array_equal(r.maxima, results["exact"].maxima)
                   and r.collided_runs == results["exact"].collided_runs
                   for r in results.values())
        row = {"perturbation": model, "runs": RUNS, "samples": int(results["fast"].t.size),
               "obstacles": len(sc.obstacles), "goal_s": GOAL_S[model],
               "before_s": BEFORE_S[model], "same_maxima_and_collisions": bool(same),
               "collided_runs": results["fast"].collided_runs,
               "max_obstacle_function": results["fast"].max_obstacle_function}
        for way in WAYS:
            row[way] = {"best_s": min(times[way]), "median_s": statistics.median(times[way])}
        row["exact_over_fast"] = row["exact"]["median_s"] / row["fast"]["median_s"]
        row["goal_met"] = row["fast"]["median_s"] <= GOAL_S[model]
        rows.append(row)
        print(f"{model:9s} fast {row['fast']['median_s']:.3f} s (best "
              f"{row['fast']['best_s']:.3f}), no curves {row['fast_no_curves']['median_s']:.3f}"
              f" s, exact curves {row['exact']['median_s']:.3f} s; goal {GOAL_S[model]} s; "
              f"same maxima: {same}")
    load_after = os.getloadavg()
    print(f"load {load_before} -> {load_after}")
    if not args.no_write:
        RESULTS.write_text(json.dumps({
            "what": "robustness(paper_scenario(), plan(rng=0).x, runs=500, rng=0) per model; "
                    "seconds per call",
            "rows": rows,
            "machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                        "cpu_count": os.cpu_count(), "load_before": load_before,
                        "load_after": load_after, "date": time.strftime("%Y-%m-%d")},
        }, indent=2) + "\n")
        print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
