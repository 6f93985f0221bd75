"""§3.1 geometry: known values, closed form against brute force, containment, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ellipse_planner import (
    conservativeness,
    ellipse_extent,
    ellipse_points,
    in_uncertain_set,
    uncertain_box,
    uncertain_set_area,
    uncertain_set_radius,
    world_aabb,
)
from ellipse_planner.studies.derivation import brute_force_box, paper_box

DEG = np.pi / 180.0
FIG1 = (5.0, 2.0, 135 * DEG, 0.5, 1.5, 20 * DEG)


# --- known values ---------------------------------------------------------------------------


def test_figure1_numbers():
    a_rb, b_rb = uncertain_box(*FIG1)
    assert (round(float(a_rb), 4), round(float(b_rb), 4)) == (6.4142, 3.9552)


def test_zero_uncertainty_is_the_ellipse_itself():
    theta = np.linspace(-4, 4, 17)
    a_rb, b_rb = uncertain_box(5.0, 2.0, theta, 0.0, 0.0, 0.0)
    np.testing.assert_array_equal(a_rb, 5.0)
    np.testing.assert_array_equal(b_rb, 2.0)


def test_circle_has_no_rotation_term():
    theta = np.linspace(-3, 3, 13)
    for tb in (0.0, 0.3, 1.2, 2.0, 4.0):
        np.testing.assert_allclose(
            uncertain_box(1.5, 1.5, theta, 0.2, 0.7, tb),
            uncertain_box(1.5, 1.5, theta, 0.2, 0.7, 0.0),
            rtol=0, atol=1e-15,
        )


def test_agrees_with_paper_formula_below_half_pi():
    rng = np.random.default_rng(1)
    for _ in range(300):
        a, b = rng.uniform(0.1, 5, 2)
        theta = rng.uniform(-np.pi, np.pi)
        h, k = rng.uniform(0, 2, 2)
        tb = rng.uniform(0, np.pi / 2 - 1e-9)
        np.testing.assert_allclose(uncertain_box(a, b, theta, h, k, tb),
                                   paper_box(a, b, theta, h, k, tb), rtol=1e-13)


def test_beyond_half_pi_rotation_term_is_max_axis():
    theta = 0.3
    for tb in (np.pi / 2, 2.0, np.pi, 10.0):
        a_rb, b_rb = uncertain_box(1.0, 3.0, theta, 0.0, 0.0, tb)
        assert a_rb == pytest.approx(3.0) and b_rb == pytest.approx(3.0)
    # The paper's formula applied literally past pi/2 (a < b) is too small: it would miss
    # the ellipse rotated by pi/2.
    lit_a, _ = paper_box(1.0, 3.0, theta, 0.0, 0.0, 2.5)
    assert lit_a < 2.0


def test_broadcasting_over_all_six_arguments():
    a = np.array([1.0, 2.0])[:, None, None]
    theta = np.linspace(0, 1, 3)[None, :, None]
    h = np.array([0.0, 0.1, 0.2, 0.3])[None, None, :]
    a_rb, b_rb = uncertain_box(a, 1.0, theta, h, 0.2, 0.1)
    assert a_rb.shape == b_rb.shape == (2, 3, 4)
    assert a_rb[1, 2, 3] == pytest.approx(uncertain_box(2.0, 1.0, 1.0, 0.3, 0.2, 0.1)[0])


def test_scalar_in_scalar_out():
    a_rb, b_rb = uncertain_box(*FIG1)
    assert np.ndim(a_rb) == 0 and np.ndim(b_rb) == 0


@pytest.mark.parametrize(
    "lo, hi, expect",
    [(0.0, 0.0, 3.0), (-0.1, 0.1, 3.0), (1.0, 2.0, None), (1.4, 1.7, None),
     (np.pi - 0.1, np.pi + 0.1, 3.0), (0.2, 0.2 + np.pi, 3.0), (-7.0, -6.5, None)],
)
def test_ellipse_extent_against_dense_grid(lo, hi, expect):
    phi = np.linspace(lo, hi, 200_001)
    dense = np.sqrt((3 * np.cos(phi)) ** 2 + np.sin(phi) ** 2).max()
    got = ellipse_extent(3.0, 1.0, lo, hi)
    assert got >= dense - 1e-15
    assert got == pytest.approx(dense, rel=1e-9)
    if expect is not None:
        assert got == pytest.approx(expect)


def test_extent_pieces_are_ellipse_extent_bit_for_bit():
    # The exact safe set's pieces share their ends, and ellipse_extent_pieces computes each
    # end once: the same bits as ellipse_extent on every piece, per-time edges included.
    from ellipse_planner.geometry import ellipse_extent_pieces
    from ellipse_planner.safe_sets import _rotation_edges

    rng = np.random.default_rng(5)
    alpha = 2.0 * np.pi * np.arange(16) / 32
    for bound in (0.0, 5e-324, 0.3, 1.6, 3.5, rng.uniform(0.0, 4.0, 40)):
        a, b = rng.uniform(0.01, 2.0, 2)
        shift = rng.uniform(-7.0, 7.0, np.shape(bound) + (1,))  # pieces anywhere
        edges = _rotation_edges(bound, 8) + shift
        got = ellipse_extent_pieces(a, b, alpha, edges)
        want = ellipse_extent(a, b, alpha - edges[..., 1:, None], alpha - edges[..., :-1, None])
        assert got.shape == want.shape == edges.shape[:-1] + (8, 16)
        assert np.array_equal(got, want), bound
    with pytest.raises(ValueError, match="non-decreasing"):
        ellipse_extent_pieces(1.0, 0.5, alpha, np.array([0.2, 0.1]))
    with pytest.raises(ValueError, match="finite"):
        ellipse_extent_pieces(1.0, 0.5, alpha, np.array([0.0, np.inf]))


# --- brute force ----------------------------------------------------------------------------


def test_closed_form_matches_brute_force_1200_cases():
    rng = np.random.default_rng(2024)
    n = 1200
    a = rng.uniform(0.1, 5.0, n)
    b = rng.uniform(0.1, 5.0, n)
    theta = rng.uniform(-np.pi, np.pi, n)
    h = rng.uniform(0.0, 2.0, n)
    k = rng.uniform(0.0, 2.0, n)
    tb = rng.uniform(0.0, np.pi, n)
    # Both sides of pi/2 and both a > b and a < b are represented.
    assert ((a > b) & (tb > np.pi / 2)).sum() > 100 and ((a < b) & (tb > np.pi / 2)).sum() > 100
    assert ((a > b) & (tb < np.pi / 2)).sum() > 100 and ((a < b) & (tb < np.pi / 2)).sum() > 100
    a_rb, b_rb = uncertain_box(a, b, theta, h, k, tb)
    # Direct maximisation of x_eR, y_eR over p, theta_U and the offset corners: a grid, then
    # pattern searches from several starts (derivation.brute_force_box; no closed form).  30
    # refinement steps (of the default 40, three quarters of the time) already reach the
    # closed form to 2.2e-16 on every case here, as 40 do.
    brute = brute_force_box(a, b, theta, h, k, tb, n_p=128, n_t=65, n_zoom=30)
    for closed, found in ((a_rb, brute.a_rb), (b_rb, brute.b_rb)):
        assert np.all(closed >= found * (1 - 1e-13)), "closed form below an attained value"
        np.testing.assert_allclose(found, closed, rtol=1e-6)


def test_world_aabb_against_brute_force():
    rng = np.random.default_rng(7)
    for _ in range(60):
        a, b = rng.uniform(0.1, 4, 2)
        theta = rng.uniform(-np.pi, np.pi)
        h, k = rng.uniform(0, 1, 2)
        tb = rng.uniform(0, 2.5)
        phi = theta + np.linspace(-tb, tb, 721)
        pts = ellipse_points(a, b, phi, n=360)
        hx, hy = world_aabb(a, b, theta, h, k, tb)
        assert np.abs(pts[..., 0]).max() + h <= hx + 1e-12
        assert np.abs(pts[..., 1]).max() + k <= hy + 1e-12
        assert np.abs(pts[..., 0]).max() + h == pytest.approx(hx, rel=1e-4)
        assert np.abs(pts[..., 1]).max() + k == pytest.approx(hy, rel=1e-4)


# --- property tests -------------------------------------------------------------------------

axes = st.floats(0.05, 5.0)
angle = st.floats(-2 * np.pi, 2 * np.pi)
unc = st.floats(0.0, 2.0)
rot = st.floats(0.0, 3.5)
frac = st.floats(-1.0, 1.0)


@settings(max_examples=300, deadline=None)
@given(a=axes, b=axes, theta=angle, h=unc, k=unc, tb=rot, fx=frac, fy=frac, ft=frac)
def test_admissible_ellipses_lie_in_the_box(a, b, theta, h, k, tb, fx, fy, ft):
    a_rb, b_rb = uncertain_box(a, b, theta, h, k, tb)
    pts = ellipse_points(a, b, theta + ft * tb, fx * h, fy * k, n=400)
    c, s = np.cos(theta), np.sin(theta)
    u = pts[:, 0] * c + pts[:, 1] * s
    v = -pts[:, 0] * s + pts[:, 1] * c
    tol = 1e-12 * (1 + a + b + h + k)
    assert np.abs(u).max() <= a_rb + tol
    assert np.abs(v).max() <= b_rb + tol
    hx, hy = world_aabb(a, b, theta, h, k, tb)
    assert np.abs(pts[:, 0]).max() <= hx + tol
    assert np.abs(pts[:, 1]).max() <= hy + tol


def _dense_gauge(x, y, a, b, theta, h, k, tb, n_phi=361, n_off=21):
    """min over a dense set of admissible ellipses of the ellipse gauge at the points."""
    phi = theta + np.linspace(-tb, tb, n_phi)
    off = np.linspace(-1, 1, n_off)
    ox = (off * h)[:, None, None, None]
    oy = (off * k)[None, :, None, None]
    c, s = np.cos(phi)[None, None, :, None], np.sin(phi)[None, None, :, None]
    dx, dy = x[None, None, None, :] - ox, y[None, None, None, :] - oy
    u, v = c * dx + s * dy, -s * dx + c * dy
    g = np.sqrt((u / a) ** 2 + (v / b) ** 2)
    return g.min(axis=(0, 1, 2))


@settings(max_examples=30, deadline=None)
@given(a=st.floats(0.2, 3.0), b=st.floats(0.2, 3.0), theta=angle, h=st.floats(0, 1),
       k=st.floats(0, 1), tb=st.floats(0, 1.2), seed=st.integers(0, 2**32 - 1))
def test_exact_set_agrees_with_dense_sampling(a, b, theta, h, k, tb, seed):
    rng = np.random.default_rng(seed)
    hx, hy = world_aabb(a, b, theta, h, k, tb)
    x = rng.uniform(-hx, hx, 100)
    y = rng.uniform(-hy, hy, 100)
    inside = in_uncertain_set(x, y, a, b, theta, h, k, tb)
    n_phi, n_off = 241, 13
    g = _dense_gauge(x, y, a, b, theta, h, k, tb, n_phi, n_off)
    # A point inside one of the sampled (admissible) ellipses must be inside the set.
    assert np.all(inside[g <= 1.0])
    # A point reported inside must be close to a sampled ellipse: the gauge changes by at
    # most (offset step + radius * rotation step) / min(a, b) between samples.
    r = np.hypot(np.abs(x) + h, np.abs(y) + k)
    slack = (np.hypot(h, k) / (n_off - 1) + r * tb / (n_phi - 1)) / min(a, b)
    assert np.all(g[inside] <= 1.0 + slack[inside] + 1e-9)


@settings(max_examples=60, deadline=None)
@given(a=axes, b=axes, theta=angle, h=unc, k=unc, tb=rot, fx=frac, fy=frac, ft=frac)
def test_boundary_points_of_admissible_ellipses_are_in_the_exact_set(a, b, theta, h, k, tb,
                                                                      fx, fy, ft):
    xc, yc = fx * h, fy * k
    pts = ellipse_points(a, b, theta + ft * tb, n=64)
    # Shrink towards the admissible ellipse's centre: strictly inside it.
    x, y = xc + (1 - 1e-7) * pts[:, 0], yc + (1 - 1e-7) * pts[:, 1]
    assert in_uncertain_set(x, y, a, b, theta, h, k, tb).all()
    # Just outside the exact world AABB nothing is inside.
    hx, hy = world_aabb(a, b, theta, h, k, tb)
    assert not in_uncertain_set(hx * 1.001, y, a, b, theta, h, k, tb).any()
    assert not in_uncertain_set(x, -hy * 1.001, a, b, theta, h, k, tb).any()


def test_exact_set_lies_inside_box_and_aabb():
    psi = np.linspace(-np.pi, np.pi, 2001)
    lo, _ = uncertain_set_radius(psi, *FIG1)
    a, b, theta, h, k, tb = FIG1
    x, y = lo * np.cos(psi), lo * np.sin(psi)
    a_rb, b_rb = uncertain_box(*FIG1)
    u = x * np.cos(theta) + y * np.sin(theta)
    v = -x * np.sin(theta) + y * np.cos(theta)
    assert np.abs(u).max() <= a_rb * (1 + 1e-8) and np.abs(v).max() <= b_rb * (1 + 1e-8)
    # ...and the box is tight: the set touches both pairs of sides.
    assert np.abs(u).max() == pytest.approx(a_rb, rel=1e-4)
    assert np.abs(v).max() == pytest.approx(b_rb, rel=1e-4)


# --- area -----------------------------------------------------------------------------------


def test_area_without_rotation_is_steiner_formula():
    # Ellipse (+) rectangle: area(E) + 2h * height(E) + 2k * width(E) + 4hk.
    a, b, theta, h, k = 5.0, 2.0, 135 * DEG, 0.5, 1.5
    hx, hy = world_aabb(a, b, theta, 0, 0, 0)
    expect = np.pi * a * b + 2 * h * 2 * hy + 2 * k * 2 * hx + 4 * h * k
    est = uncertain_set_area(a, b, theta, h, k, 0.0)
    assert est.area == pytest.approx(expect, rel=1e-7)


def test_area_of_full_rotation_is_the_disk():
    est = uncertain_set_area(5.0, 2.0, 0.4, 0.0, 0.0, np.pi / 2, rtol=1e-5)
    assert est.lower <= np.pi * 25 * (1 + 1e-12) <= est.upper * (1 + 1e-12)
    assert est.area == pytest.approx(np.pi * 25, rel=1e-5)


def test_area_bracket_and_figure1_conservativeness():
    est = uncertain_set_area(*FIG1)
    assert est.lower <= est.upper <= est.lower * (1 + 2.01e-4)
    assert est.quadrature_error < 1e-7 * est.area
    # The refined estimate is far inside the rigorous bracket: a 100x tighter bracket
    # moves it by round-off only.
    tight = uncertain_set_area(*FIG1, rtol=1e-6)
    assert tight.lower <= est.upper and est.lower <= tight.upper
    assert tight.area == pytest.approx(est.area, rel=1e-10)
    # Against Monte Carlo with the membership test (independent of the area integral), on
    # points uniform in the uncertain box, which holds the set: 86% of it is the set (69% of
    # the world AABB), so 90,000 points give a smaller standard error (1.42e-3 of the area)
    # than 200,000 in the AABB did (1.51e-3), at a fifth of the cost.
    rng = np.random.default_rng(0)
    a_rb, b_rb = uncertain_box(*FIG1)
    n = 90_000
    u, v = rng.uniform(-a_rb, a_rb, n), rng.uniform(-b_rb, b_rb, n)
    c, s = np.cos(FIG1[2]), np.sin(FIG1[2])
    frac = in_uncertain_set(u * c - v * s, u * s + v * c, *FIG1).mean()
    mc = frac * 4 * a_rb * b_rb
    se = 4 * a_rb * b_rb * np.sqrt(frac * (1 - frac) / n)
    assert se < 1.5e-3 * est.area
    assert abs(mc - est.area) < 4 * se
    cons = conservativeness(*FIG1)
    assert cons.box_ratio == pytest.approx(1.18196, abs=2e-5)
    assert cons.aabb_ratio > cons.box_ratio > 1.0


# --- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize("index, name", [(0, "a"), (1, "b"), (3, "h"), (4, "k"),
                                         (5, "theta_bound")])
@pytest.mark.parametrize("bad", [-0.1, np.nan])
def test_bad_input_names_the_argument(index, name, bad):
    args = list(FIG1)
    args[index] = bad
    with pytest.raises(ValueError, match=rf"^{name} "):
        uncertain_box(*args)
    with pytest.raises(ValueError, match=rf"^{name} "):
        world_aabb(*args)


def test_bad_theta_and_array_entries():
    with pytest.raises(ValueError, match="theta"):
        uncertain_box(5, 2, np.nan, 0, 0, 0)
    with pytest.raises(ValueError, match="^h "):
        uncertain_box(5, 2, 0, np.array([0.1, -1.0]), 0, 0)
    with pytest.raises(ValueError, match="a > 0 and b > 0"):
        uncertain_set_area(0.0, 2.0, 0, 0, 0, 0)


@given(bad=st.one_of(st.floats(max_value=-1e-300, allow_nan=False, allow_infinity=False),
                     st.just(float("nan"))),
       which=st.sampled_from(["a", "b", "h", "k", "theta_bound"]))
def test_bad_input_property(bad, which):
    kw = dict(a=5.0, b=2.0, theta=0.1, h=0.5, k=1.5, theta_bound=0.3)
    kw[which] = bad
    with pytest.raises(ValueError, match=which):
        uncertain_box(**kw)


def test_one_body_frame_transform():
    """Issue 20: the body-frame transform is written once (geometry.body_frame) and the
    package's copies are gone."""
    import re
    from pathlib import Path

    import ellipse_planner
    from ellipse_planner.geometry import body_frame

    u, v = body_frame(np.array([1.0]), np.array([0.0]), np.cos(0.5), np.sin(0.5))
    np.testing.assert_allclose(np.hypot(u, v), 1.0)
    np.testing.assert_allclose(np.arctan2(v, u), -0.5)
    copies = []
    for path in Path(ellipse_planner.__file__).parent.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        copies += [f"{path.name}: {m.group(0)}" for m in re.finditer(
            r"\w+ \* c \+ \w+ \* s\w*,\s*\w+ \* c - \w+ \* s\w*", text)
            if path.name != "geometry.py" or "return" not in text[m.start() - 8:m.start()]]
    assert copies == []
