"""Integral quadratic constraints for a general Lur'e system: the sector, Popov and
Zames–Falb multipliers of a slope-restricted nonlinearity, stability and the L2 gain by the
KYP lemma on ``aw.core.lmi.problem.LMIProblem``, and their frequency-domain twins.

* ``aw.iqc.lure``: the Lur'e system ``M = (A, B, C, D)`` with inputs [w; f] and outputs
  [v; z], ``w = φ(v)``, as the one Lur'e type ``aw.core.lure.LureLoop`` (LURE.json);
* ``aw.iqc.multipliers``: the multiplier classes and their validity conditions;
* ``aw.iqc.analysis``: ``iqc_analysis`` (one KYP LMI, re-checked in numpy and against the
  frequency twin);
* ``aw.iqc.frequency``: the frequency-domain twin of the KYP LMI at a fixed multiplier;
* ``aw.iqc.loops``: the Lur'e systems of the study (the AW loop's uncertainty and mismatch
  channels, the Kothare–Morari example of the public IQC toolbox);
* ``aw.iqc.design``: AW gains with an L2 objective (sector design, Zames–Falb alternation);
* ``aw.study.iqc``: the bench's multiplier study of chapter 8 (``data/multipliers.json``).

Book chapters 2 and 8; derivations in the appendix :ref:`app-iqc-classes`.
"""

from aw.iqc.analysis import IQCResult, iqc_analysis
from aw.iqc.lure import lure_system
from aw.iqc.multipliers import MULTIPLIERS, STRUCTURES, Multiplier

__all__ = ["MULTIPLIERS", "STRUCTURES", "IQCResult", "Multiplier", "iqc_analysis",
           "lure_system"]
