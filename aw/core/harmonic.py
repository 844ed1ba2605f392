"""Harmonic balance of the dead-zone Lur'e loop: a targeted search for limit cycles through
the saturation (claim C3).

A certificate excludes limit cycles for every actuator of its set, so random actuators drawn
inside it cannot find one. The describing-function method looks for them directly. In the
Lur'e loop of ``LureLoop`` without uncertainty channel (``AWLoop.with_actuator``)::

    ẋ = A x + B2 w,   v = C2 x,   w = dz(v) = v − sat(v),

with the saturation's limits ``lower < 0 < upper`` (asymmetric around the operating point),
a periodic orbit is approximated by ``v_i(t) = b_i + a_i sin(ω t + φ_i)`` per channel. The
dead-zone's bias and first harmonic for that input (the dual-input describing function,
``dead_zone_harmonics``, exact in closed form) give ``w_i ≈ N0_i + N1_i a_i sin(ω t + φ_i)``,
and with ``G(s) = C2 (sI − A)⁻¹ B2`` the loop closes when::

    b = G(0) N0(a, b),     V = G(jω) diag(N1(a, b)) V,     V_i = a_i e^{jφ_i}, φ_1 = 0,

3m real equations in the 3m unknowns (ω, a, b, φ_2 … φ_m). ``harmonic_balance`` solves them
by Newton's method (``scipy.optimize.least_squares``) from starts spread over frequency and
amplitude and keeps the solutions that saturate some channel. A solution is a *prediction*:
the describing function neglects the higher harmonics, and a predicted orbit may be
unstable. ``confirm`` therefore simulates the Lur'e loop from the predicted orbit for many
periods and reports whether the oscillation persists with the saturation still switching.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.integrate
import scipy.optimize

from aw.core.loop import LureLoop
from aw.errors import AWInputError

__all__ = ["HarmonicSolution", "balance_residual", "confirm", "dead_zone_harmonics",
           "harmonic_balance", "limit_cycle_search", "lowpass_actuator", "worst_actuator"]


def _upper_part(a: float, b: float, c: float) -> tuple[float, float]:
    """∫ (v − c)⁺ dθ and ∫ (v − c)⁺ sin θ dθ over one period, v = b + a sin θ (a > 0)."""
    t1 = math.asin(min(max((c - b) / a, -1.0), 1.0))
    span = math.pi - 2.0 * t1
    return ((b - c) * span + 2.0 * a * math.cos(t1),
            (b - c) * 2.0 * math.cos(t1) + a * (span / 2.0 + math.sin(2.0 * t1) / 2.0))


def dead_zone_harmonics(a: float, b: float, lower: float, upper: float) -> tuple[float, float]:
    """Bias and first-harmonic gain of the dead-zone ``v − clip(v, lower, upper)`` for the
    input ``v = b + a sin θ`` (the dual-input describing function), in closed form.

    Parameters
    ----------
    a : float
        Amplitude, > 0.
    b : float
        Bias.
    lower, upper : float
        The saturation's limits, ``lower < upper``.

    Returns
    -------
    (N0, N1) : tuple of float
        ``N0`` the mean of the output, ``N1`` its first sine harmonic over ``a``.
    """
    if not (a > 0 and lower < upper):
        raise AWInputError("dead_zone_harmonics needs a > 0 and lower < upper")
    i_u, s_u = _upper_part(a, b, upper)
    i_l, s_l = _upper_part(a, -b, -lower)  # the lower part is the upper one of −v, shifted by π
    return (i_u - i_l) / (2.0 * math.pi), (s_u + s_l) / (math.pi * a)


@dataclass(frozen=True)
class HarmonicSolution:
    """A solution of the harmonic-balance equations (a predicted limit cycle).

    Attributes
    ----------
    omega : float
        Frequency [rad/s, in the loop's unit of time].
    amplitude, bias, phase : numpy.ndarray
        (m,) ``a_i``, ``b_i``, ``φ_i`` of ``v_i = b_i + a_i sin(ω t + φ_i)`` (φ_1 = 0).
    residual : float
        Relative residual of the equations at the solution.
    saturating : numpy.ndarray
        (m,) bool: the channel's input leaves [lower, upper] on the orbit.
    """

    omega: float
    amplitude: np.ndarray
    bias: np.ndarray
    phase: np.ndarray
    residual: float
    saturating: np.ndarray

    def initial_state(self, lp: LureLoop, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """The loop's state on the predicted orbit at t = 0 (its first harmonic and bias).

        ``x(0) = −A⁻¹ B2 N0 + Im((jωI − A)⁻¹ B2 diag(N1) V)`` with ``V_i = a_i e^{jφ_i}``:
        the bias and the first harmonic of the state driven by the describing-function
        approximation of the dead-zone output.

        Parameters
        ----------
        lp : LureLoop
            The loop the solution was found for (``harmonic_balance``).
        lower, upper : numpy.ndarray
            (m,) the saturation's limits, as given to ``harmonic_balance``.

        Returns
        -------
        numpy.ndarray
            (n,) real initial state, e.g. for ``confirm``.
        """
        n0, n1 = _harmonics(self.amplitude, self.bias, lower, upper)
        V = self.amplitude * np.exp(1j * self.phase)
        X = np.linalg.solve(1j * self.omega * np.eye(lp.n) - lp.A, lp.B2 @ (n1 * V))
        xb = -np.linalg.solve(lp.A, lp.B2 @ n0)
        return xb + X.imag  # v = b + Im(V e^{jωt}) = b + a sin(ωt + φ)


def _harmonics(a: np.ndarray, b: np.ndarray, lower: np.ndarray, upper: np.ndarray,
               ) -> tuple[np.ndarray, np.ndarray]:
    pairs = [dead_zone_harmonics(float(ai), float(bi), float(lo), float(hi))
             for ai, bi, lo, hi in zip(a, b, lower, upper, strict=True)]
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


def _response(A: np.ndarray, B: np.ndarray, C: np.ndarray):
    """ω ↦ C (jωI − A)⁻¹ B, by the eigenvectors of A where they are well conditioned
    (O(n m²) per frequency), else by a linear solve."""
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) < 1e8:
        CV, VB = C @ V, np.linalg.solve(V, B)
        return lambda w: (CV / (1j * w - lam)) @ VB
    eye = np.eye(A.shape[0])
    return lambda w: C @ np.linalg.solve(1j * w * eye - A, B)


def _check(lp: LureLoop, lower: np.ndarray, upper: np.ndarray) -> None:
    if lp.m1 != 0 or np.any(np.asarray(lp.D22, dtype=float) != 0):
        raise AWInputError("harmonic balance needs a Lur'e loop without uncertainty channel "
                           "and with D22 = 0 (AWLoop.with_actuator)")
    if not (np.all(lower < 0) and np.all(upper > 0)):
        raise AWInputError("the saturation's limits must contain 0: lower < 0 < upper")


def harmonic_balance(lp: LureLoop, lower: np.ndarray, upper: np.ndarray, *,
                     omegas: np.ndarray | None = None,
                     amplitudes: tuple[float, ...] = (1.5, 6.0),
                     tol: float = 1e-9) -> list[HarmonicSolution]:
    """Every limit cycle through the saturation that harmonic balance predicts.

    Parameters
    ----------
    lp : LureLoop
        ``ẋ = A x + B2 w``, ``v = C2 x``, ``w = dz(v)`` (no uncertainty channel, D22 = 0).
    lower, upper : numpy.ndarray
        (m,) the saturation's limits, ``lower < 0 < upper``.
    omegas : numpy.ndarray, optional
        Starting frequencies; default 24 points log-spaced over the span of |eig(A)|.
    amplitudes : tuple of float
        Starting amplitudes, as multiples of each channel's smaller limit.
    tol : float
        Largest relative residual of an accepted solution.

    Returns
    -------
    list of HarmonicSolution
        Distinct solutions (frequency and amplitudes to 1e-6 relative), each saturating at
        least one channel, sorted by frequency.
    """
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    _check(lp, lower, upper)
    found: list[HarmonicSolution] = []
    for res, w, a, b, phi, sat in _balance_points(lp, lower, upper, omegas, amplitudes):
        if res >= tol:
            continue
        if any(abs(s.omega - w) <= 1e-6 * w and np.allclose(s.amplitude, a, rtol=1e-6)
               for s in found):
            continue
        found.append(HarmonicSolution(w, a, b, phi, res, sat))
    return sorted(found, key=lambda s: s.omega)


def balance_residual(lp: LureLoop, lower: np.ndarray, upper: np.ndarray, *,
                     omegas: np.ndarray | None = None,
                     amplitudes: tuple[float, ...] = (1.5, 6.0)) -> float:
    """How close the loop comes to a harmonic balance through the saturation: the smallest
    relative residual of the equations that Newton's method reaches, over the starts of
    ``harmonic_balance``, among the points that saturate some channel.

    0 is a predicted limit cycle; without saturation the residual is 1 (the first-harmonic
    gain N1 is 0), so the value reads as a distance in [0, 1] the actuator search minimises.

    Parameters
    ----------
    lp, lower, upper, omegas, amplitudes : as for ``harmonic_balance``.

    Returns
    -------
    float
        The smallest residual (1.0 if no start ends saturating).
    """
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    _check(lp, lower, upper)
    return min((p[0] for p in _balance_points(lp, lower, upper, omegas, amplitudes)),
               default=1.0)


def _balance_points(lp: LureLoop, lower: np.ndarray, upper: np.ndarray,
                    omegas: np.ndarray | None, amplitudes: tuple[float, ...]):
    """Newton's method (least squares) from every start: yields ``(residual, ω, a, b, φ,
    saturating)`` of each finite end point that saturates some channel."""
    A, B, C = (np.asarray(M, dtype=float) for M in (lp.A, lp.B2, lp.C2))
    m = C.shape[0]
    G = _response(A, B, C)
    G0 = G(0.0).real
    if omegas is None:
        mags = np.abs(np.linalg.eigvals(A))
        omegas = np.logspace(np.log10(max(mags.min(), 1e-6) / 3), np.log10(mags.max() * 3), 24)
    scale = np.minimum(-lower, upper)

    def unpack(z):
        z = np.clip(z, -700.0, 700.0)  # exp stays finite; such a start fails the residual
        return (math.exp(z[0]), np.exp(z[1:1 + m]), z[1 + m:1 + 2 * m],
                np.concatenate([[0.0], z[1 + 2 * m:]]))

    def residual(z):
        w, a, b, phi = unpack(z)
        n0, n1 = _harmonics(a, b, lower, upper)
        V = a * np.exp(1j * phi)
        r1 = (V - G(w) @ (n1 * V)) / a.max()
        r0 = (b - G0 @ n0) / a.max()
        return np.concatenate([r1.real, r1.imag, r0])

    for w0 in omegas:
        for k in amplitudes:
            for phi0 in ([0.0] if m == 1 else [0.0, math.pi]):
                z0 = np.concatenate([[math.log(w0)], np.log(k * scale), np.zeros(m),
                                     np.full(m - 1, phi0)])
                try:
                    sol = scipy.optimize.least_squares(residual, z0, xtol=1e-14, ftol=1e-14,
                                                       gtol=1e-14, max_nfev=80)
                except (ValueError, np.linalg.LinAlgError, OverflowError):
                    continue
                if not np.all(np.isfinite(sol.x)):
                    continue
                w, a, b, phi = unpack(sol.x)
                sat = (b + a > upper) | (b - a < lower)
                if sat.any():
                    yield (float(np.linalg.norm(sol.fun)), w, a, b,
                           np.angle(np.exp(1j * phi)), sat)


def confirm(lp: LureLoop, lower: np.ndarray, upper: np.ndarray, sol: HarmonicSolution, *,
            periods: float = 60.0, tail: float = 10.0) -> dict:
    """Simulate the Lur'e loop from the predicted orbit and judge whether it persists.

    Parameters
    ----------
    lp, lower, upper : as for ``harmonic_balance``.
    sol : HarmonicSolution
    periods : float
        Length of the run in periods of the prediction.
    tail : float
        Periods at the end over which the orbit is judged.

    Returns
    -------
    dict
        ``persists`` (the tail's peak-to-peak of v is at least half the predicted 2a in the
        saturating channels and the saturation switches at least twice per period there),
        ``tail_p2p`` and ``predicted_p2p`` (m,), ``switches_per_period``, ``diverged``
        (non-finite), ``grew`` (the tail's peak-to-peak above ten times the prediction in a
        saturating channel: an unstable orbit, the edge of a region of attraction).
    """
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    _check(lp, lower, upper)
    A, B, C = (np.asarray(M, dtype=float) for M in (lp.A, lp.B2, lp.C2))
    T = 2.0 * math.pi / sol.omega

    def f(_t, x):
        v = C @ x
        return A @ x + B @ (v - np.clip(v, lower, upper))

    t_end = periods * T
    t_eval = np.linspace(t_end - tail * T, t_end, int(tail * 200) + 1)
    out = scipy.integrate.solve_ivp(f, (0.0, t_end), sol.initial_state(lp, lower, upper),
                                    method="LSODA", t_eval=t_eval, rtol=1e-8, atol=1e-10)
    if out.status != 0 or not np.all(np.isfinite(out.y)):
        return {"persists": False, "diverged": True, "grew": True, "tail_p2p": None,
                "predicted_p2p": (2 * sol.amplitude).tolist(), "switches_per_period": None}
    v = C @ out.y
    p2p = v.max(axis=1) - v.min(axis=1)
    active = (v > upper[:, None]) | (v < lower[:, None])
    switches = np.sum(active[:, 1:] != active[:, :-1], axis=1) / tail
    sat = sol.saturating
    grew = bool(np.any(p2p[sat] > 20.0 * sol.amplitude[sat]))
    persists = bool(not grew and np.all(p2p[sat] >= sol.amplitude[sat])
                    and np.all(switches[sat] >= 2))
    return {"persists": persists, "diverged": False, "grew": grew, "tail_p2p": p2p.tolist(),
            "predicted_p2p": (2 * sol.amplitude).tolist(),
            "switches_per_period": switches.tolist()}


def lowpass_actuator(wn: tuple[float, ...], zeta: tuple[float, ...]):
    """The diagonal actuator of second-order low-passes ``ω_n²/(s² + 2ζω_n s + ω_n²)``, one
    per channel (the shape of eq. (31) and of the bench's actuator families).

    Parameters
    ----------
    wn, zeta : tuple of float
        Natural frequencies [rad/s] and damping ratios, one per channel.

    Returns
    -------
    control.StateSpace
    """
    from aw.core.channels import Channels

    return Channels(tuple(((w * w,), (1.0, 2.0 * z * w, w * w))
                          for w, z in zip(wn, zeta, strict=True))).statespace()


def limit_cycle_search(loop, L: np.ndarray | None, actuators: dict) -> list[dict]:
    """Harmonic balance of the loop of Fig. 4 for each actuator, every prediction confirmed
    or refuted by ``confirm``.

    Parameters
    ----------
    loop : aw.core.loop.AWLoop
        The loop of eq. (9) with its saturation.
    L : numpy.ndarray or None
        The AW gain.
    actuators : dict
        Name → (m × m ``control.StateSpace``) of the actuators to try.

    Returns
    -------
    list of dict
        One row per actuator: ``actuator``, ``status`` (``"no prediction"``,
        ``"predicted, refuted"``, ``"confirmed"`` or ``"unsaturated loop unstable"``),
        ``predictions`` (frequency, amplitudes, bias, what ``confirm`` found).
    """
    from aw.errors import UnstablePlantError

    sat = loop.saturation
    rows = []
    for name, act in actuators.items():
        try:
            lp = loop.with_actuator(L, act)
        except UnstablePlantError:
            rows.append({"actuator": name, "status": "unsaturated loop unstable",
                         "predictions": []})
            continue
        with np.errstate(all="ignore"):
            sols = harmonic_balance(lp, sat.lower, sat.upper)
            preds = [{"omega": s.omega, "amplitude": s.amplitude.tolist(),
                      "bias": s.bias.tolist(), **confirm(lp, sat.lower, sat.upper, s)}
                     for s in sols]
        status = ("no prediction" if not preds else "confirmed"
                  if any(p["persists"] for p in preds) else "predicted, refuted")
        rows.append({"actuator": name, "status": status, "predictions": preds})
    return rows


#: the unsaturated loop with the actuator is unstable: not a limit cycle through the
#: saturation, so such an actuator is not what the search is after (its objective value)
UNSTABLE_RESIDUAL = 2.0


def worst_actuator(loop, L: np.ndarray | None,
                   box: tuple[tuple[float, float, float, float], ...], *,
                   max_evaluations: int = 80, omegas: int = 12) -> dict:
    """The actuator of a family that brings the loop of Fig. 4 closest to a limit cycle
    through the saturation: ``balance_residual`` minimised over the family by a bounded
    Powell search, then harmonic balance and ``confirm`` at the best actuator found.

    The family is one second-order low-pass per channel (``lowpass_actuator``) with
    ``ω_n`` in ``[wn_low, wn_high]`` (searched in its logarithm) and ``ζ`` in
    ``[zeta_low, zeta_high]``. The search starts from the box's centre and from the corner
    of the slowest, least damped actuators; a parameter whose range is one value is not
    searched (a box of one actuator is evaluated once).

    Parameters
    ----------
    loop : aw.core.loop.AWLoop
        The loop of eq. (9) with its saturation.
    L : numpy.ndarray or None
        The AW gain.
    box : tuple
        Per channel ``(wn_low, wn_high, zeta_low, zeta_high)``, ``0 < low <= high``.
    max_evaluations : int
        Evaluations of the residual per start.
    omegas : int
        Starting frequencies of each residual (log-spaced over the span of the loop's
        poles).

    Returns
    -------
    dict
        ``wn``, ``zeta`` (per channel), ``residual`` (the smallest found), ``evaluations``,
        ``status`` (as ``limit_cycle_search``) and ``predictions`` at that actuator.
    """
    from aw.errors import UnstablePlantError

    box = tuple(tuple(float(v) for v in b) for b in box)
    if len(box) != loop.m or any(len(b) != 4 or not (0 < b[0] <= b[1] and 0 < b[2] <= b[3])
                                 for b in box):
        raise AWInputError(f"worst_actuator: box needs one (wn_low, wn_high, zeta_low, "
                           f"zeta_high) with 0 < low <= high per channel ({loop.m})")
    sat = loop.saturation

    # only the coordinates whose range is not a point are searched (u in [0, 1] each)
    lows = [b[0] for b in box] + [b[2] for b in box]
    highs = [b[1] for b in box] + [b[3] for b in box]
    free = np.array([lo < hi for lo, hi in zip(lows, highs, strict=True)])

    def actuator(v):
        u = np.zeros(2 * loop.m)
        u[free] = np.clip(v, 0.0, 1.0)
        wn = tuple(math.exp(math.log(b[0]) + ui * math.log(b[1] / b[0]))
                   for b, ui in zip(box, u[:loop.m], strict=True))
        zeta = tuple(b[2] + ui * (b[3] - b[2]) for b, ui in zip(box, u[loop.m:], strict=True))
        return wn, zeta

    count = 0

    def objective(u):
        nonlocal count
        count += 1
        wn, zeta = actuator(u)
        try:
            lp = loop.with_actuator(L, lowpass_actuator(wn, zeta))
        except UnstablePlantError:
            return UNSTABLE_RESIDUAL
        mags = np.abs(np.linalg.eigvals(np.asarray(lp.A, dtype=float)))
        grid = np.logspace(np.log10(max(mags.min(), 1e-6) / 3), np.log10(mags.max() * 3),
                           omegas)
        with np.errstate(all="ignore"):
            return balance_residual(lp, sat.lower, sat.upper, omegas=grid)

    k = int(free.sum())
    best_u, best = np.zeros(k), math.inf
    if k == 0:  # the family is one actuator
        best = float(objective(best_u))
    for u0 in (np.full(k, 0.5), np.zeros(k)) if k else ():
        res = scipy.optimize.minimize(objective, u0, method="Powell",
                                      bounds=[(0.0, 1.0)] * k,
                                      options={"maxfev": max_evaluations, "xtol": 1e-3,
                                               "ftol": 1e-6})
        if res.fun < best:
            best_u, best = np.clip(res.x, 0.0, 1.0), float(res.fun)
    wn, zeta = actuator(best_u)
    row = limit_cycle_search(loop, L, {"worst": lowpass_actuator(wn, zeta)})[0]
    return {"wn": list(wn), "zeta": list(zeta), "residual": best, "evaluations": count,
            "status": row["status"], "predictions": row["predictions"]}
