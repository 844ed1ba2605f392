"""Regional anti-windup: a certified region of attraction of the saturated loop, for plants
that need not be stable, by the generalised sector condition.

The global results (14), (22) need a stable plant: with an exponentially unstable mode no
static AW gain makes the saturated loop globally stable. A region can still be certified
(Gomes da Silva & Tarbouriech, IEEE TAC 2005; Tarbouriech, Garcia, Gomes da Silva & Queinnec,
*Stability and Stabilization of Linear Systems with Saturating Actuators*, 2011). In the
loop (9), ``ξ̇ = A ξ + B(L) w``, ``v = C ξ`` (the controller output, r = 0) and
``w = dz(v) = v − sat(v)``:

* **generalised sector condition** — for limits ``±u0`` and any G (m × n): where
  ``|(C_i − G_i) ξ| ≤ u0_i`` for every channel, ``wᵀ T (w − G ξ) ≤ 0`` for every diagonal
  T ≻ 0;
* **decrease** — with ``V = ξᵀ P ξ`` and the S-procedure, ``V̇ < 0`` on that set when::

      [[A W + W Aᵀ,  B(L) S + Yᵀ],
       [     *     ,    −2 S    ]] ≺ 0,      W = P⁻¹, S = T⁻¹, Y = G W;

* **inclusion** — the ellipsoid ``E(P) = {ξ : ξᵀ P ξ ≤ 1}`` lies where the condition
  holds::

      [[W, (C_i W − Y_i)ᵀ], [*, u0_i²]] ⪰ 0      for each channel i.

Then E(P) is invariant and every trajectory from it converges to 0: a certified region of
attraction. For a given L (L = 0: no AW) the conditions are linear in (W, S, Y); for the
design, ``B(L) S = B_w S + B_L N`` with ``N = L S`` is linear in (W, S, Y, N), and
``L = N S⁻¹``.

**Asymmetric limits.** With limits ``lower < 0 < upper`` around the operating point the
lemma holds for the true dead-zone with ``u0 = min(−lower, upper)`` per channel (its proof
needs only ``u0 ≤ upper`` and ``u0 ≤ −lower``; book appendix, :ref:`app-regional`): the
region certified is the one for the tighter side.

**Objective.** The size of E(P) is measured in given points of the state space: the
largest β with β ξ0 ∈ E(P) for every point ξ0 (``ξ0ᵀ W⁻¹ ξ0 ≤ η = 1/β²``, η minimised).
With the points written ``ξ0_j = B c_j`` over a basis of few columns (the plant-state axes
for the box and the axes), one LMI ``[[Z, Bᵀ], [B, W]] ⪰ 0`` (so ``Z ⪰ Bᵀ W⁻¹ B``) and the
scalar inequalities ``c_jᵀ Z c_j ≤ η`` state it exactly: one LMI of size n + n_p instead of
one of size n + 1 per point (on the 26-state bench with 11 plant states, 14 times fewer
entries in the solver's cones). The β reported is that of the certified E(P) itself,
``1/√(max_j ξ0_jᵀ P ξ0_j)``, computed in numpy. ``"box"``: the vertices of the plant-state
unit box with controller state 0 (2^n_p points; refused beyond 2^10); ``"axes"``: the plant
states' unit vectors (n_p points, the same box's inscribed cross); ``"directions"``: given
points. ``"trace"`` maximises trace(W) instead, ``"volume"`` log det W — the volume of E(P)
is proportional to √det W, and the balancing ξ = T ξ̃ multiplies det W by the constant
det(T)², so the balanced problem has the same maximiser — (no β for either).

The LMIs are solved on the balanced loop (``AWLoop.balanced``: ``ξ = T ξ̃``; the points and
the region are mapped back), and every inequality is re-checked in numpy at the returned
variables (``aw.core.lmi``); the region reported is the re-checked one, in the coordinates
of the loop as given.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike

from aw.core.lmi import Certificate, LMIProblem, SolverOptions
from aw.core.loop import AWLoop, solve_on
from aw.errors import AWInputError, LMIInfeasibleError

__all__ = ["OBJECTIVES", "ReferenceAmplitude", "Region", "RegionalPerformance",
           "reference_amplitude", "region_margins", "regional_analysis", "regional_design",
           "regional_performance"]

#: the measures of a region's size (module docstring)
OBJECTIVES = ("box", "axes", "directions", "trace", "volume")
#: most vertices of the plant-state box the "box" objective imposes (one scalar inequality
#: each, on the Gram matrix of the plant-state axes)
MAX_BOX_VERTICES = 1024
#: η = 1/β² is kept above this (β ≤ 10⁴ in the points' units): where the loop is certified
#: globally the region is unbounded, and the reported β is then this cap (``Region.capped``).
#: The strictness δ of the point inequalities caps η the same way (η ≥ δ (1 + |c|²), with
#: ξ0 = B c): either cap counts.
ETA_FLOOR = 1e-8
#: trace(W) of the balanced loop is kept below this for the "trace" and "volume" objectives
#: (same reason)
TRACE_CAP = 1e8


@dataclass(frozen=True)
class Region:
    """A certified region of attraction ``E(P) = {ξ : ξᵀ P ξ ≤ 1}`` of the saturated loop.

    Attributes
    ----------
    P : numpy.ndarray
        (n, n) in the loop's coordinates ξ = [x_plant; x_controller].
    beta : float or None
        The largest β with β ξ0 ∈ E(P) for the objective's points (``None`` for "trace" and
        "volume").
    objective : str
        One of ``OBJECTIVES``.
    L : numpy.ndarray
        The AW gain the region is certified for.
    G : numpy.ndarray
        (m, n) the generalised sector condition's matrix.
    T : numpy.ndarray
        (m,) the diagonal multiplier of the S-procedure, in the loop's own unit of time.
    u0 : numpy.ndarray
        (m,) the symmetric limits used (``min(−lower, upper)``).
    certificate : Certificate
        The numpy re-check of every LMI.
    capped : bool
        The size reached its cap (``ETA_FLOOR``, ``TRACE_CAP``): the loop is certified on a
        region at least that large, possibly globally.
    """

    P: np.ndarray
    beta: float | None
    objective: str
    L: np.ndarray
    G: np.ndarray
    T: np.ndarray
    u0: np.ndarray
    certificate: Certificate
    capped: bool = False

    def level(self, xi: ArrayLike) -> float:
        """``ξᵀ P ξ`` (≤ 1 inside the region).

        Parameters
        ----------
        xi : array_like
            (n,) a state of the loop.

        Returns
        -------
        float
        """
        x = np.asarray(xi, dtype=float).reshape(-1)
        return float(x @ self.P @ x)

    def as_dict(self) -> dict:
        """The region in the JSON shape of ``DESIGN.json``'s ``"region"``.

        Returns
        -------
        dict
            ``P``, ``beta``, ``objective``, ``G``, ``T``, ``u0``, ``coordinates``, ``capped``,
            ``verified`` (lists and plain numbers: strict JSON).
        """
        return {"P": self.P.tolist(), "beta": self.beta, "objective": self.objective,
                "G": self.G.tolist(), "T": self.T.tolist(), "u0": self.u0.tolist(),
                "coordinates": "plant state, controller state", "capped": self.capped,
                "verified": bool(self.certificate.verified)}


def _points(loop: AWLoop, objective: str, directions: ArrayLike | None) -> np.ndarray | None:
    """The objective's points ξ0 as columns (n × k), or None for "trace"."""
    if objective not in OBJECTIVES:
        raise AWInputError(f"region objective must be one of {', '.join(OBJECTIVES)}, got "
                           f"{objective!r}")
    n, n_p = loop.n, loop.n_plant
    if objective in ("trace", "volume"):
        if directions is not None:
            raise AWInputError(f"directions are only read by the 'directions' objective, not "
                               f"{objective!r}")
        return None
    if objective == "directions":
        if directions is None:
            raise AWInputError("the 'directions' objective needs directions (k × n points)")
        d = np.atleast_2d(np.asarray(directions, dtype=float))
        if d.ndim != 2 or d.shape[1] != n or not np.all(np.isfinite(d)) or not np.any(d):
            raise AWInputError(f"directions must be finite points of {n} entries each (plant "
                               f"state, controller state), not all zero; got shape {d.shape}")
        return d.T
    if directions is not None:
        raise AWInputError(f"directions are only read by the 'directions' objective, not "
                           f"{objective!r}")
    if objective == "axes":
        return np.vstack([np.eye(n_p), np.zeros((n - n_p, n_p))])
    if 2 ** n_p > MAX_BOX_VERTICES:
        raise AWInputError(f"the plant-state box has 2^{n_p} vertices (at most "
                           f"{MAX_BOX_VERTICES} are imposed): use the objective 'axes' or "
                           "'directions'")
    signs = np.array(np.meshgrid(*([[-1.0, 1.0]] * n_p), indexing="ij")).reshape(n_p, -1)
    signs = signs[:, signs[0] > 0]  # ±ξ0 give the same LMI: half the vertices suffice
    return np.vstack([signs, np.zeros((n - n_p, signs.shape[1]))])


def _point_basis(loop: AWLoop, objective: str, points: np.ndarray,
                 ) -> tuple[np.ndarray, np.ndarray]:
    """``points = basis @ coef`` with few basis columns: the plant-state axes for "axes" and
    "box" (coef the identity or the sign vectors), the points themselves for up to n given
    directions, the identity beyond."""
    n, n_p = loop.n, loop.n_plant
    if objective in ("axes", "box"):
        return np.vstack([np.eye(n_p), np.zeros((n - n_p, n_p))]), points[:n_p]
    if points.shape[1] <= n:
        return points, np.eye(points.shape[1])
    return np.eye(n), points


def _sector_problem(name: str, work: AWLoop, ls: float, L: np.ndarray | None):
    """The variables every regional problem shares, on the balanced loop ``work``: W,
    S = diag(s), Y (and N = L S / ``ls`` when ``L`` is ``None``, the design). Returns the
    problem and ``rows(v, o, lam=0)``, the block rows of the decrease condition on the
    sector's set, ``[[A W + W Aᵀ + λ W, B(L) S + Yᵀ], [*, −2 S]]``, linear in the variables:
    the region's LMI, and the first rows of the regional L2 and reference-amplitude LMIs,
    which append their own columns."""
    m, n_c = work.m, work.n_controller
    prob = LMIProblem(name)
    prob.symmetric("W", work.n)
    prob.vector("s", m)
    prob.matrix("Y", (m, work.n))
    if L is None:
        prob.matrix("N", (n_c, m))

    def rows(v, o, lam: float = 0.0) -> list[list]:
        S = o.diag(v.s)
        BS = work.Bw @ S + ls * (work.BL @ v.N) if L is None else work.B(L) @ S
        top = BS + v.Y.T
        return [[work.A @ v.W + v.W @ work.A.T + lam * v.W, top], [top.T, -2.0 * S]]

    return prob, rows


def _add_inclusion(prob: LMIProblem, work: AWLoop, u0: np.ndarray, delta: float = 1.0) -> None:
    """``E(W⁻¹, δ)`` inside the set of the generalised sector condition, channel by channel,
    and S ≻ 0."""
    for i in range(work.m):
        prob.add(f"E(P) inside the sector's set, channel {i + 1}",
                 lambda v, o, i=i: o.bmat([[v.W, (work.C[i:i + 1] @ v.W - v.Y[i:i + 1]).T],
                                           [work.C[i:i + 1] @ v.W - v.Y[i:i + 1],
                                            np.array([[u0[i] ** 2 / delta]])]]),
                 ">0", strict=False)
    prob.add("S > 0", lambda v, o: o.diag(v.s), ">0")


def _sector_values(vals, bal, ls: float, Lfix: np.ndarray | None,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """W, G (in the loop's coordinates) and L from the solved variables."""
    Ti = np.linalg.inv(bal.T)
    Wb = np.asarray(vals.W, dtype=float)
    W = bal.T @ Wb @ bal.T.T
    S = np.diag(np.asarray(vals.s, dtype=float))
    G = np.asarray(vals.Y, dtype=float) @ np.linalg.inv(Wb) @ Ti
    L = ls * np.asarray(vals.N, dtype=float) @ np.linalg.inv(S) if Lfix is None else Lfix
    return (W + W.T) / 2, G, L


def _region(loop: AWLoop, L: ArrayLike | None, design: bool, objective: str,
            directions: ArrayLike | None, options: SolverOptions | None) -> Region:
    if loop.saturation is None:
        raise AWInputError("a region needs the saturation's limits (the loop has none)")
    points = _points(loop, objective, directions)
    if points is not None:
        basis, coef = _point_basis(loop, objective, points)
    u0 = np.minimum(-loop.saturation.lower, loop.saturation.upper)
    bal = loop.balanced
    work = bal.scaled  # ξ = T ξ̃, time τ = ω t: the same W up to the change of coordinates
    Ti = np.linalg.inv(bal.T)
    ls = bal.gain_scale
    Lfix = None if design else loop.gain(L)
    prob, rows = _sector_problem("regional AW design" if design else "regional analysis",
                                 work, ls, Lfix)
    prob.add("decrease (generalised sector condition)", lambda v, o: o.bmat(rows(v, o)))
    _add_inclusion(prob, work, u0)
    if points is None:
        prob.add("W > 0", lambda v, o: v.W, ">0", imposed=False, strict=False)
        prob.bound(lambda v, d: [cp.trace(v.W) <= TRACE_CAP])
        if objective == "volume":
            prob.minimise(lambda v: -cp.log_det(v.W))
        else:
            prob.minimise(lambda v: -cp.trace(v.W))
    else:
        # the points as basis · coefficients, ξ0_j = B c_j: one LMI [[Z, B̃ᵀ], [B̃, W]] ⪰ 0
        # (Z ⪰ B̃ᵀ W⁻¹ B̃) and the scalar c_jᵀ Z c_j ≤ η per point — the same condition as
        # one LMI [[η, ξ̃0ᵀ], [ξ̃0, W]] per point, at the cost of one LMI of size n + r
        tilde = Ti @ basis
        r = tilde.shape[1]
        prob.scalar("eta")
        prob.symmetric("Z", r)
        prob.add("the points' Gram matrix Z ⪰ B'W⁻¹B",
                 lambda v, o: o.bmat([[v.Z, tilde.T], [tilde, v.W]]), ">0", strict=False)
        for k in range(coef.shape[1]):
            c = coef[:, k]
            prob.add(f"point {k + 1} in beta E(P)",
                     lambda v, o, c=c: v.eta - c @ v.Z @ c, ">0", strict=False, scalar=True)
        prob.bound(lambda v, d: [v.eta >= ETA_FLOOR])
        prob.minimise(lambda v: v.eta)
    sol = solve_on(loop, prob, options)
    vals = sol.values
    W, G, Lv = _sector_values(vals, bal, ls, Lfix)
    if points is None:
        beta, capped = None, bool(np.trace(np.asarray(vals.W, dtype=float)) > 0.99 * TRACE_CAP)
    else:
        # the strictness δ imposed on the Gram LMI and on each point's inequality keeps
        # η ≥ level + δ (1 + |c_j|²): that floor caps β as ETA_FLOOR does
        floor = max(ETA_FLOOR, sol.certificate.strictness
                    * (1.0 + float(np.max(np.sum(coef ** 2, axis=0)))))
        # β of the certified E(P) itself, exactly: 1/√(max_j ξ0_jᵀ P ξ0_j) ≥ 1/√η
        P = np.linalg.inv(W)
        level = float(np.max(np.einsum("ij,ik,kj->j", points, P, points)))
        # capped where the floor, not the region, stopped η: the level is below it
        beta, capped = float(1.0 / np.sqrt(level)), level < floor
    # in scaled time the LMI holds with S' = ω S: the multiplier of the loop's own time is
    T = bal.omega / np.asarray(vals.s, dtype=float)
    return Region(P=np.linalg.inv(W), beta=beta, objective=objective, L=Lv, G=G, T=T, u0=u0,
                  certificate=sol.certificate, capped=capped)


def region_margins(loop: AWLoop, P: ArrayLike, L: ArrayLike | None, G: ArrayLike,
                   T: ArrayLike, u0: ArrayLike) -> dict[str, float]:
    """The conditions of a region, evaluated in numpy in the loop's own coordinates: an
    independent re-check of a stored or returned region (no solver, no balancing).

    Parameters
    ----------
    loop : AWLoop
        The loop the region is for.
    P, L, G, T, u0 : array_like
        As in ``Region`` (``L`` None: no AW).

    Returns
    -------
    dict
        ``decrease``: the largest eigenvalue of
        ``[[Aᵀ P + P A, P B(L) + Gᵀ T], [*, −2 T]]`` over its norm (< 0: V decreases on
        the sector's set); ``inclusion``: the smallest ``1 − (C_i − G_i) P⁻¹ (C_i − G_i)ᵀ /
        u0_i²`` (≥ 0: E(P) lies in that set); ``positive``: the smallest eigenvalue of P over
        its norm (> 0).
    """
    P = np.asarray(P, dtype=float)
    G = np.asarray(G, dtype=float)
    T = np.diag(np.asarray(T, dtype=float).reshape(-1))
    u0 = np.asarray(u0, dtype=float).reshape(-1)
    B = loop.B(loop.gain(L))
    M = np.block([[loop.A.T @ P + P @ loop.A, P @ B + G.T @ T], [(P @ B + G.T @ T).T, -2 * T]])
    M = (M + M.T) / 2
    W = np.linalg.inv(P)
    D = loop.C - G
    incl = 1.0 - np.einsum("ij,jk,ik->i", D, W, D) / u0 ** 2
    eP = np.linalg.eigvalsh((P + P.T) / 2)
    return {"decrease": float(np.linalg.eigvalsh(M).max() / np.linalg.norm(M, 2)),
            "inclusion": float(incl.min()), "positive": float(eP.min() / eP.max())}


def regional_analysis(loop: AWLoop, L: ArrayLike | None = None, *, objective: str = "box",
                      directions: ArrayLike | None = None,
                      options: SolverOptions | None = None) -> Region:
    """The largest certified region of attraction of the saturated loop for a given AW gain.

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9) with its saturation; the plant need not be stable
        (``assemble_loop(..., stable_plant=False)``), the unsaturated loop must be.
    L : array_like or None
        The AW gain (n_c × m); ``None``: no AW.
    objective : str
        One of ``OBJECTIVES`` (module docstring); default ``"box"``.
    directions : array_like, optional
        (k, n) points for the ``"directions"`` objective.
    options : SolverOptions, optional
        Solver settings.

    Returns
    -------
    Region

    Raises
    ------
    AWInputError
        No saturation, an unknown objective, bad directions, too many box vertices.
    LMIInfeasibleError
        The SDP is infeasible (not a proof: ``InfeasibleStatusError``) or its certificate
        fails the re-check.
    """
    return _region(loop, L, False, objective, directions, options)


def regional_design(loop: AWLoop, *, objective: str = "box",
                    directions: ArrayLike | None = None,
                    options: SolverOptions | None = None) -> Region:
    """The static AW gain L with the largest certified region of attraction (L and G free).

    Parameters
    ----------
    loop : AWLoop
        As for ``regional_analysis``.
    objective, directions, options :
        As for ``regional_analysis``.

    Returns
    -------
    Region
        With the designed ``L``; L = 0 is feasible whenever the analysis of L = 0 is, so the
        region is at least the no-AW one (up to the solver's accuracy).

    Raises
    ------
    AWInputError, LMIInfeasibleError
        As for ``regional_analysis``.
    """
    return _region(loop, None, True, objective, directions, options)


@dataclass(frozen=True)
class RegionalPerformance:
    """A certified regional L2 bound: for every disturbance d with ‖d‖₂² ≤ ``energy``, from
    ξ(0) = 0 the state stays in ``E(P, energy) = {ξ : ξᵀ P ξ ≤ energy}`` and
    ‖z‖₂ ≤ ``gain`` ‖d‖₂, through the saturation.

    Attributes
    ----------
    gain : float
        The certified L2 gain bound √γ from d to z.
    energy : float
        The energy bound δ of the disturbances it holds for.
    P, L, G, T, u0, certificate :
        As in ``Region`` (P in the loop's coordinates; the region reached is
        ``E(P, energy)``).
    """

    gain: float
    energy: float
    P: np.ndarray
    L: np.ndarray
    G: np.ndarray
    T: np.ndarray
    u0: np.ndarray
    certificate: Certificate


def regional_performance(loop: AWLoop, L: ArrayLike | None = None, *, energy: float,
                         disturbance: ArrayLike | None = None, output: ArrayLike | None = None,
                         design: bool = False, options: SolverOptions | None = None,
                         ) -> RegionalPerformance:
    """The least L2 gain bound from a disturbance of bounded energy to a performance output
    that the generalised sector condition certifies (Castelan, Tarbouriech & Gomes da Silva),
    for a given AW gain or (``design=True``) with L designed for it.

    The loop ``ξ̇ = A ξ + B(L) w + E d``, ``z = Cz ξ``, ``w = dz(C ξ)``. With ``V = ξᵀ P ξ``:
    where ``V̇ + zᵀz/γ − dᵀd ≤ 0`` holds on the set of the sector condition and
    ``E(P, δ) = {ξᵀ P ξ ≤ δ}`` lies in that set, every d with ‖d‖₂² ≤ δ keeps ξ (from 0) in
    E(P, δ), so the sector condition holds along the whole trajectory and
    ``‖z‖₂² ≤ γ ‖d‖₂²``. In X-form (W = P⁻¹, S = T⁻¹, Y = G W; book appendix,
    :ref:`app-regional`)::

        [[A W + W Aᵀ, B(L) S + Yᵀ, E, W Czᵀ],
         [     *    ,   −2 S    , 0,   0  ],
         [     *    ,     *     , −I,  0  ],
         [     *    ,     *     , *,  −γ I]] ≺ 0,
        [[W, (C_i W − Y_i)ᵀ], [*, u0_i² / δ]] ⪰ 0   for each channel i,

    γ minimised (with ``design``, over L too: where γ is flat in L the gain returned can be
    large — on ẋ = x + u + d with |u| ≤ 1 and δ = 0.3, L ≈ 1.5·10⁵ — since no bound on L is
    imposed). A larger δ asks the bound of larger disturbances: the feasible sets shrink,
    so γ(δ) does not decrease (the trade-off of region against performance, as (22) trades
    robustness); as δ → 0 it tends to the linear loop's ‖Cz (sI − A)⁻¹ E‖∞².

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9) with its saturation (the plant need not be stable).
    L : array_like or None
        The AW gain (n_c × m; ``None``: no AW); not used with ``design``.
    energy : float
        δ > 0, the bound on ‖d‖₂² (in the loop's units: d in the disturbance's units, time
        in seconds).
    disturbance : array_like, optional
        E (n × k): where d enters; default the plant input, ``[Bp; 0]`` (a load).
    output : array_like, optional
        Cz (q × n): the performance output; default the plant output, ``[Cp, 0]``.
    design : bool, optional
        Design L for the bound (``N = L S`` free) instead of analysing the given L.
    options : SolverOptions, optional
        Solver settings.

    Returns
    -------
    RegionalPerformance
        The bound and its certificate (re-checked in numpy).

    Raises
    ------
    AWInputError
        No saturation, δ not positive and finite, E or Cz of the wrong size.
    LMIInfeasibleError
        The SDP is infeasible (not a proof) or its certificate fails the re-check.
    """
    if loop.saturation is None:
        raise AWInputError("a regional bound needs the saturation's limits (the loop has none)")
    if not (isinstance(energy, int | float) and np.isfinite(energy) and energy > 0):
        raise AWInputError(f"energy must be a positive finite number, got {energy!r}")
    n, n_p = loop.n, loop.n_plant
    E = (np.vstack([loop.Bp, np.zeros((n - n_p, loop.m))]) if disturbance is None
         else np.atleast_2d(np.asarray(disturbance, dtype=float)))
    Cz = (np.hstack([loop.Cp, np.zeros((loop.p, n - n_p))]) if output is None
          else np.atleast_2d(np.asarray(output, dtype=float)))
    if E.shape[0] != n or not np.all(np.isfinite(E)):
        raise AWInputError(f"disturbance must be a finite matrix with {n} rows, got {E.shape}")
    if Cz.shape[1] != n or not np.all(np.isfinite(Cz)):
        raise AWInputError(f"output must be a finite matrix with {n} columns, got {Cz.shape}")
    u0 = np.minimum(-loop.saturation.lower, loop.saturation.upper)
    bal = loop.balanced  # ξ = T ξ̃ (original time: the energy of d is in seconds)
    work = bal.loop
    Eb, Czb = np.linalg.inv(bal.T) @ E, Cz @ bal.T
    # d and z at unit scale for the solver (γ scales back by the product of the two norms²)
    se, sz = max(np.linalg.norm(Eb, 2), 1e-300), max(np.linalg.norm(Czb, 2), 1e-300)
    Eb, Czb = Eb / se, Czb / sz
    m, k, q = work.m, Eb.shape[1], Czb.shape[0]
    ls = bal.gain_scale
    Lfix = None if design else loop.gain(L)
    # the energy of d, in the scaled units of Eb: ‖d̂‖² = se² ‖d‖² ≤ se² δ
    delta = float(energy) * se ** 2
    prob, rows = _sector_problem("regional L2 bound" + (", AW design" if design else ""),
                                 work, ls, Lfix)
    prob.scalar("g")

    def decrease(v, o):
        (r11, r12), (r21, r22) = rows(v, o)
        return o.bmat([[r11, r12, Eb, v.W @ Czb.T],
                       [r21, r22, np.zeros((m, k)), np.zeros((m, q))],
                       [Eb.T, np.zeros((k, m)), -np.eye(k), np.zeros((k, q))],
                       [Czb @ v.W, np.zeros((q, m)), np.zeros((q, k)), -v.g * np.eye(q)]])

    prob.add("dissipation on the sector's set (V' + z'z/γ − d'd < 0)", decrease)
    _add_inclusion(prob, work, u0, delta)
    prob.add("W > 0", lambda v, o: v.W, ">0", imposed=False, strict=False)
    prob.minimise(lambda v: v.g)
    sol = solve_on(loop, prob, options)
    vals = sol.values
    W, G, Lv = _sector_values(vals, bal, ls, Lfix)
    # the solver's d̂ = se d and ẑ = z / sz: ‖z‖² ≤ sz² ĝ se² ‖d‖², and
    # {ξᵀ W⁻¹ ξ ≤ se² δ} = E(P, δ) with P = W⁻¹ / se²
    P = np.linalg.inv(W) / se ** 2
    gain = float(np.sqrt(float(vals.g))) * sz * se
    return RegionalPerformance(gain=gain, energy=float(energy), P=P, L=Lv, G=G,
                               T=1.0 / np.asarray(vals.s, dtype=float), u0=u0,
                               certificate=sol.certificate)


#: the ladder of decay rates λ ``reference_amplitude`` climbs, as multiples of the balanced
#: loop's time scale ω (``BalancedLoop.omega``): upwards while ρ grows, then the half-decade
#: on each side of the best rung
AMPLITUDE_RATES = (1e-3, 1e-2, 1e-1, 1.0, 10.0)


@dataclass(frozen=True)
class ReferenceAmplitude:
    """The largest reference amplitude ρ for which a region provably contains the whole
    trajectory: from ξ(0) = 0, every reference with ‖r(t)‖₂ ≤ ρ at all times keeps the
    state of the saturated loop in an invariant ellipsoid inside the region (so the
    generalised sector condition holds along the whole trajectory).

    Attributes
    ----------
    rho : float
        The certified amplitude (0 when no rate certifies any).
    rate : float or None
        The decay rate λ [1/s] of the certificate (``None`` when ``rho`` is 0).
    P : numpy.ndarray or None
        The invariant ellipsoid ``{ξᵀ P ξ ≤ 1}`` inside the region (loop coordinates).
    certificate : Certificate or None
        The numpy re-check of the LMIs at that rate.
    """

    rho: float
    rate: float | None
    P: np.ndarray | None
    certificate: Certificate | None


def reference_amplitude(loop: AWLoop, P: ArrayLike, L: ArrayLike | None, *,
                        rates: tuple[float, ...] = AMPLITUDE_RATES,
                        options: SolverOptions | None = None) -> ReferenceAmplitude:
    """How large a reference a certified region ``E(P)`` of the loop with the AW gain ``L``
    provably keeps inside itself.

    The reference enters the loop (9) through the controller, ``e = r − y``:
    ``ξ̇ = A ξ + B(L) w + E_r r`` with ``E_r = [B_p D_c; B_c]`` and ``v = C ξ + D_c r``.
    With ``ω = G ξ + D_c r`` in the generalised sector condition, the set where it holds is
    ``|(C_i − G_i) ξ| ≤ u0_i`` for every r. With ``V = ξᵀ Q ξ`` and
    ``V̇ + λ V − μ rᵀr − 2 wᵀ T (w − G ξ − D_c r) ≤ 0``, on the boundary V = 1 and for
    ``rᵀr ≤ λ/μ``, ``V̇ ≤ −λ + μ rᵀr ≤ 0``: E(Q) is invariant and, from ξ(0) = 0, holds the
    whole trajectory (book appendix, :ref:`app-regional`). The region's own E(P) has no room
    for a reference (its size is maximal: the decrease LMI is tight there), so the
    ellipsoid E(Q) is free inside it, ``Q⁻¹ ⪯ P⁻¹``. In X-form, W = Q⁻¹, S = T⁻¹, Y = G W::

        [[A W + W Aᵀ + λ W, B(L) S + Yᵀ, E_r],
         [       *        ,    −2 S    , D_c],
         [       *        ,      *     , −μ I]] ≺ 0,
        [[W, (C_i W − Y_i)ᵀ], [*, u0_i²]] ⪰ 0   for each channel i,    W ⪯ P⁻¹,

    μ minimised for fixed λ; ρ(λ) = √(λ/μ) vanishes for small λ and is infeasible beyond the
    loop's decay rate, so the rungs of ``rates`` (× ω) are climbed while ρ grows, and the
    half-decade on each side of the best rung is tried: ρ is the best found (any λ gives a
    valid certificate). Solved on the balanced loop in its own unit of time (ρ does not
    depend on it), each solution re-checked in numpy; a rate whose solve fails certifies
    nothing and is not retried at other strictness levels.

    Parameters
    ----------
    loop : AWLoop
        The loop (9) the region is certified for.
    P : array_like
        (n, n) the region ``{ξᵀ P ξ ≤ 1}`` in the loop's coordinates (``Region.P``).
    L : array_like or None
        The AW gain it is certified with (``Region.L``; ``None``: no AW).
    rates : tuple of float, optional
        The ladder of decay rates λ, increasing, in multiples of the balanced loop's ω.
    options : SolverOptions, optional
        Solver settings.

    Returns
    -------
    ReferenceAmplitude
        ρ in the loop's reference units (those of y), with the certificate of the best rate.

    Raises
    ------
    AWInputError
        A region of another size than the loop, or no saturation.
    """
    if loop.saturation is None:
        raise AWInputError("a reference amplitude needs the saturation's limits")
    P = np.asarray(P, dtype=float)
    if P.shape != (loop.n, loop.n) or not np.all(np.isfinite(P)):
        raise AWInputError(f"the region is {P.shape[0]}-dimensional, the loop has "
                           f"{loop.n} states")
    Lg = loop.gain(L)
    u0 = np.minimum(-loop.saturation.lower, loop.saturation.upper)
    bal = loop.balanced
    work = bal.scaled
    Ti = np.linalg.inv(bal.T)
    W_region = Ti @ np.linalg.inv(P) @ Ti.T
    W_region = (W_region + W_region.T) / 2
    E = Ti @ np.vstack([loop.Bp @ loop.Dc, loop.Bc]) / bal.omega  # in the time τ = ω t
    D = loop.Dc
    p = loop.p

    def attempt(factor: float) -> ReferenceAmplitude:
        lam = float(factor)  # in the time τ: λ_t = ω λ
        prob, rows = _sector_problem(
            f"reference amplitude of a region, λ = {lam * bal.omega:.3g}/s", work,
            bal.gain_scale, Lg)
        prob.scalar("mu")

        def invariance(v, o):
            (r11, r12), (r21, r22) = rows(v, o, lam)
            return o.bmat([[r11, r12, E], [r21, r22, D], [E.T, D.T, -v.mu * np.eye(p)]])

        prob.add("invariance of E(Q) for |r| ≤ ρ", invariance)
        _add_inclusion(prob, work, u0)
        prob.add("E(Q) inside the region (W ⪯ P⁻¹)", lambda v, o: W_region - v.W, ">0",
                 strict=False)
        prob.add("W > 0", lambda v, o: v.W, ">0", imposed=False, strict=False)
        prob.minimise(lambda v: v.mu)
        try:
            sol = prob.solve(options, escalate=False)
        except LMIInfeasibleError:  # this rate certifies nothing (or the solver failed)
            return ReferenceAmplitude(0.0, None, None, None)
        mu = float(sol.values.mu)
        if not mu > 0:
            return ReferenceAmplitude(0.0, None, None, None)
        Wq = bal.T @ np.asarray(sol.values.W, dtype=float) @ bal.T.T
        return ReferenceAmplitude(float(np.sqrt(lam / mu)), lam * bal.omega,
                                  np.linalg.inv((Wq + Wq.T) / 2), sol.certificate)

    tried: dict[float, ReferenceAmplitude] = {}
    for factor in rates:
        tried[factor] = attempt(factor)
        found = [a.rho for a in tried.values()]
        if len(found) > 1 and found[-1] < max(found):  # past the best rung
            break
    top = max(tried, key=lambda f: tried[f].rho)
    if tried[top].rho > 0:
        for factor in (top / np.sqrt(10.0), top * np.sqrt(10.0)):
            if factor not in tried:
                tried[factor] = attempt(factor)
    best = max(tried.values(), key=lambda a: a.rho)
    return best
