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

from ellipse_planner.viz.durations import STORED, notebook_seconds, say, stamp, stated

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
README = Path(__file__).resolve().parents[1] / "README.md"

# A cell draws a figure if it shows one or calls a plot_ function of the package.
DRAWS = re.compile(r"\bplt\.show\(\)|(?<![\w.])plot_\w+\(|\.plot_\w+\(")
# Plotting at all (anything from pyplot, or a plot_ function).
USES_PLOTTING = re.compile(r"\bplt\.\w+|\bplot_\w+\(")
PROGRESS = re.compile(r"\bprogress\(|\bProgress\(|\bprogress=")
DURATION = re.compile(r"\b\d+(\.\d+)?\s*(s|seconds?|min|minutes?)\b")


def _load(path):
    return json.loads(path.read_text(encoding="utf-8"))


def _source(cell):
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def _markdown_cells(path):
    """``(index, source)`` of each markdown cell of the notebook at ``path``."""
    return [(i, _source(c)) for i, c in enumerate(_load(path)["cells"])
            if c["cell_type"] == "markdown"]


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


# A run-time claim in the prose that is not the one stamped form (issue 23: "about two
# minutes", "half a second or so", "205 s in the stored run" above a run of 48 s).
RUN_TIME_CLAIM = re.compile(
    r"\b(?:takes?|took|runs? in|ran in|about|under)\s+(?:about\s+)?\d+(?:\.\d+)?"
    r"(?:\s*(?:to|-|–)\s*\d+(?:\.\d+)?)?\s*(?:s|seconds?|min|minutes?)\b"
    r"|\b(?:half a (?:second|minute)|a (?:second|minute) or (?:so|two)|a few (?:seconds|minutes)"
    r"|(?:one|two|three|four|five) minutes|about a (?:second|minute))\b", re.I)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_stated_durations_are_the_stored_run(path):
    # Every duration the prose states is "N s in the stored run", written by `make refresh`
    # (ellipse_planner.viz.durations) from the cells' stored timings: the next code cell's,
    # or the whole notebook's in the introduction.
    nb = _load(path)
    found = stated(nb)
    assert any(i == 0 for i, _, _ in found), (
        f"{path.name}: the introduction must state the notebook's run time "
        "('N s in the stored run')")
    for i, m, seconds in found:
        assert m[0] == f"{say(seconds)} in the stored run", (
            f"{path.name}, cell {i}: the prose says {m[0]!r}, the stored run took "
            f"{seconds:.1f} s: run `make refresh` (or python -m ellipse_planner.viz.durations)")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_no_run_time_claim_but_the_stored_run(path):
    for i, src in _markdown_cells(path):
        text = STORED.sub("", src)
        claims = [m[0] for m in RUN_TIME_CLAIM.finditer(text)]
        assert not claims, (f"{path.name}, cell {i}: run times {claims} are not the stored "
                            "run's: write 'N s in the stored run' (stamped by make refresh)")


def test_readme_gives_each_notebooks_stored_run_time():
    readme = README.read_text(encoding="utf-8")
    for path in NOTEBOOKS:
        row = re.search(rf"^\| `{re.escape(path.name)}` \|.*$", readme, re.M)
        assert row, f"the README's notebook table has no row for {path.name}"
        want = f"{say(notebook_seconds(_load(path)))} in the stored run"
        assert want in row[0], (f"README: {path.name}'s row must give its run time {want!r} "
                                f"(make refresh writes it): {row[0][-80:]!r}")


def test_stamp_rewrites_stale_durations(tmp_path):
    src = NOTEBOOKS[0]
    nb = _load(src)
    nb["cells"][0]["source"] = ["Whole notebook: 999 s in the stored run.\n"]
    copy = tmp_path / src.name
    copy.write_text(json.dumps(nb), encoding="utf-8")
    readme = tmp_path / "README.md"
    readme.write_text(f"| `{src.name}` | what | 1 s in the stored run |\n", encoding="utf-8")
    want = f"{say(notebook_seconds(nb))} in the stored run"
    stale = stamp([copy], readme, check=True)
    assert [s[2] for s in stale] == [want, f"| `{src.name}` | what | {want} |"]
    assert "999 s" in copy.read_text()  # --check writes nothing
    stamp([copy], readme)
    assert stated(_load(copy))[0][1][0] == want and want in readme.read_text()
    assert stamp([copy], readme, check=True) == []


def _markdown_outputs(nb):
    for i, cell in enumerate(nb["cells"]):
        for out in cell.get("outputs", []):
            md = out.get("data", {}).get("text/markdown")
            if md is not None:
                yield i, "".join(md) if isinstance(md, list) else md


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_generated_markdown_renders_as_written(path):
    # Rendered, a generated conclusion has one list item per bullet it writes at the left
    # margin and no numbered list: "9141) and 0 runs..." at the start of a wrapped line had
    # opened an ordered list and split its bullet (issue 23, item 6).
    import mistune

    for i, text in _markdown_outputs(_load(path)):
        html = mistune.html(text)
        bullets = len(re.findall(r"^[*+-] ", text, re.M))
        assert html.count("<li>") == bullets and "<ol" not in html, (
            f"{path.name}, cell {i}: {bullets} bullets written, rendered as "
            f"{html.count('<li>')} list items{' and a numbered list' if '<ol' in html else ''}")
        assert not re.search(r"\n[ \t]+\S", text), (
            f"{path.name}, cell {i}: a wrapped line in generated markdown (use viz.tables.prose)")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_markdown_cells_wrap_no_line_into_a_list(path):
    for i, src in _markdown_cells(path):
        for line in src.splitlines():
            assert not re.match(r"\s+\d+[.)]\s", line) or re.match(r"\s{0,3}\d+\.\s", line), (
                f"{path.name}, cell {i}: an indented line starts like a numbered item: {line!r}")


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


def test_prose_joins_wrapped_lines_and_keeps_blocks():
    from ellipse_planner.viz.tables import prose

    text = "* **a** count of\n  9141) and more\n* b\n  ) c\n\nPlain\n  text.\n| t | u |\n| 1 | 2 |"
    out = prose(text)
    assert out == "* **a** count of 9141) and more\n* b ) c\n\nPlain text.\n| t | u |\n| 1 | 2 |"
    import mistune

    assert mistune.html(out).count("<li>") == 2 and "<ol" not in mistune.html(out)
    assert "<ol" in mistune.html("* a count of\n9141) and more")  # what prose prevents


def test_fmt_shows_no_negative_zero():
    from ellipse_planner.viz.tables import Table, fmt

    assert [fmt(v, s) for v, s in ((-0.0001, ".3f"), (-0.0001, "+.3f"), (-0.0, ".1e"),
                                   (-0.2, ".1f"), (-0.0001, "7.3f"), (3, "d"), ("x", "s"))] \
        == ["0.000", "+0.000", "0.0e+00", "-0.2", "  0.000", "3", "x"]
    assert "-0.000" not in Table(["v"], [[-1e-9]], [".3f"])._repr_html_()


def _slug(heading):
    # GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens.
    return re.sub(r"\s", "-", re.sub(r"[^\w\s-]", "", heading.strip().lower()))


def test_readme_first_screen_and_contents():
    # Issue 23, item 9: what to run, what to open first and how long it takes, on the first
    # screen; a contents list whose links all land; reference material in docs/.
    text = README.read_text(encoding="utf-8")
    lines = text.splitlines()
    first = "\n".join(lines[:50])
    for needed in ("make lab", "01_derivation_check.ipynb", "make test", "trust"):
        assert needed in first, f"the README's first screen does not say {needed!r}"
    table = next(i for i, ln in enumerate(lines) if ln.startswith("| notebook | run time |"))
    assert table < 80, f"the notebooks' table with their run times starts at line {table + 1}"
    contents = next(ln for ln in text.split("\n\n") if ln.startswith("**Contents:**"))
    anchors = {_slug(h) for h in re.findall(r"^#{2,3} (.+)$", text, re.M)}
    links = re.findall(r"\]\(([^)]+)\)", contents)
    sections = [h for h in re.findall(r"^## (.+)$", text, re.M) if h != "Quick start"]
    assert {f"#{_slug(h)}" for h in sections} <= set(links), "a section is missing from Contents"
    root = README.parent
    for link in links:
        if link.startswith("#"):
            assert link[1:] in anchors, f"Contents links to {link}, which is no heading"
        else:
            assert (root / link.split("#")[0]).is_file(), f"Contents links to missing {link}"
