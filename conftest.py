"""pytest settings for the whole checkout (unit tests and chapters under nbval).

Every cell of a chapter runs in that chapter's kernel, in order: the cells of one notebook
form one xdist group (``--dist loadgroup``), so that two workers never split a notebook.
Chapter 5 computes the default bench's study, as the test modules of the group ``"study"``
do: it joins that group, so that it runs after them on the same worker and reads their SDP
results back from the run's solve cache (``aw.core.lmi.cache``) instead of solving them at the
same time on the other core. Every
chapter asserts numbers it computes, so its cells carry the marker ``pins``: the kernel
matrix of ``make test`` runs them under every BLAS kernel.
"""

from __future__ import annotations

import pytest

#: the chapters that build ``Study(Bench.default())`` in full (designs, Table I)
STUDY_CHAPTERS = {"05_engine_bench"}


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    for item in items:
        path = str(getattr(item, "path", ""))
        if path.endswith(".ipynb"):
            group = "study" if item.path.stem in STUDY_CHAPTERS else f"notebook-{item.path.stem}"
            item.add_marker(pytest.mark.xdist_group(group))
            item.add_marker(pytest.mark.pins)
