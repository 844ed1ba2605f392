"""Analysis of any pair of AW gains (L, L̃), each LMI figure with its frequency-domain twin.

* ``sector_margin_ft``: κ*, the largest sector [0, κK] the circle criterion (11) with the
  D-term certifies (twin: ``aw.core.frequency.sector_margin_frequency`` on the same Lur'e loop,
  whose ``G = C (sI − A)⁻¹ B2 − L̃`` carries the feedthrough);
* ``allowable_uncertainty_ft``: Table I's γ with the multiplier (20) (twin:
  ``allowable_uncertainty_frequency_ft``);
* ``h2_bound_ft``: the H2 bound of (14) on ``T_{zp,w}``, w = dz(uc) (twin: ``control``'s
  H2 norm);
* ``deficit_h2_norm``: the H2 norm of the same mismatch driven by the saturation deficit
  ``d = ū − up = (I + L̃) w`` instead of w, ``T_d = T_{zp,w} (I + L̃)⁻¹`` — unchanged when
  L̃ only re-parametrises L (book appendix, :ref:`app-ft-invariance`), so it compares loops
  with and without L̃ on one scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike

from aw.core.analysis import GAMMA_SQ_CAP, Margin, lure_circle_certificate
from aw.core.feedthrough.conditions import allowable_uncertainty_frequency_ft, robust_lmi_ft
from aw.core.feedthrough.loop import (
    FeedthroughLure,
    WellPosedness,
    check_well_posed,
    feedthrough_lure,
    well_posedness,
)
from aw.core.frequency import sector_margin_frequency
from aw.core.linalg import weight_matrix
from aw.core.lmi import LMIProblem, SolverOptions
from aw.core.lmi import conditions as lmis
from aw.core.lmi.h2 import add_h2_bound
from aw.core.loop import AWLoop
from aw.errors import LMIInfeasibleError

__all__ = ["FeedthroughAnalysis", "allowable_uncertainty_ft", "analyse_feedthrough",
           "deficit_h2_norm", "h2_bound_ft", "h2_norm_ft", "sector_margin_ft"]


def _ft(loop: AWLoop, L: ArrayLike | None, L_tilde: ArrayLike | None,
        balanced: bool = True) -> FeedthroughLure:
    """The loop with (L, L̃); ``balanced``: in balanced coordinates and the loop's own time
    (``BalancedLoop.scaled``: κ*, γ unchanged, an H2 figure √ω times too small)."""
    Lt = check_well_posed(L_tilde, loop.m)
    work = loop.balanced.scaled if balanced else loop
    return feedthrough_lure(work, loop.gain(L), Lt)


def sector_margin_ft(loop: AWLoop, L: ArrayLike | None, L_tilde: ArrayLike | None, *,
                     options: SolverOptions | None = None, rtol: float = 1e-5) -> Margin:
    """κ*: minimise t = 1/κ subject to ``circle_lmi`` (sector [0, K/t], D22 = −L̃); when the
    infimum is not attained, bisection on t over re-checked feasibility problems (as
    ``aw.core.analysis.sector_margin``). Value 0 with no certificate when nothing is certified.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None
        The AW gain (n_c × m); ``None``: 0.
    L_tilde : array_like or None
        The feedthrough gain (m × m); ``None``: 0. ``I + L̃`` must be a P-matrix.
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).
    rtol : float, optional
        Relative tolerance of the bisection on t (default 1e-5).

    Returns
    -------
    Margin
        κ* and the re-checked certificate.

    Raises
    ------
    AWInputError
        Malformed gains, or an ill-posed algebraic loop (``check_well_posed``).
    """
    lp = _ft(loop, L, L_tilde).lure
    prob = LMIProblem("circle criterion (11) with L̃")
    prob.symmetric("X", lp.n)
    prob.scalar("t")
    prob.add("circle LMI of (14) with L̃, sector [0, K/t]",
             lambda v, o: lmis.circle_lmi(lp, v.X, o.bmat, v.t))
    prob.bound(lambda v, d: [v.t >= d])
    prob.add("X > 0", lambda v, o: v.X, ">0", imposed=False, strict=False)
    prob.minimise(lambda v: v.t)
    try:
        sol = prob.solve(options, escalate=False)
        return Margin(1.0 / float(sol.values.t), sol.certificate)
    except LMIInfeasibleError:
        pass
    hi, cert_hi = 1.0, lure_circle_certificate(lp, t=1.0, options=options)
    while cert_hi is None and hi < 2.0**40:
        hi *= 2.0
        cert_hi = lure_circle_certificate(lp, t=hi, options=options)
    if cert_hi is None:
        return Margin(0.0, None, note="no sector [0, κK] certified for κ ≥ 2^-40")
    lo = 0.0
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        cert = lure_circle_certificate(lp, t=mid, options=options)
        if cert is None:
            lo = mid
        else:
            hi, cert_hi = mid, cert
    return Margin(1.0 / hi, cert_hi, note="found by bisection (infimum not attained)")


def allowable_uncertainty_ft(loop: AWLoop, L: ArrayLike | None, L_tilde: ArrayLike | None,
                             *, options: SolverOptions | None = None) -> Margin:
    """Table I's γ for (L, L̃): minimise γ_Δ = 1/γ² subject to ``robust_lmi_ft`` ≺ 0 and
    X ≻ 0 (γ² capped at ``GAMMA_SQ_CAP``); value 0 with no certificate when no γ > 0 is
    certified.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None
        The AW gain (n_c × m); ``None``: 0.
    L_tilde : array_like or None
        The feedthrough gain (m × m); ``None``: 0. ``I + L̃`` must be a P-matrix.
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).

    Returns
    -------
    Margin
        γ and the re-checked certificate.

    Raises
    ------
    AWInputError
        Malformed gains, or an ill-posed algebraic loop (``check_well_posed``).
    """
    ft = _ft(loop, L, L_tilde)
    prob = LMIProblem("robust stability (21) with L̃, multiplier paper")
    prob.symmetric("X", ft.lure.n)
    prob.scalar("gamma_Delta")
    prob.add("robust LMI of (22) with L̃, gains fixed",
             lambda v, o: robust_lmi_ft(ft, v.X, v.gamma_Delta, o.bmat))
    prob.add("X > 0", lambda v, o: v.X, ">0")
    prob.bound(lambda v, d: [v.gamma_Delta >= 1.0 / GAMMA_SQ_CAP])
    prob.add("gamma_Delta > 0", lambda v, o: v.gamma_Delta, ">0", imposed=False, strict=False,
             scalar=True)
    prob.minimise(lambda v: v.gamma_Delta)
    try:
        sol = prob.solve(options)
    except LMIInfeasibleError as exc:
        return Margin(0.0, None, note=str(exc))
    gdv = float(sol.values.gamma_Delta)
    return Margin(float(1.0 / np.sqrt(gdv)), sol.certificate)


def h2_bound_ft(loop: AWLoop, L: ArrayLike | None, L_tilde: ArrayLike | None,
                Qc: ArrayLike | None = None, Rc: ArrayLike | None = None, *,
                options: SolverOptions | None = None) -> Margin:
    """The smallest γ of the H2 LMIs of (14) on ``T_{zp,w}`` with (L, L̃) fixed.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None
        The AW gain (n_c × m); ``None``: 0.
    L_tilde : array_like or None
        The feedthrough gain (m × m); ``None``: 0. ``I + L̃`` must be a P-matrix.
    Qc : array_like or None, optional
        Weight of the controller states (n_c × n_c, symmetric positive definite; a vector:
        its diagonal; ``None``: I), eq. (13).
    Rc : array_like or None, optional
        Weight of the dead-zone input (m × m, likewise), eq. (13).
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).

    Returns
    -------
    Margin
        The bound (≥ ``h2_norm_ft``), in the loop's own unit of time, and its certificate.

    Raises
    ------
    AWInputError
        Malformed gains or weights, or an ill-posed algebraic loop.
    LMIInfeasibleError
        The SDP is infeasible, the solver fails, or its certificate fails the re-check.
    """
    lp = _ft(loop, L, L_tilde).lure
    Qc_m = weight_matrix(Qc, loop.n_controller, "Qc")
    Rc_m = weight_matrix(Rc, loop.m, "Rc")
    prob = LMIProblem("H2 bound (14) with L̃")
    objective, gamma = add_h2_bound(prob, lambda v: lp, Qc_m, Rc_m)
    prob.minimise(objective)
    sol = prob.solve(options)
    return Margin(gamma(sol.values) * float(np.sqrt(loop.balanced.omega)), sol.certificate)


def _mismatch(loop: AWLoop, L, L_tilde, Qc, Rc, deficit: bool) -> control.StateSpace:
    lp = _ft(loop, L, L_tilde, balanced=False).lure
    Qc_m = weight_matrix(Qc, loop.n_controller, "Qc")
    Rc_m = weight_matrix(Rc, loop.m, "Rc")
    B = lp.B2
    if deficit:
        B = B @ np.linalg.inv(np.eye(loop.m) + check_well_posed(L_tilde, loop.m))
    return control.ss(lp.A, B @ Rc_m, Qc_m @ lp.Cz, np.zeros((loop.n_controller, loop.m)))


def h2_norm_ft(loop: AWLoop, L: ArrayLike | None, L_tilde: ArrayLike | None,
               Qc: ArrayLike | None = None, Rc: ArrayLike | None = None) -> float:
    """‖T_{zp,w}‖₂ = ‖Qc Cp_c (sI − A)⁻¹ B2 Rc‖₂ with ``B2 = −[Bp (I + L̃); L]``
    (``control.norm``): the twin of ``h2_bound_ft``.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None
        The AW gain (n_c × m); ``None``: 0.
    L_tilde : array_like or None
        The feedthrough gain (m × m); ``None``: 0. ``I + L̃`` must be a P-matrix.
    Qc : array_like or None, optional
        Weight of the controller states (n_c × n_c, symmetric positive definite; a vector:
        its diagonal; ``None``: I), eq. (13).
    Rc : array_like or None, optional
        Weight of the dead-zone input (m × m, likewise), eq. (13).

    Returns
    -------
    float
        The H2 norm.

    Raises
    ------
    AWInputError
        Malformed gains or weights, or an ill-posed algebraic loop.
    """
    return float(control.norm(_mismatch(loop, L, L_tilde, Qc, Rc, False), p=2))


def deficit_h2_norm(loop: AWLoop, L: ArrayLike | None, L_tilde: ArrayLike | None,
                    Qc: ArrayLike | None = None, Rc: ArrayLike | None = None) -> float:
    """‖T_{zp,w} (I + L̃)⁻¹ Rc‖₂: the mismatch driven by the deficit ``d = ū − up``.

    ``B2 (I + L̃)⁻¹ = −[Bp; L (I + L̃)⁻¹]``, so this is eq. (13)'s index of the gain
    ``L (I + L̃)⁻¹`` and equals it for L̃ = 0 (book appendix, :ref:`app-ft-invariance`).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None
        The AW gain (n_c × m); ``None``: 0.
    L_tilde : array_like or None
        The feedthrough gain (m × m); ``None``: 0. ``I + L̃`` must be a P-matrix.
    Qc : array_like or None, optional
        Weight of the controller states (n_c × n_c, symmetric positive definite; a vector:
        its diagonal; ``None``: I), eq. (13).
    Rc : array_like or None, optional
        Weight of the dead-zone input (m × m, likewise), eq. (13).

    Returns
    -------
    float
        The H2 norm of the deficit-driven mismatch.

    Raises
    ------
    AWInputError
        Malformed gains or weights, or an ill-posed algebraic loop.
    """
    return float(control.norm(_mismatch(loop, L, L_tilde, Qc, Rc, True), p=2))


@dataclass(frozen=True)
class FeedthroughAnalysis:
    """What the study reports about one pair (L, L̃); ``*_frequency`` are the KYP twins."""

    L: np.ndarray
    L_tilde: np.ndarray
    well_posedness: WellPosedness
    sector_margin: Margin
    sector_margin_frequency: float
    circle_certified: bool
    gamma_margin: Margin
    gamma_margin_frequency: float
    h2_bound: Margin
    h2_norm: float
    deficit_h2_norm: float

    @property
    def verified(self) -> bool:
        """The κ*, γ and H2 certificates all verified.

        Returns
        -------
        bool
            ``True`` when the κ* and H2 certificates are verified and the γ one too (unless
            γ = 0, which claims nothing); the agreement with the twins is not required.
        """
        return bool(self.sector_margin.verified and self.h2_bound.verified
                    and (self.gamma_margin.verified or self.gamma_margin.value == 0.0))

    def as_dict(self) -> dict:
        """The analysis as a JSON-ready record (the command line's ``margin`` output).

        Returns
        -------
        dict
            The gains, the well-posedness, the figures and their twins (an infinite sector
            margin as ``None``), ``verified`` and the certificates (``None`` where absent).
        """

        def num(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        return {
            "L": self.L.tolist(), "L_tilde": self.L_tilde.tolist(),
            "well_posed": self.well_posedness.well_posed,
            "min_principal_minor": self.well_posedness.min_minor,
            "sector_margin": num(self.sector_margin.value),
            "sector_margin_frequency": num(self.sector_margin_frequency),
            "circle_certified": self.circle_certified,
            "gamma_margin": self.gamma_margin.value,
            "gamma_margin_frequency": self.gamma_margin_frequency,
            "h2_bound": self.h2_bound.value, "h2_norm": self.h2_norm,
            "deficit_h2_norm": self.deficit_h2_norm, "verified": self.verified,
            "certificates": {
                k: (getattr(self, k).certificate.as_dict()
                    if getattr(self, k).certificate else None)
                for k in ("sector_margin", "gamma_margin", "h2_bound")},
        }


def analyse_feedthrough(loop: AWLoop, L: ArrayLike | None, L_tilde: ArrayLike | None,
                        Qc: ArrayLike | None = None, Rc: ArrayLike | None = None, *,
                        options: SolverOptions | None = None) -> FeedthroughAnalysis:
    """κ*, Table I's γ, the H2 bound, each with its twin, for the pair (L, L̃).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None
        The AW gain (n_c × m); ``None``: 0.
    L_tilde : array_like or None
        The feedthrough gain (m × m); ``None``: 0. ``I + L̃`` must be a P-matrix.
    Qc : array_like or None, optional
        Weight of the controller states (n_c × n_c, symmetric positive definite; a vector:
        its diagonal; ``None``: I), eq. (13).
    Rc : array_like or None, optional
        Weight of the dead-zone input (m × m, likewise), eq. (13).
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).

    Returns
    -------
    FeedthroughAnalysis
        Every figure with its certificate and its twin, and the well-posedness of L̃.

    Raises
    ------
    AWInputError
        Malformed gains or weights, or an ill-posed algebraic loop.
    LMIInfeasibleError
        The H2 bound is not certified (κ* and γ are reported as 0 instead).
    """
    Lv = loop.gain(L)
    Lt = check_well_posed(L_tilde, loop.m)
    sm = sector_margin_ft(loop, Lv, Lt, options=options)
    circle_ok = bool(sm.verified and sm.value > 1.0) or (
        sm.value > 1.0 - 1e-3
        and lure_circle_certificate(_ft(loop, Lv, Lt).lure, options=options) is not None)
    ft = _ft(loop, Lv, Lt, balanced=False)
    return FeedthroughAnalysis(
        L=Lv, L_tilde=Lt, well_posedness=well_posedness(Lt),
        sector_margin=sm, sector_margin_frequency=sector_margin_frequency(ft.lure).value,
        circle_certified=circle_ok,
        gamma_margin=allowable_uncertainty_ft(loop, Lv, Lt, options=options),
        gamma_margin_frequency=allowable_uncertainty_frequency_ft(ft).value,
        h2_bound=h2_bound_ft(loop, Lv, Lt, Qc, Rc, options=options),
        h2_norm=h2_norm_ft(loop, Lv, Lt, Qc, Rc),
        deficit_h2_norm=deficit_h2_norm(loop, Lv, Lt, Qc, Rc))
