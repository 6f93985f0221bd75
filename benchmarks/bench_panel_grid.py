"""Notebook 06's smooth-path panel at every setting it offers (issue 23, item 3).

The panel (:func:`ellipse_planner.viz.panels.smooth_path_panel`) plans the paper's scenario
with a clamped B-spline of ``order`` in :data:`~ellipse_planner.viz.panels.ORDER_RANGE` and
``control_points`` in :data:`~ellipse_planner.viz.panels.CONTROL_POINTS_RANGE` (raised to the
order where it is below), a free arrival and the length as the cost, at its defaults
``v_max`` = 1.5 and seed 0.  Here every one of those settings is planned as the panel plans it
(``plan(paper_scenario(), rng=0, path=bspline_path(sc, order=..., control_points=...),
v_max=1.5)``), one after the other in this process, and the script records for each its time,
whether it is certified, whether the GA fallback ran, its length and the seed route chosen.
The panel's text promises about half a second; the issue asks for at most 2 s on this machine
through the smooth pipeline, or a panel that says it fell back.  Times are this machine's;
the paths are the same on every machine.

Run: ``.venv/bin/python benchmarks/bench_panel_grid.py`` (about 20 s; writes
``benchmarks/results_panel_grid.json`` and prints the table).
"""

from __future__ import annotations

import json
import os
import sys
import time
import warnings
from pathlib import Path

from ellipse_planner import paper_scenario, plan
from ellipse_planner.paths import bspline_path
from ellipse_planner.viz.panels import CONTROL_POINTS_RANGE, ORDER_RANGE

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _study_run import machine  # noqa: E402

HERE = Path(__file__).resolve().parent
OUT = HERE / "results_panel_grid.json"
V_MAX, SEED = 1.5, 0  # the panel's defaults


def settings():
    """Every ``(order, control_points)`` the panel offers, in its slider order."""
    return [(order, n) for order in range(ORDER_RANGE[0], ORDER_RANGE[1] + 1)
            for n in range(CONTROL_POINTS_RANGE[0], CONTROL_POINTS_RANGE[1] + 1)]


def run_one(sc, order, control_points):
    """One panel setting, planned as the panel plans it: a JSON-able row."""
    family = bspline_path(sc, order=order, control_points=max(control_points, order))
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        res = plan(sc, rng=SEED, path=family, v_max=V_MAX)
    seconds = time.perf_counter() - t0
    chosen = [e["route"] for e in res.seed_routes if e.get("chosen")]
    return {"order": order, "control_points": control_points, "seconds": seconds,
            "certified": bool(res.certified), "fallback": bool(res.fallback),
            "path_length": float(res.path_length), "speed_bound": float(res.speed_bound),
            "route": chosen[0] if chosen else None, "warnings": len(caught)}


def table(rows):
    """The rows as a markdown table: time [s] per order (rows) and control points (columns),
    a dagger where the GA fallback ran."""
    cps = sorted({r["control_points"] for r in rows})
    orders = sorted({r["order"] for r in rows})
    cell = {(r["order"], r["control_points"]): r for r in rows}
    lines = ["| order \\ control points | " + " | ".join(map(str, cps)) + " |",
             "|---|" + "---:|" * len(cps)]
    for o in orders:
        lines.append(f"| {o} | " + " | ".join(
            f"{cell[o, n]['seconds']:.2f}" + (" †" if cell[o, n]["fallback"] else "")
            for n in cps) + " |")
    return "\n".join(lines)


def main():
    sc = paper_scenario()
    load_before = os.getloadavg()
    rows = []
    for i, (order, n) in enumerate(settings()):
        rows.append(run_one(sc, order, n))
        r = rows[-1]
        print(f"  [{i + 1}/{len(settings())}] order {order}, {n} control points: "
              f"{r['seconds']:.2f} s, length {r['path_length']:.4f}"
              + (", GA fallback" if r["fallback"] else ""), file=sys.stderr, flush=True)
    out = {"benchmark": "notebook 06's smooth-path panel at every setting it offers",
           "scenario": "paper", "v_max": V_MAX, "seed": SEED, "rows": rows,
           **machine(load_before)}
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    slow = [r for r in rows if r["seconds"] > 2.0]
    worst = max(rows, key=lambda r: r["seconds"])
    print(table(rows))
    print(f"{len(rows)} settings: {sum(r['certified'] for r in rows)} certified, "
          f"{sum(r['fallback'] for r in rows)} GA fallbacks, {len(slow)} over 2 s; slowest "
          f"{worst['seconds']:.2f} s (order {worst['order']}, {worst['control_points']} "
          f"control points); wrote {OUT.relative_to(HERE.parent)}")


if __name__ == "__main__":
    main()
