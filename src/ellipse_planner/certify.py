"""Continuous-time safety of a path against the moving boxes (beyond the paper).

The paper checks the obstacle function only at time samples.  Paths that minimise length
graze the boxes, and between two samples they can cut through a corner.  :func:`certify`
proves a path clear of every box on the whole interval ``[0, horizon]`` (the path to
``t_goal`` and the wait at the goal until the scenario's horizon), or returns the first time
it cannot.

Method: interval refinement with a Lipschitz bound.  For one obstacle the clearance
``g(t) = max(|u| - a_rb, |v| - b_rb)`` (positive outside the box; ``(u, v)`` the robot in
the box frame) satisfies ``|g'(t)| <= L`` with

    L = v_robot + v_centre + (R + sqrt(h^2 + k^2)) * omega,

because ``u' = (p' - c') . e + (p - c) . e' theta'`` with ``|e'| = 1`` (so
``|u'| <= |p' - c'| + |p - c| omega``), and ``a_rb = h|cos theta| + k|sin theta| + const``
changes at most ``sqrt(h^2 + k^2) omega``. ``v_robot`` bounds the path's speed (the family's
``speed_bound``; zero while waiting at the goal), ``v_centre`` and ``omega`` the obstacle's
centre speed and rotation rate (``speed_bound()`` of its trajectories), and ``R`` bounds
``|p - c|`` on the interval (its value at the midpoint plus the relative motion over the
half-width).  So on an interval with midpoint ``t_m`` and half-width ``w``,
``g >= g(t_m) - L w``: if that is positive the interval is proved clear; if ``g(t_m) <= 0``
the path is inside the box at ``t_m``; otherwise the interval is halved.  Only intervals
near a box are refined.

Safe sets (:mod:`ellipse_planner.safe_sets`): the clearance and the bound come from the
set's ``clearance`` and ``lipschitz`` methods.  For ``"hull"`` and ``"exact"`` the
clearance is minus the safe set's margin function, ``max_i (|n_i . (p - c)| - H_i)`` over
the polygon's half-planes (and a min over the rotation pieces for ``"exact"``).  Each term
has the same bound ``L``: ``n_i`` is a unit normal rotating with ``theta``, so
``|d/dt n_i . (p - c)| <= |p' - c'| + |p - c| omega``, and ``H_i = const + h |cos(theta +
alpha_i)| + k |sin(theta + alpha_i)|`` changes at most ``sqrt(h^2 + k^2) omega``; a max or
min of functions with one Lipschitz constant keeps it.  So the refinement is the same, only
``g`` changes.

The repair step every optimiser shares (:func:`certify_best`): rank the final population
by fitness, keep the members that are collision-free on the samples, and certify them in
turn; the first that passes is the result.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .checks import check_count, nonneg, positive
from .paths import resolve_path
from .safe_sets import get_safe_set

__all__ = ["Certificate", "certify", "certify_best"]


class Certificate(NamedTuple):
    """Result of :func:`certify`.

    Attributes
    ----------
    certified : bool
        True when the path is proved clear of every safe set on ``[0, horizon]``.
    t_fail : float or None
        First time [s] from which the path cannot be proved clear (to within ``min_step``):
        every earlier instant is proved clear.
    reason : str
        ``"certified"``; ``"collision"`` when the path is proved to be inside a safe set at
        some time (it enters at about ``t_fail``); ``"unresolved"`` when no time was proved
        inside but the clearance could not be proved positive (a path grazing a box);
        ``"speed limit"`` when the path's speed bound exceeds ``v_max``.
    obstacle : str or None
        Name of the obstacle at ``t_fail``.
    clearance : float
        Proved lower bound on the clearance over the whole interval [length] when certified
        (a guaranteed distance-like margin in box coordinates); the smallest sampled
        clearance otherwise.
    evaluations : int
        Clearance evaluations used.
    """

    certified: bool
    t_fail: float | None
    obstacle: str | None
    reason: str
    clearance: float
    evaluations: int


def certify(scenario, x, *, path=None, margin=0.0, min_step=1e-9, n_initial=64,
            max_evaluations=2_000_000, safe_set="box", v_max=None):
    """Prove a path collision-free against the scenario's safe sets on ``[0, horizon]``.

    Parameters
    ----------
    scenario : Scenario
    x : array_like
        Free path parameters ``(n_free,)`` (the paper's ``[X1, X2, X3, Y1, Y2, Y3]``).
    path : PathFamily, optional
        Path family (default: the paper's, with the scenario's start and goal).
    margin : float
        Extra half-width on every box [length], ``>= 0``; certify with ``margin > 0`` to
        prove a clearance of at least ``margin``.
    min_step : float
        Smallest interval [s] refined before giving up ("unresolved"), ``> 0``.
    n_initial : int
        Initial intervals per obstacle on the path, and again on the wait, ``>= 1``.
    max_evaluations : int
        Cap on work, ``>= 1``; exceeding it reports "unresolved" at the earliest open
        interval.
    safe_set : str or SafeSet
        Prove the path clear of this safe set (:mod:`ellipse_planner.safe_sets`) instead of
        the paper's box; every registered one contains the exact uncertain set.
    v_max : float, optional
        Speed limit [length/s]: a path whose speed bound (the family's ``speed_bound``, valid
        on the whole interval) exceeds it is not certified (reason ``"speed limit"``).

    Returns
    -------
    Certificate
    """
    path = resolve_path(scenario, path)
    safe_set = get_safe_set(safe_set)
    margin = float(nonneg("margin", margin))
    min_step = positive("min_step", min_step)
    n_initial = check_count("n_initial", n_initial, 1)
    max_evaluations = check_count("max_evaluations", max_evaluations, 1)
    x = path.check_x(x)
    if x.shape[0] != 1:
        raise ValueError(f"x must be one path of shape ({path.n_free},) (got {x.shape})")
    x = x[0]
    v_path = float(path.speed_bound(x[None, :])[0])
    if v_max is not None and not v_path <= positive("v_max", v_max):
        return Certificate(False, 0.0, None, "speed limit", -np.inf, 0)
    obstacles = scenario.obstacles
    speeds = np.array([np.hypot(o.x.speed_bound(), o.y.speed_bound()) for o in obstacles])
    # The path to t_goal, then (if the horizon is later) the wait at the goal, where the
    # robot is still.
    pieces = [(0.0, path.t_goal, v_path)]
    if scenario.horizon > path.t_goal:
        pieces.append((path.t_goal, float(scenario.horizon), 0.0))
    lo, hi, v_rob, who = [], [], [], []
    for t0, t1, v in pieces:
        edges = np.linspace(t0, t1, n_initial + 1)
        lo.append(np.tile(edges[:-1], len(obstacles)))
        hi.append(np.tile(edges[1:], len(obstacles)))
        v_rob.append(np.full(n_initial * len(obstacles), v))
        who.append(np.repeat(np.arange(len(obstacles)), n_initial))
    lo, hi, v_rob, who = (np.concatenate(a) for a in (lo, hi, v_rob, who))
    evaluations, worst, lowest_bound = 0, np.inf, np.inf
    first = (np.inf, None, "certified")  # earliest failure: (time, obstacle, reason)
    collided = False
    while lo.size:
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        p = path.positions(x[None, :], mid)[0]
        g, lip = np.empty(mid.size), np.empty(mid.size)
        v_rel = v_rob + speeds[who]
        for i in np.unique(who):
            sel = who == i
            g[sel], dist = safe_set.clearance(obstacles[i], p[sel], mid[sel], margin)
            # |p - c| on the interval: its value at the midpoint plus the relative motion.
            radius = dist + v_rel[sel] * half[sel]
            lip[sel] = safe_set.lipschitz(obstacles[i], v_rel[sel], radius)
        evaluations += mid.size
        worst = min(worst, float(g.min()))
        bound = g - lip * half
        clear = bound > 0.0
        if clear.any():
            lowest_bound = min(lowest_bound, float(bound[clear].min()))
        hit = g <= 0.0
        collided |= bool(hit.any())
        for mask, reason, times in ((hit, "collision", mid),
                                    (~hit & ~clear & (2.0 * half <= min_step), "unresolved", lo)):
            if mask.any():
                j = int(np.argmin(np.where(mask, times, np.inf)))
                if times[j] < first[0]:
                    first = (float(times[j]), obstacles[who[j]].name, reason)
        if evaluations > max_evaluations:
            open_ = ~clear & (lo < first[0])
            if open_.any():
                j = int(np.argmin(np.where(open_, lo, np.inf)))
                first = (float(lo[j]), obstacles[who[j]].name, "unresolved")
            break
        # Refine what is neither cleared nor too small, and only before the earliest failure;
        # of an interval whose midpoint collides, only the left half can hold an earlier one.
        split = ~clear & (2.0 * half > min_step) & (lo < first[0])
        left = split
        right = split & ~hit
        lo = np.concatenate([lo[left], mid[right]])
        hi = np.concatenate([mid[left], hi[right]])
        v_rob = np.concatenate([v_rob[left], v_rob[right]])
        who = np.concatenate([who[left], who[right]])
    if first[1] is not None:
        reason = "collision" if collided else first[2]
        return Certificate(False, first[0], first[1], reason, worst, evaluations)
    clearance = lowest_bound if np.isfinite(lowest_bound) else np.inf
    return Certificate(True, None, None, "certified", clearance, evaluations)


def certify_best(scenario, candidates, candidate_fun, objective, *, n_certify=10, v_max=None):
    """The repair step: the best sampled-safe candidate that :func:`certify` proves safe.

    Parameters
    ----------
    scenario : Scenario
    candidates : ndarray (P, n_free)
        A final population (or a single point as ``(1, n_free)``).
    candidate_fun : ndarray (P,)
        Their fitness; candidates are tried in increasing order (stable), duplicates once.
    objective : Objective
        The optimised objective: its ``collisions`` picks the sampled-safe candidates, its
        ``path`` and ``safe_set`` are what is certified (with no margin).
    n_certify : int
        How many sampled-safe candidates to try at most.
    v_max : float, optional
        Speed limit passed to :func:`certify`.

    Returns
    -------
    (ndarray, Certificate) or (None, None)
        The first certified candidate and its certificate, or ``(None, None)``.
    """
    n_certify = check_count("n_certify", n_certify, 1)
    candidates = objective.path.check_x(candidates)
    order = np.argsort(np.asarray(candidate_fun, dtype=float), kind="stable")
    pop = candidates[order]
    safe = pop[objective.collisions(pop) == 0]
    _, first = np.unique(safe, axis=0, return_index=True)
    for cand in safe[np.sort(first)][:n_certify]:
        c = certify(scenario, cand, path=objective.path, safe_set=objective.safe_set,
                    v_max=v_max)
        if c.certified:
            return cand, c
    return None, None
