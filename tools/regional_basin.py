"""The simulated basin of attraction of the regional bench on a 2-D slice, stored in
data/regional_basin.json (chapter 7).

For each region of data/regional_bench.json (no AW, and the gain designed for the region),
the saturated loop of that bench — the linearised plant with the saturation, the model the
region is certified for — is simulated from every point of a grid on the slice spanned by
the shaft twist and the engine speed (plant states 0 and 2 of the scaled bench, the other
states and the controller at 0), and each run is classified converged / diverged /
undecided (``aw.study.regional.basin_slice``). The grid covers ±1.5 × the reach of the
larger region's slice along the twist and ±3 × along the speed: the twist decays on its own
(the shaft mode is stable) and the basin's edge lies along the speed, the direction of the
unstable mode.

    python tools/regional_basin.py --out data/regional_basin.json     # about 3 min
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from aw.io import write_json
from aw.study.regional import basin_slice, read_regional_bench, slice_ellipse
from aw.study.sweep.store import code_version

ROOT = Path(__file__).resolve().parents[1]
#: the slice: shaft twist Δφ and engine speed ω_E (scaled plant states of aw.bench.model)
AXES = (0, 2)
#: grid points per axis, and its half-widths in multiples of the larger region's reach
POINTS = 31
SPAN = (1.5, 3.0)
DURATION = 20.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    t0 = time.perf_counter()
    reg, loop = read_regional_bench(ROOT / "data" / "regional_bench.json")
    reach = np.max([1.0 / np.sqrt(np.diag(slice_ellipse(r["P"], AXES)))
                    for r in reg["regions"].values()], axis=0)
    a = np.linspace(-SPAN[0] * reach[0], SPAN[0] * reach[0], POINTS)
    b = np.linspace(-SPAN[1] * reach[1], SPAN[1] * reach[1], POINTS)
    out = {"code_version": code_version(), "axes": list(AXES), "duration": DURATION,
           "a": a.tolist(), "b": b.tolist(), "basins": {}}
    for name, r in reg["regions"].items():
        L = None if name == "no AW" else np.array(r["L"])
        grid = basin_slice(loop, L, AXES, a, b, duration=DURATION)
        out["basins"][name] = grid.tolist()
        print(name, {v: int((grid == v).sum()) for v in (1, 0, -1)}, flush=True)
    out["seconds"] = time.perf_counter() - t0
    write_json(args.out, out)
    print(f"wrote {args.out} in {out['seconds']:.0f} s")


if __name__ == "__main__":
    main()
