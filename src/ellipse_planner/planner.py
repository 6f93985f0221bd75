"""``plan()``: the paper's objective, the MATLAB-faithful GA and continuous-time certification.

Paper §4: minimise ``PL + CF + ||[X, Y]||`` over the six free spline coefficients in
``[0, 1)`` with a GA of population 40.  The paper checks the result only at time samples;
here ``success`` means the returned path is *certified* collision-free on the whole
``[0, horizon]``, the wait at the goal included (:func:`~ellipse_planner.certify.certify`).

Three doors, each with a default that is the paper's: ``path=`` a path family
(:mod:`ellipse_planner.paths`), ``safe_set=`` what the path avoids
(:mod:`ellipse_planner.safe_sets`), ``minimizer=`` the optimiser
(:mod:`ellipse_planner.minimizers`; the MATLAB-faithful GA by default).

How certification is reached (mode ``"certified"``, the default):

1. The minimizer (the GA by default) minimises the paper's fitness against the boxes grown
   by a small ``margin`` (default ``0.004``). Between two samples ``dt`` apart the clearance
   changes by at most ``L dt / 2`` (see :mod:`ellipse_planner.certify`); for the paper's
   obstacles near a box ``L`` is about 1 length/s, so a margin of 0.004 > 0.005 * 0.8 makes
   most sampled-safe solutions provably safe while costing little length.
2. The final population is ranked by fitness, the members that are collision-free on the
   samples first (the screen orders, it never vetoes); they are certified in turn against
   the true (un-grown) boxes, and the first that passes is returned
   (:func:`~ellipse_planner.certify.certify_best`, the one repair step of every minimizer;
   one without a population has its ``x`` certified).  This costs a few milliseconds.
3. If none passes, the minimizer is run again with the margin doubled (``max_attempts``
   runs in all; ``margin`` in the result is the last one used).
   If still none passes, ``success`` is False and the message says so: never a silent success
   with collisions.

The smooth families (a :class:`~ellipse_planner.paths.BSplinePath` minimising length or
time) first run the lattice seed stage instead (``strategy`` below, :data:`STRATEGIES`);
the minimizer is their budgeted fallback.  :class:`Problem` resolves the names once;
``plan`` runs the chosen strategy per start and keeps the best certified result.

Mode ``"paper"`` runs the minimizer on the paper's objective exactly (no margin, no repair) and
reports whether the sampled check passed (``sample_collision_free``) next to whether the path
is certified; ``success`` still requires certification.  Notebook 03 uses it to count how
often the paper's sampled check lets a collision through.

``fun`` is the fitness of ``x`` for the plan's cost (no margin) on the ``dt`` grid: the
paper's objective for the paper's family, the length (or the arrival time) plus CF for the
smooth families unless another cost is asked for.

Safe sets (beyond the paper): ``safe_set="hull"`` or ``"exact"`` (or any registered set)
plans and certifies against a tighter outer approximation of the exact uncertain set
(:mod:`ellipse_planner.safe_sets`) instead of the box; ``fun``, ``collisions`` and
``max_obstacle_function`` are then the paper's formulas with "inside" meaning inside that
set. Every safe set contains every admissible ellipse, so a certified path is safe against
the true obstacles either way.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import OptimizeResult

from . import ga
from .certify import certify, certify_best
from .checks import check_count, check_rng, nonneg_number, pair, positive, real_array
from .minimizers import get_minimizer, result_population
from .objective import Objective
from .paths import resolve_path
from .refine import (
    EARLY_CHECK,
    LAST_CHECK,
    detour_seed,
    fit_to_samples,
    lattice_spacing,
    line_seed,
    refine,
    space_time_seed,
)
from .safe_sets import get_safe_set
from .scenario_model import check_scenario

__all__ = ["DEFAULT_MARGIN", "MODES", "STRATEGIES", "Problem", "plan"]

_UNSET = object()  # plan's deprecated ``seed`` keyword, when not given

DEFAULT_MARGIN = 0.004  # [length] box growth used while optimising (mode "certified")
REFINE_MARGIN = 0.003   # [length] the same for the refined smooth families (tight paths)
MODES = ("certified", "paper")
N_REFINE = 3  # best distinct population members refined locally (smooth families)
LATTICE_SPEED = 0.9  # the lattice moves at most this share of v_max: the fit lands inside
LATTICE_JITTER = 0.2  # +-20 % on the lattice's spacing and step, drawn from the rng
#: The seed stage's lattice routes, tried in turn (``plan``'s docstring): a label, the time
#: cost [length/s], the clearance beyond the margin [lattice spacings], whether the route
#: must avoid the first route found (another side of an obstacle, or another timing), the
#: lattice's spacing and step as a share of the default, and its top speed as a share of
#: v_max (below 1 the fit lands inside the speed limit).  The first is the shortest lattice
#: route at full speed, which is what the paper's scene is tuned on.
#: ``"fine"`` halves the spacing and the step: gaps narrower than the lattice's clearance open.
#: "fine" comes last: its lattice has four times the nodes and twice the layers of the others,
#: and in the gallery's crowd of 200 "another route" certified on 5 seeds of 10 where "fine"
#: certified on 3.  "another route" comes before "wide berth": it shares the first lattice's
#: free nodes (:func:`~ellipse_planner.refine.space_time_seed`'s ``free_cache``), where the
#: wide berth's lattice tests every node again at four times the clearance, and in that crowd
#: it held no route on any seed that reached it (0.24 s each).
SEED_ROUTES = (("shortest", 0.0, 0.5, False, 1.0, 1.0),
               ("brisk", 1e-2, 0.5, False, 1.0, LATTICE_SPEED),
               ("another route", 1e-2, 0.5, True, 1.0, LATTICE_SPEED),
               ("wide berth", 1e-2, 2.0, False, 1.0, LATTICE_SPEED),
               ("fine", 1e-2, 0.5, False, 0.5, LATTICE_SPEED))
#: The direct route, tried first when the cost is the length: the straight segment, timed
#: (:func:`~ellipse_planner.refine.line_seed`); no path is shorter.  A label, the clearance
#: beyond the margin [its spacings], its spacing as a share of the lattice's, its top speed
#: as a share of v_max.  ``None`` skips it.
DIRECT_ROUTE = ("direct", 0.5, 0.5, LATTICE_SPEED)
#: The near-direct detours, tried after the direct route (the length only): the segment bent
#: at one waypoint, the shortest bend that some timing keeps off the sets, its timing
#: straightened (:func:`~ellipse_planner.refine.detour_seed`).  The same fields as
#: :data:`DIRECT_ROUTE`.  Its top speed is 0.6 v_max: the robot often creeps while a crowd
#: passes and then crosses, and a smooth path can follow a crossing at 0.6 v_max but not a
#: dash at full speed after a creep (the fit's speed bound then overshoots the limit, and
#: the refinement trades the route for another); in the gallery's crowd of 50 every seed's
#: detour certified at 0.6, at 0.9 two of ten went astray.  ``None`` skips it.
DETOUR_ROUTE = ("detour", 0.5, 0.5, 0.6)
SEED_MAX_ITER = 200  # Newton iterations per weight for a seed route (the planner certifies)
SEED_WARM_ITER = 200  # (the weights before the last only bring the start near: no warning)
MAX_REFINE_ITERATIONS = 100_000  # plan's refine_iterations: a cap, not a way to hang
N_SEED_CERTIFIED = 1  # the seed stage stops after this many certified routes (the cheapest wins)
MARGIN_BUMPS = 2  # a refined route that does not certify is refined again at 2x, 4x margin
#: [s] A route whose path, after the refinement's first weight, still has samples inside the
#: sets themselves (not the margin) for this long in all is given up there: the last weight
#: never pulled such a route out in the gallery's runs (crowds of 50 and 200 and the narrow
#: gap, 10 seeds each, every route tried: of 18 routes inside for 0.08 s or more none
#: certified; of 28 inside for 0.01-0.07 s, 11 did).  The next route is tried at once.
ABANDON_INSIDE = 0.075
#: [s] The same test :data:`~ellipse_planner.refine.EARLY_CHECK` steps into the first weight's
#: run, at twice the time: in the gallery's runs (crowds of 50 and 200 and the narrow gap, 10
#: seeds each, 45 routes) every route that certified had at most 0.08 s of samples inside by
#: then, and the 7 routes with 0.16 s or more had none certify (one of them, in the narrow gap,
#: went on for 400 iterations first).  The next route is tried at once.  It is a heuristic,
#: not a proof: on notebook 06's panel grid (the paper's scene) the shortest route of order 5
#: with 12 control points, inside for 0.15 s at that point, had certified at 1.5607 after a
#: long refinement; given up, the brisk route certified at 1.4464 in a sixth of the time.
ABANDON_EARLY = 2.0 * ABANDON_INSIDE
#: [s] And :data:`~ellipse_planner.refine.LAST_CHECK` steps into the last weight's run, any
#: sample inside the sets themselves: in the same runs, every route that certified had none
#: by then, and each of the 5 that had some (0.01-0.2 s) failed, after up to 200 iterations.
ABANDON_LAST = 0.0
FALLBACK_BUDGET = 30.0  # [s] default time budget of the minimizer fallback
FALLBACK_CHECK = 0.05  # [s] a certificate's time, when the seed stage certified nothing


def _path_cost(obj, x):
    """The objective's cost of one path without penalties: length, or arrival time."""
    return float(obj.path.arrival_time(x[None])[0] if obj.cost == "time"
                 else obj.path.length(x[None])[0])


def _warm(path, x0, bounds):
    """A warm start for ``path``: ``x0`` itself, or a previous result's ``x`` on its ``path``
    shifted onto this one; clipped to ``bounds``."""
    if hasattr(x0, "x") and hasattr(x0, "path"):
        x = path.warm_start(x0.path, x0.x)
    else:
        x = path.check_x(x0)[0]
    lo, hi = np.asarray(bounds, dtype=float).T
    return np.clip(x, lo, hi)


def _seed_stage(problem, objective_at, margin, gen, tried, deadline, x0=None, unproved=None,
                iterations=(SEED_MAX_ITER, SEED_WARM_ITER), only=None, durations=None,
                checks=None):
    """The warm start (``x0``, if given: refined and certified, and the answer when it is
    certified), then the direct route (:data:`DIRECT_ROUTE`), the near-direct detour
    (:data:`DETOUR_ROUTE`) and the lattice routes of :data:`SEED_ROUTES`, each fitted,
    refined and certified.

    Returns the cheapest certified ``(x, certificate)`` or ``(None, None)``; appends one
    dict per route to ``tried`` (what was tried and how it ended), and ``(cost, x)`` of each
    refined route that did not certify to ``unproved`` (if given).  ``iterations`` caps each
    refinement's Newton iterations: the last weight's and each earlier one's.  No new route starts
    after ``deadline`` (a ``time.perf_counter()`` value); only the routes labelled in
    ``only`` are tried (None: all).  ``durations`` (a list, if given) gets the seconds each
    route's fit, refinements and certificates took, ``checks`` (a list) each certificate's.
    """
    scenario, v_max = problem.scenario, problem.v_max
    obj = objective_at(margin)
    path = obj.path
    v_top = v_max if v_max is not None else 4.0 * float(
        np.hypot(*(path.goal - path.start))) / path.t_goal
    h, dt, _ = lattice_spacing(scenario, v_top)
    jitter = 1.0 + LATTICE_JITTER * gen.uniform(-1.0, 1.0, size=2)
    h, dt = h * jitter[0], dt * jitter[1]
    routes, found = [], []
    blocked = objective_at(0.0)  # the sets themselves, at the objective's samples

    def deep(z, last, done, inside):
        """Whether the refinement goes on from ``z``: its samples inside the sets are under
        :data:`ABANDON_INSIDE` seconds in all at the end of the first weight's run
        (``done``), under :data:`ABANDON_EARLY` early in it, at most :data:`ABANDON_LAST`
        in the last weight's (``last``); else their time and where is put in ``inside``."""
        held = float(blocked.collisions(z[None])[0]) * blocked.dt
        if last:
            over, where = held > ABANDON_LAST, f"{LAST_CHECK} steps in the last weight"
        elif done:
            over, where = held >= ABANDON_INSIDE, "after the first weight"
        else:
            over, where = held >= ABANDON_EARLY, f"{EARLY_CHECK} steps into the first weight"
        if over:
            inside.append((held, where))
        return not over

    def timed_certify(x):
        """``problem.certify(x)``; its seconds go to ``checks`` (if given)."""
        began = time.perf_counter()
        cert = problem.certify(x)
        if checks is not None:
            checks.append(time.perf_counter() - began)
        return cert

    def attempt(entry, rows, start=None):
        """Fit (or take ``start``), refine and certify one route; record how it ended in
        ``entry``."""
        began = time.perf_counter()
        try:
            _attempt(entry, rows, start)
        finally:
            if durations is not None:
                durations.append(time.perf_counter() - began)

    def _attempt(entry, rows, start):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", RuntimeWarning)
            first = fit_to_samples(path, rows, scenario.domain) if start is None else start
            inside = []
            x = refine(obj, first, v_max=v_max, max_iter=iterations[0],
                       warm_max_iter=iterations[1],
                       keep_going=lambda z, last, done: deep(z, last, done, inside))
            m = margin
            if inside:
                cost_x = _path_cost(obj, x)
                held, where = inside[0]
                entry.update(certified=False, cost=cost_x, margin=m, converged=False,
                             message=f"given up: inside the sets for {held:.3g} s of samples "
                                     f"{where}")
                if unproved is not None:
                    unproved.append((cost_x, x))
                return
            cert = timed_certify(x)
            for _ in range(MARGIN_BUMPS):
                if cert.certified or cert.reason == "speed limit" or m == 0:
                    break
                if blocked.collisions(x[None])[0] > 0:
                    break  # inside a set at a sample: no corner cut that a margin would fix
                m *= 2.0  # between the samples the path cut a corner: keep further off
                x = refine(objective_at(m), x, v_max=v_max, max_iter=iterations[0],
                           warm_max_iter=iterations[1])
                cert = timed_certify(x)
        cost_x = _path_cost(obj, x)
        entry.update(certified=bool(cert.certified), cost=cost_x,
                     message=cert.message, margin=m,
                     converged=not any("no convergence" in str(c.message) for c in caught))
        if cert.certified:
            found.append((cost_x, len(found), x, cert, entry))
        elif unproved is not None:
            unproved.append((cost_x, x))

    if x0 is not None:
        entry = {"route": "warm", "found": True}
        tried.append(entry)
        attempt(entry, None, start=x0)
        if found:
            entry["chosen"] = True
            return found[0][2], found[0][3]
    for route, seed in ((DIRECT_ROUTE, line_seed), (DETOUR_ROUTE, detour_seed)):
        # for the length, the straight segment timed, then its near-direct bends, each only
        # while nothing has certified (no bend is shorter than the segment)
        if (obj.cost != "length" or route is None or found
                or (only is not None and route[0] not in only)):
            continue
        label, extra, scale, speed = route
        try:
            rows = seed(obj, v_max=speed * v_top, h=h * scale,
                        clearance=margin + extra * h * scale)
        except MemoryError as err:
            tried.append({"route": label, "found": False, "skipped": str(err)})
        else:
            entry = {"route": label, "found": rows is not None}
            tried.append(entry)
            if rows is not None:
                attempt(entry, rows)
    empty = []  # (scale, speed, extra) of the lattices that held no route
    free_cache = {}  # the lattices' free nodes, shared by the routes on the same lattice
    for label, time_cost, extra, other, scale, speed in SEED_ROUTES:
        if len(found) >= N_SEED_CERTIFIED:
            break
        if only is not None and label not in only:
            continue
        v_lat = speed * v_top
        if other and not routes:
            continue
        if any(scale == s0 and speed <= v0 and extra >= e0 for s0, v0, e0 in empty):
            # the same lattice with slower moves or more clearance: a subgraph of one that
            # held no route holds none either (the time cost changes the optimum, not that)
            tried.append({"route": label, "found": False,
                          "skipped": "no route on a less constrained lattice"})
            continue
        if tried and time.perf_counter() > deadline:
            tried.append({"route": label, "found": False, "skipped": "time budget spent"})
            break
        try:
            rows = space_time_seed(obj, v_max=v_lat, h=h * scale, dt=dt * scale,
                                   clearance=margin + extra * h * scale, time_cost=time_cost,
                                   avoid=routes[0] if other else None,
                                   free_cache=free_cache)
        except MemoryError:
            continue  # a finer lattice than the memory bound allows: not this route
        entry = {"route": label, "found": rows is not None}
        tried.append(entry)
        if rows is None and not other:
            empty.append((scale, speed, extra))
        if rows is None or any(r.shape == rows.shape and np.array_equal(r, rows)
                               for r in routes):
            entry["duplicate"] = rows is not None
            continue
        routes.append(rows)
        attempt(entry, rows)
    if not found:
        return None, None
    _, _, x, cert, entry = min(found, key=lambda f: f[:2])
    entry["chosen"] = True
    return x, cert


def _fallback(problem, obj, fmin, gen, options, n_certify, budget, progress, reserve=0.0,
              iterations=(SEED_MAX_ITER, SEED_WARM_ITER), check=FALLBACK_CHECK):
    """The minimizer, its best members refined; certified; within ``budget`` seconds.

    The GA stops ``reserve`` seconds before the budget ends (the longest the seed stage
    took to refine and certify a route: what refining and certifying its best member may
    take), or a generation before, when the next would end after that.  Its best member is
    always refined; the next ones (up to :data:`N_REFINE`) only while the budget lasts, and
    the population is searched for a certified member only then too.
    Each refinement has the seed stage's caps on its Newton iterations (``iterations``), so
    it takes about what a route's took, and stops where it is :data:`N_REFINE` times
    ``check`` seconds (what a certificate takes) before the budget ends, so that certifying
    the refined members ends within it.

    Returns ``(x or None, certificate or None, minimizer result)``.
    """
    t0 = time.perf_counter()
    deadline = t0 + budget
    user_callback = options.get("callback")
    last = [t0]
    previous = [t0]  # the last generation's end

    def callback(res):
        now = time.perf_counter()
        generation, previous[0] = now - previous[0], now
        if progress is not None and now - last[0] >= 1.0:
            last[0] = now
            progress(f"minimizer fallback: {now - t0:.0f} s of {budget:.1f} s, "
                     f"best fitness {float(np.min(res.fun)):.5g}")
        stop = user_callback(res) if user_callback is not None else None
        return bool(stop) or now - t0 + generation > budget - reserve

    opts = dict(options)
    if fmin is ga.minimize:  # the GA stops when its callback says so (a budget for DE: max_nfev)
        opts["callback"] = callback
    res = fmin(obj, problem.bounds, rng=gen, **opts)
    pop, pop_fun = result_population(res)
    order = np.argsort(pop_fun, kind="stable")
    top = []
    for x in pop[order]:
        if not any(np.allclose(x, y, rtol=0, atol=1e-6) for y in top):
            top.append(x)
        if len(top) == N_REFINE:
            break
    refined = []
    refine_by = deadline - N_REFINE * check
    for x in top:
        if refined and time.perf_counter() > refine_by:
            if progress is not None:
                progress(f"minimizer fallback: budget spent, {len(refined)} of {len(top)} "
                         f"best members refined")
            break
        refined.append(refine(obj, x, v_max=problem.v_max, max_iter=iterations[0],
                              warm_max_iter=iterations[1], deadline=refine_by))
    refined = np.array(refined)
    chosen, cert = problem.repair(refined, obj(refined), obj, n_certify=n_certify,
                                  sampled_safe_only=False)
    if chosen is None and time.perf_counter() <= deadline:
        chosen, cert = problem.repair(pop, pop_fun, obj, n_certify=n_certify)
    return chosen, cert, res


def _window(window, scenario, dt):
    """``(t0, t_end, dt)`` from ``plan``'s ``window`` (module docstring of ``plan``)."""
    if window is None:
        return 0.0, float(scenario.horizon), dt
    w = tuple(window) if isinstance(window, tuple | list | np.ndarray) else None
    if w is None or len(w) not in (2, 3):
        raise ValueError(f"window must be (t0, t_end) or (t0, t_end, dt) [s] (got {window!r})")
    t0 = float(real_array("window t0", w[0]))
    t_end = float(real_array("window t_end", w[1]))
    if not (np.isfinite(t0) and np.isfinite(t_end) and 0 <= t0 < t_end):
        raise ValueError(f"window must have 0 <= t0 < t_end, finite (got {window!r})")
    if t_end > scenario.horizon * (1 + 1e-12):
        raise ValueError(f"window ends at {t_end:g} s, after the scenario's horizon "
                         f"({scenario.horizon:g} s)")
    return t0, t_end, (dt if len(w) == 2 else positive("window dt", w[2]))


def _started(path, scenario, t0, t_end, start, start_velocity, terminal):
    """The family started at ``t0`` from ``start`` with ``start_velocity``, arriving by
    ``t_end`` (exactly at ``t_end`` with a free terminal)."""
    start = scenario.start if start is None else start
    terminal = path.terminal if terminal is None else terminal
    # keep the family's arrival when it still lies in the window; else arrive by its end
    t_goal = path.t_goal if terminal == "goal" and t0 < path.t_goal <= t_end else t_end
    started = path.starting(t0, start, start_velocity, terminal=terminal, t_goal=t_goal)
    if started.t_goal > t_end * (1 + 1e-12):
        raise ValueError(f"the family arrives at {started.t_goal:g} s, after the window's end "
                         f"({t_end:g} s)")
    return started


def _check_reachable(path, v_max):
    """A ValueError, before any search, when no path of the family can keep to ``v_max``:
    the goal further than ``v_max`` times the time left to its latest arrival, or a start
    velocity faster than ``v_max`` (the speed bound is at least ``|v0|``, the first velocity
    control point)."""
    if v_max is None:
        return
    if path.start_velocity is not None:
        v0 = float(np.hypot(*path.start_velocity))
        if v0 > v_max:
            raise ValueError(f"v_max = {v_max:.4g} length/s is below the start velocity's "
                             f"speed {v0:.4g}: no path from it keeps to the limit")
    if path.terminal == "goal":
        distance = float(np.hypot(*(np.asarray(path.goal) - path.start)))
        need = distance / (path.t_goal - path.t0)
        if v_max < need:
            raise ValueError(f"v_max = {v_max:.4g} length/s is too slow: the goal is "
                             f"{distance:.4g} away and must be reached by t = "
                             f"{path.t_goal:g} s, which needs at least {need:.4g} length/s")


class Problem:
    """A planning problem resolved once (issue 20): the scenario, the path family started
    at the window's start, the safe set, the cost, the speed limit and the window.

    It builds the objective for a margin (cached: the sets depend on the margin only),
    certifies on its window with its speed limit, and runs the repair step, so that nothing
    below :func:`plan` re-resolves a name or takes the scenario and ``v_max`` twice.

    Parameters
    ----------
    scenario : Scenario
    path : PathFamily or None
        The family (default the paper's), started at ``window[0]`` from ``start`` with
        ``start_velocity`` when any of them is given
        (:meth:`~ellipse_planner.paths.PathFamily.starting`).
    safe_set, cost, v_max, dt, window, start, start_velocity, terminal
        As in :func:`plan`.

    Attributes
    ----------
    scenario, path, safe_set, cost (the cost's name), v_max, dt
    t_end : float
        The window's end [s].
    window : (float, float)
        ``(path.t0, t_end)``, what :meth:`certify` proves.
    bounds : list of (float, float)
        The family's bounds in the scenario's domain.
    smooth : bool
        The family supports refinement, the cost is not the paper's and the window is the
        whole horizon: the smooth strategies apply.
    """

    def __init__(self, scenario, path=None, safe_set="box", cost=None, v_max=None,
                 window=None, *, dt=0.01, start=None, start_velocity=None, terminal=None):
        self.scenario = check_scenario(scenario)
        self.safe_set = get_safe_set(safe_set)
        path = resolve_path(self.scenario, path)
        t0, t_end, dt = _window(window, self.scenario, dt)
        if window is not None or start is not None or start_velocity is not None \
                or terminal is not None:
            path = _started(path, self.scenario, t0, t_end, start, start_velocity, terminal)
        self.path, self.dt, self.t_end = path, dt, t_end
        self.window = (path.t0, t_end)
        self._objectives = {}
        base = Objective(self.scenario, path, dt=dt, safe_set=self.safe_set, cost=cost,
                         v_max=v_max, t_end=t_end)
        self.cost, self.v_max = base.cost, base.v_max
        _check_reachable(path, self.v_max)
        self._objectives[0.0] = base
        self.bounds = path.bounds(self.scenario.domain)
        self.smooth = (path.supports_refinement and self.cost != "paper"
                       and t_end == self.scenario.horizon)

    def objective(self, margin=0.0):
        """The :class:`~ellipse_planner.objective.Objective` with the sets grown by
        ``margin`` [length] (built once per margin)."""
        if margin not in self._objectives:
            self._objectives[margin] = Objective(
                self.scenario, self.path, dt=self.dt, margin=margin, safe_set=self.safe_set,
                cost=self.cost, v_max=self.v_max, t_end=self.t_end)
        return self._objectives[margin]

    def certify(self, x, **options):
        """:func:`~ellipse_planner.certify.certify` of ``x`` on the window, with the
        problem's safe set and speed limit."""
        return certify(self.scenario, x, path=self.path, safe_set=self.safe_set,
                       v_max=self.v_max, window=self.window, **options)

    def repair(self, candidates, candidate_fun, objective, *, n_certify=10,
               sampled_safe_only=True):
        """The repair step (:func:`~ellipse_planner.certify.certify_best`) with the
        problem's speed limit: the best candidate certified on the window."""
        return certify_best(self.scenario, candidates, candidate_fun, objective,
                            n_certify=n_certify, v_max=self.v_max,
                            sampled_safe_only=sampled_safe_only)


def plan(scenario, *, rng=None, dt=0.01, mode="certified", margin=None, path=None,
         max_attempts=3, n_certify=10, safe_set="box", n_starts=1, minimizer="ga",
         cost=None, v_max=None, strategy=None, time_budget=None, progress=None, window=None,
         start=None, start_velocity=None, terminal=None, x0=None, refine_iterations=None,
         seed_routes=None, seed=_UNSET, **options):
    """Plan a path through the scenario's moving uncertain ellipses (paper §4).

    Parameters
    ----------
    scenario : Scenario
    rng : int or numpy.random.Generator, optional
        Seed or generator; the same seed gives the identical result.
    dt : float
        Sample step [s] of the objective's time grid on ``[t0, t_goal]`` (``t0`` the
        window's start, 0 by default), ``> 0``, at most
        :data:`~ellipse_planner.paths.MAX_STEPS` steps.
    mode : {"certified", "paper"}
        See the module docstring.
    margin : float, optional
        Box growth [length] while optimising; default :data:`DEFAULT_MARGIN` in mode
        "certified" and 0 in mode "paper".
    path : PathFamily or str, optional
        Path family (:mod:`ellipse_planner.paths`); default the paper's, with the scenario's
        start and goal.  It must arrive by the scenario's horizon.
    max_attempts : int
        Minimizer runs in mode "certified" before giving up (the margin doubles each time).
    n_certify : int
        How many of the best sampled-safe population members to try to certify per run.
    safe_set : str or SafeSet
        The obstacles' safe set for the objective and the certificate
        (:data:`~ellipse_planner.safe_sets.SAFE_SETS`); default the paper's box.
    n_starts : int
        Independent starts (each with its own margin-doubling attempts), drawing from the
        one ``rng`` in turn; the best certified result (lowest ``fun``) is returned.  The
        default 1 is the single run described above; more starts make the multimodal
        search more reliable at ``n_starts`` times the cost.
    minimizer : str or callable
        A name in :data:`~ellipse_planner.minimizers.MINIMIZERS` (``"ga"``, the default, or
        ``"de"``) or any callable with the minimizer contract.
    cost : {"paper", "length", "time"}, optional
        What the fitness minimises besides CF (:data:`~ellipse_planner.objective.COSTS`):
        default the paper's ``PL + ||[X, Y]||`` for the paper's family and the length for
        any other.
    v_max : float, optional
        Speed limit [length/s]: penalised while optimising, and a path whose speed bound
        (over the whole interval) exceeds it is never certified.  A limit no path of the
        family can keep (the goal further than ``v_max`` times the time to its latest
        arrival, or a start velocity faster than it) is a ValueError before any search,
        naming the speed needed.
    strategy : str, optional
        How to search (:data:`STRATEGIES`; default: ``"lattice+refine"`` where the family
        :attr:`~ellipse_planner.paths.PathFamily.supports_refinement` and the cost is not the
        paper's, in mode "certified" over the whole horizon, else ``"population"``):

        - ``"population"``: the minimizer, the repair step, the margin doubling (module
          docstring), the paper's way;
        - ``"lattice+refine"``, the "smooth pipeline": a warm start (``x0``) if given, then
          for the length the straight segment timed so that it keeps off the sets
          (:data:`DIRECT_ROUTE`, :func:`~ellipse_planner.refine.line_seed`; no path is
          shorter), then the shortest near-direct detour that some timing keeps off them
          (:data:`DETOUR_ROUTE`, :func:`~ellipse_planner.refine.detour_seed`), then the
          space-time lattice routes of :data:`SEED_ROUTES` (the shortest,
          a brisk one, one that must differ from the first: another side or another timing,
          one with a wider berth, one on a finer lattice;
          :func:`~ellipse_planner.refine.space_time_seed`), each fitted, refined locally
          (:func:`~ellipse_planner.refine.refine`) and certified, refined again at a doubled
          margin when it cuts a corner between samples (not when it stays inside a set at a
          sample, which a margin does not fix), and given up when it is still inside the
          sets early in the first weight, after it, or well into the last
          (:data:`ABANDON_EARLY`, :data:`ABANDON_INSIDE`, :data:`ABANDON_LAST`); it keeps
          the cheapest certified one of the first :data:`N_SEED_CERTIFIED`.  Only when every
          route fails does the minimizer run, as a fallback (``fallback`` in the result, and
          ``progress`` is told), within the time budget; its best few members are refined
          too;
        - ``"population+refine"``: that fallback alone (the minimizer, its best members
          refined), with no seed stage;
        - ``"lattice"``: the seed stage alone, with no fallback: the result is not certified
          when every route fails (for a caller with a fall-back of its own, such as the
          crowd's receding horizon, :mod:`ellipse_planner.crowd`, and the same on every
          machine, as no time budget decides it).
    seed : {"lattice", None}, deprecated
        The old name of the choice: ``"lattice"`` is the default strategy, ``None`` is
        ``"population+refine"`` for a refinable family (a DeprecationWarning says so).
    time_budget : float, optional
        Seconds [s] the smooth pipeline may take, from the call (each further start of
        ``n_starts`` from its own beginning; default :data:`FALLBACK_BUDGET`): no new seed
        route starts once it is spent; the GA fallback stops early enough to refine and
        certify its best member by then (it leaves the longest a seed route's refinement and
        certificate took, and a generation), refines its next best members only while time
        is left, and no further margin-doubling run starts; the best certified path found
        is returned, or the failure with its reason.  The fallback's refinements stop where
        they are when the budget is all but spent (leaving the certificates' time); a seed
        route's refinement is never cut short (its result is the same on every machine), so
        a budget spent in the seed stage can be overrun by about one route's refinement.
    progress : callable, optional
        ``progress(message)`` is called when the fallback starts and about once a second
        while it runs (the command line prints these to stderr).
    window : (t0, t_end) or (t0, t_end, dt), optional
        Plan from the moment ``t0`` [s] to ``t_end`` (default ``(0, horizon)``), with the
        sample step ``dt`` (default ``dt`` above): the family is started at ``t0``
        (:meth:`~ellipse_planner.paths.PathFamily.starting`), the objective samples
        ``[t0, t_end]`` and the certificate proves it.  A family that cannot start later
        (the paper's) refuses ``t0 != 0``.
    start : (float, float), optional
        Where the robot is at ``t0`` [length] (default the scenario's start).
    start_velocity : (float, float), optional
        Its velocity there [length/s], which the path then joins continuously (for a
        :class:`~ellipse_planner.paths.BSplinePath`, the second control point follows from
        it).
    terminal : {"goal", "free"}, optional
        ``"goal"`` (default): reach the goal by ``t_end`` and wait there (the wait is
        checked); ``"free"``: end anywhere at ``t_end``, the fitness adding the distance
        left to the goal (the objective's ``cost_to_go``), for a horizon that ends before
        the goal can be reached.  The smooth pipeline's seed stage needs a plan from rest at
        ``t = 0`` to the goal over the whole horizon; other plans run the minimizer.
    x0 : array_like or result, optional
        A warm start: parameters of this plan's family, or a previous ``plan`` result (its
        ``x`` on its ``path``), shifted in time onto this plan's family
        (:meth:`~ellipse_planner.paths.PathFamily.warm_start`) and clipped to its bounds.
        The smooth pipeline refines and certifies it first and stops there when it is
        certified (the seed route ``"warm"``); the minimizer starts from it (the contract's
        ``x0``: the GA's first individual).
    refine_iterations : (int, int), optional
        The seed stage's caps on each refinement's Newton iterations: the last weight's run
        and each earlier one's (default :data:`SEED_MAX_ITER`, :data:`SEED_WARM_ITER`).  A
        receding horizon that replans every fraction of a second caps them lower: a capped
        refinement is certified like any other, and a cap, unlike a time budget, stops at the
        same place on every machine.
    seed_routes : sequence of str, optional
        The seed stage's routes to try, by label: ``"direct"`` (:data:`DIRECT_ROUTE`),
        ``"detour"`` (:data:`DETOUR_ROUTE`) and those of :data:`SEED_ROUTES` (default all,
        in that order; the warm start is always tried).  A receding horizon with a deadline
        leaves out ``"fine"``, the half-spacing lattice, which costs about eight times the
        others' work; like ``refine_iterations`` this bounds the work the same way on every
        machine.  An unknown label is a ValueError.
    **options
        Passed to the minimizer (for the GA: ``population_size``, ``elite_count``,
        ``crossover_fraction``, ``mutation``, ``max_generations``,
        ``max_stall_generations``, ``function_tolerance``, ``callback``, ...; for DE:
        ``max_nfev``, ``popsize``, ...).

    Returns
    -------
    scipy.optimize.OptimizeResult
        ``x``, ``fun`` (the fitness of ``x`` for ``cost``, on the samples, without the
        margin: the paper's ``PL + CF + ||[X, Y]||`` for ``"paper"``, ``length + CF`` or
        ``arrival time + CF`` otherwise, plus the speed penalty), ``cost``, ``v_max``,
        ``path_length``, ``t_goal`` (arrival [s]),
        ``collisions`` (samples in a safe set), ``max_obstacle_function``,
        ``t_max_obstacle_function``, ``certified``, ``certificate``,
        ``sample_collision_free``, ``nit``, ``nfev`` (totals over the runs), ``success``,
        ``message``, ``history`` (best and mean per generation of the last run of the chosen
        start, when the minimizer records one), ``margin`` (the last one used), ``mode``,
        ``safe_set`` (its name), ``minimizer`` (its name), ``n_starts``, ``start_funs``
        (each start's ``fun``, ``inf`` if not certified; the first is what ``n_starts=1``
        returns), ``attempts`` (runs of the chosen start), ``fallback`` (True when the smooth
        pipeline's minimizer ran as a fallback after the seed stage; never with
        ``"population+refine"``, where it is the planner), ``strategy`` (its name),
        ``fallback_runs``, ``seed_routes`` (one dict per
        route tried, the warm and direct ones included: ``route``, ``found``, ``certified``,
        ``cost``, ``message``, ``margin``, ``converged``, and ``chosen`` on the one
        returned), ``path`` (the family planned in, started at ``window[0]``), ``window``
        (the certified ``(t0, t_end)``), ``seconds``.
    """
    t_start = time.perf_counter()
    if not isinstance(mode, str) or mode not in MODES:
        raise ValueError(f"mode must be one of {MODES} (got {mode!r})")
    problem = Problem(scenario, path, safe_set=safe_set, cost=cost, v_max=v_max,
                      window=window, dt=dt, start=start, start_velocity=start_velocity,
                      terminal=terminal)
    strategy = _choose_strategy(problem, strategy, seed, mode)
    fmin = get_minimizer(minimizer)
    n_starts = check_count("n_starts", n_starts, 1)
    max_attempts = check_count("max_attempts", max_attempts, 1)
    n_certify = check_count("n_certify", n_certify, 1)
    budget = FALLBACK_BUDGET if time_budget is None else nonneg_number("time_budget",
                                                                       time_budget)
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be callable or None (got {type(progress).__name__})")
    refined = strategy != "population"
    if margin is None:
        margin = (REFINE_MARGIN if refined else DEFAULT_MARGIN) if mode == "certified" else 0.0
    margin = nonneg_number("margin", margin)
    gen = check_rng(rng)
    if x0 is not None:
        x0 = _warm(problem.path, x0, problem.bounds)
        options = {**options, "x0": x0}
    name = minimizer if isinstance(minimizer, str) else \
        f"{getattr(fmin, '__module__', '')}.{getattr(fmin, '__name__', 'minimizer')}".lstrip(".")
    iterations = (SEED_MAX_ITER, SEED_WARM_ITER) if refine_iterations is None else tuple(
        check_count(f"refine_iterations[{i}]", n, 1)
        for i, n in enumerate(pair("refine_iterations", refine_iterations,
                                   "two iteration counts (last, earlier)")))
    labels = tuple(r[0] for r in (DIRECT_ROUTE, DETOUR_ROUTE) if r is not None)
    labels += tuple(r[0] for r in SEED_ROUTES)
    if seed_routes is None:
        seed_routes = labels
    elif isinstance(seed_routes, str) or not all(isinstance(r, str) for r in seed_routes):
        raise TypeError(f"seed_routes must be a sequence of route labels (got {seed_routes!r})")
    else:
        seed_routes = tuple(seed_routes)
        unknown = [r for r in seed_routes if r not in labels]
        if unknown:
            raise ValueError(f"seed_routes: unknown route {unknown[0]!r} (the routes are "
                             f"{', '.join(labels)})")
    if max(iterations) > MAX_REFINE_ITERATIONS:
        raise ValueError(f"refine_iterations must be at most {MAX_REFINE_ITERATIONS} each "
                         f"(got {refine_iterations!r})")
    run = _Run(problem=problem, fmin=fmin, name=name, options=options, gen=gen,
               n_certify=n_certify, attempts=1 if mode == "paper" else max_attempts,
               budget=budget, progress=progress, x0=x0, mode=mode, iterations=iterations,
               routes=frozenset(seed_routes), started=t_start)
    best = None  # (not certified, fun), start
    start_funs = []
    for _ in range(n_starts):
        one = STRATEGIES[strategy](run, margin)
        if one.chosen is None:  # certified mode, nothing passed: report the best sampled path
            one.chosen = one.res.x
            one.cert = problem.certify(one.chosen)
        key = (not one.cert.certified,
               float(problem.objective(0.0)(np.asarray(one.chosen)[None])[0]))
        start_funs.append(np.inf if key[0] else key[1])
        if best is None or key < best[0]:
            best = (key, one)
    one = best[1]
    return _result(problem, run, strategy, one, start_funs, n_starts, t_start)


@dataclass
class _Run:
    """What one call of :func:`plan` hands its strategy (besides the margin)."""

    problem: Problem
    fmin: object
    name: str
    options: dict
    gen: np.random.Generator
    n_certify: int
    attempts: int
    budget: float
    progress: object
    x0: np.ndarray | None
    mode: str
    iterations: tuple = (SEED_MAX_ITER, SEED_WARM_ITER)  # the seed stage's Newton caps
    routes: frozenset = None  # the seed routes to try, by label (None: all)
    tried: list = field(default_factory=list)  # every seed route tried, over the starts
    started: float | None = None  # plan's call (perf_counter): the first start's budget
    nit: int = 0
    nfev: int = 0
    fallback_runs: int = 0


@dataclass
class _Start:
    """One start's outcome: the path chosen (or None), its certificate, the minimizer's last
    result (None when a seed route won), the last margin and the minimizer runs."""

    chosen: np.ndarray | None
    cert: object
    res: object
    margin: float
    runs: int


def _population(run, margin):
    """Strategy ``"population"``: the minimizer, the repair step, the margin doubling."""
    problem, m, runs = run.problem, margin, 0
    while True:
        runs += 1
        obj = problem.objective(m)
        res = run.fmin(obj, problem.bounds, rng=run.gen, **run.options)
        run.nit += int(getattr(res, "nit", 0))
        run.nfev += int(getattr(res, "nfev", 0))
        if run.mode == "paper":
            return _Start(res.x, problem.certify(res.x), res, m, runs)
        chosen, cert = problem.repair(*result_population(res), obj, n_certify=run.n_certify)
        if chosen is not None or runs == run.attempts:
            return _Start(chosen, cert, res, m, runs)
        m *= 2.0


def _refine_loop(run, margin, seed_stage, fallback=True):
    """The smooth strategies: the seed stage (``seed_stage``), then (``fallback``) the
    budgeted minimizer with its best members refined, the margin doubling."""
    problem = run.problem
    t_start = time.perf_counter() if run.started is None else run.started
    run.started = None  # a further start's budget runs from its own beginning
    chosen = cert = res = None
    m, runs = margin, 0
    unproved = []
    durations = []  # [s] each seed route's refinements and certificates
    checks = []  # [s] each certificate's
    if seed_stage:
        chosen, cert = _seed_stage(problem, problem.objective, m, run.gen, run.tried,
                                   t_start + run.budget, run.x0, unproved, run.iterations,
                                   run.routes, durations, checks)
    reserve = max(durations, default=0.0)  # what refining a fallback's member may take
    if chosen is None and not fallback:
        # no fallback: the cheapest refined route, or the straight segment if none was found
        path = problem.path
        if unproved:
            chosen = min(unproved, key=lambda u: u[0])[1]
        else:
            line = np.array([[0.0, *path.start], [path.t_goal, *path.goal]])
            chosen = fit_to_samples(path, line, problem.scenario.domain)
        cert = problem.certify(chosen)
    while fallback and chosen is None and runs < run.attempts:
        left = run.budget - (time.perf_counter() - t_start)
        if runs and left <= reserve:
            break  # too little left to refine and certify a further run's best member
        runs += 1
        run.fallback_runs += int(seed_stage)
        if run.progress is not None:
            how = (f"every seed route failed to certify: running the {run.name} fallback"
                   if seed_stage else f"strategy 'population+refine': running the {run.name}")
            run.progress(f"{how} (margin {m:g}, budget {max(left, 0):.0f} s)")
        chosen, cert, res = _fallback(problem, problem.objective(m), run.fmin, run.gen,
                                      run.options, run.n_certify, max(left, 0.0), run.progress,
                                      reserve=min(reserve, 0.5 * max(left, 0.0)),
                                      iterations=run.iterations,
                                      check=max(checks, default=FALLBACK_CHECK))
        run.nit += int(getattr(res, "nit", 0))
        run.nfev += int(getattr(res, "nfev", 0))
        if chosen is None:
            m *= 2.0
    return _Start(chosen, cert, res, m, runs)


#: How ``plan`` searches, by name (``plan``'s ``strategy``): ``strategy(run, margin)`` for
#: one start.  A family that cannot be refined is planned with ``"population"``.
STRATEGIES = {
    "population": _population,
    "lattice+refine": lambda run, margin: _refine_loop(run, margin, seed_stage=True),
    "population+refine": lambda run, margin: _refine_loop(run, margin, seed_stage=False),
    "lattice": lambda run, margin: _refine_loop(run, margin, seed_stage=True, fallback=False),
}


def _choose_strategy(problem, strategy, seed, mode):
    """The strategy's name: the given one (checked against the problem), or the default;
    the deprecated ``seed`` keyword mapped onto it."""
    smooth = problem.smooth and mode == "certified"
    if seed is not _UNSET:
        if seed not in (None, "lattice"):
            raise ValueError(f"seed must be 'lattice' or None (got {seed!r})")
        if strategy is not None:
            raise ValueError("give strategy or the deprecated seed, not both")
        warnings.warn("plan(seed=...) is deprecated: seed='lattice' is the default strategy, "
                      "seed=None is strategy='population+refine'", DeprecationWarning,
                      stacklevel=3)
        strategy = ("lattice+refine" if seed == "lattice" else "population+refine") \
            if smooth else "population"
    if strategy is None:
        return "lattice+refine" if smooth else "population"
    if not isinstance(strategy, str) or strategy not in STRATEGIES:
        raise ValueError(f"strategy must be one of {tuple(STRATEGIES)} (got {strategy!r})")
    if strategy != "population" and not smooth:
        raise ValueError(f"strategy {strategy!r} needs a family that supports refinement "
                         f"(a BSplinePath from rest at t = 0 to the goal, over the whole "
                         f"horizon), a cost other than the paper's and mode 'certified'; "
                         f"use 'population'")
    return strategy


def _result(problem, run, strategy, one, start_funs, n_starts, t_start):
    """``plan``'s OptimizeResult for the chosen start."""
    chosen, cert, res, m, runs = one.chosen, one.cert, one.res, one.margin, one.runs
    rep = problem.objective(0.0).report(chosen)
    sample_ok = rep["collisions"] == 0
    success = bool(cert.certified)
    tried = run.tried
    if res is None:
        kept = [e["route"] for e in tried if e.get("chosen")]
        how = {"direct": "(the straight segment, timed)", "warm": "(the warm start)",
               "detour": "(a near-direct detour, timed)"}
        detail = (f"seed route {kept[0]!r} " if kept else "seed route ") + (
            how.get(kept[0] if kept else None, "(space-time lattice)") + ", refined")
    elif strategy == "lattice+refine":
        detail = (f"{run.name} fallback (every seed route failed to certify): "
                  + getattr(res, "message", ""))
    else:
        detail = f"{run.name}: " + getattr(res, "message", "")
    window = problem.window
    if success:
        message = (f"certified collision-free on [{window[0]:g}, {window[1]:g}] s "
                   f"(clearance >= {cert.clearance:.2g}); {detail}")
    elif run.mode == "paper":
        message = ("paper mode: the sampled check "
                   + ("passed" if sample_ok else f"found {rep['collisions']} colliding samples")
                   + f", but the path is not certified ({cert.message})")
    else:
        message = ("no certified collision-free path found "
                   + (f"by {len(tried)} seed routes and " if strategy == "lattice+refine"
                      else "in ")
                   + f"{runs} {run.name} runs (best path: {cert.message})")
    path = problem.path
    return OptimizeResult(
        x=np.asarray(chosen, dtype=float), **rep,
        t_goal=float(path.arrival_time(np.asarray(chosen)[None])[0]), certified=success,
        certificate=cert, sample_collision_free=sample_ok, nit=run.nit, nfev=run.nfev,
        success=success, message=message, history=getattr(res, "history", None), margin=m,
        mode=run.mode, safe_set=problem.safe_set.name, minimizer=run.name, cost=problem.cost,
        v_max=problem.v_max, path=path, window=window, strategy=strategy,
        n_starts=n_starts, start_funs=np.array(start_funs), attempts=runs,
        fallback=strategy == "lattice+refine" and run.fallback_runs > 0,
        fallback_runs=run.fallback_runs, seed_routes=tried,
        seconds=time.perf_counter() - t_start,
    )
