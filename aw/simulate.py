"""Simulation of the observer-based anti-windup loop (eq. 2, Fig. 1, Fig. 4, Fig. 5).

The loop, in continuous time and in the controller's coordinates:

* controller with anti-windup (eq. 2): ``ẋ_c = A_c x_c + B_c e + L (u_fb − u_c)``,
  ``u_c = C_c x_c + D_c e``, ``e = r − y``; ``u_fb`` is the true plant input ``u_p`` or, with
  an estimator, its estimate ``û_p``;
* optional unmodelled actuator dynamics Δ_act between the controller and the saturation
  (Fig. 4, e.g. the two second-order low-passes of eq. 31): ``u_act = Δ_act u_c``;
* the saturation ``u_p = sat(u_act)`` (``sat(u_c)`` without actuator dynamics), an
  elementwise clip between limits that may be asymmetric around the operating point but
  contain 0 (NOTES §5);
* optional input dead times (the pedal): the plant sees ``u_p,i(t − τ_i)``; the AW term uses
  ``u_p`` before the delay; before ``t = 0`` the plant input is 0 (the operating point);
* the plant P of eq. (1): a ``control.StateSpace`` with D = 0 or an
  :class:`aw.nonlinear.NonlinearPlant`;
* optional unknown-input observer (Section VI, eq. 26, Fig. 5), driven by ``y`` with output
  ``û_p``, which then replaces ``u_p`` in the AW term.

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
  an O(h²) local error per switch.

So the linear blocks, however stiff (the 500/1000 rad/s actuator of eq. 31, a fast
controller pole), are integrated exactly: the scheme is exact for a linear plant, a step
reference and no delay between saturation switches, and second order otherwise
(first-order hold of r(t), of the delayed input and of the nonlinear residual). A callable
reference is sampled at ``t_{n+1} − 10⁻⁷ h`` and at ``t_{n+1}``, so a jump of r(t) on the
step grid is taken exactly; a jump between grid points is smeared over one step.

The delay uses a ring buffer of past ``u_p`` on the step grid, interpolated linearly when
``τ_i`` is not a multiple of ``h``; a dead time shorter than ``h`` uses the predictor's
``u_p`` at the end of the step.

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
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from aw.errors import AWInputError, DimensionError, NonFiniteError
from aw.nonlinear import NonlinearPlant
from aw.traces import SimulationResult

__all__ = ["simulate_loop"]

#: h = DT_FACTOR / (fastest eigenvalue modulus) when ``dt`` is not given.
DT_FACTOR = 1.0
#: at least this many steps over the duration when ``dt`` is not given.
MIN_STEPS = 1000
#: at most this many steps over the duration when ``dt`` is not given.
MAX_STEPS = 200_000


# --------------------------------------------------------------------------- validation


def _matrix(name: str, value: ArrayLike, shape: tuple[int, int]) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.ndim == 0 and shape == (1, 1):
        a = a.reshape(1, 1)
    if a.shape != shape:
        raise DimensionError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.isfinite(a).all():
        raise NonFiniteError(f"{name} contains NaN or infinite entries")
    return a


def _vector(name: str, value: ArrayLike, n: int, *, allow_inf: bool = False) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        if n != 1:
            raise DimensionError(f"{name} must have length {n}, got a scalar")
        a = a.reshape(1)
    if a.shape != (n,):
        raise DimensionError(f"{name} must have shape ({n},), got {a.shape}")
    bad = np.isnan(a) if allow_inf else ~np.isfinite(a)
    if bad.any():
        what = "NaN" if allow_inf else "NaN or infinite"
        raise NonFiniteError(f"{name} contains {what} entries")
    return a


def _limit(name: str, value: ArrayLike, m: int) -> np.ndarray:
    """A vector of m saturation limits; a scalar is broadcast, ±inf allowed."""
    if np.ndim(value) == 0:
        value = np.full(m, value, dtype=float)
    return _vector(name, value, m, allow_inf=True)


def _positive(name: str, value: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise AWInputError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(x):
        raise NonFiniteError(f"{name} must be finite, got {x}")
    if x <= 0.0:
        raise AWInputError(f"{name} must be > 0, got {x}")
    return x


def _statespace(name: str, sys: object) -> tuple[np.ndarray, ...]:
    if not isinstance(sys, control.StateSpace):
        raise AWInputError(
            f"{name} must be a control.StateSpace (use control.ss(...)), got {type(sys).__name__}"
        )
    if not sys.isctime():
        raise AWInputError(f"{name} must be a continuous-time system, got dt = {sys.dt}")
    mats = tuple(np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    for label, M in zip("ABCD", mats, strict=True):
        if not np.isfinite(M).all():
            raise NonFiniteError(f"{name}.{label} contains NaN or infinite entries")
    return mats


# ------------------------------------------------------------------------- loop model


@dataclass
class _Loop:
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

    @property
    def n(self) -> int:
        return self.n_p + self.n_c + self.n_a + self.n_e

    def W(self) -> np.ndarray:
        """Input matrix of w = [r; u_p mismatch; delayed inputs] or, for a nonlinear plant,
        [r; u_p mismatch; δy; ν_x] (see ``_integrate``)."""
        cols = [self.Br, self.Gp]
        if self.nonlinear is None:
            cols.append(self.Gd)
        else:
            E = np.zeros((self.n, self.n_p))
            E[: self.n_p] = np.eye(self.n_p)
            cols += [self.By, E]
        return np.hstack(cols)

    def A_mode(self, free: np.ndarray) -> np.ndarray:
        """Closed-loop matrix A_μ when the channels with ``free == 1`` pass u_act."""
        return self.M + self.Gp @ (free[:, None] * self.Cv)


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


def _check_nonlinear(plant: NonlinearPlant, x0: np.ndarray) -> None:
    for name in ("n_states", "n_inputs", "n_outputs"):
        v = getattr(plant, name)
        if not isinstance(v, (int, np.integer)) or v < (0 if name == "n_states" else 1):
            raise AWInputError(f"plant.{name} must be a positive integer, got {v!r}")
    f0 = np.asarray(plant.derivative(x0, np.zeros(plant.n_inputs)), dtype=float)
    if f0.shape != (plant.n_states,):
        raise DimensionError(
            f"plant.derivative must return shape ({plant.n_states},), got {f0.shape}"
        )
    h0 = np.asarray(plant.output(x0), dtype=float)
    if h0.shape != (plant.n_outputs,):
        raise DimensionError(f"plant.output must return shape ({plant.n_outputs},), got {h0.shape}")
    if not (np.isfinite(f0).all() and np.isfinite(h0).all()):
        raise NonFiniteError("plant.derivative or plant.output is not finite at x0")


def _build_loop(
    plant: object,
    controller: object,
    saturation: tuple[ArrayLike, ArrayLike] | None,
    L: ArrayLike | None,
    actuator: object | None,
    delay: ArrayLike | None,
    estimator: object | None,
    x0_plant: ArrayLike | None,
    x0_estimator: ArrayLike | None,
) -> _Loop:
    # --- plant
    nonlinear: NonlinearPlant | None = None
    if isinstance(plant, control.StateSpace):
        Ap, Bp, Cp, Dp = _statespace("plant", plant)
        if np.any(Dp != 0):
            raise AWInputError("plant.D must be zero (no direct feedthrough, eq. 1)")
        n_p, m, p = Ap.shape[0], Bp.shape[1], Cp.shape[0]
        x0p = np.zeros(n_p) if x0_plant is None else _vector("x0_plant", x0_plant, n_p)
    elif isinstance(plant, NonlinearPlant):
        nonlinear = plant
        n_p, m, p = int(plant.n_states), int(plant.n_inputs), int(plant.n_outputs)
        src = plant.x0 if x0_plant is None else x0_plant
        x0p = _vector("x0_plant" if x0_plant is not None else "plant.x0", src, n_p)
        _check_nonlinear(plant, x0p)
        Ap, Bp, Cp = _jacobians(plant, x0p)
    else:
        raise AWInputError(
            "plant must be a control.StateSpace or an aw.nonlinear.NonlinearPlant, "
            f"got {type(plant).__name__}"
        )

    # --- controller (eq. 2)
    Ac, Bc, Cc, Dc = _statespace("controller", controller)
    n_c = Ac.shape[0]
    if Bc.shape[1] != p:
        raise DimensionError(
            f"controller has {Bc.shape[1]} inputs but the plant has {p} outputs (e = r − y)"
        )
    if Cc.shape[0] != m:
        raise DimensionError(
            f"controller has {Cc.shape[0]} outputs but the plant has {m} inputs (u_c)"
        )
    Lm = np.zeros((n_c, m)) if L is None else _matrix("L", L, (n_c, m))

    # --- actuator (Fig. 4, eq. 31)
    if actuator is not None:
        Aa, Ba, Ca, Da = _statespace("actuator", actuator)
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
    if estimator is not None:
        Ae, Be, Ce, De = _statespace("estimator", estimator)
        if Be.shape[1] != p or Ce.shape[0] != m:
            raise DimensionError(
                f"estimator must have {p} inputs (y) and {m} outputs (û_p), "
                f"got {Be.shape[1]} inputs and {Ce.shape[0]} outputs"
            )
        n_e = Ae.shape[0]
        x0e = np.zeros(n_e) if x0_estimator is None else _vector("x0_estimator", x0_estimator, n_e)
    else:
        if x0_estimator is not None:
            raise AWInputError("x0_estimator given without an estimator")
        Ae = Be = Ce = De = None
        n_e = 0
        x0e = np.zeros(0)

    # --- saturation (NOTES §5)
    if saturation is None:
        lower, upper = np.full(m, -np.inf), np.full(m, np.inf)
    else:
        try:
            lo_raw, hi_raw = saturation
        except (TypeError, ValueError) as exc:
            raise AWInputError("saturation must be a pair (lower, upper) or None") from exc
        lower = _limit("saturation lower limit", lo_raw, m)
        upper = _limit("saturation upper limit", hi_raw, m)
        if np.any(lower > 0) or np.any(upper < 0):
            bad = np.flatnonzero((lower > 0) | (upper < 0))
            raise AWInputError(
                f"saturation limits must contain 0 (the operating point); channel(s) "
                f"{bad.tolist()} have lower {lower[bad].tolist()}, upper {upper[bad].tolist()}"
            )
        if np.any(lower >= upper):
            bad = np.flatnonzero(lower >= upper)
            raise AWInputError(f"saturation lower limit must be < upper limit on channel(s) "
                               f"{bad.tolist()}")

    # --- delay
    if delay is None:
        tau_all = np.zeros(m)
    else:
        tau_all = _vector("delay", delay, m)
        if np.any(tau_all < 0):
            raise AWInputError(f"delay must be >= 0, got {tau_all.tolist()}")
    delayed = np.flatnonzero(tau_all > 0)
    nd = tau_all == 0  # channels whose plant input is u_p itself

    # --- stacked matrices
    n = n_p + n_c + n_a + n_e
    P = slice(0, n_p)
    C = slice(n_p, n_p + n_c)
    A = slice(n_p + n_c, n_p + n_c + n_a)
    E = slice(n_p + n_c + n_a, n)
    Y = np.zeros((p, n))
    Y[:, P] = Cp
    Cu = np.zeros((m, n))  # u_c = Cu z + Dc r
    Cu[:, C] = Cc
    Cu[:, P] = -Dc @ Cp
    if actuator is not None:
        Cv = Da @ Cu
        Cv[:, A] += Ca
        Dv = Da @ Dc
    else:
        Cv, Dv = Cu.copy(), Dc.copy()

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
        M[A] += Ba @ Cu
        Br[A] = Ba @ Dc
        By[A] = -Ba @ Dc

    z0 = np.concatenate([x0p, np.zeros(n_c + n_a), x0e])
    return _Loop(
        n_p=n_p, n_c=n_c, n_a=n_a, n_e=n_e, p=p, m=m, M=M, Br=Br, Gp=Gp, Gd=Gd, By=By,
        Cv=Cv, Dv=Dv, Cp=Cp, Ap=Ap, Bp=Bp, Cc=Cc, Dc=Dc, Ca=Ca, Da=Da, Ce=Ce, De=De,
        lower=lower, upper=upper, delayed=delayed, tau=tau_all[delayed],
        nonlinear=nonlinear, z0=z0,
        blocks=[Ap, Ac, Ac - Lm @ Cc] + [X for X in (Aa, Ae) if X is not None],
    )


def _default_step(loop: _Loop, duration: float) -> float:
    """``min(DT_FACTOR / ρ, duration / MIN_STEPS)``, floored at ``duration / MAX_STEPS``,
    then rounded to the largest of {1, 2, 2.5, 5}·10^k not above 1.1 times that.

    ρ is the largest eigenvalue modulus of the linear blocks (plant or its Jacobian,
    A_c, A_c − L C_c, actuator, estimator) and of the closed loop with every channel free
    and with every channel saturated.
    """
    mats = [*loop.blocks, loop.A_mode(np.ones(loop.m)), loop.A_mode(np.zeros(loop.m))]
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


# ------------------------------------------------------------------------- integration


def _foh(A: np.ndarray, W: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Φ = e^{Ah}, Γ₁ = ∫₀ʰ e^{As} ds W, Γ₂ = ∫₀ʰ e^{A(h−s)} (s/h) ds W (Van Loan)."""
    n, q = W.shape
    big = np.zeros((n + 2 * q, n + 2 * q))
    big[:n, :n] = A * h
    big[:n, n : n + q] = W * h
    big[n : n + q, n + q :] = np.eye(q)
    F = scipy.linalg.expm(big)
    return F[:n, :n].copy(), F[:n, n : n + q].copy(), F[:n, n + q :].copy()


def _integrate(
    loop: _Loop,
    ref: Callable[[float], np.ndarray] | None,
    r_const: np.ndarray,
    h: float,
    n_steps: int,
    every: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fixed-step ETD2RK with per-mode exact matrices.

    Returns the stacked states and the reference at the output samples, and every value
    of r(t) that was evaluated (to check it for finiteness).

    Per step, with μ the saturation mode at t_n: the predictor ``a`` integrates the loop
    exactly for inputs that are known in advance (r(t_n), r(t_{n+1}^-), delayed inputs from
    the ring buffer when every dead time is ≥ h) and the state-dependent terms frozen at
    their t_n values; the corrector adds ``Γ₂ (w(a) − w_pred)`` for what changed in the
    state-dependent terms (a saturation switch, the nonlinear residual, a dead time < h).
    Without such a change the corrector vanishes and is skipped.
    """
    n, p, m = loop.n, loop.p, loop.m
    n_p = loop.n_p
    W = loop.W()
    q = W.shape[1]
    Cv, Dv, lo, hi = loop.Cv, loop.Dv, loop.lower, loop.upper
    modes: dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}

    def mode(key: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        free = (np.frombuffer(key, dtype=float) == 0).astype(float)
        Phi, G1, G2 = _foh(loop.A_mode(free), W, h)
        modes[key] = (np.hstack([Phi, G1]), np.hstack([Phi, G1, G2]), G2, free)
        return modes[key]

    # --- ring buffer of past u_p of the delayed channels (zero before t = 0), flat layout:
    # time index k, channel j -> ((k mod n_ring) * m_d + j)
    dch = loop.delayed
    m_d = dch.size
    has_delay = m_d > 0
    known_ud = True  # delayed inputs over a step known before the step (all τ >= h)
    if has_delay:
        q_steps = loop.tau / h
        K0 = np.floor(q_steps + 1e-9).astype(int)
        frac = q_steps - K0
        frac[frac < 1e-9] = 0.0
        known_ud = bool(K0.min() >= 1)
        n_ring = int(K0.max()) + 3
        ring = np.zeros(n_ring * m_d)
        ring_size = ring.size
        cols = np.arange(m_d)
        base = np.concatenate([-K0 * m_d + cols, -(K0 + 1) * m_d + cols])
        Wd = np.hstack([np.diag(1.0 - frac), np.diag(frac)])

        def store(k: int, up: np.ndarray) -> None:
            s = (k % n_ring) * m_d
            ring[s : s + m_d] = up[dch]

        def u_delayed(k: int) -> np.ndarray:
            """u_p,j(t_k − τ_j), linear interpolation between grid points."""
            return Wd @ ring[(base + k * m_d) % ring_size]

    nl = loop.nonlinear
    if nl is not None:
        Cp, Ap = loop.Cp, loop.Ap
        BpND = loop.Bp.copy()
        BpND[:, dch] = 0.0
        f, hx = nl.derivative, nl.output

        def nl_sat(z: np.ndarray, r: np.ndarray):
            """δy = h(x) − C_p x, vz = Cv z, v = u_act and u_p at state z."""
            x = z[:n_p]
            dy = np.asarray(hx(x), dtype=float) - Cp @ x
            vz = Cv @ z
            v = vz + Dv @ (r - dy)
            return x, dy, vz, v, np.minimum(np.maximum(v, lo), hi)

        def nl_extra(x: np.ndarray, dy: np.ndarray, up: np.ndarray, ud: np.ndarray | None):
            """The nonlinear entries [δy; ν_x] of w, ν_x = f(x, u) − A_p x − B_p u_p."""
            if ud is not None:
                uplant = up.copy()
                uplant[dch] = ud
            else:
                uplant = up
            nu = np.asarray(f(x, uplant), dtype=float) - Ap @ x - BpND @ up
            return np.concatenate((dy, nu))

    const_r = ref is None
    # the corrector can be skipped when the mode at the predictor is unchanged
    skip_ok = nl is None and known_ud
    # the predictor has known end-of-step inputs to account for
    has_slope = not const_r or (has_delay and known_ud)
    n_out = n_steps // every + 1
    Z = np.empty((n_out, n))
    R_out = np.empty((n_out, p))
    R_all = np.zeros((2 * n_steps + 1, p)) if not const_r else np.empty((0, p))
    eps = 1e-7 * h
    zeros_pm = np.zeros(p + m)
    zeros_d = np.zeros(m_d)
    zeros_rest = np.zeros(q - p - m)  # the nonlinear entries of w

    z = loop.z0.copy()
    r_n = r_const if const_r else np.asarray(ref(0.0), dtype=float)
    if not const_r:
        R_all[0] = r_n
    Z[0] = z
    R_out[0] = r_n
    ud = None
    if has_delay:
        ud = u_delayed(0)  # zero: the plant input before t = 0
    if nl is None:
        vz = Cv @ z
        v = vz + Dv @ r_n
        up = np.minimum(np.maximum(v, lo), hi)
    else:
        x, dy, vz, v, up = nl_sat(z, r_n)
        extra = nl_extra(x, dy, up, ud)
    if has_delay:
        store(0, up)
    key = np.sign(v - up).tobytes()

    with np.errstate(all="ignore"):
        for k in range(n_steps):
            md = modes.get(key)
            if md is None:
                md = mode(key)
            G12, G123, G2, free = md
            du = up - free * vz
            if const_r:
                r_end = r_1 = r_n
            else:
                # left limit r(t_{n+1}^-) closes this step's first-order hold, r(t_{n+1})
                # opens the next one: a jump of r on the grid is taken exactly
                t1 = (k + 1) * h
                r_end = np.asarray(ref(t1 - eps), dtype=float)
                r_1 = np.asarray(ref(t1), dtype=float)
                R_all[2 * k + 1] = r_end
                R_all[2 * k + 2] = r_1
            # w_n and the known change dw of w over the step (r, the feedthrough D_v r of
            # the free channels, the delayed inputs); dw = 0 for a step reference, no delay
            if const_r:
                dw_r = zeros_pm
            else:
                dr = r_end - r_n
                dw_r = np.concatenate((dr, free * (Dv @ dr)))
            if nl is None:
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
            else:
                w_n = np.concatenate((r_n, du, extra))
                dw = np.concatenate((dw_r, zeros_rest))
            if has_slope:
                a = G123 @ np.concatenate((z, w_n, dw))
            else:
                a = G12 @ np.concatenate((z, w_n))

            # state-dependent terms at the predictor
            if nl is None:
                vz_a = Cv @ a
                v_a = vz_a + Dv @ r_end
                up_a = np.minimum(np.maximum(v_a, lo), hi)
                if has_delay:
                    store(k + 1, up_a)  # tentative, for a dead time < h
                    if not known_ud:
                        ud_end = u_delayed(k + 1)
            else:
                x, dy, vz_a, v_a, up_a = nl_sat(a, r_end)
                ud_end = None
                if has_delay:
                    store(k + 1, up_a)  # tentative, for a dead time < h
                    ud_end = u_delayed(k + 1)
                extra_a = nl_extra(x, dy, up_a, ud_end)
            key_a = np.sign(v_a - up_a).tobytes()

            if skip_ok and key_a == key:
                z = a
                corrected = False
            else:
                du_a = up_a - free * vz_a
                if nl is None:
                    w_a = np.concatenate((r_end, du_a, ud_end) if has_delay else (r_end, du_a))
                else:
                    w_a = np.concatenate((r_end, du_a, extra_a))
                z = a + G2 @ (w_a - w_n - dw)
                corrected = True

            # signals at the start of the next step
            if not corrected and const_r:
                vz, v, up, key = vz_a, v_a, up_a, key_a
                if has_delay:
                    ud = ud_end
            else:
                if nl is None:
                    vz = Cv @ z
                    v = vz + Dv @ r_1
                    up = np.minimum(np.maximum(v, lo), hi)
                    if has_delay:
                        store(k + 1, up)
                        ud = ud_end if known_ud else u_delayed(k + 1)
                else:
                    x, dy, vz, v, up = nl_sat(z, r_1)
                    if has_delay:
                        store(k + 1, up)
                        ud = u_delayed(k + 1)
                    extra = nl_extra(x, dy, up, ud)
                key = np.sign(v - up).tobytes()
            r_n = r_1
            if (k + 1) % every == 0:
                j = (k + 1) // every
                Z[j] = z
                R_out[j] = r_n
    return Z, R_out, R_all


# ------------------------------------------------------------------------------ API


def simulate_loop(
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
) -> SimulationResult:
    """Simulate the observer-based AW loop of eq. (2) / Fig. 1, Fig. 4, Fig. 5.

    Parameters
    ----------
    plant : P of eq. (1): ``control.StateSpace`` (A_p, B_p, C_p, D_p = 0) with m inputs and
        p outputs, or an :class:`aw.nonlinear.NonlinearPlant` (e.g. eq. 29). Starts at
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
    dt : fixed integration step; default from the fastest eigenvalue (module docstring).
    output_dt : sampling period of the returned traces (default: the step). When it is not
        a multiple of the step, the step is reduced so that it is.
    labels : channel names, keys ``"y"`` (p names) and/or ``"u"`` (m names); defaults are
        the plant's labels.
    x0_estimator : initial estimator state (n_e,) (keyword added to the agreed signature).

    Returns
    -------
    SimulationResult with t, r, y, u_c, u_p (before the dead time), x_c, u_act (with
    ``actuator``) and u_hat (with ``estimator``), sampled at ``k · output_dt`` for
    ``0 ≤ k · output_dt ≤ duration``. A loop that diverges returns non-finite traces and
    emits a ``RuntimeWarning`` (loss of stability is a result, not an input error).

    Raises
    ------
    AWInputError (DimensionError, NonFiniteError) naming the offending quantity.

    Notes
    -----
    Fixed-step exponential integration (ETD2RK) with the linear blocks integrated exactly in
    each saturation mode; see the module docstring for the scheme, the default step and the
    accuracy measured against ``solve_ivp``.
    """
    T = _positive("duration", duration)
    loop = _build_loop(plant, controller, saturation, L, actuator, delay, estimator,
                       x0_plant, x0_estimator)
    p, m = loop.p, loop.m

    # --- reference
    if callable(reference):
        ref0 = np.asarray(reference(0.0), dtype=float)
        if ref0.ndim == 0 and p == 1:
            user_ref = reference

            def ref(t: float) -> np.ndarray:
                return np.asarray(user_ref(t), dtype=float).reshape(1)

            ref0 = ref0.reshape(1)
        else:
            ref = reference  # type: ignore[assignment]
        if ref0.shape != (p,):
            raise DimensionError(f"reference(t) must return shape ({p},), got {ref0.shape}")
        if not np.isfinite(ref0).all():
            raise NonFiniteError("reference(0) contains NaN or infinite entries")
        r_const = ref0
    else:
        ref = None
        r_const = _vector("reference", reference, p)

    # --- time grid
    if dt is None:
        h_target = _default_step(loop, T)
        exact_end = output_dt is None
    else:
        h_target = _positive("dt", dt)
        exact_end = False
    if output_dt is not None:
        odt = _positive("output_dt", output_dt)
        if odt > T * (1 + 1e-12):
            raise AWInputError(f"output_dt ({odt}) must not exceed duration ({T})")
        every = max(1, math.ceil(odt / h_target - 1e-9))
        h = odt / every
        n_out = math.floor(T / odt + 1e-9)
        n_steps = n_out * every
    elif exact_end:
        n_steps = max(1, math.ceil(T / h_target - 1e-9))
        h = h_target if abs(n_steps * h_target - T) <= 1e-9 * T else T / n_steps
        every = 1
    else:
        h = h_target
        if h > T * (1 + 1e-12):
            raise AWInputError(f"dt ({h}) must not exceed duration ({T})")
        n_steps = math.floor(T / h + 1e-9)
        every = 1

    # --- labels
    lab = _labels(plant, p, m, labels)

    Z, R, R_all = _integrate(loop, ref, r_const, h, n_steps, every)
    if R_all.size and not np.isfinite(R_all).all():
        k = int(np.flatnonzero(~np.isfinite(R_all).all(axis=1))[0])
        raise NonFiniteError(
            f"reference(t) returned NaN or infinite entries at t ≈ {(k + 1) // 2 * h:g}"
        )
    if not np.isfinite(Z).all():
        warnings.warn("the simulated loop diverged (non-finite states)", RuntimeWarning,
                      stacklevel=2)
    t = np.arange(Z.shape[0]) * (h * every if output_dt is None else odt)
    return _traces(loop, Z, R, t, lab)


def _labels(
    plant: object, p: int, m: int, labels: dict[str, list[str]] | None
) -> dict[str, list[str]]:
    y_lab = list(getattr(plant, "output_labels", None) or [f"y[{i}]" for i in range(p)])
    u_lab = list(getattr(plant, "input_labels", None) or [f"u[{i}]" for i in range(m)])
    out = {"y": y_lab[:p] if len(y_lab) >= p else [f"y[{i}]" for i in range(p)],
           "u": u_lab[:m] if len(u_lab) >= m else [f"u[{i}]" for i in range(m)]}
    if labels is not None:
        if not isinstance(labels, dict):
            raise AWInputError("labels must be a dict with keys 'y' and/or 'u'")
        unknown = set(labels) - {"y", "u"}
        if unknown:
            raise AWInputError(f"labels has unknown keys {sorted(unknown)} (allowed: 'y', 'u')")
        for key, size in (("y", p), ("u", m)):
            if key in labels:
                names = [str(s) for s in labels[key]]
                if len(names) != size:
                    raise DimensionError(f"labels['{key}'] must have {size} names, got "
                                         f"{len(names)}")
                out[key] = names
    return out


def _traces(
    loop: _Loop, Z: np.ndarray, R: np.ndarray, t: np.ndarray, lab: dict[str, list[str]]
) -> SimulationResult:
    n_p, n_c, n_a = loop.n_p, loop.n_c, loop.n_a
    Xp = Z[:, :n_p]
    Xc = Z[:, n_p : n_p + n_c]
    if loop.nonlinear is None:
        y = Xp @ loop.Cp.T
    else:
        y = np.array([np.asarray(loop.nonlinear.output(x), dtype=float) for x in Xp])
        y = y.reshape(Z.shape[0], loop.p)
    u_c = Xc @ loop.Cc.T + (R - y) @ loop.Dc.T
    if loop.Ca is not None:
        Xa = Z[:, n_p + n_c : n_p + n_c + n_a]
        u_act = Xa @ loop.Ca.T + u_c @ loop.Da.T
        v = u_act
    else:
        u_act = None
        v = u_c
    u_p = np.minimum(np.maximum(v, loop.lower), loop.upper)
    if loop.Ce is not None:
        Xe = Z[:, n_p + n_c + n_a :]
        u_hat = Xe @ loop.Ce.T + y @ loop.De.T
    else:
        u_hat = None
    return SimulationResult(t=t, r=R.copy(), y=y, u_c=u_c, u_p=u_p, x_c=Xc.copy(),
                            u_act=u_act, u_hat=u_hat, labels=lab)
