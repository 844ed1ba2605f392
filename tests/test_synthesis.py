"""Tests of aw.core.synthesis: the nominal design (14) and the robust design (22).

The LMI variables are not returned, so the tests check the *consequences* of the
certificates with independent numpy/scipy code:

* the H2 bound γ is never below ‖T_{zp,w1}‖₂ at the returned L (book appendix, section
  app-h2), computed by ``control.norm`` and by our own Lyapunov equation;
* the circle criterion holds for the returned L on a dense frequency grid (our own
  frequency response, not aw.core.frequency);
* when the circle constraint is inactive, the optimum of (14) is the unconstrained H2
  minimiser, which has a closed form (below), so L and γ can be predicted exactly.

Closed form. With ``B = −[Bp; L]`` and ``Wo`` the observability Gramian of
``(A, Qc Cp_c)``, ``‖T‖₂² = tr(Rcᵀ Bᵀ Wo B Rc)``; it is a strictly convex quadratic in L
whose gradient ``2 (Wcp Bp + Wcc L) Rc Rcᵀ`` vanishes at ``L* = −Wcc⁻¹ Wcp Bp`` — independent
of Rc. (14) is tight for fixed L (book appendix, section app-h2), so if L* meets the circle
criterion, the design must return L ≈ L* and γ ≈ ‖T_{L*}‖₂.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg
from loops import random_loop

from aw.core.lmi import SolverOptions
from aw.core.lmi.options import CONSTRUCTED_STRICTNESS
from aw.core.loop import assemble_loop, mismatch_system
from aw.core.synthesis import nominal_design, robust_design
from aw.errors import AWInputError, LMIInfeasibleError
from aw.examples import distillation_loop

pytestmark = pytest.mark.pins  # figures at tolerances a BLAS kernel could break

# ----------------------------------------------------------------------------- loops



def infeasible_loop():
    """A SISO loop for which the circle criterion fails for *every* L.

    Plant 1/(s+1)³, static gain 7 plus a decoupled stable controller state (Ac = −1,
    Bc = 0, Cc = 0). L only drives that state, which never reaches u_c, so
    G = C(sI − A)⁻¹B(L) = 7P/(1 + 7P) does not depend on L. The loop is stable (gain margin
    of P is 8) but min Re 7P(jω) ≈ −1.75 < −1, so Re G > 1 somewhere and (11) fails.
    """
    P = control.ss(control.tf([1.0], [1.0, 3.0, 3.0, 1.0]))
    return assemble_loop(P, ([[-1.0]], [[0.0]], [[0.0]], [[7.0]]))


LOOPS = {"distillation": distillation_loop, "random4": lambda: random_loop(4),
         "random1": lambda: random_loop(1)}

GRID = np.concatenate([[0.0], np.logspace(-6, 4, 3000)])


def own_B(loop, L):
    return -np.vstack([loop.Bp, L])


def response(A, B, C, omegas):
    n = A.shape[0]
    return np.array([C @ np.linalg.solve(1j * w * np.eye(n) - A, B) for w in omegas])


def circle_peak(loop, L, omegas=GRID) -> float:
    """max_ω λmax(G + G*) with G = C (jωI − A)⁻¹ (−[Bp; L]) (K = I)."""
    G = response(loop.A, own_B(loop, L), loop.C, omegas)
    return max(np.linalg.eigvalsh(g + g.conj().T).max() for g in G)


def h2_lyapunov(loop, L, Qc=None, Rc=None) -> float:
    Qc = np.eye(loop.n_controller) if Qc is None else np.asarray(Qc, float)
    Rc = np.eye(loop.m) if Rc is None else np.asarray(Rc, float)
    if Qc.ndim == 1:
        Qc = np.diag(Qc)
    if Rc.ndim == 1:
        Rc = np.diag(Rc)
    B = own_B(loop, L) @ Rc
    Cz = Qc @ np.hstack([np.zeros((loop.n_controller, loop.n_plant)), np.eye(loop.n_controller)])
    Wc = scipy.linalg.solve_continuous_lyapunov(loop.A, -B @ B.T)
    return float(np.sqrt(np.trace(Cz @ Wc @ Cz.T)))


def unconstrained_L(loop, Qc=None) -> np.ndarray:
    """L* = −Wcc⁻¹ Wcp Bp, the unconstrained minimiser of ‖T‖₂ (module docstring)."""
    Qc = np.eye(loop.n_controller) if Qc is None else np.asarray(Qc, float)
    if Qc.ndim == 1:
        Qc = np.diag(Qc)
    npl = loop.n_plant
    Cz = Qc @ np.hstack([np.zeros((loop.n_controller, npl)), np.eye(loop.n_controller)])
    Wo = scipy.linalg.solve_continuous_lyapunov(loop.A.T, -Cz.T @ Cz)
    return -np.linalg.solve(Wo[npl:, npl:], Wo[npl:, :npl] @ loop.Bp)


@pytest.fixture(scope="module", params=sorted(LOOPS))
def loop(request):
    return LOOPS[request.param]()


# ----------------------------------------------------------------------------- nominal (14)

WEIGHTS = [(None, None), ([2.0, 0.5], [1.0, 3.0]),
           (np.array([[1.0, 0.4], [0.4, 2.0]]), np.array([[2.0, -0.3], [-0.3, 0.7]]))]


@pytest.mark.parametrize("route", ["frequency", "sdp"])
@pytest.mark.parametrize("Qc, Rc", WEIGHTS)
def test_nominal_bound_above_h2_norm(loop, Qc, Rc, route):
    d = nominal_design(loop, Qc, Rc, solve_by=route)
    assert d.verified
    if route == "sdp":
        assert d.certificate.status.startswith("optimal")
    else:  # X and W constructed at the route's gain and every LMI re-checked at δ = 1e-8
        assert (d.certificate.solver, d.certificate.status) == ("kyp", "given")
        assert d.certificate.strictness == SolverOptions().constructed_delta
    assert d.method == "nominal (14)" and d.gamma_certified is None
    assert d.L.shape == (loop.n_controller, loop.m)
    h2_control = float(control.norm(mismatch_system(loop, d.L, Qc, Rc), p=2))
    h2_lyap = h2_lyapunov(loop, d.L, Qc, Rc)
    assert h2_control == pytest.approx(h2_lyap, rel=1e-6)
    assert d.h2_bound >= h2_lyap
    # and the bound is essentially attained for fixed L (book appendix, section app-h2)
    assert d.h2_bound <= h2_lyap * (1 + 1e-3)


def test_nominal_circle_criterion_in_frequency_domain(loop):
    d = nominal_design(loop)
    peak = circle_peak(loop, d.L)
    assert peak < 2.0
    # the grid is fine enough to see the difference between L and a bad L: L = 0 has the
    # integral-action peak 2 at ω = 0 (T(0) = I), so it is *not* strictly below 2
    assert circle_peak(loop, np.zeros_like(d.L), [0.0]) == pytest.approx(2.0, rel=1e-9)


def test_nominal_equals_unconstrained_optimum_when_circle_inactive():
    loop = random_loop(4)
    for Qc in (None, [1.0, 5.0]):
        Ls = unconstrained_L(loop, Qc)
        assert circle_peak(loop, Ls) < 2.0 * 0.9   # L* meets (11) with room: constraint inactive
        for Rc in (None, [1.0, 10.0], np.array([[1.0, 0.5], [0.5, 1.0]])):
            d = nominal_design(loop, Qc, Rc)
            # the cost is quadratic in L, so L is accurate to about the square root of tol
            np.testing.assert_allclose(d.L, Ls, rtol=0, atol=1e-3 * np.abs(Ls).max())
            assert d.h2_bound == pytest.approx(h2_lyapunov(loop, Ls, Qc, Rc), rel=1e-4)


def test_qc_on_one_channel_changes_L():
    loop = random_loop(4)
    d0 = nominal_design(loop)
    d1 = nominal_design(loop, Qc=[1.0, 5.0])
    # solver noise on L is ~1e-6 relative (previous test); the change is ~5e-3
    assert np.abs(d1.L - d0.L).max() > 1e-3 * np.abs(d0.L).max()
    assert d1.h2_bound > d0.h2_bound  # Qc ⪰ I with a strict increase: every ‖T‖₂ grows


def test_rc_on_one_channel_changes_L_when_circle_active():
    """Seed 10: L* violates the circle criterion, so (11) is active and the columns of L are
    coupled through it; weighting channel 2 more then moves L."""
    loop = random_loop(10)
    assert circle_peak(loop, unconstrained_L(loop)) > 2.0  # (11) active
    d0 = nominal_design(loop)
    d1 = nominal_design(loop, Rc=[1.0, 10.0])
    assert d0.verified and d1.verified
    assert np.abs(d1.L - d0.L).max() > 1e-2 * np.abs(d0.L).max()
    for d, Rc in ((d0, None), (d1, [1.0, 10.0])):
        assert circle_peak(loop, d.L) < 2.0
        # constrained optimum is above the unconstrained one
        assert d.h2_bound >= h2_lyapunov(loop, unconstrained_L(loop), None, Rc)


@pytest.mark.parametrize("c, rel", [(3.0, 1e-4), (10.0, 1e-4), (0.2, 1e-3)])
def test_rc_scaling_scales_bound(loop, c, rel):
    """(13): T is linear in Rc, and (14) is invariant under (Y, Z, γ) → c (Y, Z, γ).

    The strictness δ of ``F ⪯ −δ I`` is absolute, so it is not scaled along: shrinking the
    weights (c < 1) makes δ relatively larger and the bound relatively more conservative
    (on the distillation loop, ~3e-4 at c = 0.2). Hence the looser tolerance for c < 1.
    """
    Rc = np.array([[1.5, 0.2], [0.2, 0.8]])
    d1 = nominal_design(loop, Rc=Rc)
    dc = nominal_design(loop, Rc=c * Rc)
    assert dc.h2_bound == pytest.approx(c * d1.h2_bound, rel=rel)


def test_nominal_infeasible_loop_raises():
    loop = infeasible_loop()
    # independent evidence of infeasibility: G does not depend on L and violates (11)
    rng = np.random.default_rng(0)
    w = np.linspace(0.5, 3.0, 200)
    p1 = circle_peak(loop, np.zeros((1, 1)), w)
    p2 = circle_peak(loop, rng.standard_normal((1, 1)) * 100, w)
    assert p1 == pytest.approx(p2, rel=1e-12) and p1 > 2.0
    with pytest.raises(LMIInfeasibleError, match=r"\(14\).*infeasible.*status '\w+'"):
        nominal_design(loop)


# ----------------------------------------------------------------------------- robust (22)

# α2/α1 growing; the default Gramian form weights γ_p², which is large on the distillation
# loop, so the sweep spans a wide range of α2/α1 to show a real trade-off.
ALPHAS = [(1.0, 1e-4), (1.0, 0.01), (1.0, 1.0), (0.01, 1.0)]


@pytest.fixture(scope="module")
def sweep(loop):
    return [robust_design(loop, alpha=a) for a in ALPHAS]


def test_robust_verified_and_gamma_below_allowable(loop, sweep):
    from aw.core.analysis import allowable_uncertainty

    for d, a in zip(sweep, ALPHAS, strict=True):
        assert d.verified and d.method == "robust (22)" and d.alpha == a
        assert d.gamma_certified is not None and d.gamma_certified > 0
        # the design's X is one feasible point of the analysis problem with L fixed
        assert d.gamma_certified <= allowable_uncertainty(loop, d.L).value * (1 + 1e-4)
        assert d.h2_bound >= h2_lyapunov(loop, d.L)
        # (22) contains the circle LMI as a principal submatrix (rows 1 and 3)
        assert circle_peak(loop, d.L) < 2.0


def test_robust_tradeoff_monotone(sweep):
    """Weighted-sum scalarisation: raising α2/α1 cannot raise γ_p nor lower γ_Δ."""
    g = [d.gamma_certified for d in sweep]
    h = [d.h2_bound for d in sweep]
    for k in range(len(sweep) - 1):
        assert g[k + 1] <= g[k] * (1 + 1e-6)
        assert h[k + 1] <= h[k] * (1 + 1e-6)
    # and the trade-off is real on these loops (not a flat line)
    assert g[0] > g[-1] * 1.01 and h[0] > h[-1] * 1.01


def test_robust_h2_not_below_nominal(loop, sweep):
    """Deleting rows/columns 2 and 4 of the robust LMI of (22) leaves the circle LMI of (14),
    so every point feasible for (22) is feasible for (14) (same δ): γ_p ≥ γ_nominal."""
    nom = nominal_design(loop)
    for d in sweep:
        assert d.certificate.strictness >= nom.certificate.strictness
        assert d.h2_bound >= nom.h2_bound * (1 - 1e-6)


def test_robust_infeasible_loop_raises():
    with pytest.raises(LMIInfeasibleError, match=r"\(22\)"):
        robust_design(infeasible_loop())


@pytest.mark.parametrize("alpha", [(-1.0, 1.0), (0.0, 0.0), (1.0,), "ab", (np.inf, 1.0)])
def test_robust_bad_alpha(alpha):
    with pytest.raises(AWInputError, match="alpha"):
        robust_design(random_loop(4), alpha=alpha)


# ----------------------------------------------------------------------------- solvers


def test_scs_selectable():
    loop = random_loop(4)
    ref = nominal_design(loop)
    d = nominal_design(loop, options=SolverOptions("scs"))
    assert d.verified and d.certificate.solver == "scs"
    assert d.h2_bound == pytest.approx(ref.h2_bound, rel=1e-2)
    assert d.h2_bound >= h2_lyapunov(loop, d.L)
    assert circle_peak(loop, d.L) < 2.0


def test_options_reach_the_certificate():
    """The strictness δ of ``SolverOptions`` is the one imposed and recorded; with room to
    spare (δ = 1e-5 on this loop) no escalation is needed, for either design."""
    loop = random_loop(4)
    opts = SolverOptions(strictness=1e-5, attempts=1)
    d = nominal_design(loop, options=opts, solve_by="sdp")
    assert d.verified and d.certificate.strictness == 1e-5
    assert d.certificate.solver == "clarabel"
    r = robust_design(loop, options=opts, solve_by="sdp")
    assert r.verified and r.certificate.strictness == 1e-5
    # the default is the solver's δ (and on this small loop the default route is the SDP)
    assert nominal_design(loop).certificate.strictness == SolverOptions().delta == 1e-6
    # the frequency route imposes δ on (K.2) and re-checks its constructed certificate at
    # the given δ, else at the constructed strictness 1e-8
    for design in (nominal_design, robust_design):
        assert design(loop, options=opts, solve_by="frequency").certificate.strictness == 1e-5
        assert design(loop, solve_by="frequency").certificate.strictness == \
            CONSTRUCTED_STRICTNESS


def test_paper_h2_form_agrees_with_gramian_form():
    """``h2_form="paper"`` (the H2 LMIs of (14) as printed) and the default Gramian form
    bound the same norm (book appendix, section app-h2): same optimum, both above
    ‖T_{zp,w1}‖₂ of their own L."""
    loop = random_loop(4)
    g = nominal_design(loop)
    p = nominal_design(loop, h2_form="paper")
    assert p.verified and g.verified
    assert p.h2_bound == pytest.approx(g.h2_bound, rel=1e-3)
    assert p.h2_bound >= h2_lyapunov(loop, p.L)
    names = [c.name for c in p.certificate.checks]
    assert "H2 Gramian LMI of (14)" in names and "H2 input LMI of (14)" in names
    with pytest.raises(AWInputError, match="h2_form"):
        nominal_design(loop, h2_form="kalman")
    # also where no SDP would be solved: an unknown form is refused, not answered with ∞
    from aw.core.analysis import h2_bound
    with pytest.raises(AWInputError, match="h2_form"):
        h2_bound(loop, g.L, h2_form="kalman", solve=False)


def test_bad_weight_rejected_before_solving():
    with pytest.raises(AWInputError, match="Rc"):
        nominal_design(random_loop(4), Rc=[1.0, -1.0])
