"""The linear design model: the Jacobians of the scaled bench with a Padé pedal dead time."""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from aw.bench.model import ScaledBench
from aw.core.linalg import check_hurwitz
from aw.errors import UnstablePlantError

__all__ = ["LinearBench", "linearise", "pade_realisation"]


@dataclass(frozen=True, eq=False)
class LinearBench:
    """Linearisation of eq. (29) at the operating point, scaled deviation coordinates.

    Attributes
    ----------
    A, B, C : numpy.ndarray
        The design model (D = 0): the 8 bench states followed by the states of the Padé
        approximation of the pedal dead time (order ``pade_order``), placed in front of the
        pedal low-pass. Inputs [pedal, dyno], outputs [T_S, n_E].
    A8, B8, C8 : numpy.ndarray
        The delay-free linearisation (the Jacobian of ``ScaledBench`` at x0).
    pade_order : int
        Order of the Padé approximation.
    poles : numpy.ndarray
        Eigenvalues of A, by decreasing real part.
    slowest_pole : complex
        The pole of largest real part (smallest |Re|), ``poles[0]``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    A8: np.ndarray
    B8: np.ndarray
    C8: np.ndarray
    pade_order: int
    poles: np.ndarray = field(repr=False)
    slowest_pole: complex = 0j

    @property
    def D(self) -> np.ndarray:
        """The zero feedthrough (2×2)."""
        return np.zeros((self.C.shape[0], self.B.shape[1]))

    def statespace(self) -> control.StateSpace:
        """The design model as a ``control.StateSpace``.

        Returns
        -------
        control.StateSpace
            (A, B, C, 0).
        """
        return control.ss(self.A, self.B, self.C, self.D)


def pade_realisation(delay: float, order: int) -> tuple[np.ndarray, ...]:
    """The Padé approximation of e^{−s·delay} (``control.pade``), balanced.

    Parameters
    ----------
    delay : float
        Dead time [s].
    order : int
        Order of the approximation; 0 gives the static gain 1.

    Returns
    -------
    tuple of numpy.ndarray
        (A, B, C, D) of a SISO realisation.
    """
    if order < 1:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))
    num, den = control.pade(delay, order)
    sys = control.tf2ss(control.tf(num, den))
    bal = control.balred(control.ss(sys.A, sys.B, sys.C, 0.0 * sys.D), orders=order)
    return (np.asarray(bal.A), np.asarray(bal.B), np.asarray(bal.C), np.asarray(sys.D))


def linearise(plant: ScaledBench, stable_plant: bool = True) -> LinearBench:
    """The design model: Jacobians of ``plant`` at x0 in series with the Padé pedal delay.

    The delay and the Padé order are the plant's (``plant.p``).

    Parameters
    ----------
    plant : ScaledBench
        The scaled nonlinear bench.
    stable_plant : bool, optional
        Require the model to be Hurwitz (default); ``False`` for the regional results.

    Returns
    -------
    LinearBench

    Raises
    ------
    UnstablePlantError
        The linearisation is not Hurwitz (the message names the eigenvalues; only with
        ``stable_plant``) — the paper's standing assumption (Section II); here it rests on
        ∂T_E,Stat/∂ω_E < 0 (book appendix, :ref:`app-plant-stability`).
    """
    p = plant.p
    A8, B8, C8 = plant.jacobians()
    Ad, Bd, Cd, Dd = pade_realisation(p.pedal_delay, p.pade_order)
    nd = Ad.shape[0]
    A = np.zeros((8 + nd, 8 + nd))
    B = np.zeros((8 + nd, 2))
    A[:8, :8] = A8
    A[:8, 8:] = B8[:, [0]] @ Cd
    A[8:, 8:] = Ad
    B[:8, 0] = (B8[:, [0]] @ Dd).ravel()
    B[8:, [0]] = Bd
    B[:8, 1] = B8[:, 1]
    C = np.hstack([C8, np.zeros((2, nd))])
    if stable_plant:
        poles = check_hurwitz(A, "the linearised bench (the paper assumes a stable plant; see "
                                 "the book appendix, section app-plant-stability)",
                              UnstablePlantError)
    else:
        poles = np.linalg.eigvals(A)
    poles = poles[np.argsort(-poles.real)]
    return LinearBench(A=A, B=B, C=C, A8=A8, B8=B8, C8=C8, pade_order=p.pade_order,
                       poles=poles, slowest_pole=complex(poles[0]))
