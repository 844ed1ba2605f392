"""Tests of aw.core.uio: the unknown input observer of Section VI (eqs. 24–28,
``aw.core.uio.observer``)
and the stability of the loop it closes (Fig. 5, ``aw.core.uio.extended``) with the robust AW gain
of (22) fixed.

Independent checks: the extended Lur'e loop against a direct simulation of the loop with
the UIO (``aw.sim.simulate_system`` with ``estimator=``), the LMI margin against its
solver-free KYP twin (``aw.core.frequency`` on ``extended_loop(...)``), and the limit of a very
fast observer against the measured-input margin of ``aw.core.analysis.allowable_uncertainty``.
"""

from __future__ import annotations

import functools

import control
import cvxpy as cp
import numpy as np
import pytest

from aw.core import uio as ob
from aw.core.analysis import allowable_uncertainty
from aw.core.frequency import (
    allowable_uncertainty_frequency,
    robust_condition,
    sector_margin_frequency,
)
from aw.core.lmi import conditions
from aw.core.lmi.certificate import check_matrix
from aw.core.synthesis import robust_design
from aw.errors import AWInputError, UnstablePlantError
from aw.examples import servo_loop, servo_system
from aw.sim import simulate_system


@functools.lru_cache(maxsize=1)
def servo():
    loop = servo_loop()
    return loop, robust_design(loop, alpha=(1.0, 1e-3)).L


def plant_matrices():
    plant, _, _ = servo_system()
    return np.asarray(plant.A), np.asarray(plant.B), np.asarray(plant.C)


# ------------------------------------------------------------------------- design (24)–(28)


def test_extended_plant_structure():
    Ap, Bp, Cp = plant_matrices()
    A_ext, C_ext, C_up = ob.extended_plant(Ap, Bp, Cp)
    assert A_ext.shape == (6, 6) and C_ext.shape == (2, 6) and C_up.shape == (2, 6)
    np.testing.assert_array_equal(A_ext[:4, :4], Ap)
    np.testing.assert_array_equal(A_ext[:4, 4:], Bp)
    np.testing.assert_array_equal(A_ext[4:], 0.0)
    np.testing.assert_array_equal(C_ext, np.hstack([Cp, np.zeros((2, 2))]))
    np.testing.assert_array_equal(C_up, np.hstack([np.zeros((2, 4)), np.eye(2)]))


def test_poles_are_the_error_dynamics_and_estimator_realises_26():
    Ap, Bp, Cp = plant_matrices()
    uio = ob.design_uio(Ap, Bp, Cp)
    want = np.linalg.eigvals(uio.A_ext - uio.L_uio @ uio.C_ext)
    np.testing.assert_allclose(np.sort_complex(uio.poles), np.sort_complex(want), rtol=1e-10)
    assert np.all(uio.poles.real < 0)
    est = uio.estimator()
    assert (est.ninputs, est.noutputs, est.nstates) == (2, 2, 6)
    np.testing.assert_allclose(est.A, uio.A_ext - uio.L_uio @ uio.C_ext)
    np.testing.assert_allclose(est.B, uio.L_uio)
    np.testing.assert_allclose(est.C, uio.C_up)
    # L_uio is the Kalman gain P C_extᵀ RN⁻¹ of the filter Riccati equation
    QN = np.diag([1.0] * 4 + [1e4] * 2)
    Lk, _, _ = control.lqe(uio.A_ext, np.eye(6), uio.C_ext, QN, np.eye(2), method="scipy")
    np.testing.assert_allclose(uio.L_uio, Lk, rtol=1e-8)


def test_estimate_converges_to_constant_input():
    """Eq. (27)–(28): for a constant up the estimate û_p converges to up."""
    Ap, Bp, Cp = plant_matrices()
    uio = ob.design_uio(Ap, Bp, Cp)
    tau = 1.0 / np.min(-uio.poles.real)  # slowest observer time constant
    t = np.linspace(0.0, 12.0 * tau, 6001)
    u = np.array([0.7, -0.4])
    plant = control.ss(Ap, Bp, Cp, np.zeros((2, 2)))
    y = control.forced_response(plant, t, np.tile(u[:, None], (1, t.size))).outputs
    uh = control.forced_response(uio.estimator(), t, y).outputs
    err = np.abs(uh[:, -1] - u)
    assert np.all(err < 1e-3 * np.abs(u)), err
    assert np.abs(uh[:, 0] - u).max() > 0.1  # it does start from a wrong estimate (zero)


def _settling_time(uio: ob.UIO, tol: float = 0.02) -> float:
    """Time after which every entry of the step response up → û_p stays within tol."""
    Ap, Bp, Cp = plant_matrices()
    sysu = uio.input_estimate_system(Ap, Bp, Cp)
    t = np.linspace(0.0, 20.0, 20001)
    resp = control.step_response(sysu, t).outputs  # (out, in, time)
    target = np.eye(2)[:, :, None]
    bad = np.any(np.abs(resp - target) > tol, axis=(0, 1))
    return float(t[np.flatnonzero(bad).max() + 1]) if bad.any() else 0.0


def test_larger_input_noise_gives_faster_input_estimate():
    Ap, Bp, Cp = plant_matrices()
    uios = [ob.design_uio(Ap, Bp, Cp, input_noise=q) for q in (1e2, 1e4, 1e6)]
    fastest = [np.abs(u.poles).max() for u in uios]
    assert fastest[0] < fastest[1] < fastest[2]
    settle = [_settling_time(u) for u in uios]
    assert settle[0] > settle[1] > settle[2], settle
    # only the ratio to the measurement noise matters
    scaled = ob.design_uio(Ap, Bp, Cp, input_noise=1e6, state_noise=100.0,
                           measurement_noise=100.0)
    np.testing.assert_allclose(scaled.L_uio, uios[1].L_uio, rtol=1e-8)


# ------------------------------------------------------------------------- bad inputs


def test_undetectable_extended_pair_transmission_zero_at_zero():
    """A singular DC gain (transmission zero at s = 0): a constant input in its null
    direction does not show in y, so (A_ext, C_ext) is not detectable."""
    Ap = -np.diag([1.0, 2.0])
    Bp = np.array([[1.0, 1.0], [2.0, 2.0]])  # both inputs act alike: DC gain rank 1
    Cp = np.eye(2)
    with pytest.raises(AWInputError, match=r"not detectable.*s = 0.*transmission zero"):
        ob.design_uio(Ap, Bp, Cp)
    with pytest.raises(AWInputError, match=r"only 1 outputs"):
        ob.design_uio(Ap, np.eye(2), np.array([[1.0, 0.0]]))
    # an unstable plant mode that y does not see
    with pytest.raises(AWInputError, match=r"mode λ = 0.5 .*unobservable"):
        ob.design_uio(np.diag([-1.0, 0.5]), np.array([[1.0], [1.0]]), np.array([[1.0, 0.0]]))
    # the detectable counterpart passes
    ob.design_uio(Ap, np.array([[1.0, 0.0], [0.0, 2.0]]), Cp)


@pytest.mark.parametrize("kwargs, match", [
    ({"input_noise": 0.0}, "input_noise must be a finite positive"),
    ({"input_noise": -1.0}, "input_noise must be a finite positive"),
    ({"state_noise": float("nan")}, "state_noise must be a finite positive"),
    ({"measurement_noise": 0.0}, "measurement_noise must be a finite positive"),
    ({"input_noise": "a lot"}, "input_noise must be a positive number"),
])
def test_bad_noise_weights(kwargs, match):
    Ap, Bp, Cp = plant_matrices()
    with pytest.raises(AWInputError, match=match):
        ob.design_uio(Ap, Bp, Cp, **kwargs)


def test_bad_shapes_and_nan():
    Ap, Bp, Cp = plant_matrices()
    with pytest.raises(AWInputError, match="Bp"):
        ob.design_uio(Ap, Bp[:3], Cp)
    with pytest.raises(AWInputError, match="Cp"):
        ob.design_uio(Ap, Bp, Cp[:, :3])
    with pytest.raises(AWInputError, match="square"):
        ob.design_uio(Ap[:3], Bp, Cp)
    bad = Ap.copy()
    bad[1, 2] = np.nan
    with pytest.raises(AWInputError, match="non-finite"):
        ob.design_uio(bad, Bp, Cp)
    loop, L = servo()
    other = ob.design_uio(-np.eye(1), np.ones((1, 1)), np.ones((1, 1)))
    with pytest.raises(AWInputError, match="UIO is for a plant"):
        ob.extended_loop(loop, L, other)
    with pytest.raises(AWInputError, match="AW gain L"):
        ob.extended_loop(loop, L[:3], ob.design_uio(loop.Ap, loop.Bp, loop.Cp))


# ------------------------------------------------------------------------- extended loop


def test_extended_loop_matrices_match_the_simulator():
    """The linear part of the loop with the UIO, as assembled by simulate_system, has the
    state matrix A of the derivation (same state order [xp; xc; x̂], no saturation)."""
    loop, L = servo()
    uio = ob.design_uio(loop.Ap, loop.Bp, loop.Cp, input_noise=1e12)
    lp = ob.extended_loop(loop, L, uio)
    A, B1, B2, C = lp.A, lp.B1, lp.B2, lp.C1
    plant, controller, _ = servo_system()
    x0 = np.zeros(A.shape[0])  # simulate_system starts the controller at 0
    x0[[0, 2, 11, 15]] = [0.3, -0.2, 0.1, 0.05]
    dt = 1e-3
    res = simulate_system(plant, controller, None, reference=np.zeros(2), duration=2.0, L=L,
                          estimator=uio.estimator(), x0_plant=x0[:4], x0_estimator=x0[10:],
                          dt=dt, output_dt=dt)
    lin = control.ss(A, np.zeros((A.shape[0], 1)), np.vstack([C, np.eye(A.shape[0])]), 0.0)
    out = control.forced_response(lin, res.t, 0.0, X0=x0).outputs
    uc, x = out[:2], out[2:]
    np.testing.assert_allclose(res.u_c.T, uc, atol=1e-6 * np.abs(uc).max())
    np.testing.assert_allclose(res.x_c.T, x[4:10], atol=1e-6 * np.abs(x[4:10]).max())
    np.testing.assert_allclose(res.u_hat.T, uio.C_up @ x[10:], atol=1e-6 * np.abs(x[10:]).max())
    assert np.abs(x[4:10]).max() > 1e-2  # the AW term via û_p did drive the controller
    # (w1, w2) enter only through the plant input up = uc + w1 − w2
    np.testing.assert_array_equal(B1[:4], loop.Bp)
    np.testing.assert_array_equal(B1[4:], 0.0)
    np.testing.assert_array_equal(B2, -B1)
    # the Lur'e form of eq. (16): the dead-zone sees z1 + w1, the performance output is xc
    np.testing.assert_array_equal(lp.C2, C)
    np.testing.assert_array_equal(lp.D21, np.eye(2))
    np.testing.assert_array_equal(lp.D22, np.zeros((2, 2)))
    np.testing.assert_array_equal(lp.Cz, np.hstack([np.zeros((6, 4)), np.eye(6),
                                                    np.zeros((6, 6))]))
    np.testing.assert_array_equal(lp.sector, loop.sector)
    assert lp.states == (("plant", 4), ("controller", 6), ("observer", 6))


def test_unstable_extended_loop_is_reported():
    """A slow UIO in the AW path destabilises the servo loop with the robust L (even without
    saturation): a clear UnstablePlantError, not a silent zero margin."""
    loop, L = servo()
    uio = ob.design_uio(loop.Ap, loop.Bp, loop.Cp, input_noise=1e4)
    with pytest.raises(UnstablePlantError, match=r"unsaturated extended loop .* not Hurwitz"):
        ob.extended_loop_margin(loop, L, uio)
    with pytest.raises(UnstablePlantError, match=r"unsaturated extended loop .* not Hurwitz"):
        ob.extended_loop(loop, L, uio)


def test_extended_margin_certificate_and_frequency_twin():
    loop, L = servo()
    uio = ob.design_uio(loop.Ap, loop.Bp, loop.Cp, input_noise=1e12)
    mg = ob.extended_loop_margin(loop, L, uio)
    assert mg.verified and mg.value > 0
    assert all(c.passed for c in mg.certificate.checks)
    lp = ob.extended_loop(loop, L, uio)
    fr = allowable_uncertainty_frequency(lp)
    assert abs(mg.value - fr.value) <= 1e-3 * fr.value, (mg.value, fr.value)
    # the frequency condition at γ slightly above the LMI value fails somewhere (tightness)
    w = np.array([fr.omega])
    assert robust_condition(lp, w)[0] < 1.01 * mg.value
    # independently verify the certificate: a feasible X in the original coordinates
    ext, T, method = ob.balanced_extended_loop(lp)
    assert method == "square-root balancing"
    n, m = ext.n, ext.m
    X = cp.Variable((n, n), symmetric=True)
    gd = 1.0 / (0.99 * mg.value) ** 2
    F = conditions.robust_lmi(ext, X, gd, cp.bmat)
    cp.Problem(cp.Minimize(0), [(F + F.T) / 2 << -1e-6 * np.eye(n + 3 * m),
                                X >> 1e-6 * np.eye(n)]).solve(solver=cp.CLARABEL)
    Xo = T @ X.value @ T.T  # back to x = T x̃: X → T X Tᵀ
    Fo = conditions.robust_lmi(lp, Xo, gd, np.block)
    assert check_matrix("robust LMI, original coordinates", Fo, "<0", 0.0).value < 0
    assert check_matrix("X > 0", Xo, ">0", 0.0).value > 0


def test_fast_observer_approaches_measured_input_margin():
    """û_p → up as the UIO gets faster, so the loop of Fig. 5 tends to that of Fig. 4.

    The mismatch between the two loops is the AW term L (û_p − up), i.e. L times the
    estimation error, whose transfer from up falls like ω/ω_obs below the observer bandwidth
    ω_obs; at the critical frequency of the servo loop (≈ 5 rad/s) it is ≈ 5 % for the
    ≈ 100–280 rad/s input-estimate poles of input_noise = 1e14 (the poles grow like
    q^(1/6): relative degree 3 through the integrator), so γ is within 20 % there and the gap
    shrinks monotonically as q grows. This needs a minimum-phase plant (the servo plant is):
    see the next test for what a right-half-plane zero does.
    """
    loop, L = servo()
    measured = allowable_uncertainty(loop, L).value
    values = []
    for q in (1e10, 1e12, 1e14):
        uio = ob.design_uio(loop.Ap, loop.Bp, loop.Cp, input_noise=q)
        values.append(ob.extended_loop_margin(loop, L, uio).value)
    assert values[0] < values[1] < values[2] <= measured * 1.001, (values, measured)
    assert values[2] > 0.8 * measured, (values, measured)


def test_nominal_circle_test_of_extended_loop():
    loop, L = servo()
    fast = ob.design_uio(loop.Ap, loop.Bp, loop.Cp, input_noise=1e12)
    cert = ob.extended_loop_stable_nominal(loop, L, fast)
    assert cert is not None and cert.verified
    assert sector_margin_frequency(ob.extended_loop(loop, L, fast)).value > 1.0
    # a slower observer: the saturated loop is no longer certified by (11), as its KYP twin
    # (κ* < 1) confirms
    slow = ob.design_uio(loop.Ap, loop.Bp, loop.Cp, input_noise=1e2)
    assert ob.extended_loop_stable_nominal(loop, L, slow) is None
    assert sector_margin_frequency(ob.extended_loop(loop, L, slow)).value < 1.0


def test_nonminimum_phase_plant_limits_the_input_estimate():
    """A right-half-plane zero of the plant bounds the speed of the input estimate: as
    input_noise grows, one observer pole tends to the mirrored zero (−1 for a zero at +1)
    and up → û_p tends to the all-pass (1 − s)/(1 + s), not to 1. (On the bench the Padé
    zeros of the pedal dead time do this: a fast UIO cannot undo the delay.)"""
    Ap = np.array([[0.0, 1.0], [-2.0, -3.0]])
    Bp = np.array([[0.0], [1.0]])
    Cp = np.array([[1.0, -1.0]])  # (1 − s) / ((s + 1)(s + 2))
    w = 0.5
    allpass = (1 - 1j * w) / (1 + 1j * w)
    gaps = []
    for q in (1e6, 1e10):
        uio = ob.design_uio(Ap, Bp, Cp, input_noise=q)
        assert abs(uio.poles[0] + 1.0) < 1e-4  # slowest pole at the mirrored zero
        H = complex(uio.input_estimate_system(Ap, Bp, Cp)(1j * w))
        gaps.append(abs(H - allpass))
    assert gaps[1] < gaps[0] < 0.05
    assert abs(allpass - 1.0) > 0.4  # far from a perfect estimate at ω = 0.5
