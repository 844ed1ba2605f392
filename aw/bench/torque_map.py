"""The static engine torque map T_E,Stat(n, α) of eq. (29): its rule, the grid, CSV io.

The map is assumed (book appendix, :ref:`app-bench-assumptions`):
``T_E,Stat(n, α) = T_fric(n) + α/100 · (T_max(n) − T_fric(n))`` with the motoring friction
``T_fric`` and the full-load curve ``T_max`` of the parameter file's ``engine`` section,
tabulated on a uniform (speed, pedal) grid and interpolated bilinearly. The shipped grid
``aw/data/torque_map.csv`` was written by ``write_torque_map`` from the shipped rule.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from importlib.resources.abc import Traversable
from pathlib import Path

import numpy as np

from aw.bench.parameters import entry
from aw.errors import AWInputError

__all__ = ["TorqueMap", "TorqueMapRule", "generate_torque_map", "parse_torque_map_csv",
           "read_torque_map", "write_torque_map"]


def _grid(spec: dict, what: str) -> np.ndarray:
    try:
        start, stop, step = (float(spec[k]) for k in ("start", "stop", "step"))
    except (KeyError, TypeError, ValueError):
        raise AWInputError(f"bench parameters: '{what}' must have numbers start, stop, "
                           "step") from None
    if not step > 0 or not stop > start:
        raise AWInputError(f"bench parameters: '{what}' needs step > 0 and stop > start")
    count = round((stop - start) / step) + 1
    return start + step * np.arange(count)


@dataclass(frozen=True, eq=False)
class TorqueMapRule:
    """The rule the torque map is generated from (the ``engine`` section of the parameters).

    Attributes
    ----------
    friction_coefficients : tuple of float
        ``(f0, f1, f2)`` of ``T_fric(n) = −(f0 + f1 x + f2 x²)``, x = n / 1000 rpm [Nm].
    full_load_speeds, full_load_torques : tuple of float
        Points of the full-load curve T_max(n) [rpm, Nm], linear in between.
    speeds, pedals : numpy.ndarray
        The uniform grid of the map [rpm], [%].
    """

    friction_coefficients: tuple[float, float, float]
    full_load_speeds: tuple[float, ...]
    full_load_torques: tuple[float, ...]
    speeds: np.ndarray
    pedals: np.ndarray

    @classmethod
    def from_dict(cls, d: dict) -> TorqueMapRule:
        """Read the rule from a parameter dict.

        Parameters
        ----------
        d : dict
            A parameter dict with the ``engine`` entries ``friction_coefficients``,
            ``full_load_curve``, ``torque_map_speeds``, ``torque_map_pedals``.

        Returns
        -------
        TorqueMapRule

        Raises
        ------
        AWInputError
            An entry is missing or malformed.
        """
        fc = entry(d, "engine", "friction_coefficients")
        curve = entry(d, "engine", "full_load_curve")
        try:
            f0, f1, f2 = (float(v) for v in fc)
            speeds = tuple(float(v) for v in curve["speed_rpm"])
            torques = tuple(float(v) for v in curve["torque_Nm"])
        except (KeyError, TypeError, ValueError):
            raise AWInputError("bench parameters: 'engine.friction_coefficients' must be three "
                               "numbers and 'engine.full_load_curve' have lists speed_rpm, "
                               "torque_Nm") from None
        if len(speeds) != len(torques) or len(speeds) < 2 or np.any(np.diff(speeds) <= 0):
            raise AWInputError("bench parameters: 'engine.full_load_curve' needs >= 2 points "
                               "with increasing speeds")
        return cls(friction_coefficients=(f0, f1, f2), full_load_speeds=speeds,
                   full_load_torques=torques,
                   speeds=_grid(entry(d, "engine", "torque_map_speeds"),
                                "engine.torque_map_speeds"),
                   pedals=_grid(entry(d, "engine", "torque_map_pedals"),
                                "engine.torque_map_pedals"))

    def friction_torque(self, n_rpm: np.ndarray | float) -> np.ndarray:
        """Motoring friction torque T_fric(n) = −(f0 + f1 x + f2 x²), x = n / 1000 rpm.

        Its negative slope in n gives ∂T_E,Stat/∂ω_E < 0 and so a Hurwitz linearisation
        (book appendix, :ref:`app-plant-stability`).

        Parameters
        ----------
        n_rpm : float or numpy.ndarray
            Engine speed [rpm].

        Returns
        -------
        numpy.ndarray
            T_fric [Nm] (negative for the shipped coefficients).
        """
        f0, f1, f2 = self.friction_coefficients
        x = np.asarray(n_rpm, dtype=float) / 1000.0
        return -(f0 + f1 * x + f2 * x * x)

    def full_load_torque(self, n_rpm: np.ndarray | float) -> np.ndarray:
        """Full-load curve T_max(n), linear between the points.

        Parameters
        ----------
        n_rpm : float or numpy.ndarray
            Engine speed [rpm].

        Returns
        -------
        numpy.ndarray
            T_max [Nm].
        """
        return np.interp(np.asarray(n_rpm, dtype=float), self.full_load_speeds,
                         self.full_load_torques)


def generate_torque_map(rule: TorqueMapRule) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tabulate T_E,Stat = T_fric(n) + α/100 · (T_max(n) − T_fric(n)) on the rule's grid.

    Parameters
    ----------
    rule : TorqueMapRule
        Friction, full-load curve and grid.

    Returns
    -------
    speeds : numpy.ndarray
        (N,) [rpm].
    pedals : numpy.ndarray
        (M,) [%].
    table : numpy.ndarray
        (N, M) [Nm].
    """
    speeds, pedals = rule.speeds, rule.pedals
    fr = rule.friction_torque(speeds)[:, None]
    tmax = rule.full_load_torque(speeds)[:, None]
    return speeds.copy(), pedals.copy(), fr + pedals[None, :] / 100.0 * (tmax - fr)


def write_torque_map(path: Path | str, rule: TorqueMapRule) -> Path:
    """Write ``generate_torque_map(rule)`` as CSV; this is how ``aw/data/torque_map.csv`` was
    made.

    Parameters
    ----------
    path : Path or str
        Where to write. First row ``n_rpm\\alpha_pct`` and the pedals, then one row per speed
        (values with 6 decimals).
    rule : TorqueMapRule
        The rule to tabulate.

    Returns
    -------
    Path
        The written file.
    """
    speeds, pedals, table = generate_torque_map(rule)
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
    operations (no scipy objects). Outside the grid the speed is clamped to its edges; so is
    the pedal, unless ``pedal_beyond`` is set: then the edge cells are continued linearly in
    the pedal, which is the map's own rule (affine in α) carried past 0 % and 100 % — the
    engine of the unconstrained reference, whose input path has no limit (``unlimited``).

    Parameters
    ----------
    speeds : numpy.ndarray
        (N,) uniform, increasing engine speeds [rpm], N >= 2.
    pedals : numpy.ndarray
        (M,) uniform, increasing pedal positions [%], M >= 2.
    table : numpy.ndarray
        (N, M) finite torques [Nm].
    pedal_beyond : bool
        Continue the map linearly in the pedal outside its grid instead of clamping.

    Raises
    ------
    AWInputError
        Shapes do not fit, a grid is not uniform and increasing, or the table is not finite.
    """

    def __init__(self, speeds: np.ndarray, pedals: np.ndarray, table: np.ndarray, *,
                 pedal_beyond: bool = False) -> None:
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
        self.pedal_beyond = bool(pedal_beyond)

    def unlimited(self) -> TorqueMap:
        """The same map continued linearly in the pedal past its grid (``pedal_beyond``).

        Returns
        -------
        TorqueMap
        """
        return TorqueMap(self.speeds, self.pedals, self.table, pedal_beyond=True)

    @classmethod
    def from_rule(cls, rule: TorqueMapRule) -> TorqueMap:
        """The map tabulated from its rule (``generate_torque_map``).

        Parameters
        ----------
        rule : TorqueMapRule

        Returns
        -------
        TorqueMap
        """
        return cls(*generate_torque_map(rule))

    @property
    def shape(self) -> tuple[int, int]:
        """(number of speeds, number of pedal positions)."""
        return self.table.shape  # type: ignore[return-value]

    def _cell(self, n_rpm: float, alpha: float) -> tuple[int, int, float, float, bool, bool]:
        s = (n_rpm - self._n0) / self._dn
        a = (alpha - self._a0) / self._da
        n_in = 0.0 <= s <= self._nn - 1
        a_in = self.pedal_beyond or 0.0 <= a <= self._na - 1
        s = min(max(s, 0.0), self._nn - 1.0)
        if not self.pedal_beyond:
            a = min(max(a, 0.0), self._na - 1.0)
        i = min(int(s), self._nn - 2)
        j = min(max(int(math.floor(a)), 0), self._na - 2)
        return i, j, s - i, a - j, n_in, a_in

    def __call__(self, n_rpm: float, alpha: float) -> float:
        """T_E,Stat(n, α).

        Parameters
        ----------
        n_rpm : float
            Engine speed [rpm].
        alpha : float
            Pedal position [%].

        Returns
        -------
        float
            Static engine torque [Nm].
        """
        if not (math.isfinite(n_rpm) and math.isfinite(alpha)):
            return math.nan  # a diverging simulation: propagate, the simulator reports it
        # ``_cell`` inlined (the simulator's hot path), the same arithmetic
        s = (n_rpm - self._n0) / self._dn
        a = (alpha - self._a0) / self._da
        top = self._nn - 1.0
        s = 0.0 if s < 0.0 else (top if s > top else s)
        if not self.pedal_beyond:
            right = self._na - 1.0
            a = 0.0 if a < 0.0 else (right if a > right else a)
        i = int(s)
        if i > self._nn - 2:
            i = self._nn - 2
        j = math.floor(a)
        j = 0 if j < 0 else (self._na - 2 if j > self._na - 2 else j)
        fs, fa = s - i, a - j
        r0, r1 = self._rows[i], self._rows[i + 1]
        t0 = r0[j] + fa * (r0[j + 1] - r0[j])
        t1 = r1[j] + fa * (r1[j + 1] - r1[j])
        return t0 + fs * (t1 - t0)

    def gradient(self, n_rpm: float, alpha: float) -> tuple[float, float, float]:
        """Value and partial derivatives of the bilinear interpolant in its cell.

        On a grid line the derivative of the cell above/right is returned; where an argument is
        clamped the derivative with respect to it is 0.

        Parameters
        ----------
        n_rpm : float
            Engine speed [rpm].
        alpha : float
            Pedal position [%].

        Returns
        -------
        tuple of float
            (T_E,Stat [Nm], ∂T/∂n [Nm/rpm], ∂T/∂α [Nm/%]).
        """
        if not (math.isfinite(n_rpm) and math.isfinite(alpha)):
            return math.nan, math.nan, math.nan
        i, j, fs, fa, n_in, a_in = self._cell(n_rpm, alpha)
        r0, r1 = self._rows[i], self._rows[i + 1]
        t0 = r0[j] + fa * (r0[j + 1] - r0[j])
        t1 = r1[j] + fa * (r1[j + 1] - r1[j])
        dn = (t1 - t0) / self._dn if n_in else 0.0
        da = ((1.0 - fs) * (r0[j + 1] - r0[j]) + fs * (r1[j + 1] - r1[j])) / self._da
        return t0 + fs * (t1 - t0), dn, da if a_in else 0.0


def parse_torque_map_csv(text: str, where: str) -> TorqueMap:
    """Parse the CSV grid (rows: speed [rpm], columns: pedal [%]) of ``write_torque_map``.

    Parameters
    ----------
    text : str
        The CSV text.
    where : str
        Its origin, for error messages.

    Returns
    -------
    TorqueMap

    Raises
    ------
    AWInputError
        The text is not such a grid.
    """
    try:
        rows = [r for r in csv.reader(io.StringIO(text, newline="")) if r]
        pedals = np.array([float(v) for v in rows[0][1:]])
        speeds = np.array([float(r[0]) for r in rows[1:]])
        table = np.array([[float(v) for v in r[1:]] for r in rows[1:]])
    except (ValueError, IndexError) as exc:
        raise AWInputError(f"torque map {where}: cannot read ({exc})") from exc
    return TorqueMap(speeds, pedals, table)


def read_torque_map(path: Path | str | Traversable) -> TorqueMap:
    """Read a torque-map CSV file (see ``parse_torque_map_csv``).

    Parameters
    ----------
    path : Path, str or Traversable
        The file (a filesystem path or a package resource).

    Returns
    -------
    TorqueMap

    Raises
    ------
    AWInputError
        The file cannot be read or is not a grid.
    """
    source = Path(path) if isinstance(path, str) else path
    try:
        text = source.read_text(encoding="utf-8")
    except OSError as exc:
        raise AWInputError(f"torque map '{source}': cannot read ({exc})") from exc
    return parse_torque_map_csv(text, f"'{source}'")
