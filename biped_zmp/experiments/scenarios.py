"""Scenarios of the paper's experiments (Caballero et al. 2004, secs. 8-10, Figs. 21-27) as
YAML files: loading a file, and turning one case into a cascade configuration.

A scenario file is loaded with ``pydrake.common.yaml.yaml_load_typed`` into the dataclasses of
:mod:`biped_zmp.experiments.scenario_schema` (re-exported here) and converted to
:class:`biped_zmp.simulation.cascade.CascadeConfig` by :func:`scenario_to_config`.  The shipped
files live in ``biped_zmp/experiments/scenarios/`` (package data); a user's own file runs the
same way (:func:`load_scenario` takes a shipped name or a path).  The file layout and how each
shipped scenario reads the paper: ``docs/experiments.md``; every field:
``docs/scenario_reference.md``.
"""

import dataclasses
import math
from pathlib import Path

from biped_zmp.controllers.inner_loop import SlidingModeGains
from biped_zmp.controllers.schedule import load_regulator_schedule
from biped_zmp.controllers.zmp_controller import ZmpControllerParams
from biped_zmp.design.chain import design_reduced_regulator, end_regulator, paper_regulator
from biped_zmp.experiments.catalog import list_scenarios
from biped_zmp.experiments.scenario_schema import (
    AMPLITUDE_MEASURES,
    AMPLITUDE_TARGETS_RELATIVE_TO,
    ANKLE_AMPLITUDE_MARGIN_MOTOR_RAD,
    CONTROLLERS,
    EXPERIMENT_CASES,
    EXPERIMENT_OPTIONAL_CASES,
    K_FF_RULES,
    SCENARIO_DIR,
    AmplitudeRuleSpec,
    AnkleSinusoidSpec,
    DisturbanceSpec,
    MetricSpec,
    Scenario,
    ScenarioSet,
    compensating_k_ff_sign,
    is_schedule_file,
)
from biped_zmp.model.disturbances import (
    MAX_ANKLE_AMPLITUDE_MOTOR_RAD,
    MAX_LOAD_MASS_KG,
    MAX_TILT_RAD,
)
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import PrototypeScalars
from biped_zmp.model.statics import static_zmp
from biped_zmp.simulation.cascade import CascadeConfig, default_outer_loop_params
from biped_zmp.util.memo import BoundedMemo
from biped_zmp.util.yaml_files import parse_yaml, read_text
from biped_zmp.util.yaml_typed import load_typed

__all__ = [
    "CONTROLLERS",
    "EXPERIMENT_CASES",
    "EXPERIMENT_OPTIONAL_CASES",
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


def _resolve(name_or_path) -> Path:
    if (
        isinstance(name_or_path, Path)
        or any(s in str(name_or_path) for s in ("/", "\\"))
        or str(name_or_path).endswith((".yaml", ".yml"))
    ):
        return Path(name_or_path)  # read_text says if it is missing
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

    The file is read once and loaded by ``yaml_load_typed``
    (:func:`biped_zmp.util.yaml_files.load_typed`); the ranges are then checked once, by
    the dataclasses' own ``validate``.

    Raises
    ------
    ValueError
        Missing or unreadable file, bad YAML, a duplicate or unknown key, a wrong type, or
        a value outside its allowed range (the message names the file and the field).
    """
    path = _resolve(name_or_path)
    text = read_text(path, "scenario file")
    raw = parse_yaml(text, str(path))
    if not isinstance(raw, dict):
        raise ValueError(
            f"{path}: the top level must be a mapping (a scenario set with "
            "'cases', or one scenario)"
        )
    is_set = "cases" in raw
    schema = ScenarioSet if is_set else Scenario
    loaded = load_typed(path, schema, "scenario file", raw=raw, text=text)
    if not is_set:
        loaded = ScenarioSet(
            name=loaded.name or "custom",
            description=loaded.description,
            experiment="",
            cases=[loaded],
        )
    loaded.validate(path.name, params)
    return loaded


# ------------------------------------------------------------------------------------------
# Conversion to the cascade.
# ------------------------------------------------------------------------------------------


def outer_loop_params(prototype, k_ff: float):
    """The outer-loop parameters the cascade uses by default, with ``k_ff`` changed."""
    return default_outer_loop_params(prototype, k_ff=float(k_ff))


# The regulators by (controller, end offset, end method): fixed numbers (the printed
# controllers unscaled, or the package's design), the same for every run of a campaign.
# Regulators are not changed after they are built.
_REGULATORS = BoundedMemo(lambda key: _build_regulators(*key), limit=16)


def _regulators(controller: str, end_offset: float, end_method: str = "scaled_centre"):
    return _REGULATORS((controller, float(end_offset), end_method))


def _build_regulators(controller: str, end_offset: float, end_method: str):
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


def scenario_to_config(
    scenario: Scenario, closed_loop: bool = True, params=None, switching: bool = True
):
    """The :class:`~biped_zmp.simulation.cascade.CascadeConfig` of one run of ``scenario``.

    ``closed_loop=False`` gives the open-loop counterpart: same disturbances and initial
    state, ZMP loop off (trunk set point held; no feedforward).  ``switching=False`` gives
    the sliding counterpart: the inner loop without its switching term (k_s = 0, eq. 6).
    """
    p = PrototypeParams() if params is None else params
    scenario.validate(scenario.name or "scenario", p)
    d = scenario.disturbances
    # The model's own dataclasses, copied (the config must not share them with the file).
    profiles = [
        dataclasses.replace(x)
        for x in (*d.platform_steps, *d.platform_sinusoids, *d.platform_profiles)
    ]
    loads = [dataclasses.replace(ld) for ld in d.foot_loads]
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
        inner_loop=SlidingModeGains() if switching else SlidingModeGains(k_s=(0.0, 0.0)),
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
        if ld.remove_time_s < scenario.duration_s:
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


def scale_amplitudes(
    scenario: Scenario, factor: float, params=None, *, scale_foot_loads: bool = False
) -> tuple[Scenario, bool]:
    """A copy of ``scenario`` with every platform tilt and the ankle sinusoid's amplitude
    multiplied by ``factor`` (its amplitude rule then spent), and whether an amplitude had to
    be clipped to its allowed range (the tilt limit, or the ankle's end stops).  With
    ``scale_foot_loads`` every mass on the foot is multiplied by ``factor`` too (clipped to
    ``MAX_LOAD_MASS_KG``)."""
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

    def mass(m: float) -> float:
        nonlocal clipped
        v = m * factor
        if v > MAX_LOAD_MASS_KG:
            clipped = True
            v = MAX_LOAD_MASS_KG
        return v

    loads = (
        [dataclasses.replace(x, mass_kg=mass(x.mass_kg)) for x in d.foot_loads]
        if scale_foot_loads
        else d.foot_loads
    )
    scaled = dataclasses.replace(
        d,
        foot_loads=loads,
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
