"""Tests of the sharper actuator descriptions: D-scaled (structured) robust LMI, known actuator
(Fig. 4), frequency-weighted uncertainty, and the weighted robust design — each against a reason of
its own, not against the code that states it.

Independent references written here:

* ``own_response`` / ``own_gamma``: the KYP twin of the D-scaled robust condition, from the
  multiplier (book appendix, sections app-multiplier and app-kyp). With
  ``G = [C1; C2] (jωI − A)⁻¹ [B1, B2] + [0; D21 D22]`` split into ``Gz`` (rows of z1) and
  ``Gv`` (rows of the dead-zone input), the condition at ω is
  ``N + γ² Gz* D Gz ≺ 0`` with ``N = −diag(D, 2W) + E2ᵀ W K Gv + Gv* K W E2``; vectorised over
  ω by a Cholesky factor of −N (no code shared with ``aw.core.frequency``).
* ``parts_map``: the map from the dead-zone output w to the actuator output z2 of Fig. 4,
  solved frequency by frequency from the plant, the controller with its AW input and the
  actuator (no code shared with ``AWLoop.with_actuator``).
* the cover of a weight, checked exactly as the sign of a polynomial in ω².
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.optimize
from loops import random_loop

from aw.core.analysis import (
    allowable_uncertainty,
    known_actuator,
    lure_allowable_uncertainty,
    small_gain_margin,
)
from aw.core.frequency import allowable_uncertainty_frequency
from aw.core.loop import assemble_loop, mismatch_system
from aw.core.structured import structured_cap, structured_design, structured_margin
from aw.core.synthesis import nominal_design, robust_design
from aw.examples import distillation_loop, servo_loop

pytestmark = pytest.mark.pins  # figures at tolerances a BLAS kernel could break

# ------------------------------------------------------------------------------ helpers


def diagonal(num, den, m: int = 2) -> control.StateSpace:
    """m copies of the SISO transfer function num/den on the diagonal (state space)."""
    s = control.ss(control.tf(num, den))
    return control.ss(*(np.kron(np.eye(m), np.atleast_2d(M)) for M in (s.A, s.B, s.C, s.D)))


def lowpass(wn: float, zeta: float, m: int = 2) -> control.StateSpace:
    """The actuator of eq. (31)'s type: ωn² / (s² + 2ζωn s + ωn²) per channel."""
    return diagonal([wn**2], [1.0, 2.0 * zeta * wn, wn**2], m)


def tf_eval(num, den, s):
    return np.polyval(num, s) / np.polyval(den, s)


def ss_eval(sys, omegas) -> np.ndarray:
    """C (jωI − A)⁻¹ B + D for each ω, (len(ω), p, m)."""
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (sys.A, sys.B, sys.C,
                                                                          sys.D))
    n = A.shape[0]
    M = 1j * np.asarray(omegas)[:, None, None] * np.eye(n) - A
    return C @ np.linalg.solve(M, np.broadcast_to(B, (len(omegas),) + B.shape)) + D


def own_response(lp, omegas) -> np.ndarray:
    """``[C1; C2] (jωI − A)⁻¹ [B1, B2]`` (no feedthrough), (len(ω), m1 + m, m1 + m)."""
    B = np.hstack([lp.B1, lp.B2])
    C = np.vstack([lp.C1, lp.C2])
    M = 1j * omegas[:, None, None] * np.eye(lp.n) - lp.A
    return C @ np.linalg.solve(M, np.broadcast_to(B, (omegas.size,) + B.shape))


def herm(M):
    return np.conj(np.swapaxes(M, -1, -2))


def own_gamma(lp, G, D, W=None) -> float:
    """min over the grid of γ(ω) of the D-scaled condition (module docstring); 0 when
    N(ω) ⊀ 0 somewhere. ``G = own_response(lp, ω)``."""
    m, m1, K = lp.m, lp.m1, lp.sector
    W = np.eye(m) if W is None else W
    Gz, Gv = G[:, :m1], G[:, m1:] + np.hstack([lp.D21, lp.D22])
    E2 = np.hstack([np.zeros((m, m1)), np.eye(m)])
    T = (E2.T @ W @ K) @ Gv
    base = np.block([[D, np.zeros((m1, m))], [np.zeros((m, m1)), 2.0 * W]])
    N = -base + T + herm(T)
    if np.linalg.eigvalsh(N).max() >= 0:
        return 0.0
    Li = np.linalg.inv(np.linalg.cholesky(-N))
    M = Li @ (herm(Gz) @ D @ Gz) @ herm(Li)
    lam = np.linalg.eigvalsh((M + herm(M)) / 2).max()
    return float("inf") if lam <= 0 else float(1.0 / np.sqrt(lam))


def dense(lo=-4.0, hi=4.0, points=3000) -> np.ndarray:
    return np.concatenate([[0.0], np.logspace(lo, hi, points)])


def triangular_loop(b: float = 2.0):
    """A 2×2 plant with a one-way coupling, ``G = [[1/(s+1), b/(s+1)], [0, 1/(s+2)]]``, and a
    decentralised PI controller ``0.5 + 1/s`` per channel. The input loop transfer is upper
    triangular, so a diagonal D-scaling can shrink the coupling the full-block norm sees."""
    Ap = np.diag([-1.0, -2.0])
    Bp = np.array([[1.0, b], [0.0, 1.0]])
    return assemble_loop((Ap, Bp, np.eye(2), np.zeros((2, 2))),
                         (np.zeros((2, 2)), np.eye(2), np.eye(2), 0.5 * np.eye(2)))


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


# ------------------------------------------------------------------------------ D-scales

LOOPS = {"random4": lambda: random_loop(4), "distillation": distillation_loop}


@pytest.fixture(scope="module", params=sorted(LOOPS))
def robust_case(request):
    loop = LOOPS[request.param]()
    return request.param, loop, robust_design(loop).L


@pytest.mark.parametrize("multiplier", ["paper", "relaxed"])
def test_dscaled_lmi_equals_its_frequency_twin(robust_case, multiplier):
    """For the S found, the LMI with S fixed is exact (KYP): the twin at D = S⁻¹ agrees to
    1e-3 and is not below it; S = I gives the paper's figure, and structured ≥ paper."""
    name, loop, L = robust_case
    sm = structured_margin(loop, L, multiplier=multiplier)
    assert sm.verified and sm.value > 0, sm.note
    assert sm.solves <= 16, sm.note
    S = sm.dscale
    assert np.all(np.diag(S) > 0) and np.all(S == np.diag(np.diag(S)))
    W = None if sm.sector_weight is None else np.linalg.inv(sm.sector_weight)
    lp = loop.lure(L)  # unbalanced: the twin is a property of the loop
    twin = allowable_uncertainty_frequency(lp, D=np.linalg.inv(S), W=W).value
    assert rel(sm.value, twin) < 1e-3, (name, sm.value, twin)
    assert twin >= sm.value * (1 - 1e-6)
    own = own_gamma(lp, own_response(lp, dense()), np.linalg.inv(S), W)
    assert rel(sm.value, own) < 1e-3, (name, sm.value, own)
    # the bracket and the cap of any diagonal-Δ̃ certificate
    assert sm.value <= sm.upper <= structured_cap(loop.lure(L)) * (1 + 1e-9)
    paper = allowable_uncertainty(loop, L, multiplier=multiplier)
    # allowable_uncertainty certifies just below the exact twin (aw.core.analysis.NEAR_TWIN: up to
    # 5e-5 below), the structured routine optimises: both to the solver's accuracy
    assert rel(sm.paper, paper.value) < 1e-4
    assert sm.value >= paper.value * (1 - 1e-4)
    if multiplier == "paper":
        forced = lure_allowable_uncertainty(loop.balanced.loop.lure(L), name="S = I",
                                            check_name="D-scaled LMI, S = I",
                                            dscale=np.eye(loop.m))
        assert forced.verified and rel(forced.value, paper.value) < 1e-4  # see above
    else:
        assert S[0, 0] == 1.0  # the relaxed multiplier's normalisation


def test_dscales_strictly_help_against_brute_force():
    """One-way coupled plant, nominal AW gain: the structured γ exceeds the paper's by far
    more than 5 %, and also the best *scalar* scaling D = c I — the channel-by-channel
    scaling is what helps. The brute-force twin maximises the frequency-domain γ(D) over
    D = diag(d1, d2) (a grid, then Nelder–Mead from its best point; two parameters, not one:
    with the sector weight fixed to I the size of D matters too); it must meet the LMI
    optimum within 1e-2 and, being a value of exact fixed-D conditions, not exceed it."""
    loop = triangular_loop(2.0)
    L = nominal_design(loop).L
    sm = structured_margin(loop, L)
    paper = allowable_uncertainty(loop, L).value
    assert sm.verified
    assert sm.value > 1.05 * paper, (sm.value, paper)
    lp = loop.lure(L)
    G = own_response(lp, dense(points=1500))

    def gamma(logd):
        return own_gamma(lp, G, np.diag(10.0 ** np.asarray(logd)))

    scalar = max(gamma([a, a]) for a in np.linspace(-3, 3, 241))
    assert sm.value > 1.05 * scalar, (sm.value, scalar)
    axis = np.linspace(-2, 2, 9)
    vals = np.array([[gamma([a, b]) for b in axis] for a in axis])
    i, j = np.unravel_index(vals.argmax(), vals.shape)
    res = scipy.optimize.minimize(lambda x: -gamma(x), [axis[i], axis[j]],
                                  method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-8})
    brute = max(-res.fun, vals.max())
    assert rel(brute, sm.value) < 1e-2, (brute, sm.value)
    assert brute <= sm.value * (1 + 1e-3)
    # the relaxed multiplier with D-scales certifies more than any full-block certificate can
    smr = structured_margin(loop, L, multiplier="relaxed")
    assert smr.verified and smr.value > small_gain_margin(loop, L)


def test_structured_design_improves_its_objective():
    """D–L iteration: verified design; its margin is the analysis of its gain (≥ the γ of its
    own design LMI); the objective α1/γ² + α2 γ_p² is no worse than the paper's robust
    design scored the same way."""
    loop = triangular_loop(2.0)
    d, sm = structured_design(loop, iterations=3)
    assert d.verified and sm.verified
    assert sm.value >= d.gamma_certified * (1 - 1e-6)
    fresh = structured_margin(loop, d.L)
    assert rel(sm.value, fresh.value) < 1e-3
    d0 = robust_design(loop)
    sm0 = structured_margin(loop, d0.L)
    J = 1 / sm.value**2 + d.h2_bound**2
    J0 = 1 / sm0.value**2 + d0.h2_bound**2
    assert J <= J0 * (1 + 1e-6), (J, J0)
    assert d.h2_bound >= float(control.norm(mismatch_system(loop, d.L), p=2)) * (1 - 1e-9)


def test_structured_design_where_the_paper_design_is_infeasible():
    """Strong one-way coupling (b = 10): no static gain reaches a full-block small-gain
    margin above 1, so (22) with S = I is infeasible (book appendix, app-multiplier); the
    D-scaled design still certifies a diagonal Δ̃, which its twin at the returned scaling
    confirms, where the paper's multiplier certifies nothing for that gain."""
    from aw.core.synthesis import best_small_gain
    from aw.errors import LMIInfeasibleError

    loop = triangular_loop(10.0)
    assert best_small_gain(loop)[0] < 1.0
    with pytest.raises(LMIInfeasibleError):
        robust_design(loop)
    d, sm = structured_design(loop)
    assert d.verified and sm.verified and sm.value > 0.3, sm.note
    twin = allowable_uncertainty_frequency(loop.lure(d.L), D=np.linalg.inv(sm.dscale)).value
    assert rel(sm.value, twin) < 1e-3
    assert allowable_uncertainty(loop, d.L).value < sm.value


# ------------------------------------------------------------------------------ known actuator


def parts_map(loop, L, actuator, omegas) -> np.ndarray:
    """w → z2 of Fig. 4 from the parts: ``uc = Ke e + Ka a``, ``e = −P up``,
    ``up = H uc − w``, ``a = up − uc`` (the AW input), ``z2 = H uc``, hence
    ``(I + Ke P H + Ka (I − H)) uc = (Ke P − Ka) w``."""
    P = ss_eval(loop.plant, omegas)
    Ke = ss_eval(loop.controller, omegas)
    Ka = ss_eval(control.ss(loop.Ac, L, loop.Cc, np.zeros((loop.m, loop.m))), omegas)
    H = ss_eval(actuator, omegas)
    eye = np.eye(loop.m)
    lhs = eye + Ke @ P @ H + Ka @ (eye - H)
    return H @ np.linalg.solve(lhs, Ke @ P - Ka)


def own_circle_peak(loop, L, actuator) -> float:
    """sup over a dense grid (refined around its best points) of λmax(K G + G* K)."""
    K = loop.sector

    def f(w):
        G = parts_map(loop, L, actuator, np.atleast_1d(w))
        return np.linalg.eigvalsh(K @ G + herm(G) @ K).max(axis=1)

    grid = np.logspace(-6, 4, 10000)  # ω > 0: the controllers integrate
    vals = f(grid)
    best = vals.max()
    for idx in np.argsort(-vals)[:3]:
        lo, hi = grid[max(idx - 1, 0)], grid[min(idx + 1, grid.size - 1)]
        r = scipy.optimize.minimize_scalar(lambda w: -f(w)[0], bounds=(lo, hi),
                                           method="bounded", options={"xatol": 1e-12})
        best = max(best, -r.fun)
    return float(best)


ACTUATOR_CASES = {
    # (loop, design, ωn, ζ, certified by the paper's multiplier)
    "servo-fast": (servo_loop, robust_design, 50.0, 0.7, True),
    # slower and less damped: the unsaturated loop stays stable (ωn = 10, ζ ≤ 0.3 or
    # ωn ≤ 25, ζ ≤ 0.2 destabilise it), the circle test fails
    "servo-slower": (servo_loop, robust_design, 10.0, 0.5, False),
    "distillation": (distillation_loop, robust_design, 3.0, 0.3, True),
}


@pytest.fixture(scope="module", params=sorted(ACTUATOR_CASES))
def actuator_case(request):
    make, design, wn, zeta, expected = ACTUATOR_CASES[request.param]
    loop = make()
    return request.param, loop, design(loop).L, lowpass(wn, zeta, loop.m), expected


def test_with_actuator_map_equals_the_parts(actuator_case):
    _, loop, L, act, _ = actuator_case
    lp = loop.with_actuator(L, act)
    omegas = np.array([1e-3, 0.03, 0.5, 1.0, 2.7, 10.0, 49.0, 300.0])
    G = ss_eval(control.ss(lp.A, lp.B2, lp.C2, lp.D22), omegas)
    ref = parts_map(loop, L, act, omegas)
    np.testing.assert_allclose(G, ref, rtol=1e-8, atol=1e-10 * np.abs(ref).max())


def test_with_actuator_map_equals_interconnect():
    """The same map through control.interconnect of plant, AW controller [e; a] → uc and
    actuator, with w an external input."""
    loop = servo_loop()
    L = robust_design(loop).L
    act = lowpass(10.0, 0.5)
    m, p = loop.m, loop.p
    sig = lambda name, k: [f"{name}[{i}]" for i in range(k)]  # noqa: E731
    P = control.ss(loop.Ap, loop.Bp, loop.Cp, 0, inputs=sig("up", m), outputs=sig("y", p))
    Kaw = control.ss(loop.Ac, np.hstack([loop.Bc, L]), loop.Cc,
                     np.hstack([loop.Dc, np.zeros((m, m))]),
                     inputs=sig("e", p) + sig("a", m), outputs=sig("uc", m))
    H = control.ss(act.A, act.B, act.C, act.D, inputs=sig("uc", m), outputs=sig("z2", m))
    e = control.summing_junction(inputs=["-y"], output="e", dimension=p)
    up = control.summing_junction(inputs=["z2", "-w"], output="up", dimension=m)
    a = control.summing_junction(inputs=["up", "-uc"], output="a", dimension=m)
    sys = control.interconnect([P, Kaw, H, e, up, a], inplist=sig("w", m),
                               outlist=sig("z2", m))
    lp = loop.with_actuator(L, act)
    omegas = [1e-3, 0.4, 3.0, 10.0, 80.0]
    np.testing.assert_allclose(ss_eval(control.ss(lp.A, lp.B2, lp.C2, lp.D22), omegas),
                               ss_eval(sys, omegas), rtol=1e-8, atol=1e-12)


def test_known_actuator_margin_equals_direct_circle_test(actuator_case):
    name, loop, L, act, expected = actuator_case
    v = known_actuator(loop, L, act)
    own = own_circle_peak(loop, L, act) - 2.0
    assert np.isfinite(v.margin)
    assert rel(v.margin, own) < 1e-3, (name, v.margin, own)
    # the paper's multiplier: certified ⇔ the frequency-domain circle test holds
    assert (v.circle is not None) == (own < 0) == expected, (name, own)
    assert v.certified >= (v.circle is not None)


# ------------------------------------------------------------------------------ weights

# a first-order high-pass c s / (s + p) per channel that covers Δ̃ = H − 1 of the actuator
# ωn = 50 rad/s, ζ = 0.7 (checked exactly in test_weighted_certifies_where_norm_bound_cannot)
WN, ZETA, WC, WP = 50.0, 0.7, 1.31, 10.0


def highpass(c: float = WC, p: float = WP, m: int = 2) -> control.StateSpace:
    return diagonal([c, 0.0], [1.0, p], m)


@pytest.fixture(scope="module")
def servo_robust():
    loop = servo_loop()
    return loop, robust_design(loop).L


def test_with_weight_channel_is_w_times_the_old_one(servo_robust):
    loop, L = servo_robust
    W = diagonal([2.0, 1.0], [1.0, 5.0])
    lp = loop.lure(L)
    lw = lp.with_weight(W)
    omegas = np.array([0.0, 0.1, 1.0, 4.0, 30.0])
    Gw = ss_eval(control.ss(lw.A, np.hstack([lw.B1, lw.B2]), lw.C1, 0), omegas)
    G = ss_eval(control.ss(lp.A, np.hstack([lp.B1, lp.B2]), lp.C1, 0), omegas)
    Wj = tf_eval([2.0, 1.0], [1.0, 5.0], 1j * omegas)[:, None, None]
    np.testing.assert_allclose(Gw, Wj * G, rtol=1e-9, atol=1e-12)
    # the dead-zone input and the performance output do not see the weight
    for C, C0 in ((lw.C2, lp.C2), (lw.Cz, lp.Cz)):
        np.testing.assert_allclose(ss_eval(control.ss(lw.A, np.hstack([lw.B1, lw.B2]), C, 0),
                                           omegas),
                                   ss_eval(control.ss(lp.A, np.hstack([lp.B1, lp.B2]), C0, 0),
                                           omegas), rtol=1e-9, atol=1e-12)


def test_weighted_analysis_against_its_twin_and_scaling(servo_robust):
    loop, L = servo_robust
    W = highpass()
    k = allowable_uncertainty(loop, L, weight=W)
    assert k.verified
    lw = loop.lure(L).with_weight(W)
    twin = allowable_uncertainty_frequency(lw).value
    assert rel(k.value, twin) < 1e-3
    assert rel(k.value, own_gamma(lw, own_response(lw, dense()), np.eye(2))) < 1e-3
    for c in (2.5, 0.4):
        kc = allowable_uncertainty(loop, L, weight=highpass(c * WC, WP))
        assert rel(kc.value, k.value / c) < 1e-4, (c, kc.value, k.value / c)


def covers(c: float, p: float, wn: float, zeta: float) -> bool:
    """|c jω/(jω + p)| ≥ |H(jω) − 1| for every ω ≥ 0, exactly. With x = ω² and a = 4ζ²:
    |W|² = c² x/(x + p²), |Δ̃|² = (x² + a ωn² x)/(x² + (a − 2) ωn² x + ωn⁴) (book appendix,
    app-bench-assumptions); after the common factor x the difference has the sign of
    q(x) = c² (x² + (a − 2) ωn² x + ωn⁴) − (x + a ωn²)(x + p²), to be ≥ 0 on x ≥ 0."""
    a = 4.0 * zeta**2
    q = (np.polynomial.Polynomial([wn**4, (a - 2.0) * wn**2, 1.0]) * c**2
         - np.polynomial.Polynomial([a * wn**2, 1.0]) * np.polynomial.Polynomial([p**2, 1.0]))
    if q(0.0) < 0 or q.coef[-1] < 0:
        return False
    roots = q.roots()
    real = roots[np.abs(roots.imag) < 1e-9].real
    crossings = real[real > 0]
    return bool(np.all(q(crossings + 1e-6 * (1 + crossings)) >= 0)
                and np.all(q(np.maximum(crossings - 1e-6 * (1 + crossings), 0)) >= 0))


def test_weighted_certifies_where_norm_bound_cannot(servo_robust):
    """The weight covers the actuator ωn = 50, ζ = 0.7 (exactly, and on a dense grid through
    the peak) and certifies it (k ≥ 1), while the unweighted description cannot: γ is below
    ‖Δ_act − I‖∞ ≥ 1."""
    loop, L = servo_robust
    assert covers(WC, WP, WN, ZETA)
    assert not covers(WC, 20.0, WN, ZETA)  # the exact check can fail
    w = np.logspace(-3, 5, 100001)
    dt = np.abs(tf_eval([WN**2], [1.0, 2 * ZETA * WN, WN**2], 1j * w) - 1.0)
    assert np.all(np.abs(tf_eval([WC, 0.0], [1.0, WP], 1j * w)) >= dt)
    act = lowpass(WN, ZETA)
    peak = float(control.linfnorm(act - control.ss([], [], [], np.eye(2)))[0])
    assert peak >= 1.0
    gamma = allowable_uncertainty(loop, L).value
    assert gamma < peak
    k = allowable_uncertainty(loop, L, weight=highpass())
    assert k.verified and k.value >= 1.0, k.value
    # diagonal δ: D-scales on the weighted channel certify at least as much
    sm = structured_margin(loop, L, weight=highpass())
    assert sm.verified and sm.value >= k.value * (1 - 1e-6)


def test_weighted_robust_design(servo_robust):
    loop, _ = servo_robust
    W = highpass()
    d = robust_design(loop, weight=W)
    assert d.verified
    k = allowable_uncertainty(loop, d.L, weight=W).value
    assert d.gamma_certified <= k * (1 + 1e-4)
    assert d.gamma_certified >= k * (1 - 1e-3)
    assert d.h2_bound >= float(control.norm(mismatch_system(loop, d.L), p=2)) * (1 - 1e-9)
