"""Tests of aw.core.lmi: solver settings (``SolverOptions``), the problem abstraction
(``LMIProblem``: solve, numpy re-check, ×10 strictness escalation, certificate), the
certificates, and the conditions of ``aw.core.lmi.conditions`` on a general Lur'e loop.

Independent references: scipy's Lyapunov solver and a closed-form circle margin for the
known-answer problems; for the general Lur'e loop (C1 ≠ C2, D21 ≠ I, D22 ≠ 0) the
solver-free KYP twins of ``aw.core.frequency`` (book appendix, section app-kyp), which are
derived separately from the multiplier (20) (book appendix, section app-multiplier), so
the general-form derivations in aw/core/lmi/conditions.py and aw/core/frequency.py are checked
against each other.
"""

from __future__ import annotations

from dataclasses import replace

import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg
import scipy.sparse
from loops import random_loop

from aw.core.analysis import (
    allowable_uncertainty,
    circle_certificate,
    lure_allowable_uncertainty,
    lure_circle_certificate,
)
from aw.core.frequency import allowable_uncertainty_frequency, sector_margin_frequency
from aw.core.lmi import DEFAULT_STRICTNESS, Certificate, LMICheck, LMIProblem, SolverOptions
from aw.core.lmi import conditions as lmis
from aw.core.lmi.certificate import check_matrix, check_scalar
from aw.core.loop import LureLoop
from aw.core.synthesis import nominal_design, robust_design
from aw.errors import (
    AWInputError,
    CertificateError,
    LMIInfeasibleError,
    NumericalTroubleError,
)

# ----------------------------------------------------------------------------- SolverOptions


def test_solver_options_defaults():
    opts = SolverOptions()
    assert (opts.solver, opts.strictness, opts.attempts) == ("clarabel", None, 3)
    assert opts.delta == 1e-6
    assert SolverOptions("scs").delta == 1e-4
    assert DEFAULT_STRICTNESS == {"clarabel": 1e-6, "scs": 1e-4}
    # an explicit δ overrides the solver's; names are case-insensitive
    assert SolverOptions("scs", strictness=3e-5).delta == 3e-5
    assert SolverOptions("SCS").solver == "scs"
    assert SolverOptions(attempts=1).attempts == 1


@pytest.mark.parametrize("name", ["mosek", "", "clarabel2"])
def test_unknown_solver(name):
    with pytest.raises(AWInputError, match="unknown solver"):
        SolverOptions(name)


@pytest.mark.parametrize("strictness", [0.0, -1e-6, float("inf"), float("nan"), "small"])
def test_bad_strictness(strictness):
    with pytest.raises(AWInputError, match="strictness"):
        SolverOptions(strictness=strictness)


@pytest.mark.parametrize("attempts", [0, -1, 1.5, "3"])
def test_bad_attempts(attempts):
    with pytest.raises(AWInputError, match="attempts"):
        SolverOptions(attempts=attempts)


# ----------------------------------------------------------------------------- certificates


def test_certificate_failure_names_lmi():
    ok = LMICheck("X > 0", ">0", 1.0, 1e-7)
    bad = LMICheck("circle LMI of (14)", "<0", 0.25, 1e-7)
    cert = Certificate("toy problem", "clarabel", "optimal", 0.0, 1e-6, (ok, bad))
    assert not cert.verified and cert.worst is bad
    with pytest.raises(CertificateError, match=r"toy problem.*'optimal'.*circle LMI of \(14\)"):
        cert.require()
    assert Certificate("toy", "clarabel", "optimal", 0.0, 1e-6, (ok,)).require().verified
    # a value inside the margin does not pass; NaN never passes; no checks is not a proof
    assert not LMICheck("F", "<0", -1e-8, 1e-7).passed
    assert not LMICheck("F", "<0", float("nan"), 1e-7).passed
    assert not Certificate("toy", "clarabel", "optimal", 0.0, 1e-6, ()).verified
    d = cert.as_dict()
    assert d["verified"] is False and [c["name"] for c in d["checks"]] == [
        "X > 0", "circle LMI of (14)"]


def test_check_margins():
    """Margin ``max(δ/10, 100 · n · eps · ‖F‖₂)``: δ/10 for moderate F, the rounding level
    for a large one; scalars δ/10; NaN entries never pass."""
    c = check_matrix("F", -np.eye(2), "<0", 1e-6)
    assert c.value == pytest.approx(-1.0) and c.margin == pytest.approx(1e-7) and c.passed
    big = check_matrix("F", -1e12 * np.eye(2), "<0", 1e-6)
    assert big.margin == pytest.approx(100 * 2 * np.finfo(float).eps * 1e12)
    # the symmetric part is checked: a skew part does not count
    skew = check_matrix("F", np.array([[-1.0, 5.0], [-5.0, -1.0]]), "<0", 1e-6)
    assert skew.value == pytest.approx(-1.0)
    pos = check_matrix("X", np.diag([3.0, 2e-8]), ">0", 1e-6)
    assert pos.value == pytest.approx(2e-8) and not pos.passed     # inside the margin
    assert check_matrix("X", np.diag([3.0, 2e-8]), ">0", 0.0).passed  # rounding only
    assert not check_matrix("F", np.array([[np.inf]]), "<0", 1e-6).passed
    s = check_scalar("g", 2e-7, ">0", 1e-6)
    assert s.margin == pytest.approx(1e-7) and s.passed
    assert not check_scalar("g", float("nan"), ">0", 1e-6).passed


def test_check_matrix_nan_never_passes():
    assert not check_matrix("F", np.array([[np.nan]]), "<0", 1e-6).passed
    # through a problem: a NaN at the re-check is a failed certificate, not a crash
    p = LMIProblem("nan")
    p.symmetric("X", 1)
    p.add("X > 0", lambda v, o: v.X if o.backend == "cvxpy" else np.full((1, 1), np.nan), ">0")
    with pytest.raises(CertificateError):
        p.solve()


# ----------------------------------------------------------------------------- LMIProblem

A2 = np.array([[-1.0, 2.0], [-0.5, -3.0]])  # stable, non-normal
Q2 = np.array([[2.0, 0.5], [0.5, 1.0]])


def lyapunov_problem(builder=None, name="Lyapunov 2x2") -> LMIProblem:
    """min trace P s.t. AᵀP + PA + Q ≺ 0 (imposed ⪯ −δI) and P ≻ 0 (re-checked only).

    Any feasible P satisfies AᵀP + PA ⪯ −(Q + δI), so P ⪰ P* = lyap(Q + δI) (A Hurwitz):
    the optimum is P* with AᵀP* + P*A + Q = −δI."""
    prob = LMIProblem(name)
    prob.symmetric("P", 2)
    prob.add("A'P + PA + Q < 0", builder or (lambda v, o: A2.T @ v.P + v.P @ A2 + Q2))
    prob.add("P > 0", lambda v, o: v.P, ">0", imposed=False)
    prob.minimise(lambda v: cp.trace(v.P))
    return prob


def lyap_reference(delta: float) -> np.ndarray:
    return scipy.linalg.solve_continuous_lyapunov(A2.T, -(Q2 + delta * np.eye(2)))


def test_lyapunov_known_answer():
    sol = lyapunov_problem().solve()
    cert = sol.certificate
    assert sol.verified and cert.verified and cert.status.startswith("optimal")
    assert cert.strictness == 1e-6 and cert.solver == "clarabel"
    assert cert.problem == "Lyapunov 2x2"
    np.testing.assert_allclose(sol.values.P, lyap_reference(1e-6), rtol=1e-6, atol=1e-9)
    # the LMI sits on its margin −δ I at the optimum (every eigenvalue, P* being minimal)
    F = A2.T @ sol.values.P + sol.values.P @ A2 + Q2
    np.testing.assert_allclose(np.linalg.eigvalsh(F), [-1e-6, -1e-6], rtol=1e-2)
    assert cert.checks[0].value == pytest.approx(-1e-6, rel=1e-2)
    assert isinstance(sol.values.P, np.ndarray)


def test_lyapunov_known_answer_scs():
    sol = lyapunov_problem().solve(SolverOptions("scs"))
    assert sol.verified and sol.certificate.solver == "scs"
    assert sol.certificate.strictness == 1e-4
    np.testing.assert_allclose(sol.values.P, lyap_reference(1e-4), rtol=1e-4, atol=1e-6)


def test_scalar_circle_margin_known_answer():
    """ẋ = −a x + w2, v = x: G(s) = 1/(s + a), sup λmax(G + G*) = 2/a at ω = 0, so the
    largest sector is κ* = a. In X-form (t = 1/κ) the LMI
    ``[[−2aX, 1 + X], [*, −2t]] ≺ 0`` needs ``4aXt > (1 + X)²``, smallest at X = 1, t = 1/a."""
    a = 0.4
    one = np.ones((1, 1))
    lp = LureLoop(A=-a * one, B1=np.zeros((1, 1)), B2=one, C1=np.zeros((1, 1)), C2=one,
                  D21=np.zeros((1, 1)), D22=np.zeros((1, 1)), sector=one, Cz=one)
    prob = LMIProblem("scalar circle test")
    prob.symmetric("X", 1)
    prob.scalar("t")
    prob.add("circle", lambda v, o: lmis.circle_lmi(lp, v.X, o.bmat, v.t))
    prob.add("X > 0", lambda v, o: v.X, ">0", imposed=False, strict=False)
    prob.bound(lambda v, d: [v.t >= d])
    prob.minimise(lambda v: v.t)
    sol = prob.solve()
    assert sol.verified
    assert 1.0 / float(sol.values.t) == pytest.approx(a, rel=1e-4)
    assert float(sol.values.X[0, 0]) == pytest.approx(1.0, rel=1e-2)
    assert sector_margin_frequency(lp).value == pytest.approx(a, rel=1e-9)
    # t = 1 (κ = 1 > a) is infeasible, t = 3 (κ = 1/3 < a) feasible
    assert lure_circle_certificate(lp) is None
    assert lure_circle_certificate(lp, t=3.0).verified


@pytest.mark.parametrize("solver", ["clarabel", "scs"])
def test_infeasible_problem_raises(solver):
    calls = []
    prob = LMIProblem("toy SDP")
    prob.symmetric("X", 2)

    def x_pos(v, o):
        calls.append(o.backend)
        return v.X - np.eye(2)

    prob.add("X > I", x_pos, ">0")
    prob.add("X < 0", lambda v, o: v.X, "<0")
    with pytest.raises(LMIInfeasibleError, match=r"toy SDP: infeasible.*status 'infeasible"
                       ) as info:
        prob.solve(SolverOptions(solver))
    assert not isinstance(info.value, CertificateError)
    # only a failed re-check escalates: an infeasible problem is solved once
    assert calls == ["cvxpy"]


def perturbed_builder(delta0: float, fail_until: int):
    """The Lyapunov LMI, with +5δ I added to its numpy evaluation for the first
    ``fail_until`` re-checks (counted in the closure; the k-th re-check is at
    δ = 10^(k−1) δ₀): at the optimum F = −δ I, so a perturbed re-check sees ≈ +4δ and
    fails, while the next level, unperturbed, passes."""
    calls = {"cvxpy": 0, "numpy": 0}

    def builder(v, o):
        calls[o.backend] += 1
        F = A2.T @ v.P + v.P @ A2 + Q2
        k = calls["numpy"]
        if o.backend == "numpy" and k <= fail_until:
            F = F + 5.0 * delta0 * 10.0 ** (k - 1) * np.eye(2)
        return F

    return builder, calls


def test_escalation_records_the_strictness_used():
    builder, calls = perturbed_builder(1e-6, fail_until=1)
    sol = lyapunov_problem(builder).solve()
    assert sol.verified
    assert sol.certificate.strictness == pytest.approx(1e-5)   # δ, then 10δ
    assert calls == {"cvxpy": 2, "numpy": 2}                   # solved and re-checked twice
    # the solution is the one at 10δ
    np.testing.assert_allclose(sol.values.P, lyap_reference(1e-5), rtol=1e-6, atol=1e-9)


def test_escalation_up_to_attempts():
    builder, calls = perturbed_builder(1e-6, fail_until=2)
    sol = lyapunov_problem(builder).solve(SolverOptions(attempts=3))
    assert sol.certificate.strictness == pytest.approx(1e-4) and calls["numpy"] == 3
    # a re-check failing at every level raises after `attempts` solves, naming the LMI
    builder, calls = perturbed_builder(1e-6, fail_until=10)
    with pytest.raises(CertificateError, match=r"Lyapunov 2x2.*A'P \+ PA \+ Q < 0"):
        lyapunov_problem(builder).solve(SolverOptions(attempts=3))
    assert calls == {"cvxpy": 3, "numpy": 3}


def test_no_escalation_with_one_attempt():
    builder, calls = perturbed_builder(1e-6, fail_until=1)
    with pytest.raises(CertificateError, match=r"A'P \+ PA \+ Q < 0"):
        lyapunov_problem(builder).solve(SolverOptions(attempts=1))
    assert calls == {"cvxpy": 1, "numpy": 1}
    builder, calls = perturbed_builder(1e-6, fail_until=1)
    with pytest.raises(CertificateError):
        lyapunov_problem(builder).solve(escalate=False)
    assert calls == {"cvxpy": 1, "numpy": 1}


def test_not_imposed_is_rechecked_only():
    """``imposed=False``: the builder is never given to cvxpy, but its numpy re-check is in
    the certificate and can fail it."""
    calls = []

    def p_small(v, o):
        calls.append(o.backend)
        return v.p - 0.5

    def problem(imposed):
        prob = LMIProblem("check-only")
        prob.scalar("p")
        prob.add("p - 1 > 0", lambda v, o: v.p - 1.0, ">0", scalar=True)
        prob.add("p - 0.5 < 0", p_small, "<0", scalar=True, imposed=imposed)
        prob.minimise(lambda v: v.p)
        return prob

    with pytest.raises(CertificateError, match="p - 0.5 < 0"):
        problem(False).solve(SolverOptions(attempts=1))
    assert calls == ["numpy"]
    # imposed, the two are contradictory: the solver itself reports infeasibility
    with pytest.raises(LMIInfeasibleError, match="infeasible"):
        problem(True).solve()
    # a check-only inequality that holds: P > 0 of the Lyapunov problem
    sol = lyapunov_problem().solve()
    px = sol.certificate.checks[1]
    assert px.name == "P > 0" and px.passed
    assert px.value == pytest.approx(np.linalg.eigvalsh(sol.values.P).min())


def test_non_strict_uses_rounding_margin_only():
    """``strict=False``: the margin is the rounding level ``100 · n · eps · ‖F‖₂`` only, so a
    value far below δ/10 passes; the strict check of the same value fails."""
    def problem(strict):
        prob = LMIProblem("non-strict")
        prob.symmetric("X", 1)
        prob.bound(lambda v, d: [v.X == 1e-4])
        prob.add("X > 0", lambda v, o: v.X, ">0", imposed=False, strict=strict)
        return prob

    opts = SolverOptions(strictness=1e-2, attempts=1)   # δ/10 = 1e-3 > X = 1e-4
    sol = problem(False).solve(opts)
    (chk,) = sol.certificate.checks
    assert chk.passed and chk.value == pytest.approx(1e-4, rel=1e-6)
    assert chk.margin == pytest.approx(100 * np.finfo(float).eps * 1e-4, rel=1e-3)
    assert sol.certificate.strictness == 1e-2
    with pytest.raises(CertificateError, match="X > 0"):
        problem(True).solve(opts)


def test_certificate_order_is_registration_order():
    prob = LMIProblem("order")
    prob.symmetric("P", 2)
    prob.scalar("g")
    names = ["P > 0", "Lyapunov", "g > 0", "g + 1 > trace P", "P < 100 I"]
    prob.add(names[0], lambda v, o: v.P, ">0", imposed=False)
    prob.bound(lambda v, d: [v.g <= 50.0])          # bounds are not in the certificate
    prob.add(names[1], lambda v, o: A2.T @ v.P + v.P @ A2 + Q2)
    prob.add(names[2], lambda v, o: v.g, ">0", scalar=True)
    prob.bound(lambda v, d: [cp.trace(v.P) <= v.g])
    prob.add(names[3], lambda v, o: v.g + 1.0 - o.trace(v.P), ">0", scalar=True,
             imposed=False, strict=False)
    prob.add(names[4], lambda v, o: v.P - 100.0 * np.eye(2), "<0")
    prob.minimise(lambda v: v.g)
    sol = prob.solve()
    assert [c.name for c in sol.certificate.checks] == names
    assert [c.sense for c in sol.certificate.checks] == [">0", "<0", ">0", ">0", "<0"]
    assert float(sol.values.g) == pytest.approx(np.trace(lyap_reference(1e-6)), rel=1e-5)


def test_problem_statement_errors():
    prob = LMIProblem("bad")
    prob.symmetric("X", 2)
    with pytest.raises(ValueError, match="declared twice"):
        prob.scalar("X")
    with pytest.raises(ValueError, match="sense"):
        prob.add("X >= 0", lambda v, o: v.X, ">=0")


# ----------------------------------------------------------------------------- general Lur'e


def general_lure(seed: int, m1: int = 2, m: int = 2, n: int = 4, d22: float = 0.1) -> LureLoop:
    """A random stable Lur'e loop with C1 ≠ C2, D21 ≠ I (m × m1, possibly m1 ≠ m) and a
    small D22 ≠ 0; K diagonal in [0.5, 1]."""
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((n, n))
    A = M - (np.abs(np.linalg.eigvals(M)).max() + 0.5) * np.eye(n)
    return LureLoop(A=A, B1=rng.standard_normal((n, m1)), B2=rng.standard_normal((n, m)),
                    C1=rng.standard_normal((m1, n)), C2=rng.standard_normal((m, n)),
                    D21=0.5 * rng.standard_normal((m, m1)),
                    D22=d22 * rng.standard_normal((m, m)),
                    sector=np.diag(rng.uniform(0.5, 1.0, m)), Cz=np.eye(n)[:2])


def well_posed(lp: LureLoop) -> bool:
    """−2I + K D22 + D22ᵀ K ≺ 0: the (2, 2) block of the circle LMI."""
    K = lp.sector
    return bool(np.linalg.eigvalsh(-2 * np.eye(lp.m) + K @ lp.D22 + lp.D22.T @ K).max() < 0)


def with_circle_margin(lp: LureLoop, kappa: float) -> LureLoop:
    """``lp`` with K scaled so that its frequency-domain sector margin is ``kappa``
    (κ*(cK) = κ*(K)/c, since λmax(cKG + G*cK) = c λmax(KG + G*K))."""
    k0 = sector_margin_frequency(lp).value
    return replace(lp, sector=lp.sector * k0 / kappa)


GENERAL = [(1, 2), (2, 2), (1, 3), (4, 3)]   # (seed, m1)


@pytest.mark.parametrize("seed, m1", GENERAL)
def test_general_circle_lmi_agrees_with_frequency(seed, m1):
    lp = general_lure(seed, m1=m1)
    assert np.any(lp.D22) and not np.allclose(lp.C1[:2], lp.C2)
    for kappa, feasible in ((1.5, True), (0.7, False)):
        lk = with_circle_margin(lp, kappa)
        assert well_posed(lk)
        freq = sector_margin_frequency(lk).value
        assert freq == pytest.approx(kappa, rel=1e-9)
        cert = lure_circle_certificate(lk)
        assert (cert is not None) == (freq > 1) == feasible
        if feasible:
            assert cert.verified
            assert cert.checks[0].value < -cert.checks[0].margin   # the circle LMI itself


@pytest.mark.parametrize("seed, m1", GENERAL)
def test_general_robust_lmi_agrees_with_frequency(seed, m1):
    # K at κ*/5 leaves room for the w1 channel: the condition is feasible for some γ > 0
    lp = with_circle_margin(general_lure(seed, m1=m1), 5.0)
    assert well_posed(lp)
    freq = allowable_uncertainty_frequency(lp).value
    lmi = lure_allowable_uncertainty(lp, name="general robust (21)",
                                     check_name="robust LMI, general Lur'e loop")
    assert freq > 0 and lmi.verified
    assert lmi.value == pytest.approx(freq, rel=1e-3)
    # the LMI value is a certified lower bound (up to the strictness)
    assert lmi.value <= freq * (1 + 1e-6)
    assert lmi.certificate.checks[0].name == "robust LMI, general Lur'e loop"


def test_general_robust_lmi_infeasible_when_nominal_condition_fails():
    """Where N(ω) ⊀ 0 somewhere (the KYP value is 0), no γ > 0 is certified by the LMI."""
    lp = with_circle_margin(general_lure(1), 1.0)   # K at κ*: the w1 channel breaks it
    assert allowable_uncertainty_frequency(lp).value == 0.0
    mg = lure_allowable_uncertainty(lp, name="n", check_name="c")
    assert mg.value == 0.0 and mg.certificate is None and "infeasible" in mg.note


@pytest.mark.parametrize("kind", ["nominal", "robust"])
def test_lure_form_of_aw_loop_equals_allowable_uncertainty(kind):
    """D22 = 0, C1 = C2 = C, D21 = I, B1 = −B2 = [Bp; L] written out by hand: the general
    conditions give the figures of ``allowable_uncertainty`` on ``AWLoop.lure(L)``."""
    loop = random_loop(4)
    L = (nominal_design(loop) if kind == "nominal" else robust_design(loop)).L
    B1 = np.vstack([loop.Bp, L])
    lp = LureLoop(A=loop.A, B1=B1, B2=-B1, C1=loop.C, C2=loop.C, D21=np.eye(2),
                  D22=np.zeros((2, 2)), sector=loop.sector, Cz=loop.Cp_c)
    ref = allowable_uncertainty(loop, L)
    mine = lure_allowable_uncertainty(lp, name="by hand", check_name="robust LMI")
    assert ref.verified and mine.verified and ref.value > 0
    assert mine.value == pytest.approx(ref.value, rel=1e-4)
    fr = allowable_uncertainty_frequency(lp).value
    assert fr == allowable_uncertainty_frequency(loop.lure(L)).value
    assert mine.value == pytest.approx(fr, rel=1e-3)
    assert sector_margin_frequency(lp).value == sector_margin_frequency(loop.lure(L)).value
    assert lure_circle_certificate(lp) is not None
    assert circle_certificate(loop, L) is not None


# ----------------------------------------------------------------------------- solve cache


@pytest.mark.parametrize("solver", ["clarabel", "scs"])
def test_solve_cache_reads_back_the_same_result_without_the_solver(solver, tmp_path,
                                                                   monkeypatch):
    """A second solve of the same data reads the stored result (the solver is not called)
    and gives the first solve's variables bit for bit; the numpy re-check runs again."""
    from cvxpy.reductions.solvers.solving_chain import SolvingChain

    opts = SolverOptions(solver, cache=str(tmp_path))
    first = lyapunov_problem().solve(opts)
    assert len(list(tmp_path.rglob("*.npz"))) == 1

    def no_solver(*a, **k):
        raise AssertionError("the solver ran although the result was stored")

    monkeypatch.setattr(SolvingChain, "solve_via_data", no_solver)
    checked = []
    again = lyapunov_problem(lambda v, o: checked.append(o.backend)
                             or A2.T @ v.P + v.P @ A2 + Q2).solve(opts)
    np.testing.assert_array_equal(again.values.P, first.values.P)
    assert again.certificate.status == first.certificate.status
    assert again.verified and "numpy" in checked
    # other data: another key, so the solver is asked (and here refuses)
    with pytest.raises(NumericalTroubleError, match="the solver ran"):
        lyapunov_problem(lambda v, o: A2.T @ v.P + v.P @ A2 + 2 * Q2).solve(opts)


def test_solve_cache_key_is_the_data_solver_settings_and_kernel(monkeypatch):
    from aw.core.lmi.cache import data_key

    A = scipy.sparse.csc_array(np.array([[1.0, 0.0], [2.0, 3.0]]))
    data = {"A": A, "b": np.array([1.0, 2.0]), "c": np.array([0.0, 1.0]), "other": object()}
    k = data_key(data, "clarabel", {})
    assert k == data_key({**data, "other": None}, "clarabel", {})  # not given to the solver
    assert k != data_key({**data, "b": np.array([1.0, 2.0 + 1e-15])}, "clarabel", {})
    assert k != data_key({**data, "c": np.array([0.0, 1.0], dtype=np.float32)}, "clarabel", {})
    assert k != data_key(data, "scs", {})
    assert k != data_key(data, "clarabel", {"eps_abs": 1e-7})
    monkeypatch.setenv("OPENBLAS_CORETYPE", "SomeOtherKernel")
    assert k != data_key(data, "clarabel", {})


def test_solve_cache_unreadable_entry_is_solved_again(tmp_path):
    opts = SolverOptions(cache=str(tmp_path))
    first = lyapunov_problem().solve(opts)
    (entry,) = tmp_path.rglob("*.npz")
    entry.write_bytes(b"not an npz file")
    again = lyapunov_problem().solve(opts)
    np.testing.assert_array_equal(again.values.P, first.values.P)


def test_solve_cache_keeps_an_infeasible_status_a_status(tmp_path):
    opts = SolverOptions(cache=str(tmp_path))
    for _ in range(2):  # solved, then read back: the same verdict, still only a status
        prob = LMIProblem("toy SDP")
        prob.symmetric("X", 2)
        prob.add("X > I", lambda v, o: v.X - np.eye(2), ">0")
        prob.add("X < 0", lambda v, o: v.X, "<0")
        with pytest.raises(LMIInfeasibleError, match="status 'infeasible'"):
            prob.solve(opts)


def test_solve_cache_default_is_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("AW_SOLVE_CACHE", str(tmp_path))
    assert SolverOptions().cache == str(tmp_path)
    monkeypatch.setenv("AW_SOLVE_CACHE", "")
    assert SolverOptions().cache is None
    with pytest.raises(AWInputError, match="cache must be a directory"):
        SolverOptions(cache=3)


def test_solve_cache_truncated_entry_is_solved_again(tmp_path):
    opts = SolverOptions(cache=str(tmp_path))
    first = lyapunov_problem().solve(opts)
    (entry,) = tmp_path.rglob("*.npz")
    entry.write_bytes(entry.read_bytes()[: entry.stat().st_size // 2])  # a damaged zip
    again = lyapunov_problem().solve(opts)
    np.testing.assert_array_equal(again.values.P, first.values.P)
    assert not list(tmp_path.rglob("*.tmp.npz"))  # no temporary file left behind


def test_worst_check_is_a_failed_non_finite_one():
    ok = LMICheck("a", "<0", -1.0, 1e-6)
    nan = LMICheck("b", "<0", float("nan"), 1e-6)
    tight = LMICheck("c", "<0", -0.5, 1e-6)
    cert = Certificate("p", "clarabel", "optimal", 0.0, 1e-6, (ok, nan, tight))
    assert cert.worst.name == "b"
