"""The parameter space of the sweep: plausible ranges of the bench and of its scenarios.

The ranges are package data, ``aw/data/bench_ranges.json``: one entry per varied value of
``aw/data/bench_parameters.json`` (addressed by a path ``[section, key, index...]``), one
``fixed`` entry with its reason for every value that is not varied, and the parametrised
reference scenario ``step_during_ramp`` with the ranges of its parameters.

A point of the space is a function of ``(index, seed)`` alone: point ``index`` of the scrambled
Sobol sequence of ``scipy.stats.qmc.Sobol`` (dimension = number of ranges, scrambling drawn
from ``numpy.random.default_rng(seed)``), mapped to the ranges linearly or in the logarithm.
Sobol sequences are prefix-stable: drawing more points never changes the earlier ones, so a
sweep can be extended or resumed point by point. The point is also a function of the ranges
file: changing it (adding a range, reordering) changes every point.

* :class:`ParameterSpace` — the ranges (``from_file``), ``dimensions``, ``sample(index, seed)``;
* :func:`bench_for` — the sampled ``aw.bench.Bench`` of a point;
* :func:`profile_for` — the point's reference profile, an entry of the shape of
  ``references.profiles`` of the parameter file;
* :func:`family_profile` — the breakpoints of a ``step_during_ramp`` scenario;
* :func:`with_paths` — a bench with values replaced at (nested) paths.
"""

from __future__ import annotations

import copy
import json
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import qmc

from aw.bench import Bench
from aw.bench.parameters import PARAMETERS_FILE, entry, package_data, read_parameters
from aw.bench.torque_map import TorqueMapRule
from aw.errors import AWInputError

__all__ = [
    "RANGES_FILE",
    "SCENARIO_FAMILY",
    "SCENARIO_PARAMETERS",
    "Dimension",
    "FixedEntry",
    "ParameterSpace",
    "bench_for",
    "family_profile",
    "profile_for",
    "with_paths",
]

RANGES_FILE = "bench_ranges.json"
#: The parametrised scenario of the ranges file.
SCENARIO_FAMILY = "step_during_ramp"
#: The parameters of ``step_during_ramp`` (each ranged or fixed in the ranges file).
SCENARIO_PARAMETERS: tuple[str, ...] = (
    "load_fraction", "delta_n", "ramp_time", "step_phase", "t_start", "hold", "settle",
)
_SCALES = ("linear", "log")
_TRANSFORMS = ("set", "scale")

Path_ = tuple[str | int, ...]


# ---------------------------------------------------------------------------- entries


@dataclass(frozen=True)
class Dimension:
    """One sampled coordinate of the space.

    Attributes
    ----------
    name : str
        Unique name: ``"section.key[.index...]"`` for a bench value (or the entry's
        ``name``), ``"scenario.<parameter>"`` for a scenario parameter.
    group : str
        ``"bench"`` or ``"scenario"``.
    key : tuple or str
        The path into the parameter dict (bench) or the scenario parameter's name.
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
    key : tuple or str
        The path into the parameter dict, or a scenario parameter's name.
    reason : str
        Why it is not varied.
    value : float or None
        The value (scenario parameters only; bench values keep the base bench's).
    """

    key: Path_ | str
    reason: str
    value: float | None = None


# ---------------------------------------------------------------------------- paths


def _path_name(path: Sequence[str | int]) -> str:
    return ".".join(str(p) for p in path)


def _resolve(raw: Mapping[str, Any], path: Sequence[str | int]) -> Any:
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
            raise AWInputError(f"path {_path_name(path)}: no such reference profile")
        return profiles[path[2]].get("value")
    node = entry(dict(raw), section, key)
    for i, p in enumerate(path[2:], start=2):
        ok = (isinstance(node, dict) and isinstance(p, str) and p in node) or \
             (isinstance(node, list) and isinstance(p, int) and not isinstance(p, bool)
              and 0 <= p < len(node))
        if not ok:
            raise AWInputError(f"path {_path_name(path)}: no element {p!r} at "
                               f"{_path_name(path[:i])}")
        node = node[p]
    return node


def _set_path(raw: dict, path: Sequence[str | int], value: Any) -> None:
    _resolve(raw, path)  # raises if missing
    item = raw[path[0]][path[1]]
    if len(path) == 2:
        item["value"] = copy.deepcopy(value)
        return
    node = item["value"]
    for p in path[2:-1]:
        node = node[p]
    node[path[-1]] = copy.deepcopy(value)


def with_paths(base: Bench, changes: Mapping[Sequence[str | int], Any]) -> Bench:
    """A new bench with values replaced at (nested) paths.

    The nested counterpart of ``Bench.with_values``: a path ``(section, key)`` replaces the
    entry's ``value``, a longer path ``(section, key, k, ...)`` an element of it (dict key or
    list index), e.g. ``("hinf", "W1_torque", "wb")`` or ``("engine",
    "friction_coefficients", 0)``.

    Parameters
    ----------
    base : Bench
        The bench to start from (its ``raw`` is deep-copied, not changed).
    changes : Mapping
        ``{path: value}``.

    Returns
    -------
    Bench
        Built by ``Bench.from_dict``; with the base's torque map unless an ``engine`` entry
        changed, in which case the map is generated from the new rule.

    Raises
    ------
    AWInputError
        A path does not exist, or the new parameters are malformed.
    """
    raw = copy.deepcopy(base.raw)
    for path, value in changes.items():
        _set_path(raw, tuple(path), value)
    engine_changed = any(tuple(path)[0] == "engine" for path in changes)
    return Bench.from_dict(raw, torque_map=None if engine_changed else base.torque_map,
                           source=f"{base.source} (modified)")


# ---------------------------------------------------------------------------- the space


def _finite(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _text(e: Mapping[str, Any], key: str) -> str | None:
    v = e.get(key)
    return v if isinstance(v, str) and v.strip() else None


def _range_error(e: Mapping[str, Any]) -> str | None:
    r, scale = e.get("range"), e.get("scale")
    if not isinstance(r, list) or len(r) != 2 or not all(_finite(x) for x in r) \
            or not r[0] < r[1]:
        return "'range' must be [low, high] with finite low < high"
    if scale not in _SCALES:
        return f"'scale' must be one of {_SCALES}, got {scale!r}"
    if scale == "log" and not r[0] > 0:
        return "a 'log' range needs low > 0"
    if _text(e, "unit") is None or _text(e, "reason") is None:
        return "needs a 'unit' and a non-empty 'reason'"
    return None


def _covers(prefix: Sequence[Any], path: Sequence[Any]) -> bool:
    return len(prefix) <= len(path) and tuple(path[:len(prefix)]) == tuple(prefix)


class ParameterSpace:
    """The plausible family of benches and scenarios (``aw/data/bench_ranges.json``).

    Build it with ``ParameterSpace.from_file()`` (the shipped ranges) or ``from_dict``.

    Parameters
    ----------
    dimensions : sequence of Dimension
        The sampled coordinates, bench values first, in the file's order.
    fixed : sequence of FixedEntry
        Bench values that are not varied (with reasons).
    scenario_fixed : sequence of FixedEntry
        Scenario parameters that are not varied (with their values).
    base : dict
        The parameter dict the paths were checked against; ``transform: scale`` multiplies
        its lists.
    source : str
        Where the ranges came from.

    Examples
    --------
    >>> space = ParameterSpace.from_file()
    >>> point = space.sample(0, seed=1)
    >>> sorted(point)
    ['bench', 'index', 'scenario', 'seed', 'values']
    """

    def __init__(self, dimensions: Sequence[Dimension], fixed: Sequence[FixedEntry],
                 scenario_fixed: Sequence[FixedEntry], base: Mapping[str, Any],
                 source: str = "<dict>") -> None:
        self._dimensions = tuple(dimensions)
        self._fixed = tuple(fixed)
        self._scenario_fixed = tuple(scenario_fixed)
        self._base = copy.deepcopy(dict(base))
        self.source = source

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_file(cls, path: str | Path | Traversable | None = None,
                  base: Mapping[str, Any] | None = None) -> ParameterSpace:
        """Read a ranges file.

        Parameters
        ----------
        path : str, Path or Traversable, optional
            The JSON file; default the package data ``aw/data/bench_ranges.json``
            (``importlib.resources``).
        base : Mapping, optional
            The parameter dict the paths address; default the shipped
            ``aw/data/bench_parameters.json``.

        Returns
        -------
        ParameterSpace

        Raises
        ------
        AWInputError
            The file cannot be read, is not JSON, or has malformed entries (one line each).
        """
        if path is None:
            src: Traversable | Path = resources.files("aw") / "data" / RANGES_FILE
            where = f"package data aw/data/{RANGES_FILE}"
        else:
            src = Path(path) if isinstance(path, str) else path
            where = str(src)
        try:
            text = src.read_text(encoding="utf-8")
        except OSError as exc:
            raise AWInputError(f"cannot read bench ranges '{where}': {exc}") from None
        try:
            d = json.loads(text)
        except json.JSONDecodeError as exc:
            raise AWInputError(f"bench ranges '{where}': not valid JSON: {exc.msg} at line "
                               f"{exc.lineno} column {exc.colno}") from None
        return cls.from_dict(d, base=base, source=where)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], base: Mapping[str, Any] | None = None,
                  source: str = "<dict>") -> ParameterSpace:
        """Validate a parsed ranges dict.

        Parameters
        ----------
        d : Mapping
            ``{"parameters": [...], "fixed": [...], "scenario": {"family", "parameters",
            "fixed"}}`` (see the file's ``description``).
        base : Mapping, optional
            The parameter dict the paths address; default the shipped parameters.
        source : str
            Origin, for messages and ``repr``.

        Returns
        -------
        ParameterSpace

        Raises
        ------
        AWInputError
            Malformed entries, one line per entry: a path that does not exist in ``base``,
            a bad range or scale, a missing unit or reason, a duplicate or overlapping path,
            a scenario that is not ``step_during_ramp`` or lacks one of its parameters.
        """
        if base is None:
            base = read_parameters(package_data(PARAMETERS_FILE))
        errors: list[str] = []
        dims: list[Dimension] = []
        fixed: list[FixedEntry] = []
        scen_fixed: list[FixedEntry] = []
        if not isinstance(d, Mapping):
            raise AWInputError(f"bench ranges {source}: the top level must be an object")

        params = d.get("parameters")
        if not isinstance(params, list):
            errors.append("'parameters' must be a list of entries")
            params = []
        for i, e in enumerate(params):
            where = f"parameters[{i}]"
            if not isinstance(e, Mapping):
                errors.append(f"{where}: must be an object")
                continue
            path = e.get("path")
            if not isinstance(path, list) or len(path) < 2:
                errors.append(f"{where}: 'path' must be a list [section, key, ...]")
                continue
            where = f"{where} ({_path_name(path)})"
            try:
                target = _resolve(base, path)
            except AWInputError as exc:
                errors.append(f"{where}: {exc}")
                continue
            transform = e.get("transform", "set")
            msg = _range_error(e)
            if msg is None and transform not in _TRANSFORMS:
                msg = f"'transform' must be one of {_TRANSFORMS}, got {transform!r}"
            if msg is None and transform == "set" and not _finite(target):
                msg = "'set' needs a number at the path (use transform 'scale' for a list)"
            if msg is None and transform == "scale" and not (
                    isinstance(target, list) and target and all(_finite(x) for x in target)):
                msg = "'scale' needs a list of numbers at the path"
            name = e.get("name", _path_name(path))
            if msg is None and (not isinstance(name, str) or not name):
                msg = "'name' must be a non-empty string"
            if msg is not None:
                errors.append(f"{where}: {msg}")
                continue
            dims.append(Dimension(name=name, group="bench", key=tuple(path),
                                  low=float(e["range"][0]), high=float(e["range"][1]),
                                  scale=e["scale"], unit=e["unit"], reason=e["reason"],
                                  transform=transform))

        fixed_in = d.get("fixed", [])
        if not isinstance(fixed_in, list):
            errors.append("'fixed' must be a list of entries")
            fixed_in = []
        for i, e in enumerate(fixed_in):
            path = e.get("path") if isinstance(e, Mapping) else None
            where = f"fixed[{i}]" + (f" ({_path_name(path)})" if isinstance(path, list)
                                      else "")
            if not isinstance(path, list) or len(path) < 2:
                errors.append(f"{where}: needs 'path' [section, key, ...]")
                continue
            try:
                _resolve(base, path)
            except AWInputError as exc:
                errors.append(f"{where}: {exc}")
                continue
            if _text(e, "reason") is None:
                errors.append(f"{where}: needs a non-empty 'reason'")
                continue
            fixed.append(FixedEntry(key=tuple(path), reason=e["reason"]))

        keys = [dim.key for dim in dims] + [f.key for f in fixed]
        for i, a in enumerate(keys):
            for b in keys[i + 1:]:
                if _covers(a, b) or _covers(b, a):
                    errors.append(f"path {_path_name(a)} and path {_path_name(b)} overlap "
                                  "(each value is ranged or fixed once)")

        scen = d.get("scenario")
        if not isinstance(scen, Mapping) or scen.get("family") != SCENARIO_FAMILY:
            errors.append(f"'scenario' must be an object with family '{SCENARIO_FAMILY}'")
            scen = {}
        seen: list[str] = []
        for i, e in enumerate(scen.get("parameters", [])):
            name = e.get("name") if isinstance(e, Mapping) else None
            where = f"scenario.parameters[{i}] ({name})"
            if name not in SCENARIO_PARAMETERS:
                errors.append(f"{where}: 'name' must be one of {SCENARIO_PARAMETERS}")
                continue
            msg = _range_error(e)
            if msg is not None:
                errors.append(f"{where}: {msg}")
                continue
            seen.append(name)
            dims.append(Dimension(name=f"scenario.{name}", group="scenario", key=name,
                                  low=float(e["range"][0]), high=float(e["range"][1]),
                                  scale=e["scale"], unit=e["unit"], reason=e["reason"]))
        for i, e in enumerate(scen.get("fixed", [])):
            name = e.get("name") if isinstance(e, Mapping) else None
            where = f"scenario.fixed[{i}] ({name})"
            if name not in SCENARIO_PARAMETERS:
                errors.append(f"{where}: 'name' must be one of {SCENARIO_PARAMETERS}")
                continue
            if not _finite(e.get("value")) or _text(e, "reason") is None:
                errors.append(f"{where}: needs a finite 'value' and a non-empty 'reason'")
                continue
            seen.append(name)
            scen_fixed.append(FixedEntry(key=name, reason=e["reason"],
                                         value=float(e["value"])))
        if scen:
            for name in SCENARIO_PARAMETERS:
                n = seen.count(name)
                if n != 1:
                    errors.append(f"scenario parameter '{name}': ranged or fixed "
                                  f"{n} times (needs exactly once)")

        names = [dim.name for dim in dims]
        for name in sorted({n for n in names if names.count(n) > 1}):
            errors.append(f"dimension name '{name}' is used more than once")
        if errors:
            raise AWInputError(f"bench ranges {source}: {len(errors)} malformed "
                               "entr" + ("y" if len(errors) == 1 else "ies") + ":\n"
                               + "\n".join(f"  {m}" for m in errors))
        return cls(dims, fixed, scen_fixed, base, source=source)

    # ------------------------------------------------------------------ description

    @property
    def dimensions(self) -> tuple[Dimension, ...]:
        """The sampled coordinates: bench values, then scenario parameters."""
        return self._dimensions

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the dimensions, in sampling order."""
        return tuple(d.name for d in self._dimensions)

    @property
    def bounds(self) -> np.ndarray:
        """(d, 2) array of [low, high] per dimension."""
        return np.array([[d.low, d.high] for d in self._dimensions], dtype=float)

    @property
    def scales(self) -> tuple[str, ...]:
        """``"linear"`` or ``"log"`` per dimension."""
        return tuple(d.scale for d in self._dimensions)

    @property
    def fixed(self) -> tuple[FixedEntry, ...]:
        """The bench values that are not varied, with their reasons."""
        return self._fixed

    @property
    def scenario_fixed(self) -> dict[str, float]:
        """The scenario parameters that are not varied: ``{name: value}``."""
        return {str(f.key): float(f.value) for f in self._scenario_fixed
                if f.value is not None}

    @property
    def base(self) -> dict:
        """The parameter dict the paths address (a fresh copy)."""
        return copy.deepcopy(self._base)

    def __len__(self) -> int:
        return len(self._dimensions)

    def __repr__(self) -> str:
        return f"ParameterSpace({len(self)} dimensions from {self.source})"

    def covers(self, path: Sequence[str | int]) -> bool:
        """Whether the value at ``path`` is ranged or fixed (by it or by a prefix of it).

        Parameters
        ----------
        path : sequence
            A path into the parameter dict.

        Returns
        -------
        bool
        """
        keys = [d.key for d in self._dimensions if d.group == "bench"] + \
            [f.key for f in self._fixed]
        return any(_covers(k, tuple(path)) for k in keys)

    def outside(self, raw: Mapping[str, Any]) -> list[str]:
        """The ranged bench values of a parameter dict that lie outside their plausible
        ranges, one line each (empty: every value is inside).

        A ``set`` dimension compares the value at its path; a ``scale`` dimension the ratio of
        every number of the list at its path to the base's (all ratios must lie in the range).

        Parameters
        ----------
        raw : Mapping
            A parameter dict in the shape of the base.

        Returns
        -------
        list of str

        Raises
        ------
        AWInputError
            A ranged path does not lead to a value.
        """
        lines = []
        for d in self._dimensions:
            if d.group != "bench":
                continue
            value = _resolve(raw, d.key)
            if d.transform == "scale":
                base = np.asarray(_resolve(self._base, d.key), dtype=float)
                ratio = np.asarray(value, dtype=float) / base
                bad = ratio.shape != base.shape or not (
                    d.low <= ratio.min() and ratio.max() <= d.high)
                shown = f"factor {ratio.min():.4g}–{ratio.max():.4g}" if ratio.size else "empty"
            else:
                bad = not (_finite(value) and d.low <= float(value) <= d.high)
                shown = f"{value}"
            if bad:
                lines.append(f"{d.name} = {shown} {d.unit} outside its plausible range "
                             f"[{d.low:g}, {d.high:g}]")
        return lines

    # ------------------------------------------------------------------ sampling

    def unit_point(self, index: int, seed: int) -> np.ndarray:
        """Point ``index`` of the scrambled Sobol sequence of ``seed``, in [0, 1)^d.

        One point is cheap: the generator is fast-forwarded to ``index`` and draws one
        point. The result is the ``index``-th row of any longer draw of the same sequence
        (``Sobol.random_base2(m)`` with 2^m > index).

        Parameters
        ----------
        index : int
            Position in the sequence, >= 0.
        seed : int
            Seed of the scrambling (``numpy.random.default_rng(seed)``), >= 0.

        Returns
        -------
        numpy.ndarray
            (d,).

        Raises
        ------
        AWInputError
            ``index`` or ``seed`` is not a non-negative integer.
        """
        for what, v in (("index", index), ("seed", seed)):
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 0:
                raise AWInputError(f"{what} must be an integer >= 0, got {v!r}")
        sobol = qmc.Sobol(len(self), scramble=True, rng=np.random.default_rng(int(seed)))
        if index:
            sobol.fast_forward(int(index))
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*balance properties.*")
            return sobol.random(1)[0]

    def from_unit(self, u: Sequence[float], *, index: int = -1, seed: int = -1) -> dict:
        """The point at unit coordinates ``u`` (see ``sample``).

        Parameters
        ----------
        u : sequence of float
            (d,) coordinates in [0, 1].
        index, seed : int
            Recorded in the point.

        Returns
        -------
        dict
            As ``sample``.
        """
        u = np.asarray(u, dtype=float)
        if u.shape != (len(self),) or np.any(u < 0) or np.any(u > 1):
            raise AWInputError(f"unit point must have shape ({len(self)},) in [0, 1]")
        bench: dict[Path_, Any] = {}
        scenario: dict[str, float] = {}
        values: dict[str, float] = {}
        for dim, x in zip(self._dimensions, u, strict=True):
            v = dim.value(float(x))
            values[dim.name] = v
            if dim.group == "scenario":
                scenario[str(dim.key)] = v
            elif dim.transform == "scale":
                assert isinstance(dim.key, tuple)
                bench[dim.key] = [float(b) * v for b in _resolve(self._base, dim.key)]
            else:
                assert isinstance(dim.key, tuple)
                bench[dim.key] = v
        for name, v in self.scenario_fixed.items():
            scenario[name] = v
        return {"index": int(index), "seed": int(seed), "bench": bench,
                "scenario": scenario, "values": values}

    def sample(self, index: int, seed: int) -> dict:
        """Point ``index`` of the space for ``seed``: deterministic from (index, seed).

        Parameters
        ----------
        index : int
            Position in the Sobol sequence, >= 0.
        seed : int
            Seed of the scrambling, >= 0.

        Returns
        -------
        dict
            ``{"index", "seed", "bench": {path: value}, "scenario": {name: value},
            "values": {dimension name: sampled number}}``. ``bench`` holds what to set in
            the parameter dict (for a ``scale`` dimension: the base list times the factor);
            ``scenario`` every ``step_during_ramp`` parameter (ranged and fixed); ``values``
            the sampled numbers, flat (for a record).
        """
        return self.from_unit(self.unit_point(index, seed), index=index, seed=seed)


# ---------------------------------------------------------------------------- benches, profiles


def bench_for(point: Mapping[str, Any], base: Bench | None = None, *,
              profile_name: str | None = None) -> Bench:
    """The bench of a sampled point.

    Parameters
    ----------
    point : Mapping
        A point of ``ParameterSpace.sample`` (its ``"bench"`` changes are applied).
    base : Bench, optional
        The bench to change; default ``Bench.default()``.
    profile_name : str, optional
        If given, the point's scenario (``profile_for``) is added to the bench's reference
        profiles under this name, so ``Study(bench).simulate(L, profile=profile_name)`` runs
        it.

    Returns
    -------
    Bench

    Raises
    ------
    AWInputError
        A path does not exist or the parameters are malformed (trim and linearisation are
        not computed here: they fail later, on first access).
    """
    base = Bench.default() if base is None else base
    bench = with_paths(base, point["bench"])
    if profile_name is None:
        return bench
    raw = copy.deepcopy(bench.raw)
    raw["references"]["profiles"][profile_name] = profile_for(point, base)
    return Bench(raw=raw, torque_map=bench.torque_map, source=bench.source)


def family_profile(T0: float, n0: float, T_target: float, delta_n: float, t_start: float,
                   ramp_time: float, step_phase: float, hold: float,
                   settle: float) -> dict[str, Any]:
    """Breakpoints of a ``step_during_ramp`` scenario.

    From (T0, n0): the speed ramps by ``delta_n`` over ``ramp_time`` from ``t_start``; the
    shaft torque steps to ``T_target`` at ``t_step = t_start + step_phase · ramp_time``; at
    ``t_down = max(t_step + hold, t_start + ramp_time)`` it steps back to T0 and the speed
    ramps back to n0 over ``ramp_time``; the run ends ``settle`` after that.

    Parameters
    ----------
    T0, n0 : float
        Start (the operating point) [Nm], [rpm].
    T_target : float
        Shaft torque after the step [Nm].
    delta_n : float
        Speed change [rpm].
    t_start, ramp_time, hold, settle : float
        Timing [s]; ``ramp_time``, ``hold`` > 0, ``t_start``, ``settle`` >= 0.
    step_phase : float
        In [0, 1].

    Returns
    -------
    dict
        ``{"t", "T_S", "n", "duration"}`` as in ``references.profiles.*.value``; a repeated
        time is a step.

    Raises
    ------
    AWInputError
        A timing value is out of its domain.
    """
    if not (ramp_time > 0 and hold > 0 and t_start >= 0 and settle >= 0
            and 0 <= step_phase <= 1):
        raise AWInputError("step_during_ramp: needs ramp_time, hold > 0, t_start, settle >= 0 "
                           "and step_phase in [0, 1]")
    t_step = t_start + step_phase * ramp_time
    t_up = t_start + ramp_time
    t_down = max(t_step + hold, t_up)
    t_back = t_down + ramp_time
    end = t_back + settle
    knots_t = [0.0, t_start, t_up, t_down, t_back, end]
    knots_n = [n0, n0, n0 + delta_n, n0 + delta_n, n0, n0]
    t: list[float] = []
    T: list[float] = []
    n: list[float] = []
    for x in sorted({0.0, t_start, t_step, t_up, t_down, t_back, end}):
        nx = float(np.interp(x, knots_t, knots_n))
        if x == t_step:
            t += [x, x]
            T += [T0, T_target]
            n += [nx, nx]
        elif x == t_down:
            t += [x, x]
            T += [T_target, T0]
            n += [nx, nx]
        else:
            t.append(x)
            T.append(T_target if t_step < x < t_down else T0)
            n.append(nx)
    return {"t": [float(v) for v in t], "T_S": [float(v) for v in T],
            "n": [float(v) for v in n], "duration": float(end)}


def profile_for(point: Mapping[str, Any], base: Bench | None = None) -> dict[str, Any]:
    """The reference profile of a point's scenario, in the JSON shape of the parameter
    file's ``references.profiles`` entries.

    The scenario starts at the point's operating point (the bench's trim); its target torque
    is ``load_fraction`` times the point's full-load torque at the target speed.

    Parameters
    ----------
    point : Mapping
        A point of ``ParameterSpace.sample``.
    base : Bench, optional
        The bench the point changes; default ``Bench.default()`` (only its parameters are
        read: no bench is built).

    Returns
    -------
    dict
        ``{"value": {"t", "T_S", "n", "duration"}, "unit", "assumption", "reason"}``.
    """
    raw = read_parameters(package_data(PARAMETERS_FILE)) if base is None else \
        copy.deepcopy(base.raw)
    for path, value in point["bench"].items():
        _set_path(raw, tuple(path), value)
    s = dict(point["scenario"])
    missing = [k for k in SCENARIO_PARAMETERS if k not in s]
    if missing:
        raise AWInputError(f"scenario of the point lacks {missing}")
    T0 = float(entry(raw, "operating_point", "shaft_torque"))
    n0 = float(entry(raw, "operating_point", "speed"))
    n_target = n0 + float(s["delta_n"])
    T_max = float(TorqueMapRule.from_dict(raw).full_load_torque(n_target))
    T_target = float(s["load_fraction"]) * T_max
    value = family_profile(T0, n0, T_target, float(s["delta_n"]), float(s["t_start"]),
                           float(s["ramp_time"]), float(s["step_phase"]), float(s["hold"]),
                           float(s["settle"]))
    pretty = ", ".join(f"{k} {float(s[k]):.6g}" for k in SCENARIO_PARAMETERS)
    return {
        "value": value,
        "unit": "s, Nm, rpm",
        "assumption": f"scenario {SCENARIO_FAMILY} of point {point.get('index')} (seed "
                      f"{point.get('seed')}): {pretty}; from {T0:.6g} Nm, {n0:.6g} rpm to "
                      f"{T_target:.6g} Nm ({float(s['load_fraction']):.3g} x full load "
                      f"{T_max:.6g} Nm at {n_target:.6g} rpm)",
        "reason": "sampled from the scenario ranges of aw/data/bench_ranges.json",
    }
