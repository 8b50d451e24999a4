"""The control weight's high-frequency roll-off and "our" regulator designed with it
(Caballero et al. 2004, sec. 7.2, eqs. 12-14): the weight's closed forms, its validation, the
design's cost beside eqs. 15/16, its high-frequency gain beside eq. 16's, its fastest poles
against the 0.9 ms loop's Nyquist frequency and its margins on eq. 9."""

import math
import warnings

import control as ct
import numpy as np
import pytest

from biped_zmp.design import chain, hinf
from biped_zmp.design.reduction_comparison import reduction_comparison
from biped_zmp.design.robustness import loop_margins, our_controllers
from biped_zmp.design.weights import ControlWeightRolloff, MixedSensitivityWeights
from biped_zmp.paper import equations as pm
from biped_zmp.report.reduction_report import format_comparison

W = np.logspace(-3, 5, 2000)


def _resp(sys, w=W):
    return np.asarray(ct.frequency_response(sys, w).complex).reshape(-1)


@pytest.fixture(scope="module")
def ours():
    return chain.design_reduced_regulator()


@pytest.fixture(scope="module")
def plain():
    return chain.design_reduced_regulator(chain.REDUCED_ORDER, None)


@pytest.fixture(scope="module")
def analysed():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return our_controllers()


# ------------------------------------------------------------------------------- the weight
@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("corner, ratio", [(10.0, 1000.0), (3.0, 50.0)])
def test_rolloff_weight_closed_forms(order, corner, ratio):
    """W_u(0) = w_u, |W_u(inf)| = r w_u, |W_u(j w_c)| = w_u (2/(1 + 1/q^2))^(n/2), q = r^(1/n)."""
    roll = ControlWeightRolloff(corner, ratio, order)
    w_u = roll.transfer_function(0.15)
    q = ratio ** (1.0 / order)
    assert roll.pole_rad_s == pytest.approx(corner * q, rel=1e-12)
    assert w_u.dcgain() == pytest.approx(0.15, rel=1e-12)
    assert abs(complex(w_u(1e12j))) == pytest.approx(0.15 * ratio, rel=1e-6)
    at_corner = 0.15 * (2.0 / (1.0 + 1.0 / q**2)) ** (order / 2)
    assert abs(complex(w_u(1j * corner))) == pytest.approx(at_corner, rel=1e-12)
    assert np.all(w_u.poles().real < 0) and np.all(w_u.zeros().real < 0)
    weights = MixedSensitivityWeights.paper().with_rolloff(roll)
    assert weights.w_u_dc == pytest.approx(0.15, rel=1e-12)
    assert weights.w_u_high_frequency == pytest.approx(0.15 * ratio, rel=1e-12)
    assert weights.w_u_system().nstates == order


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"corner_rad_s": 0.0}, "ControlWeightRolloff.corner_rad_s = 0.0"),
        ({"corner_rad_s": math.inf}, "ControlWeightRolloff.corner_rad_s"),
        ({"high_frequency_ratio": 1.0}, r"ControlWeightRolloff.high_frequency_ratio = 1.0 .*\(1, "),
        ({"high_frequency_ratio": 0.5}, "ControlWeightRolloff.high_frequency_ratio"),
        ({"order": 3}, r"ControlWeightRolloff.order = 3 .*\[1, 2\]"),
        ({"order": 1.0}, "ControlWeightRolloff.order"),
    ],
)
def test_bad_rolloff(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ControlWeightRolloff(**kwargs)


def test_rolloff_needs_a_constant_w_u():
    dynamic = MixedSensitivityWeights.paper().with_rolloff(chain.ROLLOFF)
    with pytest.raises(ValueError, match="rolloff needs a constant W_u"):
        dynamic.with_rolloff(chain.ROLLOFF)
    with pytest.raises(ValueError, match="rolloff must be a ControlWeightRolloff"):
        MixedSensitivityWeights.paper().with_rolloff(10.0)
    assert MixedSensitivityWeights.paper().with_rolloff(None).w_u == pm.W_U


# ------------------------------------------------------------------------- the design
def test_cost_with_dynamic_w_u_against_the_frequency_formula(ours):
    """||W_u C S|| with W_u(s), against |W_u C/(1 - G_Pe C)| evaluated on a grid (S for
    e = zmp - zmp_ref, docs/readings.md (a))."""
    c = ours.reduced_scaled
    weights = ours.full.weights
    s = 1.0 / (1.0 - _resp(pm.plant_gpe()) * _resp(c))
    grid_peak = np.max(np.abs(_resp(weights.w_u) * _resp(c) * s))
    assert ours.cost.w_u_c_s.value == pytest.approx(grid_peak, rel=1e-3)
    wp_peak = np.max(np.abs(_resp(weights.w_p) * s))
    assert ours.cost.w_p_s.value == pytest.approx(wp_peak, rel=1e-3)


def test_reduced_ours_is_stable_on_eq9_with_poles_well_below_nyquist(ours, plain):
    """Closed loop with eq. 9 stable; the controller's and the loop's fastest poles below a
    fifth of pi/0.9 ms. Eq. 12's constant W_u gives -970 +- 971j, which this bound rejects."""
    assert chain.NYQUIST_RAD_S == pytest.approx(math.pi / 0.9e-3, rel=1e-12)
    bound = chain.NYQUIST_RAD_S / 5
    margins = loop_margins(ours.reduced_unscaled)
    assert margins["closed_loop_stable"]
    assert ours.fastest_reduced_pole_rad_s < bound
    assert margins["fastest_closed_loop_pole_rad_s"] < bound
    assert ours.cost.stable and np.all(ours.cost.closed_loop_poles.real < 0)
    assert plain.fastest_reduced_pole_rad_s > bound
    assert np.min(np.abs(plain.reduced_scaled.poles() - (-970.15 + 971.05j))) < 1.0


def test_high_frequency_gain_beside_eq16(ours, plain):
    """Leading coefficient k of C ~ k/s (unscaled): eq. 16's is Du/De x the printed -4.015.
    The roll-off brings |k| below eq. 16's; eq. 12's constant W_u leaves it over 100 times."""
    eq16 = hinf.high_frequency_gain(chain.paper_regulator("eq16"))
    assert eq16.relative_degree == 1
    assert eq16.leading_coefficient == pytest.approx(-4.015 * pm.DU_OVER_DE, rel=1e-9)
    # against the response itself: j w C(j w) -> k
    w = 1e7
    for design in (ours, plain):
        hf = design.high_frequency_gain
        assert hf.relative_degree == 1 and hf.limit == 0.0
        approx = complex(1j * w * complex(np.ravel(design.reduced_unscaled(1j * w))[0]))
        assert approx.real == pytest.approx(hf.leading_coefficient, rel=1e-3)
    assert abs(ours.high_frequency_gain.leading_coefficient) < abs(eq16.leading_coefficient)
    assert abs(plain.high_frequency_gain.leading_coefficient) > 100 * abs(eq16.leading_coefficient)


def test_high_frequency_gain_closed_form():
    """k (s + a)/(s (s + b)) ~ k/s; k/(s + a)^2 ~ k/s^2; a biproper 2(s + 1)/(s + 3) -> 2."""
    g1 = hinf.high_frequency_gain(ct.tf([-3.0, -6.0], [1.0, 5.0, 0.0]))
    assert (g1.relative_degree, g1.sign) == (1, -1)
    assert g1.leading_coefficient == pytest.approx(-3.0, rel=1e-12)
    g2 = hinf.high_frequency_gain(ct.tf([7.0], [1.0, 2.0, 1.0]))
    assert g2.relative_degree == 2 and g2.leading_coefficient == pytest.approx(7.0, rel=1e-12)
    g0 = hinf.high_frequency_gain(ct.tf([2.0, 2.0], [1.0, 3.0]))
    assert g0.relative_degree == 0 and g0.limit == pytest.approx(2.0, rel=1e-12)


@pytest.mark.parametrize("name", ["eq16", "ours"])
def test_loop_margins_against_the_closed_loop(name, ours):
    """Scaling the loop by the gain margin puts it on the edge: stable 0.1 % below, unstable
    0.1 % above; at the crossover |L| = 1 and 180 + arg L = the phase margin."""
    c = chain.paper_regulator("eq16") if name == "eq16" else ours.reduced_unscaled
    m = loop_margins(c)
    g = ct.ss(pm.plant_gp())
    for factor, stable in ((1 - 1e-3, True), (1 + 1e-3, False)):
        cl = ct.feedback(-(g * ct.ss(c)) * (m["gain_margin"] * factor), 1)
        assert bool(np.all(cl.poles().real < 0)) is stable
    loop = complex(-_resp(g, [m["crossover_rad_s"]])[0] * _resp(c, [m["crossover_rad_s"]])[0])
    assert abs(loop) == pytest.approx(1.0, rel=1e-6)
    assert 180.0 + math.degrees(np.angle(loop)) == pytest.approx(m["phase_margin_deg"], abs=1e-4)


def test_summary_reports_cost_and_gain_beside_eq15_eq16(analysed, ours, plain):
    """our_controllers' summary: cost of eq. 14 on G_Pe (paper's weights) for eqs. 15, 16 and
    ours, each as hinf computes it, and the high-frequency gain over eq. 16's."""
    _, info = analysed
    comparison = info["comparison"]
    assert set(comparison) == {"eq15", "eq16", "ours", "ours_constant_w_u"}
    gpe = pm.plant_gpe()
    paper_weights = MixedSensitivityWeights.paper()
    for name, printed in (("eq15", pm.controller_eq15()), ("eq16", pm.controller_eq16())):
        cost = hinf.mixed_sensitivity_cost(gpe, printed)
        assert comparison[name]["cost_eq14"] == pytest.approx(cost.stacked.value, rel=1e-6)
    for name, design in (("ours", ours), ("ours_constant_w_u", plain)):
        cost = hinf.mixed_sensitivity_cost(gpe, design.reduced_scaled, paper_weights)
        assert comparison[name]["cost_eq14"] == pytest.approx(cost.stacked.value, rel=1e-6)
        assert comparison[name]["gamma_optimal"] == design.gamma_optimal
        k = design.high_frequency_gain.leading_coefficient
        assert comparison[name]["high_frequency_gain_over_eq16"] == pytest.approx(
            k / (-4.015 * pm.DU_OVER_DE), rel=1e-9
        )
    assert comparison["ours"]["cost_design_weights"] == pytest.approx(
        ours.cost.stacked.value, rel=1e-6
    )
    assert info["rolloff"] == chain.ROLLOFF.to_dict()
    assert info["high_frequency_gain_unscaled"] == ours.high_frequency_gain.to_dict()
    assert info["full_order"] == 10


def test_reduction_report_table(ours):
    rows = reduction_comparison()
    assert set(rows) == {"eq15", "ours", "ours_constant_w_u", "eq16"}
    assert rows["ours"]["high_frequency_gain"] == ours.high_frequency_gain.leading_coefficient
    assert rows["ours"]["fastest_pole_rad_s"] == pytest.approx(
        ours.fastest_reduced_pole_rad_s, rel=1e-9
    )
    text = format_comparison(rows).splitlines()
    assert text[0].startswith("controller (reduced, order 6) | cost eq. 14 on G_Pe")
    assert [line.split(" | ")[0] for line in text[1:5]] == list(rows)
