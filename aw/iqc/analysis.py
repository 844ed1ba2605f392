"""Stability and an L2-gain bound of a Lur'e system under one multiplier class: one KYP LMI.

With the filter ``ξ̇ = Aψ ξ + Bψ [p; q]`` of the multiplier (``Multiplier.filter``), the
augmented state ``X = [x; ξ]``, the input ``u = [w; f]`` and ``η = [X; u]``, the LMI is

    [[Aaᵀ P + P Aa, P Ba], [Baᵀ P, 0]] + F_IQC(multiplier) + Lzᵀ Lz − γ² Lfᵀ Lf ≺ 0

(``z = Lz η``, ``f = Lf η``; without performance f and the last two terms are dropped). By
the KYP lemma it is the frequency condition of ``aw.iqc.frequency`` for all ω ∈ [0, ∞]; with
the IQC of the multiplier valid for every τφ, τ ∈ [0, 1], the IQC theorem of Megretski and
Rantzer gives stability and ``‖z‖₂ ≤ γ ‖f‖₂``. For the sector and Popov classes the proof is a
Lyapunov function ``Xᵀ P X (+ 2 Σ λᵢ ∫₀^{vᵢ} φᵢ)`` and ``P ≻ 0`` is imposed; for Zames–Falb P
is free (its IQC is soft). Minimising γ² is linear. Book appendix, :ref:`app-iqc-kyp`.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import cvxpy as cp
import numpy as np

from aw.core.kyp import choose_route, solve_by_frequency
from aw.core.linalg import balancing_transformation
from aw.core.lmi.certificate import Certificate
from aw.core.lmi.options import SolverOptions
from aw.core.lmi.problem import LMIProblem
from aw.core.lure import LureLoop
from aw.errors import LMIInfeasibleError
from aw.iqc.frequency import TwinResult, iqc_twin
from aw.iqc.lure import io_blocks
from aw.iqc.multipliers import Multiplier

__all__ = ["IQCResult", "iqc_analysis", "iqc_problem", "kyp_maps"]

#: the name of the KYP LMI in ``iqc_problem`` (with performance)
KYP_LMI = "KYP LMI of the IQC"
#: least validity slack of the multiplier's constraints accepted (relative to its size)
VALIDITY_TOLERANCE = 1e-9
#: relative slack of the twin's gain over the LMI's bound
TWIN_TOLERANCE = 1e-6


@dataclass(frozen=True)
class IQCResult:
    """One certified analysis.

    Attributes
    ----------
    stable : the KYP LMI holds (stability of the loop for every φ of the class).
    l2_gain : the certified bound γ on the L2 gain f → z (``None`` without performance).
    verified : the numpy re-check of the LMI passed, the multiplier's constraints hold at the
        returned values (the L1 bound exactly) and the frequency twin agrees (stability
        condition negative on the grid, twin γ ≤ LMI γ).
    multiplier : the class; ``values`` the solver's variables; ``certificate`` the re-check.
    validity : least slack of the class's constraints (≥ 0 when valid).
    twin : the frequency twin at the returned multiplier.
    """

    stable: bool
    l2_gain: float | None
    verified: bool
    multiplier: Multiplier
    values: SimpleNamespace
    certificate: Certificate
    validity: float
    twin: TwinResult

    def as_dict(self) -> dict[str, Any]:
        """The command line's JSON: stable, l2_gain, verified, multiplier (+ the twin and the
        certificate).

        Returns
        -------
        dict of str to Any
            JSON-ready: ``stable``, ``l2_gain`` (``None`` without performance), ``verified``,
            ``multiplier`` (``Multiplier.describe`` at the solver's values),
            ``frequency_twin`` (``stability``, ``l2_gain``, ``omega``), ``validity_slack`` and
            ``certificate`` (``Certificate.as_dict``).
        """
        return {"stable": self.stable, "l2_gain": self.l2_gain, "verified": self.verified,
                "multiplier": self.multiplier.describe(self.values),
                "frequency_twin": {"stability": self.twin.stability,
                                   "l2_gain": self.twin.gain, "omega": self.twin.omega},
                "validity_slack": self.validity,
                "certificate": self.certificate.as_dict()}


def kyp_maps(sys: LureLoop, mult: Multiplier, performance: bool) -> SimpleNamespace:
    """The data of the KYP LMI: the augmented system ``(Aa, Ba)`` of M and the multiplier's
    filter, and the numeric selectors of η = [X; w; f] (``Lp``, ``Lq``, ``LHp``, ``LHq``,
    ``Lvdot``, ``Lz``, ``Lf``), all in balanced coordinates ``X = T X̃`` (``T`` returned).

    Parameters
    ----------
    sys : LureLoop
        The Lur'e system M, inputs [w; f], outputs [v; z].
    mult : Multiplier
        The multiplier class: its bound k (``Multiplier.k``) and its filter
        ``(Aψ, Bψ)`` (``Multiplier.filter``), whose states augment those of M.
    performance : bool
        Keep the performance input f in η (else η = [X; w] and the f columns are dropped).

    Returns
    -------
    types.SimpleNamespace
        ``Aa`` (nx, nx) and ``Ba`` (nx, nu), the augmented system in balanced coordinates;
        the selectors ``Lp``, ``Lq``, ``Lvdot`` (n_w rows each), ``Lz`` (n_z rows), ``Lf``
        (n_f rows, none without performance) and the lists ``LHp``, ``LHq`` (one (n_w,
        nx + nu) selector per pole), all with ``nx + nu`` columns; the sizes
        ``nx = n + 2 n_w · len(poles)`` and ``nu = n_w (+ n_f)``, and the (nx, nx)
        transformation ``T``.
    """
    B, _, _ = io_blocks(sys)
    D11, D12 = sys.direct()
    pt = {"Cv": np.asarray(sys.C2, dtype=float), "Cz": np.asarray(sys.C1, dtype=float),
          "Dvw": np.asarray(sys.D22, dtype=float), "Dvf": np.asarray(sys.D21, dtype=float),
          "Dzw": np.asarray(D12, dtype=float), "Dzf": np.asarray(D11, dtype=float)}
    n, nw = sys.n, sys.m
    nf = sys.n_f if performance else 0
    k = mult.k(sys)
    Aps, Bps = mult.filter(nw)
    nps = Aps.shape[0]
    Bu = B[:, :nw + nf]
    Dvu = np.hstack([k * pt["Dvw"] - np.eye(nw), k * pt["Dvf"][:, :nf]])
    Cr = np.vstack([k * pt["Cv"], np.zeros((nw, n))])
    Dr = np.vstack([Dvu, np.hstack([np.eye(nw), np.zeros((nw, nf))])])
    Aa = np.block([[sys.A, np.zeros((n, nps))], [Bps @ Cr, Aps]])
    Ba = np.vstack([Bu, Bps @ Dr])
    N = n + nps + nw + nf
    zx = np.zeros((nw, nps))
    Lp = np.hstack([k * pt["Cv"], zx, Dvu])
    Lq = np.hstack([np.zeros((nw, n + nps)), np.eye(nw), np.zeros((nw, nf))])
    LHp, LHq = [], []
    for i in range(len(mult.poles)):
        base = n + 2 * nw * i
        S = np.zeros((2 * nw, N))
        S[:, base:base + 2 * nw] = np.eye(2 * nw)
        LHp.append(S[:nw])
        LHq.append(S[nw:])
    Lvdot = np.hstack([pt["Cv"] @ sys.A, zx, pt["Cv"] @ Bu])
    Lz = np.hstack([pt["Cz"], np.zeros((sys.m1, nps)), pt["Dzw"], pt["Dzf"][:, :nf]])
    Lf = np.hstack([np.zeros((nf, N - nf)), np.eye(nf)])
    # X = T X̃ in balanced coordinates: a congruence of the LMI, which leaves its feasibility
    # and γ unchanged and keeps the solver's data well scaled
    nx = n + nps
    outs = np.vstack([Lp[:, :nx], Lq[:, :nx], Lz[:, :nx], *(x[:, :nx] for x in LHp + LHq)])
    T, _ = balancing_transformation(Aa, Ba, outs if np.any(outs) else np.eye(nx))
    Ti = np.linalg.inv(T)

    def tr(Lm: np.ndarray) -> np.ndarray:
        return np.hstack([Lm[:, :nx] @ T, Lm[:, nx:]])

    return SimpleNamespace(Aa=Ti @ Aa @ T, Ba=Ti @ Ba, Lp=tr(Lp), Lq=tr(Lq),
                           LHp=[tr(x) for x in LHp], LHq=[tr(x) for x in LHq],
                           Lvdot=tr(Lvdot), Lz=tr(Lz), Lf=Lf, nx=nx, nu=nw + nf, T=T)


def iqc_problem(sys: LureLoop, mult: Multiplier, performance: bool = False,
                ) -> LMIProblem:
    """The KYP LMI of the module docstring as an ``LMIProblem``: variables P, the
    multiplier's, and ``g`` = γ² (minimised) with performance; without performance the least
    ``s`` with ``F ⪯ s I`` for a multiplier normalised to ``Σ m0 = n_w`` (sector:
    ``Σ t = n_w``; Popov: ``Σ t + Σ λ = n_w``), the loop being certified iff ``s < 0``.

    Parameters
    ----------
    sys : LureLoop
        The Lur'e system.
    mult : Multiplier
        The multiplier class; its variables and validity constraints are declared in the
        problem (``Multiplier.declare``).
    performance : bool, default False
        Minimise the bound γ² on the L2 gain f → z (else stability only, f = 0).

    Returns
    -------
    LMIProblem
        The problem, not yet solved: ``solve(options)`` returns the values of ``P`` (nx, nx),
        the multiplier's variables and ``g`` (performance) or ``s`` (stability).

    Raises
    ------
    AWInputError
        The class is not valid for the system (``Multiplier.check``).
    """
    mult.check(sys, performance)
    maps = kyp_maps(sys, mult, performance)
    what = "L2 gain" if performance else "stability"
    prob = LMIProblem(f"IQC {what}, {mult.kind} multiplier ({mult.structure}, poles "
                      f"{list(mult.poles)})")
    prob.symmetric("P", maps.nx)
    mult.declare(prob, sys)
    Zu = np.zeros((maps.nu, maps.nu))
    Qz = maps.Lz.T @ maps.Lz
    Ef = maps.Lf.T @ maps.Lf
    if performance:
        prob.scalar("g")
    else:
        prob.scalar("s")

    def kyp(v: SimpleNamespace, ops: SimpleNamespace) -> Any:
        PA = v.P @ maps.Aa
        PB = v.P @ maps.Ba
        F = ops.bmat([[PA.T + PA, PB], [PB.T, Zu]]) + mult.quadratic_form(v, ops, maps)
        if performance:
            return F + Qz - v.g * Ef
        return F - v.s * np.eye(maps.nx + maps.nu)

    prob.add(KYP_LMI if performance else f"{KYP_LMI} − s I", kyp)
    if mult.kind in ("sector", "popov"):
        prob.add("P > 0 (Lyapunov function)", lambda v, ops: v.P, ">0")
    if performance:
        prob.minimise(lambda v: v.g)
    else:
        # stability: the least s with F ⪯ s I for a multiplier of fixed scale (F is
        # homogeneous in (P, multiplier)); a bounded problem that the solver can always
        # finish, and s < 0 is the certificate — s ≥ 0 means "not certified"
        def scale(v: SimpleNamespace) -> Any:
            if mult.kind == "zames-falb":
                return cp.sum(v.m0)
            return cp.sum(v.t) + (cp.sum(v.lam) if mult.kind == "popov" else 0)

        prob.bound(lambda v, d: [scale(v) == sys.m, v.s >= -1.0])
        prob.minimise(lambda v: v.s)
    return prob


def iqc_analysis(sys: LureLoop, multiplier: Multiplier | str = "sector", *,
                 performance: bool = False, options: SolverOptions | None = None,
                 grid: np.ndarray | None = None, escalate: bool = True,
                 solve_by: str = "auto") -> IQCResult:
    """Certify stability (and, with ``performance``, bound the L2 gain f → z) of ``sys``
    under a multiplier class.

    Parameters
    ----------
    sys : LureLoop
        The Lur'e system.
    multiplier : Multiplier or str, default "sector"
        A ``Multiplier`` or a class name (``"sector"``, ``"popov"``, ``"zames-falb"``, the
        latter then static).
    performance : bool, default False
        Bound the L2 gain f → z (else stability only, f = 0).
    options : SolverOptions or None, default None
        Solver settings (``None``: the defaults).
    grid : numpy.ndarray or None, default None
        Frequencies of the twin in rad/s (``None``: ``aw.iqc.frequency.twin_grid``).
    escalate : bool, default True
        Retry at larger strictness margins when the solve or its re-check fails
        (``LMIProblem.solve``); ``False``: one solve at the default margin.
    solve_by : str, default "auto"
        How the L2 bound of a sector or Popov multiplier is found: ``"frequency"``, P
        eliminated by the KYP lemma and the multiplier and γ² found by cutting planes in
        frequency, P then constructed from its Riccati equation and the LMI re-checked
        (``aw.core.kyp.solve_by_frequency``; the SDP when that fails); ``"sdp"``; ``"auto"``:
        the frequency route from ``aw.core.kyp.AUTO_STATES`` states of P on
        (``aw.core.kyp.SOLVE_ROUTES``). Stability alone and the Zames–Falb class are solved
        as SDPs.

    Returns
    -------
    IQCResult
        The analysis, whose certificate passed the numpy re-check.

    Raises
    ------
    AWInputError
        The class is not valid for the system (``Multiplier.check``), or a bad class name.
    LMIInfeasibleError
        The LMI is infeasible, or (stability) its least eigenvalue bound s is not negative:
        nothing is certified.
    NumericalTroubleError
        (A subclass) the solver could not decide, or it reported success but the numpy
        re-check failed (``CertificateError``).
    """
    mult = Multiplier(multiplier) if isinstance(multiplier, str) else multiplier
    prob = iqc_problem(sys, mult, performance)
    sol = None
    n = prob.variables.P.shape[0]
    applies = performance and mult.kind in ("sector", "popov")
    if choose_route(solve_by, n, options, applies) == "frequency":
        theta = ("t", "g") if mult.kind == "sector" else ("t", "lam", "g")
        kyp = next(q.builder for q in prob.inequalities if q.name == KYP_LMI)
        sol = solve_by_frequency(prob, "P", kyp, theta, linear={"g": 1.0},
                                 lower={k: 0.0 for k in theta if k != "g"}, options=options)
    if sol is None:
        sol = prob.solve(options, escalate=escalate)
    vals = sol.values
    if not performance and not float(vals.s) < -sol.certificate.strictness:
        raise LMIInfeasibleError(
            f"not certified: with the {mult.kind} multiplier the KYP LMI's least largest "
            f"eigenvalue is {float(vals.s):.3g} ≥ 0 (no multiplier of the class proves "
            "stability)")
    validity = mult.validity(vals, sys)
    gamma = float(np.sqrt(vals.g)) if performance else None
    twin = iqc_twin(sys, mult, vals, performance, grid)
    twin_ok = twin.stability < 0 and (not performance or (
        twin.gain is not None and twin.gain <= gamma * (1 + TWIN_TOLERANCE)))
    verified = bool(sol.verified and validity >= -VALIDITY_TOLERANCE and twin_ok)
    return IQCResult(True, gamma, verified, mult, vals, sol.certificate, validity, twin)
