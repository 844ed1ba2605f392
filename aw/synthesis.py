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
    Certificate,
    certify,
    check_negative,
    check_positive,
    check_scalar,
    solve,
    strictness_for,
    sym,
    value,
    with_escalating_strictness,
)
from aw.system import LoopData, weight_matrix

__all__ = ["Design", "H2Part", "best_small_gain", "nominal_design", "robust_design"]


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


H2_FORMS = ("gramian", "paper")


@dataclass
class H2Part:
    """The H2 bound of (14)/(22) as cvxpy variables and constraints, and its numpy re-check.

    ``form="paper"`` is the H2 part of (14) as printed (variables Y — the paper's "K" —, Z,
    γ; cones of size n + n_c, n + m and n). ``form="gramian"`` (default) is the equivalent
    controllability-Gramian form of ``aw.conditions.h2_controllability_lmi`` (variables W,
    t = γ²; one cone of size n + m): both bound ‖T_{zp,w1}‖₂ and, for fixed L, tend to it.
    The Gramian form is 10–20 times faster with Clarabel on the 26-state bench and its
    variable is better conditioned (W ≈ the controllability Gramian, while the paper's Y ≈
    γ W_o⁻¹). ``objective`` is γ in the paper's form and γ² in the Gramian form (linear in
    the variables either way); ``gamma()`` returns γ.
    """

    loop: LoopData
    L: object
    Qc: np.ndarray
    Rc: np.ndarray
    delta: float
    form: str = "gramian"

    def __post_init__(self) -> None:
        if self.form not in H2_FORMS:
            raise AWInputError(f"h2_form must be one of {', '.join(H2_FORMS)}, got "
                               f"{self.form!r}")
        n, m = self.loop.n, self.loop.m
        if self.form == "paper":
            self.Y = cp.Variable((n, n), symmetric=True, name="Y")
            self.Z = cp.Variable((m, m), symmetric=True, name="Z")
            self.g = cp.Variable(name="gamma_p")
            self.objective = self.g
        else:
            self.W = cp.Variable((n, n), symmetric=True, name="W")
            self.t = cp.Variable(name="gamma_p_squared")
            self.objective = self.t

    def constraints(self) -> list:
        lp, d = self.loop, self.delta
        if self.form == "paper":
            F2 = conditions.h2_gramian_lmi(lp, self.Y, self.g, self.Qc, cp.bmat)
            F3 = conditions.h2_input_lmi(lp, self.Y, self.L, self.Z, self.Rc, cp.bmat)
            # Y ≻ 0 follows from the first LMI (A Hurwitz) and is re-checked, not imposed
            return [sym(F2) << -d * np.eye(F2.shape[0]), sym(F3) >> d * np.eye(F3.shape[0]),
                    cp.trace(self.Z) <= self.g - d]
        F = conditions.h2_controllability_lmi(lp, self.W, self.L, self.Rc, cp.bmat)
        return [sym(F) << -d * np.eye(F.shape[0]),
                conditions.h2_controllability_trace(lp, self.W, self.Qc) <= self.t]

    def gamma(self) -> float:
        """The certified γ: the paper's γ, or √trace(Qc Cp_c W Cp_cᵀ Qcᵀ) evaluated in numpy
        at the returned W (the LMI makes W exceed the Gramian, so this is the bound itself,
        free of the solver's tolerance on the scalar constraint)."""
        if self.form == "paper":
            return float(value(self.g))
        tr = conditions.h2_controllability_trace(self.loop, value(self.W), self.Qc)
        return float(np.sqrt(max(float(tr), 0.0)))

    def checks(self, Lv: np.ndarray) -> list:
        lp, d = self.loop, self.delta
        if self.form == "paper":
            Yv, Zv, gv = value(self.Y), value(self.Z), float(value(self.g))
            return [
                check_negative("H2 Gramian LMI of (14)", conditions.h2_gramian_lmi(
                    lp, Yv, gv, self.Qc, np.block), d),
                check_positive("H2 input LMI of (14)", conditions.h2_input_lmi(
                    lp, Yv, Lv, Zv, self.Rc, np.block), d),
                check_positive("Y > 0", Yv, d),
                check_scalar("gamma - trace(Z) > 0", gv - np.trace(Zv), d),
            ]
        Wv = value(self.W)
        return [
            check_negative("H2 controllability-Gramian LMI", conditions.h2_controllability_lmi(
                lp, Wv, Lv, self.Rc, np.block), d),
            check_positive("W > 0", Wv, 0.0),
        ]


def _prepare(loop: LoopData, Qc: ArrayLike | None, Rc: ArrayLike | None, solver: str,
             strictness: float | None):
    Qc_m = weight_matrix(Qc, loop.n_controller, "Qc")
    Rc_m = weight_matrix(Rc, loop.m, "Rc")
    solver = solver.lower()
    return Qc_m, Rc_m, solver, strictness_for(solver, strictness)


def nominal_design(loop: LoopData, Qc: ArrayLike | None = None, Rc: ArrayLike | None = None, *,
                   solver: str = "clarabel", strictness: float | None = None,
                   h2_form: str = "gramian") -> Design:
    """The AW gain of eq. (14): minimise γ subject to::

        [[X Aᵀ + A X, B(L) + X Cᵀ K], [*, −2I]] ≺ 0,   X ≻ 0          (circle criterion, 11)
        [[A Y + Y Aᵀ, Y Cp_cᵀ Qcᵀ], [*, −γ I]] ≺ 0,
        [[Y, −B(L) Rc], [*, Z]] ≻ 0,   trace Z < γ,  Y ≻ 0            (H2 bound, 12–13)

    with ``B(L) = Bw + BL L``. Then the unsaturated-minus-saturated controller-state
    mismatch satisfies ‖T_{zp,w1}‖₂ < γ (NOTES §2) and the loop with the saturation is
    globally asymptotically stable (sector [0, K]).

    ``h2_form="paper"`` imposes the H2 LMIs exactly as printed; the default ``"gramian"``
    imposes the equivalent controllability-Gramian form (``H2Part``), much faster.

    Raises ``LMIInfeasibleError`` when (14) is infeasible or its certificate fails.
    """
    Qc_m, Rc_m, solver, delta = _prepare(loop, Qc, Rc, solver, strictness)
    work = loop.balanced.loop  # same LMIs, better-conditioned coordinates
    return with_escalating_strictness(
        lambda d: _nominal_attempt(work, Qc_m, Rc_m, solver, d, h2_form), delta)


def _nominal_attempt(loop: LoopData, Qc_m: np.ndarray, Rc_m: np.ndarray, solver: str,
                     delta: float, h2_form: str) -> Design:
    n, m, nc = loop.n, loop.m, loop.n_controller
    X = cp.Variable((n, n), symmetric=True, name="X")
    L = cp.Variable((nc, m), name="L")
    h2 = H2Part(loop, L, Qc_m, Rc_m, delta, h2_form)
    F1 = conditions.circle_lmi(loop, X, L, cp.bmat)
    # X ≻ 0 follows from the circle LMI (A Hurwitz): re-checked, not imposed
    cons = [sym(F1) << -delta * np.eye(n + m)] + h2.constraints()
    status, elapsed = solve("nominal AW design (14)", cp.Minimize(h2.objective), cons, solver)
    Xv, Lv = value(X), value(L)
    checks = [check_negative("circle LMI of (14)", conditions.circle_lmi(loop, Xv, Lv, np.block),
                             delta),
              check_positive("X > 0", Xv, 0.0)]
    checks += h2.checks(Lv)
    cert = certify("nominal AW design (14)", solver, status, elapsed, delta, checks).require()
    return Design(L=Lv, h2_bound=h2.gamma(), gamma_certified=None, method="nominal (14)",
                  Qc=Qc_m, Rc=Rc_m, alpha=None, certificate=cert)


def robust_design(loop: LoopData, Qc: ArrayLike | None = None, Rc: ArrayLike | None = None, *,
                  alpha: tuple[float, float] = (1.0, 1.0), solver: str = "clarabel",
                  strictness: float | None = None, h2_form: str = "gramian") -> Design:
    """The robust AW gain of eq. (22): minimise ``α1 γ_Δ + α2 γ_p`` subject to::

        [[X Aᵀ + A X, −B, B + X Cᵀ K, X Cᵀ], [*, −I, K, 0], [*, *, −2I, 0],
         [*, *, *, −γ_Δ I]] ≺ 0,   X ≻ 0                      (multiplier 20 in 21)
        the H2 LMIs of (14) with γ_p in place of γ.

    The returned design certifies stability for every ``Δ_act = I + Δ̃`` (eq. 15) with
    ‖Δ̃‖∞ < γ = 1/√γ_Δ (eq. 19) together with the saturation; α1/α2 trades robustness
    against the H2 bound γ_p. With ``h2_form="gramian"`` (default, see ``H2Part``) the
    performance term is γ_p² (the form is linear in γ_p², not γ_p): the same Pareto front
    of (γ_Δ, γ_p), traced by different α; ``h2_form="paper"`` uses γ_p as printed.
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
        lambda d: _robust_attempt(work, Qc_m, Rc_m, (a1, a2), solver, d, h2_form), delta)


def _robust_attempt(loop: LoopData, Qc_m: np.ndarray, Rc_m: np.ndarray,
                    alpha: tuple[float, float], solver: str, delta: float,
                    h2_form: str) -> Design:
    a1, a2 = alpha
    n, m, nc = loop.n, loop.m, loop.n_controller
    X = cp.Variable((n, n), symmetric=True, name="X")
    L = cp.Variable((nc, m), name="L")
    g_delta = cp.Variable(name="gamma_Delta")
    h2 = H2Part(loop, L, Qc_m, Rc_m, delta, h2_form)
    F1 = conditions.robust_lmi(loop, X, L, g_delta, cp.bmat)
    cons = [sym(F1) << -delta * np.eye(n + 3 * m), g_delta >= delta] + h2.constraints()
    status, elapsed = solve("robust AW design (22)",
                            cp.Minimize(a1 * g_delta + a2 * h2.objective), cons, solver)
    Xv, Lv, gdv = value(X), value(L), float(value(g_delta))
    checks = [check_negative("robust LMI of (22)", conditions.robust_lmi(
                  loop, Xv, Lv, gdv, np.block), delta),
              check_positive("X > 0", Xv, 0.0),
              check_scalar("gamma_Delta > 0", gdv, delta)]
    checks += h2.checks(Lv)
    cert = certify("robust AW design (22)", solver, status, elapsed, delta, checks).require()
    gv = h2.gamma()
    return Design(L=Lv, h2_bound=gv, gamma_certified=1.0 / np.sqrt(gdv), method="robust (22)",
                  Qc=Qc_m, Rc=Rc_m, alpha=(a1, a2), certificate=cert)


def best_small_gain(loop: LoopData, *, solver: str = "clarabel",
                    strictness: float | None = None) -> tuple[float, np.ndarray, Certificate]:
    """The largest small-gain margin any static AW gain achieves: minimise γ_Δ over (X, L)
    subject to ``aw.conditions.small_gain_lmi`` (the bounded-real part of (22)).

    Returns ``(γ, L, certificate)``. Since that LMI is a principal submatrix of (22), no
    robust design (22), whatever α, certifies a γ above the supremum this SDP computes. When
    the supremum is attained the returned γ equals ``aw.analysis.small_gain_margin`` of the
    returned L; when it is approached only as ‖L‖ → ∞ the returned γ is a lower bound (the
    strictness margin caps it), which the caller can see from that comparison.
    """
    solver = solver.lower()
    delta = strictness_for(solver, strictness)
    work = loop.balanced.loop

    def attempt(d: float) -> tuple[float, np.ndarray, Certificate]:
        n, m, nc = work.n, work.m, work.n_controller
        X = cp.Variable((n, n), symmetric=True, name="X")
        L = cp.Variable((nc, m), name="L")
        g_delta = cp.Variable(name="gamma_Delta")
        F = conditions.small_gain_lmi(work, X, L, g_delta, cp.bmat)
        status, elapsed = solve("small-gain part of (22)", cp.Minimize(g_delta),
                                [sym(F) << -d * np.eye(n + 2 * m), g_delta >= d], solver)
        Xv, Lv, gdv = value(X), value(L), float(value(g_delta))
        checks = [check_negative("small-gain LMI (rows 1, 2, 4 of 22)",
                                 conditions.small_gain_lmi(work, Xv, Lv, gdv, np.block), d),
                  check_positive("X > 0", Xv, 0.0), check_scalar("gamma_Delta > 0", gdv, d)]
        cert = certify("small-gain part of (22)", solver, status, elapsed, d, checks).require()
        return float(1.0 / np.sqrt(gdv)), Lv, cert

    return with_escalating_strictness(attempt, delta)
