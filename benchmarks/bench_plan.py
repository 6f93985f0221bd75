"""How long ``plan`` takes with the paper's settings, and where the time goes.

For seeds 0..9, ``plan(paper_scenario(), rng=seed)`` (the CLI's ``plan --seed S``) is run
once untimed (imports, caches) and then ``--repeat`` times; the median of its own
``seconds`` is reported per seed and over the seeds.  A second pass of the same plans runs
with light wrappers around the pieces, so that each plan's time splits into:

- ``objective``: every fitness call (:class:`~ellipse_planner.objective.Objective`'s
  ``__call__``, the GA's and the repair step's and ``fun``'s), of which ``collisions`` is
  CF alone;
- ``objective_setup``: building the objectives (boxes on the time grid, chunk tables);
- ``certify``: :func:`~ellipse_planner.certify.certify` (inside the repair step or not);
- ``repair_other``: the repair step (``certify_best``) minus its certificates and
  objective calls (ranking, deduplication);
- ``ga_bookkeeping``: the GA (:func:`ellipse_planner.ga.minimize`) minus its objective
  calls: scaling, selection, crossover, mutation, sorting, the stall test;
- ``other``: the rest of ``plan`` (input checks, the report).

The wrappers add a few microseconds per call, so the split is of the wrapped run's total,
which is reported next to the unwrapped median.  The machine's load is recorded.

Run: ``.venv/bin/python benchmarks/bench_plan.py`` (about 10 s); ``--no-write`` prints
without writing ``benchmarks/results_plan.json``.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from ellipse_planner import paper_scenario, plan

objective = importlib.import_module("ellipse_planner.objective")
planner = importlib.import_module("ellipse_planner.planner")
certify_module = importlib.import_module("ellipse_planner.certify")

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results_plan.json"
SEEDS = tuple(range(10))


class _Clock:
    """Seconds spent inside wrapped functions, by name, with nesting subtracted where asked."""

    def __init__(self):
        self.total = {}

    def wrap(self, owner, name, key):
        fn = getattr(owner, name)

        @functools.wraps(fn)
        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.total[key] = self.total.get(key, 0.0) + time.perf_counter() - t0

        setattr(owner, name, timed)
        return fn


def _breakdown(sc, seeds):
    """Run the plans with the pieces wrapped; seconds per piece, summed over ``seeds``."""
    from ellipse_planner import minimizers

    clock = _Clock()
    patches = [
        (objective.Objective, "__call__", "objective"),
        (objective.Objective, "_collisions", "collisions"),
        (objective.Objective, "__init__", "objective_setup"),
        (certify_module, "certify", "certify"),  # what certify_best calls
        (planner, "certify", "certify"),
        (planner, "certify_best", "certify_best"),
    ]
    originals = [(owner, name, clock.wrap(owner, name, key)) for owner, name, key in patches]
    ga_original = minimizers.MINIMIZERS["ga"]

    def timed_ga(fun, bounds, **kw):
        def timed_fun(x):
            t0 = time.perf_counter()
            try:
                return fun(x)
            finally:
                clock.total["ga_fun"] = clock.total.get("ga_fun", 0.0) + time.perf_counter() - t0

        t0 = time.perf_counter()
        try:
            return ga_original(timed_fun, bounds, **kw)
        finally:
            clock.total["ga"] = clock.total.get("ga", 0.0) + time.perf_counter() - t0

    minimizers.MINIMIZERS["ga"] = timed_ga
    try:
        total = 0.0
        for s in seeds:
            t0 = time.perf_counter()
            res = plan(sc, rng=s)
            total += time.perf_counter() - t0
            assert res.success
    finally:
        minimizers.MINIMIZERS["ga"] = ga_original
        for owner, name, fn in originals:
            setattr(owner, name, fn)
    return total, clock.total


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per seed (default 3)")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    sc = paper_scenario()
    load_before = os.getloadavg()
    for s in SEEDS:
        plan(sc, rng=s)
    per_seed = {s: statistics.median(plan(sc, rng=s).seconds for _ in range(args.repeat))
                for s in SEEDS}
    median = statistics.median(per_seed.values())
    wrapped_total, parts = _breakdown(sc, SEEDS)
    load_after = os.getloadavg()
    n = len(SEEDS)
    certify_s = parts.get("certify", 0.0)
    best_s = parts.get("certify_best", 0.0)
    objective_s = parts.get("objective", 0.0)
    split = {
        "objective": objective_s,
        "collisions": parts.get("collisions", 0.0),
        "objective_setup": parts.get("objective_setup", 0.0),
        "certify": certify_s,
        "repair_other": max(best_s - certify_s, 0.0),
        "ga_bookkeeping": parts.get("ga", 0.0) - parts.get("ga_fun", 0.0),
    }
    # certify_best's CF ranking goes through _collisions, not __call__: counted in
    # "collisions" only, so "repair_other" includes it.
    split["other"] = (wrapped_total - split["objective"] - split["objective_setup"]
                      - best_s - split["ga_bookkeeping"])
    rows = {k: {"seconds_per_plan": v / n, "percent": 100.0 * v / wrapped_total}
            for k, v in split.items()}
    for k, r in rows.items():
        print(f"{k:16s} {r['seconds_per_plan'] * 1e3:7.1f} ms per plan  {r['percent']:5.1f} %")
    print(f"plan median seconds over seeds {SEEDS[0]}..{SEEDS[-1]}: {median:.4f} s "
          f"(wrapped run: {wrapped_total / n:.4f} s per plan); load {load_before} -> "
          f"{load_after}")
    if not args.no_write:
        RESULTS.write_text(json.dumps({
            "what": "plan(paper_scenario(), rng=seed) with the paper's settings: median of "
                    "its seconds per seed and over seeds, and the split of a wrapped run "
                    "(collisions is part of objective)",
            "seeds": list(SEEDS), "repeat": args.repeat,
            "seconds_per_seed": {str(s): v for s, v in per_seed.items()},
            "median_seconds": median,
            "wrapped_seconds_per_plan": wrapped_total / n,
            "breakdown": rows,
            "machine": {"python": platform.python_version(), "numpy": np.__version__,
                        "cpu_count": os.cpu_count(), "load_before": load_before,
                        "load_after": load_after, "date": time.strftime("%Y-%m-%d")},
        }, indent=2) + "\n")
        print(f"wrote {RESULTS.relative_to(HERE.parent)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
