"""One point of the sweep over the bench family: ``study_point(index, seed)``.

The point is drawn from the ranges of ``aw/data/bench_ranges.json`` (``ParameterSpace``,
scrambled Sobol, deterministic from ``(index, seed)``), turned into a bench and a scenario,
and judged by ``aw.study.record.study_record``. The row holds the point's sampled values
(``p_<name>``), the record and the claims; a point that fails — parameters that give no
trim, an unstable linearisation, an infeasible LMI — is a row with ``ok = False`` and the
stage and message of the failure.
"""

from __future__ import annotations

import time
from typing import Any

from aw.errors import AWInputError
from aw.study.record import failed_record, study_record
from aw.study.sweep.scenarios import profile_for
from aw.study.sweep.space import ParameterSpace, bench_for

__all__ = ["study_point"]


def study_point(index: int, seed: int) -> dict[str, Any]:
    """The sweep's row for point ``index`` of the sequence scrambled with ``seed``.

    Parameters
    ----------
    index : position in the Sobol sequence (≥ 0).
    seed : the scrambling seed (≥ 0).

    Returns
    -------
    dict
        ``index``, ``seed``, ``scenario_family``, ``p_<name>`` for every sampled value
        (``p_scenario.<family>.<parameter>`` for the point's family only), the record of
        ``aw.study.record.study_record`` (``ok``, ``error``, ``claim_C1`` … ``claim_C7``, …) and
        ``seconds`` (the point's wall time).
    """
    t0 = time.perf_counter()
    space = ParameterSpace.from_file()
    point = space.sample(index, seed)
    row: dict[str, Any] = {"index": int(index), "seed": int(seed)}
    row["scenario_family"] = point["family"]
    row.update({f"p_{k}": float(v) for k, v in point["values"].items()})
    try:
        bench = bench_for(point)
        scenario = profile_for(point, bench)
    except (AWInputError, ValueError, ArithmeticError) as exc:
        rec = failed_record("bench and scenario", exc)
    else:
        rec = study_record(bench, scenario)
    row.update(rec)
    row["seconds"] = time.perf_counter() - t0
    return row
