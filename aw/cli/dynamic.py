"""The command line's dynamic anti-windup: ``design --order full|K`` (with ``--robust``,
``--h2`` or ``--ball``) and ``margin`` of a DESIGN.json holding a compensator."""

from __future__ import annotations

import argparse
import json

import numpy as np

from aw.cli.arguments import alpha_pair, number_list
from aw.core.compensator import Compensator
from aw.core.lmi import SolverOptions
from aw.core.loop import AWLoop
from aw.core.synthesis import Design
from aw.designs import design as synthesise
from aw.errors import AWInputError
from aw.io import read_system, write_json
from aw.iqc.dynamic import certified_deviation_gain, deviation_gain

__all__ = ["compensator_margin", "deviation_bound", "dynamic_design"]


def deviation_bound(loop: AWLoop, design: Design, options: SolverOptions,
                    ) -> tuple[float | None, str | None]:
    """The certified L2 gain u_lin → y_unc − y of a design (the measure of the dynamic
    designs, ``aw.iqc.dynamic.deviation_gain``; its compensator, or the static gain's).

    Parameters
    ----------
    loop : AWLoop
        The loop of eq. (9).
    design : Design
        A static or dynamic design.
    options : SolverOptions
        Solver settings.

    Returns
    -------
    (gain, note) : tuple of (float or None, str or None)
        The certified gain and ``None``, or ``None`` and why none is certified.
    """
    if design.L_tilde is not None:
        return None, "not defined with the feedthrough L̃ (an algebraic loop)"
    comp = design.compensator if design.compensator is not None else \
        Compensator.static(design.L)
    # one solve: a design of (14) sits at the circle criterion's boundary (κ* ≈ 1), where no
    # finite gain is certified and retries at larger margins cost seconds
    gain, why = certified_deviation_gain(loop, comp, options=options, escalate=False)
    return (gain, None) if gain is not None else (None, f"not certified: {why}")


def _order(value: str, loop: AWLoop) -> int | None:
    """``--order``: ``None`` for 'full', else the integer K (1 … n_p + n_c)."""
    if value == "full":
        return None
    try:
        k = int(value)
    except ValueError:
        k = None
    top = loop.n_plant + loop.n_controller
    if k is None or not 1 <= k <= top:
        raise AWInputError(f"--order must be 'full' or an integer from 1 to the plant's order "
                           f"plus the controller's ({loop.n_plant} + {loop.n_controller} = "
                           f"{top}), got {value!r}")
    return k


def dynamic_design(args: argparse.Namespace) -> int:
    """``design --order full|K``: the full- or reduced-order compensator, its L2 bound and
    certificates (``--robust``, ``--h2``: its input matrices by (22), (14)).

    Parameters
    ----------
    args : argparse.Namespace
        The ``design`` command's arguments.

    Returns
    -------
    int
        0; DESIGN.json written.

    Raises
    ------
    AWInputError
        Options that do not combine, an order out of range, a malformed system.
    """
    if args.robust and args.h2:
        raise AWInputError("--h2 and --robust are two criteria for the compensator's input "
                           "matrices, (14) and (22): give one")
    if args.robust:
        return _robust_dynamic_design(args)
    if args.h2:
        return _h2_dynamic_design(args)
    taken = [flag for flag, value in (("--qc", args.qc), ("--rc", args.rc),
                                      ("--alpha", args.alpha), ("--weight", args.weight),
                                      ("--feedthrough", args.feedthrough)) if value]
    if taken:
        raise AWInputError(f"--order does not combine with {', '.join(taken)} without "
                           "--robust or --h2 (the full-order design has one criterion, the "
                           "L2 gain)")
    loop = read_system(args.system)
    order = _order(args.order, loop)
    if order is not None and args.effort is not None:
        raise AWInputError("--effort weights the full-order compensator's own control signal: "
                           "it goes with --order full only")
    if order is not None and args.ball is not None:
        raise AWInputError("--ball is required of the full-order compensator: it goes with "
                           "--order full only")
    options = SolverOptions(args.solver)
    effort = 1.0 if args.effort is None else args.effort
    if order is None:
        design = synthesise(loop, "full_order", effort=effort, ball=args.ball,
                            options=options)
    else:
        design = synthesise(loop, "reduced_order", order=order, options=options)
    dev = design.deviation
    record = {
        "compensator": design.compensator.as_dict(),
        "order": design.compensator.order,
        "l2_bound": design.l2_bound,
        "deviation_l2_bound": dev.l2_gain,
        "verified": design.verified,
        "method": design.method,
        "effort": effort if order is None else None,
        "ball": args.ball,
        "gamma_certified": design.gamma_certified,
        "solver": options.solver,
        "certificate": design.certificate.as_dict(),
        "deviation": dev.as_dict(),
    }
    write_json(args.out, record)
    print(json.dumps({k: record[k] for k in ("order", "l2_bound", "deviation_l2_bound",
                                             "verified")}))
    return 0


def compensator_margin(args: argparse.Namespace, loop: AWLoop, comp: Compensator) -> int:
    """``margin`` of a dynamic compensator: its certified L2 gain u_lin → y_unc − y.

    Parameters
    ----------
    args : argparse.Namespace
        The ``margin`` command's arguments.
    loop : AWLoop
        The loop of eq. (9).
    comp : Compensator
        The DESIGN.json's compensator.

    Returns
    -------
    int
        0; the JSON record printed.

    Raises
    ------
    AWInputError
        A static-gain option given with a compensator.
    """
    taken = [flag for flag, value in (("--qc", args.qc), ("--rc", args.rc),
                                      ("--relaxed", args.relaxed),
                                      ("--actuator", args.actuator),
                                      ("--weight", args.weight)) if value]
    if taken:
        raise AWInputError(f"{', '.join(taken)}: not available for a dynamic compensator "
                           "(margin reports its L2 gain u_lin → y_unc − y)")
    res = deviation_gain(loop, comp, options=SolverOptions(args.solver))
    out = {"order": comp.order, "deviation_l2_bound": res.l2_gain, "verified": res.verified,
           "deviation": res.as_dict()}
    print(json.dumps(out, indent=2, allow_nan=False))
    return 0


def _augmented_inputs(args: argparse.Namespace, criterion: str, refused: tuple[str, ...],
                      ) -> tuple[AWLoop, int | None, np.ndarray | None, np.ndarray | None,
                                 SolverOptions]:
    """The inputs of a compensator whose input matrices a static criterion (``--robust``,
    ``--h2``) designs on the augmented loop: the loop, the order, Qc over the n_c + n_aw
    augmented states, Rc and the solver; the flags in ``refused`` are bad input."""
    taken = [flag for flag in refused if getattr(args, flag[2:].replace("-", "_")) is not None]
    if taken:
        raise AWInputError(f"--order {criterion} does not combine with {', '.join(taken)}")
    loop = read_system(args.system)
    order = _order(args.order, loop)
    k = loop.n_controller + (loop.n_plant if order is None else order)
    return (loop, order, number_list(args.qc, "--qc", k), number_list(args.rc, "--rc", loop.m),
            SolverOptions(args.solver))


def _robust_dynamic_design(args: argparse.Namespace) -> int:
    """``design --order full|K --robust``: the plant's copy (or its truncation to K states)
    as dynamics, its input matrices by (22) on the augmented loop."""
    loop, order, Qc, Rc, options = _augmented_inputs(args, "--robust", ("--weight",
                                                                       "--feedthrough",
                                                                       "--effort", "--ball"))
    alpha = alpha_pair(args.alpha)
    design = synthesise(loop, "robust_dynamic", Qc=Qc, Rc=Rc,
                        alpha=(float(alpha[0]), float(alpha[1])), order=order,
                        options=options)
    record = {
        "compensator": design.compensator.as_dict(),
        "order": design.compensator.order,
        "gamma_certified": design.gamma_certified,
        "h2_bound": design.h2_bound,
        "verified": design.verified,
        "method": design.method,
        "alpha": list(design.alpha),
        "solver": options.solver,
        "certificate": design.certificate.as_dict(),
    }
    write_json(args.out, record)
    print(json.dumps({k: record[k] for k in ("order", "gamma_certified", "h2_bound",
                                             "verified")}))
    return 0


def _h2_dynamic_design(args: argparse.Namespace) -> int:
    """``design --order full|K --h2``: the plant's copy (or its truncation to K states) as
    dynamics, its input matrices by (14) on the augmented loop; DESIGN.json holds the H2
    bound, the certificates and the deviation L2 bound of the static designs' record."""
    loop, order, Qc, Rc, options = _augmented_inputs(args, "--h2", ("--weight", "--alpha",
                                                                   "--feedthrough",
                                                                   "--effort", "--ball"))
    design = synthesise(loop, "h2_dynamic", Qc=Qc, Rc=Rc, order=order, options=options)
    deviation, note = deviation_bound(loop, design, options)
    record = {
        "compensator": design.compensator.as_dict(),
        "order": design.compensator.order,
        "h2_bound": design.h2_bound,
        "deviation_l2_bound": deviation,
        **({} if note is None else {"deviation_l2_note": note}),
        "verified": design.verified,
        "method": design.method,
        "Qc_diag": np.diag(design.Qc).tolist(),
        "Rc_diag": np.diag(design.Rc).tolist(),
        "solver": options.solver,
        "certificate": design.certificate.as_dict(),
        "h2_certificate": (None if design.h2_certificate is None
                           else design.h2_certificate.as_dict()),
    }
    write_json(args.out, record)
    print(json.dumps({k: record[k] for k in ("order", "h2_bound", "deviation_l2_bound",
                                             "verified")}))
    return 0
