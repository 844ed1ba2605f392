"""The ``study`` command: the bench study of one scenario, with every baseline and windup
measure.

``python -m aw study [--scenario NAME] [--bench FILE] [--actuator] --json [--traces
FILE.parquet] [--rrd FILE]`` runs the traces ``unconstrained`` (the nonlinear bench with no
limit on its input path), ``linear`` (the linearised bench, no limit), ``no_AW``, ``AW``,
``AW_QcRc`` and ``AW_QcRc_DeltaAct`` on the bench's reference profile NAME (default
``fig7``, Figure 7's manoeuvre); ``--actuator`` puts the actuator dynamics (31) between
controller and saturation (Figure 8; then also ``AW_UIO``, the robust gain fed by the
unknown input observer). It prints per trace the windup measures of ``aw.study.windup`` in
physical units — IAE, deviation from the unconstrained run, recovery IAE after the last
reference change and overshoot per output (Nm·s / rpm·s; Nm / rpm), saturation time per
actuator (s), diverged — and the windup premise of the claims.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from aw.errors import AWInputError

OUTPUTS = ("torque", "speed")
ACTUATORS = ("pedal", "dyno")


def _bench(path: str | None):  # -> Bench (imported lazily, as every command does)
    from aw.bench import Bench
    from aw.study.sweep.space import ParameterSpace

    if path is None:
        return Bench.default()
    bench = Bench.from_file(path)
    outside = ParameterSpace.from_file().outside(bench.raw)
    if outside:
        raise AWInputError(f"{path}: {outside[0]}"
                           + (f" (and {len(outside) - 1} more)" if len(outside) > 1 else ""))
    return bench


def _runs(study, scenario: str, actuator: bool) -> dict:
    d = study.designs
    runs = {"unconstrained": study.simulate(None, profile=scenario, actuator=actuator,
                                            saturated=False),
            "linear": study.simulate(None, profile=scenario, actuator=actuator,
                                     saturated=False, linear=True),
            "no_AW": study.simulate(None, profile=scenario, actuator=actuator)}
    for name in ("AW", "AW_QcRc", "AW_QcRc_DeltaAct"):
        runs[name] = study.simulate(d[name].L, profile=scenario, actuator=actuator)
    if actuator:
        runs["AW_UIO"] = study.simulate(d["AW_QcRc_DeltaAct"].L, profile=scenario,
                                        actuator=True, estimator=study.uio_estimator)
    return runs


def study_summary(study, scenario: str, actuator: bool) -> tuple[dict, dict]:
    """The command's JSON document and the runs it summarises.

    Parameters
    ----------
    study : aw.study.Study
    scenario : str
        A reference profile of the study's bench.
    actuator : bool
        With the actuator dynamics (31).

    Returns
    -------
    (dict, dict)
        ``{"scenario", "actuator", "traces": {name: measures}, "windup": {...}}`` and the
        runs by name.
    """
    from aw.study.windup import WINDUP_RATIO, WINDUP_SATURATION_S, measure, windup_present

    runs = _runs(study, scenario, actuator)
    y_range = np.array(study.bench.parameters.y_range)
    unc = runs["unconstrained"]
    measures = {k: measure(r, None if k == "unconstrained" else unc) for k, r in runs.items()}

    def per_output(v):
        return None if v is None else dict(zip(OUTPUTS, (v * y_range).tolist(), strict=True))

    traces = {}
    for name, m in measures.items():
        traces[name] = {"iae": per_output(m.iae), "deviation": per_output(m.deviation),
                        "recovery": per_output(m.recovery),
                        "overshoot": per_output(m.overshoot),
                        "saturation_s": dict(zip(ACTUATORS, m.saturation_s.tolist(),
                                                 strict=True)),
                        "diverged": m.diverged}
        if m.diverged:  # strict JSON: a diverged run has no finite measures
            traces[name] = {"diverged": True}
    ratio = measures["no_AW"].iae / measures["unconstrained"].iae
    windup = {"present": windup_present(measures["no_AW"], measures["unconstrained"]),
              "no_AW_over_unconstrained": None if measures["no_AW"].diverged else dict(
                  zip(OUTPUTS, ratio.tolist(), strict=True)),
              "ratio_threshold": WINDUP_RATIO, "saturation_threshold_s": WINDUP_SATURATION_S}
    return {"scenario": scenario, "actuator": actuator, "traces": traces,
            "windup": windup}, runs


def _traces_table(runs: dict, study):
    import pyarrow as pa

    bench = study.bench
    p, op = bench.parameters, bench.operating_point
    first = next(iter(runs.values()))
    cols = {"t": first.t}
    for name, r in runs.items():
        y = r.y * np.array(p.y_range) + op.y
        ref = r.r * np.array(p.y_range) + op.y
        u = r.u_p * np.array(p.u_range) + op.u
        uc = r.u_c * np.array(p.u_range) + op.u
        for k, out in enumerate(OUTPUTS):
            cols[f"{name}.{out}"] = y[:, k]
            cols[f"{name}.{out}_ref"] = ref[:, k]
        for k, act in enumerate(ACTUATORS):
            cols[f"{name}.{act}"] = u[:, k]
            cols[f"{name}.{act}_command"] = uc[:, k]
    return pa.table(cols)


def _cmd_study(args: argparse.Namespace) -> int:
    from aw.study import Study

    bench = _bench(args.bench)
    names = bench.reference_profile_names()
    if args.scenario not in names:
        raise AWInputError(f"--scenario: unknown scenario '{args.scenario}' (the bench has "
                           f"{', '.join(names)})")
    study = Study(bench)
    doc, runs = study_summary(study, args.scenario, args.actuator)
    text = json.dumps(doc, allow_nan=False)
    if args.traces:
        import pyarrow.parquet as pq

        from aw.io import atomic_write

        table = _traces_table(runs, study)
        atomic_write(args.traces, lambda tmp: pq.write_table(table, tmp))
    if args.rrd:
        from aw.io.recording import write_recording

        write_recording(args.rrd, recording_id=f"aw-study-{args.scenario}",
                        figure=args.scenario, results=runs)
    if args.json:
        print(text)
    else:
        for name, tr in doc["traces"].items():
            if tr.get("diverged"):
                print(f"{name:<18} diverged")
                continue
            print(f"{name:<18} IAE torque {tr['iae']['torque']:9.2f} Nm·s  speed "
                  f"{tr['iae']['speed']:9.1f} rpm·s  pedal saturated "
                  f"{tr['saturation_s']['pedal']:5.2f} s")
        print(f"windup present: {doc['windup']['present']}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``study`` command to the ``python -m aw`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of ``python -m aw`` (``build_parser``).
    """
    s = sub.add_parser("study", help="the bench study of one scenario: every baseline and "
                       "the windup measures")
    s.add_argument("--scenario", default="fig7",
                   help="a reference profile of the bench (default fig7, Figure 7's)")
    s.add_argument("--bench", help="a bench parameter file (default: the shipped bench); "
                   "every ranged value must lie in its plausible range")
    s.add_argument("--actuator", action="store_true",
                   help="the actuator dynamics (31) in the loop (Figure 8)")
    s.add_argument("--json", action="store_true", help="print JSON")
    s.add_argument("--traces", help="write the time series to this Parquet file")
    s.add_argument("--rrd", help="write the traces as a rerun recording to this .rrd file")
    s.set_defaults(func=_cmd_study, inputs=("bench",), outputs=("traces", "rrd"))
