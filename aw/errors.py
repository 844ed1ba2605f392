"""Exceptions of the package: one clear message naming the problem.

``AWInputError`` (a ``ValueError``) is raised for bad input: unstable plants, wrong shapes,
non-finite data, malformed files. ``LMIInfeasibleError`` is raised when a semidefinite
program is infeasible, when the solver fails, or when the numpy re-check of the returned
certificate does not pass. The command line maps the first to exit code 2 and the second
to exit code 1.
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


class CertificateError(LMIInfeasibleError):
    """The solver reported success but the numpy re-check of its certificate failed."""
