"""Slider panels for the notebooks (ipywidgets).

Cheap redraws react to a slider when it is released (``continuous_update=False``); anything
expensive waits for a Run button.  Every factory returns an ``ipywidgets.interactive``: its
``children[:-1]`` are the controls (and the button, if any), ``children[-1]`` the output and
``.result`` the callback's last return value, so a notebook can drive a panel from code and
check that the callback really ran.  Each panel remembers its controls' initial values in
``.defaults``; :func:`reset_panel` puts them back and draws that figure (what a notebook does
after its headless slider check, so a reader meets the panel as the text describes it).
"""

from __future__ import annotations

import time

import numpy as np

from ..geometry import conservativeness, uncertain_box, world_aabb
from ..studies.box_monte_carlo import box_monte_carlo
from .figures import FIGURE1
from .study_figures import plot_uncertain_box

__all__ = ["box_explorer", "box_monte_carlo_panel", "panel_values", "reset_panel", "set_and_run"]

# Slider ranges of the two Figure 1 panels, and the fixed half-width of their plot [length]:
# the exact uncertain set lies within max(a, b) + hypot(h, k) <= 6 + 2.83 of the centre, so
# it always fits; only the box's corners can leave the frame at the most extreme settings.
AXIS_RANGE = (0.5, 6.0)     # a, b [length]
OFFSET_RANGE = (0.0, 2.0)   # h, k [length]
BOX_PANEL_LIMIT = 10.0      # [length]


def _slider(kind, value, lo, hi, step, description, fmt=None):
    import ipywidgets as w

    cls = w.FloatSlider if kind == "float" else w.IntSlider
    opts = dict(value=value, min=lo, max=hi, step=step, description=description,
                continuous_update=False, style={"description_width": "initial"})
    if fmt:
        opts["readout_format"] = fmt
    return cls(**opts)


def _interactive(f, manual=False, **controls):
    """``ipywidgets.interactive(f, **controls)`` (a Run button if ``manual``) that remembers
    the controls' initial values in ``.defaults``."""
    import ipywidgets as w

    options = {"manual": True, "manual_name": "Run"} if manual else {}
    panel = w.interactive(f, options, **controls)
    panel.defaults = panel_values(panel)
    return panel


def panel_values(panel):
    """The current value of every control of an ``interactive`` panel, by name."""
    return {c._kwarg: c.value for c in panel.kwargs_widgets}


def _controls(panel, defaults, start):
    """``defaults`` overridden by ``start``; a ValueError naming the first unknown control."""
    unknown = sorted(set(start) - set(defaults))
    if unknown:
        raise ValueError(f"{panel} has no control {unknown[0]!r}")
    return {**defaults, **start}


def _close_previous(state):
    import matplotlib.pyplot as plt

    if state.get("fig") is not None:
        plt.close(state["fig"])


def box_explorer(*, n_ellipses=40, **start):
    """Sliders for a, b, theta, h, k, theta_bound drawing the paper's Figure 1.

    The plot keeps fixed limits (+-``BOX_PANEL_LIMIT``), so a slider's effect is seen as a
    change of size, and its title gives the box/exact area ratio.  Returns an
    ``ipywidgets.interactive`` whose ``.result`` is a dict with ``a_rb``, ``b_rb``, ``aabb``
    (the world AABB's half-widths) and ``box_ratio`` (box area / exact uncertain-set area).
    """
    import matplotlib.pyplot as plt

    p = {**FIGURE1, **start}
    state = {}

    def draw(a, b, theta_deg, h, k, theta_bound_deg):
        _close_previous(state)
        theta, tb = np.deg2rad(theta_deg), np.deg2rad(theta_bound_deg)
        cons = conservativeness(a, b, theta, h, k, tb, n_psi=1024, rtol=1e-4)
        fig, ax = plt.subplots(figsize=(6.4, 6.4))
        state["fig"] = fig
        plot_uncertain_box(a, b, theta, h, k, tb, n_ellipses=n_ellipses, ax=ax,
                           box_ratio=cons.box_ratio, limit=BOX_PANEL_LIMIT)
        plt.show()
        a_rb, b_rb = uncertain_box(a, b, theta, h, k, tb)
        return {"a_rb": float(a_rb), "b_rb": float(b_rb),
                "aabb": tuple(float(v) for v in world_aabb(a, b, theta, h, k, tb)),
                "box_ratio": cons.box_ratio}

    return _interactive(draw, **_figure1_sliders(p))


def _figure1_sliders(p):
    return dict(
        a=_slider("float", p["a"], *AXIS_RANGE, 0.1, "a"),
        b=_slider("float", p["b"], *AXIS_RANGE, 0.1, "b"),
        theta_deg=_slider("float", float(np.rad2deg(p["theta"])), -180.0, 180.0, 5.0, "θ [deg]"),
        h=_slider("float", p["h"], *OFFSET_RANGE, 0.1, "h"),
        k=_slider("float", p["k"], *OFFSET_RANGE, 0.1, "k"),
        theta_bound_deg=_slider("float", float(np.rad2deg(p["theta_bound"])), 0.0, 180.0, 1.0,
                                "Θ [deg]"),
    )


def box_monte_carlo_panel(*, n=20_000, **start):
    """Run button panel: Monte-Carlo check of the box for one configuration.

    Returns an ``ipywidgets.interactive`` (manual); ``.result`` is the
    :class:`~ellipse_planner.studies.box_monte_carlo.BoxCheck` of the last run.
    """
    import matplotlib.pyplot as plt

    p = {**FIGURE1, **start}
    state = {}

    def run(a, b, theta_deg, h, k, theta_bound_deg, n_ellipses, seed):
        _close_previous(state)
        theta, tb = np.deg2rad(theta_deg), np.deg2rad(theta_bound_deg)
        res = box_monte_carlo(a, b, theta, h, k, tb, n=n_ellipses, rng=seed, corner_fraction=0.5)
        fig, ax = plt.subplots(figsize=(6.4, 6.4))
        state["fig"] = fig
        plot_uncertain_box(a, b, theta, h, k, tb, n_ellipses=60, rng=seed, ax=ax,
                           limit=BOX_PANEL_LIMIT)
        ax.set_title(f"(a, b) = ({a:g}, {b:g}), θ = {theta_deg:g}°, (h, k, Θ) = "
                     f"({h:g}, {k:g}, {theta_bound_deg:g}°), seed {seed}\n"
                     f"{res.n} admissible ellipses: {res.violations} outside the box; "
                     f"tightness u {res.u_ratio:.6f}, v {res.v_ratio:.6f}", fontsize=9)
        plt.show()
        return res

    return _interactive(
        run, manual=True, **_figure1_sliders(p),
        n_ellipses=_slider("int", n, 1000, 200_000, 1000, "ellipses"),
        seed=_slider("int", 0, 0, 99, 1, "seed"),
    )


def set_and_run(panel, **values):
    """Set controls of an ``interactive`` panel by name, press Run if it has one; return result.

    For the headless slider checks in the notebooks: if a callback is dead, ``.result`` does
    not change and the notebook's assert fails without a browser.
    """
    by_name = {c._kwarg: c for c in panel.kwargs_widgets}
    for name, value in values.items():
        widget = by_name.get(name)
        if widget is None:
            raise ValueError(f"panel has no control {name!r}; it has {sorted(by_name)}")
        widget.value = value
    if getattr(panel, "manual_button", None) is not None:
        panel.manual_button.click()
    return panel.result


def reset_panel(panel):
    """Put every control of a panel back at its initial value and draw; return ``.result``.

    For the end of a notebook's headless slider check: the panel then shows its defaults and
    their figure, as the notebook's text describes it.  A Run-button panel runs once; a live
    panel redraws (once more if no control had moved, so there is always a figure).
    """
    defaults = getattr(panel, "defaults", None)
    if defaults is None:
        raise ValueError("panel has no .defaults: make it with a factory of "
                         "ellipse_planner.viz.panels")
    by_name = {c._kwarg: c for c in panel.kwargs_widgets}
    moved = False
    for name, value in defaults.items():
        if by_name[name].value != value:
            by_name[name].value = value
            moved = True
    if getattr(panel, "manual_button", None) is not None:
        panel.manual_button.click()
    elif not moved:
        panel.update()
    return panel.result


def ga_panel(scenario=None, **start):
    """Run button panel: plan the scenario with chosen GA settings (notebook 03).

    Sliders for ``population_size``, ``elite_count``, ``crossover_fraction``, a dropdown for
    ``mutation`` and a ``seed``; each Run calls :func:`~ellipse_planner.planner.plan` (mode
    "certified") on ``scenario`` (default the paper's) and draws the GA's best and mean
    fitness per generation and the planned path.  ``start`` overrides the controls' initial
    values.

    Returns an ``ipywidgets.interactive`` (manual); ``.result`` is the
    :class:`~scipy.optimize.OptimizeResult` of the last run.
    """
    import ipywidgets as w
    import matplotlib.pyplot as plt

    from ..planner import plan
    from ..scenario import paper_scenario
    from .figures import plot_path

    if scenario is None:
        scenario = paper_scenario()
    p = _controls("ga_panel", {"population_size": 40, "elite_count": 2,
                               "crossover_fraction": 0.8, "mutation": "adaptfeasible",
                               "seed": 0}, start)
    state = {}

    def run(population_size, elite_count, crossover_fraction, mutation, seed):
        _close_previous(state)
        res = plan(scenario, rng=seed, population_size=population_size,
                   elite_count=elite_count, crossover_fraction=crossover_fraction,
                   mutation=mutation)
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5.5))
        state["fig"] = fig
        gens = np.arange(res.history["best"].size)
        ax1.semilogy(gens, res.history["mean"], color="tab:orange", label="population mean")
        ax1.semilogy(gens, res.history["best"], color="tab:blue", lw=2, label="best")
        ax1.set_xlabel("generation")
        ax1.set_ylabel("fitness PL + CF + ||x|| [-]\n(margin-grown boxes; CF is a count)")
        ax1.set_title(f"GA convergence (last run of {res.attempts}): {res.nit} generations, "
                      f"{res.nfev} evaluations", fontsize=10)
        ax1.legend()
        ax1.grid(alpha=0.3, which="both")
        plot_path(scenario, res.x, ax=ax2)
        ax2.set_title(f"fitness {res.fun:.4f}, path length {res.path_length:.4f}, "
                      + ("certified" if res.certified else "NOT certified"), fontsize=10)
        plt.show()
        return res

    return _interactive(
        run, manual=True,
        population_size=_slider("int", p["population_size"], 10, 200, 10, "population"),
        elite_count=_slider("int", p["elite_count"], 0, 9, 1, "elite count"),
        crossover_fraction=_slider("float", p["crossover_fraction"], 0.0, 1.0, 0.05,
                                   "crossover fraction", ".2f"),
        mutation=w.Dropdown(options=["adaptfeasible", "gaussian"], value=p["mutation"],
                            description="mutation", style={"description_width": "initial"}),
        seed=_slider("int", p["seed"], 0, 99, 1, "seed"),
    )


__all__ += ["ga_panel"]


def robustness_panel(scenario=None, **start):
    """Run button panel: plan the robust path for a chosen uncertainty and test it (notebook 04).

    Sliders for ``h``, ``k`` [length] and ``theta_bound_deg`` [deg], applied to every obstacle
    of ``scenario`` (default the paper's) both for planning and as the true perturbations'
    bounds; ``runs``, a ``perturbation`` dropdown and a ``seed``.  Each Run plans with
    :func:`~ellipse_planner.planner.plan` (``rng=seed``), runs
    :func:`~ellipse_planner.robustness.robustness` on the planned path (``rng=seed``) and draws
    the path next to the paper's Figure 3.  ``start`` overrides the controls' initial values.

    Returns an ``ipywidgets.interactive`` (manual); ``.result`` is a dict with
    ``collided_runs``, ``max_obstacle_function``, ``runs``, ``perturbation``, ``path_length``,
    ``fun`` and ``certified`` of the last run.
    """
    import ipywidgets as w
    import matplotlib.pyplot as plt

    from ..planner import plan
    from ..robustness import PERTURBATIONS, robustness
    from ..scenario import paper_scenario, with_uncertainty
    from .figures import plot_monte_carlo, plot_path

    base = paper_scenario() if scenario is None else scenario
    p = _controls("robustness_panel", {"h": 0.02, "k": 0.02, "theta_bound_deg": 10.0,
                                       "runs": 500, "perturbation": "constant", "seed": 0},
                  start)
    state = {}

    def run(h, k, theta_bound_deg, runs, perturbation, seed):
        _close_previous(state)
        tb = float(np.deg2rad(theta_bound_deg))
        sc = with_uncertainty(base, h=h, k=k, theta_bound=tb)
        res = plan(sc, rng=seed)
        study = robustness(sc, res.x, runs=runs, perturbation=perturbation, rng=seed,
                           curve_tolerance=np.inf)  # its curves are drawn: exact ones
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(14, 5.0),
                                       gridspec_kw={"width_ratios": [1.0, 1.4]})
        state["fig"] = fig
        plot_path(sc, res.x, ax=ax1)
        ax1.set_title(f"h = {h:g}, k = {k:g}, Θ = {theta_bound_deg:g} deg: path length "
                      f"{res.path_length:.4f}, " + ("certified" if res.certified
                                                    else "NOT certified"), fontsize=10)
        plot_monte_carlo(study, ax=ax2)
        plt.show()
        return {"collided_runs": study.collided_runs,
                "max_obstacle_function": study.max_obstacle_function, "runs": study.runs,
                "perturbation": perturbation, "path_length": float(res.path_length),
                "fun": float(res.fun), "certified": bool(res.certified)}

    return _interactive(
        run, manual=True,
        h=_slider("float", p["h"], 0.0, 0.1, 0.005, "h", ".3f"),
        k=_slider("float", p["k"], 0.0, 0.1, 0.005, "k", ".3f"),
        theta_bound_deg=_slider("float", p["theta_bound_deg"], 0.0, 45.0, 1.0, "Θ [deg]"),
        runs=_slider("int", p["runs"], 100, 2000, 100, "runs"),
        perturbation=w.Dropdown(options=list(PERTURBATIONS), value=p["perturbation"],
                                description="perturbation",
                                style={"description_width": "initial"}),
        seed=_slider("int", p["seed"], 0, 99, 1, "seed"),
    )


__all__ += ["robustness_panel"]


def safe_set_panel(scenario=None, **start):
    """Run button panel: box against hull (and exact) as the uncertainty grows (notebook 05).

    Sliders for ``h``, ``k`` [length] and ``theta_bound_deg`` [deg] applied to every obstacle
    of ``scenario`` (default the paper's), ``n_starts`` (GA starts per plan), a ``safe_sets``
    dropdown ("box, hull" or "box, hull, exact") and a ``seed``.  Each Run plans against each
    safe set with :func:`~ellipse_planner.planner.plan` and draws the paths side by side
    (:func:`~ellipse_planner.viz.study_figures.plot_safe_set_paths`: a colour key for the
    time, the uncertainty and seed in the title).

    Returns an ``ipywidgets.interactive`` (manual); ``.result`` is a dict with each safe
    set's certified ``fun`` (``inf`` if not certified) and ``gain`` (``1 - hull / box``).
    """
    import ipywidgets as w
    import matplotlib.pyplot as plt

    from ..planner import plan
    from ..safe_sets import SAFE_SETS
    from ..scenario import paper_scenario, with_uncertainty
    from .study_figures import plot_safe_set_paths

    base = paper_scenario() if scenario is None else scenario
    # "box, hull", "box, hull, exact", ...: the registered safe sets, in order, two or more.
    names = list(SAFE_SETS)
    choices = [", ".join(names[:i]) for i in range(2, len(names) + 1)]
    p = _controls("safe_set_panel", {"h": 0.02, "k": 0.02, "theta_bound_deg": 10.0,
                                     "n_starts": 1, "safe_sets": "box, hull", "seed": 0},
                  start)
    state = {}

    def run(h, k, theta_bound_deg, n_starts, safe_sets, seed):
        _close_previous(state)
        tb = float(np.deg2rad(theta_bound_deg))
        sc = with_uncertainty(base, h=h, k=k, theta_bound=tb)
        names = [s.strip() for s in safe_sets.split(",")]
        res = {s: plan(sc, rng=seed, safe_set=s, n_starts=n_starts) for s in names}
        starts = f"{n_starts} GA start" + ("s" if n_starts > 1 else "")
        axes = plot_safe_set_paths(
            sc, {s: r.x for s, r in res.items()},
            uncertainty=f"h = {h:g}, k = {k:g}, Θ = {theta_bound_deg:g}°; seed {seed}, {starts}")
        state["fig"] = axes[0].figure
        plt.show()
        out = {s: float(r.fun) if r.certified else float("inf") for s, r in res.items()}
        out["gain"] = 1.0 - out["hull"] / out["box"]
        return out

    return _interactive(
        run, manual=True,
        h=_slider("float", p["h"], 0.0, 0.06, 0.005, "h", ".3f"),
        k=_slider("float", p["k"], 0.0, 0.06, 0.005, "k", ".3f"),
        theta_bound_deg=_slider("float", p["theta_bound_deg"], 0.0, 30.0, 1.0, "Θ [deg]"),
        n_starts=_slider("int", p["n_starts"], 1, 8, 1, "GA starts"),
        safe_sets=w.Dropdown(options=choices, value=p["safe_sets"],
                             description="safe sets", style={"description_width": "initial"}),
        seed=_slider("int", p["seed"], 0, 99, 1, "seed"),
    )


__all__ += ["safe_set_panel"]


ORDER_RANGE = (2, 6)  # notebook 06's panel: orders of the clamped B-spline
CONTROL_POINTS_RANGE = (5, 12)  # and its numbers of control points (at least the order)


def smooth_path_panel(scenario=None, **start):
    """Run button panel: plan a smooth certified path (notebook 06).

    Sliders for the clamped B-spline's ``order`` and ``control_points``, the speed limit
    ``v_max`` [length/s] and a ``seed``; each Run plans a free-arrival, length-minimising
    path on ``scenario`` (default the paper's) with
    :func:`~ellipse_planner.planner.plan` and draws it with the boxes
    (:func:`~ellipse_planner.viz.figures.plot_path`).

    The sliders offer :data:`ORDER_RANGE` and :data:`CONTROL_POINTS_RANGE`.  The panel says
    how the path was found (the lattice seed and refinement, or the GA fallback) and how long
    it took, in the title and a line below; the planner's progress lines appear while a
    fallback runs.

    Returns an ``ipywidgets.interactive`` (manual); ``.result`` is the plan's result.
    """
    import matplotlib.pyplot as plt

    from ..paths import bspline_path
    from ..planner import plan
    from ..scenario import paper_scenario
    from .figures import plot_path

    if scenario is None:
        scenario = paper_scenario()
    p = _controls("smooth_path_panel", {"order": 4, "control_points": 7, "v_max": 1.5,
                                        "seed": 0}, start)
    state = {}

    def run(order, control_points, v_max, seed):
        _close_previous(state)
        control_points = max(control_points, order)  # a clamped spline needs n >= order
        family = bspline_path(scenario, order=order, control_points=control_points)
        t0 = time.perf_counter()
        # The planner's progress (the minimizer fallback starts, then about once a second)
        # goes to the panel's output, so a slow fallback is never a silent greyed-out button.
        res = plan(scenario, rng=seed, path=family, v_max=v_max,
                   progress=lambda msg: print(msg, flush=True))
        seconds = time.perf_counter() - t0
        ax = plot_path(scenario, res.x, path=family, times=(0.0, 2.0, 4.0, 6.0))
        state["fig"] = ax.figure
        how = "GA fallback" if res.fallback else "lattice seed + refinement"
        ax.set_title(f"order {order}, {control_points} control points, v_max {v_max:g}: "
                     f"length {res.path_length:.4f}, arrival {res.t_goal:.2f} s, "
                     + ("certified" if res.certified else "NOT certified")
                     + f"\n{how}, {seconds:.1f} s", fontsize=9)
        print(f"{'planned' if res.success else 'FAILED'} in {seconds:.1f} s by the {how}: "
              f"{res.message}")
        tried = [r for r in (res.seed_routes or []) if r.get("found")]
        if tried:  # why a plan took long: each route refined, and how it ended
            print("routes refined: " + "; ".join(
                f"{r['route']} ({'chosen' if r.get('chosen') else r.get('message', '?')})"
                for r in tried))
        plt.show()
        return res

    return _interactive(
        run, manual=True,
        order=_slider("int", p["order"], *ORDER_RANGE, 1, "order"),
        control_points=_slider("int", p["control_points"], *CONTROL_POINTS_RANGE, 1,
                               "control points"),
        v_max=_slider("float", p["v_max"], 0.3, 3.0, 0.1, "v_max", ".1f"),
        seed=_slider("int", p["seed"], 0, 99, 1, "seed"),
    )


__all__ += ["smooth_path_panel"]


def crowd_panel(**start):
    """Run button panel: one closed-loop episode through a recorded crowd (notebook 07).

    A ``scene`` dropdown (the vendored ETH/UCY scenes), the ``episode`` index
    (:func:`~ellipse_planner.crowd.episodes`, seed 0), the ``planner`` (every registered
    one), the boxes' confidence ``z``, the look-ahead ``horizon`` [s] and the replanning
    period ``replan_every`` [s], and how many ``moments`` of the episode show their predicted
    boxes.  Each Run simulates the episode (:func:`~ellipse_planner.crowd.simulate_crowd`, a
    progress line about once a second) and draws it
    (:func:`~ellipse_planner.viz.crowd_figures.plot_episode`); an episode already simulated
    with the same settings is only drawn again.  ``start`` overrides the controls' initial
    values.

    Returns an ``ipywidgets.interactive`` (manual); ``.result`` is the episode's
    :meth:`~ellipse_planner.crowd.CrowdResult.to_dict` without its trajectory.
    """
    import ipywidgets as w
    import matplotlib.pyplot as plt

    from ..crowd import CROWD_PLANNERS, DEFAULT_HORIZON, episodes, simulate_crowd
    from ..tracks import SCENES
    from .crowd_figures import plot_episode

    p = _controls("crowd_panel", {"moments": 3, "scene": "zara01", "episode": 0,
                                  "planner": "ours", "z": 2.0, "horizon": DEFAULT_HORIZON,
                                  "replan_every": 0.4}, start)
    state = {"episodes": {}}  # the simulated episodes by their settings: a redraw is instant

    def run(moments, scene, z, horizon, replan_every, episode, planner):
        _close_previous(state)
        if replan_every > horizon:
            print(f"the replanning period ({replan_every:g} s) must not exceed the "
                  f"look-ahead ({horizon:g} s)")
            return None
        key = (scene, episode, planner, z, horizon, replan_every)
        again = key in state["episodes"]
        if not again:
            t0 = time.perf_counter()
            last = [t0]

            def say(message):
                if time.perf_counter() - last[0] >= 1.0:  # about one line a second
                    last[0] = time.perf_counter()
                    print(message, flush=True)

            res = simulate_crowd(scene, episodes(scene, episode + 1)[episode], planner, z=z,
                                 horizon=horizon, replan_every=replan_every, progress=say)
            state["episodes"][key] = (res, time.perf_counter() - t0)
        res, seconds = state["episodes"][key]
        fig, ax = plt.subplots(figsize=(9, 6), layout="constrained")
        state["fig"] = fig
        t_end = res.trajectory[-1, 0] - res.trajectory[0, 0]
        plot_episode(scene, res, ax=ax, moments=np.linspace(0.0, t_end, moments + 1)[:-1])
        plt.show()
        print(f"simulated in {seconds:.0f} s" + (" (drawn again from that run)" if again else
              f": {len(res.plan_seconds)} steps, planning {res.plan_seconds_median:.3f} s per "
              f"step in median, {res.deadline_met:.0%} within the {replan_every:g} s "
              f"deadline; fall-backs {res.fallbacks}"))
        out = res.to_dict()
        out.pop("trajectory")
        return out

    style = {"description_width": "initial"}
    # The number of moments drawn comes first: the browser test moves the first slider, and
    # a redraw of the episode already simulated is instant (a simulation takes 7-60 s).
    return _interactive(
        run, manual=True,
        moments=_slider("int", p["moments"], 1, 6, 1, "moments with boxes drawn"),
        scene=w.Dropdown(options=list(SCENES), value=p["scene"], description="scene",
                         style=style),
        z=_slider("float", p["z"], 0.5, 3.0, 0.1, "z (box half-width in σ)"),
        horizon=_slider("float", p["horizon"], 0.8, 4.8, 0.4, "look-ahead [s]"),
        replan_every=_slider("float", p["replan_every"], 0.4, 2.0, 0.4, "replan every [s]"),
        episode=_slider("int", p["episode"], 0, 19, 1, "episode"),
        planner=w.Dropdown(options=list(CROWD_PLANNERS), value=p["planner"],
                           description="planner", style=style),
    )


__all__ += ["crowd_panel"]
