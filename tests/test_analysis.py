"""Tests of aw.core.analysis: sector margin (11), allowable uncertainty (21)/(22) with L fixed,
H2 bound (14) with L fixed, and ``analyse``.

Cross-checks: the KYP twins of aw.core.frequency (on ``AWLoop.lure(L)``), and an own numpy
implementation of the KYP condition (book appendix, section app-kyp; one generalised
eigenvalue problem per frequency), written here from the multiplier (20):
with z1 = uc, w1 = Δ̃ z1 (‖Δ̃‖∞ < γ), w2 = dz(z1 + w1) in the sector [0, K],

    γ² |z1|² − |w1|²  +  2 w2ᵀ K (z1 + w1) − 2 |w2|²  ≥ 0,

and ẋ = A x − B w1 + B w2, z1 = C x, so z1 = G₂ [w1; w2] with G₂ = C (jωI − A)⁻¹ [−B, B].
The condition is Φ(ω) = γ² G₂* G₂ + N(ω) ≺ 0 with
N = [[−I, K], [K, −2I]] + [0; K] G₂ + G₂* [0, K].
"""

from __future__ import annotations

import json

import control
import numpy as np
import pytest
import scipy.linalg
from loops import random_loop

from aw.core.analysis import allowable_uncertainty, analyse, h2_bound, sector_margin
from aw.core.frequency import allowable_uncertainty_frequency, sector_margin_frequency
from aw.core.loop import mismatch_system
from aw.core.synthesis import nominal_design, robust_design
from aw.errors import AWInputError
from aw.examples import distillation_loop

pytestmark = pytest.mark.pins  # figures at tolerances a BLAS kernel could break

LOOPS = {"distillation": distillation_loop, "random4": lambda: random_loop(4)}


@pytest.fixture(scope="module", params=[(name, kind) for name in sorted(LOOPS)
                                        for kind in ("nominal", "robust")],
                ids=lambda p: f"{p[0]}-{p[1]}")
def case(request):
    name, kind = request.param
    loop = LOOPS[name]()
    d = nominal_design(loop) if kind == "nominal" else robust_design(loop)
    return loop, d.L


def own_gamma(loop, L, omegas) -> np.ndarray:
    """Largest γ(ω) with Φ(ω) ≺ 0 (module docstring), 0 where N(ω) ⊀ 0."""
    m, n = loop.m, loop.n
    K = loop.sector
    B = -np.vstack([loop.Bp, L])
    E = np.vstack([np.zeros((m, m)), K])          # [0; K]
    Mww = np.block([[-np.eye(m), K], [K, -2 * np.eye(m)]])
    out = []
    for w in omegas:
        G2 = loop.C @ np.linalg.solve(1j * w * np.eye(n) - loop.A, np.hstack([-B, B]))
        N = Mww + E @ G2 + G2.conj().T @ E.T
        N = (N + N.conj().T) / 2
        if np.linalg.eigvalsh(N).max() >= 0:
            out.append(0.0)
            continue
        # γ² G₂*G₂ ≺ −N  ⇔  γ² λmax((−N)^{-1/2} G₂*G₂ (−N)^{-1/2}) < 1
        R = np.linalg.cholesky(-N)                # −N = R R*
        Ri = np.linalg.inv(R)
        lam = np.linalg.eigvalsh(Ri @ (G2.conj().T @ G2) @ Ri.conj().T).max()
        out.append(np.inf if lam <= 0 else 1 / np.sqrt(lam))
    return np.array(out)


# ----------------------------------------------------------------------------- LMI vs KYP


def test_allowable_uncertainty_matches_frequency(case):
    loop, L = case
    lmi = allowable_uncertainty(loop, L)
    freq = allowable_uncertainty_frequency(loop.lure(L))
    assert lmi.verified and lmi.value > 0
    assert lmi.value == pytest.approx(freq.value, rel=1e-3)


def test_sector_margin_matches_frequency(case):
    loop, L = case
    lmi = sector_margin(loop, L)
    freq = sector_margin_frequency(loop.lure(L))
    assert lmi.verified and lmi.value > 1.0      # designs certify the saturation
    assert lmi.value == pytest.approx(freq.value, rel=1e-3)


def test_own_frequency_gamma_not_below_lmi(case):
    loop, L = case
    lmi = allowable_uncertainty(loop, L).value
    omegas = np.concatenate([[0.0], np.logspace(-4, 3, 120)])
    g = own_gamma(loop, L, omegas)
    # the LMI is a certified lower bound of the true min over ω, itself ≤ any grid min
    assert g.min() >= lmi * (1 - 1e-6)
    # and the grid is not trivially loose: a coarse grid including ω = 0 already comes close
    assert g.min() <= lmi * 1.05


def test_own_gamma_agrees_with_aw_frequency_pointwise(case):
    from aw.core.frequency import robust_condition

    loop, L = case
    omegas = np.array([0.0, 0.01, 0.3, 2.0, 50.0])
    np.testing.assert_allclose(own_gamma(loop, L, omegas), robust_condition(loop.lure(L), omegas),
                               rtol=1e-8)


def test_relaxed_multiplier_not_below_paper(case):
    """W = I is one admissible choice of the relaxed multiplier: relaxed ≥ paper."""
    loop, L = case
    paper = allowable_uncertainty(loop, L).value
    relaxed = allowable_uncertainty(loop, L, multiplier="relaxed")
    assert relaxed.verified
    assert relaxed.value >= paper * (1 - 1e-6)


def test_h2_bound_tight(case):
    loop, L = case
    Qc, Rc = [1.0, 2.0], np.array([[1.0, 0.3], [0.3, 0.6]])
    hb = h2_bound(loop, L, Qc, Rc)
    sys = mismatch_system(loop, L, Qc, Rc)
    h2 = float(control.norm(sys, p=2))
    # own Lyapunov computation of the same norm
    Wc = scipy.linalg.solve_continuous_lyapunov(sys.A, -sys.B @ sys.B.T)
    h2_own = float(np.sqrt(np.trace(sys.C @ Wc @ sys.C.T)))
    assert h2 == pytest.approx(h2_own, rel=1e-8)
    assert hb.verified
    assert hb.value >= h2
    assert hb.value <= h2 * (1 + 1e-3)


# ----------------------------------------------------------------------------- L = 0


def test_no_antiwindup_on_distillation():
    """L = 0, integrating controller.

    With L = 0 the map w1 → uc is the complementary sensitivity T = KP (I + KP)⁻¹, here
    0.7/(s + 0.7) I. Integral action gives T(0) = I, so λmax(G + G*) = 2·0.49/(0.49 + ω²)
    reaches 2 only at ω = 0: every κ < 1 passes the circle test, κ = 1 does not (κ* = 1, not
    attained by a strict LMI). For (21) at ω = 0, G₂ = [−I, I] and
    N(0) = [[−I, K − K], [K − K, −2I + 2K]] = diag(−I, 0) with K = I: singular, so the
    frequency condition fails for every γ > 0 and the allowable uncertainty is 0.
    """
    loop = distillation_loop()
    sm = sector_margin(loop, None)
    assert sm.value <= 1.0
    assert sm.value > 0.999 and sm.verified       # every κ < 1 is certifiable
    assert sector_margin_frequency(loop.lure(None)).value == pytest.approx(1.0, rel=1e-6)
    au = allowable_uncertainty(loop, None)
    assert au.value == 0.0
    assert allowable_uncertainty_frequency(loop.lure(None)).value == 0.0
    assert own_gamma(loop, np.zeros((2, 2)), [0.0])[0] == 0.0
    # the relaxed multiplier is no better at ω = 0: with a diagonal W the w2 block of N(0) is
    # −2W + KW + WK = 0 for K = I, so it fails for every W as well
    assert allowable_uncertainty(loop, None, multiplier="relaxed").value == 0.0


def test_bad_multiplier_name():
    with pytest.raises(AWInputError, match="multiplier"):
        allowable_uncertainty(random_loop(4), None, multiplier="circle")


def test_wrong_gain_shape():
    with pytest.raises(AWInputError, match="AW gain L"):
        sector_margin(random_loop(4), np.zeros((3, 2)))


# ----------------------------------------------------------------------------- analyse


def test_analyse_as_dict_json(case):
    loop, L = case
    a = analyse(loop, L, relaxed=True)
    d = a.as_dict()
    text = json.dumps(d, allow_nan=False)
    back = json.loads(text)
    assert np.array(back["L"]).shape == (loop.n_controller, loop.m)
    np.testing.assert_allclose(back["L"], L)
    assert back["verified"] is True and back["circle_certified"] is True
    assert back["gamma_margin"] == pytest.approx(back["gamma_margin_frequency"], rel=1e-3)
    assert back["sector_margin"] == pytest.approx(back["sector_margin_frequency"], rel=1e-3)
    assert back["h2_bound"] >= back["h2_norm"]
    assert back["gamma_margin_relaxed"] >= back["gamma_margin"] * (1 - 1e-6)
    for key in ("sector_margin", "gamma_margin", "h2_bound"):
        assert back["certificates"][key]["verified"] is True


def test_analyse_without_antiwindup_json():
    a = analyse(distillation_loop(), None)
    d = json.loads(json.dumps(a.as_dict(), allow_nan=False))
    assert d["circle_certified"] is False          # κ* ≤ 1
    assert d["gamma_margin"] == 0.0 and d["certificates"]["gamma_margin"] is None
    assert "gamma_margin_relaxed" not in d


# ----------------------------------------------------------------------------- small gain


@pytest.mark.parametrize("make", [distillation_loop, lambda: random_loop(4)],
                         ids=["distillation", "random4"])
def test_small_gain_bounds_every_certificate(make):
    """The bounded-real LMI is a principal submatrix of (22): no certified γ exceeds the
    small-gain margin 1/‖C(sI − A)⁻¹B(L)‖∞ of the same L, nor the best one over all L."""
    from aw.core.analysis import small_gain_margin
    from aw.core.synthesis import best_small_gain

    loop = make()
    best, L_best, cert = best_small_gain(loop)
    assert cert.verified
    # the certificate is valid: the returned gain's true margin is at least the certified one
    # (on the distillation loop the supremum is approached only as L → ∞, so the two differ)
    assert small_gain_margin(loop, L_best) >= best * (1 - 1e-6)
    for alpha in ((1.0, 1e-3), (1.0, 1e-6)):
        d = robust_design(loop, alpha=alpha)
        assert d.gamma_certified <= small_gain_margin(loop, d.L) * (1 + 1e-6)
        assert d.gamma_certified <= best * (1 + 1e-6)
    # independent: σmax of the frequency response at a few points never exceeds 1/γ_best
    B = -loop.B(L_best)
    for w in (0.0, 0.1, 1.0, 10.0):
        G = loop.C @ np.linalg.solve(1j * w * np.eye(loop.n) - loop.A, B)
        assert np.linalg.svd(G, compute_uv=False)[0] <= (1 / best) * (1 + 1e-6)


def own_hinf_norm(A, B, C, points: int = 4000) -> tuple[float, float]:
    """sup_ω σmax(C (jωI − A)⁻¹ B) on a dense log grid (plus ω = 0) with numpy SVDs,
    refined on a fine linear grid around the best point: ``(peak, ω)``. A grid maximum is a
    lower bound of the H∞ norm."""
    n = A.shape[0]
    mags = np.abs(np.linalg.eigvals(A))
    grid = np.concatenate([[0.0], np.logspace(np.log10(mags.min()) - 4,
                                              np.log10(mags.max()) + 3, points)])

    def sig(omegas):
        return np.array([np.linalg.svd(C @ np.linalg.solve(1j * w * np.eye(n) - A, B),
                                       compute_uv=False)[0] for w in omegas])

    vals = sig(grid)
    k = int(np.argmax(vals))
    best, wbest = float(vals[k]), float(grid[k])
    for _ in range(2):  # two rounds of local refinement
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        grid = np.linspace(lo, hi, 2001)
        vals = sig(grid)
        k = int(np.argmax(vals))
        if vals[k] > best:
            best, wbest = float(vals[k]), float(grid[k])
    return best, wbest


@pytest.mark.parametrize("make", [distillation_loop, lambda: random_loop(4),
                                  lambda: random_loop(1)],
                         ids=["distillation", "random4", "random1"])
@pytest.mark.parametrize("kind", ["none", "nominal", "robust"])
def test_small_gain_margin_against_own_hinf_norm(make, kind):
    """``small_gain_margin`` (via ``control.linfnorm``) is 1/‖C (sI − A)⁻¹ [Bp; L]‖∞: checked
    against an own dense-grid H∞ norm from the plant/controller matrices (w1 enters the
    plant input, ``B1 = [Bp; L]`` of eq. 16)."""
    from aw.core.analysis import small_gain_margin

    loop = make()
    L = {"none": lambda: np.zeros((loop.n_controller, loop.m)),
         "nominal": lambda: nominal_design(loop).L,
         "robust": lambda: robust_design(loop).L}[kind]()
    B1 = np.vstack([loop.Bp, L])
    peak, _ = own_hinf_norm(loop.A, B1, loop.C)
    sg = small_gain_margin(loop, L)
    assert np.isfinite(sg) and sg > 0
    # the grid peak is a lower bound of the norm and, refined, reaches it
    assert peak <= (1.0 / sg) * (1 + 1e-6)
    assert peak >= (1.0 / sg) * (1 - 1e-5)
    if kind == "none":
        assert small_gain_margin(loop, None) == sg

