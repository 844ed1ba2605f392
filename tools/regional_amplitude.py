"""How much of the Fig. 7 manoeuvre the stored regions of data/regional_bench.json provably
hold, stored in data/regional_amplitude.json (chapter 7).

For each stored region E(P) (no AW and the regional gain, on the stored loop of the bench at
its unstable operating speed), ``aw.core.regional.reference_amplitude`` certifies the largest
reference amplitude ρ for which an invariant ellipsoid E(Q) inside E(P) holds the whole
trajectory from trim; the fraction of the Fig. 7 manoeuvre's amplitude (the largest ‖r(t)‖₂ of
its reference, scaled as the controller sees it, ``aw.study.regional.reference_peak``) that
does is ρ over that amplitude.

    python tools/regional_amplitude.py --out data/regional_amplitude.json     # about 1 min
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from aw.bench import Bench
from aw.core.regional import reference_amplitude
from aw.io import write_json
from aw.study.regional import read_regional_bench, reference_peak
from aw.study.sweep.store import code_version

ROOT = Path(__file__).resolve().parents[1]
#: the manoeuvre whose amplitude is compared
PROFILE = "fig7"


def manoeuvre(speed_rpm: float):
    """The bench's profile at that speed (scaled as the controller sees it)."""
    bench = Bench.default().with_values(
        {("operating_point", "speed"): speed_rpm}).allowing_unstable_plant()
    return bench.reference_profile(PROFILE)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    t0 = time.perf_counter()
    reg, loop = read_regional_bench(ROOT / "data" / "regional_bench.json")
    ref = manoeuvre(reg["speed_rpm"])
    t = np.asarray(ref.times, dtype=float)
    r = np.asarray(ref.scaled(t), dtype=float)  # the breakpoints, for chapter 7's runs
    amplitude = reference_peak(ref, ref.duration)
    out = {"code_version": code_version(), "regions_of": "data/regional_bench.json",
           "profile": PROFILE, "reference_t": t.tolist(), "reference_scaled": r.tolist(),
           "amplitude": amplitude, "regions": {}}
    for name, region in reg["regions"].items():
        amp = reference_amplitude(loop, region["P"], region["L"])
        out["regions"][name] = {
            "rho": amp.rho, "rate": amp.rate, "fraction": amp.rho / amplitude,
            "Q": None if amp.P is None else amp.P.tolist(),
            "verified": bool(amp.certificate is not None and amp.certificate.verified)}
        print(name, amp.rho, amp.rho / amplitude, flush=True)
    out["seconds"] = time.perf_counter() - t0
    write_json(args.out, out)
    print(f"wrote {args.out} in {out['seconds']:.0f} s")


if __name__ == "__main__":
    main()
