"""The pieces of one fixed step of the loop's integration (``aw.sim.integrator``).

:func:`foh` (a mode's exact step matrices, Van Loan), :class:`ModeCache` (those of each
saturation mode met so far), :func:`delay_line` (the ring buffer of the delayed plant
inputs) and :func:`reference_grid` (every value of r(t) the steps need).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import scipy.linalg

from aw.sim.model import LoopModel, TimeGrid

__all__ = ["DelayLine", "Mode", "ModeCache", "Start", "delay_line", "foh", "reference_grid",
           "reference_steps", "start"]

#: (Φ Γ₁), (Φ Γ₁ Γ₂), Γ₂ and P_μ (``u_p = P_μ v + c_μ``; diag(free) without feedthrough).
Mode = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def foh(A: np.ndarray, W: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Φ = e^{Ah}, Γ₁ = ∫₀ʰ e^{As} ds W, Γ₂ = ∫₀ʰ e^{A(h−s)} (s/h) ds W (Van Loan).

    One ``expm`` of the (n + 2q) block matrix ``[[A h, W h, 0], [0, 0, I], [0, 0, 0]]``.

    Parameters
    ----------
    A : numpy.ndarray
        (n, n) state matrix (the mode's A_μ).
    W : numpy.ndarray
        (n, q) input matrix of w.
    h : float
        Step length in seconds.

    Returns
    -------
    Phi : numpy.ndarray
        (n, n) the transition matrix e^{Ah}.
    Gamma1 : numpy.ndarray
        (n, q) zero-order-hold input matrix: the response to w held at w_n.
    Gamma2 : numpy.ndarray
        (n, q) first-order-hold input matrix: the response to the change of w over the
        step, ramping from 0 to Δw.

    Examples
    --------
    >>> Phi, G1, G2 = foh(np.array([[-1.0]]), np.array([[1.0]]), 1.0)
    >>> round(float(Phi[0, 0]), 6), round(float(G1[0, 0]), 6), round(float(G2[0, 0]), 6)
    (0.367879, 0.632121, 0.367879)
    """
    n, q = W.shape
    big = np.zeros((n + 2 * q, n + 2 * q))
    big[:n, :n] = A * h
    big[:n, n : n + q] = W * h
    big[n : n + q, n + q :] = np.eye(q)
    F = scipy.linalg.expm(big)
    return F[:n, :n].copy(), F[:n, n : n + q].copy(), F[:n, n + q :].copy()


class ModeCache(dict[bytes, Mode]):
    """The exact step matrices of each saturation mode met so far, built on first look-up.

    Keyed by ``np.sign(v − sat(v)).tobytes()`` (0 free, ±1 at the upper / lower limit);
    the value is a :data:`Mode` ``(Φ Γ₁, Φ Γ₁ Γ₂, Γ₂, P_μ)``, stacked so that the predictor
    is one matrix-vector product. ``part(key, s)`` gives a mode's matrices over a part
    ``s < h`` of a step (for a located switch; not cached).
    """

    def __init__(self, model: LoopModel, h: float) -> None:
        super().__init__()
        self._model = model
        self._W = model.W()
        self._h = h
        self._A: dict[bytes, np.ndarray] = {}

    def A(self, key: bytes) -> np.ndarray:
        """A_μ of a mode.

        Parameters
        ----------
        key : bytes
            The mode's key.

        Returns
        -------
        numpy.ndarray
            (n, n) ``A_μ``.
        """
        if key not in self._A:
            self._A[key] = self._model.A_mode((np.frombuffer(key, dtype=float) == 0)
                                              .astype(float))
        return self._A[key]

    @property
    def W(self) -> np.ndarray:
        """The input matrix of w.

        Returns
        -------
        numpy.ndarray
            (n, q) ``LoopModel.W()``.
        """
        return self._W

    def part(self, key: bytes, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A mode's matrices over a step of another length.

        Parameters
        ----------
        key : bytes
            The mode's key.
        s : float
            The length of the part of a step, in seconds.

        Returns
        -------
        tuple of numpy.ndarray
            (Φ, Γ₁, Γ₂) of ``foh`` over ``s``.
        """
        return foh(self.A(key), self._W, s)

    def __missing__(self, key: bytes) -> Mode:
        free = (np.frombuffer(key, dtype=float) == 0).astype(float)
        Phi, G1, G2 = foh(self.A(key), self._W, self._h)
        mode = (np.hstack([Phi, G1]), np.hstack([Phi, G1, G2]), G2, self._model.P_mode(free))
        self[key] = mode
        return mode


class DelayLine(NamedTuple):
    """The ring buffer of past u_p of the delayed channels (zero before t = 0)."""

    store: Callable[[int, np.ndarray], None]  # store(k, u_p): u_p at t_k (delayed entries)
    at: Callable[[int], np.ndarray]  # at(k): u_p,j(t_k − τ_j), interpolated linearly
    values: Callable[[int], list[float]]  # at(k) as a list of floats
    known: bool  # every τ ≥ h: the delayed inputs over a step are known before the step


def delay_line(delayed: np.ndarray, tau: np.ndarray, h: float) -> DelayLine:
    """The ring buffer for channels ``delayed`` with dead times ``tau`` on the step ``h``.

    Flat layout: time index k, channel j -> ``(k mod n_ring) * m_d + j``.

    Parameters
    ----------
    delayed : numpy.ndarray
        (m_d,) integer indices of the delayed channels of u_p.
    tau : numpy.ndarray
        (m_d,) their dead times in seconds (> 0).
    h : float
        Step length in seconds; ``τ_j / h`` need not be an integer (linear interpolation
        between the two neighbouring samples).

    Returns
    -------
    DelayLine
        ``store(k, u_p)`` saves the delayed entries of u_p (an array or a list) at t_k,
        ``at(k)`` returns the (m_d,) inputs ``u_p,j(t_k − τ_j)`` (zero before t = 0),
        ``values(k)`` the same as a list of floats; ``known`` is true when every
        ``τ_j ≥ h``.
    """
    m_d = delayed.size
    q_steps = tau / h
    K0 = np.floor(q_steps + 1e-9).astype(int)
    frac = q_steps - K0
    frac[frac < 1e-9] = 0.0
    n_ring = int(K0.max()) + 3
    # plain Python lists and floats: the ring is read and written a few times per step, where
    # numpy's per-call cost exceeds the arithmetic
    ring = [0.0] * (n_ring * m_d)
    channels = delayed.tolist()
    taps = [(j, int(K0[j]), 1.0 - float(frac[j]), float(frac[j])) for j in range(m_d)]

    def store(k: int, up: np.ndarray) -> None:
        s = (k % n_ring) * m_d
        for j, ch in enumerate(channels):
            ring[s + j] = float(up[ch])

    def values(k: int) -> list[float]:
        return [w0 * ring[((k - k0) % n_ring) * m_d + j]
                + w1 * ring[((k - k0 - 1) % n_ring) * m_d + j]
                for j, k0, w0, w1 in taps]

    def at(k: int) -> np.ndarray:
        return np.array(values(k))

    return DelayLine(store, at, values, bool(K0.min() >= 1))


def reference_grid(ref: Callable[[float], np.ndarray] | None, n_steps: int, h: float,
                   p: int) -> tuple[np.ndarray, bool]:
    """Every value of r(t) the steps need, taken at once where the reference allows it.

    Step k needs the left limit r(t_{k+1}⁻), sampled at ``t_{k+1} − 10⁻⁷ h``, which closes
    its first-order hold, and r(t_{k+1}), which opens the next step's: a jump of r on the
    step grid is taken exactly.

    Parameters
    ----------
    ref : callable or None
        ``r(t)`` returning a (p,) array; a reference with ``vectorized = True`` (the bench's
        ``ReferenceProfile``) evaluates arrays of times. ``None``: a step reference.
    n_steps : int
        Number of steps.
    h : float
        The step.
    p : int
        Number of references.

    Returns
    -------
    R_all : numpy.ndarray
        (2 n_steps + 1, p): ``R_all[2k + 1] = r(t_{k+1}⁻)``, ``R_all[2k + 2] = r(t_{k+1})``,
        ``R_all[0] = r(0)``, filled here for a vectorised reference and by the step loop
        otherwise; (0, p) for a step reference.
    sampled : bool
        Whether ``R_all`` is filled.
    """
    if ref is None:
        return np.empty((0, p)), False
    R_all = np.zeros((2 * n_steps + 1, p))
    if not getattr(ref, "vectorized", False):
        return R_all, False
    eps = 1e-7 * h
    t_next = np.arange(1, n_steps + 1) * h
    R_all[0] = np.asarray(ref(0.0), dtype=float)
    R_all[1::2] = np.asarray(ref(t_next - eps), dtype=float).reshape(n_steps, p)
    R_all[2::2] = np.asarray(ref(t_next), dtype=float).reshape(n_steps, p)
    return R_all, True


def reference_steps(ref: Callable[[float], np.ndarray] | None, r_const: np.ndarray,
                    R_all: np.ndarray, sampled: bool, h: float,
                    ) -> Callable[[int], tuple[np.ndarray, np.ndarray]]:
    """The reference over step k: ``(r(t_{k+1}⁻), r(t_{k+1}))``.

    The left limit closes the step's first-order hold, the value at ``t_{k+1}`` opens the
    next step's: a jump of r on the step grid is taken exactly.

    Parameters
    ----------
    ref : callable or None
        ``r(t)``; ``None``: the step ``r_const``.
    r_const : numpy.ndarray
        (p,) the step's value.
    R_all, sampled : as returned by ``reference_grid``; an unsampled ``R_all`` is filled
        here as the steps evaluate ``ref``.
    h : float
        The step.

    Returns
    -------
    callable
        ``at(k) -> (r_end, r_1)``.
    """
    if ref is None:
        return lambda k: (r_const, r_const)
    if sampled:
        return lambda k: (R_all[2 * k + 1], R_all[2 * k + 2])
    eps = 1e-7 * h

    def at(k: int) -> tuple[np.ndarray, np.ndarray]:
        t1 = (k + 1) * h
        r_end = np.asarray(ref(t1 - eps), dtype=float)
        r_1 = np.asarray(ref(t1), dtype=float)
        R_all[2 * k + 1] = r_end
        R_all[2 * k + 2] = r_1
        return r_end, r_1

    return at


class Start(NamedTuple):
    """What a step loop starts from: its output buffers and the reference."""

    Z: np.ndarray  # (N, n) states at the output samples, Z[0] = z0
    R_out: np.ndarray  # (N, p) the reference at the output samples, R_out[0] = r(0)
    R_all: np.ndarray  # every value of r(t) evaluated (``reference_grid``)
    r_step: Callable[[int], tuple[np.ndarray, np.ndarray]]  # ``reference_steps``
    r0: np.ndarray  # (p,) r(0)
    keep: Callable[[int, np.ndarray, np.ndarray], None]  # keep(k, z, r): after step k


def start(model: LoopModel, ref: Callable[[float], np.ndarray] | None, r_const: np.ndarray,
          grid: TimeGrid) -> Start:
    """The output buffers of a run and its reference on the step grid, at t = 0.

    Parameters
    ----------
    model : LoopModel
        The stacked loop (``z0``, sizes).
    ref, r_const, grid : as ``aw.sim.integrator.integrate``.

    Returns
    -------
    Start
        The buffers with their first sample, the reference over each step, r(0) and
        ``keep(k, z, r)``, which stores the state and reference after step k on the output
        grid.
    """
    n_steps, p = grid.n_steps, model.p
    n_out = n_steps // grid.every + 1
    Z, R_out = np.empty((n_out, model.n)), np.empty((n_out, p))
    R_all, sampled = reference_grid(ref, n_steps, grid.h, p)
    r0 = r_const if ref is None else np.asarray(ref(0.0), dtype=float)
    if ref is not None:
        R_all[0] = r0
    Z[0] = model.z0
    R_out[0] = r0
    every = grid.every

    def keep(k: int, z: np.ndarray, r: np.ndarray) -> None:
        """Store the state and reference after step k when t_{k+1} is an output sample."""
        if (k + 1) % every == 0:
            j = (k + 1) // every
            Z[j] = z
            R_out[j] = r

    return Start(Z, R_out, R_all, reference_steps(ref, r_const, R_all, sampled, grid.h), r0,
                 keep)
