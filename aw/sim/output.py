"""The traces of a simulation (:class:`aw.sim.traces.SimulationResult`) from the stacked states."""

from __future__ import annotations

import numpy as np

from aw.sim.model import LoopModel
from aw.sim.pwl import PWLSaturation
from aw.sim.traces import SimulationResult

__all__ = ["traces"]


def traces(model: LoopModel, Z: np.ndarray, R: np.ndarray, t: np.ndarray,
           labels: dict[str, list[str]]) -> SimulationResult:
    """Every signal of Fig. 1 / Fig. 4 / Fig. 5 at the samples ``t`` of the states ``Z``
    (N, n) and the reference ``R`` (N, p).

    Parameters
    ----------
    model : LoopModel
        The stacked loop the states belong to.
    Z : numpy.ndarray
        (N, n) stacked states ``[x_p; x_c; x_act; x_est]`` at the samples.
    R : numpy.ndarray
        (N, p) the reference at the samples.
    t : numpy.ndarray
        (N,) sample times in seconds.
    labels : dict of str to list of str
        Channel names, keys ``"y"`` (p names) and ``"u"`` (m names).

    Returns
    -------
    SimulationResult
        t, r, y, u_c, u_p (the saturation's output, before any dead time), x_c, x_p, and
        u_act (with an actuator) and u_hat (with an estimator), else ``None``.
    """
    n_p, n_c, n_a = model.n_p, model.n_c, model.n_a
    Xp = Z[:, :n_p]
    Xc = Z[:, n_p : n_p + n_c]
    if model.nonlinear is None:
        y = Xp @ model.Cp.T
    else:
        y = np.array([np.asarray(model.nonlinear.output(x), dtype=float) for x in Xp])
        y = y.reshape(Z.shape[0], model.p)
    u_c = Xc @ model.Cc.T + (R - y) @ model.Dc.T
    if model.F is not None:  # with L̃: u_c = N (ū + L̃ u_p), u_p from the algebraic loop
        u_c, u_act, u_p = _feedthrough_signals(model, Z, R, y, u_c)
    elif model.Ca is not None:
        Xa = Z[:, n_p + n_c : n_p + n_c + n_a]
        u_act = Xa @ model.Ca.T + u_c @ model.Da.T
        v = u_act
    else:
        u_act = None
        v = u_c
    if model.F is None:
        u_p = np.minimum(np.maximum(v, model.lower), model.upper)
    if model.Ce is not None:
        Xe = Z[:, n_p + n_c + n_a :]
        u_hat = Xe @ model.Ce.T + y @ model.De.T
    else:
        u_hat = None
    return SimulationResult(t=t, r=R.copy(), y=y, u_c=u_c, u_p=u_p, x_c=Xc.copy(),
                            u_act=u_act, u_hat=u_hat, labels=labels, x_p=Xp.copy())


def _feedthrough_signals(model: LoopModel, Z: np.ndarray, R: np.ndarray, y: np.ndarray,
                         u_bar: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """``(u_c, u_act, u_p)`` with the feedthrough L̃: the saturation input ``s = v + G u_p``
    (``v = Cv z + Dv (r − δy)``) solved exactly per sample, ``u_c = N (ū + L̃ u_p)``."""
    dy = y - Z[:, : model.n_p] @ model.Cp.T  # the output residual of a nonlinear plant
    V = Z @ model.Cv.T + (R - dy) @ model.Dv.T
    if model.G is None:
        u_p = np.minimum(np.maximum(V, model.lower), model.upper)
    else:
        solve = PWLSaturation(model.G, model.lower, model.upper)
        u_p = np.array([solve(v)[0] for v in V]).reshape(V.shape)
    assert model.N is not None and model.F is not None
    u_c = (u_bar + u_p @ model.F.T) @ model.N.T
    u_act = None
    if model.Ca is not None:
        Xa = Z[:, model.n_p + model.n_c : model.n_p + model.n_c + model.n_a]
        u_act = Xa @ model.Ca.T + u_c @ model.Da.T
    return u_c, u_act, u_p
