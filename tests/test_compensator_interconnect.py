"""A dynamic compensator's saturated loop assembled a second way: python-control's
``interconnect`` of the plant, the controller, the saturation and the compensator, each
written from the interface of ``aw.core.compensator.Compensator`` as the README states it —

    ẋ_aw = A_aw x_aw + B_aw q,   [v1; v2] = C_aw x_aw + D_aw q,   q = u − sat(u),
    ẋc = Ac xc + Bc e + v1,      u = Cc xc + Dc e + v2,            e = r − y,

the plant driven by sat(u) — and integrated by ``control.input_output_response`` (LSODA at
tight tolerances), against ``aw.sim.simulate(loop, compensator=...)``, which assembles the
loop as a static gain on the controller with the compensator's states appended
(``augmented_controller``) and integrates it by its own scheme.

Independent reason for the expected values: the two share no assembly code and no
integrator. The tolerance is the reference's: LSODA at rtol 1e-10 with a step bound of 2 ms
agrees with itself at rtol 1e-11 to 2e-12 of each signal's range on these runs (checked
below at a tenth of the tolerance), and the simulator integrates a linear loop without dead
time exactly (``aw.sim.integrator.located_step``): measured, the two agree to 1e-10 of the
range; 1e-6 leaves room for another BLAS kernel and another LSODA build.
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest

from aw.core.compensator import Compensator, from_augmented_gain, full_order, reduced_model
from aw.examples import servo_loop
from aw.sim import simulate

T = np.round(np.arange(0.0, 10.0 + 1e-9, 0.01), 12)
R = np.array([1.5, -1.0])  # saturates both inputs of the servo loop
RTOL = 1e-6


@pytest.fixture(scope="module")
def loop():
    return servo_loop()


def interconnected(loop, comp: Compensator) -> control.InterconnectedSystem:
    """The loop of the module docstring by ``control.interconnect``: inputs r, outputs
    [y; u; u_p]."""
    p, m, nc = loop.p, loop.m, loop.n_controller
    lo, hi = loop.saturation.lower, loop.saturation.upper
    names = lambda s, n: [f"{s}[{i}]" for i in range(n)]  # noqa: E731
    plant = control.ss(loop.Ap, loop.Bp, loop.Cp, np.zeros((p, m)), name="plant",
                       inputs=names("up", m), outputs=names("y", p))
    # the controller with its two compensator inputs, v1 into the state and v2 to the output
    ctrl = control.ss(loop.Ac, np.hstack([loop.Bc, np.eye(nc), np.zeros((nc, m))]),
                      loop.Cc, np.hstack([loop.Dc, np.zeros((m, nc)), np.eye(m)]),
                      name="controller", inputs=names("e", p) + names("v1", nc) + names("v2", m),
                      outputs=names("u", m))
    sat = control.nlsys(None, lambda t, x, u, params: np.concatenate(
        [np.clip(u, lo, hi), u - np.clip(u, lo, hi)]), name="saturation",
        inputs=names("u", m), outputs=names("up", m) + names("q", m))
    aw = control.ss(comp.A, comp.B, comp.C, comp.D, name="compensator",
                    inputs=names("q", m), outputs=names("v1", nc) + names("v2", m))
    err = control.summing_junction(inputs=["r", "-y"], output="e", dimension=p,
                                   name="error")
    return control.interconnect([plant, ctrl, sat, aw, err], inplist=names("r", p),
                                outlist=names("y", p) + names("u", m) + names("up", m))


def reference(loop, comp, rtol=1e-10):
    sys = interconnected(loop, comp)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = control.input_output_response(
            sys, T, np.tile(R[:, None], (1, T.size)), solve_ivp_method="LSODA",
            solve_ivp_kwargs={"rtol": rtol, "atol": rtol * 1e-2, "max_step": 2e-3}).outputs
    p, m = loop.p, loop.m
    return {"y": out[:p].T, "u_c": out[p:p + m].T, "u_p": out[p + m:].T}


def compensators(loop) -> dict[str, Compensator]:
    """Each kind of compensator the package builds, with input matrices that are not a
    design's (the interface is under test, not a synthesis): the static gain (order 0), the
    plant's copy with a state feedback (full order), the balanced truncation (order 2) with
    its inputs from an augmented gain, and a general compensator whose C feeds v2 too."""
    nc, m, n_p = loop.n_controller, loop.m, loop.n_plant
    rng = np.random.default_rng(7)
    L = 0.1 * rng.standard_normal((nc, m))
    F = np.array([[-0.5, -0.3, 0.0, 0.1], [0.2, -0.4, -0.6, -0.2]])[:, :n_p]
    red = reduced_model(loop, 2)
    L_hat = 0.01 * rng.standard_normal((nc + red.order, m))
    k = 3
    A = -np.diag([1.0, 2.0, 4.0]) + 0.3 * rng.standard_normal((k, k))
    general = Compensator(A, 0.1 * rng.standard_normal((k, m)),
                          0.05 * rng.standard_normal((nc + m, k)),
                          np.vstack([0.05 * rng.standard_normal((nc, m)), np.zeros((m, m))]))
    return {"static": Compensator.static(L), "full order": full_order(loop, F),
            "reduced order 2": from_augmented_gain(loop, red, L_hat), "general": general}


@pytest.mark.parametrize("kind", ["static", "full order", "reduced order 2", "general"])
def test_simulated_loop_equals_the_interconnected_one(loop, kind) -> None:
    comp = compensators(loop)[kind]
    assert np.all(np.linalg.eigvals(comp.A).real < 0) if comp.order else True
    ref = reference(loop, comp)
    run = simulate(loop, compensator=comp, reference=R, duration=float(T[-1]),
                   output_dt=0.01)
    clipped = np.abs(run.u_c - run.u_p) > 1e-9  # per channel
    assert np.count_nonzero(np.diff(clipped, axis=0)) >= 2  # limits entered and left
    for name, want in ref.items():
        got = getattr(run, name)
        rng = np.ptp(want, axis=0)
        err = np.max(np.abs(got - want), axis=0) / np.maximum(rng, 1e-12)
        assert np.all(err < RTOL), (kind, name, err)


def test_the_reference_is_accurate_to_its_tolerance(loop) -> None:
    """The tolerance's reason: the reference agrees with a tighter solve of itself."""
    comp = compensators(loop)["general"]
    a, b = reference(loop, comp), reference(loop, comp, rtol=1e-11)
    for name in a:
        rng = np.ptp(b[name], axis=0)
        assert np.max(np.abs(a[name] - b[name]) / np.maximum(rng, 1e-12)) < RTOL / 10
