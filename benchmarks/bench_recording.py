"""Benchmark of aw.io.recording.write_recording: 8 signals of 100 000 samples in under 0.2 s.

The 8 signals are those of one design with one output, one actuator and two controller
states: r, y, u_c, u_p, u_act, u_hat and x_c (2 channels), each of N samples. The time of
a write (input checks, blueprint, send_columns, file flush and close) is the median of 5
writes to fresh files. The written file is then checked with ``rerun rrd verify``.

Prints a markdown table and exits 1 if the median misses the target.

Usage: ``python benchmarks/bench_recording.py [--samples N] [--repeats R] [--target S]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aw.io.recording import read_recording, recording_stats, verify_recording, write_recording  # noqa: E402
from aw.sim.traces import SimulationResult  # noqa: E402


def make_result(n: int) -> SimulationResult:
    """One design, p = 1, m = 1, n_c = 2: 8 channels of n samples."""
    t = np.linspace(0.0, 100.0, n)
    u_c = 2.0 * np.sin(3.0 * t)[:, None]
    return SimulationResult(
        t=t,
        r=np.sign(np.sin(0.2 * t))[:, None],
        y=np.sin(0.2 * t + 0.1)[:, None],
        u_c=u_c,
        u_p=np.clip(u_c, -1.0, 1.0),
        x_c=np.column_stack([np.cos(t), np.sin(0.5 * t)]),
        u_act=0.95 * u_c,
        u_hat=np.clip(u_c, -1.0, 1.0) + 1e-3,
        labels={"y": ["shaft torque"], "u": ["throttle"]},
    )


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; return 0 if the target is met, 1 otherwise."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--target", type=float, default=0.2, help="seconds, median")
    args = parser.parse_args(argv)
    os.environ.setdefault("CI", "true")  # rerun's CLI (verify) skips analytics when CI is set

    results = {"AW_QcRc": make_result(args.samples)}
    with tempfile.TemporaryDirectory() as tmp:
        seconds = []
        for i in range(args.repeats):
            path = Path(tmp) / f"bench{i}.rrd"
            start = time.perf_counter()
            write_recording(path, recording_id="bench", figure="bench", results=results)
            seconds.append(time.perf_counter() - start)
        verify_recording(path)
        stats = recording_stats(path)
        back = read_recording(path)
    signals = len(back)
    if stats["samples"] != signals * args.samples or signals != 8:
        print(f"wrote {signals} signals / {stats['samples']} samples, expected 8 x {args.samples}")
        return 1

    median = statistics.median(seconds)
    print(f"| samples | signals | seconds (median of {args.repeats}) | file size MiB |")
    print("|---:|---:|---:|---:|")
    print(f"| {args.samples} | {signals} | {median:.4f} | {stats['size_bytes'] / 2**20:.2f} |")
    print()
    print(f"all runs (s): {', '.join(f'{s:.4f}' for s in seconds)}; file {stats['size_bytes']} B")
    if median >= args.target:
        print(f"FAIL: median {median:.4f} s >= target {args.target} s")
        return 1
    print(f"OK: median {median:.4f} s < target {args.target} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
