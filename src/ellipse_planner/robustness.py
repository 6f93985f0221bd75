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

Work is vectorized across runs, samples and obstacles and done in chunks of 500 runs, so
memory stays bounded (10^5 runs stay well under 1 GB unless every curve is kept, see
``keep_curves``).  Only the obstacles that can be the maximum at a sample are evaluated
exactly: the signed distance to an ellipse lies in ``[min(a, b) - r, max(a, b) - r]`` with
``r`` the distance to its centre, so an obstacle whose upper bound is below another's lower
bound cannot be the maximum.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from .geometry import ellipse_signed_distance, in_uncertain_set
from .paths import resolve_path, time_grid

__all__ = ["PERTURBATIONS", "RobustnessResult", "nominal_scenario", "robustness",
           "samples_in_uncertain_set", "scaled_scenario"]

PERTURBATIONS = ("constant", "iid", "smooth", "corners")
_RUN_CHUNK = 500  # runs per vectorized batch; fixed, so a seed gives the same draws always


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


def _unit_draws(rng, model, shape_rot, t):
    """Perturbations in units of the bounds, shape ``(3, R, O, T or 1)``."""
    R, n_obs = shape_rot
    if model == "constant":
        return rng.uniform(-1.0, 1.0, size=(3, R, n_obs, 1))
    if model == "corners":
        return rng.choice([-1.0, 1.0], size=(3, R, n_obs, 1))
    if model == "iid":
        return rng.uniform(-1.0, 1.0, size=(3, R, n_obs, t.size))
    # smooth: convex combination of three sinusoids, |u| <= 1.
    w = rng.dirichlet(np.ones(3), size=(3, R, n_obs))  # (3, R, O, 3)
    omega = rng.uniform(0.2, 3.0, size=(3, R, n_obs, 3))
    phase = rng.uniform(0.0, 2 * np.pi, size=(3, R, n_obs, 3))
    return np.einsum("crok,crokt->crot", w,
                     np.sin(omega[..., None] * t + phase[..., None]))


def robustness(scenario, x, *, runs=500, perturbation="constant", rng=None, dt=0.01,
               path=None, keep_curves=None):
    """Monte-Carlo study of a path against admissible perturbations of the true ellipses.

    Parameters
    ----------
    scenario : Scenario
        Obstacles and their uncertainty bounds (the perturbations stay within them).
    x : array_like
        Free path parameters ``(n_free,)``.
    runs : int
        Number of simulation runs (the paper: 500).
    perturbation : {"constant", "iid", "smooth", "corners"}
        See the module docstring.
    rng : int or numpy.random.Generator, optional
        The same seed gives the same perturbations (and results).
    dt : float
        Sample step [s] on ``[0, horizon]`` (the path, then the wait at the goal).
    path : PathFamily, optional
        Path family (:mod:`ellipse_planner.paths`); default the paper's.
    keep_curves : bool, optional
        Keep every run's curve (``runs x T`` floats).  Default: only when that is at most
        2e7 values (160 MB), i.e. up to about 28,000 runs at the paper's grid.

    Returns
    -------
    RobustnessResult
    """
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise ValueError(f"runs must be an integer >= 1 (got {runs!r})")
    if perturbation not in PERTURBATIONS:
        raise ValueError(f"perturbation must be one of {PERTURBATIONS} (got {perturbation!r})")
    path = resolve_path(scenario, path)
    x = np.asarray(x, dtype=float)
    if x.shape != (path.n_free,) or not np.all(np.isfinite(x)):
        raise ValueError(f"x must be a finite path of shape ({path.n_free},) (got {x.shape})")
    runs = int(runs)
    rng = np.random.default_rng(rng)
    t = time_grid(scenario.horizon, dt)
    T = t.size
    pos = path.positions(x[None, :], t)[0]  # (T, 2)
    obs = scenario.obstacles
    n_obs = len(obs)
    if keep_curves is None:
        keep_curves = runs * T <= 20_000_000
    if n_obs == 0:
        curve = np.full(T, -np.inf)
        return RobustnessResult(t, np.full(runs, -np.inf), np.zeros(runs), 0, 0, curve, curve,
                                curve, np.full((runs, T), -np.inf) if keep_curves else None,
                                perturbation)
    nom = np.array([o.nominal(t) for o in obs])  # (O, 3, T)
    xn, yn, thn = nom[:, 0], nom[:, 1], nom[:, 2]
    bounds = np.array([[o.h, o.k, o.theta_bound] for o in obs]).T[:, None, :, None]  # (3,1,O,1)
    a = np.array([o.a for o in obs])[None, :, None]
    b = np.array([o.b for o in obs])[None, :, None]
    rmin, rmax = np.minimum(a, b), np.maximum(a, b)
    maxima = np.empty(runs)
    t_max = np.empty(runs)
    env_max = np.full(T, -np.inf)
    env_min = np.full(T, np.inf)
    curves = np.empty((runs, T)) if keep_curves else None
    worst_val, worst_run, worst_curve = -np.inf, 0, None
    for start in range(0, runs, _RUN_CHUNK):
        R = min(_RUN_CHUNK, runs - start)
        du = _unit_draws(rng, perturbation, (R, n_obs), t) * bounds
        xc = xn + du[0]  # (R, O, T)
        yc = yn + du[1]
        th = thn + du[2]
        r = np.hypot(pos[:, 0] - xc, pos[:, 1] - yc)
        lower = (rmin - r).max(axis=1, keepdims=True)  # (R, 1, T): some obstacle reaches it
        cand = (rmax - r) >= lower
        ri, oi, ti = np.nonzero(cand)
        sd = ellipse_signed_distance(pos[ti, 0], pos[ti, 1], a[0, oi, 0], b[0, oi, 0],
                                     th[ri, oi, ti], xc[ri, oi, ti], yc[ri, oi, ti])
        f = np.full((R, T), -np.inf)
        np.maximum.at(f, (ri, ti), sd)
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
    path = resolve_path(scenario, path)
    t = time_grid(scenario.horizon, dt)
    pos = path.positions(np.asarray(x, dtype=float)[None, :], t)[0]
    hit = np.zeros(t.size, dtype=bool)
    for o in scenario.obstacles:
        xc, yc, th = o.nominal(t)
        dx, dy = pos[:, 0] - xc, pos[:, 1] - yc
        near = np.flatnonzero(np.hypot(dx, dy) <= max(o.a, o.b) + np.hypot(o.h, o.k))
        if near.size:
            hit[near] |= in_uncertain_set(dx[near], dy[near], o.a, o.b, th[near], o.h, o.k,
                                          o.theta_bound)
    return int(hit.sum())
