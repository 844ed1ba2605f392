"""Store the bench part of the feedthrough chapter: ``data/feedthrough.json``.

``python benchmarks/feedthrough_data.py [--out data/feedthrough.json] [--no-scan]`` runs
``aw.study.feedthrough.bench_record`` on ``aw.study.Study(aw.bench.Bench.default())``: the
designs with and without L̃, their analyses (κ*, Table I's γ, H2 figures, with twins), the
runs in the scenarios of Figs. 7 and 8 and the off-diagonal scan (a few minutes on two
cores). The chapter reads the file and recomputes part of it on every build.
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

from aw.bench import Bench
from aw.study import Study
from aw.study.feedthrough import bench_record


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="data/feedthrough.json")
    parser.add_argument("--no-scan", action="store_true")
    args = parser.parse_args()
    record = bench_record(Study(Bench.default()), scan=not args.no_scan)
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                                check=False).stdout.strip()
    except OSError:
        commit = ""
    record["code_version"] = commit
    Path(args.out).write_text(json.dumps(record, indent=1, allow_nan=False) + "\n")
    print(f"wrote {args.out} in {record['seconds']:.0f} s")


if __name__ == "__main__":
    main()
