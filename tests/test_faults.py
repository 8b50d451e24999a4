"""Injectable faults, the plausibility checks and what the controller then does: no crash,
no NaN, bounded commands (docs/faults_and_campaigns.md)."""

import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from biped_zmp.experiments.faults import (
    EndStopFault,
    FaultSpec,
    MotorVoltageFault,
    apply_fault_spec,
    with_joint_on_end_stop,
    with_motor_voltage_limit,
)
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.model.plant import PrototypeScalars
from biped_zmp.model.sensor_faults import (
    LoadCellFault,
    LoadCellFaultInjector,
    PlausibilityParams,
    SensorPlausibilityMonitor,
    nominal_weight_N,
)
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram

T = 0.9e-3


def _cells_with_chatter(t_end=2.0):
    """Rear 140 N, front 150 N with a +-1 N, 50 Hz ripple of opposite sign on the two cells
    (the inner loop's chatter moves the cells by about that much), plus a slow drift."""
    t = np.arange(0.0, t_end + T / 2, T / 4)
    ripple = np.sin(2 * np.pi * 50 * t)
    y = np.vstack([140.0 + ripple + 2 * t, 150.0 - ripple - 2 * t])
    return PiecewisePolynomial.FirstOrderHold(t, y), t


def _simulate_injector(faults, t_end=2.0, monitor_params=None):
    traj, _ = _cells_with_chatter(t_end)
    builder = DiagramBuilder()
    src = builder.AddSystem(TrajectorySource(traj))
    inj = builder.AddSystem(LoadCellFaultInjector(faults, T))
    builder.Connect(src.get_output_port(), inj.get_input_port(0))
    mon = builder.AddSystem(SensorPlausibilityMonitor(monitor_params))
    builder.Connect(
        inj.GetOutputPort("faulty_load_cell_forces"), mon.get_cell_readings_input_port()
    )
    logs = {
        "true": LogVectorOutput(src.get_output_port(), builder, T),
        "out": LogVectorOutput(inj.GetOutputPort("faulty_load_cell_forces"), builder, T),
        "active": LogVectorOutput(inj.GetOutputPort("fault_active"), builder, T),
        "flags": LogVectorOutput(mon.GetOutputPort("flags"), builder, T),
        "checks": LogVectorOutput(mon.GetOutputPort("checks"), builder, T),
    }
    sim = Simulator(builder.Build())
    sim.AdvanceTo(t_end)
    ctx = sim.get_context()
    t = logs["true"].FindLog(ctx).sample_times()
    return t, {k: v.FindLog(ctx).data() for k, v in logs.items()}


def test_injector_applies_each_fault_in_its_window_on_the_sample_grid():
    faults = [
        LoadCellFault("rear", "dropout", 0.2, 0.4),
        LoadCellFault("rear", "saturate", 0.6, 0.8, saturation_N=141.0),
        LoadCellFault("front", "stuck", 1.0004),  # latches at the next sample, 1.0008
        LoadCellFault("rear", "non_finite", 1.5, 1.6),
    ]
    t, d = _simulate_injector(faults)
    true, out, active = d["true"], d["out"], d["active"]
    k = np.round(t / T).astype(int)

    def on(t0, t1):
        return (k >= math.ceil(t0 / T - 1e-9)) & (k < math.ceil(t1 / T - 1e-9))

    drop = on(0.2, 0.4)
    assert np.all(out[0, drop] == 0.0)
    sat = on(0.6, 0.8)
    np.testing.assert_allclose(out[0, sat], np.minimum(true[0, sat], 141.0), rtol=0, atol=1e-12)
    assert np.any(true[0, sat] > 141.0)
    stuck = k >= math.ceil(1.0004 / T - 1e-9)
    first = np.argmax(stuck)
    np.testing.assert_allclose(out[1, stuck], true[1, first], rtol=0, atol=1e-12)
    nan = on(1.5, 1.6)
    assert np.all(np.isnan(out[0, nan]))
    clean0 = ~(drop | sat | nan)
    np.testing.assert_allclose(out[0, clean0], true[0, clean0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[1, ~stuck], true[1, ~stuck], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(active[0], (drop | sat | nan).astype(float))
    np.testing.assert_array_equal(active[1], stuck.astype(float))


def test_noise_burst_is_seeded_and_has_its_std():
    def burst(seed):
        t, d = _simulate_injector(
            [LoadCellFault("front", "noise_burst", 0.5, 1.5, noise_std_N=20.0, seed=seed)]
        )
        return t, d["out"][1] - d["true"][1]

    t, n1 = burst(3)
    _, n1b = burst(3)
    _, n2 = burst(4)
    inside = (t >= 0.5) & (t < 1.5 - T)
    np.testing.assert_array_equal(n1, n1b)  # reproducible
    assert not np.allclose(n1[inside], n2[inside])  # another seed, other noise
    assert np.all(n1[~((t >= 0.5) & (t < 1.5))] == 0.0)
    # 1111 samples: the sample std is within 10 % of 20 N, the mean within 2 N of 0.
    assert abs(np.std(n1[inside]) - 20.0) < 2.0 and abs(np.mean(n1[inside])) < 2.0


def test_plausibility_flags_each_fault_and_recovers():
    # Plausible readings: no flag at all.
    t, d = _simulate_injector([])
    assert not np.any(d["flags"])
    # Dropout: the jump and the total checks raise the rear flag at the first sample.
    t, d = _simulate_injector([LoadCellFault("rear", "dropout", 0.5, 0.6)])
    f = d["flags"]
    first = t[np.argmax(f[0] > 0.5)]
    assert 0.5 <= first <= 0.5 + 2 * T
    assert np.all(f[3][(t > 0.5 + 2 * T) & (t < 0.6)] == 1.0)  # sensor_fault while out
    assert np.any(f[2] > 0.5)  # total inconsistent with the weight
    assert not np.any(f[1])  # the front cell is fine
    # Cleared 0.5 s (recovery_s) after the last implausible sample (the jump back at 0.6 s).
    cleared = t[(t > 0.6) & (f[3] < 0.5)][0]
    assert cleared == pytest.approx(0.6 + 0.5, abs=3 * T)
    # Stuck: flagged within two 0.1 s blocks.
    t, d = _simulate_injector([LoadCellFault("front", "stuck", 0.5)])
    first = t[np.argmax(d["flags"][1] > 0.5)]
    assert 0.5 < first <= 0.5 + 0.2 + 2 * T
    assert np.all(d["checks"][5][t > first + 0.2] == 1.0)  # front_stuck stays raised
    # Saturation below the reading: pinned at the rail, caught as stuck.
    t, d = _simulate_injector([LoadCellFault("rear", "saturate", 0.5, saturation_N=120.0)])
    assert 0.5 < t[np.argmax(d["flags"][0] > 0.5)] <= 0.72
    # Noise burst of 30 N: the jump check fires within a few samples.
    t, d = _simulate_injector([LoadCellFault("rear", "noise_burst", 0.5, 0.7, noise_std_N=30.0)])
    assert 0.5 <= t[np.argmax(d["flags"][0] > 0.5)] <= 0.55
    # A NaN reading is flagged (range) and does not enter the monitor's state.
    t, d = _simulate_injector([LoadCellFault("rear", "non_finite", 0.5, 0.6)])
    assert np.all(np.isfinite(d["flags"])) and np.any(d["checks"][0] > 0.5)


def test_nominal_weight_and_params():
    assert nominal_weight_N() == pytest.approx(29.65 * 9.81)
    assert PlausibilityParams().expected_total == pytest.approx(nominal_weight_N())
    assert PlausibilityParams(expected_total_N=250.0).expected_total == 250.0


# ------------------------------------------------------------------ the cascade, integrated
LOAD = [FootLoad(1.0, 0.09, 0.3)]  # moves the cells (chatter) before the faults start


def _bounded(log, config):
    """No NaN anywhere, |U| within the amplifier limit, trunk set point within its travel."""
    for name, values in log.signals.items():
        assert np.all(np.isfinite(values)), name
    assert np.abs(log["motor_voltage_V"]).max() <= config.inner_loop.voltage_limit_V + 1e-9
    cascade = build_cascade_diagram(config)
    p = cascade.outer_loop.params
    tr = log["trunk_motor_reference"][0]
    assert tr.min() >= p.trunk_min_motor_rad - 1e-6 and tr.max() <= p.trunk_max_motor_rad + 1e-6
    return p


@pytest.mark.parametrize(
    "fault, max_delay_s",
    [
        (LoadCellFault("rear", "dropout", 0.5), 2 * T),
        (LoadCellFault("front", "stuck", 0.5), 0.2 + 2 * T),
        (LoadCellFault("rear", "saturate", 0.5, saturation_N=120.0), 0.2 + 2 * T),
        (LoadCellFault("rear", "noise_burst", 0.5, 1.0, noise_std_N=30.0), 0.05),
    ],
    ids=["dropout", "stuck", "saturate", "noise_burst"],
)
def test_controller_under_load_cell_faults(fault, max_delay_s):
    """Both responses: completed, no NaN, |U| <= 12 V, set point within its travel, the fault
    flagged within its detection delay and no false alarm before it.  ``"none"`` (the paper's
    controller) chases the faulty ZMP; ``"hold"`` stops reacting once the fault is flagged."""
    drift = {}
    for response in ("none", "hold"):
        config = CascadeConfig(foot_loads=LOAD, faults=[fault], fault_response=response)
        log = build_cascade_diagram(config).simulate(1.5)
        assert log.outcome.completed, log.outcome.reason
        _bounded(log, config)
        t, flag = log.t, log["sensor_flags"][3]
        assert not np.any(flag[t < 0.5])  # no false alarm before the fault
        t_flag = t[np.argmax(flag > 0.5)]
        assert 0.5 <= t_flag <= 0.5 + max_delay_s + config.log_period_s
        tr = log["trunk_motor_reference"][0]
        after = t >= t_flag + 0.01
        drift[response] = np.ptp(tr[after])
        # Either way the robot stays up: the trunk moves the true ZMP by a few hundredths.
        assert np.abs(log["true_zmp"][0]).max() < 0.2
    if max_delay_s < 0.1:
        # Caught at once: the regulator never saw the implausible ZMP, the set point stays
        # where it was (to the decay of the regulator's state).
        assert drift["hold"] < 40.0
    if fault.kind == "dropout":
        # The dropped rear cell reads as a ZMP at the toe (+1): the paper's controller drives
        # the set point toward its travel limit at the 250 motor rad/s speed limit.
        assert drift["none"] > 150.0
    # Caught late (stuck, saturation: one to two 0.1 s blocks), the regulator had already
    # started to react; holding still drifts less than chasing the faulty ZMP.
    assert drift["hold"] < drift["none"]


def test_non_finite_reading_stops_the_run_naming_the_injector():
    config = CascadeConfig(foot_loads=LOAD, faults=[LoadCellFault("rear", "non_finite", 0.5)])
    log = build_cascade_diagram(config).simulate(1.5)
    out = log.outcome
    assert out.status == "numerical_failure" and out.cause == "non_finite"
    assert out.system == "load_cell_fault_injector"
    assert out.signal == "load_cell_fault_injector.faulty_load_cell_forces[0]"
    assert out.time_s == pytest.approx(math.ceil(0.5 / T - 1e-9) * T, abs=1e-9)


@pytest.mark.parametrize(
    "make",
    [
        lambda c: with_motor_voltage_limit(c, "trunk", 4.0),
        lambda c: with_motor_voltage_limit(c, "ankle", 3.0),
        lambda c: with_joint_on_end_stop(c, "ankle", "high"),
        lambda c: with_joint_on_end_stop(c, "ankle", "low", 0.05),
        lambda c: with_joint_on_end_stop(c, "trunk", "high"),
        lambda c: with_joint_on_end_stop(c, "trunk", "low", 0.02),
    ],
    ids=[
        "trunk_4V",
        "ankle_3V",
        "ankle_stop_high",
        "ankle_stop_low",
        "trunk_stop_high",
        "trunk_stop_low",
    ],
)
def test_controller_with_a_weak_motor_or_a_joint_on_its_end_stop(make):
    config = make(CascadeConfig(foot_loads=LOAD))
    log = build_cascade_diagram(config).simulate(1.5)
    assert log.outcome.completed, log.outcome.reason
    _bounded(log, config)
    assert np.abs(log["true_zmp"][0]).max() < 0.5


def test_config_level_faults_change_the_prototype_only():
    base = CascadeConfig()
    weak = with_motor_voltage_limit(base, "trunk", 4.0)
    assert weak.prototype.trunk_motor.voltage_limit_V == 4.0
    assert weak.prototype.ankle_motor == base.prototype.ankle_motor
    assert weak.inner_loop == base.inner_loop  # the controller still assumes 12 V
    K = PrototypeScalars(base.prototype)
    on_stop = with_joint_on_end_stop(base, "ankle", "high", 0.01)
    assert on_stop.initial_ankle_motor_rad == pytest.approx(K.stop_hi[0] + 0.01)
    trunk = with_joint_on_end_stop(base, "trunk", "low")
    assert trunk.initial_trunk_motor_rad == pytest.approx(K.stop_lo[1])
    assert trunk.outer_loop.trunk_min_motor_rad < K.stop_lo[1]
    assert trunk.outer_loop.initial_trunk_motor_rad == pytest.approx(K.stop_lo[1])


def test_fault_spec_applies_and_loads_from_yaml(tmp_path):
    path = tmp_path / "faults.yaml"
    path.write_text("""
load_cells:
  - {cell: front, kind: stuck, start_time_s: 2.0}
  - {cell: rear, kind: noise_burst, start_time_s: 1.0, end_time_s: 1.5, noise_std_N: 10.0, seed: 7}
motor_voltage:
  - {motor: ankle, voltage_limit_V: 6.0}
end_stop: {joint: trunk, side: high}
response: hold
""")
    spec = yaml_load_typed(schema=FaultSpec, filename=str(path))
    spec.validate()
    assert spec.load_cells[1] == LoadCellFault(
        "rear", "noise_burst", 1.0, 1.5, noise_std_N=10.0, seed=7
    )
    assert spec.motor_voltage == [MotorVoltageFault("ankle", 6.0)]
    assert spec.end_stop == EndStopFault("trunk", "high")
    base = CascadeConfig()
    config = apply_fault_spec(base, spec)
    assert config.faults == spec.load_cells and config.fault_response == "hold"
    assert config.prototype.ankle_motor.voltage_limit_V == 6.0
    assert config.initial_trunk_motor_rad == pytest.approx(
        PrototypeScalars(base.prototype).stop_hi[1]
    )
