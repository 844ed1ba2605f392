"""LMI machinery: solver settings (``SolverOptions``), one problem abstraction
(``LMIProblem``: register inequalities once; solve, numpy re-check, strictness escalation and
certificate in one place), the certificates, and the paper's inequalities
(``aw.lmi.conditions``)."""

from aw.lmi.certificate import Certificate, LMICheck
from aw.lmi.options import DEFAULT_STRICTNESS, SOLVERS, SolverOptions
from aw.lmi.problem import LMIProblem, Solution

__all__ = ["DEFAULT_STRICTNESS", "SOLVERS", "Certificate", "LMICheck", "LMIProblem",
           "Solution", "SolverOptions"]
