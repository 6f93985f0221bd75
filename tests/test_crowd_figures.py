"""The crowd's figures (notebook 07, make figures): they draw what the episode did."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402
from test_crowd import _walkers  # noqa: E402

from ellipse_planner.crowd import Episode, simulate_crowd  # noqa: E402
from ellipse_planner.viz import crowd_figures as CF  # noqa: E402


@pytest.fixture(scope="module")
def episode():
    tracks = _walkers()
    ep = Episode("walkers", 0, 0.0, (0.0, 0.0), (6.0, 0.0), 12.0)
    return tracks, simulate_crowd(tracks, ep, "ours", horizon=2.4, noise=(0.06, 1e-4))


def test_episode_figure_draws_the_path_the_people_and_the_predicted_boxes(episode):
    tracks, res = episode
    ax = CF.plot_episode(tracks, res, moments=(0.0, 2.0))
    # the executed path is drawn exactly (one scatter point per trajectory row)
    offsets = ax.collections[0].get_offsets()
    assert np.allclose(offsets, res.trajectory[:, 1:])
    # every person present at each moment has a box at three look-aheads: 3 people x 3 x 2
    outlines = [line for line in ax.lines if len(line.get_xdata()) == 5]
    assert len(outlines) == 3 * 3 * 2
    assert "reached the goal" in ax.get_title()
    plt.close(ax.figure)


def test_tracks_and_calibration_panels(episode):
    tracks, _ = episode
    axes = CF.plot_tracks([tracks, tracks])
    assert len(axes) == 2 and "3 people" in axes[0].get_title()
    plt.close(axes[0].figure)
    results = {"scenes": {"a": {"calibration": {"2": {"lookahead": [0.4, 0.8],
                                                      "coverage": [0.9, 0.8],
                                                      "nominal": 0.911}}}}}
    ax = CF.plot_calibration(results)
    assert np.allclose(ax.lines[0].get_ydata(), [0.9, 0.8])
    assert np.allclose(ax.lines[1].get_ydata(), 0.911)
    plt.close(ax.figure)


def test_benchmark_bars_are_the_summary_values():
    row = lambda scene, pl, ok, hit, met: {  # noqa: E731
        "scene": scene, "planner": pl, "episodes": 4, "success": ok,
        "episodes_with_moving_collision": hit, "deadline_met": met}
    summary = {f"{s}/{p}": row(s, p, ok, hit, met) for s, p, ok, hit, met in (
        ("eth", "ours", 1.0, 0, 0.99), ("eth", "ompl", 0.75, 1, 1.0),
        ("hotel", "ours", 0.5, 2, 0.9), ("hotel", "ompl", 1.0, 0, None))}
    axes = CF.plot_crowd_benchmark(summary)
    heights = [[b.get_height() for b in ax.patches] for ax in axes]
    # bars by planner, then scene: ours (eth, hotel), then ompl (eth, hotel)
    assert heights[0] == [1.0, 0.5, 0.75, 1.0]
    assert heights[1] == [0.0, 0.5, 0.25, 0.0]
    assert heights[2][:3] == [0.99, 0.9, 1.0] and np.isnan(heights[2][3])
    assert [t.get_text() for t in axes[1].get_legend().get_texts()] == ["ours", "ompl"]
    assert [t.get_text() for t in axes[0].get_xticklabels()] == ["eth", "hotel"]
    # the deadline's axis is zoomed to where its bars end, and its title says so
    assert axes[2].get_ylim()[0] == pytest.approx(0.88) and "axis from 88%" in axes[2].get_title()
    assert axes[0].get_ylim()[0] == 0.0
    plt.close(axes[0].figure)
    # the planners in the order asked for
    axes = CF.plot_crowd_benchmark(summary, planners=["ompl", "ours"])
    assert [b.get_height() for b in axes[0].patches] == [0.75, 1.0, 1.0, 0.5]
    plt.close(axes[0].figure)


def test_the_gif_has_a_frame_per_eight_rows_and_stays_small(episode, tmp_path):
    tracks, res = episode
    path = CF.animate_episode(tracks, res, tmp_path / "e.gif", every=8)
    with Image.open(path) as im:
        assert im.n_frames == len(range(0, res.trajectory.shape[0], 8))
    assert path.stat().st_size < 1_000_000
