"""Tests of the sweep's parameter space (aw.study.sweep.space, aw/data/bench_ranges.json): the
ranges cover every parameter, points are deterministic and prefix-stable, values respect
their ranges and scales, sampled benches build, and the windup scenario winds up."""

from __future__ import annotations

import copy
import json
from typing import Any

import numpy as np
import pytest
from scipy.stats import qmc

from aw.bench import Bench
from aw.bench.parameters import PARAMETERS_FILE, package_data, read_parameters
from aw.errors import AWInputError, UnstablePlantError
from aw.study import Study
from aw.study.sweep.scenarios import (
    FAMILIES,
    ScenarioBasis,
    family_profile,
    profile_for,
    scenario_profile,
)
from aw.study.sweep.space import ParameterSpace, bench_for, with_paths

#: The fixed windup profile proposed for ``references.profiles``.
WINDUP = {
    "t": [0.0, 1.0, 1.5, 1.5, 2.0, 6.0, 6.0, 7.0, 12.0],
    "T_S": [100.0, 100.0, 100.0, 275.0, 275.0, 275.0, 100.0, 100.0, 100.0],
    "n": [2000.0, 2000.0, 2300.0, 2300.0, 2600.0, 2600.0, 2600.0, 2000.0, 2000.0],
    "duration": 12.0,
}
#: Fig. 7's (and Fig. 8's) manoeuvre as a member of the family: (T_target, scenario).
#: Figs. 7/8 by their rule (aw/data/bench_parameters.json): the target 1.05 times the
#: shipped full-load torque at 2600 rpm (280 Nm, the plateau of its full_load_curve)
FIG7_MEMBER = (1.05 * 280.0, {"delta_n": 600.0, "t_start": 1.0, "ramp_time": 1.0,
                              "step_phase": 0.5, "hold": 4.5, "settle": 5.0})
#: Operating speed below which the assumed map's full-load curve still rises (map cell
#: 1700-1900 rpm holds the start of the 1750 rpm plateau): linearisations there are not
#: Hurwitz at part load (book appendix, app-plant-stability).
PLATEAU_CELL_RPM = 1900.0


@pytest.fixture(scope="module")
def space() -> ParameterSpace:
    return ParameterSpace.from_file()


@pytest.fixture(scope="module")
def params() -> dict:
    return read_parameters(package_data(PARAMETERS_FILE))


@pytest.fixture(scope="module")
def base() -> Bench:
    return Bench.default()


def _leaves(node: Any, path: tuple) -> list[tuple]:
    """Every scalar (or string) under ``node``, as a path."""
    if isinstance(node, dict):
        return [p for k, v in node.items() for p in _leaves(v, path + (k,))]
    if isinstance(node, list):
        return [p for i, v in enumerate(node) for p in _leaves(v, path + (i,))]
    return [path]


def _parameter_leaves(params: dict) -> list[tuple]:
    """Every value of the parameter file, as paths [section, key, index...]; the reference
    profiles as [references, profiles, name]."""
    out = []
    for section, entries in params.items():
        if not isinstance(entries, dict):
            continue  # the file's description
        if section == "references":
            out += [("references", "profiles", name) for name in entries["profiles"]]
            continue
        for key, item in entries.items():
            if isinstance(item, dict) and "value" in item:
                out += _leaves(item["value"], (section, key))
    return out


# ----------------------------------------------------------------------------- the file


def test_ranges_cover_every_parameter(space, params):
    leaves = _parameter_leaves(params)
    assert len(leaves) > 40
    missing = [".".join(map(str, p)) for p in leaves if not space.covers(p)]
    assert not missing, f"neither ranged nor fixed in bench_ranges.json: {missing}"


def test_only_assumed_values_are_ranged(space, params):
    for dim in space.dimensions:
        if dim.group == "bench":
            section, key = dim.key[:2]
            item = params[section][key]
            assert "assumption" in item, f"{dim.name}: the paper's value must stay fixed"
            assert dim.reason.strip() and dim.unit.strip()


def test_paper_values_are_fixed_with_reason(space):
    fixed = {f.key: f.reason for f in space.fixed}
    for k in ("wn_alpha", "zeta_alpha", "wn_TD", "zeta_TD"):
        assert "(31)" in fixed[("uncertainty", k)]
    for k in ("alpha_min", "alpha_max", "T_D_min", "T_D_max"):
        assert "(30)" in fixed[("actuators", k)]
    assert all(reason.strip() for reason in fixed.values())


def test_dimensions(space):
    names = space.names
    assert len(names) == len(set(names)) == len(space) == space.bounds.shape[0]
    assert set(space.scales) <= {"linear", "log"}
    assert np.all(space.bounds[:, 0] < space.bounds[:, 1])
    assert space.families == tuple(FAMILIES)
    for family, parameters in FAMILIES.items():
        ranged = {d.key[1] for d in space.dimensions
                  if d.group == "scenario" and d.key[0] == family}
        fixed = set(space.scenario_fixed(family))
        assert not ranged & fixed and ranged | fixed == set(parameters), family


def test_shipped_bench_is_a_member_of_the_family(space, params):
    for dim in space.dimensions:
        if dim.group != "bench":
            continue
        value = 1.0 if dim.transform == "scale" else _at(params, dim.key)
        assert dim.low <= value <= dim.high, f"{dim.name}: shipped {value} outside range"


def _at(params: dict, path: tuple) -> Any:
    node = params[path[0]][path[1]]["value"]
    for p in path[2:]:
        node = node[p]
    return node


@pytest.mark.parametrize("name", ["fig7", "fig8"])
def test_figure_profiles_are_members_of_the_family(space, base, name):
    T_target, s = FIG7_MEMBER
    got = family_profile(100.0, 2000.0, T_target, **s)
    assert got == base.raw["references"]["profiles"][name]["value"]
    load_fraction = T_target / base.torque_map_rule.full_load_torque(2000.0 + s["delta_n"])
    for dim in space.dimensions:
        if dim.group == "scenario" and dim.key[0] == "step_during_ramp":
            key = dim.key[1]
            v = load_fraction if key == "load_fraction" else s[key]
            assert dim.low <= v <= dim.high, f"{name}: {dim.name} = {v} outside range"
    assert s["settle"] == space.scenario_fixed("step_during_ramp")["settle"]


def test_malformed_entries_are_reported_one_line_each(space):
    d = json.loads((package_data("bench_ranges.json")).read_text(encoding="utf-8"))
    bad = copy.deepcopy(d)
    bad["parameters"][0]["range"] = [0.4, 0.1]                   # low > high
    bad["parameters"][1]["path"] = ["mechanics", "no_such"]        # missing entry
    bad["parameters"][2]["scale"] = "cubic"                        # unknown scale
    bad["parameters"][3]["range"] = [0.0, 6.0]                     # log with low = 0
    del bad["fixed"][0]["reason"]                                  # fixed without reason
    tip_in = bad["scenarios"]["families"][0]
    tip_in["parameters"] = tip_in["parameters"][1:]                # load_fraction gone
    with pytest.raises(AWInputError) as info:
        ParameterSpace.from_dict(bad)
    lines = str(info.value).splitlines()
    assert "6 malformed entries" in lines[0]
    body = "\n".join(lines[1:])
    assert len(lines) == 7
    for needle in ("parameters[0] (mechanics.theta_E)", "parameters[1] (mechanics.no_such)",
                   "parameters[2] (mechanics.c): 'scale'", "parameters[3] (mechanics.d): a "
                   "'log' range", "fixed[0] (engine.rho)", "'load_fraction'"):
        assert needle in body
    overlap = copy.deepcopy(d)
    overlap["fixed"].append({"path": ["mechanics", "c"], "reason": "twice"})
    with pytest.raises(AWInputError, match="overlap"):
        ParameterSpace.from_dict(overlap)


# ----------------------------------------------------------------------------- sampling


def test_point_is_deterministic_from_index_and_seed(space):
    a = space.sample(7, seed=3)
    b = ParameterSpace.from_file().sample(7, seed=3)
    assert a == b
    assert a["index"] == 7 and a["seed"] == 3
    assert space.sample(7, seed=4)["values"] != a["values"]
    assert space.sample(8, seed=3)["values"] != a["values"]
    with pytest.raises(AWInputError):
        space.sample(-1, seed=3)


def test_sobol_is_prefix_stable(space):
    d, seed = len(space), 11
    short = qmc.Sobol(d, scramble=True, rng=np.random.default_rng(seed)).random_base2(4)
    long = qmc.Sobol(d, scramble=True, rng=np.random.default_rng(seed)).random_base2(6)
    np.testing.assert_array_equal(long[:16], short)
    for i in (0, 1, 5, 15, 16, 40, 63):
        np.testing.assert_array_equal(space.unit_point(i, seed), long[i])


def test_values_respect_bounds_and_scales(space):
    m = 64
    units = np.array([space.unit_point(i, 5) for i in range(m)])
    points = [space.from_unit(u) for u in units]
    for k, dim in enumerate(space.dimensions):
        if dim.group == "family":
            continue
        values = np.array([dim.value(u) for u in units[:, k]])
        for p, v in zip(points, values, strict=True):
            used = dim.group == "bench" or dim.key[0] == p["family"]
            assert (dim.name in p["values"]) == used, dim.name
            if used:
                assert p["values"][dim.name] == v
        assert np.all((values >= dim.low) & (values <= dim.high)), dim.name
        back = np.array([dim.unit_coordinate(v) for v in values])
        np.testing.assert_allclose(back, units[:, k], atol=1e-12, err_msg=dim.name)
        # each 1-D projection of 2^6 scrambled Sobol points has one point per 1/64 strip:
        # exactly half below the middle of the scale (geometric mean on a log scale)
        middle = np.sqrt(dim.low * dim.high) if dim.scale == "log" \
            else 0.5 * (dim.low + dim.high)
        assert np.sum(values < middle) == m // 2, dim.name
    log_dim = next(d for d in space.dimensions if d.scale == "log")
    assert log_dim.value(0.5) == pytest.approx(np.sqrt(log_dim.low * log_dim.high))
    # the family coordinate: one point per 1/64 strip, so each family gets an equal share
    shares = {f: sum(p["family"] == f for p in points) for f in space.families}
    assert set(shares.values()) == {m // len(space.families)}, shares


def test_scale_dimension_multiplies_the_curve(space, params):
    point = space.sample(2, seed=0)
    factor = point["values"]["engine.full_load_scale"]
    curve = point["bench"][("engine", "full_load_curve", "torque_Nm")]
    np.testing.assert_allclose(
        curve, factor * np.array(params["engine"]["full_load_curve"]["value"]["torque_Nm"]))


# ----------------------------------------------------------------------------- benches


def test_with_paths(base):
    a = with_paths(base, {("mechanics", "c"): 4000.0})
    b = base.with_values({("mechanics", "c"): 4000.0})
    assert a.raw == b.raw and a.torque_map is base.torque_map
    c = with_paths(base, {("hinf", "W1_torque", "wb"): 12.0})
    w1 = dict(base.raw["hinf"]["W1_torque"]["value"], wb=12.0)
    assert c.raw["hinf"]["W1_torque"]["value"] == w1
    assert base.raw["hinf"]["W1_torque"]["value"]["wb"] != 12.0  # base unchanged
    e = with_paths(base, {("engine", "friction_coefficients", 0): 10.0})
    assert e.raw["engine"]["friction_coefficients"]["value"][0] == 10.0
    assert e.torque_map is not base.torque_map
    n = 2100.0
    assert e.torque_map(n, 0.0) == pytest.approx(base.torque_map(n, 0.0) - 2.0, abs=1e-5)
    for bad in (("mechanics", "no_such"), ("hinf", "W1_torque", "nope"),
                ("engine", "friction_coefficients", 3)):
        with pytest.raises(AWInputError):
            with_paths(base, {bad: 1.0})


def test_family_profile_timing_edges():
    p = family_profile(100.0, 2000.0, 200.0, 500.0, t_start=1.0, ramp_time=2.0,
                       step_phase=1.0, hold=1.5, settle=5.0)
    assert p["t"] == [0.0, 1.0, 3.0, 3.0, 4.5, 4.5, 6.5, 11.5]
    assert p["T_S"] == [100.0, 100.0, 100.0, 200.0, 200.0, 100.0, 100.0, 100.0]
    assert p["n"] == [2000.0, 2000.0, 2500.0, 2500.0, 2500.0, 2500.0, 2000.0, 2000.0]
    q = family_profile(100.0, 2000.0, 200.0, -300.0, t_start=0.5, ramp_time=3.0,
                       step_phase=0.0, hold=1.5, settle=5.0)  # step back at the ramp's end
    assert q["t"] == [0.0, 0.5, 0.5, 3.5, 3.5, 6.5, 11.5]
    assert q["T_S"] == [100.0, 100.0, 200.0, 200.0, 100.0, 100.0, 100.0]
    assert q["duration"] == 11.5
    with pytest.raises(AWInputError):
        family_profile(100.0, 2000.0, 200.0, 0.0, 1.0, 0.0, 0.5, 1.0, 5.0)


#: a member of each family near the middle of its ranges (the shipped fixed values)
MEMBERS = {
    "step_during_ramp": {"load_fraction": 1.05, "delta_n": 600.0, "ramp_time": 1.0,
                         "step_phase": 0.5, "t_start": 1.0, "hold": 4.5, "settle": 5.0},
    "tip_out": {"friction_fraction": 1.25, "delta_n": 0.0, "ramp_time": 1.0,
                "step_phase": 0.5, "t_start": 1.0, "hold": 4.5, "settle": 5.0},
    "deceleration": {"load_fraction": 0.9, "headroom_multiple": 2.0, "drop_fraction": 0.5,
                     "lead": 1.0, "t_start": 1.0, "hold": 3.0, "settle": 5.0,
                     "speed_floor": 800.0, "rate_max": 7000.0},
    "speed_ramp": {"load_fraction": 0.9, "headroom_multiple": 2.0, "rise_fraction": 0.5,
                   "lead": 1.0, "t_start": 1.0, "hold": 3.0, "settle": 5.0,
                   "speed_ceiling": 4000.0, "rate_max": 7000.0},
}


def test_tip_out_asks_beyond_the_motoring_torque(base):
    value, _ = scenario_profile("tip_out", MEMBERS["tip_out"], ScenarioBasis.from_raw(base.raw))
    f0, f1, f2 = base.raw["engine"]["friction_coefficients"]["value"]
    x = 2.0  # 2000 rpm / 1000, no speed change
    assert min(value["T_S"]) == pytest.approx(-1.25 * (f0 + f1 * x + f2 * x * x), rel=1e-12)
    assert value["T_S"][0] == value["T_S"][-1] == 100.0


@pytest.mark.parametrize("family, inertia, limit, sign", [
    ("deceleration", ("mechanics", "theta_D"), 295.0, -1.0),    # dyno: T_S + theta_D |w'|
    ("speed_ramp", ("mechanics", "theta_E"), 280.0, 1.0),       # engine: T_S + theta_E w'
])
def test_rate_families_ask_their_multiple_of_the_headroom(base, family, inertia, limit, sign):
    """Shipped bench: n0 2000 rpm on the 280 Nm plateau, T_D,max 295 Nm (eq. 30)."""
    s = MEMBERS[family]
    value, summary = scenario_profile(family, s, ScenarioBasis.from_raw(base.raw))
    t, n, T = (np.array(value[k]) for k in ("t", "n", "T_S"))
    T_high = 0.9 * 280.0
    assert T.max() == pytest.approx(T_high)
    moving = np.flatnonzero(np.diff(n) * sign > 0)[0]  # the first ramp
    assert n[moving] == 2000.0 and t[moving] == pytest.approx(s["t_start"] + s["lead"])
    rate = (n[moving + 1] - n[moving]) / (t[moving + 1] - t[moving]) * np.pi / 30.0
    theta = base.raw[inertia[0]][inertia[1]]["value"]
    # the actuator is asked its headroom (limit - T_S) times the multiple
    assert (abs(rate) * theta) / (limit - T_high) == pytest.approx(2.0, rel=1e-9)
    end = 800.0 if family == "deceleration" else 4000.0
    assert n[moving + 1] == pytest.approx(2000.0 + 0.5 * (end - 2000.0))
    assert "headroom" in summary
    with pytest.raises(AWInputError, match="rate_max"):
        scenario_profile(family, {**s, "rate_max": 100.0}, ScenarioBasis.from_raw(base.raw))
    with pytest.raises(AWInputError, match="lacks"):
        scenario_profile(family, {k: v for k, v in s.items() if k != "lead"},
                         ScenarioBasis.from_raw(base.raw))
    with pytest.raises(AWInputError, match="unknown scenario family"):
        scenario_profile("part_load", s, ScenarioBasis.from_raw(base.raw))


@pytest.mark.parametrize("family, actuator", [("step_during_ramp", 0), ("tip_out", 0),
                                              ("deceleration", 1), ("speed_ramp", 0)])
def test_each_family_drives_its_actuator_into_the_limit(base, family, actuator):
    """Without AW on the shipped bench, the family's member saturates the actuator it is
    written against (pedal 0, dyno 1)."""
    from aw.study.windup import saturation_seconds
    value, _ = scenario_profile(family, MEMBERS[family], ScenarioBasis.from_raw(base.raw))
    raw = copy.deepcopy(base.raw)
    raw["references"]["profiles"]["member"] = {"value": value, "unit": "s, Nm, rpm"}
    bench = Bench.from_dict(raw, torque_map=base.torque_map)
    seconds = saturation_seconds(Study(bench).simulate(None, profile="member"))
    assert seconds[actuator] > 0.1, seconds


def test_profile_for_starts_at_the_operating_point(space, base):
    point = next(p for p in (space.sample(i, seed=1) for i in range(16))
                 if p["family"] == "step_during_ramp")
    entry = profile_for(point, base)
    assert set(entry) == {"value", "unit", "assumption", "reason"}
    bench = bench_for(point, base, profile_name="scenario")
    ref = bench.reference_profile("scenario")
    assert ref.duration == entry["value"]["duration"]
    np.testing.assert_allclose(ref.physical(0.0), bench.operating_point.y, atol=1e-9)
    np.testing.assert_allclose(ref.scaled(0.0), 0.0, atol=1e-12)
    s = point["scenario"]
    n_target = bench.operating_point.y[1] + s["delta_n"]
    T_target = s["load_fraction"] * bench.torque_map_rule.full_load_torque(n_target)
    assert max(entry["value"]["T_S"], key=lambda v: abs(v - ref.y0[0])) == \
        pytest.approx(T_target)
    assert "scenario" not in base.reference_profile_names()


def test_sampled_benches_build_and_most_are_hurwitz(space, base):
    """Eight points of seed 0. A failing linearisation is a record of the sweep, not a bug:
    each failure here must be the documented one (an operating speed below the full-load
    plateau of the assumed map, where dT_E,Stat/domega_E > 0 at part load)."""
    ok, failed = [], []
    for i in range(8):
        point = space.sample(i, seed=0)
        bench = bench_for(point, base)
        assert bench.operating_point.residual < 1e-6
        try:
            poles = bench.linear.poles
        except UnstablePlantError:
            failed.append(point["values"]["operating_point.speed"])
            continue
        assert np.all(poles.real < 0)
        ok.append(i)
    assert len(ok) >= 4, f"most sampled benches fail: speeds {failed}"
    assert all(n < PLATEAU_CELL_RPM for n in failed), failed


# ----------------------------------------------------------------------------- windup


def test_windup_profile_saturates_for_two_seconds(base):
    """L = 0 on the shipped bench: the pedal saturates for >= 2 s (about 4.4 s)."""
    profiles = base.raw["references"]["profiles"]
    if "windup" in profiles:  # merged into the parameter file: it must be this one
        assert profiles["windup"]["value"] == WINDUP
        bench = base
    else:
        raw = copy.deepcopy(base.raw)
        raw["references"]["profiles"]["windup"] = {"value": WINDUP, "unit": "s, Nm, rpm"}
        bench = Bench.from_dict(raw, torque_map=base.torque_map)
    assert family_profile(100.0, 2000.0, 275.0, **FIG7_MEMBER[1]) == WINDUP
    run = Study(bench).simulate(None, profile="windup")
    u_in = run.u_act if run.u_act is not None else run.u_c
    seconds = np.mean(np.abs(u_in - run.u_p) > 1e-9, axis=0) * (run.t[-1] - run.t[0])
    assert seconds[0] >= 2.0, seconds
    speed = run.y[:, 1] * bench.parameters.y_range[1] + bench.operating_point.y[1]
    assert speed.min() > 1500.0  # winds up without stalling the engine


def test_outside_names_every_value_beyond_its_plausible_range(space, base):
    raw = copy.deepcopy(base.raw)
    assert space.outside(raw) == []                          # the shipped bench is inside
    raw["mechanics"]["theta_E"]["value"] = 4.0               # ten times the largest 0.4
    raw["engine"]["full_load_curve"]["value"]["torque_Nm"] = [
        1.2 * v for v in base.raw["engine"]["full_load_curve"]["value"]["torque_Nm"]]
    lines = space.outside(raw)
    assert len(lines) == 2
    assert lines[0].startswith("mechanics.theta_E = 4.0") and "[0.1, 0.4]" in lines[0]
    assert "engine.full_load_scale = factor 1.2" in lines[1] and "[0.75, 1.05]" in lines[1]
