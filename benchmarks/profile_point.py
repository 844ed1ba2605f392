"""Where the time of one study point goes: every SDP (its problem, size, outcome, compile and
solver time), every simulation, and the rest.

It wraps, for the duration of one run and without changing any result, the calls that cost:
``aw.core.lmi.problem._run_solver`` (the canonicalisation cvxpy does before the solver, and
the solver's own time from ``solver_stats``), ``aw.core.lmi.problem.LMIProblem._solve_once``
(which problem each solve belongs to), ``aw.sim.api.simulate_system`` and the designs' solve
(``aw.core.kyp.solve_design``: how each design of (14) and (22) was solved, by the
frequency route with its cutting planes, ``aw.core.kyp``, or by the SDP). Usage::

    python benchmarks/profile_point.py [--index I] [--seed S] [--default-study]

``--default-study`` profiles ``Study(Bench.default()).table1()`` (chapter 5, the regression
test) instead of the sweep point ``study_point(I, S)``. Prints markdown tables and writes them
to ``benchmarks/results_profile.md`` (or ``results_profile_default.md``). One BLAS thread.
Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import aw.core.kyp as kyp_module  # noqa: E402
import aw.core.lmi.problem as lmi_problem  # noqa: E402
import aw.core.synthesis as synthesis  # noqa: E402
import aw.sim.api as sim_api  # noqa: E402

HERE = Path(__file__).resolve().parent


class Recorder:
    """The wrapped calls' records; ``install`` and ``remove`` patch and restore them."""

    def __init__(self) -> None:
        self.solves: list[dict] = []
        self.sims: list[float] = []
        self.designs: list[dict] = []
        self.cuts: list[dict] = []
        self._problem: list[str] = []
        self._orig = {}

    def install(self) -> None:
        self._orig = {"solve": lmi_problem._run_solver,
                      "once": lmi_problem.LMIProblem._solve_once,
                      "sim": sim_api.simulate_system,
                      "design": synthesis.solve_design,
                      "kyp": kyp_module.frequency_cutting_plane}
        rec = self

        def solve(prob, *args, **kwargs):  # aw.core.lmi.problem._run_solver: every SDP
            t0 = time.perf_counter()
            status = "error"
            try:
                out = rec._orig["solve"](prob, *args, **kwargs)
                status = str(prob.status)
                return out
            finally:
                wall = time.perf_counter() - t0
                stats = prob.solver_stats
                solver = float(stats.solve_time) if stats and stats.solve_time else None
                size = sum(int(c.size) for c in prob.constraints)
                rec.solves.append({"problem": rec._problem[-1] if rec._problem else "(other)",
                                   "status": status, "wall": wall, "solver": solver,
                                   "size": size,
                                   "iters": getattr(stats, "num_iters", None) if stats else None})

        def once(self_, *args, **kwargs):
            rec._problem.append(self_.name.split(", γ =")[0])
            try:
                return rec._orig["once"](self_, *args, **kwargs)
            finally:
                rec._problem.pop()

        def sim(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return rec._orig["sim"](*args, **kwargs)
            finally:
                rec.sims.append(time.perf_counter() - t0)

        def design(loop, prob, *args, **kwargs):
            t0 = time.perf_counter()
            n_sdp = len(rec.solves)
            sol = rec._orig["design"](loop, prob, *args, **kwargs)
            rec.designs.append({"problem": prob.name, "wall": time.perf_counter() - t0,
                                "by": sol.certificate.solver,
                                "sdp": sum(s["wall"] for s in rec.solves[n_sdp:])})
            return sol

        def kyp(*args, **kwargs):
            t0 = time.perf_counter()
            out = rec._orig["kyp"](*args, **kwargs)
            rec.cuts.append({"wall": time.perf_counter() - t0,
                             "rounds": None if out is None else out.rounds})
            return out

        lmi_problem._run_solver = solve
        lmi_problem.LMIProblem._solve_once = once
        sim_api.simulate_system = sim
        synthesis.solve_design = design
        kyp_module.frequency_cutting_plane = kyp

    def remove(self) -> None:
        lmi_problem._run_solver = self._orig["solve"]
        lmi_problem.LMIProblem._solve_once = self._orig["once"]
        sim_api.simulate_system = self._orig["sim"]
        synthesis.solve_design = self._orig["design"]
        kyp_module.frequency_cutting_plane = self._orig["kyp"]


def run(default_study: bool, index: int, seed: int) -> tuple[float, Recorder, str]:
    rec = Recorder()
    rec.install()
    try:
        t0 = time.perf_counter()
        if default_study:
            from aw.bench import Bench
            from aw.study import Study

            Study(Bench.default()).table1()
            what = "Study(Bench.default()).table1()"
        else:
            from aw.study.sweep.point import study_point

            row = study_point(index, seed)
            what = f"study_point({index}, {seed}) (ok: {row['ok']})"
        total = time.perf_counter() - t0
    finally:
        rec.remove()
    return total, rec, what


def tables(total: float, rec: Recorder, what: str) -> str:
    solve_wall = sum(s["wall"] for s in rec.solves)
    solver = sum(s["solver"] or 0.0 for s in rec.solves)
    failed = [s for s in rec.solves if s["status"] in ("error", "None")]
    sims = sum(rec.sims)
    kyp = [d for d in rec.designs if d["by"] == "kyp"]
    route = sum(d["wall"] for d in kyp)
    cutting = sum(c["wall"] for c in rec.cuts)
    rounds = sum(c["rounds"] or 0 for c in rec.cuts)
    rest = total - solve_wall - sims - route
    lines = [f"{what}: {total:.1f} s in all.", "",
             "| part | count | time | share |", "| --- | ---: | ---: | ---: |",
             f"| SDP solves (cvxpy compile + solver) | {len(rec.solves)} | {solve_wall:.1f} s | "
             f"{solve_wall / total:.0%} |",
             f"| of which inside the solver | | {solver:.1f} s | {solver / total:.0%} |",
             f"| of which solves the solver failed | {len(failed)} | "
             f"{sum(s['wall'] for s in failed):.1f} s | "
             f"{sum(s['wall'] for s in failed) / total:.0%} |",
             f"| simulations | {len(rec.sims)} | {sims:.1f} s | {sims / total:.0%} |",
             f"| designs (14)/(22) by the frequency route (cutting planes, constructions, "
             f"re-check) | {len(kyp)} | {route:.1f} s | {route / total:.0%} |",
             f"| of which in the cutting planes ({rounds} small SDPs) | | {cutting:.1f} s | "
             f"{cutting / total:.0%} |",
             f"| the rest (frequency twins, Riccati certificates, balancing, trim, H∞ "
             f"synthesis, …) | | {rest:.1f} s | {rest / total:.0%} |", "",
             "| problem | solves | failed | constraint entries (max) | wall | solver |",
             "| --- | ---: | ---: | ---: | ---: | ---: |"]
    groups: dict[str, list[dict]] = collections.defaultdict(list)
    for s in rec.solves:
        groups[s["problem"]].append(s)
    for name, ss in sorted(groups.items(), key=lambda kv: -sum(s["wall"] for s in kv[1])):
        bad = sum(s["status"] in ("error", "None") for s in ss)
        lines.append(f"| {name} | {len(ss)} | {bad} | {max(s['size'] for s in ss)} | "
                     f"{sum(s['wall'] for s in ss):.2f} s | "
                     f"{sum(s['solver'] or 0.0 for s in ss):.2f} s |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--index", type=int, default=0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--default-study", action="store_true")
    args = parser.parse_args()
    total, rec, what = run(args.default_study, args.index, args.seed)
    text = tables(total, rec, what)
    print(text)
    out = HERE / ("results_profile_default.md" if args.default_study else "results_profile.md")
    out.write_text(f"Run {time.strftime('%Y-%m-%d %H:%M')} on {os.cpu_count()} cores "
                   f"(`python benchmarks/profile_point.py"
                   f"{' --default-study' if args.default_study else ''}`).\n\n{text}\n")


if __name__ == "__main__":
    main()
