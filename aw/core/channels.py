"""Diagonal, per-channel SISO LTI systems: actuators Δ_act and frequency weights W(s).

One SISO transfer function per input channel, ``Δ = diag(num_i/den_i)``, coefficients
highest power first. The same description serves a known actuator (Fig. 4, e.g. the two
low-passes of eq. (31)) and a frequency weight of the description ``Δ_act = I + δ W``
(``aw.core.loop.LureLoop.with_weight``). The file format (ACT.json, WEIGHT.json) is::

    {"channels": [{"num": [...], "den": [...]}, ...]}

Every channel is validated: finite real coefficients, a non-zero leading denominator
coefficient, proper (deg num ≤ deg den) and stable (every root of den has Re < 0; zeros
are free, a zero at s = 0 — Δ̃ vanishing at DC, a weight of a unit-DC-gain actuator — is
allowed). Poles and zeros are not cancelled: an unstable root of den is refused even when
num shares it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike

from aw.core.linalg import balancing_transformation, format_eigenvalues
from aw.errors import AWInputError

__all__ = ["Channel", "Channels", "diagonal_statespace"]

#: one SISO channel: (numerator, denominator) coefficients, highest power first.
Channel = tuple[tuple[float, ...], tuple[float, ...]]


def _coefficients(value: Any, where: str, which: str) -> tuple[float, ...]:
    """A non-empty list of finite real numbers (JSON numbers or numpy floats; no bools)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple):
        raise AWInputError(f"{where}: \"{which}\" must be a list of numbers (coefficients, "
                           f"highest power first), got {type(value).__name__}")
    if len(value) == 0:
        raise AWInputError(f"{where}: \"{which}\" is empty")
    out = []
    for j, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
            raise AWInputError(f"{where}: \"{which}\" has a non-numeric coefficient {v!r} "
                               f"at position {j}")
        if not math.isfinite(float(v)):
            raise AWInputError(f"{where}: \"{which}\" has a non-finite coefficient {v!r} "
                               f"at position {j}")
        out.append(float(v))
    return tuple(out)


def _validate_channel(num: Any, den: Any, where: str) -> Channel:
    """Check one channel and return it normalised (leading zeros of num removed)."""
    n = _coefficients(num, where, "num")
    d = _coefficients(den, where, "den")
    if d[0] == 0.0:
        raise AWInputError(f"{where}: the leading denominator coefficient is 0 (give den "
                           "without leading zeros; an all-zero den is no transfer function)")
    first = next((j for j, v in enumerate(n) if v != 0.0), len(n) - 1)
    n = n[first:]  # leading zeros of num carry no information; a zero num stays (0.0,)
    if len(n) > len(d):
        raise AWInputError(f"{where}: improper, deg num = {len(n) - 1} > deg den = "
                           f"{len(d) - 1} (the channel must be proper)")
    if len(d) > 1:
        poles = np.roots(d)
        bad = poles[poles.real >= 0]
        if bad.size:
            raise AWInputError(f"{where}: unstable, pole(s) with Re ≥ 0: "
                               f"{format_eigenvalues(bad)} (every root of den must have "
                               "Re < 0)")
    return n, d


def _channel_statespace(num: tuple[float, ...], den: tuple[float, ...],
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A well-conditioned realisation (A, B, C, D) of one proper stable channel.

    Two steps, both similarity transformations (so the transfer function is unchanged up to
    rounding):

    1. Frequency scaling. With ``ω0 = |d_n/d_0|^(1/n)`` (the geometric mean of the pole
       magnitudes) the controllable companion form is written in the states
       ``y^(k)/ω0^k`` (k = 0 … n−1 of the normalised channel), so that A = ω0 Â with Â
       the companion matrix of the monic polynomial in ŝ = s/ω0, whose coefficients are of
       order one. For a second-order low-pass ω_n²/(s² + 2ζω_n s + ω_n²) this is
       A = ω_n [[0, 1], [−1, −2ζ]]: the (output, rate/ω_n) states of
       ``aw.bench.uncertainty.ActuatorDynamics.statespace`` up to the scaling of the rate.
    2. Square-root balancing of (A, B, C) (``aw.core.linalg.balancing_transformation``): equal,
       diagonal Gramians, the realisation whose conditioning does not depend on how input
       and output are scaled. It falls back to a diagonal balancing of A when the channel
       is not minimal (a pole cancelled by a zero; the Gramians are then singular).
    """
    d0 = den[0]
    nd = len(den) - 1
    num_p = np.concatenate([np.zeros(len(den) - len(num)), np.asarray(num)]) / d0
    den_p = np.asarray(den) / d0  # monic
    D = np.array([[num_p[0]]])
    if nd == 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), D
    # strictly proper remainder: num_p − D den_p, coefficients of s^(n−1) … s^0
    rem = (num_p - num_p[0] * den_p)[1:]
    w0 = abs(den_p[-1]) ** (1.0 / nd) if den_p[-1] != 0.0 else 1.0
    if not np.isfinite(w0) or w0 <= 0.0:
        w0 = 1.0
    a_hat = den_p[1:] / w0 ** np.arange(1, nd + 1)  # monic coefficients in ŝ
    c_hat = rem / w0 ** np.arange(1, nd + 1)        # remainder in ŝ (times 1/ω0 overall)
    # controllable companion form in ŝ: states ŷ, dŷ/dŝ, … ; x_k(t) = ŝ^k ↔ y^(k)/ω0^k
    Ahat = np.zeros((nd, nd))
    Ahat[:-1, 1:] = np.eye(nd - 1)
    Ahat[-1, :] = -a_hat[::-1]
    A = w0 * Ahat
    B = np.zeros((nd, 1))
    B[-1, 0] = w0
    C = c_hat[::-1].reshape(1, nd)
    T, _ = balancing_transformation(A, B, C)
    Ti = np.linalg.inv(T)
    return Ti @ A @ T, Ti @ B, C @ T, D


@dataclass(frozen=True)
class Channels:
    """A diagonal m × m SISO LTI system ``diag(num_i(s)/den_i(s))``, validated on
    construction (see the module docstring).

    Used for the actuator Δ_act of Fig. 4 (eq. (31) is two second-order low-passes) and for
    the weight W(s) of ``Δ_act = I + δ W`` (``aw.study.weights``).

    Attributes
    ----------
    channels : tuple of (num, den)
        One pair per channel, float coefficients, highest power first; num without leading
        zeros.

    Examples
    --------
    >>> act = Channels(([[250000.0], [1.0, 400.0, 250000.0]],))
    >>> act.m, act.statespace().nstates
    (1, 2)
    >>> float(abs(act.frequency_response([0.0])[0, 0]))
    1.0
    """

    channels: tuple[Channel, ...]

    def __post_init__(self) -> None:
        raw = self.channels
        if isinstance(raw, np.ndarray) or not isinstance(raw, Sequence) or isinstance(raw, str):
            raise AWInputError("channels must be a sequence of (num, den) pairs")
        if len(raw) == 0:
            raise AWInputError("channels: at least one channel is needed")
        out = []
        for i, ch in enumerate(raw):
            where = f"channel {i + 1}"
            if isinstance(ch, dict):
                ch = _pair_from_object(ch, where)
            if not isinstance(ch, Sequence) or isinstance(ch, str) or len(ch) != 2:
                raise AWInputError(f"{where}: must be a (num, den) pair")
            out.append(_validate_channel(ch[0], ch[1], where))
        object.__setattr__(self, "channels", tuple(out))

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_json(cls, obj: Any, what: str, m: int | None = None) -> Channels:
        """Build from the parsed JSON object ``{"channels": [{"num": …, "den": …}, …]}``.

        Parameters
        ----------
        obj : Any
            The parsed JSON value (``json.load``).
        what : str
            How the errors name it, e.g. ``"actuator file 'ACT.json'"``.
        m : int, optional
            The required channel count (the loop's inputs); ``None``: any.

        Returns
        -------
        Channels
            The validated channels, in the file's order.

        Raises
        ------
        AWInputError
            One line naming ``what``, the channel index (from 1) and the problem: not an
            object, a missing or unknown key, a wrong channel count, or a channel that is
            not finite, proper and stable.

        Examples
        --------
        >>> Channels.from_json({"channels": [{"num": [1.0], "den": [1.0, 1.0]}]}, "W").m
        1
        """
        if not isinstance(obj, dict):
            raise AWInputError(f"{what} must hold a JSON object {{\"channels\": [...]}}, got "
                               f"{_json_type(obj)}")
        if "channels" not in obj:
            raise AWInputError(f"{what} has no \"channels\" list")
        extra = sorted(set(obj) - {"channels"})
        if extra:
            raise AWInputError(f"{what} has unknown key(s) {', '.join(extra)}")
        chans = obj["channels"]
        if not isinstance(chans, list):
            raise AWInputError(f"{what}: \"channels\" must be a list of {{\"num\", \"den\"}} "
                               f"objects, got {_json_type(chans)}")
        if len(chans) == 0:
            raise AWInputError(f"{what}: \"channels\" is empty")
        if m is not None and len(chans) != m:
            raise AWInputError(f"{what} has {len(chans)} channel(s) but the loop has {m} "
                               "input(s): one channel per input is needed")
        pairs = []
        for i, ch in enumerate(chans):
            where = f"{what}, channel {i + 1}"
            pairs.append(_validate_channel(*_pair_from_object(ch, where), where))
        return cls(tuple(pairs))

    def check_count(self, m: int, what: str = "channels") -> Channels:
        """``self`` when it has ``m`` channels, else ``AWInputError`` naming ``what``.

        Parameters
        ----------
        m : int
            The required number of channels (the loop's inputs).
        what : str, optional
            How the error names the channels, e.g. ``"actuator file 'ACT.json'"``.

        Returns
        -------
        Channels
            ``self``, unchanged.

        Raises
        ------
        AWInputError
            The number of channels is not ``m``.
        """
        if self.m != m:
            raise AWInputError(f"{what} has {self.m} channel(s) but the loop has {m} "
                               "input(s): one channel per input is needed")
        return self

    # ------------------------------------------------------------------ properties

    @property
    def m(self) -> int:
        """Number of channels (inputs = outputs).

        Returns
        -------
        int
        """
        return len(self.channels)

    def poles(self, i: int) -> np.ndarray:
        """Roots of channel ``i``'s denominator (0-based index).

        Parameters
        ----------
        i : int
            Channel index, from 0.

        Returns
        -------
        numpy.ndarray
            The poles [rad/s] (``numpy.roots``, complex or real), all with Re < 0; empty for
            a static channel.

        Examples
        --------
        >>> np.sort(Channels(([[1.0], [1.0, 3.0, 2.0]],)).poles(0).real).round(9).tolist()
        [-2.0, -1.0]
        """
        den = self.channels[i][1]
        return np.roots(den) if len(den) > 1 else np.zeros(0, dtype=complex)

    def zeros(self, i: int) -> np.ndarray:
        """Roots of channel ``i``'s numerator (0-based index; none for a zero channel).

        Parameters
        ----------
        i : int
            Channel index, from 0.

        Returns
        -------
        numpy.ndarray
            The zeros [rad/s] (``numpy.roots``), of any sign; empty when the numerator is a
            constant.
        """
        num = self.channels[i][0]
        return np.roots(num) if len(num) > 1 else np.zeros(0, dtype=complex)

    def channel_statespace(self, i: int,
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of channel ``i`` (0-based): the frequency-scaled, balanced
        realisation of ``_channel_statespace`` (B is n × 1, C is 1 × n, D is 1 × 1).

        Parameters
        ----------
        i : int
            Channel index, from 0.

        Returns
        -------
        (A, B, C, D) : tuple of numpy.ndarray
            With n = deg den states (n = 0 for a static channel: A is 0 × 0).
        """
        return _channel_statespace(*self.channels[i])

    def statespace(self) -> control.StateSpace:
        """The diagonal m × m ``control.StateSpace``, each channel a frequency-scaled,
        balanced realisation (``channel_statespace``; the frequency response equals
        ``num_i/den_i`` up to rounding).

        Returns
        -------
        control.StateSpace
            Block-diagonal A, B, C and diagonal D; states ordered by channel.
        """
        return diagonal_statespace([self.channel_statespace(i) for i in range(self.m)])

    def frequency_response(self, omegas: ArrayLike) -> np.ndarray:
        """``num_i(jω)/den_i(jω)`` per channel: shape ``(len(omegas), m)``, complex.

        Evaluated from the coefficients (Horner's rule, ``numpy.polyval``).

        Parameters
        ----------
        omegas : array_like
            Frequencies ω [rad/s]; a scalar is one frequency.

        Returns
        -------
        numpy.ndarray
            Complex, ``(len(omegas), m)``: row k holds every channel at ``omegas[k]``.
        """
        s = 1j * np.atleast_1d(np.asarray(omegas, dtype=float))
        return np.column_stack([np.polyval(n, s) / np.polyval(d, s) for n, d in self.channels])

    def magnitude(self, omegas: ArrayLike) -> np.ndarray:
        """``|num_i(jω)/den_i(jω)|``, shape ``(len(omegas), m)`` (for a weight, |W_i(jω)|).

        Parameters
        ----------
        omegas : array_like
            Frequencies ω [rad/s]; a scalar is one frequency.

        Returns
        -------
        numpy.ndarray
            Real, non-negative, ``(len(omegas), m)``.
        """
        return np.abs(self.frequency_response(omegas))

    def deviation(self, omegas: ArrayLike) -> np.ndarray:
        """``|Δ_i(jω) − 1|`` per channel, shape ``(len(omegas), m)``: for an actuator Δ_act,
        the magnitude of Δ̃ = Δ_act − I of eq. (15), channel by channel (book appendix,
        :ref:`app-bench-assumptions`, eq. app-eq-deviation for a low-pass).

        Parameters
        ----------
        omegas : array_like
            Frequencies ω [rad/s]; a scalar is one frequency.

        Returns
        -------
        numpy.ndarray
            Real, non-negative, ``(len(omegas), m)``.

        Examples
        --------
        >>> Channels(([[1.0], [1.0, 1.0]],)).deviation([0.0, 1.0]).round(4).tolist()
        [[0.0], [0.7071]]
        """
        s = 1j * np.atleast_1d(np.asarray(omegas, dtype=float))
        return np.column_stack([np.abs((np.polyval(n, s) - np.polyval(d, s)) / np.polyval(d, s))
                                for n, d in self.channels])

    def channel(self, i: int) -> Channels:
        """Channel ``i`` (0-based) alone, as a one-channel ``Channels``.

        Parameters
        ----------
        i : int
            Channel index, from 0.

        Returns
        -------
        Channels
            With ``m == 1``.
        """
        return Channels((self.channels[i],))

    # ------------------------------------------------------------------ JSON

    def as_json(self) -> dict:
        """``{"channels": [{"num": [...], "den": [...]}, ...]}`` (ACT.json / WEIGHT.json).

        Returns
        -------
        dict
            JSON-serialisable; ``Channels.from_json`` of it gives the same channels.
        """
        return {"channels": [{"num": list(n), "den": list(d)} for n, d in self.channels]}


def diagonal_statespace(blocks: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray,
                                                np.ndarray]]) -> control.StateSpace:
    """The diagonal m × m ``control.StateSpace`` of m SISO realisations.

    Parameters
    ----------
    blocks : sequence of (A, B, C, D)
        One SISO realisation per channel (B n_i × 1, C 1 × n_i, D 1 × 1).

    Returns
    -------
    control.StateSpace
        Block-diagonal A, B, C and diagonal D; states ordered by channel.
    """
    sizes = [b[0].shape[0] for b in blocks]
    ns, m = sum(sizes), len(blocks)
    A, B, C = np.zeros((ns, ns)), np.zeros((ns, m)), np.zeros((m, ns))
    D = np.zeros((m, m))
    k = 0
    for i, (Ai, Bi, Ci, Di) in enumerate(blocks):
        r = slice(k, k + sizes[i])
        A[r, r], B[r, i], C[i, r], D[i, i] = Ai, Bi[:, 0], Ci[0, :], Di[0, 0]
        k += sizes[i]
    return control.ss(A, B, C, D)


def _json_type(v: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
            type(None): "null"}.get(type(v), "a number")


def _pair_from_object(ch: Any, where: str) -> tuple[Any, Any]:
    if not isinstance(ch, dict):
        raise AWInputError(f"{where}: must be an object {{\"num\": [...], \"den\": [...]}}, "
                           f"got {_json_type(ch)}")
    missing = [k for k in ("num", "den") if k not in ch]
    if missing:
        raise AWInputError(f"{where}: lacks {' and '.join(missing)}")
    extra = sorted(set(ch) - {"num", "den"})
    if extra:
        raise AWInputError(f"{where}: unknown key(s) {', '.join(extra)}")
    return ch["num"], ch["den"]
