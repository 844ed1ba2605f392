"""Solving LMI problems and re-checking their certificates in numpy.

A solver's status is never taken as proof. Every LMI ``F(x) ≺ 0`` is imposed as
``F(x) ⪯ −δ I`` with a stated strictness ``δ``; after the solve, each block is rebuilt in
numpy from the returned variables and its extreme eigenvalue is compared with the
verification margin ``max(δ / 10, 100 · n · eps · ‖F‖₂)`` (strictly inside the cone, and far
above the rounding error of the eigenvalue computation). The result carries this
``Certificate``; ``verified`` is true only when every check passed.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

import cvxpy as cp
import numpy as np

from aw.errors import AWInputError, CertificateError, LMIInfeasibleError

__all__ = [
    "Certificate",
    "LMICheck",
    "SOLVERS",
    "DEFAULT_STRICTNESS",
    "check_negative",
    "check_positive",
    "check_scalar",
    "certify",
    "solve",
    "strictness_for",
    "value",
    "sym",
]

T = TypeVar("T")

SOLVERS = ("clarabel", "scs")
#: strictness δ of ``F ⪯ −δ I`` per solver (SCS is a first-order method and less accurate).
DEFAULT_STRICTNESS = {"clarabel": 1e-6, "scs": 1e-4}

_INFEASIBLE = {cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE, cp.UNBOUNDED, cp.UNBOUNDED_INACCURATE}


@dataclass(frozen=True)
class LMICheck:
    """One re-checked constraint.

    ``value`` is the largest eigenvalue of F for ``F ≺ 0`` (sense ``"<0"``), the smallest
    eigenvalue for ``F ≻ 0`` (sense ``">0"``), or the scalar for a scalar inequality; the check
    passes when ``value < −margin`` (``"<0"``) or ``value > margin`` (``">0"``).
    """

    name: str
    sense: str
    value: float
    margin: float

    @property
    def passed(self) -> bool:
        if not np.isfinite(self.value):
            return False
        ok = self.value < -self.margin if self.sense == "<0" else self.value > self.margin
        return bool(ok)

    def as_dict(self) -> dict:
        return {"name": self.name, "sense": self.sense, "value": float(self.value),
                "margin": float(self.margin), "passed": bool(self.passed)}


@dataclass(frozen=True)
class Certificate:
    """The numpy re-check of an LMI solution."""

    problem: str
    solver: str
    status: str
    solve_time: float
    strictness: float
    checks: tuple[LMICheck, ...] = field(default_factory=tuple)

    @property
    def verified(self) -> bool:
        return bool(self.checks) and all(c.passed for c in self.checks)

    @property
    def worst(self) -> LMICheck:
        """The check with the least slack (relative to its margin)."""
        def slack(c: LMICheck) -> float:
            return (-c.value - c.margin) if c.sense == "<0" else (c.value - c.margin)
        return min(self.checks, key=slack)

    def as_dict(self) -> dict:
        return {"problem": self.problem, "solver": self.solver, "status": self.status,
                "solve_time_s": self.solve_time, "strictness": self.strictness,
                "verified": self.verified, "checks": [c.as_dict() for c in self.checks]}

    def require(self) -> Certificate:
        """Return self if verified, else raise ``LMIInfeasibleError`` naming the failed LMI."""
        if not self.verified:
            bad = [c for c in self.checks if not c.passed]
            desc = "; ".join(f"{c.name}: {c.value:.3g} (needs {'<' if c.sense == '<0' else '>'}"
                             f" {'-' if c.sense == '<0' else ''}{c.margin:.1g})" for c in bad)
            raise CertificateError(
                f"{self.problem}: solver {self.solver} returned status '{self.status}' but the "
                f"numpy re-check of the certificate failed: {desc}")
        return self


def sym(F):
    """Symmetric part ``(F + Fᵀ)/2`` for numpy arrays and cvxpy expressions."""
    return (F + F.T) / 2


def _margin(F: np.ndarray, strictness: float) -> float:
    norm = np.linalg.norm(F, 2) if F.size else 0.0
    return max(strictness / 10.0, 100.0 * F.shape[0] * np.finfo(float).eps * norm)


def strictness_for(solver: str, strictness: float | None = None) -> float:
    """The strictness δ to use: ``strictness`` if given (must be > 0), else the solver's
    default of ``DEFAULT_STRICTNESS``."""
    d = DEFAULT_STRICTNESS.get(solver.lower(), 1e-6) if strictness is None else float(strictness)
    if not d > 0:
        raise AWInputError(f"strictness must be positive, got {strictness}")
    return d


def check_negative(name: str, F: np.ndarray, strictness: float) -> LMICheck:
    """Re-check ``F ≺ 0`` in numpy: the largest eigenvalue of the symmetric part."""
    F = sym(np.asarray(F, dtype=float))
    value = float(np.linalg.eigvalsh(F).max()) if np.all(np.isfinite(F)) else float("nan")
    return LMICheck(name, "<0", value, _margin(F, strictness))


def check_positive(name: str, F: np.ndarray, strictness: float) -> LMICheck:
    """Re-check ``F ≻ 0`` in numpy: the smallest eigenvalue of the symmetric part."""
    F = sym(np.asarray(F, dtype=float))
    value = float(np.linalg.eigvalsh(F).min()) if np.all(np.isfinite(F)) else float("nan")
    return LMICheck(name, ">0", value, _margin(F, strictness))


def check_scalar(name: str, value: float, strictness: float, sense: str = ">0") -> LMICheck:
    """Re-check a scalar inequality ``value > 0`` (or ``< 0``)."""
    return LMICheck(name, sense, float(value), strictness / 10.0)


def solve(problem_name: str, objective: cp.Minimize | cp.Maximize,
          constraints: Sequence[cp.Constraint], solver: str = "clarabel",
          ) -> tuple[str, float]:
    """Solve an SDP with Clarabel (default) or SCS; return ``(status, seconds)``.

    Raises ``LMIInfeasibleError`` naming the problem and the solver status when the problem
    is infeasible or the solver fails; ``AWInputError`` for an unknown solver name.
    """
    solver = solver.lower()
    if solver not in SOLVERS:
        raise AWInputError(f"unknown solver '{solver}'; choose one of {', '.join(SOLVERS)}")
    prob = cp.Problem(objective, list(constraints))
    kwargs: dict = {}
    if solver == "scs":
        kwargs = {"eps_abs": 1e-7, "eps_rel": 1e-7, "max_iters": 200_000}
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # an "inaccurate" status is kept in the certificate; the numpy re-check decides
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver=cp.CLARABEL if solver == "clarabel" else cp.SCS, **kwargs)
    except cp.error.SolverError as exc:
        raise LMIInfeasibleError(f"{problem_name}: solver {solver} failed ({exc})") from None
    elapsed = time.perf_counter() - t0
    status = prob.status
    if status in _INFEASIBLE or status is None or status == cp.SOLVER_ERROR:
        raise LMIInfeasibleError(f"{problem_name}: infeasible (solver {solver}, status "
                                 f"'{status}')")
    return str(status), elapsed


def with_escalating_strictness(attempt: Callable[[float], T], strictness: float,
                               attempts: int = 3) -> T:
    """Run ``attempt(δ)`` for δ, 10δ, 100δ, … until its certificate verifies.

    At the optimum an LMI sits on its margin ``−δ I``; interior-point accuracy is relative
    to the size of the variables, so for large variables the re-check can miss by a little.
    A larger δ moves the solution inside, at the price of a slightly more conservative
    figure (the certificate records the δ used). Only ``CertificateError`` is retried: an
    infeasible problem stays infeasible with a larger δ.
    """
    last: CertificateError | None = None
    for k in range(attempts):
        try:
            return attempt(strictness * 10.0**k)
        except CertificateError as exc:
            last = exc
    assert last is not None
    raise last


def certify(problem: str, solver: str, status: str, solve_time: float, strictness: float,
            checks: Sequence[LMICheck]) -> Certificate:
    """Bundle re-checks into a ``Certificate``."""
    return Certificate(problem, solver, status, solve_time, strictness, tuple(checks))


def value(var: cp.Variable | cp.Expression) -> np.ndarray:
    """Numeric value of a solved cvxpy variable as a float array (raises if missing)."""
    v = var.value
    if v is None:
        raise LMIInfeasibleError("solver returned no value for a variable")
    return np.array(v, dtype=float)

