"""The multiplier classes of a slope-restricted nonlinearity ``w = φ(v)`` and their IQCs.

With ``p = k v − w`` and ``q = w`` every class is an IQC ``∫ q̂* M(jω) p̂ dω ≥ 0`` (Popov adds a
term in v̇); each is stated once here — its variables, its quadratic form in the signals of
the KYP lemma, the constraints that make it valid, and its frequency response M(jω) for the
twin (book appendix, :ref:`app-iqc-classes`):

* ``sector`` (k = sector bound): ``M = diag(t)``, ``t ≥ 0`` — the circle criterion with a
  diagonal weight (the paper's multiplier (18) with a free weight per channel);
* ``popov`` (time-invariant φ, no feedthrough w → v): ``diag(t)`` on p plus
  ``diag(λ) jω`` on ``(w, v)``, ``λ ≥ 0``;
* ``zames-falb`` (slope in [0, k_s], k = k_s): ``M(jω) = M0 − H0 − Σ_a [C_a H_a(jω) +
  D_a H_a(jω)*]``, ``H_a(s) = a / (s + a)`` (impulse response ``a e^{−at}``, L1 norm 1), so
  the L1 norm of the dynamic part of entry (i, j) is ``Σ_a |C_a,ij| + |D_a,ij|`` exactly:
  ``C_a`` is the causal, ``D_a`` the anticausal part. Validity: ``M0 = diag(m0)`` dominates
  the L1 norms of each row (``structure="diagonal"``: one channel at a time; ``"full"``:
  off-diagonal entries ``H0``, ``C_a``, ``D_a`` too, rows and columns — doubly hyperdominant —
  valid for a repeated φ only); ``C_a, D_a, H0 ≥ 0`` unless φ is odd. No poles: the static
  member of the class.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import cvxpy as cp
import numpy as np

from aw.core.lmi.problem import LMIProblem
from aw.core.lure import LureLoop
from aw.errors import AWInputError

__all__ = ["MULTIPLIERS", "STRUCTURES", "Multiplier"]

MULTIPLIERS = ("sector", "popov", "zames-falb")
STRUCTURES = ("diagonal", "full")


@dataclass(frozen=True)
class Multiplier:
    """One multiplier class (module docstring).

    Parameters
    ----------
    kind : str
        ``"sector"``, ``"popov"`` or ``"zames-falb"`` (``MULTIPLIERS``).
    poles : tuple of float, default ()
        The distinct poles a > 0 of the first-order basis ``a / (s + a)`` of a Zames–Falb
        multiplier (empty: its static member).
    structure : str, default "diagonal"
        ``"diagonal"`` (one multiplier per channel) or ``"full"`` (Zames–Falb only, for a
        repeated φ).

    Raises
    ------
    AWInputError
        An unknown kind or structure, poles that are not distinct positive finite numbers,
        poles or ``"full"`` with a class other than Zames–Falb.

    Examples
    --------
    >>> Multiplier("zames-falb", (0.3,)).n_filter_states(2)
    4
    """

    kind: str
    poles: tuple[float, ...] = ()
    structure: str = "diagonal"

    def __post_init__(self) -> None:
        if self.kind not in MULTIPLIERS:
            raise AWInputError(f"multiplier must be one of {', '.join(MULTIPLIERS)}, got "
                               f"{self.kind!r}")
        if self.structure not in STRUCTURES:
            raise AWInputError(f"structure must be one of {', '.join(STRUCTURES)}, got "
                               f"{self.structure!r}")
        try:
            poles = tuple(float(a) for a in self.poles)
        except (TypeError, ValueError):
            raise AWInputError(f"poles must be numbers, got {self.poles!r}") from None
        if poles and self.kind != "zames-falb":
            raise AWInputError("poles are for the zames-falb multiplier only")
        if self.structure == "full" and self.kind != "zames-falb":
            raise AWInputError("structure 'full' is for the zames-falb multiplier only")
        if any(not np.isfinite(a) or a <= 0 for a in poles):
            raise AWInputError(f"every pole must be a positive finite number, got {poles}")
        if len(set(poles)) != len(poles):
            raise AWInputError(f"poles must be distinct, got {poles}")
        object.__setattr__(self, "poles", poles)

    # ------------------------------------------------------------------ validity
    def check(self, sys: LureLoop, performance: bool) -> None:
        """Raise ``AWInputError`` when the class is not valid for ``sys`` (module docstring):
        Popov needs no feedthrough w → v (and, with performance, none f → v: the IQC holds
        in v̇); Zames–Falb needs a slope bound; ``full`` needs a repeated φ.

        Parameters
        ----------
        sys : LureLoop
            The Lur'e system to analyse.
        performance : bool
            The analysis bounds the L2 gain f → z (Popov then also needs ``Dvf = 0``).

        Raises
        ------
        AWInputError
            The class is not valid for ``sys``.
        """
        if self.kind == "popov":
            if np.any(sys.D22):
                raise AWInputError("the Popov multiplier needs no feedthrough from w to v "
                                   "(D[:n_w, :n_w] = 0)")
            if performance and np.any(sys.D21):
                raise AWInputError("the Popov multiplier with an L2 objective needs no "
                                   "feedthrough from f to v (its IQC is in dv/dt)")
        if self.kind == "zames-falb" and sys.slope is None:
            raise AWInputError("the Zames–Falb multiplier needs a slope bound (\"slope\")")
        if self.structure == "full" and not sys.repeated:
            raise AWInputError("structure 'full' is valid only for a repeated nonlinearity "
                               "(\"repeated\": true)")

    def k(self, sys: LureLoop) -> float:
        """The bound in ``p = k v − w``: the slope bound for Zames–Falb, else the sector.

        Parameters
        ----------
        sys : LureLoop
            The Lur'e system (its ``slope`` or ``k``).

        Returns
        -------
        float
            ``sys.slope`` for Zames–Falb, else ``sys.k`` = min(sector, slope).
        """
        return float(sys.slope) if self.kind == "zames-falb" else sys.k

    def n_filter_states(self, n_w: int) -> int:
        """States of the factor Ψ: ``H_a p`` and ``H_a q`` per pole.

        Parameters
        ----------
        n_w : int
            Number of nonlinearity channels.

        Returns
        -------
        int
            ``2 n_w · len(poles)`` (0 for the static classes).
        """
        return 2 * n_w * len(self.poles)

    def filter(self, n_w: int) -> tuple[np.ndarray, np.ndarray]:
        """``(Aψ, Bψ)`` with ``ξ̇ = Aψ ξ + Bψ [p; q]``, ``ξ = [H_a p; H_a q]`` per pole.

        Parameters
        ----------
        n_w : int
            Number of nonlinearity channels.

        Returns
        -------
        Apsi : numpy.ndarray
            (n_ψ, n_ψ) block diagonal, ``−a I`` (2 n_w × 2 n_w) per pole a;
            ``n_ψ = n_filter_states(n_w)`` (0 × 0 without poles).
        Bpsi : numpy.ndarray
            (n_ψ, 2 n_w), ``a I`` per pole.
        """
        nr = 2 * n_w
        A = np.zeros((nr * len(self.poles),) * 2)
        B = np.zeros((nr * len(self.poles), nr))
        for i, a in enumerate(self.poles):
            sl = slice(i * nr, (i + 1) * nr)
            A[sl, sl] = -a * np.eye(nr)
            B[sl] = a * np.eye(nr)
        return A, B

    # ------------------------------------------------------------------ variables
    def _coef(self, name: str, n_w: int, prob: LMIProblem) -> None:
        if self.structure == "full":
            prob.matrix(name, (n_w, n_w))
        else:
            prob.vector(name, n_w)

    def _names(self) -> list[str]:
        out = ["H0"] if self.structure == "full" else []
        for i in range(len(self.poles)):
            out += [f"C{i}", f"D{i}"]
        return out

    def declare(self, prob: LMIProblem, sys: LureLoop) -> None:
        """Declare the multiplier's variables in ``prob`` and its validity constraints.

        Sector: ``t`` (n_w,) ≥ 0; Popov: ``t`` and ``lam`` (n_w,) ≥ 0; Zames–Falb: ``m0``
        (n_w,), ``H0`` (``"full"``) and ``C{i}``, ``D{i}`` per pole (vectors, or n_w × n_w
        matrices for ``"full"``) with their auxiliary absolute values ``abs_*``.

        Parameters
        ----------
        prob : LMIProblem
            The problem to add to (modified in place).
        sys : LureLoop
            The Lur'e system (its n_w, and ``odd`` for the sign constraints).
        """
        n_w = sys.m
        if self.kind in ("sector", "popov"):
            prob.vector("t", n_w)
            prob.bound(lambda v, d: [v.t >= 0])
            if self.kind == "popov":
                prob.vector("lam", n_w)
                prob.bound(lambda v, d: [v.lam >= 0])
            return
        prob.vector("m0", n_w)
        names = self._names()
        for name in names:
            self._coef(name, n_w, prob)
            self._coef(f"abs_{name}", n_w, prob)
        full = self.structure == "full"

        def constraints(v: SimpleNamespace, d: float) -> list:
            out = []
            total = 0
            for name in names:
                c, a = getattr(v, name), getattr(v, f"abs_{name}")
                if sys.odd:
                    out += [c <= a, -a <= c]
                else:
                    out += [c >= 0, a == c]
                total = total + a
            if full:
                out.append(cp.diag(v.H0) == 0)
            if not names:
                return out + [v.m0 >= 0]
            if full:
                out += [cp.sum(total, axis=1) <= v.m0, cp.sum(total, axis=0) <= v.m0]
            else:
                out.append(total <= v.m0)
            return out

        prob.bound(constraints)

    # ------------------------------------------------------------------ the IQC
    def _mat(self, value: Any, ops: SimpleNamespace) -> Any:
        return value if self.structure == "full" else ops.diag(value)

    def quadratic_form(self, v: SimpleNamespace, ops: SimpleNamespace,
                       maps: SimpleNamespace) -> Any:
        """The IQC as ``ηᵀ F η`` (F not symmetrised) in the KYP signal η: ``maps`` holds the
        numeric selectors ``Lp``, ``Lq`` (p, q from η), ``LHp[i]``, ``LHq[i]`` (the filter
        states H_a p, H_a q of pole i) and ``Lvdot`` (v̇ from η, Popov).

        Parameters
        ----------
        v : types.SimpleNamespace
            The multiplier's variables: cvxpy variables while the problem is built, their
            values for the numpy re-check.
        ops : types.SimpleNamespace
            The operations matching ``v`` (``CVXPY_OPS`` or ``NUMPY_OPS`` of
            ``aw.core.lmi.problem``).
        maps : types.SimpleNamespace
            The selectors of ``aw.iqc.analysis.kyp_maps``.

        Returns
        -------
        Any
            F, (dim η, dim η): a cvxpy expression or a numpy array, as ``ops``.
        """
        Lp, Lq = maps.Lp, maps.Lq
        if self.kind in ("sector", "popov"):
            F = Lq.T @ ops.diag(v.t) @ Lp
            if self.kind == "popov":
                F = F + Lq.T @ ops.diag(v.lam) @ maps.Lvdot
            return F
        F = Lq.T @ ops.diag(v.m0) @ Lp
        if self.structure == "full":
            F = F - Lq.T @ v.H0 @ Lp
        for i in range(len(self.poles)):
            C, D = self._mat(getattr(v, f"C{i}"), ops), self._mat(getattr(v, f"D{i}"), ops)
            F = F - Lq.T @ C @ maps.LHp[i] - maps.LHq[i].T @ D @ Lp
        return F

    def validity(self, values: SimpleNamespace, sys: LureLoop) -> float:
        """The numpy re-check of the class's constraints at the solver's values: the least
        slack (≥ 0 when valid), relative to the multiplier's size. Uses the true absolute
        values, so the L1 bound is checked exactly, not through the auxiliary variables.

        Parameters
        ----------
        values : types.SimpleNamespace
            The solver's values of the multiplier's variables.
        sys : LureLoop
            The Lur'e system (its n_w and ``odd``).

        Returns
        -------
        float
            The least slack divided by ``max(1, largest |t|, |λ| or |m0|)``; ≥ 0 when valid.
        """
        if self.kind in ("sector", "popov"):
            vals = [values.t] + ([values.lam] if self.kind == "popov" else [])
            scale = max(1.0, *(float(np.max(np.abs(x))) for x in vals))
            return float(min(np.min(x) for x in vals)) / scale
        m0 = np.asarray(values.m0, dtype=float)
        scale = max(1.0, float(np.max(np.abs(m0))))
        slack = []
        total = np.zeros((sys.m, sys.m))
        for name in self._names():
            c = np.asarray(getattr(values, name), dtype=float)
            c = c if self.structure == "full" else np.diag(c)
            if not sys.odd:
                slack.append(float(c.min()))
            total = total + np.abs(c)
        if self.structure == "full":
            slack.append(float(np.max(np.abs(np.diag(values.H0)))) * -1.0)
            slack += list(m0 - total.sum(axis=1)) + list(m0 - total.sum(axis=0))
        else:
            slack += list(m0 - np.diag(total))
        slack.append(float(m0.min()))
        return float(min(slack)) / scale

    def response(self, values: SimpleNamespace, omegas: np.ndarray,
                 n_w: int) -> np.ndarray:
        """M(jω) on p (array (len ω, n_w, n_w)); the Popov term is ``popov_gain``.

        Parameters
        ----------
        values : types.SimpleNamespace
            The multiplier's values.
        omegas : numpy.ndarray
            Frequencies in rad/s (a scalar is one frequency).
        n_w : int
            Number of nonlinearity channels.

        Returns
        -------
        numpy.ndarray
            Complex, (len ω, n_w, n_w).
        """
        omegas = np.atleast_1d(np.asarray(omegas, dtype=float))
        if self.kind in ("sector", "popov"):
            return np.broadcast_to(np.diag(values.t).astype(complex),
                                   (omegas.size, n_w, n_w)).copy()
        M0 = np.diag(values.m0)
        if self.structure == "full":
            M0 = M0 - values.H0
        out = np.broadcast_to(M0.astype(complex), (omegas.size, n_w, n_w)).copy()
        for i, a in enumerate(self.poles):
            C = getattr(values, f"C{i}")
            D = getattr(values, f"D{i}")
            C = C if self.structure == "full" else np.diag(C)
            D = D if self.structure == "full" else np.diag(D)
            h = a / (1j * omegas + a)
            out -= h[:, None, None] * C + np.conj(h)[:, None, None] * D
        return out

    def popov_gain(self, values: SimpleNamespace, n_w: int) -> np.ndarray:
        """diag(λ) of the Popov term (zero for the other classes).

        Parameters
        ----------
        values : types.SimpleNamespace
            The multiplier's values (``lam`` for Popov; unused otherwise).
        n_w : int
            Number of nonlinearity channels.

        Returns
        -------
        numpy.ndarray
            (n_w, n_w) diagonal.
        """
        if self.kind != "popov":
            return np.zeros((n_w, n_w))
        return np.diag(values.lam)

    def describe(self, values: SimpleNamespace | None = None) -> dict[str, Any]:
        """The class and, given the solver's values, its parameters (JSON-ready).

        Parameters
        ----------
        values : types.SimpleNamespace or None, default None
            The solver's values of the multiplier's variables (``None``: the class only).

        Returns
        -------
        dict of str to Any
            ``"class"``, ``"structure"``, ``"poles"`` and, with ``values``, the variables as
            nested lists: ``"t"`` (and ``"lam"`` for Popov), or ``"m0"``, ``"H0"``
            (``"full"``), ``"C0"``, ``"D0"``, ….

        Examples
        --------
        >>> Multiplier("popov").describe()
        {'class': 'popov', 'structure': 'diagonal', 'poles': []}
        """
        out: dict[str, Any] = {"class": self.kind, "structure": self.structure,
                               "poles": list(self.poles)}
        if values is None:
            return out
        names = (["t", "lam"] if self.kind == "popov" else ["t"]) \
            if self.kind != "zames-falb" else ["m0", *self._names()]
        for name in names:
            out[name] = np.asarray(getattr(values, name), dtype=float).tolist()
        return out
