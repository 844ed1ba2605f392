"""The Lur'e systems the study analyses with ``aw.iqc``.

* ``uncertainty_channel``: the AW loop of eq. (16) with the input ``f = w1`` and the output
  ``z = z1`` of the uncertainty channel and the dead-zone as φ; the L2 gain ``μ`` of f → z
  certified by a multiplier gives, by the small-gain theorem, stability for every
  ``‖Δ̃_act‖∞ < 1/μ`` (Table I's γ under that multiplier; book appendix,
  :ref:`app-iqc-table1`).
* ``kothare_morari``: the public IQC toolbox's example (``tests/example_automatica.m`` of
  iqc-toolbox, after Kothare's thesis): the ill-conditioned 2 × 2 plant
  ``G = 10/(100s+1) [[4, −5], [−3, 4]]`` under an internal-model controller with the filters
  ``Q1``, ``Q2`` and the model ``G̃``, ``z = G (w + f)``, ``e = z − G̃ w``, ``v = −Q1 e − Q2 w``,
  ``w = φ(v)`` odd, repeated, slope in [0, 1]; the gain measured is f → w.
"""

from __future__ import annotations

from dataclasses import replace

import control
import numpy as np

from aw.core.compensator import Compensator, deviation_loop
from aw.core.loop import AWLoop
from aw.core.lure import LureLoop
from aw.errors import AWInputError
from aw.iqc.lure import lure_system

__all__ = ["kothare_morari", "mismatch_channel", "uncertainty_channel"]


def uncertainty_channel(loop: AWLoop, L: np.ndarray) -> LureLoop:
    """The Lur'e system ``[w2; w1] → [v; z1]`` of the AW loop (16) with gain L (balanced
    realisation): φ the dead-zone, sector and slope [0, 1], odd when every saturation is
    symmetric, not repeated (one limit pair per channel).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (16) (with the uncertainty channel w1 → z1).
    L : numpy.ndarray
        (n_c, m) AW gain, validated by ``loop.gain``.

    Returns
    -------
    LureLoop
        n_w = m, inputs ``[w2; w1]`` (f = w1), outputs ``[v; z1]``, sector and slope 1.

    Raises
    ------
    AWInputError
        The loop's sector matrix is not I (a regional sector K_κ < I is not a slope
        bound), or ``L`` has the wrong shape.
    """
    lp = loop.balanced.loop.lure(loop.gain(L))
    if not np.allclose(lp.sector, np.eye(lp.m)):
        raise AWInputError("the IQC analysis of the AW loop needs the global sector [0, I]")
    sat = loop.saturation
    odd = bool(sat is not None and np.allclose(sat.lower, -sat.upper))
    return replace(lp, slope=1.0, odd=odd, repeated=False)


def _mimo(entries: list[list[control.TransferFunction]]) -> control.StateSpace:
    num = [[np.atleast_1d(np.squeeze(e.num[0][0])).tolist() for e in row] for row in entries]
    den = [[np.atleast_1d(np.squeeze(e.den[0][0])).tolist() for e in row] for row in entries]
    return control.ss(control.tf(num, den))


def kothare_morari() -> LureLoop:
    """The Kothare–Morari loop of the module docstring from its published transfer
    functions: inputs ``[w; f]`` (2 + 2), outputs ``[v; w]`` (the gain f → w), a minimal
    realisation (8 states).

    Returns
    -------
    LureLoop
        n_w = 2, sector and slope 1, ``odd=True``, ``repeated=True``.
    """
    s = control.tf([1, 0], [1])
    g = 10 / (100 * s + 1)
    d = 1 / (0.1 * s + 1)
    h = 1 / (100 * s + 1)
    q1 = 2.5 * (s + 1) / ((20 * s + 1) * (0.1 * s + 1))
    G = _mimo([[4 * g, -5 * g], [-3 * g, 4 * g]])
    Gt = _mimo([[4 * g, -5 * g * d], [-3 * g * d, 4 * g]])
    Q1 = _mimo([[q1 * (1.6 * s + 1), q1 * 2 * s], [q1 * 1.2 * s, q1 * (1.6 * s + 1)]])
    Q2 = _mimo([[99 * h, -125 * (s + 1) * d * h], [-75 * (s + 1) * d * h, 99 * h]])
    eye, zero = np.eye(2), np.zeros((2, 2))
    Sw = control.ss([], [], [], np.hstack([eye, zero]))
    Sf = control.ss([], [], [], np.hstack([zero, eye]))
    v = control.minreal(-Q1 * (G * (Sw + Sf) - Gt * Sw) - Q2 * Sw, verbose=False)
    n = v.nstates
    C = np.vstack([np.asarray(v.C), np.zeros((2, n))])
    D = np.vstack([np.asarray(v.D), np.hstack([eye, zero])])
    return lure_system(np.asarray(v.A), np.asarray(v.B), C, D, 2, sector=1.0, slope=1.0,
                       odd=True, repeated=True)


def mismatch_channel(loop: AWLoop, L: np.ndarray, Qc: np.ndarray | None = None) -> LureLoop:
    """The Lur'e system of the controller-state mismatch of eqs. (12)–(13)
    (``aw.core.compensator.deviation_loop`` of the static gain with the weight ``Qc``, in the
    loop's balanced coordinates): with ``ξ̄`` the difference between the saturated and the
    unsaturated loop's states and
    ``f = û_c`` the unsaturated controller output (what the reference or a disturbance
    produces without saturation)::

        dξ̄/dt = A ξ̄ + B(L) w,   v = C ξ̄ + f,   w = dz(v),   z = Qc Cp_c ξ̄,

    so the L2 gain f → z bounds the weighted mismatch ``z_p`` of (12) by the size of the
    unsaturated control signal, through the saturation (book appendix,
    :ref:`app-iqc-l2design`). ``Qc`` defaults to I.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L : numpy.ndarray
        (n_c, m) AW gain, validated by the loop's ``gain``.
    Qc : numpy.ndarray or None, default None
        Weight of the controller states, (k, n_c) (``None``: I); used as given, not checked.

    Returns
    -------
    LureLoop
        n_w = m, inputs ``[w; f]`` (f = û_c, m channels), outputs ``[v; z]`` (z = Qc Cp_c ξ̄),
        sector and slope 1, odd when every saturation is symmetric, not repeated.

    Raises
    ------
    AWInputError
        ``L`` has the wrong shape.
    """
    Qm = np.eye(loop.n_controller) if Qc is None else np.asarray(Qc, dtype=float)
    # in the loop's balanced coordinates ξ̄ = −δ = T x̃ (those of ``AWLoop.balanced``, which
    # the L-step of ``zf_alternation`` shares)
    dev = deviation_loop(loop, Compensator.static(loop.gain(L)), Qm)
    return dev.transform(-loop.balanced.T)
