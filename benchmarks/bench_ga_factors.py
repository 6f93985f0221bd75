"""Notebook 03's factor study, run here so that the notebook (and ``make test``) reads it.

One factor at a time around the paper's GA settings (population 40, MATLAB's defaults):
every level of :data:`~ellipse_planner.studies.ga_tuning.FACTORS`, the paper's included,
seeds 0-19 each (:data:`~ellipse_planner.studies.ga_tuning.FACTOR_SEEDS`), every run
``plan(paper_scenario(), rng=seed, population_size=40, **{factor: level})`` in mode
``"certified"``.  Then the batches that notebook 03's later sections compare: the
combination of each factor's best level (picked by the notebook's rule,
:func:`~ellipse_planner.studies.ga_tuning.pick_best`) on seeds 0-19, the paper's settings
and :data:`~ellipse_planner.studies.ga_tuning.TUNED_GA_OPTIONS` on the held-out seeds
100-119 (:data:`~ellipse_planner.studies.ga_tuning.FRESH_SEEDS`), and scipy's differential
evolution (``minimizer="de"``) on seeds 0-19 at the paper level's median evaluation count;
the paper level's generation-by-generation histories (section 1) and the paper's settings in
mode ``"paper"`` on seeds 0-19 with their depths into the boxes and, where the sampled check
lets a path through, its proved distance to the exact uncertain sets (section 4).
Each run depends only on its seed, not on the worker count; notebook 03 recomputes two seeds
of the paper's level, four of one other level, two of each batch and of the paper mode (one
let-through distance) live and stops if this file disagrees, and ``tests/test_tuning.py``
replans other runs, so a stale file fails ``make test``.  The runs' times are this machine's,
two workers sharing two cores.

Run: ``.venv/bin/python benchmarks/bench_ga_factors.py [--workers N]`` (writes
``benchmarks/results_ga_factors.json``; 35-55 s on 2 workers, with the machine's speed).
"""

from __future__ import annotations

import inspect
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from ellipse_planner import Objective, ga, paper_scenario
from ellipse_planner.studies.ga_tuning import (
    FACTOR_SEEDS,
    FACTORS,
    FRESH_SEEDS,
    PAPER_GA_OPTIONS,
    PAPER_LEVELS,
    TUNED_GA_OPTIONS,
    ConvergenceRecord,
    PaperModeRecord,
    RunRecord,
    pick_best,
    run_seeds,
    summarise,
    worst_case_distance,
)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _study_run import machine, workers_from  # noqa: E402

HERE = Path(__file__).resolve().parent
DEFAULTS = {k: p.default for k, p in inspect.signature(ga.minimize).parameters.items()
            if p.default is not inspect.Parameter.empty}
OUT = HERE / "results_ga_factors.json"


def main(argv=None):
    workers = workers_from(__doc__, argv)
    sc = paper_scenario()
    load_before = os.getloadavg()
    t0 = time.time()
    runs, done, by_level = [], {}, {}
    levels = [(f, lv) for f, lvs in FACTORS.items() for lv in lvs]
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as ex:
        for i, (factor, level) in enumerate(levels):
            options = {**PAPER_GA_OPTIONS, factor: level}
            # the paper's level of every factor is one batch of runs: options at ga.minimize's
            # defaults do not tell batches apart
            key = tuple(sorted((k, v) for k, v in options.items() if v != DEFAULTS.get(k)))
            if key not in done:
                done[key] = run_seeds(sc, FACTOR_SEEDS, executor=ex, **options)
            by_level[factor, level] = done[key]
            for seed, r in zip(FACTOR_SEEDS, done[key], strict=True):
                runs.append({"factor": factor, "level": level,
                             **RunRecord.of(seed, r)._asdict()})
            print(f"  [{i + 1}/{len(levels)}] {factor} = {level}: "
                  f"{time.time() - t0:.0f} s", file=sys.stderr, flush=True)
        study_seconds = time.time() - t0
        first = next(iter(FACTORS))
        paper_runs = by_level[first, PAPER_LEVELS[first]]  # every factor's paper level
        budget = int(summarise(paper_runs).median_nfev)
        batches = {"paper fresh": (PAPER_GA_OPTIONS, FRESH_SEEDS),
                   "tuned fresh": (TUNED_GA_OPTIONS, FRESH_SEEDS),
                   "de": ({"minimizer": "de", "max_nfev": budget}, FACTOR_SEEDS)}
        # notebook 03's pick (ga_tuning.pick_best): the best level of each factor, and their
        # combination when more than one differs from the paper's
        best = {f: pick_best({lv: summarise(by_level[f, lv]) for lv in levels})
                for f, levels in FACTORS.items()}
        changes = {f: lv for f, lv in best.items() if lv != PAPER_LEVELS[f]}
        if len(changes) > 1:
            batches["combination"] = ({**PAPER_GA_OPTIONS, **changes}, FACTOR_SEEDS)
        # Section 1's convergence curves (the paper's level, with its histories) and section
        # 4's paper mode (the same settings, no margin, no repair), with how deep each path
        # goes into a box and, for the ones the sampled check lets through, the proved
        # distance to the exact uncertain sets.
        convergence = [ConvergenceRecord.of(seed, r).row()
                       for seed, r in zip(FACTOR_SEEDS, paper_runs, strict=True)]
        fine = Objective(sc, dt=1e-4)
        paper_mode = [PaperModeRecord.of(sc, seed, r, fine=fine) for seed, r in zip(
            FACTOR_SEEDS, run_seeds(sc, FACTOR_SEEDS, executor=ex, mode="paper",
                                    **PAPER_GA_OPTIONS), strict=True)]
        futures = [ex.submit(worst_case_distance, sc, r.x) if r.let_through else None
                   for r in paper_mode]
        paper_mode = [(r if f is None else r._replace(worst=f.result())).row()
                      for r, f in zip(paper_mode, futures, strict=True)]
        print(f"  paper mode: {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
        kept = {}
        for name, (options, seeds) in batches.items():
            got = run_seeds(sc, seeds, executor=ex, **options)
            kept[name] = {"options": options, "seeds": [seeds.start, seeds.stop - 1],
                          "runs": [RunRecord.of(seed, r)._asdict()
                                   for seed, r in zip(seeds, got, strict=True)]}
            print(f"  {name}: {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
    seconds = time.time() - t0
    out = {"benchmark": "notebook 03: the GA's settings, one factor at a time",
           "seeds": [FACTOR_SEEDS.start, FACTOR_SEEDS.stop - 1], "base": PAPER_GA_OPTIONS,
           "factors": {f: list(lv) for f, lv in FACTORS.items()}, "runs": runs,
           "batches": kept, "convergence": convergence, "paper_mode": paper_mode,
           "seconds": seconds, "study_seconds": study_seconds, "workers": workers,
           **machine(load_before)}
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {OUT.relative_to(HERE.parent)}: {len(runs)} rows ({len(done)} batches of "
          f"{len(FACTOR_SEEDS)} runs) in {seconds:.0f} s on {workers} workers")


if __name__ == "__main__":
    main()
