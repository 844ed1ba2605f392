"""Joint design of the AW gains (L, L̃) by eq. (14) and by eq. (22), extended with the
direct feedthrough L̃ (the paper's conjecture, Section VII.D).

Both stay linear in the X-form: L̃ enters B2, B1, D21, D22 and the uncertainty channel's
D11, D12 affinely, and each appears in the LMIs only multiplied by constants (the
multipliers are fixed, V = S = I), never by X (book appendix, :ref:`app-ft-lmis`). The
problems are stated once as ``aw.core.lmi.LMIProblem`` on the balanced loop and re-checked in
numpy; the well-posedness of the algebraic loop is implied by the (2, 2) block of the
circle LMI and checked again on the returned L̃.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike

from aw.core.analysis import h2_bound
from aw.core.feedthrough.conditions import robust_lmi_ft
from aw.core.feedthrough.loop import (
    FeedthroughLure,
    WellPosedness,
    feedthrough_lure,
    well_posedness,
)
from aw.core.linalg import weight_matrix
from aw.core.lmi import Certificate, LMIProblem, SolverOptions
from aw.core.lmi import conditions as lmis
from aw.core.lmi.h2 import add_h2_bound
from aw.core.loop import AWLoop
from aw.core.synthesis import _alpha, h2_scaling
from aw.errors import AWInputError, LMIInfeasibleError

__all__ = ["STRUCTURES", "FeedthroughDesign", "feedthrough_design", "h2_floor"]

#: the structures of L̃ a design may impose: free, diagonal, zero diagonal, L̃ = 0.
STRUCTURES = ("full", "diagonal", "offdiagonal", "zero")


@dataclass(frozen=True)
class FeedthroughDesign:
    """A pair of AW gains (L, L̃) with what its LMIs certified.

    Attributes
    ----------
    L : (n_c, m) AW gain of the state equation (eq. 2).
    L_tilde : (m, m) feedthrough gain of the output equation.
    h2_bound : certified bound on ‖T_{zp,w}‖₂ with w = dz(uc) (γ of 14, γ_p of 22).
    gamma_certified : for the robust design, γ = 1/√γ_Δ of (22); ``None`` for (14).
    method, structure : ``"nominal (14) with L̃"`` / ``"robust (22) with L̃"``; the
        structure imposed on L̃ (``STRUCTURES``).
    Qc, Rc, alpha : the weights and (α1, α2) of (22) (``None`` for 14).
    certificate : numpy re-check of every LMI at the returned variables.
    well_posedness : of the algebraic loop at the returned L̃.
    """

    L: np.ndarray
    L_tilde: np.ndarray
    h2_bound: float
    gamma_certified: float | None
    method: str
    structure: str
    Qc: np.ndarray
    Rc: np.ndarray
    alpha: tuple[float, float] | None
    certificate: Certificate
    well_posedness: WellPosedness

    @property
    def verified(self) -> bool:
        """The certificate verified and the algebraic loop well posed.

        Returns
        -------
        bool
            ``True`` when ``certificate`` passed its numpy re-check and ``I + L̃`` is a
            P-matrix (``well_posedness``).
        """
        return bool(self.certificate.verified and self.well_posedness.well_posed)


def _mask(structure: str, m: int) -> np.ndarray | None:
    """The 0/1 pattern of the free entries of L̃ (``None``: L̃ = 0)."""
    if structure not in STRUCTURES:
        raise AWInputError(f"structure must be one of {', '.join(STRUCTURES)}, got "
                           f"{structure!r}")
    return {"full": np.ones((m, m)), "diagonal": np.eye(m),
            "offdiagonal": 1.0 - np.eye(m), "zero": None}[structure]


def feedthrough_design(loop: AWLoop, Qc: ArrayLike | None = None, Rc: ArrayLike | None = None,
                       *, robust: bool = False, alpha: tuple[float, float] = (1.0, 1.0),
                       structure: str = "full", options: SolverOptions | None = None,
                       h2_form: str = "gramian") -> FeedthroughDesign:
    """(L, L̃) jointly by (14) (``robust=False``) or (22) (``robust=True``), extended.

    (14): minimise γ subject to the circle LMI with the D-term,
    ``[[X Aᵀ + A X, B2 + X Cᵀ K], [*, −2I − K L̃ − L̃ᵀ K]] ≺ 0`` with
    ``B2 = −[Bp (I + L̃); L]``, and the H2 LMIs of (14) on ``T_{zp,w}`` with that B2.
    (22): minimise ``α1 γ_Δ + α2 γ_p`` subject to ``robust_lmi_ft`` and the same H2 LMIs.
    With ``structure="zero"`` the problem is ``aw.core.synthesis.nominal_design`` /
    ``robust_design`` exactly.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    Qc : array_like or None, optional
        Weight of the controller states (n_c × n_c, symmetric positive definite; a vector:
        its diagonal; ``None``: identity), eq. (13).
    Rc : array_like or None, optional
        Weight of the dead-zone input (m × m, likewise), eq. (13).
    robust : bool, optional
        Design by (22) instead of (14).
    alpha : tuple of (float, float), optional
        (α1, α2) of (22) (default (1, 1)); not used by (14).
    structure : str, optional
        ``"full"`` (default), ``"diagonal"``, ``"offdiagonal"`` (zero diagonal) or
        ``"zero"`` (L̃ = 0).
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).
    h2_form : str, optional
        ``"gramian"`` (default) or ``"paper"``, as for ``aw.core.synthesis.nominal_design``.

    Returns
    -------
    FeedthroughDesign
        The pair (L, L̃) with a verified certificate and a well-posed L̃.

    Raises
    ------
    LMIInfeasibleError
        Infeasible, the certificate fails its numpy re-check, or the returned L̃ is not
        well posed.
    AWInputError
        Bad weights, α, structure or ``h2_form``.
    """
    Qc_m = weight_matrix(Qc, loop.n_controller, "Qc")
    Rc_m = weight_matrix(Rc, loop.m, "Rc")
    a1, a2 = _alpha(alpha) if robust else (0.0, 1.0)
    # the solver sees the same unit-free data as today's designs (aw.core.synthesis.h2_scaling)
    Qn, Rn, scale, (c1, c2) = h2_scaling(Qc_m, Rc_m, (a1, a2) if robust else None, h2_form,
                                         np.sqrt(loop.balanced.omega))
    # the balanced loop in its own time, the gain variable L / gain_scale (as
    # aw.core.synthesis._gain_problem; L̃ is dimensionless and needs neither)
    work, ls = loop.balanced.scaled, loop.balanced.gain_scale
    what = "robust (22) with L̃" if robust else "nominal (14) with L̃"
    prob = LMIProblem(f"{what}, {structure} L̃")
    prob.symmetric("X", work.n)
    prob.matrix("L", (work.n_controller, work.m))
    mask = _mask(structure, work.m)
    zero = np.zeros((work.m, work.m))
    if mask is not None:
        prob.matrix("L_tilde", (work.m, work.m))

    def L_tilde_of(v: SimpleNamespace):
        """L̃ with its structure (the masked entries of the variable are not used)."""
        Lt = v.L_tilde
        return cp.multiply(mask, Lt) if hasattr(Lt, "curvature") else mask * Lt

    def ft_of(v: SimpleNamespace) -> FeedthroughLure:
        if mask is None:  # L̃ = 0: exactly the loop (16) of today's designs
            lp = work.lure(ls * v.L)
            return FeedthroughLure(lp, zero, zero)
        return feedthrough_lure(work, ls * v.L, L_tilde_of(v))

    if robust:
        prob.scalar("gamma_Delta")
        prob.add("robust LMI of (22) with L̃",
                 lambda v, o: robust_lmi_ft(ft_of(v), v.X, v.gamma_Delta, o.bmat))
        prob.add("X > 0", lambda v, o: v.X, ">0", imposed=False, strict=False)
        prob.add("gamma_Delta > 0", lambda v, o: v.gamma_Delta, ">0", scalar=True)
    else:
        prob.add("circle LMI of (14) with L̃",
                 lambda v, o: lmis.circle_lmi(ft_of(v).lure, v.X, o.bmat))
        prob.add("X > 0", lambda v, o: v.X, ">0", imposed=False, strict=False)
    objective, gamma = add_h2_bound(prob, lambda v: ft_of(v).lure, Qn, Rn, h2_form)
    if robust:
        prob.minimise(lambda v: c1 * v.gamma_Delta + c2 * objective(v))
    else:
        prob.minimise(objective)
    sol = prob.solve(options)
    Lt = zero.copy() if mask is None else L_tilde_of(sol.values)
    wp = well_posedness(Lt)
    if not wp.well_posed:  # implied by the circle LMI's (2, 2) block; never trusted blindly
        raise LMIInfeasibleError(f"{what}: the returned L̃ is not well posed (smallest "
                                 f"principal minor of I + L̃ {wp.min_minor:.3g})")
    gdv = float(sol.values.gamma_Delta) if robust else None
    return FeedthroughDesign(
        L=ls * sol.values.L, L_tilde=Lt, h2_bound=gamma(sol.values) * scale,
        gamma_certified=None if gdv is None else float(1.0 / np.sqrt(gdv)),
        method=what, structure=structure, Qc=Qc_m, Rc=Rc_m,
        alpha=(a1, a2) if robust else None, certificate=sol.certificate,
        well_posedness=wp)


def h2_floor(loop: AWLoop, Qc: ArrayLike | None = None, Rc: ArrayLike | None = None, *,
             options: SolverOptions | None = None) -> float:
    """The smallest H2 index (13) over every static gain with *no* stability constraint:
    minimise γ² subject to the H2 LMIs of (14) alone, L free (Gramian form).

    For any pair (L, L̃) the deficit-driven index ``deficit_h2_norm`` is eq. (13)'s index of
    the gain ``L (I + L̃)⁻¹`` (book appendix, :ref:`app-ft-invariance`), so it is never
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
    Qc_m = weight_matrix(Qc, loop.n_controller, "Qc")
    Rc_m = weight_matrix(Rc, loop.m, "Rc")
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
