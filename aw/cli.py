"""Command line: ``python -m aw design|margin|simulate …``.

Exit codes: 0 success; 1 the LMIs are infeasible (or their certificate does not verify);
2 bad input (malformed JSON, wrong shapes, unstable plant, non-finite numbers, bad options).
Errors are one line on stderr, never a traceback.

``margin --actuator ACT.json`` adds the known-actuator verdict (Fig. 4) and ``margin --weight
WEIGHT.json`` the largest certified k of ``Δ_act = I + δ W``, ‖δ‖∞ < k; ``design --robust
--weight WEIGHT.json`` designs against that class. Both files are
``{"channels": [{"num": [...], "den": [...]}, ...]}`` (``aw.channels``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

import numpy as np

from aw.analysis import allowable_uncertainty, analyse, known_actuator
from aw.channels import Channels, read_channels
from aw.errors import AWInputError, LMIInfeasibleError
from aw.io import read_design_gain, read_system, write_json
from aw.lmi import SOLVERS, SolverOptions
from aw.loop import AWLoop
from aw.synthesis import Design, nominal_design, robust_design

EXIT_INFEASIBLE = 1
EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"aw: error: {message}\n")


def _numbers(text: str | None, what: str, count: int) -> np.ndarray | None:
    if text is None:
        return None
    try:
        vals = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise AWInputError(f"{what} must be comma-separated numbers, got '{text}'") from None
    if vals.size == 1:
        vals = np.full(count, vals[0])
    if vals.size != count:
        raise AWInputError(f"{what} needs {count} comma-separated values (or one for all), "
                           f"got {vals.size}")
    if not np.all(np.isfinite(vals)):
        raise AWInputError(f"{what} has a non-finite value")
    return vals


def design_record(loop: AWLoop, design: Design, options: SolverOptions) -> dict:
    """DESIGN.json: the gain, its H2 bound, its Table-I margin and every certificate."""
    analysis = analyse(loop, design.L, design.Qc, design.Rc, options=options)
    verified = bool(design.verified and analysis.sector_margin.verified
                    and (analysis.gamma_margin.verified or analysis.gamma_margin.value == 0.0))
    return {
        "L": design.L.tolist(),
        "h2_bound": design.h2_bound,
        "gamma_margin": analysis.gamma_margin.value,
        "verified": verified,
        "method": design.method,
        "gamma_certified_by_design": design.gamma_certified,
        "alpha": list(design.alpha) if design.alpha else None,
        "Qc_diag": np.diag(design.Qc).tolist(),
        "Rc_diag": np.diag(design.Rc).tolist(),
        "sector_margin": analysis.sector_margin.value,
        "circle_certified": analysis.circle_certified,
        "h2_norm": analysis.h2_norm,
        "solver": options.solver,
        "certificate": design.certificate.as_dict(),
        "analysis": analysis.as_dict()["certificates"],
    }


def _cmd_design(args: argparse.Namespace) -> int:
    if args.weight is not None and not args.robust:
        raise AWInputError("--weight needs --robust (the weighted class Δ_act = I + δ W is a "
                           "robust design, eq. 22)")
    loop = read_system(args.system)
    Qc = _numbers(args.qc, "--qc", loop.n_controller)
    Rc = _numbers(args.rc, "--rc", loop.m)
    if args.alpha is not None and not args.robust:
        raise AWInputError("--alpha needs --robust")
    weight: Channels | None = None
    if args.weight is not None:
        weight = read_channels(args.weight, "weight", m=loop.m)
    options = SolverOptions(args.solver)
    if args.robust:
        alpha = _numbers(args.alpha, "--alpha", 2) if args.alpha else np.array([1.0, 1.0])
        design = robust_design(loop, Qc, Rc, alpha=(alpha[0], alpha[1]), options=options,
                               weight=None if weight is None else weight.statespace())
    else:
        design = nominal_design(loop, Qc, Rc, options=options)
    record = design_record(loop, design, options)
    summary = ["h2_bound", "gamma_margin", "verified"]
    if weight is not None:
        # k: the certified bound on ‖δ‖∞ of Δ_act = I + δ W (gamma_certified of the design)
        record["weight"] = weight.as_json()["channels"]
        record["k"] = design.gamma_certified
        summary.append("k")
    write_json(args.out, record)
    print(json.dumps({k: record[k] for k in summary}))
    return 0


def _cmd_margin(args: argparse.Namespace) -> int:
    loop = read_system(args.system)
    L, data = read_design_gain(args.gain, loop)
    Qc = _numbers(args.qc, "--qc", loop.n_controller)
    Rc = _numbers(args.rc, "--rc", loop.m)
    if Qc is None and isinstance(data.get("Qc_diag"), list):
        Qc = _numbers(",".join(str(v) for v in data["Qc_diag"]), "DESIGN Qc_diag",
                      loop.n_controller)
    if Rc is None and isinstance(data.get("Rc_diag"), list):
        Rc = _numbers(",".join(str(v) for v in data["Rc_diag"]), "DESIGN Rc_diag", loop.m)
    actuator = None if args.actuator is None else read_channels(args.actuator, "actuator",
                                                                  m=loop.m)
    weight = None if args.weight is None else read_channels(args.weight, "weight", m=loop.m)
    options = SolverOptions(args.solver)
    analysis = analyse(loop, L, Qc, Rc, relaxed=args.relaxed, options=options)
    out = analysis.as_dict()
    if actuator is not None:
        out["known_actuator"] = known_actuator(loop, L, actuator.statespace(),
                                               options=options).as_dict()
    if weight is not None:
        wk = allowable_uncertainty(loop, L, weight=weight.statespace(), options=options)
        out["weighted_k"] = wk.value
        out["weighted_k_verified"] = wk.verified
        out["weight"] = weight.as_json()["channels"]
        if actuator is not None:
            from aw.weights import actuator_cover

            ratio = max(actuator_cover(actuator.channel(i), weight.channel(i)).worst
                        for i in range(loop.m))
            # the actuator is in {I + δW : ‖δ‖∞ < k} iff max_ω |Δ̃_i|/|W_i| < k
            out["weighted_cover_ratio"] = ratio if np.isfinite(ratio) else None
            out["weighted_covers_actuator"] = bool(ratio < wk.value)
    print(json.dumps(out, indent=2, allow_nan=False))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m aw", description="Robust observer-based anti-windup "
                     "(IQC/LMI design, analysis and simulation).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    d = sub.add_parser("design", help="design the AW gain L by (14), or by (22) with --robust")
    d.add_argument("system", help="SYSTEM.json")
    d.add_argument("--qc", help="diagonal of Qc (n_c values, or one for all)")
    d.add_argument("--rc", help="diagonal of Rc (m values, or one for all)")
    d.add_argument("--robust", action="store_true", help="robust design (22)")
    d.add_argument("--alpha", help="α1,α2 of (22) (default 1,1)")
    d.add_argument("--weight", help="WEIGHT.json: design against Δ_act = I + δ W, ‖δ‖∞ < k "
                   "(needs --robust; DESIGN.json then records the weight and k)")
    d.add_argument("--solver", choices=SOLVERS, default="clarabel")
    d.add_argument("--out", required=True, help="DESIGN.json to write")
    d.set_defaults(func=_cmd_design)
    m = sub.add_parser("margin", help="analyse a given L: circle certificate, allowable "
                       "uncertainty (Table I), H2 bound; prints JSON")
    m.add_argument("system", help="SYSTEM.json")
    m.add_argument("--gain", required=True, help="DESIGN.json holding \"L\"")
    m.add_argument("--qc", help="diagonal of Qc for the H2 bound (default: the design's)")
    m.add_argument("--rc", help="diagonal of Rc for the H2 bound (default: the design's)")
    m.add_argument("--relaxed", action="store_true",
                   help="also the relaxed multiplier (free diagonal sector weight)")
    m.add_argument("--actuator", help="ACT.json: also the verdict for this known actuator "
                   "between controller and saturation (Fig. 4)")
    m.add_argument("--weight", help="WEIGHT.json: also the largest certified k of "
                   "Δ_act = I + δ W, ‖δ‖∞ < k")
    m.add_argument("--solver", choices=SOLVERS, default="clarabel")
    m.set_defaults(func=_cmd_margin)
    _add_more_commands(sub)
    return parser


def _add_more_commands(sub: argparse._SubParsersAction) -> None:
    """The simulation and bench commands (simulate, table1)."""
    from aw import cli_bench, cli_sweep

    cli_bench.register(sub)
    cli_sweep.register(sub)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except LMIInfeasibleError as exc:
        print(f"aw: infeasible: {exc}", file=sys.stderr)
        return EXIT_INFEASIBLE
    except AWInputError as exc:
        print(f"aw: bad input: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f"aw: bad input: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
