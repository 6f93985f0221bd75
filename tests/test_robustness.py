"""True-ellipse signed distance and the Monte-Carlo robustness study (paper Fig. 3)."""

import numpy as np
import pytest

from ellipse_planner import ellipse_points, in_uncertain_set, paper_scenario, plan
from ellipse_planner.geometry import ellipse_signed_distance
from ellipse_planner.robustness import (
    CURVE_TOLERANCE,
    PERTURBATIONS,
    nominal_scenario,
    robustness,
    samples_in_uncertain_set,
    scaled_scenario,
)


def _dense_distance(q, a, b, theta, xc, yc, n=200_000):
    """Distance from points q (m, 2) to the ellipse by dense sampling of its boundary, refined
    by golden section on the parameter around the best sample (independent of Eberly)."""
    p = np.linspace(-np.pi, np.pi, n, endpoint=False)
    pts = ellipse_points(a, b, theta, xc, yc, n=n)
    d2 = ((q[:, None, :] - pts[None]) ** 2).sum(-1)
    best = p[d2.argmin(axis=1)]
    lo, hi = best - 2 * np.pi / n, best + 2 * np.pi / n
    c, s = np.cos(theta), np.sin(theta)

    def dist(pp):
        x = xc + a * np.cos(pp) * c - b * np.sin(pp) * s
        y = yc + b * np.sin(pp) * c + a * np.cos(pp) * s
        return np.hypot(q[:, 0] - x, q[:, 1] - y)

    g = 0.5 * (np.sqrt(5) - 1)
    for _ in range(60):
        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        left = dist(x1) < dist(x2)
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
    return dist(0.5 * (lo + hi))


@pytest.mark.parametrize("a, b", [(0.12, 0.06), (0.04, 0.12), (2.0, 2.0), (1.0, 0.999999),
                                  (3.0, 0.01)])
def test_signed_distance_matches_dense_sampling(a, b):
    rng = np.random.default_rng(int(a * 100 + b * 1000))
    theta, xc, yc = rng.uniform(-3, 3), *rng.uniform(-1, 1, 2)
    c, s = np.cos(theta), np.sin(theta)
    local = np.concatenate([
        rng.uniform(-2.5, 2.5, (40, 2)) * max(a, b),
        [[0, 0], [1e-9, 0], [0, 1e-9], [1e-17, 0.3 * b], [0.5 * a, 1e-15], [2 * a, 0],
         [0.999 * a, 0], [0, 1.5 * b], [a, 0], [0, b]],
        ellipse_points(a, b, 0.0, n=16) * rng.uniform(0.5, 1.5, (16, 1)),
    ])
    q = np.c_[xc + c * local[:, 0] - s * local[:, 1], yc + s * local[:, 0] + c * local[:, 1]]
    sd = ellipse_signed_distance(q[:, 0], q[:, 1], a, b, theta, xc, yc)
    ref = _dense_distance(q, a, b, theta, xc, yc)
    np.testing.assert_allclose(np.abs(sd), ref, rtol=0, atol=1e-9)
    level = (local[:, 0] / a) ** 2 + (local[:, 1] / b) ** 2
    off = np.abs(level - 1) > 1e-9  # points on the boundary have distance ~0 either sign
    assert np.all((sd > 0)[off] == (level < 1)[off])
    # At the centre the distance is the smaller semi-axis.
    assert ellipse_signed_distance(xc, yc, a, b, theta, xc, yc) == pytest.approx(min(a, b))


def test_signed_distance_bad_axes():
    with pytest.raises(ValueError, match="a > 0"):
        ellipse_signed_distance(0, 0, 0.0, 1.0)
    with pytest.raises(ValueError, match="^b "):
        ellipse_signed_distance(0, 0, 1.0, np.nan)


@pytest.fixture(scope="module")
def planned():
    sc = paper_scenario()
    return sc, plan(sc, rng=0), plan(nominal_scenario(sc), rng=0)


@pytest.mark.parametrize("model", PERTURBATIONS)
def test_robust_path_never_touches_an_admissible_ellipse(planned, model):
    sc, robust, _ = planned
    res = robustness(sc, robust.x, runs=300, perturbation=model, rng=1)
    assert res.collided_runs == 0 and res.max_obstacle_function < 0
    # [0, horizon] = [0, 10] s at dt = 0.01 s
    assert res.curves.shape == (300, 1001) and res.maxima.shape == (300,)
    np.testing.assert_array_equal(res.curves.max(axis=1), res.maxima)
    np.testing.assert_array_equal(res.curves.max(axis=0), res.envelope_max)
    np.testing.assert_array_equal(res.curves[res.worst_run], res.worst_curve)


def test_nominal_path_collides_and_zero_uncertainty_is_exact(planned):
    sc, _, nominal = planned
    res = robustness(sc, nominal.x, runs=300, perturbation="corners", rng=2)
    assert res.collided_runs > 0
    # With no uncertainty every run is the nominal one: the exact signed distance.
    zero = robustness(nominal_scenario(sc), nominal.x, runs=3, rng=0)
    t = zero.t
    ref = np.max([ellipse_signed_distance(*nominal_path_points(sc, nominal.x, t).T, o.a, o.b,
                                          o.theta(t), o.x(t), o.y(t)) for o in sc.obstacles],
                 axis=0)
    np.testing.assert_allclose(zero.worst_curve, ref, atol=1e-15)
    np.testing.assert_array_equal(zero.maxima, np.full(3, zero.worst_curve.max()))
    # The other runs' curves are exact where they are at least -CURVE_TOLERANCE, upper bounds
    # below it elsewhere.
    near = zero.curves >= -CURVE_TOLERANCE
    np.testing.assert_allclose(zero.curves[near], np.broadcast_to(ref, zero.curves.shape)[near],
                               atol=1e-15)
    assert np.all(zero.curves >= ref - 1e-15)


def nominal_path_points(sc, x, t):
    from ellipse_planner import SplinePath

    return SplinePath(start=sc.start, goal=sc.goal).positions(x[None], t)[0]


def test_deterministic_chunked_and_bounded(planned):
    sc, robust, _ = planned
    a = robustness(sc, robust.x, runs=1200, perturbation="iid", rng=5, keep_curves=False)
    b = robustness(sc, robust.x, runs=1200, perturbation="iid", rng=5)
    assert a.curves is None and b.curves.shape == (1200, 1001)
    np.testing.assert_array_equal(a.maxima, b.maxima)
    np.testing.assert_array_equal(a.envelope_max, b.envelope_max)
    c = robustness(sc, robust.x, runs=1200, perturbation="iid", rng=6, keep_curves=False)
    assert not np.array_equal(a.maxima, c.maxima)


def test_robustness_bad_arguments(planned):
    sc, robust, _ = planned
    with pytest.raises(ValueError, match="runs"):
        robustness(sc, robust.x, runs=0)
    with pytest.raises(ValueError, match="perturbation"):
        robustness(sc, robust.x, perturbation="gaussian")
    with pytest.raises(ValueError, match="x must"):
        robustness(sc, robust.x[:5])


def test_samples_in_uncertain_set_matches_a_pointwise_check(planned):
    sc, robust, nominal = planned
    assert samples_in_uncertain_set(sc, robust.x) == 0
    t = np.linspace(0, 7, 701)
    pos = nominal_path_points(sc, nominal.x, t)
    expect = np.zeros(t.size, dtype=bool)
    for o in sc.obstacles:
        xc, yc, th = o.nominal(t)
        for i in range(0, t.size, 7):  # every 7th sample, one scalar call each
            expect[i] |= bool(in_uncertain_set(pos[i, 0] - xc[i], pos[i, 1] - yc[i], o.a, o.b,
                                               th[i], o.h, o.k, o.theta_bound))
    sub = _every_nth(sc, nominal.x, 7)
    assert sub == int(expect.sum()) and sub > 0
    # Growing the uncertainty 1.5x puts samples of the robust path inside too.
    assert samples_in_uncertain_set(scaled_scenario(sc, 1.5), robust.x) > 0


def _every_nth(sc, x, step):
    """samples_in_uncertain_set restricted to every step-th sample, via a coarser grid."""
    return samples_in_uncertain_set(sc, x, dt=0.01 * step)
