"""AW gains with an L2 objective: the sector design (one LMI) and the Zames–Falb design by
alternation.

Both act on the mismatch channel of eqs. (12)–(13) (``aw.iqc.loops.mismatch_channel``): the
L2 gain from the unsaturated controller output ``f = û_c`` to the weighted controller-state
mismatch ``z = Qc Cp_c ξ̄``, with ``B(L) = Bw + BL L`` the only place where L enters.

* ``l2_design`` (sector class, the L2 counterpart of (14)): with ``X = P⁻¹``,
  ``V = T⁻¹`` (diagonal) and ``N = L V``::

      [[A X + X Aᵀ, Bw V + BL N + X Cᵀ K, 0,    X Czᵀ Qcᵀ],
       [    *     ,      −2V          ,   K,     0      ],
       [    *     ,       *         , −γ² I,   0      ],
       [    *     ,       *         ,   *,    −I      ]] ≺ 0

  (K the loop's sector, I by default), jointly linear in (X, V, N, γ²), from the sector IQC
  by the congruence diag(X, V, I, I) and
  a Schur complement; ``L = N V⁻¹``.
* ``zf_alternation``: the multiplier step is ``aw.iqc.iqc_analysis`` with L fixed; the L-step
  keeps the multiplier and the Lyapunov matrix of the last step and minimises γ² over
  (L, γ²) — the KYP LMI (``aw.iqc.analysis``) is linear in L then, since L enters only the
  input matrix. Each step is an ``LMIProblem`` with its own numpy re-check and starts from a
  feasible point (the previous L), so the bound cannot increase; the loop stops when it
  improves by less than ``tol`` (relative). Book appendix, :ref:`app-iqc-l2design`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
from numpy.typing import ArrayLike

from aw.core.compensator import plant_gain
from aw.core.linalg import unit_scale, weight_matrix
from aw.core.lmi.options import SolverOptions
from aw.core.lmi.problem import NUMPY_OPS, LMIProblem
from aw.core.loop import AWLoop
from aw.core.synthesis import Design
from aw.errors import AWInputError, LMIInfeasibleError
from aw.iqc.analysis import IQCResult, iqc_analysis, kyp_maps
from aw.iqc.loops import mismatch_channel
from aw.iqc.multipliers import Multiplier

__all__ = ["Alternation", "AlternationStep", "l2_design", "sector_l2_lmi", "zf_alternation"]


def sector_l2_lmi(ops: SimpleNamespace, AX, BV, XCvK, XCz, V, K: np.ndarray, g):
    """The sector-multiplier L2 LMI of the module docstring from its blocks, stated once for
    every synthesis that uses it (the static gain here, the full-order compensator of
    ``aw.iqc.dynamic``): for ``ẋ = A x + B w``, ``v = Cv x + f``, ``w = dz(v)`` in the sector
    [0, K], ``z = Cz x``, with ``X = P⁻¹`` and ``V = T⁻¹``::

        [[AX + AXᵀ, BV + XCvK, 0,    XCz],
         [   *    ,   −2V    , K,     0 ],
         [   *    ,    *     , −g I,  0 ],
         [   *    ,    *     ,  *,   −I ]] ≺ 0     ⇒  ‖z‖₂ ≤ √g ‖f‖₂.

    Parameters
    ----------
    ops : SimpleNamespace
        The operations of ``LMIProblem`` (cvxpy or numpy).
    AX, BV, XCvK, XCz : matrix or expression
        ``A X`` (n × n), ``B V`` (n × m), ``X Cvᵀ K`` (n × m) and ``X Czᵀ`` (n × n_z), each
        affine in the decision variables (a synthesis changes variables there).
    V : matrix or expression
        The diagonal m × m ``T⁻¹``.
    K : numpy.ndarray
        The sector, m × m diagonal.
    g : scalar or expression
        γ².

    Returns
    -------
    matrix or expression
        The symmetric (n + 2m + n_z) block matrix.
    """
    n, m = np.shape(BV)
    nz = np.shape(XCz)[1]
    off = BV + XCvK
    Zmz = np.zeros((m, nz))
    return ops.bmat([[AX + AX.T, off, np.zeros((n, m)), XCz],
                     [off.T, -2.0 * V, K, Zmz],
                     [np.zeros((m, n)), K, -g * np.eye(m), Zmz],
                     [XCz.T, Zmz.T, Zmz.T, -np.eye(nz)]])


def l2_design(loop: AWLoop, Qc: ArrayLike | None = None, *, output: str = "mismatch",
              least_gain: float | None = None, options: SolverOptions | None = None,
              ) -> Design:
    """The AW gain minimising the sector-certified L2 bound of the mismatch channel (module
    docstring), in the loop's balanced coordinates.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    Qc : array_like or None, default None
        Weight of the controller states, (n_c, n_c) symmetric positive definite (``None``:
        I; a vector: its diagonal). Only with ``output="mismatch"``.
    output : str, default "mismatch"
        ``"mismatch"``: the weighted controller-state mismatch of eqs. (12)–(13);
        ``"deviation"``: ``y_unc − y``, the measure of the dynamic compensators
        (``aw.iqc.dynamic``; ``Cz`` is then the plant output ``[Cp 0]``), so that the best
        static gain and the full-order compensator are compared on one gain.
    least_gain : float or None, default None
        ε > 0: the optimum is often a face (in the global sector every gain that keeps the
        loop near the floor ‖G‖∞ attains it), so a second SDP takes, among the certificates
        whose bound is within the relative ε of the least, the least ``L V Lᵀ``
        (``[[s I, N], [Nᵀ, V]] ⪰ 0`` with ``N = L V``), and the gain is well defined, as
        ``aw.iqc.dynamic.full_order_design`` does for its F; the bound returned is then the
        capped one. ``None``: the gain of the first optimum.
    options : SolverOptions or None, default None
        Solver settings (``None``: the defaults).

    Returns
    -------
    Design
        The gain L (n_c, m), its bound γ (``l2_bound``; ``h2_bound`` ``None``) and a
        verified certificate.

    Raises
    ------
    AWInputError
        ``Qc`` has the wrong shape or is not symmetric positive definite, or is given with
        ``output="deviation"``; an unknown ``output``.
    LMIInfeasibleError
        No static L certifies a finite bound (or the re-check failed).
    """
    if output not in ("mismatch", "deviation"):
        raise AWInputError(f"l2_design: output must be 'mismatch' or 'deviation', got "
                           f"{output!r}")
    if output == "deviation" and Qc is not None:
        raise AWInputError("l2_design: Qc weights the controller-state mismatch; the "
                           "deviation y_unc − y takes none")
    bal = loop.balanced
    work = bal.loop
    n, m, nc = work.n, work.m, work.n_controller
    lp0 = work.lure(np.zeros((nc, m)))
    Bw = np.asarray(lp0.B2)
    Cv = np.asarray(lp0.C2)
    K = np.asarray(loop.sector, dtype=float)  # the dead-zone's sector [0, K]
    if output == "mismatch":
        Qm = weight_matrix(Qc, loop.n_controller, "Qc")
        # the bound is homogeneous of degree one in Qc and L does not depend on its scale:
        # the solver sees the unit-norm weight
        Qn, sq = unit_scale(Qm)
        Cz = Qn @ np.asarray(lp0.Cz)
    else:
        # the output in units of ‖G‖∞, the floor of this gain: the solver's γ is about 1
        Qm, sq = None, plant_gain(loop)
        Cz = np.hstack([loop.Cp, np.zeros((loop.p, nc))]) @ bal.T / sq
    if least_gain is not None and not (isinstance(least_gain, float | int)
                                       and 0 < least_gain < 1):
        raise AWInputError(f"l2_design: least_gain must be a relative tolerance in (0, 1), "
                           f"got {least_gain!r}")
    name = ("L2 AW design, sector multiplier (mismatch channel, eqs. 12-13)"
            if output == "mismatch" else "L2 AW design, sector multiplier (deviation y_unc − y)")

    def problem(g_cap: float | None) -> LMIProblem:
        """The LMI with γ² free (``None``: minimised) or capped, L V Lᵀ ⪯ s I minimised."""
        prob = LMIProblem(name + ("" if g_cap is None else ", least L at the optimum"))
        prob.symmetric("X", n)
        prob.vector("v", m)
        prob.matrix("N", (nc, m))
        prob.scalar("g" if g_cap is None else "s")

        def lmi(val: SimpleNamespace, ops: SimpleNamespace):
            V = ops.diag(val.v)
            BV = Bw @ V + (work.B(val.N) - Bw)  # Bw V + BL N
            return sector_l2_lmi(ops, work.A @ val.X, BV, val.X @ Cv.T @ K, val.X @ Cz.T, V,
                                 K, val.g if g_cap is None else g_cap)

        prob.add("L2 design LMI (sector)" + ("" if g_cap is None else ", bound capped"), lmi)
        prob.add("X > 0", lambda val, ops: val.X, ">0")
        prob.add("V > 0", lambda val, ops: ops.diag(val.v), ">0")
        if g_cap is None:
            prob.minimise(lambda val: val.g)
        else:  # L V Lᵀ ⪯ s I, the Schur complement with N = L V
            prob.add("[[s I, N], [N^T, V]] > 0", lambda val, ops: ops.bmat(
                [[val.s * np.eye(nc), val.N], [val.N.T, ops.diag(val.v)]]), ">0", strict=False)
            prob.minimise(lambda val: val.s)
        return prob

    sol = problem(None).solve(options)
    g = float(sol.values.g)
    if least_gain is not None:
        # the selection among the optimum's face; where the solver does not decide it (the
        # capped set is thin where the optimum sits at the strictness's edge) the optimum's
        # own gain, certified, stands
        g_cap = g * (1.0 + least_gain) ** 2
        try:
            sol, g = problem(g_cap).solve(options), g_cap
        except LMIInfeasibleError:
            pass
    L = sol.values.N @ np.diag(1.0 / sol.values.v)
    method = "L2 (sector)" if output == "mismatch" else "L2 (sector, deviation y_unc − y)"
    return Design(L=L, h2_bound=None, gamma_certified=None, method=method, Qc=Qm,
                  Rc=None, alpha=None, certificate=sol.certificate,
                  l2_bound=float(np.sqrt(g)) * sq)


@dataclass(frozen=True)
class AlternationStep:
    """One round of ``zf_alternation``: the gain, the bound of its L-step and of the
    multiplier step that re-certified it (``analysis``)."""

    L: np.ndarray
    l_step_bound: float | None
    analysis: IQCResult


@dataclass(frozen=True)
class Alternation:
    """The history of ``zf_alternation``: the first step is the starting gain's analysis;
    ``L`` is the last gain and ``bounds`` the certified bound of every step."""

    steps: tuple[AlternationStep, ...] = field(default_factory=tuple)

    @property
    def L(self) -> np.ndarray:
        """The last (best) gain.

        Returns
        -------
        numpy.ndarray
            (n_c, m) AW gain of the last step.
        """
        return self.steps[-1].L

    @property
    def bounds(self) -> list[float]:
        """The certified bounds, one per step.

        Returns
        -------
        list of float
            The multiplier step's γ of every step, the starting gain's first
            (non-increasing).
        """
        return [float(s.analysis.l2_gain) for s in self.steps]


def _l_step(loop: AWLoop, Qc: np.ndarray, mult: Multiplier, prev: IQCResult,
            L0: np.ndarray, options: SolverOptions | None) -> tuple[np.ndarray, float]:
    """Minimise γ² over (L, γ²) with the multiplier and P of ``prev`` fixed (its balanced
    coordinates kept: the state transformation is the one of L0's system)."""
    work = loop.balanced.loop
    sys0 = mismatch_channel(loop, L0, Qc)
    maps = kyp_maps(sys0, mult, True)
    T = maps.T
    Ti = np.linalg.inv(T)
    vals = prev.values
    F_iqc = mult.quadratic_form(vals, NUMPY_OPS, maps)
    Qz = maps.Lz.T @ maps.Lz
    Ef = maps.Lf.T @ maps.Lf
    nx, nu = maps.nx, maps.nu
    n, m, nc = work.n, work.m, work.n_controller
    B0 = np.asarray(work.B(L0))
    prob = LMIProblem(f"L-step of the Zames–Falb AW design (poles {list(mult.poles)})")
    prob.matrix("L", (nc, m))
    prob.scalar("g")

    def kyp(v: SimpleNamespace, ops: SimpleNamespace):
        dB = work.B(v.L) - B0  # BL (L − L0): L enters only the input matrix
        pad = ops.bmat([[dB, np.zeros((n, nu - m))],
                        [np.zeros((nx - n, m)), np.zeros((nx - n, nu - m))]])
        Ba = maps.Ba + Ti @ pad
        PA = vals.P @ maps.Aa
        PB = vals.P @ Ba
        return (ops.bmat([[PA.T + PA, PB], [PB.T, np.zeros((nu, nu))]]) + F_iqc + Qz
                - v.g * Ef)

    prob.add("KYP LMI, multiplier and P fixed", kyp)
    prob.minimise(lambda v: v.g)
    sol = prob.solve(options)
    return sol.values.L, float(np.sqrt(sol.values.g))


def zf_alternation(loop: AWLoop, L0: ArrayLike, multiplier: Multiplier, Qc: ArrayLike | None
                   = None, *, tol: float = 1e-3, max_rounds: int = 8,
                   options: SolverOptions | None = None) -> Alternation:
    """Improve an AW gain for the Zames–Falb-certified L2 bound of the mismatch channel by
    alternation (module docstring).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    L0 : array_like
        The starting gain (n_c, m) (e.g. ``l2_design(loop).L``); it must be certified by
        the class.
    multiplier : Multiplier
        The Zames–Falb class (its poles and structure).
    Qc : array_like or None, default None
        Weight of the controller states (``None``: I; a vector: its diagonal).
    tol : float, default 1e-3
        Stop when a round improves the bound by less than this fraction.
    max_rounds : int, default 8
        At most this many L-steps.
    options : SolverOptions or None, default None
        Solver settings (``None``: the defaults).

    Returns
    -------
    Alternation
        Every round's gain and its re-certifying analysis (bounds non-increasing).

    Raises
    ------
    AWInputError
        ``L0`` or ``Qc`` has the wrong shape, ``Qc`` is not symmetric positive definite, or
        the class is not valid for the mismatch channel (``Multiplier.check``).
    LMIInfeasibleError
        The starting gain is not certified by the class (a later round that fails only
        ends the alternation).
    """
    Qm = weight_matrix(Qc, loop.n_controller, "Qc")
    L = loop.gain(L0)
    first = iqc_analysis(mismatch_channel(loop, L, Qm), multiplier, performance=True,
                         options=options)
    steps = [AlternationStep(L, None, first)]
    for _ in range(max_rounds):
        prev = steps[-1]
        try:
            L_new, bound = _l_step(loop, Qm, multiplier, prev.analysis, prev.L, options)
            res = iqc_analysis(mismatch_channel(loop, L_new, Qm), multiplier,
                               performance=True, options=options)
        except LMIInfeasibleError:
            break
        if res.l2_gain >= prev.analysis.l2_gain:
            break
        steps.append(AlternationStep(L_new, bound, res))
        if prev.analysis.l2_gain - res.l2_gain < tol * prev.analysis.l2_gain:
            break
    return Alternation(tuple(steps))
