"""The linear anti-windup compensator of any order, and the deviation loop it leaves.

The interface (book appendix, :ref:`app-dynamic-aw`): the compensator is driven by the
dead-zone of the signal entering the saturation, ``q = u − sat(u)``, and its outputs enter
the controller's state equation and its output::

    ẋ_aw = A_aw x_aw + B_aw q,     [v1; v2] = C_aw x_aw + D_aw q
    ẋc = Ac xc + Bc e + v1,        u = Cc xc + Dc e + v2,      e = r − y

* order 0, ``D_aw = [−L; 0]``: the paper's static observer gain, ``ẋc = … + L (u_p − u)``;
* the full-order (model-recovery, Weston–Postlethwaite) form ``full_order(loop, F)``: the
  compensator is a copy of the plant driven by ``q`` and stabilised by a state feedback F,
  ``ẋ_aw = (Ap + Bp F) x_aw + Bp q``, ``y_d = Cp x_aw``, ``u_d = −F x_aw``; the controller
  sees ``y + y_d`` and adds ``u_d`` to its output: ``v1 = −Bc Cp x_aw``,
  ``v2 = −(Dc Cp + F) x_aw``, ``D_aw = 0``. Then ``x_aw`` is exactly the plant's deviation
  from the unconstrained run and the controller runs as if unconstrained (its state equals
  the unconstrained controller's): the deviation ``y_unc − y = y_d``.

``deviation_loop`` is the loop whose L2 gain measures a compensator: the deviation of the
saturated loop from the unconstrained one, driven by the unconstrained controller output
``u_lin`` through the dead-zone (the performance measure of the modern anti-windup
literature). It is a ``LureLoop`` (``aw.iqc.lure.lure_system`` form), so the IQC analysis of
``aw.iqc`` bounds its gain with any multiplier class.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike

from aw.core.linalg import check_hurwitz
from aw.core.loop import AWLoop, assemble_loop, closed_loop_matrices
from aw.core.lure import LureLoop
from aw.errors import AWInputError, DimensionError, NonFiniteError

__all__ = ["Compensator", "augmented_controller", "augmented_loop", "deviation_loop",
           "from_augmented_gain", "full_order", "plant_gain", "reduced_model"]


def _matrix(name: str, value: ArrayLike, shape: tuple[int, int]) -> np.ndarray:
    M = np.asarray(value, dtype=float)
    if M.size == 0:
        M = M.reshape(shape)
    if M.ndim != 2 or M.shape != shape:
        raise DimensionError(f"compensator {name} must be {shape[0]} × {shape[1]}, got "
                             f"{M.shape}")
    if not np.all(np.isfinite(M)):
        raise NonFiniteError(f"compensator {name} has a non-finite entry")
    return M


@dataclass(frozen=True, eq=False)
class Compensator:
    """A linear AW compensator (module docstring): ``(A, B, C, D)`` with input ``q`` (m),
    outputs ``[v1 (n_c); v2 (m)]``.

    Attributes
    ----------
    A : numpy.ndarray
        (n_aw, n_aw), Hurwitz (or empty: order 0).
    B : numpy.ndarray
        (n_aw, m).
    C : numpy.ndarray
        (n_c + m, n_aw).
    D : numpy.ndarray
        (n_c + m, m); its v2 rows must be zero (no algebraic loop through the saturation;
        the direct feedthrough L̃ of ``aw.core.loop.AWLoop.lure`` is that case).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @property
    def order(self) -> int:
        """The number of compensator states n_aw (0: a static gain).

        Returns
        -------
        int
        """
        return self.A.shape[0]

    @classmethod
    def static(cls, L: ArrayLike) -> Compensator:
        """The order-0 compensator of the observer gain L (n_c × m): ``D = [−L; 0]``.

        Parameters
        ----------
        L : array_like
            (n_c, m) AW gain of eq. (2).

        Returns
        -------
        Compensator

        Examples
        --------
        >>> Compensator.static([[0.5]]).D.tolist()
        [[-0.5], [0.0]]
        """
        Lm = np.atleast_2d(np.asarray(L, dtype=float))
        nc, m = Lm.shape
        return cls(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((nc + m, 0)),
                   np.vstack([-Lm, np.zeros((m, m))]))

    def checked(self, loop: AWLoop) -> Compensator:
        """This compensator validated for ``loop``: sizes, finite entries, A Hurwitz, no
        direct term into the controller output.

        Parameters
        ----------
        loop : AWLoop
            The loop of eq. (9) it is for.

        Returns
        -------
        Compensator
            The same compensator with float matrices.

        Raises
        ------
        AWInputError
            (``DimensionError``, ``NonFiniteError``) naming the matrix; A not Hurwitz; a
            nonzero v2 row of D.
        """
        A = np.asarray(self.A, dtype=float)
        k = A.shape[0] if A.ndim == 2 else -1
        nc, m = loop.n_controller, loop.m
        A = _matrix("A", A, (k, k))
        B = _matrix("B", self.B, (k, m))
        C = _matrix("C", self.C, (nc + m, k))
        D = _matrix("D", self.D, (nc + m, m))
        if k:
            check_hurwitz(A, "compensator A")
        if np.any(D[nc:] != 0.0):
            raise AWInputError("compensator D: its rows into the controller output (v2) must "
                               "be zero (an algebraic loop through the saturation)")
        return Compensator(A, B, C, D)

    def as_dict(self) -> dict[str, Any]:
        """The ``"compensator"`` object of DESIGN.json.

        Returns
        -------
        dict
            ``A``, ``B``, ``C``, ``D`` as nested lists and ``order``.
        """
        return {"A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(),
                "D": self.D.tolist(), "order": self.order}

    @classmethod
    def from_dict(cls, data: Any, loop: AWLoop, where: str = "DESIGN.json") -> Compensator:
        """The compensator of a DESIGN.json ``"compensator"`` object, checked for ``loop``.

        Parameters
        ----------
        data : Any
            The parsed object.
        loop : AWLoop
            The loop it is for.
        where : str
            The file, for the messages.

        Returns
        -------
        Compensator

        Raises
        ------
        AWInputError
            Not an object with ``A``, ``B``, ``C``, ``D``, or ``checked`` fails.
        """
        if not isinstance(data, dict) or not {"A", "B", "C", "D"} <= set(data):
            raise AWInputError(f"{where}: \"compensator\" must be an object with A, B, C, D")
        try:
            mats = [np.asarray(data[k], dtype=float) for k in "ABCD"]
        except (TypeError, ValueError) as exc:
            raise AWInputError(f"{where}: compensator matrices must be numbers ({exc})") from None
        return cls(*mats).checked(loop)


def augmented_controller(loop: AWLoop, comp: Compensator) -> tuple[control.StateSpace,
                                                                    np.ndarray]:
    """The controller with the compensator's states appended, and the static gain that
    closes the compensator's input: a dynamic compensator is a static AW gain on this
    controller, so every simulation and analysis of a static gain takes it.

    With ``x̂ = [x_c; x_aw]`` and ``q = u − u_p``::

        dx̂/dt = [[Ac, C_v1], [0, A_aw]] x̂ + [Bc; 0] e + L̂ (u_p − u),   L̂ = −[D_v1; B_aw]
        u = [Cc, C_v2] x̂ + Dc e

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    comp : Compensator
        The compensator (checked for the loop).

    Returns
    -------
    (controller, L) : tuple of (control.StateSpace, numpy.ndarray)
        The (n_c + n_aw)-state controller and the (n_c + n_aw, m) gain L̂.
    """
    comp = comp.checked(loop)
    nc, k = loop.n_controller, comp.order
    Cv1, Cv2, Dv1 = comp.C[:nc], comp.C[nc:], comp.D[:nc]
    A = np.block([[loop.Ac, Cv1], [np.zeros((k, nc)), comp.A]])
    B = np.vstack([loop.Bc, np.zeros((k, loop.p))])
    C = np.hstack([loop.Cc, Cv2])
    return control.ss(A, B, C, loop.Dc), -np.vstack([Dv1, comp.B])


def from_augmented_gain(loop: AWLoop, dynamics: Compensator, L_hat: ArrayLike) -> Compensator:
    """The compensator whose augmented gain (``augmented_controller``) is ``L_hat``: the
    inverse of ``L̂ = −[D_v1; B_aw]`` for the given dynamics (their ``A`` and ``C`` kept, the
    v2 rows of ``D`` zero), so a static design on ``augmented_loop`` returns a compensator.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    dynamics : Compensator
        The compensator whose ``A`` and ``C`` are kept.
    L_hat : array_like
        (n_c + n_aw, m) the static gain on the augmented controller.

    Returns
    -------
    Compensator
        ``A``, ``C`` of ``dynamics``, ``B = −L̂[n_c:]``, ``D = [−L̂[:n_c]; 0]``.
    """
    nc, m = loop.n_controller, loop.m
    L_hat = _matrix("L_hat", L_hat, (nc + dynamics.order, m))
    D = np.vstack([-L_hat[:nc], np.zeros((m, m))])
    return Compensator(dynamics.A, -L_hat[nc:], dynamics.C, D).checked(loop)


def augmented_loop(loop: AWLoop, comp: Compensator) -> tuple[AWLoop, np.ndarray]:
    """The loop of eq. (9) on the augmented controller of ``augmented_controller``, and its
    static gain: every analysis of a static gain (the circle criterion, Table I's γ, the
    known actuator) then applies to the compensator.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9), with its saturation and sector.
    comp : Compensator
        The compensator.

    Returns
    -------
    (loop, L) : tuple of (AWLoop, numpy.ndarray)
        The loop with n_c + n_aw controller states and the gain L̂ (for order 0, ``loop``'s
        own controller and ``L``).

    Raises
    ------
    AWInputError
        As ``assemble_loop`` (the augmented closed loop is the original one and the
        compensator's A, block triangular, so it is Hurwitz when both are).
    """
    controller, L = augmented_controller(loop, comp)
    if comp.order == 0:
        return loop, L
    sat = loop.saturation
    aug = assemble_loop(loop.plant, controller, sector=loop.sector,
                        saturation=None if sat is None else (sat.lower, sat.upper))
    return aug, L


def plant_gain(loop: AWLoop) -> float:
    """‖G‖∞ of the loop's plant ``Cp (sI − Ap)⁻¹ Bp`` (SLICOT's AB13DD through
    ``control.linfnorm``): the floor of every compensator's L2 gain u_lin → y_unc − y in the
    global sector (book appendix, :ref:`app-dynamic-floor`), and the unit in which the
    syntheses state that gain.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9), a stable plant.

    Returns
    -------
    float
        The H∞ norm (> 0).
    """
    G = control.ss(loop.Ap, loop.Bp, loop.Cp, np.zeros((loop.p, loop.m)))
    return float(control.linfnorm(G)[0])


def full_order(loop: AWLoop, F: ArrayLike) -> Compensator:
    """The full-order (model-recovery) compensator of the module docstring for the state
    feedback F (m × n_p), ``Ap + Bp F`` Hurwitz.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    F : array_like
        (m, n_p) state feedback of the compensator's plant copy.

    Returns
    -------
    Compensator
        Order n_p, ``D = 0``.

    Raises
    ------
    AWInputError
        F of the wrong shape, or ``Ap + Bp F`` not Hurwitz.
    """
    F = _matrix("F", F, (loop.m, loop.n_plant))
    A = loop.Ap + loop.Bp @ F
    C = np.vstack([-loop.Bc @ loop.Cp, -(loop.Dc @ loop.Cp + F)])
    comp = Compensator(A, loop.Bp.copy(), C, np.zeros((loop.n_controller + loop.m, loop.m)))
    return comp.checked(loop)


def reduced_model(loop: AWLoop, order: int) -> Compensator:
    """Model-recovery dynamics of a given order, wired like the full-order compensator with
    F = 0 — the controller sees ``y + y_d`` with ``y_d`` the model's output, ``B`` the
    model's input matrix, ``D = 0``:

    * ``1 ≤ order < n_p``: the plant's balanced truncation to ``order`` states
      (``control.balred``, ``method="truncate"``: strictly proper — the
      singular-perturbation approximation, which keeps the DC gain, adds a direct
      feedthrough that this wiring cannot take without an algebraic loop);
    * ``order = n_p``: the plant's own copy, ``full_order(loop, 0)``;
    * ``n_p < order ≤ n_p + n_c``: the plant's copy and, beside it, the balanced truncation
      to ``order − n_p`` states of the unconstrained closed loop of eq. (9) seen from the
      plant input to the plant output (``Cp (sI − A)⁻¹ [Bp; 0]``), the loop's response to
      the saturation's mismatch with the controller acting on it. The copy alone recovers
      at the pace of the plant's open-loop modes; these states carry the closed loop's
      modes, so the designed input matrices can also shape the response the controller
      itself produces (book appendix, :ref:`app-dynamic-reduced`). They are Hurwitz (the
      closed loop is), whereas a copy of the controller, with its integrators, is not.
      With their input matrix zero they stay at rest: every design on these dynamics
      contains the plant copy's.

    The reduced-order designs keep ``A`` and ``C`` and design ``B`` and the v1 rows of
    ``D`` (``aw.iqc.dynamic.reduced_order_design``).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9), a stable plant.
    order : int
        1 ≤ order ≤ n_p + n_c.

    Returns
    -------
    Compensator
        Of the given order.

    Raises
    ------
    AWInputError
        ``order`` not an integer in [1, n_p + n_c] (or the closed loop's map has fewer
        states to keep); the plant is not Hurwitz.
    """
    n_p, nc = loop.n_plant, loop.n_controller
    if isinstance(order, bool) or not isinstance(order, int | np.integer) \
            or not 1 <= order <= n_p + nc:
        raise AWInputError(f"the compensator's order must be an integer from 1 to the plant's "
                           f"order plus the controller's, {n_p} + {nc} = {n_p + nc} (or "
                           f"'full', {n_p}), got {order!r}")
    check_hurwitz(loop.Ap, "plant A")
    copy = full_order(loop, np.zeros((loop.m, n_p)))
    if order == n_p:
        return copy
    if order < n_p:
        G = control.ss(loop.Ap, loop.Bp, loop.Cp, np.zeros((loop.p, loop.m)))
    else:  # the closed loop of eq. (9), plant input → plant output
        A_cl, _ = closed_loop_matrices(loop.Ap, loop.Bp, loop.Cp, loop.Ac, loop.Bc, loop.Cc,
                                       loop.Dc)
        G = control.ss(A_cl, np.vstack([loop.Bp, np.zeros((nc, loop.m))]),
                       np.hstack([loop.Cp, np.zeros((loop.p, nc))]),
                       np.zeros((loop.p, loop.m)))
    k = int(order) if order < n_p else int(order) - n_p
    red = control.balred(G, k, method="truncate")
    Ar, Br, Cr = (np.asarray(M, dtype=float) for M in (red.A, red.B, red.C))
    if Ar.shape[0] != k:
        raise AWInputError(f"the compensator's order {order}: the closed loop's map from the "
                           f"plant input to its output has fewer than {k} states to keep")
    if order < n_p:
        C = np.vstack([-loop.Bc @ Cr, -loop.Dc @ Cr])
        return Compensator(Ar, Br, C, np.zeros((nc + loop.m, loop.m))).checked(loop)
    A = np.block([[copy.A, np.zeros((n_p, k))], [np.zeros((k, n_p)), Ar]])
    C = np.hstack([copy.C, np.vstack([-loop.Bc @ Cr, -loop.Dc @ Cr])])
    return Compensator(A, np.vstack([copy.B, Br]), C,
                       np.zeros((nc + loop.m, loop.m))).checked(loop)


def deviation_loop(loop: AWLoop, comp: Compensator, Qc: ArrayLike | None = None) -> LureLoop:
    """The deviation of the saturated loop with ``comp`` from the unconstrained loop, as a
    Lur'e loop from ``u_lin`` (the unconstrained controller output) to ``y_unc − y`` (or,
    with ``Qc``, to the weighted controller-state mismatch of eqs. 12–13).

    With δ = [x_p,unc − x_p; x_c,unc − x_c] and the compensator state ``x_aw`` (zero in the
    unconstrained run), ``ξ = [δ; x_aw]``::

        δ̇_p = (Ap − Bp Dc Cp) δ_p + Bp Cc δ_c − Bp C_v2 x_aw + Bp q
        δ̇_c = −Bc Cp δ_p + Ac δ_c − C_v1 x_aw − D_v1 q
        ẋ_aw = A_aw x_aw + B_aw q
        u = u_lin + Dc Cp δ_p − Cc δ_c + C_v2 x_aw,    q = dz(u)
        z = Cp δ_p = y_unc − y        (or z = Qc δ_c with Qc)

    ``A`` is block triangular with the closed loop of eq. (9) and ``A_aw`` on its diagonal,
    so it is Hurwitz whenever both are.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9) (its sector and saturation: odd when the limits are symmetric).
    comp : Compensator
        The AW compensator (``Compensator.static(L)`` for an observer gain).
    Qc : array_like or None, default None
        (k, n_c) weight of the controller-state mismatch (used as given): the output is then
        ``Qc δ_c``, the mismatch channel of eqs. (12)–(13) (``aw.iqc.loops.mismatch_channel``);
        ``None``: ``y_unc − y``.

    Returns
    -------
    LureLoop
        Dead-zone channel ``w2 = q`` → ``v = u`` (m); the IQC analysis's performance
        channel (``w1 = u_lin``, m, → ``z1 = y_unc − y``, p); ``states`` names the
        partition; the dead-zone's slopes in [0, 1], odd for symmetric limits.
    """
    comp = comp.checked(loop)
    Bp, Cp = loop.Bp, loop.Cp
    n_p, nc, m, p, k = loop.n_plant, loop.n_controller, loop.m, loop.p, comp.order
    Cv1, Cv2 = comp.C[:nc], comp.C[nc:]
    Dv1 = comp.D[:nc]
    # eq. (9)'s closed loop and its output u_c, by the package's one assembly
    A_cl, C_cl = closed_loop_matrices(loop.Ap, Bp, Cp, loop.Ac, loop.Bc, loop.Cc, loop.Dc)
    A = np.block([[A_cl, np.vstack([-Bp @ Cv2, -Cv1])],
                  [np.zeros((k, n_p + nc)), comp.A]])
    Bq = np.vstack([Bp, -Dv1, comp.B])
    Cu = np.hstack([-C_cl, Cv2])
    if Qc is None:
        Cz = np.hstack([Cp, np.zeros((p, nc + k))])
    else:
        Qm = np.asarray(Qc, dtype=float)
        Cz = np.hstack([np.zeros((Qm.shape[0], n_p)), Qm, np.zeros((Qm.shape[0], k))])
    nz = Cz.shape[0]
    check_hurwitz(A, "the deviation loop's A (the closed loop of eq. 9 and the compensator)")
    sat = loop.saturation
    odd = bool(sat is not None and np.allclose(sat.lower, -sat.upper))
    n = A.shape[0]
    return LureLoop(A=A, B1=np.zeros((n, m)), B2=Bq, C1=Cz, C2=Cu, D21=np.eye(m),
                    D22=np.zeros((m, m)), sector=np.asarray(loop.sector, dtype=float),
                    Cz=np.zeros((0, n)), D11=np.zeros((nz, m)), D12=np.zeros((nz, m)),
                    states=(("plant", n_p), ("controller", nc),
                            ("compensator", k)), slope=1.0, odd=odd)
