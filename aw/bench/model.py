"""The nonlinear bench model of eq. (29), in physical units and in scaled deviation coordinates.

Physical model, eq. (29), extended by the two actuator low-passes of Section VII.A::

    Δφ̇  = ω_E − ω_D
    ω̇_D = θ_D⁻¹ (c Δφ + d (ω_E − ω_D) − T_D)
    ω̇_E = θ_E⁻¹ (T_E − c Δφ − d (ω_E − ω_D))
    Ṫ_E = −ρ(ω_E, α) T_E + ρ(ω_E, α) T_E,Stat(n_E, α),      ρ = ω_E / (4π)
    α̈   = ω_α² (α_cmd − α) − 2 ζ_α ω_α α̇                    (pedal low-pass)
    T̈_D = ω_D,act² (T_D,cmd − T_D) − 2 ζ_D ω_D,act Ṫ_D      (dynamometer low-pass)

with the physical state ``[Δφ, ω_D, ω_E, T_E, α, α̇, T_D, Ṫ_D]`` (rad, rad/s, rad/s, Nm, %,
%/s, Nm, Nm/s), the input ``[α_cmd, T_D,cmd]`` (%, Nm) and the outputs shaft torque
``T_S = c Δφ + d (ω_E − ω_D)`` [Nm] and engine speed ``n_E = 30 ω_E / π`` [rpm].

Not inside the model (the simulator applies them to the model's input): the pedal dead time
(a true delay, ``ScaledBench.input_delays``) and the magnitude saturations of eq. (30).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aw.bench.parameters import RPM_PER_RAD_S, STATE_NAMES, BenchParameters
from aw.bench.torque_map import TorqueMap
from aw.core.loop import Saturation

__all__ = ["OperatingPoint", "PhysicalBench", "ScaledBench"]


@dataclass(frozen=True, eq=False)
class OperatingPoint:
    """Trim of eq. (29) at engine speed n0 and shaft torque T_S0.

    In steady state ω_E = ω_D = ω0, T_E = T_S = T_D (both inertias unaccelerated),
    Δφ = T_S0 / c, and the pedal α0 solves T_E,Stat(n0, α0) = T_S0.

    Attributes
    ----------
    x : numpy.ndarray
        (8,) physical state.
    u : numpy.ndarray
        [α0 (%), T_D0 (Nm)].
    y : numpy.ndarray
        [T_S0 (Nm), n0 (rpm)].
    residual : float
        max |f(x, u)| in physical units.
    """

    x: np.ndarray
    u: np.ndarray
    y: np.ndarray
    residual: float

    @property
    def alpha0(self) -> float:
        """Trim pedal position α0 [%]."""
        return float(self.u[0])

    @property
    def T_D0(self) -> float:
        """Trim dynamometer torque T_D0 [Nm]."""
        return float(self.u[1])

    def report(self) -> dict[str, float]:
        """Every trim value with its unit in the key.

        Returns
        -------
        dict
            The states by ``STATE_NAMES`` and ``alpha0_pct``, ``T_D0_Nm``, ``T_S0_Nm``,
            ``n0_rpm``, ``residual``.
        """
        out = {f"{name}": float(v) for name, v in zip(STATE_NAMES, self.x, strict=True)}
        out.update(alpha0_pct=self.alpha0, T_D0_Nm=self.T_D0, T_S0_Nm=float(self.y[0]),
                   n0_rpm=float(self.y[1]), residual=self.residual)
        return out


class PhysicalBench:
    """The bench of eq. (29) with its actuator low-passes, in physical units.

    State ``[Δφ, ω_D, ω_E, T_E, α, α̇, T_D, Ṫ_D]``, input ``[α_cmd (%), T_D,cmd (Nm)]`` (after
    the simulator's saturation and dead time), output ``[T_S (Nm), n_E (rpm)]``.

    Parameters
    ----------
    params : BenchParameters
        Inertias, shaft, actuator low-passes.
    tmap : TorqueMap
        The static engine map T_E,Stat(n, α).
    """

    n_states = 8
    n_inputs = 2
    n_outputs = 2

    def __init__(self, params: BenchParameters, tmap: TorqueMap) -> None:
        self.p = params
        self.tmap = tmap

    def derivative(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """f(x, u) of eq. (29) plus the actuator low-passes.

        Parameters
        ----------
        x : numpy.ndarray
            (8,) physical state.
        u : numpy.ndarray
            (2,) physical input [α_cmd (%), T_D,cmd (Nm)].

        Returns
        -------
        numpy.ndarray
            (8,) state derivative.
        """
        p = self.p
        dphi, wD, wE, TE, a, ad, TD, TDd = (float(v) for v in x)
        ts = p.c * dphi + p.d * (wE - wD)
        rho = wE / (4.0 * math.pi)
        tstat = self.tmap(wE * RPM_PER_RAD_S, a)
        return np.array([
            wE - wD,
            (ts - TD) / p.theta_D,
            (TE - ts) / p.theta_E,
            rho * (tstat - TE),
            ad,
            p.pedal_wn ** 2 * (float(u[0]) - a) - 2.0 * p.pedal_zeta * p.pedal_wn * ad,
            TDd,
            p.dyno_wn ** 2 * (float(u[1]) - TD) - 2.0 * p.dyno_zeta * p.dyno_wn * TDd,
        ])

    def output(self, x: np.ndarray) -> np.ndarray:
        """The measured outputs.

        Parameters
        ----------
        x : numpy.ndarray
            (8,) physical state.

        Returns
        -------
        numpy.ndarray
            [T_S = c Δφ + d (ω_E − ω_D) (Nm), n_E = 30 ω_E / π (rpm)].
        """
        p = self.p
        return np.array([p.c * x[0] + p.d * (x[2] - x[1]), x[2] * RPM_PER_RAD_S])

    def jacobians(self, x: np.ndarray, u: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Analytic Jacobians at (x, u).

        The map enters through ∂Ṫ_E/∂ω_E = ρ'(T_Stat − T_E) + ρ ∂T_Stat/∂ω_E and
        ∂Ṫ_E/∂α = ρ ∂T_Stat/∂α (bilinear interpolant, in its cell), ρ' = 1/(4π).

        Parameters
        ----------
        x : numpy.ndarray
            (8,) physical state.
        u : numpy.ndarray
            (2,) physical input (the model is affine in it).

        Returns
        -------
        tuple of numpy.ndarray
            (∂f/∂x (8×8), ∂f/∂u (8×2), ∂h/∂x (2×8)).
        """
        p = self.p
        wE, TE, a = float(x[2]), float(x[3]), float(x[4])
        rho = wE / (4.0 * math.pi)
        tstat, dtdn, dtda = self.tmap.gradient(wE * RPM_PER_RAD_S, a)
        A = np.zeros((8, 8))
        A[0, 1], A[0, 2] = -1.0, 1.0
        A[1, :3] = np.array([p.c, -p.d, p.d]) / p.theta_D
        A[1, 6] = -1.0 / p.theta_D
        A[2, :4] = np.array([-p.c, p.d, -p.d, 1.0]) / p.theta_E
        A[3, 2] = (tstat - TE) / (4.0 * math.pi) + rho * dtdn * RPM_PER_RAD_S
        A[3, 3] = -rho
        A[3, 4] = rho * dtda
        A[4, 5] = 1.0
        A[5, 4], A[5, 5] = -p.pedal_wn ** 2, -2.0 * p.pedal_zeta * p.pedal_wn
        A[6, 7] = 1.0
        A[7, 6], A[7, 7] = -p.dyno_wn ** 2, -2.0 * p.dyno_zeta * p.dyno_wn
        B = np.zeros((8, 2))
        B[5, 0] = p.pedal_wn ** 2
        B[7, 1] = p.dyno_wn ** 2
        C = np.zeros((2, 8))
        C[0, :3] = [p.c, -p.d, p.d]
        C[1, 2] = RPM_PER_RAD_S
        return A, B, C


class ScaledBench:
    """eq. (29) in scaled deviation coordinates; implements ``aw.sim.nonlinear.NonlinearPlant``.

    x = (x_phys − x_op) / x_range, u = (u_phys − u0) / u_range, y = (y_phys − y0) / y_range,
    with the ranges of ``BenchParameters`` (``x_range`` documents the state scaling). The
    operating point is x = 0, u = 0, y = 0 (``x0`` is zeros).

    ``input_delays`` = (pedal dead time, 0) [s]: the simulator must delay the plant input
    u_p by these (the model itself has no delay) and saturate it to ``saturation`` before.

    Parameters
    ----------
    params : BenchParameters
        The model's numbers and scaling ranges.
    tmap : TorqueMap
        The static engine map.
    op : OperatingPoint
        The trim the deviation coordinates are taken around (``aw.bench.trim``).
    """

    n_states = 8
    n_inputs = 2
    n_outputs = 2

    def __init__(self, params: BenchParameters, tmap: TorqueMap, op: OperatingPoint) -> None:
        self.p = params
        self.tmap = tmap
        self.op = op
        self.physical = PhysicalBench(params, tmap)
        p = params
        xr = p.x_range
        self._xr = np.array(xr)
        self._ur = np.array(p.u_range)
        self._yr = np.array(p.y_range)
        # precomputed floats for the hot path
        self._c = (op.x.tolist(), list(xr), op.u.tolist(), op.y.tolist())
        self._k = (p.c, p.d, 1.0 / p.theta_D, 1.0 / p.theta_E, p.pedal_wn ** 2,
                   2.0 * p.pedal_zeta * p.pedal_wn, p.dyno_wn ** 2,
                   2.0 * p.dyno_zeta * p.dyno_wn)
        self._urf = (float(p.u_range[0]), float(p.u_range[1]))
        self._yrf = (float(p.y_range[0]), float(p.y_range[1]))
        u0 = op.u
        self._saturation = Saturation.from_limits(
            [(p.alpha_min - u0[0]) / p.u_range[0], (p.T_D_min - u0[1]) / p.u_range[1]],
            [(p.alpha_max - u0[0]) / p.u_range[0], (p.T_D_max - u0[1]) / p.u_range[1]], 2)

    def unlimited(self) -> ScaledBench:
        """The same bench with no limit on its input path: the torque map continued past
        its pedal grid by its own rule (``TorqueMap.unlimited``). Simulated with
        ``saturated=False`` it is the unconstrained reference; the dynamometer has no limit
        in the model besides the saturation (30).

        Returns
        -------
        ScaledBench
        """
        return ScaledBench(self.p, self.tmap.unlimited(), self.op)

    @property
    def x0(self) -> np.ndarray:
        """The operating point in scaled deviation coordinates: zeros (8,)."""
        return np.zeros(self.n_states)

    @property
    def input_delays(self) -> tuple[float, float]:
        """Dead time of each input [s]: (pedal delay, 0.0)."""
        return (self.p.pedal_delay, 0.0)

    @property
    def saturation(self) -> Saturation:
        """Limits of eq. (30) in scaled coordinates, ``(phys − u0) / u_range``.

        Pedal ``[α_min − α0, α_max − α0] / u_range_pedal``, dyno
        ``[T_D,min − T_D0, T_D,max − T_D0] / u_range_dyno``: asymmetric, containing 0
        (``.lower``, ``.upper`` are (2,) arrays [pedal, dyno]).
        """
        return self._saturation

    def to_physical_state(self, x: np.ndarray) -> np.ndarray:
        """x_phys = x_op + x_range · x.

        Parameters
        ----------
        x : numpy.ndarray
            (8,) scaled deviation state.

        Returns
        -------
        numpy.ndarray
            (8,) physical state.
        """
        return self.op.x + self._xr * np.asarray(x, dtype=float)

    def to_physical_input(self, u: np.ndarray) -> np.ndarray:
        """u_phys = u0 + u_range · u.

        Parameters
        ----------
        u : numpy.ndarray
            (2,) or (N, 2) scaled input.

        Returns
        -------
        numpy.ndarray
            Same shape, pedal [%] and dyno torque [Nm].
        """
        return self.op.u + self._ur * np.asarray(u, dtype=float)

    def to_physical_output(self, y: np.ndarray) -> np.ndarray:
        """y_phys = y0 + y_range · y.

        Parameters
        ----------
        y : numpy.ndarray
            (2,) or (N, 2) scaled output.

        Returns
        -------
        numpy.ndarray
            Same shape, T_S [Nm] and n_E [rpm].
        """
        return self.op.y + self._yr * np.asarray(y, dtype=float)

    def from_physical_output(self, y_phys: np.ndarray) -> np.ndarray:
        """y = (y_phys − y0) / y_range.

        Parameters
        ----------
        y_phys : numpy.ndarray
            (2,) or (N, 2) outputs [Nm, rpm].

        Returns
        -------
        numpy.ndarray
            Same shape, scaled.
        """
        return (np.asarray(y_phys, dtype=float) - self.op.y) / self._yr

    def from_physical_input(self, u_phys: np.ndarray) -> np.ndarray:
        """u = (u_phys − u0) / u_range.

        Parameters
        ----------
        u_phys : numpy.ndarray
            (2,) or (N, 2) inputs [%, Nm].

        Returns
        -------
        numpy.ndarray
            Same shape, scaled.
        """
        return (np.asarray(u_phys, dtype=float) - self.op.u) / self._ur

    def derivative(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """f(x, u) in scaled deviation coordinates. Plain float arithmetic (hot path).

        Parameters
        ----------
        x : numpy.ndarray
            (8,) scaled state.
        u : numpy.ndarray
            (2,) scaled plant input (after saturation and delay).

        Returns
        -------
        numpy.ndarray
            (8,) scaled state derivative.
        """
        xo, xr, uo, _ = self._c
        c, d, iD, iE, pw2, p2zw, dw2, d2zw = self._k
        # Python floats: the same IEEE arithmetic as numpy's scalars, at a third of the cost
        x, u = np.asarray(x, dtype=float).tolist(), np.asarray(u, dtype=float).tolist()
        dphi = xo[0] + xr[0] * x[0]
        wD = xo[1] + xr[1] * x[1]
        wE = xo[2] + xr[2] * x[2]
        TE = xo[3] + xr[3] * x[3]
        a = xo[4] + xr[4] * x[4]
        ad = xo[5] + xr[5] * x[5]
        TD = xo[6] + xr[6] * x[6]
        TDd = xo[7] + xr[7] * x[7]
        ts = c * dphi + d * (wE - wD)
        tstat = self.tmap(wE * RPM_PER_RAD_S, a)
        return np.array([
            (wE - wD) / xr[0],
            (ts - TD) * iD / xr[1],
            (TE - ts) * iE / xr[2],
            wE / (4.0 * math.pi) * (tstat - TE) / xr[3],
            ad / xr[4],
            (pw2 * (uo[0] + self._urf[0] * u[0] - a) - p2zw * ad) / xr[5],
            TDd / xr[6],
            (dw2 * (uo[1] + self._urf[1] * u[1] - TD) - d2zw * TDd) / xr[7],
        ])

    def output(self, x: np.ndarray) -> np.ndarray:
        """h(x) = [(T_S − T_S0)/range, (n_E − n0)/range].

        Parameters
        ----------
        x : numpy.ndarray
            (8,) scaled state.

        Returns
        -------
        numpy.ndarray
            (2,) scaled output.
        """
        xo, xr, _, yo = self._c
        c, d = self._k[0], self._k[1]
        x = np.asarray(x, dtype=float).tolist()
        dphi = xo[0] + xr[0] * x[0]
        wD = xo[1] + xr[1] * x[1]
        wE = xo[2] + xr[2] * x[2]
        return np.array([
            (c * dphi + d * (wE - wD) - yo[0]) / self._yrf[0],
            (wE * RPM_PER_RAD_S - yo[1]) / self._yrf[1],
        ])

    def jacobians(self, x: np.ndarray | None = None,
                  u: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Analytic Jacobians of the scaled model.

        Parameters
        ----------
        x : numpy.ndarray, optional
            (8,) scaled state; default the operating point ``x0``.
        u : numpy.ndarray, optional
            (2,) scaled input; default 0.

        Returns
        -------
        tuple of numpy.ndarray
            (A (8×8), B (8×2), C (2×8)).
        """
        x = self.x0 if x is None else np.asarray(x, dtype=float)
        u = np.zeros(2) if u is None else np.asarray(u, dtype=float)
        A, B, C = self.physical.jacobians(self.to_physical_state(x), self.to_physical_input(u))
        Sx, Su, Sy = self._xr, self._ur, self._yr
        return (A * Sx[None, :] / Sx[:, None], B * Su[None, :] / Sx[:, None],
                C * Sx[None, :] / Sy[:, None])
