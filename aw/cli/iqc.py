"""``python -m aw iqc LURE.json --multiplier sector|popov|zames-falb [--pole P ...]
[--structure diagonal|full] [--performance l2]``: stability and the L2 gain of a Lur'e
system (``aw.iqc``), printed as strict JSON
``{"stable": bool, "l2_gain": float | null, "verified": bool, "multiplier": {...}}``.

Exit codes: 0 certified (stable, and the bound when asked); 1 not certified (the LMI's
least eigenvalue bound is not negative, or the solver reports the LMI infeasible: nothing is
proved, ``stable`` is then ``false``; the message says "infeasible" only when a Farkas
certificate re-checks in numpy, ``aw.core.lmi.farkas``, and gives its numbers); 2 bad input (one
line); 3 numerical trouble (``aw.errors.NumericalTroubleError``: the solver could not decide,
or reported success but the numpy re-check of the certificate failed; or the frequency twin
disagrees with the LMI).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from aw.core.lmi import SOLVERS, SolverOptions
from aw.errors import (
    AWInputError,
    InfeasibleStatusError,
    LMIInfeasibleError,
    NotCertifiedError,
    NumericalTroubleError,
)
from aw.io import read_lure
from aw.iqc.analysis import iqc_analysis
from aw.iqc.multipliers import MULTIPLIERS, STRUCTURES, Multiplier

__all__ = ["register", "run_iqc"]


def run_iqc(args: argparse.Namespace) -> int:
    """The ``iqc`` command (module docstring).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments of ``register``'s subparser: ``lure`` (path of LURE.json),
        ``multiplier``, ``pole`` (list of float or ``None``), ``structure``,
        ``performance`` (``"l2"`` or ``None``) and ``solver``.

    Returns
    -------
    int
        0: the system is certified (and verified); the JSON verdict is printed on stdout.

    Raises
    ------
    AWInputError
        A bad LURE.json, ``--pole`` or ``--structure full`` without ``zames-falb``,
        ``--performance l2`` without inputs f or outputs z, or a class not valid for the
        system (``Multiplier.check``).
    NotCertifiedError
        Nothing is certified (exit code 1); the verdict ``"stable": false`` is printed
        first.
    NumericalTroubleError
        The solver could not decide, linear algebra failed, or the certificate and the
        frequency twin (or the multiplier's constraints) disagree (exit code 3).
    """
    system = read_lure(args.lure)
    poles = tuple(args.pole or ())
    if poles and args.multiplier != "zames-falb":
        raise AWInputError("--pole is for --multiplier zames-falb only")
    if args.structure == "full" and args.multiplier != "zames-falb":
        raise AWInputError("--structure full is for --multiplier zames-falb only")
    mult = Multiplier(args.multiplier, poles, args.structure)
    performance = args.performance == "l2"
    if performance and system.n_f == 0:
        raise AWInputError("--performance l2 needs inputs f (B has only n_w columns)")
    if performance and system.m1 == 0:
        raise AWInputError("--performance l2 needs outputs z (C has only n_w rows)")
    mult.check(system, performance)
    try:
        result = iqc_analysis(system, mult, performance=performance,
                              options=SolverOptions(args.solver))
    except NumericalTroubleError:
        raise
    except LMIInfeasibleError as exc:
        # nothing certified: the verdict on stdout, the reason as the error line (exit 1)
        print(json.dumps({"stable": False, "l2_gain": None, "verified": False,
                          "multiplier": mult.describe()}))
        if isinstance(exc, InfeasibleStatusError):
            # exit 1 here claims "not certified", true without a proof; whether the LMI is
            # infeasible is said only with a Farkas certificate that re-checks
            raise NotCertifiedError(f"not certified: {exc.explain()}") from None
        raise NotCertifiedError(f"not certified: {exc}") from None
    except np.linalg.LinAlgError as exc:
        raise NumericalTroubleError(f"linear algebra failed: {exc}") from None
    print(json.dumps(result.as_dict(), allow_nan=False))
    if not result.verified:
        raise NumericalTroubleError("the LMI's certificate and its frequency twin (or the "
                                    "multiplier's constraints) disagree")
    return 0


def _positive(text: str) -> float:
    try:
        val = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not np.isfinite(val) or val <= 0:
        raise argparse.ArgumentTypeError(f"a pole must be a positive finite number, got "
                                         f"{text!r}")
    return val


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``iqc`` subcommand to the main parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The main parser's subparsers (``add_subparsers()``); the new subparser's
        ``func`` is ``run_iqc``.
    """
    p = sub.add_parser("iqc", help="stability and L2 gain of a Lur'e system (LURE.json) "
                       "under a sector, Popov or Zames–Falb multiplier; prints JSON")
    p.add_argument("lure", help="LURE.json")
    p.add_argument("--multiplier", choices=MULTIPLIERS, required=True)
    p.add_argument("--pole", type=_positive, nargs="+", metavar="P",
                   help="poles a > 0 of the Zames–Falb basis a/(s+a) (none: the static "
                   "member)")
    p.add_argument("--structure", choices=STRUCTURES, default="diagonal",
                   help="'full' only for a repeated nonlinearity")
    p.add_argument("--performance", choices=("l2",), help="also bound the L2 gain f → z")
    p.add_argument("--solver", choices=SOLVERS, default="clarabel")
    p.set_defaults(func=run_iqc, inputs=("lure",))
