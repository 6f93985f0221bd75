"""The reproduction table: the paper's reported numbers next to ours, computed whole.

:func:`reproduction_rows` takes the planned path and the Monte-Carlo studies that
``make figures`` computes (:func:`~ellipse_planner.viz.figures.write_figures`) and adds what
needs no plan: Figure 1's box and its area ratios against the exact uncertain set.  The rows
are written to ``figures/reproduction.md`` and spliced into the README between its
``reproduction`` markers (:func:`splice_readme`), so the README never holds a hand-edited copy.
No row is a timing (a machine's speed is the benchmarks' business,
``benchmarks/bench_objective.py``), so regenerating the table leaves ``git status`` clean.
"""

from __future__ import annotations

import numpy as np

from ..geometry import conservativeness, uncertain_box

__all__ = [
    "FIGURE1",
    "README_MARKERS",
    "reproduction_rows",
    "splice_readme",
]

#: The paper's Figure 1 case (§3.1): (a, b) = (5, 2), theta = 135 deg, (h, k, Theta) =
#: (0.5, 1.5, 20 deg).
FIGURE1 = dict(a=5.0, b=2.0, theta=np.deg2rad(135.0), h=0.5, k=1.5, theta_bound=np.deg2rad(20.0))

#: The README lines between which :func:`splice_readme` puts the table.
README_MARKERS = ("<!-- reproduction table: written by `make figures` -->",
                  "<!-- end of reproduction table -->")


def reproduction_rows(planned, robust_study, nominal_study=None, *, continuous_max=None):
    """Rows ``(quantity, paper, ours)`` comparing the paper's reported numbers with ours.

    Parameters
    ----------
    planned : OptimizeResult
        ``plan(paper_scenario(), ...)``.
    robust_study, nominal_study : RobustnessResult
        The Monte Carlo of the planned path and of the path planned without uncertainty.
    continuous_max : (float, float), optional
        The continuous-time maximum of the obstacle function and its time
        (:meth:`~ellipse_planner.objective.Objective.continuous_maximum`): a row of its own.
    """
    a_rb, b_rb = uncertain_box(**FIGURE1)
    cons = conservativeness(**FIGURE1)
    f = planned.max_obstacle_function
    t_f = planned.t_max_obstacle_function
    rows = [
        ("Figure 1 box (a_RB, b_RB) for (a, b) = (5, 2), θ = 135°, (h, k, Θ) = (0.5, 1.5, 20°)",
         "(6.4142, 3.9552)", f"({a_rb:.4f}, {b_rb:.4f})"),
        ("Figure 1 box area / exact uncertain-set area", "not reported",
         f"{cons.box_ratio:.4f} (exact area {cons.exact_area:.4f})"),
        ("Figure 1 world-axis-aligned box area / exact area", "not reported",
         f"{cons.aabb_ratio:.4f}"),
        ("Figure 2 max of the obstacle function along the planned path, on the 0.01 s samples",
         "-0.01 at t = 2.95 s", f"{f:.4f} at t = {t_f:.2f} s"),
        (f"Figure 3: obstacle function over {robust_study.runs} runs", "non-positive",
         f"max {robust_study.max_obstacle_function:.4f}; "
         f"{robust_study.collided_runs}/{robust_study.runs} runs collide"),
    ]
    if continuous_max is not None:  # right after Figure 2's sampled maximum
        rows.insert(4, ("the same maximum in continuous time (between the samples)",
                        "not reported",
                        f"{continuous_max[0]:.5f} at t = {continuous_max[1]:.3f} s"))
    if nominal_study is not None:
        rows.append((f"the same {nominal_study.runs} runs, path planned without uncertainty",
                     "not reported",
                     f"{nominal_study.collided_runs}/{nominal_study.runs} runs collide"))
    rows.append(("planned path length PL / fitness PL + CF + ‖[X, Y]‖", "not reported",
                 f"{planned.path_length:.4f} / {planned.fun:.4f}"))
    return rows


def splice_readme(readme_text, table):
    """``readme_text`` with ``table`` between the :data:`README_MARKERS` lines."""
    start, end = README_MARKERS
    if readme_text.count(start) != 1 or readme_text.count(end) != 1:
        raise ValueError(f"the README must hold each marker once: {start!r} and {end!r}")
    head, rest = readme_text.split(start)
    _, tail = rest.split(end)
    return f"{head}{start}\n{table}\n{end}{tail}"
