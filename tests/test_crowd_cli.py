"""``python -m ellipse_planner crowd`` (issue 22, item 6): closed-loop episodes through a
recorded crowd as a resumable sweep, one CSV row per scene, planner and episode, and
``--json`` lines that other tools can score; one-line errors with exit status 2.

The runs use a synthetic scene written to a temporary file (two people walking past each
other along 30 m for 60 s), where an episode takes about a second; an episode of a vendored
scene takes tens of seconds (zara01 episode 0 with ``nominal`` and a 2.4 s look-ahead) and
is left to the benchmark.
"""

import contextlib
import io
import json
import subprocess
import sys

import numpy as np
import pytest

from ellipse_planner import crowd
from ellipse_planner.cli import main
from ellipse_planner.sweep import (
    CROWD_INPUT_COLUMNS,
    CROWD_RESULT_COLUMNS,
    CrowdTask,
    Task,
    crowd_planners,
    crowd_tasks,
    read_rows,
    run_sweep,
)

ISSUE_KEYS = {"robot_radius", "body_semi_axes", "trajectory", "success", "collisions_moving",
              "collisions_stopped", "plan_seconds_median", "deadline_met", "start", "goal"}


def write_two_walkers(path, seconds=60.0):
    """Two people 4 m apart walking past each other at 0.5 m/s, a frame every 0.4 s."""
    lines = []
    for frame in range(0, int(seconds * 25) + 1, 10):
        t = frame / 25.0
        lines.append(f"{frame}\t1\t{0.5 * t:.3f}\t0.000")
        lines.append(f"{frame}\t2\t{30.0 - 0.5 * t:.3f}\t4.000")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def run(*argv):
    """``main(argv)`` in this process: exit status (argparse's SystemExit included), stdout,
    stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(list(argv))
        except SystemExit as exc:
            status = exc.code
    return status, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    return str(write_two_walkers(tmp_path_factory.mktemp("crowd") / "two_walkers.txt"))


def args_for(scene, out, *extra, episodes="0-1", planners="nominal,ours", workers=1):
    return ["crowd", "--scene", scene, "--episodes", episodes, "--planner", planners,
            "--horizon", "2.4", "--out", str(out), "--workers", str(workers), *extra]


@pytest.fixture(scope="module")
def first_run(scene, tmp_path_factory):
    """Two episodes x two planners with --json: the status, JSON objects, stderr, CSV."""
    out = tmp_path_factory.mktemp("crowd_run") / "crowd.csv"
    status, stdout, stderr = run(*args_for(scene, out, "--json"))
    objects = [json.loads(line) for line in stdout.splitlines()]
    return status, objects, stderr, out


# -- bad input: one line, exit status 2, nothing written


def _assert_one_line_error(status, stdout, stderr, out, *needles):
    assert status == 2, stderr
    assert stdout == ""
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    assert not out.exists()


@pytest.mark.parametrize("argv, needles", [
    (["--scene", "atlantis"], ["atlantis", "no such file", "zara01"]),
    (["--episodes", "-1"], ["--episodes", ">= 0"]),
    (["--episodes", "5-3"], ["--episodes", "empty range"]),
    (["--episodes", "two"], ["--episodes", "'two'"]),
    (["--episodes", "0-1000"], ["--episodes", "0 to 999"]),
    (["--episodes", "1,,2"], ["--episodes", "empty"]),
    (["--horizon", "0"], ["--horizon", "> 0"]),
    (["--horizon", "-2"], ["--horizon", "> 0"]),
    (["--horizon", "nan"], ["--horizon"]),
    (["--robot-radius", "-0.1"], ["--robot-radius", ">= 0"]),
    (["--planner", "teleport"], ["--planner", "teleport", "ours"]),
    (["--planner", "ours,teleport"], ["--planner", "teleport"]),
    (["--replan-every", "3"], ["--replan-every 3", "--horizon 2.4"]),
    (["--replan-every", "0"], ["--replan-every", "> 0"]),
    (["--z", "0"], ["--z", "> 0"]),
    (["--seed", "-1"], ["--seed", ">= 0"]),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], ["--workers or --scheduler"]),
])
def test_bad_arguments_are_one_line_and_status_2(scene, tmp_path, argv, needles):
    out = tmp_path / "crowd.csv"
    base = {"--scene": scene, "--episodes": "0", "--planner": "nominal", "--horizon": "2.4"}
    for flag, value in zip(argv[::2], argv[1::2], strict=True):
        base[flag] = value
    status, stdout, stderr = run("crowd", *[x for kv in base.items() for x in kv],
                                 "--out", str(out))
    _assert_one_line_error(status, stdout, stderr, out, *needles)


def test_a_track_file_with_a_bad_line_names_the_file_and_line(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("0\t1\t0.0\t0.0\n10\t1\t0.2\t0.0\n20\t1\tnorth\t0.0\n", encoding="utf-8")
    out = tmp_path / "crowd.csv"
    status, stdout, stderr = run("crowd", "--scene", str(bad), "--out", str(out))
    _assert_one_line_error(status, stdout, stderr, out, str(bad), "line 3")


def test_a_scene_too_short_for_an_episode_is_one_line(tmp_path):
    short = write_two_walkers(tmp_path / "short.txt", seconds=8.0)
    out = tmp_path / "crowd.csv"
    status, stdout, stderr = run("crowd", "--scene", str(short), "--out", str(out))
    _assert_one_line_error(status, stdout, stderr, out, "episode 0", "busy moment")


def test_another_sweeps_file_is_refused_unchanged(scene, tmp_path):
    out = tmp_path / "plans.csv"
    out.write_text("scenario,seed\npaper,0\n", encoding="utf-8")
    status, stdout, stderr = run(*args_for(scene, out, episodes="0", planners="nominal"))
    assert status == 2 and stdout == "" and len(stderr.splitlines()) == 1
    assert "another sweep's columns" in stderr
    assert out.read_text(encoding="utf-8") == "scenario,seed\npaper,0\n"


def test_the_command_exits_2_with_one_line_in_a_fresh_process(tmp_path):
    out = tmp_path / "crowd.csv"
    proc = subprocess.run([sys.executable, "-m", "ellipse_planner", "crowd", "--scene",
                           "atlantis", "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: atlantis")
    assert not out.exists()


def test_help_lists_every_registered_planner():
    status, stdout, _ = run("crowd", "--help")
    assert status == 0
    text = " ".join(stdout.split())
    for name in crowd_planners():
        assert f"{name}:" in text
    assert "--episodes" in text and "0..999" in text


# -- a run


def test_a_run_writes_one_row_per_scene_planner_and_episode(first_run, scene):
    status, objects, stderr, out = first_run
    assert status == 0, stderr
    rows = read_rows(out)
    assert sorted((r["planner"], r["episode"]) for r in rows) == [
        ("nominal", "0"), ("nominal", "1"), ("ours", "0"), ("ours", "1")]
    assert all(r["scene"] == scene for r in rows)
    assert list(rows[0]) == list(CROWD_INPUT_COLUMNS) + list(CROWD_RESULT_COLUMNS)
    assert "crowd: 0/4 episodes done" in stderr and "crowd: 4/4 episodes done" in stderr
    assert "crowd: 4 rows written, 0 already there: 4 episodes" in stderr


def test_the_rows_are_the_episodes_metrics(first_run):
    """Every key of ``to_dict()`` but the trajectory is a column (fallbacks flattened), with
    the same value as the JSON line."""
    _, objects, _, out = first_run
    rows = read_rows(out)
    keys = set(objects[0]) - {"trajectory", "fallbacks"}
    keys |= {f"fallbacks_{name}" for name in crowd.FALLBACKS}
    assert set(rows[0]) == keys | {"seconds"}
    by_key = {(o["planner"], o["episode"]): o for o in objects}
    for row in rows:
        obj = by_key[(row["planner"], int(row["episode"]))]
        assert row["success"] == str(obj["success"])
        assert int(row["collisions_moving"]) == obj["collisions_moving"]
        assert int(row["collisions_stopped"]) == obj["collisions_stopped"]
        assert json.loads(row["start"]) == obj["start"]
        assert float(row["plan_seconds_median"]) == obj["plan_seconds_median"]
        assert int(row["cycles"]) == obj["cycles"]
        for name in crowd.FALLBACKS:
            assert int(row[f"fallbacks_{name}"]) == obj["fallbacks"][name]
        assert float(row["seconds"]) > 0


def test_json_lines_carry_the_trajectory_on_the_recordings_clock(first_run, scene):
    _, objects, _, _ = first_run
    assert len(objects) == 4
    for obj in objects:
        assert ISSUE_KEYS <= set(obj)
        assert obj["scene"] == scene and obj["robot_radius"] == 0.3
        assert obj["horizon"] == 2.4 and obj["seed"] == 0 and obj["episode_seed"] == 0
        traj = np.array(obj["trajectory"], dtype=float)
        assert traj.ndim == 2 and traj.shape[1] == 3 and len(traj) > 10
        np.testing.assert_allclose(np.diff(traj[:, 0]), 0.1, atol=1e-6)
        assert traj[0, 0] == pytest.approx(obj["t_start"])  # the recording's clock
        assert traj[-1, 0] <= obj["t_start"] + obj["time_limit"] + 1e-6
        np.testing.assert_allclose(traj[0, 1:], obj["start"], atol=1e-4)
        if obj["success"]:
            assert np.hypot(*(traj[-1, 1:] - obj["goal"])) <= crowd.GOAL_TOLERANCE + 1e-3


def test_every_planner_meets_the_same_episodes(first_run, scene):
    _, objects, _, _ = first_run
    drawn = crowd.episodes(scene, 2, seed=0)
    for obj in objects:
        ep = drawn[obj["episode"]]
        assert (obj["start"], obj["goal"], obj["t_start"]) == (list(ep.start), list(ep.goal),
                                                               ep.t_start)


def test_a_rerun_appends_nothing_and_a_longer_one_only_the_new_episodes(first_run, scene):
    _, objects, _, out = first_run
    before = out.read_bytes()
    status, stdout, stderr = run(*args_for(scene, out, "--json"))
    assert status == 0, stderr
    assert stdout == ""  # nothing ran, so no JSON line
    assert out.read_bytes() == before
    assert "crowd: 0 rows written, 4 already there" in stderr
    # one more episode for both planners, on a pool of two processes
    status, stdout, stderr = run(*args_for(scene, out, "--json", episodes="0-2", workers=2))
    assert status == 0, stderr
    assert out.read_bytes().startswith(before)
    new = [json.loads(line) for line in stdout.splitlines()]
    assert sorted((o["planner"], o["episode"]) for o in new) == [("nominal", 2), ("ours", 2)]
    assert len(read_rows(out)) == 6


def test_an_episode_does_not_depend_on_what_else_runs(first_run, scene, tmp_path):
    """Episode 1 alone (its generator is seed + 1 whichever worker runs it) is the episode 1
    of the two-episode run."""
    _, objects, _, _ = first_run
    status, stdout, stderr = run(*args_for(scene, tmp_path / "one.csv", "--json",
                                           episodes="1", planners="nominal"))
    assert status == 0, stderr
    (alone,) = [json.loads(line) for line in stdout.splitlines()]
    (together,) = [o for o in objects if (o["planner"], o["episode"]) == ("nominal", 1)]
    assert alone["trajectory"] == together["trajectory"]


def test_without_json_a_table_per_planner(first_run, scene):
    _, _, _, out = first_run
    status, stdout, stderr = run(*args_for(scene, out))
    assert status == 0, stderr
    lines = stdout.splitlines()
    assert lines[0].split()[:3] == ["planner", "episodes", "success"]
    assert [line.split()[:2] for line in lines[1:]] == [["nominal", "2"], ["ours", "2"]]


# -- the Python side


def test_crowd_tasks_draw_a_vendored_scenes_episodes_once():
    tasks = crowd_tasks("zara01", [1, 0, 1], ["nominal", "ours", "nominal"], horizon=2.4)
    assert [(t.episode, t.planner) for t in tasks] == [(1, "nominal"), (1, "ours"),
                                                       (0, "nominal"), (0, "ours")]
    drawn = crowd.episodes("zara01", 2)
    assert [t.drawn for t in tasks] == [drawn[1], drawn[1], drawn[0], drawn[0]]
    assert tasks[0].inputs()["scene"] == "zara01" and tasks[0].inputs()["horizon"] == 2.4


@pytest.mark.parametrize("kwargs, match", [
    (dict(planners=["teleport"]), "unknown crowd planner"),
    (dict(episode_indices=[-1]), "episode must be an integer >= 0"),
    (dict(episode_indices=[1000]), "0 to 999"),
    (dict(horizon=0.0), "horizon"),
    (dict(robot_radius=-1.0), "robot_radius"),
    (dict(replan_every=3.0, horizon=2.4), "must not exceed the horizon"),
])
def test_crowd_tasks_check_before_any_work(scene, kwargs, match):
    args = dict(scene=scene, episode_indices=[0], planners=["nominal"])
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        crowd_tasks(args.pop("scene"), args.pop("episode_indices"), args.pop("planners"),
                    **args)


def test_one_kind_of_task_per_sweep(tmp_path):
    out = tmp_path / "mixed.csv"
    with pytest.raises(ValueError, match="one kind of task per sweep"):
        run_sweep([Task("paper", 0), CrowdTask("zara01", "ours", 0)], out)
    assert not out.exists()
