"""Through a real crowd: receding-horizon planning among recorded pedestrians (issue 22).

Beyond the paper.  The paper's obstacles are known for all time up to fixed bounds.  In a
crowd the robot knows only where people *were*: here it replays a recorded ETH/UCY scene
(:mod:`ellipse_planner.tracks`), and every ``replan_every`` seconds

1. observes the people tracked at that moment (optionally with Gaussian noise on the
   positions), and fits each one's constant-velocity Kalman filter to their last
   :data:`OBSERVED_FRAMES` observations (:func:`~ellipse_planner.prediction.fit_track`, with
   the noise fitted on the *other* scenes, leave one scene out);
2. turns each prediction into an obstacle whose bounds grow with the look-ahead
   (:func:`~ellipse_planner.prediction.predicted_obstacle`: the body ellipse grown by the
   robot's radius, ``h, k = z sigma_x, z sigma_y``, ``Theta`` from the heading's spread);
3. plans from where it is, over the next ``horizon`` seconds, to a sub-goal on the way to its
   goal (:func:`subgoal`), warm-started from the previous plan, and certifies the plan in
   continuous time against the predicted boxes (:func:`~ellipse_planner.planner.plan`);
4. executes the plan until the next step.

The people replay as they walked: they do not react to the robot (as in SocNavBench, the
social-navigation benchmark on the same data).  The robot is a holonomic disc of radius
``robot_radius`` whose speed is at most ``v_max``; no acceleration limit is modelled, so each
plan starts from the robot's position (its velocity may change at a replanning step, within
the speed limit).

The plan of a step is a complete, certified trajectory over the look-ahead: it reaches the
sub-goal and waits there until the end of the look-ahead, and the wait is checked too.  When
no plan is certified, the fall-back is, in this order (:data:`FALLBACKS`):

``"previous"``
    the previous plan, re-fitted onto the new step's family, if that is certified against
    the *new* prediction;
``"short"``
    a plan over :data:`SHORT_LOOKAHEAD` of the look-ahead (half: the predicted sets are
    smaller there) to a sub-goal within that look-ahead's reach, certified over it;
``"wait"``
    stand still where the robot is, when that is certified against the new prediction over
    the look-ahead, or else over half of it (no acceleration limit: braking is immediate);
``"stop"``
    stand still all the same.  This is not certified; a collision while stopped is counted
    apart from one while moving.

When every sub-goal candidate lies in a predicted set late in the look-ahead, no plan can end
there and the search is skipped (``Step.goal_free``); so it is when the robot stands inside a
predicted set already (``Step.start_free``: a person came closer than the box allows), where
no plan from here can be certified.

Scores per episode (:class:`CrowdResult`, the keys SocNavBench scores): success (the goal
within :data:`GOAL_TOLERANCE` before the time limit), collisions with the recorded people
split into robot moving and robot stopped, the smallest clearance, the time to the goal, the
path length, planning time per step (median and max) and the share of steps that met the
``replan_every`` deadline.  Collisions are checked in continuous time on the interpolated
positions: between two instants ``CHECK_DT`` apart both the robot and the person move on
straight lines, and the smallest distance of two points moving linearly is computed exactly.
A person is scored as the disc of radius ``max(body)`` about their recorded position, which
holds the body ellipse at any heading.

Planning time depends on the machine.  By default a late plan is still used
(``enforce_deadline=False``), so an episode's trajectory is the same on every machine, and the
share of steps that met the deadline is reported; with ``enforce_deadline=True`` a plan that
took longer than ``replan_every`` is discarded and the fall-back applies.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time

import numpy as np

from .checks import check_rng, nonneg_number, positive, register
from .paths import bspline_path
from .planner import plan
from .prediction import BODY_SEMI_AXES, fit_noise, fit_track, predicted_obstacle
from .refine import fit_to_samples
from .scenario_model import Scenario
from .tracks import DT, SCENES, Tracks, load_tracks
from .uncertainty import Bounded

__all__ = ["CROWD_PLANNERS", "FALLBACKS", "CrowdPlanner", "CrowdResult", "Episode", "Motion",
           "SmoothPlanner", "Step", "episodes", "predicted_people", "register_crowd_planner",
           "scene_noise", "simulate_crowd", "subgoal"]

OBSERVED_FRAMES = 8  # observations a filter is fitted to (3.2 s, the ETH/UCY protocol)
GOAL_TOLERANCE = 0.2  # [m] the goal is reached within this distance
CHECK_DT = 0.02  # [s] the executed trajectory's spacing for the collision check
TRAJECTORY_DT = 0.1  # [s] spacing of the trajectory rows an episode reports
STOPPED_SPEED = 0.05  # [m/s] below this the robot counts as stopped
FALLBACKS = ("previous", "short", "wait", "stop")
#: The planners of :func:`simulate_crowd` by name: ``name -> factory() -> CrowdPlanner``
#: (:func:`register_crowd_planner`).
CROWD_PLANNERS = {}
#: [s] the look-ahead a step plans over by default: four replanning periods.  Not the
#: protocol's 4.8 s: on these scenes the predicted sigma reaches about 1 m by then, so a
#: person's box is about 2.5 m from its centre to its side and a crowd's boxes close every way
#: through.  At 2.4 s the boxes still engulfed the robot in students001's standing groups
#: (14 of its 20 benchmark episodes reached the goal, against 18 at 1.6 s; README).
DEFAULT_HORIZON = 1.6
CONSTANT_LOOKAHEAD = 1.0  # [s] the look-ahead whose uncertainty "constant" holds for all time
SUBGOAL_SPEED = 0.8  # the sub-goal lies this share of v_max * horizon ahead, at most
PLAN_MARGIN = 2.0  # [m] the planning domain: the robot and its sub-goal, padded by this
WARM_SPEED = 0.9  # the warm start keeps to this share of v_max (the refinement aims inside)
#: The seed routes a step tries (plan's seed_routes): all but "fine", the half-spacing lattice,
#: whose eight-fold work a 0.4 s step cannot afford; the same on every machine, unlike a
#: time budget.  Nor "detour", the near-direct bends (issue 19): it came after the crowd
#: benchmark, which was measured without it.
STEP_ROUTES = ("direct", "shortest", "brisk", "another route", "wide berth")
#: Newton iterations of a step's refinements (the last weight's, each earlier one's): a step
#: has 0.4 s, and a capped refinement is certified like any other (plan's refine_iterations)
STEP_ITERATIONS = (25, 25)
#: The second try of a step whose plan failed: this share of the look-ahead (the predicted
#: sets are smaller there), to a sub-goal within its reach; "short" among the fall-backs.
SHORT_LOOKAHEAD = 0.5
SHORT_ROUTES = STEP_ROUTES  # the seed routes of that second try


@dataclasses.dataclass(frozen=True)
class Step:
    """What a crowd planner is given at one step of :func:`simulate_crowd`.

    ``t_now`` [s] is on the recording's clock; every time a planner deals in is local,
    ``tau = t - t_now``.  ``people`` are the ids, observed positions ``(m, 2)`` [m] and the
    filters' velocities ``(m, 2)`` [m/s] of everyone tracked now; ``obstacles`` their
    predictions over ``[0, horizon]`` (local time) as the planner asked for them
    (:attr:`CrowdPlanner.uncertainty`), and ``scenario`` the step's planning problem: those
    obstacles, from the robot's position to the sub-goal, horizon ``horizon``; ``goal_free``
    is False when every sub-goal candidate lies in a predicted set late in the look-ahead
    (:func:`subgoal`), so that no plan can end there; ``start_free`` is False when the robot's
    position is inside a predicted set now (local time 0), so that no plan from it can be
    certified.
    """

    t_now: float
    position: np.ndarray
    velocity: np.ndarray
    goal: np.ndarray
    people: tuple
    obstacles: tuple
    scenario: Scenario
    goal_free: bool
    v_max: float
    horizon: float
    replan_every: float
    robot_radius: float
    gen: np.random.Generator
    start_free: bool = True


@dataclasses.dataclass(frozen=True)
class Motion:
    """A planner's answer: ``positions(tau) -> (n, 2)`` [m] at local times ``tau`` [s] in
    ``[0, replan_every]`` (starting at the robot's position), ``how`` (a short label: the
    plan, or which fall-back), and ``certified`` (proved clear of the predicted sets on the
    whole look-ahead)."""

    positions: object
    how: str
    certified: bool


class CrowdPlanner:
    """Interface of a planner for :func:`simulate_crowd`: one instance per episode.

    ``uncertainty`` says which predicted obstacles it is given: ``"growing"`` (the filter's
    bounds at each look-ahead), ``"constant"`` (those of a :data:`CONSTANT_LOOKAHEAD` look-
    ahead, held), or ``"nominal"`` (none).  :meth:`step` returns the :class:`Motion` to
    execute until the next step; ``None`` means stop where the robot is.
    """

    name = None
    summary = ""
    uncertainty = "growing"

    def step(self, step):
        raise NotImplementedError


def register_crowd_planner(name, factory):
    """Add ``factory() -> CrowdPlanner`` to :data:`CROWD_PLANNERS` (a taken name is a
    ValueError, as in every registry of the package)."""
    if not callable(factory):
        raise TypeError(f"factory must be callable (got {factory!r})")
    return register(CROWD_PLANNERS, name, factory, "crowd planner")


class SmoothPlanner(CrowdPlanner):
    """Ours: the smooth family (:func:`~ellipse_planner.paths.bspline_path`) planned by the
    seed stage alone (strategy ``"lattice"``, no GA: the loop has its own fall-backs),
    warm-started from the previous plan re-fitted onto the step's family, certified against
    the predicted sets over the look-ahead; else the previous plan re-fitted, if *it* is
    certified against the new prediction; else stop (module docstring)."""

    name = "ours"
    summary = "smooth paths certified against the growing predicted boxes"

    def __init__(self, uncertainty="growing", order=4, control_points=7,
                 iterations=STEP_ITERATIONS):
        self.uncertainty, self.order, self.control_points = uncertainty, order, control_points
        self.iterations = iterations
        self.previous = None  # (t_now, family, x) of the plan being executed
        self.last = {}

    def _plan(self, sc, step, x0, routes=None, family=None):
        """``(res or None, family)``: the seed stage from the robot to ``sc.goal`` (in
        ``family``, if given: the one built for ``sc``)."""
        if family is None:
            family = bspline_path(sc, order=self.order, control_points=self.control_points)
        try:
            return plan(sc, rng=step.gen, path=family, v_max=step.v_max, cost="length", x0=x0,
                        strategy="lattice", refine_iterations=self.iterations,
                        seed_routes=STEP_ROUTES if routes is None else routes), family
        except ValueError:  # e.g. the sub-goal out of reach at v_max: no plan
            return None, family

    def _wait(self, sc, step):
        """Standing still where the robot is, if that is certified over ``sc``'s horizon."""
        here = tuple(step.position)
        still = dataclasses.replace(sc, start=here, goal=here)
        fam = bspline_path(still, order=self.order, control_points=self.control_points)
        m = fam.n_control - 2
        x = np.r_[[here[0]] * m, [here[1]] * m, [fam.t_goal]]
        return _certified(still, fam, x, step.v_max)

    def step(self, step):
        sc = step.scenario
        family = bspline_path(sc, order=self.order, control_points=self.control_points)
        x_warm = (_refit(self.previous, step.t_now, family, sc, step.v_max)
                  if self.previous is not None else None)
        res, how = None, None
        self.last = {"route": None, "lookahead": step.horizon}
        if step.goal_free and step.start_free:  # else no plan can be certified: do not search
            res, family = self._plan(sc, step, x_warm, family=family)
            if res is not None and res.certified:
                how = "plan"
        if how is None and x_warm is not None and _certified(sc, family, x_warm, step.v_max):
            x, how = x_warm, "previous"
        short = SHORT_LOOKAHEAD * step.horizon
        if how is None and step.start_free and short >= step.replan_every - 1e-9:
            # the second try: half the look-ahead, where the predicted sets are smaller, to a
            # sub-goal within its reach (the domain, padded about the first one, holds it)
            sub, free = subgoal(step.position, step.goal, SUBGOAL_SPEED * step.v_max * short,
                                _blocked(step.obstacles, short))
            if free:
                sc_short = dataclasses.replace(sc, goal=tuple(sub), horizon=short)
                res, family = self._plan(sc_short, step, None, SHORT_ROUTES)
                if res is not None and res.certified:
                    how = "short"
                    self.last["lookahead"] = short
        if how in ("plan", "short"):
            x = np.asarray(res.x, dtype=float)
            self.last["route"] = next((e["route"] for e in res.seed_routes if e.get("chosen")),
                                      None)
        if how is None:
            self.previous = None
            for horizon in (step.horizon, short):
                if horizon >= step.replan_every - 1e-9 and self._wait(
                        dataclasses.replace(sc, horizon=horizon), step):
                    self.last["lookahead"] = horizon
                    point = np.asarray(step.position)
                    return Motion(lambda tau, p=point: np.repeat(p[None], np.size(tau), 0),
                                  "wait", True)
            self.last["lookahead"] = 0.0
            return None
        self.previous = (step.t_now, family, x)
        return Motion(lambda tau, f=family, x=x: f.positions(x[None], tau)[0], how, True)


for _name, _unc, _summary in (
        ("ours", "growing", SmoothPlanner.summary),
        ("constant", "constant", "the same against constant boxes: the uncertainty of a 1 s "
                                 "look-ahead, held (the paper's model)"),
        ("nominal", "nominal", "the same against the predicted body ellipses, with no "
                               "uncertainty")):
    register_crowd_planner(_name, functools.partial(SmoothPlanner, _unc))
    CROWD_PLANNERS[_name].summary = _summary


@dataclasses.dataclass(frozen=True)
class Episode:
    """A start and goal across a scene at a busy moment (:func:`episodes`).

    ``t_start`` [s] is on the recording's clock (frame / 25); ``start``, ``goal`` [m].
    """

    scene: str
    index: int
    t_start: float
    start: tuple
    goal: tuple
    time_limit: float

    def to_dict(self):
        return {"scene": self.scene, "episode": self.index, "t_start": self.t_start,
                "start": list(self.start), "goal": list(self.goal),
                "time_limit": self.time_limit}


def _tracks(scene):
    return scene if isinstance(scene, Tracks) else load_tracks(scene)


def episodes(scene, n, *, seed=0, distance=(8.0, 14.0), v_max=1.2, clear=1.0,
             busy_quantile=0.75):
    """``n`` seeded start/goal pairs across ``scene`` at busy moments, through the main flow.

    A moment is busy when at least the ``busy_quantile`` quantile of the frames' head counts
    are tracked.  At a busy moment ``t``, the main flow is the principal axis of the people's
    velocities around ``t``; start and goal lie on a line along it through the people's
    centroid, ``distance`` [m] apart (drawn uniformly), the robot walking with or against the
    flow (drawn), and both at least ``clear`` [m] from everyone tracked at ``t``.  The moment
    leaves the recording's remaining time for ``time_limit = 2 distance / v_max + 10`` s.
    The same ``(scene, n, seed)`` always gives the same episodes.
    """
    tracks = _tracks(scene)
    n = int(n)
    if n < 0:
        raise ValueError(f"n must be >= 0 (got {n})")
    gen = check_rng(seed)
    frames = np.unique(tracks.frame)
    counts = np.bincount(np.searchsorted(frames, tracks.frame), minlength=frames.size)
    busy = frames[counts >= np.quantile(counts, busy_quantile)] / 25.0
    t_end = tracks.frame.max() / 25.0
    lo, hi = tracks.xy.min(axis=0), tracks.xy.max(axis=0)
    out = []
    for _ in range(1000 * max(n, 1)):
        if len(out) == n:
            break
        d = float(gen.uniform(*distance))
        limit = 2.0 * d / v_max + 10.0
        cand = busy[busy + limit <= t_end]
        if cand.size == 0:
            raise ValueError(f"{tracks.name}: no busy moment leaves {limit:.0f} s of recording")
        t = float(cand[gen.integers(cand.size)])
        ids, xy = tracks.present(t)
        # the velocities of the people tracked at t and still at t + DT
        later = [i for i, pid in enumerate(ids) if tracks[pid].times[-1] >= t + DT]
        if len(later) < 2:
            continue
        vel = np.array([[np.interp(t + DT, tracks[ids[i]].times, tracks[ids[i]].xy[:, a])
                         for a in (0, 1)] for i in later]) - xy[later]
        vel /= DT
        _, v = np.linalg.eigh(vel.T @ vel)
        axis = v[:, -1] * (1.0 if gen.random() < 0.5 else -1.0)
        centre = xy.mean(axis=0) + gen.uniform(-1.0, 1.0) * np.array([-axis[1], axis[0]])
        start, goal = centre - 0.5 * d * axis, centre + 0.5 * d * axis
        if np.any(start < lo) or np.any(start > hi) or np.any(goal < lo) or np.any(goal > hi):
            continue
        if np.min(np.hypot(*(xy - start).T)) < clear or np.min(np.hypot(*(xy - goal).T)) < clear:
            continue
        out.append(Episode(tracks.name, len(out), t, tuple(np.round(start, 6).tolist()),
                           tuple(np.round(goal, 6).tolist()), limit))
    if len(out) < n:
        raise ValueError(f"{tracks.name}: found only {len(out)} of {n} episodes")
    return out


@functools.lru_cache(maxsize=16)
def scene_noise(name):
    """The filter's ``(q, r)`` for a vendored scene: fitted on the other four (leave one
    scene out, :func:`~ellipse_planner.prediction.fit_noise`); for any other track file,
    on all five."""
    others = [load_tracks(s) for s in SCENES if s != name]
    fit = fit_noise(others)
    return float(fit.q), float(fit.r)


def subgoal(position, goal, reach, blocked=None, n_try=(1.0, 0.75, 0.5, 0.25),
            angles_deg=(0.0, 25.0, -25.0, 50.0, -50.0), evade_share=(0.5, 0.25),
            evade_deg=(90.0, -90.0, 135.0, -135.0, 180.0)):
    """The point to plan to: ``reach`` [m] towards ``goal`` (or the goal, if nearer).

    ``blocked(points) -> bool array`` says which candidate points are unusable (inside a
    predicted set late in the look-ahead); the candidates are tried nearest to the straight
    way first: the shares ``n_try`` of ``reach`` along the line, then turned by
    ``angles_deg``; then, when every one of those is blocked, a step aside or back, as a
    pedestrian makes way: the shares ``evade_share`` of ``reach`` turned by ``evade_deg``.
    Returns ``(point, free)``: the first free one and True, or the first candidate and False
    if none is free.
    """
    p, g = np.asarray(position, dtype=float), np.asarray(goal, dtype=float)
    d = float(np.hypot(*(g - p)))
    if d <= reach and (blocked is None or not blocked(g[None])[0]):
        return g, True
    heading = math.atan2(*(g - p)[::-1]) if d > 0 else 0.0
    cands = []
    for shares, angles in ((n_try, angles_deg), (evade_share, evade_deg)):
        for share in shares:
            for ang in angles:
                r = min(d, reach) * share
                a = heading + math.radians(ang)
                cands.append(p + r * np.array([math.cos(a), math.sin(a)]))
    cands = np.array(cands)
    if blocked is None:
        return cands[0], True
    free = ~np.asarray(blocked(cands), dtype=bool)
    return (cands[int(np.argmax(free))], True) if free.any() else (cands[0], False)


@dataclasses.dataclass
class CrowdResult:
    """One episode's outcome (:func:`simulate_crowd`); :meth:`to_dict` is the JSON object."""

    episode: Episode
    planner: str
    success: bool
    time_to_goal: float
    path_length: float
    min_clearance: float
    collisions_moving: int
    collisions_stopped: int
    plan_seconds: list
    deadline_met: float
    fallbacks: dict
    trajectory: np.ndarray  # (n, 3): t [s], x, y [m] every TRAJECTORY_DT
    robot_radius: float
    body_semi_axes: tuple
    settings: dict
    plans: list = dataclasses.field(default_factory=list, repr=False)

    @property
    def plan_seconds_median(self):
        return float(np.median(self.plan_seconds)) if self.plan_seconds else 0.0

    @property
    def plan_seconds_max(self):
        return float(np.max(self.plan_seconds)) if self.plan_seconds else 0.0

    def to_dict(self):
        return {**self.episode.to_dict(), "planner": self.planner,
                "success": bool(self.success), "time_to_goal": self.time_to_goal,
                "path_length": self.path_length, "min_clearance": self.min_clearance,
                "collisions_moving": int(self.collisions_moving),
                "collisions_stopped": int(self.collisions_stopped),
                "plan_seconds_median": self.plan_seconds_median,
                "plan_seconds_max": self.plan_seconds_max,
                "deadline_met": self.deadline_met, "cycles": len(self.plan_seconds),
                "fallbacks": dict(self.fallbacks), "robot_radius": self.robot_radius,
                "body_semi_axes": list(self.body_semi_axes), **self.settings,
                "trajectory": np.round(self.trajectory, 4).tolist()}


def predicted_people(tracks, t_now, *, q, r, z=2.0, horizon=DEFAULT_HORIZON, robot_radius=0.3,
                     body=BODY_SEMI_AXES, uncertainty="growing", gen=None, noise=0.0,
                     reach_of=np.inf, position=(0.0, 0.0)):
    """The people of one step: ``(ids, xy, velocities)`` as observed at ``t_now`` [s], and
    the obstacles of those within ``reach_of`` [m] of ``position``, predicted over
    ``horizon`` [s] and expressed in the step's local time ``t - t_now``, with the bounds
    ``uncertainty`` asks for (``"growing"``, ``"constant"`` or ``"nominal"``,
    :class:`CrowdPlanner`).  ``noise`` [m] is the observation noise drawn from ``gen``."""
    if uncertainty not in ("growing", "constant", "nominal"):
        raise ValueError(f"uncertainty must be 'growing', 'constant' or 'nominal' (got "
                         f"{uncertainty!r})")
    position = np.asarray(position, dtype=float)
    obstacles, ids, seen_xy, vel = [], [], [], []
    for p in tracks.people:
        if not (p.times[0] <= t_now + 1e-9 and p.times[-1] >= t_now - 1e-9):
            continue
        seen = p.times <= t_now + 1e-9
        times, xy = p.times[seen][-OBSERVED_FRAMES:], p.xy[seen][-OBSERVED_FRAMES:]
        if noise:
            xy = xy + gen.normal(0.0, noise, size=xy.shape)
        # (t_now within rounding of a frame time counts as that frame)
        state = fit_track(times, xy, max(t_now, float(times[-1])), q=q, r=r)
        ids.append(p.id)
        seen_xy.append(xy[-1])
        vel.append(np.asarray(state.mean, dtype=float)[2:])
        if np.hypot(*(xy[-1] - position)) > reach_of:
            continue
        # local time t - t_now: the state at its last observation, the look-ahead from now
        local = state._replace(t=state.t - t_now)
        o = predicted_obstacle(local, horizon, z=z, t_now=0.0, name=f"person {p.id}",
                               robot_radius=robot_radius, body=body)
        if uncertainty == "nominal":
            o = dataclasses.replace(o, uncertainty=Bounded())
        elif uncertainty == "constant":
            h, k, tb = (float(v) for v in o.bounds(min(CONSTANT_LOOKAHEAD, horizon)))
            o = dataclasses.replace(o, uncertainty=Bounded(h=h, k=k, theta_bound=tb))
        obstacles.append(o)
    people = (np.array(ids, dtype=np.int64), np.array(seen_xy, dtype=float).reshape(-1, 2),
              np.array(vel, dtype=float).reshape(-1, 2))
    return people, tuple(obstacles)


def _min_distance(p0, p1, q0, q1):
    """Smallest distance over ``s`` in [0, 1] between ``p0 + s (p1 - p0)`` and ``q0 + s (q1 -
    q0)`` (arrays ``(..., 2)``), exactly."""
    d0, dd = p0 - q0, (p1 - p0) - (q1 - q0)
    a = np.sum(dd * dd, axis=-1)
    b = np.sum(d0 * dd, axis=-1)
    s = np.clip(np.where(a > 0, -b / np.where(a > 0, a, 1.0), 0.0), 0.0, 1.0)
    return np.hypot(*np.moveaxis(d0 + s[..., None] * dd, -1, 0))


def _score(tracks, traj, radius, stopped):
    """Smallest clearance and collision counts (moving, stopped) of the executed trajectory
    ``traj`` ``(n, 3)`` against the recorded people, in continuous time (module docstring)."""
    t = traj[:, 0]
    clearance = np.inf
    moving_hits = stopped_hits = 0
    for p in tracks.people:
        lo, hi = max(t[0], p.times[0]), min(t[-1], p.times[-1])
        if hi <= lo:
            continue
        # the instants where either moves on a new straight line
        ts = np.unique(np.concatenate([t[(t >= lo) & (t <= hi)], p.times[(p.times >= lo)
                                                                          & (p.times <= hi)],
                                       [lo, hi]]))
        rob = np.stack([np.interp(ts, t, traj[:, 1]), np.interp(ts, t, traj[:, 2])], axis=-1)
        per = np.stack([np.interp(ts, p.times, p.xy[:, 0]),
                        np.interp(ts, p.times, p.xy[:, 1])], axis=-1)
        dist = _min_distance(rob[:-1], rob[1:], per[:-1], per[1:]) - radius
        clearance = min(clearance, float(dist.min()))
        hit = dist < 0
        starts = np.flatnonzero(hit & ~np.r_[False, hit[:-1]])  # contact events
        if starts.size:
            # the executed segment that holds the contact's first interval: row i's flag is
            # the segment (t[i - 1], t[i]) (an average of neighbouring flags would call a
            # contact just after a stop "moving")
            seg = np.searchsorted(t, 0.5 * (ts[starts] + ts[starts + 1]))
            still = stopped[np.clip(seg, 0, stopped.size - 1)] > 0.5
            stopped_hits += int(still.sum())
            moving_hits += int((~still).sum())
    return clearance, moving_hits, stopped_hits


def simulate_crowd(scene, episode, planner="ours", *, replan_every=0.4, horizon=DEFAULT_HORIZON,
                   v_max=1.2, robot_radius=0.3, z=2.0, body=BODY_SEMI_AXES,
                   observation_noise=0.0, enforce_deadline=False, rng=0, noise=None,
                   progress=None):
    """Run one closed-loop episode through a recorded crowd (module docstring).

    Parameters
    ----------
    scene : str or Tracks
        A vendored scene's name (:data:`~ellipse_planner.tracks.SCENES`), a track file, or
        loaded :class:`~ellipse_planner.tracks.Tracks`.
    episode : Episode or int
        An :class:`Episode`, or its index among ``episodes(scene, index + 1)``.
    planner : str
        A key of :data:`CROWD_PLANNERS` (``"ours"``, ``"constant"``, ``"nominal"``, and the
        peers registered by :mod:`ellipse_planner.crowd_peers`).
    replan_every : float
        [s] > 0, the replanning period (and the planning deadline).
    horizon : float
        [s] > 0, the look-ahead each plan covers (:data:`DEFAULT_HORIZON`).
    v_max : float
        [m/s] > 0, the robot's speed limit.
    robot_radius : float
        [m] >= 0.
    z : float
        > 0, the predicted boxes' half-widths in standard deviations.
    observation_noise : float
        [m] >= 0, the standard deviation of noise added to each observed position.
    noise : (q, r), optional
        The filter's noise (default :func:`scene_noise`, leave one scene out).
    progress : callable, optional
        ``progress(message)`` once a step.

    Returns
    -------
    CrowdResult
    """
    tracks = _tracks(scene)
    if isinstance(episode, (int, np.integer)) and not isinstance(episode, bool):
        if episode < 0:
            raise ValueError(f"episode must be >= 0 (got {episode})")
        episode = episodes(tracks, int(episode) + 1)[int(episode)]
    if not isinstance(episode, Episode):
        raise TypeError(f"episode must be an Episode or an index (got {type(episode).__name__})")
    if planner not in CROWD_PLANNERS:
        raise ValueError(f"planner must be one of {tuple(CROWD_PLANNERS)} (got {planner!r})")
    replan_every, horizon = positive("replan_every", replan_every), positive("horizon", horizon)
    v_max, z = positive("v_max", v_max), positive("z", z)
    robot_radius = nonneg_number("robot_radius", robot_radius)
    observation_noise = nonneg_number("observation_noise", observation_noise)
    if replan_every > horizon:
        raise ValueError(f"replan_every ({replan_every:g} s) must not exceed the horizon "
                         f"({horizon:g} s)")
    gen = check_rng(rng)
    q, r = noise if noise is not None else scene_noise(
        tracks.name if tracks.name in SCENES else "")
    goal = np.asarray(episode.goal, dtype=float)
    pos = np.asarray(episode.start, dtype=float)
    t_now, t_stop = episode.t_start, episode.t_start + episode.time_limit
    reach = SUBGOAL_SPEED * v_max * horizon
    executed = [(t_now, *pos)]
    stopped_flags = []
    seconds, fallbacks, plans = [], dict.fromkeys(FALLBACKS, 0), []
    agent = CROWD_PLANNERS[planner]()
    vel = np.zeros(2)
    arrived = None
    n_step = 0
    while t_now < t_stop - 1e-9:
        if np.hypot(*(goal - pos)) <= GOAL_TOLERANCE:
            arrived = t_now
            break
        people, obstacles = predicted_people(
            tracks, t_now, q=q, r=r, z=z, horizon=horizon, robot_radius=robot_radius,
            body=body, uncertainty=agent.uncertainty, gen=gen, noise=observation_noise,
            reach_of=(v_max + 2.5) * horizon + 2.0, position=pos)
        sub, sub_free = subgoal(pos, goal, reach, _blocked(obstacles, horizon))
        lo = np.minimum(pos, sub) - PLAN_MARGIN
        hi = np.maximum(pos, sub) + PLAN_MARGIN
        sc = Scenario(obstacles, domain=(lo[0], hi[0], lo[1], hi[1]), start=tuple(pos),
                      goal=tuple(sub), horizon=horizon)
        step = Step(t_now, pos.copy(), vel.copy(), goal, people, obstacles, sc, sub_free,
                    v_max, horizon, replan_every, robot_radius, gen,
                    start_free=not _inside_now(obstacles, pos))
        t0 = time.perf_counter()
        motion = agent.step(step)
        spent = time.perf_counter() - t0
        seconds.append(spent)
        if motion is not None and enforce_deadline and spent > replan_every:
            motion = None  # too late: stand still (the deadline is enforced)
        how = "stop" if motion is None else motion.how
        if how in fallbacks:
            fallbacks[how] += 1
        plans.append({"t": t_now, "subgoal": sub.tolist(), "how": how, "seconds": spent,
                      "obstacles": len(obstacles), **getattr(agent, "last", {})})
        t_next = min(round(episode.t_start + (n_step + 1) * replan_every, 9), t_stop)
        ts = np.arange(1, max(1, round((t_next - t_now) / CHECK_DT)) + 1) * CHECK_DT
        ts = np.minimum(ts, t_next - t_now)
        if motion is None:
            xy = np.repeat(pos[None], ts.size, axis=0)
        else:
            xy = np.asarray(motion.positions(ts), dtype=float).reshape(ts.size, 2)
        speed = np.hypot(*np.diff(np.vstack([pos, xy]), axis=0).T) / np.diff(np.r_[0.0, ts])
        if speed.max() > v_max * (1 + 1e-6) + 1e-9:
            raise RuntimeError(f"crowd planner {planner!r} moved the robot at "
                               f"{speed.max():.3f} m/s, above v_max = {v_max:g} m/s")
        stopped_flags.extend((speed < STOPPED_SPEED).astype(float).tolist())
        rows = np.column_stack([t_now + ts, xy])
        executed.extend(map(tuple, rows))
        vel = (xy[-1] - (xy[-2] if ts.size > 1 else pos)) / (ts[-1] - (ts[-2] if ts.size > 1
                                                                       else 0.0))
        pos = rows[-1, 1:].copy()
        n_step += 1
        # on the step grid, not a sum of steps (rounding would drift off the frame times)
        t_now = min(round(episode.t_start + n_step * replan_every, 9), t_stop)
        if progress is not None:
            progress(f"step {n_step}: t = {t_now - episode.t_start:.1f} s, {how}, "
                     f"{spent:.2f} s, {np.hypot(*(goal - pos)):.1f} m to go")
    if arrived is None and np.hypot(*(goal - pos)) <= GOAL_TOLERANCE:
        arrived = t_now
    traj = np.array(executed)
    stopped = np.r_[stopped_flags[:1] or [1.0], stopped_flags]
    clearance, hits_moving, hits_stopped = _score(tracks, traj, robot_radius, stopped)
    keep = np.r_[0, np.flatnonzero(np.isclose(np.mod(traj[1:, 0] - traj[0, 0] + 1e-9,
                                                     TRAJECTORY_DT), 0.0, atol=2e-9)) + 1]
    met = float(np.mean(np.asarray(seconds) <= replan_every)) if seconds else 1.0
    return CrowdResult(
        episode=episode, planner=planner, success=arrived is not None,
        time_to_goal=(arrived - episode.t_start) if arrived is not None else float("nan"),
        path_length=float(np.sum(np.hypot(*np.diff(traj[:, 1:], axis=0).T))),
        min_clearance=clearance, collisions_moving=hits_moving,
        collisions_stopped=hits_stopped, plan_seconds=seconds, deadline_met=met,
        fallbacks=fallbacks, trajectory=traj[keep], robot_radius=robot_radius,
        body_semi_axes=tuple(body), plans=plans,
        settings={"replan_every": replan_every, "horizon": horizon, "v_max": v_max, "z": z,
                  "filter_noise": [q, r], "observation_noise": observation_noise,
                  "enforce_deadline": bool(enforce_deadline)})


def _inside(obstacles, ts, margin):
    """``inside(points) -> (n,) bool``: inside one of the predicted sets (the box, grown by
    ``margin`` [m]) at any of the local times ``ts`` [s], all obstacles and times at once."""
    from .safe_sets import get_safe_set

    ts = np.asarray(ts, dtype=float)
    grid = get_safe_set("box").grid(obstacles, ts, margin) if obstacles else None
    o = np.arange(len(obstacles))[:, None, None]
    ti = np.arange(ts.size)[None, :, None]

    def inside(points):
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        if grid is None:
            return np.zeros(points.shape[0], dtype=bool)
        u, v = grid.body(points[None, None, :, 0], points[None, None, :, 1], o, ti)
        return np.any(grid.values(u, v, o, ti) > 0, axis=(0, 1))

    return inside


def _blocked(obstacles, horizon):
    """``blocked(points)``: inside a predicted set (the box, grown by 0.05 m) in the
    look-ahead's second half, for :func:`subgoal`."""
    return _inside(obstacles, np.linspace(0.5 * horizon, horizon, 9), 0.05)


def _inside_now(obstacles, point):
    """Is ``point`` inside one of the predicted sets (the box) at local time 0?"""
    return bool(_inside(obstacles, [0.0], 0.0)(point)[0])


def _refit(previous, t_now, family, sc, v_max):
    """The previous plan from ``t_now`` on, fitted onto this step's family: its samples up to
    its arrival at the previous sub-goal, then straight on to this step's sub-goal at
    :data:`WARM_SPEED` times ``v_max``; ``None`` when that does not arrive within the
    look-ahead.  The fit's arrival time is then stretched, if need be (and possible within
    the look-ahead), until its speed bound is at most ``WARM_SPEED v_max``."""
    t_prev, fam, x = previous
    shift = t_now - t_prev
    T_rem = max(float(fam.arrival_time(x[None])[0]) - shift, 0.0)
    tau = np.linspace(0.0, T_rem, max(2, int(np.ceil(T_rem / 0.05)) + 1))
    xy = fam.positions(x[None], tau + shift)[0]
    xy[0] = sc.start
    on = float(np.hypot(*(np.asarray(sc.goal) - xy[-1]))) / (WARM_SPEED * v_max)
    T = T_rem + on
    if T > sc.horizon:
        return None
    rows = np.vstack([np.column_stack([tau, xy]), [T, *sc.goal]]) if on > 0 else \
        np.column_stack([tau, xy])
    if rows[-1, 0] <= 0:
        return None
    x0 = fit_to_samples(family, rows, sc.domain)
    bound = float(family.speed_bound(x0[None])[0])
    if bound > WARM_SPEED * v_max and family.free_arrival:
        stretch = bound / (WARM_SPEED * v_max)
        if x0[-1] * stretch > sc.horizon:
            return None
        x0 = x0.copy()
        x0[-1] *= stretch  # the same path, slower: the speed scales with 1 / T
    return x0


def _certified(sc, family, x, v_max):
    from .certify import certify

    return bool(certify(sc, x, path=family, v_max=v_max).certified)
