"""The paper's objective on its time grid (§4), mirrors :mod:`ellipse_planner.objective`."""

import numpy as np
import pytest

from ellipse_planner.objective import Objective
from ellipse_planner.paths import SplinePath
from ellipse_planner.scenario import Scenario, paper_scenario

X0 = np.array([0.3, 0.6, 0.9, 0.05, 0.3, 0.7])


# --- objective ------------------------------------------------------------------------------


def _naive_obstacle_function(sc, x, t):
    pos = SplinePath.paper().positions(x, t)[0]
    vals = []
    for o in sc.obstacles:
        xc, yc, th, a_rb, b_rb = o.box(t)
        dx, dy = pos[:, 0] - xc, pos[:, 1] - yc
        u = dx * np.cos(th) + dy * np.sin(th)
        v = -dx * np.sin(th) + dy * np.cos(th)
        vals.append(np.minimum(a_rb - np.abs(u), b_rb - np.abs(v)))
    return np.max(vals, axis=0)


def test_objective_grid_and_naive_reference():
    sc = paper_scenario()
    obj = Objective(sc)
    assert obj.t.size == 701 and obj.t[0] == 0.0 and obj.t[-1] == 7.0
    x = np.random.default_rng(3).uniform(0, 1, (50, 6))
    f = obj.obstacle_function(x)
    for i in (0, 17, 49):
        np.testing.assert_allclose(f[i], _naive_obstacle_function(sc, x[i:i + 1], obj.t),
                                   atol=1e-14)
    np.testing.assert_array_equal(obj.collisions(x), (f > 0).sum(axis=1))
    pl = obj.path_length(x)
    pts = obj.positions(x)
    np.testing.assert_allclose(pl, np.hypot(*np.diff(pts, axis=1).transpose(2, 0, 1)).sum(1),
                               rtol=1e-12)
    np.testing.assert_allclose(obj(x), pl + (f > 0).sum(axis=1) + np.linalg.norm(x, axis=1))


def test_fast_collision_count_equals_full_count_on_many_populations():
    sc = paper_scenario(h=0.05, k=0.01, theta_bound=0.4)
    obj = Objective(sc, margin=0.003)
    rng = np.random.default_rng(4)
    for _ in range(30):
        x = rng.uniform(0, 1, (40, 6))
        x[:10] = np.clip(X0 + 0.05 * rng.standard_normal((10, 6)), 0, 1)
        np.testing.assert_array_equal(obj.collisions(x), (obj.obstacle_function(x) > 0).sum(1))


def test_straight_line_has_length_sqrt2_and_no_obstacles_means_no_collisions():
    sc = Scenario(obstacles=())
    obj = Objective(sc)
    # X = Y = (t/7 at t = 2, 4, 6) puts every breakpoint on the diagonal.
    x = np.array([2 / 7, 4 / 7, 6 / 7] * 2)
    assert obj.path_length(x[None])[0] == pytest.approx(np.sqrt(2), rel=1e-12)
    assert obj.collisions(x[None])[0] == 0


def test_the_papers_fitness_is_added_in_the_papers_order():
    """PL + CF + ||x||, left to right, to the last bit: the GA ranks on these numbers, so a
    different order of the same sum changes which of two near-equal members survives (it
    moved notebook 03's medians once)."""
    rng = np.random.default_rng(0)
    X = rng.uniform(0, 1, (2000, 6))
    obj = Objective(paper_scenario(), margin=0.004)
    expected = obj.path_length(X) + obj.collisions(X) + np.sqrt(np.einsum("pi,pi->p", X, X))
    assert (obj.collisions(X) > 0).sum() > 100
    np.testing.assert_array_equal(obj(X), expected)
