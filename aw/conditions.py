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


def circle_lmi(loop: LoopData, X, L, bmat: Bmat, t=1.0):
    """First LMI of eq. (14), the circle criterion (11) after the congruence diag(X, I),
    for the sector [0, K/t] (t = 1 is the paper's)::

        [[X Aᵀ + A X,  B + X Cᵀ K],
         [    *     ,   −2 t I   ]] ≺ 0,   X = Q⁻¹ ≻ 0.

    (For the sector [0, κK] the congruence diag(√κ I, I/√κ) and X → X/κ give this form with
    t = 1/κ, so the LMI is linear in (X, L) and in (X, t).)
    """
    return circle_lmi_blocks(loop.A, closed_loop_B(loop, L), loop.C, loop.sector, X, bmat, t)


def circle_lmi_blocks(A: np.ndarray, B, C: np.ndarray, K: np.ndarray, X, bmat: Bmat, t=1.0):
    """The circle LMI for any loop ``ẋ = A x + B w``, ``z = C x``, ``w = dz(z)`` in the
    sector [0, K/t]: ``[[X Aᵀ + A X, B + X Cᵀ K], [*, −2 t I]] ≺ 0`` (used for the plain
    loop (9) and for the loop extended by the UIO)."""
    off = B + X @ C.T @ K
    return bmat([[X @ A.T + A @ X, off], [off.T, -2.0 * t * _eye(K.shape[0])]])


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


def h2_controllability_lmi(loop: LoopData, W, L, Rc: np.ndarray, bmat: Bmat):
    """The H2 bound in controllability-Gramian form (equivalent to the H2 part of (14))::

        [[A W + W Aᵀ,  B(L) Rc],
         [    *     ,   −I   ]] ≺ 0,     trace(Qc Cp_c W Cp_cᵀ Qcᵀ) ≤ γ².

    The first says ``A W + W Aᵀ + B Rc Rcᵀ Bᵀ ≺ 0``, so W exceeds the controllability
    Gramian Wc of T_{zp,w1} (eq. 13) and ``‖T‖₂² = tr(Qc Cp_c Wc Cp_cᵀ Qcᵀ) < γ²``. Linear in
    (W, L) jointly, like the paper's form, with one cone of size n + m instead of three
    (n + n_c, n + m and n); for fixed L both forms tend to the same infimum ‖T‖₂.
    """
    G = closed_loop_B(loop, L) @ Rc
    return bmat([[loop.A @ W + W @ loop.A.T, G], [G.T, -_eye(loop.m)]])


def h2_controllability_trace(loop: LoopData, W, Qc: np.ndarray):
    """``trace(Qc Cp_c W Cp_cᵀ Qcᵀ)``, the bound on ‖T_{zp,w1}‖₂² of the Gramian form."""
    M = Qc @ loop.Cp_c
    return (M @ W @ M.T).trace() if isinstance(W, np.ndarray) else _cp_trace(M @ W @ M.T)


def _cp_trace(E):
    import cvxpy as cp

    return cp.trace(E)


def robust_lmi(loop: LoopData, X, L, gamma_delta, bmat: Bmat, V=None):
    """First LMI of eq. (22), from (21) with the multiplier (20)::

        [[X Aᵀ + A X,  −B,  B V + X Cᵀ K,  X Cᵀ   ],
         [    *     ,  −I,       K      ,   0     ],
         [    *     ,   *,     −2V      ,   0     ],
         [    *     ,   *,       *      , −γ_Δ I  ]] ≺ 0,   γ_Δ = 1/γ².

    ``V = I`` (default) is the paper's (22). A free diagonal ``V ≻ 0`` is the relaxed
    multiplier of NOTES §3: the sector term (18) weighted by ``W = V⁻¹`` (the congruence
    ``diag(X, I, V, I)`` of the P-form keeps it linear in (X, V, γ_Δ) for fixed L).
    This is ``robust_lmi_blocks`` with ``B1 = −B(L)``, ``B2 = B(L)`` (eq. 16).
    """
    B = closed_loop_B(loop, L)
    return robust_lmi_blocks(loop.A, -B, B, loop.C, loop.sector, X, gamma_delta, bmat, V)


def small_gain_lmi(loop: LoopData, X, L, gamma_delta, bmat: Bmat):
    """Rows/columns 1, 2 and 4 of the first LMI of (22) — the bounded-real lemma::

        [[X Aᵀ + A X,  −B,  X Cᵀ  ],
         [    *     ,  −I,   0    ],
         [    *     ,   *, −γ_Δ I ]] ≺ 0   ⇔   ‖C (sI − A)⁻¹ B(L)‖∞ < 1/√γ_Δ = γ.

    It is a principal submatrix of (22), so every γ that (22) certifies satisfies it: the
    small-gain margin of the unsaturated loop against Δ̃ bounds what (20) can certify.
    Linear in (X, L, γ_Δ).
    """
    B = closed_loop_B(loop, L)
    m = loop.m
    XC = X @ loop.C.T
    Zm = np.zeros((m, m))
    return bmat([[X @ loop.A.T + loop.A @ X, -B, XC], [-B.T, -_eye(m), Zm],
                 [XC.T, Zm, -gamma_delta * _eye(m)]])


def robust_lmi_blocks(A: np.ndarray, B1, B2, C: np.ndarray, K: np.ndarray, X, gamma_delta,
                      bmat: Bmat, V=None):
    """The robust condition (21) for any loop ``ẋ = A x + B1 w1 + B2 w2``, ``z1 = C x`` with
    ``w1 = Δ̃ z1`` and ``w2 = dz(z1 + w1)`` (multiplier 20), in X-form::

        [[X Aᵀ + A X,  B1,  B2 V + X Cᵀ K,  X Cᵀ  ],
         [    *     ,  −I,       K       ,   0    ],
         [    *     ,   *,     −2V       ,   0    ],
         [    *     ,   *,       *       , −γ_Δ I ]] ≺ 0.

    From the P-form ``[[AᵀP + PA + γ²CᵀC, PB1, PB2 + CᵀKW], [*, −I, KW], [*, *, −2W]] ≺ 0``
    by the congruence ``diag(X, I, V)`` (X = P⁻¹, V = W⁻¹) and a Schur complement on
    ``γ² X Cᵀ C X``. Used for the plain loop (16) and for the loop extended by the UIO.
    """
    m = K.shape[0]
    V = _eye(m) if V is None else V
    XC = X @ C.T
    Zm = np.zeros((m, m))
    b13 = B2 @ V + XC @ K
    return bmat([
        [X @ A.T + A @ X, B1, b13, XC],
        [B1.T, -_eye(m), K, Zm],
        [b13.T, K, -2.0 * V, Zm],
        [XC.T, Zm, Zm, -gamma_delta * _eye(m)],
    ])
