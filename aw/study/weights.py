"""Frequency weights W(s) = diag(W_i) that cover actuator deviations, for the description
``Δ_act = I + δ W``, ‖δ‖∞ < k (``aw.core.loop.LureLoop.with_weight``).

A weight covers an actuator channel Δ_i when ``|Δ̃_i(jω)| ≤ |W_i(jω)|`` for every ω, with
Δ̃ = Δ_act − I the deviation of eq. (15); the actuator then lies in the weighted class at
every ``k > max_ω |Δ̃_i(jω)|/|W_i(jω)|`` (δ_i = Δ̃_i/W_i). For the second-order low-passes
of eq. (31), ``|Δ̃(jω)|`` is eq. app-eq-deviation of the book appendix
(:ref:`app-bench-assumptions`): zero at DC, a peak ``lowpass_deviation_peak(ζ)`` > 1
independent of ω_n, and 1 at high frequency.

* ``lowpass_family_envelope`` — the sup of |Δ̃(jω)| over a family of second-order
  low-passes ω_n ≥ ω_min, ζ_min ≤ ζ ≤ ζ_max, in closed form.
* ``fit_weight``, ``fit_family_weight``, ``fit_actuator_weight`` — a low-order stable,
  minimum-phase high-pass W with a zero at s = 0 that covers a target as tightly as the
  order allows.
* ``cover_check`` — the worst ratio deviation/|W| on a dense grid, its largest local maxima
  refined by the package's one ``sup_over_frequency`` (peaks between grid points are found);
  ``actuator_cover`` and ``family_cover`` add rigorous bounds on the two tails beyond the
  grid, so their verdict holds for all ω; ``covers`` — "is this actuator covered at k?".
* ``bench_families`` — the family bounds of the bench's parameter file.

Why ζ ≤ ζ_max. For a fixed ω below ω_n/√2 the deviation of a low-pass *grows* with ζ
(see ``lowpass_family_envelope``), and tends to 1 as ζ → ∞: an overdamped low-pass has a
real pole near ω_n/(2ζ), so ω_n ≥ ω_min alone bounds no bandwidth. With ζ unbounded the
envelope is 1 at every ω > 0 and no weight with W(0) = 0 covers it; ζ_max is what makes the
family's actuators fast.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike

from aw.bench.parameters import entry
from aw.bench.uncertainty import lowpass_deviation_peak
from aw.core.channels import Channel, Channels
from aw.core.frequency import sup_over_frequency
from aw.errors import AWInputError

__all__ = [
    "BENCH_FAMILY_KEYS",
    "CoverCheck",
    "FittedWeight",
    "LowpassFamily",
    "actuator_cover",
    "bench_families",
    "cover_check",
    "covers",
    "family_cover",
    "family_weight",
    "fit_actuator_weight",
    "fit_family_weight",
    "fit_weight",
    "lowpass_family_envelope",
]

#: the parameter-file keys of the bench's actuator families, per input channel (α, T_D).
BENCH_FAMILY_KEYS: tuple[tuple[str, str, str], ...] = (
    ("family_wn_min_alpha", "family_zeta_min_alpha", "family_zeta_max_alpha"),
    ("family_wn_min_TD", "family_zeta_min_TD", "family_zeta_max_TD"),
)

#: relative width, in decades either side of the corner frequencies, of the grids.
_DECADES = 6.0


# ----------------------------------------------------------------------------- the family


def _f(u: np.ndarray, a: float) -> np.ndarray:
    """|Δ̃|² = (u² + a u)/((u − 1)² + a u) of a low-pass, u = (ω/ω_n)², a = 4ζ²
    (eq. app-eq-deviation)."""
    return (u * u + a * u) / ((u - 1.0) ** 2 + a * u)


def lowpass_family_envelope(omega: ArrayLike, wn_min: float, zeta_min: float,
                            zeta_max: float = 1.0) -> np.ndarray:
    """``sup |Δ̃(jω)|`` over the second-order low-passes ``H = ω_n²/(s² + 2ζω_n s + ω_n²)``
    with ``ω_n ≥ wn_min`` and ``zeta_min ≤ ζ ≤ zeta_max`` (Δ̃ = H − 1, eq. 15).

    Derivation (book appendix, :ref:`app-bench-assumptions`, eq. app-eq-deviation). With
    ``u = (ω/ω_n)²`` and ``a = 4ζ²``, ``|Δ̃|² = f(u, a) = (u² + a u)/((u − 1)² + a u)``.

    * ``∂f/∂a = u (1 − 2u)/den²``: below ``u = 1/2`` the deviation grows with ζ, above it
      falls; at ``u = 1/2`` (ω = ω_n/√2) ``f = 1`` for every ζ.
    * ``∂f/∂u ∝ a + 2u − 2u²``: f rises up to ``u*(a) = (1 + √(1 + 2a))/2`` and falls to 1
      after; the peak ``f(u*, a)`` is ``lowpass_deviation_peak(ζ)²``, decreasing in ζ, and
      ``u*(a) ≥ 1``.

    For a fixed ω, ``ω_n ≥ wn_min`` means ``u ∈ (0, U]`` with ``U = (ω/wn_min)²``. Hence

    * ``U ≤ 1/2``: u ≤ U < u*(a) for every a, so u = U (ω_n = wn_min), and a = a_max:
      envelope² = f(U, 4 zeta_max²);
    * ``1/2 < U < u*(a_min)``: again u = U, now a = a_min: envelope² = f(U, 4 zeta_min²);
    * ``U ≥ u*(a_min)``: the peak of ζ_min is reachable (ω_n = ω/√u*), and no member
      exceeds it: envelope = ``lowpass_deviation_peak(zeta_min)``.

    The envelope is continuous (1 at ω = wn_min/√2) and non-decreasing; it is attained by
    a family member at every ω. ``zeta_max = inf`` is allowed here (the envelope is then 1
    below wn_min/√2, a supremum not attained).

    Parameters
    ----------
    omega : frequencies [rad/s], ≥ 0.
    wn_min : ω_min [rad/s], > 0.
    zeta_min, zeta_max : the damping bounds, 0 < zeta_min ≤ zeta_max (default 1: at most
        critically damped).

    Returns
    -------
    numpy.ndarray
        The envelope at each ω (same shape as ``omega``).
    """
    LowpassFamily(wn_min, zeta_min, zeta_max)  # validates
    w = np.asarray(omega, dtype=float)
    U = (w / wn_min) ** 2
    amin = 4.0 * zeta_min ** 2
    ustar = (1.0 + math.sqrt(1.0 + 2.0 * amin)) / 2.0
    peak = lowpass_deviation_peak(zeta_min)
    with np.errstate(invalid="ignore", over="ignore"):
        low = np.ones_like(U) if math.isinf(zeta_max) else _f(U, 4.0 * zeta_max ** 2)
        low = np.where(U == 0.0, 0.0, low)
        mid = _f(U, amin)
    env2 = np.where(U <= 0.5, low, np.where(U < ustar, mid, peak * peak))
    return np.sqrt(env2)


@dataclass(frozen=True)
class LowpassFamily:
    """Second-order low-passes ``ω_n²/(s² + 2ζω_n s + ω_n²)`` with ``ω_n ≥ wn_min`` and
    ``zeta_min ≤ ζ ≤ zeta_max`` — a class of actuators Δ_act for one input channel.

    Attributes
    ----------
    wn_min : ω_min [rad/s].
    zeta_min, zeta_max : the damping range.
    """

    wn_min: float
    zeta_min: float
    zeta_max: float = 1.0

    def __post_init__(self) -> None:
        for name in ("wn_min", "zeta_min", "zeta_max"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v) \
                    or not v > 0:
                raise AWInputError(f"low-pass family: {name} must be a number > 0, got {v!r}")
        if math.isinf(self.wn_min) or math.isinf(self.zeta_min):
            raise AWInputError("low-pass family: wn_min and zeta_min must be finite")
        if self.zeta_min > self.zeta_max:
            raise AWInputError(f"low-pass family: zeta_min = {self.zeta_min} exceeds "
                               f"zeta_max = {self.zeta_max}")

    def envelope(self, omega: ArrayLike) -> np.ndarray:
        """``lowpass_family_envelope(omega, …)`` of this family."""
        return lowpass_family_envelope(omega, self.wn_min, self.zeta_min, self.zeta_max)

    @property
    def peak(self) -> float:
        """``sup_ω`` of the envelope: ``lowpass_deviation_peak(zeta_min)``."""
        return lowpass_deviation_peak(self.zeta_min)

    def contains(self, wn: float, zeta: float) -> bool:
        """Whether the low-pass (ω_n, ζ) is a member."""
        return bool(wn >= self.wn_min and self.zeta_min <= zeta <= self.zeta_max)

    def member(self, wn: float, zeta: float) -> Channel:
        """The (num, den) of the low-pass (ω_n, ζ) (need not be a member)."""
        return (wn * wn,), (1.0, 2.0 * zeta * wn, wn * wn)


def bench_families(raw: dict) -> tuple[LowpassFamily, ...]:
    """The bench's actuator families, per input channel (pedal α, dynamometer T_D), from
    the ``uncertainty`` section of a parameter dict (``Bench.raw``; keys
    ``BENCH_FAMILY_KEYS``).

    Parameters
    ----------
    raw : dict
        A parameter dict (``aw.bench.Bench.raw``).

    Returns
    -------
    tuple of LowpassFamily
        (pedal, dynamometer).

    Raises
    ------
    AWInputError
        An entry is missing or not a number > 0, or ζ_min > ζ_max.
    """
    out = []
    for keys in BENCH_FAMILY_KEYS:
        vals = []
        for key in keys:
            v = entry(raw, "uncertainty", key)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
                    or not v > 0:
                raise AWInputError(f"bench parameters: 'uncertainty.{key}' must be a finite "
                                   f"number > 0, got {v!r}")
            vals.append(float(v))
        out.append(LowpassFamily(*vals))
    return tuple(out)


# ----------------------------------------------------------------------------- cover checks


@dataclass(frozen=True)
class CoverCheck:
    """The worst ratio ``deviation(ω)/|W(jω)|`` and where it occurs.

    Attributes
    ----------
    worst : the largest ratio found (≤ 1: covered; ``inf``: unbounded, e.g. W(0) = 0 while
        Δ̃(0) ≠ 0).
    omega : where [rad/s]; for a tail bound the grid end beyond which it holds (0 or inf
        when the ratio is unbounded there).
    peaks : the number of local maxima refined by the scalar search.
    omega_range : the grid's range.
    tail : ``"grid"`` when the worst is on the grid, ``"low"``/``"high"`` when it is the
        bound on a tail beyond it.
    """

    worst: float
    omega: float
    peaks: int
    omega_range: tuple[float, float]
    tail: str = "grid"

    @property
    def covered(self) -> bool:
        """``worst ≤ 1``: the deviation is below |W| everywhere checked."""
        return bool(self.worst <= 1.0)


def _weight_magnitude(weight: Channel | Channels | Callable) -> Callable[[np.ndarray],
                                                                          np.ndarray]:
    if callable(weight):
        return lambda w: np.abs(np.asarray(weight(w), dtype=complex))
    if isinstance(weight, Channels):
        if weight.m != 1:
            raise AWInputError(f"cover_check takes one weight channel, got {weight.m}")
        return lambda w: weight.magnitude(w)[:, 0]
    ch = Channels((weight,))
    return lambda w: ch.magnitude(w)[:, 0]


def cover_check(weight: Channel | Channels | Callable, deviation: Callable,
                omega_range: tuple[float, float], *, points: int = 4000) -> CoverCheck:
    """The worst ratio ``deviation(ω)/|W(jω)|`` over ``omega_range``, peaks included.

    ``aw.core.frequency.sup_over_frequency`` of the ratio on a log-spaced grid of
    ``points`` frequencies: its largest local maxima (and an end point where the ratio rises
    towards it) are refined by a bounded scalar search between their neighbours, so a narrow
    peak that falls between grid points is found as long as the grid point nearest to it is
    a local maximum of the sampled ratio, and the kink of a non-smooth envelope to about
    1e-10 relative.

    Parameters
    ----------
    weight : one channel of W: a (num, den) pair, a one-channel ``Channels``, or a callable
        ω ↦ W(jω) (or |W(jω)|).
    deviation : a vectorised callable ω ↦ |Δ̃(jω)| (e.g. an actuator's ``deviation`` or a
        family envelope; book appendix, :ref:`app-bench-assumptions`).
    omega_range : (ω_lo, ω_hi), 0 < ω_lo < ω_hi [rad/s]. Nothing outside is checked (see
        ``actuator_cover``/``family_cover`` for the tails).
    points : grid size.

    Returns
    -------
    CoverCheck
    """
    lo, hi = (float(v) for v in omega_range)
    if not (0.0 < lo < hi < math.inf):
        raise AWInputError(f"cover_check: omega_range must be 0 < lo < hi < inf, got "
                           f"{omega_range}")
    if points < 3:
        raise AWInputError("cover_check: at least 3 grid points are needed")
    wmag = _weight_magnitude(weight)

    def ratio(w: np.ndarray) -> np.ndarray:
        d = np.abs(np.asarray(deviation(w), dtype=float)).reshape(-1)
        m = np.asarray(wmag(w), dtype=float).reshape(-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(d == 0.0, 0.0, d / m)
        return np.where(np.isnan(r), np.inf, r)

    grid = np.geomspace(lo, hi, points)
    peak = sup_over_frequency(ratio, grid)
    if not np.isfinite(peak.value):
        return CoverCheck(math.inf, peak.omega, 0, (lo, hi))
    return CoverCheck(peak.value, peak.omega, peak.refined, (lo, hi))


def _poly_factors(p: np.ndarray) -> tuple[float, int, np.ndarray]:
    """Leading coefficient, multiplicity of the root s = 0, and the non-zero roots."""
    p = np.trim_zeros(np.asarray(p, dtype=float), "f")
    if p.size == 0:
        return 0.0, 0, np.zeros(0)
    nz = p.size - np.trim_zeros(p, "b").size
    core = p[: p.size - nz]
    roots = np.roots(core) if core.size > 1 else np.zeros(0, dtype=complex)
    return float(p[0]), nz, roots


def _tail_bounds(P: np.ndarray, Q: np.ndarray, lo: float, hi: float,
                 ) -> tuple[float, float]:
    """Upper bounds of ``|P(jω)/Q(jω)|`` on (0, lo] and on [hi, ∞) for polynomials P, Q.

    Each root factor is bounded by ``|jω − ρ| ∈ |ρ|·[1 − ω/|ρ|, 1 + ω/|ρ|]`` below ``lo``
    and ``ω·[1 − |ρ|/ω, 1 + |ρ|/ω]`` above ``hi``; the remaining power of ω is monotone.
    Requires ``lo`` below and ``hi`` above every non-zero root magnitude (else inf).
    """
    pl, pz, pr = _poly_factors(P)
    ql, qz, qr = _poly_factors(Q)
    if pl == 0.0:
        return 0.0, 0.0
    if ql == 0.0:
        return math.inf, math.inf
    mags_p, mags_q = np.abs(pr), np.abs(qr)
    allm = np.concatenate([mags_p, mags_q])
    # low tail: |P/Q| ≤ |pl/ql| ω^(pz−qz) Π|ρ|(1+ε) / Π|σ|(1−ε), ε = lo/|root|
    if allm.size and lo >= allm.min():
        low = math.inf
    else:
        up = np.prod(mags_p * (1.0 + lo / mags_p)) if mags_p.size else 1.0
        dn = np.prod(mags_q * (1.0 - lo / mags_q)) if mags_q.size else 1.0
        q = pz - qz
        low = math.inf if q < 0 else abs(pl / ql) * up / dn * lo ** q
    # high tail: |P/Q| ≤ |pl/ql| ω^(deg P − deg Q) Π(1+|ρ|/ω) / Π(1−|σ|/ω)
    if allm.size and hi <= allm.max():
        high = math.inf
    else:
        up = np.prod(1.0 + mags_p / hi) if mags_p.size else 1.0
        dn = np.prod(1.0 - mags_q / hi) if mags_q.size else 1.0
        q = (pz + pr.size) - (qz + qr.size)
        high = math.inf if q > 0 else abs(pl / ql) * up / dn * hi ** q
    return float(low), float(high)


def _corner_range(*polys: Sequence[float]) -> tuple[float, float]:
    mags = []
    for p in polys:
        _, _, roots = _poly_factors(np.asarray(p, dtype=float))
        mags.extend(np.abs(roots).tolist())
    mags = [m for m in mags if m > 0]
    if not mags:
        return 10.0 ** -_DECADES, 10.0 ** _DECADES
    return min(mags) * 10.0 ** -_DECADES, max(mags) * 10.0 ** _DECADES


def _with_tails(grid: CoverCheck, low: float, high: float) -> CoverCheck:
    lo, hi = grid.omega_range
    out = grid
    if low > out.worst:
        out = CoverCheck(low, 0.0 if math.isinf(low) else lo, grid.peaks, grid.omega_range,
                         "low")
    if high > out.worst:
        out = CoverCheck(high, math.inf if math.isinf(high) else hi, grid.peaks,
                         grid.omega_range, "high")
    return out


def _check_weight_channel(weight: Channel, what: str = "weight") -> None:
    """A weight must be minimum phase up to zeros at s = 0 (δ = Δ̃/W must be stable)."""
    _, _, roots = _poly_factors(np.asarray(weight[0], dtype=float))
    if np.any(roots.real >= 0):
        bad = roots[roots.real >= 0]
        raise AWInputError(f"{what} has zero(s) with Re ≥ 0 other than s = 0: "
                           f"{', '.join(f'{z:.4g}' for z in bad)}; δ = Δ̃/W would be "
                           "unstable (a weight must be minimum phase)")


def actuator_cover(actuator: Channel | Channels, weight: Channel | Channels, *,
                   points: int = 4000) -> CoverCheck:
    """``max_ω |Δ̃(jω)|/|W(jω)|`` over all ω > 0 for one actuator channel Δ (Δ̃ = Δ − 1,
    eq. 15) and one weight channel W: ``cover_check`` from 10⁻⁶ × the smallest to 10⁶ ×
    the largest non-zero pole/zero magnitude, plus the rigorous bounds on the two tails
    (``_tail_bounds`` on ``(num − den)·den_W / (den·num_W)``).

    This is ``‖δ‖∞`` of ``δ = Δ̃/W``: the actuator lies in ``{I + δW : ‖δ‖∞ < k}`` iff the
    result is < k (δ must also be stable: W minimum phase, which is checked, and
    ``worst = inf`` when W vanishes at a frequency where Δ̃ does not, e.g. W(0) = 0 and a
    DC gain ≠ 1).

    Raises
    ------
    AWInputError
        W has a zero with Re ≥ 0 other than s = 0.
    """
    act = actuator.channels[0] if isinstance(actuator, Channels) else actuator
    wch = weight.channels[0] if isinstance(weight, Channels) else weight
    act_c = Channels((act,))
    wch = Channels((wch,)).channels[0]
    _check_weight_channel(wch)
    num, den = (np.asarray(v, dtype=float) for v in act_c.channels[0])
    dev = np.polysub(num, den)
    P = np.polymul(dev, np.asarray(wch[1], dtype=float))
    Q = np.polymul(den, np.asarray(wch[0], dtype=float))
    lo, hi = _corner_range(dev, den, *wch)
    grid = cover_check(wch, lambda w: act_c.deviation(w)[:, 0], (lo, hi), points=points)
    return _with_tails(grid, *_tail_bounds(P, Q, lo, hi))


def family_cover(family: LowpassFamily, weight: Channel | Channels, *,
                 points: int = 4000) -> CoverCheck:
    """``max_ω envelope(ω)/|W(jω)|`` over all ω > 0 (``lowpass_family_envelope``): ≤ 1
    means W covers every member of the family.

    The grid runs from 10⁻⁶ to 10⁶ × the corners (ω_min and the weight's poles/zeros); on
    the tails the envelope is rational — the deviation of the low-pass (ω_min, ζ_max) below
    ω_min/√2, the constant ``lowpass_deviation_peak(ζ_min)`` above ω_min √u* — so the
    tails are bounded rigorously as in ``actuator_cover``.
    """
    if math.isinf(family.zeta_max):
        return CoverCheck(math.inf, 0.0, 0, (0.0, 0.0), "low")
    wch = weight.channels[0] if isinstance(weight, Channels) else weight
    wch = Channels((wch,)).channels[0]
    _check_weight_channel(wch)
    slow_num, slow_den = (np.asarray(v) for v in family.member(family.wn_min, family.zeta_max))
    lo, hi = _corner_range((1.0, family.wn_min), *wch)
    lo = min(lo, family.wn_min / math.sqrt(2.0) * 10.0 ** -_DECADES)
    grid = cover_check(wch, family.envelope, (lo, hi), points=points)
    wn, wd = (np.asarray(v, dtype=float) for v in wch)
    low, _ = _tail_bounds(np.polymul(np.polysub(slow_num, slow_den), wd),
                          np.polymul(slow_den, wn), lo, hi)
    _, high = _tail_bounds(family.peak * wd, wn, lo, hi)
    return _with_tails(grid, low, high)


def covers(actuator: Channels, weight: Channels, k: float) -> bool:
    """Is the actuator Δ_act in the certified class ``{I + δ W : ‖δ‖∞ < k}``?

    True iff ``max_ω |Δ̃_i(jω)|/|W_i(jω)| < k`` for every channel i (``actuator_cover``,
    all ω; strict, since the certified set is open). A weight zero with Re ≥ 0 (other than
    s = 0) or a wrong channel count raises ``AWInputError``.
    """
    if actuator.m != weight.m:
        raise AWInputError(f"the actuator has {actuator.m} channel(s), the weight {weight.m}")
    return all(actuator_cover(actuator.channel(i), weight.channel(i)).worst < k
               for i in range(actuator.m))


# ----------------------------------------------------------------------------- fitting


@dataclass(frozen=True)
class FittedWeight:
    """One channel of a fitted weight W(s) and its cover.

    Attributes
    ----------
    num, den : coefficients, highest power first (order 1: ``k s/(s + b)``; order 2:
        ``s (c1 s + c0)/(s² + d1 s + d0)``, all coefficients > 0).
    cover : the final check (worst ratio target/|W| ≤ 1 after scaling).
    overshoot : ``max |W|/target`` on the fitting grid (≥ 1; 1 is a perfect fit): how much
        larger than needed the weight is, at its worst.
    order : the weight's order.
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    cover: CoverCheck
    overshoot: float
    order: int

    @property
    def channel(self) -> Channel:
        """``(num, den)``."""
        return self.num, self.den

    def as_json(self) -> dict:
        """``{"num": [...], "den": [...]}``."""
        return {"num": list(self.num), "den": list(self.den)}


def _shape(theta: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit-high-frequency-gain weight of the log-parameters θ."""
    e = np.exp(theta)
    if order == 1:
        return np.array([1.0, 0.0]), np.array([1.0, e[0]])
    return np.array([1.0, e[0], 0.0]), np.array([1.0, e[1], e[2]])


def _initial(wc: float, order: int) -> list[np.ndarray]:
    if order == 1:
        return [np.log([wc * f]) for f in (0.3, 1.0, 3.0)]
    starts = []
    for fz in (0.3, 1.0, 3.0):
        for fp, zp in ((1.0, 0.7), (0.5, 0.4), (2.0, 1.0)):
            wp = wc * fp
            starts.append(np.log([wc * fz, 2.0 * zp * wp, wp * wp]))
    return starts


def fit_weight(target: Callable | tuple[ArrayLike, ArrayLike], order: int = 2, *,
               omega_range: tuple[float, float] | None = None, points: int = 400,
               check: Callable[[Channel], CoverCheck] | None = None,
               check_points: int = 20000) -> FittedWeight:
    """A low-order stable weight W with a zero at s = 0 such that ``|W(jω)| ≥ target(ω)``,
    as tight as the order allows.

    The shape is ``s/(s + b)`` (order 1) or ``s (s + c)/(s² + d1 s + d0)`` (order 2; a
    general second-order high-pass with a zero at 0, real or complex poles), parameters in
    logarithms (so every coefficient stays > 0: W stable and minimum phase). The shape
    minimises the spread ``max − min`` of ``log|W(jω)| − log target(ω)`` on a log grid
    (a Chebyshev fit in log magnitude; Nelder–Mead from several starts); the gain then
    puts the minimum of the ratio |W|/target at 1 (the cover on the grid), and a dense
    check (``check``, default ``cover_check`` with ``check_points``) scales W up by the
    worst ratio it finds, if above 1. ``cover`` is that check of the final W.

    Parameters
    ----------
    target : a vectorised callable ω ↦ target (an envelope or an actuator's |Δ̃|), or
        samples ``(omega, values)`` (log-log interpolated; checked only within the samples).
    order : 1 or 2.
    omega_range : the grid's range; default the samples' range, or required for a callable.
    points : fitting grid size.
    check : the final check of a candidate (num, den); default ``cover_check``.
    check_points : grid size of the default check.

    Returns
    -------
    FittedWeight
    """
    if order not in (1, 2):
        raise AWInputError(f"fit_weight: order must be 1 or 2, got {order!r}")
    if callable(target):
        fn = target
        if omega_range is None:
            raise AWInputError("fit_weight: omega_range is needed with a callable target")
    else:
        ws, vs = (np.asarray(v, dtype=float).reshape(-1) for v in target)
        if ws.size < 2 or ws.size != vs.size or np.any(ws <= 0) or np.any(np.diff(ws) <= 0) \
                or np.any(vs < 0) or not np.all(np.isfinite(vs)):
            raise AWInputError("fit_weight: samples must be increasing ω > 0 with finite "
                               "values ≥ 0 of the same length")
        lw, lv = np.log(ws), np.log(np.maximum(vs, 1e-300))

        def fn(w: ArrayLike) -> np.ndarray:
            return np.exp(np.interp(np.log(np.asarray(w, dtype=float)), lw, lv))

        omega_range = omega_range or (float(ws[0]), float(ws[-1]))
    lo, hi = (float(v) for v in omega_range)
    w = np.geomspace(lo, hi, points)
    t = np.asarray(fn(w), dtype=float)
    active = t > 1e-12 * t.max()
    if not np.any(active):
        raise AWInputError("fit_weight: the target is zero on the whole grid")
    lt = np.log(t[active])
    wa = w[active]
    s = 1j * wa

    def logratio(theta: np.ndarray) -> np.ndarray:
        n, d = _shape(theta, order)
        return np.log(np.abs(np.polyval(n, s) / np.polyval(d, s))) - lt

    def spread(theta: np.ndarray) -> float:
        lr = logratio(theta)
        return float(lr.max() - lr.min()) if np.all(np.isfinite(lr)) else math.inf

    half = wa[np.argmax(t[active] >= 0.5 * t[active].max())]
    best = None
    for x0 in _initial(float(half), order):
        res = scipy.optimize.minimize(spread, x0, method="Nelder-Mead",
                                      options={"xatol": 1e-9, "fatol": 1e-12,
                                               "maxiter": 4000 * len(x0)})
        if best is None or res.fun < best.fun:
            best = res
    n, d = _shape(best.x, order)
    gain = math.exp(-float(logratio(best.x).min()))
    num = n * gain
    if check is None:
        def check(ch: Channel) -> CoverCheck:
            return cover_check(ch, fn, (lo, hi), points=check_points)
    result = check((tuple(num), tuple(d)))
    if result.worst > 1.0:
        num = num * result.worst * (1.0 + 1e-12)
        result = check((tuple(num), tuple(d)))
    num_t, den_t = tuple(float(v) for v in num), tuple(float(v) for v in d)
    over = float(np.max(np.abs(np.polyval(num, 1j * wa) / np.polyval(d, 1j * wa))
                        / t[active]))
    return FittedWeight(num_t, den_t, result, over, order)


def fit_family_weight(wn_min: float, zeta_min: float, zeta_max: float = 1.0, *,
                      order: int = 2) -> FittedWeight:
    """The weight of ``fit_weight`` for the family envelope ``lowpass_family_envelope``
    (second-order low-passes ω_n ≥ wn_min, zeta_min ≤ ζ ≤ zeta_max), its cover checked over
    all ω by ``family_cover``.

    Raises
    ------
    AWInputError
        ``zeta_max`` infinite: the envelope is then 1 down to DC and no weight with
        W(0) = 0 covers it (see the module docstring).
    """
    fam = LowpassFamily(wn_min, zeta_min, zeta_max)
    if math.isinf(fam.zeta_max):
        raise AWInputError("fit_family_weight: with zeta_max = inf the envelope is 1 at every "
                           "ω > 0 (an overdamped low-pass can be arbitrarily slow); no weight "
                           "with W(0) = 0 covers it: bound zeta_max")
    span = 10.0 ** 3
    return fit_weight(fam.envelope, order, omega_range=(wn_min / span, wn_min * span),
                      check=lambda ch: family_cover(fam, ch))


def fit_actuator_weight(actuator: Channel | Channels, *, order: int = 2) -> FittedWeight:
    """The weight of ``fit_weight`` for one actuator channel's |Δ̃(jω)| = |Δ(jω) − 1|
    (eq. 15), its cover checked over all ω by ``actuator_cover``. The actuator needs unit
    DC gain (Δ̃(0) = 0), else no weight with a zero at s = 0 covers it.

    For a second-order low-pass the order-2 shape contains |Δ̃| itself
    (``s (s + 2ζω_n)/(s² + 2ζω_n s + ω_n²)``), so the fit is tight up to the optimiser.
    """
    ch = Channels(((actuator.channels[0] if isinstance(actuator, Channels) else actuator),))
    num, den = ch.channels[0]
    if num[-1] != den[-1]:
        raise AWInputError(f"fit_actuator_weight: the actuator's DC gain is "
                           f"{num[-1] / den[-1]:.6g} ≠ 1, so Δ̃(0) ≠ 0 and no weight with a "
                           "zero at s = 0 covers it")
    lo, hi = _corner_range(num, den)
    return fit_weight(lambda w: ch.deviation(w)[:, 0], order, omega_range=(lo * 10, hi / 10),
                      check=lambda c: actuator_cover(ch, c))


def family_weight(families: Sequence[LowpassFamily], *, order: int = 2) -> Channels:
    """The diagonal weight W = diag(W_i) covering one family per input channel
    (``fit_family_weight`` per channel), e.g. ``family_weight(bench_families(bench.raw))``.
    """
    return Channels(tuple(fit_family_weight(f.wn_min, f.zeta_min, f.zeta_max,
                                            order=order).channel for f in families))
