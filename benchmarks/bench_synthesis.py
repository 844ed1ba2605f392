"""Benchmark of the AW synthesis LMIs: nominal design (14) and robust design (22), Clarabel vs SCS.

Random stable loops of N = 10, 20, 40, 80 closed-loop states (plant + controller) are
designed with ``aw.core.synthesis.nominal_design`` and ``aw.core.synthesis.robust_design`` by both
solvers. For every run the table gives the wall time of the design call (median of up to
``--repeats`` runs when the first run took under 10 s — the small N —, otherwise one run), its
CPU time, whether the numpy certificate verified (``design.verified``; an
``LMIInfeasibleError`` / ``CertificateError`` counts as "failed" and its message is listed),
the strictness δ the certificate was obtained with (``aw.core.lmi`` escalates δ, 10δ, 100δ), the
H2 bound γ, its relative difference to the best (smallest) verified γ of the same loop and
design, the worst certificate check (``design.certificate.worst``) with its slack beyond the
verification margin, and the true ‖T_{zp,w1}‖₂ of the designed gain (``control.norm``).
A 30-state nominal and robust design with Clarabel is checked against the targets
(nominal < 2 s, robust < 4 s): PASS/MISS.

Loops (fixed seeds ``1000 N + k``, the first k that is accepted):

* plant, ``n_p = (N − 2) / 2`` states, m = 2 inputs, p = 2 outputs: a block diagonal of
  stable modes (real poles −10^U(−1, 1); complex pairs σ ± jω with σ = −10^U(−1, 1),
  ω = 10^U(−1, 1), so every pole has Re ≤ −0.1) under a random orthogonal similarity, random
  B and C; the inputs are then rescaled so that the DC gain is orthogonal (all singular
  values 1). Seeds with cond(DC gain) > 20 before the rescaling are skipped.
* controller, ``n_c = n_p + 2`` states: LQG with integral action — LQR (``control.lqr``) on
  the plant augmented with the integrals of the tracking error e = r − y, and a Kalman
  observer (``control.lqe``); ``ẋc = Ac xc + Bc e``, ``uc = Cc xc`` with xc = [x̂; ∫e].
  So N = n_p + n_c = 2 n_p + 2. ``aw.core.loop.assemble_loop`` checks that it stabilises the
  unsaturated loop (a seed it rejects is skipped).

Every design runs in a separate worker process with a hard time budget (``--budget``,
seconds): a run that exceeds it is killed and reported as a timeout. A (design, solver) pair
is skipped at the larger sizes once it timed out, or once a run took more than
``--skip-after`` seconds (default 120). No extrapolation from smaller N: the time depends on
the loop's conditioning (solver iterations, δ escalations, the balancing that
``LoopData.balanced`` finds) as much as on N. The whole script stops starting new runs after
``--deadline`` seconds.

Prints a markdown table and writes it to ``benchmarks/results_synthesis.md`` (not in
``--quick`` mode unless ``--output`` is given). Exit code 1 when a 30-state target is missed.

Usage: ``python benchmarks/bench_synthesis.py [--quick] [--sizes N ...] [--repeats R]
[--budget S] [--skip-after S] [--deadline S] [--h2-form F] [--output PATH]``
"""

from __future__ import annotations

import argparse
import datetime as dt
import hashlib
import math
import multiprocessing as mp
import os
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import control  # noqa: E402
import scipy.linalg  # noqa: E402

from aw.core import synthesis  # noqa: E402
from aw.core.lmi import DEFAULT_STRICTNESS, SolverOptions  # noqa: E402
from aw.core.loop import assemble_loop, mismatch_system  # noqa: E402
from aw.errors import LMIInfeasibleError, UnstablePlantError  # noqa: E402

SIZES = (10, 20, 40, 80)
QUICK_SIZES = (10, 20)
TARGET_N = 30
TARGETS = {"nominal": 2.0, "robust": 4.0}  # seconds, Clarabel, 30 states
SOLVERS = ("clarabel", "scs")
DESIGNS = {"nominal": synthesis.nominal_design, "robust": synthesis.robust_design}
EQUATION = {"nominal": "(14)", "robust": "(22)"}
REPEAT_MAX_SECONDS = 10.0
M = P = 2
DEFAULT_OUTPUT = Path(__file__).resolve().parent / "results_synthesis.md"
#: the modules a design runs through (hashed, so that a result names the code it timed)
DESIGN_MODULES = ("core/synthesis.py", "core/kyp.py", "core/lmi/problem.py",
                  "core/lmi/conditions.py", "core/lmi/certificate.py", "core/lmi/options.py",
                  "core/loop.py", "core/linalg.py", "errors.py")


# --------------------------------------------------------------------------- random loops

def random_plant(n: int, rng: np.random.Generator, max_cond: float = 20.0):
    """A stable plant with poles Re ≤ −0.1 and an orthogonal DC gain, or None (rejected)."""
    blocks = []
    k = 0
    while k < n:
        if n - k >= 2 and rng.random() < 0.5:
            sigma = -(10.0 ** rng.uniform(-1.0, 1.0))
            omega = 10.0 ** rng.uniform(-1.0, 1.0)
            blocks.append(np.array([[sigma, omega], [-omega, sigma]]))
            k += 2
        else:
            blocks.append(np.array([[-(10.0 ** rng.uniform(-1.0, 1.0))]]))
            k += 1
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    A = Q @ scipy.linalg.block_diag(*blocks) @ Q.T
    B = rng.standard_normal((n, M)) / np.sqrt(n)
    C = rng.standard_normal((P, n)) / np.sqrt(n)
    G0 = -C @ np.linalg.solve(A, B)
    _, S, Vt = np.linalg.svd(G0)
    if S[0] / S[-1] > max_cond:
        return None
    B = B @ Vt.T @ np.diag(1.0 / S) @ Vt  # DC gain becomes U Vᵀ: singular values all 1
    return A, B, C, np.zeros((P, M))


def lqg_integral_controller(A: np.ndarray, B: np.ndarray, C: np.ndarray):
    """LQR on [xp; ∫e] plus a Kalman observer: n_p + p states, input e = r − y, Dc = 0."""
    n = A.shape[0]
    Aa = np.block([[A, np.zeros((n, P))], [-C, np.zeros((P, P))]])
    Ba = np.vstack([B, np.zeros((P, M))])
    Qa = scipy.linalg.block_diag(C.T @ C + 1e-3 * np.eye(n), np.eye(P))
    K, _, _ = control.lqr(Aa, Ba, Qa, np.eye(M))
    Kx, Ki = K[:, :n], K[:, n:]
    Lk, _, _ = control.lqe(A, B, C, np.eye(M), 0.1 * np.eye(P))
    # the observer sees y = −e (r = 0 in the loop of eq. 9) and uc; AW adds L (up − uc)
    Ac = np.block([[A - B @ Kx - Lk @ C, -B @ Ki], [np.zeros((P, n)), np.zeros((P, P))]])
    Bc = np.vstack([-Lk, np.eye(P)])
    Cc = np.hstack([-Kx, -Ki])
    return Ac, Bc, Cc, np.zeros((M, P))


@dataclass
class LoopSpec:
    N: int
    seed: int
    plant: tuple
    controller: tuple
    rejected: int
    plant_abscissa: float
    loop_abscissa: float
    balancing: str
    cond_t: float

    @property
    def n_plant(self) -> int:
        return self.plant[0].shape[0]

    @property
    def n_controller(self) -> int:
        return self.controller[0].shape[0]


def make_loop(N: int, tries: int = 200) -> LoopSpec:
    """The first accepted seed 1000 N + k (see the module docstring)."""
    if N < 4 or N % 2:
        raise SystemExit(f"N = {N}: must be even and ≥ 4 (N = 2 n_p + 2)")
    rejected = 0
    for k in range(tries):
        seed = 1000 * N + k
        rng = np.random.default_rng(seed)
        plant = random_plant((N - 2) // 2, rng)
        if plant is None:
            rejected += 1
            continue
        try:
            controller = lqg_integral_controller(*plant[:3])
            loop = assemble_loop(plant, controller)
        except (UnstablePlantError, ValueError, np.linalg.LinAlgError, control.ControlArgument):
            rejected += 1
            continue
        bal = loop.balanced
        return LoopSpec(N, seed, plant, controller, rejected,
                        float(np.linalg.eigvals(loop.Ap).real.max()),
                        float(np.linalg.eigvals(loop.A).real.max()), bal.method, bal.condition_T)
    raise SystemExit(f"no acceptable loop for N = {N} in {tries} seeds")


# --------------------------------------------------------------------------- worker process

def _slack(check) -> float:
    return (-check.value - check.margin) if check.sense == "<0" else (check.value - check.margin)


def _run_design(task: dict) -> dict:
    """In the worker: one timed design call on a freshly assembled loop."""
    loop = assemble_loop(task["plant"], task["controller"])
    design_fn = DESIGNS[task["design"]]
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    try:
        d = design_fn(loop, options=SolverOptions(task["solver"]), **task.get("kwargs", {}))
    except LMIInfeasibleError as exc:
        return {"outcome": "failed", "wall": time.perf_counter() - t_wall,
                "cpu": time.process_time() - t_cpu, "error": f"{type(exc).__name__}: {exc}"}
    except Exception as exc:  # a benchmark records, it does not crash
        return {"outcome": "error", "wall": time.perf_counter() - t_wall,
                "cpu": time.process_time() - t_cpu, "error": f"{type(exc).__name__}: {exc}"}
    wall, cpu = time.perf_counter() - t_wall, time.process_time() - t_cpu
    worst = d.certificate.worst
    try:
        h2 = float(control.norm(mismatch_system(loop, d.L, d.Qc, d.Rc), p=2))
    except Exception:
        h2 = float("nan")
    return {"outcome": "verified" if d.verified else "unverified", "wall": wall, "cpu": cpu,
            "status": d.certificate.status, "strictness": d.certificate.strictness,
            "h2_bound": float(d.h2_bound), "h2_norm": h2,
            "gamma": None if d.gamma_certified is None else float(d.gamma_certified),
            "worst_name": worst.name, "worst_value": float(worst.value),
            "worst_margin": float(worst.margin), "worst_slack": float(_slack(worst))}


def _worker_main(conn, mem_limit_gb: float) -> None:
    if mem_limit_gb > 0:
        try:
            import resource
            lim = int(mem_limit_gb * 2**30)
            resource.setrlimit(resource.RLIMIT_AS, (lim, lim))
        except (ImportError, ValueError, OSError):
            pass
    # warm-up: imports and first-call overheads of both solver interfaces stay out of timings
    plant = (-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2)))
    ctrl = (np.zeros((2, 2)), np.eye(2), 0.5 * np.eye(2), np.zeros((2, 2)))
    for solver in SOLVERS:
        _run_design({"plant": plant, "controller": ctrl, "design": "nominal", "solver": solver})
    conn.send("ready")
    while True:
        task = conn.recv()
        if task is None:
            return
        conn.send(_run_design(task))


class Worker:
    """A child process running designs; killed (by its own pid) when a run exceeds budget.

    Forked where possible, so that a worker restarted after a kill runs the same ``aw`` code
    the benchmark imported at its start even if the files change meanwhile (the parent never
    solves, so no solver thread pool exists at the fork).
    """

    def __init__(self, mem_limit_gb: float) -> None:
        self.mem_limit_gb = mem_limit_gb
        self.proc = None
        self.conn = None

    def _start(self) -> None:
        ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, self.mem_limit_gb),
                                daemon=True)
        self.proc.start()
        child.close()
        if not self.conn.poll(300) or self.conn.recv() != "ready":
            raise SystemExit("benchmark worker did not start")

    def run(self, task: dict, timeout: float) -> dict:
        if self.proc is None or not self.proc.is_alive():
            self._start()
        self.conn.send(task)
        if self.conn.poll(timeout):
            try:
                return self.conn.recv()
            except EOFError:
                code = self.proc.exitcode
                self.stop()
                return {"outcome": "error", "wall": float("nan"), "cpu": float("nan"),
                        "error": f"worker process died (exit code {code}; out of memory?)"}
        self.kill()
        return {"outcome": "timeout", "wall": timeout, "cpu": float("nan")}

    def kill(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.join()
        self.proc = None

    def stop(self) -> None:
        if self.proc is not None and self.proc.is_alive():
            self.conn.send(None)
            self.proc.join(10)
        self.kill()


# --------------------------------------------------------------------------- benchmark

@dataclass
class Row:
    N: int
    n_plant: int
    n_controller: int
    design: str
    solver: str
    result: dict | None = None
    times: list[float] = field(default_factory=list)
    skipped: str = ""
    rel_diff: float | None = None
    note: int | None = None

    @property
    def wall(self) -> float | None:
        return statistics.median(self.times) if self.times else None


def benchmark_size(spec: LoopSpec, solvers: tuple[str, ...], worker: Worker, args,
                   history: dict, timed_out: dict, t_start: float) -> list[Row]:
    rows = []
    for design in DESIGNS:
        for solver in solvers:
            row = Row(spec.N, spec.n_plant, spec.n_controller, design, solver)
            rows.append(row)
            key = (design, solver)
            if key in timed_out:
                row.skipped = f"skipped: timed out at N = {timed_out[key]}"
                continue
            slow = [(n, t) for n, t in history.get(key, []) if t > args.skip_after]
            if slow:
                n1, t1 = slow[0]
                row.skipped = (f"skipped: took {t1:.0f} s at N = {n1} (> {args.skip_after:g} s)")
                continue
            task = {"plant": spec.plant, "controller": spec.controller, "design": design,
                    "solver": solver, "kwargs": args.design_kwargs}
            for i in range(args.repeats):
                remaining = args.deadline - (time.perf_counter() - t_start)
                if remaining < 5.0:
                    if i == 0:
                        row.skipped = f"skipped: script deadline {args.deadline:.0f} s reached"
                    break
                timeout = min(args.budget, remaining)
                print(f"  N = {spec.N:3d} {design:8s} {solver:8s} run {i + 1} "
                      f"(budget {timeout:.0f} s) ...", end="", flush=True)
                res = worker.run(task, timeout)
                print(f" {res['outcome']} {res['wall']:.2f} s", flush=True)
                if res["outcome"] == "timeout":
                    row.result = res
                    row.times = []
                    timed_out[key] = spec.N
                    break
                row.result = res
                row.times.append(res["wall"])
                if res["wall"] >= REPEAT_MAX_SECONDS or res["outcome"] == "error":
                    break
            if row.times:
                history.setdefault(key, []).append((spec.N, row.wall))
    # accuracy: relative difference to the best (smallest) verified bound, per design
    for design in DESIGNS:
        ok = [r for r in rows if r.design == design and r.result
              and r.result["outcome"] == "verified"]
        if ok:
            best = min(r.result["h2_bound"] for r in ok)
            for r in ok:
                r.rel_diff = (r.result["h2_bound"] - best) / best
    return rows


def _fmt(x: float | None, spec: str = ".4g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return format(x, spec)


def table(rows: list[Row], notes: list[str]) -> str:
    head = ("| N (n_p + n_c) | design | solver | runs | wall s (median) | CPU s | result "
            "| δ | H2 bound γ | rel. diff to best | worst check: value (slack beyond margin) "
            "| ‖T‖₂ of L | certified ‖Δ̃‖∞ bound 1/√γ_Δ |")
    lines = [head, "|---:|---|---|---:|---:|---:|---|---:|---:|---:|---|---:|---:|"]
    for r in rows:
        size = f"{r.N} ({r.n_plant} + {r.n_controller})"
        name = f"{r.design} {EQUATION[r.design]}"
        if r.skipped:
            lines.append(f"| {size} | {name} | {r.solver} | 0 | — | — | {r.skipped} "
                         "| — | — | — | — | — | — |")
            continue
        res = r.result
        runs = len(r.times)
        if runs > 1:
            wall = f"{r.wall:.3f} ({min(r.times):.3f}–{max(r.times):.3f})"
        else:
            wall = _fmt(r.wall, ".3f")
        cpu = _fmt(res.get("cpu"), ".2f")
        outcome = res["outcome"]
        if outcome == "timeout":
            lines.append(f"| {size} | {name} | {r.solver} | 1 | > {res['wall']:.0f} | — | "
                         f"timeout (killed after {res['wall']:.0f} s) | — | — | — | — | — | — |")
            continue
        if outcome in ("failed", "error"):
            notes.append(f"N = {r.N}, {name}, {r.solver}: {res['error']}")
            r.note = len(notes)
            lines.append(f"| {size} | {name} | {r.solver} | {runs} | {wall} | {cpu} | "
                         f"**{outcome}** [{r.note}] | — | — | — | — | — | — |")
            continue
        verdict = f"{'verified' if outcome == 'verified' else '**unverified**'} ({res['status']})"
        base = DEFAULT_STRICTNESS.get(r.solver, 1e-6)
        if res["strictness"] > 1.5 * base:
            notes.append(f"N = {r.N}, {name}, {r.solver}: certificate obtained only at δ = "
                         f"{res['strictness']:.0e} (the re-check failed at the smaller δ, "
                         f"from {base:.0e}); the time includes the failed attempts")
            r.note = len(notes)
            verdict += f" [{r.note}]"
        worst = (f"{res['worst_name']}: {res['worst_value']:.3g} "
                 f"({res['worst_slack']:.2g})")
        rel = "best" if r.rel_diff == 0 else _fmt(r.rel_diff, ".2e")
        lines.append(f"| {size} | {name} | {r.solver} | {runs} | {wall} | {cpu} | {verdict} | "
                     f"{res['strictness']:.0e} | {res['h2_bound']:.6g} | {rel} | {worst} | "
                     f"{_fmt(res['h2_norm'], '.6g')} | {_fmt(res.get('gamma'), '.4g')} |")
    return "\n".join(lines)


def loop_table(specs: list[LoopSpec]) -> str:
    lines = ["| N | n_p | n_c | seed | seeds rejected | max Re λ(Ap) | max Re λ(A) "
             "| balancing | cond T |", "|---:|---:|---:|---:|---:|---:|---:|---|---:|"]
    for s in specs:
        lines.append(f"| {s.N} | {s.n_plant} | {s.n_controller} | {s.seed} | {s.rejected} | "
                     f"{s.plant_abscissa:.3f} | {s.loop_abscissa:.3f} | {s.balancing} | "
                     f"{s.cond_t:.3g} |")
    return "\n".join(lines)


def _versions() -> str:
    from importlib.metadata import PackageNotFoundError, version
    out = []
    for pkg in ("cvxpy", "clarabel", "scs", "numpy", "scipy", "control"):
        try:
            out.append(f"{pkg} {version(pkg)}")
        except PackageNotFoundError:
            out.append(f"{pkg} (not installed)")
    return ", ".join(out)


def _code_state() -> tuple[str, str]:
    """(git HEAD and the modified design modules, a hash of them): what was benchmarked."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for name in DESIGN_MODULES:
        f = root / "aw" / name
        digest.update(name.encode() + b"\0" + (f.read_bytes() if f.exists() else b""))
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, check=True,
                              capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--",
                                *(f"aw/{n}" for n in DESIGN_MODULES)], cwd=root, check=True,
                               capture_output=True, text=True).stdout.split("\n")
        dirty = [line[3:] for line in dirty if line.strip()]
    except (OSError, subprocess.CalledProcessError):
        head, dirty = "unknown", []
    where = f"git {head}" + (f", uncommitted changes in {', '.join(dirty)}" if dirty
                             else f", {', '.join(f'aw/{n}' for n in DESIGN_MODULES)} clean")
    return where, digest.hexdigest()[:12]


def _load() -> str:
    try:
        return " / ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="N = 10, 20 only, no 30-state target check, no results file")
    parser.add_argument("--sizes", type=int, nargs="+", default=None,
                        help=f"closed-loop state counts (default {' '.join(map(str, SIZES))})")
    parser.add_argument("--solvers", nargs="+", default=list(SOLVERS), choices=SOLVERS)
    parser.add_argument("--repeats", type=int, default=3,
                        help=f"runs per design when its first run takes "
                        f"< {REPEAT_MAX_SECONDS:g} s (median reported)")
    parser.add_argument("--budget", type=float, default=150.0,
                        help="seconds per design run; a longer run is killed (default 150)")
    parser.add_argument("--skip-after", type=float, default=120.0,
                        help="skip larger sizes of a (design, solver) after a run this slow")
    parser.add_argument("--deadline", type=float, default=840.0,
                        help="no new run starts after this many seconds (default 840)")
    parser.add_argument("--mem-limit-gb", type=float, default=12.0,
                        help="address-space limit of the worker process (0: none)")
    parser.add_argument("--h2-form", default=None,
                        help="pass h2_form=... to the designs (default: the designs' default)")
    parser.add_argument("--output", type=Path, default=None,
                        help=f"markdown file to write (default {DEFAULT_OUTPUT.name}; "
                        "none with --quick)")
    args = parser.parse_args(argv)
    args.design_kwargs = {} if args.h2_form is None else {"h2_form": args.h2_form}
    sizes = tuple(args.sizes) if args.sizes else (QUICK_SIZES if args.quick else SIZES)
    solvers = tuple(args.solvers)
    output = args.output if args.output is not None else (None if args.quick else DEFAULT_OUTPUT)
    run_target = not args.quick and "clarabel" in solvers

    t_start = time.perf_counter()
    started = dt.datetime.now().astimezone()
    load_start = _load()
    code_where, code_hash = _code_state()
    specs = {N: make_loop(N) for N in sorted(set(sizes) | ({TARGET_N} if run_target else set()))}
    print(f"loops built in {time.perf_counter() - t_start:.1f} s; load average {load_start}",
          flush=True)

    worker = Worker(args.mem_limit_gb)
    history: dict = {}
    timed_out: dict = {}
    rows: list[Row] = []
    target_rows: list[Row] = []
    try:
        if run_target:  # first, so that the deadline never cuts it
            print(f"target check: N = {TARGET_N}, Clarabel", flush=True)
            target_rows = benchmark_size(specs[TARGET_N], ("clarabel",), worker, args, {}, {},
                                         t_start)
        for N in sorted(sizes):
            print(f"N = {N}", flush=True)
            rows += benchmark_size(specs[N], solvers, worker, args, history, timed_out,
                                   t_start)
    finally:
        worker.stop()
    elapsed = time.perf_counter() - t_start
    load_end = _load()
    _, code_hash_end = _code_state()

    notes: list[str] = []
    main_table = table(rows, notes)
    target_lines = []
    missed = False
    if target_rows:
        target_table = table(target_rows, notes)
        for r in target_rows:
            limit = TARGETS[r.design]
            ok = (r.result is not None and r.result["outcome"] == "verified"
                  and r.wall is not None and r.wall < limit)
            missed |= not ok
            shown = "—" if r.wall is None else f"{r.wall:.2f} s"
            why = "" if r.result is None or r.result["outcome"] == "verified" else \
                f", {r.result['outcome']}"
            target_lines.append(f"{'PASS' if ok else 'MISS'}: {TARGET_N}-state {r.design} "
                                f"design {EQUATION[r.design]}, Clarabel: {shown}{why} "
                                f"(target < {limit:g} s)")
    nproc = os.cpu_count()
    header = [
        "# Synthesis benchmark: nominal (14) and robust (22) AW designs, Clarabel vs SCS",
        "",
        f"- date: {started.isoformat(timespec='seconds')}",
        f"- machine: `nproc` = {nproc}, {platform.machine()}, Python "
        f"{platform.python_version()}",
        f"- versions: {_versions()}",
        f"- load average (1/5/15 min) at start: {load_start}; at end: {load_end} "
        "(other jobs were sharing the machine when this is above nproc)",
        "- command: `" + " ".join(["python benchmarks/bench_synthesis.py",
                                   *(sys.argv[1:] if argv is None else argv)]) + "`",
        f"- code: {code_where}; sha256 of those {code_hash}"
        + ("" if code_hash_end == code_hash else
           f" at start; {code_hash_end} on disk at the end (the runs used the code imported "
           "at the start)"),
        f"- design call: `nominal_design(loop, options=SolverOptions(...))` / "
        f"`robust_design(loop, options=SolverOptions(...))`"
        f"{''.join(f', {k}={v!r}' for k, v in args.design_kwargs.items())}",
        f"- per-run budget {args.budget:g} s, skip larger N after a run > {args.skip_after:g} s, "
        f"deadline {args.deadline:g} s; total time "
        f"{elapsed:.0f} s",
        "",
        "Wall time: the design call only (`nominal_design` / `robust_design` on a freshly",
        "assembled loop; includes balancing, cvxpy compilation, the solve, the numpy re-check",
        "and any δ escalation), median (min–max) over the runs when more than one; CPU s is the",
        "worker's process time of the last run (Clarabel may use 2 threads). δ is the",
        "strictness the certificate was obtained with (1e-6 Clarabel / 1e-4 SCS, ×10 per",
        "escalation). rel. diff = (γ − γ_best) / γ_best against the smallest verified γ for the",
        "same loop and design. The worst check is `design.certificate.worst`: its eigenvalue",
        "(or scalar) and the slack beyond the verification margin (positive = passed).",
        "‖T‖₂ of L is `control.norm` of T_{zp,w1} for the designed gain (γ ≥ ‖T‖₂).",
        "",
    ]
    body = ["## Loops", "", loop_table(list(specs.values())), "",
            "Plant: n_p = (N − 2)/2 states, random stable modes (Re λ ≤ −0.1) under a random",
            "orthogonal similarity, inputs rescaled to an orthogonal DC gain. Controller: LQG",
            "with integral action, n_c = n_p + 2 states (Kalman observer + 2 integrators).", "",
            "## Results", "", main_table, ""]
    if target_rows:
        body += [f"## {TARGET_N}-state target (Clarabel)", "", target_table, "",
                 *[f"- {line}" for line in target_lines], ""]
    if notes:
        body += ["## Notes", "", *[f"{i}. {n}" for i, n in enumerate(notes, 1)], ""]
    text = "\n".join(header + body)
    print()
    print(text)
    if output is not None:
        output.write_text(text)
        print(f"written to {output}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
