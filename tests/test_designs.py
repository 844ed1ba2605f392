"""The one interface to the synthesis methods, ``aw.designs.design``: each method returns the
one result type, equal to the method's own function; a setting a method does not take is
refused, never ignored."""

from __future__ import annotations

import numpy as np
import pytest

from aw.core.compensator import full_order, reduced_model
from aw.core.structured import structured_design
from aw.core.synthesis import Design, nominal_design, robust_design
from aw.designs import METHODS, design
from aw.errors import AWInputError
from aw.examples import servo_loop
from aw.iqc.design import l2_design
from aw.iqc.dynamic import (
    full_order_design,
    h2_compensator,
    reduced_order_design,
    robust_compensator,
)


@pytest.fixture(scope="module")
def loop():
    return servo_loop()


def test_every_method_returns_a_verified_design_equal_to_its_own_function(loop):
    own = {"nominal": nominal_design(loop, feedthrough="offdiagonal"),
           "robust": robust_design(loop, alpha=(1.0, 0.1)),
           "structured": structured_design(loop, alpha=(1.0, 0.1))[0],
           "l2": l2_design(loop), "full_order": full_order_design(loop, effort=0.5),
           "robust_dynamic": robust_compensator(
               loop, full_order(loop, np.zeros((loop.m, loop.n_plant))), alpha=(1.0, 0.1)),
           "reduced_order": reduced_order_design(loop, 2),
           "h2_dynamic": h2_compensator(loop, reduced_model(loop, 2), Rc=[1.0, 2.0])}
    settings = {"nominal": {"feedthrough": "offdiagonal"}, "robust": {"alpha": (1.0, 0.1)},
                "structured": {"alpha": (1.0, 0.1)}, "l2": {}, "full_order": {"effort": 0.5},
                "robust_dynamic": {"alpha": (1.0, 0.1)}, "reduced_order": {"order": 2},
                "h2_dynamic": {"order": 2, "Rc": [1.0, 2.0]}}
    assert set(own) | {"regional", "small_gain"} == set(METHODS)  # those two: below
    for method, ref in own.items():
        d = design(loop, method, **settings[method])
        assert isinstance(d, Design) and d.verified, method
        assert d.method == ref.method
        assert np.array_equal(d.L, ref.L), method
    for method in ("full_order", "robust_dynamic", "reduced_order", "h2_dynamic"):
        got = design(loop, method, **settings[method]).compensator
        assert np.array_equal(got.A, own[method].compensator.A), method
        assert np.array_equal(got.B, own[method].compensator.B), method
    assert design(loop, "l2", output="deviation").method.endswith("deviation y_unc − y)")
    assert design(loop, "l2").l2_bound > 0 and design(loop, "l2").h2_bound is None
    assert design(loop, "nominal", feedthrough="offdiagonal").L_tilde is not None
    # the robust dynamic design on a truncation keeps that truncation's dynamics
    assert design(loop, "robust_dynamic", alpha=(1.0, 0.1), order=2).compensator.order == 2
    # the robust full-order design: the ball is a setting of full_order
    robust = design(loop, "full_order", effort=0.5, ball=2.0)
    assert robust.verified and robust.gamma_certified == 2.0
    with pytest.raises(AWInputError, match="does not take ball"):
        design(loop, "reduced_order", order=2, ball=2.0)
    with pytest.raises(AWInputError, match="needs its order"):
        design(loop, "reduced_order")


@pytest.mark.parametrize("method, setting", [("nominal", {"alpha": (1.0, 1.0)}),
                                             ("l2", {"Rc": [1.0, 2.0]}),
                                             ("structured", {"feedthrough": "full"}),
                                             ("nominal", {"dscale": [1.0, 1.0]}),
                                             ("h2_dynamic", {"alpha": (1.0, 1.0)}),
                                             ("h2_dynamic", {"effort": 1.0})])
def test_a_setting_the_method_does_not_take_is_refused(loop, method, setting):
    with pytest.raises(AWInputError, match=f"method '{method}' does not take"):
        design(loop, method, **setting)


def test_the_regional_and_small_gain_methods_wrap_their_results():
    from aw.core.loop import assemble_loop
    from aw.core.regional import regional_design
    from aw.core.synthesis import best_small_gain

    unstable = assemble_loop(([[1.0]], [[1.0]], [[1.0]], [[0.0]]),
                             ([[0.0]], [[1.0]], [[2.0]], [[3.0]]), saturation=([-1.0], [1.0]),
                             stable_plant=False)
    d = design(unstable, "regional", objective="axes")
    ref = regional_design(unstable, objective="axes")
    assert d.verified and d.region is not None and d.region.beta == pytest.approx(ref.beta)
    assert np.array_equal(d.L, d.region.L)
    loop = servo_loop()
    s = design(loop, "small_gain")
    g, L, _ = best_small_gain(loop)
    assert s.verified and s.gamma_certified == pytest.approx(g) and np.array_equal(s.L, L)


def test_an_unknown_method_is_refused(loop):
    with pytest.raises(AWInputError, match="method must be one of"):
        design(loop, "hinf")
