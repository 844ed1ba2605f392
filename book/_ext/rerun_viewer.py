"""Serve rerun's web viewer with the book, offline, so that a reader can open a recording in
the browser without installing rerun.

The viewer is the one the pinned PyPI package ``rerun-notebook`` ships for notebooks (its
``static`` folder: ``widget.js``, ``widget.css`` and ``re_viewer_bg.wasm``, the version of
``rerun-sdk``). At the end of a build they are copied to ``_static/rerun/`` with a page
``viewer.html`` that renders the widget on a whole page for the recording named by its query,
``viewer.html?url=recordings/fig7.rrd``, and the chapters' recordings (``book/_recordings``)
are copied to ``_static/rerun/recordings/``. The viewer loads a WebAssembly module and the
recording by ``fetch``, which browsers allow over HTTP only: the page says so when it is
opened from a ``file://`` URL.
"""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

from sphinx.application import Sphinx

FILES = ("widget.js", "widget.css", "re_viewer_bg.wasm")

PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>Recording — rerun viewer</title>
<link rel="stylesheet" href="widget.css">
<style>
  html, body { margin: 0; height: 100%; font-family: sans-serif; }
  #viewer, #viewer > div { width: 100%; height: 100vh; }
  #note { padding: 2em; max-width: 40em; }
</style>
</head><body>
<div id="viewer"></div>
<script type="module">
const url = new URLSearchParams(location.search).get("url");
const el = document.getElementById("viewer");
if (location.protocol === "file:") {
  el.innerHTML = '<p id="note">The viewer loads its WebAssembly and the recording over HTTP ' +
    "only. Serve the book, e.g. <code>python -m http.server -d _build/html</code>, and open " +
    "this page from there, or open the recording with <code>rerun FILE.rrd</code>.</p>";
} else if (!url) {
  el.innerHTML = '<p id="note">No recording: open this page as viewer.html?url=FILE.rrd.</p>';
} else {
  const { default: widget } = await import("./widget.js");
  // the widget's model, as a notebook front end would hold it (anywidget's interface)
  const state = { _url: new URL(url, location.href).href, _width: window.innerWidth,
                  _height: window.innerHeight,
                  _panel_states: null, _fallback_token: null, _theme: null };
  const model = { get: (k) => state[k], set: (k, v) => { state[k] = v; },
                  save_changes() {}, on() {}, off() {}, send() {} };
  widget.render({ model, el });
}
</script>
</body></html>
"""


def _static_folder() -> Path:
    spec = importlib.util.find_spec("rerun_notebook")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("rerun_viewer: the package rerun-notebook is not installed")
    folder = Path(list(spec.submodule_search_locations)[0]) / "static"
    missing = [f for f in FILES if not (folder / f).is_file()]
    if missing:
        raise RuntimeError(f"rerun_viewer: {', '.join(missing)} missing in {folder}")
    return folder


def _copy(app: Sphinx, exception: Exception | None) -> None:
    if exception is not None or app.builder.format != "html":
        return
    out = Path(app.outdir) / "_static" / "rerun"
    (out / "recordings").mkdir(parents=True, exist_ok=True)
    src = _static_folder()
    for name in FILES:
        shutil.copyfile(src / name, out / name)
    (out / "viewer.html").write_text(PAGE, encoding="utf-8")
    for rrd in sorted((Path(app.srcdir) / "book" / "_recordings").glob("*.rrd")):
        shutil.copyfile(rrd, out / "recordings" / rrd.name)


def setup(app: Sphinx) -> dict:
    _static_folder()  # fail at the start of a build, not at its end
    app.connect("build-finished", _copy)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
