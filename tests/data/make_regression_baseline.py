"""Baseline of the study's figures before the structure refactor (commit 2502088)."""
import json, subprocess
import numpy as np
from aw import bench, study
from aw.analysis import small_gain_margin, sector_margin, allowable_uncertainty, h2_bound
from aw.synthesis import best_small_gain, nominal_design, robust_design
from aw.examples import servo_loop, distillation_loop
from aw.observer import extended_loop_circle_frequency

out = {"commit": subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()}
tab = study.table1()
out["table1"] = {r["design"]: {k: r[k] for k in ("gamma_margin", "gamma_margin_frequency", "gamma_margin_relaxed", "h2_bound", "sector_margin")} for r in tab["rows"]}
out["table1"]["L"] = {r["design"]: r["L"] for r in tab["rows"]}
out["actuator_uncertainty_hinf"] = tab["actuator_uncertainty_hinf"]
out["robust_alpha"] = tab["robust_alpha"]
out["uio"] = {k: tab["uio"][k] for k in ("input_noise", "extended_loop_gamma_margin", "extended_loop_gamma_margin_frequency", "iae_ratio_vs_measured", "observer_poles")}
designs = study.bench_designs()
loop = study.bench_loop()
L = designs["AW_QcRc_DeltaAct"].L
out["uio"]["kappa_ext"] = extended_loop_circle_frequency(loop, L, study.bench_uio().uio).value
w = study.section_iv_weights()
out["weights"] = {"Qc": np.diag(w.Qc).tolist(), "Rc": np.diag(w.Rc).tolist()}
out["alpha_tried"] = [list(t) for t in study.robust_alpha()[0].tried]
out["small_gain"] = {name: small_gain_margin(loop, d.L) for name, d in designs.items()}
out["small_gain"]["none"] = small_gain_margin(loop, None)
sg_best, L_sg, _ = best_small_gain(loop)
out["small_gain"]["best"] = sg_best
out["delta_tilde_grid"] = bench.delta_tilde_norm()[0]
fig7 = {"unconstrained": study.simulate_bench(None, saturated=False),
        "AW": study.simulate_bench(designs["AW"].L),
        "AW_QcRc": study.simulate_bench(designs["AW_QcRc"].L)}
fig8 = {"unconstrained": study.simulate_bench(None, saturated=False, actuator=True, profile="fig8"),
        "AW_QcRc": study.simulate_bench(designs["AW_QcRc"].L, actuator=True, profile="fig8"),
        "AW_QcRc_DeltaAct": study.uio_runs()[0], "AW_UIO": study.uio_runs()[1]}
out["iae_fig7"] = {k: study.iae(r).tolist() for k, r in fig7.items()}
out["iae_fig8"] = {k: study.iae(r).tolist() for k, r in fig8.items()}
out["p2p_fig8"] = {k: study.peak_to_peak(r, 0, 3.0) for k, r in fig8.items()}
rep = bench.bench_report()
out["bench_report"] = {k: v for k, v in rep.items() if isinstance(v, (int, float)) and k != "design_seconds"}
# chapter 3 and 4 examples
sl = servo_loop()
d = nominal_design(sl)
out["servo"] = {"h2_bound": d.h2_bound, "kappa": sector_margin(sl, d.L).value,
                "h2_bound_paper_form": nominal_design(sl, h2_form="paper").h2_bound,
                "h2_bound_Rc": nominal_design(sl, Rc=np.diag([10.0, 1.0])).h2_bound}
dl = distillation_loop()
pts = {}
for ratio in (0.1, 1e3, 1e7):
    r = robust_design(dl, alpha=(ratio, 1.0))
    pts[repr(ratio)] = {"gamma_certified": r.gamma_certified, "h2_bound": r.h2_bound,
                        "gamma_lmi": allowable_uncertainty(dl, r.L).value,
                        "gamma_relaxed": allowable_uncertainty(dl, r.L, multiplier="relaxed").value}
out["distillation"] = pts
json.dump(out, open("tests/data/regression_baseline.json", "w"), indent=1, allow_nan=False)
print("done")
