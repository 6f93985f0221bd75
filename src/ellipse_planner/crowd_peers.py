"""The planners ours is compared with in a recorded crowd (issue 22, item 5 (d) and (e)).

Importing this module registers two peers with :func:`~ellipse_planner.crowd.simulate_crowd`
(:data:`~ellipse_planner.crowd.CROWD_PLANNERS`), each behind the same interface as ours
(:class:`~ellipse_planner.crowd.CrowdPlanner`: a :class:`~ellipse_planner.crowd.Step` in, a
:class:`~ellipse_planner.crowd.Motion` out):

``"ompl"`` (:class:`OMPLPlanner`)
    OMPL's RRTConnect (Kuffner & LaValle 2000) and its path simplifier in space-time, replanning
    every step on the same growing predicted boxes as ours.  Its checks are sampled, not proved.
``"social-force"`` (:class:`SocialForcePlanner`)
    A reactive planner: the robot as one agent of the extended social force model
    (Helbing & Molnár 1995; the pedestrian interaction of Moussaïd et al. 2009), simulated by
    ``pysocialforce`` among the people it observes.  It ignores the predicted boxes.

Both libraries come from the ``bench`` extra (``pip install -e '.[bench]'``) and are imported
only when a planner is made, so this module imports without them; making a planner without its
library raises ImportError in one line naming the extra.  Neither motion is certified
(``Motion.certified`` is False).

References
----------
D. Helbing and P. Molnár, "Social force model for pedestrian dynamics", Physical Review E 51,
4282-4286 (1995).

M. Moussaïd, D. Helbing, S. Garnier, A. Johansson, M. Combe and G. Theraulaz, "Experimental
study of the behavioural mechanisms underlying self-organization in human crowds",
Proceedings of the Royal Society B 276, 2755-2762 (2009).

J. J. Kuffner and S. M. LaValle, "RRT-Connect: an efficient approach to single-query path
planning", IEEE ICRA 2000, 995-1001.

I. A. Şucan, M. Moll and L. E. Kavraki, "The Open Motion Planning Library", IEEE Robotics &
Automation Magazine 19(4), 72-82 (2012).

Y. Gao, PySocialForce 1.1.2 (MIT licence), a numpy implementation of the extended social
force model.
"""

from __future__ import annotations

import functools
import logging
import math
import sys
import time
import types

import numpy as np

from .checks import positive
from .crowd import GOAL_TOLERANCE, CrowdPlanner, Motion, register_crowd_planner
from .geometry import body_frame

__all__ = ["OMPLPlanner", "SampledBoxes", "SocialForcePlanner", "polyline_motion"]

INSTALL_BENCH = "pip install -e '.[bench]'"  # the extra both peers' libraries come from

# --- OMPL -------------------------------------------------------------------------------
OMPL_CHECK_DT = 0.02  # [s] motions are checked at every multiple of this (a sampled check)
OMPL_SOLVE_SHARE = 0.5  # RRTConnect's time limit, a share of replan_every (0.2 s of 0.4 s)
OMPL_SIMPLIFY_SHARE = 0.25  # the simplifier's time limit, a share of replan_every (0.1 s)
OMPL_GOAL_SAMPLES = 100  # goal states RRTConnect may draw in one step (maxSampleCount)
OMPL_GOAL_THRESHOLD = 1e-9  # [m] the goal region: only states at the sub-goal
OMPL_TIME_SCALE = 1.0  # OMPL's time axis is time_scale x v_max x t [m]
CHUNK = 16  # grid samples per chunk of the broad phase (0.32 s at OMPL_CHECK_DT)
SPEED_SLACK = 1e-9  # relative: a motion may exceed v_max by this much (rounding)

# --- social force -----------------------------------------------------------------------
SF_DT = 0.1  # [s] integration step of the social force model (at most; replan_every / n)
SF_CARROT = 1.0  # [m] the robot agent's goal lies this far beyond the real goal (see class)
SF_DUPLICATE = 1e-6  # [m] agents closer than this to an earlier one are left out (see class)


def polyline_motion(rows, how, certified=False):
    """A :class:`~ellipse_planner.crowd.Motion` through ``rows`` ``(n, 3)`` = ``(tau [s], x,
    y [m])``, linearly interpolated, holding the last position after the last time."""
    rows = np.asarray(rows, dtype=float)
    tau, x, y = rows[:, 0].copy(), rows[:, 1].copy(), rows[:, 2].copy()

    def positions(t):
        t = np.asarray(t, dtype=float)
        return np.stack([np.interp(t, tau, x), np.interp(t, tau, y)], axis=-1)

    return Motion(positions, how, certified)


class SampledBoxes:
    """One step's predicted boxes on a time grid, with the sampled checks the OMPL peer uses.

    The boxes are the paper's §3.1 boxes of the step's obstacles (``obstacle.box(t)``, in the
    step's local time), the convention of ``safe_set_value(obstacle, x, y, t, "box")``: a
    point is inside when ``min(a_rb - |u|, b_rb - |v|) > 0`` for some obstacle.  They are
    tabulated every ``dt`` seconds over ``[0, horizon]``; between grid times the centre,
    rotation and half-widths are interpolated linearly.

    A motion is a straight line at constant velocity between two ``(x, y, t)`` states.  It is
    allowed when time does not run backwards, its speed is at most ``v_max`` and both ends and
    every grid time in between are outside every box: a sampled check, not a proof (a person
    may cross the segment between two samples 0.02 s apart by at most 0.02 s times their
    speed).  A broad phase keeps only the obstacles near the motion: per chunk of
    :data:`CHUNK` grid samples, each obstacle's centre spans a rectangle, grown by the largest
    ``hypot(a_rb, b_rb)`` in the chunk (a disc that holds the box); an obstacle whose rectangle
    misses the motion's bounding box in every chunk the motion spans has a negative margin at
    every sample, and is skipped.

    Parameters
    ----------
    obstacles : sequence of Obstacle
        The step's predicted obstacles (local time).
    horizon : float
        [s] > 0, the look-ahead.
    v_max : float
        [m/s] > 0, the speed limit of a motion.
    dt : float
        [s] > 0, the check grid's step (rounded so that the grid ends at ``horizon``).
    """

    def __init__(self, obstacles, horizon, v_max, dt=OMPL_CHECK_DT):
        self.horizon, self.v_max = positive("horizon", horizon), positive("v_max", v_max)
        dt = positive("dt", dt)
        n = max(1, math.ceil(self.horizon / dt - 1e-9))
        self.dt = self.horizon / n
        self.t = np.arange(n + 1) * self.dt  # [s]
        rows = [np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in o.box(self.t)))
                for o in obstacles]
        # (5, O, N): xc, yc [m], theta [rad], a_rb, b_rb [m] of each obstacle at each time
        self.table = (np.array(rows, dtype=float).transpose(1, 0, 2) if rows
                      else np.zeros((5, 0, self.t.size)))
        xc, yc, _, a_rb, b_rb = self.table
        reach = np.hypot(a_rb, b_rb)  # a disc of this radius about the centre holds the box
        # chunk c covers samples c CHUNK .. (c + 1) CHUNK, the next chunk's first included:
        # a time in a chunk's last step interpolates towards it
        starts = np.arange(0, n, CHUNK)
        ends = np.minimum(starts + CHUNK, n)
        o = xc.shape[0]
        self._lo = np.empty((2, starts.size, o))
        self._hi = np.empty((2, starts.size, o))
        for c, (s, e) in enumerate(zip(starts, ends, strict=True)):
            r = reach[:, s:e + 1].max(axis=1)
            for i, centre in enumerate((xc, yc)):
                self._lo[i, c] = centre[:, s:e + 1].min(axis=1) - r - 1e-9
                self._hi[i, c] = centre[:, s:e + 1].max(axis=1) + r + 1e-9

    def _chunk(self, t):
        k = min(max(int(t / self.dt), 0), self.t.size - 2)
        return k // CHUNK

    def _near(self, x0, y0, x1, y1, c0, c1):
        """Obstacles whose rectangle meets the box of ``(x0, y0)``-``(x1, y1)`` in a chunk
        ``c0 .. c1``."""
        lo, hi = self._lo[:, c0:c1 + 1], self._hi[:, c0:c1 + 1]
        meet = ((lo[0] <= max(x0, x1)) & (hi[0] >= min(x0, x1))
                & (lo[1] <= max(y0, y1)) & (hi[1] >= min(y0, y1)))
        return np.flatnonzero(meet.any(axis=0))

    def margin(self, x, y, t, rows=None):
        """The largest box margin over the obstacles (``rows`` of them, default all) at points
        ``(x, y)`` [m] and local times ``t`` [s] (1-d, broadcast): positive inside a box,
        ``-inf`` with no obstacle."""
        x, y, t = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=float))
                                        for v in (x, y, t)))
        rows = np.arange(self.table.shape[1]) if rows is None else np.asarray(rows)
        if rows.size == 0:
            return np.full(x.shape, -np.inf)
        s = np.clip(t / self.dt, 0.0, self.t.size - 1)
        k = np.minimum(s.astype(np.intp), self.t.size - 2)
        w = s - k
        g = self.table[:, rows[:, None], k] * (1.0 - w) + self.table[:, rows[:, None], k + 1] * w
        return self._margin(x, y, *g).max(axis=0)

    @staticmethod
    def _margin(x, y, xc, yc, theta, a_rb, b_rb):
        dx, dy = x - xc, y - yc
        c, s = np.cos(theta), np.sin(theta)
        u, v = body_frame(dx, dy, c, s)
        return np.minimum(a_rb - np.abs(u), b_rb - np.abs(v))

    def state_ok(self, x, y, t):
        """Is ``(x, y)`` [m] outside every box at local time ``t`` [s] in ``[0, horizon]``?"""
        if not 0.0 <= t <= self.horizon:
            return False
        # margin() for one point, written out: OMPL asks this for every sample
        s = t / self.dt
        k = min(int(s), self.t.size - 2)
        w = s - k
        c = k // CHUNK
        lo, hi = self._lo[:, c], self._hi[:, c]
        rows = np.flatnonzero((lo[0] <= x) & (hi[0] >= x) & (lo[1] <= y) & (hi[1] >= y))
        if rows.size == 0:
            return True
        g = self.table[:, rows, k] * (1.0 - w) + self.table[:, rows, k + 1] * w
        return not np.any(self._margin(x, y, *g) > 0.0)

    def motion_ok(self, p, q):
        """Is the straight motion from ``p`` to ``q`` (``(x [m], y [m], t [s])``) allowed
        (class docstring)?"""
        (x0, y0, t0), (x1, y1, t1) = p, q
        duration = t1 - t0
        if not (0.0 <= t0 <= self.horizon and 0.0 <= t1 <= self.horizon) or duration < 0.0:
            return False
        if math.hypot(x1 - x0, y1 - y0) > self.v_max * duration * (1.0 + SPEED_SLACK):
            return False
        rows = self._near(x0, y0, x1, y1, self._chunk(t0), self._chunk(t1))
        if rows.size == 0:
            return True
        if np.any(self.margin([x0, x1], [y0, y1], [t0, t1], rows) > 0.0):
            return False
        k = np.arange(math.floor(t0 / self.dt) + 1, min(math.ceil(t1 / self.dt), self.t.size))
        if k.size == 0:
            return True
        f = (self.t[k] - t0) / duration
        x, y = x0 + f * (x1 - x0), y0 + f * (y1 - y0)
        g = self.table[:, rows[:, None], k]  # grid times: the tabulated boxes themselves
        return not np.any(self._margin(x, y, *g) > 0.0)

    def rows_ok(self, rows):
        """Is every motion of the polyline ``rows`` ``(n, 3)`` = ``(t, x, y)`` allowed?"""
        rows = np.asarray(rows, dtype=float)
        if rows.shape[0] == 1:
            return self.state_ok(rows[0, 1], rows[0, 2], rows[0, 0])
        return all(self.motion_ok((a[1], a[2], a[0]), (b[1], b[2], b[0]))
                   for a, b in zip(rows[:-1], rows[1:], strict=True))


def _import_ompl():
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as err:
        raise ImportError(f"the 'ompl' crowd planner needs OMPL (ompl 2.0.1, in the bench "
                          f"extra): {INSTALL_BENCH}") from err
    return ob, og, ou


@functools.cache
def _ompl_classes(ob, og, ou):
    """OMPL's side of :class:`OMPLPlanner`: its motion validator and goal (made once OMPL is
    imported)."""

    class TimedMotionValidator(ob.MotionValidator):
        """:meth:`SampledBoxes.motion_ok` on OMPL states ``(x, y, s)``, ``s = scale t``, whose
        ends can be reached (``reachable(x, y, t)``)."""

        def __init__(self, si, boxes, scale, reachable):
            super().__init__(si)
            self.boxes, self.scale, self.reachable = boxes, scale, reachable

        def checkMotion(self, a, b):
            v = self.scale
            p, q = (a[0], a[1], a[2] / v), (b[0], b[1], b[2] / v)
            return self.reachable(*p) and self.reachable(*q) and self.boxes.motion_ok(p, q)

    class AnyTimeGoal(ob.GoalSampleableRegion):
        """The sub-goal at any arrival time from the earliest (straight at ``v_max``) to the
        horizon; arrival times are drawn from ``gen`` (uniformly)."""

        def __init__(self, si, goal, s_range, gen):
            super().__init__(si)
            self.setThreshold(OMPL_GOAL_THRESHOLD)
            self.goal, self.s_range, self.gen = goal, s_range, gen

        def distanceGoal(self, s):
            return math.hypot(s[0] - self.goal[0], s[1] - self.goal[1])

        def sampleGoal(self, s):
            s[0], s[1] = self.goal
            s[2] = float(self.gen.uniform(*self.s_range))

        def maxSampleCount(self):
            return OMPL_GOAL_SAMPLES

        def couldSample(self):
            return True

    return TimedMotionValidator, AnyTimeGoal


class OMPLPlanner(CrowdPlanner):
    """OMPL RRTConnect + path simplification in space-time, on the growing predicted boxes.

    Each step plans afresh (RRTConnect takes no warm start) from the robot's position at
    local time 0 to the step's sub-goal (``step.scenario.goal``), in OMPL 2.0.1 as
    ``benchmarks/bench_ompl.py`` does, with these choices:

    * State space ``RealVectorStateSpace(3)`` of ``(x, y, s)``: x, y [m] bounded by the
      step's planning domain, and ``s = time_scale v_max tau`` [m], ``tau`` the local time [s]
      in ``[0, horizon]``.  ``bench_ompl.py`` uses ``t / horizon`` on its unit square; across
      metres of crowd, time at top speed (``time_scale`` = 1) makes OMPL's default distance
      weigh a second like the distance the robot can cover in it.  RRTConnect keeps its
      default range (0.2 of the space's extent).
    * State validity: outside every predicted box at that time (:class:`SampledBoxes`), and
      *reachable*: within ``v_max tau`` of the start and within ``v_max (horizon - tau)`` of
      the sub-goal.  No solution passes through any other state, so this prunes nothing that
      could be used; without it RRTConnect's trees fill with states that arrive too late to
      go anywhere, and on an empty plane (sub-goal 4.6 m away, horizon 4.8 s, 1.2 m/s,
      the loop's defaults) it found no path in 2 s in 5 of 5 seeds, with it in 0.0-1.9 s in
      5 of 5.
    * Motion validity: time runs forward, speed <= ``v_max``, both ends valid, and the
      samples every :data:`OMPL_CHECK_DT` = 0.02 s in between outside every box: a sampled
      check, not a proof.
    * Goal: the sub-goal at any arrival time in ``[|sub-goal - position| / v_max, horizon]``
      (sampled uniformly); after arrival the robot waits there.  That wait is checked only
      until the next step, when the robot replans.  When the loop says that every sub-goal
      candidate is blocked late in the look-ahead (``step.goal_free`` False), no search is
      made, as for ours.
    * Time limits: RRTConnect stops at its first exact solution or after
      :data:`OMPL_SOLVE_SHARE` x ``replan_every`` (0.2 s of 0.4 s); the simplifier
      (``PathSimplifier(si, goal).simplify``, which may also move the arrival) gets
      :data:`OMPL_SIMPLIFY_SHARE` x ``replan_every`` (0.1 s).  The simplified path is checked
      again with the same checks (the simplifier's ``checkAndRepair`` works on states
      alone); if it fails, the unsimplified path is used.
    * Seeding: each step draws one seed from ``step.gen`` and calls ``ou.RNG.setSeed`` with it
      before it makes any OMPL object; the goal's arrival times come from a numpy Generator
      of the same seed.  OMPL then reports that a seed set after its first RNG "will not lead
      to deterministic sampling" (silenced here): that holds for RNG objects that exist
      already, but the planner, its sampler and the simplifier are made afresh each step and
      take their seeds from the re-seeded generator (checked here on OMPL 2.0.1: a solve
      repeated in one process gave the same path, and so did a whole episode).  ``setSeed``
      re-seeds OMPL's seed generator for the whole process.  A run repeats, on any machine,
      only while neither time limit cuts a search short.

    The motion is the solution's ``(tau, x, y)`` states, linearly interpolated, then the wait
    at the sub-goal.  When no solution is found (time out, the start inside a box, no
    sub-goal), or its wait fails the check, the fall-back is the one ours has
    (:mod:`ellipse_planner.crowd`): ``"previous"``, the rest of the previous motion, if it
    and its wait pass this step's checks (the new prediction); else ``None``: stop in place.
    ``certified`` is always False.  :attr:`last` holds OMPL's status and the solve and
    simplify times [s] of the step.

    Parameters
    ----------
    check_dt : float
        [s] > 0, the motion check's sample spacing.
    solve_share, simplify_share : float
        > 0, the time limits as shares of ``replan_every``.
    time_scale : float
        > 0, OMPL's time axis is ``time_scale v_max tau`` [m].
    planner_range : float, optional
        RRTConnect's range in OMPL's units (default: OMPL's own, 0.2 of the extent).
    """

    name = "ompl"
    summary = ("OMPL RRTConnect + simplify in (x, y, t), replanning on the growing predicted "
               "boxes (a sampled check every 0.02 s)")
    uncertainty = "growing"

    def __init__(self, check_dt=OMPL_CHECK_DT, solve_share=OMPL_SOLVE_SHARE,
                 simplify_share=OMPL_SIMPLIFY_SHARE, time_scale=OMPL_TIME_SCALE,
                 planner_range=None):
        self._modules = _import_ompl()
        self._classes = _ompl_classes(*self._modules)
        self.check_dt = positive("check_dt", check_dt)
        self.solve_share = positive("solve_share", solve_share)
        self.simplify_share = positive("simplify_share", simplify_share)
        self.time_scale = positive("time_scale", time_scale)
        self.planner_range = (None if planner_range is None
                              else positive("planner_range", planner_range))
        self.previous = None  # (t_now [s], rows (n, 3): tau [s], x, y [m]) being executed
        self.last = {}

    def step(self, step):
        ou = self._modules[2]
        boxes = SampledBoxes(step.obstacles, step.horizon, step.v_max, self.check_dt)
        seed = int(step.gen.integers(1, 2**31 - 1))  # one draw a step, whatever happens
        level = ou.getLogLevel()
        try:
            ou.setLogLevel(ou.LogLevel.LOG_NONE)  # setSeed's "already started" error line
            ou.RNG.setSeed(seed)
            ou.setLogLevel(ou.LogLevel.LOG_ERROR)  # the planners' info and warning lines
            rows = self._solve(step, boxes, seed)
        finally:
            ou.setLogLevel(level)
        how = "plan"
        if rows is None or not _wait_ok(rows, boxes, step.replan_every):
            rows, how = self._rest_of_previous(step), "previous"
            if rows is None or not (boxes.rows_ok(rows)
                                    and _wait_ok(rows, boxes, step.replan_every)):
                self.previous = None
                return None
        self.previous = (step.t_now, rows)
        return polyline_motion(rows, how)

    def _rest_of_previous(self, step):
        if self.previous is None:
            return None
        t_prev, rows = self.previous
        rest = rows[rows[:, 0] - (step.t_now - t_prev) > 1e-9].copy()
        rest[:, 0] -= step.t_now - t_prev
        # the robot executed the previous motion exactly: it is where that motion put it now
        return np.vstack([[0.0, *step.position], rest]) if rest.size else np.array(
            [[0.0, *step.position]])

    def _solve(self, step, boxes, seed):
        """RRTConnect + simplify for one step: the path's ``(tau, x, y)`` rows, or None."""
        ob, og, _ = self._modules
        validator_cls, goal_cls = self._classes
        v, h = self.time_scale * step.v_max, step.horizon
        xmin, xmax, ymin, ymax = step.scenario.domain
        start, goal = np.asarray(step.position, dtype=float), tuple(map(float,
                                                                        step.scenario.goal))
        t_earliest = math.dist(start, goal) / step.v_max
        self.last = {"ompl_status": "no plan", "ompl_solve_seconds": 0.0,
                     "ompl_simplify_seconds": 0.0}
        # the loop's word that every sub-goal candidate is blocked late in the look-ahead
        if t_earliest > h or not getattr(step, "goal_free", True):
            return None
        space = ob.RealVectorStateSpace(3)
        bounds = ob.RealVectorBounds(3)
        for i, (lo, hi) in enumerate(((xmin, xmax), (ymin, ymax), (0.0, v * h))):
            bounds.setLow(i, lo)
            bounds.setHigh(i, hi)
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        sx, sy = start
        gx, gy = goal
        vm = step.v_max * (1.0 + SPEED_SLACK)

        def reachable(x, y, t):  # from the start by t, and the sub-goal by the horizon
            return (math.hypot(x - sx, y - sy) <= vm * t + 1e-12
                    and math.hypot(x - gx, y - gy) <= vm * (h - t) + 1e-12)

        si.setStateValidityChecker(lambda s: reachable(s[0], s[1], s[2] / v)
                                   and boxes.state_ok(s[0], s[1], s[2] / v))
        validator = validator_cls(si, boxes, v, reachable)
        si.setMotionValidator(validator)
        si.setup()
        s0 = space.allocState()
        s0[0], s0[1], s0[2] = float(start[0]), float(start[1]), 0.0
        region = goal_cls(si, goal, (v * t_earliest, v * h), np.random.default_rng(seed))
        pdef = ob.ProblemDefinition(si)
        pdef.addStartState(s0)
        pdef.setGoal(region)
        planner = og.RRTConnect(si)
        if self.planner_range is not None:
            planner.setRange(self.planner_range)
        planner.setProblemDefinition(pdef)
        planner.setup()
        ptc = ob.plannerOrTerminationCondition(
            ob.timedPlannerTerminationCondition(self.solve_share * step.replan_every),
            ob.exactSolnPlannerTerminationCondition(pdef))
        t0 = time.perf_counter()
        status = planner.solve(ptc)
        self.last.update(ompl_status=str(status), ompl_solve_seconds=time.perf_counter() - t0)
        if not pdef.hasExactSolution():
            return None
        path = pdef.getSolutionPath()
        raw = _path_rows(path, v)
        t0 = time.perf_counter()
        og.PathSimplifier(si, region).simplify(path, self.simplify_share * step.replan_every)
        self.last["ompl_simplify_seconds"] = time.perf_counter() - t0
        simple = _path_rows(path, v)
        for rows in (simple, raw):
            if rows[0, 0] == 0.0 and np.allclose(rows[0, 1:], start) and boxes.rows_ok(rows):
                return rows
        return None


def _wait_ok(rows, boxes, until):
    """Is the wait at the end of ``rows`` ``(n, 3)`` = ``(tau, x, y)`` clear until local time
    ``until`` [s] (the next step)?"""
    t, x, y = rows[-1]
    return t >= until or boxes.motion_ok((x, y, t), (x, y, until))


def _path_rows(path, scale):
    """A ``PathGeometric``'s states ``(x, y, scale tau)`` as ``(tau [s], x, y [m])`` rows.  A
    state at the time of the one before it is at its place too (the speed limit): dropped."""
    rows = np.array([[path.getState(i)[2] / scale, path.getState(i)[0], path.getState(i)[1]]
                     for i in range(path.getStateCount())], dtype=float)
    return rows[np.r_[True, np.diff(rows[:, 0]) > 0.0]]


_SF_WARM = False  # pysocialforce's functions are cached and compiled in this process


def _import_pysocialforce():
    """``pysocialforce``, imported quietly.

    pysocialforce 1.1.2's ``utils/logging.py``, run on import, sets Python's *root* logger
    to DEBUG with a console handler (numba's compiler then prints megabytes of debug lines)
    and opens ``file.log`` in the working directory.  That module only defines ``logger``
    and ``timeit``, so the first import puts a quiet stand-in with those two names in its
    place (a ``"pysocialforce"`` logger and a no-op decorator); the model's code is
    unchanged.  If pysocialforce was imported before, that has happened already and is left
    as it is.
    """
    stand_in = None
    if "pysocialforce" not in sys.modules:
        stand_in = types.ModuleType("pysocialforce.utils.logging")
        stand_in.logger = logging.getLogger("pysocialforce")
        stand_in.timeit = lambda f: f
        sys.modules.setdefault("pysocialforce.utils.logging", stand_in)
    try:
        import pysocialforce
    except ImportError as err:
        if stand_in is not None and sys.modules.get("pysocialforce.utils.logging") is stand_in:
            del sys.modules["pysocialforce.utils.logging"]
        raise ImportError(f"the 'social-force' crowd planner needs pysocialforce 1.1.2 (in "
                          f"the bench extra): {INSTALL_BENCH}") from err
    return pysocialforce


def _social_force_positions(psf, state, robot_speed, dt, n):
    """Simulate ``n`` steps of ``dt`` [s] of pysocialforce's model from ``state`` ``(m, 6)``
    (row 0 the robot, desired and top speed ``robot_speed`` [m/s]); the robot's positions
    ``(n + 1, 2)`` [m]."""
    sim = psf.Simulator(state)
    peds = sim.peds
    peds.step_width = dt  # [s] 1.1.2 reads it from the wrong table and would use 0.4 s
    # Its desired and top speed are max_speed_multiplier x each agent's initial speed, and
    # are recomputed from initial_speeds at every step.
    peds.initial_speeds = np.array(peds.initial_speeds, dtype=float)
    peds.initial_speeds[0] = robot_speed / peds.max_speed_multiplier
    peds.max_speeds = peds.max_speed_multiplier * peds.initial_speeds
    sim.step(n)
    return np.asarray(sim.get_states()[0])[:, 0, :2]


class SocialForcePlanner(CrowdPlanner):
    """A reactive peer: the robot as one agent of the extended social force model.

    The model (Helbing & Molnár 1995; the extended model with the pedestrian interaction of
    Moussaïd et al. 2009) accelerates each agent towards its goal at its desired speed with
    relaxation time 0.5 s, and repels it from every other agent with a force that decays
    exponentially with their distance, scaled along the pair's relative motion.  It is
    simulated by ``pysocialforce`` 1.1.2 (``Simulator(state).step(n)``) with that library's
    default parameters, written in its code (``DefaultConfig``; no toml file): desired force
    factor 1, relaxation time 0.5 s; social force factor 5.1, lambda 2, gamma 0.35, n 2,
    n' 3; no obstacles (the recorded scenes have none), no groups.  Each step:

    * the robot is agent 0 at its position with its velocity; its desired and top speed are
      ``v_max`` [m/s];
    * every person tracked now (``step.people``) is an agent at their observed position with
      their filter's velocity, walking towards ``position + velocity x horizon`` at up to
      1.3 x their current speed (the library's rule: its desired speed is 1.3 x the initial
      one); a person standing still stays.  In the model the people react to the robot; the
      recorded people do not (the loop replays them);
    * the model runs ``replan_every`` seconds in steps of at most :data:`SF_DT` = 0.1 s
      (pysocialforce's explicit Euler step), and the robot's positions, linearly
      interpolated, are the motion.  Each step of the robot is clipped to ``v_max``.

    Departures, all because of how pysocialforce 1.1.2 is written: an agent stops dead
    within 0.5 m of its goal, so the robot agent's goal is :data:`SF_CARROT` = 1 m beyond
    the real one (on the line from the robot), and the motion stops where it first comes
    within ``GOAL_TOLERANCE / 2`` of the real goal; two agents at one point with one velocity
    give a 0/0 in the model's force, so an agent within :data:`SF_DUPLICATE` of an earlier one
    (the robot first) is left out; the time step must be set on the simulator's state
    (``peds.step_width``), as the library reads it from the wrong part of its config.

    The model knows no body sizes (only distances between centres), ignores the predicted
    boxes (``uncertainty = "nominal"``), never fails and never stops on purpose: it has no
    fall-back.  ``certified`` is always False.

    pysocialforce's helpers are numba functions, compiled on first use: 8-30 s here,
    depending on the load.  The first planner made in a process turns on numba's on-disk
    cache for them (what ``@njit(cache=True)`` does; here numba keeps it in the library's
    ``__pycache__``) and runs the model once on made-up agents, so that the loop times no
    compilation; once cached, that takes 1-2 s.  pysocialforce's import is quieted
    (:func:`_import_pysocialforce`).
    """

    name = "social-force"
    summary = ("the extended social force model (pysocialforce): the robot one agent among "
               "the observed people, reactive, no predicted boxes")
    uncertainty = "nominal"

    def __init__(self, dt=SF_DT):
        global _SF_WARM
        self._psf = _import_pysocialforce()
        self.dt = positive("dt", dt)
        self.last = {}
        if not _SF_WARM:
            # numba's on-disk cache, then compile now, before the loop times a step (class)
            for f in vars(self._psf.utils.stateutils).values():
                if hasattr(f, "enable_caching"):  # a numba dispatcher
                    f.enable_caching()
            # numba compiles per argument layout: a lone agent's (1, 2) slices are contiguous,
            # many agents' are not, so both are compiled
            for m in (1, 3):
                state = np.column_stack([np.arange(m, dtype=float) * 2.0, np.zeros(m),
                                         np.ones(m), np.zeros(m),
                                         np.arange(m, dtype=float) * 2.0 + 5.0, np.zeros(m)])
                _social_force_positions(self._psf, state, 1.0, 0.1, 2)
            _SF_WARM = True

    def step(self, step):
        pos = np.asarray(step.position, dtype=float)
        goal = np.asarray(step.goal, dtype=float)
        to_goal = goal - pos
        dist = float(np.hypot(*to_goal))
        n = max(1, math.ceil(step.replan_every / self.dt - 1e-9))
        dt = step.replan_every / n  # [s]
        tau = np.arange(n + 1) * dt
        if dist <= 0.5 * GOAL_TOLERANCE:
            return polyline_motion(np.column_stack([tau, np.repeat(pos[None], n + 1, 0)]),
                                   "social force")
        _, xy, vel = step.people
        xy, vel = np.asarray(xy, dtype=float), np.asarray(vel, dtype=float)
        carrot = goal + to_goal / dist * SF_CARROT
        agents = np.vstack([np.r_[pos, step.velocity, carrot],
                            np.column_stack([xy, vel, xy + vel * step.horizon])])
        agents = agents[_distinct(agents[:, :2])]
        traj = _social_force_positions(self._psf, np.ascontiguousarray(agents), step.v_max, dt,
                                       n)
        if not np.all(np.isfinite(traj)):
            raise RuntimeError("pysocialforce returned a non-finite robot position")
        traj = _clip_speed(traj, step.v_max * dt)
        rows = _stop_at_goal(np.column_stack([tau, traj]), goal, 0.5 * GOAL_TOLERANCE)
        self.last = {"social_force_agents": int(agents.shape[0])}
        return polyline_motion(rows, "social force")


def _distinct(xy):
    """Rows of ``xy`` farther than :data:`SF_DUPLICATE` from every earlier row (row 0 kept)."""
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    close = np.tril(d <= SF_DUPLICATE, k=-1)
    return ~close.any(axis=1)


def _clip_speed(traj, step_max):
    """``traj`` ``(n, 2)`` with every step no longer than ``step_max`` [m] (shortened along
    itself), re-summed from the first point."""
    d = np.diff(traj, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    scale = np.minimum(1.0, step_max * (1.0 - SPEED_SLACK) / np.where(length > 0, length, 1.0))
    return np.vstack([traj[:1], traj[0] + np.cumsum(d * scale[:, None], axis=0)])


def _stop_at_goal(rows, goal, radius):
    """``rows`` ``(n, 3)`` = ``(tau, x, y)`` cut at the closest approach to ``goal`` on the
    first segment that comes within ``radius`` [m] of it (then holding there)."""
    p0, p1 = rows[:-1, 1:], rows[1:, 1:]
    d = p1 - p0
    dd = np.sum(d * d, axis=1)
    s = np.clip(np.sum((goal - p0) * d, axis=1) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    closest = p0 + s[:, None] * d
    hit = np.flatnonzero(np.hypot(*(closest - goal).T) <= radius)
    if hit.size == 0:
        return rows
    i = int(hit[0])
    t = rows[i, 0] + s[i] * (rows[i + 1, 0] - rows[i, 0])
    return np.vstack([rows[:i + 1], [t, *closest[i]]])


for _cls in (OMPLPlanner, SocialForcePlanner):
    register_crowd_planner(_cls.name, _cls)
