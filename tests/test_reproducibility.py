"""The reproducibility tolerances (aw.study.reproducibility) against the spread they are measured
from, the three-valued comparisons, knife-edge verdicts of the claims, and the re-check of a
stored record (aw.study.record.compare_records).

The independent reason for the tolerances is the measurement in data/kernel_spread.json
(tools/kernel_spread.py: the same figures recomputed under several OpenBLAS kernels); the
expected verdicts follow from the claims' statements and the tolerances' definitions."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from aw.study.claims import C2_TORQUE_GAIN, CLAIMS
from aw.study.record import compare_records
from aw.study.reproducibility import (
    BOUND_RTOL,
    COMPENSATOR_GAMMA_LARGE,
    COMPENSATOR_RUN_RTOL,
    FIGURE_RTOL,
    MARGIN_ATOL,
    UIO_RTOL,
    exceeds,
    negative,
    within,
)

SPREAD = json.loads((Path(__file__).parents[1] / "data" / "kernel_spread.json").read_text())


def _figures() -> dict[str, dict]:
    """Measured spreads of figures: not the gain's entries (coordinates, not figures)."""
    return {k: v for k, v in SPREAD["floats"].items() if ".L[" not in k}


def test_the_spread_was_measured_under_several_kernels():
    assert len(SPREAD["kernels"]) >= 2 and len(set(SPREAD["kernels"])) == len(SPREAD["kernels"])
    assert any(k.startswith("sweep[") for k in SPREAD["floats"])
    assert "multipliers.live_gamma_sector" in SPREAD["floats"]


def _sweep_spread_items(margins: bool) -> list[tuple[str, dict]]:
    """Spreads of the sweep points' figures, between kernels and against the stored rows."""
    pairs = [*((k, v) for k, v in _figures().items() if k.startswith("sweep[")),
             *SPREAD["stored_vs_fresh"].items()]
    return [(k, v) for k, v in pairs if ("known_margin" in k) == margins]


def _sweep_spreads(margins: bool) -> list[dict]:
    return [v for _, v in _sweep_spread_items(margins)]


def test_record_tolerance_covers_the_measured_spread_with_margin():
    worst = max(v["rel"] for k, v in _sweep_spread_items(margins=False) if "uio_" not in k)
    assert worst * 5 <= FIGURE_RTOL, worst


def test_uio_tolerance_covers_the_measured_spread_with_margin():
    uio = [v["rel"] for k, v in _sweep_spread_items(margins=False) if "uio_iae_ratio" in k]
    assert uio and max(uio) * 4 <= UIO_RTOL, max(uio)


def test_bound_tolerance_covers_the_measured_spread_with_margin():
    worst = max(v["rel"] for k, v in _figures().items() if not k.startswith("sweep["))
    assert worst * 3 <= BOUND_RTOL, worst


def test_margin_tolerance_covers_the_measured_spread_with_margin():
    worst = max(v["abs"] for v in _sweep_spreads(margins=True))
    assert worst * 5 <= MARGIN_ATOL, worst


def test_no_flag_or_verdict_differed_between_kernels():
    assert SPREAD["discrete_differences"] == {}


def test_the_gain_is_the_same_in_every_kernel_once_its_signs_are_fixed():
    """The controller's states carry canonical signs (aw.core.linalg.canonical_signs): no entry of
    an AW gain of Table I flips its sign between kernels. (The entries themselves are the
    argument of a flat optimum, never pinned: the robust design at α2 = 1e-4 moves them by
    up to 1.7e-3 of its largest entry between kernels, its certified figures by 1e-6.)"""
    for design in ("AW", "AW_QcRc", "AW_QcRc_DeltaAct"):
        entries = [v["values"] for k, v in SPREAD["floats"].items()
                   if k.startswith(f"table1.{design}.L[")]
        big = max(max(abs(x) for x in vals) for vals in entries)
        for vals in entries:
            if min(abs(x) for x in vals) > 1e-2 * big:   # not a negligible entry
                assert len({x > 0 for x in vals}) == 1, (design, vals)


def test_three_valued_comparisons():
    assert exceeds(1.0, 0.5) is True and exceeds(0.5, 1.0) is False
    assert exceeds(1.0, 1.0) is None and exceeds(1.0 + FIGURE_RTOL / 2, 1.0) is None
    assert exceeds(1.0 + 2 * FIGURE_RTOL, 1.0) is True
    assert exceeds(0.0, 0.0) is False  # two exact zeros: nothing exceeds
    assert negative(-1.0) is True and negative(1.0) is False
    assert negative(MARGIN_ATOL / 2) is None and negative(-MARGIN_ATOL / 2) is None
    assert within(1.0, 1.0 + FIGURE_RTOL / 2) and not within(1.0, 1.0 + 2 * FIGURE_RTOL)
    assert within(math.inf, math.inf) and not within(math.inf, 1.0)
    assert within(1e-9, 0.0, atol=1e-8) and not within(1e-7, 0.0, atol=1e-8)


def _c7_record(margin_qcrc: float | None, qcrc: bool, robust: bool = True) -> dict:
    return {"known_certified_AW_QcRc": qcrc, "known_certified_AW_QcRc_DeltaAct": robust,
            "known_circle_certified_AW_QcRc": qcrc, "known_circle_certified_AW_QcRc_DeltaAct":
            robust, "known_margin_AW_QcRc": margin_qcrc, "known_margin_AW_QcRc_DeltaAct": -0.3}


@pytest.mark.parametrize(("margin", "certified", "expected"), [
    (1e-2, False, True),                   # clearly not certified by any multiplier tried
    (MARGIN_ATOL / 2, False, None),        # not certified at a knife edge: undecided
    (-MARGIN_ATOL / 2, True, None),        # circle-certified at a knife edge: undecided
    (MARGIN_ATOL / 2, True, False),        # the relaxed multiplier certifies: a proof
    (-0.1, True, False),                   # clearly certified
    (None, False, True),                   # no margin recorded: the flag decides
])
def test_c7_known_is_undecided_on_a_knife_edge(margin, certified, expected):
    assert CLAIMS["C7"](_c7_record(margin, certified)).holds is expected


def test_c7_known_is_decided_by_a_false_side_whatever_the_other():
    rec = _c7_record(MARGIN_ATOL / 2, False, robust=False)
    assert CLAIMS["C7"](rec).holds is False  # the robust design is not certified: fails


def test_c7_known_circle_is_undecided_whenever_its_margin_is():
    rec = _c7_record(MARGIN_ATOL / 2, False)
    assert CLAIMS["C7"](rec, "known_circle").holds is None
    rec = _c7_record(1e-2, False)
    assert CLAIMS["C7"](rec, "known_circle").holds is True


def test_c2_is_undecided_at_its_threshold():
    rec = {"iae_torque_AW": 1.0, "iae_torque_AW_QcRc": 1.0 - C2_TORQUE_GAIN,
           "iae_speed_AW": 1.0, "iae_speed_AW_QcRc": 1.0, "windup": True}
    v = CLAIMS["C2"](rec)
    assert v.holds is None and "undecided" in v.reason


def _row(**kw) -> dict:
    row = {"ok": True, "index": 0, "seed": 1, "seconds": 1.0, "gamma_AW": 0.5,
           "known_margin_AW": 1e-2, "known_certified_AW": False, "stalled": False,
           "claim_C1": None}
    row.update(kw)
    return row


def test_compare_records_accepts_what_a_kernel_may_move():
    rel, bad = compare_records(_row(), _row(gamma_AW=0.5 * (1 + FIGURE_RTOL / 3),
                                            seconds=9.0))
    assert bad == [] and 0 < rel < FIGURE_RTOL


def test_compare_records_reports_a_moved_figure_and_a_flipped_flag():
    _, bad = compare_records(_row(), _row(gamma_AW=0.6))
    assert len(bad) == 1 and bad[0].startswith("gamma_AW")
    _, bad = compare_records(_row(), _row(known_certified_AW=True))
    assert len(bad) == 1 and bad[0].startswith("known_certified_AW")


def test_compare_records_skips_a_flag_on_a_knife_edge():
    stored = _row(known_margin_AW=MARGIN_ATOL / 2)
    fresh = _row(known_margin_AW=-MARGIN_ATOL / 2, known_certified_AW=True)
    assert compare_records(stored, fresh)[1] == []


def test_compare_records_skips_the_saturation_times_of_a_diverged_run_not_its_flag():
    run = {"diverged_full_order": True, "saturation_s_pedal_full_order": 4.63,
           "saturation_s_dyno_full_order": 0.16, "saturation_s_pedal_AW": 1.0}
    moved = {**run, "saturation_s_pedal_full_order": 4.72, "saturation_s_dyno_full_order": 0.21}
    assert compare_records(_row(**run), _row(**moved))[1] == []
    # a finite run's saturation time is a figure, and the flag is compared
    _, bad = compare_records(_row(**run), _row(**{**moved, "saturation_s_pedal_AW": 1.1}))
    assert bad == ["saturation_s_pedal_AW: 1.0 → 1.1"]
    _, bad = compare_records(_row(**run), _row(**{**run, "diverged_full_order": False}))
    assert bad == ["diverged_full_order: True → False"]
    finite = {**run, "diverged_full_order": False}
    _, bad = compare_records(_row(**finite), _row(**{**finite,
                                                     "saturation_s_pedal_full_order": 4.72}))
    assert len(bad) == 1 and bad[0].startswith("saturation_s_pedal_full_order")


def test_compare_records_a_compensators_large_gamma_agrees_and_a_small_one_is_a_figure():
    # above COMPENSATOR_GAMMA_LARGE both values say "large" (measured 3.3x apart between
    # kernels); below it the figure's tolerance
    big = COMPENSATOR_GAMMA_LARGE
    assert compare_records(_row(gamma_full_order=1.5 * big),
                           _row(gamma_full_order=5.0 * big))[1] == []
    _, bad = compare_records(_row(gamma_full_order=0.5 * big), _row(gamma_full_order=1.5 * big))
    assert len(bad) == 1 and bad[0].startswith("gamma_full_order")
    _, bad = compare_records(_row(gamma_reduced_order=0.8),
                             _row(gamma_reduced_order=0.8 * (1 + 3 * FIGURE_RTOL)))
    assert len(bad) == 1 and bad[0].startswith("gamma_reduced_order")


def test_compare_records_a_compensators_run_at_its_own_tolerance():
    old = _row(iae_torque_full_order=1.0, iae_torque_AW=1.0)
    assert compare_records(old, _row(iae_torque_full_order=1 + COMPENSATOR_RUN_RTOL / 2,
                                     iae_torque_AW=1.0))[1] == []
    _, bad = compare_records(old, _row(iae_torque_full_order=1.0,
                                       iae_torque_AW=1 + COMPENSATOR_RUN_RTOL / 2))
    assert len(bad) == 1 and bad[0].startswith("iae_torque_AW")


def test_the_compensator_tolerances_cover_their_measured_spread():
    spread = json.loads((Path(__file__).resolve().parents[1] / "data"
                         / "compensator_spread.json").read_text())
    for between in spread["between"].values():
        worst = between["worst_relative"]
        assert max(worst["iae"]["rel"], worst["deviation"]["rel"]) <= COMPENSATOR_RUN_RTOL
        assert worst["gamma_lmi"]["rel"] <= BOUND_RTOL and worst["l2_bound"]["rel"] <= FIGURE_RTOL
        assert not between["differing"]  # no flag moved
    records = spread["records"]
    first, *others = records.values()
    for other in others:
        for index, rec in first.items():
            for key, v in rec.items():
                w = other[index].get(key)
                if key.startswith("gamma_") and not key.startswith("gamma_lmi_"):
                    assert min(v, w) >= COMPENSATOR_GAMMA_LARGE or within(v, w), (index, key)
