"""python -m ellipse_planner: figures, plan, and one-line errors."""

import subprocess
import sys
from pathlib import Path

import pytest

from ellipse_planner.cli import main


def test_figures_command_writes_figure1(tmp_path):
    out = tmp_path / "figs"
    proc = subprocess.run([sys.executable, "-m", "ellipse_planner", "figures", "--out", str(out)],
                          capture_output=True, text=True, env={"MPLBACKEND": "Agg", "PATH": ""})
    assert proc.returncode == 0, proc.stderr
    png = out / "fig1_bounding_box.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 20_000
    assert "fig1_bounding_box.png" in proc.stderr
    # every file was renamed into place: no temporary file is left
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]


def test_figures_to_an_unwritable_place_is_a_one_line_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["figures", "--out", str(blocker)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")


def _run(*args):
    return subprocess.run([sys.executable, "-m", "ellipse_planner", *args], capture_output=True,
                          text=True, env={"MPLBACKEND": "Agg", "PATH": ""})


def test_plan_json_is_one_object_with_the_contract_keys():
    import json

    proc = _run("plan", "--scenario", "paper", "--seed", "3", "--json")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1
    out = json.loads(lines[0])
    for key in ("x", "fun", "path_length", "collisions", "max_obstacle_function", "certified",
                "nit", "nfev", "seconds"):
        assert key in out
    assert out["certified"] is True and out["collisions"] == 0 and len(out["x"]) == 6

    import numpy as np

    from ellipse_planner import Objective, paper_scenario

    assert out["fun"] == Objective(paper_scenario())(np.array(out["x"])[None])[0]


def test_plan_human_summary_and_progress_on_stderr():
    proc = _run("plan", "--seed", "1")
    assert proc.returncode == 0
    assert proc.stdout.startswith("success: certified")
    assert "generation 25: best fitness" in proc.stderr


def test_plan_scenario_file_and_overrides(tmp_path):
    import json

    toml = Path(__file__).parents[1] / "examples" / "paper.toml"
    proc = _run("plan", "--scenario", str(toml), "--h", "0.01", "--k", "0.01",
                "--theta-bound-deg", "5", "--seed", "0", "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["certified"] is True


@pytest.mark.parametrize("args, fragment", [
    (("plan", "--h", "-1"), "--h"),
    (("plan", "--k", "abc"), "--k"),
    (("plan", "--theta-bound-deg", "nan"), "--theta-bound-deg"),
    (("plan", "--seed", "-3"), "--seed"),
    (("plan", "--scenario", "missing.toml"), "missing.toml: no such file"),
    (("plan", "--bogus"), "unrecognized arguments"),
    (("frobnicate",), "invalid choice"),
])
def test_bad_arguments_give_one_line_errors(args, fragment):
    proc = _run(*args)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and fragment in err[0]
    assert proc.stdout == ""


@pytest.mark.parametrize("text, fragment", [
    ("horizon = 10\n[domain\n", "invalid TOML"),
    ("horizon = -1\nstart = [0, 0]\ngoal = [1, 1]\n[domain]\nxmin = 0\nxmax = 1\nymin = 0\n"
     "ymax = 1\n", "horizon"),
    ("horizon = 10\nstart = [0, 0]\ngoal = [2, 1]\n[domain]\nxmin = 0\nxmax = 1\nymin = 0\n"
     "ymax = 1\n", "goal"),
    ("horizon = 10\nstart = [0, 0]\ngoal = [1, 1]\ncolour = 'red'\n[domain]\nxmin = 0\n"
     "xmax = 1\nymin = 0\nymax = 1\n", "colour"),
])
def test_bad_scenario_files_give_one_line_errors(tmp_path, text, fragment):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    proc = _run("plan", "--scenario", str(bad))
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0] and fragment in err[0], err
