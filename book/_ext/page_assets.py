"""Page fixes for the HTML build: one copy of each script, alt texts that are not paths, and
the book's style sheet (tables and code at the column width, ``static/aw.css``).

- **Scripts.** sphinx-thebe and sphinx-togglebutton add inline scripts both to the builder
  (``filename=None``) and to the registry, from which the builder re-reads them
  (``filename=''``); Sphinx then sees two different assets and every page carries the Thebe
  configuration and the toggle selector twice. At ``html-page-context`` the page's script list
  is reduced to the first copy of each (same source file, or same inline body).
- **Alt texts.** An image without an ``alt`` attribute is written with its file path as alt
  text (every notebook figure is). An image inside a figure gets the figure's caption as alt
  text; an image whose alt is explicit is left alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from docutils import nodes
from sphinx.application import Sphinx

_ALT_MAX = 240


def _script_key(script: Any) -> tuple[str, tuple]:
    filename = getattr(script, "filename", script) or ""
    attrs = getattr(script, "attributes", {}) or {}
    return str(filename), tuple(sorted((k, str(v)) for k, v in attrs.items() if k != "priority"))


def _dedupe_scripts(app: Sphinx, pagename: str, templatename: str, context: dict,
                    doctree: Any) -> None:
    scripts = context.get("script_files")
    if not scripts:
        return
    seen: set = set()
    unique = []
    for script in scripts:
        key = _script_key(script)
        if key not in seen:
            seen.add(key)
            unique.append(script)
    context["script_files"] = unique


def _caption_alt(figure: nodes.figure) -> str | None:
    for caption in figure.findall(nodes.caption):
        text = " ".join(caption.astext().split())
        if text:
            return text if len(text) <= _ALT_MAX else text[: _ALT_MAX - 1] + "…"
    return None


def _set_alt(app: Sphinx, doctree: nodes.document, docname: str) -> None:
    for image in doctree.findall(nodes.image):
        alt = image.get("alt")
        if alt and alt != image.get("uri"):
            continue
        parent = image.parent
        while parent is not None and not isinstance(parent, nodes.figure):
            parent = parent.parent
        text = _caption_alt(parent) if parent is not None else None
        if text:
            image["alt"] = text


def _static(app: Sphinx) -> None:
    app.config.html_static_path.append(str(Path(__file__).parent / "static"))


def setup(app: Sphinx) -> dict:
    app.connect("builder-inited", _static)
    app.add_css_file("aw.css")
    app.connect("html-page-context", _dedupe_scripts, priority=900)
    app.connect("doctree-resolved", _set_alt)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
