"""Tests of aw.study.weights: the family envelope against brute-force sampling of the family, the
cover of fitted weights on an independent dense grid, peaks between grid points, the tails,
the bench's family bounds and the actuator of eq. (31).

Independent references: |Δ̃(jω)|² = (u² + a u)/((u − 1)² + a u) of a second-order low-pass
(book appendix, section app-bench-assumptions, eq. app-eq-deviation) evaluated directly,
weights evaluated with ``numpy.polyval``, and dense grids of 200 000 points — never
``cover_check`` to check itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aw.bench.parameters import PARAMETERS_FILE, package_data, read_parameters
from aw.bench.uncertainty import ActuatorDynamics, lowpass_deviation_peak
from aw.core.channels import Channels
from aw.errors import AWInputError
from aw.study.weights import (
    BENCH_FAMILY_KEYS,
    LowpassFamily,
    actuator_cover,
    bench_families,
    cover_check,
    covers,
    family_cover,
    family_weight,
    fit_actuator_weight,
    fit_family_weight,
    fit_weight,
    lowpass_family_envelope,
)

DENSE = 200_000


def lowpass_deviation(w: np.ndarray, wn: float, zeta: float) -> np.ndarray:
    u, a = (np.asarray(w) / wn) ** 2, 4.0 * zeta * zeta
    return np.sqrt((u * u + a * u) / ((u - 1.0) ** 2 + a * u))


def magnitude(num, den, w: np.ndarray) -> np.ndarray:
    s = 1j * w
    return np.abs(np.polyval(num, s) / np.polyval(den, s))


@pytest.fixture(scope="module")
def raw() -> dict:
    return read_parameters(package_data(PARAMETERS_FILE))


@pytest.fixture(scope="module")
def act31(raw: dict) -> Channels:
    """Δ_act of eq. (31) as channels, from the shipped parameters."""
    ad = ActuatorDynamics.from_dict(raw)
    return Channels(tuple(LowpassFamily(1.0, z).member(wn, z) for wn, z in
                          ((ad.wn_alpha, ad.zeta_alpha), (ad.wn_TD, ad.zeta_TD))))


@pytest.fixture(scope="module")
def bench_weight(raw: dict) -> Channels:
    return family_weight(bench_families(raw))


# ----------------------------------------------------------------------------- the envelope


@pytest.mark.parametrize("wn_min, zmin, zmax", [(300.0, 0.3, 1.0), (1.0, 0.1, 0.5),
                                                (50.0, 0.7, 2.0)])
def test_envelope_is_the_sup_over_brute_force_sampling(wn_min, zmin, zmax) -> None:
    w = np.geomspace(1e-3 * wn_min, 1e3 * wn_min, 400)
    wns = np.geomspace(wn_min, 1e4 * wn_min, 1500)
    brute = np.zeros_like(w)
    for z in np.linspace(zmin, zmax, 41):
        brute = np.maximum(brute, lowpass_deviation(w[None, :], wns[:, None], z).max(axis=0))
    env = lowpass_family_envelope(w, wn_min, zmin, zmax)
    assert np.all(brute <= env * (1.0 + 1e-12))          # no member exceeds it
    assert np.all(env - brute <= 2e-3 * env)             # and it is attained (up to sampling)


def test_envelope_landmarks() -> None:
    wmin, zmin = 300.0, 0.3
    assert lowpass_family_envelope([wmin / math.sqrt(2.0)], wmin, zmin)[0] == pytest.approx(1.0)
    ustar = (1.0 + math.sqrt(1.0 + 8.0 * zmin ** 2)) / 2.0
    w = np.geomspace(wmin * math.sqrt(ustar), 1e6, 50)
    assert np.allclose(lowpass_family_envelope(w, wmin, zmin), lowpass_deviation_peak(zmin))
    w = np.geomspace(1e-3, 1e6, 5000)
    env = lowpass_family_envelope(w, wmin, zmin)
    assert np.all(np.diff(env) >= -1e-12) and env[0] > 0.0
    assert lowpass_family_envelope([0.0], wmin, zmin)[0] == 0.0
    # ζ unbounded: an overdamped low-pass can be arbitrarily slow, the sup is 1 at low ω
    assert np.allclose(lowpass_family_envelope([1e-3, 1.0, 100.0], wmin, zmin, math.inf), 1.0)
    with pytest.raises(AWInputError, match="zeta_max = inf"):
        fit_family_weight(wmin, zmin, math.inf)
    for bad in ((0.0, 0.3, 1.0), (300.0, -0.1, 1.0), (300.0, 0.5, 0.4), (math.nan, 0.3, 1.0)):
        with pytest.raises(AWInputError, match="low-pass family"):
            LowpassFamily(*bad)


# ----------------------------------------------------------------------------- fitted weights


@pytest.mark.parametrize("order", [1, 2])
def test_family_weights_cover_their_envelope_on_a_dense_grid(order: int) -> None:
    fam = LowpassFamily(300.0, 0.3, 1.0)
    fw = fit_family_weight(fam.wn_min, fam.zeta_min, fam.zeta_max, order=order)
    assert fw.cover.worst <= 1.0 and fw.cover.covered
    assert all(c > 0 for c in fw.num[:-1]) and fw.num[-1] == 0.0 and all(c > 0 for c in fw.den)
    w = np.geomspace(1e-7 * fam.wn_min, 1e7 * fam.wn_min, DENSE)
    ratio = fam.envelope(w) / magnitude(fw.num, fw.den, w)
    assert ratio.max() <= 1.0 + 1e-12
    assert ratio.max() >= 1.0 - 1e-3                      # tight somewhere
    assert 1.0 < fw.overshoot < (1.6 if order == 1 else 1.45)
    # members of the family, directly, on a grid of 20 000 points
    wm = w[::10]
    Wm = magnitude(fw.num, fw.den, wm)
    for z in np.linspace(0.3, 1.0, 15):
        for wn in np.geomspace(300.0, 3e5, 60):
            assert np.all(lowpass_deviation(wm, wn, z) <= Wm * (1.0 + 1e-12))


def test_actuator_weight_of_eq31_is_tight_and_covers(act31: Channels) -> None:
    for i in range(2):
        fw = fit_actuator_weight(act31.channel(i))
        assert fw.cover.worst <= 1.0
        assert fw.overshoot < 1.001                         # |Δ̃| itself is in the shape
        num, den = act31.channels[i]
        wn = math.sqrt(den[-1])
        w = np.geomspace(1e-6 * wn, 1e6 * wn, DENSE)
        dev = lowpass_deviation(w, wn, 0.4)
        assert np.all(dev <= magnitude(fw.num, fw.den, w) * (1.0 + 1e-12))


def test_fit_from_samples() -> None:
    w = np.geomspace(1.0, 1e5, 300)
    env = lowpass_family_envelope(w, 300.0, 0.3)
    fw = fit_weight((w, env), order=1)
    assert np.all(env <= magnitude(fw.num, fw.den, w) * (1.0 + 1e-12))
    with pytest.raises(AWInputError, match="order must be 1 or 2"):
        fit_weight((w, env), order=3)
    with pytest.raises(AWInputError, match="samples"):
        fit_weight((w[::-1], env), order=1)


# ----------------------------------------------------------------------------- cover_check


def test_cover_check_finds_a_peak_between_grid_points() -> None:
    lo, hi, points = 1.0, 1e4, 41
    x = np.linspace(math.log(lo), math.log(hi), points)
    zeta = 0.002
    w_peak = math.exp(0.5 * (x[20] + x[21]))                # midway between two grid points
    ustar = (1.0 + math.sqrt(1.0 + 8.0 * zeta ** 2)) / 2.0
    wn = w_peak / math.sqrt(ustar)
    act = Channels((LowpassFamily(1.0, zeta).member(wn, zeta),))

    def dev(w):
        return act.deviation(w)[:, 0]

    on_grid = dev(np.exp(x)).max()
    exact = lowpass_deviation_peak(zeta)
    assert on_grid < 0.05 * exact                           # the grid alone misses it
    res = cover_check(((1.0,), (1.0,)), dev, (lo, hi), points=points)
    assert res.worst == pytest.approx(exact, rel=1e-8)
    assert res.omega == pytest.approx(w_peak, rel=1e-6)
    assert not res.covered and res.peaks >= 1


def test_scaling_the_weight_scales_the_worst_ratio(act31: Channels,
                                                   bench_weight: Channels) -> None:
    num, den = bench_weight.channels[0]
    for c in (0.5, 2.5, 40.0):
        scaled = (tuple(c * v for v in num), den)
        a = actuator_cover(act31.channel(0), (num, den))
        b = actuator_cover(act31.channel(0), scaled)
        assert b.worst == pytest.approx(a.worst / c, rel=1e-9)
        assert b.omega == pytest.approx(a.omega, rel=1e-4)

        def dev(w):
            return act31.deviation(w)[:, 0]

        g1 = cover_check((num, den), dev, (1.0, 1e5))
        g2 = cover_check(scaled, dev, (1.0, 1e5))
        assert g2.worst == pytest.approx(g1.worst / c, rel=1e-9)


def test_tails_beyond_the_grid() -> None:
    weight = ((2.0, 20.0, 0.0), (1.0, 14.0, 100.0))           # W(0) = 0
    dc_off = Channels((((90.0,), (1.0, 8.0, 100.0)),))        # DC gain 0.9: Δ̃(0) ≠ 0
    res = actuator_cover(dc_off, weight)
    assert math.isinf(res.worst) and res.tail == "low"
    assert not covers(dc_off, Channels((weight,)), 1e6)
    strictly_proper = ((20.0, 0.0), (1.0, 14.0, 100.0))       # W(∞) = 0, Δ̃(∞) = −1
    res = actuator_cover(Channels((((100.0,), (1.0, 8.0, 100.0)),)), strictly_proper)
    assert math.isinf(res.worst) and res.tail == "high"
    with pytest.raises(AWInputError, match="minimum phase"):
        actuator_cover(dc_off, ((1.0, -5.0, 0.0), (1.0, 14.0, 100.0)))
    with pytest.raises(AWInputError, match="DC gain"):
        fit_actuator_weight(dc_off)
    # a finite tail: the all-ω worst agrees with a dense grid far beyond the corners
    act = Channels((((100.0,), (1.0, 8.0, 100.0)),))
    res = actuator_cover(act, weight)
    w = np.geomspace(1e-8, 1e8, DENSE)
    dense = (lowpass_deviation(w, 10.0, 0.4) / magnitude(*weight, w)).max()
    assert dense <= res.worst <= dense * (1.0 + 1e-6)


# ----------------------------------------------------------------------------- the bench


def test_bench_families_are_read_from_the_parameter_file(raw: dict) -> None:
    fams = bench_families(raw)
    assert [(f.wn_min, f.zeta_min, f.zeta_max) for f in fams] == [(300.0, 0.3, 1.0),
                                                                 (600.0, 0.3, 1.0)]
    for keys in BENCH_FAMILY_KEYS:
        for key in keys:
            item = raw["uncertainty"][key]
            assert {"value", "unit", "assumption", "reason"} <= set(item)
    bad = {**raw, "uncertainty": {**raw["uncertainty"]}}
    del bad["uncertainty"]["family_zeta_max_TD"]
    with pytest.raises(AWInputError, match="family_zeta_max_TD"):
        bench_families(bad)
    bad["uncertainty"]["family_zeta_max_TD"] = {"value": -1.0}
    with pytest.raises(AWInputError, match="must be a finite number > 0"):
        bench_families(bad)


def test_eq31_is_covered_by_the_family_weight(raw: dict, act31: Channels,
                                              bench_weight: Channels) -> None:
    fams = bench_families(raw)
    ad = ActuatorDynamics.from_dict(raw)
    assert fams[0].contains(ad.wn_alpha, ad.zeta_alpha)
    assert fams[1].contains(ad.wn_TD, ad.zeta_TD)
    worst = []
    for i, (wn, z) in enumerate(((ad.wn_alpha, ad.zeta_alpha), (ad.wn_TD, ad.zeta_TD))):
        num, den = bench_weight.channels[i]
        assert family_cover(fams[i], (num, den)).worst <= 1.0
        res = actuator_cover(act31.channel(i), (num, den))
        w = np.geomspace(1e-6 * wn, 1e6 * wn, DENSE)
        dense = (lowpass_deviation(w, wn, z) / magnitude(num, den, w)).max()
        assert dense <= res.worst <= dense * (1.0 + 1e-6)
        worst.append(res.worst)
    assert max(worst) < 1.0
    assert covers(act31, bench_weight, 1.0)
    assert covers(act31, bench_weight, max(worst) * 1.001)
    assert not covers(act31, bench_weight, max(worst) * 0.999)
    assert not covers(act31, bench_weight, max(worst))      # the certified set is open
