"""Synthesis of the static anti-windup gain L: the nominal design (14), the robust design (22)
(either with a direct feedthrough L̃ designed jointly, ``feedthrough=``), the best
small-gain margin any static gain reaches and the H2 floor of any static gain.

Each problem is jointly linear in its decision variables (X, L, and the H2 variables) — the
paper's "K" of (14) is called ``Y`` here to keep it apart from the sector matrix K_κ. Each is
stated once as an ``aw.core.lmi.LMIProblem`` on the Lur'e loop ``AWLoop.lure(L)`` with L a cvxpy
variable, in the loop's balanced coordinates, and solved and re-checked there; a design whose
certificate does not verify raises ``LMIInfeasibleError``: a solver's "optimal" is not a proof.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, TypeVar

import control
import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike

from aw.core.analysis import h2_bound
from aw.core.kyp import choose_route, solve_design
from aw.core.linalg import unit_scale
from aw.core.lmi import Certificate, LMIProblem, SolverOptions
from aw.core.lmi import conditions as lmis
from aw.core.lmi.h2 import add_h2_bound
from aw.core.lmi.problem import Solution
from aw.core.loop import AWLoop, BalancedLoop, LureLoop, mismatch_system, solve_on
from aw.core.scaling import time_scaled_system
from aw.core.wellposed import WellPosedness, well_posedness
from aw.errors import (
    AWInputError,
    LMIInfeasibleError,
    NumericalTroubleError,
)

__all__ = ["FEEDTHROUGH_STRUCTURES", "Design", "best_small_gain", "h2_floor", "h2_scaling",
           "in_time_scales", "nominal_design", "robust_design"]

@dataclass(frozen=True)
class Design:
    """An anti-windup gain with what its LMIs certified.

    Attributes
    ----------
    L : (n_c, m) AW gain of eq. (2).
    h2_bound : γ of (14) (or γ_p of (22)): certified upper bound of ‖T_{zp,w1}‖₂ (eq. 13);
        ``None`` for a design by another criterion (the L2 design, ``l2_bound``).
    gamma_certified : for the robust design, γ = 1/√γ_Δ of eq. (22): ‖Δ̃_act‖∞ < γ is
        certified by this design's own X; ``None`` for the nominal design.
    method : ``"nominal (14)"``, ``"robust (22)"`` (``" with L̃"`` with a feedthrough), or
        ``"L2 (sector)"`` (``aw.iqc.design.l2_design``).
    Qc, Rc : the weights used (``None`` where the method has none: Rc of the L2 design, both
        for the regional and the small-gain designs).
    alpha : (α1, α2) of (22), or ``None``.
    certificate : numpy re-check of every LMI at the returned variables.
    h2_certificate : the certificate of ``h2_bound`` when it is not the design's own: for a
        design by the frequency route (``solve_by``), whose solution has no Gramian, and for
        an SDP design whose own H2 bound exceeded ``h2norm`` (by 1e-5 in the Gramian form,
        1e-3 otherwise: the optimum is flat and the solver stops with a slack W), the
        certificate of the bound of the H2 LMIs with L fixed (``aw.core.analysis.h2_bound``:
        constructed, or re-solved); ``None`` when the design's own bound is reported.
    L_tilde : the direct feedthrough L̃ (m × m) designed with L (``feedthrough=`` of the
        designs; the paper's conjecture, Section VII.D), ``None`` without.
    feedthrough : the structure imposed on L̃ (``FEEDTHROUGH_STRUCTURES``), ``None`` without.
    well_posedness : of the algebraic loop ``uc + L̃ dz(uc) = ū`` at the returned L̃.
    l2_bound : the certified L2 bound of the mismatch channel (the L2 design), else ``None``.
    region : the certified region of attraction (``aw.core.regional.Region``) of the
        regional design, else ``None``.
    compensator : the dynamic AW compensator (``aw.core.compensator.Compensator``) of a
        dynamic design (``L`` is then zero and ``l2_bound`` the L2 gain u_lin → y_unc − y),
        else ``None``: the compensator of a static design is ``Compensator.static(L)``.
    deviation : the independent analysis (``aw.iqc.dynamic.deviation_gain``) of a dynamic
        design's compensator, and ``deviation_agrees`` whether its gain is within the
        design's bound (``aw.iqc.dynamic.GAIN_RTOL``).

    Every synthesis method returns this type (``aw.designs.design`` is the one interface).
    """

    L: np.ndarray
    h2_bound: float | None
    gamma_certified: float | None
    method: str
    Qc: np.ndarray | None
    Rc: np.ndarray | None
    alpha: tuple[float, float] | None
    certificate: Certificate
    h2_certificate: Certificate | None = None
    L_tilde: np.ndarray | None = None
    feedthrough: str | None = None
    well_posedness: WellPosedness | None = None
    l2_bound: float | None = None
    region: Any = None
    compensator: Any = None
    deviation: Any = None
    deviation_agrees: bool = True

    @property
    def verified(self) -> bool:
        """Whether the design's certificate, and its H2 certificate if any, passed the
        re-check (with a feedthrough, whether its algebraic loop is well posed; for a dynamic
        design, whether the independent analysis of its compensator passed and agrees).

        Returns
        -------
        bool
        """
        return bool(self.certificate.verified
                    and (self.h2_certificate is None or self.h2_certificate.verified)
                    and (self.well_posedness is None or self.well_posedness.well_posed)
                    and (self.deviation is None or (self.deviation.verified
                                                    and self.deviation_agrees)))


def _gain_problem(name: str, bal: BalancedLoop, extra_states: int = 0,
                  ) -> tuple[LMIProblem, AWLoop, float]:
    """A problem with the variables X (over the loop's states and ``extra_states`` appended
    ones) and L on the balanced loop in its own unit of time (``BalancedLoop.scaled``: same
    LMIs, better conditioned data; the gain L is unchanged by both changes, an H2 bound of
    this loop is √ω times too small). The variable ``L`` is the gain over
    ``BalancedLoop.gain_scale`` (the third value): ``L = gain_scale · v.L``."""
    work = bal.scaled
    prob = LMIProblem(name)
    prob.symmetric("X", work.n + extra_states)
    prob.matrix("L", (work.n_controller, work.m))
    return prob, work, bal.gain_scale


#: the structures of L̃ a design may impose: free, diagonal, zero diagonal, L̃ = 0
FEEDTHROUGH_STRUCTURES = ("full", "diagonal", "offdiagonal", "zero")


def _feedthrough_mask(structure: str | None, m: int) -> np.ndarray | None:
    """The 0/1 pattern of the free entries of L̃ (``None``: no L̃ variable)."""
    if structure is None:
        return None
    if structure not in FEEDTHROUGH_STRUCTURES:
        raise AWInputError(f"feedthrough must be one of {', '.join(FEEDTHROUGH_STRUCTURES)}, "
                           f"got {structure!r}")
    return {"full": np.ones((m, m)), "diagonal": np.eye(m),
            "offdiagonal": 1.0 - np.eye(m), "zero": None}[structure]


def _with_feedthrough(prob: LMIProblem, work: AWLoop, mask: np.ndarray | None,
                      ) -> Callable[[SimpleNamespace], Any]:
    """Declare the variable L̃ (its masked entries unused) and return ``v -> L̃`` (``None``
    without a mask: the loop of the paper)."""
    if mask is None:
        return lambda v: None
    prob.matrix("L_tilde", (work.m, work.m))

    def L_tilde_of(v: SimpleNamespace):
        Lt = v.L_tilde
        return cp.multiply(mask, Lt) if hasattr(Lt, "curvature") else mask * Lt

    return L_tilde_of


def _well_posed_gain(structure: str | None, L_tilde, m: int, what: str,
                     ) -> tuple[np.ndarray | None, WellPosedness | None]:
    """The designed L̃ (zeros for ``"zero"``) and its well-posedness; an ill-posed L̃ raises
    (the circle LMI's (2, 2) block implies well-posedness: never trusted blindly)."""
    if structure is None:
        return None, None
    Lt = np.zeros((m, m)) if L_tilde is None else np.asarray(L_tilde, dtype=float)
    wp = well_posedness(Lt)
    if not wp.well_posed:
        raise LMIInfeasibleError(f"{what}: the returned L̃ is not well posed (smallest "
                                 f"principal minor of I + L̃ {wp.min_minor:.3g})")
    return Lt, wp


T_ = TypeVar("T_")

#: the units of time a design tries when the solver fails in the loop's own unit
#: (``BalancedLoop.omega``), after the unit the loop was given in, as factors of the own
#: unit: the conditioning of an SDP depends on the unit, the problem does not
TIME_SCALE_RETRIES = (0.5, 2.0, 0.25, 4.0)


def in_time_scales(loop: AWLoop, attempt: Callable[[BalancedLoop], T_]) -> T_:
    """``attempt(loop.balanced)``, in the loop's own unit of time; when the solver fails
    (``NumericalTroubleError``, a re-check failing at every strictness included), the same
    problem in the unit the loop was given in, then in the neighbouring units of
    ``TIME_SCALE_RETRIES`` (every result is re-checked as usual, whatever the unit). The
    first failure is raised when every unit fails.

    A status "infeasible" (``InfeasibleStatusError``) is not retried, though it is no proof:
    the problem is the same in every unit, a retry would multiply by six the cost of every
    genuinely infeasible design (the studies and the D–L iteration meet them and only ask
    "certified?"), and on the 14-decade loop that prompted the Farkas certificates every unit
    reports "infeasible" alike. Whether it is proved is decided where it matters, by the
    error's own ``certify()`` (the command line's exit 1 or 3).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    attempt : callable
        ``attempt(bal) -> result``: states and solves the problem on a ``BalancedLoop``
        (``bal.scaled`` is the loop in the time τ = ω t, ``bal.omega`` that ω).

    Returns
    -------
    object
        What the first successful ``attempt`` returned.

    Raises
    ------
    NumericalTroubleError
        The first one, when every unit of time fails.
    InfeasibleStatusError
        As soon as an attempt reports the problem infeasible (not retried).
    """
    omega = loop.balanced.omega
    units = [omega, 1.0] + [omega * f for f in TIME_SCALE_RETRIES]
    first: NumericalTroubleError | None = None
    for k, w in enumerate(units):
        if w in units[:k]:
            continue
        try:
            return attempt(loop.balanced if k == 0 else loop.balanced_in(w))
        except NumericalTroubleError as exc:
            first = exc if first is None else first
    assert first is not None
    raise first


def nominal_design(loop: AWLoop, Qc: ArrayLike | None = None, Rc: ArrayLike | None = None, *,
                   options: SolverOptions | None = None, h2_form: str = "gramian",
                   feedthrough: str | None = None, solve_by: str = "auto") -> Design:
    """The AW gain of eq. (14): minimise γ subject to::

        [[X Aᵀ + A X, B(L) + X Cᵀ K], [*, −2I]] ≺ 0,   X ≻ 0          (circle criterion, 11)
        [[A Y + Y Aᵀ, Y Cp_cᵀ Qcᵀ], [*, −γ I]] ≺ 0,
        [[Y, −B(L) Rc], [*, Z]] ≻ 0,   trace Z < γ,  Y ≻ 0            (H2 bound, 12–13)

    with ``B(L) = Bw + BL L``. Then the unsaturated-minus-saturated controller-state
    mismatch satisfies ‖T_{zp,w1}‖₂ < γ (book appendix, :ref:`app-h2`) and the loop with the
    saturation is globally asymptotically stable (sector [0, K]).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    Qc, Rc : array_like, optional
        Weights of eq. (13), n_c × n_c and m × m (``None``: identity; a vector: its
        diagonal).
    options : aw.core.lmi.SolverOptions, optional
        Solver settings (default ``SolverOptions()``).
    h2_form : str, optional
        ``"gramian"`` (default, equivalent and much faster) or ``"paper"`` (the H2 LMIs
        exactly as printed), see ``add_h2_bound``.
    feedthrough : str, optional
        Design a direct feedthrough L̃ jointly with L (the paper's conjecture, Section
        VII.D), with the structure ``"full"``, ``"diagonal"``, ``"offdiagonal"`` (zero
        diagonal) or ``"zero"`` (L̃ = 0, the problem without L̃); ``None`` (default): none.
        L̃ enters B2, D21, D22 and the uncertainty channel's D11, D12 affinely
        (``AWLoop.lure``), so the LMIs stay linear (book appendix, :ref:`app-ft-lmis`).
    solve_by : str, optional
        ``"frequency"``: X eliminated by the KYP lemma and the gain found by cutting planes
        in frequency (``aw.core.kyp``), X and the Gramian constructed and every LMI
        re-checked at the constructed strictness, the SDP solved whenever that route fails
        (it applies to the Gramian form with Clarabel; with SCS, or the paper's H2 form, the
        SDP is solved); ``"sdp"``: the SDP; ``"auto"`` (default): the frequency route from
        ``aw.core.kyp.AUTO_STATES`` states on (``aw.core.kyp.SOLVE_ROUTES``). Both minimise
        the same bound over the same set; the certificate's ``solver`` says which route
        gave it (``"kyp"`` for the frequency route).

    Returns
    -------
    Design
        With a verified certificate; ``gamma_certified`` is ``None``; with ``feedthrough``
        also ``L_tilde`` and its ``well_posedness``.

    Raises
    ------
    LMIInfeasibleError
        (14) is infeasible or its certificate fails.
    AWInputError
        A weight is malformed (not symmetric positive definite, wrong size).

    Examples
    --------
    >>> from aw.examples import servo_loop
    >>> d = nominal_design(servo_loop())
    >>> d.verified, d.L.shape
    (True, (6, 2))
    """
    Qc_m, Rc_m = loop.weights(Qc, Rc)
    mask = _feedthrough_mask(feedthrough, loop.m)
    what = "nominal (14)" + ("" if feedthrough is None else " with L̃")
    route = choose_route(solve_by, loop.n, options, applies=h2_form == "gramian")

    def attempt(bal: BalancedLoop) -> Design:
        Qn, Rn, scale, _ = h2_scaling(Qc_m, Rc_m, None, h2_form, np.sqrt(bal.omega))
        prob, work, ls = _gain_problem(
            "nominal AW design (14)" + ("" if feedthrough is None else
                                        f", {feedthrough} L̃"), bal)
        L_tilde_of = _with_feedthrough(prob, work, mask)

        def lure_of(v: SimpleNamespace) -> LureLoop:
            return work.lure(ls * v.L, L_tilde_of(v))

        def stability(v: SimpleNamespace, o: SimpleNamespace):
            return lmis.circle_lmi(lure_of(v), v.X, o.bmat)

        prob.add("circle LMI of (14)", stability)
        # X ≻ 0 follows from the circle LMI (A Hurwitz): re-checked, not imposed
        prob.add("X > 0", lambda v, o: v.X, ">0", imposed=False, strict=False)
        objective, gamma = add_h2_bound(prob, lure_of, Qn, Rn, h2_form)
        prob.minimise(objective)
        theta = ("L",) if mask is None else ("L", "L_tilde")
        sol = solve_design(loop, prob, options, route, stability, theta, lure_of, Qn, Rn)
        L = ls * sol.values.L
        Lt, wp = _well_posed_gain(feedthrough, L_tilde_of(sol.values), loop.m, what)
        h2, h2_cert = _design_h2(loop, sol, L, Lt, gamma, scale, Qc_m, Rc_m, options, h2_form)
        return Design(L=L, h2_bound=h2, gamma_certified=None, method=what,
                      Qc=Qc_m, Rc=Rc_m, alpha=None, certificate=sol.certificate,
                      h2_certificate=h2_cert, L_tilde=Lt, feedthrough=feedthrough,
                      well_posedness=wp)

    return in_time_scales(loop, attempt)


def _dscale(dscale: ArrayLike, m: int) -> np.ndarray:
    d = np.asarray(dscale, dtype=float).reshape(-1)
    if d.size != m or not np.all(np.isfinite(d)) or np.any(d <= 0):
        raise AWInputError(f"dscale must be {m} finite positive numbers, got {dscale!r}")
    return np.diag(d)


def _alpha(alpha: tuple[float, float]) -> tuple[float, float]:
    try:
        a1, a2 = (float(a) for a in alpha)
    except (TypeError, ValueError):
        raise AWInputError(f"alpha must be two numbers (α1, α2), got {alpha!r}") from None
    if not (a1 >= 0 and a2 >= 0 and a1 + a2 > 0 and np.isfinite(a1 + a2)):
        raise AWInputError(f"alpha must be finite, non-negative and not both zero, got {alpha!r}")
    return a1, a2


def h2_scaling(Qc: np.ndarray, Rc: np.ndarray, alpha: tuple[float, float] | None,
               h2_form: str = "gramian", time: float = 1.0,
               ) -> tuple[np.ndarray, np.ndarray, float, tuple[float, float]]:
    """What the solver is given for the H2 part of (14) and (22), free of units.

    Returns ``(Qn, Rn, scale, (c1, c2))``: unit-norm weights (``unit_scale``), the factor that
    turns the bound of ``(Qn, Rn)`` into the bound of ``(Qc, Rc)`` (times ``time``, the √ω
    of a loop the solver sees in the time τ = ω t, ``BalancedLoop.scaled``), and, for (22) with
    ``alpha = (α1, α2)``, the objective ``c1 γ_Δ + c2 γ̂_p^k`` (k = 2 in the Gramian form):
    the coefficients of ``α1 γ_Δ + α2 γ_p^k`` divided by the larger (the same argmin; α
    enters only through α1/α2), after Rn's scale ρ (within 1e±4) took up their ratio, so that
    both terms and the H2 variables are of one size (an objective 1 γ_Δ + 1e-7 γ_p² with
    W ~ 1e7 stops Clarabel early). ``alpha=None`` (design 14): ``(0, 1)``.

    Parameters
    ----------
    Qc : numpy.ndarray
        (n_c, n_c) validated output weight of eq. (13).
    Rc : numpy.ndarray
        (m, m) validated input weight of eq. (13).
    alpha : tuple of float or None
        (α1, α2) of (22), validated; ``None`` for the nominal design (14).
    h2_form : str, optional
        ``"gramian"`` (default; the objective holds γ_p²) or ``"paper"`` (γ_p).
    time : float, optional
        √ω of the time scale the solver sees (default 1).

    Returns
    -------
    (Qn, Rn, scale, (c1, c2)) : tuple of (numpy.ndarray, numpy.ndarray, float, tuple)
        The weights given to the solver, the factor from their bound to the bound of
        ``(Qc, Rc)`` in the loop's own time, and the objective's coefficients (the larger
        is 1).

    Examples
    --------
    >>> Qn, Rn, scale, c = h2_scaling(2.0 * np.eye(2), 3.0 * np.eye(1), None)
    >>> float(np.linalg.norm(Qn, 2)), float(np.linalg.norm(Rn, 2)), scale, c
    (1.0, 1.0, 6.0, (0.0, 1.0))
    """
    (Qn, sq), (Rn, sr) = unit_scale(Qc), unit_scale(Rc)
    time = float(time)
    if alpha is None:
        return Qn, Rn, sq * sr * time, (0.0, 1.0)
    k = 2 if h2_form == "gramian" else 1
    c1, c2 = _objective_coefficients(alpha[0], alpha[1], sq * sr * time, k)
    rho = float(np.clip((c1 / c2) ** (1 / k), 1e-4, 1e4)) if c1 > 0 and c2 > 0 else 1.0
    c2 = c2 * rho**k
    top = max(c1, c2)
    return Qn, Rn / rho, sq * sr * time * rho, (c1 / top, c2 / top)


def _objective_coefficients(a1: float, a2: float, s: float, k: int) -> tuple[float, float]:
    """``(α1, α2 s^k)`` divided by the larger of the two (in logarithms: no overflow)."""
    if a1 == 0 or a2 == 0:
        return float(a1 > 0), float(a2 > 0)
    lr = np.log(a2) + k * np.log(s) - np.log(a1)
    return (float(np.exp(-lr)), 1.0) if lr > 0 else (1.0, float(np.exp(lr)))


def robust_design(loop: AWLoop, Qc: ArrayLike | None = None, Rc: ArrayLike | None = None, *,
                  alpha: tuple[float, float] = (1.0, 1.0), options: SolverOptions | None = None,
                  h2_form: str = "gramian", weight: control.StateSpace | None = None,
                  dscale: ArrayLike | None = None, feedthrough: str | None = None,
                  solve_by: str = "auto") -> Design:
    """The robust AW gain of eq. (22): minimise ``α1 γ_Δ + α2 γ_p`` subject to::

        [[X Aᵀ + A X, −B, B + X Cᵀ K, X Cᵀ], [*, −I, K, 0], [*, *, −2I, 0],
         [*, *, *, −γ_Δ I]] ≺ 0,   X ≻ 0                      (multiplier 20 in 21)
        the H2 LMIs of (14) with γ_p in place of γ.

    The returned design certifies stability for every ``Δ_act = I + Δ̃`` (eq. 15) with
    ‖Δ̃‖∞ < γ = 1/√γ_Δ (eq. 19) together with the saturation; α1/α2 trades robustness
    against the H2 bound γ_p. With ``h2_form="gramian"`` (default) the performance term is
    γ_p² (the form is linear in γ_p², not γ_p): the same Pareto front of (γ_Δ, γ_p), traced
    by different α; ``h2_form="paper"`` uses γ_p as printed.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    Qc, Rc : array_like, optional
        Weights of eq. (13), as for ``nominal_design``.
    alpha : tuple of float, optional
        (α1, α2) ≥ 0, not both zero; default (1, 1).
    options : aw.core.lmi.SolverOptions, optional
        Solver settings (default ``SolverOptions()``).
    h2_form : str, optional
        ``"gramian"`` (default) or ``"paper"``, as for ``nominal_design``.
    weight : control.StateSpace, optional
        A stable m × m weight W(s): design against ``Δ_act = I + δ W``, ‖δ‖∞ < γ
        (``LureLoop.with_weight``); ``gamma_certified`` is then that bound on δ.
    dscale : array_like, optional
        Fixed diagonal D-scales ``S = D⁻¹`` (m entries > 0) of a diagonal Δ̃
        (``aw.core.lmi.conditions.robust_lmi``); ``None``: the paper's unit scaling.
    feedthrough : str, optional
        A direct feedthrough L̃ designed jointly with L, with its structure, as for
        ``nominal_design``; ``None`` (default): none.
    solve_by : str, optional
        ``"auto"`` (default), ``"frequency"`` or ``"sdp"``, as for ``nominal_design`` (the
        frequency route also eliminates X of a weighted loop when the weight leaves A free
        of L).

    Returns
    -------
    Design
        With ``gamma_certified`` and a verified certificate (and L̃ with ``feedthrough``).

    Raises
    ------
    LMIInfeasibleError
        (22) is infeasible or its certificate fails.
    AWInputError
        A malformed weight Qc or Rc, ``alpha``, ``dscale`` or ``weight``.
    """
    Qc_m, Rc_m = loop.weights(Qc, Rc)
    a1, a2 = _alpha(alpha)
    S = None if dscale is None else _dscale(dscale, loop.m)
    mask = _feedthrough_mask(feedthrough, loop.m)
    what = "robust (22)" + ("" if feedthrough is None else " with L̃")
    route = choose_route(solve_by, loop.n, options, applies=h2_form == "gramian")

    def attempt(bal: BalancedLoop) -> Design:
        Qn, Rn, scale, (c1, c2) = h2_scaling(Qc_m, Rc_m, (a1, a2), h2_form,
                                             np.sqrt(bal.omega))
        prob, work, ls = _gain_problem("robust AW design (22)"
                                   + (", weighted" if weight is not None else "")
                                   + (", D-scaled" if S is not None else "")
                                   + ("" if feedthrough is None else f", {feedthrough} L̃"),
                                   bal, 0 if weight is None else weight.nstates)
        L_tilde_of = _with_feedthrough(prob, work, mask)
        prob.scalar("gamma_Delta")

        # a weight is appended in the loop's time too
        w_time = None if weight is None else time_scaled_system(weight, bal.omega)

        def lure_of(v: SimpleNamespace) -> LureLoop:
            lp = work.lure(ls * v.L, L_tilde_of(v))
            return lp if w_time is None else lp.with_weight(w_time)

        def stability(v: SimpleNamespace, o: SimpleNamespace):
            return lmis.robust_lmi(lure_of(v), v.X, v.gamma_Delta, o.bmat, S=S)

        def nominal_of(v: SimpleNamespace) -> LureLoop:
            return work.lure(ls * v.L, L_tilde_of(v))

        prob.add("robust LMI of (22)", stability)
        prob.add("X > 0", lambda v, o: v.X, ">0", imposed=False, strict=False)
        prob.add("gamma_Delta > 0", lambda v, o: v.gamma_Delta, ">0", scalar=True)
        # the H2 bound concerns the nominal loop: the weight's states do not reach Cz
        objective, gamma = add_h2_bound(prob, nominal_of, Qn, Rn, h2_form)
        prob.minimise(lambda v: c1 * v.gamma_Delta + c2 * objective(v))
        theta = ("L", "gamma_Delta") if mask is None else ("L", "L_tilde", "gamma_Delta")
        sol = solve_design(loop, prob, options, route, stability, theta, nominal_of, Qn, Rn,
                            (c1, c2))
        gdv = float(sol.values.gamma_Delta)
        L = ls * sol.values.L
        Lt, wp = _well_posed_gain(feedthrough, L_tilde_of(sol.values), loop.m, what)
        h2, h2_cert = _design_h2(loop, sol, L, Lt, gamma, scale, Qc_m, Rc_m, options, h2_form)
        return Design(L=L, h2_bound=h2,
                      gamma_certified=float(1.0 / np.sqrt(gdv)), method=what, Qc=Qc_m,
                      Rc=Rc_m, alpha=(a1, a2), certificate=sol.certificate, h2_certificate=h2_cert,
                      L_tilde=Lt, feedthrough=feedthrough, well_posedness=wp)

    return in_time_scales(loop, attempt)


def _design_h2(loop: AWLoop, sol: Solution, L: np.ndarray, L_tilde: np.ndarray | None,
               gamma: Callable[[SimpleNamespace], float], scale: float, Qc: np.ndarray,
               Rc: np.ndarray, options: SolverOptions | None, h2_form: str,
               ) -> tuple[float, Certificate | None]:
    """The H2 bound of a design and its certificate when it is not the design's own: for
    the frequency route (no W in the solution, ``aw.core.kyp.solve_design``) the least
    Gramian of the gain, constructed (``aw.core.analysis.h2_bound``: on unit-scaled data;
    its SDP when no Gramian passes);
    for the SDP the design's own bound, tightened as ``_tight_h2`` says."""
    if sol.certificate.solver == "kyp":
        m = h2_bound(loop, L, Qc, Rc, L_tilde=L_tilde, options=options)
        return m.value, m.certificate
    return _tight_h2(loop, L, gamma(sol.values) * scale, Qc, Rc, options, h2_form, L_tilde)


def _tight_h2(loop: AWLoop, L: np.ndarray, bound: float, Qc: np.ndarray,
              Rc: np.ndarray, options: SolverOptions | None, h2_form: str,
              L_tilde: np.ndarray | None = None) -> tuple[float, Certificate | None]:
    """The design's H2 bound, or the bound re-certified with L fixed when that is tighter:
    in the Gramian form by the constructed Gramian (``LMIProblem.construct``, no solver)
    once the bound exceeds the exact ‖T_{zp,w1}‖₂ by 1e-5, and by the SDP once it exceeds
    it by 1e-3."""
    norm = float(control.norm(mismatch_system(loop.balanced.loop, L, Qc, Rc, L_tilde=L_tilde),
                              p=2))
    loose = bound > norm * (1 + 1e-3)
    if not (loose or (h2_form == "gramian" and bound > norm * (1 + 1e-5))):
        return bound, None

    try:
        m = h2_bound(loop, L, Qc, Rc, L_tilde=L_tilde, options=options, h2_form=h2_form,
                     solve=loose)
    except LMIInfeasibleError:
        return bound, None
    return (m.value, m.certificate) if m.verified and m.value < bound else (bound, None)


def best_small_gain(loop: AWLoop, *, options: SolverOptions | None = None,
                    ) -> tuple[float, np.ndarray, Certificate]:
    """The largest small-gain margin any static AW gain achieves: minimise γ_Δ over (X, L)
    subject to ``aw.core.lmi.conditions.small_gain_lmi`` (the bounded-real part of (22)).

    Since that LMI is a principal submatrix of (22), no robust design (22), whatever α,
    certifies a γ above the supremum this SDP computes. When the supremum is attained the
    returned γ equals ``aw.core.analysis.small_gain_margin`` of the returned L; when it is
    approached only as ‖L‖ → ∞ the returned γ is a lower bound (the strictness margin caps
    it), which the caller can see from that comparison.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    options : aw.core.lmi.SolverOptions, optional
        Solver settings (``None``: the defaults).

    Returns
    -------
    (γ, L, certificate) : tuple of (float, numpy.ndarray, Certificate)
        The margin γ = 1/√γ_Δ, the (n_c, m) gain that attains it and the re-check of the
        small-gain LMI.

    Raises
    ------
    LMIInfeasibleError
        The SDP is infeasible or its certificate fails.
    """
    def attempt(bal: BalancedLoop) -> tuple[float, np.ndarray, Certificate]:
        prob, work, ls = _gain_problem("small-gain part of (22)", bal)
        prob.scalar("gamma_Delta")
        prob.add("small-gain LMI (rows 1, 2, 4 of 22)",
                 lambda v, o: lmis.small_gain_lmi(work.lure(ls * v.L), v.X, v.gamma_Delta,
                                                  o.bmat))
        prob.add("X > 0", lambda v, o: v.X, ">0", imposed=False, strict=False)
        prob.add("gamma_Delta > 0", lambda v, o: v.gamma_Delta, ">0", scalar=True)
        prob.minimise(lambda v: v.gamma_Delta)
        sol = solve_on(loop, prob, options)
        return (float(1.0 / np.sqrt(float(sol.values.gamma_Delta))), ls * sol.values.L,
                sol.certificate)

    return in_time_scales(loop, attempt)


def h2_floor(loop: AWLoop, Qc: ArrayLike | None = None, Rc: ArrayLike | None = None, *,
             options: SolverOptions | None = None) -> float:
    """The smallest H2 index (13) over every static gain with *no* stability constraint:
    minimise γ² subject to the H2 LMIs of (14) alone, L free (Gramian form).

    For any pair (L, L̃) the deficit-driven index (``mismatch_system(..., deficit=True)``) is
    eq. (13)'s index of the gain ``L (I + L̃)⁻¹`` (book appendix, :ref:`app-ft-invariance`),
    so it is never
    below this floor: ``(γ14 − floor) / γ14`` bounds what any feedthrough can gain on the
    index of (14). A lower bound computed by an SDP, re-checked in numpy.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    Qc : array_like or None, optional
        Weight of the controller states (n_c × n_c; a vector: its diagonal; ``None``: I),
        eq. (13).
    Rc : array_like or None, optional
        Weight of the dead-zone input (m × m, likewise), eq. (13).
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).

    Returns
    -------
    float
        The floor (an upper bound of the infimum, within the solver's strictness): the SDP's
        bound, or the constructed least-Gramian bound of its gain when that is smaller.

    Raises
    ------
    AWInputError
        Malformed weights.
    LMIInfeasibleError
        The SDP is not solved, or its certificate fails the re-check.
    """
    Qc_m, Rc_m = loop.weights(Qc, Rc)
    work, ls = loop.balanced.scaled, loop.balanced.gain_scale  # in the loop's own time
    prob = LMIProblem("H2 floor of (13), no stability constraint")
    prob.matrix("L", (work.n_controller, work.m))
    objective, gamma = add_h2_bound(prob, lambda v: work.lure(ls * v.L), Qc_m, Rc_m)
    prob.minimise(objective)
    sol = prob.solve(options)
    floor = gamma(sol.values) * float(np.sqrt(loop.balanced.omega))
    # the least Gramian of the gain found, as for a design's own bound (aw.core.synthesis): the
    # floor and the designs' bounds are then compared free of the solver's slack
    tight = h2_bound(loop, ls * sol.values.L, Qc_m, Rc_m, options=options, solve=False)
    return min(floor, tight.value) if tight.verified else floor
