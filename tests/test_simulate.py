"""Tests of the simulator (aw.sim.simulate_system, aw.sim.simulate) against independent
references.

The references are written here from the loop equations (eq. 2 with AW, Fig. 4 actuator,
eq. 26 UIO), not from aw.sim's internals:

* saturating loops: ``scipy.integrate.solve_ivp`` (LSODA, rtol 1e-10, atol 1e-12, small
  ``max_step``) on the stacked right-hand side;
* input delay: the same right-hand side solved by the *method of steps* — on each interval
  of one dead time, the delayed input u_p(t − τ) is sat(·) of the dense-output state of the
  intervals already solved (Padé-free and exact up to the solver tolerance);
* unconstrained loops: ``control.feedback`` / ``control.interconnect`` with
  ``control.forced_response``.

The error measure of a signal is max |sim − ref| / (max ref − min ref), per channel.
"""

from __future__ import annotations

import bisect

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from aw.core.loop import assemble_loop
from aw.errors import AWInputError, DimensionError, NonFiniteError
from aw.examples import thirty_state_loop
from aw.sim import simulate, simulate_system
from aw.sim.traces import SimulationResult

TOL = 1e-3  # the brief's requirement, relative to each signal's range

# --------------------------------------------------------------------------- the loop

AP = np.array([[-1.0, 0.5, 0, 0], [0, -2.0, 0, 0], [0, 0, -1.5, 0.3], [0.4, 0, 0, -3.0]])
BP = np.array([[0, 0], [4.0, 0.8], [0, 0], [0.5, 12.0]])
CP = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
KP = np.diag([0.8, 0.6])
KI = np.diag([2.0, 1.5])
L_AW = np.array([[2.0, 0.3], [-0.2, 1.5]])
LOWER = np.array([-0.5, -1.2])
UPPER = np.array([1.5, 0.7])
R_STEP = np.array([1.0, -0.8])


def plant() -> control.StateSpace:
    """Two coupled lags, 2 inputs, 2 outputs, DC gain [[1, 0.2], [0.06, 0.81]]."""
    return control.ss(AP, BP, CP, np.zeros((2, 2)))


def pi_controller() -> control.StateSpace:
    """Decentralised PI: ẋ_c = K_I e, u_c = x_c + K_P e (integral action)."""
    return control.ss(np.zeros((2, 2)), KI, np.eye(2), KP)


def actuator31() -> control.StateSpace:
    """Eq. (31): ω_n = 500 and 1000 rad/s, ζ = 0.4, unit DC gain."""

    def lowpass(w: float) -> control.StateSpace:
        return control.ss(np.array([[0.0, 1.0], [-w * w, -0.8 * w]]), [[0.0], [w * w]],
                          [[1.0, 0.0]], [[0.0]])

    return control.append(lowpass(500.0), lowpass(1000.0))


def uio() -> control.StateSpace:
    """UIO of eqs. (25)-(26): observer of [x_p; u_p] with u̇_p = 0, output û_p."""
    n, m = BP.shape
    A_ext = np.block([[AP, BP], [np.zeros((m, n)), np.zeros((m, m))]])
    C_ext = np.hstack([CP, np.zeros((2, m))])
    poles = [-6.0, -7.0, -8.0, -9.0, -10.0, -11.0]
    L_uio = control.place(A_ext.T, C_ext.T, poles).T
    C_up = np.hstack([np.zeros((m, n)), np.eye(m)])
    return control.ss(A_ext - L_uio @ C_ext, L_uio, C_up, np.zeros((m, 2)))


# ------------------------------------------------------------ independent reference


class Reference:
    """Right-hand side of the loop written directly from the signal equations."""

    def __init__(self, *, actuator=None, estimator=None, L=None, lower=LOWER, upper=UPPER,
                 reference=R_STEP, Ap=AP, Bp=BP, Cp=CP, Kp=KP, Ki=KI):
        self.Ap, self.Bp, self.Cp = Ap, Bp, Cp
        self.Kp, self.Ki = Kp, Ki
        self.L = np.zeros((2, 2)) if L is None else L
        self.act = actuator
        self.est = estimator
        self.lower, self.upper = lower, upper
        self.reference = reference
        self.sizes = [Ap.shape[0], 2, 0 if actuator is None else actuator.nstates,
                      0 if estimator is None else estimator.nstates]
        self.n = sum(self.sizes)

    clip: tuple[float, float] | None = None  # evaluate r inside [a, b) while solving

    def r(self, t: float) -> np.ndarray:
        if not callable(self.reference):
            return self.reference
        if self.clip is not None:
            t = min(max(t, self.clip[0]), self.clip[1])
        return self.reference(t)

    def split(self, x: np.ndarray):
        i = np.cumsum([0, *self.sizes])
        return [x[i[k] : i[k + 1]] for k in range(4)]

    def signals(self, t: float, x: np.ndarray) -> dict[str, np.ndarray]:
        xp, xc, xa, xe = self.split(x)
        y = self.Cp @ xp
        e = self.r(t) - y
        u_c = xc + self.Kp @ e
        if self.act is not None:
            u_act = self.act.C @ xa + self.act.D @ u_c
        else:
            u_act = u_c
        u_p = np.clip(u_act, self.lower, self.upper)
        out = {"y": y, "e": e, "u_c": u_c, "u_act": u_act, "u_p": u_p, "x_c": xc}
        if self.est is not None:
            out["u_hat"] = self.est.C @ xe + self.est.D @ y
        return out

    def rhs(self, t: float, x: np.ndarray, u_plant: np.ndarray | None = None) -> np.ndarray:
        s = self.signals(t, x)
        xp, xc, xa, xe = self.split(x)
        up = s["u_p"] if u_plant is None else u_plant
        u_fb = s["u_hat"] if self.est is not None else s["u_p"]
        parts = [self.Ap @ xp + self.Bp @ up, self.Ki @ s["e"] + self.L @ (u_fb - s["u_c"])]
        if self.act is not None:
            parts.append(self.act.A @ xa + self.act.B @ s["u_c"])
        if self.est is not None:
            parts.append(self.est.A @ xe + self.est.B @ s["y"])
        return np.concatenate(parts)

    def traces(self, t: np.ndarray, X: np.ndarray) -> dict[str, np.ndarray]:
        sig = [self.signals(ti, xi) for ti, xi in zip(t, X, strict=True)]
        return {k: np.array([s[k] for s in sig]) for k in sig[0]}

    def solve(self, t_eval: np.ndarray, max_step: float = 1e-3,
              breaks: tuple[float, ...] = ()) -> dict[str, np.ndarray]:
        """LSODA on [0, T], restarted at the reference's discontinuities ``breaks``."""
        edges = [0.0, *breaks, float(t_eval[-1])]
        x0 = np.zeros(self.n)
        X = np.empty((t_eval.size, self.n))
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            last = b == edges[-1]
            sel = (t_eval >= a) & ((t_eval <= b) if last else (t_eval < b))
            self.clip = (a, b if last else float(np.nextafter(b, a)))
            sol = solve_ivp(self.rhs, (a, b), x0, method="LSODA", dense_output=True,
                            rtol=1e-10, atol=1e-12, max_step=max_step)
            self.clip = None
            assert sol.success, sol.message
            X[sel] = sol.sol(t_eval[sel]).T
            x0 = sol.y[:, -1]
        return self.traces(t_eval, X)

    def solve_delayed(self, t_eval: np.ndarray, tau: np.ndarray,
                      max_step: float = 1e-3) -> dict[str, np.ndarray]:
        """Method of steps: on [kτ, (k+1)τ] the delayed input comes from earlier dense output."""
        tau_min = float(np.min(tau[tau > 0]))
        segments: list = []

        starts: list[float] = []

        def u_p_at(s: float) -> np.ndarray:
            if s <= 0:  # at rest before t = 0 (left limit at s = 0)
                return np.zeros(2)
            i = bisect.bisect_right(starts, s) - 1
            t0, t1, sol = segments[i]
            assert s <= t1 + 1e-12, "delayed time not yet solved"
            return self.signals(s, sol(min(s, t1)))["u_p"]

        def rhs(t: float, x: np.ndarray) -> np.ndarray:
            u_now = self.signals(t, x)["u_p"]
            u_plant = np.array([u_now[i] if tau[i] == 0 else u_p_at(t - tau[i])[i]
                                for i in range(2)])
            return self.rhs(t, x, u_plant)

        T = t_eval[-1]
        x0 = np.zeros(self.n)
        t0 = 0.0
        while t0 < T - 1e-12:
            t1 = min(t0 + tau_min, T)
            sol = solve_ivp(rhs, (t0, t1), x0, method="LSODA", dense_output=True,
                            rtol=1e-10, atol=1e-12, max_step=max_step)
            assert sol.success, sol.message
            segments.append((t0, t1, sol.sol))
            starts.append(t0)
            x0 = sol.y[:, -1]
            t0 = t1
        X = np.array([segments[bisect.bisect_right(starts, ti) - 1][2](ti) for ti in t_eval])
        return self.traces(t_eval, X)


def rel_errors(res: SimulationResult, ref: dict[str, np.ndarray]) -> dict[str, float]:
    """Largest per-channel max |error| / range over each signal present in both."""
    out = {}
    for name in ("y", "u_c", "u_p", "x_c", "u_act", "u_hat"):
        sim = getattr(res, name)
        if sim is None or name not in ref:
            continue
        rng = np.ptp(ref[name], axis=0)
        err = np.max(np.abs(sim - ref[name]), axis=0)
        out[name] = float(np.max(err / np.maximum(rng, 1e-12)))
    return out


def assert_saturates(res: SimulationResult, signal: np.ndarray) -> None:
    """The scenario must really hit both kinds of limits to test anything."""
    assert np.any(signal > UPPER + 1e-3) and np.any(signal < LOWER - 1e-3)


# ----------------------------------------------------------------------- accuracy


def test_saturating_with_actuator31_and_L_matches_solve_ivp():
    T = 4.0
    res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                          duration=T, L=L_AW, actuator=actuator31(), output_dt=1e-3)
    ref = Reference(actuator=actuator31(), L=L_AW).solve(res.t)
    err = rel_errors(res, ref)
    print("actuator + L:", err)
    assert set(err) == {"y", "u_c", "u_p", "x_c", "u_act"}
    assert max(err.values()) < TOL, err
    assert np.any(res.u_act[:, 0] > UPPER[0] + 1e-3)
    assert np.any(res.u_act[:, 1] < LOWER[1] - 1e-3)


def test_a_switch_inside_a_step_is_located():
    """A linear loop without dead time is integrated exactly, switches included: the steps in
    which a channel enters or leaves its limit are split at the switch (``located_step``),
    so a 20 ms step — 10 to 20 times the actuator's time constants — agrees with solve_ivp
    to its own accuracy (measured: 1.4e-10 of the range), where the plain corrector's O(h²)
    error per switch left 1.3e-4."""
    T = 4.0
    res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                          duration=T, L=L_AW, actuator=actuator31(), dt=2e-2, output_dt=2e-2)
    ref = Reference(actuator=actuator31(), L=L_AW).solve(res.t)
    err = rel_errors(res, ref)
    assert_saturates(res, res.u_act)
    assert max(err.values()) < 1e-8, err


def test_time_varying_reference_both_limits_matches_solve_ivp():
    def r(t: float) -> np.ndarray:
        return np.array([1.0 * (t < 3.0) - 0.5 * (t >= 3.0) + 0.2 * np.sin(3 * t),
                         -0.8 * (t < 3.0) + 0.8 * (t >= 3.0)])

    T = 6.0
    res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=r, duration=T,
                          L=L_AW, actuator=actuator31(), output_dt=1e-3)
    ref = Reference(actuator=actuator31(), L=L_AW, reference=r).solve(res.t, breaks=(3.0,))
    err = rel_errors(res, ref)
    print("time-varying r:", err)
    assert_saturates(res, res.u_act)
    assert max(err.values()) < TOL, err


def test_estimator_matches_solve_ivp():
    T = 4.0
    est = uio()
    res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                          duration=T, L=L_AW, actuator=actuator31(), estimator=est,
                          output_dt=1e-3)
    assert res.u_hat is not None and res.u_hat.shape == (res.t.size, 2)
    ref = Reference(actuator=actuator31(), estimator=est, L=L_AW).solve(res.t)
    err = rel_errors(res, ref)
    print("estimator:", err)
    assert "u_hat" in err
    assert max(err.values()) < TOL, err


def test_estimator_without_actuator_matches_solve_ivp():
    T = 3.0
    est = uio()
    res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                          duration=T, L=L_AW, estimator=est, output_dt=1e-3)
    ref = Reference(estimator=est, L=L_AW).solve(res.t)
    err = rel_errors(res, ref)
    assert max(err.values()) < TOL, err


def test_a_vectorized_reference_is_sampled_at_the_same_times():
    """A reference that declares ``vectorized`` is evaluated on the whole step grid at once;
    the run is the same, bit for bit, as with the same function called step by step."""
    def r(t):
        t = np.asarray(t, dtype=float)
        # arithmetic only (no sin: numpy may take another SIMD path for arrays)
        out = np.stack([1.0 * (t < 3.0) - 0.5 * (t >= 3.0) + 0.2 * t * (6.0 - t) / 9.0,
                        -0.8 * (t < 3.0) + 0.8 * (t >= 3.0)], axis=-1)
        return out

    r.vectorized = True
    kw = dict(duration=6.0, L=L_AW, actuator=actuator31(), output_dt=1e-3)
    fast = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=r, **kw)
    slow = simulate_system(plant(), pi_controller(), (LOWER, UPPER),
                           reference=lambda t: r(t), **kw)
    assert_saturates(fast, fast.u_act)
    assert np.array_equal(fast.y, slow.y) and np.array_equal(fast.u_act, slow.u_act)


@pytest.mark.parametrize("tau", [[0.0373, 0.0], [0.0373, 0.011]])
def test_delay_matches_method_of_steps(tau):
    tau = np.array(tau)
    T = 3.0
    res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                          duration=T, L=L_AW, actuator=actuator31(), delay=tau, output_dt=1e-3)
    ref = Reference(actuator=actuator31(), L=L_AW).solve_delayed(res.t, tau)
    err = rel_errors(res, ref)
    print("delay", tau.tolist(), err)
    assert max(err.values()) < TOL, err
    # the dead time matters: without it the traces are far off the delayed reference
    plain = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                            duration=T, L=L_AW, actuator=actuator31(), output_dt=1e-3)
    assert rel_errors(plain, ref)["y"] > 10 * TOL


def test_delay_shorter_than_step_and_multiple_of_step():
    """τ < dt uses the predictor's u_p; τ = k·dt needs no interpolation."""
    for tau, dt, T in (([2e-4, 0.0], 5e-4, 0.4), ([0.04, 0.02], 5e-4, 2.0)):
        tau = np.array(tau)
        res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                              duration=T, L=L_AW, actuator=actuator31(), delay=tau, dt=dt)
        ref = Reference(actuator=actuator31(), L=L_AW).solve_delayed(res.t[::4], tau)
        sub = SimulationResult(t=res.t[::4], r=res.r[::4], y=res.y[::4], u_c=res.u_c[::4],
                               u_p=res.u_p[::4], x_c=res.x_c[::4], u_act=res.u_act[::4])
        err = rel_errors(sub, ref)
        assert max(err.values()) < TOL, (tau, err)


def test_error_shrinks_with_step():
    """Second order: halving dt cuts the error by about 4 (switching + forcing terms)."""

    def r(t: float) -> np.ndarray:
        return np.array([1.0 + 0.3 * np.sin(2 * t), -0.8 + 0.3 * np.cos(3 * t)])

    T = 3.0
    errs = []
    for dt in (4e-3, 2e-3, 1e-3):
        res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=r,
                              duration=T, L=L_AW, dt=dt, output_dt=4e-3)
        if not errs:
            ref = Reference(L=L_AW, reference=r).solve(res.t)
        errs.append(rel_errors(res, ref)["y"])
    assert errs[2] < errs[1] < errs[0]
    assert errs[0] / errs[2] > 6.0, errs


# ------------------------------------------------------------- linear equivalence


def test_unconstrained_equals_feedback_forced_response():
    P, K = plant(), pi_controller()
    T = 5.0
    res = simulate_system(P, K, None, reference=R_STEP, duration=T, L=L_AW, output_dt=1e-2)
    I2 = control.ss([], [], [], np.eye(2))
    ry = control.feedback(P * K, I2)
    ru = K * control.feedback(I2, P * K)
    R = np.tile(R_STEP[:, None], (1, res.t.size))
    y = control.forced_response(ry, res.t, R).outputs.T
    u = control.forced_response(ru, res.t, R).outputs.T
    np.testing.assert_allclose(res.y, y, atol=1e-9 * np.ptp(y))
    np.testing.assert_allclose(res.u_c, u, atol=1e-9 * np.ptp(u))
    np.testing.assert_array_equal(res.u_p, res.u_c)


def test_unconstrained_with_actuator_and_L_equals_interconnect():
    """With Δ_act and no saturation, u_p = Δ_act u_c ≠ u_c, so L acts: compare with the
    interconnection of the AW controller [e; u_p] -> u_c, the actuator and the plant."""
    P = control.ss(AP, BP, CP, 0, inputs=["up[0]", "up[1]"], outputs=["y[0]", "y[1]"])
    a = actuator31()
    act = control.ss(a.A, a.B, a.C, a.D, inputs=["uc[0]", "uc[1]"], outputs=["up[0]", "up[1]"])
    # eq. (2) with u_fb = u_p: ẋ_c = (A_c − L C_c) x_c + (B_c − L D_c) e + L u_p
    Kaw = control.ss(-L_AW, np.hstack([KI - L_AW @ KP, L_AW]), np.eye(2),
                     np.hstack([KP, np.zeros((2, 2))]),
                     inputs=["e[0]", "e[1]", "up[0]", "up[1]"], outputs=["uc[0]", "uc[1]"])
    err = control.summing_junction(inputs=["r", "-y"], output="e", dimension=2)
    sys = control.interconnect([P, act, Kaw, err], inplist=["r[0]", "r[1]"],
                               outlist=["y[0]", "y[1]", "uc[0]", "uc[1]", "up[0]", "up[1]"])
    T = 2.0
    res = simulate_system(plant(), pi_controller(), None, reference=R_STEP, duration=T,
                          L=L_AW, actuator=actuator31(), output_dt=1e-3)
    R = np.tile(R_STEP[:, None], (1, res.t.size))
    out = control.forced_response(sys, res.t, R).outputs.T
    for sim, col in ((res.y, slice(0, 2)), (res.u_c, slice(2, 4)), (res.u_p, slice(4, 6))):
        np.testing.assert_allclose(sim, out[:, col], atol=1e-8 * np.ptp(out[:, col]))


class LinearAdapter:
    """A NonlinearPlant that is the linear plant: f(x, u) = A x + B u, h(x) = C x."""

    def __init__(self, sys: control.StateSpace, x0: np.ndarray | None = None):
        self.A, self.B, self.C = sys.A, sys.B, sys.C
        self.n_states, self.n_inputs, self.n_outputs = sys.nstates, sys.ninputs, sys.noutputs
        self._x0 = np.zeros(sys.nstates) if x0 is None else np.asarray(x0, float)

    @property
    def x0(self) -> np.ndarray:
        return self._x0

    def derivative(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.A @ x + self.B @ u

    def output(self, x: np.ndarray) -> np.ndarray:
        return self.C @ x


@pytest.mark.parametrize("delay", [None, [0.0373, 0.0], [4e-4, 0.0123]])
def test_nonlinear_adapter_equals_statespace(delay):
    """Same loop (AW, eq. 31, UIO, dead times incl. one shorter than the step) both ways."""
    x0 = np.array([0.1, -0.2, 0.05, 0.3])
    kw = dict(reference=lambda t: R_STEP * (1 + 0.2 * np.sin(t)), duration=2.0, L=L_AW,
              actuator=actuator31(), estimator=uio(), dt=1e-3, output_dt=2e-3, x0_plant=x0,
              delay=delay)
    a = simulate_system(plant(), pi_controller(), (LOWER, UPPER), **kw)
    b = simulate_system(LinearAdapter(plant()), pi_controller(), (LOWER, UPPER), **kw)
    np.testing.assert_array_equal(a.t, b.t)
    for name in ("y", "u_c", "u_p", "x_c", "u_act", "u_hat"):
        sa, sb = getattr(a, name), getattr(b, name)
        np.testing.assert_allclose(sb, sa, atol=1e-7 * np.ptp(sa), err_msg=name)


def test_nonlinear_plant_matches_solve_ivp():
    """A genuinely nonlinear plant (cubic damping, saturating output) against solve_ivp."""

    class Cubic(LinearAdapter):
        def derivative(self, x, u):
            return self.A @ x - 0.5 * x**3 + self.B @ u

        def output(self, x):
            return np.tanh(self.C @ x)

    nl = Cubic(plant())
    T = 4.0
    res = simulate_system(nl, pi_controller(), (LOWER, UPPER), reference=0.6 * R_STEP,
                          duration=T, L=L_AW, actuator=actuator31(), output_dt=1e-3)
    ref_model = Reference(actuator=actuator31(), L=L_AW, reference=0.6 * R_STEP)
    sizes = ref_model.sizes

    def rhs(t, x):
        xp, xc, xa, _ = ref_model.split(x)
        y = nl.output(xp)
        e = 0.6 * R_STEP - y
        u_c = xc + KP @ e
        act = actuator31()
        u_p = np.clip(act.C @ xa, LOWER, UPPER)
        return np.concatenate([nl.derivative(xp, u_p), KI @ e + L_AW @ (u_p - u_c),
                               act.A @ xa + act.B @ u_c])

    sol = solve_ivp(rhs, (0, T), np.zeros(sum(sizes)), method="LSODA", t_eval=res.t,
                    rtol=1e-10, atol=1e-12, max_step=1e-3)
    X = sol.y.T
    y = np.tanh(X[:, :4] @ CP.T)
    u_c = X[:, 4:6] + (0.6 * R_STEP - y) @ KP.T
    for sim, ref in ((res.y, y), (res.u_c, u_c), (res.x_c, X[:, 4:6])):
        assert np.max(np.abs(sim - ref) / np.ptp(ref, axis=0)) < TOL


# --------------------------------------------------------------- API and defaults


def test_result_shapes_labels_and_sampling():
    res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                          duration=1.0, output_dt=0.01, labels={"y": ["speed", "torque"]})
    assert res.t.shape == (101,)
    np.testing.assert_allclose(res.t[-1], 1.0)
    np.testing.assert_allclose(np.diff(res.t), 0.01)
    for name in ("r", "y", "u_c", "u_p", "x_c"):
        assert getattr(res, name).shape == (101, 2)
    assert res.u_act is None and res.u_hat is None
    assert res.labels == {"y": ["speed", "torque"], "u": ["u[0]", "u[1]"]}
    np.testing.assert_array_equal(res.r, np.tile(R_STEP, (101, 1)))
    assert np.all(res.u_p >= LOWER) and np.all(res.u_p <= UPPER)


def test_output_dt_not_a_multiple_of_dt_reduces_the_step():
    res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                          duration=1.0, dt=3e-3, output_dt=0.01)
    np.testing.assert_allclose(np.diff(res.t), 0.01)
    fine = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                           duration=1.0, dt=2.5e-3)
    np.testing.assert_allclose(res.y, fine.y[::4], atol=1e-14)


def test_estimator_initial_state():
    est = uio()
    x0e = np.array([0.0, 0.0, 0.0, 0.0, 0.3, -0.2])  # a wrong initial input estimate
    res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                          duration=3.0, L=L_AW, estimator=est, x0_estimator=x0e,
                          output_dt=1e-3)
    np.testing.assert_allclose(res.u_hat[0], [0.3, -0.2])
    ref = Reference(estimator=est, L=L_AW)
    X = solve_ivp(ref.rhs, (0, 3.0), np.r_[np.zeros(6), x0e], method="LSODA", t_eval=res.t,
                  rtol=1e-10, atol=1e-12, max_step=1e-3).y.T
    assert max(rel_errors(res, ref.traces(res.t, X)).values()) < TOL


def test_default_step_follows_fastest_eigenvalue():
    # actuator at 1000 rad/s: h = 1 / 1000.x s, rounded to 1 ms
    res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                          duration=1.0, actuator=actuator31())
    assert res.t[1] == 1e-3 and res.t.size == 1001
    np.testing.assert_allclose(res.t[-1], 1.0)
    # a duration that is not a multiple of the rounded step still ends on it
    res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                          duration=1.0123, actuator=actuator31())
    assert 0.9e-3 < res.t[1] <= 1e-3
    np.testing.assert_allclose(res.t[-1], 1.0123)
    # slow loop only: capped at duration / 1000
    res = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                          duration=50.0)
    np.testing.assert_allclose(res.t[1], 0.05)


def test_stiff_controller_pole_is_integrated_exactly():
    """A controller pole at −1e7 must neither blow up nor force a tiny step: the step stops
    at the floor duration / 200 000 of the default-step rule (aw.sim.model), where ρh = 100
    is integrated exactly (the run's cost is measured in benchmarks/, not asserted here)."""
    K = control.ss(np.diag([0.0, 0.0, -1e7]), np.vstack([KI, [[1e7, 0.0]]]),
                   np.hstack([np.eye(2), np.zeros((2, 1))]), KP)
    res = simulate_system(plant(), K, (LOWER, UPPER), reference=R_STEP, duration=2.0)
    ref = simulate_system(plant(), pi_controller(), (LOWER, UPPER), reference=R_STEP,
                          duration=2.0, dt=res.t[1])
    assert res.t[1] >= 2.0 / 200_000 * (1 - 1e-12)  # the floor, not 1/ρ = 1e-7
    np.testing.assert_allclose(res.y, ref.y, atol=1e-9)
    assert np.isfinite(res.x_c).all()


def test_static_controller_and_scalar_limits():
    """n_c = 0 (P-only controller): x_c is (N, 0), L is (0, m); scalar limits broadcast."""
    K = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), KP)
    res = simulate_system(plant(), K, (-0.5, 0.7), reference=R_STEP, duration=2.0,
                          L=np.zeros((0, 2)), output_dt=1e-3)
    assert res.x_c.shape == (res.t.size, 0)
    Kfull = control.ss(np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2)), KP)
    ref = Reference(lower=np.full(2, -0.5), upper=np.full(2, 0.7), Ki=np.zeros((2, 2)))
    out = ref.solve(res.t)
    del out["x_c"]  # the reference carries two idle integrator states
    assert max(rel_errors(res, out).values()) < TOL
    same = simulate_system(plant(), Kfull, ([-0.5, -0.5], [0.7, 0.7]), reference=R_STEP,
                           duration=2.0, output_dt=1e-3)
    np.testing.assert_allclose(res.y, same.y, atol=1e-12)


def test_divergent_loop_warns_and_returns():
    """Loss of stability is a result to show, not an input error."""
    K = control.ss(np.zeros((2, 2)), -50 * KI, np.eye(2), -50 * KP)
    with pytest.warns(RuntimeWarning, match="diverged"):
        res = simulate_system(plant(), K, None, reference=R_STEP, duration=100.0)
    assert not np.isfinite(res.y[-1]).all()


def test_zero_initial_plant_state_and_x0():
    x0 = np.array([0.5, 0.0, -0.3, 0.0])
    res = simulate_system(plant(), pi_controller(), None, reference=np.zeros(2), duration=1.0,
                          x0_plant=x0, output_dt=0.1)
    np.testing.assert_allclose(res.y[0], CP @ x0)


def test_30_state_loop_runs_and_saturates():
    """~30 states (plant 6, controller 20, actuator 4) + saturation, 10 s: runs, saturates on
    both sides. Its time is measured by benchmarks/bench_simulator.py (README), not here."""
    P, K, act, L, lo, hi, r = thirty_state_loop()
    loop = assemble_loop(P, K, saturation=(lo, hi))
    res = simulate(loop, L, reference=r, duration=10.0, actuator=act)
    assert res.x_c.shape[1] == 20 and res.u_act.shape[1] == 2
    assert np.isfinite(res.y).all()
    assert np.any(res.u_act > hi + 1e-3, axis=0).any()
    assert np.any(res.u_act < lo - 1e-3, axis=0).any()


# ------------------------------------------------------------------------ bad input

P0, K0 = plant(), pi_controller()
GOOD = dict(reference=R_STEP, duration=1.0)


@pytest.mark.parametrize(
    ("args", "kwargs", "exc", "match"),
    [
        ((P0, K0, (LOWER, UPPER)), dict(duration=0.0), AWInputError, "duration"),
        ((P0, K0, (LOWER, UPPER)), dict(duration=-1.0), AWInputError, "duration"),
        ((P0, K0, (LOWER, UPPER)), dict(duration=np.nan), NonFiniteError, "duration"),
        ((P0, K0, (LOWER, UPPER)), dict(dt=0.0), AWInputError, "dt"),
        ((P0, K0, (LOWER, UPPER)), dict(dt=-1e-3), AWInputError, "dt"),
        ((P0, K0, (LOWER, UPPER)), dict(output_dt=0.0), AWInputError, "output_dt"),
        ((P0, K0, (LOWER, UPPER)), dict(delay=[-0.1, 0.0]), AWInputError, "delay"),
        ((P0, K0, (LOWER, UPPER)), dict(delay=[0.1]), DimensionError, "delay"),
        ((P0, K0, (LOWER, UPPER)), dict(delay=[np.inf, 0]), NonFiniteError, "delay"),
        ((P0, K0, ([0.1, -1], UPPER)), {}, AWInputError, "contain 0"),
        ((P0, K0, (LOWER, [1.0, -0.1])), {}, AWInputError, "contain 0"),
        ((P0, K0, ([0.0, -1], [0.0, 1])), {}, AWInputError, "lower limit must be <"),
        ((P0, K0, (LOWER, [1.0, 2.0, 3.0])), {}, DimensionError, "upper"),
        ((P0, K0, ([np.nan, -1], UPPER)), {}, NonFiniteError, "lower"),
        ((P0, K0, (LOWER,)), {}, AWInputError, "saturation"),
        ((P0, K0, (LOWER, UPPER)), dict(reference=np.ones(3)), DimensionError, "reference"),
        ((P0, K0, (LOWER, UPPER)), dict(reference=[np.nan, 0]), NonFiniteError, "reference"),
        ((P0, K0, (LOWER, UPPER)), dict(reference=lambda t: np.ones(3)), DimensionError,
         "reference"),
        ((P0, K0, (LOWER, UPPER)), dict(reference=lambda t: np.array([np.inf, 0])),
         NonFiniteError, "reference"),
        ((P0, K0, (LOWER, UPPER)), dict(L=np.ones((3, 2))), DimensionError, "L"),
        ((P0, K0, (LOWER, UPPER)), dict(L=np.full((2, 2), np.nan)), NonFiniteError, "L"),
        ((P0, K0, (LOWER, UPPER)), dict(actuator=control.ss(-1, 1, 1, 0)), DimensionError,
         "actuator"),
        ((P0, K0, (LOWER, UPPER)), dict(estimator=control.ss(-np.eye(2), np.ones((2, 3)),
                                                             np.eye(2), 0)),
         DimensionError, "estimator"),
        ((P0, K0, (LOWER, UPPER)), dict(x0_plant=np.ones(3)), DimensionError, "x0_plant"),
        ((P0, K0, (LOWER, UPPER)), dict(x0_plant=[np.nan, 0, 0, 0]), NonFiniteError,
         "x0_plant"),
        ((P0, K0, (LOWER, UPPER)), dict(x0_estimator=np.zeros(2)), AWInputError,
         "x0_estimator"),
        ((P0, K0, (LOWER, UPPER)), dict(labels={"y": ["a"]}), DimensionError, "labels"),
        ((P0, K0, (LOWER, UPPER)), dict(labels={"z": ["a"]}), AWInputError, "labels"),
        ((P0, K0, (LOWER, UPPER)), dict(dt=2.0), AWInputError, "dt"),
        ((P0, K0, (LOWER, UPPER)), dict(output_dt=2.0), AWInputError, "output_dt"),
        ((control.ss(AP, BP, CP, np.ones((2, 2))), K0, (LOWER, UPPER)), {}, AWInputError,
         "plant.D"),
        ((control.ss(AP, BP, CP, 0, 0.1), K0, (LOWER, UPPER)), {}, AWInputError,
         "continuous"),
        ((control.tf([1], [1, 1]), K0, (LOWER, UPPER)), {}, AWInputError, "plant"),
        ((P0, control.ss(np.zeros((2, 2)), np.ones((2, 3)), np.eye(2), np.zeros((2, 3))),
          (LOWER, UPPER)), {}, DimensionError, "controller"),
        ((P0, control.ss(np.zeros((2, 2)), KI, np.ones((3, 2)), np.zeros((3, 2))),
          (LOWER, UPPER)), {}, DimensionError, "controller"),
        ((control.ss(np.array([[np.nan]]), [[1, 0]], [[1], [0]], np.zeros((2, 2))), K0,
          (LOWER, UPPER)), {}, NonFiniteError, "plant.A"),
        ((P0, K0, (LOWER, UPPER)), dict(actuator=control.ss(-np.eye(2), np.eye(2),
                                                            np.eye(2), 0, 0.01)),
         AWInputError, "actuator"),
    ],
)
def test_bad_input_raises(args, kwargs, exc, match):
    kw = {**GOOD, **kwargs}
    with pytest.raises(exc, match=match):
        simulate_system(*args, **kw)


def test_bad_nonlinear_plant_raises():
    class Bad(LinearAdapter):
        def output(self, x):
            return np.zeros(3)

    with pytest.raises(DimensionError, match="plant.output"):
        simulate_system(Bad(plant()), K0, (LOWER, UPPER), **GOOD)
    with pytest.raises(DimensionError, match="x0_plant"):
        simulate_system(LinearAdapter(plant()), K0, (LOWER, UPPER), x0_plant=np.zeros(2), **GOOD)


def test_errors_are_value_errors():
    assert issubclass(AWInputError, ValueError)
    with pytest.raises(ValueError):
        simulate_system(P0, K0, (LOWER, UPPER), reference=R_STEP, duration=-1.0)


# ------------------------------------------------------------- simulate(loop, L)

AW_LOOP = assemble_loop(plant(), pi_controller(), saturation=(LOWER, UPPER))
FIELDS = ("t", "r", "y", "u_c", "u_p", "x_c", "u_act", "u_hat")


def assert_same(a: SimulationResult, b: SimulationResult) -> None:
    for name in FIELDS:
        sa, sb = getattr(a, name), getattr(b, name)
        if sa is None or sb is None:
            assert sa is None and sb is None, name
        else:
            np.testing.assert_array_equal(sa, sb, err_msg=name)
    assert a.labels == b.labels


@pytest.mark.parametrize("extra", [
    {},
    dict(actuator=actuator31(), estimator=uio(), delay=[0.0373, 4e-4], dt=1e-3,
         reference=lambda t: R_STEP * (1 + 0.2 * np.sin(t)), x0_plant=[0.1, -0.2, 0.05, 0.3]),
])
def test_simulate_loop_object_equals_simulate_system(extra):
    """simulate(loop, L) is simulate_system on the loop's plant, controller and limits."""
    kw = {**dict(reference=R_STEP, duration=2.0, output_dt=2e-3), **extra}
    a = simulate(AW_LOOP, L_AW, **kw)
    b = simulate_system(plant(), pi_controller(), (LOWER, UPPER), L=L_AW, **kw)
    assert_same(a, b)
    assert np.any(a.u_p == UPPER) or np.any(a.u_p == LOWER)  # the limits are the loop's


def test_simulate_unsaturated():
    """saturated=False, and a loop without limits, simulate the unconstrained controller."""
    kw = dict(reference=R_STEP, duration=2.0, actuator=actuator31(), output_dt=1e-3)
    a = simulate(AW_LOOP, L_AW, saturated=False, **kw)
    b = simulate_system(plant(), pi_controller(), None, L=L_AW, **kw)
    assert_same(a, b)
    assert np.any(a.u_p > UPPER + 1e-3)  # the limits would have acted
    bare = assemble_loop(plant(), pi_controller())
    assert_same(simulate(bare, L_AW, **kw), b)


def test_simulate_default_gain_is_zero():
    kw = dict(reference=R_STEP, duration=1.0)
    assert_same(simulate(AW_LOOP, **kw),
                simulate_system(plant(), pi_controller(), (LOWER, UPPER), **kw))


def test_simulate_nonlinear_plant_override():
    """plant= replaces the loop's linear plant (here by the same plant as a NonlinearPlant)."""
    kw = dict(reference=R_STEP, duration=1.0, output_dt=1e-3, x0_plant=[0.1, 0, 0, -0.1])
    nl = LinearAdapter(plant())
    a = simulate(AW_LOOP, L_AW, plant=nl, **kw)
    assert_same(a, simulate_system(nl, pi_controller(), (LOWER, UPPER), L=L_AW, **kw))
    lin = simulate(AW_LOOP, L_AW, **kw)
    np.testing.assert_allclose(a.y, lin.y, atol=1e-7 * np.ptp(lin.y))


@pytest.mark.parametrize(("nl", "match"), [
    (LinearAdapter(control.ss(AP, BP[:, :1], CP, 0)), "plant has 1 inputs and 2 outputs"),
    (LinearAdapter(control.ss(AP, BP, np.vstack([CP, CP[:1]]), 0)),
     "plant has 2 inputs and 3 outputs"),
])
def test_simulate_nonlinear_plant_with_wrong_sizes_raises(nl, match):
    with pytest.raises(AWInputError, match=match) as info:
        simulate(AW_LOOP, L_AW, plant=nl, **GOOD)
    assert "the loop's plant has 2 inputs and 2 outputs" in str(info.value)


@pytest.mark.parametrize(("args", "kwargs", "exc", "match"), [
    ((AW_LOOP, np.ones((3, 2))), {}, DimensionError, "L"),
    ((AW_LOOP, np.ones((2, 1))), {}, DimensionError, "L"),
    ((AW_LOOP, np.full((2, 2), np.nan)), {}, NonFiniteError, "L"),
    ((AW_LOOP, L_AW), dict(plant=plant()), AWInputError, "NonlinearPlant"),
    (((plant(), pi_controller()), L_AW), {}, AWInputError, "AWLoop"),
    ((AW_LOOP, L_AW), dict(duration=0.0), AWInputError, "duration"),
])
def test_simulate_bad_input_raises(args, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        simulate(*args, **{**GOOD, **kwargs})
