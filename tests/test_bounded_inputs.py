"""No input can exhaust the machine or hang (issue 21, items 11-14): every size has a stated,
checked limit, refused up front in one line; pipes and devices are read in bounded time;
scenarios built in Python are checked as files are; long names are cut in messages."""

import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from ellipse_planner import cli
from ellipse_planner import scenario as scenario_mod
from ellipse_planner.gallery import gallery_scenario, scenario_from_spec
from ellipse_planner.paths import MAX_CONTROL_POINTS, BSplinePath
from ellipse_planner.scenario import (
    MAX_OBSTACLES,
    Obstacle,
    Scenario,
    ScenarioError,
    Sinusoid,
    load_scenario,
    paper_scenario,
)

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "paper_growing.toml")


def _one_line_error(argv, capsys):
    t = time.perf_counter()
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    seconds = time.perf_counter() - t
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    return err[0], seconds


# --- item 11: output targets and pipes -----------------------------------------------------


@pytest.mark.parametrize("target", ["/dev/zero", "/dev/full", "DIR"])
def test_figures_readme_is_checked_before_any_figure(tmp_path, capsys, target):
    # Before: MemoryError tracebacks, and a directory was refused only after all six
    # figures were written (about 19 s).
    out = tmp_path / "figs"
    target = str(tmp_path) if target == "DIR" else target
    line, seconds = _one_line_error(["figures", "--out", str(out), "--readme", target],
                                    capsys)
    assert line.startswith("error: --readme") and seconds < 5
    assert not out.exists() or not any(out.iterdir())


def test_figures_readme_needs_the_markers(tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text("# no markers here\n")
    line, _ = _one_line_error(["figures", "--out", str(tmp_path / "f"), "--readme",
                               str(readme)], capsys)
    assert "marker" in line
    assert readme.read_text() == "# no markers here\n"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="named pipes")
def test_a_named_pipe_without_data_is_refused_in_bounded_time(tmp_path, monkeypatch):
    # Before: it hung, although the docstring said pipes are refused in bounded time.
    monkeypatch.setattr(scenario_mod, "PIPE_TIMEOUT", 0.5)
    fifo = tmp_path / "scene.toml"
    os.mkfifo(fifo)
    t = time.perf_counter()
    with pytest.raises(ScenarioError, match="a pipe that sent no data for 0.5 s"):
        load_scenario(fifo)
    assert time.perf_counter() - t < 5


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="named pipes")
def test_a_named_pipe_with_a_writer_is_read(tmp_path):
    fifo = tmp_path / "scene.toml"
    os.mkfifo(fifo)
    data = open(EXAMPLE, "rb").read()

    def write():
        with open(fifo, "wb") as fh:
            fh.write(data)

    writer = threading.Thread(target=write, daemon=True)
    writer.start()
    time.sleep(0.2)
    assert load_scenario(fifo).obstacles == load_scenario(EXAMPLE).obstacles
    writer.join(5)


# --- item 12: sizes ---------------------------------------------------------------------------


@pytest.mark.parametrize("value", ["1000", "99999999999999999999"])
def test_control_points_beyond_the_limit_are_one_line_naming_it(capsys, value):
    # Before: 1000 ran past 600 s at 3.7 GB; the huge one said "Maximum allowed size
    # exceeded" without naming the option.
    line, seconds = _one_line_error(["plan", "--path", "bspline", "--control-points", value],
                                    capsys)
    assert "control_points" in line and str(MAX_CONTROL_POINTS) in line and seconds < 5


def test_building_a_huge_family_is_refused_at_once():
    t = time.perf_counter()
    with pytest.raises(ValueError, match="control_points must be <="):
        BSplinePath(4, 100_000)  # before: 45 s
    assert time.perf_counter() - t < 1


def test_a_gallery_count_beyond_the_limit_is_refused_at_once(capsys):
    # Before: a 23-digit N was a MemoryError; now every entry is capped by MAX_OBSTACLES.
    line, seconds = _one_line_error(
        ["plan", "--scenario", "gallery:crowd:12345678901234567890123"], capsys)
    assert f"at most {MAX_OBSTACLES}" in line and seconds < 5
    with pytest.raises(ValueError, match=f"at most {MAX_OBSTACLES}"):
        gallery_scenario("crossing", n_obstacles=MAX_OBSTACLES + 1)
    assert len(gallery_scenario("crowd", n_obstacles=MAX_OBSTACLES).obstacles) == \
        MAX_OBSTACLES


def test_a_file_with_too_many_obstacles_is_refused_before_it_is_built(tmp_path):
    # Before: 10^5 obstacles took 63 s and 5.8 GB, then an ArrayMemoryError traceback.
    lines = ["domain = {xmin = 0.0, xmax = 1.0, ymin = 0.0, ymax = 1.0}",
             "start = [0.0, 0.0]", "goal = [1.0, 1.0]", "horizon = 10.0"]
    for i in range(MAX_OBSTACLES + 1):
        lines += ["[[obstacle]]", f'name = "O{i}"', "a = 0.001", "b = 0.001",
                  "x = {c0 = 0.5}", "y = {c0 = 0.5}", "theta = {c0 = 0.0}"]
    path = tmp_path / "many.toml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ScenarioError, match=f"obstacle: at most {MAX_OBSTACLES} obstacles "
                                            f"\\(got {MAX_OBSTACLES + 1}"):
        load_scenario(path)
    with pytest.raises(ValueError, match=f"at most {MAX_OBSTACLES} obstacles"):
        Scenario(obstacles=[Obstacle(f"O{i}", 0.01, 0.01, Sinusoid(0.5), Sinusoid(0.5),
                                     Sinusoid(0.0)) for i in range(MAX_OBSTACLES + 1)])


def test_the_largest_scenario_plans_in_bounded_memory():
    # 1000 obstacles: the limit is set where a plan stays well under 2 GB (measured: 0.45 GB)
    # The peak is this process's own (VmHWM of its address space): ru_maxrss would carry the
    # forking pytest worker's peak across exec, which made it fail after a heavy test there
    # (4.4 GB reported for a plan that takes 0.3 GB).
    code = ("import re; from ellipse_planner import plan; "
            "from ellipse_planner.gallery import gallery_scenario; "
            f"plan(gallery_scenario('crowd', n_obstacles={MAX_OBSTACLES}), rng=0, "
            "population_size=10, max_generations=3, max_attempts=1); "
            "print(re.search(r'VmHWM:\\s+(\\d+) kB', open('/proc/self/status').read())[1])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-500:]
    assert int(out.stdout.split()[-1]) < 2 * 2**20  # [kB]


# --- item 13: scenarios built in Python -------------------------------------------------------


@pytest.mark.parametrize("kw, message", [
    ({"horizon": np.inf}, "Scenario: horizon: must be finite (got inf)"),
    ({"horizon": 0.0}, "Scenario: horizon: must be > 0"),
    ({"domain": (0.0, 1.0, 1.0, 0.0)}, "Scenario: domain.ymax: must be > domain.ymin"),
    ({"goal": (2.0, 2.0)}, "Scenario: goal: (2.0, 2.0) is outside the domain"),
    ({"start": (np.nan, 0.0)}, "Scenario: start[0]: must be finite (got nan)"),
    ({"domain": (0, 1, 0)}, "Scenario: domain: must be (xmin, xmax, ymin, ymax)")])
def test_a_python_built_scenario_is_checked_as_a_file_is(kw, message):
    # Before: horizon=inf gave "collision at t = 0.0547 s with P" for a P 5.6 away, or a
    # 1,873-character ValueError dumping an array.
    with pytest.raises(ValueError) as err:
        Scenario(obstacles=paper_scenario().obstacles, **kw)
    assert str(err.value).startswith(message) and len(str(err.value)) < 200


def test_a_nan_centre_is_refused_when_it_is_built():
    # Before: it ground on to the certificate's work limit.
    with pytest.raises(ValueError, match="Sinusoid.c0: must be finite"):
        Sinusoid(np.nan)
    with pytest.raises(ValueError, match=r"Sinusoid.terms\[0\]\[1\]: must be finite"):
        Sinusoid(0.5, ((0.1, np.inf, 0.0),))
    with pytest.raises(ValueError, match="Obstacle.name: must be a non-empty string"):
        Obstacle("", 0.1, 0.1, Sinusoid(0.5), Sinusoid(0.5), Sinusoid(0.0))
    with pytest.raises(ValueError, match="duplicate name 'A'"):
        o = Obstacle("A", 0.1, 0.1, Sinusoid(0.5), Sinusoid(0.5), Sinusoid(0.0))
        Scenario(obstacles=(o, o))


# --- item 14: long names -------------------------------------------------------------------


def test_a_long_scenario_path_is_cut_in_the_message(tmp_path, capsys):
    # Before: a 5,000-character path was echoed whole.
    long = "/tmp/" + "a" * 5000 + ".toml"
    line, _ = _one_line_error(["plan", "--scenario", long], capsys)
    assert len(line) < 300 and "[...]" in line
    with pytest.raises(ValueError) as err:
        scenario_from_spec("gallery:" + "x" * 5000)
    assert len(str(err.value)) < 300
