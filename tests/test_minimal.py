"""``LureLoop.minimal``: the analyses of a given loop are stated on its minimal realisation.

Independent reasons: a loop built here with states that no channel sees (a stable block
driven by the loop but seen by no output, and one decoupled from everything) has, by
construction, the original loop as its minimal realisation, so the reduced loop must have the
original's order and every figure of the original — its exact frequency twin of (21) and
Table I's LMI analysis of it, computed on the original loop, not the reduced one. A hidden
mode that is unstable must not be removed: the loop is then not stable whatever the channels
show.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from aw.core.certificates import lure_robust_certificate
from aw.core.frequency import allowable_uncertainty_frequency
from aw.core.synthesis import robust_design
from aw.examples import servo_loop


@pytest.fixture(scope="module")
def base():
    loop = servo_loop()  # in its balanced coordinates and unit of time, as Table I's analysis
    return loop.balanced.scaled.lure(loop.gain(robust_design(loop).L))


def padded(lp, extra: np.ndarray, driven: bool):
    """``lp`` with the states ``extra`` appended: driven by the loop's state (and seen by no
    output) when ``driven``, else decoupled from everything."""
    n, k = lp.n, extra.shape[0]
    rng = np.random.default_rng(3)
    low = rng.standard_normal((k, n)) if driven else np.zeros((k, n))
    A = np.block([[lp.A, np.zeros((n, k))], [low, extra]])
    pad = np.zeros((k, 1))
    return replace(lp, A=A, B1=np.vstack([lp.B1, np.repeat(pad, lp.B1.shape[1], 1)]),
                   B2=np.vstack([lp.B2, np.repeat(pad, lp.B2.shape[1], 1)]),
                   C1=np.hstack([lp.C1, np.zeros((lp.C1.shape[0], k))]),
                   C2=np.hstack([lp.C2, np.zeros((lp.C2.shape[0], k))]),
                   Cz=np.hstack([lp.Cz, np.zeros((lp.Cz.shape[0], k))]),
                   states=lp.states + (("hidden", k),))


@pytest.mark.parametrize("driven", [True, False])
def test_hidden_states_are_removed_and_every_figure_kept(base, driven) -> None:
    big = padded(base, np.diag([-3.0, -40.0, -0.2]), driven)
    small = big.minimal()
    assert big.n == base.n + 3 and small.n == base.n
    assert small.states == (("minimal", base.n),)
    twin = allowable_uncertainty_frequency(base).value
    assert twin > 0.0  # the robust design certifies an actuator ball
    assert allowable_uncertainty_frequency(small).value == pytest.approx(twin, rel=1e-8)
    # Table I's LMI (21) at a fixed γ: just inside the exact twin it is feasible on the
    # original loop and on the reduced one; just outside on neither (the KYP lemma)
    for side, expect in ((1.0 - 1e-3, True), (1.0 + 1e-3, False)):
        for lp in (base, small):
            cert = lure_robust_certificate(lp, twin * side, name="test")
            assert (cert is not None) is expect, (side, lp.n)

def test_a_minimal_loop_and_an_unstable_hidden_mode_are_kept(base) -> None:
    assert base.minimal() is base  # the servo loop is minimal
    unstable = padded(base, np.diag([-3.0, 0.5]), driven=True)
    assert unstable.minimal() is unstable

