"""The general Lur'e system of the IQC analysis and its file LURE.json, as the package's one
Lur'e type ``aw.core.lure.LureLoop``.

``M = (A, B, C, D)`` maps the inputs ``[w; f]`` to the outputs ``[v; z]``::

    ẋ = A x + Bw w + Bf f,
    v = Cv x + Dvw w + Dvf f,     w = φ(v),
    z = Cz x + Dzw w + Dzf f,

the first ``n_w`` inputs being w and the first ``n_w`` outputs v. φ acts channel by channel
(``repeated=False``: φ = diag(φ₁, …, φ_n), the decentralised saturation's dead-zone) or is
one scalar function repeated on every channel (``repeated=True``), with ``φᵢ(0) = 0`` in the
sector [0, k] and, where given, with slopes in [0, k_s]; ``odd`` says φᵢ(−v) = −φᵢ(v). The
dead-zone ``dz = v − sat(v)`` is odd, in the sector [0, 1] and slope-restricted in [0, 1].

LURE.json is exactly ``{"A": [[...]], "B": [[...]], "C": [[...]], "D": [[...]], "n_w": int,
"sector": [0, k], "slope": [0, k_s] or null, "odd": bool, "repeated": bool}``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from aw.core.linalg import check_hurwitz
from aw.core.lure import LureLoop
from aw.errors import AWInputError, DimensionError, NonFiniteError

__all__ = ["LURE_KEYS", "io_blocks", "lure_from_dict", "lure_system", "lure_to_dict"]

LURE_KEYS = ("A", "B", "C", "D", "n_w", "sector", "slope", "odd", "repeated")


def lure_system(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike, n_w: int, *,
                sector: float = 1.0, slope: float | None = 1.0, odd: bool = True,
                repeated: bool = False) -> LureLoop:
    """The Lur'e loop of the module docstring from ``M = (A, B, C, D)``, validated.

    The one Lur'e type of the package (``aw.core.lure.LureLoop``): the nonlinearity
    channel is its dead-zone channel (``B2 = Bw``, ``C2 = Cv``, ``D22 = Dvw``), the
    performance channel its uncertainty channel (``B1 = Bf``, ``C1 = Cz``, ``D21 = Dvf``,
    ``D12 = Dzw``, ``D11 = Dzf``), the sector ``k I``.

    Parameters
    ----------
    A, B, C, D : array_like
        The realisation of M, inputs [w; f], outputs [v; z].
    n_w : int
        Number of nonlinearity channels (rows of v, columns of w).
    sector : float, optional
        k of the sector [0, k] of every φᵢ (default 1).
    slope : float or None, optional
        k_s of the slope bound [0, k_s] (``None``: φ only sector-bounded; default 1).
    odd : bool, optional
        φᵢ is odd (default ``True``).
    repeated : bool, optional
        φ is one function repeated on all channels (default ``False``).

    Returns
    -------
    LureLoop
        ``m`` = n_w nonlinearity channels, ``n_f`` performance inputs, ``m1`` performance
        outputs and the sector bound ``k``.

    Raises
    ------
    AWInputError
        Shapes that do not fit (``DimensionError``), non-finite entries
        (``NonFiniteError``), A not Hurwitz (φ = 0 lies in the sector [0, k], so the open
        loop must be stable), k ≤ 0.

    Examples
    --------
    >>> sys = lure_system([[-1.0]], [[1.0]], [[1.0]], [[0.0]], 1)
    >>> sys.m, sys.n_f, sys.m1, sys.k
    (1, 0, 0, 1.0)
    """
    mats = {}
    for name, value in (("A", A), ("B", B), ("C", C), ("D", D)):
        M = np.atleast_2d(np.asarray(value, dtype=float))
        if M.ndim != 2:
            raise DimensionError(f"{name} must be a matrix")
        if not np.all(np.isfinite(M)):
            raise NonFiniteError(f"{name} has a non-finite entry")
        mats[name] = M
    A, B, C, D = mats["A"], mats["B"], mats["C"], mats["D"]
    n = A.shape[0]
    if A.shape != (n, n) or n == 0:
        raise DimensionError(f"A must be square and non-empty, got {A.shape}")
    if B.shape[0] != n:
        raise DimensionError(f"B must have {n} rows (as A), got {B.shape}")
    if C.shape[1] != n:
        raise DimensionError(f"C must have {n} columns (as A), got {C.shape}")
    if D.shape != (C.shape[0], B.shape[1]):
        raise DimensionError(f"D must be {C.shape[0]} x {B.shape[1]} (rows of C x columns "
                             f"of B), got {D.shape}")
    if isinstance(n_w, bool) or not isinstance(n_w, int | np.integer):
        raise AWInputError(f"n_w must be an integer, got {n_w!r}")
    if not 1 <= n_w <= min(B.shape[1], C.shape[0]):
        raise DimensionError(f"n_w must be between 1 and min(columns of B, rows of C) = "
                             f"{min(B.shape[1], C.shape[0])}, got {n_w}")
    nw = int(n_w)
    bounds = {}
    for name, k in (("sector", sector), ("slope", slope)):
        if k is None and name == "slope":
            bounds[name] = None
            continue
        if isinstance(k, bool) or not isinstance(k, int | float) or not math.isfinite(k) \
                or k <= 0:
            raise AWInputError(f"the upper bound of {name} must be a positive finite "
                               f"number, got {k!r}")
        bounds[name] = float(k)
    for name, flag in (("odd", odd), ("repeated", repeated)):
        if not isinstance(flag, bool):
            raise AWInputError(f"{name} must be true or false, got {flag!r}")
    check_hurwitz(A, "A of the Lur'e system (φ = 0 lies in the sector, so A must be "
                  "Hurwitz)")
    return LureLoop(A=A, B1=B[:, nw:], B2=B[:, :nw], C1=C[nw:], C2=C[:nw], D21=D[:nw, nw:],
                    D22=D[:nw, :nw], sector=bounds["sector"] * np.eye(nw),
                    Cz=np.zeros((0, n)), D11=D[nw:, nw:], D12=D[nw:, :nw],
                    slope=bounds["slope"], odd=odd, repeated=repeated)


def io_blocks(sys: LureLoop) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``M = (B, C, D)`` of the loop read as ``[w; f] → [v; z]`` (module docstring).

    Parameters
    ----------
    sys : LureLoop
        A loop with numeric matrices.

    Returns
    -------
    (B, C, D) : tuple of numpy.ndarray
        ``B = [B2, B1]``, ``C = [C2; C1]``, ``D = [[D22, D21], [D12, D11]]``.
    """
    D11, D12 = sys.direct()
    B = np.hstack([np.asarray(sys.B2, dtype=float), np.asarray(sys.B1, dtype=float)])
    C = np.vstack([np.asarray(sys.C2, dtype=float), np.asarray(sys.C1, dtype=float)])
    D = np.block([[np.asarray(sys.D22, dtype=float), np.asarray(sys.D21, dtype=float)],
                  [np.asarray(D12, dtype=float), np.asarray(D11, dtype=float)]])
    return B, C, D


def lure_to_dict(sys: LureLoop) -> dict[str, Any]:
    """The LURE.json dictionary of a loop.

    Parameters
    ----------
    sys : LureLoop
        A loop with numeric matrices and one sector [0, k] for every channel.

    Returns
    -------
    dict of str to Any
        JSON-ready, the keys of ``LURE_KEYS``: the matrices as nested lists,
        ``"sector"`` ``[0, k]``, ``"slope"`` ``[0, k_s]`` or ``None``; ``lure_from_dict``
        reads it back.

    Examples
    --------
    >>> sys = lure_system([[-1.0]], [[1.0]], [[1.0]], [[0.0]], 1)
    >>> sorted(lure_to_dict(sys)) == sorted(LURE_KEYS)
    True
    >>> lure_to_dict(lure_from_dict(lure_to_dict(sys))) == lure_to_dict(sys)
    True
    """
    B, C, D = io_blocks(sys)
    kappa = float(np.asarray(sys.sector)[0, 0])
    return {"A": np.asarray(sys.A).tolist(), "B": B.tolist(), "C": C.tolist(),
            "D": D.tolist(), "n_w": sys.m, "sector": [0.0, kappa],
            "slope": None if sys.slope is None else [0.0, float(sys.slope)],
            "odd": sys.odd, "repeated": sys.repeated}


def _bound(value: Any, name: str, allow_null: bool) -> float | None:
    if value is None and allow_null:
        return None
    if not isinstance(value, list) or len(value) != 2 or any(
            isinstance(v, bool) or not isinstance(v, int | float) for v in value):
        raise AWInputError(f"\"{name}\" must be a list of two numbers [0, k]"
                           + (" or null" if allow_null else ""))
    lo, hi = float(value[0]), float(value[1])
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise AWInputError(f"\"{name}\" has a non-finite number")
    if lo != 0.0:
        raise AWInputError(f"\"{name}\" must start at 0 (only [0, k] is supported; shift a "
                           f"general [a, b] by a loop transformation), got {lo}")
    if hi <= 0.0:
        raise AWInputError(f"\"{name}\" needs k > 0, got {hi}")
    return hi


def _matrix(value: Any, name: str) -> np.ndarray:
    if not isinstance(value, list) or not value or not all(isinstance(r, list) for r in value):
        raise AWInputError(f"\"{name}\" must be a non-empty nested list (a list of rows)")
    lengths = {len(r) for r in value}
    if len(lengths) != 1 or 0 in lengths:
        raise DimensionError(f"\"{name}\" has rows of different or zero lengths")
    for row in value:
        for v in row:
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise AWInputError(f"\"{name}\" has a non-numeric entry {v!r}")
            if not math.isfinite(v):
                raise NonFiniteError(f"\"{name}\" has a non-finite entry")
    return np.array(value, dtype=float)


def lure_from_dict(data: Any, where: str = "LURE.json") -> LureLoop:
    """Validate a LURE.json dictionary strictly and build the Lur'e loop (``lure_system``).

    Parameters
    ----------
    data : Any
        The parsed JSON (a dict with exactly the keys of ``LURE_KEYS``).
    where : str, default "LURE.json"
        What to call the source in error messages (e.g. the file's name).

    Returns
    -------
    LureLoop
        The validated loop.

    Raises
    ------
    AWInputError
        A missing or unknown key, a wrong type or shape (``DimensionError``), a non-finite
        number (``NonFiniteError``), a bound not of the form [0, k] with k > 0, A not Hurwitz
        (``UnstablePlantError``).

    Examples
    --------
    >>> data = {"A": [[-1.0]], "B": [[1.0, 1.0]], "C": [[1.0], [1.0]],
    ...         "D": [[0.0, 0.0], [0.0, 0.0]], "n_w": 1, "sector": [0, 1],
    ...         "slope": None, "odd": True, "repeated": False}
    >>> sys = lure_from_dict(data)
    >>> sys.n_f, sys.m1, sys.k
    (1, 1, 1.0)
    """
    if not isinstance(data, dict):
        raise AWInputError(f"{where} must hold a JSON object")
    missing = [k for k in LURE_KEYS if k not in data]
    if missing:
        raise AWInputError(f"{where} lacks {', '.join(missing)}")
    extra = sorted(set(data) - set(LURE_KEYS))
    if extra:
        raise AWInputError(f"{where} has unknown key(s) {', '.join(extra)}")
    mats = {k: _matrix(data[k], k) for k in ("A", "B", "C", "D")}
    n_w = data["n_w"]
    if isinstance(n_w, bool) or not isinstance(n_w, int):
        raise AWInputError(f"\"n_w\" must be an integer, got {n_w!r}")
    for key in ("odd", "repeated"):
        if not isinstance(data[key], bool):
            raise AWInputError(f"\"{key}\" must be true or false, got {data[key]!r}")
    return lure_system(mats["A"], mats["B"], mats["C"], mats["D"], n_w,
                       sector=_bound(data["sector"], "sector", False),
                       slope=_bound(data["slope"], "slope", True),
                       odd=data["odd"], repeated=data["repeated"])
