"""Uncertainty models (issue 20, item 1): bounds at any time, rigorous rates, scaling, the
file table's keys and their round trip, and one registry that refuses duplicates."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ellipse_planner.uncertainty import (
    UNCERTAINTY_MODELS,
    Bounded,
    Growing,
    Tabulated,
    Uncertainty,
    exact_degrees,
    get_uncertainty_model,
    register_uncertainty_model,
    uncertainty_from_dict,
)

bound = st.floats(0.0, 0.5, allow_nan=False)
rate = st.floats(0.0, 0.2, allow_nan=False)


@st.composite
def growing(draw):
    h, k, th = draw(bound), draw(bound), draw(st.floats(0.0, 2.0))
    caps = {}
    for name, floor in (("h_max", h), ("k_max", k), ("theta_bound_max", th)):
        if draw(st.booleans()):
            caps[name] = floor + draw(st.floats(0.0, 1.0))
    return Growing(h=h, k=k, theta_bound=th, h_rate=draw(rate), k_rate=draw(rate),
                   theta_bound_rate=draw(rate), t_ref=draw(st.floats(-5.0, 20.0)), **caps)


@st.composite
def tabulated(draw):
    n = draw(st.integers(1, 8))
    gaps = draw(st.lists(st.floats(0.01, 3.0), min_size=n, max_size=n))
    t = np.cumsum(gaps) - gaps[0] + draw(st.floats(-2.0, 5.0))
    vals = [draw(st.lists(bound, min_size=n, max_size=n)) for _ in range(3)]
    return Tabulated(t=t, h=vals[0], k=vals[1], theta_bound=vals[2])


models = st.one_of(st.builds(Bounded, h=bound, k=bound, theta_bound=st.floats(0.0, 2.0)),
                   growing(), tabulated())


def test_bounded_is_the_papers_constants():
    u = Bounded(h=0.02, k=0.03, theta_bound=math.radians(10))
    t = np.linspace(0.0, 10.0, 7).reshape(7, 1)
    h, k, th = u.bounds(t)
    assert h.shape == k.shape == th.shape == t.shape
    assert np.all(h == 0.02) and np.all(k == 0.03) and np.all(th == math.radians(10))
    assert u.rates() == (0.0, 0.0, 0.0) and u.constant


def test_growing_follows_its_formula_and_caps():
    u = Growing(h=0.01, k=0.02, theta_bound=0.1, h_rate=0.005, k_rate=0.001,
                theta_bound_rate=0.02, t_ref=2.0, h_max=0.03)
    t = np.array([0.0, 2.0, 3.0, 6.0, 100.0])
    h, k, th = u.bounds(t)
    np.testing.assert_allclose(h, [0.01, 0.01, 0.015, 0.03, 0.03])  # capped from t = 6 s
    np.testing.assert_allclose(k, 0.02 + 0.001 * np.maximum(0, t - 2.0))
    np.testing.assert_allclose(th, 0.1 + 0.02 * np.maximum(0, t - 2.0))
    assert u.rates() == (0.005, 0.001, 0.02) and not u.constant
    # a cap equal to the value at t_ref never lets it grow
    assert Growing(h=0.01, h_rate=1.0, h_max=0.01).rates()[0] == 0.0
    with pytest.raises(ValueError, match="h_max = 0.005 is below"):
        Growing(h=0.01, h_max=0.005)


def test_tabulated_interpolates_linearly_and_holds_outside():
    u = Tabulated(t=[1.0, 2.0, 4.0], h=[0.0, 0.1, 0.1], k=[0.2, 0.2, 0.0],
                  theta_bound=[0.0, 0.0, 0.4])
    h, k, th = u.bounds([0.0, 1.5, 3.0, 9.0])
    np.testing.assert_allclose(h, [0.0, 0.05, 0.1, 0.1])
    np.testing.assert_allclose(k, [0.2, 0.2, 0.1, 0.0])
    np.testing.assert_allclose(th, [0.0, 0.0, 0.2, 0.4])
    assert u.rates() == pytest.approx((0.1, 0.1, 0.2))
    assert Tabulated(t=[3.0], h=[0.1], k=[0.1], theta_bound=[0.0]).rates() == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(t=[0.0, 0.0], h=[0, 0], k=[0, 0], theta_bound=[0, 0]), "increase strictly"),
    (dict(t=[0.0, 1.0], h=[0], k=[0, 0], theta_bound=[0, 0]), "one value per time"),
    (dict(t=[0.0, 1.0], h=[0, -1], k=[0, 0], theta_bound=[0, 0]), ">= 0"),
    (dict(t=[], h=[], k=[], theta_bound=[]), "non-empty"),
    (dict(t=[0.0, np.inf], h=[0, 0], k=[0, 0], theta_bound=[0, 0]), "finite"),
])
def test_tabulated_refuses_bad_tables(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Tabulated(**kwargs)


@pytest.mark.parametrize("make, match", [
    (lambda: Bounded(h=-0.1), "h must be >= 0"),
    (lambda: Bounded(h=float("nan")), "h must not be NaN"),
    (lambda: Bounded(k=2e6), "k must be at most"),
    (lambda: Growing(h_rate=-1.0), "h_rate must be >= 0"),
    (lambda: Growing(h_rate=float("inf")), "h_rate must be finite"),
    (lambda: Growing(t_ref=float("inf")), "t_ref must be one finite time"),
])
def test_models_refuse_bad_numbers(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@settings(max_examples=200, deadline=None)
@given(models, st.lists(st.floats(-10.0, 40.0), min_size=2, max_size=40))
def test_rates_bound_every_slope(model, times):
    # |b(t1) - b(t2)| <= rate |t1 - t2| for every pair of times: the rates are Lipschitz
    # constants, what a continuous-time certificate may rely on.
    t = np.sort(np.asarray(times))
    rates = np.asarray(model.rates())
    for b, r in zip(model.bounds(t), rates, strict=True):
        assert np.all(b >= 0)
        slope_ok = np.abs(np.diff(b)) <= r * np.diff(t) + 1e-12 * (1 + np.abs(b[1:]))
        assert slope_ok.all()


@settings(max_examples=200, deadline=None)
@given(models)
def test_file_table_round_trips(model):
    # Lengths, rates and times come back bit for bit; an angle too whenever some float number
    # of degrees converts to it exactly (10 degrees, any angle written from degrees), else
    # within an ulp (np.deg2rad does not reach every float).
    table = model.to_dict()
    assert table["model"] == model.name
    back = uncertainty_from_dict(table)
    assert type(back) is type(model)
    import dataclasses

    for f in dataclasses.fields(model):
        a, b = getattr(model, f.name), getattr(back, f.name)
        if a is None:
            assert b is None
        elif f.metadata.get("kind") == "angle":
            np.testing.assert_array_max_ulp(np.asarray(b), np.asarray(a), maxulp=1)
        else:
            assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), f.name
    again = uncertainty_from_dict(back.to_dict())  # and from then on it is a fixed point
    assert again == back


def test_file_table_keys_are_the_contract():
    assert set(Bounded(h=0.02).to_dict()) == {"model", "h", "k", "theta_bound_deg"}
    g = Growing(h=0.01, h_rate=0.1, k_max=0.5).to_dict()
    assert set(g) == {"model", "h", "k", "theta_bound_deg", "h_rate", "k_rate",
                      "theta_bound_rate_deg", "t_ref", "k_max"}
    assert set(Growing(theta_bound_max=1.0).to_dict()) >= {"theta_bound_max_deg", "t_ref"}
    tab = Tabulated(t=[0, 1], h=[0, 1], k=[0, 1], theta_bound=[0, 0.5]).to_dict()
    assert set(tab) == {"model", "t", "h", "k", "theta_bound_deg"}
    assert tab["theta_bound_deg"][1] == pytest.approx(math.degrees(0.5))
    # degrees in the file, radians in the objects; no model key means "bounded"
    u = uncertainty_from_dict({"h": 0.02, "k": 0.02, "theta_bound_deg": 10.0})
    assert u == Bounded(h=0.02, k=0.02, theta_bound=float(np.deg2rad(10.0)))
    g = uncertainty_from_dict({"model": "growing", "h_rate": 0.01,
                               "theta_bound_rate_deg": 2.0, "t_ref": 1.0})
    assert g.rates() == (0.01, 0.0, pytest.approx(math.radians(2.0)))


def test_bad_file_tables_name_the_problem():
    with pytest.raises(ValueError, match="unknown key.*'h_rat'"):
        uncertainty_from_dict({"model": "growing", "h_rat": 0.1})
    with pytest.raises(ValueError, match="uncertainty model must be one of"):
        uncertainty_from_dict({"model": "gaussian"})
    with pytest.raises(TypeError, match="must be a dict"):
        uncertainty_from_dict([("h", 0.1)])


def test_scaled_scales_lengths_and_angles_apart():
    g = Growing(h=0.01, k=0.02, theta_bound=0.1, h_rate=0.005, theta_bound_rate=0.02,
                t_ref=1.0, h_max=0.05)
    s = g.scaled(length=2.0, angle=0.5)
    assert (s.h, s.k, s.h_rate, s.h_max) == (0.02, 0.04, 0.01, 0.1)
    assert (s.theta_bound, s.theta_bound_rate, s.t_ref) == (0.05, 0.01, 1.0)
    tab = Tabulated(t=[0, 2], h=[0.1, 0.2], k=[0, 0], theta_bound=[0, 1]).scaled(length=3.0)
    assert tab.t == (0.0, 2.0) and tab.h == pytest.approx((0.3, 0.6))
    assert Bounded(h=0.02).scaled(0.0).h == 0.0


def test_one_registry_refuses_duplicates():
    assert set(UNCERTAINTY_MODELS) >= {"bounded", "growing", "table"}
    assert get_uncertainty_model("table") is Tabulated
    with pytest.raises(ValueError, match="already registered"):
        register_uncertainty_model(Bounded)
    with pytest.raises(TypeError, match="Uncertainty subclass"):
        register_uncertainty_model(dict)

    import dataclasses

    @dataclasses.dataclass(frozen=True)
    class Nameless(Uncertainty):
        pass

    with pytest.raises(ValueError, match="non-empty string name"):
        register_uncertainty_model(Nameless)


def test_exact_degrees_reads_back_the_same_radians():
    rng = np.random.default_rng(0)
    for d in np.r_[rng.uniform(0, 360, 2000), 10.0, 45.0, 90.0]:
        a = float(np.deg2rad(d))  # an angle that came from degrees: exactly
        assert float(np.deg2rad(exact_degrees(a))) == a
    for a in rng.uniform(0, 2 * np.pi, 2000):  # any angle: within an ulp
        np.testing.assert_array_max_ulp(np.deg2rad(exact_degrees(a)), a, maxulp=1)


@settings(max_examples=200, deadline=None)
@given(st.one_of(growing(), tabulated()), st.floats(-5.0, 20.0), st.floats(0.0, 15.0))
def test_max_bounds_is_the_largest_bound_on_the_interval(model, t0, width):
    t1 = t0 + width
    peak = model.max_bounds(t0, t1)
    ts = np.linspace(t0, t1, 2001)
    dense = model.bounds(ts)
    step = ts[1] - ts[0] if width > 0 else 0.0
    for p, v, r in zip(peak, dense, model.rates(), strict=True):
        # attained at a time of the interval, and above every sample of it
        assert v.max() - 1e-12 <= p <= v.max() + r * step + 1e-12
