"""The frequency route of the designs (14) and (22) (``aw.core.kyp``, ``solve_by=``): X
eliminated by the KYP lemma, the gain found by cutting planes, X constructed and the design's
LMIs re-checked in numpy.

Independent references: the SDP of the same problem (``solve_by="sdp"``; both are certified
upper bounds of one infimum, so they agree to the solvers' accuracy — the SDP's bound carries
its strictness δ = 1e-6, the route's its δ on (K.2); 1e-3 is the agreement the package asks
of two forms of one bound, e.g. the paper's and the Gramian H2 form), python-control's H2
norm of the mismatch system, and the circle condition on a frequency grid.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from loops import random_loop

from aw.core.frequency import circle_condition, frequency_grid
from aw.core.kyp import AUTO_STATES, frequency_cutting_plane
from aw.core.lmi import SolverOptions
from aw.core.lmi.h2 import h2_gramian_residual
from aw.core.loop import assemble_loop, mismatch_system
from aw.core.synthesis import nominal_design, robust_design
from aw.examples import servo_loop


def _big_loop(n_plant: int = 20, seed: int = 3):
    """A stable 2 × 2 plant of ``n_plant`` states under an observer-based controller with
    integral action (as the synthesis benchmark builds): ``2 n_plant + 2`` loop states."""
    rng = np.random.default_rng(seed)
    poles = -np.logspace(-1, 1, n_plant)
    Q, _ = np.linalg.qr(rng.standard_normal((n_plant, n_plant)))
    A = Q @ np.diag(poles) @ Q.T
    B = rng.standard_normal((n_plant, 2))
    C = rng.standard_normal((2, n_plant))
    Aa = np.block([[A, np.zeros((n_plant, 2))], [-C, np.zeros((2, 2))]])
    Ba = np.vstack([B, np.zeros((2, 2))])
    K, _, _ = control.lqr(Aa, Ba, np.eye(n_plant + 2), np.eye(2))
    Lk, _, _ = control.lqe(A, B, C, np.eye(2), 0.1 * np.eye(2))
    Kx, Ki = K[:, :n_plant], K[:, n_plant:]
    Ac = np.block([[A - B @ Kx - Lk @ C, -B @ Ki], [np.zeros((2, n_plant)), np.zeros((2, 2))]])
    Bc = np.vstack([-Lk, np.eye(2)])
    Cc = np.hstack([-Kx, -Ki])
    return assemble_loop((A, B, C, np.zeros((2, 2))), (Ac, Bc, Cc, np.zeros((2, 2))))


LOOPS = {"servo": servo_loop, "random4": lambda: random_loop(4)}


@pytest.mark.parametrize("name", LOOPS)
def test_routes_agree_on_the_nominal_design(name):
    loop = LOOPS[name]()
    f = nominal_design(loop, solve_by="frequency")
    s = nominal_design(loop, solve_by="sdp")
    assert f.verified and s.verified
    assert f.certificate.solver == "kyp" and s.certificate.solver == "clarabel"
    assert f.h2_bound == pytest.approx(s.h2_bound, rel=1e-3)
    # the route's bound is certified by the least Gramian of its gain: at the H2 norm
    norm = float(control.norm(mismatch_system(loop, f.L), p=2))
    assert norm <= f.h2_bound <= norm * (1 + 1e-5)
    # and its gain satisfies the circle criterion (11) on a fine grid
    lp = loop.lure(f.L)
    assert circle_condition(lp, frequency_grid(lp.A, 3000)).max() < 2.0


@pytest.mark.parametrize("name", LOOPS)
def test_routes_agree_on_the_robust_design(name):
    loop = LOOPS[name]()
    for alpha in ((1.0, 1.0), (1.0, 0.01)):
        f = robust_design(loop, alpha=alpha, solve_by="frequency")
        s = robust_design(loop, alpha=alpha, solve_by="sdp")
        assert f.verified and s.verified and f.certificate.solver == "kyp"
        assert f.gamma_certified == pytest.approx(s.gamma_certified, rel=1e-3)
        assert f.h2_bound == pytest.approx(s.h2_bound, rel=1e-3)


def test_the_route_certifies_every_lmi_but_the_h2_part_it_certifies_apart():
    d = nominal_design(servo_loop(), solve_by="frequency")
    names = {c.name for c in d.certificate.checks}
    assert names == {"circle LMI of (14)", "X > 0"}
    assert d.h2_certificate is not None and d.h2_certificate.verified
    assert d.h2_certificate.solver == "riccati"


def test_auto_takes_the_route_from_the_threshold_on():
    small = servo_loop()
    assert small.n < AUTO_STATES
    assert nominal_design(small).certificate.solver == "clarabel"
    big = _big_loop()
    assert big.n >= AUTO_STATES
    d = nominal_design(big)
    assert d.verified and d.certificate.solver == "kyp"
    norm = float(control.norm(mismatch_system(big, d.L), p=2))
    assert norm <= d.h2_bound <= norm * (1 + 1e-5)


def test_scs_and_the_paper_form_take_the_sdp():
    loop = random_loop(4)
    assert nominal_design(loop, solve_by="frequency", options=SolverOptions("scs"),
                          ).certificate.solver == "scs"
    assert nominal_design(loop, solve_by="frequency", h2_form="paper",
                          ).certificate.solver == "clarabel"


def test_an_unknown_route_is_refused():
    from aw.errors import AWInputError

    with pytest.raises(AWInputError, match="solve_by"):
        nominal_design(servo_loop(), solve_by="fast")


def test_h2_residual_is_the_h2_norm():
    """‖F B(L) Rc‖_F² with FᵀF the observability Gramian is ‖T_{zp,w1}‖₂² (python-control)."""
    loop = servo_loop()
    rng = np.random.default_rng(0)
    L = 0.1 * rng.standard_normal((loop.n_controller, loop.m))
    Qc, Rc = np.diag(rng.uniform(0.5, 2.0, loop.n_controller)), np.diag([1.0, 3.0])
    res = h2_gramian_residual(loop.lure(L), Qc, Rc)
    norm = float(control.norm(mismatch_system(loop, L, Qc, Rc), p=2))
    assert float(np.sum(res**2)) == pytest.approx(norm**2, rel=1e-9)


def test_a_builder_without_the_dual_kyp_shape_is_declined():
    """A depends on θ: the route does not apply (``None``), which proves nothing."""
    def stability(v, ops):
        A = -np.eye(2) * (1.0 + v.a)
        return ops.bmat([[A @ v.X + v.X @ A.T, np.ones((2, 1))], [np.ones((1, 2)),
                                                                    -np.eye(1)]])

    assert frequency_cutting_plane(stability, 2, {"a": ()}, lambda v: np.array([v.a]),
                                   ) is None
    # the same with A fixed is solved
    def fixed(v, ops):
        A = -np.eye(1)
        return ops.bmat([[A @ v.X + v.X @ A.T, np.array([[1.0 + v.a]]) + v.X],
                         [np.array([[1.0 + v.a]]) + v.X, -np.eye(1)]])

    sol = frequency_cutting_plane(fixed, 1, {"a": ()}, lambda v: np.array([v.a]))
    assert sol is not None
    # T(ω) = −1 + 2 (1 + a) Re(1/(jω + 1)) ≺ 0 for all ω ⇔ 1 + a < 1/2: the least |a| is −1/2
    assert sol.values.a == pytest.approx(-0.5, abs=1e-5)


@pytest.mark.parametrize("kind", ["sector", "popov"])
def test_routes_agree_on_an_iqc_l2_bound(kind):
    """The L2 bound of a sector or Popov multiplier by the frequency route (P eliminated)
    equals the SDP's to 1e-3 (one infimum, two certified bounds) and is certified: the
    result verifies (numpy re-check, the multiplier's validity, the frequency twin)."""
    from aw.iqc import iqc_analysis
    from aw.iqc.loops import kothare_morari

    km = kothare_morari()
    f = iqc_analysis(km, kind, performance=True, solve_by="frequency")
    s = iqc_analysis(km, kind, performance=True, solve_by="sdp")
    assert f.verified and s.verified
    assert f.certificate.solver == "kyp" and s.certificate.solver == "clarabel"
    assert f.l2_gain == pytest.approx(s.l2_gain, rel=1e-3)
    # the twin at the route's multiplier is its bound (KYP), up to the strictness
    assert f.twin.gain <= f.l2_gain * (1 + 1e-6)


def test_infeasible_cuts_are_a_status_as_the_sdps():
    """ẋ = −x + 1.1 w, v = x: the circle criterion fails at ω = 0 (Re G(0) = 1.1 > 1), so no
    sector multiplier bounds the L2 gain. The route's small SDP says so at its first cuts and
    raises the SDP's own error: a status, not a proof (``certify()`` is the full problem's)."""
    from aw.errors import InfeasibleStatusError
    from aw.iqc import iqc_analysis, lure_system

    bad = lure_system([[-1.0]], [[1.1]], [[1.0]], [[0.0]], 1)
    with pytest.raises(InfeasibleStatusError, match="frequency route"):
        iqc_analysis(bad, "sector", performance=True, solve_by="frequency")
    with pytest.raises(InfeasibleStatusError):
        iqc_analysis(bad, "sector", performance=True, solve_by="sdp")
