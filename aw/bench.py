"""The engine test bench of Section VII (eqs. 29–31): model, trim, scaling, linearisation.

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
(a true delay, ``ScaledBench.input_delays``) and the magnitude saturations of eq. (30). The
linear design model replaces the dead time by a Padé approximation.

Every number comes from ``data/bench_parameters.json``, where each is marked as taken from the
paper ("source") or assumed ("assumption", with a reason); the static torque map
``T_E,Stat(n, α)`` is the grid ``data/torque_map.csv``.

Public API:

- model: ``PhysicalBench`` (physical units), ``ScaledBench`` (scaled deviation coordinates,
  an ``aw.nonlinear.NonlinearPlant``), ``TorqueMap``/``torque_map()``, ``operating_point()``;
- design model: ``linear_bench()`` (analytic Jacobians + Padé dead time, Hurwitz check);
- controller: ``bench_controller()`` (H∞ with exact integral action; the generic machinery is
  in ``aw.hinf``), ``bench_system()`` (SYSTEM.json dict), ``bench_report()``;
- uncertainty: ``actuator_uncertainty()`` (Δ_act, eq. 31), ``delta_tilde_norm()``,
  ``lowpass_deviation_peak()``;
- references: ``reference_profile(name)``, ``reference_profile_names()``.

Importing this module does not import python-control (the simulator's hot path needs only
numpy); the design functions import it on first use.
"""

from __future__ import annotations

import bisect
import csv
import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from aw.errors import AWInputError, UnstablePlantError

if TYPE_CHECKING:
    import control

REPO_ROOT = Path(__file__).resolve().parent.parent
PARAMETERS_PATH = REPO_ROOT / "data" / "bench_parameters.json"
TORQUE_MAP_PATH = REPO_ROOT / "data" / "torque_map.csv"

STATE_NAMES: tuple[str, ...] = (
    "dphi", "omega_D", "omega_E", "T_E", "alpha", "alpha_dot", "T_D", "T_D_dot",
)
INPUT_NAMES: tuple[str, ...] = ("alpha", "T_D")
OUTPUT_NAMES: tuple[str, ...] = ("T_S", "n_E")

RPM_PER_RAD_S = 30.0 / math.pi


# ---------------------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------------------


@lru_cache(maxsize=1)
def load_parameters() -> dict:
    """The parsed ``data/bench_parameters.json`` (cached; treat it as read-only)."""
    with open(PARAMETERS_PATH, encoding="utf-8") as f:
        return json.load(f)


def _value(section: str, key: str):
    return load_parameters()[section][key]["value"]


@dataclass(frozen=True)
class BenchParameters:
    """Numbers of eqs. (29)–(30) plus the actuator models (see the JSON for sources).

    Attributes
    ----------
    theta_E, theta_D : engine and dynamometer inertias θ_E, θ_D [kg m²].
    c, d : shaft stiffness [Nm/rad] and damping [Nm s/rad] of eq. (29).
    pedal_wn, pedal_zeta, pedal_delay : pedal low-pass ω_α [rad/s], ζ_α, dead time [s].
    dyno_wn, dyno_zeta : dynamometer low-pass ω_D,act [rad/s], ζ_D.
    alpha_min, alpha_max, T_D_min, T_D_max : actuator limits of eq. (30) [%, Nm].
    pade_order : order of the Padé approximation of the pedal dead time (design model).
    n0_rpm, T_S0 : requested operating point (engine speed [rpm], shaft torque [Nm]).
    u_range, y_range : input and output scaling ranges (pedal %, dyno Nm; T_S Nm, n rpm).
    """

    theta_E: float  # noqa: N815 (paper symbol θ_E)
    theta_D: float  # noqa: N815 (paper symbol θ_D)
    c: float
    d: float
    pedal_wn: float
    pedal_zeta: float
    pedal_delay: float
    dyno_wn: float
    dyno_zeta: float
    alpha_min: float
    alpha_max: float
    T_D_min: float
    T_D_max: float
    pade_order: int
    n0_rpm: float
    T_S0: float
    u_range: tuple[float, float]
    y_range: tuple[float, float]

    @property
    def x_range(self) -> tuple[float, ...]:
        """State scaling of the scaled deviation model, in the order of ``STATE_NAMES``.

        Δφ: T_S range / c; ω_D, ω_E: the speed range in rad/s; T_E: T_S range; α: pedal range;
        α̇: pedal range · ω_α; T_D: dyno range; Ṫ_D: dyno range · ω_D,act.
        """
        w = self.y_range[1] / RPM_PER_RAD_S
        return (
            self.y_range[0] / self.c, w, w, self.y_range[0],
            self.u_range[0], self.u_range[0] * self.pedal_wn,
            self.u_range[1], self.u_range[1] * self.dyno_wn,
        )


@lru_cache(maxsize=1)
def bench_parameters() -> BenchParameters:
    """The bench parameters read from ``data/bench_parameters.json``."""
    return BenchParameters(
        theta_E=float(_value("mechanics", "theta_E")),
        theta_D=float(_value("mechanics", "theta_D")),
        c=float(_value("mechanics", "c")),
        d=float(_value("mechanics", "d")),
        pedal_wn=float(_value("actuators", "pedal_wn")),
        pedal_zeta=float(_value("actuators", "pedal_zeta")),
        pedal_delay=float(_value("actuators", "pedal_delay")),
        dyno_wn=float(_value("actuators", "dyno_wn")),
        dyno_zeta=float(_value("actuators", "dyno_zeta")),
        alpha_min=float(_value("actuators", "alpha_min")),
        alpha_max=float(_value("actuators", "alpha_max")),
        T_D_min=float(_value("actuators", "T_D_min")),
        T_D_max=float(_value("actuators", "T_D_max")),
        pade_order=int(_value("actuators", "pade_order")),
        n0_rpm=float(_value("operating_point", "speed")),
        T_S0=float(_value("operating_point", "shaft_torque")),
        u_range=(float(_value("scaling", "u_range_pedal")),
                 float(_value("scaling", "u_range_dyno"))),
        y_range=(float(_value("scaling", "y_range_torque")),
                 float(_value("scaling", "y_range_speed"))),
    )


# ---------------------------------------------------------------------------------------
# Static torque map T_E,Stat(n, α)
# ---------------------------------------------------------------------------------------


def friction_torque(n_rpm: np.ndarray | float) -> np.ndarray:
    """Motoring friction torque T_fric(n) = −(f0 + f1 x + f2 x²), x = n / 1000 rpm [Nm] (< 0).

    Coefficients from the JSON (an assumption, NOTES §8); its negative slope in n gives
    ∂T_E,Stat/∂ω_E < 0 and so a Hurwitz linearisation (NOTES §6).
    """
    f0, f1, f2 = _value("engine", "friction_coefficients")
    x = np.asarray(n_rpm, dtype=float) / 1000.0
    return -(f0 + f1 * x + f2 * x * x)


def full_load_torque(n_rpm: np.ndarray | float) -> np.ndarray:
    """Full-load curve T_max(n) of a 2 l turbo-diesel [Nm], linear between the JSON points."""
    curve = _value("engine", "full_load_curve")
    return np.interp(np.asarray(n_rpm, dtype=float), curve["speed_rpm"], curve["torque_Nm"])


def _grid(spec: dict) -> np.ndarray:
    count = round((spec["stop"] - spec["start"]) / spec["step"]) + 1
    return spec["start"] + spec["step"] * np.arange(count)


def generate_torque_map() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Build T_E,Stat on the JSON grid: T_fric(n) + α/100 · (T_max(n) − T_fric(n)) (NOTES §8).

    Returns ``(speeds [rpm] (N,), pedals [%] (M,), table [Nm] (N, M))``.
    """
    speeds = _grid(_value("engine", "torque_map_speeds"))
    pedals = _grid(_value("engine", "torque_map_pedals"))
    fr = friction_torque(speeds)[:, None]
    tmax = full_load_torque(speeds)[:, None]
    return speeds, pedals, fr + pedals[None, :] / 100.0 * (tmax - fr)


def write_torque_map(path: Path | str = TORQUE_MAP_PATH) -> Path:
    """Write ``generate_torque_map()`` as CSV (first row: ``n_rpm\\alpha_pct`` and the pedals;
    then one row per speed). This is how ``data/torque_map.csv`` was made."""
    speeds, pedals, table = generate_torque_map()
    path = Path(path)
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["n_rpm\\alpha_pct"] + [f"{p:g}" for p in pedals])
        for n, row in zip(speeds, table, strict=True):
            w.writerow([f"{n:g}"] + [f"{v:.6f}" for v in row])
    return path


class TorqueMap:
    """Bilinear interpolation of the static engine map T_E,Stat(n [rpm], α [%]) of eq. (29).

    Built for speed: the grid must be uniform in both axes, and one evaluation is a few float
    operations (no scipy objects). Outside the grid both arguments are clamped to its edges.
    """

    def __init__(self, speeds: np.ndarray, pedals: np.ndarray, table: np.ndarray) -> None:
        speeds = np.asarray(speeds, dtype=float)
        pedals = np.asarray(pedals, dtype=float)
        table = np.asarray(table, dtype=float)
        if table.shape != (speeds.size, pedals.size) or speeds.size < 2 or pedals.size < 2:
            raise AWInputError(
                f"torque map: table shape {table.shape} does not fit {speeds.size} speeds "
                f"x {pedals.size} pedals")
        if not np.all(np.isfinite(table)):
            raise AWInputError("torque map: table contains non-finite values")
        for name, g in (("speed", speeds), ("pedal", pedals)):
            dg = np.diff(g)
            if np.any(dg <= 0) or np.ptp(dg) > 1e-9 * abs(dg[0]) * g.size:
                raise AWInputError(f"torque map: the {name} grid must be uniform and increasing")
        self.speeds, self.pedals, self.table = speeds, pedals, table
        self._n0, self._dn, self._nn = float(speeds[0]), float(speeds[1] - speeds[0]), speeds.size
        self._a0, self._da, self._na = float(pedals[0]), float(pedals[1] - pedals[0]), pedals.size
        self._rows: list[list[float]] = table.tolist()

    @property
    def shape(self) -> tuple[int, int]:
        """(number of speeds, number of pedal positions)."""
        return self.table.shape  # type: ignore[return-value]

    def _cell(self, n_rpm: float, alpha: float) -> tuple[int, int, float, float, bool, bool]:
        s = (n_rpm - self._n0) / self._dn
        a = (alpha - self._a0) / self._da
        n_in = 0.0 <= s <= self._nn - 1
        a_in = 0.0 <= a <= self._na - 1
        s = min(max(s, 0.0), self._nn - 1.0)
        a = min(max(a, 0.0), self._na - 1.0)
        i = min(int(s), self._nn - 2)
        j = min(int(a), self._na - 2)
        return i, j, s - i, a - j, n_in, a_in

    def __call__(self, n_rpm: float, alpha: float) -> float:
        """T_E,Stat(n, α) [Nm]; ``n_rpm`` engine speed [rpm], ``alpha`` pedal [%]."""
        i, j, fs, fa, _, _ = self._cell(n_rpm, alpha)
        r0, r1 = self._rows[i], self._rows[i + 1]
        t0 = r0[j] + fa * (r0[j + 1] - r0[j])
        t1 = r1[j] + fa * (r1[j + 1] - r1[j])
        return t0 + fs * (t1 - t0)

    def gradient(self, n_rpm: float, alpha: float) -> tuple[float, float, float]:
        """(T_E,Stat, ∂T/∂n [Nm/rpm], ∂T/∂α [Nm/%]) of the bilinear interpolant in its cell.

        On a grid line the derivative of the cell above/right is returned; where an argument is
        clamped the derivative with respect to it is 0.
        """
        i, j, fs, fa, n_in, a_in = self._cell(n_rpm, alpha)
        r0, r1 = self._rows[i], self._rows[i + 1]
        t0 = r0[j] + fa * (r0[j + 1] - r0[j])
        t1 = r1[j] + fa * (r1[j + 1] - r1[j])
        dn = (t1 - t0) / self._dn if n_in else 0.0
        da = ((1.0 - fs) * (r0[j + 1] - r0[j]) + fs * (r1[j + 1] - r1[j])) / self._da
        return t0 + fs * (t1 - t0), dn, da if a_in else 0.0


def load_torque_map(path: Path | str = TORQUE_MAP_PATH) -> TorqueMap:
    """Read the CSV grid (rows: speed [rpm], columns: pedal [%]) into a ``TorqueMap``."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = [r for r in csv.reader(f) if r]
        pedals = np.array([float(v) for v in rows[0][1:]])
        speeds = np.array([float(r[0]) for r in rows[1:]])
        table = np.array([[float(v) for v in r[1:]] for r in rows[1:]])
    except (OSError, ValueError, IndexError) as exc:
        raise AWInputError(f"torque map {path}: cannot read ({exc})") from exc
    return TorqueMap(speeds, pedals, table)


@lru_cache(maxsize=1)
def torque_map() -> TorqueMap:
    """The committed map ``data/torque_map.csv`` (cached)."""
    return load_torque_map(TORQUE_MAP_PATH)


# ---------------------------------------------------------------------------------------
# Physical model, eq. (29)
# ---------------------------------------------------------------------------------------


class PhysicalBench:
    """The bench of eq. (29) with its actuator low-passes, in physical units.

    State ``[Δφ, ω_D, ω_E, T_E, α, α̇, T_D, Ṫ_D]``, input ``[α_cmd (%), T_D,cmd (Nm)]`` (after
    the simulator's saturation and dead time), output ``[T_S (Nm), n_E (rpm)]``.
    """

    n_states = 8
    n_inputs = 2
    n_outputs = 2

    def __init__(self, params: BenchParameters | None = None,
                 tmap: TorqueMap | None = None) -> None:
        self.p = params or bench_parameters()
        self.tmap = tmap or torque_map()

    def derivative(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """f(x, u) of eq. (29) plus the actuator low-passes, (8,)."""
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
        """[T_S = c Δφ + d (ω_E − ω_D) (Nm), n_E = 30 ω_E / π (rpm)]."""
        p = self.p
        return np.array([p.c * x[0] + p.d * (x[2] - x[1]), x[2] * RPM_PER_RAD_S])

    def jacobians(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, ...]:
        """Analytic (∂f/∂x (8×8), ∂f/∂u (8×2), ∂h/∂x (2×8)) at (x, u).

        The map enters through ∂Ṫ_E/∂ω_E = ρ'(T_Stat − T_E) + ρ ∂T_Stat/∂ω_E and
        ∂Ṫ_E/∂α = ρ ∂T_Stat/∂α (bilinear interpolant, in its cell), ρ' = 1/(4π).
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


# ---------------------------------------------------------------------------------------
# Operating point (trim)
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class OperatingPoint:
    """Trim of eq. (29) at engine speed n0 and shaft torque T_S0.

    In steady state ω_E = ω_D = ω0, T_E = T_S = T_D (both inertias unaccelerated),
    Δφ = T_S0 / c, and the pedal α0 solves T_E,Stat(n0, α0) = T_S0.

    Attributes: ``x`` physical state (8,), ``u`` = [α0 (%), T_D0 (Nm)], ``y`` = [T_S0 (Nm),
    n0 (rpm)], ``residual`` = max |f(x, u)| in physical units.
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
        """Every trim value with its unit in the key."""
        out = {f"{name}": float(v) for name, v in zip(STATE_NAMES, self.x, strict=True)}
        out.update(alpha0_pct=self.alpha0, T_D0_Nm=self.T_D0, T_S0_Nm=float(self.y[0]),
                   n0_rpm=float(self.y[1]), residual=self.residual)
        return out


@lru_cache(maxsize=1)
def operating_point() -> OperatingPoint:
    """Solve the trim of eq. (29) for α0, T_D0 and all states at the JSON operating point.

    The map is affine in α along a speed line (bilinear interpolant of an affine rule), so α0
    is found exactly by locating the pedal cell where T_E,Stat(n0, ·) crosses T_S0.
    Raises ``AWInputError`` if T_S0 is not reachable at n0 within the pedal range.
    """
    p = bench_parameters()
    tmap = torque_map()
    n0, ts0 = p.n0_rpm, p.T_S0
    vals = [tmap(n0, a) for a in tmap.pedals]
    alpha0 = None
    for k in range(len(vals) - 1):
        if vals[k] <= ts0 <= vals[k + 1] and vals[k + 1] > vals[k]:
            frac = (ts0 - vals[k]) / (vals[k + 1] - vals[k])
            alpha0 = float(tmap.pedals[k] + frac * (tmap.pedals[k + 1] - tmap.pedals[k]))
            break
    if alpha0 is None or not (p.alpha_min < alpha0 < p.alpha_max):
        raise AWInputError(
            f"operating point: T_S0 = {ts0} Nm is not reachable at {n0} rpm "
            f"(map range {min(vals):.1f} .. {max(vals):.1f} Nm)")
    if not (p.T_D_min < ts0 < p.T_D_max):
        raise AWInputError(f"operating point: T_D0 = {ts0} Nm outside the dyno limits")
    w0 = n0 / RPM_PER_RAD_S
    x = np.array([ts0 / p.c, w0, w0, ts0, alpha0, 0.0, ts0, 0.0])
    u = np.array([alpha0, ts0])
    plant = PhysicalBench(p, tmap)
    residual = float(np.max(np.abs(plant.derivative(x, u))))
    return OperatingPoint(x=x, u=u, y=plant.output(x), residual=residual)


# ---------------------------------------------------------------------------------------
# Scaled deviation model (the NonlinearPlant the simulator runs)
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SaturationLimits:
    """Limits of eq. (30) in scaled deviation coordinates: (phys − u0) / u_range.

    ``lower``/``upper`` are (2,) arrays [pedal, dyno]; asymmetric and containing 0.
    """

    lower: np.ndarray
    upper: np.ndarray


class ScaledBench:
    """eq. (29) in scaled deviation coordinates; implements ``aw.nonlinear.NonlinearPlant``.

    x = (x_phys − x_op) / x_range, u = (u_phys − u0) / u_range, y = (y_phys − y0) / y_range,
    with the ranges of ``BenchParameters`` (``x_range`` documents the state scaling). The
    operating point is x = 0, u = 0, y = 0 (``x0`` is zeros).

    ``input_delays`` = (pedal dead time, 0) [s]: the simulator must delay the plant input
    u_p by these (the model itself has no delay) and saturate it to ``saturation`` before.
    """

    n_states = 8
    n_inputs = 2
    n_outputs = 2

    def __init__(self, params: BenchParameters | None = None,
                 tmap: TorqueMap | None = None, op: OperatingPoint | None = None) -> None:
        self.p = params or bench_parameters()
        self.tmap = tmap or torque_map()
        self.op = op or operating_point()
        self.physical = PhysicalBench(self.p, self.tmap)
        self._xr = np.array(self.p.x_range)
        self._ur = np.array(self.p.u_range)
        self._yr = np.array(self.p.y_range)
        p = self.p
        xr = self.p.x_range
        # precomputed floats for the hot path
        self._c = (self.op.x.tolist(), list(xr), self.op.u.tolist(), self.op.y.tolist())
        self._k = (p.c, p.d, 1.0 / p.theta_D, 1.0 / p.theta_E, p.pedal_wn ** 2,
                   2.0 * p.pedal_zeta * p.pedal_wn, p.dyno_wn ** 2,
                   2.0 * p.dyno_zeta * p.dyno_wn)
        self._urf = (float(p.u_range[0]), float(p.u_range[1]))
        self._yrf = (float(p.y_range[0]), float(p.y_range[1]))

    @property
    def x0(self) -> np.ndarray:
        """The operating point in scaled deviation coordinates: zeros (8,)."""
        return np.zeros(self.n_states)

    @property
    def input_delays(self) -> tuple[float, float]:
        """Dead time of each input [s]: (pedal delay, 0.0)."""
        return (self.p.pedal_delay, 0.0)

    @property
    def saturation(self) -> SaturationLimits:
        """Limits of eq. (30) in scaled coordinates (pedal [0−α0, 100−α0]/100, dyno
        [−295−T_D0, 295−T_D0]/295)."""
        p, u0 = self.p, self.op.u
        lo = np.array([(p.alpha_min - u0[0]) / p.u_range[0], (p.T_D_min - u0[1]) / p.u_range[1]])
        hi = np.array([(p.alpha_max - u0[0]) / p.u_range[0], (p.T_D_max - u0[1]) / p.u_range[1]])
        return SaturationLimits(lower=lo, upper=hi)

    def to_physical_state(self, x: np.ndarray) -> np.ndarray:
        """x_phys = x_op + x_range · x."""
        return self.op.x + self._xr * np.asarray(x, dtype=float)

    def to_physical_input(self, u: np.ndarray) -> np.ndarray:
        """u_phys = u0 + u_range · u (pedal %, dyno Nm); works on (2,) or (N, 2)."""
        return self.op.u + self._ur * np.asarray(u, dtype=float)

    def to_physical_output(self, y: np.ndarray) -> np.ndarray:
        """y_phys = y0 + y_range · y (T_S Nm, n_E rpm); works on (2,) or (N, 2)."""
        return self.op.y + self._yr * np.asarray(y, dtype=float)

    def from_physical_output(self, y_phys: np.ndarray) -> np.ndarray:
        """y = (y_phys − y0) / y_range; works on (2,) or (N, 2)."""
        return (np.asarray(y_phys, dtype=float) - self.op.y) / self._yr

    def from_physical_input(self, u_phys: np.ndarray) -> np.ndarray:
        """u = (u_phys − u0) / u_range; works on (2,) or (N, 2)."""
        return (np.asarray(u_phys, dtype=float) - self.op.u) / self._ur

    def derivative(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """f(x, u) in scaled deviation coordinates, (8,). Plain float arithmetic (hot path)."""
        xo, xr, uo, _ = self._c
        c, d, iD, iE, pw2, p2zw, dw2, d2zw = self._k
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
        """h(x) = [(T_S − T_S0)/range, (n_E − n0)/range], (2,)."""
        xo, xr, _, yo = self._c
        c, d = self._k[0], self._k[1]
        dphi = xo[0] + xr[0] * x[0]
        wD = xo[1] + xr[1] * x[1]
        wE = xo[2] + xr[2] * x[2]
        return np.array([
            (c * dphi + d * (wE - wD) - yo[0]) / self._yrf[0],
            (wE * RPM_PER_RAD_S - yo[1]) / self._yrf[1],
        ])

    def jacobians(self, x: np.ndarray | None = None,
                  u: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Analytic (A, B, C) of the scaled model at (x, u) (default: the operating point)."""
        x = self.x0 if x is None else np.asarray(x, dtype=float)
        u = np.zeros(2) if u is None else np.asarray(u, dtype=float)
        A, B, C = self.physical.jacobians(self.to_physical_state(x), self.to_physical_input(u))
        Sx, Su, Sy = self._xr, self._ur, self._yr
        return (A * Sx[None, :] / Sx[:, None], B * Su[None, :] / Sx[:, None],
                C * Sx[None, :] / Sy[:, None])


# ---------------------------------------------------------------------------------------
# Linear design model
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LinearBench:
    """Linearisation of eq. (29) at the operating point, scaled deviation coordinates.

    ``A, B, C`` (D = 0) of the design model: the 8 bench states followed by the states of the
    Padé approximation of the pedal dead time (order ``pade_order``) placed in front of the
    pedal low-pass. ``poles`` are the eigenvalues of A; ``slowest_pole`` the one of smallest
    |Re|; ``A8, B8, C8`` the delay-free linearisation (the Jacobian of ``ScaledBench``).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    A8: np.ndarray
    B8: np.ndarray
    C8: np.ndarray
    pade_order: int
    poles: np.ndarray = field(repr=False)
    slowest_pole: complex = 0j


def pade_realisation(delay: float, order: int) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) of the Padé approximation of e^{−s·delay} (``control.pade``), balanced."""
    import control

    if order < 1:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))
    num, den = control.pade(delay, order)
    sys = control.tf2ss(control.tf(num, den))
    bal = control.balred(control.ss(sys.A, sys.B, sys.C, 0.0 * sys.D), orders=order)
    return (np.asarray(bal.A), np.asarray(bal.B), np.asarray(bal.C), np.asarray(sys.D))


def check_hurwitz(A: np.ndarray, name: str = "plant") -> np.ndarray:
    """Eigenvalues of A; raise ``UnstablePlantError`` naming them if any has Re ≥ 0."""
    eig = np.linalg.eigvals(A)
    bad = eig[eig.real >= 0]
    if bad.size:
        raise UnstablePlantError(
            f"{name} is not Hurwitz: eigenvalues with Re >= 0: "
            + ", ".join(f"{complex(e):.4g}" for e in bad))
    return eig


@lru_cache(maxsize=1)
def linear_bench() -> LinearBench:
    """The design model: Jacobians of ``ScaledBench`` at x0 in series with the Padé delay.

    Checks the plant is Hurwitz (``UnstablePlantError`` names the eigenvalues otherwise) —
    the paper's standing assumption (Section II); here it rests on ∂T_E,Stat/∂ω_E < 0
    (NOTES §6).
    """
    p = bench_parameters()
    A8, B8, C8 = ScaledBench().jacobians()
    Ad, Bd, Cd, Dd = pade_realisation(p.pedal_delay, p.pade_order)
    nd = Ad.shape[0]
    A = np.zeros((8 + nd, 8 + nd))
    B = np.zeros((8 + nd, 2))
    A[:8, :8] = A8
    A[:8, 8:] = B8[:, [0]] @ Cd
    A[8:, 8:] = Ad
    B[:8, 0] = (B8[:, [0]] @ Dd).ravel()
    B[8:, [0]] = Bd
    B[:8, 1] = B8[:, 1]
    C = np.hstack([C8, np.zeros((2, nd))])
    poles = check_hurwitz(A, "linearised bench")
    poles = poles[np.argsort(-poles.real)]
    return LinearBench(A=A, B=B, C=C, A8=A8, B8=B8, C8=C8, pade_order=p.pade_order,
                       poles=poles, slowest_pole=complex(poles[0]))


# ---------------------------------------------------------------------------------------
# H∞ controller with integral action (Section VII.A: "order 20 with integral action")
# ---------------------------------------------------------------------------------------


def hinf_weights() -> tuple[control.StateSpace, control.StateSpace, np.ndarray]:
    """(W1, W2, Wd) of the bench's mixed-sensitivity design, from the JSON ``hinf`` section.

    W1 = diag(W1_T, W1_n), W1_i(s) = (s/M + ω_b)/(s + ω_b A): |S_ii| ≲ γ/|W1_i|, i.e.
    bandwidth ≈ ω_b, peak ≲ M, and an integrator-like pole at −ω_b A (made exact later).
    W2 = diag(W2_α, W2_TD), W2_j(s) = (K∞ s + K0 ω_c)/(s + ω_c): gain K0 at DC, K∞ above ω_c
    (penalises fast control action, K S rolls off). Wd: static input-disturbance weight.
    """
    import control

    h = load_parameters()["hinf"]

    def w1(v: dict) -> control.StateSpace:
        return control.ss(control.tf([1.0 / v["M"], v["wb"]], [1.0, v["wb"] * v["A"]]))

    def w2(v: dict) -> control.StateSpace:
        return control.ss(control.tf([v["Kinf"], v["K0"] * v["wc"]], [1.0, v["wc"]]))

    W1 = control.append(w1(h["W1_torque"]["value"]), w1(h["W1_speed"]["value"]))
    W2 = control.append(w2(h["W2_pedal"]["value"]), w2(h["W2_dyno"]["value"]))
    Wd = float(h["Wd"]["value"]) * np.eye(2)
    return W1, W2, Wd


@dataclass(frozen=True)
class BenchController:
    """The bench's H∞ controller (u_c = K(s) e, e = r − y, scaled coordinates) and its checks.

    ``K``: states [2 exact integrators; balanced stable part]. ``report``: the numbers of
    ``bench_report`` that concern the controller (see there). ``gamma``/``gamma_opt``: the
    H∞ levels of the design; ``design_seconds``: wall time of the design.
    """

    K: control.StateSpace
    gamma: float
    gamma_opt: float
    n_residualised: int
    replaced_poles: np.ndarray
    report: dict
    design_seconds: float


@lru_cache(maxsize=1)
def bench_controller() -> BenchController:
    """Design the bench's H∞ controller with integral action (cached, deterministic).

    Mixed sensitivity (``aw.hinf.mixed_sensitivity``) on the linear design model
    ``linear_bench()`` (scaled coordinates, Padé pedal delay) with the weights of
    ``hinf_weights()``; then the two near-integrator poles −ω_b A of W1 are replaced by exact
    integrators, modes faster than ``residualise_above`` are residualised, and the stable part
    is balanced (``aw.hinf.exact_integrators``). Checks (raising on failure): the unsaturated
    closed loop is Hurwitz with max |eig| below ``max_closed_loop_pole``.
    """
    import time

    import control

    from aw import hinf

    t0 = time.perf_counter()
    lb = linear_bench()
    h = load_parameters()["hinf"]
    W1, W2, Wd = hinf_weights()
    G = control.ss(lb.A, lb.B, lb.C, np.zeros((2, 2)))
    des = hinf.mixed_sensitivity(G, W1, W2, Wd, gamma_factor=float(h["gamma_factor"]["value"]))
    slow = 10.0 * max(h["W1_torque"]["value"]["wb"] * h["W1_torque"]["value"]["A"],
                      h["W1_speed"]["value"]["wb"] * h["W1_speed"]["value"]["A"])
    post = hinf.exact_integrators(des.K, n_integrators=2, slow=slow,
                                  fast=float(h["residualise_above"]["value"]))
    K = post.K
    Acl = hinf.closed_loop_matrix(lb.A, lb.B, lb.C, K)
    eig_cl = check_hurwitz(Acl, "unsaturated closed loop (plant + H-infinity controller)")
    max_cl = float(np.max(np.abs(eig_cl)))
    if max_cl > float(h["max_closed_loop_pole"]["value"]):
        raise AWInputError(f"closed loop has a pole of modulus {max_cl:.3g} rad/s, above "
                           f"{h['max_closed_loop_pole']['value']} (fixed-step simulation)")
    T = hinf.tracking_loop(lb.A, lb.B, lb.C, K)
    # steady-state error to unit steps: I - T(0) = S(0)
    T0 = np.asarray(T.C) @ np.linalg.solve(-np.asarray(T.A), np.asarray(T.B))
    S0 = np.eye(2) - T0
    eig_k = np.linalg.eigvals(np.asarray(K.A))
    report = {
        "controller_order": int(K.nstates),
        "controller_integrators": post.n_integrators,
        "controller_max_abs_pole_rad_s": float(np.max(np.abs(eig_k))),
        "controller_min_abs_nonzero_pole_rad_s": float(np.min(np.abs(
            np.linalg.eigvals(np.asarray(post.stable_part.A))))),
        "controller_stable_part_A_cond": float(np.linalg.cond(np.asarray(post.stable_part.A))),
        "controller_max_abs_entry": float(max(np.max(np.abs(np.asarray(M)))
                                              for M in (K.A, K.B, K.C, K.D))),
        "controller_residualised_modes": post.n_residualised,
        "closed_loop_order": int(Acl.shape[0]),
        "closed_loop_A_cond": float(np.linalg.cond(Acl)),
        "closed_loop_max_abs_eig_rad_s": max_cl,
        "closed_loop_max_real_eig": float(np.max(eig_cl.real)),
        "closed_loop_hurwitz": bool(np.max(eig_cl.real) < 0),
        "bandwidth_torque_rad_s": hinf.bandwidth_3db(T, 0),
        "bandwidth_speed_rad_s": hinf.bandwidth_3db(T, 1),
        "steady_state_error_max": float(np.max(np.abs(S0))),
        "gamma": des.gamma,
        "gamma_opt": des.gamma_opt,
    }
    return BenchController(K=K, gamma=des.gamma, gamma_opt=des.gamma_opt,
                           n_residualised=post.n_residualised,
                           replaced_poles=post.replaced_poles, report=report,
                           design_seconds=time.perf_counter() - t0)


def _lists(M) -> list[list[float]]:
    return [[float(v) for v in row] for row in np.atleast_2d(np.asarray(M, dtype=float))]


@lru_cache(maxsize=1)
def _bench_system_json() -> str:
    lb = linear_bench()
    K = bench_controller().K
    sat = ScaledBench().saturation
    system = {
        "plant": {"A": _lists(lb.A), "B": _lists(lb.B), "C": _lists(lb.C),
                  "D": _lists(np.zeros((2, 2)))},
        "controller": {"A": _lists(K.A), "B": _lists(K.B), "C": _lists(K.C),
                       "D": _lists(K.D)},
        "saturation": {"lower": [float(v) for v in sat.lower],
                       "upper": [float(v) for v in sat.upper]},
    }
    return json.dumps(system)


def bench_system() -> dict:
    """The bench as a SYSTEM.json dict (scaled deviation coordinates, lists of lists of floats).

    ``{"plant": {A, B, C, D}, "controller": {A, B, C, D}, "saturation": {lower, upper}}``:
    plant = ``linear_bench()`` (8 bench states + Padé states of the pedal delay, D = 0,
    inputs [pedal, dyno], outputs [T_S, n_E]); controller = ``bench_controller().K`` acting on
    e = r − y; saturation = eq. (30) around the operating point (asymmetric, contains 0).
    The design is cached; every call returns a fresh copy.
    """
    return json.loads(_bench_system_json())


def bench_report() -> dict:
    """Every number the study quotes about the bench (operating point, plant, controller).

    Keys: the trim values of ``OperatingPoint.report`` (prefixed ``op_``), the plant's
    ``slowest_pole_rad_s`` and ``plant_order``, the saturation limits, and the controller
    metrics of ``bench_controller().report`` (order, largest |pole|, conditioning of the
    balanced stable part's A and of the closed-loop A, −3 dB bandwidths of the two tracking
    channels, Hurwitz flag, steady-state error to steps), plus ``design_seconds``.
    """
    lb = linear_bench()
    bc = bench_controller()
    sat = ScaledBench().saturation
    out = {f"op_{k}": v for k, v in operating_point().report().items()}
    out.update(plant_order=int(lb.A.shape[0]), pade_order=lb.pade_order,
               slowest_pole_rad_s=float(lb.slowest_pole.real),
               plant_A_cond=float(np.linalg.cond(lb.A)),
               saturation_lower=[float(v) for v in sat.lower],
               saturation_upper=[float(v) for v in sat.upper])
    out.update(bc.report)
    out["design_seconds"] = bc.design_seconds
    return out


# ---------------------------------------------------------------------------------------
# Actuator uncertainty, eq. (31)
# ---------------------------------------------------------------------------------------


def actuator_uncertainty() -> control.StateSpace:
    """Δ_act of eq. (31): diag(ω_α²/(s² + 2ζ_α ω_α s + ω_α²), ω_TD²/(s² + 2ζ_TD ω_TD s + ω_TD²))
    as a 2×2 ``control.StateSpace`` (ω_α = 500 rad/s, ω_TD = 1000 rad/s, ζ = 0.4)."""
    import control

    u = load_parameters()["uncertainty"]

    def lp(wn: float, z: float) -> control.StateSpace:
        # states (output, its rate): better scaled for ODE solvers than the companion form
        # of control.ss(tf), whose second state is the output divided by ωn²
        return control.ss([[0.0, 1.0], [-wn * wn, -2.0 * z * wn]], [[0.0], [wn * wn]],
                          [[1.0, 0.0]], [[0.0]])

    return control.append(lp(u["wn_alpha"]["value"], u["zeta_alpha"]["value"]),
                          lp(u["wn_TD"]["value"], u["zeta_TD"]["value"]))


def lowpass_deviation_peak(zeta: float) -> float:
    """sup_ω |H(jω) − 1| of H(s) = ω_n²/(s² + 2ζω_n s + ω_n²) (independent of ω_n).

    Derivation: H − 1 = −s (s + 2ζω_n)/(s² + 2ζω_n s + ω_n²). With x = ω/ω_n, u = x²,
    a = 4ζ²: |H − 1|² = f(u) = (u² + a u)/(u² + (a − 2) u + 1). f(0) = 0, f(∞) = 1, and
    f'(u) = 0 reduces (the cubic terms cancel) to u² − u − a/2 = 0, so the only stationary
    point in u > 0 is u* = (1 + √(1 + 8ζ²))/2. Using u*² = u* + a/2 there,
    f(u*) = ((1 + a) u* + a/2)/((a − 1) u* + 1 + a/2) = 1 + (2u* − 1)/((a − 1) u* + 1 + a/2),
    which exceeds 1 (2u* − 1 = √(1 + 8ζ²) > 0 and the denominator is |den(ju*)|²-like,
    > 0), so the peak is √f(u*) at ω* = ω_n √u*. For ζ = 0.4: u* = 1.25498, peak 1.65505.
    """
    if zeta <= 0:
        raise AWInputError(f"lowpass_deviation_peak: zeta must be > 0, got {zeta}")
    a = 4.0 * zeta * zeta
    u = (1.0 + math.sqrt(1.0 + 2.0 * a)) / 2.0
    return math.sqrt(1.0 + (2.0 * u - 1.0) / ((a - 1.0) * u + 1.0 + a / 2.0))


def delta_tilde_norm(n_grid: int = 20_001, w_min: float = 1e-1,
                     w_max: float = 1e6) -> tuple[float, float]:
    """‖Δ̃_act‖∞ = ‖Δ_act − I‖∞ of eq. (15)/(31): (fine-grid value, analytic value).

    Grid: the largest singular value of Δ_act(jω) − I on ``n_grid`` log-spaced frequencies
    in [w_min, w_max] rad/s, refined by a golden-section search around the grid maximum.
    Analytic: max over the two channels of ``lowpass_deviation_peak(ζ)`` (diagonal Δ_act).
    """
    D = actuator_uncertainty()
    A, B, C = (np.asarray(M, dtype=float) for M in (D.A, D.B, D.C))
    Dm = np.asarray(D.D, dtype=float) - np.eye(2)
    eye = np.eye(A.shape[0])

    def sigma(w: np.ndarray) -> np.ndarray:
        # Δ_act(jω) − I = C (jωI − A)⁻¹ B + D − I, batched over ω; σ_max per frequency
        w = np.atleast_1d(w)
        X = np.linalg.solve(1j * w[:, None, None] * eye[None] - A[None], B[None])
        H = C[None] @ X + Dm[None]
        return np.linalg.svd(H, compute_uv=False)[:, 0]

    w = np.logspace(math.log10(w_min), math.log10(w_max), n_grid)
    s = sigma(w)
    k = int(np.argmax(s))
    lo, hi = math.log(w[max(k - 1, 0)]), math.log(w[min(k + 1, n_grid - 1)])
    g = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(80):
        m1, m2 = hi - g * (hi - lo), lo + g * (hi - lo)
        if sigma(np.exp([m1]))[0] >= sigma(np.exp([m2]))[0]:
            hi = m2
        else:
            lo = m1
    grid_value = max(float(s[k]), float(sigma(np.exp([(lo + hi) / 2.0]))[0]))
    u = load_parameters()["uncertainty"]
    analytic = max(lowpass_deviation_peak(u["zeta_alpha"]["value"]),
                   lowpass_deviation_peak(u["zeta_TD"]["value"]))
    return grid_value, analytic


# ---------------------------------------------------------------------------------------
# Reference profiles for Figures 7 and 8
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReferenceProfile:
    """A piecewise-linear reference r(t) = [T_S,ref (Nm), n_ref (rpm)] (JSON ``references``).

    Breakpoints may repeat a time: that is a step (right-continuous). Calling the profile
    returns the scaled reference (2,) (or (N, 2) for an array of times); ``physical(t)`` the
    same in Nm and rpm. Before the first / after the last breakpoint the value is held.
    """

    name: str
    times: tuple[float, ...]
    shaft_torque: tuple[float, ...]
    speed: tuple[float, ...]
    duration: float
    description: str = ""

    def _at(self, t: float) -> tuple[float, float]:
        times = self.times
        k = bisect.bisect_right(times, t) - 1
        if k < 0:
            return self.shaft_torque[0], self.speed[0]
        if k >= len(times) - 1:
            return self.shaft_torque[-1], self.speed[-1]
        f = (t - times[k]) / (times[k + 1] - times[k])  # > 0 span: bisect_right skips steps
        return (self.shaft_torque[k] + f * (self.shaft_torque[k + 1] - self.shaft_torque[k]),
                self.speed[k] + f * (self.speed[k + 1] - self.speed[k]))

    def physical(self, t: float | np.ndarray) -> np.ndarray:
        """[T_S,ref (Nm), n_ref (rpm)] at time t [s]: (2,), or (N, 2) for an array of times."""
        if np.ndim(t) == 0:
            return np.array(self._at(float(t)))
        return np.array([self._at(float(v)) for v in np.asarray(t, dtype=float).ravel()])

    def scaled(self, t: float | np.ndarray) -> np.ndarray:
        """(r_phys − y0)/y_range, the reference in the controller's coordinates."""
        p, op = bench_parameters(), operating_point()
        if np.ndim(t) == 0:
            T, n = self._at(float(t))
            return np.array([(T - op.y[0]) / p.y_range[0], (n - op.y[1]) / p.y_range[1]])
        return (self.physical(t) - op.y) / np.array(p.y_range)

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        return self.scaled(t)


def reference_profile_names() -> tuple[str, ...]:
    """Names of the profiles in the JSON (``fig7``, ``fig8``)."""
    return tuple(load_parameters()["references"]["profiles"].keys())


def reference_profile(name: str) -> ReferenceProfile:
    """The named reference profile (see ``reference_profile_names``); ``.duration`` in s."""
    profiles = load_parameters()["references"]["profiles"]
    if name not in profiles:
        raise AWInputError(f"unknown reference profile {name!r}; known: {sorted(profiles)}")
    v = profiles[name]["value"]
    times = tuple(float(x) for x in v["t"])
    if any(b < a for a, b in zip(times, times[1:], strict=False)) or \
            not (len(times) == len(v["T_S"]) == len(v["n"])):
        raise AWInputError(f"reference profile {name!r}: breakpoints malformed")
    return ReferenceProfile(name=name, times=times,
                            shaft_torque=tuple(float(x) for x in v["T_S"]),
                            speed=tuple(float(x) for x in v["n"]),
                            duration=float(v["duration"]),
                            description=profiles[name].get("assumption", ""))
