"""The loop closed through the UIO (Fig. 5 with Fig. 4) as a Lur'e loop, and what the
conditions certify for it with the robust AW gain L of eq. (22) fixed.

Derivation (book appendix, :ref:`app-uio`). Signals as in eqs. (16)–(17), r = 0:
``z1 = uc``, ``w1 = Δ̃ uc``, ``w2 = dz(uc + w1)``, plant input ``up = uc + w1 − w2``; the AW
term of the controller (2) uses the estimate û_p = C_up x̂ in place of up. With the state
``x = [xp; xc; x̂]`` (x̂ of dimension n_p + m)::

    ẋp = Ap xp + Bp (uc + w1 − w2)
    ẋc = Ac xc + Bc (−Cp xp) + L (C_up x̂ − uc)                 (2) with û_p of (26)
    x̂' = A_ext x̂ + L_uio (Cp xp − C_ext x̂)                   (26), y = Cp xp
    uc = Cc xc − Dc Cp xp

so ``ẋ = A x + B1 w1 + B2 w2``, ``z1 = C x`` with::

    A = [[Ap − Bp Dc Cp,      Bp Cc,     0                  ],
         [−Bc Cp + L Dc Cp,   Ac − L Cc, L C_up             ],
         [L_uio Cp,           0,         A_ext − L_uio C_ext]]
    B1 = [Bp; 0; 0],   B2 = [−Bp; 0; 0],   C = [−Dc Cp, Cc, 0].

The multiplier (20) applies unchanged, since w1 and w2 are the same signals of z1, so the
conditions of ``aw.core.lmi.conditions`` and the twins of ``aw.core.frequency`` take this loop
as they
take ``AWLoop.lure(L)``. The LMIs are solved in balanced coordinates: square-root balancing
of ``(A, [B2, E], [C; Eᵀ])`` with ``E = [0; I]`` selecting the controller and observer states.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from aw.core.analysis import Margin, lure_allowable_uncertainty, lure_circle_certificate
from aw.core.linalg import check_hurwitz
from aw.core.lmi import Certificate, SolverOptions
from aw.core.loop import AWLoop, LureLoop, closed_loop_matrices
from aw.core.uio.observer import UIO
from aw.errors import AWInputError, UnstablePlantError

__all__ = ["balanced_extended_loop", "extended_loop", "extended_loop_margin",
           "extended_loop_stable_nominal"]


def extended_loop(loop: AWLoop, L: ArrayLike, uio: UIO) -> LureLoop:
    """The Lur'e loop of Fig. 5 (module docstring), state ``[xp; xc; x̂]``.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like
        The robust AW gain (n_c × m), fed the estimate û_p instead of up.
    uio : UIO
        The observer (26), designed for this plant (``design_uio``).

    Returns
    -------
    LureLoop
        The extended loop, of order n_p + n_c + (n_p + m) (``states``: plant, controller,
        observer), with ``D21 = I``, ``D22 = 0`` and ``Cz`` selecting the controller states.

    Raises
    ------
    AWInputError
        The UIO was designed for a plant of other sizes, or ``L`` is not a finite n_c × m
        matrix.
    UnstablePlantError
        (an ``AWInputError``) The unsaturated extended loop is unstable.
    """
    Lv = loop.gain(L)
    n_p, n_c, m, p = loop.n_plant, loop.n_controller, loop.m, loop.p
    if (uio.n_plant, uio.m, uio.p) != (n_p, m, p):
        raise AWInputError(
            f"the UIO is for a plant with {uio.n_plant} states, {uio.m} inputs and {uio.p} "
            f"outputs; the loop's plant has {n_p}, {m} and {p}")
    n_e = uio.n
    A0, C0 = closed_loop_matrices(loop.Ap, loop.Bp, loop.Cp, loop.Ac, loop.Bc, loop.Cc,
                                  loop.Dc)
    # the AW term L (û_p − uc) with uc = C0 x: −L C0 on [xp; xc], L C_up on x̂
    A = np.block([
        [A0 - np.vstack([np.zeros((n_p, m)), Lv]) @ C0,
         np.vstack([np.zeros((n_p, n_e)), Lv @ uio.C_up])],
        [np.hstack([uio.L_uio @ loop.Cp, np.zeros((n_e, n_c))]), uio.A_obs],
    ])
    check_hurwitz(A, "the unsaturated extended loop (plant, controller, AW gain L with û_p, "
                  "UIO)", UnstablePlantError)
    B1 = np.vstack([loop.Bp, np.zeros((n_c + n_e, m))])
    C = np.hstack([C0, np.zeros((m, n_e))])
    Cz = np.hstack([np.zeros((n_c, n_p)), np.eye(n_c), np.zeros((n_c, n_e))])
    return LureLoop(A=A, B1=B1, B2=-B1, C1=C, C2=C, D21=np.eye(m), D22=np.zeros((m, m)),
                    sector=loop.sector, Cz=Cz,
                    states=(("plant", n_p), ("controller", n_c), ("observer", n_e)))


def balanced_extended_loop(lp: LureLoop) -> tuple[LureLoop, np.ndarray, str]:
    """``lp`` in the balanced coordinates the LMIs see: ``(loop, T, method)`` (the default
    of ``LureLoop.balanced``: controller and observer states selected).

    Parameters
    ----------
    lp : LureLoop
        The extended loop (``extended_loop``).

    Returns
    -------
    tuple of (LureLoop, numpy.ndarray, str)
        The loop in the coordinates ``x = T x̃``, the transformation T and the name of the
        balancing method used.
    """
    return lp.balanced()


def extended_loop_margin(loop: AWLoop, L: ArrayLike, uio: UIO, *,
                         options: SolverOptions | None = None) -> Margin:
    """Largest γ certified by (21) with multiplier (20) for the loop with the UIO (Fig. 5).

    Stability is then certified for every ``Δ_act = I + Δ̃`` with ‖Δ̃‖∞ < γ together with
    the saturation, when the AW term uses the estimate û_p. Returns value 0 with no
    certificate when no γ > 0 is certified (the note says why). The frequency-domain twin
    is ``aw.core.frequency.allowable_uncertainty_frequency(extended_loop(loop, L, uio))``.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like
        The robust AW gain (n_c × m), fixed.
    uio : UIO
        The observer (26), designed for this plant.
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).

    Returns
    -------
    Margin
        γ and its certificate, the note naming the balanced coordinates and cond(T); value
        0 and certificate ``None`` when nothing is certified.

    Raises
    ------
    AWInputError
        As for ``extended_loop``: sizes that do not fit, a malformed L, or an unstable
        unsaturated extended loop (``UnstablePlantError``).
    """
    work, T, method = balanced_extended_loop(extended_loop(loop, L, uio))
    margin = lure_allowable_uncertainty(
        work, name="robust stability (21) of the loop with the UIO (Fig. 5), L fixed",
        check_name="robust LMI (21)/(22) of the extended loop, L and L_uio fixed",
        options=options)
    if margin.certificate is None:
        return margin
    return replace(margin, note=f"coordinates: {method}, cond(T) = {np.linalg.cond(T):.3g}")


def extended_loop_stable_nominal(loop: AWLoop, L: ArrayLike, uio: UIO, *,
                                 options: SolverOptions | None = None) -> Certificate | None:
    """Circle criterion (11) for the loop with the UIO and the saturation, without actuator
    uncertainty (w1 = 0): the numpy-verified certificate, or ``None`` when none was found
    (then global stability of the saturated loop with the UIO is not certified by (11)). The
    frequency-domain twin is ``aw.core.frequency.sector_margin_frequency(extended_loop(...))``
    (certified iff κ* > 1).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : array_like
        The AW gain (n_c × m), fixed.
    uio : UIO
        The observer (26), designed for this plant.
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults); the strictness is escalated when the
        re-check fails.

    Returns
    -------
    Certificate or None
        The numpy re-check of the circle LMI (X ≻ 0 imposed), or ``None``.

    Raises
    ------
    AWInputError
        As for ``extended_loop``: sizes that do not fit, a malformed L, or an unstable
        unsaturated extended loop (``UnstablePlantError``).
    """
    work, _, _ = balanced_extended_loop(extended_loop(loop, L, uio))
    return lure_circle_certificate(
        work, name="circle criterion (11) of the loop with the UIO (Fig. 5), L fixed",
        impose_x=True, escalate=True, options=options)
