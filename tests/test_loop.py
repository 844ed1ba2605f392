"""Tests of aw.core.loop (and the helpers of aw.core.linalg it uses): closed-loop assembly (eq. 9),
the Lur'e loop (16) of ``AWLoop.lure``, the mismatch system (eq. 13), input validation and
the balanced coordinates.

References are independent of aw.core.loop: python-control's ``interconnect``/``feedback`` for
the loop, and direct numpy evaluation of the transfer matrices from the plant and controller
matrices (book appendix, sections app-signs and app-h2).
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from loops import random_parts

from aw.core.linalg import weight_matrix
from aw.core.loop import assemble_loop, closed_loop_matrices, mismatch_system
from aw.errors import AWInputError, DimensionError, NonFiniteError, UnstablePlantError
from aw.examples import distillation_system

OMEGAS = np.array([0.0, 1e-3, 0.05, 0.3, 1.0, 4.0, 30.0])


def random_system(seed: int = 4):
    """``loops.random_parts`` as python-control systems."""
    plant, ctrl = random_parts(seed)
    return control.ss(*plant), control.ss(*ctrl)


SYSTEMS = {
    "distillation": lambda: distillation_system()[:2],
    "random4": lambda: random_system(4),
    "random1": lambda: random_system(1),
}


def gain_for(controller, plant, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.standard_normal((controller.nstates, plant.ninputs))


def tf_eval(A, B, C, w: float) -> np.ndarray:
    n = A.shape[0]
    return C @ np.linalg.solve(1j * w * np.eye(n) - A, B)


# ----------------------------------------------------------------- assembly vs python-control

@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_assembly_matches_interconnect(name):
    plant, ctrl = SYSTEMS[name]()
    L = gain_for(ctrl, plant)
    m, p, nc = plant.ninputs, plant.noutputs, ctrl.nstates
    names = lambda s, k: [f"{s}{i}" for i in range(k)]  # noqa: E731
    P = control.ss(plant.A, plant.B, plant.C, plant.D, inputs=names("up", m),
                   outputs=names("y", p), name="P")
    # controller with the AW input v = up − uc = −w through L; it also outputs its states
    K = control.ss(ctrl.A, np.hstack([ctrl.B, L]), np.vstack([ctrl.C, np.eye(nc)]),
                   np.block([[ctrl.D, np.zeros((m, m))], [np.zeros((nc, p + m))]]),
                   inputs=names("e", p) + names("v", m), outputs=names("uc", m) + names("xc", nc),
                   name="K")
    sum_e = control.summing_junction(inputs=["-y"], output="e", dimension=p, name="se")
    sum_u = control.summing_junction(inputs=["uc", "-w"], output="up", dimension=m, name="su")
    sum_v = control.summing_junction(inputs=["-w"], output="v", dimension=m, name="sv")
    sys = control.interconnect(
        [P, K, sum_e, sum_u, sum_v],
        connections=(
            [[f"se.y[{i}]", f"P.y{i}"] for i in range(p)]
            + [[f"K.e{i}", f"se.e[{i}]"] for i in range(p)]
            + [[f"su.uc[{i}]", f"K.uc{i}"] for i in range(m)]
            + [[f"P.up{i}", f"su.up[{i}]"] for i in range(m)]
            + [[f"K.v{i}", f"sv.v[{i}]"] for i in range(m)]
        ),
        inplist=[[f"su.w[{i}]", f"sv.w[{i}]"] for i in range(m)],
        outlist=[f"K.uc{i}" for i in range(m)] + [f"K.xc{i}" for i in range(nc)],
    )
    loop = assemble_loop(plant, ctrl)
    assert sys.nstates == loop.n
    # interconnect keeps the subsystem order: states [plant; controller]
    np.testing.assert_allclose(loop.A, sys.A, atol=1e-12, rtol=1e-12)
    np.testing.assert_allclose(loop.B(L), sys.B, atol=1e-12, rtol=1e-12)
    np.testing.assert_allclose(loop.C, sys.C[:m], atol=1e-12, rtol=1e-12)
    np.testing.assert_allclose(loop.Cp_c, sys.C[m:], atol=1e-12, rtol=1e-12)
    np.testing.assert_allclose(sys.D, 0.0, atol=1e-12)
    # and the transfer functions agree (ordering-free)
    for w in OMEGAS:
        np.testing.assert_allclose(tf_eval(loop.A, loop.B(L), loop.C, w),
                                   sys(1j * w)[:m], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_eigenvalues_match_feedback_poles(name):
    plant, ctrl = SYSTEMS[name]()
    loop = assemble_loop(plant, ctrl)
    poles = control.feedback(plant * ctrl, np.eye(plant.noutputs)).poles()
    eigs = np.linalg.eigvals(loop.A)
    assert poles.size == eigs.size
    # match each pole to its nearest eigenvalue (handles the repeated ones)
    for z in poles:
        assert np.abs(eigs - z).min() < 1e-6 * max(1.0, abs(z))
    for z in eigs:
        assert np.abs(poles - z).min() < 1e-6 * max(1.0, abs(z))


def test_B_is_minus_Bp_L():
    plant, ctrl = random_system(4)
    loop = assemble_loop(plant, ctrl)
    L = gain_for(ctrl, plant)
    np.testing.assert_array_equal(loop.B(L), -np.vstack([plant.B, L]))
    np.testing.assert_array_equal(loop.B(None), -np.vstack([plant.B, np.zeros_like(L)]))


# ----------------------------------------------------------------- mismatch system (13)

@pytest.mark.parametrize("name", ["distillation", "random4"])
def test_mismatch_system_frequency_response(name):
    plant, ctrl = SYSTEMS[name]()
    loop = assemble_loop(plant, ctrl)
    L = gain_for(ctrl, plant, seed=3)
    Qc = np.array([[2.0, 0.3], [0.3, 0.5]])
    Rc = np.diag([1.5, 0.25])
    Ap, Bp, Cp = plant.A, plant.B, plant.C
    Ac, Bc, Cc, Dc = ctrl.A, ctrl.B, ctrl.C, ctrl.D
    A = np.block([[Ap - Bp @ Dc @ Cp, Bp @ Cc], [-Bc @ Cp, Ac]])
    Bw_BL = -np.vstack([Bp, L])
    Cpc = np.hstack([np.zeros((2, plant.nstates)), np.eye(2)])
    T = mismatch_system(loop, L, Qc, Rc)
    for w in OMEGAS:
        ref = Qc @ Cpc @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, Bw_BL @ Rc)
        np.testing.assert_allclose(T(1j * w), ref, rtol=1e-9, atol=1e-12)
    # default weights are identities
    T1 = mismatch_system(loop, L)
    ref = Cpc @ np.linalg.solve(0.3j * np.eye(A.shape[0]) - A, Bw_BL)
    np.testing.assert_allclose(T1(0.3j), ref, rtol=1e-9, atol=1e-12)


# ----------------------------------------------------------------- bad input

def stable_parts():
    plant, ctrl = random_system(4)
    P = [plant.A, plant.B, plant.C, plant.D]
    K = [ctrl.A, ctrl.B, ctrl.C, ctrl.D]
    return P, K


def test_unstable_plant_names_eigenvalue():
    P, K = stable_parts()
    P[0] = np.diag([0.37, -1.0, -2.0])
    with pytest.raises(UnstablePlantError, match=r"plant A.*0\.37"):
        assemble_loop(P, K)


def test_plant_with_imaginary_axis_pole_rejected():
    P, K = stable_parts()
    P[0] = np.array([[0.0, 2.0, 0.0], [-2.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    with pytest.raises(UnstablePlantError, match="Hurwitz"):
        assemble_loop(P, K)


def test_destabilising_controller_rejected():
    P, K = stable_parts()
    K[2] = -K[2]  # positive feedback of the integrators
    loop_A = np.block([[P[0] - P[1] @ K[3] @ P[2], P[1] @ K[2]], [-K[1] @ P[2], K[0]]])
    assert np.linalg.eigvals(loop_A).real.max() > 0  # really destabilising
    with pytest.raises(UnstablePlantError, match="closed loop"):
        assemble_loop(P, K)


def test_controller_inputs_must_match_plant_outputs():
    P, K = stable_parts()
    K[1] = np.ones((2, 3))
    K[3] = np.zeros((2, 3))
    with pytest.raises(DimensionError, match="3 inputs.*2 outputs"):
        assemble_loop(P, K)


def test_controller_outputs_must_match_plant_inputs():
    P, K = stable_parts()
    K[2] = np.ones((3, 2))
    K[3] = np.zeros((3, 2))
    with pytest.raises(DimensionError, match="3 outputs.*2 inputs"):
        assemble_loop(P, K)


def test_non_square_A():
    P, K = stable_parts()
    P[0] = np.ones((3, 2))
    with pytest.raises(DimensionError, match="square"):
        assemble_loop(P, K)


def test_B_rows_must_match_A():
    P, K = stable_parts()
    P[1] = np.ones((4, 2))
    with pytest.raises(DimensionError, match="plant B"):
        assemble_loop(P, K)


def test_D_shape_checked():
    P, K = stable_parts()
    K[3] = np.zeros((2, 1))
    with pytest.raises(DimensionError, match="controller D"):
        assemble_loop(P, K)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", ["plant A", "plant C", "controller B", "controller D"])
def test_non_finite_entries(bad, where):
    P, K = stable_parts()
    which, mat = where.split()
    idx = "ABCD".index(mat)
    target = P if which == "plant" else K
    target[idx] = np.array(target[idx], dtype=float)
    target[idx][0, 1] = bad
    with pytest.raises(NonFiniteError, match=f"{where}.*non-finite"):
        assemble_loop(P, K)


def test_nonzero_plant_D():
    P, K = stable_parts()
    P[3] = np.array([[0.0, 0.1], [0.0, 0.0]])
    with pytest.raises(AWInputError, match="plant D must be zero"):
        assemble_loop(P, K)


@pytest.mark.parametrize("lower, upper", [
    ([0.0, -1.0], [1.0, 1.0]),     # lower = 0
    ([0.2, -1.0], [1.0, 1.0]),     # lower > 0
    ([-1.0, -1.0], [1.0, 0.0]),    # upper = 0
    ([-1.0, -1.0], [1.0, -0.5]),   # upper < 0
])
def test_saturation_limits_must_contain_zero(lower, upper):
    P, K = stable_parts()
    with pytest.raises(AWInputError, match="contain 0"):
        assemble_loop(P, K, saturation=(lower, upper))


def test_saturation_limit_length_and_nan():
    P, K = stable_parts()
    with pytest.raises(DimensionError, match="3 entries"):
        assemble_loop(P, K, saturation=([-1, -1, -1], [1, 1]))
    with pytest.raises(NonFiniteError, match="NaN"):
        assemble_loop(P, K, saturation=([-1, np.nan], [1, 1]))


def test_valid_asymmetric_saturation_accepted():
    P, K = stable_parts()
    loop = assemble_loop(P, K, saturation=([-0.1, -5.0], [3.0, 0.2]))
    np.testing.assert_array_equal(loop.saturation(np.array([10.0, -10.0])), [3.0, -5.0])


def test_wrong_L_shape():
    P, K = stable_parts()
    loop = assemble_loop(P, K)
    with pytest.raises(DimensionError, match="AW gain L"):
        loop.B(np.ones((2, 3)))
    with pytest.raises(DimensionError, match="AW gain L"):
        loop.B(np.ones((5, 2)))
    with pytest.raises(NonFiniteError, match="AW gain L"):
        loop.B(np.array([[1.0, np.nan], [0.0, 0.0]]))


@pytest.mark.parametrize("weight, match", [
    (np.array([1.0, -2.0]), "positive definite"),
    (np.array([0.0, 1.0]), "positive definite"),
    (np.array([[1.0, 0.5], [0.0, 1.0]]), "symmetric"),
    (np.array([[1.0, 2.0], [2.0, 1.0]]), "positive definite"),   # symmetric, indefinite
    (np.array([1.0, 2.0, 3.0]), "3 entries"),
    (np.eye(3), "shape"),
    (np.array([1.0, np.inf]), "non-finite"),
    (np.array([np.nan, 1.0]), "NaN"),
])
@pytest.mark.parametrize("which", ["Qc", "Rc"])
def test_bad_weights(weight, match, which):
    P, K = stable_parts()
    loop = assemble_loop(P, K)
    kwargs = {which: weight}
    with pytest.raises(AWInputError, match=match) as info:
        mismatch_system(loop, None, **kwargs)
    assert which in str(info.value)


def test_weight_matrix_forms():
    np.testing.assert_array_equal(weight_matrix(None, 3, "Qc"), np.eye(3))
    np.testing.assert_array_equal(weight_matrix(2.0, 2, "Qc"), 2.0 * np.eye(2))
    np.testing.assert_array_equal(weight_matrix([1.0, 4.0], 2, "Qc"), np.diag([1.0, 4.0]))


def test_transfer_function_plant_refused():
    _, K = stable_parts()
    with pytest.raises(AWInputError, match="state space"):
        assemble_loop(control.tf([1], [1, 1]), K)


# ----------------------------------------------------------------- balanced coordinates

@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_balanced_loop_same_system(name):
    plant, ctrl = SYSTEMS[name]()
    loop = assemble_loop(plant, ctrl)
    bal = loop.balanced
    bl = bal.loop
    assert bal.condition_T < 1e8
    e1 = np.sort_complex(np.linalg.eigvals(loop.A))
    e2 = np.sort_complex(np.linalg.eigvals(bl.A))
    np.testing.assert_allclose(e2, e1, rtol=1e-7, atol=1e-9)
    L = gain_for(ctrl, plant, seed=11)
    for w in OMEGAS:
        np.testing.assert_allclose(tf_eval(bl.A, bl.B(L), bl.C, w),
                                   tf_eval(loop.A, loop.B(L), loop.C, w), rtol=1e-7, atol=1e-10)
        np.testing.assert_allclose(tf_eval(bl.A, bl.B(L), bl.Cp_c, w),
                                   tf_eval(loop.A, loop.B(L), loop.Cp_c, w),
                                   rtol=1e-7, atol=1e-10)
    # the plant/controller data and sector are untouched
    np.testing.assert_array_equal(bl.Bp, loop.Bp)
    np.testing.assert_array_equal(bl.sector, loop.sector)


# ----------------------------------------------------------------- the Lur'e loop (16)

@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_lure_loop_of_eq16(name):
    """``AWLoop.lure(L)``: B1 = −B(L) = [Bp; L], B2 = B(L), C1 = C2 = C, D21 = I, D22 = 0,
    Cz = Cp_c, the sector and the state partition [plant; controller]; and
    ``closed_loop_matrices`` is the (A, C) of the assembly."""
    plant, ctrl = SYSTEMS[name]()
    loop = assemble_loop(plant, ctrl)
    L = gain_for(ctrl, plant, seed=5)
    lp = loop.lure(L)
    m = plant.ninputs
    np.testing.assert_array_equal(lp.A, loop.A)
    np.testing.assert_array_equal(lp.B1, np.vstack([plant.B, L]))
    np.testing.assert_array_equal(lp.B2, -np.vstack([plant.B, L]))
    np.testing.assert_array_equal(lp.C1, loop.C)
    np.testing.assert_array_equal(lp.C2, loop.C)
    np.testing.assert_array_equal(lp.D21, np.eye(m))
    np.testing.assert_array_equal(lp.D22, np.zeros((m, m)))
    np.testing.assert_array_equal(lp.Cz, loop.Cp_c)
    np.testing.assert_array_equal(lp.sector, loop.sector)
    assert lp.states == (("plant", plant.nstates), ("controller", ctrl.nstates))
    assert (lp.n, lp.m, lp.m1) == (loop.n, m, m)
    A, C = closed_loop_matrices(plant.A, plant.B, plant.C, ctrl.A, ctrl.B, ctrl.C, ctrl.D)
    np.testing.assert_array_equal(A, loop.A)
    np.testing.assert_array_equal(C, loop.C)


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_lure_loop_transform_same_system(name):
    """``LureLoop.transform(T)`` changes coordinates only: every channel's transfer matrix
    (own numpy evaluation) is unchanged."""
    plant, ctrl = SYSTEMS[name]()
    loop = assemble_loop(plant, ctrl)
    lp = loop.lure(gain_for(ctrl, plant, seed=2))
    rng = np.random.default_rng(1)
    T = np.eye(lp.n) + 0.3 * rng.standard_normal((lp.n, lp.n))
    tl = lp.transform(T)
    for w in OMEGAS:
        for B in ("B1", "B2"):
            for C in ("C1", "C2", "Cz"):
                np.testing.assert_allclose(
                    tf_eval(tl.A, getattr(tl, B), getattr(tl, C), w),
                    tf_eval(lp.A, getattr(lp, B), getattr(lp, C), w), rtol=1e-7, atol=1e-10)
    np.testing.assert_array_equal(tl.D21, lp.D21)
    np.testing.assert_array_equal(tl.D22, lp.D22)


def test_scalar_gain_is_validated_everywhere():
    """A scalar AW gain of a SISO loop is accepted by ``gain``, ``B``, ``lure`` and
    ``mismatch_system`` alike (B(L) = −[Bp; L] by eq. 9)."""
    loop = assemble_loop(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
                         ([[0.0]], [[1.0]], [[2.0]], [[1.0]]))
    np.testing.assert_array_equal(loop.B(0.5), [[-1.0], [-0.5]])
    np.testing.assert_array_equal(loop.lure(0.5).B1, [[1.0], [0.5]])
    assert mismatch_system(loop, 0.5).nstates == 2
    with pytest.raises(DimensionError):
        loop.B([[1.0, 2.0]])
