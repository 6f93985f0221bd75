"""Tables for notebooks and the command line: plain text and markdown."""

from __future__ import annotations

__all__ = ["format_markdown", "format_table"]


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
