"""Continuous-time certificates, mirrors :mod:`ellipse_planner.certify`: the paper's boxes,
and uncertainty that changes with time, on any window (issue 20).

The paper's bounds are constant; a growing or tabulated model moves the safe set's
boundary by itself, which :meth:`SafeSet.lipschitz` must bound, or a path that enters the
set between two refinement midpoints is "proved" clear.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ellipse_planner import certify
from ellipse_planner.geometry import uncertain_box
from ellipse_planner.objective import Objective
from ellipse_planner.paths import BSplinePath, SplinePath
from ellipse_planner.planner import plan
from ellipse_planner.safe_sets import safe_set_value
from ellipse_planner.scenario import Obstacle, Scenario, Sinusoid, paper_scenario
from ellipse_planner.uncertainty import Bounded, Growing, Tabulated

# A straight B-spline to the goal at 5 s, then a wait there until the horizon (10 s).
PATH = BSplinePath(4, 5, t_goal=5.0)
X_LINE = np.r_[np.linspace(0, 1, 5)[1:-1], np.linspace(0, 1, 5)[1:-1]]
SIGMA = 0.08 / 9.99  # h(t) = SIGMA t: the box reaches the goal at t = 9.99 s
X0 = np.array([0.3, 0.6, 0.9, 0.05, 0.3, 0.7])  # the paper's six coefficients


def _goal_scene(uncertainty):
    """A still disc of radius 0.02 centred 0.1 right of the goal, its centre bound from the
    model (the issue's case: h(t) = sigma t)."""
    o = Obstacle("G", 0.02, 0.02, Sinusoid(1.1), Sinusoid(1.0), Sinusoid(0.0),
                 uncertainty=uncertainty)
    return Scenario(obstacles=(o,), domain=(0.0, 1.2, 0.0, 1.2))


@dataclasses.dataclass(frozen=True)
class _NoRates(Growing):
    """A growing model that claims its bounds never change: the bound certify used to have."""

    name = "growing-without-rates"

    def rates(self):
        return 0.0, 0.0, 0.0

    @property
    def constant(self):
        return False


@pytest.mark.parametrize("safe_set", ["box", "hull", "exact"])
def test_growing_bound_refuses_the_false_certificate(safe_set):
    sc = _goal_scene(Growing(h_rate=SIGMA))
    t = np.arange(9.98, 10.0 + 5e-6, 1e-5)
    a_rb = uncertain_box(0.02, 0.02, 0.0, SIGMA * t, 0.0, 0.0)[0]
    inside = 1.1 - a_rb < 1.0  # the robot waits at (1, 1)
    assert inside.any() and not inside[t < 9.989].any()  # inside only from 9.99 s
    c = certify(sc, X_LINE, path=PATH, safe_set=safe_set)
    assert not c.certified and c.reason == "collision"
    assert 9.989 < c.t_fail < 9.9901
    # The same bounds without the rate term give the false certificate: this test
    # fails if the Lipschitz bound loses the rates.
    fake = certify(_goal_scene(_NoRates(h_rate=SIGMA)), X_LINE, path=PATH, safe_set=safe_set)
    assert fake.certified


def test_zero_rates_are_the_papers_bound_bit_for_bit():
    bounded = _goal_scene(Bounded(h=0.03, k=0.01, theta_bound=0.2))
    growing = _goal_scene(Growing(h=0.03, k=0.01, theta_bound=0.2))
    for s in ("box", "hull", "exact"):
        assert certify(bounded, X_LINE, path=PATH, safe_set=s) == certify(
            growing, X_LINE, path=PATH, safe_set=s)


@st.composite
def _model(draw):
    if draw(st.booleans()):
        return Growing(h=draw(st.floats(0.0, 0.03)), k=draw(st.floats(0.0, 0.03)),
                       theta_bound=draw(st.floats(0.0, 0.5)),
                       h_rate=draw(st.floats(0.0, 0.05)), k_rate=draw(st.floats(0.0, 0.05)),
                       theta_bound_rate=draw(st.floats(0.0, 1.0)),
                       t_ref=draw(st.floats(0.0, 2.0)))
    n = draw(st.integers(2, 5))
    t = np.cumsum(draw(st.lists(st.floats(0.1, 1.5), min_size=n, max_size=n)))
    vals = st.lists(st.floats(0.0, 0.06), min_size=n, max_size=n)
    return Tabulated(t=tuple(t - t[0]), h=tuple(draw(vals)), k=tuple(draw(vals)),
                     theta_bound=tuple(5 * v for v in draw(vals)))


@st.composite
def _case(draw):
    """Obstacles placed on or near a random cubic path at random times, so that about half
    the paths touch a set: a certificate that is wrong shows up."""
    t_goal = draw(st.floats(0.8, 2.0))
    path = BSplinePath(4, 5, t_goal=t_goal)
    x = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6)))
    obstacles = []
    for i in range(draw(st.integers(1, 3))):
        tc = draw(st.floats(0.0, t_goal))
        cx, cy = path.positions(x[None], np.array([tc]))[0, 0]
        off = draw(st.floats(0.02, 0.15))
        ang = draw(st.floats(0.0, 2 * np.pi))
        obstacles.append(Obstacle(
            f"O{i}", draw(st.floats(0.005, 0.05)), draw(st.floats(0.005, 0.05)),
            Sinusoid(cx + off * np.cos(ang), ((draw(st.floats(0.0, 0.05)), 1.3, 0.0),)),
            Sinusoid(cy + off * np.sin(ang), ((draw(st.floats(0.0, 0.05)), 0.7, 1.0),)),
            Sinusoid(draw(st.floats(0.0, 3.0)), ((draw(st.floats(0.0, 1.0)), 2.0, 0.0),)),
            uncertainty=draw(_model())))
    horizon = t_goal + draw(st.floats(0.0, 1.0))
    if draw(st.booleans()):
        # the failure the rates prevent: a set that grows into the robot waiting at the goal
        # shortly before the horizon, between two refinement midpoints
        r, gap = draw(st.floats(0.005, 0.05)), draw(st.floats(0.01, 0.1))
        horizon = max(horizon, t_goal + 0.2)
        # inside for the last 0.01 %-0.7 % of the wait: less than one of certify's first
        # intervals, so no first midpoint need be inside
        t_touch = horizon - draw(st.floats(1e-4, 7e-3)) * (horizon - t_goal)
        obstacles.append(Obstacle("W", r, r, Sinusoid(1.0 + r + gap), Sinusoid(1.0),
                                  Sinusoid(0.0),
                                  uncertainty=Growing(h_rate=gap / max(t_touch, 1e-3))))
    sc = Scenario(obstacles=tuple(obstacles), domain=(-1.0, 2.0, -1.0, 2.0), horizon=horizon)
    # a window: the whole horizon, or a piece of it (ending at the horizon half the time,
    # where the growing disc waits)
    w0 = draw(st.sampled_from([0.0, draw(st.floats(0.0, horizon - 0.05))]))
    w1 = draw(st.sampled_from([horizon, draw(st.floats(w0 + 0.02, horizon))]))
    return sc, path, x, draw(st.sampled_from(["box", "hull", "exact"])), (w0, w1)


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(_case())
def test_no_certified_path_has_a_sample_inside_a_changing_set(case):
    sc, path, x, safe_set, window = case
    c = certify(sc, x, path=path, safe_set=safe_set, window=window)
    if not c.certified:
        return
    t = np.arange(window[0], window[1], 1e-5)
    p = path.positions(x[None], t)[0]
    for o in sc.obstacles:
        # the oracle: the set's margin function with each time's own bounds, at every sample
        assert _inside(o, p, t, safe_set).size == 0, o.name


#: The safe sets, each inside the one before it (the hull is the box cut by a polygon, the
#: exact set the hull cut by the rotation pieces' union: ``ellipse_planner.safe_sets``).
NESTED = ("box", "hull", "exact")


def _inside(obstacle, p, t, safe_set):
    """The samples ``t`` [s] at which the robot at ``p`` is inside the obstacle's
    ``safe_set``: its margin function ``> 0``, evaluated where the sets around it say inside.

    The box's margin function costs a few percent of the exact set's per sample; the nesting
    is checked on every 101st sample, where all three are evaluated.
    """
    every = np.arange(0, t.size, 101)
    vals = [safe_set_value(obstacle, p[every, 0], p[every, 1], t[every], s) for s in NESTED]
    assert (vals[1] <= vals[0]).all() and (vals[2] <= vals[1]).all(), obstacle.name
    idx = np.arange(t.size)
    for s in NESTED[:NESTED.index(safe_set) + 1]:
        idx = idx[safe_set_value(obstacle, p[idx, 0], p[idx, 1], t[idx], s) > 0]
    return idx


def test_the_oracle_finds_the_samples_inside_each_set():
    """``_inside`` against the margin function at every sample, on a path through an
    obstacle: the same samples for every safe set."""
    sc = paper_scenario()
    t = np.linspace(0.0, 10.0, 20_001)
    p = SplinePath.paper().positions(X0[None], t)[0]
    crossed = set()
    for o in sc.obstacles:
        for s in NESTED:
            full = np.flatnonzero(safe_set_value(o, p[:, 0], p[:, 1], t, s) > 0)
            assert np.array_equal(_inside(o, p, t, s), full), (o.name, s)
            crossed |= {s} if full.size else set()
    assert crossed == set(NESTED)  # X0 enters some obstacle's every safe set


def test_certify_proves_any_window():
    """The still disc that grows into the waiting robot from 9.99 s: clear on any window
    that ends before, not on one that reaches it; a window before the family's start is the
    robot standing at its start."""
    sc = _goal_scene(Growing(h_rate=SIGMA))
    assert certify(sc, X_LINE, path=PATH, window=(0.0, 9.98)).certified
    assert certify(sc, X_LINE, path=PATH, window=(4.0, 9.9)).certified
    late = certify(sc, X_LINE, path=PATH, window=(9.5, 10.0))
    assert not late.certified and 9.989 < late.t_fail < 9.9901
    later = PATH.starting(2.0, PATH.start, t_goal=7.0)
    assert certify(sc, X_LINE, path=later, window=(-5.0, 9.0)).certified
    with pytest.raises(ValueError, match="t0 < t1"):
        certify(sc, X_LINE, path=PATH, window=(3.0, 3.0))
    with pytest.raises(ValueError, match="two finite times"):
        certify(sc, X_LINE, path=PATH, window=(0.0, np.inf))


# --- the paper's box, constant bounds ----------------------------------------------------


def test_sampling_misses_a_collision_that_certify_catches():
    # A small static obstacle on the path, between the samples t = 1.00 s and 1.01 s.
    p = SplinePath.paper()
    centre = p.positions(X0[None], [1.005])[0, 0]
    tiny = Obstacle("tiny", 0.0004, 0.0004, Sinusoid(centre[0]), Sinusoid(centre[1]),
                    Sinusoid(0.0))
    sc = Scenario(obstacles=(tiny,))
    obj = Objective(sc, dt=0.01)
    assert obj.collisions(X0[None])[0] == 0  # the paper's sampled check passes
    cert = certify(sc, X0)
    assert not cert.certified and cert.reason == "collision" and cert.obstacle == "tiny"
    assert 1.0 < cert.t_fail < 1.005


def test_certify_proves_a_clear_path_and_finds_first_entry():
    sc = paper_scenario()
    obj = Objective(sc)
    cert = certify(sc, X0)
    f = obj.obstacle_function(X0[None])[0]
    first_sample = obj.t[np.argmax(f > 0)]
    assert not cert.certified and cert.reason == "collision"
    assert first_sample - 0.01 <= cert.t_fail <= first_sample
    empty = Scenario(obstacles=())
    assert certify(empty, X0).certified


def test_certified_clearance_is_a_lower_bound_of_dense_sampling():
    sc = paper_scenario()
    res = plan(sc, rng=1)
    assert res.certified
    t = np.linspace(0, 7, 700_001)
    pos = SplinePath.paper().positions(res.x[None], t)[0]
    f = np.max([safe_set_value(o, pos[:, 0], pos[:, 1], t) for o in sc.obstacles], axis=0)
    assert -f.max() >= res.certificate.clearance


def test_a_free_arrival_past_its_bound_is_certified_while_it_still_moves():
    """Issue 21, item 3: ``x[-1] = 6`` with ``t_goal = 5`` used to be checked as a wait at
    speed 0 on [5, horizon] while the robot still moved; a small box on the path at 5.47 s
    was "proved" clear.  The motion now lasts until the path's own arrival."""
    path = BSplinePath(4, 7, t_goal=5.0, free_arrival=True)
    x = np.r_[np.linspace(0.15, 0.85, 5), np.linspace(0.15, 0.85, 5), 6.0]
    c = path.positions(x[None], [5.47])[0, 0]
    o = Obstacle("B", 0.002, 0.002, Sinusoid(c[0]), Sinusoid(c[1]), Sinusoid(0.0),
                 h=0.002, k=0.002)
    cert = certify(Scenario(obstacles=(o,)), x, path=path)
    assert not cert.certified and cert.reason == "collision" and 5.4 < cert.t_fail < 5.47
    with pytest.raises(ValueError, match="not after the family's start"):
        certify(Scenario(obstacles=(o,)), np.r_[x[:-1], 0.0], path=path)
