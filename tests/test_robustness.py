"""Small-gain robust stability, family-member loops and the analysis commands (Caballero et al.
2004, sec. 7.2, Fig. 19)."""

import json
import math

import control as ct
import numpy as np
import pytest

from biped_zmp.design import hinf
from biped_zmp.design.robustness import (
    member_loop_analysis,
    our_controllers,
    paper_controllers,
    small_gain_table,
    small_gain_test,
)
from biped_zmp.paper import equations as pm
from biped_zmp.pipeline.frequency import linearize_command, nyquist_command, synthesize_command
from biped_zmp.sysid.identification import IdentificationResult, identify_lti
from biped_zmp.sysid.linearize import linearize_prototype

# gamma_opt of the paper's problem is 2.574 (biped_zmp.design.hinf); 1.01 x that skips the search.
GAMMA_LEVEL = 2.6


def test_small_gain_closed_form():
    """G = 1/(s+1), C = k, W = w: T = k/(s+1+k), ||W T|| = w k/(1+k) at w = 0."""
    g = ct.tf([1.0], [1.0, 1.0])
    for k, w, passes in ((1.0, 1.5, True), (4.0, 1.5, False)):
        r = small_gain_test(g, ct.tf([k], [1.0]), ct.tf([w], [1.0]), error_sign=+1)
        assert r.nominal_stable
        assert r.peak == pytest.approx(w * k / (1 + k), rel=1e-6)
        assert r.passes is passes
        assert r.peak_frequency_rad_s < 1e-2
    unstable = small_gain_test(g, ct.tf([-4.0], [1.0]), ct.tf([1.0], [1.0]), error_sign=+1)
    assert not unstable.nominal_stable and not unstable.passes and math.isinf(unstable.peak)


def test_paper_controllers_small_gain_as_it_comes_out():
    """||W_G T|| for eqs. 15 and 16 with eq. 10 on eq. 9: computed consistently (system_norm
    = grid peak, same as hinf's mixed-sensitivity cost, unchanged by the Du/De scaling);
    the values (2.42 at 31.9 rad/s and 2.44 at 31.8 rad/s) fail the test: the printed
    controllers do not satisfy the small-gain condition for the eq. 10 set."""
    controllers = paper_controllers()
    results = {}
    for name, printed in (("eq15", pm.controller_eq15()), ("eq16", pm.controller_eq16())):
        r = small_gain_test(pm.plant_gp(), controllers[name], pm.uncertainty_weight_wg())
        scaled = small_gain_test(pm.plant_gpe(), printed, pm.uncertainty_weight_wg())
        cost = hinf.mixed_sensitivity_cost(pm.plant_gpe(), printed)
        assert r.nominal_stable
        assert r.peak == pytest.approx(r.grid_peak, rel=1e-3)
        assert r.peak == pytest.approx(scaled.peak, rel=1e-6)
        assert r.peak == pytest.approx(cost.w_g_t.value, rel=1e-6)
        assert r.passes == (r.peak < 1.0)
        results[name] = r
    for name, r in results.items():
        # Independently of python-control's norm: |W_G G C / (1 - G C)| (e = zmp - zmp_ref)
        # from the transfer functions' coefficients by numpy.polyval on a fine grid.
        w = np.logspace(0.0, 2.5, 40001)
        s = 1j * w

        def value(tf, s=s):
            return np.polyval(tf.num[0][0], s) / np.polyval(tf.den[0][0], s)

        loop = value(ct.tf(pm.plant_gp())) * value(ct.tf(controllers[name]))
        peak = np.max(np.abs(value(ct.tf(pm.uncertainty_weight_wg())) * loop / (1.0 - loop)))
        assert r.peak == pytest.approx(peak, rel=1e-4)
    for r in results.values():
        assert not r.passes
        assert 25.0 < r.peak_frequency_rad_s < 40.0


@pytest.fixture(scope="module")
def ours():
    return our_controllers(gamma_level=GAMMA_LEVEL)


def test_our_controllers_full_and_reduced(ours):
    controllers, info = ours
    # Eq. 14's ninth order, plus one state for the control weight's roll-off.
    assert info["full_order"] == 9 + (info["rolloff"] is not None) and info["reduced_order"] == 6
    assert info["reduced_stable"]
    table = small_gain_table(
        {"eq9": pm.plant_gp()}, controllers, {"eq9": pm.uncertainty_weight_wg()}
    )
    by_name = {r.controller: r for r in table}
    assert by_name["ours_full"].peak == pytest.approx(info["full_peaks"][0], rel=1e-4)
    assert by_name["ours_reduced"].peak == pytest.approx(info["reduced_peaks"][0], rel=1e-4)
    for r in table:
        assert r.nominal_stable
        assert r.passes == (r.peak < 1.0)


def test_member_loop_analysis():
    """Loop samples are -G_i C; an exact member has index 0 and the nominal's distance."""
    c = paper_controllers()["eq16"]
    w = np.logspace(-1, math.log10(30), 12)
    exact = identify_lti(
        pm.plant_gp(),
        (1.0,),
        w,
        settle_time_s=2.0,
        min_measure_time_s=1.0,
        samples_per_period=64,
        max_sample_period_s=0.02,
    ).families[1.0]
    scaled = pm.plant_gp() * 1.3
    other = identify_lti(
        scaled,
        (1.0,),
        w,
        settle_time_s=2.0,
        min_measure_time_s=1.0,
        samples_per_period=64,
        max_sample_period_s=0.02,
    ).families[1.0]
    out = member_loop_analysis({"exact": exact, "x1.3": other}, pm.plant_gp(), c)
    gc = np.asarray(ct.frequency_response(pm.plant_gp() * c, w).complex).reshape(-1)
    np.testing.assert_allclose(out["exact"]["L"], -gc, rtol=2e-2)
    assert out["exact"]["small_gain_index"] < 0.02
    assert out["x1.3"]["small_gain_index"] == pytest.approx(
        0.3 * np.max(np.abs(gc / (gc - 1))), rel=0.05
    )
    assert out["x1.3"]["min_distance_to_minus_one"] < out["exact"]["min_distance_to_minus_one"]


def test_analysis_commands_write_figures_and_metrics(tmp_path, ours):
    lin_dir = tmp_path / "lin"
    m = linearize_command(lin_dir, trunk_motor_rad=(170.0, 270.0))
    assert (lin_dir / "bode_linearized.png").exists() and (lin_dir / "bode_linearized.svg").exists()
    saved = json.loads((lin_dir / "metrics.json").read_text())
    assert saved["calibration"]["inside_eq10_band_0p1_30"] is True
    assert m["loop"]["discrete"]["stable"]

    # A tiny identification result (linearized model, 2 "amplitudes") for the Nyquist command.
    g = linearize_prototype().minimal_trunk_to_zmp()
    w = np.logspace(-1, math.log10(30), 8)
    res = identify_lti(
        g,
        (20.0, 50.0),
        w,
        settle_time_s=2.0,
        min_measure_time_s=1.0,
        samples_per_period=64,
        max_sample_period_s=0.02,
    )
    ny_dir = tmp_path / "ny"
    ny_dir.mkdir()
    res.save_npz(ny_dir / "identification.npz")
    m = nyquist_command(ny_dir)
    for stem in ("fig19_nyquist_families", "fig18_controller_bode"):
        assert (ny_dir / f"{stem}.png").exists() and (ny_dir / f"{stem}.svg").exists()
    assert set(m["members"]) == {"eq15", "eq16"}
    assert json.loads((ny_dir / "metrics.json").read_text())["eq15_vs_eq16_0p1_100"]

    syn_dir = tmp_path / "syn"
    m = synthesize_command(syn_dir, gamma_level=GAMMA_LEVEL, identification=ny_dir)
    assert (syn_dir / "fig18_controller_bode_ours.svg").exists()
    names = {(r["controller"], r["plant"]) for r in m["small_gain"]}
    assert ("eq16", "eq9 / W_G eq10") in names and ("ours_reduced", "eq9 / W_G cover") in names
    assert isinstance(
        IdentificationResult.load_npz(ny_dir / "identification.npz").omega, np.ndarray
    )
