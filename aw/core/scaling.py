"""Scale-free numerics of a loop: its own unit of time (``time_scale``, ``time_scaled_system``),
the scale of the gain variable (``gain_scale``) and the stiffness of its poles
(``stiffness_note``), used where a loop is balanced and handed to a solver.
"""

from __future__ import annotations

import control
import numpy as np
from scipy.linalg import matrix_balance, solve_continuous_lyapunov

__all__ = ["STIFF_RATIO", "gain_scale", "stiffness_note", "time_scale", "time_scaled_system"]


def gain_scale(A: np.ndarray, Bw: np.ndarray, BL: np.ndarray, Cb: np.ndarray) -> float:
    """The power of two nearest ``‖Cb (sI − A)⁻¹ Bw‖₂ / ‖Cb (sI − A)⁻¹ BL‖₂`` (A Hurwitz):
    how much L must be worth for its channel to weigh as much as the w-channel. Free of the
    state coordinates; scaled by c with L's unit (a rate gain, so with the unit of time).

    Parameters
    ----------
    A : numpy.ndarray
        The loop's state matrix (Hurwitz).
    Bw : numpy.ndarray
        The input matrix of the dead-zone channel.
    BL : numpy.ndarray
        The input matrix that L multiplies.
    Cb : numpy.ndarray
        The output matrix of the performance channel.

    Returns
    -------
    float
        A power of two; 1 when a norm cannot be computed or the ratio is not positive.
    """
    # the H2 norms in a diagonally balanced realisation (the same norms, well-scaled data)
    _, (d, _) = matrix_balance(A, permute=False, separate=True)
    Ab = A * (1.0 / d)[:, None] * d[None, :]
    Cd = Cb * d[None, :]

    def h2(B: np.ndarray) -> float:
        Bd = B / d[:, None]
        W = solve_continuous_lyapunov(Ab, -Bd @ Bd.T)
        return float(np.sqrt(max(float(np.trace(Cd @ W @ Cd.T)), 0.0)))

    try:
        ratio = h2(Bw) / h2(BL)
    except (np.linalg.LinAlgError, ValueError, ZeroDivisionError):
        return 1.0
    if not (np.isfinite(ratio) and ratio > 0):
        return 1.0
    return float(2.0 ** np.round(np.log2(ratio)))


#: a loop whose poles span more than this ratio is called stiff in numerical-trouble messages
STIFF_RATIO = 1e8


def stiffness_note(A: np.ndarray) -> str:
    """A clause for a numerical-trouble message when the poles of A span more than
    ``STIFF_RATIO`` (empty otherwise): an SDP in double precision does not resolve time
    scales that far apart in one Lyapunov matrix, whatever the realisation.

    Parameters
    ----------
    A : numpy.ndarray
        A square state matrix.

    Returns
    -------
    str
        The clause naming the span of the poles and what to do, or ``""``.

    Examples
    --------
    >>> stiffness_note(np.diag([-1.0, -10.0]))
    ''
    """
    mags = np.abs(np.linalg.eigvals(A)) if A.size else np.array([])
    if not mags.size or not np.all(np.isfinite(mags)) or mags.min() <= 0:
        return ""
    ratio = float(mags.max() / mags.min())
    if ratio <= STIFF_RATIO:
        return ""
    return (f"the loop is stiff: its poles span |λ| from {mags.min():.1e} to "
            f"{mags.max():.1e} (ratio {ratio:.0e}), more than one Lyapunov matrix resolves in "
            "double precision; residualise the fastest modes (keep their DC gain, e.g. "
            "control.modred(..., method='matchdc'))")


def time_scaled_system(sys: control.StateSpace, omega: float) -> control.StateSpace:
    """``G(ω s)``: the system in the time τ = ω t (A → A/ω, B → B/ω), for a weight or
    actuator appended to a loop that the LMIs see in that time (``BalancedLoop.scaled``).

    Parameters
    ----------
    sys : control.StateSpace
        A continuous-time system.
    omega : float
        The unit of time's rate (> 0).

    Returns
    -------
    control.StateSpace
        The same system in the time τ = ω t.
    """
    return control.ss(np.asarray(sys.A, float) / omega, np.asarray(sys.B, float) / omega,
                      sys.C, sys.D)


def time_scale(A: np.ndarray) -> float:
    """The power of two nearest ``√(|λ|max |λ|min)`` over the eigenvalues of A (1 when A has
    a zero eigenvalue): the loop's own unit of time for the LMIs, centred on its poles and
    scaled with them (a loop given in seconds or in hours is one problem), and exact in
    floating point. (Two other choices were tried on the study's loops: the fastest pole
    moved κ* by 2.5e-4 between two controller realisations of one loop; ``‖B‖₂²`` of the
    balanced input made a robust design of the distillation column escalate δ to 1e-4.)

    Parameters
    ----------
    A : numpy.ndarray
        A square state matrix.

    Returns
    -------
    float
        A power of two.

    Examples
    --------
    >>> time_scale(np.diag([-1.0, -100.0]))
    8.0
    """
    mags = np.abs(np.linalg.eigvals(A)) if A.size else np.array([])
    if not mags.size or not np.all(np.isfinite(mags)) or mags.min() <= 0:
        return 1.0
    return float(2.0 ** np.round(0.5 * np.log2(mags.max() * mags.min())))
