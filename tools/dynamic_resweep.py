"""Give the stored sweep's winding-up points the dynamic compensators' columns, in place in
data/sweep.parquet (``aw.study.dynamic.dynamic_record``, which ``study_record`` adds where
windup is present: the full-order compensator, its robust version for the ball of (31) and
the reduced-order one).

Only those columns are computed: for each row with ``windup`` true, the point's study is
rebuilt from its index and seed exactly as ``study_point`` builds it (``bench_for``,
``profile_for``, ``record_study``), its unconstrained run simulated again and each
compensator designed, simulated and analysed; every other column of the row is kept as it
was computed. A build's probe (chapter 7) recomputes a whole winding-up point with today's
``study_record`` and compares every stored column, these included.

    python tools/dynamic_resweep.py --out data/sweep.parquet --workers 2   # about 20 min
    python tools/dynamic_resweep.py --out data/sweep.parquet --only reduced_order_robust

``--only`` computes the named compensators alone (a compensator added to ``DYNAMIC``); the
other compensators' columns are kept as stored.

The file's metadata keeps the sweep's own entries and adds ``dynamic_resweep…`` (the
command, the code version, the date).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from datetime import UTC, datetime
from pathlib import Path

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")  # one BLAS thread per worker, as in the sweep

import pyarrow as pa  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

from aw.study.dynamic import DYNAMIC, compensator_record  # noqa: E402
from aw.study.record import ACTUATORS, OUTPUTS, record_study  # noqa: E402
from aw.study.sweep.scenarios import profile_for  # noqa: E402
from aw.study.sweep.space import ParameterSpace, bench_for  # noqa: E402
from aw.study.sweep.store import code_version  # noqa: E402


def columns(index: int, seed: int, names: tuple[str, ...]) -> tuple[int, dict]:
    """The columns of the compensators ``names`` at point ``index`` (its study rebuilt as
    ``study_point``)."""
    point = ParameterSpace.from_file().sample(index, seed)
    bench = bench_for(point)
    study, profile = record_study(bench, profile_for(point, bench))
    unc = study.simulate(None, profile=profile, saturated=False)
    rec: dict = {}
    for name in names:
        rec.update(compensator_record(study, name, profile, unc, OUTPUTS, ACTUATORS))
    return index, rec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", nargs="+", choices=sorted(DYNAMIC), default=list(DYNAMIC),
                    help="the compensators to compute (default: every one of DYNAMIC)")
    args = ap.parse_args()
    names = tuple(args.only)
    t0 = time.perf_counter()
    table = pq.read_table(args.out)
    rows = table.to_pylist()
    todo = [(r["index"], r["seed"]) for r in rows if r.get("ok") and r.get("windup")]
    print(f"{len(todo)} winding-up points", flush=True)
    found: dict[int, dict] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        for k, (index, cols) in enumerate(pool.map(columns, *zip(*todo, strict=True),
                                                         [names] * len(todo))):
            found[index] = cols
            if (k + 1) % 25 == 0:
                print(f"{k + 1}/{len(todo)} in {time.perf_counter() - t0:.0f} s", flush=True)
    keys = sorted({k for cols in found.values() for k in cols})
    for key in keys:
        values = [found.get(r["index"], {}).get(key) for r in rows]
        if key in table.column_names:
            table = table.drop_columns([key])
        table = table.append_column(key, pa.array(values))
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    # a run for some compensators keeps the entries of the run that computed the others
    tag = "dynamic_resweep" + ("" if set(names) == set(DYNAMIC) else "_" + "+".join(names))
    meta.update({tag: "python " + " ".join(shlex.quote(a) for a in sys.argv),
                 f"{tag}_code_version": code_version(),
                 f"{tag}_created": datetime.now(UTC).isoformat()})
    table = table.replace_schema_metadata({k.encode(): v.encode() for k, v in meta.items()})
    tmp = Path(args.out).with_suffix(".tmp.parquet")
    pq.write_table(table, tmp)
    tmp.replace(args.out)  # nothing half-written
    failed = sum(1 for cols in found.values() for k in cols if k.endswith("_error"))
    print(f"wrote {len(keys)} columns for {len(found)} points ({failed} designs failed) in "
          f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
