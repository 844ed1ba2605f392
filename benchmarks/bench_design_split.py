"""Where a command-line design spends its time: the solve of (14) against the analysis that
follows it (``aw.cli.design_record``), on the 62-state loop of ``bench_synthesis.py``.

Usage: ``python benchmarks/bench_design_split.py [--states 62] [--solver clarabel]``. Prints
one Markdown row: states, solver, the design's solve time, the analysis time, and the
figures. Run it against another checkout (``PYTHONPATH=that/checkout``) for a before/after
comparison; the README's table gives both.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from bench_synthesis import make_loop  # noqa: E402

from aw.core.lmi import SolverOptions  # noqa: E402
from aw.core.loop import assemble_loop  # noqa: E402
from aw.core.synthesis import nominal_design  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=62)
    ap.add_argument("--solver", default="clarabel")
    args = ap.parse_args(argv)
    spec = make_loop(args.states)
    loop = assemble_loop(spec.plant, spec.controller)
    options = SolverOptions(args.solver)
    t0 = time.perf_counter()
    design = nominal_design(loop, options=options)
    t1 = time.perf_counter()
    from aw.cli import design_record

    record = design_record(loop, design, options)
    t2 = time.perf_counter()
    print(json.dumps({"states": args.states, "solver": args.solver,
                      "solve_s": round(t1 - t0, 2), "analysis_s": round(t2 - t1, 2),
                      "h2_bound": record["h2_bound"], "h2_norm": record["h2_norm"],
                      "sector_margin": record["sector_margin"],
                      "gamma_margin": record["gamma_margin"],
                      "verified": record["verified"]}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
