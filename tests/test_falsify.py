"""Falsification of actuator certificates (aw.study.falsify): realisations, set predicates, samplers
(checked by an independent dense grid) and a tiny falsification run on the servo loop."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aw.bench.uncertainty import ActuatorDynamics, lowpass_deviation_peak
from aw.errors import AWInputError
from aw.examples import servo_loop
from aw.sim import simulate
from aw.study.falsify import (
    Actuator,
    KnownActuator,
    LagDelaySampler,
    LowpassFamily,
    LowpassSampler,
    NormBall,
    ProperSampler,
    WeightedSet,
    draw_actuators,
    falsify,
    sup_over_frequency,
)

#: the independent check: 100 000 log-spaced points over 10 decades.
DENSE = np.logspace(-3.0, 7.0, 100_000)


def dense_deviation(act: Actuator) -> np.ndarray:
    """max over the dense grid of |Δ_i(jω) − 1|, per channel, by numpy alone."""
    s = 1j * DENSE
    return np.array([np.max(np.abs(np.polyval(n, s) / np.polyval(d, s) - 1.0))
                     for n, d in act.channels])


def ss_response(A, B, C, D, w) -> np.ndarray:
    n = A.shape[0]
    return np.array([C @ np.linalg.solve(1j * wk * np.eye(n) - A, B) + D for wk in w])


@pytest.mark.parametrize("sampler", [LowpassSampler(), LagDelaySampler(),
                                     ProperSampler(0.6), ProperSampler(1.5, (1.0, 2.0))])
def test_realisation_matches_transfer_function(sampler):
    """The diagonal state space reproduces each channel's num/den to 1e-9 relative (up to
    ω = 1e5 rad/s, ≥ 30 × the fastest pole; beyond, evaluating C (jωI − A)⁻¹ B itself
    cancels digits for relative degree ≥ 3) and nothing off the diagonal."""
    rng = np.random.default_rng(3)
    w = np.logspace(-2.0, 5.0, 300)
    for _ in range(4):
        act = sampler.draw(rng, 2)
        ss = act.statespace()
        G = ss_response(ss.A, ss.B, ss.C, ss.D, w)
        H = act.freqresp(w)
        for i in range(2):
            assert np.max(np.abs(G[:, i, i] - H[i]) / np.abs(H[i])) < 1e-9
        assert np.max(np.abs(G[:, 0, 1])) == 0.0 and np.max(np.abs(G[:, 1, 0])) == 0.0
        assert act.fastest_pole() < 3000.0  # the bench-cost bound of the default ranges


def test_balanced_realisation_is_well_conditioned():
    act = LagDelaySampler().draw(np.random.default_rng(0), 1)
    A = act.statespace().A
    assert A.shape == (5, 5) and np.linalg.cond(A) < 1e3


def test_lowpass_uses_the_bench_states():
    """Eq. (31) as an Actuator is exactly the bench's (output, rate) realisation."""
    ref = ActuatorDynamics(500.0, 0.4, 1000.0, 0.4).statespace()
    ss = Actuator.lowpasses([500.0, 1000.0], [0.4, 0.4]).statespace()
    for a, b in ((ss.A, ref.A), (ss.B, ref.B), (ss.C, ref.C), (ss.D, ref.D)):
        assert np.array_equal(a, b)


def test_actuator_validation():
    with pytest.raises(AWInputError, match="improper"):
        Actuator((([1.0, 0.0, 0.0], [1.0, 1.0]),))
    with pytest.raises(AWInputError, match="unstable"):
        Actuator((([1.0], [1.0, -1.0]),))
    with pytest.raises(AWInputError):
        Actuator(())
    act = Actuator.lowpasses([300.0], [0.5])
    assert json.loads(json.dumps(act.as_dict()))["channels"][0]["den"][0] == 1.0


def test_actuator_holds_channels():
    """An Actuator is a Channels (validated, stored monic) plus its kind and parameters."""
    from aw.core.channels import Channels

    ch = Channels((([2.0], [2.0, 3.0]), ([1.0, 1.0], [1.0, 4.0])))
    act = Actuator(ch, "custom")
    assert isinstance(act.system, Channels) and act.m == 2
    assert act.channels[0] == ((1.0,), (1.0, 1.5))  # monic
    w = np.logspace(-1.0, 3.0, 7)
    assert np.array_equal(act.freqresp(w), act.system.frequency_response(w).T)
    assert np.array_equal(act.deviation(w), act.system.deviation(w).T)
    assert act.as_dict()["channels"] == act.system.as_json()["channels"]
    with pytest.raises(AWInputError, match="leading denominator"):
        Actuator((([1.0], [0.0, 1.0]),))


def test_refinement_finds_a_sharp_peak():
    """ζ = 0.005: the resonance is narrower than the grid spacing; the refined sup equals the
    closed form of aw.bench.uncertainty."""
    act = Actuator.lowpasses([700.0], [0.005])
    exact = lowpass_deviation_peak(0.005)
    coarse = sup_over_frequency(lambda w: np.abs(act.freqresp(w)[0] - 1.0), 1.0, 1e6,
                                points=200)[0]
    assert coarse == pytest.approx(exact, rel=1e-8)
    assert NormBall(1.0).ratio(act) == pytest.approx(exact, rel=1e-9)


def test_norm_ball_below_one_holds_no_strictly_proper_actuator():
    ball = NormBall(0.622)
    for act in (Actuator.lowpasses([500.0, 1000.0], [0.4, 0.4]),
                Actuator.lowpasses([3000.0, 3000.0], [1.0, 1.0])):
        assert not ball.contains(act) and ball.ratio(act) >= 1.0 / 0.622
    assert NormBall(0.0).is_empty()
    with pytest.raises(AWInputError, match="empty"):
        draw_actuators(NormBall(0.0), 1, inside=True, rng=np.random.default_rng(0), m=2)


@pytest.mark.parametrize("gamma", [0.622, 1.8])
def test_norm_ball_samplers(gamma):
    ball = NormBall(gamma)
    rng = np.random.default_rng(11)
    ins = draw_actuators(ball, 6, inside=True, rng=rng, m=2)
    outs = draw_actuators(ball, 6, inside=False, rng=rng, m=2)
    for act, ratio in ins:
        dev = dense_deviation(act)
        assert np.all(dev < gamma) and ratio < 1.0
        assert dev.max() / gamma == pytest.approx(ratio, rel=1e-5)
    for act, ratio in outs:
        dev = dense_deviation(act)
        assert dev.max() >= gamma * (1.0 - 1e-6) and ratio >= 1.0
        assert dev.max() / gamma == pytest.approx(ratio, rel=1e-5)
    if gamma < 1.0:  # only proper, not strictly proper, actuators fit
        assert all(a.kind == "ProperSampler" for a, _ in ins)


def test_proper_sampler_deviation_is_exact():
    rng = np.random.default_rng(5)
    for _ in range(10):
        act = ProperSampler(0.5, (0.2, 0.9)).draw(rng, 1)
        dev = NormBall(1.0).ratio(act)
        assert dev == pytest.approx(act.params[0]["deviation"], rel=1e-9)


def _weight(i: int) -> tuple[list[float], list[float]]:
    # |Δ̃| small at low frequency, up to 2 above ~ 300 rad/s: W = 2 s/(s + 300)
    return [2.0, 0.0], [1.0, 300.0]


def test_weighted_set_samplers_and_callable_weight():
    weights = [_weight(0), _weight(1)]
    wset = WeightedSet(weights, 1.0)
    rng = np.random.default_rng(2)
    ins = draw_actuators(wset, 5, inside=True, rng=rng, m=2)
    outs = draw_actuators(wset, 5, inside=False, rng=rng, m=2)
    s = 1j * DENSE
    bound = np.abs(2.0 * s / (s + 300.0))

    def dense_ratio(act: Actuator) -> float:
        return max(float(np.max(np.abs(np.polyval(n, s) / np.polyval(d, s) - 1.0) / bound))
                   for n, d in act.channels)

    for act, ratio in ins:
        assert dense_ratio(act) <= 1.0 and ratio <= 1.0
    for act, ratio in outs:
        assert ratio > 1.0 and dense_ratio(act) > 1.0 - 1e-6
    # a callable |W(jω)| gives the same ratio as the (num, den) weight
    mag = [lambda w: np.abs(2j * w / (1j * w + 300.0))] * 2
    act = ins[0][0]
    assert WeightedSet(mag, 1.0).ratio(act) == pytest.approx(wset.ratio(act), rel=1e-6)
    # a weight vanishing at DC excludes an actuator with a DC error
    off = Actuator(((np.array([0.9 * 500.0]), np.array([1.0, 500.0])),) * 2)
    assert wset.ratio(off) == math.inf


def test_lowpass_family_and_known_actuator():
    fam = LowpassFamily((300.0, 3000.0), (0.2, 1.0))
    rng = np.random.default_rng(4)
    for act, ratio in draw_actuators(fam, 5, inside=True, rng=rng, m=2):
        for p in act.params:
            assert 300.0 <= p["wn"] <= 3000.0 and 0.2 <= p["zeta"] <= 1.0
        assert ratio <= 1.0
    for act, _ in draw_actuators(fam, 5, inside=False, rng=rng, m=2):
        assert not fam.contains(act)
    eq31 = Actuator.lowpasses([500.0, 1000.0], [0.4, 0.4], kind="known")
    known = KnownActuator(eq31)
    assert known.contains(eq31) and known.ratio(eq31) == 0.0
    (act, _), = draw_actuators(known, 3, inside=True, rng=rng, m=2)
    assert act is eq31
    assert not any(known.contains(a) for a, _ in
                   draw_actuators(known, 3, inside=False, rng=rng, m=2))


def _servo():
    loop = servo_loop()

    def sim(L, actuator):
        return simulate(loop, L, reference=[0.5, 0.5], duration=40.0, actuator=actuator)

    return loop, sim


def test_falsify_on_the_servo_loop():
    """Fast second-order actuators (inside) keep the servo loop settling; slow ones
    (outside) drive it into a limit cycle (the linear loop is unstable, the saturation bounds
    it). Deterministic in the seed."""
    _, sim = _servo()
    fam = LowpassFamily((20.0, 100.0), (0.3, 1.0))
    kw = dict(m=2, samplers_outside=[LowpassSampler((2.0, 6.0), (0.15, 0.3))],
              oscillation={"window": 6.0})
    res = falsify(sim, None, fam, 3, 3, seed=7, **kw)
    assert len(res.inside) == 3 and len(res.outside) == 3
    assert res.inside_oscillating == 0 and not res.falsified and not res.counterexamples
    assert res.outside_oscillating == 3
    for t in res.outside:
        assert t.verdict is not None and t.verdict.sustained and not t.diverged
        assert max(t.tail_p2p) > 0.1 and all(np.isfinite(t.iae))
    again = falsify(sim, None, fam, 3, 3, seed=7, **kw)
    assert [t.actuator.params for t in again.trials] == [t.actuator.params for t in res.trials]
    summary = json.loads(json.dumps(res.as_dict()))
    assert summary["inside_oscillating"] == 0 and len(summary["trials"]) == 6
    # one trial of a stored run recomputed alone: the same actuator, the same figures
    from aw.study.falsify.bench import compare_trial

    part = falsify(sim, None, fam, 3, 3, seed=7, only=[4], **kw)
    assert [t.index for t in part.trials] == [4]
    assert compare_trial(summary["trials"][4], part.trials[0]) == []
    assert compare_trial(summary["trials"][3], part.trials[0]) != []


def test_falsify_with_a_study_like_target_and_an_empty_set():
    """The Study path: design by name, ``simulate(L, profile=..., actuator=...)``, the
    saturation spans as input ranges; an empty ball gives no inside trial and a note."""
    loop, sim = _servo()
    calls = []

    class Design:
        L = np.zeros((loop.n_controller, 2))

    class FakeStudy:
        designs = {"D": Design()}

        def __init__(self):
            self.loop = loop

        def simulate(self, L, *, profile, actuator):
            calls.append(profile)
            return sim(L, actuator)

    res = falsify(FakeStudy(), "D", NormBall(0.0), 2, 1, seed=0, profile="p",
                  samplers_outside=[LowpassSampler((20.0, 50.0), (0.5, 1.0))],
                  oscillation={"window": 6.0})
    assert res.design == "D" and "empty" in res.note and calls == ["p"]
    assert len(res.inside) == 0 and len(res.outside) == 1 and res.outside_oscillating == 0
    ch = res.trials[0].verdict.channels
    assert [c.threshold for c in ch if c.signal == "u_p"] == pytest.approx([0.02, 0.02])
    with pytest.raises(AWInputError, match="unknown design"):
        falsify(FakeStudy(), "X", NormBall(1.0), 1, 0, seed=0)


def test_lowpass_family_per_channel_boxes():
    """One box per channel (pedal ω_n ≥ 300, dynamometer ω_n ≥ 600 rad/s, ζ ∈ [0.3, 1])."""
    fam = LowpassFamily(((300.0, 3000.0), (600.0, 3000.0)), (0.3, 1.0))
    assert fam.m == 2 and fam.describe()["wn"] == [[300.0, 3000.0], [600.0, 3000.0]]
    assert fam.contains(Actuator.lowpasses([500.0, 1000.0], [0.4, 0.4]))
    assert not fam.contains(Actuator.lowpasses([500.0, 500.0], [0.4, 0.4]))
    rng = np.random.default_rng(8)
    for act, _ in draw_actuators(fam, 6, inside=True, rng=rng, m=2):
        assert act.params[1]["wn"] >= 600.0 and act.params[0]["wn"] >= 300.0
    assert all(not fam.contains(a) for a, _ in
               draw_actuators(fam, 6, inside=False, rng=rng, m=2))
    with pytest.raises(AWInputError):
        LowpassFamily(((300.0, 3000.0), (600.0, 3000.0)), ((0.3, 1.0),) * 3)


@pytest.mark.parametrize("zeta", [1e-1, 1e-2, 1e-3, 1e-4])
def test_the_one_sup_routine_finds_a_lightly_damped_peak(zeta):
    """``aw.core.frequency.sup_over_frequency`` against the closed form of a second-order
    resonance: peak 1/(2ζ√(1−ζ²) ωn²) at ωn√(1−2ζ²), on a log grid of 100 points per decade
    whose spacing (2.3 %) is far wider than the peak (≈ 2ζ relative) at ζ ≤ 1e-2."""
    from aw.core.frequency import inf_over_frequency
    from aw.core.frequency import sup_over_frequency as sup

    wn = 37.0
    f = lambda w: 1.0 / np.abs(wn**2 - w**2 + 2j * zeta * wn * w)  # noqa: E731
    exact = 1.0 / (2 * zeta * np.sqrt(1 - zeta**2) * wn**2)
    peak = sup(f, np.logspace(-2, 4, 600))
    assert peak.value == pytest.approx(exact, rel=1e-9)
    assert peak.omega == pytest.approx(wn * np.sqrt(1 - 2 * zeta**2), rel=1e-6)
    low = inf_over_frequency(lambda w: -f(w), np.logspace(-2, 4, 600))
    assert low.value == pytest.approx(-exact, rel=1e-9)
    # the falsification's sets use the same routine
    value, omega = sup_over_frequency(f, 1e-2, 1e4, points=600)
    assert value == pytest.approx(exact, rel=1e-9)
