"""The scenario file reference (``docs/scenario_reference.md``), generated from the schema's
dataclasses: every field with its type, unit, allowed range and default.

Names, types and defaults are read from the dataclasses; the allowed ranges come from
:data:`FIELDS`, written with the same constants the ``validate`` methods check against, and
``tests/test_scenario_reference.py`` probes each numeric bound against ``validate`` and keeps
the file equal to :func:`scenario_reference_markdown`.
"""

import dataclasses
import math
import typing
from dataclasses import dataclass

from biped_zmp.design.chain import END_METHODS
from biped_zmp.experiments.scenario_schema import (
    AMPLITUDE_MEASURES,
    AMPLITUDE_TARGETS_RELATIVE_TO,
    CONTROLLERS,
    K_FF_RULES,
    AmplitudeRuleSpec,
    AnkleSinusoidSpec,
    DisturbanceSpec,
    MetricSpec,
    Scenario,
    ScenarioSet,
)
from biped_zmp.model.disturbances import (
    LOAD_PLACEMENT_SHAPES,
    MAX_ANKLE_AMPLITUDE_MOTOR_RAD,
    MAX_EVENT_TIME_S,
    MAX_FREQUENCY_HZ,
    MAX_LOAD_MASS_KG,
    MAX_PLACEMENT_S,
    MAX_RISE_TIME_S,
    MAX_TILT_RAD,
    FootLoad,
    PlatformProfile,
    PlatformSinusoid,
    PlatformStep,
)
from biped_zmp.model.params import FootParams, PrototypeParams
from biped_zmp.model.plant import PrototypeScalars
from biped_zmp.simulation.cascade import (
    MAX_ABS_K_FF,
    MAX_DURATION_S,
    MAX_FORCE_NOISE_STD_N,
    MAX_LOG_PERIOD_S,
    TRUNK_SET_POINT_MARGIN_MOTOR_RAD,
)
from biped_zmp.util.validation import range_text
from biped_zmp.util.yaml_typed import type_name

__all__ = ["Range", "SCHEMA_CLASSES", "FIELDS", "scenario_reference_markdown"]


@dataclass(frozen=True)
class Range:
    """A numeric range ``lo..hi`` that ``validate`` enforces (``extra``: e.g. ``or null``)."""

    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    extra: str = ""

    def text(self) -> str:
        t = range_text(self.lo, self.hi, lo_open=self.lo_open, hi_open=self.hi_open)
        return t + (f" {self.extra}" if self.extra else "")


#: The schema's classes in the order the reference lists them.
SCHEMA_CLASSES = (
    ScenarioSet,
    Scenario,
    DisturbanceSpec,
    PlatformStep,
    PlatformSinusoid,
    PlatformProfile,
    FootLoad,
    AnkleSinusoidSpec,
    MetricSpec,
    AmplitudeRuleSpec,
)


def _offset_ranges():
    """The initial motor offsets' ranges [motor rad]: inside the ankle end stops, and the
    trunk set point's travel (the stops less the outer loop's margin)."""
    p = PrototypeParams()
    k = PrototypeScalars(p)
    ca, ct_ = p.ankle_smart.motor_angle_centre_rad, p.trunk_smart.motor_angle_centre_rad
    m = TRUNK_SET_POINT_MARGIN_MOTOR_RAD
    ankle = Range(k.stop_lo[0] - ca, k.stop_hi[0] - ca, unit="motor rad")
    trunk = Range(k.stop_lo[1] + m - ct_, k.stop_hi[1] - m - ct_, unit="motor rad")
    return ankle, trunk


_ANKLE_OFFSET, _TRUNK_OFFSET = _offset_ranges()
_FOOT = FootParams()
_IDENT = "a lower-case identifier [a-z0-9_]"


def _choices(values) -> str:
    return "one of " + ", ".join(f"`{v}`" if v else '`""`' for v in values)


#: ``"Class.field"`` -> (meaning, allowed): a :class:`Range` or a text.
FIELDS = {
    "ScenarioSet.name": ("the file's name", _IDENT),
    "ScenarioSet.description": ("free text", "a string"),
    "ScenarioSet.experiment": (
        "the paper's claim set applied to the runs (`docs/experiments.md`); empty: metrics only",
        _choices(("", "E1", "E2", "E3", "E4", "E5", "E6")),
    ),
    "ScenarioSet.paper_figure": (
        "the paper's figure number the runs reproduce",
        "an integer or null",
    ),
    "ScenarioSet.cases": (
        "the runs; the cases the experiment's claims read must be there",
        "a non-empty list of Scenario, names unique",
    ),
    "Scenario.name": ("the case's name", _IDENT),
    "Scenario.description": ("free text", "a string"),
    "Scenario.duration_s": ("simulated time", Range(0.0, MAX_DURATION_S, lo_open=True)),
    "Scenario.closed_loop": ("run with the ZMP loop on", "true or false"),
    "Scenario.open_loop_counterpart": (
        "also run it with the ZMP loop off (inner loop on)",
        "true or false; false when closed_loop is false",
    ),
    "Scenario.sliding_counterpart": (
        "also run the closed loop without the sliding-mode law's switching term (k_s = 0, "
        "eq. 6): E1.sliding's counterfactual",
        "true or false; false when closed_loop is false",
    ),
    "Scenario.controller": (
        "the outer-loop regulator (`eq16`/`eq15`: the printed eqs. 16/15; `ours`: our eq. 14 "
        "design reduced by BST; `+end`: scheduled with an end-region regulator)",
        _choices(CONTROLLERS) + ", or the path of a `schedule.yaml` written by `biped-zmp design`",
    ),
    "Scenario.end_region_offset_motor_rad": (
        "design point of the end-region regulator (`+end` controllers)",
        Range(0.0, 300.0, lo_open=True),
    ),
    "Scenario.end_regulator_method": (
        "how the end-region regulator is made",
        _choices(END_METHODS),
    ),
    "Scenario.k_ff": (
        "feedforward gain, ankle -> trunk speed (sec. 9)",
        Range(-MAX_ABS_K_FF, MAX_ABS_K_FF),
    ),
    "Scenario.zmp_reference": (
        "ZMP reference (+-1 = foot edge); null: the static ZMP of the initial posture",
        Range(-1.0, 1.0, lo_open=True, hi_open=True, extra="or null"),
    ),
    "Scenario.initial_ankle_offset_motor_rad": (
        "ankle motor start, from the SMART centre (inside the end stops)",
        _ANKLE_OFFSET,
    ),
    "Scenario.initial_trunk_offset_motor_rad": (
        "trunk motor start, from the SMART centre (the set point's travel)",
        _TRUNK_OFFSET,
    ),
    "Scenario.disturbances": ("what disturbs the robot", "a DisturbanceSpec mapping"),
    "Scenario.metrics": ("how the metrics are taken", "a MetricSpec mapping"),
    "Scenario.log_period_s": ("logging period", Range(0.0, MAX_LOG_PERIOD_S, lo_open=True)),
    "Scenario.k_ff_rule": (
        "`compensating`: |k_ff| with the sign that compensates the ankle by the printed estimate",
        _choices(K_FF_RULES),
    ),
    "Scenario.amplitude_rule": (
        "set the amplitudes by a rule instead of a number; null: as written",
        "an AmplitudeRuleSpec mapping or null",
    ),
    "DisturbanceSpec.platform_steps": ("platform tilt steps (they add)", "a list of PlatformStep"),
    "DisturbanceSpec.platform_sinusoids": ("platform tilt sinusoids", "a list of PlatformSinusoid"),
    "DisturbanceSpec.platform_profiles": (
        "tilt profiles through samples",
        "a list of PlatformProfile",
    ),
    "DisturbanceSpec.foot_loads": (
        "masses placed on the foot",
        "a list of FootLoad; at most 2 on the foot at once",
    ),
    "DisturbanceSpec.ankle_sinusoid": (
        "a sinusoid on the ankle motor reference (E5)",
        "an AnkleSinusoidSpec mapping or null",
    ),
    "DisturbanceSpec.force_noise_std_N": (
        "white noise on each load cell before the filter",
        Range(0.0, MAX_FORCE_NOISE_STD_N),
    ),
    "DisturbanceSpec.noise_seed": ("seed of that noise", "an integer in [0, 2^31)"),
    "PlatformStep.amplitude_rad": (
        "tilt step, heel down positive",
        Range(-MAX_TILT_RAD, MAX_TILT_RAD),
    ),
    "PlatformStep.start_time_s": ("when the step starts", "[0, duration_s)"),
    "PlatformStep.rise_time_s": (
        "cosine ramp duration",
        Range(0.0, MAX_RISE_TIME_S, lo_open=True),
    ),
    "PlatformSinusoid.amplitude_rad": ("tilt amplitude", Range(-MAX_TILT_RAD, MAX_TILT_RAD)),
    "PlatformSinusoid.frequency_hz": ("frequency", Range(0.0, MAX_FREQUENCY_HZ, lo_open=True)),
    "PlatformSinusoid.start_time_s": ("start (faded in over one period)", "[0, duration_s)"),
    "PlatformProfile.times_s": (
        "sample times",
        f"a list of >= 2 strictly increasing times in [0, {MAX_EVENT_TIME_S:g}], as long as "
        "tilts_rad",
    ),
    "PlatformProfile.tilts_rad": (
        "tilt at each time (cubic, continuous acceleration)",
        f"a list of numbers in [-{MAX_TILT_RAD:g}, {MAX_TILT_RAD:g}]",
    ),
    "FootLoad.mass_kg": ("the mass", Range(0.0, MAX_LOAD_MASS_KG, lo_open=True)),
    "FootLoad.position_m": (
        "forward of the ankle along the foot",
        Range(_FOOT.rear_edge_position_m, _FOOT.front_edge_position_m, extra="(on the foot)"),
    ),
    "FootLoad.place_time_s": ("when it is placed", "[0, duration_s)"),
    "FootLoad.remove_time_s": (
        "when it is removed",
        f"(place_time_s, {MAX_EVENT_TIME_S:g}] and >= place_time_s + placement_s, or `.inf` "
        "(never)",
    ),
    "FootLoad.placement_s": (
        "how long the mass takes to come onto (and off) the foot",
        f"0 for `step`; in (0, {MAX_PLACEMENT_S:g}] otherwise",
    ),
    "FootLoad.placement_shape": ("how it comes on", _choices(LOAD_PLACEMENT_SHAPES)),
    "AnkleSinusoidSpec.amplitude_motor_rad": (
        "amplitude on the ankle motor reference (start +- amplitude inside the end stops)",
        Range(-MAX_ANKLE_AMPLITUDE_MOTOR_RAD, MAX_ANKLE_AMPLITUDE_MOTOR_RAD),
    ),
    "AnkleSinusoidSpec.frequency_hz": ("frequency", Range(0.0, MAX_FREQUENCY_HZ, lo_open=True)),
    "AnkleSinusoidSpec.start_time_s": ("start (faded in over one period)", "[0, duration_s)"),
    "MetricSpec.settling_band_fraction": (
        "settling band as a fraction of the open-loop ZMP step",
        Range(0.0, 1.0),
    ),
    "MetricSpec.settling_band_min": ("smallest settling band [normalised ZMP]", Range(0.0, 1.0)),
    "MetricSpec.pre_event_s": (
        "pre-event level: mean over this long",
        Range(0.0, 10.0, lo_open=True),
    ),
    "MetricSpec.analysis_start_s": (
        "margin / RMS / mean window start; null: the first event",
        "[0, duration_s] or null",
    ),
    "MetricSpec.analysis_end_s": (
        "window end; null: the end of the run",
        "(analysis_start_s, duration_s] or null",
    ),
    "MetricSpec.sliding_start_s": (
        "sliding-band statistics from here (the default falls back to 0 in a shorter run)",
        "[0, duration_s)",
    ),
    "MetricSpec.jump_window_s": ("set-point jump test window", Range(0.0, 10.0, lo_open=True)),
    "MetricSpec.jump_ratio_max": ("a switch 'jumps' above this increment ratio", Range(1.0, 1e6)),
    "AmplitudeRuleSpec.measure": ("what the probe run measures", _choices(AMPLITUDE_MEASURES)),
    "AmplitudeRuleSpec.target": (
        "the value the measure is scaled to",
        Range(0.0, 1.0, lo_open=True),
    ),
    "AmplitudeRuleSpec.relative_to": (
        "the target as a number or a multiple of the trunk's static reach",
        _choices(AMPLITUDE_TARGETS_RELATIVE_TO),
    ),
    "AmplitudeRuleSpec.from_case": (
        "take another case's factor instead; null: this case's probe",
        "a case name of the file, or null",
    ),
    "AmplitudeRuleSpec.scale_foot_loads": (
        "scale the masses on the foot by the same factor (the disturbance as a whole)",
        "true or false",
    ),
}

#: Unit of a field from its name's suffix (the package's naming rule).
_UNITS = (
    ("_motor_rad", "motor rad"),
    ("_rad_s", "rad/s"),
    ("_rad", "rad"),
    ("_hz", "Hz"),
    ("_kg", "kg"),
    ("_m", "m"),
    ("_N", "N"),
    ("_s", "s"),
)


def _unit(name: str) -> str:
    for suffix, unit in _UNITS:
        if name.endswith(suffix):
            return unit
    return "-"


def _yaml_fields(cls):
    return [f for f in dataclasses.fields(cls) if f.metadata.get("yaml", True)]


def _default(f) -> str:
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
    else:
        return "required"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return ".inf" if value == math.inf else f"{value:g}"
    if isinstance(value, str):
        return f"`{value}`" if value else '`""`'
    if isinstance(value, list):
        return "[]" if not value else f"`{value}`"
    if dataclasses.is_dataclass(value):
        return "its defaults"
    return f"`{value}`"


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def scenario_reference_markdown() -> str:
    """The reference as Markdown (what ``docs/scenario_reference.md`` holds)."""
    lines = [
        "# Scenario file reference",
        "",
        "Every field of a scenario YAML file (`biped-zmp simulate FILE`, "
        "`biped_zmp.experiments.scenarios.load_scenario`), generated from the dataclasses by "
        "`biped_zmp.report.scenario_reference` (regenerate with `python -m "
        "biped_zmp.report.scenario_reference > docs/scenario_reference.md`; a test keeps "
        "this file current). How the shipped files read the paper: `docs/experiments.md`.",
        "",
        "A file is one `ScenarioSet` (with `cases:`) or one `Scenario`. Numbers are YAML 1.2 "
        "(`5e-3` is a number); a key given twice, an unknown key or a wrong type is refused "
        "in one line naming the file, the field (and both lines of a duplicate). The "
        "disturbances are the model's own dataclasses (`biped_zmp.model.disturbances`), so "
        "the same ranges hold in Python. Unit `-`: none. A field left out keeps its default.",
        "",
    ]
    for cls in SCHEMA_CLASSES:
        doc = " ".join((cls.__doc__ or "").split())
        first = doc.split(". ")[0].rstrip(".") + "." if doc else ""
        lines += [f"## {cls.__name__}", "", first, ""]
        lines += [
            "| field | type | unit | allowed | default | meaning |",
            "|---|---|---|---|---|---|",
        ]
        hints = typing.get_type_hints(cls)
        for f in _yaml_fields(cls):
            meaning, allowed = FIELDS[f"{cls.__name__}.{f.name}"]
            allowed = allowed.text() if isinstance(allowed, Range) else allowed
            lines.append(
                f"| `{f.name}` | {_cell(type_name(hints[f.name]))} | {_unit(f.name)} | "
                f"{_cell(allowed)} | {_cell(_default(f))} | {_cell(meaning)} |"
            )
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(scenario_reference_markdown(), end="")
