"""The unmodelled actuator dynamics Δ_act of eq. (31) and the norm ‖Δ̃_act‖∞ = ‖Δ_act − I‖∞."""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from aw.bench.parameters import entry
from aw.errors import AWInputError

__all__ = ["ActuatorDynamics", "delta_tilde_hinf", "lowpass_deviation_peak"]


@dataclass(frozen=True)
class ActuatorDynamics:
    """The two second-order low-passes of eq. (31) (the parameter file's ``uncertainty``).

    Attributes
    ----------
    wn_alpha, zeta_alpha : float
        Pedal channel ω_α [rad/s] and ζ_α.
    wn_TD, zeta_TD : float
        Dynamometer channel ω_TD [rad/s] and ζ_TD.
    """

    wn_alpha: float
    zeta_alpha: float
    wn_TD: float  # noqa: N815 (paper symbol ω_TD)
    zeta_TD: float  # noqa: N815 (paper symbol ζ_TD)

    @classmethod
    def from_dict(cls, d: dict) -> ActuatorDynamics:
        """Read and validate the ``uncertainty`` section.

        Parameters
        ----------
        d : dict
            A parameter dict.

        Returns
        -------
        ActuatorDynamics

        Raises
        ------
        AWInputError
            An entry is missing or not a finite number > 0.
        """
        vals = []
        for key in ("wn_alpha", "zeta_alpha", "wn_TD", "zeta_TD"):
            v = entry(d, "uncertainty", key)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
                    or not v > 0:
                raise AWInputError(f"bench parameters: 'uncertainty.{key}' must be a number "
                                   f"> 0, got {v!r}")
            vals.append(float(v))
        return cls(*vals)

    def statespace(self) -> control.StateSpace:
        """Δ_act = diag(ω_α²/(s² + 2ζ_α ω_α s + ω_α²), ω_TD²/(s² + 2ζ_TD ω_TD s + ω_TD²)).

        Returns
        -------
        control.StateSpace
            2×2, four states: per channel (output, its rate) — better scaled for ODE solvers
            than the companion form of ``control.ss(tf)``, whose second state is the output
            divided by ω_n².
        """
        def lp(wn: float, z: float) -> control.StateSpace:
            return control.ss([[0.0, 1.0], [-wn * wn, -2.0 * z * wn]], [[0.0], [wn * wn]],
                              [[1.0, 0.0]], [[0.0]])

        return control.append(lp(self.wn_alpha, self.zeta_alpha),
                              lp(self.wn_TD, self.zeta_TD))

    def analytic_peak(self) -> float:
        """‖Δ_act − I‖∞ from the closed form: Δ_act is diagonal, so the larger of the two
        channels' ``lowpass_deviation_peak``.

        Returns
        -------
        float
        """
        return max(lowpass_deviation_peak(self.zeta_alpha),
                   lowpass_deviation_peak(self.zeta_TD))


def delta_tilde_hinf(delta: control.StateSpace) -> float:
    """‖Δ − I‖∞ of eq. (15), numerically (``control.linfnorm``, SLICOT AB13DD).

    Parameters
    ----------
    delta : control.StateSpace
        A stable square system Δ (for eq. 31, ``ActuatorDynamics.statespace()``).

    Returns
    -------
    float
        The H∞ norm of Δ − I.
    """
    m = delta.ninputs
    gpeak, _ = control.linfnorm(delta - np.eye(m), tol=1e-12)
    return float(gpeak)


def lowpass_deviation_peak(zeta: float) -> float:
    """sup_ω |H(jω) − 1| of H(s) = ω_n²/(s² + 2ζω_n s + ω_n²) (independent of ω_n).

    Derivation: H − 1 = −s (s + 2ζω_n)/(s² + 2ζω_n s + ω_n²). With x = ω/ω_n, u = x²,
    a = 4ζ²: |H − 1|² = f(u) = (u² + a u)/(u² + (a − 2) u + 1). f(0) = 0, f(∞) = 1, and
    f'(u) = 0 reduces (the cubic terms cancel) to u² − u − a/2 = 0, so the only stationary
    point in u > 0 is u* = (1 + √(1 + 8ζ²))/2. Using u*² = u* + a/2 there,
    f(u*) = ((1 + a) u* + a/2)/((a − 1) u* + 1 + a/2) = 1 + (2u* − 1)/((a − 1) u* + 1 + a/2),
    which exceeds 1 (2u* − 1 = √(1 + 8ζ²) > 0 and the denominator is |den(ju*)|²-like,
    > 0), so the peak is √f(u*) at ω* = ω_n √u*. For ζ = 0.4: u* = 1.25498, peak 1.65505.

    Parameters
    ----------
    zeta : float
        Damping ratio, > 0.

    Returns
    -------
    float
        The peak of |H − 1|.

    Raises
    ------
    AWInputError
        ``zeta`` <= 0.
    """
    if zeta <= 0:
        raise AWInputError(f"lowpass_deviation_peak: zeta must be > 0, got {zeta}")
    a = 4.0 * zeta * zeta
    u = (1.0 + math.sqrt(1.0 + 2.0 * a)) / 2.0
    return math.sqrt(1.0 + (2.0 * u - 1.0) / ((a - 1.0) * u + 1.0 + a / 2.0))
