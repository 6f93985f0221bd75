"""Smooth path families beyond the paper (issue 10): clamped B-splines, free arrival, length
and time costs, the speed limit, the lattice seed and the local refinement."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.interpolate import BSpline

from ellipse_planner import (
    BSplinePath,
    Objective,
    bspline_path,
    certify,
    paper_scenario,
    plan,
    robustness,
)
from ellipse_planner.cli import main, path_samples
from ellipse_planner.refine import fit_to_samples, refine, space_time_seed

SC = paper_scenario()


@pytest.mark.parametrize(("order", "n"), [(2, 4), (3, 5), (4, 7), (5, 9), (6, 6)])
def test_clamped_basis_and_positions_match_scipy(order, n):
    path = BSplinePath(order, n, t_goal=8.0, free_arrival=True)
    x = np.r_[np.random.default_rng(order).random(2 * (n - 2)), 5.5]
    t = np.linspace(0.0, 8.0, 501)
    pts = path.control_polygon(x)[0]
    ref = np.stack([BSpline(path.knots, pts[:, a], path.degree)(np.clip(t / 5.5, 0, 1))
                    for a in (0, 1)], axis=-1)
    np.testing.assert_allclose(path.positions(x, t)[0], ref, atol=1e-12)
    # Clamped: the ends are the start and the goal, and the robot waits there exactly.
    np.testing.assert_array_equal(path.positions(x, [0.0])[0, 0], path.start)
    np.testing.assert_array_equal(path.positions(x, [5.5, 6.0, 8.0])[0], [path.goal] * 3)


@pytest.mark.parametrize(("order", "n", "free"), [(4, 7, True), (3, 6, False), (2, 5, True)])
def test_speed_bound_holds_everywhere_and_length_is_accurate(order, n, free):
    path = BSplinePath(order, n, t_goal=7.0, free_arrival=free)
    rng = np.random.default_rng(n)
    for _ in range(5):
        x = rng.random(path.n_free)
        if free:
            x[-1] = rng.uniform(1.0, 7.0)
        t = np.linspace(0.0, path.arrival_time(x)[0], 200001)  # the moving part
        pos = path.positions(x, t)[0]
        speed = np.hypot(*np.diff(pos, axis=0).T) / np.diff(t)
        assert speed.max() <= path.speed_bound(x)[0] * (1 + 1e-9)
        polyline = np.hypot(*np.diff(pos, axis=0).T).sum()
        assert path.length(x)[0] == pytest.approx(polyline, rel=1e-6)


def _free_x(path, pts, T=5.0):
    """The free parameters of ``path`` whose control polygon is ``pts`` (start and goal ends)."""
    inner = pts[1:-1]
    return np.r_[inner[:, 0], inner[:, 1], [T] if path.free_arrival else []]


def _smooth_polygon(rng, n):
    """Control points along a gentle curve from (0, 0) to (1, 1), a little jitter on each."""
    u = np.linspace(0.0, 1.0, n)
    pts = np.stack([u, u + 0.3 * np.sin(np.pi * u)], axis=-1)
    pts[1:-1] += 0.2 / (n - 1) * rng.normal(size=(n - 2, 2))
    return pts


def _quad_length(path, pts, splits=()):
    """The length by scipy's quad of the exact speed, span by span (and at ``splits``)."""
    from scipy.integrate import quad

    velocity = BSpline(path.knots, pts, path.degree).derivative()
    edges = np.unique(np.r_[path.knots, list(splits)])
    return sum(quad(lambda s: np.hypot(*velocity(s)), a, b, epsabs=0.0, epsrel=1e-13,
                    limit=200)[0] for a, b in zip(edges[:-1], edges[1:], strict=True))


@pytest.mark.parametrize(("order", "n"), [(2, 10), (3, 6), (4, 7), (4, 12), (5, 9), (7, 10),
                                          (10, 13), (12, 12), (16, 17), (16, 16)])
def test_length_matches_quad_of_the_exact_speed(order, n):
    # Gauss-Legendre per knot span against adaptive quadrature of scipy's spline: smooth paths
    # to rounding (measured: 3e-16), at every order up to paths.MAX_ORDER = 16 and also with
    # a single span.
    path = BSplinePath(order, n, free_arrival=True, t_goal=10.0)
    rng = np.random.default_rng(order * 100 + n)
    for _ in range(3):
        pts = _smooth_polygon(rng, n)
        x = _free_x(path, pts)
        np.testing.assert_array_equal(path.control_polygon(x)[0], pts)
        assert path.length(x)[0] == pytest.approx(_quad_length(path, pts), rel=1e-9)


def test_linear_paths_have_the_exact_polyline_length():
    # Order 2: the speed is constant on each knot span, so one node per span is exact, also
    # when the knots (1/9, 2/9, ...) do not fall on any sample grid.
    path = BSplinePath(2, 10, free_arrival=True, t_goal=10.0)
    pts = _smooth_polygon(np.random.default_rng(0), 10)
    polyline = np.hypot(*np.diff(pts, axis=0).T).sum()
    assert path.length(_free_x(path, pts))[0] == pytest.approx(polyline, rel=1e-14)


@pytest.mark.parametrize(("order", "n"), [(2, 5), (3, 6), (4, 7), (6, 10), (12, 14)])
def test_length_and_gradient_total_is_the_length(order, n):
    path = BSplinePath(order, n, free_arrival=True, t_goal=10.0)
    rng = np.random.default_rng(n)
    x = np.r_[rng.random(2 * (n - 2)), 5.0]
    pts = path.control_polygon(x)[0]
    total, grad = path.length_and_gradient(pts, smoothing=0.0)
    assert grad.shape == (n, 2)
    assert total == pytest.approx(path.length(x)[0], rel=1e-13)
    total, grad, hess = path.length_and_gradient(pts, hessian=True)
    assert total == pytest.approx(path.length(x)[0], rel=1e-13) and hess.shape == (n, 2, n, 2)
    # smoothing eps [length / unit s] lowers the length by less than eps
    eps = 1e-4
    smoothed = path.length_and_gradient(pts, smoothing=eps)[0]
    assert total - eps < smoothed <= total


@pytest.mark.parametrize(("order", "n", "eps"), [(4, 7, 0.0), (4, 7, 1e-3), (6, 10, 1e-3)])
def test_length_gradient_and_hessian_match_finite_differences(order, n, eps):
    path = BSplinePath(order, n, free_arrival=True, t_goal=10.0)
    pts = _smooth_polygon(np.random.default_rng(order), n)
    if eps:  # the path stands still for a moment (a kink in the length): smoothing's case
        pts[3:6] = pts[3]
    total, grad, hess = path.length_and_gradient(pts, hessian=True, smoothing=eps)
    h = 1e-6
    for i, a in [(1, 0), (3, 1), (4, 0), (n - 2, 1)]:
        step = np.zeros_like(pts)
        step[i, a] = h
        up = path.length_and_gradient(pts + step, smoothing=eps)
        down = path.length_and_gradient(pts - step, smoothing=eps)
        assert grad[i, a] == pytest.approx((up[0] - down[0]) / (2 * h), abs=1e-7)
        np.testing.assert_allclose(hess[i, a], (up[1] - down[1]) / (2 * h), rtol=1e-5, atol=1e-4)
    flat = hess.reshape(2 * n, 2 * n)
    np.testing.assert_array_equal(flat, flat.T)


def test_length_where_the_path_stands_still():
    # Where p' = 0 the speed has a kink and Gauss-Legendre converges only as the square of
    # the node spacing.  Three equal consecutive control points stop a cubic at a knot, a
    # span's end, where the speed on either side is a polynomial: exact to rounding.  A cusp
    # inside a span (p'(s0) = 0, made by moving one control point) is the worst case: 1e-8 to
    # 3e-7 here, up to a few 1e-6 measured over random cusps (as with the 2049-point
    # polyline this replaced).
    path = BSplinePath(4, 7, free_arrival=True, t_goal=10.0)
    pts = _smooth_polygon(np.random.default_rng(1), 7)
    pts[2:5] = pts[2]
    total = path.length_and_gradient(pts)[0]
    assert total == pytest.approx(_quad_length(path, pts), rel=1e-12)
    for s0 in (0.3, 0.61, 0.87):
        pts = _smooth_polygon(np.random.default_rng(2), 7)
        db = path.basis_derivative_at([s0])[0]
        k = int(np.argmax(np.abs(db[1:-1]))) + 1
        pts[k] -= (db @ pts) / db[k]  # now p'(s0) = 0
        assert np.hypot(*(db @ pts)) < 1e-12
        total = path.length_and_gradient(pts)[0]
        assert total == pytest.approx(_quad_length(path, pts, [s0]), rel=1e-6)


def test_gauss_legendre_table_is_numpys_rule():
    from ellipse_planner import paths

    x, w = np.polynomial.legendre.leggauss(16)
    table = np.array(paths._GAUSS_LEGENDRE_16)
    np.testing.assert_allclose(table[:, 0], x[8:], rtol=0, atol=1e-15)
    np.testing.assert_allclose(table[:, 1], w[8:], rtol=0, atol=1e-15)
    assert 2 * table[:, 1].sum() == pytest.approx(2.0, rel=1e-15)


def test_bad_family_options_name_the_option():
    with pytest.raises(ValueError, match="order must be an integer >= 2"):
        BSplinePath(1, 5)
    with pytest.raises(ValueError, match="order must be an integer >= 2"):
        BSplinePath(0, 5)
    with pytest.raises(ValueError, match="control_points must be >= the order"):
        BSplinePath(5, 4)
    with pytest.raises(ValueError, match="t_min"):
        BSplinePath(4, 6, t_goal=5.0, free_arrival=True, t_min=6.0)
    with pytest.raises(ValueError, match="v_max"):
        Objective(SC, bspline_path(SC), v_max=0.0)
    with pytest.raises(ValueError, match="v_max"):
        plan(SC, path=bspline_path(SC), v_max=-1.0)
    with pytest.raises(ValueError, match="cost must be one of"):
        Objective(SC, cost="energy")
    with pytest.raises(ValueError, match=r"t_goal = 12 s.*horizon of 10 s"):
        plan(SC, path=BSplinePath(4, 6, t_goal=12.0, free_arrival=True))


def test_free_arrival_is_bounded_by_the_horizon():
    path = bspline_path(SC, free_arrival=True)
    assert path.t_goal == SC.horizon and path.bounds(SC.domain)[-1] == (0.5, 10.0)
    fixed = bspline_path(SC, free_arrival=False)
    assert fixed.t_goal == 7.0 and fixed.n_free == 2 * (fixed.n_control - 2)


def test_length_and_time_costs():
    path = bspline_path(SC)
    x = np.r_[np.linspace(0, 1, 7)[1:-1], np.linspace(0, 1, 7)[1:-1], 4.0]  # the diagonal
    for cost, expect in (("length", np.sqrt(2)), ("time", 4.0)):
        obj = Objective(SC, path, cost=cost)
        cf = obj.collisions(x)[0]
        assert cf > 0  # the diagonal crosses E3's box
        assert obj(x)[0] == pytest.approx(expect + cf, rel=1e-9)
    slow = Objective(SC, path, cost="length", v_max=1.0)
    fast = x.copy()
    fast[-1] = 0.5  # sqrt(2) in 0.5 s: the speed bound is far above 1
    assert slow.speed_penalty(fast)[0] > 1 and slow.speed_penalty(x)[0] == 0


def test_certify_refuses_a_path_above_the_speed_limit():
    path = bspline_path(SC)
    res = plan(SC, rng=0, path=path, v_max=1.5)
    v = path.speed_bound(res.x)[0]
    assert certify(SC, res.x, path=path, v_max=1.5).certified
    cert = certify(SC, res.x, path=path, v_max=0.5 * v)
    assert not cert.certified and cert.reason == "speed limit"


def test_smooth_plan_is_certified_short_and_robust():
    path = bspline_path(SC, order=4, control_points=7)
    res = plan(SC, rng=3, path=path, v_max=1.5)
    assert res.certified and res.cost == "length" and res.v_max == 1.5
    assert res.speed_bound <= 1.5 and res.speed_bound == path.speed_bound(res.x)[0]
    assert np.sqrt(2) < res.path_length < 1.45  # the paper's family cannot go below ~1.52
    assert 0.5 <= res.t_goal <= SC.horizon
    assert robustness(SC, res.x, runs=200, rng=0, path=path).collided_runs == 0
    again = plan(SC, rng=3, path=path, v_max=1.5)
    np.testing.assert_array_equal(res.x, again.x)


def test_lattice_seed_is_a_valid_space_time_polyline():
    path = bspline_path(SC)
    obj = Objective(SC, path, margin=0.003)
    rows = space_time_seed(obj, v_max=1.5)
    t, xy = rows[:, 0], rows[:, 1:]
    np.testing.assert_array_equal(xy[0], SC.start)
    np.testing.assert_array_equal(xy[-1], SC.goal)
    assert np.all(np.diff(t) > 0) and t[-1] <= SC.horizon
    speed = np.hypot(*np.diff(xy, axis=0).T) / np.diff(t)
    assert speed.max() <= 1.5 + 1e-9
    length = np.hypot(*np.diff(xy, axis=0).T).sum()
    assert np.sqrt(2) <= length < 1.5
    x0 = fit_to_samples(path, rows, SC.domain)
    x1 = refine(obj, x0, v_max=1.5)
    # From a start inside the grown sets the refinement repairs; from a clear one it shortens.
    if obj.collisions(x0[None])[0] == 0:
        assert path.length(x1)[0] < path.length(x0)[0]
    else:
        assert obj.collisions(x1[None])[0] < obj.collisions(x0[None])[0]
    # The refined path may touch the sets grown by the margin; it must clear the true ones,
    # provably and within the speed limit.
    assert Objective(SC, path, margin=0.0).collisions(x1)[0] == 0
    cert = certify(SC, x1, path=path, v_max=1.5)
    if not cert.certified:  # it cut a corner between samples: the planner's margin bump
        assert cert.reason == "collision"
        x1 = refine(Objective(SC, path, margin=0.006), x1, v_max=1.5)
    assert certify(SC, x1, path=path, v_max=1.5).certified


def test_refinement_converges_to_its_tolerance():
    # The last weight's run ends with every free gradient component at most gtol (or flat to
    # rounding), not at an iteration cap: no warning, and a restart from the result stays put.
    import warnings

    path = bspline_path(SC, order=4, control_points=7)
    obj = Objective(SC, path, margin=0.003)
    x0 = fit_to_samples(path, space_time_seed(obj, v_max=1.5), SC.domain)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        x1 = refine(obj, x0, v_max=1.5)
        x2 = refine(obj, x1, v_max=1.5, weights=(1e6,))
    assert np.max(np.abs(x2 - x1)) < 1e-6
    assert abs(path.length(x2)[0] - path.length(x1)[0]) < 1e-9


def test_fixed_order_linear_algebra_matches_numpy():
    from ellipse_planner.fixed_order import cholesky_solve, dot, matmul, matvec

    rng = np.random.default_rng(0)
    for m, k, n in [(5, 3, 2), (40, 7, 2), (7, 300, 2), (3, 0, 4), (11, 40, 11)]:
        a, b = rng.normal(size=(m, k)), rng.normal(size=(k, n))
        np.testing.assert_allclose(matmul(a, b), a @ b, rtol=1e-12, atol=1e-12)
    for shape_a, shape_b in [((4, 30, 4), (4, 4, 2)), ((3, 10, 500), (3, 500, 3)),
                             ((5, 6, 7), (7, 2))]:  # stacks, one matrix per leading index
        a, b = rng.normal(size=shape_a), rng.normal(size=shape_b)
        out = matmul(a, b)
        np.testing.assert_allclose(out, a @ b, rtol=1e-12, atol=1e-12)
        for j in range(a.shape[0]):  # each matrix of a stack: the bits of a 2-d call
            assert out[j].tobytes() == matmul(a[j], b[j] if b.ndim == 3 else b).tobytes()
    a, v = rng.normal(size=(6, 9)), rng.normal(size=9)
    np.testing.assert_allclose(matvec(a, v), a @ v, rtol=1e-12, atol=1e-12)
    assert dot(v, v) == pytest.approx(v @ v, rel=1e-14)
    s = a @ a.T + 6 * np.eye(6)
    rhs = rng.normal(size=(6, 2))
    np.testing.assert_allclose(cholesky_solve(s, rhs), np.linalg.solve(s, rhs), rtol=1e-10)
    np.testing.assert_allclose(cholesky_solve(s, rhs[:, 0]), np.linalg.solve(s, rhs[:, 0]),
                               rtol=1e-10)
    with pytest.raises(np.linalg.LinAlgError, match="positive definite"):
        cholesky_solve(-s, rhs)


@pytest.mark.parametrize("order,n", [(2, 3), (3, 6), (4, 7), (6, 10), (12, 20)])
def test_span_polynomials_match_scipy(order, n):
    # The per-span polynomials (Cox-de Boor on polynomials, no linear solve) against scipy's
    # BSpline, values and derivatives.
    path = BSplinePath(order, n, free_arrival=True, t_goal=10.0)
    s = np.linspace(0.0, 1.0, 1001) * 0.99993 + 1e-5  # off the knots (order 2's kinks)
    ref = BSpline.design_matrix(s, path.knots, path.degree).toarray()
    np.testing.assert_allclose(path.basis_at(s), ref, atol=1e-12)
    dref = np.stack([BSpline(path.knots, np.eye(n)[i], path.degree).derivative()(s)
                     for i in range(n)], axis=1)
    np.testing.assert_allclose(path.basis_derivative_at(s), dref,
                               atol=1e-12 * np.abs(dref).max())


def test_refinement_gradient_matches_finite_differences():
    # The penalty's gradient is analytic; check it against central differences.
    from scipy.optimize import check_grad

    path = bspline_path(SC, order=4, control_points=6)
    obj = Objective(SC, path, margin=0.003)
    captured = {}

    def spy(fun, x, lo, hi, **kw):
        captured["f"] = fun
        raise StopIteration

    import ellipse_planner.refine as refine_module

    original = refine_module._newton
    refine_module._newton = spy
    try:
        with pytest.raises(StopIteration):
            refine(obj, np.r_[np.random.default_rng(0).random(8) * 0.8 + 0.1, 6.0], v_max=0.3)
    finally:
        refine_module._newton = original
    f = captured["f"]
    for seed in (1, 2, 3):  # random points: inside boxes, over the speed limit
        x = np.r_[np.random.default_rng(seed).random(8) * 0.8 + 0.1, 5.0]
        err = check_grad(lambda z: f(z, False)[0], lambda z: f(z, True)[1], x, epsilon=1e-7)
        assert err < 1e-4 * max(1.0, np.linalg.norm(f(x, True)[1]))
        # a trial step's value-only evaluation gives the full evaluation's value, bit for bit
        assert f(x, False)[0] == f(x, True)[0]
        # the Gauss-Newton Hessian is symmetric and positive semi-definite
        hess = f(x, True)[2]
        np.testing.assert_allclose(hess, hess.T, rtol=0, atol=1e-12 * np.abs(hess).max())
        assert np.linalg.eigvalsh(hess).min() > -1e-9 * np.abs(hess).max()


def test_cli_bspline_json_has_the_samples(capsys):
    status = main(["plan", "--path", "bspline", "--free-arrival", "--v-max", "1.5",
                   "--objective", "length", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert status == 0 and out["certified"] and out["path"] == "bspline"
    rows = np.array(out["samples"])
    assert rows[0].tolist() == [0.0, 0.0, 0.0] and rows[-1, 0] == out["t_goal"]
    assert rows[-1, 1:].tolist() == [1.0, 1.0]
    assert np.allclose(np.diff(rows[:-1, 0]), 0.01) and 0 < rows[-1, 0] - rows[-2, 0] <= 0.01
    assert out["speed_bound"] <= 1.5 and out["objective"] == "length"


@pytest.mark.parametrize(("argv", "message"), [
    (["--path", "bspline", "--order", "0"], "--order: must be >= 1"),
    (["--path", "bspline", "--order", "1"], "order must be an integer >= 2"),
    (["--path", "bspline", "--order", "5", "--control-points", "4"],
     "control_points must be >= the order"),
    (["--v-max", "0"], "--v-max: must be a finite number > 0"),
    (["--order", "3"], "--order needs --path bspline"),
])
def test_cli_bad_options_give_one_line_errors(capsys, argv, message):
    try:
        status = main(["plan", *argv])
    except SystemExit as exc:  # argparse's own errors
        status = exc.code
    err = capsys.readouterr().err
    assert status == 2 and message in err and len(err.strip().splitlines()) == 1


def test_path_samples_end_exactly_at_the_arrival():
    path = bspline_path(SC)
    x = np.r_[np.linspace(0, 1, 7)[1:-1], np.linspace(0, 1, 7)[1:-1], 4.567]
    rows = np.array(path_samples(path, x))
    assert rows[-1, 0] == 4.567 and rows.shape == (458, 3)


def _door_scenario():
    """A wall across the diagonal in two halves that slide apart: closed until t ~ 2.9 s."""
    from ellipse_planner.scenario import Obstacle, Scenario, Sinusoid

    r2 = np.sqrt(2.0)
    halves = []
    for sign, name in ((1.0, "W+"), (-1.0, "W-")):
        # half-centre at (0.5, 0.5) +- s(t) (1, -1) / sqrt 2, s(t) = 0.5 - 0.15 cos(t / 2)
        x = Sinusoid(0.5 + sign * 0.5 / r2, ((sign * 0.15 / r2, 0.5, -np.pi / 2),))
        y = Sinusoid(0.5 - sign * 0.5 / r2, ((-sign * 0.15 / r2, 0.5, -np.pi / 2),))
        halves.append(Obstacle(name, 0.45, 0.02, x, y, Sinusoid(-np.pi / 4), h=0.01, k=0.01,
                               theta_bound=np.deg2rad(2.0)))
    return Scenario(obstacles=tuple(halves))


def test_a_route_that_must_wait_for_a_gap_plans_through_the_seed_stage():
    sc = _door_scenario()
    path = bspline_path(sc)
    # The door is shut at first: the straight line at full speed is not certified.
    straight = np.r_[np.linspace(0, 1, 7)[1:-1], np.linspace(0, 1, 7)[1:-1], 1.0]
    assert not certify(sc, straight, path=path).certified
    res = plan(sc, rng=0, path=path, v_max=1.5)
    assert res.certified and not res.fallback and res.nit == 0
    assert certify(sc, res.x, path=path, v_max=1.5).certified
    # It crosses the wall's line (x + y = 1) only once the gap has opened: the halves' boxes
    # (half-length 0.45 + h) overlap while s(t) < 0.46, that is until t = 2.6 s.
    t = np.linspace(0.0, res.t_goal, 20001)
    p = path.positions(res.x[None], t)[0]
    t_cross = t[np.argmax(p.sum(axis=1) >= 1.0)]
    assert t_cross > 2.6
    assert res.path_length < 1.5


def test_lattice_memory_is_bounded_on_any_domain():
    import dataclasses

    from ellipse_planner.refine import LATTICE_MAX_BYTES, lattice_spacing

    for domain in [(0.0, 1.0, 0.0, 1.0), (0.0, 100.0, 0.0, 100.0), (-1e4, 1e4, -1e4, 1e4)]:
        sc = dataclasses.replace(SC, domain=domain)
        h, dt, nbytes = lattice_spacing(sc, 1.35)
        assert nbytes <= LATTICE_MAX_BYTES < 2**30
        assert dt == pytest.approx(3 * h / 1.35)
    # The paper's unit square keeps the spacing it was tuned with.
    assert lattice_spacing(SC, 1.35)[0] == pytest.approx(0.025)
    # An explicit spacing too fine for the domain is refused before anything is allocated.
    big = dataclasses.replace(SC, domain=(0.0, 100.0, 0.0, 100.0))
    obj = Objective(big, bspline_path(big), margin=0.003)
    with pytest.raises(MemoryError, match="MiB"):
        space_time_seed(obj, v_max=1.5, h=0.025, dt=0.05)
    rows = space_time_seed(obj, v_max=1.5)  # the default spacing scales with the problem
    assert rows is not None and np.array_equal(rows[-1, 1:], big.goal)
    # The direct route checks its tables too: a horizon of 10^6 s (the largest a scenario
    # may have, MAX_MAGNITUDE) at steps of 0.008 s.
    from ellipse_planner.refine import line_seed

    long = dataclasses.replace(SC, horizon=1e6)
    with pytest.raises(MemoryError, match="direct route.*MiB"):
        line_seed(Objective(long, bspline_path(long), dt=10.0, margin=0.003), v_max=1.35)


def _metric_crowd(sx=15.0, sy=13.0, tau=15.0):
    """The gallery's crowd of 50 in metres: a 15 m x 13 m floor, times stretched 15x."""
    import dataclasses

    from ellipse_planner.gallery import gallery_scenario
    from ellipse_planner.scenario import Sinusoid

    def stretch(s, f):
        return Sinusoid(s.c0 * f, tuple((amp * f, w / tau, p) for amp, w, p in s.terms))

    sc = gallery_scenario("crowd", n_obstacles=50)
    obs = tuple(dataclasses.replace(o, a=o.a * sy, b=o.b * sy, x=stretch(o.x, sx),
                                    y=stretch(o.y, sy), theta=stretch(o.theta, 1.0),
                                    h=o.h * sy, k=o.k * sy) for o in sc.obstacles)
    return dataclasses.replace(sc, obstacles=obs, domain=(0.0, sx, 0.0, sy), goal=(sx, sy),
                               horizon=sc.horizon * tau)


def test_a_crowd_in_metres_plans_through_the_seed_stage():
    from ellipse_planner.refine import lattice_spacing

    sc = _metric_crowd()
    h, dt, nbytes = lattice_spacing(sc, 1.2)
    assert h == pytest.approx(0.025 * np.hypot(15, 13) / np.sqrt(2))  # scales with the floor
    assert nbytes < 2**28
    res = plan(sc, rng=2, path=bspline_path(sc), v_max=1.2)
    assert res.certified and not res.fallback
    assert res.speed_bound <= 1.2
    assert np.hypot(15, 13) <= res.path_length < 1.02 * np.hypot(15, 13)


def test_a_short_hop_in_a_wide_domain_keeps_the_lattice_coarse_enough():
    # A receding-horizon step to a sub-goal 0.32 m away in a 4.3 m window: the spacing from
    # the distance alone (5.7 mm) gave 750 x 735 nodes a layer and a 26 s step; the domain's
    # longer side caps the lattice at LATTICE_MAX_SIDE spacings, and a hop as long as the
    # domain keeps its distance-scaled spacing.
    import dataclasses

    from ellipse_planner.refine import LATTICE_H, LATTICE_MAX_SIDE, lattice_spacing

    hop = dataclasses.replace(SC, domain=(-2.0, 2.3, -2.0, 2.2), start=(0.0, 0.0),
                              goal=(0.32, 0.0))
    h, dt, _ = lattice_spacing(hop, 1.2)
    assert h == pytest.approx(4.3 / LATTICE_MAX_SIDE) and 4.3 / h <= LATTICE_MAX_SIDE + 1e-9
    assert h > LATTICE_H * 0.32 / np.sqrt(2)
    obj = Objective(hop, bspline_path(hop), margin=0.003)
    rows = space_time_seed(obj, v_max=1.2)
    assert rows is not None and np.allclose(rows[-1, 1:], hop.goal)
    assert lattice_spacing(SC, 1.35)[0] == pytest.approx(LATTICE_H)  # the paper's unchanged


def test_lattice_with_more_moves_than_an_int8_holds():
    # r = floor(1.5 * 0.1 / 0.02) = 7: 177 moves, more than int8 back-pointers hold (this
    # raised OverflowError); the route still keeps to the speed limit and off the sets.
    path = bspline_path(SC, order=4, control_points=7)
    obj = Objective(SC, path, margin=0.003)
    rows = space_time_seed(obj, v_max=1.5, h=0.02, dt=0.1)
    assert rows is not None
    t, xy = rows[:, 0], rows[:, 1:]
    assert np.allclose(xy[0], SC.start) and np.allclose(xy[-1], SC.goal)
    step = np.hypot(*np.diff(xy, axis=0).T)
    assert step.max() <= 1.5 * 0.1 + 0.02  # a move spans at most v dt (the ends snap by < h)
    assert step.max() > 6 * 0.02  # and long moves are really used
    grown = Objective(SC, path, margin=0.003)
    o, ti = np.arange(len(SC.obstacles))[:, None], np.rint(t / grown.dt).astype(int)[None]
    gu, gv = grown.grid.body(xy[None, :, 0], xy[None, :, 1], o, ti)
    assert not np.any(grown.grid.values(gu, gv, o, ti) > 0)  # every vertex outside the sets


def test_refinement_broad_phase_cache_changes_no_bit(monkeypatch):
    # The cached candidates (refine._NearPairs) hold every pair the filters keep: refining
    # with them gives the bits of rebuilding the candidates at every evaluation (pad 0).
    import ellipse_planner.refine as refine_module
    from ellipse_planner.gallery import gallery_scenario

    sc = gallery_scenario("crowd", n_obstacles=50)
    path = bspline_path(sc, order=4, control_points=7)
    obj = Objective(sc, path, margin=0.003)
    x0 = fit_to_samples(path, space_time_seed(obj, v_max=1.5), sc.domain)
    cached = refine(obj, x0, v_max=1.5, max_iter=60)
    monkeypatch.setattr(refine_module, "NEAR_PAD", 0.0)
    assert refine(obj, x0, v_max=1.5, max_iter=60).tobytes() == cached.tobytes()
    # and the candidates really contain the pairs near a moved path
    rng = np.random.default_rng(0)
    grid = obj.grid
    reach = np.hypot(grid.half_u + 2e-4, grid.half_v + 2e-4)
    monkeypatch.setattr(refine_module, "NEAR_PAD", 0.5)
    near = refine_module._NearPairs(path, grid, reach, obj.t)
    pts0 = path.control_polygon(cached)[0]
    near(pts0, cached[-1], int(np.searchsorted(obj.t, cached[-1])))
    ref = near.ref
    for _ in range(50):
        x = cached + rng.normal(scale=near.pad / 20, size=cached.size)
        x[-1] = cached[-1] * (1 + rng.normal(scale=1e-3))
        pts, T = path.control_polygon(x)[0], x[-1]
        n_move = int(np.searchsorted(obj.t, T))
        ci, cj = near(pts, T, n_move)
        pos = path.positions(x[None], obj.t[:n_move])[0]
        exact = np.nonzero((np.abs(pos[None, :, 0] - grid.xc[:, :n_move]) < reach[:, :n_move])
                           & (np.abs(pos[None, :, 1] - grid.yc[:, :n_move])
                              < reach[:, :n_move]))
        got = set(zip(ci.tolist(), cj.tolist(), strict=True))
        assert set(zip(*(e.tolist() for e in exact), strict=True)) <= got
    assert near.ref is ref  # these moves stayed within the pad: the candidates were reused


def test_direct_route_is_the_timed_segment_and_plans_the_crossing_straight():
    from ellipse_planner.gallery import gallery_scenario
    from ellipse_planner.refine import line_seed

    sc = gallery_scenario("crossing")
    path = bspline_path(sc, order=4, control_points=7)
    obj = Objective(sc, path, margin=0.003)
    rows = line_seed(obj, v_max=1.35)
    t, xy = rows[:, 0], rows[:, 1:]
    assert np.allclose(xy[0], sc.start) and np.allclose(xy[-1], sc.goal)
    d = np.subtract(sc.goal, sc.start)
    cross = (xy[:, 0] - sc.start[0]) * d[1] - (xy[:, 1] - sc.start[1]) * d[0]
    assert np.max(np.abs(cross)) < 1e-12  # on the segment
    assert np.max(np.hypot(*np.diff(xy, axis=0).T) / np.diff(t)) <= 1.35 + 1e-9
    grown = Objective(sc, path, margin=0.003)
    o, ti = np.arange(len(sc.obstacles))[:, None], np.rint(t / grown.dt).astype(int)[None]
    gu, gv = grown.grid.body(xy[None, :, 0], xy[None, :, 1], o, ti)
    assert not np.any(grown.grid.values(gu, gv, o, ti) > 0)
    # the straight line crosses the paper's E1 and E3 at every timing: no direct route there
    assert line_seed(Objective(SC, path, margin=0.003), v_max=1.35) is None
    res = plan(sc, rng=0, path=path, v_max=1.5)
    assert res.certified and not res.fallback
    assert res.seed_routes[0]["route"] == "direct" and res.seed_routes[0]["certified"]
    assert np.hypot(*d) - 1e-9 <= res.path_length < np.hypot(*d) + 1e-4  # OMPL: 1.4142


@pytest.mark.parametrize("kind", ["plain", "fixed", "start velocity", "free terminal"])
def test_one_paths_polygon_and_local_basis_are_the_stacked_forms_bit_for_bit(kind):
    # The refinement's per-call shortcuts (control_polygon_one, local_basis with
    # local_positions, dense_basis) give exactly what the general forms give.
    from ellipse_planner.fixed_order import matmul

    path = bspline_path(SC, order=4, control_points=7, free_arrival=kind != "fixed")
    if kind == "start velocity":
        path = path.starting(0.0, SC.start, (0.3, -0.2))
    elif kind == "free terminal":
        path = path.starting(0.0, SC.start, None, terminal="free", t_goal=path.t_goal)
    rng = np.random.default_rng(7)
    lo, hi = np.asarray(path.bounds(SC.domain), dtype=float).T
    for x in rng.uniform(lo, hi, size=(20, lo.size)):
        pts = path.control_polygon(x[None])[0]
        assert np.array_equal(path.control_polygon_one(x), pts)
        s = np.r_[0.0, rng.uniform(0, 1, 300), 1.0]
        first, vals = path.local_basis(s)
        dense = path.basis_at(s)
        assert np.array_equal(path.dense_basis(first, vals), dense)
        assert np.array_equal(path.local_positions(first, vals, pts), matmul(dense, pts))


def test_detour_is_the_shortest_timed_bend_around_a_post_on_the_line():
    # A standing post on the start-goal segment blocks the direct route at every timing; a
    # bend at the midpoint passes it.  The detour is a valid timed polyline (ends, forward
    # time, speed, clear of the grown sets at its times), at most 1.6 % longer than the
    # segment, the same rows twice, memory-checked; the planner takes it, and certifies it.
    import dataclasses

    from ellipse_planner import Obstacle, Sinusoid
    from ellipse_planner.refine import detour_seed, line_seed

    post = Obstacle("post", 0.03, 0.02, Sinusoid(0.5), Sinusoid(0.5), Sinusoid(0.7),
                    0.005, 0.005, 0.1)
    sc = dataclasses.replace(SC, obstacles=(post,))
    path = bspline_path(sc, order=4, control_points=7)
    obj = Objective(sc, path, margin=0.003)
    assert line_seed(obj, v_max=1.35) is None
    rows = detour_seed(obj, v_max=0.9)
    assert np.array_equal(rows, detour_seed(obj, v_max=0.9))
    t, xy = rows[:, 0], rows[:, 1:]
    assert np.array_equal(xy[0], sc.start) and np.array_equal(xy[-1], sc.goal)
    assert np.all(np.diff(t) > 0)
    assert np.max(np.hypot(*np.diff(xy, axis=0).T) / np.diff(t)) <= 0.9 + 1e-9
    dist = float(np.hypot(*np.subtract(sc.goal, sc.start)))
    polyline = float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
    assert dist < polyline <= 1.017 * dist
    # the shortest bend that passes wins: the smaller ones do not pass, and the rows bend by
    # the first that does (3 % of the distance, at the midpoint)
    assert detour_seed(obj, v_max=0.9, offsets=(0.005, 0.01, 0.02)) is None
    assert detour_seed(obj, v_max=0.9, offsets=(0.03,)) is not None
    d = np.subtract(sc.goal, sc.start) / dist
    lateral = np.abs((xy[:, 0] - sc.start[0]) * d[1] - (xy[:, 1] - sc.start[1]) * d[0])
    assert lateral.max() == pytest.approx(0.03 * dist, abs=0.005)  # the corner between points
    grid = obj.safe_set.grid(sc.obstacles, t, obj.margin)
    idx = np.arange(t.size)
    u, v = grid.body(xy[:, 0], xy[:, 1], 0, idx)
    assert not np.any(grid.values(u, v, 0, idx) > 0)
    with pytest.raises(MemoryError, match="near-direct routes"):
        detour_seed(obj, v_max=0.9, max_bytes=1000)
    for bad, match in (({"places": (1.0,)}, "inside \\(0, 1\\)"), ({"places": ()}, "places"),
                       ({"offsets": (0.02, -0.01)}, "positive"), ({"offsets": ()}, "offsets"),
                       ({"offsets": (np.nan,)}, "finite")):
        with pytest.raises(ValueError, match=match):
            detour_seed(obj, v_max=0.9, **bad)
    assert detour_seed(Objective(dataclasses.replace(sc, obstacles=()), path), v_max=0.9) is None
    res = plan(sc, rng=0, path=path, v_max=1.5)
    chosen = [e["route"] for e in res.seed_routes if e.get("chosen")]
    assert res.certified and not res.fallback and chosen == ["detour"]
    assert dist < res.path_length < 1.018 * dist
    assert "near-direct detour" in res.message


def _without_seed_routes(monkeypatch):
    """The planner module with no seed route to try: every plan goes to the GA fallback."""
    from ellipse_planner import planner

    monkeypatch.setattr(planner, "SEED_ROUTES", ())
    monkeypatch.setattr(planner, "DIRECT_ROUTE", None)
    monkeypatch.setattr(planner, "DETOUR_ROUTE", None)
    return planner


def test_a_time_budget_holds_the_fallback_and_says_so(monkeypatch):
    # Every seed route fails (none is tried): the GA fallback runs.  With no time left it
    # stops after its first generation, refines its best member only, and says so; with
    # time it refines its three best members.
    planner = _without_seed_routes(monkeypatch)
    fam = bspline_path(SC)
    refined = []
    real = planner.refine
    monkeypatch.setattr(planner, "refine", lambda *a, **k: refined.append(1) or real(*a, **k))
    said = []
    res = plan(SC, rng=0, path=fam, v_max=1.5, time_budget=0.0, progress=said.append,
               max_attempts=1)
    assert res.fallback and res.fallback_runs == 1 and res.nit <= 1
    assert len(refined) == 1
    assert any("running the ga fallback" in m for m in said)
    assert any("budget spent, 1 of 3 best members refined" in m for m in said)
    refined.clear()
    res = plan(SC, rng=0, path=fam, v_max=1.5, time_budget=600.0, max_attempts=1,
               max_generations=3)
    assert res.fallback and len(refined) == 3


def test_strategy_lattice_is_the_seed_stage_without_a_fallback():
    # Where a seed route certifies, "lattice" returns what "lattice+refine" returns, bit for
    # bit; where none can (a goal inside a standing obstacle for the whole horizon), it
    # reports the failure without running the GA (no generation, no fallback).
    import dataclasses

    from ellipse_planner import Obstacle, Sinusoid

    fam = bspline_path(SC)
    a = plan(SC, rng=1, path=fam, v_max=1.5, strategy="lattice")
    b = plan(SC, rng=1, path=fam, v_max=1.5)
    assert a.certified and a.strategy == "lattice"
    assert np.array_equal(a.x, b.x)
    wall = Obstacle("post", 0.1, 0.1, Sinusoid(1.0), Sinusoid(1.0), Sinusoid(0.0), 0.0, 0.0, 0.0)
    blocked = dataclasses.replace(SC, obstacles=SC.obstacles + (wall,))
    res = plan(blocked, rng=1, path=bspline_path(blocked), v_max=1.5, strategy="lattice")
    assert not res.certified and not res.fallback
    assert res.nit == 0 and res.fallback_runs == 0
    assert res.x.shape == a.x.shape and "no certified" in res.message
    # The shortest route's lattice held no route, so the slower and the wider-berth lattices
    # (subgraphs of it) were skipped, and the finer one was still tried.
    how = {e["route"]: e for e in res.seed_routes}
    assert how["shortest"]["found"] is False and "skipped" not in how["shortest"]
    for label in ("brisk", "wide berth"):
        assert how[label]["skipped"] == "no route on a less constrained lattice"
    assert how["fine"]["found"] is False and "skipped" not in how["fine"]
    # and they really hold none: the skip changes no outcome
    from ellipse_planner.planner import SEED_ROUTES
    from ellipse_planner.refine import lattice_spacing

    obj = Objective(blocked, bspline_path(blocked), margin=0.003, cost="length", v_max=1.5)
    h, dt, _ = lattice_spacing(blocked, 1.5)
    for label, time_cost, extra, _, scale, speed in SEED_ROUTES:
        if label in ("brisk", "wide berth"):
            assert space_time_seed(obj, v_max=speed * 1.5, h=h * scale, dt=dt * scale,
                                   clearance=0.003 + extra * h * scale,
                                   time_cost=time_cost) is None


def test_refine_iterations_cap_the_seed_stage_and_are_checked(monkeypatch):
    # The caps reach every refinement of the seed stage; bad ones say what is wrong.
    import ellipse_planner.planner as P

    seen = []
    real = P.refine

    def spy(obj, x0, **kw):
        seen.append((kw["max_iter"], kw["warm_max_iter"]))
        return real(obj, x0, **kw)

    monkeypatch.setattr(P, "refine", spy)
    res = plan(SC, rng=1, path=bspline_path(SC), v_max=1.5, refine_iterations=(7, 3))
    assert seen and set(seen) == {(7, 3)} and res.strategy == "lattice+refine"
    for bad, message in (((0, 5), "at least 1|>= 1"), ((5,), "two iteration counts"),
                         ((5, 10**6), "at most 100000")):
        with pytest.raises((ValueError, TypeError), match=message):
            plan(SC, rng=1, path=bspline_path(SC), v_max=1.5, refine_iterations=bad)


def test_seed_routes_choose_the_routes_tried_and_are_checked():
    # Only the routes named are tried (a receding horizon leaves out the costly "fine"
    # lattice); the warm start is not a route one can leave out; bad names say what is wrong.
    fam = bspline_path(SC)
    res = plan(SC, rng=1, path=fam, v_max=1.5, strategy="lattice",
               seed_routes=("shortest", "brisk"))
    tried = [e["route"] for e in res.seed_routes]
    assert tried and set(tried) <= {"shortest", "brisk"} and res.certified
    every = plan(SC, rng=1, path=fam, v_max=1.5, strategy="lattice")
    assert "direct" in [e["route"] for e in every.seed_routes]
    with pytest.raises(ValueError, match="unknown route 'finest'.*direct, detour, shortest"):
        plan(SC, rng=1, path=fam, v_max=1.5, seed_routes=("shortest", "finest"))
    with pytest.raises(TypeError, match="sequence of route labels"):
        plan(SC, rng=1, path=fam, v_max=1.5, seed_routes="shortest")


def test_lattice_free_cache_gives_the_same_routes_and_keeps_to_the_memory_bound():
    # The routes on one lattice (speed, time cost, an avoided route) share its free nodes
    # through free_cache: each comes out as without the cache, and the cache holds only
    # what fits in max_bytes with the rest of the lattice.
    from ellipse_planner.gallery import gallery_scenario
    from ellipse_planner.refine import _lattice_bytes, lattice_spacing

    sc = gallery_scenario("crowd", n_obstacles=50)
    obj = Objective(sc, bspline_path(sc), margin=0.003, cost="length", v_max=1.5)
    h, dt, _ = lattice_spacing(sc, 1.5)
    cache = {}
    first = space_time_seed(obj, v_max=1.5, h=h, dt=dt, free_cache=cache)
    stored = [k for k in cache if k != "objective"]
    assert len(stored) == 1 and cache[stored[0]]  # the blocks were kept
    runs = [dict(v_max=1.5), dict(v_max=1.35, time_cost=1e-2),
            dict(v_max=1.35, time_cost=1e-2, avoid=first)]
    for kw in runs:
        plain = space_time_seed(obj, h=h, dt=dt, **kw)
        again = space_time_seed(obj, h=h, dt=dt, free_cache=cache, **kw)
        assert plain is not None and np.array_equal(plain, again)
    assert not np.array_equal(space_time_seed(obj, h=h, dt=dt, **runs[2]), first)
    # another objective empties the cache; no room: nothing is kept, the same route comes out
    other = Objective(sc, bspline_path(sc), margin=0.003, cost="length", v_max=1.5)
    tight = _lattice_bytes(sc, h, dt, 1.5)
    small = {}
    assert np.array_equal(space_time_seed(other, v_max=1.5, h=h, dt=dt, free_cache=small,
                                          max_bytes=tight), first)
    assert all(not blocks for k, blocks in small.items() if k != "objective")
    space_time_seed(other, v_max=1.5, h=h, dt=dt, free_cache=cache)
    assert cache["objective"] is other


def test_refine_asks_keep_going_early_and_stops_there():
    # keep_going is asked after EARLY_CHECK steps of the first weight (done False) and at its
    # end (done True); a False stops the refinement where it was asked.
    from ellipse_planner.refine import EARLY_CHECK

    path = bspline_path(SC, order=4, control_points=7)
    obj = Objective(SC, path, margin=0.003)
    x0 = fit_to_samples(path, space_time_seed(obj, v_max=1.5), SC.domain)
    asked = []
    full = refine(obj, x0, v_max=1.5, keep_going=lambda z, last, done: asked.append(done) or True)
    assert asked[-1] is True and set(asked) <= {False, True}
    assert np.array_equal(full, refine(obj, x0, v_max=1.5))  # asking changes nothing
    stop_at = []
    early = refine(obj, x0, v_max=1.5, warm_max_iter=EARLY_CHECK + 50,
                   keep_going=lambda z, last, done: stop_at.append(z.copy()) or done or last)
    assert asked[0] is False  # the paper's lattice route takes more steps than that
    assert len(stop_at) == 1 and np.array_equal(early, stop_at[0])  # stopped where asked
    assert not np.array_equal(early, full)


def test_the_seed_stage_gives_up_a_route_deep_inside_early(monkeypatch):
    # A route whose first weight still holds samples deep inside the sets EARLY_CHECK steps
    # in is given up there, and says so; the next route is tried.
    import ellipse_planner.planner as P

    monkeypatch.setattr(P, "ABANDON_EARLY", -1.0)  # every route is "deep" early on
    res = plan(SC, rng=1, path=bspline_path(SC), v_max=1.5, strategy="lattice")
    how = {e["route"]: e for e in res.seed_routes}
    assert how["shortest"]["certified"] is False
    assert how["shortest"]["message"] == ("given up: inside the sets for 0 s of samples "
                                          f"{P.EARLY_CHECK} steps into the first weight")
    # the next route was tried (its first weight, shorter than EARLY_CHECK steps, was not
    # asked early) and is the answer
    assert how["brisk"]["certified"] is True and how["brisk"].get("chosen")
    assert res.certified


def test_the_seed_stage_gives_up_a_route_still_inside_in_its_last_weight(monkeypatch):
    # LAST_CHECK steps into the last weight's run, a route with samples inside the sets is
    # given up (ABANDON_LAST); the message says where.  Forced here for every route whose
    # last weight runs that long (the crowd of 50's detour runs 200 steps).
    import ellipse_planner.planner as P
    from ellipse_planner.gallery import gallery_scenario

    sc = gallery_scenario("crowd", n_obstacles=50)
    fam = bspline_path(sc, order=4, control_points=7, free_arrival=True)
    real = plan(sc, rng=1, path=fam, v_max=1.5, strategy="lattice")
    assert real.certified
    monkeypatch.setattr(P, "ABANDON_LAST", -1.0)
    res = plan(sc, rng=1, path=fam, v_max=1.5, strategy="lattice")
    given = [e for e in res.seed_routes
             if e.get("message", "").endswith(f"{P.LAST_CHECK} steps in the last weight")]
    assert given and given[0]["route"] == "detour" and not given[0]["certified"]
    assert not np.array_equal(res.x, real.x)


def test_the_fallback_refines_within_the_budget(monkeypatch):
    # The fallback's refinements get a deadline that leaves the certificates' time inside
    # the budget; refine stops at it (a deadline already past: the start, untouched).
    import time

    planner = _without_seed_routes(monkeypatch)
    fam = bspline_path(SC)
    seen = []
    real = planner.refine
    monkeypatch.setattr(planner, "refine",
                        lambda *a, **k: seen.append(k.get("deadline")) or real(*a, **k))
    began = time.perf_counter()
    res = plan(SC, rng=0, path=fam, v_max=1.5, time_budget=2.0, max_attempts=1)
    ended = time.perf_counter()
    assert res.fallback and seen and None not in seen
    # counted from the call, less the time of certifying N_REFINE members (no seed route
    # certified anything here: FALLBACK_CHECK each)
    spare = 2.0 - planner.N_REFINE * planner.FALLBACK_CHECK
    assert all(began + spare <= d <= ended + spare for d in seen)
    obj = Objective(SC, fam, margin=0.003, cost="length", v_max=1.5)
    x0 = fit_to_samples(fam, space_time_seed(obj, v_max=1.5), SC.domain)
    assert np.array_equal(real(obj, x0, v_max=1.5, deadline=0.0), x0)
    assert not np.array_equal(real(obj, x0, v_max=1.5), x0)


def test_broad_phase_blocks_keep_exactly_the_pairs_of_the_full_test():
    # _NearPairs tests only the sample blocks where the path's box meets an obstacle's swept
    # box: the pairs and their order are those of the test on every (obstacle, sample) pair,
    # for any path and any number of samples covered (block edges included).
    import ellipse_planner.refine as refine_module
    from ellipse_planner.gallery import gallery_scenario

    sc = gallery_scenario("crowd", n_obstacles=200)
    path = bspline_path(sc, order=4, control_points=7)
    obj = Objective(sc, path, margin=0.003)
    grid = obj.grid
    reach = np.hypot(grid.half_u + 2e-4, grid.half_v + 2e-4)
    near = refine_module._NearPairs(path, grid, reach, obj.t)
    rng = np.random.default_rng(1)
    total = 0
    for n_cover in (0, 1, 31, 32, 33, 500, obj.t.size):
        for _ in range(5):
            pos = rng.uniform(0, 1, size=(n_cover, 2)).cumsum(axis=0) / max(n_cover, 1)
            grow = reach[:, :n_cover] + near.pad
            full = np.nonzero((np.abs(pos[None, :, 0] - grid.xc[:, :n_cover]) < grow)
                              & (np.abs(pos[None, :, 1] - grid.yc[:, :n_cover]) < grow))
            ci, cj = near._candidates(pos, n_cover)
            assert np.array_equal(ci, full[0]) and np.array_equal(cj, full[1])
            total += ci.size
    assert total > 1000  # the paths do pass near the crowd
