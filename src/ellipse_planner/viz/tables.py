"""Tables for notebooks and the command line: HTML in a notebook, plain text and markdown."""

from __future__ import annotations

import html
import re

__all__ = ["Table", "fmt", "format_markdown", "format_table", "prose"]

_NEGATIVE_ZERO = re.compile(r"^(\s*)-(0*(?:\.0*)?(?:[eE][+-]?\d+)?%?)$")


def fmt(value, spec):
    """``format(value, spec)``, but a number that rounds to zero shows no minus sign ("0.000",
    not "-0.000"; "+0.000" where ``spec`` asks for a sign; the width kept).

    >>> fmt(-0.0001, ".3f"), fmt(-0.0001, "+.3f"), fmt(-0.2, ".1f"), fmt(-0.0001, "7.3f")
    ('0.000', '+0.000', '-0.2', '  0.000')
    """
    text = format(value, spec)
    if isinstance(value, str):
        return text
    m = _NEGATIVE_ZERO.match(text)
    if m is None:
        return text
    sign = "+" if "+" in spec else (" " if m[1] else "")
    return f"{m[1]}{sign}{m[2]}"


# A line that starts a block of its own in generated prose: a bullet, a heading, a quote or a
# table row, written at the left margin.  Any other line continues the one before it.
_STARTS_BLOCK = re.compile(r"(?:[*+-]|#{1,6}|>|\|)(?:\s|$)")


def prose(text):
    r"""Markdown written as a wrapped f-string, with its soft line breaks removed.

    A notebook's conclusions are f-strings wrapped at 100 columns; a value interpolated at the
    start of a wrapped line can make markdown read that line as a new block ("9141) and ..."
    starts an ordered list, and splits the bullet it was in).  Here each paragraph and each
    bullet becomes one line: blank lines separate paragraphs, and a new block starts only at
    a line written at the left margin with ``*``, ``-``, ``+``, ``#``, ``>`` or ``|``
    (:data:`_STARTS_BLOCK`); every other line is joined to the one before with a space.
    Numbered lists are not recognised: write them as bullets.

    >>> print(prose("* a count of\n  9141) and more\n* b"))
    * a count of 9141) and more
    * b
    """
    out = []
    for block in re.split(r"\n[ \t]*\n", text.strip("\n")):
        lines = []
        for line in block.split("\n"):
            if not lines or _STARTS_BLOCK.match(line):
                lines.append(line.rstrip())
            elif line.strip():
                lines[-1] = f"{lines[-1]} {line.strip()}"
        out.append("\n".join(lines))
    return "\n\n".join(out)


def format_table(header, rows, formats):
    """Plain-text table: ``formats`` holds one format spec (e.g. ``".4f"``, ``"d"``) per column.

    >>> print(format_table(["x", "y"], [[1, 0.5]], ["d", ".2f"]))
    x     y
    -  ----
    1  0.50
    """
    cells = [[fmt(v, f) for v, f in zip(r, formats, strict=True)] for r in rows]
    widths = [max(len(str(hd)), *(len(c[i]) for c in cells)) for i, hd in enumerate(header)]
    left = [f == "s" for f in formats]
    line = lambda r: "  ".join(  # noqa: E731
        c.ljust(w) if lj else c.rjust(w) for c, w, lj in zip(r, widths, left, strict=True)
    ).rstrip()
    lines = [line([str(hd) for hd in header]), line(["-" * w for w in widths])]
    return "\n".join(lines + [line(c) for c in cells])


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
            self.cells = [[fmt(v, f) for v, f in zip(r, self.formats, strict=True)]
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
