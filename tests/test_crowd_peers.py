"""The peers of our crowd planner (issue 22, item 5 (d) and (e)): OMPL RRTConnect on the
predicted boxes and the social force model, in the same closed loop as ours."""

import importlib.util
import subprocess
import sys

import numpy as np
import pytest

from ellipse_planner import crowd_peers, paper_scenario, safe_set_value
from ellipse_planner.crowd import CROWD_PLANNERS, GOAL_TOLERANCE, Episode, simulate_crowd
from ellipse_planner.prediction import fit_track, predicted_obstacle
from ellipse_planner.tracks import Tracks

V_MAX = 1.2  # [m/s] simulate_crowd's default


def _walkers():
    """Two people crossing a corridor at x = 3 m and x = 4.5 m, walking up at 1 m/s, and one
    standing at (1.5, 2.0); frames 0.4 s apart (t = frame / 25)."""
    frames = np.arange(0, 40 * 10, 10)
    rows = [(f, pid, x0, y0 + f / 25.0) for pid, x0, y0 in ((1, 3.0, -3.0), (2, 4.5, -5.0))
            for f in frames]
    rows += [(f, 3, 1.5, 2.0) for f in frames]
    f, pid, x, y = np.array(rows).T
    return Tracks("walkers", "", f.astype(int), pid.astype(int), np.column_stack([x, y]))


def _episode(goal=(6.0, 0.0), limit=12.0):
    return Episode("walkers", 0, 0.0, (0.0, 0.0), goal, limit)


def _needs(module):
    """Skip when ``module`` is not installed.  Not ``pytest.importorskip``: importing
    pysocialforce directly, before the planner does, sets the root logger to DEBUG and writes
    ``file.log`` (:func:`ellipse_planner.crowd_peers._import_pysocialforce`)."""
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"{module} is not installed (the bench extra)")


def _top_speed(res):
    traj = res.trajectory  # (n, 3): t [s], x, y [m] every 0.1 s
    return float(np.max(np.hypot(*np.diff(traj[:, 1:], axis=0).T) / np.diff(traj[:, 0])))


def test_the_registry_lists_both_peers():
    for name, uncertainty in (("ompl", "growing"), ("social-force", "nominal")):
        assert name in CROWD_PLANNERS
        assert CROWD_PLANNERS[name].uncertainty == uncertainty
        assert CROWD_PLANNERS[name].summary


def test_ompl_reaches_the_goal_past_the_walkers_within_the_speed_limit():
    _needs("ompl")
    res = simulate_crowd(_walkers(), _episode(), "ompl", noise=(0.06, 1e-4), rng=0)
    assert res.success and res.time_to_goal <= res.episode.time_limit
    assert np.hypot(*(res.trajectory[-1, 1:] - [6.0, 0.0])) <= GOAL_TOLERANCE
    assert _top_speed(res) <= V_MAX * (1 + 1e-6)
    assert {p["how"] for p in res.plans} <= {"plan", "previous", "stop"}
    assert any(p["how"] == "plan" for p in res.plans)


def test_ompl_stops_when_the_goal_is_inside_a_standing_person():
    _needs("ompl")
    res = simulate_crowd(_walkers(), _episode(goal=(1.5, 2.0), limit=3.2), "ompl",
                         noise=(0.06, 1e-4))
    assert not res.success
    assert res.fallbacks["stop"] > 0
    assert res.collisions_moving == 0


def test_social_force_reaches_the_goal_within_the_speed_limit_and_repeats_itself():
    _needs("pysocialforce")
    res = simulate_crowd(_walkers(), _episode(), "social-force", noise=(0.06, 1e-4), rng=0)
    assert res.success and res.time_to_goal <= res.episode.time_limit
    assert np.hypot(*(res.trajectory[-1, 1:] - [6.0, 0.0])) <= GOAL_TOLERANCE
    assert _top_speed(res) <= V_MAX * (1 + 1e-6)
    assert {p["how"] for p in res.plans} == {"social force"}
    assert sum(res.fallbacks.values()) == 0  # reactive: it never falls back
    # no time limit and no randomness in the model: the same episode, the same trajectory
    again = simulate_crowd(_walkers(), _episode(), "social-force", noise=(0.06, 1e-4), rng=0)
    assert np.array_equal(again.trajectory, res.trajectory)


@pytest.mark.parametrize("name, module", [("ompl", "ompl"), ("social-force", "pysocialforce")])
def test_a_missing_library_says_which_extra_to_install(monkeypatch, name, module):
    monkeypatch.setitem(sys.modules, module, None)  # import of it raises ImportError
    with pytest.raises(ImportError) as err:
        CROWD_PLANNERS[name]()
    message = str(err.value)
    assert "\n" not in message and "pip install -e '.[bench]'" in message
    assert name in message


def test_the_module_imports_without_either_library():
    code = ("import sys; sys.modules['ompl'] = sys.modules['pysocialforce'] = None; "
            "from ellipse_planner import crowd_peers; "
            "from ellipse_planner.crowd import CROWD_PLANNERS; "
            "assert {'ompl', 'social-force'} <= set(CROWD_PLANNERS)")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_social_force_imports_pysocialforce_quietly(tmp_path):
    """pysocialforce 1.1.2's own import sets the root logger to DEBUG and writes file.log in
    the working directory; the planner's does neither."""
    _needs("pysocialforce")
    code = ("import logging; from ellipse_planner import crowd_peers; "
            "crowd_peers.SocialForcePlanner(); "
            "assert logging.getLogger().level == logging.WARNING; "
            "assert not logging.getLogger().handlers")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path)
    assert not (tmp_path / "file.log").exists()


def _obstacles():
    """The paper's five moving ellipses (constant bounds) and one walker's prediction (bounds
    that grow with the look-ahead), in local time."""
    people = _walkers()
    p = people[1]
    state = fit_track(p.times[:8], p.xy[:8], p.times[7], q=0.06, r=1e-4)
    local = state._replace(t=0.0)
    walker = predicted_obstacle(local, 4.8, z=2.0, t_now=0.0, robot_radius=0.3)
    return (*paper_scenario().obstacles, walker)


def test_sampled_boxes_are_the_box_safe_set():
    obstacles = _obstacles()
    boxes = crowd_peers.SampledBoxes(obstacles, 4.8, V_MAX)
    gen = np.random.default_rng(0)
    x, y = gen.uniform(-1.0, 4.0, 3000), gen.uniform(-3.0, 3.0, 3000)
    for t, tol in ((boxes.t[gen.integers(0, boxes.t.size, 3000)], 1e-12),
                   (gen.uniform(0.0, 4.8, 3000), 2e-3)):  # between grid times: interpolated
        ref = np.max([safe_set_value(o, x, y, t, "box") for o in obstacles], axis=0)
        assert np.max(np.abs(boxes.margin(x, y, t) - ref)) <= tol
        inside = ref > tol
        outside = ref < -tol
        ok = np.array([boxes.state_ok(*s) for s in zip(x, y, t, strict=True)])
        assert not ok[inside].any() and ok[outside].all()


def test_sampled_motions_keep_time_and_speed_and_skip_only_far_obstacles():
    obstacles = _obstacles()
    boxes = crowd_peers.SampledBoxes(obstacles, 4.8, V_MAX)
    assert not boxes.motion_ok((0.0, 0.0, 1.0), (0.0, 0.0, 0.5))  # backwards in time
    assert not boxes.motion_ok((0.0, 0.0, 1.0), (1.3, 0.0, 2.0))  # 1.3 m/s > v_max
    gen = np.random.default_rng(1)
    for _ in range(150):
        t0, t1 = np.sort(gen.uniform(0.0, 4.8, 2))
        p = (*gen.uniform([-1.0, -3.0], [4.0, 3.0]), t0)
        step = gen.normal(size=2)
        step *= gen.uniform(0.0, V_MAX) * (t1 - t0) / np.hypot(*step)
        q = (p[0] + step[0], p[1] + step[1], t1)
        # the reference: every obstacle at both ends and at every grid time in between
        k = boxes.t[(boxes.t > t0) & (boxes.t < t1)]
        ts = np.r_[t0, k, t1]
        f = (ts - t0) / (t1 - t0)
        xs, ys = p[0] + f * (q[0] - p[0]), p[1] + f * (q[1] - p[1])
        ref = max(float(np.max(safe_set_value(o, xs, ys, ts, "box"))) for o in obstacles)
        if abs(ref) > 2e-3:  # clear of the interpolation's error at the two ends
            assert boxes.motion_ok(p, q) == (ref <= 0.0)
