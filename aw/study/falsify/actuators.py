"""The diagonal actuator Δ_act = diag(num_i/den_i) of a falsification run, with the parameters
it was drawn from.

:class:`Actuator` holds an ``aw.core.channels.Channels`` (validation, frequency response,
deviation, JSON) plus its ``kind`` and drawn ``params``. Its only own behaviour is the
realisation of a second-order low-pass in the (output, rate) states of
``aw.bench.uncertainty``, so that eq. (31) as an Actuator reproduces
``Bench.actuator_uncertainty`` bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
from numpy.typing import ArrayLike

from aw.core.channels import Channel, Channels, diagonal_statespace
from aw.errors import AWInputError

__all__ = ["Actuator", "monic"]


def monic(channels: Channels) -> Channels:
    """``channels`` with every denominator scaled to a leading coefficient of 1 (num alike).

    The sets and samplers of ``aw.study.falsify`` work on monic channels: the low-pass test
    (:func:`lowpass_params`) reads ω_n² from the constant coefficient, and the records
    (``Actuator.as_dict``) are stored monic.
    """
    if all(d[0] == 1.0 for _, d in channels.channels):
        return channels
    return Channels(tuple((tuple(np.asarray(n) / d[0]), tuple(np.asarray(d) / d[0]))
                          for n, d in channels.channels))


def lowpass_params(channel: Channel) -> tuple[float, float, float] | None:
    """(gain, ω_n, ζ) if a monic channel is k ω²/(s² + 2ζω s + ω²) (complex or real poles),
    else ``None``."""
    num, den = channel
    if len(den) != 3 or len(num) != 1 or den[2] <= 0:
        return None
    wn = math.sqrt(den[2])
    return float(num[0] / den[2]), wn, float(den[1] / (2.0 * wn))


@dataclass(frozen=True, eq=False)
class Actuator:
    """A diagonal actuator Δ_act = diag(num_i/den_i), proper and stable in every channel.

    Parameters
    ----------
    channels : Channels or sequence of (num, den)
        One SISO transfer function per input channel, coefficients highest power first.
        Validated by ``aw.core.channels.Channels`` and stored monic (every den with leading
        coefficient 1); afterwards ``channels`` is the tuple of (num, den) float tuples.
    kind : str
        How it was made (the sampler's name, ``"known"``, ``"custom"``).
    params : tuple of dict
        The parameters of each channel (ω_n, ζ, τ, dead time, …) for the record.

    Attributes
    ----------
    system : Channels
        The validated, monic channels: frequency response, deviation, poles, JSON.

    Raises
    ------
    AWInputError
        No channel, a channel improper, unstable or with non-finite coefficients (the
        messages of ``aw.core.channels.Channels``), or a parameter record count that differs
        from the channel count.
    """

    channels: tuple[Channel, ...]
    kind: str = "custom"
    params: tuple[dict, ...] = ()
    system: Channels = field(init=False, repr=False)

    def __post_init__(self) -> None:
        raw = self.channels
        system = monic(raw if isinstance(raw, Channels) else Channels(tuple(raw)))
        object.__setattr__(self, "system", system)
        object.__setattr__(self, "channels", system.channels)
        params = tuple(self.params) or tuple({} for _ in system.channels)
        if len(params) != system.m:
            raise AWInputError(f"actuator: {len(params)} parameter records for "
                               f"{system.m} channels")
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
        return self.system.m

    def freqresp(self, w: ArrayLike) -> np.ndarray:
        """Δ_i(jω) per channel, (m, N) complex (``Channels.frequency_response``, transposed)."""
        return self.system.frequency_response(w).T

    def deviation(self, w: ArrayLike) -> np.ndarray:
        """|Δ_i(jω) − 1| per channel, (m, N) (``Channels.deviation``, transposed)."""
        return self.system.deviation(w).T

    def channel_statespace(self, i: int) -> tuple[np.ndarray, ...]:
        """(A, B, C, D) of channel i: (output, rate) states for a second-order low-pass,
        ``Channels.channel_statespace`` (frequency-scaled, balanced) otherwise.

        The low-pass is the one special case, kept here rather than in
        ``Channels.statespace``: the bench's ``aw.bench.uncertainty.ActuatorDynamics``
        realises eq. (31) in (output, rate) states, and chapter 5 and the tests compare an
        Actuator's eq. (31) with ``Bench.actuator_uncertainty`` bit for bit. ``Channels``
        (CLI actuators, weights, ``aw.study``) keeps its balanced realisation, which scales
        the rate by 1/ω_n and is not bit-identical to the bench's.
        """
        num, _ = self.channels[i]
        lp = lowpass_params(self.channels[i])
        if lp is not None:
            _, wn, z = lp
            return (np.array([[0.0, 1.0], [-wn * wn, -2.0 * z * wn]]),
                    np.array([[0.0], [num[0]]]), np.array([[1.0, 0.0]]), np.zeros((1, 1)))
        return self.system.channel_statespace(i)

    def statespace(self) -> control.StateSpace:
        """The diagonal m × m ``control.StateSpace`` (channel states stacked in order)."""
        return diagonal_statespace([self.channel_statespace(i) for i in range(self.m)])

    def poles(self) -> np.ndarray:
        """All poles (every channel's)."""
        return np.concatenate([self.system.poles(i) for i in range(self.m)])

    def fastest_pole(self) -> float:
        """Largest pole modulus [rad/s] (it sets the simulator's default step)."""
        p = self.poles()
        return float(np.max(np.abs(p))) if p.size else 0.0

    def as_dict(self) -> dict:
        """``{"kind", "params", "channels": [{"num": [...], "den": [...]}, ...]}`` (the
        ACT.json shape of ``Channels.as_json``, plus the record)."""
        return {"kind": self.kind, "params": [dict(p) for p in self.params],
                **self.system.as_json()}
