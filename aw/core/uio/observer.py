"""Unknown input observer (UIO) of Section VI, eqs. (24)–(28).

The plant (24) ``ẋp = Ap xp + Bp up``, ``yp = Cp xp`` is extended by the plant input as a
constant state (``u̇p = 0``), eq. (25)::

    A_ext = [[Ap, Bp], [0, 0]],   C_ext = [Cp, 0],   C_up = [0, I]   (x = [xp; up]).

The observer (26) ``x̂' = A_ext x̂ + L_uio (yp − C_ext x̂)``, ``û_p = C_up x̂`` has the error
dynamics (27) ``ξ' = (A_ext − L_uio C_ext) ξ`` and ``up − û_p = C_up ξ`` (28), so û_p → up
for a constant up when ``A_ext − L_uio C_ext`` is Hurwitz. ``L_uio`` is a Kalman gain
(``control.lqe``) with G = I, QN = diag(state_noise·I_n, input_noise·I_m) and
RN = measurement_noise·I_p: the up-states are random walks, and "a high process noise has to
be assumed in the weighting of this channel" (Section VII.C) for a fast input estimate.
The m integrator modes of A_ext at s = 0 are detectable from y iff ``[[Ap, Bp], [Cp, 0]]``
has full column rank (no transmission zero of the plant at s = 0; needs p ≥ m).

A fast UIO does not give û_p = up when the plant has right-half-plane transmission zeros
(on the bench: the Padé approximation of the pedal dead time): the corresponding observer
poles stay at the mirrored zeros however large input_noise is, and the map up → û_p tends
to an all-pass (book appendix, :ref:`app-uio`).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike

from aw.core.linalg import as_matrix, check_hurwitz
from aw.errors import AWInputError

__all__ = ["UIO", "design_uio", "extended_plant"]

#: relative tolerance of the rank tests (PBH) on [[A − λI], [C]].
RANK_RTOL = 1e-9
#: largest accepted relative residual of the filter Riccati equation of the UIO design.
RICCATI_RTOL = 1e-8


def _plant_matrices(Ap: ArrayLike, Bp: ArrayLike, Cp: ArrayLike,
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A = as_matrix(Ap, "plant Ap")
    n = A.shape[0]
    if n == 0 or A.shape != (n, n):
        raise AWInputError(f"plant Ap must be square and non-empty; it is {A.shape[0]}×"
                           f"{A.shape[1]}")
    B = as_matrix(Bp, "plant Bp", (n, None))
    C = as_matrix(Cp, "plant Cp", (None, n))
    if B.shape[1] == 0 or C.shape[0] == 0:
        raise AWInputError("plant must have at least one input and one output")
    return A, B, C


def extended_plant(Ap: ArrayLike, Bp: ArrayLike, Cp: ArrayLike,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The extended plant P_ext of eq. (25): ``(A_ext, C_ext, C_up)``.

    ``A_ext = [[Ap, Bp], [0, 0]]`` (state ``[xp; up]``, ``u̇p = 0``), ``C_ext = [Cp, 0]``
    (``yp = C_ext x``), ``C_up = [0, I_m]`` (``up = C_up x``).

    Parameters
    ----------
    Ap : array_like
        Plant state matrix (n_p × n_p) of eq. (24).
    Bp : array_like
        Plant input matrix (n_p × m).
    Cp : array_like
        Plant output matrix (p × n_p).

    Returns
    -------
    tuple of numpy.ndarray
        ``A_ext`` ((n_p + m) × (n_p + m)), ``C_ext`` (p × (n_p + m)) and ``C_up``
        (m × (n_p + m)).

    Raises
    ------
    AWInputError
        The matrices are not finite, do not fit together, or the plant has no state, input
        or output (``DimensionError``, ``NonFiniteError``).

    Examples
    --------
    >>> A_ext, C_ext, C_up = extended_plant([[-1.0]], [[2.0]], [[3.0]])
    >>> A_ext.tolist(), C_ext.tolist(), C_up.tolist()
    ([[-1.0, 2.0], [0.0, 0.0]], [[3.0, 0.0]], [[0.0, 1.0]])
    """
    A, B, C = _plant_matrices(Ap, Bp, Cp)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    A_ext = np.block([[A, B], [np.zeros((m, n)), np.zeros((m, m))]])
    C_ext = np.hstack([C, np.zeros((p, m))])
    C_up = np.hstack([np.zeros((m, n)), np.eye(m)])
    return A_ext, C_ext, C_up


def _fmt(z: complex) -> str:
    return f"{z.real:.4g}{z.imag:+.4g}j" if abs(z.imag) > 0 else f"{z.real:.4g}"


def _check_detectable(Ap: np.ndarray, Bp: np.ndarray, Cp: np.ndarray) -> None:
    """PBH test of ``(A_ext, C_ext)`` on every eigenvalue of A_ext with Re ≥ 0.

    ``eig(A_ext) = eig(Ap) ∪ {0}^m``; at λ = 0 the PBH matrix has the rank of
    ``[[Ap, Bp], [Cp, 0]]`` (the input-integrator modes), elsewhere of ``[[Ap − λI], [Cp]]``.
    """
    n, m, p = Ap.shape[0], Bp.shape[1], Cp.shape[0]
    if p < m:
        raise AWInputError(
            f"the extended pair (A_ext, C_ext) of eq. (25) is not detectable: the plant has "
            f"{m} inputs but only {p} outputs, so the {m} input modes at s = 0 cannot all be "
            "reconstructed from y (needs p ≥ m)")
    A_ext, C_ext, _ = extended_plant(Ap, Bp, Cp)
    lams = [0.0 + 0.0j] + [complex(z) for z in np.linalg.eigvals(Ap) if z.real >= 0]
    seen: list[complex] = []
    for lam in lams:
        if any(abs(lam - s) <= 1e-9 * max(1.0, abs(s)) for s in seen):
            continue
        seen.append(lam)
        M = np.vstack([A_ext - lam * np.eye(n + m), C_ext])
        _, sv, Vh = np.linalg.svd(M)
        tol = RANK_RTOL * max(1.0, sv[0])
        if sv[-1] <= tol:
            v = np.conj(Vh[-1])
            v = v / v[np.argmax(np.abs(v))]
            if lam == 0 and np.linalg.norm(v[n:]) > 1e-6:
                direction = ", ".join(_fmt(c) for c in v[n:])
                raise AWInputError(
                    "the extended pair (A_ext, C_ext) of eq. (25) is not detectable: the input "
                    f"mode at s = 0 in the input direction [{direction}] is unobservable — "
                    "[[Ap, Bp], [Cp, 0]] does not have full column rank (smallest singular "
                    f"value {sv[-1]:.3g}): the plant has a transmission zero at s = 0 (e.g. a "
                    "singular DC gain), so a constant plant input in that direction leaves y "
                    "unchanged and cannot be estimated")
            raise AWInputError(
                "the extended pair (A_ext, C_ext) of eq. (25) is not detectable: the plant "
                f"mode λ = {_fmt(lam)} (Re ≥ 0) is unobservable from y (PBH rank test, "
                f"smallest singular value {sv[-1]:.3g})")


def _positive_weight(value: float, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise AWInputError(f"{name} must be a positive number, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise AWInputError(f"{name} must be a finite positive number, got {value!r}")
    return v


@dataclass(frozen=True, eq=False)
class UIO:
    """The unknown input observer P_obs of eq. (26) for the extended plant (25).

    Attributes
    ----------
    L_uio : ((n_p + m) × p) observer gain L_UIO of eq. (26).
    A_ext, C_ext, C_up : the matrices of eq. (25).
    poles : eigenvalues of ``A_ext − L_uio C_ext`` (error dynamics 27), sorted by real part
        (slowest first).
    input_noise, state_noise, measurement_noise : the Kalman weights used.
    """

    L_uio: np.ndarray
    A_ext: np.ndarray
    C_ext: np.ndarray
    C_up: np.ndarray
    poles: np.ndarray
    input_noise: float
    state_noise: float
    measurement_noise: float

    @property
    def n_plant(self) -> int:
        """Number of plant states n_p.

        Returns
        -------
        int
        """
        return self.A_ext.shape[0] - self.m

    @property
    def m(self) -> int:
        """Number of plant inputs m, the inputs estimated.

        Returns
        -------
        int
        """
        return self.C_up.shape[0]

    @property
    def p(self) -> int:
        """Number of plant outputs p, the observer's inputs.

        Returns
        -------
        int
        """
        return self.C_ext.shape[0]

    @property
    def n(self) -> int:
        """Order of the observer, n_p + m.

        Returns
        -------
        int
        """
        return self.A_ext.shape[0]

    @property
    def A_obs(self) -> np.ndarray:
        """``A_ext − L_uio C_ext``, the error dynamics of eq. (27).

        Returns
        -------
        numpy.ndarray
            (n_p + m) × (n_p + m), Hurwitz for an observer of ``design_uio``.
        """
        return self.A_ext - self.L_uio @ self.C_ext

    def estimator(self) -> control.StateSpace:
        """The observer (26) from y (p inputs) to û_p (m outputs)::

            x̂' = (A_ext − L_uio C_ext) x̂ + L_uio y,   û_p = C_up x̂.

        For ``aw.sim.simulate(..., estimator=...)`` (Fig. 5).

        Returns
        -------
        control.StateSpace
            The observer, n_p + m states, p inputs and m outputs, no feedthrough.
        """
        return control.ss(self.A_obs, self.L_uio, self.C_up, np.zeros((self.m, self.p)))

    def input_estimate_system(self, Ap: ArrayLike, Bp: ArrayLike, Cp: ArrayLike,
                              ) -> control.StateSpace:
        """The map up → û_p through the plant (24) and the observer (26) (DC gain I).

        Parameters
        ----------
        Ap : array_like
            Plant state matrix (n_p × n_p) of eq. (24), the plant the UIO was designed for.
        Bp : array_like
            Plant input matrix (n_p × m).
        Cp : array_like
            Plant output matrix (p × n_p).

        Returns
        -------
        control.StateSpace
            The series connection plant → observer, m inputs and m outputs.

        Raises
        ------
        AWInputError
            The plant matrices are not finite, do not fit together or are empty.
        """
        A, B, C = _plant_matrices(Ap, Bp, Cp)
        plant = control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))
        return control.series(plant, self.estimator())


def design_uio(Ap: ArrayLike, Bp: ArrayLike, Cp: ArrayLike, *, input_noise: float = 1e4,
               state_noise: float = 1.0, measurement_noise: float = 1.0) -> UIO:
    """Kalman design of the unknown input observer of eqs. (25)–(28).

    ``L_uio = control.lqe(A_ext, I, C_ext, QN, RN)`` with
    ``QN = diag(state_noise · I_n, input_noise · I_m)`` and ``RN = measurement_noise · I_p``:
    the plant input up is modelled as a random walk of intensity ``input_noise``. The
    Riccati equation is solved by SciPy (``method="scipy"``) and its residual is checked:
    SLICOT's solver (python-control's default when slycot is installed) loses accuracy for
    weight ratios ≳ 10⁶ here (relative residual 1e-3 at 10⁸ on ``aw.examples.servo_loop``,
    an unstable "observer" at 10¹²), SciPy's stays at rounding level.

    Scaling: only the ratios to ``measurement_noise`` matter (multiplying all three weights
    by one factor leaves L_uio unchanged), so the weights are meaningful in the coordinates
    the plant is given in; the bench (``aw.bench.Bench.loop``) is already scaled (inputs and
    outputs by their ranges), so unit state and measurement weights are comparable there. A
    larger ``input_noise`` makes the input estimate faster: the m input-estimate poles grow
    without bound, asymptotically like ``(input_noise / measurement_noise)^(1/(2k))`` with k
    the relative degree from up (through the integrator) to y, i.e. one more than the plant's
    relative degree (the Kalman dual of cheap-control LQR), while the remaining poles tend to
    the (mirrored) zeros of the noise-to-output map. So a factor 10⁴ on input_noise speeds
    the input estimate up by ≈ 10^(2/k); faster estimates amplify the measurement noise.

    Parameters
    ----------
    Ap : array_like
        Plant state matrix (n_p × n_p) of eq. (24).
    Bp : array_like
        Plant input matrix (n_p × m).
    Cp : array_like
        Plant output matrix (p × n_p), p ≥ m.
    input_noise : float, optional
        Intensity (> 0) of the random walk modelling up, the input block of QN (default
        1e4); larger is a faster input estimate.
    state_noise : float, optional
        Process noise intensity (> 0) on the plant states, the state block of QN
        (default 1).
    measurement_noise : float, optional
        Measurement noise intensity (> 0), ``RN = measurement_noise · I_p`` (default 1).

    Returns
    -------
    UIO
        The observer, with ``A_obs`` Hurwitz and its poles sorted slowest first.

    Raises
    ------
    AWInputError
        Wrong shapes, non-finite entries, non-positive weights, an undetectable extended
        pair (A_ext, C_ext) (naming the mode; e.g. a transmission zero at s = 0), a Riccati
        equation solved only inaccurately, or an observer that is not Hurwitz.

    Examples
    --------
    >>> uio = design_uio([[-1.0]], [[1.0]], [[1.0]])
    >>> uio.n, uio.L_uio.shape, bool(np.all(uio.poles.real < 0))
    (2, (2, 1), True)
    """
    A, B, C = _plant_matrices(Ap, Bp, Cp)
    qu = _positive_weight(input_noise, "input_noise")
    qx = _positive_weight(state_noise, "state_noise")
    rn = _positive_weight(measurement_noise, "measurement_noise")
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    _check_detectable(A, B, C)
    A_ext, C_ext, C_up = extended_plant(A, B, C)
    QN = np.diag(np.concatenate([np.full(n, qx), np.full(m, qu)]))
    RN = rn * np.eye(p)
    try:
        L_uio, P, _ = control.lqe(A_ext, np.eye(n + m), C_ext, QN, RN, method="scipy")
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as exc:
        raise AWInputError(f"Kalman design of the UIO (eq. 26) failed: {exc}") from None
    L_uio, P = np.asarray(L_uio, dtype=float), np.asarray(P, dtype=float)
    if not (np.all(np.isfinite(L_uio)) and np.all(np.isfinite(P))):
        raise AWInputError("Kalman design of the UIO (eq. 26) returned a non-finite gain")
    residual = A_ext @ P + P @ A_ext.T + QN - P @ C_ext.T @ C_ext @ P / rn
    scale = np.linalg.norm(QN) + np.linalg.norm(A_ext @ P) + np.linalg.norm(P @ C_ext.T) ** 2 / rn
    if np.linalg.norm(residual) > RICCATI_RTOL * scale:
        raise AWInputError(
            "Kalman design of the UIO (eq. 26): the Riccati equation is solved only to a "
            f"relative residual {np.linalg.norm(residual) / scale:.3g}; the noise weights "
            f"(input {qu:g}, state {qx:g}, measurement {rn:g}) are too far apart")
    poles = check_hurwitz(A_ext - L_uio @ C_ext, "the UIO error dynamics A_ext − L_uio C_ext "
                          "(eq. 27; the input estimate (28) would not converge)", AWInputError)
    poles = poles[np.lexsort((poles.imag, -poles.real))]
    return UIO(L_uio=L_uio, A_ext=A_ext, C_ext=C_ext, C_up=C_up, poles=poles,
               input_noise=qu, state_noise=qx, measurement_noise=rn)
