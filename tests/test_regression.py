"""The study's figures did not change in the structure refactor.

``tests/data/regression_baseline.json`` was written by the code before the refactor (commit
recorded in the file): Table I, the Section-IV weights and the α rule's trials, the
small-gain margins, the UIO figures, the IAE of every trace of Figures 7 and 8, the bench
report, and the chapter-3 and chapter-4 examples. The independent reason for each expected
value is that earlier code, which the book's chapters checked against frequency-domain twins,
python-control and closed forms when it was written.

The structure refactor reproduced it to 1e-6 relative (most figures bit-identically). The
scale- and realisation-free conditioning that followed (unit-norm weights, the three-step
balancing of ``aw.core.linalg.balancing_transformation``) changes the coordinates the solver works
in, so every LMI figure moves within the solver's accuracy: by at most 3.6e-5 relative when
that change was made. The test now pins the study at 1e-4 relative — the tolerance to which a
change of realisation may move a reported figure.

Giving the solver the loop in its own unit of time (``BalancedLoop.scaled``) and the gain
variable at the size of the data (``BalancedLoop.gain_scale``) moved the designs' gains on
their flat optima once more; the figures with an exact twin stayed within 1e-4, those of the
list below did not and are pinned at the tolerances given with them.

The entries listed under ``updated`` in the file were rewritten once, deliberately: the
unconstrained reference lost its last limit (the torque map is continued past its pedal grid)
and Figs. 7/8 became a manoeuvre that winds up (``aw/data/bench_parameters.json``), so the
Section-IV weights changed and with them every weighted design and every run. Every other
entry was reproduced by the new code within the tolerances below before that rewrite.

Under another OpenBLAS kernel (``make test`` runs this file under two) the figures pinned at
RTOL moved by at most 3e-5 relative and the relaxed γ by 1.5e-4
(``data/kernel_spread.json``), inside the tolerances below.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from aw.core.analysis import allowable_uncertainty, sector_margin, small_gain_margin
from aw.core.frequency import sector_margin_frequency
from aw.core.synthesis import best_small_gain, nominal_design, robust_design
from aw.core.uio import extended_loop
from aw.examples import distillation_loop, servo_loop
from aw.study import Study, iae, peak_to_peak

RTOL = 1e-4
#: figures an LMI optimisation gives with no exact twin to pin them (the relaxed multiplier's
#: γ, the robust design's H2 bound on the trade-off's flat optimum), or figures of a gain that
#: sits on a flat optimum: 3e-3. They moved by at most 7.4e-4 with the unit-free conditioning;
#: with the loop's own time the relaxed γ of AW_QcRc moved by 2.2e-3, from its design's gain
#: (the same analysis of the old and the new gain differs by that much, each solved to 1e-8)
RTOL_FREE = 3e-3
#: the robust design of the distillation column at α1/α2 = 1e7: the LMI's norm is ~1e7, the
#: rounding term of the re-check margin dominates, and the design escalates δ to 1e-5 both
#: before and after; its γ moved by 6.6e-3 (to 0.7446 from 0.7496), its H2 bound by 1.9e-3
RTOL_EXTREME = 1e-2
BASE = json.loads((Path(__file__).parent / "data" / "regression_baseline.json").read_text())


def close(new, old, rtol: float = RTOL) -> None:
    np.testing.assert_allclose(np.asarray(new, dtype=float), np.asarray(old, dtype=float),
                               rtol=rtol, atol=0)


pytestmark = [pytest.mark.xdist_group("study"), pytest.mark.pins]


@pytest.fixture(scope="module")
def study(default_study) -> Study:
    return default_study


def test_table1(study):
    tab = study.table1()
    for row in tab["rows"]:
        old = BASE["table1"][row["design"]]
        for key, value in old.items():
            close(row[key], value, RTOL_FREE if key == "gamma_margin_relaxed" else RTOL)
        # the gain is the optimiser's argument, not a figure: it is checked by its certificate
        # — re-checked in numpy — and by its figures above, never pinned. (Under another BLAS
        # kernel one controller state came out of the balancing with the other sign, and with
        # it a row of L: 0.2025 against −0.2025; the states' signs are now canonical,
        # aw.core.linalg.canonical_signs, and the gains of two kernels agree to the solver's
        # accuracy on the flat optimum, data/kernel_spread.json.)
        design = study.designs[row["design"]]
        assert design.verified and design.certificate.verified
        assert np.shape(row["L"]) == np.shape(BASE["table1"]["L"][row["design"]])
    close(tab["actuator_uncertainty_hinf"], BASE["actuator_uncertainty_hinf"])
    assert tab["robust_alpha"] == BASE["robust_alpha"]
    for key in ("input_noise", "extended_loop_gamma_margin",
                "extended_loop_gamma_margin_frequency", "iae_ratio_vs_measured"):
        close(tab["uio"][key], BASE["uio"][key])
    close(tab["uio"]["observer_poles"], BASE["uio"]["observer_poles"])


def test_weights_alpha_and_uio(study):
    close(np.diag(study.weights.Qc), BASE["weights"]["Qc"])
    close(np.diag(study.weights.Rc), BASE["weights"]["Rc"])
    close(np.array(study.alpha_choice[0].tried), np.array(BASE["alpha_tried"]))
    ext = extended_loop(study.loop, study.designs["AW_QcRc_DeltaAct"].L, study.uio.uio)
    close(sector_margin_frequency(ext).value, BASE["uio"]["kappa_ext"])


def test_small_gain(study):
    for name, d in study.designs.items():
        close(small_gain_margin(study.loop, d.L), BASE["small_gain"][name])
    close(small_gain_margin(study.loop, None), BASE["small_gain"]["none"])
    # a certified lower bound of a supremum that may be approached only as ‖L‖ → ∞ (the
    # strictness caps it): never below the old value, and rose by 1.7e-3 with the gain
    # variable at the data's size
    best = best_small_gain(study.loop)[0]
    assert best >= BASE["small_gain"]["best"] * (1 - RTOL)
    close(best, BASE["small_gain"]["best"], RTOL_FREE)
    close(study.bench.delta_tilde_norm[0], BASE["delta_tilde_grid"])


def test_iae_of_figures_7_and_8(study):
    d = study.designs
    fig7 = {"unconstrained": study.simulate(None, saturated=False),
            "AW": study.simulate(d["AW"].L), "AW_QcRc": study.simulate(d["AW_QcRc"].L)}
    fig8 = {"unconstrained": study.simulate(None, saturated=False, actuator=True,
                                            profile="fig8"),
            "AW_QcRc": study.simulate(d["AW_QcRc"].L, actuator=True, profile="fig8"),
            "AW_QcRc_DeltaAct": study.uio_runs[0], "AW_UIO": study.uio_runs[1]}
    for name, run in fig7.items():
        close(iae(run), BASE["iae_fig7"][name])
    for name, run in fig8.items():
        close(iae(run), BASE["iae_fig8"][name])
        # the tail's peak-to-peak is a difference of two samples of a small oscillation
        # (7.8e-3 of the output range for AW_UIO): the runs of the robust gain, which sits
        # on the trade-off's flat optimum, move it most — across three OpenBLAS kernels the
        # AW_UIO trajectory moved by 1.5e-5, its peak-to-peak by 2.5e-6 (3.2e-4 relative)
        robust_gain = name in ("AW_QcRc_DeltaAct", "AW_UIO")
        close(peak_to_peak(run, 0, 3.0), BASE["p2p_fig8"][name],
              RTOL_FREE if robust_gain else RTOL)


#: bench-report entries that are zero in exact arithmetic (the trim's residual, the
#: steady-state error of a loop with integral action): compared at the rounding level of
#: their unit-scaled quantities, absolutely — their relative change is meaningless
ROUNDOFF = {"op_residual": 1e-9, "steady_state_error_max": 1e-12}


def test_bench_report(study):
    report = study.bench.report
    for key, value in BASE["bench_report"].items():
        if key in ROUNDOFF:
            assert abs(value) <= ROUNDOFF[key] and abs(report[key]) <= ROUNDOFF[key], key
        else:
            close(report[key], value)


def test_chapter_examples():
    sl = servo_loop()
    d = nominal_design(sl)
    close(d.h2_bound, BASE["servo"]["h2_bound"])
    close(sector_margin(sl, d.L).value, BASE["servo"]["kappa"])
    close(nominal_design(sl, h2_form="paper").h2_bound, BASE["servo"]["h2_bound_paper_form"])
    close(nominal_design(sl, Rc=np.diag([10.0, 1.0])).h2_bound, BASE["servo"]["h2_bound_Rc"])
    dl = distillation_loop()
    for ratio, old in BASE["distillation"].items():
        r = robust_design(dl, alpha=(float(ratio), 1.0))
        tol = RTOL_EXTREME if float(ratio) >= 1e7 else RTOL_FREE
        close(r.gamma_certified, old["gamma_certified"], tol)
        close(r.h2_bound, old["h2_bound"], tol)
        # figures of the design's gain, which sits on a flat optimum (see RTOL_FREE)
        close(allowable_uncertainty(dl, r.L).value, old["gamma_lmi"], tol)
        close(allowable_uncertainty(dl, r.L, multiplier="relaxed").value, old["gamma_relaxed"],
              tol)
