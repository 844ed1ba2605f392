"""The falsification of the bench's certificates (chapter 5), stored and recomputed.

Three certified sets of Table I's analysis are falsified on the nonlinear bench with the
saturation, Fig. 8's manoeuvre, 4 draws inside and 4 outside each, seed ``SEED``:

* the paper's ball (20) of the robust design, ``‖Δ_act − I‖∞ < γ``;
* the weighted class of the robust design and of AW_QcRc (the fitted family weight, its
  certified k).

Outside the weighted classes only slow or lightly damped actuators are left, so the outside
draws there are low-passes with ω_n 5–150 rad/s and ζ 0.05–1 (``SLOW``). Every oscillating draw
outside a set gets its linear cause (:func:`linear_cause`): the least damping ratio of the
unsaturated loop's poles with that actuator, and whether the unconstrained run (no limit
anywhere) oscillates by the same criterion.

The whole run (24 simulations and the causes) is stored by ``tools/falsification.py`` in
``data/falsification.json``; a build recomputes a few of its trials (:func:`recompute`) and
compares them with the stored ones (:func:`compare_trial`) at the tolerance a change of BLAS
kernel needs (``aw.study.reproducibility``).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence

import numpy as np

from aw.errors import UnstablePlantError
from aw.study.falsify.run import FalsificationResult, Trial, falsify
from aw.study.falsify.samplers import LowpassSampler
from aw.study.falsify.sets import ActuatorSet, NormBall, WeightedSet
from aw.study.oscillation import sustained_oscillation
from aw.study.reproducibility import FIGURE_RTOL, within_nested

__all__ = ["N_DRAWS", "PROFILE", "SEED", "SLOW", "bench_sets", "compare_sets", "compare_trial",
           "falsification", "linear_cause", "record", "recompute"]

SEED = 2024
N_DRAWS = 4
PROFILE = "fig8"
#: the outside draws of the weighted classes: slow or lightly damped low-passes
SLOW = (LowpassSampler(wn=(5.0, 150.0), zeta=(0.05, 1.0)),)


def bench_sets(table1: Mapping) -> dict[str, tuple[str, ActuatorSet]]:
    """Label → (design, certified set) of the falsification, from ``Study.table1()``."""
    rows = {row["design"]: row for row in table1["rows"]}
    robust = rows["AW_QcRc_DeltaAct"]
    weight = [(ch["num"], ch["den"]) for ch in robust["weighted"]["weight"]]
    return {
        "ball, paper (20), robust design": ("AW_QcRc_DeltaAct",
                                            NormBall(robust["gamma_margin"])),
        "weighted, robust design": ("AW_QcRc_DeltaAct",
                                    WeightedSet(weight, robust["weighted"]["k"])),
        "weighted, AW<sub>Qc,Rc</sub>": ("AW_QcRc",
                                         WeightedSet(weight, rows["AW_QcRc"]["weighted"]["k"])),
    }


def falsification(study, only: Mapping[str, Sequence[int]] | None = None,
                  ) -> dict[str, FalsificationResult]:
    """Label → the falsification run of each set (``only``: label → the trial indices to
    simulate; a label not in it is not run)."""
    out = {}
    for label, (design, aset) in bench_sets(study.table1()).items():
        if only is not None and label not in only:
            continue
        out[label] = falsify(study, design, aset, N_DRAWS, N_DRAWS, seed=SEED, profile=PROFILE,
                             samplers_outside=None if isinstance(aset, NormBall) else SLOW,
                             only=None if only is None else only[label])
    return out


def linear_cause(study, design: str, trial: Trial) -> dict:
    """The least damping ratio ``zeta`` of the unsaturated loop's poles with the trial's
    actuator (0 when not Hurwitz), and whether the unconstrained run with it oscillates or
    diverges (``unconstrained_oscillating``, by the one oscillation criterion)."""
    act = trial.actuator.statespace()
    try:
        lp = study.loop.with_actuator(study.designs[design].L, act)
    except UnstablePlantError:
        return {"zeta": 0.0, "unconstrained_oscillating": True}
    poles = np.linalg.eigvals(lp.A)
    zeta = float(np.min(-poles.real / np.abs(poles)))
    with warnings.catch_warnings():  # the run may diverge: a verdict of the criterion
        warnings.simplefilter("ignore", RuntimeWarning)
        unc = study.simulate(None, actuator=act, profile=PROFILE, saturated=False)
    verdict = sustained_oscillation(unc, output=0, inputs=False)
    return {"zeta": zeta, "unconstrained_oscillating": bool(verdict.detected)}


def record(study) -> dict:
    """The whole falsification, JSON-ready: per set its design, set, every trial and the
    linear cause of each oscillating outside trial (keyed by the trial's index)."""
    sets = bench_sets(study.table1())
    out = {}
    for label, res in falsification(study).items():
        design = sets[label][0]
        causes = {str(t.index): linear_cause(study, design, t)
                  for t in res.outside if t.oscillating}
        out[label] = {**res.as_dict(), "causes": causes}
    return out


def recompute(study, stored: Mapping[str, Mapping]) -> dict[str, list[tuple[dict, Trial]]]:
    """The trials a build recomputes: the first inside trial of each set and the first
    oscillating outside trial of the whole run, each with its stored record."""
    only: dict[str, list[int]] = {}
    for label, rec in stored.items():
        only[label] = [next(t["index"] for t in rec["trials"] if t["inside"])]
    label, k = next((label, t["index"]) for label, rec in stored.items()
                    for t in rec["trials"] if not t["inside"] and t["oscillating"])
    only[label].append(k)
    fresh = falsification(study, only)
    return {label: [(next(t for t in stored[label]["trials"] if t["index"] == tr.index), tr)
                    for tr in res.trials] for label, res in fresh.items()}


def compare_sets(table1: Mapping, stored: Mapping[str, Mapping],
                 rtol: float = FIGURE_RTOL) -> list[str]:
    """What differs between the sets of a stored run and those of ``table1`` now: the same
    labels and designs, γ, k and weights within ``rtol`` relative. Empty when they agree."""
    now = bench_sets(table1)
    if now.keys() != stored.keys():
        return [f"sets {sorted(stored)} stored, {sorted(now)} now"]
    return [f"{label}: the set {rec['set']} stored, {now[label][1].describe()} now"
            for label, rec in stored.items()
            if rec["design"] != now[label][0] or not within_nested(now[label][1].describe(),
                                                            rec["set"], rtol)]


def compare_trial(stored: Mapping, trial: Trial, rtol: float = FIGURE_RTOL) -> list[str]:
    """What differs between a stored trial and its recomputation: the same actuator (its
    parameters), the same verdict, and ratio, IAE and tail peak-to-peak, all within ``rtol``
    relative (what a change of BLAS kernel moves a figure by). Empty when they agree."""
    fresh = trial.as_dict()
    bad = []
    if fresh["inside"] != stored["inside"] or fresh["oscillating"] != stored["oscillating"]:
        bad.append(f"trial {trial.index}: inside/oscillating {fresh['inside']}/"
                   f"{fresh['oscillating']} against {stored['inside']}/{stored['oscillating']}")
    # the drawn parameters: a ball's proper actuators carry γ, which moves within rtol
    a, b = fresh["actuator"], stored["actuator"]
    if a["kind"] != b["kind"] or not within_nested(a["params"], b["params"], rtol):
        bad.append(f"trial {trial.index}: another actuator was drawn")
    for key in ("ratio", "iae", "tail_p2p"):
        if not within_nested(fresh[key], stored[key], rtol):
            bad.append(f"trial {trial.index}: {key} {fresh[key]} against {stored[key]}")
    return bad
