"""Predicting pedestrians: a constant-velocity Kalman filter and the obstacle it becomes.

Beyond the paper (issue 22, item 2).  The planner knows where people *were*
(:mod:`ellipse_planner.tracks`); this module predicts where they *will be*, with an
uncertainty that grows with the look-ahead, scores the prediction the way the field does, and
turns it into the paper's obstacle model: a body ellipse with bounds ``h(t)``, ``k(t)``,
``Theta(t)`` (a :class:`~ellipse_planner.uncertainty.Tabulated` model).

The filter
----------
State ``(x, y, vx, vy)`` [m, m, m/s, m/s] per person; positions are measured with noise
variance ``r`` [m^2] on each axis.  Between frames (:data:`~ellipse_planner.tracks.DT` = 0.4 s
apart) the acceleration is white and piecewise constant: one value per 0.4 s step with
variance ``q`` [m^2/s^4] on each axis, so one step's process noise is filterpy's
``Q_discrete_white_noise(dim=2, dt=0.4, var=q, block_size=2, order_by_dim=False)`` (the
``block_size=2`` blocks ``q [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]`` in this state order).  A
look-ahead ``tau = n dt + s`` (``0 <= s < dt``) takes ``n`` whole steps and one part step of
length ``s`` with the next step's acceleration, so the closed form :func:`process_noise` is
exactly ``n`` filter steps at ``tau = n dt`` and grows continuously in between.

Initialisation (:func:`fit_track`): from the first two observations, the exact posterior of
the state under a flat prior (two-point differencing, as in Bar-Shalom, Li & Kirubarajan,
*Estimation with Applications to Tracking and Navigation*, 2001, here with the process noise
of the gap between the two): position ``z1``, velocity ``(z1 - z0) / gap``.
A person seen once gets velocity 0 with a standard deviation of ``v_prior`` [m/s].  The
model is the same on both axes and separates by axis, so every covariance here has zero
correlation between x and y and equal variances on both.

The ETH/UCY protocol
--------------------
Observe 8 frames (3.2 s), predict 12 (4.8 s), over every person-window of 20 consecutive
frames (sliding by one frame, :meth:`Tracks.windows <ellipse_planner.tracks.Tracks.windows>`);
ADE is the mean displacement over the 12 predicted frames, FDE the displacement at the last
one [m], averaged over windows; the filter's noise is fitted on the other scenes (leave one
scene out, :func:`leave_one_scene_out`).  The literature's constant-velocity baseline averages
about 0.39 / 0.83 m over ETH, Hotel, Univ, Zara1 and Zara2 (Schöller, Aravantinos, Lay, Knoll,
"What the Constant Velocity Model Can Teach Us About Pedestrian Motion Prediction", IEEE RA-L
2020, as corrected in the README of cschoeller/constant_velocity_pedestrian_motion).  "Univ"
there is ``students001`` plus ``students003``; only ``students001`` ships here, so the
``students001`` row is not the literature's Univ.  Their evaluation code (``evaluate.py``,
``dataset_utils.py`` of that repository) also scores shorter windows, from 10 frames on, with
the missing future masked; this protocol takes whole 20-frame windows only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy import optimize, special

from .checks import check_count, nonneg_number, pair, positive, real_array
from .scenario_model import Obstacle, Table
from .tracks import DT, SCENES, Tracks, load_tracks
from .uncertainty import Tabulated

__all__ = [
    "BODY_SEMI_AXES",
    "STILL_SPEED",
    "V_PRIOR",
    "Calibration",
    "FilterState",
    "NoiseFit",
    "Prediction",
    "PredictionScore",
    "SceneScore",
    "ade_fde",
    "calibration",
    "fit_noise",
    "fit_track",
    "inflated_semi_axes",
    "leave_one_scene_out",
    "predict",
    "predicted_obstacle",
    "process_noise",
    "transition",
]

#: Semi-axes [m] of a person's body ellipse: (across the shoulders, front to back).  Half a
#: shoulder breadth of 0.50 m and half a chest depth of 0.30 m, a large adult's: the walkers
#: filmed by Singh et al. ("Human Ellipse of Indian Pedestrians", Transportation Research
#: Procedia 15, 2016) measured 0.42-0.68 m across the shoulders and 0.26-0.52 m deep with
#: their bags.  Fruin's design "body ellipse" (Pedestrian Planning and Design, 1971), 24 x 18
#: in (0.61 x 0.46 m), is larger: it adds clothing and a buffer of personal space; pass
#: ``body=(0.305, 0.23)`` for it.
BODY_SEMI_AXES = (0.25, 0.15)
#: [m/s] Below this predicted speed a person counts as standing, and the heading as unknown
#: (Theta = pi/2): about a sixth of a walking pace (1.3 m/s), above the annotations' jitter.
STILL_SPEED = 0.2
#: [m/s] Prior standard deviation of each velocity component of a person seen once.
V_PRIOR = 2.0


class FilterState(NamedTuple):
    """The filter's Gaussian at time ``t``: ``mean, cov, t, q, r = state``.

    ``mean`` has shape ``(..., 4)``: ``x, y`` [m], ``vx, vy`` [m/s], one row per track of
    a batch; ``cov`` [SI units squared] has shape ``(4, 4)`` and is shared by the batch (a
    Kalman filter's covariance does not depend on the measured values).  ``t`` [s], on the
    recording's clock, is the time of the state: the last observation used.  ``q``
    [m^2/s^4] and ``r`` [m^2] are the noise the filter ran with (:func:`predict` carries
    ``q`` on).
    """

    mean: np.ndarray
    cov: np.ndarray
    t: float
    q: float
    r: float


class Prediction(NamedTuple):
    """A prediction at look-aheads ``tau`` (``n`` of them) from a :class:`FilterState`."""

    t: np.ndarray  # (n,) [s] absolute times: state.t + tau
    mean: np.ndarray  # (..., n, 2) [m] mean positions
    cov: np.ndarray  # (n, 2, 2) [m^2] position covariances
    velocity: np.ndarray  # (..., n, 2) [m/s] mean velocities
    velocity_cov: np.ndarray  # (n, 2, 2) [m^2/s^2]


def transition(tau):
    """The constant-velocity transition ``F(tau)`` over look-aheads ``tau`` [s]: shape
    ``tau.shape + (4, 4)``, ``[[I, tau I], [0, I]]``."""
    tau = real_array("tau", tau)
    f = np.broadcast_to(np.eye(4), tau.shape + (4, 4)).copy()
    f[..., 0, 2] = f[..., 1, 3] = tau
    return f


def process_noise(tau, q, dt=DT):
    """Process noise ``Q(tau)`` [SI units squared] accumulated over look-aheads ``tau`` [s]
    (module docstring): shape ``tau.shape + (4, 4)``.

    With ``tau = n dt + s``, ``0 <= s < dt`` (``n`` counted with a tolerance of 1e-9 steps,
    so that ``1.2 / 0.4`` is 3 steps), per axis::

        Q_pp = q (dt^2 (dt^2 n (4 n^2 - 1) / 12 + dt s n^2 + n s^2) + s^4 / 4)
        Q_pv = q (dt^2 (dt n^2 / 2 + n s) + s^3 / 2)
        Q_vv = q (n dt^2 + s^2)

    the sums over the steps of ``g g^T q`` with ``g = (dt (m dt + s), dt)``, ``m = 1/2,
    3/2, ...``, and the part step's ``(s^2/2, s)``.  At ``tau = dt`` it is filterpy's
    ``Q_discrete_white_noise(2, dt, q, block_size=2, order_by_dim=False)``.

    Parameters
    ----------
    tau : array_like
        Look-aheads [s], finite and >= 0.
    q : float
        Acceleration variance per step [m^2/s^4], >= 0.
    dt : float
        The step [s], > 0.
    """
    tau = _lookaheads(tau)
    q = nonneg_number("q", q)
    dt = positive("dt", dt)
    n = np.floor(tau / dt + 1e-9)
    s = np.maximum(tau - n * dt, 0.0)
    pp = q * (dt**2 * (dt**2 * n * (4 * n**2 - 1) / 12 + dt * s * n**2 + n * s**2) + s**4 / 4)
    pv = q * (dt**2 * (dt * n**2 / 2 + n * s) + s**3 / 2)
    vv = q * (n * dt**2 + s**2)
    out = np.zeros(tau.shape + (4, 4))
    for i in (0, 1):
        out[..., i, i] = pp
        out[..., i, i + 2] = out[..., i + 2, i] = pv
        out[..., i + 2, i + 2] = vv
    return out


def _lookaheads(tau):
    tau = real_array("lookahead", tau)
    if not np.isfinite(tau).all() or (tau < 0).any():
        raise ValueError(f"lookahead must be finite and >= 0 [s] (got {tau!r})")
    return tau


def _noise(q, r):
    return nonneg_number("q", q), positive("r", r)


def fit_track(times, xy, t_now, *, q, r, window=None, v_prior=V_PRIOR):
    """The filter's state after a person's observations up to ``t_now``.

    Parameters
    ----------
    times : array_like, shape (n,)
        Observation times [s], strictly increasing.
    xy : array_like, shape (..., n, 2)
        Observed positions [m]; leading axes are a batch of tracks observed at the same
        times (e.g. the protocol's windows), filtered at once.
    t_now : float
        The present [s]: observations after it are not used.
    q : float
        Acceleration variance per 0.4 s step [m^2/s^4], >= 0.
    r : float
        Position measurement variance [m^2] on each axis, > 0.
    window : int, optional
        Use only the last ``window`` observations up to ``t_now`` (all when None).
    v_prior : float
        Prior standard deviation [m/s] of each velocity component when only one observation
        is used.

    Returns
    -------
    FilterState
        ``mean`` shaped ``(..., 4)``, ``cov`` ``(4, 4)``, ``q``, ``r``, and ``t`` the time of
        the last observation used (``<= t_now``): the state is not moved on to ``t_now``, so
        that the 0.4 s steps of the process noise stay on the observations' clock and a
        prediction for a given time does not depend on when it is asked for (look ahead by
        ``t - state.t``, as :func:`predicted_obstacle` does).

    Notes
    -----
    The first two observations initialise the state by two-point differencing (module
    docstring); each later one is a predict and an update with the Joseph-form covariance
    update (as filterpy's ``KalmanFilter.update``).
    """
    q, r = _noise(q, r)
    v_prior = positive("v_prior", v_prior)
    times = real_array("times", times)
    xy = real_array("xy", xy)
    t_now = float(real_array("t_now", t_now))
    if times.ndim != 1 or xy.ndim < 2 or xy.shape[-2:] != (times.size, 2):
        raise ValueError(f"xy must have shape (..., {times.size}, 2) for {times.size} times "
                         f"(got {xy.shape})")
    if not (np.isfinite(times).all() and np.isfinite(xy).all() and math.isfinite(t_now)):
        raise ValueError("times, xy and t_now must be finite")
    if np.any(np.diff(times) <= 0):
        raise ValueError("times must increase strictly")
    use = np.flatnonzero(times <= t_now)
    if use.size == 0:
        raise ValueError(f"no observation at or before t_now = {t_now!r} s (the first is at "
                         f"{times[0]!r} s)" if times.size else "no observations")
    if window is not None:
        use = use[-check_count("window", window):]
    times, z = times[use], xy[..., use, :]
    eye2 = np.eye(2)
    if times.size == 1:
        mean = np.concatenate([z[..., 0, :], np.zeros_like(z[..., 0, :])], axis=-1)
        cov = np.diag([r, r, v_prior**2, v_prior**2])
    else:
        gap = times[1] - times[0]
        qg = process_noise(gap, q)
        # the process noise of the gap as it reaches back to the first position
        g = qg[0, 0] - 2 * gap * qg[0, 2] + gap**2 * qg[2, 2]
        mean = np.concatenate([z[..., 1, :], (z[..., 1, :] - z[..., 0, :]) / gap], axis=-1)
        cov = np.block([[r * eye2, r / gap * eye2],
                        [r / gap * eye2, (2 * r + g) / gap**2 * eye2]])
    for i in range(2, times.size):
        mean, cov = _predict_step(mean, cov, times[i] - times[i - 1], q)
        mean, cov = _update(mean, cov, z[..., i, :], r)
    return FilterState(mean, cov, float(times[-1]), q, r)


def _predict_step(mean, cov, tau, q):
    f = transition(tau)
    return mean @ f.T, f @ cov @ f.T + process_noise(tau, q)


def _update(mean, cov, z, r):
    """Kalman update with position measurements ``z`` (..., 2), Joseph form."""
    s = cov[:2, :2] + r * np.eye(2)
    gain = np.linalg.solve(s, cov[:2, :]).T  # P H^T S^-1 (S and P symmetric)
    mean = mean + (z - mean[..., :2]) @ gain.T
    i_kh = np.eye(4)
    i_kh[:, :2] -= gain
    cov = i_kh @ cov @ i_kh.T + r * gain @ gain.T
    return mean, cov


def predict(state, lookahead):
    """Mean positions, covariances and velocities at look-aheads from a filter state.

    The closed form of the constant-velocity model: ``mean(tau) = F(tau) mean``,
    ``cov(tau) = F(tau) cov F(tau)^T + Q(tau)`` (:func:`process_noise`).

    Parameters
    ----------
    state : FilterState
        From :func:`fit_track`.
    lookahead : array_like, shape (n,)
        Look-aheads [s] from ``state.t``, finite and >= 0 (a scalar is one look-ahead).

    Returns
    -------
    Prediction
        ``t`` (n,) absolute times [s], ``mean`` (..., n, 2) [m], ``cov`` (n, 2, 2) [m^2],
        ``velocity`` (..., n, 2) [m/s], ``velocity_cov`` (n, 2, 2) [m^2/s^2].
    """
    mean, cov, t, q, _ = state
    tau = np.atleast_1d(_lookaheads(lookahead))
    if tau.ndim != 1:
        raise ValueError(f"lookahead must be 1-d (got shape {tau.shape})")
    f = transition(tau)  # (n, 4, 4)
    full = f @ cov @ np.swapaxes(f, -1, -2) + process_noise(tau, q)
    moved = np.einsum("nij,...j->...ni", f, mean)
    return Prediction(t + tau, moved[..., :2], full[:, :2, :2], moved[..., 2:],
                      full[:, 2:, 2:])


# --- the ETH/UCY protocol ----------------------------------------------------------------

OBSERVED = 8  # frames observed (3.2 s) in the ETH/UCY protocol
PREDICTED = 12  # frames predicted (4.8 s)


def _windows(tracks, obs, pred):
    """``(observed (W, obs, 2), future (W, pred, 2))`` of every person-window of a scene or
    of several."""
    if isinstance(tracks, Tracks):
        tracks = (tracks,)
    obs, pred = check_count("obs", obs, 2), check_count("pred", pred)
    parts = []
    for tr in tracks:
        if not isinstance(tr, Tracks):
            raise TypeError(f"tracks must be Tracks (load_tracks) or a sequence of them "
                            f"(got {type(tr).__name__})")
        parts.append(tr.windows(obs + pred)[2])
    xy = np.concatenate(parts) if parts else np.empty((0, obs + pred, 2))
    return xy[:, :obs], xy[:, obs:]


def _gain(obs, pred, q, r):
    """The protocol's prediction as a map: ``(gain (obs, pred), cov (pred, 2, 2))``, with
    ``cov`` the covariance of a *measured* future position, ``Prediction.cov + r I``.

    The filter's mean is linear in the observations, the same map for every window observed
    at the same times and on both axes: the predicted x at frame p is ``sum_o gain[o, p]
    x_o``.  It is found once, by filtering unit inputs."""
    times = DT * np.arange(obs)
    basis = np.zeros((obs, obs, 2))
    basis[np.arange(obs), np.arange(obs), 0] = 1.0  # input i observes x = 1 at frame i only
    p = predict(fit_track(times, basis, times[-1], q=q, r=r), DT * np.arange(1, pred + 1))
    return p.mean[..., 0], p.cov + r * np.eye(2)


def _forecast(observed, pred, q, r):
    """The protocol's prediction of windows: ``(mean (W, pred, 2), cov (pred, 2, 2))``."""
    gain, cov = _gain(observed.shape[1], pred, q, r)
    return np.einsum("op,woc->wpc", gain, observed), cov


class PredictionScore(NamedTuple):
    """ADE and FDE [m] over ``windows`` person-windows."""

    ade: float
    fde: float
    windows: int


def ade_fde(tracks, *, q=None, r=None, obs=OBSERVED, pred=PREDICTED, model="kalman"):
    """Average and final displacement errors of a prediction, the ETH/UCY protocol.

    Observe ``obs`` frames (8, 3.2 s) and predict ``pred`` (12, 4.8 s) of every window of
    ``obs + pred`` consecutive frames of a person (module docstring).  ADE is the mean over
    windows of the mean displacement over the predicted frames, FDE the mean displacement at
    the last one, both in metres.

    Parameters
    ----------
    tracks : Tracks or sequence of Tracks
        The scene(s) scored.
    q, r : float
        The filter's noise (:func:`fit_track`); required for ``model="kalman"``.
    obs, pred : int
        Frames observed (>= 2) and predicted (>= 1).
    model : {"kalman", "last-step"}
        ``"kalman"``: this module's filter.  ``"last-step"``: the literature's plain
        constant-velocity model (Schöller et al. 2020), which carries the last observed step
        on (velocity from the last two observed positions), for comparison.

    Returns
    -------
    PredictionScore
        ``ade``, ``fde`` [m] and the number of windows (NaN errors for none).

    Notes
    -----
    The literature's plain constant-velocity figures average 0.39 / 0.83 m over ETH, Hotel,
    Univ, Zara1 and Zara2; "Univ" is ``students001`` + ``students003`` and only
    ``students001`` is here.
    """
    observed, future = _windows(tracks, obs, pred)
    if not len(future):
        return PredictionScore(math.nan, math.nan, 0)
    if model == "kalman":
        if q is None or r is None:
            raise ValueError("ade_fde: model='kalman' needs q and r (fit_noise)")
        mean = _forecast(observed, future.shape[1], q, r)[0]
    elif model == "last-step":
        step = observed[:, -1] - observed[:, -2]
        mean = observed[:, -1, None] + np.arange(1, future.shape[1] + 1)[:, None] * step[:, None]
    else:
        raise ValueError(f"model must be 'kalman' or 'last-step' (got {model!r})")
    err = np.linalg.norm(mean - future, axis=-1)
    return PredictionScore(float(err.mean()), float(err[:, -1].mean()), len(future))


class NoiseFit(NamedTuple):
    """The fitted noise: ``q`` [m^2/s^4], ``r`` [m^2], the mean negative log-likelihood
    ``nll`` of a future position (per window and predicted frame; 2-d Gaussian), and the
    number of windows it was fitted on."""

    q: float
    r: float
    nll: float
    windows: int


def _moments(observed, future):
    """``(S, W)``: the second moments ``S[i, j] = sum over windows and axes of u_i u_j`` of
    the windows' positions ``u`` (observed then future, relative to the last observed one)
    and the number of windows; enough for every squared error of a linear prediction."""
    u = np.concatenate([observed, future], axis=1) - observed[:, -1:, :]
    return np.einsum("wic,wjc->ij", u, u), len(u)


def _nll(moments, obs, q, r):
    """Mean negative log-likelihood of the future positions (a 2-d Gaussian each) from the
    moments: the squared error at predicted frame p is ``S_ff - 2 g^T S_of + g^T S_oo g``
    with the gain column g (which sums to 1, so relative positions predict the same)."""
    s, w = moments
    pred = s.shape[0] - obs
    gain, cov = _gain(obs, pred, q, r)
    s_oo, s_of = s[:obs, :obs], s[:obs, obs:]
    sse = (np.diagonal(s)[obs:] - 2 * np.sum(gain * s_of, axis=0)
           + np.einsum("op,oq,qp->p", gain, s_oo, gain))  # (pred,) over windows and axes
    # x and y are uncorrelated with equal variance (module docstring): cov = var * I
    var = cov[:, 0, 0]
    return float(np.sum(sse / (2 * var) + w * np.log(2 * np.pi * var)) / (w * pred))


def fit_noise(tracks, *, obs=OBSERVED, pred=PREDICTED, r=None):
    """Choose the filter's noise by maximum likelihood of the predicted positions.

    Minimises the mean negative log-likelihood of every window's ``pred`` future positions
    (as annotated) under the filter's predictive Gaussians of a measured position, covariance
    ``Prediction.cov + r I``, after ``obs`` observed frames: a proper scoring rule for each
    look-ahead, so the fitted spread matches the errors' on average.  A grid
    over ``log10 q`` in [-4, 2] and ``log10 r`` in [-6, 0] (13 x 13, ties to the first)
    starts Nelder-Mead in those bounds, run to 1e-6 in ``log10`` and 1e-10 in the mean.

    Parameters
    ----------
    tracks : Tracks or sequence of Tracks
        The training scenes (leave one out: all but the test scene).
    obs, pred : int
        The protocol's frames observed and predicted.
    r : float, optional
        Keep the measurement variance [m^2] at this value and fit ``q`` alone.

    Returns
    -------
    NoiseFit
    """
    observed, future = _windows(tracks, obs, pred)
    if not len(future):
        raise ValueError(f"fit_noise: no window of {obs + pred} consecutive frames")
    fixed_r = None if r is None else positive("r", r)
    moments = _moments(observed, future)

    def objective(logs):
        lq, lr = (logs[0], math.log10(fixed_r)) if fixed_r else logs
        return _nll(moments, obs, 10.0**lq, 10.0**lr)

    lq_grid = np.linspace(-4.0, 2.0, 13)
    lr_grid = np.linspace(-6.0, 0.0, 13) if fixed_r is None else np.array([0.0])
    scores = np.array([[objective([lq, lr]) for lr in lr_grid] for lq in lq_grid])
    i, j = np.unravel_index(np.argmin(scores), scores.shape)
    start = [lq_grid[i]] + ([lr_grid[j]] if fixed_r is None else [])
    bounds = [(-4.0, 2.0)] + ([(-6.0, 0.0)] if fixed_r is None else [])
    res = optimize.minimize(objective, start, method="Nelder-Mead", bounds=bounds,
                            options={"xatol": 1e-6, "fatol": 1e-10, "maxiter": 4000})
    q = 10.0 ** res.x[0]
    r = fixed_r if fixed_r else 10.0 ** res.x[1]
    return NoiseFit(float(q), float(r), float(res.fun), len(future))


class Calibration(NamedTuple):
    """Coverage of the predicted boxes per look-ahead."""

    lookahead: np.ndarray  # (m,) [s]
    coverage: np.ndarray  # (m,) share of true positions inside mean +- z sigma (both axes)
    nominal: float  # the box's probability under the predicted Gaussian, (2 Phi(z) - 1)^2
    z: float
    windows: int


def calibration(tracks, z, *, q, r, lookaheads=None, obs=OBSERVED, pred=PREDICTED):
    """The share of true future positions inside the predicted box, per look-ahead.

    The box is ``mean +- z sigma_x`` by ``mean +- z sigma_y`` around the predicted mean,
    ``sigma^2`` the variances of a measured position, ``Prediction.cov + r I`` (the
    annotations are measurements): the ``h = z sigma_x``, ``k = z sigma_y`` of
    :func:`predicted_obstacle`.  Its nominal
    probability is the exact probability of the rectangle under the predicted Gaussian:
    the filter's x and y are uncorrelated (module docstring), so it is ``(2 Phi(z) - 1)^2``
    (0.911 for z = 2, 0.95 for z = 2.236).

    Parameters
    ----------
    tracks : Tracks or sequence of Tracks
    z : float
        The box's half-width in standard deviations, > 0.
    q, r : float
        The filter's noise.
    lookaheads : array_like, optional
        Look-aheads [s], multiples of 0.4 s from 0.4 s to ``pred`` frames; default every
        predicted frame, 0.4, 0.8, ..., 4.8 s.
    obs, pred : int
        The protocol's frames observed and predicted (its windows of ``obs + pred``).

    Returns
    -------
    Calibration
        ``lookahead``, ``coverage`` per look-ahead, ``nominal``, ``z``, ``windows``.
    """
    z = positive("z", z)
    observed, future = _windows(tracks, obs, pred)
    steps = np.arange(1, pred + 1) if lookaheads is None else _steps(lookaheads, pred)
    mean, cov = _forecast(observed, pred, q, r)
    sigma = np.sqrt(np.diagonal(cov, axis1=-2, axis2=-1))  # (pred, 2)
    inside = np.all(np.abs(future - mean) <= z * sigma, axis=-1)[:, steps - 1]
    coverage = inside.mean(axis=0) if len(future) else np.full(steps.size, np.nan)
    nominal = float(special.erf(z / math.sqrt(2.0)) ** 2)
    return Calibration(steps * DT, coverage, nominal, z, len(future))


def _steps(lookaheads, pred):
    tau = np.atleast_1d(_lookaheads(lookaheads))
    steps = np.round(tau / DT).astype(int)
    if (tau.ndim != 1 or (steps < 1).any() or (steps > pred).any()
            or not np.allclose(steps * DT, tau, atol=1e-9)):
        raise ValueError(f"lookaheads must be multiples of {DT:g} s from {DT:g} s to "
                         f"{pred * DT:g} s (got {lookaheads!r})")
    return steps


class SceneScore(NamedTuple):
    """One scene's test with noise fitted on the other scenes (:func:`leave_one_scene_out`)."""

    scene: str
    noise: NoiseFit  # fitted on the other scenes
    kalman: PredictionScore  # this module's filter with that noise
    last_step: PredictionScore  # the literature's plain constant-velocity model
    calibration: Calibration


def leave_one_scene_out(scenes=tuple(SCENES), *, z=2.0, obs=OBSERVED, pred=PREDICTED):
    """ADE/FDE and calibration of each scene, with the noise fitted on the others.

    Parameters
    ----------
    scenes : sequence of str or Tracks
        Scene names (:data:`~ellipse_planner.tracks.SCENES`, the default is all five) or
        loaded tracks; at least two.
    z : float
        The calibration box's half-width in standard deviations.
    obs, pred : int
        The protocol's frames observed and predicted.

    Returns
    -------
    list of SceneScore
        One per scene, in the order given.
    """
    loaded = [s if isinstance(s, Tracks) else load_tracks(s) for s in scenes]
    if len(loaded) < 2:
        raise ValueError("leave_one_scene_out needs at least two scenes")
    out = []
    for i, test in enumerate(loaded):
        noise = fit_noise(loaded[:i] + loaded[i + 1:], obs=obs, pred=pred)
        out.append(SceneScore(
            test.name, noise,
            ade_fde(test, q=noise.q, r=noise.r, obs=obs, pred=pred),
            ade_fde(test, obs=obs, pred=pred, model="last-step"),
            calibration(test, z, q=noise.q, r=noise.r, obs=obs, pred=pred)))
    return out


# --- the obstacle ------------------------------------------------------------------------


def inflated_semi_axes(a, b, radius):
    """Semi-axes of an ellipse that contains the ellipse ``(a, b)`` grown by a disc of
    ``radius`` (the Minkowski sum: every point within ``radius`` of the ellipse).

    Growing both semi-axes by ``radius`` is *not* enough: that ellipse lies inside the
    Minkowski sum, touching it only at the four vertices (its support function
    ``sqrt((a+r)^2 c^2 + (b+r)^2 s^2)`` is at most ``sqrt(a^2 c^2 + b^2 s^2) + r`` by the
    triangle inequality, strictly between the axes when ``a != b``).  Instead, with ``rho =
    sqrt(a b)``, the semi-axes

        a' = sqrt(a^2 (1 + r/rho) + r rho + r^2),  b' = sqrt(b^2 (1 + r/rho) + r rho + r^2)

    contain it: for a unit direction with ``m = a^2 c^2 + b^2 s^2``, ``2 sqrt(m) <= m/rho +
    rho``, so ``(sqrt(m) + r)^2 <= a'^2 c^2 + b'^2 s^2``, i.e. the support function of the
    Minkowski sum is at most the new ellipse's.  Equality holds where ``m = rho^2``; for a
    circle (``a = b``) this is ``a + r`` exactly, and for 0.25, 0.15 m grown by 0.3 m it is
    0.5545, 0.4533 m instead of 0.55, 0.45.

    Parameters
    ----------
    a, b : float
        Semi-axes [m], >= 0.
    radius : float
        The disc's radius [m], >= 0 (the robot's).

    Returns
    -------
    (float, float)
    """
    a, b = nonneg_number("a", a), nonneg_number("b", b)
    r = nonneg_number("robot_radius", radius)
    if r == 0 or a == b:
        return a + r, b + r
    rho = math.sqrt(a * b) or max(a, b)
    grow = 1 + r / rho
    return (math.sqrt(a * a * grow + r * rho + r * r),
            math.sqrt(b * b * grow + r * rho + r * r))


def predicted_obstacle(state, horizon, *, z, t_now=None, name="person", robot_radius=0.0,
                       body=BODY_SEMI_AXES, step=0.1, still_speed=STILL_SPEED):
    """A predicted person as the project's obstacle: a body ellipse on the mean path, with
    bounds that grow with the look-ahead.

    * Shape: ``body = (a, b)``, across the shoulders and front to back
      (:data:`BODY_SEMI_AXES`), grown by ``robot_radius`` conservatively
      (:func:`inflated_semi_axes`), so that the robot may be planned as a point.
    * Motion: the predicted mean, ``x(t)``, ``y(t)`` :class:`~ellipse_planner.scenario.Table`
      trajectories from ``t_now`` to ``t_now + horizon`` on the recording's clock (held
      outside), and ``theta = heading + pi/2`` so that ``a`` lies across the heading (the
      predicted velocity's direction).
    * Uncertainty: a :class:`~ellipse_planner.uncertainty.Tabulated` model with ``h(t) = z
      sigma_x(t)``, ``k(t) = z sigma_y(t)``, ``sigma^2`` the predicted position variance plus
      ``state.r`` (the box that :func:`calibration` scores) and ``Theta(t) =
      asin(z sigma_v(t) / speed)``, the largest angle between the mean velocity and a velocity
      within ``z sigma_v`` of it (``sigma_v^2`` the velocity covariance's largest eigenvalue):
      the heading's spread.  When that disc of velocities reaches zero (``z sigma_v >=
      speed``), or the speed is below ``still_speed``, the heading is unknown and ``Theta =
      pi/2``, every orientation (the box handles it).

    The bounds are tabulated every ``step`` seconds, each sample holding the larger of its
    own value and the next sample's, so that for bounds that grow with the look-ahead (the
    constant-velocity model's do) the linear interpolation bounds them from above at every
    time in between.  After ``t_now + horizon`` they are held, not grown: plan within the
    horizon.

    Parameters
    ----------
    state : FilterState
        One person's state (``mean`` of shape (4,)), from :func:`fit_track`.
    horizon : float
        Time covered from ``t_now`` [s], > 0.
    z : float
        Bounds in standard deviations, > 0.
    t_now : float, optional
        The present [s] on the recording's clock, ``>= state.t`` (default ``state.t``, the
        last observation's time).
    name : str
        The obstacle's name.
    robot_radius : float
        [m], >= 0.
    body : (float, float)
        The body ellipse's semi-axes [m].
    step : float
        Tabulation step [s], > 0.
    still_speed : float
        [m/s] Speeds below it count as standing (:data:`STILL_SPEED`), >= 0.

    Returns
    -------
    Obstacle
    """
    mean = np.asarray(state.mean, dtype=float)
    if mean.shape != (4,):
        raise ValueError(f"predicted_obstacle needs one person's state (mean of shape (4,), "
                         f"got {mean.shape})")
    horizon, z, step = positive("horizon", horizon), positive("z", z), positive("step", step)
    still_speed = nonneg_number("still_speed", still_speed)
    body = pair("body", body, "two semi-axes (a, b) [m]")
    a, b = inflated_semi_axes(*body, robot_radius)
    start = state.t if t_now is None else float(real_array("t_now", t_now))
    if not start >= state.t:
        raise ValueError(f"t_now must be >= the state's time {state.t!r} s (got {t_now!r})")
    tau = np.linspace(0.0, horizon, max(2, math.ceil(horizon / step - 1e-9) + 1))
    p = predict(state, start - state.t + tau)
    sigma = np.sqrt(np.diagonal(p.cov, axis1=-2, axis2=-1) + state.r)  # (n, 2) [m]
    v = p.velocity[0]
    speed = float(np.hypot(*v))
    sigma_v = np.sqrt(np.linalg.eigvalsh(p.velocity_cov)[:, -1])  # [m/s]
    if speed < still_speed:
        theta_bound = np.full(tau.size, np.pi / 2)
    else:
        theta_bound = np.arcsin(np.minimum(z * sigma_v / speed, 1.0))
    heading = math.atan2(v[1], v[0]) if speed > 0 else 0.0
    theta = math.remainder(heading + math.pi / 2, 2 * math.pi)

    def ahead(values):  # each sample at least the next one's value
        return np.maximum(values, np.append(values[1:], values[-1]))

    t = p.t
    uncertainty = Tabulated(t=t, h=ahead(z * sigma[:, 0]), k=ahead(z * sigma[:, 1]),
                            theta_bound=ahead(theta_bound))
    return Obstacle(name, a, b, Table(t, p.mean[:, 0]), Table(t, p.mean[:, 1]),
                    Table(t, np.full(tau.size, theta)), uncertainty=uncertainty)
