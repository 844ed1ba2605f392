"""Command-line commands for loop simulation and the engine bench: ``simulate`` and ``table1``.

``python -m aw simulate SYSTEM.json [--gain DESIGN.json] --step R1,R2,… --duration T
[--csv FILE] [--rrd FILE]`` simulates the linear loop of a SYSTEM.json from rest for a step
reference, with L from DESIGN.json (L = 0 without ``--gain``), and prints a JSON summary.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from aw.errors import AWInputError, SimulationDivergedError
from aw.io import (
    load_json,
    read_design_compensator,
    read_design_feedthrough,
    read_design_gain,
    read_system,
    write_csv,
)
from aw.sim.traces import SimulationResult


def _step(text: str, p: int) -> np.ndarray:
    try:
        vals = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise AWInputError(f"--step must be comma-separated numbers, got '{text}'") from None
    if vals.size != p:
        raise AWInputError(f"--step needs {p} values (one per plant output), got {vals.size}")
    if not np.all(np.isfinite(vals)):
        raise AWInputError("--step has a non-finite value")
    return vals


def summary(result: SimulationResult) -> dict:
    """IAE per output, final values, and saturation activity of a simulation.

    Parameters
    ----------
    result : aw.sim.traces.SimulationResult
        The run.

    Returns
    -------
    dict
        ``samples``; ``iae`` (per output, trapezoidal, of |r − y|); ``y_final``,
        ``u_p_final``; ``saturated`` (per channel: whether u_c and u_p ever differ by more
        than 1e-12).
    """
    e = np.abs(result.r - result.y)
    iae = np.trapezoid(e, result.t, axis=0)
    saturated = np.any(np.abs(result.u_c - result.u_p) > 1e-12, axis=0)
    return {"samples": int(result.t.size), "iae": iae.tolist(),
            "y_final": result.y[-1].tolist(), "u_p_final": result.u_p[-1].tolist(),
            "saturated": saturated.tolist()}


def _require_finite(result: SimulationResult) -> None:
    """A diverging simulation is an error (exit 3), never NaN in the output."""
    traces = np.column_stack([result.y, result.u_c, result.u_p])
    bad = ~np.all(np.isfinite(traces), axis=1)
    if np.any(bad):
        t_bad = float(result.t[int(np.argmax(bad))])
        raise SimulationDivergedError(
            f"the simulated loop diverged (non-finite signals from t = {t_bad:.4g} s): with "
            "this L the saturated loop is not stable for this reference")


def _cmd_simulate(args: argparse.Namespace) -> int:
    from aw.sim import simulate

    loop = read_system(args.system)
    L, L_tilde, comp = None, None, None
    if args.gain:
        # a dynamic compensator: x_c holds the controller's states, then the compensator's
        comp = read_design_compensator(load_json(args.gain, "DESIGN"), loop, args.gain)
        if comp is None:
            L, data = read_design_gain(args.gain, loop)
            L_tilde = read_design_feedthrough(data, loop)  # absent: L̃ = 0
    step = _step(args.step, loop.p)
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise AWInputError(f"--duration must be a positive number of seconds, got "
                           f"{args.duration}")
    result = simulate(loop, L, reference=step, duration=args.duration, L_tilde=L_tilde,
                      compensator=comp)
    _require_finite(result)
    if args.csv:
        write_csv(result, args.csv)
    if args.rrd:
        from aw.io.recording import write_recording
        name = "AW" if args.gain else "no_AW"
        write_recording(args.rrd, recording_id=f"aw-simulate-{name}", figure="simulate",
                        results={name: result})
    print(json.dumps(summary(result)))
    return 0


def _cmd_table1(args: argparse.Namespace) -> int:
    from aw.bench import Bench
    from aw.study import Study

    tab = Study(Bench.default()).table1()
    if args.json:
        print(json.dumps(tab, allow_nan=False))
        return 0
    print(format_table1(tab))
    return 0


def format_table1(tab: dict) -> str:
    """Table I as text: ours beside the paper's, then the sharper descriptions of the
    actuator (relaxed and D-scaled multipliers, the weighted class, the actuator (31)).

    Parameters
    ----------
    tab : dict
        ``aw.study.Study.table1()``.

    Returns
    -------
    str
        The lines of ``python -m aw table1``.
    """
    lines = ["Table I: allowable actuator uncertainty (gamma: ||Delta~||_inf bound, multiplier "
             "(20); k: weighted class I + delta W)",
             f"{'design':<18} {'ours':>8} {'paper':>6} {'relaxed':>8} {'D-scaled':>8} "
             f"{'weighted k':>10} {'(31) known':>10}  circle"]
    for row in tab["rows"]:
        relaxed = row["gamma_margin_relaxed"]
        known = row["known_actuator"]["certified"]
        lines.append(f"{row['design']:<18} {row['gamma_margin']:>8.4f} {row['paper_gamma']:>6.2f} "
                     f"{relaxed if relaxed is not None else float('nan'):>8.4f} "
                     f"{row['structured_gamma']:>8.4f} {row['weighted']['k']:>10.4g} "
                     f"{'certified' if known else 'no':>10}  "
                     f"{'certified' if row['circle_certified'] else 'no'}")
    wd = tab["weighted_design"]
    lines.append(f"robust design against the weighted class: k = {wd['k']:.4g} "
                 f"({'covers' if wd['covers_actuator'] else 'does not cover'} (31), which "
                 f"needs k > {tab['actuator_cover_ratio']:.4f})")
    lines.append(f"||Delta_act - I||_inf of (31): {tab['actuator_uncertainty_hinf']:.4f}")
    return "\n".join(lines)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the commands of this module (``simulate``, ``table1``) to the ``python -m aw``
    parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of ``python -m aw`` (``build_parser``).
    """
    s = sub.add_parser("simulate", help="simulate the linear loop of a SYSTEM.json for a "
                       "step reference")
    s.add_argument("system", help="SYSTEM.json")
    s.add_argument("--gain", help="DESIGN.json holding \"L\" (default L = 0)")
    s.add_argument("--step", required=True, help="step reference R1,R2,… (one per output)")
    s.add_argument("--duration", required=True, type=float, help="simulated time T in s")
    s.add_argument("--csv", help="write traces t,r…,y…,uc…,up… to this CSV file")
    s.add_argument("--rrd", help="write the traces as a rerun recording to this .rrd file")
    s.set_defaults(func=_cmd_simulate, inputs=("system", "gain"), outputs=("csv", "rrd"))
    t = sub.add_parser("table1", help="Table I of the paper for our engine bench (ours and the "
                       "paper's values)")
    t.add_argument("--json", action="store_true", help="print JSON (system, rows, ‖Δ̃‖∞)")
    t.set_defaults(func=_cmd_table1)
