"""Synthesis of the static anti-windup gain L: the nominal design (14) and the robust design (22).

Both problems are jointly linear in the decision variables (X, L, Y, Z, γ) — the paper's
"K" of (14) is called ``Y`` here to keep it apart from the sector matrix K_κ. They are solved
with Clarabel (default) or SCS through cvxpy, and every LMI is re-checked in numpy at the
returned variables (``aw.lmi``). A design whose certificate does not verify raises
``LMIInfeasibleError``: a solver's "optimal" is not a proof.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike

from aw import conditions
from aw.errors import AWInputError
from aw.lmi import (
    DEFAULT_STRICTNESS,
    Certificate,
    certify,
    check_negative,
    check_positive,
    check_scalar,
    solve,
    sym,
    value,
    with_escalating_strictness,
)
from aw.system import LoopData, weight_matrix

__all__ = ["Design", "nominal_design", "robust_design"]


@dataclass(frozen=True)
class Design:
    """An anti-windup gain with what its LMIs certified.

    Attributes
    ----------
    L : (n_c, m) AW gain of eq. (2).
    h2_bound : γ of (14) (or γ_p of (22)): certified upper bound of ‖T_{zp,w1}‖₂ (eq. 13).
    gamma_certified : for the robust design, γ = 1/√γ_Δ of eq. (22): ‖Δ̃_act‖∞ < γ is
        certified by this design's own X; ``None`` for the nominal design.
    method : ``"nominal (14)"`` or ``"robust (22)"``.
    Qc, Rc : the weights used.
    alpha : (α1, α2) of (22), or ``None``.
    certificate : numpy re-check of every LMI at the returned variables.
    """

    L: np.ndarray
    h2_bound: float
    gamma_certified: float | None
    method: str
    Qc: np.ndarray
    Rc: np.ndarray
    alpha: tuple[float, float] | None
    certificate: Certificate

    @property
    def verified(self) -> bool:
        return self.certificate.verified


def _h2_variables(loop: LoopData):
    n, m = loop.n, loop.m
    Y = cp.Variable((n, n), symmetric=True, name="Y")
    Z = cp.Variable((m, m), symmetric=True, name="Z")
    gamma = cp.Variable(name="gamma_p")
    return Y, Z, gamma


def _h2_constraints(loop, Y, Z, gamma, L, Qc, Rc, delta):
    n = loop.n
    F2 = conditions.h2_gramian_lmi(loop, Y, gamma, Qc, cp.bmat)
    F3 = conditions.h2_input_lmi(loop, Y, L, Z, Rc, cp.bmat)
    return [
        sym(F2) << -delta * np.eye(F2.shape[0]),
        sym(F3) >> delta * np.eye(F3.shape[0]),
        Y >> delta * np.eye(n),
        cp.trace(Z) <= gamma - delta,
    ]


def _h2_checks(loop, Yv, Zv, gv, Lv, Qc, Rc, delta):
    return [
        check_negative("H2 Gramian LMI of (14)", conditions.h2_gramian_lmi(
            loop, Yv, gv, Qc, np.block), delta),
        check_positive("H2 input LMI of (14)", conditions.h2_input_lmi(
            loop, Yv, Lv, Zv, Rc, np.block), delta),
        check_positive("Y > 0", Yv, delta),
        check_scalar("gamma - trace(Z) > 0", gv - np.trace(Zv), delta),
    ]


def _prepare(loop: LoopData, Qc: ArrayLike | None, Rc: ArrayLike | None, solver: str,
             strictness: float | None):
    Qc_m = weight_matrix(Qc, loop.n_controller, "Qc")
    Rc_m = weight_matrix(Rc, loop.m, "Rc")
    solver = solver.lower()
    delta = DEFAULT_STRICTNESS.get(solver, 1e-6) if strictness is None else float(strictness)
    if not delta > 0:
        raise AWInputError(f"strictness must be positive, got {strictness}")
    return Qc_m, Rc_m, solver, delta


def nominal_design(loop: LoopData, Qc: ArrayLike | None = None, Rc: ArrayLike | None = None, *,
                   solver: str = "clarabel", strictness: float | None = None) -> Design:
    """The AW gain of eq. (14): minimise γ subject to::

        [[X Aᵀ + A X, B(L) + X Cᵀ K], [*, −2I]] ≺ 0,   X ≻ 0          (circle criterion, 11)
        [[A Y + Y Aᵀ, Y Cp_cᵀ Qcᵀ], [*, −γ I]] ≺ 0,
        [[Y, −B(L) Rc], [*, Z]] ≻ 0,   trace Z < γ,  Y ≻ 0            (H2 bound, 12–13)

    with ``B(L) = Bw + BL L``. Then the unsaturated-minus-saturated controller-state
    mismatch satisfies ‖T_{zp,w1}‖₂ < γ (NOTES §2) and the loop with the saturation is
    globally asymptotically stable (sector [0, K]).

    Raises ``LMIInfeasibleError`` when (14) is infeasible or its certificate fails.
    """
    Qc_m, Rc_m, solver, delta = _prepare(loop, Qc, Rc, solver, strictness)
    work = loop.balanced.loop  # same LMIs, better-conditioned coordinates
    return with_escalating_strictness(
        lambda d: _nominal_attempt(work, Qc_m, Rc_m, solver, d), delta)


def _nominal_attempt(loop: LoopData, Qc_m: np.ndarray, Rc_m: np.ndarray, solver: str,
                     delta: float) -> Design:
    n, m, nc = loop.n, loop.m, loop.n_controller
    X = cp.Variable((n, n), symmetric=True, name="X")
    L = cp.Variable((nc, m), name="L")
    Y, Z, gamma = _h2_variables(loop)
    F1 = conditions.circle_lmi(loop, X, L, cp.bmat)
    cons = [sym(F1) << -delta * np.eye(n + m), X >> delta * np.eye(n)]
    cons += _h2_constraints(loop, Y, Z, gamma, L, Qc_m, Rc_m, delta)
    status, elapsed = solve("nominal AW design (14)", cp.Minimize(gamma), cons, solver)
    Xv, Lv, Yv, Zv, gv = (value(v) for v in (X, L, Y, Z, gamma))
    gv = float(gv)
    checks = [check_negative("circle LMI of (14)", conditions.circle_lmi(loop, Xv, Lv, np.block),
                             delta),
              check_positive("X > 0", Xv, delta)]
    checks += _h2_checks(loop, Yv, Zv, gv, Lv, Qc_m, Rc_m, delta)
    cert = certify("nominal AW design (14)", solver, status, elapsed, delta, checks).require()
    return Design(L=Lv, h2_bound=gv, gamma_certified=None, method="nominal (14)", Qc=Qc_m,
                  Rc=Rc_m, alpha=None, certificate=cert)


def robust_design(loop: LoopData, Qc: ArrayLike | None = None, Rc: ArrayLike | None = None, *,
                  alpha: tuple[float, float] = (1.0, 1.0), solver: str = "clarabel",
                  strictness: float | None = None) -> Design:
    """The robust AW gain of eq. (22): minimise ``α1 γ_Δ + α2 γ_p`` subject to::

        [[X Aᵀ + A X, −B, B + X Cᵀ K, X Cᵀ], [*, −I, K, 0], [*, *, −2I, 0],
         [*, *, *, −γ_Δ I]] ≺ 0,   X ≻ 0                      (multiplier 20 in 21)
        the H2 LMIs of (14) with γ_p in place of γ.

    The returned design certifies stability for every ``Δ_act = I + Δ̃`` (eq. 15) with
    ‖Δ̃‖∞ < γ = 1/√γ_Δ (eq. 19) together with the saturation; α1/α2 trades robustness
    against the H2 bound γ_p.
    """
    Qc_m, Rc_m, solver, delta = _prepare(loop, Qc, Rc, solver, strictness)
    try:
        a1, a2 = (float(a) for a in alpha)
    except (TypeError, ValueError):
        raise AWInputError(f"alpha must be two numbers (α1, α2), got {alpha!r}") from None
    if not (a1 >= 0 and a2 >= 0 and a1 + a2 > 0 and np.isfinite(a1 + a2)):
        raise AWInputError(f"alpha must be finite, non-negative and not both zero, got {alpha!r}")
    work = loop.balanced.loop  # same LMIs, better-conditioned coordinates
    return with_escalating_strictness(
        lambda d: _robust_attempt(work, Qc_m, Rc_m, (a1, a2), solver, d), delta)


def _robust_attempt(loop: LoopData, Qc_m: np.ndarray, Rc_m: np.ndarray,
                    alpha: tuple[float, float], solver: str, delta: float) -> Design:
    a1, a2 = alpha
    n, m, nc = loop.n, loop.m, loop.n_controller
    X = cp.Variable((n, n), symmetric=True, name="X")
    L = cp.Variable((nc, m), name="L")
    g_delta = cp.Variable(name="gamma_Delta")
    Y, Z, gamma = _h2_variables(loop)
    F1 = conditions.robust_lmi(loop, X, L, g_delta, cp.bmat)
    cons = [sym(F1) << -delta * np.eye(n + 3 * m), X >> delta * np.eye(n),
            g_delta >= delta]
    cons += _h2_constraints(loop, Y, Z, gamma, L, Qc_m, Rc_m, delta)
    status, elapsed = solve("robust AW design (22)", cp.Minimize(a1 * g_delta + a2 * gamma),
                            cons, solver)
    Xv, Lv, Yv, Zv, gv, gdv = (value(v) for v in (X, L, Y, Z, gamma, g_delta))
    gv, gdv = float(gv), float(gdv)
    checks = [check_negative("robust LMI of (22)", conditions.robust_lmi(
                  loop, Xv, Lv, gdv, np.block), delta),
              check_positive("X > 0", Xv, delta),
              check_scalar("gamma_Delta > 0", gdv, delta)]
    checks += _h2_checks(loop, Yv, Zv, gv, Lv, Qc_m, Rc_m, delta)
    cert = certify("robust AW design (22)", solver, status, elapsed, delta, checks).require()
    return Design(L=Lv, h2_bound=gv, gamma_certified=1.0 / np.sqrt(gdv), method="robust (22)",
                  Qc=Qc_m, Rc=Rc_m, alpha=(a1, a2), certificate=cert)
