"""Path families (§2, §4), mirrors :mod:`ellipse_planner.paths`: the paper's family, and
families started at any moment (issue 20, item 3): a clamped B-spline from
``(t0, position, velocity)``, with the goal or a free end.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ellipse_planner.paths import BSplinePath, SplinePath

coord = st.floats(-1.0, 2.0)
X0 = np.array([0.3, 0.6, 0.9, 0.05, 0.3, 0.7])  # the paper's six coefficients


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 6), st.integers(0, 4), st.floats(0.0, 20.0), st.floats(0.5, 10.0),
       st.booleans(), st.data())
def test_a_later_start_is_the_same_path_shifted_in_time(order, extra, t0, duration, free,
                                                          data):
    n = max(order, 3) + extra
    base = BSplinePath(order, n, t_goal=duration, free_arrival=free)
    later = base.starting(t0, base.start, t_goal=t0 + duration)
    x = np.array(data.draw(st.lists(coord, min_size=2 * (n - 2), max_size=2 * (n - 2))))
    if free:
        T = data.draw(st.floats(base.t_min, duration))
        x, x_later = np.r_[x, T], np.r_[x, t0 + T]
    else:
        x_later = x
    tau = np.linspace(-1.0, duration + 1.0, 37)
    np.testing.assert_allclose(later.positions(x_later[None], t0 + tau),
                               base.positions(x[None], tau), rtol=0, atol=1e-12)
    np.testing.assert_allclose(later.speed_bound(x_later[None]), base.speed_bound(x[None]),
                               rtol=1e-12)
    assert later.length(x_later[None]) == pytest.approx(base.length(x[None])[0], rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 6), st.integers(1, 4), st.floats(0.0, 9.0), st.booleans(),
       st.tuples(coord, coord), st.tuples(st.floats(-2, 2), st.floats(-2, 2)), st.data())
def test_a_start_velocity_is_the_velocity_at_t0(order, extra, t0, free, start, v0, data):
    n = max(order, 3) + extra
    fam = BSplinePath(order, n, t_goal=10.0, free_arrival=free, t0=t0, start=start,
                      start_velocity=v0)
    m = n - 3  # P_1 follows from the velocity
    assert fam.n_free == 2 * m + int(free)
    x = np.array(data.draw(st.lists(coord, min_size=2 * m, max_size=2 * m)))
    if free:
        x = np.r_[x, data.draw(st.floats(fam.t_min, 10.0))]
    np.testing.assert_array_equal(fam.positions(x[None], [t0])[0, 0], start)
    np.testing.assert_allclose(fam.velocities(x[None], [t0])[0, 0], v0, rtol=1e-9, atol=1e-9)
    # one-sided finite differences from the right agree, extrapolated to h -> 0: a plain
    # difference errs by h |p''| / 2, which a short span makes large (t0 = 9, arrival at
    # 9.0625 s: 0.007 at h = 1e-6), while the velocity itself is exact
    h = 1e-6
    fd = [(fam.positions(x[None], [t0 + s])[0, 0] - np.asarray(start)) / s for s in (h, h / 2)]
    np.testing.assert_allclose(2 * fd[1] - fd[0], v0, rtol=0,
                               atol=1e-3 * (1 + np.abs(v0).max()) * n)
    assert fam.speed_bound(x[None])[0] >= np.hypot(*v0) * (1 - 1e-12)  # Q_0 is v0
    assert not fam.supports_refinement


def test_a_start_velocity_holds_on_a_short_span():
    # The case hypothesis found (a fresh clone's make test): order 4, started at t0 = 9 s,
    # arriving at 9.0625 s with a control point 2 away; the velocity at t0 is exact.
    fam = BSplinePath(4, 6, t_goal=10.0, free_arrival=True, t0=9.0, start=(0.0, 0.0),
                      start_velocity=(0.0, 0.0))
    x = np.array([0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 9.0625])
    np.testing.assert_allclose(fam.velocities(x[None], [9.0])[0, 0], 0.0, atol=1e-12)
    fd = [(fam.positions(x[None], [9.0 + s])[0, 0]) / s for s in (1e-6, 5e-7)]
    assert abs(fd[0][1]) > 1e-3  # a plain difference sees the curvature
    np.testing.assert_allclose(2 * fd[1] - fd[0], 0.0, atol=1e-6)


def test_a_free_terminal_makes_the_end_a_decision_variable():
    fam = BSplinePath(4, 6, t_goal=5.0, t0=3.0, terminal="free")
    assert fam.n_free == 2 * 5
    x = np.r_[np.linspace(0.1, 0.5, 5), np.linspace(0.2, 0.6, 5)]
    np.testing.assert_array_equal(fam.end_points(x[None])[0], [0.5, 0.6])
    np.testing.assert_array_equal(fam.positions(x[None], [5.0, 6.0])[0],
                                  [[0.5, 0.6], [0.5, 0.6]])  # it waits at its end


def test_zero_start_is_the_old_family_bit_for_bit():
    rng = np.random.default_rng(0)
    for free in (False, True):
        a = BSplinePath(5, 9, t_goal=7.0, free_arrival=free)
        b = BSplinePath(5, 9, t_goal=7.0, free_arrival=free, t0=0.0)
        x = rng.uniform(0, 1, (4, a.n_free))
        if free:
            x[:, -1] = rng.uniform(a.t_min, 7.0, 4)
        t = np.linspace(0, 10, 1001)
        assert a.supports_refinement
        np.testing.assert_array_equal(a.positions(x, t), b.positions(x, t))


def test_families_that_cannot_start_later_say_so():
    with pytest.raises(ValueError, match="SplinePath starts at t = 0"):
        SplinePath.paper().starting(1.0, (0.0, 0.0))
    with pytest.raises(ValueError, match="t_goal must be a finite time > t0"):
        BSplinePath(4, 6, t_goal=3.0, t0=3.0)
    with pytest.raises(ValueError, match="start_velocity must be a finite"):
        BSplinePath(4, 6, start_velocity=(np.nan, 0.0))
    with pytest.raises(ValueError, match="terminal must be"):
        BSplinePath(4, 6, terminal="anywhere")
    with pytest.raises(ValueError, match="leaves no free control point"):
        BSplinePath(2, 3, start_velocity=(0.0, 0.0))


@settings(max_examples=40, deadline=None)
@given(st.integers(3, 6), st.integers(1, 3), st.floats(0.0, 5.0), st.booleans(), st.data())
def test_warm_start_recovers_a_path_the_family_can_draw(order, extra, t0, velocity, data):
    """Shifting a path onto a family that can represent it returns its parameters (the
    least-squares fit is exact up to rounding)."""
    n = order + extra
    v0 = (0.3, -0.2) if velocity else None
    fam = BSplinePath(order, n, t_goal=t0 + 6.0, free_arrival=True, t0=t0,
                      start=(0.1, 0.2), start_velocity=v0)
    m = fam.n_free - 1
    x = np.r_[data.draw(st.lists(coord, min_size=m, max_size=m)),
              data.draw(st.floats(fam.t_min + 0.1, fam.t_goal))]
    twin = BSplinePath(order, n, t_goal=t0 + 6.0, free_arrival=True, t0=t0,
                       start=(0.1, 0.2), start_velocity=v0)
    np.testing.assert_allclose(twin.warm_start(fam, x), x, rtol=0, atol=1e-8)
    assert fam.warm_start(fam, x) is not None


def test_warm_start_onto_a_later_start_follows_the_old_path():
    first = BSplinePath(4, 7, t_goal=7.0)
    x = np.r_[np.linspace(0.1, 0.9, 5) ** 2, np.linspace(0.1, 0.9, 5)]
    p = first.positions(x[None], [3.0])[0, 0]
    v = first.velocities(x[None], [3.0])[0, 0]
    later = first.starting(3.0, p, v)
    y = later.warm_start(first, x)
    t = np.linspace(3.0, 7.0, 201)
    gap = np.abs(later.positions(y[None], t)[0] - first.positions(x[None], t)[0]).max()
    assert gap < 0.02  # the same route, within what 4 free control points can follow
    with pytest.raises(ValueError, match="cannot warm-start"):
        SplinePath.paper().warm_start(first, x)


# --- the paper's family -------------------------------------------------------------------


def test_paper_path_goal_coefficient_and_timing():
    p = SplinePath.paper()
    assert (p.n_basis, p.n_free, p.t_goal) == (4, 6, 7.0)
    coef = p.coefficients(X0)
    np.testing.assert_allclose(coef[0, :, 3], 2.0 - coef[0, :, 2])  # x_N = 2 - x_{N-1}
    pos = p.positions(X0, [0.0, 2.0, 4.0, 6.0, 7.0, 9.0])[0]
    np.testing.assert_allclose(pos, [[0, 0], [0.3, 0.05], [0.6, 0.3], [0.9, 0.7], [1, 1], [1, 1]],
                               atol=1e-15)


@pytest.mark.parametrize("order, knots", [(2, np.arange(0, 11, 2.0)), (3, np.arange(0, 11, 2.0)),
                                          (4, np.linspace(0, 12, 10)), (3, [0, 1, 3, 4, 7, 9, 10])])
def test_other_orders_reach_start_and_goal(order, knots):
    p = SplinePath(knots=knots, order=order, start=(0.1, 0.2), goal=(0.9, 0.7))
    x = np.random.default_rng(0).uniform(0, 1, (30, p.n_free))
    pos = p.positions(x, [0.0, p.t_goal, p.t_goal + 1.0])
    np.testing.assert_allclose(pos[:, 0], [[0.1, 0.2]] * 30, atol=1e-12)
    np.testing.assert_allclose(pos[:, 1], [[0.9, 0.7]] * 30, atol=1e-12)
    np.testing.assert_allclose(pos[:, 2], pos[:, 1])


def test_positions_are_vectorized_and_match_scipy_bspline():
    from scipy.interpolate import BSpline

    p = SplinePath.paper()
    x = np.random.default_rng(1).uniform(0, 1, (7, 6))
    t = np.linspace(2, 7, 51)
    pos = p.positions(x, t)
    assert pos.shape == (7, 51, 2)
    coef = p.coefficients(x)
    ref = BSpline(p.knots, coef[3, 0], 1)(t)
    np.testing.assert_allclose(pos[3, :, 0], ref, atol=1e-14)


def test_speed_bound_bounds_the_speed():
    for p in (SplinePath.paper(), SplinePath(order=3), SplinePath(order=4,
                                                                    knots=np.linspace(0, 12, 9))):
        x = np.random.default_rng(2).uniform(0, 1, (40, p.n_free))
        t = np.linspace(0, p.t_goal, 40001)
        pts = p.positions(x, t)
        speed = np.hypot(*np.diff(pts, axis=1).transpose(2, 0, 1)).max(axis=1) / (t[1] - t[0])
        assert np.all(speed <= p.speed_bound(x) * (1 + 1e-9))


def test_path_bad_input():
    with pytest.raises(ValueError, match="x must have shape"):
        SplinePath.paper().coefficients(np.zeros((2, 5)))
    with pytest.raises(ValueError, match="t_goal"):
        SplinePath(t_goal=9.5)
    with pytest.raises(ValueError, match="knots"):
        SplinePath(knots=[0, 2, 1, 4, 6])
