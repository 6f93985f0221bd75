"""Paths, the paper's objective, continuous-time certification and the planner (§2, §4)."""

import numpy as np
import pytest

from ellipse_planner.certify import certify
from ellipse_planner.objective import Objective
from ellipse_planner.paths import SplinePath
from ellipse_planner.planner import plan
from ellipse_planner.scenario import Obstacle, Scenario, Sinusoid, paper_scenario

X0 = np.array([0.3, 0.6, 0.9, 0.05, 0.3, 0.7])


# --- path -----------------------------------------------------------------------------------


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


# --- certification --------------------------------------------------------------------------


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
    f = _naive_obstacle_function(sc, res.x[None], t)
    assert -f.max() >= res.certificate.clearance


# --- planner --------------------------------------------------------------------------------


def test_plan_is_certified_deterministic_and_reports_the_paper_objective():
    sc = paper_scenario()
    a = plan(sc, rng=3)
    b = plan(sc, rng=3)
    assert a.success and a.certified and a.collisions == 0
    np.testing.assert_array_equal(a.x, b.x)
    assert a.fun == b.fun
    obj = Objective(sc)
    assert a.fun == pytest.approx(obj(a.x[None])[0], rel=0, abs=1e-12)
    assert a.max_obstacle_function < 0
    assert np.all((a.x >= 0) & (a.x < 1))
    assert len(a.history["best"]) == a.history["mean"].size


def test_paper_mode_can_pass_the_sampled_check_without_certification():
    sc = paper_scenario()
    let_through = 0
    for seed in range(3):
        r = plan(sc, rng=seed, mode="paper")
        assert r.success == r.certified
        let_through += r.sample_collision_free and not r.certified
    assert let_through >= 1


def test_plan_never_claims_success_without_certificate():
    # Walls that the path cannot pass: the goal corner is covered at all times.
    wall = Obstacle("wall", 0.3, 0.3, Sinusoid(1.0), Sinusoid(1.0), Sinusoid(0.0))
    sc = Scenario(obstacles=(wall,))
    r = plan(sc, rng=0, max_attempts=2, max_generations=30)
    assert not r.success and not r.certified
    assert "no certified" in r.message


def test_plan_bad_arguments():
    sc = paper_scenario()
    with pytest.raises(ValueError, match="mode"):
        plan(sc, mode="fast")
    with pytest.raises(ValueError, match="margin"):
        plan(sc, margin=-1)
    with pytest.raises(ValueError, match="dt"):
        plan(sc, dt=0)


def test_population_refine_runs_the_minimizer_as_the_planner_and_fun_follows_cost():
    """Issue 20's bugs: ``seed=None`` (now ``strategy="population+refine"``; the old keyword
    still works, with a DeprecationWarning) skips the lattice (no seed route, and the
    minimizer is not called a fallback), and ``fun`` is the fitness for ``cost``, not the
    paper's."""
    from ellipse_planner.gallery import gallery_scenario
    from ellipse_planner.paths import get_path

    sc = gallery_scenario("crossing", n_obstacles=2)
    messages = []
    res = plan(sc, path=get_path("bspline", sc), v_max=1.5, strategy="population+refine",
               rng=0, progress=messages.append)
    assert res.seed_routes == [] and res.nit > 0 and not res.fallback
    assert res.fallback_runs == 0 and res.certified and res.strategy == "population+refine"
    assert messages and messages[0].startswith("strategy 'population+refine': running the ga")
    assert res.cost == "length" and res.fun == res.path_length  # no norm term, no CF
    paper_fun = Objective(sc, get_path("bspline", sc), cost="paper")(res.x[None])[0]
    assert paper_fun > res.fun + 1.0  # what the docstring used to promise is another number
    with pytest.warns(DeprecationWarning, match="seed=None is strategy='population"):
        old = plan(sc, path=get_path("bspline", sc), v_max=1.5, seed=None, rng=0)
    np.testing.assert_array_equal(old.x, res.x)
    assert plan(sc, path=get_path("bspline", sc), v_max=1.5, rng=0).strategy == \
        "lattice+refine"
    with pytest.raises(ValueError, match="strategy 'lattice\\+refine' needs a family"):
        plan(sc, strategy="lattice+refine")
    with pytest.raises(ValueError, match="strategy must be one of"):
        plan(sc, strategy="annealing")


def test_problem_resolves_once_and_certifies_its_window():
    from ellipse_planner.planner import Problem

    sc = paper_scenario()
    pr = Problem(sc)
    assert pr.cost == "paper" and pr.window == (0.0, 10.0) and not pr.smooth
    assert pr.objective(0.004) is pr.objective(0.004)
    res = plan(sc, rng=0)
    assert pr.certify(res.x) == certify(sc, res.x)
    assert res.path is not None and res.path.n_free == 6  # the result carries its family


def _first_plan():
    """A fixed-arrival cubic plan on the paper's scene (7 s), still moving at 3 s."""
    from ellipse_planner.paths import get_path

    sc = paper_scenario()
    fam = get_path("bspline", sc, free_arrival=False)
    return sc, fam, plan(sc, path=fam, v_max=1.5, rng=0)


def test_replanning_from_three_seconds_joins_with_continuous_velocity():
    """Issue 20, Done when: plan from t0 = 3 s mid-path with the executed path's position
    and velocity; the new path joins it with continuous velocity and is certified on
    [3, 10] s (its window), not only from 0."""
    sc, fam, first = _first_plan()
    assert first.certified and first.t_goal == 7.0
    p = first.path.positions(first.x[None], [3.0])[0, 0]
    v = first.path.velocities(first.x[None], [3.0])[0, 0]
    assert np.hypot(*v) > 0.05  # mid-path: the robot is moving at 3 s
    res = plan(sc, path=fam, v_max=1.5, rng=1, window=(3.0, 10.0), start=p, start_velocity=v)
    assert res.certified and res.window == (3.0, 10.0) and "[3, 10] s" in res.message
    assert res.path.t0 == 3.0 and res.t_goal == 7.0
    joint_p = res.path.positions(res.x[None], [3.0])[0, 0]
    joint_v = res.path.velocities(res.x[None], [3.0])[0, 0]
    np.testing.assert_array_equal(joint_p, p)
    np.testing.assert_allclose(joint_v, v, rtol=0, atol=1e-12)
    cert = certify(sc, res.x, path=res.path, window=(3.0, 10.0), v_max=1.5)
    assert cert.certified and cert.clearance > 0
    # and it reaches the goal, then waits there
    np.testing.assert_allclose(res.path.positions(res.x[None], [7.0, 10.0])[0],
                               [sc.goal, sc.goal], rtol=0, atol=1e-12)


def test_free_terminal_ends_anywhere_and_prices_the_distance_left():
    sc, fam, first = _first_plan()
    p = first.path.positions(first.x[None], [3.0])[0, 0]
    v = first.path.velocities(first.x[None], [3.0])[0, 0]
    res = plan(sc, path=fam, v_max=1.5, rng=1, window=(3.0, 5.0), start=p, start_velocity=v,
               terminal="free")
    assert res.certified and res.path.terminal == "free" and res.t_goal == 5.0
    end = res.path.end_points(res.x[None])[0]
    left = float(np.hypot(*(np.asarray(sc.goal) - end)))
    assert left < float(np.hypot(*(np.asarray(sc.goal) - p))) - 0.1  # it made progress
    assert res.fun == pytest.approx(res.path_length + left, rel=1e-12)
    np.testing.assert_allclose(res.path.velocities(res.x[None], [3.0])[0, 0], v, atol=1e-12)
    assert certify(sc, res.x, path=res.path, window=(3.0, 5.0)).certified


def test_plans_from_another_moment_need_a_family_that_can_start_then():
    sc = paper_scenario()
    with pytest.raises(ValueError, match="SplinePath starts at t = 0"):
        plan(sc, window=(3.0, 10.0), max_generations=2)
    with pytest.raises(ValueError, match="window must have 0 <= t0 < t_end"):
        plan(sc, window=(5.0, 4.0))
    with pytest.raises(ValueError, match="after the scenario's horizon"):
        plan(sc, window=(0.0, 11.0))


def test_a_warm_start_from_the_previous_plan_is_refined_and_kept():
    """``plan(x0=previous)``: the smooth pipeline refines and certifies the previous result
    first and stops there; the GA starts from it (its first individual)."""
    from ellipse_planner.gallery import gallery_scenario
    from ellipse_planner.paths import get_path

    sc = gallery_scenario("crowd", n_obstacles=20)
    fam = get_path("bspline", sc)
    cold = plan(sc, path=fam, v_max=1.5, rng=0)
    warm = plan(sc, path=fam, v_max=1.5, rng=0, x0=cold)
    assert warm.certified and [e["route"] for e in warm.seed_routes] == ["warm"]
    assert warm.seed_routes[0]["chosen"] and "seed route 'warm'" in warm.message
    assert warm.path_length <= cold.path_length + 1e-6
    # the minimizer's contract: the GA's best is never worse than its warm start
    res = plan(sc, path=fam, v_max=1.5, rng=0, seed=None, x0=cold.x, max_generations=3)
    assert res.fun <= Objective(sc, fam, v_max=1.5)(cold.x[None])[0] + 1e-12
