"""python -m ellipse_planner: figures, plan, and one-line errors.

Most tests call ``main(argv)`` in this process: the same parser and code as the command, a
second faster each.  A few run ``python -m ellipse_planner`` in a fresh process, for what only a
process shows: its exit status and that nothing else reaches its stdout or stderr.
"""

import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from ellipse_planner import Objective, cli, paper_scenario
from ellipse_planner.cli import main
from ellipse_planner.studies.reproduction import README_MARKERS

# What `figures` writes: the paper's figures with a PDF copy, the path and its animation, the
# three safe sets side by side, and the reproduction table.
FIGURE_FILES = {
    "fig1_bounding_box.png", "fig1_bounding_box.pdf",
    "fig2_obstacle_function.png", "fig2_obstacle_function.pdf",
    "fig3_monte_carlo_500.png", "fig3_monte_carlo_500.pdf",
    "fig_path.png", "fig_path.pdf",
    "path_animation.gif", "fig_beyond_box.png", "reproduction.md",
}
CROWD_FILES = {"crowd_episode.gif", "fig_crowd_calibration.png"}  # write_crowd_figures
MAGIC = {".png": b"\x89PNG\r\n\x1a\n", ".pdf": b"%PDF-", ".gif": b"GIF8",
         ".md": b"Reproduction (paper vs ours)"}


def _main(capsys, *argv):
    """``main(argv)``'s exit status (argparse's SystemExit included), stdout and stderr."""
    try:
        status = main(list(argv))
    except SystemExit as exc:
        status = exc.code
    out, err = capsys.readouterr()
    return status, out, err


def _run(*args):
    return subprocess.run([sys.executable, "-m", "ellipse_planner", *args], capture_output=True,
                          text=True, env={"MPLBACKEND": "Agg", "PATH": ""})


@pytest.fixture(scope="module")
def figures_run(tmp_path_factory):
    """The one run of the whole ``figures`` command (every figure is drawn: about 30 s on 2
    cores at load 3), into a fresh folder and a small README: its exit status, stdout, stderr,
    folder and README."""
    tmp = tmp_path_factory.mktemp("figures")
    start, end = README_MARKERS
    readme = tmp / "README.md"
    readme.write_text(f"intro\n{start}\nold table\n{end}\noutro\n", encoding="utf-8")
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        status = main(["figures", "--out", str(tmp / "figs"), "--readme", str(readme)])
    return SimpleNamespace(status=status, stdout=stdout.getvalue(), err=stderr.getvalue(),
                           out=tmp / "figs", readme=readme)


@pytest.mark.slow
def test_figures_command_writes_every_figure_and_the_table(figures_run):
    # The figure functions' own tests draw from cheaper data.
    run, out = figures_run, figures_run.out
    assert run.status == 0, run.err
    # every file, renamed into place: no temporary file is left
    assert {p.name for p in out.iterdir()} == FIGURE_FILES | CROWD_FILES
    for name in FIGURE_FILES | CROWD_FILES:
        path = out / name
        assert path.read_bytes().startswith(MAGIC[path.suffix]), name
        logged = f"wrote {path.with_suffix('.png')} and its .pdf" if name.endswith(".pdf") \
            else f"wrote {path}"
        assert logged in run.err, name
    assert (out / "fig1_bounding_box.png").stat().st_size > 20_000
    # the table on stdout is the one in reproduction.md and the one spliced into the README
    table = "\n".join(line for line in run.stdout.splitlines() if line.startswith("|"))
    assert table.count("\n") >= 5
    assert table in (out / "reproduction.md").read_text(encoding="utf-8")
    start, end = README_MARKERS
    assert run.readme.read_text(encoding="utf-8") == f"intro\n{start}\n{table}\n{end}\noutro\n"


def test_figures_are_the_committed_ones_byte_for_byte(figures_run):
    # `make figures` on a clean clone leaves `git status` clean (issue 18): no file holds a
    # date or a timing, and figures/ is what the code draws.  The committed files were written
    # by another process at another time, so this also shows that two runs give the same
    # bytes (a second run here cost 11-13 s).  After a change to a figure: run `make figures`.
    committed = Path(__file__).resolve().parents[1] / "figures"
    stale = sorted(name for name in FIGURE_FILES | CROWD_FILES
                   if (figures_run.out / name).read_bytes() != (committed / name).read_bytes())
    assert not stale, f"figures/ differs from what `figures` writes: {stale} (run make figures)"
    for path in figures_run.out.glob("*.pdf"):
        assert b"/CreationDate" not in path.read_bytes(), path.name
    for path in figures_run.out.glob("*.png"):
        with Image.open(path) as im:
            assert set(im.text) == {"Software"}, (path.name, im.text)  # matplotlib's version


def test_figures_to_an_unwritable_place_is_a_one_line_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["figures", "--out", str(blocker)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")


def test_plan_json_is_one_object_with_the_contract_keys():
    # In a process of its own: stdout holds the JSON line and nothing else.
    proc = _run("plan", "--scenario", "paper", "--seed", "3", "--json")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1
    out = json.loads(lines[0])
    for key in ("x", "fun", "path_length", "collisions", "max_obstacle_function", "certified",
                "nit", "nfev", "seconds"):
        assert key in out
    assert out["certified"] is True and out["collisions"] == 0 and len(out["x"]) == 6
    assert out["fun"] == Objective(paper_scenario())(np.array(out["x"])[None])[0]


def test_plan_human_summary_and_progress_on_stderr(capsys):
    status, out, err = _main(capsys, "plan", "--seed", "1")
    assert status == 0
    assert out.startswith("success: certified")
    assert "generation 25: best fitness" in err


def test_plan_scenario_file_and_overrides(capsys):
    toml = Path(__file__).parents[1] / "examples" / "paper.toml"
    status, out, err = _main(capsys, "plan", "--scenario", str(toml), "--h", "0.01", "--k",
                             "0.01", "--theta-bound-deg", "5", "--seed", "0", "--json")
    assert status == 0, err
    assert json.loads(out)["certified"] is True


BAD_ARGUMENTS = [
    (("plan", "--h", "-1"), "--h"),
    (("plan", "--k", "abc"), "--k"),
    (("plan", "--theta-bound-deg", "nan"), "--theta-bound-deg"),
    (("plan", "--seed", "-3"), "--seed"),
    (("plan", "--scenario", "missing.toml"), "missing.toml: no such file"),
    (("plan", "--bogus"), "unrecognized arguments"),
    (("frobnicate",), "invalid choice"),
]


@pytest.mark.parametrize("args, fragment", BAD_ARGUMENTS)
def test_bad_arguments_give_one_line_errors(capsys, args, fragment):
    status, out, err = _main(capsys, *args)
    assert status == 2
    err = err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and fragment in err[0]
    assert out == ""


BAD_SCENARIOS = [
    ("horizon = 10\n[domain\n", "invalid TOML"),
    ("horizon = -1\nstart = [0, 0]\ngoal = [1, 1]\n[domain]\nxmin = 0\nxmax = 1\nymin = 0\n"
     "ymax = 1\n", "horizon"),
    ("horizon = 10\nstart = [0, 0]\ngoal = [2, 1]\n[domain]\nxmin = 0\nxmax = 1\nymin = 0\n"
     "ymax = 1\n", "goal"),
    ("horizon = 10\nstart = [0, 0]\ngoal = [1, 1]\ncolour = 'red'\n[domain]\nxmin = 0\n"
     "xmax = 1\nymin = 0\nymax = 1\n", "colour"),
]


@pytest.mark.parametrize("text, fragment", BAD_SCENARIOS)
def test_bad_scenario_files_give_one_line_errors(tmp_path, capsys, text, fragment):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    status, out, err = _main(capsys, "plan", "--scenario", str(bad))
    assert status == 2
    err = err.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0] and fragment in err[0], err


@pytest.mark.parametrize("args, fragment", [
    BAD_ARGUMENTS[0],  # argparse's own error, its exit status
    BAD_ARGUMENTS[-1],  # a bad subcommand, from the top-level parser
    BAD_ARGUMENTS[4],  # a scenario file that is not there: main returns 2
], ids=["option", "command", "scenario"])
def test_bad_arguments_exit_2_from_the_process(args, fragment):
    proc = _run(*args)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and fragment in err[0]
    assert proc.stdout == ""


def test_robustness_progress_is_a_line_per_ten_percent_with_one_estimate(capsys, monkeypatch):
    # Issue 23, item 7: 2e6 runs printed 573 lines (one a second), and the time left
    # restarted for the nominal path ("about 0 s left" halfway).
    clock = iter(range(10**7))
    monkeypatch.setattr(cli.time, "perf_counter", lambda: float(next(clock)) * 1e-3)
    runs = 2_000_000
    for report in cli._runs_progress(["robust path", "nominal path"], runs):
        for done in range(500, runs + 1, 500):
            report(done, runs)
    lines = capsys.readouterr().err.splitlines()
    assert 10 <= len(lines) <= 12, lines  # the first batch, each 10 %, the end
    shares = [int(line.split("(")[1].split("%")[0]) for line in lines]
    assert shares == sorted(shares) and shares[-1] == 100
    assert lines[0].startswith("robust path: 500/2000000 runs")
    first_nominal = next(line for line in lines if line.startswith("nominal"))
    assert int(first_nominal.split("(")[1].split("%")[0]) > 50  # one estimate, not restarted
    assert lines[-1].startswith("nominal path: 2000000/2000000 runs (100% of all)")


def test_the_fitness_line_names_each_term_with_its_value(capsys):
    # Issue 23, item 7: "fitness 2.684266 = path length 1.548423 + collisions 0 + norm".
    import re

    assert cli.main(["plan"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("fitness"))
    m = re.match(r"fitness ([\d.]+) = path length ([\d.]+) \+ collisions (\d+) \+ "
                 r"norm \|\|x\|\| ([\d.]+);", line)
    assert m, line
    fun, pl, cf, norm = map(float, m.groups())
    assert abs(pl + cf + norm - fun) < 2e-6
    assert cli.main(["plan", "--objective", "length", "--minimizer", "de"]) in (0, 1)
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("fitness"))
    assert "norm" not in line and "path length" in line
