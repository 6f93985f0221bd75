"""Measuring a path against the exact uncertain sets, and the continuous-time peak of a
sampled curve: the numbers that tables, figures and claims quote (beyond the paper).

- :func:`exact_set_distance`: the signed distance from points to an obstacle's exact
  uncertain set (a grid measurement) with a proved lower bound;
- :func:`worst_case_distance`: the smallest such distance along a path, with a bound that
  holds at every instant of a window;
- :func:`refine_peaks`: a sampled curve's largest local maxima refined by a bounded scalar
  search (Brent's method), for the obstacle function's continuous-time maximum
  (:meth:`~ellipse_planner.objective.Objective.continuous_maximum`).

The uncertainty is the obstacle's own model (:mod:`ellipse_planner.uncertainty`): bounds
at each time, and their rates in the Lipschitz bound of :func:`worst_case_distance`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from .checks import check_count, nonneg_number, positive
from .paths import resolve_path
from .safe_sets import safe_set_value
from .scenario_model import check_scenario
from .uncertainty import Bounded

__all__ = ["WorstCase", "exact_set_distance", "refine_peaks", "worst_case_distance"]


def refine_peaks(t, f, value, *, n_peaks=8, xtol=1e-9):
    """The largest of a sampled curve's ``n_peaks`` largest local maxima, each refined by a
    bounded scalar search (Brent's method, to ``xtol`` [s]) of ``value(t)`` between its
    neighbouring samples: ``(f_max, t_max)``.  Not a proof; the number a plot should quote."""
    from scipy.optimize import minimize_scalar

    t, f = np.asarray(t, dtype=float), np.asarray(f, dtype=float)
    inner = np.r_[False, (f[1:-1] >= f[:-2]) & (f[1:-1] >= f[2:]), False]
    inner[0], inner[-1] = f[0] >= f[1], f[-1] >= f[-2]
    peaks = np.flatnonzero(inner)
    peaks = peaks[np.argsort(-f[peaks], kind="stable")][:int(n_peaks)]
    best = (float(f.max()), float(t[int(np.argmax(f))]))
    for i in peaks:
        lo, hi = t[max(i - 1, 0)], t[min(i + 1, t.size - 1)]
        res = minimize_scalar(lambda tk: -value(tk), bounds=(lo, hi), method="bounded",
                              options={"xatol": xtol})
        if -res.fun > best[0]:
            best = (float(-res.fun), float(res.x))
    return best


def exact_set_distance(obstacle, px, py, t, *, n_normals=256, n_rotations=129):
    """Signed distance [length] from points to an obstacle's exact uncertain set, and a bound.

    The exact uncertain set at time ``t`` is the union over ``|phi| <= Theta`` of the ellipse
    rotated by ``theta + phi`` swept over the centre rectangle ``[-h, h] x [-k, k]``: a union
    of convex sets ``C(phi)``.  The signed distance to a convex set is
    ``D(phi) = max_n g_n(phi)``, ``g_n(phi) = n . q - sigma_phi(n)``, over unit normals ``n``,
    with the support function
    ``sigma_phi(n) = sqrt(a^2 (n . e1)^2 + b^2 (n . e2)^2) + h |n_x| + k |n_y|``, and the
    distance to the union is the minimum over ``phi``.  Both are taken on grids:
    ``n_normals`` normals at fixed angles to the nominal axes (so the ellipse part of
    ``sigma`` is one table for every point) and ``n_rotations`` rotations.  Positive outside,
    negative inside (minus the depth in the deepest ``C(phi)``).

    ``distance`` is the grids' value, a measurement.  ``lower_bound`` is a proof, whatever the
    grids: any set of normals can only under-estimate ``D`` (by separation), and between two
    grid rotations ``phi_0, phi_1`` (a step ``s``) each ``g_n`` is at least
    ``min(g_n(phi_0), g_n(phi_1)) - C s^2 / 8``, because ``g_n'' >= -C`` with
    ``C = |a^2 - b^2| / min(a, b)``, the largest curvature of
    ``f(x) = sqrt(a^2 cos^2 x + b^2 sin^2 x) = sqrt(P + Q cos 2x)``
    (``f'' = -2 Q cos 2x / f - Q^2 sin^2 2x / f^3 <= 2 |Q| / min(a, b)``).  So on that step
    ``D >= max_n min(g_n(phi_0), g_n(phi_1)) - C s^2 / 8``; where that is weaker than the
    Lipschitz bound ``(D(phi_0) + D(phi_1) - |a - b| s) / 2`` (``|f'| <= |a - b|``,
    :mod:`ellipse_planner.safe_sets`; a very thin ellipse), the latter is used.  With the
    defaults, for the paper's obstacles, the bound lies typically 3e-7 and at most a few 1e-6
    below the grid value just outside the set (``tests/test_claims.py``).

    Parameters
    ----------
    obstacle : Obstacle
    px, py, t : array_like
        Points [length] and times [s], 1-d, of one length.
    n_normals, n_rotations : int
        Grid sizes, ``>= 4`` and ``>= 2``.

    Returns
    -------
    distance, lower_bound : ndarray
        Each shaped like ``t``.
    """
    if not obstacle.uncertainty.constant:  # the bounds at each time, equal ones at once
        return _changing_bounds(obstacle, px, py, t, n_normals, n_rotations)
    n_normals = check_count("n_normals", n_normals, 4)
    n_rotations = check_count("n_rotations", n_rotations, 2)
    px, py, t = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (px, py, t))
    xc, yc, th = (np.broadcast_to(v, t.shape) for v in obstacle.nominal(t))
    a, b = obstacle.a, obstacle.b
    beta = np.linspace(0.0, 2.0 * np.pi, n_normals, endpoint=False)  # from the major axis
    tb = float(obstacle.theta_bound)
    rot = np.linspace(-tb, tb, n_rotations) if tb > 0 else np.zeros(1)
    # The rotated ellipse's support for every normal and rotation: f(beta - phi), (K, R).
    table = np.sqrt((a * a + b * b) / 2 + (a * a - b * b) / 2 * np.cos(2.0 * (beta[:, None] - rot)))
    step = rot[1] - rot[0] if rot.size > 1 else 0.0
    curvature = abs(a * a - b * b) / min(a, b) if min(a, b) > 0 else np.inf
    distance, lower = np.empty(t.size), np.empty(t.size)
    for c in np.array_split(np.arange(t.size), -(-t.size // 32)):  # memory: 32 x K x R
        ang = th[c, None] + beta                                   # (M, K) world angles
        nx, ny = np.cos(ang), np.sin(ang)
        # g_n(phi): n . q minus the centre rectangle's and the ellipse's support, (M, K, R).
        g = ((px[c] - xc[c])[:, None] * nx + (py[c] - yc[c])[:, None] * ny
             - obstacle.h * np.abs(nx) - obstacle.k * np.abs(ny))[:, :, None] - table
        d = g.max(axis=1)                                          # D(phi) on the grid, (M, R)
        distance[c] = d.min(axis=1)
        if rot.size == 1:
            lower[c] = distance[c]
            continue
        second = np.minimum(g[:, :, 1:], g[:, :, :-1]).max(axis=1) - curvature * step ** 2 / 8
        first = (d[:, 1:] + d[:, :-1] - abs(a - b) * step) / 2
        lower[c] = np.maximum(first, second).min(axis=1)
    return distance, lower


def _changing_bounds(obstacle, px, py, t, n_normals, n_rotations):
    """:func:`exact_set_distance` for a model whose bounds change with time: the points
    grouped by their time's bounds, each group with those bounds held."""
    px, py, t = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=float))
                                      for v in (px, py, t)))
    bounds = np.stack([v.ravel() for v in obstacle.bounds(t.ravel())], axis=1)
    triples, group = np.unique(bounds, axis=0, return_inverse=True)
    distance, lower = np.empty(t.size), np.empty(t.size)
    for g, (h, k, tb) in enumerate(triples):
        sel = np.flatnonzero(group.ravel() == g)
        held = replace(obstacle, uncertainty=Bounded(float(h), float(k), float(tb)))
        distance[sel], lower[sel] = exact_set_distance(
            held, px.ravel()[sel], py.ravel()[sel], t.ravel()[sel], n_normals=n_normals,
            n_rotations=n_rotations)
    return distance.reshape(t.shape), lower.reshape(t.shape)


class WorstCase(NamedTuple):
    """How close a path comes to the exact uncertain sets (:func:`worst_case_distance`)."""

    distance: float      # smallest signed distance measured at one instant [length]
    lower_bound: float   # proved lower bound on the signed distance on all of [t0, horizon]
    t: float             # the time of ``distance`` [s]
    obstacle: str        # and the obstacle's name
    evaluations: int     # instants at which the exact set's distance was evaluated


def worst_case_distance(scenario, x, *, path=None, atol=1e-6, rtol=0.05, n_initial=100,
                        max_evaluations=100_000):
    """The smallest signed distance from a path to any obstacle's exact uncertain set, with a
    lower bound that holds at every instant of ``[t0, horizon]`` (the wait at the goal included).

    That is the worst case over every admissible obstacle motion: negative if some admissible
    ellipse contains the robot at some time.  Per obstacle, let ``G(t)`` be the signed
    distance :func:`exact_set_distance` approximates,
    ``G(t) = min_phi max_n (n . q(t) - sigma(n; theta(t) + phi))`` over ``|phi| <= Theta`` and
    all unit normals ``n``, with ``q = p - c`` the robot relative to the nominal centre.  Each
    term changes at most ``|q'| <= v_robot + v_centre`` through ``q`` and at most
    ``|a - b| omega`` through the rotation (the ellipse part of ``sigma`` has slope at most
    ``|a - b|`` in the angle, :mod:`ellipse_planner.safe_sets`; the centre part does not turn,
    the centre rectangle is along the world axes), and a max or min of functions with one
    Lipschitz constant keeps it, so ``G`` is Lipschitz in time with

        L = v_robot + v_centre + |a - b| omega,

    where ``v_robot`` is the path's ``speed_bound`` (zero while waiting at the goal) and
    ``v_centre``, ``omega`` the obstacle's centre speed and rotation rate bounds, as in
    :mod:`ellipse_planner.certify` (whose box clearance needs the extra rotation term
    ``(R + sqrt(h^2 + k^2)) omega`` because the box turns with the obstacle).

    The proof is interval refinement, as in :func:`~ellipse_planner.certify.certify`: on an
    interval with midpoint ``t_m`` and half-width ``w``, ``G >= lb(t_m) - L w``, where
    ``lb(t_m) <= G(t_m)`` is the larger of the box's ``-min(a_RB - |u|, b_RB - |v|)`` (the box
    contains the set, and that is at most the distance to the box and at least minus the
    depth in it) and, where the box's bound is not enough, :func:`exact_set_distance`'s
    ``lower_bound``.  An interval is closed once its bound is at least ``m - tol``, with ``m``
    the smallest ``lb`` found so far (seeded, per obstacle, at the initial midpoint closest to
    the box) and ``tol = max(atol, rtol |m|)``; the others are halved.  So ``lower_bound``
    lies within ``tol`` below the smallest pointwise bound, which lies below the true minimum
    by :func:`exact_set_distance`'s grid error (a few 1e-7 for the paper's obstacles).

    Parameters
    ----------
    scenario : Scenario
    x : array_like
        Free path parameters ``(n_free,)``.
    path : PathFamily, optional
        Path family (default: the paper's, with the scenario's start and goal).
    atol, rtol : float
        How far [length] ``lower_bound`` may lie below the smallest pointwise bound ``m``:
        ``max(atol, rtol |m|)``; ``atol > 0``, ``rtol >= 0``.  The work grows about as
        ``1 / sqrt(tol)`` near a grazing minimum.
    n_initial : int
        Initial intervals per obstacle on the path, and again on the wait, ``>= 1``.
    max_evaluations : int
        Cap on the instants at which :func:`exact_set_distance` is evaluated, ``>= 1``, never
        exceeded.  When it runs out, the open intervals keep the box's bound: ``lower_bound``
        still holds on all of ``[t0, horizon]``, only further below the minimum than ``tol``.

    Returns
    -------
    WorstCase
        ``distance`` and ``t``: the smallest of :func:`exact_set_distance`'s grid values at
        the instants evaluated, a measurement (``>= lower_bound``); ``lower_bound``: proved on
        all of ``[t0, horizon]``.  With no obstacles both are ``inf``.
    """
    scenario = check_scenario(scenario)
    path = resolve_path(scenario, path)
    atol = positive("atol", atol)
    rtol = nonneg_number("rtol", rtol)
    n_initial = check_count("n_initial", n_initial, 1)
    max_evaluations = check_count("max_evaluations", max_evaluations, 1)
    x = path.check_one(x)[None, :]
    obstacles = scenario.obstacles
    if not obstacles:
        return WorstCase(np.inf, np.inf, float("nan"), "", 0)
    v_path = float(path.speed_bound(x)[0])
    # the rates of bounds that change with time move the centre rectangle's support by at
    # most sqrt(h_rate^2 + k_rate^2) and the rotation interval's ends by theta_bound_rate
    # (the derivation of SafeSet.lipschitz; zero for constant bounds)
    v_obst = np.array([np.hypot(o.x.speed_bound(), o.y.speed_bound())
                       + abs(o.a - o.b) * o.theta.speed_bound()
                       + np.hypot(*o.uncertainty.rates()[:2])
                       + abs(o.a - o.b) * o.uncertainty.rates()[2] for o in obstacles])
    pieces = [(path.t0, path.t_goal, v_path)]
    if scenario.horizon > path.t_goal:
        pieces.append((path.t_goal, float(scenario.horizon), 0.0))
    n_obs = len(obstacles)
    edges = [np.linspace(t0, t1, n_initial + 1) for t0, t1, _ in pieces]
    lo = np.concatenate([np.tile(e[:-1], n_obs) for e in edges])
    hi = np.concatenate([np.tile(e[1:], n_obs) for e in edges])
    v_rob = np.concatenate([np.full(n_initial * n_obs, v) for _, _, v in pieces])
    who = np.concatenate([np.repeat(np.arange(n_obs), n_initial) for _ in pieces])
    best = (np.inf, float("nan"), "")   # smallest measured distance, its time and obstacle
    smallest, lowest, evaluations = np.inf, np.inf, 0  # min of lb; min of the closed bounds
    while lo.size:
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        lip = v_rob + v_obst[who]
        p = path.positions(x, mid)[0]
        lb = np.empty(mid.size)
        order = np.argsort(who, kind="stable")
        groups = np.split(order, np.flatnonzero(np.diff(who[order])) + 1)
        for sel in groups:
            lb[sel] = -safe_set_value(obstacles[who[sel[0]]], p[sel, 0], p[sel, 1], mid[sel])
        if np.isinf(smallest):  # seed the target where each obstacle's box is closest
            need = np.zeros(mid.size, dtype=bool)
            need[[sel[np.argmin(lb[sel])] for sel in groups]] = True
        else:
            need = lb - lip * half < smallest - max(atol, rtol * abs(smallest))
        # Never more exact evaluations than allowed: the box's bound closes what is left.
        if evaluations + need.sum() > max_evaluations:
            lowest = min(lowest, float((lb - lip * half).min()))
            break
        evaluations += int(need.sum())
        for sel in groups:
            sel = sel[need[sel]]
            if sel.size == 0:
                continue
            o = obstacles[who[sel[0]]]
            d, bound = exact_set_distance(o, p[sel, 0], p[sel, 1], mid[sel])
            lb[sel] = np.maximum(lb[sel], bound)
            j = int(np.argmin(d))
            if d[j] < best[0]:
                best = (float(d[j]), float(mid[sel[j]]), o.name)
        if need.any():
            smallest = min(smallest, float(lb[need].min()))
        bound = lb - lip * half
        closed = bound >= smallest - max(atol, rtol * abs(smallest))
        if closed.any():
            lowest = min(lowest, float(bound[closed].min()))
        keep = ~closed
        lo, hi = np.concatenate([lo[keep], mid[keep]]), np.concatenate([mid[keep], hi[keep]])
        v_rob, who = np.tile(v_rob[keep], 2), np.tile(who[keep], 2)
    return WorstCase(best[0], lowest, best[1], best[2], evaluations)
