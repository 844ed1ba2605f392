"""The parameter space of the sweep: plausible ranges of the bench and of its scenarios.

The ranges are package data, ``aw/data/bench_ranges.json``: one entry per varied value of
``aw/data/bench_parameters.json`` (addressed by a path ``[section, key, index...]``), one
``fixed`` entry with its reason for every value that is not varied, and the scenario families
(``aw.study.sweep.scenarios``) with the ranges of their parameters.

A point of the space is a function of ``(index, seed)`` alone: point ``index`` of the scrambled
Sobol sequence of ``scipy.stats.qmc.Sobol`` (dimension = number of ranges, scrambling drawn
from ``numpy.random.default_rng(seed)``), mapped to the ranges linearly or in the logarithm.
One coordinate picks the scenario family; every family's parameters have coordinates of their
own, and a point uses those of its family. Sobol sequences are prefix-stable: drawing more
points never changes the earlier ones, so a sweep can be extended or resumed point by point.
The point is also a function of the ranges file: changing it (adding a range, reordering)
changes every point.

* :class:`ParameterSpace` — the ranges (``from_file``), ``dimensions``, ``sample(index, seed)``;
* :func:`bench_for` — the sampled ``aw.bench.Bench`` of a point;
* :func:`with_paths` — a bench with values replaced at (nested) paths.
"""

from __future__ import annotations

import copy
import json
import warnings
from collections.abc import Mapping, Sequence
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import qmc

from aw.bench import Bench
from aw.bench.parameters import PARAMETERS_FILE, package_data, read_parameters
from aw.errors import AWInputError
from aw.study.sweep.entries import (
    Dimension,
    FixedEntry,
    finite,
    path_name,
    range_error,
    resolve,
    set_path,
    text,
)
from aw.study.sweep.scenarios import profile_for, read_scenarios

__all__ = ["RANGES_FILE", "ParameterSpace", "bench_for", "with_paths"]

RANGES_FILE = "bench_ranges.json"
_TRANSFORMS = ("set", "scale")

Path_ = tuple[str | int, ...]


# ---------------------------------------------------------------------------- paths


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
        set_path(raw, tuple(path), value)
    engine_changed = any(tuple(path)[0] == "engine" for path in changes)
    return Bench.from_dict(raw, torque_map=None if engine_changed else base.torque_map,
                           source=f"{base.source} (modified)")


# ---------------------------------------------------------------------------- the space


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
    scenario_fixed : Mapping
        ``{family: {name: FixedEntry}}``: each family's parameters that are not varied
        (with their values), in the file's order of the families.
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
    ['bench', 'family', 'index', 'scenario', 'seed', 'values']
    """

    def __init__(self, dimensions: Sequence[Dimension], fixed: Sequence[FixedEntry],
                 scenario_fixed: Mapping[str, Mapping[str, FixedEntry]],
                 base: Mapping[str, Any],
                 source: str = "<dict>") -> None:
        self._dimensions = tuple(dimensions)
        self._fixed = tuple(fixed)
        self._scenario_fixed = {f: dict(v) for f, v in scenario_fixed.items()}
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
            content = src.read_text(encoding="utf-8")
        except OSError as exc:
            raise AWInputError(f"cannot read bench ranges '{where}': {exc}") from None
        try:
            d = json.loads(content)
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
            ``{"parameters": [...], "fixed": [...], "scenarios": {"families": [...]}}`` (see
            the file's ``description``).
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
            a scenario family that is unknown or lacks one of its parameters.
        """
        if base is None:
            base = read_parameters(package_data(PARAMETERS_FILE))
        errors: list[str] = []
        dims: list[Dimension] = []
        fixed: list[FixedEntry] = []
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
            where = f"{where} ({path_name(path)})"
            try:
                target = resolve(base, path)
            except AWInputError as exc:
                errors.append(f"{where}: {exc}")
                continue
            transform = e.get("transform", "set")
            msg = range_error(e)
            if msg is None and transform not in _TRANSFORMS:
                msg = f"'transform' must be one of {_TRANSFORMS}, got {transform!r}"
            if msg is None and transform == "set" and not finite(target):
                msg = "'set' needs a number at the path (use transform 'scale' for a list)"
            if msg is None and transform == "scale" and not (
                    isinstance(target, list) and target and all(finite(x) for x in target)):
                msg = "'scale' needs a list of numbers at the path"
            name = e.get("name", path_name(path))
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
            where = f"fixed[{i}]" + (f" ({path_name(path)})" if isinstance(path, list)
                                      else "")
            if not isinstance(path, list) or len(path) < 2:
                errors.append(f"{where}: needs 'path' [section, key, ...]")
                continue
            try:
                resolve(base, path)
            except AWInputError as exc:
                errors.append(f"{where}: {exc}")
                continue
            if text(e, "reason") is None:
                errors.append(f"{where}: needs a non-empty 'reason'")
                continue
            fixed.append(FixedEntry(key=tuple(path), reason=e["reason"]))

        keys = [dim.key for dim in dims] + [f.key for f in fixed]
        for i, a in enumerate(keys):
            for b in keys[i + 1:]:
                if _covers(a, b) or _covers(b, a):
                    errors.append(f"path {path_name(a)} and path {path_name(b)} overlap "
                                  "(each value is ranged or fixed once)")

        scen_dims, scen_fixed = read_scenarios(d.get("scenarios"), errors)
        dims += scen_dims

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
    def families(self) -> tuple[str, ...]:
        """The scenario families, in the file's order (the family coordinate's order)."""
        return tuple(self._scenario_fixed)

    def scenario_fixed(self, family: str) -> dict[str, float]:
        """A family's scenario parameters that are not varied: ``{name: value}``.

        Parameters
        ----------
        family : str
            One of ``families``.

        Returns
        -------
        dict
        """
        return {name: float(f.value) for name, f in self._scenario_fixed[family].items()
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
            value = resolve(raw, d.key)
            if d.transform == "scale":
                base = np.asarray(resolve(self._base, d.key), dtype=float)
                ratio = np.asarray(value, dtype=float) / base
                bad = ratio.shape != base.shape or not (
                    d.low <= ratio.min() and ratio.max() <= d.high)
                shown = f"factor {ratio.min():.4g}–{ratio.max():.4g}" if ratio.size else "empty"
            else:
                bad = not (finite(value) and d.low <= float(value) <= d.high)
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
        families = self.families
        family = families[0]
        for dim, x in zip(self._dimensions, u, strict=True):
            if dim.group == "family":
                family = families[min(int(float(x) * len(families)), len(families) - 1)]
        bench: dict[Path_, Any] = {}
        scenario: dict[str, float] = {}
        values: dict[str, float] = {}
        for dim, x in zip(self._dimensions, u, strict=True):
            if dim.group == "family":
                continue
            if dim.group == "scenario":
                fam, name = dim.key
                if fam == family:  # the other families' coordinates are not used
                    scenario[name] = values[dim.name] = dim.value(float(x))
                continue
            v = values[dim.name] = dim.value(float(x))
            assert isinstance(dim.key, tuple)
            if dim.transform == "scale":
                bench[dim.key] = [float(b) * v for b in resolve(self._base, dim.key)]
            else:
                bench[dim.key] = v
        scenario.update(self.scenario_fixed(family))
        return {"index": int(index), "seed": int(seed), "bench": bench, "family": family,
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
            ``{"index", "seed", "bench": {path: value}, "family", "scenario": {name: value},
            "values": {dimension name: sampled number}}``. ``bench`` holds what to set in
            the parameter dict (for a ``scale`` dimension: the base list times the factor);
            ``family`` the scenario family (``aw.study.sweep.scenarios.FAMILIES``),
            ``scenario`` every parameter of that family (ranged and fixed); ``values``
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
