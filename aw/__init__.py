"""aw: robust observer-based anti-windup by IQC/LMIs.

The public API, by concept (each name is imported from its module on first use, so
``import aw`` stays cheap):

========================  ==================================================================
loops                     ``assemble_loop``, ``AWLoop`` (eq. 9), ``LureLoop`` (eq. 16 and
                          the UIO loop), ``Saturation``
solver settings           ``SolverOptions``
synthesis                 ``design`` (the one interface: the method a parameter),
                          ``nominal_design`` (14), ``robust_design`` (22),
                          ``best_small_gain``, ``Design``
analysis                  ``analyse``, ``sector_margin``, ``allowable_uncertainty``,
                          ``h2_bound``, ``small_gain_margin``, ``known_actuator``,
                          ``structured_margin``
actuators and weights     ``Channels``, ``read_channels``
frequency-domain twins    ``sector_margin_frequency``, ``allowable_uncertainty_frequency``
unknown input observer    ``design_uio``, ``extended_loop``
simulation                ``simulate`` (an ``AWLoop``), ``simulate_system`` (any parts)
engine test bench         ``Bench``, ``Study``
claims and the family     ``CLAIMS``, ``study_record``, ``sustained_oscillation``
========================  ==================================================================

Examples
--------
>>> import aw
>>> loop = aw.assemble_loop(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
...                         ([[0.0]], [[1.0]], [[2.0]], [[1.0]]), saturation=([-1], [1]))
>>> aw.nominal_design(loop).verified
True
"""

from __future__ import annotations

import importlib

_API = {
    "AWLoop": "aw.core.loop", "LureLoop": "aw.core.loop", "Saturation": "aw.core.loop",
    "assemble_loop": "aw.core.loop",
    "SolverOptions": "aw.core.lmi",
    "Design": "aw.core.synthesis", "nominal_design": "aw.core.synthesis",
    "design": "aw.designs",
    "robust_design": "aw.core.synthesis", "best_small_gain": "aw.core.synthesis",
    "analyse": "aw.core.analysis", "sector_margin": "aw.core.analysis",
    "allowable_uncertainty": "aw.core.analysis", "h2_bound": "aw.core.analysis",
    "small_gain_margin": "aw.core.analysis", "known_actuator": "aw.core.analysis",
    "structured_margin": "aw.core.structured",
    "Channels": "aw.core.channels", "read_channels": "aw.io",
    "CLAIMS": "aw.study.claims", "study_record": "aw.study.record",
    "sustained_oscillation": "aw.study.oscillation",
    "sector_margin_frequency": "aw.core.frequency",
    "allowable_uncertainty_frequency": "aw.core.frequency",
    "design_uio": "aw.core.uio", "extended_loop": "aw.core.uio",
    "simulate": "aw.sim", "simulate_system": "aw.sim",
    "Bench": "aw.bench", "Study": "aw.study",
}

__all__ = sorted(_API)


def __getattr__(name: str):
    if name in _API:
        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'aw' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
