"""One study point: a pure function from (bench parameters, scenario, design settings) to a
flat record of numbers and the verdict of every claim (``aw.study.claims``).

The record is what the sweep stores per point and what the chapters judge: Table I's γ and
κ* of each design, the known-actuator verdict for (31), the IAE of every design on the
scenario, the oscillation test of the runs with (31), the UIO's cost, how long each actuator
saturates, and ``claim_C1`` … ``claim_C7``. A failure inside the point (a malformed or
implausible bench, an unstable trim, an infeasible LMI) is part of the record (``ok``,
``error``, ``error_stage``), never an exception that ends a sweep.

Cost. The designs are LMI solutions with re-checked certificates, as everywhere. The
figures of a *given* gain — Table I's γ under (20), κ*, the circle test with the actuator —
are taken from their frequency-domain twins, which the KYP lemma makes exact for these
constant multipliers (book appendix, :ref:`app-kyp`) and which need no solver; the relaxed
multiplier with the actuator, which has no such twin, is solved only where the circle test
fails. One point takes a few seconds on this machine (``benchmarks/bench_sweep.py``).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from aw.bench import Bench
from aw.core.analysis import lure_circle_certificate
from aw.core.frequency import (
    allowable_uncertainty_frequency,
    circle_margin_frequency,
    sector_margin_frequency,
)
from aw.errors import AWInputError, LMIInfeasibleError, UnstablePlantError
from aw.study.bench_study import DESIGNS, Study
from aw.study.claims import judge
from aw.study.dynamic import DYNAMIC, dynamic_record
from aw.study.oscillation import DEFAULT_WINDOW, sustained_oscillation
from aw.study.regional import regional_record
from aw.study.reproducibility import (
    BOUND_RTOL,
    COMPENSATOR_GAMMA_LARGE,
    COMPENSATOR_RUN_RTOL,
    FIGURE_RTOL,
    MARGIN_ATOL,
    UIO_RTOL,
    negative,
    within,
)
from aw.study.windup import measure, saturation_switches, windup_present

__all__ = ["ACTUATORS", "OUTPUTS", "SCENARIO", "STALL_RPM", "actuator_runs", "compare_records",
           "failed_record", "probe_rows", "record_study", "study_record"]

#: entries of a record that describe the run, not the bench: never compared
RUN_ENTRIES = frozenset({"seconds", "pid", "worker", "code_version"})

#: name under which a scenario's reference profile is added to the bench
SCENARIO = "scenario"
#: an engine speed below this [rpm] in any run counts as a stall (passenger-car idle
#: speeds are 700–900 rpm; below about 500 rpm a real engine dies)
STALL_RPM = 500.0
#: the bench's outputs and actuators, in the order of the record's column names
OUTPUTS = ("torque", "speed")
ACTUATORS = ("pedal", "dyno")


def _bench(params: Bench | Mapping, scenario: Mapping | None) -> tuple[Bench, str]:
    if isinstance(params, Bench):
        raw = copy.deepcopy(params.raw)
        tmap = params.torque_map
    else:
        raw, tmap = copy.deepcopy(dict(params)), None
    if scenario is None:
        return (params if isinstance(params, Bench) else Bench.from_dict(raw)), "fig7"
    raw.setdefault("references", {}).setdefault("profiles", {})[SCENARIO] = copy.deepcopy(
        dict(scenario))
    return Bench.from_dict(raw, torque_map=tmap), SCENARIO


def _regional(bench: Bench, profile: str, options: Any) -> dict:
    """``aw.study.regional.regional_record`` for a bench unstable at trim, on the scenario."""
    unstable = bench.allowing_unstable_plant()
    try:
        loop = unstable.loop
    except (AWInputError, LMIInfeasibleError, np.linalg.LinAlgError, ValueError) as exc:
        return {"regional_error": f"{type(exc).__name__}: {exc}"[:300]}
    ref = unstable.reference_profile(profile)
    return regional_record(loop, ref, ref.duration, options)


def failed_record(stage: str, exc: BaseException) -> dict:
    """The record of a point that failed before its study could start (same keys for the
    outcome, every claim ``None``)."""
    rec: dict[str, Any] = {"ok": False, "error": f"{type(exc).__name__}: {exc}"[:500],
                           "error_stage": stage}
    for name, verdict in judge(rec).items():
        rec[f"claim_{name}"] = verdict.holds
    return rec


def actuator_runs(study: Study, gains: Mapping[str, np.ndarray | None],
                  actuator: bool | Any = True) -> dict[str, dict]:
    """The evidence of claim C3 for an actuator: each gain's run with it on the nonlinear
    bench (the study's actuator profile), and the unconstrained run with the same actuator
    (no limit anywhere on the input path: an oscillation there is the linear loop's).

    Parameters
    ----------
    study : Study
    gains : Mapping
        Name → AW gain (``None``: no AW); ``"unconstrained"`` is reserved.
    actuator : bool or control.StateSpace
        As ``Study.simulate``: ``True`` the actuator (31), or an m × m actuator.

    Returns
    -------
    dict
        Name → ``{"oscillating", "tail_p2p_Nm", "switches"}``: the oscillation criterion
        (``aw.study.oscillation.sustained_oscillation``) on the shaft torque ("a limit cycle
        at the shaft torque tracking", Section VII.C; a divergence counts), the tail's
        peak-to-peak [Nm] (``None`` for a run that diverged) and, for the saturated runs,
        the saturation switches in the criterion's tail.
    """
    y_range = study.bench.parameters.y_range
    runs = {name: study.simulate(L, profile=study.actuator_profile, actuator=actuator)
            for name, L in gains.items()}
    runs["unconstrained"] = study.simulate(None, profile=study.actuator_profile,
                                           actuator=actuator, saturated=False)
    out = {}
    for name, run in runs.items():
        verdict = sustained_oscillation(run, output=0, inputs=False)
        tail = verdict.tail_p2p("y")  # empty for a run that diverged (no finite tail)
        ev: dict[str, Any] = {"oscillating": bool(verdict.detected),
                              "tail_p2p_Nm": float(tail[0] * y_range[0]) if tail else None}
        if name != "unconstrained":
            ev["switches"] = saturation_switches(run, 2 * DEFAULT_WINDOW)
        out[name] = ev
    return out


def record_study(params: Bench | Mapping, scenario: Mapping | None = None,
                 settings: Mapping[str, Any] | None = None) -> tuple[Study, str]:
    """The study of a record and the name of its scenario's profile (``study_record``'s
    arguments): the weighting rule on the scenario, the runs with (31) on Fig. 8's profile
    for Fig. 7's scenario and on the scenario otherwise, the UIO rule by the exact twin.

    Parameters
    ----------
    params, scenario, settings : as ``study_record``.

    Returns
    -------
    (Study, str)
        Nothing is computed yet (the study's figures are computed on first use).
    """
    bench, profile = _bench(params, scenario)
    kwargs = {"certify_uio": False, **dict(settings or {})}
    return Study(bench, weights_profile=profile,
                 actuator_profile="fig8" if profile == "fig7" else profile, **kwargs), profile


def study_record(params: Bench | Mapping, scenario: Mapping | None = None,
                 settings: Mapping[str, Any] | None = None) -> dict:
    """The record of one (bench, scenario, design settings).

    Parameters
    ----------
    params : a ``Bench`` or its parameter dict (the shape of ``aw/data/bench_parameters.json``).
    scenario : a reference profile (the JSON shape of a ``references.profiles`` entry) used
        for the weighting rule, Fig. 7's runs and Fig. 8's runs with (31); ``None``: the
        bench's own ``fig7``/``fig8`` profiles.
    settings : keyword arguments of ``aw.study.Study`` (e.g. ``alpha_grid``); the record's
        default is ``certify_uio=False`` (the UIO rule decided by the exact twin).

    Returns
    -------
    dict
        Flat: numbers, booleans, strings and ``None``; ``ok``; ``seconds``;
        ``claim_C1`` … ``claim_C7`` (True, False or None where not testable). The windup
        measures of ``aw.study.windup`` for the runs ``unconstrained`` (no limit on the input
        path), ``linear`` (the linearised bench, no limit), ``no_AW``, ``AW`` and
        ``AW_QcRc``: ``iae_<output>_<run>``, ``recovery_<output>_<run>``,
        ``overshoot_<output>_<run>``, ``deviation_<output>_<run>`` (against the
        unconstrained run), ``diverged_<run>``, ``saturation_s_<actuator>_<run>`` for the
        saturated runs (``saturation_s_<actuator>`` without a suffix: no AW); ``windup``,
        the premise of C2–C4 (``aw.study.windup.windup_present``); where it holds,
        ``iae_<output>_search_<Qc>_<r_pedal>_<r_dyno>`` for every weighting of
        ``Study.weighting_search`` (claim C2w), and the dynamic compensators' columns
        (``aw.study.dynamic.dynamic_record``, suffixes ``_full_order``,
        ``_full_order_ball``, ``_reduced_order``). For the runs with (31):
        ``oscillating_act_<run>``, ``tail_p2p_act_<run>`` and, for the saturated ones,
        ``switches_act_<run>`` (saturation switches in the detector's tail).
    """
    t0 = time.perf_counter()
    rec: dict[str, Any] = {"ok": False, "error": None, "error_stage": None}
    stage = "bench"
    try:
        study, profile = record_study(params, scenario, settings)
        bench = study.bench
        stage = "trim and linearisation"
        try:
            loop = study.loop
        except UnstablePlantError:  # the global results do not apply: judge it regionally
            rec["plant_stable"] = False
            rec.update(_regional(bench, profile, study.options))
            raise
        rec["plant_stable"] = True
        rep = bench.report
        rec.update(slowest_pole_rad_s=rep["slowest_pole_rad_s"],
                   bandwidth_torque_rad_s=rep["bandwidth_torque_rad_s"],
                   bandwidth_speed_rad_s=rep["bandwidth_speed_rad_s"],
                   controller_order=rep["controller_order"],
                   delta_norm=bench.delta_tilde_norm[1])
        stage = "designs"
        designs = study.designs
        rec["alpha2"] = study.alpha_choice[0].alpha[1]
        stage = "analysis"
        act = bench.actuator_uncertainty
        for name in DESIGNS:
            L = designs[name].L
            lp = loop.lure(L)
            rec[f"circle_certified_{name}"] = bool(designs[name].verified)
            rec[f"gamma_{name}"] = allowable_uncertainty_frequency(lp).value
            rec[f"kappa_{name}"] = float(min(sector_margin_frequency(lp).value, 1e300))
            rec[f"h2_bound_{name}"] = designs[name].h2_bound
            try:
                la = loop.with_actuator(L, act)
            except AWInputError:  # unsaturated loop with (31) unstable
                rec[f"known_margin_{name}"], rec[f"known_certified_{name}"] = None, False
                rec[f"known_circle_certified_{name}"] = False
                continue
            margin = circle_margin_frequency(la).value
            rec[f"known_margin_{name}"] = margin
            certified = margin < 0.0
            rec[f"known_circle_certified_{name}"] = bool(certified)
            if not certified:
                certified = lure_circle_certificate(la.balanced()[0], relaxed=True,
                                                    escalate=True,
                                                    options=study.options) is not None
            rec[f"known_certified_{name}"] = bool(certified)
        stage = "simulation"
        unc = study.simulate(None, profile=profile, saturated=False)
        runs = {"unconstrained": unc,
                "linear": study.simulate(None, profile=profile, saturated=False, linear=True),
                "no_AW": study.simulate(None, profile=profile)}
        runs.update({name: study.simulate(designs[name].L, profile=profile)
                     for name in ("AW", "AW_QcRc")})
        measures = {name: measure(run, None if name == "unconstrained" else unc)
                    for name, run in runs.items()}
        for name, m in measures.items():
            for k, channel in enumerate(OUTPUTS):
                rec[f"iae_{channel}_{name}"] = float(m.iae[k])
                rec[f"recovery_{channel}_{name}"] = float(m.recovery[k])
                rec[f"overshoot_{channel}_{name}"] = float(m.overshoot[k])
                if m.deviation is not None:
                    rec[f"deviation_{channel}_{name}"] = float(m.deviation[k])
            rec[f"diverged_{name}"] = m.diverged
            if name in ("no_AW", "AW", "AW_QcRc"):
                for k, actuator in enumerate(ACTUATORS):
                    rec[f"saturation_s_{actuator}_{name}"] = float(m.saturation_s[k])
        n0, n_range = bench.operating_point.y[1], bench.parameters.y_range[1]
        min_speed = min(float(np.min(run.y[:, 1])) * n_range + n0 for run in runs.values())
        rec["min_speed_rpm"] = min_speed
        # below idle the model (29) leaves its domain (no clutch, map clamped, ω may go < 0)
        rec["stalled"] = bool(min_speed < STALL_RPM)
        # without a design suffix: the run without AW, the premise's run
        rec["saturation_s_pedal"], rec["saturation_s_dyno"] = (
            float(v) for v in measures["no_AW"].saturation_s)
        rec["windup"] = windup_present(measures["no_AW"], measures["unconstrained"])
        if rec["windup"]:  # C2w: is it the rule's weighting that fails, or every weighting?
            for trial in study.weighting_search:
                tag = "_".join([trial.Qc, *(f"{r:g}" for r in trial.Rc)])
                for k, channel in enumerate(OUTPUTS):
                    rec[f"iae_{channel}_search_{tag}"] = float(trial.iae[k])
            # and what a dynamic compensator buys over the static gains (chapter 10)
            rec.update(dynamic_record(study, profile, unc, OUTPUTS, ACTUATORS))
        evidence = actuator_runs(study, {name: designs[name].L
                                         for name in ("AW_QcRc", "AW_QcRc_DeltaAct")})
        for name, ev in evidence.items():
            rec[f"oscillating_act_{name}"] = ev["oscillating"]
            rec[f"tail_p2p_act_{name}"] = ev["tail_p2p_Nm"]
            if "switches" in ev:
                rec[f"switches_act_{name}"] = ev["switches"]
        stage = "UIO"
        rec["uio_input_noise"] = study.uio.uio.input_noise
        rec["uio_circle_holds"] = bool(study.uio.circle_certified)
        ratio = study.uio_iae_ratio  # a diverging run gives a non-finite ratio
        rec["uio_iae_ratio"] = ratio if np.isfinite(ratio) else None
        rec["ok"] = True
    except (AWInputError, LMIInfeasibleError, np.linalg.LinAlgError, ValueError,
            ZeroDivisionError, FloatingPointError) as exc:
        rec["error"] = f"{type(exc).__name__}: {exc}"[:500]
        rec["error_stage"] = stage
    for name, verdict in judge(rec).items():
        rec[f"claim_{name}"] = verdict.holds
    rec["seconds"] = time.perf_counter() - t0
    return rec


def compare_records(stored: Mapping, fresh: Mapping) -> tuple[float, list[str]]:
    """A recomputed record against its stored version, at the tolerances of
    ``aw.study.reproducibility``.

    Floats agree within ``FIGURE_RTOL`` (relative; ``UIO_RTOL`` for the UIO's ratio,
    ``COMPENSATOR_RUN_RTOL`` for the dynamic compensators' runs, ``BOUND_RTOL`` for the γ a
    compensator's own LMI (22) certifies; two compensator γ of (20) both at or above
    ``COMPENSATOR_GAMMA_LARGE`` agree; ``MARGIN_ATOL`` absolute for
    the known-actuator margins, which are differences near zero); strings, integers and flags
    exactly, except the flags and verdicts that turn on a knife edge: a known-actuator flag
    whose margin lies within ``MARGIN_ATOL`` of zero on either side, the saturation times of a
    run that diverged on either side (its flag is compared), and a claim's verdict
    where either side is undecided (``None``; the stored verdicts are judged again from the
    stored numbers by ``aw.study.claims.judge``, so a record stored before a claim's rule changed
    is judged by today's rule).

    Parameters
    ----------
    stored, fresh : records of one point (``study_record`` or a sweep row).

    Returns
    -------
    (worst relative difference of the floats compared relatively, the mismatches as
    ``"key: stored → fresh"``; empty when the records agree)
    """
    worst, bad = 0.0, []
    rejudged = {f"claim_{k}": v.holds for k, v in judge(stored).items()} if stored.get(
        "ok") else {}
    edge = set()
    compensator_gammas = {f"gamma_{name}" for name in DYNAMIC}
    compensator_lmis = {f"gamma_lmi_{name}" for name in DYNAMIC}
    compensator_runs = {f"{fig}_{ch}_{name}" for name in DYNAMIC for ch in OUTPUTS
                        for fig in ("iae", "deviation")}
    for design in (*DESIGNS, *DYNAMIC):
        margins = (stored.get(f"known_margin_{design}"), fresh.get(f"known_margin_{design}"))
        if any(isinstance(m, float) and negative(m) is None for m in margins):
            edge |= {f"known_certified_{design}", f"known_circle_certified_{design}"}
    # a run that diverged has no figure but the flag (compared): how long it saturated before
    # it left every bound follows the rounding of a trajectory that is growing without limit
    runs = {k[len("diverged_"):] for k in stored if k.startswith("diverged_")}
    for run in runs:
        if stored.get(f"diverged_{run}") or fresh.get(f"diverged_{run}"):
            edge |= {f"saturation_s_{a}_{run}" for a in ACTUATORS}
            if run == "no_AW":  # also the columns without a suffix
                edge |= {f"saturation_s_{a}" for a in ACTUATORS}
    for key, old in stored.items():
        if key in RUN_ENTRIES or key in edge:
            continue
        new = fresh.get(key)
        if key.startswith("claim_"):
            old = rejudged.get(key, old)
            if old is not None and new is not None and old != new:
                bad.append(f"{key}: {old} → {new}")
            continue
        if isinstance(old, float) and isinstance(new, float):
            if key.startswith("known_margin_"):
                ok = within(new, old, FIGURE_RTOL, MARGIN_ATOL)
            elif key in compensator_gammas:
                ok = min(new, old) >= COMPENSATOR_GAMMA_LARGE or within(new, old)
            elif key in compensator_runs:
                ok = within(new, old, COMPENSATOR_RUN_RTOL)
            elif key in compensator_lmis:  # an SDP's optimum with no exact twin
                ok = within(new, old, BOUND_RTOL)
            else:
                ok = within(new, old, UIO_RTOL if key == "uio_iae_ratio" else FIGURE_RTOL)
                scale = max(abs(new), abs(old))
                if scale > 0 and np.isfinite(scale):
                    worst = max(worst, abs(new - old) / scale)
            if not ok:
                bad.append(f"{key}: {old!r} → {new!r}")
        elif old != new and not (old is None and new is None):
            bad.append(f"{key}: {old!r} → {new!r}")
    return worst, bad


def probe_rows(rows: list[Mapping]) -> list[Mapping]:
    """The stored rows a build recomputes: the first failed point (the failure path and its
    message) and the complete study whose pedal saturates longest without AW (every figure of
    a complete row, on the point that winds up most)."""
    ok = [r for r in rows if r["ok"]]
    return [next(r for r in rows if not r["ok"]), max(ok, key=lambda r: r["saturation_s_pedal"])]
