"""Dynamic anti-windup: the L2 gain of any compensator's deviation loop, and the full-order
compensator that minimises it.

* ``deviation_gain`` — the certified L2 gain from the unconstrained controller output
  ``u_lin`` to the deviation ``y_unc − y`` (``aw.core.compensator.deviation_loop``) of a
  compensator of any order, the static observer gain included (``Compensator.static``):
  ``aw.iqc.iqc_analysis`` with performance, so any multiplier class, the numpy re-check and
  the frequency twin. The one measure on which static and dynamic designs are compared.
* ``full_order_design`` — the full-order (model-recovery) compensator of
  ``aw.core.compensator.full_order`` whose state feedback F minimises the sector-certified L2
  gain from u_lin to ``[y_d; ρ ‖G‖∞ u_d]`` (``y_d = y_unc − y``, the compensator's own
  control signal ``u_d`` weighted by ``effort`` ρ in units of the plant's gain; Turner &
  Postlethwaite's weighting). With ``x_aw`` the plant's deviation, ``u_d = −F x_aw``,
  ``v = u_lin − F x_aw`` at the dead-zone of the sector [0, K], ``V = x_awᵀ Q⁻¹ x_aw``, the
  sector inequality ``2 qᵀ U⁻¹ (K v − q) ≥ 0`` and the congruence ``diag(Q, U, I, I)``
  give, with ``Y = F Q``::

      [[Ap Q + Q Apᵀ + Bp Y + Yᵀ Bpᵀ,  Bp U − Yᵀ K,   0,     Q Cpᵀ,  −ρ Yᵀ],
       [           *               ,     −2U    ,   K,      0,      0  ],
       [           *               ,      *     , −γ² I,    0,      0  ],
       [           *               ,      *     ,   *,     −I,      0  ],
       [           *               ,      *     ,   *,      *,     −I  ]] ≺ 0,

  (``aw.iqc.design.sector_l2_lmi`` of the plant copy, the one statement of this LMI),
  ``Q ≻ 0``, ``U ≻ 0`` diagonal, jointly linear in (Q, U, Y, γ²): the L2 gain is below γ.
  The optimum is often a face (below: every F near 0 attains the floor), so a second SDP
  takes, among the F within ``GAIN_RTOL`` of the least γ, the least ``F Q Fᵀ``
  (``[[s I, Y], [Yᵀ, Q]] ⪰ 0``, s minimised): F = 0 where the IMC compensator is optimal.
  Feasible whenever the plant is stable (F = 0, the IMC compensator, and a large U), and
  for the global sector (K = I) no compensator, static or dynamic, certifies less than
  ‖G‖∞ (a large u_lin saturates the plant, whose response is then G's to q ≈ u_lin), which
  F = 0 attains: the L2 gain measures the structure only where the sector is local
  (K < I) or the weighting (``effort``) makes F = 0 suboptimal. ``F = Y Q⁻¹``. The SDP is
  solved in the plant's balanced coordinates and unit time; its certificate is re-checked
  in numpy, and the compensator it returns is certified again, independently, by
  ``deviation_gain`` (its own LMI, re-check and frequency twin) on the deviation loop's
  minimal realisation (``LureLoop.minimal``: every channel kept). Book appendix,
  :ref:`app-dynamic-aw`.

  With ``ball`` b the design must also certify the actuator's ball ‖Δ̃‖∞ < b of (22)
  (Turner, Herrmann & Postlethwaite's robust full-order synthesis): with model recovery the
  unconstrained loop decouples for every Δ̃ and the saturation, and what is left is the
  plant copy's Lur'e loop, in which Δ̃ sees ``z1 = u_d = −F x_aw``, the copy receives
  ``q − w1`` and the dead-zone ``v = u_lin + u_d + w1`` (book appendix,
  :ref:`app-dynamic-thp`). The robust LMI (21) of that loop
  (``aw.core.lmi.conditions.robust_lmi``, the one statement of it) in the same variables,
  ``A X → A Q + B Y`` and ``C X → −Y`` with ``X = I``, is linear in (Q, Y), and shares Q and
  Y with the L2 LMI: a common Lyapunov matrix, so the pair is a sufficient condition, a
  restriction of each. F = 0 satisfies (21) for every b (with Q large enough: the loop
  through Δ̃ is open), but the L2 LMI may need a smaller Q, so for a large b the joint
  problem can be infeasible (``LMIInfeasibleError``). ``actuator_margin`` certifies the
  ball of any compensator independently, on the whole augmented loop.
* ``reduced_order_design`` — a compensator of reduced order k: the plant's balanced
  truncation to k states as its dynamics (``aw.core.compensator.reduced_model``), its input
  matrices ``B`` and the v1 rows of ``D`` designed by the static L2 design of the deviation
  (``aw.iqc.design.l2_design``, ``output="deviation"``) on the augmented loop, where the
  compensator is a static gain: with A and C fixed the closed loop is affine in them, so the
  design is one SDP. The static gain is the case B = 0, so the bound is never above the
  best static gain's (to the solver's accuracy); with k = n_p the dynamics are the plant's
  copy, whose IMC choice attains the floor ‖G‖∞ in the global sector. Checked again by
  ``deviation_gain``.
* ``robust_compensator`` — a compensator of given dynamics (e.g. the plant's copy) whose
  input matrices are designed by the robust LMI (22) on the augmented loop: robustness to
  the actuator against the paper's H2 criterion, as (22) trades them for a static gain.
* ``h2_compensator`` — the same for the paper's nominal LMI (14): the input matrices that
  minimise the H2 bound of the augmented controller's state mismatch under the circle
  criterion. The static gain is the case ``B_aw = 0`` (the compensator's states then stay
  at rest and their mismatch is zero), so its bound is never above the static (14)'s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
from numpy.typing import ArrayLike

from aw.core.analysis import Margin, allowable_uncertainty
from aw.core.compensator import (
    Compensator,
    augmented_loop,
    deviation_loop,
    from_augmented_gain,
    full_order,
    plant_gain,
    reduced_model,
)
from aw.core.frequency import allowable_uncertainty_frequency
from aw.core.linalg import balancing_transformation, check_hurwitz
from aw.core.lmi import conditions as lmis
from aw.core.lmi.options import SolverOptions
from aw.core.lmi.problem import LMIProblem
from aw.core.loop import AWLoop
from aw.core.lure import LureLoop
from aw.core.scaling import time_scale
from aw.core.structured import GAMMA_CAP, structured_margin
from aw.core.synthesis import Design, nominal_design, robust_design
from aw.errors import AWInputError, LMIInfeasibleError, NumericalTroubleError
from aw.iqc.analysis import IQCResult, iqc_analysis
from aw.iqc.design import l2_design, sector_l2_lmi
from aw.iqc.multipliers import Multiplier

__all__ = ["GAIN_RTOL", "actuator_margin", "actuator_margins", "certified_deviation_gain",
           "deviation_gain",
           "full_order_design", "h2_compensator", "reduced_order_design", "robust_compensator"]

#: relative amount by which the independent analysis of a designed compensator may exceed
#: the design's own bound: both are interior-point optima of LMIs of the same gain (the
#: design's on the plant copy, the analysis's on the deviation loop's minimal realisation),
#: each to the solver's accuracy (about 1e-7 relative at the default tolerances).
GAIN_RTOL = 1e-4


#: the strictness δ of the analysis is divided by this when its gain exceeds the design's
#: bound by more than ``GAIN_RTOL``: δ biases the least γ of the analysis upwards (on the servo
#: loop in the sector [0, 0.9], by 2.2e-4 relative at δ = 1e-6, 1.3e-5 at 1e-7, none at
#: 1e-8), and a certificate at a smaller δ is as valid (re-checked at its own δ)
STRICTNESS_RETRY = 100.0


def _analysed(loop: AWLoop, comp: Compensator, gamma: float, what: str,
              options: SolverOptions | None) -> tuple[IQCResult, bool]:
    """The independent deviation analysis of a designed compensator and whether its gain is
    within ``GAIN_RTOL`` of the design's bound γ; where it is not, the analysis once more at
    the strictness δ / ``STRICTNESS_RETRY``."""
    opts = options or SolverOptions()
    try:
        check = deviation_gain(loop, comp, options=opts)
    except LMIInfeasibleError as exc:
        raise LMIInfeasibleError(f"{what}: the analysis of the returned compensator "
                                 f"certifies no gain ({exc})") from None
    if check.l2_gain is None or check.l2_gain > gamma * (1.0 + GAIN_RTOL):
        finer = replace(opts, strictness=opts.delta / STRICTNESS_RETRY)
        try:
            retry = deviation_gain(loop, comp, options=finer)
        except LMIInfeasibleError:  # the first analysis stands
            retry = None
        if retry is not None and retry.l2_gain is not None and (
                check.l2_gain is None or retry.l2_gain < check.l2_gain):
            check = retry
    return check, bool(check.l2_gain is not None and check.l2_gain <= gamma * (1.0 + GAIN_RTOL))


def deviation_gain(loop: AWLoop, comp: Compensator, multiplier: Multiplier | str = "sector",
                   *, options: SolverOptions | None = None, escalate: bool = True,
                   ) -> IQCResult:
    """The certified L2 gain ``u_lin → y_unc − y`` of the loop with ``comp``, analysed on
    the minimal realisation of the deviation loop (``aw.core.compensator.deviation_loop``,
    ``LureLoop.minimal``: the same transfer functions of every channel, checked on a
    frequency grid; the states removed are stable).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9) with its saturation.
    comp : Compensator
        Any order; ``Compensator.static(L)`` for the observer gain L.
    multiplier : Multiplier or str, default "sector"
        The IQC class (``aw.iqc.iqc_analysis``).
    options : SolverOptions or None, default None
        Solver settings.
    escalate : bool, default True
        As ``aw.iqc.iqc_analysis`` (``False``: one solve at the default strictness).

    Returns
    -------
    IQCResult
        ``l2_gain`` the certified bound, ``verified`` its re-check and twin.

    Raises
    ------
    LMIInfeasibleError
        No multiplier of the class certifies a finite gain (e.g. no AW on a loop the
        circle criterion does not cover).
    """
    # the deviation loop's minimal realisation: the same channels on fewer states (for a
    # plant-copy compensator on the bench 37 → 11, the analysis's SDP 3.1 s → 0.6 s, the gain
    # equal to 3e-9); ``LureLoop.minimal`` keeps the loop where it cannot show that
    return iqc_analysis(deviation_loop(loop, comp).minimal(), multiplier, performance=True,
                        options=options, escalate=escalate)


def certified_deviation_gain(loop: AWLoop, comp: Compensator, *,
                             options: SolverOptions | None = None, escalate: bool = True,
                             ) -> tuple[float | None, str | None]:
    """``deviation_gain`` as a figure to report: the certified gain, or ``None`` and why
    (no certificate, or its re-check or frequency twin failed).

    Parameters
    ----------
    loop, comp, options, escalate : as for ``deviation_gain`` (sector multiplier).

    Returns
    -------
    (gain, reason) : tuple of (float or None, str or None)
        The gain and ``None``, or ``None`` and a one-line reason.
    """
    try:
        res = deviation_gain(loop, comp, options=options, escalate=escalate)
    except (LMIInfeasibleError, NumericalTroubleError) as exc:
        text = str(exc).strip()
        return None, ("one solve at the default strictness: " if not escalate else "") + (
            text.splitlines()[0] if text else type(exc).__name__)
    if not res.verified:
        return None, "the re-check or the frequency twin failed"
    return res.l2_gain, None


def full_order_design(loop: AWLoop, *, effort: float = 1.0, ball: float | None = None,
                      options: SolverOptions | None = None) -> Design:
    """The full-order compensator minimising the sector-certified L2 gain u_lin →
    ``[y_unc − y; ρ ‖G‖∞ u_d]`` (module docstring).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9), a stable plant; its sector K (``loop.sector``).
    effort : float, default 1.0
        ρ ≥ 0, the weight of the compensator's control signal u_d against the deviation, in
        units of ‖G‖∞ (``plant_gain``; the output is ``[y_d; ρ ‖G‖∞ u_d]``, so ρ = 1 charges
        u_d as much as the deviation it would cause through the plant's gain, free of the
        loop's units; 0: the deviation alone, whose optimum is degenerate).
    ball : float or None, default None
        b > 0: the design must certify ``Δ_act = I + Δ̃`` for every ‖Δ̃‖∞ < b (the robust
        LMI (21) of the plant copy's loop with the same Q and Y, module docstring), in the
        loop's sector; ``None``: no robustness constraint.
    options : SolverOptions or None, default None
        Solver settings.

    Returns
    -------
    Design
        ``compensator`` (order n_p, ``D = 0``), ``L`` zero (no static part), ``l2_bound``
        the design's certified γ (a bound of the gain u_lin → y_unc − y too), ``deviation``
        the independent analysis of u_lin → y_unc − y, ``gamma_certified`` the ball b (or
        ``None``), method ``"full-order AW"`` (``"full-order AW, robust"`` with a ball);
        ``verified`` when the design's re-check, the analysis's re-check and twin pass and
        the analysis's gain is within ``GAIN_RTOL`` of γ.

    Raises
    ------
    AWInputError
        ``effort`` not a finite number ≥ 0, or ``ball`` not a finite number > 0.
    UnstablePlantError
        The plant is not Hurwitz (the full-order synthesis needs a stable plant).
    LMIInfeasibleError
        The solver found no certificate (or its re-check failed), or the analysis of the
        returned compensator certifies no gain.
    """
    if isinstance(effort, bool) or not isinstance(effort, int | float) \
            or not math.isfinite(effort) or effort < 0:
        raise AWInputError(f"full_order_design: effort must be a finite number ≥ 0, got "
                           f"{effort!r}")
    if ball is not None and (isinstance(ball, bool) or not isinstance(ball, int | float)
                             or not math.isfinite(ball) or ball <= 0):
        raise AWInputError(f"full_order_design: ball must be a finite number > 0, got "
                           f"{ball!r}")
    check_hurwitz(loop.Ap, "plant A")
    Ap, Bp, Cp = loop.Ap, loop.Bp, loop.Cp
    n, m = loop.n_plant, loop.m
    K = np.asarray(loop.sector, dtype=float)
    rho = float(effort)
    # balanced plant coordinates x = T x̃ in unit time τ = ω t: the gain is invariant
    omega = time_scale(Ap)
    T, _ = balancing_transformation(Ap / omega, Bp / omega, Cp)
    Ti = np.linalg.inv(T)
    # and the output in units of ‖G‖∞ (the floor of the gain, appendix): γ/s is about 1
    scale = plant_gain(loop)
    A, B, C = Ti @ Ap @ T / omega, Ti @ Bp / omega, Cp @ T / scale

    def problem(g_cap: float | None) -> LMIProblem:
        """The LMI with γ² free (``None``: minimised) or capped, F Q Fᵀ ⪯ s I minimised."""
        prob = LMIProblem("full-order AW design (L2 gain u_lin → [y_unc − y; ρ‖G‖ u_d], "
                          "sector)" + ("" if ball is None else f", robust (ball {ball:g})")
                          + ("" if g_cap is None else ", least F at the optimum"))
        prob.symmetric("Q", n)
        prob.vector("u", m)
        prob.matrix("Y", (m, n))
        prob.scalar("g" if g_cap is None else "s")

        def lmi(val: SimpleNamespace, ops: SimpleNamespace):
            # the sector L2 LMI of the plant copy ẋ = (A + B F) x + B q, v = u_lin − F x,
            # z = [C x; −ρ F x], with X = Q and Y = F Q
            XCz = ops.bmat([[val.Q @ C.T, -rho * val.Y.T]])
            g = val.g if g_cap is None else g_cap
            return sector_l2_lmi(ops, A @ val.Q + B @ val.Y, B @ ops.diag(val.u),
                                 -val.Y.T @ K, XCz, ops.diag(val.u), K, g)

        prob.add("full-order AW LMI (sector)", lmi)
        if ball is not None:
            def robust(val: SimpleNamespace, ops: SimpleNamespace):
                # (21) of the copy's loop ẋ = (A + B F) x + B (w2 − w1), z1 = −F x,
                # v = −F x + w1 (+ u_lin), in the variables of the L2 LMI: with X = I the
                # blocks A X and C X are A Q + B Y and −Y (the congruence by Q)
                lp = LureLoop(A=A @ val.Q + B @ val.Y, B1=-B, B2=B, C1=-val.Y, C2=-val.Y,
                              D21=np.eye(m), D22=np.zeros((m, m)), sector=K,
                              Cz=np.zeros((0, n)))
                return lmis.robust_lmi(lp, np.eye(n), 1.0 / float(ball) ** 2, ops.bmat,
                                       t=float(ball))

            prob.add("robust LMI (21) of the plant copy, ‖Δ̃‖∞ < ball", robust)
        prob.add("Q > 0", lambda val, ops: val.Q, ">0")
        prob.add("U > 0", lambda val, ops: ops.diag(val.u), ">0")
        if g_cap is None:
            prob.minimise(lambda val: val.g)
        else:
            prob.add("F Q Fᵀ ⪯ s I", lambda val, ops: ops.bmat([[val.s * np.eye(m), val.Y],
                                                               [val.Y.T, val.Q]]),
                     ">0", strict=False)
            prob.minimise(lambda val: val.s)
        return prob

    best = problem(None).solve(options)
    # the optimum is often a face (for the global sector every F near 0 attains the floor
    # ‖G‖∞): among the F within GAIN_RTOL of it, the least F Q Fᵀ, so the compensator is
    # well defined (F = 0, IMC, where it is optimal)
    g_cap = float(best.values.g) * (1.0 + GAIN_RTOL) ** 2
    try:
        sol = problem(g_cap).solve(options)
    except LMIInfeasibleError:
        # the solver does not decide the selection (the capped set is thin where the
        # optimum sits at the strictness's edge): the optimum's own F, certified, stands
        sol, g_cap = best, float(best.values.g)
    F = sol.values.Y @ np.linalg.inv(sol.values.Q) @ Ti
    gamma = float(np.sqrt(g_cap)) * scale
    comp = full_order(loop, F)
    check, agrees = _analysed(loop, comp, gamma, "full-order AW design", options)
    return Design(L=np.zeros((loop.n_controller, m)), h2_bound=None,
                  gamma_certified=None if ball is None else float(ball),
                  method="full-order AW" + ("" if ball is None else ", robust"),
                  Qc=None, Rc=None, alpha=None,
                  certificate=sol.certificate, l2_bound=gamma, compensator=comp,
                  deviation=check, deviation_agrees=agrees)


def reduced_order_design(loop: AWLoop, order: int, *,
                         options: SolverOptions | None = None) -> Design:
    """The compensator of order ``order`` on the plant's balanced truncation whose input
    matrices minimise the sector-certified L2 gain u_lin → y_unc − y (module docstring).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9), a stable plant; its sector K.
    order : int
        1 ≤ order ≤ n_p (``aw.core.compensator.reduced_model``).
    options : SolverOptions or None, default None
        Solver settings.

    Returns
    -------
    Design
        ``compensator`` (order ``order``; ``A`` and ``C`` of the truncation, ``B`` and the
        v1 rows of ``D`` designed, the v2 rows zero, so the loop stays well posed), ``L``
        zero, ``l2_bound`` the design's certified γ, ``deviation`` the independent analysis,
        method ``"reduced-order AW"``; ``verified`` as for ``full_order_design``.

    Raises
    ------
    AWInputError
        ``order`` out of range, the plant not Hurwitz.
    LMIInfeasibleError
        No certificate, or the analysis of the returned compensator certifies no gain.
    """
    dyn = reduced_model(loop, order)
    aug, _ = augmented_loop(loop, dyn)
    # the least gain among the optimum's face, so the compensator is well defined
    d = l2_design(aug, output="deviation", least_gain=GAIN_RTOL, options=options)
    comp = from_augmented_gain(loop, dyn, d.L)
    gamma = float(d.l2_bound)
    check, agrees = _analysed(loop, comp, gamma, "reduced-order AW design", options)
    return Design(L=np.zeros((loop.n_controller, loop.m)), h2_bound=None, gamma_certified=None,
                  method="reduced-order AW", Qc=None, Rc=None, alpha=None,
                  certificate=d.certificate, l2_bound=gamma, compensator=comp,
                  deviation=check, deviation_agrees=agrees)


def _on_augmented(loop: AWLoop, dynamics: Compensator, method: str,
                  static: Callable[[AWLoop], Design]) -> Design:
    """The compensator with the given dynamics whose input matrices are the static gain
    L̂ = −[D_v1; B_aw] that ``static`` designs on the augmented loop (``augmented_loop``,
    ``from_augmented_gain``): the one way a static design, (14) or (22), designs a
    compensator's inputs; the design's figures are kept, ``L`` is zero."""
    dyn = dynamics.checked(loop)
    aug, _ = augmented_loop(loop, dyn)
    d = static(aug)
    return replace(d, L=np.zeros((loop.n_controller, loop.m)), method=method,
                   compensator=from_augmented_gain(loop, dyn, d.L))


def robust_compensator(loop: AWLoop, dynamics: Compensator, *, Qc: ArrayLike | None = None,
                       Rc: ArrayLike | None = None, alpha: tuple[float, float] = (1.0, 1.0),
                       options: SolverOptions | None = None) -> Design:
    """A dynamic compensator with the given dynamics whose input matrices are designed by
    the robust LMI (22): the compensator is a static gain L̂ = −[D_v1; B_aw] on the
    controller with its states appended (``aw.core.compensator.augmented_loop``), so (22)
    designs ``B_aw`` and ``D_v1`` jointly for ``A_aw``, ``C_aw`` fixed, trading the
    certified allowable uncertainty ‖Δ̃_act‖∞ < γ against the H2 bound of the augmented
    controller's state mismatch (the paper's criterion, over n_c + n_aw states).

    The static gain is the case ``B_aw = 0``: (22) on the augmented loop can do at least as
    well as on the loop itself, and where the compensator copies the plant, the measured
    plant input lets it certify far more than any static gain (book, chapter 10).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    dynamics : Compensator
        Its ``A`` and ``C`` (and the rows of ``D`` into v2, zero) are kept; e.g.
        ``full_order(loop, 0)``, the plant's copy.
    Qc, Rc : array_like or None
        Weights of (13) over the augmented controller's n_c + n_aw states and the m inputs.
    alpha : tuple of float, default (1, 1)
        (α1, α2) of (22).
    options : SolverOptions or None, default None
        Solver settings.

    Returns
    -------
    Design
        ``compensator`` (the dynamics with the designed ``B`` and ``D``), ``L`` zero,
        ``gamma_certified`` and ``h2_bound`` of (22) on the augmented loop, method
        ``"robust (22), dynamic"``.

    Raises
    ------
    LMIInfeasibleError
        As ``aw.core.synthesis.robust_design``.
    """
    return _on_augmented(loop, dynamics, "robust (22), dynamic",
                         lambda aug: robust_design(aug, Qc, Rc, alpha=alpha, options=options))


def h2_compensator(loop: AWLoop, dynamics: Compensator, *, Qc: ArrayLike | None = None,
                   Rc: ArrayLike | None = None, options: SolverOptions | None = None,
                   ) -> Design:
    """A dynamic compensator with the given dynamics whose input matrices are designed by
    the paper's nominal LMI (14) on the augmented loop (``aw.core.synthesis.nominal_design``
    over ``L̂ = −[D_v1; B_aw]``, ``aw.core.compensator.augmented_loop``; the LMI is the
    static design's, not restated): the least H2 bound of the augmented controller's state
    mismatch, eqs. (12)–(13) over its n_c + n_aw states, under the circle criterion.

    The static gain L is the case ``B_aw = 0``, ``D_v1 = −L``: the compensator's states are
    then never excited, so their mismatch is zero and the index is the static one's with
    the controller's block of ``Qc``. The design's bound is therefore never above the static
    design (14)'s with that block (to the solver's accuracy; book, chapter 10).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    dynamics : Compensator
        Its ``A`` and ``C`` (and the zero v2 rows of ``D``) are kept; e.g.
        ``aw.core.compensator.reduced_model(loop, k)``.
    Qc, Rc : array_like or None
        Weights of (13) over the augmented controller's n_c + n_aw states and the m inputs
        (``None``: identity; a vector: its diagonal).
    options : SolverOptions or None, default None
        Solver settings.

    Returns
    -------
    Design
        ``compensator`` (the dynamics with the designed ``B`` and ``D``), ``L`` zero,
        ``h2_bound`` of (14) on the augmented loop (with its ``h2_certificate`` where it
        was tightened), method ``"nominal (14), dynamic"``.

    Raises
    ------
    AWInputError
        Malformed weights, or dynamics that do not fit the loop.
    LMIInfeasibleError
        As ``aw.core.synthesis.nominal_design``.
    """
    return _on_augmented(loop, dynamics, "nominal (14), dynamic",
                         lambda aug: nominal_design(aug, Qc, Rc, options=options))


def actuator_margin(loop: AWLoop, comp: Compensator, *, options: SolverOptions | None = None,
                    ) -> tuple[Margin, float]:
    """The certified allowable actuator uncertainty of a compensator: the largest γ with
    ``Δ_act = I + Δ̃``, ‖Δ̃‖∞ < γ, certified by (21) with the paper's multiplier (20)
    (``aw.core.analysis.allowable_uncertainty``, Table I's analysis) on the augmented loop
    (``aw.core.compensator.augmented_loop``), in the loop's sector, with its exact
    frequency-domain twin.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9) with its sector.
    comp : Compensator
        Any order (``Compensator.static(L)`` for an observer gain).
    options : SolverOptions or None, default None
        Solver settings.

    Returns
    -------
    (margin, twin) : tuple of (Margin, float)
        The LMI's γ with its certificate (value 0 where nothing is certified), and the
        twin's value (``inf`` where the loop through Δ̃ is open, e.g. the IMC compensator).
    """
    aug, L_hat = augmented_loop(loop, comp)
    margin = allowable_uncertainty(aug, L_hat, options=options)
    return margin, float(allowable_uncertainty_frequency(aug.lure(L_hat)).value)


def actuator_margins(loop: AWLoop, comp: Compensator, *, enough: float | None = None,
                     options: SolverOptions | None = None) -> dict[str, Margin]:
    """A compensator's certified allowable actuator uncertainty under each of Table I's three
    descriptions of ``Δ_act = I + Δ̃``, on the augmented loop (``augmented_loop``):

    * ``"paper"``: ‖Δ̃‖∞ < γ by (21) with the multiplier (20) (``actuator_margin``);
    * ``"relaxed"``: the same with a free diagonal sector weight
      (``aw.core.analysis.allowable_uncertainty(..., multiplier="relaxed")``);
    * ``"dscaled"``: a diagonal Δ̃, each channel ‖δ_i‖∞ < γ, with constant D-scales
      (``aw.core.structured.structured_margin``).

    Both larger classes contain the paper's multiplier (sector weight I, scales I), so its
    certificate certifies its γ under them too: each is the larger of its own search and the
    paper's γ, with the certificate of the one reported (the note says which). Where a
    compensator all but opens the loop through Δ̃ the paper's γ reaches the analyses' cap
    ``GAMMA_CAP`` (γ_Δ = 1/γ² at the solver's tolerance, where a search stops short of it for
    want of precision, not of a certificate); no description reports more than the cap, so
    no search is run there. With ``enough`` none is run either where the paper's γ already
    exceeds it (e.g. ‖Δ̃_act‖∞ of (31): the ball is certified under every description, and
    the value reported is the paper's, a lower bound, as the note says).

    Parameters
    ----------
    loop, comp, options : as ``actuator_margin``.
    enough : float or None, default None
        A γ beyond which the larger classes are not searched (above).

    Returns
    -------
    dict of str to Margin
        ``"paper"``, ``"relaxed"``, ``"dscaled"``: each γ with its certificate (value 0 and
        no certificate where nothing is certified).
    """
    aug, L_hat = augmented_loop(loop, comp)
    paper = allowable_uncertainty(aug, L_hat, options=options)
    out = {"paper": paper}
    at_cap = paper.verified and paper.value >= GAMMA_CAP * (1.0 - 1e-6)
    settled = at_cap or (enough is not None and paper.verified and paper.value > enough)
    searches = {"relaxed": lambda: allowable_uncertainty(aug, L_hat, multiplier="relaxed",
                                                         options=options),
                "dscaled": lambda: structured_margin(aug, L_hat, options=options)}
    for name, search in searches.items():
        own = None if settled else search()
        if own is not None and own.verified and own.value >= paper.value:
            out[name] = Margin(own.value, own.certificate, f"{name}: its own certificate")
        else:
            out[name] = Margin(paper.value, paper.certificate,
                               f"{name}: the paper's certificate (sector weight I, scales I)"
                               + (" at the cap" if at_cap else
                                  ", beyond what is asked" if settled else
                                  ", above the search's"))
    return out
