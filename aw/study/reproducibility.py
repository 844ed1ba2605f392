"""What a recomputation on another machine may change, stated once.

The stored results (``data/sweep.parquet``, ``data/*.json``, the regression file of the
tests) were computed on one machine. Recomputed on another, numpy's and scipy's OpenBLAS run
other kernels (they choose them from the CPU at run time; ``OPENBLAS_CORETYPE`` forces one),
which round differently. Every figure that is certified — a bound re-checked in numpy, a
frequency-domain twin — stays certified; what moves is *which* of many equally good answers
the solver returns:

- a design's gain sits on a flat optimum of (14) or (22): another kernel returns a slightly
  different gain with the same certified objective, and every figure *of that gain* (its
  circle margin with the actuator in the loop, its IAE on the bench) moves with it;
- an SDP's optimum is reached to the solver's accuracy only, at a point that depends on the
  rounding.

(A third cause is gone: a balanced realisation fixes each state only up to its sign, and
which sign came out depended on the kernel — the controller's coordinates, and a gain on
them, then differed by the sign of one row. The bench controller's states now carry
canonical signs, ``aw.core.linalg.canonical_signs``.)

``tools/kernel_spread.py`` measures this: it recomputes the sweep points that chapter 7
re-checks, chapter 8's live entry and Table I of the default bench under several kernels and
writes the spread to ``data/kernel_spread.json``. The tolerances below are that measured
spread with a safety factor for kernels and CPUs not measured; every re-check of stored
data uses them. A claim whose
verdict turns on a comparison within them is *undecided* (``aw.study.claims``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

__all__ = ["BOUND_RTOL", "COMPENSATOR_GAMMA_LARGE", "COMPENSATOR_RUN_RTOL", "FIGURE_RTOL",
           "MARGIN_ATOL", "UIO_RTOL", "exceeds", "negative", "within", "within_nested"]

#: relative tolerance of a figure of a study record (a sweep row: Table I's γ and κ* from
#: their exact twins, H2 bounds, IAE, oscillation tails; the UIO's ratio has its own,
#: ``UIO_RTOL``) recomputed against its stored value. Measured (``data/kernel_spread.json``,
#: the sweep points that chapter 7 re-checks, under the Haswell, Sandybridge and Prescott
#: kernels): at most 1.0e-4 between kernels, 1.9e-4 between today's code and the stored rows
#: (a deviation from the unconstrained run of a tip-in's speed rise). About five times that.
FIGURE_RTOL = 1e-3

#: relative tolerance of the UIO's IAE ratio (claim C5) recomputed against its stored value:
#: the observer of Section VI carries a process-noise weight of up to 1e10 on the input
#: channel, so its fast poles make the run with the estimate sensitive to the rounding of
#: every step. Measured (``data/kernel_spread.json``): 1.2e-3 between kernels, 2.1e-3
#: between today's code and the stored row of a speed-rise point. About five times that.
UIO_RTOL = 1e-2

#: relative tolerance of an SDP's optimal bound with no exact twin (the relaxed multiplier's
#: γ, the D-scaled γ, the L2 bounds of chapter 8) recomputed against its stored value: the
#: solver stops near the optimum at a point that depends on the rounding, and near a
#: degenerate optimum it fails at the default strictness under one kernel and succeeds at a
#: larger one (``aw.core.lmi.problem``). Measured: at most 4.2e-3 (the sector-multiplier L2 bound
#: of chapter 8's H2 design on the servo loop), 1.5e-4 elsewhere. About five times that.
BOUND_RTOL = 2e-2

#: a dynamic compensator's allowable uncertainty γ of (20) by its exact twin
#: (``gamma_<compensator>`` of a record, ``aw.study.dynamic``) at or above this value is
#: large, and two recomputed values that both are agree; below it ``FIGURE_RTOL`` applies. A
#: compensator with the plant's dynamics all but opens the loop through the actuator's error,
#: so its γ is the reciprocal of the residual of a near-cancellation, which the least F at the
#: solver's accuracy sets: the twin is exact for the compensator at hand, but the compensator
#: is defined only to that accuracy. Measured (``data/compensator_spread.json``, 17 winding-up
#: points of the stored sweep, ``tools/compensator_spread.py``): the two full-order designs'
#: γ lie between 945 and the cap 1e4 over the whole stored sweep and the Haswell and
#: Sandybridge kernels give values up to 3.3 times apart (point 609: 1579 and 3489); the two
#: reduced orders' γ are at most 4.4 and the kernels agree to 3.7e-6. No verdict turns on a γ
#: above 100: the ball of (31) is 1.655.
COMPENSATOR_GAMMA_LARGE = 1e2
#: relative tolerance of the figures of a dynamic compensator's run on the nonlinear bench
#: (``iae_<output>_<compensator>``, ``deviation_<output>_<compensator>``) recomputed against
#: their stored values: the compensator moves with the kernel as its γ does (above), and its
#: run with it. Measured (``data/compensator_spread.json``): 1.0e-2 (the full order at point
#: 186, whose γ is 1882 under one kernel and 1756 under the other), at most 3e-5 elsewhere.
#: Five times that.
COMPENSATOR_RUN_RTOL = 5e-2

#: absolute tolerance of a frequency-domain margin (the largest eigenvalue over frequency of
#: the circle condition with the actuator in the loop, ``known_margin_<design>``: negative
#: certifies, in the units of the condition's −2I). Measured: at most 8e-8 between kernels,
#: 8e-5 between today's code with one BLAS thread and the stored rows (a margin of a gain on
#: a flat optimum, whose solver path changed).
#: About six times that: the sign of a margin within it is undecided.
MARGIN_ATOL = 5e-4


def within(new: float, old: float, rtol: float = FIGURE_RTOL, atol: float = 0.0) -> bool:
    """Whether a recomputed figure agrees with its stored value: ``|new − old| ≤ atol +
    rtol·max(|new|, |old|)`` (both non-finite and equal also agrees).

    Examples
    --------
    >>> within(1.00005, 1.0), within(1.1, 1.0)
    (True, False)
    """
    if not (math.isfinite(new) and math.isfinite(old)):
        return new == old
    return abs(new - old) <= atol + rtol * max(abs(new), abs(old))


def exceeds(a: float, b: float, rtol: float = FIGURE_RTOL) -> bool | None:
    """Three-valued ``a > b`` for recomputed figures: ``True`` when ``a`` exceeds ``b`` by
    more than ``rtol`` of the larger magnitude, ``False`` when it falls short by more than
    that or the two are equal zeros, ``None`` (undecided) in between.

    Examples
    --------
    >>> exceeds(2.0, 1.0), exceeds(1.0, 2.0), exceeds(1.0, 1.0 + 1e-9), exceeds(0.0, 0.0)
    (True, False, None, False)
    """
    scale = max(abs(a), abs(b))
    if scale == 0.0:
        return False
    d = a - b
    if d > rtol * scale:
        return True
    if d < -rtol * scale:
        return False
    return None


def negative(margin: float, atol: float = MARGIN_ATOL) -> bool | None:
    """Three-valued ``margin < 0``: ``None`` (undecided) when ``|margin| ≤ atol``.

    Examples
    --------
    >>> negative(-0.3), negative(0.01), negative(1e-7)
    (True, False, None)
    """
    if margin < -atol:
        return True
    if margin > atol:
        return False
    return None


def within_nested(new: object, old: object, rtol: float = FIGURE_RTOL) -> bool:
    """``within`` for a JSON-like structure: the same keys and lengths, equal strings and
    ``None``, every number within ``rtol`` relative (non-finite numbers equal).

    Examples
    --------
    >>> within_nested({"a": [1.00005, "x"]}, {"a": [1.0, "x"]}), within_nested([1.0], [1.0, 2.0])
    (True, False)
    """
    if isinstance(new, Mapping) and isinstance(old, Mapping):
        return new.keys() == old.keys() and all(within_nested(new[k], old[k], rtol) for k in new)
    if isinstance(new, list | tuple) and isinstance(old, list | tuple):
        return len(new) == len(old) and all(
            within_nested(x, y, rtol) for x, y in zip(new, old, strict=True))
    if new is None or old is None:
        return new is old
    if isinstance(new, str) or isinstance(old, str):
        return new == old
    x, y = float(new), float(old)
    if not (math.isfinite(x) and math.isfinite(y)):
        return x == y or (math.isnan(x) and math.isnan(y))
    return within(x, y, rtol)
