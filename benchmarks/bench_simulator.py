"""Benchmark: aw.sim.simulate against control.input_output_response.

The loop: a 6-state 2×2 plant, a 20-state controller (PI with integral action and a
9th-order low-pass per channel), the actuator dynamics of eq. (31) (4 states, 500 and
1000 rad/s, ζ = 0.4) and an asymmetric saturation in front of the plant (Fig. 4), with an
AW gain L ≠ 0 (eq. 2); 30 states, 10 s, a reference step that saturates both inputs.

Both tools are measured against the same tight reference: ``scipy.integrate.solve_ivp``
(LSODA, rtol 1e-12, atol 1e-14, max_step 0.25 ms) on a right-hand side written here from the
loop equations; its own error is estimated by a second solve (DOP853, rtol 1e-12). The
error of a run is the largest, over y, u_c, u_act, u_p and x_c and their channels, of
max |run − ref| / (max ref − min ref), on a 1 ms grid (on the run's own grid when its step
is coarser).

``control.input_output_response`` integrates one ``control.nlsys`` holding the same
right-hand side, with its ``solve_ivp`` method and tolerances swept; for each accuracy
target the fastest setting that reaches it is compared with the fastest ``simulate`` step
that reaches it.

Run: ``.venv/bin/python benchmarks/bench_simulator.py`` (about two minutes).
"""

from __future__ import annotations

import os
import time
import warnings

import control
import numpy as np
from scipy.integrate import solve_ivp

from aw.core.loop import assemble_loop
from aw.examples import thirty_state_loop
from aw.sim import simulate

DURATION = 10.0
GRID = np.round(np.arange(0.0, DURATION + 1e-9, 1e-3), 12)
TARGETS = (1e-3, 1e-5, 1e-7)


class LoopRHS:
    """ż = f(z, r) of the loop, z = [x_p; x_c; x_act], written from the signal equations."""

    def __init__(self, P, K, act, L, lo, hi):
        self.P, self.K, self.act, self.L, self.lo, self.hi = P, K, act, L, lo, hi
        self.i1, self.i2 = P.nstates, P.nstates + K.nstates

    def signals(self, z: np.ndarray, r: np.ndarray) -> dict[str, np.ndarray]:
        """Works on one state (n,) or on many (n, N) with r (p,) or (p, N)."""
        xp, xc, xa = z[: self.i1], z[self.i1 : self.i2], z[self.i2 :]
        y = self.P.C @ xp
        e = (r if r.ndim == y.ndim else r[:, None]) - y
        u_c = self.K.C @ xc + self.K.D @ e
        u_act = self.act.C @ xa
        lo = self.lo if y.ndim == 1 else self.lo[:, None]
        hi = self.hi if y.ndim == 1 else self.hi[:, None]
        u_p = np.minimum(np.maximum(u_act, lo), hi)
        return {"y": y, "e": e, "u_c": u_c, "u_act": u_act, "u_p": u_p, "x_c": xc}

    def __call__(self, t: float, z: np.ndarray, r: np.ndarray) -> np.ndarray:
        s = self.signals(z, r)
        xp, xc, xa = z[: self.i1], z[self.i1 : self.i2], z[self.i2 :]
        return np.concatenate([
            self.P.A @ xp + self.P.B @ s["u_p"],
            self.K.A @ xc + self.K.B @ s["e"] + self.L @ (s["u_p"] - s["u_c"]),
            self.act.A @ xa + self.act.B @ s["u_c"],
        ])

    @property
    def n(self) -> int:
        return self.i2 + self.act.nstates


def error(traces: dict[str, np.ndarray], ref: dict[str, np.ndarray], stride: int = 1) -> float:
    """Largest per-channel max |error| / range; arrays are (channels, N) on GRID[::stride]."""
    worst = 0.0
    for name in ("y", "u_c", "u_act", "u_p", "x_c"):
        rng = np.ptp(ref[name], axis=1)
        err = np.max(np.abs(traces[name] - ref[name][:, ::stride]), axis=1)
        worst = max(worst, float(np.max(err / np.maximum(rng, 1e-12))))
    return worst


def best_time(fn, repeat: int = 3):
    """(wall, CPU) seconds of the fastest of ``repeat`` runs (one run when it takes > 2 s).

    The CPU time of this process is what the ratios use: other jobs on a shared machine
    inflate the wall time of both tools alike, but not their CPU time.
    """
    times, out = [], None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        times.append((time.process_time() - c0, time.perf_counter() - t0))
        if times[-1][1] > 2.0:
            break
    cpu, wall = min(times)
    return (wall, cpu), out


def main() -> None:
    P, K, act, L, lo, hi, r = thirty_state_loop()
    rhs = LoopRHS(P, K, act, L, lo, hi)
    print(f"loop: {P.nstates} plant + {K.nstates} controller + {act.nstates} actuator = "
          f"{rhs.n} states, {DURATION:g} s, limits {lo.tolist()} / {hi.tolist()}; "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}\n")

    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, DURATION), np.zeros(rhs.n), method="LSODA", t_eval=GRID,
                    args=(r,), rtol=1e-12, atol=1e-14, max_step=2.5e-4)
    assert sol.success, sol.message
    ref = rhs.signals(sol.y, r)
    t_ref = time.perf_counter() - t0
    check = solve_ivp(rhs, (0.0, DURATION), np.zeros(rhs.n), method="DOP853", t_eval=GRID,
                      args=(r,), rtol=1e-12, atol=1e-14, max_step=1e-3)
    assert check.success, check.message
    ref_err = error(rhs.signals(check.y, r), ref)
    sat = (np.any(ref["u_act"] > hi[:, None] + 1e-3, axis=1)
           | np.any(ref["u_act"] < lo[:, None] - 1e-3, axis=1))
    lo_sat = np.any(ref["u_act"] < lo[:, None] - 1e-3, axis=1)
    hi_sat = np.any(ref["u_act"] > hi[:, None] + 1e-3, axis=1)
    print(f"reference: solve_ivp LSODA rtol 1e-12 in {t_ref:.1f} s, agrees with DOP853 "
          f"rtol 1e-12 to {ref_err:.1e} of range; saturating channels: {sat.tolist()} "
          f"(upper {hi_sat.tolist()}, lower {lo_sat.tolist()})\n")

    rows: list[tuple[str, str, float, tuple[float, float]]] = []

    # --- aw.sim.simulate on the loop object: default step and coarser ones
    loop = assemble_loop(P, K, saturation=(lo, hi))
    simulate(loop, L, reference=r, duration=0.1, actuator=act)  # warm-up
    for dt in (None, 2e-2, 1.6e-2, 8e-3, 4e-3, 2e-3, 5e-4, 2.5e-4):
        stride = 1 if dt is None else max(1, round(dt / 1e-3))

        def run(dt=dt, stride=stride):
            return simulate(loop, L, reference=r, duration=DURATION, actuator=act, dt=dt,
                            output_dt=stride * 1e-3)

        tm, res = best_time(run)
        assert res.t.size == GRID[::stride].size
        tr = {k: getattr(res, k).T for k in ("y", "u_c", "u_act", "u_p", "x_c")}
        label = f"default (h = {res.t[1] * 1e3:g} ms)" if dt is None else f"dt = {dt * 1e3:g} ms"
        rows.append(("aw.sim.simulate", label, error(tr, ref, stride), tm))

    # --- control.input_output_response on one nlsys with the whole right-hand side
    def updfcn(t, x, u, params):
        return rhs(t, x, u)

    def outfcn(t, x, u, params):
        s = rhs.signals(x, u)
        return np.concatenate([s["y"], s["u_c"], s["u_act"], s["u_p"], s["x_c"]])

    sys = control.nlsys(updfcn, outfcn, inputs=2, outputs=8 + K.nstates, states=rhs.n,
                        name="aw_loop")
    U = np.tile(r[:, None], (1, GRID.size))
    settings = [("RK45", 1e-4), ("RK45", 1e-6), ("RK45", 1e-8),
                ("LSODA", 1e-4), ("LSODA", 1e-6), ("LSODA", 1e-8), ("LSODA", 1e-10),
                ("Radau", 1e-4), ("Radau", 1e-6), ("Radau", 1e-8),
                ("BDF", 1e-6), ("BDF", 1e-8)]
    for method, rtol in settings:
        def run(method=method, rtol=rtol):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return control.input_output_response(
                    sys, GRID, U, solve_ivp_method=method,
                    solve_ivp_kwargs={"rtol": rtol, "atol": rtol * 1e-2})

        tm, resp = best_time(run)
        out = resp.outputs
        tr = {"y": out[0:2], "u_c": out[2:4], "u_act": out[4:6], "u_p": out[6:8],
              "x_c": out[8:]}
        rows.append(("input_output_response",
                     f"{method}, rtol {rtol:g}, atol {rtol * 1e-2:g}", error(tr, ref), tm))

    print("| solver | setting | max error / range | CPU [s] | wall [s] |")
    print("| --- | --- | ---: | ---: | ---: |")
    for name, setting, err, (wall, cpu) in rows:
        print(f"| {name} | {setting} | {err:.1e} | {cpu:.3f} | {wall:.3f} |")

    print("\nAt matched accuracy (fastest setting of each that reaches the target):\n")
    print("| target | aw.sim.simulate (error) | CPU [s] | input_output_response (error) | "
          "CPU [s] | speed ratio |")
    print("| ---: | --- | ---: | --- | ---: | ---: |")
    for target in TARGETS:
        ours = [row for row in rows if row[0].startswith("aw.sim") and row[2] <= target]
        theirs = [row for row in rows if row[0].startswith("input") and row[2] <= target]
        if not ours or not theirs:
            best = min(ours, key=lambda x: x[3][1])[1] if ours else "not reached"
            print(f"| {target:g} | {best} | | {'' if theirs else 'not reached'} | | |")
            continue
        a = min(ours, key=lambda x: x[3][1])
        b = min(theirs, key=lambda x: x[3][1])
        print(f"| {target:g} | {a[1]} ({a[2]:.1e}) | {a[3][1]:.3f} | {b[1]} ({b[2]:.1e}) | "
              f"{b[3][1]:.3f} | {b[3][1] / a[3][1]:.0f}× |")


if __name__ == "__main__":
    main()
