"""The interface a nonlinear plant offers to the simulator.

A plant is either a python-control ``StateSpace`` (D = 0) or any object with this shape,
e.g. the engine test bench of eq. (29) in scaled deviation coordinates (``aw.bench``).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class NonlinearPlant(Protocol):
    """ẋ = f(x, u), y = h(x): the plant P of Fig. 1 without a direct feedthrough.

    ``u`` is the plant input u_p (after the saturation and any input delay), ``y`` the
    measured output, both in the coordinates the controller works in.
    """

    n_states: int
    n_inputs: int
    n_outputs: int

    @property
    def x0(self) -> np.ndarray:
        """Initial state (the operating point for a deviation model)."""
        ...

    def derivative(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """f(x, u), the state derivative.

        Parameters
        ----------
        x : numpy.ndarray
            (n_states,) state.
        u : numpy.ndarray
            (n_inputs,) plant input u_p.

        Returns
        -------
        numpy.ndarray
            (n_states,) ẋ.
        """
        ...

    def output(self, x: np.ndarray) -> np.ndarray:
        """h(x), the measured output.

        Parameters
        ----------
        x : numpy.ndarray
            (n_states,) state.

        Returns
        -------
        numpy.ndarray
            (n_outputs,) y.
        """
        ...
