"""Tests of the direct feedthrough L̃ as a parameter of the core: the loop
``AWLoop.lure(L, L_tilde)``, the well-posedness of its algebraic loop (aw.core.wellposed),
the conditions with the D-terms against their frequency-domain twins, the analyses with
``L_tilde`` and the joint designs (L, L̃) (``feedthrough=`` of the designs).

Independent references: the closed form of the scalar algebraic loop; a brute-force count
of the solutions of ``u + L̃ dz(u) = ū`` over every saturation pattern; the closed loop
with a static actuator gain assembled directly from the controller equations; the KYP
twins (no solver); ``aw.core.synthesis`` for L̃ = 0; and the algebra of the re-parametrisation
``(L, D) ~ (L (I + D)⁻¹, 0)`` for a diagonal D.
"""

from __future__ import annotations

import itertools

import control
import numpy as np
import pytest

from aw.core.analysis import allowable_uncertainty, analyse, h2_bound, sector_margin
from aw.core.frequency import allowable_uncertainty_frequency, sector_margin_frequency
from aw.core.lmi import conditions as lmis
from aw.core.loop import mismatch_system
from aw.core.synthesis import h2_floor, nominal_design, robust_design
from aw.core.wellposed import check_well_posed, well_posedness
from aw.errors import AWInputError, DimensionError, NonFiniteError
from aw.examples import servo_loop

pytestmark = pytest.mark.pins  # figures at tolerances a BLAS kernel could break


@pytest.fixture(scope="module")
def loop():
    return servo_loop()


@pytest.fixture(scope="module")
def nominal(loop):
    return nominal_design(loop)


# ------------------------------------------------------------------ well-posedness


def solutions(F: np.ndarray, ubar: np.ndarray, lo: float = -1.0, hi: float = 1.0) -> int:
    """How many u solve ``u + F dz(u) = ū`` (dead-zone of [lo, hi]): every pattern of
    free / upper / lower channels gives a linear equation; count the consistent ones."""
    m = F.shape[0]
    count = 0
    for pat in itertools.product((0, 1, -1), repeat=m):
        s = np.array(pat)
        D = np.diag((s != 0).astype(float))
        lim = np.where(s > 0, hi, np.where(s < 0, lo, 0.0))
        M = np.eye(m) + F @ D
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        u = np.linalg.solve(M, ubar + F @ D @ lim)
        ok = np.where(s == 0, (u >= lo) & (u <= hi), np.where(s > 0, u >= hi, u <= lo))
        count += bool(ok.all())
    return count


@pytest.mark.parametrize("l, ok", [(0.0, True), (-0.5, True), (3.0, True), (-1.0, False),
                                   (-1.0 + 1e-10, False), (-2.0, False)])
def test_scalar_well_posedness_is_l_above_minus_one(l, ok):
    # closed form: u + l dz(u) = ū has slope 1 + l outside the limits
    assert well_posedness([[l]]).well_posed is ok
    if ok:
        assert check_well_posed([[l]], 1)[0, 0] == l
    else:
        with pytest.raises(AWInputError, match="P-matrix"):
            check_well_posed([[l]], 1)


def test_p_matrix_gives_one_solution_and_its_failure_does_not():
    rng = np.random.default_rng(3)
    # a P-matrix I + F that is not positive definite in the symmetric sense
    F_p = np.array([[0.0, 3.0], [0.0, 0.0]])
    wp = well_posedness(F_p)
    assert wp.well_posed and wp.symmetric_margin < 0
    # I + F with positive diagonal but det(I + F) = 1 − 4 < 0
    F_bad = np.array([[0.0, 2.0], [2.0, 0.0]])
    assert not well_posedness(F_bad).well_posed and well_posedness(F_bad).worst == (0, 1)
    counts_p = {solutions(F_p, u) for u in 4 * rng.standard_normal((300, 2))}
    counts_bad = {solutions(F_bad, u) for u in 4 * rng.standard_normal((300, 2))}
    assert counts_p == {1}
    assert counts_bad - {1}  # some ū with no or several solutions


def test_well_posedness_errors_name_the_problem():
    with pytest.raises(AWInputError, match="channel\\(s\\) 1, 2"):
        check_well_posed([[0.0, 2.0], [2.0, 0.0]], 2)
    with pytest.raises(DimensionError, match="L_tilde"):
        check_well_posed([[0.0, 1.0]], 2)
    with pytest.raises(NonFiniteError, match="L_tilde"):
        check_well_posed([[np.nan, 0.0], [0.0, 0.0]], 2)
    # nearly singular principal submatrix: refused although its determinant is positive
    with pytest.raises(AWInputError, match="inverse norm"):
        check_well_posed([[-1.0 + 1e-11, 0.0], [0.0, 0.0]], 2)


# ------------------------------------------------------------------ the loop


def h2n(loop, L, F=None, deficit=False, Qc=None, Rc=None):
    return float(control.norm(mismatch_system(loop, L, Qc, Rc, L_tilde=F, deficit=deficit),
                              p=2))


def test_zero_feedthrough_is_todays_loop(loop, nominal):
    a = loop.lure(nominal.L, np.zeros((2, 2)))
    b = loop.lure(nominal.L)
    for k in ("A", "B1", "B2", "C1", "C2", "D21", "D22", "Cz"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert not np.any(a.D11) and not np.any(a.D12) and not b.has_feedthrough


def test_lure_loop_with_static_actuator_gain_matches_direct_assembly(loop, nominal):
    # actuator gain (1 + δ) I, no saturation: u_c = ū + L̃ (δ u_c), u_p = (1 + δ) u_c
    F = np.array([[0.1, -0.4], [0.3, 0.2]])
    L, d, m = nominal.L, 0.3, 2
    lp = loop.lure(L, F)
    W = d * np.linalg.inv(np.eye(m) - d * lp.D11)  # w1 = W C1 x
    A_lure = lp.A + lp.B1 @ W @ lp.C1
    S = np.linalg.inv(np.eye(m) - d * F)  # u_c = S ū, ū = Cc xc − Dc Cp xp
    Ubar = np.hstack([-loop.Dc @ loop.Cp, loop.Cc])
    Uc = S @ Ubar
    Up = (1 + d) * Uc
    A_dir = np.vstack([np.hstack([loop.Ap, np.zeros((4, 6))]) + loop.Bp @ Up,
                       np.hstack([-loop.Bc @ loop.Cp, loop.Ac]) + L @ (Up - Uc)])
    assert np.allclose(A_lure, A_dir, atol=1e-12)


# ------------------------------------------------------------------ conditions and twins


def test_robust_lmi_with_zero_feedthrough_is_the_papers(loop, nominal):
    X = np.eye(loop.n)
    assert np.array_equal(lmis.robust_lmi(loop.lure(nominal.L, np.zeros((2, 2))), X, 0.7,
                                          np.block),
                          lmis.robust_lmi(loop.lure(nominal.L), X, 0.7, np.block))


def test_robust_lmi_direct_terms_are_the_schur_complement_of_the_norm_bound(loop, nominal):
    # the last block column [X C1ᵀ; S D11ᵀ; V D12ᵀ] against the P-form written out: with
    # X = I, S, V diagonal, the Schur complement of −γ_Δ S adds X C1ᵀ (γ_Δ S)⁻¹ C1 X etc.
    F = np.array([[0.1, -0.4], [0.3, 0.2]])
    lp = loop.lure(nominal.L, F)
    S, gd, t = np.diag([0.7, 1.3]), 0.8, 1.7
    M = lmis.robust_lmi(lp, np.eye(loop.n), gd, np.block, S=S, t=t)
    n, m = loop.n, 2
    col = M[: n + 2 * m, n + 2 * m:]
    expect = t * np.vstack([lp.C1.T, S @ lp.D11.T, lp.D12.T])
    assert np.allclose(col, expect, atol=1e-14)
    assert np.allclose(M[n + 2 * m:, n + 2 * m:], -(t * t) * gd * S)


@pytest.mark.parametrize("F", [np.array([[0.0, 0.5], [-0.3, 0.2]]),
                               np.array([[0.4, -0.2], [0.1, -0.3]])])
def test_circle_condition_with_d_term_matches_frequency_twin(loop, nominal, F):
    # κ* by the LMI with the D-term K D22 + D22ᵀ K against sup_ω λmax(G + G*) with
    # G = C (sI − A)⁻¹ B2 + D22
    k_lmi = sector_margin(loop, nominal.L, L_tilde=F)
    k_freq = sector_margin_frequency(loop.lure(nominal.L, F)).value
    assert k_lmi.verified
    assert k_lmi.value == pytest.approx(k_freq, rel=1e-4)


def test_robust_condition_with_feedthrough_matches_frequency_twin(loop):
    d = robust_design(loop, feedthrough="full")
    g = allowable_uncertainty(loop, d.L, L_tilde=d.L_tilde)
    g_freq = allowable_uncertainty_frequency(loop.lure(d.L, d.L_tilde)).value
    assert g.verified and g.value > 0.5
    assert g.value == pytest.approx(g_freq, rel=1e-4)
    # the design's own certificate is at least what the analysis finds with its gains fixed
    assert d.gamma_certified <= g.value * (1 + 1e-4)


def test_h2_bound_with_feedthrough_is_the_h2_norm(loop, nominal):
    F = np.array([[0.0, 0.5], [-0.3, 0.2]])
    b = h2_bound(loop, nominal.L, L_tilde=F)
    n = h2n(loop, nominal.L, F)
    assert b.verified and n <= b.value <= n * (1 + 1e-3)


# ------------------------------------------------------------------ designs


def test_zero_feedthrough_design_equals_nominal_and_robust_design(loop, nominal):
    d0 = nominal_design(loop, feedthrough="zero")
    assert np.abs(d0.L - nominal.L).max() < 1e-6
    assert d0.h2_bound == pytest.approx(nominal.h2_bound, rel=1e-6)
    assert not np.any(d0.L_tilde) and d0.well_posedness.well_posed
    r = robust_design(loop, alpha=(1.0, 0.1))
    r0 = robust_design(loop, alpha=(1.0, 0.1), feedthrough="zero")
    assert np.abs(r0.L - r.L).max() < 1e-6
    assert r0.gamma_certified == pytest.approx(r.gamma_certified, rel=1e-6)


def test_offdiagonal_design_is_certified_and_no_worse_on_its_own_index(loop, nominal):
    d = nominal_design(loop, feedthrough="offdiagonal")
    assert d.verified and np.all(np.diag(d.L_tilde) == 0) and np.any(d.L_tilde)
    # a larger feasible set: the bound of (14) can only go down
    assert d.h2_bound <= nominal.h2_bound * (1 + 1e-6)
    # the circle criterion, checked without a solver
    assert sector_margin_frequency(loop.lure(d.L, d.L_tilde)).value > 1 - 1e-4


def test_diagonal_feedthrough_only_reparametrises_L(loop, nominal):
    # (L (I + D), D) is the loop of (L, 0): the deficit-driven index is unchanged while the
    # index of (14) on w = dz(u_c) is scaled by I + D
    D = np.diag([-0.6, 0.5])
    L2 = nominal.L @ (np.eye(2) + D)
    h_nom = h2n(loop, nominal.L)
    assert h2n(loop, L2, D, deficit=True) == pytest.approx(h_nom, rel=1e-9)
    assert h2n(loop, L2, D) != pytest.approx(h_nom, rel=1e-2)
    # so the literal joint design (14) drives L̃ to −I and its bound towards 0, below the
    # floor that no loop's deficit-driven index can go under: not a figure of the loop
    full = nominal_design(loop, feedthrough="full")
    floor = h2_floor(loop)
    assert np.all(np.diag(full.L_tilde) < -0.9)
    assert full.h2_bound < 0.05 * floor <= h2n(loop, full.L, full.L_tilde, deficit=True)


def test_h2_floor_bounds_every_pair(loop, nominal):
    floor = h2_floor(loop)
    assert floor <= nominal.h2_bound
    off = nominal_design(loop, feedthrough="offdiagonal")
    for L, F in ((nominal.L, None), (off.L, off.L_tilde)):
        assert h2n(loop, L, F, deficit=True) >= floor * (1 - 1e-6)


def test_design_and_analysis_errors(loop, nominal):
    with pytest.raises(AWInputError, match="feedthrough must be one of"):
        nominal_design(loop, feedthrough="upper")
    with pytest.raises(AWInputError, match="alpha"):
        robust_design(loop, alpha=(-1.0, 1.0), feedthrough="full")
    for f in (analyse, sector_margin, allowable_uncertainty, h2_bound):
        with pytest.raises(AWInputError, match="P-matrix"):
            f(loop, nominal.L, L_tilde=[[0.0, 2.0], [2.0, 0.0]])
    with pytest.raises(AWInputError, match="relaxed multiplier"):
        allowable_uncertainty(loop, nominal.L, L_tilde=np.eye(2) * 0.1, multiplier="relaxed")


def test_analysis_with_zero_feedthrough_matches_todays_analysis(loop, nominal):
    a = analyse(loop, nominal.L)
    b = analyse(loop, nominal.L, L_tilde=np.zeros((2, 2)))
    assert b.verified and b.well_posedness.well_posed and b.L_tilde is not None
    assert a.L_tilde is None and "L_tilde" not in a.as_dict() and "L_tilde" in b.as_dict()
    assert b.sector_margin.value == pytest.approx(a.sector_margin.value, rel=1e-4)
    assert b.sector_margin_frequency == pytest.approx(a.sector_margin_frequency, rel=1e-9)
    assert b.gamma_margin_frequency == pytest.approx(a.gamma_margin_frequency, abs=1e-9)
    assert b.h2_norm == pytest.approx(a.h2_norm, rel=1e-9)
    assert b.deficit_h2_norm == pytest.approx(a.h2_norm, rel=1e-9)


def test_analysis_with_feedthrough_agrees_with_every_twin(loop):
    # the pair of the joint design (14): κ*, γ and the H2 bound each within the agreement
    # tolerance of its twin (the near-twin strategy of the core analysis)
    d = nominal_design(loop, feedthrough="full")
    a = analyse(loop, d.L, L_tilde=d.L_tilde)
    assert a.verified and a.agrees
    assert a.gamma_margin.value == pytest.approx(a.gamma_margin_frequency, rel=1e-3)
    assert a.h2_bound.value == pytest.approx(a.h2_norm, rel=1e-3)


def test_weighted_loop_with_feedthrough_routes_the_direct_terms_through_the_weight(loop,
                                                                                  nominal):
    # z1 = C1 x + D11 w1 + D12 w2 filtered by W(s) = 1/(s + 2): the weight's state is driven
    # by the direct terms too, and its frequency response is W(jω) (C1 (jω − A)⁻¹ [B1, B2]
    # + [D11, D12])
    F = np.array([[0.1, -0.4], [0.3, 0.2]])
    lp = loop.lure(nominal.L, F)
    W = control.ss(-2.0 * np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2)))
    lw = lp.with_weight(W)
    from aw.core.frequency import frequency_response

    w = np.array([0.3, 3.0])
    Gz = frequency_response(lp.A, np.hstack([lp.B1, lp.B2]), lp.C1, w) + np.hstack(
        [lp.D11, lp.D12])
    Gw = frequency_response(lw.A, np.hstack([lw.B1, lw.B2]), lw.C1, w) + np.hstack(
        [lw.D11, lw.D12])
    for k, om in enumerate(w):
        assert np.allclose(Gw[k], Gz[k] / (1j * om + 2.0), atol=1e-12)
