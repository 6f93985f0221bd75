"""The reproduction table: computed whole, written to figures/, and the README shows that file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ellipse_planner.studies.reproduction import (
    README_MARKERS,
    reproduction_rows,
    splice_readme,
)

ROOT = Path(__file__).resolve().parents[1]


def _readme_table():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start, end = README_MARKERS
    return text.split(start)[1].split(end)[0].strip()


def test_readme_shows_the_committed_reproduction_file():
    committed = (ROOT / "figures" / "reproduction.md").read_text(encoding="utf-8")
    table = "\n".join(line for line in committed.splitlines() if line.startswith("|"))
    assert _readme_table() == table
    # The rows that need no plan are the paper's Figure 1 and its area ratios, as computed.
    assert "| (6.4142, 3.9552) | (6.4142, 3.9552) |" in table
    assert "| 1.1820 (exact area 85.8553) |" in table and "| 1.4545 |" in table
    # No timing: a regenerated table would differ from run to run (issue 18, item 4).
    assert " ms |" not in table and "varies with the machine" not in table


def test_rows_come_from_the_results_given():
    class Planned:
        max_obstacle_function, t_max_obstacle_function = -0.0123, 4.56
        path_length, fun = 1.5, 2.5

    class Study:
        runs, collided_runs, max_obstacle_function = 300, 7, 0.0021

    rows = reproduction_rows(Planned(), Study(), Study(), continuous_max=(-0.00074, 6.386))
    ours = {q: o for q, _, o in rows}
    assert "-0.0123 at t = 4.56 s" in ours.values()
    assert "max 0.0021; 7/300 runs collide" in ours.values()
    assert "1.5000 / 2.5000" in ours.values() and "-0.00074 at t = 6.386 s" in ours.values()
    assert len(reproduction_rows(Planned(), Study())) == len(rows) - 2


def test_splice_replaces_only_the_marked_block():
    start, end = README_MARKERS
    text = f"intro\n{start}\nold\n{end}\noutro\n"
    assert splice_readme(text, "| new |") == f"intro\n{start}\n| new |\n{end}\noutro\n"
    with pytest.raises(ValueError, match="marker"):
        splice_readme("no markers here", "| x |")


def test_continuous_maximum_is_above_every_sample_and_matches_a_fine_grid(paper_plan):
    from ellipse_planner import Objective, paper_scenario

    sc = paper_scenario()
    x = paper_plan.x
    obj = Objective(sc)
    f_max, t_max = obj.continuous_maximum(x)
    sampled = obj.obstacle_function(x[None])[0]
    fine = Objective(sc, dt=1e-4)
    f_fine = fine.obstacle_function(x[None])[0]
    assert f_max >= sampled.max() and f_max >= f_fine.max() - 1e-12
    assert f_max - f_fine.max() < 1e-4  # the fine grid is close, the refinement closer
    assert abs(t_max - fine.t[np.argmax(f_fine)]) < 1e-3
    # Figure 2's numbers as the reproduction table quotes them (issue 11, item 1).
    assert round(f_max, 5) == -0.00074 and round(t_max, 2) == 6.39
