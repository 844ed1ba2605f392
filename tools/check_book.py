"""Check the built HTML book for what a reader must not see.

Usage: ``python tools/check_book.py _build/html`` (``make book`` runs it after the build).
Walks every ``*.html`` page under the given folder and reports, one line each,

- ``notes-ref``      a reference to the developers' working notes (the word "notes" in
                     capitals, as in "<that word> §3") in the text;
- ``unrendered``     an unrendered MyST/RST role (``{glue:text}`...``, ``:mod:`...``) or a
                     ``{glue`` left in the text;
- ``plumbing``       a shown code cell that calls ``glue(``, ``assert``s or carries ``# noqa``
                     (such cells must be tagged ``remove-input``, or ``hide-input``);
- ``dup-script``     the same ``<script>`` (same ``src``, or same inline body) twice on a page;
- ``wide-pre``       a line longer than 100 characters inside a ``<pre>`` block;
- ``alt-path``       an image whose alt text is missing or is a file path;
- ``broken-link``    a local link (``href``/``src``, e.g. a download) whose file is missing;
- ``no-table``       a chapter page that speaks of a table ("the table below", "Table 5.1")
                     but contains no HTML ``<table>``;
- ``pre-table``      a cell output ``<pre>`` laid out in columns (a printed table or array);
- ``unnumbered-table`` a table on a chapter page without a numbered caption ("Table 5.1"):
                     every table is captioned and can be referred to (``aw.io.tables.Table``
                     with ``name``); the landing page's glued copies are exempt.

Then every page is opened in headless Chromium at 1280 px after MathJax has run
(``tools/browser_check.py``: ``wide-equation``, ``wide-block``, ``error-output``,
``raw-latex``, ``blank-glue``, ``broken-image``, ``split-word``); without Chromium the check
fails with ``no-browser`` and the line that installs it. ``--no-browser`` skips this part.

Exit status 0 when clean, 1 when any rule fires, 2 on bad usage. Independent of ``aw``.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, urlsplit

from bs4 import BeautifulSoup

sys.path.insert(0, str(Path(__file__).resolve().parent))
import browser_check  # noqa: E402  (tools/ is not a package)

MAX_PRE_LINE = 100
# the capitalised word, spelt in two pieces so that this file does not contain it
CAPS_NOTE_RE = re.compile(r"\bN" r"OTES\b")
ROLE_RE = re.compile(r"\{[A-Za-z][\w:-]*\}`|(?<![\w`]):(?:[a-z]+:)?[a-z]+:`[^`]+`|\{glue")
#: a LaTeX command left as text in a link (a cross-reference to a title with math)
RAW_TEX_RE = re.compile(r"\\(?:[A-Za-z]{2,}|[,;!])")
PLUMBING_RE = re.compile(r"\bglue\(|^\s*assert\b|#\s*noqa", re.MULTILINE)
TABLE_WORD_RE = re.compile(
    r"\btable (?:below|above)\b|\bfollowing table\b|\bTable \d+\.\d+\b", re.IGNORECASE)
# An output <pre> whose lines are laid out in columns: a print() dump of a table.
COLUMN_GAP_RE = re.compile(r"\S {2,}\S")
IMAGE_PATH_RE = re.compile(r"^\S*[/\\]\S*$|^\S+\.(?:png|jpe?g|svg|gif|webp|pdf)$", re.IGNORECASE)
CHAPTER_RE = re.compile(r"^\d\d_.*\.html$|^index\.html$")
NUMBERED_RE = re.compile(r"^\d\d_.*\.html$")
SKIP_DIRS = {"_static", "_sources", "_images", "_downloads", "_sphinx_design_static"}


@dataclass(frozen=True)
class Finding:
    """One rule that fired on one page."""

    page: str
    rule: str
    detail: str

    def __str__(self) -> str:
        return f"{self.page}: {self.rule}: {self.detail}"


def _short(text: str, width: int = 80) -> str:
    text = " ".join(text.split())
    return text if len(text) <= width else text[: width - 1] + "…"


def _article(soup: BeautifulSoup):
    """The page's own content: the theme's article without navigation and tables of contents."""
    main = soup.find("article") or soup.find(attrs={"role": "main"}) or soup.body or soup
    main = BeautifulSoup(str(main), "html.parser")
    for tag in main.select("nav, .toctree-wrapper, .prev-next-area, .headerlink"):
        tag.decompose()
    return main


def _prose_text(node) -> str:
    """Text of ``node`` without ``<pre>``, ``<code>``, ``<script>`` and ``<style>``."""
    clone = BeautifulSoup(str(node), "html.parser")
    for tag in clone.find_all(["pre", "code", "script", "style"]):
        tag.decompose()
    return clone.get_text(" ")


def _local_target(page: Path, root: Path, url: str) -> Path | None:
    parts = urlsplit(url)
    if parts.scheme or parts.netloc or url.startswith(("#", "data:", "mailto:", "javascript:")):
        return None
    if not parts.path:
        return None
    target = (page.parent / unquote(parts.path)).resolve()
    return target if root.resolve() in target.parents or target == root.resolve() else target


def check_page(page: Path, root: Path) -> list[Finding]:
    """All findings on one HTML page; ``root`` is the build folder (for relative names)."""
    name = page.relative_to(root).as_posix()
    soup = BeautifulSoup(page.read_text(encoding="utf-8"), "html.parser")
    main = _article(soup)
    found: list[Finding] = []

    def add(rule: str, detail: str) -> None:
        found.append(Finding(name, rule, detail))

    text = main.get_text(" ")
    for m in CAPS_NOTE_RE.finditer(text):
        add("notes-ref", _short(text[max(0, m.start() - 30): m.end() + 30]))
    prose = _prose_text(main)
    for m in ROLE_RE.finditer(prose):
        add("unrendered", _short(prose[max(0, m.start() - 20): m.end() + 40]))

    for cell in main.select("div.cell_input"):
        outer = cell.find_parent("div", class_="cell")
        if outer is not None and {"tag_hide-input", "tag_hide-cell"} & set(outer["class"]):
            continue  # folded away: the reader sees it only on request
        src = cell.get_text()
        m = PLUMBING_RE.search(src)
        if m:
            line = src[src.rfind("\n", 0, m.start()) + 1: src.find("\n", m.end())]
            add("plumbing", _short(line))

    seen: set[tuple[str, str]] = set()
    for script in soup.find_all("script"):
        key = (script.get("src") or "", "" if script.get("src") else script.get_text().strip())
        if key == ("", ""):
            continue
        if key in seen:
            add("dup-script", _short(key[0] or key[1]))
        seen.add(key)

    for a in main.find_all("a"):
        if a.find(class_=re.compile("math|MathJax")) is not None:
            continue
        m = RAW_TEX_RE.search(a.get_text())
        if m:
            add("raw-tex", _short(a.get_text()))

    for pre in main.find_all("pre"):
        for line in pre.get_text().splitlines():
            if len(line) > MAX_PRE_LINE:
                add("wide-pre", f"{len(line)} characters: {_short(line, 60)}")

    for img in main.find_all("img"):
        alt = (img.get("alt") or "").strip()
        if not alt or IMAGE_PATH_RE.match(alt):
            add("alt-path", f"alt={alt!r} src={img.get('src')!r}")

    for tag, attr in (("a", "href"), ("img", "src"), ("script", "src"), ("link", "href")):
        for el in soup.find_all(tag):
            url = el.get(attr)
            if not url:
                continue
            target = _local_target(page, root, url)
            if target is not None and not target.exists():
                add("broken-link", f"<{tag} {attr}={url!r}>")

    for pre in main.select("div.cell_output pre, div.output pre"):
        lines = [ln for ln in pre.get_text().splitlines() if ln.strip()]
        if len(lines) >= 3 and sum(len(COLUMN_GAP_RE.findall(ln)) >= 2 for ln in lines) >= 3:
            add("pre-table", _short(lines[0]))

    if NUMBERED_RE.match(page.name):
        for table in main.find_all("table"):
            caption = table.find("caption")
            if caption is None or caption.find(class_="caption-number") is None:
                first = table.find(["th", "td"])
                add("unnumbered-table", "a table without a numbered caption, starting "
                    + repr(_short(first.get_text(), 40) if first else ""))

    if CHAPTER_RE.match(page.name) and main.find("table") is None:
        m = TABLE_WORD_RE.search(prose)
        if m:
            add("no-table", "speaks of a table: "
                + _short(prose[max(0, m.start() - 40): m.end() + 30]))
    return found


def check_build(root: Path, browser: bool = True) -> list[Finding]:
    """Findings on every page under ``root`` (the HTML build folder): the text rules, then
    (``browser``) the rules of ``browser_check`` on each page as headless Chromium renders
    it; no Chromium is one ``no-browser`` finding that says how to install it."""
    pages = sorted(p for p in root.rglob("*.html")
                   if not SKIP_DIRS.intersection(p.relative_to(root).parts)
                   and p.name not in {"genindex.html", "search.html"}
                   and not p.name.startswith("."))
    found = [f for p in pages for f in check_page(p, root)]
    if not browser:
        return found
    try:
        rendered = browser_check.check_pages(pages)
    except FileNotFoundError as exc:
        return [*found, Finding(str(root), "no-browser", str(exc))]
    for page, hits in rendered.items():
        found += [Finding(str(page.relative_to(root)), rule, _short(detail, 110))
                  for rule, detail in hits]
    return found


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    browser = "--no-browser" not in args
    args = [a for a in args if a != "--no-browser"]
    if len(args) != 1 or not Path(args[0]).is_dir():
        print("usage: check_book.py [--no-browser] HTML_FOLDER", file=sys.stderr)
        return 2
    root = Path(args[0])
    findings = check_build(root, browser=browser)
    for f in findings:
        print(f)
    n_pages = sum(1 for _ in root.rglob("*.html"))
    print(f"check_book: {len(findings)} finding(s) in {root} ({n_pages} pages)",
          file=sys.stderr)
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
