"""Command line: ``python -m ellipse_planner {plan,robustness,sweep,crowd,figures} ...``.

Bad arguments and bad scenario files give a one-line ``error: ...`` on stderr and exit
status 2; ``plan`` exits 1 when no certified path was found, ``robustness`` when the robust
path collides in some run, ``sweep`` when some plan raised and ``crowd`` when some episode
raised (run it again to resume).
Ctrl-C prints ``interrupted`` on stderr and exits with status 130 (128 + SIGINT, what a shell
reports for a process killed by Ctrl-C).

``--h``, ``--k`` and ``--theta-bound-deg`` take a number in ``[0, 1e6]``
(:data:`ellipse_planner.scenario.MAX_MAGNITUDE`, the bound a scenario file has too).  An
option's value may be any spelling of a negative number (``--h -inf``, ``--seed -1e3``), so
that it gets its own error message; a long value is cut short when an error echoes it.

``robustness --runs`` takes 1 to 10,000,000 runs
(:data:`ellipse_planner.robustness.MAX_RUNS`) and reports its progress on stderr, in
``--json`` mode too: a line at each 10 % of the runs of both paths (and at least every 30 s
between), with one estimate of the time left over both, so that a long study is not silent
and not a line a second.

``crowd`` runs closed-loop episodes through a recorded crowd (issue 22)::

    python -m ellipse_planner crowd --scene zara01 --episodes 0-19 \
        --planner ours,constant,nominal --out crowd.csv [--json] [--workers N]

``--scene`` is a vendored scene (``eth``, ``hotel``, ``zara01``, ``zara02``,
``students001``) or a track file of the same format; ``--episodes`` takes ``A-B``
(inclusive), ``N`` or both comma-separated, indices 0 to 999
(:data:`ellipse_planner.sweep.MAX_EPISODES`); episode ``i`` is
``episodes(scene, max + 1, seed=--episode-seed)[i]`` and runs with the generator
``--seed + i``; ``--planner`` takes one or more names of the crowd planners' registry
(with ``ellipse_planner.crowd_peers``'s once it exists), all on the same episodes.  One CSV
row per scene, planner and episode, resumable, on a local pool or Dask, as ``sweep``
(:class:`ellipse_planner.sweep.CrowdTask`).  With ``--json`` each episode run now (not the
rows already in ``--out``) prints one line: its ``CrowdResult.to_dict()`` with the executed
trajectory as ``[t, x, y]`` rows every 0.1 s, times on the recording's clock (frame / 25 s).
Without ``--json``, a table per planner of the episodes in ``--out`` goes to stdout.
Collisions are results, not errors: the exit status is 0 unless an episode raised.

With ``--json``, ``plan`` and ``robustness`` print one line of strict JSON (RFC 8259, which
has no ``Infinity`` or ``NaN``): a number that is not finite is written ``null``.  That
happens to ``max_obstacle_function`` (and ``nominal_max_obstacle_function``) of a scenario
without obstacles, where it is -inf because there is nothing to come near, and to any value
that overflowed.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time

import numpy as np

from .checks import clip as _clip
from .crowd import DEFAULT_HORIZON
from .ga import MUTATIONS
from .gallery import GALLERY
from .minimizers import MINIMIZERS
from .objective import COSTS
from .paths import PATH_FAMILIES
from .robustness import MAX_RUNS, PERTURBATIONS
from .safe_sets import SAFE_SETS
from .scenario import MAX_MAGNITUDE
from .sweep import MAX_TASKS

__all__ = ["main"]

PROGRESS_EVERY = 25  # generations between progress lines of `plan`
PROGRESS_SECONDS = 1.0  # [s] least time between `sweep`'s progress lines


# Every spelling of a negative number that float() reads, "-inf" and "-1e3" included.
_NEGATIVE_NUMBER = re.compile(r"^-(?:(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?|inf|infinity|nan)$",
                              re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message instead of usage plus message, and option
    values that may look like negative numbers of any spelling."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse takes a token after an option for a value only if it does not look like
        # an option, and only "-1" and "-1.5" look like numbers to it: "--h -inf" and
        # "--h -1e3" gave "expected one argument" instead of the value's own error.  No
        # option of ours looks like a number, so widening argparse's test (an attribute it
        # sets in __init__) cannot hide one.
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def _nonneg_float(text):
    """argparse type: a finite float in ``[0, MAX_MAGNITUDE]``, the scenario's own bound on
    uncertainty (larger values make the geometry overflow)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {_clip(text)!r}") from None
    if not np.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0 (got {_clip(text)})")
    if value > MAX_MAGNITUDE:
        raise argparse.ArgumentTypeError(f"must be at most {MAX_MAGNITUDE:g} "
                                         f"(got {_clip(text)})")
    return value


def _int_at_least(minimum, maximum=None):
    """argparse type: an integer >= ``minimum`` (and <= ``maximum``, if given)."""

    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {_clip(text)!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum} (got {_clip(text)})")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be at most {maximum} (got {_clip(text)})")
        return value

    return parse


def _positive_float(text):
    """argparse type: a finite float in ``(0, MAX_MAGNITUDE]``."""
    try:
        value = _nonneg_float(text)
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace(">= 0", "> 0")) from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0 (got {_clip(text)})")
    return value


def _folder(text):
    """argparse type: a folder name, not empty (which would mean the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must name a folder (got {text!r})")
    return text


_seed = _int_at_least(0)
_positive_int = _int_at_least(1)
_runs = _int_at_least(1, MAX_RUNS)


def _fraction(text):
    """argparse type: a float in [0, 1]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {_clip(text)!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1] (got {_clip(text)})")
    return value


def _one_of(choices):
    """argparse type: one of ``choices``."""

    def parse(text):
        if text not in choices:
            raise argparse.ArgumentTypeError(f"must be one of {', '.join(choices)} "
                                             f"(got {_clip(text)!r})")
        return text

    return parse


def _list_of(item):
    """argparse type: comma-separated values of type ``item``, at least one."""

    def parse(text):
        parts = text.split(",")
        if any(not p.strip() for p in parts):
            raise argparse.ArgumentTypeError(f"expected a comma-separated list without empty "
                                             f"items (got {_clip(text)!r})")
        return [item(p.strip()) for p in parts]

    return parse


def _seed_list(text):
    """argparse type: seeds as ``0-99``, ``3,5,8`` or both (``0-9,20-29``), in order, each
    once."""
    seeds = []
    for part in _list_of(str)(text):
        lo, dash, hi = part.partition("-")
        if dash:
            first, last = _seed(lo), _seed(hi)
            if last < first:
                raise argparse.ArgumentTypeError(f"empty range {_clip(part)!r}")
            if len(seeds) + (last - first + 1) > MAX_TASKS:  # counted before it is built
                raise argparse.ArgumentTypeError(
                    f"at most {MAX_TASKS} seeds in one sweep (got {_clip(part)!r})")
            seeds.extend(range(first, last + 1))
        else:
            seeds.append(_seed(part))
        if len(seeds) > MAX_TASKS:
            raise argparse.ArgumentTypeError(f"at most {MAX_TASKS} seeds in one sweep")
    return list(dict.fromkeys(seeds))


def _finite_or_null(value):
    """``value`` with every non-finite float, inside lists and dicts too, replaced by None."""
    if isinstance(value, float):  # numpy's float64 included
        return value if math.isfinite(value) else None
    if isinstance(value, list):
        return [_finite_or_null(v) for v in value]
    if isinstance(value, dict):
        return {key: _finite_or_null(v) for key, v in value.items()}
    return value


def _print_json(obj):
    """Print ``obj`` as one line of strict JSON (non-finite floats become ``null``)."""
    print(json.dumps(_finite_or_null(obj), allow_nan=False))


_SCENARIO_HELP = ("the paper's five ellipses (default), a gallery scenario "
                  f"gallery:NAME[:N[:SEED]] (NAME one of {', '.join(GALLERY)}; N obstacles, "
                  "layout seed SEED) or a scenario file")


def _add_planning_options(p):
    p.add_argument("--scenario", default="paper", metavar="paper|gallery:NAME|FILE.toml",
                   help=_SCENARIO_HELP)
    p.add_argument("--h", type=_nonneg_float, default=None, metavar="H",
                   help="centre uncertainty along x for every obstacle [length]")
    p.add_argument("--k", type=_nonneg_float, default=None, metavar="K",
                   help="centre uncertainty along y for every obstacle [length]")
    p.add_argument("--theta-bound-deg", type=_nonneg_float, default=None, metavar="D",
                   help="rotation uncertainty for every obstacle [deg]")
    p.add_argument("--seed", type=_seed, default=0, metavar="N", help="random seed (default 0)")
    p.add_argument("--mode", choices=("certified", "paper"), default="certified",
                   help="certified (default) or the paper's sampled check only")
    p.add_argument("--path", choices=tuple(PATH_FAMILIES), default="paper",
                   help="path family (default: the paper's linear spline, goal at 7 s)")
    p.add_argument("--minimizer", choices=tuple(MINIMIZERS), default="ga",
                   help="optimiser: the MATLAB-faithful GA (default) or scipy's "
                        "differential evolution")
    _add_path_options(p)
    p.add_argument("--v-max", type=_positive_float, default=None, metavar="V",
                   help="speed limit [length/s], proved on the whole interval")
    p.add_argument("--objective", choices=COSTS, default=None,
                   help="what to minimise: the paper's PL + CF + ||x|| (default for --path "
                        "paper), the path length (default otherwise) or the arrival time")
    _add_safe_set_option(p)


def _add_safe_set_option(p):
    summaries = "; ".join(f"{name}: {s.summary}" for name, s in SAFE_SETS.items())
    p.add_argument("--safe-set", choices=tuple(SAFE_SETS), default="box",
                   help=f"what the planner avoids (default box). {summaries}")


def _parser():
    """The argument parser, and the subcommands' parsers by name."""
    parser = _Parser(
        prog="python -m ellipse_planner",
        description="Path planning among moving uncertain ellipses (Singh & Gopal).",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    pl = sub.add_parser("plan", help="plan a path with the GA and certify it")
    _add_planning_options(pl)
    pl.add_argument("--json", action="store_true", help="print one JSON object")
    rb = sub.add_parser("robustness", help="plan, then the Monte-Carlo study on the true ellipses")
    _add_planning_options(rb)
    rb.add_argument("--runs", type=_runs, default=500, metavar="R",
                    help=f"simulation runs (default 500, as in the paper; at most {MAX_RUNS})")
    rb.add_argument("--perturbation", default="constant",
                    choices=PERTURBATIONS,
                    help="perturbation model (default constant)")
    rb.add_argument("--json", action="store_true", help="print one JSON object")
    _add_sweep_parser(sub)
    _add_crowd_parser(sub)
    fig = sub.add_parser("figures", help="regenerate the paper's figures")
    fig.add_argument("--out", type=_folder, default="figures",
                     help="output folder (default: figures/)")
    fig.add_argument("--readme", default=None, metavar="FILE",
                     help="also put the reproduction table into FILE (a README with the "
                          "reproduction markers)")
    _add_safe_set_option(fig)
    return parser, sub.choices


#: The sweep's planner options: flag -> (plan's keyword, argparse type of one value).
_SWEEP_OPTIONS = {
    "--population-size": ("population_size", _int_at_least(2)),
    "--elite-count": ("elite_count", _int_at_least(0)),
    "--crossover-fraction": ("crossover_fraction", _fraction),
    "--mutation": ("mutation", _one_of(MUTATIONS)),
    "--max-generations": ("max_generations", _positive_int),
    "--max-stall-generations": ("max_stall_generations", _positive_int),
    "--n-starts": ("n_starts", _positive_int),
}


def _add_path_options(p):
    """--order, --control-points and --free-arrival: the same for plan and sweep."""
    p.add_argument("--order", type=_int_at_least(1), default=4, metavar="N",
                   help="--path bspline: spline order (degree + 1, >= 2; default 4, cubic)")
    p.add_argument("--control-points", type=_int_at_least(1), default=7, metavar="M",
                   help="--path bspline: control points, start and goal included "
                        "(>= the order; default 7)")
    p.add_argument("--free-arrival", action="store_true",
                   help="--path bspline: the arrival time is a decision variable, bounded "
                        "by the horizon (default: arrive at 7 s)")


def _add_sweep_parser(sub):
    sw = sub.add_parser(
        "sweep", help="many plans: scenarios x uncertainty x safe sets x settings x seeds, "
                      "one CSV row each, resumable",
        description="Run plan over the Cartesian product of the comma-separated lists below "
                    "and append one CSV row per plan to --out as it finishes. Rows already "
                    "in --out are skipped, so running the same command again resumes it. "
                    "Progress, with an estimate of the time left, goes to stderr.")
    sw.add_argument("--scenario", type=_list_of(str), default=["paper"],
                    metavar="SPEC[,SPEC...]", help=_SCENARIO_HELP)
    sw.add_argument("--seeds", type=_seed_list, default=[0], metavar="0-99[,120,...]",
                    help="seeds: ranges and single seeds, comma-separated (default 0)")
    for flag, what in (("--h", "centre uncertainty along x [length]"),
                       ("--k", "centre uncertainty along y [length]"),
                       ("--theta-bound-deg", "rotation uncertainty [deg]")):
        sw.add_argument(flag, type=_list_of(_nonneg_float), default=[None], metavar="V[,V...]",
                        help=f"{what} for every obstacle, one level per value (default: the "
                             f"scenario's own)")
    sw.add_argument("--safe-set", type=_list_of(_one_of(tuple(SAFE_SETS))), default=["box"],
                    metavar="S[,S...]", help=f"safe sets, of {', '.join(SAFE_SETS)} "
                                             f"(default box)")
    for flag, (name, _) in _SWEEP_OPTIONS.items():
        sw.add_argument(flag, type=_list_of(_SWEEP_OPTIONS[flag][1]), default=None,
                        metavar="V[,V...]", dest=name,
                        help=f"plan's {name}, one setting per value (default: plan's)")
    sw.add_argument("--mode", choices=("certified", "paper"), default="certified",
                    help="certified (default) or the paper's sampled check only")
    sw.add_argument("--path", choices=tuple(PATH_FAMILIES), default="paper",
                    help="path family (default: the paper's); the same family as plan's")
    _add_path_options(sw)
    sw.add_argument("--minimizer", choices=tuple(MINIMIZERS), default="ga",
                    help="optimiser (default ga)")
    sw.add_argument("--out", required=True, metavar="FILE.csv",
                    help="the CSV file: created, or resumed if it exists (its rows are "
                         "checked first; a bad one stops the sweep with the file unchanged)")
    sw.add_argument("--redo-bad", action="store_true",
                    help="drop the bad rows of --out (cut short, merged, unreadable or "
                         "duplicated) and run their plans again")
    sw.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                    help="local processes (default: one per core; 1 runs in this process)")
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run on the Dask cluster whose scheduler is at ADDRESS (e.g. "
                         "tcp://127.0.0.1:8786) instead; needs the 'cluster' extra")


def _episode_list(text):
    """argparse type: episode indices as ``0-99``, ``3,5,8`` or both, in order, each once,
    every one in ``[0, MAX_EPISODES)``."""
    from .sweep import MAX_EPISODES

    top = MAX_EPISODES - 1
    out = []
    for part in _list_of(str)(text):
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part, flags=re.ASCII)
        if m is None:
            if re.fullmatch(r"-\d+(?:-\d+)?", part, flags=re.ASCII):
                raise argparse.ArgumentTypeError(f"episode indices are >= 0 (got "
                                                 f"{_clip(part)!r})")
            raise argparse.ArgumentTypeError(f"expected N or A-B, comma-separated (got "
                                             f"{_clip(part)!r})")
        first = int(m[1])
        last = first if m[2] is None else int(m[2])
        if last < first:
            raise argparse.ArgumentTypeError(f"empty range {_clip(part)!r} (write A-B with "
                                             f"A <= B)")
        if last > top:
            raise argparse.ArgumentTypeError(f"episode indices run from 0 to {top} (got "
                                             f"{_clip(part)!r})")
        out.extend(range(first, last + 1))
    return list(dict.fromkeys(out))


def _add_crowd_parser(sub):
    from .sweep import MAX_EPISODES, crowd_planners
    from .tracks import SCENES

    planners = crowd_planners()
    summaries = "; ".join(f"{name}: {getattr(f, 'summary', '') or name}"
                          for name, f in planners.items())
    cr = sub.add_parser(
        "crowd", help="closed-loop episodes through a recorded crowd (ETH/UCY), planners "
                      "side by side: one CSV row per episode, resumable",
        description="Run each planner on the same episodes of a recorded scene (start and "
                    "goal across it at a busy moment, the people replayed as recorded, the "
                    "robot replanning every --replan-every seconds) and append one CSV row "
                    "of metrics per scene, planner and episode to --out as it finishes. Rows "
                    "already in --out are skipped, so running the same command again "
                    "resumes it. Progress goes to stderr.")
    cr.add_argument("--scene", required=True, metavar="NAME|FILE",
                    help=f"a vendored scene ({', '.join(SCENES)}) or a track file "
                         f"('frame id x y' a line, frames 0.4 s apart)")
    cr.add_argument("--episodes", type=_episode_list, default=[0], metavar="0-99[,120,...]",
                    help=f"episode indices: ranges A-B (inclusive) and single ones, "
                         f"comma-separated, each in 0..{MAX_EPISODES - 1} (default 0)")
    cr.add_argument("--planner", type=_list_of(_one_of(tuple(planners))), default=["ours"],
                    metavar="P[,P...]",
                    help=f"planners, all on the same episodes (default ours). {summaries}")
    cr.add_argument("--out", required=True, metavar="FILE.csv",
                    help="the CSV file: created, or resumed if it exists (its rows are "
                         "checked first; a bad one stops the run with the file unchanged)")
    cr.add_argument("--json", action="store_true",
                    help="print one JSON line per episode run now: its metrics, start, goal "
                         "and the executed trajectory as [t, x, y] rows every 0.1 s (times "
                         "on the recording's clock)")
    cr.add_argument("--episode-seed", type=_seed, default=0, metavar="N",
                    help="seed of the episodes' start/goal draw (default 0)")
    cr.add_argument("--seed", type=_seed, default=0, metavar="N",
                    help="episode i runs with the random generator seed + i (default 0)")
    cr.add_argument("--replan-every", type=_positive_float, default=0.4, metavar="S",
                    help="replanning period and planning deadline [s] (default 0.4; at most "
                         "--horizon)")
    cr.add_argument("--horizon", type=_positive_float, default=DEFAULT_HORIZON, metavar="S",
                    help=f"look-ahead of each plan [s] (default {DEFAULT_HORIZON:g}: at the "
                         f"protocol's 4.8 s the predicted boxes close a crowd)")
    cr.add_argument("--v-max", type=_positive_float, default=1.2, metavar="V",
                    help="the robot's speed limit [m/s] (default 1.2; the episodes are drawn "
                         "for 1.2 whatever it is)")
    cr.add_argument("--robot-radius", type=_nonneg_float, default=0.3, metavar="R",
                    help="the robot's radius [m] (default 0.3)")
    cr.add_argument("--z", type=_positive_float, default=2.0, metavar="Z",
                    help="predicted boxes' half-widths in standard deviations (default 2)")
    cr.add_argument("--observation-noise", type=_nonneg_float, default=0.0, metavar="M",
                    help="standard deviation of noise on each observed position [m] "
                         "(default 0)")
    cr.add_argument("--enforce-deadline", action="store_true",
                    help="discard a plan that took longer than --replan-every (the "
                         "fall-back applies); default: use it, and report the share of "
                         "deadlines met")
    cr.add_argument("--redo-bad", action="store_true",
                    help="drop the bad rows of --out and run their episodes again")
    cr.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                    help="local processes (default: one per core; 1 runs in this process)")
    cr.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run on the Dask cluster whose scheduler is at ADDRESS instead "
                         "(needs the 'cluster' extra; a track file must be readable at the "
                         "same path on the workers)")


def _count(n, noun):
    """``1 row``, ``2 rows``."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _duration(seconds):
    """``seconds`` as ``42 s``, ``3 min 05 s`` or ``2 h 07 min``."""
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


def _progress(command, noun, out):
    """``run_sweep``'s progress callback: a line on stderr at the start, at the end and at
    most every PROGRESS_SECONDS between."""
    last = [-math.inf]

    def progress(p):
        now = time.monotonic()
        if p.done < p.todo and p.done > 0 and now - last[0] < PROGRESS_SECONDS:
            return
        last[0] = now
        left = "" if p.remaining is None else f", about {_duration(p.remaining)} left"
        failed = f", {p.failed} failed" if p.failed else ""
        print(f"{command}: {p.done}/{p.todo} {noun} done{failed} ({p.skipped} already in "
              f"{out}); {_duration(p.elapsed)} elapsed{left}", file=sys.stderr, flush=True)

    return progress


def _crowd(args):
    from .sweep import crowd_tasks, run_sweep, sweep_executor

    if args.workers is not None and args.scheduler is not None:
        raise ValueError("give --workers or --scheduler, not both")
    if args.replan_every > args.horizon:
        raise ValueError(f"--replan-every {args.replan_every:g} must not exceed --horizon "
                         f"{args.horizon:g}")
    tasks = crowd_tasks(args.scene, args.episodes, args.planner,
                        episode_seed=args.episode_seed, seed=args.seed,
                        replan_every=args.replan_every, horizon=args.horizon,
                        v_max=args.v_max, robot_radius=args.robot_radius, z=args.z,
                        observation_noise=args.observation_noise,
                        enforce_deadline=args.enforce_deadline)

    def on_row(row):
        _print_json(row["json"])
        sys.stdout.flush()

    try:
        with sweep_executor(workers=args.workers, scheduler=args.scheduler) as executor:
            result = run_sweep(tasks, args.out, executor=executor,
                               progress=_progress("crowd", "episodes", args.out),
                               redo_bad=args.redo_bad, on_row=on_row if args.json else None)
    except OSError as exc:  # --out cannot be read or written
        raise ValueError(f"--out {args.out!r}: {exc.strerror or exc}") from None
    for task, exc in result.failed[:5]:
        print(f"failed: {task.scene} {task.planner} episode {task.episode}: "
              f"{type(exc).__name__}: {_clip(str(exc), 200)}", file=sys.stderr)
    if not args.json:
        _crowd_table(tasks, args.out)
    if result.failed:
        print(f"crowd: {len(result.failed)} episodes failed; run the same command again to "
              f"retry them (the {result.skipped + result.written} rows in {args.out} are "
              f"kept)", file=sys.stderr)
        return 1
    print(f"crowd: {_count(result.written, 'row')} written, {result.skipped} already there: "
          f"{_count(result.total, 'episode')} in {args.out}", file=sys.stderr)
    return 0


def _crowd_table(tasks, out):
    """Per planner, over this run's episodes that have a row in ``out``: how many, the
    share that reached the goal, the collisions (moving / stopped), the median of the
    episodes' median planning times and the mean share of deadlines met."""
    from .sweep import CROWD_INPUT_COLUMNS, read_rows

    def key(values):
        return tuple(str(values[c]) for c in CROWD_INPUT_COLUMNS)

    wanted = {key(t.inputs()): t.planner for t in tasks}
    rows = {}
    for row in read_rows(out):
        planner = wanted.get(key(row))
        if planner is not None:
            rows.setdefault(planner, []).append(row)
    print("planner        episodes  success  collisions moving/stopped  plan s (median)  "
          "deadline met")
    for planner in dict.fromkeys(t.planner for t in tasks):
        got = rows.get(planner, [])
        if not got:
            print(f"{planner:<14} {0:>8}")
            continue
        success = np.mean([r["success"] == "True" for r in got])
        moving = sum(int(r["collisions_moving"]) for r in got)
        stopped = sum(int(r["collisions_stopped"]) for r in got)
        median = np.median([float(r["plan_seconds_median"]) for r in got])
        met = np.mean([float(r["deadline_met"]) for r in got])
        print(f"{planner:<14} {len(got):>8}  {success:>7.0%}  {moving:>17}/{stopped:<8}"
              f"{median:>16.3f}  {met:>12.0%}")


def _sweep(args):
    from .sweep import make_tasks, run_sweep, sweep_executor

    if args.workers is not None and args.scheduler is not None:
        raise ValueError("give --workers or --scheduler, not both")
    options = {name: getattr(args, name) for name, _ in _SWEEP_OPTIONS.values()
               if getattr(args, name) is not None}
    tasks = make_tasks(args.scenario, args.seeds, h=args.h, k=args.k,
                       theta_bound_deg=args.theta_bound_deg, safe_sets=args.safe_set,
                       options=options, mode=args.mode, path=args.path,
                       minimizer=args.minimizer, path_options=_path_options(args))
    try:
        with sweep_executor(workers=args.workers, scheduler=args.scheduler) as executor:
            result = run_sweep(tasks, args.out, executor=executor,
                               progress=_progress("sweep", "plans", args.out),
                               redo_bad=args.redo_bad)
    except OSError as exc:  # --out cannot be read or written
        raise ValueError(f"--out {args.out!r}: {exc.strerror or exc}") from None
    for task, exc in result.failed[:5]:
        print(f"failed: {task}: {type(exc).__name__}: {_clip(str(exc), 200)}", file=sys.stderr)
    if result.failed:
        print(f"sweep: {len(result.failed)} plans failed; run the same command again to retry "
              f"them (the {result.skipped + result.written} rows in {args.out} are kept)",
              file=sys.stderr)
        return 1
    print(f"sweep: {_count(result.written, 'row')} written, {result.skipped} already there: "
          f"{_count(result.total, 'plan')} in {args.out}", file=sys.stderr)
    return 0


def _scenario(args):
    from .gallery import scenario_from_spec

    tb = None if args.theta_bound_deg is None else float(np.deg2rad(args.theta_bound_deg))
    return scenario_from_spec(args.scenario, h=args.h, k=args.k, theta_bound=tb)


def _path_options(args):
    """The path family's options from ``--order``, ``--control-points`` and
    ``--free-arrival``: what ``plan`` and ``sweep`` both build (one family for one
    ``--path``)."""
    if args.path == "bspline":
        return dict(order=args.order, control_points=args.control_points,
                    free_arrival=args.free_arrival)
    for flag, value, default in (("--order", args.order, 4),
                                 ("--control-points", args.control_points, 7),
                                 ("--free-arrival", args.free_arrival, False)):
        if value != default:
            raise ValueError(f"{flag} needs --path bspline (the paper's family is fixed)")
    return {}


def _plan_options(args, scenario):
    """Keyword arguments of ``plan`` from the command line."""
    from .paths import get_path

    family = get_path(args.path, scenario, **_path_options(args))
    return dict(mode=args.mode, safe_set=args.safe_set, minimizer=args.minimizer,
                path=family, cost=args.objective, v_max=args.v_max)


def path_samples(path, x, dt=0.01):
    """Rows ``[t, x, y]`` of a path every ``dt`` [s] from 0 to its arrival, the last row
    exactly at the arrival: the path for tools that do not read this package."""
    t_goal = float(path.arrival_time(np.asarray(x)[None])[0])
    t = np.arange(0.0, t_goal, dt)
    t = np.append(t[t < t_goal - 1e-9], t_goal)
    pos = path.positions(np.asarray(x)[None], t)[0]
    return np.column_stack([t, pos]).tolist()


def _plan(args):
    from .planner import plan

    scenario = _scenario(args)
    options = _plan_options(args, scenario)

    def progress(res):
        if res.nit % PROGRESS_EVERY == 0:
            print(f"generation {res.nit}: best fitness {res.fun:.6f}", file=sys.stderr,
                  flush=True)

    t0 = time.perf_counter()
    if not args.json and args.minimizer == "ga":
        options["callback"] = progress
    res = plan(scenario, rng=args.seed, progress=_say, **options)
    seconds = time.perf_counter() - t0
    if args.json:
        out = {
            "x": [float(v) for v in res.x],
            "fun": res.fun,
            "path_length": res.path_length,
            "t_goal": res.t_goal,
            "speed_bound": res.speed_bound,
            "v_max": args.v_max,
            "objective": res.cost,
            "collisions": int(res.collisions),
            "max_obstacle_function": res.max_obstacle_function,
            "certified": bool(res.certified),
            "safe_set": args.safe_set,
            "path": args.path,
            "minimizer": args.minimizer,
            "nit": int(res.nit),
            "nfev": int(res.nfev),
            "fallback": bool(res.fallback),
            "seconds": seconds,
            "success": bool(res.success),
            "message": res.message,
            "samples": (path_samples(options["path"], res.x)
                        if np.all(np.isfinite(res.x)) else None),
        }
        _print_json(out)
    else:
        print(f"{'success' if res.success else 'FAILED'}: {res.message}")
        print(f"x = [{', '.join(f'{v:.6f}' for v in res.x)}]")
        print(f"fitness {res.fun:.6f} = {_fitness_terms(res)}; max obstacle function "
              f"{res.max_obstacle_function:.4f} at t = {res.t_max_obstacle_function:.2f} s")
        if res.nit or not res.seed_routes:
            print(f"{res.nit} generations, {res.nfev} evaluations, {seconds:.3f} s")
        else:
            routes = [r for r in res.seed_routes if "certified" in r]
            print(f"lattice seed stage: {len(routes)} routes refined, "
                  f"{sum(r['certified'] for r in routes)} certified, {seconds:.3f} s")
    return 0 if res.success else 1


def _fitness_terms(res):
    """The fitness's terms as the cost adds them, each with its value: the paper's
    ``PL + CF + ||x||``, the length's ``PL + CF`` or the time's ``T + CF``, and whatever the
    speed limit's penalty adds."""
    cf = int(res.collisions)
    if res.cost == "paper":
        norm = float(np.sqrt(np.dot(res.x, res.x)))
        parts, known = [f"path length {res.path_length:.6f}", f"collisions {cf}",
                        f"norm ||x|| {norm:.6f}"], res.path_length + cf + norm
    elif res.cost == "time":
        parts, known = [f"arrival time {res.t_goal:.6f}", f"collisions {cf}"], res.t_goal + cf
    elif res.cost == "length":
        parts, known = [f"path length {res.path_length:.6f}", f"collisions {cf}"], \
            res.path_length + cf
    else:  # a registered cost of someone else's: its name
        return str(res.cost)
    rest = float(res.fun) - known
    if np.isfinite(rest) and abs(rest) > 1e-9 * max(1.0, abs(float(res.fun))):
        parts.append(f"speed penalty {rest:.6f}")
    return " + ".join(parts)


def _say(msg):
    print(msg, file=sys.stderr, flush=True)


#: ``robustness``'s progress: a line per 10 % of the runs, and one at least every this many
#: seconds between them [s] (a run of 2e6 runs printed 573 lines at one a second).
RUNS_PROGRESS_SECONDS = 30.0


def _runs_progress(labels, runs):
    """``progress`` callbacks for the :func:`~ellipse_planner.robustness.robustness` studies
    run one after the other, one per label, each of ``runs`` runs: a line on stderr at the
    first batch, at each 10 % of all the runs, at least every RUNS_PROGRESS_SECONDS between,
    and at the end, with one estimate of the time left over all of them (it does not
    restart for the second path)."""
    t0 = time.perf_counter()
    grand = runs * len(labels)
    state = {"last": None, "step": 0}

    def make(i, label):
        def report(done, total):
            now = time.perf_counter()
            overall = i * runs + done
            step = 10 * overall // grand
            first = state["last"] is None
            if not (first or overall == grand or step > state["step"]
                    or now - state["last"] >= RUNS_PROGRESS_SECONDS):
                return
            state["last"], state["step"] = now, step
            elapsed = now - t0
            left = elapsed / overall * (grand - overall)
            _say(f"{label}: {done}/{total} runs ({100 * overall // grand}% of all), "
                 f"{_duration(elapsed)} elapsed, about {_duration(left)} left")
        return report

    return [make(i, label) for i, label in enumerate(labels)]


def _robustness(args):
    from .planner import plan
    from .robustness import nominal_scenario, robustness

    scenario = _scenario(args)
    options = _plan_options(args, scenario)
    path = options["path"]
    say = (lambda msg: None) if args.json else _say
    t0 = time.perf_counter()
    say(f"planning against the uncertain obstacles (safe set: {args.safe_set}) ...")
    robust = plan(scenario, rng=args.seed, **options)
    say("planning against the nominal obstacles (no uncertainty) ...")
    nominal = plan(nominal_scenario(scenario), rng=args.seed, **options)
    say(f"{args.runs} runs with {args.perturbation} perturbations, both paths ...")
    # The same seed gives both paths the same perturbations.  The runs report progress in
    # --json mode too (on stderr): they are what can take minutes.
    robust_progress, nominal_progress = _runs_progress(["robust path", "nominal path"],
                                                       args.runs)
    res = robustness(scenario, robust.x, runs=args.runs, perturbation=args.perturbation,
                     rng=args.seed, keep_curves=False, path=path, progress=robust_progress)
    nom = robustness(scenario, nominal.x, runs=args.runs, perturbation=args.perturbation,
                     rng=args.seed, keep_curves=False, path=path, progress=nominal_progress)
    seconds = time.perf_counter() - t0
    if args.json:
        _print_json({
            "runs": res.runs,
            "collided_runs": res.collided_runs,
            "max_obstacle_function": res.max_obstacle_function,
            "nominal_collided_runs": nom.collided_runs,
            "nominal_max_obstacle_function": nom.max_obstacle_function,
            "x": [float(v) for v in robust.x],
            "nominal_x": [float(v) for v in nominal.x],
            "certified": bool(robust.certified),
            "safe_set": args.safe_set,
            "path": args.path,
            "minimizer": args.minimizer,
            "perturbation": args.perturbation,
            "seconds": seconds,
        })
    else:
        what = "boxes" if args.safe_set == "box" else f"{args.safe_set} safe sets"
        print(f"robust path (planned against the {what}): {res.collided_runs}/{res.runs} runs "
              f"touch a true ellipse; max obstacle function {res.max_obstacle_function:.4f}")
        print(f"nominal path (planned without uncertainty): {nom.collided_runs}/{nom.runs} "
              f"runs collide; max obstacle function {nom.max_obstacle_function:.4f}")
        print(f"path lengths: robust {robust.path_length:.4f}, nominal "
              f"{nominal.path_length:.4f}; {seconds:.2f} s")
    return 0 if res.collided_runs == 0 and robust.success else 1


#: [bytes] The largest README ``figures --readme`` reads (this project's is about 60 kB).
MAX_README_BYTES = 4 * 2**20


def _read_readme(path):
    """The text of ``--readme``, checked before any figure is made: a regular file of at most
    :data:`MAX_README_BYTES`, UTF-8, with the reproduction markers (a ValueError otherwise,
    naming the option)."""
    import os
    import stat

    from .studies.reproduction import splice_readme

    shown = _clip(str(path), 120)
    try:
        mode = os.stat(path).st_mode
        if not stat.S_ISREG(mode):
            what = "a directory" if stat.S_ISDIR(mode) else "not a regular file"
            raise ValueError(f"--readme {shown!r}: is {what}")
        with open(path, "rb") as fh:
            raw = fh.read(MAX_README_BYTES + 1)
    except OSError as exc:
        raise ValueError(f"--readme {shown!r}: {exc.strerror or exc}") from None
    if len(raw) > MAX_README_BYTES:
        raise ValueError(f"--readme {shown!r}: larger than {MAX_README_BYTES} bytes; not a "
                         f"README")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"--readme {shown!r}: not UTF-8 text") from None
    try:
        splice_readme(text, "")
    except ValueError as exc:
        raise ValueError(f"--readme {shown!r}: {exc}") from None
    return text


def _splice_readme(path, table):
    """Put ``table`` between the README's reproduction markers (a ValueError if absent)."""
    from pathlib import Path

    from .studies.reproduction import splice_readme

    readme = Path(path)
    text = _read_readme(path)
    readme.write_text(splice_readme(text, table), encoding="utf-8")
    print(f"updated the reproduction table in {path}", file=sys.stderr)


def main(argv=None):
    """Entry point; returns the process exit status."""
    parser, commands = _parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        # parse_args would report these on the top-level parser, whose --help lists only the
        # subcommands; the subcommand's parser points to the help that lists its options.
        commands[args.command].error(f"unrecognized arguments: {_clip(' '.join(unknown), 80)}")
    try:
        if args.command == "plan":
            return _plan(args)
        if args.command == "robustness":
            return _robustness(args)
        if args.command == "sweep":
            return _sweep(args)
        if args.command == "crowd":
            return _crowd(args)
        if args.command == "figures":
            from .viz.figures import write_figures
            from .viz.tables import format_markdown

            if args.readme is not None:
                _read_readme(args.readme)  # before the figures' minute of work
            try:
                rows = write_figures(args.out, safe_set=args.safe_set,
                                     log=lambda msg: print(msg, file=sys.stderr, flush=True))
            except OSError as exc:  # a bad --out, like any bad argument: status 2
                print(f"error: cannot write figures to {args.out!r}: {exc.strerror or exc}",
                      file=sys.stderr)
                return 2
            from .viz.crowd_figures import write_crowd_figures

            write_crowd_figures(args.out,
                                log=lambda msg: print(msg, file=sys.stderr, flush=True))
            print("Reproduction (paper vs ours):")
            print(format_markdown(rows))
            if args.readme is not None:
                _splice_readme(args.readme, format_markdown(rows))
    except ValueError as exc:  # bad scenario files and bad values, incl. ScenarioError
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # the user asked to stop: no traceback
        print("interrupted", file=sys.stderr)
        return 130
    return 0
