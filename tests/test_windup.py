"""The windup measures (aw.study.windup) on signals with closed-form values, the torque map
continued past its pedal grid, and the unconstrained reference without any input limit.

Expected values come from the definitions (integrals of exponentials and of piecewise-constant
signals) and from the map's rule (affine in the pedal), not from the code under test."""

from __future__ import annotations

import numpy as np
import pytest

from aw.bench import Bench
from aw.errors import AWInputError
from aw.sim.traces import SimulationResult
from aw.study import Study
from aw.study.windup import (
    WINDUP_RATIO,
    WINDUP_SATURATION_S,
    RunMeasures,
    measure,
    saturation_seconds,
    saturation_switches,
    windup_present,
)

T_END, DT = 10.0, 1e-3


def _run(y: np.ndarray, r: np.ndarray, u_c: np.ndarray, u_p: np.ndarray) -> SimulationResult:
    t = _t()
    r, y, u_c, u_p = (v.reshape(len(t), -1) for v in (r, y, u_c, u_p))
    return SimulationResult(t=t, r=r, y=y, u_c=u_c, u_p=u_p, x_c=np.zeros((len(t), 1)))


def _t() -> np.ndarray:
    return np.arange(0.0, T_END + DT / 2, DT)


def test_iae_deviation_recovery_and_overshoot_of_exponentials():
    t = _t()
    r = np.where(t < 5.0, 1.0, 0.0)          # up at 0, down at 5 s: last change at 5 s
    y = np.where(t < 5.0, 1.0 - np.exp(-t), np.exp(-(t - 5.0)) * (1.0 - np.exp(-5.0)))
    y_unc = np.where(t < 5.0, 1.0 - np.exp(-2 * t), 0.0)
    run, unc = _run(y, r, np.zeros_like(t), np.zeros_like(t)), _run(y_unc, r, 0 * t, 0 * t)
    m = measure(run, unc)
    a = 1.0 - np.exp(-5.0)
    # the trapezoid rule across the reference step (height ≈ 1, one sample of DT) errs by
    # at most DT / 2; elsewhere by O(DT²)
    # ∫_0^5 e^{-t} dt + ∫_5^10 a e^{-(t-5)} dt
    assert m.iae[0] == pytest.approx(a + a * a, abs=DT)
    # ∫_0^5 (e^{-t} − e^{-2t}) dt + ∫_5^10 a e^{-(t−5)} dt
    dev = (a - 0.5 * (1.0 - np.exp(-10.0))) + a * a
    assert m.deviation[0] == pytest.approx(dev, abs=DT)
    assert m.recovery[0] == pytest.approx(a * a, abs=DT)
    assert m.overshoot[0] == 0.0 and not m.diverged
    assert measure(run).deviation is None


def test_overshoot_is_the_distance_outside_the_reference_envelope():
    t = _t()
    r = np.where(t < 5.0, 1.0, 0.2)
    y = r + 0.3 * np.exp(-((t - 2.0) / 0.1) ** 2) - 0.5 * np.exp(-((t - 7.0) / 0.1) ** 2)
    m = measure(_run(y, r, 0 * t, 0 * t))
    # above max r = 1 by 0.3 at t = 2; below min r = 0.2 by 0.5 at t = 7
    assert m.overshoot[0] == pytest.approx(0.5, abs=1e-9)


def test_saturation_time_and_switches_of_a_clipped_square_wave():
    t = _t()
    u_c = np.sign(np.sin(2 * np.pi * 0.5 * t)) * 2.0   # period 2 s, ±2
    u_p = np.clip(u_c, -1.0, 1.5)                        # clipped while negative or positive
    run = _run(0 * t, 0 * t, np.column_stack([u_c, 0 * t]), np.column_stack([u_p, 0 * t]))
    sat = saturation_seconds(run)
    assert sat[0] == pytest.approx(T_END, abs=2 * DT) and sat[1] == 0.0
    # clipped always, so the indicator never switches; a half-clipped wave switches twice
    # per period
    assert saturation_switches(run, 4.0) == 0
    u_p2 = np.clip(u_c, -2.0, 1.5)                       # only the positive half is clipped
    run2 = _run(0 * t, 0 * t, np.column_stack([u_c, 0 * t]), np.column_stack([u_p2, 0 * t]))
    assert saturation_seconds(run2)[0] == pytest.approx(T_END / 2, abs=2 * DT)
    assert saturation_switches(run2, 4.0) == 4


def test_the_windup_premise_needs_both_thresholds():
    def m(iae, sat, diverged=False):
        return RunMeasures(np.array(iae, float), None, np.zeros(2), np.array(sat, float),
                           np.zeros(2), diverged)
    unc = m([1.0, 1.0], [0.0, 0.0])
    assert windup_present(m([1.0, WINDUP_RATIO], [WINDUP_SATURATION_S, 0.0]), unc)
    assert not windup_present(m([1.0, WINDUP_RATIO * 0.99], [5.0, 0.0]), unc)
    assert not windup_present(m([9.0, 9.0], [WINDUP_SATURATION_S * 0.99, 0.0]), unc)
    assert windup_present(m([np.nan, np.nan], [1.0, 0.0], diverged=True), unc)


def test_measure_rejects_runs_on_other_grids():
    t = _t()
    run = _run(0 * t, 0 * t, 0 * t, 0 * t)
    other = SimulationResult(t=t[::2], r=run.r[::2], y=run.y[::2], u_c=run.u_c[::2],
                             u_p=run.u_p[::2], x_c=run.x_c[::2])
    with pytest.raises(ValueError, match="time grid"):
        measure(run, other)


def test_torque_map_continued_past_its_pedal_grid_by_its_rule():
    bench = Bench.default()
    rule, tmap = bench.torque_map_rule, bench.torque_map
    free = tmap.unlimited()
    # at the grid's speeds (between them the map is bilinear in the speed, the rule is not)
    for n in tmap.speeds[:: max(1, len(tmap.speeds) // 5)]:
        n = float(n)
        fric, full = float(rule.friction_torque(n)), float(rule.full_load_torque(n))
        for alpha in (-10.0, 0.0, 50.0, 100.0, 110.0, 126.0):
            expected = fric + alpha / 100.0 * (full - fric)   # the rule, affine in the pedal
            assert free(n, alpha) == pytest.approx(expected, rel=1e-9, abs=1e-9)
        assert tmap(n, 126.0) == pytest.approx(full, rel=1e-9)    # the shipped map clamps
        assert free.gradient(n, 126.0)[2] == pytest.approx((full - fric) / 100.0, rel=1e-9)
        assert tmap.gradient(n, 126.0)[2] == 0.0


@pytest.mark.xdist_group("study")
def test_the_unconstrained_run_has_no_limit_on_its_input_path(default_study: Study):
    s = default_study
    run = s.simulate(None, saturated=False)
    np.testing.assert_array_equal(run.u_p, run.u_c)      # no clipping
    p = s.bench.parameters
    pedal = run.u_p[:, 0] * p.u_range[0] + s.bench.operating_point.u[0]
    assert pedal.max() > 100.0
    # with the pedal past 100 % the engine gives more than full load (the map did not clamp):
    # the shaft torque follows the 294 Nm target, 14 Nm above the full-load curve
    op = s.bench.operating_point
    T_S = run.y[:, 0] * p.y_range[0] + op.y[0]
    n = run.y[:, 1] * p.y_range[1] + op.y[1]
    full = np.array([float(s.bench.torque_map_rule.full_load_torque(v)) for v in n])
    assert np.max(T_S - full) > 10.0
    clamped = s.simulate(None)
    T_clamped = clamped.y[:, 0] * p.y_range[0] + op.y[0]
    assert np.max(T_clamped - full) < 1.0
    lin = s.simulate(None, saturated=False, linear=True)
    assert lin.t.shape == run.t.shape and not np.allclose(lin.y, run.y)
    with pytest.raises(AWInputError, match="saturated=False"):
        s.simulate(None, linear=True)
