"""Command line of the sweep: ``python -m aw sweep``.

``python -m aw sweep --points N --seed S --out sweep.parquet [--scheduler ADDRESS]
[--workers W] [--retry-failed] [--no-progress]`` runs the study point function
``aw.study.sweep.point.study_point(index, seed)`` for the indices 0 … N-1 on Dask (a local
cluster of
W worker processes, default 2, or the ``distributed`` scheduler at ADDRESS), stores each row in
the Parquet file as it arrives and skips the points already there (see
:func:`aw.study.sweep.runner.run_sweep`). It prints a JSON summary on stdout.

Exit codes: 0 done (failed points are rows with ``ok=False``, part of the result); 2 bad input
(bad options, another seed in the file, no scheduler at ADDRESS, a bad ``--point-function``);
4 internal error (the study point function is missing, points lost with the scheduler, an
unexpected exception); 130 interrupted by Ctrl-C (the finished rows are kept; run the same
command again to resume). Errors are one line on stderr.

The hidden option ``--point-function module:function`` runs another point function (tests).
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import shlex
import sys
from collections.abc import Callable

from aw.errors import AWInputError

EXIT_INTERNAL = 4
EXIT_INTERRUPTED = 130
STUDY_POINT = "aw.study.sweep.point:study_point"


def _internal(message: str) -> int:
    print(f"aw: internal error: {' '.join(message.split())}", file=sys.stderr)
    return EXIT_INTERNAL


def load_point_function(spec: str) -> Callable:
    """The function named by ``module:function`` (``module`` importable here and by the
    workers).

    Parameters
    ----------
    spec : str
        ``module:function``, e.g. ``aw.study.sweep.point:study_point``.

    Returns
    -------
    callable
        The point function ``(index, seed) -> dict``.

    Raises
    ------
    AWInputError
        If ``spec`` is not of that form, the module cannot be imported or has no such
        callable.
    """
    module_name, sep, name = spec.partition(":")
    if not sep or not module_name or not name.isidentifier():
        raise AWInputError(f"--point-function must be module:function, got '{spec}'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise AWInputError(f"--point-function: cannot import {module_name}: {exc}") from None
    fn = getattr(module, name, None)
    if not callable(fn):
        raise AWInputError(f"--point-function: {module_name} has no function {name}")
    return fn


def _study_point() -> Callable | None:
    """``aw.study.sweep.point.study_point`` (``STUDY_POINT``), or ``None`` with the reason
    on stderr (an internal error: the package's own point function must import)."""
    try:
        return load_point_function(STUDY_POINT)
    except AWInputError as exc:
        _internal(str(exc).replace("--point-function: ", ""))
    except Exception as exc:  # a broken module must not give a traceback
        _internal(f"cannot import {STUDY_POINT}: {type(exc).__name__}: {exc}")
    return None


def _command(args: argparse.Namespace) -> str:
    words = ["python", "-m", "aw", "sweep", "--points", str(args.points), "--seed",
             str(args.seed), "--out", args.out]
    if args.scheduler:
        words += ["--scheduler", args.scheduler]
    if args.workers is not None:
        words += ["--workers", str(args.workers)]
    if args.retry_failed:
        words.append("--retry-failed")
    if args.point_function:
        words += ["--point-function", args.point_function]
    return shlex.join(words)


def _cmd_sweep(args: argparse.Namespace) -> int:
    if args.points < 1:
        raise AWInputError(f"--points must be at least 1, got {args.points}")
    if args.seed < 0:
        raise AWInputError(f"--seed must be a non-negative integer, got {args.seed}")
    if args.workers is not None and args.workers < 1:
        raise AWInputError(f"--workers must be at least 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise AWInputError("--workers starts a local cluster; it cannot go with --scheduler")
    if args.point_function:
        point_fn = load_point_function(args.point_function)
    else:
        point_fn = _study_point()
        if point_fn is None:
            return EXIT_INTERNAL
    for name in ("distributed", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    try:
        from aw.study.sweep.runner import run_sweep

        summary = run_sweep(point_fn, range(args.points), out=args.out, seed=args.seed,
                            workers=args.workers or 2, scheduler=args.scheduler,
                            progress=not args.no_progress, retry_failed=args.retry_failed,
                            metadata={"command": _command(args),
                                      "point_function": args.point_function or STUDY_POINT})
    except KeyboardInterrupt:
        print(f"aw: interrupted before any point was computed; the rows stored in "
              f"{args.out} are kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (AWInputError, OSError):
        raise
    except Exception as exc:
        return _internal(f"{type(exc).__name__}: {exc}")
    print(json.dumps(summary.as_dict(), allow_nan=False))
    if summary.interrupted:
        print(f"aw: interrupted: {summary.rows} rows kept in {args.out} ({summary.computed} "
              f"new, {summary.lost} not computed); run the same command to resume",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    if summary.lost:
        return _internal(f"{summary.lost} points were not computed (lost with the "
                         "scheduler); run the same command to compute them")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``sweep`` to the ``python -m aw`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of ``python -m aw`` (``build_parser``).
    """
    s = sub.add_parser("sweep", help="sweep the study over sampled benches and scenarios on "
                       "Dask; resumable Parquet output")
    s.add_argument("--points", type=int, required=True, help="number of points N (indices "
                   "0 … N-1)")
    s.add_argument("--seed", type=int, required=True, help="seed of the sampling")
    s.add_argument("--out", required=True, help="Parquet file (resumed if it exists)")
    s.add_argument("--scheduler", help="address of a running distributed scheduler, "
                   "e.g. tcp://127.0.0.1:8786 (default: a local cluster)")
    s.add_argument("--workers", type=int, help="worker processes of the local cluster "
                   "(default 2)")
    s.add_argument("--retry-failed", action="store_true",
                   help="compute again the points stored with ok=False")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.add_argument("--point-function", help=argparse.SUPPRESS)
    s.set_defaults(func=_cmd_sweep)
