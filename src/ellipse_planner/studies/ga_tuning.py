"""GA settings: the paper's, the best found by notebook 03 (GA tuning), and the study's helpers.

The paper (§4) calls MATLAB's ``ga`` with population 40 and every other option at its default:
:data:`PAPER_GA_OPTIONS`.  :data:`TUNED_GA_OPTIONS` are the settings notebook 03 found, by
this procedure (every run is ``plan(paper_scenario(), rng=seed, **options)``, mode
"certified", seeds 0-19):

1. One factor at a time around the paper's settings (:data:`FACTORS`): population size
   20 / 40 / 80, crossover fraction 0.6 / 0.8 / 0.95, elite count 1 / 2 / 4, mutation
   adaptive-feasible / Gaussian; 20 seeds per level, the paper's level run once.
2. For each factor the best level by :func:`pick_best`: lowest median fitness, a run that is
   not certified counting as ``+inf``; levels within :data:`TIE_TOLERANCE` of the best are a
   tie, broken by the lower median ``nfev`` (the deterministic stand-in for run time: time
   per evaluation is about the same for every setting, and wall-clock time varies from run to
   run, which would make the choice irreproducible).
3. The combination of the per-factor best levels, run on the same 20 seeds; then
   :func:`pick_best` over the paper's settings, each single-factor best and the combination.

That gave population 80, crossover fraction 0.6, elite count 2 (the paper's) and Gaussian
mutation (clipped to the bounds, see :mod:`ellipse_planner.ga`); notebook 03 reports the
medians and asserts that this dict is what its study picks, and checks the choice on 20
fresh seeds.  Changing the procedure means re-running notebook 03 and updating the dict.

The helpers below are what the notebook calls: :func:`run_seeds`, :func:`summarise`,
:func:`pick_best` and :func:`padded_history`, and, for the paths the paper's sampled check
lets through, :func:`exact_set_distance` and :func:`worst_case_distance` (how close they
come to the exact uncertain set, not just to the boxes).  Other optimisers (scipy's
``differential_evolution``) run through the same :func:`~ellipse_planner.planner.plan`
with ``minimizer="de"``, so they share its budget rules and its repair step.
"""

from __future__ import annotations

import inspect
from typing import NamedTuple

import numpy as np

# Moved to the core (issue 20): the run over seeds to the sweep module, the distances to the
# exact uncertain set to the measuring module.  Kept here under their old names.
from .. import ga
from ..measure import WorstCase, exact_set_distance, worst_case_distance
from ..sweep import run_seeds

__all__ = [
    "FACTORS",
    "PAPER_GA_OPTIONS",
    "PAPER_LEVELS",
    "TIE_TOLERANCE",
    "TUNED_GA_OPTIONS",
    "FACTOR_SEEDS",
    "FRESH_SEEDS",
    "ConvergenceRecord",
    "PaperModeRecord",
    "RunRecord",
    "Summary",
    "WorstCase",
    "exact_set_distance",
    "factor_study_results",
    "padded_history",
    "pick_best",
    "run_seeds",
    "summarise",
    "worst_case_distance",
]

#: The paper's GA call (§4): population 40, every other option at MATLAB's default.
PAPER_GA_OPTIONS = {"population_size": 40}

#: The best settings found by notebook 03 (see the module docstring for how).
TUNED_GA_OPTIONS = {"population_size": 80, "crossover_fraction": 0.6, "mutation": "gaussian"}

#: The levels of the one-factor-at-a-time study (the paper's level in the middle).
FACTORS = {
    "population_size": (20, 40, 80),
    "crossover_fraction": (0.6, 0.8, 0.95),
    "elite_count": (1, 2, 4),
    "mutation": ("adaptfeasible", "gaussian"),
}

#: The paper's level of every factor of :data:`FACTORS`: :data:`PAPER_GA_OPTIONS`, else
#: ``ga.minimize``'s default (MATLAB's).
PAPER_LEVELS = {f: PAPER_GA_OPTIONS.get(f, inspect.signature(ga.minimize).parameters[f].default)
                for f in FACTORS}

#: The seeds of the factor study (notebook 03 section 2; ``benchmarks/bench_ga_factors.py``).
FACTOR_SEEDS = range(20)
#: Held-out seeds: notebook 03's paper-against-tuned comparison (section 3).
FRESH_SEEDS = range(100, 120)
FACTOR_RESULTS = "results_ga_factors.json"


class RunRecord(NamedTuple):
    """What :func:`summarise` and notebook 03 read of one GA run, as the committed factor
    study (:func:`factor_study_results`) keeps it: the fields of a
    :class:`~ellipse_planner.planner.PlanResult` of the same names."""

    seed: int
    fun: float
    certified: bool
    nfev: int
    seconds: float              # [s] the run's own time, on the machine of the committed run
    sample_collision_free: bool
    nit: int                    # the minimizer's iterations (GA generations, DE's maxiter)

    @classmethod
    def of(cls, seed, result):
        """The record of ``plan(..., rng=seed)``'s ``result``."""
        return cls(int(seed), float(result.fun), bool(result.certified), int(result.nfev),
                   float(result.seconds), bool(result.sample_collision_free), int(result.nit))

    @classmethod
    def from_row(cls, row):
        """A record from a row of the committed JSON (its fields, and maybe more keys)."""
        return cls(**{f: row[f] for f in cls._fields})


class ConvergenceRecord(NamedTuple):
    """A GA run's fitness per generation, as notebook 03's section 1 draws it and the committed
    study keeps it for the paper's level (``meta["convergence"]`` of
    :func:`factor_study_results`)."""

    seed: int
    attempts: int     # GA runs (the margin doubles after each that certifies nothing)
    history: dict     # "best", "mean": ndarray (generations + 1,) of the last GA run

    @classmethod
    def of(cls, seed, result):
        """The record of ``plan(..., rng=seed)``'s ``result``."""
        return cls(int(seed), int(result.attempts),
                   {k: np.asarray(result.history[k], dtype=float) for k in ("best", "mean")})

    @classmethod
    def from_row(cls, row):
        return cls(int(row["seed"]), int(row["attempts"]),
                   {k: np.asarray(row[k], dtype=float) for k in ("best", "mean")})

    def row(self):
        """The JSON row: exact floats (``json`` writes the shortest repr that round-trips)."""
        return {"seed": self.seed, "attempts": self.attempts,
                **{k: self.history[k].tolist() for k in ("best", "mean")}}

    def same(self, other):
        """The same run, generation by generation, to the bit."""
        return (self.seed == other.seed and self.attempts == other.attempts
                and all(np.array_equal(self.history[k], other.history[k])
                        for k in ("best", "mean")))


class PaperModeRecord(NamedTuple):
    """A run in mode ``"paper"`` (no margin, no repair), as notebook 03's section 4 reads it
    from the committed study (``meta["paper_mode"]`` of :func:`factor_study_results`): the
    :class:`RunRecord` fields, the path, its certificate's verdict, how deep it goes into a
    box on a 1e-4 s grid, and, for a path the sampled check lets through,
    :func:`worst_case_distance` against the exact uncertain sets."""

    seed: int
    fun: float
    certified: bool
    nfev: int
    seconds: float
    sample_collision_free: bool
    nit: int
    x: np.ndarray               # the path's free parameters
    reason: str                 # the certificate's reason ("certified", "collision", ...)
    obstacle: str | None        # the first box entered, if any
    t_fail: float | None        # [s] where the certificate failed
    depth: float                # [length] max of the obstacle function, dt = 1e-4 s
    worst: WorstCase | None     # let through: how close it comes to the exact sets

    @property
    def let_through(self):
        """Passed the sampled check, yet not certified."""
        return self.sample_collision_free and not self.certified

    @classmethod
    def of(cls, scenario, seed, result, worst=None, *, fine=None):
        """The record of ``plan(scenario, rng=seed, mode="paper", ...)``'s ``result``, with
        ``worst`` its :func:`worst_case_distance` (``None`` if not computed); ``fine`` is
        ``Objective(scenario, dt=1e-4)`` (built here if not given: 0.1 s a time)."""
        from ..objective import Objective

        c = result.certificate
        fine = Objective(scenario, dt=1e-4) if fine is None else fine
        depth = float(fine.obstacle_function(result.x[None])[0].max())
        return cls(*RunRecord.of(seed, result), np.array(result.x, dtype=float), c.reason,
                   c.obstacle, None if c.t_fail is None else float(c.t_fail), depth, worst)

    @classmethod
    def from_row(cls, row):
        worst = row.get("worst")
        return cls(**{**row, "x": np.asarray(row["x"], dtype=float),
                      "worst": None if worst is None else WorstCase(**worst)})

    def row(self):
        return {**self._asdict(), "x": self.x.tolist(),
                "worst": None if self.worst is None else self.worst._asdict()}

    def same(self, other):
        """The same run: the path to the bit, the same verdicts, depth and distances."""
        return (self.row() | {"seconds": 0}) == (other.row() | {"seconds": 0})


def factor_study_results(path=None):
    """The committed one-factor-at-a-time study (``benchmarks/bench_ga_factors.py``'s JSON):
    ``(study, meta)`` with ``study[(factor, level)]`` a list of :class:`RunRecord`, one per
    seed of :data:`FACTOR_SEEDS` (the paper's level of every factor included), and ``meta``
    the rest of the file (the machine, the load, ``seconds``), its ``"batches"`` as
    ``{name: {"options": plan options, "seeds": [...], "runs": [RunRecord, ...]}}``: the
    paper's and the tuned settings on :data:`FRESH_SEEDS` (``"paper fresh"``, ``"tuned
    fresh"``) and scipy's DE at the paper level's median evaluations (``"de"``); its
    ``"convergence"`` the paper level's runs with their histories (:class:`ConvergenceRecord`)
    and its ``"paper_mode"`` the paper's settings in mode ``"paper"`` on the same seeds
    (:class:`PaperModeRecord`).  A level is a number or a name, as in :data:`FACTORS`."""
    from .sampling_planners import find_results, load_results

    data = load_results(find_results(FACTOR_RESULTS) if path is None else path)
    study = {}
    for row in data["runs"]:
        key = (row["factor"], row["level"])
        study.setdefault(key, []).append(RunRecord.from_row(row))
    meta = {k: v for k, v in data.items() if k != "runs"}
    meta["batches"] = {
        name: {**b, "runs": [RunRecord.from_row(row) for row in b["runs"]]}
        for name, b in data.get("batches", {}).items()}
    meta["convergence"] = [ConvergenceRecord.from_row(r) for r in data.get("convergence", [])]
    meta["paper_mode"] = [PaperModeRecord.from_row(r) for r in data.get("paper_mode", [])]
    return study, meta


#: Median fitnesses closer than this [length] count as a tie in :func:`pick_best`.
TIE_TOLERANCE = 1e-3


class Summary(NamedTuple):
    """Key numbers of a batch of runs (:func:`summarise`)."""

    n: int                      # runs
    certified: int              # runs whose result is certified collision-free
    median_fun: float           # median paper fitness, uncertified runs counted as +inf
    best_fun: float             # best paper fitness among the certified runs (+inf if none)
    median_nfev: float          # median objective evaluations per run
    median_seconds: float       # median wall-clock time per run [s] (varies between runs)
    let_through: int            # runs that pass the sampled check but are not certified


def summarise(results):
    """:class:`Summary` of a list of results of :func:`~ellipse_planner.planner.plan`."""
    if len(results) == 0:
        raise ValueError("results must hold at least one run (got none)")
    ok = np.array([bool(r.certified) for r in results])
    fun = np.array([float(r.fun) for r in results])
    scored = np.where(ok, fun, np.inf)
    return Summary(
        n=len(results),
        certified=int(ok.sum()),
        median_fun=float(np.median(scored)),
        best_fun=float(scored.min()),
        median_nfev=float(np.median([r.nfev for r in results])),
        median_seconds=float(np.median([r.seconds for r in results])),
        let_through=int(sum(bool(r.sample_collision_free) and not r.certified
                            for r in results)),
    )


def pick_best(summaries, *, tie=TIE_TOLERANCE):
    """Key of the best entry of ``summaries`` (a dict of :class:`Summary`).

    Lowest ``median_fun``; entries within ``tie`` of it are a tie, broken by the lower
    ``median_nfev`` and then by the order of the dict.
    """
    if not summaries:
        raise ValueError("summaries must hold at least one entry (got none)")
    if not tie >= 0:
        raise ValueError(f"tie must be >= 0 (got {tie!r})")
    best = min(s.median_fun for s in summaries.values())
    tied = [k for k, s in summaries.items() if s.median_fun <= best + tie]
    return min(tied, key=lambda k: summaries[k].median_nfev)


def padded_history(results, key="best"):
    """``history[key]`` of every run as one array ``(runs, generations)``.

    Runs stop after different numbers of generations; a finished run's last value is carried
    forward, so the median over runs at generation ``g`` is over all of them.
    """
    if key not in ("best", "mean"):
        raise ValueError(f"key must be 'best' or 'mean' (got {key!r})")
    curves = [np.asarray(r.history[key], dtype=float) for r in results]
    out = np.empty((len(curves), max(c.size for c in curves)))
    for row, c in zip(out, curves, strict=True):
        row[: c.size] = c
        row[c.size:] = c[-1]
    return out
