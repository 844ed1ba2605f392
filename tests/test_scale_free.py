"""Reported figures do not depend on the units of the weights, on α's scale, or on the state
coordinates the loop is given in.

Independent reasons for the expected values:

* the H2 bound of (13) is homogeneous of degree one in Qc and in Rc, and the minimiser of (14)
  does not depend on a positive factor of its objective, so scaling a weight by c scales the
  bound by c and leaves L unchanged; α of (22) enters only through α1/α2;
* every LMI figure (κ*, γ of Table I, the H2 bound) and the H2 norm are invariant under a change
  of the plant's state coordinates (A → T⁻¹AT, B → T⁻¹B, C → CT, X → T⁻¹XT⁻ᵀ), and under a change
  of the controller's coordinates with the gain and the weight transformed with it
  (L → T⁻¹L, Qc → Qc T): the same loop, the same mismatch. The controller's coordinates are
  the user's units of L and of Qc, so they are tested over orthogonal changes and scalings
  within 1e±1 only; the plant's over scalings of 1e±6, orthogonal, dense, modal and balanced
  changes;
* a change of the unit of time, t' = t / c (A → cA, B → cB in plant and controller), turns
  every transfer function T(s) into T(s/c): κ* and γ are unchanged, the AW gain (a rate gain)
  becomes c L, and an H2 norm √c times as large (‖T(·/c)‖₂² = c ‖T‖₂²); in (22) that is a
  factor c on γ_p², compensated by α2 / c.

Each case is compared with the loop as given, at 1e-4 relative (an absolute 1e-9 for figures
that are zero).
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg
from loops import random_parts

from aw.core.analysis import analyse
from aw.core.loop import AWLoop, assemble_loop, mismatch_system
from aw.core.synthesis import nominal_design, robust_design
from aw.examples import servo_loop

pytestmark = pytest.mark.pins  # figures at tolerances a BLAS kernel could break

RTOL = 1e-4
SCALES = (1e-6, 1e-3, 1e3, 1e6)
#: units of time: a loop in hours (1/3600) to milliseconds (1e3), and beyond
TIME_SCALES = (1e-4, 1e-2, 1e2, 1e4)

SISO = (([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), ([[0.0]], [[1.0]], [[2.0]], [[1.0]]))


def close(a, b, rtol: float = RTOL, atol: float = 1e-9, msg: str = "") -> None:
    np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=rtol, atol=atol,
                               err_msg=msg)


def loops() -> dict[str, tuple]:
    servo = servo_loop()
    return {"siso": SISO, "random 2x2": random_parts(4),
            "servo": ((servo.Ap, servo.Bp, servo.Cp, np.zeros((servo.p, servo.m))),
                      (servo.Ac, servo.Bc, servo.Cc, servo.Dc))}


def figures(loop: AWLoop, Qc=None, L=None) -> dict[str, float]:
    """The design's bound and gain and the analysis figures of that gain."""
    d = nominal_design(loop, Qc)
    a = analyse(loop, d.L if L is None else L, Qc)
    assert a.agrees, a.agreement
    return {"h2_design": d.h2_bound, "kappa": a.sector_margin.value,
            "gamma": a.gamma_margin.value, "h2_bound": a.h2_bound.value, "h2_norm": a.h2_norm,
            "L": d.L}


def plant_changes(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    spread = np.logspace(-6, 6, n) if n > 1 else np.array([1e6])
    return {"diagonal 1e-6..1e6": np.diag(spread), "diagonal 1e6..1e-6": np.diag(spread[::-1]),
            "random orthogonal": np.linalg.qr(rng.standard_normal((n, n)))[0],
            "random dense": rng.standard_normal((n, n)) + 3 * np.eye(n)}


def moved(plant, T):
    A, B, C, D = (np.asarray(M, float) for M in plant)
    Ti = np.linalg.inv(T)
    return Ti @ A @ T, Ti @ B, C @ T, D


@pytest.fixture(scope="module", params=list(loops()))
def case(request):
    plant, ctrl = loops()[request.param]
    loop = assemble_loop(plant, ctrl)
    return request.param, plant, ctrl, figures(loop)


def test_plant_coordinates_change_no_figure(case):
    name, plant, ctrl, ref = case
    n = np.asarray(plant[0]).shape[0]
    changes = plant_changes(n)
    sys = control.ss(*plant)
    w = np.linalg.eigvals(sys.A)
    if np.all(np.isreal(w)):
        changes["modal"] = np.real(np.linalg.eig(sys.A)[1])
    changes["balanced"] = np.linalg.inv(_balancing(sys))
    for what, T in changes.items():
        f = figures(assemble_loop(moved(plant, T), ctrl))
        for key in ref:
            close(f[key], ref[key], msg=f"{name}, {what}: {key}")


def _balancing(sys: control.StateSpace) -> np.ndarray:
    """The inverse of a balancing transformation of the plant alone (independent of
    aw.core.linalg): x_bal = Tb x with Tb from the Cholesky factors of python-control's Gramians."""
    Wc = control.gram(sys, "c")
    Wo = control.gram(sys, "o")
    Lc = np.linalg.cholesky(Wc)
    U, s, _ = np.linalg.svd(Lc.T @ Wo @ Lc)
    return np.diag(s ** 0.25) @ U.T @ np.linalg.inv(Lc)


def test_controller_coordinates_change_no_figure(case):
    """x_c = T x̃_c with L → T⁻¹L and Qc → Qc T: the same loop and the same mismatch. The
    analysis of the same gain agrees to 1e-4; the design's bound to 1e-4, and so does the
    exact H2 norm of its gain; the gain itself to 1e-2 (the H2 optimum of (14) is flat in
    some directions of L: on the servo loop two gains 5e-3 apart entrywise have H2 norms
    1e-5 apart)."""
    name, plant, ctrl, ref = case
    Ac, Bc, Cc, Dc = (np.asarray(M, float) for M in ctrl)
    nc = Ac.shape[0]
    loop0 = assemble_loop(plant, ctrl)
    for T in (np.diag(np.logspace(-1, 1, nc)) if nc > 1 else np.array([[10.0]]),
              np.linalg.qr(np.random.default_rng(1).standard_normal((nc, nc)))[0]):
        Ti = np.linalg.inv(T)
        loop = assemble_loop(plant, (Ti @ Ac @ T, Ti @ Bc, Cc @ T, Dc))
        a0 = analyse(loop0, ref["L"])
        Qc = np.real(scipy.linalg.sqrtm(T.T @ T))  # symmetric, ‖Qc x̃‖ = ‖T x̃‖ = ‖x‖
        a = analyse(loop, Ti @ ref["L"], Qc=Qc)
        assert a.agrees, a.agreement
        for key in ("sector_margin", "gamma_margin"):
            close(getattr(a, key).value, getattr(a0, key).value, msg=f"{name}: {key}")
        close(a.h2_norm, a0.h2_norm, msg=f"{name}: h2_norm")
        # the H2 bound's slack from the absolute strictness δ depends on the controller's
        # units: to the agreement tolerance
        close(a.h2_bound.value, a0.h2_bound.value, rtol=1e-3, msg=f"{name}: h2_bound")
        d = nominal_design(loop, Qc=Qc)
        close(d.h2_bound, ref["h2_design"], msg=f"{name}: design bound")
        # the gain found is as good as the reference's: its exact H2 norm to 1e-4
        close(control.norm(mismatch_system(loop0, T @ d.L), p=2), ref["h2_norm"],
              msg=f"{name}: H2 norm of the design's gain")
        close(T @ d.L, ref["L"], rtol=1e-2, atol=1e-4)


def in_time_unit(parts, c: float):
    """The plant and controller in the time t' = t / c: A → cA, B → cB, C and D unchanged."""
    return tuple((c * np.asarray(A, float), c * np.asarray(B, float), np.asarray(C, float),
                  np.asarray(D, float)) for A, B, C, D in parts)


@pytest.mark.parametrize("c", TIME_SCALES)
def test_unit_of_time_changes_no_figure(case, c):
    """A loop given in another unit of time, t' = t / c, is the same loop: every transfer
    function becomes T(s/c). κ* and γ are unchanged, L → c L (a rate gain: B(L) → c B(L)),
    and the H2 norm and bound → √c × (‖T(·/c)‖₂² = c ‖T‖₂²)."""
    name, plant, ctrl, ref = case
    loop = assemble_loop(*in_time_unit((plant, ctrl), c))
    # the analysis of the same gain, c L, to 1e-4
    f = figures(loop, L=c * ref["L"])
    for key in ("kappa", "gamma"):
        close(f[key], ref[key], msg=f"{name}, time × {c:g}: {key}")
    for key in ("h2_design", "h2_bound", "h2_norm"):
        close(f[key], np.sqrt(c) * ref[key], msg=f"{name}, time × {c:g}: {key}")
    # the design's own gain to 1e-3: the optimum of (14) is flat in some directions of L
    close(f["L"], c * ref["L"], rtol=1e-3, atol=1e-5 * c, msg=f"{name}, time × {c:g}: L")


@pytest.mark.parametrize("c", TIME_SCALES)
def test_unit_of_time_is_an_alpha_ratio_in_the_robust_design(c):
    """(22) trades α1 γ_Δ against α2 γ_p², and γ_p² → c γ_p² in the time t / c: the design
    with α2 / c is the same design (γ unchanged, L → c L, the bound → √c ×)."""
    parts = random_parts(4)
    ref = robust_design(assemble_loop(*parts), alpha=(1.0, 1.0))
    d = robust_design(assemble_loop(*in_time_unit(parts, c)), alpha=(1.0, 1.0 / c))
    close(d.gamma_certified, ref.gamma_certified)
    close(d.h2_bound, np.sqrt(c) * ref.h2_bound, rtol=1e-3)
    close(d.L, c * ref.L, rtol=1e-2, atol=1e-4 * c)


@pytest.mark.parametrize("c", SCALES)
def test_scaling_a_weight_scales_the_bound_and_keeps_L(c):
    loop = assemble_loop(*random_parts(4))
    ref = nominal_design(loop)
    for Qc, Rc in ((c, None), (None, c), (c, c)):
        d = nominal_design(loop, Qc, Rc)
        factor = (c if Qc is not None else 1.0) * (c if Rc is not None else 1.0)
        close(d.h2_bound, factor * ref.h2_bound)
        close(d.L, ref.L)


@pytest.mark.parametrize("c", (1e-6, 1e6))
def test_scaling_alpha_changes_nothing(c):
    loop = assemble_loop(*random_parts(4))
    ref = robust_design(loop, alpha=(1.0, 0.5))
    d = robust_design(loop, alpha=(c, 0.5 * c))
    close(d.L, ref.L)
    close(d.h2_bound, ref.h2_bound)
    close(d.gamma_certified, ref.gamma_certified)


def test_robust_weight_scale_is_an_alpha_ratio():
    """(22) trades α1 γ_Δ against α2 γ_p² (Gramian form): scaling Qc by c is scaling α2 by c²
    — the same argmin — and scales the reported bound by c."""
    loop = assemble_loop(*random_parts(4))
    c = 10.0
    a = robust_design(loop, Qc=c, alpha=(1.0, 1.0))
    b = robust_design(loop, alpha=(1.0, c**2))
    close(a.L, b.L)
    close(a.h2_bound, c * b.h2_bound)
    close(a.gamma_certified, b.gamma_certified)


def test_large_gain_analysis_agrees_with_its_twins():
    """L = 1e4 once gave 'infeasible: H2 bound': the H2 LMI now sees B(L) Rc at unit norm."""
    loop = assemble_loop(*SISO)
    a = analyse(loop, [[1e4]])
    assert a.h2_bound.verified and a.agrees
    close(a.h2_bound.value, a.h2_norm, rtol=1e-3)
