"""Continuous-time safety of a path against the moving boxes (beyond the paper).

The paper checks the obstacle function only at time samples.  Paths that minimise length
graze the boxes, and between two samples they can cut through a corner.  :func:`certify`
proves a path clear of every box on a whole interval, ``[0, horizon]`` by default (the path to
``t_goal`` and the wait at the goal until the scenario's horizon), or returns the first time
it cannot.

Method: interval refinement with a Lipschitz bound.  For one obstacle the clearance
``g(t)`` (for the box ``max(|u| - a_rb, |v| - b_rb)``, positive outside; ``(u, v)`` the
robot in the box frame) satisfies ``|g'(t)| <= L`` on an interval, with ``L`` from the safe
set's :meth:`~ellipse_planner.safe_sets.SafeSet.lipschitz` (derived there once):

    L = v_robot + v_centre + (R + sqrt(h^2 + k^2)) omega
        + sqrt(h_rate^2 + k_rate^2) + |a - b| theta_bound_rate,

where ``v_robot`` bounds the path's speed (the family's ``speed_bound``; zero while waiting
at the goal), ``v_centre`` and ``omega`` the obstacle's centre speed and rotation rate
(``speed_bound()`` of its trajectories), ``R`` bounds ``|p - c|`` on the interval (its value
at the midpoint plus the relative motion over the half-width), ``h``, ``k`` are the largest
uncertainty bounds on the interval, and the rates are the uncertainty model's
(:mod:`ellipse_planner.uncertainty`; zero for the paper's constant bounds, which leaves the
paper's ``L``).  So on an interval with midpoint ``t_m`` and half-width ``w``,
``g >= g(t_m) - L w``: if that is positive the interval is proved clear; if ``g(t_m) <= 0``
the path is inside the box at ``t_m``; otherwise the interval is halved.  Only intervals
near a box are refined.  The computed positions are within ``e`` [length] of the exact
curve (the family's ``position_error``, ``paths.POSITION_RTOL`` of its scale, checked
against scipy's ``BSpline``) and every clearance here is 1-Lipschitz in the position, so
both tests are made with ``e`` to spare: clear when ``g(t_m) - L w > e``, inside when
``g(t_m) <= -e``.

Safe sets (:mod:`ellipse_planner.safe_sets`): the clearance and the bound come from the
set's ``clearance`` and ``lipschitz`` methods.  For ``"hull"`` and ``"exact"`` the
clearance is minus the safe set's margin function, ``max_i (|n_i . (p - c)| - H_i)`` over
the polygon's half-planes (and a min over the rotation pieces for ``"exact"``); each term
has the same bound ``L``, so the refinement is the same, only ``g`` changes.

Work limit: every round evaluates the clearance once per open interval, and the count of
evaluations never exceeds ``max_evaluations``: when a round has more open intervals than the
work left, only the earliest ones are evaluated, and the earliest one left over is where the
proof stops (reason ``"work limit"``).  A certificate that fails reports its *earliest*
failure with that failure's own reason and time: it says "collision" only where the path is
proved inside a safe set (at ``t_fail``, or just after it across steps of ``min_step`` too
close to the boundary to decide), never where it merely could not prove the path clear.

The repair step every optimiser shares (:func:`certify_best`): rank the final population
by fitness, the members that are collision-free on the samples first, and certify them in
turn; the first that passes is the result.  The sampled screen only orders the candidates:
one that a certificate proves clear is never thrown away for touching the grown sets.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .checks import check_count, nonneg_number, positive, real_array
from .paths import check_window, resolve_path
from .safe_sets import get_safe_set
from .scenario_model import check_scenario

__all__ = ["Certificate", "certify", "certify_best"]


class Certificate(NamedTuple):
    """Result of :func:`certify`.

    Attributes
    ----------
    certified : bool
        True when the path is proved clear of every safe set on the whole window.
    t_fail : float or None
        First time [s] from which the path cannot be proved clear (to within ``min_step``):
        every earlier instant is proved clear.
    reason : str
        Why the proof stops at ``t_fail``: ``"certified"`` (it does not); ``"collision"``
        when the path is proved to be inside ``obstacle``'s safe set at some time and, from
        ``t_fail`` to then, every step of at most ``min_step`` could be proved neither clear
        nor inside (it enters there, within steps that straddle the boundary);
        ``"unresolved"`` when a step of at most ``min_step`` starting at ``t_fail`` could be
        proved neither clear nor inside and no such run of steps leads to a proved collision
        (a path grazing a box); ``"work limit"`` when ``max_evaluations`` ran out with the
        interval starting at ``t_fail`` still open; ``"speed limit"`` when the path's speed
        bound exceeds ``v_max``.
    obstacle : str or None
        Name of the obstacle at ``t_fail``.
    clearance : float
        Proved lower bound on the clearance over the whole interval [length] when certified
        (a guaranteed distance-like margin in box coordinates); the smallest sampled
        clearance otherwise.
    evaluations : int
        Clearance evaluations used, at most ``max_evaluations``.
    speed_bound : float or None
        The path's speed bound [length/s] (the family's ``speed_bound``), when it was
        checked against a speed limit.
    v_max : float or None
        The speed limit [length/s] it was checked against, if any.
    """

    certified: bool
    t_fail: float | None
    obstacle: str | None
    reason: str
    clearance: float
    evaluations: int
    speed_bound: float | None = None
    v_max: float | None = None

    @property
    def message(self):
        """One line for humans: what was proved, or why and where the proof stops."""
        if self.certified:
            return f"certified collision-free (clearance >= {self.clearance:.2g})"
        if self.reason == "speed limit":
            return (f"speed limit: the path's speed bound {self.speed_bound:.4g} exceeds "
                    f"v_max = {self.v_max:.4g} [length/s]")
        where = f"t = {self.t_fail:.4g} s with {self.obstacle}"
        if self.reason == "collision":
            return f"collision at {where}"
        why = "work limit reached" if self.reason == "work limit" else "min_step reached"
        return f"could not prove clearance near {where}, {why}"


def certify(scenario, x, *, path=None, margin=0.0, min_step=1e-9, n_initial=64,
            max_evaluations=2_000_000, safe_set="box", v_max=None, window=None):
    """Prove a path collision-free against the scenario's safe sets on a time window
    (default ``[t0, horizon]``, ``t0`` the family's start, 0 unless started later).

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
        Cap on work (clearance evaluations), ``>= 1``, never exceeded; running out reports
        ``"work limit"`` at the earliest interval left open.  Memory grows with it (about
        200 bytes per evaluation of the largest round, and the safe set's tables for one
        block of :data:`~ellipse_planner.safe_sets.CLEARANCE_BLOCK` points).
    safe_set : str or SafeSet
        Prove the path clear of this safe set (:mod:`ellipse_planner.safe_sets`) instead of
        the paper's box; every registered one contains the exact uncertain set.
    v_max : float, optional
        Speed limit [length/s]: a path whose speed bound (the family's ``speed_bound``, valid
        on the whole interval) exceeds it is not certified (reason ``"speed limit"``).
    window : (float, float), optional
        ``(t0, t1)`` [s], ``t0 < t1``: prove the path clear on this interval, any part of it
        before the family's start (where the robot stands at its start), while it moves, or
        during the wait at its end.  Default ``(path.t0, scenario.horizon)``.

    Returns
    -------
    Certificate
    """
    scenario = check_scenario(scenario)
    path = resolve_path(scenario, path)
    safe_set = get_safe_set(safe_set)
    margin = nonneg_number("margin", margin)
    min_step = positive("min_step", min_step)
    n_initial = check_count("n_initial", n_initial, 1)
    max_evaluations = check_count("max_evaluations", max_evaluations, 1)
    x = path.check_one(x)
    arrival = float(path.arrival_time(x[None, :])[0])
    if not arrival > path.t0:
        raise ValueError(f"x arrives at {arrival!r} s, not after the family's start "
                         f"t0 = {path.t0:g} s")
    v_path = float(path.speed_bound(x[None, :])[0])
    # positions are within tol of the exact curve, and every clearance is 1-Lipschitz in the
    # position: what is proved is a clearance beyond tol (paths.POSITION_RTOL)
    tol = float(path.position_error(x[None, :])[0])
    if not tol >= 0:
        raise ValueError(f"path.position_error(x) must be >= 0 (got {tol!r})")
    v_lim = None if v_max is None else float(positive("v_max", v_max))
    if v_lim is not None and not v_path <= v_lim:
        return Certificate(False, 0.0, None, "speed limit", -np.inf, 0, v_path, v_lim)
    obstacles = scenario.obstacles
    names = [o.name for o in obstacles]
    speeds = np.array([np.hypot(o.x.speed_bound(), o.y.speed_bound()) for o in obstacles])
    # A speed bound that is too small makes the Lipschitz bound too small, and the proof with
    # it (NaN or inf only ever leave intervals unproved).
    if not v_path >= 0:
        raise ValueError(f"path.speed_bound(x) must be >= 0 (got {v_path!r})")
    if not (speeds >= 0).all():
        i = int(np.argmin(speeds >= 0))
        raise ValueError(f"scenario: the speed bound of {names[i]} must be >= 0 "
                         f"(got {speeds[i]!r})")
    if not obstacles:
        return Certificate(True, None, None, "certified", np.inf, 0, v_path, v_lim)
    # The window cut into the wait at the start (before the family's t0), the path to its
    # arrival, then the wait at its end, where the robot is still.  The motion ends at
    # t_goal or at the path's own arrival, whichever is later: a free arrival outside the
    # family's bounds (x[-1] > t_goal) still moves until it arrives (issue 21).
    t_move = max(path.t_goal, arrival)
    w0, w1 = check_window(window, path, scenario.horizon)
    pieces = [(max(lo, w0), min(hi, w1), v) for lo, hi, v in
              ((-np.inf, path.t0, 0.0), (path.t0, t_move, v_path),
               (t_move, np.inf, 0.0)) if max(lo, w0) < min(hi, w1)]
    lo, hi, v_rob, who = [], [], [], []
    room = max_evaluations  # what the first round may evaluate
    for t0, t1, v in pieces:
        if room < 0:  # the first piece alone is more than the first round may evaluate
            break
        # When the first round cannot evaluate every initial interval, only the earliest
        # edges are built (one interval too many, which the round leaves open), so that a
        # huge n_initial costs no memory; these are linspace's own values.
        m = min(n_initial, room // len(obstacles) + 1)
        if m == n_initial:
            edges = np.linspace(t0, t1, n_initial + 1)
        else:
            edges = np.arange(m + 1) * ((t1 - t0) / n_initial) + t0
        room -= m * len(obstacles)
        lo.append(np.tile(edges[:-1], len(obstacles)))
        hi.append(np.tile(edges[1:], len(obstacles)))
        v_rob.append(np.full(m * len(obstacles), v))
        who.append(np.repeat(np.arange(len(obstacles)), m))
    lo, hi, v_rob, who = (np.concatenate(a) for a in (lo, hi, v_rob, who))
    evaluations, worst, lowest_bound = 0, np.inf, np.inf
    first = (np.inf, -1, "certified")  # earliest failure: (time, obstacle index, reason)
    t_inside = np.full(len(obstacles), np.inf)  # earliest time proved inside, per obstacle
    undecided = []  # the steps of at most min_step proved neither clear nor inside
    while lo.size:
        budget = max_evaluations - evaluations
        if lo.size > budget:
            # Out of work: evaluate only the earliest open intervals (in time, ties in the
            # usual order); the earliest one left over is where the proof stops.
            order = np.argsort(lo, kind="stable")
            j = order[budget]
            if lo[j] < first[0]:
                first = (float(lo[j]), int(who[j]), "work limit")
            keep = np.sort(order[:budget])
            lo, hi, v_rob, who = lo[keep], hi[keep], v_rob[keep], who[keep]
            if not lo.size:
                break
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        p = path.positions(x[None, :], mid)[0]
        g, lip = np.empty(mid.size), np.empty(mid.size)
        v_rel = v_rob + speeds[who]
        # The open intervals grouped by obstacle (each group in increasing index order, as a
        # boolean mask would give it), in one sort rather than one pass per obstacle.
        order = np.argsort(who, kind="stable")
        for sel in np.split(order, np.flatnonzero(np.diff(who[order])) + 1):
            i = who[sel[0]]
            g[sel], dist = safe_set.clearance(obstacles[i], p[sel], mid[sel], margin)
            # |p - c| on the interval: its value at the midpoint plus the relative motion.
            radius = dist + v_rel[sel] * half[sel]
            lip[sel] = safe_set.lipschitz(obstacles[i], v_rel[sel], radius, mid[sel],
                                          half[sel])
        evaluations += mid.size
        worst = min(worst, float(g.min()))
        bound = g - lip * half - tol
        clear = bound > 0.0
        if clear.any():
            lowest_bound = min(lowest_bound, float(bound[clear].min()))
        hit = g <= -tol
        np.minimum.at(t_inside, who[hit], mid[hit])
        stuck = ~hit & ~clear & (2.0 * half <= min_step)
        undecided.append((lo[stuck], hi[stuck], who[stuck]))
        for mask, reason, times in ((hit, "collision", mid), (stuck, "unresolved", lo)):
            if mask.any():
                j = int(np.argmin(np.where(mask, times, np.inf)))
                if times[j] < first[0]:
                    first = (float(times[j]), int(who[j]), reason)
        # Refine what is neither cleared nor too small, and only before the earliest failure;
        # of an interval whose midpoint collides, only the left half can hold an earlier one.
        split = ~clear & (2.0 * half > min_step) & (lo < first[0])
        left = split
        right = split & ~hit
        lo = np.concatenate([lo[left], mid[right]])
        hi = np.concatenate([mid[left], hi[right]])
        v_rob = np.concatenate([v_rob[left], v_rob[right]])
        who = np.concatenate([who[left], who[right]])
    if first[1] >= 0:
        t_fail, i, reason = first
        if reason == "unresolved" and _enters(t_fail, t_inside[i], i, undecided, min_step):
            reason = "collision"
        return Certificate(False, t_fail, names[i], reason, worst, evaluations, v_path, v_lim)
    clearance = lowest_bound if np.isfinite(lowest_bound) else np.inf
    return Certificate(True, None, None, "certified", clearance, evaluations, v_path, v_lim)


def _enters(t_fail, t_inside, i, undecided, min_step):
    """Whether obstacle ``i``'s undecided steps run without a gap from ``t_fail`` to where the
    path is proved inside (at ``t_inside``): the path enters the set there.

    Where a path enters a set slowly, the clearance stays below what the Lipschitz bound can
    prove over several steps of ``min_step`` before the first midpoint inside; those steps
    share their ends (they all come from halving), so a run of them is found by a running
    maximum of their right ends.
    """
    if not np.isfinite(t_inside):
        return False
    lo = np.concatenate([s[0][s[2] == i] for s in undecided])
    hi = np.concatenate([s[1][s[2] == i] for s in undecided])
    order = np.argsort(lo, kind="stable")
    lo, reach = lo[order], np.maximum.accumulate(hi[order])
    gap = np.flatnonzero(lo[1:] > reach[:-1])
    end = reach[gap[0]] if gap.size else reach[-1]
    # The step whose midpoint is inside starts at most min_step / 2 before it.
    return end >= t_inside - min_step


def certify_best(scenario, candidates, candidate_fun, objective, *, n_certify=10, v_max=None,
                 sampled_safe_only=True):
    """The repair step: the best candidate that :func:`certify` proves safe.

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
        How many candidates to try at most.
    v_max : float, optional
        Speed limit passed to :func:`certify`.
    sampled_safe_only : bool
        Try the candidates with no sample inside the objective's (grown) sets first, the cheap
        screen for a population, then the others, each group in order of fitness; ``False``
        tries every candidate in order of fitness alone.  The screen never vetoes: a
        candidate that touches the grown sets can still be proved clear of the true ones,
        and a certificate is what counts.

    Returns
    -------
    (ndarray, Certificate) or (None, None)
        The first certified candidate and its certificate, or ``(None, None)``.

    Notes
    -----
    Near-ties in fitness are broken by the candidates' order, not by rounding: fitness values
    within ``1e-12`` (relative) count as equal, so two machines whose last bits differ try
    the same candidate first.
    """
    scenario = check_scenario(scenario)
    n_certify = check_count("n_certify", n_certify, 1)
    candidates = objective.path.check_x(candidates)
    candidate_fun = real_array("candidate_fun", candidate_fun)
    if candidate_fun.shape != candidates.shape[:1]:
        raise ValueError(f"candidate_fun must have shape {candidates.shape[:1]}, one fitness "
                         f"per candidate (got {candidate_fun.shape})")
    scale = max(1.0, float(np.max(np.abs(candidate_fun[np.isfinite(candidate_fun)]),
                                      initial=0.0)))
    key = np.round(candidate_fun / (1e-12 * scale))  # equal within the tolerance: same key
    order = np.argsort(key, kind="stable")
    pop = candidates[order]
    if sampled_safe_only:
        # The screen orders, it never vetoes: sampled-safe candidates first, then the others
        # (a candidate touching the grown sets can still be proved clear of the true ones).
        pop = pop[np.argsort(objective.collisions(pop) > 0, kind="stable")]
    _, first = np.unique(pop, axis=0, return_index=True)
    for cand in pop[np.sort(first)][:n_certify]:
        c = certify(scenario, cand, path=objective.path, safe_set=objective.safe_set,
                    window=(objective.path.t0, getattr(objective, "t_end", scenario.horizon)),
                    v_max=v_max)
        if c.certified:
            return cand, c
    return None, None
