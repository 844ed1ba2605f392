"""Windup measures of a simulated run, computed once for the chapters, records and sweeps.

Windup is what the saturation does to a loop whose controller keeps integrating while its
command is not applied. It is measured against the *unconstrained* reference — the same loop
with no limit anywhere on its input path (``Study.simulate(..., saturated=False)``) — by the
quantities of the anti-windup literature (Zaccarian & Teel; Turner & Postlethwaite):

* ``iae``: ∫|r − y| dt per output;
* ``deviation``: ∫|y − y_unc| dt per output, the departure from the unconstrained response
  (the performance measure that anti-windup synthesis minimises);
* ``recovery``: ∫|r − y| dt per output after the last reference change;
* ``saturation_s``: the time each actuator's command is clipped;
* ``overshoot``: how far each output leaves the envelope of its reference (max r … min r);
* ``diverged``: a non-finite sample.

The premise of the claims about anti-windup (``windup_present``): windup is present on a
scenario when the saturated loop without anti-windup tracks at least ``WINDUP_RATIO`` times
worse than the unconstrained loop in some output (IAE), and some actuator is saturated for at
least ``WINDUP_SATURATION_S``. Both thresholds are physical, fixed before any claim was
judged: an IAE half again the unconstrained one is a loss a bench engineer sees in the trace,
not a rounding of the comparison; 0.5 s is longer than the closed-loop time constants of the
bench family (bandwidths of 3–10 rad/s) and than the pedal's dead time and lag, so the
controller's states have time to wind up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aw.sim.traces import SimulationResult
from aw.study.oscillation import last_reference_change

__all__ = ["WINDUP_RATIO", "WINDUP_SATURATION_S", "RunMeasures", "measure", "saturated",
           "saturation_seconds", "saturation_switches", "windup_present"]

#: premise: the no-AW IAE at least this multiple of the unconstrained IAE in some output.
WINDUP_RATIO = 1.5
#: premise: some actuator saturated at least this long [s].
WINDUP_SATURATION_S = 0.5


@dataclass(frozen=True)
class RunMeasures:
    """The windup measures of one run (scaled output units · s unless stated).

    Attributes
    ----------
    iae : numpy.ndarray
        (p,) ∫|r − y| dt.
    deviation : numpy.ndarray or None
        (p,) ∫|y − y_unc| dt against the unconstrained run (``None`` without one).
    recovery : numpy.ndarray
        (p,) ∫|r − y| dt from the last reference change on.
    saturation_s : numpy.ndarray
        (m,) time each actuator's command is clipped [s].
    overshoot : numpy.ndarray
        (p,) largest distance of y outside [min r, max r] (0 inside).
    diverged : bool
        A sample of y is not finite.
    """

    iae: np.ndarray
    deviation: np.ndarray | None
    recovery: np.ndarray
    saturation_s: np.ndarray
    overshoot: np.ndarray
    diverged: bool


def _integral(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.trapezoid(np.abs(x), t, axis=0)


def saturated(run: SimulationResult) -> np.ndarray:
    """Where each actuator's command (after the actuator dynamics, where there are any) is
    clipped by the saturation.

    Parameters
    ----------
    run : SimulationResult

    Returns
    -------
    numpy.ndarray
        (N, m) bool.
    """
    demand = run.u_act if run.u_act is not None else run.u_c
    return np.abs(demand - run.u_p) > 1e-9


def saturation_seconds(run: SimulationResult) -> np.ndarray:
    """Time each actuator's command (after the actuator dynamics, where there are any) is
    clipped by the saturation [s].

    Parameters
    ----------
    run : SimulationResult

    Returns
    -------
    numpy.ndarray
        (m,) seconds.
    """
    dt = float(run.t[1] - run.t[0])
    return np.sum(saturated(run), axis=0) * dt


def saturation_switches(run: SimulationResult, last: float) -> int:
    """How often the saturation switches on or off, in any actuator, over the last ``last``
    seconds of ``run``: a limit cycle *through* the saturation keeps switching it; an
    oscillation of the unsaturated loop does not switch it at all.

    Parameters
    ----------
    run : SimulationResult
    last : float
        Length of the tail [s].

    Returns
    -------
    int
    """
    tail = saturated(run)[run.t >= run.t[-1] - last]
    return int(np.sum(tail[1:] != tail[:-1]))


def measure(run: SimulationResult, unconstrained: SimulationResult | None = None,
            ) -> RunMeasures:
    """The windup measures of ``run``, against ``unconstrained`` where given.

    Parameters
    ----------
    run : SimulationResult
        A simulated run.
    unconstrained : SimulationResult, optional
        The unconstrained run of the same scenario, on the same time grid.

    Returns
    -------
    RunMeasures

    Raises
    ------
    ValueError
        The two runs have different time grids.
    """
    t, y, r = run.t, run.y, run.r
    finite = bool(np.all(np.isfinite(y)))
    deviation = None
    if unconstrained is not None:
        if unconstrained.t.shape != t.shape or not np.allclose(unconstrained.t, t):
            raise ValueError("the unconstrained run has another time grid")
        deviation = _integral(t, y - unconstrained.y)
    t_last = last_reference_change(t, r)
    tail = t >= t_last
    recovery = _integral(t[tail], (r - y)[tail]) if tail.sum() > 1 else np.zeros(y.shape[1])
    above = np.max(y - r.max(axis=0), axis=0)
    below = np.max(r.min(axis=0) - y, axis=0)
    overshoot = np.maximum(np.maximum(above, below), 0.0)
    return RunMeasures(_integral(t, r - y), deviation, recovery, saturation_seconds(run),
                       overshoot, not finite)


def windup_present(no_aw: RunMeasures, unconstrained: RunMeasures) -> bool:
    """The premise of the anti-windup claims: the run without anti-windup winds up.

    Parameters
    ----------
    no_aw : RunMeasures
        The saturated run without anti-windup (L = 0).
    unconstrained : RunMeasures
        The unconstrained run of the same scenario.

    Returns
    -------
    bool
        IAE(no AW) ≥ ``WINDUP_RATIO`` · IAE(unconstrained) in some output, and some actuator
        saturated ≥ ``WINDUP_SATURATION_S``; a diverged run without AW counts as windup
        when it saturates that long.
    """
    saturates = bool(np.max(no_aw.saturation_s) >= WINDUP_SATURATION_S)
    if no_aw.diverged:
        return saturates
    return saturates and bool(np.any(no_aw.iae >= WINDUP_RATIO * unconstrained.iae))
