"""The decentralised magnitude saturation of the plant input, with limits around the
operating point (book appendix, :ref:`app-signs`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from aw.core.linalg import as_vector
from aw.errors import AWInputError

__all__ = ["Saturation"]


@dataclass(frozen=True)
class Saturation:
    """Elementwise magnitude saturation ``sat(u)_i = min(max(u_i, lower_i), upper_i)``.

    The limits must contain 0 strictly (``lower < 0 < upper``): the dead-zone then lies in
    the sector [0, 1] whatever the asymmetry (book appendix, :ref:`app-signs`).
    """

    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def from_limits(cls, lower: ArrayLike, upper: ArrayLike, m: int) -> Saturation:
        """Validate and build from the two limit vectors for ``m`` inputs.

        Parameters
        ----------
        lower, upper : array_like
            (m,) the lower and upper limits of each input, ``lower < 0 < upper``
            (±inf allowed: a channel that never saturates on that side).
        m : int
            The number of plant inputs.

        Returns
        -------
        Saturation
            The validated limits as float vectors.

        Raises
        ------
        AWInputError
            A limit vector is not numeric, or a channel's limits do not contain 0 strictly.
        DimensionError
            A limit vector does not have ``m`` entries.
        NonFiniteError
            A limit is NaN.

        Examples
        --------
        >>> sat = Saturation.from_limits([-1.0, -2.0], [1.0, 0.5], 2)
        >>> sat(np.array([3.0, 3.0])).tolist()
        [1.0, 0.5]
        """
        lo = as_vector(lower, "saturation lower limit", m)
        hi = as_vector(upper, "saturation upper limit", m)
        for i in range(m):
            if not lo[i] < 0 < hi[i]:
                raise AWInputError(
                    f"saturation limits of input {i + 1} are [{lo[i]:g}, {hi[i]:g}]; they must "
                    "contain 0 strictly (lower < 0 < upper)"
                )
        return cls(lo, hi)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        return np.clip(u, self.lower, self.upper)
