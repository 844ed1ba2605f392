"""The dynamic compensators' columns of a study record (``aw.study.dynamic``), on the
default bench and Figure 7's manoeuvre.

Independent reasons for the expected values:

* the compensator is the plant's copy: its order is the linearised plant's (the model's 8
  states and the pedal dead time's rational approximation), and its design is verified by a
  second, independent LMI (the deviation analysis);
* the run is the one ``aw.sim.simulate`` gives for that compensator on the nonlinear bench,
  simulated here directly (not through ``Study.simulate``'s cache), measured by the same
  windup measures;
* the record's γ is the exact frequency-domain twin of Table I's analysis (20) on the
  augmented loop (capped at ``GAMMA_CAP`` as the LMI analyses are); the LMI analysis
  (``aw.iqc.dynamic.actuator_margin``) certifies a γ that can only be below it, and (31) is
  certified by the record's twin exactly when the LMI of the circle criterion with (31) in
  the loop is feasible (the KYP lemma), checked here by the LMI with the relaxed
  multiplier, which contains the circle criterion's;
* the robust full-order design certifies the ball ‖Δ̃‖∞ < ‖Δ̃_act‖∞ of (31) by the LMI (21)
  of the plant copy's loop, so the exact twin of (20) on its augmented loop can only be at
  least that; the reduced-order compensator has ``REDUCED_ORDER_K`` states, and its gain is
  the least one within ``GAIN_RTOL`` of the optimum, so its bound lies between the optimum
  of ``l2_design`` without the selection and that optimum times 1 + ``GAIN_RTOL``;
* the robust reduced order is the robust LMI (22) on the truncation's augmented loop at the
  α the rule chose: the γ its LMI certifies is below the exact twin of the same multiplier
  (20), the rule's choice follows from that γ and the ball, the most performance-weighted
  grid point certifies no more than the most robust one (the scalarisation's monotonicity
  that lets the rule solve the most robust point first), and no compensator certifies an L2
  gain below the floor ‖G‖∞ in the global sector.
"""

from __future__ import annotations

import numpy as np
import pytest

from aw.core.analysis import lure_circle_certificate
from aw.core.compensator import augmented_loop, plant_gain, reduced_model
from aw.iqc.design import l2_design
from aw.iqc.dynamic import GAIN_RTOL, actuator_margin, full_order_design, robust_compensator
from aw.sim import simulate
from aw.study.dynamic import (
    DYNAMIC,
    FULL_ORDER,
    FULL_ORDER_BALL,
    FULL_ORDER_EFFORT,
    REDUCED_ORDER,
    REDUCED_ORDER_K,
    REDUCED_ORDER_ROBUST,
    capped_margin,
    dynamic_record,
)
from aw.study.record import ACTUATORS, OUTPUTS
from aw.study.windup import measure

pytestmark = [pytest.mark.pins, pytest.mark.xdist_group("study")]
#: relative accuracy of an interior-point optimum at the default tolerances (a certified
#: figure against one it cannot exceed)
SOLVER_RTOL = 1e-5


@pytest.fixture(scope="module")
def compensator(default_study):
    """The record's design, designed once here for the checks that need its compensator."""
    return full_order_design(default_study.loop, effort=FULL_ORDER_EFFORT).compensator


@pytest.fixture(scope="module")
def record(default_study):
    unc = default_study.simulate(None, saturated=False)
    return dynamic_record(default_study, "fig7", unc, OUTPUTS, ACTUATORS), unc


def test_the_design_is_the_verified_plant_copy(record, default_study) -> None:
    rec, _ = record
    assert "full_order_error" not in rec
    # the linearised plant: the model's 8 states and its pedal dead time's approximation
    assert rec[f"order_{FULL_ORDER}"] == default_study.loop.n_plant > 8
    assert rec[f"verified_{FULL_ORDER}"] is True and rec[f"l2_bound_{FULL_ORDER}"] > 0


def test_the_run_is_the_simulators(record, compensator, default_study) -> None:
    rec, unc = record
    study, bench = default_study, default_study.bench
    comp = compensator
    ref = bench.reference_profile("fig7")
    run = simulate(study.loop, compensator=comp, plant=bench.scaled, reference=ref,
                   duration=ref.duration, delay=np.array(bench.scaled.input_delays),
                   output_dt=study.output_dt)
    m = measure(run, unc)
    assert rec[f"diverged_{FULL_ORDER}"] is m.diverged is False
    for k, channel in enumerate(OUTPUTS):
        # the same design to the solver's accuracy, the same integrator
        assert rec[f"deviation_{channel}_{FULL_ORDER}"] == pytest.approx(m.deviation[k],
                                                                        rel=1e-6)
    for k, actuator in enumerate(ACTUATORS):
        assert rec[f"saturation_s_{actuator}_{FULL_ORDER}"] == pytest.approx(
            m.saturation_s[k], abs=2 * study.output_dt)


def test_the_robustness_twins_bound_their_lmis(record, compensator, default_study) -> None:
    rec, _ = record
    study, comp = default_study, compensator
    margin, twin = actuator_margin(study.loop, comp)
    # the LMI's γ (capped at GAMMA_CAP like the record's) below its twin, the record's twin
    # the same computation, capped
    assert margin.verified and margin.value <= rec[f"gamma_{FULL_ORDER}"] * (1 + 1e-6)
    assert rec[f"gamma_{FULL_ORDER}"] == pytest.approx(capped_margin(twin), rel=1e-9)
    aug, gain = augmented_loop(study.loop, comp)
    if rec[f"known_certified_{FULL_ORDER}"]:
        lp = aug.with_actuator(gain, study.bench.actuator_uncertainty).balanced()[0]
        assert lure_circle_certificate(lp, relaxed=True, escalate=True) is not None


def test_every_compensator_is_designed_and_verified(record, default_study) -> None:
    rec, _ = record
    for name in DYNAMIC:
        assert f"{name}_error" not in rec
        assert rec[f"verified_{name}"] is True
        # no compensator certifies less than the floor ||G||_inf in the global sector
        assert rec[f"l2_bound_{name}"] >= plant_gain(default_study.loop) * (1 - SOLVER_RTOL)
        assert isinstance(rec[f"diverged_{name}"], bool)


def test_the_robust_full_order_covers_the_ball_of_31(record, default_study) -> None:
    rec, _ = record
    ball = float(default_study.bench.delta_tilde_norm[1])
    assert rec[f"order_{FULL_ORDER_BALL}"] == default_study.loop.n_plant
    # certified by (21) for the ball: the exact twin of (20) is at least the ball
    assert rec[f"gamma_{FULL_ORDER_BALL}"] >= ball * (1 - 1e-6)


def test_the_reduced_order_gain_is_the_least_at_the_optimum(record, default_study) -> None:
    rec, _ = record
    loop = default_study.loop
    assert rec[f"order_{REDUCED_ORDER}"] == REDUCED_ORDER_K
    aug, _ = augmented_loop(loop, reduced_model(loop, REDUCED_ORDER_K))
    optimum = l2_design(aug, output="deviation").l2_bound
    assert optimum * (1 - 1e-6) <= rec[f"l2_bound_{REDUCED_ORDER}"]
    assert rec[f"l2_bound_{REDUCED_ORDER}"] <= optimum * (1 + GAIN_RTOL) * (1 + 1e-6)


def test_the_robust_reduced_order_is_22_at_the_rules_alpha(record, default_study) -> None:
    rec, _ = record
    study, name = default_study, REDUCED_ORDER_ROBUST
    ball = float(study.bench.delta_tilde_norm[1])
    assert rec[f"order_{name}"] == REDUCED_ORDER_K
    a2, g_lmi = rec[f"alpha2_{name}"], rec[f"gamma_lmi_{name}"]
    assert a2 in study.alpha_grid
    # the LMI's γ below the exact twin of the same multiplier (capped as the analyses)
    assert g_lmi <= rec[f"gamma_{name}"] * (1 + SOLVER_RTOL)
    # the rule: the first grid point that certifies the ball, else the most robust one
    if a2 != study.alpha_grid[-1]:
        assert g_lmi > ball
    if a2 == study.alpha_grid[-1] and g_lmi <= ball:
        # the shortcut's premise on this loop: the most performance-weighted point
        # certifies no more than the most robust one
        dyn = reduced_model(study.loop, REDUCED_ORDER_K)
        first = robust_compensator(study.loop, dyn, alpha=(1.0, study.alpha_grid[0]))
        assert first.gamma_certified <= g_lmi * (1 + SOLVER_RTOL)
