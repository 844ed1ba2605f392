"""The claims C1-C7 (aw.study.claims) on hand-made records, and records of failing points.

Each expected verdict follows from the claim's statement in the paper and the thresholds of
aw.study.claims, not from running a study."""

from __future__ import annotations

import pytest

from aw.errors import UnstablePlantError
from aw.study.claims import C2_SPEED_BAND, C2_TORQUE_GAIN, C5_BAND, CLAIMS, judge
from aw.study.oscillation import MIN_CROSSINGS
from aw.study.record import failed_record
from aw.study.sweep.point import study_point

DESIGNS = ("AW", "AW_QcRc", "AW_QcRc_DeltaAct")


def base() -> dict:
    rec = {f"circle_certified_{d}": True for d in DESIGNS}
    rec.update(iae_torque_AW=1.0, iae_speed_AW=1.0, iae_torque_AW_QcRc=0.5, iae_speed_AW_QcRc=1.0,
               oscillating_act_AW_QcRc=True, oscillating_act_AW_QcRc_DeltaAct=False,
               switches_act_AW_QcRc=MIN_CROSSINGS, oscillating_act_unconstrained=False,
               windup=True,
               uio_iae_ratio=1.0, gamma_AW=1.8, gamma_AW_QcRc=1.6, gamma_AW_QcRc_DeltaAct=2.2,
               delta_norm=1.655, known_certified_AW_QcRc=False,
               known_certified_AW_QcRc_DeltaAct=True)
    # C2's weighting search: one weighting (rule, Rc 100:1) helps, the others do not
    for tag, torque in (("identity_1_1", 1.0), ("rule_1_1", 0.99), ("rule_100_1", 0.5)):
        rec[f"iae_torque_search_{tag}"], rec[f"iae_speed_search_{tag}"] = torque, 1.0
    return rec


def test_the_papers_story_satisfies_every_claim():
    """Table I of the paper (1.82, 1.58, 2.21 against 1.655), a limit cycle removed by the
    robust design, better torque tracking with the weights: every claim holds."""
    verdicts = judge(base())
    assert all(v.holds is True for k, v in verdicts.items() if k != "C1r")
    # the regional claim is for benches unstable at trim only
    assert verdicts["C1r"].holds is None and "stable at trim" in verdicts["C1r"].reason


@pytest.mark.parametrize("fraction, verified, expected", [
    (1.5, True, True),             # the reference stays within the certified amplitude
    (0.5, True, False),            # half of the manoeuvre's amplitude is certified
    (1.0 + 1e-9, True, None),      # a knife edge: undecided
    (1.5, False, None),            # no certified region: nothing to judge
])
def test_the_regional_claim_on_a_bench_unstable_at_trim(fraction, verified, expected):
    rec = {"plant_stable": False, "regional_fraction_AW": fraction,
           "regional_verified_AW": verified, "regional_rho_AW": 1.0,
           "regional_amplitude": 1.0 / fraction}
    assert CLAIMS["C1r"](rec).holds is expected


@pytest.mark.parametrize("change, claim, expected", [
    ({"circle_certified_AW": False}, "C1", False),
    ({"iae_torque_AW_QcRc": 1.0 - C2_TORQUE_GAIN / 2}, "C2", False),  # not "significantly"
    ({"iae_speed_AW_QcRc": 1.0 + 2 * C2_SPEED_BAND}, "C2", False),    # speed not kept close
    ({"oscillating_act_AW_QcRc": False}, "C3", False),
    ({"oscillating_act_AW_QcRc_DeltaAct": True}, "C4", False),
    ({"oscillating_act_AW_QcRc": False}, "C4", None),                  # nothing to remove
    # an oscillation that does not switch the saturation is not a limit cycle through it
    ({"switches_act_AW_QcRc": MIN_CROSSINGS - 1}, "C3", False),
    # the loop with (31) oscillates without any limit: nothing to say about the saturation
    ({"oscillating_act_unconstrained": True}, "C3", None),
    # no windup on the scenario: the anti-windup claims are not testable
    ({"windup": False}, "C2", None),
    ({"windup": False}, "C3", None),
    ({"windup": False}, "C4", None),
    ({"windup": None}, "C2", None),
    ({"windup": False}, "C2w", None),
    # C2w: no weighting of the grid helps once the one that did is no better than AW
    ({"iae_torque_search_rule_100_1": 1.0 - C2_TORQUE_GAIN / 2}, "C2w", False),
    # ... or once it costs the speed
    ({"iae_speed_search_rule_100_1": 1.0 + 2 * C2_SPEED_BAND}, "C2w", False),
    ({"iae_torque_search_rule_100_1": None, "iae_torque_search_rule_1_1": None,
      "iae_torque_search_identity_1_1": None}, "C2w", None),             # no search
    ({"uio_iae_ratio": 1.0 + 2 * C5_BAND}, "C5", False),
    ({"gamma_AW": 2.5}, "C6", False),
    ({"known_certified_AW_QcRc": True}, "C7", False),                  # both certified
    ({"known_certified_AW_QcRc_DeltaAct": False}, "C7", False),
    ({"gamma_AW": None}, "C6", None),                                   # missing number
    ({"uio_iae_ratio": float("nan")}, "C5", None),
])
def test_each_claim_fails_or_is_untestable_when_its_condition_does(change, claim, expected):
    rec = {**base(), **change}
    assert CLAIMS[claim](rec).holds is expected


def test_c2w_reports_the_best_weighting():
    v = CLAIMS["C2w"](base())
    assert v.holds is True and v.numbers["best"] == "rule_100_1"
    assert v.numbers["weightings"] == 3 and v.numbers["torque_ratio"] == 0.5


def test_c7_under_the_papers_description():
    rec = base()
    assert CLAIMS["C7"](rec, "paper").holds is True          # 1.58 < 1.655 < 2.21
    rec["gamma_AW_QcRc_DeltaAct"] = 1.0                       # no ball reaches (31)
    assert CLAIMS["C7"](rec, "paper").holds is False
    rec.update(weighted_gamma_AW_QcRc=4.0, weighted_gamma_AW_QcRc_DeltaAct=6.0,
               weighted_needed=0.6)
    assert CLAIMS["C7"](rec, "weighted").holds is False      # both covered
    assert CLAIMS["C7"]({}, "weighted").holds is None


def test_a_stall_makes_the_run_claims_untestable():
    verdicts = judge({**base(), "stalled": True})
    assert all(verdicts[c].holds is None for c in ("C2", "C2w", "C3", "C4", "C5"))
    assert verdicts["C1"].holds is True and verdicts["C6"].holds is True


def test_failed_record_has_every_claim_untestable():
    rec = failed_record("trim", UnstablePlantError("plant A is not Hurwitz"))
    assert rec["ok"] is False and rec["error_stage"] == "trim"
    assert "not Hurwitz" in rec["error"]
    assert all(rec[f"claim_{c}"] is None for c in CLAIMS)


def test_a_point_with_an_unstable_linearisation_is_a_record_not_an_exception():
    """Point 2 of seed 1 has an operating speed on the rising part of the full-load curve:
    its linearisation is not Hurwitz (book appendix, app-plant-stability)."""
    row = study_point(2, 1)
    assert row["ok"] is False and "Hurwitz" in row["error"]
    assert row["index"] == 2 and row["seed"] == 1
    assert any(k.startswith("p_") for k in row)
    # the global claims are not testable; the bench is judged regionally instead
    assert all(row[f"claim_{c}"] is None for c in CLAIMS if c != "C1r")
    assert row["plant_stable"] is False and row["regional_error"] is None
    assert row["regional_verified_noAW"] and row["regional_verified_AW"]
    # L = 0 is feasible for the regional design: its region is at least the no-AW one
    assert row["regional_beta_AW"] >= row["regional_beta_noAW"] * (1 - 1e-6)
    assert row["regional_fraction_AW"] == pytest.approx(
        row["regional_rho_AW"] / row["regional_amplitude"], rel=1e-12)
    assert row["claim_C1r"] is (row["regional_fraction_AW"] >= 1.0)


def test_wilson_interval_closed_forms():
    """k = 0: the interval is [0, z²/(n + z²)]; k = n its mirror; n = 0 undefined."""
    import math

    from aw.study.claims import wilson_interval

    z, n = 1.96, 80
    assert wilson_interval(0, n) == pytest.approx((0.0, z * z / (n + z * z)), abs=1e-12)
    lo, hi = wilson_interval(n, n)
    assert (lo, hi) == pytest.approx((n / (n + z * z), 1.0), abs=1e-12)
    lo, hi = wilson_interval(40, n)
    assert lo < 0.5 < hi and 0.5 - lo == pytest.approx(hi - 0.5)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
