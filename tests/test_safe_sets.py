"""Safe sets beyond the box: containment, nesting, the objective's pruning, certify, plan."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ellipse_planner import (
    Objective,
    Obstacle,
    Scenario,
    Sinusoid,
    certify,
    ellipse_points,
    paper_scenario,
    plan,
    robustness,
    sample_admissible,
    uncertain_box,
    uncertain_set_area,
    uncertain_set_radius,
)
from ellipse_planner.cli import main
from ellipse_planner.paths import SplinePath
from ellipse_planner.safe_sets import (
    SAFE_SETS,
    safe_set_area,
    safe_set_radius,
    safe_set_value,
)

axis = st.floats(0.01, 1.0)
offset = st.floats(0.0, 0.5)
angle = st.floats(-np.pi, np.pi)
bound = st.floats(0.0, 2.0)  # rotation bounds on both sides of pi/2


def _static(a, b, theta, h, k, tb):
    return Obstacle("o", a, b, Sinusoid(0.0), Sinusoid(0.0), Sinusoid(theta), h, k, tb)


@settings(max_examples=60, deadline=None)
@given(axis, axis, angle, offset, offset, bound, st.integers(0, 2**32 - 1))
def test_every_safe_set_contains_random_admissible_ellipses(a, b, theta, h, k, tb, seed):
    ob = _static(a, b, theta, h, k, tb)
    rng = np.random.default_rng(seed)
    xu, yu, tu = sample_admissible(rng, 30, h, k, tb)
    xc, yc, tc = sample_admissible(rng, 30, h, k, tb, corners=True)
    pts = ellipse_points(a, b, theta + np.r_[tu, tc], np.r_[xu, xc], np.r_[yu, yc], n=90)
    px, py = pts[..., 0].ravel(), pts[..., 1].ravel()
    t = np.zeros(1)
    scale = 1e-12 * (a + b + h + k)
    for s in SAFE_SETS:
        assert safe_set_value(ob, px[:, None], py[:, None], t, s).min() >= -scale, s


@settings(max_examples=40, deadline=None)
@given(axis, axis, angle, offset, offset, bound, st.integers(0, 2**32 - 1))
def test_safe_sets_nest_box_hull_exact(a, b, theta, h, k, tb, seed):
    ob = _static(a, b, theta, h, k, tb)
    r = 1.5 * (max(a, b) + h + k)
    p = np.random.default_rng(seed).uniform(-r, r, (400, 2))
    vals = [safe_set_value(ob, p[:, :1], p[:, 1:], np.zeros(1), s)[:, 0] for s in SAFE_SETS]
    assert np.all(vals[0] >= vals[1]) and np.all(vals[1] >= vals[2])


@settings(max_examples=25, deadline=None)
@given(axis, axis, angle, offset, offset, bound)
def test_radial_functions_contain_the_exact_set(a, b, theta, h, k, tb):
    psi = np.linspace(-np.pi, np.pi, 181)
    rho = {s: safe_set_radius(psi, a, b, theta, h, k, tb, s) for s in SAFE_SETS}
    # The exact set's radius is at most a bracket's upper end, so where a coarse bracket's
    # upper end is already inside the exact safe set, containment is proven.  The other
    # directions get the fine bracket and are checked against its attained radius.  (The
    # branch and bound grows ~1.4x per halving: for a thin ellipse with no offset on one
    # axis rtol=1e-6 on all 181 directions takes 20 s, on the few open ones 2 s.)
    _, coarse_high = uncertain_set_radius(psi, a, b, theta, h, k, tb, rtol=1e-4)
    open_dirs = rho["exact"] < coarse_high
    true_low, _ = uncertain_set_radius(psi[open_dirs], a, b, theta, h, k, tb, rtol=1e-6)
    assert np.all(rho["exact"][open_dirs] >= true_low * (1 - 1e-9))
    assert np.all(rho["box"] >= rho["hull"] - 1e-12)
    assert np.all(rho["hull"] >= rho["exact"] - 1e-12)


def test_box_radial_area_matches_the_closed_form_and_areas_are_ordered():
    args = (5.0, 2.0, np.deg2rad(135), 0.5, 1.5, np.deg2rad(20))
    a_rb, b_rb = uncertain_box(*args)
    psi = np.arange(8192) * (2 * np.pi / 8192)
    rho = safe_set_radius(psi, *args, "box")
    assert 0.5 * (2 * np.pi / 8192) * np.sum(rho**2) == pytest.approx(4 * a_rb * b_rb, rel=1e-5)
    exact = uncertain_set_area(*args).area
    areas = [safe_set_area(*args, s) for s in SAFE_SETS]
    assert areas[0] > areas[1] >= areas[2] >= exact * (1 - 1e-6)
    assert areas[1] / exact < 1.05  # the hull polygon is tight (the box is 1.18)


def test_box_safe_set_value_is_the_objectives_box_value():
    sc = paper_scenario()
    obj = Objective(sc)
    x = np.random.default_rng(3).uniform(0, 1, (4, 6))
    pos = obj.positions(x)
    ref = obj.obstacle_values(x)
    for i, o in enumerate(sc.obstacles):
        v = safe_set_value(o, pos[..., 0], pos[..., 1], obj.t, "box")
        np.testing.assert_array_equal(v, ref[:, i])


@pytest.mark.parametrize("safe_set", ["hull", "exact"])
@pytest.mark.parametrize("margin", [0.0, 0.004])
def test_pruned_collisions_match_the_full_margin_function(paper_plan, safe_set, margin):
    sc = paper_scenario()
    rng = np.random.default_rng(1)
    near = paper_plan.x + 0.02 * rng.standard_normal((150, 6))
    x = np.r_[rng.uniform(0, 1, (150, 6)), np.clip(near, 0, 0.999)]
    obj = Objective(sc, safe_set=safe_set, margin=margin)
    box = Objective(sc, margin=margin)
    vals = obj.obstacle_values(x)
    np.testing.assert_array_equal(obj.collisions(x), (vals.max(axis=1) > 0).sum(axis=1))
    assert np.all(vals <= box.obstacle_values(x))
    assert np.all(obj.collisions(x) <= box.collisions(x))
    assert (obj.collisions(x) < box.collisions(x)).any()


def test_bad_safe_set_is_refused():
    sc = paper_scenario()
    for call in (lambda: Objective(sc, safe_set="circle"),
                 lambda: plan(sc, safe_set="circle"),
                 lambda: certify(sc, np.full(6, 0.5), safe_set="circle")):
        with pytest.raises(ValueError, match="safe_set must be one of"):
            call()


def _dense_max(sc, x, safe_set, n=70_001):
    path = SplinePath(start=sc.start, goal=sc.goal)
    t = np.linspace(0.0, path.t_goal, n)
    p = path.positions(np.asarray(x)[None], t)[0]
    return max(safe_set_value(o, p[:, 0], p[:, 1], t, safe_set).max() for o in sc.obstacles)


@pytest.fixture(scope="module")
def hull_plan():
    return plan(paper_scenario(), rng=0, safe_set="hull")


def test_plan_against_the_hull_is_certified_shorter_and_cuts_the_boxes(hull_plan, paper_plan):
    sc = paper_scenario()
    res = hull_plan
    assert res.success and res.certified and res.safe_set == "hull" and res.collisions == 0
    assert certify(sc, res.x, safe_set="hull").certified
    assert _dense_max(sc, res.x, "hull") < 0
    # Against the paper's boxes the same path is not clear: the gain is real.
    assert not certify(sc, res.x).certified
    assert res.fun < 0.95 * paper_plan.fun
    assert res.fun == Objective(sc, safe_set="hull")(res.x[None])[0]


def test_hull_path_touches_no_true_ellipse(hull_plan):
    sc = paper_scenario()
    for model in ("constant", "corners"):
        assert robustness(sc, hull_plan.x, runs=300, perturbation=model, rng=0).collided_runs == 0


@pytest.mark.parametrize("safe_set", ["hull", "exact"])
def test_clearance_in_blocks_is_the_same_bits_as_at_once(safe_set, monkeypatch):
    # certify's rounds can hold a million intervals; under changing uncertainty the exact
    # set's tables take a row per time, so clearance works through them in blocks (a case
    # of the property test went from 757 MB to 216 MB): each point's value is its own.
    import ellipse_planner.safe_sets as ss
    from ellipse_planner.uncertainty import Growing

    ob = Obstacle("o", 0.1, 0.03, Sinusoid(0.5, ((0.1, 1.3, 0.0),)), Sinusoid(0.5),
                  Sinusoid(0.3, ((0.5, 2.0, 0.0),)),
                  uncertainty=Growing(h=0.01, k=0.02, theta_bound=0.2, h_rate=0.01,
                                      k_rate=0.005, theta_bound_rate=0.1))
    rng = np.random.default_rng(3)
    t = rng.uniform(0.0, 10.0, 1000)
    p = rng.uniform(0.2, 0.8, (1000, 2))
    whole = ss.get_safe_set(safe_set).clearance(ob, p, t, 0.002)
    monkeypatch.setattr(ss, "CLEARANCE_BLOCK", 7)
    blocks = ss.get_safe_set(safe_set).clearance(ob, p, t, 0.002)
    assert all(np.array_equal(a, b) for a, b in zip(whole, blocks, strict=True))
    assert (whole[0] < 0).any() and (whole[0] > 0).any()  # inside and outside both


def test_certify_reports_a_collision_with_each_safe_set():
    ob = Obstacle("o", 0.1, 0.03, Sinusoid(0.5), Sinusoid(0.5), Sinusoid(0.3), 0.01, 0.01,
                  np.deg2rad(10))
    sc = Scenario(obstacles=(ob,))
    x = np.array([0.5, 0.5, 0.5, 0.5, 0.5, 0.5])  # the path runs through the centre
    for s in ("hull", "exact"):
        c = certify(sc, x, safe_set=s)
        assert not c.certified and c.reason == "collision" and c.obstacle == "o"
        assert _dense_max(sc, x, s) > 0


@pytest.mark.parametrize("safe_set", ["hull", "exact"])
def test_certified_means_clear_on_a_dense_grid(safe_set):
    sc = paper_scenario()
    rng = np.random.default_rng(5)
    checked = 0
    for x in rng.uniform(0, 1, (60, 6)):
        c = certify(sc, x, safe_set=safe_set)
        if c.certified:
            checked += 1
            assert _dense_max(sc, x, safe_set, n=20_001) <= -c.clearance + 1e-12
    assert checked >= 1


def test_plan_exact_is_certified():
    sc = paper_scenario()
    res = plan(sc, rng=1, safe_set="exact")
    assert res.success and certify(sc, res.x, safe_set="exact").certified
    assert _dense_max(sc, res.x, "exact") < 0


def test_cli_plan_with_safe_set_hull(capsys):
    # In this process: the command's exit status from a process is tested in test_cli.py.
    assert main(["plan", "--seed", "0", "--safe-set", "hull", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["certified"] and out["safe_set"] == "hull"
    assert out["fun"] == Objective(paper_scenario(), safe_set="hull")(np.array([out["x"]]))[0]
    with pytest.raises(SystemExit) as bad:
        main(["plan", "--safe-set", "disk"])
    assert bad.value.code == 2 and capsys.readouterr().err.startswith("error:")


def test_n_starts_keeps_the_first_start_and_returns_the_best():
    sc = paper_scenario()
    one = plan(sc, rng=3, safe_set="hull")
    many = plan(sc, rng=3, safe_set="hull", n_starts=3)
    assert many.start_funs.size == 3 and many.start_funs[0] == one.fun
    assert many.certified and many.fun == many.start_funs.min()
    with pytest.raises(ValueError, match="n_starts"):
        plan(sc, n_starts=0)


def test_area_over_time_orders_the_sets():
    from ellipse_planner.studies.beyond_the_box import area_over_time

    areas = area_over_time(paper_scenario(), [0.0, 2.5], n_psi=512)
    assert set(areas) == {"true", *SAFE_SETS}
    assert np.all(areas["box"] > areas["hull"])
    assert np.all(areas["hull"] >= areas["exact"])
    assert np.all(areas["exact"] >= areas["true"] * (1 - 1e-4))


def test_grid_frames_are_reused_bit_for_bit_and_bounded(monkeypatch):
    # A plan builds the same frames once per margin; the kept ones must be what a fresh
    # computation gives, read-only, keyed by the obstacles' identity and the times' bits,
    # and the cache must stay within its byte budget.
    from ellipse_planner import safe_sets as S

    sc = paper_scenario()
    t = np.linspace(0.0, 10.0, 1001)
    for name in ("box", "hull", "exact"):
        s = SAFE_SETS[name]
        monkeypatch.setattr(S, "_FRAME_CACHE", type(S._FRAME_CACHE)())
        calls = []
        frame = type(s).frame
        monkeypatch.setattr(type(s), "frame", lambda self, o, tt, calls=calls, frame=frame:
                            calls.append(o) or frame(self, o, tt))
        g0 = s.grid(sc.obstacles, t, 0.0)
        g1 = s.grid(sc.obstacles, t, 0.004)
        assert len(calls) == len(sc.obstacles)  # the second margin computed no frame
        fresh = [frame(s, o, t) for o in sc.obstacles]
        for i, (xc, yc, th, a_out, b_out) in enumerate(fresh):
            for got, want in ((g1.xc[i], xc), (g1.yc[i], yc), (g1.theta[i], th),
                              (g0.half_u[i], a_out), (g1.half_u[i], a_out + 0.004),
                              (g1.half_v[i], b_out + 0.004), (g1.cos[i], np.cos(th))):
                assert np.array_equal(got, want)
        with pytest.raises(ValueError, match="read-only"):
            g1.xc[0, 0] = 0.0
        # other times, or another scenario's obstacles (equal but not the same objects)
        s.grid(sc.obstacles, t + 1e-12, 0.0)
        s.grid(paper_scenario().obstacles, t, 0.0)
        assert len(calls) == 3 * len(sc.obstacles)
        monkeypatch.undo()
    monkeypatch.setattr(S, "FRAME_CACHE_BYTES", 3 * 7 * 5 * 1001 * 8)
    monkeypatch.setattr(S, "_FRAME_CACHE", type(S._FRAME_CACHE)())
    box = SAFE_SETS["box"]
    for shift in range(5):
        box.grid(sc.obstacles, t + shift, 0.0)
    assert len(S._FRAME_CACHE) == 3
    assert sum(e[3] for e in S._FRAME_CACHE.values()) <= S.FRAME_CACHE_BYTES
