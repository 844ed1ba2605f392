"""LMI machinery: solver settings (``SolverOptions``), one problem abstraction
(``LMIProblem``: register inequalities once; solve, numpy re-check, strictness escalation and
certificate in one place), the certificates, the paper's inequalities
(``aw.core.lmi.conditions``), and certificates constructed without a solver from the Riccati
equation of the KYP lemma (``aw.core.lmi.riccati``, ``LMIProblem.construct``)."""

from aw.core.lmi.certificate import Certificate, LMICheck
from aw.core.lmi.options import DEFAULT_STRICTNESS, SOLVERS, SolverOptions
from aw.core.lmi.problem import LMIProblem, Solution

__all__ = ["DEFAULT_STRICTNESS", "SOLVERS", "Certificate", "LMICheck", "LMIProblem",
           "Solution", "SolverOptions"]
