"""No false certificate from any path family (issue 21, items 1-4), against an independent
oracle: the curve from scipy's ``BSpline`` on knots built here, not the family's own
``positions()``, and the box from the paper's formula (``geometry.uncertain_box``).

- item 1: ``BSplinePath`` evaluated the power basis at every order, whose error grows to 5e-4
  at order 30; now de Boor's recursion above ``POWER_BASIS_MAX_ORDER``, orders up to
  ``MAX_ORDER``, and ``certify`` proves clearance beyond the stated ``position_error``;
- item 2: ``SplinePath`` accepted a knot repeated ``order`` times (the path jumps there);
- item 3: a free arrival past its bound (x[-1] > t_goal) was certified as a wait while the
  robot still moved (also ``test_certify``);
- item 4: ``plan(mode="paper", v_max=...)`` must not report a path over the speed limit.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline

from ellipse_planner import certify, plan
from ellipse_planner.gallery import gallery_scenario
from ellipse_planner.geometry import uncertain_box
from ellipse_planner.paths import (
    MAX_CONTROL_POINTS,
    MAX_ORDER,
    POSITION_RTOL,
    POWER_BASIS_MAX_ORDER,
    BSplinePath,
    SplinePath,
)
from ellipse_planner.safe_sets import safe_set_value
from ellipse_planner.scenario import Obstacle, Scenario, Sinusoid
from ellipse_planner.uncertainty import Bounded, Growing

# --- the oracle ---------------------------------------------------------------------------


def _clamped_knots(order, n):
    """The clamped uniform knots on [0, 1], built here (not read from the family)."""
    return np.r_[np.zeros(order), np.linspace(0.0, 1.0, n - order + 2)[1:-1], np.ones(order)]


def oracle_positions(path, x, t):
    """Positions ``(T, 2)`` of one path at times ``t``, by scipy's ``BSpline``: the robot
    stands at its start before ``t0`` and at its last control point after the arrival."""
    t = np.asarray(t, dtype=float)
    if isinstance(path, BSplinePath):
        pts = path.control_polygon(x[None])[0]
        t0, arrival = path.t0, float(path.arrival_time(x[None])[0])
        spline = BSpline(_clamped_knots(path.order, path.n_control), pts, path.order - 1)
        s = np.clip((t - t0) / (arrival - t0), 0.0, 1.0)
        out = spline(s)
        out[t <= t0] = path.start
        out[t >= arrival] = pts[-1]
        return out
    # SplinePath: start + sum c_i B_i(min(t, t_goal)) on its unclamped knots, padded on the
    # left with order - 1 knots and zero coefficients so that scipy's base interval starts
    # at knots[0] (each B_i depends only on its own knots)
    k = path.order
    coef = path.coefficients(x[None])[0].T  # (N, 2)
    knots = np.r_[path.knots[0] - np.arange(k - 1, 0, -1), path.knots]
    spline = BSpline(knots, np.r_[np.zeros((k - 1, 2)), coef], k - 1)
    return path.start + spline(np.clip(t, path.knots[0], path.t_goal))


def oracle_speed(path, x, t):
    """Speeds ``(T,)`` [length/s] while moving, by scipy's derivative."""
    if isinstance(path, BSplinePath):
        pts = path.control_polygon(x[None])[0]
        t0, arrival = path.t0, float(path.arrival_time(x[None])[0])
        d = BSpline(_clamped_knots(path.order, path.n_control), pts, path.order - 1).derivative()
        s = (t - t0) / (arrival - t0)
        v = np.hypot(*d(np.clip(s, 0, 1)).T) / (arrival - t0)
        return np.where((s >= 0) & (s <= 1), v, 0.0)
    k = path.order
    coef = path.coefficients(x[None])[0].T
    knots = np.r_[path.knots[0] - np.arange(k - 1, 0, -1), path.knots]
    d = BSpline(knots, np.r_[np.zeros((k - 1, 2)), coef], k - 1).derivative()
    return np.where(t <= path.t_goal, np.hypot(*d(np.clip(t, path.knots[0], path.t_goal)).T),
                    0.0)


def oracle_inside(obstacle, p, t, safe_set):
    """Where the samples ``p`` (T, 2) at ``t`` are inside the safe set: the paper's box from
    its formula, computed here; the hull and exact sets from their margin function, evaluated
    where the box says inside (each is the box cut by polygons, ``ellipse_planner.safe_sets``:
    the nesting is checked on every 101st sample)."""
    xc, yc, th = obstacle.nominal(t)
    h, k, tb = obstacle.bounds(t)
    a_rb, b_rb = uncertain_box(obstacle.a, obstacle.b, th, h, k, tb)
    dx, dy = p[:, 0] - xc, p[:, 1] - yc
    u = dx * np.cos(th) + dy * np.sin(th)
    v = -dx * np.sin(th) + dy * np.cos(th)
    inside = (np.abs(u) < a_rb) & (np.abs(v) < b_rb)
    if safe_set == "box":
        return inside
    every = np.arange(0, t.size, 101)
    sampled = safe_set_value(obstacle, p[every, 0], p[every, 1], t[every], safe_set) > 0
    assert not (sampled & ~inside[every]).any(), (obstacle.name, safe_set, "outside the box")
    idx = np.flatnonzero((np.abs(u) < a_rb + 1e-12) & (np.abs(v) < b_rb + 1e-12))  # rounding
    inside[:] = False
    inside[idx] = safe_set_value(obstacle, p[idx, 0], p[idx, 1], t[idx], safe_set) > 0
    return inside


def assert_truly_clear(scenario, path, x, window, safe_set="box", v_max=None, step=2e-5):
    t = np.arange(window[0], window[1], step)
    p = oracle_positions(path, x, t)
    for o in scenario.obstacles:
        inside = oracle_inside(o, p, t, safe_set)
        assert not inside.any(), (o.name, t[inside][:3])
    if v_max is not None:
        assert oracle_speed(path, x, t).max() <= v_max * (1 + 1e-12)


# --- item 1: the evaluation at every accepted order ---------------------------------------


@pytest.mark.parametrize("order", range(2, MAX_ORDER + 1))
def test_positions_are_within_the_stated_error_of_scipy_at_every_accepted_order(order):
    # Before: the power basis at every order, 2.3e-12 off at order 12 and 2.7e-10 at 16.
    rng = np.random.default_rng(order)
    for n in sorted({max(order, 3), order + 1, order + 5}):
        for kw in ({}, {"free_arrival": True}, {"t0": 1.5, "start_velocity": (0.3, -0.2)},
                   {"free_arrival": True, "terminal": "free"}):
            try:
                path = BSplinePath(order, n, t_goal=7.0, **kw)
            except ValueError:  # too few control points for a start velocity
                continue
            x = rng.uniform(-1.0, 2.0, (5, path.n_free))
            if path.free_arrival:
                x[:, -1] = rng.uniform(path.t_min, path.t_goal, 5)
            t = np.linspace(-0.5, 8.0, 1501)
            pos = path.positions(x, t)
            err = path.position_error(x)
            for i in range(5):
                ref = oracle_positions(path, x[i], t)
                assert np.abs(pos[i] - ref).max() <= err[i], (n, kw)
            assert (err >= POSITION_RTOL).all()


def test_the_power_basis_is_used_only_where_it_is_accurate():
    # the threshold's reason: the power basis one order above it is already worse than the
    # stated accuracy would allow at high orders; de Boor's recursion is not
    assert 2 <= POWER_BASIS_MAX_ORDER < MAX_ORDER
    path = BSplinePath(MAX_ORDER, MAX_ORDER + 4, free_arrival=True)
    x = np.random.default_rng(3).uniform(0, 1, (3, path.n_free))
    x[:, -1] = 6.0
    t = np.linspace(0, 7, 3001)
    ref = np.array([oracle_positions(path, xi, t) for xi in x])
    assert np.abs(path.positions(x, t) - ref).max() < 1e-14


def test_orders_and_control_points_beyond_the_limits_are_refused_naming_them():
    with pytest.raises(ValueError, match=f"order must be <= {MAX_ORDER}"):
        BSplinePath(MAX_ORDER + 1, MAX_ORDER + 2)
    with pytest.raises(ValueError, match=f"control_points must be <= {MAX_CONTROL_POINTS}"):
        BSplinePath(4, MAX_CONTROL_POINTS + 1)
    BSplinePath(MAX_ORDER, MAX_CONTROL_POINTS)  # the largest accepted builds


def test_plan_at_order_30_is_refused_in_one_line():
    # Before: 311 s, then success with a path that enters E3's box by 0.0078.
    out = subprocess.run([sys.executable, "-m", "ellipse_planner", "plan", "--path", "bspline",
                          "--order", "30", "--control-points", "30", "--free-arrival",
                          "--v-max", "1.5", "--json"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "order" in lines[0] and "30" in lines[0]


def test_a_box_on_the_goal_is_not_certified_at_the_highest_order():
    # The case at order 30 (clearance 5.6e-4 "proved" with the path ending inside):
    # at the largest accepted order, a box of half-width 0.03 on the goal is a collision.
    o = Obstacle("G", 0.03, 0.03, Sinusoid(1.0), Sinusoid(1.0), Sinusoid(0.0))
    sc = Scenario(obstacles=(o,), domain=(0, 1.2, 0, 1.2))
    path = BSplinePath(MAX_ORDER, MAX_ORDER, free_arrival=True)
    x = np.r_[np.linspace(0, 1, MAX_ORDER)[1:-1], np.linspace(0, 1, MAX_ORDER)[1:-1], 6.0]
    c = certify(sc, x, path=path)
    assert not c.certified and c.reason == "collision"


# --- item 2: knot multiplicity --------------------------------------------------------------


def test_a_knot_repeated_order_times_is_refused():
    # Before: accepted, and with a 0.02 box on the point the path jumped past, certify
    # reported clearance >= 0.165.
    with pytest.raises(ValueError, match="4 is repeated 2 times"):
        SplinePath(knots=(0, 2, 4, 4, 4.001, 4.001, 6, 8, 10), order=2)
    with pytest.raises(ValueError, match="repeated 3 times"):
        SplinePath(knots=(0, 2, 3, 3, 3, 6, 8, 10, 12), order=3)
    with pytest.raises(ValueError, match="order must be >= 2"):
        SplinePath(order=1)
    # after t_goal the robot waits: a clamped end there is harmless
    SplinePath(knots=(0, 2, 4, 6, 10, 10), order=2, t_goal=7.0)


def test_a_knot_repeated_below_the_order_is_continuous_and_bounded():
    path = SplinePath(knots=(0, 2, 4, 4, 4.001, 6, 8, 10, 12), order=3)
    x = np.random.default_rng(0).uniform(0, 1, (20, path.n_free))
    t = np.linspace(0, path.t_goal, 200001)
    v = path.speed_bound(x)
    for i in range(20):
        p = oracle_positions(path, x[i], t)
        assert np.abs(path.positions(x[i:i + 1], t)[0] - p).max() <= path.position_error(
            x[i:i + 1])[0]
        step = np.hypot(*np.diff(p, axis=0).T).max()
        assert step <= v[i] * (t[1] - t[0]) * (1 + 1e-9)  # no jump faster than the bound


# --- item 4: the speed limit in every mode --------------------------------------------------


@pytest.mark.parametrize("mode", ["paper", "certified"])
def test_every_mode_honours_the_speed_limit(mode):
    # Before: mode "paper" with v_max 0.15 reported success and certified at speed 0.202.
    # 0.15 cannot reach the goal by 7 s at all (sqrt(2) / 7 = 0.202): refused up front
    # (issue 23, item 4); 0.21 can in principle, and a faster path is never a success.
    sc = gallery_scenario("crowd", n_obstacles=3)
    with pytest.raises(ValueError, match="needs at least 0.202 length/s"):
        plan(sc, mode=mode, v_max=0.15, rng=0)
    res = plan(sc, mode=mode, v_max=0.21, rng=0)
    assert not (res.success and res.speed_bound > 0.21)
    if not res.certified:
        assert "speed" in res.message


def test_a_start_velocity_over_the_limit_is_refused():
    path = BSplinePath(4, 7, t_goal=7.0, free_arrival=True)
    sc = gallery_scenario("crowd", n_obstacles=3)
    with pytest.raises(ValueError, match="below the start velocity's speed 0.5"):
        plan(sc, path=path, v_max=0.4, start_velocity=(0.3, 0.4), window=(1.0, 10.0),
             start=(0.1, 0.1))


@pytest.mark.parametrize("mode", ["paper", "certified"])
@pytest.mark.parametrize("family", ["paper", "bspline-4", "bspline-9"])
def test_certified_plans_are_clear_by_the_independent_oracle(mode, family):
    # a scene where both modes certify most families (the paper's family in mode "paper"
    # finds a sampled-safe path that grazes a box: it must say so, not succeed)
    sc = gallery_scenario("crowd", n_obstacles=5)
    path = {"paper": None,
            "bspline-4": BSplinePath(4, 7, free_arrival=True, t_goal=7.0),
            "bspline-9": BSplinePath(9, 11, t_goal=7.0)}[family]
    res = plan(sc, mode=mode, path=path, v_max=1.5, rng=0)
    assert res.success == res.certified, res.message
    if res.certified:
        assert_truly_clear(sc, res.path, np.asarray(res.x), (0.0, sc.horizon), v_max=1.5)
    else:
        assert "not certified" in res.message


# --- the extended soundness test --------------------------------------------------------


@st.composite
def _family(draw):
    if draw(st.integers(0, 3)) == 0:  # the paper's family generalised: unclamped knots
        order = draw(st.integers(2, 5))
        gaps = draw(st.lists(st.sampled_from([0.0, 1e-3, 0.4, 1.0, 2.0]), min_size=order + 3,
                             max_size=order + 6))
        knots = np.r_[0.0, np.cumsum(np.r_[1.0, gaps])]
        # repeats beyond order - 1 are refused (test above): keep the drawable ones
        values, counts = np.unique(knots, return_counts=True)
        if (counts >= order).any():
            knots = np.r_[0.0, np.cumsum(np.r_[1.0, np.maximum(gaps, 0.4)])]
        try:
            return SplinePath(knots=knots, order=order)
        except ValueError:
            return SplinePath(knots=np.arange(order + 5, dtype=float), order=order)
    order = draw(st.integers(2, MAX_ORDER))
    n = draw(st.integers(max(order, 4), min(order + 6, MAX_CONTROL_POINTS)))
    t0 = draw(st.sampled_from([0.0, 0.5]))
    kw = dict(t0=t0, t_goal=t0 + draw(st.floats(0.8, 2.5)),
              free_arrival=draw(st.booleans()), terminal=draw(st.sampled_from(["goal", "free"])))
    if draw(st.booleans()):
        kw["start_velocity"] = (draw(st.floats(-0.5, 0.5)), draw(st.floats(-0.5, 0.5)))
    return BSplinePath(order, n, **kw)


@st.composite
def _case(draw):
    """A family of any accepted order (and the unclamped one with repeated knots), a random
    path, arrival times at and beyond the bounds, and boxes placed on or near the path at
    random times, so that about half the paths touch one."""
    path = draw(_family())
    x = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=path.n_free,
                               max_size=path.n_free)))
    if getattr(path, "free_arrival", False):
        x[-1] = draw(st.sampled_from([path.t_min, path.t_goal, path.t_goal + 0.3,
                                      draw(st.floats(path.t_min, path.t_goal))]))
    arrival = float(path.arrival_time(x[None])[0])
    t_first = float(path.t0 if isinstance(path, BSplinePath) else path.knots[0])
    obstacles = []
    for i in range(draw(st.integers(1, 3))):
        tc = draw(st.floats(t_first, arrival))
        cx, cy = oracle_positions(path, x, np.array([tc]))[0]
        off = draw(st.sampled_from([0.0, draw(st.floats(0.0, 0.1))]))
        ang = draw(st.floats(0.0, 2 * np.pi))
        unc = (Bounded(h=draw(st.floats(0, 0.02)), k=draw(st.floats(0, 0.02)),
                       theta_bound=draw(st.floats(0, 1.0))) if draw(st.booleans()) else
               Growing(h=0.005, k=0.005, theta_bound=0.1, h_rate=draw(st.floats(0, 0.03)),
                       k_rate=draw(st.floats(0, 0.03)), theta_bound_rate=0.2))
        obstacles.append(Obstacle(
            f"O{i}", draw(st.floats(0.002, 0.04)), draw(st.floats(0.002, 0.04)),
            Sinusoid(cx + off * np.cos(ang), ((draw(st.floats(0.0, 0.05)), 1.3, 0.0),)),
            Sinusoid(cy + off * np.sin(ang), ((draw(st.floats(0.0, 0.05)), 0.7, 1.0),)),
            Sinusoid(draw(st.floats(0.0, 3.0)), ((draw(st.floats(0.0, 1.0)), 2.0, 0.0),)),
            uncertainty=unc))
    horizon = max(arrival, path.t_goal) + draw(st.floats(0.05, 0.5))
    sc = Scenario(obstacles=tuple(obstacles), domain=(-1.0, 2.0, -1.0, 2.0), horizon=horizon)
    return sc, path, x, draw(st.sampled_from(["box", "hull", "exact"]))


CASE_WORK = 250_000  # certify's max_evaluations for the random cases below


@settings(max_examples=150, deadline=None)
@given(_case())
def test_no_certified_path_of_any_family_enters_a_set_by_scipy(case):
    sc, path, x, safe_set = case
    t_first = float(path.t0 if isinstance(path, BSplinePath) else path.knots[0])
    v_max = 1e9 if isinstance(path, SplinePath) else 50.0
    # An eighth of certify's default work: in 600 draws (hypothesis seeds 11-14) the 38
    # certified paths took at most 65 854 evaluations, and the slowest draws were failures
    # that run the proof of the *earliest* collision to 2 million (one draw of an unclamped
    # spline with a 1e-3 knot gap, against the exact set under growing uncertainty: 140 s
    # in make test).  Past this budget the result is "work limit", never "certified".
    c = certify(sc, x, path=path, safe_set=safe_set, v_max=v_max, max_evaluations=CASE_WORK)
    if not c.certified:
        assert c.reason in ("collision", "unresolved", "work limit", "speed limit"), c
        assert c.evaluations <= CASE_WORK
        return
    assert_truly_clear(sc, path, x, (t_first, sc.horizon), safe_set, v_max=v_max, step=1e-4)


def test_cli_names_the_speed_an_impossible_limit_needs(capsys):
    # Before: exit 1 with "could not prove clearance near t = 0 s with None, min_step
    # reached" (issue 23, item 4).
    from ellipse_planner import cli

    assert cli.main(["plan", "--v-max", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "v_max = 0.1" in err[0] and "needs at least 0.202" in err[0]
