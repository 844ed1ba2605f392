"""A design LMI of the dual KYP shape solved in the frequency domain, by cutting planes.

The stability LMIs of the static-gain designs — the circle criterion (11) of (14) and the
robust LMI of (22) — are, for fixed values θ of the other variables (the gain L, γ_Δ),
affine in one symmetric X with the dual KYP shape of ``aw.core.lmi.riccati``::

    F(X, θ) = [[A X + X Aᵀ,  B(θ) + X Cᵀ],
               [    *     ,  R(θ)       ]] ≺ 0,                               (K.1)

with A and C fixed and B, R affine in θ (in ``AWLoop.lure(L)`` the gain enters only the
input matrices). By the KYP lemma (A Hurwitz), an X exists exactly when::

    T(ω, θ) = R(θ) + B(θ)ᵀ Ψ(ω) + Ψ(ω)* B(θ) ≺ 0   for every ω ∈ ℝ ∪ {∞},
    Ψ(ω) = (jωI − Aᵀ)⁻¹ Cᵀ                                                    (K.2)

(the P-form of (K.1) for the pair (Aᵀ, Cᵀ), whose multiplier has a zero (1, 1) block; at
ω = ∞, R ≺ 0). (K.2) is affine in θ: X is eliminated, and with it the n(n + 1)/2 unknowns
that make an interior-point solve of (K.1) cost O(n⁶) per iteration. What is left is a
semi-infinite LMI of the size of R (2 m, or 3 m for (22)) in the few entries of θ.

It is solved by cutting planes: impose (K.2) with the strictness δ at a finite set of
frequencies (each a real symmetric block of twice R's size: ``[[Re T, −Im T], [Im T, Re T]]``),
solve the small SDP, evaluate ``λmax T(ω, θ)`` at the result on the package's frequency grid
(``aw.core.frequency``, refined by its one sup-over-frequency routine), add the frequencies
where it exceeds −δ/2, and repeat until it does nowhere. The result is a value of θ, no
proof: the caller builds X from the Riccati equation at θ fixed and re-checks the design's
own LMIs in numpy (``aw.core.synthesis``), and solves the SDP of (K.1) instead when anything
here fails. Derivation: book appendix, :ref:`app-kyp`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace

import clarabel
import numpy as np
from scipy import sparse

from aw.core.frequency import frequency_grid, frequency_response, sup_over_frequency
from aw.core.linalg import sym
from aw.core.lmi.h2 import H2_GRAMIAN_INEQUALITIES, h2_observability_factor
from aw.core.lmi.inequality import NUMPY_OPS
from aw.core.lmi.options import SolverOptions
from aw.core.lmi.problem import LMIProblem, Solution
from aw.core.lmi.riccati import dual_kyp_form
from aw.core.loop import AWLoop, LureLoop, solve_on
from aw.errors import AWInputError, InfeasibleStatusError

__all__ = ["AUTO_STATES", "SOLVE_ROUTES", "KYPSolution", "choose_route",
           "frequency_cutting_plane", "solve_by_frequency", "solve_design"]

#: frequencies of the first cuts: ω = 0 and this many log-spaced between the least and the
#: largest |λ(A)| (the loop's band; the grid's decades below and above it are flat)
FIRST_CUT = 12
#: at most this many new frequencies per round (the largest violations first)
CUTS_PER_ROUND = 8
#: a cut whose ``λmax T`` at the current values is below −PRUNE ‖T(∞)‖ leaves the small SDP
#: (each cut costs the solver a cone; one violated again returns as a new cut)
PRUNE = 1e-2
#: rounds before the method gives up (the caller then solves the SDP)
MAX_ROUNDS = 40
#: local maxima of the samples refined to find the supremum (the largest first)
REFINE = 4
#: besides the violated ones, local maxima of ``λmax T`` above NEAR × the pruning level are cut
#: (a frequency nearly active now is likely violated next)
NEAR = 0.1
#: Clarabel's statuses of an infeasible small SDP (dual infeasible — unbounded — too: the
#: objectives here are bounded below on the feasible set, as ``aw.core.lmi.problem`` reads it)
INFEASIBLE = ("PrimalInfeasible", "AlmostPrimalInfeasible", "DualInfeasible",
              "AlmostDualInfeasible")
#: points of the frequency grid the condition is evaluated on (``frequency_grid``)
GRID_POINTS = 1500


@dataclass(frozen=True)
class KYPSolution:
    """The values of the variables other than X at which (K.2) holds with margin.

    Attributes
    ----------
    values : types.SimpleNamespace
        The numeric value of each variable of θ, by name.
    objective : float
        The small SDP's optimal value.
    margin : float
        ``−sup_ω λmax T(ω, θ)`` at the values (≥ δ/2), over the grid and its refinement.
    omega : float
        Where that supremum is attained [rad/s] (``inf`` for the limit ω → ∞).
    rounds : int
        How many SDPs were solved.
    frequencies : int
        How many frequencies the last SDP imposed (ω = ∞ included).
    """

    values: SimpleNamespace
    objective: float
    margin: float
    omega: float
    rounds: int
    frequencies: int


def _sizes(theta: dict[str, tuple[int, ...]]) -> list[int]:
    return [int(np.prod(shape)) if shape else 1 for shape in theta.values()]


def _values(theta: dict[str, tuple[int, ...]], flat: np.ndarray) -> dict[str, object]:
    """The variables' values from their entries stacked in column-major order."""
    out, i = {}, 0
    for (k, shape), size in zip(theta.items(), _sizes(theta), strict=True):
        chunk = np.asarray(flat[i:i + size], dtype=float)
        out[k] = float(chunk[0]) if shape == () else chunk.reshape(shape, order="F")
        i += size
    return out


def _affine(f: Callable[[np.ndarray], np.ndarray], p: int, at: np.ndarray,
            ) -> np.ndarray | None:
    """The coefficients ``(p + 1, …)`` of ``f`` (constant first, then one per entry), or
    ``None`` when f is not affine (confirmed at ``at`` to 1e-10 relative)."""
    f0 = np.asarray(f(np.zeros(p)), dtype=float)
    out = np.empty((p + 1,) + f0.shape)
    out[0] = f0
    for i in range(p):
        out[i + 1] = np.asarray(f(np.eye(p)[i]), dtype=float) - f0
    ref = np.asarray(f(at), dtype=float)
    if np.abs(ref - f0 - np.tensordot(at, out[1:], 1)).max() > 1e-10 * max(
            1.0, float(np.abs(ref).max())):
        return None
    return out


@dataclass(frozen=True)
class _Form:
    """(K.1) with its θ-affine blocks as coefficient arrays (constant first, then one per
    entry of θ): ``Q`` ``(p + 1, n, n)`` or ``None`` (zero), ``B`` ``(p + 1, n, k)``, ``R``
    ``(p + 1, k, k)``; A and C free of θ."""

    A: np.ndarray
    C: np.ndarray
    Q: np.ndarray | None
    B: np.ndarray
    R: np.ndarray

    def at(self, x: np.ndarray) -> _Form:
        """The numeric blocks at θ = x (a form with one coefficient each)."""
        def one(M: np.ndarray | None) -> np.ndarray | None:
            return None if M is None else (M[0] + np.tensordot(x, M[1:], 1))[None]
        return _Form(self.A, self.C, one(self.Q), one(self.B), one(self.R))

    def T(self, psi: np.ndarray) -> np.ndarray:
        """T(ω) of (K.2) per coefficient at each Ψ(ω): ``(len ω, p + 1, k, k)`` complex."""
        BP = np.swapaxes(self.B, 1, 2)[None] @ psi[:, None]
        T = self.R[None] + BP + np.conj(np.swapaxes(BP, -1, -2))
        if self.Q is not None:
            T = T + np.conj(np.swapaxes(psi, -1, -2))[:, None] @ (self.Q[None] @ psi[:, None])
        return T

    def lam_max(self, psi: np.ndarray) -> np.ndarray:
        """``λmax T(ω)`` of a numeric form (``at``) at each Ψ(ω)."""
        T = self.T(psi)[:, 0]
        return np.linalg.eigvalsh(0.5 * (T + np.conj(np.swapaxes(T, -1, -2))))[:, -1]


def _stability_data(stability: Callable, n: int, theta: dict[str, tuple[int, ...]],
                    at: np.ndarray, var: str = "X") -> _Form | None:
    """(K.1) of the builder, read in numpy; ``None`` when it has not the dual KYP shape with A,
    C free of θ and Q, B, R affine in θ (confirmed at ``at``)."""
    def build(flat: np.ndarray, X: np.ndarray) -> np.ndarray:
        v = SimpleNamespace(**{var: X}, **_values(theta, flat))
        return sym(np.asarray(stability(v, NUMPY_OPS), dtype=float))

    forms = [dual_kyp_form(lambda X, flat=flat: build(flat, X), n)
             for flat in (np.zeros(at.size), at)]
    if forms[0] is None or forms[1] is None:
        return None
    A, C = forms[0].A, forms[0].C
    scale = max(1.0, float(np.abs(A).max()), float(np.abs(C).max()))
    if (np.abs(A - forms[1].A).max() > 1e-12 * scale
            or np.abs(C - forms[1].C).max() > 1e-12 * scale):
        return None
    Fs = _affine(lambda flat: build(flat, np.zeros((n, n))), at.size, at)
    if Fs is None:
        return None
    Q = Fs[:, :n, :n]
    return _Form(A, C, Q if np.any(Q) else None, Fs[:, :n, n:], Fs[:, n:, n:])


#: the modal form of Ψ is used when the eigenvector matrix of A is conditioned below this
#: (its error is about cond · eps of Ψ); else python-control's evaluation
#: (``frequency_response``), exact to rounding whatever the eigenvectors
MODAL_COND = 1e6


def _psi_of(A: np.ndarray, C: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """``omegas -> Ψ(ω) = (jωI − Aᵀ)⁻¹ Cᵀ`` for each ω, (len ω, n, k): in the modal form
    ``V diag(1/(jω − λ)) V⁻¹ Cᵀ`` (Aᵀ = V Λ V⁻¹) when V is well conditioned — O(n² k) per
    frequency, which the refinement of each supremum calls some hundred times — else by
    ``frequency_response``."""
    lam, V = np.linalg.eig(A.T)
    if np.linalg.cond(V) < MODAL_COND:
        W = np.linalg.solve(V, C.T.astype(complex))

        def modal(omegas: np.ndarray) -> np.ndarray:
            d = 1.0 / (1j * np.atleast_1d(np.asarray(omegas, dtype=float))[:, None] - lam)
            return (V[None] * d[:, None, :]) @ W

        return modal
    return lambda omegas: frequency_response(A.T, C.T, np.eye(A.shape[0]), omegas)


def _cut(T: np.ndarray, delta: float) -> tuple[np.ndarray, np.ndarray, int]:
    """``T(ω, θ) ⪯ −δ I`` at one frequency in its real form ``[[Re T, −Im T], [Im T, Re T]]``
    as Clarabel's ``b − A x ∈ PSD`` (triangle, off-diagonal × √2): ``(A rows, b, size)``
    from the coefficients ``T`` ``(p + 1, k, k)``."""
    M = np.block([[T.real, -T.imag], [T.imag, T.real]]) if np.any(T.imag) else T.real
    M = 0.5 * (M + np.swapaxes(M, -1, -2))
    size = M.shape[-1]
    r, c = np.tril_indices(size)
    w = np.where(r == c, 1.0, np.sqrt(2.0))
    V = M[:, r, c] * w                              # (p + 1, size(size + 1)/2)
    b = -V[0] - delta * np.where(r == c, 1.0, 0.0)  # −T0 − δI
    return V[1:].T, b, size


def _solve_small(P: np.ndarray, q: np.ndarray, cuts: list, lower: list[tuple[int, float]],
                 ) -> np.ndarray | None:
    """``min ½ xᵀPx + qᵀx`` subject to the cuts and the lower bounds, by Clarabel; ``None``
    unless it reports solved (or almost)."""
    A_rows, b_rows, cones = [], [], []
    p = q.size
    if lower:
        Al = np.zeros((len(lower), p))
        for j, (i, _) in enumerate(lower):
            Al[j, i] = -1.0
        A_rows.append(Al)
        b_rows.append(-np.array([lo for _, lo in lower]))
        cones.append(clarabel.NonnegativeConeT(len(lower)))
    for Ac, bc, size in cuts:
        A_rows.append(Ac)
        b_rows.append(bc)
        cones.append(clarabel.PSDTriangleConeT(size))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.max_threads = 1
    solver = clarabel.DefaultSolver(sparse.csc_matrix(np.triu(P)), q,
                                    sparse.csc_matrix(np.vstack(A_rows)),
                                    np.concatenate(b_rows), cones, settings)
    try:
        sol = solver.solve()
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException:  # noqa: BLE001 — a Rust panic inside the solver: the SDP decides
        return None
    status = str(sol.status)
    if status in INFEASIBLE:
        # a relaxation of (K.2) (finitely many frequencies) reported infeasible: so would the
        # SDP be, and neither status is a proof
        raise InfeasibleStatusError(f"the small SDP of the frequency cuts is infeasible "
                                    f"(Clarabel, status '{status}')", solver="clarabel",
                                    status=status)
    if status not in ("Solved", "AlmostSolved"):
        return None
    x = np.asarray(sol.x, dtype=float)
    return x if np.all(np.isfinite(x)) else None


def frequency_cutting_plane(stability: Callable[[SimpleNamespace, SimpleNamespace], object],
                            n: int, theta: dict[str, tuple[int, ...]],
                            residual: Callable[[SimpleNamespace], np.ndarray] | None = None,
                            *, linear: dict[str, float] | None = None,
                            lower: dict[str, float] | None = None,
                            options: SolverOptions | None = None, var: str = "X",
                            seed: int = 0) -> KYPSolution | None:
    """Minimise ``‖residual(θ)‖² + Σ linear[k] · Σ θ_k`` subject to (K.2) — the LMI
    ``stability`` with X eliminated — by cutting planes in frequency; ``None`` when the
    method does not apply or fails.

    Parameters
    ----------
    stability : callable
        ``(v, ops) -> F``, the LMI (K.1) as the problem states it (``aw.core.lmi.conditions``,
        ``aw.iqc.analysis``), with ``v.<var>`` the n × n symmetric variable and the other
        attributes of ``v`` those of ``theta``; evaluated in numpy only (at X = 0 and unit
        values of θ's entries for Q(θ), B(θ), R(θ); at X = e_j e_jᵀ for A and C, which must
        not depend on θ).
    n : int
        The size of X.
    theta : dict
        The shape of each other variable by name (a matrix, a vector, or ``()``).
    residual : callable, optional
        ``v -> array``, affine in θ (numpy): the quadratic part of the objective is the sum of
        its squared entries (``None``: no quadratic part).
    linear : dict, optional
        The coefficient of each named variable's entries in the objective's linear part.
    lower : dict, optional
        A lower bound on every entry of the named variables (e.g. γ_Δ ≥ δ, t ≥ 0).
    options : SolverOptions, optional
        Its strictness δ is imposed on (K.2) at every frequency (default
        ``SolverOptions()``); the small SDPs are solved by Clarabel whatever its solver.
    var : str, optional
        The name of X in ``stability``'s namespace (default ``"X"``; ``"P"`` for a P-form
        LMI, which has the shape (K.1) with A and C for Aᵀ and Bᵀ).
    seed : int, optional
        Seed of the random θ at which the shape and affinity are confirmed.

    Returns
    -------
    KYPSolution or None
        θ with ``sup_ω λmax T(ω, θ) ≤ −δ/2``; ``None`` when (K.1) has not the dual KYP shape
        with A, C free of θ, A is not Hurwitz, the residual is not affine, a small SDP is
        not solved, or the cuts do not converge within ``MAX_ROUNDS`` (none of which proves
        anything).

    Raises
    ------
    InfeasibleStatusError
        The small SDP at the frequencies cut so far is infeasible (a relaxation of (K.2):
        the SDP of (K.1) would be too; a status, not a proof, and without ``certify`` here).
    """
    options = SolverOptions() if options is None else options
    delta = options.delta
    sizes = _sizes(theta)
    p = sum(sizes)
    at = np.random.default_rng(seed).standard_normal(p)
    form = _stability_data(stability, n, theta, at, var)
    if residual is None:
        res = np.zeros((p + 1, 0))
    else:
        res = _affine(lambda flat: np.ravel(residual(SimpleNamespace(**_values(theta, flat)))),
                      p, at)
    if form is None or res is None:
        return None
    A, C = form.A, form.C
    if np.linalg.eigvals(A).real.max() >= 0:
        return None
    G, g = res[1:].T, res[0]                         # residual = G x + g
    P = 2.0 * G.T @ G
    q = 2.0 * G.T @ g
    starts = dict(zip(theta, np.cumsum([0] + sizes)[:-1], strict=True))
    size = dict(zip(theta, sizes, strict=True))
    for k, c in (linear or {}).items():
        q[starts[k]:starts[k] + size[k]] += c
    bounds = [(int(starts[k]) + i, float(lo)) for k, lo in (lower or {}).items()
              for i in range(size[k])]
    grid = frequency_grid(A, GRID_POINTS)
    psi = _psi_of(A, C)
    psi_grid = psi(grid)
    mags = np.abs(np.linalg.eigvals(A))
    band = np.logspace(np.log10(max(mags.min(), 1e-8)), np.log10(max(mags.max(), 1e-8)),
                       FIRST_CUT)
    coef = {np.inf: form.R.astype(complex)}          # ω = ∞: T = R
    coef.update(zip([0.0, *band.tolist()], form.T(psi(np.r_[0.0, band])), strict=True))
    cuts = {w: _cut(T, delta) for w, T in coef.items()}
    active = set(cuts)
    for rounds in range(1, MAX_ROUNDS + 1):
        x = _solve_small(P, q, [cuts[w] for w in sorted(active)], bounds)
        if x is None:
            return None
        num = form.at(x)
        lam = num.lam_max(psi_grid)
        Rv = sym(num.R[0])
        top = float(np.linalg.eigvalsh(Rv).max())
        sup = sup_over_frequency(lambda w, num=num: num.lam_max(psi(w)), grid, peaks=REFINE)
        worst, omega = (sup.value, sup.omega) if sup.value >= top else (top, np.inf)
        if worst <= -0.5 * delta:
            value = float(np.sum((G @ x + g) ** 2) + (q - 2.0 * G.T @ g) @ x)
            return KYPSolution(SimpleNamespace(**_values(theta, x)), value, -worst, omega,
                               rounds, len(active))
        # cuts far from active at x leave; ω = ∞ stays
        floor = -PRUNE * max(1.0, float(np.abs(Rv).max()))
        slack = {w: float(np.linalg.eigvalsh(sym(_embed(coef[w], x))).max()) for w in active}
        active = {w for w in active if not np.isfinite(w) or slack[w] >= floor}
        # the violated local maxima of the samples, largest first, and the refined supremum
        left, right = np.r_[-np.inf, lam[:-1]], np.r_[lam[1:], -np.inf]
        peaks = np.flatnonzero((lam >= left) & (lam >= right) & (lam > NEAR * floor))
        new = [float(grid[i]) for i in peaks[np.argsort(-lam[peaks])][:CUTS_PER_ROUND]]
        if np.isfinite(omega):
            new.append(float(omega))
        back = [w for w in dict.fromkeys(new) if w in cuts and w not in active]
        new = [w for w in dict.fromkeys(new) if w not in cuts]
        if not new and not back:
            return None  # violated only where a cut already is: the small SDP's inaccuracy
        for w, T in zip(new, form.T(psi(np.array(new))), strict=True):
            coef[w], cuts[w] = T, _cut(T, delta)
        active.update(new + back)
    return None


def _embed(T: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The real form of ``T(ω, θ)`` at θ = x from its coefficients ``(p + 1, k, k)``."""
    M = T[0] + np.tensordot(x, T[1:], 1)
    return np.block([[M.real, -M.imag], [M.imag, M.real]])


def solve_by_frequency(prob: LMIProblem, var: str, stability: Callable, theta: tuple[str, ...],
                       *, residual: Callable[[SimpleNamespace], np.ndarray] | None = None,
                       linear: dict[str, float] | None = None,
                       lower: dict[str, float] | None = None,
                       options: SolverOptions | None = None, skip: tuple[str, ...] = (),
                       ) -> Solution | None:
    """``prob`` solved by the frequency route, or ``None``: its variable ``var`` eliminated
    (``frequency_cutting_plane`` on its LMI ``stability`` over the variables ``theta``, with
    the objective ``‖residual‖² + linear``), then built from the Riccati equation of
    ``stability`` at the values found (``LMIProblem.construct``), and every inequality of
    ``prob`` but those named in ``skip`` re-checked at those values with the strictness of a
    constructed certificate (certificate solver ``"kyp"``, its time the route's).

    Parameters
    ----------
    prob : LMIProblem
        The problem, stated in full (its SDP is what the caller solves on ``None``).
    var : str
        The name of the symmetric variable of (K.1) (``"X"``, ``"P"``).
    stability : callable
        ``(v, ops) -> F``, the problem's LMI (K.1) as registered on ``prob``.
    theta : tuple of str
        The variables other than ``var`` that ``stability`` reads.
    residual, linear, lower : optional
        The objective and bounds, as for ``frequency_cutting_plane`` (they must be the
        problem's own: its objective with the skipped part eliminated).
    options : SolverOptions, optional
        Solver settings (default ``SolverOptions()``).
    skip : tuple of str, optional
        Inequalities of ``prob`` certified elsewhere (their variables get no value).

    Returns
    -------
    Solution or None
        The values of ``var`` and ``theta`` with their verified certificate; ``None`` when
        the route fails anywhere (which proves nothing).

    Raises
    ------
    InfeasibleStatusError
        The frequency cuts are infeasible (``frequency_cutting_plane``): as the SDP's status
        "infeasible", not a proof; its ``certify()`` is the Farkas certificate of ``prob``.
    """
    t0 = time.perf_counter()
    options = SolverOptions() if options is None else options
    n = getattr(prob.variables, var).shape[0]
    shapes = {k: getattr(prob.variables, k).shape for k in theta}
    try:
        found = frequency_cutting_plane(stability, n, shapes, residual, linear=linear,
                                        lower=lower, options=options, var=var)
    except InfeasibleStatusError as exc:
        raise InfeasibleStatusError(
            f"{prob.name}: infeasible (frequency route, Clarabel status '{exc.status}')",
            problem=prob.name,
            solver=exc.solver, status=exc.status,
            certify=lambda: prob.certify_infeasible(options)) from None
    if found is None:
        return None
    fixed = vars(found.values)
    px = LMIProblem(f"{prob.name}: {var} at the values of the frequency route")
    px.symmetric(var, n)
    px.add("stability LMI",
           lambda v, o: stability(SimpleNamespace(**{var: getattr(v, var)}, **fixed), o))
    sx = px.construct(options)
    if sx is None:
        return None
    strict = SolverOptions(options.solver, options.constructed_delta, options.attempts,
                           options.cache)
    return prob.recheck(SimpleNamespace(**{var: getattr(sx.values, var)}, **fixed), strict,
                        source="kyp", elapsed=time.perf_counter() - t0, skip=skip)


#: how a design's problem is solved: ``"frequency"`` — X eliminated by the KYP lemma and the
#: semi-infinite LMI in the gain solved by cutting planes (``aw.core.kyp``), X then
#: constructed from a Riccati equation and every LMI of the problem re-checked in numpy, the
#: SDP solved whenever any of that fails —, ``"sdp"``: the SDP in X and the gain together, or
#: ``"auto"`` (the default): the frequency route for a loop of ``AUTO_STATES`` states or more
SOLVE_ROUTES = ("auto", "frequency", "sdp")
#: from this many states of X on, ``"auto"`` takes the frequency route. Measured on the
#: random loops of ``benchmarks/bench_synthesis.py`` (``benchmarks/results_design_scaling.md``,
#: 2026-12-22): at 20 states the robust design's SDP takes 0.22 s and the route 0.94 s (the
#: nominal 0.16 and 0.10 s); at 40 the SDPs take 2.6 and 3.0 s, the route 0.23 and 0.94 s; at
#: 80, 56 and 62 s against 1.4 and 3.1 s. The SDP's cost grows like n⁶ per iteration, the
#: route's like n³. (Both are certified; at a flat optimum they return different gains of the
#: same certified bound, to the solvers' accuracy.)
AUTO_STATES = 40


def choose_route(solve_by: str, n: int, options: SolverOptions | None,
                 applies: bool = True) -> str:
    """The route a problem over an n × n X takes: the frequency route where it ``applies`` (the
    caller's problem has the shape the route solves) and the solver is Clarabel
    (``SolverOptions("scs")`` asks for SCS's SDP); ``"auto"`` takes it from ``AUTO_STATES``
    states on.

    Parameters
    ----------
    solve_by : str
        The route asked for (``SOLVE_ROUTES``).
    n : int
        The size of X (the loop's states).
    options : SolverOptions or None
        The solver settings (``None``: the defaults, Clarabel).
    applies : bool, optional
        Whether the route can solve the problem (default ``True``): a design in the Gramian
        H2 form, an L2 analysis of a sector or Popov multiplier.

    Returns
    -------
    str
        ``"frequency"`` or ``"sdp"``.

    Raises
    ------
    AWInputError
        ``solve_by`` is not one of ``SOLVE_ROUTES``.
    """
    if solve_by not in SOLVE_ROUTES:
        raise AWInputError(f"solve_by must be one of {', '.join(SOLVE_ROUTES)}, got "
                           f"{solve_by!r}")
    clarabel = options is None or options.solver == "clarabel"
    if solve_by == "auto":
        solve_by = "frequency" if n >= AUTO_STATES else "sdp"
    return solve_by if applies and clarabel else "sdp"


def solve_design(loop: AWLoop, prob: LMIProblem, options: SolverOptions | None,
                  solve_by: str, stability: Callable, theta: tuple[str, ...],
                  h2_lure_of: Callable[[SimpleNamespace], LureLoop], Qn: np.ndarray,
                  Rn: np.ndarray, c: tuple[float, float] = (0.0, 1.0)) -> Solution:
    """The design problem ``prob`` solved by its route (``SOLVE_ROUTES``); its objective is
    ``c1 γ_Δ + c2 γ_p²`` (``c = (0, 1)``: γ_p² alone, no γ_Δ), in the Gramian form.

    The frequency route minimises that objective with W eliminated
    (``h2_observability_factor``) over the variables ``theta`` subject to the LMI ``stability``
    with X eliminated (``aw.core.kyp.frequency_cutting_plane``), builds X from the Riccati
    equation of ``stability`` at the values found, and re-checks every inequality of
    ``prob`` but the H2 part's at them with the strictness of a constructed certificate
    (certificate solver ``"kyp"``; the solution then holds no W: the caller certifies the
    H2 bound of the gain, ``aw.core.synthesis``). Anything failing on that route — which
    proves nothing — leads to the SDP (``aw.core.loop.solve_on``).

    Parameters
    ----------
    loop : AWLoop
        The loop the problem is stated on (for the SDP's stiffness note).
    prob : LMIProblem
        The design problem, stated in full (its X, the variables ``theta``, the H2 part).
    options : SolverOptions or None
        Solver settings (``None``: the defaults).
    solve_by : str
        ``"frequency"`` or ``"sdp"`` (``choose_route``).
    stability : callable
        ``(v, ops) -> F``, the problem's stability LMI (K.1) as registered on ``prob``.
    theta : tuple of str
        The variables other than X that ``stability`` reads (the gain, γ_Δ, L̃).
    h2_lure_of : callable
        ``v -> LureLoop``, the loop whose H2 bound the objective holds.
    Qn, Rn : numpy.ndarray
        The weights of the H2 part as the problem states them.
    c : tuple of float, optional
        The objective's coefficients of γ_Δ and γ_p² (default ``(0, 1)``).

    Returns
    -------
    Solution
        The values and their verified certificate (solver ``"kyp"`` for the route: no W).

    Raises
    ------
    InfeasibleStatusError, NumericalTroubleError
        From the SDP, as ``aw.core.loop.solve_on``.
    """
    if solve_by == "frequency":
        c1, c2 = c
        shapes = {k: getattr(prob.variables, k).shape for k in theta}
        scalars = [k for k, shape in shapes.items() if shape == ()]
        # the observability Gramian's factor once: A and Cz do not depend on θ
        F = np.sqrt(c2) * h2_observability_factor(
            h2_lure_of(SimpleNamespace(**{k: np.zeros(s) for k, s in shapes.items()})), Qn)
        sol = solve_by_frequency(
            prob, "X", stability, theta, residual=lambda v: F @ h2_lure_of(v).B2 @ Rn,
            linear={k: c1 for k in scalars},
            lower={k: (SolverOptions() if options is None else options).delta
                   for k in scalars},
            options=options, skip=H2_GRAMIAN_INEQUALITIES)
        if sol is not None:
            return sol
    return solve_on(loop, prob, options)
