"""The robust condition (21)/(22) for the loop with the feedthrough L̃, whose uncertainty
channel has a direct term (``z1 = C1 x + D11 w1 + D12 w2``), and its frequency-domain twin.

The circle criterion needs nothing new: ``aw.core.lmi.conditions.circle_lmi`` carries the D-term
``K D22 + D22ᵀ K`` and is linear in a D22 affine in L̃ (book appendix, :ref:`app-ft-lmis`);
its twin is ``aw.core.frequency.circle_condition`` with ``G = C2 (sI − A)⁻¹ B2 + D22``.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from aw.core.feedthrough.loop import FeedthroughLure
from aw.core.frequency import (
    FrequencyResult,
    frequency_grid,
    frequency_response,
    gamma_per_frequency,
    inf_over_frequency,
)
from aw.core.lmi import conditions as lmis
from aw.core.lmi.conditions import Bmat

__all__ = ["allowable_uncertainty_frequency_ft", "robust_condition_ft", "robust_lmi_ft"]


def robust_lmi_ft(ft: FeedthroughLure, X, gamma_delta, bmat: Bmat):
    """The first LMI of (22) with the uncertainty channel's feedthrough, in X-form::

        [[X Aᵀ + A X,  B1,            B2 + X C2ᵀ K,           X C1ᵀ ],
         [    *     ,  −I,            D21ᵀ K,                 D11ᵀ  ],
         [    *     ,   *,   −2I + K D22 + D22ᵀ K,            D12ᵀ  ],
         [    *     ,   *,            *,                    −γ_Δ I ]] ≺ 0,   γ_Δ = 1/γ².

    It is ``aw.core.lmi.conditions.robust_lmi`` (the paper's multiplier 20, V = S = I) plus the
    ``D11ᵀ``, ``D12ᵀ`` entries of its last column: the norm-bound term
    ``γ² |C1 x + D11 w1 + D12 w2|²`` after the congruence diag(X, I, I) and a Schur
    complement (book appendix, :ref:`app-ft-lmis`). Linear in (X, L, L̃) for fixed γ_Δ and
    in (X, γ_Δ) for fixed gains; with D11 = D12 = 0 it is ``robust_lmi``.

    Parameters
    ----------
    ft : FeedthroughLure
        The loop with L̃ (``feedthrough_lure``); its gains numeric or cvxpy expressions.
    X : numpy.ndarray or cvxpy expression
        The symmetric n × n variable, X = P⁻¹.
    gamma_delta : float or cvxpy expression
        γ_Δ = 1/γ², with γ the bound on ‖Δ̃‖∞.
    bmat : callable
        ``cvxpy.bmat`` while solving, ``numpy.block`` while re-checking.

    Returns
    -------
    numpy.ndarray or cvxpy expression
        The (n + m1 + m + m1)-square left-hand side, to be ≺ 0.
    """
    lp = ft.lure
    m, m1, n = lp.m, lp.m1, lp.n
    base = lmis.robust_lmi(lp, X, gamma_delta, bmat)
    Zn = np.zeros((n, n))
    Z = np.zeros
    extra = bmat([
        [Zn, Z((n, m1)), Z((n, m)), Z((n, m1))],
        [Z((m1, n)), Z((m1, m1)), Z((m1, m)), ft.D11.T],
        [Z((m, n)), Z((m, m1)), Z((m, m)), ft.D12.T],
        [Z((m1, n)), ft.D11, ft.D12, Z((m1, m1))],
    ])
    return base + extra


def robust_condition_ft(ft: FeedthroughLure, omegas: ArrayLike) -> np.ndarray:
    """Largest γ(ω) with ``N(ω) + γ² Gz* Gz ≺ 0`` (0 where ``N(ω) ⊀ 0``): the KYP twin of
    ``robust_lmi_ft``, with ``Gz = C1 (sI − A)⁻¹ [B1, B2] + [D11, D12]`` and
    ``N = diag(−I, −2I) + E2ᵀ K Gv + Gv* K E2``, ``Gv = C2 (sI − A)⁻¹ [B1, B2] + [D21, D22]``
    (as ``aw.core.frequency.robust_condition``, with the direct term of z1).

    Parameters
    ----------
    ft : FeedthroughLure
        The loop with L̃, numeric gains.
    omegas : array_like
        Frequencies ω (rad/s).

    Returns
    -------
    numpy.ndarray
        γ(ω) ≥ 0, one per frequency.
    """
    lp = ft.lure
    K = lp.sector
    m, m1 = K.shape[0], lp.C1.shape[0]
    D11, D12 = (np.asarray(M, dtype=float) for M in (ft.D11, ft.D12))
    G = frequency_response(lp.A, np.hstack([lp.B1, lp.B2]), np.vstack([lp.C1, lp.C2]),
                           omegas)
    Gz = G[:, :m1] + np.hstack([D11, D12])
    Gv = G[:, m1:] + np.hstack([lp.D21, lp.D22])
    base = scipy.linalg.block_diag(-np.eye(m1), -2.0 * np.eye(m))
    KE2 = (K @ np.hstack([np.zeros((m, m1)), np.eye(m)])).T
    return gamma_per_frequency(Gz, Gv, base, KE2)


def allowable_uncertainty_frequency_ft(ft: FeedthroughLure, grid: np.ndarray | None = None,
                                       ) -> FrequencyResult:
    """The largest ‖Δ̃_act‖∞ bound γ certified by the multiplier (20) for the loop with L̃,
    from the KYP twin of ``robust_lmi_ft``; 0 when the condition fails even for γ → 0.

    Parameters
    ----------
    ft : FeedthroughLure
        The loop with L̃, numeric gains.
    grid : numpy.ndarray or None, optional
        Frequencies ω (rad/s) searched, refined near the smallest values; ``None``:
        ``aw.core.frequency.frequency_grid(ft.lure.A)``.

    Returns
    -------
    FrequencyResult
        γ, the infimum of γ(ω) over ω, and the frequency where it is attained.
    """
    grid = frequency_grid(ft.lure.A) if grid is None else grid
    return inf_over_frequency(lambda w: robust_condition_ft(ft, w), grid)
