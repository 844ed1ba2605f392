"""Tests of ``aw.iqc``: the Lur'e system's validation, the multiplier classes, the KYP LMI
against its frequency twin and against lower bounds it cannot beat, the monotone ladder of
the classes, and the external values of the public IQC toolbox's Kothare–Morari example.

External check (``tests/example_automatica.m`` of the iqc-toolbox, D'Amato, Rotea,
Megretski and Jönsson): the L2 gain f → w of the Kothare–Morari loop with an odd, repeated
nonlinearity of slope [0, 1] is reported as 7.8156 with the static (quadratic) multiplier,
4.1323 with diagonal first-order Zames–Falb multipliers at pole 0.3 and 3.2327 with their
full-block generalisation. The toolbox's static setting is its full ``location`` cell
{Inf Inf; Inf Inf}: the static member *with off-diagonal entries* (``structure="full"``, no
pole); the diagonal static member equals the sector multiplier and gives a much larger bound
(21.8), which the tests assert too. All three are reproduced within 1 %.
"""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

from aw.cli import main
from aw.core.lure import LureLoop
from aw.errors import AWInputError, LMIInfeasibleError
from aw.iqc import Multiplier, iqc_analysis, lure_system
from aw.iqc.loops import kothare_morari
from aw.iqc.lure import lure_from_dict, lure_to_dict

pytestmark = pytest.mark.pins  # figures at tolerances a BLAS kernel could break

KM_PUBLISHED = {"static": 7.8156, "diagonal": 4.1323, "full": 3.2327}


@pytest.fixture(scope="module")
def km() -> LureLoop:
    return kothare_morari()


def _random_system(seed: int, n_w: int = 1, peak: float = 0.9) -> LureLoop:
    """A random stable 3-state system [w; f] → [v; z] without feedthrough to v, scaled so
    that ‖G_vw‖∞ = peak (< 1: the sector [0, 1] is certified by small gain)."""
    rng = np.random.default_rng(seed)
    n = 3
    A = rng.normal(size=(n, n))
    A = A - (np.max(np.linalg.eigvals(A).real) + 0.5 + rng.uniform()) * np.eye(n)
    B = rng.normal(size=(n, n_w + 1))
    C = rng.normal(size=(n_w + 1, n))
    hinf = control.linfnorm(control.ss(A, B[:, :n_w], C[:n_w], np.zeros((n_w, n_w))))[0]
    C[:n_w] *= peak / hinf
    D = np.zeros((n_w + 1, n_w + 1))
    return lure_system(A, B, C, D, n_w, sector=1.0, slope=1.0, odd=True, repeated=n_w > 1)


# ---------------------------------------------------------------- external values


def test_kothare_morari_published_gains(km: LureLoop) -> None:
    static = iqc_analysis(km, Multiplier("zames-falb", (), "full"), performance=True)
    diag = iqc_analysis(km, Multiplier("zames-falb", (0.3,), "diagonal"), performance=True)
    full = iqc_analysis(km, Multiplier("zames-falb", (0.3,), "full"), performance=True)
    for res, key in ((static, "static"), (diag, "diagonal"), (full, "full")):
        assert res.verified, key
        assert res.l2_gain == pytest.approx(KM_PUBLISHED[key], rel=0.01), key


def test_kothare_morari_diagonal_static_is_the_sector_bound(km: LureLoop) -> None:
    sector = iqc_analysis(km, "sector", performance=True)
    static = iqc_analysis(km, Multiplier("zames-falb"), performance=True)
    assert static.l2_gain == pytest.approx(sector.l2_gain, rel=1e-3)
    assert sector.l2_gain > 2 * KM_PUBLISHED["static"]


def test_kothare_morari_cli(km: LureLoop, tmp_path, capsys) -> None:
    path = tmp_path / "km.json"
    path.write_text(json.dumps(lure_to_dict(km)))
    settings = {"static": ["--structure", "full"], "diagonal": ["--pole", "0.3"],
                "full": ["--pole", "0.3", "--structure", "full"]}
    for key, extra in settings.items():
        rc = main(["iqc", str(path), "--multiplier", "zames-falb", *extra,
                   "--performance", "l2"])
        out = json.loads(capsys.readouterr().out)
        assert rc == 0
        assert set(out) >= {"stable", "l2_gain", "verified", "multiplier"}
        assert out["stable"] and out["verified"]
        assert out["l2_gain"] == pytest.approx(KM_PUBLISHED[key], rel=0.01), key


# ---------------------------------------------------------------- LMI vs twin, bounds


@pytest.mark.parametrize("mult", [Multiplier("sector"), Multiplier("popov"),
                                  Multiplier("zames-falb"), Multiplier("zames-falb", (1.0,)),
                                  Multiplier("zames-falb", (0.5, 5.0), "full")])
def test_lmi_agrees_with_frequency_twin(mult: Multiplier) -> None:
    sys = _random_system(3, n_w=2)
    res = iqc_analysis(sys, mult, performance=True)
    assert res.verified
    assert res.twin.stability < 0
    # KYP: the twin's least γ at the LMI's multiplier is the LMI's γ (up to the strictness)
    assert res.twin.gain <= res.l2_gain * (1 + 1e-6)
    assert res.twin.gain == pytest.approx(res.l2_gain, rel=1e-2)


@pytest.mark.parametrize("mult", [Multiplier("sector"), Multiplier("zames-falb", (1.0,))])
def test_gain_not_below_any_linear_member(mult: Multiplier) -> None:
    """φ(v) = κ v, κ ∈ [0, 1], belongs to every class, so the certified bound cannot be below
    the H∞ norm of the loop closed with κ (an independent lower bound)."""
    sys = _random_system(5)
    res = iqc_analysis(sys, mult, performance=True)
    p = {"Bw": sys.B2, "Cv": sys.C2, "Bf": sys.B1, "Cz": sys.C1,
         "Dzw": sys.direct()[1], "Dzf": sys.direct()[0]}
    worst = 0.0
    for kappa in np.linspace(0.0, 1.0, 11):
        Acl = sys.A + kappa * p["Bw"] @ p["Cv"]
        T = control.ss(Acl, p["Bf"], p["Cz"] + kappa * p["Dzw"] @ p["Cv"], p["Dzf"])
        worst = max(worst, float(control.linfnorm(T)[0]))
    assert res.l2_gain >= worst * (1 - 1e-6)


def test_sector_stability_matches_circle_criterion() -> None:
    """SISO ``ẋ = −x + g w``, ``v = x``: with φ(v) = κ v the loop pole is ``gκ − 1``, so every
    φ of the sector [0, 1] is stabilised only if g < 1; the circle criterion
    ``Re G(jω) < 1`` for ``G = g/(s + 1)`` holds iff g < 1 (closed form, peak at ω = 0). At
    g = 0.9 the sector class certifies; at g = 1.1 (κ = 1 unstable) no class can."""
    ok = lure_system([[-1.0]], [[0.9]], [[1.0]], [[0.0]], 1)
    assert iqc_analysis(ok, "sector").verified
    bad = lure_system([[-1.0]], [[1.1]], [[1.0]], [[0.0]], 1)
    for mult in (Multiplier("sector"), Multiplier("zames-falb", (1.0,))):
        with pytest.raises(LMIInfeasibleError):
            iqc_analysis(bad, mult)


# ---------------------------------------------------------------- monotone ladder


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_monotone_ladder(seed: int) -> None:
    """A richer class never certifies less: sector ⊂ Popov, sector ⊂ ZF static ⊂ ZF with a
    pole ⊂ ZF with a pole grid containing it; diagonal ⊂ full for a repeated φ."""
    sys = _random_system(seed, n_w=2)
    g = {name: iqc_analysis(sys, m, performance=True).l2_gain for name, m in {
        "sector": Multiplier("sector"), "popov": Multiplier("popov"),
        "zf0": Multiplier("zames-falb"), "zf1": Multiplier("zames-falb", (1.0,)),
        "zf2": Multiplier("zames-falb", (1.0, 10.0)),
        "zf2full": Multiplier("zames-falb", (1.0, 10.0), "full")}.items()}
    tol = 1 + 1e-4
    assert g["popov"] <= g["sector"] * tol
    assert g["zf0"] <= g["sector"] * tol
    assert g["zf1"] <= g["zf0"] * tol
    assert g["zf2"] <= g["zf1"] * tol
    assert g["zf2full"] <= g["zf2"] * tol


# ---------------------------------------------------------------- multiplier algebra


def test_zames_falb_l1_bound_checked_with_true_absolute_values() -> None:
    """m0 = 1, causal 0.6, anticausal −0.5 on one channel: L1 norm 1.1 > m0 (invalid for an
    odd φ; a non-odd φ also needs both coefficients ≥ 0); M(0) = 1 − 0.6 + 0.5."""
    from types import SimpleNamespace

    mult = Multiplier("zames-falb", (2.0,))
    vals = SimpleNamespace(m0=np.array([1.0]), C0=np.array([0.6]), D0=np.array([-0.5]))
    odd = lure_system([[-1.0]], [[1.0]], [[1.0]], [[0.0]], 1, odd=True)
    assert mult.validity(vals, odd) == pytest.approx(-0.1)
    vals.D0 = np.array([0.3])
    assert mult.validity(vals, odd) == pytest.approx(0.1)
    M = mult.response(vals, np.array([0.0, 2.0]), 1)[:, 0, 0]
    assert M[0] == pytest.approx(1.0 - 0.6 - 0.3)
    h = 2.0 / (2j + 2.0)
    assert M[1] == pytest.approx(1.0 - 0.6 * h - 0.3 * np.conj(h))


def test_multiplier_validity_rules() -> None:
    sys = lure_system([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]], [[0.5, 0.0], [0.0, 0.0]], 1)
    with pytest.raises(AWInputError, match="feedthrough"):
        Multiplier("popov").check(sys, False)
    with pytest.raises(AWInputError, match="repeated"):
        Multiplier("zames-falb", (), "full").check(sys, False)
    noslope = lure_system([[-1.0]], [[1.0]], [[1.0]], [[0.0]], 1, slope=None)
    with pytest.raises(AWInputError, match="slope"):
        Multiplier("zames-falb").check(noslope, False)
    for bad in ({"kind": "circle"}, {"kind": "sector", "poles": (1.0,)},
                {"kind": "zames-falb", "poles": (-1.0,)}, {"kind": "popov", "structure": "full"},
                {"kind": "zames-falb", "poles": (1.0, 1.0)}):
        with pytest.raises(AWInputError):
            Multiplier(**bad)


# ---------------------------------------------------------------- LURE.json and the CLI


def _lure_dict() -> dict:
    return {"A": [[-1.0]], "B": [[1.0, 1.0]], "C": [[0.5], [1.0]], "D": [[0.0, 0.0],
            [0.0, 0.0]], "n_w": 1, "sector": [0, 1], "slope": [0, 1], "odd": True,
            "repeated": False}


@pytest.mark.parametrize("change, match", [
    ({"A": [[1.0]]}, "Hurwitz"), ({"n_w": 3}, "n_w"), ({"n_w": True}, "n_w"),
    ({"sector": [0]}, "sector"), ({"sector": [-1, 1]}, "start at 0"),
    ({"slope": [0, "1"]}, "slope"), ({"odd": 1}, "odd"), ({"B": [[1.0], [2.0]]}, "rows"),
    ({"D": [[0.0]]}, "D must be"), ({"extra": 1}, "unknown"), ({"C": [[1.0], []]}, "rows")])
def test_lure_json_is_validated(change: dict, match: str) -> None:
    data = _lure_dict() | change
    with pytest.raises(AWInputError, match=match):
        lure_from_dict(data)
    missing = _lure_dict()
    del missing["repeated"]
    with pytest.raises(AWInputError, match="lacks"):
        lure_from_dict(missing)


def test_cli_exit_codes(tmp_path, capsys) -> None:
    good = tmp_path / "good.json"
    good.write_text(json.dumps(_lure_dict()))
    assert main(["iqc", str(good), "--multiplier", "popov", "--performance", "l2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["stable"] and out["l2_gain"] >= 1.0 - 1e-6  # φ = 0: gain of 1/(s+1) is 1
    # bad input: one line on stderr, exit 2
    for extra in (["--structure", "full", "--multiplier", "zames-falb"],
                  ["--multiplier", "sector", "--pole", "1"],
                  ["--multiplier", "zames-falb", "--pole", "-1"]):
        with pytest.raises(SystemExit) as exc:
            rc = main(["iqc", str(good), *extra])
            raise SystemExit(rc)
        assert exc.value.code == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    nan = tmp_path / "nan.json"
    nan.write_text(json.dumps(_lure_dict()).replace("-1.0", "NaN"))
    assert main(["iqc", str(nan), "--multiplier", "sector"]) == 2
    # not certified: κ = 1 destabilises the loop, so no multiplier can certify it
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(_lure_dict() | {"B": [[1.5, 1.0]], "C": [[1.0], [1.0]]}))
    assert main(["iqc", str(bad), "--multiplier", "zames-falb", "--pole", "1"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["stable"] is False and out["l2_gain"] is None


def test_cli_subprocess_bad_input_is_one_line(tmp_path) -> None:
    """The installed entry point: a Popov request on a system with feedthrough w → v exits 2
    with one line on stderr and no traceback."""
    import subprocess
    import sys

    path = tmp_path / "ft.json"
    path.write_text(json.dumps(_lure_dict() | {"D": [[0.5, 0.0], [0.0, 0.0]]}))
    proc = subprocess.run([sys.executable, "-m", "aw", "iqc", str(path), "--multiplier",
                           "popov"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "feedthrough" in proc.stderr and "Traceback" not in proc.stderr
