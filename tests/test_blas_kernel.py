"""The kernel matrix of ``make test`` is not void: the OpenBLAS kernel that
``OPENBLAS_CORETYPE`` forces is the one numpy's and scipy's OpenBLAS run (a build without
run-time kernel selection would silently ignore the variable)."""

from __future__ import annotations

import os

import numpy as np
import pytest
import scipy.linalg  # noqa: F401 — loads scipy's own OpenBLAS
import threadpoolctl

pytestmark = pytest.mark.pins

#: names OpenBLAS reports for a requested core type where they differ from the request
ALIASES = {"prescott": {"prescott", "katmai"}}


def test_the_forced_kernel_is_in_force():
    want = os.environ.get("OPENBLAS_CORETYPE", "").strip().lower()
    if not want:
        pytest.skip("no kernel forced (OPENBLAS_CORETYPE unset)")
    np.linalg.eigvals(np.eye(3))
    archs = {str(i.get("architecture", "")).lower() for i in threadpoolctl.threadpool_info()
             if i.get("internal_api") == "openblas"}
    assert archs, "numpy's OpenBLAS is not loaded"
    assert archs <= ALIASES.get(want, {want}), (want, archs)
