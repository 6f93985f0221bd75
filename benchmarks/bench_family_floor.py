"""How short can the benchmark's smooth family be on each gallery scene? (issue 19)

Issue 19 asks the smooth planner (``plan --path bspline --order 4 --control-points 7
--free-arrival --v-max 1.5 --objective length``) for a median length at most InformedRRT*'s
at 5 s on every gallery scene.  In the gallery run (``bench_ompl.py --gallery``,
``benchmarks/results_ompl_gallery.json``) ours is longer on the paper's scene and on the crowd
of 50.  This script measures, from that run's own paths, how much of the gap is the planner's
search and how much the family and the certificate's margin: ours and InformedRRT*'s routes
(5 s, and 30 s on the crowds) refined in the family at margins from 0.003 down to 0, and the
same plan with 9 and 12 control points (what and how:
:mod:`ellipse_planner.studies.family_floor`).  It needs no OMPL.

Run: ``.venv/bin/python benchmarks/bench_family_floor.py`` (about 4 min on 2 cores; writes
``benchmarks/results_family_floor.json`` and prints the table, progress on stderr).
``--scenes`` picks scenes, ``--max-iter`` the Newton iterations per weight.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from ellipse_planner.studies.family_floor import (
    BUDGET,
    FAMILY,
    MARGINS,
    MAX_ITER,
    PEER,
    floor_rows,
    more_points_rows,
    summarise,
    table,
)
from ellipse_planner.studies.sampling_planners import load_gallery_results

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _study_run import machine  # noqa: E402

HERE = Path(__file__).resolve().parent
OUT = HERE / "results_family_floor.json"


def main(argv=None):
    gallery = load_gallery_results()
    scenes = list(dict.fromkeys(r["scene"] for r in gallery["runs"]))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", choices=scenes, metavar="SCENE", default=scenes,
                    help="gallery scenes (default: all of " + ", ".join(scenes) + ")")
    ap.add_argument("--max-iter", type=int, default=MAX_ITER,
                    help=f"Newton iterations per weight (default {MAX_ITER})")
    ap.add_argument("--out", type=Path, default=OUT, help=f"JSON written (default {OUT.name})")
    args = ap.parse_args(argv)
    if args.max_iter < 1:
        ap.error(f"--max-iter must be >= 1 (got {args.max_iter})")
    load_before = os.getloadavg()
    began = time.perf_counter()

    def progress(text):
        print(f"[{time.perf_counter() - began:6.1f} s] {text}", file=sys.stderr, flush=True)

    floor, more = [], []
    for scene in args.scenes:
        floor += floor_rows(gallery, scene, max_iter=args.max_iter, progress=progress)
        more += more_points_rows(gallery, scene, progress=progress)
    summary = summarise(gallery, floor, more)
    doc = {"description": __doc__.split("\n")[0], "family": FAMILY, "peer": list(PEER),
           "margins": list(MARGINS), "max_iter": args.max_iter, "budget": BUDGET,
           "summary": summary, "floor": floor, "more_control_points": more,
           "seconds": time.perf_counter() - began, **machine(load_before)}
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(table(summary))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
