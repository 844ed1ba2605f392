"""The machine's speed at the moment, by a fixed workload that does not depend on the package.

The project's 2-core machine runs at speeds that differ by up to two times between runs an
hour apart, idle both times (README, "Set-up and build"), so a timing means little without
the machine's speed beside it. This script times two fixed workloads, each the least of five
repeats:

* ``python``: 200 000 iterations of the float arithmetic and small-list work the simulator's
  step loop does in Python (the bench model's kind of code);
* ``numpy``: 2 000 products of a 30 × 44 matrix with a vector and 200 symmetric eigenvalue
  problems of size 60 (the per-step and per-frequency calls of the package's numerics).

Usage: ``python benchmarks/machine_phase.py`` (about 3 s). Prints one line, e.g.
``machine phase: python 61.2 ms, numpy 25.1 ms`` — report it beside a timing; the ratio of
two lines is the ratio of the machine's speeds.
"""

from __future__ import annotations

import math
import os
import time

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import numpy as np  # noqa: E402


def python_work() -> float:
    x = [0.1 * k for k in range(8)]
    acc = 0.0
    for k in range(200_000):
        y = [xi * 0.999 + 1e-3 * math.sin(k * 1e-3) for xi in x[:4]]
        acc += min(max(y[0], -1.0), 1.0) + sum(y)
    return acc


def numpy_work() -> float:
    rng = np.random.default_rng(0)
    K, v = rng.standard_normal((30, 44)), rng.standard_normal(44)
    acc = 0.0
    for _ in range(2000):
        acc += float((K @ v)[0])
    A = rng.standard_normal((60, 60))
    A = A + A.T
    for _ in range(200):
        acc += float(np.linalg.eigvalsh(A)[-1])
    return acc


def best_of(fn, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    py, nu = best_of(python_work), best_of(numpy_work)
    print(f"machine phase: python {1e3 * py:.1f} ms, numpy {1e3 * nu:.1f} ms "
          f"({time.strftime('%Y-%m-%d %H:%M')})")


if __name__ == "__main__":
    main()
