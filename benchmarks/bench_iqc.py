"""Benchmark of the IQC analysis (``aw.iqc.iqc_analysis``, L2 gain) against the number of
Zames–Falb basis poles.

Two loops: the Kothare–Morari example of the public IQC toolbox (8 states, 2 repeated odd
channels; diagonal and full-block multipliers) and the uncertainty channel of the bench's
robust design AW_QcRc_DeltaAct (``aw.iqc.loops.uncertainty_channel``, 26 states, 2 channels,
diagonal). For P = 0 (static), 1, 2, 4, 8 poles log-spaced over [0.1, 10] (Kothare–Morari,
time constants 0.1–100 s) or [1, 100] (bench) the table gives the wall time of the call
(median of ``--repeats``; solve, numpy re-check, frequency twin), the size of the KYP LMI,
the bound γ and whether it verified. Prints markdown and writes
``benchmarks/results_iqc.md`` (``--output``).

With ``--data FILE`` the script instead writes the bench's multiplier study
(``aw.study.iqc.bench_multipliers``: Table I under the sector and Zames–Falb classes, the
H2 and L2 designs) as JSON, with the date and the git commit, for book chapter 8
(``data/multipliers.json``).

Usage: ``python benchmarks/bench_iqc.py [--repeats R] [--poles P ...] [--output FILE]``
or ``python benchmarks/bench_iqc.py --data data/multipliers.json``
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np

from aw.errors import LMIInfeasibleError
from aw.iqc import Multiplier, iqc_analysis
from aw.iqc.loops import kothare_morari, uncertainty_channel


def _cases() -> list[tuple[str, object, str, tuple[float, float]]]:
    from aw.bench import Bench
    from aw.study import Study

    study = Study(Bench.default())
    bench = uncertainty_channel(study.loop, study.designs["AW_QcRc_DeltaAct"].L)
    km = kothare_morari()
    return [("Kothare–Morari", km, "diagonal", (0.1, 10.0)),
            ("Kothare–Morari", km, "full", (0.1, 10.0)),
            ("bench AW_QcRc_DeltaAct", bench, "diagonal", (1.0, 100.0))]


def write_data(path: str) -> None:
    """The bench's multiplier study as JSON, with its provenance."""
    from aw.bench import Bench
    from aw.study import Study
    from aw.study.iqc import bench_multipliers

    t0 = time.perf_counter()
    data = bench_multipliers(Study(Bench.default()))
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                                check=False).stdout.strip() or None
    except OSError:
        commit = None
    data["produced_by"] = {"script": "benchmarks/bench_iqc.py --data", "git_commit": commit,
                           "date": datetime.datetime.now(datetime.UTC).isoformat(
                               timespec="seconds"),
                           "seconds": round(time.perf_counter() - t0, 1)}
    Path(path).write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
    print(f"wrote {path} in {data['produced_by']['seconds']} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--poles", type=int, nargs="+", default=[0, 1, 2, 4, 8])
    ap.add_argument("--output", default=str(Path(__file__).with_name("results_iqc.md")))
    ap.add_argument("--data", help="write the bench's multiplier study to this JSON file")
    args = ap.parse_args()
    if args.data:
        write_data(args.data)
        return
    rows = []
    t_start = time.perf_counter()
    for name, sys, structure, (lo, hi) in _cases():
        for count in args.poles:
            poles = tuple(np.geomspace(lo, hi, count)) if count else ()
            mult = Multiplier("zames-falb", poles, structure)
            times, gain, verified, size = [], None, "failed", ""
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                try:
                    res = iqc_analysis(sys, mult, performance=True)
                    gain, verified = res.l2_gain, "yes" if res.verified else "no"
                except LMIInfeasibleError as exc:
                    verified = f"failed ({str(exc)[:40]}…)"
                times.append(time.perf_counter() - t0)
            nx = sys.n + mult.n_filter_states(sys.n_w)
            size = f"{nx + sys.n_w + sys.n_f}"
            rows.append((name, structure, count, nx, size, statistics.median(times),
                         min(times), max(times), gain, verified))
    total = time.perf_counter() - t_start
    load = os.getloadavg()
    lines = ["# IQC analysis time against the number of Zames–Falb basis poles", "",
             f"- date: {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')}",
             f"- machine: `nproc` = {os.cpu_count()}, {platform.machine()}, Python "
             f"{platform.python_version()}; load average at end {load[0]:.2f} / {load[1]:.2f}"
             f" / {load[2]:.2f}",
             f"- command: `python benchmarks/bench_iqc.py --repeats {args.repeats}`; total "
             f"{total:.0f} s",
             "- call: `iqc_analysis(sys, Multiplier('zames-falb', poles, structure), "
             "performance=True)` (Clarabel; solve + numpy re-check + frequency twin)", "",
             "| loop | structure | poles | states of the KYP LMI | LMI size | wall s (median) "
             "| min–max s | γ | verified |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
    for r in rows:
        g = "—" if r[8] is None else f"{r[8]:.4f}"
        lines.append(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]} | {r[5]:.2f} | "
                     f"{r[6]:.2f}–{r[7]:.2f} | {g} | {r[9]} |")
    text = "\n".join(lines) + "\n"
    print(text)
    Path(args.output).write_text(text)


if __name__ == "__main__":
    main()
