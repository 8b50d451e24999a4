"""One design chain for "our" controller: what the robustness analysis (small-gain table,
Nyquist figure) reports is the controller the cascade simulates (design.chain)."""

import warnings
from pathlib import Path

import control as ct
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from biped_zmp.design import chain, hinf
from biped_zmp.design.reduction import stochastic_balanced_truncation
from biped_zmp.design.robustness import our_controllers, small_gain_test
from biped_zmp.design.weights import MixedSensitivityWeights
from biped_zmp.paper import equations as pm


@pytest.fixture(scope="module")
def cascade_design():
    return chain.design_reduced_regulator()


@pytest.fixture(scope="module")
def analysed():
    return our_controllers()


@pytest.fixture(scope="module")
def constant_w_u_design():
    """The paper's weights exactly (eq. 12's constant W_u)."""
    return chain.design_reduced_regulator(chain.REDUCED_ORDER, None)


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
    """W_u rolled off (chain.ROLLOFF), 1.01 gamma_opt, BST to order 6 with alpha = -0.1, the
    near-integrator factored out."""
    d = cascade_design
    assert d.rolloff == chain.ROLLOFF and not d.full.weights.w_u_is_constant
    assert d.gamma == pytest.approx(chain.GAMMA_MARGIN * d.gamma_optimal, rel=1e-12)
    # gamma_opt against mixsyn called directly with W_u built here from its definition
    w_c, r = chain.ROLLOFF.corner_rad_s, chain.ROLLOFF.high_frequency_ratio
    w_u = ct.ss(ct.tf([pm.W_U / w_c, pm.W_U], [1.0 / (w_c * r), 1.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # augw's use of connect()
        _, _, (gamma_opt, _) = ct.mixsyn(
            ct.ss(pm.plant_gpe()),
            ct.ss(pm.performance_weight_wp_printed()),
            w_u,
            ct.ss(pm.uncertainty_weight_wg()),
        )
    assert d.gamma_optimal == pytest.approx(gamma_opt, rel=1e-6)
    # plant (4) + W_G (4) + W_P (1) + the roll-off's lead (1)
    assert d.full.order == 10 and d.reduction.order == 6 and d.reduced_scaled.nstates == 6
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


REDUCTION_DOC = Path(__file__).resolve().parents[1] / "docs" / "reduction.md"


def _reduction_doc_row(label: str) -> list[str]:
    """The cells of docs/reduction.md's sixth-order table row that starts with ``label``."""
    for line in REDUCTION_DOC.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0].startswith(label) and len(cells) == 6:
            return cells
    raise AssertionError(f"docs/reduction.md has no row {label!r}")


def _quoted(cell: str) -> float:
    return float(cell.split()[0])


@pytest.mark.parametrize(
    "rolloff, label",
    [("default", "W_u rolled off (the default"), (None, "eq. 12's constant W_u (`rolloff=None`)")],
)
def test_the_numbers_docs_reduction_quotes_are_the_designs(rolloff, label):
    """The reduced controller's BST bound, ||W_G T||, cost of eq. 14 (under its own weights)
    and small-gain peak on eq. 9 / eq. 10, with and without the roll-off, are what
    docs/reduction.md's table prints, to its printed digits."""
    # design | reduction | BST bound | ||W_G T|| | cost of eq. 14 | small-gain peak
    bound, w_g_t, cost, sg_peak = (_quoted(c) for c in _reduction_doc_row(label)[2:])
    d = chain.design_reduced_regulator(chain.REDUCED_ORDER, rolloff)
    controllers, _ = our_controllers(rolloff=rolloff)
    assert d.cost.stable
    assert round(d.cost.stacked.value, 3) == cost
    assert round(d.cost.w_g_t.value, 3) == w_g_t
    assert round(d.bst_error_bound, 4) == bound
    peaks = small_gain_test(pm.plant_gp(), controllers["ours_reduced"], pm.uncertainty_weight_wg())
    assert peaks.nominal_stable and not peaks.passes
    assert peaks.peak == pytest.approx(d.cost.w_g_t.value, rel=1e-6)
    assert round(peaks.peak, 3) == sg_peak


def test_constant_w_u_design_is_the_paper_weights(constant_w_u_design):
    """rolloff=None and explicit paper weights (used as given) are one design; it is the
    ninth-order one at 1.01 gamma_opt of the paper's problem (eqs. 10-14)."""
    d = constant_w_u_design
    assert d.rolloff is None and d.full.weights.w_u_is_constant and d.full.order == 9
    assert d.gamma_optimal == hinf.synthesize().gamma
    explicit = chain.design_regulator(weights=MixedSensitivityWeights.paper())
    assert explicit.rolloff is None
    _assert_same_realization(explicit.reduced_unscaled, d.reduced_unscaled)
    controllers, info = our_controllers(rolloff=None)
    _assert_same_realization(controllers["ours_reduced"], d.reduced_unscaled)
    assert info["rolloff"] is None and "ours_constant_w_u" not in info["comparison"]


def test_split_is_still_available_and_differs(constant_w_u_design):
    """The additive split of the kept pole is a different (older) reduction."""
    controllers, info = our_controllers(marginal="split", rolloff=None)
    assert info["bst_marginal"] == "split"
    assert not np.array_equal(controllers["ours_reduced"].A, constant_w_u_design.reduced_unscaled.A)
    # The split's bound is the truncation's own, recomputed from the full controller (its closed
    # form over the discarded Hankel singular values is checked in test_reduction).
    full = constant_w_u_design.full.controller
    split = stochastic_balanced_truncation(full, 6, alpha=chain.KEEP_POLES_ABOVE, marginal="split")
    assert info["bst_error_bound"] == split.error_bound
    assert split.error_bound != constant_w_u_design.bst_error_bound


def test_end_regulator_uses_the_chain():
    ratio, end = chain.design_end_regulator(250.0)
    assert 0.4 < ratio < 0.6
    plant = ct.ss(
        ratio * pm.plant_gpe(), inputs=["trunk_motor_angle_scaled"], outputs=["zmp_scaled"]
    )
    again = chain.design_regulator(plant=plant)
    _assert_same_realization(again.reduced_unscaled, end.reduced_unscaled)
    assert end.reduction.marginal == "factor" and end.cost.stable
    assert end.rolloff == chain.ROLLOFF
    synthesized = chain.end_regulator("ours", 250.0, "synthesis")
    assert synthesized.ratio == ratio and synthesized.method == "synthesis"
    _assert_same_realization(synthesized.design.reduced_unscaled, end.reduced_unscaled)
    _assert_same_realization(synthesized.regulator, end.reduced_unscaled)


def test_scaled_centre_end_regulator_is_the_chains_centre():
    """The scaled-centre C_red_E of "ours" is the chain's reduced regulator over the ratio."""
    end = chain.end_regulator("ours", 250.0, "scaled_centre")
    centre = chain.design_reduced_regulator().reduced_unscaled
    w = np.logspace(-2, 3, 50)
    got = np.asarray(ct.frequency_response(end.regulator, w).complex).reshape(-1)
    want = np.asarray(ct.frequency_response(centre, w).complex).reshape(-1) / end.ratio
    assert_allclose(got, want, rtol=1e-12)
    assert end.design is None


def test_paper_regulator_and_bad_input():
    eq16 = chain.paper_regulator("eq16")
    _assert_same_realization(eq16, hinf.unscaled_controller(pm.controller_eq16()))
    with pytest.raises(ValueError, match="equation = 'eq17' is outside the allowed range"):
        chain.paper_regulator("eq17")
    with pytest.raises(ValueError, match="gamma_margin"):
        chain.design_regulator(gamma_margin=0.9)
    with pytest.raises(ValueError, match="order"):
        chain.design_regulator(order=0)
    with pytest.raises(ValueError, match="rolloff = 'steep' is outside the allowed range"):
        chain.design_regulator(rolloff="steep")
