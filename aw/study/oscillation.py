"""Does a simulated loop sustain an oscillation (a limit cycle) or diverge? One test, defined once.

``sustained_oscillation(result)`` reads the tail of a :class:`aw.sim.traces.SimulationResult` —
after the reference's last change — and returns an :class:`OscillationVerdict` with the
numbers it rests on. Every place that asks "is there a limit cycle?" (the falsification of
actuator certificates, ``aw.study.falsify``; the claim tests and the sweep) uses this
function, so the criterion below is the package's single definition.

The criterion
-------------
Let ``T`` be the end of the run and ``t_change`` the time of the reference's last change.
The two windows are ``W1 = [T − 2w, T − w]`` and ``W2 = [T − w, T]`` (``w`` = ``window``);
both must lie after ``t_change``. For every output ``y_i`` (and every plant input ``u_p,j``)
the signal in each window is detrended by its least-squares line and

* ``p2p_k`` — max − min of the detrended signal in window ``W_k``;
* ``ratio = p2p_2 / p2p_1`` — the decay over one window;
* ``crossings`` — sign changes of the tail ``W1 ∪ W2`` about its own least-squares line,
  counted with a hysteresis band of ``HYSTERESIS`` (5 %) × the larger of its largest
  deviation and the threshold;
* ``frequency`` — the peak of the FFT of the detrended, Hann-windowed tail [Hz].

A channel **sustains an oscillation** when ``p2p_2 ≥ threshold``, ``ratio ≥ DECAY_RATIO``
and ``crossings ≥ MIN_CROSSINGS``. It is **growing** when the raw (not detrended) peak-to-peak
of W2 is ≥ threshold and at least ``GROWTH_RATIO`` times that of W1. The loop **diverged**
when any trace is non-finite or any channel grows. ``detected`` (and ``bool(verdict)``) is
"sustained or diverged".

Thresholds and their reasons
----------------------------
``AMPLITUDE_FRACTION = 0.01`` — the threshold is 1 % of the channel's range: for an output
the range of its reference over the run (a property of the manoeuvre, not of the response
being judged; the range of the output itself when the reference is constant), for a plant
input ``input_range`` (e.g. the saturation span) or the range of ``u_p`` over the run. On the
bench's Fig. 7/8 manoeuvre (scaled units) that is 0.0056 = 1.65 Nm of shaft torque and
0.006 = 6 rpm of speed: at the resolution of a test-bench torque and speed trace, and below
the ripple an operator would call an oscillation.

``DECAY_RATIO = 0.5`` — a mode ``e^{σt}`` shrinks by ``e^{σw}`` over one window. The bench's
slowest closed-loop pole (unsaturated loop of eq. 9, independent of L) is σ = −0.820 s⁻¹, so
over the default window ``w = 1.5 s`` it shrinks to ``e^{−1.23} = 0.29``: a factor 1.7 below
the threshold 0.5; every faster mode shrinks more. The simulated Fig.-8 tails of the three
designs (with and without eq. 31) decay with ratio 0.29, the slowest pole's value, and are
judged not oscillating. A ratio ≥ 0.5 means a decay rate |σ| ≤ ln 2 / w = 0.46 s⁻¹, slower than
any mode of the bench's nominal loop: an oscillation that is not dying out on the run's time
scale.

``DEFAULT_WINDOW = 1.5 s`` — with Fig. 7/8's last reference change at 7 s and the run ending at
12 s, W1 starts 2 s after the change: by then the slowest mode's transient has shrunk by
``e^{−0.82·2} = 0.19``, so it does not mask a small limit cycle in W1.

``MIN_CROSSINGS = 4`` — two full periods in the tail ``2w``: the lowest frequency the test can
see is ``2/(2w) = 0.67 Hz`` (4.2 rad/s) for the default window, below the bench's slowest
oscillatory closed-loop mode (−6.67 ± 6.0j, 6 rad/s) and far below the actuator modes of
eq. (31) (500, 1000 rad/s; the traces' 2 ms sampling resolves up to 1571 rad/s). It also
rejects a slow monotone creep: an exponential minus its least-squares line is convex or
concave and crosses that line at most twice. This matters on the bench: an actuator inside
the robust design's ball (dynamometer DC gain 0.69) moves the slowest pole to −0.45 s⁻¹,
whose Fig.-8 speed tail decays with ratio 0.60 ≥ 0.5 at 17 rpm detrended p2p; it crosses its
trend twice and is (rightly) judged not oscillating.

``GROWTH_RATIO = 2 = 1 / DECAY_RATIO`` — an envelope that doubles per window (σ ≥ 0.46 s⁻¹
for the default window) is growing, the mirror image of the decay threshold.

For a loop other than the bench choose ``window`` from its own slowest closed-loop pole:
``w ≥ ln(1/DECAY_RATIO) / |σ|`` with a margin (:func:`window_for_decay`), and long enough to
hold two periods of the slowest oscillation to be detected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike

from aw.errors import AWInputError
from aw.sim.traces import SimulationResult

__all__ = [
    "AMPLITUDE_FRACTION",
    "DECAY_RATIO",
    "DEFAULT_WINDOW",
    "GROWTH_RATIO",
    "HYSTERESIS",
    "MIN_CROSSINGS",
    "ChannelOscillation",
    "OscillationVerdict",
    "last_reference_change",
    "sustained_oscillation",
    "window_for_decay",
]

#: threshold on the detrended peak-to-peak of the last window, relative to the channel's range.
AMPLITUDE_FRACTION = 0.01
#: p2p(last window) / p2p(previous window) at or above which an oscillation is not decaying.
DECAY_RATIO = 0.5
#: raw p2p ratio at or above which the envelope is growing (diverging).
GROWTH_RATIO = 2.0
#: window length [s] for the bench's Fig. 7/8 runs (module docstring).
DEFAULT_WINDOW = 1.5
#: sign changes about the tail's trend needed: two full periods in the two windows.
MIN_CROSSINGS = 4
#: hysteresis band of the crossing count, relative to max(largest deviation, threshold).
HYSTERESIS = 0.05
#: the bench's slowest closed-loop pole [1/s] (unsaturated loop of eq. 9; documentation).
BENCH_SLOWEST_POLE = -0.820


@dataclass(frozen=True)
class ChannelOscillation:
    """The numbers of one channel (an output ``y_i`` or a plant input ``u_p,j``).

    Attributes
    ----------
    signal : str
        ``"y"`` or ``"u_p"``.
    index : int
        Column of the signal.
    label : str
        Channel name (from the result's labels, or ``"y[i]"``).
    p2p : tuple of float
        Detrended peak-to-peak in W1 and W2.
    raw_p2p : tuple of float
        Peak-to-peak (max − min, no detrending) in W1 and W2.
    ratio : float
        ``p2p[1] / p2p[0]`` (``inf`` when ``p2p[0] = 0 < p2p[1]``, ``0`` when both vanish).
    raw_ratio : float
        The same for ``raw_p2p``.
    threshold : float
        ``AMPLITUDE_FRACTION`` × the channel's range.
    crossings : int
        Sign changes of the tail about its least-squares line (with hysteresis).
    frequency : float
        Dominant frequency of the detrended tail [Hz] (FFT peak; ``nan`` for a flat tail).
    sustained : bool
        ``p2p[1] ≥ threshold``, ``ratio ≥ DECAY_RATIO`` and ``crossings ≥ MIN_CROSSINGS``.
    growing : bool
        ``raw_p2p[1] ≥ threshold`` and ``raw_ratio ≥ GROWTH_RATIO``.
    """

    signal: str
    index: int
    label: str
    p2p: tuple[float, float]
    raw_p2p: tuple[float, float]
    ratio: float
    raw_ratio: float
    threshold: float
    crossings: int
    frequency: float
    sustained: bool
    growing: bool

    @property
    def relative_amplitude(self) -> float:
        """``p2p[1] / threshold`` (how far above the threshold the last window is)."""
        return self.p2p[1] / self.threshold if self.threshold > 0 else math.inf

    def as_dict(self) -> dict:
        """JSON-ready numbers."""
        return {"signal": self.signal, "index": self.index, "label": self.label,
                "p2p": list(self.p2p), "raw_p2p": list(self.raw_p2p), "ratio": self.ratio,
                "raw_ratio": self.raw_ratio, "threshold": self.threshold,
                "crossings": self.crossings, "frequency": self.frequency,
                "sustained": self.sustained, "growing": self.growing}


@dataclass(frozen=True)
class OscillationVerdict:
    """Whether the loop sustains an oscillation or diverges at the end of a run.

    ``bool(verdict)`` is ``verdict.detected``.

    Attributes
    ----------
    sustained : bool
        Some channel sustains an oscillation (a limit cycle, or a growing oscillation).
    diverged : bool
        A trace is non-finite, or some channel's envelope grows.
    t_change : float
        Time of the reference's last change [s] (given or detected).
    windows : tuple of tuple of float
        ``((T − 2w, T − w), (T − w, T))``.
    channels : tuple of ChannelOscillation
        Every channel judged (empty when the traces are non-finite).
    frequency : float
        Dominant frequency [Hz] of the deciding channel (the sustained channel furthest above
        its threshold; of all channels when none is sustained); ``nan`` when none.
    reason : str
        One line: what decided.
    """

    sustained: bool
    diverged: bool
    t_change: float
    windows: tuple[tuple[float, float], tuple[float, float]]
    channels: tuple[ChannelOscillation, ...] = field(default_factory=tuple)
    frequency: float = math.nan
    reason: str = ""

    @property
    def detected(self) -> bool:
        """A sustained oscillation or a divergence."""
        return self.sustained or self.diverged

    def __bool__(self) -> bool:
        return self.detected

    @property
    def omega(self) -> float:
        """``2π · frequency`` [rad/s]."""
        return 2.0 * math.pi * self.frequency

    def tail_p2p(self, signal: str = "y") -> tuple[float, ...]:
        """Raw peak-to-peak of each channel of ``signal`` in the last window."""
        return tuple(c.raw_p2p[1] for c in self.channels if c.signal == signal)

    def as_dict(self) -> dict:
        """JSON-ready numbers (non-finite floats as ``None``)."""
        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {"detected": self.detected, "sustained": self.sustained,
                "diverged": self.diverged, "t_change": self.t_change,
                "windows": [list(w) for w in self.windows],
                "frequency": num(self.frequency), "reason": self.reason,
                "channels": [{k: (num(v) if isinstance(v, float) else v)
                              for k, v in c.as_dict().items()} for c in self.channels]}


def window_for_decay(decay_rate: float, margin: float = 2.0) -> float:
    """Window length over which a mode ``e^{−decay_rate · t}`` shrinks by ``DECAY_RATIO^margin``.

    Parameters
    ----------
    decay_rate : float
        |Re λ| of the loop's slowest closed-loop pole [1/s], > 0.
    margin : float
        Safety factor on the exponent (2: the slowest mode shrinks to 0.25 per window).

    Returns
    -------
    float
        ``margin · ln(1/DECAY_RATIO) / decay_rate`` [s].

    Raises
    ------
    AWInputError
        ``decay_rate`` or ``margin`` not > 0.
    """
    if not decay_rate > 0 or not margin > 0:
        raise AWInputError(f"window_for_decay: decay_rate and margin must be > 0, got "
                           f"{decay_rate}, {margin}")
    return margin * math.log(1.0 / DECAY_RATIO) / decay_rate


def last_reference_change(t: np.ndarray, r: np.ndarray, *, rtol: float = 1e-9) -> float:
    """Time of the first sample from which the reference stays at its final value.

    Parameters
    ----------
    t : numpy.ndarray
        (N,) sample times.
    r : numpy.ndarray
        (N, p) reference samples.
    rtol : float
        A sample equals the final value when within ``rtol · (1 + |r_final|)``.

    Returns
    -------
    float
        ``t[k]`` for the smallest k with r constant on ``t[k:]`` (``t[0]`` for a constant
        reference).
    """
    r = np.asarray(r, dtype=float).reshape(len(t), -1)
    final = r[-1]
    differs = np.any(np.abs(r - final) > rtol * (1.0 + np.abs(final)), axis=1)
    idx = np.flatnonzero(differs)
    return float(t[0]) if idx.size == 0 else float(t[min(idx[-1] + 1, len(t) - 1)])


def _detrend(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """x less its least-squares line (``scipy.signal.detrend``; the samples are the
    simulator's, uniform in t)."""
    if x.size < 2:
        return x - x.mean() if x.size else x
    return scipy.signal.detrend(x, type="linear")


def _ratio(a: float, b: float) -> float:
    """b / a with 0/0 = 0 and b/0 = inf."""
    if a > 0:
        return b / a
    return math.inf if b > 0 else 0.0


def _crossings(x: np.ndarray, threshold: float) -> int:
    """Sign changes of x about zero, ignoring samples inside the hysteresis band
    (``HYSTERESIS`` × the larger of x's largest deviation and the amplitude threshold, so
    rounding noise far below the threshold counts no crossing)."""
    if x.size == 0:
        return 0
    band = HYSTERESIS * max(float(np.max(np.abs(x))), threshold)
    if band <= 0:
        return 0
    s = np.sign(x[np.abs(x) > band])
    return int(np.count_nonzero(s[1:] != s[:-1]))


def _dominant_frequency(t: np.ndarray, x: np.ndarray) -> float:
    """Spectral peak [Hz] of the detrended x: ``scipy.signal.periodogram`` with a Hann window,
    zero-padded ×8, refined by a parabola through the amplitudes at the peak and its two
    neighbours."""
    if x.size < 8 or not np.any(x):
        return math.nan
    dt = float(np.median(np.diff(t)))
    n = x.size
    nfft = 8 * (1 << (n - 1).bit_length())
    f, power = scipy.signal.periodogram(x, fs=1.0 / dt, window=np.hanning(n), nfft=nfft,
                                        detrend=False, scaling="spectrum")
    spec = np.sqrt(power)  # amplitudes: the parabola's vertex does not depend on their scale
    lo = int(np.searchsorted(f, 0.5 / (n * dt)))  # below half a cycle over the tail: trend
    if lo >= spec.size - 1:
        return math.nan
    k = lo + int(np.argmax(spec[lo:]))
    if 0 < k < spec.size - 1:
        a, b, c = spec[k - 1], spec[k], spec[k + 1]
        den = a - 2.0 * b + c
        shift = 0.5 * (a - c) / den if den != 0 else 0.0
        return float(f[k] + shift * (f[1] - f[0]))
    return float(f[k])


def _ranges(given: ArrayLike | None, fallback: np.ndarray, name: str) -> np.ndarray:
    k = fallback.size
    if given is None:
        return fallback
    v = np.broadcast_to(np.asarray(given, dtype=float), (k,)).copy() if np.ndim(given) == 0 \
        else np.asarray(given, dtype=float).ravel()
    if v.size != k or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise AWInputError(f"sustained_oscillation: {name} must be {k} finite numbers > 0, "
                           f"got {given!r}")
    return v


def _channel(signal: str, index: int, label: str, t: np.ndarray, x: np.ndarray,
             w1: np.ndarray, w2: np.ndarray, threshold: float) -> ChannelOscillation:
    tail = w1 | w2
    d1, d2 = _detrend(t[w1], x[w1]), _detrend(t[w2], x[w2])
    p2p = (float(np.ptp(d1)), float(np.ptp(d2)))
    raw = (float(np.ptp(x[w1])), float(np.ptp(x[w2])))
    dt_tail = _detrend(t[tail], x[tail])
    ratio, raw_ratio = _ratio(*p2p), _ratio(*raw)
    crossings = _crossings(dt_tail, threshold)
    sustained = p2p[1] >= threshold and ratio >= DECAY_RATIO and crossings >= MIN_CROSSINGS
    growing = raw[1] >= threshold and raw_ratio >= GROWTH_RATIO
    return ChannelOscillation(signal, index, label, p2p, raw, float(ratio), float(raw_ratio),
                              float(threshold), crossings,
                              _dominant_frequency(t[tail], dt_tail), bool(sustained),
                              bool(growing))


def sustained_oscillation(result: SimulationResult, *, output: int | list[int] | None = None,
                          window: float | None = None, threshold: float = AMPLITUDE_FRACTION,
                          t_change: float | None = None, inputs: bool = True,
                          output_range: ArrayLike | None = None,
                          input_range: ArrayLike | None = None) -> OscillationVerdict:
    """Decide from a simulated trace whether the loop sustains an oscillation or diverges.

    The criterion and the reasons for its thresholds are in the module docstring.

    Parameters
    ----------
    result : SimulationResult
        A simulation (e.g. ``Study.simulate`` or ``aw.sim.simulate``).
    output : int or list of int, optional
        The outputs judged (default: all).
    window : float, optional
        Window length [s]; default ``DEFAULT_WINDOW`` (1.5 s, chosen for the bench).
    threshold : float
        Amplitude threshold as a fraction of each channel's range (default 1 %).
    t_change : float, optional
        Time of the reference's last change; default detected from ``result.r``
        (:func:`last_reference_change`).
    inputs : bool
        Also judge every plant input ``u_p`` (default ``True``).
    output_range : float or array_like, optional
        Range of each judged output; default the range of its reference over the run, or
        of the output itself where the reference is constant.
    input_range : float or array_like, optional
        Range of each plant input (e.g. ``upper − lower`` of the saturation); default the
        range of ``u_p`` over the run.

    Returns
    -------
    OscillationVerdict
        ``bool(verdict)`` is ``verdict.detected`` (sustained oscillation or divergence).

    Raises
    ------
    AWInputError
        ``window`` or ``threshold`` not > 0, an output index out of range, a range not > 0,
        or the two windows do not fit between the reference's last change and the end of
        the run (the run is too short to decide).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0.0, 12.0, 0.002)
    >>> y = np.sin(2 * np.pi * 3 * t)[:, None]
    >>> res = SimulationResult(t=t, r=np.zeros_like(y), y=y, u_c=y, u_p=y, x_c=y)
    >>> v = sustained_oscillation(res)
    >>> bool(v), round(v.frequency, 2)
    (True, 3.0)
    """
    w = DEFAULT_WINDOW if window is None else float(window)
    if not (math.isfinite(w) and w > 0) or not (math.isfinite(threshold) and threshold > 0):
        raise AWInputError(f"sustained_oscillation: window and threshold must be > 0, got "
                           f"{window!r}, {threshold!r}")
    t = np.asarray(result.t, dtype=float)
    y = np.asarray(result.y, dtype=float).reshape(t.size, -1)
    r = np.asarray(result.r, dtype=float).reshape(t.size, -1)
    up = np.asarray(result.u_p, dtype=float).reshape(t.size, -1)
    p = y.shape[1]
    outs = list(range(p)) if output is None else [output] if np.ndim(output) == 0 \
        else list(output)  # type: ignore[arg-type]
    for i in outs:
        if not (isinstance(i, int | np.integer) and 0 <= i < p):
            raise AWInputError(f"sustained_oscillation: output index {i!r} not in 0..{p - 1}")
    T = float(t[-1])
    tc = last_reference_change(t, r) if t_change is None else float(t_change)
    windows = ((T - 2.0 * w, T - w), (T - w, T))
    if windows[0][0] < tc - 1e-9 or windows[0][0] < t[0] - 1e-9:
        raise AWInputError(
            f"sustained_oscillation: two windows of {w:g} s need the reference constant over "
            f"the last {2 * w:g} s, but it last changes at t = {tc:g} s of a run ending at "
            f"{T:g} s (shorten the window or lengthen the run)")
    if not (np.isfinite(y).all() and np.isfinite(up).all()):
        bad = np.flatnonzero(~(np.isfinite(y).all(axis=1) & np.isfinite(up).all(axis=1)))
        return OscillationVerdict(False, True, tc, windows, (), math.nan,
                                  f"non-finite traces from t = {t[bad[0]]:g} s (diverged)")
    eps = 1e-9 * max(w, 1.0)
    w1 = (t >= windows[0][0] - eps) & (t <= windows[0][1] + eps)
    w2 = (t > windows[1][0] + eps) & (t <= windows[1][1] + eps)
    labels = result.labels or {}

    r_rng, y_rng = np.ptp(r, axis=0), np.ptp(y, axis=0)
    fallback = np.where(r_rng > 0, r_rng, np.where(y_rng > 0, y_rng, 1.0))[outs]
    out_rng = _ranges(output_range, fallback, "output_range")
    chans = []
    ylab = labels.get("y", [])
    for k, i in enumerate(outs):
        name = ylab[i] if i < len(ylab) else f"y[{i}]"
        chans.append(_channel("y", i, name, t, y[:, i], w1, w2, threshold * out_rng[k]))
    if inputs:
        u_rng = np.ptp(up, axis=0)
        in_rng = _ranges(input_range, np.where(u_rng > 0, u_rng, 1.0), "input_range")
        ulab = labels.get("u", [])
        for j in range(up.shape[1]):
            name = ulab[j] if j < len(ulab) else f"u_p[{j}]"
            chans.append(_channel("u_p", j, name, t, up[:, j], w1, w2, threshold * in_rng[j]))

    sustained = [c for c in chans if c.sustained]
    growing = [c for c in chans if c.growing]
    pool = sustained or chans
    lead = max(pool, key=lambda c: c.relative_amplitude) if pool else None
    freq = lead.frequency if lead is not None else math.nan
    if growing:
        g = max(growing, key=lambda c: c.raw_ratio)
        reason = (f"{g.label}: envelope grows ×{g.raw_ratio:.3g} per window "
                  f"(≥ {GROWTH_RATIO:g}), p2p {g.raw_p2p[1]:.3g} ≥ {g.threshold:.3g}")
    elif sustained:
        assert lead is not None
        reason = (f"{lead.label}: p2p {lead.p2p[1]:.3g} ≥ {lead.threshold:.3g}, decay ratio "
                  f"{lead.ratio:.3g} ≥ {DECAY_RATIO:g}, {lead.crossings} crossings, "
                  f"{lead.frequency:.3g} Hz")
    elif lead is not None:
        reason = (f"none sustained; largest {lead.label}: p2p {lead.p2p[1]:.3g} "
                  f"(threshold {lead.threshold:.3g}), decay ratio {lead.ratio:.3g}, "
                  f"{lead.crossings} crossings")
    else:
        reason = "no channel judged"
    return OscillationVerdict(bool(sustained), bool(growing), tc, windows, tuple(chans), freq,
                              reason)
