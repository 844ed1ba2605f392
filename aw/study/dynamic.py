"""The dynamic compensators on a study point: what a dynamic anti-windup buys over the
static gains on the bench's own manoeuvre (chapter 10 reads it across the family).

Where windup is present (``aw.study.windup.windup_present``), the record of a point gains
the compensators of ``DYNAMIC``, each under its name as the suffix of its columns:

* ``full_order`` — the full-order (model-recovery) compensator of
  ``aw.iqc.dynamic.full_order_design`` with the effort weight ``FULL_ORDER_EFFORT``;
* ``full_order_ball`` — its robust version: the same design required to certify the ball
  ‖Δ̃‖∞ < ‖Δ̃_act‖∞ of the actuator dynamics (31) (``ball=``, the joint design), the
  requirement the α rule puts to the robust static design AW_QcRc_DeltaAct;
* ``reduced_order`` — the compensator of order ``REDUCED_ORDER_K`` on the plant's balanced
  truncation (``aw.iqc.dynamic.reduced_order_design``): one state per actuator channel of the
  bench, the lowest order that gives each dead-zone channel its own dynamics;
* ``reduced_order_robust`` — its robust version: the same dynamics with the input matrices
  of the robust LMI (22) on the augmented loop (``aw.iqc.dynamic.robust_compensator``,
  identity weights, as chapter 10's robust compensator on the plant's copy), α by the rule
  of the static AW_QcRc_DeltaAct (``aw.study.bench_study.alpha_rule``) with the most robust
  grid point solved first. The L2 design with a ball, as for the full order, asks a common
  Lyapunov matrix of the two LMIs that is linear in the gain only with the paper's sector
  weight in both (on sweep points 1 and 45 the solver found no certificate of that pair for
  the ball of (31), which proves nothing); (22) always returns a design and says how much
  of the ball it certifies. Its L2 bound
  u_lin → y_unc − y is that of the independent analysis (``deviation_gain``), the one
  measure of every compensator (``None`` where it certifies none).

For each: its certified L2 bound u_lin → y_unc − y and whether the independent analysis
confirmed it; its run on the nonlinear bench with the scenario
(``Study.simulate(compensator=...)``), measured like every other run (IAE, deviation from
the unconstrained run, saturation time); and its robustness on the augmented loop
(``aw.core.compensator.augmented_loop``) by the exact twins the record uses for the static
designs: Table I's allowable uncertainty γ of multiplier (20) (``capped_margin``: at most
``GAMMA_CAP``, as the LMI analyses) and the circle margin with the actuator (31) in the
loop. A design that fails is a string in the record, not a failed point.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from aw.core.compensator import augmented_loop, reduced_model
from aw.core.frequency import allowable_uncertainty_frequency, circle_margin_frequency
from aw.core.structured import GAMMA_CAP
from aw.core.synthesis import Design
from aw.errors import AWInputError, LMIInfeasibleError, NumericalTroubleError
from aw.iqc.dynamic import (
    deviation_gain,
    full_order_design,
    reduced_order_design,
    robust_compensator,
)
from aw.sim.traces import SimulationResult
from aw.study.bench_study import Study, alpha_rule
from aw.study.reproducibility import negative
from aw.study.windup import measure

__all__ = ["DYNAMIC", "FULL_ORDER", "FULL_ORDER_BALL", "FULL_ORDER_EFFORT", "REDUCED_ORDER",
           "REDUCED_ORDER_K", "REDUCED_ORDER_ROBUST", "capped_margin", "compensator_record",
           "dynamic_design", "dynamic_record"]

#: the record's names of the compensators (the suffixes of their columns)
FULL_ORDER = "full_order"
FULL_ORDER_BALL = "full_order_ball"
REDUCED_ORDER = "reduced_order"
REDUCED_ORDER_ROBUST = "reduced_order_robust"
#: ρ of ``full_order_design``: the compensator's own control signal charged as much as the
#: deviation it causes through the plant's gain ‖G‖∞ (the design's default, chapter 10)
FULL_ORDER_EFFORT = 1.0
#: the reduced order: one state per actuator channel of the bench (pedal, dynamometer)
REDUCED_ORDER_K = 2


def _full_order(study: Study) -> Design:
    return full_order_design(study.loop, effort=FULL_ORDER_EFFORT, options=study.options)


def _full_order_ball(study: Study) -> Design:
    return full_order_design(study.loop, effort=FULL_ORDER_EFFORT,
                             ball=float(study.bench.delta_tilde_norm[1]), options=study.options)


def _reduced_order(study: Study) -> Design:
    return reduced_order_design(study.loop, REDUCED_ORDER_K, options=study.options)


def _reduced_order_robust(study: Study) -> Design:
    loop = study.loop
    dyn = reduced_model(loop, REDUCED_ORDER_K)
    _, d = alpha_rule(lambda a: robust_compensator(loop, dyn, alpha=a, options=study.options),
                      study.alpha_grid, float(study.bench.delta_tilde_norm[1]),
                      most_robust_first=True)
    try:  # the one measure of every compensator, by the independent analysis
        check = deviation_gain(loop, d.compensator, options=study.options)
    except (LMIInfeasibleError, NumericalTroubleError):
        return d
    return replace(d, l2_bound=check.l2_gain if check.verified else None, deviation=check)


#: name → the design of a point's study (module docstring)
DYNAMIC: dict[str, Callable[[Study], Design]] = {
    FULL_ORDER: _full_order, FULL_ORDER_BALL: _full_order_ball, REDUCED_ORDER: _reduced_order,
    REDUCED_ORDER_ROBUST: _reduced_order_robust}


def dynamic_design(study: Study, name: str) -> Design:
    """The compensator ``name`` of ``DYNAMIC`` designed for the study's loop.

    Parameters
    ----------
    study : Study
    name : str
        A key of ``DYNAMIC``.

    Returns
    -------
    Design
        With ``compensator`` and ``l2_bound`` (``aw.iqc.dynamic``).

    Raises
    ------
    AWInputError
        An unknown name, or a loop the design does not apply to.
    LMIInfeasibleError
        No certificate.
    """
    if name not in DYNAMIC:
        raise AWInputError(f"unknown compensator {name!r}; choose one of {', '.join(DYNAMIC)}")
    return DYNAMIC[name](study)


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


def compensator_record(study: Study, name: str, profile: str, unconstrained: SimulationResult,
                       outputs: tuple[str, ...], actuators: tuple[str, ...]) -> dict[str, Any]:
    """The columns of one compensator of ``DYNAMIC`` in a study record (module docstring).

    Parameters
    ----------
    study : Study
        The point's study (its loop, bench, solver options and simulations).
    name : str
        A key of ``DYNAMIC``: the suffix of the columns.
    profile : str
        The scenario's reference profile.
    unconstrained : SimulationResult
        The unconstrained run of that profile (the deviation's reference).
    outputs, actuators : tuple of str
        The record's names of the bench's outputs and actuators.

    Returns
    -------
    dict
        ``l2_bound_<name>`` (``None`` where no gain is certified), ``verified_<name>``,
        ``order_<name>``, ``gamma_<name>``; for a design by (22) ``alpha2_<name>`` and
        ``gamma_lmi_<name>`` (the γ its own LMI certifies on the augmented loop);
        ``known_margin_<name>``, ``known_certified_<name>`` (the margin negative beyond
        ``MARGIN_ATOL``; ``None`` within it), ``iae_<output>_<name>``,
        ``deviation_<output>_<name>`` (``None`` for a run that diverged),
        ``diverged_<name>``, ``saturation_s_<actuator>_<name>``; or ``<name>_error`` alone
        when the design failed.
    """
    try:
        design = dynamic_design(study, name)
    except (LMIInfeasibleError, AWInputError) as exc:
        return {f"{name}_error": f"{type(exc).__name__}: {exc}"[:300]}
    comp = design.compensator
    aug, gain = augmented_loop(study.loop, comp)
    rec: dict[str, Any] = {f"l2_bound_{name}": None if design.l2_bound is None
                           else float(design.l2_bound),
                           f"verified_{name}": bool(design.verified),
                           f"order_{name}": int(comp.order),
                           f"gamma_{name}": capped_margin(allowable_uncertainty_frequency(
                               aug.lure(gain)).value)}
    if design.alpha is not None:  # a design by (22): its α and the γ it certifies itself
        rec[f"alpha2_{name}"] = float(design.alpha[1])
        rec[f"gamma_lmi_{name}"] = float(design.gamma_certified)
    try:
        margin = circle_margin_frequency(aug.with_actuator(gain, study.bench.actuator_uncertainty)
                                         ).value
    except AWInputError:  # the unsaturated loop with (31) unstable
        margin = None
    rec[f"known_margin_{name}"] = margin
    rec[f"known_certified_{name}"] = False if margin is None else negative(margin)
    with warnings.catch_warnings():  # a run that diverges is a result: diverged_<name>
        warnings.filterwarnings("ignore", "the simulated loop diverged", RuntimeWarning)
        warnings.filterwarnings("ignore", "invalid value", RuntimeWarning)
        run = study.simulate(None, profile=profile, compensator=comp)
    m = measure(run, unconstrained)
    for k, channel in enumerate(outputs):  # a diverged run has no integral
        rec[f"iae_{channel}_{name}"] = None if m.diverged else float(m.iae[k])
        rec[f"deviation_{channel}_{name}"] = None if m.diverged else float(m.deviation[k])
    rec[f"diverged_{name}"] = m.diverged
    for k, actuator in enumerate(actuators):
        rec[f"saturation_s_{actuator}_{name}"] = float(m.saturation_s[k])
    return rec


def dynamic_record(study: Study, profile: str, unconstrained: SimulationResult,
                   outputs: tuple[str, ...], actuators: tuple[str, ...]) -> dict[str, Any]:
    """The columns of every compensator of ``DYNAMIC`` (``compensator_record`` of each).

    Parameters
    ----------
    study, profile, unconstrained, outputs, actuators : as ``compensator_record``.

    Returns
    -------
    dict
        The union of the compensators' columns.
    """
    rec: dict[str, Any] = {}
    for name in DYNAMIC:
        rec.update(compensator_record(study, name, profile, unconstrained, outputs, actuators))
    return rec
