"""Monte-Carlo robustness of a path against the true, perturbed ellipses (paper §4.1, Fig. 3).

The paper plans against the §3.1 boxes and then shows, over 500 simulation runs, that the
obstacle function on the *true* obstacles stays non-positive.  Here each run draws admissible
perturbations ``x_U(t)``, ``y_U(t)``, ``theta_U(t)`` for every obstacle within its
``(h, k, theta_bound)``, and evaluates the exact obstacle function along the path: the
maximum over the obstacles of the signed distance from the robot to the actual ellipse
(positive inside, negative outside, in length units;
:func:`~ellipse_planner.geometry.ellipse_signed_distance`).

Perturbation models
-------------------
``"constant"``  one uniform offset per run and obstacle, held over time;
``"iid"``       a fresh uniform offset at every sample;
``"smooth"``    a bounded random smooth process: per run, obstacle and coordinate, a convex
                combination of three sinusoids with random frequencies in [0.2, 3] rad/s and
                phases, so ``|u(t)| <= 1`` before scaling by the bound;
``"corners"``   the extremes: every coordinate at ``+-`` its bound (random signs per run),
                held over time.

Work is vectorized across runs, samples and obstacles and done in batches of at most
:data:`CHUNK_ELEMENTS` (run, obstacle, sample) triples: up to 500 runs at once (the paper's
500 runs on its five obstacles are one batch), fewer when there are many obstacles or
samples, and a run's samples in slices when one run alone is too large.  So memory stays
under about 1 GB whatever the numbers of obstacles, runs and samples, as long as
``runs <= MAX_RUNS`` (each run keeps its maximum and its time, 16 bytes) and the kept curves
stay within ``MAX_CURVES`` values (``keep_curves``).  A seed gives the same draws for the
same scenario, grid and run count; the batch size depends on obstacles x samples, so beyond
the first batch draws are not comparable across scenarios of different sizes.

Only the obstacles that can be the maximum at a sample are evaluated exactly: the signed
distance to an ellipse lies in ``[min(a, b) - r, max(a, b) - r]`` with ``r`` the distance to
its centre, so an obstacle whose upper bound is below another's lower bound cannot be the
maximum.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from .checks import check_count, check_rng, check_scenario
from .geometry import ellipse_signed_distance, in_uncertain_set
from .paths import resolve_path, time_grid

__all__ = ["CHUNK_ELEMENTS", "MAX_CURVES", "MAX_RUNS", "PERTURBATIONS", "RobustnessResult",
           "nominal_scenario", "robustness", "samples_in_uncertain_set", "scaled_scenario"]

PERTURBATIONS = ("constant", "iid", "smooth", "corners")
MAX_RUNS = 10**7  # maxima and their times: 160 MB
MAX_CURVES = 20_000_000  # run x sample values that keep_curves may keep: 160 MB
# (run, obstacle, sample) triples per batch, about 100 bytes each at the peak (the "smooth"
# model's three sinusoids); the paper's 500 x 5 x 1001 fit in one, as they always have.
CHUNK_ELEMENTS = 2_600_000
_RUN_CHUNK = 500  # most runs per batch
_SD_BATCH = 2**18  # exact signed distances per call: their temporaries stay small


class RobustnessResult(NamedTuple):
    """Result of :func:`robustness`.

    Attributes
    ----------
    t : ndarray (T,)
        Sample times [s].
    maxima : ndarray (runs,)
        Each run's largest obstacle-function value [length].
    t_max : ndarray (runs,)
        When it occurred [s].
    collided_runs : int
        Runs with a sample inside a true ellipse (maximum > 0).
    worst_run : int
        Index of the run with the largest maximum.
    worst_curve : ndarray (T,)
        Its obstacle function.
    envelope_max, envelope_min : ndarray (T,)
        Largest and smallest value over all runs at each sample.
    curves : ndarray (runs, T) or None
        Every run's obstacle function, if kept.
    perturbation : str
    """

    t: np.ndarray
    maxima: np.ndarray
    t_max: np.ndarray
    collided_runs: int
    worst_run: int
    worst_curve: np.ndarray
    envelope_max: np.ndarray
    envelope_min: np.ndarray
    curves: np.ndarray | None
    perturbation: str

    @property
    def runs(self):
        return int(self.maxima.size)

    @property
    def max_obstacle_function(self):
        return float(self.maxima.max())


def nominal_scenario(scenario):
    """The same obstacles with no uncertainty (``h = k = theta_bound = 0``)."""
    return scaled_scenario(scenario, 0.0)


def scaled_scenario(scenario, factor):
    """Every obstacle's ``(h, k, theta_bound)`` multiplied by ``factor`` (>= 0)."""
    if not (np.isfinite(factor) and factor >= 0):
        raise ValueError(f"factor must be >= 0 (got {factor!r})")
    obs = tuple(replace(o, h=o.h * factor, k=o.k * factor, theta_bound=o.theta_bound * factor)
                for o in scenario.obstacles)
    return replace(scenario, obstacles=obs)


def _draw(rng, model, n_runs, n_obs):
    """A batch's per-run draws: the offsets in units of the bounds ``(3, R, O, 1)``
    ("constant", "corners"), the sinusoids' weights, frequencies and phases ("smooth"), or
    None ("iid" draws at every sample, :func:`_perturbations`)."""
    if model == "constant":
        return rng.uniform(-1.0, 1.0, size=(3, n_runs, n_obs, 1))
    if model == "corners":
        return rng.choice([-1.0, 1.0], size=(3, n_runs, n_obs, 1))
    if model == "iid":
        return None
    w = rng.dirichlet(np.ones(3), size=(3, n_runs, n_obs))  # (3, R, O, 3)
    omega = rng.uniform(0.2, 3.0, size=(3, n_runs, n_obs, 3))
    phase = rng.uniform(0.0, 2 * np.pi, size=(3, n_runs, n_obs, 3))
    return w, omega, phase


def _perturbations(rng, model, drawn, shape, t, bounds):
    """Offsets ``(x_U, y_U, theta_U)`` at the samples ``t``, shape ``(3, R, O, T or 1)``."""
    if model in ("constant", "corners"):
        return drawn * bounds
    if model == "iid":
        u = rng.uniform(-1.0, 1.0, size=(3, *shape, t.size))
    else:  # smooth: a convex combination of three sinusoids, |u| <= 1
        w, omega, phase = drawn
        arg = omega[..., None] * t
        arg += phase[..., None]
        u = np.einsum("crok,crokt->crot", w, np.sin(arg, out=arg))
    u *= bounds
    return u


def _obstacle_function(pos, nominal, du, a, b):
    """The true obstacle function ``(R, T)`` of a batch: positions ``(T, 2)``, nominal
    centres and rotations ``(O, 3, T)``, offsets ``du`` ``(3, R, O, T or 1)``."""
    xc = nominal[:, 0] + du[0]  # (R, O, T)
    yc = nominal[:, 1] + du[1]
    th = nominal[:, 2] + du[2]
    r = np.hypot(pos[:, 0] - xc, pos[:, 1] - yc)
    lower = (np.minimum(a, b) - r).max(axis=1, keepdims=True)  # (R, 1, T): some obstacle
    cand = (np.maximum(a, b) - r) >= lower
    del r
    ri, oi, ti = np.nonzero(cand)
    del cand
    f = np.full((du.shape[1], pos.shape[0]), -np.inf)
    for k in range(0, ri.size, _SD_BATCH):
        r_, o_, t_ = ri[k:k + _SD_BATCH], oi[k:k + _SD_BATCH], ti[k:k + _SD_BATCH]
        sd = ellipse_signed_distance(pos[t_, 0], pos[t_, 1], a[0, o_, 0], b[0, o_, 0],
                                     th[r_, o_, t_], xc[r_, o_, t_], yc[r_, o_, t_])
        np.maximum.at(f, (r_, t_), sd)
    return f


def robustness(scenario, x, *, runs=500, perturbation="constant", rng=None, dt=0.01,
               path=None, keep_curves=None, progress=None):
    """Monte-Carlo study of a path against admissible perturbations of the true ellipses.

    Parameters
    ----------
    scenario : Scenario
        Obstacles and their uncertainty bounds (the perturbations stay within them).
    x : array_like
        Free path parameters ``(n_free,)``.
    runs : int
        Number of simulation runs (the paper: 500), from 1 to :data:`MAX_RUNS`.
    perturbation : {"constant", "iid", "smooth", "corners"}
        See the module docstring.
    rng : int or numpy.random.Generator, optional
        The same seed gives the same perturbations (and results).
    dt : float
        Sample step [s] on ``[0, horizon]`` (the path, then the wait at the goal), ``> 0``,
        at most :data:`~ellipse_planner.paths.MAX_STEPS` steps.
    path : PathFamily, optional
        Path family (:mod:`ellipse_planner.paths`); default the paper's.
    keep_curves : bool, optional
        Keep every run's curve (``runs x T`` floats), at most :data:`MAX_CURVES` values
        (160 MB).  Default: only when that fits, i.e. up to about 20,000 runs at the paper's
        grid.
    progress : callable, optional
        Called as ``progress(done, runs)`` after each batch of runs, for long studies.

    Returns
    -------
    RobustnessResult
    """
    scenario = check_scenario(scenario)
    runs = check_count("runs", runs, 1)
    if runs > MAX_RUNS:
        raise ValueError(f"runs must be at most MAX_RUNS = {MAX_RUNS:.0e} (got {runs}): "
                         f"every run keeps its maximum and its time")
    if not isinstance(perturbation, str) or perturbation not in PERTURBATIONS:
        raise ValueError(f"perturbation must be one of {PERTURBATIONS} (got {perturbation!r})")
    if keep_curves is not None and not isinstance(keep_curves, bool | np.bool_):
        raise TypeError(f"keep_curves must be True, False or None (got {keep_curves!r})")
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be callable or None (got {progress!r})")
    path = resolve_path(scenario, path)
    x = path.check_x(x)
    if x.shape[0] != 1:
        raise ValueError(f"x must be one path of shape ({path.n_free},) (got {x.shape})")
    x = x[0]
    rng = check_rng(rng)
    t = time_grid(scenario.horizon, dt)
    T = t.size
    if keep_curves is None:
        keep_curves = runs * T <= MAX_CURVES
    elif keep_curves and runs * T > MAX_CURVES:
        raise ValueError(f"keep_curves=True would keep {runs * T} values (runs x samples), "
                         f"more than {MAX_CURVES:.0e}: use fewer runs or keep_curves=False")
    pos = path.positions(x[None, :], t)[0]  # (T, 2)
    obs = scenario.obstacles
    n_obs = len(obs)
    if n_obs == 0:
        curve = np.full(T, -np.inf)
        if progress is not None:
            progress(runs, runs)
        return RobustnessResult(t, np.full(runs, -np.inf), np.zeros(runs), 0, 0, curve, curve,
                                curve, np.full((runs, T), -np.inf) if keep_curves else None,
                                perturbation)
    # Batches of n_runs runs x all obstacles x t_step samples, within CHUNK_ELEMENTS.
    n_runs = int(min(_RUN_CHUNK, max(1, CHUNK_ELEMENTS // (n_obs * T))))
    t_step = T if n_obs * T <= CHUNK_ELEMENTS else max(1, CHUNK_ELEMENTS // n_obs)
    # Computed once when it fits in a batch, else again for each slice of samples.
    nominal = np.array([o.nominal(t) for o in obs]) if t_step == T else None  # (O, 3, T)
    bounds = np.array([[o.h, o.k, o.theta_bound] for o in obs]).T[:, None, :, None]  # (3,1,O,1)
    a = np.array([o.a for o in obs])[None, :, None]
    b = np.array([o.b for o in obs])[None, :, None]
    maxima = np.empty(runs)
    t_max = np.empty(runs)
    env_max = np.full(T, -np.inf)
    env_min = np.full(T, np.inf)
    curves = np.empty((runs, T)) if keep_curves else None
    worst_val, worst_run, worst_curve = -np.inf, 0, None
    for start in range(0, runs, n_runs):
        R = min(n_runs, runs - start)
        drawn = _draw(rng, perturbation, R, n_obs)
        f = np.empty((R, T))
        for lo in range(0, T, t_step):
            sl = slice(lo, lo + t_step)
            nom = nominal if nominal is not None else np.array([o.nominal(t[sl]) for o in obs])
            du = _perturbations(rng, perturbation, drawn, (R, n_obs), t[sl], bounds)
            f[:, sl] = _obstacle_function(pos[sl], nom, du, a, b)
            del du
        i = f.argmax(axis=1)
        maxima[start:start + R] = f[np.arange(R), i]
        t_max[start:start + R] = t[i]
        np.maximum(env_max, f.max(axis=0), out=env_max)
        np.minimum(env_min, f.min(axis=0), out=env_min)
        if curves is not None:
            curves[start:start + R] = f
        j = int(np.argmax(maxima[start:start + R]))
        if maxima[start + j] > worst_val:
            worst_val, worst_run, worst_curve = maxima[start + j], start + j, f[j].copy()
        if progress is not None:
            progress(start + R, runs)
    return RobustnessResult(
        t=t, maxima=maxima, t_max=t_max, collided_runs=int((maxima > 0).sum()),
        worst_run=worst_run, worst_curve=worst_curve, envelope_max=env_max,
        envelope_min=env_min, curves=curves, perturbation=perturbation,
    )


def samples_in_uncertain_set(scenario, x, *, dt=0.01, path=None):
    """Samples at which the robot is inside some obstacle's exact uncertain set.

    The worst case of every perturbation model at once, with no random draws: a sample counts
    when some admissible ellipse (any offset and rotation within the bounds) contains the
    robot (:func:`~ellipse_planner.geometry.in_uncertain_set`).  Only samples within
    ``max(a, b) + sqrt(h^2 + k^2)`` of an obstacle's nominal centre can be inside its set, so
    only those are tested, all of an obstacle's at once.

    Returns
    -------
    int
        Number of samples on the ``dt`` grid of ``[0, horizon]``.
    """
    scenario = check_scenario(scenario)
    path = resolve_path(scenario, path)
    x = path.check_x(x)
    if x.shape[0] != 1:
        raise ValueError(f"x must be one path of shape ({path.n_free},) (got {x.shape})")
    t = time_grid(scenario.horizon, dt)
    pos = path.positions(x, t)[0]
    hit = np.zeros(t.size, dtype=bool)
    for o in scenario.obstacles:
        xc, yc, th = o.nominal(t)
        dx, dy = pos[:, 0] - xc, pos[:, 1] - yc
        near = np.flatnonzero(np.hypot(dx, dy) <= max(o.a, o.b) + np.hypot(o.h, o.k))
        if near.size:
            hit[near] |= in_uncertain_set(dx[near], dy[near], o.a, o.b, th[near], o.h, o.k,
                                          o.theta_bound)
    return int(hit.sum())
