"""Mixed-sensitivity H∞ design with exact integral action, and a well-conditioned realisation.

Used for the engine test bench's "unconstrained H∞-controller of order 20 with integral
action" (Section VII.A); the bench-specific weights and checks are in ``aw.bench.controller``.
The machinery itself is generic. Sign conventions as in the book appendix,
:ref:`app-signs`: the controller acts on e = r − y and returns u_c (no sign flip):
u_c = K(s) e.

Design (``mixed_sensitivity``): the generalised plant

    w = [r; d],  z = [W1 e; W2 u],  v = e = r − G (u + Wd d)

bounds W1 S (tracking), W2 K S (control effort) and, through the input-disturbance channel
``d`` (weight Wd), also W1 S G Wd and W2 T_i Wd; the latter keeps the controller from
cancelling the slow stable plant pole (an S/KS design alone leaves the closed loop with the
plant's rigid-body pole at about −0.11 rad/s). W1 is integrator-like, W1(s) = (s/M + ω_b) /
(s + ω_b A) with A ≪ 1, so the central controller carries W1's poles at −ω_b A; those are
replaced by exact integrators afterwards (``exact_integrators``), which leaves K(jω) unchanged
for ω ≫ ω_b A and makes the steady-state error to steps exactly 0.

Numerics (book appendix, :ref:`app-balancing`): the optimal γ is found by bisection on SLICOT
SB10FD (``slycot.sb10fd``; python-control's ``hinfsyn`` wraps the sibling routine SB10AD) with
the admissibility test of SB10AD (the central controller stabilises the generalised plant);
``control.hinfsyn`` gives the same γ_opt (checked in the tests) but its γ iteration takes
seconds. The controller is then computed at the suboptimal level γ = factor · γ_opt, because
controllers at γ ≈ γ_opt have poles near −1e4…−1e8 and huge entries. The stable part is put
into a balanced realisation (``control.balred``, square-root method, full order) and modes
faster than a threshold are residualised (DC gain kept: K_f(s) ≈ D_f − C_f A_f⁻¹ B_f); the
integrator block is kept exact and in its own coordinates, scaled by the SVD of its residue
R = C_i B_i (B_i = Σ^½ Vᵀ, C_i = U Σ^½) so that B and C have comparable size.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from aw.core.linalg import canonical_signs, check_hurwitz
from aw.core.loop import closed_loop_matrices
from aw.errors import AWInputError, UnstablePlantError

__all__ = ["HinfDesign", "PostProcessed", "exact_integrators", "generalised_plant",
           "mixed_sensitivity", "optimal_gamma", "split_modes", "tracking_loop"]


@dataclass(frozen=True, eq=False)
class HinfDesign:
    """Result of ``mixed_sensitivity``.

    Attributes
    ----------
    K : control.StateSpace
        The raw central controller of SB10FD (u = K e), before post-processing.
    gamma_opt : float
        The (near-)optimal γ (SB10AD's criterion, ``optimal_gamma``).
    gamma : float
        The γ at which K was computed (γ_factor · γ_opt).
    rcond : numpy.ndarray
        SB10FD reciprocal condition estimates.
    P : control.StateSpace
        The generalised plant (inputs [r, d, u], outputs [z1, z2, e]).
    """

    K: control.StateSpace
    gamma_opt: float
    gamma: float
    rcond: np.ndarray
    P: control.StateSpace


def _as_ss(w: control.StateSpace | control.TransferFunction | np.ndarray, n: int
           ) -> control.StateSpace:
    if isinstance(w, control.TransferFunction | control.StateSpace):
        return control.ss(w)
    return control.ss(np.zeros((0, 0)), np.zeros((0, n)), np.zeros((n, 0)),
                      np.asarray(w, dtype=float).reshape(n, n))


def generalised_plant(G: control.StateSpace, W1: control.StateSpace, W2: control.StateSpace,
                      Wd: np.ndarray) -> control.StateSpace:
    """The generalised plant of the module docstring (states [x_G, x_W1, x_W2]), wired by
    ``control.interconnect`` from G, W1, W2, Wd and the junctions e = r − y, v = u + Wd d.

    Parameters
    ----------
    G : control.StateSpace
        The plant, p outputs, m inputs, D = 0.
    W1 : control.StateSpace
        Sensitivity weight, p × p (a static matrix is accepted too).
    W2 : control.StateSpace
        Control-effort weight, m × m (a static matrix is accepted too).
    Wd : numpy.ndarray
        Static input-disturbance weight, m × m.

    Returns
    -------
    control.StateSpace
        Inputs ``[r (p), d (m), u (m)]``, outputs ``[W1 e (p), W2 u (m), e (p)]``.

    Raises
    ------
    AWInputError
        G has a feedthrough, or the weights have the wrong size.
    """
    G = control.ss(G)
    p, m = G.noutputs, G.ninputs
    if np.any(np.asarray(G.D) != 0):
        raise AWInputError("generalised_plant: the plant must be strictly proper (D = 0)")
    W1, W2 = _as_ss(W1, p), _as_ss(W2, m)
    if (W1.ninputs, W2.ninputs) != (p, m):
        raise AWInputError("generalised_plant: W1 must be p×p and W2 m×m")
    Wd = np.asarray(Wd, dtype=float).reshape(m, m)

    def names(base: str, k: int) -> list[str]:
        return [f"{base}[{i}]" for i in range(k)]

    q1, q2 = W1.noutputs, W2.noutputs
    blocks = [
        control.ss(G.A, G.B, G.C, G.D, inputs=names("v", m), outputs=names("y", p), name="G"),
        control.ss(W1.A, W1.B, W1.C, W1.D, inputs=names("e", p), outputs=names("z1", q1),
                   name="W1"),
        control.ss(W2.A, W2.B, W2.C, W2.D, inputs=names("u", m), outputs=names("z2", q2),
                   name="W2"),
        control.ss(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((m, 0)), Wd,
                   inputs=names("d", m), outputs=names("dw", m), name="Wd"),
        control.summing_junction(inputs=["r", "-y"], outputs="e", dimension=p, name="e=r-y"),
        control.summing_junction(inputs=["u", "dw"], outputs="v", dimension=m, name="v=u+Wd d"),
    ]
    P = control.interconnect(blocks, inplist=names("r", p) + names("d", m) + names("u", m),
                             outlist=names("z1", q1) + names("z2", q2) + names("e", p))
    return control.ss(P.A, P.B, P.C, P.D)


def _sb10fd(P: control.StateSpace, nmeas: int, ncon: int, gamma: float):
    import slycot

    n, nin, nout = P.nstates, P.ninputs, P.noutputs
    return slycot.sb10fd(n, nin, nout, ncon, nmeas, gamma, np.asarray(P.A),
                         np.asarray(P.B), np.asarray(P.C), np.asarray(P.D))


def _admissible(P: control.StateSpace, nmeas: int, ncon: int, gamma: float) -> bool:
    """SB10FD finds a central controller at ``gamma`` and it stabilises P (D22 = 0)."""
    from slycot.exceptions import SlycotError

    try:
        Ak, Bk, Ck, Dk, _ = _sb10fd(P, nmeas, ncon, gamma)
    except (SlycotError, ValueError, np.linalg.LinAlgError):
        return False
    A, B, C = np.asarray(P.A), np.asarray(P.B), np.asarray(P.C)
    B2, C2 = B[:, -ncon:], C[-nmeas:, :]
    # P's measurement is v = +C2 x (the generalised plant already contains e = r − y), so the
    # loop is eq. (9)'s assembly with Cp = −C2: [[A + B2 Dk C2, B2 Ck], [Bk C2, Ak]]
    Acl, _ = closed_loop_matrices(A, B2, -C2, Ak, Bk, Ck, Dk)
    if not np.all(np.isfinite(Acl)):
        return False
    try:
        check_hurwitz(Acl, "the closed loop of the candidate H∞ controller")
    except UnstablePlantError:
        return False
    return True


def optimal_gamma(P: control.StateSpace, nmeas: int, ncon: int, rtol: float = 1e-5,
                  gamma_max: float = 1e6) -> float:
    """γ_opt by bisection: the smallest γ at which SB10FD's central controller stabilises P.

    This is SB10AD's criterion (``control.hinfsyn``: "decrease γ until the closed loop leaves
    stability") at a fraction of its cost (SB10FD takes milliseconds, SB10AD seconds here).

    Parameters
    ----------
    P : control.StateSpace
        Generalised plant; its last ``nmeas`` outputs are measured, its last ``ncon`` inputs
        are the control.
    nmeas, ncon : int
        Number of measurements and controls.
    rtol : float
        Relative width of the final bracket.
    gamma_max : float
        Give up above this γ.

    Returns
    -------
    float
        The upper end of the final bracket (admissible).

    Raises
    ------
    AWInputError
        No admissible controller up to ``gamma_max``.
    """
    hi = 1.0
    while not _admissible(P, nmeas, ncon, hi):
        hi *= 2.0
        if hi > gamma_max:
            raise AWInputError(f"optimal_gamma: no admissible controller up to γ = {gamma_max}")
    lo = 0.0
    if hi == 1.0:
        lo = 0.5
        while _admissible(P, nmeas, ncon, lo) and lo > 1e-9:
            hi, lo = lo, lo / 2.0
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _admissible(P, nmeas, ncon, mid) else (mid, hi)
    return float(hi)


def mixed_sensitivity(G: control.StateSpace, W1: control.StateSpace, W2: control.StateSpace,
                      Wd: np.ndarray, gamma_factor: float = 1.1) -> HinfDesign:
    """H∞ design on ``generalised_plant``: γ_opt by ``optimal_gamma`` (the criterion of
    ``control.hinfsyn``), K by SB10FD at γ = gamma_factor · γ_opt (suboptimal, well
    conditioned; see the module docstring).

    Parameters
    ----------
    G, W1, W2, Wd
        As for ``generalised_plant``.
    gamma_factor : float
        γ / γ_opt, >= 1.

    Returns
    -------
    HinfDesign

    Raises
    ------
    AWInputError
        ``gamma_factor`` < 1, or no stabilising controller at γ.
    """
    if gamma_factor < 1.0:
        raise AWInputError(f"gamma_factor must be >= 1, got {gamma_factor}")
    P = generalised_plant(G, W1, W2, Wd)
    p, m = G.noutputs, G.ninputs
    gamma_opt = optimal_gamma(P, p, m)
    gamma = float(gamma_factor * gamma_opt)
    if not _admissible(P, p, m, gamma):
        raise AWInputError(f"mixed_sensitivity: no stabilising controller at γ = {gamma:.4g}")
    Ak, Bk, Ck, Dk, rcond = _sb10fd(P, p, m, gamma)
    K = control.ss(Ak, Bk, Ck, Dk)
    return HinfDesign(K=K, gamma_opt=float(gamma_opt), gamma=gamma,
                      rcond=np.asarray(rcond), P=P)


def split_modes(A: np.ndarray, B: np.ndarray, C: np.ndarray, select
                ) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """Block-diagonalise (A, B, C) into the modes where ``select(λ)`` holds and the rest.

    Ordered real Schur form, then a Sylvester equation removes the coupling block.

    Parameters
    ----------
    A, B, C : numpy.ndarray
        A realisation (real).
    select : callable
        ``select(λ: complex) -> bool``, True for the modes of the first block (must not
        split a complex-conjugate pair).

    Returns
    -------
    tuple
        ``((A1, B1, C1), (A2, B2, C2))`` with C (sI − A)⁻¹ B = C1 (sI − A1)⁻¹ B1 +
        C2 (sI − A2)⁻¹ B2.
    """
    T, Z, k = scipy.linalg.schur(A, output="real",
                                 sort=lambda re, im: bool(select(complex(re, im))))
    n = A.shape[0]
    X = scipy.linalg.solve_sylvester(T[:k, :k], -T[k:, k:], -T[:k, k:])
    W = Z @ np.block([[np.eye(k), X], [np.zeros((n - k, k)), np.eye(n - k)]])
    Winv = np.block([[np.eye(k), -X], [np.zeros((n - k, k)), np.eye(n - k)]]) @ Z.T
    Bt, Ct = Winv @ B, C @ W
    return (T[:k, :k], Bt[:k], Ct[:, :k]), (T[k:, k:], Bt[k:], Ct[:, k:])


@dataclass(frozen=True, eq=False)
class PostProcessed:
    """The controller after ``exact_integrators``: states [integrators (n_int); balanced].

    Attributes
    ----------
    K : control.StateSpace
        The controller.
    n_integrators : int
        Number of exact integrators (the first states).
    replaced_poles : numpy.ndarray
        The near-integrator poles of the raw design that became exact zeros.
    n_residualised : int
        How many fast modes were residualised.
    stable_part : control.StateSpace
        The balanced stable part (A nonsingular), D = 0.
    """

    K: control.StateSpace
    n_integrators: int
    replaced_poles: np.ndarray
    n_residualised: int
    stable_part: control.StateSpace


def exact_integrators(K: control.StateSpace, n_integrators: int, slow: float,
                      fast: float = 1e4) -> PostProcessed:
    """Replace the ``n_integrators`` poles with |λ| < ``slow`` by exact integrators, residualise
    modes with |λ| > ``fast`` (DC matched), balance the remaining stable part.

    Parameters
    ----------
    K : control.StateSpace
        The raw controller.
    n_integrators : int
        How many slow poles to make exact integrators.
    slow : float
        Poles with |λ| below this [rad/s] are the near-integrators.
    fast : float
        Modes with |λ| above this [rad/s] are residualised.

    Returns
    -------
    PostProcessed

    Raises
    ------
    AWInputError
        The number of slow poles is not ``n_integrators``.
    UnstablePlantError
        The remaining part has a pole with Re ≥ 0 (an unstable central controller is not
        expected for a stable plant and is not supported here).
    """
    A, B, C, D = (np.asarray(M, dtype=float) for M in (K.A, K.B, K.C, K.D))
    eig = np.linalg.eigvals(A)
    n_slow = int(np.sum(np.abs(eig) < slow))
    if n_slow != n_integrators:
        raise AWInputError(
            f"exact_integrators: expected {n_integrators} poles with |λ| < {slow}, found "
            f"{n_slow}: {np.sort_complex(eig[np.abs(eig) < 10 * slow])}")
    (A1, B1, C1), (A2, B2, C2) = split_modes(A, B, C, lambda lam: abs(lam) < slow)
    replaced = np.linalg.eigvals(A1)
    # integrator block: C1 (sI - 0)^-1 B1 = R / s with R = C1 B1; split R by its SVD
    U, s, Vt = np.linalg.svd(C1 @ B1)
    Ci, Bi = U * np.sqrt(s), np.sqrt(s)[:, None] * Vt
    D = D.copy()
    n_res = 0
    if np.any(np.abs(np.linalg.eigvals(A2)) > fast):
        (Af, Bf, Cf), (A2, B2, C2) = split_modes(A2, B2, C2, lambda lam: abs(lam) > fast)
        D = D - Cf @ np.linalg.solve(Af, Bf)
        n_res = Af.shape[0]
    check_hurwitz(A2, "exact_integrators: the controller's non-integrator part")
    Ks = control.balred(control.ss(A2, B2, C2, np.zeros_like(D)), orders=A2.shape[0])
    nb = Ks.nstates
    Ab = np.zeros((n_integrators + nb, n_integrators + nb))
    Ab[n_integrators:, n_integrators:] = Ks.A
    # the SVD and the balancing fix each state up to its sign only: fix the signs, so that
    # the controller's coordinates — and a gain on them — are the same under every BLAS kernel
    Kn = control.ss(*canonical_signs(Ab, np.vstack([Bi, Ks.B]), np.hstack([Ci, Ks.C])), D)
    return PostProcessed(K=Kn, n_integrators=n_integrators, replaced_poles=replaced,
                         n_residualised=n_res,
                         stable_part=control.ss(Ks.A, Ks.B, Ks.C, np.zeros_like(D)))


def tracking_loop(Ap: np.ndarray, Bp: np.ndarray, Cp: np.ndarray, K: control.StateSpace
                  ) -> control.StateSpace:
    """The tracking loop T(s) = G K (I + G K)⁻¹ from r to y (no saturation).

    Parameters
    ----------
    Ap, Bp, Cp : numpy.ndarray
        The strictly proper plant G.
    K : control.StateSpace
        The controller on e = r − y.

    Returns
    -------
    control.StateSpace
        T on the states [x_p; x_c]; its A is ``aw.core.loop.closed_loop_matrices``' A.
    """
    Ac, Bc, Cc, Dc = (np.asarray(M) for M in (K.A, K.B, K.C, K.D))
    A, _ = closed_loop_matrices(Ap, Bp, Cp, Ac, Bc, Cc, Dc)
    B = np.vstack([Bp @ Dc, Bc])
    C = np.hstack([Cp, np.zeros((Cp.shape[0], K.nstates))])
    return control.ss(A, B, C, np.zeros((Cp.shape[0], Cp.shape[0])))
