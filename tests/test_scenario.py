"""Scenario files, trajectories and the paper's scenario (ellipse_planner.scenario)."""

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from ellipse_planner import scenario as scenario_module
from ellipse_planner.scenario import (
    Obstacle,
    Scenario,
    ScenarioError,
    Sinusoid,
    Table,
    get_scenario,
    load_scenario,
    paper_scenario,
    scenario_from_dict,
    scenario_to_toml,
)
from ellipse_planner.uncertainty import Bounded, Growing, Tabulated

PAPER_TOML = Path(__file__).resolve().parents[1] / "examples" / "paper.toml"
TIMES = np.linspace(-3.0, 13.0, 4001)  # [s], beyond the horizon on both sides

HEAD = """\
horizon = 10.0
start = [0.0, 0.0]
goal = [1.0, 1.0]

[domain]
xmin = 0.0
xmax = 1.0
ymin = 0.0
ymax = 1.0

[uncertainty]
h = 0.02
k = 0.02
theta_bound_deg = 10.0
"""

SINE = """
[[obstacle]]
name = "S"
a = 0.12
b = 0.06
x = { c0 = 0.55, terms = [ { A = 0.05, omega = 1.0 } ] }
y = { c0 = 0.45, terms = [ { A = 0.05, omega = 1.0, phi = 0.5 } ] }
theta = { c0_deg = 45.0, terms = [ { A = 1.5, omega = 1.5 } ] }
"""

SAMPLED = """
[[obstacle]]
name = "R"
a = 0.05
b = 0.03
[obstacle.samples]
t = [0.0, 2.0, 5.0]
x = [0.1, 0.5, 0.2]
y = [0.9, 0.5, 0.5]
theta_deg = [0.0, 90.0, 180.0]
"""


def _write(tmp_path, text, name="bad.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _error(path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    return info.value


# --- the paper's scenario -------------------------------------------------------------------


def test_paper_toml_is_paper_scenario_exactly():
    loaded, built = load_scenario(PAPER_TOML), paper_scenario()
    assert loaded == built  # dataclass equality: every float field, every sinusoid term
    assert len(loaded.obstacles) == 5
    for got, want in zip(loaded.obstacles, built.obstacles, strict=True):
        for attr in ("name", "a", "b", "h", "k", "theta_bound"):
            assert getattr(got, attr) == getattr(want, attr), (want.name, attr)
        for g, w in zip(got.nominal(TIMES), want.nominal(TIMES), strict=True):
            np.testing.assert_array_equal(g, w)  # bit for bit, no tolerance
    assert (loaded.domain, loaded.start, loaded.goal, loaded.horizon) == (
        (0.0, 1.0, 0.0, 1.0), (0.0, 0.0), (1.0, 1.0), 10.0)
    assert loaded.meta["source"] == str(PAPER_TOML)
    assert built.meta == {"source": "paper"}


def test_degrees_give_the_paper_offsets_to_the_last_bit():
    assert np.deg2rad(45.0) == np.pi / 4
    assert np.deg2rad(90.0) == np.pi / 2
    assert np.deg2rad(60.0) == np.pi / 3
    e3, e4, e5 = load_scenario(PAPER_TOML).obstacles[2:]
    assert (e3.theta.c0, e4.theta.c0, e5.theta.c0) == (np.pi / 4, np.pi / 2, np.pi / 3)


def test_docstring_example_is_a_valid_file(tmp_path):
    doc = scenario_module.__doc__
    block = doc.split("obstacle of each kind::\n\n", 1)[1].split("\nThe rules:", 1)[0]
    text = "\n".join(line[4:] for line in block.splitlines())
    sc = load_scenario(_write(tmp_path, text, "doc.toml"))
    e3, r1, p1 = sc.obstacles
    assert e3 == paper_scenario().obstacles[2]
    assert isinstance(r1.x, Table) and r1.h == 0.0 and r1.k == 0.02
    np.testing.assert_allclose(r1.theta(np.array([0.0, 2.5, 10.0])), [0.0, np.pi / 4, np.pi])
    assert p1.uncertainty == Growing(h=0.01, k=0.01, theta_bound=float(np.deg2rad(5.0)),
                                     h_rate=0.004, k_rate=0.004,
                                     theta_bound_rate=float(np.deg2rad(2.0)), h_max=0.05)
    assert sc.meta["name"] == "three obstacles"


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"h": -0.1}, "h"), ({"k": np.nan}, "k"), ({"theta_bound": -1e-3}, "theta_bound"),
     ({"h": np.inf}, "h"), ({"theta_bound": np.nan}, "theta_bound")],
)
def test_paper_scenario_rejects_bad_uncertainty(kwargs, name):
    with pytest.raises(ValueError, match=f"^{name} must"):
        paper_scenario(**kwargs)


def test_paper_scenario_rejects_non_numbers():
    with pytest.raises(TypeError, match="^h must be a real number"):
        paper_scenario(h="0.1")
    with pytest.raises(TypeError, match="^k must be a real number"):
        paper_scenario(k=[0.1, 0.2])


def test_paper_scenario_uncertainty_reaches_every_obstacle():
    sc = paper_scenario(h=0.0, k=0.03, theta_bound=0.2)
    assert all((o.h, o.k, o.theta_bound) == (0.0, 0.03, 0.2) for o in sc.obstacles)


# --- valid files ------------------------------------------------------------------------------


def test_sinusoid_and_samples_obstacles(tmp_path):
    sc = load_scenario(_write(tmp_path, HEAD + SINE + SAMPLED, "ok.toml"))
    s, r = sc.obstacles
    assert s.y == Sinusoid(0.45, ((0.05, 1.0, 0.5),))
    assert s.theta == Sinusoid(np.pi / 4, ((1.5, 1.5, 0.0),))
    assert (s.h, s.k, s.theta_bound) == (0.02, 0.02, np.deg2rad(10.0))
    assert r.x == Table((0.0, 2.0, 5.0), (0.1, 0.5, 0.2))
    assert r.theta == Table((0.0, 2.0, 5.0), (0.0, np.pi / 2, np.pi))
    xc, yc, th, a_rb, b_rb = r.box(TIMES)
    assert xc.shape == yc.shape == th.shape == a_rb.shape == b_rb.shape == TIMES.shape


def test_constants_integers_and_overrides(tmp_path):
    text = HEAD.replace("horizon = 10.0", "horizon = 10") + """
[[obstacle]]
name = "C"
a = 1
b = 0.5
theta_bound_deg = 0
h = 0.0
x = 0.5
y = { c0 = 0.25 }
theta = 0.1
"""
    sc = load_scenario(_write(tmp_path, text, "ok.toml"))
    (c,) = sc.obstacles
    assert type(sc.horizon) is float and sc.horizon == 10.0
    assert type(c.a) is float and c.a == 1.0
    assert (c.h, c.k, c.theta_bound) == (0.0, 0.02, 0.0)
    assert (c.x, c.y, c.theta) == (Sinusoid(0.5), Sinusoid(0.25), Sinusoid(0.1))
    assert c.x.speed_bound() == 0.0


def test_zero_obstacles_is_a_valid_problem(tmp_path):
    for text in (HEAD, HEAD.replace("horizon", "obstacle = []\nhorizon")):
        sc = load_scenario(_write(tmp_path, text, "empty.toml"))
        assert sc.obstacles == ()
        assert sc == Scenario(obstacles=())


def test_no_uncertainty_table_when_every_obstacle_has_its_own(tmp_path):
    head = HEAD.split("[uncertainty]")[0]
    text = head + SINE.replace('b = 0.06', 'b = 0.06\nh = 0.1\nk = 0.2\ntheta_bound_deg = 30.0')
    (s,) = load_scenario(_write(tmp_path, text, "ok.toml")).obstacles
    assert (s.h, s.k, s.theta_bound) == (0.1, 0.2, np.deg2rad(30.0))


def test_scenario_from_dict_accepts_tuples_and_names_its_source():
    data = {"horizon": 5.0, "start": (0.5, 0.5), "goal": (1, 1),
            "domain": {"xmin": 0, "xmax": 2, "ymin": 0, "ymax": 2}}
    sc = scenario_from_dict(data)
    assert sc.domain == (0.0, 2.0, 0.0, 2.0) and sc.meta == {"source": "<dict>"}
    with pytest.raises(ScenarioError, match=r"^<dict>: horizon: must be > 0 \(got -5\)$"):
        scenario_from_dict({**data, "horizon": -5})
    with pytest.raises(ScenarioError, match=r"^mine: top level: must be a table"):
        scenario_from_dict([1, 2], source="mine")


# --- invalid files: one case per kind of error ------------------------------------------------


def _sub(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


BAD = {
    # unknown keys, at every level
    "unknown-top": ("colour = 1\n" + HEAD, "colour", "unknown key (allowed: description, "),
    "unknown-domain": (_sub(HEAD, "ymax = 1.0", "ymax = 1.0\nzmax = 1.0"), "domain.zmax",
                       "unknown key"),
    "unknown-uncertainty": (_sub(HEAD, "theta_bound_deg", "theta_bound"),
                            "uncertainty.theta_bound", "unknown key"),
    "unknown-obstacle": (HEAD + _sub(SINE, "a = 0.12", "a = 0.12\nc = 1"), "obstacle[0].c",
                         "unknown key"),
    "unknown-coordinate": (HEAD + _sub(SINE, "c0 = 0.55", "c0_deg = 0.55"),
                           "obstacle[0].x.c0_deg", "unknown key"),
    "unknown-term": (HEAD + _sub(SINE, "omega = 1.0 }", "omega = 1.0, psi = 0.0 }"),
                     "obstacle[0].x.terms[0].psi", "unknown key"),
    "unknown-samples": (HEAD + SAMPLED + "z = [1, 2, 3]\n", "obstacle[0].samples.z",
                        "unknown key"),
    # missing keys
    "missing-top": (_sub(HEAD, "horizon = 10.0\n", ""), "horizon", "missing required key"),
    "missing-domain": (_sub(HEAD, "ymax = 1.0\n", ""), "domain.ymax", "missing required key"),
    "missing-obstacle-key": (HEAD + _sub(SINE, "a = 0.12\n", ""), "obstacle[0].a",
                             "missing required key"),
    "missing-term-key": (HEAD + _sub(SINE, "A = 0.05, omega = 1.0 }", "A = 0.05 }"),
                         "obstacle[0].x.terms[0].omega", "missing required key"),
    "missing-c0": (HEAD + _sub(SINE, "c0_deg = 45.0, ", ""), "obstacle[0].theta.c0",
                   "missing required key (or c0_deg [deg])"),
    "missing-uncertainty": (_sub(HEAD, "k = 0.02\n", "") + SINE, "obstacle[0].k",
                            "missing (give it here or in [uncertainty]"),
    "missing-theta-samples": (HEAD + _sub(SAMPLED, "theta_deg = [0.0, 90.0, 180.0]\n", ""),
                              "obstacle[0].samples.theta", "missing required key"),
    "missing-coordinate": (HEAD + _sub(SINE, "theta = { c0_deg = 45.0, terms = [ { A = 1.5, "
                                             "omega = 1.5 } ] }\n", ""),
                           "obstacle[0].theta", "missing required key (x, y and theta go"),
    # wrong types
    "string-number": (HEAD + _sub(SINE, "a = 0.12", 'a = "0.12"'), "obstacle[0].a",
                      "must be a number (got '0.12')"),
    "boolean-number": (_sub(HEAD, "horizon = 10.0", "horizon = true"), "horizon",
                       "must be a number, not a boolean (got True)"),
    "string-in-array": (HEAD + _sub(SAMPLED, "x = [0.1, 0.5, 0.2]", 'x = [0.1, "a", 0.2]'),
                        "obstacle[0].samples.x[1]", "must be a number (got 'a')"),
    "table-not-array": (HEAD + SINE.replace("[[obstacle]]", "[obstacle]"), "obstacle",
                        "must be an array of tables"),
    "start-not-pair": (_sub(HEAD, "start = [0.0, 0.0]", "start = [0.0, 0.0, 0.0]"), "start",
                       "must be [x, y], two numbers (got 3)"),
    "name-not-string": (HEAD + _sub(SINE, 'name = "S"', "name = 3"), "obstacle[0].name",
                        "must be a non-empty string (got 3)"),
    "empty-name": (HEAD + _sub(SINE, 'name = "S"', 'name = " "'), "obstacle[0].name",
                   "must be a non-empty string"),
    # values out of range
    "negative-axis": (HEAD + SINE + _sub(SAMPLED, "a = 0.05", "a = -0.1"), "obstacle[1].a",
                      "must be >= 0 (got -0.1)"),
    "negative-uncertainty": (HEAD + _sub(SINE, "b = 0.06", "b = 0.06\nk = -0.01"),
                             "obstacle[0].k", "must be >= 0 (got -0.01)"),
    "negative-default-uncertainty": (_sub(HEAD, "h = 0.02", "h = -0.02") + SINE,
                                     "uncertainty.h", "must be >= 0 (got -0.02)"),
    "negative-theta-bound": (_sub(HEAD, "theta_bound_deg = 10.0", "theta_bound_deg = -1"),
                             "uncertainty.theta_bound_deg", "must be >= 0 (got -1)"),
    "nan": (HEAD + _sub(SINE, "b = 0.06", "b = nan"), "obstacle[0].b",
            "must be finite (got nan)"),
    "inf": (HEAD + _sub(SINE, "omega = 1.5", "omega = inf"),
            "obstacle[0].theta.terms[0].omega", "must be finite (got inf)"),
    "start-outside": (_sub(HEAD, "start = [0.0, 0.0]", "start = [-0.1, 0.0]"), "start",
                      "(-0.1, 0.0) is outside the domain [0.0, 1.0] x [0.0, 1.0]"),
    "goal-outside": (_sub(HEAD, "goal = [1.0, 1.0]", "goal = [1.0, 1.5]"), "goal",
                     "is outside the domain"),
    "empty-domain-x": (_sub(HEAD, "xmin = 0.0", "xmin = 1.0"), "domain.xmax",
                       "must be > domain.xmin (got xmin = 1.0, xmax = 1.0)"),
    "inverted-domain-y": (_sub(HEAD, "ymin = 0.0", "ymin = 2.0"), "domain.ymax",
                          "must be > domain.ymin"),
    "zero-horizon": (_sub(HEAD, "horizon = 10.0", "horizon = 0.0"), "horizon",
                     "must be > 0 (got 0.0)"),
    "negative-horizon": (_sub(HEAD, "horizon = 10.0", "horizon = -1"), "horizon",
                         "must be > 0 (got -1)"),
    # samples
    "samples-repeated-time": (HEAD + _sub(SAMPLED, "t = [0.0, 2.0, 5.0]", "t = [0.0, 2.0, 2.0]"),
                              "obstacle[0].samples.t",
                              "must be strictly increasing (t[2] = 2.0 after t[1] = 2.0)"),
    "samples-decreasing-time": (HEAD + _sub(SAMPLED, "t = [0.0, 2.0, 5.0]",
                                            "t = [3.0, 2.0, 5.0]"),
                                "obstacle[0].samples.t", "must be strictly increasing"),
    "samples-lengths": (HEAD + _sub(SAMPLED, "y = [0.9, 0.5, 0.5]", "y = [0.9, 0.5]"),
                        "obstacle[0].samples.y",
                        "must have 3 entries, as many as obstacle[0].samples.t (got 2)"),
    "samples-too-few": (HEAD + SAMPLED.replace("[0.0, 90.0, 180.0]", "[0.0]").replace(
        "[0.0, 2.0, 5.0]", "[0.0]").replace("[0.1, 0.5, 0.2]", "[0.1]").replace(
        "[0.9, 0.5, 0.5]", "[0.9]"), "obstacle[0].samples.t",
        "needs at least 2 samples (got 1)"),
    # trajectory choice
    "both-trajectories": (HEAD + SINE + "[obstacle.samples]\n" + SAMPLED.split(
        "[obstacle.samples]\n")[1], "obstacle[0]", "not both"),
    "no-trajectory": (HEAD + SAMPLED.split("[obstacle.samples]")[0], "obstacle[0]",
                      "missing trajectory: give x, y and theta, or samples"),
    "both-c0": (HEAD + _sub(SINE, "c0_deg = 45.0", "c0_deg = 45.0, c0 = 0.7"),
                "obstacle[0].theta", "give c0 [rad] or c0_deg [deg], not both"),
    "both-theta-samples": (HEAD + SAMPLED + "theta = [0.0, 1.0, 2.0]\n",
                           "obstacle[0].samples", "give theta [rad] or theta_deg [deg]"),
    "duplicate-name": (HEAD + SINE + SINE, "obstacle[1].name",
                       "duplicate name 'S' (first used by obstacle[0])"),
}


@pytest.mark.parametrize(("text", "key", "problem"), BAD.values(), ids=BAD.keys())
def test_bad_file_names_file_and_key_in_one_line(tmp_path, text, key, problem):
    path = _write(tmp_path, text)
    err = _error(path)
    message = str(err)
    assert "\n" not in message
    assert message.startswith(f"{path}: {key}: "), message
    assert problem in message, message
    assert (err.source, err.key) == (str(path), key)
    assert isinstance(err, ValueError)


def test_message_uses_the_path_as_given(tmp_path, monkeypatch):
    (tmp_path / "examples").mkdir()
    _write(tmp_path / "examples", HEAD + SAMPLED.replace("a = 0.05", "a = -0.1"))
    monkeypatch.chdir(tmp_path)
    assert str(_error("examples/bad.toml")) == (
        "examples/bad.toml: obstacle[0].a: must be >= 0 (got -0.1)")


def test_toml_syntax_error(tmp_path):
    path = _write(tmp_path, HEAD + "[[obstacle]]\nname = \n")
    err = _error(path)
    assert re.fullmatch(rf"{re.escape(str(path))}: invalid TOML: .*\(at line \d+, column \d+\)",
                        str(err)), str(err)
    assert err.key is None


def test_duplicate_toml_key_is_a_syntax_error(tmp_path):
    assert ": invalid TOML: " in str(_error(_write(tmp_path, "horizon = 5.0\n" + HEAD)))


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'name = "caf\xe9"\n')
    assert str(_error(path)).startswith(f"{path}: ")


def test_missing_file_and_directory(tmp_path):
    missing = tmp_path / "nope.toml"
    assert str(_error(missing)) == f"{missing}: no such file"
    assert str(_error(tmp_path)).startswith(f"{tmp_path}: cannot read file")


# --- trajectories -----------------------------------------------------------------------------


def test_table_interpolates_linearly_and_holds_its_ends():
    tab = Table([1.0, 2.0, 4.0], [0.0, 1.0, -1.0])
    t = np.array([-5.0, 0.0, 1.0, 1.25, 2.0, 3.0, 3.5, 4.0, 4.5, 100.0])
    np.testing.assert_allclose(tab(t), [0, 0, 0, 0.25, 1, 0, -0.5, -1, -1, -1], atol=1e-15)
    assert tab(2.5).shape == () and tab(t.reshape(2, 5)).shape == (2, 5)
    assert tab.speed_bound() == 1.0
    assert tab == Table((1, 2, 4), np.array([0.0, 1.0, -1.0]))  # stored as tuples of floats
    assert hash(tab) == hash(Table((1.0, 2.0, 4.0), (0.0, 1.0, -1.0)))


@pytest.mark.parametrize(
    ("t", "values", "match"),
    [([0.0], [1.0], "at least 2"), ([0.0, 0.0], [1.0, 2.0], "strictly increasing"),
     ([0.0, 1.0], [1.0], "as many entries"), ([0.0, np.nan], [1.0, 2.0], "finite"),
     ([[0.0, 1.0]], [[1.0, 2.0]], "1-d")],
)
def test_table_rejects_bad_samples(t, values, match):
    with pytest.raises(ValueError, match=match):
        Table(t, values)


def test_obstacle_accepts_tables():
    tab = Table([0.0, 10.0], [0.2, 0.8])
    obs = Obstacle("T", 0.1, 0.05, tab, tab, Table([0.0, 10.0], [0.0, 1.0]), h=0.01)
    xc, yc, th, a_rb, b_rb = obs.box(np.linspace(0, 10, 11))
    np.testing.assert_allclose(xc, np.linspace(0.2, 0.8, 11))
    assert a_rb.shape == (11,)


def _max_finite_difference(f, t):
    return float(np.max(np.abs(np.diff(f(t))) / np.diff(t)))


_finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(_finite, _finite, _finite), min_size=0, max_size=4), _finite)
def test_sinusoid_speed_bound_bounds_finite_differences(terms, c0):
    sin = Sinusoid(c0, tuple(terms))
    t = np.linspace(-7.0, 7.0, 200_001)  # dt = 7e-5 [s]
    assert _max_finite_difference(sin, t) <= sin.speed_bound() * (1 + 1e-9) + 1e-9


def test_single_sinusoid_speed_bound_is_tight():
    sin = Sinusoid(0.3, ((0.05, 2.0, 0.4),))
    t = np.linspace(0.0, 10.0, 100_001)
    assert _max_finite_difference(sin, t) == pytest.approx(sin.speed_bound(), rel=1e-6)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(1e-3, 5.0), _finite), min_size=2, max_size=12))
def test_table_speed_bound_bounds_finite_differences_and_is_attained(steps_values):
    t_knots = np.cumsum([dt for dt, _ in steps_values]) - 3.0
    tab = Table(t_knots, [v for _, v in steps_values])
    # a dense grid through every knot, plus times outside the samples; built segment by
    # segment so that no grid point lies within rounding distance of a knot
    edges = np.concatenate([[t_knots[0] - 2], t_knots, [t_knots[-1] + 2]])
    t = np.unique(np.concatenate([np.linspace(lo, hi, 1001)
                                  for lo, hi in zip(edges[:-1], edges[1:], strict=True)]))
    bound = tab.speed_bound()
    fd = _max_finite_difference(tab, t)
    assert fd <= bound * (1 + 1e-9) + 1e-9
    assert fd >= bound * (1 - 1e-9) - 1e-9  # the steepest segment is sampled end to end


# --- get_scenario -----------------------------------------------------------------------------


def test_get_scenario_paper_and_files(tmp_path):
    assert get_scenario("paper") == paper_scenario()
    assert get_scenario() == paper_scenario()
    assert get_scenario(PAPER_TOML) == paper_scenario()
    assert get_scenario(str(PAPER_TOML)) == paper_scenario()
    with pytest.raises(ScenarioError, match="no such file"):
        get_scenario(tmp_path / "paper")


@pytest.mark.parametrize("spec", ["paper", PAPER_TOML])
def test_get_scenario_overrides_every_obstacle(spec):
    base = get_scenario(spec)
    sc = get_scenario(spec, h=0.05, theta_bound=np.deg2rad(20.0))
    assert all((o.h, o.k, o.theta_bound) == (0.05, 0.02, np.deg2rad(20.0))
               for o in sc.obstacles)
    for got, was in zip(sc.obstacles, base.obstacles, strict=True):
        assert (got.name, got.a, got.b, got.x, got.y, got.theta) == (
            was.name, was.a, was.b, was.x, was.y, was.theta)
    assert sc.meta["overrides"] == {"h": 0.05, "theta_bound": np.deg2rad(20.0)}
    assert sc.meta["source"] == base.meta["source"]
    assert get_scenario(spec, k=0.0) == paper_scenario(k=0.0)
    assert get_scenario(spec, h=0.0, k=0.0, theta_bound=0.0) == paper_scenario(0.0, 0.0, 0.0)


@pytest.mark.parametrize("name", ["h", "k", "theta_bound"])
def test_get_scenario_rejects_bad_overrides(name):
    with pytest.raises(ValueError, match=f"^{name} must be >= 0"):
        get_scenario("paper", **{name: -0.1})
    with pytest.raises(ValueError, match=f"^{name} must not be NaN"):
        get_scenario("paper", **{name: float("nan")})


# --- uncertainty models in files (issue 20) -------------------------------------------------

GROWING_DEFAULT = HEAD.replace("""[uncertainty]
h = 0.02""", """[uncertainty]
model = "growing"
h_rate = 0.01
t_ref = 2.0
h = 0.02""")


def test_growing_default_and_the_obstacles_own_keys_over_it(tmp_path):
    sc = load_scenario(_write(tmp_path, GROWING_DEFAULT + SINE + SAMPLED.replace(
        'b = 0.03\n', 'b = 0.03\nh = 0.005\n')))
    s_, r = sc.obstacles
    tb = float(np.deg2rad(10.0))
    assert s_.uncertainty == Growing(h=0.02, k=0.02, theta_bound=tb, h_rate=0.01, t_ref=2.0)
    assert r.uncertainty == Growing(h=0.005, k=0.02, theta_bound=tb, h_rate=0.01, t_ref=2.0)
    h, k, _ = s_.bounds(np.array([0.0, 2.0, 7.0]))
    np.testing.assert_allclose(h, [0.02, 0.02, 0.07])
    with pytest.raises(ValueError, match="changes with time.*bounds"):
        s_.h  # noqa: B018 (no single number stands for a bound that grows)


def test_obstacle_uncertainty_table_and_its_merging(tmp_path):
    own = SAMPLED + """[obstacle.uncertainty]
model = "table"
t = [0.0, 10.0]
h = [0.0, 0.1]
k = [0.01, 0.01]
theta_bound_deg = [0.0, 30.0]
"""
    sc = load_scenario(_write(tmp_path, HEAD + SINE + own))
    assert sc.obstacles[0].uncertainty == Bounded(0.02, 0.02, float(np.deg2rad(10.0)))
    assert sc.obstacles[1].uncertainty == Tabulated(
        t=(0.0, 10.0), h=(0.0, 0.1), k=(0.01, 0.01), theta_bound=(0.0, float(np.deg2rad(30))))
    # keys left out of the obstacle's table come from [uncertainty] of the same model
    partial = SAMPLED + '[obstacle.uncertainty]\nmodel = "growing"\nk = 0.0\n'
    sc = load_scenario(_write(tmp_path, GROWING_DEFAULT + partial))
    assert sc.obstacles[0].uncertainty == Growing(
        h=0.02, k=0.0, theta_bound=float(np.deg2rad(10.0)), h_rate=0.01, t_ref=2.0)


@pytest.mark.parametrize(("tail", "match"), [
    ('[obstacle.uncertainty]\nmodel = "gaussian"\n',
     r"obstacle\[0\]\.uncertainty\.model: must be one of 'bounded', 'growing', 'table'"),
    ('[obstacle.uncertainty]\nmodel = "growing"\nh_rat = 1.0\n',
     r"obstacle\[0\]\.uncertainty\.h_rat: unknown key"),
    ('[obstacle.uncertainty]\nmodel = "growing"\nh = 0.1\nk = 0.1\n',
     r"obstacle\[0\]\.uncertainty\.theta_bound_deg: missing"),
    ('[obstacle.uncertainty]\nmodel = "growing"\nh = 0.1\nk = 0.1\ntheta_bound_deg = 1.0\n'
     'h_rate = -1.0\n', r"obstacle\[0\]\.uncertainty\.h_rate: must be >= 0"),
    ('[obstacle.uncertainty]\nmodel = "table"\nt = [0.0, 1.0]\nh = [0.0]\nk = [0.0, 0.0]\n'
     'theta_bound_deg = [0.0, 0.0]\n', r"obstacle\[0\]\.uncertainty: h must have one value per"),
    ('[obstacle.uncertainty]\nmodel = "table"\nt = [1.0, 0.0]\nh = [0.0, 0.0]\n'
     'k = [0.0, 0.0]\ntheta_bound_deg = [0.0, 0.0]\n', r"uncertainty: t must increase"),
    ('[obstacle.uncertainty]\nmodel = "growing"\nh = 0.1\nk = 0.1\ntheta_bound_deg = 1.0\n'
     'h_max = 0.05\n', r"h_max = 0.05 is below"),
])
def test_bad_uncertainty_tables_name_the_key(tmp_path, tail, match):
    text = HEAD.split("[uncertainty]")[0] + SAMPLED + tail
    with pytest.raises(ScenarioError, match=match):
        load_scenario(_write(tmp_path, text))


def test_own_keys_and_own_table_are_refused_together(tmp_path):
    text = HEAD + SAMPLED.replace("b = 0.03\n", "b = 0.03\nh = 0.1\n") + (
        '[obstacle.uncertainty]\nh = 0.1\nk = 0.1\ntheta_bound_deg = 1.0\n')
    with pytest.raises(ScenarioError, match=r"obstacle\[0\]\.h: give h, k and theta_bound_deg"):
        load_scenario(_write(tmp_path, text))


@st.composite
def _any_model(draw):
    kind = draw(st.sampled_from(["bounded", "growing", "table"]))
    num = st.floats(0.0, 0.1)
    if kind == "bounded":
        return Bounded(draw(num), draw(num), draw(st.floats(0.0, 3.0)))
    if kind == "growing":
        h = draw(num)
        return Growing(h=h, k=draw(num), theta_bound=draw(st.floats(0.0, 1.0)),
                       h_rate=draw(num), k_rate=draw(num), theta_bound_rate=draw(num),
                       t_ref=draw(st.floats(-1.0, 5.0)),
                       h_max=draw(st.none() | st.floats(h, 1.0)))
    n = draw(st.integers(1, 4))
    col = st.lists(num, min_size=n, max_size=n)
    return Tabulated(t=tuple(np.cumsum(draw(st.lists(st.floats(0.5, 2.0), min_size=n,
                                                       max_size=n)))),
                     h=tuple(draw(col)), k=tuple(draw(col)), theta_bound=tuple(draw(col)))


@settings(max_examples=60, deadline=None)
@given(st.lists(_any_model(), min_size=1, max_size=4), st.booleans())
@example([Tabulated(t=(0.8125, 1.5625), h=(0.0, 0.0), k=(0.0, 0.0),
                    theta_bound=(0.09377568764438382, 0.0))], False)  # found by a make test run
def test_scenario_to_toml_round_trips_every_model(models, shared):
    """Shared models go to [uncertainty], differing ones to each obstacle (bounded ones as
    the obstacle's own keys, the others as [obstacle.uncertainty]); angles read back within
    an ulp of the radians, so the text is a fixed point from the first reading on."""
    base = paper_scenario().obstacles[0]
    if shared:
        models = models[:1] * len(models)
    sc = Scenario(obstacles=tuple(Obstacle(f"O{i}", base.a, base.b, base.x, base.y, base.theta,
                                           uncertainty=m) for i, m in enumerate(models)))
    text = scenario_to_toml(sc)
    back = scenario_from_dict(tomllib.loads(text))
    for o, b in zip(sc.obstacles, back.obstacles, strict=True):
        assert type(b.uncertainty) is type(o.uncertainty)
        t = np.linspace(-1.0, 12.0, 27)
        for x, y in zip(o.bounds(t), b.bounds(t), strict=True):
            # between a table's rows the interpolation carries the rows' ulp: relative to
            # the rows, not to an interpolated value near 0 (0.0078 between 0.094 and 0)
            np.testing.assert_allclose(y, x, rtol=1e-15, atol=2 * np.spacing(np.max(np.abs(x))))
    assert scenario_to_toml(back) == scenario_to_toml(
        scenario_from_dict(tomllib.loads(scenario_to_toml(back))))
    assert ("[uncertainty]" in text) == (len(set(models)) == 1)


def test_boxes_of_many_obstacles_are_each_ones_box_bit_for_bit():
    # scenario_model.boxes evaluates the Sinusoid obstacles with constant bounds together:
    # the same bits as each one's box, for the others too (tables, growing bounds), on any
    # time grid.
    import dataclasses

    from ellipse_planner.gallery import gallery_scenario
    from ellipse_planner.scenario_model import Obstacle, Sinusoid, Table, boxes

    rng = np.random.default_rng(0)

    def wave(n):
        return Sinusoid(rng.uniform(-2, 2), tuple(
            (rng.uniform(0, 0.5), rng.uniform(0, 3), rng.uniform(0, 7)) for _ in range(n)))

    obstacles = [Obstacle(f"o{i}", rng.uniform(1e-3, 0.3), rng.uniform(1e-3, 0.3),
                          wave(rng.integers(0, 3)), wave(rng.integers(0, 3)),
                          wave(rng.integers(0, 3)), h=rng.uniform(0, 0.05),
                          k=rng.uniform(0, 0.05),
                          theta_bound=float(rng.choice([0.0, rng.uniform(0, 3.5)])))
                 for i in range(120)]
    for name in ("crowd", "crossing", "narrow-gap", "paper"):
        obstacles += gallery_scenario(name).obstacles
    walker = obstacles[0]
    obstacles.append(dataclasses.replace(walker, name="walker", x=Table((0.0, 10.0), (0.1, 0.9))))
    obstacles.append(Obstacle("growing", 0.05, 0.02, walker.x, walker.y, walker.theta,
                              uncertainty=Growing(h=0.01, h_rate=0.02, theta_bound_rate=0.1)))
    for t in (np.linspace(0, 10, 1001), np.arange(0, 10.0001, 0.0431), np.array([2.5]),
              rng.uniform(0, 10, 77)):
        stacked = boxes(obstacles, t)
        assert all(arr.shape == (len(obstacles), t.size) for arr in stacked)
        for i, o in enumerate(obstacles):
            for got, want in zip(stacked, o.box(t), strict=True):
                assert got[i].tobytes() == np.broadcast_to(want, t.shape).tobytes(), o.name
