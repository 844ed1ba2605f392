"""pytest settings for the whole checkout (unit tests and chapters under nbval).

Every cell of a chapter runs in that chapter's kernel, in order: the cells of one notebook
form one xdist group (``--dist loadgroup``), so that two workers never split a notebook. Every
chapter asserts numbers it computes, so its cells carry the marker ``pins``: the kernel
matrix of ``make test`` runs them under every BLAS kernel.
"""

from __future__ import annotations

import pytest


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    for item in items:
        path = str(getattr(item, "path", ""))
        if path.endswith(".ipynb"):
            item.add_marker(pytest.mark.xdist_group(f"notebook-{item.path.stem}"))
            item.add_marker(pytest.mark.pins)
