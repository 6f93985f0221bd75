"""The planner (§4): certified, deterministic, its strategies, windows and warm starts."""

import numpy as np
import pytest

from ellipse_planner.certify import certify
from ellipse_planner.objective import Objective
from ellipse_planner.planner import plan
from ellipse_planner.scenario import Obstacle, Scenario, Sinusoid, paper_scenario

X0 = np.array([0.3, 0.6, 0.9, 0.05, 0.3, 0.7])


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
    # the minimizer's contract: the GA's best is never worse than its warm start (its
    # history; the refinement after it minimises the penalised length, not this fitness)
    res = plan(sc, path=fam, v_max=1.5, rng=0, seed=None, x0=cold.x, max_generations=3)
    start_fitness = Objective(sc, fam, v_max=1.5)(cold.x[None])[0]
    assert np.all(res.history["best"] <= start_fitness + 1e-12)


def test_problem_takes_the_issues_positional_order():
    from ellipse_planner.paths import get_path
    from ellipse_planner.planner import Problem

    sc = paper_scenario()
    fam = get_path("bspline", sc)
    pr = Problem(sc, fam, "hull", "length", 1.5, (0.0, 10.0))
    assert (pr.safe_set.name, pr.cost, pr.v_max, pr.window) == ("hull", "length", 1.5,
                                                                (0.0, 10.0))
    assert pr.smooth and pr.path is fam
