"""Frequency-domain twins of the LMIs (KYP lemma; book appendix, :ref:`app-kyp`): checks that
do not trust a solver. Each takes the Lur'e loop ``aw.core.loop.LureLoop`` the LMIs take.

With A Hurwitz, a constant-multiplier LMI is feasible exactly when its frequency-domain
inequality holds on ℝ ∪ {∞}:

* circle criterion (11), sector [0, κK]: ``−2I + κ (K G(jω) + G(jω)* K) ≺ 0`` with
  ``G = C2 (sI − A)⁻¹ B2 + D22``; the largest such κ is
  ``κ* = 2 / sup_ω λmax(K G + G* K)`` (the sector margin);
* robust condition (21), multiplier (20): with ``Gz = C1 (sI − A)⁻¹ [B1, B2]`` and
  ``Gv = C2 (sI − A)⁻¹ [B1, B2] + [D21, D22]`` mapping (w1, w2) to z1 and to the dead-zone
  input, ``N(ω) + γ² Gz* Gz ≺ 0`` where ``N = diag(−I, −2I) + E2ᵀ K Gv + Gv* K E2``
  (``E2 = [0, I]`` picks w2); the largest γ is ``min_ω 1/√λmax(Gz* Gz, −N(ω))`` (a
  generalised eigenvalue per frequency), and 0 if ``N(ω) ⊀ 0`` anywhere.

The supremum/minimum over ω is taken on a logarithmic grid spanning the loop's eigenvalues
and refined by a bounded scalar search around the best grid points.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike

from aw.core.loop import LureLoop

__all__ = [
    "FrequencyResult",
    "allowable_uncertainty_frequency",
    "circle_condition",
    "circle_margin_frequency",
    "inf_over_frequency",
    "sup_over_frequency",
    "frequency_grid",
    "frequency_response",
    "robust_condition",
    "sector_margin_frequency",
]


@dataclass(frozen=True)
class FrequencyResult:
    """An extreme value over frequency and where it is attained (rad/s).

    Attributes
    ----------
    value : float
        The extreme value found.
    omega : float
        Where it is attained [rad/s].
    refined : int
        How many local extrema of the samples the scalar search refined.
    """

    value: float
    omega: float
    refined: int = 0


def frequency_grid(A: np.ndarray, points: int = 1500) -> np.ndarray:
    """Log-spaced frequencies from 1e-3·min|λ(A)| to 1e3·max|λ(A)| (rad/s), plus ω = 0.

    Parameters
    ----------
    A : numpy.ndarray
        Non-empty square state matrix; the smallest eigenvalue magnitude is floored at 1e-8.
    points : int, optional
        Number of log-spaced frequencies (default 1500).

    Returns
    -------
    numpy.ndarray
        ``(points + 1,)`` increasing frequencies [rad/s], the first 0.

    Examples
    --------
    >>> w = frequency_grid(np.diag([-1.0, -100.0]), points=6)
    >>> w.size, float(w[0]), float(w[1]), float(w[-1])
    (7, 0.0, 0.001, 100000.0)
    """
    mags = np.abs(np.linalg.eigvals(A))
    lo = max(mags.min(), 1e-8) * 1e-3
    hi = max(mags.max(), lo * 10) * 1e3
    return np.concatenate([[0.0], np.logspace(np.log10(lo), np.log10(hi), points)])


def frequency_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, omegas: ArrayLike,
                       ) -> np.ndarray:
    """``C (jωI − A)⁻¹ B`` for each ω: array (len(ω), p, m), by python-control's evaluation
    of the state-space system (``StateSpace.__call__``: SLICOT's TB05AD, a Hessenberg
    reduction, when slycot is installed).

    Parameters
    ----------
    A : numpy.ndarray
        (n, n) state matrix, with no eigenvalue on the imaginary axis at the given ω.
    B : numpy.ndarray
        (n, m) input matrix.
    C : numpy.ndarray
        (p, n) output matrix.
    omegas : array_like
        Frequencies ω [rad/s]; a scalar is one frequency.

    Returns
    -------
    numpy.ndarray
        Complex, ``(len(omegas), p, m)``; no feedthrough is added.

    Examples
    --------
    >>> G = frequency_response(np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]),
    ...                        [0.0, 1.0])
    >>> G.shape, complex(G[1, 0, 0])
    ((2, 1, 1), (0.5-0.5j))
    """
    omegas = np.atleast_1d(np.asarray(omegas, dtype=float))
    A, B, C = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C))
    if B.shape[1] == 0 or C.shape[0] == 0:
        return np.zeros((omegas.size, C.shape[0], B.shape[1]), dtype=complex)
    sys = control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))
    G = np.asarray(sys(1j * omegas, squeeze=False), dtype=complex)  # (p, m, len ω)
    return np.ascontiguousarray(np.moveaxis(G, -1, 0))


def circle_condition(lp: LureLoop, omegas: ArrayLike) -> np.ndarray:
    """``λmax(K G(jω) + G(jω)* K)`` per ω with ``G = C2 (jωI − A)⁻¹ B2 + D22``; the circle
    criterion for the sector [0, K] needs it below 2.

    Parameters
    ----------
    lp : LureLoop
        The Lur'e loop, with numeric matrices; only A, B2, C2, D22 and the sector are used.
    omegas : array_like
        Frequencies ω [rad/s].

    Returns
    -------
    numpy.ndarray
        ``(len(omegas),)`` the largest eigenvalue of the Hermitian ``K G + G* K`` at each ω.
    """
    G = frequency_response(lp.A, lp.B2, lp.C2, omegas)
    if np.any(lp.D22):
        G = G + lp.D22
    K = lp.sector
    S = K @ G + np.conj(np.transpose(G, (0, 2, 1))) @ K
    return np.array([np.linalg.eigvalsh(s).max() for s in S])


def robust_condition(lp: LureLoop, omegas: ArrayLike, D: np.ndarray | None = None,
                     W: np.ndarray | None = None) -> np.ndarray:
    """Largest γ(ω) with ``N(ω) + γ² Gz* D Gz ≺ 0`` at each ω (0 where ``N(ω) ⊀ 0``): the twin
    of ``aw.core.lmi.conditions.robust_lmi`` with the multiplier (20).

    ``D`` (diagonal ≻ 0, m1 × m1) weights the norm bound (19) — the D-scaling of a diagonal
    Δ̃, ``D = S⁻¹`` of ``robust_lmi`` — and ``W`` (diagonal ≻ 0, m × m) the sector term (18),
    ``W = V⁻¹``; both default to I (the paper's unit weights):
    ``N = diag(−D, −2W) + E2ᵀ W K Gv + Gv* K W E2``, with ``Gz = C1 (sI − A)⁻¹ [B1, B2]
    + [D11, D12]`` and ``Gv = C2 (sI − A)⁻¹ [B1, B2] + [D21, D22]``. For constant weights
    this is exactly the frequency form of the LMI with those weights fixed.

    Parameters
    ----------
    lp : LureLoop
        The Lur'e loop with its uncertainty channel, numeric matrices.
    omegas : array_like
        Frequencies ω [rad/s].
    D : numpy.ndarray, optional
        (m1, m1) diagonal positive weight of the norm bound; ``None``: I.
    W : numpy.ndarray, optional
        (m, m) diagonal positive weight of the sector term; ``None``: I.

    Returns
    -------
    numpy.ndarray
        ``(len(omegas),)`` γ(ω) ≥ 0; ``inf`` where ``Gz(jω)`` vanishes (any γ holds there).
    """
    K = lp.sector
    m, m1 = K.shape[0], lp.C1.shape[0]
    Dm = np.eye(m1) if D is None else np.asarray(D, dtype=float)
    Wm = np.eye(m) if W is None else np.asarray(W, dtype=float)
    G = frequency_response(lp.A, np.hstack([lp.B1, lp.B2]), np.vstack([lp.C1, lp.C2]), omegas)
    Gz, Gv = G[:, :m1], G[:, m1:] + np.hstack([lp.D21, lp.D22])
    if lp.has_feedthrough:  # the direct term of z1 (the loop with L̃)
        Gz = Gz + np.hstack([np.asarray(M, dtype=float) for M in lp.direct()])
    base = scipy.linalg.block_diag(-Dm, -2.0 * Wm)
    E2 = np.hstack([np.zeros((m, m1)), np.eye(m)])
    KE2 = (K @ Wm @ E2).T if W is not None else (K @ E2).T  # (m1 + m) × m
    return gamma_per_frequency(Gz, Gv, base, KE2, None if D is None else Dm)


def gamma_per_frequency(Gz: np.ndarray, Gv: np.ndarray, base: np.ndarray, KE2: np.ndarray,
                        D: np.ndarray | None = None) -> np.ndarray:
    """The largest γ of (21) at each frequency, from the responses ``Gz`` (to z1) and ``Gv``
    (to the dead-zone input) of the inputs [w1; w2]: with ``N = base + KE2 Gv + (KE2 Gv)*``,
    0 where N is not negative definite, else ``1/√λmax(Gz* D Gz, −N)`` (``robust_condition``)."""
    out = np.empty(Gz.shape[0])
    for i in range(Gz.shape[0]):
        S = KE2 @ Gv[i]
        N = base + S + np.conj(S.T)
        N = (N + np.conj(N.T)) / 2
        if np.linalg.eigvalsh(N).max() >= 0:
            out[i] = 0.0
            continue
        GG = np.conj(Gz[i].T) @ Gz[i] if D is None else np.conj(Gz[i].T) @ D @ Gz[i]
        try:
            lam = scipy.linalg.eigh((GG + np.conj(GG.T)) / 2, -N, eigvals_only=True).max()
        except np.linalg.LinAlgError:
            # −N is positive definite only to its rounding (the Cholesky factorisation
            # fails): N ≺ 0 does not hold to working precision, so no γ > 0 here
            out[i] = 0.0
            continue
        out[i] = np.inf if lam <= 0 else 1.0 / np.sqrt(lam)
    return out


#: at most this many local extrema of the sampled function are refined
REFINE_PEAKS = 20


def sup_over_frequency(f: Callable[[np.ndarray], np.ndarray], grid: np.ndarray, *,
                       peaks: int = REFINE_PEAKS) -> FrequencyResult:
    """The supremum of ``f(ω)`` over the range of ``grid``: the one routine of the package.

    ``f`` is sampled on the grid; then each of the ``peaks`` largest local maxima of the
    samples (an end point counts where ``f`` rises towards it; a point of a plateau, equal to
    both neighbours, does not) is refined by a bounded scalar search
    (``scipy.optimize.minimize_scalar``) between its two neighbours, in the offset from the
    grid point (of log ω where the bracket is positive, of ω on a bracket from 0): Brent's
    tolerance, √eps times the variable, is then √eps times a grid step, not times log ω. A
    narrow peak between grid points is found as long as the grid point nearest to it is a
    local maximum of the samples: a lightly damped resonance of damping ratio 1e-4 is found
    to 1e-10 relative on a log grid of 100 points per decade, and a kink (the maximum of a
    non-smooth envelope) to about 1e-10 relative. ``nan`` samples are ignored.

    Parameters
    ----------
    f : callable
        ``f(omegas) -> values``, vectorised: a 1-D array of frequencies to an array of the
        same length (e.g. ``circle_condition`` or ``robust_condition`` with ``lp`` bound).
    grid : numpy.ndarray
        1-D increasing frequencies [rad/s], e.g. ``frequency_grid``.
    peaks : int, default ``REFINE_PEAKS``
        How many local maxima to refine.

    Returns
    -------
    FrequencyResult
        The largest value found and the frequency where it is attained (the refinement
        only improves on the best sample).

    Examples
    --------
    >>> r = sup_over_frequency(lambda w: 1.0 - (w - 2.0) ** 2, np.linspace(0.0, 5.0, 8))
    >>> round(r.value, 6), round(r.omega, 6)
    (1.0, 2.0)
    """
    return _extremum(f, grid, 1.0, peaks)


def inf_over_frequency(f: Callable[[np.ndarray], np.ndarray], grid: np.ndarray, *,
                       peaks: int = REFINE_PEAKS) -> FrequencyResult:
    """The infimum of ``f(ω)`` over the range of ``grid``: ``sup_over_frequency`` of ``−f``.

    Parameters
    ----------
    f : callable
        ``f(omegas) -> values``, vectorised.
    grid : numpy.ndarray
        1-D increasing frequencies [rad/s].
    peaks : int, default ``REFINE_PEAKS``
        How many local minima to refine.

    Returns
    -------
    FrequencyResult
        The least value found and where.

    Examples
    --------
    >>> r = inf_over_frequency(lambda w: (w - 3.0) ** 2, np.linspace(0.0, 5.0, 6))
    >>> round(r.value, 9), round(r.omega, 6)
    (0.0, 3.0)
    """
    return _extremum(f, grid, -1.0, peaks)


def _extremum(f: Callable[[np.ndarray], np.ndarray], grid: np.ndarray, sign: float,
              peaks: int) -> FrequencyResult:
    w = np.asarray(grid, dtype=float)
    s = sign * np.asarray(f(w), dtype=float)
    s = np.where(np.isnan(s), -np.inf, s)
    k = int(np.argmax(s))
    best, at = float(s[k]), float(w[k])
    if not np.isfinite(best) or w.size < 2:
        return FrequencyResult(sign * best, at, 0)
    left = np.r_[-np.inf, s[:-1]]
    right = np.r_[s[1:], -np.inf]
    local = (s >= left) & (s >= right) & ((s > left) | (s > right)) & np.isfinite(s)
    cand = np.flatnonzero(local)
    cand = cand[np.argsort(-s[cand], kind="stable")][:peaks]
    for i in cand:
        lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
        if not hi > lo:
            continue
        x0 = w[i]
        if lo > 0.0:                       # offset of log ω from the grid point
            def omega(u: float, x0: float = x0) -> float:
                return x0 * math.exp(u)
            a, b = math.log(lo / x0), math.log(hi / x0)
        else:                              # offset of ω, on the bracket [0, ω1]
            def omega(u: float, x0: float = x0) -> float:
                return x0 + u
            a, b = lo - x0, hi - x0
        res = scipy.optimize.minimize_scalar(
            lambda u: -sign * float(f(np.array([omega(u)]))[0]), bounds=(a, b),
            method="bounded", options={"xatol": 1e-13 * max(b - a, 1e-300), "maxiter": 200})
        value = -float(res.fun)
        if value > best:
            best, at = value, float(omega(float(res.x)))
    return FrequencyResult(sign * best, at, int(cand.size))


def circle_margin_frequency(lp: LureLoop, grid: np.ndarray | None = None) -> FrequencyResult:
    """``sup_ω λmax(K G + G* K) − 2``: the frequency-domain margin of the circle criterion
    (11) for the sector [0, K], negative iff it holds (e.g. for a known actuator in the
    loop, ``AWLoop.with_actuator``); ``omega`` the critical ω.

    Parameters
    ----------
    lp : LureLoop
        The Lur'e loop (A Hurwitz), numeric matrices.
    grid : numpy.ndarray, optional
        Frequencies [rad/s] to search; default ``frequency_grid(lp.A)``.

    Returns
    -------
    FrequencyResult
        ``value`` the margin (negative: the circle criterion holds), ``omega`` the critical
        frequency [rad/s].
    """
    grid = frequency_grid(lp.A) if grid is None else grid
    peak = sup_over_frequency(lambda w: circle_condition(lp, w), grid)
    return FrequencyResult(peak.value - 2.0, peak.omega)


def sector_margin_frequency(lp: LureLoop, grid: np.ndarray | None = None) -> FrequencyResult:
    """κ* = 2 / sup_ω λmax(K G + G* K): the largest sector [0, κ*K] certified by (11).

    ``value`` is κ* (``inf`` when the supremum is not positive); ``omega`` the critical ω.
    The circle test (11) for the sector [0, K] holds iff κ* > 1.

    Parameters
    ----------
    lp : LureLoop
        The Lur'e loop (A Hurwitz), numeric matrices, e.g. ``AWLoop.lure(L)``.
    grid : numpy.ndarray, optional
        Frequencies [rad/s] to search; default ``frequency_grid(lp.A)``.

    Returns
    -------
    FrequencyResult
        ``value`` κ* (``inf`` when the supremum is not positive), ``omega`` the critical
        frequency [rad/s].

    Examples
    --------
    >>> from aw.core.loop import assemble_loop
    >>> loop = assemble_loop(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
    ...                      ([[-2.0]], [[1.0]], [[1.0]], [[0.0]]))
    >>> sector_margin_frequency(loop.lure(None)).value > 1
    True
    """
    grid = frequency_grid(lp.A) if grid is None else grid
    peak = sup_over_frequency(lambda w: circle_condition(lp, w), grid)
    kappa = np.inf if peak.value <= 0 else 2.0 / peak.value
    return FrequencyResult(kappa, peak.omega)


def allowable_uncertainty_frequency(lp: LureLoop, grid: np.ndarray | None = None,
                                    D: np.ndarray | None = None, W: np.ndarray | None = None,
                                    ) -> FrequencyResult:
    """The largest ‖Δ̃_act‖∞ bound γ certified by the multiplier (20) (with the fixed weights
    ``D``, ``W`` of ``robust_condition``), from the KYP twin of (21); 0 when the condition
    fails even for γ → 0 (book appendix, :ref:`app-multiplier`).

    Parameters
    ----------
    lp : LureLoop
        The Lur'e loop with its uncertainty channel (A Hurwitz), numeric matrices, e.g.
        ``AWLoop.lure(L)``.
    grid : numpy.ndarray, optional
        Frequencies [rad/s] to search; default ``frequency_grid(lp.A)``.
    D : numpy.ndarray, optional
        (m1, m1) diagonal weight of the norm bound, ``D = S⁻¹``; ``None``: I.
    W : numpy.ndarray, optional
        (m, m) diagonal weight of the sector term, ``W = V⁻¹``; ``None``: I.

    Returns
    -------
    FrequencyResult
        ``value`` the γ (the infimum of γ(ω) over the grid, 0 when the condition fails),
        ``omega`` the frequency [rad/s] where it is attained.
    """
    grid = frequency_grid(lp.A) if grid is None else grid
    return inf_over_frequency(lambda w: robust_condition(lp, w, D, W), grid)
