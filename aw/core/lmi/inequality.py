"""The statement of one LMI inequality, shared by the problem and its certificates.

A builder takes ``(v, ops)``: ``v`` holds the variables by name (cvxpy variables while
solving, numpy arrays while re-checking) and ``ops`` the operations that differ between the
two (``ops.bmat`` is ``cvxpy.bmat`` or ``numpy.block``; ``ops.trace``, ``ops.diag``), so the
inequality that is verified is the one that was imposed (``aw.core.lmi.problem``) and the one a
certificate of infeasibility is for (``aw.core.lmi.farkas``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace

import cvxpy as cp
import numpy as np

__all__ = ["CVXPY_OPS", "NUMPY_OPS", "Builder", "Inequality"]

#: operations for builders while the SDP is built
CVXPY_OPS = SimpleNamespace(bmat=cp.bmat, trace=cp.trace, diag=cp.diag, backend="cvxpy")
#: operations for builders while the solution is re-checked
NUMPY_OPS = SimpleNamespace(bmat=np.block, trace=np.trace, diag=np.diag, backend="numpy")

Builder = Callable[[SimpleNamespace, SimpleNamespace], object]


@dataclass(frozen=True)
class Inequality:
    """One registered inequality ``F(v) ≺ 0`` (``sense="<0"``) or ``F(v) ≻ 0`` (``">0"``).

    Attributes
    ----------
    name : shown in the certificate and in error messages.
    builder : ``(v, ops) -> F``, a matrix (or a scalar for ``scalar=True``).
    sense : ``"<0"`` or ``">0"``.
    imposed : imposed with strictness δ while solving; ``False`` for an inequality that is
        implied by the others and only re-checked (e.g. X ≻ 0 from a Lyapunov LMI).
    strict : the re-check margin uses δ (``max(δ/10, rounding)``); ``False`` checks it
        against the rounding level only (margin of δ = 0).
    scalar : a scalar inequality ``f ≷ 0`` (imposed ``f ≥ δ`` / ``f ≤ −δ``).
    """

    name: str
    builder: Builder
    sense: str = "<0"
    imposed: bool = True
    strict: bool = True
    scalar: bool = False
