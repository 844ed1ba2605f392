"""The bench's parameter file: locating, reading and validating it, and ``BenchParameters``.

The shipped parameters are package data, ``aw/data/bench_parameters.json`` (read through
``importlib.resources``, never relative to the repository). Every entry there is a dict with
``value``, ``unit`` and either ``source`` (taken from the paper) or ``assumption`` with a
``reason`` (book appendix, :ref:`app-bench-assumptions`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

from aw.errors import AWInputError

__all__ = [
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "PARAMETERS_FILE",
    "RPM_PER_RAD_S",
    "STATE_NAMES",
    "BenchParameters",
    "data_directory",
    "entry",
    "package_data",
    "parse_parameters",
    "read_parameters",
]

STATE_NAMES: tuple[str, ...] = (
    "dphi", "omega_D", "omega_E", "T_E", "alpha", "alpha_dot", "T_D", "T_D_dot",
)
INPUT_NAMES: tuple[str, ...] = ("alpha", "T_D")
OUTPUT_NAMES: tuple[str, ...] = ("T_S", "n_E")

RPM_PER_RAD_S = 30.0 / math.pi

PARAMETERS_FILE = "bench_parameters.json"


def data_directory() -> Traversable:
    """The package data directory ``aw/data`` (parameters and torque map).

    Returns
    -------
    importlib.resources.abc.Traversable
        The directory, as ``importlib.resources.files("aw") / "data"``.
    """
    return resources.files("aw") / "data"


def package_data(name: str) -> Traversable:
    """A file of the package data directory ``aw/data``.

    Parameters
    ----------
    name : str
        File name inside ``aw/data`` (e.g. ``"bench_parameters.json"``).

    Returns
    -------
    importlib.resources.abc.Traversable
        The resource (``read_text()`` reads it, also from a zipped install).
    """
    return data_directory() / name


def parse_parameters(text: str, where: str) -> dict:
    """Parse the text of a parameter file.

    Parameters
    ----------
    text : str
        The JSON text.
    where : str
        Name of its origin, for error messages.

    Returns
    -------
    dict
        The parsed parameter dict.

    Raises
    ------
    AWInputError
        Malformed JSON or a top level that is not an object.
    """
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise AWInputError(f"bench parameters {where}: not valid JSON: {exc.msg} at line "
                           f"{exc.lineno} column {exc.colno}") from None
    if not isinstance(data, dict):
        raise AWInputError(f"bench parameters {where}: the top level must be an object")
    return data


def read_parameters(path: str | Path | Traversable) -> dict:
    """Read a parameter file.

    Parameters
    ----------
    path : str, Path or Traversable
        The JSON file (a filesystem path or a package resource).

    Returns
    -------
    dict
        The parsed parameter dict.

    Raises
    ------
    AWInputError
        The file cannot be read or is not valid JSON.
    """
    source = Path(path) if isinstance(path, str) else path
    try:
        text = source.read_text(encoding="utf-8")
    except OSError as exc:
        raise AWInputError(f"cannot read bench parameters '{source}': {exc}") from None
    return parse_parameters(text, f"'{source}'")


def entry(d: dict, section: str, key: str) -> Any:
    """The ``value`` of ``d[section][key]``.

    Parameters
    ----------
    d : dict
        A parameter dict (see the module docstring).
    section, key : str
        Where the entry is.

    Returns
    -------
    Any
        The entry's ``value``.

    Raises
    ------
    AWInputError
        The section, the entry or its ``value`` is missing.
    """
    sec = d.get(section)
    if not isinstance(sec, dict):
        raise AWInputError(f"bench parameters: section '{section}' is missing")
    item = sec.get(key)
    if not isinstance(item, dict) or "value" not in item:
        raise AWInputError(f"bench parameters: entry '{section}.{key}' (with a 'value') is "
                           "missing")
    return item["value"]


def _number(d: dict, section: str, key: str, *, positive: bool = False,
            nonnegative: bool = False) -> float:
    v = entry(d, section, key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise AWInputError(f"bench parameters: '{section}.{key}' must be a finite number, "
                           f"got {v!r}")
    if positive and not v > 0:
        raise AWInputError(f"bench parameters: '{section}.{key}' must be > 0, got {v}")
    if nonnegative and not v >= 0:
        raise AWInputError(f"bench parameters: '{section}.{key}' must be >= 0, got {v}")
    return float(v)


@dataclass(frozen=True)
class BenchParameters:
    """Numbers of eqs. (29)–(30) plus the actuator models (see the JSON for sources).

    Attributes
    ----------
    theta_E, theta_D : float
        Engine and dynamometer inertias θ_E, θ_D [kg m²].
    c, d : float
        Shaft stiffness [Nm/rad] and damping [Nm s/rad] of eq. (29).
    pedal_wn, pedal_zeta, pedal_delay : float
        Pedal low-pass ω_α [rad/s], ζ_α, dead time [s].
    dyno_wn, dyno_zeta : float
        Dynamometer low-pass ω_D,act [rad/s], ζ_D.
    alpha_min, alpha_max, T_D_min, T_D_max : float
        Actuator limits of eq. (30) [%, Nm].
    pade_order : int
        Order of the Padé approximation of the pedal dead time (design model).
    n0_rpm, T_S0 : float
        Requested operating point (engine speed [rpm], shaft torque [Nm]).
    u_range, y_range : tuple of float
        Input and output scaling ranges (pedal %, dyno Nm; T_S Nm, n rpm).
    """

    theta_E: float  # noqa: N815 (paper symbol θ_E)
    theta_D: float  # noqa: N815 (paper symbol θ_D)
    c: float
    d: float
    pedal_wn: float
    pedal_zeta: float
    pedal_delay: float
    dyno_wn: float
    dyno_zeta: float
    alpha_min: float
    alpha_max: float
    T_D_min: float
    T_D_max: float
    pade_order: int
    n0_rpm: float
    T_S0: float
    u_range: tuple[float, float]
    y_range: tuple[float, float]

    @classmethod
    def from_dict(cls, d: dict) -> BenchParameters:
        """Read and validate the model parameters of a parameter dict.

        Parameters
        ----------
        d : dict
            A parameter dict (sections ``mechanics``, ``actuators``, ``operating_point``,
            ``scaling``).

        Returns
        -------
        BenchParameters

        Raises
        ------
        AWInputError
            An entry is missing, not a finite number, or out of its range (inertias,
            stiffness, natural frequencies, damping ratios and scaling ranges > 0; shaft
            damping and dead time >= 0; limits ordered; Padé order a non-negative integer).
        """
        pos = {"positive": True}
        pade = entry(d, "actuators", "pade_order")
        if isinstance(pade, bool) or not isinstance(pade, int) or pade < 0:
            raise AWInputError("bench parameters: 'actuators.pade_order' must be an integer "
                               f">= 0, got {pade!r}")
        p = cls(
            theta_E=_number(d, "mechanics", "theta_E", **pos),
            theta_D=_number(d, "mechanics", "theta_D", **pos),
            c=_number(d, "mechanics", "c", **pos),
            d=_number(d, "mechanics", "d", nonnegative=True),
            pedal_wn=_number(d, "actuators", "pedal_wn", **pos),
            pedal_zeta=_number(d, "actuators", "pedal_zeta", **pos),
            pedal_delay=_number(d, "actuators", "pedal_delay", nonnegative=True),
            dyno_wn=_number(d, "actuators", "dyno_wn", **pos),
            dyno_zeta=_number(d, "actuators", "dyno_zeta", **pos),
            alpha_min=_number(d, "actuators", "alpha_min"),
            alpha_max=_number(d, "actuators", "alpha_max"),
            T_D_min=_number(d, "actuators", "T_D_min"),
            T_D_max=_number(d, "actuators", "T_D_max"),
            pade_order=int(pade),
            n0_rpm=_number(d, "operating_point", "speed", **pos),
            T_S0=_number(d, "operating_point", "shaft_torque"),
            u_range=(_number(d, "scaling", "u_range_pedal", **pos),
                     _number(d, "scaling", "u_range_dyno", **pos)),
            y_range=(_number(d, "scaling", "y_range_torque", **pos),
                     _number(d, "scaling", "y_range_speed", **pos)),
        )
        if not p.alpha_min < p.alpha_max or not p.T_D_min < p.T_D_max:
            raise AWInputError("bench parameters: actuator limits must satisfy alpha_min < "
                               "alpha_max and T_D_min < T_D_max")
        return p

    @property
    def x_range(self) -> tuple[float, ...]:
        """State scaling of the scaled deviation model, in the order of ``STATE_NAMES``.

        Δφ: T_S range / c; ω_D, ω_E: the speed range in rad/s; T_E: T_S range; α: pedal range;
        α̇: pedal range · ω_α; T_D: dyno range; Ṫ_D: dyno range · ω_D,act.

        Returns
        -------
        tuple of float
            Eight positive ranges.
        """
        w = self.y_range[1] / RPM_PER_RAD_S
        return (
            self.y_range[0] / self.c, w, w, self.y_range[0],
            self.u_range[0], self.u_range[0] * self.pedal_wn,
            self.u_range[1], self.u_range[1] * self.dyno_wn,
        )
