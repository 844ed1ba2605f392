"""The paper's experimental claims, each stated once as a test on a study record.

A *record* is a flat dict of numbers computed by ``aw.study.record.study_record`` (one bench, one
scenario, one set of design settings); the chapters and the sweep both judge it with these
functions. Each claim returns a ``Verdict``: ``True``/``False``, or ``None`` where the claim
cannot be tested on that record (its premise fails or a number is missing), with the numbers
it rests on. The claims, in the paper's words and as we test them:

* **C1** (Sections IV–V): the designs by (14) and (22) guarantee stability of the loop with
  the saturation — every design of Table I satisfies the circle criterion (11) (κ* ≥ 1).
* **C2** (Section VII.B, Fig. 7): the weights Qc, Rc improve the shaft-torque tracking
  significantly while the engine-speed tracking is kept close — IAE of the shaft torque of
  AW_QcRc below that of AW (ratio < 1 − ``C2_TORQUE_GAIN``) and the engine-speed IAE within
  ``C2_SPEED_BAND`` of AW's. **C2w** asks the same of every weighting of a small grid
  (``Study.weighting_search``: Qc the identity or the rule's, Rc from no preference to
  either actuator weighted a hundredfold) and holds if any of them passes: is it the rule's
  weighting that fails, or every weighting?
* **C3** (Section VII.C, Fig. 8): the actuator dynamics (31) drive the saturated loop with
  AW_QcRc into a limit cycle *through the saturation* — a sustained oscillation of the
  shaft torque (``aw.study.oscillation``) in the run with (31) while the saturation keeps
  switching in the detector's tail (at least ``MIN_CROSSINGS`` switches); not testable
  where the unconstrained loop with the same actuator oscillates by itself (a lightly
  damped linear mode is not a limit cycle).
* **C4** (Fig. 8): the robust design removes the oscillation — no sustained oscillation of
  AW_QcRc_DeltaAct with (31); testable only where C3 holds.

C2, C2w, C3 and C4 are claims about anti-windup: they are testable only where windup is
present on the scenario (the record's ``windup``, ``aw.study.windup.windup_present``: the run
without AW tracks at least 1.5 times worse than the unconstrained run and an actuator
saturates for 0.5 s).
* **C5** (Section VI, Fig. 8): with the UIO the performance is kept comparable to the
  measured plant input — total IAE of AW_UIO over that of AW_QcRc_DeltaAct with the measured
  input below 1 + ``C5_BAND``.
* **C6** (Table I): the robust design has the largest allowable uncertainty — γ of
  AW_QcRc_DeltaAct above both nominal designs' (multiplier (20)).
* **C7** (Table I with Fig. 8): the robust design is certified for the actuator (31) and the
  weighted nominal design is not. Judged under a named description of the actuator:
  ``"paper"`` (‖Δ̃‖∞ < γ with multiplier (20), γ against ‖Δ_act − I‖∞ of (31)) or
  ``"known"`` (the actuator (31) itself in the loop, circle criterion or its relaxed
  multiplier; the sweep's column), ``"known_circle"`` (the same with the paper's sector
  multiplier only). Other descriptions (relaxed, structured, weighted) are judged from
  their own certified bounds, ``{description}_gamma_<design>`` against
  ``{description}_needed``, where the record has them.

* **C1r** (the regional counterpart of C1, for benches unstable at trim, where the paper's
  global results do not apply): the gain designed for the region certifies the scenario —
  its reference stays within the amplitude that the region provably holds
  (``aw.study.regional.regional_record``: ``regional_fraction_AW`` ≥ 1); testable only where
  the plant is unstable at trim (``plant_stable`` false) and the region was certified.

A verdict that turns on a comparison within the reproducibility tolerance of the numbers it
compares (``aw.study.reproducibility``: what another BLAS kernel may move a recomputed figure by) is
``None`` with the reason "undecided": a ratio within ``FIGURE_RTOL`` of its threshold (the
UIO's ratio of C5 within ``UIO_RTOL``), a
frequency margin of the known actuator within ``MARGIN_ATOL`` of zero. Another machine could
decide it either way, so the record does not.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from aw.study.oscillation import MIN_CROSSINGS
from aw.study.reproducibility import FIGURE_RTOL, MARGIN_ATOL, UIO_RTOL, exceeds, negative

__all__ = ["C2_SPEED_BAND", "C2_TORQUE_GAIN", "C5_BAND", "CLAIMS", "RUN_CLAIMS", "Verdict", "judge",
           "rejudge", "wilson_interval",
           "claim_C1", "claim_C1r", "claim_C2", "claim_C2w", "claim_C3", "claim_C4",
           "claim_C5", "claim_C6", "claim_C7"]

#: C2: "significantly" better shaft-torque tracking: at least this relative IAE reduction.
C2_TORQUE_GAIN = 0.05
#: C2: engine-speed IAE "kept close": within this relative band of AW's.
C2_SPEED_BAND = 0.10
#: C5: "comparable" performance with the UIO: total IAE within this relative band.
C5_BAND = 0.10

DESIGNS = ("AW", "AW_QcRc", "AW_QcRc_DeltaAct")


@dataclass(frozen=True)
class Verdict:
    """A claim's verdict on one record: ``holds`` is True, False or None (not testable)."""

    claim: str
    holds: bool | None
    numbers: dict = field(default_factory=dict)
    reason: str = ""


def _get(rec: Mapping, *keys: str) -> list[float] | None:
    vals = []
    for k in keys:
        v = rec.get(k)
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return None
        vals.append(v)
    return vals


def claim_C1(rec: Mapping) -> Verdict:
    """Every design of Table I is certified by the circle criterion (11)."""
    keys = [f"circle_certified_{d}" for d in DESIGNS]
    vals = _get(rec, *keys)
    if vals is None:
        return Verdict("C1", None, reason="a design or its circle test is missing")
    return Verdict("C1", all(bool(v) for v in vals), dict(zip(keys, vals, strict=True)))


def claim_C1r(rec: Mapping) -> Verdict:
    """On a bench unstable at trim, the regional gain's region provably holds the scenario."""
    if rec.get("plant_stable") is not False:
        return Verdict("C1r", None, reason="the plant is stable at trim (or its trim failed): "
                       "the global claim C1 applies")
    vals = _get(rec, "regional_fraction_AW", "regional_verified_AW")
    if vals is None or not vals[1]:
        return Verdict("C1r", None, reason="no certified region for the regional gain")
    numbers = {"regional_fraction_AW": vals[0], "regional_rho_AW": rec.get("regional_rho_AW"),
               "regional_amplitude": rec.get("regional_amplitude")}
    return _verdict("C1r", exceeds(vals[0], 1.0, FIGURE_RTOL), numbers)


def _no_windup(rec: Mapping, claim: str) -> Verdict | None:
    """The verdict ``None`` where the premise of the anti-windup claims fails."""
    windup = rec.get("windup")
    if windup is None:
        return Verdict(claim, None, reason="no windup measures in the record")
    if not windup:
        return Verdict(claim, None, reason="no windup on this scenario: nothing for "
                       "anti-windup to improve")
    return None


def _c2(rec: Mapping, torque_key: str, speed_key: str) -> Verdict | None:
    """C2's test of one weighting's IAEs against AW's (``None``: a number is missing)."""
    vals = _get(rec, "iae_torque_AW", torque_key, "iae_speed_AW", speed_key)
    if vals is None or vals[0] <= 0 or vals[2] <= 0:
        return None
    torque, speed = vals[1] / vals[0], vals[3] / vals[2]
    # each ratio of two recomputed IAEs is reproducible to about twice FIGURE_RTOL
    better = exceeds(1.0 - C2_TORQUE_GAIN, torque, 2 * FIGURE_RTOL)
    close = exceeds(C2_SPEED_BAND, abs(speed - 1.0), 2 * FIGURE_RTOL)
    return _both("C2", better, close, {"torque_ratio": torque, "speed_ratio": speed})


def claim_C2(rec: Mapping) -> Verdict:
    """Qc, Rc improve shaft-torque tracking significantly, engine speed kept close
    (testable where windup is present)."""
    if (premise := _no_windup(rec, "C2")) is not None:
        return premise
    verdict = _c2(rec, "iae_torque_AW_QcRc", "iae_speed_AW_QcRc")
    if verdict is None:
        return Verdict("C2", None, reason="IAE of AW or AW_QcRc missing")
    return verdict


#: prefix of the record's IAE columns of C2's weighting search (``study_record``)
SEARCH_PREFIX = "iae_torque_search_"


def claim_C2w(rec: Mapping) -> Verdict:
    """Some weighting of the grid (``Study.weighting_search``) improves shaft-torque tracking
    significantly, engine speed kept close (C2's test; testable where windup is present)."""
    if (premise := _no_windup(rec, "C2w")) is not None:
        return premise
    tags = sorted(k.removeprefix(SEARCH_PREFIX) for k in rec
                  if k.startswith(SEARCH_PREFIX) and rec[k] is not None)
    verdicts = {tag: _c2(rec, SEARCH_PREFIX + tag, f"iae_speed_search_{tag}") for tag in tags}
    if not verdicts or any(v is None for v in verdicts.values()):
        return Verdict("C2w", None, reason="no weighting search in the record")
    best = min(verdicts, key=lambda t: verdicts[t].numbers["torque_ratio"])
    numbers = {"weightings": len(verdicts), "best": best, **verdicts[best].numbers}
    holds = [v.holds for v in verdicts.values()]
    if any(h is True for h in holds):
        return Verdict("C2w", True, numbers)
    return _verdict("C2w", False if all(h is False for h in holds) else None, numbers)


def claim_C3(rec: Mapping) -> Verdict:
    """(31) drives AW_QcRc into a limit cycle through the saturation (testable where
    windup is present and the unconstrained loop with (31) does not oscillate)."""
    if (premise := _no_windup(rec, "C3")) is not None:
        return premise
    vals = _get(rec, "oscillating_act_AW_QcRc", "switches_act_AW_QcRc",
                "oscillating_act_unconstrained")
    if vals is None:
        return Verdict("C3", None, reason="no run of AW_QcRc with the actuator (31)")
    oscillating, switches, linear = bool(vals[0]), int(vals[1]), bool(vals[2])
    numbers = {"oscillating": oscillating, "switches": switches,
               "unconstrained_oscillating": linear,
               "tail_p2p_Nm": rec.get("tail_p2p_act_AW_QcRc")}
    if linear:
        return Verdict("C3", None, numbers, reason="the unconstrained loop with (31) "
                       "oscillates by itself: an oscillation is not through the saturation")
    return Verdict("C3", oscillating and switches >= MIN_CROSSINGS, numbers)


def claim_C4(rec: Mapping) -> Verdict:
    """The robust design removes the oscillation (testable only where C3 holds)."""
    c3 = claim_C3(rec)
    if c3.holds is not True:
        return Verdict("C4", None, reason="C3 does not hold: nothing to remove")
    vals = _get(rec, "oscillating_act_AW_QcRc_DeltaAct")
    if vals is None:
        return Verdict("C4", None, reason="no run of AW_QcRc_DeltaAct with (31)")
    return Verdict("C4", not bool(vals[0]), {"oscillating": bool(vals[0]),
                                             "tail_p2p_Nm":
                                                 rec.get("tail_p2p_act_AW_QcRc_DeltaAct")})


def claim_C5(rec: Mapping) -> Verdict:
    """With the UIO the total IAE stays within C5_BAND of the measured-input run."""
    vals = _get(rec, "uio_iae_ratio")
    if vals is None:
        return Verdict("C5", None, reason="no UIO run")
    holds = exceeds(1.0 + C5_BAND, vals[0], UIO_RTOL)  # the ratio's own reproducibility
    return _verdict("C5", holds, {"iae_ratio": vals[0]})


def claim_C6(rec: Mapping) -> Verdict:
    """The robust design has the largest certified γ (multiplier 20)."""
    keys = [f"gamma_{d}" for d in DESIGNS]
    vals = _get(rec, *keys)
    if vals is None:
        return Verdict("C6", None, reason="a γ of Table I is missing")
    holds = exceeds(vals[2], max(vals[0], vals[1]), FIGURE_RTOL)
    return _verdict("C6", holds, dict(zip(keys, vals, strict=True)))


def claim_C7(rec: Mapping, description: str = "known") -> Verdict:
    """The robust design is certified for (31), the weighted nominal one is not, under the
    named description of the actuator (see the module docstring)."""
    if description in ("known", "known_circle"):
        vals = _get(rec, f"{description}_certified_AW_QcRc",
                    f"{description}_certified_AW_QcRc_DeltaAct")
        if vals is None:
            return Verdict("C7", None, reason="no known-actuator test")
        qcrc = _known(rec, description, "AW_QcRc", bool(vals[0]))
        robust = _known(rec, description, "AW_QcRc_DeltaAct", bool(vals[1]))
        return _both("C7", robust, None if qcrc is None else not qcrc,
                     {"AW_QcRc_certified": qcrc, "AW_QcRc_DeltaAct_certified": robust,
                      "description": description})
    vals = _get(rec, f"{description}_gamma_AW_QcRc", f"{description}_gamma_AW_QcRc_DeltaAct",
                f"{description}_needed")
    if description == "paper":
        vals = _get(rec, "gamma_AW_QcRc", "gamma_AW_QcRc_DeltaAct", "delta_norm")
    if vals is None:
        return Verdict("C7", None, reason=f"no {description} bounds in the record")
    qcrc, robust, needed = vals
    covers = exceeds(robust, needed, FIGURE_RTOL)
    misses = exceeds(needed, qcrc, FIGURE_RTOL)
    return _both("C7", covers, misses, {"AW_QcRc": qcrc, "AW_QcRc_DeltaAct": robust,
                                        "needed": needed, "description": description})


def _known(rec: Mapping, description: str, design: str, certified: bool) -> bool | None:
    """Whether the design is certified with the actuator itself in the loop, or ``None`` when
    that turns on a frequency margin within ``MARGIN_ATOL`` of zero: a circle certificate
    at such a margin (the relaxed multiplier then untried), or no certificate at all."""
    margin = rec.get(f"known_margin_{design}")
    if margin is None or (isinstance(margin, float) and math.isnan(margin)):
        return certified
    circle = negative(margin, MARGIN_ATOL)
    if circle is None and (not certified or description == "known_circle" or margin < 0):
        return None
    return certified


def _verdict(claim: str, holds: bool | None, numbers: dict) -> Verdict:
    return Verdict(claim, holds, numbers, "" if holds is not None else
                   "undecided: a comparison within the reproducibility tolerance "
                   "(aw.study.reproducibility)")


def _both(claim: str, a: bool | None, b: bool | None, numbers: dict) -> Verdict:
    """``a and b`` in three-valued logic: False if either is False, None if either is
    undecided and neither False."""
    holds = False if (a is False or b is False) else (None if a is None or b is None else True)
    return _verdict(claim, holds, numbers)


#: the claims in order, as the sweep's columns ``claim_C1`` … ``claim_C7`` (and ``claim_C2w``)
#: use them
CLAIMS: dict[str, Callable[[Mapping], Verdict]] = {
    "C1": claim_C1, "C1r": claim_C1r, "C2": claim_C2, "C2w": claim_C2w, "C3": claim_C3,
    "C4": claim_C4, "C5": claim_C5, "C6": claim_C6, "C7": claim_C7,
}


#: claims judged from simulated runs: not testable where the engine stalled in a run
RUN_CLAIMS = ("C2", "C2w", "C3", "C4", "C5")


def judge(rec: Mapping) -> dict[str, Verdict]:
    """Every claim's verdict on a record (the run-based ones ``None`` where ``stalled``)."""
    out = {}
    for name, fn in CLAIMS.items():
        if name in RUN_CLAIMS and rec.get("stalled"):
            out[name] = Verdict(name, None, reason="the engine stalled in a run: the model "
                                "(29) is outside its domain")
        else:
            out[name] = fn(rec)
    return out


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a proportion ``k/n`` (95 % for ``z = 1.96``): how often a
    claim holds over the points of a sweep where it is testable.

    Parameters
    ----------
    k, n : int
        Points where the claim holds, points where it is testable (``0 <= k <= n``).
    z : float
        The normal quantile of the confidence level.

    Returns
    -------
    (low, high) : tuple of float
        Within [0, 1]; ``(nan, nan)`` for ``n = 0``.
    """
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def rejudge(row: Mapping) -> dict:
    """A stored row with its verdicts ``claim_C1`` … ``claim_C7`` judged again from its own
    numbers by today's rules (a complete study only; a failed point's verdicts stay ``None``).

    A stored sweep keeps the verdicts of the code that computed it; a chapter that reads it
    judges the stored numbers itself, so that a change of a rule (the undecided band, say)
    reaches every stored point.
    """
    out = dict(row)
    if row.get("ok") or row.get("plant_stable") is False:  # complete, or judged regionally
        out.update({f"claim_{k}": v.holds for k, v in judge(row).items()})
    return out
