"""Helpers of notebook 05 (beyond the box): safe-set areas over time and the planning study.

:func:`area_over_time` measures how much each safe set (:mod:`ellipse_planner.safe_sets`)
over-covers the exact uncertain set along the obstacles' trajectories;
:func:`safe_set_study` plans the same seeds against each safe set and summarises them;
:func:`tradeoff` repeats that as the uncertainty is scaled, keeping every seed's fitness and
path length, and :func:`paired_comparison` says whether one safe set beats another on the same
seeds by more than the optimiser's noise, and :func:`minimal_detectable_difference` how large a
difference that test would detect; :func:`safe_set_benchmark` reads the committed
benchmark of the safe sets' evaluation cost (``benchmarks/results_safe_sets.json``), and
:func:`beyond_box_results` the committed runs of the two heavy studies
(``benchmarks/bench_beyond_box.py``: the areas over time, the safe-set study and the
trade-off, at :data:`AREA_SETTINGS`, :data:`STUDY_SETTINGS` and :data:`TRADEOFF_SETTINGS`;
one plan of the study as a :class:`StudyRecord`).
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import numpy as np

from ..geometry import uncertain_set_area
from ..robustness import scaled_scenario
from ..safe_sets import SAFE_SETS, get_safe_set, safe_set_area
from .ga_tuning import run_seeds

__all__ = ["AREA_SETTINGS", "STUDY_SETTINGS", "StudyRecord", "TRADEOFF_SETTINGS",
           "area_over_time", "beyond_box_results", "minimal_detectable_difference",
           "obstacle_areas", "paired_comparison",
           "safe_set_benchmark", "safe_set_study", "study_table", "tradeoff"]

#: Notebook 05 section 1's areas (``benchmarks/bench_beyond_box.py``): ``n_times`` times on
#: [0, ``t_end``] s (every 0.05 s: 15 or 36 samples alias the rotation, notebook 02), the exact
#: set's area with ``n_psi`` directions to ``rtol`` (the accuracy notebook 02 validates).
AREA_SETTINGS = {"t_end": 7.0, "n_times": 141, "n_psi": 128, "rtol": 1e-3}
#: Notebook 05 section 4's trade-off: the factors on every obstacle's (h, k, theta_bound), the
#: seeds ``0 .. seeds - 1``, the safe sets compared and the GA starts per plan (section 2's).
TRADEOFF_SETTINGS = {"factors": (0.5, 1.0, 1.5, 2.0), "seeds": 10, "safe_sets": ("box", "hull"),
                     "n_starts": 4}
#: Notebook 05 section 2's study: the seeds ``0 .. seeds - 1`` and the GA starts per plan
#: for each safe set (the exact set's objective costs several times the hull's: one start).
STUDY_SETTINGS = {"seeds": 10, "n_starts": {"box": 4, "hull": 4, "exact": 1}}
RESULTS = "results_beyond_box.json"


class StudyRecord(NamedTuple):
    """What notebook 05 and :func:`study_table` read of one plan of the safe-set study, as the
    committed run (:func:`beyond_box_results`) keeps it: the fields of a
    :class:`~ellipse_planner.planner.PlanResult` of the same names, and the seed."""

    seed: int
    certified: bool
    fun: float
    path_length: float          # [length]
    x: np.ndarray               # the path's parameters
    n_starts: int
    start_funs: tuple           # each GA start's fitness (+inf where not certified)
    seconds: float              # [s] the plan's own time, on the machine of the committed run

    @classmethod
    def of(cls, seed, result):
        """The record of ``plan(..., rng=seed)``'s ``result``."""
        return cls(int(seed), bool(result.certified), float(result.fun),
                   float(result.path_length), np.array(result.x, dtype=float),
                   int(result.n_starts), tuple(float(f) for f in result.start_funs),
                   float(result.seconds))

    def row(self):
        """The record as a JSON row (+inf as None)."""
        return {"seed": self.seed, "certified": self.certified, "fun": self.fun,
                "path_length": self.path_length, "x": self.x.tolist(),
                "n_starts": self.n_starts,
                "start_funs": [f if np.isfinite(f) else None for f in self.start_funs],
                "seconds": self.seconds}

    @classmethod
    def from_row(cls, row):
        """A JSON row (:meth:`row`) as a record."""
        return cls(int(row["seed"]), bool(row["certified"]), float(row["fun"]),
                   float(row["path_length"]), np.array(row["x"], dtype=float),
                   int(row["n_starts"]),
                   tuple(np.inf if f is None else float(f) for f in row["start_funs"]),
                   float(row["seconds"]))

    def same_plan(self, other, rtol=1e-9):
        """Whether ``other`` (a record or a plan result) is this plan: the same certification,
        fitness, path length, parameters and start fitnesses to ``rtol``."""
        other = other if isinstance(other, StudyRecord) else StudyRecord.of(self.seed, other)
        close = partial(np.allclose, rtol=rtol, atol=0)
        return (self.certified == other.certified and self.n_starts == other.n_starts
                and close(self.fun, other.fun) and close(self.path_length, other.path_length)
                and self.x.shape == other.x.shape and close(self.x, other.x)
                and close(np.array(self.start_funs), np.array(other.start_funs)))


def area_over_time(scenario, t, safe_sets=SAFE_SETS, *, n_psi=1024, rtol=1e-4, executor=None,
                   progress=None):
    """Areas of the exact uncertain set and of each safe set for every obstacle at times ``t``.

    ``n_psi`` directions and ``rtol`` for the exact set's area
    (:func:`~ellipse_planner.geometry.uncertain_set_area`; notebook 02 checks that 128 and
    1e-3 are within 1e-4 of a fine estimate), four times as many directions for the safe
    sets'.  ``executor`` runs one obstacle per task (:func:`obstacle_areas`), ``progress``
    (anything with ``update(n)``) counts the finished obstacles; the result does not depend
    on either.

    Returns
    -------
    dict
        ``"true"`` (the exact uncertain set) and each safe set's name -> array
        ``(obstacles, len(t))`` [length^2].
    """
    safe_sets = [get_safe_set(s).name for s in safe_sets]
    t = np.asarray(t, dtype=float)
    tasks = [partial(obstacle_areas, o, t, safe_sets, n_psi=n_psi, rtol=rtol)
             for o in scenario.obstacles]
    futures = [executor.submit(task) for task in tasks] if executor is not None else None
    rows = []
    for i, task in enumerate(tasks):
        rows.append(futures[i].result() if futures is not None else task())
        if progress is not None:
            progress.update(1)
    return {name: (np.array([r[name] for r in rows]) if rows else np.empty((0, t.size)))
            for name in ("true", *safe_sets)}


def obstacle_areas(obstacle, t, safe_sets=SAFE_SETS, *, n_psi=1024, rtol=1e-4):
    """One obstacle's row of :func:`area_over_time`: ``{"true" or safe set: (len(t),)}``
    [length^2]."""
    t = np.asarray(t, dtype=float)
    out = {name: np.empty(t.size) for name in ("true", *safe_sets)}
    theta = obstacle.theta(t)
    bounds = obstacle.bounds(t)  # the uncertainty at each time (issue 20)
    for j, th in enumerate(theta):
        args = (obstacle.a, obstacle.b, float(th), *(float(v[j]) for v in bounds))
        out["true"][j] = uncertain_set_area(*args, n_psi=n_psi, rtol=rtol).area
        for s in safe_sets:
            out[s][j] = safe_set_area(*args, s, n_psi=4 * n_psi)
    return out


def safe_set_study(scenario, seeds, safe_sets=SAFE_SETS, *, executor=None, progress=None,
                   **plan_options):
    """``{safe_set: [plan(scenario, rng=seed, safe_set=safe_set, **plan_options) ...]}``.

    ``executor`` (e.g. a ``ProcessPoolExecutor``) runs the seeds in parallel; the results do
    not depend on it (:func:`~ellipse_planner.studies.ga_tuning.run_seeds`).  ``progress``
    (anything with ``update(n)``) is advanced by one per finished plan.
    """
    return {s: run_seeds(scenario, seeds, executor=executor, progress=progress,
                         safe_set=get_safe_set(s).name, **plan_options) for s in safe_sets}


def study_table(results):
    """Rows ``{safe_set, runs, certified, median_fun, best_fun, median_path_length,
    best_path_length}`` of :func:`safe_set_study`'s results (uncertified runs count as +inf
    in the medians, as in :func:`~ellipse_planner.studies.ga_tuning.summarise`)."""
    rows = []
    for s, runs in results.items():
        ok = np.array([bool(r.certified) for r in runs])
        fun = np.where(ok, [float(r.fun) for r in runs], np.inf)
        pl = np.where(ok, [float(r.path_length) for r in runs], np.inf)
        best = int(np.argmin(fun))
        rows.append({"safe_set": s, "runs": len(runs), "certified": int(ok.sum()),
                     "median_fun": float(np.median(fun)), "best_fun": float(fun[best]),
                     "median_path_length": float(np.median(pl)),
                     "best_path_length": float(pl[best]), "best_x": runs[best].x})
    return rows


def tradeoff(scenario, factors, seeds, safe_sets=("box", "hull"), *, executor=None,
             progress=None, known=None, **plan_options):
    """Certified fitness and path length per safe set and seed as every obstacle's
    ``(h, k, theta_bound)`` is multiplied by each of ``factors``.  ``progress`` (anything with
    ``update(n)``) is advanced by one per finished plan.  ``known`` maps a factor to results
    already computed for it (:func:`safe_set_study` with the same seeds and options), which
    are used instead of planning again.

    Returns
    -------
    dict
        ``"factors"`` -> array; each safe set -> array of median fitness (one per factor,
        uncertified runs as +inf); ``"fun"`` and ``"path_length"`` -> ``{safe_set: array
        (factors, seeds)}`` of every run (+inf where not certified).
    """
    known = {} if known is None else dict(known)
    out = {"factors": np.asarray(factors, dtype=float), "fun": {}, "path_length": {}}
    for s in safe_sets:
        out[s] = np.empty(len(factors))
        out["fun"][s] = np.empty((len(factors), len(seeds)))
        out["path_length"][s] = np.empty((len(factors), len(seeds)))
    for i, f in enumerate(factors):
        if f in known:
            results = {s: known[f][s] for s in safe_sets}
        else:
            results = safe_set_study(scaled_scenario(scenario, f), seeds, safe_sets,
                                     executor=executor, progress=progress, **plan_options)
        for s, runs in results.items():
            if len(runs) != len(seeds):
                raise ValueError(f"known[{f!r}][{s!r}] holds {len(runs)} runs, not one per seed "
                                 f"({len(seeds)})")
            ok = np.array([bool(r.certified) for r in runs])
            out["fun"][s][i] = np.where(ok, [float(r.fun) for r in runs], np.inf)
            out["path_length"][s][i] = np.where(ok, [float(r.path_length) for r in runs], np.inf)
            out[s][i] = np.median(out["fun"][s][i])
    return out


def paired_comparison(first, second):
    """Does ``second`` beat ``first`` on the same seeds?  Both ``(seeds,)``, lower is better.

    Returns
    -------
    dict
        ``n`` (seeds), ``lower`` (seeds where ``second < first``), ``median_diff`` (median of
        ``first - second``), ``p`` (two-sided Wilcoxon signed-rank test of the differences,
        exact for small samples without ties; 1.0 when all differences are zero).
    """
    from scipy.stats import wilcoxon

    first, second = (np.asarray(v, dtype=float) for v in (first, second))
    if first.shape != second.shape or first.ndim != 1:
        raise ValueError(f"first and second must be 1-d of one length (got {first.shape} and "
                         f"{second.shape})")
    diff = first - second
    p = 1.0 if np.all(diff == 0) else float(wilcoxon(first, second).pvalue)
    return {"n": int(diff.size), "lower": int((diff > 0).sum()),
            "median_diff": float(np.median(diff)), "p": p}


def safe_set_benchmark(path=None):
    """The committed safe-set benchmark (``benchmarks/bench_safe_sets.py``'s JSON) as a dict,
    with ``"exact_over_hull"``: per population, the exact set's median time over the hull's.
    """
    from .sampling_planners import find_results, load_results

    data = load_results(find_results("results_safe_sets.json") if path is None else path)
    data["exact_over_hull"] = {row["population"]: row["exact_median_ms"] / row["hull_median_ms"]
                               for row in data["rows"]}
    return data


def beyond_box_results(path=None):
    """The committed runs of notebook 05's heavy studies (``benchmarks/bench_beyond_box.py``).

    Returns
    -------
    dict
        ``"t"`` [s] ``(n,)``; ``"areas"``: ``"true"`` and each safe set -> ``(obstacles, n)``
        [length^2] as :func:`area_over_time` returns them; ``"obstacles"`` (names);
        ``"study"``: ``{safe_set: [StudyRecord, ...]}``, one per seed of
        :data:`STUDY_SETTINGS` (section 2; :func:`study_table` reads it as it reads
        :func:`safe_set_study`'s results); ``"tradeoff"``: as :func:`tradeoff` returns it
        (``"factors"``, per safe set the median fitness, ``"fun"`` and ``"path_length"``
        ``{safe_set: (factors, seeds)}``, +inf where a run was not certified); ``"settings"``
        (the three studies'), ``"seconds"`` (``"areas"``, ``"study"``, ``"total"``), and the
        machine (``"cpu_count"``, ``"load_average_before"``, ...).
    """
    from .sampling_planners import find_results, load_results

    data = load_results(find_results(RESULTS) if path is None else path)
    a, t = data["areas"], data["tradeoff"]
    inf = lambda rows: np.array([[np.inf if v is None else v for v in r] for r in rows])  # noqa: E731
    tr = {"factors": np.asarray(t["settings"]["factors"], dtype=float), "fun": {},
          "path_length": {}}
    for q in ("fun", "path_length"):
        for s, rows in t[q].items():
            tr[q][s] = inf(rows)
    for s in tr["fun"]:
        tr[s] = np.median(tr["fun"][s], axis=1)
    return {"t": np.asarray(a["t"], dtype=float), "obstacles": a["obstacles"],
            "areas": {k: np.asarray(v, dtype=float) for k, v in a.items()
                      if k not in ("settings", "t", "obstacles")},
            "study": {s: [StudyRecord.from_row(r) for r in rows]
                      for s, rows in data["study"]["runs"].items()},
            "tradeoff": tr, "settings": {"areas": a["settings"], "study": data["study"]["settings"],
                                         "tradeoff": t["settings"]},
            **{k: v for k, v in data.items() if k not in ("areas", "study", "tradeoff")}}


def minimal_detectable_difference(differences, *, alpha=0.05, power=0.8):
    """The smallest shift of paired differences that a two-sided Wilcoxon signed-rank test at
    level ``alpha`` detects with probability ``power``, for as many pairs as ``differences``
    holds and differences that spread as these do.

    Method: the asymptotic relative efficiency (A.R.E.) method, as in G*Power (Faul et al.,
    *Behavior Research Methods* 39, 2007) and Lehmann (*Nonparametrics*, 1975).  For normal
    differences the signed-rank test on ``n`` pairs is about as powerful as the paired t-test
    on ``n' = 3 n / pi`` pairs, so the shift is the one at which that t-test (``n' - 1``
    degrees of freedom, noncentrality ``sqrt(n') delta / s``) has the power asked for, with
    ``s`` the sample standard deviation of ``differences``.  For ``n = 10`` the result is
    within about 1 % of the exact signed-rank test's 80 % power point for normal differences
    (``tests/test_claims.py`` checks it by simulation); a plain normal approximation with the
    same factor, ``(z_{1 - alpha/2} + z_power) s / sqrt(n')``, gives 0.91 s, a shift that
    test detects only 70 % of the time.  The factor 3 / pi holds for normal differences; for
    any other symmetric continuous distribution the A.R.E. is at least 0.864 (Hodges and
    Lehmann, 1956), so the shift is at most about 5 % larger than this, and for heavy tails (a
    few seeds in another basin, which inflate ``s`` but not the ranks) the A.R.E. exceeds 1
    and the shift is smaller than this.

    Parameters
    ----------
    differences : array_like
        The paired differences, 1-d, at least two and not all equal.
    alpha : float
        Level of the two-sided test, in (0, 1).
    power : float
        Probability of detecting the shift, in (alpha, 1).

    Returns
    -------
    float
        The shift, in the unit of ``differences`` (``>= 0``).
    """
    from scipy.optimize import brentq
    from scipy.stats import nct, t

    d = np.asarray(differences, dtype=float)
    if d.ndim != 1 or d.size < 2 or not np.isfinite(d).all():
        raise ValueError(f"differences must be 1-d, finite, with at least 2 values (got "
                         f"shape {d.shape})")
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1) (got {alpha!r})")
    if not alpha < power < 1:
        raise ValueError(f"power must be in (alpha, 1) = ({alpha}, 1) (got {power!r})")
    s = float(np.std(d, ddof=1))
    if s == 0:
        raise ValueError("differences must not all be equal (their spread is 0)")
    n_eff = 3.0 * d.size / np.pi  # the signed-rank test's A.R.E. for normal differences
    df = n_eff - 1.0
    crit = t.ppf(1 - alpha / 2, df)

    def shortfall(effect):  # power of the two-sided t-test at effect = shift / s, minus power
        nc = np.sqrt(n_eff) * effect
        # The lower tail as the upper tail of -T: nct.cdf is NaN far in its tail.
        return float(nct.sf(crit, df, nc) + nct.sf(crit, df, -nc)) - power

    upper = 1.0
    while shortfall(upper) < 0:
        upper *= 2.0
    return s * brentq(shortfall, 0.0, upper, xtol=1e-12)
