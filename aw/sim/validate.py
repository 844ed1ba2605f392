"""Argument checks of the simulator: each raises an :class:`aw.errors.AWInputError` (or its
``DimensionError`` / ``NonFiniteError`` subclasses) naming the offending quantity.

The checks are deliberately those of a general engine: ±inf saturation limits, unstable or
diverging loops and static controllers are accepted (``aw.core.loop.assemble_loop`` is where the
paper's assumptions are enforced).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import control
import numpy as np
from numpy.typing import ArrayLike

from aw.errors import AWInputError, DimensionError, NonFiniteError
from aw.sim.nonlinear import NonlinearPlant

__all__ = ["check_nonlinear", "delays", "feedthrough", "labels", "matrix", "positive", "reference",
           "saturation_limits", "statespace", "vector"]


def matrix(name: str, value: ArrayLike, shape: tuple[int, int]) -> np.ndarray:
    """``value`` as a finite float array of exactly ``shape`` (a scalar is a 1 × 1).

    Parameters
    ----------
    name : str
        The quantity's name in error messages.
    value : array_like
        The matrix.
    shape : tuple of int
        The required ``(rows, columns)``.

    Returns
    -------
    numpy.ndarray
        ``value`` as floats, of shape ``shape``.

    Raises
    ------
    DimensionError
        The shape is not ``shape``.
    NonFiniteError
        An entry is NaN or infinite.

    Examples
    --------
    >>> matrix("L", 2.0, (1, 1))
    array([[2.]])
    """
    a = np.asarray(value, dtype=float)
    if a.ndim == 0 and shape == (1, 1):
        a = a.reshape(1, 1)
    if a.shape != shape:
        raise DimensionError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.isfinite(a).all():
        raise NonFiniteError(f"{name} contains NaN or infinite entries")
    return a


def vector(name: str, value: ArrayLike, n: int, *, allow_inf: bool = False) -> np.ndarray:
    """``value`` as a float vector of length ``n`` without NaN (and without ±inf unless
    ``allow_inf``); a scalar is accepted for ``n = 1``.

    Parameters
    ----------
    name : str
        The quantity's name in error messages.
    value : array_like
        The vector.
    n : int
        The required length.
    allow_inf : bool, default False
        Accept ±inf entries (saturation limits).

    Returns
    -------
    numpy.ndarray
        (n,) floats.

    Raises
    ------
    DimensionError
        The shape is not (n,) (or a scalar for ``n ≠ 1``).
    NonFiniteError
        An entry is NaN (or ±inf without ``allow_inf``).
    """
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        if n != 1:
            raise DimensionError(f"{name} must have length {n}, got a scalar")
        a = a.reshape(1)
    if a.shape != (n,):
        raise DimensionError(f"{name} must have shape ({n},), got {a.shape}")
    bad = np.isnan(a) if allow_inf else ~np.isfinite(a)
    if bad.any():
        what = "NaN" if allow_inf else "NaN or infinite"
        raise NonFiniteError(f"{name} contains {what} entries")
    return a


def positive(name: str, value: float) -> float:
    """``value`` as a finite float > 0.

    Parameters
    ----------
    name : str
        The quantity's name in error messages.
    value : float
        The number (anything ``float()`` accepts).

    Returns
    -------
    float
        ``float(value)``.

    Raises
    ------
    AWInputError
        ``value`` is not a number or is ≤ 0.
    NonFiniteError
        ``value`` is NaN or infinite.

    Examples
    --------
    >>> positive("dt", "0.01")
    0.01
    """
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise AWInputError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(x):
        raise NonFiniteError(f"{name} must be finite, got {x}")
    if x <= 0.0:
        raise AWInputError(f"{name} must be > 0, got {x}")
    return x


def statespace(name: str, sys: object) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The finite (A, B, C, D) of a continuous-time ``control.StateSpace``.

    Parameters
    ----------
    name : str
        The system's name in error messages (``"plant"``, ``"controller"``, …).
    sys : object
        The system; it must be a continuous-time ``control.StateSpace``.

    Returns
    -------
    tuple of numpy.ndarray
        ``(A, B, C, D)`` as float arrays.

    Raises
    ------
    AWInputError
        ``sys`` is not a ``control.StateSpace`` or is discrete-time.
    NonFiniteError
        A matrix has a NaN or infinite entry.
    """
    if not isinstance(sys, control.StateSpace):
        raise AWInputError(
            f"{name} must be a control.StateSpace (use control.ss(...)), got {type(sys).__name__}"
        )
    if not sys.isctime():
        raise AWInputError(f"{name} must be a continuous-time system, got dt = {sys.dt}")
    mats = tuple(np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    for label, M in zip("ABCD", mats, strict=True):
        if not np.isfinite(M).all():
            raise NonFiniteError(f"{name}.{label} contains NaN or infinite entries")
    return mats


def check_nonlinear(plant: NonlinearPlant, x0: np.ndarray) -> None:
    """Sizes of a nonlinear plant, and shapes and finiteness of f and h at ``(x0, u = 0)``.

    Parameters
    ----------
    plant : NonlinearPlant
        The plant; ``n_states`` must be an integer ≥ 0, ``n_inputs`` and ``n_outputs``
        integers ≥ 1.
    x0 : numpy.ndarray
        (n_states,) the state at which f and h are evaluated.

    Raises
    ------
    AWInputError
        A size is not a valid integer.
    DimensionError
        ``plant.derivative`` or ``plant.output`` returns the wrong shape.
    NonFiniteError
        f or h is not finite at ``(x0, 0)``.
    """
    for name in ("n_states", "n_inputs", "n_outputs"):
        v = getattr(plant, name)
        if not isinstance(v, (int, np.integer)) or v < (0 if name == "n_states" else 1):
            raise AWInputError(f"plant.{name} must be a positive integer, got {v!r}")
    f0 = np.asarray(plant.derivative(x0, np.zeros(plant.n_inputs)), dtype=float)
    if f0.shape != (plant.n_states,):
        raise DimensionError(
            f"plant.derivative must return shape ({plant.n_states},), got {f0.shape}"
        )
    h0 = np.asarray(plant.output(x0), dtype=float)
    if h0.shape != (plant.n_outputs,):
        raise DimensionError(f"plant.output must return shape ({plant.n_outputs},), got {h0.shape}")
    if not (np.isfinite(f0).all() and np.isfinite(h0).all()):
        raise NonFiniteError("plant.derivative or plant.output is not finite at x0")


def saturation_limits(saturation: tuple[ArrayLike, ArrayLike] | None, m: int,
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` of m channels (a scalar is broadcast, ±inf allowed); ``None`` gives
    ±inf. The limits must contain the operating point 0 and satisfy lower < upper: they
    may be asymmetric around it (book appendix, section app-signs).

    Parameters
    ----------
    saturation : tuple of array_like or None
        ``(lower, upper)``, each a scalar or a length-m vector; ``None``: no saturation.
    m : int
        Number of channels.

    Returns
    -------
    lower, upper : numpy.ndarray
        (m,) each, ``lower ≤ 0 ≤ upper`` and ``lower < upper``.

    Raises
    ------
    AWInputError
        Not a pair, limits that do not contain 0 or with ``lower ≥ upper``
        (``DimensionError``: wrong length; ``NonFiniteError``: NaN).

    Examples
    --------
    >>> saturation_limits((-1.0, [2.0, np.inf]), 2)
    (array([-1., -1.]), array([ 2., inf]))
    """
    if saturation is None:
        return np.full(m, -np.inf), np.full(m, np.inf)
    try:
        lo_raw, hi_raw = saturation
    except (TypeError, ValueError) as exc:
        raise AWInputError("saturation must be a pair (lower, upper) or None") from exc
    lower = _limit("saturation lower limit", lo_raw, m)
    upper = _limit("saturation upper limit", hi_raw, m)
    if np.any(lower > 0) or np.any(upper < 0):
        bad = np.flatnonzero((lower > 0) | (upper < 0))
        raise AWInputError(
            f"saturation limits must contain 0 (the operating point); channel(s) "
            f"{bad.tolist()} have lower {lower[bad].tolist()}, upper {upper[bad].tolist()}"
        )
    if np.any(lower >= upper):
        bad = np.flatnonzero(lower >= upper)
        raise AWInputError(f"saturation lower limit must be < upper limit on channel(s) "
                           f"{bad.tolist()}")
    return lower, upper


def _limit(name: str, value: ArrayLike, m: int) -> np.ndarray:
    """A vector of m saturation limits; a scalar is broadcast, ±inf allowed."""
    if np.ndim(value) == 0:
        value = np.full(m, value, dtype=float)
    return vector(name, value, m, allow_inf=True)


def delays(delay: ArrayLike | None, m: int) -> np.ndarray:
    """The (m,) input dead times (≥ 0, finite); ``None`` gives zeros.

    Parameters
    ----------
    delay : array_like or None
        Dead times in seconds, length m (a scalar for m = 1); ``None``: no delay.
    m : int
        Number of plant inputs.

    Returns
    -------
    numpy.ndarray
        (m,) dead times in seconds.

    Raises
    ------
    AWInputError
        A negative dead time (``DimensionError``: wrong length; ``NonFiniteError``: NaN or
        infinite).
    """
    if delay is None:
        return np.zeros(m)
    tau = vector("delay", delay, m)
    if np.any(tau < 0):
        raise AWInputError(f"delay must be >= 0, got {tau.tolist()}")
    return tau


def reference(value: Callable[[float], ArrayLike] | ArrayLike, p: int,
              ) -> tuple[Callable[[float], np.ndarray] | None, np.ndarray]:
    """``(r, r0)``: the reference as a callable returning a (p,) array (``None`` for a step)
    and its value at t = 0 (the step's value).

    Parameters
    ----------
    value : callable or array_like
        ``r(t)`` returning p values (a scalar for p = 1), or a (p,) step applied at t = 0.
    p : int
        Number of plant outputs.

    Returns
    -------
    r : callable or None
        ``r(t) -> (p,) numpy.ndarray`` (``value``, wrapped to return shape (1,) for a
        scalar-valued callable when p = 1), or ``None`` for a step.
    r0 : numpy.ndarray
        (p,) the reference at t = 0.

    Raises
    ------
    DimensionError
        The step or ``r(0)`` does not have p entries.
    NonFiniteError
        The step or ``r(0)`` has a NaN or infinite entry (later values are checked by
        ``aw.sim.simulate_system``).
    """
    if not callable(value):
        return None, vector("reference", value, p)
    ref0 = np.asarray(value(0.0), dtype=float)
    if ref0.ndim == 0 and p == 1:
        user_ref = value

        def ref(t: float) -> np.ndarray:
            return np.asarray(user_ref(t), dtype=float).reshape(1)

        ref0 = ref0.reshape(1)
    else:
        ref = value  # type: ignore[assignment]
    if ref0.shape != (p,):
        raise DimensionError(f"reference(t) must return shape ({p},), got {ref0.shape}")
    if not np.isfinite(ref0).all():
        raise NonFiniteError("reference(0) contains NaN or infinite entries")
    return ref, ref0


def labels(plant: object, p: int, m: int, given: dict[str, list[str]] | None,
           ) -> dict[str, list[str]]:
    """Channel names ``{"y": p names, "u": m names}``: ``given``, else the plant's labels,
    else ``y[i]`` / ``u[i]``.

    Parameters
    ----------
    plant : object
        The plant; its ``output_labels`` / ``input_labels`` are used when there are at
        least p / m of them.
    p : int
        Number of outputs.
    m : int
        Number of inputs.
    given : dict of str to list of str or None
        Names given by the caller, keys ``"y"`` and/or ``"u"``; they take precedence.

    Returns
    -------
    dict of str to list of str
        ``{"y": p names, "u": m names}``.

    Raises
    ------
    AWInputError
        ``given`` is not a dict or has a key other than ``"y"``, ``"u"``.
    DimensionError
        A given list has the wrong number of names.

    Examples
    --------
    >>> labels(None, 2, 1, {"u": ["pedal"]})
    {'y': ['y[0]', 'y[1]'], 'u': ['pedal']}
    """
    y_lab = list(getattr(plant, "output_labels", None) or [f"y[{i}]" for i in range(p)])
    u_lab = list(getattr(plant, "input_labels", None) or [f"u[{i}]" for i in range(m)])
    out = {"y": y_lab[:p] if len(y_lab) >= p else [f"y[{i}]" for i in range(p)],
           "u": u_lab[:m] if len(u_lab) >= m else [f"u[{i}]" for i in range(m)]}
    if given is not None:
        if not isinstance(given, dict):
            raise AWInputError("labels must be a dict with keys 'y' and/or 'u'")
        unknown = set(given) - {"y", "u"}
        if unknown:
            raise AWInputError(f"labels has unknown keys {sorted(unknown)} (allowed: 'y', 'u')")
        for key, size in (("y", p), ("u", m)):
            if key in given:
                names = [str(s) for s in given[key]]
                if len(names) != size:
                    raise DimensionError(f"labels['{key}'] must have {size} names, got "
                                         f"{len(names)}")
                out[key] = names
    return out


def feedthrough(value: ArrayLike, m: int) -> np.ndarray:
    """The feedthrough gain L̃ (m × m, finite), with ``I + L̃`` a P-matrix so that the
    algebraic loop through the saturation has exactly one solution
    (``aw.core.wellposed.check_well_posed``).

    Parameters
    ----------
    value : array_like
        L̃, (m, m).
    m : int
        Number of plant inputs.

    Returns
    -------
    numpy.ndarray
        (m, m) L̃ as floats.

    Raises
    ------
    AWInputError
        ``I + L̃`` is not a P-matrix (``DimensionError``: wrong shape;
        ``NonFiniteError``: NaN or infinite entries).
    """
    from aw.core.wellposed import check_well_posed

    return check_well_posed(matrix("L_tilde", value, (m, m)), m)
