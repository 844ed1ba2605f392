"""``Bench``: the engine test bench of Section VII as one immutable value.

A ``Bench`` holds its parameter dict and its torque map; everything derived from them (model,
trim, linearisation, H∞ controller, loop, report, Δ_act) is computed on first access and
memoised on the object. Nothing is cached at module level, so any number of benches with
different parameters can live in one process.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import control
import numpy as np

from aw.bench.controller import BenchController, HinfSettings, design_controller, hinf_weights
from aw.bench.linear import LinearBench, linearise
from aw.bench.model import OperatingPoint, PhysicalBench, ScaledBench
from aw.bench.parameters import (
    PARAMETERS_FILE,
    BenchParameters,
    data_directory,
    entry,
    read_parameters,
)
from aw.bench.references import ReferenceProfile, profile_names, read_profile
from aw.bench.torque_map import TorqueMap, TorqueMapRule, read_torque_map
from aw.bench.trim import solve_trim
from aw.bench.uncertainty import ActuatorDynamics, delta_tilde_hinf
from aw.core.loop import AWLoop, assemble_loop
from aw.errors import AWInputError

__all__ = ["Bench"]


def _lists(M: Any) -> list[list[float]]:
    return [[float(v) for v in row] for row in np.atleast_2d(np.asarray(M, dtype=float))]


@dataclass(frozen=True, eq=False)
class Bench:
    """The engine test bench (eqs. 29–31): parameters, torque map and all that follows.

    Build it with ``Bench.default()`` (the shipped parameters), ``Bench.from_file(path)`` or
    ``Bench.from_dict(d)``; change values with ``with_values``. Derived quantities are
    memoised on the object (``functools.cached_property``). A ``Bench`` pickles as its
    parameters and torque map only; the receiver recomputes what it needs (the design is
    deterministic, and python-control systems do not pickle).

    Parameters
    ----------
    raw : dict
        The parsed parameter dict (deep-copied here; read-only by convention).
    torque_map : TorqueMap
        The static engine map T_E,Stat(n, α).
    source : str
        Where the parameters came from (for ``repr``).
    stable_plant : bool
        Require the linearisation at the operating point to be Hurwitz (default), as the
        paper's global results do; ``False`` (``allowing_unstable_plant``) accepts a plant
        that is unstable at trim, for the regional results (``aw.core.regional``).

    Raises
    ------
    AWInputError
        The parameters are malformed (checked at construction: ``parameters``).
    """

    raw: dict = field(repr=False)
    torque_map: TorqueMap = field(repr=False)
    source: str = "<dict>"
    stable_plant: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.raw, dict):
            raise AWInputError(f"Bench: raw must be a dict, got {type(self.raw).__name__}")
        if not isinstance(self.torque_map, TorqueMap):
            raise AWInputError("Bench: torque_map must be an aw.bench.TorqueMap")
        object.__setattr__(self, "raw", copy.deepcopy(self.raw))
        _ = self.parameters  # validate now, not at the first derived quantity

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, torque_map: TorqueMap | None = None,
                  source: str = "<dict>") -> Bench:
        """A bench from a parameter dict.

        Parameters
        ----------
        d : Mapping
            A parameter dict of the shape of ``aw/data/bench_parameters.json`` (deep-copied).
        torque_map : TorqueMap, optional
            The engine map; default: generated from the dict's ``engine`` rule (so changed
            engine entries take effect).
        source : str
            Origin, for ``repr``.

        Returns
        -------
        Bench
        """
        raw = copy.deepcopy(dict(d))
        if torque_map is None:
            torque_map = TorqueMap.from_rule(TorqueMapRule.from_dict(raw))
        return cls(raw=raw, torque_map=torque_map, source=source)

    @classmethod
    def from_file(cls, path: str | Path | None = None) -> Bench:
        """A bench from a parameter file and the torque-map CSV beside it.

        Parameters
        ----------
        path : str or Path, optional
            The JSON parameter file; default the shipped package data
            ``aw/data/bench_parameters.json``. Its entry ``engine.torque_map_file`` names the
            map's CSV relative to the file's directory; without that entry the map is
            generated from the ``engine`` rule.

        Returns
        -------
        Bench

        Raises
        ------
        AWInputError
            A file cannot be read or is malformed.
        """
        if path is None:
            base: Traversable | Path = data_directory()
            params_file: Traversable | Path = base / PARAMETERS_FILE
            source = f"package data aw/data/{PARAMETERS_FILE}"
        else:
            params_file = Path(path)
            base = params_file.parent
            source = str(params_file)
        raw = read_parameters(params_file)
        if "torque_map_file" in raw.get("engine", {}):
            name = entry(raw, "engine", "torque_map_file")
            if not isinstance(name, str) or not name:
                raise AWInputError("bench parameters: 'engine.torque_map_file' must be a file "
                                   "name")
            tmap = read_torque_map(base / name)
        else:
            tmap = TorqueMap.from_rule(TorqueMapRule.from_dict(raw))
        return cls(raw=raw, torque_map=tmap, source=source)

    @classmethod
    def default(cls) -> Bench:
        """The bench of the shipped parameters (``from_file()``; a new value each call).

        Returns
        -------
        Bench
        """
        return cls.from_file(None)

    def with_values(self, changes: Mapping[tuple[str, str], Any]) -> Bench:
        """A new bench with some entry values replaced.

        Parameters
        ----------
        changes : Mapping
            ``{(section, key): value}``, e.g. ``{("mechanics", "c"): 4000.0}``; each entry
            must exist.

        Returns
        -------
        Bench
            Same torque map unless an ``engine`` entry changed (then generated from the new
            rule).

        Raises
        ------
        AWInputError
            An entry does not exist, or the new parameters are malformed.
        """
        raw = copy.deepcopy(self.raw)
        for (section, key), value in changes.items():
            entry(raw, section, key)  # raises if missing
            raw[section][key]["value"] = copy.deepcopy(value)
        engine_changed = any(section == "engine" for section, _ in changes)
        tmap = None if engine_changed else self.torque_map
        out = Bench.from_dict(raw, torque_map=tmap, source=f"{self.source} (modified)")
        return out if self.stable_plant else out.allowing_unstable_plant()

    def allowing_unstable_plant(self) -> Bench:
        """The same bench, with a plant that is unstable at trim accepted (``stable_plant``).

        Returns
        -------
        Bench
        """
        return replace(self, stable_plant=False)

    # ------------------------------------------------------------------ pickling

    def __getstate__(self) -> dict[str, Any]:
        """Only the fields: the memoised quantities are recomputed after unpickling."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        for name, value in state.items():
            object.__setattr__(self, name, value)

    # ------------------------------------------------------------------ model

    @cached_property
    def parameters(self) -> BenchParameters:
        """The model's numbers (eqs. 29–30, actuators, operating point, scaling)."""
        return BenchParameters.from_dict(self.raw)

    @cached_property
    def torque_map_rule(self) -> TorqueMapRule:
        """The rule the torque map is (or was) generated from (``engine`` section)."""
        return TorqueMapRule.from_dict(self.raw)

    @cached_property
    def physical(self) -> PhysicalBench:
        """The nonlinear bench of eq. (29) in physical units."""
        return PhysicalBench(self.parameters, self.torque_map)

    @cached_property
    def operating_point(self) -> OperatingPoint:
        """The trim at the requested engine speed and shaft torque."""
        return solve_trim(self.parameters, self.torque_map)

    @cached_property
    def scaled(self) -> ScaledBench:
        """The nonlinear bench in scaled deviation coordinates (an
        ``aw.sim.nonlinear.NonlinearPlant``, with ``saturation`` and ``input_delays``)."""
        return ScaledBench(self.parameters, self.torque_map, self.operating_point)

    @cached_property
    def linear(self) -> LinearBench:
        """The linear design model (Jacobians + Padé pedal delay), checked Hurwitz."""
        return linearise(self.scaled, stable_plant=self.stable_plant)

    # ------------------------------------------------------------------ controller

    @cached_property
    def hinf_settings(self) -> HinfSettings:
        """The ``hinf`` section: weights and numerical settings of the design."""
        return HinfSettings.from_dict(self.raw)

    def hinf_weights(self) -> tuple[control.StateSpace, control.StateSpace, np.ndarray]:
        """The weights (W1, W2, Wd) of the mixed-sensitivity design.

        Returns
        -------
        tuple
            See ``aw.bench.controller.hinf_weights``.
        """
        return hinf_weights(self.hinf_settings)

    @cached_property
    def controller(self) -> BenchController:
        """The H∞ controller with exact integral action and its checks."""
        return design_controller(self.linear, self.hinf_settings)

    @property
    def system(self) -> dict:
        """The bench as a SYSTEM.json dict (a fresh copy each access).

        ``{"plant": {A, B, C, D}, "controller": {A, B, C, D}, "saturation": {lower, upper}}``
        in scaled deviation coordinates, lists of lists of floats: plant = ``linear`` (8
        bench states + Padé states, D = 0, inputs [pedal, dyno], outputs [T_S, n_E]);
        controller = ``controller.K`` on e = r − y; saturation = eq. (30) around the
        operating point (asymmetric, contains 0).
        """
        lb, K, sat = self.linear, self.controller.K, self.scaled.saturation
        return {
            "plant": {"A": _lists(lb.A), "B": _lists(lb.B), "C": _lists(lb.C),
                      "D": _lists(lb.D)},
            "controller": {"A": _lists(K.A), "B": _lists(K.B), "C": _lists(K.C),
                           "D": _lists(K.D)},
            "saturation": {"lower": [float(v) for v in sat.lower],
                           "upper": [float(v) for v in sat.upper]},
        }

    @cached_property
    def loop(self) -> AWLoop:
        """The anti-windup loop of eq. (9): ``linear`` with ``controller.K`` and the scaled
        saturation (``aw.core.loop.assemble_loop``)."""
        lb, K, sat = self.linear, self.controller.K, self.scaled.saturation
        return assemble_loop((lb.A, lb.B, lb.C, lb.D),
                             tuple(np.asarray(M) for M in (K.A, K.B, K.C, K.D)),
                             saturation=(sat.lower, sat.upper), stable_plant=self.stable_plant)

    @cached_property
    def _report(self) -> dict:
        lb, bc, sat = self.linear, self.controller, self.scaled.saturation
        out: dict[str, Any] = {f"op_{k}": v for k, v in self.operating_point.report().items()}
        out.update(plant_order=int(lb.A.shape[0]), pade_order=lb.pade_order,
                   slowest_pole_rad_s=float(lb.slowest_pole.real),
                   plant_A_cond=float(np.linalg.cond(lb.A)),
                   saturation_lower=[float(v) for v in sat.lower],
                   saturation_upper=[float(v) for v in sat.upper])
        out.update(bc.report)
        out["design_seconds"] = bc.design_seconds
        return out

    @property
    def report(self) -> dict:
        """Every number the study quotes about the bench (a fresh copy each access).

        Keys: the trim values of ``OperatingPoint.report`` (prefixed ``op_``), the plant's
        ``plant_order``, ``pade_order``, ``slowest_pole_rad_s``, ``plant_A_cond``, the
        saturation limits ``saturation_lower``/``saturation_upper``, the controller metrics
        of ``controller.report`` (order, largest |pole|, conditioning of the balanced stable
        part's A and of the closed-loop A, −3 dB bandwidths of the two tracking channels,
        Hurwitz flag, steady-state error to steps, γ), and ``design_seconds``.
        """
        return copy.deepcopy(self._report)

    # ------------------------------------------------------------------ uncertainty

    @cached_property
    def actuator_dynamics(self) -> ActuatorDynamics:
        """The parameters of eq. (31) (``uncertainty`` section)."""
        return ActuatorDynamics.from_dict(self.raw)

    @cached_property
    def actuator_uncertainty(self) -> control.StateSpace:
        """Δ_act of eq. (31), 2×2, states (output, rate) per channel."""
        return self.actuator_dynamics.statespace()

    @cached_property
    def delta_tilde_norm(self) -> tuple[float, float]:
        """‖Δ̃_act‖∞ = ‖Δ_act − I‖∞ of eqs. (15)/(31): (numerical, analytic).

        Numerical: ``control.linfnorm`` of Δ_act − I. Analytic: the larger channel's
        ``lowpass_deviation_peak(ζ)`` (Δ_act is diagonal).
        """
        return (delta_tilde_hinf(self.actuator_uncertainty),
                self.actuator_dynamics.analytic_peak())

    # ------------------------------------------------------------------ references

    def reference_profile_names(self) -> tuple[str, ...]:
        """Names of the reference profiles (``fig7``, ``fig8``).

        Returns
        -------
        tuple of str
        """
        return profile_names(self.raw)

    def reference_profile(self, name: str) -> ReferenceProfile:
        """The named reference profile, scaled around this bench's operating point.

        Parameters
        ----------
        name : str
            One of ``reference_profile_names()``.

        Returns
        -------
        ReferenceProfile

        Raises
        ------
        AWInputError
            Unknown name or malformed profile.
        """
        y0 = self.operating_point.y
        return read_profile(self.raw, name, (float(y0[0]), float(y0[1])),
                            self.parameters.y_range)
