"""Parameter sweeps (ellipse_planner.sweep, ``python -m ellipse_planner sweep``): the same
results as serial ``plan`` calls, resuming, and a Dask LocalCluster that loses a worker.

Every plan uses a tiny GA (population 10, 5 generations) on scenes where it certifies at once
(:data:`SCENE`, the gallery's crossing, and a crowd of four), so a plan takes tens of ms."""

import json
import os
import signal
import threading
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from ellipse_planner import cli, plan
from ellipse_planner.gallery import scenario_from_spec
from ellipse_planner.studies.ga_tuning import run_seeds
from ellipse_planner.sweep import (
    INPUT_COLUMNS,
    RESULT_COLUMNS,
    Task,
    make_tasks,
    read_rows,
    run_sweep,
    run_task,
)

TINY = {"population_size": [10], "max_generations": [5]}
# Not the paper's scene: there half the tiny GA's plans end uncertified, and the repair step's
# certificates then take ~1 s a plan (8 s for 20), time spent on the planner, not the sweep.
SCENE = "gallery:crossing"
TIMEOUT = 120  # [s] no sweep here should take more than a few seconds


def small_tasks(seeds=range(3)):
    return make_tasks([SCENE, "gallery:crowd:4:1"], seeds, h=[0.01, 0.02],
                      safe_sets=["box", "hull"], options=TINY)


def key(row):
    return tuple(row[c] for c in INPUT_COLUMNS + ("population_size", "max_generations"))


def serial(task):
    """What a user gets from plan() directly for this task."""
    scenario = scenario_from_spec(task.scenario, h=task.h, k=task.k)
    return plan(scenario, rng=task.seed, safe_set=task.safe_set, **dict(task.options))


def assert_rows_match_serial(rows, tasks):
    assert sorted(key(r) for r in rows) == sorted(set(key(r) for r in rows))  # each once
    by_key = {key(r): r for r in rows}
    assert len(by_key) == len(tasks)
    for task in tasks:
        row = by_key[tuple(str(v) if v is not None else ""
                           for v in (task.scenario, task.h, task.k, None, task.safe_set,
                                     task.mode, task.path, task.minimizer, task.seed,
                                     10, 5))]
        res = serial(task)
        assert json.loads(row["x"]) == res.x.tolist()
        assert float(row["fun"]) == res.fun
        assert int(row["nfev"]) == res.nfev
        assert row["certified"] == str(bool(res.certified))
        assert float(row["max_obstacle_function"]) == res.max_obstacle_function


def test_tasks_are_the_cartesian_product():
    tasks = make_tasks(["paper", "gallery:crowd"], range(3), h=[0.01, 0.02, 0.04],
                       safe_sets=["box", "hull"], options={"population_size": [40, 80]})
    assert len(tasks) == 2 * 3 * 3 * 2 * 2
    assert len(set(tasks)) == len(tasks)
    assert [t.seed for t in tasks[:4]] == [0, 1, 2, 0]  # seeds vary fastest
    assert tasks[0].options == (("population_size", 40),)


def test_local_sweep_matches_serial_plans(tmp_path):
    out = tmp_path / "sweep.csv"
    tasks = small_tasks(range(2))
    seen = []
    with ProcessPoolExecutor(max_workers=2) as pool:
        result = run_sweep(tasks, out, executor=pool, progress=seen.append, timeout=TIMEOUT)
    assert (result.total, result.skipped, result.written, result.failed) == (16, 0, 16, [])
    rows = read_rows(out)
    assert list(rows[0]) == list(INPUT_COLUMNS) + ["max_generations", "population_size"] + \
        list(RESULT_COLUMNS)
    assert_rows_match_serial(rows, tasks)
    assert [p.done for p in seen] == list(range(17))
    assert seen[0].remaining is None and seen[-1].remaining == 0


def test_serial_sweep_without_an_executor_gives_the_same_rows(tmp_path):
    tasks = small_tasks(range(1))
    run_sweep(tasks, tmp_path / "a.csv")
    with ProcessPoolExecutor(max_workers=2) as pool:
        run_sweep(tasks, tmp_path / "b.csv", executor=pool, timeout=TIMEOUT)
    drop = ("seconds",)
    a, b = ({key(r): {c: v for c, v in r.items() if c not in drop} for r in read_rows(p)}
            for p in (tmp_path / "a.csv", tmp_path / "b.csv"))
    assert a == b


def test_resume_runs_each_task_exactly_once(tmp_path):
    out = tmp_path / "sweep.csv"
    tasks = small_tasks()
    first = run_sweep(tasks[: len(tasks) // 2], out)
    before = read_rows(out)
    second = run_sweep(tasks + tasks[:3], out)  # duplicates are one task
    assert (second.total, second.skipped, second.written) == (24, 12, 12)
    rows = read_rows(out)
    assert rows[: len(before)] == before  # appended, never rewritten
    assert_rows_match_serial(rows, tasks)
    third = run_sweep(tasks, out)
    assert (third.skipped, third.written) == (24, 0) and first.written == 12
    assert len(read_rows(out)) == 24


def test_resume_drops_a_line_cut_short(tmp_path):
    out = tmp_path / "sweep.csv"
    tasks = small_tasks(range(1))
    run_sweep(tasks[:3], out)
    text = out.read_bytes()
    out.write_bytes(text[: text.rfind(b"\n", 0, -1) + 1] + SCENE.encode() + b",0.01,,,box,certif")
    result = run_sweep(tasks, out)
    assert (result.skipped, result.written) == (2, 6)
    assert_rows_match_serial(read_rows(out), tasks)


def test_a_failing_plan_is_reported_and_retried(tmp_path):
    out = tmp_path / "sweep.csv"
    bad = make_tasks(["paper"], [0, 1], options={"population_size": [1]})  # GA needs >= 2
    result = run_sweep(bad, out)
    assert result.written == 0 and len(result.failed) == 2
    assert isinstance(result.failed[0][1], ValueError)
    assert read_rows(out) == []
    assert len(run_sweep(bad, out).failed) == 2  # tried again


def test_other_columns_and_bad_scenarios_are_refused(tmp_path):
    out = tmp_path / "sweep.csv"
    run_sweep(make_tasks([SCENE], [0], options=TINY), out)
    with pytest.raises(ValueError, match="another sweep's columns"):
        run_sweep(make_tasks([SCENE], [0]), out)
    with pytest.raises(ValueError, match="no such file"):
        run_sweep(make_tasks(["missing.toml"], [0]), tmp_path / "other.csv")
    assert not (tmp_path / "other.csv").exists()  # nothing started


def test_run_task_builds_its_scenario():
    task = Task("gallery:crowd:3:2", seed=4, theta_bound_deg=5.0, options=(("max_generations",
                                                                             3),))
    row = run_task(task)
    sc = scenario_from_spec("gallery:crowd:3:2", theta_bound=float(np.deg2rad(5.0)))
    res = plan(sc, rng=4, max_generations=3)
    assert row["x"] == res.x.tolist() and row["theta_bound_deg"] == 5.0


def test_cli_sweep_writes_resumes_and_reports(tmp_path, capsys):
    out = tmp_path / "sweep.csv"
    argv = ["sweep", "--scenario", SCENE, "--seeds", "0-1,3", "--h", "0.01,0.02",
            "--safe-set", "box,hull", "--population-size", "10", "--max-generations", "5",
            "--workers", "1", "--out", str(out)]
    assert cli.main(argv) == 0
    err = capsys.readouterr().err
    assert "12/12 plans done" in err and "left" in err and "12 rows written" in err
    rows = read_rows(out)
    assert len(rows) == 12 and {r["seed"] for r in rows} == {"0", "1", "3"}
    assert cli.main(argv[:4] + ["0-4"] + argv[5:]) == 0
    assert "8 rows written, 12 already there" in capsys.readouterr().err
    assert len(read_rows(out)) == 20


def test_cli_plan_json_fields_are_sweep_columns(capsys):
    assert cli.main(["plan", "--json"]) == 0
    fields = set(json.loads(capsys.readouterr().out)) - {"samples"}  # the path, not a scalar
    assert fields <= set(INPUT_COLUMNS) | set(RESULT_COLUMNS)


@pytest.mark.parametrize("argv, message", [
    (["--seeds", "3-1"], "empty range"),
    (["--seeds", "a"], "not an integer"),
    (["--h", "0.1,,0.2"], "without empty items"),
    (["--safe-set", "box,disc"], "must be one of"),
    (["--crossover-fraction", "1.5"], "must be in [0, 1]"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not both"),
])
def test_cli_sweep_bad_arguments(tmp_path, capsys, argv, message):
    try:
        status = cli.main(["sweep", "--out", str(tmp_path / "x.csv"), *argv])
    except SystemExit as exc:  # argparse's own refusals
        status = exc.code
    assert status == 2
    assert message in capsys.readouterr().err


def test_run_seeds_through_a_process_pool_is_serial_run_seeds():
    sc = scenario_from_spec(SCENE)
    with ProcessPoolExecutor(max_workers=2) as pool:
        parallel = run_seeds(sc, range(4), executor=pool, population_size=10, max_generations=5)
    for a, b in zip(parallel, run_seeds(sc, range(4), population_size=10, max_generations=5),
                    strict=True):
        assert a.x.tolist() == b.x.tolist() and a.fun == b.fun and a.nfev == b.nfev


# --- a Dask cluster on this machine ---------------------------------------------------------


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None,
                                       worker_dashboard_address=None)
    try:
        client = distributed.Client(cluster, timeout=60)
        try:
            yield client
        finally:
            client.close(timeout=30)
    finally:
        cluster.close(timeout=30)


@pytest.mark.slow
def test_dask_sweep_survives_a_killed_worker(dask_client, tmp_path):
    out = tmp_path / "sweep.csv"
    tasks = make_tasks([SCENE, "gallery:crowd:4:1"], range(3), safe_sets=["box", "hull"],
                       options=TINY)
    pids = dask_client.run(os.getpid)  # worker address -> process id
    victim = sorted(pids.values())[0]
    killed = threading.Event()
    left_at_kill = []

    def kill_after_first_row(p):
        if p.done >= 1 and not killed.is_set():
            killed.set()
            left_at_kill.append(p.todo - p.done)
            os.kill(victim, signal.SIGKILL)

    executor = dask_client.get_executor()
    result = run_sweep(tasks, out, executor=executor, progress=kill_after_first_row,
                       timeout=TIMEOUT)
    assert left_at_kill[0] > 0  # killed mid-sweep, with plans queued on both workers
    if result.failed:  # lost for good with the worker: a resume runs them
        again = run_sweep(tasks, out, executor=executor, timeout=TIMEOUT)
        assert again.failed == [] and again.skipped == result.written
    rows = read_rows(out)
    assert len(rows) == len(tasks) == 12
    assert_rows_match_serial(rows, tasks)
    assert victim not in dask_client.run(os.getpid).values()  # it really died


def test_run_seeds_on_dask_is_serial_run_seeds(dask_client):
    sc = scenario_from_spec("gallery:crowd:4:1")
    executor = dask_client.get_executor()
    parallel = run_seeds(sc, range(4), executor=executor, population_size=10, max_generations=5)
    for a, b in zip(parallel, run_seeds(sc, range(4), population_size=10, max_generations=5),
                    strict=True):
        assert a.x.tolist() == b.x.tolist() and a.fun == b.fun and a.nfev == b.nfev


def test_cli_sweep_on_a_dask_scheduler(dask_client, tmp_path, capsys):
    # the address a real scheduler answers on passes the probe (issue 21, item 9)
    out = tmp_path / "dask.csv"
    address = dask_client.scheduler.address
    assert cli.main(["sweep", "--out", str(out), "--seeds", "0-1", "--population-size", "10",
                     "--max-generations", "5", "--scheduler", address]) == 0
    assert len(read_rows(out)) == 2
    assert "2 rows written, 0 already there: 2 plans" in capsys.readouterr().err


@pytest.mark.parametrize("flags", [[], ["--free-arrival", "--order", "3",
                                        "--control-points", "5"]])
def test_cli_plan_and_sweep_build_the_same_bspline_family(tmp_path, capsys, flags):
    """Issue 20's bug: ``plan --path bspline`` arrived at 7 s while ``sweep --path bspline``
    had a free arrival on [0.5, 10] s.  Now both read the same flags into one family."""
    common = ["--scenario", "gallery:crossing:2", "--path", "bspline", *flags]
    assert cli.main(["plan", *common, "--seed", "0", "--json"]) == 0
    planned = json.loads(capsys.readouterr().out)
    out = tmp_path / "b.csv"
    assert cli.main(["sweep", *common, "--seeds", "0", "--workers", "1", "--out",
                     str(out)]) == 0
    (row,) = read_rows(out)
    assert json.loads(row["x"]) == planned["x"]
    assert float(row["t_goal"]) == planned["t_goal"]
    if not flags:
        assert planned["t_goal"] == 7.0 and len(planned["x"]) == 10  # fixed arrival
        assert "order" in row and row["free_arrival"] == "False"
    else:
        assert len(planned["x"]) == 7 and row["order"] == "3"  # 3 interior points x 2 + T
