"""The simulated loop as one stacked linear model with its nonlinear parts (eq. 2, Fig. 1,
Fig. 4, Fig. 5).

The loop, in continuous time and in the controller's coordinates:

* controller with anti-windup (eq. 2): ``ẋ_c = A_c x_c + B_c e + L (u_fb − u_c)``,
  ``u_c = C_c x_c + D_c e``, ``e = r − y``; ``u_fb`` is the true plant input ``u_p`` or, with
  an estimator, its estimate ``û_p``;
* optional unmodelled actuator dynamics Δ_act between the controller and the saturation
  (Fig. 4, e.g. the two second-order low-passes of eq. 31): ``u_act = Δ_act u_c``;
* the saturation ``u_p = sat(u_act)`` (``sat(u_c)`` without actuator dynamics), an
  elementwise clip between limits that may be asymmetric around the operating point but
  contain 0 (book appendix, section app-signs);
* optional input dead times (the pedal): the plant sees ``u_p,i(t − τ_i)``; the AW term uses
  ``u_p`` before the delay; before ``t = 0`` the plant input is 0 (the operating point);
* the plant P of eq. (1): a ``control.StateSpace`` with D = 0 or an
  :class:`aw.sim.nonlinear.NonlinearPlant`;
* optional unknown-input observer (Section VI, eq. 26, Fig. 5), driven by ``y`` with output
  ``û_p``, which then replaces ``u_p`` in the AW term;
* optional direct feedthrough L̃ in the controller's output equation,
  ``u_c = C_c x_c + D_c e + L̃ (u_p − u_c)`` (``AWLoop.lure``): with ``ū`` the L̃-free
  output and ``N = (I + L̃)⁻¹``, ``u_c = N (ū + L̃ u_p)`` and the AW term is
  ``L N (u_p − ū)``; the saturation input is ``s = v + G u_p`` with ``v`` affine in the
  state and ``G = N L̃`` (``G = D_a N L̃`` with an actuator), an algebraic loop through the
  saturation when ``G ≠ 0``, solved exactly at each evaluation (``aw.sim.pwl``).

All states are stacked as ``z = [x_p; x_c; x_act; x_est]`` (:class:`LoopModel`). Cut at the
saturation output and at the delays, the loop is linear:
``ż = M z + B_r r + G_p u_p + G_d u_d`` with ``u_act = C_v z + D_v r``; a nonlinear plant
adds the residuals of its Jacobian linearisation at ``x0`` (``B_y δy`` and ``ν_x`` in the
plant rows). In saturation mode μ (free channels pass ``u_act``, saturated ones hold their
limit) the state matrix is ``A_μ = M + G_p P_μ C_v`` with ``P_μ = diag(free)``
(``P_μ = (I − diag(free) G)⁻¹ diag(free)`` with the feedthrough); ``aw.sim.integrator``
integrates it exactly between switches.

Default step
------------
With ``dt=None``: ``h = 1 / ρ`` (``DT_FACTOR / ρ``) with ρ the largest eigenvalue modulus
of the linear blocks (plant or its Jacobian at ``x0``, ``A_c``, ``A_c − L C_c``, actuator,
estimator) and of the closed loop with all channels free and all saturated; capped at
``duration / 1000`` and floored at ``duration / 200 000`` (a very stiff pole is integrated
exactly, so the floor only costs accuracy in the switching and forcing terms); rounded to
the largest of {1, 2, 2.5, 5}·10^k not above 1.1 times that (round sample times); then
reduced if needed so that ``duration`` (or ``output_dt``) is an integer multiple of ``h``.
For the actuator of eq. (31) this gives h = 1 ms. Pass ``dt`` for a fast time-varying reference. In
the tests (saturating 2×2 loop with eq. 31, L ≠ 0, UIO, dead times) h·ρ = 1 agrees with
LSODA at rtol 1e-10 to ≈ 1e-6 of each signal's range, h·ρ = 4 to ≈ 1e-4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike

from aw.core.loop import closed_loop_matrices
from aw.errors import AWInputError, DimensionError, NonFiniteError
from aw.sim import validate
from aw.sim.nonlinear import NonlinearPlant
from aw.sim.pwl import check_loop_well_posed

__all__ = ["DT_FACTOR", "MAX_STEPS", "MIN_STEPS", "LoopModel", "TimeGrid", "build_model",
           "default_step", "time_grid"]

#: h = DT_FACTOR / (fastest eigenvalue modulus) when ``dt`` is not given.
DT_FACTOR = 1.0
#: at least this many steps over the duration when ``dt`` is not given.
MIN_STEPS = 1000
#: at most this many steps over the duration when ``dt`` is not given.
MAX_STEPS = 200_000


@dataclass
class LoopModel:
    """Stacked description of the loop: ż = M z + B_r r + G_p u_p + G_d u_d (+ residuals)."""

    n_p: int
    n_c: int
    n_a: int
    n_e: int
    p: int
    m: int
    M: np.ndarray  # (n, n) everything linear with u_p = 0, u_d = 0, r = 0
    Br: np.ndarray  # (n, p) direct paths of r (not through u_p)
    Gp: np.ndarray  # (n, m) how u_p (undelayed) enters: non-delayed plant columns, L
    Gd: np.ndarray  # (n, m_d) how the delayed plant inputs enter (linear plant only)
    By: np.ndarray  # (n, p) how an output residual δy = h(x) − C_p x enters (nonlinear plant)
    Cv: np.ndarray  # (m, n) saturation input u_act = Cv z + Dv r
    Dv: np.ndarray  # (m, p)
    Cp: np.ndarray  # (p, n_p) output (Jacobian for a nonlinear plant)
    Ap: np.ndarray  # (n_p, n_p)
    Bp: np.ndarray  # (n_p, m)
    Cc: np.ndarray
    Dc: np.ndarray
    Ca: np.ndarray | None
    Da: np.ndarray | None
    Ce: np.ndarray | None
    De: np.ndarray | None
    lower: np.ndarray
    upper: np.ndarray
    delayed: np.ndarray  # (m_d,) indices of channels with a positive dead time
    tau: np.ndarray  # (m_d,) their dead times
    nonlinear: NonlinearPlant | None
    z0: np.ndarray
    blocks: list[np.ndarray]  # state matrices of the blocks, for the default step
    A_cl: np.ndarray  # eq. (9)'s [xp; xc] closed loop with u_p = u_c (no saturation)
    G: np.ndarray | None = None  # s = v + G u_p: the feedthrough's algebraic loop (L̃)
    N: np.ndarray | None = None  # (I + L̃)⁻¹
    F: np.ndarray | None = None  # L̃

    @property
    def n(self) -> int:
        """Number of stacked states.

        Returns
        -------
        int
            ``n_p + n_c + n_a + n_e`` (plant, controller, actuator, estimator).
        """
        return self.n_p + self.n_c + self.n_a + self.n_e

    def W(self) -> np.ndarray:
        """Input matrix of w = [r; u_p mismatch; delayed inputs] or, for a nonlinear plant,
        [r; u_p mismatch; δy; ν_x] (see ``aw.sim.integrator``).

        Returns
        -------
        numpy.ndarray
            ``[B_r, G_p, G_d]``, (n, p + m + m_d), or ``[B_r, G_p, B_y, E]``,
            (n, p + m + p + n_p) with E selecting the plant rows, for a nonlinear plant.
        """
        cols = [self.Br, self.Gp]
        if self.nonlinear is None:
            cols.append(self.Gd)
        else:
            E = np.zeros((self.n, self.n_p))
            E[: self.n_p] = np.eye(self.n_p)
            cols += [self.By, E]
        return np.hstack(cols)

    def P_mode(self, free: np.ndarray) -> np.ndarray:
        """``P_μ`` with ``u_p = P_μ v + c_μ`` in the mode where the channels with
        ``free == 1`` pass their input: ``diag(free)``, or with the feedthrough
        ``(I − diag(free) G)⁻¹ diag(free)``.

        Parameters
        ----------
        free : numpy.ndarray
            (m,) 1.0 for a channel that passes its input, 0.0 for one at a limit.

        Returns
        -------
        numpy.ndarray
            (m, m) P_μ.
        """
        if self.G is None:
            return np.diag(free)
        return np.linalg.solve(np.eye(self.m) - free[:, None] * self.G, np.diag(free))

    def A_mode(self, free: np.ndarray) -> np.ndarray:
        """Closed-loop matrix A_μ when the channels with ``free == 1`` pass u_act.

        Parameters
        ----------
        free : numpy.ndarray
            (m,) 1.0 for a channel that passes u_act, 0.0 for one held at a limit.

        Returns
        -------
        numpy.ndarray
            (n, n) ``A_μ = M + G_p P_μ C_v``.
        """
        if self.G is None:
            return self.M + self.Gp @ (free[:, None] * self.Cv)
        return self.M + self.Gp @ (self.P_mode(free) @ self.Cv)

    def A_free(self) -> np.ndarray:
        """A_μ with every channel free: eq. (9)'s closed loop when the stack is [xp; xc]
        alone (no actuator, estimator or dead time).

        Returns
        -------
        numpy.ndarray
            (n, n) ``A_cl`` for the [xp; xc] stack, else ``A_mode(ones(m))``.
        """
        if self.n_a == 0 and self.n_e == 0 and self.delayed.size == 0:
            return self.A_cl
        return self.A_mode(np.ones(self.m))


def _jacobians(plant: NonlinearPlant, x0: np.ndarray) -> tuple[np.ndarray, ...]:
    """Central-difference Jacobians ∂f/∂x, ∂f/∂u, ∂h/∂x at (x0, u = 0)."""
    n, m, p = plant.n_states, plant.n_inputs, plant.n_outputs
    u0 = np.zeros(m)
    Ap, Bp, Cp = np.zeros((n, n)), np.zeros((n, m)), np.zeros((p, n))
    for i in range(n):
        d = 1e-6 * max(1.0, abs(x0[i]))
        xp, xm = x0.copy(), x0.copy()
        xp[i] += d
        xm[i] -= d
        Ap[:, i] = (plant.derivative(xp, u0) - plant.derivative(xm, u0)) / (2 * d)
        Cp[:, i] = (plant.output(xp) - plant.output(xm)) / (2 * d)
    for j in range(m):
        up, um = u0.copy(), u0.copy()
        up[j] += 1e-6
        um[j] -= 1e-6
        Bp[:, j] = (plant.derivative(x0, up) - plant.derivative(x0, um)) / 2e-6
    if not (np.isfinite(Ap).all() and np.isfinite(Bp).all() and np.isfinite(Cp).all()):
        raise NonFiniteError("the nonlinear plant's Jacobian at x0 is not finite")
    return Ap, Bp, Cp


def _plant(plant: object, x0_plant: ArrayLike | None):
    """``(Ap, Bp, Cp, x0, nonlinear)``: the plant's (or its Jacobians') matrices."""
    if isinstance(plant, control.StateSpace):
        Ap, Bp, Cp, Dp = validate.statespace("plant", plant)
        if np.any(Dp != 0):
            raise AWInputError("plant.D must be zero (no direct feedthrough, eq. 1)")
        n_p = Ap.shape[0]
        x0p = np.zeros(n_p) if x0_plant is None else validate.vector("x0_plant", x0_plant, n_p)
        return Ap, Bp, Cp, x0p, None
    if isinstance(plant, NonlinearPlant):
        n_p = int(plant.n_states)
        src = plant.x0 if x0_plant is None else x0_plant
        x0p = validate.vector("x0_plant" if x0_plant is not None else "plant.x0", src, n_p)
        validate.check_nonlinear(plant, x0p)
        Ap, Bp, Cp = _jacobians(plant, x0p)
        return Ap, Bp, Cp, x0p, plant
    raise AWInputError(
        "plant must be a control.StateSpace or an aw.sim.nonlinear.NonlinearPlant, "
        f"got {type(plant).__name__}"
    )


def build_model(
    plant: object,
    controller: object,
    saturation: tuple[ArrayLike, ArrayLike] | None,
    L: ArrayLike | None,
    actuator: object | None,
    delay: ArrayLike | None,
    estimator: object | None,
    x0_plant: ArrayLike | None,
    x0_estimator: ArrayLike | None,
    L_tilde: ArrayLike | None = None,
) -> LoopModel:
    """Validate the parts of the loop and stack them into a :class:`LoopModel`.

    Parameters
    ----------
    plant, controller, saturation, L, actuator, delay, estimator, x0_plant, x0_estimator,
    L_tilde : as in :func:`aw.sim.simulate_system`; checked in this order (plant,
        controller, L, L_tilde, actuator, estimator, saturation, delay).

    Returns
    -------
    LoopModel
        The stacked matrices, limits, dead times and initial state ``z0``.

    Raises
    ------
    AWInputError
        (or DimensionError, NonFiniteError) naming the offending part.
    """
    Ap, Bp, Cp, x0p, nonlinear = _plant(plant, x0_plant)
    n_p, m, p = Ap.shape[0], Bp.shape[1], Cp.shape[0]

    # --- controller (eq. 2)
    Ac, Bc, Cc, Dc = validate.statespace("controller", controller)
    n_c = Ac.shape[0]
    if Bc.shape[1] != p:
        raise DimensionError(
            f"controller has {Bc.shape[1]} inputs but the plant has {p} outputs (e = r − y)"
        )
    if Cc.shape[0] != m:
        raise DimensionError(
            f"controller has {Cc.shape[0]} outputs but the plant has {m} inputs (u_c)"
        )
    Lm = np.zeros((n_c, m)) if L is None else validate.matrix("L", L, (n_c, m))
    F = None if L_tilde is None else validate.feedthrough(L_tilde, m)

    # --- actuator (Fig. 4, eq. 31)
    if actuator is not None:
        Aa, Ba, Ca, Da = validate.statespace("actuator", actuator)
        if Ba.shape[1] != m or Ca.shape[0] != m:
            raise DimensionError(
                f"actuator must have {m} inputs and {m} outputs, "
                f"got {Ba.shape[1]} inputs and {Ca.shape[0]} outputs"
            )
        n_a = Aa.shape[0]
    else:
        Aa = Ba = Ca = Da = None
        n_a = 0

    # --- estimator (UIO, eq. 26)
    if estimator is not None and F is not None:
        raise AWInputError("a feedthrough L_tilde with an estimator (UIO) is not supported")
    if estimator is not None:
        Ae, Be, Ce, De = validate.statespace("estimator", estimator)
        if Be.shape[1] != p or Ce.shape[0] != m:
            raise DimensionError(
                f"estimator must have {p} inputs (y) and {m} outputs (û_p), "
                f"got {Be.shape[1]} inputs and {Ce.shape[0]} outputs"
            )
        n_e = Ae.shape[0]
        x0e = (np.zeros(n_e) if x0_estimator is None
               else validate.vector("x0_estimator", x0_estimator, n_e))
    else:
        if x0_estimator is not None:
            raise AWInputError("x0_estimator given without an estimator")
        Ae = Be = Ce = De = None
        n_e = 0
        x0e = np.zeros(0)

    lower, upper = validate.saturation_limits(saturation, m)
    tau_all = validate.delays(delay, m)
    delayed = np.flatnonzero(tau_all > 0)
    nd = tau_all == 0  # channels whose plant input is u_p itself

    # --- stacked matrices
    n = n_p + n_c + n_a + n_e
    P = slice(0, n_p)
    C = slice(n_p, n_p + n_c)
    A = slice(n_p + n_c, n_p + n_c + n_a)
    E = slice(n_p + n_c + n_a, n)
    A_cl, C_cl = closed_loop_matrices(Ap, Bp, Cp, Ac, Bc, Cc, Dc)
    Y = np.zeros((p, n))
    Y[:, P] = Cp
    Cu = np.zeros((m, n))  # u_c = Cu z + Dc r: eq. (9)'s C on [xp; xc]
    Cu[:, : n_p + n_c] = C_cl
    # with L̃: u_c = N (ū + L̃ u_p), ū = Cu z + Dc r; the AW term is L N (u_fb − ū)
    Nf = G = None
    Cn, Dn = Cu, Dc  # the part of u_c affine in (z, r)
    if F is not None:
        Nf = np.linalg.inv(np.eye(m) + F)
        Cn, Dn, Lm = Nf @ Cu, Nf @ Dc, Lm @ Nf
        G = (Nf @ F) if actuator is None else Da @ Nf @ F
        if not np.any(G):
            G = None  # a strictly proper actuator: no algebraic loop
        else:
            check_loop_well_posed(G)
    if actuator is not None:
        Cv = Da @ Cn
        Cv[:, A] += Ca
        Dv = Da @ Dn
    else:
        Cv, Dv = Cn.copy(), Dn.copy()

    M = np.zeros((n, n))
    Br = np.zeros((n, p))
    Gp = np.zeros((n, m))
    By = np.zeros((n, p))
    M[P, P] = Ap
    Gp[P][:, nd] = Bp[:, nd]
    Gd = np.zeros((n, delayed.size))
    Gd[P] = Bp[:, delayed]
    M[C, C] = Ac
    M[C] += -Bc @ Y - Lm @ Cu
    Br[C] = Bc - Lm @ Dc
    By[C] = -Bc + Lm @ Dc
    if estimator is not None:
        Ch = np.zeros((m, n))  # û_p = Ch z (+ De δy)
        Ch[:, E] = Ce
        Ch[:, P] += De @ Cp
        M[C] += Lm @ Ch
        By[C] += Lm @ De
        M[E, E] = Ae
        M[E] += Be @ Y
        By[E] = Be
    else:
        Gp[C] = Lm
    if actuator is not None:
        M[A, A] = Aa
        M[A] += Ba @ Cn
        Br[A] = Ba @ Dn
        By[A] = -Ba @ Dn
        if F is not None:  # the actuator is driven by u_c, which holds N L̃ u_p
            Gp[A] = Ba @ Nf @ F

    z0 = np.concatenate([x0p, np.zeros(n_c + n_a), x0e])
    return LoopModel(
        n_p=n_p, n_c=n_c, n_a=n_a, n_e=n_e, p=p, m=m, M=M, Br=Br, Gp=Gp, Gd=Gd, By=By,
        Cv=Cv, Dv=Dv, Cp=Cp, Ap=Ap, Bp=Bp, Cc=Cc, Dc=Dc, Ca=Ca, Da=Da, Ce=Ce, De=De,
        lower=lower, upper=upper, delayed=delayed, tau=tau_all[delayed],
        nonlinear=nonlinear, z0=z0,
        blocks=[Ap, Ac, Ac - Lm @ Cc] + [X for X in (Aa, Ae) if X is not None], A_cl=A_cl,
        G=G, N=Nf, F=F,
    )


# ------------------------------------------------------------------------ time grid


def default_step(model: LoopModel, duration: float) -> float:
    """``min(DT_FACTOR / ρ, duration / MIN_STEPS)``, floored at ``duration / MAX_STEPS``,
    then rounded to the largest of {1, 2, 2.5, 5}·10^k not above 1.1 times that.

    ρ is the largest eigenvalue modulus of the linear blocks (plant or its Jacobian,
    A_c, A_c − L C_c, actuator, estimator) and of the closed loop with every channel free
    and with every channel saturated.

    Parameters
    ----------
    model : LoopModel
        The stacked loop (its blocks and closed-loop matrices).
    duration : float
        Simulated time in seconds (> 0).

    Returns
    -------
    float
        The step h in seconds, a round number {1, 2, 2.5, 5}·10^k; not reduced to divide
        ``duration`` (``time_grid`` does that).
    """
    mats = [*model.blocks, model.A_free(), model.A_mode(np.zeros(model.m))]
    rho = max((float(np.max(np.abs(np.linalg.eigvals(X)))) for X in mats if X.size),
              default=0.0)
    dt = duration / MIN_STEPS
    if rho > 0:
        dt = min(dt, DT_FACTOR / rho)
    return _nice_floor(1.1 * max(dt, duration / MAX_STEPS))


def _nice_floor(x: float) -> float:
    """The largest of {1, 2, 2.5, 5}·10^k not above x (round sample times)."""
    k = math.floor(math.log10(x))
    for mantissa in (5.0, 2.5, 2.0, 1.0):
        if mantissa * 10.0**k <= x * (1 + 1e-12):
            return mantissa * 10.0**k
    return 10.0**k


@dataclass(frozen=True)
class TimeGrid:
    """``n_steps`` integration steps of ``h``; every ``every``-th state is an output sample,
    ``sample`` seconds apart."""

    h: float
    n_steps: int
    every: int
    sample: float


def time_grid(model: LoopModel, duration: float, dt: float | None,
              output_dt: float | None) -> TimeGrid:
    """The step and the output sampling.

    Parameters
    ----------
    model : LoopModel
        The stacked loop (for the default step).
    duration : float
        Simulated time in seconds (validated, > 0).
    dt : float or None
        The step in seconds, or ``None`` for :func:`default_step`.
    output_dt : float or None
        The output sampling period in seconds, or ``None`` for every step.

    Returns
    -------
    TimeGrid
        With ``dt=None`` and no ``output_dt`` the last step ends on ``duration``; with
        ``output_dt`` the step is reduced to divide it (module docstring, "Default step").

    Raises
    ------
    AWInputError
        ``dt`` or ``output_dt`` not positive, or longer than ``duration``.
    """
    T = duration
    if dt is None:
        h_target = default_step(model, T)
        exact_end = output_dt is None
    else:
        h_target = validate.positive("dt", dt)
        exact_end = False
    if output_dt is not None:
        odt = validate.positive("output_dt", output_dt)
        if odt > T * (1 + 1e-12):
            raise AWInputError(f"output_dt ({odt}) must not exceed duration ({T})")
        every = max(1, math.ceil(odt / h_target - 1e-9))
        h = odt / every
        n_out = math.floor(T / odt + 1e-9)
        return TimeGrid(h, n_out * every, every, odt)
    if exact_end:
        n_steps = max(1, math.ceil(T / h_target - 1e-9))
        h = h_target if abs(n_steps * h_target - T) <= 1e-9 * T else T / n_steps
        return TimeGrid(h, n_steps, 1, h)
    h = h_target
    if h > T * (1 + 1e-12):
        raise AWInputError(f"dt ({h}) must not exceed duration ({T})")
    return TimeGrid(h, math.floor(T / h + 1e-9), 1, h)
