"""Tables for the book's chapters: a header, rows of cells, formats per column.

The chapters show every table (the paper's Table I beside ours, parameters, IAEs, designs)
as a table rather than a printed dump. A ``Table`` with a ``name`` is a numbered table with
its caption: it renders as a MyST ``list-table`` directive (its ``_repr_markdown_``, parsed
as MyST by myst-nb with ``nb_render_markdown_format: myst``), so ``{numref}`name``` refers to
it as "Table 5.1". Without a name it renders as a plain HTML table (``_repr_html_``).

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
>>> md = Table(["a"], [[1.5]], caption="One cell.", name="tab-one")._repr_markdown_()
>>> md.splitlines()[0], md.splitlines()[1]
('````{list-table} One cell.', ':name: tab-one')
"""

from __future__ import annotations

import html
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from numbers import Integral, Real
from typing import Any

from aw.errors import AWInputError


class Markup(str):
    """A cell's text that is already HTML (symbols such as AW<sub>Qc,Rc</sub>): not escaped."""


def _text(value: Any, fmt: str | None) -> str:
    """A cell's text before any escaping."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if fmt is not None and isinstance(value, Real):
        return fmt.format(value)
    if isinstance(value, Real) and not isinstance(value, Integral):
        return f"{value:.4g}"
    return str(value)


#: where a long identifier may break across lines: after "_", "." or "/" followed by a
#: letter (not inside a number such as 1.5e-3); the book's style sheet breaks nowhere else
_BREAK = re.compile(r"(?<=[_./])(?=[A-Za-z])")


def _breakable(text: str, value: Any) -> str:
    """``text`` (already escaped) with ``<wbr>`` at each break point of ``_BREAK``, for cells
    that are not numbers."""
    if isinstance(value, Real) or value is None:
        return text
    return _BREAK.sub("<wbr>", text)


def _cell(value: Any, fmt: str | None) -> str:
    if isinstance(value, Markup):
        return str(value)
    return _breakable(html.escape(_text(value, fmt)), value)


#: ASCII punctuation, which CommonMark lets a backslash make literal
_PUNCTUATION = re.compile(r"([!-/:-@\[-`{-~])")


#: a number written out: sign, digits, decimals, exponent, an optional % or unit-free suffix
_NUMBER = re.compile(r"[−+-]?(\d[\d,]*\.?\d*|\.\d+)([eE][−+-]?\d+)?\s?%?")


def _is_number(value: Any) -> bool:
    """A number, or a string that is one number (as a chapter formats it, "0.4575")."""
    if isinstance(value, bool):
        return False
    if isinstance(value, Real):
        return True
    return isinstance(value, str) and not isinstance(value, Markup) and bool(
        _NUMBER.fullmatch(value.strip()))


def _md_cell(value: Any, fmt: str | None) -> str:
    """A cell as MyST inline text: HTML of a ``Markup`` passes as inline HTML, other text
    has every punctuation character escaped (no emphasis, math or role by accident)."""
    text = str(value) if isinstance(value, Markup) else _breakable(_PUNCTUATION.sub(
        r"\\\1", _text(value, fmt)), value)
    text = " ".join(text.split()) or "&nbsp;"  # an empty cell (a bare "\\ " shows)
    if _is_number(value):
        # the book's style sheet right-aligns a cell holding a number, in tabular figures
        return f'<span class="aw-num">{text}</span>'
    return text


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
    caption : optional caption above the table (plain text; MyST inline markup with
        ``name``).
    name : optional label: the table is numbered and captioned (``caption`` required), and
        ``{numref}`name``` refers to it.
    """

    header: Sequence[str]
    rows: Sequence[Sequence[Any]]
    formats: Mapping[str, str] = field(default_factory=dict)
    caption: str | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        if self.name is not None and not (self.caption and re.fullmatch(r"[a-z0-9-]+",
                                                                       self.name)):
            raise AWInputError("a named table needs a caption and a name of lower-case "
                               f"letters, digits and hyphens, got {self.name!r}")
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
                align = ' style="text-align: right"' if _is_number(value) else ""
                cells.append(f"<td{align}>{_cell(value, self.formats.get(title))}</td>")
            body.append("<tr>" + "".join(cells) + "</tr>")
        caption = f"<caption>{html.escape(self.caption)}</caption>" if self.caption else ""
        return (f'<table class="table aw-table">{caption}<thead><tr>{head}</tr></thead>'
                f"<tbody>{''.join(body)}</tbody></table>")

    def to_myst(self) -> str:
        """The table as a MyST ``list-table`` directive with its caption and name."""
        lines = [f"````{{list-table}} {' '.join(str(self.caption).split())}"]
        if self.name:
            lines.append(f":name: {self.name}")
        lines += [":header-rows: 1", ":class: aw-table", ""]
        rows = [[_md_cell(h, None) for h in self.header]]
        rows += [[_md_cell(v, self.formats.get(t)) for t, v in zip(self.header, row,
                                                                  strict=True)]
                 for row in self.rows]
        for cells in rows:
            lines.append(f"* - {cells[0]}")
            lines += [f"  - {c}" for c in cells[1:]]
        lines.append("````")
        return "\n".join(lines) + "\n"

    def _repr_html_(self) -> str | None:
        return None if self.name else self.to_html()

    def _repr_markdown_(self) -> str | None:
        return self.to_myst() if self.name else None
