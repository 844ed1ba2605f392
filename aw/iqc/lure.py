"""The general Lur'e system of the IQC analysis and its file LURE.json.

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
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from aw.core.linalg import check_hurwitz
from aw.errors import AWInputError, DimensionError, NonFiniteError

__all__ = ["LURE_KEYS", "LureSystem", "lure_from_dict"]

LURE_KEYS = ("A", "B", "C", "D", "n_w", "sector", "slope", "odd", "repeated")


@dataclass(frozen=True)
class LureSystem:
    """The Lur'e system of the module docstring.

    Attributes
    ----------
    A, B, C, D : the realisation of M, inputs [w; f], outputs [v; z].
    n_w : number of nonlinearity channels (rows of v, columns of w).
    sector : k of the sector [0, k] of every φᵢ.
    slope : k_s of the slope bound [0, k_s] (``None``: φ only sector-bounded).
    odd : φᵢ is odd.
    repeated : φ is one function repeated on all channels (else each channel its own).

    Raises
    ------
    AWInputError : shapes that do not fit, non-finite entries, A not Hurwitz (φ = 0 lies in
        the sector [0, k], so the open loop must be stable), k ≤ 0.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    n_w: int
    sector: float = 1.0
    slope: float | None = 1.0
    odd: bool = True
    repeated: bool = False

    def __post_init__(self) -> None:
        mats = {}
        for name in ("A", "B", "C", "D"):
            M = np.atleast_2d(np.asarray(getattr(self, name), dtype=float))
            if M.ndim != 2:
                raise DimensionError(f"{name} must be a matrix")
            if not np.all(np.isfinite(M)):
                raise NonFiniteError(f"{name} has a non-finite entry")
            mats[name] = M
            object.__setattr__(self, name, M)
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
        if isinstance(self.n_w, bool) or not isinstance(self.n_w, int | np.integer):
            raise AWInputError(f"n_w must be an integer, got {self.n_w!r}")
        if not 1 <= self.n_w <= min(B.shape[1], C.shape[0]):
            raise DimensionError(f"n_w must be between 1 and min(columns of B, rows of C) = "
                                 f"{min(B.shape[1], C.shape[0])}, got {self.n_w}")
        object.__setattr__(self, "n_w", int(self.n_w))
        for name in ("sector", "slope"):
            k = getattr(self, name)
            if k is None and name == "slope":
                continue
            if isinstance(k, bool) or not isinstance(k, int | float) or not math.isfinite(k) \
                    or k <= 0:
                raise AWInputError(f"the upper bound of {name} must be a positive finite "
                                   f"number, got {k!r}")
            object.__setattr__(self, name, float(k))
        for name in ("odd", "repeated"):
            if not isinstance(getattr(self, name), bool):
                raise AWInputError(f"{name} must be true or false, got {getattr(self, name)!r}")
        check_hurwitz(A, "A of the Lur'e system (φ = 0 lies in the sector, so A must be "
                      "Hurwitz)")

    # ---------------------------------------------------------------- partition
    @property
    def n(self) -> int:
        """Number of states.

        Returns
        -------
        int
            n, the order of A.
        """
        return self.A.shape[0]

    @property
    def n_f(self) -> int:
        """Number of performance inputs f.

        Returns
        -------
        int
            Columns of B after the first n_w (0 without performance input).
        """
        return self.B.shape[1] - self.n_w

    @property
    def n_z(self) -> int:
        """Number of performance outputs z.

        Returns
        -------
        int
            Rows of C after the first n_w (0 without performance output).
        """
        return self.C.shape[0] - self.n_w

    @property
    def k(self) -> float:
        """The sector bound that holds: min(k, k_s) (a slope bound k_s with φ(0) = 0 puts φ
        in the sector [0, k_s] too).

        Returns
        -------
        float
            ``sector`` without a slope bound, else ``min(sector, slope)``.
        """
        return self.sector if self.slope is None else min(self.sector, self.slope)

    def parts(self) -> dict[str, np.ndarray]:
        """Bw, Bf, Cv, Cz, Dvw, Dvf, Dzw, Dzf of the module docstring.

        Returns
        -------
        dict of str to numpy.ndarray
            The blocks of B, C and D split at n_w: ``"Bw"`` (n, n_w), ``"Bf"`` (n, n_f),
            ``"Cv"`` (n_w, n), ``"Cz"`` (n_z, n), ``"Dvw"``, ``"Dvf"``, ``"Dzw"``, ``"Dzf"``.
        """
        nw = self.n_w
        return {"Bw": self.B[:, :nw], "Bf": self.B[:, nw:], "Cv": self.C[:nw],
                "Cz": self.C[nw:], "Dvw": self.D[:nw, :nw], "Dvf": self.D[:nw, nw:],
                "Dzw": self.D[nw:, :nw], "Dzf": self.D[nw:, nw:]}

    def statespace(self) -> control.StateSpace:
        """M as a python-control state-space system (inputs [w; f], outputs [v; z]).

        Returns
        -------
        control.StateSpace
            ``(A, B, C, D)``, continuous time.
        """
        return control.ss(self.A, self.B, self.C, self.D)

    def as_json(self) -> dict[str, Any]:
        """The LURE.json dictionary.

        Returns
        -------
        dict of str to Any
            JSON-ready, the keys of ``LURE_KEYS``: the matrices as nested lists,
            ``"sector"`` ``[0, k]``, ``"slope"`` ``[0, k_s]`` or ``None``; ``lure_from_dict``
            reads it back.

        Examples
        --------
        >>> sys = LureSystem([[-1.0]], [[1.0]], [[1.0]], [[0.0]], 1)
        >>> sorted(sys.as_json()) == sorted(LURE_KEYS)
        True
        >>> lure_from_dict(sys.as_json()).as_json() == sys.as_json()
        True
        """
        return {"A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(),
                "D": self.D.tolist(), "n_w": self.n_w, "sector": [0.0, self.sector],
                "slope": None if self.slope is None else [0.0, self.slope],
                "odd": self.odd, "repeated": self.repeated}

    @classmethod
    def from_statespace(cls, sys: control.StateSpace, n_w: int, **kw: Any) -> LureSystem:
        """From a python-control system with inputs [w; f] and outputs [v; z].

        Parameters
        ----------
        sys : control.StateSpace
            M, continuous time, the first ``n_w`` inputs w and the first ``n_w`` outputs v.
        n_w : int
            Number of nonlinearity channels.
        **kw : Any
            ``sector``, ``slope``, ``odd``, ``repeated`` of ``LureSystem``.

        Returns
        -------
        LureSystem
            The validated system.

        Raises
        ------
        AWInputError
            As ``LureSystem`` (shapes, non-finite entries, A not Hurwitz, bad bounds).
        """
        return cls(np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C),
                   np.asarray(sys.D), n_w, **kw)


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


def lure_from_dict(data: Any, where: str = "LURE.json") -> LureSystem:
    """Validate a LURE.json dictionary strictly and build the ``LureSystem``.

    Parameters
    ----------
    data : Any
        The parsed JSON (a dict with exactly the keys of ``LURE_KEYS``).
    where : str, default "LURE.json"
        What to call the source in error messages (e.g. the file's name).

    Returns
    -------
    LureSystem
        The validated system.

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
    >>> sys.n_f, sys.n_z, sys.k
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
    return LureSystem(mats["A"], mats["B"], mats["C"], mats["D"], n_w,
                      sector=_bound(data["sector"], "sector", False),
                      slope=_bound(data["slope"], "slope", True),
                      odd=data["odd"], repeated=data["repeated"])
