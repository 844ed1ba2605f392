"""The entries of the sweep's ranges file (``aw/data/bench_ranges.json``): a sampled
coordinate (:class:`Dimension`), a value that is not varied (:class:`FixedEntry`), and the
checks every ranged entry passes (:func:`range_error`), and the paths that address a value of
the parameter dict (:func:`resolve`, :func:`set_path`)."""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from aw.bench.parameters import entry
from aw.errors import AWInputError

__all__ = ["SCALES", "Dimension", "FixedEntry", "finite", "path_name", "range_error",
           "resolve", "set_path", "text"]

#: How a range is sampled: uniform in the value or in its logarithm.
SCALES = ("linear", "log")

Path_ = tuple[str | int, ...]


@dataclass(frozen=True)
class Dimension:
    """One sampled coordinate of the space.

    Attributes
    ----------
    name : str
        Unique name: ``"section.key[.index...]"`` for a bench value (or the entry's
        ``name``), ``"scenario.<family>.<parameter>"`` for a scenario parameter,
        ``"scenario.family"`` for the coordinate that picks the family.
    group : str
        ``"bench"``, ``"scenario"`` or ``"family"``.
    key : tuple or str
        The path into the parameter dict (bench), ``(family, parameter)`` (scenario) or
        ``"family"``.
    low, high : float
        The range, ``low < high``.
    scale : str
        ``"linear"`` (uniform in the value) or ``"log"`` (uniform in its logarithm).
    unit : str
        Unit of the sampled value.
    reason : str
        Why the range is plausible.
    transform : str
        ``"set"`` (the sample is the value) or ``"scale"`` (the sample multiplies every
        number of the list at the path).
    """

    name: str
    group: str
    key: Path_ | str
    low: float
    high: float
    scale: str
    unit: str
    reason: str
    transform: str = "set"

    def value(self, u: float) -> float:
        """The value at the unit coordinate ``u`` in [0, 1].

        Parameters
        ----------
        u : float
            Unit coordinate.

        Returns
        -------
        float
            ``low + u (high − low)`` (linear) or ``low (high/low)^u`` (log).
        """
        if self.scale == "log":
            return float(math.exp(math.log(self.low) + u * math.log(self.high / self.low)))
        return float(self.low + u * (self.high - self.low))

    def unit_coordinate(self, value: float) -> float:
        """The inverse of ``value``: where ``value`` lies in the range, in [0, 1].

        Parameters
        ----------
        value : float
            A value of the dimension.

        Returns
        -------
        float
        """
        if self.scale == "log":
            return math.log(value / self.low) / math.log(self.high / self.low)
        return (value - self.low) / (self.high - self.low)


@dataclass(frozen=True)
class FixedEntry:
    """A value that is not varied.

    Attributes
    ----------
    key : tuple
        The path into the parameter dict, or ``(family, parameter)``.
    reason : str
        Why it is not varied.
    value : float or None
        The value (scenario parameters only; bench values keep the base bench's).
    """

    key: Path_ | str
    reason: str
    value: float | None = None



def finite(x: Any) -> bool:
    """Whether ``x`` is a finite int or float (not a bool)."""
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def text(e: Mapping[str, Any], key: str) -> str | None:
    """The non-blank string at ``e[key]``, else ``None``."""
    v = e.get(key)
    return v if isinstance(v, str) and v.strip() else None


def range_error(e: Mapping[str, Any]) -> str | None:
    """What is wrong with a ranged entry's range, scale, unit or reason (``None``: nothing)."""
    r, scale = e.get("range"), e.get("scale")
    if not isinstance(r, list) or len(r) != 2 or not all(finite(x) for x in r) \
            or not r[0] < r[1]:
        return "'range' must be [low, high] with finite low < high"
    if scale not in SCALES:
        return f"'scale' must be one of {SCALES}, got {scale!r}"
    if scale == "log" and not r[0] > 0:
        return "a 'log' range needs low > 0"
    if text(e, "unit") is None or text(e, "reason") is None:
        return "needs a 'unit' and a non-empty 'reason'"
    return None


def path_name(path: Sequence[str | int]) -> str:
    """``section.key.index...`` of a path."""
    return ".".join(str(p) for p in path)


def resolve(raw: Mapping[str, Any], path: Sequence[str | int]) -> Any:
    """The value at ``path`` of a parameter dict: ``raw[s][k]["value"][i]...``.

    Raises
    ------
    AWInputError
        The path does not lead to a value.
    """
    if len(path) < 2:
        raise AWInputError(f"path {list(path)!r}: needs at least [section, key]")
    section, key = path[0], path[1]
    if not isinstance(section, str) or not isinstance(key, str):
        raise AWInputError(f"path {list(path)!r}: section and key must be strings")
    if section == "references" and key == "profiles" and len(path) >= 3:
        profiles = raw.get("references", {}).get("profiles", {})
        if path[2] not in profiles:
            raise AWInputError(f"path {path_name(path)}: no such reference profile")
        return profiles[path[2]].get("value")
    node = entry(dict(raw), section, key)
    for i, p in enumerate(path[2:], start=2):
        ok = (isinstance(node, dict) and isinstance(p, str) and p in node) or \
             (isinstance(node, list) and isinstance(p, int) and not isinstance(p, bool)
              and 0 <= p < len(node))
        if not ok:
            raise AWInputError(f"path {path_name(path)}: no element {p!r} at "
                               f"{path_name(path[:i])}")
        node = node[p]
    return node


def set_path(raw: dict, path: Sequence[str | int], value: Any) -> None:
    """Replace the value at ``path`` of a parameter dict (in place).

    Raises
    ------
    AWInputError
        The path does not lead to a value.
    """
    resolve(raw, path)  # raises if missing
    item = raw[path[0]][path[1]]
    if len(path) == 2:
        item["value"] = copy.deepcopy(value)
        return
    node = item["value"]
    for p in path[2:-1]:
        node = node[p]
    node[path[-1]] = copy.deepcopy(value)
