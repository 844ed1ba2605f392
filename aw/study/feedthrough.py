"""The feedthrough chapter's computation: (L, L̃) against L alone on the chapter-3 example
and on the engine bench in the scenarios of Figs. 7 and 8.

Performance figures of one run (``run_metrics``), each per output:

* IAE, ∫|r − y| dt (``aw.study.iae``);
* overshoot, the largest excursion of y beyond the range of its reference and initial
  value, [min(r, y(0)), max(r, y(0))], in % of that range;
* recovery time, from the end of the last saturation interval to the last instant at
  which the tracking error |r − y| exceeds ``RECOVERY_BAND`` of that range (0 when it stays
  inside the band from then on).

``bench_record`` is the heavy part (designs, simulations and the off-diagonal scan on the
bench); ``benchmarks/feedthrough_data.py`` stores it in ``data/feedthrough.json``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import control
import numpy as np

from aw.core.analysis import analyse, lure_circle_certificate
from aw.core.loop import AWLoop, mismatch_system
from aw.core.synthesis import h2_floor, nominal_design, robust_design
from aw.sim import simulate
from aw.sim.traces import SimulationResult
from aw.study.bench_study import LABELS, Study, iae

__all__ = ["RECOVERY_BAND", "SCAN", "bench_record", "bench_run", "floor_row", "run_metrics",
           "scan_offdiagonal"]

#: band of the recovery time, a fraction of each reference's range.
RECOVERY_BAND = 0.02
#: the off-diagonal entries tried by ``scan_offdiagonal`` (both entries, a 7 × 7 grid).
SCAN = (-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6)


def run_metrics(run: SimulationResult) -> dict:
    """IAE, overshoot [%] and recovery time [s] per output of ``run`` (module docstring).

    Returns
    -------
    dict
        ``iae``, ``overshoot_pct``, ``recovery_s`` (lists, one entry per output) and
        ``saturated_until_s``, the end of the last saturation interval.
    """
    r, y, t = run.r, run.y, run.t
    top = np.maximum(r.max(axis=0), y[0])
    bottom = np.minimum(r.min(axis=0), y[0])
    span = np.maximum(top - bottom, 1e-12)
    over = np.maximum(np.maximum(y - top, bottom - y).max(axis=0), 0.0)
    act_in = run.u_act if run.u_act is not None else run.u_c
    sat = np.any(np.abs(act_in - run.u_p) > 1e-9, axis=1)
    t_end_sat = float(t[np.flatnonzero(sat)[-1]]) if sat.any() else 0.0
    rec = []
    for i in range(y.shape[1]):
        out = np.abs(y[:, i] - r[:, i]) > RECOVERY_BAND * span[i]
        last = float(t[np.flatnonzero(out)[-1]]) if out.any() else 0.0
        rec.append(max(last - t_end_sat, 0.0))
    return {"iae": iae(run).tolist(), "overshoot_pct": (100 * over / span).tolist(),
            "recovery_s": rec, "saturated_until_s": t_end_sat}


def scan_offdiagonal(L_prime: np.ndarray, run: Callable[[np.ndarray, np.ndarray], float],
                     certified: Callable[[np.ndarray, np.ndarray], bool],
                     grid: tuple[float, ...] = SCAN) -> list[dict]:
    """Zero-diagonal feedthroughs ``L̃ = [[0, a], [b, 0]]`` (m = 2) with ``L = L' (I + L̃)``:
    the deficit-driven index stays that of L' (book appendix, :ref:`app-ft-invariance`), so
    only the feedthrough's coupling of the channels changes. ``run(L, L̃)`` is the
    performance figure (lower is better), ``certified(L, L̃)`` the circle criterion.
    """
    rows = []
    for a in grid:
        for b in grid:
            Lt = np.array([[0.0, a], [b, 0.0]])
            if 1.0 - a * b <= 0.0:  # I + L̃ not a P-matrix: ill posed
                continue
            L = L_prime @ (np.eye(2) + Lt)
            rows.append({"a": a, "b": b, "certified": bool(certified(L, Lt)),
                         "cost": float(run(L, Lt))})
    return rows


def floor_row(loop: AWLoop, name: str, Qc, Rc, gamma14: float, options=None) -> dict:
    """(14)'s H2 bound, the H2 floor of any pair (L, L̃) and the room between them."""
    floor = h2_floor(loop, Qc, Rc, options=options)
    return {"weights": name, "gamma_14": gamma14, "floor": floor,
            "room_pct": 100.0 * (gamma14 - floor) / gamma14}


def bench_run(study: Study, L: np.ndarray | None, L_tilde: np.ndarray | None, scenario: str,
              ) -> SimulationResult:
    """The nonlinear bench in the scenario of Fig. 7 (``"fig7"``, no actuator dynamics) or
    Fig. 8 (``"fig8"``, the actuator (31)), with the feedthrough L̃ (as ``Study.simulate``,
    which has no L̃)."""
    plant = study.bench.scaled
    ref = study.bench.reference_profile(scenario)
    act = study.bench.actuator_uncertainty if scenario == "fig8" else None
    return simulate(study.loop, L, plant=plant, reference=ref, duration=ref.duration,
                    actuator=act, delay=np.array(plant.input_delays),
                    output_dt=study.output_dt, labels=LABELS, L_tilde=L_tilde)


def _pairs(study: Study) -> dict[str, tuple[np.ndarray, np.ndarray, object]]:
    """The gains compared on the bench: each design of Table I with L̃ = 0, and the joint
    designs with L̃ (same weights and α)."""
    loop, w, o = study.loop, study.weights, study.options
    ds = study.designs
    zero = np.zeros((loop.m, loop.m))
    alpha = study.alpha_choice[0].alpha
    pairs: dict[str, tuple[np.ndarray, np.ndarray, object]] = {
        name: (d.L, zero, d) for name, d in ds.items()}
    for name, Qc, Rc in (("AW", None, None), ("AW_QcRc", w.Qc, w.Rc)):
        d = nominal_design(loop, Qc, Rc, options=o, feedthrough="offdiagonal")
        pairs[f"{name}+Lt"] = (d.L, d.L_tilde, d)
        if name == "AW_QcRc":
            d = nominal_design(loop, Qc, Rc, options=o, feedthrough="full")
            pairs[f"{name}+Lt full"] = (d.L, d.L_tilde, d)
    d = robust_design(loop, w.Qc, w.Rc, alpha=alpha, options=o, feedthrough="full")
    pairs["AW_QcRc_DeltaAct+Lt"] = (d.L, d.L_tilde, d)
    return pairs


def bench_record(study: Study, *, scan: bool = True) -> dict:
    """Everything the chapter reports on the bench, as JSON-ready numbers.

    Parameters
    ----------
    study : the bench study (``Study(Bench.default())``).
    scan : also the off-diagonal scan (``scan_offdiagonal``, 49 runs).

    Returns
    -------
    dict
        ``designs`` (gains, analysis, Fig. 7 and Fig. 8 metrics per pair), ``floor``,
        ``reference_runs``, ``scan``, ``check`` and ``seconds``.
    """
    t0 = time.perf_counter()
    loop, w, o = study.loop, study.weights, study.options
    rec: dict = {"designs": {}, "floor": [],
                 "reference_runs": {
                     f"{s} {what}": run_metrics(study.simulate(
                         None, saturated=what == "no AW", profile=s, actuator=s == "fig8"))
                     for s in ("fig7", "fig8") for what in ("unconstrained", "no AW")}}
    for name, (L, Lt, d) in _pairs(study).items():
        weighted = name.startswith("AW_QcRc")
        Qc, Rc = (w.Qc, w.Rc) if weighted else (None, None)
        a = analyse(loop, L, Qc, Rc, L_tilde=Lt, options=o)
        row = {"L": L.tolist(), "L_tilde": Lt.tolist(), "h2_bound_design": d.h2_bound,
               "gamma_certified_by_design": d.gamma_certified, "verified": bool(d.verified),
               "analysis": {k: v for k, v in a.as_dict().items()
                            if k not in ("L", "L_tilde", "certificates")}}
        for s in ("fig7", "fig8"):
            row[s] = run_metrics(bench_run(study, L, Lt, s))
        rec["designs"][name] = row
    ds = study.designs
    rec["floor"] = [floor_row(loop, "Qc = I, Rc = I (AW)", None, None, ds["AW"].h2_bound, o),
                    floor_row(loop, "Section-IV Qc, Rc (AW_QcRc)", w.Qc, w.Rc,
                              ds["AW_QcRc"].h2_bound, o)]
    if scan:
        Lp = ds["AW_QcRc"].L

        def cost(L: np.ndarray, Lt: np.ndarray) -> float:
            return float(np.sum(run_metrics(bench_run(study, L, Lt, "fig7"))["iae"]))

        def certified(L: np.ndarray, Lt: np.ndarray) -> bool:
            lp = loop.balanced.scaled.lure(L, Lt)
            return lure_circle_certificate(lp, options=o) is not None

        rec["scan"] = {"design": "AW_QcRc", "scenario": "fig7", "figure": "total IAE",
                       "deficit_h2": float(control.norm(mismatch_system(loop, Lp, w.Qc, w.Rc),
                                                        p=2)),
                       "rows": scan_offdiagonal(Lp, cost, certified)}
    nominal = analyse(loop, ds["AW"].L, options=o)
    rec["check"] = {"AW_sector_margin": nominal.sector_margin.value,
                    "AW_h2_bound": ds["AW"].h2_bound}
    rec["seconds"] = time.perf_counter() - t0
    return rec
