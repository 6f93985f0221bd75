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
   locally: a smooth penalty on the sampled safe sets (grown by the objective's margin, plus
   ``delta``) and on the speed bound above ``v_max``, minimised by a damped Newton method
   to a gradient tolerance.

Neither step proves anything: the planner certifies the result
(:func:`~ellipse_planner.certify.certify`) and checks its speed bound, and falls back on the
minimizer when the seed does not certify.

What is guaranteed across machines: the lattice uses element-wise arithmetic and comparisons
only, and the fit
and the refinement compute every product in a fixed order
(:mod:`~ellipse_planner.fixed_order`) with no BLAS or LAPACK call, so the refined
parameters are the same **bit for bit** under every OpenBLAS kernel and numpy SIMD level
(``tests/test_blas_kernels.py`` checks Prescott, Sandybridge, Haswell and SkylakeX, and numpy
without its AVX2 and AVX-512 paths).  The refinement also converges: each run stops at a
stated gradient tolerance, not at an iteration cap, so a start that differs in its last bits
lands at the same local minimum to far more digits than are printed, unless it sits on the
ridge between two of the sampled penalty's shallow minima.
"""

from __future__ import annotations

import warnings

import numpy as np

from .checks import positive
from .fixed_order import cholesky_solve, dot, matmul, matvec
from .safe_sets import BoxSet

__all__ = ["fit_to_samples", "refine", "space_time_seed"]

#: [length / unit s]: smooths the speed ``|dp/ds|`` at each node of the length's quadrature
#: (:meth:`~ellipse_planner.paths.BSplinePath.length_and_gradient`), so a path that waits
#: stays smooth.  It lowers the length by less than 2e-4 [length], by that much nearly
#: uniformly where the path moves (which does not move the minimum: the rest varies by about
#: ``eps^2 / 2 |dp/ds|``, 1e-8).  The value is what 1e-7 [length] per segment of the 2049-point
#: polyline that the quadrature replaced amounted to (2048 segments per unit s): 1e-7 per unit
#: s would leave a stand-still's kink nearly sharp, and a collapsed segment of a linear path
#: then holds the refinement (one of notebook 06's plans came out 1.906 instead of 1.452).
LENGTH_SMOOTHING = 2e-4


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
           max_iter=500):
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
    weight's run stops when every free component of the gradient is at most ``gtol`` (or
    when no step changes ``x`` any more, at the rounding floor); the weights before it only
    bring the start near its minimum, to a gradient of 1e-3.  The sampled penalty has shallow local
    minima about a sample's travel apart (``|v| dt``), so a start a rounding error away can in
    principle settle in a neighbouring one; what makes the result the same on every machine
    is that every product on this path is computed in a fixed order
    (:mod:`~ellipse_planner.fixed_order`), not by BLAS or LAPACK: **the refined parameters are
    the same bit for bit under every OpenBLAS kernel and numpy SIMD level.**

    Returns
    -------
    ndarray
        The refined parameters (inside the family's bounds).

    Warns
    -----
    RuntimeWarning
        When a weight's run has not converged after ``max_iter`` iterations (a safeguard that
        should not trigger; a convergent run takes tens to a couple of hundred).
    """
    path, obj = objective.path, objective
    lo, hi = np.asarray(path.bounds(obj.scenario.domain), dtype=float).T
    t, dt = obj.t, obj.dt
    grid, safe_set = obj.grid, obj.safe_set
    n_obs = len(obj.scenario.obstacles)
    every = np.arange(t.size)
    boxed = isinstance(safe_set, BoxSet)  # the hull and the exact set are boxes' subclasses
    c2 = path.derivative_factors() ** 2 if v_max is not None else None
    # d diff_i / d P_j for the inner points (x or y alike): diff_i = P_{i+1} - P_i
    incidence = np.eye(path.n_control - 1, path.n_control, 1)[:, 1:-1] \
        - np.eye(path.n_control - 1, path.n_control)[:, 1:-1]
    m = path.n_control - 2
    nvar = 2 * m + int(path.free_arrival)

    def evaluate(x, w, hessian):
        """Value, gradient ``(nvar,)`` and (with ``hessian``) Gauss-Newton Hessian."""
        pts = path.control_polygon(x)[0]
        T = x[-1] if path.free_arrival else path.t_goal
        grad = np.zeros(nvar)
        hess = np.zeros((nvar, nvar)) if hessian else None
        if obj.cost == "time":
            value = T
            grad[-1] += 1.0
        else:
            out = path.length_and_gradient(pts, hessian=hessian, smoothing=LENGTH_SMOOTHING)
            value = out[0]
            grad[:2 * m] += out[1][1:-1].T.ravel()
            if hessian:
                hess[:2 * m, :2 * m] += out[2][1:-1, :, 1:-1, :].transpose(1, 0, 3, 2).reshape(
                    2 * m, 2 * m)
        if n_obs:
            s = np.minimum(t / T, 1.0)
            basis = path.basis_at(s)  # (n, N)
            pos = matmul(basis, pts)
            u, v = grid.body(pos[None, :, 0], pos[None, :, 1], slice(None), every)  # (O, n)
            # Only (obstacle, sample) pairs inside the grown box can have a penalty when the
            # set lies in the box (the box, the hull and the exact set do); the others are 0.
            if boxed:
                near = ((np.abs(u) < grid.half_u[:, :t.size] + delta)
                        & (np.abs(v) < grid.half_v[:, :t.size] + delta))
            else:
                near = np.ones(u.shape, dtype=bool)
            oi, tj = np.nonzero(near)  # row-major: a fixed order
            pen, du, dv = safe_set.penalty(grid, u[near], v[near], oi, tj, delta)
            c, sn = grid.cos[oi, tj], grid.sin[oi, tj]
            gw = np.stack([du * c - dv * sn, du * sn + dv * c], axis=-1)  # world (pairs, 2)
            value += w * dt * float(np.add.reduce(pen))
            # Jacobian of each pair's position: basis row per control point, dp/dT for T.
            jac = np.zeros((tj.size, 2, nvar))
            bj = basis[tj, 1:-1]
            jac[:, 0, :m], jac[:, 1, m:2 * m] = bj, bj
            if path.free_arrival:
                moving = t[tj] < T
                vel = matmul(path.basis_derivative_at(s[tj]), pts)  # dp/ds (pairs, 2)
                jac[:, :, -1] = np.where(moving, -t[tj] / (T * T), 0.0)[:, None] * vel
            rows = gw[:, :, None] * jac  # (pairs, 2, nvar): dP/dx = sum over the 2 axes
            dpen = rows[:, 0] + rows[:, 1]
            grad += (w * dt) * np.add.reduce(np.ascontiguousarray(dpen.T), axis=-1)
            if hessian and tj.size:
                keep = pen > 0
                r = dpen[keep] / np.sqrt(2.0 * pen[keep])[:, None]
                hess += (w * dt) * matmul(np.ascontiguousarray(r.T), r)
        if v_max is not None:
            diff = np.diff(pts, axis=0)  # (n - 1, 2)
            q2 = c2 * (diff[:, 0] * diff[:, 0] + diff[:, 1] * diff[:, 1]) / (T * T)
            over = np.maximum(q2 - v_max * v_max, 0.0)
            value += w * dot(over, over)
            # d q2 / d x: through the differences (incidence), and -2 q2 / T for T
            dq = np.zeros((q2.size, nvar))
            for a in range(2):
                dq[:, a * m:(a + 1) * m] = (2.0 * c2 * diff[:, a] / (T * T))[:, None] * incidence
            if path.free_arrival:
                dq[:, -1] = -2.0 * q2 / T
            grad += matvec(np.ascontiguousarray(dq.T), 2.0 * w * over)
            if hessian:
                r = dq[over > 0] * np.sqrt(2.0 * w)
                hess += matmul(np.ascontiguousarray(r.T), r)
        return value, grad, hess

    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    for i, w in enumerate(weights):
        # the weights before the last only bring the start near the last one's minimum
        tol = gtol if i == len(weights) - 1 else max(gtol, 1e-3)
        x = _newton(lambda z, h, w=w: evaluate(z, w, h), x, lo, hi, gtol=tol,
                    max_iter=max_iter)
    return x


def _newton(fun, x, lo, hi, *, gtol, max_iter):
    """Minimise ``fun(x, hessian)`` on the box ``[lo, hi]`` from ``x`` (:func:`refine`).

    Each iteration solves ``(H_FF + lam D) d = -g_F`` on the free variables ``F`` (those not on
    a bound that the gradient pushes against), ``D`` the Hessian's diagonal (plus a floor),
    projects ``x + d`` on the box and accepts it when the function decreases; ``lam`` shrinks
    after a success and grows tenfold after a failure.  Stops when every free gradient
    component is at most ``gtol``, or when ``lam`` has grown so far that the step is below
    rounding (the function is then flat to rounding near ``x``).  Fixed-order arithmetic
    throughout (:func:`~ellipse_planner.fixed_order.cholesky_solve`).
    """
    f, g, H = fun(x, True)
    lam = 1e-3
    for _ in range(max_iter):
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
                lam = max(lam / 3.0, 1e-12)
                break
            lam *= 10.0
        x = xn
        f, g, H = fun(x, True)
    warnings.warn(f"refine: no convergence to gtol = {gtol:g} in {max_iter} iterations; the "
                  f"path is returned as it is (the planner certifies it either way)",
                  RuntimeWarning, stacklevel=3)
    return x
