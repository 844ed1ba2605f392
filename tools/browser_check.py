"""The book as a browser shows it: each page opened in headless Chromium at 1280 px, after
MathJax has typeset it, and measured there.

``tools/check_book.py`` runs this after its text checks (``make book``). A copy of each
page, written beside it (so that its relative assets load), carries a script that waits for
the page's load and for MathJax, measures, and writes its findings as JSON into the page;
``chromium --headless --dump-dom`` prints the page as rendered and the findings are read back.
Rules (one line each, as the text checks):

- ``wide-equation``   a display equation wider than the article column, or overlapping its
                      equation number;
- ``wide-block``      a code block, table or figure wider than the article column (it scrolls
                      or sticks out);
- ``error-output``    a traceback or error output of a cell;
- ``raw-latex``       LaTeX left as text after MathJax ran: in the text, the title or the
                      sidebar;
- ``blank-glue``      a glued value that came out empty;
- ``broken-image``    an image that did not load;
- ``split-word``      a word of a table cell broken across two lines anywhere but after
                      ``_``, ``.``, ``/`` or a hyphen (a column too narrow for its words).

Independent of ``aw``. Chromium is Debian's package ``chromium``
(``apt-get install chromium``); ``CHROMIUM`` names another binary.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

WIDTH, HEIGHT = 1280, 2000
#: Chromium's virtual time for a page: loading, MathJax typesetting and the measurement
BUDGET_MS = 30000
MARK = "aw-browser-check"

SCRIPT = r"""
<script>
(function () {
  function rect(el) { return el.getBoundingClientRect(); }
  function overlap(a, b) {
    return a.left < b.right - 1 && b.left < a.right - 1 && a.top < b.bottom - 1 &&
           b.top < a.bottom - 1;
  }
  function text(el) { return (el.innerText || el.textContent || "").trim().slice(0, 70); }
  function measure() {
    var out = [];
    var art = document.querySelector("article.bd-article") || document.querySelector("main");
    if (!art) { out.push(["wide-block", "no article element"]); return out; }
    var col = rect(art);
    document.querySelectorAll("div.math, mjx-container[display='true']").forEach(function (el) {
      if (el.tagName !== "DIV" && el.closest("div.math")) return;  // measured with its div
      var box = el.tagName === "DIV" ? el.querySelector("mjx-container") : el;
      if (!box) return;
      var m = box.querySelector("mjx-math") || box;
      var r = rect(m);
      if (r.right > col.right + 1 || r.left < col.left - 1 || box.scrollWidth > box.clientWidth + 1)
        out.push(["wide-equation", (el.id || "a display equation") + ": " +
                  Math.round(Math.max(r.width, box.scrollWidth)) + " px in " +
                  Math.round(Math.min(box.clientWidth, col.width)) + " px"]);
      var no = el.tagName === "DIV" ? el.querySelector("span.eqno") : null;
      if (no && overlap(rect(no), r))
        out.push(["wide-equation", (el.id || "") + " runs under its number " + text(no)]);
    });
    art.querySelectorAll("pre, table, img, div.cell_output, div.highlight").forEach(function (el) {
      var r = rect(el);
      if (el.closest("div.math")) return;
      if (r.width === 0) return;  // hidden (a collapsed cell)
      if (r.right > col.right + 1 || el.scrollWidth > el.clientWidth + 1)
        out.push(["wide-block", el.tagName.toLowerCase() + " " +
                  Math.round(Math.max(r.width, el.scrollWidth)) + " px in a " +
                  Math.round(col.width) + " px column: " + text(el)]);
    });
    art.querySelectorAll(".output.traceback, .output.error, div.cell_output .stderr, " +
                         "div.cell_output .ansi-red-fg").forEach(function (el) {
      out.push(["error-output", text(el)]);
    });
    var tex = /\\(?:[A-Za-z]{2,}|[()\[\]{},;!])|\$[^$\s]/;
    function prose(root) {
      var clone = root.cloneNode(true);
      clone.querySelectorAll("pre, code, script, style, mjx-container, .math, " +
                             "mjx-assistive-mml, textarea").forEach(function (n) { n.remove(); });
      return clone.textContent || "";
    }
    [["the text", art], ["the sidebar", document.querySelector(".bd-sidebar-primary")]]
      .forEach(function (pair) {
        if (!pair[1]) return;
        var s = prose(pair[1]), m = s.match(tex);
        if (m) out.push(["raw-latex", pair[0] + ": …" +
                         s.slice(Math.max(0, m.index - 30), m.index + 30).replace(/\s+/g, " ") +
                         "…"]);
      });
    if (tex.test(document.title)) out.push(["raw-latex", "the title: " + document.title]);
    art.querySelectorAll(".pasted-text, .pasted-inline").forEach(function (el) {
      if (!(el.textContent || "").trim() && !el.querySelector("img, mjx-container"))
        out.push(["blank-glue", "an empty glued value near: " +
                  text(el.parentElement || el)]);
    });
    document.querySelectorAll("img").forEach(function (el) {
      if (!el.complete || el.naturalWidth === 0) out.push(["broken-image", el.src]);
    });
    art.querySelectorAll("table th, table td").forEach(function (cell) {
      var walk = document.createTreeWalker(cell, NodeFilter.SHOW_TEXT), node;
      while ((node = walk.nextNode())) {
        if (node.parentElement.closest("mjx-container, .math")) continue;
        var re = /\S+/g, m;
        while ((m = re.exec(node.data))) {
          var word = document.createRange();
          word.setStart(node, m.index);
          word.setEnd(node, m.index + m[0].length);
          if (word.getClientRects().length < 2) continue;
          var top = null;
          for (var i = 0; i < m[0].length; i++) {
            var ch = document.createRange();
            ch.setStart(node, m.index + i);
            ch.setEnd(node, m.index + i + 1);
            var r = ch.getBoundingClientRect();
            if (r.width === 0 && r.height === 0) continue;
            if (top !== null && r.top > top + 1 && !/[_.\/\-\u2010-\u2014]/.test(m[0][i - 1])) {
              out.push(["split-word", "\u201c" + m[0].slice(0, i) + "/" + m[0].slice(i) +
                        "\u201d in a table cell: " + text(cell)]);
              break;
            }
            top = r.top;
          }
        }
      }
    });
    return out;
  }
  function report() {
    var pre = document.createElement("div");
    pre.id = "MARK";
    pre.hidden = true;
    try { pre.textContent = JSON.stringify(measure()); }
    catch (e) { pre.textContent = JSON.stringify([["wide-block", "the check failed: " + e]]); }
    document.body.appendChild(pre);
  }
  window.addEventListener("load", function () {
    var mj = window.MathJax && MathJax.startup && MathJax.startup.promise;
    (mj ? MathJax.startup.promise : Promise.resolve()).then(function () {
      setTimeout(report, 100);
    });
  });
})();
</script>
""".replace("MARK", MARK)

FOUND_RE = re.compile(r'<div id="' + MARK + r'"[^>]*>(.*?)</div>', re.DOTALL)


def chromium() -> str | None:
    """The Chromium binary: ``$CHROMIUM``, else ``chromium`` or ``chromium-browser`` on the
    PATH; ``None`` when there is none."""
    named = os.environ.get("CHROMIUM")
    if named:
        return shutil.which(named) or (named if Path(named).is_file() else None)
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _unescape(s: str) -> str:
    return (s.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", '"')
            .replace("&#39;", "'").replace("&amp;", "&"))


def check_page(binary: str, page: Path) -> list[tuple[str, str]]:
    """The rules that fire on one page, as ``(rule, detail)``.

    Parameters
    ----------
    binary : str
        The Chromium binary.
    page : pathlib.Path
        An HTML page of the built book.

    Returns
    -------
    list of tuple
        ``(rule, detail)`` per finding; a page that did not report (it did not finish
        loading within the budget) is one ``wide-block`` finding saying so.
    """
    html = page.read_text(encoding="utf-8")
    if re.search(r'<meta[^>]+http-equiv="refresh"', html, re.IGNORECASE):
        return []  # a redirect: the page it leads to is checked itself
    copy = page.with_name(f".{MARK}-{page.name}")
    copy.write_text(html.replace("</body>", SCRIPT + "</body>", 1), encoding="utf-8")
    try:
        proc = subprocess.run(
            [binary, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
             f"--window-size={WIDTH},{HEIGHT}", f"--virtual-time-budget={BUDGET_MS}",
             "--dump-dom", copy.resolve().as_uri()],
            capture_output=True, text=True, timeout=180)
    finally:
        copy.unlink(missing_ok=True)
    m = FOUND_RE.search(proc.stdout)
    if not m:
        return [("wide-block", f"the page did not report within {BUDGET_MS} ms of virtual "
                 f"time (chromium exit {proc.returncode})")]
    return [(rule, detail) for rule, detail in json.loads(_unescape(m.group(1)))]


def check_pages(pages: list[Path], workers: int = 2) -> dict[Path, list[tuple[str, str]]]:
    """``check_page`` for every page, ``workers`` browsers at a time.

    Parameters
    ----------
    pages : list of pathlib.Path
        The pages.
    workers : int, optional
        Browsers run at once (default 2, the machine's cores).

    Returns
    -------
    dict
        Page -> its findings.

    Raises
    ------
    FileNotFoundError
        No Chromium (``chromium()`` is ``None``).
    """
    binary = chromium()
    if binary is None:
        raise FileNotFoundError("no chromium on the PATH: install Debian's package "
                                "(apt-get install chromium) or set CHROMIUM")
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return dict(zip(pages, pool.map(lambda p: check_page(binary, p), pages), strict=True))
