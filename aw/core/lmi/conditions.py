"""The paper's matrix inequalities, each stated once, on the Lur'e loop ``aw.core.loop.LureLoop``.

Every function takes ``bmat`` — ``cvxpy.bmat`` while solving, ``numpy.block`` while
re-checking the returned variables — so the inequality that is verified is the one that was
imposed. The loop's matrices may be cvxpy expressions affine in the AW gain (synthesis) or
numbers (analysis). Notation of ``LureLoop``: ``ẋ = A x + B1 w1 + B2 w2``, ``z1 = C1 x``,
``v = C2 x + D21 w1 + D22 w2``, ``w2 = dz(v)`` in the sector [0, K], ``zp = Cz x``. For the
loop (16) of ``AWLoop.lure(L)``: ``B2 = B(L) = Bw + BL L``, ``B1 = −B(L)``, ``C1 = C2 = C``,
``D21 = I``, ``D22 = 0``, ``Cz = Cp_c``. Derivations: book appendix, :ref:`app-multiplier`
and :ref:`app-h2`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from aw.core.loop import LureLoop

__all__ = [
    "circle_lmi",
    "h2_controllability_lmi",
    "h2_controllability_trace",
    "h2_gramian_lmi",
    "h2_input_lmi",
    "robust_lmi",
    "small_gain_lmi",
]

Bmat = Callable[[list[list]], object]


def _nonzero(M) -> bool:
    """False only for a numeric all-zero matrix (its terms are then left out exactly)."""
    return not (isinstance(M, np.ndarray) and not np.any(M))


def _deadzone_block(lp: LureLoop, V, name: str):
    """``−2V + K D22 V + V D22ᵀ K``: the dead-zone block of the sector term weighted by
    ``W = V⁻¹`` (the feedthrough terms left out exactly when D22 is numeric zero; with
    D22 ≠ 0 the block is linear only for a numeric V)."""
    d = -2.0 * V
    if _nonzero(lp.D22):
        if not isinstance(V, np.ndarray):
            raise ValueError(f"{name}: a free multiplier V with a feedthrough D22 is not "
                             "linear")
        K = lp.sector
        d = d + K @ lp.D22 @ V + V @ lp.D22.T @ K
    return d


def circle_lmi(lp: LureLoop, X, bmat: Bmat, t=1.0, V=None):
    """First LMI of eq. (14), the circle criterion (11) in X-form for the sector [0, K/t]
    (t = 1 is the paper's)::

        [[X Aᵀ + A X,  B2 + X C2ᵀ K          ],
         [    *     ,  −2 t I + K D22 + D22ᵀ K]] ≺ 0,   X = Q⁻¹ ≻ 0.

    The (2, 2) block also gives well-posedness of the loop through a feedthrough D22. (For
    the sector [0, κK] the congruence diag(√κ I, I/√κ) and X → X/κ give this form with
    t = 1/κ, so the LMI is linear in (X, B2) and in (X, t).)

    ``V`` (diagonal ≻ 0, numeric or a variable; ``t`` must then be 1) is the relaxed
    multiplier of the sector [0, K]: the sector term weighted by ``W = V⁻¹`` per channel,
    ``[[X Aᵀ + A X, B2 V + X C2ᵀ K], [*, −2V + K D22 V + V D22ᵀ K]] ≺ 0`` (congruence
    ``diag(X, V)``; book appendix, :ref:`app-multiplier`).

    Parameters
    ----------
    lp : LureLoop
        The loop; its matrices are numbers (analysis) or cvxpy expressions affine in the
        AW gain (synthesis).
    X : numpy.ndarray or cvxpy expression
        The symmetric n × n ``X = Q⁻¹`` (n = ``lp.n``).
    bmat : callable
        ``cvxpy.bmat`` while solving, ``numpy.block`` while re-checking.
    t : float or cvxpy expression, optional
        The sector [0, K/t] (default 1, the paper's); affine in a scalar variable for a
        search over the sector. Must be 1 when ``V`` is given.
    V : numpy.ndarray or cvxpy expression, optional
        The relaxed multiplier, diagonal m × m ≻ 0 (m = ``lp.m``); ``None`` (default): the
        circle criterion with the scaled sector term as above.

    Returns
    -------
    cvxpy expression or numpy.ndarray
        The (n + m) × (n + m) block matrix, to be imposed ``≺ 0`` (what ``bmat`` returns).

    Raises
    ------
    ValueError
        ``V`` is given with ``t ≠ 1``, or ``V`` is not numeric while ``lp.D22`` is not a
        numeric zero (the LMI would not be linear).
    """
    K = lp.sector
    if V is None:
        off = lp.B2 + X @ lp.C2.T @ K
        d22 = -2.0 * t * np.eye(K.shape[0])
        if _nonzero(lp.D22):
            d22 = d22 + K @ lp.D22 + lp.D22.T @ K
    else:
        if not (isinstance(t, float | int) and t == 1):
            raise ValueError("circle_lmi: a relaxed multiplier V is for the sector [0, K]")
        off = lp.B2 @ V + X @ lp.C2.T @ K
        d22 = _deadzone_block(lp, V, "circle_lmi")
    return bmat([[X @ lp.A.T + lp.A @ X, off], [off.T, d22]])


def robust_lmi(lp: LureLoop, X, gamma_delta, bmat: Bmat, V=None, S=None, t: float = 1.0):
    """First LMI of eq. (22), from (21) with the multiplier (20), in X-form::

        [[X Aᵀ + A X,  B1 S,     B2 V + X C2ᵀ K,          X C1ᵀ  ],
         [    *     ,  −S,         S D21ᵀ K     ,            0    ],
         [    *     ,   *,  −2V + K D22 V + V D22ᵀ K,        0    ],
         [    *     ,   *,          *         ,        −γ_Δ S   ]] ≺ 0,   γ_Δ = 1/γ².

    With a direct term of the uncertainty channel (``z1 = C1 x + D11 w1 + D12 w2``, the loop
    with the feedthrough L̃) the last block column is ``[X C1ᵀ; S D11ᵀ; V D12ᵀ; −γ_Δ S]``
    (the norm-bound term ``γ² |z1|²_D`` after the same congruence and Schur complement;
    book appendix, :ref:`app-ft-lmis`); it is linear in (X, L, L̃) for fixed γ_Δ, S, V.

    ``V = I``, ``S = I`` (default) is the paper's (22). A free diagonal ``V ≻ 0`` is the
    relaxed multiplier (the sector term (18) weighted by ``W = V⁻¹``); with it D22 must be
    numeric zero for the LMI to stay linear. A diagonal ``S ≻ 0`` is the D-scaling of a
    diagonal Δ̃ (one block per channel): the norm bound (19) weighted by ``D = S⁻¹``, which
    commutes with Δ̃; linear in S for fixed γ_Δ and in γ_Δ for fixed S. From the P-form by
    the congruence ``diag(X, S, V)`` (X = P⁻¹) and a Schur complement on
    ``γ² X C1ᵀ D C1 X`` (book appendix, :ref:`app-multiplier`).

    ``t > 0`` applies the congruence ``diag(I, I, I, t I)``, which leaves the inequality's
    truth unchanged: the last block row and column become ``t X C1ᵀ`` and ``−t² γ_Δ S``.
    For a fixed γ_Δ, ``t = 1/√γ_Δ = γ`` makes that block ``−S`` whatever γ: a small γ then
    no longer puts entries of 1/γ² into the solver's data.

    Parameters
    ----------
    lp : LureLoop
        The loop; its matrices are numbers (analysis) or cvxpy expressions affine in the
        AW gain (synthesis).
    X : numpy.ndarray or cvxpy expression
        The symmetric n × n ``X = P⁻¹`` (n = ``lp.n``).
    gamma_delta : float or cvxpy expression
        ``γ_Δ = 1/γ²``, γ the bound on ‖Δ̃‖∞ (a scalar variable when γ is maximised).
    bmat : callable
        ``cvxpy.bmat`` while solving, ``numpy.block`` while re-checking.
    V : numpy.ndarray or cvxpy expression, optional
        The relaxed multiplier, diagonal m × m ≻ 0 (m = ``lp.m``); default I.
    S : numpy.ndarray or cvxpy expression, optional
        The D-scaling, diagonal m1 × m1 ≻ 0 (m1 = ``lp.m1``); default I.
    t : float, optional
        The scale of the congruence ``diag(I, I, I, t I)``, > 0; default 1.

    Returns
    -------
    cvxpy expression or numpy.ndarray
        The (n + 2 m1 + m) square block matrix, to be imposed ``≺ 0`` (what ``bmat``
        returns).

    Raises
    ------
    ValueError
        ``V`` is not numeric while ``lp.D22`` is not a numeric zero (the LMI would not be
        linear).
    """
    K = lp.sector
    m, m1 = K.shape[0], lp.C1.shape[0]
    V = np.eye(m) if V is None else V
    XC1 = X @ lp.C1.T
    b13 = lp.B2 @ V + X @ lp.C2.T @ K
    d33 = _deadzone_block(lp, V, "robust_lmi")
    if S is None:
        b12, d22, d23, d44 = lp.B1, -np.eye(m1), lp.D21.T @ K, -gamma_delta * np.eye(m1)
    else:
        b12, d22, d23, d44 = lp.B1 @ S, -S, S @ lp.D21.T @ K, -gamma_delta * S
    if lp.has_feedthrough:  # z1 = C1 x + D11 w1 + D12 w2: the last column [X C1ᵀ; S D11ᵀ; V D12ᵀ]
        D11, D12 = lp.direct()
        d24 = D11.T if S is None else S @ D11.T
        d34 = V @ D12.T
    else:
        d24, d34 = np.zeros((m1, m1)), np.zeros((m, m1))
    if t != 1.0:
        XC1, d24, d34, d44 = t * XC1, t * d24, t * d34, (t * t) * d44
    return bmat([
        [X @ lp.A.T + lp.A @ X, b12, b13, XC1],
        [b12.T, d22, d23, d24],
        [b13.T, d23.T, d33, d34],
        [XC1.T, d24.T, d34.T, d44],
    ])


def small_gain_lmi(lp: LureLoop, X, gamma_delta, bmat: Bmat):
    """Rows/columns 1, 2 and 4 of the first LMI of (22) — the bounded-real lemma::

        [[X Aᵀ + A X,  B1,  X C1ᵀ ],
         [    *     ,  −I,   0    ],
         [    *     ,   *, −γ_Δ I ]] ≺ 0   ⇔   ‖C1 (sI − A)⁻¹ B1‖∞ < √γ_Δ = 1/γ.

    A principal submatrix of (22), so every γ that (22) certifies satisfies it: the
    small-gain margin of the unsaturated loop against Δ̃ bounds what (20) can certify.

    Parameters
    ----------
    lp : LureLoop
        The loop; its matrices are numbers (analysis) or cvxpy expressions affine in the
        AW gain (synthesis).
    X : numpy.ndarray or cvxpy expression
        The symmetric n × n ``X = P⁻¹`` (n = ``lp.n``).
    gamma_delta : float or cvxpy expression
        ``γ_Δ = 1/γ²``, γ the bound on ‖Δ̃‖∞.
    bmat : callable
        ``cvxpy.bmat`` while solving, ``numpy.block`` while re-checking.

    Returns
    -------
    cvxpy expression or numpy.ndarray
        The (n + 2 m1) square block matrix (m1 = ``lp.m1``), to be imposed ``≺ 0``.
    """
    m1 = lp.C1.shape[0]
    XC = X @ lp.C1.T
    D11 = lp.direct()[0].T if lp.has_feedthrough else np.zeros((m1, m1))  # z1's w1 term
    return bmat([[X @ lp.A.T + lp.A @ X, lp.B1, XC], [lp.B1.T, -np.eye(m1), D11],
                 [XC.T, D11.T, -gamma_delta * np.eye(m1)]])


def h2_gramian_lmi(lp: LureLoop, Y, gamma, Qc: np.ndarray, bmat: Bmat):
    """Second LMI of eq. (14) / (22) (the paper calls Y "K")::

        [[A Y + Y Aᵀ,  Y Czᵀ Qcᵀ],
         [    *     ,    −γ I  ]] ≺ 0,

    which with ``P = γ Y⁻¹`` says ``Aᵀ P + P A + Czᵀ Qcᵀ Qc Cz ≺ 0`` (book appendix,
    :ref:`app-h2`).

    Parameters
    ----------
    lp : LureLoop
        The loop; its matrices are numbers (analysis) or cvxpy expressions affine in the
        AW gain (synthesis).
    Y : numpy.ndarray or cvxpy expression
        The symmetric n × n variable (the paper's "K"; n = ``lp.n``).
    gamma : float or cvxpy expression
        The scalar γ (the paper's γ_p of (14)).
    Qc : numpy.ndarray
        The output weight of eq. (13), square of the size of ``zp`` (rows of ``lp.Cz``).
    bmat : callable
        ``cvxpy.bmat`` while solving, ``numpy.block`` while re-checking.

    Returns
    -------
    cvxpy expression or numpy.ndarray
        The (n + rows of Cz) square block matrix, to be imposed ``≺ 0``.
    """
    off = Y @ lp.Cz.T @ Qc.T
    return bmat([[lp.A @ Y + Y @ lp.A.T, off], [off.T, -gamma * np.eye(lp.Cz.shape[0])]])


def h2_input_lmi(lp: LureLoop, Y, Z, Rc: np.ndarray, bmat: Bmat):
    """Third LMI of eq. (14) / (22): ``[[Y, (−Bw − BL L) Rc], [*, Z]] ≻ 0`` (= −B2 Rc).

    Parameters
    ----------
    lp : LureLoop
        The loop; its matrices are numbers (analysis) or cvxpy expressions affine in the
        AW gain (synthesis).
    Y : numpy.ndarray or cvxpy expression
        The symmetric n × n variable of ``h2_gramian_lmi`` (n = ``lp.n``).
    Z : numpy.ndarray or cvxpy expression
        The symmetric r × r variable whose trace bounds γ (r = columns of ``Rc``).
    Rc : numpy.ndarray
        The input weight of eq. (13), m × r (m = ``lp.m``).
    bmat : callable
        ``cvxpy.bmat`` while solving, ``numpy.block`` while re-checking.

    Returns
    -------
    cvxpy expression or numpy.ndarray
        The (n + r) square block matrix, to be imposed ``≻ 0``.
    """
    G = -lp.B2 @ Rc
    return bmat([[Y, G], [G.T, Z]])


def h2_controllability_lmi(lp: LureLoop, W, Rc: np.ndarray, bmat: Bmat):
    """The H2 bound in controllability-Gramian form (equivalent to the H2 part of (14))::

        [[A W + W Aᵀ,  B2 Rc],
         [    *     ,   −I  ]] ≺ 0,     trace(Qc Cz W Czᵀ Qcᵀ) ≤ γ².

    The first says ``A W + W Aᵀ + B2 Rc Rcᵀ B2ᵀ ≺ 0``, so W exceeds the controllability
    Gramian of T_{zp,w1} (eq. 13) and ``‖T‖₂² < trace(Qc Cz W Czᵀ Qcᵀ)``. Linear in (W, L)
    jointly, with one cone of size n + m instead of three (book appendix, :ref:`app-h2`).

    Parameters
    ----------
    lp : LureLoop
        The loop; its matrices are numbers (analysis) or cvxpy expressions affine in the
        AW gain (synthesis).
    W : numpy.ndarray or cvxpy expression
        The symmetric n × n Gramian bound (n = ``lp.n``).
    Rc : numpy.ndarray
        The input weight of eq. (13), m × r (m = ``lp.m``).
    bmat : callable
        ``cvxpy.bmat`` while solving, ``numpy.block`` while re-checking.

    Returns
    -------
    cvxpy expression or numpy.ndarray
        The (n + r) square block matrix, to be imposed ``≺ 0``.
    """
    G = lp.B2 @ Rc
    return bmat([[lp.A @ W + W @ lp.A.T, G], [G.T, -np.eye(G.shape[1])]])


def h2_controllability_trace(lp: LureLoop, W, Qc: np.ndarray, trace):
    """``trace(Qc Cz W Czᵀ Qcᵀ)``, the bound on ‖T_{zp,w1}‖₂² of the Gramian form
    (``trace`` is ``numpy.trace`` or ``cvxpy.trace``).

    Parameters
    ----------
    lp : LureLoop
        The loop; its matrices are numbers (analysis) or cvxpy expressions affine in the
        AW gain (synthesis).
    W : numpy.ndarray or cvxpy expression
        The symmetric n × n Gramian bound of ``h2_controllability_lmi``.
    Qc : numpy.ndarray
        The output weight of eq. (13), with as many columns as ``zp`` has entries.
    trace : callable
        ``numpy.trace`` or ``cvxpy.trace``.

    Returns
    -------
    float or cvxpy expression
        The trace (a number for numeric W, else an expression affine in W), ≥ ‖T‖₂² when
        W satisfies ``h2_controllability_lmi``.
    """
    M = Qc @ lp.Cz
    return trace(M @ W @ M.T)
