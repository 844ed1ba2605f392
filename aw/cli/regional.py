"""``design --regional`` and ``margin --regional``: a certified region of attraction of the
saturated loop (``aw.core.regional``), for plants that may be unstable at their operating
point.

``design SYSTEM.json --regional [--objective box|axes|directions|trace|volume] [--directions
POINTS.json] --out DESIGN.json`` writes ``L``, ``"region"`` (``P`` in the coordinates of
SYSTEM.json, ξ = [x_plant; x_controller], ``beta``, ``G``, ``u0``, ``capped``) and the
certificate; ``margin SYSTEM.json --gain DESIGN.json --regional`` prints the same
``"region"`` for a given L. With ``--energy δ`` both also certify the regional L2 bound
from a disturbance at the plant input with ‖d‖₂² ≤ δ to the plant output
(``aw.core.regional.regional_performance``; ``design`` then designs L for that bound) and
write ``"performance"``: ``gain``, ``energy``, ``P`` (the region reached is ξᵀ P ξ ≤ δ),
``G``, ``T``, ``u0``, ``verified``. ``POINTS.json`` is a list of points (each n numbers) or
``{"directions": [...]}``. Exit 1 only with a certificate of infeasibility, as everywhere.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from aw.core.lmi import SolverOptions
from aw.core.regional import (
    RegionalPerformance,
    regional_analysis,
    regional_design,
    regional_performance,
)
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


def _performance(perf: RegionalPerformance) -> dict:
    return {"gain": perf.gain, "energy": perf.energy, "P": perf.P.tolist(),
            "G": perf.G.tolist(), "T": perf.T.tolist(), "u0": perf.u0.tolist(),
            "input": "disturbance at the plant input", "output": "plant output",
            "verified": bool(perf.certificate.verified)}


def _energy(args: argparse.Namespace) -> float | None:
    e = getattr(args, "energy", None)
    if e is not None and not (np.isfinite(e) and e > 0):
        raise AWInputError(f"--energy must be a positive finite number, got {e:g}")
    return e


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
    energy = _energy(args)
    loop = read_system(args.system, stable_plant=False)
    options = SolverOptions(args.solver)
    if energy is not None:
        if args.objective is not None or args.directions is not None:
            raise AWInputError("--energy designs L for the regional L2 bound: it does not "
                               "combine with --objective or --directions")
        perf = regional_performance(loop, energy=energy, design=True, options=options)
        record = {"L": perf.L.tolist(), "method": "regional L2",
                  "performance": _performance(perf), "verified": bool(perf.certificate.verified),
                  "solver": args.solver, "certificate": perf.certificate.as_dict()}
        write_json(args.out, record)
        print(json.dumps({"gain": perf.gain, "energy": energy,
                          "verified": record["verified"]}))
        return 0
    region = regional_design(loop, objective=args.objective or "box",
                             directions=read_directions(args.directions), options=options)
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
    energy = _energy(args)
    loop = read_system(args.system, stable_plant=False)
    L, _ = read_design_gain(args.gain, loop)
    options = SolverOptions(args.solver)
    region = regional_analysis(loop, L, objective=args.objective or "box",
                               directions=read_directions(args.directions), options=options)
    out = {"region": region.as_dict(), "certificate": region.certificate.as_dict()}
    if energy is not None:
        out["performance"] = _performance(regional_performance(loop, L, energy=energy,
                                                               options=options))
    print(json.dumps(out, indent=2, allow_nan=False))
    return 0
