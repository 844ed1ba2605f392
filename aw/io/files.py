"""Reading and writing the command line's files: SYSTEM.json, DESIGN.json and trace CSVs.

SYSTEM.json has exactly this shape (other tools depend on it)::

    {"plant":      {"A": [[...]], "B": [[...]], "C": [[...]], "D": [[...]]},
     "controller": {"A": [[...]], "B": [[...]], "C": [[...]], "D": [[...]]},
     "saturation": {"lower": [...], "upper": [...]}}

The controller's input is ``e = r − y``, its output ``u_c``; the plant's input is
``sat(u_c)``, elementwise between lower and upper.

DESIGN.json holds the gain ``"L"`` (n_c × m) and, from ``design --feedthrough``, the direct
feedthrough ``"L_tilde"`` (m × m) of the controller's output equation; an absent
``"L_tilde"`` means zero (``read_design_feedthrough``).

ACT.json (a known actuator) and WEIGHT.json (a frequency weight W(s)) hold one SISO transfer
function per input channel, ``{"channels": [{"num": [...], "den": [...]}, ...]}``
(coefficients highest power first); they are read and validated by
``read_channels``; LURE.json (a general Lur'e system for ``python -m aw iqc``) by
``read_lure``.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import control
import numpy as np

from aw.core.channels import Channels
from aw.core.compensator import Compensator
from aw.core.linalg import as_matrix
from aw.core.loop import AWLoop, assemble_loop
from aw.core.lure import LureLoop
from aw.errors import AWInputError, DimensionError
from aw.iqc.lure import lure_from_dict
from aw.sim.traces import SimulationResult

__all__ = ["atomic_write", "check_output", "load_json", "loop_from_system", "read_channels",
           "read_design_compensator", "read_design_feedthrough", "read_design_gain",
           "read_lure", "read_system", "system_dict", "write_csv", "write_json"]


#: a float holds integers of at most 309 decimal digits
_MAX_INT_DIGITS = 309


def load_json(path: str | Path, what: str) -> Any:
    """Parse a JSON file strictly.

    An unreadable or non-UTF-8 file, malformed JSON, nesting too deep to parse, ``NaN`` or
    ``Infinity``, a number that overflows a float (an integer of more than 308 digits, or a
    float such as ``1e400``) raise ``AWInputError`` naming the file.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise AWInputError(f"cannot read {what} file '{path}': {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise AWInputError(f"{what} file '{path}' is not UTF-8 text (byte {exc.start})"
                           ) from None
    try:
        return json.loads(text, parse_constant=_reject_constant, parse_int=_parse_int,
                          parse_float=_parse_float)
    except json.JSONDecodeError as exc:
        raise AWInputError(f"{what} file '{path}' is not valid JSON: {exc.msg} at line "
                           f"{exc.lineno} column {exc.colno}") from None
    except RecursionError:
        raise AWInputError(f"{what} file '{path}' is nested too deeply to be a system or "
                           "design file") from None


def _parse_int(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits <= _MAX_INT_DIGITS:
        value = int(text)
        try:
            float(value)
            return value
        except OverflowError:
            pass
    raise AWInputError(f"integer with {digits} digits in JSON input: too large for a float")


def _parse_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise AWInputError(f"non-finite number {text[:20]}{'…' if len(text) > 20 else ''} in "
                           "JSON input (it overflows a float)")
    return value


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


def read_system(path: str | Path, stable_plant: bool = True) -> AWLoop:
    """Read and validate SYSTEM.json into the closed loop of eq. (9); ``stable_plant=False``
    accepts a plant that is unstable at its operating point (``aw.core.regional``)."""
    return loop_from_system(load_json(path, "SYSTEM"), f"SYSTEM file '{path}'", stable_plant)


def loop_from_system(data: object, where: str = "SYSTEM.json",
                     stable_plant: bool = True) -> AWLoop:
    """The closed loop of eq. (9) from a SYSTEM.json object, validated as ``read_system``
    validates the file.

    Parameters
    ----------
    data : object
        The parsed JSON: ``{"plant": {A, B, C, D}, "controller": {A, B, C, D},
        "saturation": {lower, upper}}`` (e.g. ``aw.bench.Bench.system``, or a stored one).
    where : str, optional
        How messages name the object.
    stable_plant : bool, optional
        ``False`` accepts a plant unstable at its operating point.

    Returns
    -------
    aw.core.loop.AWLoop

    Raises
    ------
    AWInputError
        A missing or unknown key, a malformed matrix or limit.
    """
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
    return assemble_loop(plant, ctrl, saturation=(sat["lower"], sat["upper"]),
                         stable_plant=stable_plant)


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
    if isinstance(data, dict) and "L" not in data and "compensator" in data:
        raise AWInputError(f"DESIGN file '{path}' holds a dynamic compensator "
                           "(\"compensator\"): this command takes a static \"L\"")
    if not isinstance(data, dict) or "L" not in data:
        raise AWInputError(f"DESIGN file '{path}' must be a JSON object with an \"L\" entry")
    L = _matrix(data["L"], "DESIGN L")
    return loop.gain(L), data


def read_design_compensator(data: Any, loop: AWLoop, path: str | Path = "DESIGN.json",
                            ) -> Compensator | None:
    """The dynamic compensator of a DESIGN.json object (``"compensator"`` and no ``"L"``),
    checked for the loop; ``None`` for a static design.

    Parameters
    ----------
    data : Any
        The parsed DESIGN.json.
    loop : AWLoop
        The loop it is for.
    path : str or Path
        The file, for the messages.

    Returns
    -------
    Compensator or None
    """
    if isinstance(data, dict) and "compensator" in data and "L" not in data:
        return Compensator.from_dict(data["compensator"], loop, str(path))
    return None


def read_design_feedthrough(data: dict, loop: AWLoop) -> np.ndarray | None:
    """The feedthrough gain ``"L_tilde"`` (m × m) of a DESIGN.json object, checked for the
    well-posedness of the algebraic loop (``aw.core.wellposed.check_well_posed``); ``None``
    when absent (L̃ = 0)."""
    if "L_tilde" not in data:
        return None
    from aw.core.wellposed import check_well_posed

    return check_well_posed(_matrix(data["L_tilde"], "DESIGN L_tilde"), loop.m)


def check_output(path: str | Path, what: str, inputs: tuple[str | Path, ...] = ()) -> Path:
    """Refuse an output path before any work is done: its folder must exist and be writable,
    it must not be a folder, and it must not be one of the command's ``inputs``."""
    target = Path(path)
    if target.name in ("", ".", ".."):
        raise AWInputError(f"{what} '{path}' names no file")
    if target.is_dir():
        raise AWInputError(f"{what} '{path}' is a directory")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise AWInputError(f"{what} '{path}': directory '{parent}' does not exist")
    try:  # a real probe: os.access says yes to root, and to /proc
        fd, probe = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".probe", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise AWInputError(f"{what} '{path}': cannot write in directory '{parent}' "
                           f"({exc.strerror})") from None
    if target.exists() and not os.access(target, os.W_OK):
        raise AWInputError(f"{what} '{path}' exists and is not writable")
    for other in inputs:
        if other is None:
            continue
        o = Path(other)
        same = (os.path.samefile(o, target) if o.exists() and target.exists()
                else o.resolve() == target.resolve())
        if same:
            raise AWInputError(f"{what} '{path}' is also an input of this command; choose "
                               "another file")
    return target


def atomic_write(path: str | Path, write: Any) -> None:
    """``write(tmp)`` into a temporary file beside ``path``, then rename it onto ``path``:
    the file is either the complete new one or untouched; the temporary file never stays."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp",
                               dir=target.parent if str(target.parent) else ".")
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, target)
    finally:
        Path(tmp).unlink(missing_ok=True)


def write_json(path: str | Path, data: Any) -> None:
    """Write strict JSON atomically (non-finite floats are refused, never written as NaN)."""
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    atomic_write(path, lambda tmp: tmp.write_text(text))


def write_csv(result: SimulationResult, path: str | Path) -> None:
    """Traces as CSV with header ``t,r1,…,rp,y1,…,yp,uc1,…,ucm,up1,…,upm`` (atomically)."""
    p = result.r.shape[1]
    m = result.u_c.shape[1]
    header = (["t"] + [f"r{i + 1}" for i in range(p)] + [f"y{i + 1}" for i in range(p)]
              + [f"uc{i + 1}" for i in range(m)] + [f"up{i + 1}" for i in range(m)])
    data = np.column_stack([result.t, result.r, result.y, result.u_c, result.u_p])
    atomic_write(path, lambda tmp: np.savetxt(tmp, data, delimiter=",",
                                               header=",".join(header), comments="",
                                               fmt="%.10g"))


def read_channels(path: str | Path, what: str, m: int | None = None) -> Channels:
    """Read ACT.json or WEIGHT.json.

    Parameters
    ----------
    path : the file.
    what : ``"actuator"`` or ``"weight"`` (names the file in errors).
    m : the loop's number of inputs (the channel count required), or ``None``.

    Returns
    -------
    Channels

    Raises
    ------
    AWInputError
        Unreadable file, malformed JSON (``aw.io.load_json``: also NaN/Infinity constants),
        or any of the problems of ``Channels.from_json``; one line.
    """
    where = f"{what} file '{path}'"
    try:
        obj = load_json(path, what)
    except AWInputError as exc:
        if str(path) in str(exc):
            raise
        # load_json's NaN/Infinity message does not name the file
        raise AWInputError(f"{where}: {exc}") from None
    return Channels.from_json(obj, where, m)


def read_lure(path: str | Path) -> LureLoop:
    """Read and validate LURE.json (``lure_from_dict``)."""
    return lure_from_dict(load_json(path, "LURE"), f"LURE file '{path}'")
