"""Analysis of a given AW gain L (L = 0: no anti-windup) by LMIs, with numpy re-checks.

* ``sector_margin``: the circle criterion (11) — the largest κ for which the loop is certified
  for the sector [0, κK]; κ > 1 certifies global stability with the saturation.
* ``allowable_uncertainty``: the largest γ for which (21) holds with L fixed, i.e. stability
  for every ``Δ_act = I + Δ̃`` with ‖Δ̃‖∞ < γ (eq. 19) — the figure of Table I (multiplier 20),
  or with the relaxed multiplier (free diagonal weight on the sector term; book appendix,
  :ref:`app-multiplier`).
* ``h2_bound``: the smallest γ of the H2 part of (14) with L fixed (≥ ‖T_{zp,w1}‖₂, and equal
  to it in the limit; :ref:`app-h2`).
* ``small_gain_margin``: 1/‖C (sI − A)⁻¹ B(L)‖∞, the cap on any certificate of (22).
* ``analyse``: all of them plus ``control.h2norm`` and the frequency-domain twins.

The conditions themselves (``aw.core.certificates``) take the Lur'e loop
``aw.core.loop.LureLoop``, so they serve the loop (16) and the loop closed through the UIO alike.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np
from numpy.typing import ArrayLike

from aw.core.certificates import (
    AGREEMENT_RTOL,
    AGREEMENT_RTOL_SCS,
    GAMMA_SQ_CAP,
    KAPPA_UNBOUNDED,
    MULTIPLIERS,
    Margin,
    _circle_problem,
    _near_twin,
    _raise_toward,
    agreement,
    agreement_rtol,
    bisect_certified,
    lure_allowable_uncertainty,
    lure_circle_certificate,
    lure_robust_certificate,
)
from aw.core.frequency import (
    allowable_uncertainty_frequency,
    circle_margin_frequency,
    sector_margin_frequency,
)
from aw.core.linalg import unit_scale
from aw.core.lmi import Certificate, LMIProblem, SolverOptions
from aw.core.lmi.h2 import add_h2_bound, add_h2_gramian, check_h2_form, h2_gramian_bound
from aw.core.loop import AWLoop, LureLoop, mismatch_system, solve_on
from aw.core.scaling import time_scaled_system
from aw.core.wellposed import WellPosedness, check_well_posed, well_posedness
from aw.errors import AWInputError, LMIInfeasibleError, UnstablePlantError

__all__ = [
    "AGREEMENT_RTOL",
    "AGREEMENT_RTOL_SCS",
    "GAMMA_SQ_CAP",
    "KAPPA_UNBOUNDED",
    "agreement",
    "agreement_rtol",
    "bisect_certified",
    "lure_robust_certificate",
    "Analysis",
    "Margin",
    "ActuatorVerdict",
    "allowable_uncertainty",
    "analyse",
    "known_actuator",
    "circle_certificate",
    "h2_bound",
    "lure_allowable_uncertainty",
    "lure_circle_certificate",
    "sector_margin",
    "small_gain_margin",
]

def _feedthrough(loop: AWLoop, L_tilde: ArrayLike | None) -> np.ndarray | None:
    """L̃ validated and well posed, or ``None``."""
    return None if L_tilde is None else check_well_posed(L_tilde, loop.m)


def circle_certificate(loop: AWLoop, L: ArrayLike | None = None, *,
                       L_tilde: ArrayLike | None = None,
                       options: SolverOptions | None = None) -> Certificate | None:
    """Feasibility of the circle LMI of (14) for the paper's sector [0, K] (t = 1) with L
    fixed: the re-checked certificate, or ``None`` when none was found.

    Solved on the balanced loop in its own time (``AWLoop.balanced``), which leaves the
    condition unchanged.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None, optional
        The AW gain (n_c × m); ``None``: no anti-windup (L = 0).
    L_tilde : array_like or None, optional
        The direct feedthrough L̃ (m × m, ``AWLoop.lure``); ``None``: none. ``I + L̃`` must
        be a P-matrix (``aw.core.wellposed.check_well_posed``).
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).

    Returns
    -------
    Certificate or None
        The numpy re-check of the circle LMI, or ``None`` when none was found.

    Raises
    ------
    AWInputError
        ``L`` is not a finite n_c × m matrix (``DimensionError``, ``NonFiniteError``).
    """
    Lv, Lt = loop.gain(L), _feedthrough(loop, L_tilde)
    return lure_circle_certificate(loop.balanced.scaled.lure(Lv, Lt), options=options)


def sector_margin(loop: AWLoop, L: ArrayLike | None = None, *,
                  L_tilde: ArrayLike | None = None, options: SolverOptions | None = None,
                  rtol: float = 1e-5) -> Margin:
    """The largest κ for which the circle criterion (11) certifies the sector [0, κK].

    κ* > 1 certifies global stability with the saturation (sector [0, K] of eq. 10). One
    SDP, minimising t = 1/κ in ``aw.core.lmi.conditions.circle_lmi``. When the infimum is not
    attained — κ* = 1 reached only at ω = 0, as for an integrating controller without AW —
    interior-point solvers may stop with a numerical error; κ* is then found by bisection on
    t over feasibility problems (relative tolerance ``rtol``), each re-checked in numpy, and
    the largest certified κ is returned (a lower bound of κ* within ``rtol``).

    The exact frequency-domain twin (``aw.core.frequency.sector_margin_frequency``) says where κ*
    is: one feasibility LMI just below it is tried first (``NEAR_TWIN``), and a value the
    optimisation leaves more than ``AGREEMENT_RTOL`` below it is raised by bisection toward
    it. The figure returned is always the LMI's, re-checked.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None, optional
        The AW gain (n_c × m); ``None``: no anti-windup (L = 0).
    L_tilde : array_like or None, optional
        The direct feedthrough L̃ (m × m, ``AWLoop.lure``); ``None``: none. ``I + L̃`` must
        be a P-matrix (``aw.core.wellposed.check_well_posed``).
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).
    rtol : float, optional
        Relative tolerance of the bisection on t when the SDP fails (default 1e-5).

    Returns
    -------
    Margin
        κ and its certificate (value 0 and certificate ``None`` when no sector is
        certified; the note says how κ was found).

    Raises
    ------
    AWInputError
        ``L`` is not a finite n_c × m matrix.
    """
    Lv, Lt = loop.gain(L), _feedthrough(loop, L_tilde)
    lp = loop.balanced.scaled.lure(Lv, Lt)  # same LMI, better-conditioned coordinates and time
    kf = sector_margin_frequency(lp).value
    target = kf if np.isfinite(kf) else 10 * KAPPA_UNBOUNDED

    def at(k: float) -> Certificate | None:
        return lure_circle_certificate(lp, t=1.0 / k, options=options)

    m = _near_twin(at, target, agreement_rtol(options))
    if m is None:
        m = _sector_margin_optimised(lp, options, rtol)
        m = _raise_toward(m, at, target, agreement_rtol(options))
    return m


def _sector_margin_optimised(lp: LureLoop, options: SolverOptions | None, rtol: float,
                             ) -> Margin:
    """κ* by the SDP minimising t = 1/κ, or by bisection on t when that fails."""
    try:
        sol = _circle_problem(lp, "circle criterion (11)", None, False).solve(
            options, escalate=False)
        return Margin(1.0 / float(sol.values.t), sol.certificate)
    except LMIInfeasibleError:
        pass

    def feasible(tv: float) -> Certificate | None:
        return lure_circle_certificate(lp, t=tv, options=options)

    hi, cert_hi = 1.0, feasible(1.0)
    while cert_hi is None and hi < 2.0**40:
        hi *= 2.0
        cert_hi = feasible(hi)
    if cert_hi is None:
        return Margin(0.0, None, note="no sector [0, κK] certified for κ ≥ 2^-40")
    t, cert = bisect_certified(feasible, hi, 0.0, rtol, max_steps=200)
    return Margin(1.0 / t, cert_hi if cert is None else cert,
                  note="found by bisection (infimum not attained)")


def allowable_uncertainty(loop: AWLoop, L: ArrayLike | None = None, *,
                          L_tilde: ArrayLike | None = None, multiplier: str = "paper",
                          weight: control.StateSpace | None = None,
                          options: SolverOptions | None = None) -> Margin:
    """Largest γ with (21) feasible for the fixed L: ‖Δ̃_act‖∞ < γ is then certified.

    ``multiplier="paper"`` uses (20) as printed (unit S-procedure weights; Table I) — the
    same inequality the robust design imposes, with L fixed. ``"relaxed"`` lets the sector
    term carry a free diagonal weight W ≻ 0 (valid for decentralised saturation). With a
    stable m × m ``weight`` W(s) the description is ``Δ_act = I + δ W`` and the value is the
    largest certified k with ‖δ‖∞ < k (``LureLoop.with_weight``; twin:
    ``allowable_uncertainty_frequency(loop.lure(L).with_weight(W))``). Returns value 0 with
    no certificate when nothing is certified.

    For the paper's multiplier without weight the exact twin says where γ is: one
    feasibility LMI just below it first, then the optimisation, raised by bisection toward
    the twin when it stops more than ``AGREEMENT_RTOL`` below (the figure is the LMI's).
    The LMIs are stated on the loop's minimal realisation (``LureLoop.minimal``: every
    channel's transfer function kept; a dynamic compensator's augmented loop is not minimal).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None, optional
        The AW gain (n_c × m); ``None``: no anti-windup (L = 0).
    L_tilde : array_like or None, optional
        The direct feedthrough L̃ (m × m, ``AWLoop.lure``); ``None``: none. ``I + L̃`` must
        be a P-matrix (``aw.core.wellposed.check_well_posed``).
    multiplier : str, optional
        ``"paper"`` (default, Table I) or ``"relaxed"``.
    weight : control.StateSpace or None, optional
        A stable m × m weight W(s), in the loop's unit of time; ``None``: no weight.
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).

    Returns
    -------
    Margin
        γ (or k with a weight) and its certificate; value 0 and certificate ``None`` when
        nothing is certified (the note says why).

    Raises
    ------
    AWInputError
        An unknown ``multiplier``, an ``L`` that is not a finite n_c × m matrix, or a weight
        that is not stable, continuous-time and m × m (``DimensionError``).
    """
    if multiplier not in MULTIPLIERS:
        raise AWInputError(f"multiplier must be 'paper' or 'relaxed', got {multiplier!r}")
    Lv, Lt = loop.gain(L), _feedthrough(loop, L_tilde)
    if Lt is not None and multiplier == "relaxed":
        raise AWInputError("the relaxed multiplier is not offered with the feedthrough L̃ "
                           "(the paper's multiplier (20) is)")
    # γ does not depend on the unit of time, nor on states that no channel sees (a
    # compensator's augmented loop: 37 states → 11 on the bench; Table I's loops are minimal)
    lp = loop.balanced.scaled.lure(Lv, Lt).minimal()
    what = ""
    if weight is None and multiplier == "paper":
        return _gamma_near_twin(lp, options)
    if weight is not None:
        # the weight in the loop's time too
        lp = lp.with_weight(time_scaled_system(weight, loop.balanced.omega))
        what = ", weighted"
    return lure_allowable_uncertainty(
        lp, name=f"robust stability (21), multiplier {multiplier}{what}",
        check_name=f"robust LMI of (22), L fixed, {multiplier} multiplier{what}",
        multiplier=multiplier, options=options)


def _gamma_near_twin(lp: LureLoop, options: SolverOptions | None) -> Margin:
    gf = allowable_uncertainty_frequency(lp).value
    if gf == 0.0:
        return Margin(0.0, None, note="the frequency twin finds (21) violated for every γ > 0")
    # the LMI analyses cap γ² at GAMMA_SQ_CAP: beyond the cap the twin is no target. A loop
    # whose channel through Δ̃ is all but open (the full-order compensator on the bench, twin
    # 1.46e4) is certified just below the cap; on its non-minimal 37-state realisation, before
    # ``minimal`` was applied above, a bisection toward the twin spent 36 s on feasibility
    # SDPs above the cap that all failed
    cap = float(np.sqrt(GAMMA_SQ_CAP))
    target = min(gf, cap)

    def at(g: float) -> Certificate | None:
        return lure_robust_certificate(lp, g, name="robust stability (21), multiplier paper, "
                                       "at fixed gamma", options=options)

    m = _near_twin(at, target, agreement_rtol(options))
    if m is not None and gf > cap:
        m = Margin(m.value, m.certificate, note=f"certified just below the cap {cap:g} of the "
                   f"LMI analyses (its frequency twin is {gf:.4g})")
    if m is None:
        m = lure_allowable_uncertainty(
            lp, name="robust stability (21), multiplier paper",
            check_name="robust LMI of (22), L fixed, paper multiplier", options=options)
        m = _raise_toward(m, at, target, agreement_rtol(options))
    return m


@dataclass(frozen=True)
class ActuatorVerdict:
    """Is this known actuator certified with this L (Fig. 4, ``AWLoop.with_actuator``)?

    Attributes
    ----------
    certified : the circle criterion (11) or its relaxed multiplier holds on the augmented
        loop (a numpy-verified LMI certificate).
    margin : ``sup_ω λmax(K G + G* K) − 2`` on the augmented loop (the frequency-domain twin
        of the circle criterion with the paper's multiplier): negative iff it holds; +inf
        when the unsaturated loop with the actuator is unstable.
    circle, relaxed : the certificates (``None`` when none was found).
    note : why nothing was certified, where that is known.
    """

    certified: bool
    margin: float
    circle: Certificate | None
    relaxed: Certificate | None
    note: str = ""

    def as_dict(self) -> dict:
        """The verdict as a JSON-ready record.

        Returns
        -------
        dict
            ``certified``, ``margin`` (``None`` when infinite), and whether each of the
            circle and relaxed certificates was found.
        """
        return {"certified": self.certified,
                "margin": self.margin if np.isfinite(self.margin) else None,
                "circle_certified": self.circle is not None,
                "relaxed_certified": self.relaxed is not None}


def known_actuator(loop: AWLoop, L: ArrayLike | None, actuator: control.StateSpace, *,
                   options: SolverOptions | None = None) -> ActuatorVerdict:
    """The circle criterion (11), with the paper's and with the relaxed (diagonal)
    multiplier, on the loop with this actuator between controller and saturation.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None
        The AW gain (n_c × m); ``None``: no AW.
    actuator : control.StateSpace
        The actuator (m × m, stable, proper, continuous-time), e.g. eq. (31).
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).

    Returns
    -------
    ActuatorVerdict
        The verdict and both certificates; not certified, with margin +inf and a note,
        when the unsaturated loop with the actuator is unstable.

    Raises
    ------
    AWInputError
        ``L`` is not a finite n_c × m matrix, or the actuator is not a continuous-time
        m × m system (``DimensionError``).
    """
    try:
        lp = loop.with_actuator(L, actuator)
    except UnstablePlantError as exc:
        return ActuatorVerdict(False, float("inf"), None, None, note=str(exc))
    margin = circle_margin_frequency(lp).value
    work, _, _ = lp.balanced()
    # a frequency where the paper's condition fails (margin > 0 on the grid) proves by the
    # KYP lemma that no certificate with its multiplier exists: none is sought
    circle = None if margin > 0 else lure_circle_certificate(
        work, name="circle criterion (11) with the actuator", escalate=True, options=options)
    relaxed = lure_circle_certificate(work, name="circle criterion (11) with the actuator, "
                                      "relaxed multiplier", relaxed=True, escalate=True,
                                      options=options)
    return ActuatorVerdict(circle is not None or relaxed is not None, float(margin), circle,
                           relaxed)


def h2_bound(loop: AWLoop, L: ArrayLike | None = None, Qc: ArrayLike | None = None,
             Rc: ArrayLike | None = None, *, L_tilde: ArrayLike | None = None,
             options: SolverOptions | None = None,
             h2_form: str = "gramian", solve: bool = True) -> Margin:
    """The smallest γ of the H2 LMIs of (14) for the fixed L: a certified ‖T_{zp,w1}‖₂ bound.

    ``h2_form`` as in ``aw.core.lmi.h2.add_h2_bound`` (the paper's form or the Gramian form).
    In the Gramian form the least Gramian is first constructed (``LMIProblem.construct``);
    the SDP is solved when that fails, unless ``solve`` is false (value ∞, no certificate).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None, optional
        The AW gain (n_c × m); ``None``: no anti-windup (L = 0).
    L_tilde : array_like or None, optional
        The direct feedthrough L̃ (m × m, ``AWLoop.lure``); ``None``: none. ``I + L̃`` must
        be a P-matrix (``aw.core.wellposed.check_well_posed``).
    Qc : array_like or None, optional
        Weight of the controller states (n_c × n_c, symmetric positive definite; a vector:
        its diagonal; ``None``: I), eq. (13).
    Rc : array_like or None, optional
        Weight of the dead-zone input (m × m, likewise), eq. (13).
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).
    h2_form : str, optional
        ``"gramian"`` (default) or ``"paper"``.
    solve : bool, optional
        Solve the SDP when no Gramian is constructed (default ``True``).

    Returns
    -------
    Margin
        The certified bound, in the loop's own unit of time, with its certificate (value ∞
        and certificate ``None`` when nothing was constructed and ``solve`` is false).

    Raises
    ------
    AWInputError
        ``L``, ``Qc`` or ``Rc`` malformed (not finite, of the wrong size, or a weight not
        symmetric positive definite), or an unknown ``h2_form``.
    LMIInfeasibleError
        The SDP is infeasible, the solver fails, or its certificate fails the re-check.
    """
    check_h2_form(h2_form)
    Lv, Lt = loop.gain(L), _feedthrough(loop, L_tilde)
    Qc_m, Rc_m = loop.weights(Qc, Rc)
    lp = loop.balanced.scaled.lure(Lv, Lt)  # in the loop's own time: the bound is √ω times this
    time = float(np.sqrt(loop.balanced.omega))
    # the bound is homogeneous of degree one in Qc Cz and in B(L) Rc: the solver sees both at
    # unit norm, and the bound is scaled back (free of the units of the weights and of L)
    Qn, sq = unit_scale(Qc_m @ lp.Cz)
    Gn, sg = unit_scale(lp.B2 @ Rc_m)
    Rn = Rc_m / sg
    Qn = Qc_m / sq
    if h2_form == "gramian":  # the least Gramian from its Riccati (Lyapunov) equation first
        built = LMIProblem("H2 bound (14), Gramian form")
        add_h2_gramian(built, lambda v: lp, Rn)
        sol = built.construct(options, minimal=True)
        if sol is not None:
            return Margin(h2_gramian_bound(lp, sol.values.W, Qn) * sq * sg * time,
                          sol.certificate)
    if not solve:
        return Margin(float("inf"), None, note="no Gramian constructed, and no SDP asked for")
    prob = LMIProblem("H2 bound (14)")
    objective, gamma = add_h2_bound(prob, lambda v: lp, Qn, Rn, h2_form)
    prob.minimise(objective)
    sol = solve_on(loop, prob, options)
    return Margin(gamma(sol.values) * sq * sg * time, sol.certificate)


def small_gain_margin(loop: AWLoop, L: ArrayLike | None = None, *,
                      L_tilde: ArrayLike | None = None) -> float:
    """``1/‖C (sI − A)⁻¹ B(L)‖∞`` (``control.linfnorm``): the largest γ for which the
    *unsaturated* loop with the AW gain L is stable for every ‖Δ̃‖∞ < γ at the controller
    output (small gain). No multiplier (20) certifies more (``small_gain_lmi`` is a principal
    submatrix of (22); book appendix, :ref:`app-multiplier`).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None, optional
        The AW gain (n_c × m); ``None``: no anti-windup (L = 0).
    L_tilde : array_like or None, optional
        The direct feedthrough L̃ (m × m, ``AWLoop.lure``); ``None``: none. ``I + L̃`` must
        be a P-matrix (``aw.core.wellposed.check_well_posed``).

    Returns
    -------
    float
        The small-gain margin; ``inf`` when the transfer function is zero.

    Raises
    ------
    AWInputError
        ``L`` is not a finite n_c × m matrix.
    """
    lp = loop.lure(loop.gain(L), _feedthrough(loop, L_tilde))
    D11 = lp.direct()[0] if lp.has_feedthrough else np.zeros((lp.m1, lp.B1.shape[1]))
    G = control.ss(lp.A, lp.B1, lp.C1, D11)
    peak = float(control.linfnorm(G)[0])
    return float("inf") if peak <= 0 else 1.0 / peak


@dataclass(frozen=True)
class Analysis:
    """Everything the study reports about one AW gain.

    ``gamma_margin`` is Table I's "allowable norm bounded actuator uncertainty" (multiplier
    20); ``*_frequency`` are the KYP twins computed without a solver; ``agreement`` says, per
    figure, whether the LMI's value agrees with its twin to ``AGREEMENT_RTOL`` (the H2 bound
    with ``h2_norm``). ``verified`` needs every certificate and every agreement. With the
    feedthrough L̃ (``analyse(..., L_tilde=)``): ``L_tilde``, the ``well_posedness`` of its
    algebraic loop and ``deficit_h2_norm``, the H2 norm of the mismatch driven by the
    saturation deficit (``mismatch_system(..., deficit=True)``); ``None`` without L̃.
    """

    L: np.ndarray
    sector_margin: Margin
    circle_certified: bool
    gamma_margin: Margin
    gamma_margin_relaxed: Margin | None
    h2_bound: Margin
    h2_norm: float
    sector_margin_frequency: float
    gamma_margin_frequency: float
    agreement: dict[str, bool] = field(default_factory=dict)
    L_tilde: np.ndarray | None = None
    well_posedness: WellPosedness | None = None
    deficit_h2_norm: float | None = None

    @property
    def agrees(self) -> bool:
        """Every LMI figure agrees with its frequency-domain twin (``AGREEMENT_RTOL``).

        Returns
        -------
        bool
            ``True`` when every entry of ``agreement`` is true (also when it is empty).
        """
        return all(self.agreement.values())

    @property
    def verified(self) -> bool:
        """Every figure certified and in agreement with its twin.

        Returns
        -------
        bool
            ``True`` when the κ* and H2 certificates are verified, the γ certificate too
            (unless γ = 0, which claims nothing), and ``agrees``.
        """
        return bool(self.sector_margin.verified and self.h2_bound.verified
                    and (self.gamma_margin.verified or self.gamma_margin.value == 0.0)
                    and self.agrees)

    def as_dict(self) -> dict:
        """The analysis as a JSON-ready record.

        Returns
        -------
        dict
            The figures, their twins, the agreement (overall and per figure), ``verified``
            and the certificates (``Certificate.as_dict`` or ``None``); an infinite sector
            margin is ``None`` with a ``*_unbounded`` flag (JSON has no infinity).
        """
        out = {
            "L": self.L.tolist(),
            "circle_certified": self.circle_certified,
            "sector_margin": self.sector_margin.value,
            "sector_margin_frequency": self.sector_margin_frequency,
            "gamma_margin": self.gamma_margin.value,
            "gamma_margin_frequency": self.gamma_margin_frequency,
            "h2_bound": self.h2_bound.value,
            "h2_norm": self.h2_norm,
            "agreement": self.agrees,
            "agreement_detail": dict(self.agreement),
            "verified": self.verified,
            "certificates": {
                "sector_margin": self.sector_margin.certificate.as_dict()
                if self.sector_margin.certificate else None,
                "gamma_margin": self.gamma_margin.certificate.as_dict()
                if self.gamma_margin.certificate else None,
                "h2_bound": self.h2_bound.certificate.as_dict()
                if self.h2_bound.certificate else None,
            },
        }
        if self.gamma_margin_relaxed is not None:
            out["gamma_margin_relaxed"] = self.gamma_margin_relaxed.value
        if self.L_tilde is not None:
            out["L_tilde"] = self.L_tilde.tolist()
            out["well_posed"] = self.well_posedness.well_posed
            out["min_principal_minor"] = self.well_posedness.min_minor
            out["deficit_h2_norm"] = self.deficit_h2_norm
        # JSON has no infinity: an unbounded sector margin (sup λmax(KG + G*K) ≤ 0) is null
        for key in ("sector_margin", "sector_margin_frequency"):
            if not np.isfinite(out[key]):
                out[key] = None
                out[f"{key}_unbounded"] = True
        # the twin says every sector is certified: the LMI's finite κ is a certified lower
        # bound of an unbounded κ*, and the record says so
        if out.get("sector_margin_frequency_unbounded") and self.agreement.get("sector_margin"):
            out["sector_margin_unbounded"] = True
        return out


def analyse(loop: AWLoop, L: ArrayLike | None = None, Qc: ArrayLike | None = None,
            Rc: ArrayLike | None = None, *, L_tilde: ArrayLike | None = None,
            relaxed: bool = False,
            options: SolverOptions | None = None, known_h2: Margin | None = None,
            known_gamma: Margin | None = None) -> Analysis:
    """Analyse an AW gain: circle certificate, allowable uncertainty (Table I), H2 bound,
    and their frequency-domain twins.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None, optional
        The AW gain (n_c × m); ``None``: no anti-windup (L = 0).
    Qc, Rc : array_like or None, optional
        Weights of the H2 bound (eq. 13), as for ``h2_bound`` (``None``: identity).
    L_tilde : array_like or None, optional
        The direct feedthrough L̃ (m × m); ``None``: none. ``I + L̃`` must be a P-matrix.
    relaxed : bool, optional
        Also the allowable uncertainty under the relaxed multiplier.
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).
    known_h2 : Margin or None, optional
        An H2 bound already certified for this L and these weights (a design's own bound
        and certificate, ``aw.core.synthesis.Design``): used instead of solving the H2 LMIs
        again when it agrees with ``h2norm`` to ``AGREEMENT_RTOL``.
    known_gamma : Margin or None, optional
        A γ already certified for this L (a robust design's ``gamma_certified``): used
        instead of solving (21) again when it agrees with its frequency twin.

    Returns
    -------
    Analysis
        Every figure with its certificate, its twin and their agreement.

    Raises
    ------
    AWInputError
        ``L``, ``Qc`` or ``Rc`` malformed.
    LMIInfeasibleError
        The H2 bound is not certified (the margins are reported as 0 instead).
    """
    Lv, Lt = loop.gain(L), _feedthrough(loop, L_tilde)
    # the norm and the frequency twins in the balanced coordinates, as the LMIs: every figure
    # is then computed in one realisation, whatever coordinates the loop was given in
    work = loop.balanced.loop
    lp = work.lure(Lv, Lt)
    h2n = float(control.norm(mismatch_system(work, Lv, Qc, Rc, L_tilde=Lt), p=2))
    kf = sector_margin_frequency(lp).value
    gf = allowable_uncertainty_frequency(lp).value
    sm = sector_margin(loop, Lv, L_tilde=Lt, options=options)
    # a γ the design already certified is reused when it agrees with its twin
    if known_gamma is not None and known_gamma.verified and abs(
            known_gamma.value - gf) <= agreement_rtol(options) * max(gf, 1e-12):
        gm = known_gamma
    else:
        gm = allowable_uncertainty(loop, Lv, L_tilde=Lt, options=options)
    gr = (allowable_uncertainty(loop, Lv, multiplier="relaxed", options=options)
          if relaxed and Lt is None else None)
    if known_h2 is not None and known_h2.verified and (
            h2n * (1 - agreement_rtol(options)) <= known_h2.value
            <= h2n * (1 + agreement_rtol(options))):
        hb = known_h2
    else:
        hb = h2_bound(loop, Lv, Qc, Rc, L_tilde=Lt, options=options)
    # κ* ≥ 1 up to the bisection/solver tolerance is settled by the t = 1 feasibility problem
    circle_ok = bool(sm.verified and sm.value > 1.0) or (
        sm.value > 1.0 - 1e-3
        and circle_certificate(loop, Lv, L_tilde=Lt, options=options) is not None)
    return Analysis(
        L=Lv, sector_margin=sm, circle_certified=circle_ok,
        gamma_margin=gm, gamma_margin_relaxed=gr, h2_bound=hb, h2_norm=h2n,
        sector_margin_frequency=kf, gamma_margin_frequency=gf,
        agreement=agreement(sm.value, kf, gm.value, gf, hb.value, h2n,
                            rtol=agreement_rtol(options)),
        L_tilde=Lt, well_posedness=None if Lt is None else well_posedness(Lt),
        deficit_h2_norm=None if Lt is None else float(control.norm(
            mismatch_system(work, Lv, Qc, Rc, L_tilde=Lt, deficit=True), p=2)),
    )
