"""True-ellipse signed distance and the Monte-Carlo robustness study (paper Fig. 3)."""

import importlib

import numpy as np
import pytest

from ellipse_planner import ellipse_points, in_uncertain_set, paper_scenario, plan
from ellipse_planner.gallery import gallery_scenario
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


# --- the fast path against a straightforward exact reference (issue 13, item 1) ------------

X_THROUGH_E2 = np.array([0.3, 0.55, 0.85, 0.3, 0.45, 0.85])  # runs through E2 at t ~ 0.9 s


def _reference(sc, x, runs, model, seed, dt, batch=None):
    """The study as it was first written: the same draws (batches of ``batch`` runs, default
    all at once), every (run, obstacle, sample) triple's exact signed distance, the maximum
    over the obstacles."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, sc.horizon, int(round(sc.horizon / dt)) + 1)
    pos = nominal_path_points(sc, x, t)
    obs = sc.obstacles
    bounds = np.array([[o.h, o.k, o.theta_bound] for o in obs]).T[:, None, :, None]
    du = []
    for start in range(0, runs, batch or runs):
        shape = (3, min(batch or runs, runs - start), len(obs))
        if model == "constant":
            u = rng.uniform(-1.0, 1.0, size=(*shape, 1))
        elif model == "corners":
            u = rng.choice([-1.0, 1.0], size=(*shape, 1))
        elif model == "iid":
            u = rng.uniform(-1.0, 1.0, size=(*shape, t.size))
        else:
            w = rng.dirichlet(np.ones(3), size=shape)
            omega = rng.uniform(0.2, 3.0, size=(*shape, 3))
            phase = rng.uniform(0.0, 2 * np.pi, size=(*shape, 3))
            u = np.einsum("crok,crokt->crot", w,
                          np.sin(omega[..., None] * t + phase[..., None]))
        du.append(np.broadcast_to(u * bounds, (*shape, t.size)))
    du = np.concatenate(du, axis=1)
    nominal = np.array([o.nominal(t) for o in obs])  # (O, 3, T)
    centre = nominal[None] + np.moveaxis(du, 0, 2)  # (R, O, 3, T)
    a = np.array([o.a for o in obs])[None, :, None]
    b = np.array([o.b for o in obs])[None, :, None]
    sd = ellipse_signed_distance(pos[:, 0], pos[:, 1], a, b, centre[:, :, 2], centre[:, :, 0],
                                 centre[:, :, 1])  # (R, O, T)
    return t, sd.max(axis=1)


def _assert_matches_reference(res, t, ref, tol=CURVE_TOLERANCE):
    np.testing.assert_array_equal(res.t, t)
    np.testing.assert_array_equal(res.maxima, ref.max(axis=1))
    np.testing.assert_array_equal(res.t_max, t[ref.argmax(axis=1)])
    assert res.collided_runs == int((ref.max(axis=1) > 0).sum())
    assert res.worst_run == int(np.argmax(ref.max(axis=1)))
    np.testing.assert_array_equal(res.worst_curve, ref[res.worst_run])
    c = res.curves
    exact = c == ref
    # Exact at and above -CURVE_TOLERANCE; elsewhere an upper bound below it, and below the
    # run's maximum.
    assert np.all(exact | ((c < -tol) & (c < res.maxima[:, None]) & (c >= ref - 1e-12)))
    np.testing.assert_array_equal(c.max(axis=1), res.maxima)
    np.testing.assert_array_equal(c.max(axis=0), res.envelope_max)
    np.testing.assert_array_equal(c.min(axis=0), res.envelope_min)
    return exact


FAST_CASES = {  # scenario, path, seed: the paper's robust path, a colliding one, the gallery's
    "paper-robust": (paper_scenario, "robust", 0),
    "paper-through-E2": (paper_scenario, X_THROUGH_E2, 1),
    "crowd": (lambda: gallery_scenario("crowd", n_obstacles=12, rng=3), X_THROUGH_E2, 2),
    "crossing": (lambda: gallery_scenario("crossing", rng=3), "robust", 3),
    "narrow-gap": (lambda: gallery_scenario("narrow-gap", rng=1), X_THROUGH_E2, 4),
}


@pytest.mark.parametrize("model", PERTURBATIONS)
@pytest.mark.parametrize("case", sorted(FAST_CASES))
def test_the_fast_study_is_the_exact_one(planned, case, model):
    make, x, seed = FAST_CASES[case]
    sc = make()
    x = planned[1].x if isinstance(x, str) else x
    res = robustness(sc, x, runs=40, perturbation=model, rng=seed, dt=0.02)
    t, ref = _reference(sc, x, 40, model, seed, 0.02)
    exact = _assert_matches_reference(res, t, ref)
    assert not exact.all()  # the bounds are used (else this test would not test them)


def test_the_reference_cases_cover_collisions_and_clearance(planned):
    collided = {}
    for case, (make, x, seed) in FAST_CASES.items():
        x = planned[1].x if isinstance(x, str) else x
        collided[case] = robustness(make(), x, runs=40, perturbation="corners", rng=seed,
                                    dt=0.02, keep_curves=False).collided_runs
    assert collided["paper-robust"] == 0 and collided["paper-through-E2"] == 40
    assert 0 < collided["crossing"] < 40 or 0 < collided["crowd"] < 40, collided


def test_one_run_a_batch_and_an_infinite_tolerance_are_exact_everywhere(monkeypatch, planned):
    sc, robust, _ = planned
    rb = importlib.import_module("ellipse_planner.robustness")
    t, ref = _reference(sc, X_THROUGH_E2, 6, "smooth", 5, 0.02, batch=1)
    monkeypatch.setattr(rb, "CHUNK_ELEMENTS", 5 * t.size)  # one run a batch
    one = robustness(sc, X_THROUGH_E2, runs=6, perturbation="smooth", rng=5, dt=0.02)
    assert _assert_matches_reference(one, t, ref).all()
    monkeypatch.undo()
    monkeypatch.setattr(rb, "CURVE_TOLERANCE", np.inf)
    t, ref = _reference(sc, robust.x, 30, "iid", 6, 0.02)
    res = robustness(sc, robust.x, runs=30, perturbation="iid", rng=6, dt=0.02)
    assert _assert_matches_reference(res, t, ref, tol=np.inf).all()


def test_curve_tolerance_keyword_gives_exact_curves(planned):
    sc, robust, _ = planned
    t, ref = _reference(sc, X_THROUGH_E2, 20, "constant", 3, 0.02)
    res = robustness(sc, X_THROUGH_E2, runs=20, perturbation="constant", rng=3, dt=0.02,
                     curve_tolerance=np.inf)
    assert _assert_matches_reference(res, t, ref, tol=np.inf).all()
    np.testing.assert_array_equal(res.curves, ref)  # every value exact
    loose = robustness(sc, X_THROUGH_E2, runs=20, perturbation="constant", rng=3, dt=0.02,
                       curve_tolerance=0.5)
    np.testing.assert_array_equal(loose.maxima, res.maxima)
    assert _assert_matches_reference(loose, t, ref, tol=0.5).all()
    # Bad values are refused, naming the option: tests/test_hostile_api.py (BAD_ROBUSTNESS).


def test_perturbations_fill_growing_bounds_per_time():
    """Issue 20: robustness draws offsets inside each obstacle's bounds at each time, and
    fills them: for a growing model the largest |offset| tracks h(t), k(t), Theta(t)."""
    import dataclasses

    from ellipse_planner.robustness import perturbations
    from ellipse_planner.uncertainty import Growing

    g = Growing(h=0.01, k=0.002, theta_bound=0.05, h_rate=0.01, k_rate=0.004,
                theta_bound_rate=0.03, t_ref=2.0, k_max=0.02)
    base = paper_scenario()
    sc = dataclasses.replace(base, obstacles=tuple(dataclasses.replace(o, uncertainty=g)
                                                   for o in base.obstacles[:2]))
    t = np.array([0.0, 2.0, 5.0, 10.0])
    bounds = np.stack(g.bounds(t))  # (3, T)
    for model in ("constant", "iid", "smooth", "corners"):
        du = perturbations(sc, t, runs=4000, perturbation=model, rng=1)  # (3, R, O, T)
        ratio = np.abs(du) / bounds[:, None, None, :]
        assert (ratio <= 1 + 1e-12).all(), model
        fill = ratio.max(axis=(1, 2))  # (3, T): the largest fraction of the bound reached
        assert (fill > (0.999 if model != "smooth" else 0.9)).all(), (model, fill)
    corners = perturbations(sc, t, runs=50, perturbation="corners", rng=2)
    np.testing.assert_allclose(np.abs(corners), np.broadcast_to(
        bounds[:, None, None, :], corners.shape), rtol=1e-15)


def test_a_growing_scene_plans_certifies_and_runs_robustness_from_the_cli(capsys):
    """Issue 20, Done when: examples/paper_growing.toml (uncertainty that grows 0.003 per s)
    plans, certifies and runs the Monte-Carlo study from the command line."""
    import json
    from pathlib import Path

    from ellipse_planner import cli
    from ellipse_planner.scenario import load_scenario

    example = Path(__file__).resolve().parents[1] / "examples" / "paper_growing.toml"
    sc = load_scenario(example)
    assert {o.uncertainty.name for o in sc.obstacles} == {"growing"}
    assert cli.main(["robustness", "--scenario", str(example), "--runs", "100",
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["certified"] is True and out["collided_runs"] == 0
    assert out["nominal_collided_runs"] > 0  # ignoring the growing bounds is not safe
