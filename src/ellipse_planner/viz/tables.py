"""Tables for notebooks and the command line: HTML in a notebook, plain text and markdown."""

from __future__ import annotations

import html

__all__ = ["Table", "format_markdown", "format_table"]


def format_table(header, rows, formats):
    """Plain-text table: ``formats`` holds one format spec (e.g. ``".4f"``, ``"d"``) per column.

    >>> print(format_table(["x", "y"], [[1, 0.5]], ["d", ".2f"]))
    x     y
    -  ----
    1  0.50
    """
    cells = [[format(v, f) for v, f in zip(r, formats, strict=True)] for r in rows]
    widths = [max(len(str(hd)), *(len(c[i]) for c in cells)) for i, hd in enumerate(header)]
    left = [f == "s" for f in formats]
    fmt = lambda r: "  ".join(  # noqa: E731
        c.ljust(w) if lj else c.rjust(w) for c, w, lj in zip(r, widths, left, strict=True)
    ).rstrip()
    lines = [fmt([str(hd) for hd in header]), fmt(["-" * w for w in widths])]
    return "\n".join(lines + [fmt(c) for c in cells])


def format_markdown(rows, header=("quantity", "paper", "ours")):
    """A markdown table of ``rows``."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


class Table:
    """One result as a table: an HTML table in a notebook, aligned plain text elsewhere.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : sequence of sequences
        One value per column in each row.
    formats : sequence of str
        One format spec per column (``".4f"``, ``"d"``, ``"s"``, ...), as in
        :func:`format_table`; ``"s"`` columns are left-aligned, the others right-aligned.
    caption : str, optional
        A line above the table (what it shows, units, seeds).

    A notebook displays it through ``_repr_html_``; ``str()`` and ``repr()`` give the
    :func:`format_table` text (the ``text/plain`` of the notebook output).  Bad input (a row
    or ``formats`` of the wrong length, a value its format does not fit) raises a
    ``ValueError`` when the table is made, not when it is shown.

    >>> print(Table(["x", "y"], [[1, 0.5]], ["d", ".2f"], caption="two numbers"))
    two numbers
    x     y
    -  ----
    1  0.50
    """

    def __init__(self, header, rows, formats, *, caption=None):
        self.header = [str(h) for h in header]
        self.formats = [str(f) for f in formats]
        if len(self.formats) != len(self.header):
            raise ValueError(f"formats must hold one spec per column: {len(self.header)} "
                             f"(got {len(self.formats)})")
        self.rows = [list(r) for r in rows]
        for i, r in enumerate(self.rows):
            if len(r) != len(self.header):
                raise ValueError(f"rows[{i}] must hold one value per column: "
                                 f"{len(self.header)} (got {len(r)})")
        try:
            self.cells = [[format(v, f) for v, f in zip(r, self.formats, strict=True)]
                          for r in self.rows]
        except (TypeError, ValueError) as exc:
            raise ValueError(f"a value does not fit its column's format: {exc}") from None
        self.caption = caption

    def __str__(self):
        text = format_table(self.header, self.rows, self.formats)
        return text if self.caption is None else f"{self.caption}\n{text}"

    __repr__ = __str__

    def _repr_html_(self):
        def align(f):
            return "left" if f == "s" else "right"

        out = ['<table class="ellipse-planner-table">']
        if self.caption is not None:
            out.append(f'<caption style="text-align: left">{html.escape(self.caption)}'
                       "</caption>")
        out.append("<thead><tr>" + "".join(
            f'<th style="text-align: {align(f)}">{html.escape(h)}</th>'
            for h, f in zip(self.header, self.formats, strict=True)) + "</tr></thead>")
        out.append("<tbody>")
        for cells in self.cells:
            out.append("<tr>" + "".join(
                f'<td style="text-align: {align(f)}; white-space: nowrap">{html.escape(c)}</td>'
                for c, f in zip(cells, self.formats, strict=True)) + "</tr>")
        out.append("</tbody></table>")
        return "\n".join(out)
