"""``design --regional`` and ``margin --regional``: a certified region of attraction of the
saturated loop (``aw.core.regional``), for plants that may be unstable at their operating
point.

``design SYSTEM.json --regional [--objective box|axes|directions|trace|volume] [--directions
POINTS.json] --out DESIGN.json`` writes ``L``, ``"region"`` (``P`` in the coordinates of
SYSTEM.json, ξ = [x_plant; x_controller], ``beta``, ``G``, ``u0``, ``capped``) and the
certificate; ``margin SYSTEM.json --gain DESIGN.json --regional`` prints the same
``"region"`` for a given L. ``POINTS.json`` is a list of points (each n numbers) or
``{"directions": [...]}``. Exit 1 only with a certificate of infeasibility, as everywhere.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from aw.core.lmi import SolverOptions
from aw.core.regional import regional_analysis, regional_design
from aw.errors import AWInputError
from aw.io.files import load_json, read_design_gain, read_system, write_json

__all__ = ["design", "margin", "read_directions"]

#: global-design options that a regional design does not take
_GLOBAL_ONLY = ("qc", "rc", "robust", "alpha", "weight", "feedthrough")


def read_directions(path: str | None) -> np.ndarray | None:
    """The points of ``--directions``: a JSON list of points, or ``{"directions": [...]}``.

    Parameters
    ----------
    path : str or None
        The file (``None``: no directions).

    Returns
    -------
    numpy.ndarray or None
        (k, n) as given (sizes are checked against the loop by ``aw.core.regional``).

    Raises
    ------
    AWInputError
        Not JSON, or not a list of lists of numbers.
    """
    if path is None:
        return None
    data = load_json(path, "directions")
    if isinstance(data, dict):
        data = data.get("directions")
    try:
        arr = np.asarray(data, dtype=float)
    except (TypeError, ValueError):
        arr = np.empty(0)
    if arr.ndim != 2 or arr.size == 0:
        raise AWInputError(f"directions file '{path}' must hold a list of points (lists of "
                           "numbers), or {\"directions\": [...]}")
    return arr


def design(args: argparse.Namespace) -> int:
    """``design --regional``: the AW gain with the largest certified region.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``design`` arguments.

    Returns
    -------
    int
        0 (errors are raised and mapped to exit codes by the dispatch).
    """
    used = [f"--{k}" for k in _GLOBAL_ONLY if getattr(args, k, None) not in (None, False)]
    if used:
        raise AWInputError(f"--regional does not combine with {', '.join(used)}")
    loop = read_system(args.system, stable_plant=False)
    region = regional_design(loop, objective=args.objective or "box",
                             directions=read_directions(args.directions),
                             options=SolverOptions(args.solver))
    record = {"L": region.L.tolist(), "method": "regional", "region": region.as_dict(),
              "verified": bool(region.certificate.verified), "solver": args.solver,
              "certificate": region.certificate.as_dict()}
    write_json(args.out, record)
    print(json.dumps({"beta": region.beta, "capped": region.capped,
                      "verified": record["verified"]}))
    return 0


def margin(args: argparse.Namespace) -> int:
    """``margin --regional``: the largest certified region for the design's L.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``margin`` arguments.

    Returns
    -------
    int
        0.
    """
    used = [f"--{k}" for k in ("relaxed", "actuator", "weight", "qc", "rc")
            if getattr(args, k, None) not in (None, False)]
    if used:
        raise AWInputError(f"--regional does not combine with {', '.join(used)}")
    loop = read_system(args.system, stable_plant=False)
    L, _ = read_design_gain(args.gain, loop)
    region = regional_analysis(loop, L, objective=args.objective or "box",
                               directions=read_directions(args.directions),
                               options=SolverOptions(args.solver))
    print(json.dumps({"region": region.as_dict(), "certificate": region.certificate.as_dict()},
                     indent=2, allow_nan=False))
    return 0
