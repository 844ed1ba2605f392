"""The paper's matrix inequalities, written once for cvxpy (solve) and numpy (re-check).

Each builder takes ``bmat`` — ``cvxpy.bmat`` while solving, ``numpy.block`` while re-checking
the returned variables — so the inequality that is verified is the one that was imposed.
``B = Bw + BL L = −[Bp; L]`` (eq. 9), ``C`` maps the state to ``z1 = uc``, ``K`` is the
sector matrix K_κ of eq. (10).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from aw.system import LoopData, closed_loop_B

Bmat = Callable[[list[list]], object]


def _eye(k: int) -> np.ndarray:
    return np.eye(k)


def circle_lmi(loop: LoopData, X, L, bmat: Bmat, kappa: float = 1.0):
    """First LMI of eq. (14), the circle criterion (11) after the congruence diag(X, I),
    for the sector [0, κK] (κ = 1 is the paper's)::

        [[X Aᵀ + A X,  B + κ X Cᵀ K],
         [    *     ,     −2 I    ]] ≺ 0,   X = Q⁻¹ ≻ 0.
    """
    B = closed_loop_B(loop, L)
    K = loop.sector
    off = B + kappa * (X @ loop.C.T @ K)
    return bmat([[X @ loop.A.T + loop.A @ X, off], [off.T, -2.0 * _eye(loop.m)]])


def h2_gramian_lmi(loop: LoopData, Y, gamma, Qc: np.ndarray, bmat: Bmat):
    """Second LMI of eq. (14) / (22) (the paper calls Y "K")::

        [[A Y + Y Aᵀ,  Y Cp_cᵀ Qcᵀ],
         [    *     ,    −γ I    ]] ≺ 0,

    which with ``P = γ Y⁻¹`` says ``Aᵀ P + P A + Cpᵀ Qcᵀ Qc Cp ≺ 0`` (NOTES §2).
    """
    off = Y @ loop.Cp_c.T @ Qc.T
    return bmat([[loop.A @ Y + Y @ loop.A.T, off], [off.T, -gamma * _eye(loop.n_controller)]])


def h2_input_lmi(loop: LoopData, Y, L, Z, Rc: np.ndarray, bmat: Bmat):
    """Third LMI of eq. (14) / (22): ``[[Y, (−Bw − BL L) Rc], [*, Z]] ≻ 0``."""
    G = -closed_loop_B(loop, L) @ Rc
    return bmat([[Y, G], [G.T, Z]])


def robust_lmi(loop: LoopData, X, L, gamma_delta, bmat: Bmat):
    """First LMI of eq. (22), from (21) with the multiplier (20)::

        [[X Aᵀ + A X,  −B,  B + X Cᵀ K,  X Cᵀ   ],
         [    *     ,  −I,      K     ,   0     ],
         [    *     ,   *,     −2I    ,   0     ],
         [    *     ,   *,      *     , −γ_Δ I  ]] ≺ 0,   γ_Δ = 1/γ².
    """
    B = closed_loop_B(loop, L)
    K = loop.sector
    m = loop.m
    XC = X @ loop.C.T
    Zm = np.zeros((m, m))
    b13 = B + XC @ K
    return bmat([
        [X @ loop.A.T + loop.A @ X, -B, b13, XC],
        [-B.T, -_eye(m), K, Zm],
        [b13.T, K, -2.0 * _eye(m), Zm],
        [XC.T, Zm, Zm, -gamma_delta * _eye(m)],
    ])


def robust_analysis_lmi(loop: LoopData, P, L, gamma_sq, W, bmat: Bmat):
    """The robust-stability condition (21) with L fixed, in the Lyapunov variable P::

        [[Aᵀ P + P A + γ² Cᵀ C,  −P B,  P B + Cᵀ K W],
         [         *          ,  −I  ,    K W      ],
         [         *          ,   *  ,   −2 W      ]] ≺ 0.

    ``W = I`` is the paper's multiplier (20); a free diagonal ``W ≻ 0`` is the relaxed
    multiplier of NOTES §3 (the norm-bound weight normalised to 1). Linear in (P, γ², W).
    """
    B = closed_loop_B(loop, L)
    KW = loop.sector @ W
    PB = P @ B
    b13 = PB + loop.C.T @ KW
    return bmat([
        [loop.A.T @ P + P @ loop.A + gamma_sq * (loop.C.T @ loop.C), -PB, b13],
        [-PB.T, -_eye(loop.m), KW],
        [b13.T, KW.T, -2.0 * W],
    ])
