"""Markdown tables that stay tables: every cell is escaped in one place.

A ``|`` inside a cell (``peak |u|``, ``|lambda|``, a failure reason quoting ``|F|``) ends the
cell in GitHub-flavoured Markdown and shifts every column after it; a line break ends the row.
``md_table`` escapes each cell with ``md_cell`` (``|`` as ``\\|``, which GFM reads as a literal bar,
also inside code spans; line breaks as spaces).
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence


def md_cell(value: object) -> str:
    """``value`` as the text of one Markdown table cell."""
    return " ".join(str(value).replace("\\|", "|").replace("|", "\\|").split())


def md_table(header: Sequence[object], rows: Iterable[Sequence[object]]) -> str:
    """The Markdown table (no trailing newline) of ``header`` and ``rows``; every row must have
    as many cells as the header (``ValueError`` naming the row otherwise)."""
    header = list(header)
    lines = ["| " + " | ".join(md_cell(c) for c in header) + " |", "|" + "---|" * len(header)]
    for k, row in enumerate(rows):
        row = list(row)
        if len(row) != len(header):
            raise ValueError(f"md_table: row {k} has {len(row)} cells, the header {len(header)}: {row!r}")
        lines.append("| " + " | ".join(md_cell(c) for c in row) + " |")
    return "\n".join(lines)
