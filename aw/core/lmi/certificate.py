"""The numpy re-check of an LMI solution: one ``LMICheck`` per inequality, bundled in a
``Certificate``.

Every LMI ``F(x) ≺ 0`` is imposed as ``F(x) ⪯ −δ I``; after the solve each block is rebuilt in
numpy from the returned variables and its extreme eigenvalue is compared with the
verification margin ``max(δ / 10, 100 · n · eps · ‖F‖₂)`` (strictly inside the cone, and far
above the rounding error of the eigenvalue computation; book appendix,
:ref:`app-balancing`). ``verified`` is true only when every check passed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from aw.core.linalg import sym
from aw.errors import CertificateError

__all__ = ["Certificate", "LMICheck", "check_matrix", "check_scalar"]


@dataclass(frozen=True)
class LMICheck:
    """One re-checked constraint.

    ``value`` is the largest eigenvalue of F for ``F ≺ 0`` (sense ``"<0"``), the smallest
    eigenvalue for ``F ≻ 0`` (sense ``">0"``), or the scalar for a scalar inequality; the check
    passes when ``value < −margin`` (``"<0"``) or ``value > margin`` (``">0"``).
    """

    name: str
    sense: str
    value: float
    margin: float

    @property
    def passed(self) -> bool:
        """Whether the check passed.

        Returns
        -------
        bool
            ``value`` is finite and beyond its margin: ``value < −margin`` for ``"<0"``,
            ``value > margin`` for ``">0"``.
        """
        if not np.isfinite(self.value):
            return False
        ok = self.value < -self.margin if self.sense == "<0" else self.value > self.margin
        return bool(ok)

    @property
    def slack(self) -> float:
        """How far inside its margin the check is (negative when it failed).

        Returns
        -------
        float
            ``−value − margin`` for ``"<0"``, ``value − margin`` for ``">0"``; ``nan`` for a
            non-finite value.
        """
        return (-self.value - self.margin) if self.sense == "<0" else (self.value - self.margin)

    def as_dict(self) -> dict:
        """The check, JSON-ready.

        Returns
        -------
        dict
            ``name``, ``sense``, ``value``, ``margin`` (floats) and ``passed`` (bool).
        """
        return {"name": self.name, "sense": self.sense, "value": float(self.value),
                "margin": float(self.margin), "passed": bool(self.passed)}


@dataclass(frozen=True)
class Certificate:
    """The numpy re-check of an LMI solution (problem name, solver status, checks)."""

    problem: str
    solver: str
    status: str
    solve_time: float
    strictness: float
    checks: tuple[LMICheck, ...] = field(default_factory=tuple)

    @property
    def verified(self) -> bool:
        """Whether every check passed.

        Returns
        -------
        bool
            ``True`` only when there is at least one check and every one passed.
        """
        return bool(self.checks) and all(c.passed for c in self.checks)

    @property
    def worst(self) -> LMICheck:
        """The check with the least slack (relative to its margin).

        Returns
        -------
        LMICheck
            The check of least ``slack`` (the first of equals); a check of non-finite
            value (slack ``nan``, a failed check) counts as the worst; a ``ValueError`` when
            there are no checks.
        """
        return min(self.checks, key=lambda c: -math.inf if math.isnan(c.slack) else c.slack)

    def as_dict(self) -> dict:
        """The certificate, JSON-ready.

        Returns
        -------
        dict
            ``problem``, ``solver``, ``status``, ``solve_time_s`` (seconds),
            ``strictness`` (δ), ``verified`` and ``checks`` (one ``LMICheck.as_dict`` each).
        """
        return {"problem": self.problem, "solver": self.solver, "status": self.status,
                "solve_time_s": self.solve_time, "strictness": self.strictness,
                "verified": self.verified, "checks": [c.as_dict() for c in self.checks]}

    def require(self) -> Certificate:
        """Return self if verified, else raise ``CertificateError`` naming the failed LMIs.

        Returns
        -------
        Certificate
            ``self``, verified.

        Raises
        ------
        CertificateError
            A check failed (or there are none): the message names the problem, the
            solver's status and each failed LMI with its value and the margin it needed.
        """
        if not self.verified:
            bad = [c for c in self.checks if not c.passed]
            desc = "; ".join(f"{c.name}: {c.value:.3g} (needs {'<' if c.sense == '<0' else '>'}"
                             f" {'-' if c.sense == '<0' else ''}{c.margin:.1g})" for c in bad)
            raise CertificateError(
                f"{self.problem}: solver {self.solver} returned status '{self.status}' but the "
                f"numpy re-check of the certificate failed: {desc}")
        return self


def _margin(F: np.ndarray, strictness: float) -> float:
    norm = np.linalg.norm(F, 2) if F.size else 0.0
    return max(strictness / 10.0, 100.0 * F.shape[0] * np.finfo(float).eps * norm)


def check_matrix(name: str, F: np.ndarray, sense: str, strictness: float) -> LMICheck:
    """Re-check ``F ≺ 0`` (``sense="<0"``: largest eigenvalue of the symmetric part) or
    ``F ≻ 0`` (``">0"``: smallest eigenvalue) against the margin for ``strictness``.

    Parameters
    ----------
    name : str
        The inequality's name, for the certificate and messages.
    F : numpy.ndarray
        The k × k block, evaluated in numpy; its symmetric part is checked.
    sense : str
        ``"<0"`` for ``F ≺ 0``, ``">0"`` for ``F ≻ 0``.
    strictness : float
        The strictness δ the inequality was imposed with (0: against the rounding level
        only); the margin is ``max(δ / 10, 100 · k · eps · ‖F‖₂)``.

    Returns
    -------
    LMICheck
        The extreme eigenvalue and its margin; a failed check (value ``nan``, margin
        ``δ / 10``) when ``F`` has a non-finite entry.

    Examples
    --------
    >>> c = check_matrix("-I < 0", -np.eye(2), "<0", 1e-6)
    >>> c.value, c.margin, c.passed
    (-1.0, 1e-07, True)
    >>> check_matrix("-I > 0", -np.eye(2), ">0", 1e-6).passed
    False
    """
    F = sym(np.asarray(F, dtype=float))
    if not np.all(np.isfinite(F)):  # a failed check, not an exception
        return LMICheck(name, sense, float("nan"), strictness / 10.0)
    eigs = np.linalg.eigvalsh(F)
    value = float(eigs.max() if sense == "<0" else eigs.min())
    return LMICheck(name, sense, value, _margin(F, strictness))


def check_scalar(name: str, value: float, sense: str, strictness: float) -> LMICheck:
    """Re-check a scalar inequality ``value > 0`` (or ``< 0``), margin ``strictness / 10``.

    Parameters
    ----------
    name : str
        The inequality's name, for the certificate and messages.
    value : float
        The scalar, evaluated in numpy.
    sense : str
        ``">0"`` for ``value > 0``, ``"<0"`` for ``value < 0``.
    strictness : float
        The strictness δ the inequality was imposed with (0: checked against 0 only).

    Returns
    -------
    LMICheck
        The value and the margin ``δ / 10``.
    """
    return LMICheck(name, sense, float(value), strictness / 10.0)
