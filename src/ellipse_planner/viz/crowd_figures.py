"""Figures of the crowd work (issue 22, notebook 07): the recorded scenes, the prediction's
calibration, and one closed-loop episode with the predicted boxes it planned against."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..crowd import predicted_people
from ..tracks import Tracks, load_tracks
from .figures import box_corners

__all__ = ["animate_episode", "plot_calibration", "plot_crowd_benchmark", "plot_episode",
           "plot_tracks", "write_crowd_figures"]


def _tracks(scene):
    return scene if isinstance(scene, Tracks) else load_tracks(scene)


def plot_tracks(scenes, *, axes=None):
    """Every person's recorded track, one panel per scene (``scenes``: names or Tracks)."""
    import matplotlib.pyplot as plt

    scenes = [_tracks(s) for s in scenes]
    if axes is None:
        _, axes = plt.subplots(1, len(scenes), figsize=(3.2 * len(scenes), 3.4),
                               layout="constrained")
    axes = np.atleast_1d(axes)
    for ax, tr in zip(axes, scenes, strict=True):
        for p in tr.people:
            ax.plot(p.xy[:, 0], p.xy[:, 1], lw=0.5, color="0.35", alpha=0.5)
        most = int(tr.counts.max()) if hasattr(tr, "counts") else None
        ax.set_title(f"{tr.name}: {len(tr)} people\n{most} at most at once", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")
    return axes


def plot_calibration(results, *, z="2", ax=None):
    """Coverage of the predicted ``z``-sigma box per look-ahead and scene, against its
    nominal probability (``results``: the JSON of ``benchmarks/bench_prediction.py``)."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6.0, 3.6), layout="constrained")
    nominal = None
    for name, row in results["scenes"].items():
        c = row["calibration"][z]
        nominal = c["nominal"]
        ax.plot(c["lookahead"], c["coverage"], marker="o", ms=3, label=name)
    ax.axhline(nominal, color="k", ls="--", lw=1, label=f"nominal {nominal:.3f}")
    ax.set_xlabel("look-ahead [s]")
    ax.set_ylabel("share inside the predicted box")
    ax.set_ylim(0.0, 1.0)
    ax.set_title(f"Calibration of the z = {z} box, noise fitted on the other scenes")
    ax.legend(fontsize=8, ncol=2, loc="lower right")
    return ax


def plot_crowd_benchmark(summary, *, planners=None, axes=None):
    """The crowd benchmark's summary (``benchmarks/results_crowd.json``'s ``"summary"``: one
    row per scene and planner) as grouped bars, one group per scene and one bar per planner
    (in the order of ``planners``, default as they appear): the share of episodes that
    reached the goal, the share with a collision while the robot moved, and the share of
    steps within the deadline (on an axis zoomed to where the bars end)."""
    import matplotlib.pyplot as plt

    rows = list(summary.values())
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    planners = list(planners) if planners is not None else list(
        dict.fromkeys(r["planner"] for r in rows))
    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(14, 3.6), layout="constrained")
    cell = {(r["scene"], r["planner"]): r for r in rows}
    width = 0.8 / max(len(planners), 1)
    x = np.arange(len(scenes))
    metrics = (("success", "reached the goal", lambda r: r["success"]),
               ("moving", "episodes with a collision while moving",
                lambda r: r["episodes_with_moving_collision"] / r["episodes"]),
               ("deadline", "steps within the 0.4 s deadline",
                lambda r: r["deadline_met"] if r["deadline_met"] is not None else np.nan))
    for ax, (name, title, value) in zip(axes, metrics, strict=True):
        low = []
        for j, pl in enumerate(planners):
            v = [value(cell[s, pl]) if (s, pl) in cell else np.nan for s in scenes]
            low += v
            ax.bar(x + (j - (len(planners) - 1) / 2) * width, v, width, label=pl)
        ax.set_xticks(x, scenes, fontsize=8)
        bottom = 0.0
        if name == "deadline" and np.isfinite(low).any():
            bottom = max(0.0, np.floor((np.nanmin(low) - 0.01) * 50) / 50)
        ax.set_ylim(bottom, 1.0 + 0.05 * (1.0 - bottom))
        ax.set_title(title if bottom == 0 else f"{title} (axis from {bottom:.0%})", fontsize=10)
        ax.yaxis.set_major_formatter(plt.matplotlib.ticker.PercentFormatter(1.0))
    n = sorted({r["episodes"] for r in rows})
    axes[0].set_ylabel(f"share ({'/'.join(map(str, n))} episodes per bar)")
    axes[1].legend(fontsize=8, loc="upper right")
    return axes


def _step_obstacles(tracks, result, t_now):
    """The robot's position at ``t_now`` and the predicted obstacles of the people near it
    (local time ``t - t_now``), as the episode's step at ``t_now`` predicted them."""
    s = result.settings
    q, r = s["filter_noise"]
    traj = result.trajectory
    pos = np.array([np.interp(t_now, traj[:, 0], traj[:, a]) for a in (1, 2)])
    _, obstacles = predicted_people(tracks, t_now, q=q, r=r, z=s["z"], horizon=s["horizon"],
                                    robot_radius=result.robot_radius,
                                    body=result.body_semi_axes, position=pos,
                                    reach_of=s["v_max"] * s["horizon"] + 4.0)
    return pos, obstacles


def _outlines(obstacles, tau):
    """The boxes of ``obstacles`` at local time ``tau``, as closed outlines ``(5, 2)``."""
    out = []
    for o in obstacles:
        xc, yc, th, a, b = (float(np.asarray(v).ravel()[0]) for v in o.box(np.array([tau])))
        out.append(box_corners(a, b, th, xc, yc))
    return out


def plot_episode(tracks, result, *, moments=None, ax=None):
    """One episode of :func:`~ellipse_planner.crowd.simulate_crowd`: the robot's executed
    path coloured by time, the recorded people over the episode, and at a few ``moments``
    [s after the start] the predicted boxes the robot planned against, at the look-ahead's
    start, middle and end (darker is later)."""
    import matplotlib.pyplot as plt

    tracks = _tracks(tracks)
    ep = result.episode
    traj = result.trajectory
    t0, t1 = traj[0, 0], traj[-1, 0]
    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 5.5), layout="constrained")
    for p in tracks.people:
        keep = (p.times >= t0) & (p.times <= t1)
        if keep.sum() > 1:
            ax.plot(p.xy[keep, 0], p.xy[keep, 1], color="0.6", lw=0.8)
    if moments is None:
        moments = np.linspace(0.0, t1 - t0, 4)[:3]
    horizon = result.settings["horizon"]
    shades = ("#f4a582", "#d6604d", "#b2182b")
    for m in moments:
        t = t0 + round(float(m) / result.settings["replan_every"]) * result.settings[
            "replan_every"]
        pos, obstacles = _step_obstacles(tracks, result, t)
        for tau, colour in zip((0.0, 0.5 * horizon, horizon), shades, strict=True):
            for xy in _outlines(obstacles, tau):
                ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=0.8)
        ax.plot(*pos, marker="s", color="k", ms=5)
        ax.annotate(f"{t - t0:.1f} s", pos, textcoords="offset points", xytext=(4, 4),
                    fontsize=8)
    sc = ax.scatter(traj[:, 1], traj[:, 2], c=traj[:, 0] - t0, s=6, cmap="viridis", zorder=3)
    ax.plot(*ep.start, marker="o", color="tab:green", ms=8, label="start")
    ax.plot(*ep.goal, marker="*", color="tab:green", ms=12, label="goal")
    for colour, label in zip(shades, ("now", f"+{0.5 * horizon:g} s", f"+{horizon:g} s"),
                             strict=True):
        ax.plot([], [], color=colour, label=f"predicted boxes, look-ahead {label}")
    ax.plot([], [], color="0.6", label="recorded people")
    plt.colorbar(sc, ax=ax, label="time since the start [s]")
    verdict = "reached the goal" if result.success else "did not reach the goal"
    ax.set_title(f"{ep.scene}, episode {ep.index}, planner {result.planner!r}: {verdict}\n"
                 f"{result.collisions_moving} collisions moving, {result.collisions_stopped} "
                 f"stopped, smallest clearance {result.min_clearance:.2f} m", fontsize=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7, loc="best")
    return ax


def animate_episode(tracks, result, filename, *, fps=5, dpi=60, every=2):
    """A GIF of one episode: the people as discs of the body's half-length, the robot, its
    path so far and the predicted boxes of the step (``every`` 0.1 s trajectory rows a
    frame).  Returns the file's path."""
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    tracks = _tracks(tracks)
    traj = result.trajectory
    t0 = traj[0, 0]
    fig, ax = plt.subplots(figsize=(5.0, 4.0))  # no layout engine: it was half the time
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.08, top=0.92)
    lo = np.minimum(traj[:, 1:].min(axis=0), np.minimum(result.episode.start,
                                                        result.episode.goal)) - 3.0
    hi = np.maximum(traj[:, 1:].max(axis=0), np.maximum(result.episode.start,
                                                        result.episode.goal)) + 3.0
    step = result.settings["replan_every"]
    frames = range(0, traj.shape[0], every)
    steps = {}  # the predictions of each step, made once

    def draw(i):
        ax.clear()
        t = traj[i, 0]
        ids, xy = tracks.present(t)
        for p in xy:
            ax.add_patch(plt.Circle(p, max(result.body_semi_axes), color="0.5"))
        k = int(np.floor((t - t0) / step + 1e-9))
        if k not in steps:
            steps[k] = _step_obstacles(tracks, result, t0 + k * step)[1]
        for outline in _outlines(steps[k], t - (t0 + k * step)):
            ax.plot(outline[:, 0], outline[:, 1], color="#d6604d", lw=0.8)
        ax.plot(traj[:i + 1, 1], traj[:i + 1, 2], color="tab:blue", lw=1.2)
        ax.add_patch(plt.Circle(traj[i, 1:], result.robot_radius, color="tab:blue"))
        ax.plot(*result.episode.goal, marker="*", color="tab:green", ms=12)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_title(f"{result.episode.scene}, t = {t - t0:4.1f} s", fontsize=9)

    anim = FuncAnimation(fig, draw, frames=frames)
    filename = Path(filename)
    anim.save(filename, writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)
    return filename


def write_crowd_figures(out="figures", *, log=print, scene="zara01", episode=0):
    """``make figures``' crowd files in ``out``: ``fig_crowd_calibration.png`` (the predicted
    box's coverage per look-ahead, noise fitted leave one scene out, z = 2) and
    ``crowd_episode.gif`` (one closed-loop episode of ``"ours"``, the default look-ahead, played at
    twice its speed).  Each is written to a temporary file and renamed into place; returns
    the episode's :class:`~ellipse_planner.crowd.CrowdResult`."""
    import matplotlib.pyplot as plt

    from ..crowd import episodes, simulate_crowd
    from ..prediction import leave_one_scene_out
    from .figures import output_folder, write_atomically

    out = output_folder(out)
    scores = {"scenes": {}}
    for s in leave_one_scene_out(z=2.0):
        scores["scenes"][s.scene] = {"calibration": {"2": {
            "lookahead": list(map(float, s.calibration.lookahead)),
            "coverage": list(map(float, s.calibration.coverage)),
            "nominal": s.calibration.nominal}}}
    ax = plot_calibration(scores)
    path = out / "fig_crowd_calibration.png"
    write_atomically(path, lambda tmp: ax.figure.savefig(tmp, dpi=150, bbox_inches="tight"))
    plt.close(ax.figure)
    log(f"wrote {path}")
    ep = episodes(scene, episode + 1)[episode]
    res = simulate_crowd(scene, ep, "ours")
    path = out / "crowd_episode.gif"
    write_atomically(path, lambda tmp: animate_episode(scene, res, tmp, fps=5, every=4))
    log(f"wrote {path} ({scene}, episode {episode}: "
        f"{'reached the goal' if res.success else 'did not reach the goal'})")
    return res
