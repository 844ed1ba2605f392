"""Regional anti-windup (aw.core.regional): certified regions of attraction by the
generalised sector condition, checked against what a plant with a bounded input can reach at
all, and by simulating the saturated loop from the region's boundary."""

from __future__ import annotations

import numpy as np
import pytest

from aw.core.loop import assemble_loop
from aw.core.regional import reference_amplitude, regional_analysis, regional_design
from aw.errors import AWInputError, UnstablePlantError
from aw.sim import simulate

pytestmark = pytest.mark.pins  # solver figures (β, ρ, L2 bounds) a BLAS kernel could move


def _unstable_loop(lower: float = -1.0, upper: float = 1.0):
    """ẋ = x + u, y = x, PI controller u = 3 e + 2 ∫e, |u| ≤ 1. With |u| ≤ 1 no controller
    brings back |x| ≥ 1 (ẋ ≥ x − 1 ≥ 0 there): the basin in the plant state is |x| < 1."""
    return assemble_loop(([[1.0]], [[1.0]], [[1.0]], [[0.0]]),
                         ([[0.0]], [[1.0]], [[2.0]], [[3.0]]), saturation=([lower], [upper]),
                         stable_plant=False)


def test_the_global_loop_refuses_an_unstable_plant_unless_asked():
    with pytest.raises(UnstablePlantError, match="plant"):
        assemble_loop(([[1.0]], [[1.0]], [[1.0]], [[0.0]]),
                      ([[0.0]], [[1.0]], [[2.0]], [[3.0]]), saturation=([-1.0], [1.0]))


@pytest.mark.parametrize("objective", ["box", "axes"])
def test_the_designed_region_reaches_what_any_controller_can(objective):
    loop = _unstable_loop()
    none = regional_analysis(loop, None, objective=objective)
    aw = regional_design(loop, objective=objective)
    assert none.certificate.verified and aw.certificate.verified
    assert not none.capped and not aw.capped
    # no region reaches |x| = 1 (null controllability); the designed one comes close
    assert aw.beta <= 1.0 + 1e-6
    assert aw.beta >= 0.95
    # L = 0 is feasible for the design: its region is at least the no-AW one
    assert none.beta <= aw.beta * (1 + 1e-6)
    assert none.beta < 0.9 * aw.beta  # here the AW gain buys a larger region


def test_trajectories_from_the_boundary_stay_inside_and_converge():
    loop = _unstable_loop()
    for region in (regional_analysis(loop, None), regional_design(loop)):
        L = None if not np.any(region.L) else region.L
        x0 = 0.999 * region.beta  # on the boundary of E(P) along the objective's point
        run = simulate(loop, L, reference=np.array([0.0]), duration=20.0, x0_plant=[x0])
        xi = np.hstack([run.x_p, run.x_c])
        V = np.einsum("ij,jk,ik->i", xi, region.P, xi)
        assert 0.99 < V[0] <= 1.0
        assert np.max(np.diff(V)) <= 1e-9  # invariant: V never increases
        assert V[-1] < 1e-6  # and converges
        assert np.mean(np.abs(run.u_c - run.u_p) > 1e-9) > 0.01  # through the saturation


def test_outside_what_the_input_can_reach_the_loop_diverges():
    loop = _unstable_loop()
    region = regional_design(loop)
    run = simulate(loop, region.L, reference=np.array([0.0]), duration=20.0, x0_plant=[1.05])
    assert abs(run.x_p[-1, 0]) > 100.0
    assert region.level([1.05, 0.0]) > 1.0


def test_asymmetric_limits_use_the_tighter_side():
    region = regional_design(_unstable_loop(-0.5, 2.0))
    assert region.u0.tolist() == [0.5]
    # the basin towards the tighter limit is |x| < 0.5; the region is symmetric, so β < 0.5
    assert 0.45 <= region.beta <= 0.5 + 1e-6


def test_a_globally_certified_loop_gets_the_capped_region():
    loop = assemble_loop(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
                         ([[0.0]], [[1.0]], [[2.0]], [[1.0]]), saturation=([-1.0], [1.0]))
    region = regional_design(loop)
    assert region.certificate.verified and region.capped


def test_bad_objectives_and_directions_are_refused():
    loop = _unstable_loop()
    with pytest.raises(AWInputError, match="objective must be one of"):
        regional_analysis(loop, None, objective="volume-ish")
    with pytest.raises(AWInputError, match="directions must be"):
        regional_analysis(loop, None, objective="directions", directions=[[1.0, 2.0, 3.0]])
    with pytest.raises(AWInputError, match="only read by"):
        regional_analysis(loop, None, objective="box", directions=[[1.0, 0.0]])
    region = regional_analysis(loop, None, objective="directions", directions=[[0.5, 0.0]])
    assert region.beta == pytest.approx(2 * regional_analysis(loop, None).beta, rel=1e-4)


def test_the_region_rechecks_in_the_loops_own_coordinates():
    """The LMIs were solved on the balanced loop in its own unit of time; mapped back, the
    conditions hold in the coordinates and time of the loop as given."""
    from aw.core.regional import region_margins

    loop = _unstable_loop()
    for region in (regional_analysis(loop, None), regional_design(loop),
                   regional_design(_unstable_loop(-0.5, 2.0))):
        lp = loop if region.u0[0] == 1.0 else _unstable_loop(-0.5, 2.0)
        m = region_margins(lp, region.P, region.L, region.G, region.T, region.u0)
        assert m["decrease"] < 0 and m["inclusion"] >= -1e-9 and m["positive"] > 0, m
        # a wrong multiplier or a region twice as large fails the re-check
        bad = region_margins(lp, region.P / 4, region.L, region.G, region.T, region.u0)
        assert bad["inclusion"] < 0


def test_a_bench_unstable_at_trim_builds_only_when_asked():
    """At 1400 rpm the full-load curve still rises (∂T_E,Stat/∂ω_E > 0): the linearisation
    has a pole in the right half-plane, and the bench's loop exists only for the regional
    results; the H∞ controller still stabilises the unsaturated loop."""
    import pickle

    from aw.bench import Bench

    bench = Bench.default().with_values({("operating_point", "speed"): 1400.0})
    with pytest.raises(UnstablePlantError, match="linearised bench"):
        _ = bench.loop
    unstable = bench.allowing_unstable_plant()
    assert np.max(np.linalg.eigvals(unstable.linear.A).real) > 0
    assert np.max(np.linalg.eigvals(unstable.loop.A).real) < 0
    assert pickle.loads(pickle.dumps(unstable)).stable_plant is False
    assert unstable.with_values({("mechanics", "c"): 4000.0}).stable_plant is False


def _two_state_loop():
    """ẋ1 = x1 + u, ẋ2 = −2 x2 + u, y = x1, the PI controller of ``_unstable_loop``,
    |u| ≤ 1: whatever x2, no input brings back |x1| ≥ 1."""
    return assemble_loop(([[1.0, 0.0], [0.0, -2.0]], [[1.0], [1.0]], [[1.0, 0.0]], [[0.0]]),
                         ([[0.0]], [[1.0]], [[2.0]], [[3.0]]), saturation=([-1.0], [1.0]),
                         stable_plant=False)


@pytest.fixture(scope="module")
def two_state():
    """The loop of ``_two_state_loop`` and its designed region (objective "axes")."""
    loop = _two_state_loop()
    return loop, regional_design(loop, objective="axes")


def test_the_simulated_basin_contains_the_region_and_ends_where_the_input_cannot_reach(
        two_state):
    from aw.study.regional import basin_slice, slice_ellipse

    loop, region = two_state
    assert region.certificate.verified
    a = np.linspace(-1.5, 1.5, 13)  # x1
    b = np.linspace(-3.0, 3.0, 7)   # x2
    grid = basin_slice(loop, region.L, (0, 1), a, b, duration=20.0)
    assert grid.shape == (b.size, a.size)
    Ps = slice_ellipse(region.P, (0, 1))
    A, B = np.meshgrid(a, b)
    inside = np.einsum("...i,ij,...j->...", np.stack([A, B], -1), Ps, np.stack([A, B], -1)) < 1
    assert inside.sum() >= 3 and np.all(grid[inside] == 1)  # the certificate holds
    assert np.all(grid[np.abs(A) >= 1.05] == -1)  # beyond null controllability


def test_boundary_runs_decrease_V_and_pass_through_the_saturation(two_state):
    from aw.study.regional import boundary_runs

    loop, region = two_state
    runs = boundary_runs(loop, region.L, region.P, (0, 1), count=6)
    assert len(runs) == 6
    for run in runs:
        assert 0.99 < run.V0 <= 1.0 and run.V_end < 1e-6 and run.converged
        assert run.max_increase <= 1e-9
    assert any(run.saturated_s > 0.1 for run in runs)
    with pytest.raises(AWInputError, match="axes"):
        boundary_runs(loop, region.L, region.P, (0, 0))


def test_the_volume_objective_gives_the_largest_ellipsoid():
    """Every region the other objectives certify is feasible for the volume problem, so its
    det P⁻¹ (the squared volume up to a constant) is at least theirs, to the solver's
    accuracy, and L = 0 is feasible for the design, so the no-AW volume is not larger; the
    volume region is certified and re-checks in the loop's coordinates."""
    from aw.core.regional import region_margins

    loop = _unstable_loop()
    vol = regional_design(loop, objective="volume")
    assert vol.certificate.verified and vol.beta is None and not vol.capped
    logdet = -np.linalg.slogdet(vol.P)[1]
    for objective in ("box", "axes", "trace"):
        other = regional_design(loop, objective=objective)
        assert -np.linalg.slogdet(other.P)[1] <= logdet + 1e-5, objective
    none = regional_analysis(loop, None, objective="volume")
    assert -np.linalg.slogdet(none.P)[1] <= logdet + 1e-5
    m = region_margins(loop, vol.P, vol.L, vol.G, vol.T, vol.u0)
    assert m["decrease"] < 0 and m["inclusion"] >= -1e-7 and m["positive"] > 0
    with pytest.raises(AWInputError, match="directions are only read"):
        regional_design(loop, objective="volume", directions=[[1.0, 0.0]])


@pytest.mark.parametrize("design", [False, True])
def test_a_reference_within_the_certified_amplitude_keeps_the_state_inside(design):
    loop = _unstable_loop()
    region = regional_design(loop) if design else regional_analysis(loop, None)
    amp = reference_amplitude(loop, region.P, region.L)
    assert amp.certificate is not None and amp.certificate.verified
    # a constant reference r needs u = −r at rest and |u| ≤ 1: no region holds |r| ≥ 1
    assert 0.05 < amp.rho < 1.0
    # the invariant ellipsoid lies inside the region: Q ⪰ P
    assert np.linalg.eigvalsh(amp.P - region.P).min() >= -1e-9 * np.abs(amp.P).max()
    L = region.L if np.any(region.L) else None
    rho = 0.999 * amp.rho

    def square(t):  # ±ρ, switching every 4 s: |r(t)| ≤ ρ throughout
        return np.array([rho if int(t // 4.0) % 2 == 0 else -rho])

    run = simulate(loop, L, reference=square, duration=24.0)
    xi = np.hstack([run.x_p, run.x_c])
    level = np.einsum("ij,jk,ik->i", xi, amp.P, xi)
    assert level.max() <= 1.0 + 1e-6
    assert level.max() > 0.2  # the reference does move the state through the ellipsoid
    assert np.abs(run.u_c - run.u_p).max() > 0.1  # through the saturation, not beside it
    # three times the certified amplitude leaves the basin: ρ is not a vacuous bound
    big = simulate(loop, L, reference=lambda t: 3.0 * square(t), duration=24.0)
    assert np.abs(big.x_p).max() > 100.0


def test_the_reference_amplitude_refuses_a_region_of_another_loop():
    loop = _unstable_loop()
    region = regional_analysis(loop, None)
    other = assemble_loop(([[1.0, 0.0], [0.0, -1.0]], [[1.0], [1.0]], [[1.0, 0.0]], [[0.0]]),
                          ([[0.0]], [[1.0]], [[2.0]], [[3.0]]), saturation=([-1.0], [1.0]),
                          stable_plant=False)
    with pytest.raises(AWInputError, match="the region is 2-dimensional"):
        reference_amplitude(other, region.P, None)
