"""Run times that the notebooks and the README state, written from the stored run.

A notebook's prose says how long its slow cells take, and the README gives each notebook's
run time.  Typed by hand these go stale as soon as the code changes (issue 23: "205 s in
the stored run" above a run that printed 48 s), so they are written by :func:`stamp` from
the timings that Jupyter stores with every executed cell (``metadata.execution``, recorded
by nbclient and JupyterLab), and checked by ``tests/test_notebooks.py``.

The one form a duration takes in the prose is ``N s in the stored run`` (or ``N min in the
stored run``), :data:`STORED`:

- in a notebook's first cell (its introduction), the whole notebook: from the first code
  cell's start to the last one's reply;
- in any other markdown cell, the next code cell.

In the README's notebook table, the cell after a notebook's name holds its whole run, in the
same form.  ``make refresh`` executes the notebooks (:mod:`~ellipse_planner.viz.refresh`) and
then stamps them; by hand::

    python -m ellipse_planner.viz.durations notebooks/*.ipynb --readme README.md

``--check`` only reports stale figures (exit status 1).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from datetime import datetime
from pathlib import Path

__all__ = ["STORED", "cell_seconds", "notebook_seconds", "phrase", "say", "stamp", "stated"]

#: A duration as the prose states it: a number, a unit, and where it comes from.
STORED = re.compile(r"(\d+(?:\.\d+)?)\s+(s|min)\s+in\s+the\s+stored\s+run")

# A README table row naming a notebook: | `NN_name.ipynb` | ... | N s in the stored run |
_README_ROW = re.compile(r"^\| `(\d\d_\w+\.ipynb)` \|")


def _time(stamp):
    return datetime.fromisoformat(stamp.replace("Z", "+00:00"))


def cell_seconds(cell):
    """Seconds the stored run of a code cell took (``iopub.execute_input`` to
    ``shell.execute_reply``), or None if the cell holds no timing."""
    ex = cell.get("metadata", {}).get("execution", {})
    start, end = ex.get("iopub.execute_input"), ex.get("shell.execute_reply")
    if not (start and end):
        return None
    return (_time(end) - _time(start)).total_seconds()


def notebook_seconds(nb):
    """Seconds of a notebook's stored run: the first code cell's start to the last one's
    reply.  A ValueError when a code cell has no timing (the notebook was not run as a
    whole, or saved without timings)."""
    cells = [c for c in nb["cells"] if c["cell_type"] == "code"]
    missing = [i for i, c in enumerate(cells) if cell_seconds(c) is None]
    if not cells or missing:
        raise ValueError(f"code cells {missing} hold no stored timing: run the notebook "
                         "with `make refresh`")
    first = _time(cells[0]["metadata"]["execution"]["iopub.execute_input"])
    last = _time(cells[-1]["metadata"]["execution"]["shell.execute_reply"])
    return (last - first).total_seconds()


def say(seconds):
    """A duration as :data:`STORED` writes it: ``"0.4 s"``, ``"12 s"``, ``"2.5 min"``.

    >>> say(0.43), say(12.4), say(150)
    ('0.4 s', '12 s', '2.5 min')
    """
    if seconds < 9.95:
        return f"{max(seconds, 0.1):.1f} s"
    if seconds < 119.5:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min"


def phrase(seconds):
    """The stamped form of a duration: ``"12 s in the stored run"`` (:func:`say`)."""
    return f"{say(seconds)} in the stored run"


def _source(cell):
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def stated(nb):
    """Every :data:`STORED` phrase of a notebook, with what it refers to.

    Returns a list of ``(cell index, match, seconds)``: the stored run's seconds of the next
    code cell, or of the whole notebook for the first cell.
    """
    cells = nb["cells"]
    out = []
    for i, cell in enumerate(cells):
        if cell["cell_type"] != "markdown":
            continue
        for m in STORED.finditer(_source(cell)):
            if i == 0:
                seconds = notebook_seconds(nb)
            else:
                nxt = next((c for c in cells[i + 1:] if c["cell_type"] == "code"), None)
                seconds = cell_seconds(nxt) if nxt is not None else None
                if seconds is None:
                    raise ValueError(f"cell {i} states {m[0]!r}, but no code cell after it "
                                     "holds a stored timing")
            out.append((i, m, seconds))
    return out


def _stamp_text(text, seconds):
    return STORED.sub(lambda m: phrase(seconds), text)


def stamp(paths, readme=None, *, check=False):
    """Rewrite every :data:`STORED` phrase of the notebooks ``paths`` (and of the README's
    notebook table) from the stored run; return the stale ones as ``(file, old, new)``.

    With ``check``, nothing is written.
    """
    stale, totals = [], {}
    for path in map(Path, paths):
        nb = json.loads(path.read_text(encoding="utf-8"))
        totals[path.name] = notebook_seconds(nb)
        changed = False
        for i, m, seconds in reversed(stated(nb)):
            new = phrase(seconds)
            if m[0] != new:
                stale.append((f"{path.name} cell {i}", m[0], new))
                src = _source(nb["cells"][i])
                src = src[:m.start()] + new + src[m.end():]
                nb["cells"][i]["source"] = src.splitlines(keepends=True)
                changed = True
        if changed and not check:
            import nbformat  # writes the notebook as Jupyter does (indent, key order)

            nbformat.write(nbformat.from_dict(nb), str(path))
    if readme is not None:
        readme = Path(readme)
        lines = readme.read_text(encoding="utf-8").splitlines(keepends=True)
        for k, line in enumerate(lines):
            m = _README_ROW.match(line)
            if m is None or m[1] not in totals:
                continue
            new = _stamp_text(line, totals[m[1]])
            if new != line:
                stale.append((f"{readme.name} line {k + 1}", line.strip(), new.strip()))
                lines[k] = new
        if not check:
            readme.write_text("".join(lines), encoding="utf-8")
    return stale


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m ellipse_planner.viz.durations",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("notebooks", nargs="+", help="executed notebooks (.ipynb)")
    ap.add_argument("--readme", help="also the README's notebook table")
    ap.add_argument("--check", action="store_true", help="only report stale durations")
    args = ap.parse_args(argv)
    try:
        stale = stamp(args.notebooks, args.readme, check=args.check)
    except (OSError, ValueError, KeyError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for where, old, new in stale:
        print(f"{where}: {old!r} -> {new!r}")
    if not stale:
        print("every stated duration matches the stored run")
    return 1 if (stale and args.check) else 0


if __name__ == "__main__":
    sys.exit(main())
