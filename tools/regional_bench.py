"""Regional anti-windup on a bench whose plant is unstable at trim, stored in
data/regional_bench.json (chapter 7).

The shipped bench moved to an operating speed of 1400 rpm, on the rising part of its
full-load curve (1250–1750 rpm), where ∂T_E,Stat/∂ω_E > 0 makes the linearisation unstable:
the global designs do not apply (book appendix, section app-plant-stability). For the
saturated loop (9) of that bench, ``aw.core.regional`` certifies the largest region of
attraction along the plant-state axes (objective "axes"): without anti-windup (L = 0) and
with L designed for the region. Each region is stored with the loop it is certified for (the
bench's SYSTEM.json: P is in its plant and controller coordinates) and with its re-check
(``aw.core.regional.region_margins``).

    python tools/regional_bench.py --out data/regional_bench.json     # about 2 min
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from aw.bench import Bench
from aw.core.regional import region_margins, regional_analysis, regional_design
from aw.io import write_json
from aw.study.sweep.store import code_version

#: the operating speed of the stored bench [rpm]: on the rising part of the full-load curve
SPEED_RPM = 1400.0
OBJECTIVE = "axes"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    t0 = time.perf_counter()
    bench = Bench.default().with_values(
        {("operating_point", "speed"): SPEED_RPM}).allowing_unstable_plant()
    loop = bench.loop
    poles = np.linalg.eigvals(bench.linear.A)
    # the loop itself: the H∞ controller's state coordinates of an unstable plant are not
    # unique to the last bit (they differ between BLAS kernels), and P is in them
    out = {"code_version": code_version(), "speed_rpm": SPEED_RPM, "objective": OBJECTIVE,
           "system": bench.system,
           "plant_unstable_poles": [[float(p.real), float(p.imag)] for p in poles
                                    if p.real >= 0],
           "regions": {}}
    for name, region in (("no AW", regional_analysis(loop, None, objective=OBJECTIVE)),
                         ("regional AW", regional_design(loop, objective=OBJECTIVE))):
        rec = region.as_dict()
        rec["L"] = region.L.tolist()
        rec["margins"] = region_margins(loop, region.P, region.L, region.G, region.T,
                                        region.u0)
        out["regions"][name] = rec
        print(name, region.beta, region.certificate.verified, rec["margins"], flush=True)
    out["seconds"] = time.perf_counter() - t0
    write_json(args.out, out)
    print(f"wrote {args.out} in {out['seconds']:.0f} s")


if __name__ == "__main__":
    main()
