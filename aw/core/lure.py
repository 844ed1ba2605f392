"""The Lur'e loop type that every condition, frequency twin and the simulator consume:
``ẋ = A x + B1 w1 + B2 w2``, ``z1 = C1 x + D11 w1 + D12 w2``, ``z2 = C2 x + D21 w1 + D22 w2``
with the uncertainty channel (w1, z1) and the dead-zone channel ``w2 = dz(z2)`` (eq. 16, the
loop closed through the UIO, a loop with a known actuator, a loop with the feedthrough L̃,
whose uncertainty channel has the direct terms D11, D12). ``aw.core.loop.AWLoop.lure`` builds
it from the anti-windup loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import control
import numpy as np

from aw.core.linalg import (
    balancing_transformation,
    check_hurwitz,
    require_continuous,
)
from aw.errors import (
    AWInputError,
    DimensionError,
)

__all__ = ["MINIMAL_AGREEMENT", "MINIMAL_TOL", "LureLoop"]

#: tolerance of ``control.minreal`` in ``LureLoop.minimal``
MINIMAL_TOL = 1e-9
#: a minimal realisation is used only when its frequency responses agree with the loop's to
#: this fraction of their largest gain
MINIMAL_AGREEMENT = 1e-8


@dataclass(frozen=True, eq=False)
class LureLoop:
    """A Lur'e loop with the uncertainty channel of eq. (16) and the dead-zone::

        ẋ = A x + B1 w1 + B2 w2,      w1 = Δ̃ z1,  z1 = C1 x + D11 w1 + D12 w2
        v = C2 x + D21 w1 + D22 w2,   w2 = dz(v) in the sector [0, K]
        zp = Cz x                      (performance output, eq. 12)

    Matrices may be cvxpy expressions affine in a decision variable (the AW gain while an
    SDP is built); ``transform`` and the conditions of ``aw.core.lmi.conditions`` work on both.

    Attributes
    ----------
    A, B1, B2, C1, C2, D21, D22, Cz : as above; m1 = rows of C1, m = rows of C2.
    sector : the sector matrix K_κ of eq. (10), diagonal (m × m).
    states : the partition of x as ``((name, size), ...)``, e.g. plant and controller.
    D11, D12 : the direct terms of the uncertainty channel (``None``: zero, as in eq. 16;
        ``L̃`` and ``−L̃`` for the loop with the feedthrough, ``AWLoop.lure(L, L_tilde)``).
    slope, odd, repeated : what else is known of the nonlinearity φ of the dead-zone channel
        (the IQC analysis, ``aw.iqc``, chooses its multipliers by them): slopes in
        [0, slope] (``None``: only the sector; the dead-zone's slopes lie in [0, 1]), φ odd
        (the dead-zone of symmetric limits), one function repeated on every channel.

    The IQC analysis reads the same loop as ``M: [w; f] → [v; z]`` with the nonlinearity
    channel ``w = w2`` → ``v`` (``m`` channels, the n_w of LURE.json) and the performance
    channel ``f = w1`` (``n_f``) → ``z = z1`` (``m1``): ``Bw, Bf,
    Cv, Cz = B2, B1, C2, C1`` and ``Dvw, Dvf, Dzw, Dzf = D22, D21, D12, D11``
    (``aw.iqc.lure.lure_system`` builds a loop from that form, ``aw.iqc.lure.io_blocks``
    returns it).
    """

    A: np.ndarray
    B1: object
    B2: object
    C1: np.ndarray
    C2: np.ndarray
    D21: np.ndarray
    D22: object
    sector: np.ndarray
    Cz: np.ndarray
    states: tuple[tuple[str, int], ...] = field(default_factory=tuple)
    D11: object = None
    D12: object = None
    slope: float | None = 1.0
    odd: bool = False
    repeated: bool = False

    @property
    def n_f(self) -> int:
        """Number of performance inputs f = w1 (columns of B1).

        Returns
        -------
        int
        """
        return int(np.shape(self.B1)[1])

    @property
    def k(self) -> float:
        """The sector bound that holds on every channel: min(κ, slope) for a sector matrix
        ``K = κ I`` (a slope bound k_s with φ(0) = 0 puts φ in the sector [0, k_s] too).

        Returns
        -------
        float

        Raises
        ------
        AWInputError
            The sector matrix is not a multiple of I (a bound per channel).
        """
        K = np.asarray(self.sector, dtype=float)
        kappa = float(K[0, 0])
        if not np.allclose(K, kappa * np.eye(K.shape[0])):
            raise AWInputError("the sector matrix is not a multiple of I: the IQC analysis "
                               "needs one sector [0, k] for every channel")
        return kappa if self.slope is None else min(kappa, float(self.slope))

    @property
    def has_feedthrough(self) -> bool:
        """Whether the uncertainty channel has a direct term (D11 or D12 given).

        Returns
        -------
        bool
            ``False`` for the loop (16), where ``z1 = C1 x``.
        """
        return self.D11 is not None or self.D12 is not None

    def direct(self) -> tuple[object, object]:
        """(D11, D12), zero matrices where not given.

        Returns
        -------
        tuple
            (m1 × m1, m1 × m) numbers or cvxpy expressions.
        """
        m1, m = self.m1, self.m
        return (np.zeros((m1, m1)) if self.D11 is None else self.D11,
                np.zeros((m1, m)) if self.D12 is None else self.D12)

    @property
    def n(self) -> int:
        """Number of states (rows of A).

        Returns
        -------
        int
        """
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Number of dead-zone channels.

        Returns
        -------
        int
            The size of the sector matrix (rows of C2).
        """
        return self.sector.shape[0]

    @property
    def m1(self) -> int:
        """Number of uncertainty channels.

        Returns
        -------
        int
            The rows of C1 (0 for a loop without uncertainty channel).
        """
        return self.C1.shape[0]

    def transform(self, T: np.ndarray) -> LureLoop:
        """The same loop in coordinates ``x = T x̃``.

        ``A → T⁻¹ A T``, ``B1, B2 → T⁻¹ B1, T⁻¹ B2``, ``C1, C2, Cz → C1 T, C2 T, Cz T``; the
        feedthroughs D11, D12, D21, D22, the sector and the ``states`` partition are unchanged
        (so T
        should respect the partition for ``states`` to stay meaningful).

        Parameters
        ----------
        T : numpy.ndarray
            (n, n) invertible transformation.

        Returns
        -------
        LureLoop
            A new loop; B1 and B2 may be cvxpy expressions.
        """
        Ti = np.linalg.inv(T)
        return replace(self, A=Ti @ self.A @ T, B1=Ti @ self.B1, B2=Ti @ self.B2,
                       C1=self.C1 @ T, C2=self.C2 @ T, Cz=self.Cz @ T)

    def with_weight(self, weight: control.StateSpace) -> LureLoop:
        """The loop with a stable weight W(s) (m1 × m1) appended to the uncertainty channel:
        ``z1 → W z1``, so that ``w1 = δ (W z1)`` with ‖δ‖∞ < k describes the actuator
        ``Δ_act = I + δ W`` (frequency-weighted multiplicative uncertainty)::

            A → [[A, 0], [Bw C1, Aw]],  B1, B2 → [B1; Bw D11], [B2; Bw D12],
            C1 → [Dw C1, Cw],  D11, D12 → Dw D11, Dw D12,  C2 → [C2, 0],  Cz → [Cz, 0].

        Without a direct term (D11 = D12 = 0, eq. 16) the weight's states are driven by x
        only, so B1 and B2 (where the AW gain enters) are only padded with zeros: a design
        LMI stays linear in L (book appendix, :ref:`app-multiplier`). ``weight`` must be
        stable with m1 inputs and outputs.

        Parameters
        ----------
        weight : control.StateSpace
            The continuous-time weight W(s), m1 × m1, A_w Hurwitz (e.g.
            ``aw.core.channels.Channels.statespace``).

        Returns
        -------
        LureLoop
            The loop with n + n_w states, the weight's appended last as ``("weight", n_w)``.

        Raises
        ------
        AWInputError
            ``weight`` is discrete-time or not stable.
        DimensionError
            ``weight`` is not m1 × m1.
        """
        require_continuous(weight, "the weight W(s)")
        Aw, Bw, Cw, Dw = (np.asarray(M, dtype=float) for M in
                          (weight.A, weight.B, weight.C, weight.D))
        if Dw.shape != (self.m1, self.m1):
            raise DimensionError(f"the weight must be {self.m1}×{self.m1} (one channel per "
                                 f"uncertainty input), got {Dw.shape[0]}×{Dw.shape[1]}")
        check_hurwitz(Aw, "the uncertainty weight W(s)", AWInputError)
        nw, n = Aw.shape[0], self.n
        A = np.block([[self.A, np.zeros((n, nw))], [Bw @ self.C1, Aw]])
        if self.has_feedthrough:  # the weight's states see z1's direct terms too
            D11, D12 = self.direct()
            direct = {"B1": _stack(self.B1, Bw @ D11), "B2": _stack(self.B2, Bw @ D12),
                      "D11": Dw @ D11, "D12": Dw @ D12}
        else:  # driven by x only: B1 and B2 padded with zeros
            direct = {"B1": _stack(self.B1, np.zeros((nw, self.B1.shape[1]))),
                      "B2": _stack(self.B2, np.zeros((nw, self.B2.shape[1])))}
        return replace(self, A=A, C1=np.hstack([Dw @ self.C1, Cw]),
                       C2=np.hstack([self.C2, np.zeros((self.C2.shape[0], nw))]),
                       Cz=np.hstack([self.Cz, np.zeros((self.Cz.shape[0], nw))]),
                       states=self.states + (("weight", nw),), **direct)

    def balanced(self, Bb: np.ndarray | None = None, Cb: np.ndarray | None = None,
                 ) -> tuple[LureLoop, np.ndarray, str]:
        """``transform`` by the square-root balancing of ``(A, Bb, Cb)``: ``(loop, T, method)``.

        Default: ``Bb = [B2, E]``, ``Cb = [C2; Eᵀ]`` with E selecting every state but the
        plant's (controller, observer, actuator, weight), the recipe of
        ``AWLoop.balanced`` for a loop whose gains are fixed (book appendix,
        :ref:`app-balancing`).

        Parameters
        ----------
        Bb : numpy.ndarray, optional
            (n, k) input matrix of the balanced Gramians.
        Cb : numpy.ndarray, optional
            (q, n) output matrix of the balanced Gramians. The default recipe is used unless
            both are given.

        Returns
        -------
        (loop, T, method) : tuple of (LureLoop, numpy.ndarray, str)
            The transformed loop, the (n, n) transformation ``x = T x̃`` and the method of
            ``aw.core.linalg.balancing_transformation``.
        """
        if Bb is None or Cb is None:
            n_p = dict(self.states).get("plant", 0)
            E = np.vstack([np.zeros((n_p, self.n - n_p)), np.eye(self.n - n_p)])
            Bb, Cb = np.hstack([self.B2, E]), np.vstack([self.C2, E.T])
        T, method = balancing_transformation(self.A, Bb, Cb)
        return self.transform(T), T, method

    def minimal(self, tol: float = MINIMAL_TOL) -> LureLoop:
        """The same loop without the states that no channel sees: a minimal realisation of
        ``[B1 B2]`` → ``[C1; C2; Cz]`` (``control.minreal``), balanced.

        Every transfer function of the loop (uncertainty, dead-zone and performance
        channels) is kept, so a Lur'e analysis of the result is one of this loop, provided
        the states removed are stable: a loop whose ``A`` is not Hurwitz is returned as it is.
        The reduction is accepted only when the frequency responses of all channels agree
        with this loop's to ``MINIMAL_AGREEMENT`` (relative to their largest gain) on a log
        grid over the loop's eigenvalue range; otherwise this loop is returned. The states
        become one partition ``("minimal", n)``. For the deviation loop of a plant-copy
        compensator (``aw.core.compensator.deviation_loop``) the structure is exact: on the
        bench 37 states → 11 at every tolerance from 1e-12 to 1e-6.

        Parameters
        ----------
        tol : float, default ``MINIMAL_TOL``
            The tolerance of ``control.minreal``.

        Returns
        -------
        LureLoop
            The reduced loop, or this loop.
        """
        if any(hasattr(M, "curvature") for M in (self.B1, self.B2, self.D22)):
            return self  # a loop with a decision variable inside is not reduced
        A = np.asarray(self.A, dtype=float)
        if self.n == 0 or np.max(np.linalg.eigvals(A).real) >= 0.0:
            return self
        B = np.hstack([np.asarray(self.B1, dtype=float), np.asarray(self.B2, dtype=float)])
        C = np.vstack([self.C1, self.C2, self.Cz])
        full = control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))
        red = control.minreal(full, tol=tol, verbose=False)
        if red.nstates >= self.n:
            return self
        Ar, Br, Cr = (np.asarray(M, dtype=float) for M in (red.A, red.B, red.C))
        lam = np.abs(np.linalg.eigvals(A))
        w = np.logspace(np.log10(lam.min()) - 2, np.log10(lam.max()) + 2, 200)
        g_full = full.frequency_response(w).complex
        g_red = control.ss(Ar, Br, Cr, np.zeros_like(full.D)).frequency_response(w).complex
        if np.max(np.abs(g_full - g_red)) > MINIMAL_AGREEMENT * np.max(np.abs(g_full)):
            return self
        n1, n2, m1 = self.B1.shape[1], self.C1.shape[0], self.C2.shape[0]
        out = replace(self, A=Ar, B1=Br[:, :n1], B2=Br[:, n1:], C1=Cr[:n2],
                      C2=Cr[n2:n2 + m1], Cz=Cr[n2 + m1:], states=(("minimal", red.nstates),))
        return out.balanced(Bb=Br, Cb=Cr[:n2 + m1])[0]


def _stack(B, lower):
    """``[B; lower]`` for numpy arrays and cvxpy expressions (B itself when ``lower`` has no
    rows)."""
    if np.shape(lower)[0] == 0:
        return B
    if hasattr(B, "curvature") or hasattr(lower, "curvature"):
        import cvxpy as cp

        return cp.vstack([B, lower])
    return np.vstack([B, lower])
