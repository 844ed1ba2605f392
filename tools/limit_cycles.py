"""The targeted limit-cycle search of chapter 5 (claim C3), stored in data/limit_cycles.json.

For each design of Table I on the default bench, harmonic balance of the loop of Fig. 4
(``aw.core.harmonic.limit_cycle_search``) with: the actuator (31); a grid over the bench's actuator
families (``uncertainty`` section of the parameter file: ω_n from ω_min to 2 ω_min, ζ from
ζ_min to ζ_max, both channels at the same point of their ranges); and, outside the families,
the slow and lightly damped low-passes of chapter 5's falsification (ω_n 15–150 rad/s,
ζ 0.05–0.3). Every prediction is confirmed or refuted by simulating the Lur'e loop.

Then, per design, the worst actuator of the families (``aw.core.harmonic.worst_actuator``):
the harmonic-balance residual minimised over ω_n in [ω_min, 4 ω_min] and ζ in
[ζ_min, ζ_max] per channel, independently, by a bounded search; harmonic balance at the
actuator found, and that actuator on the nonlinear bench (Fig. 8's manoeuvre, saturated and
unconstrained runs, C3's criterion, ``aw.study.record.actuator_runs``).

    python tools/limit_cycles.py --out data/limit_cycles.json     # about 10 min
"""

from __future__ import annotations

import argparse
import time

from aw.bench import Bench
from aw.core.harmonic import limit_cycle_search, lowpass_actuator, worst_actuator
from aw.io import write_json
from aw.study import Study
from aw.study.oscillation import MIN_CROSSINGS
from aw.study.record import actuator_runs
from aw.study.sweep.store import code_version
from aw.study.weights import bench_families


def actuator_grid(bench: Bench) -> dict[str, tuple[str, object]]:
    """Name → (region, actuator) of the search."""
    fam = bench_families(bench.raw)
    u = bench.actuator_dynamics
    grid = {"(31)": ("(31)", lowpass_actuator((u.wn_alpha, u.wn_TD), (u.zeta_alpha, u.zeta_TD)))}
    for f in (1.0, 2.0):
        for k, z in enumerate((0.0, 0.5, 1.0)):
            zeta = tuple(c.zeta_min + z * (c.zeta_max - c.zeta_min) for c in fam)
            wn = tuple(f * c.wn_min for c in fam)
            grid[f"family ωn = {f:g} ωmin, ζ point {k}"] = ("family", lowpass_actuator(wn, zeta))
    for wn in (15.0, 50.0, 150.0):
        for zeta in (0.05, 0.3):
            grid[f"slow ωn = {wn:g}, ζ = {zeta:g}"] = ("outside", lowpass_actuator(
                (wn, wn), (zeta, zeta)))
    return grid


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    t0 = time.perf_counter()
    bench = Bench.default()
    study = Study(bench)
    grid = actuator_grid(bench)
    acts = {name: act for name, (_, act) in grid.items()}
    out = {"code_version": code_version(), "designs": {}}
    for name, d in study.designs.items():
        rows = limit_cycle_search(study.loop, d.L, acts)
        for r in rows:
            r["region"] = grid[r["actuator"]][0]
        out["designs"][name] = rows
    fam = bench_families(bench.raw)
    box = tuple((c.wn_min, 4.0 * c.wn_min, c.zeta_min, c.zeta_max) for c in fam)
    out["worst_box"] = [list(b) for b in box]
    out["worst"] = {}
    for name, d in study.designs.items():
        worst = worst_actuator(study.loop, d.L, box)
        ev = actuator_runs(study, {name: d.L},
                           actuator=lowpass_actuator(tuple(worst["wn"]), tuple(worst["zeta"])))
        worst["bench"] = ev
        worst["bench_limit_cycle"] = bool(
            ev[name]["oscillating"] and ev[name]["switches"] >= MIN_CROSSINGS
            and not ev["unconstrained"]["oscillating"])
        out["worst"][name] = worst
        print(name, worst["residual"], worst["status"], worst["bench_limit_cycle"], flush=True)
    out["seconds"] = time.perf_counter() - t0
    write_json(args.out, out)
    print(f"wrote {args.out} in {out['seconds']:.0f} s")


if __name__ == "__main__":
    main()
