"""How far a change of BLAS kernel moves the study's stored figures.

numpy's and scipy's OpenBLAS choose their kernels from the CPU at run time; the variable
``OPENBLAS_CORETYPE`` forces one. This script recomputes the same figures in one subprocess
per kernel and reports, per figure, the largest relative and absolute difference between
kernels, and every boolean or verdict that differs:

- the three sweep points that chapter 7 recomputes (``aw.study.sweep.point.study_point``);
- the live entry of chapter 8 (the robust design's sector γ of the stored gain);
- Table I of the default bench (the designs' gains, which sit on flat optima, and their
  certified figures);
- the sector-multiplier L2 bounds of chapter 8's servo loop (an SDP with a degenerate optimum
  that the solver fails on at the default strictness under some kernels).

Each recomputed sweep point is also compared with its stored row (``stored``): the stored
sweep was computed by older code on another machine, so that difference measures what a
stored figure of a design's gain may move by when the solver's path changes (a gain on a
flat optimum, the data's coordinates) — more than a kernel alone.

Usage::

    python tools/kernel_spread.py --out data/kernel_spread.json [--kernels Haswell,Sandybridge]

The result is stored data (``data/kernel_spread.json``); ``aw.tolerances`` states the
tolerances that the chapters and tests use, each with the measured spread that justifies
it.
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
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP = {"seconds", "pid", "worker", "code_version"}


def _probe_indices() -> list[tuple[int, int]]:
    from aw.study.record import probe_rows
    from aw.study.sweep.store import read_sweep

    rows = read_sweep(ROOT / "data" / "sweep.parquet").to_pylist()
    return [(int(r["index"]), int(r["seed"])) for r in probe_rows(rows)]


def compute() -> dict:
    """Every figure of this kernel, flat: ``{name: value}``."""
    import numpy as np

    from aw.bench import Bench
    from aw.core.synthesis import nominal_design
    from aw.examples import servo_loop
    from aw.iqc import iqc_analysis
    from aw.iqc.design import l2_design
    from aw.iqc.loops import mismatch_channel, uncertainty_channel
    from aw.study import Study
    from aw.study.sweep.point import study_point

    out: dict = {}
    for index, seed in _probe_indices():
        row = study_point(index, seed)
        out.update({f"sweep[{index}].{k}": v for k, v in row.items() if k not in SKIP})
    stored = json.loads((ROOT / "data" / "multipliers.json").read_text())
    bench = Bench.default()
    robust = next(r for r in stored["table1"] if r["design"] == "AW_QcRc_DeltaAct")
    live = iqc_analysis(uncertainty_channel(bench.loop, np.array(robust["L"])), "sector",
                        performance=True)
    out["multipliers.live_gamma_sector"] = 1.0 / live.l2_gain
    servo = servo_loop()
    for name, L in (("h2", nominal_design(servo).L), ("l2", l2_design(servo).L)):
        res = iqc_analysis(mismatch_channel(servo, L), "sector", performance=True)
        out[f"multipliers.servo_{name}_l2_sector"] = res.l2_gain
    tab = Study(bench).table1()
    for row in tab["rows"]:
        for key, value in row.items():
            if key == "L":
                L = np.asarray(value, dtype=float)
                out[f"table1.{row['design']}.L_max_entry"] = float(np.abs(L).max())
                for i, v in enumerate(L.ravel()):
                    out[f"table1.{row['design']}.L[{i}]"] = float(v)
            elif isinstance(value, (int, float, bool)) or value is None:
                out[f"table1.{row['design']}.{key}"] = value
    return out


def _run(kernel: str) -> dict:
    env = {**os.environ, "OPENBLAS_CORETYPE": kernel, "OPENBLAS_NUM_THREADS": "1",
           "OMP_NUM_THREADS": "1", "RERUN_ANALYTICS": "false"}
    proc = subprocess.run([sys.executable, __file__, "--child"], capture_output=True,
                          text=True, env=env, cwd=ROOT, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"kernel {kernel}: {proc.stderr.strip().splitlines()[-1]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def stored_spread(results: dict[str, dict]) -> dict:
    """Per float of a recomputed sweep point: the largest difference from its stored row
    over the kernels (relative to the larger magnitude, and absolute)."""
    from aw.study.sweep.store import read_sweep

    rows = {int(r["index"]): r for r in read_sweep(ROOT / "data" / "sweep.parquet").to_pylist()}
    out = {}
    for key in next(iter(results.values())):
        if not key.startswith("sweep["):
            continue
        index, name = int(key[6:key.index("]")]), key[key.index("]") + 2:]
        old = rows[index].get(name)
        vals = [r.get(key) for r in results.values()]
        if isinstance(old, float) and all(isinstance(v, float) for v in vals) and all(
                math.isfinite(x) for x in (old, *vals)):
            diff = max(abs(v - old) for v in vals)
            scale = max(abs(old), *(abs(v) for v in vals))
            out[key] = {"abs": diff, "rel": diff / scale if scale > 0 else 0.0,
                        "stored": old, "values": vals}
    return out


def spread(results: dict[str, dict]) -> dict:
    """Per figure: the largest relative and absolute difference between kernels."""
    kernels = list(results)
    first = results[kernels[0]]
    floats, discrete = {}, {}
    for key in first:
        vals = [results[k].get(key) for k in kernels]
        if all(isinstance(v, float) and math.isfinite(v) for v in vals):
            diff = max(vals) - min(vals)
            scale = max(abs(v) for v in vals)
            floats[key] = {"abs": diff, "rel": diff / scale if scale > 0 else 0.0,
                           "values": vals}
        elif len({json.dumps(v) for v in vals}) > 1:
            discrete[key] = vals
    return {"floats": floats, "discrete": discrete}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kernels", default="Haswell,Sandybridge")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(compute()))
        return 0
    kernels = args.kernels.split(",")
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = dict(zip(kernels, pool.map(_run, kernels), strict=True))
    sp = spread(results)
    groups: dict[str, float] = {}
    for key, d in sp["floats"].items():
        group = key.split(".")[0] + "." + key.split(".")[-1].split("[")[0]
        groups[group] = max(groups.get(group, 0.0), d["rel"])
    worst = sorted(((d["rel"], k) for k, d in sp["floats"].items()), reverse=True)[:15]
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=ROOT, check=False).stdout.strip()
    record = {"kernels": kernels, "produced_by": {"script": "tools/kernel_spread.py",
                                                  "git_commit": commit,
                                                  "seconds": round(time.perf_counter() - t0)},
              "worst_relative": [{"figure": k, "rel": r, "abs": sp["floats"][k]["abs"],
                                  "values": sp["floats"][k]["values"]} for r, k in worst],
              "discrete_differences": sp["discrete"], "floats": sp["floats"],
              "stored_vs_fresh": stored_spread(results)}
    text = json.dumps(record, indent=1, sort_keys=False)
    if args.out:
        args.out.write_text(text + "\n")
    for r, k in worst:
        print(f"{r:9.2e}  {k}")
    print("discrete:", json.dumps(sp["discrete"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
