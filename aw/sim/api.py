"""The simulator's entry points: ``simulate`` on an :class:`aw.core.loop.AWLoop` (the object the
LMIs take) and ``simulate_system``, the general engine on separate parts."""

from __future__ import annotations

import warnings
from collections.abc import Callable

import control
import numpy as np
from numpy.typing import ArrayLike

from aw.core.compensator import Compensator, augmented_controller
from aw.core.loop import AWLoop
from aw.errors import AWInputError, NonFiniteError
from aw.sim import validate
from aw.sim.integrator import integrate
from aw.sim.model import build_model, time_grid
from aw.sim.nonlinear import NonlinearPlant
from aw.sim.output import traces
from aw.sim.traces import SimulationResult

__all__ = ["simulate", "simulate_system"]


def simulate(
    loop: AWLoop,
    L: ArrayLike | None = None,
    *,
    reference: Callable[[float], ArrayLike] | ArrayLike,
    duration: float,
    plant: NonlinearPlant | None = None,
    saturated: bool = True,
    actuator: control.StateSpace | None = None,
    delay: ArrayLike | None = None,
    estimator: control.StateSpace | None = None,
    dt: float | None = None,
    output_dt: float | None = None,
    x0_plant: ArrayLike | None = None,
    x0_estimator: ArrayLike | None = None,
    labels: dict[str, list[str]] | None = None,
    L_tilde: ArrayLike | None = None,
    compensator: Compensator | None = None,
) -> SimulationResult:
    """Simulate the AW loop ``loop`` with the gain ``L`` (eq. 2, Fig. 1, Fig. 4, Fig. 5), or
    with a dynamic compensator.

    The same loop object the LMIs take: its plant (Ap, Bp, Cp), controller (Ac, Bc, Cc, Dc)
    and saturation. A thin wrapper over :func:`simulate_system`.

    Parameters
    ----------
    loop : the validated loop of eq. (9) (``aw.core.loop.assemble_loop``).
    L : anti-windup gain of eq. (2), (n_c, m); ``None`` means zero (no anti-windup).
        Validated by ``loop.gain``.
    reference : callable ``r(t) -> (p,)`` or a (p,) array meaning a step at t = 0.
    duration : simulated time in seconds (> 0).
    plant : a nonlinear plant (e.g. the engine bench of eq. 29) replacing the loop's linear
        plant, which is then its linearisation; it must have the loop's m inputs and p
        outputs. Starts at ``x0_plant``, else at ``plant.x0``.
    saturated : ``False`` simulates the unconstrained controller (no saturation). A loop
        without saturation limits is simulated unsaturated either way.
    actuator, delay, estimator, dt, output_dt, x0_plant, x0_estimator, labels, L_tilde :
        as in :func:`simulate_system`.
    compensator : a dynamic AW compensator (``aw.core.compensator.Compensator``) instead of
        ``L`` (which must then be ``None``): simulated as the static gain of
        ``aw.core.compensator.augmented_controller`` on the controller with the
        compensator's states appended, so ``x_c`` holds the controller's states followed by
        the compensator's. Not with ``L_tilde``.

    Returns
    -------
    SimulationResult
        As :func:`simulate_system`.

    Raises
    ------
    AWInputError
        ``loop`` is not an ``AWLoop``, ``plant`` is not a ``NonlinearPlant`` or does not
        have the loop's numbers of inputs and outputs, or any check of
        :func:`simulate_system` (``DimensionError`` for an L of the wrong shape).

    Examples
    --------
    >>> from aw.core.loop import assemble_loop
    >>> loop = assemble_loop(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
    ...                      ([[0.0]], [[1.0]], [[2.0]], [[1.0]]), saturation=([-1], [1]))
    >>> res = simulate(loop, [[0.5]], reference=[2.0], duration=5.0)
    >>> bool(res.u_p.max() <= 1.0), res.t.size
    (True, 1001)
    """
    if not isinstance(loop, AWLoop):
        raise AWInputError(f"loop must be an aw.core.loop.AWLoop (aw.core.loop.assemble_loop), got "
                           f"{type(loop).__name__}")
    if compensator is not None:
        if L is not None or L_tilde is not None:
            raise AWInputError("simulate: give L (and L_tilde) or a compensator, not both")
        controller, gain = augmented_controller(loop, compensator)
    else:
        controller, gain = loop.controller, loop.gain(L)
    if plant is None:
        sys: control.StateSpace | NonlinearPlant = loop.plant
    elif isinstance(plant, NonlinearPlant):
        sizes = (plant.n_inputs, plant.n_outputs)
        if sizes != (loop.m, loop.p):
            raise AWInputError(
                f"plant has {sizes[0]} inputs and {sizes[1]} outputs; the loop's plant has "
                f"{loop.m} inputs and {loop.p} outputs (the nonlinear plant replaces it)"
            )
        sys = plant
    else:
        raise AWInputError("plant must be an aw.sim.nonlinear.NonlinearPlant replacing the loop's "
                           f"linear plant, or None; got {type(plant).__name__}")
    sat = loop.saturation
    limits = (sat.lower, sat.upper) if saturated and sat is not None else None
    return simulate_system(sys, controller, limits, reference=reference,
                           duration=duration, L=gain, actuator=actuator, delay=delay,
                           estimator=estimator, dt=dt, output_dt=output_dt, x0_plant=x0_plant,
                           labels=labels, x0_estimator=x0_estimator, L_tilde=L_tilde)


def simulate_system(
    plant: control.StateSpace | NonlinearPlant,
    controller: control.StateSpace,
    saturation: tuple[ArrayLike, ArrayLike] | None,
    *,
    reference: Callable[[float], ArrayLike] | ArrayLike,
    duration: float,
    L: ArrayLike | None = None,
    actuator: control.StateSpace | None = None,
    delay: ArrayLike | None = None,
    estimator: control.StateSpace | None = None,
    dt: float | None = None,
    output_dt: float | None = None,
    x0_plant: ArrayLike | None = None,
    labels: dict[str, list[str]] | None = None,
    x0_estimator: ArrayLike | None = None,
    L_tilde: ArrayLike | None = None,
) -> SimulationResult:
    """Simulate the observer-based AW loop of eq. (2) / Fig. 1, Fig. 4, Fig. 5 from its parts.

    The general engine, for loops outside ``aw.core.loop.AWLoop``'s validation: ±inf limits,
    unstable parts, loops that diverge.

    Parameters
    ----------
    plant : P of eq. (1): ``control.StateSpace`` (A_p, B_p, C_p, D_p = 0) with m inputs and
        p outputs, or an :class:`aw.sim.nonlinear.NonlinearPlant` (e.g. eq. 29). Starts at
        ``x0_plant``, else at zero (StateSpace) or ``plant.x0``.
    controller : (A_c, B_c, C_c, D_c) of eq. (2), p inputs (e = r − y), m outputs (u_c).
    saturation : ``(lower, upper)``, each of length m (a scalar is broadcast), ±inf allowed;
        must satisfy lower ≤ 0 ≤ upper and lower < upper. ``None``: no saturation.
    reference : callable ``r(t) -> (p,)`` or a (p,) array meaning a step at t = 0.
    duration : simulated time in seconds (> 0).
    L : anti-windup gain of eq. (2), (n_c, m); ``None`` means zero.
    actuator : unmodelled actuator dynamics Δ_act (Fig. 4, eq. 31), m inputs, m outputs,
        between u_c and the saturation; its states start at zero.
    delay : (m,) input dead times in seconds (≥ 0) between u_p and the plant input. The AW
        term uses u_p before the delay; the plant input is 0 before t = 0.
    estimator : UIO of eq. (26) (Fig. 5): p inputs (y), m outputs (û_p); û_p replaces u_p in
        the AW term. Starts at zero or ``x0_estimator``.
    dt : fixed integration step; default from the fastest eigenvalue
        (``aw.sim.model``, "Default step").
    output_dt : sampling period of the returned traces (default: the step). When it is not
        a multiple of the step, the step is reduced so that it is.
    x0_plant : initial plant state (n_p,).
    labels : channel names, keys ``"y"`` (p names) and/or ``"u"`` (m names); defaults are
        the plant's labels.
    x0_estimator : initial estimator state (n_e,).
    L_tilde : direct feedthrough of the controller's output equation (m, m),
        ``u_c = C_c x_c + D_c e + L̃ (u_p − u_c)`` (``AWLoop.lure``); ``None`` means none.
        ``I + L̃`` must be a P-matrix (the algebraic loop through the saturation then has
        one solution, found exactly at each evaluation: ``aw.sim.pwl``). Not with an
        estimator.

    Returns
    -------
    SimulationResult
        t, r, y, u_c, u_p (before the dead time), x_c, u_act (with ``actuator``) and u_hat
        (with ``estimator``), sampled at ``k · output_dt`` for ``0 ≤ k · output_dt ≤
        duration``. A loop that diverges returns non-finite traces and emits a
        ``RuntimeWarning`` (loss of stability is a result, not an input error).

    Raises
    ------
    AWInputError
        (or its subclasses DimensionError, NonFiniteError) naming the offending quantity.

    Notes
    -----
    Fixed-step exponential integration (ETD2RK) with the linear blocks integrated exactly in
    each saturation mode; see ``aw.sim.integrator`` for the scheme and ``aw.sim.model`` for
    the default step and the accuracy measured against ``solve_ivp``.
    """
    T = validate.positive("duration", duration)
    model = build_model(plant, controller, saturation, L, actuator, delay, estimator,
                        x0_plant, x0_estimator, L_tilde)
    ref, r_const = validate.reference(reference, model.p)
    grid = time_grid(model, T, dt, output_dt)
    lab = validate.labels(plant, model.p, model.m, labels)

    Z, R, R_all = integrate(model, ref, r_const, grid)
    if R_all.size and not np.isfinite(R_all).all():
        k = int(np.flatnonzero(~np.isfinite(R_all).all(axis=1))[0])
        raise NonFiniteError(
            f"reference(t) returned NaN or infinite entries at t ≈ {(k + 1) // 2 * grid.h:g}"
        )
    if not np.isfinite(Z).all():
        warnings.warn("the simulated loop diverged (non-finite states)", RuntimeWarning,
                      stacklevel=2)
    t = np.arange(Z.shape[0]) * grid.sample
    return traces(model, Z, R, t, lab)
