"""A certificate constructed from a Riccati equation instead of solved for: the KYP lemma's
other half.

The analysis LMIs of the package with one fixed parameter (the circle criterion (11) at a
fixed sector, (21) at a fixed γ) are affine in one symmetric X and have the *dual KYP*
shape::

    F(X) = [[A X + X Aᵀ + Q,  B + X Cᵀ],
            [Bᵀ + C X      ,  R       ]] ≺ 0,      R ≺ 0.                     (R.1)

(Q = 0 for the designs' LMIs; an analysis with a performance term has Q ⪰ 0.) By a Schur
complement on R, ``F(X) + εI ⪯ 0`` holds exactly when the Riccati inequality
``A X + X Aᵀ + Q − (X Cᵀ + B)(R + εI)⁻¹(C X + Bᵀ) + εI ⪯ 0`` does, and a solution of the
Riccati *equation* (``scipy.linalg.solve_continuous_are`` with a = Aᵀ, b = Cᵀ,
q = Q + εI, r = R + εI, s = B) gives ``F(X) ⪯ −εI`` — the strictness ε in every direction,
by construction. With A
Hurwitz, ``A X + X Aᵀ ⪯ −εI`` makes X ≻ 0. The equation has a stabilising solution for every
ε below the largest strictness any X attains (the feasible set of ``F(X) ⪯ −εI`` is convex
and shrinks with ε), so ε is searched on a logarithmic scale; the stabilising and the
anti-stabilising solutions are both feasible, and so is their mean, which is kept when it is
further inside.

Nothing here is taken on trust: the problem's own builder gives (A, B, C, R) (its constant
part and its action on unit matrices, confirmed on a random X), and the X found is re-checked
by ``LMIProblem``'s numpy checks exactly as a solver's X would be (``LMIProblem.construct``).
A failure proves nothing either way; the caller then solves the SDP. Cost: a few Hamiltonian
eigenvalue problems of size 2n, against an SDP in n(n + 1)/2 unknowns.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from aw.core.linalg import sym

__all__ = ["DualKYP", "dual_kyp_form", "riccati_solution"]


@dataclass(frozen=True)
class DualKYP:
    """The data of (R.1): ``F(X) = [[A X + X Aᵀ + Q, B + X Cᵀ], [*, R]]`` (``Q`` ``None``:
    zero)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    R: np.ndarray
    Q: np.ndarray | None = None

    def __call__(self, X: np.ndarray) -> np.ndarray:
        off = self.B + X @ self.C.T
        top = self.A @ X + X @ self.A.T
        return np.block([[top if self.Q is None else top + self.Q, off], [off.T, self.R]])


def dual_kyp_form(builder: Callable[[np.ndarray], np.ndarray], n: int,
                  seed: int = 0) -> DualKYP | None:
    """(A, B, C, R, Q) of an LMI ``builder(X)`` affine in the symmetric n × n X, or ``None``
    when it does not have the shape (R.1) (confirmed on a random symmetric X to 1e-10
    relative). Q is the (1, 1) block at X = 0, ``None`` when it is zero.

    ``A`` is read from the (1, 1) block at ``X = e_j e_jᵀ`` (column j of ``A X + X Aᵀ`` is
    ``a_j`` off the diagonal, ``2 a_jj`` on it), ``C`` from the (2, 1) block at X = I.

    Parameters
    ----------
    builder : callable
        ``X -> F(X)``, the LMI's matrix in numpy for a symmetric n × n X (its symmetric
        part at X = 0 gives B and R).
    n : int
        The size of X.
    seed : int, optional
        Seed of the random symmetric X the form is confirmed on (default 0).

    Returns
    -------
    DualKYP or None
        The data (A n × n, B n × k, C k × n, R k × k, Q n × n or ``None``) with
        ``F(X) = form(X)``; ``None`` when F has no block beyond X's, is not finite at 0, or
        does not match the form at the random X.

    Examples
    --------
    >>> F = lambda X: np.block([[-2.0 * X, 1.0 + X], [1.0 + X, -4.0 * np.eye(1)]])
    >>> form = dual_kyp_form(F, 1)
    >>> form.A, form.B, form.C, form.R
    (array([[-1.]]), array([[1.]]), array([[1.]]), array([[-4.]]))
    >>> dual_kyp_form(lambda X: np.block([[X @ X, X], [X, -np.eye(1)]]), 1) is None
    True
    """
    def F(X: np.ndarray) -> np.ndarray:  # the inequality is its symmetric part's
        return sym(np.asarray(builder(X), dtype=float))

    F0 = F(np.zeros((n, n)))
    if F0.shape[0] <= n or not np.all(np.isfinite(F0)):
        return None
    scale = max(1.0, float(np.abs(F0).max()))
    Q = F0[:n, :n] if np.abs(F0[:n, :n]).max() > 1e-14 * scale else None
    A = np.empty((n, n))
    for j in range(n):
        E = np.zeros((n, n))
        E[j, j] = 1.0
        D = F(E) - F0
        A[:, j] = D[:n, j]
        A[j, j] = 0.5 * D[j, j]
    C = (F(np.eye(n)) - F0)[n:, :n]
    form = DualKYP(A, F0[:n, n:], C, F0[n:, n:], Q)
    rng = np.random.default_rng(seed)
    X = sym(rng.standard_normal((n, n)))
    ref = F(X)
    if np.abs(ref - form(X)).max() > 1e-10 * max(1.0, float(np.abs(ref).max())):
        return None
    return form


def _stabilising(form: DualKYP, eps: float, sign: float) -> np.ndarray | None:
    """The stabilising (sign +1) or anti-stabilising (sign −1) solution of the Riccati
    equation of ``F(X) + εI ⪯ 0`` (the anti-stabilising one as −Y, Y stabilising for
    (−A, −B)), or ``None`` when scipy finds none."""
    n, k = form.A.shape[0], form.R.shape[0]
    r = form.R + eps * np.eye(k)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            q = eps * np.eye(n) if form.Q is None else form.Q + eps * np.eye(n)
            Y = sla.solve_continuous_are(sign * form.A.T, form.C.T, q, r, s=sign * form.B)
        except (np.linalg.LinAlgError, ValueError):
            return None
    if not np.all(np.isfinite(Y)):
        return None
    return sym(sign * Y)


def riccati_solution(form: DualKYP, accept: Callable[[np.ndarray], bool], floor: float,
                     steps: int = 6, descent: int = 4, minimal: bool = False,
                     ) -> np.ndarray | None:
    """An X the caller ``accept``s (its re-check), built from the Riccati equation of
    ``F(X) + εI ⪯ 0``, or ``None``.

    The largest ε with a solution is found by a logarithmic bisection (``steps``) between
    ``floor`` and half the margin of R (a solution counts when ``F(X) ⪯ −ε/2 I`` in numpy);
    from it ε descends by half decades (``descent`` levels, not below ``floor``), offering at
    each the mean of the stabilising and anti-stabilising solutions, then each of them.

    ``minimal``: the smallest X instead, for a figure that grows with X (the H2 bound
    ``trace(M X Mᵀ)``): the stabilising solution — the least X with ``F(X) ⪯ −εI`` — for ε
    rising from ``floor`` by half decades (``descent`` levels); the first accepted.

    Parameters
    ----------
    form : DualKYP
        The LMI's data (A Hurwitz, R ≺ 0 for a solution to exist).
    accept : callable
        ``X -> bool``, the caller's re-check of a candidate X (``LMIProblem``'s numpy
        checks); the first candidate accepted is returned.
    floor : float
        The least strictness ε tried, > 0 (``LMIProblem.construct``: twice the re-check
        margin).
    steps : int, optional
        Bisection steps of log ε between ``floor`` and half the margin of R (default 6).
    descent : int, optional
        How many half-decade levels of ε are offered (default 4).
    minimal : bool, optional
        The least X (stabilising solutions, ε rising) instead of one deep inside (default
        ``False``).

    Returns
    -------
    numpy.ndarray or None
        The symmetric n × n X that ``accept`` passed, or ``None``: R not ≺ 0 by more than
        ``2 floor``, no solution found, or none accepted (which proves nothing).

    Examples
    --------
    >>> F = lambda X: np.block([[-2.0 * X, 1.0 + X], [1.0 + X, -4.0 * np.eye(1)]])
    >>> form = dual_kyp_form(F, 1)
    >>> X = riccati_solution(form, lambda X: np.linalg.eigvalsh(form(X)).max() < -1e-3,
    ...                      floor=1e-8)
    >>> bool(np.linalg.eigvalsh(form(X)).max() < -1e-3)
    True
    """
    r_margin = -float(np.linalg.eigvalsh(sym(form.R)).max())
    if not (r_margin > 0 and floor > 0 and 0.5 * r_margin > floor):
        return None
    lo, hi = np.log10(floor), np.log10(0.5 * r_margin)
    if minimal:
        for level in range(descent):
            log_eps = lo + 0.5 * level
            if log_eps > hi:
                return None
            X = _stabilising(form, 10.0**log_eps, 1.0)
            if X is not None and accept(X):
                return X
        return None

    def solved(log_eps: float) -> np.ndarray | None:
        eps = 10.0**log_eps
        X = _stabilising(form, eps, 1.0)
        if X is None or np.linalg.eigvalsh(sym(form(X))).max() > -0.5 * eps:
            return None
        return X

    best, X_best = None, solved(hi)
    if X_best is not None:
        best = hi
    else:
        for _ in range(steps):
            mid = 0.5 * (lo + hi)
            X = solved(mid)
            if X is None:
                hi = mid
            else:
                lo, best, X_best = mid, mid, X
        if best is None:
            X_best = solved(lo)
            if X_best is None:
                return None
            best = lo
    log_eps = best
    for level in range(descent):
        if level:
            log_eps -= 0.5
            if log_eps < np.log10(floor):
                return None
            X_best = _stabilising(form, 10.0**log_eps, 1.0)
            if X_best is None:
                continue
        X_anti = _stabilising(form, 10.0**log_eps, -1.0)
        cands = [X_best] if X_anti is None else [0.5 * (X_best + X_anti), X_best, X_anti]
        for X in cands:
            if accept(X):
                return X
    return None
