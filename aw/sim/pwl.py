"""The exact solution of the algebraic loop through the saturation, ``u_p = sat(v + G u_p)``
(the feedthrough L̃ of ``aw.core.loop.AWLoop.lure``; book appendix, :ref:`app-ft-wellposed`).

The saturation is piecewise linear: in a *pattern* σ ∈ {−1, 0, 1}^m (channel i at its lower
limit, free, at its upper limit) ``u_p = D_f s + (I − D_f) ℓ_σ`` with ``D_f = diag(σ = 0)``
and ℓ_σ the active limits, so with ``s = v + G u_p``::

    u_p = (I − D_f G)⁻¹ (D_f v + (I − D_f) ℓ_σ),

and σ is the solution's pattern iff ``s`` lies in σ's region (free: ``lo ≤ s ≤ hi``; upper:
``s ≥ hi``; lower: ``s ≤ lo``). ``PWLSaturation`` tries the pattern of the last solution and
the pattern of ``sat(v)`` first, then every other pattern (3^m of them): no fixed-point
iteration, which could fail silently. The solution is unique for every v iff every
``det(I − D_f G)`` is positive (Fujisawa and Kuh's theorem on piecewise-linear maps); for
``G = (I + L̃)⁻¹ L̃`` that is ``I + L̃`` being a P-matrix.
"""

from __future__ import annotations

import itertools

import numpy as np

from aw.errors import AWInputError

__all__ = ["PWLSaturation", "check_loop_well_posed"]


def check_loop_well_posed(G: np.ndarray) -> None:
    """Require ``det(I − D_f G) > 0`` for every 0/1 diagonal ``D_f`` (a unique solution of
    ``u_p = sat(v + G u_p)`` for every v); raise ``AWInputError`` naming the free set.

    Parameters
    ----------
    G : numpy.ndarray
        (m, m) gain of the algebraic loop ``s = v + G u_p`` (2^m free sets are checked).

    Raises
    ------
    AWInputError
        Some ``det(I − D_f G)`` is not positive, or ``I − D_f G`` has a condition number
        above 10⁸.

    Examples
    --------
    >>> check_loop_well_posed(np.array([[0.5]]))
    >>> check_loop_well_posed(np.array([[2.0]]))
    Traceback (most recent call last):
        ...
    aw.errors.AWInputError: the algebraic loop ... with the channels [1] free
    """
    m = G.shape[0]
    for free in itertools.product((0.0, 1.0), repeat=m):
        f = np.array(free)
        M = np.eye(m) - f[:, None] * G
        det = float(np.linalg.det(M))
        if not det > 0 or np.linalg.cond(M) > 1e8:
            chans = [i + 1 for i in range(m) if f[i]] or "none"
            raise AWInputError(
                "the algebraic loop through the saturation u_p = sat(v + G u_p) is not well "
                f"posed: det(I - D G) = {det:.3g} with the channels {chans} free")


class PWLSaturation:
    """``v ↦ (u_p, key)`` with ``u_p = sat(v + G u_p)`` solved exactly.

    ``key`` is the pattern σ as float bytes (the key of ``aw.sim.integrator.ModeCache``,
    ``np.sign(s − sat(s))``). ``G`` must satisfy ``check_loop_well_posed``.
    """

    def __init__(self, G: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        self.G, self.lower, self.upper = G, lower, upper
        m = G.shape[0]
        self.m = m
        self._pats: list[tuple[np.ndarray, np.ndarray, np.ndarray, bytes]] = []
        for sig in itertools.product((0.0, 1.0, -1.0), repeat=m):
            s = np.array(sig)
            if np.any((s > 0) & ~np.isfinite(upper)) or np.any((s < 0) & ~np.isfinite(lower)):
                continue  # no active limit at infinity
            f = (s == 0).astype(float)
            lim = np.where(s > 0, upper, np.where(s < 0, lower, 0.0))
            Minv = np.linalg.inv(np.eye(m) - f[:, None] * G)
            self._pats.append((s, Minv * f[None, :], Minv @ ((1.0 - f) * lim), s.tobytes()))
        self._index = {p[3]: i for i, p in enumerate(self._pats)}
        self._last = 0

    def _try(self, i: int, v: np.ndarray, tol: float) -> tuple[np.ndarray, float]:
        s_pat, P, c, _ = self._pats[i]
        up = P @ v + c
        s = v + self.G @ up
        lo, hi = self.lower, self.upper
        viol = np.where(s_pat == 0, np.maximum(lo - s, s - hi),
                        np.where(s_pat > 0, hi - s, s - lo))
        return up, float(np.max(viol))

    def __call__(self, v: np.ndarray) -> tuple[np.ndarray, bytes]:
        tol = 1e-12 * (1.0 + float(np.max(np.abs(v))))
        clip = np.minimum(np.maximum(v, self.lower), self.upper)
        first = self._index.get(np.sign(v - clip).tobytes(), 0)
        best = None
        for i in itertools.chain((self._last, first), range(len(self._pats))):
            up, viol = self._try(i, v, tol)
            if viol <= tol:
                self._last = i
                return up, self._pats[i][3]
            if best is None or viol < best[1]:
                best = (i, viol, up)
        # only reached through rounding at a region boundary: the least violated pattern
        assert best is not None
        self._last = best[0]
        return best[2], self._pats[best[0]][3]
