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
