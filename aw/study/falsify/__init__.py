"""Falsification of actuator certificates: random actuators inside and outside
a certified set, simulated in closed loop with the saturation.

A certificate says "every actuator Δ_act of this set keeps the saturated loop stable". It is
falsified by one actuator inside the set with which the simulated loop sustains an
oscillation or diverges (:func:`aw.study.oscillation.sustained_oscillation`, the package's one
oscillation test). Actuators drawn outside the set show how conservative the certificate is.

Modules
-------
* ``aw.study.falsify.actuators`` — :class:`Actuator`;
* ``aw.study.falsify.sets`` — the certified sets and :func:`sup_over_frequency`;
* ``aw.study.falsify.samplers`` — the samplers;
* ``aw.study.falsify.run`` — :func:`draw_actuators`, :func:`falsify`, :class:`Trial`,
  :class:`FalsificationResult`.

Everything public is re-exported here (``from aw.study.falsify import NormBall, falsify``).

Actuators
---------
:class:`Actuator` — diagonal, one SISO transfer function (num, den) per input channel
(coefficients highest power first), proper and stable, with the parameters it was drawn from.
It holds an ``aw.core.channels.Channels`` (``Actuator.system``: validation, frequency response,
deviation, JSON). ``Actuator.statespace()`` is a diagonal ``control.StateSpace``: a
second-order low-pass in the (output, rate) states of ``aw.bench.uncertainty`` (eq. 31
reproduces ``Bench.actuator_uncertainty`` exactly), anything else in the frequency-scaled,
balanced realisation of ``Channels``.

Sets (a predicate on each channel, evaluated on a dense frequency grid refined at its peaks)
---------------------------------------------------------------------------------------------
* :class:`NormBall` ``(γ)`` — ``|Δ_i(jω) − 1| < γ`` for all ω and every channel: Table I's
  ``‖Δ_act − I‖∞ < γ`` (eq. 15) for a diagonal actuator, whose σ̄ is the largest channel's.
  For γ ≤ 1 it holds no strictly proper actuator (``Δ(j∞) = 0``).
* :class:`WeightedSet` ``(weights, k)`` — ``|Δ_i(jω) − 1| ≤ k |W_i(jω)|``: the weighted
  multiplicative class ``Δ_act = I + W δ``, ``‖δ‖∞ ≤ k``.
* :class:`KnownActuator` — the single actuator (e.g. eq. 31).
* :class:`LowpassFamily` — second-order low-passes with unit DC gain, ω_n and ζ in a box
  (a parametric family, e.g. "around eq. 31").

Samplers (seeded by a ``numpy.random.Generator``; every channel drawn independently)
-------------------------------------------------------------------------------------
* :class:`LowpassSampler` — ``ω_n²/(s² + 2ζω_n s + ω_n²)``, ω_n log-uniform, ζ uniform;
* :class:`LagDelaySampler` — that low-pass × a first-order lag ``1/(τs + 1)`` × a Padé
  approximation (``control.pade``) of a dead time of a few ms;
* :class:`ProperSampler` — ``1 + γρF(s)``, F a random stable first/second-order system with
  ‖F‖∞ = 1 exactly, ρ uniform: proper, not strictly proper, ``‖Δ_i − 1‖∞ = γρ`` — the only
  kind inside a norm ball with γ ≤ 1.

Cost on the bench (2 shared cores): one Fig.-8 simulation takes 0.7 s with eq. (31) (1000
rad/s, step 1 ms), 0.3–0.5 s with actuator poles below ~300 rad/s, up to 4 s near 3000 rad/s.
The simulator's step is ``1/ρ`` (ρ the fastest eigenvalue modulus), so the default ranges keep
every actuator pole below ~3000 rad/s (step ≥ 0.33 ms): ω_n ≤ 3000 rad/s, lag time constants
≥ 0.5 ms (≤ 2000 rad/s), dead times ≥ 1.5 ms with a 2nd-order Padé (poles at √12/θ ≤ 2310
rad/s). ``Study.simulate`` takes no step, so this bound is the only cost control.

Running
-------
:func:`falsify` takes either a ``aw.study.Study`` and a design name, or any callable
``simulate(L, actuator_statespace) -> SimulationResult`` and the gain L (a cheap linear loop
in tests).
"""


from __future__ import annotations

from aw.study.falsify.actuators import Actuator
from aw.study.falsify.run import FalsificationResult, Trial, draw_actuators, falsify
from aw.study.falsify.samplers import (
    LagDelaySampler,
    LowpassSampler,
    PerChannelSampler,
    ProperSampler,
    Sampler,
)
from aw.study.falsify.sets import (
    DENSE_POINTS,
    ActuatorSet,
    KnownActuator,
    LowpassFamily,
    NormBall,
    WeightedSet,
    sup_over_frequency,
)

__all__ = [
    "DENSE_POINTS",
    "Actuator",
    "ActuatorSet",
    "FalsificationResult",
    "KnownActuator",
    "LagDelaySampler",
    "LowpassFamily",
    "LowpassSampler",
    "NormBall",
    "PerChannelSampler",
    "ProperSampler",
    "Sampler",
    "Trial",
    "WeightedSet",
    "draw_actuators",
    "falsify",
    "sup_over_frequency",
]
