"""The falsification of chapter 5, stored in data/falsification.json (``aw.study.falsify.bench``).

Three certified sets of the default bench (the paper's ball of the robust design, the
weighted classes of the robust design and of AW_QcRc), 4 actuators drawn inside and 4 outside
each, simulated on the nonlinear bench with the saturation (Fig. 8's manoeuvre), and the linear
cause of every oscillating outside draw. A build recomputes some of the trials and compares.

    python tools/falsification.py --out data/falsification.json     # about 2 min
"""

from __future__ import annotations

import argparse
import time

from aw.bench import Bench
from aw.io import write_json
from aw.study import Study
from aw.study.falsify.bench import N_DRAWS, PROFILE, SEED, record
from aw.study.sweep.store import code_version


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    t0 = time.perf_counter()
    study = Study(Bench.default())
    out = {"code_version": code_version(), "seed": SEED, "draws": N_DRAWS, "profile": PROFILE,
           "sets": record(study)}
    out["seconds"] = time.perf_counter() - t0
    write_json(args.out, out)
    print(f"wrote {args.out} in {out['seconds']:.0f} s")


if __name__ == "__main__":
    main()
