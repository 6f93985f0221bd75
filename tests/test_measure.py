"""The measuring module (issue 20 moved it to the core): distances to the exact uncertain
set and their proved bounds, with uncertainty that changes with time."""

from __future__ import annotations

import numpy as np

from ellipse_planner.measure import exact_set_distance, refine_peaks, worst_case_distance
from ellipse_planner.paths import BSplinePath
from ellipse_planner.scenario import Obstacle, Scenario, Sinusoid
from ellipse_planner.uncertainty import Bounded, Growing


def test_changing_bounds_measure_each_time_with_its_own_bounds():
    g = Growing(h=0.01, k=0.0, theta_bound=0.1, h_rate=0.02, theta_bound_rate=0.05)
    o = Obstacle("G", 0.05, 0.02, Sinusoid(0.5), Sinusoid(0.5), Sinusoid(0.3), uncertainty=g)
    t = np.array([0.0, 1.0, 4.0])
    px, py = np.full(3, 0.7), np.full(3, 0.52)
    d, lb = exact_set_distance(o, px, py, t)
    for i, ti in enumerate(t):
        held = Obstacle("G", 0.05, 0.02, o.x, o.y, o.theta,
                        uncertainty=Bounded(*(float(v) for v in g.bounds(ti))))
        di, lbi = exact_set_distance(held, px[i:i + 1], py[i:i + 1], t[i:i + 1])
        assert (d[i], lb[i]) == (di[0], lbi[0])
    assert d[0] > d[1] > d[2]  # the set grows towards the point


def test_worst_case_bound_holds_under_growing_bounds():
    """The robot waits at the goal while a disc's set grows into it: the proved lower bound
    must stay below the distance sampled densely (it needs the rates to)."""
    sigma = 0.08 / 9.99
    o = Obstacle("W", 0.02, 0.02, Sinusoid(1.1), Sinusoid(1.0), Sinusoid(0.0),
                 uncertainty=Growing(h_rate=sigma))
    sc = Scenario(obstacles=(o,), domain=(0.0, 1.2, 0.0, 1.2))
    path = BSplinePath(4, 5, t_goal=5.0)
    x = np.r_[np.linspace(0, 1, 5)[1:-1], np.linspace(0, 1, 5)[1:-1]]
    wc = worst_case_distance(sc, x, path=path)
    t = np.linspace(9.9, 10.0, 2001)
    p = path.positions(x[None], t)[0]
    dense, _ = exact_set_distance(o, p[:, 0], p[:, 1], t)
    assert wc.lower_bound <= dense.min() + 1e-9
    assert dense.min() < 0  # it is inside at the end, so the bound is negative too


def test_refine_peaks_finds_a_peak_between_samples():
    t = np.linspace(0.0, 1.0, 11)
    value = lambda s: -(s - 0.437) ** 2  # noqa: E731
    f = np.array([value(s) for s in t])
    f_max, t_max = refine_peaks(t, f, value)
    assert abs(t_max - 0.437) < 1e-6 and f_max > f.max()
