"""Parsers of the command line's number lists (``--qc``, ``--rc``, ``--alpha``): one clear
line of bad input (``AWInputError``, exit 2) for anything else."""

from __future__ import annotations

import numpy as np

from aw.errors import AWInputError

__all__ = ["alpha_pair", "number_list"]


def number_list(text: str | None, what: str, count: int) -> np.ndarray | None:
    """``count`` finite numbers from a comma-separated list (one value: all alike).

    Parameters
    ----------
    text : str or None
        The option's text (``None``: not given).
    what : str
        The option's name, for the message.
    count : int
        How many values it needs.

    Returns
    -------
    numpy.ndarray or None
        (count,) the values; ``None`` when not given.

    Raises
    ------
    AWInputError
        Not numbers, the wrong count, or a non-finite value.
    """
    if text is None:
        return None
    try:
        vals = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise AWInputError(f"{what} must be comma-separated numbers, got '{text}'") from None
    if vals.size == 1:
        vals = np.full(count, vals[0])
    if vals.size != count:
        raise AWInputError(f"{what} needs {count} comma-separated values (or one for all), "
                           f"got {vals.size}")
    if not np.all(np.isfinite(vals)):
        raise AWInputError(f"{what} has a non-finite value")
    return vals


def alpha_pair(text: str | None) -> np.ndarray:
    """``--alpha α1,α2``: exactly two positive finite numbers (default 1,1).

    Parameters
    ----------
    text : str or None
        The option's text (``None``: not given).

    Returns
    -------
    numpy.ndarray
        (2,) α1, α2.

    Raises
    ------
    AWInputError
        Not two positive finite numbers.
    """
    if text is None:
        return np.array([1.0, 1.0])
    parts = text.split(",")
    try:
        vals = np.array([float(v) for v in parts])
    except ValueError:
        raise AWInputError(f"--alpha must be two comma-separated numbers α1,α2, got "
                           f"'{text}'") from None
    if vals.size != 2 or not np.all(np.isfinite(vals)) or np.any(vals <= 0):
        raise AWInputError(f"--alpha must be two positive finite numbers α1,α2, got '{text}'")
    return vals
