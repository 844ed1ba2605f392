"""How far a change of BLAS kernel moves the dynamic compensators' columns of the sweep.

The compensators (``aw.study.dynamic.DYNAMIC``) are defined by SDPs whose optimum is a face
(the least F or gain at the optimum, ``GAIN_RTOL``) or sits on a flat optimum of (22): under
another kernel the solver returns a slightly different compensator with the same certified
bound, and the figures *of that compensator* — γ of (20) by its twin, which magnifies the
residual of a near-cancellation, and its run on the nonlinear bench — move with it. This
script recomputes ``dynamic_record`` for a sample of the stored sweep's winding-up points in
one subprocess per kernel and writes, per column family (``gamma``, ``gamma_lmi``,
``l2_bound``, ``known_margin``, the runs' ``iae`` and ``deviation``, ``saturation_s``), the
largest relative difference between the kernels and the point where it occurs, every flag
that differs, and the records themselves; ``aw.study.reproducibility`` states the
tolerances from it.

    python tools/compensator_spread.py --out data/compensator_spread.json   # about 4 min

The sample: every ``--every``-th winding-up point of the stored sweep and the probe point of
chapter 7, all with the stored seed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FAMILIES = ("gamma_lmi", "gamma", "l2_bound", "known_margin", "iae", "deviation",
            "saturation_s")


def sample(every: int) -> list[tuple[int, int]]:
    """Every ``every``-th winding-up point of the stored sweep and chapter 7's probe."""
    from aw.study.record import probe_rows
    from aw.study.sweep.store import read_sweep

    rows = read_sweep(ROOT / "data" / "sweep.parquet").to_pylist()
    windup = [r for r in rows if r["ok"] and r["windup"]]
    picked = {(int(r["index"]), int(r["seed"])) for r in windup[::every]}
    picked |= {(int(r["index"]), int(r["seed"])) for r in probe_rows(rows) if r["ok"]}
    return sorted(picked)


def compute(points: list[tuple[int, int]]) -> dict:
    """``{index: dynamic_record}`` under this process's kernel."""
    from aw.study.dynamic import dynamic_record
    from aw.study.record import ACTUATORS, OUTPUTS, record_study
    from aw.study.sweep.scenarios import profile_for
    from aw.study.sweep.space import ParameterSpace, bench_for

    out = {}
    for index, seed in points:
        point = ParameterSpace.from_file().sample(index, seed)
        bench = bench_for(point)
        study, profile = record_study(bench, profile_for(point, bench))
        unc = study.simulate(None, profile=profile, saturated=False)
        out[str(index)] = dynamic_record(study, profile, unc, OUTPUTS, ACTUATORS)
    return out


def family(key: str) -> str | None:
    """The column family of a record key (``FAMILIES``), ``None`` for a flag or a name."""
    return next((f for f in FAMILIES if key.startswith(f + "_")), None)


def spread(a: dict, b: dict) -> dict:
    """Per family the largest relative difference (with its point and column), and the
    flags that differ; a run that diverged under either kernel has no figure compared."""
    worst: dict[str, dict] = {}
    flags = []
    for index in a:
        ra, rb = a[index], b[index]
        for key in sorted(set(ra) | set(rb)):
            va, vb = ra.get(key), rb.get(key)
            fam = family(key)
            if isinstance(va, float) and isinstance(vb, float) and fam is not None:
                run = key.split("_", 3)[-1] if fam == "saturation_s" else None
                if run is not None and (ra.get(f"diverged_{run}") or rb.get(f"diverged_{run}")):
                    continue
                scale = max(abs(va), abs(vb))
                rel = 0.0 if scale == 0 or va == vb else abs(va - vb) / scale
                if math.isfinite(rel) and rel >= worst.get(fam, {"rel": -1.0})["rel"]:
                    worst[fam] = {"rel": rel, "point": int(index), "column": key,
                                  "values": [va, vb]}
            elif va != vb:
                flags.append({"point": int(index), "column": key, "values": [va, vb]})
    return {"worst_relative": worst, "differing": flags}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--kernels", default="Haswell,Sandybridge")
    ap.add_argument("--every", type=int, default=20)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:  # the worker: one kernel, the points given
        points = [tuple(map(int, p.split(":"))) for p in args.child.split(",")]
        json.dump(compute(points), sys.stdout)
        return
    t0 = time.perf_counter()
    points = sample(args.every)
    kernels = args.kernels.split(",")
    arg = ",".join(f"{i}:{s}" for i, s in points)

    def run(kernel: str) -> dict:
        env = {**os.environ, "OPENBLAS_CORETYPE": kernel, "OPENBLAS_NUM_THREADS": "1",
               "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
        proc = subprocess.run([sys.executable, __file__, "--out", "-", "--child", arg],
                              capture_output=True, text=True, env=env, check=True)
        return json.loads(proc.stdout)

    with ThreadPoolExecutor(len(kernels)) as pool:
        results = dict(zip(kernels, pool.map(run, kernels), strict=True))
    first = results[kernels[0]]
    report = {"kernels": kernels, "points": [i for i, _ in points],
              "produced_by": "python tools/compensator_spread.py " + " ".join(sys.argv[1:]),
              "created": datetime.now(UTC).isoformat(),
              "seconds": round(time.perf_counter() - t0, 1),
              "between": {k: spread(first, results[k]) for k in kernels[1:]},
              "records": results}
    tmp = Path(args.out).with_suffix(".tmp")
    tmp.write_text(json.dumps(report, indent=1) + "\n")
    tmp.replace(args.out)  # nothing half-written
    for k, s in report["between"].items():
        print(kernels[0], "vs", k)
        for fam, w in s["worst_relative"].items():
            print(f"  {fam:14s} {w['rel']:.2e}  point {w['point']}  {w['column']}")
        print(f"  {len(s['differing'])} flags differ")


if __name__ == "__main__":
    main()
