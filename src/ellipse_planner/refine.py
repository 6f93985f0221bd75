"""Fast planning for the smooth families: a direct or lattice seed, and a local refinement.

Beyond the paper.  A population method alone is slow in the 10-15 dimensions of a clamped
cubic spline with a free arrival time (:class:`~ellipse_planner.paths.BSplinePath`), so
:func:`~ellipse_planner.planner.plan` uses two cheap steps around it for those families:

1. :func:`space_time_seed`: the shortest path on a lattice in ``(x, y, t)`` (spacing ``h``
   [length], time step ``dt`` [s]) whose moves keep the speed at most ``v_max`` and whose
   nodes lie outside every safe set grown by ``margin + h / 2``.  Time only moves forward,
   so the lattice is a layered graph and dynamic programming over the layers finds the
   exact lattice optimum with a few array shifts per layer.  It picks the homotopy class
   and the timing: which side of each obstacle, and when.  Before it, for the length,
   :func:`line_seed` times the straight segment from the start to the goal (no path is
   shorter) on the same principle, in one dimension, and :func:`detour_seed` the shortest
   of a few near-direct bends of it (the path-velocity decomposition: a geometry first,
   then its timing).
2. :func:`fit_to_samples` turns that polyline into the family's parameters (least squares
   on the control points, the lattice path's arrival time), and :func:`refine` shortens it
   locally: a smooth penalty on the sampled safe sets (grown by the objective's margin, plus
   ``delta``) and on the speed bound above ``v_max``, minimised by a damped Newton method
   to a gradient tolerance (or until its steps gain next to nothing).

Neither step proves anything: the planner certifies the result
(:func:`~ellipse_planner.certify.certify`) and checks its speed bound, and falls back on the
minimizer when the seed does not certify.

What is guaranteed across machines: the lattice, the direct route and the detours use
element-wise arithmetic and comparisons only, and the fit and the refinement compute every
product in a fixed order (:mod:`~ellipse_planner.fixed_order`) with no BLAS or LAPACK call,
so the refined parameters are the same **bit for bit** under every OpenBLAS kernel and numpy
SIMD level (``tests/test_blas_kernels.py`` checks Prescott, Sandybridge, Haswell and SkylakeX,
and numpy without its AVX2 and AVX-512 paths).  Where a run stops (a gradient tolerance,
steps that gain less than 1e-10 of the function, or the seed stage's cap on iterations) is
decided by those same bits, so it is the same everywhere too.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from .checks import finite, nonneg, positive
from .fixed_order import cholesky_solve, dot, matmul, matvec
from .geometry import body_frame
from .safe_sets import BoxSet

__all__ = ["detour_seed", "fit_to_samples", "lattice_spacing", "line_seed", "refine",
           "space_time_seed"]

LAM_DOWN = 3.0
#: [accepted steps] :func:`refine` asks its ``keep_going`` after this many steps of a weight's
#: run before the last, and after :data:`LAST_CHECK` steps of the last weight's (the planner
#: gives up a route still inside the sets there)
EARLY_CHECK = 20
LAST_CHECK = 50
# A weight's run also stops after two accepted steps in a row that each lowered the function
# by at most this much (relative): the sampled penalty makes narrow curved valleys where the
# gradient stays at 1e-2..1e-1 while each step gains 1e-10 (steps of 1e-8 against a
# curvature of 1e7), and hundreds of such steps bought less than 1e-6 of length.
FTOL = 1e-10  # the last weight
WARM_FTOL = 1e-7  # the weights before it
NEAR_BLOCK = 32  # [samples] the blocks of _NearPairs' rebuild
NEAR_PAD = 0.5  # the broad phase's candidates reach this share of the largest reach further
WARM_GTOL = 1e-3  # gradient tolerance of the weights before the last
SPEED_MARGIN = 1e-3  # relative: refine aims at v_max (1 - SPEED_MARGIN), so it lands inside
#: [length / unit s]: smooths the speed ``|dp/ds|`` at each node of the length's quadrature
#: (:meth:`~ellipse_planner.paths.BSplinePath.length_and_gradient`), so a path that waits
#: stays smooth.  It lowers the length by less than 2e-4 [length], by that much nearly
#: uniformly where the path moves (which does not move the minimum: the rest varies by about
#: ``eps^2 / 2 |dp/ds|``, 1e-8).  The value is what 1e-7 [length] per segment of the 2049-point
#: polyline that the quadrature replaced amounted to (2048 segments per unit s): 1e-7 per unit
#: s would leave a stand-still's kink nearly sharp, and a collapsed segment of a linear path
#: then holds the refinement (one of notebook 06's plans came out 1.906 instead of 1.452).
LENGTH_SMOOTHING = 2e-4


LATTICE_RADIUS = 3          # stencil radius [nodes]: a move of at most v * dt is 3 spacings
LATTICE_H = 0.025           # [length] spacing per unit of the start-goal distance / sqrt(2)
LATTICE_TIME_COST = 1e-3    # [length/s] cost of time on the lattice: no dawdling among ties
LATTICE_MAX_BYTES = 256 * 2**20  # [bytes] the lattice's peak memory, checked before allocation
#: [nodes] the lattice's longer side has at most this many spacings: a short hop in a wide
#: domain (a receding horizon's step to a near sub-goal, 0.3 m in a 4 m window) would
#: otherwise get a spacing of a few millimetres and half a million nodes a layer
LATTICE_MAX_SIDE = 150
_CHUNK = 1 << 21            # (obstacle, node) pairs evaluated at a time
_BLOCK = 1 << 19            # (layer, node) free flags computed at a time


def lattice_spacing(scenario, v_max, *, h=None, dt=None, max_bytes=LATTICE_MAX_BYTES):
    """The lattice's spacing ``h`` [length] and step ``dt`` [s] for a scenario (the defaults
    of :func:`space_time_seed`) and its peak memory [bytes].

    ``h`` scales with the problem: :data:`LATTICE_H` times the start-goal distance over
    ``sqrt(2)`` (0.025 on the paper's unit square), at least the domain's longer side over
    :data:`LATTICE_MAX_SIDE`, coarsened until the lattice fits in ``max_bytes``;
    ``dt = LATTICE_RADIUS * h / v_max`` (a move spans at most :data:`LATTICE_RADIUS`
    spacings).  Raises ValueError when no spacing fits (a domain
    more than about 10^4 times the start-goal distance).
    """
    sc = scenario
    xmin, xmax, ymin, ymax = sc.domain
    dist = float(np.hypot(*(np.asarray(sc.goal) - sc.start)))
    scale = dist / np.sqrt(2.0) if dist > 0 else max(xmax - xmin, ymax - ymin)
    h = max(LATTICE_H * scale, max(xmax - xmin, ymax - ymin) / LATTICE_MAX_SIDE) if h is None \
        else positive("h", h)
    for _ in range(64):
        step = LATTICE_RADIUS * h / v_max if dt is None else positive("dt", dt)
        nbytes = _lattice_bytes(sc, h, step, v_max)
        if nbytes <= max_bytes:
            return h, step, nbytes
        h *= 1.25
    raise ValueError(f"the space-time lattice needs more than {max_bytes / 2**20:.0f} MiB "
                     f"on domain {sc.domain} at any spacing")


def _lattice_bytes(sc, h, dt, v_max):
    """Peak memory [bytes] of :func:`space_time_seed` at spacing ``h``, step ``dt`` and speed
    ``v_max``."""
    xmin, xmax, ymin, ymax = sc.domain
    nodes = (np.floor((xmax - xmin) / h) + 2) * (np.floor((ymax - ymin) / h) + 2)
    layers = np.floor(sc.horizon / dt) + 2
    r = np.floor(v_max * dt / h + 1e-9)
    n_moves = (2 * r + 1) ** 2  # at most the stencil's moves
    pad = (np.sqrt(nodes) + 2 * r + 2) ** 2
    # the back-pointers (one byte per node and layer, two with more than 127 moves); a few
    # float layers; a block of free flags and the float temporaries of an avoided route; a
    # stencil chunk (the gathered costs and their sums); a chunk of (obstacle, node) values
    # (u, v and the margin function: 3 float arrays)
    return int(layers * nodes * (1 if n_moves <= 127 else 2) + 8 * (pad + 4 * nodes)
               + 25 * min(_BLOCK, layers * nodes)
               + 16 * max(min(_CHUNK, nodes * n_moves), np.sqrt(nodes) * n_moves)
               + 3 * 8 * min(_CHUNK, nodes * max(len(sc.obstacles), 1)))


def _goal_clear_from(objective, ts):
    """``(T,)`` flags: the goal point stays outside every set grown by the objective's margin
    at every time of ``ts`` from this one to the last (an arrival there may wait)."""
    sc = objective.scenario
    o_all, t_all = np.arange(len(sc.obstacles))[:, None], np.arange(ts.size)[None]
    grid = objective.safe_set.grid(sc.obstacles, ts, objective.margin)
    gu, gv = grid.body(sc.goal[0], sc.goal[1], o_all, t_all)
    free = ~np.any(grid.values(gu, gv, o_all, t_all) > 0, axis=0)
    return np.flip(np.logical_and.accumulate(np.flip(free)))


def _axis(lo, hi, anchor, h):
    """Lattice coordinates on [lo, hi] with spacing h through ``anchor`` (the start)."""
    first = anchor - np.floor((anchor - lo) / h + 1e-9) * h
    return first + h * np.arange(int(np.floor((hi - first) / h + 1e-9)) + 1)


def space_time_seed(objective, *, v_max, h=None, dt=None, clearance=None, avoid=None,
                    time_cost=LATTICE_TIME_COST, max_bytes=LATTICE_MAX_BYTES,
                    free_cache=None):
    """Shortest lattice path ``(t, x, y)`` rows from the start to the goal (module docstring).

    Parameters
    ----------
    objective : Objective
        Gives the scenario, the safe set and the margin; the goal may be reached at any
        lattice time up to the family's ``t_goal`` (the robot waits there afterwards, and
        the wait is checked too).
    v_max : float
        Speed limit [length/s]; moves per step are at most ``v_max * dt`` long.
    h, dt : float, optional
        Lattice spacing [length] and time step [s]; default :func:`lattice_spacing`'s
        (scaled with the start-goal distance, memory-bounded).
    clearance : float, optional
        How far [length] nodes keep from the safe sets; default the objective's margin plus
        ``h / 2``.
    avoid : ndarray (K, 3), optional
        ``(t, x, y)`` rows of an earlier route: nodes within ``2 h`` of it at the same time
        are blocked (except near the start and the goal), so the route found differs (another
        side of an obstacle, or another timing).
    time_cost : float
        Cost [length/s] of time: among routes of nearly the same length the earliest wins.
    max_bytes : int
        Peak memory [bytes] allowed; checked before anything is allocated.
    free_cache : dict, optional
        Shared by calls on the same objective (the planner's seed stage): which nodes lie
        outside every grown set is kept there, one bit a node and layer, and reused by a
        call at the same spacing, step and clearance (the routes that differ only in speed,
        time cost or an avoided route); kept only while it fits in ``max_bytes`` with the
        rest of the lattice.  The same route comes out either way.

    Returns
    -------
    ndarray (K, 3) or None
        The path's vertices, one per time step until arrival; None if the lattice has none.

    Raises
    ------
    MemoryError
        When the lattice at ``h`` and ``dt`` would need more than ``max_bytes``.
    """
    v_max = positive("v_max", v_max)
    sc, path = objective.scenario, objective.path
    if h is None or dt is None:
        h, dt, _ = lattice_spacing(sc, v_max, h=h, dt=dt, max_bytes=max_bytes)
    h, dt = positive("h", h), positive("dt", dt)
    need = _lattice_bytes(sc, h, dt, v_max)
    if need > max_bytes:
        raise MemoryError(f"the space-time lattice at h = {h:g}, dt = {dt:g} s needs about "
                          f"{need / 2**20:.0f} MiB (limit {max_bytes / 2**20:.0f} MiB)")
    xmin, xmax, ymin, ymax = sc.domain
    xs, ys = _axis(xmin, xmax, sc.start[0], h), _axis(ymin, ymax, sc.start[1], h)
    ts = dt * np.arange(int(np.floor(sc.horizon / dt + 1e-9)) + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    nx, ny = X.shape
    grow = objective.margin + 0.5 * h if clearance is None else nonneg("clearance", clearance)
    grid = objective.safe_set.grid(sc.obstacles, ts, grow)
    reach = np.hypot(grid.half_u, grid.half_v)  # (O, T) a circle around each grown set
    if avoid is not None:  # the avoided route may pass near the start and the goal
        ends = np.minimum(np.hypot(X - sc.start[0], Y - sc.start[1]),
                          np.hypot(X - sc.goal[0], Y - sc.goal[1])) < 4.0 * h

    # the cache's entry for this lattice (the objective fixes the rest): packed flags per
    # layer block
    key = (float(h), float(dt), float(grow))
    cached = None
    if free_cache is not None:
        if free_cache.get("objective") is not objective:
            free_cache.clear()
            free_cache["objective"] = objective
        cached = free_cache.setdefault(key, {})
        spare = max_bytes - need - sum(len(b) for k, blocks in free_cache.items()
                                       if k != "objective" for b in blocks.values())

    def free_block(l0, l1):
        """:func:`obstacle_free` of the block, from the cache when it is there; then the nodes
        near the avoided route blocked."""
        nonlocal spare
        if cached is not None and (l0, l1) in cached:
            ok = np.unpackbits(cached[(l0, l1)], count=(l1 - l0) * nx * ny).reshape(
                l1 - l0, nx, ny).view(bool)
        else:
            ok = obstacle_free(l0, l1)
            if cached is not None and spare >= ok.size // 8 + 1:
                cached[(l0, l1)] = packed = np.packbits(ok)
                spare -= packed.size
        if avoid is not None:
            lay = np.arange(l0, l1)
            px = np.interp(ts[lay], avoid[:, 0], avoid[:, 1])[:, None, None]
            py = np.interp(ts[lay], avoid[:, 0], avoid[:, 2])[:, None, None]
            ok &= ~((np.hypot(X - px, Y - py) < 2.0 * h) & ~ends)
        return ok

    def obstacle_free(l0, l1):
        """Nodes outside every grown set at ``ts[l0:l1]``, ``(l1 - l0, nx, ny)``: each
        obstacle is tested only on the nodes of the square around its circle (a few hundred,
        not the whole lattice), every (obstacle, layer) pair of the block at once."""
        lay = np.arange(l0, l1)
        ok = np.ones((lay.size, nx, ny), dtype=bool)
        cx, cy, rad = grid.xc[:, lay], grid.yc[:, lay], reach[:, lay]  # (O, B)
        i0 = np.clip(np.ceil((cx - rad - xs[0]) / h), 0, nx).astype(int)
        i1 = np.clip(np.floor((cx + rad - xs[0]) / h), -1, nx - 1).astype(int)
        j0 = np.clip(np.ceil((cy - rad - ys[0]) / h), 0, ny).astype(int)
        j1 = np.clip(np.floor((cy + rad - ys[0]) / h), -1, ny - 1).astype(int)
        wi, wj = np.maximum(i1 - i0 + 1, 0), np.maximum(j1 - j0 + 1, 0)
        po, pb = np.nonzero((wi > 0) & (wj > 0))  # the (obstacle, layer) pairs that touch
        if po.size:
            size = int(wi[po, pb].max()) * int(wj[po, pb].max())
            step = max(1, _CHUNK // size)
            for lo in range(0, po.size, step):
                o, b = po[lo:lo + step], pb[lo:lo + step]
                ii = i0[o, b, None] + np.arange(int(wi[o, b].max()))  # (c, Wi)
                jj = j0[o, b, None] + np.arange(int(wj[o, b].max()))  # (c, Wj)
                valid = ((ii <= i1[o, b, None])[:, :, None]
                         & (jj <= j1[o, b, None])[:, None, :])
                ii = np.minimum(ii, nx - 1)[:, :, None]
                jj = np.minimum(jj, ny - 1)[:, None, :]
                oo, ll = o[:, None, None], lay[b][:, None, None]
                u, v = grid.body(xs[ii], ys[jj], oo, ll)
                inside = valid & (grid.values(u, v, oo, ll) > 0)
                ok[np.broadcast_to(b[:, None, None], inside.shape)[inside],
                   np.broadcast_to(ii, inside.shape)[inside],
                   np.broadcast_to(jj, inside.shape)[inside]] = False
        return ok

    gi, gj = int(np.argmin(np.abs(xs - sc.goal[0]))), int(np.argmin(np.abs(ys - sc.goal[1])))
    si, sj = int(np.argmin(np.abs(xs - sc.start[0]))), int(np.argmin(np.abs(ys - sc.start[1])))
    # The goal itself (not its node) must stay outside the sets grown by the margin from the
    # arrival to the horizon: one point, so every layer is cheap.
    goal_free_after = _goal_clear_from(objective, ts)
    r = int(np.floor(v_max * dt / h + 1e-9))
    moves = [(a, b, float(np.hypot(a, b) * h)) for a in range(-r, r + 1)
             for b in range(-r, r + 1) if np.hypot(a, b) * h <= v_max * dt + 1e-12]
    to_goal = np.hypot(X - sc.goal[0], Y - sc.goal[1])
    cost = np.full((nx + 2 * r, ny + 2 * r), np.inf)  # padded by r on every side
    cost[r + si, r + sj] = 0.0
    back = []  # per layer, the index of the move that reached each node (int8)
    best, best_layer = np.inf, None
    last = min(ts.size - 1, int(np.floor(path.t_goal / dt + 1e-9)))
    wait = time_cost * dt
    # Move m comes from (i + a_m, j + b_m): window (r + a_m, r + b_m) of the padded costs
    # around (i, j).  The first move of least cost wins (argmin), as a loop over the moves in
    # this order with a strict < would pick: ties are broken the same way on every machine.
    wa = np.array([a + r for a, _, _ in moves])
    wb = np.array([b + r for _, b, _ in moves])
    inc = np.array([step + wait for _, _, step in moves])  # [length]
    rows_per = max(1, _CHUNK // max(1, ny * len(moves)))  # lattice rows per stencil chunk
    free, f0 = None, 0
    for layer in range(1, last + 1):
        if free is None or layer - f0 >= free.shape[0]:
            f0 = layer
            free = free_block(f0, min(last + 1, f0 + max(1, _BLOCK // (nx * ny))))
        win = np.lib.stride_tricks.sliding_window_view(cost, (2 * r + 1, 2 * r + 1))
        new = np.empty((nx, ny))
        arg = np.empty((nx, ny), dtype=np.int8 if len(moves) <= 127 else np.int16)
        for i0 in range(0, nx, rows_per):
            cand = win[i0:i0 + rows_per][:, :, wa, wb] + inc  # (rows, ny, moves)
            arg[i0:i0 + rows_per] = np.argmin(cand, axis=-1)
            new[i0:i0 + rows_per] = np.min(cand, axis=-1)
        new[~free[layer - f0]] = np.inf
        cost[r:r + nx, r:r + ny] = new
        back.append(arg)
        # A fixed-arrival family must be at the goal at t_goal (waiting there before is free).
        arrives = getattr(path, "free_arrival", True) or layer == last
        if arrives and goal_free_after[layer] and new[gi, gj] < best - 1e-12:
            best, best_layer = new[gi, gj], layer
        # Costs of later arrivals are at least a node's cost plus its straight line to the
        # goal: once no node can beat the best arrival, later layers cannot either.
        if best_layer is not None and np.min(new + to_goal) >= best - 1e-12:
            break
        if not np.isfinite(new).any():
            break
    if best_layer is None:
        return None
    rows = [(ts[best_layer], xs[gi], ys[gj])]
    i, j, layer = gi, gj, best_layer
    while layer > 0:
        a, b, _ = moves[int(back[layer - 1][i, j])]
        i, j, layer = i + a, j + b, layer - 1
        rows.append((ts[layer], xs[i], ys[j]))
    out = np.array(rows[::-1])
    out[0, 1:] = sc.start
    out[-1, 1:] = sc.goal
    return out


def line_seed(objective, *, v_max, h=None, dt=None, clearance=None,
              max_bytes=LATTICE_MAX_BYTES):
    """The straight segment from the start to the goal, timed: ``(t, x, y)`` rows, or None.

    Beyond the paper.  No path is shorter than the segment, so when some timing of it keeps
    off the safe sets (the robot waits, or slows, for the obstacles to pass), it is the
    length's optimum.  The segment is cut into points ``h`` [length] apart (default half the
    lattice's spacing, :func:`lattice_spacing`), time into steps of ``dt`` [s] (default
    ``LATTICE_RADIUS h / v_max``); a point is free at a step when it lies outside every safe
    set grown by ``clearance`` (default the objective's margin plus ``h / 2``).  Which points
    the robot can be at after each step (moving at most ``v_max dt`` along the segment, either
    way, through free points only) is one dilation per step; the rows reach the goal at the
    earliest step from which the goal stays clear until the horizon (a fixed-arrival family:
    at ``t_goal``), and go back through the steps moving as far as allowed, so the robot waits
    only where it must.  Element-wise arithmetic and comparisons only: the same rows on every
    machine.

    Raises
    ------
    MemoryError
        When the points, the steps and the obstacles' tables there would need more than
        ``max_bytes`` (a horizon very long for the speed limit and the distance).
    """
    v_max = positive("v_max", v_max)
    sc, path = objective.scenario, objective.path
    start, goal = np.asarray(sc.start, dtype=float), np.asarray(sc.goal, dtype=float)
    length = float(np.hypot(*(goal - start)))
    if h is None:
        h = 0.5 * lattice_spacing(sc, v_max)[0]
    h = positive("h", h)
    dt = LATTICE_RADIUS * h / v_max if dt is None else positive("dt", dt)
    n = max(2, int(np.ceil(length / h)) + 1)
    frac = np.linspace(0.0, 1.0, n)
    pts = start + frac[:, None] * (goal - start)  # (n, 2)
    steps = int(np.floor(sc.horizon / dt + 1e-9)) + 1
    # two flags per point and step; per obstacle and step, the two grids' frames (7 floats
    # each) and the gaps to the segment (4 floats)
    need = steps * (2 * n + 8 * 18 * len(sc.obstacles))
    if need > max_bytes:
        raise MemoryError(f"the direct route at h = {h:g}, dt = {dt:g} s needs about "
                          f"{need / 2**20:.0f} MiB (limit {max_bytes / 2**20:.0f} MiB)")
    ts = dt * np.arange(steps)
    last = min(ts.size - 1, int(np.floor(path.t_goal / dt + 1e-9)))
    grow = objective.margin + 0.5 * h if clearance is None else nonneg("clearance", clearance)
    lay = np.arange(last + 1)
    free = np.ones((lay.size, n), dtype=bool)
    if sc.obstacles:
        grid = objective.safe_set.grid(sc.obstacles, ts[:last + 1], grow)
        reach = np.hypot(grid.half_u, grid.half_v)  # (O, T) a circle around each grown set
        # distance from each centre to the segment, per step: only those within reach test
        d = goal - start
        rel_x, rel_y = grid.xc - start[0], grid.yc - start[1]
        along = np.clip((rel_x * d[0] + rel_y * d[1]) / max(length * length, 1e-300), 0, 1)
        gap = np.hypot(rel_x - along * d[0], rel_y - along * d[1])
        for o in np.flatnonzero(np.any(gap < reach, axis=1)):
            near = np.flatnonzero(gap[o] < reach[o])
            u, v = grid.body(pts[None, :, 0], pts[None, :, 1], o, near[:, None])
            free[near] &= ~(grid.values(u, v, o, near[:, None]) > 0)
    # the goal itself, from the arrival on, outside the sets grown by the margin only
    goal_free_after = _goal_clear_from(objective, ts)
    r = int(np.floor(v_max * dt * (n - 1) / length + 1e-9)) if length > 0 else 0
    if r < 1 and length > 0:
        return None  # the step cannot move the robot one point: a finer time step is needed
    at, arrival = _dilate_along(free[:, None, :], r, goal_free_after, path, last)
    if arrival[0] < 0:
        return None
    arrival = int(arrival[0])
    idx = np.array(_trace_back(at[:, 0], r, arrival))
    out = np.column_stack([ts[:arrival + 1], pts[idx]])
    out[0, 1:], out[-1, 1:] = start, goal
    return out


#: The near-direct detours of :func:`detour_seed`: the waypoint's place along the start-goal
#: segment (a share of it) and its offset to either side (a share of the start-goal
#: distance).  The widest makes the route 1.6 % longer than the segment: real
#: detours are the lattice's (:func:`space_time_seed`).
DETOUR_PLACES = (0.5,)
DETOUR_OFFSETS = (0.01, 0.02, 0.03, 0.045, 0.065, 0.09)


def detour_seed(objective, *, v_max, h=None, dt=None, clearance=None, places=DETOUR_PLACES,
                offsets=DETOUR_OFFSETS, max_bytes=LATTICE_MAX_BYTES):
    """The shortest near-direct route that some timing keeps off the safe sets: ``(t, x, y)``
    rows, or None.

    Beyond the paper: the path-velocity decomposition (Kant and Zucker, 1986) on a few
    geometries.  Each candidate is the start-goal segment bent at one waypoint (at each share
    of ``places`` along it, offset to either side by each share of ``offsets`` of its
    length); they are tried shortest first, every one at once.  As in :func:`line_seed`, each
    is cut into points at most ``h`` [length] apart (default half the lattice's spacing),
    time into steps of ``dt`` [s] (default ``LATTICE_RADIUS h / v_max``), and which points
    the robot can be at after each step (moving at most ``v_max dt`` along the route, through
    points outside every safe set grown by ``clearance``, default the objective's margin plus
    ``h / 2``) is one dilation per step.  Of the candidates that reach the goal (and from
    whose arrival the goal stays clear, as :func:`line_seed` asks), the shortest wins; its
    timing is the earliest arrival, traced back moving as far as allowed, then straightened
    (:func:`_straighten`): where a constant speed along the route from one step to a later
    one keeps every point in between free, the steps in between move at that speed.  A
    constant velocity over a few pieces is what a smooth path can follow; a timing of waits
    and dashes is not.

    Only the (obstacle, step) pairs whose circle comes near a candidate are evaluated, each
    on the few points of it within the circle's reach.  Element-wise arithmetic and
    comparisons only: the same rows on every machine.

    Raises
    ------
    ValueError
        When ``places`` are not inside (0, 1) or ``offsets`` not positive (either empty).
    MemoryError
        When the flags and tables would need more than ``max_bytes``.
    """
    v_max = positive("v_max", v_max)
    places, offsets = finite("places", places).ravel(), finite("offsets", offsets).ravel()
    if not places.size or np.any((places <= 0) | (places >= 1)):
        raise ValueError(f"places must be shares of the segment inside (0, 1) (got "
                         f"{places.tolist()})")
    if not offsets.size or np.any(offsets <= 0):
        raise ValueError(f"offsets must be positive shares of the distance (got "
                         f"{offsets.tolist()})")
    sc, path = objective.scenario, objective.path
    start, goal = np.asarray(sc.start, dtype=float), np.asarray(sc.goal, dtype=float)
    dist = float(np.hypot(*(goal - start)))
    if dist == 0 or not sc.obstacles:
        return None  # nothing to go around: the direct route is the answer
    if h is None:
        h = 0.5 * lattice_spacing(sc, v_max)[0]
    h = positive("h", h)
    dt = LATTICE_RADIUS * h / v_max if dt is None else positive("dt", dt)
    along = (goal - start) / dist
    side = np.array([-along[1], along[0]])
    cand = [(f, sgn * d) for f in places for d in offsets for sgn in (1.0, -1.0)]
    way = np.array([[start, start + f * dist * along + d * dist * side, goal]
                    for f, d in cand])  # (C, 3, 2)
    seg = np.diff(way, axis=1)  # (C, 2, 2)
    seg_len = np.hypot(seg[..., 0], seg[..., 1])  # (C, 2)
    length = seg_len.sum(axis=1)
    xmin, xmax, ymin, ymax = sc.domain
    keep = np.flatnonzero((way[:, 1, 0] >= xmin) & (way[:, 1, 0] <= xmax)
                          & (way[:, 1, 1] >= ymin) & (way[:, 1, 1] <= ymax))
    if not keep.size:
        return None
    order = keep[np.argsort(length[keep], kind="stable")]
    way, seg, seg_len, length = way[order], seg[order], seg_len[order], length[order]
    C = len(order)
    n = max(2, int(np.ceil(length.max() / h)) + 1)
    steps = int(np.floor(sc.horizon / dt + 1e-9)) + 1
    last = min(steps - 1, int(np.floor(path.t_goal / dt + 1e-9)))
    # flags: free and reachable per (step, candidate, point); the obstacles' frames per step
    need = (last + 1) * (2 * C * n + 8 * 18 * len(sc.obstacles))
    if need > max_bytes:
        raise MemoryError(f"the near-direct routes at h = {h:g}, dt = {dt:g} s need about "
                          f"{need / 2**20:.0f} MiB (limit {max_bytes / 2**20:.0f} MiB)")
    arc = np.linspace(0.0, 1.0, n)[None, :] * length[:, None]  # (C, n) [length]
    first = arc <= seg_len[:, :1]
    off = np.where(first, arc, arc - seg_len[:, :1]) / np.where(first, seg_len[:, :1],
                                                                 seg_len[:, 1:])
    pts = np.where(first[..., None], way[:, :1] + off[..., None] * seg[:, :1],
                   way[:, 1:2] + off[..., None] * seg[:, 1:])  # (C, n, 2)
    ts = dt * np.arange(steps)
    grow = objective.margin + 0.5 * h if clearance is None else nonneg("clearance", clearance)
    grid = objective.safe_set.grid(sc.obstacles, ts[:last + 1], grow)
    reach = np.hypot(grid.half_u, grid.half_v)  # (O, K)
    # Each obstacle's centre in the segment's frame: along a (from the start), lateral l.
    rel_x, rel_y = grid.xc - start[0], grid.yc - start[1]
    a_c = rel_x * along[0] + rel_y * along[1]
    l_c = rel_x * side[0] + rel_y * side[1]
    free = np.ones((last + 1, C, n), dtype=bool)
    rx, ry = pts[..., 0] - start[0], pts[..., 1] - start[1]
    p_along, p_lat = rx * along[0] + ry * along[1], rx * side[0] + ry * side[1]  # (C, n)
    for c in range(C):
        lat = p_lat[c]
        lo, hi = min(0.0, lat.min()), max(0.0, lat.max())
        oi, ki = np.nonzero((l_c > lo - reach) & (l_c < hi + reach)
                            & (a_c > -reach) & (a_c < length[c] + reach))
        if not oi.size:
            continue
        r_ok = reach[oi, ki]
        i0 = np.searchsorted(p_along[c], a_c[oi, ki] - r_ok, side="left")
        i1 = np.searchsorted(p_along[c], a_c[oi, ki] + r_ok, side="right")
        cnt = np.maximum(i1 - i0, 0)
        if not cnt.sum():
            continue
        pair = np.repeat(np.arange(oi.size), cnt)
        idx = i0[pair] + (np.arange(pair.size) - np.repeat(np.cumsum(cnt) - cnt, cnt))
        o, k = oi[pair], ki[pair]
        u, v = grid.body(pts[c, idx, 0], pts[c, idx, 1], o, k)
        inside = grid.values(u, v, o, k) > 0
        free[k[inside], c, idx[inside]] = False
    goal_free_after = _goal_clear_from(objective, ts)
    r = int(np.floor(v_max * dt * (n - 1) / length.max() + 1e-9))
    if r < 1:
        return None  # the step cannot move the robot one point: a finer time step is needed
    at, arrival = _dilate_along(free, r, goal_free_after, path, last)
    done = np.flatnonzero(arrival >= 0)
    if not done.size:
        return None
    c = int(done[0])  # the shortest candidate that arrives
    k_end = int(arrival[c])
    idx = _straighten(np.array(_trace_back(at[:, c], r, k_end), dtype=float), free[:, c])
    # positions at fractional indices: on the route between its points
    i_lo = np.minimum(np.floor(idx).astype(int), n - 2)
    frac = (idx - i_lo)[:, None]
    xy = pts[c, i_lo] + frac * (pts[c, i_lo + 1] - pts[c, i_lo])
    out = np.column_stack([ts[:k_end + 1], xy])
    out[0, 1:], out[-1, 1:] = start, goal
    return out


def _dilate_along(free, r, goal_free_after, path, last):
    """Where the robot can be along each of ``C`` routes after each step: ``at`` ``(K, C, n)``
    from ``free`` ``(K, C, n)`` (the routes' points free at each step), moving at most ``r``
    points a step either way through free points from the first; and each route's arrival
    step (``-1``: none), the first step at which it is at its last point with the goal clear
    from then on (``goal_free_after``), at ``last`` only for a fixed-arrival ``path``.

    The routes are in order of preference: the steps stop once the first route that can
    still arrive has arrived, or when no route can move.  Boolean operations only
    (:func:`line_seed` with one route, :func:`detour_seed` with several)."""
    K, C, n = free.shape
    at = np.zeros((K, C, n), dtype=bool)
    at[0, :, 0] = free[0, :, 0]
    arrival = np.full(C, -1)
    free_arrival = getattr(path, "free_arrival", True)
    for k in range(1, min(K, last + 1)):
        prev = np.zeros((C, n + 2 * r), dtype=bool)
        prev[:, r:r + n] = at[k - 1]
        window = prev[:, :n].copy()
        for m in range(1, 2 * r + 1):
            window |= prev[:, m:m + n]
        at[k] = window & free[k]
        if (free_arrival or k == last) and goal_free_after[k]:
            arrival[(arrival < 0) & at[k, :, -1]] = k
        at[k, arrival >= 0] = False  # arrived: stop spreading
        alive = np.flatnonzero(at[k].any(axis=1) | (arrival >= 0))
        if not alive.size or arrival[alive[0]] >= 0:
            break  # the first that can still arrive has arrived, or nothing moves
    return at, arrival


def _trace_back(at, r, k_end):
    """Point indices of one route from step 0 to its arrival ``k_end`` at its last point:
    back through :func:`_dilate_along`'s ``at`` ``(K, n)``, each step to the earliest point
    (furthest back) reachable, so the robot moves as far as allowed and waits only where it
    must."""
    n = at.shape[1]
    idx = [n - 1]
    for k in range(k_end, 0, -1):
        i = idx[-1]
        lo = max(0, i - r)
        idx.append(int(np.flatnonzero(at[k - 1, lo:min(n, i + r + 1)])[0]) + lo)
    return idx[::-1]


def _straighten(idx, free):
    """A timing ``idx`` (the route's point index at each step) made piecewise constant in
    speed: from each kept step, the latest later step that a constant speed reaches with
    every step in between on a free point (its index rounded to the nearest, ``free``
    ``(steps, n)``).  The first and the last step are kept; a step is always reachable from
    the one before it, so the loop ends.  The later steps are tested a block at a time, the
    latest first, in blocks of at most :data:`_BLOCK` (step, step in between) pairs."""
    K = idx.size
    out = idx.copy()
    i = 0
    while i < K - 1:
        best = i + 1
        width = max(1, _BLOCK // max(1, K - i))  # later steps per block
        hi = K
        while hi > i + 2:
            js = np.arange(max(i + 2, hi - width), hi)
            ll = np.arange(i + 1, hi - 1)
            inner = ll[None, :] < js[:, None]  # (j, l) pairs with i < l < j
            jj, lk = np.nonzero(inner)
            j, lv = js[jj], ll[lk]
            pos = idx[i] + (idx[j] - idx[i]) * (lv - i) / (j - i)
            bad = ~free[lv, np.rint(pos).astype(int)]
            blocked = np.zeros(js.size, dtype=bool)
            np.logical_or.at(blocked, jj, bad)
            ok = np.flatnonzero(~blocked)
            if ok.size:
                best = int(js[ok[-1]])
                break
            hi = js[0]
        steps = np.arange(i, best + 1)
        out[i:best + 1] = idx[i] + (idx[best] - idx[i]) * (steps - i) / (best - i)
        i = best
    return out


def fit_to_samples(path, rows, domain):
    """Parameters of a :class:`~ellipse_planner.paths.BSplinePath` that follow ``rows``.

    ``rows`` are ``(t, x, y)`` vertices of a polyline; the arrival time is its last time
    (clipped to the family's bounds when free), the interior control points the least-squares
    fit to the polyline sampled densely (normal equations, solved in a fixed order of
    operations: :func:`~ellipse_planner.fixed_order.cholesky_solve`), clipped to the domain.
    """
    rows = np.asarray(rows, dtype=float)
    bounds = np.asarray(path.bounds(domain), dtype=float)
    T = float(np.clip(rows[-1, 0], *bounds[-1])) if path.free_arrival else path.t_goal
    t = np.linspace(0.0, rows[-1, 0], 400)
    x = np.interp(t, rows[:, 0], rows[:, 1])
    y = np.interp(t, rows[:, 0], rows[:, 2])
    basis = path.basis_at(np.minimum(t / T, 1.0))
    inner = np.ascontiguousarray(basis[:, 1:-1].T)  # (m, 400)
    rhs = np.stack([x - basis[:, 0] * path.start[0] - basis[:, -1] * path.goal[0],
                    y - basis[:, 0] * path.start[1] - basis[:, -1] * path.goal[1]])  # (2, 400)
    fit = cholesky_solve(matmul(inner, inner.T), matmul(inner, rhs.T))  # (m, 2)
    x0 = np.r_[fit[:, 0], fit[:, 1], [T] if path.free_arrival else []]
    return np.clip(x0, bounds[:, 0], bounds[:, 1])


def refine(objective, x0, *, v_max=None, delta=2e-4, weights=(1e4, 1e6), gtol=1e-7,
           max_iter=500, warm_max_iter=None, keep_going=None, deadline=None):
    """Shorten a :class:`~ellipse_planner.paths.BSplinePath` path locally (module docstring).

    For each weight ``w`` in turn, minimises the smooth function

        cost(x) + w dt sum_j sum_o P_o(p(t_j)) + w sum_i max(|Q_i|^2 - v_max^2, 0)^2

    where ``P_o`` is obstacle ``o``'s safe set's
    :meth:`~ellipse_planner.safe_sets.SafeSet.penalty` (the set grown by the objective's
    margin plus ``delta`` [length]; for the box and the hull ``1 / sum z^-2`` over the
    polygon's slacks, smooth inside and continuously differentiable across the boundary),
    ``p(t_j)`` the position at each sample of the objective's grid, ``Q_i`` the velocity's
    control points and ``cost`` the objective's (the arrival time, or the length, smoothed
    where the path stands still by :data:`LENGTH_SMOOTHING`, which lowers it by less than
    2e-4, almost uniformly).  Obstacles are summed, not maxed, so there is no kink where two
    overlap.

    The arrival time ``T`` enters smoothly: every sample is used, at ``s = min(t_j / T, 1)``,
    so a sample that ``T`` passes moves continuously onto the goal, and the penalty and its
    gradient there are zero whenever the goal is clear by ``delta`` (which any feasible path
    needs).  No term jumps when ``T`` crosses a sample.

    The start (the lattice path's fit, or a minimizer's point) is close to feasible, so the
    weights start large: a small first weight (10, say) would let the path cut through the
    sets and lose the start's route.  The last weight, 1e6, leaves the path inside the grown
    sets by far less than the margin.  The minimiser (:func:`_newton`) is a projected Newton
    method on the Gauss-Newton Hessian (the exact Hessian for the length,
    ``grad P grad P^T / 2 P`` per penalised pair), damped Levenberg-Marquardt style.  The last
    weight's run stops when every free component of the gradient is at most ``gtol``, when
    two accepted steps in a row each lower the function by at most :data:`FTOL` (relative),
    or when no step changes ``x`` any more, at the rounding floor; the weights before it only
    bring the start near its minimum (a gradient of :data:`WARM_GTOL`, steps that gain less
    than :data:`WARM_FTOL`, or ``warm_max_iter`` iterations, silently).  The sampled penalty
    has shallow local minima about a sample's travel apart (``|v| dt``), so a start a
    rounding error away can in principle settle in a neighbouring one; what makes the result
    the same on every machine is that every product on this path is computed in a fixed order
    (:mod:`~ellipse_planner.fixed_order`), not by BLAS or LAPACK: **the refined parameters are
    the same bit for bit under every OpenBLAS kernel and numpy SIMD level.**

    Parameters
    ----------
    max_iter : int
        Newton iterations of the last weight's run; reaching it warns.
    warm_max_iter : int, optional
        Newton iterations of each earlier weight's run (default ``max_iter``); reaching it
        does not warn (the last weight's run starts from wherever it stopped).
    keep_going : callable, optional
        ``keep_going(x, last, done)``: called with the parameters after :data:`EARLY_CHECK`
        accepted steps of each weight's run but the last (``last`` False, ``done`` False)
        and at its end, when it stopped by its tolerances, not by ``warm_max_iter`` (``done``
        True), and after :data:`LAST_CHECK` steps of the last weight's run (``last`` True,
        ``done`` False); when it returns False the refinement stops there and returns them
        (the planner's seed stage gives up a route that is still inside the sets:
        :data:`~ellipse_planner.planner.ABANDON_EARLY` early in the first weight's run,
        :data:`~ellipse_planner.planner.ABANDON_INSIDE` at its minimum,
        :data:`~ellipse_planner.planner.ABANDON_LAST` in the last weight's run).
    deadline : float, optional
        A :func:`time.perf_counter` value: the refinement stops at its first Newton step
        after it and returns where it is (the planner's fallback keeps to its time budget
        so; the result then depends on the machine's speed, as the fallback's does).

    Returns
    -------
    ndarray
        The refined parameters (inside the family's bounds).

    Warns
    -----
    RuntimeWarning
        When the last weight's run has not converged after ``max_iter`` iterations (a
        safeguard; the planner's seed stage caps it lower and certifies the result either
        way).
    """
    path, obj = objective.path, objective
    lo, hi = np.asarray(path.bounds(obj.scenario.domain), dtype=float).T
    t, dt = obj.t, obj.dt
    grid, safe_set = obj.grid, obj.safe_set
    n_obs = len(obj.scenario.obstacles)
    boxed = isinstance(safe_set, BoxSet)  # the hull and the exact set are boxes' subclasses
    reach = np.hypot(grid.half_u + delta, grid.half_v + delta)  # (O, T) around each box
    c2 = path.derivative_factors() ** 2 if v_max is not None else None
    # The penalty leaves a speed a little above its target: aim just under v_max.
    v_ref = v_max * (1.0 - SPEED_MARGIN) if v_max is not None else None
    # d diff_i / d P_j for the inner points (x or y alike): diff_i = P_{i+1} - P_i
    incidence = np.eye(path.n_control - 1, path.n_control, 1)[:, 1:-1] \
        - np.eye(path.n_control - 1, path.n_control)[:, 1:-1]
    m = path.n_control - 2
    nvar = 2 * m + int(path.free_arrival)

    near = _NearPairs(path, grid, reach, t) if boxed and n_obs else None

    cache = {}  # the last value-only call's point, weight and parts (see evaluate)

    def value_parts(x, w):
        """The function's value at ``x`` and what its derivatives need: the control
        polygon, the penalised (obstacle, sample) pairs and the speed terms."""
        pts = path.control_polygon_one(x)
        T = x[-1] if path.free_arrival else path.t_goal
        value = obj.cost_model.local(path, x, pts, T, None, None, smoothing=LENGTH_SMOOTHING)
        parts = {"pts": pts, "T": T}
        if n_obs:
            # Only the samples before the arrival move; the later ones sit at the goal, where
            # the penalty is zero whenever the goal is clear by delta (any feasible path needs
            # that), so leaving them out changes neither the value nor the gradient.
            n_move = int(np.searchsorted(t, T, side="left"))
            s = t[:n_move] / T
            first, vals = path.local_basis(s)  # the basis's non-zero part: (n,), (n, order)
            pos = path.local_positions(first, vals, pts)
            if boxed:
                # Only (obstacle, sample) pairs inside the grown box can have a penalty when
                # the set lies in the box (the box, the hull and the exact set do).  Broad
                # phase: pairs within the box's circle along x, then along y, then the box in
                # the body frame; each filter keeps the row-major (obstacle, sample) order.
                # The first two filters run on the candidates of :class:`_NearPairs` (every
                # pair that can pass them): the same pairs come out, in the same order.
                ci, cj = near(pts, T, n_move)
                dxs = pos[cj, 0] - grid.xc[ci, cj]
                keep = np.abs(dxs) < reach[ci, cj]
                oi, tj, dxs = ci[keep], cj[keep], dxs[keep]
                dys = pos[tj, 1] - grid.yc[oi, tj]
                keep = np.abs(dys) < reach[oi, tj]
                oi, tj, dxs, dys = oi[keep], tj[keep], dxs[keep], dys[keep]
                c, sn = grid.cos[oi, tj], grid.sin[oi, tj]
                u, v = body_frame(dxs, dys, c, sn)
                keep = ((np.abs(u) < grid.half_u[oi, tj] + delta)
                        & (np.abs(v) < grid.half_v[oi, tj] + delta))
                oi, tj, u, v = oi[keep], tj[keep], u[keep], v[keep]
            else:
                every = np.arange(n_move)
                uu, vv = grid.body(pos[None, :, 0], pos[None, :, 1], slice(None), every)
                oi, tj = np.nonzero(np.ones(uu.shape, dtype=bool))  # row-major: fixed order
                u, v = uu[oi, tj], vv[oi, tj]
            pen, du, dv = safe_set.penalty(grid, u, v, oi, tj, delta)
            value += w * dt * float(np.add.reduce(pen))
            parts.update(s=s, first=first, vals=vals, oi=oi, tj=tj, pen=pen, du=du, dv=dv)
        if v_max is not None:
            diff = np.diff(pts, axis=0)  # (n - 1, 2)
            q2 = c2 * (diff[:, 0] * diff[:, 0] + diff[:, 1] * diff[:, 1]) / (T * T)
            over = np.maximum(q2 - v_ref * v_ref, 0.0)
            value += w * dot(over, over)
            parts.update(diff=diff, q2=q2, over=over)
        return value, parts

    def evaluate(x, w, hessian):
        """With ``hessian``: value, gradient ``(nvar,)`` and Gauss-Newton Hessian; without:
        the value only (the same bits), for a trial step.

        :func:`_newton` asks for the derivatives at a point only after a value-only call
        there (an accepted trial step) or at its start: the last value-only call's parts are
        kept, and reused when the derivatives are asked for at the same point and weight
        (the same arrays, so the same bits as computing them again)."""
        if (hessian and cache.get("w") == w and cache["x"].shape == x.shape
                and np.array_equal(cache["x"], x)):
            value, parts = cache["value"], cache["parts"]
        else:
            value, parts = value_parts(x, w)
        if not hessian:
            cache.update(x=np.array(x, copy=True), w=w, value=value, parts=parts)
            return value, None, None
        cache.clear()
        pts, T = parts["pts"], parts["T"]
        grad = np.zeros(nvar)
        hess = np.zeros((nvar, nvar))
        obj.cost_model.local(path, x, pts, T, grad, hess, smoothing=LENGTH_SMOOTHING)
        if n_obs:
            s, oi, tj = parts["s"], parts["oi"], parts["tj"]
            pen, du, dv = parts["pen"], parts["du"], parts["dv"]
            c, sn = grid.cos[oi, tj], grid.sin[oi, tj]
            gw = np.stack([du * c - dv * sn, du * sn + dv * c], axis=-1)  # world (pairs, 2)
            # Jacobian of each pair's position: basis row per control point, dp/dT for T.
            jac = np.zeros((tj.size, 2, nvar))
            bj = path.dense_basis(parts["first"][tj], parts["vals"][tj])[:, 1:-1]
            jac[:, 0, :m], jac[:, 1, m:2 * m] = bj, bj
            if path.free_arrival:
                vel = matmul(path.basis_derivative_at(s[tj]), pts)  # dp/ds (pairs, 2)
                jac[:, :, -1] = (-t[tj] / (T * T))[:, None] * vel
            rows = gw[:, :, None] * jac  # (pairs, 2, nvar): dP/dx = sum over the 2 axes
            dpen = rows[:, 0] + rows[:, 1]
            grad += (w * dt) * np.add.reduce(np.ascontiguousarray(dpen.T), axis=-1)
            if tj.size:
                keep = pen > 0
                r = dpen[keep] / np.sqrt(2.0 * pen[keep])[:, None]
                hess += (w * dt) * matmul(np.ascontiguousarray(r.T), r)
        if v_max is not None:
            diff, q2, over = parts["diff"], parts["q2"], parts["over"]
            # d q2 / d x: through the differences (incidence), and -2 q2 / T for T
            dq = np.zeros((q2.size, nvar))
            for a in range(2):
                dq[:, a * m:(a + 1) * m] = (2.0 * c2 * diff[:, a] / (T * T))[:, None] * incidence
            if path.free_arrival:
                dq[:, -1] = -2.0 * q2 / T
            grad += matvec(np.ascontiguousarray(dq.T), 2.0 * w * over)
            r = dq[over > 0] * np.sqrt(2.0 * w)
            hess += matmul(np.ascontiguousarray(r.T), r)
        return value, grad, hess

    if path.free_arrival and n_obs:
        # The samples after the arrival are not penalised: arrive only once the goal stays
        # clear (by delta) until the end of the grid.
        o = np.arange(n_obs)[:, None]
        gu, gv = grid.body(path.goal[0], path.goal[1], o, np.arange(t.size)[None])
        blocked = np.any(grid.values(gu, gv, o, np.arange(t.size)[None]) > -delta, axis=0)
        if blocked.any():
            last = int(np.flatnonzero(blocked)[-1])
            lo[-1] = max(lo[-1], t[min(last + 1, t.size - 1)])
    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    warm_max_iter = max_iter if warm_max_iter is None else int(warm_max_iter)
    for i, w in enumerate(weights):
        # the weights before the last only bring the start near the last one's minimum
        last = i == len(weights) - 1
        tol = gtol if last else max(gtol, WARM_GTOL)
        info = {}
        early = None if keep_going is None else (
            LAST_CHECK if last else EARLY_CHECK, lambda z, last=last: keep_going(z, last, False))
        x = _newton(lambda z, h, w=w: evaluate(z, w, h), x, lo, hi, gtol=tol,
                    max_iter=max_iter if last else min(max_iter, warm_max_iter),
                    ftol=FTOL if last else WARM_FTOL, warn=last, info=info, early=early,
                    deadline=deadline)
        if info["stopped"] or (not last and keep_going is not None and not info["capped"]
                               and not keep_going(x, False, True)):
            break
    return x


class _NearPairs:
    """Candidate (obstacle, sample) pairs for :func:`refine`'s broad phase, reused while the
    path moves little.

    At a reference point the candidates are the pairs whose sample lies within ``reach + R``
    of the obstacle's centre along x and along y, ``R`` = :data:`NEAR_PAD` times the largest
    reach, for the samples up to a little past the arrival.  Another point's samples have
    moved by at most ``D = max_i |P_i - P_i'| + L |T - T'| / T'`` from the reference's
    (partition of unity of the basis; ``L`` bounds ``|dp/ds|`` by the velocity's control
    polygon, and a sample before the arrival moves by at most ``|T - T'| / T'`` in ``s``),
    so while ``D < R`` every pair within ``reach`` of the new samples is a candidate: the
    filters applied to the candidates keep exactly the pairs, in the same row-major order,
    that they keep applied to every pair.  Otherwise the candidates are rebuilt there.

    A rebuild tests only the (obstacle, sample) pairs of the blocks of :data:`NEAR_BLOCK`
    samples where the path's bounding box meets the box that the obstacle's centre, grown by
    ``reach + R``, sweeps in that block (kept from the start): the pairs outside such blocks
    fail the test, so the same pairs come out, in the same order, for about a seventh of the
    work in the gallery's crowd of 200.
    """

    def __init__(self, path, grid, reach, t):
        self.path, self.grid, self.t = path, grid, t
        self.pad = NEAR_PAD * float(np.max(reach)) if reach.size else 0.0
        self.factors = path.derivative_factors()
        self.ref = None
        self.grow = reach + self.pad  # (O, T)
        # per (obstacle, block): the box the grown centre sweeps, widened by a rounding's
        # worth so that no pair the test keeps falls outside it
        starts = np.arange(0, t.size, NEAR_BLOCK)
        slack = 1e-9 * (1.0 + float(np.max(np.abs(grid.xc), initial=0.0))
                        + float(np.max(np.abs(grid.yc), initial=0.0))
                        + float(np.max(self.grow, initial=0.0)))
        self.sweep = tuple(
            op.reduceat(c + sign * self.grow, starts, axis=1) + sign * slack
            if t.size and reach.size else np.empty((reach.shape[0], 0))
            for c in (grid.xc, grid.yc) for op, sign in ((np.minimum, -1.0), (np.maximum, 1.0)))

    def __call__(self, pts, T, n_move):
        if self.ref is not None:
            pts_ref, T_ref, lip, n_cover, ci, cj = self.ref
            moved = float(np.max(np.hypot(*(pts - pts_ref).T)))
            moved += lip * abs(T - T_ref) / T_ref
            if moved * (1.0 + 1e-9) + 1e-12 < self.pad and n_move <= n_cover:
                keep = cj < n_move
                return ci[keep], cj[keep]
        # Rebuild here: the samples up to a little past the arrival, the later ones at the
        # goal as the path puts them.
        n_cover = int(min(self.t.size, np.searchsorted(self.t, T * (1.0 + NEAR_PAD),
                                                       side="left") + 1))
        s = np.minimum(self.t[:n_cover] / T, 1.0)
        pos = self.path.local_positions(*self.path.local_basis(s), pts)
        ci, cj = self._candidates(pos, n_cover)
        diff = np.diff(pts, axis=0)
        lip = float(np.max(self.factors * np.hypot(diff[:, 0], diff[:, 1])))
        self.ref = (pts.copy(), T, lip, n_cover, ci, cj)
        keep = cj < n_move
        return ci[keep], cj[keep]

    def _candidates(self, pos, n_cover):
        """``np.nonzero`` of ``|pos_j - c_oj| < grow_oj`` along x and y over ``(O, n_cover)``,
        tested on the blocks where the boxes meet only (class docstring)."""
        grid, grow, B = self.grid, self.grow, NEAR_BLOCK
        if n_cover == 0 or grow.size == 0:
            return np.empty(0, dtype=np.intp), np.empty(0, dtype=np.intp)
        starts = np.arange(0, n_cover, B)
        nb = starts.size
        x_lo, x_hi, y_lo, y_hi = (b[:, :nb] for b in self.sweep)
        meet = ((np.maximum.reduceat(pos[:, 0], starts)[None] > x_lo)
                & (np.minimum.reduceat(pos[:, 0], starts)[None] < x_hi)
                & (np.maximum.reduceat(pos[:, 1], starts)[None] > y_lo)
                & (np.minimum.reduceat(pos[:, 1], starts)[None] < y_hi))
        ob, bk = np.nonzero(meet)  # row-major: by obstacle, then block
        jj = bk[:, None] * B + np.arange(B)  # (P, B): each block's samples, in order
        valid = jj < n_cover
        jc = np.minimum(jj, n_cover - 1)
        oo = np.broadcast_to(ob[:, None], jj.shape)
        g = grow[oo, jc]
        hit = (valid & (np.abs(pos[jc, 0] - grid.xc[oo, jc]) < g)
               & (np.abs(pos[jc, 1] - grid.yc[oo, jc]) < g))
        return oo[hit], jj[hit]


def _newton(fun, x, lo, hi, *, gtol, max_iter, ftol=0.0, warn=True, info=None, early=None,
            deadline=None):
    """Minimise ``fun(x, hessian)`` on the box ``[lo, hi]`` from ``x`` (:func:`refine`).

    Each iteration solves ``(H_FF + lam D) d = -g_F`` on the free variables ``F`` (those not on
    a bound that the gradient pushes against), ``D`` the Hessian's diagonal (plus a floor),
    projects ``x + d`` on the box and accepts it when the function decreases; ``lam`` shrinks
    after a success and grows tenfold after a failure.  Stops when every free gradient
    component is at most ``gtol``, or when ``lam`` has grown so far that the step is below
    rounding (the function is then flat to rounding near ``x``).  Fixed-order arithmetic
    throughout (:func:`~ellipse_planner.fixed_order.cholesky_solve`).  ``early``
    ``(k, go_on)``, if given: after ``k`` accepted steps the run stops when ``go_on(x)`` is
    False; after ``deadline`` (a :func:`time.perf_counter` value, if given) it stops.
    ``info`` (a dict, if given) gets ``"capped"``: whether the run stopped at ``max_iter``,
    and ``"stopped"``: whether ``go_on`` or the deadline stopped it.
    """
    info = {} if info is None else info
    info["capped"] = info["stopped"] = False
    f, g, H = fun(x, True)
    lam = 1e-3
    small = 0  # consecutive accepted steps that lowered f by at most ftol (relative)
    for it in range(max_iter):
        if (early is not None and it == early[0] and not early[1](x)) or (
                deadline is not None and time.perf_counter() > deadline):
            info["stopped"] = True
            return x
        free = ~(((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0)))
        if not np.max(np.abs(np.where(free, g, 0.0))) > gtol:
            return x
        idx = np.flatnonzero(free)
        Hf = H[np.ix_(idx, idx)]
        diag = np.maximum(np.diag(Hf), 1e-8 * max(1.0, float(np.max(np.abs(np.diag(Hf))))))
        while True:
            if lam > 1e16:
                return x  # no step decreases f: it is flat to rounding near x
            try:
                d = cholesky_solve(Hf + lam * np.diag(diag), -g[idx])
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            xn = x.copy()
            xn[idx] += d
            xn = np.clip(xn, lo, hi)
            if np.array_equal(xn, x):
                return x  # the step is below rounding: converged as far as doubles allow
            fn = fun(xn, False)[0]
            if fn < f:
                lam = max(lam / LAM_DOWN, 1e-12)
                break
            lam *= 10.0
        small = small + 1 if f - fn <= ftol * max(1.0, abs(f)) else 0
        x = xn
        if small >= 2:
            return x
        f, g, H = fun(x, True)
    info["capped"] = True
    if not warn:
        return x
    warnings.warn(f"refine: no convergence to gtol = {gtol:g} in {max_iter} iterations; the "
                  f"path is returned as it is (the planner certifies it either way)",
                  RuntimeWarning, stacklevel=3)
    return x
