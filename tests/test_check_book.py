"""The book check (tools/check_book.py): every rule fires on a small bad page and stays
silent on the matching good page."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location(
    "check_book", Path(__file__).resolve().parents[1] / "tools" / "check_book.py")
check_book = importlib.util.module_from_spec(_SPEC)
sys.modules["check_book"] = check_book
_SPEC.loader.exec_module(check_book)


def _page(body: str, head: str = "") -> str:
    return (f"<html><head>{head}</head><body><article class='bd-article'>{body}"
            "</article></body></html>")


OUT = "<div class='cell'><div class='cell_output docutils container'><pre>{}</pre></div></div>"
INP = "<div class='cell'><div class='cell_input docutils container'><pre>{}</pre></div></div>"
HIDDEN = ("<div class='cell tag_hide-input'><div class='cell_input docutils container'>"
          "<pre>{}</pre></div></div>")
TABLE = ("<table><caption><span class='caption-number'>Table 1.1 </span>"
         "<span class='caption-text'>One.</span></caption><tr><td>1</td></tr></table>")

# rule: (bad page, good page); both are written as book/01_x.html (a chapter page)
CASES = {
    "notes-ref": (_page("<p>as derived in " + "N" + "OTES §3</p>"),
                  _page("<p>as derived in the appendix, section 3 (notes on signs)</p>")),
    "unrendered": (_page("<p>the gain {glue:text}`gamma:.3g` is small</p>"),
                   _page("<p>the gain <span>0.532</span> is small</p>")),
    "plumbing": (_page(INP.format("x = 1\nglue('x', x)")),
                 _page(INP.format("fig = plot(loop)\nfig.show()")
                       + HIDDEN.format("glue('x', x)\nassert x > 0"))),
    "dup-script": (_page("", head="<script>var a = 1;</script><script>var a = 1;</script>"),
                   _page("", head="<script>var a = 1;</script><script>var b = 2;</script>")),
    "raw-tex": (_page("<p>see <a href='#x'>Appendix: the feedthrough \\tilde L</a></p>"),
                _page("<p>see <a href='#x'>the appendix on the feedthrough</a></p>")),
    "wide-pre": (_page(OUT.format("x" * 101)), _page(OUT.format("x" * 100))),
    "alt-path": (_page("<img alt='../_images/abc.png' src='../_images/abc.png'/>"),
                 _page("<img alt='Shaft torque of three designs' src='../_images/abc.png'/>")),
    "broken-link": (_page("<a class='download' href='../_downloads/missing.csv'>data</a>"),
                    _page("<a class='download' href='../_downloads/present.csv'>data</a>")),
    "no-table": (_page("<p>The table below lists the designs.</p><pre>a  b</pre>"),
                 _page(f"<p>The table below lists the designs.</p>{TABLE}")),
    "unnumbered-table": (_page("<table><tr><th>design</th></tr></table>"), _page(TABLE)),
    "pre-table": (_page(OUT.format("design  gamma  IAE\nAW  1.82  0.3\nAWQ  1.58  0.2")),
                  _page(OUT.format("Clarabel solved the LMI in 12 iterations\nstatus: optimal\n"
                                   "certificate re-checked in numpy"))),
}


def _write(tmp_path: Path, html: str) -> Path:
    root = tmp_path / "html"
    (root / "book").mkdir(parents=True)
    (root / "_downloads").mkdir()
    (root / "_images").mkdir()
    (root / "_downloads" / "present.csv").write_text("a,b\n")
    (root / "_images" / "abc.png").write_bytes(b"\x89PNG")
    (root / "book" / "01_x.html").write_text(html, encoding="utf-8")
    return root


@pytest.mark.parametrize("rule", sorted(CASES))
def test_rule_fires_on_bad_page_only(tmp_path, rule):
    bad, good = CASES[rule]
    bad_rules = {f.rule for f in check_book.check_build(_write(tmp_path / "bad", bad),
                                                        browser=False)}
    good_rules = {f.rule for f in check_book.check_build(_write(tmp_path / "good", good),
                                                         browser=False)}
    assert rule in bad_rules
    assert good_rules == set(), good_rules


def test_good_pages_pass_and_exit_codes(tmp_path, capsys):
    root = _write(tmp_path, _page(f"<p>Table 5.1 reports the designs.</p>{TABLE}"))
    assert check_book.main(["--no-browser", str(root)]) == 0
    bad = _write(tmp_path / "b", CASES["wide-pre"][0])
    assert check_book.main(["--no-browser", str(bad)]) == 1
    assert "wide-pre" in capsys.readouterr().out
    assert check_book.main([str(tmp_path / "no_such_dir")]) == 2


def test_table_rule_only_on_chapter_pages(tmp_path):
    root = _write(tmp_path, "")
    (root / "book" / "appendix.html").write_text(CASES["no-table"][0], encoding="utf-8")
    assert not [f for f in check_book.check_build(root, browser=False) if f.rule == "no-table"]


BROWSER_BAD = _page(
    "<div class='math notranslate nohighlight' id='equation-wide'><span class='eqno'>(1.1)"
    "</span><mjx-container display='true' style='display:block'><mjx-math "
    "style='display:inline-block; width:1500px'>x</mjx-math></mjx-container></div>"
    "<div class='highlight'><pre>" + "y" * 400 + "</pre></div>"
    "<div class='cell_output'><div class='output traceback'>Traceback (most recent call last)"
    "</div></div>"
    "<p>the dissipation inequality \\frac{d}{dt} V is negative</p>"
    "<p>the gain is <span class='pasted-text'></span> here</p>"
    "<img alt='a plot of nothing' src='../_images/missing.png'/>"
    "<table><tr><td style='width:60px; max-width:60px; overflow-wrap:anywhere'>"
    "unconstrainedovershoot</td></tr></table>")
BROWSER_GOOD = _page(
    "<div class='math notranslate nohighlight' id='equation-fine'><span class='eqno' "
    "style='float:right'>(1.1)</span><mjx-container display='true' style='display:block; "
    "text-align:center'><mjx-math style='display:inline-block; width:200px'>x</mjx-math>"
    "</mjx-container></div><div class='highlight'><pre>y = 1</pre></div>"
    "<p>the gain is <span class='pasted-text'>0.532</span> here</p>"
    "<table><caption><span class='caption-number'>Table 1.1 </span>Designs</caption>"
    "<tr><td style='width:60px; max-width:60px'>AW_<wbr>QcRc_<wbr>DeltaAct "
    "well-posed</td></tr></table>")


def test_the_browser_rules_fire_on_a_bad_page_only(tmp_path):
    """Rendered in headless Chromium: a display equation wider than the column and under
    its number, a wide code block, a traceback, raw LaTeX, an empty glued value, a broken
    image and a word of a table cell broken inside are found (a break after "_" is not);
    the matching good page is clean."""
    if check_book.browser_check.chromium() is None:
        pytest.skip("no chromium (apt-get install chromium)")
    style = "<style>article.bd-article { width: 700px; }</style>"
    bad = _write(tmp_path / "bad", BROWSER_BAD.replace("<head>", "<head>" + style))
    good = _write(tmp_path / "good", BROWSER_GOOD.replace("<head>", "<head>" + style))
    found = {f.rule for f in check_book.check_build(bad)}
    assert {"wide-equation", "wide-block", "error-output", "raw-latex", "blank-glue",
            "broken-image", "split-word"} <= found, found
    assert check_book.check_build(good) == []
