"""One function per figure; the CLI (``python -m ellipse_planner figures``) and the notebooks
call the same functions.  Each takes ``ax=None`` and returns the Axes it drew on.

Every function that draws a path takes ``path=None`` (a path family, default the paper's for
the scenario, :func:`~ellipse_planner.paths.resolve_path`)."""

from __future__ import annotations

import errno
import os
import secrets
from functools import partial
from pathlib import Path

import numpy as np

from ..geometry import (
    ellipse_points,
    sample_admissible,
    uncertain_box,
    uncertain_set_radius,
    world_aabb,
)
from ..paths import resolve_path
from ..studies.reproduction import FIGURE1, reproduction_rows
from .tables import format_markdown

__all__ = [
    "FIGURE1",
    "add_time_colorbar",
    "plot_safe_set_paths",
    "uncertainty_text",
    "box_corners",
    "frame_domain",
    "animate_path",
    "plot_beyond_box",
    "plot_bounding_box",
    "plot_monte_carlo",
    "plot_obstacle_function",
    "plot_path",
    "write_figures",
]


#: Points along a path [0, t_goal] when one is drawn as a curve.
CURVE_SAMPLES = 701


def _axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(6.4, 6.0))
    return ax


def frame_domain(ax, scenario):
    """Axes limits a little beyond the scenario's domain, equal aspect, labelled axes."""
    xmin, xmax, ymin, ymax = scenario.domain
    ax.set_xlim(xmin - 0.05, xmax + 0.05)
    ax.set_ylim(ymin - 0.05, ymax + 0.05)
    ax.set_aspect("equal")
    ax.set_xlabel("x [length]")
    ax.set_ylabel("y [length]")


def box_corners(half_u, half_v, theta=0.0, xc=0.0, yc=0.0):
    """Closed outline (5, 2) of a rectangle with half-widths (half_u, half_v) rotated by theta."""
    u = np.array([1.0, -1.0, -1.0, 1.0, 1.0]) * half_u
    v = np.array([1.0, 1.0, -1.0, -1.0, 1.0]) * half_v
    c, s = np.cos(theta), np.sin(theta)
    return np.column_stack([xc + c * u - s * v, yc + s * u + c * v])


def plot_bounding_box(
    a=FIGURE1["a"],
    b=FIGURE1["b"],
    theta=FIGURE1["theta"],
    h=FIGURE1["h"],
    k=FIGURE1["k"],
    theta_bound=FIGURE1["theta_bound"],
    *,
    n_ellipses=60,
    rng=0,
    show_exact=True,
    show_aabb=True,
    ax=None,
):
    """The paper's Figure 1: nominal ellipse, admissible ellipses and the bounding box.

    Draws the nominal ellipse, ``n_ellipses`` random admissible ellipses (half of them at the
    corners of the uncertainty box, the extremes), the exact uncertain set's outline, the
    paper's box (§3.1, aligned with ``theta``) and the world-axis-aligned box.  The legend
    gives the box half-widths.  Angles in [rad].

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    a_rb, b_rb = uncertain_box(a, b, theta, h, k, theta_bound)
    gen = np.random.default_rng(rng)
    n_corner = n_ellipses // 2
    xu1, yu1, tu1 = sample_admissible(gen, n_ellipses - n_corner, h, k, theta_bound)
    xu2, yu2, tu2 = sample_admissible(gen, n_corner, h, k, theta_bound, corners=True)
    xu, yu, tu = (np.concatenate(p) for p in ((xu1, xu2), (yu1, yu2), (tu1, tu2)))
    pts = ellipse_points(a, b, theta + tu, xu, yu)
    for i, p in enumerate(pts):
        ax.plot(p[:, 0], p[:, 1], color="0.65", lw=0.6,
                label="admissible ellipses" if i == 0 else None)
    if show_exact and a > 0 and b > 0:
        psi = np.linspace(-np.pi, np.pi, 721)
        rho, _ = uncertain_set_radius(psi, a, b, theta, h, k, theta_bound, rtol=1e-6)
        ax.fill(rho * np.cos(psi), rho * np.sin(psi), color="tab:blue", alpha=0.12,
                label="exact uncertain set")
    nom = ellipse_points(a, b, theta)
    ax.plot(nom[:, 0], nom[:, 1], color="k", lw=2.0, label="nominal ellipse")
    box = box_corners(a_rb, b_rb, theta)
    ax.plot(box[:, 0], box[:, 1], color="tab:red", lw=2.0,
            label=f"paper's box: $a_{{RB}}$={a_rb:.4f}, $b_{{RB}}$={b_rb:.4f}")
    if show_aabb:
        hx, hy = world_aabb(a, b, theta, h, k, theta_bound)
        aabb = box_corners(hx, hy)
        ax.plot(aabb[:, 0], aabb[:, 1], color="tab:green", lw=1.2, ls="--",
                label=f"world AABB, half-widths {hx:.4f}, {hy:.4f}")
    ax.set_aspect("equal")
    ax.set_xlabel("x [length]")
    ax.set_ylabel("y [length]")
    ax.set_title(
        f"Bounding box of an uncertain ellipse\n"
        f"(a, b) = ({a:g}, {b:g}), θ = {np.rad2deg(theta):.0f}°, "
        f"(h, k, Θ) = ({h:g}, {k:g}, {np.rad2deg(theta_bound):.0f}°)",
        fontsize=10,
    )
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def plot_obstacle_function(scenario, x, *, dt=0.01, fine_dt=1e-3, ax=None,
                           label="planned path", path=None, continuous=True):
    """The paper's Figure 2: the obstacle function along a path over time, maxima marked.

    The curve is drawn on a fine grid (``fine_dt``) so that what happens between the
    planner's samples shows; the maximum over the planner's samples (``dt``) and, with
    ``continuous``, the continuous-time maximum
    (:meth:`~ellipse_planner.objective.Objective.continuous_maximum`) are marked.

    Parameters
    ----------
    scenario : Scenario
    x : array_like
        Free path parameters ``(n_free,)``.
    dt, fine_dt : float
        The planner's sample step and the drawing's [s].

    Returns
    -------
    matplotlib.axes.Axes
    """
    from ..objective import Objective

    ax = _axes(ax) if ax is not None else _axes_wide()
    x = np.asarray(x, dtype=float)[None, :]
    obj = Objective(scenario, path, dt=dt)
    fine = Objective(scenario, path, dt=fine_dt)
    f = obj.obstacle_function(x)[0]
    i = int(np.argmax(f))
    ax.plot(fine.t, fine.obstacle_function(x)[0], color="tab:blue", lw=1.2,
            label=f"{label} ({fine_dt:g} s grid)")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.plot(obj.t[i], f[i], "o", color="tab:red",
            label=f"max on the {dt:g} s samples: {f[i]:.4f} at t = {obj.t[i]:.2f} s")
    if continuous:
        f_max, t_max = obj.continuous_maximum(x[0])
        ax.plot(t_max, f_max, "*", color="tab:orange", ms=12, mec="k",
                label=f"continuous-time max: {f_max:.5f} at t = {t_max:.3f} s")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("obstacle function f(t) [length]")
    ax.set_title("Obstacle function along the planned path\n"
                 "positive inside a box, negative outside", fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def _axes_wide():
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=(7.5, 4.0))
    return ax


def plot_path(scenario, x, *, times=(0.0, 1.5, 3.0, 4.5, 6.0), ax=None, show_ellipses=True,
              path=None):
    """The path with the obstacles' boxes (and nominal ellipses) at several times.

    The path is coloured by time; each obstacle is drawn at ``times`` [s] in the same
    colours, with the robot's position at those times marked.

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    ax = _axes(ax)
    path = resolve_path(scenario, path)
    t = np.linspace(0.0, path.t_goal, CURVE_SAMPLES)
    pts = path.positions(np.asarray(x, dtype=float)[None, :], t)[0]
    norm = plt.Normalize(0.0, path.t_goal)
    cmap = plt.get_cmap("viridis")
    seg = np.stack([pts[:-1], pts[1:]], axis=1)
    lc = LineCollection(seg, cmap=cmap, norm=norm, lw=2.5)
    lc.set_array(0.5 * (t[:-1] + t[1:]))
    ax.add_collection(lc)
    times = np.asarray(times, dtype=float)
    robot = path.positions(np.asarray(x, dtype=float)[None, :], times)[0]
    for tk, rk in zip(times, robot, strict=True):
        col = cmap(norm(tk))
        for o in scenario.obstacles:
            xc, yc, th, a_rb, b_rb = (float(np.ravel(v)[0]) for v in o.box(np.array([tk])))
            box = box_corners(a_rb, b_rb, th, xc, yc)
            ax.plot(box[:, 0], box[:, 1], color=col, lw=1.0)
            if show_ellipses:
                e = ellipse_points(o.a, o.b, th, xc, yc)
                ax.fill(e[:, 0], e[:, 1], color=col, alpha=0.25, lw=0)
        ax.plot(*rk, "o", color=col, ms=6, mec="k")
    for o in scenario.obstacles:
        xc, yc, _ = (float(np.ravel(v)[0]) for v in o.nominal(np.array([0.0])))
        ax.annotate(o.name, (xc, yc), fontsize=8, ha="center", va="center")
    ax.plot(*scenario.start, "ks", ms=7)
    ax.plot(*scenario.goal, "k*", ms=11)
    cb = ax.figure.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.8)
    cb.set_label("t [s]")
    frame_domain(ax, scenario)
    ax.set_title("Planned path, boxes and nominal ellipses at "
                 + ", ".join(f"{v:g}" for v in times) + " s", fontsize=10)
    ax.grid(alpha=0.3)
    return ax


def plot_monte_carlo(result, *, ax=None, title=None, max_curves=500, label="runs"):
    """The paper's Figure 3: the obstacle function over many simulation runs.

    Draws every run's curve (up to ``max_curves``, faint), their envelope, the worst run,
    the zero line, and marks collisions (runs whose maximum is positive) in red.

    Parameters
    ----------
    result : RobustnessResult
        From :func:`ellipse_planner.robustness.robustness` (with curves kept, and with
        ``curve_tolerance=numpy.inf`` for exact curves: by default the fast study keeps only
        upper bounds where a curve is more than 1 mm clear).

    Returns
    -------
    matplotlib.axes.Axes
    """
    from matplotlib.collections import LineCollection

    ax = _axes(ax) if ax is not None else _axes_wide()
    t = result.t
    if result.curves is not None:
        sel = result.curves[:max_curves]
        segs = np.stack([np.broadcast_to(t, sel.shape), sel], axis=-1)
        hit = sel.max(axis=1) > 0
        colours = np.where(hit[:, None], np.array([[0.84, 0.15, 0.16, 0.35]]),
                           np.array([[0.12, 0.47, 0.71, 0.05]]))
        # 500 curves: rasterized inside a vector PDF, which stays small
        ax.add_collection(LineCollection(segs, colors=colours, lw=0.6, rasterized=True))
    ax.fill_between(t, result.envelope_min, result.envelope_max, color="tab:blue", alpha=0.08,
                    label=f"envelope of {result.runs} {label}")
    ax.plot(t, result.envelope_max, color="tab:blue", lw=1.2)
    ax.plot(t, result.worst_curve, color="k", lw=1.0,
            label=f"worst run: max f = {result.max_obstacle_function:.4f}")
    ax.axhline(0.0, color="tab:red", lw=1.0, ls="--", label="0 (touching a true ellipse)")
    if result.collided_runs:
        bad = result.maxima > 0
        ax.plot(result.t_max[bad], result.maxima[bad], "x", color="tab:red", ms=5,
                label=f"collisions: {result.collided_runs}/{result.runs} runs")
    ax.set_xlim(t[0], t[-1])
    lo = np.nanmin(result.envelope_min[np.isfinite(result.envelope_min)]) if np.isfinite(
        result.envelope_min).any() else -1.0
    ax.set_ylim(lo - 0.01, max(0.02, result.max_obstacle_function + 0.01))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("obstacle function on the true ellipses [length]")
    ax.set_title(title or f"Obstacle function over {result.runs} simulation runs "
                 f"({result.perturbation} perturbations)", fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def animate_path(scenario, x, filename, *, fps=8, duration=None, rng=0, dpi=80, path=None,
                 colors=32):
    """GIF of the robot, the nominal and one perturbed set of ellipses, and the boxes moving.

    ``duration`` [s] of simulated time defaults to the scenario's horizon: the robot's wait at
    the goal after ``t_goal`` is shown too, as the certificate covers it (the time stamp then
    says "at the goal").  Frames are sampled at ``fps`` per second of simulated time (played
    at that rate).  The frames are drawn with
    Agg and written by Pillow with one adaptive palette of ``colors`` colours for all of
    them, which keeps the file small (flat colours compress well) and the text legible.
    """
    import matplotlib.pyplot as plt
    from PIL import Image

    path = resolve_path(scenario, path)
    x = np.asarray(x, dtype=float)
    duration = float(scenario.horizon) if duration is None else float(duration)
    times = np.linspace(0.0, duration, int(round(duration * fps)) + 1)
    trail = path.positions(x[None], np.linspace(0, path.t_goal, CURVE_SAMPLES))[0]
    robot = path.positions(x[None], times)[0]
    gen = np.random.default_rng(rng)
    # one admissible offset per obstacle, drawn as a fraction of its bounds and scaled by
    # the bounds at each frame's time (the same offset for constant bounds, issue 20)
    unit = [sample_admissible(gen, 1, 1.0, 1.0, 1.0) for _ in scenario.obstacles]
    fig, ax = plt.subplots(figsize=(4.6, 4.8))
    frame_domain(ax, scenario)
    ax.plot(trail[:, 0], trail[:, 1], color="0.6", lw=1.0)
    ax.plot(*scenario.start, "ks")
    ax.plot(*scenario.goal, "k*", ms=10)
    n = len(scenario.obstacles)
    boxes = [ax.plot([], [], color="tab:red", lw=1.0)[0] for _ in range(n)]
    nominal = [ax.plot([], [], color="k", lw=1.0)[0] for _ in range(n)]
    actual = [ax.fill([], [], color="tab:blue", alpha=0.35, lw=0)[0] for _ in range(n)]
    dot, = ax.plot([], [], "o", color="tab:green", mec="k", ms=8)
    stamp = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=11)
    ax.set_title("robot (green), boxes (red),\nnominal (black) and perturbed (blue) ellipses",
                 fontsize=11)

    def frame(i):
        tk = np.array([times[i]])
        for j, o in enumerate(scenario.obstacles):
            xc, yc, th, a_rb, b_rb = (float(np.ravel(v)[0]) for v in o.box(tk))
            boxes[j].set_data(*box_corners(a_rb, b_rb, th, xc, yc).T)
            nominal[j].set_data(*ellipse_points(o.a, o.b, th, xc, yc, n=90).T)
            xu, yu, tu = (float(u[0]) * float(np.ravel(b)[0])
                          for u, b in zip(unit[j], o.bounds(tk), strict=True))
            actual[j].set_xy(ellipse_points(o.a, o.b, th + tu, xc + xu, yc + yu, n=90))
        dot.set_data([robot[i, 0]], [robot[i, 1]])
        stamp.set_text(f"t = {times[i]:.2f} s"
                       + (" (at the goal)" if times[i] >= path.t_goal else ""))
        return [*boxes, *nominal, *actual, dot, stamp]

    fig.set_dpi(dpi)
    fig.tight_layout()
    # Blitting: the axes, the ticks, the titles and the trail are drawn once; each frame
    # draws only what moves on a copy of that background, by z-order (the filled ellipses
    # under the lines, as a full draw has them; the trail, in the background, lies under
    # them all), a few times faster than a full redraw per frame.
    moving = sorted([*actual, *boxes, *nominal, dot, stamp], key=lambda a: a.get_zorder())
    for a in moving:
        a.set_animated(True)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    images = []
    for i in range(len(times)):
        frame(i)
        fig.canvas.restore_region(background)
        for a in moving:
            ax.draw_artist(a)
        images.append(Image.fromarray(np.array(fig.canvas.buffer_rgba())[..., :3]))
    plt.close(fig)
    # One palette for all frames, from a strip of several (so small marks keep their colour).
    strip = np.concatenate([np.asarray(im) for im in images[::max(1, len(images) // 8)]])
    palette = Image.fromarray(strip).quantize(colors=int(colors),
                                              method=Image.Quantize.FASTOCTREE)
    frames = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    frames[0].save(filename, save_all=True, append_images=frames[1:], optimize=True,
                   duration=int(round(1000 / fps)), loop=0)
    return filename


def uncertainty_text(scenario):
    """The scenario's uncertainty for a figure's title: ``"h = k = 0.02, Θ = 10°"`` when every
    obstacle has the same constant bounds, else ``"uncertainty per obstacle"``."""
    ts = np.linspace(0.0, float(scenario.horizon), 11)  # [s]
    if not scenario.obstacles:
        return "no obstacles"
    # (obstacles, 3, times): h, k and the rotation bound of each obstacle at each time
    b = np.stack([np.stack([np.broadcast_to(np.ravel(v), ts.shape) for v in o.bounds(ts)])
                  for o in scenario.obstacles])
    if np.ptp(b, axis=(0, 2)).max() > 0:
        return "uncertainty per obstacle"
    h, k, theta = b[0, :, 0]
    centre = f"h = k = {h:g}" if h == k else f"h = {h:g}, k = {k:g}"
    return f"{centre}, Θ = {np.degrees(theta):g}°"


#: How a figure's title names each safe set ("planned against the exact set", not "... the
#: exact").
SAFE_SET_LABELS = {"box": "box", "hull": "hull", "exact": "exact set"}


def plot_beyond_box(scenario, paths, *, times=(1.5, 3.0, 4.5), highlight=None, axes=None,
                    show_exact=True, path=None):
    """The paths planned against each safe set, side by side with those safe sets.

    One panel per entry of ``paths`` (a dict ``safe_set -> x``, e.g. ``{"box": ...,
    "hull": ..., "exact": ...}``): the path, coloured by time, and every obstacle's safe set
    (:mod:`ellipse_planner.safe_sets`) at ``times`` [s] with the exact uncertain set filled
    inside it (when ``show_exact``) and the robot's position marked.  Each panel's title
    names its safe set (:data:`SAFE_SET_LABELS`; ``highlight``'s as the other figures' one)
    and gives the path's fitness and length, on two lines so that side-by-side titles never
    run into each other.  ``axes``: as many Axes as paths, or None.  The time colours' key is
    :func:`~ellipse_planner.viz.study_figures.plot_safe_set_paths`'s.

    Returns
    -------
    ndarray of matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt

    from ..objective import Objective
    from ..safe_sets import safe_set_radius

    if axes is None:
        _, axes = plt.subplots(1, len(paths), figsize=(5.2 * len(paths), 5.4), squeeze=False)
    axes = np.ravel(axes)
    if axes.size != len(paths):
        raise ValueError(f"axes must hold {len(paths)} Axes (got {axes.size})")
    path = resolve_path(scenario, path)
    t_line = np.linspace(0.0, path.t_goal, CURVE_SAMPLES)
    times = np.asarray(times, dtype=float)
    cmap = plt.get_cmap("viridis")
    norm = plt.Normalize(0.0, path.t_goal)
    psi = np.linspace(-np.pi, np.pi, 361)
    for ax, (name, x) in zip(axes, paths.items(), strict=True):
        x = np.asarray(x, dtype=float)
        pts = path.positions(x[None], t_line)[0]
        robot = path.positions(x[None], times)[0]
        for tk, rk in zip(times, robot, strict=True):
            col = cmap(norm(tk))
            for o in scenario.obstacles:
                xc, yc, th = (float(np.ravel(v)[0]) for v in o.nominal(np.array([tk])))
                h, k, tb = (float(np.ravel(v)[0]) for v in o.bounds(np.array([tk])))
                rho = safe_set_radius(psi, o.a, o.b, th, h, k, tb, name)
                ax.plot(xc + rho * np.cos(psi), yc + rho * np.sin(psi), color=col, lw=1.0)
                if show_exact and o.a > 0 and o.b > 0:
                    r_true, _ = uncertain_set_radius(psi, o.a, o.b, th, h, k, tb, rtol=1e-4)
                    ax.fill(xc + r_true * np.cos(psi), yc + r_true * np.sin(psi), color=col,
                            alpha=0.3, lw=0)
            ax.plot(*rk, "o", color=col, ms=6, mec="k")
        ax.scatter(pts[:, 0], pts[:, 1], c=t_line, cmap=cmap, norm=norm, s=2, zorder=3)
        rep = Objective(scenario, path, safe_set=name).report(x)
        ax.plot(*scenario.start, "ks", ms=7)
        ax.plot(*scenario.goal, "k*", ms=11)
        frame_domain(ax, scenario)
        # Two short lines: a panel's title stays within its own axes (three side by side).
        ax.set_title(f"planned against the {SAFE_SET_LABELS.get(name, name)}"
                     + (" (the other figures' safe set)" if name == highlight else "")
                     + f"\nfitness {rep['fun']:.4f}, path length {rep['path_length']:.4f}",
                     fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].figure.suptitle("Safe sets (outlines) around the exact uncertain sets (filled) at "
                            + ", ".join(f"{v:g}" for v in times) + " s", fontsize=11)
    return axes


def output_folder(out):
    """``out`` as a Path to a folder, created with its parents if missing; an OSError that
    says what is in the way (a file, a dangling symbolic link) rather than "File exists"."""
    if isinstance(out, str) and not out.strip():
        # Path("") is the current folder: an empty name is a slip, not a choice.
        raise ValueError("out must name a folder (got an empty string)")
    out = Path(out)
    if out.is_symlink() and not out.exists():
        raise NotADirectoryError(errno.ENOTDIR, f"a dangling symbolic link (to "
                                 f"{os.readlink(out)!r})", str(out))
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, "exists and is not a folder", str(out))
    out.mkdir(parents=True, exist_ok=True)
    return out


def write_atomically(path, write):
    """``write(tmp)`` to a temporary file next to ``path``, then rename it to ``path``.

    The rename (``os.replace``) is atomic, so a reader, or another process writing the same
    folder, sees the old file or the new one, never a part of one; on any error, Ctrl-C
    included, the temporary file is removed.  Its name ends with ``path``'s suffix, from
    which matplotlib and Pillow take the format.
    """
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.{secrets.token_hex(4)}.tmp{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)  # nothing left to remove after the rename


def add_time_colorbar(axes, t_end, *, times=None, label="time t [s]"):
    """A colour key for figures that colour the path and the obstacles by time (viridis over
    ``[0, t_end]`` [s], as :mod:`ellipse_planner.viz.figures` does); ``times`` [s] become its
    ticks.  A figure that already has a colour bar keeps it and gets no second one.

    Returns
    -------
    matplotlib.colorbar.Colorbar or None
    """
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable

    axes = list(np.ravel(np.asarray(axes, dtype=object)))
    if not axes:
        raise ValueError("axes must hold at least one Axes (got none)")
    if not t_end > 0:
        raise ValueError(f"t_end must be > 0 [s] (got {t_end!r})")
    fig = axes[0].figure
    if any(getattr(a, "_colorbar", None) is not None for a in fig.axes):
        return None
    mappable = ScalarMappable(norm=plt.Normalize(0.0, t_end), cmap="viridis")
    bar = fig.colorbar(mappable, ax=axes, fraction=0.03, pad=0.02, label=label)
    if times is not None:
        bar.set_ticks(sorted({0.0, *map(float, times), float(t_end)}))
    return bar


def plot_safe_set_paths(scenario, paths, *, uncertainty=None, times=(1.5, 3.0, 4.5),
                        path=None, axes=None, highlight=None):
    """Notebook 05, sections 3 and 5: the paths planned against each safe set, side by side.

    :func:`plot_beyond_box` (one panel per safe set: the path coloured by time, every
    obstacle's safe set at ``times`` with its exact uncertain set filled inside and the
    robot's position), with a colour key for the time
    (:func:`add_time_colorbar`) and a title that states the uncertainty.  ``figures/
    fig_beyond_box.png`` is this figure (``highlight``: the safe set the other figures use,
    named in its panel's title).

    Parameters
    ----------
    scenario : Scenario
    paths : dict
        Safe set name -> the path's free parameters.
    uncertainty : str, optional
        The scenario's uncertainty for the title, e.g. ``"h = k = 0.02, Θ = 10°"``.
    times : sequence of float
        When to draw the safe sets [s].
    path : path family, optional
        As in :func:`~ellipse_planner.paths.resolve_path` (default: the paper's).
    axes : sequence of matplotlib.axes.Axes, optional
        One per safe set.

    Returns
    -------
    ndarray of matplotlib.axes.Axes
    """
    if len(paths) == 0:
        raise ValueError("paths must hold at least one safe set (got none)")
    axes = plot_beyond_box(scenario, paths, times=times, highlight=highlight, axes=axes,
                           path=path)
    t_end = resolve_path(scenario, path).t_goal
    add_time_colorbar(axes, t_end, times=times,
                      label="time t [s]: path, safe sets and robot (dots)")
    title = ("Paths planned against each safe set; safe sets (outlines) around the exact "
             "uncertain sets (filled) at " + ", ".join(f"{v:g}" for v in times) + " s")
    if uncertainty:
        title += f"\n{uncertainty}"
    axes[0].figure.suptitle(title, fontsize=11)
    return axes


def write_figures(out="figures", *, log=print, seed=0, runs=500, safe_set="box"):
    """Regenerate every figure into ``out`` (created if missing), write the reproduction table
    to ``out/reproduction.md`` and return its rows
    (:func:`~ellipse_planner.studies.reproduction.reproduction_rows`); progress goes to
    ``log``, one line per file.

    The planned path is ``plan(paper_scenario(), rng=seed, safe_set=safe_set)`` (the paper's
    box by default) and the Monte Carlo uses ``rng=seed`` too: the same seed gives the same
    figures' data.  ``fig_beyond_box.png`` shows the paths planned against all three safe
    sets side by side, with ``safe_set``'s panel framed.

    Each file is written to a temporary file in ``out`` and renamed into place, so that an
    interrupted run or two runs at once never leave a half-written file.  No file carries a
    date or a timing (the PDFs have no CreationDate; the PNGs' only metadata is matplotlib's
    version), so running it again on the same machine writes the same bytes.  An empty ``out``
    is a ValueError; a file or a dangling symbolic link in its place is an OSError.
    """
    import matplotlib.pyplot as plt

    from ..objective import Objective
    from ..planner import plan
    from ..robustness import nominal_scenario, robustness
    from ..safe_sets import SAFE_SETS, get_safe_set
    from ..scenario import paper_scenario

    safe_set = get_safe_set(safe_set).name
    out = output_folder(out)
    scenario = paper_scenario()
    state = {}

    def planned():
        if "res" not in state:
            state["res"] = plan(scenario, rng=seed, safe_set=safe_set)
        return state["res"]

    def study():
        if "mc" not in state:
            # Every run's curve is drawn: exact values throughout, not the fast bounds.
            state["mc"] = robustness(scenario, planned().x, runs=runs, rng=seed,
                                     curve_tolerance=np.inf)
            nominal = plan(nominal_scenario(scenario), rng=seed, safe_set=safe_set)
            state["nominal"] = robustness(scenario, nominal.x, runs=runs, rng=seed,
                                          keep_curves=False)
        return state["mc"]

    def gif(path):
        animate_path(scenario, planned().x, path, rng=seed)

    def beyond_box():
        paths = {s: planned().x if s == safe_set else plan(scenario, rng=seed, safe_set=s).x
                 for s in SAFE_SETS}
        return plot_safe_set_paths(scenario, paths, uncertainty=uncertainty_text(scenario),
                                   highlight=safe_set)

    # (file, drawing, also as PDF): the paper's figures get a vector copy for a manuscript.
    jobs = [
        ("fig1_bounding_box.png", plot_bounding_box, True),
        ("fig2_obstacle_function.png", lambda: plot_obstacle_function(scenario, planned().x),
         True),
        ("fig3_monte_carlo_500.png", lambda: plot_monte_carlo(study()), True),
        ("fig_path.png", lambda: plot_path(scenario, planned().x), True),
        ("path_animation.gif", gif, False),
        ("fig_beyond_box.png", beyond_box, False),
    ]
    for i, (name, draw, pdf) in enumerate(jobs, 1):
        path = out / name
        if name.endswith(".gif"):
            write_atomically(path, draw)
        else:
            fig = np.ravel(draw())[0].figure
            write_atomically(path, partial(fig.savefig, dpi=150, bbox_inches="tight"))
            if pdf:
                # No CreationDate: the same figure gives the same bytes (a clean git status).
                write_atomically(path.with_suffix(".pdf"),
                                  partial(fig.savefig, bbox_inches="tight",
                                          metadata={"CreationDate": None}))
            plt.close(fig)
        log(f"[{i}/{len(jobs)}] wrote {path}" + (" and its .pdf" if pdf else ""))
    rows = reproduction_rows(planned(), study(), state["nominal"],
                             continuous_max=Objective(scenario).continuous_maximum(planned().x))
    table = out / "reproduction.md"
    text = ("Reproduction (paper vs ours), written by `make figures`:\n\n"
            + format_markdown(rows) + "\n")
    write_atomically(table, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    log(f"wrote {table}")
    return rows
