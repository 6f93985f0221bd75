"""Through a real crowd: the planners of issue 22 on the same recorded episodes, in one run.

What is compared: :func:`ellipse_planner.crowd.simulate_crowd` on ``--episodes`` episodes
(default 20) of each of the five vendored ETH/UCY scenes (``episodes(scene, n, seed=0)``: a
busy moment, start and goal 8-14 m apart through the main flow), for every planner named by
``--planners`` (default: every one registered, the peers of
:mod:`ellipse_planner.crowd_peers` included when that module and its libraries are there):

- ``ours``: smooth paths certified against the growing predicted boxes;
- ``constant``: the same against constant boxes, the uncertainty of a 1 s look-ahead;
- ``nominal``: the same against the predicted body ellipses, no uncertainty;
- ``ompl``, ``social-force``: the peers, when installed (the ``bench`` extra).

Every planner gets the same episodes, the same observations, the same filter (noise fitted
leave one scene out) and the same score (continuous-time collisions with the recorded
people, moving or stopped; success within the time limit; planning time per step).  The
settings are simulate_crowd's defaults unless given: replanning every 0.4 s, a 1.6 s
look-ahead (``--horizon``; the committed run at 2.4 s is ``results_crowd_h2.4.json``),
v_max 1.2 m/s, robot radius 0.3 m, z = 2.

Runs go to ``results_crowd.jsonl`` as they finish, one JSON object per (scene, planner,
episode), without the trajectory; a rerun skips the ones already there (resumable).  The
summary per scene and planner goes to ``results_crowd.json`` and stdout.  Planning times are
wall-clock on this machine, measured while the other worker runs (2 workers by default): the
load is recorded.

Run: ``.venv/bin/python benchmarks/bench_crowd.py`` (``--episodes 2`` for a smoke test).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from ellipse_planner import crowd
from ellipse_planner.tracks import SCENES

try:  # the peers register themselves (OMPL, social force), when present
    import ellipse_planner.crowd_peers  # noqa: F401
except ImportError:  # pragma: no cover - the module or its libraries are missing
    pass

HERE = Path(__file__).resolve().parent
KEYS = ("success", "time_to_goal", "path_length", "min_clearance", "collisions_moving",
        "collisions_stopped", "plan_seconds_median", "plan_seconds_max", "deadline_met",
        "cycles", "fallbacks", "start", "goal", "t_start", "time_limit")


def _run(scene, index, planner, settings):
    """One episode in a worker: its row (no trajectory)."""
    import warnings

    warnings.simplefilter("ignore", RuntimeWarning)
    ep = crowd.episodes(scene, index + 1, seed=0)[index]
    t0 = time.perf_counter()
    res = crowd.simulate_crowd(scene, ep, planner, rng=index, **settings)
    d = res.to_dict()
    row = {"scene": scene, "planner": planner, "episode": index,
           **{k: d[k] for k in KEYS}, "seconds": time.perf_counter() - t0,
           "plan_seconds": [round(s, 5) for s in res.plan_seconds]}
    return row


def _metrics(rs, replan_every):
    """The metrics SocNavBench reports, over the episodes ``rs``."""
    steps = np.concatenate([r["plan_seconds"] for r in rs]) if rs else np.zeros(0)
    done = [r for r in rs if r["success"]]
    return {
        "episodes": len(rs),
        "success": sum(r["success"] for r in rs) / len(rs),
        "episodes_with_moving_collision": sum(r["collisions_moving"] > 0 for r in rs),
        "collisions_moving": sum(r["collisions_moving"] for r in rs),
        "collisions_stopped": sum(r["collisions_stopped"] for r in rs),
        "min_clearance_median": float(np.median([r["min_clearance"] for r in rs])),
        "time_to_goal_median": (float(np.median([r["time_to_goal"] for r in done]))
                                if done else None),
        "path_length_median": (float(np.median([r["path_length"] for r in done]))
                               if done else None),
        "plan_seconds_median": float(np.median(steps)) if steps.size else None,
        "plan_seconds_max": float(np.max(steps)) if steps.size else None,
        "deadline_met": float(np.mean(steps <= replan_every)) if steps.size else None,
        "fallbacks": {k: sum(r["fallbacks"].get(k, 0) for r in rs) for k in crowd.FALLBACKS},
        "steps": int(steps.size),
        "missed": [[r["scene"], r["episode"]] for r in rs if not r["success"]],
    }


def summarise(rows, replan_every):
    """Per (scene, planner): the metrics SocNavBench reports, over the episodes."""
    out = {}
    for key in sorted({(r["scene"], r["planner"]) for r in rows}):
        rs = [r for r in rows if (r["scene"], r["planner"]) == key]
        out[f"{key[0]}/{key[1]}"] = {"scene": key[0], "planner": key[1],
                                     **_metrics(rs, replan_every)}
    return out


def overall(rows, replan_every, planners=None):
    """Per planner (in the order of ``planners``), over every scene's episodes."""
    planners = planners or list(dict.fromkeys(r["planner"] for r in rows))
    planners = [p for p in planners if any(r["planner"] == p for r in rows)]
    return {p: _metrics([r for r in rows if r["planner"] == p], replan_every)
            for p in planners}


def table(summary):
    head = ("| scene | planner | success | episodes with a collision while moving | "
            "collisions moving / stopped | median clearance [m] | median time to goal [s] | "
            "median path [m] | plan time median / max [s] | deadline met |")
    lines = [head, "|" + "---|" * 10]
    for s in summary.values():
        def f(v, fmt):
            return "–" if v is None else format(v, fmt)
        lines.append(
            f"| {s['scene']} | {s['planner']} | {s['success']:.0%} ({s['episodes']}) | "
            f"{s['episodes_with_moving_collision']} | {s['collisions_moving']} / "
            f"{s['collisions_stopped']} | {s['min_clearance_median']:.2f} | "
            f"{f(s['time_to_goal_median'], '.1f')} | {f(s['path_length_median'], '.1f')} | "
            f"{f(s['plan_seconds_median'], '.3f')} / {f(s['plan_seconds_max'], '.2f')} | "
            f"{f(s['deadline_met'], '.1%')} |")
    return "\n".join(lines)


def overall_table(ov):
    lines = ["| planner | success | episodes with a collision while moving | collisions moving / "
             "stopped | median time to goal [s] | plan time median / max [s] | deadline met |",
             "|" + "---|" * 7]
    for p, m in ov.items():
        ttg = "–" if m["time_to_goal_median"] is None else f"{m['time_to_goal_median']:.1f}"
        lines.append(f"| {p} | {m['success']:.0%} ({round(m['success'] * m['episodes'])}/"
                     f"{m['episodes']}) | {m['episodes_with_moving_collision']} | "
                     f"{m['collisions_moving']} / {m['collisions_stopped']} | {ttg} | "
                     f"{m['plan_seconds_median']:.3f} / {m['plan_seconds_max']:.2f} | "
                     f"{m['deadline_met']:.1%} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--planners", default=",".join(crowd.CROWD_PLANNERS))
    ap.add_argument("--horizon", type=float, default=crowd.DEFAULT_HORIZON)
    ap.add_argument("--replan-every", type=float, default=0.4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(HERE / "results_crowd.json"))
    args = ap.parse_args(argv)
    scenes, planners = args.scenes.split(","), args.planners.split(",")
    for p in planners:
        if p not in crowd.CROWD_PLANNERS:
            ap.error(f"unknown planner {p!r} (registered: {', '.join(crowd.CROWD_PLANNERS)})")
    settings = {"horizon": args.horizon, "replan_every": args.replan_every}
    out = Path(args.out)
    log = out.with_suffix(".jsonl")
    rows = [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []
    done = {(r["scene"], r["planner"], r["episode"]) for r in rows}
    # interleaved: episode by episode, every planner in turn, so that load hits them alike
    todo = [(s, i, p) for s in scenes for i in range(args.episodes) for p in planners
            if (s, p, i) not in done]
    load = [os.getloadavg()]
    t0 = time.perf_counter()
    with cf.ProcessPoolExecutor(args.workers) as pool, log.open("a") as fh:
        futures = {pool.submit(_run, s, i, p, settings): (s, i, p) for s, i, p in todo}
        for n, fut in enumerate(cf.as_completed(futures), 1):
            row = fut.result()
            rows.append(row)
            fh.write(json.dumps(row) + "\n")
            fh.flush()
            print(f"[{n}/{len(todo)}] {row['scene']} {row['planner']} episode "
                  f"{row['episode']}: success {row['success']}, moving collisions "
                  f"{row['collisions_moving']}, step median {row['plan_seconds_median']:.3f} s "
                  f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    load.append(os.getloadavg())
    rows = [r for r in rows if r["scene"] in scenes and r["planner"] in planners
            and r["episode"] < args.episodes]
    summary = summarise(rows, args.replan_every)
    out.write_text(json.dumps({
        "settings": {**settings, "episodes": args.episodes, "scenes": scenes,
                     "planners": planners, "workers": args.workers,
                     "v_max": 1.2, "robot_radius": 0.3, "z": 2.0},
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                    "load_before_after": load},
        "episode_seconds": sum(r["seconds"] for r in rows),
        "summary": summary,
        "overall": overall(rows, args.replan_every, planners)}, indent=1) + "\n")
    print(table(summary))
    print()
    print(overall_table(overall(rows, args.replan_every, planners)))


if __name__ == "__main__":
    main()
