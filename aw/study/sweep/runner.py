"""The sweep engine: any point function over indices on Dask, each finished row stored at once.

:func:`run_sweep` maps ``point_fn(index, seed) -> dict`` over the indices not yet in the
output, on a :class:`distributed.LocalCluster` (``workers`` processes of one thread each) or
on an existing ``distributed`` scheduler, and stores every row as it arrives through
:class:`aw.study.sweep.store.SweepJournal` (crash-safe; see :mod:`aw.study.sweep.store`).

Guarantees
----------
* **Resume**: points already in the output (or its journal) are skipped; failed ones too
  unless ``retry_failed``.
* **No point ends the sweep**: an exception inside the point function becomes a row with
  ``ok=False`` and ``error="TypeName: message"``; so does a row that does not fit the schema.
* **A killed worker**: Dask reschedules its points on another worker (and retries a raising
  task ``retries`` times); a point that keeps killing workers (more often than
  ``distributed.scheduler.allowed-failures``, default 3) ends as ``KilledWorker`` in its row's
  ``error`` — and so may an innocent point that was on the dying worker as often; rerun with
  ``retry_failed`` to compute those again. Rows already stored are never touched.
* **Ctrl-C** (``KeyboardInterrupt``, also raised from ``on_row``): the pending points are
  cancelled, every finished row is kept and consolidated, and the summary says
  ``interrupted`` (no exception). A second Ctrl-C during the consolidation is deferred until
  it is done. Local workers ignore SIGINT (see :func:`local_cluster`), so a terminal's Ctrl-C
  stops the sweep, not the workers under it.
* **One BLAS thread per worker**: ``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS`` and
  ``MKL_NUM_THREADS`` are 1 in a local worker's environment before it starts (Dask's
  ``distributed.nanny.pre-spawn-environ``, forced even if the caller's environment says
  otherwise), and a worker plugin sets them and applies ``threadpoolctl.threadpool_limits(1)``
  on every worker, local or remote.

The point function must be importable by the workers (a module-level function; cloudpickle
sends it by reference). For a local cluster the directory its module was imported from is put
on the workers' ``PYTHONPATH``; remote workers must have it on theirs.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aw.errors import AWInputError
from aw.study.sweep.store import BASE_COLUMNS, SweepJournal, SweepSchema, python_scalar

__all__ = ["BLAS_ENV", "SweepSummary", "dask_setup", "describe_exception", "local_cluster",
           "run_sweep"]

#: The worker environment that pins BLAS/OpenMP to one thread.
BLAS_ENV: dict[str, str] = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                            "MKL_NUM_THREADS": "1"}
#: The engine's columns a point function may return (``index`` and ``seed`` if they are its
#: arguments, ``seconds`` if it times itself, ``ok`` and ``error`` if it caught a failure).
_POINT_BASE = ("index", "seed", "seconds", "ok", "error")
_RESERVED = tuple(name for name, _, _ in BASE_COLUMNS if name not in _POINT_BASE)
_ERROR_CHARS = 4000

PointFunction = Callable[[int, int], Mapping[str, Any]]


@dataclass(frozen=True)
class SweepSummary:
    """What a call of :func:`run_sweep` did.

    Attributes
    ----------
    out : str
        The Parquet file.
    requested : int
        Indices asked for.
    skipped : int
        Of those, already in the output (not computed again).
    computed : int
        Rows stored by this run (ok or failed).
    failed : int
        Of those, rows with ``ok=False``.
    lost : int
        Points neither stored nor skipped (cancelled by Ctrl-C or lost with the scheduler);
        a later run computes them.
    interrupted : bool
        The run was stopped by Ctrl-C.
    rows : int
        Rows in the output after this run.
    seconds : float
        Wall time of the run.
    workers : int
        Workers of the cluster when the points were submitted (0 if nothing to compute).
    """

    out: str
    requested: int
    skipped: int
    computed: int
    failed: int
    lost: int
    interrupted: bool
    rows: int
    seconds: float
    workers: int

    def as_dict(self) -> dict[str, Any]:
        """The summary as a JSON-ready dict."""
        return asdict(self)


def describe_exception(exc: BaseException) -> str:
    """``"TypeName: message"`` on one line (whitespace collapsed, at most 4000 characters)."""
    text = " ".join(str(exc).split())
    text = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    return text[:_ERROR_CHARS]


def _worker_address() -> str | None:
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return None


def _evaluate(index: int, *, point_fn: PointFunction, seed: int) -> dict[str, Any]:
    """Run one point in a worker: the row, or a failed row if the point function raises."""
    start = time.perf_counter()
    try:
        values = point_fn(index, seed)
        if not isinstance(values, Mapping):
            raise TypeError(f"the point function returned a {type(values).__name__}, "
                            "not a mapping")
        values = {str(k): python_scalar(v, str(k)) for k, v in values.items()}
        reserved = sorted(set(values) & set(_RESERVED))
        if reserved:
            raise ValueError(f"the point function returned the engine's column(s) "
                             f"{reserved}")
        for name, given in (("index", index), ("seed", seed)):
            returned = values.pop(name, given)
            if returned != given:
                raise ValueError(f"the point function returned {name}={returned!r} for "
                                 f"{name} {given}")
        own_seconds = values.pop("seconds", None)
        error = values.pop("error", None)
        ok = values.pop("ok", error is None)
        if not isinstance(ok, bool):
            raise TypeError(f"the point function's 'ok' is a {type(ok).__name__}, not a bool")
        if error is not None and not isinstance(error, str):
            raise TypeError(f"the point function's 'error' is a {type(error).__name__}")
    except Exception as exc:
        values, ok, error, own_seconds = {}, False, describe_exception(exc), None
    seconds = time.perf_counter() - start
    if isinstance(own_seconds, int | float) and not isinstance(own_seconds, bool) and (
            math.isfinite(own_seconds) and own_seconds >= 0):
        seconds = float(own_seconds)  # the point's own measure of its wall time
    return {**values, "index": index, "seed": seed, "ok": ok, "error": error,
            "seconds": seconds, "pid": os.getpid(), "worker": _worker_address()}


def _pin_blas_threads() -> None:
    os.environ.update(BLAS_ENV)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    threadpool_limits(limits=1)


def _blas_plugin() -> Any:
    from distributed.diagnostics.plugin import WorkerPlugin

    class PinBLASThreads(WorkerPlugin):
        """Worker plugin: one BLAS/OpenMP thread (environment and threadpoolctl)."""

        name = "aw-sweep-pin-blas-threads"

        def setup(self, worker: Any) -> None:
            _pin_blas_threads()

    return PinBLASThreads()


@contextlib.contextmanager
def _environ(values: Mapping[str, str]) -> Iterator[None]:
    """Set environment variables for the duration of the block, then restore them."""
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _module_root(fn: Callable) -> str | None:
    """The ``sys.path`` entry the function's module was imported from (None for __main__)."""
    name = getattr(fn, "__module__", None)
    module = sys.modules.get(name or "")
    file = getattr(module, "__file__", None)
    if not name or name == "__main__" or not file:
        return None
    root = Path(file).resolve().parent
    depth = name.count(".") + (Path(file).name == "__init__.py")
    for _ in range(depth):
        root = root.parent
    return str(root)


def _pythonpath(*extra: str | None) -> str:
    entries = [e for e in extra if e]
    entries += [e for e in os.environ.get("PYTHONPATH", "").split(os.pathsep) if e]
    return os.pathsep.join(dict.fromkeys(entries))


def local_cluster(workers: int = 2, *, env: Mapping[str, str] | None = None) -> Any:
    """A :class:`distributed.LocalCluster` of ``workers`` one-thread processes on 127.0.0.1.

    Parameters
    ----------
    workers : int
        Worker processes (``threads_per_worker=1``, ``processes=True``).
    env : mapping of str to str, optional
        More environment variables for the workers (for example ``PYTHONPATH``).

    Returns
    -------
    distributed.LocalCluster
        No dashboard; the workers' logs silenced. Close it when done.

    Notes
    -----
    The workers ignore Ctrl-C (SIGINT, which a terminal sends to the whole process group):
    stopping them is this process's business (:func:`run_sweep` keeps the finished rows and
    closes the cluster). They are spawned while this process ignores SIGINT, so they start
    with it ignored, and the preload hook :func:`dask_setup` ignores it again in a worker
    restarted later. A Ctrl-C while the cluster starts (a few seconds) is therefore lost.

    :data:`BLAS_ENV` is set before the worker processes are spawned (so before they import
    numpy): it goes in ``distributed.nanny.pre-spawn-environ`` and in this process's
    environment while the nannies are created (Dask lets an existing variable win over that
    configuration; a nanny sets these variables in this process again when it restarts a
    worker, as Dask does by default). ``env`` and :data:`BLAS_ENV` are also the nannies'
    ``env``, set in each worker as it starts (a variable of ``env`` thus reaches the
    point function and its subprocesses; a worker's ``sys.path`` is this process's, passed on
    by ``multiprocessing``).
    """
    import dask
    from distributed import LocalCluster

    if not (isinstance(workers, int) and workers >= 1):
        raise AWInputError(f"workers must be a positive integer, got {workers!r}")
    worker_env = {**{str(k): str(v) for k, v in (env or {}).items()}, **BLAS_ENV}
    pre_spawn = {**dask.config.get("distributed.nanny.pre-spawn-environ", default={}),
                 **BLAS_ENV}
    with _environ(BLAS_ENV), _sigint_ignored(), dask.config.set(
            {"distributed.nanny.pre-spawn-environ": pre_spawn}):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            preload=["aw.study.sweep.runner"],  # dask_setup: Ctrl-C ignored
                            host="127.0.0.1", scheduler_port=0, dashboard_address=None,
                            # no dashboard; its HTTP server (health, metrics) on any free
                            # port of 127.0.0.1 rather than on 8787
                            scheduler_kwargs={"dashboard": False,
                                              "dashboard_address": "127.0.0.1:0"},
                            env=worker_env, silence_logs=logging.CRITICAL)


def _check_indices(indices: Iterable[int]) -> list[int]:
    out = []
    for i in indices:
        if isinstance(i, bool) or not isinstance(i, int | np.integer) or i < 0:
            raise AWInputError(f"a point index must be a non-negative integer, got {i!r}")
        out.append(int(i))
    if len(set(out)) != len(out):
        raise AWInputError("the point indices are not unique")
    return out


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ignore SIGINT in this process during the block (main thread only), so that the
    processes spawned meanwhile start with it ignored."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        if previous is not None:  # None: a handler not installed from Python
            signal.signal(signal.SIGINT, previous)


def dask_setup(worker: Any) -> None:
    """Preload hook of the local workers (``preload=["aw.study.sweep.runner"]``): ignore Ctrl-C.

    Parameters
    ----------
    worker : distributed.Worker
        The worker being started (unused).
    """
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[list[bool]]:
    """Hold Ctrl-C during the block (main thread only); yields a flag list set if pressed."""
    pressed: list[bool] = []
    if threading.current_thread() is not threading.main_thread():
        yield pressed
        return
    previous = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, lambda *_: pressed.append(True))
    try:
        yield pressed
    finally:
        signal.signal(signal.SIGINT, previous)


def _connect(scheduler: Any, workers: int, env: Mapping[str, str],
             timeout: float) -> tuple[Any, Any, bool]:
    """The client, the cluster we started (or None), and whether we own the client."""
    from distributed import Client

    if scheduler is not None and not isinstance(scheduler, str):
        return scheduler, None, False  # a Client given by the caller
    if scheduler is None:
        cluster = local_cluster(workers, env=env)
        try:
            return Client(cluster, set_as_default=False), cluster, True
        except BaseException:
            cluster.close()
            raise
    try:
        client = Client(scheduler, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise AWInputError(f"cannot connect to the Dask scheduler at {scheduler}: "
                           f"{describe_exception(exc)}") from None
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError) as exc:
        client.close()
        raise AWInputError(f"the Dask scheduler at {scheduler} has no worker after "
                           f"{timeout:g} s ({describe_exception(exc)})") from None
    return client, None, True


def _import(module: str) -> None:
    importlib.import_module(module)


def _check_workers_import(client: Any, point_fn: Callable) -> None:
    """Refuse to start if a worker cannot import the point function's module (rather than
    storing every point as failed)."""
    module = getattr(point_fn, "__module__", None)
    if not module or module == "__main__":
        return
    try:
        client.run(_import, module)
    except Exception as exc:
        raise AWInputError(f"the Dask workers cannot import {module}, the module of the "
                           f"point function (is it on their PYTHONPATH?): "
                           f"{describe_exception(exc)}") from None


def _progress_bar(total: int, initial: int, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc="sweep", unit="pt", file=sys.stderr,
                disable=not (enabled and sys.stderr.isatty()), dynamic_ncols=True)


def run_sweep(point_fn: PointFunction, indices: Iterable[int], *, out: str | os.PathLike,
              seed: int, workers: int = 2, scheduler: Any = None, progress: bool = True,
              metadata: Mapping[str, Any] | None = None,
              fields: Mapping[str, Any] | None = None, retry_failed: bool = False,
              worker_env: Mapping[str, str] | None = None, retries: int = 1,
              on_row: Callable[[dict[str, Any]], None] | None = None,
              connect_timeout: float = 30.0, no_worker_grace: float = 120.0) -> SweepSummary:
    """Run ``point_fn(index, seed)`` over the indices on Dask and store each row in ``out``.

    Parameters
    ----------
    point_fn : callable
        ``point_fn(index, seed) -> mapping`` of field name to int, float, bool, str or None
        (see :mod:`aw.study.sweep.store`). It may return ``ok`` and ``error`` (a point that caught
        its own failure), ``index`` and ``seed`` (equal to its arguments) and ``seconds``
        (its own wall time, used instead of the engine's measure); ``pid``, ``worker`` and
        ``code_version`` are reserved. Deterministic in ``(index, seed)``; importable by the
        workers.
    indices : iterable of int
        The points (non-negative, unique).
    out : path
        The Parquet file; its journal is ``<out>.parts/``. An existing sweep is resumed.
    seed : int
        The sweep seed, passed to every point and stored; must match a stored sweep's.
    workers : int
        Worker processes of the :func:`local_cluster` started when ``scheduler`` is None.
    scheduler : str or distributed.Client, optional
        Address of an existing scheduler (``tcp://host:port``), or a connected client (left
        open).
    progress : bool
        A progress bar on stderr (only if stderr is a terminal).
    metadata : mapping, optional
        File metadata, for example ``{"command": "..."}`` (default: ``sys.argv``).
    fields : mapping of str to type, optional
        Declared field types (default: ``point_fn.fields`` if it has that attribute, else
        inferred). See :class:`aw.study.sweep.store.SweepSchema`.
    retry_failed : bool
        Compute again the points stored with ``ok=False`` (their new row replaces the old).
    worker_env : mapping of str to str, optional
        More environment variables for local workers.
    retries : int
        Dask retries of a task that raises outside the point function (default 1).
    on_row : callable, optional
        Called in this process with each stored row; a ``KeyboardInterrupt`` it raises is
        handled like Ctrl-C.
    connect_timeout : float
        Seconds to wait for a remote scheduler and its first worker.

    no_worker_grace : float
        Seconds the cluster may have no worker at all while points are pending (a crash
        that the nannies did not restart); after that the pending points are cancelled and
        counted as lost, so the sweep ends (and can be resumed) instead of waiting forever.
    Returns
    -------
    SweepSummary

    Raises
    ------
    AWInputError
        Bad indices, seed or fields; a stored sweep with another seed or fields; no
        scheduler at the address, or no worker; a worker that cannot import the point
        function's module.
    """
    t0 = time.perf_counter()
    indices = _check_indices(indices)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise AWInputError(f"the seed must be a non-negative integer, got {seed!r}")
    if not (isinstance(retries, int) and retries >= 0):
        raise AWInputError(f"retries must be a non-negative integer, got {retries!r}")
    if fields is None:
        fields = getattr(point_fn, "fields", None)
    schema = SweepSchema(fields)
    meta = dict(metadata or {})
    env = {"PYTHONPATH": _pythonpath(_module_root(point_fn)), **(worker_env or {})}
    computed = failed = lost = n_workers = 0
    interrupted = False
    journal = SweepJournal(out, seed=seed, schema=schema, metadata=meta)
    with journal:
        done = journal.done(include_failed=not retry_failed)
        pending = [i for i in indices if i not in done]
        skipped = len(indices) - len(pending)
        client = cluster = None
        own_client = False
        try:
            if pending:
                client, cluster, own_client = _connect(scheduler, workers, env,
                                                       connect_timeout)
                client.register_plugin(_blas_plugin(), name="aw-sweep-pin-blas-threads")
                _check_workers_import(client, point_fn)
                n_workers = len(client.scheduler_info(n_workers=-1)["workers"])
                futures = client.map(_evaluate, pending, point_fn=point_fn, seed=seed,
                                     pure=False, retries=retries)
                index_of = {f.key: i for f, i in zip(futures, pending, strict=True)}
                remaining = {f.key: f for f in futures}
                bar = _progress_bar(len(indices), skipped, progress)
                stop = threading.Event()
                watchdog = threading.Thread(target=_no_worker_watchdog, daemon=True,
                                            args=(client, remaining, no_worker_grace, stop))
                watchdog.start()
                try:
                    from distributed import as_completed

                    for future in as_completed(futures, loop=client.loop):
                        remaining.pop(future.key, None)
                        row = _row_of(future, index_of[future.key], seed)
                        future.release()
                        if row is None:
                            lost += 1
                            continue
                        stored = journal.write(row)
                        computed += 1
                        failed += not stored["ok"]
                        bar.update(1)
                        if failed:
                            bar.set_postfix(failed=failed, refresh=False)
                        if on_row is not None:
                            on_row(stored)
                except KeyboardInterrupt:
                    interrupted = True
                    lost += len(remaining)
                    with contextlib.suppress(Exception):
                        client.cancel(list(remaining.values()))
                finally:
                    stop.set()
                    bar.close()
        finally:
            with _sigint_deferred() as pressed:
                rows = journal.consolidate()
            interrupted = interrupted or bool(pressed)
            if own_client:
                with contextlib.suppress(Exception):
                    client.close(timeout=10)
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close(timeout=20)
    return SweepSummary(out=str(out), requested=len(indices), skipped=skipped,
                        computed=computed, failed=failed, lost=lost, interrupted=interrupted,
                        rows=rows, seconds=time.perf_counter() - t0, workers=n_workers)


def _no_worker_watchdog(client: Any, remaining: dict, grace: float,
                        stop: threading.Event) -> None:
    """Cancel the pending futures once the cluster has had no worker for ``grace`` seconds
    (``as_completed`` then yields them as cancelled: lost rows, not a hang)."""
    since = None
    while not stop.wait(min(5.0, max(grace / 4, 0.1))):
        try:
            n = len(client.scheduler_info(n_workers=-1)["workers"])
        except Exception:  # the scheduler itself is gone: nothing will finish
            n = 0
        if n:
            since = None
            continue
        since = time.monotonic() if since is None else since
        if time.monotonic() - since >= grace and remaining:
            logging.getLogger(__name__).warning(
                "no worker for %.0f s: cancelling %d pending points", grace, len(remaining))
            with contextlib.suppress(Exception):
                client.cancel(list(remaining.values()))
            return


def _row_of(future: Any, index: int, seed: int) -> dict[str, Any] | None:
    """The row of a finished future; a failed row for an errored one; None if cancelled."""
    status = future.status
    if status == "cancelled":
        return None
    if status == "finished":
        try:
            return future.result()
        except Exception as exc:  # could not fetch or deserialise the result
            error = describe_exception(exc)
    else:
        try:
            exc = future.exception()
            error = describe_exception(exc) if exc is not None else f"task {status}"
        except Exception as exc2:
            error = describe_exception(exc2)
    return {"index": index, "seed": seed, "ok": False, "error": error}
