"""Reading and writing the command line's files: SYSTEM.json, DESIGN.json and trace CSVs.

SYSTEM.json has exactly this shape (other tools depend on it)::

    {"plant":      {"A": [[...]], "B": [[...]], "C": [[...]], "D": [[...]]},
     "controller": {"A": [[...]], "B": [[...]], "C": [[...]], "D": [[...]]},
     "saturation": {"lower": [...], "upper": [...]}}

The controller's input is ``e = r − y``, its output ``u_c``; the plant's input is
``sat(u_c)``, elementwise between lower and upper.

ACT.json (a known actuator) and WEIGHT.json (a frequency weight W(s)) hold one SISO transfer
function per input channel, ``{"channels": [{"num": [...], "den": [...]}, ...]}``
(coefficients highest power first); they are read and validated by
``aw.channels.read_channels`` (through ``load_json`` here).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import control
import numpy as np

from aw.errors import AWInputError, DimensionError
from aw.linalg import as_matrix
from aw.loop import AWLoop, assemble_loop
from aw.traces import SimulationResult

__all__ = ["load_json", "read_design_gain", "read_system", "system_dict", "write_csv",
           "write_json"]


def load_json(path: str | Path, what: str) -> Any:
    """Parse a JSON file; malformed JSON or an unreadable file raises ``AWInputError``."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise AWInputError(f"cannot read {what} file '{path}': {exc.strerror}") from None
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise AWInputError(f"{what} file '{path}' is not valid JSON: {exc.msg} at line "
                           f"{exc.lineno} column {exc.colno}") from None


def _reject_constant(name: str) -> float:
    raise AWInputError(f"non-finite number {name} in JSON input")


def _section(data: dict, key: str, fields: tuple[str, ...], where: str) -> dict:
    if key not in data:
        raise AWInputError(f"{where} has no \"{key}\" section")
    sec = data[key]
    if not isinstance(sec, dict):
        raise AWInputError(f"{where}: \"{key}\" must be an object with keys {', '.join(fields)}")
    missing = [f for f in fields if f not in sec]
    if missing:
        raise AWInputError(f"{where}: \"{key}\" lacks {', '.join(missing)}")
    extra = sorted(set(sec) - set(fields))
    if extra:
        raise AWInputError(f"{where}: \"{key}\" has unknown key(s) {', '.join(extra)}")
    return sec


def _matrix(value: Any, name: str) -> np.ndarray:
    if isinstance(value, list) and len(value) == 0:
        return np.zeros((0, 0))
    if not isinstance(value, list) or not all(isinstance(r, list) for r in value):
        raise AWInputError(f"{name} must be a nested list (a list of rows)")
    lengths = {len(r) for r in value}
    if len(lengths) > 1:
        raise DimensionError(f"{name} has rows of different lengths {sorted(lengths)}")
    for row in value:
        for v in row:
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise AWInputError(f"{name} has a non-numeric entry {v!r}")
    return as_matrix(value, name)


def _statespace(sec: dict, name: str) -> tuple[np.ndarray, ...]:
    return tuple(_matrix(sec[k], f"{name} {k}") for k in ("A", "B", "C", "D"))


def read_system(path: str | Path) -> AWLoop:
    """Read and validate SYSTEM.json into the closed loop of eq. (9)."""
    data = load_json(path, "SYSTEM")
    where = f"SYSTEM file '{path}'"
    if not isinstance(data, dict):
        raise AWInputError(f"{where} must hold a JSON object")
    extra = sorted(set(data) - {"plant", "controller", "saturation"})
    if extra:
        raise AWInputError(f"{where} has unknown key(s) {', '.join(extra)}")
    plant = _statespace(_section(data, "plant", ("A", "B", "C", "D"), where), "plant")
    ctrl = _statespace(_section(data, "controller", ("A", "B", "C", "D"), where), "controller")
    sat = _section(data, "saturation", ("lower", "upper"), where)
    for k in ("lower", "upper"):
        v = sat[k]
        if not isinstance(v, list) or not all(
                isinstance(x, int | float) and not isinstance(x, bool) for x in v):
            raise AWInputError(f"saturation {k} must be a list of numbers")
        if any(isinstance(x, float) and not math.isfinite(x) for x in v):
            raise AWInputError(f"saturation {k} contains a non-finite number")
    return assemble_loop(plant, ctrl, saturation=(sat["lower"], sat["upper"]))


def system_dict(plant: control.StateSpace, controller: control.StateSpace,
                lower: np.ndarray, upper: np.ndarray) -> dict:
    """The SYSTEM.json object of a plant, a controller and saturation limits."""
    def ss(sys: control.StateSpace) -> dict:
        return {k: np.asarray(getattr(sys, k), dtype=float).tolist() for k in "ABCD"}
    return {"plant": ss(plant), "controller": ss(controller),
            "saturation": {"lower": np.asarray(lower, float).tolist(),
                           "upper": np.asarray(upper, float).tolist()}}


def read_design_gain(path: str | Path, loop: AWLoop) -> tuple[np.ndarray, dict]:
    """The AW gain ``"L"`` of a DESIGN.json (checked against the loop) and the whole object."""
    data = load_json(path, "DESIGN")
    if not isinstance(data, dict) or "L" not in data:
        raise AWInputError(f"DESIGN file '{path}' must be a JSON object with an \"L\" entry")
    L = _matrix(data["L"], "DESIGN L")
    return loop.gain(L), data


def write_json(path: str | Path, data: Any) -> None:
    """Write JSON (non-finite floats are refused rather than written as NaN)."""
    Path(path).write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")


def write_csv(result: SimulationResult, path: str | Path) -> None:
    """Traces as CSV with header ``t,r1,…,rp,y1,…,yp,uc1,…,ucm,up1,…,upm``."""
    p = result.r.shape[1]
    m = result.u_c.shape[1]
    header = (["t"] + [f"r{i + 1}" for i in range(p)] + [f"y{i + 1}" for i in range(p)]
              + [f"uc{i + 1}" for i in range(m)] + [f"up{i + 1}" for i in range(m)])
    data = np.column_stack([result.t, result.r, result.y, result.u_c, result.u_p])
    np.savetxt(path, data, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
