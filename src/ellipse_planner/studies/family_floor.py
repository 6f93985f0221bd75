"""How short the gallery benchmark's smooth family can be (issue 19; notebook 06 §2b).

The gallery benchmark (``benchmarks/bench_ompl.py --gallery``) plans with a clamped cubic
B-spline of 7 control points and a free arrival (``bench_ompl.OURS``) against InformedRRT* at
5 s.  ``benchmarks/bench_family_floor.py`` runs the functions here on that run's own paths and
writes ``benchmarks/results_family_floor.json``:

1. **The family near the planners' routes** (:func:`floor_rows`).  For every scene and seed,
   the starts of :data:`STARTS`: our planned path (its parameters from the run), and
   InformedRRT*'s polylines at 5 s and (on the crowds) 30 s fitted to the family
   (:func:`~ellipse_planner.refine.fit_to_samples`).  Each is refined
   (:func:`~ellipse_planner.refine.refine`, the planner's weights) on the boxes grown by each
   margin of :data:`MARGINS` and certified (``Problem.certify``, continuous time).  The margin
   0 still keeps the refinement's ``delta`` (2e-4) off the boxes; a path refined there that
   does not certify is a lower estimate of what the family reaches near that route, not a
   path.
2. **More control points** (:func:`more_points_rows`): the benchmark's plan (``plan(...,
   v_max=1.5, time_budget=5.0)``, its seeds) with :data:`MORE_CONTROL_POINTS` control points.

Local refinement finds a local optimum near its start, so item 1 is what the family reaches
near those routes, not a global bound.  The refined parameters are the same bit for bit on
every machine (the refinement computes in a fixed order); the times are the machine's.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from ..gallery import scenario_from_spec
from ..paths import bspline_path
from ..planner import Problem, plan
from ..refine import fit_to_samples, refine
from .sampling_planners import find_results, gallery_lengths, label, load_results

__all__ = ["BUDGET", "FAMILY", "FLOOR_RESULTS", "MARGINS", "MAX_ITER", "MORE_CONTROL_POINTS",
           "PEER", "STARTS", "floor_rows", "load_family_floor", "more_points_rows",
           "start_label", "summarise", "table"]

#: The study's file (``benchmarks/bench_family_floor.py``).
FLOOR_RESULTS = "results_family_floor.json"
FAMILY = {"order": 4, "control_points": 7, "free_arrival": True}  # bench_ompl.OURS
BUDGET = 5.0  # [s] bench_ompl.OURS_BUDGET: ours' time budget in the gallery run
PEER = ("InformedRRTstar", 5.0)  # the Done-when item's peer: planner, budget [s]
#: The configurations whose paths start the refinement (planner, budget [s]; ours: 0): ours,
#: the peer's, and InformedRRT* at 30 s where the run has it (the crowds).
STARTS = (("ours", 0.0), PEER, ("InformedRRTstar", 30.0))
#: [length] Box growth while refining (0.003: the planner's ``REFINE_MARGIN``).
MARGINS = (0.003, 0.0015, 0.001, 0.0005, 0.0)
MORE_CONTROL_POINTS = (9, 12)
MAX_ITER = 500  # Newton iterations per weight (the planner's seed routes: 200)


def _runs(gallery, scene, planner, budget):
    """``{seed: run}`` of one configuration in the gallery run."""
    return {r["seed"]: r for r in gallery["runs"]
            if (r["scene"], r["planner"], r["budget"]) == (scene, planner, budget)}


def start_label(planner, budget):
    """A start's label in the rows: ``"ours"``, ``"InformedRRTstar 5 s"``."""
    return planner if planner == "ours" else f"{planner} {budget:g} s"


def floor_rows(gallery, scene, margins=MARGINS, max_iter=MAX_ITER, progress=None):
    """Item 1 of the module docstring for one scene: a JSON-able row per seed, start and
    margin.  ``margins`` [length] must be finite and at least 0, ``max_iter`` at least 1, and
    ``scene`` one of the gallery run's."""
    margins = tuple(float(m) for m in margins)
    if not margins or not all(np.isfinite(m) and m >= 0.0 for m in margins):
        raise ValueError(f"margins must be finite and >= 0 (got {margins})")
    if int(max_iter) != max_iter or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1 (got {max_iter!r})")
    scenes = list(dict.fromkeys(r["scene"] for r in gallery["runs"]))
    if scene not in scenes:
        raise ValueError(f"scene {scene!r} is not in the gallery run (it has {scenes})")
    sc = scenario_from_spec(scene)
    family = bspline_path(sc, **FAMILY)
    v_max = gallery["settings"]["v_max"]
    problem = Problem(sc, path=family, v_max=v_max)
    objectives = {m: problem.objective(m) for m in margins}
    by_start = [(start_label(*c), _runs(gallery, scene, *c)) for c in STARTS]
    rows = []
    for seed in sorted(set().union(*(runs for _, runs in by_start))):
        starts = []
        for name, runs in by_start:
            if seed not in runs or not runs[seed]["success"]:
                continue
            x0 = (np.asarray(runs[seed]["x"], dtype=float) if name == "ours" else
                  fit_to_samples(family, np.asarray(runs[seed]["path"]), sc.domain))
            starts.append((name, x0))
        for name, x0 in starts:
            for m in margins:
                began = time.perf_counter()
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", RuntimeWarning)
                    x = refine(objectives[m], x0, v_max=v_max, max_iter=max_iter,
                               warm_max_iter=max_iter)
                cert = problem.certify(x)
                rows.append({"scene": scene, "seed": seed, "start": name, "margin": m,
                             "length": float(family.length(x[None])[0]),
                             "start_length": float(family.length(x0[None])[0]),
                             "certified": bool(cert.certified), "message": cert.message,
                             "converged": not any("no convergence" in str(c.message)
                                                  for c in caught),
                             "seconds": time.perf_counter() - began, "x": x.tolist()})
        if progress:
            progress(f"{scene} seed {seed}: {len(starts)} starts refined")
    return rows


def more_points_rows(gallery, scene, counts=MORE_CONTROL_POINTS, progress=None):
    """Item 2 of the module docstring for one scene: a JSON-able row per count and seed."""
    v_max = gallery["settings"]["v_max"]
    sc = scenario_from_spec(scene)
    rows = []
    for n in counts:
        family = bspline_path(sc, **{**FAMILY, "control_points": n})
        for seed in gallery["settings"]["seeds"]:
            began = time.perf_counter()
            with warnings.catch_warnings(record=True):
                warnings.simplefilter("always", RuntimeWarning)
                res = plan(sc, rng=seed, path=family, v_max=v_max, time_budget=BUDGET)
            rows.append({"scene": scene, "seed": seed, "control_points": n,
                         "seconds": time.perf_counter() - began,
                         "certified": bool(res.certified), "fallback": bool(res.fallback),
                         "length": float(res.path_length)})
            if progress:
                progress(f"{scene}, {n} control points, seed {seed}: "
                         f"{rows[-1]['seconds']:.2f} s")
    return rows


def _median(values):
    values = list(values)
    return float(np.median(values)) if values else float("nan")


def _shortest(rows):
    """``{seed: the shortest length}`` over ``rows``."""
    out = {}
    for r in rows:
        out[r["seed"]] = min(out.get(r["seed"], np.inf), r["length"])
    return out


def summarise(gallery, floor, more):
    """Per scene: the peer's and ours' medians in the gallery run (the peer's over every path
    it found, and over the certified ones), the family's median near the routes per margin
    (``floor_<m>``: each seed's shortest over its starts; certified only, except the margin
    0's lower estimate over all; ``certified_<m>``: the seeds with a certified path there) and
    at any margin (``floor_certified``: each seed's shortest certified path;
    ``best_certified``: the shortest of all), and the plans with more control points."""
    found = {(r["scene"], r["planner"], r["budget"]): r["median_length"]
             for r in gallery["summary"]}
    out = []
    for scene in dict.fromkeys(r["scene"] for r in floor):
        certified = gallery_lengths(gallery, scene)
        row = {"scene": scene, "peer_median": found[(scene, *PEER)],
               "peer_certified_median": _median(certified[label(dict(
                   planner=PEER[0], budget=PEER[1]))]),
               "ours_median": _median(certified[label(dict(planner="ours", budget=0.0))])}
        rows = [r for r in floor if r["scene"] == scene]
        row["seeds"] = len({r["seed"] for r in rows})
        shortest = _shortest(r for r in rows if r["certified"])
        row["floor_certified"] = _median(shortest.values())
        row["floor_certified_seeds"] = len(shortest)
        row["best_certified"] = min(shortest.values(), default=float("nan"))
        for m in sorted({r["margin"] for r in rows}, reverse=True):
            at_m = [r for r in rows if r["margin"] == m]
            row[f"floor_{m:g}"] = _median(_shortest(
                r for r in at_m if r["certified"] or m == 0.0).values())
            row[f"certified_{m:g}"] = len(_shortest(r for r in at_m if r["certified"]))
        for n in sorted({r["control_points"] for r in more if r["scene"] == scene}):
            mine = [r for r in more if r["scene"] == scene and r["control_points"] == n]
            row[f"cp{n}_median"] = _median(r["length"] for r in mine if r["certified"])
            row[f"cp{n}_certified"] = sum(r["certified"] for r in mine)
            row[f"cp{n}_median_seconds"] = _median(r["seconds"] for r in mine)
            row[f"cp{n}_max_seconds"] = max(r["seconds"] for r in mine)
            row[f"cp{n}_fallbacks"] = sum(r["fallback"] for r in mine)
        out.append(row)
    return out


def table(summary, margins=MARGINS, counts=MORE_CONTROL_POINTS):
    """The summary (of a run at ``margins`` and ``counts``) as a Markdown table (the
    README's, ``benchmarks/README.md``'s and notebook 06's)."""
    margins = sorted(margins, reverse=True)
    head = (["scene", "InformedRRT\\* 5 s (certified)", "ours (gallery run)"]
            + [f"margin {m:g}" for m in margins if m > 0]
            + ["any margin: median, best"]
            + (["margin 0 (certified or not)"] if 0.0 in margins else [])
            + [f"{n} control points: median, certified, median / worst time [s]"
               for n in counts])
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for r in summary:
        n_seeds = r["seeds"]
        cells = [r["scene"], f"{r['peer_median']:.4f} ({r['peer_certified_median']:.4f})",
                 f"{r['ours_median']:.4f}"]
        cells += [f"{r[f'floor_{m:g}']:.4f} ({r[f'certified_{m:g}']}/{n_seeds})"
                  for m in margins if m > 0]
        cells.append(f"{r['floor_certified']:.5f}, {r['best_certified']:.5f}")
        if 0.0 in margins:
            cells.append(f"{r['floor_0']:.5f}")
        cells += [f"{r[f'cp{n}_median']:.4f}, {r[f'cp{n}_certified']}/{n_seeds}, "
                  f"{r[f'cp{n}_median_seconds']:.2f} / {r[f'cp{n}_max_seconds']:.2f}"
                  for n in counts]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def load_family_floor(path=None):
    """The study's JSON (``benchmarks/results_family_floor.json``) as a dict: ``summary``
    (:func:`summarise`), ``floor`` (:func:`floor_rows`), ``more_control_points``
    (:func:`more_points_rows`) and the run's settings and machine."""
    return load_results(find_results(FLOOR_RESULTS) if path is None else path)
