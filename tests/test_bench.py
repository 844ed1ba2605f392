"""Tests of the engine test bench (aw.bench): parameters, model, trim, linearisation,
controller, uncertainty, references, and the ``Bench`` value itself."""

from __future__ import annotations

import copy
import json
import math
import pickle
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.linalg

from aw.bench import Bench, ScaledBench, TorqueMap, hinf, lowpass_deviation_peak, pade_realisation
from aw.bench.parameters import RPM_PER_RAD_S, data_directory
from aw.bench.references import ReferenceProfile
from aw.bench.torque_map import generate_torque_map, read_torque_map, write_torque_map
from aw.core.loop import AWLoop, assemble_loop, closed_loop_matrices
from aw.errors import AWInputError, UnstablePlantError
from aw.sim.nonlinear import NonlinearPlant

pytestmark = pytest.mark.pins  # figures at tolerances a BLAS kernel could break

BASELINE = json.loads((Path(__file__).parent / "data" / "regression_baseline.json").read_text())

# ----------------------------------------------------------------------------- helpers


@pytest.fixture(scope="module")
def bench() -> Bench:
    """One default bench for the module (the design runs once)."""
    return Bench.default()


def _fd_jacobians(plant: ScaledBench, x: np.ndarray, u: np.ndarray, h: float = 1e-6):
    n, m = plant.n_states, plant.n_inputs
    A = np.zeros((n, n))
    B = np.zeros((n, m))
    C = np.zeros((plant.n_outputs, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        A[:, k] = (plant.derivative(x + e, u) - plant.derivative(x - e, u)) / (2 * h)
        C[:, k] = (plant.output(x + e) - plant.output(x - e)) / (2 * h)
    for k in range(m):
        e = np.zeros(m)
        e[k] = h
        B[:, k] = (plant.derivative(x, u + e) - plant.derivative(x, u - e)) / (2 * h)
    return A, B, C


def _simulate_fig(bench: Bench, profile: ReferenceProfile,
                  dt: float = 5e-4) -> dict[str, np.ndarray]:
    """Nonlinear bench, true pedal dead time, saturation, linear controller (no AW)."""
    plant = bench.scaled
    sat = plant.saturation
    K = bench.controller.K
    Ac, Bc, Cc, Dc = (np.asarray(M) for M in (K.A, K.B, K.C, K.D))
    nc = Ac.shape[0]
    # exact ZOH step of the controller (it has a lightly damped copy of the shaft mode)
    F = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((2, nc + 2))]]) * dt)
    Ad, Bd = F[:nc, :nc], F[:nc, nc:]
    n_delay = round(plant.input_delays[0] / dt)
    buf = [0.0] * n_delay
    x, xc = plant.x0.copy(), np.zeros(K.nstates)
    steps = round(profile.duration / dt)
    out = {"t": np.zeros(steps), "y": np.zeros((steps, 2)), "uc": np.zeros((steps, 2))}
    for k in range(steps):
        t = k * dt
        y = plant.output(x)
        e = profile(t) - y
        uc = Cc @ xc + Dc @ e
        up = np.clip(uc, sat.lower, sat.upper)
        buf.append(up[0])
        u = np.array([buf.pop(0), up[1]])
        k1 = plant.derivative(x, u)
        k2 = plant.derivative(x + dt * k1, u)
        x = x + 0.5 * dt * (k1 + k2)
        xc = Ad @ xc + Bd @ e
        out["t"][k], out["y"][k], out["uc"][k] = t, y, uc
    return out


def _shaft_mode(bench: Bench) -> complex:
    """The lightly damped shaft pole (upper half-plane) of the linearisation: the pole
    nearest to the two-inertia formula, −d k/2 + j √(c k − (d k/2)²), k = 1/θ_E + 1/θ_D."""
    p = bench.parameters
    k = 1.0 / p.theta_E + 1.0 / p.theta_D
    want = complex(-p.d * k / 2, math.sqrt(p.c * k - (p.d * k / 2) ** 2))
    poles = bench.linear.poles
    return complex(poles[np.argmin(np.abs(poles - want))])


# ----------------------------------------------------------------------------- parameters


def test_parameters_json_every_entry_documented(bench: Bench) -> None:
    data = bench.raw
    count = 0
    for section, entries in data.items():
        if not isinstance(entries, dict):
            continue
        items = entries.get("profiles", entries) if section == "references" else entries
        for key, entry in items.items():
            if not isinstance(entry, dict):
                continue
            count += 1
            assert "value" in entry and "unit" in entry, f"{section}.{key}"
            assert "source" in entry or ("assumption" in entry and "reason" in entry), \
                f"{section}.{key} has neither a source nor an assumption with a reason"
    assert count >= 30
    # reasons cite only what ships with the repository (the book appendix), no outside notes
    text = (data_directory() / "bench_parameters.json").read_text(encoding="utf-8")
    assert "§" not in text and "seeds/" not in text  # no section of an outside file, no path


def test_package_data_read_independently_of_the_working_directory(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    b = Bench.default()
    assert "package data" in b.source
    assert b.torque_map.shape == (21, 11)
    assert Path(str(data_directory())).resolve().parent.name == "aw"


def test_malformed_parameters_raise_naming_the_entry(bench: Bench) -> None:
    d = copy.deepcopy(bench.raw)
    d["mechanics"]["c"]["value"] = -1.0
    with pytest.raises(AWInputError, match="mechanics.c"):
        Bench.from_dict(d)
    d = copy.deepcopy(bench.raw)
    del d["actuators"]["pedal_wn"]
    with pytest.raises(AWInputError, match="actuators.pedal_wn"):
        Bench.from_dict(d)
    with pytest.raises(AWInputError, match="mechanics.nope"):
        bench.with_values({("mechanics", "nope"): 1.0})


def test_raw_is_a_deep_copy(bench: Bench) -> None:
    d = copy.deepcopy(bench.raw)
    b = Bench.from_dict(d)
    d["mechanics"]["c"]["value"] = 1.0
    assert b.raw["mechanics"]["c"]["value"] == 5000.0
    assert b.parameters.c == 5000.0


# ----------------------------------------------------------------------------- torque map


def test_torque_map_csv_shape_and_monotone_in_pedal(bench: Bench) -> None:
    tmap = read_torque_map(data_directory() / "torque_map.csv")
    np.testing.assert_array_equal(tmap.table, bench.torque_map.table)  # the CSV is what's read
    assert tmap.shape == (21, 11)
    assert tmap.speeds[0] == 700 and tmap.speeds[-1] == 4700
    assert tmap.pedals[0] == 0 and tmap.pedals[-1] == 100
    assert np.all(np.diff(tmap.table, axis=1) > 0), "T_E,Stat must increase with the pedal"
    assert np.all(tmap.table[:, 0] < 0), "zero pedal gives the (negative) friction torque"
    assert np.all(np.diff(tmap.table[:, 0]) < 0), "friction grows with speed"
    assert tmap.table[:, -1].max() == pytest.approx(280.0)
    # the committed CSV is the documented rule
    _, _, table = generate_torque_map(bench.torque_map_rule)
    np.testing.assert_allclose(tmap.table, table, atol=1e-5)


def test_torque_map_write_read_round_trip(bench: Bench, tmp_path: Path) -> None:
    path = write_torque_map(tmp_path / "map.csv", bench.torque_map_rule)
    tmap = read_torque_map(path)
    _, _, table = generate_torque_map(bench.torque_map_rule)
    np.testing.assert_allclose(tmap.table, table, atol=5e-7)
    with pytest.raises(AWInputError, match="cannot read"):
        read_torque_map(tmp_path / "missing.csv")


def test_torque_map_bilinear_interpolation(bench: Bench) -> None:
    tmap = bench.torque_map
    i, j = 6, 4
    assert tmap(tmap.speeds[i], tmap.pedals[j]) == pytest.approx(tmap.table[i, j], abs=1e-12)
    n = 0.25 * tmap.speeds[i] + 0.75 * tmap.speeds[i + 1]
    a = 0.5 * (tmap.pedals[j] + tmap.pedals[j + 1])
    cell = tmap.table[i:i + 2, j:j + 2]
    want = 0.25 * cell[0].mean() + 0.75 * cell[1].mean()
    assert tmap(n, a) == pytest.approx(want, abs=1e-12)
    value, dn, da = tmap.gradient(n, a)
    assert value == pytest.approx(want, abs=1e-12)
    assert dn == pytest.approx((cell[1].mean() - cell[0].mean()) / 200.0, rel=1e-12)
    # clamped outside the grid
    assert tmap(100.0, 150.0) == pytest.approx(tmap.table[0, -1])
    with pytest.raises(AWInputError):
        TorqueMap(np.array([0.0, 1.0, 3.0]), np.array([0.0, 1.0]), np.zeros((3, 2)))


# ----------------------------------------------------------------------------- trim, scaling


def test_operating_point_trim(bench: Bench) -> None:
    op = bench.operating_point
    f = bench.physical.derivative(op.x, op.u)
    scale = np.array(bench.parameters.x_range)
    assert np.max(np.abs(f / scale)) < 1e-12
    assert op.y[0] == pytest.approx(100.0) and op.y[1] == pytest.approx(2000.0)
    assert 0.0 < op.alpha0 < 100.0 and op.T_D0 == pytest.approx(100.0)
    assert bench.torque_map(2000.0, op.alpha0) == pytest.approx(100.0, abs=1e-9)
    rep = op.report()
    assert rep["alpha0_pct"] == pytest.approx(op.alpha0) and rep["residual"] < 1e-9


def test_scaled_plant_at_x0_has_zero_derivative_and_output(bench: Bench) -> None:
    plant = bench.scaled
    assert isinstance(plant, NonlinearPlant)
    assert plant.x0.shape == (8,)
    np.testing.assert_array_equal(plant.derivative(plant.x0, np.zeros(2)), np.zeros(8))
    np.testing.assert_allclose(plant.output(plant.x0), np.zeros(2), atol=1e-12)
    # and not zero elsewhere (the check can fail)
    assert np.max(np.abs(plant.derivative(plant.x0, np.array([0.1, 0.0])))) > 1.0


def test_scaled_plant_matches_physical_model(bench: Bench) -> None:
    plant = bench.scaled
    rng = np.random.default_rng(1)
    x, u = 0.2 * rng.standard_normal(8), 0.2 * rng.standard_normal(2)
    xp, up = plant.to_physical_state(x), plant.to_physical_input(u)
    f_phys = bench.physical.derivative(xp, up)
    np.testing.assert_allclose(plant.derivative(x, u) * np.array(plant.p.x_range), f_phys,
                               rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(plant.to_physical_output(plant.output(x)),
                               bench.physical.output(xp), rtol=1e-12)
    np.testing.assert_allclose(plant.from_physical_output(plant.to_physical_output(x[:2])),
                               x[:2], rtol=1e-12)
    np.testing.assert_allclose(plant.from_physical_input(up), u, rtol=1e-12)


def test_saturation_limits_contain_zero_and_are_asymmetric(bench: Bench) -> None:
    plant = bench.scaled
    sat = plant.saturation
    assert np.all(sat.lower < 0) and np.all(sat.upper > 0)
    assert not np.allclose(-sat.lower, sat.upper)
    op = bench.operating_point
    np.testing.assert_allclose(sat.lower, [-op.alpha0 / 100, (-295 - op.T_D0) / 295])
    np.testing.assert_allclose(sat.upper, [(100 - op.alpha0) / 100, (295 - op.T_D0) / 295])
    np.testing.assert_allclose(plant.to_physical_input(sat.lower), [0.0, -295.0], atol=1e-12)
    np.testing.assert_allclose(plant.to_physical_input(sat.upper), [100.0, 295.0], atol=1e-12)
    assert plant.input_delays == (pytest.approx(0.04), 0.0)


# ----------------------------------------------------------------------------- linearisation


@pytest.mark.parametrize("where", ["trim", "off_trim"])
def test_jacobians_match_finite_differences(bench: Bench, where: str) -> None:
    plant = bench.scaled
    if where == "trim":
        x, u = plant.x0, np.zeros(2)
    else:  # inside a map cell, away from the grid lines; T_E off its static value
        x = np.array([0.1, 0.8, 0.63, -0.2, 0.13, 0.3, 0.05, -0.4])
        u = np.array([0.07, -0.2])
        xp = plant.to_physical_state(x)
        n_rpm = xp[2] * RPM_PER_RAD_S
        assert abs((n_rpm - 700) / 200 - round((n_rpm - 700) / 200)) > 0.05
    A, B, C = plant.jacobians(x, u)
    Af, Bf, Cf = _fd_jacobians(plant, x, u)
    np.testing.assert_allclose(A, Af, rtol=1e-6, atol=1e-6 * np.max(np.abs(A)))
    np.testing.assert_allclose(B, Bf, rtol=1e-6, atol=1e-6 * np.max(np.abs(B)))
    np.testing.assert_allclose(C, Cf, rtol=1e-6, atol=1e-9)


def test_linear_bench_hurwitz_and_slowest_pole(bench: Bench) -> None:
    lb = bench.linear
    p = bench.parameters
    assert lb.A.shape == (8 + p.pade_order,) * 2
    assert lb.B.shape == (8 + p.pade_order, 2) and lb.C.shape == (2, 8 + p.pade_order)
    assert np.max(lb.poles.real) < 0
    assert lb.slowest_pole.real == pytest.approx(np.max(np.linalg.eigvals(lb.A).real))
    # rigid-body mode: real, slow, set by dT_E,Stat/domega_E < 0 (book appendix,
    # app-plant-stability)
    assert abs(lb.slowest_pole.imag) < 1e-12 and -1.0 < lb.slowest_pole.real < -0.01
    # delay-free part equals the Jacobian, the Pade part has the DC gain 1
    np.testing.assert_allclose(lb.A[:8, :8], bench.scaled.jacobians()[0])
    G = control.ss(lb.A, lb.B, lb.C, 0)
    G8 = control.ss(lb.A8, lb.B8, lb.C8, 0)
    np.testing.assert_allclose(control.dcgain(G), control.dcgain(G8), rtol=1e-9, atol=1e-9)
    # steady state: T_S = T_D, so the scaled DC gain dyno -> shaft torque is 1 (same range)
    assert control.dcgain(G)[0, 1] == pytest.approx(1.0, rel=1e-9)
    assert abs(control.dcgain(G)[0, 0]) < 1e-9


def test_unstable_linearisation_raises_naming_eigenvalues(bench: Bench) -> None:
    """A map that rises with speed at n0 (friction falling with speed) gives an unstable
    rigid-body mode; the design model refuses it and names the eigenvalue."""
    b = bench.with_values({("engine", "friction_coefficients"): [8.0, -10.0, 0.0]})
    assert b.torque_map(2100.0, 40.0) > b.torque_map(1900.0, 40.0)
    eig = np.linalg.eigvals(b.scaled.jacobians()[0])  # the Pade block is stable, triangular
    bad = eig[eig.real >= 0]
    assert bad.size == 1
    with pytest.raises(UnstablePlantError, match=f"{bad[0].real:.4g}"):
        _ = b.linear


def test_pade_realisation() -> None:
    A, B, C, D = pade_realisation(0.04, 3)
    sys = control.ss(A, B, C, D)
    w = 10.0
    np.testing.assert_allclose(abs(sys(1j * w)), 1.0, rtol=1e-9)  # all-pass
    assert np.angle(sys(1j * w)) == pytest.approx(-0.04 * w, abs=1e-6)


# ----------------------------------------------------------------------------- controller


def test_controller_stabilises_linear_loop(bench: Bench) -> None:
    lb = bench.linear
    bc = bench.controller
    K = bc.K
    Acl, _ = closed_loop_matrices(lb.A, lb.B, lb.C, K.A, K.B, K.C, K.D)
    eig = np.linalg.eigvals(Acl)
    assert np.max(eig.real) < -0.1
    assert np.max(np.abs(eig)) < 1e4
    assert bc.report["closed_loop_max_real_eig"] < 0  # check_hurwitz passed
    assert 10 <= bc.report["controller_order"] <= 25
    # the unsaturated loop also tolerates the actuator dynamics of eq. (31)
    G = control.ss(lb.A, lb.B, lb.C, 0) * bench.actuator_uncertainty
    cl = control.feedback(G * K, np.eye(2))
    assert np.max(np.linalg.eigvals(cl.A).real) < 0


def test_integral_action(bench: Bench) -> None:
    lb = bench.linear
    K = bench.controller.K
    Ak = np.asarray(K.A)
    assert np.count_nonzero(np.abs(np.linalg.eigvals(Ak)) == 0.0) == 2
    np.testing.assert_array_equal(Ak[:2, :], 0.0)  # exact integrator block
    T = hinf.tracking_loop(lb.A, lb.B, lb.C, K)
    S0 = np.eye(2) - np.asarray(T.C) @ np.linalg.solve(-np.asarray(T.A), np.asarray(T.B))
    assert np.max(np.abs(S0)) < 1e-9
    assert bench.controller.report["steady_state_error_max"] < 1e-9
    # the replaced poles were W1's near-integrator poles -wb A
    h = bench.raw["hinf"]
    want = sorted(-v["value"]["wb"] * v["value"]["A"] for v in (h["W1_torque"], h["W1_speed"]))
    np.testing.assert_allclose(sorted(bench.controller.replaced_poles.real), want, rtol=1e-3)


def test_realisation_conditioning(bench: Bench) -> None:
    r = bench.report
    assert r["controller_max_abs_pole_rad_s"] < 1e4
    assert r["controller_stable_part_A_cond"] < 1e3
    assert r["closed_loop_A_cond"] < 1e5
    assert r["controller_max_abs_entry"] < 1e4
    assert r["closed_loop_max_abs_eig_rad_s"] < 1e4


def test_bandwidths(bench: Bench) -> None:
    """control.bandwidth at −3.0103 dB: |T_ii(j ω_b)| = |T_ii(0)|/√2, checked on T itself."""
    lb = bench.linear
    K = bench.controller.K
    T = hinf.tracking_loop(lb.A, lb.B, lb.C, K)
    r = bench.report
    for ch, key in ((0, "bandwidth_torque_rad_s"), (1, "bandwidth_speed_rad_s")):
        bw = r[key]
        assert abs(np.asarray(T(1j * bw))[ch, ch]) == pytest.approx(1 / math.sqrt(2), rel=1e-6)
        assert abs(np.asarray(T(0.5j * bw))[ch, ch]) > 1 / math.sqrt(2)
    assert 1.0 < r["bandwidth_speed_rad_s"] < r["bandwidth_torque_rad_s"] < 100.0


def test_optimal_gamma_agrees_with_hinfsyn(bench: Bench) -> None:
    lb = bench.linear
    W1, W2, Wd = bench.hinf_weights()
    P = hinf.generalised_plant(control.ss(lb.A, lb.B, lb.C, 0), W1, W2, Wd)
    _, _, gam, _ = control.hinfsyn(P, 2, 2)
    assert hinf.optimal_gamma(P, 2, 2) == pytest.approx(gam, rel=1e-3)
    assert bench.controller.gamma_opt == pytest.approx(gam, rel=1e-3)


def test_bench_system_shape_and_determinism(bench: Bench) -> None:
    s1 = bench.system
    assert set(s1) == {"plant", "controller", "saturation"}
    assert set(s1["plant"]) == set(s1["controller"]) == {"A", "B", "C", "D"}
    assert set(s1["saturation"]) == {"lower", "upper"}
    for block in ("plant", "controller"):
        for name, M in s1[block].items():
            assert isinstance(M, list) and all(isinstance(row, list) for row in M), name
            assert all(isinstance(v, float) for row in M for v in row), name
    n = len(s1["plant"]["A"])
    nc = len(s1["controller"]["A"])
    assert np.shape(s1["plant"]["B"]) == (n, 2) and np.shape(s1["plant"]["C"]) == (2, n)
    assert np.shape(s1["controller"]["B"]) == (nc, 2)
    assert np.shape(s1["controller"]["C"]) == (2, nc)
    assert np.shape(s1["controller"]["D"]) == (2, 2)
    np.testing.assert_array_equal(s1["plant"]["D"], np.zeros((2, 2)))
    json.dumps(s1)
    s1["plant"]["A"][0][0] = 123.0  # a fresh copy each access
    s2 = bench.system
    assert s2["plant"]["A"][0][0] != 123.0
    # deterministic: a fresh bench designs again and reproduces the same numbers
    s3 = Bench.default().system
    np.testing.assert_array_equal(s3["controller"]["A"], s2["controller"]["A"])
    np.testing.assert_array_equal(s3["controller"]["C"], s2["controller"]["C"])


def test_loop_is_assembled_from_the_arrays(bench: Bench) -> None:
    loop = bench.loop
    assert isinstance(loop, AWLoop)
    assert bench.loop is loop  # memoised on the bench
    s = bench.system
    ref = assemble_loop(tuple(s["plant"][k] for k in "ABCD"),
                        tuple(s["controller"][k] for k in "ABCD"),
                        saturation=(s["saturation"]["lower"], s["saturation"]["upper"]))
    np.testing.assert_array_equal(loop.A, ref.A)
    np.testing.assert_array_equal(loop.C, ref.C)
    np.testing.assert_array_equal(loop.saturation.lower, bench.scaled.saturation.lower)
    np.testing.assert_array_equal(loop.saturation.upper, bench.scaled.saturation.upper)
    assert loop.n == bench.report["closed_loop_order"]


# ----------------------------------------------------------------------------- uncertainty


def test_delta_tilde_norm_numerical_vs_analytic(bench: Bench) -> None:
    numerical, analytic = bench.delta_tilde_norm
    assert abs(numerical - analytic) <= 1e-6 * analytic
    assert analytic == pytest.approx(1.655, abs=5e-4)
    D = bench.actuator_uncertainty
    assert (D.ninputs, D.noutputs, D.nstates) == (2, 2, 4)
    np.testing.assert_allclose(control.dcgain(D), np.eye(2))
    # the states are (output, rate): C picks the first state of each channel
    np.testing.assert_array_equal(np.asarray(D.C), [[1, 0, 0, 0], [0, 0, 1, 0]])


@pytest.mark.parametrize("zeta", [0.1, 0.4, 0.7, 1.5])
def test_lowpass_deviation_peak_brute_force(zeta: float) -> None:
    x = np.logspace(-3, 4, 400_001)
    s = 1j * x
    brute = np.max(np.abs(1.0 / (s * s + 2 * zeta * s + 1.0) - 1.0))
    assert lowpass_deviation_peak(zeta) == pytest.approx(brute, rel=1e-7)


# ----------------------------------------------------------------------------- references


def test_reference_profiles(bench: Bench) -> None:
    assert {"fig7", "fig8"} <= set(bench.reference_profile_names())
    prof = bench.reference_profile("fig7")
    assert prof.duration > 8.0
    np.testing.assert_allclose(prof(0.0), [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(prof.physical(prof.duration), [100.0, 2000.0])
    # a step is right-continuous; ramps are linear
    t_step = prof.times[int(np.argmax(np.diff(prof.shaft_torque)))]
    assert prof.physical(t_step)[0] > prof.physical(t_step - 1e-9)[0] + 100.0
    assert prof.physical(1.25)[1] == pytest.approx(2150.0)
    ts = np.linspace(0, prof.duration, 7)
    np.testing.assert_allclose(prof(ts), np.array([prof(t) for t in ts]))
    # an array of times gives each time's value bit for bit (the simulator samples the
    # reference at once): before, on and just before every breakpoint, and past both ends
    ts = np.concatenate([np.linspace(-1.0, prof.duration + 1.0, 4001), prof.times,
                         np.array(prof.times) - 1e-7 * 1e-3])
    np.testing.assert_array_equal(prof.physical(ts), np.array([prof.physical(t) for t in ts]))
    # the profile carries its own scaling: the bench's operating point and output ranges
    np.testing.assert_array_equal(prof.y0, bench.operating_point.y)
    assert prof.y_range == bench.parameters.y_range
    np.testing.assert_allclose(prof(3.0), bench.scaled.from_physical_output(prof.physical(3.0)),
                               rtol=1e-12)
    with pytest.raises(AWInputError):
        bench.reference_profile("nope")


def test_fig7_profile_saturates_pedal_with_linear_controller(bench: Bench) -> None:
    prof = bench.reference_profile("fig7")
    sim = _simulate_fig(bench, prof)
    plant = bench.scaled
    dt = sim["t"][1] - sim["t"][0]
    alpha_cmd = plant.to_physical_input(sim["uc"])[:, 0]
    y = plant.to_physical_output(sim["y"])
    assert np.sum(alpha_cmd >= 100.0) * dt >= 1.0, "pedal command above 100 % for >= 1 s"
    assert y[:, 1].min() > 1000.0, "the engine must not stall"
    r_end = prof.physical(prof.duration)
    # wound up, the loop without AW is still recovering at the end (29 rpm off at 12 s), but
    # within a tenth of the 600 rpm manoeuvre
    assert abs(y[-1, 0] - r_end[0]) < 2.0 and abs(y[-1, 1] - r_end[1]) < 60.0


# ----------------------------------------------------------------------------- the value


def test_report_matches_the_pre_refactor_baseline(bench: Bench) -> None:
    """Every numeric report value of the code before the refactor, at 1e-6 relative (values
    at rounding level, |v| < 1e-12, to 1e-12 absolute); the timing is not compared."""
    rep = bench.report
    old = BASELINE["bench_report"]
    assert set(old) <= set(rep)
    for key, value in old.items():
        new = rep[key]
        if isinstance(value, bool):
            assert new is value, key
        elif isinstance(value, int):
            assert new == value, key
        else:
            assert new == pytest.approx(value, rel=1e-6, abs=1e-12), key
    assert rep["design_seconds"] > 0
    np.testing.assert_allclose(bench.delta_tilde_norm,
                               [BASELINE["delta_tilde_grid"],
                                BASELINE["actuator_uncertainty_hinf"]], rtol=1e-6)


def test_two_benches_with_different_shafts_in_one_process(bench: Bench) -> None:
    """Two parameter sets coexist; each linearisation has its own first shaft mode, at the
    two-inertia frequency √(c (1/θ_E + 1/θ_D)); the default bench is unaffected."""
    before = bench.report
    d = copy.deepcopy(bench.raw)
    d["mechanics"]["c"]["value"] = 4000.0
    soft = Bench.from_dict(d)
    stiff = Bench.from_dict(bench.raw, torque_map=bench.torque_map)
    for b, c in ((stiff, 5000.0), (soft, 4000.0)):
        p = b.parameters
        assert p.c == c
        wn = math.sqrt(c * (1.0 / p.theta_E + 1.0 / p.theta_D))
        lam = _shaft_mode(b)
        assert abs(lam) == pytest.approx(wn, rel=1e-3)
        assert -lam.real / abs(lam) < 0.1  # lightly damped
        # the trim reflects c too: the shaft twist is T_S0 / c
        assert b.operating_point.x[0] == pytest.approx(p.T_S0 / c, rel=1e-12)
    assert abs(_shaft_mode(stiff)) - abs(_shaft_mode(soft)) > 15.0
    r_soft, r_stiff = soft.report, stiff.report
    assert r_soft["op_dphi"] != r_stiff["op_dphi"]
    assert r_soft["gamma"] != r_stiff["gamma"]
    assert r_soft["bandwidth_torque_rad_s"] != r_stiff["bandwidth_torque_rad_s"]
    assert r_soft["closed_loop_max_real_eig"] < 0  # the soft bench's own design
    # same parameters, same numbers; and the default bench did not change
    for key, value in r_stiff.items():
        if key != "design_seconds":
            assert before[key] == value, key
    after = bench.report
    assert {k: v for k, v in after.items() if k != "design_seconds"} == \
        {k: v for k, v in before.items() if k != "design_seconds"}
    # with_values is the same as editing the dict
    soft2 = bench.with_values({("mechanics", "c"): 4000.0})
    np.testing.assert_array_equal(soft2.linear.A, soft.linear.A)


def test_from_file_reads_the_csv_beside_the_parameters(bench: Bench, tmp_path: Path) -> None:
    d = copy.deepcopy(bench.raw)
    d["engine"]["torque_map_file"]["value"] = "my_map.csv"
    path = tmp_path / "params.json"
    path.write_text(json.dumps(d), encoding="utf-8")
    with pytest.raises(AWInputError, match="my_map.csv"):
        Bench.from_file(path)
    # a map scaled by 1.1: the trim pedal must move accordingly
    tmap = bench.torque_map
    with open(tmp_path / "my_map.csv", "w", encoding="utf-8") as f:
        f.write("n_rpm\\alpha_pct," + ",".join(f"{p:g}" for p in tmap.pedals) + "\n")
        for n, row in zip(tmap.speeds, 1.1 * tmap.table, strict=True):
            f.write(f"{n:g}," + ",".join(f"{v:.9f}" for v in row) + "\n")
    b = Bench.from_file(path)
    assert b.source == str(path)
    np.testing.assert_allclose(b.torque_map.table, 1.1 * tmap.table, atol=1e-8)
    assert b.torque_map(2000.0, b.operating_point.alpha0) == pytest.approx(100.0, abs=1e-9)
    assert b.operating_point.alpha0 != pytest.approx(bench.operating_point.alpha0, rel=1e-3)


def test_pickle_round_trip(bench: Bench) -> None:
    fresh = pickle.loads(pickle.dumps(Bench.default()))
    assert isinstance(fresh, Bench)
    _ = bench.report, bench.loop, bench.actuator_uncertainty  # memoised StateSpace inside
    clone = pickle.loads(pickle.dumps(bench))
    assert clone is not bench and clone.source == bench.source
    assert clone.raw == bench.raw
    np.testing.assert_array_equal(clone.torque_map.table, bench.torque_map.table)
    for b in (fresh, clone):
        rep = b.report
        for key, value in bench.report.items():
            if key != "design_seconds":
                assert rep[key] == value, key
        np.testing.assert_array_equal(b.loop.A, bench.loop.A)
    with pytest.raises(AttributeError):
        bench.source = "x"  # type: ignore[misc]  # frozen


def test_torque_map_propagates_non_finite_arguments():
    """A diverging simulation hands the map NaN or inf: the map returns NaN (the simulator
    then reports non-finite traces) instead of raising."""
    import math

    tmap = Bench.default().torque_map
    assert math.isnan(tmap(float("nan"), 50.0)) and math.isnan(tmap(2000.0, float("inf")))
    assert all(math.isnan(v) for v in tmap.gradient(float("nan"), 50.0))
