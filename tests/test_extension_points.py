"""The three doors of the planner (safe sets, path families, minimizers) and the horizon.

Each door is shown the way a contributor would use it: a new safe set is one class plus one
registration, a new minimizer one function, a new path family one object; then they plan.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import OptimizeResult

from ellipse_planner import (
    MINIMIZERS,
    SAFE_SETS,
    Objective,
    SafeSet,
    SplinePath,
    certify,
    get_safe_set,
    paper_scenario,
    plan,
    register_minimizer,
    register_safe_set,
    robustness,
    sample_admissible,
)
from ellipse_planner.scenario import Obstacle, Scenario, Sinusoid, Table

# --- a new safe set in a few lines ----------------------------------------------------------

class DiscSet(SafeSet):
    """Test-only: the disc about the nominal centre of radius max(a, b) + sqrt(h^2 + k^2)."""

    name = "disc"
    summary = "disc around the nominal centre (test only)"

    def frame(self, obstacle, t):
        xc, yc, th = obstacle.nominal(t)
        r = np.full(np.shape(t), max(obstacle.a, obstacle.b) + np.hypot(obstacle.h, obstacle.k))
        return xc, yc, th, r, r

    def values(self, grid, u, v, o, ti):
        return grid.half_u[o, ti] - np.hypot(u, v)  # half_u is the radius plus the margin

    def radius(self, psi, a, b, theta, h, k, theta_bound):
        return np.full(np.shape(psi), max(a, b) + np.hypot(h, k))


@pytest.fixture(scope="module")
def disc():
    s = register_safe_set(DiscSet)
    yield s
    del SAFE_SETS["disc"]


def test_a_new_safe_set_plans_and_certifies(disc, paper_plan):
    sc = paper_scenario()
    assert get_safe_set("disc") is disc and "disc" in SAFE_SETS
    res = plan(sc, rng=0, safe_set="disc")
    assert res.safe_set == "disc" and res.certified
    assert certify(sc, res.x, safe_set="disc").certified
    # The disc is larger than the box, so the path keeps farther away than the box's.
    assert res.path_length > paper_plan.path_length
    # Every obstacle value is the disc's: positive exactly inside the disc.
    obj = Objective(sc, safe_set="disc")
    pos = obj.positions(res.x)[0]
    o = sc.obstacles[1]
    xc, yc, _ = o.nominal(obj.t)
    r = max(o.a, o.b) + np.hypot(o.h, o.k)
    np.testing.assert_allclose(obj.obstacle_values(res.x)[0, 1],
                               r - np.hypot(pos[:, 0] - xc, pos[:, 1] - yc), atol=1e-12)


def test_a_new_safe_set_contains_the_admissible_ellipses(disc):
    rng = np.random.default_rng(3)
    o = paper_scenario().obstacles[0]
    t = rng.uniform(0, 10, 400)
    xu, yu, tu = sample_admissible(rng, t.size, o.h, o.k, o.theta_bound)
    xc, yc, th = o.nominal(t)
    phi = rng.uniform(0, 2 * np.pi, t.size)
    c, s = np.cos(th + tu), np.sin(th + tu)
    ex, ey = o.a * np.cos(phi), o.b * np.sin(phi)
    px, py = xc + xu + c * ex - s * ey, yc + yu + s * ex + c * ey  # on admissible ellipses
    from ellipse_planner import safe_set_value

    vals = np.array([safe_set_value(o, px[i], py[i], t[i:i + 1], "disc")[0]
                     for i in range(t.size)])
    assert (vals >= -1e-12).all()


def test_registering_a_taken_name_or_a_non_safe_set_fails(disc):
    with pytest.raises(ValueError, match="already registered"):
        register_safe_set(DiscSet)
    with pytest.raises(TypeError, match="SafeSet"):
        register_safe_set(object())
    with pytest.raises(ValueError, match="safe_set must be one of"):
        plan(paper_scenario(), safe_set="nonsense")


def test_cli_safe_set_choices_read_the_registry(disc, capsys):
    from ellipse_planner.cli import main

    assert main(["plan", "--safe-set", "disc", "--json"]) == 0
    assert '"safe_set": "disc"' in capsys.readouterr().out


# --- a new minimizer in a few lines ---------------------------------------------------------

def random_search(fun, bounds, *, rng=None, n=3000):
    """Test-only minimizer: the best of ``n`` uniform points (population: all of them)."""
    lo, hi = np.asarray(bounds).T
    pop = lo + (hi - lo) * np.random.default_rng(rng).random((n, lo.size))
    f = fun(pop)
    i = int(np.argmin(f))
    return OptimizeResult(x=pop[i], fun=f[i], nit=1, nfev=n, message="random search",
                          population=pop, population_fun=f)


def test_a_new_minimizer_plans_through_the_same_repair_step():
    sc = paper_scenario()
    res = plan(sc, rng=1, minimizer=random_search)
    assert res.certified and res.nfev == 3000 and res.minimizer.endswith("random_search")
    assert res.fun == Objective(sc)(res.x[None])[0]
    again = plan(sc, rng=1, minimizer=random_search)
    np.testing.assert_array_equal(res.x, again.x)


def test_a_registered_minimizer_and_one_without_a_population():
    def best_only(fun, bounds, *, rng=None):
        r = random_search(fun, bounds, rng=rng, n=500)
        return OptimizeResult(x=r.x, fun=r.fun, nit=1, nfev=500, message="x only")

    register_minimizer("test-best-only", best_only)
    try:
        assert "test-best-only" in MINIMIZERS
        res = plan(paper_scenario(), rng=2, minimizer="test-best-only", max_attempts=1)
        assert res.minimizer == "test-best-only" and res.nfev == 500
        assert res.certified == certify(paper_scenario(), res.x).certified
        with pytest.raises(ValueError, match="already registered"):
            register_minimizer("test-best-only", best_only)
    finally:
        del MINIMIZERS["test-best-only"]
    with pytest.raises(ValueError, match="minimizer must be one of"):
        plan(paper_scenario(), minimizer="simplex")


def test_de_is_registered_and_gives_the_same_answer_per_seed():
    a = plan(paper_scenario(), rng=4, minimizer="de", max_nfev=1800)
    b = plan(paper_scenario(), rng=4, minimizer="de", max_nfev=1800)
    assert a.certified and a.nfev == 1800 and a.minimizer == "de"
    np.testing.assert_array_equal(a.x, b.x)


# --- a path family other than the paper's ---------------------------------------------------

QUADRATIC = SplinePath(knots=(0, 2, 4, 6, 8, 10, 12), order=3)  # C1 paths, goal at 7 s


def test_a_quadratic_family_through_objective_certify_plan_and_robustness():
    sc = paper_scenario()
    assert QUADRATIC.degree == 2 and QUADRATIC.t_goal == 7.0 and QUADRATIC.n_free == 6
    res = plan(sc, rng=0, path=QUADRATIC)
    assert res.certified
    obj = Objective(sc, QUADRATIC)
    assert res.fun == obj(res.x[None])[0]
    pos = QUADRATIC.positions(res.x[None], np.array([0.0, 7.0, 9.0]))[0]
    np.testing.assert_allclose(pos, [[0, 0], [1, 1], [1, 1]], atol=1e-12)
    # The sampled objective agrees with a brute-force count on the same grid.
    pts = QUADRATIC.positions(res.x[None], obj.t)[0]
    vals = np.stack([np.minimum(a - np.abs(u), b - np.abs(v)) for a, b, u, v in (
        _box_frame(o, pts, obj.t) for o in sc.obstacles)])
    assert obj.collisions(res.x)[0] == int((vals.max(axis=0) > 0).sum()) == 0
    cert = certify(sc, res.x, path=QUADRATIC)
    assert cert.certified and cert.clearance > 0
    mc = robustness(sc, res.x, runs=200, rng=0, path=QUADRATIC)
    assert mc.collided_runs == 0
    # The length of a curved path: the 2001-sample polyline, close to a 20 001-sample one.
    fine = QUADRATIC.positions(res.x[None], np.linspace(0, 7, 20001))[0]
    exact = np.hypot(*np.diff(fine, axis=0).T).sum()
    assert res.path_length == pytest.approx(exact, rel=1e-6)


def _box_frame(o, pts, t):
    xc, yc, th, a_rb, b_rb = o.box(t)
    dx, dy = pts[:, 0] - xc, pts[:, 1] - yc
    c, s = np.cos(th), np.sin(th)
    return a_rb, b_rb, dx * c + dy * s, dy * c - dx * s


def test_path_family_checks_its_parameters():
    with pytest.raises(ValueError, match="x must have shape"):
        QUADRATIC.positions(np.zeros(5), [0.0])
    with pytest.raises(ValueError, match="finite"):
        certify(paper_scenario(), [np.nan] * 6)
    with pytest.raises(TypeError, match="path must be"):
        plan(paper_scenario(), path=3)
    with pytest.raises(ValueError, match="path must be one of"):
        plan(paper_scenario(), path="spiral")


# --- the horizon ----------------------------------------------------------------------------

def _scenario(horizon, obstacles=()):
    return Scenario(obstacles=tuple(obstacles), domain=(0.0, 1.0, 0.0, 1.0), start=(0.0, 0.0),
                    goal=(1.0, 1.0), horizon=horizon)


def test_an_arrival_after_the_horizon_is_an_error_naming_both():
    sc = _scenario(0.5)
    for call in (lambda: plan(sc), lambda: certify(sc, np.zeros(6)), lambda: Objective(sc),
                 lambda: robustness(sc, np.zeros(6))):
        with pytest.raises(ValueError, match=r"t_goal = 7 s.*horizon of 0.5 s"):
            call()


def test_the_wait_at_the_goal_is_checked_until_the_horizon():
    # An obstacle parks on the goal from t = 8 s on: every path arrives at 7 s and waits.
    parked = Obstacle("P", 0.05, 0.05,
                      Table(np.array([0.0, 7.5, 8.0, 20.0]), np.array([0.5, 0.5, 1.0, 1.0])),
                      Table(np.array([0.0, 7.5, 8.0, 20.0]), np.array([-0.5, -0.5, 1.0, 1.0])),
                      Sinusoid(0.0), h=0.0, k=0.0, theta_bound=0.0)
    x = np.array([0.3, 0.6, 0.9, 0.3, 0.6, 0.9])
    early = _scenario(7.9, [parked])   # the obstacle arrives after the horizon
    late = _scenario(10.0, [parked])
    assert certify(early, x).certified
    cert = certify(late, x)
    assert not cert.certified and cert.reason == "collision" and 7.5 < cert.t_fail < 8.0
    assert cert.obstacle == "P"
    obj = Objective(late)
    assert obj.wait_collisions > 0 and obj.collisions(x)[0] == obj.wait_collisions
    assert Objective(early).wait_collisions == 0
    res = plan(late, rng=0, max_attempts=1, max_generations=5)
    assert not res.certified and not res.success
    assert robustness(late, x, runs=20, rng=0).collided_runs == 20
    assert robustness(early, x, runs=20, rng=0).collided_runs == 0


def test_reported_margin_is_the_last_one_used():
    # The start is inside an obstacle: nothing certifies, every attempt fails.
    blocker = Obstacle("B", 0.1, 0.1, Sinusoid(0.0), Sinusoid(0.0), Sinusoid(0.0))
    sc = _scenario(10.0, [blocker])
    res = plan(sc, rng=0, max_attempts=3, max_generations=3, margin=0.001)
    assert not res.success and res.attempts == 3
    assert res.margin == pytest.approx(0.004)  # 0.001, 0.002, 0.004: three runs
    one = plan(sc, rng=0, max_attempts=1, max_generations=3, margin=0.001)
    assert one.margin == 0.001


def test_every_registry_refuses_a_taken_name():
    # One duplicate policy (issue 20): path families and the gallery used to overwrite
    # silently, while safe sets and minimizers refused.
    from ellipse_planner import (
        GALLERY,
        PATH_FAMILIES,
        bspline_path,
        get_path,
        register_gallery_scenario,
        register_path_family,
    )
    from ellipse_planner.gallery import GalleryEntry
    from ellipse_planner.uncertainty import Bounded, register_uncertainty_model

    before = PATH_FAMILIES["bspline"]
    with pytest.raises(ValueError, match="path family 'bspline' is already registered"):
        register_path_family("bspline", lambda sc, **kw: bspline_path(sc, order=2))
    assert PATH_FAMILIES["bspline"] is before
    crowd = GALLERY["crowd"]
    with pytest.raises(ValueError, match="gallery scenario 'crowd' is already registered"):
        register_gallery_scenario("crowd", GalleryEntry(*crowd))
    assert GALLERY["crowd"] is crowd
    with pytest.raises(ValueError, match="already registered"):
        register_uncertainty_model(Bounded)
    from ellipse_planner.objective import LengthCost, register_cost

    with pytest.raises(ValueError, match="cost 'length' is already registered"):
        register_cost(LengthCost)
    # a new name is still welcome
    try:
        register_path_family("bspline-quadratic", lambda sc, **kw: bspline_path(sc, order=3))
        assert get_path("bspline-quadratic", paper_scenario()).order == 3
    finally:
        PATH_FAMILIES.pop("bspline-quadratic", None)



def test_costs_are_registered_objects_with_gradients():
    """Issue 20: costs are objects with ``value`` and ``value_and_grad``, shared by the
    objective and the refinement; a cost without a gradient is refused by the refinement
    instead of silently becoming the length."""
    from ellipse_planner.objective import COSTS, Cost, Objective, get_cost, register_cost
    from ellipse_planner.paths import BSplinePath
    from ellipse_planner.refine import refine

    assert tuple(COSTS) == ("paper", "length", "time")
    path = BSplinePath(4, 6, t_goal=7.0, free_arrival=True)
    rng = np.random.default_rng(3)
    x = np.r_[rng.uniform(0.1, 0.9, 8), 5.0]
    for name in COSTS:
        cost = get_cost(name)
        value, grad, hess = cost.value_and_grad(path, x, hessian=True)
        h = 1e-6
        fd = np.array([(cost.value_and_grad(path, x + h * e)[0]
                        - cost.value_and_grad(path, x - h * e)[0]) / (2 * h)
                       for e in np.eye(x.size)])
        np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(hess, hess.T, rtol=0, atol=1e-9)

    class Wiggle(Cost):
        name = "wiggle"
        summary = "a test cost without a gradient"

        def value(self, objective, x, length):
            return length() + 0.0 * x[:, 0]

    register_cost(Wiggle)
    try:
        sc = paper_scenario()
        obj = Objective(sc, path, cost="wiggle")
        assert obj.cost == "wiggle" and obj(x[None])[0] >= path.length(x[None])[0]
        with pytest.raises(NotImplementedError, match="cost 'wiggle' has no gradient"):
            refine(obj, x)
    finally:
        COSTS.pop("wiggle")
