"""One design chain for "our" controller: what the robustness analysis (small-gain table,
Nyquist figure) reports is the controller the cascade simulates (design.chain)."""

import control as ct
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from biped_zmp.design import chain, hinf
from biped_zmp.design.reduction import stochastic_balanced_truncation
from biped_zmp.design.robustness import our_controllers, small_gain_test
from biped_zmp.paper import equations as pm


@pytest.fixture(scope="module")
def cascade_design():
    return chain.design_reduced_regulator()


@pytest.fixture(scope="module")
def analysed():
    return our_controllers()


def _assert_same_realization(a, b):
    for m in "ABCD":
        assert_array_equal(getattr(a, m), getattr(b, m), err_msg=m)


def test_analysed_controller_is_the_simulated_one(cascade_design, analysed):
    controllers, info = analysed
    _assert_same_realization(controllers["ours_reduced"], cascade_design.reduced_unscaled)
    _assert_same_realization(controllers["ours_full"], cascade_design.full_unscaled)
    assert info["bst_error_bound"] == cascade_design.reduction.error_bound
    assert info["bst_error_bound"] == cascade_design.bst_error_bound
    assert info["bst_marginal"] == "factor" == chain.REDUCTION_MARGINAL
    assert info["gamma"] == cascade_design.gamma
    assert info["gamma_optimal"] == cascade_design.gamma_optimal
    assert info["reduced_cost"] == cascade_design.cost.stacked.value


def test_defaults_are_what_the_cascade_ran(cascade_design):
    """1.01 gamma_opt, BST to order 6 with alpha = -0.1, the near-integrator factored out."""
    d = cascade_design
    assert d.gamma == pytest.approx(chain.GAMMA_MARGIN * d.gamma_optimal, rel=1e-12)
    assert d.gamma_optimal == pytest.approx(2.5741, rel=1e-3)
    assert d.full.order == 9 and d.reduction.order == 6 and d.reduced_scaled.nstates == 6
    assert d.reduction.alpha == chain.KEEP_POLES_ABOVE == -0.1
    assert d.reduction.marginal == "factor" and d.reduction.n_unreduced == 1
    assert np.min(np.abs(d.reduced_scaled.poles() + 0.02)) < 1e-9  # W_P's pole kept exactly
    # Built step by step, the chain gives the same reduction.
    red = stochastic_balanced_truncation(d.full.controller, 6, alpha=-0.1, marginal="factor")
    _assert_same_realization(red.reduced, d.reduced_scaled)
    assert red.error_bound == d.bst_error_bound


def test_reduced_unscaled_is_du_over_de_times_scaled(cascade_design):
    d = cascade_design
    w = np.logspace(-2, 3, 50)
    resp = [
        np.asarray(ct.frequency_response(s, w).complex).reshape(-1)
        for s in (d.reduced_unscaled, d.reduced_scaled)
    ]
    assert_allclose(resp[0], pm.DU_OVER_DE * resp[1], rtol=1e-12)
    assert d.reduced_unscaled.input_labels == ["zmp_error"]
    assert d.reduced_unscaled.output_labels == ["trunk_motor_angle"]


def test_reported_numbers(cascade_design, analysed):
    """The reduced controller's cost of eq. 14, BST bound and small-gain peak on eq. 9 / eq. 10
    (the numbers docs/reduction.md quotes)."""
    d = cascade_design
    assert d.cost.stable
    assert d.cost.stacked.value == pytest.approx(3.062, abs=2e-3)
    assert d.bst_error_bound == pytest.approx(0.1465, abs=1e-3)
    peaks = small_gain_test(pm.plant_gp(), analysed[0]["ours_reduced"], pm.uncertainty_weight_wg())
    assert peaks.nominal_stable and not peaks.passes
    assert peaks.peak == pytest.approx(d.cost.w_g_t.value, rel=1e-6)
    assert peaks.peak == pytest.approx(2.729, abs=2e-3)


def test_split_is_still_available_and_differs(cascade_design):
    """The additive split of the kept pole is a different (older) reduction."""
    controllers, info = our_controllers(marginal="split")
    assert info["bst_marginal"] == "split"
    assert not np.array_equal(controllers["ours_reduced"].A, cascade_design.reduced_unscaled.A)
    assert info["bst_error_bound"] == pytest.approx(0.0682, abs=1e-3)


def test_end_regulator_uses_the_chain():
    ratio, end = chain.design_end_regulator(250.0)
    assert 0.4 < ratio < 0.6
    plant = ct.ss(
        ratio * pm.plant_gpe(), inputs=["trunk_motor_angle_scaled"], outputs=["zmp_scaled"]
    )
    again = chain.design_regulator(plant=plant)
    _assert_same_realization(again.reduced_unscaled, end.reduced_unscaled)
    assert end.reduction.marginal == "factor" and end.cost.stable


def test_paper_regulator_and_bad_input():
    eq16 = chain.paper_regulator("eq16")
    _assert_same_realization(eq16, hinf.unscaled_controller(pm.controller_eq16()))
    with pytest.raises(ValueError, match="equation = 'eq17' is outside the allowed range"):
        chain.paper_regulator("eq17")
    with pytest.raises(ValueError, match="gamma_margin"):
        chain.design_regulator(gamma_margin=0.9)
    with pytest.raises(ValueError, match="order"):
        chain.design_regulator(order=0)
