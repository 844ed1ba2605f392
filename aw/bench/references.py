"""The piecewise-linear reference profiles of Figures 7 and 8 (the parameter file's
``references``)."""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from aw.errors import AWInputError

__all__ = ["ReferenceProfile", "profile_names", "read_profile"]


@dataclass(frozen=True)
class ReferenceProfile:
    """A piecewise-linear reference r(t) = [T_S,ref (Nm), n_ref (rpm)].

    Breakpoints may repeat a time: that is a step (right-continuous). Calling the profile
    returns the scaled reference (2,) (or (N, 2) for an array of times); ``physical(t)`` the
    same in Nm and rpm. Before the first / after the last breakpoint the value is held.

    Attributes
    ----------
    name : str
        The profile's key in the parameter file.
    times : tuple of float
        Breakpoint times [s], non-decreasing.
    shaft_torque, speed : tuple of float
        The reference at the breakpoints [Nm], [rpm].
    duration : float
        Length of the run [s].
    y0 : tuple of float
        The operating point's outputs [T_S0 (Nm), n0 (rpm)] the scaled reference is taken
        around.
    y_range : tuple of float
        The output scaling ranges [Nm, rpm].
    description : str
        What the profile is for.
    """

    name: str
    times: tuple[float, ...]
    shaft_torque: tuple[float, ...]
    speed: tuple[float, ...]
    duration: float
    y0: tuple[float, float]
    y_range: tuple[float, float]
    description: str = ""
    #: the simulator may call the profile on an array of times (``aw.sim.integrator``)
    vectorized: ClassVar[bool] = True

    def _at(self, t: float) -> tuple[float, float]:
        times = self.times
        k = bisect.bisect_right(times, t) - 1
        if k < 0:
            return self.shaft_torque[0], self.speed[0]
        if k >= len(times) - 1:
            return self.shaft_torque[-1], self.speed[-1]
        f = (t - times[k]) / (times[k + 1] - times[k])  # > 0 span: bisect_right skips steps
        return (self.shaft_torque[k] + f * (self.shaft_torque[k + 1] - self.shaft_torque[k]),
                self.speed[k] + f * (self.speed[k + 1] - self.speed[k]))

    def _at_array(self, t: np.ndarray) -> np.ndarray:
        """``_at`` of every time at once: the same segment (``searchsorted`` on the right is
        ``bisect_right``) and the same arithmetic, elementwise, so the same IEEE results."""
        times = np.asarray(self.times)
        ys = np.column_stack([self.shaft_torque, self.speed])
        k = np.searchsorted(times, t, side="right") - 1
        out = np.empty((t.size, 2))
        before, after = k < 0, k >= len(times) - 1
        out[before] = ys[0]
        out[after] = ys[-1]
        mid = ~(before | after)
        km, tm = k[mid], t[mid]
        f = (tm - times[km]) / (times[km + 1] - times[km])
        out[mid] = ys[km] + f[:, None] * (ys[km + 1] - ys[km])
        return out

    def physical(self, t: float | np.ndarray) -> np.ndarray:
        """The reference in physical units.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s) [s].

        Returns
        -------
        numpy.ndarray
            [T_S,ref (Nm), n_ref (rpm)]: (2,), or (N, 2) for an array of times.
        """
        if np.ndim(t) == 0:
            return np.array(self._at(float(t)))
        return self._at_array(np.asarray(t, dtype=float).ravel())

    def scaled(self, t: float | np.ndarray) -> np.ndarray:
        """(r_phys − y0)/y_range, the reference in the controller's coordinates.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s) [s].

        Returns
        -------
        numpy.ndarray
            (2,), or (N, 2) for an array of times.
        """
        y0, yr = self.y0, self.y_range
        if np.ndim(t) == 0:
            T, n = self._at(float(t))
            return np.array([(T - y0[0]) / yr[0], (n - y0[1]) / yr[1]])
        return (self.physical(t) - np.array(y0)) / np.array(yr)

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """The scaled reference, ``scaled(t)``."""
        return self.scaled(t)


def _profiles(d: dict) -> dict:
    refs = d.get("references")
    profiles = refs.get("profiles") if isinstance(refs, dict) else None
    if not isinstance(profiles, dict):
        raise AWInputError("bench parameters: section 'references.profiles' is missing")
    return profiles


def profile_names(d: dict) -> tuple[str, ...]:
    """Names of the reference profiles of a parameter dict.

    Parameters
    ----------
    d : dict
        A parameter dict.

    Returns
    -------
    tuple of str
        E.g. ``("fig7", "fig8")``.
    """
    return tuple(_profiles(d).keys())


def read_profile(d: dict, name: str, y0: tuple[float, float],
                 y_range: tuple[float, float]) -> ReferenceProfile:
    """The named reference profile of a parameter dict.

    Parameters
    ----------
    d : dict
        A parameter dict.
    name : str
        One of ``profile_names(d)``.
    y0 : tuple of float
        Operating-point outputs [T_S0 (Nm), n0 (rpm)].
    y_range : tuple of float
        Output scaling ranges [Nm, rpm].

    Returns
    -------
    ReferenceProfile

    Raises
    ------
    AWInputError
        Unknown name, or malformed breakpoints.
    """
    profiles = _profiles(d)
    if name not in profiles:
        raise AWInputError(f"unknown reference profile {name!r}; known: {sorted(profiles)}")
    try:
        v = profiles[name]["value"]
        times = tuple(float(x) for x in v["t"])
        torque = tuple(float(x) for x in v["T_S"])
        speed = tuple(float(x) for x in v["n"])
        duration = float(v["duration"])
    except (KeyError, TypeError, ValueError):
        raise AWInputError(f"reference profile {name!r}: needs value.t, .T_S, .n and "
                           ".duration (numbers)") from None
    if not times or any(b < a for a, b in zip(times, times[1:], strict=False)) or \
            not (len(times) == len(torque) == len(speed)):
        raise AWInputError(f"reference profile {name!r}: breakpoints malformed")
    return ReferenceProfile(name=name, times=times, shaft_torque=torque, speed=speed,
                            duration=duration,
                            y0=(float(y0[0]), float(y0[1])),
                            y_range=(float(y_range[0]), float(y_range[1])),
                            description=profiles[name].get("assumption", ""))
