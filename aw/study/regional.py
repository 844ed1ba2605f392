"""A certified region of attraction checked by simulation: the basin of the saturated loop on
a 2-D slice, and trajectories started on the region's boundary.

The region ``E(P) = {ξ : ξᵀPξ ≤ 1}`` of ``aw.core.regional`` is certified for the loop of
eq. (9) with the saturation (the linear plant of SYSTEM.json, not a nonlinear bench). Two
checks by simulation of that loop, from a plant state ``x_p = a e_i + b e_j`` on the slice
spanned by two plant-state axes (controller state 0, reference 0):

* ``basin_slice``: on a grid of (a, b), whether the trajectory converges to the origin —
  the simulated basin, which must contain the slice of E(P) and may be larger;
* ``boundary_runs``: trajectories from points on the boundary of the slice of E(P), where
  ``V = ξᵀPξ`` must not increase and must decay, and some of which pass through the
  saturation (a region inside the linear zone would certify nothing the linear loop does
  not).

A run *converges* when ``max |ξ(T)| ≤ CONVERGED · max(|ξ(0)|)`` and *diverges* when
``max |ξ(T)| ≥ max(|ξ(0)|)`` or a signal becomes non-finite (the exponentially unstable
plant mode, once the input saturates, grows without bound); anything between is
*undecided* and counted as such.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from aw.core.lmi import SolverOptions
from aw.core.loop import AWLoop
from aw.core.regional import reference_amplitude, regional_analysis, regional_design
from aw.errors import AWInputError, LMIInfeasibleError
from aw.io import loop_from_system
from aw.sim import simulate

__all__ = ["CONVERGED", "REGIONAL_OBJECTIVE", "BoundaryRun", "basin_slice", "boundary_runs",
           "read_regional_bench", "reference_peak", "regional_record", "slice_ellipse"]

#: a run has converged when its state has shrunk by this factor (of its largest entry)
CONVERGED = 1e-3
#: the size measure of the sweep's regions: the plant-state axes (the box of the bench's 11
#: plant states has 2¹¹ vertices)
REGIONAL_OBJECTIVE = "axes"


def _start(loop: AWLoop, axes: tuple[int, int], a: float, b: float) -> np.ndarray:
    x0 = np.zeros(loop.n_plant)
    x0[axes[0]], x0[axes[1]] = a, b
    return x0


def _check_axes(loop: AWLoop, axes: tuple[int, int]) -> tuple[int, int]:
    i, j = (int(v) for v in axes)
    if not (0 <= i < loop.n_plant and 0 <= j < loop.n_plant and i != j):
        raise AWInputError(f"axes must be two different plant-state indices below {loop.n_plant}, "
                           f"got {tuple(axes)}")
    return i, j


def _verdict(run) -> int:
    """1 converged, −1 diverged, 0 undecided."""
    xi = np.hstack([run.x_p, run.x_c])
    start, end = np.abs(xi[0]).max(), np.abs(xi[-1]).max()
    if not np.all(np.isfinite(xi)) or end >= start:
        return -1
    return 1 if end <= CONVERGED * start else 0


def slice_ellipse(P: ArrayLike, axes: tuple[int, int]) -> np.ndarray:
    """The slice of E(P) on the plane of two state axes (the other states 0).

    Parameters
    ----------
    P : array_like
        (n, n) the region's matrix, ξ = [x_plant; x_controller].
    axes : tuple of int
        The two state indices (i, j).

    Returns
    -------
    numpy.ndarray
        (2, 2) ``P_s``: the slice is ``{(a, b) : [a b] P_s [a b]ᵀ ≤ 1}``.

    Examples
    --------
    >>> slice_ellipse(np.diag([1.0, 4.0, 9.0]), (0, 2))
    array([[1., 0.],
           [0., 9.]])
    """
    P = np.asarray(P, dtype=float)
    idx = list(axes)
    return P[np.ix_(idx, idx)]


def basin_slice(loop: AWLoop, L: ArrayLike | None, axes: tuple[int, int], a: ArrayLike,
                b: ArrayLike, *, duration: float = 20.0) -> np.ndarray:
    """Simulated convergence of the saturated loop from each point of a grid on a slice.

    Parameters
    ----------
    loop : aw.core.loop.AWLoop
        The loop of eq. (9) (an unstable plant allowed: ``stable_plant=False``).
    L : array_like or None
        The AW gain (``None``: no AW).
    axes : tuple of int
        Two plant-state indices (i, j): the start is ``x_p = a e_i + b e_j``.
    a, b : array_like
        The grid's values along each axis (1-D).
    duration : float, optional
        Simulated time in seconds (default 20 s).

    Returns
    -------
    numpy.ndarray
        (len(b), len(a)) integers: 1 converged, −1 diverged, 0 undecided (module
        docstring); the origin counts as converged.

    Raises
    ------
    AWInputError
        Axes that are not two different plant-state indices.
    """
    axes = _check_axes(loop, axes)
    a, b = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    out = np.ones((b.size, a.size), dtype=int)
    zero = np.zeros(loop.p)
    for k, bk in enumerate(b):
        for i, ai in enumerate(a):
            if ai == 0.0 and bk == 0.0:
                continue
            run = simulate(loop, L, reference=zero, duration=duration,
                           x0_plant=_start(loop, axes, ai, bk))
            out[k, i] = _verdict(run)
    return out


@dataclass(frozen=True)
class BoundaryRun:
    """A trajectory started on the boundary of the slice of E(P).

    Attributes
    ----------
    start : tuple of float
        (a, b) on the slice, ``V(0) = 1`` up to the factor asked for.
    V0, V_end : float
        ``ξᵀPξ`` at the start and at the end.
    max_increase : float
        The largest increase of V between two samples, relative to V(0) (≤ 0: V never
        increases).
    saturated_s : float
        Time with some channel saturated (``|u_c − u_p| > 1e-9``).
    converged : bool
        The run's verdict (module docstring) is "converged".
    """

    start: tuple[float, float]
    V0: float
    V_end: float
    max_increase: float
    saturated_s: float
    converged: bool


def boundary_runs(loop: AWLoop, L: ArrayLike | None, P: ArrayLike, axes: tuple[int, int], *,
                  count: int = 8, inside: float = 0.999, duration: float = 20.0,
                  ) -> list[BoundaryRun]:
    """Trajectories from ``count`` points on the boundary of the slice of E(P).

    Parameters
    ----------
    loop : aw.core.loop.AWLoop
        The loop the region is certified for.
    L : array_like or None
        The AW gain of the region.
    P : array_like
        (n, n) the region.
    axes : tuple of int
        Two plant-state indices: the slice.
    count : int, optional
        Points, at equal angles on the slice's boundary (default 8).
    inside : float, optional
        The start is scaled to ``V(0) = inside²`` (default 0.999: just inside).
    duration : float, optional
        Simulated time in seconds (default 20 s).

    Returns
    -------
    list of BoundaryRun

    Raises
    ------
    AWInputError
        Axes that are not two different plant-state indices, or ``count < 1``.
    """
    axes = _check_axes(loop, axes)
    if not (isinstance(count, int) and count >= 1):
        raise AWInputError(f"count must be a positive integer, got {count!r}")
    P = np.asarray(P, dtype=float)
    Ps = slice_ellipse(P, axes)
    zero = np.zeros(loop.p)
    runs = []
    for theta in np.arange(count) * 2.0 * np.pi / count:
        d = np.array([np.cos(theta), np.sin(theta)])
        s = inside / np.sqrt(d @ Ps @ d)
        a, b = s * d
        run = simulate(loop, L, reference=zero, duration=duration,
                       x0_plant=_start(loop, axes, a, b))
        xi = np.hstack([run.x_p, run.x_c])
        V = np.einsum("ij,jk,ik->i", xi, P, xi)
        sat = np.any(np.abs(run.u_c - run.u_p) > 1e-9, axis=1)
        dt = float(run.t[1] - run.t[0])
        runs.append(BoundaryRun((float(a), float(b)), float(V[0]), float(V[-1]),
                                float(np.max(np.diff(V)) / V[0]), float(sat.sum() * dt),
                                _verdict(run) == 1))
    return runs


def reference_peak(reference: Any, duration: float) -> float:
    """The largest ‖r(t)‖₂ of a reference over [0, duration]: at its breakpoints
    (``reference.times``, where it has them) and on a grid of 2001 times.

    Parameters
    ----------
    reference : callable
        ``r(t)`` called on an array of times (e.g. a ``ReferenceProfile``).
    duration : float
        The scenario's length [s].

    Returns
    -------
    float
    """
    times = np.unique(np.concatenate([np.asarray(getattr(reference, "times", ()), dtype=float),
                                      np.linspace(0.0, duration, 2001)]))
    times = times[(times >= 0.0) & (times <= duration)]
    return float(np.linalg.norm(np.atleast_2d(reference(times)), axis=1).max())


def regional_record(loop: AWLoop, reference: Any, duration: float,
                    options: SolverOptions | None = None) -> dict[str, Any]:
    """The regional part of a study record, for a loop whose plant is unstable at trim.

    The certified region of attraction without AW (L = 0) and with the gain designed for the
    region (``aw.core.regional``, objective ``REGIONAL_OBJECTIVE``), and for the regional
    gain the reference amplitude its region provably holds
    (``aw.core.regional.reference_amplitude``) against the scenario's largest ‖r(t)‖₂: the
    manoeuvre provably keeps the loop (9) with the saturation inside the region when the
    fraction ρ / max‖r‖ is at least 1.

    Parameters
    ----------
    loop : AWLoop
        The loop (9) of the bench at its (unstable) operating point.
    reference : callable
        The scenario's reference ``r(t)`` in the loop's coordinates; called on an array of
        times (a ``ReferenceProfile``, piecewise linear: its largest norm is at a breakpoint
        of ``reference.times``).
    duration : float
        The scenario's length [s].
    options : SolverOptions, optional
        Solver settings.

    Returns
    -------
    dict
        ``regional_beta_noAW``, ``regional_beta_AW`` (β along the plant-state axes),
        ``regional_verified_noAW``, ``regional_verified_AW``, ``regional_rho_AW`` (the
        certified amplitude, scaled units), ``regional_amplitude`` (the scenario's),
        ``regional_fraction_AW``, ``regional_inside_AW`` (fraction ≥ 1) and
        ``regional_error`` (``None``, or why a part is missing).
    """
    rec: dict[str, Any] = {"regional_error": None}
    amplitude = reference_peak(reference, duration)
    rec["regional_amplitude"] = amplitude
    try:
        none = regional_analysis(loop, None, objective=REGIONAL_OBJECTIVE, options=options)
        rec["regional_beta_noAW"] = none.beta
        rec["regional_verified_noAW"] = bool(none.certificate.verified)
        region = regional_design(loop, objective=REGIONAL_OBJECTIVE, options=options)
        rec["regional_beta_AW"] = region.beta
        rec["regional_verified_AW"] = bool(region.certificate.verified)
        amp = reference_amplitude(loop, region.P, region.L, options=options)
    except (AWInputError, LMIInfeasibleError, np.linalg.LinAlgError) as exc:
        rec["regional_error"] = f"{type(exc).__name__}: {exc}"[:300]
        return rec
    rec["regional_rho_AW"] = amp.rho
    rec["regional_fraction_AW"] = amp.rho / amplitude if amplitude > 0 else None
    rec["regional_inside_AW"] = bool(amplitude <= amp.rho)
    return rec


def read_regional_bench(path: str | os.PathLike) -> tuple[dict, AWLoop]:
    """The stored regions of a bench unstable at trim (``tools/regional_bench.py``) and the
    loop they are certified for, rebuilt from the stored SYSTEM.json: P is in that loop's
    coordinates (its H∞ controller's state coordinates are not unique to the last bit
    across BLAS kernels, so the loop is stored, not recomputed).

    Parameters
    ----------
    path : path
        The JSON file (``data/regional_bench.json``).

    Returns
    -------
    (dict, AWLoop)
        The file's content and the loop of its ``"system"``.
    """
    rec = json.loads(Path(path).read_text())
    return rec, loop_from_system(rec["system"], str(path), stable_plant=False)
