"""Simulation of the observer-based anti-windup loop (eq. 2, Fig. 1, Fig. 4, Fig. 5).

* :func:`simulate` — the loop of an :class:`aw.core.loop.AWLoop` (the object the LMIs take) with
  an AW gain L, optionally on a nonlinear plant, with actuator dynamics, dead times or a
  UIO;
* :func:`simulate_system` — the general engine on separate parts (±inf limits, unstable
  parts, diverging loops).

Modules: ``validate`` (argument checks), ``model`` (the loop stacked into one linear model
with its nonlinear parts, and the default step), ``integrator`` (the exponential ETD2RK
scheme per saturation mode), ``output`` (the traces, an :class:`aw.sim.traces.SimulationResult`).
"""

from aw.sim.api import simulate, simulate_system
from aw.sim.traces import SimulationResult

__all__ = ["SimulationResult", "simulate", "simulate_system"]
