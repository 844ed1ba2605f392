"""Tests of the solver-free certificates of ``aw.core.lmi.riccati`` and ``LMIProblem.construct``.

Independent references: closed forms (the H∞ norm of a first-order lag, 1/a for
``1/(s + a)``; the circle margin of the same lag), and the exact KYP twins of
``aw.core.frequency``, which never call the Riccati code. A constructed certificate passes only
the problem's own numpy re-check, so it can never certify a value the KYP lemma excludes:
the tests show it stops at the twin from below.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from loops import random_loop

from aw.core.analysis import lure_circle_certificate, lure_robust_certificate
from aw.core.frequency import allowable_uncertainty_frequency, sector_margin_frequency
from aw.core.lmi import LMIProblem, SolverOptions
from aw.core.lmi import conditions as lmis
from aw.core.lmi.options import CONSTRUCTED_STRICTNESS
from aw.core.lmi.riccati import dual_kyp_form, riccati_solution
from aw.core.loop import LureLoop, mismatch_system
from aw.core.synthesis import nominal_design, robust_design
from aw.examples import servo_loop

pytestmark = pytest.mark.pins  # figures at tolerances a BLAS kernel could break


def _bounded_real(a: float, h: float) -> LMIProblem:
    """‖1/(s + a)‖∞ < h by the bounded-real lemma in X-form (``small_gain_lmi`` with
    γ_Δ = h², the small-gain bound 1/γ = h)."""
    lp = LureLoop(A=np.array([[-a]]), B1=np.array([[1.0]]), B2=np.zeros((1, 1)),
                  C1=np.array([[1.0]]), C2=np.zeros((1, 1)), D21=np.zeros((1, 1)),
                  D22=np.zeros((1, 1)), Cz=np.zeros((1, 1)), sector=np.eye(1))
    prob = LMIProblem("bounded real")
    prob.symmetric("X", 1)
    prob.add("BRL", lambda v, o: lmis.small_gain_lmi(lp, v.X, h**2, o.bmat))
    prob.add("X > 0", lambda v, o: v.X, ">0", strict=False)
    return prob


def test_form_recovers_the_data():
    rng = np.random.default_rng(3)
    n, k = 5, 3
    A, B, C = rng.standard_normal((n, n)), rng.standard_normal((n, k)), \
        rng.standard_normal((k, n))
    R = -np.eye(k) - 0.1 * np.ones((k, k))

    def builder(X):
        off = B + X @ C.T
        return np.block([[A @ X + X @ A.T, off], [off.T, R]])

    form = dual_kyp_form(builder, n)
    assert form is not None
    for got, want in ((form.A, A), (form.B, B), (form.C, C), (form.R, R)):
        assert np.allclose(got, want, atol=1e-13)


def test_form_reads_a_constant_11_block_and_constructs_with_it():
    """A constant (1, 1) block Q (an analysis' performance term, Q ⪰ 0) is read as Q, and
    the Riccati equation with q = Q + εI gives F(X) ⪯ −εI (checked on the builder itself)."""
    rng = np.random.default_rng(5)
    n = 4
    A = -2.0 * np.eye(n) + 0.3 * rng.standard_normal((n, n))
    B, C = 0.3 * rng.standard_normal((n, 2)), rng.standard_normal((2, n))
    M = 0.5 * rng.standard_normal((1, n))
    Q = M.T @ M

    def builder(X):
        off = B + X @ C.T
        return np.block([[A @ X + X @ A.T + Q, off], [off.T, -np.eye(2)]])

    form = dual_kyp_form(builder, n)
    assert form is not None and np.allclose(form.Q, Q, atol=1e-13)
    X = riccati_solution(form, lambda X: np.linalg.eigvalsh(builder(X)).max() < -1e-9,
                         floor=1e-8)
    assert X is not None and np.linalg.eigvalsh(builder(X)).max() < -1e-9


@pytest.mark.parametrize("bad", ["X in R", "quadratic"])
def test_form_refuses_other_shapes(bad):
    rng = np.random.default_rng(4)
    n = 3
    A, B = rng.standard_normal((n, n)), rng.standard_normal((n, 1))

    def builder(X):
        d11 = A @ X + X @ A.T
        r = -np.eye(1)
        if bad == "X in R":
            r = r + X[:1, :1]
        else:
            d11 = d11 + X @ X
        return np.block([[d11, B], [B.T, r]])

    assert dual_kyp_form(builder, n) is None


@pytest.mark.parametrize("a", [0.5, 1.0, 20.0])
def test_bounded_real_stops_at_the_closed_form(a):
    # ‖1/(s + a)‖∞ = 1/a (at ω = 0)
    above = _bounded_real(a, 1.0 / a * (1 + 1e-3)).construct()
    assert above is not None and above.verified
    assert above.certificate.solver == "riccati"
    assert above.certificate.status == "constructed"
    assert _bounded_real(a, 1.0 / a * (1 - 1e-3)).construct() is None


def test_not_applicable_returns_none():
    prob = _bounded_real(1.0, 2.0)
    prob.minimise(lambda v: v.X[0, 0])
    assert prob.construct() is None
    two = LMIProblem("two variables")
    two.symmetric("X", 1)
    two.symmetric("Y", 1)
    two.add("F", lambda v, o: o.bmat([[-v.X - v.Y]]))
    assert two.construct() is None


def test_solution_fails_when_accept_never_does():
    form = dual_kyp_form(lambda X: np.block([[-2 * X, np.ones((1, 1))],
                                             [np.ones((1, 1)), -np.eye(1)]]), 1)
    assert form is not None
    seen = []

    def reject(X):
        seen.append(X)
        return False

    assert riccati_solution(form, reject, floor=1e-7) is None
    assert seen  # candidates were offered, and each rejected


@pytest.mark.parametrize("seed, design", [(4, "nominal"), (4, "robust"), (7, "nominal"),
                                          (11, "nominal")])
def test_circle_and_robust_certificates_stop_at_the_twin(seed, design):
    loop = random_loop(seed)
    L = (nominal_design if design == "nominal" else robust_design)(loop).L
    lp = loop.balanced.loop.lure(loop.gain(L))
    kf = sector_margin_frequency(lp).value
    gf = allowable_uncertainty_frequency(lp).value
    assert np.isfinite(kf)
    assert gf > 0 or seed != 4  # (the nominal designs of seeds 7 and 11 certify no γ > 0)
    if np.isfinite(kf):
        below = lure_circle_certificate(lp, t=1.0 / (kf * (1 - 1e-4)))
        assert below is not None and below.verified and below.solver == "riccati"
        prob_above = LMIProblem("circle above the twin")
        prob_above.symmetric("X", lp.n)
        prob_above.add("circle", lambda v, o: lmis.circle_lmi(lp, v.X, o.bmat,
                                                              1.0 / (kf * (1 + 1e-3))))
        assert prob_above.construct() is None
    if gf > 0:
        below = lure_robust_certificate(lp, gf * (1 - 1e-4), name="robust")
        assert below is not None and below.verified and below.solver == "riccati"
        prob_above = LMIProblem("robust above the twin")
        prob_above.symmetric("X", lp.n)
        prob_above.add("robust", lambda v, o: lmis.robust_lmi(lp, v.X, 1.0 / (gf * 1.001)**2,
                                                              o.bmat))
        assert prob_above.construct() is None


def test_constructed_certificate_is_the_problems_recheck():
    # the constructed X passes exactly the checks the SDP's X would face: same names, same
    # strictness, and a margin of δ/10 on the LMI
    loop = random_loop(4)
    lp = loop.balanced.loop.lure(loop.gain(nominal_design(loop).L))
    gf = allowable_uncertainty_frequency(lp).value
    opts = SolverOptions(strictness=1e-5)
    cert = lure_robust_certificate(lp, gf * 0.99, name="robust", options=opts)
    assert cert is not None and cert.solver == "riccati"
    assert cert.strictness == 1e-5
    names = [c.name for c in cert.checks]
    assert names[0].startswith("robust LMI of (22)") and names[1] == "X > 0"
    assert cert.checks[0].margin >= 1e-6 and cert.checks[0].value < -1e-6


def test_scs_options_construct_at_the_constructed_strictness():
    # SCS's δ = 1e-4 allows for a first-order solver's inaccuracy; a constructed X needs
    # none, so it is re-checked at 1e-8 — which is what lets it certify 5e-4 below the twin
    loop = random_loop(4)
    lp = loop.balanced.loop.lure(loop.gain(robust_design(loop).L))
    gf = allowable_uncertainty_frequency(lp).value
    cert = lure_robust_certificate(lp, gf * (1 - 5e-4), name="robust",
                                   options=SolverOptions("scs"))
    assert cert is not None and cert.solver == "riccati"
    assert cert.strictness == CONSTRUCTED_STRICTNESS == 1e-8
    assert SolverOptions("scs", strictness=1e-5).constructed_delta == 1e-5


def test_design_bound_is_tightened_by_the_constructed_gramian():
    # the design's own Gramian carries the solver's slack; the least Gramian of its gain,
    # re-checked at δ = 1e-8, bounds the exact H2 norm (control.norm) to within 1e-5
    loop = servo_loop()
    d = nominal_design(loop, solve_by="sdp")
    norm = float(control.norm(mismatch_system(loop, d.L), p=2))
    assert norm <= d.h2_bound <= norm * (1 + 1e-5)
    assert d.h2_certificate is not None and d.h2_certificate.solver == "riccati"
    assert d.verified
    # the frequency route's solution has no Gramian: its bound is the least Gramian's
    f = nominal_design(loop, solve_by="frequency")
    norm = float(control.norm(mismatch_system(loop, f.L), p=2))
    assert norm <= f.h2_bound <= norm * (1 + 1e-5)
    assert f.certificate.solver == "kyp" and f.verified
    assert f.h2_certificate is not None and f.h2_certificate.solver == "riccati"
