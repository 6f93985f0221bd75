"""Speed of one evaluation of the paper objective, ours against a plain numpy reference.

What is timed: one call ``Objective(paper_scenario(), dt=0.01, cache=False)(X)`` (the CF
cache off: the same ``X`` is evaluated again and again) for a population ``X`` of 40 paths
(701 time samples, 5 obstacles), the paper's fitness ``PL + CF + ||x||`` (§4).
Two populations:

- ``random``: uniform in ``[0, 1)^6``, as the GA's first generation;
- ``converged``: a Gaussian cloud (sigma 0.01, clipped to the bounds) around a good
  certified path, ``plan(paper_scenario(), rng=0).x``, as the GA's last generations, where
  every path grazes the boxes.

Side by side, in the same run, a straightforward reference written here
(:class:`Reference`): per call, scipy ``BSpline`` evaluation of all paths, the full
``(P, O, T)`` box-frame transform, maximum over the obstacles, count of samples with
``f > 0``, path length from the sampled polyline, plus the norm of ``x``.  The boxes do not
depend on the path, so the reference, like ours, computes them once.  Before timing, the
reference is checked to give the same fitness as :class:`~ellipse_planner.Objective` on both
populations (CF exactly, the total to rounding).

Timing: ``timeit.repeat`` (garbage collection off, as timeit does), many repeats of a fixed
number of calls; the median and the best per-call time are reported, and the ratio
reference / ours.  The machine's load (``os.getloadavg``) is recorded before and after, since
other jobs share the cores.  ``threadpoolctl``, if installed, pins BLAS to one thread.

Run: ``.venv/bin/python benchmarks/bench_objective.py`` (writes
``benchmarks/results_objective.json`` next to this file).
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import statistics
import sys
import timeit
from pathlib import Path

import numpy as np
import scipy
from scipy.interpolate import BSpline

from ellipse_planner import Objective, paper_scenario, plan

HERE = Path(__file__).resolve().parent
P, DT = 40, 0.01  # population, time step [s]
SIGMA = 0.01  # spread of the converged-looking cloud [length]
TARGET_MS = 1.0  # goal: <= 1 ms per call (aim 0.5 ms)


class Reference:
    """The paper objective written the obvious way, for checking and timing against."""

    def __init__(self, scenario, dt=DT):
        self.start = np.asarray(scenario.start, dtype=float)
        self.goal = np.asarray(scenario.goal, dtype=float)
        # Paper §4: order 2 on knots 0, 2, ..., 10 [s], goal reached at 7 s.  A leading knot
        # -2 with a zero coefficient puts [0, 2) inside scipy's base interval.
        self.knots = np.array([-2.0, 0.0, 2.0, 4.0, 6.0, 8.0, 10.0])
        self.t_goal = 7.0  # [s]
        n = int(np.ceil(self.t_goal / dt - 1e-9))
        self.t = np.minimum(np.arange(n + 1) * dt, self.t_goal)
        self.t[-1] = self.t_goal
        # Goal condition: the last coefficient c4 is fixed by x(7) = goal; B4(7) and the
        # other basis values at 7 s come from scipy too.
        eye = np.eye(5)
        at_goal = BSpline(self.knots, eye, 1)(self.t_goal)  # (5,): [B0, B1, .., B4](7)
        self.goal_weights = -at_goal[1:4] / at_goal[4]
        self.goal_offset = (self.goal - self.start) / at_goal[4]
        boxes = [o.box(self.t) for o in scenario.obstacles]  # each (xc, yc, theta, a_rb, b_rb)
        self.xc, self.yc, th, self.a, self.b = (np.array(v) for v in zip(*boxes, strict=True))
        self.c, self.s = np.cos(th), np.sin(th)  # (O, T) each

    def __call__(self, x):
        x = np.asarray(x, dtype=float)
        n = x.shape[0]
        free = x.reshape(n, 2, 3)  # [X1, X2, X3], [Y1, Y2, Y3]
        last = free @ self.goal_weights + self.goal_offset  # (P, 2)
        coef = np.concatenate([np.zeros((n, 2, 1)), free, last[..., None]], axis=2)  # (P,2,5)
        spline = BSpline(self.knots, coef.reshape(2 * n, 5).T, 1)
        pts = spline(self.t).T.reshape(n, 2, -1) + self.start[None, :, None]  # (P, 2, T)
        px, py = pts[:, 0], pts[:, 1]
        dx = px[:, None, :] - self.xc[None]  # (P, O, T)
        dy = py[:, None, :] - self.yc[None]
        u = dx * self.c + dy * self.s
        v = dy * self.c - dx * self.s
        f = np.minimum(self.a - np.abs(u), self.b - np.abs(v)).max(axis=1)  # (P, T)
        cf = (f > 0).sum(axis=1)
        pl = np.hypot(np.diff(px, axis=1), np.diff(py, axis=1)).sum(axis=1)
        return pl + cf + np.linalg.norm(x, axis=1), cf


def _populations(scenario):
    rng = np.random.default_rng(12345)
    hi = np.nextafter(1.0, 0.0)
    good = plan(scenario, rng=0)
    cloud = np.clip(good.x + SIGMA * rng.standard_normal((P, 6)), 0.0, hi)
    cloud[0] = good.x
    return {"random": rng.uniform(0.0, 1.0, (P, 6)), "converged": cloud}, good


def _time(fn, budget_s=0.25, repeat=31):
    """Per-call times [s] of ``repeat`` timeit rounds, each of about ``budget_s``."""
    timer = timeit.Timer(fn)
    number, _ = timer.autorange()
    one = timer.timeit(number) / number
    number = max(1, int(budget_s / one))
    return [t / number for t in timer.repeat(repeat=repeat, number=number)], number


def _single_thread():
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext(), False
    return threadpool_limits(limits=1), True


def main():
    load_before = os.getloadavg()
    sc = paper_scenario()
    ours = Objective(sc, dt=DT, cache=False)  # the same X every call: time the computation
    ref = Reference(sc, dt=DT)
    assert ref.t.size == ours.t.size == 701 and len(sc.obstacles) == 5
    pops, good = _populations(sc)

    checks = {}
    for name, X in pops.items():
        f_ours, cf_ours = ours(X), ours.collisions(X)
        f_ref, cf_ref = ref(X)
        np.testing.assert_array_equal(cf_ref, cf_ours, err_msg=f"CF differs ({name})")
        np.testing.assert_allclose(f_ref, f_ours, rtol=1e-12, atol=1e-12,
                                   err_msg=f"fitness differs ({name})")
        checks[name] = {"max_abs_fitness_diff": float(np.abs(f_ref - f_ours).max()),
                        "mean_cf": float(cf_ours.mean()),
                        "colliding_paths": int((cf_ours > 0).sum())}

    limiter, pinned = _single_thread()
    rows = []
    with limiter:
        for name, X in pops.items():
            X = np.ascontiguousarray(X)
            t_ours, n_ours = _time(lambda X=X: ours(X))
            t_ref, n_ref = _time(lambda X=X: ref(X))
            med_o, med_r = statistics.median(t_ours), statistics.median(t_ref)
            rows.append({
                "population": name,
                "ours_median_ms": 1e3 * med_o, "ours_best_ms": 1e3 * min(t_ours),
                "reference_median_ms": 1e3 * med_r, "reference_best_ms": 1e3 * min(t_ref),
                "ratio_median": med_r / med_o, "ratio_best": min(t_ref) / min(t_ours),
                "calls_per_repeat": {"ours": n_ours, "reference": n_ref},
                "repeats": len(t_ours), "within_target": med_o * 1e3 <= TARGET_MS,
                **checks[name],
            })
    load_after = os.getloadavg()

    print(f"Objective: {P} paths x {ours.t.size} samples x {len(sc.obstacles)} obstacles, "
          f"dt = {DT} s; per call, {rows[0]['repeats']} repeats")
    print(f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f} "
          f"({os.cpu_count()} cores); BLAS pinned to 1 thread: {pinned}\n")
    print("| population | ours median [ms] | ours best [ms] | reference median [ms] "
          "| reference best [ms] | ratio ref/ours (median) | colliding paths |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['population']} | {r['ours_median_ms']:.3f} | {r['ours_best_ms']:.3f} "
              f"| {r['reference_median_ms']:.3f} | {r['reference_best_ms']:.3f} "
              f"| {r['ratio_median']:.1f}x | {r['colliding_paths']}/{P} |")
    print(f"\ntarget <= {TARGET_MS} ms per call: "
          + ", ".join(f"{r['population']} {'met' if r['within_target'] else 'MISSED'}"
                      for r in rows))

    out = {
        "benchmark": "objective, one call",
        "population_size": P, "samples": int(ours.t.size), "obstacles": len(sc.obstacles),
        "dt": DT, "converged_sigma": SIGMA, "converged_centre": good.x.tolist(),
        "target_ms": TARGET_MS, "rows": rows,
        "load_average_before": load_before, "load_average_after": load_after,
        "cpu_count": os.cpu_count(), "blas_pinned_single_thread": pinned,
        "python": sys.version.split()[0], "numpy": np.__version__, "scipy": scipy.__version__,
        "platform": platform.platform(),
    }
    (HERE / "results_objective.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
