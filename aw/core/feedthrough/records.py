"""The command line's records of a feedthrough design: ``design --feedthrough`` writes
``"L_tilde"`` (m × m) beside ``"L"`` in DESIGN.json; ``margin`` reports the analysis of the
pair (L, L̃). The CLI (``aw.cli``) only calls these."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from aw.core.feedthrough.analysis import analyse_feedthrough
from aw.core.feedthrough.design import FeedthroughDesign, feedthrough_design
from aw.core.lmi import SolverOptions
from aw.core.loop import AWLoop

__all__ = ["design_record_ft", "margin_record_ft"]


def design_record_ft(loop: AWLoop, Qc: ArrayLike | None, Rc: ArrayLike | None, *,
                     robust: bool, alpha: tuple[float, float], structure: str,
                     options: SolverOptions) -> dict:
    """Design (L, L̃) by (14) or (22) extended and return the DESIGN.json object: the keys
    of an ordinary DESIGN.json plus ``"L_tilde"``, ``"structure"``, the well-posedness and
    the deficit-driven H2 norm (``aw.core.feedthrough.analysis.deficit_h2_norm``).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    Qc : array_like or None
        Weight of the controller states (n_c × n_c; a vector: its diagonal; ``None``: I),
        eq. (13).
    Rc : array_like or None
        Weight of the dead-zone input (m × m, likewise), eq. (13).
    robust : bool
        Design by (22) instead of (14).
    alpha : tuple of (float, float)
        (α1, α2) of (22).
    structure : str
        The structure of L̃, one of ``aw.core.feedthrough.design.STRUCTURES``.
    options : SolverOptions
        Solver settings (its ``solver`` is recorded).

    Returns
    -------
    dict
        The DESIGN.json object; ``"verified"`` needs the design's certificate, a well-posed
        L̃ and the certified κ* and γ (or γ = 0) of the analysis.

    Raises
    ------
    AWInputError
        Bad weights, α or structure.
    LMIInfeasibleError
        The design (or the H2 bound of its analysis) is not certified.
    """
    d: FeedthroughDesign = feedthrough_design(loop, Qc, Rc, robust=robust, alpha=alpha,
                                              structure=structure, options=options)
    a = analyse_feedthrough(loop, d.L, d.L_tilde, d.Qc, d.Rc, options=options)
    verified = bool(d.verified and a.sector_margin.verified
                    and (a.gamma_margin.verified or a.gamma_margin.value == 0.0))
    return {
        "L": d.L.tolist(), "L_tilde": d.L_tilde.tolist(), "structure": d.structure,
        "h2_bound": d.h2_bound, "gamma_margin": a.gamma_margin.value, "verified": verified,
        "method": d.method, "gamma_certified_by_design": d.gamma_certified,
        "alpha": list(d.alpha) if d.alpha else None,
        "Qc_diag": np.diag(d.Qc).tolist(), "Rc_diag": np.diag(d.Rc).tolist(),
        "sector_margin": a.as_dict()["sector_margin"], "circle_certified": a.circle_certified,
        "h2_norm": a.h2_norm, "deficit_h2_norm": a.deficit_h2_norm,
        "well_posed": d.well_posedness.well_posed,
        "min_principal_minor": d.well_posedness.min_minor,
        "solver": options.solver, "certificate": d.certificate.as_dict(),
        "analysis": a.as_dict()["certificates"],
    }


def margin_record_ft(loop: AWLoop, L: np.ndarray, L_tilde: np.ndarray, Qc: ArrayLike | None,
                     Rc: ArrayLike | None, options: SolverOptions) -> dict:
    """``margin``'s JSON for a pair (L, L̃): κ*, Table I's γ, the H2 figures and twins.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : numpy.ndarray
        The AW gain (n_c × m).
    L_tilde : numpy.ndarray
        The feedthrough gain (m × m); ``I + L̃`` must be a P-matrix.
    Qc, Rc : array_like or None
        Weights of the H2 figures (eq. 13; ``None``: identity).
    options : SolverOptions
        Solver settings.

    Returns
    -------
    dict
        ``FeedthroughAnalysis.as_dict`` of ``analyse_feedthrough``.

    Raises
    ------
    AWInputError
        Malformed gains or weights, or an ill-posed algebraic loop.
    LMIInfeasibleError
        The H2 bound is not certified.
    """
    return analyse_feedthrough(loop, L, L_tilde, Qc, Rc, options=options).as_dict()
