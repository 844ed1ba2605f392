"""Exceptions of the package: one clear message naming the problem.

``AWInputError`` (a ``ValueError``) is raised for bad input: unstable plants, wrong shapes,
non-finite data, malformed files. ``LMIInfeasibleError`` is raised when nothing was certified
by a semidefinite program. Of its two subclasses, ``InfeasibleStatusError`` is raised when
the solver's status said "infeasible" (not a proof: ``InfeasibleStatusError.certify``
computes and re-checks a certificate of infeasibility on demand, ``aw.core.lmi.farkas``), and
``NumericalTroubleError`` when the solver could not decide (it failed or panicked, reported an
inaccurate status, or returned variables whose numpy re-check does not pass:
``CertificateError``). The command line maps ``AWInputError`` to exit code 2,
``NumericalTroubleError`` to 3, an ``InfeasibleStatusError`` to 1 only when its certificate
re-checks (else 3), and any other ``LMIInfeasibleError`` to 1; a caller that only asks "was
it certified?" catches ``LMIInfeasibleError`` (a solver's failure is not a proof of
infeasibility, but neither is it a certificate) and pays nothing for the certificate.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

E_ = TypeVar("E_", bound=BaseException)


class AWInputError(ValueError):
    """Bad input: the message names the offending quantity."""


class UnstablePlantError(AWInputError):
    """The plant is not Hurwitz (the paper's standing assumption, Section II)."""


class DimensionError(AWInputError):
    """Matrix shapes do not fit together."""


class NonFiniteError(AWInputError):
    """A matrix or signal contains NaN or infinite entries."""


class LMIInfeasibleError(RuntimeError):
    """Nothing certified: an LMI problem is infeasible (or the solver says so), the solver
    failed, or its certificate did not verify."""


class InfeasibleStatusError(LMIInfeasibleError):
    """The solver reported the problem infeasible (status ``'infeasible'``; also
    ``'unbounded'``, which the package's bounded objectives make a solver's confusion): not a
    proof. ``certify()`` computes a Farkas certificate for the problem's
    imposed inequalities and re-checks it in numpy (``aw.core.lmi.farkas``), once, on demand — a
    caller that catches ``LMIInfeasibleError`` as "not certified" pays nothing.

    Parameters
    ----------
    message : the error's one line.
    problem, solver, status : the problem's name, the solver and its status.
    certify : ``() -> InfeasibilityCertificate``, called by the first ``certify()``.

    Attributes
    ----------
    note : a clause on what to try (e.g. ``aw.core.loop.stiffness_note``), or "".
    certify_error : why the certificate could not be computed (an exception while computing
        it: no certificate then), or "".
    """

    def __init__(self, message: str = "", *, problem: str = "", solver: str = "",
                 status: str = "",
                 certify: Callable[[], Any] | None = None) -> None:
        super().__init__(message)
        self.problem = problem
        self.solver = solver
        self.status = status
        self.note = ""
        self.certify_error = ""
        self._certify = certify
        self._attempt: Any = None
        self._tried = False

    def certify(self) -> Any:
        """The certificate of infeasibility if it re-checks in numpy, else ``None`` (computed
        at the first call; ``attempt`` then holds the re-check either way)."""
        if not self._tried:
            self._tried = True
            try:
                with warnings.catch_warnings(), np.errstate(all="ignore"):
                    warnings.simplefilter("ignore")  # nothing of the computation on stderr
                    self._attempt = None if self._certify is None else self._certify()
            except (KeyboardInterrupt, SystemExit):
                raise
            except Exception as exc:  # noqa: BLE001 — no certificate, and why
                self.certify_error = f"{type(exc).__name__}: {exc}".splitlines()[0]
        a = self._attempt
        return a if a is not None and a.accepted else None

    def explain(self) -> str:
        """One line: the infeasibility proved, with the certificate's numbers, or what the
        re-check found instead (the certificate is computed at the first call)."""
        problem = self.problem or str(self)
        cert = self.certify()
        if cert is not None:
            return f"{problem}: infeasible: {cert.describe()}"
        said = (f"{problem}: the solver reports infeasible (solver {self.solver}, status "
                f"'{self.status}')" if self.problem else problem)
        a = self._attempt
        if a is not None and a.point_verified and not a.bounds:
            return (f"{said} but its LMIs are feasible: they hold strictly at the point of "
                    f"the margin problem, re-checked in numpy (largest eigenvalue "
                    f"{a.point_eigenvalue:.2g}); the solver failed on the problem with its "
                    "objective")
        why = a.reason if a is not None else (self.certify_error or "nothing to certify with")
        return (f"{said} but no certificate of infeasibility re-checks ({why}), not a proof: "
                "the loop may be feasible beyond the solver's precision")

    @property
    def attempt(self) -> Any:
        """The re-checked candidate of the last ``certify()`` (accepted or not), or ``None``
        (not tried yet, or nothing to certify with)."""
        return self._attempt

    def __reduce__(self) -> tuple:
        # pickled without the closure (it holds the problem): certify() then gives what was
        # computed before, or None
        state = dict(self.__dict__)
        state["_certify"] = None
        return type(self), self.args, state

    def __copy__(self) -> InfeasibleStatusError:
        return reworded(self, str(self))


def reworded(exc: E_, message: str) -> E_:
    """A copy of ``exc`` with the one-line ``message`` and every attribute of ``exc`` (an
    ``InfeasibleStatusError`` keeps its ``certify``); ``type(exc)(message)`` would lose
    them."""
    new = type(exc).__new__(type(exc))
    new.__dict__.update(exc.__dict__)
    new.args = (message,)
    return new


class NotCertifiedError(LMIInfeasibleError):
    """An analysis whose answer is "not certified" — a verdict, not a failure and not a
    proof of infeasibility: the ``iqc`` command's exit 1 (stability or the bound not
    proved). The design commands never raise it: there exit 1 needs a Farkas certificate."""


class NumericalTroubleError(LMIInfeasibleError):
    """The solver could not decide: it failed, its status was inaccurate, or its solution did
    not pass the numpy re-check. Not a proof of infeasibility."""


class SimulationDivergedError(RuntimeError):
    """A simulated trajectory left every finite bound (the loop is not stable for it)."""


class CertificateError(NumericalTroubleError):
    """The solver reported success but the numpy re-check of its certificate failed."""
