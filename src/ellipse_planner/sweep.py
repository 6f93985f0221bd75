"""Parameter sweeps: many independent ``plan`` calls on any executor, one CSV row per plan.

A sweep is the Cartesian product of scenarios x uncertainty levels (``h``, ``k``,
``theta_bound_deg``) x safe sets x planner settings (GA options such as
``population_size``) x seeds (:func:`make_tasks`); every :class:`Task` is one
``plan(scenario, rng=seed, ...)`` call, and depends on nothing else, so the tasks can run in
any order, anywhere, and the result of each is the same as a serial run's, seed for seed.

:func:`run_sweep` sends the tasks to a :class:`concurrent.futures.Executor` (a local
process pool, a Dask cluster's ``distributed.Client(address).get_executor()``, or none:
serially in this process) and appends one row to the CSV file ``out`` as each result arrives,
flushed at once, so an interrupted sweep loses only the plans that were running.

Resuming: rows already in ``out`` are skipped; the key of a row is its inputs (the task's
columns, written as the file writes them).  Running the same sweep again therefore runs only
what is missing, and every task has exactly one row in the end.  A file whose last line was
cut short (the process was killed while writing) loses that line, which is then run again.
A plan that raises (a worker lost for good, a bad option) writes no row: it is reported in
:attr:`SweepResult.failed`, and the next run tries it again.

The columns: the inputs (:data:`INPUT_COLUMNS`, then the names of the planner options in
this sweep, sorted), then the results (:data:`RESULT_COLUMNS`: the scalar fields of
``python -m ellipse_planner plan --json``, with ``x`` as a JSON list, plus
``sample_collision_free``, ``margin`` and ``attempts``).  Cells: an empty cell is "not
given" (the scenario's own uncertainty, the planner's default option); floats are written
with ``repr``, which reads back to the same float; booleans as ``True`` / ``False``.
``seconds`` is the plan's own time in its worker.

Dask: a worker that dies mid-sweep has its tasks run again elsewhere by the scheduler (up to
``distributed.scheduler.allowed-failures`` times); what still fails is a failed task, as
above.  A local ``ProcessPoolExecutor`` that loses a process is broken for good: every plan
still queued fails (``BrokenProcessPool``), and the next run does them.
:func:`sweep_executor` builds the executor the command line uses.
"""

from __future__ import annotations

import contextlib
import csv
import itertools
import json
import math
import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, as_completed, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .gallery import scenario_from_spec
from .paths import get_path
from .planner import plan

__all__ = [
    "INPUT_COLUMNS",
    "RESULT_COLUMNS",
    "SweepProgress",
    "SweepResult",
    "Task",
    "make_tasks",
    "plan_fields",
    "read_rows",
    "run_seeds",
    "run_sweep",
    "run_task",
    "sweep_executor",
]

#: The inputs of every row, in this order; the planner options' names follow.
INPUT_COLUMNS = ("scenario", "h", "k", "theta_bound_deg", "safe_set", "mode", "path",
                 "minimizer", "seed")

#: The results of every row: the scalar fields of ``plan --json``, and a few more.
RESULT_COLUMNS = ("fun", "path_length", "t_goal", "speed_bound", "objective", "v_max",
                  "collisions", "max_obstacle_function", "certified", "sample_collision_free",
                  "nit", "nfev", "fallback", "margin", "attempts", "seconds", "success",
                  "message", "x")


@dataclass(frozen=True)
class Task:
    """One plan of a sweep: ``plan(scenario, rng=seed, ...)`` with these inputs.

    ``scenario`` is a ``--scenario`` value (:func:`~ellipse_planner.gallery.scenario_from_spec`:
    ``paper``, ``gallery:NAME[:N[:SEED]]`` or a file); ``h``, ``k`` [length] and
    ``theta_bound_deg`` [deg], when not ``None``, replace every obstacle's uncertainty;
    ``options`` are further keyword arguments of ``plan`` (the GA's ``population_size``,
    ``n_starts``, ...) as sorted ``(name, value)`` pairs, and ``path_options`` those of the
    path family (``get_path(path, scenario, **path_options)``: for ``bspline`` the
    ``order``, ``control_points`` and ``free_arrival`` that ``plan --path bspline`` uses).
    """

    scenario: str
    seed: int
    h: float | None = None
    k: float | None = None
    theta_bound_deg: float | None = None
    safe_set: str = "box"
    mode: str = "certified"
    path: str = "paper"
    minimizer: str = "ga"
    options: tuple = field(default=())
    path_options: tuple = field(default=())

    def inputs(self):
        """The input columns of this task's row (options by name)."""
        out = {name: getattr(self, name) for name in INPUT_COLUMNS}
        out.update(self.path_options)
        out.update(self.options)
        return out

    def theta_bound(self):
        """``theta_bound_deg`` in [rad], or ``None``."""
        return None if self.theta_bound_deg is None else float(np.deg2rad(self.theta_bound_deg))


def run_seeds(scenario, seeds, *, executor=None, progress=None, **options):
    """``[plan(scenario, rng=s, **options) for s in seeds]``: one result per seed.

    Parameters
    ----------
    scenario : Scenario
    seeds : iterable of int
    executor : concurrent.futures.Executor, optional
        Runs the seeds in parallel: a ``ProcessPoolExecutor``, or a Dask cluster's
        ``distributed.Client(address).get_executor()`` (the executors
        :mod:`ellipse_planner.sweep` runs on).  The results are the same as without it, seed
        for seed (``tests/test_sweep.py`` checks both): each run depends only on its seed.
        ``seconds`` is each run's own time.
    progress : object with an ``update(n)`` method, optional
        Advanced by one as each run finishes (in any order), e.g. an
        :class:`ellipse_planner.viz.progress.Progress` or a ``tqdm`` bar; the results do not
        depend on it.
    **options
        Passed to :func:`~ellipse_planner.planner.plan` (``minimizer``, its options,
        ``mode``, ``safe_set``, ...).
    """
    seeds = [int(s) for s in seeds]
    if executor is None:
        out = []
        for s in seeds:
            out.append(plan(scenario, rng=s, **options))
            if progress is not None:
                progress.update(1)
        return out
    futures = [executor.submit(plan, scenario, rng=s, **options) for s in seeds]
    if progress is not None:
        for f in as_completed(futures):
            f.result()  # the first failure is raised here, as below
            progress.update(1)
    return [f.result() for f in futures]



def make_tasks(scenarios=("paper",), seeds=(0,), *, h=(None,), k=(None,),
               theta_bound_deg=(None,), safe_sets=("box",), options=None, mode="certified",
               path="paper", minimizer="ga", path_options=None):
    """The Cartesian product as a list of :class:`Task`, seeds varying fastest.

    Parameters
    ----------
    scenarios : sequence of str
        ``--scenario`` values.
    seeds : iterable of int
    h, k, theta_bound_deg : sequence of float or None
        Uncertainty levels ([length], [length], [deg]); ``None`` keeps the scenario's own.
    safe_sets : sequence of str
    options : dict, optional
        ``name -> sequence of values`` of further ``plan`` options, e.g.
        ``{"population_size": (40, 80)}``; every combination is a setting.
    mode, path, minimizer : str
        The same for every task.
    path_options : dict, optional
        The path family's options, the same for every task (e.g. ``{"order": 4,
        "control_points": 7, "free_arrival": False}``, what ``plan --path bspline`` builds).

    Returns
    -------
    list of Task
        In the order scenario, h, k, theta_bound_deg, safe set, options, seed.
    """
    options = dict(options or {})
    path_opts = tuple(sorted(dict(path_options or {}).items()))
    names = sorted(options)
    settings = [tuple(zip(names, values, strict=True))
                for values in itertools.product(*(tuple(options[n]) for n in names))]
    seeds = [int(s) for s in seeds]
    return [Task(scenario=str(sc), seed=seed, h=hh, k=kk, theta_bound_deg=tb, safe_set=ss,
                 mode=mode, path=path, minimizer=minimizer, options=opts,
                 path_options=path_opts)
            for sc, hh, kk, tb, ss, opts, seed in itertools.product(
                scenarios, h, k, theta_bound_deg, safe_sets, settings, seeds)]


def _scenario_of(task):
    return scenario_from_spec(task.scenario, h=task.h, k=task.k,
                              theta_bound=task.theta_bound())


def plan_fields(res):
    """The result columns (:data:`RESULT_COLUMNS`) of one ``plan`` result, as Python values."""
    return {
        "fun": float(res.fun), "path_length": float(res.path_length),
        "t_goal": float(res.t_goal), "speed_bound": float(res.speed_bound),
        "objective": str(res.cost), "v_max": None if res.v_max is None else float(res.v_max),
        "collisions": int(res.collisions),
        "max_obstacle_function": float(res.max_obstacle_function),
        "certified": bool(res.certified),
        "sample_collision_free": bool(res.sample_collision_free),
        "nit": int(res.nit), "nfev": int(res.nfev), "fallback": bool(res.fallback),
        "margin": float(res.margin),
        "attempts": int(res.attempts), "seconds": float(res.seconds),
        "success": bool(res.success), "message": " ".join(str(res.message).splitlines()),
        "x": [float(v) for v in res.x],
    }


def run_task(task, scenario=None):
    """Run one task: its row (inputs and results) as a dict of Python values.

    ``scenario`` is the task's scenario already built (what :func:`run_sweep` sends to the
    workers, so that a file is read once, where the sweep starts); ``None`` builds it here.
    """
    if scenario is None:
        scenario = _scenario_of(task)
    res = plan(scenario, rng=task.seed, mode=task.mode, safe_set=task.safe_set,
               minimizer=task.minimizer,
               path=get_path(task.path, scenario, **dict(task.path_options)),
               **dict(task.options))
    return {**task.inputs(), **plan_fields(res)}


def _cell(value):
    """How a value is written in the CSV file, and so how a row's key is compared."""
    if value is None:
        return ""
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, float | np.floating):
        return repr(float(value))
    if isinstance(value, list | tuple):
        return json.dumps([None if isinstance(v, float) and not math.isfinite(v) else v
                           for v in value])
    return str(value)


class SweepProgress(NamedTuple):
    """What :func:`run_sweep` reports after each finished plan (and once before the first)."""

    done: int            # tasks finished in this run (rows written + failures)
    todo: int            # tasks this run had to do (not already in the file)
    skipped: int         # tasks already in the file
    failed: int          # tasks that raised in this run
    elapsed: float       # [s] since this run started
    remaining: float | None  # [s] estimate of the time left (None before the first result)


class SweepResult(NamedTuple):
    """What a run of :func:`run_sweep` did."""

    total: int           # distinct tasks in the sweep
    skipped: int         # already in the file
    written: int         # rows written by this run
    failed: list         # (Task, exception) of the tasks that raised; run again to retry
    seconds: float       # [s] wall-clock time of this run


def _columns(tasks):
    path_options = sorted({name for t in tasks for name, _ in t.path_options})
    options = sorted({name for t in tasks for name, _ in t.options})
    return list(INPUT_COLUMNS) + path_options + options, list(RESULT_COLUMNS)


def _key(inputs, key_columns):
    return tuple(_cell(inputs.get(c)) for c in key_columns)


def _repair_tail(out):
    """Drop a last line that was cut short (no newline at its end)."""
    with open(out, "rb+") as fh:
        data = fh.read()
        if data and not data.endswith(b"\n"):
            fh.truncate(data.rfind(b"\n") + 1)


def read_rows(out):
    """The rows of a sweep's CSV file, as dicts of strings (``[]`` if there is no file)."""
    out = Path(out)
    if not out.exists():
        return []
    with open(out, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _open_out(out, header):
    """Open ``out`` for appending, with ``header`` written or checked; the keys in it."""
    out = Path(out)
    if out.exists():
        _repair_tail(out)
    if out.exists() and out.stat().st_size > 0:
        with open(out, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            existing = next(reader)
            if existing != header:
                extra = [c for c in existing if c not in header]
                missing = [c for c in header if c not in existing]
                raise ValueError(f"{out}: holds another sweep's columns (only in the file: "
                                 f"{', '.join(extra) or '-'}; only in this sweep: "
                                 f"{', '.join(missing) or '-'}; or another order): write "
                                 f"to another file")
            rows = [dict(zip(header, r, strict=False)) for r in reader if r]
        fh = open(out, "a", newline="", encoding="utf-8")
        return fh, rows
    fh = open(out, "w", newline="", encoding="utf-8")
    csv.writer(fh).writerow(header)
    fh.flush()
    return fh, []


def run_sweep(tasks, out, *, executor=None, progress=None, timeout=None):
    """Run the tasks not yet in ``out`` and append one CSV row per plan as it finishes.

    Parameters
    ----------
    tasks : iterable of Task
        Duplicates (the same inputs) are run once.
    out : str or os.PathLike
        The CSV file; created with its header if missing, else resumed (its header must be
        this sweep's).
    executor : concurrent.futures.Executor, optional
        Where the plans run (a ``ProcessPoolExecutor``, a Dask ``Client.get_executor()``,
        ...); ``None`` runs them here, one after the other.  It is not shut down.
    progress : callable, optional
        ``progress(SweepProgress)``, called once before the first plan and after every plan.
    timeout : float, optional
        [s] Give up waiting after this long: the rows written are kept, the unfinished plans
        are cancelled where the executor can, and ``TimeoutError`` is raised.

    Returns
    -------
    SweepResult

    Raises
    ------
    ValueError
        If ``out`` holds another sweep's columns, or a task's scenario cannot be built (a
        missing file, a bad gallery spec, a bad uncertainty), before any plan runs.
    """
    t0 = time.perf_counter()
    tasks = list(tasks)
    key_columns, result_columns = _columns(tasks)
    header = key_columns + result_columns
    unique = {}
    for task in tasks:
        unique.setdefault(_key(task.inputs(), key_columns), task)
    # The scenarios are built here, once each, so that bad input fails before any work.
    scenarios = {}
    for task in unique.values():
        spec = (task.scenario, task.h, task.k, task.theta_bound_deg)
        if spec not in scenarios:
            scenarios[spec] = _scenario_of(task)
    fh, rows = _open_out(out, header)
    with fh:
        have = {_key(r, key_columns) for r in rows}
        todo = [(key, t) for key, t in unique.items() if key not in have]
        skipped = len(unique) - len(todo)
        writer = csv.writer(fh)
        failed = []
        written = 0

        def report():
            if progress is None:
                return
            done = written + len(failed)
            elapsed = time.perf_counter() - t0
            left = None if done == 0 else elapsed / done * (len(todo) - done)
            progress(SweepProgress(done, len(todo), skipped, len(failed), elapsed, left))

        def record(row):
            nonlocal written
            writer.writerow([_cell(row.get(c)) for c in header])
            fh.flush()
            written += 1

        report()
        if executor is None:
            for _, task in todo:
                try:
                    row = run_task(task, scenarios[(task.scenario, task.h, task.k,
                                                    task.theta_bound_deg)])
                except Exception as exc:  # reported, and retried on resume
                    failed.append((task, exc))
                else:
                    record(row)
                report()
        else:
            _run_on(executor, todo, scenarios, record, failed, report, timeout, t0)
    return SweepResult(len(unique), skipped, written, failed, time.perf_counter() - t0)


def _run_on(executor, todo, scenarios, record, failed, report, timeout, t0):
    pending = {}
    try:
        for _, task in todo:
            scenario = scenarios[(task.scenario, task.h, task.k, task.theta_bound_deg)]
            pending[executor.submit(run_task, task, scenario)] = task
        while pending:
            left = None if timeout is None else timeout - (time.perf_counter() - t0)
            if left is not None and left <= 0:
                raise TimeoutError(f"sweep: {len(pending)} plans unfinished after {timeout} s "
                                   f"(the rows written are kept; run again to resume)")
            finished, _ = wait(pending, timeout=left, return_when=FIRST_COMPLETED)
            for future in finished:
                task = pending.pop(future)
                try:
                    row = future.result()
                except Exception as exc:  # reported, and retried on resume
                    failed.append((task, exc))
                else:
                    record(row)
                report()
    finally:
        for future in pending:
            future.cancel()


@contextlib.contextmanager
def sweep_executor(workers=None, scheduler=None):
    """The executor the command line's ``sweep`` runs on, closed on exit.

    ``scheduler`` (an address such as ``tcp://127.0.0.1:8786``): a Dask cluster, through
    ``distributed.Client(scheduler).get_executor()`` (needs the ``cluster`` extra).  Else a
    local ``ProcessPoolExecutor`` of ``workers`` processes (default: the cores this process
    may use); ``workers=1`` gives ``None``, which :func:`run_sweep` runs in this process.
    """
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError as exc:
            raise ValueError("--scheduler needs dask's distributed package: install the "
                             "'cluster' extra (pip install 'ellipse-planner[cluster]')") from exc
        try:
            client = Client(scheduler)
        except OSError as exc:
            raise ValueError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        with client:
            yield client.get_executor()
        return
    if workers is None:
        workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") \
            else (os.cpu_count() or 1)
    if workers == 1:
        yield None
        return
    pool = ProcessPoolExecutor(max_workers=workers)
    try:
        yield pool
    finally:
        # On an interrupt, do not wait for the queued plans.
        pool.shutdown(wait=True, cancel_futures=True)
