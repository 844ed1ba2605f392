"""The engine test bench of Section VII (eqs. 29–31) as a value: ``Bench``.

``Bench.default()`` is the bench of the shipped parameters (package data
``aw/data/bench_parameters.json`` and ``aw/data/torque_map.csv``; every number there is marked
as taken from the paper or assumed, with a reason — book appendix,
:ref:`app-bench-assumptions`). ``Bench.from_file(path)`` / ``Bench.from_dict(d)`` build
others; any number of benches can coexist (nothing is cached at module level).

One concept per module:

- ``parameters`` — the parameter file (package data), ``BenchParameters``, names, units;
- ``torque_map`` — the static engine map T_E,Stat(n, α): rule, grid, CSV io, ``TorqueMap``;
- ``model`` — ``PhysicalBench`` (eq. 29 in physical units) and ``ScaledBench`` (scaled
  deviation coordinates, an ``aw.sim.nonlinear.NonlinearPlant``);
- ``trim`` — ``OperatingPoint``;
- ``linear`` — ``LinearBench``: analytic Jacobians + Padé pedal dead time, Hurwitz check;
- ``hinf`` — generic mixed-sensitivity H∞ design with exact integrators;
- ``controller`` — the bench's weights, design and checks (``BenchController``);
- ``uncertainty`` — Δ_act of eq. (31) and ‖Δ_act − I‖∞;
- ``references`` — ``ReferenceProfile`` of Figs. 7 and 8;
- ``testbench`` — ``Bench``, tying them together with memoised derived quantities.
"""

from aw.bench.controller import BenchController, HinfSettings
from aw.bench.linear import LinearBench, pade_realisation
from aw.bench.model import OperatingPoint, PhysicalBench, ScaledBench
from aw.bench.parameters import (
    INPUT_NAMES,
    OUTPUT_NAMES,
    RPM_PER_RAD_S,
    STATE_NAMES,
    BenchParameters,
)
from aw.bench.references import ReferenceProfile
from aw.bench.testbench import Bench
from aw.bench.torque_map import TorqueMap, TorqueMapRule
from aw.bench.uncertainty import ActuatorDynamics, lowpass_deviation_peak

__all__ = [
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "RPM_PER_RAD_S",
    "STATE_NAMES",
    "ActuatorDynamics",
    "Bench",
    "BenchController",
    "BenchParameters",
    "HinfSettings",
    "LinearBench",
    "OperatingPoint",
    "PhysicalBench",
    "ReferenceProfile",
    "ScaledBench",
    "TorqueMap",
    "TorqueMapRule",
    "lowpass_deviation_peak",
    "pade_realisation",
]
