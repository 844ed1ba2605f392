"""The step loop of ``aw.sim.integrator`` for a loop whose plant is nonlinear.

Same scheme as for a linear plant (``aw.sim.integrator``): ETD2RK on the split
``ż = A_μ z + W w`` with ``w = [r; u_p − P_μ v_z; δy; ν_x]``, where ``δy = h(x) − C_p x``
and ``ν_x = f(x, u) − A_p x − B_p u_p`` are the residual of the plant's Jacobian
linearisation at ``x0``; predictor ``a = Φ z_n + Γ₁ w_n + Γ₂ Δw_known``, corrector
``z_{n+1} = a + Γ₂ (w(a) − w_n − Δw_known)``, always taken (the residual changes over every
step).

Cost. Every entry of w is affine in the *point vector* ``π = [z; r; u_p; h(x); f(x, u)]``
of the state where it is evaluated, so each mode's predictor and corrector are one matrix
each, built once per mode (:class:`NonlinearModes`):

* predictor ``a = K_μ [π_n; r(t_{n+1}⁻)]``,
* corrector ``z_{n+1} = a + C_μ (π(a) − π_n)``.

A step then costs four matrix-vector products and two evaluations of the plant, the small
vector arithmetic of a point (the saturation, the delay line) in Python floats, where
numpy's per-call cost exceeds the arithmetic. Mathematically the steps are those of the
split form; in floating point they differ from it by rounding (about 1e-15 relative on the
bench's traces).
"""

from __future__ import annotations

from collections.abc import Callable
from operator import mul

import numpy as np

from aw.sim.model import LoopModel, TimeGrid
from aw.sim.stepping import DelayLine, ModeCache, start

__all__ = ["NonlinearModes", "integrate_nonlinear"]


class NonlinearModes(dict[bytes, tuple[np.ndarray, np.ndarray]]):
    """Each mode's ``(K_μ, C_μ)`` (module docstring), built on first look-up from the
    mode's exact step matrices (``aw.sim.stepping.ModeCache``).

    The point vector is ``π = [z (n); r (p); u_p (m); y (p); f (n_p)]``; ``K_μ`` acts on
    ``[π; r_end]`` and ``C_μ`` on a difference of point vectors.
    """

    def __init__(self, model: LoopModel, modes: ModeCache) -> None:
        super().__init__()
        self._modes = modes
        n, p, m, n_p = model.n, model.p, model.m, model.n_p
        self._sizes = (n, p, m, n_p)
        self._Cv, self._Dv = model.Cv, model.Dv
        self._Cp, self._Ap = model.Cp, model.Ap
        BpND = model.Bp.copy()
        BpND[:, model.delayed] = 0.0  # the delayed inputs enter through f alone
        self._BpND = BpND

    def __missing__(self, key: bytes) -> tuple[np.ndarray, np.ndarray]:
        n, p, m, n_p = self._sizes
        _, G123, G2, Pm = self._modes[key]
        q = 2 * p + m + n_p
        Phi, G1 = G123[:, :n], G123[:, n : n + q]
        iz, ir, iu, iy, i_f = 0, n, n + p, n + p + m, n + 2 * p + m
        width = i_f + n_p
        # w = T π: [r; u_p − P_μ C_v z; y − C_p x; f − A_p x − B_p,ND u_p]
        T = np.zeros((q, width))
        T[:p, ir:iu] = np.eye(p)
        T[p : p + m, iz : iz + n] = -Pm @ self._Cv
        T[p : p + m, iu:iy] = np.eye(m)
        T[p + m : 2 * p + m, :n_p] = -self._Cp
        T[p + m : 2 * p + m, iy:i_f] = np.eye(p)
        T[2 * p + m :, :n_p] = -self._Ap
        T[2 * p + m :, iu:iy] = -self._BpND
        T[2 * p + m :, i_f:] = np.eye(n_p)
        # the known change of w over the step: Δw = D (r_end − r_n), D = [I; P_μ D_v; 0; 0]
        D = np.zeros((q, p))
        D[:p] = np.eye(p)
        D[p : p + m] = Pm @ self._Dv
        Er = np.zeros((p, width))
        Er[:, ir:iu] = np.eye(p)
        K = np.zeros((n, width + p))
        K[:, :n] = Phi
        K[:, :width] += G1 @ T - G2 @ D @ Er
        K[:, width:] = G2 @ D
        C = G2 @ (T - D @ Er)
        self[key] = (K, C)
        return K, C


def integrate_nonlinear(
    model: LoopModel,
    ref: Callable[[float], np.ndarray] | None,
    r_const: np.ndarray,
    grid: TimeGrid,
    modes: ModeCache,
    saturate: Callable[[np.ndarray], tuple[np.ndarray, bytes]] | None,
    line: DelayLine | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The step loop for a nonlinear plant (module docstring).

    Parameters
    ----------
    model : LoopModel
        The stacked loop, ``model.nonlinear`` not ``None``.
    ref, r_const, grid : as ``aw.sim.integrator.integrate``.
    modes : ModeCache
        The loop's per-mode step matrices.
    saturate : callable or None
        ``v ↦ (u_p, key)`` for the feedthrough's algebraic loop (``aw.sim.pwl``); ``None``:
        the plain saturation, evaluated here in floats.
    line : DelayLine or None
        The delay line of the delayed plant inputs (``None``: no dead time).

    Returns
    -------
    Z, R, R_all : numpy.ndarray
        As ``aw.sim.integrator.integrate``.
    """
    nl = model.nonlinear
    assert nl is not None
    n_steps = grid.n_steps
    n, p, n_p = model.n, model.p, model.n_p
    fused = NonlinearModes(model, modes)
    f, hx = nl.derivative, nl.output
    S = np.vstack([np.hstack([model.Cp, np.zeros((p, n - n_p))]), model.Cv])
    Dv = model.Dv.tolist()
    lo, hi = model.lower.tolist(), model.upper.tolist()
    delayed = model.delayed.tolist()
    store = line.store if line is not None else None
    values = line.values if line is not None else None
    keys: dict[tuple[float, ...], bytes] = {}

    def clip(v: list[float]) -> tuple[list[float], bytes]:
        up = [min(max(vi, a), b) for vi, a, b in zip(v, lo, hi, strict=True)]
        sign = tuple([float((vi > ui) - (vi < ui)) for vi, ui in zip(v, up, strict=True)])
        key = keys.get(sign)
        if key is None:
            key = keys[sign] = np.array(sign).tobytes()
        return up, key

    def saturation(z: np.ndarray, r: list[float]) -> tuple[list[float], list[float], bytes]:
        """y = h(x) and (u_p, mode) at the state z and reference r."""
        s = (S @ z).tolist()
        y = np.asarray(hx(z[:n_p]), dtype=float).tolist()
        # v = C_v z + D_v (r − δy), δy = y − C_p x
        e = [rj - yj + sj for rj, yj, sj in zip(r, y, s[:p], strict=True)]
        v = [si + sum(map(mul, row, e)) for si, row in zip(s[p:], Dv, strict=True)]
        if saturate is None:
            up, key = clip(v)
        else:
            up_a, key = saturate(np.array(v))
            up = up_a.tolist()
        return y, up, key

    def point(z: np.ndarray, r: np.ndarray, y: list[float], up: list[float],
              ud: list[float] | None) -> np.ndarray:
        """π = [z; r; u_p; y; f(x, u)], the delayed channels of u taken from ud."""
        if ud is None:
            u = up
        else:
            u = list(up)
            for j, ch in enumerate(delayed):
                u[ch] = ud[j]
        fx = np.asarray(f(z[:n_p], np.array(u)), dtype=float)
        return np.concatenate((z, r, up + y, fx))

    Z, R_out, R_all, r_step, r_n, keep = start(model, ref, r_const, grid)
    z = model.z0.copy()
    ud = values(0) if values is not None else None
    y, up, key = saturation(z, r_n.tolist())
    if store is not None:
        store(0, up)
    pv = point(z, r_n, y, up, ud)

    with np.errstate(all="ignore"):
        for k in range(n_steps):
            K, C = fused[key]
            r_end, r_1 = r_step(k)
            a = K @ np.concatenate((pv, r_end))
            # the point at the predictor (with a tentative u_p for a dead time < h)
            y_a, up_a, _ = saturation(a, r_end.tolist())
            ud_end = None
            if store is not None:
                store(k + 1, up_a)
                ud_end = values(k + 1)
            z = a + C @ (point(a, r_end, y_a, up_a, ud_end) - pv)
            # the point at the start of the next step
            y, up, key = saturation(z, r_1.tolist())
            if store is not None:
                store(k + 1, up)
                ud = values(k + 1)
            pv = point(z, r_1, y, up, ud)
            r_n = r_1
            keep(k, z, r_n)
    return Z, R_out, R_all
