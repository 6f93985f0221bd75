"""The notebook studies' figures (viz.study_figures): what each draws, not how it looks.

Every function gets small synthetic data (results are stand-ins with the attributes the
function reads); the tests count lines, boxes and bars against the series given, check the
labels, that ``ax=``/``axes=`` is drawn on, and that input that does not fit names the
argument.  No pixels are compared.
"""

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest

from ellipse_planner import paper_scenario
from ellipse_planner.studies.ga_tuning import Summary
from ellipse_planner.viz import study_figures as sf

plt.switch_backend("Agg")  # headless, whatever MPLBACKEND says


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _labelled(ax):
    """Both axis labels are set."""
    return bool(ax.get_xlabel()) and bool(ax.get_ylabel())


def _legend_texts(ax):
    leg = ax.get_legend()
    return [t.get_text() for t in leg.get_texts()] if leg else []


# --- notebook 02 ---------------------------------------------------------------------------


def test_box_over_coverage_draws_two_bars_per_configuration():
    ax = sf.plot_box_over_coverage(["a", "b", "c"], [1.1, 1.2, 1.3], [1.4, 1.5, 1.0])
    assert len(ax.patches) == 6
    assert [t.get_text() for t in ax.get_xticklabels()] == ["a", "b", "c"]
    assert len(_legend_texts(ax)) == 2 and "3 configurations" in ax.get_title()
    assert ax.get_ylabel().endswith("[-]")
    heights = sorted(p.get_height() for p in ax.patches)
    assert np.allclose(heights, sorted([1.1, 1.2, 1.3, 1.4, 1.5, 1.0]))


def test_box_over_coverage_honours_ax_and_rejects_mismatched_lengths():
    _, ax = plt.subplots()
    assert sf.plot_box_over_coverage(["a"], [1.1], [1.2], ax=ax) is ax
    with pytest.raises(ValueError, match="aabb_ratio"):
        sf.plot_box_over_coverage(["a", "b"], [1.1, 1.2], [1.2])
    with pytest.raises(ValueError, match="box_ratio"):
        sf.plot_box_over_coverage(["a", "b"], [1.1], [1.2, 1.3])


def _series(n=11, offset=0.0):
    t = np.linspace(0.0, 7.0, n)
    return SimpleNamespace(t=t, box_ratio=1.1 + offset + 0.01 * np.sin(t),
                           aabb_ratio=1.2 + 0.01 * np.cos(t))


def test_over_coverage_over_time_one_panel_per_obstacle():
    series = {"E1": _series(), "E2": _series(offset=0.05), "E3": _series()}
    axes = sf.plot_over_coverage_over_time(series, title="my title")
    assert len(axes) == 3 and axes[0].get_title() == "my title"
    for ax, name in zip(axes, series, strict=True):
        assert len(ax.lines) == 2 and name in ax.get_ylabel()
        assert any(name in t for t in _legend_texts(ax))  # the box colour is keyed per panel
    assert len({ax.lines[0].get_color() for ax in axes}) == 3
    assert axes[-1].get_xlabel() == "t [s]"


def test_over_coverage_over_time_checks_axes_and_lengths():
    series = {"E1": _series(), "E2": _series()}
    _, axes = plt.subplots(2, 1)
    assert list(sf.plot_over_coverage_over_time(series, axes=axes)) == list(axes)
    with pytest.raises(ValueError, match="axes"):
        sf.plot_over_coverage_over_time(series, axes=axes[:1])
    bad = SimpleNamespace(t=np.arange(3.0), box_ratio=np.ones(3), aabb_ratio=np.ones(2))
    with pytest.raises(ValueError, match=r"series\['E9'\]"):
        sf.plot_over_coverage_over_time({"E9": bad})
    with pytest.raises(ValueError, match="series"):
        sf.plot_over_coverage_over_time({})


_CONFIG = (2.0, 5.0, np.deg2rad(60.0), 0.5, 1.5, np.deg2rad(150.0))


def test_literal_formula_past_90_draws_both_terms_and_both_boxes():
    tb = np.linspace(0.0, 180.0, 19)
    axes = sf.plot_literal_formula_past_90(
        tb, np.full(19, 5.0), np.linspace(2.0, 4.0, 19), a=2.0, b=5.0, config=_CONFIG,
        literal_box=(5.9, 6.0), escape=(0.5, 1.5, -np.pi / 2), n_ellipses=4, rng=1)
    ax1, ax2 = axes
    assert len(ax1.lines) == 3  # two terms and the line at 90 deg
    assert len(_legend_texts(ax1)) == 2 and _labelled(ax1) and "[deg]" in ax1.get_xlabel()
    texts = _legend_texts(ax2)
    assert any("literal" in t and "5.9000" in t for t in texts)
    assert any("escaping ellipse" in t and "-90.0" in t for t in texts)
    assert "misses it" in ax2.get_title()


def test_literal_formula_past_90_checks_its_input():
    tb = np.linspace(0.0, 180.0, 5)
    ok = dict(a=2.0, b=5.0, config=_CONFIG, literal_box=(5.9, 6.0), escape=(0, 0, 0),
              n_ellipses=2)
    _, axes = plt.subplots(1, 2)
    out = sf.plot_literal_formula_past_90(tb, np.ones(5), np.ones(5), axes=axes, **ok)
    assert list(out) == list(axes)
    with pytest.raises(ValueError, match="literal_term"):
        sf.plot_literal_formula_past_90(tb, np.ones(5), np.ones(4), **ok)
    with pytest.raises(ValueError, match="config"):
        sf.plot_literal_formula_past_90(tb, np.ones(5), np.ones(5), **{**ok, "config": (1, 2)})
    with pytest.raises(ValueError, match="escape"):
        sf.plot_literal_formula_past_90(tb, np.ones(5), np.ones(5), **{**ok, "escape": (0, 0)})


# --- notebook 03 ---------------------------------------------------------------------------


def _histories(runs=4, generations=12):
    rng = np.random.default_rng(0)
    lengths = rng.integers(5, generations + 1, runs)
    lengths[0] = generations
    best = np.empty((runs, generations))
    mean = np.empty((runs, generations))
    for i, g in enumerate(lengths):
        b = np.sort(rng.uniform(2.6, 30.0, g))[::-1]
        best[i, :g], best[i, g:] = b, b[-1]
        mean[i, :g], mean[i, g:] = 3 * b, 3 * b[-1]
    return best, mean, lengths


def test_ga_convergence_one_line_per_run_plus_median():
    best, mean, lengths = _histories()
    axes = sf.plot_ga_convergence(best, mean, generations=lengths)
    for ax in axes:
        assert len(ax.lines) == best.shape[0] + 1
        assert ax.get_yscale() == "log" and ax.get_xlabel() == "generation"
        assert _legend_texts(ax) == [f"median over the {best.shape[0]} seeds"]
        assert "one faint line per seed" in ax.get_title()
    assert [len(ln.get_ydata()) for ln in axes[0].lines[:-1]] == list(lengths)
    assert np.allclose(axes[0].lines[-1].get_ydata(), np.median(best, axis=0))
    inset = axes[0].child_axes[0]
    assert len(inset.lines) == best.shape[0] + 1 and inset.get_ylim() == (2.55, 3.3)
    assert axes[0].get_ylabel()


def test_ga_convergence_panels_keep_their_own_y_range():
    # The best's curves were squashed against the bottom of the mean's y range (issue 23).
    best, mean, lengths = _histories()
    mean = mean * 100.0  # a mean fitness far above the best, as in the GA's runs
    axes = sf.plot_ga_convergence(best, mean, generations=lengths)
    lo, hi = axes[0].get_ylim()
    assert lo >= best.min() / 2 and hi <= best.max() * 2
    assert axes[1].get_ylim()[1] >= mean.max()
    plt.close(axes[0].figure)


def test_ga_convergence_checks_its_input():
    best, mean, lengths = _histories()
    _, axes = plt.subplots(1, 2)
    assert list(sf.plot_ga_convergence(best, mean, axes=axes)) == list(axes)
    with pytest.raises(ValueError, match="mean"):
        sf.plot_ga_convergence(best, mean[:, :-1])
    with pytest.raises(ValueError, match="generations"):
        sf.plot_ga_convergence(best, mean, generations=lengths[:-1])
    with pytest.raises(ValueError, match="generations"):
        sf.plot_ga_convergence(best, mean, generations=[99] * len(lengths))
    with pytest.raises(ValueError, match="axes"):
        sf.plot_ga_convergence(best, mean, axes=axes[:1])


def _summary(n=5, certified=5):
    return Summary(n=n, certified=certified, median_fun=2.7, best_fun=2.6, median_nfev=7000.0,
                   median_seconds=0.2, let_through=0)


def _factor_data():
    levels = {"population_size": (20, 40, 80), "mutation": ("adaptfeasible", "gaussian")}
    rng = np.random.default_rng(1)
    fitness = {(f, lv): rng.uniform(2.6, 3.0, 5) for f, lvs in levels.items() for lv in lvs}
    return levels, fitness, {key: _summary() for key in fitness}


def test_factor_study_one_panel_per_factor_one_box_per_level():
    levels, fitness, summaries = _factor_data()
    paper = {"population_size": 40, "mutation": "adaptfeasible"}
    axes = sf.plot_factor_study(fitness, summaries, paper)
    assert len(axes) == len(levels)
    for ax, (factor, lvs) in zip(axes, levels.items(), strict=True):
        assert ax.get_title() == factor
        ticks = ax.get_xticklabels()
        assert len(ticks) == len(lvs) and all("5/5 certified" in t.get_text() for t in ticks)
        red = [t.get_text().split("\n")[0] for t in ticks if t.get_color() == "tab:red"]
        assert red == [str(paper[factor])]
        # one median line per box, at the data's median
        medians = [ln.get_ydata()[0] for ln in ax.lines if ln.get_color() == "C1"]
        assert np.allclose(medians, [np.median(fitness[factor, lv]) for lv in lvs])
    assert "[length]" not in axes[0].get_ylabel() and "paper objective" in axes[0].get_ylabel()
    assert "5 seeds" in axes[0].figure.get_suptitle()


def test_factor_study_checks_its_input():
    _, fitness, summaries = _factor_data()
    with pytest.raises(ValueError, match="summaries"):
        sf.plot_factor_study(fitness, dict(list(summaries.items())[:-1]))
    with pytest.raises(ValueError, match="axes"):
        sf.plot_factor_study(fitness, summaries, axes=plt.subplots(1, 3)[1])
    _, axes = plt.subplots(1, 2)
    assert list(sf.plot_factor_study(fitness, summaries, axes=axes)) == list(axes)


def _runs(n, fun=2.7, certified=True):
    rng = np.random.default_rng(n)
    return [SimpleNamespace(fun=fun + 0.1 * rng.random(), seconds=0.2 + rng.random(),
                            certified=certified) for _ in range(n)]


def test_optimizer_comparison_one_box_per_optimizer_in_each_panel():
    runs = {"GA": _runs(5), "GA tuned": _runs(6), "DE": _runs(4, certified=False)}
    ax1, ax2 = sf.plot_optimizer_comparison(runs, short_names=["g", "t", "d"], seeds="0-4")
    assert [t.get_text() for t in ax1.get_xticklabels()] == list(runs)
    assert [t.get_text() for t in ax2.get_xticklabels()] == ["g", "t", "d"]
    for ax, attr in ((ax1, "fun"), (ax2, "seconds")):
        medians = [ln.get_ydata()[0] for ln in ax.lines if ln.get_color() == "C1"]
        assert np.allclose(medians, [np.median([getattr(r, attr) for r in rr])
                                     for rr in runs.values()])
    assert "seeds 0-4" in ax1.get_title() and "11/15 runs certified" in ax1.get_title()
    assert ax2.get_ylabel() == "time per run [s]"


def test_optimizer_comparison_checks_its_input():
    with pytest.raises(ValueError, match="short_names"):
        sf.plot_optimizer_comparison({"a": _runs(2), "b": _runs(2)}, short_names=["a"])
    with pytest.raises(ValueError, match=r"runs\['b'\]"):
        sf.plot_optimizer_comparison({"a": _runs(2), "b": []})
    _, axes = plt.subplots(1, 2)
    out = sf.plot_optimizer_comparison({"a": _runs(3)}, axes=axes)
    assert list(out) == list(axes) and "all runs certified" in axes[0].get_title()


def test_sampled_check_gap_draws_fine_coarse_and_inside():
    sc = paper_scenario()
    x = np.full(6, 0.5)
    t_fine = np.linspace(1.85, 1.89, 41)
    f_fine = 0.002 - 40 * (t_fine - 1.87) ** 2
    t_coarse = np.array([1.86, 1.87, 1.88])
    f_coarse = np.array([-0.004, -0.001, -0.0002])
    ax1, ax2 = sf.plot_sampled_check_gap(sc, x, t_fine, f_fine, t_coarse, f_coarse,
                                         t_fail=1.8731, obstacle="E2", label="path")
    assert any("1.8731" in t for t in _legend_texts(ax1))
    texts = _legend_texts(ax2)
    assert len(texts) == 3 and "inside the box" in texts
    assert any("0.001" in t for t in texts) and any("0.01" in t for t in texts)
    assert len(ax2.collections) == 1  # the part inside the box
    assert "E2" in ax2.get_title() and _labelled(ax2)


def test_sampled_check_gap_checks_its_input():
    sc = paper_scenario()
    with pytest.raises(ValueError, match="f_coarse"):
        sf.plot_sampled_check_gap(sc, np.full(6, 0.5), [0.0, 1.0], [-1.0, 1.0], [0.0, 1.0],
                                  [0.0], t_fail=0.5, obstacle="E1")
    with pytest.raises(ValueError, match="f_fine"):
        sf.plot_sampled_check_gap(sc, np.full(6, 0.5), [0.0, 1.0], [1.0], [0.0], [-1.0],
                                  t_fail=0.5, obstacle="E1")


# --- notebook 04 ---------------------------------------------------------------------------


def test_collisions_against_uncertainty_one_line_per_path_and_model():
    factors = (0.0, 1.0, 2.0)
    collided = {("robust", "constant"): [0, 0, 5], ("robust", "corners"): [0, 0, 50],
                ("nominal", "constant"): [0, 10, 80], ("nominal", "corners"): [0, 20, 90]}
    ax = sf.plot_collisions_against_uncertainty(factors, collided, 100, limits=(1.02, 1.2))
    data = [ln for ln in ax.lines if ln.get_label() != "design uncertainty (factor 1)"]
    assert len(data) == len(collided)
    assert np.allclose(data[3].get_ydata(), [0.0, 0.2, 0.9])
    colours = [ln.get_color() for ln in data]
    assert colours[0] == colours[1] != colours[2] == colours[3]  # colour is the path
    assert data[0].get_linestyle() != data[1].get_linestyle()   # style is the model
    texts = _legend_texts(ax)
    assert len(texts) == len(collided) + 2 and any("1.020" in t and "1.200" in t for t in texts)
    assert "100 runs" in ax.get_ylabel()


def test_collisions_against_uncertainty_checks_its_input():
    _, ax = plt.subplots()
    assert sf.plot_collisions_against_uncertainty((0, 1), {("p", "m"): [0, 1]}, 2, ax=ax) is ax
    with pytest.raises(ValueError, match="collided"):
        sf.plot_collisions_against_uncertainty((0, 1, 2), {("p", "m"): [0, 1]}, 2)
    with pytest.raises(ValueError, match="runs"):
        sf.plot_collisions_against_uncertainty((0, 1), {("p", "m"): [0, 1]}, 0)


# --- notebook 05 ---------------------------------------------------------------------------


def test_safe_set_over_coverage_one_line_per_safe_set_in_each_panel():
    t = np.linspace(0.0, 7.0, 5)
    ratios = {"box": np.full((2, 5), 1.13), "hull": np.full((2, 5), 1.01),
              "exact": np.full((2, 5), 1.005)}
    axes = sf.plot_safe_set_over_coverage(t, ratios, ["E1", "E2"])
    assert [ax.get_title() for ax in axes] == ["E1", "E2"]
    for ax in axes:
        assert len(ax.lines) == 3 and ax.get_xlabel() == "t [s]"
        assert [ln.get_color() for ln in ax.lines] == ["C0", "C1", "C2"]  # same key everywhere
    assert _legend_texts(axes[0]) == list(ratios) and axes[0].get_ylabel()
    assert axes[0].figure.get_suptitle()


def test_safe_set_over_coverage_checks_its_input():
    t = np.linspace(0.0, 7.0, 5)
    with pytest.raises(ValueError, match=r"ratios\['box'\]"):
        sf.plot_safe_set_over_coverage(t, {"box": np.ones((3, 5))}, ["E1", "E2"])
    _, axes = plt.subplots(1, 2)
    with pytest.raises(ValueError, match="axes"):
        sf.plot_safe_set_over_coverage(t, {"box": np.ones((1, 5))}, ["E1"], axes=axes)
    out = sf.plot_safe_set_over_coverage(t, {"box": np.ones((2, 5))}, ["E1", "E2"], axes=axes)
    assert list(out) == list(axes)


def test_safe_set_tradeoff_one_line_per_safe_set():
    tr = {"factors": np.array([0.5, 1.5, 2.0]), "box": np.array([2.6, 3.2, 3.0]),
          "hull": np.array([2.3, 2.7, 2.8])}
    ax = sf.plot_safe_set_tradeoff(tr, design="h = k = 0.02")
    assert len(ax.lines) == 2 and _legend_texts(ax) == ["box", "hull"]
    assert "h = k = 0.02" in ax.get_xlabel() and ax.get_ylabel() and ax.get_title()
    _, ax2 = plt.subplots()
    assert sf.plot_safe_set_tradeoff(tr, ("hull",), ax=ax2) is ax2 and len(ax2.lines) == 1


def test_safe_set_tradeoff_checks_its_input():
    tr = {"factors": np.array([0.5, 1.5]), "box": np.array([2.6])}
    with pytest.raises(ValueError, match=r"tradeoff\['box'\]"):
        sf.plot_safe_set_tradeoff(tr)
    with pytest.raises(ValueError, match="safe_sets"):
        sf.plot_safe_set_tradeoff({"factors": [1.0], "box": [2.0]}, ("hull",))
    with pytest.raises(ValueError, match="factors"):
        sf.plot_safe_set_tradeoff({"box": [2.0]})
