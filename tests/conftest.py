"""Fixtures shared by the test modules.

The study of the default bench (designs, Table I, Figures 7 and 8) is the most expensive
object of the suite: one per test session (per xdist worker), shared by every module that
reads it. Those modules are in the xdist group ``"study"`` so that one worker builds it.
"""

from __future__ import annotations

import pytest

from aw.bench import Bench
from aw.study import Study


@pytest.fixture(scope="session")
def default_study() -> Study:
    """``Study(Bench.default())``, built once (its properties are memoised on the object)."""
    return Study(Bench.default())
