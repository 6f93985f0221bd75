"""The committed notebooks as a reader meets them, and the helpers they show results with.

nbval (``pytest notebooks --nbval-lax``) re-runs every notebook and compares the marked
cells; it does not look at what the repository page shows.  These tests read the committed
``.ipynb`` files: every notebook draws inline and stores its figures, was saved after a full
run from a fresh kernel, and shows its tables as HTML; and they test the small helpers
behind that (``viz.tables.Table``, ``viz.progress``, ``viz.panels.reset_panel``).
"""

from __future__ import annotations

import io
import json
import re
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))

# A cell draws a figure if it shows one or calls a plot_ function of the package.
DRAWS = re.compile(r"\bplt\.show\(\)|(?<![\w.])plot_\w+\(|\.plot_\w+\(")
# Plotting at all (anything from pyplot, or a plot_ function).
USES_PLOTTING = re.compile(r"\bplt\.\w+|\bplot_\w+\(")
PROGRESS = re.compile(r"\bprogress\(|\bProgress\(|\bprogress=")
DURATION = re.compile(r"\b\d+(\.\d+)?\s*(s|seconds?|min|minutes?)\b")
# A measured range of run times in the prose ("take 12 to 80 s", "runs in 48 s to 7 min"), and
# what a cell's stored output says it took ("30 plans in 11.6 s", "notebook body ran in 48 s").
STATED_RANGE = re.compile(
    r"\b(take|runs in) (\d+(?:\.\d+)?)(?: (s|min))? to (\d+(?:\.\d+)?) (s|min)\b")
TOOK = re.compile(r"\bin (\d+(?:\.\d+)?) s\b")


def _load(path):
    return json.loads(path.read_text(encoding="utf-8"))


def _source(cell):
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def _code_cells(nb):
    return [c for c in nb["cells"] if c["cell_type"] == "code"]


def _has_png(cell):
    return any("image/png" in out.get("data", {}) for out in cell.get("outputs", []))


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 6, [p.name for p in NOTEBOOKS]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_first_code_cell_draws_inline(path):
    # Without it a kernel started under MPLBACKEND=Agg stores no figure.
    first = _source(_code_cells(_load(path))[0])
    assert re.search(r"^%matplotlib inline\s*$", first, re.M), (
        f"{path.name}: the first code cell must start the inline backend (%matplotlib inline)")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_that_draws_stores_its_figures(path):
    cells = _code_cells(_load(path))
    if not any(USES_PLOTTING.search(_source(c)) for c in cells):
        pytest.skip(f"{path.name} draws nothing")
    assert any(_has_png(c) for c in cells), (
        f"{path.name} draws but stores no image/png output: refresh it with the inline "
        "backend (see the README's testing section)")
    missing = [i for i, c in enumerate(cells) if DRAWS.search(_source(c)) and not _has_png(c)]
    assert not missing, (f"{path.name}: code cells {missing} (0-based) draw a figure but "
                         "store no image/png output")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_saved_after_a_full_run_from_a_fresh_kernel(path):
    # A half-run save (e.g. a JupyterLab autosave during Run All) fails here although
    # nbval, which re-runs the notebook, would pass it.
    cells = _code_cells(_load(path))
    counts = [c.get("execution_count") for c in cells]
    assert counts == list(range(1, len(cells) + 1)), (
        f"{path.name}: execution counts {counts}: restart the kernel and run all before saving")
    errors = [i for i, c in enumerate(cells)
              if any(o.get("output_type") == "error" for o in c.get("outputs", []))]
    assert not errors, f"{path.name}: code cells {errors} (0-based) stored an error"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_tables_are_html_and_check_cells_plain(path):
    cells = _code_cells(_load(path))
    for i, c in enumerate(cells):
        src = _source(c)
        assert "format_table(" not in src, (
            f"{path.name}: code cell {i} prints a fixed-width table: show it with "
            "ellipse_planner.viz.tables.Table (HTML in the notebook)")
        if src.lstrip().startswith("# NBVAL_CHECK_OUTPUT"):
            kinds = {o["output_type"] for o in c.get("outputs", [])}
            assert kinds <= {"stream"}, (f"{path.name}: check cell {i} must print plain "
                                         f"text only (got {sorted(kinds)})")
            assert "Table(" not in src, f"{path.name}: check cell {i} shows a table again"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_long_cells_show_progress_and_say_how_long(path):
    nb = _load(path)
    last_markdown = ""
    for cell in nb["cells"]:
        src = _source(cell)
        if cell["cell_type"] == "markdown":
            last_markdown = src
        elif PROGRESS.search(src):
            assert DURATION.search(last_markdown), (
                f"{path.name}: the markdown above the cell with\n{src[:200]}\n"
                "must say how long it takes")


def _output_text(cell):
    return "\n".join("".join(o.get("text", "")) + "".join(o.get("data", {}).get("text/plain", ""))
                     for o in cell.get("outputs", []))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_stated_run_times_hold_the_stored_run(path):
    # A range the prose states ("take A to B s" above a cell, "runs in A to B" for the whole
    # notebook) must hold the time the stored run printed, so that it cannot go stale silently.
    cells = _load(path)["cells"]
    checked = 0
    for i, cell in enumerate(cells):
        if cell["cell_type"] != "markdown":
            continue
        for m in STATED_RANGE.finditer(_source(cell)):
            lo, hi = (float(v) * (60 if unit == "min" else 1)
                      for v, unit in ((m[2], m[3] or m[5]), (m[4], m[5])))
            if m[1] == "take":
                after = next(c for c in cells[i + 1:] if c["cell_type"] == "code")
                took = TOOK.findall(_output_text(after))
            else:
                took = re.findall(r"\bran in (\d+(?:\.\d+)?) s\b", _output_text(cells[-1]))
            assert took, f"{path.name}: no stored time for {m[0]!r}"
            assert lo <= float(took[0]) <= hi, (
                f"{path.name}: the prose says {m[0]!r}, the stored run took {took[0]} s")
            checked += 1
    if not checked:
        pytest.skip(f"{path.name} states no range of run times")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_markdown_cites_no_machine_path(path):
    for cell in _load(path)["cells"]:
        if cell["cell_type"] == "markdown":
            src = _source(cell)
            assert not re.search(r"(?<![\w.])/(work|home|tmp|root|Users)/", src), (
                f"{path.name}: markdown cites a path on one machine: {src[:200]}")


# --- the helpers --------------------------------------------------------------------------


def test_table_text_and_html():
    from ellipse_planner.viz.tables import Table, format_table

    t = Table(["name", "x <y>"], [["a&b", 0.123456], ["c", 2.0]], ["s", ".3f"],
              caption="two rows")
    assert str(t) == "two rows\n" + format_table(["name", "x <y>"], t.rows, ["s", ".3f"])
    assert repr(t) == str(t)
    page = t._repr_html_()
    assert page.count("<tr>") == 3 and "<caption" in page
    assert "a&amp;b" in page and "x &lt;y&gt;" in page  # escaped
    assert "0.123" in page and "0.123456" not in page   # formatted, not raw
    assert 'text-align: right' in page and 'text-align: left' in page
    with pytest.raises(ValueError, match="formats"):
        Table(["a", "b"], [[1, 2]], ["d"])
    with pytest.raises(ValueError, match=r"rows\[0\]"):
        Table(["a", "b"], [[1]], ["d", "d"])
    with pytest.raises(ValueError, match="format"):
        Table(["a"], [["text"]], [".2f"])


def test_progress_text_mode_prints_one_final_line():
    from ellipse_planner.viz.progress import Progress, progress

    out = io.StringIO()
    assert list(progress(range(3), "seeds", mode="text", file=out)) == [0, 1, 2]
    lines = out.getvalue().splitlines()
    assert len(lines) == 1 and re.fullmatch(r"3 seeds in \d+\.\d s", lines[0]), lines

    out = io.StringIO()
    with pytest.raises(RuntimeError), Progress(5, "plans", mode="text", file=out) as bar:
        bar.update(2)
        raise RuntimeError("stop")
    assert re.fullmatch(r"plans: stopped at 2/5 after \d+\.\d s\n", out.getvalue())
    with pytest.raises(ValueError, match="closed"):
        bar.update()
    with pytest.raises(ValueError, match="total"):
        Progress(-1)
    with pytest.raises(ValueError, match="mode"):
        Progress(1, mode="bar")
    with pytest.raises(TypeError, match="total"):
        list(progress(iter([1]), mode="text"))


class _Counter:
    def __init__(self):
        self.n = 0

    def update(self, n=1):
        self.n += n


def test_run_seeds_advances_progress_without_changing_results():
    from ellipse_planner import paper_scenario
    from ellipse_planner.studies.ga_tuning import run_seeds

    sc = paper_scenario()
    options = dict(population_size=10, max_generations=5)
    plain = run_seeds(sc, [0, 1], **options)
    counter = _Counter()
    counted = run_seeds(sc, [0, 1], progress=counter, **options)
    assert counter.n == 2
    with ThreadPoolExecutor(2) as ex:
        counter = _Counter()
        parallel = run_seeds(sc, [0, 1], executor=ex, progress=counter, **options)
    assert counter.n == 2
    for a, b, c in zip(plain, counted, parallel, strict=True):
        assert np.array_equal(a.x, b.x) and np.array_equal(a.x, c.x)


def test_reset_panel_restores_defaults_and_draws():
    pytest.importorskip("ipywidgets")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ellipse_planner.viz.panels import (
        box_explorer,
        box_monte_carlo_panel,
        panel_values,
        reset_panel,
        set_and_run,
    )

    live = box_explorer(n_ellipses=4)
    first = dict(live.result)
    assert live.defaults == panel_values(live)
    moved = set_and_run(live, theta_bound_deg=40.0, h=1.0)
    assert moved["b_rb"] != first["b_rb"]
    back = reset_panel(live)
    assert panel_values(live) == live.defaults and back == first
    assert reset_panel(live) == first  # nothing moved: it still redraws

    manual = box_monte_carlo_panel(n=1000)
    assert manual.result is None
    base = reset_panel(manual)  # a Run-button panel runs once at its defaults
    assert base is manual.result and base.violations == 0
    set_and_run(manual, h=1.0)
    again = reset_panel(manual)
    assert panel_values(manual) == manual.defaults and again.a_rb == base.a_rb
    plt.close("all")
    with pytest.raises(ValueError, match="defaults"):
        import ipywidgets as w

        reset_panel(w.interactive(lambda x: x, x=1))


def test_run_tasks_keeps_the_order_with_or_without_an_executor():
    from functools import partial

    from ellipse_planner.viz.progress import run_tasks

    tasks = [partial(pow, 2, k) for k in range(6)]
    out = io.StringIO()
    assert run_tasks(tasks, "powers", mode="text", file=out) == [2**k for k in range(6)]
    assert out.getvalue().startswith("6 powers in ")
    with ThreadPoolExecutor(3) as ex:
        assert run_tasks(tasks, "powers", executor=ex, mode="text",
                         file=io.StringIO()) == [2**k for k in range(6)]
    out = io.StringIO()
    with pytest.raises(ZeroDivisionError):
        run_tasks([partial(divmod, 1, 0)], "divisions", mode="text", file=out)
    assert "stopped at 0/1" in out.getvalue()
