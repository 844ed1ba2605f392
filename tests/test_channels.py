"""Tests of aw.core.channels: validation of every malformed channel, the realisation against the
transfer function, the frequency response and deviation, and the JSON round trip.

References are computed independently: ``control.tf(num, den)`` evaluated at jω for the
realisation, and |Δ̃(jω)|² = (u² + a u)/((u − 1)² + a u) of a second-order low-pass
(book appendix, section app-bench-assumptions, eq. app-eq-deviation) for the deviation.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import control
import numpy as np
import pytest

from aw.core.channels import Channels
from aw.errors import AWInputError
from aw.io import read_channels

LOWPASS_31 = ((250000.0,), (1.0, 400.0, 250000.0))   # ω_α = 500, ζ = 0.4 (eq. 31)
LOWPASS_TD = ((1e6,), (1.0, 800.0, 1e6))             # ω_TD = 1000, ζ = 0.4 (eq. 31)

CHANNELS = [
    LOWPASS_31,
    LOWPASS_TD,
    ((2.0, 1857.0, 0.0), (1.0, 780.0, 2.8e5)),        # a weight: zero at s = 0, biproper
    ((3.0,), (2.0,)),                                  # a static gain
    ((1.0, 2.0), (1.0, 1001.0, 1000.0)),               # poles 1 and 1000 (wide spread)
    ((5e8,), (1.0, 1.1e3, 1.0e6, 5e8)),                # third order, poles 1000·(0.5, …)
    ((1.0, 1.0), (1.0, 3.0, 2.0)),                     # (s+1)/((s+1)(s+2)): not minimal
    ((0.0,), (1.0, 1.0)),                              # the zero channel
]


def one_channel(num, den) -> dict:
    return {"channels": [{"num": num, "den": den}]}


# ----------------------------------------------------------------------------- validation


@pytest.mark.parametrize("obj, words", [
    ([1, 2], ["must hold a JSON object", "a list"]),
    ("channels", ["must hold a JSON object", "a string"]),
    (3.0, ["must hold a JSON object"]),
    ({}, ["no \"channels\""]),
    ({"channels": [], "extra": 1}, ["unknown key", "extra"]),
    ({"channels": {"num": [1], "den": [1]}}, ["must be a list", "an object"]),
    ({"channels": []}, ["is empty"]),
    ({"channels": [[1.0], [1.0, 1.0]]}, ["channel 1", "must be an object"]),
    ({"channels": [{"num": [1.0]}]}, ["channel 1", "lacks den"]),
    ({"channels": [{"den": [1.0]}]}, ["channel 1", "lacks num"]),
    ({"channels": [{"num": [1.0], "den": [1.0, 1.0], "dt": 0}]}, ["channel 1", "unknown"]),
    (one_channel("1", [1.0, 1.0]), ["channel 1", "\"num\" must be a list"]),
    (one_channel([1.0], 2.0), ["channel 1", "\"den\" must be a list"]),
    (one_channel([], [1.0, 1.0]), ["channel 1", "\"num\" is empty"]),
    (one_channel([1.0], []), ["channel 1", "\"den\" is empty"]),
    (one_channel(["a"], [1.0, 1.0]), ["channel 1", "non-numeric", "'a'"]),
    (one_channel([1.0], [1.0, None]), ["channel 1", "non-numeric", "None"]),
    (one_channel([True], [1.0, 1.0]), ["channel 1", "non-numeric", "True"]),
    (one_channel([[1.0]], [1.0, 1.0]), ["channel 1", "non-numeric"]),
    (one_channel([1.0], [1.0, math.nan]), ["channel 1", "non-finite"]),
    (one_channel([math.inf], [1.0, 1.0]), ["channel 1", "non-finite"]),
    (one_channel([1.0], [0.0, 1.0, 1.0]), ["channel 1", "leading denominator"]),
    (one_channel([1.0], [0.0]), ["channel 1", "leading denominator"]),
    (one_channel([1.0, 0.0, 0.0], [1.0, 1.0]), ["channel 1", "improper", "2 > deg den = 1"]),
    (one_channel([1.0, 0.0], [3.0]), ["channel 1", "improper"]),
    (one_channel([1.0], [1.0, -1.0]), ["channel 1", "unstable", "Re ≥ 0"]),
    (one_channel([1.0], [1.0, 0.0]), ["channel 1", "unstable"]),          # integrator
    (one_channel([1.0], [1.0, 0.0, 4.0]), ["channel 1", "unstable"]),     # poles ±2j
    (one_channel([1.0, -1.0], [1.0, 0.0, -1.0]), ["channel 1", "unstable"]),  # cancelled
])
def test_every_malformed_case_is_one_named_error(obj, words) -> None:
    with pytest.raises(AWInputError) as info:
        Channels.from_json(obj, "actuator file 'ACT.json'")
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith("actuator file 'ACT.json'")
    for w in words:
        assert w in msg, (w, msg)


def test_the_channel_index_is_named() -> None:
    obj = {"channels": [{"num": [1.0], "den": [1.0, 1.0]}, {"num": [1.0], "den": [1.0, -2.0]}]}
    with pytest.raises(AWInputError, match=r"channel 2: unstable.*2\+0j"):
        Channels.from_json(obj, "weight")


def test_wrong_count() -> None:
    obj = {"channels": [{"num": [1.0], "den": [1.0, 1.0]}]}
    with pytest.raises(AWInputError, match=r"1 channel\(s\) but the loop has 2 input"):
        Channels.from_json(obj, "weight", m=2)
    assert Channels.from_json(obj, "weight", m=1).m == 1
    with pytest.raises(AWInputError, match="3 input"):
        Channels.from_json(obj, "weight").check_count(3, "weight")


def test_zero_at_origin_and_leading_num_zeros_are_allowed() -> None:
    ch = Channels((((0.0, 2.0, 20.0, 0.0), (1.0, 14.0, 100.0)),))
    assert ch.channels[0] == ((2.0, 20.0, 0.0), (1.0, 14.0, 100.0))
    assert abs(ch.frequency_response([0.0])[0, 0]) == 0.0
    # the constructor validates too (not only from_json)
    with pytest.raises(AWInputError, match="channel 1: improper"):
        Channels((((1.0, 0.0), (1.0,)),))
    with pytest.raises(AWInputError, match="at least one channel"):
        Channels(())


# ----------------------------------------------------------------------------- realisation


@pytest.mark.parametrize("num, den", CHANNELS)
def test_statespace_equals_the_transfer_function(num, den) -> None:
    ch = Channels(((num, den),))
    ss = ch.statespace()
    tf = control.tf(list(num), list(den))
    corners = np.abs(np.concatenate([np.roots(den), np.roots(num) if len(num) > 1 else []]))
    corners = corners[corners > 0]
    lo, hi = (corners.min(), corners.max()) if corners.size else (1.0, 1.0)
    w = np.concatenate([[0.0], np.geomspace(1e-3 * lo, 1e2 * hi, 300)])
    A, B, C, D = (np.asarray(M, dtype=float) for M in (ss.A, ss.B, ss.C, ss.D))
    n = A.shape[0]

    def realised(x: float) -> complex:
        return (C @ np.linalg.solve(1j * x * np.eye(n) - A, B) + D)[0, 0] if n else D[0, 0]

    H = np.array([realised(x) for x in w])
    ref = np.array([tf(1j * x) for x in w]).reshape(-1)
    if np.any(num):
        # relative, plus rounding at the scale of the response (a zero at s = 0 is met to
        # ~eps, not exactly, by any realisation but the controllable canonical one)
        assert np.all(np.abs(H - ref) <= 1e-10 * np.abs(ref) + 1e-14 * np.abs(ref).max())
    else:
        assert np.all(H == 0.0)
    # far above the corners (relative degree r: relative rounding grows like (ω/ω0)^(r−1)),
    # the error stays tiny against the channel's gain
    wide = np.geomspace(1e-6 * lo, 1e6 * hi, 200)
    Hw = np.array([realised(x) for x in wide])
    refw = np.array([tf(1j * x) for x in wide]).reshape(-1)
    assert np.all(np.abs(Hw - refw) <= 1e-12 * max(np.abs(refw).max(), 1.0))
    # and frequency_response evaluates the same
    assert np.allclose(ch.frequency_response(w)[:, 0], ref, rtol=1e-12, atol=0.0)


def test_statespace_is_diagonal_and_well_scaled() -> None:
    ch = Channels((LOWPASS_31, LOWPASS_TD, CHANNELS[2]))
    ss = ch.statespace()
    assert (ss.ninputs, ss.noutputs, ss.nstates) == (3, 3, 6)
    # channel i's states do not reach the other outputs: the transfer matrix is diagonal
    G = ss(1j * 700.0)
    assert np.allclose(G - np.diag(np.diag(G)), 0.0, atol=1e-14)
    # each block is balanced: entries of the order of the pole magnitudes (not ω_n² as in
    # the plain companion form), and equal Gramians
    for k, (_num, den) in enumerate((LOWPASS_31, LOWPASS_TD)):
        r = slice(2 * k, 2 * k + 2)
        A, B, C = ss.A[r, r], ss.B[r, k:k + 1], ss.C[k:k + 1, r]
        wn = math.sqrt(den[-1])
        assert np.abs(A).max() < 2.0 * wn
        Wc = control.lyap(A, B @ B.T)
        Wo = control.lyap(A.T, C.T @ C)
        assert np.allclose(Wc, Wo, rtol=1e-6)  # up to the Gramian floor of 1e-8


def test_deviation_of_a_lowpass_is_the_appendix_formula() -> None:
    ch = Channels((LOWPASS_31, LOWPASS_TD))
    w = np.geomspace(1.0, 1e5, 500)
    dev = ch.deviation(w)
    assert dev.shape == (500, 2)
    for k, wn in enumerate((500.0, 1000.0)):
        u, a = (w / wn) ** 2, 4 * 0.4 ** 2
        ref = np.sqrt((u * u + a * u) / ((u - 1) ** 2 + a * u))
        assert np.allclose(dev[:, k], ref, rtol=1e-12)
    assert np.allclose(dev, np.abs(ch.frequency_response(w) - 1.0), rtol=1e-12)
    assert ch.frequency_response([1.0, 2.0]).shape == (2, 2)


# ----------------------------------------------------------------------------- JSON


def test_json_round_trip(tmp_path: Path) -> None:
    ch = Channels(tuple(CHANNELS[:6]))
    obj = ch.as_json()
    assert obj["channels"][0] == {"num": [250000.0], "den": [1.0, 400.0, 250000.0]}
    text = json.dumps(obj, allow_nan=False)
    assert Channels.from_json(json.loads(text), "x") == ch
    path = tmp_path / "act.json"
    path.write_text(text)
    back = read_channels(path, "actuator", m=6)
    assert back == ch
    w = np.geomspace(1.0, 1e4, 50)
    assert np.array_equal(back.frequency_response(w), ch.frequency_response(w))


@pytest.mark.parametrize("text, words", [
    ("{\"channels\": [", ["actuator file", "not valid JSON"]),
    ("{\"channels\": [{\"num\": [NaN], \"den\": [1, 1]}]}", ["non-finite number NaN"]),
    ("{\"channels\": [{\"num\": [1], \"den\": [1, Infinity]}]}", ["non-finite", "Infinity"]),
])
def test_read_channels_malformed_files(tmp_path: Path, text: str, words: list[str]) -> None:
    path = tmp_path / "act.json"
    path.write_text(text)
    with pytest.raises(AWInputError) as info:
        read_channels(path, "actuator")
    for w in words:
        assert w in str(info.value)


def test_read_channels_missing_file(tmp_path: Path) -> None:
    with pytest.raises(AWInputError, match="cannot read weight file"):
        read_channels(tmp_path / "nope.json", "weight")
