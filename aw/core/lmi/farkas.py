"""Certificates of infeasibility (theorem of alternatives, "Farkas") for an ``LMIProblem``.

A solver's status ``'infeasible'`` is not a proof. This module computes, on demand, a
certificate of infeasibility for the registered inequalities of an ``LMIProblem`` and
re-checks it in numpy from its multipliers alone; only a certificate that re-checks is taken
as proof (``aw.errors.InfeasibleStatusError``, the command line's exit 1).

The inequalities
----------------
Every *imposed* registered inequality (``Inequality`` with ``imposed=True``) is written as
``F_j(x) ≺ 0``: a matrix inequality by the symmetric part of its builder, a scalar one as a
1 × 1 block, a sense ``">0"`` negated. ``F_j(x) = F_j(0) + A_j x`` is affine in the stacked
coordinates ``x ∈ R^N`` of the variables: every entry of a full matrix, vector or scalar, and
of a symmetric variable its upper triangle, the coordinate of entry (i, k), i ≤ k, multiplying
``E_ik + E_ki``. Plain ``bound`` items and the objective are left out: a certificate for the
LMIs alone proves more (no point satisfies them, whatever the bounds).

The identity and the alternative
--------------------------------
For any symmetric multipliers Z_j, exactly,

    Σ_j ⟨F_j(x), Z_j⟩ = t + ⟨r, x⟩,   t = Σ_j ⟨F_j(0), Z_j⟩,   r_i = Σ_j ⟨A_j e_i, Z_j⟩.

If every Z_j ⪰ 0, r = 0 and t > 0, no x satisfies all ``F_j(x) ⪯ 0`` (each term on the left
would be ≤ 0) — not even the non-strict inequalities, let alone ``F_j(x) ≺ 0`` or the
``F_j(x) ⪯ −δ I`` a solver is given. Computed multipliers satisfy this only approximately.
Write ``Z_j = Z_j⁺ − Z_j⁻`` (its positive and negative spectral parts). If ``F_j(x) ⪯ 0``,
then ``⟨F_j(x), Z_j⁺⟩ ≤ 0`` and ``−⟨F_j(x), Z_j⁻⟩ ≤ ‖F_j(x)‖₂ tr Z_j⁻ ≤ (c_j + a_j ‖x‖₂)
tr Z_j⁻`` with ``c_j ≥ ‖F_j(0)‖₂`` (the Frobenius norm) and ``a_j = (Σ_i ‖A_j e_i‖_F²)^½ ≥``
the norm of ``x ↦ A_j x`` from ℓ2 to the spectral norm (Cauchy–Schwarz). A solution x of all
``F_j(x) ⪯ 0`` therefore has

    t − Σ_j c_j tr Z_j⁻  ≤  (‖r‖₂ + Σ_j a_j tr Z_j⁻) ‖x‖₂,

so **no** solution has ``‖x‖₂ < R = (t − Σ_j c_j tr Z_j⁻) / (‖r‖₂ + Σ_j a_j tr Z_j⁻)``
when the numerator is positive. The computed t, r and tr Z_j⁻ carry rounding errors, so each
is enlarged by a rounding allowance before R is formed: ``u_j = 100 n_j² ε`` per block of
size n_j (the bound ``n_j² ε ‖F‖_F ‖Z‖_F`` of a floating-point inner product of n_j × n_j
matrices, with the factor 100 of the package's re-check margins, ``aw.core.lmi.certificate``) times
``‖F_j(0)‖_F ‖Z_j‖_F`` for t, times ``(‖F_j(e_i)‖_F + ‖F_j(0)‖_F) ‖Z_j‖_F`` for r_i (the
difference ``F_j(e_i) − F_j(0)`` that stands for ``A_j e_i``), and ``u_j ‖Z_j‖_F`` added to
tr Z_j⁻ (the eigenvalues' rounding).

What is proved is the infeasibility of the *non-strict* inequalities (in a ball): a problem
that is infeasible only strictly — its closure feasible, as ``P ≻ 0, P ≺ 0`` at P = 0 — has
no certificate of this kind (t ≤ 0 for every admissible Z), and is reported as not proved.
The package's problems are normalised against that (``P ≻ I``, the −2I block of the circle
LMI).

The re-check (``recheck``) evaluates the builders in numpy (``NUMPY_OPS``) at x = 0 and at
every coordinate vector e_i — one evaluation per coordinate and block, nothing large stored —
and forms t, r, the negative parts from eigenvalues, c_j, a_j and R from the multipliers
only. The certificate is **accepted** when t exceeds its allowances (the numerator above is
positive) and ``R ≥ RADIUS_MIN``.

Why ``RADIUS_MIN = 1e6``: the package poses its problems in scaled units — balanced
coordinates, the loop's own unit of time, unit-norm weights, the AW gain over its gain scale
(``aw.core.loop.BalancedLoop``) — in which the data are of unit size. A solution that exists only
beyond ``‖x‖ = 1e6`` of those units would have entries a million times the data, where the
re-check's rounding level ``100 n ε ‖F‖`` reaches the margin δ/10 of the default strictness
δ = 1e-6 (at ``‖F‖ ≈ 5e6 / n``): the package could not certify such a solution in double
precision anyway, so "no solution with ‖x‖ < 1e6" is what "infeasible" can mean for it.
The message always states the R proved, so a reader can judge the claim.

Where the multipliers come from
-------------------------------
``farkas_certificate`` solves the margin problem, with the same builders on fresh cvxpy
variables and the same solver::

    minimise s   subject to   F_j(x) ⪯ s I  (all j),   s ≥ −1.

It is always feasible and bounded. Its Lagrange dual is ``maximise Σ_j ⟨F_j(0), Z_j⟩ − μ``
over ``Z_j ⪰ 0, μ ≥ 0`` with ``Σ_j A_j* Z_j = 0`` and ``Σ_j tr Z_j + μ = 1``; when the LMIs
are infeasible the optimal s* is positive, the bound s ≥ −1 is slack (μ = 0), and the dual
optimum is a certificate with ``Σ_j tr Z_j = 1`` and ``t = s*``. cvxpy's
``constraint.dual_value`` gives the Z_j; they are normalised to ``Σ_j tr Z_j = 1`` (any
positive factor leaves R unchanged) and then re-checked as above — the solver's answer is a
candidate, never a proof.

Examples
--------
>>> import numpy as np
>>> from aw.core.lmi import LMIProblem
>>> prob = LMIProblem("X > I and X < 0")
>>> prob.symmetric("X", 2)
>>> prob.add("X > I", lambda v, o: v.X - np.eye(2), ">0")
>>> prob.add("X < 0", lambda v, o: v.X, "<0")
>>> cert = farkas_certificate(prob)
>>> cert.accepted, round(cert.t, 6), cert.radius >= RADIUS_MIN
(True, 0.5, True)
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from types import SimpleNamespace
from typing import Protocol

import cvxpy as cp
import numpy as np

from aw.core.linalg import sym
from aw.core.lmi.certificate import check_matrix
from aw.core.lmi.inequality import CVXPY_OPS, NUMPY_OPS, Inequality
from aw.core.lmi.options import SolverOptions

__all__ = ["MARGIN_SETTINGS", "RADIUS_MIN", "ROUNDING_FACTOR", "InfeasibilityCertificate",
           "farkas_certificate", "recheck"]


class LMIProblem(Protocol):
    """What a certificate needs of an ``aw.core.lmi.problem.LMIProblem`` (that module builds on
    this one): its name, its variables, its registered inequalities, its plain bounds."""

    name: str

    @property
    def variables(self) -> SimpleNamespace: ...

    @property
    def inequalities(self) -> tuple[Inequality, ...]: ...

    @property
    def bound_count(self) -> int: ...



#: a certificate is accepted only when it excludes every solution with ‖x‖₂ below this, in
#: the problem's own (scaled) units (module docstring: why 1e6)
RADIUS_MIN = 1e6
#: the rounding allowance per block of size n is ROUNDING_FACTOR · n² · ε times the norms
ROUNDING_FACTOR = 100.0

_EPS = float(np.finfo(float).eps)
#: the solver settings the margin problem is tried with, in turn, per solver: tight
#: tolerances first (the duals are the certificate, and their residual bounds R), then the
#: solver's defaults (a tight solve may stop early without duals)
MARGIN_SETTINGS: dict[str, tuple[dict, ...]] = {
    "clarabel": ({"tol_feas": 1e-12, "tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12,
                  "tol_ktratio": 1e-10}, {}),
    "scs": ({"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 400_000},
            {"eps_abs": 1e-7, "eps_rel": 1e-7, "max_iters": 200_000}),
}


@dataclass(frozen=True, eq=False)
class InfeasibilityCertificate:
    """A candidate certificate of infeasibility and its numpy re-check (module docstring).

    Attributes
    ----------
    problem : the ``LMIProblem``'s name.
    solver : the solver that gave the multipliers.
    status : the margin problem's status (or why there is none).
    names : the imposed inequalities, in order, one multiplier each.
    multipliers : the symmetric Z_j (``Σ tr Z_j = 1`` as computed), empty when the margin
        problem gave none.
    t : ``Σ_j ⟨F_j(0), Z_j⟩`` (the margin s* of the LMIs, for normalised multipliers).
    residual : ‖r‖₂, the adjoint residual (without its rounding allowance).
    radius : R: no x with ‖x‖₂ < R satisfies every ``F_j(x) ⪯ 0`` (0 when nothing is
        proved; ``inf`` when the residual and its allowances vanish).
    negative : ``Σ_j tr Z_j⁻``, the multipliers' negative parts (from eigenvalues).
    rounding : the rounding allowance of t.
    coordinates : N, the number of scalar coordinates x.
    solve_time : seconds of the margin problem's solve.
    check_time : seconds of the numpy re-check.
    accepted : the re-check passed: t above its allowances and ``radius ≥ RADIUS_MIN``.
    reason : why it was not accepted ("" when accepted).
    point_eigenvalue : the largest eigenvalue of the F_j, re-evaluated in numpy at the margin
        problem's point x (``nan`` when there is none): evidence the other way.
    point_verified : that point satisfies every ``F_j(x) ≺ 0`` beyond the rounding level
        (``aw.core.lmi.certificate.check_matrix`` at strictness 0): the LMIs are then feasible,
        proved (without the plain bounds: see ``bounds``).
    bounds : how many plain bounds of the problem the certificate leaves out (a certificate
        proves the LMIs infeasible without them; a verified point satisfies the LMIs, not
        necessarily the bounds).
    """

    problem: str
    solver: str
    status: str
    names: tuple[str, ...] = ()
    multipliers: tuple[np.ndarray, ...] = field(default_factory=tuple, repr=False)
    t: float = float("nan")
    residual: float = float("nan")
    radius: float = 0.0
    negative: float = float("nan")
    rounding: float = float("nan")
    coordinates: int = 0
    solve_time: float = 0.0
    check_time: float = 0.0
    accepted: bool = False
    reason: str = ""
    point_eigenvalue: float = float("nan")
    point_verified: bool = False
    bounds: int = 0

    @property
    def time(self) -> float:
        """Seconds in all: the margin solve and the re-check.

        Returns
        -------
        float
            ``solve_time + check_time``.
        """
        return self.solve_time + self.check_time

    def recheck(self, problem: LMIProblem) -> InfeasibilityCertificate:
        """The numpy re-check of these multipliers against ``problem`` again (``recheck``).

        Parameters
        ----------
        problem : LMIProblem
            The problem the multipliers are for (its imposed inequalities, in order).

        Returns
        -------
        InfeasibilityCertificate
            A fresh re-check of ``multipliers``, with this certificate's solver, status and
            solve time.
        """
        return recheck(problem, self.multipliers, solver=self.solver, status=self.status,
                       solve_time=self.solve_time)

    def describe(self) -> str:
        """One line: what is proved, with its numbers (no numpy reprs).

        Returns
        -------
        str
            For an accepted certificate its t, ‖r‖, the radius proved, the solver and the
            time; otherwise why no certificate re-checks.
        """
        if not self.accepted:
            return f"no certificate of infeasibility re-checks ({self.reason})"
        ball = ("no solution at all" if not np.isfinite(self.radius)
                else f"no solution with ‖x‖ < {self.radius:.3g}")
        return (f"Farkas certificate re-checked in numpy (t = {self.t:.3g}, ‖r‖ = "
                f"{self.residual:.2g}, {ball}; solver {self.solver}, {self.time:.2g} s)")

    def as_dict(self) -> dict:
        """The numbers, JSON-ready (an infinite radius as ``None``).

        Returns
        -------
        dict
            The fields (times as ``solve_time_s`` and ``check_time_s``, the names as
            ``inequalities``; no multipliers), floats, ints, bools and strings only; a
            non-finite ``radius`` or ``point_eigenvalue`` as ``None``.
        """
        return {"problem": self.problem, "solver": self.solver, "status": self.status,
                "accepted": bool(self.accepted), "reason": self.reason, "t": float(self.t),
                "residual": float(self.residual),
                "radius": float(self.radius) if np.isfinite(self.radius) else None,
                "negative": float(self.negative), "rounding": float(self.rounding),
                "coordinates": int(self.coordinates), "solve_time_s": float(self.solve_time),
                "check_time_s": float(self.check_time), "inequalities": list(self.names),
                "point_eigenvalue": (float(self.point_eigenvalue)
                                     if np.isfinite(self.point_eigenvalue) else None),
                "point_verified": bool(self.point_verified), "bounds": int(self.bounds)}


# ---------------------------------------------------------------------------- the blocks


def _imposed(problem: LMIProblem) -> list[Inequality]:
    return [q for q in problem.inequalities if q.imposed]


def _numpy_block(ineq: Inequality, vals: SimpleNamespace) -> np.ndarray:
    """``F_j`` at numpy values, in the form ``F_j ≺ 0`` (symmetric part; ">0" negated)."""
    F = ineq.builder(vals, NUMPY_OPS)
    F = (np.asarray(F, dtype=float).reshape(1, 1) if ineq.scalar
         else sym(np.asarray(F, dtype=float)))
    return -F if ineq.sense == ">0" else F


def _coordinates(variables: SimpleNamespace,
                 ) -> Iterator[tuple[str, tuple[int, ...], tuple[int, ...] | None]]:
    """``(variable, index, mirrored index or None)`` for each scalar coordinate x_i."""
    for name, var in vars(variables).items():
        if var.attributes.get("symmetric"):
            n = var.shape[0]
            for i in range(n):
                for k in range(i, n):
                    yield name, (i, k), ((k, i) if k != i else None)
        else:
            for idx in np.ndindex(var.shape):
                yield name, idx, None


def _zeros(variables: SimpleNamespace) -> SimpleNamespace:
    return SimpleNamespace(**{k: np.zeros(v.shape) for k, v in vars(variables).items()})


# ---------------------------------------------------------------------------- re-check


def recheck(problem: LMIProblem, multipliers: Sequence[np.ndarray], *, solver: str = "",
            status: str = "", solve_time: float = 0.0) -> InfeasibilityCertificate:
    """Re-check multipliers Z_j as a certificate of infeasibility of ``problem``'s imposed
    inequalities, in numpy, from the Z_j only (module docstring).

    Parameters
    ----------
    problem : LMIProblem
        The problem whose imposed inequalities the Z_j are for.
    multipliers : sequence of numpy.ndarray
        One symmetric matrix per imposed inequality, in order, of its block's size (1 × 1
        for a scalar one; only the symmetric part counts).
    solver, status : str, optional
        The solver that gave the multipliers and its status (reported only).
    solve_time : float, optional
        Seconds the multipliers took (reported only).

    Returns
    -------
    InfeasibilityCertificate
        ``accepted``, or with the ``reason`` it was not (wrong count or size, non-finite
        entries, t not above its allowances, or a radius below ``RADIUS_MIN``).
    """
    t0 = time.perf_counter()
    ineqs = _imposed(problem)
    names = tuple(q.name for q in ineqs)
    base = {"problem": problem.name, "solver": solver, "status": status, "names": names,
            "solve_time": solve_time, "bounds": problem.bound_count}

    def reject(reason: str, **numbers: float) -> InfeasibilityCertificate:
        return InfeasibilityCertificate(**base, **numbers, check_time=time.perf_counter() - t0,
                                        reason=reason)

    if len(multipliers) != len(ineqs) or not ineqs:
        return reject(f"{len(multipliers)} multipliers for {len(ineqs)} imposed inequalities")
    vals = _zeros(problem.variables)
    F0 = [_numpy_block(q, vals) for q in ineqs]
    Z: list[np.ndarray] = []
    for z, f in zip(multipliers, F0, strict=True):
        z = np.asarray(z, dtype=float)
        if z.size != f.size or not np.all(np.isfinite(z)) or not np.all(np.isfinite(f)):
            return reject("a multiplier or the data are not finite or of the wrong size")
        Z.append(sym(z.reshape(f.shape)))
    base["multipliers"] = tuple(Z)
    u = [ROUNDING_FACTOR * f.shape[0] ** 2 * _EPS for f in F0]
    zf = [float(np.linalg.norm(z)) for z in Z]
    cf = [float(np.linalg.norm(f)) for f in F0]  # Frobenius ≥ spectral: c_j
    t = float(sum(np.sum(f * z) for f, z in zip(F0, Z, strict=True)))
    rounding = float(sum(uj * c * n for uj, c, n in zip(u, cf, zf, strict=True)))
    neg_eig = [float(np.sum(np.maximum(-np.linalg.eigvalsh(z), 0.0))) for z in Z]
    zneg = [ne + uj * n if n > 0 else 0.0 for ne, uj, n in zip(neg_eig, u, zf, strict=True)]
    active = [j for j, n in enumerate(zf) if n > 0]  # a zero multiplier adds nothing

    coords = list(_coordinates(problem.variables))
    r = np.zeros(len(coords))
    r_round = np.zeros(len(coords))
    a2 = np.zeros(len(ineqs))
    for i, (name, idx, mirror) in enumerate(coords):
        arr = getattr(vals, name)
        arr[idx] = 1.0
        if mirror is not None:
            arr[mirror] = 1.0
        for j in active:
            Fi = _numpy_block(ineqs[j], vals)
            D = Fi - F0[j]
            r[i] += float(np.sum(D * Z[j]))
            a2[j] += float(np.sum(D * D))
            r_round[i] += u[j] * (float(np.linalg.norm(Fi)) + cf[j]) * zf[j]
        arr[idx] = 0.0
        if mirror is not None:
            arr[mirror] = 0.0
    residual = float(np.linalg.norm(r))
    numbers = {"t": t, "residual": residual, "negative": float(sum(neg_eig)),
               "rounding": rounding, "coordinates": len(coords)}
    if not (np.isfinite(residual) and np.all(np.isfinite(a2))):
        return reject("the adjoint residual is not finite", **numbers)
    numerator = t - rounding - sum(zn * c for zn, c in zip(zneg, cf, strict=True))
    denominator = (residual + float(np.linalg.norm(r_round))
                   + sum(zn * float(np.sqrt(a)) for zn, a in zip(zneg, a2, strict=True)))
    if not numerator > 0:
        return reject(f"t = {t:.2g} does not exceed its allowances for rounding and for the "
                      f"multipliers' negative parts ({t - numerator:.1g})", **numbers)
    radius = numerator / denominator if denominator > 0 else float("inf")
    numbers["radius"] = radius
    if not radius >= RADIUS_MIN:
        return reject(f"t = {t:.2g} but the residual ‖r‖ = {residual:.2g} excludes solutions "
                      f"only with ‖x‖ < {radius:.2g}, below {RADIUS_MIN:.0e}", **numbers)
    return InfeasibilityCertificate(**base, **numbers, check_time=time.perf_counter() - t0,
                                    accepted=True)


# ---------------------------------------------------------------------------- the candidate


def _fresh(variables: SimpleNamespace) -> SimpleNamespace:
    """New cvxpy variables of the same shapes (the problem's own keep their values)."""
    out = SimpleNamespace()
    for name, var in vars(variables).items():
        sym_ = bool(var.attributes.get("symmetric"))
        setattr(out, name, cp.Variable(var.shape, symmetric=sym_, name=name) if sym_
                else cp.Variable(var.shape, name=name))
    return out


def farkas_certificate(problem: LMIProblem, options: SolverOptions | None = None,
                       ) -> InfeasibilityCertificate:
    """Solve the margin problem of ``problem``'s imposed inequalities, take its dual
    variables as multipliers and re-check them in numpy (module docstring).

    The margin problem is solved by the solver of ``options`` with tight tolerances first
    (its duals are the certificate: their residual bounds the radius R), then, when that
    gives no accepted certificate, with the solver's defaults (``MARGIN_SETTINGS``).

    Parameters
    ----------
    problem : LMIProblem
        The problem (its variables' values are left alone).
    options : SolverOptions, optional
        The solver settings; only ``options.solver`` is used (default ``SolverOptions()``).

    Returns
    -------
    InfeasibilityCertificate
        ``accepted`` when it re-checks; otherwise its ``reason`` (the margin problem
        failed, the LMIs look feasible — ``point_verified`` when the margin problem's point
        proves it —, or the residual is too large). Never raises for a solver's failure.
    """
    options = SolverOptions() if options is None else options
    ineqs = _imposed(problem)
    names = tuple(q.name for q in ineqs)
    if not ineqs:
        return InfeasibilityCertificate(problem.name, options.solver, "none", names,
                                        reason="no imposed inequality")
    v = _fresh(problem.variables)
    s = cp.Variable(name="farkas_margin")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            cons = []
            for q in ineqs:
                F = q.builder(v, CVXPY_OPS)
                if q.scalar:
                    cons.append((F if q.sense == "<0" else -F) <= s)
                else:
                    G = sym(F) if q.sense == "<0" else -sym(F)
                    cons.append(G << s * np.eye(G.shape[0]))
            prob = cp.Problem(cp.Minimize(s), [*cons, s >= -1.0])
        except (ValueError, OverflowError) as exc:
            return InfeasibilityCertificate(
                problem.name, options.solver, "failed", names,
                reason=f"the margin problem cannot be built ({_line(exc)})")
    tried: list[InfeasibilityCertificate] = []
    for settings in MARGIN_SETTINGS[options.solver]:
        cert = _solve_margin(problem, options.solver, prob, cons, s, v, ineqs, settings)
        if cert.accepted or cert.point_verified:
            return cert
        tried.append(cert)
    # the most telling: a re-check that got as far as a radius, else the first
    return max(tried, key=lambda c: (c.radius, np.isfinite(c.t)))


def _line(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


def _solve_margin(problem: LMIProblem, solver: str, prob: cp.Problem, cons: list,
                  s: cp.Variable, v: SimpleNamespace, ineqs: list[Inequality],
                  settings: dict) -> InfeasibilityCertificate:
    """One solve of the margin problem and the re-check of its duals (and of its point)."""
    names = tuple(q.name for q in ineqs)

    def none(status: str, reason: str, elapsed: float) -> InfeasibilityCertificate:
        return InfeasibilityCertificate(problem.name, solver, status, names,
                                        solve_time=elapsed, reason=reason,
                                        bounds=problem.bound_count)

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            prob.solve(solver=cp.CLARABEL if solver == "clarabel" else cp.SCS, **settings)
        except (KeyboardInterrupt, SystemExit):
            raise
        except BaseException as exc:  # noqa: BLE001 — a solver's failure or a Rust panic
            return none("failed", f"the margin problem failed: {_line(exc)}",
                        time.perf_counter() - t0)
    elapsed = time.perf_counter() - t0
    status = str(prob.status)
    duals = [c.dual_value for c in cons]
    if any(d is None for d in duals):
        return none(status, f"the margin problem gave no dual variables (status '{status}')",
                    elapsed)
    Z = [np.atleast_2d(np.asarray(d, dtype=float)) for d in duals]
    total = float(sum(np.trace(z) for z in Z))
    if not (np.isfinite(total) and total > 0):
        margin = float(s.value) if s.value is not None else float("nan")
        return _with_point(none(status, f"the margin problem's multipliers vanish (status "
                                f"'{status}', margin s = {margin:.2g})", elapsed), ineqs, v)
    cert = recheck(problem, [z / total for z in Z], solver=solver, status=status,
                   solve_time=elapsed)
    return _with_point(cert, ineqs, v)


def _with_point(cert: InfeasibilityCertificate, ineqs: list[Inequality],
                v: SimpleNamespace) -> InfeasibilityCertificate:
    """``cert`` with the numpy re-check of the margin problem's own point (the other side of
    the alternative: when every F_j ≺ 0 holds there, the LMIs are feasible)."""
    if cert.accepted:
        return cert
    # a variable in no imposed inequality (one of a bound or the objective only) has no value
    vals = SimpleNamespace(**{k: np.zeros(var.shape) if var.value is None
                              else np.array(var.value, dtype=float)
                              for k, var in vars(v).items()})
    if not all(np.all(np.isfinite(x)) for x in vars(vals).values()):
        return cert
    checks = [check_matrix(q.name, _numpy_block(q, vals), "<0", 0.0) for q in ineqs]
    value = max(c.value for c in checks)
    verified = all(c.passed for c in checks)
    reason = cert.reason
    if verified:
        reason = ("the LMIs" + (" without the plain bounds" if cert.bounds else "")
                  + " are feasible: at the margin problem's point every block's largest "
                  f"eigenvalue is at most {value:.2g}, re-checked in numpy")
    return replace(cert, point_eigenvalue=value, point_verified=verified, reason=reason)
