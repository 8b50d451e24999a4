"""The Python API and the YAML files share one rule: each mistake is one ValueError line
naming the field and its allowed range (the range constants of model.disturbances and
simulation.cascade)."""

import math

import pytest

from biped_zmp.experiments.scenarios import load_scenario
from biped_zmp.model.disturbances import FootLoad, PlatformProfile, PlatformSinusoid, PlatformStep
from biped_zmp.simulation.cascade import CascadeConfig, CascadeLog

#: (id, call, field, allowed range text).
API = [
    ("load_off_the_foot", lambda: FootLoad(position_m=0.5), "FootLoad.position_m", "[-0.1, 0.1] m"),
    ("load_heavy", lambda: FootLoad(mass_kg=25.0), "FootLoad.mass_kg", "(0, 20] kg"),
    ("load_text", lambda: FootLoad(mass_kg="1"), "FootLoad.mass_kg", "(0, 20] kg"),
    (
        "load_place_negative",
        lambda: FootLoad(place_time_s=-1.0),
        "FootLoad.place_time_s",
        "[0, 10000] s",
    ),
    (
        "load_removed_before_placed",
        lambda: FootLoad(place_time_s=2.0, remove_time_s=1.0),
        "FootLoad.remove_time_s",
        "(place_time_s = 2, 10000] s, or inf",
    ),
    (
        "load_remove_text",
        lambda: FootLoad(remove_time_s="never"),
        "FootLoad.remove_time_s",
        "or inf",
    ),
    (
        "step_amplitude",
        lambda: PlatformStep(amplitude_rad=5),
        "PlatformStep.amplitude_rad",
        "[-0.5, 0.5] rad",
    ),
    (
        "step_rise_zero",
        lambda: PlatformStep(rise_time_s=0.0),
        "PlatformStep.rise_time_s",
        "> 0 and <= 10 s",
    ),
    (
        "step_start_nan",
        lambda: PlatformStep(start_time_s=math.nan),
        "PlatformStep.start_time_s",
        "[0, 10000] s",
    ),
    (
        "sinusoid_amplitude",
        lambda: PlatformSinusoid(amplitude_rad=3.0),
        "PlatformSinusoid.amplitude_rad",
        "[-0.5, 0.5] rad",
    ),
    (
        "sinusoid_frequency",
        lambda: PlatformSinusoid(frequency_hz=50.0),
        "PlatformSinusoid.frequency_hz",
        "(0, 20] Hz",
    ),
    (
        "profile_tilt",
        lambda: PlatformProfile([0.0, 1.0], [0.0, 2.0]),
        "PlatformProfile.tilts_rad[1]",
        "[-0.5, 0.5] rad",
    ),
    (
        "profile_not_increasing",
        lambda: PlatformProfile([0.0, 0.0], [0.0, 0.1]),
        "PlatformProfile.times_s[1]",
        "strictly increasing",
    ),
    (
        "profile_not_a_list",
        lambda: PlatformProfile(3, [0.0]),
        "PlatformProfile.times_s",
        "a list of numbers",
    ),
    (
        "cascade_reference_text",
        lambda: CascadeConfig(zmp_reference="0"),
        "CascadeConfig.zmp_reference",
        "(-1, 1)",
    ),
    (
        "cascade_log_period",
        lambda: CascadeConfig(log_period_s=5.0),
        "CascadeConfig.log_period_s",
        "(0, 0.1] s",
    ),
    ("cascade_k_ff", lambda: CascadeConfig(k_ff=50.0), "CascadeConfig.k_ff", "[-10, 10]"),
    (
        "cascade_noise",
        lambda: CascadeConfig(force_noise_std_N=500.0),
        "CascadeConfig.force_noise_std_N",
        "[0, 100] N",
    ),
    (
        "cascade_ankle_amplitude",
        lambda: CascadeConfig(ankle_amplitude_rad=1000.0),
        "CascadeConfig.ankle_amplitude_rad",
        "[-300, 300] motor rad",
    ),
    (
        "cascade_ankle_start",
        lambda: CascadeConfig(ankle_start_time_s=-1.0),
        "CascadeConfig.ankle_start_time_s",
        "[0, 10000] s",
    ),
    (
        "cascade_initial_trunk",
        lambda: CascadeConfig(initial_trunk_motor_rad=900.0),
        "CascadeConfig.initial_trunk_motor_rad",
        "SMART's travel",
    ),
    (
        "cascade_initial_ankle",
        lambda: CascadeConfig(initial_ankle_motor_rad=-1000.0),
        "CascadeConfig.initial_ankle_motor_rad",
        "SMART's travel",
    ),
    (
        "cascade_load_off_its_foot",
        lambda: CascadeConfig(
            foot_loads=[FootLoad(position_m=0.1, foot=None)], prototype=_short_foot()
        ),
        "foot_loads[0].position_m",
        "[-0.05, 0.05] m",
    ),
    (
        "cascade_profiles_not_a_list",
        lambda: CascadeConfig(platform_profiles=PlatformStep()),
        "CascadeConfig.platform_profiles",
        "a list",
    ),
    ("simulate_duration_huge", lambda: _diagram().simulate(1e9), "duration_s", "(0, 600] s"),
]


def _short_foot():
    from biped_zmp.model.params import FootParams, PrototypeParams

    return PrototypeParams(
        foot=FootParams(
            rear_edge_position_m=-0.05,
            front_edge_position_m=0.05,
            rear_cell_position_m=-0.05,
            front_cell_position_m=0.05,
        )
    )


def _diagram():
    from biped_zmp.simulation.cascade import build_cascade_diagram

    return build_cascade_diagram(CascadeConfig())


#: (id, YAML text of one scenario, field path, allowed range text).
YAML = [
    ("yaml_duration_huge", "duration_s: 1e9\n", "duration_s", "(0, 600] s"),
    ("yaml_log_period_exponent", "log_period_s: 5e-1\n", "log_period_s", "(0, 0.1] s"),
    (
        "yaml_load_off_the_foot",
        "disturbances:\n  foot_loads:\n    - {position_m: 5e-1}\n",
        "disturbances.foot_loads[0].position_m",
        "[-0.1, 0.1] m",
    ),
    (
        "yaml_tilt",
        "disturbances:\n  platform_steps:\n    - {amplitude_rad: 2e0}\n",
        "disturbances.platform_steps[0].amplitude_rad",
        "[-0.5, 0.5] rad",
    ),
    (
        "yaml_frequency",
        "disturbances:\n  platform_sinusoids:\n    - {frequency_hz: 1e3}\n",
        "disturbances.platform_sinusoids[0].frequency_hz",
        "(0, 20] Hz",
    ),
    (
        "yaml_rise",
        "disturbances:\n  platform_steps:\n    - {rise_time_s: 0.0}\n",
        "disturbances.platform_steps[0].rise_time_s",
        "> 0 and <= 10 s",
    ),
    ("yaml_k_ff", "k_ff: 1e2\n", "k_ff", "[-10, 10]"),
    (
        "yaml_noise",
        "disturbances:\n  force_noise_std_N: 1e3\n",
        "disturbances.force_noise_std_N",
        "[0, 100] N",
    ),
]

#: (id, YAML text of a set, field path, text the line holds).
SETS = [
    (
        "e3_without_one_sided",
        "name: mine\nexperiment: E3\ncases:\n  - {name: a, open_loop_counterpart: true}\n",
        "cases",
        "['one_sided']",
    ),
    (
        "e5_without_ff",
        "name: mine\nexperiment: E5\ncases:\n  - {name: no_ff}\n",
        "cases",
        "missing: ['ff']",
    ),
    (
        "e6_without_scheduled",
        "name: mine\nexperiment: E6\ncases:\n  - {name: a}\n",
        "cases",
        "['scheduled']",
    ),
    (
        "e3_one_sided_without_open_loop",
        "name: mine\nexperiment: E3\ncases:\n  - {name: one_sided, disturbances: "
        "{platform_sinusoids: [{amplitude_rad: 0.03}]}}\n",
        "cases[0].open_loop_counterpart",
        "compare with the open loop",
    ),
    (
        "e5_no_ff_without_ankle_sinusoid",
        "name: mine\nexperiment: E5\ncases:\n  - {name: no_ff, open_loop_counterpart: true}\n"
        "  - {name: ff}\n",
        "cases[0].disturbances.ankle_sinusoid",
        "an ankle sinusoid",
    ),
]


def _one_line(make):
    with pytest.raises(ValueError) as info:
        make()
    message = str(info.value)
    assert len(message.splitlines()) == 1, message
    return message


@pytest.mark.parametrize(
    "make, field, allowed", [row[1:] for row in API], ids=[row[0] for row in API]
)
def test_api_mistake_is_one_line_naming_the_field_and_its_range(make, field, allowed):
    message = _one_line(make)
    assert field in message and allowed in message, message


@pytest.mark.parametrize(
    "text, field, allowed", [row[1:] for row in YAML + SETS], ids=[row[0] for row in YAML + SETS]
)
def test_yaml_mistake_is_one_line_naming_the_field_and_its_range(tmp_path, text, field, allowed):
    if not text.startswith("name:"):
        # (A row that sets duration_s itself: the loader refuses a key given twice.)
        text = "name: x\n" + ("" if text.startswith("duration_s:") else "duration_s: 3.0\n") + text
    path = tmp_path / "mine.yaml"
    path.write_text(text)
    message = _one_line(lambda: load_scenario(path))
    assert f"mine.yaml.{field}" in message or f"mine.yaml.cases[0].{field}" in message, message
    assert allowed in message, message
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.yaml"]  # nothing written


def test_the_tables_are_big_enough():
    assert len(API) + len(YAML) + len(SETS) >= 30
    ids = [row[0] for row in API + YAML + SETS]
    assert len(set(ids)) == len(ids)


def test_yaml_12_numbers_are_read_as_numbers(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text(
        "name: short\nduration_s: 1e-1\nlog_period_s: 5e-3\n"
        "disturbances:\n  foot_loads:\n    - {mass_kg: 1e0, place_time_s: 5E-2}\n"
    )
    case = load_scenario(path).cases[0]
    assert (case.duration_s, case.log_period_s) == (0.1, 0.005)
    assert case.disturbances.foot_loads[0].mass_kg == 1.0
    assert case.disturbances.foot_loads[0].place_time_s == 0.05


def test_an_unknown_signal_lists_the_names():
    log = CascadeLog(t=[0.0], signals={"zmp": [[0.0]], "state": [[0.0]] * 8})
    with pytest.raises(KeyError) as info:
        log["nope"]
    assert "zmp" in str(info.value) and "state" in str(info.value)
