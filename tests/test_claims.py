"""The study helpers behind the notebooks' corrected claims (issue 11), and the README
sentences that quote a committed result: each number checked against what computes it."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from ellipse_planner import in_uncertain_set, paper_scenario
from ellipse_planner.paths import resolve_path
from ellipse_planner.scenario import Obstacle, Scenario, Sinusoid
from ellipse_planner.studies.beyond_the_box import (
    STUDY_SETTINGS,
    TRADEOFF_SETTINGS,
    beyond_box_results,
    minimal_detectable_difference,
    paired_comparison,
    safe_set_benchmark,
    tradeoff,
)
from ellipse_planner.studies.box_monte_carlo import box_monte_carlo
from ellipse_planner.studies.derivation import paper_box
from ellipse_planner.studies.ga_tuning import exact_set_distance, worst_case_distance

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
SC = paper_scenario()


def _obstacle(a, b, h, k, theta_bound_deg, theta=0.0):
    return Obstacle("T", a=a, b=b, x=Sinusoid(0.0), y=Sinusoid(0.0), theta=Sinusoid(theta),
                    h=h, k=k, theta_bound=np.deg2rad(theta_bound_deg))


def test_exact_set_distance_of_a_circle_is_the_rounded_rectangle_distance():
    # A circle swept over the centre rectangle: a rounded rectangle, whatever the rotation.
    o = _obstacle(0.1, 0.1, 0.02, 0.03, 10.0)
    px = np.array([0.5, 0.0, 0.3, 0.0])
    py = np.array([0.0, 0.4, 0.3, 0.05])
    d, lb = exact_set_distance(o, px, py, np.zeros(4))
    corner = np.hypot(0.3 - 0.02, 0.3 - 0.03) - 0.1
    want = np.array([0.5 - 0.12, 0.4 - 0.13, corner, np.nan])
    # The normal grid can only under-estimate (by ~|q| step^2 / 8 between grid normals).
    assert np.allclose(d[:3], want[:3], atol=2e-5) and np.all(d[:3] <= want[:3] + 1e-12)
    assert d[3] < 0 and np.all(lb <= d + 1e-15)


def test_exact_set_distance_sign_matches_in_uncertain_set_and_bound_holds():
    rng = np.random.default_rng(3)
    o = SC.obstacles[0]
    xc, yc, th = o.nominal(1.3)
    px = xc + rng.uniform(-0.2, 0.2, 200)
    py = yc + rng.uniform(-0.2, 0.2, 200)
    d, lb = exact_set_distance(o, px, py, np.full(200, 1.3))
    inside = in_uncertain_set(px - xc, py - yc, o.a, o.b, th, o.h, o.k, o.theta_bound)
    assert np.array_equal(d < 0, inside)
    # Much finer grids (a superset of the normals, 8 times the rotations) never go below the
    # bound, and just outside the set the bound is close to the grid value.
    fine, _ = exact_set_distance(o, px, py, np.full(200, 1.3), n_normals=1024, n_rotations=1025)
    assert np.all(lb <= fine + 1e-12)
    near = ~inside & (d < 0.02)
    assert near.sum() > 10 and np.all(d[near] - lb[near] < 5e-6)


def test_exact_set_distance_bound_is_a_bound_between_rotation_samples():
    # Three rotation samples only (-Theta, 0, Theta) of a thin ellipse: the bound must still
    # hold for the minimum over every rotation in between.
    o = _obstacle(0.15, 0.02, 0.0, 0.0, 30.0)
    r, ang = np.linspace(0.16, 0.2, 50), np.deg2rad(np.linspace(5.0, 25.0, 50))
    px, py = r * np.cos(ang), r * np.sin(ang)   # beyond the tip at rotations between samples
    _, lb = exact_set_distance(o, px, py, np.zeros(50), n_rotations=3)
    fine, _ = exact_set_distance(o, px, py, np.zeros(50), n_normals=1024, n_rotations=2049)
    coarse, _ = exact_set_distance(o, px, py, np.zeros(50), n_rotations=3)
    assert np.all(lb <= fine + 1e-12)
    assert np.any(coarse > fine + 1e-3)  # the samples alone over-estimate the minimum


def _dense_distance(scenario, x, t):
    # An independent check: the exact set's distance on fine grids at every instant of t.
    path = resolve_path(scenario, None)
    p = path.positions(path.check_x(x), t)[0]
    return np.min([exact_set_distance(o, p[:, 0], p[:, 1], t, n_normals=1024,
                                      n_rotations=65)[0] for o in scenario.obstacles], axis=0)


# The paper's family along the diagonal from (0, 0) to the goal at 7 s, then the wait there.
DIAGONAL = np.array([1 / 3, 2 / 3, 0.999999, 1 / 3, 2 / 3, 0.999999]) * 0.999


def test_worst_case_distance_of_a_path_through_an_obstacle_is_negative():
    # The straight diagonal passes through E1's centre region at some time.
    w = worst_case_distance(SC, DIAGONAL)
    assert w.distance < 0 and w.lower_bound <= w.distance and w.obstacle


def test_worst_case_distance_finds_a_crossing_between_its_first_samples():
    # A small static disc on the diagonal, crossed in about 0.2 s; two initial intervals,
    # whose midpoints (1.75 s and 5.25 s) are far from it.  A search on those samples would
    # report about 0.33; the bound over time must find the crossing.
    disc = Obstacle("D", a=0.03, b=0.03, x=Sinusoid(0.5), y=Sinusoid(0.5), theta=Sinusoid(0.0))
    sc = Scenario(obstacles=(disc,))
    w = worst_case_distance(sc, DIAGONAL, n_initial=2)
    assert w.lower_bound <= w.distance < -0.02 and 3.0 < w.t < 4.0


def test_worst_case_distance_bound_holds_while_a_thin_ellipse_swings_past():
    # The robot waits at the goal (1, 1) from 7 s; a thin ellipse centred 0.16 to its right
    # swings its tip past it (theta = pi/2 sin(2 t)) at 7.85 s and 9.42 s, between the three
    # initial midpoints of the wait.  Only the rotation term |a - b| omega of the Lipschitz
    # bound can see that; the bound must hold against dense values on a fine normal grid
    # (no rotation uncertainty, so that those are below the true distance, by ~1e-7).
    blade = Obstacle("B", a=0.15, b=0.02, x=Sinusoid(1.16), y=Sinusoid(1.0),
                     theta=Sinusoid(0.0, ((np.pi / 2, 2.0, 0.0),)), h=0.005, k=0.005)
    sc = Scenario(obstacles=(blade,))
    w = worst_case_distance(sc, DIAGONAL, n_initial=3)
    t = np.linspace(7.0, 10.0, 3001)
    dense = _dense_distance(sc, DIAGONAL, t)
    t_min = t[np.argmin(dense)]
    t = np.linspace(t_min - 2e-3, t_min + 2e-3, 401)
    dense = min(dense.min(), _dense_distance(sc, DIAGONAL, t).min())
    assert 0 < w.lower_bound <= dense and w.lower_bound <= w.distance
    assert dense - w.lower_bound <= 0.06 * dense  # and it is tight (rtol = 0.05)
    at_midpoints = _dense_distance(sc, DIAGONAL, np.array([7.5, 8.5, 9.5]))
    assert at_midpoints.min() > 2 * dense  # what the samples alone would have said
    # Out of work after the first evaluation: still a bound, only a weaker one.
    capped = worst_case_distance(sc, DIAGONAL, n_initial=3, max_evaluations=1)
    assert capped.evaluations <= 1 and capped.lower_bound <= w.lower_bound
    assert worst_case_distance(Scenario(obstacles=()), DIAGONAL).lower_bound == np.inf


@pytest.mark.parametrize("kwargs, match", [({"atol": 0.0}, "atol"), ({"rtol": -1.0}, "rtol"),
                                           ({"n_initial": 0}, "n_initial"),
                                           ({"max_evaluations": 0}, "max_evaluations")])
def test_worst_case_distance_refuses_bad_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        worst_case_distance(SC, DIAGONAL, **kwargs)


def test_paired_comparison():
    a = np.array([3.0, 2.0, 4.0, 5.0, 3.5, 2.5])
    c = paired_comparison(a, a - 0.1)
    assert c["n"] == 6 and c["lower"] == 6 and np.isclose(c["median_diff"], 0.1)
    assert c["p"] < 0.05
    assert paired_comparison(a, a)["p"] == 1.0
    with pytest.raises(ValueError, match="first and second"):
        paired_comparison(a, a[:3])


def test_minimal_detectable_difference_has_the_power_it_claims_for_normal_differences():
    # Known case: normal differences, standard deviation 1, 10 pairs.  At the shift returned,
    # the exact signed-rank test (scipy) at alpha = 0.05 rejects about 80 % of the time.  The
    # plain normal approximation, (z_0.975 + z_0.8) / sqrt(10 * 3 / pi) = 0.907, gets 70 %.
    from scipy.stats import wilcoxon

    rng = np.random.default_rng(0)
    d = rng.standard_normal(10)
    d = (d - d.mean()) / d.std(ddof=1)
    shift = minimal_detectable_difference(d)
    assert 1.0 < shift < 1.05
    samples = rng.standard_normal((20_000, 10)) + shift
    power = (wilcoxon(samples, axis=1).pvalue < 0.05).mean()
    assert 0.78 < power < 0.82, power
    # A shift, in the unit of the differences: it moves with their spread, not their centre.
    assert np.isclose(minimal_detectable_difference(3.0 * d + 7.0), 3.0 * shift)
    # Many pairs: the normal approximation with the A.R.E. 3 / pi.
    big = rng.standard_normal(2000)
    want = 2.8016 * big.std(ddof=1) / np.sqrt(2000 * 3 / np.pi)
    assert np.isclose(minimal_detectable_difference(big), want, rtol=2e-3)
    # More power or a stricter level needs a larger shift.
    assert minimal_detectable_difference(d, power=0.9) > shift
    assert minimal_detectable_difference(d, alpha=0.01) > shift


@pytest.mark.parametrize("differences, kwargs, match", [
    ([1.0], {}, "at least 2"), ([[1.0, 2.0]], {}, "1-d"), ([1.0, np.nan], {}, "finite"),
    ([1.0, 1.0], {}, "all be equal"), ([1.0, 2.0], {"alpha": 1.5}, "alpha"),
    ([1.0, 2.0], {"power": 0.01}, "power")])
def test_minimal_detectable_difference_refuses_bad_input(differences, kwargs, match):
    with pytest.raises(ValueError, match=match):
        minimal_detectable_difference(differences, **kwargs)


def test_tradeoff_reuses_known_results_and_keeps_every_seed():
    class R:
        def __init__(self, fun, pl):
            self.fun, self.path_length, self.certified = fun, pl, True

    known = {1.0: {"box": [R(2.6, 1.5), R(2.7, 1.6)], "hull": [R(2.4, 1.5), R(2.5, 1.4)]}}
    tr = tradeoff(SC, (1.0,), range(2), known=known)
    assert np.allclose(tr["fun"]["box"], [[2.6, 2.7]]) and np.allclose(tr["hull"], [2.45])
    assert np.allclose(tr["path_length"]["hull"], [[1.5, 1.4]])
    with pytest.raises(ValueError, match="one per seed"):
        tradeoff(SC, (1.0,), range(3), known=known)


def test_committed_safe_set_study_is_what_the_planner_gives_at_seeds_the_notebook_does_not_check():
    """Notebook 05 plans seed 0 of its section 2 again; here a hull plan (4 GA starts)
    and an exact-set plan at other seeds must be the file's (a stale results_beyond_box.json
    fails), and the file's factor 1 of the trade-off is the study's box and hull."""
    from ellipse_planner import plan

    bb = beyond_box_results()
    study, tr = bb["study"], bb["tradeoff"]
    assert set(study) == set(STUDY_SETTINGS["n_starts"]) == {"box", "hull", "exact"}
    for s, runs in study.items():
        assert [r.seed for r in runs] == list(range(STUDY_SETTINGS["seeds"]))
        assert all(r.certified and r.n_starts == STUDY_SETTINGS["n_starts"][s]
                   and len(r.start_funs) == r.n_starts and min(r.start_funs) == r.fun
                   for r in runs), s
    i = list(tr["factors"]).index(1.0)
    for s in ("box", "hull"):
        assert np.array_equal(tr["fun"][s][i], [r.fun for r in study[s]])
    for seed, s in ((6, "hull"), (9, "exact")):
        r = plan(SC, rng=seed, safe_set=s, n_starts=STUDY_SETTINGS["n_starts"][s])
        assert study[s][seed].same_plan(r), (seed, s)
        assert float(r.fun) == study[s][seed].fun and np.array_equal(r.x, study[s][seed].x)


def test_committed_tradeoff_is_what_the_planner_gives_at_a_factor_the_notebook_does_not_check():
    """Notebook 05 checks seeds of the file's factor-1 row live; here one plan at factor 2 (the
    largest, where the GA works hardest) and one at 0.5 are planned again and must be the file's
    to the bit (a stale results_beyond_box.json fails)."""
    from ellipse_planner import plan
    from ellipse_planner.robustness import scaled_scenario

    bb = beyond_box_results()
    tr = bb["tradeoff"]
    assert tr["fun"]["box"].shape == (len(TRADEOFF_SETTINGS["factors"]), TRADEOFF_SETTINGS["seeds"])
    assert np.array_equal(tr["box"], np.median(tr["fun"]["box"], axis=1))
    assert bb["areas"]["box"].shape == (5, bb["t"].size) and bb["t"].size == 141
    assert np.all(bb["areas"]["box"] > bb["areas"]["hull"])
    for f, seed, s in ((2.0, 3, "hull"), (0.5, 7, "box")):
        i = list(tr["factors"]).index(f)
        r = plan(scaled_scenario(SC, f), rng=seed, safe_set=s,
                 n_starts=TRADEOFF_SETTINGS["n_starts"])
        assert r.certified
        assert float(r.fun) == tr["fun"][s][i, seed], (f, seed, s)
        assert float(r.path_length) == tr["path_length"][s][i, seed], (f, seed, s)


def test_readme_quotes_the_safe_set_benchmark():
    ratio = safe_set_benchmark()["exact_over_hull"]
    lo, hi = min(ratio.values()), max(ratio.values())
    quoted = f"{lo:.2f} to {hi:.2f}"
    assert quoted in re.sub(r"\s+", " ", README), (
        f"the README should quote the exact set's cost over the hull's as {quoted} "
        "(benchmarks/results_safe_sets.json)")


def test_readme_quotes_the_safe_set_benchmark_times():
    rows = {r["population"]: r for r in safe_set_benchmark()["rows"]}
    text = re.sub(r"\s+", " ", README)
    hull = f"{rows['converged']['hull_median_ms']:.1f} ms (converged population) to " \
           f"{rows['random']['hull_median_ms']:.1f} ms (random) with the hull"
    box = sorted(r["box_median_ms"] for r in rows.values())
    box = f"against {box[0]:.1f} to {box[1]:.1f} ms with the box"
    naive = f"unpruned it takes {min(r['hull_naive_median_ms'] for r in rows.values()):.0f} ms"
    for quoted in (hull, box, naive):
        assert quoted in text, f"the README should say {quoted!r} (results_safe_sets.json)"


def test_readme_counts_the_literal_formulas_misses_with_uniform_sampling():
    # Notebook 02 counts them with its corner sampler (its check cells); the README also quotes
    # uniform sampling, seed 0, which no notebook runs.
    text = re.sub(r"\s+", " ", README)
    for tb, quoted in ((100.0, "({n} with seed 0)"),
                       (150.0, "{n:,} with uniform sampling (seed 0)")):
        p = (2.0, 5.0, np.deg2rad(60.0), 0.5, 1.5, np.deg2rad(tb))
        n = box_monte_carlo(*p, n=100_000, rng=0, box=paper_box(*p)).violations
        assert quoted.format(n=n) in text, (tb, n)


def _stored_output(notebook, pattern):
    """The first match of ``pattern`` in a committed notebook's stored stream outputs."""
    import json

    nb = json.loads((ROOT / "notebooks" / notebook).read_text(encoding="utf-8"))
    for cell in nb["cells"]:
        for out in cell.get("outputs", []):
            m = re.search(pattern, "".join(out.get("text", "")))
            if m:
                return m
    raise AssertionError(f"{notebook} stores no output matching {pattern!r}")


def test_readme_quotes_notebook_05s_hull_basins():
    # The README's two basins are notebook 05's (its check cell, which nbval compares).
    m = _stored_output("05_beyond_the_box.ipynb",
                       r"better basin \(fitness < 2\.45\): (\d+)/(\d+); median fitness in the "
                       r"two basins: (\d\.\d\d) and (\d\.\d\d)")
    text = re.sub(r"\s+", " ", README)
    for quoted in (f"two basins against the hull (near {m[3]} and {m[4]}",
                   f"({m[1]} of {m[2]} on seeds 0–9, notebook 05)"):
        assert quoted in text, f"the README should say {quoted!r}"


def test_readme_quotes_notebook_03s_proved_bound():
    m = _stored_output("03_ga_tuning.ipynb", r"smallest proved bound (\d\.\de-0(\d))")
    quoted = f"(the smallest {m[1][:3]}e-{m[2]})"
    assert quoted in re.sub(r"\s+", " ", README), f"the README should say {quoted!r}"


def test_readme_shows_the_committed_crowd_benchmark():
    """The README's crowd tables are the ones benchmarks/bench_crowd.py prints from its
    committed JSON, row for row, and that run is the issue's: all five scenes, 20 episodes
    each, five planners."""
    import importlib.util
    import json

    spec = importlib.util.spec_from_file_location("bench_crowd", ROOT / "benchmarks" /
                                                  "bench_crowd.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    data = json.loads((ROOT / "benchmarks" / "results_crowd.json").read_text())
    assert data["settings"]["episodes"] >= 20 and len(data["settings"]["scenes"]) == 5
    assert {r["planner"] for r in data["summary"].values()} >= {
        "ours", "constant", "nominal", "ompl", "social-force"}
    for line in bench.table(data["summary"]).splitlines() + \
            bench.overall_table(data["overall"]).splitlines():
        assert line in README, f"the README lacks the benchmark row {line!r}"


def test_committed_panel_grid_covers_every_setting_through_the_smooth_pipeline():
    """benchmarks/results_panel_grid.json (issue 23, item 3): every order and control-point
    count notebook 06's panel offers, certified and without the GA fallback; one setting (the
    issue's order 6 with 10 control points, which took 64 s through the fallback) is planned
    again and must be the file's (a stale file fails)."""
    import json

    from ellipse_planner import plan
    from ellipse_planner.paths import bspline_path
    from ellipse_planner.viz.panels import CONTROL_POINTS_RANGE, ORDER_RANGE

    data = json.loads((ROOT / "benchmarks" / "results_panel_grid.json").read_text())
    rows = {(r["order"], r["control_points"]): r for r in data["rows"]}
    assert set(rows) == {(o, n) for o in range(ORDER_RANGE[0], ORDER_RANGE[1] + 1)
                         for n in range(CONTROL_POINTS_RANGE[0], CONTROL_POINTS_RANGE[1] + 1)}
    assert all(r["certified"] and not r["fallback"] and r["speed_bound"] <= data["v_max"]
               for r in rows.values())
    res = plan(SC, rng=data["seed"], path=bspline_path(SC, order=6, control_points=10),
               v_max=data["v_max"])
    assert res.certified and not res.fallback
    assert float(res.path_length) == rows[6, 10]["path_length"]
