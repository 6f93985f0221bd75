"""How good the crowd's prediction is: ADE/FDE and calibration, leave one scene out.

The ETH/UCY protocol (:mod:`ellipse_planner.prediction`): observe 8 frames (3.2 s), predict 12
(4.8 s), every window of 20 consecutive frames of a person; ADE is the mean displacement over
the 12 predicted frames, FDE the last one, in metres.  The filter's noise is fitted on the four
other scenes (leave one scene out).  Beside it, the literature's plain constant-velocity model
(the last step's velocity, held) on the same windows, and the figures Schöller et al. (RA-L
2020) report for that model over the five ETH/UCY test splits, 0.39 / 0.83 m.  (Their "Univ"
is students001 + students003; only students001 is vendored here, and their evaluation also
scores shorter windows, so the averages are not the same set of windows.)

Calibration: the share of true future positions inside the predicted box ``mean +- z sigma``
(both axes), per look-ahead 0.4 ... 4.8 s and per scene, against its nominal probability
``(2 Phi(z) - 1)^2``, for z = 2 (the crowd loop's default) and z = 2.236 (nominal 0.95).

Run: ``.venv/bin/python benchmarks/bench_prediction.py`` (a few seconds; writes
``benchmarks/results_prediction.json`` and prints the tables).
"""

from __future__ import annotations

import json
from pathlib import Path

from ellipse_planner.prediction import leave_one_scene_out

HERE = Path(__file__).resolve().parent
LITERATURE_CV = {"ade": 0.39, "fde": 0.83,
                 "source": "Schöller, Aravantinos, Lay, Knoll, RA-L 2020 (corrected averages in "
                           "the README of cschoeller/constant_velocity_pedestrian_motion)"}
Z_VALUES = (2.0, 2.236)


def main():
    out = {"protocol": {"observed_frames": 8, "predicted_frames": 12, "frame_seconds": 0.4},
           "literature_constant_velocity": LITERATURE_CV, "scenes": {}}
    for z in Z_VALUES:
        for s in leave_one_scene_out(z=z):
            row = out["scenes"].setdefault(s.scene, {
                "noise": {"q": s.noise.q, "r": s.noise.r},
                "kalman": {"ade": s.kalman.ade, "fde": s.kalman.fde},
                "constant_velocity": {"ade": s.last_step.ade, "fde": s.last_step.fde},
                "windows": s.kalman.windows, "calibration": {}})
            row["calibration"][f"{z:g}"] = {
                "lookahead": [round(float(t), 6) for t in s.calibration.lookahead],
                "coverage": [float(c) for c in s.calibration.coverage],
                "nominal": s.calibration.nominal}
    scenes = out["scenes"]
    mean = {m: {k: sum(v[m][k] for v in scenes.values()) / len(scenes) for k in ("ade", "fde")}
            for m in ("kalman", "constant_velocity")}
    out["mean"] = mean
    (HERE / "results_prediction.json").write_text(json.dumps(out, indent=1) + "\n")
    print("| scene | windows | Kalman ADE / FDE [m] | constant velocity ADE / FDE [m] |")
    print("|---|---|---|---|")
    for name, v in scenes.items():
        print(f"| {name} | {v['windows']} | {v['kalman']['ade']:.3f} / {v['kalman']['fde']:.3f} "
              f"| {v['constant_velocity']['ade']:.3f} / {v['constant_velocity']['fde']:.3f} |")
    print(f"| mean | | {mean['kalman']['ade']:.3f} / {mean['kalman']['fde']:.3f} | "
          f"{mean['constant_velocity']['ade']:.3f} / {mean['constant_velocity']['fde']:.3f} "
          f"(literature {LITERATURE_CV['ade']} / {LITERATURE_CV['fde']}) |")
    for z in Z_VALUES:
        first = next(iter(scenes.values()))["calibration"][f"{z:g}"]
        print(f"\ncoverage of the z = {z:g} box (nominal {first['nominal']:.3f}) per "
              f"look-ahead [s]:")
        print("| scene | " + " | ".join(f"{t:g}" for t in first["lookahead"]) + " |")
        print("|---|" + "---|" * len(first["lookahead"]))
        for name, v in scenes.items():
            c = v["calibration"][f"{z:g}"]["coverage"]
            print(f"| {name} | " + " | ".join(f"{x:.3f}" for x in c) + " |")


if __name__ == "__main__":
    main()
