"""The reference scenarios of the sweep: families of manoeuvres that ask an actuator for more
than it has, with amplitudes stated relative to the actuator's headroom.

Anti-windup is for a demand the actuators cannot meet. Each family is one way a transient
test-bench cycle makes that demand; its parameters are ranged (or fixed, with the reason) in
the ``scenarios`` section of ``aw/data/bench_ranges.json``:

``step_during_ramp`` (full-load tip-in)
    During a speed ramp by ``delta_n`` the shaft-torque reference steps to ``load_fraction``
    times the full-load torque at the target speed; after ``hold`` it steps back and the
    speed ramps back (the shape of the paper's Fig. 7). The pedal saturates at its maximum.
``tip_out`` (overrun below motoring friction)
    The same shape, with the target ``friction_fraction`` times the motoring torque at the
    target speed (the engine torque at pedal 0, negative): the pedal saturates at 0.
``deceleration`` (fast speed drop at high torque)
    The shaft torque steps to ``load_fraction`` of full load; after ``lead`` the speed drops
    by ``drop_fraction`` of the way to ``speed_floor``, at the rate for which the
    dynamometer must absorb ``headroom_multiple`` times its headroom ``T_D,max − T_S``
    (shaft torque held, so the dyno torque is ``T_S + θ_D |ω̇|``); after ``hold`` the torque
    steps back and the speed ramps back at the same rate.
``speed_ramp`` (fast speed rise at high torque)
    As ``deceleration`` upwards, by ``rise_fraction`` of the way to ``speed_ceiling``, at the
    rate for which the engine must give ``headroom_multiple`` times its pedal headroom
    ``T_max(n0) − T_S`` (the engine torque is ``T_S + θ_E ω̇``).

A rate that would exceed the family's ``rate_max`` (what a dynamic bench can drive) is
outside the family: the scenario is refused with the reason, never clipped.

* :data:`FAMILIES` — the families and their parameters;
* :func:`read_scenarios` — the ``scenarios`` section of a ranges file, checked;
* :func:`scenario_profile` — a family's breakpoints on a given bench;
* :func:`profile_for` — the reference profile of a sampled point;
* :func:`family_profile` — the breakpoints of the tip-in shape (``step_during_ramp``).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aw.bench import Bench
from aw.bench.parameters import (
    PARAMETERS_FILE,
    BenchParameters,
    entry,
    package_data,
    read_parameters,
)
from aw.bench.torque_map import TorqueMapRule
from aw.errors import AWInputError
from aw.study.sweep.entries import Dimension, FixedEntry, finite, range_error, set_path, text

__all__ = ["FAMILIES", "ScenarioBasis", "family_profile", "profile_for", "read_scenarios",
           "scenario_profile"]

_TIMING = ("t_start", "hold", "settle")
#: Each family's parameters (every one ranged or fixed in the ranges file).
FAMILIES: dict[str, tuple[str, ...]] = {
    "step_during_ramp": ("load_fraction", "delta_n", "ramp_time", "step_phase", *_TIMING),
    "tip_out": ("friction_fraction", "delta_n", "ramp_time", "step_phase", *_TIMING),
    "deceleration": ("load_fraction", "headroom_multiple", "drop_fraction", "lead", *_TIMING,
                     "speed_floor", "rate_max"),
    "speed_ramp": ("load_fraction", "headroom_multiple", "rise_fraction", "lead", *_TIMING,
                   "speed_ceiling", "rate_max"),
}
_RPM = 30.0 / math.pi  # rad/s -> rpm


@dataclass(frozen=True)
class ScenarioBasis:
    """What a scenario's amplitudes are relative to: the bench's operating point (T0, n0),
    its engine map rule, and its parameters (inertias, the dynamometer's limits)."""

    T0: float
    n0: float
    rule: TorqueMapRule
    parameters: BenchParameters

    @classmethod
    def from_raw(cls, raw: Mapping[str, Any]) -> ScenarioBasis:
        """Read the basis from a parameter dict (the shape of ``bench_parameters.json``)."""
        return cls(T0=float(entry(raw, "operating_point", "shaft_torque")),
                   n0=float(entry(raw, "operating_point", "speed")),
                   rule=TorqueMapRule.from_dict(dict(raw)),
                   parameters=BenchParameters.from_dict(dict(raw)))


# ---------------------------------------------------------------------------- the file


def read_scenarios(d: Any, errors: list[str]) -> tuple[list[Dimension],
                                                       dict[str, dict[str, FixedEntry]]]:
    """Check the ``scenarios`` section of a ranges file.

    Parameters
    ----------
    d : Any
        The section: ``{"families": [{"family", "description", "parameters", "fixed"}]}``.
    errors : list of str
        Appended to, one line per malformed entry.

    Returns
    -------
    dimensions : list of Dimension
        ``scenario.family`` (the coordinate that picks a family, when there are several),
        then each family's ranged parameters as ``scenario.<family>.<name>``.
    fixed : dict
        ``{family: {name: FixedEntry}}`` of the parameters that are not varied.
    """
    dims: list[Dimension] = []
    fixed: dict[str, dict[str, FixedEntry]] = {}
    families = d.get("families") if isinstance(d, Mapping) else None
    if not isinstance(families, list) or not families:
        errors.append("'scenarios' must be an object with a non-empty list 'families'")
        return dims, fixed
    ranged: list[Dimension] = []
    for j, fam in enumerate(families):
        name = fam.get("family") if isinstance(fam, Mapping) else None
        if name not in FAMILIES or name in fixed:
            errors.append(f"scenarios.families[{j}]: 'family' must be one of "
                          f"{tuple(FAMILIES)}, each once; got {name!r}")
            continue
        if text(fam, "description") is None:
            errors.append(f"scenarios.families[{j}] ({name}): needs a 'description'")
        fixed[name] = {}
        seen: list[str] = []
        for kind in ("parameters", "fixed"):
            for i, e in enumerate(fam.get(kind, [])):
                key = e.get("name") if isinstance(e, Mapping) else None
                where = f"scenarios.{name}.{kind}[{i}] ({key})"
                if key not in FAMILIES[name]:
                    errors.append(f"{where}: 'name' must be one of {FAMILIES[name]}")
                    continue
                if kind == "parameters":
                    msg = range_error(e)
                elif not finite(e.get("value")) or text(e, "reason") is None:
                    msg = "needs a finite 'value' and a non-empty 'reason'"
                else:
                    msg = None
                if msg is not None:
                    errors.append(f"{where}: {msg}")
                    continue
                seen.append(key)
                if kind == "parameters":
                    ranged.append(Dimension(name=f"scenario.{name}.{key}", group="scenario",
                                            key=(name, key), low=float(e["range"][0]),
                                            high=float(e["range"][1]), scale=e["scale"],
                                            unit=e["unit"], reason=e["reason"]))
                else:
                    fixed[name][key] = FixedEntry(key=(name, key), reason=e["reason"],
                                                  value=float(e["value"]))
        for key in FAMILIES[name]:
            if (n := seen.count(key)) != 1:
                errors.append(f"scenario {name} parameter '{key}': ranged or fixed {n} times "
                              "(needs exactly once)")
    if len(fixed) > 1:
        dims.append(Dimension(name="scenario.family", group="family", key="family",
                              low=0.0, high=float(len(fixed)), scale="linear", unit="-",
                              reason="which family: the unit interval split into equal parts, "
                                     "in the file's order"))
    return dims + ranged, fixed


# ---------------------------------------------------------------------------- breakpoints


def _breakpoints(speed: Sequence[tuple[float, float]],
                 steps: Sequence[tuple[float, float]], T_init: float) -> dict[str, Any]:
    """Merge a piecewise-linear speed (knots ``(t, n)`` from 0 to the end) with a piecewise
    constant shaft torque (``T_init``, then ``(t, T)`` steps): a repeated time is a step."""
    knots_t = [t for t, _ in speed]
    knots_n = [n for _, n in speed]
    at = dict(steps)
    t: list[float] = []
    T: list[float] = []
    n: list[float] = []
    current = T_init
    for x in sorted(set(knots_t) | set(at)):
        nx = float(np.interp(x, knots_t, knots_n))
        if x in at:
            t += [x, x]
            T += [current, at[x]]
            n += [nx, nx]
            current = at[x]
        else:
            t.append(x)
            T.append(current)
            n.append(nx)
    return {"t": [float(v) for v in t], "T_S": [float(v) for v in T],
            "n": [float(v) for v in n], "duration": float(knots_t[-1])}


def family_profile(T0: float, n0: float, T_target: float, delta_n: float, t_start: float,
                   ramp_time: float, step_phase: float, hold: float,
                   settle: float) -> dict[str, Any]:
    """Breakpoints of the tip-in shape (``step_during_ramp``, and ``tip_out``).

    From (T0, n0): the speed ramps by ``delta_n`` over ``ramp_time`` from ``t_start``; the
    shaft torque steps to ``T_target`` at ``t_step = t_start + step_phase · ramp_time``; at
    ``t_down = max(t_step + hold, t_start + ramp_time)`` it steps back to T0 and the speed
    ramps back to n0 over ``ramp_time``; the run ends ``settle`` after that.

    Parameters
    ----------
    T0, n0 : float
        Start (the operating point) [Nm], [rpm].
    T_target : float
        Shaft torque after the step [Nm].
    delta_n : float
        Speed change [rpm].
    t_start, ramp_time, hold, settle : float
        Timing [s]; ``ramp_time``, ``hold`` > 0, ``t_start``, ``settle`` >= 0.
    step_phase : float
        In [0, 1].

    Returns
    -------
    dict
        ``{"t", "T_S", "n", "duration"}`` as in ``references.profiles.*.value``; a repeated
        time is a step.

    Raises
    ------
    AWInputError
        A timing value is out of its domain.
    """
    if not (ramp_time > 0 and hold > 0 and t_start >= 0 and settle >= 0
            and 0 <= step_phase <= 1):
        raise AWInputError("step_during_ramp: needs ramp_time, hold > 0, t_start, settle >= 0 "
                           "and step_phase in [0, 1]")
    t_step = t_start + step_phase * ramp_time
    t_up = t_start + ramp_time
    t_down = max(t_step + hold, t_up)
    t_back = t_down + ramp_time
    speed = [(0.0, n0), (t_start, n0), (t_up, n0 + delta_n), (t_down, n0 + delta_n),
             (t_back, n0), (t_back + settle, n0)]
    return _breakpoints(speed, [(t_step, T_target), (t_down, T0)], T0)


def _rate_profile(b: ScenarioBasis, T_high: float, delta_n: float, rate_rpm_s: float,
                  s: Mapping[str, float]) -> dict[str, Any]:
    """Torque step to ``T_high`` at ``t_start``; after ``lead`` the speed ramps by
    ``delta_n`` at ``rate_rpm_s``; after ``hold`` the torque steps back and the speed ramps
    back at the same rate; ``settle`` after that the run ends."""
    ramp = abs(delta_n) / rate_rpm_s
    t_r = s["t_start"] + s["lead"]
    t_down = t_r + ramp + s["hold"]
    speed = [(0.0, b.n0), (t_r, b.n0), (t_r + ramp, b.n0 + delta_n), (t_down, b.n0 + delta_n),
             (t_down + ramp, b.n0), (t_down + ramp + s["settle"], b.n0)]
    return _breakpoints(speed, [(s["t_start"], T_high), (t_down, b.T0)], b.T0)


def scenario_profile(family: str, s: Mapping[str, float],
                     basis: ScenarioBasis) -> tuple[dict[str, Any], str]:
    """The breakpoints of a family's scenario on a bench.

    Parameters
    ----------
    family : str
        A key of :data:`FAMILIES`.
    s : Mapping
        Every parameter of the family.
    basis : ScenarioBasis
        The bench's operating point, map rule, inertias and dyno limit.

    Returns
    -------
    value : dict
        ``{"t", "T_S", "n", "duration"}``.
    summary : str
        The demand in physical terms (target torque, rate, headroom).

    Raises
    ------
    AWInputError
        Unknown family, a missing parameter, a timing out of its domain, no headroom to
        state the amplitude against, or a rate beyond ``rate_max``.
    """
    if family not in FAMILIES:
        raise AWInputError(f"unknown scenario family {family!r}: one of {tuple(FAMILIES)}")
    missing = [k for k in FAMILIES[family] if k not in s]
    if missing:
        raise AWInputError(f"scenario {family} lacks {missing}")
    s = {k: float(s[k]) for k in FAMILIES[family]}
    if not (s["hold"] > 0 and s["t_start"] >= 0 and s["settle"] >= 0
            and s.get("lead", 1.0) >= 0):
        raise AWInputError(f"scenario {family}: needs hold > 0 and t_start, lead, settle >= 0")
    b, p = basis, basis.parameters
    if family in ("step_during_ramp", "tip_out"):
        n_target = b.n0 + s["delta_n"]
        if family == "step_during_ramp":
            ref = float(b.rule.full_load_torque(n_target))
            T_target, what = s["load_fraction"] * ref, "full load"
        else:
            ref = float(b.rule.friction_torque(n_target))
            if not ref < 0:
                raise AWInputError("tip_out: the motoring torque at the target speed is not "
                                   "negative, so there is no overrun to ask beyond")
            T_target, what = s["friction_fraction"] * ref, "motoring torque"
        value = family_profile(b.T0, b.n0, T_target, s["delta_n"], s["t_start"],
                               s["ramp_time"], s["step_phase"], s["hold"], s["settle"])
        return value, (f"from {b.T0:.6g} Nm, {b.n0:.6g} rpm to {T_target:.6g} Nm "
                       f"({T_target / ref:.3g} x {what} {ref:.6g} Nm at {n_target:.6g} rpm)")
    T_max0 = float(b.rule.full_load_torque(b.n0))
    T_high = s["load_fraction"] * T_max0
    if family == "deceleration":
        headroom, inertia, who = p.T_D_max - T_high, p.theta_D, "dynamometer"
        delta_n = -s["drop_fraction"] * (b.n0 - s["speed_floor"])
    else:
        headroom, inertia, who = T_max0 - T_high, p.theta_E, "engine"
        delta_n = s["rise_fraction"] * (s["speed_ceiling"] - b.n0)
    if not (headroom > 0 and delta_n != 0):
        raise AWInputError(f"{family}: the {who} has no headroom at {T_high:.6g} Nm, or the "
                           "operating speed is at the end of the speed range")
    rate = s["headroom_multiple"] * headroom / inertia * _RPM  # rpm/s
    if rate > s["rate_max"]:
        raise AWInputError(f"{family}: {s['headroom_multiple']:.3g} x the {who}'s headroom "
                           f"{headroom:.4g} Nm asks {rate:.0f} rpm/s, beyond the bench's "
                           f"rate_max {s['rate_max']:.0f} rpm/s")
    value = _rate_profile(b, T_high, delta_n, rate, s)
    return value, (f"at {T_high:.6g} Nm ({s['load_fraction']:.3g} x full load {T_max0:.6g} "
                   f"Nm) the speed moves {delta_n:+.6g} rpm from {b.n0:.6g} rpm at "
                   f"{rate:.0f} rpm/s: {s['headroom_multiple']:.3g} x the {who}'s headroom "
                   f"{headroom:.4g} Nm")


def profile_for(point: Mapping[str, Any], base: Bench | None = None) -> dict[str, Any]:
    """The reference profile of a point's scenario, in the JSON shape of the parameter
    file's ``references.profiles`` entries.

    The scenario starts at the point's operating point (the bench's trim); its amplitudes are
    stated against the point's own bench (full load, motoring torque, inertias, dyno limit).

    Parameters
    ----------
    point : Mapping
        A point of ``ParameterSpace.sample`` (``"family"``, ``"scenario"``, ``"bench"``).
    base : Bench, optional
        The bench the point changes; default ``Bench.default()`` (only its parameters are
        read: no bench is built).

    Returns
    -------
    dict
        ``{"value": {"t", "T_S", "n", "duration"}, "unit", "assumption", "reason"}``.

    Raises
    ------
    AWInputError
        As :func:`scenario_profile`.
    """
    raw = read_parameters(package_data(PARAMETERS_FILE)) if base is None else \
        copy.deepcopy(base.raw)
    for path, value in point["bench"].items():
        set_path(raw, tuple(path), value)
    family = point["family"]
    s = dict(point["scenario"])
    value, summary = scenario_profile(family, s, ScenarioBasis.from_raw(raw))
    pretty = ", ".join(f"{k} {float(s[k]):.6g}" for k in FAMILIES[family])
    return {
        "value": value,
        "unit": "s, Nm, rpm",
        "assumption": f"scenario {family} of point {point.get('index')} (seed "
                      f"{point.get('seed')}): {pretty}; {summary}",
        "reason": "sampled from the scenario ranges of aw/data/bench_ranges.json",
    }
