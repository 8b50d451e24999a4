"""The compiled closed loop (biped_zmp.simulation.kernel) against the Drake diagram, its
sources against the disturbance systems, its stops, and its speed."""

import math

import numpy as np
import pytest

pytest.importorskip("numba")

from biped_zmp.experiments.metrics import (  # noqa: E402
    settling_time,
    stability_margin,
    tracking_errors,
)
from biped_zmp.model.disturbances import (  # noqa: E402
    AnkleReferenceSource,
    FootLoad,
    FootLoadSource,
    PlatformMotionSource,
    PlatformProfile,
    PlatformSinusoid,
    PlatformStep,
)
from biped_zmp.model.sensors import ForceSensorParams, ForceSensorZmpEstimator  # noqa: E402
from biped_zmp.simulation import kernel, kernel_sources  # noqa: E402
from biped_zmp.simulation.cascade import (  # noqa: E402
    CascadeConfig,
    CascadeLog,
    build_cascade_diagram,
    default_regulator,
)
from biped_zmp.simulation.kernel_setup import estimator_initial_state  # noqa: E402
from biped_zmp.simulation.monitors import TippingParams  # noqa: E402

SAMPLE_S = 0.9e-3
# The saturated relay inner loop amplifies a roundoff difference about 12-fold per unsaturated
# sample, so two paths that differ only in the order of floating-point operations agree to
# 1e-9 for some tens of milliseconds after the first disturbance, then only statistically.
DISTURBANCE_S = 0.05
EXACT_WINDOW_S = DISTURBANCE_S + 0.03


def _e1(**kw):
    return CascadeConfig(
        foot_loads=[FootLoad(1.0, 0.09, DISTURBANCE_S, 10.0)], log_period_s=SAMPLE_S, **kw
    )


def _e3(**kw):
    return CascadeConfig(
        platform_profiles=[PlatformSinusoid(0.114, 0.5, DISTURBANCE_S)], log_period_s=SAMPLE_S, **kw
    )


@pytest.fixture(scope="module")
def e1_runs():
    config = _e1()
    return kernel.simulate_kernel(config, 3.0), build_cascade_diagram(config).simulate(3.0)


@pytest.fixture(scope="module")
def e3_runs():
    config = _e3()
    return kernel.simulate_kernel(config, 4.1), build_cascade_diagram(config).simulate(4.1)


def _exact_until_amplified(k, d):
    assert k.t.shape == d.t.shape
    np.testing.assert_allclose(k.t, d.t, rtol=0, atol=1e-12)
    early = k.t < EXACT_WINDOW_S
    assert np.ptp(d["true_zmp"][0][early]) > 1e-4  # the window holds the disturbance
    for name in (
        "state",
        "zmp",
        "true_zmp",
        "motor_voltage_V",
        "sliding_variables",
        "trunk_motor_reference",
        "load_cell_forces",
    ):
        np.testing.assert_allclose(
            k[name][:, early], d[name][:, early], rtol=1e-9, atol=1e-9, err_msg=name
        )
    np.testing.assert_array_equal(k["active_regulator"], d["active_regulator"])


def test_e1_load_step_equals_drake_diagram(e1_runs):
    k, d = e1_runs
    assert k.outcome.completed and d.outcome.completed
    _exact_until_amplified(k, d)
    # Settling of the measured ZMP after the 1 kg step into a quarter of its open-loop shift
    # (0.029): on the steep part of the recovery, where the ripple cannot move it.
    band = 0.25 * 0.029
    ts_k = settling_time(k.t, k.zmp, band=band, t_start=DISTURBANCE_S)
    ts_d = settling_time(d.t, d["zmp"][0], band=band, t_start=DISTURBANCE_S)
    assert ts_d is not None and ts_d > 0.1
    # Roundoff alone moves this settling time: the kernel started from initial states that
    # differ by 1e-15 relative (in the trunk motor angle) settles with a spread of about
    # 0.8 % (measured: std 12 ms over 30 runs), as large as the 1 % a single pair of runs
    # would be held to.  So the Drake run's settling time must lie within that ensemble
    # (three standard deviations, and one log sample), not within 1 % of one kernel run.
    inputs = kernel.kernel_inputs(_e1())
    ensemble = []
    for i in range(20):
        perturbed = dict(inputs, X0=inputs["X0"].copy())
        perturbed["X0"][1] *= 1 + (i + 1) * 1e-15
        log = kernel.run_kernel(perturbed, 3.0, SAMPLE_S)
        ensemble.append(settling_time(log.t, log.zmp, band=band, t_start=DISTURBANCE_S))
    mean, std = np.mean(ensemble), np.std(ensemble, ddof=1)
    print(
        f"settling time kernel {ts_k:.4f} s (roundoff ensemble {mean:.4f} +- {std:.4f} s), "
        f"Drake {ts_d:.4f} s"
    )
    assert 0.0 < std < 0.02 * mean  # the ensemble is roundoff's, not another behaviour
    assert abs(ts_d - mean) <= 3 * std + SAMPLE_S
    assert abs(ts_k - mean) <= 3 * std + SAMPLE_S
    for metric in (np.mean, np.max):
        mk, md = (metric(np.abs(z[k.t > DISTURBANCE_S])) for z in (k.zmp, d["zmp"][0]))
        print(f"{metric.__name__} |zmp| kernel {mk:.5f}, Drake {md:.5f}")
        assert abs(mk - md) <= 0.01 * md


def test_e3_platform_sinusoid_equals_drake_diagram(e3_runs):
    k, d = e3_runs
    assert k.outcome.completed and d.outcome.completed
    _exact_until_amplified(k, d)
    # Over the last whole period after the one-period fade-in.
    window = (DISTURBANCE_S + 2.0, DISTURBANCE_S + 4.0)
    m = (k.t >= window[0]) & (k.t <= window[1])
    mk, md = (np.mean(np.abs(z[m])) for z in (k.zmp, d["zmp"][0]))
    sk, sd = (
        stability_margin(k.t, z, t_start=window[0], t_end=window[1]) for z in (k.zmp, d["zmp"][0])
    )
    print(f"mean |zmp| kernel {mk:.5f}, Drake {md:.5f}; max {sk:.5f}, {sd:.5f}")
    assert md > 0.01 and abs(mk - md) <= 0.01 * md
    assert abs(sk - sd) <= 0.01 * sd


SHORT_CASES = {
    "e2_platform_step": dict(platform_profiles=[PlatformStep(0.02, DISTURBANCE_S, 0.2)]),
    "e5_ankle_sinusoid": dict(
        ankle_amplitude_rad=20.0, ankle_frequency_hz=2.0, ankle_start_time_s=DISTURBANCE_S
    ),
    "open_loop": dict(closed_loop=False, foot_loads=[FootLoad(1.0, -0.08, DISTURBANCE_S)]),
    "end_region": dict(initial_trunk_motor_rad=445.0, foot_loads=[FootLoad(1.0, 0.09, 0.05)]),
}


@pytest.mark.parametrize("name", sorted(SHORT_CASES))
def test_short_runs_equal_drake_diagram(name):
    kw = dict(SHORT_CASES[name])
    if name == "end_region":
        kw["regulator_end"] = 0.8 * default_regulator()
    config = CascadeConfig(log_period_s=SAMPLE_S, **kw)
    k = kernel.simulate_kernel(config, 0.2)
    d = build_cascade_diagram(config).simulate(0.2)
    if name == "end_region":
        assert np.all(k["active_regulator"] == 1)
    _exact_until_amplified(k, d)


def test_sources_equal_the_disturbance_systems():
    profiles = [
        PlatformStep(0.05, 0.3, 0.2),
        PlatformSinusoid(0.1, 1.5, 0.5),
        PlatformStep(-0.02, 0.9, 0.05),
    ]
    profiles.append(PlatformProfile([0.1, 0.4, 0.8, 1.9], [0.0, 0.03, -0.02, 0.01]))
    loads = [
        FootLoad(1.0, 0.09, 0.2, 0.6),
        FootLoad(0.5, -0.08, 0.4, 1.1, placement_s=0.3, placement_shape="ramp"),
        FootLoad(2.0, 0.01, 1.2, placement_s=0.25, placement_shape="cosine"),
    ]
    ankle = AnkleReferenceSource(50.0, 30.0, 1.3, 0.25)
    systems = [PlatformMotionSource(profiles), FootLoadSource(loads), ankle]
    contexts = [s.CreateDefaultContext() for s in systems]
    table, spline = kernel_sources.profiles_table(profiles)
    load_table = kernel_sources.loads_table(loads)
    # The breakpoints of the profile's cubic and of the placements are among the times.
    times = np.union1d(np.linspace(0.0, 2.5, 701), [0.4, 0.8, 1.9, 0.7, 1.1, 1.4, 1.45])
    for t in times:
        for c in contexts:
            c.SetTime(float(t))
        want = [tuple(s.get_output_port().Eval(c)) for s, c in zip(systems, contexts)]
        got = [
            kernel_sources.platform_motion(table, spline, t),
            kernel_sources.foot_loads(load_table, t),
            kernel_sources.ankle_reference((50.0, 30.0, 1.3, 0.25), t),
        ]
        # Steps, sinusoids, loads and the ankle are the model's own functions: the same bits.
        assert got[1:] == want[1:]
        # The cubic is evaluated from its Taylor coefficients at each segment start, not by
        # Drake's PiecewisePolynomial: equal to roundoff (the tilt is at most 0.05 rad).
        np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-13)


def test_tipping_stops_the_run_like_the_drake_monitor():
    # A 0.05 rad platform step in 20 ms: its acceleration throws the true ZMP past the toe.
    config = CascadeConfig(
        platform_profiles=[PlatformStep(0.05, DISTURBANCE_S, 0.02)], log_period_s=SAMPLE_S
    )
    k = kernel.simulate_kernel(config, 0.5)
    d = build_cascade_diagram(config).simulate(0.5)
    assert k.outcome.tipped and d.outcome.tipped
    assert k.outcome.cause == d.outcome.cause == "toe_edge"
    # Per sample on the kernel, isolated inside the step on the Drake path.
    assert d.outcome.time_s <= k.outcome.time_s <= d.outcome.time_s + SAMPLE_S + 1e-12
    assert k.true_zmp[-1] >= 1.0
    lifted = CascadeConfig(tipping=TippingParams(min_normal_load_N=400.0))
    out = kernel.simulate_kernel(lifted, 0.1).outcome
    assert out.tipped and out.cause == "lift_off" and out.time_s == 0.0


def test_non_finite_state_stops_the_run():
    args = kernel.kernel_inputs(_e1())
    args["X0"][3] = math.nan
    log = kernel.run_kernel(args, 5 * SAMPLE_S, SAMPLE_S)
    assert log.t.size == 1 and log.outcome.status == "numerical_failure"
    assert log.outcome.signal == "biped_plant.state" and log.outcome.time_s == 0.0


def test_sensor_noise_is_per_copy_and_reproducible():
    config = _e1(force_noise_std_N=2.0)
    a, b = (kernel.simulate_kernel(config, 0.3, seed=s) for s in (1, 2))
    again = kernel.simulate_kernel(config, 0.3, seed=1)
    np.testing.assert_array_equal(a.zmp, again.zmp)
    assert np.abs(a.zmp - b.zmp).max() > 1e-5
    quiet = kernel.simulate_kernel(_e1(), 0.3)
    assert np.abs(a.zmp - quiet.zmp).max() > 1e-5


def test_unsupported_configurations_are_refused():
    # The fallback gate needs the plausibility monitor's flags, which the kernel lacks.
    with pytest.raises(ValueError, match="fault_response"):
        kernel.simulate_kernel(CascadeConfig(fault_response="hold"), 0.1)
    with pytest.raises(ValueError, match="trunk_excitation"):
        kernel.run_kernel(kernel.kernel_inputs(_e1()), 0.1, SAMPLE_S, trunk_excitation=(20, 2))


def test_benchmark_reports_a_real_time_factor():
    result = kernel.kernel_benchmark(2.0, cold=False)
    print(result)
    assert result["completed"] and result["real_time_factor"] > 20


def test_cascade_log_for_the_experiment_metrics():
    """simulate_cascade_kernel gives a CascadeLog with the Drake run's signal names, shapes
    and time grid at the config's log period (5 ms here), which the metrics read."""
    config = CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, 0.02)], log_period_s=0.0045)
    k = kernel.simulate_cascade_kernel(config, 0.1)
    d = build_cascade_diagram(config).simulate(0.1)
    assert isinstance(k, CascadeLog) and k.outcome.completed
    np.testing.assert_allclose(k.t, d.t, rtol=0, atol=1e-12)
    for name in (
        "zmp",
        "true_zmp",
        "contact_valid",
        "state",
        "sliding_variables",
        "trunk_motor_reference",
        "active_regulator",
        "ankle_reference",
        "platform_motion",
        "foot_loads",
        "load_cell_forces",
        "motor_voltage_V",
    ):
        assert k[name].shape == d[name].shape, name
    assert k.signal("state")["q2"].shape == k.t.shape
    early = k.t < 0.05
    np.testing.assert_allclose(k["zmp"][:, early], d["zmp"][:, early], rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        tracking_errors(k)["e"][:, early], tracking_errors(d)["e"][:, early], atol=1e-9
    )


def test_runs_with_equal_regulators_share_one_outer_loop():
    """Two equal regulator objects (a campaign builds one per run) give one key and one
    controller; a different regulator another."""
    a, b = default_regulator(), default_regulator()
    assert a is not b and kernel.regulator_key(a) == kernel.regulator_key(b)
    assert kernel.regulator_key(0.8 * a) != kernel.regulator_key(a)
    first = kernel.kernel_inputs(_e1(regulator_centre=a))
    again = kernel.kernel_inputs(_e1(regulator_centre=b))
    other = kernel.kernel_inputs(_e1(regulator_centre=0.8 * a))
    assert first["O"].C is again["O"].C and other["O"].C is not first["O"].C
    assert not np.array_equal(other["O"].C, first["O"].C)


def test_many_copies_in_one_compiled_call_equal_each_copy_alone():
    """run_kernels over threads: each copy's log and outcome are the same bits as its own
    run_kernel call (noise seeded per copy, a tipping stop, different prototypes)."""
    configs = [
        _e1(force_noise_std_N=0.5, noise_seed=3),
        _e3(),
        CascadeConfig(
            log_period_s=SAMPLE_S, foot_loads=[FootLoad(6.0, 0.095, DISTURBANCE_S)], tipping=True
        ),
        _e1(closed_loop=False),
    ]
    inputs = [kernel.kernel_inputs(c) for c in configs]
    alone = [kernel.run_kernel(a, 0.3, SAMPLE_S) for a in inputs]
    for threads in (1, 2):
        together = kernel.run_kernels(inputs, 0.3, SAMPLE_S, threads=threads)
        for a, b in zip(alone, together):
            assert a.outcome == b.outcome
            assert a.t.shape == b.t.shape
            for name in a.signals:
                np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.mark.parametrize("forces", [(150.0, 140.7), (0.0, 0.0), (2.5, 300.125)])
def test_estimator_initial_state_is_the_drake_systems(forces):
    shifted = ForceSensorParams(cell_offsets_N=(1.5, -2.0), cell_gains=(1.02, 0.97))
    for sensors in (ForceSensorParams(), shifted):
        system = ForceSensorZmpEstimator(sensors, initial_cell_forces_N=forces)
        want = system.CreateDefaultContext().get_continuous_state_vector().CopyToVector()
        np.testing.assert_array_equal(estimator_initial_state(sensors, forces), want)
