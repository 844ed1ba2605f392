"""Analysis of a given AW gain L (L = 0: no anti-windup) by LMIs, with numpy re-checks.

* ``sector_margin``: the circle criterion (11) — the largest κ for which the loop is certified
  for the sector [0, κK]; κ > 1 certifies global stability with the saturation.
* ``allowable_uncertainty``: the largest γ for which (21) holds with L fixed, i.e. stability
  for every ``Δ_act = I + Δ̃`` with ‖Δ̃‖∞ < γ (eq. 19) — the figure of Table I (multiplier 20),
  or with the relaxed multiplier of NOTES §3 (free diagonal weight on the sector term).
* ``h2_bound``: the smallest γ of the H2 part of (14) with L fixed (≥ ‖T_{zp,w1}‖₂, and equal
  to it in the limit, NOTES §2).
* ``analyse``: all three plus ``control.h2norm`` and the frequency-domain twins.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike

from aw import conditions
from aw.errors import AWInputError, CertificateError, LMIInfeasibleError
from aw.frequency import (
    _extremum,
    allowable_uncertainty_frequency,
    frequency_grid,
    frequency_response,
    sector_margin_frequency,
)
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
from aw.synthesis import H2Part
from aw.system import LoopData, mismatch_system, weight_matrix

__all__ = [
    "Analysis",
    "Margin",
    "allowable_uncertainty",
    "analyse",
    "circle_certificate",
    "h2_bound",
    "sector_margin",
    "small_gain_margin",
]

#: γ² is capped here so that an (almost) unconstrained problem stays bounded.
GAMMA_SQ_CAP = 1e8


@dataclass(frozen=True)
class Margin:
    """A certified scalar and its certificate (``None`` when nothing could be certified)."""

    value: float
    certificate: Certificate | None
    note: str = ""

    @property
    def verified(self) -> bool:
        return self.certificate is not None and self.certificate.verified


def _circle_problem(loop: LoopData, Lv: np.ndarray, delta: float, t_fixed: float | None):
    n, m = loop.n, loop.m
    X = cp.Variable((n, n), symmetric=True, name="X")
    t = cp.Variable(name="t") if t_fixed is None else t_fixed
    F = conditions.circle_lmi(loop, X, Lv, cp.bmat, t)
    return X, t, [sym(F) << -delta * np.eye(n + m)]


def _circle_certificate(loop, Lv, Xv, tv, delta, solver, status, elapsed) -> Certificate:
    checks = [check_negative(f"circle LMI of (14), sector [0, K/{tv:.6g}]",
                             conditions.circle_lmi(loop, Xv, Lv, np.block, tv), delta),
              check_positive("X > 0", Xv, 0.0)]
    return certify("circle criterion (11)", solver, status, elapsed, delta, checks)


def circle_certificate(loop: LoopData, L: ArrayLike | None = None, *, solver: str = "clarabel",
                       strictness: float | None = None) -> Certificate | None:
    """Feasibility of the circle LMI of (14) for the paper's sector [0, K] (t = 1) with L
    fixed: the re-checked certificate, or ``None`` when none was found."""
    Lv = loop.gain(L)
    delta = strictness_for(solver, strictness)
    work = loop.balanced.loop
    X, _, cons = _circle_problem(work, Lv, delta, 1.0)
    try:
        status, elapsed = solve("circle criterion (11)", cp.Minimize(0), cons, solver)
    except LMIInfeasibleError:
        return None
    cert = _circle_certificate(work, Lv, value(X), 1.0, delta, solver, status, elapsed)
    return cert if cert.verified else None


def sector_margin(loop: LoopData, L: ArrayLike | None = None, *, solver: str = "clarabel",
                  strictness: float | None = None, rtol: float = 1e-5) -> Margin:
    """The largest κ for which the circle criterion (11) certifies the sector [0, κK].

    κ* > 1 certifies global stability with the saturation (sector [0, K] of eq. 10). One
    SDP, minimising t = 1/κ in ``aw.conditions.circle_lmi``. When the infimum is not
    attained — κ* = 1 reached only at ω = 0, as for an integrating controller without AW —
    interior-point solvers may stop with a numerical error; κ* is then found by bisection on
    t over feasibility problems (relative tolerance ``rtol``), each re-checked in numpy, and
    the largest certified κ is returned (a lower bound of κ* within ``rtol``).
    """
    Lv = loop.gain(L)
    delta = strictness_for(solver, strictness)
    work = loop.balanced.loop  # same LMI, better-conditioned coordinates
    X, t, cons = _circle_problem(work, Lv, delta, None)
    try:
        status, elapsed = solve("circle criterion (11)", cp.Minimize(t), cons + [t >= delta],
                                solver)
        Xv, tv = value(X), float(value(t))
        cert = _circle_certificate(work, Lv, Xv, tv, delta, solver, status, elapsed)
        if cert.verified:
            return Margin(1.0 / tv, cert)
    except LMIInfeasibleError:
        pass

    def feasible(tv: float) -> Certificate | None:
        X, _, cons = _circle_problem(work, Lv, delta, tv)
        try:
            status, elapsed = solve("circle criterion (11)", cp.Minimize(0), cons, solver)
        except LMIInfeasibleError:
            return None
        cert = _circle_certificate(work, Lv, value(X), tv, delta, solver, status, elapsed)
        return cert if cert.verified else None

    hi, cert_hi = 1.0, feasible(1.0)
    while cert_hi is None and hi < 2.0**40:
        hi *= 2.0
        cert_hi = feasible(hi)
    if cert_hi is None:
        return Margin(0.0, None, note="no sector [0, κK] certified for κ ≥ 2^-40")
    lo = 0.0
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        cert = feasible(mid)
        if cert is None:
            lo = mid
        else:
            hi, cert_hi = mid, cert
    return Margin(1.0 / hi, cert_hi, note="found by bisection (infimum not attained)")


def allowable_uncertainty(loop: LoopData, L: ArrayLike | None = None, *,
                          multiplier: str = "paper", solver: str = "clarabel",
                          strictness: float | None = None) -> Margin:
    """Largest γ with (21) feasible for the fixed L: ‖Δ̃_act‖∞ < γ is then certified.

    ``multiplier="paper"`` uses (20) as printed (unit S-procedure weights; Table I) and
    solves the first LMI of (22) with L fixed, minimising γ_Δ (γ = 1/√γ_Δ) — the same
    inequality the robust design imposes. ``"relaxed"`` lets the sector term carry a free
    diagonal weight W ≻ 0 (the norm-bound weight normalised to 1; valid for decentralised
    saturation, NOTES §3), solved in the Lyapunov variable P, maximising γ². Returns value 0
    with no certificate when no γ > 0 is certified.
    """
    if multiplier not in ("paper", "relaxed"):
        raise AWInputError(f"multiplier must be 'paper' or 'relaxed', got {multiplier!r}")
    Lv = loop.gain(L)
    delta = strictness_for(solver, strictness)
    work = loop.balanced.loop  # same LMI, better-conditioned coordinates
    try:
        return with_escalating_strictness(
            lambda d: _allowable_attempt(work, Lv, multiplier, solver, d), delta)
    except CertificateError as exc:
        return Margin(0.0, None, note=str(exc))


def _allowable_attempt(loop: LoopData, Lv: np.ndarray, multiplier: str, solver: str,
                       delta: float) -> Margin:
    n, m = loop.n, loop.m
    name = f"robust stability (21), multiplier {multiplier}"
    X = cp.Variable((n, n), symmetric=True, name="X")
    g_delta = cp.Variable(name="gamma_Delta")
    v = None if multiplier == "paper" else cp.Variable(m, name="v")
    F = conditions.robust_lmi(loop, X, Lv, g_delta, cp.bmat, None if v is None else cp.diag(v))
    cons = [sym(F) << -delta * np.eye(n + 3 * m), X >> delta * np.eye(n),
            g_delta >= 1.0 / GAMMA_SQ_CAP]
    if v is not None:
        cons.append(v >= delta)
    try:
        status, elapsed = solve(name, cp.Minimize(g_delta), cons, solver)
    except LMIInfeasibleError as exc:
        return Margin(0.0, None, note=str(exc))
    Xv, gdv = value(X), float(value(g_delta))
    Vv = None if v is None else np.diag(value(v))
    checks = [check_negative(f"robust LMI of (22), L fixed, {multiplier} multiplier",
                             conditions.robust_lmi(loop, Xv, Lv, gdv, np.block, Vv), delta),
              check_positive("X > 0", Xv, delta),
              check_scalar("gamma_Delta > 0", gdv, 0.0)]
    if Vv is not None:
        checks.append(check_positive("V = W^-1 > 0", Vv, delta))
    gamma = 1.0 / np.sqrt(gdv) if gdv > 0 else 0.0
    cert = certify(name, solver, status, elapsed, delta, checks).require()
    return Margin(float(gamma), cert)


def h2_bound(loop: LoopData, L: ArrayLike | None = None, Qc: ArrayLike | None = None,
             Rc: ArrayLike | None = None, *, solver: str = "clarabel",
             strictness: float | None = None, h2_form: str = "gramian") -> Margin:
    """The smallest γ of the H2 LMIs of (14) for the fixed L: a certified ‖T_{zp,w1}‖₂ bound.

    ``h2_form`` as in ``aw.synthesis.H2Part`` (the paper's form or the Gramian form).
    """
    Lv = loop.gain(L)
    Qc_m = weight_matrix(Qc, loop.n_controller, "Qc")
    Rc_m = weight_matrix(Rc, loop.m, "Rc")
    delta = strictness_for(solver, strictness)
    work = loop.balanced.loop  # same LMIs, better-conditioned coordinates
    return with_escalating_strictness(
        lambda d: _h2_attempt(work, Lv, Qc_m, Rc_m, solver, d, h2_form), delta)


def _h2_attempt(loop: LoopData, Lv: np.ndarray, Qc_m: np.ndarray, Rc_m: np.ndarray,
                solver: str, delta: float, h2_form: str) -> Margin:
    h2 = H2Part(loop, Lv, Qc_m, Rc_m, delta, h2_form)
    status, elapsed = solve("H2 bound (14)", cp.Minimize(h2.objective), h2.constraints(), solver)
    cert = certify("H2 bound (14)", solver, status, elapsed, delta, h2.checks(Lv)).require()
    return Margin(h2.gamma(), cert)


def small_gain_margin(loop: LoopData, L: ArrayLike | None = None) -> float:
    """``1/‖C (sI − A)⁻¹ B(L)‖∞``: the largest γ for which the *unsaturated* loop with the AW
    gain L is stable for every ‖Δ̃‖∞ < γ at the controller output (small gain), computed in
    the frequency domain. No multiplier (20) certifies more (``aw.conditions.small_gain_lmi``
    is a principal submatrix of (22))."""
    Lv = loop.gain(L)
    grid = frequency_grid(loop)
    B = -loop.B(Lv)

    def sigma(w: np.ndarray) -> np.ndarray:
        G = frequency_response(loop.A, B, loop.C, w)
        return np.array([np.linalg.svd(g, compute_uv=False)[0] for g in G])

    peak = _extremum(sigma, grid, maximise=True).value
    return float("inf") if peak <= 0 else 1.0 / peak


@dataclass(frozen=True)
class Analysis:
    """Everything the study reports about one AW gain.

    ``gamma_margin`` is Table I's "allowable norm bounded actuator uncertainty" (multiplier
    20); ``*_frequency`` are the KYP twins computed without a solver.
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

    def as_dict(self) -> dict:
        out = {
            "L": self.L.tolist(),
            "circle_certified": self.circle_certified,
            "sector_margin": self.sector_margin.value,
            "sector_margin_frequency": self.sector_margin_frequency,
            "gamma_margin": self.gamma_margin.value,
            "gamma_margin_frequency": self.gamma_margin_frequency,
            "h2_bound": self.h2_bound.value,
            "h2_norm": self.h2_norm,
            "verified": bool(self.sector_margin.verified and self.h2_bound.verified
                             and (self.gamma_margin.verified or self.gamma_margin.value == 0.0)),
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
        # JSON has no infinity: an unbounded sector margin (sup λmax(KG + G*K) ≤ 0) is null
        for key in ("sector_margin", "sector_margin_frequency"):
            if not np.isfinite(out[key]):
                out[key] = None
                out[f"{key}_unbounded"] = True
        return out


def analyse(loop: LoopData, L: ArrayLike | None = None, Qc: ArrayLike | None = None,
            Rc: ArrayLike | None = None, *, relaxed: bool = False, solver: str = "clarabel",
            strictness: float | None = None) -> Analysis:
    """Analyse an AW gain: circle certificate, allowable uncertainty (Table I), H2 bound."""
    Lv = loop.gain(L)
    sm = sector_margin(loop, Lv, solver=solver, strictness=strictness)
    gm = allowable_uncertainty(loop, Lv, solver=solver, strictness=strictness)
    gr = (allowable_uncertainty(loop, Lv, multiplier="relaxed", solver=solver,
                                strictness=strictness) if relaxed else None)
    hb = h2_bound(loop, Lv, Qc, Rc, solver=solver, strictness=strictness)
    h2n = float(control.norm(mismatch_system(loop, Lv, Qc, Rc), p=2))
    # κ* ≥ 1 up to the bisection/solver tolerance is settled by the t = 1 feasibility problem
    circle_ok = bool(sm.verified and sm.value > 1.0) or (
        sm.value > 1.0 - 1e-3 and circle_certificate(loop, Lv, solver=solver,
                                                     strictness=strictness) is not None)
    return Analysis(
        L=Lv, sector_margin=sm, circle_certified=circle_ok,
        gamma_margin=gm, gamma_margin_relaxed=gr, h2_bound=hb, h2_norm=h2n,
        sector_margin_frequency=sector_margin_frequency(loop, Lv).value,
        gamma_margin_frequency=allowable_uncertainty_frequency(loop, Lv).value,
    )
