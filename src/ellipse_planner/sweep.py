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
columns, written as the file writes them; ``-0.0`` is ``0.0``).  Running the same sweep again
therefore runs only what is missing, and every task has exactly one row in the end.  A file
whose last line was cut short (the process was killed while writing) loses that line, which
is then run again.  A plan that raises (a worker lost for good, a bad option) writes no row:
it is reported in :attr:`SweepResult.failed`, and the next run tries it again.

The file is checked before anything is written to it (:func:`check_rows`): its first line
must be this sweep's header, and every row must have one cell per column, each readable as
its column's type (a float, an int, ``True``/``False``, a JSON list for ``x``), with no two
rows for one plan.  A bad row is a ``ValueError`` naming its line, and the file is left as it
was, unless ``redo_bad`` is given: then the bad rows are dropped (the file is rewritten with
its good rows) and their plans run again.  One sweep writes to a file at a time: the file is
locked (``fcntl.flock``) while a sweep has it open, and a second one is refused at once.
A local pool's workers exit when the sweep's process dies, even by SIGKILL
(:func:`sweep_executor`).

The columns: the inputs (:data:`INPUT_COLUMNS`, then the names of the planner options in
this sweep, sorted), then the results (:data:`RESULT_COLUMNS`: the scalar fields of
``python -m ellipse_planner plan --json``, with ``x`` as a JSON list, plus
``sample_collision_free``, ``margin`` and ``attempts``).  Cells: an empty cell is "not
given" (the scenario's own uncertainty, the planner's default option); floats are written
with ``repr``, which reads back to the same float; booleans as ``True`` / ``False``.
``seconds`` is the plan's own time in its worker.

Crowd episodes (issue 22) run through the same machinery: a :class:`CrowdTask` is one
closed-loop episode through a recorded crowd (:func:`~ellipse_planner.crowd.simulate_crowd`),
:func:`crowd_tasks` builds a scene's episodes x planners, and their file has its own columns
(:data:`CROWD_INPUT_COLUMNS`, :data:`CROWD_RESULT_COLUMNS`).  What :func:`run_sweep` asks of
a kind of task is six methods: ``inputs()`` (the key), ``columns(tasks)`` and
``column_types()`` (the file), ``context_key()`` and ``context()`` (what tasks share, built
once where the sweep starts: a scenario, a scene's filter noise) and ``run(context)`` (the
row).  One sweep holds one kind of task.

Dask: a worker that dies mid-sweep has its tasks run again elsewhere by the scheduler (up to
``distributed.scheduler.allowed-failures`` times); what still fails is a failed task, as
above.  A local ``ProcessPoolExecutor`` that loses a process is broken for good: every plan
still queued fails (``BrokenProcessPool``), and the next run does them.
:func:`sweep_executor` builds the executor the command line uses.
"""

from __future__ import annotations

import contextlib
import csv
import functools
import io
import itertools
import json
import math
import os
import stat
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, as_completed, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .checks import check_count, clip, nonneg_number, positive
from .crowd import (
    CROWD_PLANNERS,
    DEFAULT_HORIZON,
    FALLBACKS,
    Episode,
    episodes,
    scene_noise,
    simulate_crowd,
)
from .gallery import scenario_from_spec
from .paths import get_path
from .planner import plan
from .tracks import SCENES, load_tracks

__all__ = [
    "CROWD_INPUT_COLUMNS",
    "CROWD_RESULT_COLUMNS",
    "INPUT_COLUMNS",
    "MAX_EPISODES",
    "MAX_TASKS",
    "RESULT_COLUMNS",
    "CrowdTask",
    "SweepProgress",
    "SweepResult",
    "Task",
    "check_rows",
    "crowd_planners",
    "crowd_tasks",
    "make_tasks",
    "plan_fields",
    "read_rows",
    "run_seeds",
    "run_sweep",
    "run_task",
    "sweep_executor",
]

try:  # POSIX: one writer per file
    import fcntl
except ImportError:  # pragma: no cover - Windows has no flock; the lock is then not taken
    fcntl = None

#: The most plans one sweep may hold: each is a row, a key and a task in memory (about a
#: kilobyte), and 10^5 plans are days of work at a second each.
MAX_TASKS = 100_000
#: [s] How long ``--scheduler`` may take to connect and answer before the sweep gives up.
CONNECT_TIMEOUT = 10.0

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
        """The input columns of this task's row (options by name); ``-0.0`` as ``0.0`` (the
        same plan, so the same row)."""
        out = {name: getattr(self, name) for name in INPUT_COLUMNS}
        out.update(self.path_options)
        out.update(self.options)
        return {name: v + 0.0 if isinstance(v, float) else v for name, v in out.items()}

    def theta_bound(self):
        """``theta_bound_deg`` in [rad], or ``None``."""
        return None if self.theta_bound_deg is None else float(np.deg2rad(self.theta_bound_deg))

    # With inputs(), what run_sweep asks of a kind of task (CrowdTask has the same).

    @classmethod
    def columns(cls, tasks):
        """``(key columns, result columns)`` of a file of these tasks."""
        return _columns(tasks)

    @classmethod
    def column_types(cls):
        """``column -> check(cell)`` for :func:`check_rows`."""
        return _COLUMN_TYPES

    def context_key(self):
        """What tasks share, built once where the sweep starts: the scenario's spec."""
        return (self.scenario, self.h, self.k, self.theta_bound_deg)

    def context(self):
        """The scenario (a ValueError if it cannot be built)."""
        return _scenario_of(self)

    def run(self, context):
        """The row: :func:`run_task` on the built scenario."""
        return run_task(self, context)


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
    scenarios, h, k, theta_bound_deg, safe_sets = (
        list(v) for v in (scenarios, h, k, theta_bound_deg, safe_sets))
    options = {n: tuple(options[n]) for n in names}
    seeds = seeds if isinstance(seeds, range) else list(seeds)  # counted before it is built
    total = math.prod(len(v) for v in [scenarios, h, k, theta_bound_deg, safe_sets, seeds,
                                       *options.values()])
    if total > MAX_TASKS:
        raise ValueError(f"the sweep has {total} plans; at most {MAX_TASKS} (sweep.MAX_TASKS) "
                         f"in one sweep: split it into several")
    settings = [tuple(zip(names, values, strict=True))
                for values in itertools.product(*(options[n] for n in names))]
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
    cells = (_cell(inputs.get(c)) for c in key_columns)
    return tuple("0.0" if c == "-0.0" else c for c in cells)


def _float(text):
    float(text)


def _int(text):
    int(text)


def _bool(text):
    if text not in ("True", "False"):
        raise ValueError


def _optional(kind):
    def check(text):
        if text != "":
            kind(text)
    return check


def _nonempty(text):
    if not text:
        raise ValueError


def _numbers(text):
    value = json.loads(text)
    if not isinstance(value, list) or not all(
            v is None or (isinstance(v, int | float) and not isinstance(v, bool)) for v in value):
        raise ValueError


#: What each column's cells must read as (a column not listed, an option's, may be anything).
_COLUMN_TYPES = {
    "scenario": _nonempty, "h": _optional(_float), "k": _optional(_float),
    "theta_bound_deg": _optional(_float), "safe_set": _nonempty, "mode": _nonempty,
    "path": _nonempty, "minimizer": _nonempty, "seed": _int,
    "fun": _float, "path_length": _float, "t_goal": _float, "speed_bound": _float,
    "objective": _nonempty, "v_max": _optional(_float), "collisions": _int,
    "max_obstacle_function": _float, "certified": _bool, "sample_collision_free": _bool,
    "nit": _int, "nfev": _int, "fallback": _bool, "margin": _float, "attempts": _int,
    "seconds": _float, "success": _bool, "x": _numbers,
}


def check_rows(rows, header, key_columns, column_types=None):
    """Which rows of a sweep's file are bad, and why.

    Parameters
    ----------
    rows : iterable of (int, list of str)
        ``(line number, cells)`` of every row after the header.
    header : list of str
    key_columns : list of str
        The input columns, whose cells are a row's key.
    column_types : dict, optional
        ``column -> check(cell)`` (raising ValueError on a bad cell); default the plan
        sweep's (:meth:`Task.column_types`).

    Returns
    -------
    (list of dict, list of (int, str))
        The good rows (as ``column -> cell``) and ``(line, reason)`` of each bad one: a
        wrong number of cells (a row cut short, or two merged), a cell that does not read
        as its column's type, or a second row for a plan already in the file.
    """
    column_types = _COLUMN_TYPES if column_types is None else column_types
    good, bad, seen = [], [], {}
    for line, cells in rows:
        if len(cells) != len(header):
            bad.append((line, f"{len(cells)} cells, not {len(header)} (a row cut short or "
                              f"two rows merged)"))
            continue
        row = dict(zip(header, cells, strict=True))
        wrong = None
        for column, check in column_types.items():
            if column in row:
                try:
                    check(row[column])
                except (ValueError, TypeError):
                    wrong = column
                    break
        if wrong is not None:
            bad.append((line, f"column {wrong!r} holds {clip(row[wrong])!r}"))
            continue
        key = _key(row, key_columns)
        if key in seen:
            bad.append((line, f"the same plan as line {seen[key]}"))
            continue
        seen[key] = line
        good.append(row)
    return good, bad


# -- crowd episodes (issue 22): one row per (scene, planner, episode) -----------------------

#: Episode indices run from 0 to MAX_EPISODES - 1: ``episodes(scene, index + 1)`` is drawn
#: where the sweep starts (about 3 s for 1000 on zara01), before any episode runs.
MAX_EPISODES = 1000

#: The inputs of a crowd row, its key, in this order.
CROWD_INPUT_COLUMNS = ("scene", "planner", "episode", "episode_seed", "seed", "replan_every",
                       "horizon", "v_max", "robot_radius", "z", "observation_noise",
                       "enforce_deadline")

#: The results of a crowd row: ``CrowdResult.to_dict()`` without ``trajectory``, its
#: ``fallbacks`` flattened (``fallbacks_previous``, ``fallbacks_wait``, ``fallbacks_stop``),
#: the filter's ``(q, r)`` as ``filter_noise``, and the episode's wall-clock ``seconds`` in
#: its worker.
CROWD_RESULT_COLUMNS = ("t_start", "start", "goal", "time_limit", "success", "time_to_goal",
                        "path_length", "min_clearance", "collisions_moving",
                        "collisions_stopped", "plan_seconds_median", "plan_seconds_max",
                        "deadline_met", "cycles", *(f"fallbacks_{n}" for n in FALLBACKS),
                        "body_semi_axes", "filter_noise", "seconds")

_CROWD_COLUMN_TYPES = {
    "scene": _nonempty, "planner": _nonempty, "episode": _int, "episode_seed": _int,
    "seed": _int, "replan_every": _float, "horizon": _float, "v_max": _float,
    "robot_radius": _float, "z": _float, "observation_noise": _float,
    "enforce_deadline": _bool, "t_start": _float, "start": _numbers, "goal": _numbers,
    "time_limit": _float, "success": _bool, "time_to_goal": _float, "path_length": _float,
    "min_clearance": _float, "collisions_moving": _int, "collisions_stopped": _int,
    "plan_seconds_median": _float, "plan_seconds_max": _float, "deadline_met": _float,
    "cycles": _int, **{f"fallbacks_{n}": _int for n in FALLBACKS},
    "body_semi_axes": _numbers, "filter_noise": _numbers, "seconds": _float,
}


def crowd_planners():
    """:data:`~ellipse_planner.crowd.CROWD_PLANNERS`, with the peers that
    ``ellipse_planner.crowd_peers`` registers (OMPL, social force) once that module exists."""
    try:
        from . import crowd_peers  # noqa: F401  (importing it registers its planners)
    except ImportError:  # not written yet, or its libraries are missing: ours only
        pass
    return CROWD_PLANNERS


@functools.lru_cache(maxsize=8)
def _cached_tracks(scene, stamp):
    return load_tracks(scene)


def _crowd_tracks(scene):
    """``load_tracks(scene)``, read once per process (a file again once it has changed)."""
    if scene in SCENES:
        return _cached_tracks(scene, None)
    try:
        st = os.stat(scene)
    except OSError:
        return load_tracks(scene)  # its own one-line TrackError
    return _cached_tracks(scene, (st.st_mtime_ns, st.st_size, st.st_ino))


@dataclass(frozen=True)
class CrowdTask:
    """One closed-loop episode through a recorded crowd, a row of a crowd sweep:
    ``simulate_crowd(scene, episodes(scene, episode + 1, seed=episode_seed)[episode],
    planner, rng=seed + episode, ...)`` (:func:`~ellipse_planner.crowd.simulate_crowd`).

    ``scene`` is a vendored scene's name or a track file's path (on a Dask cluster, a path
    every worker can read).  The per-episode generator ``seed + episode`` makes an episode's
    result the same whichever worker runs it.  ``drawn`` is the :class:`Episode` itself,
    when :func:`crowd_tasks` has drawn it already (not part of the key).  The filter's noise
    is fitted once where the sweep starts (:func:`~ellipse_planner.crowd.scene_noise`: on the
    other scenes) and sent to the workers.
    """

    scene: str
    planner: str
    episode: int
    episode_seed: int = 0
    seed: int = 0
    replan_every: float = 0.4
    horizon: float = DEFAULT_HORIZON
    v_max: float = 1.2
    robot_radius: float = 0.3
    z: float = 2.0
    observation_noise: float = 0.0
    enforce_deadline: bool = False
    drawn: Episode | None = field(default=None, compare=False, repr=False)

    def inputs(self):
        """The key columns of this task's row (:data:`CROWD_INPUT_COLUMNS`)."""
        out = {name: getattr(self, name) for name in CROWD_INPUT_COLUMNS}
        return {name: v + 0.0 if isinstance(v, float) else v for name, v in out.items()}

    @classmethod
    def columns(cls, tasks):
        return list(CROWD_INPUT_COLUMNS), list(CROWD_RESULT_COLUMNS)

    @classmethod
    def column_types(cls):
        return _CROWD_COLUMN_TYPES

    def context_key(self):
        return self.scene

    def context(self):
        """The filter's noise ``(q, r)`` for the scene, once its file has been read (a
        TrackError in one line if it cannot be)."""
        tracks = _crowd_tracks(self.scene)
        return scene_noise(tracks.name if tracks.name in SCENES else "")

    def run(self, context):
        """The row: the episode's metrics (:data:`CROWD_RESULT_COLUMNS`), and under the key
        ``json`` (not a column) its whole ``to_dict()``, trajectory included, with
        ``episode_seed`` and ``seed``."""
        tracks = _crowd_tracks(self.scene)
        episode = self.drawn
        if episode is None:
            episode = episodes(tracks, self.episode + 1, seed=self.episode_seed)[self.episode]
        crowd_planners()  # in a fresh worker too
        t0 = time.perf_counter()
        res = simulate_crowd(
            tracks, episode, self.planner, replan_every=self.replan_every,
            horizon=self.horizon, v_max=self.v_max, robot_radius=self.robot_radius, z=self.z,
            observation_noise=self.observation_noise, enforce_deadline=self.enforce_deadline,
            rng=self.seed + self.episode, noise=context)
        seconds = time.perf_counter() - t0
        obj = {**res.to_dict(), "episode_seed": self.episode_seed, "seed": self.seed}
        row = {k: v for k, v in obj.items() if k not in ("trajectory", "fallbacks")}
        row.update({f"fallbacks_{n}": int(obj["fallbacks"].get(n, 0)) for n in FALLBACKS})
        row.update(self.inputs())
        return {**row, "seconds": seconds, "json": obj}


def crowd_tasks(scene, episode_indices, planners, *, episode_seed=0, seed=0,
                replan_every=0.4, horizon=DEFAULT_HORIZON, v_max=1.2, robot_radius=0.3, z=2.0,
                observation_noise=0.0, enforce_deadline=False):
    """The crowd sweep of one scene: a :class:`CrowdTask` per episode and planner, the
    planners varying fastest (so that a sweep cut short has compared them on the same
    episodes).

    Everything is checked here, before any episode runs: the planners (names of
    :func:`crowd_planners`), the indices (integers in ``[0, MAX_EPISODES)``), the settings
    (as :func:`~ellipse_planner.crowd.simulate_crowd` checks them), the track file (a
    :class:`~ellipse_planner.tracks.TrackError` naming its file and line), and that the scene
    has that many episodes: they are drawn here, with the default ``v_max`` of
    :func:`~ellipse_planner.crowd.episodes` whatever ``v_max`` is, so that every setting
    meets the same episodes.  Raises ValueError in one line.
    """
    registry = crowd_planners()
    planners = list(dict.fromkeys(planners))
    if not planners:
        raise ValueError("planners: give at least one")
    for name in planners:
        if name not in registry:
            raise ValueError(f"unknown crowd planner {clip(str(name))!r} (known: "
                             f"{', '.join(registry)})")
    indices = list(dict.fromkeys(check_count("episode", i, minimum=0)
                                 for i in episode_indices))
    if not indices:
        raise ValueError("episode_indices: give at least one")
    if max(indices) >= MAX_EPISODES:
        raise ValueError(f"episode {max(indices)}: indices run from 0 to {MAX_EPISODES - 1} "
                         f"(sweep.MAX_EPISODES)")
    episode_seed, seed = (check_count(n, v, minimum=0)
                          for n, v in (("episode_seed", episode_seed), ("seed", seed)))
    settings = dict(replan_every=positive("replan_every", replan_every),
                    horizon=positive("horizon", horizon), v_max=positive("v_max", v_max),
                    robot_radius=nonneg_number("robot_radius", robot_radius),
                    z=positive("z", z),
                    observation_noise=nonneg_number("observation_noise", observation_noise),
                    enforce_deadline=bool(enforce_deadline))
    if settings["replan_every"] > settings["horizon"]:
        raise ValueError(f"replan_every ({replan_every:g} s) must not exceed the horizon "
                         f"({horizon:g} s)")
    scene = os.fsdecode(scene)
    tracks = _crowd_tracks(scene)
    try:
        drawn = episodes(tracks, max(indices) + 1, seed=episode_seed)
    except ValueError as exc:
        raise ValueError(f"episode {max(indices)} cannot be drawn: {exc}") from None
    return [CrowdTask(scene, name, i, episode_seed, seed, drawn=drawn[i], **settings)
            for i in indices for name in planners]


def read_rows(out):
    """The rows of a sweep's CSV file, as dicts of strings (``[]`` if there is no file)."""
    out = Path(out)
    if not out.exists():
        return []
    with open(out, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _header_line(header):
    buf = io.StringIO()
    csv.writer(buf).writerow(header)
    return buf.getvalue().encode("utf-8")


def _open_out(out, header, key_columns, redo_bad=False, column_types=None):
    """Open ``out`` for appending, locked, with ``header`` written or checked; its good rows.

    Nothing is written before every check has passed: a file this refuses is left as it was.
    """
    out = Path(out)
    with contextlib.suppress(FileNotFoundError):
        mode = out.stat().st_mode
        if not stat.S_ISREG(mode):
            what = "a directory" if stat.S_ISDIR(mode) else "not a regular file"
            raise ValueError(f"{out}: is {what}; --out must be a CSV file")
    fd = os.open(out, os.O_RDWR | os.O_CREAT, 0o666)
    fh = os.fdopen(fd, "r+b")
    try:
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise ValueError(f"{out}: another sweep is writing to it (the file is "
                                 f"locked); wait for it to finish, or write to another "
                                 f"file") from None
        rows = _read_checked(out, fh, header, key_columns, redo_bad, column_types)
    except BaseException:
        fh.close()
        raise
    return io.TextIOWrapper(fh, encoding="utf-8", newline=""), rows


def _read_checked(out, fh, header, key_columns, redo_bad, column_types):
    """The checks of :func:`_open_out` on the open, locked file; leaves it at its end."""
    data = fh.read()
    head = _header_line(header)
    if not data or (b"\n" not in data and head.startswith(data)):
        # new, or only a header cut short by a kill: the header, written whole
        fh.seek(0)
        fh.truncate()
        fh.write(head)
        fh.flush()
        return []
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{out}: is not a sweep's CSV file (not UTF-8 text); write to "
                         f"another file") from None
    cut = not text.endswith("\n")  # the last line was cut short by a kill: dropped below
    whole = text[: text.rfind("\n") + 1]
    reader = csv.reader(io.StringIO(whole, newline=""))
    try:
        existing = next(reader, None)
        numbered = [(reader.line_num, r) for r in reader if r]
    except csv.Error as exc:
        raise ValueError(f"{out}:{reader.line_num}: not CSV ({exc}); write to another "
                         f"file") from None
    if existing != header:
        existing = existing or []
        extra = [c for c in existing if c not in header]
        missing = [c for c in header if c not in existing]
        raise ValueError(f"{out}: holds another sweep's columns, or is not a sweep's file "
                         f"(only in the file: {clip(', '.join(extra)) or '-'}; only in "
                         f"this sweep: {clip(', '.join(missing)) or '-'}; or another "
                         f"order): write to another file")
    rows, bad = check_rows(numbered, header, key_columns, column_types)
    if bad and not redo_bad:
        line, why = bad[0]
        more = f" (and {len(bad) - 1} more bad rows)" if len(bad) > 1 else ""
        raise ValueError(f"{out}:{line}: bad row: {why}{more}; the file is unchanged: run "
                         f"again with --redo-bad to drop the bad rows and run their plans "
                         f"again")
    if bad:  # told to: rewrite the file with its good rows only, under the lock
        buf = io.StringIO(newline="")
        writer = csv.writer(buf)
        writer.writerow(header)
        for row in rows:
            writer.writerow([row[c] for c in header])
        fh.seek(0)
        fh.truncate()
        fh.write(buf.getvalue().encode("utf-8"))
        fh.flush()
        os.fsync(fh.fileno())
    elif cut:
        fh.truncate(len(whole.encode("utf-8")))
    fh.seek(0, os.SEEK_END)
    return rows


def run_sweep(tasks, out, *, executor=None, progress=None, timeout=None, redo_bad=False,
              on_row=None):
    """Run the tasks not yet in ``out`` and append one CSV row per plan as it finishes.

    Parameters
    ----------
    tasks : iterable of Task, or of CrowdTask
        One kind of task per sweep (a kind has its own columns).  Duplicates (the same
        inputs) are run once.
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
    redo_bad : bool
        Drop the file's bad rows (:func:`check_rows`) and run their plans again, instead of
        refusing the file.
    on_row : callable, optional
        ``on_row(row)`` with each row's dict as it is written (the keys that are not
        columns too, such as a crowd episode's ``json``).

    Returns
    -------
    SweepResult

    Raises
    ------
    ValueError
        If ``out`` holds another sweep's columns or a bad row (without ``redo_bad``), is
        locked by another sweep or is not a regular file, or a task's scenario cannot be
        built (a missing file, a bad gallery spec, a bad uncertainty), before any plan runs
        and with the file unchanged.
    """
    t0 = time.perf_counter()
    tasks = list(tasks)
    kinds = {type(t) for t in tasks} or {Task}
    if len(kinds) > 1:
        names = ", ".join(sorted(k.__name__ for k in kinds))
        raise ValueError(f"one kind of task per sweep (got {names})")
    kind = kinds.pop()
    key_columns, result_columns = kind.columns(tasks)
    header = key_columns + result_columns
    unique = {}
    for task in tasks:
        unique.setdefault(_key(task.inputs(), key_columns), task)
    # What the tasks share (a scenario) is built here, once, so bad input fails before any work.
    contexts = {}
    for task in unique.values():
        if task.context_key() not in contexts:
            contexts[task.context_key()] = task.context()
    fh, rows = _open_out(out, header, key_columns, redo_bad, kind.column_types())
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
            if on_row is not None:
                on_row(row)

        report()
        if executor is None:
            for _, task in todo:
                try:
                    row = task.run(contexts[task.context_key()])
                except Exception as exc:  # reported, and retried on resume
                    failed.append((task, exc))
                else:
                    record(row)
                report()
        else:
            _run_on(executor, todo, contexts, record, failed, report, timeout, t0)
    return SweepResult(len(unique), skipped, written, failed, time.perf_counter() - t0)


def _run_on(executor, todo, contexts, record, failed, report, timeout, t0):
    pending = {}
    try:
        for _, task in todo:
            pending[executor.submit(task.run, contexts[task.context_key()])] = task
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


def _die_with_parent(parent):
    """A pool worker's initializer: a daemon thread that ends the worker within a second of
    its parent's death (the worker is then re-parented, so ``getppid`` changes), which a
    SIGKILL of the sweep gives no chance to clean up."""

    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def _check_scheduler_address(scheduler):
    """The ``--scheduler`` address as ``tcp://host:port``; a ValueError in one line if it is
    not one this command can use."""
    text = str(scheduler).strip()
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme == "tls":
        raise ValueError(f"--scheduler {clip(text)}: tls:// needs certificates, which the "
                         f"command line does not take; use a tcp:// address, or "
                         f"run_sweep with a distributed.Client made with security=... in "
                         f"Python")
    if scheme != "tcp":
        raise ValueError(f"--scheduler {clip(text)}: expected tcp://HOST:PORT (the "
                         f"{scheme}:// scheme cannot be used from the command line)")
    host, colon, port = rest.rpartition(":")
    if not colon or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"--scheduler {clip(text)}: expected tcp://HOST:PORT")
    return f"tcp://{rest}"


def _probe_scheduler(address, timeout):
    """Ask the server at ``address`` who it is, within ``timeout`` [s]: a ValueError in one
    line unless a Dask scheduler answers (a server that sends other bytes, or none)."""
    import asyncio

    from distributed.comm import connect

    async def identity():
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity"})
            return await comm.read()
        finally:
            comm.abort()

    # in a thread of its own: a notebook's kernel already runs an event loop in this one
    outcome = {}

    def run():
        try:
            outcome["reply"] = asyncio.run(asyncio.wait_for(identity(), timeout))
        except BaseException as exc:  # handed to the caller below
            outcome["error"] = exc

    worker = threading.Thread(target=run, name="probe-scheduler", daemon=True)
    worker.start()
    worker.join(timeout + 5.0)
    exc = outcome.get("error")
    if worker.is_alive() or isinstance(exc, TimeoutError | asyncio.TimeoutError):
        raise ValueError(f"--scheduler {address}: no answer within {timeout:g} s (is a Dask "
                         f"scheduler listening there?)") from None
    if exc is not None:  # refused, reset, or bytes that are not Dask's protocol
        raise ValueError(f"--scheduler {address}: cannot connect to a Dask scheduler "
                         f"({type(exc).__name__}: {clip(str(exc), 80)})") from None
    reply = outcome["reply"]
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise ValueError(f"--scheduler {address}: the server there is not a Dask scheduler")


@contextlib.contextmanager
def _dask_executor(scheduler, timeout=None):
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    try:
        from distributed import Client
    except ImportError as exc:
        raise ValueError("--scheduler needs dask's distributed package: install the "
                         "'cluster' extra (pip install 'ellipse-planner[cluster]')") from exc
    address = _check_scheduler_address(scheduler)
    _probe_scheduler(address, timeout)
    try:
        client = Client(address, timeout=timeout)
    except Exception as exc:
        raise ValueError(f"--scheduler {address}: cannot connect ({type(exc).__name__}: "
                         f"{clip(str(exc), 80)})") from None
    with client:
        yield client.get_executor()


@contextlib.contextmanager
def sweep_executor(workers=None, scheduler=None):
    """The executor the command line's ``sweep`` runs on, closed on exit.

    ``scheduler`` (an address such as ``tcp://127.0.0.1:8786``): a Dask cluster, through
    ``distributed.Client(scheduler).get_executor()`` (needs the ``cluster`` extra), after the
    server there has answered as a Dask scheduler within :data:`CONNECT_TIMEOUT` (a
    ValueError in one line otherwise; ``tls://`` and in-process addresses are refused).
    Else a local ``ProcessPoolExecutor`` of ``workers`` processes (default: the cores this
    process may use), whose workers exit when this process dies; ``workers=1`` gives
    ``None``, which :func:`run_sweep` runs in this process.
    """
    if scheduler is not None:
        with _dask_executor(scheduler) as executor:
            yield executor
        return
    if workers is None:
        workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") \
            else (os.cpu_count() or 1)
    if workers == 1:
        yield None
        return
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_die_with_parent,
                               initargs=(os.getpid(),))
    try:
        yield pool
    finally:
        # On an interrupt, do not wait for the queued plans.
        pool.shutdown(wait=True, cancel_futures=True)
