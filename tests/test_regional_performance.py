"""The regional L2 bound (aw.core.regional.regional_performance): a disturbance of bounded
energy keeps the saturated loop in E(P, δ) and its output within the certified gain —
checked by integrating the nonlinear loop with scipy (an independent integrator), against
the linear loop's H∞ norm for vanishing energy, and for the monotone trade-off."""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from aw.core.loop import assemble_loop
from aw.core.regional import regional_performance
from aw.errors import AWInputError


def _loop():
    """ẋ = x + u + d, y = x, PI controller u = 3 e + 2 ∫e, |u| ≤ 1: unstable at trim."""
    return assemble_loop(([[1.0]], [[1.0]], [[1.0]], [[0.0]]),
                         ([[0.0]], [[1.0]], [[2.0]], [[3.0]]), saturation=([-1.0], [1.0]),
                         stable_plant=False)


def _linear_norm(loop) -> float:
    E = np.vstack([loop.Bp, np.zeros((loop.n - loop.n_plant, loop.m))])
    Cz = np.hstack([loop.Cp, np.zeros((loop.p, loop.n - loop.n_plant))])
    return float(control.linfnorm(control.ss(loop.A, E, Cz, np.zeros((1, 1))))[0])


def test_vanishing_energy_gives_the_linear_loops_gain():
    loop = _loop()
    lin = _linear_norm(loop)
    perf = regional_performance(loop, None, energy=1e-6)
    assert perf.certificate.verified
    # the saturated loop is linear for small disturbances: no bound can be below its gain
    assert perf.gain >= lin * (1 - 1e-4)
    assert perf.gain == pytest.approx(lin, rel=2e-3)


def test_the_bound_does_not_fall_as_the_energy_grows_and_the_design_helps():
    loop = _loop()
    energies = (1e-3, 1e-2, 5e-2)
    none = [regional_performance(loop, None, energy=e).gain for e in energies]
    aw = [regional_performance(loop, design=True, energy=e).gain for e in energies]
    assert all(b >= a * (1 - 1e-5) for a, b in zip(none, none[1:], strict=False))
    assert all(b >= a * (1 - 1e-5) for a, b in zip(aw, aw[1:], strict=False))
    # L = 0 is feasible for the design
    assert all(d <= n * (1 + 1e-5) for d, n in zip(aw, none, strict=True))
    # where the region must reach into the saturation, the designed gain buys a smaller bound
    big = 0.3
    assert (regional_performance(loop, design=True, energy=big).gain
            < 0.9 * regional_performance(loop, None, energy=big).gain)


@pytest.mark.parametrize("design", [False, True])
def test_the_nonlinear_loop_stays_in_the_region_within_the_gain(design):
    loop = _loop()
    energy = 2e-2
    perf = regional_performance(loop, None, energy=energy, design=design)
    L = perf.L
    A, B, C = loop.A, loop.B(L), loop.C
    E = np.vstack([loop.Bp, np.zeros((loop.n - loop.n_plant, loop.m))])
    Cz = np.hstack([loop.Cp, np.zeros((loop.p, loop.n - loop.n_plant))])
    width = 0.5
    amp = np.sqrt(energy / width)  # a pulse of exactly the certified energy

    def d(t):
        return amp if 0.2 <= t < 0.2 + width else 0.0

    def f(t, x):
        v = C @ x
        w = v - np.clip(v, -1.0, 1.0)
        return A @ x + B @ w + E[:, 0] * d(t)

    sol = solve_ivp(f, (0.0, 30.0), np.zeros(loop.n), max_step=1e-3, rtol=1e-9, atol=1e-12)
    X = sol.y
    level = np.einsum("it,ij,jt->t", X, perf.P, X)
    assert level.max() <= energy * (1 + 1e-6)
    z2 = np.trapezoid((Cz @ X)[0] ** 2, sol.t)
    assert z2 <= perf.gain ** 2 * energy * (1 + 1e-3)
    assert np.abs(X[:, -1]).max() < 1e-3  # and it comes back


def test_bad_input_is_refused():
    loop = _loop()
    for e in (0.0, -1.0, float("inf")):
        with pytest.raises(AWInputError, match="energy"):
            regional_performance(loop, None, energy=e)
    with pytest.raises(AWInputError, match="disturbance"):
        regional_performance(loop, None, energy=1.0, disturbance=np.ones((3, 1)))
