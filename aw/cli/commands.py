"""Command line: ``python -m aw design|margin|simulate …``.

Exit codes: 0 success; 1 the LMIs are infeasible — only with a Farkas certificate of
infeasibility re-checked in numpy (``aw.core.lmi.farkas``), whose numbers the message gives; a
solver's status or a search that found nothing is exit 3; 2 bad input
(malformed JSON, wrong shapes, unstable plant, non-finite numbers, bad options, an output file
that cannot be written); 3 the solver could not decide or a simulation diverged (numerical
trouble: the message names the problem and what to try); 4 any other (internal) error. Errors
are one line on stderr, never a traceback (``--debug`` prints it); warnings never reach
stderr. Output files are checked before any work, written atomically, and removed when the
command fails, so no stale or half-written file remains.

``margin --actuator ACT.json`` adds the known-actuator verdict (Fig. 4) and ``margin --weight
WEIGHT.json`` the largest certified k of ``Δ_act = I + δ W``, ‖δ‖∞ < k; ``design --robust
--weight WEIGHT.json`` designs against that class. Both files are
``{"channels": [{"num": [...], "den": [...]}, ...]}`` (``aw.core.channels``).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import sys
import tempfile
import traceback
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from aw.cli.arguments import alpha_pair, number_list
from aw.cli.dynamic import compensator_margin, deviation_bound, dynamic_design
from aw.core.analysis import Margin, allowable_uncertainty, analyse, known_actuator
from aw.core.channels import Channels
from aw.core.kyp import AUTO_STATES, SOLVE_ROUTES
from aw.core.lmi import SOLVERS, SolverOptions
from aw.core.loop import AWLoop
from aw.core.synthesis import Design
from aw.designs import design as synthesise
from aw.errors import (
    AWInputError,
    InfeasibleStatusError,
    LMIInfeasibleError,
    NotCertifiedError,
    NumericalTroubleError,
    SimulationDivergedError,
    UnstablePlantError,
)
from aw.io import (
    check_output,
    load_json,
    read_channels,
    read_design_compensator,
    read_design_feedthrough,
    read_design_gain,
    read_system,
    write_json,
)

EXIT_INFEASIBLE = 1
EXIT_BAD_INPUT = 2
EXIT_NUMERICAL = 3
EXIT_INTERNAL = 4


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"aw: error: {message}\n")


def design_record(loop: AWLoop, design: Design, options: SolverOptions) -> dict:
    """DESIGN.json: the gain, its H2 bound, its Table-I margin and every certificate.

    Parameters
    ----------
    loop : aw.core.loop.AWLoop
        The loop the design is for.
    design : aw.core.synthesis.Design
        The design.
    options : aw.core.lmi.SolverOptions
        Solver settings of the analysis (``analyse``).

    Returns
    -------
    dict
        The JSON object of DESIGN.json: ``L``, the design's bounds, the analysis of L (κ*,
        Table I's γ, the H2 bound, their frequency-domain twins), every certificate, and
        ``verified`` (the design's and the analysis's certificates all re-checked).
    """
    # the design's own certificates prove its H2 bound (and, robust, its γ) for this L: they
    # are reused where they agree with the exact twins, so the analysis adds few solves
    own = Margin(design.h2_bound, design.h2_certificate or design.certificate,
                 note="the design's certificate")
    problem = design.certificate.problem  # plain: not weighted, not D-scaled
    plain_robust = problem.split(",")[0] == "robust AW design (22)" and not any(
        w in problem for w in ("weighted", "D-scaled"))
    gam = (Margin(design.gamma_certified, design.certificate, note="the design's certificate")
           if plain_robust and design.gamma_certified is not None else None)
    analysis = analyse(loop, design.L, design.Qc, design.Rc, L_tilde=design.L_tilde,
                       options=options, known_h2=own, known_gamma=gam)
    verified = bool(design.verified and analysis.sector_margin.verified
                    and (analysis.gamma_margin.verified or analysis.gamma_margin.value == 0.0))
    deviation, note = deviation_bound(loop, design, options)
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
        "deviation_l2_bound": deviation,
        **({} if note is None else {"deviation_l2_note": note}),
        "solver": options.solver,
        "certificate": design.certificate.as_dict(),
        "analysis": analysis.as_dict()["certificates"],
        **({} if design.L_tilde is None else {
            "L_tilde": design.L_tilde.tolist(), "structure": design.feedthrough,
            "deficit_h2_norm": analysis.deficit_h2_norm,
            "well_posed": design.well_posedness.well_posed,
            "min_principal_minor": design.well_posedness.min_minor}),
    }


def _regional_hint(fn):
    """The global commands on a plant that is unstable at its operating point: the one line
    says what to use instead."""
    def run(args: argparse.Namespace) -> int:
        try:
            return fn(args)
        except UnstablePlantError as exc:
            if str(exc).startswith("plant A"):
                raise UnstablePlantError(f"{exc}; --regional certifies a region of attraction "
                                         "for such a plant") from None
            raise
    return run


@_regional_hint
def _cmd_design(args: argparse.Namespace) -> int:
    if args.regional:
        dynamic = [flag for flag, given in (("--order", args.order is not None),
                                            ("--h2", args.h2),
                                            ("--effort", args.effort is not None),
                                            ("--ball", args.ball is not None),
                                            ("--route", args.route is not None)) if given]
        if dynamic:
            raise AWInputError(f"--regional does not combine with {', '.join(dynamic)} (the "
                               "regional design is of a static gain)")
        from aw.cli import regional

        return regional.design(args)
    _no_regional_options(args)
    if args.order is not None:
        if args.route is not None:
            raise AWInputError("--route is for the static designs (14) and (22); a "
                               "compensator's design is an SDP")
        return dynamic_design(args)
    if args.effort is not None:
        raise AWInputError("--effort needs --order")
    if args.ball is not None:
        raise AWInputError("--ball needs --order full (it is required of the full-order "
                           "compensator; a static gain's robust design is --robust)")
    if args.h2:
        raise AWInputError("--h2 needs --order (it designs a compensator's input matrices by "
                           "(14); without --order the design is (14) already)")
    feedthrough = getattr(args, "feedthrough", None)
    if feedthrough is not None and args.weight is not None:
        raise AWInputError("--feedthrough does not combine with --weight")
    if args.weight is not None and not args.robust:
        raise AWInputError("--weight needs --robust (the weighted class Δ_act = I + δ W is a "
                           "robust design, eq. 22)")
    loop = read_system(args.system)
    Qc = number_list(args.qc, "--qc", loop.n_controller)
    Rc = number_list(args.rc, "--rc", loop.m)
    if args.alpha is not None and not args.robust:
        raise AWInputError("--alpha needs --robust")
    weight: Channels | None = None
    if args.weight is not None:
        weight = read_channels(args.weight, "weight", m=loop.m)
    options = SolverOptions(args.solver)
    alpha = alpha_pair(args.alpha) if args.robust else None
    design = synthesise(loop, "robust" if args.robust else "nominal", Qc=Qc, Rc=Rc,
                        alpha=None if alpha is None else (alpha[0], alpha[1]),
                        weight=None if weight is None else weight.statespace(),
                        feedthrough=feedthrough, options=options,
                        solve_by=args.route or "auto")
    record = design_record(loop, design, options)
    summary = ["h2_bound", "gamma_margin", "verified"]
    if feedthrough is not None:
        summary.append("L_tilde")
    if weight is not None:
        # k: the certified bound on ‖δ‖∞ of Δ_act = I + δ W (gamma_certified of the design)
        record["weight"] = weight.as_json()["channels"]
        record["k"] = design.gamma_certified
        summary.append("k")
    write_json(args.out, record)
    print(json.dumps({k: record[k] for k in summary}))
    return 0


@_regional_hint
def _cmd_margin(args: argparse.Namespace) -> int:
    if args.regional:
        from aw.cli import regional

        return regional.margin(args)
    _no_regional_options(args)
    loop = read_system(args.system)
    comp = read_design_compensator(load_json(args.gain, "DESIGN"), loop, args.gain)
    if comp is not None:
        return compensator_margin(args, loop, comp)
    L, data = read_design_gain(args.gain, loop)
    Qc = number_list(args.qc, "--qc", loop.n_controller)
    Rc = number_list(args.rc, "--rc", loop.m)
    if Qc is None and isinstance(data.get("Qc_diag"), list):
        Qc = number_list(",".join(str(v) for v in data["Qc_diag"]), "DESIGN Qc_diag",
                      loop.n_controller)
    if Rc is None and isinstance(data.get("Rc_diag"), list):
        Rc = number_list(",".join(str(v) for v in data["Rc_diag"]), "DESIGN Rc_diag", loop.m)
    L_tilde = read_design_feedthrough(data, loop)
    if L_tilde is not None and not np.any(L_tilde):
        L_tilde = None  # L̃ = 0: the paper's loop
    if L_tilde is not None and (args.actuator or args.weight or args.relaxed):
        raise AWInputError("--actuator, --weight and --relaxed are not available for a "
                           "design with a nonzero \"L_tilde\"")
    actuator = None if args.actuator is None else read_channels(args.actuator, "actuator",
                                                                  m=loop.m)
    weight = None if args.weight is None else read_channels(args.weight, "weight", m=loop.m)
    options = SolverOptions(args.solver)
    analysis = analyse(loop, L, Qc, Rc, L_tilde=L_tilde, relaxed=args.relaxed,
                       options=options)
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
            from aw.study.weights import actuator_cover

            ratio = max(actuator_cover(actuator.channel(i), weight.channel(i)).worst
                        for i in range(loop.m))
            # the actuator is in {I + δW : ‖δ‖∞ < k} iff max_ω |Δ̃_i|/|W_i| < k
            out["weighted_cover_ratio"] = ratio if np.isfinite(ratio) else None
            out["weighted_covers_actuator"] = bool(ratio < wk.value)
    print(json.dumps(out, indent=2, allow_nan=False))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``python -m aw``: every command's module registers its subcommands.

    Returns
    -------
    argparse.ArgumentParser
        A parser whose errors are one line and exit 2 (bad input).
    """
    parser = _Parser(prog="python -m aw", description="Robust observer-based anti-windup "
                     "(IQC/LMI design, analysis and simulation). Exit codes: 0 success, "
                     "1 infeasible (a re-checked Farkas certificate), 2 bad input, 3 numerical "
                     "trouble, 4 internal error.")
    parser.add_argument("--debug", action="store_true",
                        help="print the traceback of an error (accepted anywhere)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    d = sub.add_parser("design", help="design the AW gain L by (14), or by (22) with --robust")
    d.add_argument("system", help="SYSTEM.json")
    d.add_argument("--qc", help="diagonal of Qc (n_c values, or one for all)")
    d.add_argument("--rc", help="diagonal of Rc (m values, or one for all)")
    d.add_argument("--robust", action="store_true", help="robust design (22)")
    d.add_argument("--alpha", help="α1,α2 of (22) (default 1,1)")
    d.add_argument("--weight", help="WEIGHT.json: design against Δ_act = I + δ W, ‖δ‖∞ < k "
                   "(needs --robust; DESIGN.json then records the weight and k)")
    d.add_argument("--feedthrough", nargs="?", const="offdiagonal",
                   choices=("full", "diagonal", "offdiagonal"),
                   help="design (L, L̃) jointly, with the direct feedthrough L̃ of the "
                   "controller's output equation (default structure offdiagonal: a "
                   "diagonal L̃ only re-scales L); DESIGN.json then holds \"L_tilde\"")
    _regional_arguments(d, "design L for the largest certified region of attraction "
                        "(the plant may be unstable at its operating point); DESIGN.json then "
                        "holds \"region\"")
    d.add_argument("--order",
                   help="a dynamic AW compensator instead of the static L: 'full', the "
                   "plant's order (model recovery), minimising the L2 gain from the "
                   "unconstrained controller output to [y_unc − y; effort·‖G‖∞·u_d]; or an "
                   "integer K from 1 to the plant's order plus the controller's: the "
                   "plant's balanced truncation to K states (K above the plant's order: the "
                   "plant's copy and K − n_p states of the closed loop's balanced truncation) "
                   "as dynamics, its input matrices minimising the L2 gain to "
                   "y_unc − y; DESIGN.json then holds \"compensator\" (README, the "
                   "compensator's interface)")
    d.add_argument("--h2", action="store_true",
                   help="with --order: the compensator's input matrices by (14) on the "
                   "controller with the compensator's states appended (--qc over those "
                   "n_c + K states); DESIGN.json then holds \"compensator\", \"h2_bound\" "
                   "and \"deviation_l2_bound\"")
    d.add_argument("--effort", type=float,
                   help="with --order: the weight of the compensator's own control signal, in "
                   "units of the plant's gain ‖G‖∞ (default 1)")
    d.add_argument("--ball", type=float,
                   help="with --order full: the full-order design must also certify the "
                   "actuator's ball ‖Δ̃_act‖∞ < BALL of (22) (the robust LMI of the plant "
                   "copy's loop with the synthesis variables)")
    d.add_argument("--solver", choices=SOLVERS, default="clarabel")
    d.add_argument("--route", choices=SOLVE_ROUTES,
                   help="how (14) or (22) is solved: 'frequency' (X eliminated by the KYP "
                   "lemma, cutting planes in frequency, X then constructed and every LMI "
                   "re-checked), 'sdp', or 'auto' (default: the frequency route from "
                   f"{AUTO_STATES} loop states on)")
    d.add_argument("--out", required=True, help="DESIGN.json to write")
    d.set_defaults(func=_cmd_design, inputs=("system", "weight", "directions"),
                   outputs=("out",))
    m = sub.add_parser("margin", help="analyse a given L: circle certificate, allowable "
                       "uncertainty (Table I), H2 bound; prints JSON")
    m.add_argument("system", help="SYSTEM.json")
    m.add_argument("--gain", required=True, help="DESIGN.json holding \"L\" (and "
                   "\"L_tilde\", absent = 0)")
    m.add_argument("--qc", help="diagonal of Qc for the H2 bound (default: the design's)")
    m.add_argument("--rc", help="diagonal of Rc for the H2 bound (default: the design's)")
    m.add_argument("--relaxed", action="store_true",
                   help="also the relaxed multiplier (free diagonal sector weight)")
    m.add_argument("--actuator", help="ACT.json: also the verdict for this known actuator "
                   "between controller and saturation (Fig. 4)")
    m.add_argument("--weight", help="WEIGHT.json: also the largest certified k of "
                   "Δ_act = I + δ W, ‖δ‖∞ < k")
    _regional_arguments(m, "the largest certified region of attraction for the design's L")
    m.add_argument("--solver", choices=SOLVERS, default="clarabel")
    m.set_defaults(func=_cmd_margin, inputs=("system", "gain", "actuator", "weight",
                                             "directions"))
    _add_more_commands(sub)
    return parser


def _no_regional_options(args: argparse.Namespace) -> None:
    given = [f"--{k}" for k in ("objective", "directions", "energy")
             if getattr(args, k) is not None]
    if given:
        raise AWInputError(f"{', '.join(given)} needs --regional")


def _regional_arguments(p: argparse.ArgumentParser, what: str) -> None:
    from aw.core.regional import OBJECTIVES

    p.add_argument("--regional", action="store_true", help=what)
    p.add_argument("--objective", choices=OBJECTIVES,
                   help="with --regional: how the region's size is measured (default box: "
                   "the plant-state unit box with controller state 0)")
    p.add_argument("--directions", help="with --regional --objective directions: "
                   "POINTS.json, a list of points [x_plant, x_controller]")
    p.add_argument("--energy", type=float, help="with --regional: the regional L2 bound for "
                   "disturbances at the plant input of energy ‖d‖² ≤ ENERGY, to the plant "
                   "output (aw.core.regional.regional_performance)")


def _add_more_commands(sub: argparse._SubParsersAction) -> None:
    """The simulation, bench, study, sweep and IQC commands."""
    from aw.cli import bench, iqc, study, sweep

    bench.register(sub)
    study.register(sub)
    sweep.register(sub)
    iqc.register(sub)


def _paths(args: argparse.Namespace, key: str) -> list[str]:
    return [getattr(args, k) for k in getattr(args, key, ()) if getattr(args, k, None)]


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``python -m aw`` with ``argv``; print one line on stderr on failure.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default ``sys.argv[1:]``); ``--debug`` anywhere prints the
        traceback of an internal error and the captured warnings.

    Returns
    -------
    int
        The exit code: 0 success, 1 infeasible (a re-checked Farkas certificate), 2 bad
        input, 3 numerical trouble (or a diverging simulation), 4 internal error. A failed
        run removes the output files it had checked.

    Examples
    --------
    >>> main(["design", "no-such-file.json", "--out", "d.json"])
    2
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    parser = build_parser()
    args = parser.parse_args(argv)
    checked: list[str] = []  # outputs that passed the check: removed again on failure
    with _quiet_stderr() as captured:
        code, message = _run(args, checked, debug)
    if code != 0:
        for path in checked:
            Path(path).unlink(missing_ok=True)
    if debug and captured.stat().st_size:
        sys.stderr.write(captured.read_text(errors="replace"))
    captured.unlink(missing_ok=True)
    if message:
        print(message, file=sys.stderr)
    return code


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[Path]:
    """Send file descriptor 2 to a temporary file while the command runs — solvers written in
    other languages (Clarabel's Rust panic handler) print there directly — while Python's
    ``sys.stderr`` (progress bars, messages) keeps writing to the real stderr. Yields the
    temporary file's path."""
    fd, name = tempfile.mkstemp(prefix="aw-stderr-", suffix=".txt")
    sys.stderr.flush()
    saved = os.dup(2)
    os.dup2(fd, 2)
    os.close(fd)
    python_stderr = sys.stderr
    try:
        on_fd2 = python_stderr.fileno() == 2
    except (AttributeError, OSError, ValueError):  # a captured stream (tests): keep it
        on_fd2 = False
    if on_fd2:
        sys.stderr = open(saved, "w", closefd=False, buffering=1,  # noqa: SIM115
                          encoding=getattr(python_stderr, "encoding", None) or "utf-8",
                          errors="backslashreplace")
    try:
        yield Path(name)
    finally:
        sys.stderr.flush()
        if on_fd2:
            sys.stderr.close()
            sys.stderr = python_stderr
        os.dup2(saved, 2)
        os.close(saved)


def _run(args: argparse.Namespace, checked: list[str], debug: bool) -> tuple[int, str]:
    """Run the command: ``(exit code, error line or "")``."""
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            inputs = tuple(_paths(args, "inputs"))
            for path in _paths(args, "outputs"):
                check_output(path, "output file", inputs)
                checked.append(path)
            return int(args.func(args)), ""
    except NumericalTroubleError as exc:
        return _fail(EXIT_NUMERICAL, "numerical trouble", exc, debug)
    except InfeasibleStatusError as exc:  # a status: exit 1 only with a re-checked certificate
        return _infeasible_status(exc, debug)
    except NotCertifiedError as exc:  # an analysis's verdict (iqc): exit 1 by its contract
        return _fail(EXIT_INFEASIBLE, "not certified", exc, debug,
                     _first_line(exc).removeprefix("not certified: "))
    except LMIInfeasibleError as exc:  # nothing certified, and nothing proved infeasible
        return _fail(EXIT_NUMERICAL, "not certified", exc, debug,
                     f"{_first_line(exc)} (not a proof of infeasibility)")
    except SimulationDivergedError as exc:
        return _fail(EXIT_NUMERICAL, "numerical trouble", exc, debug)
    except (AWInputError, OSError) as exc:
        return _fail(EXIT_BAD_INPUT, "bad input", exc, debug)
    except KeyboardInterrupt as exc:
        return _fail(130, "interrupted", exc, debug)
    except SystemExit:
        raise
    except BaseException as exc:  # noqa: BLE001 — internal errors, a Rust panic included
        return _fail(EXIT_INTERNAL, "internal error", exc, debug,
                     f"{type(exc).__name__}: {_first_line(exc)} (run with --debug for the "
                     "traceback)")


def _infeasible_status(exc: InfeasibleStatusError, debug: bool) -> tuple[int, str]:
    """Exit 1 with the certificate's numbers when a certificate of infeasibility re-checks;
    otherwise exit 3 with what the re-check found and what to try."""
    if exc.certify() is not None:
        return _fail(EXIT_INFEASIBLE, "infeasible", exc, debug, exc.explain())
    advice = exc.note or "residualise the fast modes or rescale"
    return _fail(EXIT_NUMERICAL, "numerical trouble", exc, debug, f"{exc.explain()}; {advice}")


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else ""


def _fail(code: int, kind: str, exc: BaseException, debug: bool,
          text: str | None = None) -> tuple[int, str]:
    if debug:
        traceback.print_exception(exc)
    text = _first_line(exc) if text is None else text
    # numpy scalars' reprs (np.float64(0.5)) read as their numbers
    text = re.sub(r"np\.(?:float|int|bool_)\d*\(([^()]*)\)", r"\1", text)
    return code, f"aw: {kind}: {text}" if text else f"aw: {kind}"
