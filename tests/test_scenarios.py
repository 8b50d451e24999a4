"""Scenario files: loading (yaml_load_typed), validation, conversion to CascadeConfig."""

import dataclasses
import math
import textwrap

import pytest

from biped_zmp.controllers.inner_loop import SlidingModeGains
from biped_zmp.experiments.catalog import NO_SWITCHING_LOOP
from biped_zmp.experiments.scenarios import (
    CONTROLLERS,
    Scenario,
    ScenarioSet,
    list_scenarios,
    load_scenario,
    outer_loop_params,
    scenario_events,
    scenario_to_config,
    static_zmp,
)
from biped_zmp.model.disturbances import FootLoad, PlatformSinusoid, PlatformStep
from biped_zmp.model.params import PrototypeParams
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram

SHIPPED = {
    "e1_load_steps": ("E1", 21),
    "e2_platform_step": ("E2", 23),
    "e3_platform_sinusoid": ("E3", 24),
    "e4_combined": ("E4", 25),
    "e5_ankle_sinusoid": ("E5", 26),
    "e6_switching": ("E6", 27),
}


def test_the_six_experiments_are_shipped_and_load():
    assert set(SHIPPED) <= set(list_scenarios())
    for name, (exp, fig) in SHIPPED.items():
        s = load_scenario(name)
        assert isinstance(s, ScenarioSet)
        assert (s.name, s.experiment, s.paper_figure) == (name, exp, fig)
        assert s.cases and all(isinstance(c, Scenario) for c in s.cases)
        for case in s.cases:
            assert case.controller in CONTROLLERS
            config = scenario_to_config(case, closed_loop=case.closed_loop)
            assert isinstance(config, CascadeConfig)


def test_e1_has_every_mass_and_side_placed_and_removed_with_both_counterparts():
    s = load_scenario("e1_load_steps")
    combos = set()
    for case in s.cases:
        (ld,) = case.disturbances.foot_loads
        combos.add((ld.mass_kg, ld.position_m))
        assert ld.remove_time_s is not None and ld.remove_time_s < case.duration_s
        assert case.loops == ["closed", "open", NO_SWITCHING_LOOP]
        assert [e["kind"] for e in scenario_events(case)] == ["load_placed", "load_removed"]
    # Paper section 8: 0.5, 1 and 2 kg at the front and rear of the foot (edges +-0.10 m).
    assert combos == {(m, x) for m in (0.5, 1.0, 2.0) for x in (0.09, -0.08)}


def test_the_sliding_counterpart_is_the_same_run_without_the_switching_term():
    """Its configuration differs from the closed loop's in k_s = 0 alone (eq. 6); a file
    asking for it without a closed loop, or an E1 case without it, is refused by name."""
    case = load_scenario("e1_load_steps").cases[0]
    law = scenario_to_config(case)
    cf = scenario_to_config(case, switching=False)
    assert cf.inner_loop.k_s == (0.0, 0.0) and law.inner_loop == SlidingModeGains()
    assert dataclasses.replace(cf, inner_loop=law.inner_loop) == law
    with pytest.raises(ValueError, match="sliding_counterpart"):
        dataclasses.replace(case, closed_loop=False, open_loop_counterpart=False).validate()
    sset = load_scenario("e1_load_steps")
    bare = dataclasses.replace(
        sset, cases=[dataclasses.replace(sset.cases[0], sliding_counterpart=False)]
    )
    with pytest.raises(ValueError, match="sliding_counterpart"):
        bare.validate()


def test_e5_compares_the_paper_feedforward_with_none_and_e6_starts_outside_the_flat_region():
    e5 = load_scenario("e5_ankle_sinusoid")
    assert e5.case("no_ff").k_ff == 0.0 and abs(e5.case("ff").effective_k_ff) == 1.25
    # A case compared with another takes its probe disturbance (the rule scales both alike).
    for c in e5.cases:
        src = c.amplitude_rule.from_case
        if src is not None:
            assert c.disturbances == e5.case(src).disturbances, c.name
    # The cases compared with no_ff take its amplitude factor.
    assert e5.case("ff").amplitude_rule.from_case == "no_ff"
    assert e5.case("ff_literal").amplitude_rule.from_case == "no_ff"
    e6 = load_scenario("e6_switching")
    sched = e6.case("scheduled")
    assert sched.controller == "eq16+end" and sched.initial_trunk_offset_motor_rad == 250.0
    # The switching threshold (150 +- 10 motor rad) lies between start and centre.
    assert sched.initial_trunk_offset_motor_rad > 160.0


def test_scenario_to_config_maps_every_field():
    s = load_scenario("e4_combined").cases[0]
    c = scenario_to_config(s, closed_loop=True)
    # The model's own dataclasses, as the file gives them (steps first, then sinusoids).
    assert [type(p) for p in c.platform_profiles] == [PlatformStep, PlatformSinusoid]
    assert c.platform_profiles[1].frequency_hz == 0.168
    assert all(isinstance(ld, FootLoad) for ld in c.foot_loads)
    assert [ld.remove_time_s for ld in c.foot_loads] == [16.0, 19.0]
    assert c.foot_loads[0] is not s.disturbances.foot_loads[0]  # a copy, not the file's
    assert c.closed_loop and c.regulator_centre is not None and c.regulator_end is None
    assert c.outer_loop is None  # K_FF at the default: the cascade's own outer-loop defaults
    o = scenario_to_config(s, closed_loop=False)
    assert not o.closed_loop and o.regulator_centre is None
    e5 = load_scenario("e5_ankle_sinusoid")
    c = scenario_to_config(e5.case("no_ff"))
    assert c.outer_loop.k_ff == 0.0
    assert c.ankle_amplitude_rad == 50.0 and c.ankle_frequency_hz == 0.25
    e3 = load_scenario("e3_platform_sinusoid")
    c = scenario_to_config(e3.case("one_sided"))
    assert [type(p) for p in c.platform_profiles] == [PlatformStep, PlatformSinusoid]


def test_outer_loop_params_reproduce_the_cascade_defaults():
    """The K_FF path must change K_FF and nothing else (catches drift in cascade.py)."""
    p = PrototypeParams()
    built = build_cascade_diagram(CascadeConfig()).outer_loop.params
    ours = build_cascade_diagram(
        CascadeConfig(outer_loop=outer_loop_params(p, 1.25))
    ).outer_loop.params
    assert dataclasses.asdict(built) == dataclasses.asdict(ours)
    zero = build_cascade_diagram(
        CascadeConfig(outer_loop=outer_loop_params(p, 0.0))
    ).outer_loop.params
    diff = {k for k, v in dataclasses.asdict(zero).items() if dataclasses.asdict(built)[k] != v}
    assert diff == {"k_ff"}


def test_static_zmp_of_the_initial_posture():
    p = PrototypeParams()
    assert abs(static_zmp(p, 50.0, 270.0)) < 1e-3
    # A positive trunk motor offset lowers the ZMP (eq. 9's DC gain -1.216e-4 per motor rad
    # at the centre, less further out where the SMART curve flattens).
    z = static_zmp(p, 50.0, 520.0)
    assert -250 * 1.216e-4 < z < -0.5 * 250 * 1.216e-4
    e6 = load_scenario("e6_switching").case("scheduled")
    assert scenario_to_config(e6).zmp_reference == pytest.approx(z)


def test_a_user_file_with_a_single_scenario_loads_the_same_way(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(
        textwrap.dedent("""\
        name: my_push
        description: 0.7 kg at the heel for 2 s
        duration_s: 4.0
        open_loop_counterpart: true
        disturbances:
          foot_loads:
            - {mass_kg: 0.7, position_m: -0.05, place_time_s: 0.5, remove_time_s: 2.5}
          platform_profiles:
            - {times_s: [0.0, 1.0, 2.0], tilts_rad: [0.0, 0.01, 0.0]}
        """)
    )
    s = load_scenario(path)
    assert s.experiment == "" and len(s.cases) == 1 and s.cases[0].name == "my_push"
    c = scenario_to_config(s.cases[0])
    assert c.foot_loads[0].mass_kg == 0.7 and len(c.platform_profiles) == 1
    # Defaults fill what the file leaves out.
    assert s.cases[0].controller == "eq16" and s.cases[0].k_ff == 1.25


def _write(tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(textwrap.dedent(text))
    return path


BASE = "    name: x\n    duration_s: 3.0\n"


@pytest.mark.parametrize(
    "extra, match",
    [
        ("bogus: 1\n", r"bad\.yaml\.bogus: unknown field"),
        (
            "disturbances:\n  foot_loads:\n    - {mass_kg: heavy}\n",
            r"disturbances\.foot_loads\[0\]\.mass_kg = 'heavy'.*a number",
        ),
        (
            "disturbances:\n  foot_loads:\n    - {mass_kg: -1.0}\n",
            r"disturbances\.foot_loads\[0\]\.mass_kg = -1\.0 is outside the allowed range",
        ),
        (
            "disturbances:\n  foot_loads:\n    - {position_m: 0.2}\n",
            r"foot_loads\[0\]\.position_m = 0\.2 .*on the foot",
        ),
        ("controller: lqr\n", r"controller = 'lqr' is outside the allowed range"),
        ("zmp_reference: 1.5\n", r"zmp_reference = 1\.5 .*\(-1, 1\)"),
        ("k_ff: .nan\n", r"k_ff = nan"),
        ("initial_trunk_offset_motor_rad: 400.0\n", r"initial_trunk_offset_motor_rad = 400\.0"),
        ("closed_loop: false\nopen_loop_counterpart: true\n", r"open_loop_counterpart"),
        (
            "initial_ankle_offset_motor_rad: 100.0\n"
            "disturbances:\n  ankle_sinusoid: {amplitude_motor_rad: 290.0}\n",
            r"ankle_sinusoid\.amplitude_motor_rad = 290\.0 .*end stops",
        ),
        (
            "disturbances:\n  platform_steps:\n    - {start_time_s: 5.0}\n",
            r"platform_steps\[0\]\.start_time_s = 5\.0 .*duration_s = 3\.0",
        ),
        ("metrics:\n  settling_band_fraction: 2.0\n", r"metrics\.settling_band_fraction = 2\.0"),
        (
            "disturbances:\n  foot_loads:\n    - {place_time_s: 1.0}\n    - {place_time_s: 1.1}\n"
            "    - {place_time_s: 1.2}\n",
            r"foot_loads\[2\]\.place_time_s .*at most 2 loads",
        ),
        ("log_period_s: [1]\n", r"log_period_s = \[1\] .*a number"),
        # A key given twice (duration_s, lines 2 and 3) is refused, not the last one taken.
        ("duration_s: 1.0\n", r"bad\.yaml: key 'duration_s' is given twice .*line 2 .*line 3"),
    ],
)
def test_bad_values_raise_value_error_naming_the_field(tmp_path, extra, match):
    text = BASE + "".join("    " + line + "\n" for line in extra.splitlines())
    with pytest.raises(ValueError, match=match):
        load_scenario(_write(tmp_path, text))


def test_set_files_check_names_and_experiment(tmp_path):
    path = _write(
        tmp_path,
        """\
        name: twice
        cases:
          - {name: a, duration_s: 2.0}
          - {name: a, duration_s: 2.0}
        """,
    )
    with pytest.raises(ValueError, match=r"cases\[1\]\.name = 'a' .*unique"):
        load_scenario(path)
    path = _write(tmp_path, "name: x\nexperiment: E9\ncases:\n  - {name: a}\n")
    with pytest.raises(ValueError, match=r"experiment = 'E9'"):
        load_scenario(path)
    with pytest.raises(ValueError, match="one of"):
        load_scenario("no_such_experiment")
    with pytest.raises(ValueError, match="missing.yaml. does not exist"):
        load_scenario(tmp_path / "missing.yaml")


def test_events_are_sorted_and_merged():
    s = load_scenario("e4_combined").cases[0]
    ev = scenario_events(s)
    # E4's file: step at 1 s, sinusoid from 3 s, masses on at 10 and 13 s, off at 16 and 19 s.
    assert [e["time_s"] for e in ev] == [1.0, 3.0, 10.0, 13.0, 16.0, 19.0]
    assert [e["kind"] for e in ev] == [
        "platform_step",
        "platform_sinusoid",
        "load_placed",
        "load_placed",
        "load_removed",
        "load_removed",
    ]
    # Events at one instant merge into one.
    two = dataclasses.replace(
        s.disturbances,
        foot_loads=[
            dataclasses.replace(ld, remove_time_s=19.0) for ld in s.disturbances.foot_loads
        ],
    )
    merged = scenario_events(dataclasses.replace(s, disturbances=two))
    assert merged[-1]["time_s"] == 19.0 and merged[-1]["kind"] == "load_removed+load_removed"
    assert math.isclose(ev[0]["time_s"], 1.0)
