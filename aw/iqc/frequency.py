"""The frequency-domain twin of the KYP LMI of ``aw.iqc.analysis`` at a fixed multiplier.

With ``G(jω) = C (jωI − A)⁻¹ B + D`` mapping ``u = [w; f]`` to ``[v; z]``, ``p = k v − w``,
``q = w`` and the multiplier's M(jω) (``Multiplier.response``), the KYP lemma turns the LMI into

    F(ω) = He(Ewᵀ M(jω) P(jω)) + He(Ewᵀ Λ jω Gv(jω)) + Gz(jω)* Gz(jω) − γ² Efᵀ Ef ≺ 0  (all ω)

(``He(X) = (X + X*)/2``, ``Λ`` the Popov gains). Stability needs the w-block ``F_ww ≺ 0``; the
least γ² for the fixed multiplier is ``sup_ω λmax(F_ff − F_fw F_ww⁻¹ F_wf)``. Computed from the
multiplier's transfer function, not from the LMI's matrices, so it checks the solver's
certificate by a second route (book appendix, :ref:`app-iqc-kyp`).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import scipy.linalg

from aw.core.frequency import frequency_grid, frequency_response, sup_over_frequency
from aw.core.lure import LureLoop
from aw.iqc.lure import io_blocks
from aw.iqc.multipliers import Multiplier

__all__ = ["TwinResult", "frequency_condition", "iqc_twin", "twin_grid"]


@dataclass(frozen=True)
class TwinResult:
    """The twin's verdict at a fixed multiplier.

    Attributes
    ----------
    stability : ``sup_ω λmax(F_ww(ω)) / ‖F_ww(ω)‖₂`` (in [−1, 1]); negative iff the
        stability condition holds on the grid and its refinement.
    gain : the least L2-gain bound γ for this multiplier (``None`` without performance or
        when the stability condition fails).
    omega : the frequency where the binding value is attained (rad/s).
    """

    stability: float
    gain: float | None
    omega: float


def twin_grid(sys: LureLoop, mult: Multiplier, points: int = 1200) -> np.ndarray:
    """Log-spaced frequencies around the poles of M and of the multiplier's factor, plus 0.

    Parameters
    ----------
    sys : LureLoop
        The Lur'e system (the eigenvalues of its A).
    mult : Multiplier
        The multiplier class (the poles −a of its basis ``a / (s + a)``).
    points : int, default 1200
        Number of log-spaced frequencies, from 10⁻³ times the slowest to 10³ times the
        fastest pole modulus (``aw.core.frequency.frequency_grid``).

    Returns
    -------
    numpy.ndarray
        (points + 1,) frequencies in rad/s, ω = 0 first.
    """
    poles = np.array(mult.poles, dtype=float)
    A = scipy.linalg.block_diag(sys.A, -np.diag(poles)) if poles.size else sys.A
    return frequency_grid(A, points)


def frequency_condition(sys: LureLoop, mult: Multiplier, values: SimpleNamespace,
                        omegas: np.ndarray, performance: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(λmax(F_ww) / ‖F_ww‖, γ²(ω))`` per ω (γ² = inf where F_ww ⊀ 0; 0 without
    performance).

    Parameters
    ----------
    sys : LureLoop
        The Lur'e system.
    mult : Multiplier
        The multiplier class.
    values : types.SimpleNamespace
        The multiplier's variables (the solver's values, e.g. ``IQCResult.values``).
    omegas : numpy.ndarray
        Frequencies in rad/s (a scalar is one frequency).
    performance : bool
        Include the performance channel f → z and compute γ²(ω) (else it is 0).

    Returns
    -------
    stability : numpy.ndarray
        (len ω,) ``λmax(F_ww(ω)) / ‖F_ww(ω)‖₂`` in [−1, 1]; negative where the stability
        condition holds.
    gain2 : numpy.ndarray
        (len ω,) the least γ² with ``F(ω) ≺ 0`` at that ω (``inf`` where ``F_ww ⊀ 0``; zeros
        without performance).
    """
    omegas = np.atleast_1d(np.asarray(omegas, dtype=float))
    nw = sys.m
    B, C, D = io_blocks(sys)
    ncols = B.shape[1] if performance else nw
    G = frequency_response(sys.A, B[:, :ncols], C, omegas) + D[:, :ncols]
    Gv, Gz = G[:, :nw], G[:, nw:]
    Ew = np.hstack([np.eye(nw), np.zeros((nw, ncols - nw))])
    k = mult.k(sys)
    P = k * Gv - Ew
    M = mult.response(values, omegas, nw)
    Lam = mult.popov_gain(values, nw)
    stab = np.empty(omegas.size)
    gain2 = np.zeros(omegas.size)
    for i, w in enumerate(omegas):
        X = Ew.T @ M[i] @ P[i] + Ew.T @ Lam @ (1j * w * Gv[i])
        F = (X + np.conj(X.T)) / 2
        if performance:
            F = F + np.conj(Gz[i].T) @ Gz[i]
        Fww = (F[:nw, :nw] + np.conj(F[:nw, :nw].T)) / 2
        lam = np.linalg.eigvalsh(Fww)
        stab[i] = lam.max() / max(np.abs(lam).max(), 1e-300)
        if not performance:
            continue
        if lam.max() >= 0:
            gain2[i] = np.inf
            continue
        S = F[nw:, nw:] - F[nw:, :nw] @ np.linalg.solve(Fww, F[:nw, nw:])
        gain2[i] = max(float(np.linalg.eigvalsh((S + np.conj(S.T)) / 2).max()), 0.0)
    return stab, gain2


def iqc_twin(sys: LureLoop, mult: Multiplier, values: SimpleNamespace, performance: bool,
             grid: np.ndarray | None = None) -> TwinResult:
    """The twin at the multiplier ``values`` (a dense grid refined by a scalar search).

    Parameters
    ----------
    sys : LureLoop
        The Lur'e system.
    mult : Multiplier
        The multiplier class.
    values : types.SimpleNamespace
        The multiplier's variables (the solver's values).
    performance : bool
        Also compute the least L2-gain bound γ for this multiplier.
    grid : numpy.ndarray or None, default None
        Frequencies in rad/s to search (``None``: ``twin_grid(sys, mult)``).

    Returns
    -------
    TwinResult
        The supremum of the normalised stability condition and, with performance and when
        that condition holds, the least γ, each with the frequency where it is attained.
    """
    grid = twin_grid(sys, mult) if grid is None else grid
    stab = sup_over_frequency(
        lambda w: frequency_condition(sys, mult, values, w, performance)[0], grid)
    if not performance or stab.value >= 0:
        return TwinResult(stab.value, None, stab.omega)
    g2 = sup_over_frequency(
        lambda w: frequency_condition(sys, mult, values, w, performance)[1], grid)
    return TwinResult(stab.value, float(np.sqrt(g2.value)), g2.omega)
