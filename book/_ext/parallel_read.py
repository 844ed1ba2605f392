"""Sphinx reads (and so executes) the chapters two at a time (`make book`, `tools/build_book.py`).

Sphinx reads in parallel only when every extension declares it safe, and serially otherwise.
Two that jupyter-book loads declare nothing; each is marked safe here, for its own reason:

* ``sphinx_multitoc_numbering`` patches how the toctree collector numbers sections, which
  Sphinx runs in the main process once every document has been read and merged, and connects
  ``builder-inited``, which runs before reading;
* ``sphinx_jupyterbook_latex`` adds config values and nodes, connects ``config-inited`` and
  ``builder-inited`` (main process, before reading), and adds transforms that change only the
  doctree of the document being read (its attributes and hidden nodes, read from the config),
  never the shared environment.

Neither depends on the order or the process in which documents are read.
"""

from __future__ import annotations

from sphinx.application import Sphinx

UNDECLARED = ("sphinx_multitoc_numbering", "sphinx_jupyterbook_latex")


def setup(app: Sphinx) -> dict:
    for name in UNDECLARED:
        app.setup_extension(name)
        app.extensions[name].parallel_read_safe = True
    return {"parallel_read_safe": True, "parallel_write_safe": True}
