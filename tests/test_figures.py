"""The paper figures' functions: the animation is light and legible."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from PIL import Image  # noqa: E402

from ellipse_planner import paper_scenario, plan  # noqa: E402
from ellipse_planner.viz.figures import animate_path  # noqa: E402


def test_animation_frames_palette_and_size(tmp_path):
    sc = paper_scenario()
    x = plan(sc, rng=0, max_generations=5).x
    out = animate_path(sc, x, tmp_path / "a.gif", duration=1.0, fps=4, colors=16)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == 5  # 0, 0.25, ..., 1 s
        assert im.info["duration"] == 250 and im.info.get("loop") == 0
        assert len(im.getpalette()) // 3 <= 256
        colours = im.convert("RGB").getcolors(maxcolors=4096)
        assert colours is not None and len(colours) <= 16
    assert out.stat().st_size < 100_000


def test_animation_shows_the_wait_at_the_goal_by_default(tmp_path):
    # The certificate covers the wait at the goal up to the horizon: so does the animation.
    sc = paper_scenario()
    x = plan(sc, rng=0, max_generations=5).x
    out = animate_path(sc, x, tmp_path / "a.gif", fps=1, colors=8)
    with Image.open(out) as im:
        assert im.n_frames == int(sc.horizon) + 1  # 0, 1, ..., 10 s


def test_beyond_box_figure_titles_keep_apart_and_its_colours_have_a_key():
    # figures/fig_beyond_box.png (issue 23, item 5): titles that ran into each other, no key
    # for the time colours, "planned against the exact".
    import matplotlib.pyplot as plt
    import numpy as np

    from ellipse_planner.safe_sets import SAFE_SETS
    from ellipse_planner.viz.figures import uncertainty_text
    from ellipse_planner.viz.study_figures import plot_safe_set_paths

    sc = paper_scenario()
    x = plan(sc, rng=0, max_generations=5).x
    axes = plot_safe_set_paths(sc, {s: x for s in SAFE_SETS}, highlight="box",
                               uncertainty=uncertainty_text(sc))
    fig = axes[0].figure
    try:
        titles = [ax.get_title() for ax in axes]
        assert [t.splitlines()[0] for t in titles] == [
            "planned against the box (the other figures' safe set)", "planned against the hull",
            "planned against the exact set"]
        assert all(t.splitlines()[1].startswith("fitness ") and "path length" in t
                   for t in titles)
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        boxes = [ax.title.get_window_extent(renderer) for ax in axes]
        for left, right in zip(boxes[:-1], boxes[1:], strict=True):
            assert left.x1 < right.x0, "two panel titles overlap"
        bars = [ax for ax in fig.axes if ax not in list(axes)]
        assert len(bars) == 1 and "time t [s]" in bars[0].get_ylabel()
        assert "h = k = 0.02, Θ = 10°" in fig._suptitle.get_text()
        assert np.isfinite([float(t.split()[1].rstrip(",")) for t in
                            (s.splitlines()[1] for s in titles)]).all()
    finally:
        plt.close(fig)


def test_uncertainty_text_names_constant_bounds_only():
    from pathlib import Path

    from ellipse_planner import gallery_scenario, load_scenario
    from ellipse_planner.viz.figures import uncertainty_text

    assert uncertainty_text(paper_scenario()) == "h = k = 0.02, Θ = 10°"
    assert uncertainty_text(gallery_scenario("crowd", n_obstacles=3, h=0.01, k=0.03,
                                             theta_bound=0.0)) == "h = 0.01, k = 0.03, Θ = 0°"
    growing = load_scenario(Path(__file__).resolve().parents[1] / "examples" / "paper_growing.toml")
    assert uncertainty_text(growing) == "uncertainty per obstacle"  # bounds that change in time
