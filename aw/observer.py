"""Unknown input observer (UIO) of Section VI, eqs. (24)–(28), and stability of the loop it
closes (Fig. 5) with the robust AW gain L of eq. (22) fixed.

Observer design (eqs. 24–28)
----------------------------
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
to an all-pass (for a dead time, ≈ the delay itself). The loop of Fig. 5 then does not tend
to the measured-input loop of Fig. 4, and neither do its certified margins.

Extended loop (Fig. 5 with Fig. 4), derivation
----------------------------------------------
Signals as in eqs. (16)–(17) (NOTES §1, §3), r = 0: ``z1 = uc``, ``w1 = Δ̃ uc``,
``w2 = dz(uc + w1)``, plant input ``up = uc + w1 − w2`` (= sat(Δ_act uc)); the AW term of
the controller (2) uses the estimate û_p = C_up x̂ in place of up. With the state
``x = [xp; xc; x̂]`` (x̂ of dimension n_p + m)::

    ẋp = Ap xp + Bp (uc + w1 − w2)
    ẋc = Ac xc + Bc (−Cp xp) + L (C_up x̂ − uc)                 (2) with û_p of (26)
    x̂' = A_ext x̂ + L_uio (Cp xp − C_ext x̂)                   (26), y = Cp xp
    uc = Cc xc − Dc Cp xp

so ``ẋ = A x + B1 w1 + B2 w2``, ``z1 = C x`` with::

    A = [[Ap − Bp Dc Cp,      Bp Cc,     0                  ],
         [−Bc Cp + L Dc Cp,   Ac − L Cc, L C_up             ],
         [L_uio Cp,           0,         A_ext − L_uio C_ext]]
    B1 = [Bp; 0; 0],   B2 = [−Bp; 0; 0],   C = [−Dc Cp, Cc, 0].

(With the measured input, eq. 16, ``B1 = −B = [Bp; L]`` and ``B2 = B``: the AW term sees
w1 − w2 directly; here it sees them only through the observer.) The multiplier (20) applies
unchanged, since w1 and w2 are the same signals of z1, so the stability test is the first
LMI of (22) / condition (21) with these blocks, ``aw.conditions.robust_lmi_blocks`` (X-form,
γ_Δ = 1/γ²), and its KYP twin ``aw.frequency.robust_condition_blocks``. Without actuator
uncertainty (w1 = 0, γ → 0 in the sense of dropping the channel; not the γ_Δ → ∞ limit of
(22), which keeps the w1 rows, NOTES §3) the saturation alone gives the circle criterion
(11) in X-form with B2: ``[[X Aᵀ + A X, B2 + X Cᵀ K], [*, −2I]] ≺ 0``, X ≻ 0.

The LMIs are solved in balanced coordinates ``x = T x̃`` (square-root balancing of
``(A, [B2, E], [C; Eᵀ])`` with ``E = [0; I]`` selecting the controller and observer states,
the same idea as ``aw.system.balanced_loop``; diagonal balancing by
``scipy.linalg.matrix_balance`` when a Gramian is singular). The figures are invariant under
the change of coordinates; only the solver's accuracy is not.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import control
import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike

from aw import conditions
from aw.analysis import GAMMA_SQ_CAP, Margin
from aw.errors import AWInputError, CertificateError, LMIInfeasibleError, UnstablePlantError
from aw.frequency import (
    FrequencyResult,
    _extremum,
    frequency_grid_for,
    frequency_response,
    robust_condition_blocks,
)
from aw.lmi import (
    Certificate,
    certify,
    check_negative,
    check_positive,
    check_scalar,
    solve,
    strictness_for,
    sym,
    value,
    with_escalating_strictness,
)
from aw.system import LoopData, as_matrix, balancing_transformation

__all__ = [
    "UIO",
    "ExtendedLoop",
    "design_uio",
    "extended_loop",
    "extended_loop_circle_frequency",
    "extended_loop_margin",
    "extended_loop_margin_frequency",
    "extended_loop_matrices",
    "extended_loop_stable_nominal",
    "extended_plant",
]

Bmat = Callable[[list[list]], object]

#: relative tolerance of the rank tests (PBH) on [[A − λI], [C]].
RANK_RTOL = 1e-9
#: largest accepted relative residual of the filter Riccati equation of the UIO design.
RICCATI_RTOL = 1e-8


# ------------------------------------------------------------------------- observer design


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
        return self.A_ext.shape[0] - self.m

    @property
    def m(self) -> int:
        return self.C_up.shape[0]

    @property
    def p(self) -> int:
        return self.C_ext.shape[0]

    @property
    def n(self) -> int:
        """Order of the observer, n_p + m."""
        return self.A_ext.shape[0]

    @property
    def A_obs(self) -> np.ndarray:
        """``A_ext − L_uio C_ext``, the error dynamics of eq. (27)."""
        return self.A_ext - self.L_uio @ self.C_ext

    def estimator(self) -> control.StateSpace:
        """The observer (26) from y (p inputs) to û_p (m outputs)::

            x̂' = (A_ext − L_uio C_ext) x̂ + L_uio y,   û_p = C_up x̂.

        For ``aw.simulate.simulate_loop(..., estimator=...)`` (Fig. 5).
        """
        return control.ss(self.A_obs, self.L_uio, self.C_up, np.zeros((self.m, self.p)))

    def input_estimate_system(self, Ap: ArrayLike, Bp: ArrayLike, Cp: ArrayLike,
                              ) -> control.StateSpace:
        """The map up → û_p through the plant (24) and the observer (26) (DC gain I)."""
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
    the plant is given in; the bench (``aw.study.bench_loop``) is already scaled (inputs and
    outputs by their ranges), so unit state and measurement weights are comparable there. A
    larger ``input_noise`` makes the input estimate faster: the m input-estimate poles grow
    without bound, asymptotically like ``(input_noise / measurement_noise)^(1/(2k))`` with k
    the relative degree from up (through the integrator) to y, i.e. one more than the plant's
    relative degree (the Kalman dual of cheap-control LQR), while the remaining poles tend to
    the (mirrored) zeros of the noise-to-output map. So a factor 10⁴ on input_noise speeds
    the input estimate up by ≈ 10^(2/k); faster estimates amplify the measurement noise.

    Raises
    ------
    AWInputError : wrong shapes, non-finite entries, non-positive weights, an undetectable
        extended pair (A_ext, C_ext) (naming the mode; e.g. a transmission zero at s = 0),
        or an observer that is not Hurwitz.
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
    poles = np.linalg.eigvals(A_ext - L_uio @ C_ext)
    bad = poles[poles.real >= 0]
    if bad.size:
        raise AWInputError(
            "the UIO error dynamics A_ext − L_uio C_ext (eq. 27) are not Hurwitz: eigenvalue(s) "
            f"{', '.join(_fmt(z) for z in bad[:6])}; the input estimate (28) would not converge")
    poles = poles[np.lexsort((poles.imag, -poles.real))]
    return UIO(L_uio=L_uio, A_ext=A_ext, C_ext=C_ext, C_up=C_up, poles=poles,
               input_noise=qu, state_noise=qx, measurement_noise=rn)


# ------------------------------------------------------------------------- extended loop


def extended_loop_matrices(loop: LoopData, L: ArrayLike, uio: UIO,
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B1, B2, C)`` of the loop with the UIO (module docstring), state ``[xp; xc; x̂]``::

        ẋ = A x + B1 w1 + B2 w2,   z1 = uc = C x,   w1 = Δ̃ z1,   w2 = dz(z1 + w1).

    Raises ``AWInputError`` on mismatched sizes and ``UnstablePlantError`` (an
    ``AWInputError``) when A is not Hurwitz: the unsaturated extended loop is unstable.
    """
    Lv = loop.gain(L)
    n_p, n_c, m, p = loop.n_plant, loop.n_controller, loop.m, loop.p
    if (uio.n_plant, uio.m, uio.p) != (n_p, m, p):
        raise AWInputError(
            f"the UIO is for a plant with {uio.n_plant} states, {uio.m} inputs and {uio.p} "
            f"outputs; the loop's plant has {n_p}, {m} and {p}")
    Ap, Bp, Cp = loop.Ap, loop.Bp, loop.Cp
    Ac, Bc, Cc, Dc = loop.Ac, loop.Bc, loop.Cc, loop.Dc
    n_e = uio.n
    A = np.block([
        [Ap - Bp @ Dc @ Cp, Bp @ Cc, np.zeros((n_p, n_e))],
        [-Bc @ Cp + Lv @ Dc @ Cp, Ac - Lv @ Cc, Lv @ uio.C_up],
        [uio.L_uio @ Cp, np.zeros((n_e, n_c)), uio.A_obs],
    ])
    B1 = np.vstack([Bp, np.zeros((n_c + n_e, m))])
    B2 = -B1
    C = np.hstack([-Dc @ Cp, Cc, np.zeros((m, n_e))])
    eigs = np.linalg.eigvals(A)
    bad = eigs[eigs.real >= 0]
    if bad.size:
        raise UnstablePlantError(
            "the unsaturated extended loop (plant, controller, AW gain L with û_p, UIO) is "
            f"unstable: its A has eigenvalue(s) with Re ≥ 0: "
            f"{', '.join(_fmt(z) for z in bad[:6])}")
    return A, B1, B2, C


@dataclass(frozen=True, eq=False)
class ExtendedLoop:
    """The extended loop in the coordinates the LMIs see, ``x = T x̃``."""

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C: np.ndarray
    K: np.ndarray
    T: np.ndarray
    method: str

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.K.shape[0]

    @property
    def condition_T(self) -> float:
        return float(np.linalg.cond(self.T))


def extended_loop(loop: LoopData, L: ArrayLike, uio: UIO, *, balance: bool = True,
                  ) -> ExtendedLoop:
    """``extended_loop_matrices`` in balanced coordinates (``balance=False``: T = I)."""
    A, B1, B2, C = extended_loop_matrices(loop, L, uio)
    n = A.shape[0]
    if balance:
        E = np.vstack([np.zeros((loop.n_plant, n - loop.n_plant)), np.eye(n - loop.n_plant)])
        T, method = balancing_transformation(A, np.hstack([B2, E]), np.vstack([C, E.T]))
    else:
        T, method = np.eye(n), "none"
    Ti = np.linalg.inv(T)
    return ExtendedLoop(Ti @ A @ T, Ti @ B1, Ti @ B2, C @ T, loop.sector, T, method)


def _margin_attempt(ext: ExtendedLoop, solver: str, delta: float) -> Margin:
    n, m = ext.n, ext.m
    name = "robust stability (21) of the loop with the UIO (Fig. 5), L fixed"
    X = cp.Variable((n, n), symmetric=True, name="X")
    g_delta = cp.Variable(name="gamma_Delta")
    F = conditions.robust_lmi_blocks(ext.A, ext.B1, ext.B2, ext.C, ext.K, X, g_delta, cp.bmat)
    cons = [sym(F) << -delta * np.eye(n + 3 * m), X >> delta * np.eye(n),
            g_delta >= 1.0 / GAMMA_SQ_CAP]
    try:
        status, elapsed = solve(name, cp.Minimize(g_delta), cons, solver)
    except LMIInfeasibleError as exc:
        return Margin(0.0, None, note=str(exc))
    Xv, gdv = value(X), float(value(g_delta))
    checks = [check_negative("robust LMI (21)/(22) of the extended loop, L and L_uio fixed",
                             conditions.robust_lmi_blocks(ext.A, ext.B1, ext.B2, ext.C, ext.K,
                                                          Xv, gdv, np.block), delta),
              check_positive("X > 0", Xv, delta),
              check_scalar("gamma_Delta > 0", gdv, 0.0)]
    cert = certify(name, solver, status, elapsed, delta, checks).require()
    return Margin(float(1.0 / np.sqrt(gdv)) if gdv > 0 else 0.0, cert,
                  note=f"coordinates: {ext.method}, cond(T) = {ext.condition_T:.3g}")


def extended_loop_margin(loop: LoopData, L: ArrayLike, uio: UIO, *, solver: str = "clarabel",
                         strictness: float | None = None) -> Margin:
    """Largest γ certified by (21) with multiplier (20) for the loop with the UIO (Fig. 5).

    Minimises γ_Δ (γ = 1/√γ_Δ) subject to ``aw.conditions.robust_lmi_blocks(A, B1, B2, C,
    K, X, γ_Δ) ≺ 0`` and X ≻ 0 with the blocks of ``extended_loop_matrices`` (L of (22) and
    L_uio fixed), in balanced coordinates; every LMI is re-checked in numpy. Stability is
    then certified for every ``Δ_act = I + Δ̃`` with ‖Δ̃‖∞ < γ together with the saturation,
    when the AW term uses the estimate û_p. Returns value 0 with no certificate when no
    γ > 0 is certified (the note says why). ``UnstablePlantError`` if the unsaturated
    extended loop is unstable.
    """
    ext = extended_loop(loop, L, uio)
    delta = strictness_for(solver, strictness)
    try:
        return with_escalating_strictness(lambda d: _margin_attempt(ext, solver, d), delta)
    except CertificateError as exc:
        return Margin(0.0, None, note=str(exc))


def extended_loop_stable_nominal(loop: LoopData, L: ArrayLike, uio: UIO, *,
                                 solver: str = "clarabel", strictness: float | None = None,
                                 ) -> Certificate | None:
    """Circle criterion (11) for the loop with the UIO and the saturation, without actuator
    uncertainty (w1 = 0): ``circle_lmi_blocks(A, B2, C, K, X) ≺ 0``, X ≻ 0.

    Returns the numpy-verified certificate, or ``None`` when none was found (then global
    stability of the saturated loop with the UIO is not certified by (11)).
    """
    ext = extended_loop(loop, L, uio)
    delta = strictness_for(solver, strictness)
    n, m = ext.n, ext.m
    name = "circle criterion (11) of the loop with the UIO (Fig. 5), L fixed"

    def attempt(d: float) -> Certificate | None:
        X = cp.Variable((n, n), symmetric=True, name="X")
        F = conditions.circle_lmi_blocks(ext.A, ext.B2, ext.C, ext.K, X, cp.bmat)
        cons = [sym(F) << -d * np.eye(n + m), X >> d * np.eye(n)]
        try:
            status, elapsed = solve(name, cp.Minimize(0), cons, solver)
        except LMIInfeasibleError:
            return None
        Xv = value(X)
        F_np = conditions.circle_lmi_blocks(ext.A, ext.B2, ext.C, ext.K, Xv, np.block)
        checks = [check_negative("circle LMI (11) of the extended loop", F_np, d),
                  check_positive("X > 0", Xv, d)]
        return certify(name, solver, status, elapsed, d, checks).require()

    try:
        return with_escalating_strictness(attempt, delta)
    except CertificateError:
        return None


def extended_loop_margin_frequency(loop: LoopData, L: ArrayLike, uio: UIO, *,
                                   points: int = 1500, grid: np.ndarray | None = None,
                                   ) -> FrequencyResult:
    """KYP twin of ``extended_loop_margin``: ``min_ω γ(ω)`` of
    ``aw.frequency.robust_condition_blocks(A, B1, B2, C, K, ω)`` on a log grid over the
    extended loop's eigenvalues (plus ω = 0), refined around the smallest grid values.

    0 when the condition fails even for γ → 0. Solver-free; the LMI value is a certified
    lower bound of it (up to the strictness and grid resolution).
    """
    A, B1, B2, C = extended_loop_matrices(loop, L, uio)
    grid = frequency_grid_for(A, points) if grid is None else np.asarray(grid, dtype=float)
    return _extremum(lambda w: robust_condition_blocks(A, B1, B2, C, loop.sector, w), grid,
                     maximise=False)


def extended_loop_circle_frequency(loop: LoopData, L: ArrayLike, uio: UIO, *,
                                   points: int = 1500) -> FrequencyResult:
    """KYP twin of ``extended_loop_stable_nominal``: the sector margin
    ``κ* = 2 / sup_ω λmax(K G + G* K)`` with ``G = C (jωI − A)⁻¹ B2``; the circle test (11)
    for the sector [0, K] holds iff κ* > 1 (``inf`` when the supremum is not positive)."""
    A, _, B2, C = extended_loop_matrices(loop, L, uio)
    K = loop.sector

    def lam(w: np.ndarray) -> np.ndarray:
        G = frequency_response(A, B2, C, w)
        S = K @ G + np.conj(np.transpose(G, (0, 2, 1))) @ K
        return np.array([np.linalg.eigvalsh(s).max() for s in S])

    peak = _extremum(lam, frequency_grid_for(A, points), maximise=True)
    return FrequencyResult(np.inf if peak.value <= 0 else 2.0 / peak.value, peak.omega)
