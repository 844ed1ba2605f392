"""The operating point (trim) of eq. (29) at the requested engine speed and shaft torque."""

from __future__ import annotations

import numpy as np

from aw.bench.model import OperatingPoint, PhysicalBench
from aw.bench.parameters import RPM_PER_RAD_S, BenchParameters
from aw.bench.torque_map import TorqueMap
from aw.errors import AWInputError

__all__ = ["OperatingPoint", "solve_trim"]


def solve_trim(params: BenchParameters, tmap: TorqueMap) -> OperatingPoint:
    """Solve the trim of eq. (29) for α0, T_D0 and all states at ``params``' operating point.

    The map is affine in α along a speed line (bilinear interpolant of an affine rule), so α0
    is found exactly by locating the pedal cell where T_E,Stat(n0, ·) crosses T_S0.

    Parameters
    ----------
    params : BenchParameters
        Requested speed ``n0_rpm`` and shaft torque ``T_S0``, shaft stiffness, limits.
    tmap : TorqueMap
        The static engine map.

    Returns
    -------
    OperatingPoint

    Raises
    ------
    AWInputError
        T_S0 is not reachable at n0 strictly inside the pedal range, or T_D0 = T_S0 is
        outside the dyno limits.
    """
    p = params
    n0, ts0 = p.n0_rpm, p.T_S0
    vals = [tmap(n0, a) for a in tmap.pedals]
    alpha0 = None
    for k in range(len(vals) - 1):
        if vals[k] <= ts0 <= vals[k + 1] and vals[k + 1] > vals[k]:
            frac = (ts0 - vals[k]) / (vals[k + 1] - vals[k])
            alpha0 = float(tmap.pedals[k] + frac * (tmap.pedals[k + 1] - tmap.pedals[k]))
            break
    if alpha0 is None or not (p.alpha_min < alpha0 < p.alpha_max):
        raise AWInputError(
            f"operating point: T_S0 = {ts0} Nm is not reachable at {n0} rpm "
            f"(map range {min(vals):.1f} .. {max(vals):.1f} Nm)")
    if not (p.T_D_min < ts0 < p.T_D_max):
        raise AWInputError(f"operating point: T_D0 = {ts0} Nm outside the dyno limits")
    w0 = n0 / RPM_PER_RAD_S
    x = np.array([ts0 / p.c, w0, w0, ts0, alpha0, 0.0, ts0, 0.0])
    u = np.array([alpha0, ts0])
    plant = PhysicalBench(p, tmap)
    residual = float(np.max(np.abs(plant.derivative(x, u))))
    return OperatingPoint(x=x, u=u, y=plant.output(x), residual=residual)
