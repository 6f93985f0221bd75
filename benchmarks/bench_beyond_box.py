"""Notebook 05's three heavy studies, run here so that the notebook (and ``make test``) reads them.

1. **Over-coverage over time** (notebook 05 §1): the area of the exact uncertain set and of
   each safe set (box, hull, exact) for the paper's five obstacles at 141 times on [0, 7] s
   (:func:`~ellipse_planner.studies.beyond_the_box.area_over_time`, 128 directions, rtol
   1e-3, the accuracy notebook 02 validates).
2. **The safe-set study** (notebook 05 §2): the paper's scenario planned against the box,
   the hull and the exact set, seeds 0-9, the best certified of 4 GA starts per plan (1 for
   the exact set; :data:`~ellipse_planner.studies.beyond_the_box.STUDY_SETTINGS`), every
   plan's fitness, path length, parameters and start fitnesses.
3. **The trade-off as the uncertainty grows** (notebook 05 §4): every obstacle's
   ``(h, k, theta_bound)`` times 0.5, 1, 1.5 and 2; box against hull, seeds 0-9, 4 GA starts
   per plan (:func:`~ellipse_planner.studies.beyond_the_box.tradeoff`), every seed's fitness
   and path length; factor 1 is the study's box and hull plans, not planned twice.

All depend only on their inputs and seeds (not on the worker count): the notebook recomputes
three of the times and two seeds of the study live and checks them against this file to the
bit, and ``tests/test_claims.py`` replans other plans, so a stale file fails ``make test``.

Run: ``.venv/bin/python benchmarks/bench_beyond_box.py [--workers N]`` (writes
``benchmarks/results_beyond_box.json``; about 1.5 min on 2 workers).
"""

from __future__ import annotations

import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from ellipse_planner import SAFE_SETS, paper_scenario
from ellipse_planner.studies.beyond_the_box import (
    AREA_SETTINGS,
    STUDY_SETTINGS,
    TRADEOFF_SETTINGS,
    StudyRecord,
    area_over_time,
    safe_set_study,
    tradeoff,
)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _study_run import machine, workers_from  # noqa: E402

HERE = Path(__file__).resolve().parent
OUT = HERE / "results_beyond_box.json"


class _Count:
    """Progress on stderr: one line per 10 % of the tasks."""

    def __init__(self, total, what):
        self.total, self.what, self.done, self.t0, self.shown = total, what, 0, time.time(), -1

    def update(self, n=1):
        self.done += n
        tenth = 10 * self.done // max(self.total, 1)
        if tenth != self.shown:
            self.shown = tenth
            print(f"  {self.what}: {self.done}/{self.total} in {time.time() - self.t0:.0f} s",
                  file=sys.stderr, flush=True)


def _floats(a):
    """A nested list with +inf (an uncertified run) as None, for strict JSON."""
    return [None if not np.isfinite(v) else float(v) for v in np.ravel(a)] if np.ndim(a) == 1 \
        else [_floats(row) for row in a]


def main(argv=None):
    workers = workers_from(__doc__, argv)
    sc = paper_scenario()
    load_before = os.getloadavg()
    t0 = time.time()
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as ex:
        t = np.linspace(0.0, AREA_SETTINGS["t_end"], AREA_SETTINGS["n_times"])
        print(f"areas of {len(sc.obstacles)} obstacles at {t.size} times", file=sys.stderr)
        areas = area_over_time(sc, t, SAFE_SETS, n_psi=AREA_SETTINGS["n_psi"],
                               rtol=AREA_SETTINGS["rtol"], executor=ex,
                               progress=_Count(len(sc.obstacles), "obstacles"))
        t_areas = time.time() - t0
        seeds, starts = range(STUDY_SETTINGS["seeds"]), STUDY_SETTINGS["n_starts"]
        print(f"safe-set study: {len(seeds)} seeds x {len(starts)} safe sets "
              f"({', '.join(f'{s} {n} GA starts' for s, n in starts.items())})", file=sys.stderr)
        count = _Count(len(seeds) * len(starts), "plans")
        study = {}
        for s, n in starts.items():
            study.update(safe_set_study(sc, seeds, (s,), executor=ex, progress=count,
                                        n_starts=n))
        study = {s: [StudyRecord.of(seed, r) for seed, r in zip(seeds, runs, strict=True)]
                 for s, runs in study.items()}
        t_study = time.time() - t0 - t_areas
        f, seeds = TRADEOFF_SETTINGS["factors"], range(TRADEOFF_SETTINGS["seeds"])
        sets = TRADEOFF_SETTINGS["safe_sets"]
        print(f"trade-off: {len(f)} factors x {len(seeds)} seeds x {len(sets)} safe sets, "
              f"{TRADEOFF_SETTINGS['n_starts']} GA starts each", file=sys.stderr)
        if 1.0 in f and list(seeds) == list(range(STUDY_SETTINGS["seeds"])) and all(
                starts[s] == TRADEOFF_SETTINGS["n_starts"] for s in sets):
            known = {1.0: {s: study[s] for s in sets}}  # the same plans: not twice
        else:
            known = {}
        tr = tradeoff(sc, f, seeds, sets, executor=ex, n_starts=TRADEOFF_SETTINGS["n_starts"],
                      known=known,
                      progress=_Count((len(f) - len(known)) * len(seeds) * len(sets), "plans"))
    seconds = time.time() - t0
    out = {"benchmark": "notebook 05: safe-set areas over time and the uncertainty trade-off",
           "areas": {"settings": AREA_SETTINGS, "t": t.tolist(),
                     "obstacles": [o.name for o in sc.obstacles],
                     **{k: v.tolist() for k, v in areas.items()}},
           "study": {"settings": STUDY_SETTINGS,
                     "runs": {s: [r.row() for r in runs] for s, runs in study.items()}},
           "tradeoff": {"settings": {**TRADEOFF_SETTINGS, "factors": list(f)},
                        "fun": {s: _floats(tr["fun"][s]) for s in sets},
                        "path_length": {s: _floats(tr["path_length"][s]) for s in sets}},
           "seconds": {"areas": t_areas, "study": t_study, "total": seconds}, "workers": workers,
           **machine(load_before)}
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {OUT.relative_to(HERE.parent)} in {seconds:.0f} s "
          f"(areas {t_areas:.0f} s, study {t_study:.0f} s, {workers} workers)")


if __name__ == "__main__":
    main()
