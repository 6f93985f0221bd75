"""Hostile but realistic input to the scenario loader and the command line (issue 12).

Each test is one way a user can feed the loader or ``python -m ellipse_planner`` something
absurd: an endless stream, a file nested too deeply, magnitudes that overflow the geometry,
option values that look like options, Ctrl-C.  The answer is always a one-line error with
exit status 2 (130 for Ctrl-C), never a traceback, a hang or an overflow warning.
"""

import json
import math
import re
import resource
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from ellipse_planner import planner, scenario
from ellipse_planner.cli import main
from ellipse_planner.scenario import (
    MAX_MAGNITUDE,
    MAX_SCENARIO_BYTES,
    Obstacle,
    ScenarioError,
    Sinusoid,
    get_scenario,
    load_scenario,
    paper_scenario,
)

EMPTY = """\
horizon = 10.0
start = [0.0, 0.0]
goal = [1.0, 1.0]

[domain]
xmin = 0.0
xmax = 1.0
ymin = 0.0
ymax = 1.0
"""

OBSTACLE = """
[[obstacle]]
name = "E"
a = 0.1
b = 0.05
h = 0.0
k = 0.0
theta_bound_deg = 0.0
x = { c0 = 0.5, terms = [ { A = 0.05, omega = 1.0 } ] }
y = 0.5
theta = 0.0
"""

SAMPLES = """
[[obstacle]]
name = "R"
a = 0.1
b = 0.05
h = 0.0
k = 0.0
theta_bound_deg = 0.0
[obstacle.samples]
t = [0.0, 5.0]
x = [0.2, 0.8]
y = [0.5, 0.5]
theta = [0.0, 0.0]
"""


def _write(tmp_path, text, name="hostile.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _sub(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


def _cli(capsys, *argv):
    """``main(argv)``'s exit status (argparse's SystemExit included), stdout and stderr."""
    try:
        status = main(list(argv))
    except SystemExit as exc:
        status = exc.code
    except KeyboardInterrupt:
        pytest.fail("KeyboardInterrupt escaped main()")
    out, err = capsys.readouterr()
    return status, out, err


def _one_error_line(err):
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err[:2000]
    return lines[0]


def _no_constants(name):
    raise AssertionError(f"not RFC 8259 JSON: {name}")


def _strict_json(out):
    (line,) = out.splitlines()
    return json.loads(line, parse_constant=_no_constants)


# --- the file: size limit (item 4), deep nesting (item 5), byte-order mark (item 12) --------


def test_size_limit_is_64_mib():
    assert MAX_SCENARIO_BYTES == 64 * 2**20


def test_file_over_the_size_limit_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(scenario, "MAX_SCENARIO_BYTES", 1000)
    path = _write(tmp_path, EMPTY + "#" * (1001 - len(EMPTY)))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value) == f"{path}: too large for a scenario file (over 1000 bytes)"
    ok = _write(tmp_path, EMPTY + "#" * (1000 - len(EMPTY)), "at_limit.toml")
    assert load_scenario(ok).obstacles == ()


def _limit_address_space():
    # 1 GiB of address space: room for Python, numpy and a 64 MiB read, not for the stream.
    resource.setrlimit(resource.RLIMIT_AS, (2**30, 2**30))


def test_dev_zero_is_refused_in_bounded_memory_and_time():
    proc = subprocess.run(
        [sys.executable, "-m", "ellipse_planner", "plan", "--scenario", "/dev/zero"],
        capture_output=True, text=True, timeout=120, preexec_fn=_limit_address_space,
        env={"MPLBACKEND": "Agg", "PATH": "", "OPENBLAS_NUM_THREADS": "1"})
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr == ("error: /dev/zero: too large for a scenario file "
                           "(over 67108864 bytes)\n")
    assert proc.stdout == ""


@pytest.mark.parametrize("opening, closing, depth", [
    ("[", "]", 500), ("[", "]", 6000), ("{a=", "}", 500), ("{a=", "}", 3000),
    ("[{a=", "}]", 500),
], ids=["arrays-500", "arrays-6000", "tables-500", "tables-3000", "mixed-500"])
def test_deep_nesting_is_a_one_line_error_with_status_2(tmp_path, capsys, opening, closing,
                                                          depth):
    path = _write(tmp_path, "start = " + opening * depth + "1" + closing * depth + "\n" + EMPTY)
    assert 1_000 <= path.stat().st_size <= 20_000
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value) == (f"{path}: invalid TOML: arrays or inline tables nested too "
                               f"deeply")
    status, out, err = _cli(capsys, "plan", "--scenario", str(path))
    assert status == 2 and out == ""
    assert _one_error_line(err) == f"error: {info.value}"


def test_a_utf8_bom_is_accepted(tmp_path):
    plain = _write(tmp_path, EMPTY + OBSTACLE, "plain.toml")
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    assert load_scenario(bom) == load_scenario(plain)
    # a byte offset in an encoding error still counts the BOM
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xef\xbb\xbfname = \"caf\xe9\"\n")
    with pytest.raises(ScenarioError, match=r": not UTF-8 text \(invalid continuation byte "
                                            r"at byte 14\)$"):
        load_scenario(bad)


# --- item 11: magnitudes in files and the API -----------------------------------------------


BIG = {
    "axis": (EMPTY + _sub(OBSTACLE, "a = 0.1", "a = 1e300"), "obstacle[0].a", "1e+300"),
    "amplitude": (EMPTY + _sub(OBSTACLE, "A = 0.05", "A = 1e300"),
                  "obstacle[0].x.terms[0].A", "1e+300"),
    "frequency": (EMPTY + _sub(OBSTACLE, "omega = 1.0", "omega = 1e12"),
                  "obstacle[0].x.terms[0].omega", "1000000000000.0"),
    "phase": (EMPTY + _sub(OBSTACLE, "omega = 1.0", "omega = 1.0, phi = -2e6"),
              "obstacle[0].x.terms[0].phi", "-2000000.0"),
    "offset": (EMPTY + _sub(OBSTACLE, "y = 0.5", "y = 1e7"), "obstacle[0].y", "10000000.0"),
    "uncertainty": (EMPTY + _sub(OBSTACLE, "h = 0.0", "h = 1e308"), "obstacle[0].h",
                    "1e+308"),
    "theta-bound": (EMPTY + "[uncertainty]\ntheta_bound_deg = 1e10\n",
                    "uncertainty.theta_bound_deg", "10000000000.0"),
    "horizon": (_sub(EMPTY, "horizon = 10.0", "horizon = 1e9"), "horizon", "1000000000.0"),
    "domain": (_sub(EMPTY, "xmin = 0.0", "xmin = -1e200"), "domain.xmin", "-1e+200"),
    "integer": (_sub(EMPTY, "xmax = 1.0", "xmax = " + "9" * 300), "domain.xmax", "999"),
    "sample": (EMPTY + _sub(SAMPLES, "x = [0.2, 0.8]", "x = [0.2, 8e9]"),
               "obstacle[0].samples.x[1]", "8000000000.0"),
}


@pytest.mark.parametrize(("text", "key", "shown"), BIG.values(), ids=BIG.keys())
def test_absurd_magnitudes_in_a_file_name_the_key(tmp_path, text, key, shown):
    path = _write(tmp_path, text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ScenarioError) as info:
            load_scenario(path)
    assert str(info.value).startswith(
        f"{path}: {key}: must be at most 1e+06 in magnitude (got {shown}"), str(info.value)
    assert "\n" not in str(info.value) and len(str(info.value)) < 250


def test_samples_that_change_too_fast_name_the_key(tmp_path):
    text = EMPTY + _sub(SAMPLES, "t = [0.0, 5.0]", "t = [0.0, 1e-300]")
    path = _write(tmp_path, text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ScenarioError) as info:
            load_scenario(path)
    assert str(info.value) == (
        f"{path}: obstacle[0].samples.x: changes faster than 1e+12 per second between "
        f"t[0] = 0.0 and t[1] = 1e-300")


def test_the_largest_magnitudes_load_and_plan_without_warnings(tmp_path, capsys):
    m = MAX_MAGNITUDE
    sine = _sub(_sub(_sub(_sub(OBSTACLE, "a = 0.1", f"a = {m}"), "h = 0.0", f"h = {m}"),
                     "A = 0.05", f"A = {m}"), "omega = 1.0", f"omega = {m}, phi = {-m}")
    # 2e6 in 1e-5 s: a slope of 2e11, under the 1e12 limit
    samples = _sub(_sub(SAMPLES, "t = [0.0, 5.0]", "t = [0.0, 1e-5]"), "x = [0.2, 0.8]",
                   f"x = [{-m}, {m}]")
    path = _write(tmp_path, EMPTY + sine + samples)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sc = load_scenario(path)
        assert sc.obstacles[0].a == m
        status, out, err = _cli(capsys, "plan", "--scenario", str(path), "--json",
                                "--theta-bound-deg", str(m))
    assert status == 1 and "Warning" not in err, err  # blocked everywhere, but no overflow
    assert _strict_json(out)["certified"] is False


@pytest.mark.parametrize("kwargs, name", [
    ({"h": 1e300}, "h"), ({"k": 2e6}, "k"), ({"theta_bound": 1e7}, "theta_bound"),
])
def test_absurd_uncertainty_arguments_are_refused(kwargs, name):
    for build in (paper_scenario, lambda **kw: get_scenario("paper", **kw)):
        with pytest.raises(ValueError, match=rf"^{name} must be at most 1e\+06 \(got "):
            build(**kwargs)


@pytest.mark.parametrize("attr", ["a", "b", "h", "k", "theta_bound"])
def test_obstacle_refuses_absurd_magnitudes(attr):
    kwargs = {"a": 0.1, "b": 0.1, "h": 0.0, "k": 0.0, "theta_bound": 0.0, attr: 1e300}
    const = Sinusoid(0.0)
    with pytest.raises(ValueError, match=rf"^E\.{attr} must be at most 1e\+06 \(got 1e\+300\)$"):
        Obstacle("E", x=const, y=const, theta=const, **kwargs)


# --- item 8: strict JSON --------------------------------------------------------------------


@pytest.mark.parametrize("command", [("plan",), ("robustness", "--runs", "8")])
def test_json_without_obstacles_is_strict(tmp_path, capsys, command):
    path = _write(tmp_path, EMPTY)
    status, out, err = _cli(capsys, *command, "--scenario", str(path), "--json")
    assert status == 0, err
    got = _strict_json(out)
    assert got["max_obstacle_function"] is None  # -inf: there is no obstacle to approach
    if command[0] == "robustness":
        assert got["nominal_max_obstacle_function"] is None
        assert got["collided_runs"] == 0


def test_json_on_the_largest_domain_is_strict_and_finite(tmp_path, capsys):
    m = MAX_MAGNITUDE
    big = _sub(_sub(_sub(EMPTY, "xmax = 1.0", f"xmax = {m}"), "ymax = 1.0", f"ymax = {m}"),
               "goal = [1.0, 1.0]", f"goal = [{m}, {m}]")
    status, out, err = _cli(capsys, "plan", "--scenario", str(_write(tmp_path, big)), "--json")
    assert status == 0, err
    got = _strict_json(out)
    assert math.isfinite(got["fun"]) and got["fun"] >= math.sqrt(2) * MAX_MAGNITUDE


def test_a_huge_domain_is_refused_rather_than_printed_as_infinity(tmp_path, capsys):
    huge = _sub(_sub(EMPTY, "xmax = 1.0", "xmax = 1e300"), "goal = [1.0, 1.0]",
                "goal = [1e300, 1.0]")
    status, out, err = _cli(capsys, "plan", "--scenario", str(_write(tmp_path, huge)), "--json")
    assert status == 2 and out == ""
    assert "domain.xmax: must be at most 1e+06 in magnitude (got 1e+300)" in _one_error_line(err)


def test_non_finite_results_print_as_null(tmp_path, capsys, monkeypatch):
    real_plan = planner.plan

    def overflowing_plan(*args, **kwargs):
        res = real_plan(*args, **kwargs)
        res.fun = math.inf
        res.path_length = math.nan
        res.x = np.array([*res.x[:-1], -math.inf])
        return res

    monkeypatch.setattr(planner, "plan", overflowing_plan)
    status, out, err = _cli(capsys, "plan", "--scenario", str(_write(tmp_path, EMPTY)),
                            "--json")
    assert status == 0, err
    got = _strict_json(out)
    assert got["fun"] is None and got["path_length"] is None and got["x"][-1] is None
    assert all(isinstance(v, float) for v in got["x"][:-1])


# --- items 6 and 7: runs in bounded memory, progress on stderr ------------------------------


def test_a_billion_runs_are_refused_before_any_work(capsys):
    status, out, err = _cli(capsys, "robustness", "--runs", "1000000000")
    assert (status, out) == (2, "")
    assert _one_error_line(err) == ("error: argument --runs: must be at most 10000000 (got "
                                    "1000000000) (see python -m ellipse_planner robustness "
                                    "--help)")
    status, out, err = _cli(capsys, "robustness", "--runs", "10000001", "--json")
    assert status == 2 and "must be at most 10000000" in _one_error_line(err)


# 1001 runs: batches of 500, 500 and 1 (three reports, as 1200 gave), a sixth cheaper.
PROGRESS_LINE = re.compile(r"^(robust|nominal) path: (\d+)/1001 runs \(\d+% of all\), "
                           r"[\d a-z]+ elapsed, about [\d a-z]+ left$")


@pytest.mark.parametrize("json_mode", [False, True], ids=["human", "json"])
def test_robustness_reports_progress_on_stderr(capsys, json_mode):
    status, out, err = _cli(capsys, "robustness", "--runs", "1001",
                            *(["--json"] if json_mode else []))
    assert status == 0, err
    if json_mode:
        assert _strict_json(out)["runs"] == 1001  # stdout holds the result and nothing else
    progress = [m.groups() for m in map(PROGRESS_LINE.match, err.splitlines()) if m]
    for label in ("robust", "nominal"):
        done = [int(n) for who, n in progress if who == label]
        # the first batch (a first estimate of the time left), the last, in order
        assert done[0] == 500 and done[-1] == 1001 and done == sorted(done), err
    assert len(progress) == len(err.splitlines()) - (0 if json_mode else 3), err


# --- item 9: figures -----------------------------------------------------------------------


def test_an_empty_out_is_refused(tmp_path, capsys, monkeypatch):
    from ellipse_planner.viz.figures import write_figures

    monkeypatch.chdir(tmp_path)
    status, out, err = _cli(capsys, "figures", "--out", "")
    assert (status, out) == (2, "")
    assert _one_error_line(err) == ("error: argument --out: must name a folder (got '') "
                                    "(see python -m ellipse_planner figures --help)")
    with pytest.raises(ValueError, match=r"^out must name a folder \(got an empty string\)$"):
        write_figures("")
    assert list(tmp_path.iterdir()) == []  # nothing written into the current folder


def test_a_dangling_symlink_as_out_is_a_one_line_error(tmp_path, capsys):
    link = tmp_path / "figs"
    link.symlink_to(tmp_path / "gone")
    status, out, err = _cli(capsys, "figures", "--out", str(link))
    assert (status, out) == (2, "")
    assert _one_error_line(err) == (f"error: cannot write figures to '{link}': a dangling "
                                    f"symbolic link (to '{tmp_path / 'gone'}')")


def test_a_file_as_out_is_a_one_line_error_with_status_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    for out_arg, why in ((blocker, "exists and is not a folder"),
                         (blocker / "sub", "Not a directory")):
        status, out, err = _cli(capsys, "figures", "--out", str(out_arg))
        assert (status, out) == (2, "")
        assert _one_error_line(err) == f"error: cannot write figures to '{out_arg}': {why}"


def test_a_figure_is_written_beside_and_renamed_into_place(tmp_path):
    from ellipse_planner.viz.figures import write_figures

    def stop_after_the_first(msg):
        raise KeyboardInterrupt  # after fig1_bounding_box.png, the cheap one

    with pytest.raises(KeyboardInterrupt):
        write_figures(tmp_path, log=stop_after_the_first)
    # The figure and its PDF copy, whole, and no temporary file left beside them.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig1_bounding_box.pdf",
                                                          "fig1_bounding_box.png"]
    assert (tmp_path / "fig1_bounding_box.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "fig1_bounding_box.pdf").read_bytes()[:5] == b"%PDF-"


def test_ctrl_c_while_writing_a_figure_leaves_the_old_file_whole(tmp_path, capsys, monkeypatch):
    from matplotlib.figure import Figure

    written = []

    def interrupted_savefig(self, fname, **kwargs):
        written.append(Path(fname))
        Path(fname).write_bytes(b"half a PNG")
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", interrupted_savefig)
    old = tmp_path / "fig1_bounding_box.png"
    old.write_bytes(b"the previous run's figure")
    status, out, err = _cli(capsys, "figures", "--out", str(tmp_path))
    assert (status, out, err) == (130, "", "interrupted\n")
    # written beside the figure under another name, with the suffix that gives the format
    (tmp,) = written
    assert tmp.parent == tmp_path and tmp.name != old.name and tmp.suffix == ".png"
    assert list(tmp_path.iterdir()) == [old]  # the temporary file is gone
    assert old.read_bytes() == b"the previous run's figure"


# --- item 10: Ctrl-C ------------------------------------------------------------------------


def _interrupt(*args, **kwargs):
    raise KeyboardInterrupt


@pytest.mark.parametrize("argv", [
    ("plan",), ("plan", "--json"), ("robustness", "--runs", "4"), ("figures",),
])
def test_ctrl_c_prints_interrupted_and_exits_130(tmp_path, capsys, monkeypatch, argv):
    from ellipse_planner.viz import figures

    monkeypatch.setattr(planner, "plan", _interrupt)
    monkeypatch.setattr(figures, "write_figures", _interrupt)
    if argv[0] == "figures":
        argv = (*argv, "--out", str(tmp_path / "figs"))
    status, out, err = _cli(capsys, *argv)
    assert (status, out) == (130, "")
    # robustness announces its first step before it is interrupted
    assert err.splitlines()[-1] == "interrupted" and "Traceback" not in err, err
    assert err == "interrupted\n" or argv[0] == "robustness"


# --- items 11 and 12: command-line values ---------------------------------------------------


@pytest.mark.parametrize("option", ["--h", "--k", "--theta-bound-deg"])
@pytest.mark.parametrize("value", ["-inf", "-Infinity", "-1e3", "-2.5E-1", "-nan"])
def test_negative_looking_values_reach_the_option(capsys, option, value):
    status, out, err = _cli(capsys, "plan", option, value)
    assert status == 2 and out == ""
    assert _one_error_line(err).startswith(
        f"error: argument {option}: must be a finite number >= 0 (got {value})")


@pytest.mark.parametrize("option", ["--seed", "--runs"])
def test_negative_looking_integers_reach_the_option(capsys, option):
    status, out, err = _cli(capsys, "robustness", option, "-1e3")
    assert status == 2
    assert _one_error_line(err).startswith(f"error: argument {option}: not an integer: '-1e3'")


@pytest.mark.parametrize("value", ["9" * 5000, "-" + "9" * 4000, "1" * 5000 + ".5"])
@pytest.mark.parametrize("option", ["--seed", "--h"])
def test_a_huge_value_is_not_echoed_in_full(capsys, option, value):
    status, out, err = _cli(capsys, "plan", option, value)
    assert status == 2
    line = _one_error_line(err)
    assert line.startswith(f"error: argument {option}: ") and len(line) < 200, line[:300]
    assert "..." in line


@pytest.mark.parametrize("command", ["plan", "robustness", "figures"])
def test_unrecognized_arguments_point_to_the_subcommand_help(capsys, command):
    status, out, err = _cli(capsys, command, "--bogus", "x")
    assert status == 2 and out == ""
    assert _one_error_line(err) == (f"error: unrecognized arguments: --bogus x "
                                    f"(see python -m ellipse_planner {command} --help)")


@pytest.mark.parametrize("option", ["--h", "--k", "--theta-bound-deg"])
@pytest.mark.parametrize("value", ["1e308", "1000001"])
def test_absurd_uncertainty_options_are_refused(capsys, option, value):
    status, out, err = _cli(capsys, "plan", option, value)
    assert status == 2 and out == ""
    assert _one_error_line(err).startswith(
        f"error: argument {option}: must be at most 1e+06 (got {value})")
