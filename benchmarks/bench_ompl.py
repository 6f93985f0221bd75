"""OMPL's sampling planners on the workbook's problem, as a peer (issue 10, item 4).

OMPL is what a robotics researcher would otherwise use, so this script plans the problem
the package plans, in OMPL 2.0.1 from PyPI, and records what it gets.  OMPL is a peer, not a
dependency: it comes from the ``bench`` extra, and nothing in ``src/`` imports it.

Problem
-------
``paper_scenario()`` (paper §4: five moving ellipses; h = k = 0.02, Theta = 10 deg), the
paper's box safe set (§3.1; a point is unsafe when
``safe_set_value(obstacle, x, y, t, "box") > 0`` for some obstacle), start (0, 0) at t = 0,
goal (1, 1) at any arrival time up to the horizon (10 s), speed <= ``V_MAX`` = 1.5
[length/s].  After arrival the robot waits at the goal until the horizon, and the wait must be
clear too.

OMPL model
----------
- State space ``RealVectorStateSpace(3)`` of ``(x, y, tau)``, ``tau = t / horizon`` in
  [0, 1], so that OMPL's default distance weighs time and space alike; x, y bounded by the
  domain.
- State validity: inside the bounds and outside every box at that time; a state at the goal
  is valid only from ``t_wait`` on, the earliest arrival after which the goal point stays
  clear on the check grid until the horizon (for the paper scenario the goal is never inside
  a box, so ``t_wait`` = 0).
- Motion validity (a ``MotionValidator`` subclass): time must not run backwards, the speed
  must stay <= ``V_MAX``, and the robot (moving at constant velocity) must be outside every
  box at both ends and at every multiple of ``DT_CHECK`` = 0.5 ms in between, vectorized
  with numpy over the samples (a coarse pass of every 16th sample first, which rejects most
  colliding motions at a fraction of the cost).  The boxes are tabulated once on that grid
  (:class:`BoxTable`, checked against ``safe_set_value`` before the runs); at the segment
  ends, which fall between grid times, the centre and rotation are interpolated linearly
  (within 1e-7 [length] of ``safe_set_value``).  This is a sampled check, not a proof; the
  independent re-check and ``certify`` below judge the result.
- Goal: a ``GoalSampleableRegion`` at (1, 1) with threshold 1e-9, sampling arrival times
  uniformly on ``[t_earliest, horizon]``, ``t_earliest = max(|goal - start| / V_MAX,
  t_wait)``.
- Objective: plane length only (time is free), a ``OptimizationObjective`` subclass; the
  ``PathLengthOptimizationObjective`` would count tau as length too.

Planners (every configuration, seeds 0..19, one fresh process per run)
----------------------------------------------------------------------
- ``RRTConnect``: stops at its first exact solution (budget 1 s), then ``PathSimplifier``.
- ``RRTstar`` with budgets 1 s and 5 s: uses the whole budget, then ``PathSimplifier``.
The simplifier gets the goal region (so it may move the arrival time) and the length
objective, and at most ``SIMPLIFY_TIME`` = 1 s.  Defaults otherwise (range 0.2 x the space's
extent, goal bias 0.05).

Measured per run
----------------
- ``plan_time`` (``planner.solve``) and ``simplify_time`` inside the worker, and
  ``total_time``: the worker process's wall time from launch to exit, as the parent sees it
  (Python start-up, imports, tabulating the boxes, OMPL set-up, planning, simplifying).
- The path as ``[t, x, y]`` vertices, its plane length, arrival time, top speed and largest
  turn angle between consecutive segments [deg] (segments that only wait are skipped).
- ``fine_grid``: an independent check on a 0.1 ms grid over ``[0, horizon]``, the robot's
  position linearly interpolated (:class:`polyline_path.PolylinePath`), against every
  obstacle's box from ``obstacle.box(t)`` directly (not the table the planner used): the
  number of colliding samples and the smallest clearance ``max(|u| - a_rb, |v| - b_rb)``.
- ``certify``: the package's continuous-time proof on ``[0, horizon]`` (the wait included),
  through the thin shim :func:`certify_polyline` that presents the polyline as today's path
  family.

OMPL 2.0.1 quirks handled here
------------------------------
- ``RNG.setSeed(0)`` is refused ("seed cannot be 0", it uses 1), so seed ``s`` runs with
  OMPL seed ``s + 1``; the seed only takes effect before the first RNG exists, hence one
  process per run.
- ``ob.State(space)`` has no constructor in these bindings: states come from
  ``space.allocState()``.
- RRT* caches motion validity per neighbour and reuses it for the reverse motion when
  rewiring, which assumes symmetric validity.  With time-directed motions that is only
  harmless with ``delay_collision_checking`` on (the default, set explicitly): then the
  cached entries are the chosen parent and neighbours that could never be rewired.
- A Python ``MotionValidator`` does not update OMPL's valid/invalid motion counters, so the
  worker counts its own checks.
- At exit nanobind reports "leaked instances" on stderr; harmless for a process that ends,
  so the parent keeps a worker's stderr only when it fails.

Run: ``.venv/bin/python benchmarks/bench_ompl.py`` (about 3 minutes on 2 cores; runs one
worker at a time so that the timings do not compete; progress on stderr; writes
``benchmarks/results_ompl.json`` and prints a markdown table).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou
from polyline_path import PolylineFamily, PolylinePath

from ellipse_planner import certify, ellipse_extent, paper_scenario, safe_set_value

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results_ompl.json"

V_MAX = 1.5            # robot's speed limit [length/s]
DT_CHECK = 5e-4        # motion validator's time grid [s]
DT_FINE = 1e-4         # independent re-check grid [s]
SIMPLIFY_TIME = 1.0    # cap on PathSimplifier.simplify [s]
GOAL_THRESHOLD = 1e-9  # goal region radius [length]: only states exactly at the goal
COARSE = 16           # stride of the motion validator's first, coarse pass [grid samples]
GOAL_SAMPLES = 1_000_000  # maxSampleCount: no practical cap on goal samples
CONFIGS = (("ours", 0.0), ("RRTConnect", 1.0), ("RRTstar", 1.0),
           ("RRTstar", 5.0), ("paper-length", 0.0))  # (planner, budget [s]; ours: none)
OURS = {"order": 4, "control_points": 7, "free_arrival": True}  # our family (run_ours)
# The paper's own family (linear spline, 3 free knots per axis, arrival at 7 s) minimising
# length instead of the paper's fitness, with scipy's DE (issue 18): what the family can do.
PAPER_LENGTH = {"cost": "length", "minimizer": "de", "margin": 0.003}
OUR_PLANNERS = ("ours", "paper-length")
LABELS = {"ours": "**ours**: cubic B-spline, 7 control points, free arrival, certified",
          "paper-length": "the paper's family minimising length (DE), arrival at 7 s, "
                          "certified"}
T_FINE = np.arange(0.0, 10.0 + 1e-9, 1e-4)  # [s] the exact spline, for the fine-grid check
SEEDS = tuple(range(20))


class BoxTable:
    """The scenario's boxes (§3.1) tabulated on a uniform time grid, for fast checks.

    Parameters
    ----------
    scenario : Scenario
    dt : float
        Grid step [s]; rounded so that the grid ends exactly at the horizon.

    Attributes
    ----------
    t : ndarray (N,)
        Grid times [s].
    xc, yc, theta, a_rb, b_rb : ndarray (O, N)
        Every obstacle's ``obstacle.box(t)``: centre [length], rotation [rad], half-widths.
    cos, sin : ndarray (O, N)
        ``cos(theta)``, ``sin(theta)``, so that grid samples need no trigonometry.
    """

    def __init__(self, scenario, dt):
        n = max(1, round(scenario.horizon / dt))
        self.dt = scenario.horizon / n
        self.t = np.arange(n + 1) * self.dt
        obstacles = scenario.obstacles
        rows = [obstacle.box(self.t) for obstacle in obstacles]
        self.xc, self.yc, self.theta, self.a_rb, self.b_rb = (
            np.array([np.broadcast_to(row[i], self.t.shape) for row in rows]) for i in range(5))
        self.cos, self.sin = np.cos(self.theta), np.sin(self.theta)
        # Off the grid the half-widths come from the interpolated rotation, by §3.1's
        # a_rb = h |cos theta| + k |sin theta| + (rotation term, constant in time); the half-
        # widths have kinks in theta, so interpolating them directly would be 1e-5 off.
        col = np.array([[o.h, o.k, ellipse_extent(o.a, o.b, -o.theta_bound, o.theta_bound),
                         ellipse_extent(o.b, o.a, -o.theta_bound, o.theta_bound)]
                        for o in obstacles])
        self._h, self._k, self._ext_a, self._ext_b = (col[:, [i]] for i in range(4))
        a_rb, b_rb = self._half_widths(self.cos, self.sin)
        assert np.allclose(a_rb, self.a_rb, rtol=0, atol=1e-12), "a_rb formula != obstacle.box"
        assert np.allclose(b_rb, self.b_rb, rtol=0, atol=1e-12), "b_rb formula != obstacle.box"

    def _half_widths(self, c, s):
        c, s = np.abs(c), np.abs(s)
        return self._h * c + self._k * s + self._ext_a, self._h * s + self._k * c + self._ext_b

    def margin(self, x, y, t):
        """Largest box margin over the obstacles at points ``(x, y)`` and any times ``t``.

        ``safe_set_value``'s "box" convention, ``min(a_rb - |u|, b_rb - |v|)`` maximised over
        obstacles: positive inside some box [length].  Arguments broadcast to one 1-d shape.
        At grid times the values are the tabulated boxes'; between grid times the centre and
        rotation are interpolated linearly (an error of order ``dt^2`` times the obstacles'
        accelerations, below 1e-6 here; checked by :func:`check_table`) and the half-widths
        follow from the rotation.
        """
        x, y, t = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, t))
        x, y, t = np.broadcast_arrays(x, y, t)
        s = np.clip(t / self.dt, 0.0, self.t.size - 1)
        k = np.minimum(s.astype(np.intp), self.t.size - 2)
        w = s - k

        def at(arr):  # (O, n): linear in time between grid samples k and k + 1
            return arr[:, k] * (1.0 - w) + arr[:, k + 1] * w

        th = at(self.theta)
        c, sn = np.cos(th), np.sin(th)
        return self._margin(x, y, at(self.xc), at(self.yc), c, sn, *self._half_widths(c, sn))

    def grid_margin(self, x, y, grid):
        """:meth:`margin` at the grid times ``t[grid]``, with ``x``, ``y`` of that length.

        ``grid`` is a slice, so the tables are read as views: no gather, no interpolation.
        """
        return self._margin(x, y, self.xc[:, grid], self.yc[:, grid], self.cos[:, grid],
                            self.sin[:, grid], self.a_rb[:, grid], self.b_rb[:, grid])

    @staticmethod
    def _margin(x, y, xc, yc, c, s, a_rb, b_rb):
        dx, dy = x - xc, y - yc
        u, v = dx * c + dy * s, dy * c - dx * s
        return np.minimum(a_rb - np.abs(u), b_rb - np.abs(v)).max(axis=0)


def check_table(scenario, table, rng=0, n=2000):
    """Assert that ``table.margin`` agrees with the package's ``safe_set_value``.

    At grid times to 1e-12 (the same formula on the same numbers), between them to 1e-6
    [length] (linear interpolation of the box parameters).  Random points in the domain.
    """
    rng = np.random.default_rng(rng)
    xmin, xmax, ymin, ymax = scenario.domain
    x, y = rng.uniform(xmin, xmax, n), rng.uniform(ymin, ymax, n)
    for t, tol in ((table.t[rng.integers(0, table.t.size, n)], 1e-12),
                   (rng.uniform(0.0, scenario.horizon, n), 1e-6)):
        ref = np.max([safe_set_value(o, x, y, t, "box") for o in scenario.obstacles], axis=0)
        err = float(np.max(np.abs(table.margin(x, y, t) - ref)))
        assert err <= tol, f"box table differs from safe_set_value by {err:.3g} > {tol}"


class SpaceTimeProblem:
    """The planning problem in ``(x, y, t)``, with the checks the OMPL callbacks call.

    Independent of OMPL (plain floats and numpy), so it can be tested and reused.

    Parameters
    ----------
    scenario : Scenario
    v_max : float
        Speed limit [length/s].
    dt : float
        Check grid [s] along motions.

    Attributes
    ----------
    t_wait : float
        Earliest arrival [s] after which the goal point stays clear on the grid until the
        horizon (0 when it is never inside a box).
    t_earliest : float
        Earliest allowed arrival [s]: ``t_wait``, or the straight line at full speed.
    """

    def __init__(self, scenario, v_max=V_MAX, dt=DT_CHECK):
        self.scenario = scenario
        self.horizon = float(scenario.horizon)
        self.v_max = float(v_max)
        self.table = BoxTable(scenario, dt)
        self.domain = scenario.domain
        self.start = tuple(map(float, scenario.start))
        self.goal = tuple(map(float, scenario.goal))
        inside = self.table.margin(*self.goal, self.table.t) > 0.0
        # The goal check is a suffix condition (wait until the horizon), so the earliest
        # arrival is the grid time after the goal's last unsafe sample.
        self.t_wait = float(self.table.t[np.flatnonzero(inside)[-1] + 1]) if inside.any() else 0.0
        straight = math.dist(self.start, self.goal) / self.v_max
        self.t_earliest = max(self.t_wait, straight)
        if self.t_earliest > self.horizon:
            raise ValueError(f"no arrival by the horizon {self.horizon} s is possible")

    def at_goal(self, x, y):
        """True when ``(x, y)`` is the goal (within the goal region's threshold)."""
        return math.hypot(x - self.goal[0], y - self.goal[1]) <= GOAL_THRESHOLD

    def state_ok(self, x, y, t):
        """Is the robot allowed at ``(x, y)`` [length] at time ``t`` [s]?"""
        xmin, xmax, ymin, ymax = self.domain
        if not (xmin <= x <= xmax and ymin <= y <= ymax and 0.0 <= t <= self.horizon):
            return False
        if self.at_goal(x, y) and t < self.t_wait:
            return False
        return bool(self.table.margin(x, y, t)[0] <= 0.0)

    def motion_ok(self, p, q):
        """Is the straight, constant-velocity motion from ``p`` to ``q`` allowed?

        ``p`` and ``q`` are ``(x, y, t)``.  Rejects time running backwards and speeds above
        ``v_max``; then tests both ends and every grid time in between against the boxes,
        vectorized over the samples (a coarse pass, then all of them).
        """
        (x0, y0, t0), (x1, y1, t1) = p, q
        duration = t1 - t0
        if duration < 0.0 or math.hypot(x1 - x0, y1 - y0) > self.v_max * duration:
            return False
        if self.at_goal(x1, y1) and t1 < self.t_wait:
            return False
        if np.any(self.table.margin([x0, x1], [y0, y1], [t0, t1]) > 0.0):
            return False
        # Grid times strictly inside (t0, t1): one contiguous slice of the tables.
        dt = self.table.dt
        k0, k1 = math.floor(t0 / dt) + 1, min(math.ceil(t1 / dt), self.table.t.size)
        k = np.arange(k0, k1)
        if k.size == 0:
            return True
        f = (k * dt - t0) / duration
        x, y = x0 + f * (x1 - x0), y0 + f * (y1 - y0)
        # A coarse pass first: most rejected motions are rejected by it, at 1/COARSE the cost.
        for step in (COARSE, 1):
            if np.any(self.table.grid_margin(x[::step], y[::step], slice(k0, k1, step)) > 0.0):
                return False
        return True


# --- OMPL ---------------------------------------------------------------------------------

class TimedMotionValidator(ob.MotionValidator):
    """OMPL's view of :meth:`SpaceTimeProblem.motion_ok` (states are ``(x, y, tau)``)."""

    def __init__(self, si, problem):
        super().__init__(si)
        self.problem = problem
        self.checks = 0

    def checkMotion(self, a, b):
        self.checks += 1
        h = self.problem.horizon
        return self.problem.motion_ok((a[0], a[1], a[2] * h), (b[0], b[1], b[2] * h))


class AnyTimeGoal(ob.GoalSampleableRegion):
    """The goal position at any allowed arrival time ``[t_earliest, horizon]``."""

    def __init__(self, si, problem):
        super().__init__(si)
        self.setThreshold(GOAL_THRESHOLD)
        self.problem = problem
        self.rng = ou.RNG()  # created after RNG.setSeed, so it is seeded too
        self.tau_range = (problem.t_earliest / problem.horizon, 1.0)

    def distanceGoal(self, s):
        gx, gy = self.problem.goal
        return math.hypot(s[0] - gx, s[1] - gy)

    def sampleGoal(self, s):
        s[0], s[1] = self.problem.goal
        s[2] = self.rng.uniformReal(*self.tau_range)

    def maxSampleCount(self):
        return GOAL_SAMPLES


class PlaneLength(ob.OptimizationObjective):
    """Path length in the plane; time is free, so tau adds nothing."""

    def __init__(self, si, goal):
        super().__init__(si)
        self.goal = goal

    def stateCost(self, s):
        return ob.Cost(0.0)

    def motionCost(self, a, b):
        return ob.Cost(math.hypot(b[0] - a[0], b[1] - a[1]))

    def motionCostHeuristic(self, a, b):
        return ob.Cost(math.hypot(b[0] - a[0], b[1] - a[1]))

    def costToGo(self, s, goal):
        gx, gy = self.goal
        return ob.Cost(math.hypot(s[0] - gx, s[1] - gy))


def path_vertices(path, horizon):
    """A ``PathGeometric``'s states as ``[[t, x, y], ...]`` (t [s] from tau)."""
    out = []
    for i in range(path.getStateCount()):
        s = path.getState(i)
        out.append([s[2] * horizon, s[0], s[1]])
    return out


def run_worker(planner_name, seed, budget):
    """One seeded OMPL run; returns a JSON-able dict.  Call once per fresh process."""
    t_enter = time.perf_counter()
    ou.RNG.setSeed(seed + 1)  # before any RNG exists; OMPL refuses 0
    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    problem = SpaceTimeProblem(paper_scenario())
    h = problem.horizon
    xmin, xmax, ymin, ymax = problem.domain

    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    for i, (lo, hi) in enumerate(((xmin, xmax), (ymin, ymax), (0.0, 1.0))):
        bounds.setLow(i, lo)
        bounds.setHigh(i, hi)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: problem.state_ok(s[0], s[1], s[2] * h))
    validator = TimedMotionValidator(si, problem)
    si.setMotionValidator(validator)
    si.setup()

    start = space.allocState()
    start[0], start[1], start[2] = *problem.start, 0.0
    goal = AnyTimeGoal(si, problem)
    objective = PlaneLength(si, problem.goal)
    pdef = ob.ProblemDefinition(si)
    pdef.addStartState(start)
    pdef.setGoal(goal)
    pdef.setOptimizationObjective(objective)

    planner = getattr(og, planner_name)(si)
    if planner_name == "RRTstar":
        planner.setDelayCC(True)  # keeps RRT*'s symmetric validity cache harmless (docstring)
        ptc = ob.timedPlannerTerminationCondition(budget)
    else:
        ptc = ob.plannerOrTerminationCondition(
            ob.timedPlannerTerminationCondition(budget),
            ob.exactSolnPlannerTerminationCondition(pdef))
    planner.setProblemDefinition(pdef)
    planner.setup()

    t0 = time.perf_counter()
    status = planner.solve(ptc)
    plan_time = time.perf_counter() - t0
    checks_plan = validator.checks
    out = {"planner": planner_name, "seed": seed, "ompl_seed": int(ou.RNG.getSeed()),
           "budget": budget, "status": str(status), "success": bool(pdef.hasExactSolution()),
           "range": planner.getRange(), "plan_time": plan_time, "simplify_time": 0.0,
           "setup_time": t0 - t_enter, "raw_path": None, "path": None}
    if out["success"]:
        path = pdef.getSolutionPath()
        out["raw_path"] = path_vertices(path, h)
        simplifier = og.PathSimplifier(si, goal, objective)
        t0 = time.perf_counter()
        simplifier.simplify(path, SIMPLIFY_TIME)
        out["simplify_time"] = time.perf_counter() - t0
        out["path"] = path_vertices(path, h)
        # Re-check OMPL's output with the planner's own rules: the simplifier's
        # checkAndRepair step works on states alone and could in principle break them.
        v = out["path"]
        out["own_check"] = all(problem.motion_ok((p[1], p[2], p[0]), (q[1], q[2], q[0]))
                               for p, q in zip(v[:-1], v[1:], strict=True))
    out["motion_checks"] = {"plan": checks_plan, "simplify": validator.checks - checks_plan}
    return out


# --- analysis (in the parent, untimed) -----------------------------------------------------

def max_turn_angle(path):
    """Largest turn between consecutive moving segments in the plane [deg] (0 if straight)."""
    d = np.diff(path.xy, axis=0)
    d = d[np.hypot(d[:, 0], d[:, 1]) > 1e-12]  # waiting segments have no direction
    if len(d) < 2:
        return 0.0
    a, b = d[:-1], d[1:]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = (a * b).sum(axis=1)
    return float(np.degrees(np.abs(np.arctan2(cross, dot)).max()))


def fine_grid_check(scenario, path, dt=DT_FINE):
    """Independent sampled check of a path on ``[0, horizon]`` against the boxes.

    Uses ``obstacle.box(t)`` itself (not :class:`BoxTable`) and ``path.positions``.

    Returns
    -------
    dict
        ``colliding``: samples inside some box (margin > 0); ``min_clearance``: the smallest
        ``max(|u| - a_rb, |v| - b_rb)`` over samples and obstacles [length]; ``dt`` [s].
    """
    t = np.linspace(0.0, scenario.horizon, round(scenario.horizon / dt) + 1)
    p = path.positions(t)
    inside = np.zeros(t.size, dtype=bool)
    clearance = np.inf
    for obstacle in scenario.obstacles:
        xc, yc, th, a_rb, b_rb = obstacle.box(t)
        dx, dy = p[:, 0] - xc, p[:, 1] - yc
        c, s = np.cos(th), np.sin(th)
        g = np.maximum(np.abs(dx * c + dy * s) - a_rb, np.abs(dy * c - dx * s) - b_rb)
        inside |= g < 0.0
        clearance = min(clearance, float(g.min()))
    return {"dt": dt, "colliding": int(inside.sum()), "min_clearance": clearance}


def certify_polyline(scenario, path, **kwargs):
    """``certify`` (continuous time, the boxes) of a :class:`PolylinePath` on [0, horizon]."""
    return certify(scenario, np.empty(0), path=PolylineFamily(path), **kwargs)


def _our_family(scenario, name):
    """The path family of one of our planners (``OUR_PLANNERS``)."""
    from ellipse_planner import bspline_path, paper_path

    return bspline_path(scenario, **OURS) if name == "ours" else paper_path(scenario)


def run_ours(seed, name="ours"):
    """One of our planners on the same problem (paper scenario, boxes, v_max): a JSON-able dict.

    ``"ours"`` (``OURS``): a clamped cubic B-spline with 7 control points and a free arrival
    time, minimising the length (``plan(..., path=bspline_path(...), v_max=V_MAX)``).
    ``"paper-length"`` (``PAPER_LENGTH``): the paper's family minimising length with DE
    (``plan(..., cost="length", minimizer="de", margin=0.003, v_max=V_MAX)``).  The path
    is recorded as ``[t, x, y]`` rows every 0.01 s (for the figure); the analysis uses the
    exact spline.
    """
    from ellipse_planner import plan
    from ellipse_planner.cli import path_samples

    t_enter = time.perf_counter()
    sc = paper_scenario()
    family = _our_family(sc, name)
    options = {} if name == "ours" else PAPER_LENGTH
    t0 = time.perf_counter()
    res = plan(sc, rng=seed, path=family, v_max=V_MAX, **options)
    return {"planner": name, "seed": seed, "budget": 0.0, "success": bool(res.certified),
            "plan_time": time.perf_counter() - t0, "simplify_time": 0.0,
            "setup_time": t0 - t_enter, "x": res.x.tolist(),
            "path": path_samples(family, res.x), "raw_path": path_samples(family, res.x),
            "message": res.message}


def analyse(scenario, run):
    """Add length, arrival, speed, turn angle, fine-grid check and certificate to a run.

    OMPL's polylines are checked as polylines; ours as the exact spline (certify on the
    family, the fine grid on exact positions), with the turn angle of its 0.01 s samples.
    """
    if not run["success"]:
        return run
    path = PolylinePath(run["path"])
    raw = PolylinePath(run["raw_path"])
    if run["planner"] in OUR_PLANNERS:
        family, x = _our_family(scenario, run["planner"]), np.asarray(run["x"])
        cert = certify(scenario, x, path=family, v_max=V_MAX)
        exact = PolylinePath(np.column_stack(
            [T_FINE, family.positions(x, T_FINE)[0]]))  # the spline on the fine grid
        length, top = float(family.length(x)[0]), float(family.speed_bound(x)[0])
        grid = fine_grid_check(scenario, exact)
    else:
        cert = certify_polyline(scenario, path)
        length, top, grid = path.length(), path.speed_bound(), fine_grid_check(scenario, path)
    run.update(length=length, raw_length=raw.length(), arrival=path.t_goal,
               vertices=len(run["path"]), top_speed=top,
               max_turn_deg=max_turn_angle(path),
               fine_grid=grid,
               certify={"certified": cert.certified, "reason": cert.reason,
                        "t_fail": cert.t_fail, "obstacle": cert.obstacle,
                        "clearance": cert.clearance, "evaluations": cert.evaluations})
    return run


def launch(planner_name, seed, budget):
    """Run one configuration in a fresh Python process; returns the run dict with its
    ``total_time`` [s] (launch to exit) and the 1-minute load average at launch."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", planner_name,
           str(seed), repr(budget)]
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    total = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"worker {cmd[3:]} failed ({proc.returncode}):\n{proc.stderr}")
    run = json.loads(proc.stdout.strip().splitlines()[-1])
    run.update(total_time=total, load_1min=load)
    return run


def summary_rows(runs):
    """Per (planner, budget): counts and medians for the table (lengths of successes)."""
    rows = []
    for name, budget in dict.fromkeys((r["planner"], r["budget"]) for r in runs):
        group = [r for r in runs if r["planner"] == name and r["budget"] == budget]
        ok = [r for r in group if r["success"]]
        lengths = [r["length"] for r in ok]
        med = statistics.median
        rows.append({
            "planner": name, "budget": budget, "runs": len(group), "success": len(ok),
            "fine_grid_clear": sum(r["fine_grid"]["colliding"] == 0 for r in ok),
            "certified": sum(r["certify"]["certified"] for r in ok),
            "median_length": med(lengths) if ok else None,
            "best_length": min(lengths) if ok else None,
            "median_arrival": med([r["arrival"] for r in ok]) if ok else None,
            "median_plan_time": med([r["plan_time"] for r in group]),
            "median_simplify_time": med([r["simplify_time"] for r in group]),
            "median_total_time": med([r["total_time"] for r in group]),
            "median_max_turn_deg": med([r["max_turn_deg"] for r in ok]) if ok else None,
        })
    return rows


def markdown_table(rows):
    """The summary as a markdown table (fractions out of all runs of a configuration)."""
    def f(v, fmt):
        return "–" if v is None else format(v, fmt)

    lines = ["| planner | budget [s] | success | fine-grid clear | certified | median length "
             "| best length | median arrival [s] | median plan [s] | median simplify [s] "
             "| median total [s] | median max turn [deg] |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        n = r["runs"]
        lines.append(
            f"| {LABELS.get(r['planner'], r['planner'] + ' + simplify')} "
            f"| {r['budget']:g} | {r['success']}/{n} "
            f"| {r['fine_grid_clear']}/{n} | {r['certified']}/{n} "
            f"| {f(r['median_length'], '.4f')} | {f(r['best_length'], '.4f')} "
            f"| {f(r['median_arrival'], '.2f')} | {r['median_plan_time']:.3f} "
            f"| {r['median_simplify_time']:.3f} | {r['median_total_time']:.2f} "
            f"| {f(r['median_max_turn_deg'], '.1f')} |")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=len(SEEDS),
                        help="number of seeds per configuration (0..N-1; default 20)")
    parser.add_argument("--out", type=Path, default=RESULTS, help="JSON file to write")
    parser.add_argument("--only", choices=sorted({c[0] for c in CONFIGS}),
                        help="re-run only this planner's configurations and merge them into "
                             "the existing --out file, keeping the other planners' runs "
                             "(recorded under 'rerun' in the JSON)")
    parser.add_argument("--worker", nargs=3, metavar=("PLANNER", "SEED", "BUDGET"),
                        help=argparse.SUPPRESS)  # internal: one run in this process
    args = parser.parse_args(argv)
    if args.worker:
        name, seed, budget = args.worker
        run = (run_ours(int(seed), name) if name in OUR_PLANNERS
               else run_worker(name, int(seed), float(budget)))
        print(json.dumps(run))
        return
    scenario = paper_scenario()
    # The workers trust their box table; check it once here (outside their timings).
    check_table(scenario, SpaceTimeProblem(scenario).table)
    load_before = os.getloadavg()
    runs = []
    configs = [c for c in CONFIGS if args.only in (None, c[0])]
    kept, previous = [], None
    if args.only:
        previous = json.loads(args.out.read_text())
        kept = [r for r in previous["runs"] if r["planner"] != args.only]
    # Seed-major order interleaves the configurations, so load drift spreads over all.
    for seed in range(args.seeds):
        for name, budget in configs:
            run = analyse(scenario, launch(name, seed, budget))
            runs.append(run)
            length = f"{run['length']:.4f}" if run["success"] else "failed"
            print(f"{name} {budget:g} s seed {seed}: {length}, plan {run['plan_time']:.3f} s, "
                  f"total {run['total_time']:.2f} s", file=sys.stderr)
    load_after = os.getloadavg()
    if args.only:
        order = {c: i for i, c in enumerate(CONFIGS)}  # the full run's order of rows
        runs = sorted(kept + runs, key=lambda r: (r["seed"],
                                                  order[(r["planner"], r["budget"])]))
    rows = summary_rows(runs)
    out = {
        "description": "OMPL 2.0.1 RRTConnect and RRT* on the paper scenario's boxes "
                       "(benchmarks/bench_ompl.py docstring)",
        "settings": {"v_max": V_MAX, "dt_check": DT_CHECK, "dt_fine": DT_FINE,
                     "simplify_time": SIMPLIFY_TIME, "goal_threshold": GOAL_THRESHOLD,
                     "safe_set": "box", "h": 0.02, "k": 0.02, "theta_bound_deg": 10.0,
                     "configs": [list(c) for c in CONFIGS], "seeds": list(range(args.seeds))},
        "summary": rows,
        "runs": runs,
        "load_before": load_before, "load_after": load_after,
        "cpu_count": os.cpu_count(), "python": sys.version.split()[0],
        "numpy": np.__version__, "ompl": importlib.metadata.version("ompl"),
        "ellipse_planner": importlib.metadata.version("ellipse-planner"),
        "platform": platform.platform(),
    }
    if args.only:
        # The other planners' runs, and the load and versions they ran under, are kept.
        for key in ("load_before", "load_after", "platform"):
            out[key] = previous[key]
        out["rerun"] = dict(previous.get("rerun", {}), **{args.only: {
            "load_before": load_before, "load_after": load_after,
            "ellipse_planner": out["ellipse_planner"]}})
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(markdown_table(rows))
    print(f"\nload average before {load_before}, after {load_after}; wrote {args.out}")


if __name__ == "__main__":
    main()
