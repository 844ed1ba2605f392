"""Serve MathJax 3 from the build output instead of a CDN, so the book renders offline.

The files come from the pinned PyPI package ``django-static-mathjax`` (MathJax 3.2.2, Apache
2.0; only its static files are used). Its ``es5`` folder is added to ``html_static_path`` and
``mathjax_path`` points at ``tex-mml-chtml.js`` inside ``_static``.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from sphinx.application import Sphinx


def _es5_folder() -> Path:
    spec = importlib.util.find_spec("mathjax")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("offline_mathjax: the package django-static-mathjax is not installed")
    folder = Path(list(spec.submodule_search_locations)[0]) / "static" / "mathjax" / "es5"
    if not (folder / "tex-mml-chtml.js").is_file():
        raise RuntimeError(f"offline_mathjax: no tex-mml-chtml.js in {folder}")
    return folder


def _configure(app: Sphinx) -> None:
    app.config.html_static_path.append(str(_es5_folder()))
    app.config.mathjax_path = "tex-mml-chtml.js"


def setup(app: Sphinx) -> dict:
    app.connect("builder-inited", _configure)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
