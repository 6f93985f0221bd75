"""GA settings and the helpers of notebook 03 (``studies.ga_tuning``), and its slider panel."""

from __future__ import annotations

import inspect
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from scipy.optimize import OptimizeResult

from ellipse_planner import ga
from ellipse_planner.certify import certify
from ellipse_planner.objective import Objective
from ellipse_planner.planner import plan
from ellipse_planner.scenario import paper_scenario
from ellipse_planner.studies.ga_tuning import (
    FACTORS,
    PAPER_GA_OPTIONS,
    TUNED_GA_OPTIONS,
    Summary,
    padded_history,
    pick_best,
    run_seeds,
    summarise,
)

MINIMIZE_KEYWORDS = {name for name, p in inspect.signature(ga.minimize).parameters.items()
                     if p.kind is inspect.Parameter.KEYWORD_ONLY}
# Short runs: the tests check plumbing, not quality.
QUICK = {"population_size": 12, "max_generations": 5}


@pytest.fixture(scope="module")
def scenario():
    return paper_scenario()


def test_paper_options_are_the_papers_call():
    assert PAPER_GA_OPTIONS == {"population_size": 40}


@pytest.mark.parametrize("options", [PAPER_GA_OPTIONS, TUNED_GA_OPTIONS],
                         ids=["paper", "tuned"])
def test_options_are_valid_minimize_keywords_and_a_short_run_accepts_them(options):
    assert set(options) <= MINIMIZE_KEYWORDS - {"rng", "callback", "initial_population"}
    res = ga.minimize(lambda X: ((X - 0.3) ** 2).sum(axis=1), [(0.0, 1.0)] * 6, rng=0,
                      **{**options, "max_generations": 3})
    assert res.nit == 3 and res.population.shape == (options["population_size"], 6)


def test_tuned_options_are_levels_of_the_study():
    for name, value in TUNED_GA_OPTIONS.items():
        assert value in FACTORS[name]


def test_factors_contain_the_papers_level():
    defaults = inspect.signature(ga.minimize).parameters
    for name, levels in FACTORS.items():
        assert PAPER_GA_OPTIONS.get(name, defaults[name].default) in levels


def _result(fun, certified=True, nfev=100, sample_ok=True, seconds=0.1):
    return OptimizeResult(fun=fun, certified=certified, nfev=nfev, seconds=seconds,
                          sample_collision_free=sample_ok)


def test_summarise_counts_uncertified_runs_as_worst():
    s = summarise([_result(2.0), _result(1.0, certified=False), _result(3.0, nfev=300)])
    assert s == Summary(n=3, certified=2, median_fun=3.0, best_fun=2.0, median_nfev=100.0,
                        median_seconds=0.1, let_through=1)
    with pytest.raises(ValueError, match="at least one"):
        summarise([])


def test_pick_best_breaks_ties_by_nfev():
    def summ(median, nfev):
        return Summary(20, 20, median, median, nfev, 0.1, 0)

    summaries = {"a": summ(2.7000, 900), "b": summ(2.7005, 500), "c": summ(2.71, 100)}
    assert pick_best(summaries) == "b"          # a and b tie within 1e-3; b is cheaper
    assert pick_best(summaries, tie=0.0) == "a"
    assert pick_best(summaries, tie=0.1) == "c"
    with pytest.raises(ValueError, match="tie"):
        pick_best(summaries, tie=-1.0)


def test_padded_history_carries_the_last_value_forward():
    runs = [OptimizeResult(history={"best": np.array([5.0, 3.0]), "mean": np.array([9.0, 4.0])}),
            OptimizeResult(history={"best": np.array([6.0, 2.0, 1.0]),
                                    "mean": np.array([8.0, 3.0, 2.0])})]
    np.testing.assert_array_equal(padded_history(runs), [[5, 3, 3], [6, 2, 1]])
    np.testing.assert_array_equal(padded_history(runs, "mean"), [[9, 4, 4], [8, 3, 2]])
    with pytest.raises(ValueError, match="key"):
        padded_history(runs, "worst")


def test_run_seeds_is_deterministic_and_an_executor_changes_nothing(scenario):
    serial = run_seeds(scenario, [3, 4], **QUICK)
    with ThreadPoolExecutor(max_workers=2) as pool:
        parallel = run_seeds(scenario, [3, 4], executor=pool, **QUICK)
    for a, b in zip(serial, parallel, strict=True):
        np.testing.assert_array_equal(a.x, b.x)
        assert a.fun == b.fun and a.nfev == b.nfev
    assert not np.array_equal(serial[0].x, serial[1].x)


def test_de_through_plan_spends_its_budget_and_reports_the_paper_objective(scenario):
    res = plan(scenario, rng=1, minimizer="de", max_nfev=600, popsize=5, max_attempts=1)
    assert res.nfev == 600 and res.nit == 19  # 30 individuals, 19 generations
    assert res.minimizer == "de"
    assert res.x.shape == (6,) and np.all((res.x >= 0) & (res.x < 1))
    assert res.fun == pytest.approx(Objective(scenario)(res.x[None])[0], rel=1e-12)
    assert res.certified == certify(scenario, res.x).certified == res.success
    assert res.sample_collision_free == (res.collisions == 0)
    again = plan(scenario, rng=1, minimizer="de", max_nfev=600, popsize=5, max_attempts=1)
    np.testing.assert_array_equal(res.x, again.x)
    with pytest.raises(ValueError, match="max_nfev"):
        plan(scenario, rng=1, minimizer="de", max_nfev=50, popsize=5)


def test_ga_panel_runs_its_callback():
    pytest.importorskip("ipywidgets")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ellipse_planner.viz.panels import ga_panel, set_and_run

    panel = ga_panel(population_size=20)
    names = {c._kwarg for c in panel.kwargs_widgets}
    assert names == {"population_size", "elite_count", "crossover_fraction", "mutation", "seed"}
    assert panel.result is None  # manual: nothing runs until Run is pressed
    r1 = set_and_run(panel, seed=2, mutation="gaussian")
    assert r1 is panel.result
    assert r1.history["best"].size - 1 <= r1.nit  # the last GA run's generations
    r2 = set_and_run(panel, seed=3)
    assert r2 is not r1 and not np.array_equal(r1.x, r2.x)
    assert np.isfinite(r2.fun) and r2.x.shape == (6,)
    plt.close("all")
    with pytest.raises(ValueError, match="no control"):
        ga_panel(generations=5)


def test_committed_factor_study_is_what_plan_gives_for_levels_the_notebook_does_not_recheck():
    """Notebook 03 replans population 20 on seeds 0-3 and the paper's level on seeds 0-1 and
    compares them with the committed study; here a run of three other levels and one later seed of
    population 20 are planned again and must be the file's (a stale results_ga_factors.json
    fails)."""
    from ellipse_planner.studies.ga_tuning import (
        FACTOR_SEEDS,
        FACTORS,
        PAPER_GA_OPTIONS,
        RunRecord,
        factor_study_results,
    )

    study, meta = factor_study_results()
    assert set(study) == {(f, lv) for f, levels in FACTORS.items() for lv in levels}
    assert all([r.seed for r in runs] == list(FACTOR_SEEDS) for runs in study.values())
    assert meta["base"] == PAPER_GA_OPTIONS
    sc = paper_scenario()
    for (factor, level), seed in ((("crossover_fraction", 0.95), 4), (("elite_count", 1), 11),
                                  (("mutation", "gaussian"), 17), (("population_size", 20), 15)):
        got = RunRecord.of(seed, plan(sc, rng=seed, **{**PAPER_GA_OPTIONS, factor: level}))
        kept = study[factor, level][seed]
        assert got._replace(seconds=0.0) == kept._replace(seconds=0.0), (factor, level, seed)


def test_committed_batches_are_what_plan_gives_for_seeds_the_notebook_does_not_recheck():
    """Notebook 03 replans two seeds of each committed batch (the held-out seeds with the
    paper's and the tuned settings, DE at the paper's budget, the combination of the best
    levels); here other seeds must be the file's, and DE's budget the paper level's median
    evaluations."""
    from ellipse_planner.studies.ga_tuning import (
        FACTOR_SEEDS,
        FRESH_SEEDS,
        PAPER_GA_OPTIONS,
        TUNED_GA_OPTIONS,
        RunRecord,
        factor_study_results,
        summarise,
    )

    study, meta = factor_study_results()
    batches = meta["batches"]
    assert set(batches) == {"paper fresh", "tuned fresh", "de", "combination"}
    assert batches["combination"]["options"] == TUNED_GA_OPTIONS  # the notebook's pick
    assert batches["paper fresh"]["options"] == PAPER_GA_OPTIONS
    assert batches["tuned fresh"]["options"] == TUNED_GA_OPTIONS
    budget = int(summarise(study["population_size", 40]).median_nfev)
    assert batches["de"]["options"] == {"minimizer": "de", "max_nfev": budget}
    for name, seeds in (("paper fresh", FRESH_SEEDS), ("tuned fresh", FRESH_SEEDS),
                        ("de", FACTOR_SEEDS), ("combination", FACTOR_SEEDS)):
        assert [r.seed for r in batches[name]["runs"]] == list(seeds), name
    sc = paper_scenario()
    for name, i in (("tuned fresh", 13), ("de", 9), ("combination", 11)):
        kept = batches[name]["runs"][i]
        got = RunRecord.of(kept.seed, plan(sc, rng=kept.seed, **batches[name]["options"]))
        assert got._replace(seconds=0.0) == kept._replace(seconds=0.0), (name, kept.seed)



def test_committed_histories_and_paper_mode_are_what_plan_gives_for_other_seeds():
    """Notebook 03 draws the paper level's convergence and reads its paper-mode runs (their
    paths, depths and let-through distances) from the committed study, and replans seeds 0-1
    of each; here a later seed of each must be the file's, to the bit."""
    from ellipse_planner.studies.ga_tuning import (
        FACTOR_SEEDS,
        PAPER_GA_OPTIONS,
        ConvergenceRecord,
        PaperModeRecord,
        factor_study_results,
        worst_case_distance,
    )

    study, meta = factor_study_results()
    conv, paper_mode = meta["convergence"], meta["paper_mode"]
    assert [c.seed for c in conv] == [r.seed for r in paper_mode] == list(FACTOR_SEEDS)
    sc = paper_scenario()
    seed = 13
    assert conv[seed].same(ConvergenceRecord.of(seed, plan(sc, rng=seed, **PAPER_GA_OPTIONS)))
    kept = paper_mode[seed]
    assert kept.let_through and kept.worst is not None and kept.worst.lower_bound > 0
    got = PaperModeRecord.of(sc, seed, plan(sc, rng=seed, mode="paper", **PAPER_GA_OPTIONS),
                             worst_case_distance(sc, kept.x))
    assert got.same(kept)
    # every let-through path has its distance, and no other path has one
    assert all((r.worst is not None) == r.let_through for r in paper_mode)


def test_paper_levels_are_matlabs_defaults_and_the_papers_population():
    from ellipse_planner.studies.ga_tuning import FACTORS, PAPER_LEVELS

    assert PAPER_LEVELS == {"population_size": 40, "crossover_fraction": 0.8, "elite_count": 2,
                            "mutation": "adaptfeasible"}
    assert all(PAPER_LEVELS[f] in levels for f, levels in FACTORS.items())
