"""Falsification of actuator certificates (issue 9, item 6): random actuators inside and outside
a certified set, simulated in closed loop with the saturation.

A certificate says "every actuator Δ_act of this set keeps the saturated loop stable". It is
falsified by one actuator inside the set with which the simulated loop sustains an
oscillation or diverges (:func:`aw.oscillation.sustained_oscillation`, the package's one
oscillation test). Actuators drawn outside the set show how conservative the certificate is.

Actuators
---------
:class:`Actuator` — diagonal, one SISO transfer function (num, den) per input channel
(coefficients highest power first), proper and stable, with the parameters it was drawn from.
``Actuator.statespace()`` is a diagonal ``control.StateSpace``: a second-order low-pass in the
(output, rate) states of ``aw.bench.uncertainty`` (eq. 31 reproduces
``Bench.actuator_uncertainty`` exactly), anything else in a balanced realisation.

Sets (a predicate on each channel, evaluated on a dense frequency grid refined at its peaks)
---------------------------------------------------------------------------------------------
* :class:`NormBall` ``(γ)`` — ``|Δ_i(jω) − 1| < γ`` for all ω and every channel: Table I's
  ``‖Δ_act − I‖∞ < γ`` (eq. 15) for a diagonal actuator, whose σ̄ is the largest channel's.
  For γ ≤ 1 it holds no strictly proper actuator (``Δ(j∞) = 0``).
* :class:`WeightedSet` ``(weights, k)`` — ``|Δ_i(jω) − 1| ≤ k |W_i(jω)|``: the weighted
  multiplicative class ``Δ_act = I + W δ``, ``‖δ‖∞ ≤ k``.
* :class:`KnownActuator` — the single actuator (e.g. eq. 31).
* :class:`LowpassFamily` — second-order low-passes with unit DC gain, ω_n and ζ in a box
  (a parametric family, e.g. "around eq. 31").

Samplers (seeded by a ``numpy.random.Generator``; every channel drawn independently)
-------------------------------------------------------------------------------------
* :class:`LowpassSampler` — ``ω_n²/(s² + 2ζω_n s + ω_n²)``, ω_n log-uniform, ζ uniform;
* :class:`LagDelaySampler` — that low-pass × a first-order lag ``1/(τs + 1)`` × a Padé
  approximation (``control.pade``) of a dead time of a few ms;
* :class:`ProperSampler` — ``1 + γρF(s)``, F a random stable first/second-order system with
  ‖F‖∞ = 1 exactly, ρ uniform: proper, not strictly proper, ``‖Δ_i − 1‖∞ = γρ`` — the only
  kind inside a norm ball with γ ≤ 1.

Cost on the bench (2 shared cores): one Fig.-8 simulation takes 0.7 s with eq. (31) (1000
rad/s, step 1 ms), 0.3–0.5 s with actuator poles below ~300 rad/s, up to 4 s near 3000 rad/s.
The simulator's step is ``1/ρ`` (ρ the fastest eigenvalue modulus), so the default ranges keep
every actuator pole below ~3000 rad/s (step ≥ 0.33 ms): ω_n ≤ 3000 rad/s, lag time constants
≥ 0.5 ms (≤ 2000 rad/s), dead times ≥ 1.5 ms with a 2nd-order Padé (poles at √12/θ ≤ 2310
rad/s). ``Study.simulate`` takes no step, so this bound is the only cost control.

Running
-------
:func:`falsify` takes either a ``aw.study.Study`` and a design name, or any callable
``simulate(L, actuator_statespace) -> SimulationResult`` and the gain L (a cheap linear loop
in tests).
"""

from __future__ import annotations

import math
import time
import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import cholesky, solve_continuous_lyapunov, svd
from scipy.optimize import minimize_scalar

from aw.errors import AWInputError, NonFiniteError
from aw.oscillation import OscillationVerdict, sustained_oscillation
from aw.traces import SimulationResult

__all__ = [
    "DENSE_POINTS",
    "Actuator",
    "ActuatorSet",
    "FalsificationResult",
    "KnownActuator",
    "LagDelaySampler",
    "LowpassFamily",
    "LowpassSampler",
    "NormBall",
    "PerChannelSampler",
    "ProperSampler",
    "Sampler",
    "Trial",
    "WeightedSet",
    "draw_actuators",
    "falsify",
    "sup_over_frequency",
]

#: log-spaced points of the frequency grid of every set predicate (before refinement).
DENSE_POINTS = 2000
#: decades of the grid beyond the smallest and the largest pole/zero magnitude.
GRID_DECADES = 3.0
#: local maxima of the grid refined by a bounded scalar search (the largest ones).
REFINE_PEAKS = 20

Channel = tuple[np.ndarray, np.ndarray]


# ------------------------------------------------------------------------------ actuators


def _poly(c: ArrayLike, what: str) -> np.ndarray:
    a = np.atleast_1d(np.asarray(c, dtype=float)).ravel()
    if a.size == 0 or not np.all(np.isfinite(a)):
        raise AWInputError(f"{what}: coefficients must be finite numbers, got {c!r}")
    nz = np.flatnonzero(a)
    if nz.size == 0:
        return np.zeros(1)
    return a[nz[0]:]


def _check_channel(num: ArrayLike, den: ArrayLike, what: str) -> Channel:
    n, d = _poly(num, f"{what} numerator"), _poly(den, f"{what} denominator")
    if not np.any(d):
        raise AWInputError(f"{what}: the denominator is zero")
    if n.size > d.size:
        raise AWInputError(f"{what}: improper (numerator degree {n.size - 1} > denominator "
                           f"degree {d.size - 1})")
    if d.size > 1 and np.max(np.roots(d).real) >= 0:
        raise AWInputError(f"{what}: unstable (a pole with Re ≥ 0: "
                           f"{np.roots(d)[np.argmax(np.roots(d).real)]:.4g})")
    return n / d[0], d / d[0]


def _evaluate(num: np.ndarray, den: np.ndarray, w: np.ndarray) -> np.ndarray:
    s = 1j * np.asarray(w, dtype=float)
    return np.polyval(num, s) / np.polyval(den, s)


def _lowpass_params(num: np.ndarray, den: np.ndarray) -> tuple[float, float, float] | None:
    """(gain, ω_n, ζ) if the channel is k ω²/(s² + 2ζω s + ω²) with complex or real poles."""
    if den.size != 3 or num.size != 1 or den[2] <= 0:
        return None
    wn = math.sqrt(den[2])
    return float(num[0] / den[2]), wn, float(den[1] / (2.0 * wn))


def _balanced(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, ...]:
    """A balanced realisation (A, B, C, D) of a stable, proper SISO num/den.

    The transfer function is first written in s̃ = s/ω0 (ω0 the geometric mean of the pole
    magnitudes, so the companion coefficients are of order one), balanced by the square-root
    method (gramians by Lyapunov, SVD of the Cholesky factors' product), then scaled back.
    """
    n = den.size - 1
    numf = np.concatenate([np.zeros(den.size - num.size), num])
    if n == 0:
        return (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                np.array([[numf[0] / den[0]]]))
    mags = np.abs(np.roots(den))
    w0 = float(np.exp(np.mean(np.log(mags[mags > 0])))) if np.any(mags > 0) else 1.0
    powers = w0 ** (n - np.arange(n + 1))
    dt = den * powers  # D(ω0 s̃): coefficient of s̃^(n−k) is d_k ω0^(n−k)
    nt = numf * powers
    nt, dt = nt / dt[0], dt / dt[0]
    # controllable canonical form of nt/dt (dt monic)
    D = np.array([[nt[0]]])
    A = np.zeros((n, n))
    A[0, :] = -dt[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = (nt[1:] - nt[0] * dt[1:]).reshape(1, n)
    Wc = solve_continuous_lyapunov(A, -B @ B.T)
    Wo = solve_continuous_lyapunov(A.T, -C.T @ C)

    def factor(W: np.ndarray) -> np.ndarray:
        W = 0.5 * (W + W.T)
        try:
            return cholesky(W, lower=True)
        except np.linalg.LinAlgError:
            lam, V = np.linalg.eigh(W)
            return V * np.sqrt(np.clip(lam, 0.0, None))

    Lc, Lo = factor(Wc), factor(Wo)
    U, sig, Vt = svd(Lo.T @ Lc)
    if sig.min() <= 1e-13 * sig.max():
        raise AWInputError("actuator channel is not minimal (a pole cancels a zero); "
                           "cancel it before realising")
    S = np.diag(sig ** -0.5)
    T = Lc @ Vt.T @ S
    Ti = S @ U.T @ Lo.T
    Ab, Bb, Cb = Ti @ A @ T, Ti @ B, C @ T
    # back to s: H(s) = Ht(s/ω0) = C (sI − ω0 A)⁻¹ ω0 B + D
    r = math.sqrt(w0)
    return w0 * Ab, r * Bb, r * Cb, D


@dataclass(frozen=True, eq=False)
class Actuator:
    """A diagonal actuator Δ_act = diag(num_i/den_i), proper and stable in every channel.

    Parameters
    ----------
    channels : sequence of (num, den)
        One SISO transfer function per input channel, coefficients highest power first.
    kind : str
        How it was made (the sampler's name, ``"known"``, ``"custom"``).
    params : tuple of dict
        The parameters of each channel (ω_n, ζ, τ, dead time, …) for the record.

    Raises
    ------
    AWInputError
        No channel, a channel improper, unstable or with non-finite coefficients.
    """

    channels: tuple[Channel, ...]
    kind: str = "custom"
    params: tuple[dict, ...] = ()

    def __post_init__(self) -> None:
        chans = tuple(self.channels)
        if not chans:
            raise AWInputError("actuator: needs at least one channel")
        checked = []
        for i, ch in enumerate(chans):
            if not (isinstance(ch, Sequence) or isinstance(ch, np.ndarray)) or len(ch) != 2:
                raise AWInputError(f"actuator channel {i}: expected (num, den), got {ch!r}")
            checked.append(_check_channel(ch[0], ch[1], f"actuator channel {i}"))
        object.__setattr__(self, "channels", tuple(checked))
        params = tuple(self.params) or tuple({} for _ in checked)
        if len(params) != len(checked):
            raise AWInputError(f"actuator: {len(params)} parameter records for "
                               f"{len(checked)} channels")
        object.__setattr__(self, "params", params)

    @classmethod
    def lowpasses(cls, wn: ArrayLike, zeta: ArrayLike, *, kind: str = "lowpass") -> Actuator:
        """diag(ω_i²/(s² + 2ζ_i ω_i s + ω_i²)) — eq. (31) for ω = (500, 1000), ζ = 0.4.

        Parameters
        ----------
        wn, zeta : array_like
            Natural frequencies [rad/s] and damping ratios, one per channel (> 0).
        kind : str
            The record's kind.

        Returns
        -------
        Actuator
        """
        wn = np.atleast_1d(np.asarray(wn, dtype=float))
        zeta = np.broadcast_to(np.asarray(zeta, dtype=float), wn.shape)
        if np.any(~np.isfinite(wn)) or np.any(wn <= 0) or np.any(zeta <= 0):
            raise AWInputError(f"Actuator.lowpasses: ω_n and ζ must be > 0, got {wn}, {zeta}")
        return cls(tuple((np.array([w * w]), np.array([1.0, 2.0 * z * w, w * w]))
                         for w, z in zip(wn, zeta, strict=True)), kind,
                   tuple({"wn": float(w), "zeta": float(z)} for w, z in zip(wn, zeta,
                                                                            strict=True)))

    @property
    def m(self) -> int:
        """Number of channels."""
        return len(self.channels)

    def freqresp(self, w: ArrayLike) -> np.ndarray:
        """Δ_i(jω) per channel, (m, N) complex, from the polynomials (numpy ``polyval``)."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        return np.array([_evaluate(n, d, w) for n, d in self.channels])

    def channel_statespace(self, i: int) -> tuple[np.ndarray, ...]:
        """(A, B, C, D) of channel i: (output, rate) states for a second-order low-pass (as
        ``aw.bench.uncertainty``), a balanced realisation otherwise."""
        num, den = self.channels[i]
        lp = _lowpass_params(num, den)
        if lp is not None:
            _, wn, z = lp
            return (np.array([[0.0, 1.0], [-wn * wn, -2.0 * z * wn]]),
                    np.array([[0.0], [num[0]]]), np.array([[1.0, 0.0]]), np.zeros((1, 1)))
        return _balanced(num, den)

    def statespace(self) -> control.StateSpace:
        """The diagonal m × m ``control.StateSpace`` (channel states stacked in order)."""
        blocks = [self.channel_statespace(i) for i in range(self.m)]
        n = sum(b[0].shape[0] for b in blocks)
        A, B = np.zeros((n, n)), np.zeros((n, self.m))
        C, D = np.zeros((self.m, n)), np.zeros((self.m, self.m))
        k = 0
        for i, (a, b, c, d) in enumerate(blocks):
            q = a.shape[0]
            A[k:k + q, k:k + q], B[k:k + q, i], C[i, k:k + q] = a, b[:, 0], c[0]
            D[i, i] = d[0, 0]
            k += q
        return control.ss(A, B, C, D)

    def poles(self) -> np.ndarray:
        """All poles (every channel's)."""
        return np.concatenate([np.roots(d) for _, d in self.channels])

    def fastest_pole(self) -> float:
        """Largest pole modulus [rad/s] (it sets the simulator's default step)."""
        p = self.poles()
        return float(np.max(np.abs(p))) if p.size else 0.0

    def as_dict(self) -> dict:
        """``{"kind", "params", "channels": [{"num": [...], "den": [...]}, ...]}`` (the
        ACT.json shape of issue 9, item 5, plus the record)."""
        return {"kind": self.kind, "params": [dict(p) for p in self.params],
                "channels": [{"num": n.tolist(), "den": d.tolist()} for n, d in self.channels]}


# ------------------------------------------------------------------ frequency supremum


def sup_over_frequency(f: Callable[[np.ndarray], np.ndarray], lo: float, hi: float, *,
                       points: int = DENSE_POINTS) -> tuple[float, float]:
    """sup of a real function of ω on [lo, hi]: a log grid, then each of its largest local
    maxima refined by a bounded scalar search on log ω between the neighbouring points.

    Parameters
    ----------
    f : callable
        ``f(ω array) -> array`` (real, same shape).
    lo, hi : float
        Frequency range [rad/s], 0 < lo < hi.
    points : int
        Grid points.

    Returns
    -------
    (value, ω)
        The largest value found and where.
    """
    w = np.logspace(math.log10(lo), math.log10(hi), points)
    v = np.asarray(f(w), dtype=float)
    v = np.where(np.isnan(v), np.inf, v)
    k_best = int(np.argmax(v))
    best, w_best = float(v[k_best]), float(w[k_best])
    if not math.isfinite(best):
        return best, w_best
    inner = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])) + 1
    inner = inner[np.argsort(-v[inner])][:REFINE_PEAKS]
    for k in inner:
        a, b = math.log10(w[k - 1]), math.log10(w[k + 1])
        res = minimize_scalar(lambda x: -float(f(np.array([10.0 ** x]))[0]), bounds=(a, b),
                              method="bounded", options={"xatol": 1e-10 * max(1.0, abs(b))})
        if -res.fun > best:
            best, w_best = float(-res.fun), float(10.0 ** res.x)
    return best, w_best


def _grid_range(polys: Sequence[np.ndarray]) -> tuple[float, float]:
    mags = np.concatenate([np.abs(np.roots(p)) for p in polys if p.size > 1] or [np.zeros(0)])
    mags = mags[mags > 0]
    if mags.size == 0:
        return 10.0 ** -GRID_DECADES, 10.0 ** GRID_DECADES
    return float(mags.min()) * 10.0 ** -GRID_DECADES, float(mags.max()) * 10.0 ** GRID_DECADES


def _limit_inf(num: np.ndarray, den: np.ndarray) -> complex:
    return complex(num[0] / den[0]) if num.size == den.size else 0.0


# --------------------------------------------------------------------------------- sets


class ActuatorSet(ABC):
    """A set of diagonal actuators, decided channel by channel.

    ``ratio(actuator)`` is the largest channel's deviation relative to the set's bound (< 1
    or ≤ 1 inside, see ``contains``); ``default_samplers(inside)`` the samplers
    :func:`falsify` uses when none are given.
    """

    m: int | None = None

    @abstractmethod
    def channel_ratio(self, num: np.ndarray, den: np.ndarray, i: int) -> float:
        """The deviation of channel i relative to the bound (sup over ω)."""

    @abstractmethod
    def contains(self, actuator: Actuator) -> bool:
        """Whether the actuator is in the set."""

    @abstractmethod
    def default_samplers(self, inside: bool) -> tuple[Sampler, ...]:
        """Samplers for draws inside (``True``) or outside the set."""

    @abstractmethod
    def describe(self) -> dict:
        """JSON-ready description."""

    def ratio(self, actuator: Actuator) -> float:
        """max over channels of ``channel_ratio``.

        Raises
        ------
        AWInputError
            The actuator's channel count differs from the set's.
        """
        if self.m is not None and actuator.m != self.m:
            raise AWInputError(f"{type(self).__name__}: actuator has {actuator.m} channels, "
                               f"the set {self.m}")
        return max(self.channel_ratio(n, d, i) for i, (n, d) in enumerate(actuator.channels))

    def is_empty(self) -> bool:
        """True when the set provably holds no actuator (e.g. a ball of radius 0)."""
        return False


@dataclass(frozen=True)
class NormBall(ActuatorSet):
    """``‖Δ_act − I‖∞ < γ`` for a diagonal actuator: ``|Δ_i(jω) − 1| < γ`` ∀ω, every channel.

    ``ratio = max_i sup_ω |Δ_i(jω) − 1| / γ``; inside iff ``ratio < 1`` (the strict bound of
    eq. 19). Empty for γ ≤ 0.

    Parameters
    ----------
    gamma : float
        The radius (Table I's certified γ), ≥ 0.
    """

    gamma: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gamma) and self.gamma >= 0):
            raise AWInputError(f"NormBall: gamma must be a finite number ≥ 0, got {self.gamma}")

    def channel_ratio(self, num: np.ndarray, den: np.ndarray, i: int) -> float:
        lo, hi = _grid_range([num, den])
        peak, _ = sup_over_frequency(lambda w: np.abs(_evaluate(num, den, w) - 1.0), lo, hi)
        peak = max(peak, abs(_evaluate(num, den, np.zeros(1))[0] - 1.0),
                   abs(_limit_inf(num, den) - 1.0))
        if self.gamma == 0:
            return math.inf if peak > 0 else 0.0
        return peak / self.gamma

    def contains(self, actuator: Actuator) -> bool:
        return self.gamma > 0 and self.ratio(actuator) < 1.0

    def is_empty(self) -> bool:
        return self.gamma <= 0

    def default_samplers(self, inside: bool) -> tuple[Sampler, ...]:
        g = self.gamma
        if inside:
            if g <= 0:
                return ()
            strictly = (LowpassSampler(), LagDelaySampler()) if g > 1.0 else ()
            return (ProperSampler(g, (0.0, 1.0)), *strictly)
        out: tuple[Sampler, ...] = (LowpassSampler(), LagDelaySampler())
        if 0 < g < 0.95:
            out += (ProperSampler(g, (1.0, 0.95 / g)),)
        return out

    def describe(self) -> dict:
        return {"set": "norm_ball", "gamma": self.gamma}


WeightChannel = tuple[ArrayLike, ArrayLike] | Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class WeightedSet(ActuatorSet):
    """``|Δ_i(jω) − 1| ≤ k |W_i(jω)|`` ∀ω, every channel (Δ_act = I + W δ, ‖δ‖∞ ≤ k).

    ``ratio = max_i sup_ω |Δ_i(jω) − 1| / (k |W_i(jω)|)``; inside iff ``ratio ≤ 1``.

    Parameters
    ----------
    weights : sequence
        One per channel: ``(num, den)`` of a stable proper W_i (a zero at s = 0 allowed), or
        a callable ``ω -> |W_i(jω)|`` (then the grid spans the actuator's poles and zeros
        widened to [1e-3, 1e6] rad/s, without the analytic limits at 0 and ∞).
    k : float
        The certified size, > 0.
    """

    weights: tuple[WeightChannel, ...]
    k: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.k) and self.k > 0):
            raise AWInputError(f"WeightedSet: k must be a finite number > 0, got {self.k}")
        ws = []
        for i, w in enumerate(self.weights):
            if callable(w):
                ws.append(w)
            else:
                try:
                    num, den = w  # type: ignore[misc]
                except (TypeError, ValueError):
                    raise AWInputError(f"WeightedSet: weight {i} must be (num, den) or a "
                                       f"callable, got {w!r}") from None
                ws.append(_check_channel(num, den, f"weight {i}"))
        if not ws:
            raise AWInputError("WeightedSet: needs one weight per channel")
        object.__setattr__(self, "weights", tuple(ws))
        object.__setattr__(self, "m", len(ws))

    def _magnitude(self, i: int, w: np.ndarray) -> np.ndarray:
        wt = self.weights[i]
        if callable(wt):
            return np.abs(np.asarray(wt(w), dtype=float)).reshape(w.shape)
        return np.abs(_evaluate(wt[0], wt[1], w))

    def channel_ratio(self, num: np.ndarray, den: np.ndarray, i: int) -> float:
        wt = self.weights[i]
        k = self.k

        def ratio(w: np.ndarray) -> np.ndarray:
            dev = np.abs(_evaluate(num, den, w) - 1.0)
            bound = k * self._magnitude(i, w)
            with np.errstate(divide="ignore", invalid="ignore"):
                r = dev / bound
            return np.where(dev == 0, 0.0, r)

        if callable(wt):
            lo, hi = _grid_range([num, den])
            lo, hi = min(lo, 1e-3), max(hi, 1e6)
            return sup_over_frequency(ratio, lo, hi)[0]
        wn, wd = wt
        lo, hi = _grid_range([num, den, wn, wd])
        peak = sup_over_frequency(ratio, lo, hi)[0]
        for dev, bnd in ((abs(_evaluate(num, den, np.zeros(1))[0] - 1.0),
                          k * abs(_evaluate(wn, wd, np.zeros(1))[0])),
                         (abs(_limit_inf(num, den) - 1.0), k * abs(_limit_inf(wn, wd)))):
            if bnd > 0:
                peak = max(peak, dev / bnd)
            elif dev > 1e-12:
                peak = math.inf
        return peak

    def contains(self, actuator: Actuator) -> bool:
        return self.ratio(actuator) <= 1.0

    def default_samplers(self, inside: bool) -> tuple[Sampler, ...]:
        return (LowpassSampler(), LagDelaySampler())

    def describe(self) -> dict:
        ws = [{"num": w[0].tolist(), "den": w[1].tolist()} if not callable(w) else
              {"callable": getattr(w, "__name__", repr(w))} for w in self.weights]
        return {"set": "weighted", "k": self.k, "weight": ws}


@dataclass(frozen=True, eq=False)
class KnownActuator(ActuatorSet):
    """The single known actuator (e.g. eq. 31).

    ``ratio`` is the largest relative frequency-response difference to it divided by
    ``rtol``; inside iff ``ratio ≤ 1``.

    Parameters
    ----------
    actuator : Actuator
        The actuator.
    rtol : float
        Relative tolerance of "the same actuator".
    """

    actuator: Actuator
    rtol: float = 1e-6

    def __post_init__(self) -> None:
        object.__setattr__(self, "m", self.actuator.m)

    def channel_ratio(self, num: np.ndarray, den: np.ndarray, i: int) -> float:
        kn, kd = self.actuator.channels[i]
        lo, hi = _grid_range([num, den, kn, kd])
        w = np.logspace(math.log10(lo), math.log10(hi), DENSE_POINTS)
        ref = _evaluate(kn, kd, w)
        diff = np.abs(_evaluate(num, den, w) - ref) / np.maximum(np.abs(ref), 1e-300)
        return float(diff.max()) / self.rtol

    def contains(self, actuator: Actuator) -> bool:
        return self.ratio(actuator) <= 1.0

    def default_samplers(self, inside: bool) -> tuple[Sampler, ...]:
        if inside:
            return (_Fixed(self.actuator),)
        return (LowpassSampler(), LagDelaySampler())

    def describe(self) -> dict:
        return {"set": "known", "actuator": self.actuator.as_dict()}


Box = tuple[float, float]


def _boxes(name: str, v: Box | Sequence[Box]) -> tuple[Box, ...]:
    """One (lo, hi) for every channel, or a (lo, hi) per channel."""
    arr = np.asarray(v, dtype=float)
    if arr.shape == (2,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise AWInputError(f"LowpassFamily: {name} must be (lo, hi) or one (lo, hi) per "
                           f"channel, got {v!r}")
    for a, b in arr:
        if not (0 < a <= b < math.inf):
            raise AWInputError(f"LowpassFamily: {name} must be 0 < lo ≤ hi, got {(a, b)}")
    return tuple((float(a), float(b)) for a, b in arr)


@dataclass(frozen=True, eq=False)
class LowpassFamily(ActuatorSet):
    """Second-order low-passes ``ω_n²/(s² + 2ζω_n s + ω_n²)`` with ω_n, ζ in a box.

    ``ratio`` = max over channels of ``max(ω_lo/ω_n, ω_n/ω_hi, ζ_lo/ζ, ζ/ζ_hi)`` (≤ 1 inside),
    ``inf`` for a channel that is not a unit-DC-gain second-order low-pass.

    Parameters
    ----------
    wn : (lo, hi) or sequence of (lo, hi)
        Natural-frequency range [rad/s], the same for every channel or one per channel
        (e.g. the pedal and the dynamometer families of the parameter file).
    zeta : (lo, hi) or sequence of (lo, hi)
        Damping range, likewise.
    """

    wn: Box | Sequence[Box] = (300.0, 3000.0)
    zeta: Box | Sequence[Box] = (0.2, 1.0)

    def __post_init__(self) -> None:
        wn, zeta = _boxes("wn", self.wn), _boxes("zeta", self.zeta)
        if len(wn) > 1 and len(zeta) > 1 and len(wn) != len(zeta):
            raise AWInputError(f"LowpassFamily: {len(wn)} ω_n ranges but {len(zeta)} ζ ranges")
        k = max(len(wn), len(zeta))
        object.__setattr__(self, "_wn", wn * k if len(wn) == 1 else wn)
        object.__setattr__(self, "_zeta", zeta * k if len(zeta) == 1 else zeta)
        object.__setattr__(self, "m", k if k > 1 else None)

    def box(self, i: int) -> tuple[Box, Box]:
        """(ω_n range, ζ range) of channel i."""
        wn, zeta = self._wn, self._zeta  # type: ignore[attr-defined]
        return (wn[0], zeta[0]) if len(wn) == 1 else (wn[i], zeta[i])

    def channel_ratio(self, num: np.ndarray, den: np.ndarray, i: int) -> float:
        lp = _lowpass_params(num, den)
        if lp is None or abs(lp[0] - 1.0) > 1e-9:
            return math.inf
        _, w, z = lp
        (wl, wh), (zl, zh) = self.box(i)
        return max(wl / w, w / wh, zl / z, z / zh)

    def contains(self, actuator: Actuator) -> bool:
        return self.ratio(actuator) <= 1.0 + 1e-12

    def _per_channel(self, make: Callable[[Box, Box], Sampler]) -> Sampler:
        boxes = [self.box(i) for i in range(len(self._wn))]  # type: ignore[attr-defined]
        if len(boxes) == 1:
            return make(*boxes[0])
        return PerChannelSampler(tuple(make(w, z) for w, z in boxes))

    def default_samplers(self, inside: bool) -> tuple[Sampler, ...]:
        if inside:
            return (self._per_channel(LowpassSampler),)
        return (self._per_channel(lambda w, z: LowpassSampler((w[0] / 10.0, w[1]),
                                                              (z[0] / 4.0, z[1]))),
                self._per_channel(LagDelaySampler))

    def describe(self) -> dict:
        wn, zeta = self._wn, self._zeta  # type: ignore[attr-defined]
        if len(wn) == 1:
            return {"set": "lowpass_family", "wn": list(wn[0]), "zeta": list(zeta[0])}
        return {"set": "lowpass_family", "wn": [list(b) for b in wn],
                "zeta": [list(b) for b in zeta]}


# ----------------------------------------------------------------------------- samplers


class Sampler(ABC):
    """Draws one actuator of m channels (each channel independently) from a Generator."""

    @abstractmethod
    def draw_channel(self, rng: np.random.Generator) -> tuple[Channel, dict]:
        """One channel's (num, den) and its parameters."""

    def draw(self, rng: np.random.Generator, m: int) -> Actuator:
        """An actuator with m channels."""
        chans, params = zip(*(self.draw_channel(rng) for _ in range(m)), strict=True)
        return Actuator(tuple(chans), type(self).__name__, tuple(params))


def _loguniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(math.log(lo), math.log(hi)))) if hi > lo else float(lo)


def _range(name: str, v: tuple[float, float], positive: bool = True) -> None:
    a, b = v
    if not (math.isfinite(a) and math.isfinite(b) and a <= b and (a > 0 or not positive)):
        raise AWInputError(f"{name}: range must be finite with {'0 < ' if positive else ''}"
                           f"lo ≤ hi, got {v}")


@dataclass(frozen=True)
class LowpassSampler(Sampler):
    """``ω_n²/(s² + 2ζω_n s + ω_n²)``, ω_n log-uniform in ``wn``, ζ uniform in ``zeta``.

    Parameters
    ----------
    wn : (lo, hi)
        [rad/s]; the default stays below 3000 rad/s (bench cost, module docstring).
    zeta : (lo, hi)
        Damping range.
    """

    wn: tuple[float, float] = (300.0, 3000.0)
    zeta: tuple[float, float] = (0.2, 1.0)

    def __post_init__(self) -> None:
        _range("LowpassSampler.wn", self.wn)
        _range("LowpassSampler.zeta", self.zeta)

    def draw_channel(self, rng: np.random.Generator) -> tuple[Channel, dict]:
        w = _loguniform(rng, *self.wn)
        z = float(rng.uniform(*self.zeta))
        return ((np.array([w * w]), np.array([1.0, 2.0 * z * w, w * w])),
                {"wn": w, "zeta": z})


@dataclass(frozen=True)
class LagDelaySampler(Sampler):
    """A low-pass (as :class:`LowpassSampler`) × ``1/(τs + 1)`` × ``pade(θ, order)``.

    Parameters
    ----------
    wn, zeta : (lo, hi)
        The low-pass's ranges.
    lag : (lo, hi)
        Time constant τ [s], log-uniform (default 0.5–2 ms: poles ≤ 2000 rad/s).
    delay : (lo, hi)
        Dead time θ [s], uniform (default 1.5–4 ms; order-2 Padé poles ≤ 2310 rad/s).
    pade_order : int
        Order of ``control.pade``.
    """

    wn: tuple[float, float] = (300.0, 3000.0)
    zeta: tuple[float, float] = (0.2, 1.0)
    lag: tuple[float, float] = (5e-4, 2e-3)
    delay: tuple[float, float] = (1.5e-3, 4e-3)
    pade_order: int = 2

    def __post_init__(self) -> None:
        for name in ("wn", "zeta", "lag", "delay"):
            _range(f"LagDelaySampler.{name}", getattr(self, name))
        if not (isinstance(self.pade_order, int) and self.pade_order >= 1):
            raise AWInputError(f"LagDelaySampler.pade_order must be an int ≥ 1, got "
                               f"{self.pade_order!r}")

    def draw_channel(self, rng: np.random.Generator) -> tuple[Channel, dict]:
        w = _loguniform(rng, *self.wn)
        z = float(rng.uniform(*self.zeta))
        tau = _loguniform(rng, *self.lag)
        theta = float(rng.uniform(*self.delay))
        pn, pd = control.pade(theta, self.pade_order)
        num = w * w * np.asarray(pn, dtype=float)
        den = np.polymul(np.polymul([1.0, 2.0 * z * w, w * w], [tau, 1.0]),
                         np.asarray(pd, dtype=float))
        return (num, den), {"wn": w, "zeta": z, "lag": tau, "delay": theta,
                            "pade_order": self.pade_order}


def _unit_f(rng: np.random.Generator, bandwidth: tuple[float, float],
            zeta: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, dict]:
    """A random stable F of order 1 or 2 with ‖F‖∞ = 1 exactly (and its description)."""
    kind = ("lowpass1", "highpass1", "lowpass2", "bandpass2")[int(rng.integers(4))]
    sign = 1.0 if rng.uniform() < 0.5 else -1.0
    w = _loguniform(rng, *bandwidth)
    z = float(rng.uniform(*zeta))
    if kind == "lowpass1":  # a/(s + a): peak 1 at ω = 0
        num, den = np.array([w]), np.array([1.0, w])
    elif kind == "highpass1":  # s/(s + a): peak 1 at ω = ∞
        num, den = np.array([1.0, 0.0]), np.array([1.0, w])
    elif kind == "lowpass2":  # ω²/(s² + 2ζωs + ω²)/peak, peak 1/(2ζ√(1−ζ²)) for ζ < 1/√2
        peak = 1.0 / (2.0 * z * math.sqrt(1.0 - z * z)) if z < math.sqrt(0.5) else 1.0
        num, den = np.array([w * w / peak]), np.array([1.0, 2.0 * z * w, w * w])
    else:  # 2ζω s/(s² + 2ζωs + ω²): peak 1 at ω
        num, den = np.array([2.0 * z * w, 0.0]), np.array([1.0, 2.0 * z * w, w * w])
    return sign * num, den, {"F": kind, "sign": sign, "w": w, "zeta": z}


@dataclass(frozen=True)
class ProperSampler(Sampler):
    """``Δ_i = 1 + γρF(s)``: F random stable first/second order with ‖F‖∞ = 1, ρ uniform.

    Then ``sup_ω |Δ_i − 1| = γρ`` exactly: ρ in (0, 1) draws inside the ball of radius γ,
    ρ > 1 outside. Proper, not strictly proper (the only kind inside a ball with γ ≤ 1).

    Parameters
    ----------
    gamma : float
        The ball's radius, > 0.
    rho : (lo, hi)
        Range of ρ (uniform; the end points are excluded by redrawing).
    bandwidth : (lo, hi)
        Corner/centre frequency of F [rad/s], log-uniform (default 10–3000 rad/s).
    zeta : (lo, hi)
        Damping of the second-order F.
    """

    gamma: float
    rho: tuple[float, float] = (0.0, 1.0)
    bandwidth: tuple[float, float] = (10.0, 3000.0)
    zeta: tuple[float, float] = (0.2, 1.0)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gamma) and self.gamma > 0):
            raise AWInputError(f"ProperSampler: gamma must be > 0, got {self.gamma}")
        _range("ProperSampler.rho", self.rho, positive=False)
        if self.rho[0] < 0:
            raise AWInputError(f"ProperSampler.rho must be ≥ 0, got {self.rho}")
        _range("ProperSampler.bandwidth", self.bandwidth)
        _range("ProperSampler.zeta", self.zeta)

    def draw_channel(self, rng: np.random.Generator) -> tuple[Channel, dict]:
        lo, hi = self.rho
        rho = float(rng.uniform(lo, hi))
        while hi > lo and (rho <= lo or rho >= hi):  # open interval
            rho = float(rng.uniform(lo, hi))
        fn, fd, info = _unit_f(rng, self.bandwidth, self.zeta)
        c = self.gamma * rho
        num = np.polyadd(fd, c * fn)
        return (num, fd), {"rho": rho, "gamma": self.gamma, "deviation": c, **info}


@dataclass(frozen=True)
class _Fixed(Sampler):
    actuator: Actuator

    def draw_channel(self, rng: np.random.Generator) -> tuple[Channel, dict]:  # pragma: no cover
        raise NotImplementedError

    def draw(self, rng: np.random.Generator, m: int) -> Actuator:
        return self.actuator


@dataclass(frozen=True)
class PerChannelSampler(Sampler):
    """Channel i drawn by ``samplers[i]`` (one sampler per channel; m must match).

    Parameters
    ----------
    samplers : tuple of Sampler
        One per channel.
    """

    samplers: tuple[Sampler, ...]

    def draw_channel(self, rng: np.random.Generator) -> tuple[Channel, dict]:  # pragma: no cover
        raise NotImplementedError("PerChannelSampler draws whole actuators")

    def draw(self, rng: np.random.Generator, m: int) -> Actuator:
        if m != len(self.samplers):
            raise AWInputError(f"PerChannelSampler: {len(self.samplers)} samplers for {m} "
                               "channels")
        chans, params = zip(*(s.draw_channel(rng) for s in self.samplers), strict=True)
        kinds = {type(s).__name__ for s in self.samplers}
        return Actuator(tuple(chans), kinds.pop() if len(kinds) == 1 else "PerChannelSampler",
                        tuple(params))


def draw_actuators(aset: ActuatorSet, n: int, *, inside: bool, rng: np.random.Generator,
                   m: int, samplers: Sequence[Sampler] | None = None,
                   max_tries: int | None = None) -> list[tuple[Actuator, float]]:
    """Rejection sampling: n actuators inside (or outside) a set, with their ratios.

    Each try picks one of the samplers uniformly, draws, and keeps the draw when
    ``aset.contains`` agrees with ``inside``.

    Parameters
    ----------
    aset : ActuatorSet
        The set.
    n : int
        How many (≥ 0).
    inside : bool
        Inside or outside.
    rng : numpy.random.Generator
        The seeded generator.
    m : int
        Channels per actuator.
    samplers : sequence of Sampler, optional
        Default ``aset.default_samplers(inside)``.
    max_tries : int, optional
        Give up after this many draws (default ``200 · n + 100``).

    Returns
    -------
    list of (Actuator, float)
        The actuators and ``aset.ratio`` of each. A :class:`KnownActuator` drawn inside
        returns the one actuator once, whatever n.

    Raises
    ------
    AWInputError
        The set is empty and inside draws are asked for, no sampler, or too few accepted
        draws within ``max_tries`` (pass samplers that fit the set).
    """
    if n < 0:
        raise AWInputError(f"draw_actuators: n must be ≥ 0, got {n}")
    if n == 0:
        return []
    if inside and aset.is_empty():
        raise AWInputError(f"draw_actuators: the set {aset.describe()} is empty")
    pool = tuple(samplers) if samplers is not None else aset.default_samplers(inside)
    if not pool:
        raise AWInputError(f"draw_actuators: no sampler for draws {'in' if inside else 'out'}"
                           f"side {aset.describe()}")
    if inside and isinstance(aset, KnownActuator) and samplers is None:
        return [(aset.actuator, aset.ratio(aset.actuator))]
    tries = 200 * n + 100 if max_tries is None else max_tries
    out: list[tuple[Actuator, float]] = []
    for _ in range(tries):
        act = pool[int(rng.integers(len(pool)))].draw(rng, m)
        ratio = aset.ratio(act)
        is_in = aset.contains(act)
        if is_in == inside:
            out.append((act, ratio))
            if len(out) == n:
                return out
    raise AWInputError(f"draw_actuators: only {len(out)} of {n} draws "
                       f"{'inside' if inside else 'outside'} {aset.describe()} in {tries} "
                       "tries; pass samplers that fit the set")


# ---------------------------------------------------------------------------- falsify


@dataclass(frozen=True, eq=False)
class Trial:
    """One simulated actuator.

    Attributes
    ----------
    index : int
        Position in the run (inside draws first).
    inside : bool
        Drawn inside the set (verified by the predicate).
    actuator : Actuator
        The actuator (kind, parameters, transfer functions).
    ratio : float
        The set's deviation ratio (< 1 or ≤ 1 inside).
    iae : tuple of float
        ∫|r − y| dt per output (``nan`` when diverged).
    tail_p2p : tuple of float
        max − min of each output over the oscillation test's last window.
    verdict : OscillationVerdict or None
        :func:`aw.oscillation.sustained_oscillation` of the run (``None`` when the simulation
        raised).
    diverged : bool
        Non-finite traces, a growing envelope, or the simulation raised.
    seconds : float
        Wall time of the simulation.
    error : str
        The simulation's exception, if any.
    """

    index: int
    inside: bool
    actuator: Actuator
    ratio: float
    iae: tuple[float, ...]
    tail_p2p: tuple[float, ...]
    verdict: OscillationVerdict | None
    diverged: bool
    seconds: float
    error: str = ""

    @property
    def oscillating(self) -> bool:
        """A sustained oscillation or a divergence (what falsifies a certificate)."""
        return self.diverged or (self.verdict is not None and self.verdict.detected)

    def as_dict(self) -> dict:
        """JSON-ready record."""
        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {"index": self.index, "inside": self.inside, "actuator": self.actuator.as_dict(),
                "ratio": num(self.ratio), "iae": [num(v) for v in self.iae],
                "tail_p2p": [num(v) for v in self.tail_p2p], "oscillating": self.oscillating,
                "diverged": self.diverged, "seconds": self.seconds, "error": self.error,
                "verdict": self.verdict.as_dict() if self.verdict is not None else None}


@dataclass(frozen=True, eq=False)
class FalsificationResult:
    """All trials of one falsification run and their counts.

    Attributes
    ----------
    design : str
        The design's name (or ``"L"`` for a gain passed directly).
    set : dict
        ``ActuatorSet.describe()``.
    seed : int
        The generator's seed.
    trials : tuple of Trial
        Inside draws first, then outside.
    n_inside_requested, n_outside_requested : int
        What was asked for.
    note : str
        E.g. "the set is empty: no inside draws".
    """

    design: str
    set: dict
    seed: int
    trials: tuple[Trial, ...]
    n_inside_requested: int
    n_outside_requested: int
    note: str = ""
    profile: str = ""

    @property
    def inside(self) -> tuple[Trial, ...]:
        """The trials drawn inside the set."""
        return tuple(t for t in self.trials if t.inside)

    @property
    def outside(self) -> tuple[Trial, ...]:
        """The trials drawn outside the set."""
        return tuple(t for t in self.trials if not t.inside)

    @property
    def counterexamples(self) -> tuple[Trial, ...]:
        """Inside the set and oscillating or diverging: each one falsifies the certificate."""
        return tuple(t for t in self.inside if t.oscillating)

    @property
    def inside_oscillating(self) -> int:
        """How many inside trials oscillate or diverge (0 for a valid certificate)."""
        return len(self.counterexamples)

    @property
    def outside_oscillating(self) -> int:
        """How many outside trials oscillate or diverge (the certificate's conservatism)."""
        return sum(t.oscillating for t in self.outside)

    @property
    def falsified(self) -> bool:
        """Some actuator inside the set oscillates or diverges."""
        return self.inside_oscillating > 0

    @property
    def seconds_per_simulation(self) -> float:
        """Mean wall time of one simulation [s]."""
        return float(np.mean([t.seconds for t in self.trials])) if self.trials else math.nan

    def summary(self) -> dict:
        """Counts and cost, JSON-ready."""
        return {"design": self.design, "set": self.set, "seed": self.seed,
                "profile": self.profile,
                "inside": len(self.inside), "outside": len(self.outside),
                "inside_oscillating": self.inside_oscillating,
                "outside_oscillating": self.outside_oscillating,
                "falsified": self.falsified,
                "seconds_per_simulation": self.seconds_per_simulation, "note": self.note}

    def as_dict(self) -> dict:
        """The summary and every trial."""
        return {**self.summary(), "trials": [t.as_dict() for t in self.trials]}


SimulateFn = Callable[[np.ndarray | None, control.StateSpace], SimulationResult]


def _target(target: object, design: str | ArrayLike | None, profile: str
            ) -> tuple[SimulateFn, np.ndarray | None, str, int | None, dict]:
    if hasattr(target, "designs") and hasattr(target, "simulate") and hasattr(target, "loop"):
        if not isinstance(design, str):
            raise AWInputError("falsify: with a Study, design must be a design name, e.g. "
                               "'AW_QcRc_DeltaAct'")
        designs = target.designs  # type: ignore[attr-defined]
        if design not in designs:
            raise AWInputError(f"falsify: unknown design {design!r}; known: {sorted(designs)}")
        L = designs[design].L
        loop = target.loop  # type: ignore[attr-defined]
        osc: dict = {}
        sat = loop.saturation
        if sat is not None and np.all(np.isfinite(sat.upper - sat.lower)):
            osc["input_range"] = sat.upper - sat.lower

        def sim(gain: np.ndarray | None, act: control.StateSpace) -> SimulationResult:
            return target.simulate(gain, profile=profile, actuator=act)  # type: ignore[attr-defined]

        return sim, L, design, loop.m, osc
    if not callable(target):
        raise AWInputError("falsify: target must be an aw.study.Study or a callable "
                           "simulate(L, actuator) -> SimulationResult")
    L = None if design is None or isinstance(design, str) else np.asarray(design, dtype=float)
    name = design if isinstance(design, str) else "L"
    return target, L, name, None, {}  # type: ignore[return-value]


def falsify(target: object, design: str | ArrayLike | None, aset: ActuatorSet,
            n_inside: int, n_outside: int, seed: int, *, profile: str = "fig8",
            m: int | None = None, samplers_inside: Sequence[Sampler] | None = None,
            samplers_outside: Sequence[Sampler] | None = None,
            oscillation: dict | None = None,
            progress: Callable[[Trial], None] | None = None) -> FalsificationResult:
    """Simulate actuators drawn inside and outside a set; count the oscillating ones.

    Parameters
    ----------
    target : Study or callable
        An ``aw.study.Study`` (then every run is ``study.simulate(L, profile=profile,
        actuator=ss)`` on the nonlinear bench with saturation), or any callable
        ``simulate(L, actuator_statespace) -> SimulationResult``.
    design : str or array_like or None
        With a Study: the design's name (``study.designs[design].L``). With a callable: the
        gain L passed to it (a string is only a name, L is then ``None``).
    aset : ActuatorSet
        The certified set (:class:`NormBall`, :class:`WeightedSet`, :class:`KnownActuator`,
        :class:`LowpassFamily`).
    n_inside, n_outside : int
        Draws inside and outside (rejection sampling, :func:`draw_actuators`). Inside a
        :class:`KnownActuator` there is one actuator; inside an empty set none (noted).
    seed : int
        Seed of the ``numpy.random.Generator`` (inside draws first, then outside).
    profile : str
        The Study's reference profile.
    m : int, optional
        Channels per actuator; default the Study's loop or the set's channel count.
    samplers_inside, samplers_outside : sequence of Sampler, optional
        Default: the set's ``default_samplers``.
    oscillation : dict, optional
        Keyword arguments of :func:`aw.oscillation.sustained_oscillation` (e.g. ``window``
        for a loop slower than the bench). With a Study, ``input_range`` defaults to the
        saturation spans.
    progress : callable, optional
        Called with each finished Trial.

    Returns
    -------
    FalsificationResult
        ``counterexamples`` (inside and oscillating) must be empty for a valid certificate.

    Raises
    ------
    AWInputError
        Unknown design, no channel count, a sampling failure (:func:`draw_actuators`).
    """
    sim, L, name, m_target, osc_defaults = _target(target, design, profile)
    m = m if m is not None else m_target if m_target is not None else aset.m
    if m is None:
        raise AWInputError("falsify: pass m (the number of actuator channels)")
    rng = np.random.default_rng(seed)
    note = ""
    if n_inside > 0 and aset.is_empty():
        ins: list[tuple[Actuator, float]] = []
        note = f"the set {aset.describe()} is empty: no inside draws"
    else:
        ins = draw_actuators(aset, n_inside, inside=True, rng=rng, m=m,
                             samplers=samplers_inside)
    outs = draw_actuators(aset, n_outside, inside=False, rng=rng, m=m,
                          samplers=samplers_outside)
    osc_kwargs = {**osc_defaults, **(oscillation or {})}
    trials = []
    for k, (act, ratio) in enumerate([*ins, *outs]):
        trial = _run(sim, L, k, k < len(ins), act, ratio, osc_kwargs)
        trials.append(trial)
        if progress is not None:
            progress(trial)
    return FalsificationResult(name, aset.describe(), seed, tuple(trials), n_inside,
                               n_outside, note, profile)


def _run(sim: SimulateFn, L: np.ndarray | None, index: int, inside: bool, act: Actuator,
         ratio: float, osc_kwargs: dict) -> Trial:
    ss = act.statespace()
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # divergence is a result here
            res = sim(L, ss)
    except (ArithmeticError, NonFiniteError, np.linalg.LinAlgError) as exc:
        return Trial(index, inside, act, ratio, (), (), None, True,
                     time.perf_counter() - t0, f"{type(exc).__name__}: {exc}")
    seconds = time.perf_counter() - t0
    verdict = sustained_oscillation(res, **osc_kwargs)
    y, r = np.asarray(res.y, dtype=float), np.asarray(res.r, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        iae = np.trapezoid(np.abs(r - y), res.t, axis=0)
    p = y.shape[1]
    tail = verdict.tail_p2p("y") if verdict.channels else (math.nan,) * p
    return Trial(index, inside, act, ratio, tuple(float(v) for v in iae),
                 tuple(float(v) for v in tail), verdict, verdict.diverged, seconds)
