"""The loops of the study: the anti-windup loop of eq. (9)/(16) and the Lur'e loop type that
every condition, frequency twin and the simulator consume.

Sign conventions (book appendix, :ref:`app-signs`). Plant ``ẋp = Ap xp + Bp up``,
``y = Cp xp``; controller on ``e = r − y``: ``ẋc = Ac xc + Bc e + L (up − uc)``,
``uc = Cc xc + Dc e``; ``up = sat(uc) = uc − dz(uc)``. With ``x = [xp; xc]`` and ``r = 0``::

    ẋ = A x + (Bw + BL L) w1,   z1 = uc = C x,   w1 = dz(z1)              (9)
    A  = [[Ap − Bp Dc Cp, Bp Cc], [−Bc Cp, Ac]],   C = [−Dc Cp, Cc]
    Bw = −[Bp; 0],   BL = −[0; I]   so   Bw + BL L = −[Bp; L].

The performance channel of eqs. (12)–(13) is
``T_{zp,w1}(s) = Qc Cp_c (sI − A)⁻¹ (Bw + BL L) Rc`` with ``Cp_c = [0 I]`` (the paper writes
it ``C_p``; here ``Cp_c`` to keep it apart from the plant's output matrix).

Two types:

* ``AWLoop`` — the validated plant/controller pair with its saturation, in which the AW gain
  L is still free (it enters the input matrix affinely). Design, analysis and simulation
  all take it.
* ``LureLoop`` — one Lur'e system with L fixed (numeric, or a cvxpy expression while an SDP
  is built): ``ẋ = A x + B1 w1 + B2 w2``, ``z1 = C1 x`` (uncertainty channel,
  ``w1 = Δ̃ z1``), ``v = C2 x + D21 w1 + D22 w2`` (dead-zone input, ``w2 = dz(v)``),
  ``zp = Cz x`` (performance), with the sector matrix K. ``AWLoop.lure(L)`` gives the loop
  (16); ``aw.core.uio.extended_loop`` the loop closed through the UIO. D22 is the room left for
  a direct-feedthrough gain, the ``states`` partition for appended actuator or weight
  states.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike

from aw.core.linalg import (
    as_matrix,
    balancing_transformation,
    check_hurwitz,
    require_continuous,
    weight_matrix,
)
from aw.core.lure import LureLoop
from aw.core.saturation import Saturation
from aw.core.scaling import (
    gain_scale,
    stiffness_note,
    time_scale,
)
from aw.core.wellposed import feedthrough_gain
from aw.errors import (
    AWInputError,
    DimensionError,
    InfeasibleStatusError,
    NumericalTroubleError,
    UnstablePlantError,
    reworded,
)

__all__ = [
    "AWLoop",
    "BalancedLoop",
    "LureLoop",
    "Saturation",
    "assemble_loop",
    "closed_loop_matrices",
    "mismatch_system",
    "solve_on",
]


def closed_loop_matrices(Ap: np.ndarray, Bp: np.ndarray, Cp: np.ndarray, Ac: np.ndarray,
                         Bc: np.ndarray, Cc: np.ndarray, Dc: np.ndarray,
                         ) -> tuple[np.ndarray, np.ndarray]:
    """``(A, C)`` of eq. (9): the unsaturated loop of a strictly proper plant and a controller
    acting on ``e = r − y``, state ``[xp; xc]``, output ``uc``.

    ``A = [[Ap − Bp Dc Cp, Bp Cc], [−Bc Cp, Ac]]``, ``C = [−Dc Cp, Cc]``. The one closed-loop
    assembly of the package (the bench's H∞ design, the UIO loop and the simulator use it).

    Parameters
    ----------
    Ap, Bp, Cp : numpy.ndarray
        Plant matrices of eq. (1): (n_p, n_p), (n_p, m), (p, n_p).
    Ac, Bc, Cc, Dc : numpy.ndarray
        Controller matrices of eq. (2): (n_c, n_c), (n_c, p), (m, n_c), (m, p).

    Returns
    -------
    (A, C) : tuple of numpy.ndarray
        The (n_p + n_c) square state matrix and the (m, n_p + n_c) output matrix of
        ``uc``. Not validated: ``assemble_loop`` checks the shapes and that A is Hurwitz.

    Examples
    --------
    >>> A, C = closed_loop_matrices(*(np.array([[v]]) for v in (-1.0, 1.0, 1.0, 0.0, 1.0,
    ...                                                         2.0, 1.0)))
    >>> A.tolist(), C.tolist()
    ([[-2.0, 2.0], [-1.0, 0.0]], [[-1.0, 2.0]])
    """
    A = np.block([[Ap - Bp @ Dc @ Cp, Bp @ Cc], [-Bc @ Cp, Ac]])
    C = np.hstack([-Dc @ Cp, Cc])
    return A, C


@dataclass(frozen=True, eq=False)
class AWLoop:
    """The validated anti-windup loop of eq. (9) (without the AW gain, which enters B
    linearly). Built by ``assemble_loop``; taken by design, analysis and simulation.

    Attributes
    ----------
    Ap, Bp, Cp : plant matrices (eq. 1).
    Ac, Bc, Cc, Dc : controller matrices (eq. 2).
    A : closed-loop state matrix of eq. (9), states ``[xp; xc]``.
    C : ``z1 = uc = C x`` of eq. (9).
    Bw, BL : input matrices of eq. (9); ``B(L) = Bw + BL L = −[Bp; L]``.
    Cp_c : ``[0 I]``, the controller-state selector of eq. (12).
    sector : the sector matrix K_κ of eq. (10) (default I).
    saturation : limits, when given.
    """

    Ap: np.ndarray
    Bp: np.ndarray
    Cp: np.ndarray
    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray
    A: np.ndarray
    C: np.ndarray
    Bw: np.ndarray
    BL: np.ndarray
    Cp_c: np.ndarray
    sector: np.ndarray
    saturation: Saturation | None

    @property
    def n_plant(self) -> int:
        """Number of plant states n_p.

        Returns
        -------
        int
        """
        return self.Ap.shape[0]

    @property
    def n_controller(self) -> int:
        """Number of controller states n_c (the rows of the AW gain L).

        Returns
        -------
        int
        """
        return self.Ac.shape[0]

    @property
    def n(self) -> int:
        """Number of closed-loop states, n_p + n_c.

        Returns
        -------
        int
        """
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Number of plant inputs (saturated channels).

        Returns
        -------
        int
        """
        return self.Bp.shape[1]

    @property
    def p(self) -> int:
        """Number of plant outputs (controller inputs).

        Returns
        -------
        int
        """
        return self.Cp.shape[0]

    def weights(self, Qc: ArrayLike | None, Rc: ArrayLike | None,
                ) -> tuple[np.ndarray, np.ndarray]:
        """The weights of eq. (13) validated once: Qc (n_c × n_c) and Rc (m × m).

        Parameters
        ----------
        Qc, Rc : array_like or None
            Symmetric positive definite matrices, a vector (the diagonal) or ``None`` (I).

        Returns
        -------
        (Qc, Rc) : tuple of numpy.ndarray

        Raises
        ------
        AWInputError
            A weight of the wrong size, not finite, or not symmetric positive definite
            (``aw.core.linalg.weight_matrix``).
        """
        return (weight_matrix(Qc, self.n_controller, "Qc"),
                weight_matrix(Rc, self.m, "Rc"))

    def gain(self, L: ArrayLike | None) -> np.ndarray:
        """Validate an AW gain: ``None`` means ``L = 0`` (no anti-windup).

        Parameters
        ----------
        L : array_like or None
            The AW gain of eq. (2), n_c × m.

        Returns
        -------
        numpy.ndarray
            (n_c, m) finite float matrix (zeros for ``None``).

        Raises
        ------
        AWInputError
            L is not numeric.
        DimensionError
            L is not n_c × m.
        NonFiniteError
            L has a NaN or infinite entry.
        """
        if L is None:
            return np.zeros((self.n_controller, self.m))
        return as_matrix(L, "AW gain L", (self.n_controller, self.m))

    def B(self, L):
        """``Bw + BL L = −[Bp; L]`` of eq. (9); ``L`` numeric (validated; ``None`` = 0) or a
        cvxpy expression.

        Parameters
        ----------
        L : array_like, None or cvxpy.Expression
            The AW gain, n_c × m; a numeric one is validated by ``gain``.

        Returns
        -------
        numpy.ndarray or cvxpy.Expression
            (n, m) input matrix of w1, affine in L.

        Raises
        ------
        AWInputError
            A numeric L is malformed (see ``gain``).
        """
        if not hasattr(L, "curvature"):  # anything but a cvxpy expression is validated
            L = self.gain(L)
        return self.Bw + self.BL @ L

    def lure(self, L, L_tilde=None) -> LureLoop:
        """The Lur'e loop (16) for the gain L and the feedthrough L̃ (numeric or cvxpy)::

            B1 = −B2,  B2 = −[Bp (I + L̃); L],  C1 = C2 = C,
            D11 = L̃,  D12 = −L̃,  D21 = I + L̃,  D22 = −L̃,  Cz = Cp_c.

        With ``w1 = Δ̃ uc`` the actuator output is ``uc + w1``, the dead-zone input
        ``v = z1 + w1`` and the plant input ``uc + w1 − w2`` (eqs. 16–17); without actuator
        uncertainty (w1 = 0) it is the loop (9). With L̃ the controller's output equation is
        ``uc = Cc xc + Dc e + L̃ (up − uc)``, the algebraic loop ``uc + L̃ dz(uc) = ū``
        (book appendix, :ref:`app-ft-loop`); every matrix is affine in (L, L̃) jointly.
        ``L_tilde=None`` is the paper's loop (D11 = D12 = 0, D21 = I, D22 = 0).

        Parameters
        ----------
        L : array_like, None or cvxpy.Expression
            The AW gain, n_c × m (``None``: no AW); a numeric one is validated by ``gain``.
        L_tilde : array_like, None or cvxpy.Expression, optional
            The feedthrough, m × m (``None``: none); a numeric one is validated
            (``aw.core.wellposed.feedthrough_gain``), not checked for well-posedness.

        Returns
        -------
        LureLoop
            The loop (16) with m1 = m, sector K and states ``plant``, ``controller``.

        Examples
        --------
        >>> loop = assemble_loop(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
        ...                      ([[0.0]], [[1.0]], [[2.0]], [[1.0]]))
        >>> lp = loop.lure([[0.5]], [[0.25]])
        >>> lp.B2.ravel().tolist(), lp.D22.tolist(), lp.D11.tolist()
        ([-1.25, -0.5], [[-0.25]], [[0.25]])
        """
        B = self.B(L)
        m = self.m
        states = (("plant", self.n_plant), ("controller", self.n_controller))
        if L_tilde is None:
            return LureLoop(A=self.A, B1=-B, B2=B, C1=self.C, C2=self.C, D21=np.eye(m),
                            D22=np.zeros((m, m)), sector=self.sector, Cz=self.Cp_c,
                            states=states)
        if not hasattr(L_tilde, "curvature"):
            L_tilde = feedthrough_gain(L_tilde, m)
        B2 = B + self.Bw @ L_tilde
        return LureLoop(A=self.A, B1=-B2, B2=B2, C1=self.C, C2=self.C, D21=np.eye(m) + L_tilde,
                        D22=-L_tilde, sector=self.sector, Cz=self.Cp_c, states=states,
                        D11=L_tilde, D12=-L_tilde)

    def with_actuator(self, L: ArrayLike | None, actuator: control.StateSpace) -> LureLoop:
        """The loop of Fig. 4 with a known LTI actuator between controller and saturation,
        the dead-zone acting on the actuator output and the measured plant input fed to L.

        Actuator ``ẋa = Aa xa + Ba uc``, ``z2 = Ca xa + Da uc`` (m × m); ``w = dz(z2)``, plant
        input ``up = z2 − w``, AW term ``L (up − uc)``. With ``E = [Bp; L] = −B(L)`` and
        ``uc = C x``::

            ẋ  = (A + E (Da − I) C) x + E Ca xa − E w
            ẋa = Ba C x + Aa xa,        v = z2 = Da C x + Ca xa,

        a Lur'e loop without uncertainty channel (m1 = 0) whose A holds L: analysis only (the
        circle criterion would be bilinear in L).

        Parameters
        ----------
        L : array_like or None
            The AW gain, n_c × m (``None``: no AW).
        actuator : control.StateSpace
            The continuous-time actuator, m inputs and m outputs (e.g.
            ``aw.core.channels.Channels.statespace``).

        Returns
        -------
        LureLoop
            The loop with n + n_a states (``plant``, ``controller``, ``actuator``), m1 = 0.

        Raises
        ------
        UnstablePlantError
            The unsaturated loop with the actuator is not Hurwitz.
        DimensionError
            The actuator is not m × m, or L does not have the shape n_c × m.
        AWInputError
            The actuator is discrete-time, or L is malformed.
        """
        Lv = self.gain(L)
        require_continuous(actuator, "the actuator")
        Aa, Ba, Ca, Da = (np.asarray(M, dtype=float) for M in
                          (actuator.A, actuator.B, actuator.C, actuator.D))
        m = self.m
        if Da.shape != (m, m):
            raise DimensionError(f"the actuator must have {m} inputs and {m} outputs, got "
                                 f"{Da.shape[1]} inputs and {Da.shape[0]} outputs")
        E = -self.B(Lv)
        na = Aa.shape[0]
        A = np.block([[self.A + E @ (Da - np.eye(m)) @ self.C, E @ Ca], [Ba @ self.C, Aa]])
        check_hurwitz(A, "the unsaturated loop with the actuator (plant, controller, AW gain, "
                      "actuator)", UnstablePlantError)
        return LureLoop(A=A, B1=np.zeros((self.n + na, 0)), B2=np.vstack([-E, np.zeros((na, m))]),
                        C1=np.zeros((0, self.n + na)), C2=np.hstack([Da @ self.C, Ca]),
                        D21=np.zeros((m, 0)), D22=np.zeros((m, m)), sector=self.sector,
                        Cz=np.hstack([self.Cp_c, np.zeros((self.n_controller, na))]),
                        states=(("plant", self.n_plant), ("controller", self.n_controller),
                                ("actuator", na)))

    @cached_property
    def balanced(self) -> BalancedLoop:
        """The same loop in balanced state coordinates, for the LMI solvers.

        The LMIs and every figure they certify (κ*, γ, the H2 bound) are invariant under a
        state transformation ``x = T x̃`` (A → T⁻¹AT, B → T⁻¹B, C → CT, and the
        congruence X → T⁻¹XT⁻ᵀ), while interior-point accuracy is not. ``T`` balances the
        Gramians of the map from ``[w1, L-channel]`` (inputs ``[Bw, BL]``) to ``[z1; xc]``
        (outputs ``[C; Cp_c]``) (``aw.core.linalg.balancing_transformation``). Memoised on the
        loop.
        """
        return self.balanced_in(time_scale(self.A))

    def balanced_in(self, omega: float) -> BalancedLoop:
        """``balanced`` in the time τ = ω t of the caller's choice (a design retries other
        units when the solver fails, ``aw.core.synthesis.in_time_scales``).

        Parameters
        ----------
        omega : float
            The time scale ω > 0 (rad/s in the loop's unit of time); ``balanced`` uses
            ``time_scale(A)``.

        Returns
        -------
        BalancedLoop
            The balanced loop (in the original time), its T and method, ``omega`` and the
            ``gain_scale`` of L.
        """
        Cb = np.vstack([self.C, self.Cp_c])
        ls = gain_scale(self.A, self.Bw, self.BL, Cb)
        # balanced in that time, with the L-channel at the size of the w-channel: the
        # Gramians are then free of the user's units of time and of L
        T, method = balancing_transformation(self.A / omega,
                                             np.hstack([self.Bw, ls * self.BL]) / omega, Cb)
        return BalancedLoop(self.transform(T), T, method, float(omega), ls)

    def transform(self, T: np.ndarray) -> AWLoop:
        """The loop in coordinates ``x = T x̃`` (the AW gain L is unchanged).

        ``A → T⁻¹ A T``, ``C → C T``, ``Bw, BL → T⁻¹ Bw, T⁻¹ BL``, ``Cp_c → Cp_c T``; the plant
        and controller matrices are kept as given.

        Parameters
        ----------
        T : numpy.ndarray
            (n, n) invertible transformation.

        Returns
        -------
        AWLoop
        """
        Ti = np.linalg.inv(T)
        return replace(self, A=Ti @ self.A @ T, C=self.C @ T, Bw=Ti @ self.Bw,
                       BL=Ti @ self.BL, Cp_c=self.Cp_c @ T)

    def time_scaled(self, omega: float) -> AWLoop:
        """The loop in the time ``τ = ω t``: ``A → A/ω``, ``Bw → Bw/ω``, ``BL → BL/ω``, so
        that ``B(L) → B(L)/ω`` with the same L. Every transfer function becomes
        ``G(ω s)``: frequency-domain figures (κ*, γ) are unchanged, an H2 norm is divided by
        √ω (book appendix, :ref:`app-balancing`).

        Parameters
        ----------
        omega : float
            The time scale ω > 0.

        Returns
        -------
        AWLoop
            The scaled loop; the plant and controller matrices are kept as given.
        """
        return replace(self, A=self.A / omega, Bw=self.Bw / omega, BL=self.BL / omega)

    @cached_property
    def plant(self) -> control.StateSpace:
        """The plant (Ap, Bp, Cp, 0) as a ``control.StateSpace``."""
        return control.ss(self.Ap, self.Bp, self.Cp, np.zeros((self.p, self.m)))

    @cached_property
    def controller(self) -> control.StateSpace:
        """The controller (Ac, Bc, Cc, Dc) as a ``control.StateSpace``."""
        return control.ss(self.Ac, self.Bc, self.Cc, self.Dc)


@dataclass(frozen=True, eq=False)
class BalancedLoop:
    """A loop in balanced state coordinates ``x = T x̃`` with the conditioning of the
    change, the time scale ω of ``time_scale`` (``scaled``: the balanced loop in the time
    τ = ω t, what the SDPs are given) and the ``gain_scale`` of the AW gain: a design solves
    for ``L / gain_scale``."""

    loop: AWLoop
    T: np.ndarray
    method: str
    omega: float = 1.0
    gain_scale: float = 1.0

    @property
    def condition_T(self) -> float:
        """The 2-norm condition number of the change of coordinates T.

        Returns
        -------
        float
        """
        return float(np.linalg.cond(self.T))

    @cached_property
    def scaled(self) -> AWLoop:
        """``loop.time_scaled(omega)``: the loop's poles of unit geometric-mean size, free of
        the user's unit of time; H2 figures of it are multiplied by √ω."""
        return self.loop.time_scaled(self.omega)



def _statespace_matrices(sys: control.StateSpace | Sequence[ArrayLike], name: str,
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(sys, control.StateSpace):
        require_continuous(sys, name)
        mats = (sys.A, sys.B, sys.C, sys.D)
    elif isinstance(sys, control.TransferFunction):
        raise AWInputError(f"{name} must be given in state space (control.ss), not as a transfer "
                           "function")
    else:
        try:
            mats = tuple(sys)
        except TypeError:
            raise AWInputError(f"{name} must be a control.StateSpace or (A, B, C, D)") from None
        if len(mats) != 4:
            raise AWInputError(f"{name} must have four matrices A, B, C, D; got {len(mats)}")
    A = as_matrix(mats[0], f"{name} A")
    n = A.shape[0]
    if A.shape != (n, n):
        raise DimensionError(f"{name} A must be square; it is {A.shape[0]}×{A.shape[1]}")
    if n == 0:  # a static gain: B and C are empty, D gives the sizes
        D = as_matrix(mats[3], f"{name} D")
        return A.reshape(0, 0), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D
    B = as_matrix(mats[1], f"{name} B", (n, None))
    C = as_matrix(mats[2], f"{name} C", (None, n))
    D = as_matrix(mats[3], f"{name} D", (C.shape[0], B.shape[1]))
    return A, B, C, D


def assemble_loop(plant: control.StateSpace | Sequence[ArrayLike],
                  controller: control.StateSpace | Sequence[ArrayLike], *,
                  sector: ArrayLike | None = None,
                  saturation: tuple[ArrayLike, ArrayLike] | None = None,
                  stable_plant: bool = True) -> AWLoop:
    """Validate plant and controller and build the closed loop of eq. (9).

    Parameters
    ----------
    plant : control.StateSpace or sequence of array_like
        The stable plant P of eq. (1), continuous-time, ``(Ap, Bp, Cp, Dp)`` with
        ``Dp = 0``.
    controller : control.StateSpace or sequence of array_like
        The linear controller of eq. (2) acting on ``e = r − y``, ``(Ac, Bc, Cc, Dc)``, with
        at least one state.
    sector : array_like, optional
        K_κ of eq. (10), m × m diagonal with entries in (0, 1]; default I.
    saturation : tuple of (array_like, array_like), optional
        ``(lower, upper)`` limit vectors of the m inputs (``Saturation.from_limits``).
    stable_plant : bool, optional
        Require a Hurwitz plant (default): the global results (14), (22) assume one. With
        ``False`` an unstable plant is accepted for the regional results
        (``aw.core.regional``); the unsaturated closed loop must still be stable.

    Returns
    -------
    AWLoop

    Raises
    ------
    UnstablePlantError
        The plant is not Hurwitz (naming the eigenvalues; only with ``stable_plant``), or
        the controller does not stabilise the unsaturated loop.
    DimensionError, NonFiniteError, AWInputError
        Malformed data: wrong shapes, non-finite entries, a transfer function or a
        discrete-time system, a plant with ``Dp ≠ 0``, a static controller, a bad sector or
        bad limits.

    Examples
    --------
    >>> loop = assemble_loop(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
    ...                      ([[0.0]], [[1.0]], [[2.0]], [[1.0]]), saturation=([-1], [1]))
    >>> loop.n, loop.m, loop.B([[0.5]]).ravel().tolist()
    (2, 1, [-1.0, -0.5])
    """
    Ap, Bp, Cp, Dp = _statespace_matrices(plant, "plant")
    Ac, Bc, Cc, Dc = _statespace_matrices(controller, "controller")
    n_p, m, p = Ap.shape[0], Bp.shape[1], Cp.shape[0]
    if n_p == 0:
        raise DimensionError("plant has no states")
    if np.any(Dp != 0):
        raise AWInputError("plant D must be zero (the paper's setting, eq. 1): a direct "
                           "feedthrough would make the loop through the saturation algebraic")
    if Bc.shape[1] != p:
        raise DimensionError(f"controller has {Bc.shape[1]} inputs but the plant has {p} outputs "
                             "(the controller acts on e = r − y)")
    if Cc.shape[0] != m:
        raise DimensionError(f"controller has {Cc.shape[0]} outputs but the plant has {m} inputs")
    if stable_plant:
        check_hurwitz(Ap, "plant A (the paper assumes a stable plant, Section II)",
                      UnstablePlantError)
    n_c = Ac.shape[0]
    if n_c == 0:
        raise AWInputError("the controller has no states: the AW gain L of eq. (2) enters the "
                           "controller's state equation, so a static controller has no "
                           "anti-windup to design or analyse")
    A, C = closed_loop_matrices(Ap, Bp, Cp, Ac, Bc, Cc, Dc)
    check_hurwitz(A, "the unsaturated closed loop (the controller must stabilise the plant)",
                  UnstablePlantError)
    Bw = -np.vstack([Bp, np.zeros((n_c, m))])
    BL = -np.vstack([np.zeros((n_p, n_c)), np.eye(n_c)])
    Cp_c = np.hstack([np.zeros((n_c, n_p)), np.eye(n_c)])
    if sector is None:
        K = np.eye(m)
    else:
        K = as_matrix(sector, "sector matrix K", (m, m))
        if np.any(K != np.diag(np.diag(K))) or np.any(np.diag(K) <= 0) or np.any(np.diag(K) > 1):
            raise AWInputError("sector matrix K must be diagonal with entries in (0, 1]: the "
                               "dead-zone of a saturation lies in the sector [0, 1]")
    sat = None if saturation is None else Saturation.from_limits(saturation[0], saturation[1], m)
    return AWLoop(Ap=Ap, Bp=Bp, Cp=Cp, Ac=Ac, Bc=Bc, Cc=Cc, Dc=Dc, A=A, C=C, Bw=Bw, BL=BL,
                  Cp_c=Cp_c, sector=K, saturation=sat)


def mismatch_system(loop: AWLoop, L: ArrayLike | None, Qc: ArrayLike | None = None,
                    Rc: ArrayLike | None = None, *, L_tilde: ArrayLike | None = None,
                    deficit: bool = False) -> control.StateSpace:
    """``T_{zp,w1}(s) = Qc Cp_c (sI − A)⁻¹ B2 Rc`` of eq. (13) as a state-space system, with
    ``B2 = −[Bp (I + L̃); L]`` (``AWLoop.lure``; ``Bw + BL L`` without L̃).

    It maps the dead-zone output w1 to the weighted controller-state mismatch z_p of eq. (12).
    ``deficit=True`` drives it by the saturation deficit ``d = ū − up = (I + L̃) w`` instead:
    ``T (I + L̃)⁻¹``, eq. (13)'s system of the gain ``L (I + L̃)⁻¹`` (book appendix,
    :ref:`app-ft-invariance`), which compares loops with and without L̃ on one scale.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like or None
        The AW gain, n_c × m (``None``: no AW).
    Qc : array_like, optional
        Output weight of eq. (13), n_c × n_c (``None``: identity; a vector: its diagonal).
    Rc : array_like, optional
        Input weight of eq. (13), m × m (as Qc).
    L_tilde : array_like, optional
        The feedthrough, m × m (``None``: none).
    deficit : bool, optional
        Driven by the deficit d instead of w (default ``False``; the same without L̃).

    Returns
    -------
    control.StateSpace
        n states, m inputs, n_c outputs, zero feedthrough, in the coordinates of
        ``loop``.

    Raises
    ------
    AWInputError
        L, L̃ or a weight is malformed (see ``AWLoop.gain``, ``aw.core.linalg.weight_matrix``).

    Examples
    --------
    >>> loop = assemble_loop(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
    ...                      ([[0.0]], [[1.0]], [[2.0]], [[1.0]]))
    >>> mismatch_system(loop, None).ninputs, mismatch_system(loop, None).noutputs
    (1, 1)
    """
    Qc_m, Rc_m = loop.weights(Qc, Rc)
    B = loop.lure(L, L_tilde).B2
    if deficit and L_tilde is not None:
        B = B @ np.linalg.inv(np.eye(loop.m) + feedthrough_gain(L_tilde, loop.m))
    return control.ss(loop.A, B @ Rc_m, Qc_m @ loop.Cp_c,
                      np.zeros((loop.n_controller, loop.m)))


def solve_on(loop: AWLoop, prob: Any, options: Any = None) -> Any:
    """``prob.solve(options)`` for an ``aw.core.lmi.LMIProblem`` on this loop (its ``Solution``);
    numerical trouble, or a status "infeasible"
    (not a proof, ``InfeasibleStatusError``), on a stiff loop says so
    (``aw.core.loop.stiffness_note``). The error keeps its attributes (``aw.errors.reworded``:
    an ``InfeasibleStatusError`` its lazy certificate, with the note as its ``note``).

    Parameters
    ----------
    loop : AWLoop
        The loop the problem is stated on; only its A is read (for the stiffness note).
    prob : aw.core.lmi.LMIProblem
        The problem to solve.
    options : aw.core.lmi.SolverOptions, optional
        Solver settings (``None``: the defaults).

    Returns
    -------
    aw.core.lmi.problem.Solution
        The variables' values and the verified certificate.

    Raises
    ------
    InfeasibleStatusError
        The solver reported the problem infeasible (not a proof).
    NumericalTroubleError
        The solver failed or the re-check did not pass; on a stiff loop the message of
        either error ends with the stiffness note.
    """
    try:
        return prob.solve(options)
    except (NumericalTroubleError, InfeasibleStatusError) as exc:
        note = stiffness_note(loop.A)
        if not note:
            raise
        new = reworded(exc, f"{exc}; {note}")
        if isinstance(new, InfeasibleStatusError):
            new.note = note
        raise new from None
