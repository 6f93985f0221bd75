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

Most (run, obstacle, sample) triples are far from touching, so the exact signed distance
(Eberly's iteration, about 1 us a point) is computed only where it can matter, and cheap
rigorous bounds settle the rest, in tiers:

1. *Broad phase, once per study* (no runs involved): with ``r`` the robot's distance to an
   obstacle's nominal centre and ``rho = hypot(h, k)``, every admissible ellipse's signed
   distance lies in ``[min(a, b) - r - rho, max(a, b) - r + rho]``.  The largest lower end
   ``L`` over all obstacles and samples is below every run's maximum, so only the
   (obstacle, sample) pairs whose upper end reaches ``min(L, -CURVE_TOLERANCE)`` are
   looked at per run (on the paper's study, 718 of 5005).
2. *Per run, on those pairs*: the run's own offsets give ``[min(a, b) - r, max(a, b) - r]``
   with ``r`` the distance to the actual centre; the largest lower end ``L_run`` is below the
   run's maximum, and only the triples whose upper end reaches ``min(L_run,
   -CURVE_TOLERANCE)`` go on.
3. The distances to the radial projection of the robot onto the ellipse and to its tangent
   there (the ellipse is convex), then the same after four Newton steps on the ellipse's
   parameter (tight to round-off outside the ellipse), each raising ``L_run`` and passing on
   only the triples still reaching ``min(L_run, -CURVE_TOLERANCE)``.
4. The exact signed distance for those: on the paper's study, one triple per run.

Each threshold carries a round-off allowance, so the triple where a run attains its maximum
always reaches the exact step: ``maxima``, ``t_max``, ``collided_runs`` and ``worst_run`` are
those of the exact signed distance on every triple, bit for bit (the same draws, the same
floating-point operations on the same numbers).  What the curves hold:

- a curve value at or above ``-CURVE_TOLERANCE`` is exact, and so is each run's maximum;
- a value below it may be an upper bound on the obstacle function from the last tier its
  triples reached (the broad phase's at samples far from every obstacle): it proves a
  clearance of more than :data:`CURVE_TOLERANCE` and is below the run's maximum, so
  ``curves.max(axis=1) == maxima``, and the envelopes are the curves' maximum and minimum
  over runs;
- ``worst_curve`` is exact everywhere (that one run is evaluated again, exactly), and so is
  its row of ``curves``;
- when a batch holds one run (more than ``CHUNK_ELEMENTS / 2`` triples a run, e.g. more
  than 1300 obstacles on the paper's grid), every value is exact.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from .checks import check_count, check_rng, nonneg_number, real_array
from .geometry import body_frame, ellipse_signed_distance, in_uncertain_set
from .paths import check_window, resolve_path, time_grid
from .scenario_model import check_scenario

__all__ = ["CHUNK_ELEMENTS", "CURVE_TOLERANCE", "MAX_CURVES", "MAX_RUNS", "PERTURBATIONS",
           "RobustnessResult", "nominal_scenario", "perturbations", "robustness",
           "samples_in_uncertain_set",
           "scaled_scenario"]

PERTURBATIONS = ("constant", "iid", "smooth", "corners")
MAX_RUNS = 10**7  # maxima and their times: 160 MB
MAX_CURVES = 20_000_000  # run x sample values that keep_curves may keep: 160 MB
# (run, obstacle, sample) triples per batch, at most about 100 bytes each at the peak (the
# "iid" model's draws, 24 bytes, and the pairs near the path); the paper's 500 x 5 x 1001 fit
# in one, as they always have (the batches decide the draws' shapes).
CHUNK_ELEMENTS = 2_600_000
_RUN_CHUNK = 500  # most runs per batch
_SD_BATCH = 2**18  # exact signed distances per call: their temporaries stay small
# [length] curve values at or above -CURVE_TOLERANCE are exact, those below may be upper
# bounds (module docstring); np.inf makes every value exact (and the study about 10x slower).
CURVE_TOLERANCE = 1e-3
_NEWTON_STEPS = 4  # from the radial projection: then the bounds are at round-off
_BOUND_BATCH = 2**14  # triples per block of the bounds: their temporaries stay in cache
_ROUNDOFF = 1e-12  # round-off allowance of the thresholds, relative to the coordinates' size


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
        Its obstacle function, exact.
    envelope_max, envelope_min : ndarray (T,)
        Largest and smallest value of ``curves`` over all runs at each sample.
    curves : ndarray (runs, T) or None
        Every run's obstacle function, if kept: exact at and above ``-CURVE_TOLERANCE``
        and at each run's maximum, an upper bound below ``-CURVE_TOLERANCE`` elsewhere
        (module docstring).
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
    """Every obstacle's uncertainty, ``(h, k, theta_bound)`` at every time, multiplied by
    ``factor`` (>= 0; the model's :meth:`~ellipse_planner.uncertainty.Uncertainty.scaled`)."""
    if not (np.isfinite(factor) and factor >= 0):
        raise ValueError(f"factor must be >= 0 (got {factor!r})")
    obs = tuple(replace(o, uncertainty=o.uncertainty.scaled(factor, factor))
                for o in scenario.obstacles)
    return replace(scenario, obstacles=obs)


def _draw(rng, model, n_runs, n_obs):
    """A batch's per-run draws: the offsets in units of the bounds ``(3, R, O, 1)``
    ("constant", "corners"), the sinusoids' weights, frequencies and phases ("smooth"), or
    None ("iid" draws its ``(3, R, O, T)`` uniform offsets sample slice by sample slice)."""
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


def _offsets(model, drawn, u, t, bounds, oi, ti):
    """Offsets ``(x_U, y_U, theta_U)`` at the (obstacle, sample) pairs ``(oi, ti)``
    (indices into the obstacles and into ``t``), shape ``(3, R, P)``, from a batch's draws
    (:func:`_draw`) and, for "iid", its uniform draws ``u`` ``(3, R, O, T)``, scaled by the
    bounds ``(h, k, theta_bound)`` of each obstacle at each sample, ``bounds`` ``(3, O, T)``.

    Each value comes from the same floating-point operations as when every (run, obstacle,
    sample) triple was evaluated, so the offsets at the pairs are the same numbers bit for
    bit; "smooth" evaluates its sinusoids only at the pairs."""
    scale = bounds[:, None, oi, ti]  # (3, 1, P)
    if model in ("constant", "corners"):
        return drawn[:, :, oi, 0] * scale
    if model == "iid":
        return u[:, :, oi, ti] * scale
    # smooth: a convex combination of three sinusoids, |u| <= 1, a few runs at a time so
    # that the temporaries stay in cache
    out = np.empty((3, drawn[0].shape[1], oi.size))
    tt = t[ti][:, None]
    step = max(1, _BOUND_BATCH // (9 * max(1, oi.size)))
    for lo in range(0, out.shape[1], step):
        w, omega, phase = (d[:, lo:lo + step, oi] for d in drawn)  # (3, r, P, 3)
        arg = omega * tt
        arg += phase
        sin = np.sin(arg, out=arg)
        block = out[:, lo:lo + step]
        np.multiply(w[..., 0], sin[..., 0], out=block)
        block += w[..., 1] * sin[..., 1]
        block += w[..., 2] * sin[..., 2]
    out *= scale
    return out


def _run(model, drawn, u, j):
    """The draws of run ``j`` of a batch, as a batch of one."""
    if model == "smooth":
        drawn = tuple(d[:, j:j + 1] for d in drawn)
    elif drawn is not None:
        drawn = drawn[:, j:j + 1]
    return drawn, None if u is None else u[:, j:j + 1]


def _pair_bounds(pos, nominal, a_min, a_max, rho):
    """Run-independent bounds ``(lower, upper)`` ``(O, T)`` on every admissible ellipse's
    signed distance at each (obstacle, sample): with ``r`` the distance from the robot to the
    nominal centre, it lies in ``[min(a, b) - r - rho, max(a, b) - r + rho]``, ``rho =
    hypot(h, k)`` at that sample ``(O, T)``."""
    r = np.hypot(pos[:, 0] - nominal[:, 0], pos[:, 1] - nominal[:, 1])  # (O, T)
    return (a_min[:, None] - rho) - r, (a_max[:, None] + rho) - r


def _uncertainty_bounds(obstacles, t):
    """Every obstacle's ``(h, k, theta_bound)`` at the times ``t``: ``(3, O, T)``."""
    return np.stack([np.stack(o.bounds(t)) for o in obstacles], axis=1)


def perturbations(scenario, t, *, runs=1, perturbation="constant", rng=None):
    """Admissible offsets ``(x_U, y_U, theta_U)`` drawn as :func:`robustness` draws them:
    ``(3, runs, O, T)`` at the times ``t`` [s], each within its obstacle's bounds at that
    time (for a growing model, scaled by the bounds at each time: a "constant" run holds the
    same fraction of a bound that grows).  For showing and testing the models (module
    docstring); it does not reproduce a particular study's draws."""
    scenario = check_scenario(scenario)
    runs = check_count("runs", runs, 1)
    if not isinstance(perturbation, str) or perturbation not in PERTURBATIONS:
        raise ValueError(f"perturbation must be one of {PERTURBATIONS} (got {perturbation!r})")
    t = real_array("t", t).ravel()
    obs = scenario.obstacles
    rng = check_rng(rng)
    drawn = _draw(rng, perturbation, runs, len(obs))
    u = (rng.uniform(-1.0, 1.0, size=(3, runs, len(obs), t.size))
         if perturbation == "iid" else None)
    oi, ti = (g.ravel() for g in np.meshgrid(np.arange(len(obs)), np.arange(t.size),
                                              indexing="ij"))
    du = _offsets(perturbation, drawn, u, t, _uncertainty_bounds(obs, t), oi, ti)
    return du.reshape(3, runs, len(obs), t.size)


def _pairs(lower, upper, slack):
    """The broad phase: the (obstacle, sample) pairs that can be the maximum at their sample
    in some run, whatever the offsets (:func:`_pair_bounds`): a pair whose upper end is below
    another obstacle's lower end at the same sample is never the maximum there.  Returns the
    obstacle and sample indices ``(oi, ti)`` sorted by sample (every sample keeps at least
    one pair) and the first pair of each sample."""
    keep = upper >= lower.max(axis=0) - slack
    ti, oi = np.nonzero(keep.T)
    return oi, ti, np.searchsorted(ti, np.arange(lower.shape[1]))


def _near_pairs(lower, upper, slack, tol):
    """The broad phase of the whole study: the (obstacle, sample) pairs ``(oi, ti)`` (sorted
    by sample) whose run-independent upper bound (:func:`_pair_bounds`) reaches ``min(L,
    -tol)``, ``L`` the largest run-independent lower bound (below every run's maximum), and
    at each sample the largest upper bound of the other pairs ``(T,)`` (``-inf`` if none).
    ``tol`` is the curves' tolerance (``CURVE_TOLERANCE`` unless the caller asks otherwise)."""
    near = upper >= min(lower.max(), -tol) - slack
    ti, oi = np.nonzero(near.T)
    return oi, ti, np.where(near, -np.inf, upper).max(axis=0)


def _bounds(px, py, a, b, th, xc, yc, steps=_NEWTON_STEPS):
    """Cheap two-sided bounds ``lb <= d <= ub`` on the exact signed distance ``d``
    (:func:`~ellipse_planner.geometry.ellipse_signed_distance`, positive inside).

    A point ``q`` on the ellipse near the closest one is found by ``steps`` Newton steps on
    the ellipse's parameter from the radial projection of the point (``steps=0``: the
    radial projection itself).  Outside the ellipse, the
    distance lies between the distance to ``q`` and the distance to the tangent at ``q``
    (the ellipse is convex); inside, it lies between ``(1 - s) min(a, b)`` (``s`` the point's
    level, ``(u/a)^2 + (v/b)^2 = s^2``; the level is ``1 / min(a, b)``-Lipschitz) and the
    distance to ``q``.  Both hold for any ``q`` on the ellipse, so a poor Newton step only
    widens the bounds (NaN where they fail, at the centre: then ``lb = -inf, ub = inf``).
    Arguments as for the exact signed distance, 1-d; done in blocks that stay in cache."""
    lb, ub = np.empty(px.size), np.empty(px.size)
    for k in range(0, px.size, _BOUND_BATCH):
        sl = slice(k, k + _BOUND_BATCH)
        lb[sl], ub[sl] = _block_bounds(px[sl], py[sl], a[sl], b[sl], th[sl], xc[sl], yc[sl],
                                       steps)
    return lb, ub


def _block_bounds(px, py, a, b, th, xc, yc, steps):
    dx, dy = px - xc, py - yc
    u, v = (np.abs(w) for w in body_frame(dx, dy, np.cos(th), np.sin(th)))
    ua, vb = u / a, v / b
    level = np.hypot(ua, vb)
    with np.errstate(divide="ignore", invalid="ignore"):
        cp, sp = ua / level, vb / level  # q = (a cp, b sp): the radial projection
        ab = (a - b) * (a + b)
        for _ in range(steps):
            d1 = a * u * sp - b * v * cp - ab * sp * cp  # derivative of |p - q|^2 / 2
            d2 = a * u * cp + b * v * sp - ab * (cp - sp) * (cp + sp)
            step = np.where(d2 > 0, -d1 / d2, 0.0)
            cs, ss = np.cos(step), np.sin(step)
            cp, sp = cp * cs - sp * ss, sp * cs + cp * ss
    ex, ey = u - a * cp, v - b * sp
    dist = np.hypot(ex, ey)
    with np.errstate(divide="ignore", invalid="ignore"):
        tangent = (ex * b * cp + ey * a * sp) / np.hypot(b * cp, a * sp)
    outside = level > 1.0
    lb = np.where(outside, -dist, (1.0 - level) * np.minimum(a, b))
    ub = np.where(outside, -tangent, dist)
    bad = ~(np.isfinite(lb) & np.isfinite(ub))
    lb[bad], ub[bad] = -np.inf, np.inf
    return lb, ub


def _exact(px, py, a, b, th, xc, yc):
    """:func:`~ellipse_planner.geometry.ellipse_signed_distance` in batches of
    ``_SD_BATCH`` (its temporaries stay small)."""
    out = np.empty(px.size)
    for k in range(0, px.size, _SD_BATCH):
        sl = slice(k, k + _SD_BATCH)
        out[sl] = ellipse_signed_distance(px[sl], py[sl], a[sl], b[sl], th[sl], xc[sl],
                                          yc[sl])
    return out


def _exact_curves(pos, nominal, du, oi, ti, starts, a, b, slack):
    """The exact obstacle function ``(R, T)`` of a batch at the samples of ``pos`` ``(T, 2)``,
    from the nominal centres and rotations ``(O, 3, T)`` and the offsets ``du`` ``(3, R, P)``
    at the pairs ``(oi, ti)`` of :func:`_pairs` (``starts``: each sample's first pair).

    Per run, the centre-distance bounds ``[min(a, b) - r, max(a, b) - r]`` drop the pairs
    that cannot be the maximum at their sample; the others get the exact signed distance."""
    R, T = du.shape[1], pos.shape[0]
    xc = nominal[oi, 0, ti] + du[0]  # (R, P)
    yc = nominal[oi, 1, ti] + du[1]
    r = np.hypot(pos[ti, 0] - xc, pos[ti, 1] - yc)
    lower = np.maximum.reduceat(np.minimum(a[oi], b[oi]) - r, starts, axis=1)  # (R, T)
    rr, pp = np.nonzero(np.maximum(a[oi], b[oi]) - r >= lower[:, ti] - slack)
    del r, lower
    o_, t_ = oi[pp], ti[pp]  # sorted by run, then sample; each (run, sample) has one at least
    sd = _exact(pos[t_, 0], pos[t_, 1], a[o_], b[o_], nominal[o_, 2, t_] + du[2][rr, pp],
                xc[rr, pp], yc[rr, pp])
    group = rr * T + t_
    return np.maximum.reduceat(sd, np.flatnonzero(np.r_[True, group[1:] != group[:-1]]))\
        .reshape(R, T)


def _bounded_curves(pos, nominal, du, oi, ti, rest, a, b, slack, tol):
    """The obstacle function ``(R, T)`` of a batch, exact where it can be a run's maximum or
    is at least ``-CURVE_TOLERANCE``, an upper bound elsewhere (the module docstring).

    ``(oi, ti)`` are the pairs that can reach ``min(L, -CURVE_TOLERANCE)``, ``L`` the largest
    run-independent lower bound (sorted by sample), ``du`` ``(3, R, P)`` the offsets there,
    ``rest`` ``(T,)`` the largest run-independent upper bound of the other pairs at each
    sample.  Per run, three tiers: the centre-distance bounds ``[min(a, b) - r, max(a, b) -
    r]`` on the pairs; the tight bounds of :func:`_bounds` where the upper one reaches
    ``min(L_run, -CURVE_TOLERANCE)`` (``L_run`` the run's largest lower bound); the exact
    signed distance where the tight upper bound still does."""
    R, T = du.shape[1], pos.shape[0]
    xc = nominal[oi, 0, ti] + du[0]  # (R, P)
    yc = nominal[oi, 1, ti] + du[1]
    val = np.hypot(pos[ti, 0] - xc, pos[ti, 1] - yc)
    a_min, a_max = np.minimum(a[oi], b[oi]), np.maximum(a[oi], b[oi])
    best = (a_min - val).max(axis=1, initial=-np.inf)  # (R,) below each run's maximum
    np.subtract(a_max, val, out=val)  # the centre-distance upper bounds
    rr, pp = np.nonzero(val >= np.minimum(best, -tol)[:, None] - slack)
    o_, t_ = oi[pp], ti[pp]
    args = (pos[t_, 0], pos[t_, 1], a[o_], b[o_], nominal[o_, 2, t_] + du[2][rr, pp],
            xc[rr, pp], yc[rr, pp])
    del xc, yc
    # The radial projection's bounds, then Newton's, then the exact distance, each on what
    # the one before leaves.
    lb, ub = _bounds(*args, steps=0)
    np.maximum.at(best, rr, lb)
    keep = np.flatnonzero(ub >= np.minimum(best, -tol)[rr] - slack)
    args = tuple(x[keep] for x in args)
    lb, ub2 = _bounds(*args)
    np.maximum.at(best, rr[keep], lb)
    need = ub2 >= np.minimum(best, -tol)[rr[keep]] - slack
    ub2[need] = _exact(*(x[need] for x in args))
    ub[keep] = ub2
    val[rr, pp] = ub
    f = np.broadcast_to(rest, (R, T)).copy()
    if ti.size:
        first = np.flatnonzero(np.r_[True, ti[1:] != ti[:-1]])
        cols = ti[first]
        f[:, cols] = np.maximum(f[:, cols], np.maximum.reduceat(val, first, axis=1))
    return f


def robustness(scenario, x, *, runs=500, perturbation="constant", rng=None, dt=0.01,
               path=None, keep_curves=None, progress=None, curve_tolerance=None,
               window=None):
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
        Sample step [s] on the window (the path, then the wait at the goal), ``> 0``, at
        most :data:`~ellipse_planner.paths.MAX_STEPS` steps.
    window : (float, float), optional
        ``(t0, t1)`` [s], the times studied: ``t0 + time_grid(t1 - t0, dt)``; default the
        family's start ``t0`` (0 unless started later) to the scenario's horizon.
    path : PathFamily, optional
        Path family (:mod:`ellipse_planner.paths`); default the paper's.
    keep_curves : bool, optional
        Keep every run's curve (``runs x T`` floats), at most :data:`MAX_CURVES` values
        (160 MB).  Default: only when that fits, i.e. up to about 20,000 runs at the paper's
        grid.
    progress : callable, optional
        Called as ``progress(done, runs)`` after each batch of runs, for long studies.
    curve_tolerance : float, optional
        [length] curve values at or above ``-curve_tolerance`` are exact, those below may be
        upper bounds (default :data:`CURVE_TOLERANCE`, 1 mm).  ``numpy.inf`` makes every
        value of the curves and envelopes exact, at about ten times the cost: what a figure
        of all the runs' curves (the paper's Fig. 3) wants.  The maxima, their times,
        ``collided_runs``, ``worst_run`` and ``worst_curve`` do not depend on it.

    Returns
    -------
    RobustnessResult
        ``maxima``, ``t_max``, ``collided_runs``, ``worst_run`` and ``worst_curve`` are those
        of the exact signed distance on every (run, obstacle, sample) triple; the other curves
        and the envelopes may hold upper bounds where they prove a clearance of more than
        ``curve_tolerance`` (see the module docstring for the tiers of bounds).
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
    tol = nonneg_number("curve_tolerance",
                        CURVE_TOLERANCE if curve_tolerance is None else curve_tolerance,
                        allow_inf=True)
    path = resolve_path(scenario, path)
    x = path.check_one(x)
    rng = check_rng(rng)
    t = _sample_times(window, path, scenario, dt)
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
    a = np.array([o.a for o in obs])
    b = np.array([o.b for o in obs])
    a_min, a_max = np.minimum(a, b), np.maximum(a, b)
    # A batch of one run (and every run sliced in time) is evaluated exactly throughout, and
    # so is every batch when exact curves are asked for (per sample, the pairs that can be
    # its maximum, then per run the centre-distance bounds: the exact study as it was).
    exact = n_runs == 1 or tol == np.inf

    def broad_phase(sl):
        """Nominal centres and rotations (O, 3, T), the round-off allowance, the pairs that
        can be the maximum at their sample (:func:`_pairs`), the uncertainty bounds
        ``(h, k, theta_bound)`` (3, O, T) and the pairs' distance bounds."""
        nom = np.array([o.nominal(t[sl]) for o in obs])
        unc = _uncertainty_bounds(obs, t[sl])
        rho = np.hypot(unc[0], unc[1])  # (O, T)
        scale = np.abs(pos[sl]).max() + np.abs(nom[:, :2]).max() + a_max.max() + rho.max()
        slack = _ROUNDOFF * scale
        bounds_ = _pair_bounds(pos[sl], nom, a_min, a_max, rho)
        return nom, slack, _pairs(*bounds_, slack), unc, bounds_

    if exact:
        whole = broad_phase(slice(0, T))[:4] if t_step == T else None
    else:  # t_step == T
        nom, slack, pairs, bounds, pair_bounds = broad_phase(slice(0, T))
        near_o, near_t, rest = _near_pairs(*pair_bounds, slack, tol)
        del pair_bounds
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
            if exact:
                nom, slack, (oi, ti, starts), bounds = (whole if whole is not None
                                                        else broad_phase(sl)[:4])
            u = (rng.uniform(-1.0, 1.0, size=(3, R, n_obs, t[sl].size))
                 if perturbation == "iid" else None)  # the draws as they always were
            if exact:
                du = _offsets(perturbation, drawn, u, t[sl], bounds, oi, ti)  # sliced bounds
                f[:, sl] = _exact_curves(pos[sl], nom, du, oi, ti, starts, a, b, slack)
            else:
                du = _offsets(perturbation, drawn, u, t, bounds, near_o, near_t)
                f[:] = _bounded_curves(pos, nom, du, near_o, near_t, rest, a, b, slack, tol)
            del du
        i = f.argmax(axis=1)
        maxima[start:start + R] = f[np.arange(R), i]
        t_max[start:start + R] = t[i]
        j = int(np.argmax(maxima[start:start + R]))
        if maxima[start + j] > worst_val:
            if not exact:  # the worst run's curve is exact
                oi, ti, starts = pairs
                du = _offsets(perturbation, *_run(perturbation, drawn, u, j), t, bounds, oi,
                              ti)
                f[j] = _exact_curves(pos, nom, du, oi, ti, starts, a, b, slack)[0]
            worst_val, worst_run, worst_curve = maxima[start + j], start + j, f[j].copy()
        del u
        np.maximum(env_max, f.max(axis=0), out=env_max)
        np.minimum(env_min, f.min(axis=0), out=env_min)
        if curves is not None:
            curves[start:start + R] = f
        if progress is not None:
            progress(start + R, runs)
    return RobustnessResult(
        t=t, maxima=maxima, t_max=t_max, collided_runs=int((maxima > 0).sum()),
        worst_run=worst_run, worst_curve=worst_curve, envelope_max=env_max,
        envelope_min=env_min, curves=curves, perturbation=perturbation,
    )


def _sample_times(window, path, scenario, dt):
    """The study's sample times on ``window`` (default ``(path.t0, horizon)``)."""
    t0, t1 = check_window(window, path, scenario.horizon)
    return t0 + time_grid(t1 - t0, dt)


def samples_in_uncertain_set(scenario, x, *, dt=0.01, path=None, window=None):
    """Samples at which the robot is inside some obstacle's exact uncertain set.

    The worst case of every perturbation model at once, with no random draws: a sample counts
    when some admissible ellipse (any offset and rotation within the bounds) contains the
    robot (:func:`~ellipse_planner.geometry.in_uncertain_set`).  Only samples within
    ``max(a, b) + sqrt(h^2 + k^2)`` of an obstacle's nominal centre can be inside its set, so
    only those are tested, all of an obstacle's at once.

    Returns
    -------
    int
        Number of samples on the ``dt`` grid of the window (default ``[t0, horizon]``, as
        :func:`robustness`).
    """
    scenario = check_scenario(scenario)
    path = resolve_path(scenario, path)
    x = path.check_one(x)[None, :]
    t = _sample_times(window, path, scenario, dt)
    pos = path.positions(x, t)[0]
    hit = np.zeros(t.size, dtype=bool)
    for o in scenario.obstacles:
        xc, yc, th = o.nominal(t)
        h, k, tb = o.bounds(t)
        dx, dy = pos[:, 0] - xc, pos[:, 1] - yc
        near = np.flatnonzero(np.hypot(dx, dy) <= max(o.a, o.b) + np.hypot(h, k))
        if not near.size:
            continue
        if o.uncertainty.constant:
            hit[near] |= in_uncertain_set(dx[near], dy[near], o.a, o.b, th[near], o.h, o.k,
                                          o.theta_bound)
            continue
        # bounds that change with time: the samples that share their bounds at once
        triples, group = np.unique(np.stack([h[near], k[near], tb[near]], axis=1), axis=0,
                                   return_inverse=True)
        for g, (hg, kg, tg) in enumerate(triples):
            sel = near[group.ravel() == g]
            hit[sel] |= in_uncertain_set(dx[sel], dy[sel], o.a, o.b, th[sel], hg, kg, tg)
    return int(hit.sum())
