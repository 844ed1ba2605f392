"""Closed-loop assembly and validation: the matrices of eqs. (9), (12)–(13) and (16).

Sign conventions (NOTES §1). Plant ``ẋp = Ap xp + Bp up``, ``y = Cp xp``; controller on
``e = r − y``: ``ẋc = Ac xc + Bc e + L (up − uc)``, ``uc = Cc xc + Dc e``; ``up = sat(uc) =
uc − dz(uc)``. With ``x = [xp; xc]`` and ``r = 0``::

    ẋ = A x + (Bw + BL L) w1,   z1 = uc = C x,   w1 = dz(z1)              (9)
    A  = [[Ap − Bp Dc Cp, Bp Cc], [−Bc Cp, Ac]],   C = [−Dc Cp, Cc]
    Bw = −[Bp; 0],   BL = −[0; I]   so   Bw + BL L = −[Bp; L].

The performance channel of eqs. (12)–(13) is
``T_{zp,w1}(s) = Qc Cp_c (sI − A)⁻¹ (Bw + BL L) Rc`` with ``Cp_c = [0 I]`` (the paper writes
it ``C_p``; here ``Cp_c`` to keep it apart from the plant's output matrix).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from aw.errors import AWInputError, DimensionError, NonFiniteError, UnstablePlantError

__all__ = [
    "BalancedLoop",
    "LoopData",
    "balanced_loop",
    "balancing_transformation",
    "transform_loop",
    "Saturation",
    "assemble_loop",
    "as_matrix",
    "closed_loop_B",
    "mismatch_system",
    "weight_matrix",
]


def as_matrix(value: ArrayLike, name: str, shape: tuple[int | None, int | None] | None = None,
              ) -> np.ndarray:
    """Return ``value`` as a finite 2-D float array, or raise naming ``name``.

    ``shape`` entries that are not ``None`` are enforced.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise AWInputError(f"{name} is not a numeric matrix: {exc}") from None
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim == 1:
        arr = arr.reshape(1, -1) if arr.size else arr.reshape(0, 0)
    if arr.ndim != 2:
        raise DimensionError(f"{name} must be a matrix (2-D), got {arr.ndim} dimensions")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise NonFiniteError(f"{name} has a non-finite entry at {tuple(int(i) for i in bad)}")
    if shape is not None:
        for axis, (want, have) in enumerate(zip(shape, arr.shape, strict=True)):
            if want is not None and want != have:
                rows = "*" if shape[0] is None else shape[0]
                cols = "*" if shape[1] is None else shape[1]
                raise DimensionError(f"{name} has shape {arr.shape}; expected {rows}×{cols} "
                                     f"(axis {axis}: {have} ≠ {want})")
    return arr


def _as_vector(value: ArrayLike, name: str, length: int) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise AWInputError(f"{name} is not a numeric vector: {exc}") from None
    if arr.size != length:
        raise DimensionError(f"{name} has {arr.size} entries; the plant has {length} inputs")
    if np.any(np.isnan(arr)):
        raise NonFiniteError(f"{name} contains NaN")
    return arr


def weight_matrix(value: ArrayLike | None, size: int, name: str) -> np.ndarray:
    """A symmetric positive-definite weight (Qc or Rc of eq. 13).

    ``None`` gives the identity; a vector gives ``diag(value)``; a matrix is checked to be
    symmetric positive definite.
    """
    if value is None:
        return np.eye(size)
    arr = np.array(value, dtype=float)
    if arr.ndim <= 1:
        vec = _as_vector(arr, name, size) if arr.ndim == 1 else np.full(size, float(arr))
        if not np.all(np.isfinite(vec)):
            raise NonFiniteError(f"{name} has a non-finite entry")
        arr = np.diag(vec)
    arr = as_matrix(arr, name, (size, size))
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(arr).max())):
        raise AWInputError(f"{name} must be symmetric")
    eigs = np.linalg.eigvalsh(arr)
    if eigs.min() <= 0:
        raise AWInputError(
            f"{name} must be positive definite; its smallest eigenvalue is {eigs.min():.3g}"
        )
    return arr


@dataclass(frozen=True)
class Saturation:
    """Elementwise magnitude saturation ``sat(u)_i = min(max(u_i, lower_i), upper_i)``.

    The limits must contain 0 strictly (``lower < 0 < upper``): the dead-zone then lies in
    the sector [0, 1] whatever the asymmetry (NOTES §5).
    """

    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def from_limits(cls, lower: ArrayLike, upper: ArrayLike, m: int) -> Saturation:
        """Validate and build from the two limit vectors for ``m`` inputs."""
        lo = _as_vector(lower, "saturation lower limit", m)
        hi = _as_vector(upper, "saturation upper limit", m)
        for i in range(m):
            if not lo[i] < 0 < hi[i]:
                raise AWInputError(
                    f"saturation limits of input {i + 1} are [{lo[i]:g}, {hi[i]:g}]; they must "
                    "contain 0 strictly (lower < 0 < upper)"
                )
        return cls(lo, hi)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        return np.clip(u, self.lower, self.upper)


@dataclass(frozen=True)
class LoopData:
    """The validated closed loop of eq. (9) (without the AW gain, which enters B linearly).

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
        return self.Ap.shape[0]

    @property
    def n_controller(self) -> int:
        return self.Ac.shape[0]

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.Bp.shape[1]

    @property
    def p(self) -> int:
        return self.Cp.shape[0]

    def B(self, L: ArrayLike | None) -> np.ndarray:
        """``Bw + BL L = −[Bp; L]`` of eq. (9) for a numeric gain ``L`` (n_c × m)."""
        return closed_loop_B(self, self.gain(L))

    @cached_property
    def balanced(self) -> BalancedLoop:
        """The same loop in balanced state coordinates, for the LMI solvers.

        The LMIs and every figure they certify (κ*, γ, the H2 bound) are invariant under a
        state transformation ``x = T x̃`` (A → T⁻¹AT, B → T⁻¹B, C → CT, and the
        congruence X → T⁻¹XT⁻ᵀ), while interior-point accuracy is not: plant time constants
        far apart make the Lyapunov variables ill-conditioned. ``T`` balances the
        Gramians of the map from ``[w1, L-channel]`` (inputs ``[Bw, BL]``) to ``[z1; xc]``
        (outputs ``[C; Cp_c]``), by the square-root method; when a Gramian is singular it
        falls back to a diagonal (row/column-norm) balancing of A.
        """
        return balanced_loop(self)

    def gain(self, L: ArrayLike | None) -> np.ndarray:
        """Validate an AW gain: ``None`` means ``L = 0`` (no anti-windup)."""
        if L is None:
            return np.zeros((self.n_controller, self.m))
        return as_matrix(L, "AW gain L", (self.n_controller, self.m))


def closed_loop_B(loop: LoopData, L: np.ndarray) -> np.ndarray:
    """``Bw + BL L`` of eq. (9); works for numpy arrays and cvxpy expressions alike."""
    return loop.Bw + loop.BL @ L


def _statespace_matrices(sys: control.StateSpace | Sequence[ArrayLike], name: str,
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(sys, control.StateSpace):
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


def _check_hurwitz(A: np.ndarray, what: str, err: type[AWInputError]) -> None:
    if A.size == 0:
        return
    eigs = np.linalg.eigvals(A)
    bad = eigs[eigs.real >= 0]
    if bad.size:
        listed = ", ".join(f"{z.real:.4g}{z.imag:+.4g}j" for z in bad[:6])
        more = f" (and {bad.size - 6} more)" if bad.size > 6 else ""
        raise err(f"{what} is not Hurwitz: eigenvalue(s) with Re ≥ 0: {listed}{more}")


def assemble_loop(plant: control.StateSpace | Sequence[ArrayLike],
                  controller: control.StateSpace | Sequence[ArrayLike], *,
                  sector: ArrayLike | None = None,
                  saturation: tuple[ArrayLike, ArrayLike] | None = None) -> LoopData:
    """Validate plant and controller and build the closed loop of eq. (9).

    Parameters
    ----------
    plant : the stable plant P of eq. (1), ``(Ap, Bp, Cp, Dp)`` with ``Dp = 0``.
    controller : the linear controller of eq. (2) acting on ``e = r − y``.
    sector : K_κ of eq. (10), m × m diagonal with entries in (0, 1]; default I.
    saturation : ``(lower, upper)`` limit vectors, optional.

    Raises
    ------
    UnstablePlantError : the plant is not Hurwitz (naming the eigenvalues), or the
        controller does not stabilise the unsaturated loop.
    DimensionError, NonFiniteError, AWInputError : malformed data.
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
    _check_hurwitz(Ap, "plant A (the paper assumes a stable plant, Section II)",
                   UnstablePlantError)
    n_c = Ac.shape[0]
    A = np.block([[Ap - Bp @ Dc @ Cp, Bp @ Cc], [-Bc @ Cp, Ac]])
    C = np.hstack([-Dc @ Cp, Cc])
    _check_hurwitz(A, "the unsaturated closed loop (the controller must stabilise the plant)",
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
    return LoopData(Ap=Ap, Bp=Bp, Cp=Cp, Ac=Ac, Bc=Bc, Cc=Cc, Dc=Dc, A=A, C=C, Bw=Bw, BL=BL,
                    Cp_c=Cp_c, sector=K, saturation=sat)


def mismatch_system(loop: LoopData, L: ArrayLike | None, Qc: ArrayLike | None = None,
                    Rc: ArrayLike | None = None) -> control.StateSpace:
    """``T_{zp,w1}(s) = Qc Cp_c (sI − A)⁻¹ (Bw + BL L) Rc`` of eq. (13) as a state-space system.

    It maps the dead-zone output w1 to the weighted controller-state mismatch z_p of eq. (12).
    """
    Qc_m = weight_matrix(Qc, loop.n_controller, "Qc")
    Rc_m = weight_matrix(Rc, loop.m, "Rc")
    B = loop.B(L) @ Rc_m
    return control.ss(loop.A, B, Qc_m @ loop.Cp_c, np.zeros((loop.n_controller, loop.m)))


@dataclass(frozen=True)
class BalancedLoop:
    """A loop in balanced coordinates ``x = T x̃`` with the conditioning of the change."""

    loop: LoopData
    T: np.ndarray
    method: str

    @property
    def condition_T(self) -> float:
        return float(np.linalg.cond(self.T))


def transform_loop(loop: LoopData, T: np.ndarray) -> LoopData:
    """The loop in coordinates ``x = T x̃`` (the AW gain L is unchanged)."""
    Ti = np.linalg.inv(T)
    return replace(loop, A=Ti @ loop.A @ T, C=loop.C @ T, Bw=Ti @ loop.Bw, BL=Ti @ loop.BL,
                   Cp_c=loop.Cp_c @ T)


#: relative floor on the Gramians in ``balancing_transformation``.
GRAMIAN_FLOOR = 1e-8


def balancing_transformation(A: np.ndarray, Bb: np.ndarray, Cb: np.ndarray,
                             ) -> tuple[np.ndarray, str]:
    """Square-root balancing ``x = T x̃`` of a stable ``(A, Bb, Cb)``: both Gramians become
    the diagonal of Hankel singular values. Falls back to a diagonal (row/column-norm)
    balancing of A when a Gramian is (nearly) singular or T is ill-conditioned."""
    try:
        Wc = scipy.linalg.solve_continuous_lyapunov(A, -Bb @ Bb.T)
        Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -Cb.T @ Cb)
        # A floor of GRAMIAN_FLOOR × the largest eigenvalue keeps T well-defined when some
        # states are (nearly) uncontrollable or unobservable; any invertible T leaves the
        # LMIs' figures unchanged, so this only bounds cond(T).
        Wc = (Wc + Wc.T) / 2 + GRAMIAN_FLOOR * np.abs(Wc).max() * np.eye(A.shape[0])
        Wo = (Wo + Wo.T) / 2 + GRAMIAN_FLOOR * np.abs(Wo).max() * np.eye(A.shape[0])
        Lc = np.linalg.cholesky(Wc)
        Lo = np.linalg.cholesky(Wo)
        _, hsv, Vt = np.linalg.svd(Lo.T @ Lc)
        if hsv.min() <= 1e-12 * hsv.max():
            raise np.linalg.LinAlgError("nearly singular Hankel singular values")
        T = Lc @ Vt.T @ np.diag(hsv ** -0.5)
        if not np.all(np.isfinite(T)) or np.linalg.cond(T) > 1e12:
            raise np.linalg.LinAlgError("ill-conditioned balancing transformation")
        return T, "square-root balancing"
    except (np.linalg.LinAlgError, ValueError):
        _, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
        return np.diag(scale), "diagonal balancing of A"


def balanced_loop(loop: LoopData) -> BalancedLoop:
    """Square-root balancing of ``(A, [Bw, BL], [C; Cp_c])``; see ``LoopData.balanced``."""
    T, method = balancing_transformation(loop.A, np.hstack([loop.Bw, loop.BL]),
                                         np.vstack([loop.C, loop.Cp_c]))
    return BalancedLoop(transform_loop(loop, T), T, method)
