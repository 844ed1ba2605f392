"""The one oscillation test (aw.study.oscillation): synthetic traces, a real loop in a limit cycle,
and the bench numbers its thresholds are argued from."""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest

from aw.errors import AWInputError
from aw.examples import servo_loop
from aw.sim import simulate
from aw.sim.traces import SimulationResult
from aw.study.oscillation import (
    BENCH_SLOWEST_POLE,
    DECAY_RATIO,
    DEFAULT_WINDOW,
    last_reference_change,
    sustained_oscillation,
    window_for_decay,
)

pytestmark = pytest.mark.pins  # figures at tolerances a BLAS kernel could break

T = np.arange(0.0, 12.0 + 1e-9, 0.002)


def trace(y: np.ndarray, r: np.ndarray | None = None, u: np.ndarray | None = None,
          t: np.ndarray = T) -> SimulationResult:
    y = np.asarray(y, dtype=float).reshape(t.size, -1)
    r = np.zeros_like(y) if r is None else np.asarray(r, dtype=float).reshape(t.size, -1)
    u = np.zeros((t.size, 1)) if u is None else np.asarray(u, dtype=float).reshape(t.size, -1)
    return SimulationResult(t=t, r=r, y=y, u_c=u, u_p=u, x_c=y)


def test_constant_sine_is_sustained():
    v = sustained_oscillation(trace(np.sin(2 * np.pi * 3.0 * T)))
    assert v and v.sustained and not v.diverged
    c = v.channels[0]
    assert c.ratio == pytest.approx(1.0, abs=0.02)
    assert v.frequency == pytest.approx(3.0, rel=0.01)
    assert c.crossings >= 4 * 3 * DEFAULT_WINDOW - 1  # 2 crossings per period over 2 w
    json.dumps(v.as_dict())


def test_decaying_oscillation_is_not():
    sigma = 1.0
    v = sustained_oscillation(trace(np.exp(-sigma * T) * np.sin(2 * np.pi * 3.0 * T)))
    assert not v and not v.sustained and not v.diverged
    # the decay over one window is the mode's e^{σ w}
    assert v.channels[0].ratio == pytest.approx(math.exp(-sigma * DEFAULT_WINDOW), rel=0.05)


def test_slowly_decaying_oscillation_counts_as_sustained():
    """|σ| < ln 2 / w: not dying out on the run's time scale."""
    v = sustained_oscillation(trace(np.exp(-0.2 * T) * np.sin(2 * np.pi * 3.0 * T)))
    assert v.sustained and v.channels[0].ratio > DECAY_RATIO


def test_growing_oscillation_diverges():
    v = sustained_oscillation(trace(1e-3 * np.exp(0.6 * T) * np.sin(2 * np.pi * 3.0 * T)))
    assert v and v.sustained and v.diverged
    assert v.channels[0].raw_ratio == pytest.approx(math.exp(0.6 * DEFAULT_WINDOW), rel=0.05)


def test_monotone_runaway_diverges():
    v = sustained_oscillation(trace(1e-3 * np.exp(0.8 * T)))
    assert v.diverged and not v.sustained


def test_step_response_is_not():
    y = 1.0 - np.exp(-0.8 * T) * (1.0 + 0.8 * T)
    v = sustained_oscillation(trace(y, r=np.ones_like(T)))
    assert not v and not v.sustained and not v.diverged


def test_slow_creep_has_no_cycles():
    """A large, slowly decaying monotone tail passes the amplitude and decay tests but not
    the cycle count (an exponential minus its line crosses it at most twice)."""
    v = sustained_oscillation(trace(30.0 * np.exp(-0.4 * T)), output_range=1.0)
    c = v.channels[0]
    assert c.p2p[1] > c.threshold and c.ratio > DECAY_RATIO and c.crossings <= 2
    assert not v


def test_non_finite_diverges():
    y = np.sin(T)
    y[5000:] = np.nan
    v = sustained_oscillation(trace(y))
    assert v.diverged and v and not v.channels


def test_threshold_is_relative_to_reference_range():
    r = np.where(T < 2.0, 0.0, 1.0)
    small = sustained_oscillation(trace(r + 0.004 * np.sin(2 * np.pi * 3.0 * T), r=r))
    large = sustained_oscillation(trace(r + 0.02 * np.sin(2 * np.pi * 3.0 * T), r=r))
    assert small.channels[0].threshold == pytest.approx(0.01)
    assert not small and large


def test_inputs_are_judged_and_selectable():
    u = 0.5 * np.sin(2 * np.pi * 5.0 * T)
    res = trace(np.zeros_like(T), u=u)
    assert sustained_oscillation(res).sustained
    assert not sustained_oscillation(res, inputs=False).sustained
    v = sustained_oscillation(res, input_range=200.0)  # 1 % of 200 > p2p 1
    assert not v.sustained


def test_reference_change_and_window_errors():
    r = np.where(T < 5.0, 0.0, 1.0)
    assert last_reference_change(T, r[:, None]) == pytest.approx(5.0)
    assert last_reference_change(T, np.zeros((T.size, 1))) == 0.0
    late = np.where(T < 10.0, 0.0, 1.0)
    with pytest.raises(AWInputError, match="last changes at"):
        sustained_oscillation(trace(late, r=late))
    assert sustained_oscillation(trace(late, r=late), window=0.9).windows[0][0] >= 10.0
    with pytest.raises(AWInputError):
        sustained_oscillation(trace(np.sin(T)), window=-1.0)
    with pytest.raises(AWInputError):
        sustained_oscillation(trace(np.sin(T)), output=3)


def test_window_for_decay():
    assert window_for_decay(-BENCH_SLOWEST_POLE, margin=1.0) == pytest.approx(
        math.log(2.0) / 0.82, rel=1e-3)
    # the bench's default window is longer than the one-margin window
    assert DEFAULT_WINDOW > window_for_decay(-BENCH_SLOWEST_POLE, margin=1.5)
    with pytest.raises(AWInputError):
        window_for_decay(0.0)


def _servo_run(wn: float, zeta: float) -> SimulationResult:
    loop = servo_loop()
    lp = control.ss([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]], [[0.0], [wn * wn]],
                    [[1.0, 0.0]], [[0.0]])
    return simulate(loop, None, reference=[0.5, 0.5], duration=40.0,
                    actuator=control.append(lp, lp))


def test_real_loop_limit_cycle():
    """The servo loop with a slow actuator (ω_n = 4 rad/s, ζ = 0.2) is linearly unstable; the
    saturation bounds its stable plant's input: a limit cycle. A fast actuator settles."""
    cycle = sustained_oscillation(_servo_run(4.0, 0.2), window=6.0)
    assert cycle and cycle.sustained and not cycle.diverged
    assert 0.2 < cycle.frequency < 1.0
    settled = sustained_oscillation(_servo_run(50.0, 0.5), window=6.0)
    assert not settled


def test_bench_numbers_of_the_docstring():
    """The slowest closed-loop pole quoted in the module docstring, and the Fig.-8 tail with
    eq. (31) and L = 0: not oscillating, decaying at that pole's rate over one window."""
    from aw.bench import Bench
    from aw.study import Study

    bench = Bench.default()
    ev = np.linalg.eigvals(bench.loop.lure(None).A)
    assert ev.real.max() == pytest.approx(BENCH_SLOWEST_POLE, abs=1e-3)
    study = Study(bench)
    sat = bench.loop.saturation
    v = sustained_oscillation(study.simulate(None, profile="fig8", actuator=True),
                              input_range=sat.upper - sat.lower)
    assert not v
    assert v.t_change == pytest.approx(7.0)
    speed = v.channels[1]
    assert speed.ratio == pytest.approx(math.exp(BENCH_SLOWEST_POLE * DEFAULT_WINDOW), rel=0.05)


def test_a_diverged_run_is_evidence_without_a_tail():
    """``aw.study.record.actuator_runs`` on a run that diverges: oscillating (a divergence is
    a detection), no tail peak-to-peak, no crash (a sweep point once failed here)."""
    from types import SimpleNamespace

    from aw.study.record import actuator_runs

    y = np.sin(T)
    y[5000:] = np.nan
    run = trace(np.column_stack([y, y]), u=np.zeros((T.size, 2)))
    study = SimpleNamespace(bench=SimpleNamespace(parameters=SimpleNamespace(
        y_range=(100.0, 1000.0))), actuator_profile="fig8",
        simulate=lambda *a, **k: run)
    ev = actuator_runs(study, {"AW": None})
    assert ev["AW"]["oscillating"] and ev["AW"]["tail_p2p_Nm"] is None
    assert ev["unconstrained"]["tail_p2p_Nm"] is None and "switches" in ev["AW"]
