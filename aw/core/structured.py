"""Structured actuator uncertainty: a diagonal Δ̃, one block per actuator channel, with
constant diagonal D-scales, in analysis and design.

For a diagonal ``Δ̃ = diag(δ_1, …, δ_m1)`` with ‖δ_i‖∞ < γ every diagonal ``D ≻ 0`` commutes
with Δ̃, so the norm bound (19) may be weighted channel by channel,
``∫ (γ² z1ᵀ D z1 − w1ᵀ D w1) dt ≥ 0``. Added to the sector term (18) this is the multiplier
(20) with a D-scaled uncertainty block; the congruence ``diag(X, S, V)`` of the X-form puts
``S = D⁻¹`` into the first LMI of (22) (``aw.core.lmi.conditions.robust_lmi`` with ``S``)::

    [[X Aᵀ + A X,  B1 S,  B2 V + X C2ᵀ K,  X C1ᵀ ],
     [    *     ,  −S,      S D21ᵀ K    ,   0    ],
     [    *     ,   *,        −2V       ,   0    ],
     [    *     ,   *,         *        , −γ_Δ S ]] ≺ 0,   X ≻ 0,   γ_Δ = 1/γ²

(book appendix, :ref:`app-multiplier`; V = I is the paper's sector weight). It is linear in
(X, S, V) for fixed γ_Δ and in (X, γ_Δ) for fixed S, but γ_Δ·S is bilinear: the largest γ
over all diagonal S ≻ 0 is a generalised-eigenvalue problem, solved here as the root of a
probe over γ, one SDP per probe (``structured_margin``). S = I is the paper's (21)–(22), so the
structured γ is never below the paper's. For fixed S the LMI is exact (KYP lemma), which
gives its frequency-domain twin ``allowable_uncertainty_frequency(lp, D=S⁻¹)``.

The design (``structured_design``) is the D–L iteration: for fixed S the robust design (22)
is convex in (X, L, γ_Δ) (``aw.core.synthesis.robust_design(..., dscale=)``); for fixed L the
scaling comes from ``structured_margin``; neither step can raise the design objective.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from types import SimpleNamespace

import control
import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike

from aw.core.analysis import GAMMA_SQ_CAP, MULTIPLIERS
from aw.core.frequency import (
    allowable_uncertainty_frequency,
    frequency_grid,
    frequency_response,
)
from aw.core.lmi import Certificate, LMIProblem, SolverOptions
from aw.core.lmi import conditions as lmis
from aw.core.lmi.h2 import check_h2_form
from aw.core.loop import AWLoop, LureLoop
from aw.core.scaling import time_scaled_system
from aw.core.synthesis import Design, nominal_design, robust_design
from aw.errors import AWInputError, LMIInfeasibleError, NumericalTroubleError

__all__ = ["StructuredMargin", "structured_cap", "structured_design", "structured_margin"]

#: the largest γ any problem here reports: γ² is capped at ``GAMMA_SQ_CAP`` as in aw.core.analysis
GAMMA_CAP = float(np.sqrt(GAMMA_SQ_CAP))


@dataclass(frozen=True, eq=False)
class StructuredMargin:
    """The largest γ certified by the D-scaled robust LMI (22) for a diagonal Δ̃.

    Attributes
    ----------
    value : the largest certified γ: every ``Δ̃ = diag(δ_i)`` with ‖δ_i‖∞ < γ (with a weight:
        every ``Δ_act = I + δ W``, ``δ = diag(δ_i)``) is certified with the saturation;
        0 when nothing is certified.
    dscale : the scaling ``S = D⁻¹`` (m1 × m1 diagonal) at which ``value`` is certified.
        With the paper's multiplier the sector weight is fixed to I, so the size of S
        matters (it trades the norm bound against the sector term) and S is returned *as
        found*, not normalised: the twin is ``allowable_uncertainty_frequency(lp,
        D=inv(dscale))``. With the relaxed multiplier the LMI is homogeneous in (X, S, V),
        and S and V are both divided by ``S[0, 0]`` (so ``S[0, 0] = 1``); the twin then also
        takes ``W=inv(sector_weight)``.
    certificate : the numpy re-check of the LMI at ``value`` (``None`` when nothing is
        certified).
    note : how the value was found (final bracket, number of SDPs) or why nothing was.
    paper : the γ of the same LMI with S = I (the paper's, or the relaxed multiplier's,
        figure), or ``None`` when the search started from another scaling.
    upper : the upper end of the final bracket: no diagonal S certifies it by the probe
        there (t > 0 at the solver's optimum within the box, or the solver's infeasibility
        verdict — not a proof), or the cap ``structured_cap``, which is one.
    sector_weight : the relaxed multiplier ``V = W⁻¹`` (m × m diagonal); ``None`` for the
        paper's multiplier (V = I).
    solves : the number of SDPs solved.
    """

    value: float
    dscale: np.ndarray
    certificate: Certificate | None
    note: str = ""
    paper: float | None = None
    upper: float = float("inf")
    sector_weight: np.ndarray | None = None
    solves: int = 0

    @property
    def verified(self) -> bool:
        """Whether ``value`` is certified: a certificate exists and its re-check passed.

        Returns
        -------
        bool
            ``False`` when nothing was certified (``value`` 0).
        """
        return self.certificate is not None and self.certificate.verified


@dataclass(frozen=True, eq=False)
class _Point:
    """A certified γ at a scaling S (and sector weight V, relaxed multiplier only)."""

    gamma: float
    S: np.ndarray
    V: np.ndarray | None
    certificate: Certificate | None


def _diag(d: ArrayLike, m: int, name: str) -> np.ndarray:
    a = np.asarray(d, dtype=float)
    if a.ndim == 2:
        if a.shape != (m, m) or np.any(a != np.diag(np.diag(a))):
            raise AWInputError(f"{name} must be a diagonal {m}×{m} matrix or {m} numbers")
        a = np.diag(a)
    a = a.reshape(-1)
    if a.size != m or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise AWInputError(f"{name} must be {m} finite positive numbers, got {d!r}")
    return np.diag(a)


def structured_cap(lp: LureLoop, grid: np.ndarray | None = None) -> float:
    """An upper bound on every γ that a diagonal-Δ̃ certificate of the loop ``lp`` can give.

    A certificate for the sector [0, K] covers the zero nonlinearity, so the unsaturated loop
    must be stable for every ``Δ̃ = diag(δ_i)`` with ‖δ_i‖∞ < γ, hence
    ``γ ≤ 1 / sup_ω μ(G(jω))`` with ``G = C1 (sI − A)⁻¹ B1``. The structured singular value
    of the diagonal structure is at least the spectral radius ρ(G) (take Δ̃ = δ I) and every
    |G_ii| (one channel alone), so ``γ ≤ 1 / sup_ω max(ρ(G), max_i |G_ii|)``. The supremum is
    taken on a grid, which can only underestimate it, so the returned value stays an upper
    bound. At most ``√GAMMA_SQ_CAP``.

    Parameters
    ----------
    lp : LureLoop
        The Lur'e loop with its uncertainty channel (A Hurwitz, numeric; m1 × m1 from w1 to
        z1), e.g. ``AWLoop.lure(L)``.
    grid : numpy.ndarray, optional
        Frequencies [rad/s]; default ``frequency_grid(lp.A)``.

    Returns
    -------
    float
        The bound on γ, in (0, ``GAMMA_CAP``].

    Examples
    --------
    >>> from aw.core.loop import assemble_loop
    >>> loop = assemble_loop(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
    ...                      ([[-2.0]], [[1.0]], [[1.0]], [[0.0]]))
    >>> 0 < structured_cap(loop.lure(None)) <= GAMMA_CAP
    True
    """
    grid = frequency_grid(lp.A) if grid is None else grid
    G = frequency_response(lp.A, lp.B1, lp.C1, grid)
    rho = np.abs(np.linalg.eigvals(G)).max(axis=1)
    diag = np.abs(np.diagonal(G, axis1=1, axis2=2)).max(axis=1)
    peak = float(np.maximum(rho, diag).max())
    return GAMMA_CAP if peak * GAMMA_CAP <= 1.0 else 1.0 / peak


def _add_robust(prob: LMIProblem, lp: LureLoop, gd, relaxed: bool, S: np.ndarray | None,
                label: str) -> None:
    """The D-scaled robust LMI of (22) with X ≻ 0 on ``prob`` (S a variable ``s`` when
    ``None``; γ_Δ the variable ``gamma_Delta`` when ``gd`` is ``None``)."""

    def F(v, o):
        g = v.gamma_Delta if gd is None else gd
        Sv = o.diag(v.s) if S is None else S
        # at a fixed γ_Δ the norm-bound block is scaled to −S (an exact congruence)
        t = 1.0 if gd is None else 1.0 / float(np.sqrt(gd))
        return lmis.robust_lmi(lp, v.X, g, o.bmat, o.diag(v.v) if relaxed else None, S=Sv,
                               t=t)

    prob.add(label, F)
    prob.add("X > 0", lambda v, o: v.X, ">0")
    if S is None:  # S ≻ 0 follows from the (2, 2) block −S ≺ 0: re-checked, not imposed
        prob.add("S = D^-1 > 0", lambda v, o: o.diag(v.s), ">0", imposed=False, strict=False)
    if relaxed:
        prob.bound(lambda v, d: [v.v >= d])
        prob.add("V = W^-1 > 0", lambda v, o: o.diag(v.v), ">0", imposed=False)


def _fixed(lp: LureLoop, S: np.ndarray, relaxed: bool, options: SolverOptions | None,
           ) -> _Point:
    """The exact LMI γ with S fixed (V free for the relaxed multiplier): minimise γ_Δ
    subject to the D-scaled robust LMI, as ``aw.core.analysis.lure_allowable_uncertainty`` with
    ``dscale=S`` (γ² capped at ``GAMMA_SQ_CAP``); γ = 0 when infeasible."""
    prob = LMIProblem("robust stability (21), D-scaled, S fixed")
    prob.symmetric("X", lp.n)
    prob.scalar("gamma_Delta")
    if relaxed:
        prob.vector("v", lp.m)
    _add_robust(prob, lp, None, relaxed, S, "D-scaled robust LMI of (22), L and S fixed")
    prob.bound(lambda v, d: [v.gamma_Delta >= 1.0 / GAMMA_SQ_CAP])
    prob.add("gamma_Delta > 0", lambda v, o: v.gamma_Delta, ">0", imposed=False, strict=False,
             scalar=True)
    prob.minimise(lambda v: v.gamma_Delta)
    try:
        # one strictness: at a scaling where (22) holds for no γ the solver fails rather
        # than reporting infeasibility, and a larger δ would not change that
        sol = prob.solve(options, escalate=False)
    except LMIInfeasibleError:
        return _Point(0.0, S, None, None)
    gd = float(sol.values.gamma_Delta)
    V = np.diag(sol.values.v) if relaxed else None
    return _Point(float(1.0 / np.sqrt(gd)) if gd > 0 else 0.0, S, V, sol.certificate)


#: the box of the margin probe: trace X ≤ PROBE_BOUND · n and S, V ⪯ PROBE_BOUND · I. On the
#: balanced loop in its own time the certificates have entries of order one; the box only
#: keeps the probe bounded where no scaling certifies γ (there an unbounded feasibility
#: problem left the solver without a verdict: status "NumericalError")
PROBE_BOUND = 1e3


@dataclass(frozen=True, eq=False)
class _Probe:
    """The margin probe at γ: t = the least λ_max of the D-scaled LMI over the box."""

    gamma: float
    t: float
    X: np.ndarray
    S: np.ndarray
    V: np.ndarray | None


def _feasibility(lp: LureLoop, gamma: float, relaxed: bool) -> LMIProblem:
    """The D-scaled LMI at γ as a feasibility problem in (X, S[, V]): the certificate that a
    probe's point is re-checked against."""
    prob = LMIProblem("D-scaled robust stability (21) at fixed γ")
    prob.symmetric("X", lp.n)
    prob.vector("s", lp.m1)
    if relaxed:
        prob.vector("v", lp.m)
    _add_robust(prob, lp, 1.0 / gamma**2, relaxed, None, "D-scaled robust LMI of (22), "
                "L and γ fixed")
    return prob


def _certified(lp: LureLoop, p: _Probe, relaxed: bool, options: SolverOptions | None,
               ) -> _Point | None:
    """The probe's point as a certificate of its γ (its LMI re-checked in numpy), or
    ``None``."""
    values = SimpleNamespace(X=p.X, s=p.S.diagonal().copy())
    if relaxed:
        values.v = p.V.diagonal().copy()
    sol = _feasibility(lp, p.gamma, relaxed).recheck(values, options)
    return None if sol is None else _Point(p.gamma, p.S, p.V, sol.certificate)


def _probe(lp: LureLoop, gamma: float, relaxed: bool, options: SolverOptions | None,
           ) -> _Probe | None:
    """Whether some diagonal scaling certifies γ, by one SDP, with the point found.

    With the paper's multiplier the LMI is affine but not homogeneous in (X, S): where no
    scaling certifies γ its feasibility problem has no interior and no bounded infeasibility
    certificate near the boundary, and the solver stops without a verdict (status
    "NumericalError"). So the probe is ``min t`` subject to LMI ⪯ t I over X ≻ 0 and
    S ⪰ 0 in the box of ``PROBE_BOUND``, always feasible and bounded: t < 0 where some
    scaling certifies γ, t > 0 where none does within the box, and t(γ) steers the search.
    With the relaxed multiplier the LMI is homogeneous in (X, S, V), t would only have a
    sign, and its feasibility problem is solved as it is (t = −1 when it is solved, +1 when
    the solver reports infeasibility). The point is a certificate only once ``_certified``
    re-checks it. ``None`` when the solver fails."""
    if relaxed:
        try:
            sol = _feasibility(lp, gamma, relaxed).solve(options, escalate=False)
        except LMIInfeasibleError:
            return _Probe(gamma, 1.0, np.zeros((lp.n, lp.n)), np.zeros((lp.m1, lp.m1)), None)
        except NumericalTroubleError:
            return None
        return _Probe(gamma, -1.0, sol.values.X, np.diag(sol.values.s),
                      np.diag(sol.values.v))
    prob = LMIProblem("D-scaled robust stability (21), margin probe at fixed γ")
    prob.symmetric("X", lp.n)
    prob.vector("s", lp.m1)
    prob.scalar("t")

    def F(v, o):
        # at a fixed γ_Δ the norm-bound block is scaled to −S (an exact congruence, t = γ)
        M = lmis.robust_lmi(lp, v.X, 1.0 / gamma**2, o.bmat, None, S=o.diag(v.s), t=gamma)
        return M - v.t * np.eye(M.shape[0])

    prob.add("D-scaled robust LMI of (22) − t I, L and γ fixed", F)
    prob.add("X > 0", lambda v, o: v.X, ">0")
    prob.bound(lambda v, d: [cp.sum(cp.diag(v.X)) <= PROBE_BOUND * lp.n, v.s >= 0,
                             v.s <= PROBE_BOUND])
    prob.minimise(lambda v: v.t)
    try:
        sol = prob.solve(options, escalate=False)
    except (LMIInfeasibleError, NumericalTroubleError):
        return None
    return _Probe(gamma, float(sol.values.t), sol.values.X,
                  np.diag(np.maximum(sol.values.s, 0.0)), None)


def _twin(lp: LureLoop, grid: np.ndarray, p: _Point | _Probe) -> float:
    """The frequency-domain γ at the scaling of ``p``: exact for fixed (S, V) up to the grid."""
    W = None if p.V is None else np.linalg.inv(p.V)
    return allowable_uncertainty_frequency(lp, grid, D=np.linalg.inv(p.S), W=W).value


def structured_margin(loop: AWLoop, L: ArrayLike | None, *,
                      weight: control.StateSpace | None = None, multiplier: str = "paper",
                      options: SolverOptions | None = None, rtol: float = 1e-4,
                      start: ArrayLike | None = None, max_solves: int = 15,
                      ) -> StructuredMargin:
    """The largest γ that the D-scaled robust LMI (22) certifies for a diagonal Δ̃, L fixed.

    The robust condition (21) with the multiplier (20), whose norm bound (19) is weighted by
    a constant diagonal ``D = S⁻¹`` (one entry per actuator channel; it commutes with the
    diagonal Δ̃), is required feasible for ``γ_Δ = 1/γ²`` with some diagonal S ≻ 0
    (``aw.core.lmi.conditions.robust_lmi``; book appendix, :ref:`app-multiplier`). γ_Δ·S is
    bilinear, so γ is found as the root of a probe over γ, one SDP in (X, S) (and V for the
    relaxed multiplier) per probe (``_probe``: with the paper's multiplier the least λ_max
    t(γ) of the LMI over a box, with the relaxed one its feasibility), on the balanced loop
    in its own time, ``loop.balanced.scaled.lure(L)`` (``.with_weight(weight)`` with a
    weight):

    1. the lower end is the exact γ of the LMI with S fixed at ``start`` — by default
       S = I, the paper's γ of Table I, so the structured γ is never below it;
    2. the upper end is ``structured_cap`` (no diagonal-Δ̃ certificate exceeds it);
    3. the first probe is just above the lower end (it closes the bracket at once where
       ``start`` is already the best scaling); then geometric bisection until t is known at
       both ends, then the Illinois method on t(log γ) (paper's multiplier; bisection for
       the relaxed one, whose probe gives a sign only);
    4. the value is the largest of: the γ of ``start``, the largest probed γ whose point
       re-checks in numpy as a certificate of the feasibility LMI, and the exact LMI γ with
       S fixed at the scaling of the probes whose frequency-domain twin
       ``allowable_uncertainty_frequency(loop.lure(L), D=inv(dscale))`` is largest.

    The search stops when the bracket is narrower than ``rtol`` (relative) or after
    ``max_solves`` SDPs; the note says which.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None
        The AW gain, n_c × m (``None``: no AW).
    weight : control.StateSpace, optional
        A stable m × m weight W(s): the description ``Δ_act = I + δ W`` with
        ``δ = diag(δ_i)``, ‖δ_i‖∞ < γ (``LureLoop.with_weight``).
    multiplier : str, optional
        ``"paper"`` (default; sector weight I, as in (20)) or ``"relaxed"`` (a free diagonal
        sector weight too).
    options : aw.core.lmi.SolverOptions, optional
        Solver settings (``None``: the defaults).
    rtol : float, optional
        Relative width of the final bracket on γ (default 1e-4).
    start : array_like, optional
        The initial diagonal scaling S (m1 positive numbers or an m1 × m1 diagonal matrix);
        ``None``: S = I, and ``paper`` of the result is the γ with S = I.
    max_solves : int, optional
        Budget of SDPs of the search (at least 3; default 15).

    Returns
    -------
    StructuredMargin
        ``value`` 0 and no certificate when no γ was certified with any scaling.

    Raises
    ------
    AWInputError
        A bad ``multiplier``, ``rtol``, ``max_solves`` or ``start``, a malformed L, or a
        weight that is not stable, continuous-time and m × m.

    Examples
    --------
    >>> from aw.examples import distillation_loop
    >>> from aw.core.synthesis import robust_design
    >>> loop = distillation_loop()
    >>> sm = structured_margin(loop, robust_design(loop).L)
    >>> sm.verified, sm.value >= sm.paper
    (True, True)
    """
    if multiplier not in MULTIPLIERS:
        raise AWInputError(f"multiplier must be 'paper' or 'relaxed', got {multiplier!r}")
    if not (isinstance(rtol, float | int) and rtol > 0):
        raise AWInputError(f"rtol must be a positive number, got {rtol!r}")
    if not (isinstance(max_solves, int) and max_solves >= 3):
        raise AWInputError(f"max_solves must be an integer ≥ 3, got {max_solves!r}")
    relaxed = multiplier == "relaxed"
    Lv = loop.gain(L)
    lp = loop.balanced.scaled.lure(Lv)  # γ does not depend on the unit of time
    if weight is not None:
        lp = lp.with_weight(time_scaled_system(weight, loop.balanced.omega))
    S0 = np.eye(lp.m1) if start is None else _diag(start, lp.m1, "start")
    grid = frequency_grid(lp.A, 600)

    # certified, S fixed; where the exact twin at S0 finds the paper's condition violated for
    # every γ > 0, no certificate with S0 exists (up to the grid) and none is sought (the
    # relaxed multiplier's V is free: its twin at V = I decides nothing)
    twin0 = 1.0 if relaxed else _twin(lp, grid, _Point(0.0, S0, None, None))
    best = _fixed(lp, S0, relaxed, options) if twin0 > 0 else _Point(0.0, S0, None, None)
    solves = 1 if twin0 > 0 else 0
    paper = best.gamma if start is None else None
    hi = max(structured_cap(lp, grid), best.gamma)
    lo = best.gamma  # the lower end of the bracket

    probes: list[_Probe] = []

    def probe(g: float) -> _Probe | None:
        nonlocal solves
        solves += 1
        found = _probe(lp, g, relaxed, options)
        if found is not None:
            probes.append(found)
        return found

    # fa < 0 < fb: the t's at the ends lo, hi of the bracket (None: not probed there)
    fa: float | None = None
    fb: float | None = None
    if lo > 0:
        # just above the γ of S0: when S0 is (nearly) the best scaling, this closes the
        # bracket at once
        first = probe(min(lo * (1.0 + rtol), hi))
        if first is None or first.t >= 0:
            hi = min(hi, lo * (1.0 + rtol))
        else:
            lo, fa = first.gamma, first.t
    else:  # nothing at S0: a first γ below the cap with t < 0, by decades
        g = hi
        for _ in range(4):
            g /= 10.0
            first = probe(g)
            if first is not None and first.t < 0:
                lo, fa = g, first.t
                break
            hi, fb = g, None if first is None else first.t
        else:
            return StructuredMargin(0.0, S0, None, paper=paper, upper=hi, solves=solves,
                                    note=f"no γ ≥ {g:.3g} certified with any diagonal scaling")
    # the root of t(γ) in log γ: bisection until both ends have a t, then Illinois (regula
    # falsi that halves the t kept at an end the iteration does not move from), which
    # converges superlinearly (paper's multiplier)
    side = 0
    while hi > lo * (1.0 + rtol) and solves < max_solves - 1:
        g = float(np.sqrt(lo * hi))
        # the relaxed probe's t is only a sign: bisection
        if fa is not None and fb is not None and not relaxed:
            xa, xb = np.log(lo), np.log(hi)
            g_rf = float(np.exp((xa * fb - xb * fa) / (fb - fa)))
            g = g_rf if lo < g_rf < hi else g
        found = probe(g)
        if found is None:  # no verdict: an upper end without a t
            hi, fb, side = g, None, 0
        elif found.t >= 0:
            hi, fb = g, found.t
            if side == 1 and fa is not None:
                fa *= 0.5
            side = 1
        else:
            lo, fa = g, found.t
            if side == -1 and fb is not None:
                fb *= 0.5
            side = -1
    reached = hi <= lo * (1.0 + rtol)

    # the certificates: the largest probed γ whose point re-checks, and the exact γ of the
    # LMI with S fixed at the scaling whose frequency twin (exact for a fixed S up to the
    # grid) is largest
    found = sorted((p for p in probes if p.t < 0 and p.S.diagonal().min() > 0),
                   key=lambda p: -p.gamma)
    candidates = [best]
    for p in found:
        point = _certified(lp, p, relaxed, options)
        if point is not None:
            candidates.append(point)
            break
    best = max((p for p in candidates if p.certificate is not None), key=lambda p: p.gamma,
               default=best)
    if found:
        twins = [(_twin(lp, grid, p), p) for p in found]
        g_twin, at = max(twins, key=lambda tp: tp[0])
        if g_twin > best.gamma * (1.0 + rtol):  # only where it can raise the value
            final = _fixed(lp, at.S, relaxed, options)
            solves += 1
            if final.certificate is not None and final.gamma > best.gamma:
                best = final
    S, V = best.S, best.V
    if relaxed and V is not None:  # homogeneous in (X, S, V): normalise S[0, 0] = 1
        c = float(S[0, 0])
        S, V = S / c, V / c
    upper = max(hi, best.gamma)
    note = (f"root of the D-scaled LMI's margin over γ: final bracket "
            f"[{best.gamma:.6g}, {upper:.6g}]"
            f"{'' if reached else f' (stopped at the budget of {max_solves} SDPs)'}, "
            f"{solves} SDPs")
    return StructuredMargin(best.gamma, S, best.certificate, note=note, paper=paper,
                            upper=upper, sector_weight=V, solves=solves)


def _first_design(loop: AWLoop, Qc, Rc, kw: dict, options: SolverOptions | None,
                  ) -> tuple[Design, np.ndarray | None]:
    """Step 0 of the D–L iteration: the paper's robust design (22) (S = I). When (22) is
    infeasible with S = I — as whenever no static gain reaches a small-gain margin above 1
    (book appendix, :ref:`app-multiplier`) — a D-scaled design may still be feasible; its
    scaling is then taken from the nominal gain of (14): the S of ``structured_margin``
    with the paper's multiplier, else the relaxed multiplier's pair (S, V) rescaled by
    1/max(V) (a heuristic start; the design is certified by its own LMI either way).
    Returns the design and the scaling it used (``None``: S = I)."""
    try:
        return robust_design(loop, Qc, Rc, **kw), None
    except LMIInfeasibleError as exc:
        first = exc
    try:
        nominal = nominal_design(loop, Qc, Rc, options=options, h2_form=kw["h2_form"])
    except LMIInfeasibleError:
        raise first from None
    for multiplier in MULTIPLIERS:
        sm = structured_margin(loop, nominal.L, weight=kw["weight"], multiplier=multiplier,
                               options=options)
        if sm.value <= 0:
            continue
        S = sm.dscale if sm.sector_weight is None else sm.dscale / sm.sector_weight.max()
        try:
            return robust_design(loop, Qc, Rc, dscale=np.diag(S), **kw), S
        except LMIInfeasibleError:
            continue
    raise LMIInfeasibleError(f"{first}; nor with the D-scalings found for the nominal gain "
                             "(14)") from None


def structured_design(loop: AWLoop, Qc: ArrayLike | None = None, Rc: ArrayLike | None = None,
                      *, alpha: tuple[float, float] = (1.0, 1.0),
                      weight: control.StateSpace | None = None, iterations: int = 4,
                      options: SolverOptions | None = None, h2_form: str = "gramian",
                      tol: float = 1e-4) -> tuple[Design, StructuredMargin]:
    """The robust AW gain of (22) for a diagonal Δ̃ by D–L iteration over constant D-scales.

    Step 0 is the paper's robust design (22) (S = I; when that is infeasible, the D-scaled
    design at the scaling found for the nominal gain of (14)). Then, alternately,

    (a) analysis: ``structured_margin`` of the current gain L_k, starting from the scaling
        its design used, gives the structured γ_k and the scaling S_k;
    (b) design: ``aw.core.synthesis.robust_design(..., dscale=diag(S_k))``, the D-scaled (22),
        convex in (X, L, γ_Δ and the H2 variables) for fixed S.

    Each gain is scored by the objective that (22) minimises,
    ``J = α1 γ_Δ + α2 γ_p²`` with ``γ_Δ = 1/γ_k²`` from its structured (analysis) γ and γ_p
    its certified H2 bound (γ_p instead of γ_p² with ``h2_form="paper"``). J cannot rise
    (up to the solver's accuracy): (a) only raises γ_k for the same L, and in (b) the
    previous (L_k, S_k, γ_k) is a feasible point. The iteration keeps the gain with the
    smallest J and stops after ``iterations`` D-scaled designs or when J improves by less
    than ``tol`` (relative). The stopping rule is on J rather than on γ alone because J is
    what the iteration is guaranteed to improve — with α2 > 0 a step may trade some γ for a
    smaller γ_p; for α2 = 0 the two rules coincide.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    Qc, Rc : array_like, optional
        Weights of eq. (13) (``None``: identity; a vector: its diagonal).
    alpha : tuple of float, optional
        (α1, α2) ≥ 0 of (22), not both zero; default (1, 1).
    weight : control.StateSpace, optional
        A stable m × m weight W(s) (``Δ_act = I + δ W``, δ diagonal).
    iterations : int, optional
        The number of D-scaled designs after step 0 (≥ 0; default 4).
    options : aw.core.lmi.SolverOptions, optional
        Solver settings (``None``: the defaults).
    h2_form : str, optional
        ``"gramian"`` (default) or ``"paper"``, as for ``aw.core.synthesis.robust_design``.
    tol : float, optional
        Relative improvement of J below which the iteration stops (default 1e-4).

    Returns
    -------
    (design, margin) : tuple of (Design, StructuredMargin)
        The best design (verified by its own certificate; its ``gamma_certified`` is the γ
        of its design LMI at the scaling it used) and the ``structured_margin`` analysis of
        its gain (``margin.value ≥ gamma_certified``).

    Raises
    ------
    LMIInfeasibleError
        Neither (22) with S = I nor the D-scaled start is feasible.
    AWInputError
        A bad ``iterations`` or ``h2_form``, or bad weights, ``alpha`` or ``weight``.
    """
    if not (isinstance(iterations, int) and iterations >= 0):
        raise AWInputError(f"iterations must be a non-negative integer, got {iterations!r}")
    check_h2_form(h2_form)
    # the design steps by the SDP, at the strictness of the analyses they alternate with (a
    # constructed certificate's smaller δ would put a design's γ above its own analysis)
    kw = dict(alpha=alpha, options=options, h2_form=h2_form, weight=weight, solve_by="sdp")
    d, S_used = _first_design(loop, Qc, Rc, kw, options)
    a1, a2 = d.alpha

    def score(design: Design, margin: StructuredMargin) -> float:
        gd = np.inf if margin.value <= 0 else 1.0 / margin.value**2
        hp = design.h2_bound**2 if h2_form == "gramian" else design.h2_bound
        return a1 * gd + a2 * hp

    sm = structured_margin(loop, d.L, weight=weight, options=options, start=S_used)
    best = (score(d, sm), d, sm, 0)
    history = [f"0: γ = {sm.value:.6g}, γ_p = {d.h2_bound:.6g}"]
    for k in range(1, iterations + 1):
        S = sm.dscale
        try:
            dk = robust_design(loop, Qc, Rc, dscale=np.diag(S), **kw)
        except LMIInfeasibleError:  # e.g. a failed re-check: keep what is certified
            history.append(f"{k}: design not certified")
            break
        smk = structured_margin(loop, dk.L, weight=weight, options=options, start=S)
        Jk = score(dk, smk)
        history.append(f"{k}: γ = {smk.value:.6g}, γ_p = {dk.h2_bound:.6g}")
        improved = Jk < best[0] * (1.0 - tol)
        if Jk < best[0]:
            best = (Jk, dk, smk, k)
        sm = smk
        if not improved:
            break
    _, d, sm, k = best
    d = replace(d, method=f"robust (22), D-scaled by D–L iteration (step {k})")
    sm = replace(sm, note=f"{sm.note}; D–L iteration {'; '.join(history)}")
    return d, sm
