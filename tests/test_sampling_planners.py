"""The OMPL comparison's numbers (notebook 06, benchmarks/README.md, README.md), recomputed
from the committed per-run data in benchmarks/results_ompl.json."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import mannwhitneyu

from ellipse_planner.studies.sampling_planners import (
    compare_lengths,
    lengths,
    load_results,
    motion_checks,
)

ROOT = Path(__file__).resolve().parents[1]
BENCH_README = re.sub(r"\s+", " ", (ROOT / "benchmarks" / "README.md").read_text("utf-8"))
README = re.sub(r"\s+", " ", (ROOT / "README.md").read_text("utf-8"))


@pytest.fixture(scope="module")
def results():
    return load_results()


def test_lengths_keep_certified_runs_unless_asked(results):
    every = lengths(results, "RRTstar", 5.0, certified_only=False)
    certified = lengths(results, "RRTstar", 5.0)
    assert len(every) == 20 and len(certified) == 19  # seed 6 enters a box
    assert set(certified) < set(every)
    assert len(lengths(results, "ours", 0.0)) == 20
    with pytest.raises(ValueError, match="planner 'PRM'"):
        lengths(results, "PRM", 1.0)


def test_compare_lengths_is_scipy_mann_whitney_and_numpy_percentiles(results):
    c = compare_lengths(results)
    a, b = lengths(results, "ours", 0.0), lengths(results, "RRTstar", 5.0)
    ref = mannwhitneyu(a, b, alternative="two-sided")
    assert c["u"] == ref.statistic and c["p"] == ref.pvalue
    assert c["a"]["n"] == 20 and c["b"]["n"] == 19
    assert c["b"]["median"] == pytest.approx(np.median(b))
    assert c["a"]["q1"] == pytest.approx(np.percentile(a, 25))
    assert c["difference"] == pytest.approx(np.median(b) - np.median(a))
    # the numbers the notebook and the READMEs quote
    assert round(c["b"]["median"], 4) == 1.4414  # RRT* 5 s, certified runs only
    assert round(c["difference"], 4) == 0.0035  # ours re-run after the seed stage (issue 19)
    assert c["p"] < 0.01
    swapped = compare_lengths(results, a=("RRTstar", 5.0), b=("ours", 0.0))
    assert swapped["p"] == pytest.approx(c["p"]) and swapped["u"] == 20 * 19 - c["u"]


def test_motion_checks_per_run(results):
    checks, seconds = motion_checks(results, "RRTstar", 5.0)
    assert len(checks) == 20 and checks.dtype.kind == "i"
    runs = [r for r in results["runs"] if (r["planner"], r["budget"]) == ("RRTstar", 5.0)]
    assert seconds[0] == pytest.approx(runs[0]["plan_time"] / runs[0]["motion_checks"]["plan"])
    with pytest.raises(ValueError, match="no motion checks"):
        motion_checks(results, "ours", 0.0)


def _number(text):
    return int(text.replace(" ", "").replace(",", ""))


def test_benchmark_readme_quotes_the_json_motion_check_range(results):
    m = re.search(r"(\d[\d ,]*\d) to (\d[\d ,]*\d) motion checks in 5 s", BENCH_README)
    assert m, "benchmarks/README.md should give RRT*'s motion checks in 5 s as 'A to B'"
    checks, _ = motion_checks(results, "RRTstar", 5.0)
    assert (_number(m[1]), _number(m[2])) == (checks.min(), checks.max())


def test_readmes_quote_the_time_per_motion_check(results):
    _, seconds = motion_checks(results, "RRTstar", 5.0)
    lo, hi = round(1e6 * seconds.min(), -1), round(1e6 * seconds.max(), -1)
    quoted = f"{lo:.0f}–{hi:.0f} µs per motion check"
    assert quoted in BENCH_README and quoted in README, quoted


def test_readmes_quote_the_comparison_with_rrt_star(results):
    c = compare_lengths(results)
    for text in (BENCH_README, README):
        assert f"{c['b']['median']:.4f}" in text  # certified-only median
        assert f"p = {c['p']:.1e}" in text
    assert "slows every planner alike" not in README
    assert "cannot go below about 1.52" not in README + BENCH_README


@pytest.fixture(scope="module")
def gallery():
    from ellipse_planner.studies.sampling_planners import load_gallery_results

    return load_gallery_results()


def test_gallery_summary_recounts_from_the_runs(gallery):
    # Every summary row's counts and medians follow from the committed per-run data.
    for row in gallery["summary"]:
        runs = [r for r in gallery["runs"] if (r["scene"], r["planner"], r["budget"])
                == (row["scene"], row["planner"], row["budget"])]
        ok = [r for r in runs if r["success"]]
        assert row["runs"] == len(runs) == len(gallery["settings"]["seeds"])
        assert row["success"] == len(ok)
        assert row["certified"] == sum(r["certify"]["certified"] for r in ok)
        if ok:
            assert row["median_length"] == pytest.approx(np.median([r["length"] for r in ok]))
        times = [r["plan_time"] + r["simplify_time"] for r in runs]
        assert row["max_time"] == pytest.approx(max(times))
        if row["planner"] == "ours":
            assert row["fallbacks"] == sum(r["fallback"] for r in runs)


def test_gallery_verdicts_are_scipy_wilcoxon_on_the_paired_seeds(gallery):
    from scipy.stats import wilcoxon

    from ellipse_planner.studies.sampling_planners import gallery_verdicts

    alpha = gallery["settings"]["alpha"]
    for row in gallery["paired"]:
        found = [r for r in gallery["runs"] if r["scene"] == row["scene"] and r["success"]]
        ours = {r["seed"]: r["length"] for r in found if r["planner"] == "ours"}
        theirs = {r["seed"]: r["length"] for r in found
                  if (r["planner"], r["budget"]) == (row["planner"], row["budget"])}
        seeds = sorted(ours.keys() & theirs.keys())
        assert row["seeds"] == seeds and row["n"] == len(seeds)
        d = np.array([ours[s] - theirs[s] for s in seeds])
        if d.size and np.any(d != 0):
            p = wilcoxon(d).pvalue
            assert row["p"] == pytest.approx(p)
            med_o = np.median([ours[s] for s in seeds])
            med_t = np.median([theirs[s] for s in seeds])
            expect = ("ties" if p >= alpha or med_o == med_t
                      else "beats" if med_o < med_t else "loses")
            assert row["verdict"] == expect
    verdicts = gallery_verdicts(gallery)
    assert list(verdicts) == list(dict.fromkeys(r["scene"] for r in gallery["runs"]))


def test_readme_states_each_gallery_verdict(gallery):
    from ellipse_planner.studies.sampling_planners import gallery_verdicts

    # README's per-scene table: | scene | ours against InformedRRT* 5 s | ...
    for scene, verdict in gallery_verdicts(gallery).items():
        assert f"| {scene} | {verdict} |" in README


@pytest.fixture(scope="module")
def family_floor():
    """The study's functions and its committed JSON (benchmarks/bench_family_floor.py)."""
    from ellipse_planner.studies import family_floor as study

    return study, study.load_family_floor()


def test_family_floor_summary_and_readmes_follow_from_its_rows(family_floor, gallery):
    bench, doc = family_floor
    assert {r["scene"] for r in doc["summary"]} == set(gallery["settings"]["configs"])
    assert bench.summarise(gallery, doc["floor"], doc["more_control_points"]) == doc["summary"]
    for line in bench.table(doc["summary"]).splitlines():
        line = re.sub(r"\s+", " ", line)
        assert line in README and line in BENCH_README, f"a README lacks the row {line!r}"
    by = {r["scene"]: r for r in doc["summary"]}
    crowd, paper, big = by["gallery:crowd:50"], by["paper"], by["gallery:crowd:200"]
    # the claims the READMEs make from it: on the crowd of 50 each seed's shortest certified
    # path, from any start at any margin, is longer in median than InformedRRT* 5 s's, and
    # more control points do not help there; on the paper's scene 9 control points do; on the
    # crowd of 200 InformedRRT*'s routes refined at the planner's margin beat our plans
    assert crowd["floor_certified"] > crowd["peer_median"] and crowd["seeds"] == 10
    assert crowd["cp12_median"] > crowd["peer_median"]
    assert paper["cp9_median"] < paper["peer_median"] < paper["floor_certified"]
    assert big["floor_0.003"] < big["peer_median"] < big["ours_median"]


def test_family_floor_rows_are_the_same_bits_when_refined_again(family_floor, gallery):
    # One seed of the crowd of 50, its three starts, at the planner's margin and at 0: the
    # refinement computes every product in a fixed order, so the committed rows come back
    # bit for bit on any machine (and a change to the refinement shows here as a stale file).
    bench, doc = family_floor
    seed, scene = 3, "gallery:crowd:50"
    one = dict(gallery, runs=[r for r in gallery["runs"] if r["seed"] == seed])
    rows = bench.floor_rows(one, scene, margins=(0.003, 0.0), max_iter=doc["max_iter"])
    assert [(r["start"], r["margin"]) for r in rows] == [
        (start, m) for start in ("ours", "InformedRRTstar 5 s", "InformedRRTstar 30 s")
        for m in (0.003, 0.0)]
    for row in rows:
        (kept,) = [k for k in doc["floor"] if (k["scene"], k["seed"], k["start"], k["margin"])
                   == (scene, seed, row["start"], row["margin"])]
        assert row["x"] == kept["x"] and row["certified"] == kept["certified"]


def test_family_floor_refuses_bad_input_by_name(family_floor, gallery):
    bench, _ = family_floor
    with pytest.raises(ValueError, match="'gallery:crowd:75' is not in the gallery run"):
        bench.floor_rows(gallery, "gallery:crowd:75")
    with pytest.raises(ValueError, match="margins must be finite and >= 0"):
        bench.floor_rows(gallery, "paper", margins=(0.003, -0.001))
    with pytest.raises(ValueError, match="max_iter must be an integer >= 1"):
        bench.floor_rows(gallery, "paper", max_iter=0)
