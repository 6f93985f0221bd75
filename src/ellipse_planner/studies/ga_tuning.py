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

from concurrent.futures import as_completed
from typing import NamedTuple

import numpy as np

from ..paths import resolve_path, time_grid
from ..planner import plan
from ..safe_sets import safe_set_value

__all__ = [
    "FACTORS",
    "PAPER_GA_OPTIONS",
    "TIE_TOLERANCE",
    "TUNED_GA_OPTIONS",
    "Summary",
    "WorstCase",
    "exact_set_distance",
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


def exact_set_distance(obstacle, px, py, t, *, n_normals=256, n_rotations=257, n_cells=4,
                       n_fine=33):
    """Signed distance [length] from points to an obstacle's exact uncertain set, and a bound.

    The exact uncertain set at time ``t`` is the union over ``|theta_U| <= Theta`` of the
    rotated ellipse swept over the centre rectangle ``[-h, h] x [-k, k]``: a union of convex
    sets ``C(theta_U)``.  The distance to a convex set is ``max_n (n . q - sigma_C(n))`` over
    unit normals ``n``, with the support function
    ``sigma_C(n) = sqrt(a^2 (n . e1)^2 + b^2 (n . e2)^2) + h |n_x| + k |n_y|``, and the distance
    to the union is the minimum over ``theta_U``.  Both are taken on grids: ``n_normals``
    normals, ``n_rotations`` rotations, and ``n_fine`` rotations across each of the
    ``n_cells`` rotation steps where the minimum may be lowest.  Positive outside, negative
    inside (minus the depth in the deepest ``C(theta_U)``).

    The normal grid can only under-estimate each ``max``; a rotation grid can over-estimate
    the ``min``, by at most ``max(a, b) * step / 2`` (a rotation by ``d`` moves every point of
    the ellipse by at most ``max(a, b) |d|``).  ``lower_bound`` takes that into account on
    every rotation step, coarse or fine, so it is a lower bound on the true signed distance at
    each point.

    Parameters
    ----------
    obstacle : Obstacle
    px, py, t : array_like
        Points [length] and times [s], 1-d, of one length.

    Returns
    -------
    distance, lower_bound : ndarray
        Each shaped like ``t``.
    """
    px, py, t = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (px, py, t))
    xc, yc, th = (np.broadcast_to(v, t.shape) for v in obstacle.nominal(t))
    qx, qy = px - xc, py - yc
    alpha = np.linspace(0.0, 2.0 * np.pi, int(n_normals), endpoint=False)
    nx, ny = np.cos(alpha), np.sin(alpha)
    centre = obstacle.h * np.abs(nx) + obstacle.k * np.abs(ny)      # (K,)
    a2, b2 = obstacle.a ** 2, obstacle.b ** 2
    lip = max(obstacle.a, obstacle.b)
    tb = float(obstacle.theta_bound)
    n_rot = int(n_rotations) if tb > 0 else 1
    rot = np.linspace(-tb, tb, n_rot)
    step = rot[1] - rot[0] if n_rot > 1 else 0.0

    def over(rotations):  # (M, R): max over the normals for each point and rotation
        d = alpha[None, None, :] - (th[:, None, None] + rotations[:, :, None])
        sigma = np.sqrt(a2 * np.cos(d) ** 2 + b2 * np.sin(d) ** 2) + centre
        return (qx[:, None, None] * nx + qy[:, None, None] * ny - sigma).max(axis=2)

    coarse = over(np.broadcast_to(rot, (t.size, n_rot)))
    if n_rot == 1:
        return coarse[:, 0], coarse[:, 0]
    # A function with Lipschitz constant L is at least (v0 + v1 - L * step) / 2 on a step
    # whose ends have the values v0 and v1.  The coarse steps with the lowest such bound are
    # resampled finely; the bound is then the fine steps' there and the coarse ones' elsewhere.
    cells = (coarse[:, 1:] + coarse[:, :-1] - lip * step) / 2
    worst = np.argsort(cells, axis=1)[:, :min(n_cells, n_rot - 1)]
    frac = np.linspace(0.0, 1.0, n_fine)
    distance = coarse.min(axis=1)
    rows = np.arange(t.size)[:, None]
    for c in worst.T:
        fine = over(rot[c][:, None] + step * frac)
        distance = np.minimum(distance, fine.min(axis=1))
        cells[rows[:, 0], c] = ((fine[:, 1:] + fine[:, :-1]) / 2).min(axis=1) \
            - lip * step / (n_fine - 1) / 2
    lower = cells.min(axis=1)
    return distance, lower


class WorstCase(NamedTuple):
    """How close a path comes to the exact uncertain sets (:func:`worst_case_distance`)."""

    distance: float      # smallest signed distance to an exact uncertain set [length]
    lower_bound: float   # a lower bound on the distance at that time [length]
    t: float             # its time [s]
    obstacle: str        # and the obstacle's name


def worst_case_distance(scenario, x, *, path=None, dt=1e-3, near=0.02, n_refine=2):
    """The smallest distance from a path to any obstacle's exact uncertain set over time.

    That is the worst case over every admissible obstacle motion: negative if some admissible
    ellipse contains the robot at some time.  On the ``dt`` grid of ``[0, horizon]`` (the wait
    at the goal included) only samples within ``near`` of an obstacle's box are evaluated (the
    box contains the set, and the box's ``-min(a_RB - |u|, b_RB - |v|)`` is at most the
    distance to it), by :func:`exact_set_distance` on a coarse grid; then the ``n_refine``
    smallest local minima per obstacle are refined between their neighbouring samples by a
    bounded Brent search on the default (finer) grid.  Like
    :meth:`~ellipse_planner.objective.Objective.continuous_maximum` this is a measurement, not
    a proof.

    Returns
    -------
    WorstCase
        ``distance = inf`` (and the time of nothing) when no sample is within ``near`` of a box.
    """
    from scipy.optimize import minimize_scalar

    path = resolve_path(scenario, path)
    x = path.check_x(x)
    t = time_grid(scenario.horizon, dt)
    pos = path.positions(x, t)[0]
    best = WorstCase(np.inf, np.inf, float("nan"), "")
    for o in scenario.obstacles:
        box = safe_set_value(o, pos[:, 0], pos[:, 1], t, "box")
        idx = np.flatnonzero(-box < near)
        if idx.size == 0:
            continue
        coarse = np.concatenate([
            exact_set_distance(o, pos[c, 0], pos[c, 1], t[c], n_rotations=17, n_cells=0)[0]
            for c in np.array_split(idx, max(1, idx.size // 200))])
        full = np.full(t.size, np.inf)
        full[idx] = coarse
        inner = np.r_[False, (full[1:-1] <= full[:-2]) & (full[1:-1] <= full[2:]), False]
        inner[0], inner[-1] = full[0] <= full[1], full[-1] <= full[-2]
        minima = np.flatnonzero(inner & np.isfinite(full))
        minima = minima[np.argsort(full[minima], kind="stable")][:int(n_refine)]

        def dist(tk, o=o):
            p = path.positions(x, [tk])[0, 0]
            d, lb = exact_set_distance(o, [p[0]], [p[1]], [tk])
            return float(d[0]), float(lb[0])

        for i in minima:
            lo, hi = t[max(i - 1, 0)], t[min(i + 1, t.size - 1)]
            res = minimize_scalar(lambda tk: dist(tk)[0], bounds=(lo, hi), method="bounded",
                                  options={"xatol": 1e-7})
            for tk in (float(res.x), float(t[i])):
                d, lb = dist(tk)
                if d < best.distance:
                    best = WorstCase(d, lb, tk, o.name)
    return best
