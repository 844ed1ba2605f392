"""Tests of the certificates of infeasibility (aw.core.lmi.farkas) and of what the command line
claims with them: exit 1 only when a Farkas certificate re-checks in numpy, exit 3 when the
solver's "infeasible" is all there is."""

from __future__ import annotations

import json
import pickle
import re

import numpy as np
import pytest
from test_cli import infeasible_system_obj, one_line, run, system_obj, write
from test_iqc import _lure_dict

from aw.cli import main
from aw.core.lmi import LMIProblem, SolverOptions
from aw.core.lmi.farkas import RADIUS_MIN, InfeasibilityCertificate, farkas_certificate, recheck
from aw.core.synthesis import nominal_design, robust_design
from aw.errors import (
    CertificateError,
    InfeasibleStatusError,
    LMIInfeasibleError,
    NumericalTroubleError,
    reworded,
)
from aw.io import read_system

pytestmark = pytest.mark.pins  # radii and margins a BLAS kernel could move


def lyapunov(A: np.ndarray, calls: list | None = None) -> LMIProblem:
    """A'P + PA ≺ 0, P ≻ I: feasible iff A is Hurwitz (P ≻ I, not P ≻ 0: the non-strict
    system of an unstable A is then infeasible too, P = 0 excluded)."""
    n = A.shape[0]
    prob = LMIProblem("Lyapunov")
    prob.symmetric("P", n)

    def lyap(v, o):
        if calls is not None:
            calls.append(o.backend)
        return A.T @ v.P + v.P @ A

    prob.add("A'P + PA < 0", lyap)
    prob.add("P > I", lambda v, o: v.P - np.eye(n), ">0")
    return prob


UNSTABLE = np.diag([1.0, -1.0])


def solver_certificate(prob: LMIProblem, options: SolverOptions | None = None,
                       ) -> tuple[InfeasibleStatusError, InfeasibilityCertificate | None]:
    with pytest.raises(InfeasibleStatusError) as info:
        prob.solve(options)
    return info.value, info.value.certify()


# ----------------------------------------------------------------------------- by hand


@pytest.mark.parametrize("solver", ["clarabel", "scs"])
def test_unstable_lyapunov_is_certified(solver):
    exc, cert = solver_certificate(lyapunov(UNSTABLE), SolverOptions(solver))
    assert not isinstance(exc, NumericalTroubleError)
    assert cert is not None and cert.accepted and cert.reason == ""
    assert cert.t > 0 and cert.radius >= RADIUS_MIN and cert.negative < 1e-6
    assert cert.names == ("A'P + PA < 0", "P > I") and cert.coordinates == 3
    assert cert.solver == solver and cert.time > 0
    text = cert.describe()
    assert text.startswith("Farkas certificate re-checked in numpy (t = ") and "\n" not in text
    assert "np." not in text and "‖x‖ <" in text
    assert json.loads(json.dumps(cert.as_dict()))["accepted"] is True


def test_certificate_by_hand_rechecks_exactly():
    """For A = diag(1, −1): Z1 = e1e1ᵀ/3 on the Lyapunov block and Z2 = 2e1e1ᵀ/3 on I − P.
    Then t = tr Z2 = 2/3 and the adjoint 2 Z1₁₁ − Z2₁₁ = 0 vanishes exactly."""
    E = np.diag([1.0, 0.0])
    cert = recheck(lyapunov(UNSTABLE), [E / 3, 2 * E / 3])
    assert cert.accepted
    assert cert.t == pytest.approx(2 / 3, rel=1e-15) and cert.residual == 0.0
    assert cert.negative == 0.0 and cert.radius > 1e12  # only the rounding allowances left


def test_contradictory_bounds_scalar_and_matrix():
    """X ⪰ I and X ⪯ 0 (matrix), p ≥ 1 and p ≤ 0.5 (scalar: 1 × 1 blocks)."""
    prob = LMIProblem("toy SDP")
    prob.symmetric("X", 2)
    prob.add("X > I", lambda v, o: v.X - np.eye(2), ">0")
    prob.add("X < 0", lambda v, o: v.X, "<0")
    _, cert = solver_certificate(prob)
    assert cert is not None and cert.t == pytest.approx(0.5, abs=1e-6)
    prob = LMIProblem("scalars")
    prob.scalar("p")
    prob.add("p - 1 > 0", lambda v, o: v.p - 1.0, ">0", scalar=True)
    prob.add("p - 0.5 < 0", lambda v, o: v.p - 0.5, "<0", scalar=True)
    prob.minimise(lambda v: v.p)
    _, cert = solver_certificate(prob)
    assert cert is not None and cert.t == pytest.approx(0.25, abs=1e-6)
    assert all(z.shape == (1, 1) for z in cert.multipliers)


def test_feasible_problem_has_no_certificate():
    A = np.array([[-1.0, 2.0], [0.0, -3.0]])
    sol = lyapunov(A).solve()  # raises nothing
    assert sol.verified
    cert = farkas_certificate(lyapunov(A))
    assert not cert.accepted and cert.radius < RADIUS_MIN and "feasible" in cert.reason
    # the other side of the alternative: the margin problem's point re-checks as feasible
    assert cert.point_verified and cert.point_eigenvalue < 0


def test_strictly_infeasible_only_is_not_claimed():
    """P ≻ 0 and P ≺ 0 are infeasible, but only strictly (P = 0 satisfies both non-strict
    inequalities): a Farkas certificate with t > 0 cannot exist, and none is claimed."""
    prob = LMIProblem("P > 0 and P < 0")
    prob.symmetric("P", 2)
    prob.add("P > 0", lambda v, o: v.P, ">0")
    prob.add("P < 0", lambda v, o: v.P, "<0")
    try:
        prob.solve()
    except InfeasibleStatusError as exc:
        assert exc.certify() is None and exc.attempt is not None
        assert not exc.attempt.accepted
    except NumericalTroubleError:
        pass  # the solver could not decide: not a claim either
    assert not farkas_certificate(prob).accepted


# ----------------------------------------------------------------------------- tampering


def test_tampered_certificate_fails_the_recheck():
    prob = lyapunov(UNSTABLE)
    cert = farkas_certificate(prob)
    assert cert.accepted and cert.recheck(prob).accepted
    Z1, Z2 = cert.multipliers
    rng = np.random.default_rng(0)
    S = rng.standard_normal((2, 2))
    perturbed = [Z1 + 1e-3 * (S + S.T), Z2]
    bad = recheck(prob, perturbed)
    assert not bad.accepted and bad.radius < RADIUS_MIN and "residual" in bad.reason
    assert not recheck(prob, [Z1, Z2 + 1e-3 * np.eye(2)]).accepted
    assert not recheck(prob, [-Z1, -Z2]).accepted            # t < 0
    assert not recheck(prob, [Z1]).accepted                  # one multiplier missing
    assert not recheck(prob, [Z1 * np.nan, Z2]).accepted     # not finite
    # a certificate is homogeneous: a positive factor changes t, not what it proves
    scaled = recheck(prob, [3 * Z1, 3 * Z2])
    assert scaled.accepted and scaled.t == pytest.approx(3 * cert.t)
    assert scaled.radius == pytest.approx(cert.radius, rel=1e-3)


# ----------------------------------------------------------------------------- the error


def test_status_error_is_lazy_and_keeps_its_certificate():
    calls: list[str] = []
    prob = lyapunov(UNSTABLE, calls)
    with pytest.raises(LMIInfeasibleError) as info:  # a bisection's "not certified"
        prob.solve()
    exc = info.value
    assert isinstance(exc, InfeasibleStatusError) and not isinstance(exc, NumericalTroubleError)
    assert calls == ["cvxpy"]  # no certificate computed, no numpy evaluation
    assert exc.problem == "Lyapunov" and exc.solver == "clarabel" and exc.status == "infeasible"
    assert re.match(r"Lyapunov: infeasible \(solver clarabel, status 'infeasible'\)$", str(exc))
    # reworded (aw.core.synthesis.solve_on's note) keeps the lazy certificate
    noted = reworded(exc, f"{exc}; a note")
    assert type(noted) is InfeasibleStatusError and str(noted).endswith("; a note")
    assert noted.certify() is not None and noted.attempt.accepted
    assert calls.count("cvxpy") == 2 and "numpy" in calls  # the margin problem, the re-check
    n = len(calls)
    assert noted.certify() is noted.attempt and len(calls) == n  # computed once
    # pickled without the closure: what was computed travels, nothing more is computed
    fresh = pickle.loads(pickle.dumps(exc))
    assert type(fresh) is InfeasibleStatusError and fresh.certify() is None
    done = pickle.loads(pickle.dumps(noted))
    assert done.certify() is not None and done.certify().accepted


# ----------------------------------------------------------------------------- the loops


def test_infeasible_loop_certificate(tmp_path):
    """The loop of tests/test_cli.py whose (14) is infeasible for every L by a frequency-domain
    reason (its docstring): the certificate re-checks, for (14) and for (22)."""
    loop = read_system(write(tmp_path / "inf.json", infeasible_system_obj()))
    for design in (nominal_design, robust_design):
        with pytest.raises(InfeasibleStatusError) as info:
            design(loop)
        cert = info.value.certify()
        assert cert is not None and cert.accepted
        assert cert.t > 1e-2 and cert.radius >= RADIUS_MIN and cert.residual < 1e-6


def radius_of(err: str) -> float:
    m = re.search(r"t = ([0-9.e+-]+), ‖r‖ = [0-9.e+-]+, no solution with ‖x‖ < ([0-9.e+-]+)",
                  err)
    assert m, err
    assert float(m.group(1)) > 0
    return float(m.group(2))


@pytest.mark.parametrize("extra", [[], ["--robust"], ["--solver", "scs"]])
def test_cli_infeasible_loop_exit_1_with_certificate(capsys, tmp_path, extra):
    system = write(tmp_path / "inf.json", infeasible_system_obj())
    rc, out, err = run(capsys, "design", system, *extra, "--out", tmp_path / "D.json")
    assert rc == 1, err
    one_line(err)
    assert ": infeasible: Farkas certificate re-checked in numpy (" in err
    assert ("(22)" if extra == ["--robust"] else "(14)") in err
    assert radius_of(err) >= RADIUS_MIN
    assert out == "" and not (tmp_path / "D.json").exists()


def decades_obj(slow: float, fast: float) -> dict:
    """Plant diag(−slow, −fast), B = [slow; fast], C = [1 1] (DC gain 2), a PI controller."""
    plant = ([[-slow, 0.0], [0.0, -fast]], [[slow], [fast]], [[1.0, 1.0]], [[0.0]])
    ctrl = ([[0.0]], [[1.0]], [[2.0]], [[1.0]])
    return system_obj(plant, ctrl, [-1.0], [1.0])


@pytest.mark.parametrize("robust", [False, True])
def test_cli_14_decades_is_not_claimed_infeasible(capsys, tmp_path, robust):
    """Poles −1e−6 and −1e8: the solver may say "infeasible", but no certificate re-checks
    (the same loop at 10 decades is designed): exit 3, not 1."""
    system = write(tmp_path / "stiff.json", decades_obj(1e-6, 1e8))
    extra = ["--robust"] if robust else []
    rc, out, err = run(capsys, "design", system, *extra, "--out", tmp_path / "D.json")
    assert rc == 3, err
    one_line(err)
    assert "Farkas certificate re-checked" not in err and "np." not in err
    assert "the loop is stiff" in err
    if "reports infeasible" in err:
        assert "no certificate of infeasibility re-checks" in err or "are feasible" in err
        assert "residualise" in err
    assert out == "" and not (tmp_path / "D.json").exists()


def test_cli_10_decades_is_not_claimed_infeasible(capsys, tmp_path):
    """Poles −1e−4 and −1e6: designed (exit 0) with the default OpenBLAS kernel; with
    OPENBLAS_CORETYPE=Sandybridge the design's re-check fails (exit 3, before this change
    too). Never exit 1."""
    system = write(tmp_path / "ten.json", decades_obj(1e-4, 1e6))
    rc, out, err = run(capsys, "design", system, "--out", tmp_path / "D.json")
    assert rc in (0, 3), err
    if rc == 0:
        assert json.loads(out)["verified"] is True
    else:
        one_line(err)


def test_iqc_not_certified_says_whether_it_is_proved(capsys, tmp_path):
    """iqc's exit 1 means "not certified" (true without a proof); its message says
    "infeasible" only with a certificate that re-checks."""
    bad = write(tmp_path / "bad.json", _lure_dict() | {"B": [[1.5, 1.0]], "C": [[1.0], [1.0]]})
    rc = main(["iqc", str(bad), "--multiplier", "sector", "--performance", "l2"])
    out, err = capsys.readouterr()
    assert rc == 1 and json.loads(out)["stable"] is False
    one_line(err)
    assert "not certified" in err and ": infeasible: Farkas certificate re-checked" in err
    assert radius_of(err) >= RADIUS_MIN
    # the Popov multiplier's bound λ ≥ 0 is what makes it infeasible: the LMI alone is not,
    # so no certificate (the certificate leaves plain bounds out)
    rc = main(["iqc", str(bad), "--multiplier", "popov", "--performance", "l2"])
    out, err = capsys.readouterr()
    assert rc == 1 and json.loads(out)["stable"] is False
    one_line(err)
    assert "Farkas certificate re-checked" not in err
    if "reports infeasible" in err:
        assert "not a proof" in err


def test_certificate_error_is_untouched():
    """A failed re-check of a solution is numerical trouble, as before (not a status)."""
    assert issubclass(CertificateError, NumericalTroubleError)
    assert not issubclass(InfeasibleStatusError, NumericalTroubleError)
    assert issubclass(InfeasibleStatusError, LMIInfeasibleError)
