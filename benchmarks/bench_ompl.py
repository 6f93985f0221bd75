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

``--gallery`` (issue 19, item 5) plans the same problem on every scene of
:data:`GALLERY_SCENES`, given as ``ellipse_planner.scenario_from_spec`` specs: ``paper``,
``gallery:crossing`` (8 vehicles), ``gallery:narrow-gap`` (12 ellipses in two walls),
``gallery:crowd:50`` and ``gallery:crowd:200``, all with layout seed 0 and the entry's
default uncertainty (h = k = 0.02 for the paper and crossing, 0.01 for the gap, 0.005 for
the crowds; Theta = 10 deg).  Domain, start, goal, horizon and ``t_wait`` come from each
scenario; today all five share the unit square, (0, 0) to (1, 1) and 10 s, and the gallery
keeps every box 0.05 from the start and goal, so ``t_wait`` = 0 on all five (the parent
prints it per scene and records it in the JSON).  Each scene's box table is checked
(:func:`check_table`) before its runs.

OMPL model
----------
- State space ``RealVectorStateSpace(3)`` of ``(x, y, tau)``, ``tau = t / horizon`` in
  [0, 1], so that OMPL's default distance weighs time and space alike; x, y bounded by the
  domain.
- State validity: inside the bounds and outside every box at that time (broad phase below);
  a state at the goal is valid only from ``t_wait`` on, the earliest arrival after which the
  goal point stays clear on the check grid until the horizon (for the paper scenario the
  goal is never inside a box, so ``t_wait`` = 0).
- Motion validity (a ``MotionValidator`` subclass): time must not run backwards, the speed
  must stay <= ``V_MAX``, and the robot (moving at constant velocity) must be outside every
  box at both ends and at every multiple of ``DT_CHECK`` = 0.5 ms in between.  The boxes are
  tabulated once on that grid (:class:`BoxTable`, checked against ``safe_set_value`` before
  the runs); at the segment ends, which fall between grid times, the centre and rotation are
  interpolated linearly (within 1e-7 [length] of ``safe_set_value``).  This is a sampled
  check, not a proof; the independent re-check and ``certify`` below judge the result.
- Broad phase of both checks (:meth:`BoxTable.near`).  The checks are Python callbacks, and
  testing every obstacle at every sample made a motion check on the crowds cost milliseconds
  (on crowd:50, RRTConnect found nothing in 1 s, after 588 checks): the benchmark timed our
  checker, not OMPL's planning.  So the grid is cut into chunks of ``CHUNK`` = 64 samples
  (32 ms).  Per chunk, every obstacle has a rectangle that holds a disc about its centre over
  the chunk's samples (and the next chunk's first, towards which its last step
  interpolates), of radius ``BoxTable.radius`` = ``hypot(hypot(h, k) + ext_a, hypot(h, k) +
  ext_b)``, with ``ext_a``, ``ext_b`` the rotation terms of §3.1's half-widths: since
  ``h |cos| + k |sin| <= hypot(h, k)``, that disc holds the box at every rotation, the
  interpolated ones included.  The robot's rectangle in a chunk spans its positions at the
  chunk's first and last times, clipped to the motion.  Only the (chunk, obstacle) pairs
  whose rectangles meet (with ``PAD`` = 1e-9 for rounding) go to the exact test, vectorized
  over those pairs' grid samples, and the two ends against the obstacles of their chunks; a
  state goes to the exact test against the obstacles whose rectangle holds it.  Any other
  obstacle is farther than its radius from the robot, so its margin is negative, and the
  kept ones' margins are the same numbers: the answers are those of testing every obstacle
  (``broad_phase=False``, the former code, coarse pass of every ``COARSE``-th sample
  included).  :func:`check_broad_phase` asserts this before the runs, on 2000 random states
  and 2000 random motions a scene, half of them near a box, and times both (the parent
  prints the ratio and records it under ``broad_phase_check``).  The cost of a check now
  grows with the obstacles near the robot, not with all of them.  On the motions a 2 s RRT*
  run asked for (seed 0, kinematic rejections included), timed back to back against the
  former code on a loaded 2-core machine (3-4 runs a scene), a motion check took 1.1-1.3x less
  time on the paper scene (five large boxes), 7-10x less on crowd:50 (0.15-0.34 ms instead
  of 1.3-2.5 ms) and 10-15x less on crowd:200 (0.33-0.41 ms instead of 3.7-5.1 ms).
- Goal: a ``GoalSampleableRegion`` at (1, 1) with threshold 1e-9, sampling arrival times
  uniformly on ``[t_earliest, horizon]``, ``t_earliest = max(|goal - start| / V_MAX,
  t_wait)``.
- Objective: plane length only (time is free), a ``OptimizationObjective`` subclass; the
  ``PathLengthOptimizationObjective`` would count tau as length too.  InformedRRT* gets the
  same costs through :class:`PlaneLengthInformed` (below).

InformedRRT* in OMPL 2.0.1's bindings
-------------------------------------
InformedRRT* samples only states that could lie on a shorter path, ``f(s) = motionCostHeuristic(
start, s) + costToGo(s, goal) < best cost``, and prunes its tree with the same bound.  Three
facts of the 2.0.1 bindings decide how that can be set up for the plane-length objective
(checked here, against the C++ source of tag 2.0.1):

- ``costToGo`` is not virtual in C++: it calls the heuristic set by ``setCostToGoHeuristic``,
  or returns 0.  A Python override of ``costToGo`` is never called by the planner (counted:
  0 calls in a 3 s run), and ``setCostToGoHeuristic`` takes no Python callable (TypeError).
  So with :class:`PlaneLength` InformedRRT*'s bound is the distance from the start alone,
  which a unit-square problem never exceeds (every point is within sqrt(2) of the start):
  informed sampling and pruning reject nothing (7 of 8 trial runs of 5 s, on the paper
  scene and crossing, ended at RRT*'s length to the last digit).
- ``PathLengthOptimizationObjective`` does set a C++ heuristic, ``goalRegionCostToGo``:
  ``distanceGoal(s)`` of the goal minus its threshold, and ``AnyTimeGoal.distanceGoal`` is
  the plane distance to the goal.  Its Python subclass :class:`PlaneLengthInformed`
  overrides the motion costs with plane length (the trampoline binds them) and keeps that
  heuristic: ``f(s)`` = plane distance start-s-goal, the plane-length informed set (an
  ellipse in x, y, any tau).
- That class's own informed sampler, ``PathLengthDirectInfSampler`` (not overridable from
  Python), samples a prolate hyperspheroid in (x, y, tau) under the 3-d distance, which is
  wrong for plane length, and it enumerates ``maxSampleCount`` goal states (1e6 here: no
  state in 3 s).  So the worker turns informed sampling off and OMPL's sample rejection on
  (``setInformedSampling(False)``, then ``setSampleRejection(True)``): a
  ``RejectionInfSampler`` draws uniform states and keeps those with ``f(s) < best cost``,
  the very sampler OMPL falls back to for any objective without a direct one.  Everything
  else is InformedRRT*'s own set-up: tree pruning, admissible cost-to-come, pruned measure,
  100 sampling attempts, and ``delay_collision_checking`` on as for RRT*.

Planners (every configuration, one fresh process per run)
---------------------------------------------------------
The paper scene (default mode, seeds 0..19, :data:`CONFIGS`):

- ``RRTConnect``: stops at its first exact solution (budget 1 s), then ``PathSimplifier``.
- ``RRTstar`` with budgets 1 s and 5 s: uses the whole budget, then ``PathSimplifier``.
- ours, and the paper's family minimising length (:func:`run_ours`).

The gallery (``--gallery``, seeds 0..9, :func:`scene_configs`), on every scene:

- ours (:func:`run_ours`), ``RRTConnect`` 1 s first solution, ``RRTstar`` 5 s and
  ``InformedRRTstar`` 5 s, all three then simplified; on the crowds also ``InformedRRTstar``
  30 s.  ``--budget-scale`` multiplies the OMPL budgets (not the simplifier's cap, and ours
  has no budget), for smoke tests.

The order is seed-major, and within a seed every scene's configurations in turn, so that a
drift in the machine's load spreads over all of them.  The simplifier gets the goal region
(so it may move the arrival time) and the length objective, and at most ``SIMPLIFY_TIME`` =
1 s.  Defaults otherwise (range 0.2 x the space's extent, goal bias 0.05).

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
- Ours also: ``fallback``, whether the GA ran (the space-time lattice seed did not certify),
  and ``speed_bound``, the spline's top speed bound [length/s].  Ours' ``success`` is
  ``certified`` (``plan`` returns a path either way).

Gallery summary and paired test
-------------------------------
Per (scene, planner, budget) (:func:`gallery_rows`): runs, found, certified, fine-grid
clear, median and best length (of the runs that found a path), median and worst time (the
worker's ``plan_time + simplify_time``: ``plan`` for ours, ``solve`` then the simplifier for
OMPL), median process time, and for ours how often the GA ran.  Per scene, ours against each
OMPL configuration (:func:`paired_tests`): on the seeds where both found a path, the lengths'
differences (ours minus theirs), their median, how many seeds ours was shorter, and
``scipy.stats.wilcoxon``'s two-sided signed-rank p-value (its defaults: zero differences
dropped; all differences zero gives p = 1); :func:`verdict` turns a row into "beats",
"ties" or "loses" for the README text.  With fewer than 6 pairs no p-value reaches 0.05.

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

Run
---
``.venv/bin/python benchmarks/bench_ompl.py``: the paper scene (about 3 minutes on 2 cores;
writes ``benchmarks/results_ompl.json`` and prints a markdown table).

``.venv/bin/python benchmarks/bench_ompl.py --gallery``: every gallery scene, 10 seeds
(writes ``benchmarks/results_ompl_gallery.json``, prints the summary and the paired tests as
markdown tables).  Expected time on 2 cores: 45 minutes (the run of 2026-12-17, load 1.0 to
1.6):

- OMPL's budgets: 10 seeds x (5 scenes x (1 + 5 + 5) s + 2 crowds x 30 s), 19 minutes;
- start-up, box tables and the parent's checks: about 3 s a run on the small scenes, 7 s
  on crowd:200, about 18 minutes; once a scene, :func:`check_broad_phase`, 3 s (paper) to
  10-20 s (crowd:200);
- ours' planning, median per seed in the re-run of 2026-12-18: 0.24 s (paper), 0.05 s
  (crossing), 1.1 s (narrow gap), 1.0 s (crowd:50) and 2.8 s (crowd:200, worst 24 s), 3.3
  minutes for the 50 runs with each process's start-up.

The parent prints its estimate at the start (:func:`estimated_seconds`) and a revised one
after every seed.  ``--scenes`` picks a subset, ``--seeds N`` changes the count,
``--budget-scale 0.05`` gives a smoke test (with ``--seeds 1``, mostly start-up, box tables
and ours), and ``--only PLANNER`` re-runs one planner on ``--scenes`` and merges it
into the existing ``--out`` file (recorded under 'rerun' as "PLANNER SCENE").

Both modes run one worker at a time so that the timings do not compete, and print progress
on stderr.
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
from scipy.stats import wilcoxon

from ellipse_planner import (
    certify,
    ellipse_extent,
    paper_scenario,
    safe_set_value,
    scenario_from_spec,
)

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results_ompl.json"
RESULTS_GALLERY = HERE / "results_ompl_gallery.json"

V_MAX = 1.5            # robot's speed limit [length/s]
DT_CHECK = 5e-4        # motion validator's time grid [s]
DT_FINE = 1e-4         # independent re-check grid [s]
SIMPLIFY_TIME = 1.0    # cap on PathSimplifier.simplify [s]
GOAL_THRESHOLD = 1e-9  # goal region radius [length]: only states exactly at the goal
COARSE = 16           # stride of the motion validator's first, coarse pass [grid samples]
CHUNK = 64            # broad phase's time chunk [grid samples]
PAD = 1e-9            # broad phase's pad on every rectangle, far above rounding [length]
GOAL_SAMPLES = 1_000_000  # maxSampleCount: no practical cap on goal samples
CONFIGS = (("ours", 0.0), ("RRTConnect", 1.0), ("RRTstar", 1.0),
           ("RRTstar", 5.0), ("paper-length", 0.0))  # (planner, budget [s]; ours: none)
OURS = {"order": 4, "control_points": 7, "free_arrival": True}  # our family (run_ours)
#: [s] ours' time budget (plan's time_budget): the budget of RRT* and InformedRRT*.  No seed
#: route starts after it, and the GA fallback, if every route failed, gets what is left.
OURS_BUDGET = 5.0
# The paper's own family (linear spline, 3 free knots per axis, arrival at 7 s) minimising
# length instead of the paper's fitness, with scipy's DE (issue 18): what the family can do.
PAPER_LENGTH = {"cost": "length", "minimizer": "de", "margin": 0.003}
OUR_PLANNERS = ("ours", "paper-length")
LABELS = {"ours": "**ours**: cubic B-spline, 7 control points, free arrival, certified",
          "paper-length": "the paper's family minimising length (DE), arrival at 7 s, "
                          "certified"}
SEEDS = tuple(range(20))
# --gallery: the scenes (scenario_from_spec specs), their configurations and seeds.
GALLERY_SCENES = ("paper", "gallery:crossing", "gallery:narrow-gap", "gallery:crowd:50",
                  "gallery:crowd:200")
GALLERY_CONFIGS = (("ours", 0.0), ("RRTConnect", 1.0), ("RRTstar", 5.0),
                   ("InformedRRTstar", 5.0))  # (planner, budget [s]) on every scene
CROWD_CONFIGS = (("InformedRRTstar", 30.0),)  # and on the crowds only
GALLERY_SEEDS = 10
ANYTIME = ("RRTstar", "InformedRRTstar")  # planners that use their whole budget
ALPHA = 0.05  # significance level of verdict()
# For the estimate printed at the start only: a worker's start-up and imports [s] (besides
# its box table and the parent's fine-grid check, each about as long as the parent's set-up
# of the scene), and ours' plan() per seed, the mean of the gallery re-run of 2026-12-18 [s].
RUN_OVERHEAD = 2.0
OURS_SECONDS = {"paper": 0.3, "gallery:crossing": 0.1, "gallery:narrow-gap": 1.2,
                "gallery:crowd:50": 1.1, "gallery:crowd:200": 5.0}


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
    radius : ndarray (O,)
        A disc about the centre of this radius [length] holds the obstacle's box at every
        rotation (the broad phase's bound, :meth:`near`).
    n_chunks : int
        The broad phase's chunks of ``CHUNK`` grid samples.
    """

    def __init__(self, scenario, dt):
        n = max(1, round(scenario.horizon / dt))
        self.dt = scenario.horizon / n
        self.t = np.arange(n + 1) * self.dt
        obstacles = scenario.obstacles
        rows = [obstacle.box(self.t) for obstacle in obstacles]
        # One (7, O, N) array, the named tables views of it, so that one gather reads them all.
        self._tables = np.empty((7, len(obstacles), self.t.size))
        for i in range(5):
            self._tables[i] = [np.broadcast_to(row[i], self.t.shape) for row in rows]
        self._tables[5], self._tables[6] = np.cos(self._tables[2]), np.sin(self._tables[2])
        self.xc, self.yc, self.theta, self.a_rb, self.b_rb, self.cos, self.sin = self._tables
        self._flat = self._tables.reshape(7, -1)  # (7, O N): obstacle o, sample k at o N + k
        # Off the grid the half-widths come from the interpolated rotation, by §3.1's
        # a_rb = h |cos theta| + k |sin theta| + (rotation term, constant in time); the half-
        # widths have kinks in theta, so interpolating them directly would be 1e-5 off.
        col = np.array([[o.h, o.k, ellipse_extent(o.a, o.b, -o.theta_bound, o.theta_bound),
                         ellipse_extent(o.b, o.a, -o.theta_bound, o.theta_bound)]
                        for o in obstacles])
        self._col = np.ascontiguousarray(col.T)[:, :, None]  # (4, O, 1): h, k, ext_a, ext_b
        a_rb, b_rb = self._half_widths(self.cos, self.sin)
        assert np.allclose(a_rb, self.a_rb, rtol=0, atol=1e-12), "a_rb formula != obstacle.box"
        assert np.allclose(b_rb, self.b_rb, rtol=0, atol=1e-12), "b_rb formula != obstacle.box"
        self._chunk_rectangles()

    def _chunk_rectangles(self):
        # |u| < a_rb and |v| < b_rb give u^2 + v^2 < a_rb^2 + b_rb^2, and at any rotation
        # (the interpolated ones between grid times included) h |cos| + k |sin| <= hypot(h, k)
        # bounds the rotation-dependent part of a_rb and b_rb: a disc of radius
        # hypot(hypot(h, k) + ext_a, hypot(h, k) + ext_b) about the centre holds the box.
        h, k, ext_a, ext_b = self._col[:, :, 0]
        hk = np.hypot(h, k)
        self.radius = np.hypot(hk + ext_a, hk + ext_b)
        reach = self.radius[:, None] * (1.0 + 1e-9) + PAD  # (O, 1) [length]
        # Chunk c holds the grid samples c CHUNK .. (c + 1) CHUNK - 1.  Its rectangle covers the
        # centre up to the next chunk's first sample too: a time in the chunk's last step
        # interpolates towards it, and an interpolated centre lies between the two samples.
        last = self.t.size - 1
        starts = np.arange(0, last + 1, CHUNK)
        nxt = np.minimum(starts + CHUNK, last)
        rect = []
        for centre in (self.xc, self.yc):
            low = np.minimum(np.minimum.reduceat(centre, starts, axis=1), centre[:, nxt]) - reach
            high = np.maximum(np.maximum.reduceat(centre, starts, axis=1), centre[:, nxt]) + reach
            rect += [np.ascontiguousarray(low.T), np.ascontiguousarray(high.T)]
        self.n_chunks = starts.size
        self._xlo, self._xhi, self._ylo, self._yhi = rect  # (chunks, O) each

    def _half_widths(self, c, s, rows=slice(None)):
        c, s = np.abs(c), np.abs(s)
        h, k, ext_a, ext_b = self._col[:, rows]
        return h * c + k * s + ext_a, h * s + k * c + ext_b

    def chunk(self, t):
        """The chunk of the grid step that :meth:`margin` interpolates in at time ``t`` [s]."""
        return min(int(min(max(t / self.dt, 0.0), self.t.size - 1)), self.t.size - 2) // CHUNK

    def near(self, p, q, chunks):
        """The broad phase of the straight motion from ``p`` to ``q``, ``(x, y, t)``.

        Tests the chunks ``chunks[0] .. chunks[1]`` (inclusive).  The robot's rectangle in a
        chunk spans its positions at the chunk's first and last times, clipped to the motion
        (the motion's ends in its first and last chunk); an obstacle's spans its disc
        (``radius``) over the chunk, padded by ``PAD`` for rounding.

        Returns
        -------
        c, o : ndarray of int
            The chunks and obstacles whose rectangles meet.  For any other pair, every point
            the robot is checked at in that chunk is farther than ``radius`` from the centre
            :meth:`margin` and :meth:`grid_margin` use there, so its margin is negative.
        """
        (x0, y0, t0), (x1, y1, t1) = p, q
        c0, c1 = chunks
        if t1 > t0:
            f = np.clip((np.arange(c0, c1 + 2) * (CHUNK * self.dt) - t0) / (t1 - t0), 0.0, 1.0)
        else:
            f = np.zeros(c1 - c0 + 2)
        f[0], f[-1] = 0.0, 1.0
        span = slice(c0, c1 + 1)
        meet = None
        for a, b, lo, hi in ((x0, x1, self._xlo, self._xhi), (y0, y1, self._ylo, self._yhi)):
            v = a + f * (b - a)  # monotone in f (rounding is), so the chunk's ends bound it
            first, last = (v[:-1, None], v[1:, None]) if b >= a else (v[1:, None], v[:-1, None])
            m = (lo[span] <= last) & (hi[span] >= first)
            meet = m if meet is None else meet & m
        c, o = np.nonzero(meet)
        return c + c0, o

    def near_point(self, x, y, t):
        """The obstacles whose chunk rectangle (:meth:`near`) holds ``(x, y)`` at time ``t``;
        any other one's margin there is negative."""
        c = self.chunk(t)
        return np.flatnonzero((self._xlo[c] <= x) & (self._xhi[c] >= x)
                              & (self._ylo[c] <= y) & (self._yhi[c] >= y))

    def margin(self, x, y, t, rows=None):
        """Largest box margin over the obstacles at points ``(x, y)`` and any times ``t``.

        ``safe_set_value``'s "box" convention, ``min(a_rb - |u|, b_rb - |v|)`` maximised over
        obstacles: positive inside some box [length].  Arguments broadcast to one 1-d shape.
        At grid times the values are the tabulated boxes'; between grid times the centre and
        rotation are interpolated linearly (an error of order ``dt^2`` times the obstacles'
        accelerations, below 1e-6 here; checked by :func:`check_table`) and the half-widths
        follow from the rotation.  ``rows`` (int array, not empty): over these obstacles
        only, each one's margin the same number as over all.
        """
        x, y, t = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, t))
        x, y, t = np.broadcast_arrays(x, y, t)
        s = np.clip(t / self.dt, 0.0, self.t.size - 1)
        k = np.minimum(s.astype(np.intp), self.t.size - 2)
        w = s - k
        o = slice(None) if rows is None else np.asarray(rows)[:, None]
        g = self._tables[:3]  # xc, yc, theta: linear in time between samples k and k + 1
        xc, yc, th = g[:, o, k] * (1.0 - w) + g[:, o, k + 1] * w
        c, sn = np.cos(th), np.sin(th)
        half = self._half_widths(c, sn, slice(None) if rows is None else rows)
        return self._margin(x, y, xc, yc, c, sn, *half)

    def grid_margin(self, x, y, grid):
        """:meth:`margin` at the grid times ``t[grid]``, with ``x``, ``y`` of that length.

        ``grid`` is a slice, so the tables are read as views: no gather, no interpolation.
        """
        return self._margin(x, y, self.xc[:, grid], self.yc[:, grid], self.cos[:, grid],
                            self.sin[:, grid], self.a_rb[:, grid], self.b_rb[:, grid])

    def pair_margin(self, x, y, o, k):
        """Box margin of obstacle ``o[i]`` at grid sample ``k[i]`` and point ``(x[i], y[i])``.

        Elementwise (no maximum), the numbers :meth:`grid_margin` computes for those pairs.
        """
        xc, yc, _, a_rb, b_rb, c, s = np.take(self._flat, o * self.t.size + k, axis=1)
        dx, dy = x - xc, y - yc
        u, v = dx * c + dy * s, dy * c - dx * s
        return np.minimum(a_rb - np.abs(u), b_rb - np.abs(v))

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

    def state_ok(self, x, y, t, broad_phase=True):
        """Is the robot allowed at ``(x, y)`` [length] at time ``t`` [s]?

        ``broad_phase=False`` tests every obstacle (the reference :func:`check_broad_phase`
        compares with); the answer is the same.
        """
        xmin, xmax, ymin, ymax = self.domain
        if not (xmin <= x <= xmax and ymin <= y <= ymax and 0.0 <= t <= self.horizon):
            return False
        if self.at_goal(x, y) and t < self.t_wait:
            return False
        if not broad_phase:
            return bool(self.table.margin(x, y, t)[0] <= 0.0)
        rows = self.table.near_point(x, y, t)
        return rows.size == 0 or bool(self.table.margin(x, y, t, rows)[0] <= 0.0)

    def motion_ok(self, p, q, broad_phase=True):
        """Is the straight, constant-velocity motion from ``p`` to ``q`` allowed?

        ``p`` and ``q`` are ``(x, y, t)``, times in ``[0, horizon]``.  Rejects time running
        backwards and speeds above ``v_max``; then tests both ends and every grid time in
        between against the boxes, vectorized over the samples: with ``broad_phase`` (the
        default) only the (chunk, obstacle) pairs :meth:`BoxTable.near` keeps, else every
        obstacle (a coarse pass, then all samples; the reference of :func:`check_broad_phase`).
        The answer is the same.
        """
        (x0, y0, t0), (x1, y1, t1) = p, q
        duration = t1 - t0
        if duration < 0.0 or math.hypot(x1 - x0, y1 - y0) > self.v_max * duration:
            return False
        if self.at_goal(x1, y1) and t1 < self.t_wait:
            return False
        table = self.table
        # Grid times strictly inside (t0, t1): one contiguous slice of the tables.
        dt = table.dt
        k0, k1 = math.floor(t0 / dt) + 1, min(math.ceil(t1 / dt), table.t.size)
        if not broad_phase:
            if np.any(table.margin([x0, x1], [y0, y1], [t0, t1]) > 0.0):
                return False
            k = np.arange(k0, k1)
            if k.size == 0:
                return True
            f = (k * dt - t0) / duration
            x, y = x0 + f * (x1 - x0), y0 + f * (y1 - y0)
            # A coarse pass first: most rejected motions are rejected by it, at 1/COARSE
            # the cost.
            for step in (COARSE, 1):
                if np.any(table.grid_margin(x[::step], y[::step], slice(k0, k1, step)) > 0.0):
                    return False
            return True
        e0, e1 = table.chunk(t0), table.chunk(t1)
        c, o = table.near(p, q, (e0, max(e1, (k1 - 1) // CHUNK)))
        rows = np.unique(o[(c == e0) | (c == e1)])
        if rows.size and np.any(table.margin([x0, x1], [y0, y1], [t0, t1], rows) > 0.0):
            return False
        # The grid samples of each pair's chunk inside (t0, t1), flattened.
        lo, hi = np.maximum(c * CHUNK, k0), np.minimum((c + 1) * CHUNK, k1)
        n = np.maximum(hi - lo, 0)
        total = int(n.sum())
        if total == 0:
            return True
        start = np.repeat(lo - (np.cumsum(n) - n), n)
        k = start + np.arange(total)
        f = (k * dt - t0) / duration
        x, y = x0 + f * (x1 - x0), y0 + f * (y1 - y0)
        return not np.any(table.pair_margin(x, y, np.repeat(o, n), k) > 0.0)


def check_broad_phase(problem, rng=0, n=2000):
    """Assert that the broad phase changes no answer of ``state_ok`` and ``motion_ok``.

    Compares ``broad_phase=True`` with the test of every obstacle (``broad_phase=False``) on
    ``n`` random states and ``n`` random motions.  Half of the points lie near a box: a
    random obstacle at a random grid time (half of them moved off it by up to half a step),
    up to 1.5 times its ``radius`` from its centre, where the disc bound and the exact test
    disagree most; the rest anywhere in the domain and time window.  Motions start at such
    a point and last up to 0.35 of the horizon (about OMPL's range in tau), at speeds up to
    ``v_max``; some wait in place, some take no time, some end at the horizon or the goal,
    and some run backwards in time.

    Returns
    -------
    dict
        ``states``, ``motions``: how many; ``invalid_states``, ``invalid_motions``: how many
        were rejected; ``seconds_per_motion``: the mean time of one ``motion_ok`` call [s]
        with ``"all"`` obstacles and with the ``"broad"`` phase, timed call by call in
        alternating order, so that a drift in the machine's load hits both alike.
    """
    rng = np.random.default_rng(rng)
    table, horizon = problem.table, problem.horizon
    xmin, xmax, ymin, ymax = problem.domain

    def points(m):
        near = rng.random(m) < 0.5
        o = rng.integers(0, table.radius.size, m)
        k = rng.integers(0, table.t.size, m)
        r, phi = table.radius[o] * rng.uniform(0.0, 1.5, m), rng.uniform(0.0, 2.0 * np.pi, m)
        jitter = np.where(rng.random(m) < 0.5, 0.0, rng.uniform(-0.5, 0.5, m) * table.dt)
        x = np.where(near, table.xc[o, k] + r * np.cos(phi), rng.uniform(xmin, xmax, m))
        y = np.where(near, table.yc[o, k] + r * np.sin(phi), rng.uniform(ymin, ymax, m))
        t = np.where(near, table.t[k] + jitter, rng.uniform(0.0, horizon, m))
        return np.clip(x, xmin, xmax), np.clip(y, ymin, ymax), np.clip(t, 0.0, horizon)

    invalid_states = 0
    for s in map(tuple, np.column_stack(points(n))):
        answer = problem.state_ok(*s)
        assert answer == problem.state_ok(*s, broad_phase=False), (
            f"broad phase changes state_ok at {s}")
        invalid_states += not answer

    p = np.column_stack(points(n))
    duration = 0.35 * horizon * rng.random(n) ** 2
    kind = rng.random(n)
    duration[kind < 0.02] = 0.0
    speed = problem.v_max * rng.random(n)
    speed[kind < 0.12] = 0.0  # waiting (and the zero-time motions)
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    step = np.column_stack([speed * duration * np.cos(phi), speed * duration * np.sin(phi),
                            duration])
    late = p[:, 2] + duration > horizon  # these end at p instead of starting there
    q = np.where(late[:, None], p, p + step)
    p = np.where(late[:, None], p - step, p)
    end = (kind >= 0.12) & (kind < 0.13)  # end exactly at the horizon
    q[end, 2], p[end, 2] = horizon, np.maximum(horizon - duration[end], 0.0)
    goal = (kind >= 0.13) & (kind < 0.14)  # end at the goal, from half the top speed away
    q[goal, :2] = problem.goal
    p[goal, :2] = q[goal, :2] + (0.5 * problem.v_max * duration[goal, None]
                                 * np.column_stack([np.cos(phi[goal]), np.sin(phi[goal])]))
    back = kind >= 0.95  # time runs backwards
    p[back], q[back] = q[back].copy(), p[back].copy()
    p[:, :2] = np.clip(p[:, :2], [xmin, ymin], [xmax, ymax])
    q[:, :2] = np.clip(q[:, :2], [xmin, ymin], [xmax, ymax])
    p[:, 2], q[:, 2] = np.clip(p[:, 2], 0.0, horizon), np.clip(q[:, 2], 0.0, horizon)
    seconds = {"all": 0.0, "broad": 0.0}
    invalid = 0
    for i, (a, b) in enumerate(zip(map(tuple, p), map(tuple, q), strict=True)):
        answers = {}
        for broad in ((False, True) if i % 2 else (True, False)):
            t0 = time.perf_counter()
            answers[broad] = problem.motion_ok(a, b, broad_phase=broad)
            seconds["broad" if broad else "all"] += time.perf_counter() - t0
        assert answers[True] == answers[False], f"broad phase changes motion_ok of {a} -> {b}"
        invalid += not answers[True]
    return {"states": n, "motions": n, "invalid_states": invalid_states,
            "invalid_motions": invalid,
            "seconds_per_motion": {key: value / n for key, value in seconds.items()}}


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


class PlaneLengthInformed(ob.PathLengthOptimizationObjective):
    """:class:`PlaneLength` with a cost-to-go heuristic that OMPL's C++ side sees.

    The costs are plane lengths, as in :class:`PlaneLength`.  The base class's constructor
    sets the heuristic ``goalRegionCostToGo``: the goal's ``distanceGoal`` (for
    :class:`AnyTimeGoal` the plane distance) minus its threshold, which InformedRRT*'s
    rejection sampling and pruning use (module docstring, "InformedRRT*").  Its direct
    informed sampler measures (x, y, tau) and must not be used: the worker sets
    ``setInformedSampling(False)`` and ``setSampleRejection(True)``.
    """

    def stateCost(self, s):
        return ob.Cost(0.0)

    def motionCost(self, a, b):
        return ob.Cost(math.hypot(b[0] - a[0], b[1] - a[1]))

    def motionCostHeuristic(self, a, b):
        return ob.Cost(math.hypot(b[0] - a[0], b[1] - a[1]))

    def motionCostBestEstimate(self, a, b):
        return ob.Cost(math.hypot(b[0] - a[0], b[1] - a[1]))


def path_vertices(path, horizon):
    """A ``PathGeometric``'s states as ``[[t, x, y], ...]`` (t [s] from tau)."""
    out = []
    for i in range(path.getStateCount()):
        s = path.getState(i)
        out.append([s[2] * horizon, s[0], s[1]])
    return out


def run_worker(planner_name, seed, budget, scene="paper"):
    """One seeded OMPL run on ``scene`` (a ``scenario_from_spec`` spec); returns a JSON-able
    dict.  Call once per fresh process."""
    t_enter = time.perf_counter()
    ou.RNG.setSeed(seed + 1)  # before any RNG exists; OMPL refuses 0
    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    problem = SpaceTimeProblem(scenario_from_spec(scene))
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
    informed = planner_name == "InformedRRTstar"
    objective = PlaneLengthInformed(si) if informed else PlaneLength(si, problem.goal)
    pdef = ob.ProblemDefinition(si)
    pdef.addStartState(start)
    pdef.setGoal(goal)
    pdef.setOptimizationObjective(objective)

    planner = getattr(og, planner_name)(si)
    if informed:
        # Rejection sampling of the plane-length informed set (docstring, "InformedRRT*");
        # OMPL refuses both options on at once, so this order.
        planner.setInformedSampling(False)
        planner.setSampleRejection(True)
    if planner_name in ANYTIME:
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
    out = {"planner": planner_name, "scene": scene, "seed": seed,
           "ompl_seed": int(ou.RNG.getSeed()), "budget": budget, "status": str(status),
           "success": bool(pdef.hasExactSolution()),
           "range": planner.getRange(), "plan_time": plan_time, "simplify_time": 0.0,
           "setup_time": t0 - t_enter, "raw_path": None, "path": None}
    if informed:
        out["sampling"] = {"informed": planner.getInformedSampling(),
                           "rejection": planner.getSampleRejection(),
                           "tree_pruning": planner.getTreePruning(),
                           "heuristic": objective.hasCostToGoHeuristic()}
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


def run_ours(seed, name="ours", scene="paper"):
    """One of our planners on the same problem (``scene``'s scenario, boxes, v_max): a
    JSON-able dict.

    ``"ours"`` (``OURS``): a clamped cubic B-spline with 7 control points and a free arrival
    time, minimising the length, with RRT*'s budget (``plan(..., path=bspline_path(...),
    v_max=V_MAX, time_budget=OURS_BUDGET)``).
    ``"paper-length"`` (``PAPER_LENGTH``): the paper's family minimising length with DE
    (``plan(..., cost="length", minimizer="de", margin=0.003, v_max=V_MAX)``).  The path
    is recorded as ``[t, x, y]`` rows every 0.01 s (for the figure); the analysis uses the
    exact spline.  ``fallback``: whether the GA ran (``plan``'s ``fallback``, or before it
    reported one, ``nit > 0``); ``speed_bound``: the spline's speed bound [length/s].
    """
    from ellipse_planner import plan
    from ellipse_planner.cli import path_samples

    t_enter = time.perf_counter()
    sc = scenario_from_spec(scene)
    family = _our_family(sc, name)
    options = {"time_budget": OURS_BUDGET} if name == "ours" else PAPER_LENGTH
    t0 = time.perf_counter()
    res = plan(sc, rng=seed, path=family, v_max=V_MAX, **options)
    return {"planner": name, "scene": scene, "seed": seed, "budget": 0.0,
            "success": bool(res.certified),
            "plan_time": time.perf_counter() - t0, "simplify_time": 0.0,
            "setup_time": t0 - t_enter, "x": res.x.tolist(),
            "path": path_samples(family, res.x), "raw_path": path_samples(family, res.x),
            "fallback": bool(res.get("fallback", res.nit > 0)),
            "speed_bound": float(family.speed_bound(res.x)[0]),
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
        t_fine = np.arange(0.0, scenario.horizon + 1e-9, DT_FINE)  # [s]
        exact = PolylinePath(np.column_stack(
            [t_fine, family.positions(x, t_fine)[0]]))  # the spline on the fine grid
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


def launch(planner_name, seed, budget, scene="paper"):
    """Run one configuration in a fresh Python process; returns the run dict with its
    ``total_time`` [s] (launch to exit) and the 1-minute load average at launch."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", planner_name,
           str(seed), repr(budget), "--scene", scene]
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


# --- gallery mode ------------------------------------------------------------------------

def scene_configs(scene):
    """The gallery's ``(planner, budget [s])`` configurations on one scene, in run order."""
    return GALLERY_CONFIGS + (CROWD_CONFIGS if scene.startswith("gallery:crowd") else ())


def estimated_seconds(configs, seeds, setup_seconds):
    """Rough wall time [s] of a gallery run.

    Per run: the budget (ours: ``OURS_SECONDS``), ``RUN_OVERHEAD``, and twice the scene's
    set-up as the parent measured it (``setup_seconds[scene]``: the worker's box table, then
    the parent's fine-grid check of the path, which evaluates the boxes as often).
    """
    return seeds * sum((OURS_SECONDS[scene] if name in OUR_PLANNERS else budget)
                       + RUN_OVERHEAD + 2.0 * setup_seconds[scene]
                       for scene, name, budget in configs)


def gallery_rows(runs, scenes):
    """:func:`summary_rows` per scene, with the scene, the median and worst time [s]
    (``plan_time + simplify_time``) and, for ours, how many runs fell back to the GA."""
    rows = []
    for scene in scenes:
        group = [r for r in runs if r["scene"] == scene]
        for row in summary_rows(group):
            same = [r for r in group if (r["planner"], r["budget"]) == (row["planner"],
                                                                        row["budget"])]
            times = [r["plan_time"] + r["simplify_time"] for r in same]
            ours = row["planner"] in OUR_PLANNERS
            rows.append({"scene": scene, **row, "median_time": statistics.median(times),
                         "max_time": max(times),
                         "fallbacks": sum(r["fallback"] for r in same) if ours else None})
    return rows


def verdict(pair, alpha=ALPHA):
    """Ours against one OMPL configuration on one scene, from a :func:`paired_tests` row.

    ``"beats"`` when ours' median length over the paired seeds is below theirs and the
    Wilcoxon p-value is below ``alpha``, ``"loses"`` when above with such a p-value,
    ``"ties"`` otherwise; ``None`` without pairs.
    """
    if pair["n"] == 0:
        return None
    if pair["p"] < alpha and pair["median_ours"] != pair["median_theirs"]:
        return "beats" if pair["median_ours"] < pair["median_theirs"] else "loses"
    return "ties"


def paired_tests(runs, scenes):
    """Per scene, ours' lengths against each OMPL configuration's, seed by seed.

    On the seeds where both found a path: ``n`` pairs, both medians, the median difference
    (ours minus theirs) [length], ``ours_shorter`` (seeds), and the two-sided Wilcoxon
    signed-rank test of the differences (``statistic``, ``p``; p = 1 when every difference
    is 0, ``None`` without pairs), with its :func:`verdict`.
    """
    rows = []
    for scene in scenes:
        group = [r for r in runs if r["scene"] == scene and r["success"]]
        ours = {r["seed"]: r["length"] for r in group if r["planner"] == "ours"}
        others = dict.fromkeys((r["planner"], r["budget"]) for r in runs
                               if r["scene"] == scene and r["planner"] not in OUR_PLANNERS)
        for name, budget in others:
            theirs = {r["seed"]: r["length"] for r in group
                      if (r["planner"], r["budget"]) == (name, budget)}
            seeds = sorted(ours.keys() & theirs.keys())
            a, b = np.array([ours[s] for s in seeds]), np.array([theirs[s] for s in seeds])
            d = a - b
            statistic = p = None
            if d.size and np.any(d != 0.0):
                test = wilcoxon(d)
                statistic, p = float(test.statistic), float(test.pvalue)
            elif d.size:  # all ties: scipy would drop every difference (and warn)
                statistic, p = 0.0, 1.0
            row = {"scene": scene, "planner": name, "budget": budget, "n": len(seeds),
                   "seeds": seeds,
                   "median_ours": float(np.median(a)) if seeds else None,
                   "median_theirs": float(np.median(b)) if seeds else None,
                   "median_difference": float(np.median(d)) if seeds else None,
                   "ours_shorter": int(np.sum(d < 0.0)), "statistic": statistic, "p": p}
            rows.append({**row, "verdict": verdict(row)})
    return rows


def _short_label(name):
    return "**ours**" if name == "ours" else f"{name} + simplify"


def _f(v, fmt):
    return "–" if v is None else format(v, fmt)


def gallery_table(rows):
    """The gallery summary as a markdown table (fractions out of a configuration's runs)."""
    lines = ["| scene | planner | budget [s] | found | certified | fine-grid clear "
             "| median length | best length | median time [s] | worst time [s] "
             "| GA fallbacks |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        n = r["runs"]
        ours = r["planner"] in OUR_PLANNERS
        fallbacks = f"{r['fallbacks']}/{n}" if ours else "–"
        lines.append(
            f"| {r['scene']} | {_short_label(r['planner'])} "
            f"| {'–' if ours else format(r['budget'], 'g')} | {r['success']}/{n} "
            f"| {r['certified']}/{n} | {r['fine_grid_clear']}/{n} "
            f"| {_f(r['median_length'], '.4f')} | {_f(r['best_length'], '.4f')} "
            f"| {r['median_time']:.2f} | {r['max_time']:.2f} "
            f"| {fallbacks} |")
    return "\n".join(lines)


def paired_table(rows):
    """The paired tests as a markdown table."""
    lines = ["| scene | ours against | budget [s] | pairs | median ours | median theirs "
             "| median difference | ours shorter | p (Wilcoxon) | verdict |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        lines.append(
            f"| {r['scene']} | {r['planner']} + simplify | {r['budget']:g} | {r['n']} "
            f"| {_f(r['median_ours'], '.4f')} | {_f(r['median_theirs'], '.4f')} "
            f"| {_f(r['median_difference'], '+.4f')} | {r['ours_shorter']}/{r['n']} "
            f"| {_f(r['p'], '.3g')} | {r['verdict'] or '–'} |")
    return "\n".join(lines)


def _environment():
    """The machine and the versions a result ran under (for the JSON)."""
    return {"cpu_count": os.cpu_count(), "python": sys.version.split()[0],
            "numpy": np.__version__, "ompl": importlib.metadata.version("ompl"),
            "ellipse_planner": importlib.metadata.version("ellipse-planner"),
            "platform": platform.platform()}


def report_broad_phase(scene, result):
    """One stderr line on a :func:`check_broad_phase` result."""
    sec = result["seconds_per_motion"]
    print(f"{scene}: broad phase agrees on {result['states']} states and {result['motions']} "
          f"motions ({result['invalid_states']} and {result['invalid_motions']} rejected); a "
          f"motion check {sec['all'] * 1e3:.2f} ms with every obstacle, "
          f"{sec['broad'] * 1e3:.2f} ms with the broad phase ({sec['all'] / sec['broad']:.1f}x)",
          file=sys.stderr)


def run_paper(args):
    """The default mode: :data:`CONFIGS` on the paper scenario, ``args.seeds`` seeds."""
    scenario = paper_scenario()
    # The workers trust their box table and broad phase; check them once here (outside their
    # timings).
    problem = SpaceTimeProblem(scenario)
    check_table(scenario, problem.table)
    broad = check_broad_phase(problem)
    report_broad_phase("paper", broad)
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
        "broad_phase_check": broad,
        "summary": rows,
        "runs": runs,
        "load_before": load_before, "load_after": load_after,
        **_environment(),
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


def scene_info(scenario, problem, setup_seconds, broad_phase):
    """What the JSON records of a scene: its problem, uncertainty, ``t_wait`` and the
    :func:`check_broad_phase` result ``broad_phase``."""
    o = scenario.obstacles[0]
    same = len({(q.h, q.k, q.theta_bound) for q in scenario.obstacles}) == 1
    return {"n_obstacles": len(scenario.obstacles), "domain": list(scenario.domain),
            "start": list(problem.start), "goal": list(problem.goal),
            "horizon": problem.horizon, "t_wait": problem.t_wait,
            "t_earliest": problem.t_earliest,
            "h": o.h if same else None, "k": o.k if same else None,
            "theta_bound_deg": math.degrees(o.theta_bound) if same else None,
            "table_seconds": setup_seconds, "broad_phase_check": broad_phase}


def run_gallery(args):
    """``--gallery``: :func:`scene_configs` on every scene of ``args.scenes``, seed-major."""
    scenes = args.scenes or list(GALLERY_SCENES)
    scale = args.budget_scale

    def configs_of(scene_list):  # one seed's runs, in order: (scene, planner, budget [s])
        return [(scene, name, budget * scale) for scene in scene_list
                for name, budget in scene_configs(scene)]

    configs = [c for c in configs_of(scenes) if args.only in (None, c[1])]
    scenarios, info, setup_seconds = {}, {}, {}
    for scene in scenes:
        t0 = time.perf_counter()
        scenario = scenario_from_spec(scene)
        problem = SpaceTimeProblem(scenario)
        setup_seconds[scene] = time.perf_counter() - t0  # what each worker repeats
        # The workers trust their box table and broad phase; check them once here (outside
        # their timings).
        check_table(scenario, problem.table)
        broad = check_broad_phase(problem)
        scenarios[scene] = scenario
        info[scene] = scene_info(scenario, problem, setup_seconds[scene], broad)
        print(f"{scene}: {info[scene]['n_obstacles']} obstacles, t_wait "
              f"{problem.t_wait:g} s, box table {setup_seconds[scene]:.1f} s",
              file=sys.stderr)
        report_broad_phase(scene, broad)
    kept, previous = [], None
    if args.only:
        previous = json.loads(args.out.read_text())
        if previous["settings"]["budget_scale"] != scale:
            raise SystemExit(f"--only: {args.out} ran with --budget-scale "
                             f"{previous['settings']['budget_scale']}, not {scale}")
        kept = [r for r in previous["runs"]
                if not (r["planner"] == args.only and r["scene"] in scenes)]
    estimate = estimated_seconds(configs, args.seeds, setup_seconds)
    print(f"{len(configs) * args.seeds} runs ({args.seeds} seeds), estimated "
          f"{estimate / 60:.0f} min", file=sys.stderr)
    load_before = os.getloadavg()
    runs = []
    t_start = time.perf_counter()
    # Seed-major, every scene's configurations within a seed: load drift spreads over all.
    for seed in range(args.seeds):
        for scene, name, budget in configs:
            run = analyse(scenarios[scene], launch(name, seed, budget, scene))
            runs.append(run)
            length = f"{run['length']:.4f}" if run["success"] else "failed"
            ga = f", GA {'yes' if run['fallback'] else 'no'}" if name in OUR_PLANNERS else ""
            print(f"{scene} {name} {budget:g} s seed {seed}: {length}{ga}, plan "
                  f"{run['plan_time'] + run['simplify_time']:.3f} s, total "
                  f"{run['total_time']:.2f} s", file=sys.stderr)
        elapsed = time.perf_counter() - t_start
        left = elapsed / (seed + 1) * (args.seeds - seed - 1)
        print(f"seed {seed} done: {elapsed / 60:.1f} min so far, about {left / 60:.0f} min "
              f"left", file=sys.stderr)
    load_after = os.getloadavg()
    runs = kept + runs
    all_scenes = [s for s in GALLERY_SCENES if any(r["scene"] == s for r in runs)]
    order = {c: i for i, c in enumerate(configs_of(all_scenes))}  # the full run's order
    runs.sort(key=lambda r: (r["seed"], order[(r["scene"], r["planner"], r["budget"])]))
    rows, paired = gallery_rows(runs, all_scenes), paired_tests(runs, all_scenes)
    out = {
        "description": "OMPL 2.0.1 RRTConnect, RRT* and InformedRRT* against ours on the "
                       "gallery's scenes, boxes (benchmarks/bench_ompl.py docstring, "
                       "--gallery)",
        "settings": {"v_max": V_MAX, "dt_check": DT_CHECK, "dt_fine": DT_FINE,
                     "simplify_time": SIMPLIFY_TIME, "goal_threshold": GOAL_THRESHOLD,
                     "safe_set": "box", "budget_scale": scale, "alpha": ALPHA,
                     "configs": {scene: [[name, budget] for _, name, budget in
                                         configs_of([scene])] for scene in all_scenes},
                     "seeds": sorted({r["seed"] for r in runs}),
                     "informed_rrtstar": "PlaneLengthInformed objective, informed sampling "
                                         "off, sample rejection on (docstring)"},
        "scenes": dict(previous["scenes"], **info) if previous else info,
        "summary": rows,
        "paired": paired,
        "runs": runs,
        "load_before": load_before, "load_after": load_after,
        "scipy": importlib.metadata.version("scipy"),
        **_environment(),
    }
    if args.only:
        for key in ("load_before", "load_after", "platform"):
            out[key] = previous[key]
        out["rerun"] = dict(previous.get("rerun", {}), **{f"{args.only} {scene}": {
            "load_before": load_before, "load_after": load_after,
            "ellipse_planner": out["ellipse_planner"]} for scene in scenes})
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(gallery_table(rows))
    print()
    print(paired_table(paired))
    print(f"\nload average before {load_before}, after {load_after}; wrote {args.out}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gallery", action="store_true",
                        help="benchmark every gallery scene (GALLERY_SCENES) instead of the "
                             "paper scene alone")
    parser.add_argument("--scenes", nargs="+", choices=GALLERY_SCENES, metavar="SCENE",
                        help="--gallery: only these scenes (default all: "
                             + ", ".join(GALLERY_SCENES) + ")")
    parser.add_argument("--budget-scale", type=float, default=1.0,
                        help="--gallery: multiply OMPL's budgets by this (e.g. 0.05 for a "
                             "smoke test; default 1)")
    parser.add_argument("--seeds", type=int,
                        help=f"number of seeds per configuration (0..N-1; default "
                             f"{len(SEEDS)}, with --gallery {GALLERY_SEEDS})")
    parser.add_argument("--out", type=Path, help=f"JSON file to write (default "
                        f"{RESULTS.name}, with --gallery {RESULTS_GALLERY.name})")
    planners = {c[0] for c in CONFIGS + GALLERY_CONFIGS + CROWD_CONFIGS}
    parser.add_argument("--only", choices=sorted(planners),
                        help="re-run only this planner's configurations (with --gallery on "
                             "--scenes) and merge them into the existing --out file, keeping "
                             "the other runs (recorded under 'rerun' in the JSON)")
    parser.add_argument("--worker", nargs=3, metavar=("PLANNER", "SEED", "BUDGET"),
                        help=argparse.SUPPRESS)  # internal: one run in this process
    parser.add_argument("--scene", default="paper", help=argparse.SUPPRESS)  # the worker's
    args = parser.parse_args(argv)
    if args.worker:
        name, seed, budget = args.worker
        run = (run_ours(int(seed), name, args.scene) if name in OUR_PLANNERS
               else run_worker(name, int(seed), float(budget), args.scene))
        print(json.dumps(run))
        return
    if not args.gallery and (args.scenes or args.budget_scale != 1.0):
        parser.error("--scenes and --budget-scale need --gallery")
    if not args.budget_scale > 0.0:
        parser.error(f"--budget-scale must be > 0 (got {args.budget_scale})")
    mode_planners = {c[0] for c in (GALLERY_CONFIGS + CROWD_CONFIGS if args.gallery
                                    else CONFIGS)}
    if args.only not in (None, *mode_planners):
        parser.error(f"--only {args.only}: not a planner of this mode "
                     f"({', '.join(sorted(mode_planners))})")
    if args.seeds is None:
        args.seeds = GALLERY_SEEDS if args.gallery else len(SEEDS)
    if args.out is None:
        args.out = RESULTS_GALLERY if args.gallery else RESULTS
    (run_gallery if args.gallery else run_paper)(args)


if __name__ == "__main__":
    main()
