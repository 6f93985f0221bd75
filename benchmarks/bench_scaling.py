"""How the objective, the certificate and the Monte Carlo grow with the number of obstacles.

Scenarios: the gallery's ``"crowd"`` (small wobbling ellipses scattered over the unit
square, :mod:`ellipse_planner.gallery`, seed 0, its default uncertainty h = k = 0.005,
Θ = 10°) with 5, 20, 50, 200 and 1000 obstacles.  So that the certificate has a whole
interval to prove rather than stopping at the first collision, the scenario with ``n``
obstacles is the first ``n`` obstacles of a larger crowd that keep clear of one path, the
straight diagonal at constant speed (``x = [2/7, 4/7, 6/7] * 2`` in the paper's family,
arriving at 7 s, then waiting at the goal): every obstacle whose box radius comes within
:data:`CLEARANCE` of the robot at some sample is left out (the crowd's layout does not depend
on its size, so these are the same obstacles in every run).  The path then passes near some
obstacles (the ones bordering the diagonal) and far from most, which is what a broad phase
can exploit.

What is timed, for each size, in one process:

- ``objective``: one call ``Objective(sc, cache=False)(X)`` for 40 random paths (uniform in
  [0, 1)^6, seed 0) x 701 samples (without the cache of CF per path, which the repeated ``X``
  would only look up); the median per call over many timeit rounds (and the set-up,
  ``Objective(sc)``, once);
- ``certify``: ``certify(sc, x)`` of the straight path on [0, 10] s, median of a few calls
  (it is checked to be certified);
- ``robustness``: ``robustness(sc, x, runs=500, rng=0, keep_curves=False)``, the median of
  ``ROBUSTNESS_REPEAT`` calls.
  Its memory is bounded (batches of at most ``CHUNK_ELEMENTS`` run-obstacle-sample
  triples, :mod:`ellipse_planner.robustness`), so every size runs all 500 runs; the cap
  ``ROBUSTNESS_BUDGET / n`` on runs (largest runs x obstacles in one call) is kept for
  machines with little memory: a capped size says so in the JSON (``runs_measured``,
  ``capped``) and ``seconds_500`` is then the measured time scaled to 500 runs.
  Peak memory is measured with ``tracemalloc``.

The machine's load (``os.getloadavg``) is recorded before and after.  Writes
``benchmarks/results_scaling.json`` and ``figures/fig_scaling.png``
(:func:`ellipse_planner.viz.benchmark_figures.plot_scaling`).

Run: ``.venv/bin/python benchmarks/bench_scaling.py`` (a few minutes on 2 cores);
``--plot-only`` redraws the figure from the JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
import timeit
import tracemalloc
from dataclasses import replace
from pathlib import Path

import numpy as np

from ellipse_planner import Objective, certify, paper_path, robustness
from ellipse_planner.gallery import gallery_scenario
from ellipse_planner.paths import time_grid

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results_scaling.json"
FIGURE = HERE.parent / "figures" / "fig_scaling.png"
SIZES = (5, 20, 50, 200, 1000)
P = 40  # paths per objective call
RUNS = 500  # Monte-Carlo runs, as in the paper
ROBUSTNESS_REPEAT = 5  # timed robustness calls per size (median)
ROBUSTNESS_BUDGET = 500_000  # largest runs x obstacles measured in one call (500 x 1000)
CLEARANCE = 0.01  # [length] least distance from the straight path to an obstacle's box radius
STRAIGHT = np.array([2 / 7, 4 / 7, 6 / 7, 2 / 7, 4 / 7, 6 / 7])  # the diagonal, at 7 s


def clear_crowd(n, seed=0):
    """The first ``n`` obstacles of the seeded crowd that keep clear of the straight path."""
    m = n
    while True:
        crowd = gallery_scenario("crowd", n_obstacles=m, rng=seed)
        t = time_grid(crowd.horizon, 0.01)
        robot = paper_path(crowd).positions(STRAIGHT[None], t)[0]  # (T, 2)
        keep = []
        for o in crowd.obstacles:
            xc, yc, _ = o.nominal(t)
            radius = np.sqrt(2.0) * (max(o.a, o.b) + np.hypot(o.h, o.k))
            if np.min(np.hypot(robot[:, 0] - xc, robot[:, 1] - yc)) - radius >= CLEARANCE:
                keep.append(o)
        if len(keep) >= n:
            return replace(crowd, obstacles=tuple(keep[:n]),
                           meta={**crowd.meta, "n_obstacles": n, "drawn": m})
        m = int(m * 1.5) + 8


def _per_call(fn, budget_s=0.2, repeat=15):
    """Median and best per-call time [s] over ``repeat`` timeit rounds of about ``budget_s``."""
    timer = timeit.Timer(fn)
    number, _ = timer.autorange()
    one = timer.timeit(number) / number
    number = max(1, int(budget_s / one))
    times = [t / number for t in timer.repeat(repeat=repeat, number=number)]
    return statistics.median(times), min(times), number


def measure(n, log):
    sc = clear_crowd(n)
    assert len(sc.obstacles) == n
    X = np.random.default_rng(0).uniform(0.0, 1.0, (P, 6))
    t0 = time.perf_counter()
    obj = Objective(sc, cache=False)  # the same X every call: time the computation, not a lookup
    setup = time.perf_counter() - t0
    assert obj.t.size == 701
    obj_median, obj_best, number = _per_call(lambda: obj(X))
    log(f"  objective: {obj_median * 1e3:.3f} ms per call (set-up {setup:.3f} s)")

    cert = certify(sc, STRAIGHT)
    assert cert.certified, f"{n} obstacles: the straight path is not certified ({cert})"
    c_median, c_best, c_number = _per_call(lambda: certify(sc, STRAIGHT), budget_s=0.5,
                                           repeat=5)
    log(f"  certify: {c_median * 1e3:.2f} ms ({cert.evaluations} evaluations)")

    runs = min(RUNS, ROBUSTNESS_BUDGET // n)
    # The time: the median of ROBUSTNESS_REPEAT calls (after one untimed), without tracemalloc,
    # whose bookkeeping slows numpy's allocations; then the peak memory in one traced call.
    rob = robustness(sc, STRAIGHT, runs=runs, rng=0, keep_curves=False)
    times = []
    for _ in range(ROBUSTNESS_REPEAT):
        t0 = time.perf_counter()
        robustness(sc, STRAIGHT, runs=runs, rng=0, keep_curves=False)
        times.append(time.perf_counter() - t0)
    seconds = statistics.median(times)
    tracemalloc.start()
    robustness(sc, STRAIGHT, runs=runs, rng=0, keep_curves=False)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    log(f"  robustness: {runs} runs in {seconds:.2f} s (median of {ROBUSTNESS_REPEAT}; peak "
        f"{peak / 1e9:.2f} GB), {rob.collided_runs} collided")
    return {
        "obstacles": n,
        "obstacles_drawn": sc.meta["drawn"],
        "objective": {"median_ms": obj_median * 1e3, "best_ms": obj_best * 1e3,
                      "calls_per_round": number, "setup_s": setup},
        "certify": {"median_ms": c_median * 1e3, "best_ms": c_best * 1e3,
                    "calls_per_round": c_number, "certified": bool(cert.certified),
                    "evaluations": int(cert.evaluations), "clearance": float(cert.clearance)},
        "robustness": {"runs_measured": runs, "seconds_measured": seconds,
                       "seconds_500": seconds * RUNS / runs, "best_s": min(times),
                       "capped": runs < RUNS,
                       "peak_memory_gb": peak / 1e9, "collided_runs": int(rob.collided_runs),
                       "max_obstacle_function": float(rob.max_obstacle_function)},
    }


def _table(rows):
    lines = ["| obstacles | objective call (40 × 701) | certify | 500-run robustness |",
             "|---|---|---|---|"]
    for r in rows:
        rob = r["robustness"]
        note = f" (est. from {rob['runs_measured']} runs)" if rob["capped"] else ""
        lines.append(f"| {r['obstacles']} | {r['objective']['median_ms']:.2f} ms | "
                     f"{r['certify']['median_ms']:.1f} ms | {rob['seconds_500']:.3f} s{note} |")
    return "\n".join(lines)


def plot(results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ellipse_planner.viz.benchmark_figures import plot_scaling

    ax = plot_scaling(results)
    FIGURE.parent.mkdir(exist_ok=True)
    ax.figure.savefig(FIGURE, dpi=120, bbox_inches="tight")
    plt.close(ax.figure)
    print(f"wrote {FIGURE.relative_to(HERE.parent)}", file=sys.stderr)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot-only", action="store_true",
                        help="redraw the figure from the JSON, measure nothing")
    parser.add_argument("--sizes", default=",".join(map(str, SIZES)),
                        help="obstacle counts (default 5,20,50,200,1000)")
    args = parser.parse_args(argv)
    if args.plot_only:
        plot(json.loads(RESULTS.read_text()))
        return 0

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    load_before = os.getloadavg()
    rows = []
    for n in (int(s) for s in args.sizes.split(",")):
        log(f"{n} obstacles")
        rows.append(measure(n, log))
    load_after = os.getloadavg()
    results = {
        "what": "one objective call (40 paths x 701 samples), one certify of the straight "
                "path, one 500-run robustness study, against n obstacles of the gallery's "
                "crowd (seed 0) that keep clear of the straight path",
        "scenario": {"gallery": "crowd", "seed": 0, "h": 0.005, "k": 0.005,
                     "theta_bound_deg": 10.0, "path_x": STRAIGHT.tolist(),
                     "clearance": CLEARANCE},
        "robustness_cap": f"runs = min(500, {ROBUSTNESS_BUDGET} // obstacles) (the study's "
                          f"memory is bounded by its batches); a capped size reports "
                          f"seconds_500 scaled from runs_measured",
        "rows": rows,
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "cpu_count": os.cpu_count(), "load_before": load_before,
                    "load_after": load_after,
                    "date": time.strftime("%Y-%m-%d")},
    }
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(_table(rows))
    plot(results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
