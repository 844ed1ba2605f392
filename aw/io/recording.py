"""Rerun recordings of the traces of one figure: write, verify, inspect and read back.

One ``.rrd`` file (rerun-sdk 0.41) holds every trace of one figure. Each channel of each
signal of each design is one entity, ``/{figure}/{design}/{signal}/{channel}``, whose scalars
sit on a duration timeline called ``time`` (seconds). Channel names come from
``SimulationResult.labels`` (``"y"`` for ``r`` and ``y``, ``"u"`` for ``u_c``, ``u_p``,
``u_act``, ``u_hat``, ``"x_c"`` for the controller states, written under
``controller_states``), falling back to ``ch0, ch1, ...``. Each part of the path is escaped
with :func:`rerun.escape_entity_path_part`, so labels may hold spaces; :func:`entity_path`
builds the same string.

Storage: values are stored as float64, exactly as given; times are stored as whole
nanoseconds (``round(t * 1e9)``), so a time read back differs from the one written by at
most 0.5 ns plus float64 rounding of the division by 1e9.

Each file ships a blueprint (sent as the active and default one) with one time-series
panel per output channel (``r`` and ``y`` of every design), one per input channel
(``u_c``, ``u_p``, ``u_act``, ``u_hat`` of every design) and one for the controller states,
in a grid; :func:`read_blueprint` reads it back.

Analytics: rerun 0.41 collects no usage data from the logging SDK; its CLI (used here by
:func:`verify_recording`) does unless the user opted out (``rerun analytics disable``) or
the ``CI`` variable is set. This module never changes the user's configuration: it runs the
CLI with ``CI`` set and ``FORCE_RERUN_ANALYTICS`` removed, which turns analytics off for that
process only. (``RERUN_ANALYTICS`` is not read by rerun 0.41.)
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from aw.errors import AWInputError, NonFiniteError
from aw.sim.traces import SimulationResult

__all__ = [
    "OUTPUT_SIGNALS",
    "INPUT_SIGNALS",
    "STATE_SIGNAL",
    "STATES_ENTITY",
    "TIMELINE",
    "entity_path",
    "channel_labels",
    "default_panels",
    "default_blueprint",
    "write_recording",
    "recordings_dir",
    "verify_recording",
    "recording_stats",
    "read_recording",
    "read_blueprint",
]

#: Signals plotted against the output channels (labels ``"y"``).
OUTPUT_SIGNALS: tuple[str, ...] = ("r", "y")
#: Signals plotted against the input (actuator) channels (labels ``"u"``).
INPUT_SIGNALS: tuple[str, ...] = ("u_c", "u_p", "u_act", "u_hat")
#: The controller states, optional.
STATE_SIGNAL = "x_c"
#: Entity path part under which the controller states are written.
STATES_ENTITY = "controller_states"
#: Name of the timeline (a duration, in seconds).
TIMELINE = "time"

_LABEL_KEY = {**dict.fromkeys(OUTPUT_SIGNALS, "y"), **dict.fromkeys(INPUT_SIGNALS, "u")}
_LABEL_KEY[STATE_SIGNAL] = "x_c"
_STATES_TITLE = "controller states"
_SCALARS_COLUMN = "Scalars:scalars"
_MAX_ABS_TIME_S = np.iinfo(np.int64).max / 1e9 * 0.999  # int64 nanoseconds
_CLI_TIMEOUT_S = 300.0

Panels = Sequence[tuple[str, Sequence[str]]]


# --------------------------------------------------------------------------------------
# Names and blueprint
# --------------------------------------------------------------------------------------


def entity_path(figure: str, design: str, signal: str, channel: str) -> str:
    """Return the entity path of one channel, as written and as keyed by `read_recording`.

    ``signal`` is one of ``r, y, u_c, u_p, u_act, u_hat`` or ``x_c`` (written as
    ``controller_states``). Each part is escaped, e.g. ``"/fig5/AW/y/shaft\\ torque"``.
    """
    for what, part in (("figure", figure), ("design", design), ("channel", channel)):
        _check_name(what, part)
    if signal not in _LABEL_KEY:
        raise AWInputError(f"unknown signal {signal!r}; expected one of {sorted(_LABEL_KEY)}")
    part = STATES_ENTITY if signal == STATE_SIGNAL else signal
    return rr.new_entity_path([figure, design, part, channel])


def channel_labels(result: SimulationResult, signal: str) -> list[str]:
    """Return the channel names of ``signal`` in ``result`` (``ch0, ch1, ...`` if unnamed).

    Raises `AWInputError` if the signal is absent, if the labels do not match its number of
    columns, or if they are empty or repeated.
    """
    if signal not in _LABEL_KEY:
        raise AWInputError(f"unknown signal {signal!r}; expected one of {sorted(_LABEL_KEY)}")
    data = getattr(result, signal)
    if data is None:
        raise AWInputError(f"signal {signal!r} is absent (None)")
    shape = np.shape(data)
    if len(shape) != 2:
        raise AWInputError(f"signal {signal!r} must be a 2-D (N, k) array, got shape {shape}")
    width = shape[1]
    labels = result.labels.get(_LABEL_KEY[signal]) if result.labels else None
    if labels is None:
        return [f"ch{i}" for i in range(width)]
    if isinstance(labels, str) or not isinstance(labels, Sequence):
        raise AWInputError(
            f"labels[{_LABEL_KEY[signal]!r}] must be a list of names, got {type(labels).__name__}"
        )
    labels = list(labels)
    if len(labels) != width:
        raise AWInputError(
            f"labels[{_LABEL_KEY[signal]!r}] has {len(labels)} names but signal {signal!r} "
            f"has {width} columns"
        )
    for label in labels:
        _check_name(f"a name in labels[{_LABEL_KEY[signal]!r}]", label)
    if len(set(labels)) != len(labels):
        raise AWInputError(f"labels[{_LABEL_KEY[signal]!r}] repeats a name: {labels}")
    return labels


def default_panels(
    figure: str, results: Mapping[str, SimulationResult]
) -> list[tuple[str, list[str]]]:
    """Return the default panels of a figure as ``(title, entity paths)`` pairs.

    One panel per output channel (``r`` and ``y`` of every design), then one per input
    channel (``u_c``, ``u_p``, ``u_act``, ``u_hat`` of every design, those present), then one
    ``"controller states"`` panel if any design has states. Titles are the channel names;
    a name used both for an output and an input gets `` (output)`` / `` (input)`` appended.
    """
    _check_name("figure", figure)
    _check_results(results)
    groups: dict[str, dict[str, list[str]]] = {"output": {}, "input": {}}
    states: list[str] = []
    for design, result in results.items():
        for kind, signals in (("output", OUTPUT_SIGNALS), ("input", INPUT_SIGNALS)):
            for signal in signals:
                if getattr(result, signal) is None:
                    continue
                for label in channel_labels(result, signal):
                    groups[kind].setdefault(label, []).append(
                        entity_path(figure, design, signal, label)
                    )
        if result.x_c is not None:
            for label in channel_labels(result, STATE_SIGNAL):
                states.append(entity_path(figure, design, STATE_SIGNAL, label))
    both = groups["output"].keys() & groups["input"].keys()
    panels: list[tuple[str, list[str]]] = []
    for kind in ("output", "input"):
        for label, paths in groups[kind].items():
            panels.append((f"{label} ({kind})" if label in both else label, paths))
    if states:
        panels.append((_STATES_TITLE, states))
    return panels


def default_blueprint(
    figure: str,
    results: Mapping[str, SimulationResult],
    panels: Panels | None = None,
) -> rrb.Blueprint:
    """Build the blueprint of a figure: one `TimeSeriesView` per panel, in a grid.

    ``panels`` (``(title, contents)`` pairs, contents being entity paths or rerun query
    expressions such as ``"/fig5/AW/**"``) replaces the :func:`default_panels`.
    """
    chosen = default_panels(figure, results) if panels is None else _check_panels(panels)
    views = [
        rrb.TimeSeriesView(origin="/", contents=list(contents), name=title)
        for title, contents in chosen
    ]
    return rrb.Blueprint(rrb.Grid(*views))


# --------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------


def write_recording(
    path: str | os.PathLike[str],
    *,
    recording_id: str,
    figure: str,
    results: Mapping[str, SimulationResult],
    application_id: str = "aw",
    panels: Panels | None = None,
) -> Path:
    """Write every trace of one figure to the ``.rrd`` file ``path`` and return its path.

    ``results`` maps design names (e.g. ``"AW_QcRc"``) to their simulations. Every signal
    present (``None`` ones are skipped) is written column-wise with ``send_columns``, one
    entity per channel (see the module docstring), with a static series name
    (``"{design} {signal}"``, ``"{design} x_c {channel}"`` for states) for the legend. The
    file's recording id is ``recording_id`` and its blueprint (active and default) is
    :func:`default_blueprint` (or ``panels``). The file is written next to ``path`` under
    a temporary name and renamed when complete, so a failed write leaves no partial file.
    All input is checked before anything is written: bad input raises `AWInputError`
    (`NonFiniteError` for NaN/inf samples). The same ``recording_id`` gives the same
    recording id on every write; row and chunk ids inside the file are rerun's own and differ.
    """
    target = _check_target(path)
    for what, name in (("recording_id", recording_id), ("application_id", application_id)):
        _check_name(what, name)
    _check_name("figure", figure)
    _check_results(results)
    prepared = [_prepare(figure, design, result) for design, result in results.items()]
    blueprint = default_blueprint(figure, results, panels)

    stream = rr.RecordingStream(application_id, recording_id=recording_id)
    if not stream.is_enabled():
        raise RuntimeError(
            "rerun logging is disabled (environment variable RERUN=off?): no recording written"
        )
    tmp = target.with_name(f".{target.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        stream.save(tmp)
        # Active as well as default: every figure shares the application id, and a viewer
        # that already holds an active blueprint for it would otherwise keep that layout.
        stream.send_blueprint(blueprint, make_active=True, make_default=True)
        stream.send_recording_name(figure)
        for time_ns, series in prepared:
            index = rr.TimeColumn(TIMELINE, duration=time_ns)
            for path_, name, values in series:
                stream.log(path_, rr.SeriesLines(names=name), static=True, strict=True)
                stream.send_columns(
                    path_, indexes=[index], columns=rr.Scalars.columns(scalars=values), strict=True
                )
        stream.flush()
        stream.disconnect()
        if not tmp.is_file() or tmp.stat().st_size == 0:
            raise RuntimeError(f"rerun did not write {tmp}")
        os.replace(tmp, target)
    except BaseException:
        stream.disconnect()  # close the file sink before the temporary file is removed
        raise
    finally:
        tmp.unlink(missing_ok=True)
    return target


def _prepare(
    figure: str, design: str, result: SimulationResult
) -> tuple[np.ndarray, list[tuple[str, str, np.ndarray]]]:
    """Check one design's traces; return its times (timedelta64[ns]) and its channel series."""
    _check_name("design name", design)
    if not isinstance(result, SimulationResult):
        raise AWInputError(
            f"results[{design!r}] must be a SimulationResult, got {type(result).__name__}"
        )
    t = _as_float_array(f"{design}: t", result.t)
    if t.ndim != 1:
        raise AWInputError(f"{design}: t must be 1-D (N,), got shape {t.shape}")
    n = t.shape[0]
    if n == 0:
        raise AWInputError(f"{design}: t has no samples")
    _check_finite(f"{design}: t", t)
    if np.max(np.abs(t)) > _MAX_ABS_TIME_S:
        raise AWInputError(
            f"{design}: |t| exceeds {_MAX_ABS_TIME_S:.3g} s, the range of int64 nanoseconds"
        )
    dt = np.diff(t)
    if np.any(dt < 0):
        k = int(np.argmax(dt < 0))
        raise AWInputError(
            f"{design}: t is not monotonic: t[{k + 1}] = {t[k + 1]!r} < t[{k}] = {t[k]!r}"
        )
    time_ns = np.rint(t * 1e9).astype(np.int64)
    merged = (np.diff(time_ns) == 0) & (dt > 0)
    if np.any(merged):
        k = int(np.argmax(merged))
        raise AWInputError(
            f"{design}: t[{k}] and t[{k + 1}] differ by less than the 1 ns time resolution "
            "of the recording"
        )

    series: list[tuple[str, str, np.ndarray]] = []
    for signal in (*OUTPUT_SIGNALS, *INPUT_SIGNALS, STATE_SIGNAL):
        raw = getattr(result, signal)
        if raw is None:
            continue
        data = _as_float_array(f"{design}: {signal}", raw)
        if data.ndim != 2:
            raise AWInputError(
                f"{design}: {signal} must be a 2-D (N, k) array, got shape {data.shape}"
            )
        if data.shape[0] != n:
            raise AWInputError(f"{design}: {signal} has {data.shape[0]} samples but t has {n}")
        _check_finite(f"{design}: {signal}", data)
        for j, label in enumerate(channel_labels(result, signal)):
            series.append(
                (
                    entity_path(figure, design, signal, label),
                    f"{design} x_c {label}" if signal == STATE_SIGNAL else f"{design} {signal}",
                    np.ascontiguousarray(data[:, j]),
                )
            )
    return time_ns.astype("timedelta64[ns]"), series


# --------------------------------------------------------------------------------------
# Verifying, inspecting, reading
# --------------------------------------------------------------------------------------


def verify_recording(path: str | os.PathLike[str]) -> None:
    """Check ``path`` with the bundled CLI, ``rerun rrd verify``; raise `AWInputError` if it fails.

    The CLI reports success for a file it cannot recognise as a recording at all ("0 files
    verified"), so exactly one verified file is required. The CLI runs with analytics off.
    """
    file = _check_existing(path)
    proc = _run_cli("rrd", "verify", str(file))
    message = "\n".join(s for s in (proc.stderr.strip(), proc.stdout.strip()) if s)
    if proc.returncode != 0:
        raise AWInputError(f"rerun rrd verify failed for {file}: {message}")
    found = re.search(r"(\d+) files? verified without error", message)
    if found is None or int(found.group(1)) != 1:
        raise AWInputError(f"rerun rrd verify found no recording in {file}: {message}")


def recording_stats(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Summarise a recording file.

    Keys: ``path``, ``size_bytes``, ``application_id``, ``recording_id`` (of the first
    recording in the file), ``entities`` (number of time-series entities), ``samples``
    (scalar samples over all of them), ``chunks`` (chunks of the recording store) and
    ``views`` (number of views in the blueprint, 0 without one).
    """
    file = _check_existing(path)
    reader, store = _open(file)
    series = _read_series(reader, store)
    return {
        "path": str(file),
        "size_bytes": file.stat().st_size,
        "application_id": store.application_id,
        "recording_id": store.recording_id,
        "entities": len(series),
        "samples": int(sum(times.size for times, _ in series.values())),
        "chunks": sum(1 for _ in reader.stream(store=store)),
        "views": len(read_blueprint(file)),
    }


def read_recording(path: str | os.PathLike[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Read a recording back with rerun's own RRD reader (`rerun.chunk.RrdReader`).

    Returns entity path -> ``(times, values)``: float64 arrays, times in seconds
    (nanoseconds / 1e9) sorted ascending, for every entity holding scalars on the ``time``
    timeline. Raises `AWInputError` if the file is missing or not a recording.
    """
    file = _check_existing(path)
    reader, store = _open(file)
    return _read_series(reader, store)


def read_blueprint(path: str | os.PathLike[str]) -> list[tuple[str, list[str]]]:
    """Return the views of the blueprint stored in ``path`` as ``(title, contents)`` pairs.

    Views come in layout order (depth first through the containers); ``[]`` if the file
    holds no blueprint. The pairs have the form of the ``panels`` argument of
    :func:`write_recording` and of :func:`default_panels`.
    """
    file = _check_existing(path)
    try:
        reader = RrdReader(file)
        blueprints = reader.blueprints()
    except Exception as exc:  # rerun raises its own error types for unreadable files
        raise AWInputError(f"{file} is not a readable rerun recording: {exc}") from exc
    if not blueprints:
        return []
    fields: dict[str, dict[str, list[Any]]] = {}
    for chunk in reader.stream(store=blueprints[-1]):
        batch = chunk.to_record_batch()
        entry = fields.setdefault(chunk.entity_path, {})
        for name in batch.schema.names:
            if ":" in name:
                values = [v for v in batch.column(name).to_pylist() if v is not None]
                if values:
                    entry[name] = values[-1]  # latest row wins

    def view_of(key: str) -> tuple[str, list[str]]:
        names = fields.get(key, {}).get("ViewBlueprint:display_name") or [""]
        query = fields.get(f"{key}/ViewContents", {}).get("ViewContents:query") or []
        return names[0], list(query)

    ordered: list[str] = []

    def walk(key: str) -> None:
        for child in fields.get(key, {}).get("ContainerBlueprint:contents", []):
            child_key = "/" + child.lstrip("/")
            if child_key.startswith("/view/"):
                ordered.append(child_key)
            else:
                walk(child_key)

    root = fields.get("/viewport", {}).get("ViewportBlueprint:root_container")
    if root:
        walk(f"/container/{uuid.UUID(bytes=bytes(root[0]))}")
    views = [k for k, v in fields.items() if "ViewBlueprint:class_identifier" in v]
    ordered += sorted(set(views) - set(ordered))
    return [view_of(key) for key in ordered]


def _open(file: Path) -> tuple[RrdReader, Any]:
    """Open ``file`` and return the reader and its first recording store."""
    try:
        reader = RrdReader(file)
        recordings = reader.recordings()
    except Exception as exc:  # rerun raises its own error types for unreadable files
        raise AWInputError(f"{file} is not a readable rerun recording: {exc}") from exc
    if not recordings:
        raise AWInputError(f"{file} holds no rerun recording")
    return reader, recordings[0]


def _read_series(reader: RrdReader, store: Any) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Collect the scalar series on the ``time`` timeline of one store."""
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    try:
        for chunk in reader.stream(store=store):
            if chunk.is_static or TIMELINE not in chunk.timeline_names:
                continue
            batch = chunk.to_record_batch()
            if _SCALARS_COLUMN not in batch.schema.names:
                continue
            column = batch.column(_SCALARS_COLUMN)
            if pa.types.is_large_list(column.type):
                column = column.cast(pa.list_(pa.float64()))
            lengths = column.value_lengths().fill_null(0).to_numpy(zero_copy_only=False)
            if np.any(lengths != 1):
                raise AWInputError(
                    f"{chunk.entity_path}: expected one scalar per sample, found rows with "
                    f"{sorted(set(lengths.tolist()))} values"
                )
            values = column.flatten().cast(pa.float64()).to_numpy(zero_copy_only=False)
            time_ns = batch.column(TIMELINE).cast(pa.int64()).to_numpy(zero_copy_only=False)
            parts.setdefault(chunk.entity_path, []).append((time_ns, values))
    except AWInputError:
        raise
    except Exception as exc:  # rerun raises its own error types for unreadable files
        raise AWInputError(f"{reader.path} could not be read: {exc}") from exc
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for path_, pieces in parts.items():
        time_ns = np.concatenate([p[0] for p in pieces])
        values = np.concatenate([p[1] for p in pieces])
        order = np.argsort(time_ns, kind="stable")
        out[path_] = (time_ns[order] / 1e9, values[order])
    return out


def _rerun_command() -> list[str]:
    """The bundled rerun CLI: ``rerun`` next to the interpreter, else ``python -m rerun``."""
    exe = Path(sys.executable).with_name("rerun.exe" if os.name == "nt" else "rerun")
    if exe.is_file() and os.access(exe, os.X_OK):
        return [str(exe)]
    return [sys.executable, "-m", "rerun"]


def _cli_env() -> dict[str, str]:
    """Environment for the CLI: rerun turns analytics off when ``CI`` is set (any value)."""
    env = dict(os.environ)
    env.pop("FORCE_RERUN_ANALYTICS", None)
    env.setdefault("CI", "true")
    return env


def _run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    """Run the rerun CLI with ``args``; capture its output."""
    try:
        return subprocess.run(
            [*_rerun_command(), *args],
            capture_output=True,
            text=True,
            env=_cli_env(),
            timeout=_CLI_TIMEOUT_S,
            check=False,
        )
    except subprocess.TimeoutExpired as exc:
        raise RuntimeError(f"rerun {' '.join(args)} took over {_CLI_TIMEOUT_S:.0f} s") from exc


# --------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------


def _check_name(what: str, name: object) -> None:
    if not isinstance(name, str) or not name.strip():
        raise AWInputError(f"{what} must be a non-empty string, got {name!r}")


def _check_results(results: object) -> None:
    if not isinstance(results, Mapping):
        raise AWInputError(
            f"results must be a mapping of design name to SimulationResult, got "
            f"{type(results).__name__}"
        )
    if len(results) == 0:
        raise AWInputError("results is empty: nothing to record")
    for design in results:
        _check_name("design name", design)


def _check_panels(panels: object) -> list[tuple[str, list[str]]]:
    if isinstance(panels, str) or not isinstance(panels, Sequence) or len(panels) == 0:
        raise AWInputError("panels must be a non-empty sequence of (title, contents) pairs")
    out: list[tuple[str, list[str]]] = []
    for i, panel in enumerate(panels):
        if isinstance(panel, str) or not isinstance(panel, Sequence) or len(panel) != 2:
            raise AWInputError(f"panels[{i}] must be a (title, contents) pair, got {panel!r}")
        title, contents = panel
        _check_name(f"panels[{i}] title", title)
        if isinstance(contents, str) or not isinstance(contents, Sequence) or not contents:
            raise AWInputError(
                f"panels[{i}] ({title!r}) contents must be a non-empty list of entity paths"
            )
        for item in contents:
            _check_name(f"an entity path in panels[{i}] ({title!r})", item)
        out.append((title, list(contents)))
    return out


def _check_target(path: object) -> Path:
    try:
        target = Path(path)  # type: ignore[arg-type]
    except TypeError as exc:
        raise AWInputError(f"path must be a file path, got {path!r}") from exc
    if target.name in ("", ".", ".."):
        raise AWInputError(f"path {str(target)!r} names no file")
    parent = target.parent
    if not parent.is_dir():
        raise AWInputError(f"directory {str(parent)!r} of {str(target)!r} does not exist")
    if target.exists() and not target.is_file():
        raise AWInputError(f"{str(target)!r} exists and is not a regular file")
    return target


def _check_existing(path: object) -> Path:
    try:
        file = Path(path)  # type: ignore[arg-type]
    except TypeError as exc:
        raise AWInputError(f"path must be a file path, got {path!r}") from exc
    if not file.is_file():
        raise AWInputError(f"recording {str(file)!r} does not exist or is not a file")
    return file


def _as_float_array(what: str, data: object) -> np.ndarray:
    array = np.asarray(data)
    if array.dtype.kind not in "biuf":
        raise AWInputError(f"{what} must be real numbers, got dtype {array.dtype}")
    return array.astype(np.float64, copy=False)


def _check_finite(what: str, data: np.ndarray) -> None:
    bad = ~np.isfinite(data)
    if np.any(bad):
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise NonFiniteError(
            f"{what} has {int(bad.sum())} non-finite sample(s), first at index {index}: "
            f"{data[index]!r}"
        )


def recordings_dir(create: bool = True) -> Path:
    """The folder the book's chapters write their recordings to.

    Named by the key ``recordings_dir`` of the repository's ``_config.yml`` (relative to that
    file; default ``book/_recordings``). The chapters link each recording from there with a
    download link, so the build copies it into the HTML output.
    """
    root = Path(__file__).resolve().parents[2]  # the checkout: aw/io/recording.py
    name = "book/_recordings"
    config = root / "_config.yml"
    if config.is_file():
        import yaml

        data = yaml.safe_load(config.read_text()) or {}
        name = str(data.get("recordings_dir", name))
    folder = (root / name).resolve()
    if create:
        folder.mkdir(parents=True, exist_ok=True)
    return folder
