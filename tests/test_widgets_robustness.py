"""The notebook-04 panel: its Run button really plans and re-runs the robustness study."""

import numpy as np
import pytest


def test_robustness_panel_runs_its_callback():
    pytest.importorskip("ipywidgets")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ellipse_planner.robustness import PERTURBATIONS
    from ellipse_planner.viz.panels import robustness_panel, set_and_run

    panel = robustness_panel(runs=100)
    controls = {c._kwarg: c for c in panel.kwargs_widgets}
    assert set(controls) == {"h", "k", "theta_bound_deg", "runs", "perturbation", "seed"}
    assert tuple(controls["perturbation"].options) == PERTURBATIONS
    assert panel.result is None  # manual: nothing runs until Run is pressed
    r1 = set_and_run(panel, seed=0, runs=100)
    assert r1 is panel.result
    assert set(r1) == {"collided_runs", "max_obstacle_function", "runs", "perturbation",
                       "path_length", "fun", "certified"}
    assert r1["runs"] == 100 and r1["perturbation"] == "constant"
    # A certified path avoids every box, hence every admissible ellipse.
    assert r1["certified"] and r1["collided_runs"] == 0
    assert -1.0 < r1["max_obstacle_function"] < 0
    assert np.sqrt(2) < r1["path_length"] < 3.0  # longer than the straight line
    r2 = set_and_run(panel, perturbation="corners")
    assert r2 is not r1 and r2["perturbation"] == "corners"
    assert r2["path_length"] == r1["path_length"]  # same seed and scenario: same path
    assert r2["max_obstacle_function"] != r1["max_obstacle_function"]
    plt.close("all")
    with pytest.raises(ValueError, match="no control"):
        robustness_panel(dt=0.02)



def test_smooth_path_panel_says_how_it_planned_and_shows_a_fallbacks_progress(monkeypatch,
                                                                               capsys):
    # Issue 23, item 3: a fallback took a minute behind a greyed-out button, silently.  (Out
    # of a kernel the panel's prints reach stdout; in one, its output area.)
    pytest.importorskip("ipywidgets")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ellipse_planner import planner
    from ellipse_planner.viz.panels import (
        CONTROL_POINTS_RANGE,
        ORDER_RANGE,
        set_and_run,
        smooth_path_panel,
    )

    panel = smooth_path_panel()
    controls = {c._kwarg: c for c in panel.kwargs_widgets}
    assert (controls["order"].min, controls["order"].max) == ORDER_RANGE == (2, 6)
    assert (controls["control_points"].min, controls["control_points"].max) \
        == CONTROL_POINTS_RANGE == (5, 12)
    capsys.readouterr()
    res = set_and_run(panel, order=3, control_points=6)
    text = capsys.readouterr().out
    assert not res.fallback and "by the lattice seed + refinement" in text
    assert "routes refined: " in text and "(chosen)" in text
    plt.close("all")
    # No seed route at all: the GA fallback runs, and says so while it runs.
    monkeypatch.setattr(planner, "SEED_ROUTES", ())
    monkeypatch.setattr(planner, "DIRECT_ROUTE", None)
    monkeypatch.setattr(planner, "FALLBACK_BUDGET", 1.0)
    res = set_and_run(panel, order=3, control_points=6)
    text = capsys.readouterr().out
    assert res.fallback and "by the GA fallback" in text
    assert "budget" in text.split("by the GA fallback")[0]  # the progress came first
    plt.close("all")
