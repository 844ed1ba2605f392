"""Cheap real point functions for the sweep engine's tests (importable by Dask workers).

``oscillator_point(index, seed)`` is a deterministic function of the ``index``-th point of a
scrambled Sobol sequence (``scipy.stats.qmc``, scrambled by ``seed``) mapped to a damped
second-order loop: natural frequency, damping, loop gain. It computes the closed-loop
eigenvalues (numpy/LAPACK), the decay rate, the overshoot of the step response and two
"claims" (one of them null where it cannot be tested), so a row has float, int, string and
nullable boolean fields, like a study record.

The variants add a failure, a side channel, a delay or a crash on top of it; some of them use
the directory named by ``AW_SWEEP_TEST_DIR`` in the worker's environment.
"""

from __future__ import annotations

import math
import os
import signal
import time
from pathlib import Path

import numpy as np
from scipy.stats import qmc

FIELDS = {"wn": "float", "zeta": "float", "gain": "float", "decay": "float",
          "overshoot": "float", "n_unstable": "int", "regime": "str",
          "claim_C1": "bool", "claim_C2": "bool"}


def unit_point(index: int, seed: int, d: int = 3) -> np.ndarray:
    """The ``index``-th point of the Sobol sequence scrambled by ``seed``, in [0, 1)^d."""
    sobol = qmc.Sobol(d, scramble=True, rng=seed)
    if index:
        sobol.fast_forward(index)
    return sobol.random(1)[0]


def oscillator_point(index: int, seed: int) -> dict:
    """A study-like record of the damped loop at the ``index``-th Sobol point."""
    x = unit_point(index, seed)
    wn = 0.5 + 9.5 * x[0]
    zeta = -0.1 + 1.2 * x[1]
    gain = 0.1 + 4.9 * x[2]
    A = np.array([[0.0, 1.0], [-(wn**2) * (1.0 + gain), -2.0 * zeta * wn]])
    eig = np.linalg.eigvals(A)
    decay = float(-np.max(eig.real))
    z = zeta / math.sqrt(1.0 + gain)  # damping of the closed loop
    overshoot = math.exp(-math.pi * z / math.sqrt(1.0 - z * z)) if 0.0 < z < 1.0 else None
    return {"wn": wn, "zeta": zeta, "gain": gain, "decay": decay, "overshoot": overshoot,
            "n_unstable": int(np.sum(eig.real > 0)),
            "regime": "stable" if decay > 0 else "unstable",
            "claim_C1": bool(decay > 0),
            "claim_C2": None if overshoot is None else bool(overshoot < 0.5)}


oscillator_point.fields = FIELDS


def failing_point(index: int, seed: int) -> dict:
    """Raises for every index ≡ 1 (mod 3); otherwise :func:`oscillator_point`."""
    if index % 3 == 1:
        raise ValueError(f"point {index} cannot be computed")
    return oscillator_point(index, seed)


failing_point.fields = FIELDS


def _scratch() -> Path:
    return Path(os.environ["AW_SWEEP_TEST_DIR"])


def counting_point(index: int, seed: int) -> dict:
    """:func:`oscillator_point`, appending ``index`` to ``$AW_SWEEP_TEST_DIR/count-SEED``."""
    with open(_scratch() / f"count-{seed}", "a") as f:
        f.write(f"{index}\n")
    return oscillator_point(index, seed)


counting_point.fields = FIELDS


def slow_point(index: int, seed: int) -> dict:
    """:func:`oscillator_point` after 0.25 s."""
    time.sleep(0.25)
    return oscillator_point(index, seed)


slow_point.fields = FIELDS


def killing_point(index: int, seed: int) -> dict:
    """Index 1 kills its worker process (SIGKILL) the first time, then computes normally;
    with an odd seed it kills it every time."""
    marker = _scratch() / f"killed-{seed}-{index}"
    if index == 1 and (seed % 2 == 1 or not marker.exists()):
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return oscillator_point(index, seed)


killing_point.fields = FIELDS


def blas_point(index: int, seed: int) -> dict:
    """The worker's BLAS threads (threadpoolctl) and its OpenMP/BLAS environment."""
    from threadpoolctl import threadpool_info

    np.linalg.eigvals(np.eye(3))  # numpy's BLAS/LAPACK loaded
    info = threadpool_info()
    return {"blas_max_threads": max((lib["num_threads"] for lib in info
                                     if lib["user_api"] == "blas"), default=-1),
            "blas_libraries": len([lib for lib in info if lib["user_api"] == "blas"]),
            "omp_env": os.environ.get("OMP_NUM_THREADS"),
            "openblas_env": os.environ.get("OPENBLAS_NUM_THREADS"),
            "mkl_env": os.environ.get("MKL_NUM_THREADS"),
            "pythonpath": os.environ.get("PYTHONPATH", ""),
            "start_env": _start_environ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                        "MKL_NUM_THREADS")}


def _start_environ(*names: str) -> str:
    """``NAME=value,…`` from the environment the process was started with (Linux
    ``/proc/self/environ``, unchanged by later ``os.environ`` updates), or ``"?"``."""
    try:
        raw = Path("/proc/self/environ").read_bytes()
    except OSError:
        return "?"
    env = dict(item.split("=", 1) for item in raw.decode(errors="replace").split("\0")
               if "=" in item)
    return ",".join(f"{n}={env.get(n)}" for n in names)


def raw_point(index: int, seed: int) -> dict:
    """Fields without a declaration (types inferred), like a study record: numpy scalars, its
    own ``index``, ``seed`` and ``seconds``, a null claim, a count ``n`` that is a float at
    index 2 (the column widens to float64). Index 1 returns a wrong ``index`` and index 3 a
    claim that is not a boolean: two failed rows."""
    return {"index": 99 if index == 1 else index, "seed": seed, "seconds": 0.5,
            "x": np.float64(index / 2), "n": 2.5 if index == 2 else np.int64(index),
            "flag": np.bool_(index % 2), "claim_C3": "maybe" if index == 3 else None,
            "note": None if index else "first"}
