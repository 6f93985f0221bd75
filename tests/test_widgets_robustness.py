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
