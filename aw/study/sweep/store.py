"""Crash-safe Parquet storage of a sweep: a journal of finished rows, consolidated atomically.

A sweep writes to ``OUT`` (one Parquet file) through a journal directory ``OUT.parts/``:

* every finished row is written at once to its own small Parquet file in the journal, first
  under a temporary name (``.tmp-…``), flushed to disk, then renamed with :func:`os.replace`,
  so a part file is either complete or absent, whatever happens to the process (Ctrl-C, a
  killed worker, a killed main process);
* :func:`consolidate` merges ``OUT`` and the journal into a new ``OUT`` (written to a
  temporary file, then renamed atomically) and only then deletes the parts it merged. A crash
  between the two steps leaves rows in both places; they are the same rows and merging again
  removes the duplicates;
* :func:`read_sweep` and :func:`done_indices` read ``OUT`` and the journal together, so they
  see every finished row, consolidated or not.

Rows
----
A row is a flat mapping of a field name to ``int``, ``float``, ``bool``, ``str`` or ``None``
(numpy scalars are accepted and converted). Every row has the engine's columns
(:data:`BASE_COLUMNS`) and the point function's fields:

==================  ============  ========================================================
``index``           int64         the point's index (not null; one row per index)
``seed``            int64         the sweep seed
``ok``              bool          False when the point failed (not null)
``error``           string        the failure, ``"TypeName: message"``; null when ok
``seconds``         float64       the point's wall time in its worker
``pid``             int64         the process that computed it
``worker``          string        the Dask worker's address
``code_version``    string        ``git describe --always --dirty``, else the package version
==================  ============  ========================================================

Schema rules
------------
The types of the point's fields are either *declared* (``fields={"name": "float", …}``, type
names ``int``, ``float``, ``bool``, ``str`` or the Python types or the pyarrow types int64,
float64, bool, string), which is the stable way, or *inferred*: a field's type is fixed by the
first non-null value seen (bool, int64, float64 or string), and a field named ``claim_*`` is a
nullable boolean from the start. Once fixed, a type does not change, with one exception: an
inferred int64 column becomes float64 when a float arrives (the rows stored before are read as
floats). An ``int`` is accepted in a float64 column; nothing else is converted (a float in a
declared int64 column, a bool in a numeric column, a number in a string column are errors),
and with declared fields an undeclared field is an error. A field that has only been null so
far is stored with the Arrow null type and takes its type when a value comes. All columns
except ``index`` and ``ok`` are nullable. Column order: the engine's columns, then the fields
in declaration order (or in order of first appearance).

File metadata (Parquet key-value metadata, strings): ``aw_sweep_format`` (``"1"``),
``code_version``, ``seed``, ``command`` (the command line), ``created`` (UTC, ISO 8601) and any
keys the caller adds. The rows carry their own ``code_version``: after a resume with another
code version the file metadata names the latest one.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import json
import numbers
import os
import subprocess
import sys
import uuid
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from aw.errors import AWInputError

__all__ = ["BASE_COLUMNS", "FORMAT_VERSION", "SchemaError", "SweepJournal", "SweepSchema",
           "code_version", "consolidate", "done_indices", "journal_dir", "read_sweep",
           "stored_seed"]

FORMAT_VERSION = "1"

#: The engine's columns, in order: name, Arrow type, nullable.
BASE_COLUMNS: tuple[tuple[str, pa.DataType, bool], ...] = (
    ("index", pa.int64(), False),
    ("seed", pa.int64(), True),
    ("ok", pa.bool_(), False),
    ("error", pa.string(), True),
    ("seconds", pa.float64(), True),
    ("pid", pa.int64(), True),
    ("worker", pa.string(), True),
    ("code_version", pa.string(), True),
)
_BASE_NAMES = tuple(name for name, _, _ in BASE_COLUMNS)
_BASE_TYPES = {name: typ for name, typ, _ in BASE_COLUMNS}

_TYPE_NAMES: dict[Any, pa.DataType] = {
    "int": pa.int64(), "int64": pa.int64(), int: pa.int64(),
    "float": pa.float64(), "float64": pa.float64(), float: pa.float64(),
    "bool": pa.bool_(), bool: pa.bool_(),
    "str": pa.string(), "string": pa.string(), str: pa.string(),
}
_ALLOWED_TYPES = (pa.int64(), pa.float64(), pa.bool_(), pa.string())
_PART_SUFFIX = ".parquet"
_TMP_PREFIX = ".tmp-"


class SchemaError(ValueError):
    """A row does not fit the sweep's schema (a wrong type, an undeclared or reserved field)."""


# ---------------------------------------------------------------------------------- schema


def _arrow_type(spec: Any, name: str) -> pa.DataType:
    if isinstance(spec, pa.DataType):
        if spec in _ALLOWED_TYPES:
            return spec
    else:
        with contextlib.suppress(TypeError):
            if spec in _TYPE_NAMES:
                return _TYPE_NAMES[spec]
    raise AWInputError(f"field '{name}': type {spec!r} is not one of int, float, bool, str")


def python_scalar(value: Any, name: str) -> None | bool | int | float | str:
    """``value`` as a Python scalar (numpy scalars converted), or :class:`SchemaError`.

    Parameters
    ----------
    value : object
        A field value.
    name : str
        The field's name, for the message.

    Returns
    -------
    None, bool, int, float or str
    """
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, np.generic) and np.ndim(value) == 0:
        item = value.item()
        if item is None or isinstance(item, bool | int | float | str):
            return item
    raise SchemaError(f"field '{name}' is a {type(value).__name__}; a row holds only "
                      "int, float, bool, str or None")


def _convert(value: Any, typ: pa.DataType, name: str) -> Any:
    """``value`` fitted to the column type ``typ`` (see the module's schema rules)."""
    value = python_scalar(value, name)
    if value is None or pa.types.is_null(typ):
        return value
    if typ == pa.bool_():
        if isinstance(value, bool):
            return value
    elif typ == pa.int64():
        if isinstance(value, numbers.Integral) and not isinstance(value, bool):
            if -(2**63) <= value < 2**63:
                return int(value)
            raise SchemaError(f"field '{name}': {value} does not fit in int64")
    elif typ == pa.float64():
        if isinstance(value, numbers.Real) and not isinstance(value, bool):
            return float(value)
    elif typ == pa.string():
        if isinstance(value, str):
            return value
    raise SchemaError(f"field '{name}' has type {typ} but got {type(value).__name__} "
                      f"{value!r}")


def _infer(value: Any, name: str) -> pa.DataType:
    if name.startswith("claim_"):
        return pa.bool_()
    value = python_scalar(value, name)
    if value is None:
        return pa.null()
    if isinstance(value, bool):
        return pa.bool_()
    if isinstance(value, int):
        return pa.int64()
    if isinstance(value, float):
        return pa.float64()
    return pa.string()


class SweepSchema:
    """The columns of a sweep: the engine's (:data:`BASE_COLUMNS`) and the point's fields.

    Parameters
    ----------
    fields : mapping of str to type, optional
        Declared fields, ``{name: type}`` with types ``"int"``, ``"float"``, ``"bool"``,
        ``"str"`` (or ``int``, ``float``, ``bool``, ``str``, or the pyarrow types). Without it
        the types are inferred from the rows (see the module's schema rules).

    Examples
    --------
    >>> s = SweepSchema({"gain": "float", "claim_C1": "bool"})
    >>> s.conform({"index": 0, "ok": True, "gain": 2})["gain"]
    2.0
    """

    def __init__(self, fields: Mapping[str, Any] | None = None) -> None:
        self.declared = fields is not None
        self.fields: dict[str, pa.DataType] = {}
        for name, spec in (fields or {}).items():
            if not isinstance(name, str) or not name:
                raise AWInputError(f"field name {name!r} is not a non-empty string")
            if name in _BASE_NAMES:
                raise AWInputError(f"field '{name}' is reserved by the sweep engine")
            self.fields[name] = _arrow_type(spec, name)

    @classmethod
    def from_arrow(cls, schema: pa.Schema, *, declared: bool = False) -> SweepSchema:
        """The schema of a stored sweep (its fields keep their stored types)."""
        out = cls(None)
        out.declared = declared
        for field in schema:
            if field.name not in _BASE_NAMES:
                out.fields[field.name] = field.type
        return out

    def arrow(self, metadata: Mapping[str, str] | None = None) -> pa.Schema:
        """The Arrow schema: the engine's columns, then the fields."""
        cols = [pa.field(name, typ, nullable=nullable) for name, typ, nullable in BASE_COLUMNS]
        cols += [pa.field(name, typ) for name, typ in self.fields.items()]
        return pa.schema(cols, metadata=dict(metadata) if metadata else None)

    def merge_stored(self, stored: pa.Schema) -> None:
        """Adopt the types of a stored sweep; with declared fields, they must agree.

        Raises
        ------
        AWInputError
            If a declared field's type differs from the stored one, or the stored sweep
            has fields that are not declared, or declared ones it lacks.
        """
        old = SweepSchema.from_arrow(stored)
        if self.declared:
            stored_names, names = set(old.fields), set(self.fields)
            if stored_names != names:
                raise AWInputError(
                    "the point function's fields differ from the stored sweep's: "
                    f"stored only {sorted(stored_names - names)}, "
                    f"declared only {sorted(names - stored_names)}")
            for name, typ in old.fields.items():
                widened = typ == pa.int64() and self.fields[name] == pa.float64()
                if not pa.types.is_null(typ) and typ != self.fields[name] and not widened:
                    raise AWInputError(f"field '{name}' is stored as {typ}, declared as "
                                       f"{self.fields[name]}")
            return
        fields = dict(old.fields)
        for name, typ in self.fields.items():
            if pa.types.is_null(fields.get(name, pa.null())):
                fields[name] = typ
        self.fields = fields

    def conform(self, row: Mapping[str, Any]) -> dict[str, Any]:
        """The row with every column of the schema, values fitted to their types.

        With inferred fields, a new field is added to the schema (and a null-typed one gets
        its type from its first value).

        Parameters
        ----------
        row : mapping
            A flat row: the engine's columns (``index`` and ``ok`` at least) and the fields.

        Returns
        -------
        dict
            Every column of :meth:`arrow`, missing ones as None.

        Raises
        ------
        SchemaError
            If a value does not fit its column, or a field is not declared.
        """
        out: dict[str, Any] = {}
        for name, typ in _BASE_TYPES.items():
            out[name] = _convert(row.get(name), typ, name)
        if out["index"] is None or out["ok"] is None:
            raise SchemaError("a row needs 'index' and 'ok'")
        new: dict[str, pa.DataType] = {}
        for name, value in row.items():
            if name in _BASE_TYPES:
                continue
            if not isinstance(name, str) or not name:
                raise SchemaError(f"field name {name!r} is not a non-empty string")
            typ = self.fields.get(name)
            if typ is None:
                if self.declared:
                    raise SchemaError(f"field '{name}' is not declared")
                typ = _infer(value, name)
            elif pa.types.is_null(typ):
                typ = _infer(value, name)
            elif (not self.declared and typ == pa.int64()
                  and isinstance(python_scalar(value, name), float)):
                typ = pa.float64()  # an inferred int64 column widens to float64
            out[name] = _convert(value, typ, name)
            if self.fields.get(name) != typ:
                new[name] = typ
        self.fields.update(new)  # only once the whole row fits
        for name in self.fields:
            out.setdefault(name, None)
        return out

    def error_row(self, row: Mapping[str, Any], error: str) -> dict[str, Any]:
        """A failed row: the engine's columns of ``row`` kept, ``ok=False``, fields null."""
        out: dict[str, Any] = {}
        for name, typ in _BASE_TYPES.items():
            try:
                out[name] = _convert(row.get(name), typ, name)
            except SchemaError:
                out[name] = None
        out["ok"] = False
        out["error"] = error
        for name in self.fields:
            out[name] = None
        return out


# ---------------------------------------------------------------------------------- files


def journal_dir(out: str | os.PathLike) -> Path:
    """The journal directory of ``out``: ``<out>.parts``."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


@functools.cache
def code_version() -> str:
    """``git describe --always --dirty`` of the checkout holding :mod:`aw`, else the package
    version (``aw <version>``), else ``"unknown"``.
    """
    root = Path(__file__).resolve().parents[3]  # the checkout: aw/study/sweep/store.py
    try:
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=root,
                             capture_output=True, text=True, timeout=10)
        if top.returncode == 0 and Path(top.stdout.strip()).resolve() == root:
            desc = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=root,
                                  capture_output=True, text=True, timeout=10)
            if desc.returncode == 0 and desc.stdout.strip():
                return desc.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    from importlib.metadata import PackageNotFoundError, version
    try:
        return f"aw {version('aw')}"
    except PackageNotFoundError:
        return "unknown"


def _metadata(schema: pa.Schema | None) -> dict[str, str]:
    if schema is None or not schema.metadata:
        return {}
    return {k.decode(): v.decode() for k, v in schema.metadata.items()}


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_atomic(table: pa.Table, path: Path) -> None:
    """Write ``table`` to ``path`` through a temporary file and an atomic rename."""
    tmp = path.with_name(f"{_TMP_PREFIX}{path.name}-{os.getpid()}-{uuid.uuid4().hex[:8]}")
    try:
        pq.write_table(table, tmp)
        _fsync(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _parts(out: Path) -> list[Path]:
    """The journal's finished part files, oldest first (their names sort by time)."""
    jdir = journal_dir(out)
    if not jdir.is_dir():
        return []
    return sorted(p for p in jdir.iterdir()
                  if p.name.endswith(_PART_SUFFIX) and not p.name.startswith("."))


def _read(path: Path, columns: list[str] | None = None) -> pa.Table | None:
    """A stored table, or None (with a warning) if the file cannot be read as one."""
    try:
        table = pq.read_table(path, columns=columns)
    except FileNotFoundError:
        return None
    except (OSError, pa.ArrowException) as exc:
        warnings.warn(f"skipping unreadable sweep file {path}: {exc}", stacklevel=3)
        return None
    if "index" not in table.column_names or "ok" not in table.column_names:
        raise AWInputError(f"{path} is not a sweep file (no 'index' and 'ok' columns)")
    return table


def _sources(out: Path, columns: list[str] | None = None
             ) -> tuple[list[pa.Table], list[Path], dict[str, str]]:
    """The tables of ``out`` then of the journal, the parts read, and the latest metadata."""
    tables, read, meta = [], [], {}
    if out.exists():
        table = _read(out, columns)
        if table is None:
            raise AWInputError(f"{out} exists but is not a readable Parquet file")
        tables.append(table)
        meta = _metadata(pq.read_schema(out))
    for part in _parts(out):
        table = _read(part, columns)
        if table is None:
            continue
        tables.append(table)
        read.append(part)
        meta = _metadata(table.schema) or meta
    return tables, read, meta


def _combine(tables: list[pa.Table], schema: pa.Schema | None) -> pa.Table:
    """One table: the latest row of each index, sorted by index, in the schema's order."""
    tables = [t.replace_schema_metadata(None) for t in tables]
    table = pa.concat_tables(tables, promote_options="permissive")  # null → T, int → float
    if schema is None:
        base = [n for n in _BASE_NAMES if n in table.column_names]
        rest = [n for n in table.column_names if n not in _BASE_TYPES]
        table = table.select(base + rest)
        fields = [pa.field(n, _BASE_TYPES[n], nullable=n not in ("index", "ok"))
                  for n in base] + [table.schema.field(n) for n in rest]
        schema = pa.schema(fields)
    else:
        for name in schema.names:
            if name not in table.column_names:
                table = table.append_column(name, pa.nulls(len(table), schema.field(name).type))
        table = table.select(schema.names)
    if len(table):
        index = table["index"].to_numpy(zero_copy_only=False)
        _, last_reversed = np.unique(index[::-1], return_index=True)
        table = table.take(pa.array(len(index) - 1 - last_reversed))  # sorted by index
    return table.cast(schema.remove_metadata())


def read_sweep(out: str | os.PathLike) -> pa.Table:
    """Every finished row of a sweep, consolidated or still in its journal.

    Parameters
    ----------
    out : path
        The sweep's Parquet file (it need not exist yet if its journal does).

    Returns
    -------
    pyarrow.Table
        One row per index (the latest one written), sorted by index, with the file
        metadata of the latest run.

    Raises
    ------
    FileNotFoundError
        If neither ``out`` nor its journal exists.
    """
    out = Path(out)
    if not out.exists() and not journal_dir(out).is_dir():
        raise FileNotFoundError(f"no sweep at {out}")
    tables, _, meta = _sources(out)
    if not tables:
        return SweepSchema().arrow(meta).empty_table()
    return _combine(tables, None).replace_schema_metadata(meta or None)


def done_indices(out: str | os.PathLike, *, include_failed: bool = True) -> set[int]:
    """The indices of the finished points of a sweep (``out`` and its journal).

    Parameters
    ----------
    out : path
        The sweep's Parquet file; a missing sweep has no finished point.
    include_failed : bool
        Count the points whose latest row has ``ok=False`` as finished (default).

    Returns
    -------
    set of int
    """
    out = Path(out)
    tables, _, _ = _sources(out, ["index", "ok"])
    latest: dict[int, bool] = {}
    for table in tables:
        for i, ok in zip(table["index"].to_pylist(), table["ok"].to_pylist(), strict=True):
            latest[int(i)] = bool(ok)
    return {i for i, ok in latest.items() if ok or include_failed}


def stored_seed(out: str | os.PathLike) -> int | None:
    """The seed recorded in a sweep's metadata (``out`` or its journal), or None."""
    out = Path(out)
    metas = []
    if out.exists():
        with contextlib.suppress(OSError, pa.ArrowException):
            metas.append(_metadata(pq.read_schema(out)))
    for part in _parts(out):
        with contextlib.suppress(OSError, pa.ArrowException):
            metas.append(_metadata(pq.read_schema(part)))
    for meta in metas:
        if meta.get("seed") not in (None, ""):
            return int(meta["seed"])
    return None


def consolidate(out: str | os.PathLike, *, schema: SweepSchema | None = None,
                metadata: Mapping[str, str] | None = None) -> int:
    """Merge the journal into ``out`` atomically, then delete the merged parts.

    Parameters
    ----------
    out : path
        The sweep's Parquet file.
    schema : SweepSchema, optional
        The columns to write (default: those found in the files).
    metadata : mapping of str to str, optional
        File metadata (default: that of the latest part, else of ``out``).

    Returns
    -------
    int
        The number of rows in ``out`` (0, and no file written, if there is nothing).

    Notes
    -----
    Not safe against a concurrent writer of the same sweep: :class:`SweepJournal` holds a
    lock while a sweep runs.
    """
    out = Path(out)
    jdir = journal_dir(out)
    tables, read, meta = _sources(out)
    meta = dict(metadata) if metadata is not None else meta
    if read:
        table = _combine(tables, schema.arrow() if schema is not None else None)
        _write_atomic(table.replace_schema_metadata(meta or None), out)
    for part in read:
        with contextlib.suppress(FileNotFoundError):
            part.unlink()
    if jdir.is_dir():
        for stale in jdir.glob(f"{_TMP_PREFIX}*"):  # left by a killed writer
            with contextlib.suppress(OSError):
                stale.unlink()
    return pq.ParquetFile(out).metadata.num_rows if out.exists() else 0


class SweepJournal:
    """The writer of a sweep: lock, resume checks, one part file per row, consolidation.

    Use as a context manager: entering locks the sweep (``fcntl.flock`` on the journal
    directory, so two sweeps cannot write the same file at once), checks the seed and the
    schema against what is stored, and consolidates earlier parts; :meth:`write` stores a row;
    :meth:`consolidate` (also called on exit) merges the journal into ``out``.

    Parameters
    ----------
    out : path
        The sweep's Parquet file. Its directory must exist.
    seed : int
        The sweep seed; a stored sweep with another seed is refused.
    schema : SweepSchema
        The columns; a declared schema must agree with the stored one.
    metadata : mapping of str to str
        File metadata of this run (``seed``, ``code_version`` and ``aw_sweep_format`` are
        added).

    Raises
    ------
    AWInputError
        Another seed or other fields stored; the directory of ``out`` is missing; another
        process is writing this sweep.
    """

    def __init__(self, out: str | os.PathLike, *, seed: int, schema: SweepSchema,
                 metadata: Mapping[str, str] | None = None) -> None:
        self.out = Path(out)
        self.seed = int(seed)
        self.schema = schema
        meta = {str(k): v if isinstance(v, str) else json.dumps(v, default=str)
                for k, v in (metadata or {}).items()}
        meta.setdefault("command", " ".join(sys.argv))
        meta.update(aw_sweep_format=FORMAT_VERSION, code_version=code_version(),
                    seed=str(self.seed),
                    created=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"))
        self.metadata = meta
        self._lock_fd: int | None = None
        self._counter = 0

    # -- context
    def __enter__(self) -> SweepJournal:
        if not self.out.parent.is_dir():
            raise AWInputError(f"the directory of {self.out} does not exist")
        if self.out.is_dir():
            raise AWInputError(f"{self.out} is a directory")
        jdir = journal_dir(self.out)
        jdir.mkdir(exist_ok=True)
        self._lock(jdir)
        try:
            seed = stored_seed(self.out)
            if seed is not None and seed != self.seed:
                raise AWInputError(f"{self.out} holds a sweep with seed {seed}, not "
                                   f"{self.seed}; use another --out or the same seed")
            tables, _, _ = _sources(self.out)
            if tables:
                self.schema.merge_stored(_combine(tables, None).schema)
                consolidate(self.out, schema=self.schema, metadata=self.metadata)
        except BaseException:
            self._unlock()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self.consolidate()
        finally:
            with contextlib.suppress(OSError):
                journal_dir(self.out).rmdir()  # only if empty
            self._unlock()

    def _lock(self, jdir: Path) -> None:
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            return
        fd = os.open(jdir, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise AWInputError(f"another process is writing the sweep {self.out}") from None
        self._lock_fd = fd

    def _unlock(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # releases the flock
            self._lock_fd = None

    # -- rows
    def conform(self, row: Mapping[str, Any]) -> dict[str, Any]:
        """The row fitted to the schema; a row that does not fit becomes a failed row."""
        try:
            return self.schema.conform(row)
        except SchemaError as exc:
            return self.schema.error_row(row, f"SchemaError: {exc}")

    def write(self, row: Mapping[str, Any]) -> dict[str, Any]:
        """Store one finished row in the journal (atomically); returns the stored row."""
        if row.get("code_version") is None:
            row = {**row, "code_version": self.metadata["code_version"]}
        row = self.conform(row)
        table = pa.Table.from_pylist([row], schema=self.schema.arrow(self.metadata))
        self._counter += 1
        name = (f"{_dt.datetime.now(_dt.UTC).strftime('%Y%m%dT%H%M%S%f')}-{os.getpid()}-"
                f"{self._counter:07d}-{row['index']}{_PART_SUFFIX}")
        _write_atomic(table, journal_dir(self.out) / name)
        return row

    def done(self, *, include_failed: bool = True) -> set[int]:
        """The finished indices (see :func:`done_indices`)."""
        return done_indices(self.out, include_failed=include_failed)

    def consolidate(self) -> int:
        """Merge the journal into ``out`` (see :func:`consolidate`); the number of rows."""
        return consolidate(self.out, schema=self.schema, metadata=self.metadata)

