"""aw.io.tables: the chapters' HTML tables parse back to the cells they were given."""

from __future__ import annotations

from html.parser import HTMLParser

import pytest

from aw.errors import AWInputError
from aw.io.tables import Markup, Table


class _Cells(HTMLParser):
    def __init__(self):
        super().__init__()
        self.rows, self._cell = [], None

    def handle_starttag(self, tag, attrs):
        if tag == "tr":
            self.rows.append([])
        elif tag in ("td", "th"):
            self._cell = ""

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self.rows[-1].append(self._cell)
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data


def _parse(table):
    p = _Cells()
    p.feed(table.to_html())
    return p.rows


def test_cells_round_trip_with_formats_and_escaping():
    t = Table(["design", "γ", "certified"],
              [["a < b & c", 1.23456, True], [Markup("AW<sub>Qc</sub>"), None, False]],
              formats={"γ": "{:.2f}"})
    rows = _parse(t)
    assert rows == [["design", "γ", "certified"], ["a < b & c", "1.23", "yes"],
                    ["AWQc", "—", "no"]]
    assert "<sub>Qc</sub>" in t.to_html() and "a &lt; b &amp; c" in t.to_html()
    assert t._repr_html_() == t.to_html()


def test_default_number_format_and_caption():
    t = Table(["x", "n"], [[0.000123456, 7]], caption="Table 5.1")
    assert _parse(t)[1] == ["0.0001235", "7"]
    assert "<caption>Table 5.1</caption>" in t.to_html()


@pytest.mark.parametrize("kwargs", [{"rows": [[1]]}, {"rows": [[1, 2]], "formats": {"z": "{}"}}])
def test_bad_shape_or_format_raises(kwargs):
    with pytest.raises(AWInputError):
        Table(["x", "y"], **kwargs)


def test_a_named_table_is_a_numbered_myst_list_table():
    t = Table(["design", "γ (20)"], [[Markup("AW<sub>Qc</sub>"), 0.53172], ["a_b *c* $x$", None]],
              formats={"γ (20)": "{:.3f}"}, caption="Table I, ours.", name="tab-one")
    assert t._repr_html_() is None  # only the markdown bundle: myst-nb parses it as MyST
    lines = t._repr_markdown_().splitlines()
    assert lines[:4] == ["````{list-table} Table I, ours.", ":name: tab-one",
                         ":header-rows: 1", ":class: aw-table"]
    assert "  - γ \\(20\\)" in lines and "* - AW<sub>Qc</sub>" in lines
    # a number is marked for the style sheet (right-aligned); "—" is not a number
    assert '  - <span class="aw-num">0\\.532</span>' in lines and "  - —" in lines
    # punctuation escaped: no emphasis, math or role by accident; an identifier may break
    # after "_" (<wbr>), nowhere else
    assert "* - a\\_<wbr>b \\*c\\* \\$x\\$" in lines and lines[-1] == "````"
    assert Table(["a"], [[1]])._repr_markdown_() is None
    for bad in ({"name": "tab-x"}, {"name": "Tab one", "caption": "c"}):
        with pytest.raises(AWInputError, match="named table"):
            Table(["a"], [[1]], **bad)


def test_identifiers_break_only_after_underscore_dot_or_slash():
    cells = Table(["a"], [["AW_QcRc_DeltaAct"], ["data/sweep.parquet"], ["1.5e-3"], [2.5],
                          ["e.g. 3.5"]]).to_html()
    assert "AW_<wbr>QcRc_<wbr>DeltaAct" in cells
    assert "data/<wbr>sweep.<wbr>parquet" in cells
    assert ">1.5e-3<" in cells and ">2.5<" in cells  # numbers, as text or not, stay whole
    assert "e.<wbr>g. 3.5" in cells


def test_numbers_written_as_strings_are_aligned_as_numbers():
    md = Table(["a", "b", "c"], [["0.4575", "86.8 %", "[0 3; 0 0]"]], caption="c",
               name="tab-x")._repr_markdown_()
    assert '<span class="aw-num">0\\.4575</span>' in md
    assert '<span class="aw-num">86\\.8 \\%</span>' in md
    assert "aw-num\">\\[0" not in md  # a matrix is text
    html = Table(["a"], [["−0.25"], ["AW"]]).to_html()
    assert '<td style="text-align: right">−0.25</td>' in html and "<td>AW</td>" in html
