"""The one interface to every synthesis method of the anti-windup gain or compensator.

``design(loop, method, ...)`` takes the method as a parameter and the settings once, and
returns the one result type ``aw.core.synthesis.Design`` (L, the optional feedthrough L̃, the
certificate, the certified bounds), whatever the method:

==============  ==========================================================================
``nominal``     eq. (14): the H2 bound with the circle criterion
                (``aw.core.synthesis.nominal_design``)
``robust``      eq. (22): α1 γ_Δ + α2 γ_p (``aw.core.synthesis.robust_design``)
``structured``  (22) for a diagonal Δ̃ by D–L iteration over constant D-scales
                (``aw.core.structured.structured_design``)
``l2``          the sector-certified L2 gain of the mismatch channel, or of the deviation
                y_unc − y (``output``; ``aw.iqc.design.l2_design``)
``regional``    the largest certified region of attraction, for plants unstable at trim
                (``aw.core.regional.regional_design``; the ``region`` of the result)
``small_gain``  the largest small-gain margin any static gain reaches
                (``aw.core.synthesis.best_small_gain``; ``gamma_certified``)
``full_order``  a dynamic compensator of the plant's order (model recovery), minimising
                the L2 gain u_lin → [y_unc − y; ρ‖G‖∞ u_d] (``aw.iqc.dynamic``; the
                ``compensator`` of the result, ``L`` zero), with ``ball`` b certifying
                ‖Δ̃_act‖∞ < b too
``reduced_order``  a compensator of order k on the plant's balanced truncation, its input
                matrices minimising the L2 gain u_lin → y_unc − y
                (``aw.iqc.dynamic.reduced_order_design``)
``robust_dynamic``  the plant's copy (or its truncation to ``order`` states) as
                compensator dynamics, its input matrices by (22) on the augmented loop
                (``aw.iqc.dynamic.robust_compensator``)
``h2_dynamic``  the same dynamics, its input matrices by (14) on the augmented loop
                (``aw.iqc.dynamic.h2_compensator``; never a larger H2 bound than the
                static (14)'s)
==============  ==========================================================================

A setting a method does not use is refused (``AWInputError``), never ignored.
"""

from __future__ import annotations

from typing import Any

import control
from numpy.typing import ArrayLike

from aw.core.compensator import reduced_model
from aw.core.lmi import SolverOptions
from aw.core.loop import AWLoop
from aw.core.regional import regional_design
from aw.core.structured import structured_design
from aw.core.synthesis import Design, best_small_gain, nominal_design, robust_design
from aw.errors import AWInputError
from aw.iqc.design import l2_design
from aw.iqc.dynamic import (
    full_order_design,
    h2_compensator,
    reduced_order_design,
    robust_compensator,
)

__all__ = ["METHODS", "design"]

#: the synthesis methods and the settings each takes (besides the loop and ``options``)
METHODS: dict[str, tuple[str, ...]] = {
    "nominal": ("Qc", "Rc", "h2_form", "feedthrough", "solve_by"),
    "robust": ("Qc", "Rc", "alpha", "h2_form", "weight", "dscale", "feedthrough", "solve_by"),
    "structured": ("Qc", "Rc", "alpha", "h2_form", "weight"),
    "l2": ("Qc", "output"),
    "regional": ("objective", "directions"),
    "small_gain": (),
    "full_order": ("effort", "ball"),
    "reduced_order": ("order",),
    "robust_dynamic": ("Qc", "Rc", "alpha", "order"),
    "h2_dynamic": ("Qc", "Rc", "order"),
}


def design(loop: AWLoop, method: str = "nominal", *, Qc: ArrayLike | None = None,
           Rc: ArrayLike | None = None, alpha: tuple[float, float] | None = None,
           h2_form: str | None = None, weight: control.StateSpace | None = None,
           dscale: ArrayLike | None = None, feedthrough: str | None = None,
           objective: str | None = None, directions: ArrayLike | None = None,
           output: str | None = None, effort: float | None = None,
           ball: float | None = None, order: int | None = None,
           solve_by: str | None = None, options: SolverOptions | None = None) -> Design:
    """The AW gain of ``loop`` by ``method``, certified (module docstring).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    method : str, optional
        ``"nominal"`` (default), ``"robust"``, ``"structured"``, ``"l2"``, ``"regional"``,
        ``"small_gain"``, ``"full_order"``, ``"reduced_order"``, ``"robust_dynamic"`` or
        ``"h2_dynamic"`` (``METHODS``).
    Qc, Rc : array_like, optional
        Weights of eq. (13) (``None``: identity; a vector: its diagonal); ``l2`` takes Qc
        only; for ``robust_dynamic`` and ``h2_dynamic`` Qc is over the n_c + n_aw states of
        the augmented controller.
    alpha : tuple of float, optional
        (α1, α2) of (22) (``robust``, ``structured``; default (1, 1)).
    h2_form : str, optional
        ``"gramian"`` (default) or ``"paper"``, the form of the H2 LMIs.
    weight : control.StateSpace, optional
        A stable m × m weight W(s), ``Δ_act = I + δ W`` (``robust``, ``structured``).
    dscale : array_like, optional
        Fixed diagonal D-scales of a diagonal Δ̃ (``robust``).
    feedthrough : str, optional
        A direct feedthrough L̃ designed with L, with its structure (``nominal``,
        ``robust``; see ``aw.core.synthesis.nominal_design``).
    objective : str, optional
        The size of the region (``regional``; ``aw.core.regional.OBJECTIVES``, default
        ``"box"``).
    directions : array_like, optional
        (k, n) points for the ``"directions"`` objective (``regional``).
    output : str, optional
        ``"mismatch"`` (default) or ``"deviation"`` (``l2``).
    effort : float, optional
        ρ ≥ 0, the weight of the compensator's control signal (``full_order``; default 1).
    ball : float, optional
        b > 0: the full-order design must also certify ‖Δ̃_act‖∞ < b (``full_order``;
        Turner, Herrmann & Postlethwaite's robust full-order synthesis; default none).
    order : int, optional
        The compensator's order (``aw.core.compensator.reduced_model``; ``reduced_order``,
        required; ``robust_dynamic`` and ``h2_dynamic``, default n_p, the plant's copy).
    solve_by : str, optional
        How (14) or (22) is solved (``nominal``, ``robust``): ``"auto"`` (default),
        ``"frequency"`` or ``"sdp"`` (``aw.core.synthesis.SOLVE_ROUTES``).
    options : SolverOptions, optional
        Solver settings, for every method (``None``: the defaults).

    Returns
    -------
    Design
        The gain with its verified certificate and bounds (``h2_bound``; ``gamma_certified``
        for ``robust``, ``structured``, ``small_gain`` and ``robust_dynamic``; ``l2_bound``
        for ``l2``, ``full_order`` and ``reduced_order``; ``compensator`` for the dynamic
        methods;
        ``region`` for ``regional``; ``L_tilde`` with ``feedthrough``).

    Raises
    ------
    AWInputError
        An unknown method, a setting the method does not take, or a malformed setting.
    LMIInfeasibleError
        The method's LMI is infeasible or its certificate fails the re-check.

    Examples
    --------
    >>> from aw.examples import servo_loop
    >>> loop = servo_loop()
    >>> d = design(loop, "robust", alpha=(1.0, 0.1))
    >>> d.method, d.verified, d.gamma_certified > 0
    ('robust (22)', True, True)
    >>> design(loop, "l2", Rc=[1.0, 2.0])
    Traceback (most recent call last):
    ...
    aw.errors.AWInputError: method 'l2' does not take Rc (it takes Qc, output)
    """
    if method not in METHODS:
        raise AWInputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    given: dict[str, Any] = {k: v for k, v in (
        ("Qc", Qc), ("Rc", Rc), ("alpha", alpha), ("h2_form", h2_form), ("weight", weight),
        ("dscale", dscale), ("feedthrough", feedthrough), ("objective", objective),
        ("directions", directions), ("output", output), ("effort", effort),
        ("ball", ball), ("order", order), ("solve_by", solve_by)) if v is not None}
    unknown = [k for k in given if k not in METHODS[method]]
    if unknown:
        raise AWInputError(f"method {method!r} does not take {', '.join(unknown)} (it takes "
                           f"{', '.join(METHODS[method])})")
    if method == "l2":
        return l2_design(loop, Qc, output=output or "mismatch", options=options)
    if method == "full_order":
        return full_order_design(loop, effort=1.0 if effort is None else effort,
                                 ball=ball, options=options)
    if method == "reduced_order":
        if order is None:
            raise AWInputError("method 'reduced_order' needs its order")
        return reduced_order_design(loop, order, options=options)
    if method == "robust_dynamic":
        dyn = reduced_model(loop, loop.n_plant if order is None else order)
        return robust_compensator(loop, dyn, Qc=Qc, Rc=Rc, alpha=alpha or (1.0, 1.0),
                                  options=options)
    if method == "h2_dynamic":
        dyn = reduced_model(loop, loop.n_plant if order is None else order)
        return h2_compensator(loop, dyn, Qc=Qc, Rc=Rc, options=options)
    if method == "regional":
        region = regional_design(loop, objective=objective or "box", directions=directions,
                                 options=options)
        return Design(L=region.L, h2_bound=None, gamma_certified=None,
                      method=f"regional (generalised sector condition, {region.objective})",
                      Qc=None, Rc=None, alpha=None, certificate=region.certificate,
                      region=region)
    if method == "small_gain":
        gamma, L, cert = best_small_gain(loop, options=options)
        return Design(L=L, h2_bound=None, gamma_certified=gamma,
                      method="best small-gain margin", Qc=None, Rc=None, alpha=None,
                      certificate=cert)
    kw = {k: v for k, v in given.items() if k not in ("Qc", "Rc")}
    if method == "nominal":
        return nominal_design(loop, Qc, Rc, options=options, **kw)
    if method == "robust":
        return robust_design(loop, Qc, Rc, options=options, **kw)
    return structured_design(loop, Qc, Rc, options=options, **kw)[0]
