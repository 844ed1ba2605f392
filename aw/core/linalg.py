"""Small linear-algebra helpers shared by the package: input validation of matrices and
weights, the one Hurwitz check, and square-root balancing.

Balancing (book appendix, :ref:`app-balancing`): every figure an LMI certifies (κ*, γ, an
H2 bound) is invariant under a state transformation ``x = T x̃``, while interior-point
accuracy is not; the solvers therefore see balanced coordinates.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from aw.errors import AWInputError, DimensionError, NonFiniteError, UnstablePlantError

__all__ = ["GRAMIAN_FLOOR", "as_matrix", "as_vector", "balancing_transformation",
           "canonical_signs",
           "unit_scale",
           "require_continuous",
           "check_hurwitz", "format_eigenvalues", "sym", "weight_matrix"]

#: relative floor on the Gramians in ``balancing_transformation``.
GRAMIAN_FLOOR = 1e-8


def as_matrix(value: ArrayLike, name: str, shape: tuple[int | None, int | None] | None = None,
              ) -> np.ndarray:
    """Return ``value`` as a finite 2-D float array, or raise naming ``name``.

    ``shape`` entries that are not ``None`` are enforced.

    Parameters
    ----------
    value : array_like
        The matrix. A scalar becomes 1 × 1, a non-empty 1-D sequence one row (1 × k), an
        empty one 0 × 0.
    name : str
        How error messages name the quantity, e.g. ``"plant A"``.
    shape : tuple of (int or None), optional
        Required ``(rows, cols)``; ``None`` in either place (or for the whole tuple) leaves
        that size free.

    Returns
    -------
    numpy.ndarray
        A new 2-D float array with finite entries.

    Raises
    ------
    AWInputError
        ``value`` is not numeric.
    DimensionError
        ``value`` has more than two dimensions, or a size differs from ``shape``.
    NonFiniteError
        An entry is NaN or infinite (the message gives its index).

    Examples
    --------
    >>> as_matrix([1.0, 2.0], "B", (1, None)).shape
    (1, 2)
    >>> as_matrix([[1.0]], "A", (2, 2))
    Traceback (most recent call last):
    ...
    aw.errors.DimensionError: A has shape (1, 1); expected 2×2 (axis 0: 1 ≠ 2)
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


def as_vector(value: ArrayLike, name: str, length: int) -> np.ndarray:
    """``value`` as a 1-D float vector of ``length`` entries without NaN (±inf allowed).

    Parameters
    ----------
    value : array_like
        The entries; any shape, flattened in C order.
    name : str
        How error messages name the quantity, e.g. ``"saturation lower limit"``.
    length : int
        The required number of entries.

    Returns
    -------
    numpy.ndarray
        A new ``(length,)`` float array; ±inf entries are kept.

    Raises
    ------
    AWInputError
        ``value`` is not numeric.
    DimensionError
        ``value`` does not have ``length`` entries.
    NonFiniteError
        An entry is NaN.
    """
    try:
        arr = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise AWInputError(f"{name} is not a numeric vector: {exc}") from None
    if arr.size != length:
        raise DimensionError(f"{name} has {arr.size} entries; {length} are needed")
    if np.any(np.isnan(arr)):
        raise NonFiniteError(f"{name} contains NaN")
    return arr


def weight_matrix(value: ArrayLike | None, size: int, name: str) -> np.ndarray:
    """A symmetric positive-definite weight (Qc or Rc of eq. 13).

    ``None`` gives the identity; a vector gives ``diag(value)``; a matrix is checked to be
    symmetric positive definite.

    Parameters
    ----------
    value : array_like or None
        The weight: ``None`` (identity), a scalar c (``c I``), ``size`` diagonal entries, or
        a ``size`` × ``size`` symmetric positive-definite matrix.
    size : int
        The weight's dimension (n_c for Qc, m for Rc).
    name : str
        How error messages name the weight, e.g. ``"Qc"``.

    Returns
    -------
    numpy.ndarray
        The ``(size, size)`` symmetric positive-definite weight, as floats.

    Raises
    ------
    AWInputError
        The weight is not numeric, not symmetric (to 1e-12 relative) or not positive
        definite.
    DimensionError
        The vector or matrix does not have the size ``size``.
    NonFiniteError
        An entry is NaN or infinite.

    Examples
    --------
    >>> weight_matrix([1.0, 4.0], 2, "Rc").tolist()
    [[1.0, 0.0], [0.0, 4.0]]
    >>> weight_matrix(None, 2, "Qc").tolist()
    [[1.0, 0.0], [0.0, 1.0]]
    """
    if value is None:
        return np.eye(size)
    arr = np.array(value, dtype=float)
    if arr.ndim <= 1:
        vec = as_vector(arr, name, size) if arr.ndim == 1 else np.full(size, float(arr))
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


def format_eigenvalues(eigs: np.ndarray, limit: int = 6) -> str:
    """``a+bj, c-dj, …`` for an error message (at most ``limit`` values).

    Parameters
    ----------
    eigs : numpy.ndarray
        1-D array of (complex) eigenvalues, in the order they are to be listed.
    limit : int, optional
        The most values listed (default 6); the others are counted, ``(and k more)``.

    Returns
    -------
    str
        The values to four significant digits, comma-separated.

    Examples
    --------
    >>> format_eigenvalues(np.array([-1.0 + 2j, 0.5 + 0j]))
    '-1+2j, 0.5+0j'
    """
    listed = ", ".join(f"{z.real:.4g}{z.imag:+.4g}j" for z in eigs[:limit])
    more = f" (and {eigs.size - limit} more)" if eigs.size > limit else ""
    return listed + more


def check_hurwitz(A: np.ndarray, what: str, err: type[AWInputError] = UnstablePlantError,
                  ) -> np.ndarray:
    """The eigenvalues of A, or raise ``err`` naming ``what`` and every eigenvalue with
    Re ≥ 0. The one Hurwitz check of the package.

    Parameters
    ----------
    A : numpy.ndarray
        Square state matrix; an empty (0 × 0) one is Hurwitz.
    what : str
        How the message names A, e.g. ``"plant A"``.
    err : type of AWInputError, optional
        The exception raised when A is not Hurwitz (default ``UnstablePlantError``).

    Returns
    -------
    numpy.ndarray
        The eigenvalues of A (complex, in ``numpy.linalg.eigvals`` order; empty for an empty
        A), all with Re < 0.

    Raises
    ------
    UnstablePlantError
        (or ``err``) some eigenvalue has Re ≥ 0; the message lists them.

    Examples
    --------
    >>> check_hurwitz(np.array([[-1.0, 0.0], [0.0, -2.0]]), "A").real.tolist()
    [-1.0, -2.0]
    """
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return np.zeros(0, dtype=complex)
    eigs = np.linalg.eigvals(A)
    bad = eigs[eigs.real >= 0]
    if bad.size:
        raise err(f"{what} is not Hurwitz: eigenvalue(s) with Re ≥ 0: {format_eigenvalues(bad)}")
    return eigs


def sym(F):
    """Symmetric part ``(F + Fᵀ)/2`` for numpy arrays and cvxpy expressions.

    Parameters
    ----------
    F : numpy.ndarray or cvxpy.Expression
        A square matrix (anything with ``.T``, ``+`` and ``/``).

    Returns
    -------
    numpy.ndarray or cvxpy.Expression
        ``(F + Fᵀ)/2``, of the type of ``F``.
    """
    return (F + F.T) / 2


def balancing_transformation(A: np.ndarray, Bb: np.ndarray, Cb: np.ndarray,
                             ) -> tuple[np.ndarray, str]:
    """Square-root balancing ``x = T x̃`` of a stable ``(A, Bb, Cb)``: both Gramians become
    the diagonal of Hankel singular values, whatever the coordinates ``(A, Bb, Cb)`` are given
    in.

    Three steps, each free of the given state coordinates' units:

    1. a diagonal scaling ``D1`` balancing the rows and columns of A
       (``scipy.linalg.matrix_balance``), so that the Lyapunov equations are solved in
       well-scaled coordinates;
    2. a diagonal scaling ``D2`` equalising the diagonals of the two Gramians (exactly
       equivariant: a state scaled by d in the input is scaled back by 1/d here);
    3. square-root balancing of what remains, with a floor of ``GRAMIAN_FLOOR`` × ‖W‖₂ on
       each Gramian (an invariant of orthogonal changes) to keep T defined when some states
       are (nearly) uncontrollable or unobservable.

    Any invertible T leaves the LMIs' figures unchanged; this makes the problem the solver
    sees (nearly) the same whatever realisation the user gave. When step 3 is ill-posed
    (nearly singular Hankel singular values, or its own factor ill-conditioned) the diagonal
    scalings of steps 1–2 alone are returned.

    Parameters
    ----------
    A : numpy.ndarray
        (n, n) Hurwitz state matrix.
    Bb : numpy.ndarray
        (n, k) input matrix whose controllability Gramian is balanced.
    Cb : numpy.ndarray
        (q, n) output matrix whose observability Gramian is balanced.

    Returns
    -------
    T : (n, n) transformation, ``x = T x̃``.
    method : ``"square-root balancing"`` or ``"diagonal balancing"``.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    _, (d1, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    # coordinates x = D1 x1: D1⁻¹ A D1, D1⁻¹ Bb, Cb D1
    A1, B1, C1 = (A * d1[None, :]) / d1[:, None], Bb / d1[:, None], Cb * d1[None, :]
    D = d1.astype(float)
    try:
        Wc = scipy.linalg.solve_continuous_lyapunov(A1, -B1 @ B1.T)
        Wo = scipy.linalg.solve_continuous_lyapunov(A1.T, -C1.T @ C1)
        Wc, Wo = (Wc + Wc.T) / 2, (Wo + Wo.T) / 2
        dc, do = np.diag(Wc).copy(), np.diag(Wo).copy()
        if np.all(dc > 0) and np.all(do > 0) and np.all(np.isfinite(dc * do)):
            d2 = (dc / do) ** 0.25
            Wc = Wc / d2[:, None] / d2[None, :]
            Wo = Wo * d2[:, None] * d2[None, :]
            D = D * d2
        Wc = Wc + GRAMIAN_FLOOR * np.linalg.norm(Wc, 2) * np.eye(n)
        Wo = Wo + GRAMIAN_FLOOR * np.linalg.norm(Wo, 2) * np.eye(n)
        Lc = np.linalg.cholesky(Wc)
        Lo = np.linalg.cholesky(Wo)
        _, hsv, Vt = np.linalg.svd(Lo.T @ Lc)
        if hsv.min() <= 1e-12 * hsv.max():
            raise np.linalg.LinAlgError("nearly singular Hankel singular values")
        T3 = Lc @ Vt.T @ np.diag(hsv ** -0.5)
        if not np.all(np.isfinite(T3)) or np.linalg.cond(T3) > 1e12:
            raise np.linalg.LinAlgError("ill-conditioned balancing transformation")
        return D[:, None] * T3, "square-root balancing"
    except (np.linalg.LinAlgError, ValueError):
        return np.diag(D), "diagonal balancing"


def canonical_signs(A: np.ndarray, B: np.ndarray, C: np.ndarray,
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The realisation with each state's sign fixed: the largest entry of each row of B (the
    first of those within 1e-6 of it) is positive; a row of B that is zero is signed by its
    column of C the same way.

    A balanced realisation or an SVD fixes each state only up to its sign, and which sign
    comes out depends on the BLAS kernel's rounding; the transfer function, and every figure
    computed from it, does not. With the sign fixed, a gain on these states (the AW gain L)
    is the same on every machine.

    Parameters
    ----------
    A : numpy.ndarray
        (n, n) state matrix.
    B : numpy.ndarray
        (n, m) input matrix; its rows fix the signs.
    C : numpy.ndarray
        (p, n) output matrix; its columns fix the signs of states that B does not reach.

    Returns
    -------
    (A, B, C) : tuple of numpy.ndarray
        New float arrays ``(S A S, S B, C S)`` with ``S = diag(±1)``; the inputs are not
        modified. A state that neither B nor C reaches keeps its sign.

    Examples
    --------
    >>> A, B, C = np.array([[-1.0]]), np.array([[-2.0]]), np.array([[3.0]])
    >>> [M.item() for M in canonical_signs(A, B, C)]
    [-1.0, 2.0, -3.0]
    """
    A, B, C = (np.array(M, dtype=float) for M in (A, B, C))
    for i in range(A.shape[0]):
        row = B[i] if np.any(B[i]) else C[:, i]
        if not np.any(row):
            continue
        mag = np.abs(row)
        k = int(np.argmax(mag >= mag.max() * (1 - 1e-6)))
        if row[k] < 0:
            A[i, :] *= -1.0
            A[:, i] *= -1.0
            B[i] *= -1.0
            C[:, i] *= -1.0
    return A, B, C


def unit_scale(M: np.ndarray) -> tuple[np.ndarray, float]:
    """``(M / s, s)`` with ``s = ‖M‖₂`` (1 for a zero matrix).

    The H2 bound of (13) is homogeneous of degree one in each of Qc and Rc, so the solver is
    given unit-norm weights and the bound is multiplied back by ``s_Q s_R``: scaling a
    weight by c then scales the bound by c exactly and leaves the gain L unchanged, whatever
    the units of the weights (the strictness δ of the LMIs is absolute).

    Parameters
    ----------
    M : numpy.ndarray
        A matrix, e.g. the weight Qc or Rc.

    Returns
    -------
    (M / s, s) : tuple of (numpy.ndarray, float)
        The matrix of unit spectral norm and the norm ``s``; ``(M, 1.0)`` when M is empty,
        zero or its norm is not finite.

    Examples
    --------
    >>> Mn, s = unit_scale(np.diag([2.0, 1.0]))
    >>> Mn.tolist(), s
    ([[1.0, 0.0], [0.0, 0.5]], 2.0)
    """
    s = float(np.linalg.norm(M, 2)) if M.size else 0.0
    return (M / s, s) if s > 0 and np.isfinite(s) else (M, 1.0)


def require_continuous(sys: object, name: str) -> None:
    """Refuse a discrete-time system: the paper's conditions (the circle criterion (11), the
    KYP lemma behind (14) and (22)) are stated in continuous time, and a discrete-time
    (A, B, C, D) read as continuous would be designed silently wrong.

    Parameters
    ----------
    sys : object
        A system, e.g. a ``control.StateSpace``; its ``dt`` attribute (0 or ``None`` when
        absent or continuous) is what is checked.
    name : str
        How the message names the system, e.g. ``"the actuator"``.

    Raises
    ------
    AWInputError
        ``sys.dt`` is neither 0 nor ``None`` (a sampling time, or ``True`` for an unspecified
        one).
    """
    dt = getattr(sys, "dt", 0)
    if dt not in (0, None) and dt is not False:
        raise AWInputError(f"{name} is a discrete-time system (dt = {dt}); the paper's "
                           "conditions are continuous-time: give a continuous-time model "
                           "(dt = 0)")
