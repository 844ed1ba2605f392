"""Exceptions of the package: one clear message naming the problem.

``AWInputError`` (a ``ValueError``) is raised for bad input: unstable plants, wrong shapes,
non-finite data, malformed files. ``LMIInfeasibleError`` is raised when a semidefinite
program is infeasible; its subclass ``NumericalTroubleError`` when the solver could not decide
(it failed or panicked, reported an inaccurate status, or returned variables whose numpy
re-check does not pass: ``CertificateError``). The command line maps ``AWInputError`` to exit
code 2, ``NumericalTroubleError`` to 3 and any other ``LMIInfeasibleError`` to 1; a caller
that only asks "was it certified?" catches ``LMIInfeasibleError`` (a solver's failure is not
a proof of infeasibility, but neither is it a certificate).
"""

from __future__ import annotations


class AWInputError(ValueError):
    """Bad input: the message names the offending quantity."""


class UnstablePlantError(AWInputError):
    """The plant is not Hurwitz (the paper's standing assumption, Section II)."""


class DimensionError(AWInputError):
    """Matrix shapes do not fit together."""


class NonFiniteError(AWInputError):
    """A matrix or signal contains NaN or infinite entries."""


class LMIInfeasibleError(RuntimeError):
    """An LMI problem is infeasible, the solver failed, or its certificate did not verify."""


class NumericalTroubleError(LMIInfeasibleError):
    """The solver could not decide: it failed, its status was inaccurate, or its solution did
    not pass the numpy re-check. Not a proof of infeasibility."""


class SimulationDivergedError(RuntimeError):
    """A simulated trajectory left every finite bound (the loop is not stable for it)."""


class CertificateError(NumericalTroubleError):
    """The solver reported success but the numpy re-check of its certificate failed."""
