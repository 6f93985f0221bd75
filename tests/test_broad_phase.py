"""The broad phase finds exactly the dense test's pairs; CF and certify do not change with it."""

import numpy as np
import pytest

from ellipse_planner import Objective, certify, paper_scenario
from ellipse_planner.broad_phase import ChunkBroadPhase
from ellipse_planner.gallery import gallery_scenario
from ellipse_planner.paths import SplinePath, bspline_path, paper_path


def _brute_pairs(items, queries):
    (oxmin, oxmax, oymin, oymax), (qxmin, qxmax, qymin, qymax) = items, queries
    near = ((qxmax[:, :, None] >= oxmin.T) & (qxmin[:, :, None] <= oxmax.T)
            & (qymax[:, :, None] >= oymin.T) & (qymin[:, :, None] <= oymax.T))
    return set(zip(*(a.tolist() for a in np.nonzero(near)), strict=True))


def _rects(rng, n, chunks, size, spread=1.0):
    lo = rng.uniform(0, spread, (2, n, chunks))
    # Some rectangles share edges exactly, so that the closed-interval test is exercised.
    lo[:, : n // 4] = np.round(lo[:, : n // 4], 1)
    wide = rng.uniform(0, size, (2, n, chunks))
    wide[:, :2] = 0.0  # degenerate: points and segments
    return lo[0], lo[0] + wide[0], lo[1], lo[1] + wide[1]


@pytest.mark.parametrize("n_items", [1, 5, 21, 60, 300])
@pytest.mark.parametrize("dense_below", [0, 10**6])
def test_pairs_are_exactly_the_overlapping_rectangles(n_items, dense_below):
    rng = np.random.default_rng(n_items)
    for trial in range(4):
        chunks, n_queries = int(rng.integers(1, 30)), int(rng.integers(1, 50))
        items = _rects(rng, n_items, chunks, 0.1 * (trial + 1))
        queries = _rects(rng, n_queries, chunks, 0.3, spread=1.4)  # some outside the items
        broad = ChunkBroadPhase(*items, dense_below=dense_below)
        assert broad.dense == (n_items <= dense_below)
        q, c, o = broad.pairs(*queries)
        got = list(zip(q.tolist(), c.tolist(), o.tolist(), strict=True))
        assert len(got) == len(set(got))
        assert set(got) == _brute_pairs(items, queries)
        # Ordered by query, then chunk (what the per-(query, chunk) reduction needs).
        key = q * chunks + c
        assert np.all(np.diff(key) >= 0)


def test_pairs_when_nothing_is_near():
    rng = np.random.default_rng(0)
    items = _rects(rng, 50, 4, 0.1)
    far = tuple(a + 10.0 for a in _rects(rng, 7, 4, 0.1))
    for dense_below in (0, 10**6):
        q, c, o = ChunkBroadPhase(*items, dense_below=dense_below).pairs(*far)
        assert q.size == c.size == o.size == 0


def _dense_cf(obj, x):
    """CF the slow way: every obstacle's rectangle at every sample (no pruning, no cache),
    then the safe set's own test where the rectangle says inside."""
    g, T = obj.grid, obj.t.size
    pos = obj.positions(x)  # (P, T, 2)
    o, ti = slice(None), slice(0, T)
    u, v = g.body(pos[:, None, :, 0], pos[:, None, :, 1], o, ti)  # (P, O, T)
    inside = (np.abs(u) < g.half_u[:, :T]) & (np.abs(v) < g.half_v[:, :T])
    if obj.safe_set.refines:
        p, k, j = np.nonzero(inside)
        inside[p, k, j] = obj.safe_set.inside(g, u[p, k, j], v[p, k, j], k, j)
    return inside.any(axis=1).sum(axis=1) + obj.wait_collisions


def _population(rng, sc, n=36):
    """Random paths, and paths hugging the straight line (many near-misses)."""
    x = rng.uniform(0.0, 1.0, (n, 6))
    line = np.array([2 / 7, 4 / 7, 6 / 7] * 2)
    x[: n // 3] = np.clip(line + rng.normal(0, 0.05, (n // 3, 6)), 0, 1)
    return x


@pytest.mark.parametrize("n_obstacles", [5, 50, 200])
@pytest.mark.parametrize("safe_set", ["box", "hull", "exact"])
@pytest.mark.parametrize("margin", [0.0, 0.01])
def test_collisions_equal_the_dense_count_on_crowds(n_obstacles, safe_set, margin):
    sc = gallery_scenario("crowd", n_obstacles=n_obstacles, rng=n_obstacles)
    rng = np.random.default_rng(n_obstacles)
    x = _population(rng, sc)
    obj = Objective(sc, margin=margin, safe_set=safe_set)
    assert obj._broad.dense == (n_obstacles <= 20)
    want = _dense_cf(obj, x)
    assert want.sum() > 0  # the test means something
    np.testing.assert_array_equal(obj.collisions(x), want)
    # The cache: equal rows, rows seen before mixed with new ones, a repeat.
    mixed = np.concatenate([x[::3], x[:5], x[5:]])
    np.testing.assert_array_equal(obj.collisions(mixed), _dense_cf(obj, mixed))
    np.testing.assert_array_equal(obj.collisions(x), want)
    fresh = Objective(sc, margin=margin, safe_set=safe_set, cache=False)
    np.testing.assert_array_equal(fresh.collisions(mixed), obj.collisions(mixed))
    np.testing.assert_array_equal(fresh(mixed), obj(mixed))


@pytest.mark.parametrize("family", ["quadratic", "bspline-free"])
def test_collisions_equal_the_dense_count_for_other_families(family):
    sc = gallery_scenario("crowd", n_obstacles=40, rng=3)
    if family == "quadratic":  # a basis, but not straight between knots
        path = SplinePath(np.arange(0, 11, 2.0), order=3, start=sc.start, goal=sc.goal)
    else:  # no linear basis: positions() per path
        path = bspline_path(sc, free_arrival=True)
    obj = Objective(sc, path)
    lo, hi = np.asarray(path.bounds(sc.domain), dtype=float).T
    x = np.random.default_rng(4).uniform(lo, hi, (40, path.n_free))
    want = _dense_cf(obj, x)
    assert want.sum() > 0
    np.testing.assert_array_equal(obj.collisions(x), want)
    np.testing.assert_array_equal(obj.collisions(x[::2]), want[::2])


def test_paper_objective_and_collisions_unchanged():
    """CF on the paper's scenario for many populations, against the dense count."""
    sc = paper_scenario()
    rng = np.random.default_rng(11)
    for margin in (0.0, 0.004):
        obj = Objective(sc, margin=margin)
        for _ in range(5):
            x = _population(rng, sc, 40)
            np.testing.assert_array_equal(obj.collisions(x), _dense_cf(obj, x))


_X = [[0.625095466604667, 0.8972138009695755, 0.7756856902451935, 0.22520718999059186,
       0.30016628491122543, 0.8735534453962619],
      [0.005265304565574724, 0.8212284183827663, 0.7970694287520462, 0.4679349528437208,
       0.3030324268193135, 0.2784256121007733],
      [0.2548695876541246, 0.4450763058826466, 0.5045482589579533, 0.5534973520744925,
       0.9955002834343927, 0.7926619192137531]]
_PLAN_X = [0.2451118085121174, 0.3888199345019695, 0.8839754084787281, 0.04341809267354589,
           0.19250274042192406, 0.5084532623587679]  # plan(paper_scenario(), rng=0).x

# Certificates as certify gave them before the obstacles were grouped by one sort (the
# commit before the broad phase), to the last bit.
_CERTIFICATES = [
    ("paper", 0, "box", {}, (False, 0.9840625653741881, "E2", "collision",
                             -0.06366986496532492, 752)),
    ("paper", 0, "hull", {}, (False, 1.006233653286472, "E2", "collision",
                              -0.06366986496532492, 775)),
    ("paper", 1, "exact", {}, (False, 3.143634147127159, "E1", "collision",
                               -0.059002846803305184, 721)),
    ("paper", 2, "hull", {}, (False, 6.4685316405957565, "E3", "collision",
                              -0.027296383904338598, 936)),
    ("crowd", 0, "box", {}, (False, 1.2404797087656334, "C33", "collision",
                             -0.008001696232886213, 7729)),
    ("crowd", 0, "exact", {}, (False, 1.2506446536281146, "C33", "collision",
                               -0.00800169623288621, 7729)),
    ("crowd", 1, "hull", {}, (False, 0.3608830157900229, "C48", "collision",
                              -0.009427963787713186, 7913)),
    ("crowd", 2, "box", {}, (False, 0.9150663998443633, "C16", "collision",
                             -0.010072611816138652, 7746)),
    ("paper", "plan", "box", {}, (True, None, None, "certified", 6.289156680937269e-05, 912)),
    ("paper", "plan", "hull", {}, (True, None, None, "certified", 0.0001337162685336249, 792)),
    ("paper", "plan", "exact", {}, (True, None, None, "certified", 0.0001337162685336249,
                                    792)),
    ("paper", "plan", "box", {"margin": 0.002}, (False, 1.685925210127607, "E2", "collision",
                                                 -0.0005762050214242736, 1077)),
    ("paper", "plan", "box", {"max_evaluations": 300}, (False, 1.3125, "E2", "work limit",
                                                        0.004409293579529627, 300)),
]


@pytest.mark.parametrize("case", _CERTIFICATES, ids=lambda c: f"{c[0]}-{c[1]}-{c[2]}-{c[3]}")
def test_certify_results_unchanged(case):
    scenario, which, safe_set, options, want = case
    sc = paper_scenario() if scenario == "paper" else gallery_scenario("crowd", n_obstacles=60,
                                                                        rng=1)
    x = _PLAN_X if which == "plan" else _X[which]
    cert = certify(sc, x, safe_set=safe_set, **options)
    # the proof's six fields; the speed bound and limit it also reports are checked below.
    # A proved clearance is the pinned one less the family's position error (issue 21: the
    # proof leaves room for the evaluation's rounding), bit for bit.
    if want[0]:
        tol = paper_path(sc).position_error(np.asarray(x)[None])[0]
        want = want[:4] + (want[4] - tol,) + want[5:]
    assert tuple(cert)[:6] == want
    assert cert.speed_bound == paper_path(sc).speed_bound(np.asarray(x)[None])[0]
    assert cert.v_max == options.get("v_max")
