"""The closed loop through a recorded crowd (issue 22, items 3-4): episodes, the continuous-time
collision score, the receding-horizon loop and its fall-backs."""

import numpy as np
import pytest

from ellipse_planner import crowd
from ellipse_planner.crowd import Episode, episodes, simulate_crowd
from ellipse_planner.tracks import Tracks, load_tracks


def _walkers():
    """Two people crossing a 6 m corridor at x = 3 m and x = 4.5 m, 0.4 s frames (t = frame
    / 25), walking up at 1 m/s, and one standing at (1.5, 2.0)."""
    frames = np.arange(0, 40 * 10, 10)
    t = frames / 25.0
    rows = []
    for pid, x0, y0 in ((1, 3.0, -3.0), (2, 4.5, -5.0)):
        for f, tt in zip(frames, t, strict=True):
            rows.append((f, pid, x0, y0 + 1.0 * tt))
    for f in frames:
        rows.append((f, 3, 1.5, 2.0))
    f, pid, x, y = np.array(rows).T
    return Tracks("walkers", "", f.astype(int), pid.astype(int), np.column_stack([x, y]))


def test_min_distance_is_exact_against_brute_force():
    gen = np.random.default_rng(0)
    p0, p1, q0, q1 = gen.normal(size=(4, 200, 2))
    s = np.linspace(0.0, 1.0, 20001)[:, None, None]
    brute = np.min(np.hypot(*np.moveaxis((p0 + s * (p1 - p0)) - (q0 + s * (q1 - q0)), -1, 0)),
                   axis=0)
    got = crowd._min_distance(p0, p1, q0, q1)
    assert np.all(got <= brute + 1e-12) and np.allclose(got, brute, atol=1e-7)


def test_collisions_are_found_between_frames_and_split_moving_from_stopped():
    tracks = _walkers()
    # The robot crosses person 1's line at x = 3 m when person 1 is at y = 0.2 m (t = 3.2 s):
    # a sample every 0.8 s of the robot would see 0.5 m and more, the exact check a contact.
    t = np.array([2.0, 4.4])
    traj = np.column_stack([t, [3.0 - 1.2 * 1.2, 3.0 + 1.2 * 1.2], [0.2, 0.2]])
    clearance, moving, stopped = crowd._score(tracks, traj, 0.3, np.zeros(2))
    assert moving == 1 and stopped == 0 and clearance < -0.29
    # standing on person 2's line: they walk into the robot
    traj = np.array([[0.0, 4.5, 0.0], [10.0, 4.5, 0.0]])
    clearance, moving, stopped = crowd._score(tracks, traj, 0.3, np.ones(2))
    assert (moving, stopped) == (0, 1)
    # far away from everyone: no contact, the clearance is the distance minus the radius
    traj = np.array([[0.0, 10.0, 2.0], [10.0, 10.0, 2.0]])
    clearance, moving, stopped = crowd._score(tracks, traj, 0.3, np.ones(2))
    assert (moving, stopped) == (0, 0)
    assert clearance == pytest.approx(10.0 - 4.5 - 0.3)


def test_a_contact_that_starts_just_after_the_robot_stopped_counts_as_stopped():
    """Row i's flag is the segment (t[i-1], t[i]): a person walking into the robot in the
    first segment after it stopped is a contact while stopped (an average of the two rows'
    flags called it moving)."""
    tracks = _walkers()
    flags = np.array([1.0, 0.0, 1.0])  # (before), (3.0, T) moving, (T, 10) standing
    # person 2 walks up x = 4.5 at 1 m/s and reaches y = -0.3 at t = 4.7 s; the robot comes
    # along y = 0 from x = 3.9 (clear of person 1) and stands at (4.5, 0) from T on
    for arrive, expected in ((4.4, (0, 1)), (4.8, (1, 0))):
        traj = np.array([[3.0, 3.9, 0.0], [arrive, 4.5, 0.0], [10.0, 4.5, 0.0]])
        _, moving, stopped = crowd._score(tracks, traj, 0.3, flags)
        assert (moving, stopped) == expected, arrive


def test_episodes_are_seeded_and_keep_their_promises():
    tracks = load_tracks("zara01")
    eps = episodes(tracks, 5, seed=3)
    assert [e.to_dict() for e in eps] == [e.to_dict() for e in episodes("zara01", 5, seed=3)]
    assert [e.to_dict() for e in eps] != [e.to_dict() for e in episodes(tracks, 5, seed=4)]
    t_end = tracks.frame.max() / 25.0
    for e in eps:
        d = np.hypot(*np.subtract(e.goal, e.start))
        assert 8.0 <= d <= 14.0 + 1e-5
        assert e.t_start + e.time_limit <= t_end
        _, xy = tracks.present(e.t_start)
        for p in (e.start, e.goal):
            assert np.min(np.hypot(*(xy - p).T)) >= 1.0
    with pytest.raises(ValueError, match="n must be >= 0"):
        episodes(tracks, -1)


def _episode(goal=(6.0, 0.0), t_start=0.0, limit=12.0):
    return Episode("walkers", 0, t_start, (0.0, 0.0), goal, limit)


def test_the_loop_reaches_the_goal_past_crossing_people_without_contact():
    tracks = _walkers()
    res = simulate_crowd(tracks, _episode(), "ours", horizon=3.2, noise=(0.06, 1e-4),
                         rng=0)
    assert res.success and res.collisions_moving == 0
    assert res.min_clearance > 0
    d = res.to_dict()
    for key in ("robot_radius", "body_semi_axes", "trajectory", "success",
                "collisions_moving", "collisions_stopped", "plan_seconds_median",
                "deadline_met"):
        assert key in d
    traj = np.array(d["trajectory"])
    assert traj[0].tolist() == [0.0, 0.0, 0.0]
    assert np.allclose(np.diff(traj[:, 0]), 0.1)
    assert np.hypot(*(traj[-1, 1:] - [6.0, 0.0])) <= crowd.GOAL_TOLERANCE
    speed = np.hypot(*np.diff(res.trajectory[:, 1:], axis=0).T) / 0.1
    assert speed.max() <= 1.2 + 1e-6
    assert res.path_length >= 6.0 - crowd.GOAL_TOLERANCE
    # the same episode, the same trajectory: no wall-clock decision in the default loop
    again = simulate_crowd(tracks, _episode(), "ours", horizon=3.2, noise=(0.06, 1e-4),
                           rng=0)
    assert np.array_equal(again.trajectory, res.trajectory)


def test_a_goal_inside_a_standing_person_is_never_reached_and_the_robot_stops():
    tracks = _walkers()
    res = simulate_crowd(tracks, _episode(goal=(1.5, 2.0), limit=4.0), "ours", horizon=2.4,
                         noise=(0.06, 1e-4))
    assert not res.success and np.isnan(res.time_to_goal)
    assert res.collisions_moving == 0
    assert res.fallbacks["stop"] + res.fallbacks["wait"] + res.fallbacks["previous"] > 0


@pytest.mark.parametrize("kwargs, message", [
    ({"planner": "rrt"}, "planner must be one of"),
    ({"horizon": 0.0}, "horizon"),
    ({"robot_radius": -0.1}, "robot_radius"),
    ({"replan_every": 5.0, "horizon": 2.0}, "must not exceed the horizon"),
    ({"episode": -1}, "episode must be >= 0"),
])
def test_bad_arguments_say_what_is_wrong(kwargs, message):
    args = {"episode": _episode(), "noise": (0.06, 1e-4), **kwargs}
    with pytest.raises(ValueError, match=message):
        simulate_crowd(_walkers(), **args)


class _Straight(crowd.CrowdPlanner):
    """A planner that ignores everyone: straight at the goal at ``speed``."""

    name, uncertainty = "straight", "nominal"

    def __init__(self, speed=1.2):
        self.speed = speed

    def step(self, step):
        d = step.goal - step.position
        dist = float(np.hypot(*d))
        u = d / dist if dist > 0 else d
        return crowd.Motion(lambda tau: step.position + np.minimum(self.speed * tau, dist)[:, None]
                            * u, "straight", False)


def test_a_registered_planner_runs_in_the_loop_and_is_scored(monkeypatch):
    monkeypatch.setitem(crowd.CROWD_PLANNERS, "straight", _Straight)
    # straight along y = 0.2 from x = 0 at t = 0.6 s, 1.2 m/s: at x = 3 m at t = 3.1 s,
    # where person 1 is at y = 0.1 m: a contact, while moving.
    ep = Episode("walkers", 0, 0.6, (0.0, 0.2), (6.0, 0.2), 10.0)
    res = simulate_crowd(_walkers(), ep, "straight", noise=(0.06, 1e-4))
    assert res.success and res.collisions_moving == 1 and res.min_clearance < 0
    assert res.fallbacks == dict.fromkeys(crowd.FALLBACKS, 0)
    with pytest.raises(ValueError, match="already registered"):
        crowd.register_crowd_planner("ours", _Straight)
    monkeypatch.setitem(crowd.CROWD_PLANNERS, "fast", lambda: _Straight(speed=2.0))
    with pytest.raises(RuntimeError, match="above v_max"):
        simulate_crowd(_walkers(), ep, "fast", noise=(0.06, 1e-4))


def test_subgoal_prefers_the_straight_way_and_says_when_nothing_is_free():
    p, g = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    sub, free = crowd.subgoal(p, g, 4.0)
    assert free and np.allclose(sub, [4.0, 0.0])
    sub, free = crowd.subgoal(p, np.array([3.0, 0.0]), 4.0)
    assert free and np.allclose(sub, [3.0, 0.0])  # the goal itself when within reach
    ahead = lambda pts: np.abs(np.asarray(pts)[:, 1]) < 0.5  # noqa: E731 (the x axis blocked)
    sub, free = crowd.subgoal(p, g, 4.0, ahead)
    assert free and abs(sub[1]) >= 0.5
    assert np.hypot(*sub) == pytest.approx(4.0)  # the full reach, turned by 25 degrees
    assert np.degrees(np.arctan2(abs(sub[1]), sub[0])) == pytest.approx(25.0)
    sub, free = crowd.subgoal(p, g, 4.0, lambda pts: np.ones(len(pts), dtype=bool))
    assert not free and np.allclose(sub, [4.0, 0.0])


def test_subgoal_steps_aside_only_when_every_way_forward_is_blocked():
    p, g = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    front = lambda pts: np.asarray(pts)[:, 0] > 0.1  # noqa: E731 (everything ahead blocked)
    sub, free = crowd.subgoal(p, g, 4.0, front)
    # half the reach, square to the way (90 degrees, the first step aside tried)
    assert free and np.allclose(sub, [0.0, 2.0], atol=1e-12)
    left = lambda pts: (np.asarray(pts)[:, 0] > 0.1) | (np.asarray(pts)[:, 1] > 0.1)  # noqa: E731
    sub, free = crowd.subgoal(p, g, 4.0, left)
    assert free and np.allclose(sub, [0.0, -2.0], atol=1e-12)
    # with a free way forward the steps aside are never taken
    sub, free = crowd.subgoal(p, g, 4.0, lambda pts: np.asarray(pts)[:, 1] > 0.1)
    assert free and np.allclose(sub, [4.0, 0.0])


def test_a_robot_inside_a_predicted_set_does_not_search(monkeypatch):
    # Starting next to the person who stands at (1.5, 2.0): the robot is inside that person's
    # box now, no plan from here can be certified, and the step says so without a search
    # (once a search took 1 s to fail on every route at t = 0).
    calls = []
    real = crowd.plan
    monkeypatch.setattr(crowd, "plan", lambda *a, **k: calls.append(1) or real(*a, **k))
    tracks = _walkers()
    people, obstacles = crowd.predicted_people(tracks, 1.2, q=0.06, r=1e-4)
    assert crowd._inside_now(obstacles, (1.6, 2.0)) and not crowd._inside_now(obstacles,
                                                                               (1.5, 4.5))
    seen = []
    real_step = crowd.SmoothPlanner.step
    monkeypatch.setattr(crowd.SmoothPlanner, "step",
                        lambda self, step: seen.append(step.start_free) or real_step(self, step))
    ep = Episode("walkers", 0, 1.2, (1.6, 2.0), (1.6, 5.0), 0.8)
    res = simulate_crowd(tracks, ep, "ours", noise=(0.06, 1e-4))
    assert seen and not any(seen) and not calls
    assert res.fallbacks["stop"] == len(seen) and res.plans[0]["how"] == "stop"
