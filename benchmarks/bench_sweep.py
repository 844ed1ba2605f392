"""Cost of one study point and the sweep's throughput.

* one point: ``aw.study.sweep.point.study_point(index, seed)`` in this process, for complete studies
  (points whose bench has a stable linearisation), wall time per point — target < 10 s;
* the sweep: ``aw.study.sweep.runner.run_sweep`` over the same indices with 1 and with 2 Dask
  workers (a fresh ``LocalCluster`` each, its start-up included), points per minute.

Usage: ``python benchmarks/bench_sweep.py [--points N] [--seed S]``. Prints a markdown table
and writes it to ``benchmarks/results_sweep.md``. Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")  # one BLAS thread, as in the sweep's workers

from aw.study.sweep.point import study_point  # noqa: E402
from aw.study.sweep.runner import run_sweep  # noqa: E402

OUT = Path(__file__).resolve().parent / "results_sweep.md"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=6, help="complete studies to time")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()

    # the first complete studies of the sequence (failed trims cost nothing and are skipped)
    indices, serial = [], []
    i = 0
    while len(indices) < args.points:
        t0 = time.perf_counter()
        row = study_point(i, args.seed)
        dt = time.perf_counter() - t0
        if row["ok"]:
            indices.append(i)
            serial.append(dt)
        i += 1
    lines = ["| measurement | points | wall time | per point | points per minute |",
             "| --- | ---: | ---: | ---: | ---: |",
             f"| one point, in process (median; max {max(serial):.1f} s) | {len(serial)} | "
             f"{sum(serial):.1f} s | {statistics.median(serial):.2f} s | "
             f"{60 * len(serial) / sum(serial):.1f} |"]
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            summary = run_sweep(study_point, indices, out=Path(tmp) / "s.parquet",
                                seed=args.seed, workers=workers, progress=False)
            wall = time.perf_counter() - t0
        assert summary.computed == len(indices), summary
        lines.append(f"| sweep, {workers} worker{'s' if workers > 1 else ''} (cluster start "
                     f"included) | {len(indices)} | {wall:.1f} s | {wall / len(indices):.2f} s"
                     f" | {60 * len(indices) / wall:.1f} |")
    table = "\n".join(lines)
    print(table)
    OUT.write_text(f"Run {time.strftime('%Y-%m-%d %H:%M')} on {os.cpu_count()} cores, seed "
                   f"{args.seed}, points {indices}.\n\n{table}\n")


if __name__ == "__main__":
    main()
