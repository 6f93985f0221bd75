"""Fast planning for the smooth families: a space-time lattice seed and a local refinement.

Beyond the paper.  A population method alone is slow in the 10-15 dimensions of a clamped
cubic spline with a free arrival time (:class:`~ellipse_planner.paths.BSplinePath`), so
:func:`~ellipse_planner.planner.plan` uses two cheap steps around it for those families:

1. :func:`space_time_seed`: the shortest path on a lattice in ``(x, y, t)`` (spacing ``h``
   [length], time step ``dt`` [s]) whose moves keep the speed at most ``v_max`` and whose
   nodes lie outside every safe set grown by ``margin + h / 2``.  Time only moves forward,
   so the lattice is a layered graph and dynamic programming over the layers finds the
   exact lattice optimum with a few array shifts per layer.  It picks the homotopy class
   and the timing: which side of each obstacle, and when.
2. :func:`fit_to_samples` turns that polyline into the family's parameters (least squares
   on the control points, the lattice path's arrival time), and :func:`refine` shortens it
   locally: a quadratic penalty on the sampled obstacle function (against the safe sets
   grown by the objective's margin, plus ``delta``) and on the speed bound above ``v_max``,
   minimised by L-BFGS-B with an analytic gradient for a growing sequence of weights.

Neither step proves anything: the planner certifies the result
(:func:`~ellipse_planner.certify.certify`) and checks its speed bound, and falls back on the
minimizer when the seed does not certify.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

from .checks import positive

__all__ = ["fit_to_samples", "refine", "space_time_seed"]


def space_time_seed(objective, *, v_max, h=0.025, dt=0.05):
    """Shortest lattice path ``(t, x, y)`` rows from the start to the goal (module docstring).

    Parameters
    ----------
    objective : Objective
        Gives the scenario, the safe set and the margin; the goal may be reached at any
        lattice time up to the family's ``t_goal`` (the robot waits there afterwards, and
        the wait is checked too).
    v_max : float
        Speed limit [length/s]; moves per step are at most ``v_max * dt`` long.
    h, dt : float
        Lattice spacing [length] and time step [s].

    Returns
    -------
    ndarray (K, 3) or None
        The path's vertices, one per time step until arrival; None if the lattice has none.
    """
    v_max, h, dt = positive("v_max", v_max), positive("h", h), positive("dt", dt)
    sc, path = objective.scenario, objective.path
    xmin, xmax, ymin, ymax = sc.domain
    xs = np.arange(xmin, xmax + 0.5 * h, h)
    ys = np.arange(ymin, ymax + 0.5 * h, h)
    ts = np.arange(0.0, sc.horizon + 0.5 * dt, dt)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    grid = objective.safe_set.grid(sc.obstacles, ts, objective.margin + 0.5 * h)
    free = np.ones((ts.size,) + X.shape, dtype=bool)
    for o in range(len(sc.obstacles)):
        ti = np.arange(ts.size)[:, None, None]
        u, v = grid.body(X[None], Y[None], o, ti)
        free &= grid.values(u, v, o, ti) <= 0
    # The goal must stay free from the arrival to the horizon.
    gi, gj = (int(round((g - lo) / h)) for g, lo in zip(sc.goal, (xmin, ymin), strict=True))
    si, sj = (int(round((s - lo) / h)) for s, lo in zip(sc.start, (xmin, ymin), strict=True))
    goal_free_after = np.flip(np.logical_and.accumulate(np.flip(free[:, gi, gj])))
    r = int(np.floor(v_max * dt / h + 1e-9))
    # Move costs on the (2r + 1)^2 stencil; moves faster than v_max are not allowed.
    di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
    step = np.hypot(di, dj) * h
    step[step > v_max * dt + 1e-12] = np.inf
    stencil = step[::-1, ::-1]  # window entry (a, b) is the move from (i + a - r, j + b - r)
    nx, ny = X.shape
    to_goal = np.hypot(X - sc.goal[0], Y - sc.goal[1])
    cost = np.full((nx + 2 * r, ny + 2 * r), np.inf)  # padded by r on every side
    cost[r + si, r + sj] = 0.0
    back = np.zeros((ts.size,) + X.shape, dtype=np.int32)
    best, best_layer = np.inf, None
    last = min(ts.size - 1, int(round(path.t_goal / dt)))
    for layer in range(1, last + 1):
        win = np.lib.stride_tricks.sliding_window_view(cost, stencil.shape)  # (nx, ny, w, w)
        cand = (win + stencil).reshape(nx, ny, -1)
        arg = cand.argmin(axis=2)
        new = np.take_along_axis(cand, arg[..., None], axis=2)[..., 0]
        new[~free[layer]] = np.inf
        cost[r:r + nx, r:r + ny] = new
        back[layer] = arg
        # A fixed-arrival family must be at the goal at t_goal (waiting there before is free).
        arrives = getattr(path, "free_arrival", True) or layer == last
        if arrives and goal_free_after[layer] and new[gi, gj] < best - 1e-12:
            best, best_layer = new[gi, gj], layer
        # Waiting is free, so costs only fall with time, but never below the straight line
        # to the goal: once no node can beat the best arrival, later layers cannot either.
        if best_layer is not None and np.min(new + to_goal) >= best - 1e-12:
            break
    if best_layer is None:
        return None
    rows = [(ts[best_layer], xs[gi], ys[gj])]
    i, j, layer = gi, gj, best_layer
    width = 2 * r + 1
    while layer > 0:
        a, b = divmod(int(back[layer, i, j]), width)  # the move came from (i + a - r, ...)
        i, j, layer = i + a - r, j + b - r, layer - 1
        rows.append((ts[layer], xs[i], ys[j]))
    out = np.array(rows[::-1])
    out[0, 1:] = sc.start
    out[-1, 1:] = sc.goal
    return out


def fit_to_samples(path, rows, domain):
    """Parameters of a :class:`~ellipse_planner.paths.BSplinePath` that follow ``rows``.

    ``rows`` are ``(t, x, y)`` vertices of a polyline; the arrival time is its last time
    (clipped to the family's bounds when free), the interior control points the least-squares
    fit to the polyline sampled densely, clipped to the domain.
    """
    rows = np.asarray(rows, dtype=float)
    bounds = np.asarray(path.bounds(domain), dtype=float)
    T = float(np.clip(rows[-1, 0], *bounds[-1])) if path.free_arrival else path.t_goal
    t = np.linspace(0.0, rows[-1, 0], 400)
    x = np.interp(t, rows[:, 0], rows[:, 1])
    y = np.interp(t, rows[:, 0], rows[:, 2])
    basis = path.basis_at(np.minimum(t / T, 1.0))
    inner = basis[:, 1:-1]
    fx = np.linalg.lstsq(inner, x - basis[:, 0] * path.start[0] - basis[:, -1] * path.goal[0],
                         rcond=None)[0]
    fy = np.linalg.lstsq(inner, y - basis[:, 0] * path.start[1] - basis[:, -1] * path.goal[1],
                         rcond=None)[0]
    x0 = np.r_[fx, fy, [T] if path.free_arrival else []]
    return np.clip(x0, bounds[:, 0], bounds[:, 1])


def refine(objective, x0, *, v_max=None, delta=2e-4, weights=(1e1, 1e3, 1e5), maxiter=60):
    """Shorten a :class:`~ellipse_planner.paths.BSplinePath` path locally (module docstring).

    Minimises ``cost(x) + w dt sum_j relu(f_j + delta)^2 + w sum_i relu(|Q_i|^2 - v_max^2)^2``
    for each weight ``w`` in turn, where ``f_j`` is the objective's obstacle function (its
    safe sets grown by its margin) at sample ``j``, ``Q_i`` the velocity's control points
    and ``cost`` the objective's (length, or arrival time).  The gradient is analytic in the
    control points and the arrival time; the obstacle function's spatial gradient is the safe
    set's ``values_and_gradient``: in closed form for the box, by central differences (step
    1e-7 [length]) for the hull and the exact set.

    ``maxiter`` caps each weight's L-BFGS-B run, and the penalty's sample sum is not smooth at
    the sets' corners, so the result is a local improvement whose last digits depend on
    rounding (the BLAS kernel OpenBLAS picks for the CPU, numpy's SIMD paths): the same seed
    can give a path a few thousandths longer or shorter on another machine.  Certification
    does not depend on this (the planner certifies whatever it returns).

    Returns
    -------
    ndarray
        The refined parameters (inside the family's bounds).
    """
    path, obj = objective.path, objective
    bounds = path.bounds(obj.scenario.domain)
    t = obj.t
    dt = obj.dt

    def split(x):
        T = x[-1] if path.free_arrival else path.t_goal
        return path.control_polygon(x)[0], T

    def value_and_grad(x, w):
        pts, T = split(x)
        grad_pts = np.zeros_like(pts)
        grad_T = 0.0
        # Cost.
        if obj.cost == "time":
            value = T
            grad_T += 1.0
        else:
            value, g = path.length_and_gradient(pts)
            grad_pts += g
        # Obstacles: f_j, and its spatial gradient (the safe set's values_and_gradient).
        # Only the samples before the arrival: afterwards the robot is at the goal whatever
        # x is (the wait is certified at the end like everything else).
        moving = int(np.searchsorted(t, T, side="left"))
        s = t[:moving] / T
        basis = path.basis_at(s)  # (n, N)
        pos = basis @ pts
        vals, grads = obj.values_and_gradient_at(pos[:, 0], pos[:, 1])  # (O, n), (O, n, 2)
        if vals.shape[0] and moving:
            who = vals.argmax(axis=0)
            cols = np.arange(moving)
            excess = np.maximum(vals[who, cols] + delta, 0.0)
            value += w * dt * float(excess @ excess)
            dpos = (2 * w * dt * excess)[:, None] * grads[who, cols]  # dE/dpos (n, 2)
            grad_pts += basis.T @ dpos
            if path.free_arrival:
                vel_s = path.basis_derivative_at(s) @ pts  # dp/ds
                grad_T += float(np.sum(dpos * vel_s * (-t[:moving] / T**2)[:, None]))
        # Speed: |Q_i|^2 = c_i^2 |P_{i+1} - P_i|^2 / T^2.
        if v_max is not None:
            c = path.derivative_factors()
            diff = np.diff(pts, axis=0)
            q2 = (c**2) * (diff**2).sum(axis=1) / T**2
            over = np.maximum(q2 - v_max**2, 0.0)
            value += w * float(over @ over)
            dq2 = (2 * w * over)[:, None] * 2 * (c**2)[:, None] * diff / T**2  # d/d(diff)
            grad_pts[1:] += dq2
            grad_pts[:-1] -= dq2
            if path.free_arrival:
                grad_T += float(np.sum(2 * w * over * (-2 * q2 / T)))
        g = np.r_[grad_pts[1:-1, 0], grad_pts[1:-1, 1]]
        if path.free_arrival:
            g = np.r_[g, grad_T]
        return value, g

    x = np.clip(np.asarray(x0, dtype=float), *np.asarray(bounds).T)
    # One BLAS thread: L-BFGS-B's tiny vector operations are 10-20x slower when OpenBLAS
    # wakes its thread pool for each (measured on this 2-core machine under load).
    with threadpool_limits(limits=1):
        for w in weights:
            res = minimize(value_and_grad, x, args=(w,), jac=True, method="L-BFGS-B",
                           bounds=bounds, options={"maxiter": int(maxiter)})
            x = res.x
    return x
