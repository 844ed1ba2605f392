"""The simulator with the direct feedthrough L̃ (aw.sim with ``L_tilde``) against references
that do not share its algebraic-loop solver:

* ``solve_ivp`` (LSODA, tight tolerances) on the loop written from the signal equations,
  with the algebraic loop ``u + L̃ dz(u) = ū`` solved at every right-hand-side call by
  ``scipy.optimize.root`` (a Newton-type method on the nonsmooth equation, started at ū),
  by its closed form for one input, or — with a strictly proper actuator between
  controller and saturation — with no algebraic loop at all (``u_c = (I + L̃)⁻¹ (ū + L̃ u_p)``
  with ``u_p = sat(actuator output)`` known from the state);
* a brute-force enumeration of the saturation patterns for the exact solver itself;
* the re-parametrisation of a diagonal L̃: ``(L (I + D), D)`` is the loop of ``(L, 0)``.
"""

from __future__ import annotations

import itertools

import control
import numpy as np
import pytest
import scipy.optimize
from loops import random_parts
from scipy.integrate import solve_ivp

from aw.errors import AWInputError, DimensionError
from aw.sim import simulate_system
from aw.sim.pwl import PWLSaturation

LOWER = np.array([-0.6, -0.5])
UPPER = np.array([0.8, 0.5])
R = np.array([1.2, -0.9])
T = 12.0
F_FULL = np.array([[0.3, 0.8], [-0.5, 0.1]])  # I + F a P-matrix, not symmetric-definite
L_AW = np.array([[1.5, 0.2], [-0.3, 1.0]])


def parts():
    plant, ctrl = random_parts(4)
    return control.ss(*plant), control.ss(*ctrl)


def dz(u, lo, hi):
    return u - np.clip(u, lo, hi)


def solve_uc(ubar, F, lo, hi):
    """u + F dz(u) = ū by scipy.optimize.root, started at ū."""
    sol = scipy.optimize.root(lambda u: u + F @ dz(u, lo, hi) - ubar, ubar, method="hybr",
                              tol=1e-14)
    assert np.abs(sol.x + F @ dz(sol.x, lo, hi) - ubar).max() < 1e-10
    return sol.x


def reference_run(P, K, L, F, lo, hi, solve=solve_uc, actuator=None):
    """solve_ivp on [xp; xc; xa] with the controller u_c = ū + F (u_p − u_c)."""
    n_p, n_c = P.nstates, K.nstates
    n_a = 0 if actuator is None else actuator.nstates

    def signals(x):
        xp, xc, xa = x[:n_p], x[n_p:n_p + n_c], x[n_p + n_c:]
        y = P.C @ xp
        ubar = K.C @ xc + K.D @ (R - y)
        if actuator is None:
            uc = solve(ubar, F, lo, hi)
            up = np.clip(uc, lo, hi)
        else:  # strictly proper actuator: u_p from the state, u_c explicit
            up = np.clip(actuator.C @ xa, lo, hi)
            uc = np.linalg.solve(np.eye(2) + F, ubar + F @ up)
        return y, uc, up, xp, xc, xa

    def rhs(t, x):
        y, uc, up, xp, xc, xa = signals(x)
        parts = [P.A @ xp + P.B @ up, K.A @ xc + K.B @ (R - y) + L @ (up - uc)]
        if actuator is not None:
            parts.append(actuator.A @ xa + actuator.B @ uc)
        return np.concatenate(parts)

    t = np.linspace(0.0, T, 1201)
    sol = solve_ivp(rhs, (0.0, T), np.zeros(n_p + n_c + n_a), method="LSODA", t_eval=t,
                    rtol=1e-10, atol=1e-12, max_step=0.01)
    sig = [signals(x) for x in sol.y.T]
    return {"y": np.array([s[0] for s in sig]), "u_c": np.array([s[1] for s in sig]),
            "u_p": np.array([s[2] for s in sig])}


def rel_err(a, b):
    return float((np.abs(a - b).max(axis=0) / np.maximum(np.ptp(b, axis=0), 1e-9)).max())


def test_full_feedthrough_matches_solve_ivp():
    P, K = parts()
    res = simulate_system(P, K, (LOWER, UPPER), reference=R, duration=T, L=L_AW,
                          L_tilde=F_FULL, output_dt=0.01)
    ref = reference_run(P, K, L_AW, F_FULL, LOWER, UPPER)
    assert np.any(np.abs(res.u_c - res.u_p) > 0.1)  # the saturation is active
    for k in ("y", "u_c", "u_p"):
        assert rel_err(getattr(res, k), ref[k]) < 1e-3, k


def test_scalar_feedthrough_matches_closed_form():
    P = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    K = control.ss([[0.0]], [[2.0]], [[1.0]], [[1.5]])
    lo, hi, l = np.array([-0.4]), np.array([0.4]), 1.5

    def closed(ubar, F, lo, hi):  # u + l dz(u) = ū, l > −1
        u = ubar.copy()
        u[ubar > hi] = (ubar[ubar > hi] + l * hi[ubar > hi]) / (1 + l)
        u[ubar < lo] = (ubar[ubar < lo] + l * lo[ubar < lo]) / (1 + l)
        return u

    global R
    saved, R = R, np.array([1.0])
    try:
        res = simulate_system(P, K, (lo, hi), reference=R, duration=T, L=[[0.8]],
                              L_tilde=[[l]], output_dt=0.01)
        ref = reference_run(P, K, np.array([[0.8]]), np.array([[l]]), lo, hi, solve=closed)
    finally:
        R = saved
    for k in ("y", "u_c", "u_p"):
        assert rel_err(getattr(res, k), ref[k]) < 1e-3, k


def actuator_31():
    def lowpass(w):
        return control.ss([[0.0, 1.0], [-w * w, -0.8 * w]], [[0.0], [w * w]], [[1.0, 0.0]],
                          [[0.0]])
    return control.append(lowpass(50.0), lowpass(80.0))


def test_feedthrough_with_actuator_matches_solve_ivp():
    P, K = parts()
    act = actuator_31()
    res = simulate_system(P, K, (LOWER, UPPER), reference=R, duration=T, L=L_AW,
                          L_tilde=F_FULL, actuator=act, output_dt=0.01)
    ref = reference_run(P, K, L_AW, F_FULL, LOWER, UPPER, actuator=act)
    for k in ("y", "u_c", "u_p"):
        assert rel_err(getattr(res, k), ref[k]) < 1e-3, k


def test_diagonal_feedthrough_is_a_rescaled_gain():
    P, K = parts()
    D = np.diag([0.7, -0.4])
    a = simulate_system(P, K, (LOWER, UPPER), reference=R, duration=T, L=L_AW,
                        output_dt=0.01)
    b = simulate_system(P, K, (LOWER, UPPER), reference=R, duration=T,
                        L=L_AW @ (np.eye(2) + D), L_tilde=D, output_dt=0.01)
    for k in ("y", "u_p", "x_c"):
        assert np.abs(getattr(a, k) - getattr(b, k)).max() < 1e-9, k
    # the commands differ: u_c − u_p = (I + D)⁻¹ (ū − sat(ū))
    assert np.abs(a.u_c - b.u_c).max() > 0.05


def test_traces_satisfy_the_algebraic_loop_and_zero_is_no_feedthrough():
    P, K = parts()
    res = simulate_system(P, K, (LOWER, UPPER), reference=R, duration=T, L=L_AW,
                          L_tilde=F_FULL, output_dt=0.01)
    ubar = res.x_c @ K.C.T + (res.r - res.y) @ K.D.T
    assert np.abs(res.u_c - ubar - (res.u_p - res.u_c) @ F_FULL.T).max() < 1e-12
    assert np.abs(res.u_p - np.clip(res.u_c, LOWER, UPPER)).max() < 1e-12
    a = simulate_system(P, K, (LOWER, UPPER), reference=R, duration=T, L=L_AW)
    b = simulate_system(P, K, (LOWER, UPPER), reference=R, duration=T, L=L_AW,
                        L_tilde=np.zeros((2, 2)))
    assert np.abs(a.y - b.y).max() < 1e-12 and np.abs(a.u_c - b.u_c).max() < 1e-12


def test_exact_solver_against_enumeration():
    rng = np.random.default_rng(7)
    lo, hi = np.array([-1.0, -0.5, -2.0]), np.array([1.0, 1.5, 0.5])
    F = np.array([[0.2, 0.5, -0.3], [-0.4, 0.1, 0.2], [0.3, -0.2, 0.4]])
    assert min(np.linalg.det((np.eye(3) + F)[np.ix_(S, S)]) for k in (1, 2, 3)
               for S in itertools.combinations(range(3), k)) > 0
    G = np.linalg.solve(np.eye(3) + F, F)
    solve = PWLSaturation(G, lo, hi)
    for _ in range(200):
        v = 3 * rng.standard_normal(3)
        up, _ = solve(v)
        found = []
        for pat in itertools.product((0, 1, -1), repeat=3):
            s = np.array(pat)
            f = np.diag((s == 0).astype(float))
            lim = np.where(s > 0, hi, np.where(s < 0, lo, 0.0))
            u = np.linalg.solve(np.eye(3) - f @ G, f @ v + (np.eye(3) - f) @ lim)
            sv = v + G @ u
            if np.all(np.abs(u - np.clip(sv, lo, hi)) < 1e-10):
                found.append(u)
        assert len(found) >= 1
        assert all(np.abs(u - up).max() < 1e-10 for u in found)


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(L_tilde=[[0.0, 2.0], [2.0, 0.0]]), AWInputError, "P-matrix"),
    (dict(L_tilde=np.ones((3, 3))), DimensionError, "L_tilde"),
    (dict(L_tilde=np.diag([-1.0, 0.0])), AWInputError, "P-matrix"),
    (dict(L_tilde=F_FULL, estimator=control.ss(-np.eye(2), np.eye(2), np.eye(2), 0)),
     AWInputError, "estimator"),
    (dict(L_tilde=np.diag([4.0, 4.0]), actuator=control.ss(-np.eye(2), np.eye(2), np.eye(2),
                                                            2.0 * np.eye(2))),
     AWInputError, "not well posed"),
])
def test_feedthrough_bad_input_raises(kwargs, exc, match):
    P, K = parts()
    with pytest.raises(exc, match=match):
        simulate_system(P, K, (LOWER, UPPER), reference=R, duration=1.0, **kwargs)
