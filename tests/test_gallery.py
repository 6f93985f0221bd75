"""The seeded scenario gallery (ellipse_planner.gallery) and scenario files written from it."""

import json
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ellipse_planner import cli
from ellipse_planner.gallery import (
    GALLERY,
    START_GOAL_CLEARANCE,
    gallery_scenario,
    scenario_from_spec,
)
from ellipse_planner.paths import time_grid
from ellipse_planner.scenario import (
    ScenarioError,
    load_scenario,
    paper_scenario,
    scenario_from_dict,
    scenario_to_toml,
    with_uncertainty,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
RANDOM = ("crossing", "crowd", "narrow-gap")


def box_distance(scenario, point, t):
    """Euclidean distance from ``point`` to every obstacle's box at times ``t``: (O, T)."""
    out = []
    for o in scenario.obstacles:
        xc, yc, th, a_rb, b_rb = o.box(t)
        dx, dy = point[0] - xc, point[1] - yc
        u = np.abs(dx * np.cos(th) + dy * np.sin(th))
        v = np.abs(-dx * np.sin(th) + dy * np.cos(th))
        out.append(np.hypot(np.maximum(u - a_rb, 0.0), np.maximum(v - b_rb, 0.0)))
    return np.array(out)


@pytest.mark.parametrize("name", RANDOM)
def test_same_seed_same_scenario_other_seed_other(name):
    a = gallery_scenario(name, rng=7)
    assert a == gallery_scenario(name, rng=7)
    assert a == gallery_scenario(name, rng=np.random.default_rng(7))
    assert a != gallery_scenario(name, rng=8)


def test_paper_entry_is_the_paper_scenario():
    assert gallery_scenario("paper") == paper_scenario()
    assert gallery_scenario("paper", h=0.01, rng=3) == paper_scenario(h=0.01)
    with pytest.raises(ValueError, match="n_obstacles must be at most 5"):
        gallery_scenario("paper", n_obstacles=6)


@pytest.mark.parametrize("name, n", [("crossing", 1), ("crossing", 7), ("crowd", 1),
                                     ("crowd", 200), ("narrow-gap", 4), ("narrow-gap", 13)])
def test_obstacle_counts(name, n):
    sc = gallery_scenario(name, n_obstacles=n, rng=1)
    assert len(sc.obstacles) == n == sc.meta["n_obstacles"]
    assert len({o.name for o in sc.obstacles}) == n  # names unique, as a file requires


@pytest.mark.parametrize("name, default", [("paper", 5), ("crossing", 8), ("crowd", 20),
                                           ("narrow-gap", 12)])
def test_default_counts(name, default):
    assert len(gallery_scenario(name).obstacles) == default == GALLERY[name].default_n


def test_crossing_has_two_streams_and_the_narrow_gap_two_walls():
    sc = gallery_scenario("crossing", n_obstacles=9, rng=2)
    along_x = [abs(np.cos(o.theta.values[0])) > abs(np.sin(o.theta.values[0]))
               for o in sc.obstacles]
    assert sum(along_x) == 5 and along_x[:5] == [True] * 5
    walls = [o.x.c0 for o in gallery_scenario("narrow-gap", n_obstacles=9).obstacles]
    assert np.allclose(sorted(set(walls)), [1 / 3, 2 / 3]) and walls.count(walls[0]) == 5


def test_crowd_is_a_prefix_of_a_larger_crowd():
    """More obstacles extend the same layout (the scaling benchmark relies on it)."""
    small = gallery_scenario("crowd", n_obstacles=30, rng=4)
    assert gallery_scenario("crowd", n_obstacles=300, rng=4).obstacles[:30] == small.obstacles


@pytest.mark.parametrize("name", RANDOM)
@pytest.mark.parametrize("seed", range(4))
def test_start_and_goal_stay_clear(name, seed):
    n = {"crossing": 30, "crowd": 300, "narrow-gap": 20}[name]
    sc = gallery_scenario(name, n_obstacles=n, rng=seed)
    t = time_grid(sc.horizon, 0.01)
    for point in (sc.start, sc.goal):
        assert box_distance(sc, point, t).min() >= START_GOAL_CLEARANCE


def test_start_and_goal_stay_clear_at_a_larger_uncertainty():
    sc = gallery_scenario("crowd", n_obstacles=200, h=0.05, k=0.03, theta_bound=1.0)
    assert {(o.h, o.k, o.theta_bound) for o in sc.obstacles} == {(0.05, 0.03, 1.0)}
    t = time_grid(sc.horizon, 0.01)
    for point in (sc.start, sc.goal):
        assert box_distance(sc, point, t).min() >= START_GOAL_CLEARANCE


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="name must be one of"):
        gallery_scenario("nope")
    with pytest.raises(ValueError, match="n_obstacles must be an integer >= 4"):
        gallery_scenario("narrow-gap", n_obstacles=3)
    with pytest.raises(ValueError, match="rng must be"):
        gallery_scenario("crowd", rng=-1)
    with pytest.raises(ValueError, match="h must be >= 0"):
        gallery_scenario("crowd", h=-0.1)
    with pytest.raises(ValueError, match="could not place"):
        gallery_scenario("crossing", h=0.5)
    with pytest.raises(ValueError, match="uncertainty is too large"):
        gallery_scenario("narrow-gap", h=0.3)


@pytest.mark.parametrize("name", tuple(GALLERY))
def test_toml_round_trip(name):
    sc = gallery_scenario(name, rng=5)
    back = scenario_from_dict(tomllib.loads(scenario_to_toml(sc)))
    assert back == sc
    assert back.meta["name"] == name


def test_toml_round_trip_of_differing_uncertainty(tmp_path):
    sc = gallery_scenario("crowd", n_obstacles=3)
    sc = replace(sc, obstacles=tuple(replace(o, h=0.001 * i, theta_bound=0.1 + i)
                                     for i, o in enumerate(sc.obstacles)))
    path = tmp_path / "s.toml"
    path.write_text(scenario_to_toml(sc, comment="three obstacles"), encoding="utf-8")
    assert load_scenario(path) == sc
    assert path.read_text(encoding="utf-8").startswith("# three obstacles\n")


def test_toml_refuses_a_mixed_trajectory():
    sc = gallery_scenario("crossing", n_obstacles=1)
    o = sc.obstacles[0]
    mixed = replace(o, theta=paper_scenario().obstacles[0].theta)
    with pytest.raises(ValueError, match="not a mix"):
        scenario_to_toml(replace(sc, obstacles=(mixed,)))


def test_example_files_are_the_gallery_scenarios():
    assert load_scenario(EXAMPLES / "crossing.toml") == gallery_scenario("crossing", rng=0)
    assert load_scenario(EXAMPLES / "paper.toml") == gallery_scenario("paper")


def test_scenario_specs():
    assert scenario_from_spec("paper") == paper_scenario()
    assert scenario_from_spec("gallery:crowd") == gallery_scenario("crowd")
    assert scenario_from_spec("gallery:crowd:7:3") == gallery_scenario("crowd", n_obstacles=7,
                                                                       rng=3)
    assert scenario_from_spec("gallery:crowd::3") == gallery_scenario("crowd", rng=3)
    assert scenario_from_spec(str(EXAMPLES / "crossing.toml"), h=0.0) == \
        with_uncertainty(gallery_scenario("crossing"), h=0.0)
    for bad in ("gallery:", "gallery:nope", "gallery:crowd:1:2:3"):
        with pytest.raises(ValueError, match="expected gallery:NAME"):
            scenario_from_spec(bad)
    with pytest.raises(ValueError, match="SEED must be an integer"):
        scenario_from_spec("gallery:crowd:5:x")
    with pytest.raises(ScenarioError, match="no such file"):
        scenario_from_spec("gallery-crowd")


def test_cli_plans_on_a_gallery_scenario(capsys):
    assert cli.main(["plan", "--scenario", "gallery:crowd:3:1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["certified"] is True
    assert cli.main(["plan", "--scenario", "gallery:nope"]) == 2
    assert "expected gallery:NAME" in capsys.readouterr().err
