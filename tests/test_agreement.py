"""An analysis is `verified` only when each LMI figure agrees with its exact twin, and a
certified figure found below its twin is raised toward it — never left at 0 when a better
value can be certified.

Independent reasons: the KYP lemma makes the frequency-domain twins of κ* and γ exact (an LMI
cannot certify more, and with the multiplier fixed it can certify up to them), so a twin moved
by hand by 1 % must be reported as a disagreement; a fallback that bisects over feasibility
problems must end within its tolerance of the twin it bisects toward.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from loops import random_loop

import aw.core.analysis as an
from aw.core.analysis import AGREEMENT_RTOL, Margin, agreement, analyse
from aw.core.frequency import FrequencyResult
from aw.core.loop import assemble_loop
from aw.core.synthesis import nominal_design
from aw.errors import AWInputError

pytestmark = pytest.mark.pins  # figures at tolerances a BLAS kernel could break


@pytest.fixture(scope="module")
def designed():
    loop = random_loop(4)
    return loop, nominal_design(loop).L


def test_agreement_rules():
    ok = agreement(2.0, 2.0005, 1.0, 1.0, 0.5, 0.5)
    assert all(ok.values())
    assert not agreement(2.0, 2.01, 1.0, 1.0, 0.5, 0.5)["sector_margin"]
    assert not agreement(2.0, 2.0, 0.0, 0.8, 0.5, 0.5)["gamma_margin"]  # γ = 0 against 0.8
    assert not agreement(2.0, 2.0, 1.0, 1.0, 0.6, 0.5)["h2_bound"]  # bound 20 % loose
    assert not agreement(2.0, 2.0, 1.0, 1.0, 0.49, 0.5)["h2_bound"]  # "bound" below the norm
    assert agreement(2e5, np.inf, 1.0, 1.0, 0.5, 0.5)["sector_margin"]
    assert not agreement(50.0, np.inf, 1.0, 1.0, 0.5, 0.5)["sector_margin"]


def test_a_twin_moved_by_one_percent_is_a_disagreement(designed, monkeypatch):
    loop, L = designed
    honest = analyse(loop, L)
    assert honest.agrees and honest.verified
    true_twin = an.allowable_uncertainty_frequency

    def optimistic(lp):
        m = true_twin(lp)
        return FrequencyResult(m.value * 1.01, m.omega)

    monkeypatch.setattr(an, "allowable_uncertainty_frequency", optimistic)
    a = analyse(loop, L)
    assert a.agreement["gamma_margin"] is False
    assert not a.verified
    assert a.as_dict()["agreement"] is False
    # the certified figure is still the LMI's, re-checked — not the (moved) twin's
    assert a.gamma_margin.verified
    assert a.gamma_margin.value <= honest.gamma_margin_frequency * (1 + 1e-6)


def test_a_failed_optimisation_is_raised_by_bisection(designed, monkeypatch):
    """With the direct certificate near the twin disabled and the optimisation returning 0
    (as a solver failure does), the bisection still certifies γ within the tolerance."""
    loop, L = designed
    monkeypatch.setattr(an, "_near_twin", lambda *a, **k: None)
    monkeypatch.setattr(an, "lure_allowable_uncertainty",
                        lambda *a, **k: Margin(0.0, None, note="solver failed"))
    m = an.allowable_uncertainty(loop, L)
    twin = an.allowable_uncertainty_frequency(loop.balanced.loop.lure(L)).value
    assert m.verified and m.value > 0
    assert m.value >= twin * (1 - AGREEMENT_RTOL) and m.value <= twin


def test_discrete_time_systems_are_rejected():
    P = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    C = control.ss([[0.0]], [[1.0]], [[2.0]], [[1.0]])
    for plant, ctrl in ((control.c2d(P, 0.1), C), (P, control.c2d(C, 0.1)),
                        (control.c2d(P, 0.1), control.c2d(C, 0.1))):
        with pytest.raises(AWInputError, match="discrete-time"):
            assemble_loop(plant, ctrl)
    loop = assemble_loop(P, C)
    Wd = control.c2d(control.ss([[-10.0]], [[10.0]], [[1.0]], [[0.0]]), 0.01)
    with pytest.raises(AWInputError, match="discrete-time"):
        loop.lure(np.zeros((1, 1))).with_weight(Wd)
    with pytest.raises(AWInputError, match="discrete-time"):
        loop.with_actuator(None, Wd)


def test_static_controller_is_rejected():
    with pytest.raises(AWInputError, match="no states"):
        assemble_loop(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
                      (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]]))


def test_scs_finishes_every_figure_and_agrees_to_its_tolerance(designed):
    """SCS (first order, strictness 1e-4) on the same loop: every figure certified, each
    within SCS's agreement tolerance of the exact twins and of Clarabel's figures."""
    from aw.core.lmi import SolverOptions

    loop, L = designed
    ref = analyse(loop, L)
    scs = analyse(loop, L, options=SolverOptions("scs"))
    assert scs.verified, scs.agreement
    for key in ("sector_margin", "gamma_margin", "h2_bound"):
        a, b = getattr(scs, key).value, getattr(ref, key).value
        assert abs(a - b) <= an.AGREEMENT_RTOL_SCS * b, (key, a, b)
