"""Samplers of random diagonal actuators, seeded by a ``numpy.random.Generator``; every
channel is drawn independently.

* :class:`LowpassSampler` — ``ω_n²/(s² + 2ζω_n s + ω_n²)``, ω_n log-uniform, ζ uniform;
* :class:`LagDelaySampler` — that low-pass × a first-order lag ``1/(τs + 1)`` × a Padé
  approximation (``control.pade``) of a dead time of a few ms;
* :class:`ProperSampler` — ``1 + γρF(s)``, F a random stable first/second-order system with
  ‖F‖∞ = 1 exactly, ρ uniform;
* :class:`PerChannelSampler` — one sampler per channel.

The default ranges keep every actuator pole below ~3000 rad/s (the bench-cost bound of the
``aw.study.falsify`` overview).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import control
import numpy as np

from aw.errors import AWInputError
from aw.study.falsify.actuators import Actuator

__all__ = [
    "LagDelaySampler",
    "LowpassSampler",
    "PerChannelSampler",
    "ProperSampler",
    "Sampler",
]

#: one drawn channel: (numerator, denominator) coefficients, highest power first.
Pair = tuple[np.ndarray, np.ndarray]


class Sampler(ABC):
    """Draws one actuator of m channels (each channel independently) from a Generator."""

    @abstractmethod
    def draw_channel(self, rng: np.random.Generator) -> tuple[Pair, dict]:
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

    def draw_channel(self, rng: np.random.Generator) -> tuple[Pair, dict]:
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

    def draw_channel(self, rng: np.random.Generator) -> tuple[Pair, dict]:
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

    def draw_channel(self, rng: np.random.Generator) -> tuple[Pair, dict]:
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

    def draw_channel(self, rng: np.random.Generator) -> tuple[Pair, dict]:  # pragma: no cover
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

    def draw_channel(self, rng: np.random.Generator) -> tuple[Pair, dict]:  # pragma: no cover
        raise NotImplementedError("PerChannelSampler draws whole actuators")

    def draw(self, rng: np.random.Generator, m: int) -> Actuator:
        if m != len(self.samplers):
            raise AWInputError(f"PerChannelSampler: {len(self.samplers)} samplers for {m} "
                               "channels")
        chans, params = zip(*(s.draw_channel(rng) for s in self.samplers), strict=True)
        kinds = {type(s).__name__ for s in self.samplers}
        return Actuator(tuple(chans), kinds.pop() if len(kinds) == 1 else "PerChannelSampler",
                        tuple(params))
