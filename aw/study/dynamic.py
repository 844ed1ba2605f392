"""The full-order compensator on a study point: what a dynamic anti-windup buys over the
static gains on the bench's own manoeuvre (chapter 10 reads it across the family).

Where windup is present (``aw.study.windup.windup_present``), the record of a point gains the
full-order (model-recovery) compensator of ``aw.iqc.dynamic.full_order_design`` with the
effort weight ``FULL_ORDER_EFFORT``: its certified L2 bound u_lin → y_unc − y and whether
the independent analysis confirmed it; its run on the nonlinear bench with the scenario
(``Study.simulate(compensator=...)``), measured like every other run (IAE, deviation from
the unconstrained run, saturation time); and its robustness on the augmented loop
(``aw.core.compensator.augmented_loop``) by the exact twins the record uses for the static
designs: Table I's allowable uncertainty γ of multiplier (20) (``capped_margin``: at most
``GAMMA_CAP``, as the LMI analyses) and the circle margin with the actuator (31) in the
loop. A design that fails is a string in the record, not a failed
point.
"""

from __future__ import annotations

import warnings
from typing import Any

from aw.core.compensator import augmented_loop
from aw.core.frequency import allowable_uncertainty_frequency, circle_margin_frequency
from aw.core.structured import GAMMA_CAP
from aw.errors import AWInputError, LMIInfeasibleError
from aw.iqc.dynamic import full_order_design
from aw.sim.traces import SimulationResult
from aw.study.bench_study import Study
from aw.study.reproducibility import negative
from aw.study.windup import measure

__all__ = ["FULL_ORDER", "FULL_ORDER_EFFORT", "capped_margin", "full_order_record"]

#: the record's name of the full-order compensator (the suffix of its columns)
FULL_ORDER = "full_order"
#: ρ of ``full_order_design``: the compensator's own control signal charged as much as the
#: deviation it causes through the plant's gain ‖G‖∞ (the design's default, chapter 10)
FULL_ORDER_EFFORT = 1.0


def capped_margin(value: float) -> float:
    """A margin's twin (γ of (20), a weighted class's k, κ*) capped at ``GAMMA_CAP``.

    The twin is 1 / max_ω of a closed-loop gain; where a compensator all but opens the loop
    through the uncertainty (the plant's copy, chapter 10) that gain is a near-cancellation at
    the level of its own rounding, and its reciprocal is noise: point 45 of the stored sweep
    gave γ = 1.5e4 and 2.1e4 for its full-order compensator under two BLAS kernels. The LMI
    analyses cap γ at the same value (γ² ≤ ``GAMMA_SQ_CAP``), so a capped twin says what they
    can certify: at least ``GAMMA_CAP``.

    Parameters
    ----------
    value : float
        The twin's value (``inf`` allowed).

    Returns
    -------
    float
        ``min(value, GAMMA_CAP)``.

    Examples
    --------
    >>> capped_margin(0.6), capped_margin(2.1e4) == GAMMA_CAP
    (0.6, True)
    """
    return float(min(value, GAMMA_CAP))


def full_order_record(study: Study, profile: str, unconstrained: SimulationResult,
                      outputs: tuple[str, ...], actuators: tuple[str, ...]) -> dict[str, Any]:
    """The full-order compensator's columns of a study record (module docstring).

    Parameters
    ----------
    study : Study
        The point's study (its loop, bench, solver options and simulations).
    profile : str
        The scenario's reference profile.
    unconstrained : SimulationResult
        The unconstrained run of that profile (the deviation's reference).
    outputs, actuators : tuple of str
        The record's names of the bench's outputs and actuators.

    Returns
    -------
    dict
        ``l2_bound_full_order``, ``verified_full_order``, ``order_full_order``,
        ``gamma_full_order``, ``known_margin_full_order``, ``known_certified_full_order``
        (the margin negative beyond ``MARGIN_ATOL``; ``None`` within it),
        ``iae_<output>_full_order``, ``deviation_<output>_full_order`` (``None`` for a run
        that diverged), ``diverged_full_order``, ``saturation_s_<actuator>_full_order``; or
        ``full_order_error`` alone when the design failed.
    """
    loop = study.loop
    try:
        design = full_order_design(loop, effort=FULL_ORDER_EFFORT, options=study.options)
    except LMIInfeasibleError as exc:
        return {f"{FULL_ORDER}_error": f"{type(exc).__name__}: {exc}"[:300]}
    comp = design.compensator
    aug, gain = augmented_loop(loop, comp)
    rec: dict[str, Any] = {f"l2_bound_{FULL_ORDER}": float(design.l2_bound),
                           f"verified_{FULL_ORDER}": bool(design.verified),
                           f"order_{FULL_ORDER}": int(comp.order),
                           f"gamma_{FULL_ORDER}": capped_margin(allowable_uncertainty_frequency(
                               aug.lure(gain)).value)}
    try:
        margin = circle_margin_frequency(aug.with_actuator(gain, study.bench.actuator_uncertainty)
                                         ).value
    except AWInputError:  # the unsaturated loop with (31) unstable
        margin = None
    rec[f"known_margin_{FULL_ORDER}"] = margin
    rec[f"known_certified_{FULL_ORDER}"] = False if margin is None else negative(margin)
    with warnings.catch_warnings():  # a run that diverges is a result: diverged_full_order
        warnings.filterwarnings("ignore", "the simulated loop diverged", RuntimeWarning)
        warnings.filterwarnings("ignore", "invalid value", RuntimeWarning)
        run = study.simulate(None, profile=profile, compensator=comp)
    m = measure(run, unconstrained)
    for k, channel in enumerate(outputs):  # a diverged run has no integral
        rec[f"iae_{channel}_{FULL_ORDER}"] = None if m.diverged else float(m.iae[k])
        rec[f"deviation_{channel}_{FULL_ORDER}"] = (None if m.diverged
                                                    else float(m.deviation[k]))
    rec[f"diverged_{FULL_ORDER}"] = m.diverged
    for k, actuator in enumerate(actuators):
        rec[f"saturation_s_{actuator}_{FULL_ORDER}"] = float(m.saturation_s[k])
    return rec
