"""Well-posedness of the algebraic loop that a direct feedthrough L̃ closes through the
dead-zone (the paper's conjecture, Section VII.D): ``uc + L̃ dz(uc) = ū`` must have one
solution uc for every ū (book appendix, :ref:`app-ft-wellposed`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from aw.core.linalg import as_matrix
from aw.errors import AWInputError

__all__ = ["WELL_POSED_GAIN", "WellPosedness", "check_well_posed", "feedthrough_gain",
           "well_posedness"]

#: a principal submatrix M of I + L̃ with ‖M⁻¹‖₂ above this counts as singular: the solution
#: uc of the algebraic loop would move by more than this per unit of ū.
WELL_POSED_GAIN = 1e8


def feedthrough_gain(L_tilde: ArrayLike | None, m: int) -> np.ndarray:
    """Validate a feedthrough gain L̃ (m × m); ``None`` means L̃ = 0.

    Parameters
    ----------
    L_tilde : array_like or None
        The feedthrough gain; ``None``: 0.
    m : int
        Number of plant inputs (saturated channels).

    Returns
    -------
    numpy.ndarray
        L̃ as an m × m float array (not checked for well-posedness: ``check_well_posed``).

    Raises
    ------
    AWInputError
        Not a finite m × m matrix (``DimensionError``, ``NonFiniteError``).

    Examples
    --------
    >>> feedthrough_gain(None, 2).tolist()
    [[0.0, 0.0], [0.0, 0.0]]
    """
    if L_tilde is None:
        return np.zeros((m, m))
    return as_matrix(L_tilde, "feedthrough gain L_tilde", (m, m))


@dataclass(frozen=True)
class WellPosedness:
    """Is ``uc + L̃ dz(uc) = ū`` uniquely solvable for every ū?

    The map ``u ↦ u + L̃ dz(u)`` is piecewise linear with the Jacobian ``I + L̃ D_S`` on
    the region where the channels S saturate (D_S selects them); ``det(I + L̃ D_S)`` is the
    principal minor of ``I + L̃`` on S. It is a homeomorphism — one solution for every ū,
    Lipschitz in ū — iff every such minor is positive (all have the sign of the S = ∅ one,
    1): ``I + L̃`` is a P-matrix (book appendix, :ref:`app-ft-wellposed`).

    Attributes
    ----------
    well_posed : every principal minor of I + L̃ is positive and no principal submatrix
        M has ``‖M⁻¹‖₂`` above ``WELL_POSED_GAIN`` (the Lipschitz constant of ū ↦ uc on
        that region).
    min_minor : the smallest principal minor and ``worst`` its channels (0-based).
    max_gain : the largest ``‖M⁻¹‖₂`` over the principal submatrices.
    symmetric_margin : ``λmin(I + (L̃ + L̃ᵀ)/2)``; positive is sufficient (the (2, 2)
        block of the circle LMI with K = I imposes it).
    """

    well_posed: bool
    min_minor: float
    worst: tuple[int, ...]
    max_gain: float
    symmetric_margin: float


def well_posedness(L_tilde: ArrayLike | None, m: int | None = None) -> WellPosedness:
    """The principal minors of ``I + L̃`` (all 2^m − 1 of them, m ≤ 12).

    Parameters
    ----------
    L_tilde : array_like or None
        The feedthrough (m × m); ``None`` with ``m`` given means 0.
    m : int or None, optional
        Number of inputs (default: from ``L_tilde``).

    Returns
    -------
    WellPosedness
        The verdict, the smallest principal minor and where, the largest inverse norm and
        the symmetric margin.

    Raises
    ------
    AWInputError
        ``L_tilde`` is not a finite m × m matrix, or m > 12.

    Examples
    --------
    >>> wp = well_posedness([[0.0, 2.0], [2.0, 0.0]])
    >>> wp.well_posed, round(wp.min_minor, 9), wp.worst
    (False, -3.0, (0, 1))
    """
    F = feedthrough_gain(L_tilde, m if m is not None else np.asarray(L_tilde).shape[0])
    m = F.shape[0]
    if m > 12:
        raise AWInputError(f"well-posedness check enumerates 2^m minors; m = {m} is too large")
    M = np.eye(m) + F
    min_minor, worst, max_gain = np.inf, (), 1.0
    for k in range(1, m + 1):
        for S in itertools.combinations(range(m), k):
            sub = M[np.ix_(S, S)]
            det = float(np.linalg.det(sub))
            sv = np.linalg.svd(sub, compute_uv=False)
            gain = float(1.0 / sv.min()) if sv.min() > 0 else np.inf
            if det < min_minor:
                min_minor, worst = det, S
            max_gain = max(max_gain, gain)
    sym_margin = float(np.linalg.eigvalsh(np.eye(m) + (F + F.T) / 2).min())
    ok = bool(min_minor > 0 and max_gain < WELL_POSED_GAIN)
    return WellPosedness(ok, min_minor, worst, max_gain, sym_margin)


def check_well_posed(L_tilde: ArrayLike | None, m: int) -> np.ndarray:
    """Validate L̃ and require the algebraic loop to be well posed; return L̃.

    Parameters
    ----------
    L_tilde : array_like or None
        The feedthrough (m × m); ``None`` means 0.
    m : int
        Number of inputs.

    Returns
    -------
    numpy.ndarray
        L̃ as a float array.

    Raises
    ------
    AWInputError
        ``L_tilde`` is not a finite m × m matrix, or ``I + L̃`` is not a P-matrix (or a
        principal submatrix is numerically singular): for some ū the loop through the
        saturation has no or several solutions (or its solution jumps by more than
        ``WELL_POSED_GAIN`` per unit of ū).
    """
    F = feedthrough_gain(L_tilde, m)
    wp = well_posedness(F, m)
    if not wp.well_posed:
        chans = ", ".join(str(i + 1) for i in wp.worst)
        raise AWInputError(
            "the algebraic loop uc + L_tilde dz(uc) = u is not well posed: I + L_tilde must "
            f"be a P-matrix, but its principal minor on channel(s) {chans} is "
            f"{wp.min_minor:.3g} (largest inverse norm of a principal submatrix "
            f"{wp.max_gain:.3g})")
    return F
