"""Solver settings, given once: which SDP solver, the strictness δ and how often to escalate it."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from aw.errors import AWInputError

__all__ = ["CONSTRUCTED_STRICTNESS", "DEFAULT_STRICTNESS", "SOLVERS", "SolverOptions"]

SOLVERS = ("clarabel", "scs")
#: strictness δ of ``F ⪯ −δ I`` per solver (SCS is a first-order method and less accurate).
DEFAULT_STRICTNESS = {"clarabel": 1e-6, "scs": 1e-4}
#: strictness of a certificate constructed without a solver (``LMIProblem.construct``): it
#: needs no allowance for a solver's inaccuracy, only a margin far above the rounding level
#: (δ/10 = 1e-9 against the 100 n ε ‖F‖ of the re-check), whatever the solver. A larger δ
#: would cost an H2 bound δ/10 × trace(M Lyap(A, I) Mᵀ): 1.7e-4 on the bench at δ = 1e-6.
CONSTRUCTED_STRICTNESS = 1e-8


@dataclass(frozen=True)
class SolverOptions:
    """How every LMI problem of the package is solved and re-checked.

    Parameters
    ----------
    solver : ``"clarabel"`` (interior point, default) or ``"scs"`` (first order).
    strictness : δ of ``F ⪯ −δ I``; ``None`` takes the solver's default of
        ``DEFAULT_STRICTNESS`` (book appendix, :ref:`app-balancing`).
    attempts : how many strictness levels δ, 10δ, 100δ, … are tried when the numpy
        re-check of a solution fails (1 = no escalation).
    cache : a directory where solver results are stored by the exact data of each solve and
        read back when the same data come again (``aw.core.lmi.cache``); the default is the
        environment variable ``AW_SOLVE_CACHE`` (none when unset or empty). Every result
        read back is re-checked in numpy as a fresh one is.

    Examples
    --------
    >>> SolverOptions().delta, SolverOptions("scs").delta
    (1e-06, 0.0001)
    """

    solver: str = "clarabel"
    strictness: float | None = None
    attempts: int = 3
    cache: str | None = field(default_factory=lambda: os.environ.get("AW_SOLVE_CACHE") or None)

    def __post_init__(self) -> None:
        name = str(self.solver).lower()
        if name not in SOLVERS:
            raise AWInputError(f"unknown solver '{self.solver}'; choose one of "
                               f"{', '.join(SOLVERS)}")
        object.__setattr__(self, "solver", name)
        if self.strictness is not None:
            try:
                d = float(self.strictness)
            except (TypeError, ValueError):
                raise AWInputError(f"strictness must be a positive number, got "
                                   f"{self.strictness!r}") from None
            if not d > 0 or d == float("inf"):
                raise AWInputError(f"strictness must be positive, got {self.strictness}")
            object.__setattr__(self, "strictness", d)
        if not isinstance(self.attempts, int) or self.attempts < 1:
            raise AWInputError(f"attempts must be a positive integer, got {self.attempts!r}")
        if self.cache is not None and not isinstance(self.cache, str | os.PathLike):
            raise AWInputError(f"cache must be a directory path, got {self.cache!r}")

    @property
    def delta(self) -> float:
        """The strictness δ in force.

        Returns
        -------
        float
            The given ``strictness``, else the solver's ``DEFAULT_STRICTNESS``.
        """
        return DEFAULT_STRICTNESS[self.solver] if self.strictness is None else self.strictness

    @property
    def constructed_delta(self) -> float:
        """The strictness of a constructed certificate: the given δ, else
        ``CONSTRUCTED_STRICTNESS``.

        Returns
        -------
        float
            The given ``strictness``, else ``CONSTRUCTED_STRICTNESS`` (1e-8), whatever the
            solver.

        Examples
        --------
        >>> SolverOptions().constructed_delta, SolverOptions(strictness=1e-5).constructed_delta
        (1e-08, 1e-05)
        """
        return CONSTRUCTED_STRICTNESS if self.strictness is None else self.strictness
