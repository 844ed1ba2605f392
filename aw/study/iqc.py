"""The multiplier study of the bench (book chapter 8), computed once and stored.

``bench_multipliers`` gathers, for the three designs of Table I: the paper's multiplier (20)
margin, the Table-I margin ``1/μ`` under the sector and Zames–Falb classes
(``aw.iqc.loops.uncertainty_channel``), the small-gain cap, and, for the weights of
AW_QcRc, the H2 design (14) beside the L2 design (``aw.iqc.design.l2_design``) on the
mismatch channel. ``benchmarks/bench_iqc.py --data data/multipliers.json`` writes it; the
chapter reads it and recomputes one entry live.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from aw.core.analysis import h2_bound, small_gain_margin
from aw.iqc.analysis import iqc_analysis
from aw.iqc.design import l2_design
from aw.iqc.loops import mismatch_channel, uncertainty_channel
from aw.iqc.multipliers import Multiplier
from aw.study.bench_study import Study

__all__ = ["BENCH_POLES", "bench_multipliers", "table1_classes"]

#: the Zames–Falb basis poles (rad/s) of the bench study
BENCH_POLES = (1.0, 10.0, 100.0)


def table1_classes(poles: tuple[float, ...] = BENCH_POLES) -> dict[str, Multiplier]:
    """The classes of Table I under multipliers: sector, ZF static, ZF with ``poles``
    (diagonal: the bench's saturations are decentralised)."""
    return {"sector": Multiplier("sector"), "zf_static": Multiplier("zames-falb"),
            "zf_poles": Multiplier("zames-falb", tuple(poles))}


def bench_multipliers(study: Study, poles: tuple[float, ...] = BENCH_POLES) -> dict[str, Any]:
    """The bench's multiplier study as a JSON-ready dictionary (module docstring)."""
    loop = study.loop
    classes = table1_classes(poles)
    rows = []
    for name, design in study.designs.items():
        chan = uncertainty_channel(loop, design.L)
        res = {k: iqc_analysis(chan, m, performance=True) for k, m in classes.items()}
        rows.append({"design": name, "L": design.L.tolist(), "odd": chan.odd,
                     "gamma_paper_20": study.analyses[name].gamma_margin.value,
                     "small_gain_cap": small_gain_margin(loop, design.L),
                     **{f"gamma_{k}": 1.0 / r.l2_gain for k, r in res.items()},
                     "verified": all(r.verified for r in res.values())})
    w = study.weights
    zf = classes["zf_poles"]
    l2 = l2_design(loop, w.Qc)
    compare = []
    for name, L in (("H2 design (14)", study.designs["AW_QcRc"].L), ("L2 design", l2.L)):
        chan = mismatch_channel(loop, L, w.Qc)
        sector = iqc_analysis(chan, "sector", performance=True)
        dyn = iqc_analysis(chan, zf, performance=True)
        compare.append({"design": name, "L": np.asarray(L).tolist(),
                        "h2_bound": h2_bound(loop, L, w.Qc, w.Rc).value,
                        "l2_sector": sector.l2_gain, "l2_zames_falb": dyn.l2_gain,
                        "verified": bool(sector.verified and dyn.verified)})
    return {"poles": list(poles), "table1": rows, "l2_vs_h2": compare,
            "l2_design_bound": l2.l2_bound, "l2_design_verified": l2.verified}
