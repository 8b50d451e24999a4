"""The scenario file's schema (Caballero et al. 2004, secs. 8-10): the dataclasses a scenario
YAML file loads into, each with its allowed ranges (``validate``).

The disturbances are the model's own dataclasses (:mod:`biped_zmp.model.disturbances`), so a
range is checked in one place.  :mod:`biped_zmp.experiments.scenarios` loads a file into these
and turns a case into a cascade configuration.  The generated field reference:
``docs/scenario_reference.md``.

No ``from __future__ import annotations`` here: ``yaml_load_typed`` reads the dataclass field
types, which that import turns into strings.
"""

import dataclasses
import math
import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from biped_zmp.design.chain import END_METHODS
from biped_zmp.experiments.catalog import (
    CONTROLLERS,
    EXPERIMENT_CASES,
    EXPERIMENT_OPTIONAL_CASES,
    NO_SWITCHING_LOOP,
    SCENARIO_DIR,
)
from biped_zmp.model.calibrations import printed_static_gain_ratio
from biped_zmp.model.disturbances import (
    FootLoad,
    PlatformProfile,
    PlatformSinusoid,
    PlatformStep,
    check_ankle_amplitude,
    check_frequency,
    check_start_time,
)
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import prototype_scalars
from biped_zmp.paper.equations import K_FF
from biped_zmp.simulation.cascade import (
    MAX_ABS_K_FF,
    MAX_FORCE_NOISE_STD_N,
    MAX_LOG_PERIOD_S,
    TRUNK_SET_POINT_MARGIN_MOTOR_RAD,
    check_duration,
)
from biped_zmp.util.validation import check_choice, check_int, check_number, fail

__all__ = [
    "CONTROLLERS",
    "EXPERIMENT_CASES",
    "EXPERIMENT_OPTIONAL_CASES",
    "SCENARIO_DIR",
    "ANKLE_AMPLITUDE_MARGIN_MOTOR_RAD",
    "AnkleSinusoidSpec",
    "DisturbanceSpec",
    "AMPLITUDE_MEASURES",
    "AMPLITUDE_TARGETS_RELATIVE_TO",
    "AmplitudeRuleSpec",
    "K_FF_RULES",
    "compensating_k_ff_sign",
    "MetricSpec",
    "Scenario",
    "ScenarioSet",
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
    "no_switching": (
        "sliding_counterpart",
        "true (E1.sliding compares with the law without its switching term)",
        lambda c: c.sliding_counterpart,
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
    """Everything that disturbs the robot in one scenario: the model's disturbance
    dataclasses (platform steps add, as do sinusoids and profiles)."""

    platform_steps: list[PlatformStep] = field(default_factory=list)
    platform_sinusoids: list[PlatformSinusoid] = field(default_factory=list)
    platform_profiles: list[PlatformProfile] = field(default_factory=list)
    foot_loads: list[FootLoad] = field(default_factory=list)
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
    factor instead (cases compared at the same amplitude).  ``scale_foot_loads`` scales the
    masses on the foot by the same factor, so that a disturbance made of platform motion and
    masses is scaled as a whole (the masses' static ZMP shifts are otherwise left as they are,
    and the measured quantity is affine in the factor, not proportional to it).
    """

    measure: str = "open_margin"
    target: float = 0.2
    relative_to: str = "absolute"
    from_case: str | None = None
    scale_foot_loads: bool = False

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
    # Also run the closed loop with the sliding-mode law's switching term K_s v(s) removed
    # (k_s = 0, eq. 6): the counterfactual of the quasi-sliding band's attraction (E1).
    sliding_counterpart: bool = False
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
        if not self.closed_loop and self.sliding_counterpart:
            fail(
                f"{path}.sliding_counterpart",
                "false when closed_loop is false (the counterfactual is a closed loop)",
                self.sliding_counterpart,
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
        K = prototype_scalars(p)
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
        """The runs this scenario asks for: ``"closed"`` and/or ``"open"``, and
        :data:`NO_SWITCHING_LOOP` with ``sliding_counterpart``."""
        if not self.closed_loop:
            return ["open"]
        loops = ["closed", "open"] if self.open_loop_counterpart else ["closed"]
        return loops + ([NO_SWITCHING_LOOP] if self.sliding_counterpart else [])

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


@lru_cache(maxsize=4)
def is_schedule_file(controller) -> bool:
    """Whether a scenario's ``controller`` names a schedule.yaml (an existing ``.yaml`` /
    ``.yml`` file) rather than one of :data:`CONTROLLERS`."""
    return (
        isinstance(controller, str)
        and controller.endswith((".yaml", ".yml"))
        and Path(controller).is_file()
    )
