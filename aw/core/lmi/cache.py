"""A store of solver results keyed by the exact data the solver was given.

An SDP of this package is compiled by cvxpy into conic data (``A``, ``b``, ``c``, the cone
sizes) and handed to the solver. The same data, the same solver, the same settings and the
same BLAS kernel give the same result bit for bit, so a result found once may be read back
instead of solved again — the study, the chapters and the tests ask for many of the same
designs. The key is a SHA-256 of every array of the data (dtype, shape and bytes; a sparse
matrix by its CSC arrays), the cone sizes, the solver's name, version and settings, and the
``OPENBLAS_CORETYPE`` in force. What is stored is only what the solver returned (primal and
dual vectors, status, objective); cvxpy unpacks it as if just solved, and the numpy re-check
of every inequality at the returned variables runs as always — a stored result proves nothing
that a fresh one would not.

The store is a directory given by ``SolverOptions(cache=...)`` (default: the environment
variable ``AW_SOLVE_CACHE``; none when unset). ``make test`` and ``make book`` give each run
a fresh directory, so every figure of a build is computed in that build, once.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import scipy.sparse as sp

__all__ = ["SolveCache", "data_key"]

#: bump when the stored layout changes
_FORMAT = 1


def _feed(h: hashlib._Hash, value: object) -> None:
    if sp.issparse(value):
        m = sp.csc_array(value)
        h.update(repr(("sparse", m.shape, m.dtype.str)).encode())
        for arr in (m.indptr, m.indices, m.data):
            h.update(np.ascontiguousarray(arr).tobytes())
    elif isinstance(value, np.ndarray):
        h.update(repr(("array", value.shape, value.dtype.str)).encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, dict):
        for k in sorted(value, key=str):
            h.update(repr(k).encode())
            _feed(h, value[k])
    elif isinstance(value, (list, tuple)):
        h.update(repr((type(value).__name__, len(value))).encode())
        for item in value:
            _feed(h, item)
    elif isinstance(value, (int, float, str, bool, type(None))):
        h.update(repr(value).encode())
    else:  # cvxpy's cone dimensions: their fields, never an object address
        fields = getattr(value, "__dict__", None)
        if fields is None:
            raise TypeError(f"cannot key solver data of type {type(value).__name__}")
        h.update(type(value).__name__.encode())
        _feed(h, dict(fields))


def data_key(data: dict, solver: str, settings: dict) -> str:
    """The SHA-256 key of one solver call: its conic data, solver, version, settings and
    BLAS kernel.

    Parameters
    ----------
    data : dict
        The conic data of ``cvxpy.Problem.get_problem_data``; only the entries the solver
        sees (``"A"``, ``"b"``, ``"c"``, ``"P"``, ``"dims"``) enter the key.
    solver : str
        The solver's name, ``"clarabel"`` or ``"scs"``.
    settings : dict
        The solver's keyword settings for the call (``{}`` for its defaults).

    Returns
    -------
    str
        64 hexadecimal digits; equal data, solver, versions, settings and
        ``OPENBLAS_CORETYPE`` give equal keys.

    Raises
    ------
    TypeError
        An entry of the data is of a type that cannot be keyed (no ``__dict__`` to read).

    Examples
    --------
    >>> data = {"A": np.eye(2), "b": np.ones(2), "c": np.zeros(2), "dims": None}
    >>> key = data_key(data, "clarabel", {})
    >>> len(key), key == data_key(dict(data, b=np.ones(2)), "clarabel", {})
    (64, True)
    >>> key == data_key(data, "scs", {})
    False
    """
    import clarabel
    import scs

    h = hashlib.sha256()
    _feed(h, {"format": _FORMAT, "solver": solver, "settings": settings,
              "versions": (clarabel.__version__, scs.__version__, np.__version__),
              "kernel": os.environ.get("OPENBLAS_CORETYPE", "")})
    # the solver sees A, b, c (and P), the cone sizes, nothing else of the data
    _feed(h, {k: v for k, v in data.items() if k in ("A", "b", "c", "P", "dims")})
    return h.hexdigest()


_VECTORS = {"clarabel": ("x", "z", "s"), "scs": ("x", "y", "s")}


def _arrays(raw: object) -> dict[str, np.ndarray]:
    """A solver's result as arrays and one JSON string (no pickle: a file read back can
    hold numbers only)."""
    if isinstance(raw, dict):  # SCS: vectors and an info dict of numbers and strings
        out = {k: np.asarray(raw[k], dtype=float) for k in _VECTORS["scs"]}
        meta = {"solver": "scs", "info": raw["info"]}
    else:  # Clarabel's DefaultSolution
        out = {k: np.asarray(getattr(raw, k), dtype=float) for k in _VECTORS["clarabel"]
               if getattr(raw, k) is not None}
        meta = {"solver": "clarabel", "status": str(raw.status), "obj_val": float(raw.obj_val),
                "solve_time": float(raw.solve_time), "iterations": int(raw.iterations)}
    out["meta"] = np.array(json.dumps(meta, default=float))
    return out


def _result(arrays: dict[str, np.ndarray]) -> object:
    """The inverse of ``_arrays``: what cvxpy's solver interface unpacks."""
    meta = json.loads(str(arrays["meta"]))
    if meta["solver"] == "scs":
        return {**{k: arrays[k] for k in _VECTORS["scs"]}, "info": meta["info"]}
    vec = {k: arrays.get(k) for k in _VECTORS["clarabel"]}
    return SimpleNamespace(**vec, status=meta["status"], obj_val=meta["obj_val"],
                           solve_time=meta["solve_time"], iterations=meta["iterations"])


class SolveCache:
    """A directory of solver results, one file per key (written atomically).

    Parameters
    ----------
    root : the directory (created on first store).
    """

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root)

    def _path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.npz"

    def load(self, key: str) -> object | None:
        """The stored result of ``key``, or ``None``.

        Parameters
        ----------
        key : str
            A key of ``data_key``.

        Returns
        -------
        object or None
            What the solver's cvxpy interface unpacks, as if just solved: for SCS a dict of
            the vectors ``x``, ``y``, ``s`` and ``info``, for Clarabel a namespace of ``x``,
            ``z``, ``s``, ``status``, ``obj_val``, ``solve_time`` and ``iterations``;
            ``None`` when nothing is stored under ``key`` or the file cannot be read.
        """
        try:
            with np.load(self._path(key), allow_pickle=False) as f:
                return _result({k: f[k] for k in f.files})
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError):
            return None

    def store(self, key: str, raw: object) -> None:
        """Store a solver's result under ``key`` (a failure to write is not an error).

        The file ``root/key[:2]/key.npz`` is written to a temporary name and renamed, so a
        reader never sees half a file.

        Parameters
        ----------
        key : str
            A key of ``data_key``.
        raw : object
            The solver's result as its cvxpy interface returns it: SCS's dict of vectors
            and ``info``, or Clarabel's ``DefaultSolution``.
        """
        path = self._path(key)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
            try:
                np.savez(tmp, **_arrays(raw))
                os.replace(tmp, path)
            finally:
                tmp.unlink(missing_ok=True)
        except OSError:
            pass
