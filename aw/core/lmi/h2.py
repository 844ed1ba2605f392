"""The H2 criterion of eqs. (12)–(13) on an ``LMIProblem``, stated once for every design and
analysis: the paper's form of the H2 LMIs of (14) and the equivalent controllability-Gramian
form, and the bound a Gramian certifies (book appendix, :ref:`app-h2`).
"""

from __future__ import annotations

from collections.abc import Callable
from types import SimpleNamespace

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from aw.core.lmi import conditions as lmis
from aw.core.lmi.problem import LMIProblem
from aw.core.loop import LureLoop
from aw.errors import AWInputError

__all__ = ["H2_FORMS", "H2_GRAMIAN_INEQUALITIES", "add_h2_bound", "add_h2_gramian",
           "check_h2_form", "h2_gramian_bound", "h2_gramian_residual",
           "h2_observability_factor"]

H2_FORMS = ("gramian", "paper")
#: the names of the inequalities ``add_h2_gramian`` registers
H2_GRAMIAN_INEQUALITIES = ("H2 controllability-Gramian LMI", "W > 0")


def check_h2_form(form: str) -> None:
    """Refuse an ``h2_form`` that is not one of ``H2_FORMS``.

    Parameters
    ----------
    form : str
        The form asked for.

    Raises
    ------
    AWInputError
        ``form`` is not one of ``H2_FORMS`` (one line naming them).
    """
    if form not in H2_FORMS:
        raise AWInputError(f"h2_form must be one of {', '.join(H2_FORMS)}, got {form!r}")


def add_h2_bound(prob: LMIProblem, lure_of: Callable[[SimpleNamespace], LureLoop],
                 Qc: np.ndarray, Rc: np.ndarray, form: str = "gramian",
                 ) -> tuple[Callable[[SimpleNamespace], object],
                            Callable[[SimpleNamespace], float]]:
    """Register the H2 bound of (14)/(22) on ``prob``; return ``(objective, gamma)``.

    ``form="paper"`` is the H2 part of (14) as printed (variables Y — the paper's "K" —, Z,
    γ_p; cones of size n + n_c, n + m and n). ``form="gramian"`` (default) is the equivalent
    controllability-Gramian form (variables W, γ_p²; one cone of size n + m; book appendix,
    :ref:`app-h2`): both bound ‖T_{zp,w1}‖₂ and, for fixed L, tend to it. The Gramian form is
    10–20 times faster with Clarabel on the 26-state bench and better conditioned.

    Parameters
    ----------
    prob : LMIProblem
        The problem to extend; it gains the variables Y, Z, ``gamma_p`` (paper) or W,
        ``gamma_p_squared`` (Gramian), which must not be declared already.
    lure_of : callable
        ``v -> LureLoop``, the loop for the problem's variables (L free or fixed); called
        once on ``prob.variables`` for the sizes.
    Qc, Rc : numpy.ndarray
        Validated weights of eq. (13): Qc square of the size of ``zp``, Rc m × m.
    form : str, optional
        ``"gramian"`` (default) or ``"paper"`` (``H2_FORMS``).

    Returns
    -------
    objective : callable
        ``v -> expression``: γ_p in the paper's form, γ_p² in the Gramian form (linear in
        the variables either way), for ``prob.minimise``.
    gamma : callable
        ``values -> float``, the certified γ_p at the solution: the paper's γ_p, or
        √trace(Qc Cz W Czᵀ Qcᵀ) evaluated in numpy at W (the bound itself, free of the
        solver's tolerance on the scalar constraint).

    Raises
    ------
    AWInputError
        ``form`` is not one of ``H2_FORMS``.
    """
    check_h2_form(form)
    lp0 = lure_of(prob.variables)  # sizes only
    if form == "paper":
        prob.symmetric("Y", lp0.n)
        prob.symmetric("Z", lp0.m)
        prob.scalar("gamma_p")
        prob.add("H2 Gramian LMI of (14)",
                 lambda v, o: lmis.h2_gramian_lmi(lure_of(v), v.Y, v.gamma_p, Qc, o.bmat))
        prob.add("H2 input LMI of (14)",
                 lambda v, o: lmis.h2_input_lmi(lure_of(v), v.Y, v.Z, Rc, o.bmat), ">0")
        # Y ≻ 0 follows from the first LMI (A Hurwitz): re-checked, not imposed
        prob.add("Y > 0", lambda v, o: v.Y, ">0", imposed=False)
        prob.add("gamma - trace(Z) > 0", lambda v, o: v.gamma_p - o.trace(v.Z), ">0",
                 scalar=True)
        return (lambda v: v.gamma_p), (lambda vals: float(vals.gamma_p))
    add_h2_gramian(prob, lure_of, Rc)
    prob.scalar("gamma_p_squared")
    prob.bound(lambda v, d: [lmis.h2_controllability_trace(lure_of(v), v.W, Qc, cp.trace)
                             <= v.gamma_p_squared])
    return (lambda v: v.gamma_p_squared), (lambda vals: h2_gramian_bound(lure_of(vals),
                                                                          vals.W, Qc))


def h2_gramian_bound(lp: LureLoop, W: np.ndarray, Qc: np.ndarray) -> float:
    """The H2 bound certified by a Gramian W of ``add_h2_gramian``:
    ``√trace(Qc Cz W Czᵀ Qcᵀ)``, in numpy (free of the solver's tolerance on the trace).

    Parameters
    ----------
    lp : LureLoop
        The loop, numeric (L fixed at the solution).
    W : numpy.ndarray
        The n × n Gramian bound, the solution's value of the variable ``W``.
    Qc : numpy.ndarray
        The output weight of eq. (13).

    Returns
    -------
    float
        The bound on ‖T_{zp,w1}‖₂ (a negative trace, rounding only, counts as 0).
    """
    tr = lmis.h2_controllability_trace(lp, W, Qc, np.trace)
    return float(np.sqrt(max(float(tr), 0.0)))


def add_h2_gramian(prob: LMIProblem, lure_of: Callable[[SimpleNamespace], LureLoop],
                   Rc: np.ndarray) -> None:
    """Register the Gramian W and its LMI (``h2_controllability_lmi``) on ``prob``: the part
    of the Gramian form of ``add_h2_bound`` that the certificate consists of (the bound is
    ``√trace(Qc Cz W Czᵀ Qcᵀ)``, evaluated at W).

    The LMI is imposed; ``W ≻ 0`` (implied by it, A Hurwitz) is only re-checked, against
    the rounding level.

    Parameters
    ----------
    prob : LMIProblem
        The problem to extend; it gains the symmetric n × n variable ``W``, which must not
        be declared already.
    lure_of : callable
        ``v -> LureLoop``, the loop for the problem's variables (L free or fixed); called
        once on ``prob.variables`` for the size n.
    Rc : numpy.ndarray
        The validated input weight of eq. (13), m × m.
    """
    prob.symmetric("W", lure_of(prob.variables).n)
    lmi, positive = H2_GRAMIAN_INEQUALITIES
    prob.add(lmi, lambda v, o: lmis.h2_controllability_lmi(lure_of(v), v.W, Rc, o.bmat))
    prob.add(positive, lambda v, o: v.W, ">0", imposed=False, strict=False)


def h2_observability_factor(lp: LureLoop, Qc: np.ndarray) -> np.ndarray:
    """F with ``FᵀF = Wo``, the observability Gramian of ``(A, Qc Cz)``: ``‖F B2 Rc‖_F²`` is the
    least bound² of the Gramian form for the loop's B2, the H2 part of (14) minimised over W
    alone.

    For fixed B2 the infimum over W of ``trace(Qc Cz W Czᵀ Qcᵀ)`` subject to
    ``h2_controllability_lmi`` is ``trace(Qc Cz Wc Czᵀ Qcᵀ)`` with Wc the controllability
    Gramian of ``(A, B2 Rc)``, which equals ``trace(Rcᵀ B2ᵀ Wo B2 Rc) = ‖F B2 Rc‖_F²`` (the
    two Gramians' duality). A and Cz do not depend on the gain, so F is computed once and
    ``F B2 Rc`` is affine in L: the objective of the frequency route of the designs
    (``aw.core.kyp``), whose bound is certified afterwards by a constructed W.

    Parameters
    ----------
    lp : LureLoop
        The loop (A and Cz numeric, A Hurwitz).
    Qc : numpy.ndarray
        The output weight of eq. (13).

    Returns
    -------
    numpy.ndarray
        F (n × n).
    """
    M = Qc @ lp.Cz
    Wo = sla.solve_continuous_lyapunov(np.asarray(lp.A, dtype=float).T, -(M.T @ M))
    lam, V = np.linalg.eigh(0.5 * (Wo + Wo.T))
    return np.sqrt(np.clip(lam, 0.0, None))[:, None] * V.T


def h2_gramian_residual(lp: LureLoop, Qc: np.ndarray, Rc: np.ndarray) -> np.ndarray:
    """``F B2 Rc`` of ``h2_observability_factor``: its squared Frobenius norm is the least
    bound² of the Gramian form for the loop's B2.

    Parameters
    ----------
    lp : LureLoop
        The loop with numeric matrices (A Hurwitz).
    Qc : numpy.ndarray
        The output weight of eq. (13).
    Rc : numpy.ndarray
        The input weight of eq. (13), m × r.

    Returns
    -------
    numpy.ndarray
        ``F B2 Rc`` (n × r).
    """
    return h2_observability_factor(lp, Qc) @ lp.B2 @ Rc
