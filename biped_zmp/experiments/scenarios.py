"""Scenarios of the paper's experiments (Caballero et al. 2004, secs. 8-10, Figs. 21-27) as
YAML files.

A scenario file is loaded with ``pydrake.common.yaml.yaml_load_typed`` into the dataclasses
below and converted to :class:`biped_zmp.simulation.cascade.CascadeConfig` by
:func:`scenario_to_config`.  The shipped files live in ``biped_zmp/experiments/scenarios/``
(package data); a user's own file runs the same way (:func:`load_scenario` takes a shipped
name or a path).  The file layout, the validation rules and how each shipped scenario reads
the paper: ``docs/experiments.md``.

Note: this module must not use ``from __future__ import annotations``: ``yaml_load_typed``
reads the dataclass field types, which that import turns into strings.
"""

import dataclasses
import math
import re
import types
import typing
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from biped_zmp.controllers.schedule import load_regulator_schedule
from biped_zmp.controllers.zmp_controller import ZmpControllerParams
from biped_zmp.design.chain import (
    END_METHODS,
    design_reduced_regulator,
    end_regulator,
    paper_regulator,
)
from biped_zmp.experiments.catalog import (
    CONTROLLERS,
    EXPERIMENT_CASES,
    EXPERIMENT_OPTIONAL_CASES,
    SCENARIO_DIR,
    list_scenarios,
)
from biped_zmp.model.calibrations import printed_static_gain_ratio
from biped_zmp.model.disturbances import (
    MAX_ANKLE_AMPLITUDE_MOTOR_RAD,
    MAX_EVENT_TIME_S,
    MAX_TILT_RAD,
    FootLoad,
    PlatformProfile,
    PlatformSinusoid,
    PlatformStep,
    check_ankle_amplitude,
    check_frequency,
    check_load_mass,
    check_load_position,
    check_placement,
    check_rise_time,
    check_start_time,
    check_tilt,
)
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import PrototypeScalars
from biped_zmp.model.statics import static_zmp
from biped_zmp.paper.equations import K_FF
from biped_zmp.simulation.cascade import (
    MAX_ABS_K_FF,
    MAX_FORCE_NOISE_STD_N,
    MAX_LOG_PERIOD_S,
    TRUNK_SET_POINT_MARGIN_MOTOR_RAD,
    CascadeConfig,
    check_duration,
    default_outer_loop_params,
)
from biped_zmp.util.validation import check_choice, check_int, check_number, fail, is_number

__all__ = [
    "CONTROLLERS",
    "EXPERIMENT_CASES",
    "EXPERIMENT_OPTIONAL_CASES",
    "PlatformStepSpec",
    "PlatformSinusoidSpec",
    "PlatformProfileSpec",
    "FootLoadSpec",
    "AnkleSinusoidSpec",
    "DisturbanceSpec",
    "MetricSpec",
    "Scenario",
    "ScenarioSet",
    "SCENARIO_DIR",
    "list_scenarios",
    "load_scenario",
    "scenario_to_config",
    "scenario_events",
    "static_zmp",
    "initial_motor_angles",
    "outer_loop_params",
    "AMPLITUDE_MEASURES",
    "AMPLITUDE_TARGETS_RELATIVE_TO",
    "AmplitudeRuleSpec",
    "K_FF_RULES",
    "compensating_k_ff_sign",
    "scale_amplitudes",
    "is_schedule_file",
]

#: How far a rule-scaled ankle sinusoid stays from the ankle's end stops [motor rad].
ANKLE_AMPLITUDE_MARGIN_MOTOR_RAD = 10.0

_NAME_RE = re.compile(r"^[a-z0-9][a-z0-9_]*$")

_NEEDS = {
    "closed": (
        "closed_loop",
        "true (the claims read its closed-loop run)",
        lambda c: c.closed_loop,
    ),
    "open": (
        "open_loop_counterpart",
        "true (the claims compare with the open loop)",
        lambda c: c.open_loop_counterpart,
    ),
    "platform_sinusoid": (
        "disturbances.platform_sinusoids",
        "at least one platform sinusoid (the claims read its frequency)",
        lambda c: bool(c.disturbances.platform_sinusoids),
    ),
    "ankle_sinusoid": (
        "disturbances.ankle_sinusoid",
        "an ankle sinusoid (the claims read its frequency)",
        lambda c: c.disturbances.ankle_sinusoid is not None,
    ),
}


# ------------------------------------------------------------------------------------------
# The YAML dataclasses (plain types only: float, int, str, bool, X | None, list[X], nested).
# ------------------------------------------------------------------------------------------


@dataclass
class PlatformStepSpec:
    """A step of the platform tilt [rad] (positive heel down), smoothed by a cosine ramp of
    ``rise_time_s`` (:class:`biped_zmp.model.disturbances.PlatformStep`).  Steps add."""

    amplitude_rad: float = 0.0
    start_time_s: float = 1.0
    rise_time_s: float = 0.2

    def validate(self, path: str, duration_s: float) -> None:
        check_tilt(f"{path}.amplitude_rad", self.amplitude_rad)
        check_start_time(f"{path}.start_time_s", self.start_time_s, duration_s)
        check_rise_time(f"{path}.rise_time_s", self.rise_time_s)


@dataclass
class PlatformSinusoidSpec:
    """``A sin(2 pi f (t - t0))`` of the platform tilt for t >= t0, faded in over one period
    (:class:`biped_zmp.model.disturbances.PlatformSinusoid`)."""

    amplitude_rad: float = 0.0
    frequency_hz: float = 0.5
    start_time_s: float = 1.0

    def validate(self, path: str, duration_s: float) -> None:
        check_tilt(f"{path}.amplitude_rad", self.amplitude_rad)
        check_frequency(f"{path}.frequency_hz", self.frequency_hz)
        check_start_time(f"{path}.start_time_s", self.start_time_s, duration_s)


@dataclass
class PlatformProfileSpec:
    """An arbitrary tilt profile through (time, tilt) samples, cubic with continuous
    acceleration (:class:`biped_zmp.model.disturbances.PlatformProfile`)."""

    times_s: list[float] = field(default_factory=list)
    tilts_rad: list[float] = field(default_factory=list)

    def validate(self, path: str, duration_s: float) -> None:
        if len(self.times_s) < 2 or len(self.times_s) != len(self.tilts_rad):
            fail(
                f"{path}.times_s",
                f"a list of >= 2 times, as long as tilts_rad ({len(self.tilts_rad)} values)",
                self.times_s,
            )
        for i, t in enumerate(self.times_s):
            check_start_time(f"{path}.times_s[{i}]", t)
            if i and not t > self.times_s[i - 1]:
                fail(
                    f"{path}.times_s[{i}]",
                    f"> times_s[{i - 1}] = {self.times_s[i - 1]} (strictly increasing)",
                    t,
                )
        for i, y in enumerate(self.tilts_rad):
            check_tilt(f"{path}.tilts_rad[{i}]", y)


@dataclass
class FootLoadSpec:
    """A calibrated mass placed on the foot at ``place_time_s`` and removed at
    ``remove_time_s`` (null: never).  Position forward of the ankle along the foot [m]
    (foot edges at -0.10 / +0.10 m).  ``placement_shape`` ``step`` (default), ``ramp`` or
    ``cosine`` with ``placement_s`` > 0: the weight comes onto (and off) the foot over that
    time (:class:`biped_zmp.model.disturbances.FootLoad`)."""

    mass_kg: float = 1.0
    position_m: float = 0.09
    place_time_s: float = 1.0
    remove_time_s: float | None = None
    placement_s: float = 0.0
    placement_shape: str = "step"

    def validate(self, path: str, duration_s: float, foot) -> None:
        check_load_mass(f"{path}.mass_kg", self.mass_kg)
        check_load_position(f"{path}.position_m", self.position_m, foot)
        check_start_time(f"{path}.place_time_s", self.place_time_s, duration_s)
        check_placement(path, self.placement_shape, self.placement_s)
        if self.remove_time_s is not None:
            check_number(
                f"{path}.remove_time_s",
                self.remove_time_s,
                self.place_time_s + self.placement_s,
                MAX_EVENT_TIME_S,
                lo_open=self.placement_s == 0.0,
                allowed=f"a number in (place_time_s + placement_s = "
                f"{self.place_time_s + self.placement_s:g}, "
                f"{MAX_EVENT_TIME_S:g}] s, or null (never removed)",
            )

    @property
    def off_time_s(self) -> float:
        """When the last of the mass has left the foot [s] (inf: never)."""
        return math.inf if self.remove_time_s is None else self.remove_time_s + self.placement_s


@dataclass
class AnkleSinusoidSpec:
    """Sinusoid added to the ankle motor reference [motor rad] (experiment E5), faded in over
    one period."""

    amplitude_motor_rad: float = 0.0
    frequency_hz: float = 0.5
    start_time_s: float = 1.0

    def validate(self, path: str, duration_s: float) -> None:
        check_ankle_amplitude(f"{path}.amplitude_motor_rad", self.amplitude_motor_rad)
        check_frequency(f"{path}.frequency_hz", self.frequency_hz)
        check_start_time(f"{path}.start_time_s", self.start_time_s, duration_s)


@dataclass
class DisturbanceSpec:
    """Everything that disturbs the robot in one scenario."""

    platform_steps: list[PlatformStepSpec] = field(default_factory=list)
    platform_sinusoids: list[PlatformSinusoidSpec] = field(default_factory=list)
    platform_profiles: list[PlatformProfileSpec] = field(default_factory=list)
    foot_loads: list[FootLoadSpec] = field(default_factory=list)
    ankle_sinusoid: AnkleSinusoidSpec | None = None
    force_noise_std_N: float = 0.0  # white noise on each load cell before the filter
    noise_seed: int = 0

    def validate(self, path: str, duration_s: float, foot) -> None:
        for name in ("platform_steps", "platform_sinusoids", "platform_profiles"):
            for i, item in enumerate(getattr(self, name)):
                item.validate(f"{path}.{name}[{i}]", duration_s)
        for i, ld in enumerate(self.foot_loads):
            ld.validate(f"{path}.foot_loads[{i}]", duration_s, foot)
        # The plant has two load slots.
        for i, ld in enumerate(self.foot_loads):
            t = ld.place_time_s
            on = [o for o in self.foot_loads if o.place_time_s <= t < o.off_time_s]
            if len(on) > 2:
                fail(
                    f"{path}.foot_loads[{i}].place_time_s",
                    f"a time when at most 2 loads are on the foot ({len(on)} at t = {t} s)",
                    t,
                )
        if self.ankle_sinusoid is not None:
            self.ankle_sinusoid.validate(f"{path}.ankle_sinusoid", duration_s)
        check_number(
            f"{path}.force_noise_std_N",
            self.force_noise_std_N,
            0.0,
            MAX_FORCE_NOISE_STD_N,
            unit="N",
        )
        check_int(
            f"{path}.noise_seed", self.noise_seed, 0, 2**31 - 1, allowed="an integer in [0, 2^31)"
        )


#: What an amplitude rule measures on its probe run: the open- or closed-loop ZMP margin
#: (max |ZMP - reference| over the analysis window) or the open-loop mean deviation; or,
#: without a probe run, the static ZMP shift of the case's largest platform tilt
#: (:func:`biped_zmp.model.statics.static_tilt_shift`).
AMPLITUDE_MEASURES = ("open_margin", "closed_margin", "open_mean", "static_tilt_shift")
#: What an amplitude rule's target is relative to: a number, or a multiple of the trunk's
#: static reach over the ZMP of the calibration that runs (biped_zmp.experiments.authority).
AMPLITUDE_TARGETS_RELATIVE_TO = ("absolute", "static_reach")


@dataclass
class AmplitudeRuleSpec:
    """Set a case's disturbance amplitudes by a documented rule instead of a number.

    The amplitudes written in the case are a probe: the case runs once as written (open or
    closed loop, as ``measure`` says), and every tilt and ankle amplitude is then scaled by
    one factor, ``target / measured``, so that the measured quantity reaches the target
    (the ZMP responds linearly to these amplitudes while nothing saturates; the value the
    scaled run reaches is reported beside the target).  ``from_case`` takes another case's
    factor instead (cases compared at the same amplitude).
    """

    measure: str = "open_margin"
    target: float = 0.2
    relative_to: str = "absolute"
    from_case: str | None = None

    def validate(self, path: str) -> None:
        check_choice(f"{path}.measure", self.measure, AMPLITUDE_MEASURES)
        check_choice(f"{path}.relative_to", self.relative_to, AMPLITUDE_TARGETS_RELATIVE_TO)
        check_number(f"{path}.target", self.target, 0.0, 1.0, lo_open=True)
        if self.from_case is not None and not _NAME_RE.match(str(self.from_case)):
            fail(f"{path}.from_case", "a case name of this file, or null", self.from_case)


#: How a case's ``k_ff`` is read: as given, or as the magnitude of a feedforward whose sign
#: compensates the ankle's static effect on the ZMP by the printed estimate
#: (:func:`compensating_k_ff_sign`).
K_FF_RULES = ("as_given", "compensating")


def compensating_k_ff_sign() -> float:
    """The sign of a K_FF that compensates an ankle motion, from the printed estimate: both
    motors move the ZMP the same way when the static gain ratio of Delta_hat is positive
    (:func:`biped_zmp.model.calibrations.printed_static_gain_ratio`), so the trunk must move
    against the ankle."""
    return -math.copysign(1.0, printed_static_gain_ratio())


#: MetricSpec.sliding_start_s when the file does not set it [s].
_DEFAULT_SLIDING_START_S = 0.5


@dataclass
class MetricSpec:
    """How the metrics of a scenario are taken (documented per scenario file).

    Settling band around the reference ZMP for a disturbance event: ``max(settling_band_min,
    settling_band_fraction * |open-loop step of that event|)``, where the open-loop step is the
    open-loop counterpart's ZMP at the end of the event window minus its pre-event level (no
    counterpart: ``settling_band_min``).  Settling time: see
    :func:`biped_zmp.experiments.metrics.settling_time`.
    """

    settling_band_fraction: float = 0.1  # of the open-loop ZMP step (90 % rejected)
    settling_band_min: float = 0.002  # [normalised ZMP], about 4x the measured ZMP's ripple
    pre_event_s: float = 0.2  # pre-event level = mean over this long before the event
    analysis_start_s: float | None = None  # margin / RMS / mean window (None: first event)
    analysis_end_s: float | None = None  # (None: end of run)
    # Sliding-band statistics from here (start-up chatter skipped); the default falls back to
    # 0 in a shorter run (sliding_start_for).
    sliding_start_s: float = _DEFAULT_SLIDING_START_S
    sliding_inside_fraction_min: float = 0.9  # "attracted": |phi_i| <= s_a on >= this fraction
    sliding_exit_max_s: float = 0.1  # "returns quickly": no excursion outside s_a longer than
    jump_window_s: float = 0.1  # set-point jump test: increments compared over +- this window
    jump_ratio_max: float = 2.0  # a switch "jumps" if its increment exceeds this x the window's

    def validate(self, path: str, duration_s: float) -> None:
        check_number(f"{path}.settling_band_fraction", self.settling_band_fraction, 0.0, 1.0)
        check_number(f"{path}.settling_band_min", self.settling_band_min, 0.0, 1.0)
        check_number(f"{path}.pre_event_s", self.pre_event_s, 0.0, 10.0, lo_open=True)
        for name in ("analysis_start_s", "analysis_end_s"):
            v = getattr(self, name)
            if v is not None:
                check_number(
                    f"{path}.{name}",
                    v,
                    0.0,
                    duration_s,
                    allowed=f"[0, duration_s = {duration_s}] s or null",
                )
        if (
            self.analysis_start_s is not None
            and self.analysis_end_s is not None
            and not self.analysis_end_s > self.analysis_start_s
        ):
            fail(
                f"{path}.analysis_end_s",
                f"> analysis_start_s = {self.analysis_start_s}",
                self.analysis_end_s,
            )
        if self.sliding_start_s != _DEFAULT_SLIDING_START_S:
            check_number(
                f"{path}.sliding_start_s",
                self.sliding_start_s,
                0.0,
                duration_s,
                hi_open=True,
                allowed=f"[0, duration_s = {duration_s}) s",
            )
        check_number(
            f"{path}.sliding_inside_fraction_min", self.sliding_inside_fraction_min, 0.0, 1.0
        )
        check_number(f"{path}.sliding_exit_max_s", self.sliding_exit_max_s, 0.0, 10.0, lo_open=True)
        check_number(f"{path}.jump_window_s", self.jump_window_s, 0.0, 10.0, lo_open=True)
        check_number(f"{path}.jump_ratio_max", self.jump_ratio_max, 1.0, 1e6)

    def sliding_start_for(self, duration_s: float) -> float:
        """Where the sliding-band statistics start in a run of ``duration_s``: the default
        0.5 s start falls back to 0 in a run no longer than that."""
        if self.sliding_start_s >= duration_s:
            return 0.0
        return self.sliding_start_s


@dataclass
class Scenario:
    """One simulated situation, closed loop and (optionally) its open-loop counterpart.

    The fields mirror :class:`biped_zmp.simulation.cascade.CascadeConfig`'s user-facing ones.  Motor
    angles are given as offsets from the SMART centres (gamma_c = 50 ankle, 270 trunk).
    """

    name: str = ""
    description: str = ""
    duration_s: float = 5.0
    closed_loop: bool = True  # run the closed loop (ZMP loop on)
    open_loop_counterpart: bool = False  # also run it with the ZMP loop off (inner loop on)
    controller: str = "eq16"  # one of CONTROLLERS
    end_region_offset_motor_rad: float = 250.0  # design point of C_red_E ("+end" controllers)
    # How C_red_E is made: "scaled_centre" (the centre regulator over the SMART gain ratio, so
    # the end loop keeps the centre's S and T) or "synthesis" (mixsyn on the scaled plant).
    end_regulator_method: str = "scaled_centre"
    k_ff: float = K_FF  # feedforward gain (Caballero et al. 2004, sec. 9): ankle -> trunk speed
    zmp_reference: float | None = 0.0  # normalised; null: static ZMP of the initial posture
    initial_ankle_offset_motor_rad: float = 0.0
    initial_trunk_offset_motor_rad: float = 0.0
    disturbances: DisturbanceSpec = field(default_factory=DisturbanceSpec)
    metrics: MetricSpec = field(default_factory=MetricSpec)
    log_period_s: float = 0.005
    k_ff_rule: str = "as_given"  # one of K_FF_RULES
    amplitude_rule: AmplitudeRuleSpec | None = None  # None: the amplitudes as written

    @property
    def effective_k_ff(self) -> float:
        """The K_FF the run uses (``k_ff_rule``)."""
        if self.k_ff_rule == "compensating":
            return compensating_k_ff_sign() * abs(self.k_ff)
        return self.k_ff

    def validate(self, path: str = "scenario", params=None) -> None:
        p = PrototypeParams() if params is None else params
        check_choice(f"{path}.k_ff_rule", self.k_ff_rule, K_FF_RULES)
        check_choice(f"{path}.end_regulator_method", self.end_regulator_method, END_METHODS)
        if self.amplitude_rule is not None:
            self.amplitude_rule.validate(f"{path}.amplitude_rule")
        if not (isinstance(self.name, str) and _NAME_RE.match(self.name)):
            fail(f"{path}.name", "a non-empty lower-case identifier [a-z0-9_]", self.name)
        check_duration(f"{path}.duration_s", self.duration_s)
        if not self.closed_loop and self.open_loop_counterpart:
            fail(
                f"{path}.open_loop_counterpart",
                "false when closed_loop is false (the run is already open loop)",
                self.open_loop_counterpart,
            )
        if self.controller not in CONTROLLERS and not is_schedule_file(self.controller):
            fail(
                f"{path}.controller",
                f"one of {CONTROLLERS}, or the path of an existing schedule.yaml written by "
                "biped-zmp design",
                self.controller,
            )
        check_number(
            f"{path}.end_region_offset_motor_rad",
            self.end_region_offset_motor_rad,
            0.0,
            300.0,
            lo_open=True,
        )
        check_number(f"{path}.k_ff", self.k_ff, -MAX_ABS_K_FF, MAX_ABS_K_FF)
        if self.zmp_reference is not None:
            check_number(
                f"{path}.zmp_reference",
                self.zmp_reference,
                -1.0,
                1.0,
                lo_open=True,
                hi_open=True,
                allowed="(-1, 1) (normalised ZMP, +-1 = foot edge), "
                "or null (the static ZMP of the initial posture)",
            )
        K = PrototypeScalars(p)
        ca = p.ankle_smart.motor_angle_centre_rad
        ct_ = p.trunk_smart.motor_angle_centre_rad
        lo, hi = K.stop_lo[0] - ca, K.stop_hi[0] - ca
        check_number(
            f"{path}.initial_ankle_offset_motor_rad",
            self.initial_ankle_offset_motor_rad,
            lo,
            hi,
            allowed=f"[{lo:.1f}, {hi:.1f}] motor rad (inside the ankle end stops)",
        )
        # The outer loop's set point lives inside the end stops (cascade.py).
        margin = TRUNK_SET_POINT_MARGIN_MOTOR_RAD
        lo, hi = K.stop_lo[1] + margin - ct_, K.stop_hi[1] - margin - ct_
        check_number(
            f"{path}.initial_trunk_offset_motor_rad",
            self.initial_trunk_offset_motor_rad,
            lo,
            hi,
            allowed=f"[{lo:.1f}, {hi:.1f}] motor rad (the trunk set point's travel)",
        )
        self.disturbances.validate(f"{path}.disturbances", self.duration_s, p.foot)
        a = self.disturbances.ankle_sinusoid
        if a is not None:
            g = ca + self.initial_ankle_offset_motor_rad
            if not (
                K.stop_lo[0] <= g - abs(a.amplitude_motor_rad)
                and g + abs(a.amplitude_motor_rad) <= K.stop_hi[0]
            ):
                fail(
                    f"{path}.disturbances.ankle_sinusoid.amplitude_motor_rad",
                    f"|A| keeping {g:.1f} +- A inside the ankle end stops "
                    f"[{K.stop_lo[0]:.1f}, {K.stop_hi[0]:.1f}]",
                    a.amplitude_motor_rad,
                )
        self.metrics.validate(f"{path}.metrics", self.duration_s)
        check_number(
            f"{path}.log_period_s", self.log_period_s, 0.0, MAX_LOG_PERIOD_S, lo_open=True, unit="s"
        )

    @property
    def loops(self) -> list[str]:
        """The runs this scenario asks for: ``"closed"`` and/or ``"open"``."""
        if not self.closed_loop:
            return ["open"]
        return ["closed", "open"] if self.open_loop_counterpart else ["closed"]

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass
class ScenarioSet:
    """A scenario file: one experiment made of one or more cases."""

    name: str = ""
    description: str = ""
    experiment: str = ""  # "E1".."E6": the paper's claim set applied to it; "" = metrics only
    paper_figure: int | None = None
    cases: list[Scenario] = field(default_factory=list)

    def validate(self, path: str = "scenario", params=None) -> None:
        if not (isinstance(self.name, str) and _NAME_RE.match(self.name)):
            fail(f"{path}.name", "a non-empty lower-case identifier [a-z0-9_]", self.name)
        allowed = ("", "E1", "E2", "E3", "E4", "E5", "E6")
        if self.experiment not in allowed:
            fail(f"{path}.experiment", f"one of {allowed}", self.experiment)
        if not self.cases:
            fail(f"{path}.cases", "a non-empty list of scenarios", self.cases)
        seen = set()
        for i, case in enumerate(self.cases):
            case.validate(f"{path}.cases[{i}]", params)
            if case.name in seen:
                fail(f"{path}.cases[{i}].name", "unique within the file", case.name)
            seen.add(case.name)
        self.check_experiment_cases(path)

    def check_experiment_cases(self, path: str = "scenario") -> None:
        """The cases the claims of ``experiment`` read are there and have what the claims
        need (:data:`EXPERIMENT_CASES`; documented in ``docs/experiments.md``)."""
        if not self.experiment:
            return
        names = [c.name for c in self.cases]
        required = EXPERIMENT_CASES[self.experiment]
        named = [n for n in required if n not in ("*", "[0]")]
        missing = [n for n in named if n not in names]
        if missing:
            optional = list(EXPERIMENT_OPTIONAL_CASES.get(self.experiment, {}))
            extra = f"; optional: {optional}" if optional else ""
            fail(
                f"{path}.cases",
                f"a list holding the case(s) {named} that experiment "
                f"{self.experiment}'s claims read (missing: {missing}{extra}); or "
                "experiment: '' for metrics only",
                names,
            )
        checks = []
        for key, needs in required.items():
            if key == "*":
                checks += [(i, needs) for i in range(len(self.cases))]
            elif key == "[0]":
                checks.append((0, needs))
            else:
                checks.append((names.index(key), needs))
        for key, needs in EXPERIMENT_OPTIONAL_CASES.get(self.experiment, {}).items():
            if key in names:
                checks.append((names.index(key), needs))
        for i, needs in checks:
            case = self.cases[i]
            for need in needs:
                field_name, allowed, ok = _NEEDS[need]
                if not ok(case):
                    value = case
                    for part in field_name.split("."):
                        value = getattr(value, part)
                    fail(
                        f"{path}.cases[{i}].{field_name}",
                        f"{allowed} in case {case.name!r} of experiment {self.experiment}",
                        value,
                    )

    def case(self, name: str) -> Scenario:
        for c in self.cases:
            if c.name == name:
                return c
        raise ValueError(
            f"case = {name!r} is outside the allowed range: one of {[c.name for c in self.cases]}"
        )

    def subset(self, names) -> "ScenarioSet":
        """A copy with only the named cases (in the given order)."""
        return dataclasses.replace(self, cases=[self.case(n) for n in names])

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


# ------------------------------------------------------------------------------------------
# Loading.
# ------------------------------------------------------------------------------------------

#: What ``typing.get_origin`` returns for ``X | None`` (and for ``typing.Optional[X]``).
_UNIONS = (types.UnionType, typing.Union)


def _type_name(tp) -> str:
    origin = typing.get_origin(tp)
    if origin in _UNIONS:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return f"{_type_name(args[0])} or null"
    if origin is list:
        return f"a list of {_type_name(typing.get_args(tp)[0])}"
    if dataclasses.is_dataclass(tp):
        return f"a mapping ({tp.__name__})"
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(
        tp, str(tp)
    )


def _check_yaml_types(value, tp, path: str) -> None:
    """Walk the untyped YAML against the dataclass schema: unknown keys and wrong types get a
    ValueError naming the field (``yaml_load_typed``'s own messages often do not)."""
    origin = typing.get_origin(tp)
    if origin in _UNIONS:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return
        _check_yaml_types(value, args[0], path)
        return
    if origin is list:
        if not isinstance(value, list):
            fail(path, _type_name(tp), value)
        (item,) = typing.get_args(tp)
        for i, v in enumerate(value):
            _check_yaml_types(v, item, f"{path}[{i}]")
        return
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            fail(path, _type_name(tp), value)
        hints = typing.get_type_hints(tp)
        for key, v in value.items():
            if key not in hints:
                raise ValueError(
                    f"{path}.{key}: unknown field; allowed fields of {tp.__name__}: {sorted(hints)}"
                )
            _check_yaml_types(v, hints[key], f"{path}.{key}")
        return
    if tp is float:
        if not is_number(value):
            fail(path, "a number", value)
    elif tp is int:
        if not (isinstance(value, int) and not isinstance(value, bool)):
            fail(path, "an integer", value)
    elif tp is bool:
        if not isinstance(value, bool):
            fail(path, "true or false", value)
    elif tp is str:
        if not isinstance(value, str):
            fail(path, "a string", value)


class _Yaml12Loader(yaml.SafeLoader):
    """PyYAML's safe loader with the YAML 1.2 core schema's floats: ``5e-3`` and ``1e9`` are
    numbers (PyYAML's YAML 1.1 rule wants a dot, ``5.0e-3``, and reads them as strings)."""


_FLOAT_12 = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                       |\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
                       |[0-9][0-9_]*[eE][-+]?[0-9]+)
                       |[-+]?\.(?:inf|Inf|INF)
                       |\.(?:nan|NaN|NAN))$""",
    re.X,
)
# The float rule replaced in place (its first characters, "-+.0123456789", are the same).
_Yaml12Loader.yaml_implicit_resolvers = {
    first: [
        (tag, _FLOAT_12 if tag == "tag:yaml.org,2002:float" else regexp)
        for tag, regexp in resolvers
    ]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}


def _resolve(name_or_path) -> Path:
    if (
        isinstance(name_or_path, Path)
        or any(s in str(name_or_path) for s in ("/", "\\"))
        or str(name_or_path).endswith((".yaml", ".yml"))
    ):
        path = Path(name_or_path)
        if not path.is_file():
            raise ValueError(
                f"scenario file = {str(path)!r} is outside the allowed range: an existing YAML file"
            )
        return path
    path = SCENARIO_DIR / f"{name_or_path}.yaml"
    if not path.is_file():
        raise ValueError(
            f"scenario = {name_or_path!r} is outside the allowed range: a path to "
            f"a YAML file or one of {list_scenarios()}"
        )
    return path


def load_scenario(name_or_path, params=None) -> ScenarioSet:
    """Load and validate a scenario file: a shipped name (see :func:`list_scenarios`) or a
    path.  A file holding a single :class:`Scenario` becomes a set of one case.

    Raises
    ------
    ValueError
        Unknown file, unknown key, wrong type, or a value outside its allowed range (the
        message names the file and the field).
    """
    path = _resolve(name_or_path)
    label = path.name
    try:
        raw = yaml.load(path.read_text(), Loader=_Yaml12Loader)  # noqa: S506 -- a SafeLoader
    except yaml.YAMLError as error:
        raise ValueError(f"{label}: not valid YAML: {error}") from None
    if not isinstance(raw, dict):
        raise ValueError(
            f"{label}: the top level must be a mapping (a scenario set with "
            "'cases', or one scenario)"
        )
    is_set = "cases" in raw
    schema = ScenarioSet if is_set else Scenario
    _check_yaml_types(raw, schema, label)
    try:
        # Re-dumped, every float carries a dot, which the YAML 1.1 reader of
        # yaml_load_typed reads as a number.
        loaded = yaml_load_typed(schema=schema, data=yaml.safe_dump(raw))
    except (RuntimeError, ValueError, AssertionError, TypeError) as error:
        raise ValueError(f"{label}: {error}") from None
    if not is_set:
        loaded = ScenarioSet(
            name=loaded.name or "custom",
            description=loaded.description,
            experiment="",
            cases=[loaded],
        )
    loaded.validate(label, params)
    return loaded


# ------------------------------------------------------------------------------------------
# Conversion to the cascade.
# ------------------------------------------------------------------------------------------


def outer_loop_params(prototype, k_ff: float):
    """The outer-loop parameters the cascade uses by default, with ``k_ff`` changed."""
    return default_outer_loop_params(prototype, k_ff=float(k_ff))


@lru_cache(maxsize=4)
def is_schedule_file(controller) -> bool:
    """Whether a scenario's ``controller`` names a schedule.yaml (an existing ``.yaml`` /
    ``.yml`` file) rather than one of :data:`CONTROLLERS`."""
    return (
        isinstance(controller, str)
        and controller.endswith((".yaml", ".yml"))
        and Path(controller).is_file()
    )


def _regulators(controller: str, end_offset: float, end_method: str = "scaled_centre"):
    base = controller.split("+")[0]
    if base in ("eq16", "eq15"):
        centre = paper_regulator(base)
    else:
        centre = design_reduced_regulator(6).reduced_unscaled
    end = None
    if controller.endswith("+end"):
        # eq. 15 has no end counterpart of its own: the end regulator scales eq. 16's.
        which = "ours" if base == "ours" else "eq16"
        end = end_regulator(which, float(end_offset), end_method).regulator
    return centre, end


def initial_motor_angles(scenario: Scenario, params=None):
    """(ankle, trunk) motor angles [motor rad] a scenario starts from: its offsets from the
    SMART centres."""
    p = PrototypeParams() if params is None else params
    return (
        p.ankle_smart.motor_angle_centre_rad + scenario.initial_ankle_offset_motor_rad,
        p.trunk_smart.motor_angle_centre_rad + scenario.initial_trunk_offset_motor_rad,
    )


def scenario_to_config(scenario: Scenario, closed_loop: bool = True, params=None):
    """The :class:`~biped_zmp.simulation.cascade.CascadeConfig` of one run of ``scenario``.

    ``closed_loop=False`` gives the open-loop counterpart: same disturbances and initial
    state, ZMP loop off (trunk set point held; no feedforward).
    """
    p = PrototypeParams() if params is None else params
    scenario.validate(scenario.name or "scenario", p)
    d = scenario.disturbances
    profiles = (
        [PlatformStep(s.amplitude_rad, s.start_time_s, s.rise_time_s) for s in d.platform_steps]
        + [
            PlatformSinusoid(s.amplitude_rad, s.frequency_hz, s.start_time_s)
            for s in d.platform_sinusoids
        ]
        + [PlatformProfile(list(s.times_s), list(s.tilts_rad)) for s in d.platform_profiles]
    )
    loads = [
        FootLoad(
            ld.mass_kg,
            ld.position_m,
            ld.place_time_s,
            math.inf if ld.remove_time_s is None else ld.remove_time_s,
            placement_s=ld.placement_s,
            placement_shape=ld.placement_shape,
        )
        for ld in d.foot_loads
    ]
    g1, g2 = initial_motor_angles(scenario, p)
    zref = scenario.zmp_reference
    if zref is None:
        zref = static_zmp(p, g1, g2)
    centre = end = regulators = None
    outer = None
    if scenario.effective_k_ff != ZmpControllerParams().k_ff:
        outer = outer_loop_params(p, scenario.effective_k_ff)
    if closed_loop and is_schedule_file(scenario.controller):
        # A designed schedule (sec. 10 generalised): its regulators and region boundaries on
        # top of this prototype's outer-loop limits.
        schedule = load_regulator_schedule(
            scenario.controller, base_params=outer_loop_params(p, scenario.effective_k_ff)
        )
        outer, regulators = schedule.params, list(schedule.regulators)
    elif closed_loop:
        centre, end = _regulators(
            scenario.controller,
            scenario.end_region_offset_motor_rad,
            scenario.end_regulator_method,
        )
    a = d.ankle_sinusoid
    return CascadeConfig(
        prototype=p,
        outer_loop=outer,
        regulator_centre=centre,
        regulator_end=end,
        regulators=regulators,
        closed_loop=bool(closed_loop),
        zmp_reference=float(zref),
        platform_profiles=profiles,
        foot_loads=loads,
        ankle_amplitude_rad=0.0 if a is None else float(a.amplitude_motor_rad),
        ankle_frequency_hz=0.5 if a is None else float(a.frequency_hz),
        ankle_start_time_s=1.0 if a is None else float(a.start_time_s),
        initial_ankle_motor_rad=g1,
        initial_trunk_motor_rad=g2,
        force_noise_std_N=float(d.force_noise_std_N),
        noise_seed=int(d.noise_seed),
        log_period_s=float(scenario.log_period_s),
    )


def scenario_events(scenario: Scenario) -> list[dict]:
    """The disturbance events of a scenario, sorted by time: ``{"time_s", "kind", "label"}``.

    Kinds: ``load_placed``, ``load_removed``, ``platform_step``, ``platform_sinusoid``,
    ``platform_profile``, ``ankle_sinusoid``.  Events at the same instant are merged.
    """
    d = scenario.disturbances
    events = []
    for ld in d.foot_loads:
        events.append(
            (ld.place_time_s, "load_placed", f"{ld.mass_kg:g} kg placed at {ld.position_m:+.3f} m")
        )
        if ld.remove_time_s is not None and ld.remove_time_s < scenario.duration_s:
            events.append(
                (
                    ld.remove_time_s,
                    "load_removed",
                    f"{ld.mass_kg:g} kg removed from {ld.position_m:+.3f} m",
                )
            )
    for s in d.platform_steps:
        events.append(
            (s.start_time_s, "platform_step", f"platform tilt step {s.amplitude_rad:+g} rad")
        )
    for s in d.platform_sinusoids:
        events.append(
            (
                s.start_time_s,
                "platform_sinusoid",
                f"platform sinusoid {s.amplitude_rad:g} rad, {s.frequency_hz:g} Hz",
            )
        )
    for s in d.platform_profiles:
        events.append((s.times_s[0], "platform_profile", "platform profile"))
    if d.ankle_sinusoid is not None:
        a = d.ankle_sinusoid
        events.append(
            (
                a.start_time_s,
                "ankle_sinusoid",
                f"ankle sinusoid {a.amplitude_motor_rad:g} motor rad, {a.frequency_hz:g} Hz",
            )
        )
    events = [e for e in events if e[0] < scenario.duration_s]
    events.sort(key=lambda e: e[0])
    merged = []
    for t, kind, label in events:
        if merged and abs(merged[-1]["time_s"] - t) < 1e-9:
            merged[-1]["kind"] += "+" + kind
            merged[-1]["label"] += "; " + label
        else:
            merged.append({"time_s": float(t), "kind": kind, "label": label})
    return merged


def scale_amplitudes(scenario: Scenario, factor: float, params=None) -> tuple[Scenario, bool]:
    """A copy of ``scenario`` with every platform tilt and the ankle sinusoid's amplitude
    multiplied by ``factor`` (its amplitude rule then spent), and whether an amplitude had to
    be clipped to its allowed range (the tilt limit, or the ankle's end stops)."""
    p = PrototypeParams() if params is None else params
    d = scenario.disturbances
    clipped = False

    def tilt(a: float) -> float:
        nonlocal clipped
        v = a * factor
        if abs(v) > MAX_TILT_RAD:
            clipped = True
            v = math.copysign(MAX_TILT_RAD, v)
        return v

    ankle = d.ankle_sinusoid
    if ankle is not None:
        K = PrototypeScalars(p)
        g = p.ankle_smart.motor_angle_centre_rad + scenario.initial_ankle_offset_motor_rad
        room = min(
            min(g - K.stop_lo[0], K.stop_hi[0] - g) - ANKLE_AMPLITUDE_MARGIN_MOTOR_RAD,
            MAX_ANKLE_AMPLITUDE_MOTOR_RAD,
        )
        a = ankle.amplitude_motor_rad * factor
        if abs(a) > room:
            clipped = True
            a = math.copysign(room, a)
        ankle = dataclasses.replace(ankle, amplitude_motor_rad=a)
    scaled = dataclasses.replace(
        d,
        platform_steps=[
            dataclasses.replace(x, amplitude_rad=tilt(x.amplitude_rad)) for x in d.platform_steps
        ],
        platform_sinusoids=[
            dataclasses.replace(x, amplitude_rad=tilt(x.amplitude_rad))
            for x in d.platform_sinusoids
        ],
        platform_profiles=[
            dataclasses.replace(x, tilts_rad=[tilt(y) for y in x.tilts_rad])
            for x in d.platform_profiles
        ],
        ankle_sinusoid=ankle,
    )
    return dataclasses.replace(scenario, disturbances=scaled, amplitude_rule=None), clipped
