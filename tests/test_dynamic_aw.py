"""Dynamic anti-windup (aw.core.compensator, aw.iqc.dynamic, ``aw design --order full``).

Independent reasons for the expected values:

* the deviation loop's A is block triangular: its eigenvalues are those of the closed loop
  of eq. (9) and of the compensator (linear algebra, not the code's assembly);
* the full-order (model-recovery) compensator decouples: opened at the dead-zone, the map
  q → controller deviation is zero and q → y_unc − y is Cp (sI − Ap − Bp F)⁻¹ Bp, a closed
  form from the plant alone;
* for the global sector no compensator can certify less than ‖G‖∞ (a large u_lin saturates
  the plant, whose response is then G's to q ≈ u_lin), and F = 0 (IMC) attains it:
  ‖G‖∞ comes from SLICOT's AB13DD (``control.linfnorm``), not from an LMI;
* the IMC compensator is a feasible point of the full-order design LMI (u_d = 0), so the
  design's γ is at most its gain; the analysis of the returned compensator is a second,
  independent LMI with its own frequency twin;
* a simulated run of the deviation loop (scipy's LSODA on the Lur'e ODE) obeys the bound;
* the static gain is the compensator with B_aw = 0, whose states are never excited: every
  design on the augmented loop (the L2 designs, (14) of ``h2_compensator``) contains it, so
  its bound is at most the static design's; its exact H2 norm (a Gramian) and circle
  margin (the frequency twin) are the static gain's;
* with model recovery the loop seen by Δ̃ is the plant copy's (transfer functions evaluated,
  appendix): the robust full-order design's ball is certified again by Table I's analysis
  on the whole augmented loop, and a larger ball cannot lower the least gain (nested sets).
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.integrate

from aw.cli import main
from aw.core.compensator import (
    Compensator,
    augmented_loop,
    deviation_loop,
    from_augmented_gain,
    full_order,
    reduced_model,
)
from aw.core.frequency import sector_margin_frequency
from aw.core.loop import mismatch_system
from aw.core.synthesis import nominal_design
from aw.errors import AWInputError, DimensionError
from aw.examples import servo_loop
from aw.iqc.design import l2_design
from aw.iqc.dynamic import (
    GAIN_RTOL,
    actuator_margin,
    certified_deviation_gain,
    deviation_gain,
    full_order_design,
    h2_compensator,
    reduced_order_design,
)

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.pins  # solver figures (β, ρ, L2 bounds) a BLAS kernel could move
#: relative accuracy of an interior-point optimum at the default tolerances (the design's γ
#: against a value it must reach or exceed)
SOLVER_RTOL = 1e-5


@pytest.fixture(scope="module")
def loop():
    return servo_loop()


@pytest.fixture(scope="module")
def hinf(loop) -> float:
    G = control.ss(loop.Ap, loop.Bp, loop.Cp, np.zeros((loop.p, loop.m)))
    return float(control.linfnorm(G)[0])


@pytest.fixture(scope="module")
def global_design(loop):
    """The full-order design of the servo loop in the dead-zone's global sector."""
    return full_order_design(loop)


@pytest.fixture(scope="module")
def local(loop):
    """The servo loop judged in the local sector [0, 0.5] of the dead-zone."""
    return replace(loop, sector=0.5 * np.eye(loop.m))


@pytest.fixture(scope="module")
def local_design(local):
    return full_order_design(local)


def test_static_compensator_is_the_observer_gain(loop) -> None:
    L = np.arange(loop.n_controller * loop.m, dtype=float).reshape(loop.n_controller, loop.m)
    comp = Compensator.static(L)
    assert comp.order == 0
    np.testing.assert_array_equal(comp.D, np.vstack([-L, np.zeros((loop.m, loop.m))]))
    lp = deviation_loop(loop, comp)
    # eq. (9)'s closed loop with B(L) = −[Bp; L]: the deviation runs on −ξ̄ of eq. (12)
    np.testing.assert_allclose(lp.A, loop.A, atol=1e-14)
    np.testing.assert_allclose(lp.B2, -loop.B(L), atol=1e-14)


def test_deviation_loop_eigenvalues_are_the_loop_and_the_compensator(loop) -> None:
    F = -0.3 * np.ones((loop.m, loop.n_plant))
    comp = full_order(loop, F)
    lp = deviation_loop(loop, comp)
    got = np.sort_complex(np.linalg.eigvals(lp.A))
    want = np.sort_complex(np.concatenate([np.linalg.eigvals(loop.A),
                                           np.linalg.eigvals(loop.Ap + loop.Bp @ F)]))
    np.testing.assert_allclose(got, want, atol=1e-9)


def test_full_order_compensator_decouples(loop) -> None:
    F = np.array([[0.4, -0.2, 0.1, 0.0], [0.0, 0.3, -0.5, 0.2]])[:, :loop.n_plant]
    lp = deviation_loop(loop, full_order(loop, F))
    n_p, nc = loop.n_plant, loop.n_controller
    for w in (0.1, 1.0, 7.0):
        R = np.linalg.solve(1j * w * np.eye(lp.n) - lp.A, lp.B2)  # q → ξ, dead-zone opened
        np.testing.assert_allclose(R[n_p:n_p + nc], 0.0, atol=1e-12)
        closed = loop.Cp @ np.linalg.solve(1j * w * np.eye(n_p) - loop.Ap - loop.Bp @ F,
                                           loop.Bp)
        np.testing.assert_allclose(lp.C1 @ R, closed, rtol=1e-10, atol=1e-12)


def test_no_compensator_certifies_less_than_the_plant_norm(loop, hinf, global_design) -> None:
    imc = deviation_gain(loop, full_order(loop, np.zeros((loop.m, loop.n_plant))))
    assert imc.verified
    assert imc.l2_gain == pytest.approx(hinf, rel=1e-4)
    design = global_design
    assert design.verified
    assert design.l2_bound >= hinf * (1 - SOLVER_RTOL)
    best_static = l2_design(loop, output="deviation")
    assert best_static.verified and best_static.l2_bound >= hinf * (1 - SOLVER_RTOL)


def test_local_sector_design_is_checked_twice(local, local_design) -> None:
    d = local_design
    assert d.verified and d.compensator.order == local.n_plant
    assert d.deviation.verified
    assert d.deviation.l2_gain <= d.l2_bound * (1 + GAIN_RTOL)
    # F = 0 is feasible for the design LMI (u_d = 0): the optimum is at most its gain
    imc = deviation_gain(local, full_order(local, np.zeros((local.m, local.n_plant))))
    assert d.l2_bound <= imc.l2_gain * (1 + SOLVER_RTOL)
    assert np.all(np.linalg.eigvals(d.compensator.A).real < 0)


def test_a_simulated_run_obeys_the_bound(loop, global_design) -> None:
    """The deviation loop driven by an unconstrained control pulse that saturates:
    ‖y_unc − y‖₂ ≤ γ ‖u_lin‖₂ for the full-order design (global sector)."""
    d = global_design
    lp = deviation_loop(loop, d.compensator)
    lo, hi = loop.saturation.lower, loop.saturation.upper

    def u_lin(t: float) -> np.ndarray:
        return np.array([4.0, -3.0])[:loop.m] * (1.0 if t < 2.0 else 0.0)

    def rhs(t, x):
        v = lp.C2 @ x + u_lin(t)
        q = v - np.clip(v, lo, hi)
        return lp.A @ x + lp.B2 @ q

    t = np.linspace(0.0, 40.0, 8001)
    sol = scipy.integrate.solve_ivp(rhs, (0.0, 40.0), np.zeros(lp.n), t_eval=t,
                                    method="LSODA", rtol=1e-9, atol=1e-12, max_step=0.01)
    z = (lp.C1 @ sol.y).T
    energy_z = scipy.integrate.trapezoid(np.sum(z ** 2, axis=1), t)
    energy_u = 2.0 * float(np.sum(u_lin(0.0) ** 2))
    assert energy_z > 0.01 * energy_u  # the pulse does saturate
    assert np.sqrt(energy_z) <= d.l2_bound * np.sqrt(energy_u)


def test_compensator_validation(loop) -> None:
    with pytest.raises(DimensionError, match="compensator B"):
        Compensator(np.eye(2) * -1, np.zeros((3, loop.m)), np.zeros((loop.n_controller
                                                                      + loop.m, 2)),
                    np.zeros((loop.n_controller + loop.m, loop.m))).checked(loop)
    with pytest.raises(AWInputError, match="Hurwitz"):
        full_order(loop, np.zeros((loop.m, loop.n_plant)) + 50.0)
    D = np.zeros((loop.n_controller + loop.m, loop.m))
    D[-1, 0] = 1.0
    with pytest.raises(AWInputError, match="v2"):
        Compensator.static(np.zeros((loop.n_controller, loop.m))).__class__(
            np.zeros((0, 0)), np.zeros((0, loop.m)), np.zeros((loop.n_controller + loop.m, 0)),
            D).checked(loop)
    with pytest.raises(AWInputError, match="compensator"):
        Compensator.from_dict({"A": []}, loop)
    with pytest.raises(AWInputError, match="effort"):
        full_order_design(loop, effort=-1.0)


def _servo_system(tmp_path: Path) -> Path:
    loop = servo_loop()
    obj = {"plant": {k: np.asarray(v).tolist() for k, v in zip(
        "ABCD", (loop.Ap, loop.Bp, loop.Cp, np.zeros((loop.p, loop.m))), strict=True)},
        "controller": {k: np.asarray(v).tolist() for k, v in zip(
            "ABCD", (loop.Ac, loop.Bc, loop.Cc, loop.Dc), strict=True)},
        "saturation": {"lower": loop.saturation.lower.tolist(),
                       "upper": loop.saturation.upper.tolist()}}
    path = tmp_path / "servo.json"
    path.write_text(json.dumps(obj))
    return path


def test_cli_full_order_design(tmp_path: Path, capsys) -> None:
    system = _servo_system(tmp_path)
    out = tmp_path / "design.json"
    assert main(["design", str(system), "--order", "full", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    rec = json.loads(out.read_text())
    assert summary["verified"] and rec["verified"]
    loop = servo_loop()
    comp = Compensator.from_dict(rec["compensator"], loop)
    assert comp.order == loop.n_plant == rec["order"]
    assert rec["deviation_l2_bound"] <= rec["l2_bound"] * (1 + GAIN_RTOL)
    again = deviation_gain(loop, comp)  # the file's compensator, analysed anew
    assert again.l2_gain == pytest.approx(rec["deviation_l2_bound"], rel=1e-4)


def test_cli_order_refuses_static_options(tmp_path: Path) -> None:
    system = _servo_system(tmp_path)
    out = tmp_path / "design.json"
    for extra in (["--order", "full", "--feedthrough"], ["--effort", "2"],
                  ["--order", "full", "--qc", "1"]):
        assert main(["design", str(system), *extra, "--out", str(out)]) == 2, extra
        assert not out.exists()
    # the servo loop: n_p + n_c = 4 + 6 = 10 is the largest order
    for bad in (["--order", "0"], ["--order", "11"], ["--order", "two"],
                ["--order", "2", "--effort", "1"], ["--order", "6", "--robust", "--qc", "1,2"]):
        assert main(["design", str(system), *bad, "--out", str(out)]) == 2, bad
        assert not out.exists()
    for order in ("11", "-1"):
        proc = subprocess.run([sys.executable, "-m", "aw", "design", str(system), "--order",
                               order, "--out", str(out)], capture_output=True, text=True,
                              cwd=REPO, check=False)
        assert proc.returncode == 2, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
        assert "4 + 6 = 10" in proc.stderr
        assert not out.exists()


def test_cli_full_order_design_with_a_ball(tmp_path: Path, capsys) -> None:
    """``--ball b``: the file's compensator certifies the ball again on the whole augmented
    loop (``actuator_margin``, Table I's analysis, an LMI of its own); bad uses exit 2."""
    from aw.iqc.dynamic import actuator_margin

    system = _servo_system(tmp_path)
    out = tmp_path / "design.json"
    assert main(["design", str(system), "--order", "full", "--ball", "2",
                 "--out", str(out)]) == 0
    rec = json.loads(out.read_text())
    assert rec["verified"] and rec["ball"] == 2.0 and rec["gamma_certified"] == 2.0
    loop = servo_loop()
    margin, twin = actuator_margin(loop, Compensator.from_dict(rec["compensator"], loop))
    assert margin.verified and margin.value >= 2.0 * (1 - SOLVER_RTOL)
    assert margin.value <= twin * (1 + 1e-6)
    out.unlink()
    capsys.readouterr()
    for bad in (["--ball", "2"], ["--order", "2", "--ball", "2"], ["--order", "full", "--ball",
                "0"], ["--order", "full", "--ball", "nan"], ["--order", "full", "--robust",
                "--ball", "2"], ["--order", "full", "--h2", "--ball", "2"]):
        assert main(["design", str(system), *bad, "--out", str(out)]) == 2, bad
        assert not out.exists()
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "ball" in err[0], (bad, err)


def test_cli_margin_of_a_compensator_and_the_static_record(tmp_path: Path, capsys,
                                                           hinf: float) -> None:
    system = _servo_system(tmp_path)
    dyn = tmp_path / "dynamic.json"
    assert main(["design", str(system), "--order", "full", "--out", str(dyn)]) == 0
    capsys.readouterr()
    assert main(["margin", str(system), "--gain", str(dyn)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verified"] and out["order"] == servo_loop().n_plant
    assert out["deviation_l2_bound"] == pytest.approx(
        json.loads(dyn.read_text())["deviation_l2_bound"], rel=1e-4)
    assert main(["margin", str(system), "--gain", str(dyn), "--relaxed"]) == 2
    # a static design reports the same measure, or null with the reason
    static = tmp_path / "static.json"
    assert main(["design", str(system), "--out", str(static)]) == 0
    rec = json.loads(static.read_text())
    assert "deviation_l2_bound" in rec
    if rec["deviation_l2_bound"] is None:
        assert rec["deviation_l2_note"].startswith("not")
    else:
        assert rec["deviation_l2_bound"] >= hinf * (1 - SOLVER_RTOL)  # no AW certifies less


def test_simulated_full_order_compensator_decouples(loop) -> None:
    """On the linear servo loop the model-recovery compensator keeps the controller on its
    unconstrained trajectory, and y_unc − y = Cp x_aw: the runs agree to the integrator's
    accuracy (a linear loop without dead time is integrated exactly, its switches located,
    aw.sim.integrator.located_step; 1e-5 of each signal's range leaves room for rounding)."""
    from aw.sim import simulate

    F = np.array([[-0.5, -0.3, 0.0, 0.1], [0.2, -0.4, -0.6, -0.2]])[:, :loop.n_plant]
    comp = full_order(loop, F)
    kw = {"reference": np.array([3.0, -2.0])[:loop.p], "duration": 20.0, "output_dt": 0.01}
    unc = simulate(loop, None, saturated=False, **kw)
    run = simulate(loop, compensator=comp, **kw)
    nc = loop.n_controller
    assert np.max(np.abs(run.u_p - run.u_c)) > 0.5  # it saturates
    scale = np.max(np.abs(unc.x_c))
    assert np.max(np.abs(run.x_c[:, :nc] - unc.x_c)) <= 1e-5 * scale
    y_d = run.x_c[:, nc:] @ loop.Cp.T
    assert np.max(np.abs((unc.y - run.y) - y_d)) <= 1e-5 * np.max(np.abs(unc.y))
    static = simulate(loop, np.ones((nc, loop.m)), **kw)
    same = simulate(loop, compensator=Compensator.static(np.ones((nc, loop.m))), **kw)
    np.testing.assert_array_equal(static.y, same.y)  # order 0 is the observer gain
    with pytest.raises(AWInputError, match="not both"):
        simulate(loop, np.ones((nc, loop.m)), compensator=comp, **kw)


def test_cli_simulate_takes_a_compensator(tmp_path: Path, capsys) -> None:
    system = _servo_system(tmp_path)
    dyn = tmp_path / "dynamic.json"
    assert main(["design", str(system), "--order", "full", "--out", str(dyn)]) == 0
    csv = tmp_path / "run.csv"
    capsys.readouterr()
    assert main(["simulate", str(system), "--gain", str(dyn), "--step", "3,-2",
                 "--duration", "10", "--csv", str(csv)]) == 0
    from aw.sim import simulate

    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    loop = servo_loop()
    comp = Compensator.from_dict(json.loads(dyn.read_text())["compensator"], loop)
    ref = simulate(loop, compensator=comp, reference=np.array([3.0, -2.0]), duration=10.0)
    y = data[:, 1 + loop.p:1 + 2 * loop.p]
    np.testing.assert_allclose(y, ref.y, rtol=1e-9, atol=1e-9)  # the CSV's 10 digits
    assert np.max(np.abs(ref.u_p - ref.u_c)) > 0.5  # a run that saturates


def test_plant_copy_with_the_measured_input_is_robust_to_any_actuator(loop) -> None:
    """IMC with u_p measured: the controller sees the nominal model driven by its own command,
    so the loop through the actuator's error is open and the allowable uncertainty of (20)
    is unbounded (the exact twin, up to rounding), far above any static gain's cap."""
    from aw.core.compensator import augmented_loop
    from aw.core.frequency import allowable_uncertainty_frequency
    from aw.core.synthesis import best_small_gain

    imc = full_order(loop, np.zeros((loop.m, loop.n_plant)))
    aug, L_hat = augmented_loop(loop, imc)
    assert aug.n_controller == loop.n_controller + loop.n_plant
    assert allowable_uncertainty_frequency(aug.lure(L_hat)).value > 1e6
    assert best_small_gain(loop)[0] < 10.0


def test_robust_compensator_keeps_its_dynamics_and_its_twin_agrees(loop) -> None:
    from aw.core.compensator import augmented_loop
    from aw.core.frequency import allowable_uncertainty_frequency
    from aw.iqc.dynamic import robust_compensator

    copy = full_order(loop, np.zeros((loop.m, loop.n_plant)))
    d = robust_compensator(loop, copy, alpha=(1.0, 1e-3))
    assert d.verified and d.gamma_certified > 0
    np.testing.assert_array_equal(d.compensator.A, copy.A)
    np.testing.assert_array_equal(d.compensator.C, copy.C)
    aug, L_hat = augmented_loop(loop, d.compensator)
    # the LMI's γ is a lower bound of its exact frequency-domain twin
    assert allowable_uncertainty_frequency(aug.lure(L_hat)).value >= \
        d.gamma_certified * (1 - 1e-6)


def test_cli_robust_dynamic_design(tmp_path: Path, capsys) -> None:
    system = _servo_system(tmp_path)
    out = tmp_path / "robust.json"
    assert main(["design", str(system), "--order", "full", "--robust", "--alpha", "1,1e-3",
                 "--out", str(out)]) == 0
    rec = json.loads(out.read_text())
    assert rec["verified"] and rec["gamma_certified"] > 0 and rec["alpha"] == [1.0, 1e-3]
    assert Compensator.from_dict(rec["compensator"], servo_loop()).order == rec["order"]
    assert main(["design", str(system), "--order", "full", "--robust", "--effort", "2",
                 "--out", str(tmp_path / "x.json")]) == 2


@pytest.fixture(scope="module")
def local_reduced(local):
    return {k: reduced_order_design(local, k) for k in range(1, local.n_plant + 1)}


def test_reduced_order_designs_are_never_worse_than_the_best_static_gain(local,
                                                                         local_reduced):
    """The static gain is the compensator with B = 0 (D_v1 = −L): every reduced-order
    design's set contains it, so its bound is at most the best static gain's; the returned
    compensator is certified again by the independent deviation analysis."""
    static = l2_design(local, output="deviation").l2_bound
    for k, d in local_reduced.items():
        assert d.compensator.order == k and d.verified, k
        assert d.l2_bound <= static * (1 + SOLVER_RTOL), (k, d.l2_bound, static)
        assert d.deviation.l2_gain <= d.l2_bound * (1 + GAIN_RTOL)
        # the v2 rows of D are zero: the controller output takes no algebraic term
        assert not np.any(d.compensator.D[local.n_controller:])
    # in this local sector the dynamics buy a lower bound than any static gain
    assert min(d.l2_bound for d in local_reduced.values()) < 0.95 * static


def test_reduced_model_keeps_the_plant_for_the_full_order(loop) -> None:
    full = reduced_model(loop, loop.n_plant)
    assert np.array_equal(full.A, loop.Ap) and np.array_equal(full.B, loop.Bp)
    two = reduced_model(loop, 2)
    G = control.ss(loop.Ap, loop.Bp, loop.Cp, np.zeros((loop.p, loop.m)))
    Gr = control.ss(two.A, two.B, -np.linalg.pinv(loop.Bc) @ two.C[:loop.n_controller],
                    np.zeros((loop.p, loop.m)))
    # balanced truncation: ‖G − G_r‖∞ ≤ 2 × the sum of the discarded Hankel values
    hsv = control.hankel_singular_values(G)
    assert control.linfnorm(G - Gr)[0] <= 2 * hsv[2:].sum() * (1 + 1e-6)
    for bad in (0, -1, loop.n_plant + loop.n_controller + 1, 2.0, True):
        with pytest.raises(AWInputError, match="order must be an integer from 1"):
            reduced_model(loop, bad)


def test_every_reduced_order_attains_the_floor_in_the_global_sector(loop, hinf) -> None:
    for k in (1, 2):
        d = reduced_order_design(loop, k)
        assert d.verified
        # the floor attained to 1e-4; the design's bound is the cap of its least-gain
        # selection, GAIN_RTOL above its optimum
        assert hinf * (1 - SOLVER_RTOL) <= d.l2_bound <= hinf * (1 + 1e-4) * (1 + GAIN_RTOL), (
            k, d.l2_bound)


def test_cli_reduced_order_design_and_its_margin(tmp_path: Path, capsys) -> None:
    system = _servo_system(tmp_path)
    out = tmp_path / "design.json"
    assert main(["design", str(system), "--order", "2", "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    rec = json.loads(out.read_text())
    assert printed["order"] == rec["order"] == 2 and rec["verified"]
    assert np.array(rec["compensator"]["A"]).shape == (2, 2)
    assert rec["method"] == "reduced-order AW" and rec["effort"] is None
    assert main(["margin", str(system), "--gain", str(out)]) == 0
    margin = json.loads(capsys.readouterr().out)
    assert margin["order"] == 2
    assert margin["deviation_l2_bound"] == pytest.approx(rec["deviation_l2_bound"], rel=1e-6)


def test_a_near_global_sector_agrees_after_the_strictness_retry(loop) -> None:
    """In the sector [0, 0.9] the analysis at the default strictness δ = 1e-6 exceeds the
    design's bound by about 2e-4 (δ biases the least γ upwards); at δ/100 the analysis, a
    certificate as valid, agrees."""
    near = replace(loop, sector=0.9 * np.eye(loop.m))
    d = reduced_order_design(near, loop.n_plant)
    assert d.verified and d.deviation.verified
    assert d.deviation.l2_gain <= d.l2_bound * (1 + GAIN_RTOL)


@pytest.fixture(scope="module")
def static14(loop):
    """The paper's nominal design (14) of the servo loop, identity weights."""
    return nominal_design(loop)


def _h2(sys: control.StateSpace) -> float:
    return float(control.norm(sys, p=2))


def test_the_embedded_static_gain_keeps_its_h2_index_and_circle_margin(loop, static14):
    """B_aw = 0, D_v1 = −L: the compensator's states stay at rest, so on the augmented loop
    the exact H2 index (13) (Qc = I over n_c + n_aw states) and the circle criterion's
    margin are the static gain's — the reason the dynamic (14) is never worse."""
    static_h2 = _h2(mismatch_system(loop, static14.L))
    static_kappa = sector_margin_frequency(loop.lure(static14.L)).value
    for k in (2, loop.n_plant):
        dyn = reduced_model(loop, k)
        emb = from_augmented_gain(loop, dyn, np.vstack([static14.L, np.zeros((k, loop.m))]))
        aug, L_hat = augmented_loop(loop, emb)
        assert _h2(mismatch_system(aug, L_hat)) == pytest.approx(static_h2, rel=1e-8)
        assert sector_margin_frequency(aug.lure(L_hat)).value == pytest.approx(static_kappa,
                                                                               rel=1e-6)


def test_h2_compensator_is_never_above_the_static_14(loop, static14):
    for k in (2, loop.n_plant):
        dyn = reduced_model(loop, k)
        d = h2_compensator(loop, dyn)
        assert d.verified and d.compensator.order == k and d.method == "nominal (14), dynamic"
        np.testing.assert_array_equal(d.compensator.A, dyn.A)
        np.testing.assert_array_equal(d.compensator.C, dyn.C)
        assert not np.any(d.compensator.D[loop.n_controller:])
        assert d.h2_bound <= static14.h2_bound * (1 + SOLVER_RTOL), (k, d.h2_bound)
        # the certified bound is above the exact H2 norm of its own compensator (a Gramian)
        aug, L_hat = augmented_loop(loop, d.compensator)
        assert _h2(mismatch_system(aug, L_hat)) <= d.h2_bound * (1 + SOLVER_RTOL)
        # and the circle criterion holds on the augmented loop (the twin of its LMI)
        assert sector_margin_frequency(aug.lure(L_hat)).value >= 1.0 - 1e-6
    with pytest.raises(AWInputError, match="Qc"):
        h2_compensator(loop, reduced_model(loop, 2), Qc=np.eye(loop.n_controller))


def test_cli_h2_dynamic_design(tmp_path: Path, capsys) -> None:
    system = _servo_system(tmp_path)
    out = tmp_path / "h2.json"
    assert main(["design", str(system), "--order", "2", "--h2", "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    rec = json.loads(out.read_text())
    loop = servo_loop()
    assert printed["order"] == rec["order"] == 2 and rec["verified"]
    assert rec["method"] == "nominal (14), dynamic"
    assert len(rec["Qc_diag"]) == loop.n_controller + 2 and rec["certificate"]["verified"]
    comp = Compensator.from_dict(rec["compensator"], loop)
    static = tmp_path / "static.json"
    assert main(["design", str(system), "--out", str(static)]) == 0
    assert rec["h2_bound"] <= json.loads(static.read_text())["h2_bound"] * (1 + SOLVER_RTOL)
    # the deviation bound is the file's compensator's, on the static designs' measure
    again, why = certified_deviation_gain(loop, comp, escalate=False)
    if rec["deviation_l2_bound"] is None:
        assert again is None and rec["deviation_l2_note"].startswith("not")
    else:
        assert rec["deviation_l2_bound"] == pytest.approx(again, rel=1e-6)
    for bad in (["--h2"], ["--order", "full", "--h2", "--robust"],
                ["--order", "full", "--h2", "--alpha", "1,1"],
                ["--order", "full", "--h2", "--effort", "1"],
                ["--order", "full", "--h2", "--qc", "1,2"],  # needs n_c + 4 values
                ["--regional", "--h2"]):
        assert main(["design", str(system), *bad, "--out", str(tmp_path / "x.json")]) == 2, bad
        assert not (tmp_path / "x.json").exists()
    proc = subprocess.run([sys.executable, "-m", "aw", "design", str(system), "--h2",
                           "--out", str(out)], capture_output=True, text=True, cwd=REPO,
                          check=False)
    assert proc.returncode == 2 and "--h2 needs --order" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_orders_above_the_plant_keep_the_copy_and_add_closed_loop_states(loop) -> None:
    """Order n_p + j: the plant's copy and j states of the closed loop's balanced truncation
    (plant input → plant output). With the added states' input matrix zero they stay at
    rest, so the deviation loop's transfer functions are the copy's (evaluated, not solved):
    every design on these dynamics contains the copy's."""
    n_p, nc, m = loop.n_plant, loop.n_controller, loop.m
    copy = reduced_model(loop, n_p)
    for j in (1, nc):
        dyn = reduced_model(loop, n_p + j)
        assert dyn.order == n_p + j
        np.testing.assert_array_equal(dyn.A[:n_p, :n_p], loop.Ap)
        assert not np.any(dyn.A[:n_p, n_p:]) and not np.any(dyn.A[n_p:, :n_p])
        assert np.all(np.linalg.eigvals(dyn.A).real < 0)
        # the added states' model: ‖T − T_j‖∞ ≤ 2 × the discarded Hankel values of the
        # closed loop T = Cp (sI − A)⁻¹ [Bp; 0] (balanced truncation's bound)
        T = control.ss(loop.A, np.vstack([loop.Bp, np.zeros((nc, m))]),
                       np.hstack([loop.Cp, np.zeros((loop.p, nc))]), np.zeros((loop.p, m)))
        Tj = control.ss(dyn.A[n_p:, n_p:], dyn.B[n_p:],
                        -np.linalg.pinv(loop.Bc) @ dyn.C[:nc, n_p:], np.zeros((loop.p, m)))
        hsv = control.hankel_singular_values(T)
        assert control.linfnorm(T - Tj)[0] <= 2 * hsv[j:].sum() * (1 + 1e-6) + 1e-9
        rng = np.random.default_rng(j)
        Dv1 = rng.standard_normal((nc, m))
        B_copy = rng.standard_normal((n_p, m))
        D = np.vstack([Dv1, np.zeros((m, m))])
        small = deviation_loop(loop, Compensator(copy.A, B_copy, copy.C, D))
        big = deviation_loop(loop, Compensator(dyn.A, np.vstack([B_copy, np.zeros((j, m))]),
                                               dyn.C, D))
        for w in (0.05, 0.7, 9.0):
            def tf(lp, w=w):
                R = np.linalg.solve(1j * w * np.eye(lp.n) - lp.A, lp.B2)
                return np.vstack([lp.C1 @ R, lp.C2 @ R])
            np.testing.assert_allclose(tf(big), tf(small), rtol=1e-9, atol=1e-12)


def test_an_order_above_the_plant_designs_and_verifies(local) -> None:
    """In the local sector [0, 0.5] the order n_p + 2 compensator is designed and certified
    twice (its bound is never above the best static gain's: B = 0 is in its set)."""
    k = local.n_plant + 2
    d = reduced_order_design(local, k)
    assert d.verified and d.compensator.order == k
    assert d.deviation.l2_gain <= d.l2_bound * (1 + GAIN_RTOL)
    assert d.l2_bound <= l2_design(local, output="deviation").l2_bound * (1 + SOLVER_RTOL)
    assert not np.any(d.compensator.D[local.n_controller:])


def test_cli_order_above_the_plant(tmp_path: Path, capsys) -> None:
    system = _servo_system(tmp_path)
    out = tmp_path / "design.json"
    assert main(["design", str(system), "--order", "6", "--out", str(out)]) == 0
    rec = json.loads(out.read_text())
    assert rec["order"] == 6 and rec["verified"]
    assert np.array(rec["compensator"]["A"]).shape == (6, 6)


def test_model_recovery_leaves_the_uncertainty_only_the_copy_s_loop(local) -> None:
    """The appendix's derivation: with the model-recovery compensator the augmented loop (16)
    seen by Δ̃ and the dead-zone — the map (w1, w2) → (z1, v) — is the plant copy's Lur'e
    loop ẋ = (Ap + Bp F) x + Bp (w2 − w1), z1 = −F x, v = −F x + w1 (evaluated at
    frequencies, not solved): the unconstrained loop decouples for every Δ̃."""
    F = np.array([[-0.5, -0.3, 0.0, 0.1], [0.2, -0.4, -0.6, -0.2]])[:, :local.n_plant]
    aug, L_hat = augmented_loop(local, full_order(local, F))
    lp = aug.lure(L_hat)
    AF = local.Ap + local.Bp @ F
    m, n_p = local.m, local.n_plant
    for w in (0.03, 0.8, 11.0):
        R = np.linalg.solve(1j * w * np.eye(lp.n) - lp.A, np.hstack([lp.B1, lp.B2]))
        got = np.vstack([lp.C1 @ R, lp.C2 @ R + np.hstack([lp.D21, lp.D22])])
        Rc = np.linalg.solve(1j * w * np.eye(n_p) - AF, np.hstack([-local.Bp, local.Bp]))
        want = np.vstack([-F @ Rc, -F @ Rc + np.hstack([np.eye(m), np.zeros((m, m))])])
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-11)


@pytest.fixture(scope="module")
def robust_designs(local):
    return {b: full_order_design(local, effort=0.0, ball=b) for b in (1.0, 4.0)}


def test_the_robust_full_order_design_certifies_its_ball(local, robust_designs) -> None:
    """The design's ball is certified again by Table I's analysis (20) on the whole augmented
    loop (its transfer through Δ̃ is the copy's: the test above), whose LMI is a lower bound
    of its exact twin; a larger ball shrinks the feasible set, so the least gain does not
    fall, and the design without a ball is never worse."""
    free = full_order_design(local, effort=0.0)
    for b, d in robust_designs.items():
        assert d.verified and d.gamma_certified == b and d.method == "full-order AW, robust"
        margin, twin = actuator_margin(local, d.compensator)
        assert margin.verified and margin.value >= b * (1 - SOLVER_RTOL), (b, margin.value)
        assert margin.value <= twin * (1 + 1e-6)
        assert d.l2_bound >= free.l2_bound * (1 - SOLVER_RTOL)
    assert robust_designs[4.0].l2_bound >= robust_designs[1.0].l2_bound * (1 - SOLVER_RTOL)
    # without the ball the design certifies less than the ball of 4 on this loop: the
    # constraint is active
    assert actuator_margin(local, free.compensator)[0].value < 4.0
    for bad in (0.0, -1.0, float("inf"), True):
        with pytest.raises(AWInputError, match="ball"):
            full_order_design(local, ball=bad)

