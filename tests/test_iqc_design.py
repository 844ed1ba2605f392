"""Tests of the L2 AW design, the Zames–Falb alternation and the Lur'e systems of the AW loop
(``aw.iqc.design``, ``aw.iqc.loops``), on the chapter-3 servo loop.

Independent references: the L2 bound of a designed gain is re-derived by the analysis LMI in
P-form (a different inequality from the design's X-form) and bounded below by the H∞ norm of
the loop closed with every linear member φ(v) = κ v, κ ∈ [0, 1]; the Table-I margin of the
sector class is compared with the paper's multiplier (20) (``aw.core.analysis``), which it can
only improve on (free weights), on the chapter-2 distillation loop.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from aw.core.analysis import allowable_uncertainty, small_gain_margin
from aw.core.synthesis import nominal_design
from aw.examples import distillation_loop, servo_loop
from aw.iqc import Multiplier, iqc_analysis
from aw.iqc.design import l2_design, zf_alternation
from aw.iqc.loops import mismatch_channel, uncertainty_channel

pytestmark = pytest.mark.pins  # figures at tolerances a BLAS kernel could break


@pytest.fixture(scope="module")
def loop():
    return servo_loop()


@pytest.fixture(scope="module")
def design(loop):
    return l2_design(loop)


def test_l2_design_bound_is_reproduced_by_the_analysis(loop, design) -> None:
    assert design.verified
    chan = mismatch_channel(loop, design.L)
    res = iqc_analysis(chan, "sector", performance=True)
    assert res.verified
    assert res.l2_gain <= design.l2_bound * (1 + 1e-4)
    assert res.l2_gain == pytest.approx(design.l2_bound, rel=1e-3)
    p = {"Bw": chan.B2, "Cv": chan.C2, "Bf": chan.B1, "Cz": chan.C1,
         "Dzw": chan.direct()[1], "Dzf": chan.direct()[0]}
    worst = 0.0
    for kappa in np.linspace(0.0, 1.0, 6):
        Acl = chan.A + kappa * p["Bw"] @ p["Cv"]
        T = control.ss(Acl, kappa * p["Bw"], p["Cz"], np.zeros((chan.m1, chan.n_f)))
        worst = max(worst, float(control.linfnorm(T)[0]))
    assert design.l2_bound >= worst * (1 - 1e-6)


def test_l2_design_beats_h2_design_on_its_measure(loop, design) -> None:
    h2 = nominal_design(loop)
    res = iqc_analysis(mismatch_channel(loop, h2.L), "sector", performance=True)
    assert design.l2_bound <= res.l2_gain * (1 + 1e-6)


def test_qc_scale_leaves_the_gain_unchanged(loop, design) -> None:
    scaled = l2_design(loop, 10.0)
    assert scaled.l2_bound == pytest.approx(10.0 * design.l2_bound, rel=1e-3)


def test_alternation_never_increases_the_bound(loop, design) -> None:
    alt = zf_alternation(loop, design.L, Multiplier("zames-falb", (1.0,)), max_rounds=2)
    bounds = alt.bounds
    assert all(s.analysis.verified for s in alt.steps)
    assert np.all(np.diff(bounds) <= 0)
    assert bounds[0] <= design.l2_bound * (1 + 1e-4)  # ZF ⊇ sector at the same L


def test_table1_margin_of_the_sector_class_against_multiplier_20() -> None:
    loop = distillation_loop()
    L = nominal_design(loop).L
    gamma20 = allowable_uncertainty(loop, L).value
    chan = uncertainty_channel(loop, L)
    mu = iqc_analysis(chan, "sector", performance=True).l2_gain
    assert 1.0 / mu >= gamma20 * (1 - 1e-4)
    assert 1.0 / mu < small_gain_margin(loop, L)
