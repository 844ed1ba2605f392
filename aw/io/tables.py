"""HTML tables for the book's chapters: a header, rows of cells, formats per column.

The chapters show every table (the paper's Table I beside ours, parameters, IAEs, designs)
as an HTML table rather than a printed dump; ``Table`` renders one in a notebook (its
``_repr_html_``), and ``myst_nb.glue`` can paste it into another page.

Examples
--------
>>> t = Table(["design", "γ"], [["AW", 0.53172], ["AW<sub>Qc</sub>", 1.0]],
...           formats={"γ": "{:.3f}"})
>>> ">0.532</td>" in t.to_html()
True
>>> "&lt;sub&gt;" in t.to_html()     # cells are text: HTML in them is escaped ...
True
>>> "<sub>" in Table(["a"], [[Markup("x<sub>1</sub>")]]).to_html()   # ... unless marked up
True
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from numbers import Integral, Real
from typing import Any

from aw.errors import AWInputError


class Markup(str):
    """A cell's text that is already HTML (symbols such as AW<sub>Qc,Rc</sub>): not escaped."""


def _cell(value: Any, fmt: str | None) -> str:
    if isinstance(value, Markup):
        return str(value)
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if fmt is not None and isinstance(value, Real):
        return html.escape(fmt.format(value))
    if isinstance(value, Real) and not isinstance(value, Integral):
        return html.escape(f"{value:.4g}")
    return html.escape(str(value))


@dataclass(frozen=True)
class Table:
    """A table with a header row, to be shown as HTML.

    Parameters
    ----------
    header : column titles (plain text, or ``Markup`` for HTML such as subscripts).
    rows : one sequence of cells per row, as many cells as ``header``; numbers are formatted
        by ``formats`` (by column title) or with 4 significant digits, ``None`` shows "—",
        booleans show "yes"/"no", other values ``str()``.
    formats : format strings by column title, e.g. ``{"γ": "{:.3f}"}``.
    caption : optional caption above the table (plain text).
    """

    header: Sequence[str]
    rows: Sequence[Sequence[Any]]
    formats: Mapping[str, str] = field(default_factory=dict)
    caption: str | None = None

    def __post_init__(self) -> None:
        width = len(self.header)
        for i, row in enumerate(self.rows):
            if len(row) != width:
                raise AWInputError(f"row {i} has {len(row)} cells, the header {width}")
        unknown = set(self.formats) - set(self.header)
        if unknown:
            raise AWInputError(f"formats for unknown columns: {sorted(unknown)}")

    def to_html(self) -> str:
        """The table as an HTML ``<table>`` element (numbers right-aligned)."""
        head = "".join(f"<th>{_cell(h, None)}</th>" for h in self.header)
        body = []
        for row in self.rows:
            cells = []
            for title, value in zip(self.header, row, strict=True):
                align = (' style="text-align: right"'
                         if isinstance(value, Real) and not isinstance(value, bool) else "")
                cells.append(f"<td{align}>{_cell(value, self.formats.get(title))}</td>")
            body.append("<tr>" + "".join(cells) + "</tr>")
        caption = f"<caption>{html.escape(self.caption)}</caption>" if self.caption else ""
        return (f'<table class="table aw-table">{caption}<thead><tr>{head}</tr></thead>'
                f"<tbody>{''.join(body)}</tbody></table>")

    def _repr_html_(self) -> str:
        return self.to_html()
