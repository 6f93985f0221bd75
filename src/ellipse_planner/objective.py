"""The paper's obstacle function, collision function and fitness on a time grid (paper §4).

For a point ``(x, y)`` and an obstacle's box at time ``t`` (centre ``(x_N, y_N)``, rotation
``theta_N``, half-widths ``a_rb``, ``b_rb`` from §3.1), with ``(u, v)`` the point in the box
frame, the obstacle's value is ``min(a_rb - |u|, b_rb - |v|)``: positive inside the box,
negative outside, in length units.  The obstacle function ``f(t)`` is the maximum over the
obstacles; the collision function CF counts the time samples with ``f > 0``; the paper's
fitness is ``PL + CF + ||[X, Y]||`` with PL the path length and the norm over the free
parameters.

The paper does not give its time grid; ours is ``dt = 0.01 s`` on ``[0, t_goal]`` (701
samples for the paper's 7 s, :func:`~ellipse_planner.paths.time_grid`). After ``t_goal`` the
robot waits at the goal until the scenario's horizon; those samples are the same for every
path of a fixed-arrival family, so they are tested once and their count is added to every
path's CF (zero in the paper's scenario, whose goal no box reaches). The boxes do not depend
on the path, so :class:`Objective` computes them once per scenario. Evaluation is vectorized
over a population: the time grid is cut into chunks of 32 samples, a chunk of a path is
tested against an obstacle only where their bounding rectangles overlap (most pairs are far
apart), and only those samples are transformed into the box frame.  The overlapping pairs come
from :class:`~ellipse_planner.broad_phase.ChunkBroadPhase` (the dense test for a few obstacles,
a sort-and-sweep on x per chunk for many), which finds exactly the pairs the dense test
would, so CF does not depend on it.  CF is remembered per path (``cache``): a GA evaluates many
children equal to an earlier individual.

Safe sets (beyond the paper): any registered :class:`~ellipse_planner.safe_sets.SafeSet`
decides what counts as inside.  Each gives a body-frame rectangle that contains it (for
``"hull"`` and ``"exact"`` the paper's box), so the rectangle test runs first exactly as for
``"box"``, and the set's own :meth:`~ellipse_planner.safe_sets.SafeSet.inside` runs only on
the few samples the rectangle says are inside.  ``"box"`` (the default) is the paper's
objective.

Path families (:mod:`ellipse_planner.paths`): a family linear in a fixed time basis (every
spline) is evaluated for a whole population with one matrix product; any other family
through its ``positions``.
"""

from __future__ import annotations

import numpy as np

from .broad_phase import ChunkBroadPhase
from .checks import lookup, nonneg_number, positive, register
from .geometry import body_frame
from .measure import refine_peaks
from .paths import resolve_path, time_grid
from .safe_sets import get_safe_set
from .scenario_model import check_scenario

__all__ = ["COSTS", "SPEED_PENALTY", "ArrivalTimeCost", "Cost", "LengthCost", "Objective",
           "PaperCost", "get_cost", "register_cost"]


class Cost:
    """A registered cost: what the fitness minimises besides CF (and the speed penalty).

    :meth:`value` is the term for a population, used by :class:`Objective`;
    :meth:`local` its value, gradient and Hessian for one path of a smooth family, used by
    the local refinement (:func:`~ellipse_planner.refine.refine`), which refuses a cost that
    has no :meth:`local`.  A new cost is one subclass and one :func:`register_cost`.
    """

    name = None
    summary = ""

    def value(self, objective, x, length):
        """The cost of the population ``x`` ``(P, n_free)``, ``(P,)``; ``length()`` gives the
        paths' lengths (computed only when called)."""
        raise NotImplementedError

    def fitness(self, objective, x, length, cf):
        """The fitness before the speed penalty: :meth:`value` plus the collision count
        ``cf`` ``(P,)`` (a cost whose formula puts CF elsewhere overrides this, so that the
        sum is evaluated in the formula's order, to the last bit)."""
        return self.value(objective, x, length) + cf

    def local(self, path, x, pts, T, grad=None, hess=None, smoothing=0.0):
        """The cost of one path of a refinable family (its parameters ``x``, control
        polygon ``pts`` ``(n, 2)`` and arrival ``T``), adding its gradient over ``x`` into
        ``grad`` ``(n_free,)`` and its Hessian into ``hess`` when they are given; the length
        smoothed where the path stands still by ``smoothing``
        (:meth:`~ellipse_planner.paths.BSplinePath.length_and_gradient`)."""
        raise NotImplementedError(f"cost {self.name!r} has no gradient: the local refinement "
                                  f"cannot minimise it")

    def value_and_grad(self, path, x, *, hessian=False, smoothing=0.0):
        """:meth:`local` for one path ``x``: ``(value, gradient)``, and the Hessian with
        ``hessian``."""
        x = path.check_x(x)[0]
        pts = path.control_polygon(x[None])[0]
        T = float(path.arrival_time(x[None])[0])
        grad = np.zeros(x.size)
        hess = np.zeros((x.size, x.size)) if hessian else None
        value = self.local(path, x, pts, T, grad, hess, smoothing)
        return (value, grad, hess) if hessian else (value, grad)

    def __repr__(self):
        return f"<cost {self.name!r}: {self.summary}>"


def _length_local(path, pts, grad, hess, smoothing):
    """The length of a standard B-spline layout (interior control points, then ``T``) and
    its derivatives over the interior points (``T`` does not change the length)."""
    if grad is None and hess is None:
        return path.length_and_gradient(pts, smoothing=smoothing, gradient=False)
    m = path.n_control - 2
    if hess is None:
        value, g = path.length_and_gradient(pts, smoothing=smoothing)
        grad[:2 * m] += g[1:-1].T.ravel()
        return value
    value, g, h = path.length_and_gradient(pts, hessian=True, smoothing=smoothing)
    grad[:2 * m] += g[1:-1].T.ravel()
    hess[:2 * m, :2 * m] += h[1:-1, :, 1:-1, :].transpose(1, 0, 3, 2).reshape(2 * m, 2 * m)
    return value


class LengthCost(Cost):
    """The path length [length] (the smooth families' default)."""

    name = "length"
    summary = "the path length"

    def value(self, objective, x, length):
        return length()

    def local(self, path, x, pts, T, grad=None, hess=None, smoothing=0.0):
        return _length_local(path, pts, grad, hess, smoothing)


class PaperCost(Cost):
    """The paper's ``PL + ||[X, Y]||`` (§4): the length plus the free parameters' norm."""

    name = "paper"
    summary = "the paper's PL + ||x|| (§4)"

    def value(self, objective, x, length):
        return length() + np.sqrt(np.einsum("pi,pi->p", x, x))

    def fitness(self, objective, x, length, cf):
        # the paper's PL + CF + ||x||, added left to right as the paper writes it
        return length() + cf + np.sqrt(np.einsum("pi,pi->p", x, x))

    def local(self, path, x, pts, T, grad=None, hess=None, smoothing=0.0):
        value = _length_local(path, pts, grad, hess, smoothing)
        norm = float(np.sqrt(np.dot(x, x)))
        if norm > 0 and grad is not None:
            grad += x / norm
        if norm > 0 and hess is not None:
            hess += (np.eye(x.size) - np.outer(x, x) / (norm * norm)) / norm
        return value + norm


class ArrivalTimeCost(Cost):
    """The arrival time [s]."""

    name = "time"
    summary = "the arrival time"

    def value(self, objective, x, length):
        return objective.path.arrival_time(x)

    def local(self, path, x, pts, T, grad=None, hess=None, smoothing=0.0):
        if grad is not None and path.free_arrival:
            grad[-1] += 1.0
        return T


#: The registered costs by name (the CLI's ``--objective`` choices read it): the paper's
#: ``PL + ||[X, Y]||``, the path length alone, or the arrival time.
COSTS = {}


def register_cost(cost):
    """Register a :class:`Cost` (an instance, or a class made with no arguments) under its
    ``name``, which must not be taken; returns it."""
    if isinstance(cost, type):
        cost = cost()
    if not isinstance(cost, Cost):
        raise TypeError(f"cost must be a Cost (got {type(cost).__name__})")
    return register(COSTS, cost.name, cost, "cost")


for _cls in (PaperCost, LengthCost, ArrivalTimeCost):
    register_cost(_cls)


def get_cost(cost):
    """The registered :class:`Cost` for a name (or a Cost, returned as it is)."""
    return lookup(COSTS, cost, Cost, "cost")
#: Fitness added per [length/s] of speed bound above ``v_max`` (plus 1, one sample's CF).
SPEED_PENALTY = 10.0

_CHUNK = 32  # samples per pruning chunk (one uint32 of bits)
_BITS = np.uint32
_CF_CACHE_SIZE = 1 << 16  # paths whose CF is remembered (a GA run evaluates about 10**4)
_NARROW_BATCH = 512  # (path, chunk, obstacle) triples tested at once
_BOUND_PAD = 1e-9  # [length] per unit of coordinate size: pads a linear path's chunk bounds


class Objective:
    """Paper objective for one scenario on a fixed time grid (paper §4).

    Parameters
    ----------
    scenario : Scenario
    path : PathFamily, optional
        Path family (:mod:`ellipse_planner.paths`); default the paper's (order 2, knots
        0..10, goal at 7 s), with the scenario's start and goal.
    dt : float
        Time step [s] of the sample grid on ``[0, t_goal]``, ``> 0``, at most
        :data:`~ellipse_planner.paths.MAX_STEPS` steps.
    margin : float
        Added to every box half-width [length] (0 for the paper's objective; the planner uses
        a small margin so that sampled solutions can be certified in continuous time).
        For the polygon safe sets every half-plane's support grows by ``margin``.
    safe_set : str or SafeSet
        What counts as inside an obstacle (a name in
        :data:`~ellipse_planner.safe_sets.SAFE_SETS` or a :class:`SafeSet`); default the
        paper's box.  The obstacle values keep the convention "positive inside".
    cache : bool
        Remember each path's CF (keyed by ``x`` bit for bit, up to 65536 paths): a GA
        evaluates many children equal to earlier individuals.  False computes every call
        afresh (for timing the computation itself).
    t_end : float, optional
        End of the planning window [s] (default the scenario's horizon); it starts at the
        family's ``t0`` (0 unless the family was started later, :meth:`PathFamily.starting`).

    Attributes
    ----------
    t : ndarray (T,)
        The sample times [s] on ``[t0, t_goal]``: ``t0 + time_grid(t_goal - t0, dt)``.
    t_wait : ndarray
        The samples [s] after ``t_goal`` up to ``t_end``, where the robot waits at the goal.
    cost_to_go : bool
        For a family with a free terminal (``path.terminal == "free"``: the plan ends where
        the window ends, anywhere): the fitness adds the straight-line distance [length]
        from the path's end to the goal (divided by ``v_max`` [s] for the cost ``"time"``),
        a lower bound on what is left to travel.
    wait_collisions : int
        How many of them are inside a safe set (added to every path's CF).

    Notes
    -----
    Call it with a population ``x`` of shape ``(P, n_free)`` to get the fitness ``(P,)``.
    """

    def __init__(self, scenario, path=None, *, dt=0.01, margin=0.0, safe_set="box", cost=None,
                 v_max=None, cache=True, t_end=None):
        scenario = check_scenario(scenario)
        path = resolve_path(scenario, path)
        margin = nonneg_number("margin", margin)
        self.scenario, self.path, self.margin = scenario, path, margin
        self.cost_model = get_cost(path.default_cost if cost is None else cost)
        self.cost = cost = self.cost_model.name
        self.v_max = None if v_max is None else positive("v_max", v_max)
        self.safe_set = get_safe_set(safe_set)
        t0 = float(path.t0)
        t_end = scenario.horizon if t_end is None else positive("t_end", t_end)
        if path.t_goal > t_end * (1 + 1e-12):
            raise ValueError(f"the path family arrives at t_goal = {path.t_goal:g} s, after "
                             f"the window's end t_end = {t_end:g} s")
        self.t_end = float(t_end)
        self.t = t0 + time_grid(path.t_goal - t0, dt)  # [s]
        self.dt = float(dt)
        full = t0 + time_grid(self.t_end - t0, dt)
        self.t_wait = full[full > path.t_goal]
        self.cost_to_go = path.terminal == "free"
        if self.cost_to_go and self.t_wait.size:
            raise ValueError(f"a free terminal ends the plan where the window ends: give the "
                             f"family t_goal = t_end ({self.t_end:g} s; got "
                             f"{path.t_goal:g} s)")
        if self.cost_to_go and cost == "time" and self.v_max is None:
            raise ValueError("a free terminal with cost 'time' needs v_max: the cost-to-go is "
                             "the distance left over v_max")
        T = self.t.size
        self.n_chunks = -(-T // _CHUNK)
        pad = self.n_chunks * _CHUNK - T
        # Padded samples repeat the last one and are masked out of every count.
        t_pad = np.concatenate([self.t, np.full(pad, self.t[-1])])
        self._t_pad = t_pad
        self._valid = np.arange(t_pad.size) < T
        basis = path.linear_basis(t_pad)
        self._basis_t = None if basis is None else np.ascontiguousarray(basis.T)  # (N, Tpad)
        self.grid = self.safe_set.grid(scenario.obstacles, t_pad, margin)
        self._chunk_tables()
        self._cf_cache = {} if cache else None  # x.tobytes() -> CF (_cached_collisions)
        self.wait_collisions, self._wait_max = self._wait()

    # --- precomputation -------------------------------------------------------------------

    def _chunk_tables(self):
        g, n_obs, n_chunks = self.grid, len(self.scenario.obstacles), self.n_chunks
        xc, yc, c, s, ar, br = g.xc, g.yc, g.cos, g.sin, g.half_u, g.half_v
        # World-axis extents of each obstacle's rectangle, then per chunk the one they sweep:
        # the broad phase's items.
        ex = np.abs(c) * ar + np.abs(s) * br
        ey = np.abs(s) * ar + np.abs(c) * br
        resh = lambda v: v.reshape(n_obs, n_chunks, _CHUNK)  # noqa: E731
        self._broad = ChunkBroadPhase(resh(xc - ex).min(axis=2), resh(xc + ex).max(axis=2),
                                      resh(yc - ey).min(axis=2), resh(yc + ey).max(axis=2))
        # Rectangle parameters as one row per (obstacle, chunk), gathered with a single take;
        # padded samples get half-width -inf so that they never count as inside.
        stack = np.stack([xc, yc, c, s, ar, br], axis=1)  # (O, 6, Tpad)
        stack[:, 4:, ~self._valid] = -np.inf
        self._blocks = np.ascontiguousarray(
            stack.reshape(n_obs, 6, n_chunks, _CHUNK).transpose(0, 2, 1, 3)).reshape(-1, 6, _CHUNK)
        # Chunk bounding rectangles of a path: for linear splines the positions at the chunk's
        # ends and at the knots inside it bound every sample (the path is straight between
        # them), up to rounding, which a pad covers; otherwise all of the chunk's samples are
        # used.  Laid out (m, chunks) so that the bound is m - 1 elementwise min/max.
        self._bound_m = None
        path, t_pad = self.path, self._t_pad
        if self._basis_t is not None and getattr(path, "degree", None) == 1:
            first, last = t_pad[::_CHUNK], t_pad[_CHUNK - 1::_CHUNK]
            inner = [path.knots[(path.knots > lo) & (path.knots < hi)]
                     for lo, hi in zip(first, last, strict=True)]
            m = 2 + max(len(v) for v in inner)
            times = np.array([np.concatenate([[lo, hi], v, np.full(m - 2 - len(v), hi)])
                              for lo, hi, v in zip(first, last, inner, strict=True)])
            self._bound_m = m
            self._start_col = np.asarray(path.start, dtype=float).reshape(2, 1)
            self._basis_bound = np.ascontiguousarray(path.linear_basis(times.T.ravel()).T)

    def _wait(self):
        """Samples of the wait at the goal inside a safe set, and the largest value there."""
        obstacles = self.scenario.obstacles
        if self.t_wait.size == 0 or not obstacles:
            return 0, -np.inf
        grid = self.safe_set.grid(obstacles, self.t_wait, self.margin)
        o = np.arange(len(obstacles))[:, None]
        ti = np.arange(self.t_wait.size)[None, :]
        gx, gy = self.path.goal
        u, v = grid.body(gx, gy, o, ti)
        vals = grid.values(u, v, o, ti)  # (O, Tw)
        return int((vals > 0).any(axis=0).sum()), vals.max(axis=0)

    # --- pieces of the objective ----------------------------------------------------------

    def _xy(self, x):
        """Sampled positions on the padded grid, ``(P, Tpad)`` each, and the coefficients
        (``None`` for a family without a linear basis)."""
        if self._basis_t is None:
            pos = self.path.positions(x, self._t_pad)  # (P, Tpad, 2)
            return np.ascontiguousarray(pos[..., 0]), np.ascontiguousarray(pos[..., 1]), None
        coef = self.path.coefficients(x)  # (P, 2, N)
        sx, sy = self.path.start
        px = coef[:, 0] @ self._basis_t
        py = coef[:, 1] @ self._basis_t
        px += sx
        py += sy
        return px, py, coef

    def positions(self, x):
        """Sampled positions ``(P, T, 2)`` [length] on the objective's time grid."""
        px, py, _ = self._xy(self.path.check_x(x))
        T = self.t.size
        return np.stack([px[:, :T], py[:, :T]], axis=-1)

    def path_length(self, x):
        """Path length PL ``(P,)`` [length] over ``[0, t_goal]`` (the family's ``length``)."""
        return self.path.length(x)

    def obstacle_values(self, x):
        """Every obstacle's value (the safe set's margin function, positive inside; for the
        box the paper's ``min(a_rb - |u|, b_rb - |v|)``), shape ``(P, O, T)``."""
        px, py, _ = self._xy(self.path.check_x(x))
        T = self.t.size
        return self.values_at(px[:, :T], py[:, :T])

    def values_at(self, px, py):
        """Every obstacle's value at positions ``(P, T)`` [length] on the time grid ``t``:
        ``(P, O, T)``, positive inside (what :meth:`obstacle_values` gives for a path)."""
        # Slices, not index arrays: every obstacle at every sample, as views (fast).
        o, ti = slice(None), slice(0, self.t.size)
        u, v = self.grid.body(np.asarray(px)[:, None, :], np.asarray(py)[:, None, :], o, ti)
        return self.grid.values(u, v, o, ti)

    def values_and_gradient_at(self, px, py):
        """Like :meth:`values_at` for one path's positions ``(n,)`` at the first ``n`` samples
        of ``t``, with the gradient of each value with respect to the position: ``(O, n)``
        and ``(O, n, 2)`` [1]."""
        o, ti = slice(None), slice(0, np.size(px))
        g = self.grid
        u, v = g.body(np.asarray(px)[None, :], np.asarray(py)[None, :], o, ti)
        val, du, dv = self.safe_set.values_and_gradient(g, u, v, o, ti)
        c, s = g.cos[o, ti], g.sin[o, ti]
        # u = dx c + dy s, v = dy c - dx s
        return val, np.stack([du * c - dv * s, du * s + dv * c], axis=-1)

    def obstacle_function(self, x):
        """The obstacle function ``f(t)`` ``(P, T)``: max over obstacles (``-inf`` if none)."""
        vals = self.obstacle_values(x)
        if vals.shape[1] == 0:
            return np.full((vals.shape[0], self.t.size), -np.inf)
        return vals.max(axis=1)

    def collisions(self, x):
        """Collision function CF ``(P,)``: samples inside any safe set (``f > 0``), the wait
        at the goal included."""
        x = self.path.check_x(x)
        px, py, coef = self._xy(x)
        return self._cached_collisions(x, coef, px, py)

    def _cached_collisions(self, x, coef, px, py):
        """:meth:`_collisions`, remembering CF per path: a GA evaluates many children equal to
        an earlier individual (crossover of equal parents, mutations that found no feasible
        step; about 40 % of the paper's calls), and CF is the expensive part.

        CF is a function of the path's sampled positions only (the broad phase is exact),
        so a remembered count is the count; ``x`` is the key, bit for bit.
        """
        cache = self._cf_cache
        if cache is None:
            return self._collisions(coef, px, py)
        keys = [row.tobytes() for row in x]
        get = cache.get
        cf = np.array([get(k, -1) for k in keys], dtype=np.int64)
        miss = np.flatnonzero(cf < 0)
        if miss.size == len(keys):
            cf = self._collisions(coef, px, py)
        elif miss.size:
            cf[miss] = self._collisions(coef, px, py, miss)
        else:
            return cf
        if len(cache) + miss.size > _CF_CACHE_SIZE:
            cache.clear()
        for i in miss.tolist():
            cache[keys[i]] = int(cf[i])
        return cf

    def _chunk_bounds(self, coef, px, py, which):
        """Bounding rectangle of each chunk of the paths ``which`` (all if None): four arrays
        ``(P, chunks)``."""
        n_chunks = self.n_chunks
        if self._bound_m is not None:
            if which is not None:
                coef = coef[which]
            P, m = coef.shape[0], self._bound_m
            # Both axes in one product: rows (path, axis), then (m, chunks) per row.
            pos = (np.ascontiguousarray(coef).reshape(2 * P, -1) @ self._basis_bound).reshape(
                P, 2, m, n_chunks)
            # The samples are the same sums as these positions, with other weights: each is
            # within a few ulps of the path's exact position.  The pad (far more than
            # rounding, far less than anything geometric) makes the bound hold for them.
            start = self._start_col
            pad = _BOUND_PAD * (1.0 + float(np.abs(coef).max()) * coef.shape[2]
                                + float(np.abs(start).max()))
            lo = pos.min(axis=2)
            lo += start - pad
            hi = pos.max(axis=2)
            hi += start + pad
            return lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]
        if which is not None:
            px, py = px[which], py[which]
        bx, by = px.reshape(-1, n_chunks, _CHUNK), py.reshape(-1, n_chunks, _CHUNK)
        return bx.min(axis=2), bx.max(axis=2), by.min(axis=2), by.max(axis=2)

    def _collisions(self, coef, px, py, which=None):
        """CF of the paths ``which`` (indices into the rows of ``px``; all if None)."""
        n_chunks = self.n_chunks
        P = px.shape[0] if which is None else which.size
        if self.grid.xc.shape[0] == 0:
            return np.full(P, self.wait_collisions, dtype=np.int64)
        # Ordered (path, chunk, obstacle), so that one sample's obstacles are adjacent.
        pi, ci, oi = self._broad.pairs(*self._chunk_bounds(coef, px, py, which))
        if pi.size == 0:
            return np.full(P, self.wait_collisions, dtype=np.int64)
        rows = (pi if which is None else which[pi]) * n_chunks + ci  # rows of px's chunks
        n_rows = px.shape[0] * n_chunks
        px_rows, py_rows = px.reshape(n_rows, _CHUNK), py.reshape(n_rows, _CHUNK)
        block = oi * n_chunks + ci
        inside = np.empty((rows.size, _CHUNK), dtype=bool)
        # In batches of pairs, so that the gathered rectangles stay in cache (many obstacles).
        for lo in range(0, rows.size, _NARROW_BATCH):
            sl = slice(lo, lo + _NARROW_BATCH)
            r = rows[sl]
            bx = px_rows.take(r, axis=0)
            by = py_rows.take(r, axis=0)
            blk = self._blocks.take(block[sl], axis=0)  # (n, 6, CHUNK)
            bx -= blk[:, 0]
            by -= blk[:, 1]
            u = bx * blk[:, 2]
            u += by * blk[:, 3]
            by *= blk[:, 2]
            bx *= blk[:, 3]
            by -= bx  # v
            np.abs(u, out=u)
            np.abs(by, out=by)
            ins = inside[sl]
            np.less(u, blk[:, 4], out=ins)
            ins &= by < blk[:, 5]
            if self.safe_set.refines:
                self._refine(ins, px, py, r, ci[sl], oi[sl], blk, n_rows)
        # One bit per sample; OR over the obstacles of a chunk, then count the bits.
        bits = np.packbits(inside, axis=1, bitorder="little").view(_BITS)[:, 0]
        start = np.flatnonzero(np.concatenate(([True], rows[1:] != rows[:-1])))
        union = np.bitwise_or.reduceat(bits, start)
        counts = np.bincount(pi[start], weights=np.bitwise_count(union), minlength=P)
        return counts.astype(np.int64) + self.wait_collisions

    def _refine(self, inside, px, py, rows, ci, oi, blk, n_rows):
        """Keep as inside only the rectangle-inside samples that are inside the safe set."""
        r, j = np.nonzero(inside)
        if r.size == 0:
            return
        row = rows[r]
        dx = px.reshape(n_rows, _CHUNK)[row, j] - blk[r, 0, j]
        dy = py.reshape(n_rows, _CHUNK)[row, j] - blk[r, 1, j]
        c, s = blk[r, 2, j], blk[r, 3, j]
        inside[r, j] = self.safe_set.inside(self.grid, *body_frame(dx, dy, c, s), oi[r],
                                            ci[r] * _CHUNK + j)

    def __call__(self, x):
        """Fitness for a population ``(P, n_free)``: the paper's ``PL + CF + ||[X, Y]||``,
        or ``length + CF`` / ``arrival time + CF`` (``cost``), plus the speed penalty."""
        x = self.path.check_x(x)
        px, py, coef = self._xy(x)
        cf = self._cached_collisions(x, coef, px, py)
        # A linear family's length from the coefficients already computed, if it can.
        by_coef = getattr(self.path, "length_of_coefficients", None)
        length = (lambda: by_coef(coef)) if by_coef and coef is not None else \
            (lambda: self.path_length(x))
        fit = self.cost_model.fitness(self, x, length, cf)
        if self.cost_to_go:
            fit = fit + self.distance_to_go(x) / (self.v_max if self.cost == "time" else 1.0)
        return fit + self.speed_penalty(x)

    def distance_to_go(self, x):
        """Straight-line distance [length] from each path's end to the goal ``(P,)`` (zero for
        a family that ends at the goal)."""
        end = self.path.end_points(self.path.check_x(x))
        goal = np.asarray(self.scenario.goal, dtype=float)
        return np.hypot(end[:, 0] - goal[0], end[:, 1] - goal[1])

    def speed_penalty(self, x):
        """``0`` within ``v_max``, else ``1 + SPEED_PENALTY * (speed bound - v_max)`` ``(P,)``."""
        if self.v_max is None:
            return 0.0
        excess = self.path.speed_bound(x) - self.v_max
        return np.where(excess > 0, 1.0 + SPEED_PENALTY * excess, 0.0)

    def continuous_maximum(self, x, *, n_peaks=8, xtol=1e-9):
        """The obstacle function's maximum over continuous time on ``[0, t_goal]``.

        The sampled maximum can miss the true one between samples (by the change over half a
        step), which is the point of this workbook; here the ``n_peaks`` largest sampled
        local maxima are refined by a bounded scalar search (Brent's method, to ``xtol``
        [s]) on the interval between their neighbouring samples, and the largest result is
        returned with its time.  Neither is a proof (``certify`` is); it is the number a
        plot or a table should quote.

        Returns
        -------
        (float, float)
            ``f_max`` [length] and ``t_max`` [s].
        """
        x = self.path.check_x(np.asarray(x, dtype=float).reshape(1, -1))
        f = self.obstacle_function(x)[0]
        if not self.scenario.obstacles:
            return -np.inf, 0.0
        obstacles = self.scenario.obstacles

        def value(tk):
            p = self.path.positions(x, [tk])[0, 0]
            grid = self.safe_set.grid(obstacles, [tk], self.margin)
            o, ti = np.arange(len(obstacles)), np.zeros(len(obstacles), dtype=int)
            u, v = grid.body(p[0], p[1], o, ti)
            return float(grid.values(u, v, o, ti).max())

        return refine_peaks(self.t, f, value, n_peaks=n_peaks, xtol=xtol)

    def report(self, x):
        """Everything about one path ``x`` (n_free,): a dict of numbers for humans and JSON.

        ``max_obstacle_function`` and its time cover the wait at the goal too.
        """
        x = self.path.check_x(np.asarray(x, dtype=float).reshape(1, -1))
        f = self.obstacle_function(x)[0]
        i = int(np.argmax(f))
        f_max, t_max = float(f[i]), float(self.t[i])
        if self.t_wait.size and np.max(self._wait_max) > f_max:
            j = int(np.argmax(self._wait_max))
            f_max, t_max = float(self._wait_max[j]), float(self.t_wait[j])
        return {
            "fun": float(self(x)[0]),
            "path_length": float(self.path_length(x)[0]),
            "speed_bound": float(self.path.speed_bound(x)[0]),
            "collisions": int(self.collisions(x)[0]),
            "max_obstacle_function": f_max,
            "t_max_obstacle_function": t_max,
        }
