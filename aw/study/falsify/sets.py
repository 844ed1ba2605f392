"""Certified actuator sets: a predicate on each channel of a diagonal actuator, evaluated on a
dense frequency grid refined at its peaks (:func:`sup_over_frequency`).

* :class:`NormBall` ``(γ)`` — ``|Δ_i(jω) − 1| < γ`` for all ω and every channel;
* :class:`WeightedSet` ``(weights, k)`` — ``|Δ_i(jω) − 1| ≤ k |W_i(jω)|``;
* :class:`KnownActuator` — the single actuator (e.g. eq. 31);
* :class:`LowpassFamily` — unit-DC-gain second-order low-passes, ω_n and ζ in a box.

Each channel is handed to ``ActuatorSet.channel_ratio`` as a one-channel
``aw.core.channels.Channels``; every frequency response is ``Channels.frequency_response``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from aw.core.channels import Channels
from aw.core.frequency import sup_over_frequency as core_sup
from aw.errors import AWInputError
from aw.study.falsify.actuators import Actuator, lowpass_params, monic
from aw.study.falsify.samplers import (
    LagDelaySampler,
    LowpassSampler,
    PerChannelSampler,
    ProperSampler,
    Sampler,
    _Fixed,
)

__all__ = [
    "DENSE_POINTS",
    "ActuatorSet",
    "KnownActuator",
    "LowpassFamily",
    "NormBall",
    "WeightedSet",
    "sup_over_frequency",
]

#: log-spaced points of the frequency grid of every set predicate (before refinement).
DENSE_POINTS = 2000
#: decades of the grid beyond the smallest and the largest pole/zero magnitude.
GRID_DECADES = 3.0


def sup_over_frequency(f: Callable[[np.ndarray], np.ndarray], lo: float, hi: float, *,
                       points: int = DENSE_POINTS) -> tuple[float, float]:
    """sup of a real function of ω on [lo, hi]: ``aw.core.frequency.sup_over_frequency`` on a
    log grid of ``points`` frequencies, a ``nan`` value counting as unbounded (+∞).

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
    grid = np.logspace(math.log10(lo), math.log10(hi), points)

    def g(w: np.ndarray) -> np.ndarray:
        v = np.asarray(f(w), dtype=float)
        return np.where(np.isnan(v), np.inf, v)

    peak = core_sup(g, grid)
    return peak.value, peak.omega


def _response(channel: Channels, w: np.ndarray) -> np.ndarray:
    """Δ(jω) of a one-channel ``Channels`` (``Channels.frequency_response``), shape (N,)."""
    return channel.frequency_response(w)[:, 0]


def _grid_range(channels: Sequence[Channels]) -> tuple[float, float]:
    """The grid around every pole and zero magnitude of the one-channel systems."""
    mags = np.abs(np.concatenate([r for ch in channels for r in (ch.zeros(0), ch.poles(0))]))
    mags = mags[mags > 0]
    if mags.size == 0:
        return 10.0 ** -GRID_DECADES, 10.0 ** GRID_DECADES
    return float(mags.min()) * 10.0 ** -GRID_DECADES, float(mags.max()) * 10.0 ** GRID_DECADES


def _limit_inf(channel: Channels) -> complex:
    """Δ(j∞) of a one-channel ``Channels``: the ratio of the leading coefficients if
    biproper, else 0."""
    num, den = channel.channels[0]
    return complex(num[0] / den[0]) if len(num) == len(den) else 0.0


def _at_dc(channel: Channels) -> complex:
    """Δ(0) of a one-channel ``Channels``."""
    return complex(_response(channel, np.zeros(1))[0])


class ActuatorSet(ABC):
    """A set of diagonal actuators, decided channel by channel.

    ``ratio(actuator)`` is the largest channel's deviation relative to the set's bound (< 1
    or ≤ 1 inside, see ``contains``); ``default_samplers(inside)`` the samplers
    :func:`falsify` uses when none are given.
    """

    m: int | None = None

    @abstractmethod
    def channel_ratio(self, channel: Channels, i: int) -> float:
        """The deviation of channel i (``channel``, a one-channel ``Channels``) relative to
        the bound (sup over ω)."""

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
        return max(self.channel_ratio(actuator.system.channel(i), i)
                   for i in range(actuator.m))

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

    def channel_ratio(self, channel: Channels, i: int) -> float:
        lo, hi = _grid_range([channel])
        peak, _ = sup_over_frequency(lambda w: np.abs(_response(channel, w) - 1.0), lo, hi)
        peak = max(peak, abs(_at_dc(channel) - 1.0), abs(_limit_inf(channel) - 1.0))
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
#: a weight as stored: a monic one-channel ``Channels`` or a callable ``ω -> |W(jω)|``.
StoredWeight = Channels | Callable[[np.ndarray], np.ndarray]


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
                try:
                    ws.append(monic(Channels(((num, den),))))
                except AWInputError as exc:
                    raise AWInputError(f"WeightedSet: weight {i}: {exc}") from None
        if not ws:
            raise AWInputError("WeightedSet: needs one weight per channel")
        object.__setattr__(self, "weights", tuple(ws))
        object.__setattr__(self, "m", len(ws))

    def _magnitude(self, i: int, w: np.ndarray) -> np.ndarray:
        wt = self.weights[i]
        if callable(wt):
            return np.abs(np.asarray(wt(w), dtype=float)).reshape(w.shape)
        return wt.magnitude(w)[:, 0]

    def channel_ratio(self, channel: Channels, i: int) -> float:
        wt = self.weights[i]
        k = self.k

        def ratio(w: np.ndarray) -> np.ndarray:
            dev = np.abs(_response(channel, w) - 1.0)
            bound = k * self._magnitude(i, w)
            with np.errstate(divide="ignore", invalid="ignore"):
                r = dev / bound
            return np.where(dev == 0, 0.0, r)

        if callable(wt):
            lo, hi = _grid_range([channel])
            lo, hi = min(lo, 1e-3), max(hi, 1e6)
            return sup_over_frequency(ratio, lo, hi)[0]
        lo, hi = _grid_range([channel, wt])
        peak = sup_over_frequency(ratio, lo, hi)[0]
        for dev, bnd in ((abs(_at_dc(channel) - 1.0), k * abs(_at_dc(wt))),
                         (abs(_limit_inf(channel) - 1.0), k * abs(_limit_inf(wt)))):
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
        ws = [w.as_json()["channels"][0] if not callable(w) else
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

    def channel_ratio(self, channel: Channels, i: int) -> float:
        known = self.actuator.system.channel(i)
        lo, hi = _grid_range([channel, known])

        def deviation(w: np.ndarray) -> np.ndarray:
            ref = _response(known, w)
            return np.abs(_response(channel, w) - ref) / np.maximum(np.abs(ref), 1e-300)

        return sup_over_frequency(deviation, lo, hi)[0] / self.rtol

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

    def channel_ratio(self, channel: Channels, i: int) -> float:
        lp = lowpass_params(channel.channels[0])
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
