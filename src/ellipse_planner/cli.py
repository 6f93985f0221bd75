"""Command line: ``python -m ellipse_planner {plan,robustness,figures} ...``.

Bad arguments and bad scenario files give a one-line ``error: ...`` on stderr and exit
status 2; ``plan`` exits 1 when no certified path was found, ``robustness`` when the robust
path collides in some run.  Ctrl-C prints ``interrupted`` on stderr and exits with status 130
(128 + SIGINT, what a shell reports for a process killed by Ctrl-C).

``--h``, ``--k`` and ``--theta-bound-deg`` take a number in ``[0, 1e6]``
(:data:`ellipse_planner.scenario.MAX_MAGNITUDE`, the bound a scenario file has too).  An
option's value may be any spelling of a negative number (``--h -inf``, ``--seed -1e3``), so
that it gets its own error message; a long value is cut short when an error echoes it.

``robustness --runs`` takes 1 to 10,000,000 runs
(:data:`ellipse_planner.robustness.MAX_RUNS`) and reports its progress on stderr, in
``--json`` mode too: a line per batch of runs with the time left (at most one a second, and
always the last), so that a long study is not silent.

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

from .minimizers import MINIMIZERS
from .paths import PATH_FAMILIES
from .robustness import MAX_RUNS, PERTURBATIONS
from .safe_sets import SAFE_SETS
from .scenario import MAX_MAGNITUDE

__all__ = ["main"]

PROGRESS_EVERY = 25  # generations between progress lines of `plan`
PROGRESS_SECONDS = 1.0  # least time between progress lines of `robustness` [s]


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


def _clip(text, limit=40):
    """``text`` cut to ``limit`` characters, so that a pasted 5000-digit value is not echoed
    whole in an error message."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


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


def _folder(text):
    """argparse type: a folder name, not empty (which would mean the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must name a folder (got {text!r})")
    return text


_seed = _int_at_least(0)
_runs = _int_at_least(1, MAX_RUNS)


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


def _add_planning_options(p):
    p.add_argument("--scenario", default="paper", metavar="paper|FILE.toml",
                   help="the paper's five ellipses (default) or a scenario file")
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
    fig = sub.add_parser("figures", help="regenerate the paper's figures")
    fig.add_argument("--out", type=_folder, default="figures",
                     help="output folder (default: figures/)")
    _add_safe_set_option(fig)
    return parser, sub.choices


def _scenario(args):
    from .scenario import get_scenario

    tb = None if args.theta_bound_deg is None else float(np.deg2rad(args.theta_bound_deg))
    return get_scenario(args.scenario, h=args.h, k=args.k, theta_bound=tb)


def _plan_options(args, scenario):
    """Keyword arguments of ``plan`` from the command line."""
    from .paths import get_path

    return dict(mode=args.mode, safe_set=args.safe_set, minimizer=args.minimizer,
                path=get_path(args.path, scenario))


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
    res = plan(scenario, rng=args.seed, **options)
    seconds = time.perf_counter() - t0
    if args.json:
        out = {
            "x": [float(v) for v in res.x],
            "fun": res.fun,
            "path_length": res.path_length,
            "t_goal": res.t_goal,
            "collisions": int(res.collisions),
            "max_obstacle_function": res.max_obstacle_function,
            "certified": bool(res.certified),
            "safe_set": args.safe_set,
            "path": args.path,
            "minimizer": args.minimizer,
            "nit": int(res.nit),
            "nfev": int(res.nfev),
            "seconds": seconds,
            "success": bool(res.success),
            "message": res.message,
        }
        _print_json(out)
    else:
        print(f"{'success' if res.success else 'FAILED'}: {res.message}")
        print(f"x = [{', '.join(f'{v:.6f}' for v in res.x)}]")
        print(f"fitness {res.fun:.6f} = path length {res.path_length:.6f} + collisions "
              f"{res.collisions} + norm; max obstacle function {res.max_obstacle_function:.4f} "
              f"at t = {res.t_max_obstacle_function:.2f} s")
        print(f"{res.nit} generations, {res.nfev} evaluations, {seconds:.3f} s")
    return 0 if res.success else 1


def _say(msg):
    print(msg, file=sys.stderr, flush=True)


def _runs_progress(label):
    """A ``progress`` callback for :func:`~ellipse_planner.robustness.robustness`: a line on
    stderr per batch with the time left, at most one per PROGRESS_SECONDS but always the
    first (the first estimate) and the last."""
    t0 = time.perf_counter()
    last = None  # when the last line was printed

    def report(done, total):
        nonlocal last
        now = time.perf_counter()
        if last is not None and done < total and now - last < PROGRESS_SECONDS:
            return
        last = now
        elapsed = now - t0
        left = elapsed / done * (total - done)
        _say(f"{label}: {done}/{total} runs, {elapsed:.0f} s, about {left:.0f} s left")

    return report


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
    res = robustness(scenario, robust.x, runs=args.runs, perturbation=args.perturbation,
                     rng=args.seed, keep_curves=False, path=path,
                     progress=_runs_progress("robust path"))
    nom = robustness(scenario, nominal.x, runs=args.runs, perturbation=args.perturbation,
                     rng=args.seed, keep_curves=False, path=path,
                     progress=_runs_progress("nominal path"))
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
        if args.command == "figures":
            from .viz.figures import write_figures
            from .viz.tables import format_markdown

            try:
                rows = write_figures(args.out, safe_set=args.safe_set,
                                     log=lambda msg: print(msg, file=sys.stderr, flush=True))
            except OSError as exc:  # a bad --out, like any bad argument: status 2
                print(f"error: cannot write figures to {args.out!r}: {exc.strerror or exc}",
                      file=sys.stderr)
                return 2
            print("Reproduction (paper vs ours):")
            print(format_markdown(rows))
    except ValueError as exc:  # bad scenario files and bad values, incl. ScenarioError
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # the user asked to stop: no traceback
        print("interrupted", file=sys.stderr)
        return 130
    return 0
