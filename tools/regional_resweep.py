"""Judge the stored sweep's benches that are unstable at trim regionally: recompute those
points (``aw.study.sweep.point.study_point``, which now gives them a regional record) on the
Dask runner, in place in data/sweep.parquet, and give the other rows their ``plant_stable``.

The points whose row failed with ``UnstablePlantError`` are computed again and their new row
replaces the old (``run_sweep(..., retry_failed=True)`` on those indices only: every other
row is kept as it was computed). For the rows kept, ``plant_stable`` is derived from their
stage: the study got past its trim and linearisation (true) or failed before it (null).

    python tools/regional_resweep.py --out data/sweep.parquet --workers 2

Resumable like the sweep (the rows already recomputed carry a regional record and are
skipped).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys

import pyarrow as pa
import pyarrow.parquet as pq

from aw.study.sweep.point import study_point
from aw.study.sweep.runner import run_sweep
from aw.study.sweep.store import read_sweep

#: stages at or after which the plant's trim and linearisation succeeded
STABLE_STAGES = ("designs", "analysis", "simulation", "UIO")


def unstable_indices(table: pa.Table) -> list[int]:
    """The points to judge regionally: failed as unstable at trim, not yet judged."""
    rows = table.to_pylist()
    return [r["index"] for r in rows
            if (r.get("error") or "").startswith("UnstablePlantError")
            and r.get("plant_stable") is None]


def fill_plant_stable(path: str, meta: dict[str, str]) -> None:
    """``plant_stable`` for the rows computed before the column existed, and the file's
    metadata: the sweep's own (its command, code version and date) with this run's under
    ``regional_resweep…`` (the runner writes its own code version and date)."""
    table = pq.read_table(path)
    written = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    meta = {**meta, "regional_resweep_code_version": written.get("code_version", ""),
            "regional_resweep_created": written.get("created", "")}
    rows = table.to_pylist()
    col = []
    for r in rows:
        v = r.get("plant_stable")
        if v is None and (r["ok"] or r.get("error_stage") in STABLE_STAGES):
            v = True
        col.append(v)
    i = table.column_names.index("plant_stable")
    table = table.set_column(i, pa.field("plant_stable", pa.bool_()), pa.array(col, pa.bool_()))
    pq.write_table(table.replace_schema_metadata({k.encode(): v.encode()
                                                  for k, v in meta.items()}), path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    table = read_sweep(args.out)
    seed = int(table["seed"][0].as_py())
    original = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    meta = {**original,
            "regional_resweep": "python " + " ".join(shlex.quote(a) for a in sys.argv)}
    indices = unstable_indices(table) if "plant_stable" in table.column_names else [
        r["index"] for r in table.to_pylist()
        if (r.get("error") or "").startswith("UnstablePlantError")]
    print(f"{len(indices)} points unstable at trim to judge regionally", flush=True)
    summary = run_sweep(study_point, indices, out=args.out, seed=seed, workers=args.workers,
                        retry_failed=True, metadata=meta, progress=False)
    fill_plant_stable(args.out, meta)
    print(json.dumps(summary.as_dict(), allow_nan=False))


if __name__ == "__main__":
    main()
