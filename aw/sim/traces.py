"""The result of a loop simulation: sampled traces of every signal of Fig. 1 / Fig. 4 / Fig. 5.

Shapes: ``t`` is (N,); every other array is (N, k) with one column per channel. Optional
signals are ``None`` when the simulated loop has no such signal.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class SimulationResult:
    """Traces of one simulation.

    Attributes
    ----------
    t : (N,) time in seconds.
    r : (N, p) reference.
    y : (N, p) plant output.
    u_c : (N, m) controller output u_c (input of the actuator dynamics, or of the saturation).
    u_p : (N, m) true plant input u_p = sat(.) (after the saturation).
    x_c : (N, n_c) controller states x̂_c of eq. (2).
    u_act : (N, m) output of the unmodelled actuator dynamics Δ_act u_c (eq. 31), the
        saturation's input, or ``None`` without actuator dynamics.
    u_hat : (N, m) estimate û_p used in the AW term in place of u_p (UIO, eq. 26), or ``None``.
    labels : names of the channels: keys ``"y"`` (p names) and ``"u"`` (m names).
    x_p : (N, n_p) plant states (of the linear plant, or of the nonlinear plant's model), or
        ``None`` where a result is built without them.
    """

    t: np.ndarray
    r: np.ndarray
    y: np.ndarray
    u_c: np.ndarray
    u_p: np.ndarray
    x_c: np.ndarray
    u_act: np.ndarray | None = None
    u_hat: np.ndarray | None = None
    labels: dict[str, list[str]] = field(default_factory=dict)
    x_p: np.ndarray | None = None
