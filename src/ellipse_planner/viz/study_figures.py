"""Figures of the notebook studies: one function per figure a notebook shows.

The paper's own figures and the path plots are in :mod:`ellipse_planner.viz.figures`; this
module draws the studies of notebooks 02 (the box), 03 (GA tuning), 04 (robustness) and 05
(beyond the box).  Each function draws what it is given (results of
:mod:`ellipse_planner.studies`, :mod:`ellipse_planner.robustness` or plain arrays), computes
nothing the notebook checks, takes ``ax=None`` (or ``axes=None`` for a figure of several
panels) and returns what it drew on.  Given no Axes it makes a figure of the size the
notebook shows.  Input that does not fit (series of different lengths, too few Axes) raises
a ``ValueError`` naming the argument.
"""

from __future__ import annotations

import numpy as np

from ..geometry import ellipse_points, world_aabb
from .figures import (  # the two figures' functions live there: write_figures draws them too
    add_time_colorbar,
    box_corners,
    plot_bounding_box,
    plot_obstacle_function,
    plot_safe_set_paths,
)

__all__ = [
    "add_time_colorbar",
    "plot_box_over_coverage",
    "plot_collisions_against_uncertainty",
    "plot_factor_study",
    "plot_ga_convergence",
    "plot_literal_formula_past_90",
    "plot_optimizer_comparison",
    "plot_over_coverage_over_time",
    "plot_safe_set_over_coverage",
    "plot_safe_set_paths",
    "plot_safe_set_tradeoff",
    "plot_safe_set_tradeoff_length",
    "plot_sampled_check_gap",
    "plot_uncertain_box",
]

# Line styles and markers told apart in one panel, in order.
_STYLES = ("-", "--", ":", "-.")
_MARKERS = ("o", "s", "^", "D")


def _one_axes(ax, figsize):
    """``(ax, made)``: the Axes given, or a new figure's, and whether it was made here."""
    if ax is not None:
        return ax, False
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=figsize)
    return ax, True


def _many_axes(axes, n, **subplots):
    """``(axes, made)``: ``n`` Axes as a flat array, new ones if ``axes`` is None."""
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(squeeze=False, **subplots)
        return np.ravel(axes), True
    axes = np.ravel(np.asarray(axes, dtype=object))
    if axes.size != n:
        raise ValueError(f"axes must hold {n} Axes (got {axes.size})")
    return axes, False


def _vector(values, name):
    """``values`` as a 1-D float array with at least one entry."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence (got shape {v.shape})")
    return v


def _step(t):
    """``", dt = ... s"``: the grid step of ``t`` for a legend ("" for a single sample)."""
    return f", dt = {np.median(np.diff(t)):.1g} s" if t.size > 1 else ""


def _same_length(name, values, n, what):
    if len(values) != n:
        raise ValueError(f"{name} must hold one value per {what}: {n} (got {len(values)})")


# --- notebooks 01 and 02: the §3.1 box ------------------------------------------------------


def plot_uncertain_box(a, b, theta, h, k, theta_bound, *, box_ratio=None, limit=None,
                       n_ellipses=60, rng=0, ax=None):
    """The paper's Figure 1 drawing for any configuration, as the box panels show it.

    :func:`~ellipse_planner.viz.figures.plot_bounding_box` (nominal ellipse, admissible
    ellipses, exact uncertain set, the paper's box and the world AABB), with a title that
    states every parameter (and the box/exact area ratio when given), the world AABB's
    legend entry spelled as half-widths, and fixed limits when ``limit`` is given.

    Parameters
    ----------
    a, b : float
        Semi-axes [length].
    theta, theta_bound : float
        Nominal rotation and rotation bound Θ [rad].
    h, k : float
        Centre uncertainty along x and y [length].
    box_ratio : float, optional
        Box area / exact uncertain-set area [-] (the title).
    limit : float, optional
        Both axes span ``[-limit, limit]`` [length] (default: matplotlib's autoscaling).
    n_ellipses, rng
        Random admissible ellipses drawn, and their seed.
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    if limit is not None and not limit > 0:
        raise ValueError(f"limit must be > 0 (got {limit!r})")
    ax = plot_bounding_box(a, b, theta, h, k, theta_bound, n_ellipses=n_ellipses, rng=rng,
                           ax=ax)
    hx, hy = (float(v) for v in world_aabb(a, b, theta, h, k, theta_bound))
    for line in ax.get_lines():
        if line.get_label().startswith("world AABB"):
            line.set_label(f"world AABB, half-widths {hx:.4f} (x), {hy:.4f} (y)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=8)
    if limit is not None:
        ax.set_xlim(-limit, limit)
        ax.set_ylim(-limit, limit)
    title = (f"(a, b) = ({a:g}, {b:g}), θ = {np.rad2deg(theta):.0f}°, "
             f"(h, k, Θ) = ({h:g}, {k:g}, {np.rad2deg(theta_bound):.0f}°)")
    if box_ratio is not None:
        title += f"\nbox area / exact uncertain-set area = {box_ratio:.3f}"
    ax.set_title("Bounding box of an uncertain ellipse\n" + title, fontsize=10)
    return ax


# --- notebook 02: the §3.1 box ---------------------------------------------------------------


def plot_box_over_coverage(names, box_ratio, aabb_ratio, *, ax=None):
    """Notebook 02, section 1: over-coverage of the §3.1 box and of the world AABB.

    One pair of bars per configuration: the area of the paper's box (aligned with the nominal
    rotation) and of the world-axis-aligned bounding box, each divided by the area of the exact
    uncertain set, with the line at 1 (no over-coverage).

    Parameters
    ----------
    names : sequence of str
        One label per configuration.
    box_ratio, aabb_ratio : array_like
        Box area / exact area and AABB area / exact area [-], one per configuration.
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    names = [str(n) for n in names]
    box_ratio = _vector(box_ratio, "box_ratio")
    aabb_ratio = _vector(aabb_ratio, "aabb_ratio")
    _same_length("box_ratio", box_ratio, len(names), "name")
    _same_length("aabb_ratio", aabb_ratio, len(names), "name")
    ax, made = _one_axes(ax, (12, 4.5))
    x = np.arange(len(names))
    ax.bar(x - 0.2, box_ratio, 0.4, label="paper's box (aligned with θ)")
    ax.bar(x + 0.2, aabb_ratio, 0.4, label="world AABB")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(x, names, rotation=60, ha="right", fontsize=8)
    ax.set_xlabel("configuration")
    ax.set_ylabel("area / exact uncertain-set area [-]")
    ax.set_ylim(0.9, None)
    ax.set_title(f"Over-coverage of the §3.1 box and the world AABB ({len(names)} configurations)")
    ax.legend()
    ax.grid(axis="y", alpha=0.3)
    if made:
        ax.figure.tight_layout()
    return ax


def plot_over_coverage_over_time(series, *, title=None, axes=None):
    """Notebook 02, section 1: over-coverage along the obstacles' trajectories.

    One panel per obstacle (shared axes): its box area / exact area (solid, the obstacle's
    colour) and world AABB area / exact area (dotted, grey) against time.

    Parameters
    ----------
    series : dict
        Obstacle name -> :class:`~ellipse_planner.studies.box_monte_carlo.ConservativenessSeries`
        (anything with ``t`` [s], ``box_ratio`` and ``aabb_ratio`` [-] of equal length).
    title : str, optional
        Title of the top panel (say which uncertainty the series are for).
    axes : sequence of matplotlib.axes.Axes, optional
        One per obstacle.

    Returns
    -------
    ndarray of matplotlib.axes.Axes
    """
    if len(series) == 0:
        raise ValueError("series must hold at least one obstacle (got none)")
    for name, sr in series.items():
        n = np.size(sr.t)
        if np.size(sr.box_ratio) != n or np.size(sr.aabb_ratio) != n:
            raise ValueError(f"series[{name!r}] must have t, box_ratio and aabb_ratio of one "
                             f"length (got {n}, {np.size(sr.box_ratio)}, "
                             f"{np.size(sr.aabb_ratio)})")
    axes, made = _many_axes(axes, len(series), nrows=len(series), ncols=1, figsize=(9, 8.5),
                            sharex=True, sharey=True)
    for i, (ax, (name, sr)) in enumerate(zip(axes, series.items(), strict=True)):
        ax.plot(sr.t, sr.box_ratio, "-", color=f"C{i}", lw=1.6, label=f"{name}: paper's box")
        ax.plot(sr.t, sr.aabb_ratio, ":", color="0.35", lw=1.2, label="world AABB")
        ax.set_ylabel(f"{name}\narea / exact [-]", fontsize=9)
        ax.grid(alpha=0.3)
        # one key per panel: the box's colour is the obstacle's
        ax.legend(ncol=2, fontsize=8, loc="upper right")
    axes[0].set_title(title or "Over-coverage along the obstacles' trajectories")
    axes[-1].set_xlabel("t [s]")
    if made:
        axes[0].figure.tight_layout()
    return axes


def plot_literal_formula_past_90(theta_bound_deg, exact_term, literal_term, *, a, b, config,
                                 literal_box, escape, n_ellipses=30, rng=0, axes=None):
    """Notebook 02, section 2: the paper's closed form read literally past Θ = 90°.

    Left: the rotation term of ``a_RB`` against the rotation bound, exact (the maximum over
    ``|theta_U| <= Theta``) and the paper's ``max{a, sqrt(a² cos²Θ + b² sin²Θ)}``.  Right: the
    paper's Figure 1 drawing (:func:`~ellipse_planner.viz.figures.plot_bounding_box`) of
    ``config`` with the literal formula's box (purple) and the admissible ellipse that
    reaches furthest out of it (orange).

    Parameters
    ----------
    theta_bound_deg : array_like
        Rotation bounds Theta [deg] of the left panel.
    exact_term, literal_term : array_like
        The exact and the literal rotation term [length], one per ``theta_bound_deg``.
    a, b : float
        The semi-axes [length] the left panel is for (its title).
    config : tuple
        ``(a, b, theta, h, k, theta_bound)`` of the right panel (angles in [rad]).
    literal_box : tuple of float
        ``(a_RB, b_RB)`` [length] of the literal formula for ``config``.
    escape : tuple of float
        ``(x_U, y_U, theta_U)`` ([length], [length], [rad]) of the escaping ellipse.
    n_ellipses, rng
        Random admissible ellipses drawn in the right panel, and their seed.
    axes : pair of matplotlib.axes.Axes, optional

    Returns
    -------
    ndarray of matplotlib.axes.Axes
        The two panels.
    """
    tb = _vector(theta_bound_deg, "theta_bound_deg")
    exact_term = _vector(exact_term, "exact_term")
    literal_term = _vector(literal_term, "literal_term")
    _same_length("exact_term", exact_term, tb.size, "theta_bound_deg")
    _same_length("literal_term", literal_term, tb.size, "theta_bound_deg")
    if len(config) != 6:
        raise ValueError(f"config must be (a, b, theta, h, k, theta_bound) (got {len(config)} "
                         "values)")
    if len(literal_box) != 2:
        raise ValueError(f"literal_box must be (a_RB, b_RB) (got {len(literal_box)} values)")
    if len(escape) != 3:
        raise ValueError(f"escape must be (x_U, y_U, theta_U) (got {len(escape)} values)")
    (ax1, ax2), made = _many_axes(axes, 2, nrows=1, ncols=2, figsize=(13, 6))
    ax1.plot(tb, exact_term, lw=2.5, label="exact: max over |θ_U| ≤ Θ (ours)")
    ax1.plot(tb, literal_term, "--", lw=2, label="paper: max{a, √(a²cos²Θ + b²sin²Θ)}")
    ax1.axvline(90, color="0.5", lw=0.8)
    ax1.set_xlabel("Θ [deg]")
    ax1.set_ylabel("rotation term of a_RB [length]")
    ax1.set_title(f"Rotation term of $a_{{RB}}$, (a, b) = ({a:g}, {b:g})")
    ax1.legend()
    ax1.grid(alpha=0.3)

    plot_bounding_box(*config, n_ellipses=n_ellipses, rng=rng, ax=ax2)
    ea, eb, theta = config[0], config[1], config[2]
    box = box_corners(*literal_box, theta)
    ax2.plot(box[:, 0], box[:, 1], color="tab:purple", lw=2, ls="-.",
             label=f"paper, literal: $a_{{RB}}$={literal_box[0]:.4f}, "
                   f"$b_{{RB}}$={literal_box[1]:.4f}")
    xu, yu, tu = escape
    esc = ellipse_points(ea, eb, theta + tu, xu, yu)
    ax2.plot(esc[:, 0], esc[:, 1], color="tab:orange", lw=2,
             label=f"escaping ellipse: θ_U = {np.rad2deg(tu):.1f}°")
    ax2.set_title(ax2.get_title() + "\nthe paper's formula read literally (purple) misses it",
                  fontsize=10)
    ax2.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=8)
    if made:
        ax1.figure.tight_layout()
    return np.array([ax1, ax2], dtype=object)


# --- notebook 03: GA tuning ------------------------------------------------------------------


def plot_ga_convergence(best, mean, *, generations=None, zoom=(2.55, 3.3),
                        settings="paper settings", axes=None):
    """Notebook 03, section 1: best and mean fitness per generation over many GA runs.

    Left the best (blue), right the mean (orange) fitness of each generation (log y, each
    panel its own range): one faint line per run and the median over the runs in black.  An
    inset on the left zooms into the best fitness (linear y, ``zoom``).

    Parameters
    ----------
    best, mean : array_like
        ``(runs, generations)``: each run's history, a finished run's last value carried
        forward (:func:`~ellipse_planner.studies.ga_tuning.padded_history`).
    generations : sequence of int, optional
        Each run's own number of generations; its faint line stops there (default: all).
    zoom : pair of float
        y range of the inset (fitness).
    settings : str
        Which GA settings the runs used (the titles).
    axes : pair of matplotlib.axes.Axes, optional

    Returns
    -------
    ndarray of matplotlib.axes.Axes
        The two panels (the inset is ``axes[0].child_axes[0]``).
    """
    best = np.asarray(best, dtype=float)
    mean = np.asarray(mean, dtype=float)
    if best.ndim != 2 or best.size == 0:
        raise ValueError(f"best must be a non-empty (runs, generations) array (got shape "
                         f"{best.shape})")
    if mean.shape != best.shape:
        raise ValueError(f"mean must have the shape of best {best.shape} (got {mean.shape})")
    runs = best.shape[0]
    if generations is None:
        generations = [best.shape[1]] * runs
    _same_length("generations", generations, runs, "run")
    generations = [int(g) for g in generations]
    if any(not 1 <= g <= best.shape[1] for g in generations):
        raise ValueError(f"generations must lie in [1, {best.shape[1]}] (got {generations})")
    # Each panel its own y range: shared with the mean's (up to thousands), the best's
    # curves (2.6 to 30) were squashed against the bottom.
    axes, _ = _many_axes(axes, 2, nrows=1, ncols=2, figsize=(13, 4.8))
    for ax, key, curves, colour in zip(axes, ("best", "mean"), (best, mean),
                                       ("tab:blue", "tab:orange"), strict=True):
        for row, g in zip(curves, generations, strict=True):  # keyed by the title
            ax.semilogy(row[:g], color=colour, alpha=0.25, lw=0.8)
        ax.semilogy(np.median(curves, axis=0), color="k", lw=2,
                    label=f"median over the {runs} seeds")
        ax.set_xlabel("generation")
        ax.set_title(f"{key} fitness per generation, {settings} (one faint line per seed)",
                     fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    for ax in axes:
        ax.set_ylabel("fitness PL + CF + ||x|| [-]\n(margin-grown boxes; CF is a count)")
    inset = axes[0].inset_axes([0.45, 0.35, 0.5, 0.5])
    inset.plot(best.T, color="tab:blue", alpha=0.25, lw=0.8)
    inset.plot(np.median(best, axis=0), color="k", lw=1.5)
    inset.set_ylim(*zoom)
    inset.set_title("best, zoomed (linear y)", fontsize=8)
    inset.tick_params(labelsize=7)
    return axes


def plot_factor_study(fitness, summaries, paper_levels=None, *, axes=None):
    """Notebook 03, section 2: final fitness per level of each GA setting, one factor at a time.

    One panel per factor, one box per level (the final fitness of its runs); below each box its
    certified runs, median ``nfev`` and median time per run (the box spans the quartiles, the
    orange line is the median).  The paper's level is labelled in red.

    Parameters
    ----------
    fitness : dict
        ``(factor, level) -> final fitness of each run`` [paper objective], NaN for a run that
        is not certified; the factors and levels are drawn in the order of the dict.
    summaries : dict
        ``(factor, level) ->`` :class:`~ellipse_planner.studies.ga_tuning.Summary`, the same
        keys.
    paper_levels : dict, optional
        ``factor -> the paper's level`` (red).
    axes : sequence of matplotlib.axes.Axes, optional
        One per factor.

    Returns
    -------
    ndarray of matplotlib.axes.Axes
    """
    if len(fitness) == 0:
        raise ValueError("fitness must hold at least one (factor, level) (got none)")
    if set(summaries) != set(fitness):
        raise ValueError("summaries must have the keys of fitness "
                         f"(missing {sorted(map(str, set(fitness) - set(summaries)))}, "
                         f"extra {sorted(map(str, set(summaries) - set(fitness)))})")
    paper_levels = paper_levels or {}
    factors = {}
    for factor, level in fitness:
        factors.setdefault(factor, []).append(level)
    axes, _ = _many_axes(axes, len(factors), nrows=1, ncols=len(factors),
                            figsize=(16, 5), sharey=True)
    for ax, (factor, levels) in zip(axes, factors.items(), strict=True):
        ax.boxplot([np.asarray(fitness[factor, lv], dtype=float) for lv in levels],
                   showfliers=True)
        labels = [f"{lv}\n{summaries[factor, lv].certified}/{summaries[factor, lv].n} certified\n"
                  f"nfev {summaries[factor, lv].median_nfev:.0f}\n"
                  f"{summaries[factor, lv].median_seconds:.2f} s" for lv in levels]
        ax.set_xticks(range(1, len(levels) + 1), labels, fontsize=8)
        for tick, lv in zip(ax.get_xticklabels(), levels, strict=True):
            is_paper = factor in paper_levels and lv == paper_levels[factor]
            tick.set_color("tab:red" if is_paper else "k")
        ax.set_title(factor, fontsize=10)
        ax.set_xlabel("level")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("final fitness PL + CF + ||x|| [-]\n(paper objective; CF is a count)")
    runs = max(s.n for s in summaries.values())
    axes[0].figure.suptitle(
        f"Final fitness over {runs} seeds per level (box: quartiles, orange: median; paper's "
        "level in red); below each box: certified runs, median nfev, median time per run",
        fontsize=11)
    return axes


def plot_optimizer_comparison(runs, *, short_names=None, seeds=None, axes=None):
    """Notebook 03, section 3: final fitness and time per run of several optimisers.

    Left a box per optimiser of its runs' final fitness ``fun``, right of their time per run
    ``seconds`` (planning and certification); the box spans the quartiles, the orange line is
    the median.

    Parameters
    ----------
    runs : dict
        Optimiser name -> list of results of :func:`~ellipse_planner.planner.plan` (anything
        with ``fun``, ``seconds`` and ``certified``).
    short_names : sequence of str, optional
        Labels of the time panel (default: the names).
    seeds : str, optional
        Which seeds the runs used (the fitness panel's title), e.g. ``"0-19"``.
    axes : pair of matplotlib.axes.Axes, optional

    Returns
    -------
    ndarray of matplotlib.axes.Axes
    """
    if len(runs) == 0:
        raise ValueError("runs must hold at least one optimiser (got none)")
    for name, rr in runs.items():
        if len(rr) == 0:
            raise ValueError(f"runs[{name!r}] must hold at least one run (got none)")
    names = list(runs)
    short_names = names if short_names is None else [str(s) for s in short_names]
    _same_length("short_names", short_names, len(names), "optimiser")
    axes, _ = _many_axes(axes, 2, nrows=1, ncols=2, figsize=(13, 4.5),
                            gridspec_kw={"width_ratios": [2, 1]})
    ax1, ax2 = axes
    ticks = list(range(1, len(names) + 1))
    ax1.boxplot([[r.fun for r in rr] for rr in runs.values()])
    ax1.set_xticks(ticks, names)
    ax1.set_ylabel("final fitness PL + CF + ||x|| [-]\n(paper objective; CF is a count)")
    n_runs = sum(len(rr) for rr in runs.values())
    n_ok = sum(bool(r.certified) for rr in runs.values() for r in rr)
    certified = "all runs certified" if n_ok == n_runs else f"{n_ok}/{n_runs} runs certified"
    ax1.set_title(f"Final fitness{', seeds ' + seeds if seeds else ''} ({certified}; "
                  "orange: median)", fontsize=10)
    ax1.set_xlabel("optimiser")
    ax1.grid(alpha=0.3)
    ax2.boxplot([[r.seconds for r in rr] for rr in runs.values()])
    ax2.set_xticks(ticks, short_names)
    ax2.set_xlabel("optimiser")
    ax2.set_ylabel("time per run [s]")
    ax2.set_title("Time per run, including certification", fontsize=10)
    ax2.grid(alpha=0.3)
    return axes


def plot_sampled_check_gap(scenario, x, t_fine, f_fine, t_coarse, f_coarse, *, t_fail,
                           obstacle, label="planned path", axes=None):
    """Notebook 03, section 4: a path the paper's sampled check lets through.

    Left: the obstacle function of the path on the paper's grid
    (:func:`~ellipse_planner.viz.figures.plot_obstacle_function`) with the certificate's
    failure time.  Right: a window around that time, the obstacle function on a fine grid
    (blue), the paper's samples (black dots), and where the path is inside the box (red).

    Parameters
    ----------
    scenario : Scenario
    x : array_like
        The path's free parameters.
    t_fine, f_fine : array_like
        Times [s] and obstacle function [length] on the fine grid, in the window.
    t_coarse, f_coarse : array_like
        The same on the paper's grid, in the window.
    t_fail : float
        The certificate's failure time [s].
    obstacle : str
        The obstacle the path enters.
    label : str
        Legend entry of the path in the left panel.
    axes : pair of matplotlib.axes.Axes, optional

    Returns
    -------
    ndarray of matplotlib.axes.Axes
    """
    t_fine, f_fine = _vector(t_fine, "t_fine"), _vector(f_fine, "f_fine")
    t_coarse, f_coarse = _vector(t_coarse, "t_coarse"), _vector(f_coarse, "f_coarse")
    _same_length("f_fine", f_fine, t_fine.size, "t_fine")
    _same_length("f_coarse", f_coarse, t_coarse.size, "t_coarse")
    axes, _ = _many_axes(axes, 2, nrows=1, ncols=2, figsize=(14, 4.5))
    ax1, ax2 = axes
    plot_obstacle_function(scenario, x, ax=ax1, label=label)
    ax1.axvline(t_fail, color="tab:red", ls=":", lw=1,
                label=f"certificate fails at t = {t_fail:.4f} s")
    ax1.legend(loc="lower right", fontsize=8)
    ax2.plot(t_fine, f_fine, color="tab:blue", label=f"f(t) on the fine grid{_step(t_fine)}")
    ax2.plot(t_coarse, f_coarse, "o", color="k",
             label=f"the paper's samples{_step(t_coarse)}")
    ax2.fill_between(t_fine, 0, f_fine, where=f_fine > 0, color="tab:red", alpha=0.4,
                     label="inside the box")
    ax2.axhline(0, color="k", lw=0.8)
    ax2.set_ylim(f_coarse.min() * 1.2, 2.0 * f_fine.max())
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("obstacle function f(t) [length]")
    ax2.set_title(f"around the failure time t = {t_fail:.4f} s ({obstacle}): "
                  "inside the box between two samples", fontsize=10)
    ax2.legend(fontsize=8, loc="lower left")
    ax2.grid(alpha=0.3)
    return axes


# --- notebook 04: robustness -----------------------------------------------------------------


def plot_collisions_against_uncertainty(factors, collided, runs, *, limits=None,
                                        limits_path="robust", ax=None):
    """Notebook 04, section 4: collided runs as the true uncertainty grows, paths fixed.

    One line per ``(path, model)``: the fraction of the runs that collide against the factor
    on the true ``(h, k, Theta)``.  Colour is the path, line style and marker the
    perturbation model.  The design uncertainty (factor 1) is marked, and ``limits`` shades
    the factors between the box certificate's limit and the worst-case (exact set) limit.

    Parameters
    ----------
    factors : array_like
        True uncertainty / planned uncertainty [-].
    collided : dict
        ``(path name, model) -> collided runs at each factor``.
    runs : int
        Runs per study.
    limits : pair of float, optional
        ``(certified_to, safe_to)``: the largest factor at which ``limits_path`` is
        certified against the boxes, and at which no sample lies in an exact uncertain set.
    limits_path : str
        The path ``limits`` belong to (the shade's label).
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    factors = _vector(factors, "factors")
    if len(collided) == 0:
        raise ValueError("collided must hold at least one (path, model) (got none)")
    if not int(runs) >= 1:
        raise ValueError(f"runs must be >= 1 (got {runs!r})")
    for key, counts in collided.items():
        if np.size(counts) != factors.size:
            raise ValueError(f"collided[{key!r}] must hold one count per factor: "
                             f"{factors.size} (got {np.size(counts)})")
    paths = list(dict.fromkeys(p for p, _ in collided))
    models = list(dict.fromkeys(m for _, m in collided))
    if len(models) > len(_STYLES):
        raise ValueError(f"collided must have at most {len(_STYLES)} models (got {len(models)})")
    ax, _ = _one_axes(ax, (12, 5))
    for (name, m), counts in collided.items():
        j = models.index(m)
        frac = [c / runs for c in counts]
        ax.plot(factors, frac, ls=_STYLES[j], marker=_MARKERS[j], color=f"C{paths.index(name)}",
                label=f"{name} path, {m} offsets")
    ax.axvline(1.0, color="k", lw=1, label="design uncertainty (factor 1)")
    if limits is not None:
        certified_to, safe_to = limits
        ax.axvspan(certified_to, safe_to, color="tab:green", alpha=0.15,
                   label=f"{limits_path} path: certified to {certified_to:.3f}, "
                         f"worst case safe to {safe_to:.3f}")
    ax.set_xlabel("true uncertainty / planned uncertainty (factor on h, k, Θ) [-]")
    ax.set_ylabel(f"fraction of the {runs} runs that collide [-]")
    ax.set_title("Collided runs against the true uncertainty, both paths fixed", fontsize=10)
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return ax


# --- notebook 05: beyond the box -------------------------------------------------------------


def plot_safe_set_over_coverage(t, ratios, names, *, axes=None):
    """Notebook 05, section 1: each safe set's area over the exact uncertain set's, over time.

    One panel per obstacle, one line per safe set (the same colour and style in every panel).

    Parameters
    ----------
    t : array_like
        Times [s].
    ratios : dict
        Safe set name -> array ``(obstacles, len(t))`` of safe-set area / exact area [-]
        (:func:`~ellipse_planner.studies.beyond_the_box.area_over_time`, divided).
    names : sequence of str
        The obstacles' names.
    axes : sequence of matplotlib.axes.Axes, optional
        One per obstacle.

    Returns
    -------
    ndarray of matplotlib.axes.Axes
    """
    t = _vector(t, "t")
    names = [str(n) for n in names]
    if len(names) == 0:
        raise ValueError("names must hold at least one obstacle (got none)")
    if len(ratios) == 0 or len(ratios) > len(_STYLES):
        raise ValueError(f"ratios must hold 1 to {len(_STYLES)} safe sets (got {len(ratios)})")
    for s, r in ratios.items():
        if np.shape(r) != (len(names), t.size):
            raise ValueError(f"ratios[{s!r}] must have shape (obstacles, len(t)) = "
                             f"{(len(names), t.size)} (got {np.shape(r)})")
    axes, made = _many_axes(axes, len(names), nrows=1, ncols=len(names), figsize=(16, 3.4),
                            sharey=True)
    for i, (ax, name) in enumerate(zip(axes, names, strict=True)):
        for j, (s, r) in enumerate(ratios.items()):
            ax.plot(t, np.asarray(r)[i], _STYLES[j], color=f"C{j}", lw=2, label=s)
        ax.set_title(name)
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("safe-set area / exact-set area [-]")
    axes[0].legend()
    axes[0].figure.suptitle("Over-coverage of each safe set along the obstacles' trajectories",
                            fontsize=11)
    if made:
        axes[0].figure.tight_layout()
    return axes


def _spread(ax, factors, runs, color, label):
    # Per-seed points (a little apart per safe set) and the interquartile band.
    runs = np.asarray(runs, dtype=float)
    ok = np.where(np.isfinite(runs), runs, np.nan)
    q1, q3 = np.nanpercentile(ok, [25, 75], axis=1)
    ax.fill_between(factors, q1, q3, color=color, alpha=0.15, lw=0, label=f"{label}: IQR")
    width = 0.02 * (np.ptp(factors) or 1.0)
    offsets = np.linspace(-width, width, runs.shape[1]) if runs.shape[1] > 1 else np.zeros(1)
    ax.plot((factors[:, None] + offsets[None, :]).ravel(), ok.ravel(), ".", color=color,
            alpha=0.5, ms=4, label=f"{label}: one seed")


def plot_safe_set_tradeoff_length(tradeoff, safe_sets=("box", "hull"), *, design=None, ax=None):
    """Notebook 05, section 4: the path length of the same runs as
    :func:`plot_safe_set_tradeoff` (median, interquartile band and one point per seed).

    ``tradeoff`` must hold ``"path_length"`` (:func:`~ellipse_planner.studies.beyond_the_box.
    tradeoff`).
    """
    if "factors" not in tradeoff or "path_length" not in tradeoff:
        raise ValueError("tradeoff must hold 'factors' and 'path_length' (got keys "
                         f"{sorted(map(str, tradeoff))})")
    factors = _vector(tradeoff["factors"], "tradeoff['factors']")
    ax, _ = _one_axes(ax, (6.5, 4))
    for s in safe_sets:
        runs = np.asarray(tradeoff["path_length"][s], dtype=float)
        if runs.shape[0] != factors.size:
            raise ValueError(f"tradeoff['path_length'][{s!r}] must hold one row per factor")
        line, = ax.plot(factors, np.median(runs, axis=1), "o-", label=f"{s}: median")
        _spread(ax, factors, runs, line.get_color(), s)
    return _tradeoff_labels(ax, design, "path length PL [length]", "Path length of the same plans")


def plot_safe_set_tradeoff(tradeoff, safe_sets=None, *, design=None, ax=None):
    """Notebook 05, section 4: median certified fitness per safe set as the uncertainty grows,
    with the interquartile band and one point per seed where ``tradeoff`` holds ``"fun"``.

    Parameters
    ----------
    tradeoff : dict
        From :func:`~ellipse_planner.studies.beyond_the_box.tradeoff`: ``"factors"`` [-] and,
        per safe set, the median certified fitness at each factor [paper objective];
        optionally ``"fun"``: ``{safe_set: (factors, seeds)}``, every run's fitness.
    safe_sets : sequence of str, optional
        The safe sets to draw (default: every key but ``"factors"``).
    design : str, optional
        The uncertainty at factor 1 (the x label), e.g. ``"h = k = 0.02, Θ = 10°"``.
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    if "factors" not in tradeoff:
        raise ValueError("tradeoff must hold 'factors' (got keys "
                         f"{sorted(map(str, tradeoff))})")
    factors = _vector(tradeoff["factors"], "tradeoff['factors']")
    safe_sets = [s for s in tradeoff if s not in ("factors", "fun", "path_length")] \
        if safe_sets is None else list(safe_sets)
    if len(safe_sets) == 0:
        raise ValueError("safe_sets must name at least one safe set (got none)")
    for s in safe_sets:
        if s not in tradeoff:
            raise ValueError(f"safe_sets: {s!r} is not in tradeoff (keys "
                             f"{sorted(map(str, tradeoff))})")
        if np.size(tradeoff[s]) != factors.size:
            raise ValueError(f"tradeoff[{s!r}] must hold one value per factor: {factors.size} "
                             f"(got {np.size(tradeoff[s])})")
    ax, _ = _one_axes(ax, (6.5, 4))
    for s in safe_sets:
        spread = "fun" in tradeoff and s in tradeoff["fun"]
        line, = ax.plot(factors, tradeoff[s], "o-", label=f"{s}: median" if spread else s)
        if spread:
            _spread(ax, factors, tradeoff["fun"][s], line.get_color(), s)
    return _tradeoff_labels(ax, design, "certified fitness (paper objective)",
                            "Planning against each safe set as the uncertainty grows")


def _tradeoff_labels(ax, design, ylabel, title):
    """The trade-off plots' axes: the uncertainty factor (``design`` at 1), ``ylabel``."""
    ax.set_xlabel(f"uncertainty factor (1 = {design}) [-]" if design
                  else "uncertainty factor on h, k, Θ [-]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax
