"""Validation everywhere: a table of bad inputs, each rejected with the expected exception
type and a message that names the field; the CLI turns user errors into one line on stderr
and exit code 2, with no traceback."""

import dataclasses
import math

import control as ct
import pytest

from biped_zmp.cli.main import main as cli_main
from biped_zmp.controllers.inner_loop import SlidingModeGains
from biped_zmp.controllers.zmp_controller import ZmpControllerParams
from biped_zmp.design.hinf import MixedSensitivityWeights, validate_weights
from biped_zmp.design.reduction import stochastic_balanced_truncation
from biped_zmp.experiments.campaign import (
    CampaignSpec,
    ParameterRanges,
    run_campaign,
    sample_prototypes,
)
from biped_zmp.experiments.faults import EndStopFault, FaultSpec, MotorVoltageFault
from biped_zmp.experiments.scenarios import DisturbanceSpec, Scenario
from biped_zmp.model.disturbances import FootLoad, PlatformProfile, PlatformSinusoid, PlatformStep
from biped_zmp.model.params import (
    EndStopParams,
    FootParams,
    JointComplianceParams,
    LinkParams,
    MotorParams,
    PlatformParams,
    PrototypeParams,
)
from biped_zmp.model.sensor_faults import LoadCellFault, LoadCellFaultInjector, PlausibilityParams
from biped_zmp.model.sensors import ForceSensorParams
from biped_zmp.model.smart import SmartLinkageParams
from biped_zmp.paper import equations as pm
from biped_zmp.simulation.batch import BatchCascade
from biped_zmp.simulation.cascade import CascadeConfig
from biped_zmp.simulation.monitors import GuardedSignal, NumericalGuard, RunOutcome, TippingParams

_WG = pm.uncertainty_weight_wg()
_WP = ct.tf([0.5, 4.0], [1.0, 0.02])
_LINK = dict(mass_kg=3.0, length_m=0.25, com_distance_m=0.05, inertia_about_com_kg_m2=0.008)

#: (id, callable, exception type, substring the message must contain: the field)
BAD_INPUTS = [
    # True prototype parameters (biped_zmp.model.params).
    (
        "motor_voltage_limit",
        lambda: MotorParams(voltage_limit_V=0.0),
        ValueError,
        "voltage_limit_V",
    ),
    (
        "motor_rotor_inertia",
        lambda: MotorParams(rotor_inertia_kg_m2=-1.0),
        ValueError,
        "rotor_inertia_kg_m2",
    ),
    ("link_mass", lambda: LinkParams(**{**_LINK, "mass_kg": -3.0}), ValueError, "mass_kg"),
    (
        "link_length_nan",
        lambda: LinkParams(**{**_LINK, "length_m": math.nan}),
        ValueError,
        "length_m",
    ),
    (
        "foot_edges",
        lambda: FootParams(front_edge_position_m=-0.2),
        ValueError,
        "front_edge_position_m",
    ),
    (
        "foot_cell_off_foot",
        lambda: FootParams(rear_cell_position_m=-0.3),
        ValueError,
        "rear_cell_position_m",
    ),
    (
        "compliance_stiffness",
        lambda: JointComplianceParams(0.0, 1.0),
        ValueError,
        "stiffness_N_m_per_rad",
    ),
    (
        "compliance_backlash",
        lambda: JointComplianceParams(12.4, 0.07, backlash_rad=-1e-3),
        ValueError,
        "backlash_rad",
    ),
    (
        "end_stop_fraction",
        lambda: EndStopParams(crank_limit_fraction=1.0),
        ValueError,
        "crank_limit_fraction",
    ),
    ("platform_pivot", lambda: PlatformParams(pivot_depth_m=-0.1), ValueError, "pivot_depth_m"),
    (
        "prototype_gravity",
        lambda: PrototypeParams(gravity_m_per_s2=0.0),
        ValueError,
        "gravity_m_per_s2",
    ),
    ("prototype_leg_type", lambda: PrototypeParams(leg="a leg"), ValueError, "leg"),
    # SMART linkage.
    (
        "smart_gear_ratio",
        lambda: SmartLinkageParams(0.012, 0.0964, 0.0725, 0.12, gear_ratio=-236.0),
        ValueError,
        "gear_ratio",
    ),
    (
        "smart_crank_not_shortest",
        lambda: SmartLinkageParams(0.2, 0.1, 0.07, 0.12),
        ValueError,
        "crank_length_m",
    ),
    (
        "smart_branch",
        lambda: SmartLinkageParams(0.012, 0.0964, 0.0725, 0.12, assembly_branch=0),
        ValueError,
        "assembly_branch",
    ),
    # Force sensors.
    (
        "sensor_min_load",
        lambda: ForceSensorParams(min_normal_load_N=-1.0),
        ValueError,
        "min_normal_load_N",
    ),
    (
        "sensor_unstable_filter",
        lambda: ForceSensorParams(filter_denominator=(1.0, -1.0)),
        ValueError,
        "filter_denominator",
    ),
    ("sensor_gain", lambda: ForceSensorParams(cell_gains=(1.0, 0.0)), ValueError, "cell_gains"),
    # Disturbances.
    ("foot_load_mass", lambda: FootLoad(mass_kg=25.0), ValueError, "mass_kg"),
    (
        "foot_load_removed_before_placed",
        lambda: FootLoad(1.0, 0.09, 2.0, 1.0),
        ValueError,
        "remove_time_s",
    ),
    ("platform_step_rise", lambda: PlatformStep(rise_time_s=0.0), ValueError, "rise_time_s"),
    (
        "platform_step_inf",
        lambda: PlatformStep(amplitude_rad=math.inf),
        ValueError,
        "amplitude_rad",
    ),
    (
        "platform_sinusoid_freq",
        lambda: PlatformSinusoid(frequency_hz=50.0),
        ValueError,
        "frequency_hz",
    ),
    (
        "platform_profile_order",
        lambda: PlatformProfile([0.0, 1.0, 0.5], [0.0, 0.1, 0.0]),
        ValueError,
        "times_s",
    ),
    # Controllers and design.
    ("smc_gain_length", lambda: SlidingModeGains(k_l=(37.5,)), ValueError, "k_l"),
    ("smc_period", lambda: SlidingModeGains(sample_period_s=0.0), ValueError, "sample_period_s"),
    ("zmp_error_sign", lambda: ZmpControllerParams(error_sign=0), ValueError, "error_sign"),
    (
        "zmp_speed_limit",
        lambda: ZmpControllerParams(speed_limit_motor_rad_per_s=-1.0),
        ValueError,
        "speed_limit_motor_rad_per_s",
    ),
    (
        "zmp_discretization",
        lambda: ZmpControllerParams(discretization="euler"),
        ValueError,
        "discretization",
    ),
    (
        "weights_unstable_wp",
        lambda: MixedSensitivityWeights(_WG, ct.tf([1.0, 4.0], [1.0, -1.0]), 0.15),
        ValueError,
        "W_P",
    ),
    ("weights_negative_wu", lambda: validate_weights(_WG, _WP, -0.15), ValueError, "W_u"),
    (
        "weights_strictly_proper_wg",
        lambda: validate_weights(ct.tf([1.0], [1.0, 1.0]), _WP, 0.15),
        ValueError,
        "W_G",
    ),
    (
        "bst_order",
        lambda: stochastic_balanced_truncation(ct.ss(ct.tf([1.0], [1.0, 1.0, 1.0])), 5),
        ValueError,
        "order",
    ),
    # Cascade and batch.
    (
        "cascade_zmp_reference",
        lambda: CascadeConfig(zmp_reference=1.5),
        ValueError,
        "zmp_reference",
    ),
    (
        "cascade_noise",
        lambda: CascadeConfig(force_noise_std_N=-1.0),
        ValueError,
        "force_noise_std_N",
    ),
    ("cascade_log_period", lambda: CascadeConfig(log_period_s=0.0), ValueError, "log_period_s"),
    ("cascade_foot_loads", lambda: CascadeConfig(foot_loads=[1.0]), ValueError, "foot_loads"),
    ("cascade_prototype", lambda: CascadeConfig(prototype=None), ValueError, "prototype"),
    ("batch_empty", lambda: BatchCascade([]), ValueError, "configs"),
    (
        "batch_noise",
        lambda: BatchCascade([CascadeConfig(force_noise_std_N=1.0)]),
        ValueError,
        "force_noise_std_N",
    ),
    # Scenario fields.
    (
        "scenario_duration",
        lambda: Scenario(name="x", duration_s=-1.0).validate(),
        ValueError,
        "duration_s",
    ),
    (
        "scenario_controller",
        lambda: Scenario(name="x", controller="pid").validate(),
        ValueError,
        "controller",
    ),
    (
        "scenario_load_position",
        lambda: DisturbanceSpec(foot_loads=[FootLoad(position_m=0.05)]).validate(
            "load", 5.0, dataclasses.replace(FootParams(), front_edge_position_m=0.04)
        ),
        ValueError,
        "position_m",
    ),
    # Faults and monitors.
    ("fault_cell", lambda: LoadCellFault(cell="middle"), ValueError, "cell"),
    ("fault_kind", lambda: LoadCellFault(kind="melt"), ValueError, "kind"),
    (
        "fault_burst_without_end",
        lambda: LoadCellFault(kind="noise_burst"),
        ValueError,
        "end_time_s",
    ),
    ("fault_start", lambda: LoadCellFault(start_time_s=-1.0), ValueError, "start_time_s"),
    ("fault_saturation", lambda: LoadCellFault(saturation_N=0.0), ValueError, "saturation_N"),
    ("fault_injector_items", lambda: LoadCellFaultInjector(["dropout"]), ValueError, "faults"),
    ("plausibility_range", lambda: PlausibilityParams(cell_max_N=-10.0), ValueError, "cell_max_N"),
    ("motor_fault", lambda: MotorVoltageFault(motor="knee"), ValueError, "motor"),
    (
        "end_stop_fault_depth",
        lambda: EndStopFault(penetration_motor_rad=2.0),
        ValueError,
        "penetration_motor_rad",
    ),
    ("fault_response", lambda: FaultSpec(response="panic"), ValueError, "response"),
    ("tipping_limit", lambda: TippingParams(zmp_limit=1.5), ValueError, "zmp_limit"),
    (
        "tipping_load",
        lambda: TippingParams(min_normal_load_N=-1.0),
        ValueError,
        "min_normal_load_N",
    ),
    ("outcome_status", lambda: RunOutcome("fell"), ValueError, "status"),
    ("guard_signals", lambda: NumericalGuard([]), ValueError, "signals"),
    ("guard_label", lambda: GuardedSignal("nodot", 1), ValueError, "label"),
    # Campaigns.
    ("campaign_samples", lambda: CampaignSpec(n_samples=0), ValueError, "n_samples"),
    ("campaign_scenarios", lambda: CampaignSpec(scenarios=()), ValueError, "scenarios"),
    ("campaign_scenario_string", lambda: CampaignSpec(scenarios="E1"), ValueError, "scenarios"),
    ("campaign_chunk", lambda: CampaignSpec(chunk_size=0), ValueError, "chunk_size"),
    ("campaign_path", lambda: CampaignSpec(path="gpu"), ValueError, "path"),
    ("campaign_batch_with_noise", lambda: CampaignSpec(path="batch"), ValueError, "path"),
    ("campaign_seed", lambda: CampaignSpec(seed=-1), ValueError, "seed"),
    ("ranges_mass", lambda: ParameterRanges(mass_rel=1.5), ValueError, "mass_rel"),
    (
        "ranges_noise",
        lambda: ParameterRanges(force_noise_max_N=-1.0),
        ValueError,
        "force_noise_max_N",
    ),
    (
        "sample_ids",
        lambda: sample_prototypes(CampaignSpec(n_samples=3), [5]),
        ValueError,
        "sample_ids",
    ),
    (
        "campaign_executor",
        lambda: run_campaign(CampaignSpec(n_samples=1), "/nonexistent/x", executor="pool"),
        ValueError,
        "executor",
    ),
    (
        "campaign_unknown_scenario",
        lambda: run_campaign(CampaignSpec(scenarios=("E9",), n_samples=1), "/nonexistent/x"),
        ValueError,
        "scenario",
    ),
]


def test_the_table_is_big_enough():
    assert len(BAD_INPUTS) >= 25
    assert len({row[0] for row in BAD_INPUTS}) == len(BAD_INPUTS)


@pytest.mark.parametrize(
    "make, kind, field", [row[1:] for row in BAD_INPUTS], ids=[row[0] for row in BAD_INPUTS]
)
def test_bad_input_is_rejected_naming_the_field(make, kind, field):
    with pytest.raises(kind) as info:
        make()
    assert field in str(info.value), str(info.value)


# Fields of the cascade's fault and monitor integration.
_INTEGRATED = [
    ("cascade_faults", lambda: CascadeConfig(faults=["dropout"]), "faults"),
    ("cascade_fault_response", lambda: CascadeConfig(fault_response="panic"), "fault_response"),
    ("cascade_tipping", lambda: CascadeConfig(tipping="yes"), "tipping"),
    ("cascade_guard", lambda: CascadeConfig(numerical_guard=1), "numerical_guard"),
    ("cascade_fault_item", lambda: CascadeConfig(faults=[_bad_fault()]), "faults[0]"),
    (
        "cascade_ankle_frequency",
        lambda: CascadeConfig(ankle_frequency_hz=-1.0),
        "ankle_frequency_hz",
    ),
    ("cascade_noise_seed", lambda: CascadeConfig(noise_seed=-5), "noise_seed"),
    (
        "cascade_initial_angle",
        lambda: CascadeConfig(initial_trunk_motor_rad=math.nan),
        "initial_trunk_motor_rad",
    ),
    (
        "cascade_platform_item",
        lambda: CascadeConfig(platform_profiles=[0.1]),
        "platform_profiles[0]",
    ),
    ("cascade_inner_loop", lambda: CascadeConfig(inner_loop=None), "inner_loop"),
]


def _bad_fault():
    f = LoadCellFault()
    f.kind = "melt"  # a dataclass loaded from YAML is only checked by its container
    return f


@pytest.mark.parametrize(
    "make, field", [row[1:] for row in _INTEGRATED], ids=[row[0] for row in _INTEGRATED]
)
def test_integrated_cascade_fields_are_validated(make, field):
    with pytest.raises(ValueError) as info:
        make()
    assert field in str(info.value)


# ------------------------------------------------------------------ the CLI
CLI_BAD = [
    ("unknown_command", ["frobnicate"], "frobnicate"),
    ("unknown_option", ["loadstep", "--colour", "red"], "--colour"),
    ("missing_value", ["loadstep", "--mass"], "--mass"),
    ("mass_not_a_number", ["loadstep", "--mass", "abc"], "--mass"),
    ("mass_out_of_range", ["loadstep", "--mass", "-1", "--out", "{tmp}"], "--mass"),
    ("duration_negative", ["loadstep", "--duration", "-1", "--out", "{tmp}"], "--duration"),
    ("unknown_scenario", ["simulate", "no_such_scenario", "--out", "{tmp}"], "NAME[:CASE]"),
    ("campaign_samples", ["campaign", "--samples", "0", "--out", "{tmp}"], "--samples"),
    ("campaign_seed", ["campaign", "--seed", "x", "--out", "{tmp}"], "--seed"),
    ("campaign_noise_nan", ["campaign", "--noise-max", "nan", "--out", "{tmp}"], "--noise-max"),
    ("campaign_mass_rel", ["campaign", "--mass-rel", "2", "--out", "{tmp}"], "--mass-rel"),
    ("campaign_path", ["campaign", "--path", "gpu", "--out", "{tmp}"], "--path"),
    ("campaign_scenario", ["campaign", "--scenarios", "E9", "--out", "{tmp}"], "--scenarios"),
    (
        # E1's load comes at 1 s: a 0.5 s run would read no response to it, and the 1 s
        # window the stability verdict reads must come after the load.
        "campaign_duration_before_the_event",
        ["campaign", "--scenarios", "E1", "--duration", "0.5", "--out", "{tmp}"],
        "--duration = 0.5 is outside the allowed range: [2, 600] s",
    ),
    (
        "campaign_two_executors",
        ["campaign", "--workers", "2", "--dask-local", "2", "--out", "{tmp}"],
        "--dask-local",
    ),
    (
        "campaign_batch_with_noise",
        ["campaign", "--path", "batch", "--noise-max", "0.5", "--out", "{tmp}"],
        "--path",
    ),
]


@pytest.mark.parametrize(
    "argv, field", [row[1:] for row in CLI_BAD], ids=[row[0] for row in CLI_BAD]
)
def test_cli_user_error_is_one_line_and_exit_code_2(argv, field, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path / "out")) for a in argv]
    code = cli_main(argv)
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("biped-zmp") and "error:" in lines[0]
    assert field in lines[0]
    assert "Traceback" not in captured.err + captured.out


def test_cli_campaign_spec_mismatch_is_a_user_error(tmp_path, capsys):
    main = cli_main
    out = str(tmp_path / "c")
    args = [
        "campaign",
        "--scenarios",
        "E1",
        "--samples",
        "1",
        "--duration",
        "2",  # E1's load at 1 s and the 1 s stability window after it (shorter: refused)
        "--noise-max",
        "0",
        "--workers",
        "1",
        "--no-figure",
        "--quiet",
        "--out",
        out,
    ]
    assert main(args) == 0
    code = main(args[:-2] + ["--seed", "9", "--out", out])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "another campaign" in err[0]
