"""Helpers behind notebooks 01 and 02: the paper's printed formula, tightness witnesses and
the conservativeness studies."""

import numpy as np
import pytest

from ellipse_planner import uncertain_box, world_aabb
from ellipse_planner.scenario import paper_scenario
from ellipse_planner.studies.box_monte_carlo import (
    box_study,
    conservativeness_from_areas,
    conservativeness_over_time,
)
from ellipse_planner.studies.derivation import box_frame_point, paper_box, touching_perturbation
from ellipse_planner.viz.tables import format_table

DEG = np.pi / 180.0


def test_touching_perturbation_reaches_both_sides():
    rng = np.random.default_rng(11)
    n = 500
    args = (rng.uniform(0.1, 4, n), rng.uniform(0.1, 4, n), rng.uniform(-np.pi, np.pi, n),
            rng.uniform(0, 1, n), rng.uniform(0, 1, n), rng.uniform(0, 3, n))
    a, b, theta, h, k, tb = args
    a_rb, b_rb = uncertain_box(*args)
    (xu, yu, tu, p), (xv, yv, tv, q) = touching_perturbation(*args)
    # Admissible ...
    assert np.all(np.abs(xu) <= h) and np.all(np.abs(yu) <= k) and np.all(np.abs(tu) <= tb)
    assert np.all(np.abs(xv) <= h) and np.all(np.abs(yv) <= k) and np.all(np.abs(tv) <= tb)
    # ... and on the box's sides.
    np.testing.assert_allclose(box_frame_point(p, xu, yu, tu, a, b, theta)[0], a_rb, rtol=1e-12)
    np.testing.assert_allclose(box_frame_point(q, xv, yv, tv, a, b, theta)[1], b_rb, rtol=1e-12)


def test_paper_box_is_figure1_and_too_small_past_half_pi():
    assert np.round(paper_box(5, 2, 135 * DEG, 0.5, 1.5, 20 * DEG), 4).tolist() == [6.4142, 3.9552]
    lit = paper_box(2.0, 5.0, 0.3, 0.1, 0.1, 100 * DEG)
    ours = uncertain_box(2.0, 5.0, 0.3, 0.1, 0.1, 100 * DEG)
    assert lit[0] < ours[0] - 0.05 and lit[1] == pytest.approx(ours[1])


def test_box_study_and_time_series():
    st = box_study("fig1", 5, 2, 135 * DEG, 0.5, 1.5, 20 * DEG, n=5000, seed=3)
    assert st.check.violations == 0 and st.cons.box_ratio == pytest.approx(1.18196, abs=1e-4)
    e1 = paper_scenario().obstacles[0]
    t = np.linspace(0, 7, 5)
    series = conservativeness_over_time(e1, t)
    assert series.box_ratio.shape == t.shape
    assert np.all(series.box_ratio > 1) and np.all(series.aabb_ratio > 1)
    _, _, th = e1.nominal(t)
    hx, hy = world_aabb(e1.a, e1.b, th, e1.h, e1.k, e1.theta_bound)
    np.testing.assert_allclose(series.aabb_area, 4 * hx * hy)
    np.testing.assert_allclose(series.box_ratio * series.exact_area, series.box_area)
    # Given the exact areas, the same series to the bit (notebook 02 reads them from a file)
    given = conservativeness_from_areas(e1, t, series.exact_area)
    for field in series._fields:
        assert np.array_equal(getattr(given, field), getattr(series, field)), field
    with pytest.raises(ValueError, match="one area per time"):
        conservativeness_from_areas(e1, t, series.exact_area[:-1])
    with pytest.raises(ValueError, match="positive"):
        conservativeness_from_areas(e1, t, np.r_[series.exact_area[:-1], 0.0])


def test_format_table():
    out = format_table(["name", "n"], [["a", 3], ["bb", 10]], ["s", "d"])
    assert out.splitlines() == ["name   n", "----  --", "a      3", "bb    10"]
