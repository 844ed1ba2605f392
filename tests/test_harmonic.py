"""Harmonic balance of the dead-zone loop (aw.core.harmonic) against independent results: the
describing function against quadrature and the textbook saturation formula, a loop whose
harmonic-balance solution is known in closed form, and the Loeb criterion's verdict on it.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.optimize import brentq

from aw.core.harmonic import (
    balance_residual,
    confirm,
    dead_zone_harmonics,
    harmonic_balance,
    lowpass_actuator,
    worst_actuator,
)
from aw.core.loop import LureLoop
from aw.errors import AWInputError


@pytest.mark.parametrize("a, b, lower, upper", [
    (2.0, 0.3, -1.0, 1.5), (0.5, 1.2, -1.0, 1.0), (5.0, -0.2, -0.4, 2.0),
    (0.3, 0.0, -1.0, 1.0), (10.0, 3.0, -0.5, 0.5)])
def test_dual_input_describing_function_against_quadrature(a, b, lower, upper):
    th = np.linspace(0.0, 2.0 * np.pi, 400_001)
    v = b + a * np.sin(th)
    q = v - np.clip(v, lower, upper)
    n0 = np.trapezoid(q, th) / (2 * np.pi)
    n1 = np.trapezoid(q * np.sin(th), th) / (np.pi * a)
    got = dead_zone_harmonics(a, b, lower, upper)
    assert got[0] == pytest.approx(n0, abs=1e-9) and got[1] == pytest.approx(n1, abs=1e-9)


def _saturation_df(a: float) -> float:
    """The textbook describing function of the unit saturation (a > 1)."""
    return (2 / math.pi) * (math.asin(1 / a) + (1 / a) * math.sqrt(1 - 1 / a**2))


def test_symmetric_dead_zone_is_one_minus_the_saturation():
    for a in (1.2, 2.0, 7.5):
        n0, n1 = dead_zone_harmonics(a, 0.0, -1.0, 1.0)
        assert n0 == pytest.approx(0.0, abs=1e-15)
        assert n1 == pytest.approx(1.0 - _saturation_df(a), rel=1e-12)
    with pytest.raises(AWInputError):
        dead_zone_harmonics(0.0, 0.0, -1.0, 1.0)


def _lure(P: control.StateSpace, copies: int = 1) -> LureLoop:
    A = np.kron(np.eye(copies), P.A)
    B = np.kron(np.eye(copies), P.B)
    C = np.kron(np.eye(copies), P.C)
    n = A.shape[0]
    return LureLoop(A=A, B1=np.zeros((n, 0)), B2=B, C1=np.zeros((0, n)), C2=C,
                    D21=np.zeros((copies, 0)), D22=np.zeros((copies, copies)),
                    sector=np.eye(copies), Cz=np.zeros((1, n)))


def test_the_classic_loop_has_its_closed_form_solution():
    """v = G w, w = dz(v), G = −16/(s+1)³: G(jω) is real at ω = √3, G = 2, so the loop closes
    where the dead-zone's gain is 1/2 — and the orbit is unstable (Loeb: the −1/N locus enters
    the encircled region as the amplitude grows), so a run from it leaves it."""
    lp = _lure(control.ss(control.tf([-16.0], [1.0, 3.0, 3.0, 1.0])))
    lo, hi = np.array([-1.0]), np.array([1.0])
    sols = harmonic_balance(lp, lo, hi)
    a_star = brentq(lambda a: 1.0 - _saturation_df(a) - 0.5, 1.0001, 100.0)
    assert len(sols) == 1
    s = sols[0]
    assert s.omega == pytest.approx(math.sqrt(3.0), rel=1e-8)
    assert s.amplitude[0] == pytest.approx(a_star, rel=1e-8)
    assert abs(s.bias[0]) < 1e-8 and s.saturating[0]
    verdict = confirm(lp, lo, hi, s)
    assert not verdict["persists"] and verdict["grew"]


def test_two_decoupled_copies_give_the_same_frequency():
    lp = _lure(control.ss(control.tf([-16.0], [1.0, 3.0, 3.0, 1.0])), copies=2)
    sols = harmonic_balance(lp, np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    assert sols and all(s.omega == pytest.approx(math.sqrt(3.0), rel=1e-6) for s in sols)


def test_a_loop_whose_gain_never_reaches_one_has_no_limit_cycle():
    """−4/(s+1)³ is real at ω = √3 with G = 1/2 < 1: a dead-zone gain (< 1) cannot close it."""
    lp = _lure(control.ss(control.tf([-4.0], [1.0, 3.0, 3.0, 1.0])))
    assert harmonic_balance(lp, np.array([-1.0]), np.array([1.0])) == []


def test_bad_limits_are_refused():
    lp = _lure(control.ss(control.tf([-4.0], [1.0, 3.0, 3.0, 1.0])))
    with pytest.raises(AWInputError, match="contain 0"):
        harmonic_balance(lp, np.array([0.5]), np.array([1.0]))


def test_balance_residual_is_zero_at_a_solution_and_the_distance_otherwise():
    """At −16/(s+1)³ the loop balances: residual 0. At −4/(s+1)³ it cannot; with b = 0 the
    residual is |1 − N1 G(jω)|, so the smallest one is min over ω and N1 ∈ (0, 1) of that
    distance, computed here on a grid."""
    lo, hi = np.array([-1.0]), np.array([1.0])
    assert balance_residual(_lure(control.ss(control.tf([-16.0], [1.0, 3.0, 3.0, 1.0]))),
                            lo, hi) < 1e-9
    G = control.tf([-4.0], [1.0, 3.0, 3.0, 1.0])
    w = np.logspace(-2, 2, 4001)
    g = np.asarray(G(1j * w)).ravel()
    n = np.linspace(0.0, 1.0, 2001)[:, None]
    distance = np.abs(1.0 - n * g[None, :]).min()
    got = balance_residual(_lure(control.ss(G)), lo, hi)
    assert got == pytest.approx(distance, abs=1e-4)  # the grid's resolution


def test_worst_actuator_searches_the_free_parameter_only():
    """One parameter free (the first channel's ω_n): the search moves only that one and
    returns no more than the residual at either of its starts, the range's geometric centre
    and its low end."""
    from aw.examples import servo_loop

    loop = servo_loop()
    box = ((40.0, 160.0, 0.2, 0.2), (60.0, 60.0, 0.5, 0.5))
    got = worst_actuator(loop, None, box, max_evaluations=3, omegas=4)
    assert 40.0 <= got["wn"][0] <= 160.0 and got["wn"][1] == pytest.approx(60.0)
    assert got["zeta"] == pytest.approx([0.2, 0.5])
    sat = loop.saturation

    def residual(wn0):
        lp = loop.with_actuator(None, lowpass_actuator((wn0, 60.0), (0.2, 0.5)))
        mags = np.abs(np.linalg.eigvals(np.asarray(lp.A, dtype=float)))
        grid = np.logspace(np.log10(mags.min() / 3), np.log10(mags.max() * 3), 4)
        return balance_residual(lp, sat.lower, sat.upper, omegas=grid)

    assert got["residual"] <= min(residual(80.0), residual(40.0)) + 1e-6


def test_worst_actuator_of_a_one_point_family_is_that_actuator():
    """A box with low = high holds one actuator: the search returns it, and its residual is
    balance_residual of the loop with that actuator (the servo loop of aw.examples)."""
    from aw.examples import servo_loop

    loop = servo_loop()
    box = ((40.0, 40.0, 0.2, 0.2), (60.0, 60.0, 0.5, 0.5))
    got = worst_actuator(loop, None, box, max_evaluations=4, omegas=8)
    assert got["wn"] == pytest.approx([40.0, 60.0]) and got["zeta"] == pytest.approx([0.2, 0.5])
    assert got["evaluations"] == 1  # nothing to search
    lp = loop.with_actuator(None, lowpass_actuator((40.0, 60.0), (0.2, 0.5)))
    mags = np.abs(np.linalg.eigvals(np.asarray(lp.A, dtype=float)))
    grid = np.logspace(np.log10(mags.min() / 3), np.log10(mags.max() * 3), 8)
    sat = loop.saturation
    # the same minimisation twice: equal to Newton's convergence (near 0 here, where round-off
    # in the eigenvectors moves the last iterate)
    assert got["residual"] == pytest.approx(
        balance_residual(lp, sat.lower, sat.upper, omegas=grid), abs=1e-6)
    assert got["status"] in ("no prediction", "predicted, refuted", "confirmed")
    with pytest.raises(AWInputError, match="box"):
        worst_actuator(loop, None, ((40.0, 20.0, 0.2, 0.2), (60.0, 60.0, 0.5, 0.5)))
