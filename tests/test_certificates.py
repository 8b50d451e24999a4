"""Robustness certificates (Caballero et al. 2004, secs. 7.2 and 10): mu against closed forms
and an independent LMI (dkpy), the delay weight, the disk margins, the RHP-zero bound, and the
switching certificate against forced-switching simulation."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import control as ct
import numpy as np
import pytest

from biped_zmp.cli.main import main
from biped_zmp.controllers.discrete_regulator import discretize_regulator
from biped_zmp.controllers.outer_loop_law import outer_loop_constants, outer_loop_law
from biped_zmp.controllers.outer_loop_params import ZmpControllerParams
from biped_zmp.design import certificates as ce
from biped_zmp.design import certificates_mu as cm
from biped_zmp.design import certificates_structure as cs
from biped_zmp.design import certificates_switching as sw
from biped_zmp.design import certificates_synthesis, chain
from biped_zmp.design.certificates_margins import disk_margin_analysis
from biped_zmp.design.certificates_synthesis import interpolation_bound, rhp_zero_rad_s
from biped_zmp.design.robustness import paper_controllers, small_gain_test
from biped_zmp.design.weights import MixedSensitivityWeights
from biped_zmp.experiments import results as R
from biped_zmp.experiments.switching_check import forced_switching_run
from biped_zmp.paper import equations as pm
from biped_zmp.pipeline.robustness import e6_switch_times
from biped_zmp.report.robustness_report import robustness_table
from biped_zmp.sysid.loop_functions import discrete_outer_loop_controller

T = pm.SAMPLE_PERIOD_S
EQ16 = paper_controllers()["eq16"]


@pytest.fixture(scope="module")
def structure():
    return cs.UncertaintyStructure(
        pm.uncertainty_weight_wg(),
        cs.smart_gain_range(0.0, 160.0),
        cs.delay_weight(cs.loop_delay_s()),
    )


@pytest.fixture(scope="module")
def loop_n(structure):
    return cs.loop_interconnection(EQ16, structure)


@pytest.fixture(scope="module")
def rs_and_rp(structure, loop_n):
    """(system, blocks) of robust stability and of robust performance (one more full block)."""
    nb = len(structure.blocks)
    return (
        (loop_n[:nb, :nb], structure.blocks),
        (loop_n, structure.blocks + [cs.Block("performance", "full", 1, 2)]),
    )


# ------------------------------------------------------------------------------ mu
def test_one_complex_block_is_the_small_gain_index():
    one = cs.UncertaintyStructure(pm.uncertainty_weight_wg())
    n = cs.loop_interconnection(EQ16, one, performance=False)
    omega = np.logspace(-2, 3, 200)
    m = cm.frequency_samples(n, omega)
    # |W_G T| from the package's own closed-loop maps, independently of the interconnection
    wgt = ct.ss(pm.uncertainty_weight_wg()) * ct.feedback(-ct.ss(pm.plant_gp()) * ct.ss(EQ16), 1)
    ref = np.abs(np.asarray(ct.frequency_response(wgt, omega).complex)).ravel()
    assert np.allclose(np.abs(m[0, 0]), ref, rtol=1e-7)
    assert np.allclose(cm.mu_upper_bound(m, one.blocks), ref, rtol=1e-7)
    res = cm.mu_analysis(n, one.blocks, lower_points=6)
    sg = small_gain_test(pm.plant_gp(), EQ16, pm.uncertainty_weight_wg())
    assert res.peak == pytest.approx(sg.peak, rel=1e-5)  # 2.436
    assert res.lower_peak == pytest.approx(res.peak, rel=1e-4)


def test_lower_bound_never_exceeds_upper_and_its_perturbation_destabilises(structure, rs_and_rp):
    for n_sys, blocks in rs_and_rp:
        res = cm.mu_analysis(n_sys, blocks, lower_points=8)
        upper_there = cm.mu_upper_bound(cm.frequency_samples(n_sys, res.lower_omega_rad_s), blocks)
        assert np.all(res.lower <= upper_there * (1 + 1e-6))
        # The search is worth its name: within 2 % of the upper bound at the peak.
        assert res.lower_peak >= 0.98 * res.peak
        # The worst perturbation found is a member of the structure of size 1/lower_peak...
        deltas = res.worst_perturbation
        size = max(abs(v) for v in deltas.values())
        assert size == pytest.approx(1.0 / res.lower_peak, rel=1e-6)
        assert abs(deltas["smart_gain"].imag) < 1e-12
    # ... and for RS it makes 1 + L singular for the perturbed plant at its frequency.
    res = cm.mu_analysis(*rs_and_rp[0], lower_points=4)
    d = res.worst_perturbation
    w = res.lower_peak_rad_s
    s = 1j * w
    g = structure.plant_gain * complex(pm.plant_gp()(s))
    wd = complex(structure.delay.weight(s))
    wg = complex(pm.uncertainty_weight_wg()(s))
    r = structure.gain.radius
    g_pert = g * (1 + wd * d["delay"]) * (1 + r * d["smart_gain"]) * (1 + wg * d["W_G"])
    assert abs(1 - g_pert * complex(EQ16(s))) < 1e-6  # L = -G C: 1 + L = 1 - G C


def test_one_point_reach_is_the_batch_reach_to_the_bit(rs_and_rp):
    # Nelder-Mead's one-point path must follow the batch's numbers exactly: the lower bound's
    # search (and every value it prints) is a deterministic function of them.
    rng = np.random.default_rng(7)
    for n_sys, blocks in rs_and_rp:
        m_omega = cm.frequency_samples(n_sys, np.logspace(-1, 2, 5))
        for k in range(m_omega.shape[2]):
            search = cm._Search(m_omega[:, :, k], blocks)
            theta = rng.uniform(-4.0, 4.0, size=(200, search.n_params))
            for alpha in (0.05, 0.4, 2.0):
                batch = search.reach(theta, alpha)
                one = np.array([search.reach_one(t, alpha) for t in theta])
                assert np.array_equal(one, batch)


def test_a_frequencys_response_does_not_depend_on_the_others_asked(loop_n):
    # mu_analysis evaluates each frequency's upper bound once, whichever call asked first:
    # python-control reduces A once per call, whatever the frequencies, so a response is the
    # same bits alone, first or among others (python-control sorts the frequencies).
    omega = cm.MU_GRID_RAD_S
    whole = cm.frequency_samples(loop_n, omega)
    for pick in ([0], [399], [17], [5, 17, 250], list(range(3, 400, 37))):
        assert np.array_equal(cm.frequency_samples(loop_n, omega[pick]), whole[:, :, pick])


def test_peak_only_lower_bound_is_the_whole_searchs_peak(rs_and_rp):
    # lower_bound="peak" leaves out the frequencies whose upper bound is below a lower bound
    # already found: the same peak, frequency and worst perturbation as searching them all.
    for n_sys, blocks in rs_and_rp:
        every = cm.mu_analysis(n_sys, blocks, lower_points=4)
        peak = cm.mu_analysis(n_sys, blocks, lower_points=4, lower_bound="peak")
        none = cm.mu_analysis(n_sys, blocks, lower_points=4, lower_bound="none")
        assert peak.lower_omega_rad_s.size < every.lower_omega_rad_s.size
        assert peak.lower_peak == every.lower_peak
        assert peak.lower_peak_rad_s == every.lower_peak_rad_s
        assert peak.worst_perturbation == every.worst_perturbation
        searched = np.isin(every.lower_omega_rad_s, peak.lower_omega_rad_s)
        assert np.array_equal(every.lower[searched], peak.lower)
        for res in (peak, none):
            assert np.array_equal(res.upper, every.upper) and res.peak == every.peak
        assert none.lower.size == 0 and math.isnan(none.lower_peak)


def test_the_bisections_paper_design_is_the_chains():
    # The bisection's scale 1 is the chain's cached design: eq. 10's W_G and eq. 13's W_P
    # times 1.0 are the same coefficients, so designing them anew gives the same controller.
    w = MixedSensitivityWeights.paper()
    ones = MixedSensitivityWeights(w_g=1.0 * w.w_g, w_p=1.0 * w.w_p, w_u=w.w_u)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        anew = chain.design_regulator(weights=ones.with_rolloff(chain.ROLLOFF))
    cached = certificates_synthesis._design_at(1.0)
    for m in "ABCD":
        assert np.array_equal(getattr(anew.reduced_scaled, m), getattr(cached.reduced_scaled, m))


def test_dkpy_agrees_with_ab13md_within_two_percent(structure, loop_n):
    # dkpy 0.1.9 has no real blocks: both tools on the complex relaxation of the structure,
    # RS and RP, over the loop band and the peak.
    nb = len(structure.blocks)
    omega = np.array([0.1, 0.5, 2.0, 8.0, 32.0, 120.0])
    rs = cm.dkpy_cross_check(loop_n[:nb, :nb], structure.blocks, omega)
    rp = cm.dkpy_cross_check(
        loop_n, structure.blocks + [cs.Block("performance", "full", 1, 2)], omega
    )
    assert rs["max_relative_difference"] < 0.02
    assert rp["max_relative_difference"] < 0.02


def test_real_gain_block_matters_and_mu_bounds_each_part(structure, loop_n):
    nb = len(structure.blocks)
    rs = cm.mu_analysis(loop_n[:nb, :nb], structure.blocks, lower_points=3)
    rp = cm.mu_analysis(
        loop_n, structure.blocks + [cs.Block("performance", "full", 1, 2)], lower_points=3
    )
    np_peak = max(
        np.linalg.norm(m, 2)
        for m in np.moveaxis(cm.frequency_samples(loop_n[nb:, nb:], rs.omega_rad_s), 2, 0)
    )
    # RP's mu is at least each of its parts (RS and NP) at every frequency.
    assert rp.peak >= rs.peak * (1 - 1e-6) and rp.peak >= np_peak * (1 - 1e-6)
    assert not rs.passes and not rp.passes  # the paper's eq. 16 against eq. 10


# ------------------------------------------------------------------------------ structure
def test_delay_weight_covers_every_shorter_delay():
    dw = cs.delay_weight(1.8e-3)
    omega = np.logspace(0, 5, 3000)
    mag = np.abs(np.asarray(ct.frequency_response(dw.weight, omega).complex)).ravel()
    for tau in (0.3e-3, 0.9e-3, 1.8e-3):
        assert np.all(mag >= np.abs(np.exp(-1j * omega * tau) - 1.0))
    assert dw.min_ratio >= 1.0


def test_loop_delay_is_what_the_sampled_loop_adds():
    # The discrete loop (Tustin speed regulator, forward-Euler position, one-sample pipeline,
    # ZOH plant) against the continuous one: its extra phase lag is ~ w * 2T below 30 rad/s.
    omega = np.array([1.0, 3.0, 10.0, 30.0])
    cd = discrete_outer_loop_controller(EQ16, T)
    gd = ct.sample_system(ct.ss(pm.plant_gp()), T, method="zoh")
    ld = np.asarray(ct.frequency_response(gd * cd, omega).complex).ravel()
    lc = np.asarray(ct.frequency_response(ct.ss(pm.plant_gp()) * ct.ss(EQ16), omega).complex)
    lag = -np.angle(ld / lc.ravel())
    assert np.allclose(lag, omega * cs.loop_delay_s(), rtol=0.02)


def test_smart_gain_range_from_the_exact_map():
    centre = cs.smart_gain_range(0.0, 160.0)
    assert centre.k_design == pytest.approx(1.0)
    assert centre.k_min == pytest.approx(
        min(chain.smart_gain_ratio(270 + 160), chain.smart_gain_ratio(270 - 160)), rel=1e-9
    )
    end = cs.smart_gain_range(140.0, 340.0, 250.0)
    assert end.k_design == pytest.approx(chain.end_regulator("eq16", 250.0).ratio, rel=1e-12)
    assert end.k_min < 0.01  # the toggle is inside the set point's travel: no authority there
    assert cs.region_distances_motor_rad((150.0,), (20.0,), 340.0) == [
        (0.0, 160.0),
        (140.0, 340.0),
    ]


# ------------------------------------------------------------------------------ margins
def test_disk_margins_are_inside_the_classical_ones():
    for c in paper_controllers().values():
        d = disk_margin_analysis(c)
        for where in ("input", "output"):
            m = d[where]
            assert m.consistent
            assert m.disk_gain_margin <= m.classical_gain_margin
            assert m.disk_phase_margin_deg <= m.classical_phase_margin_deg
            assert m.disk_gain_margin == pytest.approx(
                (1 + m.disk_margin / 2) / (1 - m.disk_margin / 2), rel=1e-9
            )
        assert d["input"].disk_margin == pytest.approx(d["output"].disk_margin, rel=1e-9)


def test_rhp_zero_bounds_every_regulators_performance():
    ib = interpolation_bound()
    z = math.sqrt(144.1 / 7.1)  # eq. 9's numerator 7.1 s^2 - 144.1
    assert rhp_zero_rad_s() == pytest.approx(z, rel=1e-9)
    assert ib["w_p_at_zero"] == pytest.approx((0.5 * z + 4.0) / (z + 0.02), rel=1e-9)
    assert not ib["nominal_performance_possible"]
    design = chain.design_reduced_regulator()
    for c in (*paper_controllers().values(), design.reduced_unscaled, design.full_unscaled):
        s = ct.feedback(ct.ss([], [], [], [[1.0]]), -ct.ss(pm.plant_gp()) * ct.ss(c))
        wps = ct.ss(pm.performance_weight_wp_printed()) * s
        omega = np.logspace(-2, 3, 4000)
        peak = np.max(np.abs(np.asarray(ct.frequency_response(wps, omega).complex)))
        assert peak >= ib["w_p_at_zero"]


# ------------------------------------------------------------------------------ switching
@pytest.fixture(scope="module")
def e6_loop():
    s = ce.default_schedules("eq16")[0]
    regs = [discretize_regulator(c, T, "tustin", "position") for c in s.controllers]
    gains = [chain.smart_gain_ratio(270.0 + d) for d in s.design_distances_motor_rad]
    return regs, gains, sw.switched_loop(regs, gains)


def test_modes_are_what_the_controller_law_runs(e6_loop):
    regs, gains, loop = e6_loop
    run, traj = forced_switching_run(regs, gains, 3, duration_s=0.05, record=True)
    z = np.zeros(loop.modes[0].shape[0])
    gd = ct.sample_system(ct.ss(pm.plant_gp()), T, method="zoh")
    z[:4] = np.linalg.pinv(np.asarray(gd.C)).ravel() * 0.05
    active = 0
    for k, recorded in enumerate(traj):
        target = (k // 3) % 2
        z = (loop.modes[active] if target == active else loop.step(active, target)) @ z
        active = target
        assert np.allclose(z, recorded, rtol=1e-9, atol=1e-12 * np.max(np.abs(recorded)))
    # Each mode's poles include the closed loop of that region's sampled loop.
    cd = discrete_outer_loop_controller(EQ16, T)
    gdc = ct.sample_system(ct.ss(pm.plant_gp()), T, method="zoh")
    cl = np.linalg.eigvals(ct.feedback(gdc * cd, -1).A)  # e = zmp: positive feedback of -L
    ev = np.linalg.eigvals(loop.modes[0])
    for p in cl:
        assert np.min(np.abs(ev - p)) < 1e-6


def test_e6_schedule_has_a_dwell_time_that_simulation_respects(e6_loop):
    regs, gains, loop = e6_loop
    cert = sw.switching_certificate(loop)
    assert cert.certificate == "dwell_time"
    assert cert.every_sample_radius > 1.0  # so no common Lyapunov function can exist
    n = cert.dwell_time_samples
    # The certificate must hold for periodic switching held n and 2n samples.
    assert sw.periodic_switching_radius(loop, n) < 1.0
    assert sw.periodic_switching_radius(loop, 2 * n) < 1.0
    assert cert.dwell_time_standard_s >= cert.dwell_time_s
    slow = forced_switching_run(regs, gains, n, duration_s=3.0)
    fast = forced_switching_run(regs, gains, 1, duration_s=1.0)
    assert not slow.diverged and abs(slow.final_zmp) < 0.05
    assert fast.diverged


def test_the_certificate_is_stated_to_be_of_the_linear_loop_only(e6_loop):
    """Every certificate carries its scope (the linear loop, the limits not modelled) into the
    report's JSON and docs/robustness.md states the same; and the scope is needed: from a 0.5
    ZMP offset the outer loop's law clips the speed set point at its 600 motor rad/s limit
    where the mode's speed row gives eq. 16's direct term times the error (-5163), while from
    0.05 (below 600 / 10325) the two are one map."""
    regs, gains, loop = e6_loop
    a1 = np.array([[0.5, 0.2], [0.0, 0.6]])
    tiny = sw.switching_certificate(sw.SwitchedLoop(("a",), (1.0,), (a1,), T))
    s15 = ce.default_schedules("eq15")[0]
    regs15 = [discretize_regulator(c, T, "tustin", "position") for c in s15.controllers]
    none = sw.switching_certificate(sw.switched_loop(regs15, gains))  # z = 1: nothing proven
    assert (tiny.certificate, none.certificate) == ("common_lyapunov", "none")
    for cert in (tiny, none):
        assert cert.scope == sw.SWITCHING_SCOPE and cert.to_dict()["scope"] == cert.scope
    assert "limited loop" in sw.SWITCHING_SCOPE and "speed and travel limits" in sw.SWITCHING_SCOPE
    docs = Path(__file__).resolve().parents[1] / "docs" / "robustness.md"
    assert " ".join(sw.SWITCHING_SCOPE.split()) in " ".join(docs.read_text().split())
    params = ZmpControllerParams(
        sample_period_s=T,
        switch_thresholds_motor_rad=(100.0,),
        switch_hysteresis_bands_motor_rad=(10.0,),
    )
    constants = outer_loop_constants(regs, params)
    c = np.asarray(ct.sample_system(ct.ss(pm.plant_gp()), T, method="zoh").C).ravel()
    g0 = params.initial_trunk_motor_rad
    speeds = {}
    for zmp in (0.05, 0.5):
        plant = np.linalg.pinv(c[None, :]).ravel() * zmp
        z = np.concatenate([plant, [g0, 0.0], np.zeros(regs[0].order + 1)])
        x, x_next = np.zeros(constants.n), np.zeros(constants.n)
        e = gains[0] * float(c @ plant)
        _, s, _ = outer_loop_law(constants, 0.0, g0, 0.0, 0, 0.0, e, x, x_next)
        speeds[zmp] = (s, (loop.modes[0] @ z)[plant.size + 1], regs[0].D * e)
    assert speeds[0.05][0] == pytest.approx(speeds[0.05][1], rel=1e-12)
    assert speeds[0.5][0] == -params.speed_limit_motor_rad_per_s
    assert speeds[0.5][1] == pytest.approx(speeds[0.5][2], rel=1e-12)
    assert speeds[0.5][1] < -5000.0


def test_common_lyapunov_found_when_one_exists():
    a1 = np.array([[0.5, 0.2], [0.0, 0.6]])
    a2 = np.array([[0.6, 0.0], [0.2, 0.5]])
    loop = sw.SwitchedLoop(("a", "b"), (1.0, 1.0), (a1, a2), T)
    p, status = sw.common_lyapunov(loop)
    assert p is not None, status
    for a in (a1, a2):
        assert np.max(np.linalg.eigvalsh(a.T @ p @ a - p)) < 0
    assert sw.switching_certificate(loop).certificate == "common_lyapunov"


def test_speed_form_of_a_controller_without_integrator_has_a_neutral_mode():
    # eq. 15 has a pole at -0.02, not 0: s C(s) has a zero at 0 that cancels the set point's
    # accumulator, so the sampled loop keeps a mode at z = 1 and nothing is certified.
    s = ce.default_schedules("eq15")[0]
    regs = [discretize_regulator(c, T, "tustin", "position") for c in s.controllers]
    gains = [chain.smart_gain_ratio(270.0 + d) for d in s.design_distances_motor_rad]
    cert = sw.switching_certificate(sw.switched_loop(regs, gains))
    assert cert.certificate == "none" and not cert.modes_stable
    assert max(cert.spectral_radii) == pytest.approx(1.0, abs=1e-9)


def test_cli_refuses_an_unknown_controller(tmp_path, capsys):
    assert main(["robustness", "--controller", "eq99", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--controller" in err[0]


def test_shortest_time_between_switches_from_typed_results():
    class E6:
        name = "E6"
        metrics = {
            "scheduled": R.CaseMetrics(
                loops={
                    "closed": R.LoopMetrics(
                        switching=(R.SwitchEvent(1.79), R.SwitchEvent(6.3), R.SwitchEvent(7.0))
                    )
                }
            ),
            "centre_only": R.CaseMetrics(loops={"closed": R.LoopMetrics()}),
        }

    assert e6_switch_times([E6()]) == {"E6 scheduled": pytest.approx(0.7)}


def test_the_report_prints_the_switching_certificates_scope():
    """The report's certificate table carries the scope beside the verdicts, so a reader of
    report.html does not take the dwell time for a certificate of the limited loop."""
    entry = {"switching": {"certificate": "dwell_time", "dwell_time_s": 0.38}}
    metrics = {"robustness": {"regulators": {"eq16": entry}}}
    assert "Switching certificates" not in (robustness_table(metrics).note or "")
    entry["switching"]["scope"] = sw.SWITCHING_SCOPE
    assert robustness_table(metrics).note.endswith(sw.SWITCHING_SCOPE)
