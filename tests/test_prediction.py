"""The constant-velocity Kalman filter, the ETH/UCY protocol and the predicted obstacle
(issue 22, item 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from ellipse_planner import prediction as P
from ellipse_planner.scenario import Obstacle, Scenario
from ellipse_planner.tracks import DT, SCENES, Tracks, load_tracks
from ellipse_planner.uncertainty import Tabulated

Q, R = 0.5, 0.01  # [m^2/s^4], [m^2] the synthetic tracks' noise


def synthetic(rng, people, frames, q=Q, r=R, gap=None):
    """Tracks drawn from the filter's own model: acceleration constant over each 0.4 s step
    with variance q per axis, positions measured with variance r."""
    rng = np.random.default_rng(rng)
    p = rng.uniform(-5.0, 5.0, (people, 2))
    v = rng.normal(0.0, 1.0, (people, 2))
    xy = np.empty((people, frames, 2))
    for k in range(frames):
        xy[:, k] = p
        a = rng.normal(0.0, math.sqrt(q), (people, 2))
        p, v = p + v * DT + a * DT**2 / 2, v + a * DT
    z = xy + rng.normal(0.0, math.sqrt(r), xy.shape)
    frame = np.tile(10 * np.arange(frames), people)
    pid = np.repeat(np.arange(people), frames)
    return Tracks("synthetic", "", frame, pid, z.reshape(-1, 2))


def textbook_filter(times, z, q, r):
    """A plain Kalman filter, written out as in a textbook (F, Q per step, H, R; the standard
    covariance update), started by two-point differencing; returns the state after each
    observation from the second on."""
    dt = times[1] - times[0]
    eye2 = np.eye(2)
    x = np.concatenate([z[1], (z[1] - z[0]) / dt])
    v_var = (2 * r + q * dt**4 / 4) / dt**2  # the step's noise reaches back to z[0]
    p = np.block([[r * eye2, r / dt * eye2], [r / dt * eye2, v_var * eye2]])
    h = np.hstack([eye2, np.zeros((2, 2))])
    out = [(x.copy(), p.copy())]
    for k in range(2, len(times)):
        step = times[k] - times[k - 1]
        f = np.block([[eye2, step * eye2], [np.zeros((2, 2)), eye2]])
        g = np.vstack([step**2 / 2 * eye2, step * eye2])
        x, p = f @ x, f @ p @ f.T + q * g @ g.T
        s = h @ p @ h.T + r * eye2
        k_gain = p @ h.T @ np.linalg.inv(s)
        x = x + k_gain @ (z[k] - h @ x)
        p = (np.eye(4) - k_gain @ h) @ p
        out.append((x.copy(), p.copy()))
    return out


@pytest.fixture(scope="module")
def walk():
    """One noisy walker of 15 frames."""
    tracks = synthetic(3, 1, 15)
    return tracks.people[0]


# --- the model ---------------------------------------------------------------------------


def test_process_noise_of_one_step_is_the_discrete_white_noise_acceleration():
    g = np.vstack([DT**2 / 2 * np.eye(2), DT * np.eye(2)])
    np.testing.assert_allclose(P.process_noise(DT, 0.7), 0.7 * g @ g.T, rtol=1e-14, atol=0)


def test_process_noise_matches_filterpy():
    common = pytest.importorskip("filterpy.common")
    for q in (0.05, 0.7):
        ref = common.Q_discrete_white_noise(dim=2, dt=DT, var=q, block_size=2,
                                            order_by_dim=False)
        np.testing.assert_allclose(P.process_noise(DT, q), ref, rtol=1e-14, atol=0)


def test_process_noise_over_n_steps_is_n_filter_steps_and_grows_in_between():
    q, f1, q1 = 0.3, P.transition(DT), P.process_noise(DT, 0.3)
    acc = np.zeros((4, 4))
    for n in range(1, 13):
        acc = f1 @ acc @ f1.T + q1  # brute force: n predict steps from zero covariance
        np.testing.assert_allclose(P.process_noise(n * DT, q), acc, rtol=1e-12, atol=1e-15)
    tau = np.linspace(0.0, 4.8, 481)
    qs = P.process_noise(tau, q)
    assert np.all(np.diff(qs[:, 0, 0]) > 0) and np.all(np.diff(qs[:, 2, 2]) > 0)
    # continuous at the step boundaries: the part step reaches the whole step
    np.testing.assert_allclose(P.process_noise(DT * (1 - 1e-9), q), q1, rtol=1e-7)
    for i in range(len(tau)):  # every accumulated noise is a covariance
        assert np.linalg.eigvalsh(qs[i]).min() >= -1e-15


def test_fit_track_matches_a_textbook_filter_step_by_step(walk):
    times, z = walk.times, walk.xy
    for k, (x, p) in enumerate(textbook_filter(times, z, Q, R), start=1):
        state = P.fit_track(times, z, times[k], q=Q, r=R)
        np.testing.assert_allclose(state.mean, x, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(state.cov, p, rtol=1e-9, atol=1e-14)
        assert state.t == times[k] and (state.q, state.r) == (Q, R)


def test_fit_track_matches_filterpy_step_by_step(walk):
    kalman = pytest.importorskip("filterpy.kalman")
    common = pytest.importorskip("filterpy.common")
    times, z = walk.times, walk.xy
    kf = kalman.KalmanFilter(dim_x=4, dim_z=2)
    kf.F = P.transition(DT)
    kf.Q = common.Q_discrete_white_noise(dim=2, dt=DT, var=Q, block_size=2,
                                         order_by_dim=False)
    kf.H = np.hstack([np.eye(2), np.zeros((2, 2))])
    kf.R = R * np.eye(2)
    start = P.fit_track(times, z, times[1], q=Q, r=R)  # the two-point start
    kf.x, kf.P = start.mean.copy(), start.cov.copy()
    for k in range(2, times.size):
        kf.predict()
        kf.update(z[k])
        state = P.fit_track(times, z, times[k], q=Q, r=R)
        np.testing.assert_allclose(state.mean, kf.x, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(state.cov, kf.P, rtol=1e-9, atol=1e-14)
    # and the look-ahead: k predict steps of filterpy are the closed form at k * 0.4 s
    final = P.fit_track(times, z, times[-1], q=Q, r=R)
    p = P.predict(final, DT * np.arange(1, 13))
    for k in range(12):
        kf.predict()
        np.testing.assert_allclose(p.mean[k], kf.x[:2], rtol=1e-10)
        np.testing.assert_allclose(p.velocity[k], kf.x[2:], rtol=1e-10)
        np.testing.assert_allclose(p.cov[k], kf.P[:2, :2], rtol=1e-9)
        np.testing.assert_allclose(p.velocity_cov[k], kf.P[2:, 2:], rtol=1e-9)


def test_the_two_point_start_is_the_flat_prior_posterior():
    """Through the information form: a flat prior, the two measurements, and the process
    noise of the step between them give the same Gaussian as the two-point start."""
    q, r = 0.4, 0.02
    z0, z1 = np.array([0.3, -1.0]), np.array([0.9, -0.7])
    state = P.fit_track([0.0, DT], np.stack([z0, z1]), DT, q=q, r=r)
    # one axis: unknowns (p0, v0, a); p1 = p0 + v0 dt + a dt^2/2, v1 = v0 + a dt
    dt = DT
    a_mat = np.array([[1.0, 0, 0], [1.0, dt, dt**2 / 2]])  # z0, z1 from (p0, v0, a)
    info = a_mat.T @ a_mat / r + np.diag([0, 0, 1 / q])
    cov3 = np.linalg.inv(info)
    to_state = np.array([[1.0, dt, dt**2 / 2], [0, 1.0, dt]])  # (p1, v1)
    cov = to_state @ cov3 @ to_state.T
    for axis in (0, 1):
        mean3 = cov3 @ a_mat.T @ np.array([z0[axis], z1[axis]]) / r
        np.testing.assert_allclose(state.mean[[axis, axis + 2]], to_state @ mean3, rtol=1e-12)
        np.testing.assert_allclose(state.cov[np.ix_([axis, axis + 2], [axis, axis + 2])], cov,
                                   rtol=1e-12)


def test_a_batch_is_filtered_like_its_tracks_and_one_observation_has_the_prior(walk):
    tracks = synthetic(5, 6, 10)
    times = tracks.people[0].times
    batch = np.stack([p.xy for p in tracks])
    state = P.fit_track(times, batch, times[-1], q=Q, r=R)
    assert state.mean.shape == (6, 4) and state.cov.shape == (4, 4)
    for i, person in enumerate(tracks):
        one = P.fit_track(person.times, person.xy, times[-1], q=Q, r=R)
        np.testing.assert_allclose(state.mean[i], one.mean, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(state.cov, one.cov, rtol=1e-12)
    first = P.fit_track(walk.times, walk.xy, walk.times[0], q=Q, r=R, v_prior=1.5)
    np.testing.assert_array_equal(first.mean, [*walk.xy[0], 0.0, 0.0])
    np.testing.assert_array_equal(first.cov, np.diag([R, R, 2.25, 2.25]))
    # window: only the last observations count
    last = P.fit_track(walk.times, walk.xy, walk.times[-1], q=Q, r=R, window=5)
    ref = P.fit_track(walk.times[-5:], walk.xy[-5:], walk.times[-1], q=Q, r=R)
    np.testing.assert_array_equal(last.mean, ref.mean)
    # between frames: the state stays at the last observation, on the observations' clock
    mid = P.fit_track(walk.times, walk.xy, walk.times[6] + 0.1, q=Q, r=R)
    at6 = P.fit_track(walk.times, walk.xy, walk.times[6], q=Q, r=R)
    assert mid.t == at6.t == walk.times[6]
    np.testing.assert_array_equal(mid.mean, at6.mean)
    np.testing.assert_array_equal(mid.cov, at6.cov)


def test_a_straight_constant_velocity_track_is_predicted_exactly():
    times = DT * np.arange(8) + 31.2
    v = np.array([1.3, -0.4])
    xy = np.array([2.0, 5.0]) + (times - times[0])[:, None] * v
    for q, r in ((0.5, 0.01), (1e-4, 1e-6), (3.0, 0.2)):
        state = P.fit_track(times, xy, times[-1], q=q, r=r)
        tau = np.linspace(0.0, 6.0, 31)
        p = P.predict(state, tau)
        np.testing.assert_allclose(p.mean, xy[-1] + tau[:, None] * v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(p.velocity, np.broadcast_to(v, (31, 2)), rtol=0, atol=1e-12)
        np.testing.assert_array_equal(p.t, times[-1] + tau)


def test_the_covariance_grows_with_the_look_ahead_and_keeps_x_and_y_apart(walk):
    state = P.fit_track(walk.times, walk.xy, walk.times[-1], q=Q, r=R)
    p = P.predict(state, np.linspace(0.0, 8.0, 401))
    var = p.cov[:, 0, 0]
    assert np.all(np.diff(var) > 0) and np.all(np.diff(p.velocity_cov[:, 0, 0]) > 0)
    assert np.all(np.diff(np.linalg.det(p.cov)) > 0)
    np.testing.assert_array_equal(p.cov[:, 0, 1], 0.0)
    np.testing.assert_array_equal(p.cov[:, 0, 0], p.cov[:, 1, 1])
    for earlier, later in zip(p.cov[:-1], p.cov[1:], strict=True):  # Loewner order
        assert np.linalg.eigvalsh(later - earlier).min() > 0


# --- the protocol ------------------------------------------------------------------------


def test_ade_fde_known_values():
    times = np.arange(20)
    # a straight line at constant speed: no error for either model
    straight = Tracks("line", "", 10 * times, np.zeros(20), np.c_[0.5 * times, 2.0 + 0 * times])
    for score in (P.ade_fde(straight, q=Q, r=R), P.ade_fde(straight, model="last-step")):
        assert score.ade < 1e-12 and score.fde < 1e-12 and score.windows == 1
    # 1 m a frame for 8 frames, then standing still: the errors are 1, 2, ..., 12 m
    x = np.minimum(times, 7).astype(float)
    stop = Tracks("stop", "", 10 * times, np.zeros(20), np.c_[x, np.zeros(20)])
    for score in (P.ade_fde(stop, q=Q, r=R), P.ade_fde(stop, model="last-step")):
        assert score.ade == pytest.approx(6.5, abs=1e-12)
        assert score.fde == pytest.approx(12.0, abs=1e-12)
    # 25 frames: 6 windows; 19 frames: none
    assert P.ade_fde(synthetic(0, 1, 25), q=Q, r=R).windows == 6
    assert P.ade_fde(synthetic(0, 1, 19), q=Q, r=R).windows == 0


def test_the_protocols_fast_path_is_the_filter(walk):
    tracks = synthetic(11, 40, 20)
    obs = np.stack([p.xy[:8] for p in tracks])
    future = np.stack([p.xy[8:] for p in tracks])
    times = DT * np.arange(8)
    p = P.predict(P.fit_track(times, obs, times[-1], q=Q, r=R), DT * np.arange(1, 13))
    err = np.linalg.norm(p.mean - future, axis=-1)
    score = P.ade_fde(tracks, q=Q, r=R)
    assert score.ade == pytest.approx(err.mean(), rel=1e-12)
    assert score.fde == pytest.approx(err[:, -1].mean(), rel=1e-12)


def test_calibration_of_tracks_from_the_model_is_nominal():
    tracks = synthetic(2026, 4000, 20)
    for z in (1.0, 2.0):
        cal = P.calibration(tracks, z, q=Q, r=R)
        nominal = (2 * stats.norm.cdf(z) - 1) ** 2
        assert cal.nominal == pytest.approx(nominal, rel=1e-12)
        np.testing.assert_allclose(cal.lookahead, DT * np.arange(1, 13))
        assert cal.windows == 4000
        # binomial standard error of one look-ahead's share: sqrt(p (1 - p) / 4000) < 0.008
        np.testing.assert_allclose(cal.coverage, nominal, atol=0.03)
    wrong = P.calibration(tracks, 2.0, q=Q / 10, r=R)  # too little process noise: too narrow
    assert np.all(wrong.coverage[3:] < wrong.nominal - 0.1)
    some = P.calibration(tracks, 2.0, q=Q, r=R, lookaheads=[0.4, 4.8])
    np.testing.assert_array_equal(some.coverage, cal.coverage[[0, 11]])
    with pytest.raises(ValueError, match="lookaheads must be multiples of 0.4 s"):
        P.calibration(tracks, 2.0, q=Q, r=R, lookaheads=[0.5])


def test_the_nominal_confidence_is_the_gaussians_probability_of_the_box(walk):
    """Brute force: the bivariate normal's probability of the box, from its CDF."""
    state = P.fit_track(walk.times, walk.xy, walk.times[-1], q=Q, r=R)
    p = P.predict(state, [1.2, 4.8])
    z = 2.0
    nominal = P.calibration(synthetic(0, 1, 20), z, q=Q, r=R).nominal
    for cov in p.cov + R * np.eye(2):
        sx, sy = np.sqrt(np.diag(cov))
        mvn = stats.multivariate_normal(mean=[0.0, 0.0], cov=cov)
        box = (mvn.cdf([z * sx, z * sy]) - mvn.cdf([-z * sx, z * sy])
               - mvn.cdf([z * sx, -z * sy]) + mvn.cdf([-z * sx, -z * sy]))
        assert box == pytest.approx(nominal, abs=1e-5)


def test_fit_noise_recovers_the_models_noise():
    fit = P.fit_noise(synthetic(7, 3000, 20))
    assert fit.q == pytest.approx(Q, rel=0.1) and fit.r == pytest.approx(R, rel=0.15)
    assert fit.windows == 3000
    q_only = P.fit_noise(synthetic(7, 3000, 20), r=R)
    assert q_only.r == R and q_only.q == pytest.approx(Q, rel=0.1)


@pytest.fixture(scope="module")
def real():
    return P.leave_one_scene_out(tuple(SCENES), z=2.0)


def test_leave_one_scene_out_on_the_recorded_scenes(real):
    assert [s.scene for s in real] == list(SCENES)
    windows = {"eth": 364, "hotel": 1197, "zara01": 2356, "zara02": 5910,
               "students001": 14295}
    for s in real:
        others = sum(n for name, n in windows.items() if name != s.scene)
        assert s.noise.windows == others  # fitted on the other four scenes only
        assert s.kalman.windows == s.last_step.windows == windows[s.scene]
        assert 1e-3 < s.noise.q < 10 and 1e-6 < s.noise.r < 0.1
        # the filter stays within 10 % of the literature's plain constant-velocity model
        assert s.kalman.ade == pytest.approx(s.last_step.ade, rel=0.1)
        assert s.kalman.fde == pytest.approx(s.last_step.fde, rel=0.1)
        assert s.calibration.coverage.shape == (12,)
    # the plain constant-velocity model's errors [m] on these files (protocol regression)
    last_step = {s.scene: (round(s.last_step.ade, 3), round(s.last_step.fde, 3)) for s in real}
    assert last_step == {"eth": (1.075, 2.282), "hotel": (0.319, 0.614),
                         "zara01": (0.427, 0.952), "zara02": (0.324, 0.724),
                         "students001": (0.458, 1.022)}


def test_the_crowded_ucy_scenes_are_calibrated_and_eth_is_not(real):
    """What the calibration table says: on the three UCY scenes the z = 2 box holds 86-95 %
    of the annotated positions at every look-ahead (nominal 91.1 %); on ETH, whose people move
    twice as fast, it holds far less."""
    cal = {s.scene: s.calibration for s in real}
    for name in ("zara01", "zara02", "students001"):
        assert np.all(np.abs(cal[name].coverage - cal[name].nominal) < 0.05)
    assert np.all(cal["eth"].coverage < 0.7)


# --- the obstacle ------------------------------------------------------------------------


def test_inflated_semi_axes_contain_the_minkowski_sum_and_the_naive_ones_do_not():
    phi = np.linspace(0.0, 2 * np.pi, 20001)
    for a, b, r in ((0.25, 0.15, 0.3), (0.25, 0.15, 0.05), (1.0, 0.1, 0.5), (0.15, 0.25, 0.3)):
        # the offset curve: boundary points pushed out along the normal by r
        px, py = a * np.cos(phi), b * np.sin(phi)
        nx, ny = b * np.cos(phi), a * np.sin(phi)
        norm = np.hypot(nx, ny)
        ox, oy = px + r * nx / norm, py + r * ny / norm
        ai, bi = P.inflated_semi_axes(a, b, r)
        assert np.max((ox / ai) ** 2 + (oy / bi) ** 2) <= 1 + 1e-12
        assert np.max((ox / (a + r)) ** 2 + (oy / (b + r)) ** 2) > 1 + 1e-3  # a + r is short
        assert ai >= a + r - 1e-15 and bi >= b + r - 1e-15
    # a segment (b = 0): the Minkowski sum is a stadium, its flat sides and round caps
    a, r = 0.4, 0.2
    ai, bi = P.inflated_semi_axes(a, 0.0, r)
    side = np.linspace(-a, a, 101)
    cap = np.linspace(-np.pi / 2, np.pi / 2, 1001)
    sx = np.concatenate([side, a + r * np.cos(cap)])
    sy = np.concatenate([np.full(101, r), r * np.sin(cap)])
    assert np.max((sx / ai) ** 2 + (sy / bi) ** 2) <= 1 + 1e-12
    assert P.inflated_semi_axes(0.2, 0.2, 0.3) == (0.5, 0.5)  # a circle: exact
    assert P.inflated_semi_axes(0.25, 0.15, 0.0) == (0.25, 0.15)
    with pytest.raises(ValueError, match="robot_radius"):
        P.inflated_semi_axes(0.25, 0.15, -0.1)


def test_predicted_obstacle_on_the_recordings_clock(walk):
    state = P.fit_track(walk.times, walk.xy, walk.times[-1], q=Q, r=R)
    z, horizon = 2.0, 4.8
    ob = P.predicted_obstacle(state, horizon, z=z, name="p0", robot_radius=0.3)
    assert isinstance(ob, Obstacle) and isinstance(ob.uncertainty, Tabulated)
    assert (ob.a, ob.b) == P.inflated_semi_axes(*P.BODY_SEMI_AXES, 0.3)
    t_now = walk.times[-1]
    t = t_now + np.linspace(0.0, horizon, 1001)
    p = P.predict(state, t - t_now)
    x, y, theta = ob.nominal(t)
    np.testing.assert_allclose(np.c_[x, y], p.mean, atol=1e-12)
    heading = np.arctan2(state.mean[3], state.mean[2])
    np.testing.assert_allclose(np.cos(2 * (theta - heading - np.pi / 2)), 1.0, atol=1e-12)
    # the bounds hold z sigma (of a measured position) at every time inside the horizon
    h, k, theta_bound = ob.bounds(t)
    sigma = np.sqrt(p.cov[:, 0, 0] + R)
    assert np.all(h >= z * sigma - 1e-12) and np.all(k >= z * sigma - 1e-12)
    assert np.all(h <= z * np.sqrt(P.predict(state, t - t_now + 0.2).cov[:, 0, 0] + R))
    speed = np.hypot(*state.mean[2:])
    sigma_v = np.sqrt(p.velocity_cov[:, 0, 0])
    spread = np.where(z * sigma_v < speed, np.arcsin(np.minimum(z * sigma_v / speed, 1)),
                      np.pi / 2)
    assert np.all(theta_bound >= spread - 1e-12) and np.all(np.diff(theta_bound) >= 0)
    sc = Scenario(obstacles=(ob,), domain=(-50, 50, -50, 50))
    assert sc.obstacles[0].box(t[:3])[3].shape == (3,)


def test_predicted_obstacle_from_a_later_present(walk):
    """Planning between frames: the table starts at t_now, the look-ahead counts from the
    last observation."""
    state = P.fit_track(walk.times, walk.xy, walk.times[-1] + 0.25, q=Q, r=R)
    t_now = state.t + 0.25
    ob = P.predicted_obstacle(state, 2.0, z=2.0, t_now=t_now)
    assert ob.uncertainty.t[0] == t_now and ob.uncertainty.t[-1] == pytest.approx(t_now + 2)
    p = P.predict(state, [0.25, 2.25])
    np.testing.assert_allclose(np.c_[ob.nominal([t_now, t_now + 2])[:2]], p.mean, atol=1e-12)
    with pytest.raises(ValueError, match="t_now must be >= the state's time"):
        P.predicted_obstacle(state, 2.0, z=2.0, t_now=state.t - 0.1)


def test_a_standing_person_has_an_unknown_heading(walk):
    state = P.fit_track(walk.times, walk.xy, walk.times[-1], q=Q, r=R)
    still = state._replace(mean=np.array([1.0, 2.0, 0.05, -0.1]))
    ob = P.predicted_obstacle(still, 3.0, z=2.0)
    np.testing.assert_array_equal(ob.bounds(still.t + np.array([0.0, 1.5, 3.0]))[2],
                                  np.pi / 2)
    box = ob.box(np.array([still.t]))  # the box takes Theta = pi/2: the larger semi-axis
    assert box[3][0] >= max(P.BODY_SEMI_AXES) and box[4][0] >= max(P.BODY_SEMI_AXES)


def test_bad_arguments_name_themselves(walk):
    state = P.fit_track(walk.times, walk.xy, walk.times[-1], q=Q, r=R)
    for kwargs, match in (({"q": -1.0, "r": R}, "q"), ({"q": Q, "r": 0.0}, "r"),
                          ({"q": Q, "r": np.nan}, "r")):
        with pytest.raises(ValueError, match=match):
            P.fit_track(walk.times, walk.xy, walk.times[-1], **kwargs)
    with pytest.raises(ValueError, match="no observation at or before"):
        P.fit_track(walk.times, walk.xy, walk.times[0] - 1.0, q=Q, r=R)
    with pytest.raises(ValueError, match="lookahead"):
        P.predict(state, [-0.4])
    for kwargs, match in (({"z": 0.0}, "z"), ({"z": 2.0, "robot_radius": -0.1},
                                               "robot_radius")):
        with pytest.raises(ValueError, match=match):
            P.predicted_obstacle(state, 4.8, **kwargs)
    with pytest.raises(ValueError, match="horizon"):
        P.predicted_obstacle(state, 0.0, z=2.0)
    with pytest.raises(ValueError, match="model must be"):
        P.ade_fde(synthetic(0, 1, 20), model="linear")
    with pytest.raises(ValueError, match="needs q and r"):
        P.ade_fde(synthetic(0, 1, 20))


def test_a_loaded_scene_feeds_the_filter():
    tracks = load_tracks("hotel")
    pid, times, xy = max(tracks, key=lambda p: p.times.size)
    state = P.fit_track(times, xy, times[20], q=0.05, r=1e-4, window=8)
    ob = P.predicted_obstacle(state, 4.8, z=2.0, name=f"person {pid}")
    assert ob.nominal(times[20])[0] == pytest.approx(state.mean[0])
    assert ob.uncertainty.t[0] == times[20]  # the recording's clock, from t_now
