"""The study: what the paper's experiments and ours compute on the engine bench.

``bench_study`` (:class:`Study`: the three designs, Table I, Figures 7 and 8, the UIO),
``windup`` and ``oscillation`` (the measures and the one oscillation test of a run),
``claims`` (the paper's claims as predicates), ``record`` (one study point as a flat record),
``reproducibility`` (the tolerances of a recomputation), ``weights`` (frequency weights that
cover the bench's actuator families), ``falsify`` (actuators drawn inside and outside a
certified set), ``sweep`` (the family of benches on Dask), and the extensions' bench studies
``iqc`` and ``feedthrough``. The names of ``bench_study`` are re-exported here, imported on
first use (``from aw.study import Study``).
"""

import importlib

__all__ = ["ALPHA_GRID", "DESIGNS", "LABELS", "PAPER_TABLE_I", "UIO_NOISE_GRID",
           "WEIGHT_SEARCH_RC", "WEIGHT_SPAN", "AlphaChoice", "BenchUIO", "Study",
           "Weights", "WeightingTrial", "iae", "peak_to_peak"]


def __getattr__(name: str):
    # the names of ``bench_study``, imported on first use: ``import aw.study.sweep`` (a Dask
    # worker unpickling a sweep task) must not import the whole study stack
    if name in __all__:
        return getattr(importlib.import_module("aw.study.bench_study"), name)
    raise AttributeError(f"module 'aw.study' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
