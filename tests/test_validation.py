"""Monte-Carlo box check and the paper's scenario."""

import numpy as np
import pytest

from ellipse_planner.geometry import uncertain_box
from ellipse_planner.scenario import Obstacle, Sinusoid, paper_scenario
from ellipse_planner.studies.box_monte_carlo import box_monte_carlo

DEG = np.pi / 180.0


def test_monte_carlo_finds_no_violation_and_touches_the_box():
    res = box_monte_carlo(5, 2, 135 * DEG, 0.5, 1.5, 20 * DEG, n=20_000, rng=0,
                          corner_fraction=0.5)
    assert res.violations == 0
    assert res.u_ratio > 0.9999 and res.v_ratio > 0.999
    assert res.u_ratio <= 1 + 1e-12 and res.v_ratio <= 1 + 1e-12
    # For a > b the u-extreme is the unrotated ellipse at a corner of the offsets.
    xu, yu, tu = res.worst_u
    assert abs(abs(xu) - 0.5) < 1e-12 and abs(abs(yu) - 1.5) < 1e-12 and abs(tu) < 0.01


def test_monte_carlo_detects_a_too_small_box():
    # The paper's formula applied literally for theta_bound >= pi/2 with a < b: its a_rb is
    # too small, and random admissible ellipses poke out of it.
    a, b, tb = 1.0, 3.0, 100 * DEG
    literal = max(a, np.sqrt((a * np.cos(tb)) ** 2 + (b * np.sin(tb)) ** 2))
    ours, _ = uncertain_box(a, b, 0.0, 0.0, 0.0, tb)
    res = box_monte_carlo(a, b, 0.0, 0.0, 0.0, tb, n=5_000, rng=1)
    assert res.violations == 0
    assert literal < ours
    assert res.u_ratio * ours > literal * 1.001  # observed extents exceed the literal box


def test_monte_carlo_is_deterministic_under_a_seed():
    args = (1.0, 2.5, 0.3, 0.2, 0.1, 0.4)
    assert box_monte_carlo(*args, n=3000, rng=5) == box_monte_carlo(*args, n=3000, rng=5)
    assert box_monte_carlo(*args, n=3000, rng=5) != box_monte_carlo(*args, n=3000, rng=6)


def test_monte_carlo_bad_input():
    with pytest.raises(ValueError, match="^n "):
        box_monte_carlo(1, 1, 0, 0, 0, 0, n=0)
    with pytest.raises(ValueError, match="corner_fraction"):
        box_monte_carlo(1, 1, 0, 0, 0, 0, corner_fraction=1.5)
    with pytest.raises(ValueError, match="^h "):
        box_monte_carlo(1, 1, 0, -1, 0, 0)


def test_paper_scenario_matches_the_footnote():
    sc = paper_scenario()
    assert [o.name for o in sc.obstacles] == ["E1", "E2", "E3", "E4", "E5"]
    t = np.array([0.0, 0.7, 2.95])
    e1, e3, e5 = sc.obstacles[0], sc.obstacles[2], sc.obstacles[4]
    np.testing.assert_allclose(e1.x(t), 0.55 + np.sin(t) / 20)
    np.testing.assert_allclose(e1.y(t), 0.45 + np.sin(t) / 20)
    np.testing.assert_allclose(e1.theta(t), 1.5 * np.sin(1.5 * t))
    np.testing.assert_allclose(e3.theta(t), np.pi / 4 + 1.5 * np.sin(2.5 * t))
    np.testing.assert_allclose(e5.x(t), 0.80 + np.sin(2 * t) / 20)
    np.testing.assert_allclose(e5.theta(t), np.pi / 3 + np.sin(3 * t))
    assert [(o.a, o.b) for o in sc.obstacles] == [(0.12, 0.06), (0.04, 0.12), (0.04, 0.12),
                                                  (0.12, 0.04), (0.12, 0.04)]
    assert all((o.h, o.k) == (0.02, 0.02) for o in sc.obstacles)
    assert sc.obstacles[1].theta_bound == pytest.approx(10 * DEG)
    assert (sc.start, sc.goal, sc.horizon) == ((0.0, 0.0), (1.0, 1.0), 10.0)


def test_obstacle_box_over_time_and_bad_obstacle():
    e1 = paper_scenario().obstacles[0]
    t = np.linspace(0, 7, 8)
    xc, yc, th, a_rb, b_rb = e1.box(t)
    assert a_rb.shape == t.shape
    exp = uncertain_box(0.12, 0.06, th, 0.02, 0.02, 10 * DEG)
    np.testing.assert_allclose(a_rb, exp[0])
    np.testing.assert_allclose(b_rb, exp[1])
    with pytest.raises(ValueError, match=r"E9\.h"):
        Obstacle("E9", 0.1, 0.1, Sinusoid(0.5), Sinusoid(0.5), Sinusoid(0.0), h=-0.1)
    assert Sinusoid(1.0, ((2.0, 3.0, 0.0), (0.5, -4.0, 1.0))).speed_bound() == 8.0
