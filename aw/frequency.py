"""Frequency-domain twins of the LMIs (KYP lemma, NOTES §4): checks that do not trust a solver.

With A Hurwitz, a constant-multiplier LMI is feasible exactly when its frequency-domain
inequality holds on ℝ ∪ {∞}:

* circle criterion (11), sector [0, κK]: ``−2I + κ (K G(jω) + G(jω)* K) ≺ 0`` with
  ``G = C (sI − A)⁻¹ B``; the largest such κ is
  ``κ* = 2 / sup_ω λmax(K G + G* K)`` (the sector margin);
* robust condition (21), multiplier (20): with ``G₂ = C (sI − A)⁻¹ [−B, B]`` mapping
  (w1, w2) to z1, ``N(ω) + γ² G₂* G₂ ≺ 0`` where
  ``N = [[−I, K], [K, −2I]] + [[0], [K]] G₂ + G₂* [0, K]``; the largest γ is
  ``min_ω 1/√λmax(G₂* G₂, −N(ω))`` (a generalised eigenvalue per frequency), and 0 if
  ``N(ω) ⊀ 0`` anywhere.

The supremum/minimum over ω is taken on a logarithmic grid spanning the loop's eigenvalues
and refined by a bounded scalar search around the best grid points.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike

from aw.system import LoopData

__all__ = [
    "FrequencyResult",
    "allowable_uncertainty_frequency",
    "circle_condition",
    "frequency_grid",
    "frequency_grid_for",
    "frequency_response",
    "robust_condition",
    "robust_condition_blocks",
    "sector_margin_frequency",
]


@dataclass(frozen=True)
class FrequencyResult:
    """An extreme value over frequency and where it is attained (rad/s)."""

    value: float
    omega: float


def frequency_grid(loop: LoopData, points: int = 1500) -> np.ndarray:
    """Log-spaced frequencies from 1e-3·min|λ(A)| to 1e3·max|λ(A)| (rad/s), plus ω = 0."""
    return frequency_grid_for(loop.A, points)


def frequency_grid_for(A: np.ndarray, points: int = 1500) -> np.ndarray:
    """``frequency_grid`` for a state matrix A."""
    mags = np.abs(np.linalg.eigvals(A))
    lo = max(mags.min(), 1e-8) * 1e-3
    hi = max(mags.max(), lo * 10) * 1e3
    return np.concatenate([[0.0], np.logspace(np.log10(lo), np.log10(hi), points)])


def frequency_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, omegas: ArrayLike,
                       ) -> np.ndarray:
    """``C (jωI − A)⁻¹ B`` for each ω: array (len(ω), p, m), via a Hessenberg reduction."""
    omegas = np.atleast_1d(np.asarray(omegas, dtype=float))
    H, Q = scipy.linalg.hessenberg(A, calc_q=True)
    Bh = Q.T @ B
    Ch = C @ Q
    n = A.shape[0]
    out = np.empty((omegas.size, C.shape[0], B.shape[1]), dtype=complex)
    eye = np.eye(n)
    for i, w in enumerate(omegas):
        out[i] = Ch @ np.linalg.solve(1j * w * eye - H, Bh)
    return out


def circle_condition(loop: LoopData, L: ArrayLike | None, omegas: ArrayLike) -> np.ndarray:
    """``λmax(K G(jω) + G(jω)* K)`` per ω; the circle criterion for [0, K] needs it below 2."""
    G = frequency_response(loop.A, loop.B(L), loop.C, omegas)
    K = loop.sector
    S = K @ G + np.conj(np.transpose(G, (0, 2, 1))) @ K
    return np.array([np.linalg.eigvalsh(s).max() for s in S])


def robust_condition(loop: LoopData, L: ArrayLike | None, omegas: ArrayLike) -> np.ndarray:
    """Largest γ(ω) with ``N(ω) + γ² G₂* G₂ ≺ 0`` at each ω (0 where ``N(ω) ⊀ 0``)."""
    B = loop.B(L)
    return robust_condition_blocks(loop.A, -B, B, loop.C, loop.sector, omegas)


def robust_condition_blocks(A: np.ndarray, B1: np.ndarray, B2: np.ndarray, C: np.ndarray,
                            K: np.ndarray, omegas: ArrayLike) -> np.ndarray:
    """``robust_condition`` for any loop ``ẋ = A x + B1 w1 + B2 w2``, ``z1 = C x`` (the twin
    of ``aw.conditions.robust_lmi_blocks``)."""
    m = K.shape[0]
    G2 = frequency_response(A, np.hstack([B1, B2]), C, omegas)
    Mww = np.block([[-np.eye(m), K], [K, -2.0 * np.eye(m)]])
    Mwz = np.vstack([np.zeros((m, m)), K])
    out = np.empty(G2.shape[0])
    for i, g in enumerate(G2):
        gh = np.conj(g.T)
        N = Mww + Mwz @ g + gh @ Mwz.T
        N = (N + np.conj(N.T)) / 2
        if np.linalg.eigvalsh(N).max() >= 0:
            out[i] = 0.0
            continue
        GG = gh @ g
        lam = scipy.linalg.eigh((GG + np.conj(GG.T)) / 2, -N, eigvals_only=True).max()
        out[i] = np.inf if lam <= 0 else 1.0 / np.sqrt(lam)
    return out


def _extremum(f: Callable[[np.ndarray], np.ndarray], grid: np.ndarray, maximise: bool,
              ) -> FrequencyResult:
    vals = f(grid)
    sign = -1.0 if maximise else 1.0
    order = np.argsort(sign * vals)
    best = FrequencyResult(float(vals[order[0]]), float(grid[order[0]]))
    for idx in order[:4]:
        if not np.isfinite(vals[idx]):
            continue
        lo = grid[max(idx - 1, 0)]
        hi = grid[min(idx + 1, grid.size - 1)]
        if hi <= lo:
            continue
        res = scipy.optimize.minimize_scalar(
            lambda w: sign * float(f(np.array([w]))[0]), bounds=(lo, hi), method="bounded",
            options={"xatol": 1e-10 * max(hi, 1.0), "maxiter": 200})
        v = sign * float(res.fun)
        if sign * v < sign * best.value:
            best = FrequencyResult(v, float(res.x))
    return best


def sector_margin_frequency(loop: LoopData, L: ArrayLike | None = None,
                            grid: np.ndarray | None = None) -> FrequencyResult:
    """κ* = 2 / sup_ω λmax(K G + G* K): the largest sector [0, κ*K] certified by (11).

    ``value`` is κ* (``inf`` when the supremum is not positive); ``omega`` the critical ω.
    """
    grid = frequency_grid(loop) if grid is None else grid
    peak = _extremum(lambda w: circle_condition(loop, L, w), grid, maximise=True)
    kappa = np.inf if peak.value <= 0 else 2.0 / peak.value
    return FrequencyResult(kappa, peak.omega)


def allowable_uncertainty_frequency(loop: LoopData, L: ArrayLike | None = None,
                                    grid: np.ndarray | None = None) -> FrequencyResult:
    """The largest ‖Δ̃_act‖∞ bound γ certified by the multiplier (20), from the KYP twin of (21).

    0 when the condition fails even for γ → 0 (NOTES §3).
    """
    grid = frequency_grid(loop) if grid is None else grid
    return _extremum(lambda w: robust_condition(loop, L, w), grid, maximise=False)
