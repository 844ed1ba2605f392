"""The static-gain designs against a plain cvxpy/Clarabel statement of (14), side by side in
one run, on the random loops of ``bench_synthesis.py`` (N = 20, 40, 60, 80 states).

For each N, each in its own process, one after the other (two cores, one BLAS thread):

* **plain (14)**: the paper's LMIs (14) as printed — variables X, Y (the paper's K), Z, L and
  γ on the loop in its given coordinates, each LMI imposed ``⪯ −εI`` (ε = 1e-6, the package's
  strictness) — stated directly in cvxpy and solved once by Clarabel (default settings); the
  wall time of compile and solve, and γ (or the solver's failure); and the same with the H2
  part in the controllability-Gramian form (variables X, W, L, γ²; one cone instead of three);
* **``python -m aw design``**: the whole command on the loop's SYSTEM.json (interpreter start,
  imports, validation, balancing, the design, its analysis, DESIGN.json written), wall time
  and the H2 bound it writes; ``--robust`` likewise;
* **design calls**: ``nominal_design`` and ``robust_design`` in process, by the frequency
  route (the default) and, up to ``--sdp-up-to`` states, by the SDP route.

A plain solve that exceeds ``--budget`` seconds is stopped and reported as such. Prints a
Markdown table and writes it to ``benchmarks/results_design_scaling.md`` (``--output``).

Usage: ``python benchmarks/bench_design_scaling.py [--sizes 20 40 60 80] [--budget 1800]
[--sdp-up-to 80] [--output PATH]``
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(ROOT))

from bench_synthesis import make_loop  # noqa: E402

DEFAULT_OUTPUT = Path(__file__).resolve().parent / "results_design_scaling.md"
STRICTNESS = 1e-6
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
       "MKL_NUM_THREADS": "1"}


def plain_statement(N: int, form: str) -> dict:
    """(14) as printed (``form="paper"``), or with its H2 part in the controllability-Gramian
    form (``"gramian"``, one cone instead of three), in cvxpy, solved once by Clarabel: wall
    time and γ, or the solver's failure."""
    import cvxpy as cp

    from aw.core.loop import assemble_loop

    spec = make_loop(N)
    loop = assemble_loop(spec.plant, spec.controller)
    t0 = time.perf_counter()
    n, nc, m = loop.n, loop.n_controller, loop.m
    X = cp.Variable((n, n), symmetric=True)
    L = cp.Variable((nc, m))
    lp = loop.lure(L)
    K, A, B, C, Cz = lp.sector, lp.A, lp.B2, lp.C2, lp.Cz
    e = STRICTNESS
    circle = cp.bmat([[X @ A.T + A @ X, B + X @ C.T @ K], [(B + X @ C.T @ K).T, -2 * np.eye(m)]])
    cons = [circle << -e * np.eye(n + m)]
    if form == "paper":
        Y = cp.Variable((n, n), symmetric=True)
        Z = cp.Variable((m, m), symmetric=True)
        g = cp.Variable()
        cons += [cp.bmat([[A @ Y + Y @ A.T, Y @ Cz.T], [Cz @ Y, -g * np.eye(Cz.shape[0])]])
                 << -e * np.eye(n + Cz.shape[0]),
                 cp.bmat([[Y, -B], [-B.T, Z]]) >> e * np.eye(n + m),
                 cp.trace(Z) <= g - e]
        objective = g
    else:
        W = cp.Variable((n, n), symmetric=True)
        g = cp.Variable()
        cons += [cp.bmat([[A @ W + W @ A.T, B], [B.T, -np.eye(m)]]) << -e * np.eye(n + m),
                 cp.trace(Cz @ W @ Cz.T) <= g]
        objective = g
    prob = cp.Problem(cp.Minimize(objective), cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        return {"seconds": time.perf_counter() - t0, "failed": str(exc).splitlines()[0]}
    value = float(g.value) if form == "paper" else float(np.sqrt(g.value))
    return {"seconds": time.perf_counter() - t0, "gamma": value, "status": prob.status}


def in_process(N: int, sdp_up_to: int) -> dict:
    """The design calls, each route, in this process: wall time and figures."""
    from aw.core.loop import assemble_loop
    from aw.core.synthesis import nominal_design, robust_design

    spec = make_loop(N)
    loop = assemble_loop(spec.plant, spec.controller)
    nominal_design(loop)  # first call: imports and caches warm
    out = {}
    routes = ("frequency", "sdp") if N <= sdp_up_to else ("frequency",)
    for route in routes:
        for name, fn in (("nominal", nominal_design), ("robust", robust_design)):
            t0 = time.perf_counter()
            d = fn(loop, solve_by=route)
            out[f"{name}_{route}"] = {"seconds": time.perf_counter() - t0,
                                      "h2": d.h2_bound, "gamma": d.gamma_certified,
                                      "verified": d.verified, "by": d.certificate.solver}
    return out


def command(N: int, robust: bool, workdir: Path) -> dict:
    """``python -m aw design`` on the loop's SYSTEM.json: wall time and the bound written."""
    from aw.io.files import system_dict

    spec = make_loop(N)
    system = workdir / f"system_{N}.json"
    import control

    plant = control.ss(*spec.plant)
    controller = control.ss(*spec.controller)
    system.write_text(json.dumps(system_dict(plant, controller, -np.ones(2), np.ones(2))))
    out = workdir / f"design_{N}_{int(robust)}.json"
    cmd = [sys.executable, "-m", "aw", "design", str(system), "--out", str(out)]
    if robust:
        cmd.append("--robust")
    t0 = time.perf_counter()
    run = subprocess.run(cmd, cwd=ROOT, env=ENV, capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - t0
    if run.returncode:
        return {"seconds": seconds, "error": run.stderr.strip().splitlines()[-1:]}
    rec = json.loads(out.read_text())
    return {"seconds": seconds, "h2": rec.get("h2_bound"),
            "gamma": rec.get("gamma_certified_by_design"), "by": rec["certificate"]["solver"]}


def child(kind: str, N: int, extra: int) -> None:
    """Run one measurement and print its JSON (the parent's subprocess)."""
    if kind in ("paper", "gramian"):
        print(json.dumps(plain_statement(N, kind)))
    else:
        print(json.dumps(in_process(N, extra)))


def measure(kind: str, N: int, extra: int, budget: float) -> dict:
    cmd = [sys.executable, __file__, "--child", kind, str(N), str(extra)]
    t0 = time.perf_counter()
    try:
        run = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=budget,
                             check=False)
    except subprocess.TimeoutExpired:
        return {"timeout": budget, "seconds": time.perf_counter() - t0}
    if run.returncode:
        return {"error": run.stderr.strip().splitlines()[-1:]}
    return json.loads(run.stdout.strip().splitlines()[-1])


def _s(x: dict | None, key: str = "seconds") -> str:
    if x is None:
        return "—"
    if "timeout" in x:
        return f"> {x['timeout']:.0f} s (stopped)"
    if "error" in x:
        return "error"
    if "failed" in x:
        return f"solver failed after {x['seconds']:.1f} s"
    return f"{x[key]:.2f} s"


def _g(x: dict, key: str) -> str:
    return f"{x[key]:.6g}" if isinstance(x.get(key), float) else "—"


def _ratio(plain: dict, command: dict) -> str:
    if "gamma" in plain and "h2" in command:
        r = plain["seconds"] / command["seconds"]
        return f"{r:.1f}×" if r < 10 else f"{r:.0f}×"
    if "timeout" in plain:
        return f"> {plain['timeout'] / command['seconds']:.0f}×"
    return "—"


def table(rows: list[dict]) -> str:
    head = ("| N | plain (14) as printed: time, γ | plain (14), Gramian H2 form: time, γ | "
            "`python -m aw design`: time, bound | ratio to the plain statements | "
            "`--robust`: time | `nominal_design`: frequency route / SDP | "
            "`robust_design`: frequency route / SDP |\n"
            "| ---: | --- | --- | --- | --- | ---: | --- | --- |\n")
    lines = []
    for r in rows:
        p, pg, c, cr, d = (r["plain"], r["plain_gramian"], r["command"], r["command_robust"],
                           r["calls"])
        nf, ns = d.get("nominal_frequency"), d.get("nominal_sdp")
        rf, rs = d.get("robust_frequency"), d.get("robust_sdp")

        def call(f: dict, s: dict | None, gamma: bool) -> str:
            def one(x: dict) -> str:
                g = f", γ {x['gamma']:.5g}" if gamma else ""
                return f"{x['seconds']:.2f} s ({x['h2']:.6g}{g})"
            return one(f) + (" / " + one(s) if s else "")

        lines.append(
            f"| {r['N']} | {_s(p)}, {_g(p, 'gamma')} | {_s(pg)}, {_g(pg, 'gamma')} | "
            f"{_s(c)}, {_g(c, 'h2')} | {_ratio(p, c)} / {_ratio(pg, c)} | {_s(cr)} | "
            f"{call(nf, ns, False)} | {call(rf, rs, True)} |")
    return head + "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--child":
        child(argv[1], int(argv[2]), int(argv[3]))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 40, 60, 80])
    ap.add_argument("--budget", type=float, default=1800.0)
    ap.add_argument("--sdp-up-to", type=int, default=80)
    ap.add_argument("--output", type=Path, default=DEFAULT_OUTPUT)
    args = ap.parse_args(argv)
    rows = []
    started = dt.datetime.now(dt.UTC)
    with tempfile.TemporaryDirectory() as tmp:
        for N in args.sizes:
            row = {"N": N}
            row["command"] = command(N, False, Path(tmp))
            row["command_robust"] = command(N, True, Path(tmp))
            row["calls"] = measure("calls", N, args.sdp_up_to, args.budget)
            row["plain"] = measure("paper", N, 0, args.budget)
            row["plain_gramian"] = measure("gramian", N, 0, args.budget)
            rows.append(row)
            print(json.dumps(row), flush=True)
    text = (f"Run {started:%Y-%m-%d %H:%M} UTC on {os.cpu_count()} cores "
            f"({platform.processor() or platform.machine()}), one BLAS thread, "
            "`python benchmarks/bench_design_scaling.py`.\n\n" + table(rows))
    print(text)
    args.output.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
