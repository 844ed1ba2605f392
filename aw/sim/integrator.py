"""Fixed-step exponential integration of the stacked loop (:class:`aw.sim.model.LoopModel`).

Integration scheme
------------------
All states are stacked as ``z = [x_p; x_c; x_act; x_est]``. While no saturation channel
changes between free / at-upper / at-lower, the loop is linear, ``ż = A_μ z + W w(t)``,
with ``A_μ`` the closed loop in saturation *mode* μ (free channels pass ``u_act``, saturated
channels hold their limit). Each fixed step of length ``h`` is an exponential (ETD2RK,
Cox–Matthews) step on that split, μ being the mode at the start of the step:

* ``Φ = e^{A_μ h}``, ``Γ₁ = h φ₁(h A_μ) W``, ``Γ₂ = h φ₂(h A_μ) W`` (first-order hold) are
  computed once per mode (``expm`` of one block matrix, Van Loan; cached, at most 3^m);
* ``w`` holds what is not in ``A_μ``: the reference r, the mismatch between the true
  ``sat(u_act)`` and the mode's affine model of it, the delayed plant inputs and, for a
  nonlinear plant, the residual of its Jacobian linearisation at ``x0``;
* predictor ``a = Φ z_n + Γ₁ w_n + Γ₂ Δw_known`` with the change over the step of the
  inputs known in advance: r(t_n) → r(t_{n+1}⁻) and the delayed inputs from the ring
  buffer (when every dead time is ≥ h);
* corrector ``z_{n+1} = a + Γ₂ (w(a, t_{n+1}) − w_n − Δw_known)``; it vanishes (and is
  skipped) for a linear plant unless a channel switches mode inside the step, which costs
  an O(h²) local error per switch;
* for a linear plant without dead time a switch is not corrected but
  located (:func:`located_step`): the step is split at the switch time, the root of the
  switching channel's ``v − limit`` on the mode's exact solution (Newton, one ``expm`` per
  iterate, only on the steps where a mode changes), and each part is integrated exactly in
  its mode.

So the linear blocks, however stiff (the 500/1000 rad/s actuator of eq. 31, a fast
controller pole), are integrated exactly: the scheme is exact (to the switch times'
tolerance) for a linear plant without delay and a reference that is a step or linear
between grid points, and second order otherwise (first-order hold of r(t), of the delayed
input and of the nonlinear residual; a switch of a loop with dead time). A callable
reference is sampled at ``t_{n+1} − 10⁻⁷ h`` and at ``t_{n+1}``, so a jump of r(t) on the
step grid is taken exactly; a jump between grid points is smeared over one step.

With the direct feedthrough L̃ (``AWLoop.lure``) the saturation input depends on its own
output, ``u_p = sat(v + G u_p)``: ``u_p`` is found exactly at each evaluation by
``aw.sim.pwl.PWLSaturation`` (one linear solve per saturation pattern), the mode key is the
pattern of that solution, and in the mode ``u_p = P_μ v + c_μ`` replaces the diagonal
selection ``diag(free) v`` in ``A_μ`` and in the mismatch entry of ``w``.

The delay uses a ring buffer of past ``u_p`` on the step grid, interpolated linearly when
``τ_i`` is not a multiple of ``h``; a dead time shorter than ``h`` uses the predictor's
``u_p`` at the end of the step.

Pieces
------
``aw.sim.stepping`` (the per-mode matrices, the ring buffer, the reference on the grid),
:func:`located_step` (a step split at its switches) and :func:`integrate`, whose step loop
for a linear plant is kept in one function on local variables: it runs 10⁴–10⁵ times per
simulation, and the helpers it calls are closures bound to locals before the loop. A
nonlinear plant's step loop is ``aw.sim.nonlinear_loop``: the same scheme with each mode's
predictor and corrector folded into one matrix each.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from aw.sim.model import LoopModel, TimeGrid
from aw.sim.nonlinear_loop import integrate_nonlinear
from aw.sim.pwl import PWLSaturation
from aw.sim.stepping import ModeCache, delay_line, start

__all__ = ["MAX_SWITCHES", "SWITCH_TOL", "integrate", "located_step"]

#: most saturation switches located inside one step (beyond: the step's plain corrector)
MAX_SWITCHES = 8
#: a located switch time is accepted when the Newton update is below this fraction of h
SWITCH_TOL = 1e-12


def located_step(modes: ModeCache, model: LoopModel, z: np.ndarray, r0: np.ndarray,
                 dr: np.ndarray, key: bytes, h: float,
                 saturate: Callable[[np.ndarray], tuple[np.ndarray, bytes]],
                 predicted: np.ndarray | None = None) -> np.ndarray | None:
    """One step of a linear loop without dead time in which the saturation mode changes,
    split at its switch times and each part integrated exactly in its mode.

    In a mode the saturation is affine, ``u_p = P_μ v + c_μ`` (the held channels at their
    limits; with the feedthrough L̃ the pattern's solution of ``u_p = sat(v + G u_p)``,
    ``aw.sim.pwl``), so the loop is linear and w = [r; u_p − P_μ v_z] is affine in time
    over the step (r on its first-order hold from ``r0`` by ``dr``): the mode's solution
    z(s) = Φ(s) z + Γ₁(s) w₀ + Γ₂(s) s ẇ is exact. Where the mode at the end of the step
    differs, each changed channel's switch is the root of g(s) = σ_c(s) − limit, σ = v + G u_p
    the signal entering the saturation (σ = v without L̃), found by Newton on that exact
    solution (the derivative from ż = A_μ z + W w), kept inside its bracket; the earliest
    switch ends the part, the channel's status changes there, and the rest of the step
    starts again from the switch. So the step is exact up to the switch times' tolerance
    (``SWITCH_TOL`` h), where the plain corrector leaves an O(h²) error per switch.

    Parameters
    ----------
    modes : ModeCache
        The loop's per-mode matrices.
    model : LoopModel
        A loop with a linear plant and no dead time.
    z : numpy.ndarray
        (n,) state at the step's start.
    r0, dr : numpy.ndarray
        (p,) the reference at the start and its change over the step.
    key : bytes
        The mode at the step's start.
    h : float
        The step.
    saturate : callable
        ``v ↦ (u_p, key)``, the saturation (with L̃: ``aw.sim.pwl.PWLSaturation``).
    predicted : numpy.ndarray, optional
        The state at the step's end in the start mode (the integrator's predictor), which
        saves its ``expm``; computed when not given.

    Returns
    -------
    numpy.ndarray or None
        (n,) the state at the step's end; ``None`` when more than ``MAX_SWITCHES`` switches
        or no bracketed root were met (the caller then takes the plain corrector).
    """
    Cv, Dv, lo, hi, G = model.Cv, model.Dv, model.lower, model.upper, model.G
    W = modes.W
    m = Cv.shape[0]
    slope = dr / h
    t = 0.0
    for _ in range(MAX_SWITCHES + 1):
        status = np.frombuffer(key, dtype=float)
        P = modes[key][3]
        lim = np.where(status > 0, hi, np.where(status < 0, lo, 0.0))
        if G is None:
            c_mode, S = lim, np.eye(m)  # u_p = diag(free) v + c, σ = v
        else:
            held = (status != 0).astype(float)
            c_mode = np.linalg.solve(np.eye(m) - (1.0 - held)[:, None] * G, held * lim)
            S = np.eye(m) + G @ P  # σ = v + G u_p = S v + G c
        r_t = r0 + t * slope
        vz = Cv @ z
        v = vz + Dv @ r_t
        up = P @ v + c_mode  # the mode's own input
        w0 = np.concatenate((r_t, up - P @ vz))
        wdot = np.concatenate((slope, P @ (Dv @ slope)))
        A = modes.A(key)
        shift = np.zeros(m) if G is None else G @ c_mode

        def state(s: float, z=z, w0=w0, wdot=wdot, key=key) -> np.ndarray:
            Phi, G1, G2 = modes.part(key, s)
            return Phi @ z + G1 @ w0 + G2 @ (wdot * s)

        rest = h - t
        z_end = predicted if t == 0.0 and predicted is not None else state(rest)
        _, key_end = saturate(Cv @ z_end + Dv @ (r0 + h * slope))
        end = np.frombuffer(key_end, dtype=float)
        changed = np.flatnonzero(end != status)
        if changed.size == 0:
            return z_end
        first = None  # (s, channel, its new status, z(s))
        for c in changed.tolist():
            old = status[c]
            limit = (hi[c] if end[c] > 0 else lo[c]) if old == 0 else (hi[c] if old > 0 else lo[c])
            new = end[c] if old == 0 else 0.0
            Sc = S[c] @ Cv
            Sd = S[c] @ Dv

            def g(s: float, zs: np.ndarray, Sc=Sc, Sd=Sd, lim_c=limit - shift[c],
                  r_t=r_t) -> float:
                return float(Sc @ zs + Sd @ (r_t + s * slope) - lim_c)

            a, b = 0.0, rest
            ga, gb = g(0.0, z), g(rest, z_end)
            if ga * gb > 0 or not (np.isfinite(ga) and np.isfinite(gb)):
                return None  # no sign change: a switch this scheme cannot place
            s = a - ga * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
            zs = state(s)
            for _ in range(50):
                gs = g(s, zs)
                if gs == 0.0:
                    break
                if gs * ga < 0:
                    b, gb = s, gs
                else:
                    a, ga = s, gs
                dg = float(Sc @ (A @ zs + W @ (w0 + wdot * s)) + Sd @ slope)
                step = -gs / dg if dg != 0.0 else np.inf
                s_new = s + step
                if not (a < s_new < b):
                    s_new = 0.5 * (a + b)  # Newton left the bracket: bisect
                done = abs(s_new - s) <= SWITCH_TOL * h
                s = s_new
                zs = state(s)
                if done:
                    break
            else:
                return None
            if first is None or s < first[0]:
                first = (s, c, new, zs)
        s, c, new, zs = first
        nxt = status.copy()
        nxt[c] = new
        z, t, key = zs, t + s, nxt.tobytes()
    return None



def integrate(
    model: LoopModel,
    ref: Callable[[float], np.ndarray] | None,
    r_const: np.ndarray,
    grid: TimeGrid,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fixed-step ETD2RK with per-mode exact matrices (module docstring).

    Parameters
    ----------
    model : LoopModel
        The stacked loop.
    ref : callable or None
        The reference ``r(t)`` returning a (p,) array, or ``None`` for the step
        ``r_const``.
    r_const : numpy.ndarray
        (p,) r(0) (the step's value for ``ref=None``).
    grid : TimeGrid
        The step and the output sampling.

    Returns
    -------
    Z : numpy.ndarray
        (N, n) stacked states at the output samples, ``N = n_steps // every + 1``.
    R : numpy.ndarray
        (N, p) the reference at the output samples.
    R_all : numpy.ndarray
        (2 n_steps + 1, p) every value of r(t) that was evaluated (to check it for
        finiteness; (0, p) for a step reference).

    Notes
    -----
    Per step, with μ the saturation mode at t_n: the predictor ``a`` integrates the loop
    exactly for inputs that are known in advance (r(t_n), r(t_{n+1}^-), delayed inputs from
    the ring buffer when every dead time is ≥ h) and the state-dependent terms frozen at
    their t_n values; the corrector adds ``Γ₂ (w(a) − w_pred)`` for what changed in the
    state-dependent terms (a saturation switch, the nonlinear residual, a dead time < h).
    Without such a change the corrector vanishes and is skipped.
    """
    h, n_steps = grid.h, grid.n_steps
    p, m = model.p, model.m
    Cv, Dv, lo, hi = model.Cv, model.Dv, model.lower, model.upper
    modes = ModeCache(model, h)
    m_d = model.delayed.size
    has_delay = m_d > 0
    line = delay_line(model.delayed, model.tau, h) if has_delay else None
    if model.nonlinear is not None:
        return integrate_nonlinear(model, ref, r_const, grid, modes,
                                   None if model.G is None else
                                   PWLSaturation(model.G, lo, hi), line)
    if model.G is None:
        def saturate(v: np.ndarray) -> tuple[np.ndarray, bytes]:
            up = np.minimum(np.maximum(v, lo), hi)
            return up, np.sign(v - up).tobytes()
    else:  # the feedthrough's algebraic loop u_p = sat(v + G u_p), solved exactly
        saturate = PWLSaturation(model.G, lo, hi)

    known_ud = True  # delayed inputs over a step known before the step (all τ >= h)
    if line is not None:
        store, u_delayed, known_ud = line.store, line.at, line.known

    const_r = ref is None
    # the corrector can be skipped when the mode at the predictor is unchanged
    skip_ok = known_ud
    # a loop without dead time: a switch inside a step is located
    locate = not has_delay
    # the predictor has known end-of-step inputs to account for
    has_slope = not const_r or (has_delay and known_ud)
    Z, R_out, R_all, r_step, r_n, keep = start(model, ref, r_const, grid)
    zeros_pm = np.zeros(p + m)
    zeros_d = np.zeros(m_d)

    # --- signals at t = 0
    z = model.z0.copy()
    ud = None
    if has_delay:
        ud = u_delayed(0)  # zero: the plant input before t = 0
    vz = Cv @ z
    v = vz + Dv @ r_n
    up, key = saturate(v)
    if has_delay:
        store(0, up)

    # --- the step loop: predictor, corrector, signals at the start of the next step
    with np.errstate(all="ignore"):
        for k in range(n_steps):
            G12, G123, G2, Pm = modes[key]
            du = up - Pm @ vz
            # r(t_{n+1}^-) closes this step's first-order hold, r(t_{n+1}) opens the next
            r_end, r_1 = r_step(k)
            # w_n and the known change dw of w over the step (r, the feedthrough D_v r of
            # the free channels, the delayed inputs); dw = 0 for a step reference, no delay
            if const_r:
                dw_r = zeros_pm
            else:
                dr = r_end - r_n
                dw_r = np.concatenate((dr, Pm @ (Dv @ dr)))
            if has_delay:
                w_n = np.concatenate((r_n, du, ud))
                if known_ud:
                    ud_end = u_delayed(k + 1)
                    dw = np.concatenate((dw_r, ud_end - ud))
                else:
                    dw = np.concatenate((dw_r, zeros_d))
            else:
                w_n = np.concatenate((r_n, du))
                dw = dw_r
            if has_slope:
                a = G123 @ np.concatenate((z, w_n, dw))
            else:
                a = G12 @ np.concatenate((z, w_n))

            # state-dependent terms at the predictor
            vz_a = Cv @ a
            v_a = vz_a + Dv @ r_end
            up_a, key_a = saturate(v_a)
            if has_delay:
                store(k + 1, up_a)  # tentative, for a dead time < h
                if not known_ud:
                    ud_end = u_delayed(k + 1)

            if skip_ok and key_a == key:
                z = a
                corrected = False
            else:
                z_loc = None
                if locate:  # a switch in a loop without dead time: located
                    z_loc = located_step(modes, model, z, r_n, r_end - r_n, key, h,
                                         saturate, a)
                if z_loc is not None:
                    z = z_loc
                else:
                    du_a = up_a - Pm @ vz_a
                    w_a = np.concatenate((r_end, du_a, ud_end) if has_delay
                                         else (r_end, du_a))
                    z = a + G2 @ (w_a - w_n - dw)
                corrected = True

            # signals at the start of the next step
            if not corrected and const_r:
                vz, v, up, key = vz_a, v_a, up_a, key_a
                if has_delay:
                    ud = ud_end
            else:
                vz = Cv @ z
                v = vz + Dv @ r_1
                up, key = saturate(v)
                if has_delay:
                    store(k + 1, up)
                    ud = ud_end if known_ud else u_delayed(k + 1)
            r_n = r_1
            keep(k, z, r_n)
    return Z, R_out, R_all
