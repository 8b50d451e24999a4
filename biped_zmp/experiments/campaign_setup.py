"""A campaign run's set-up: the scenario and the nominal outer loop of a task, the run's
:class:`~biped_zmp.simulation.cascade.CascadeConfig` (the scenario's once per process, then per
sample only what the sample changes) and the scenario's event times the metrics read."""

from __future__ import annotations

import dataclasses

from biped_zmp.experiments.campaign_sampling import CampaignSpec, Sample, resolve_scenario
from biped_zmp.experiments.scenario_schema import is_schedule_file
from biped_zmp.experiments.scenarios import (
    initial_motor_angles,
    outer_loop_params,
    scenario_events,
    scenario_to_config,
)
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.statics import static_zmp
from biped_zmp.simulation.monitors import RunOutcome, TippingParams

__all__ = [
    "BATCH_LOG_PERIOD_S",
    "task_scenario",
    "nominal_outer_loop",
    "campaign_config",
    "scenario_info",
    "error_outcome",
]

#: Log period of the batched path [s]: one inner-loop sample, so that the post-hoc tipping
#: instant has the Drake witness' resolution on the default fixed-step path.
BATCH_LOG_PERIOD_S = 0.9e-3

# The nominal outer loop by K_FF, the scenarios by name and their configurations on the
# nominal prototype, built once per process: a task of 25 runs on the kernel otherwise
# spends a fifth of its time rebuilding them.
_OUTER_LOOPS: dict = {}
_SCENARIOS: dict = {}
_BASES: dict = {}
_KEPT = 16


def nominal_outer_loop(scenario):
    """The controller's outer-loop parameters: its travel limits come from the nominal
    prototype (it never reads the sample), the same for every run of a scenario."""
    key = repr(scenario.k_ff)
    if key not in _OUTER_LOOPS:
        _OUTER_LOOPS[key] = outer_loop_params(PrototypeParams(), scenario.k_ff)
    return _OUTER_LOOPS[key]


def task_scenario(spec: CampaignSpec, name: str):
    """The scenario of a task, parsed once per campaign and process."""
    key = (spec.fingerprint, name)
    if key not in _SCENARIOS:
        if len(_SCENARIOS) > _KEPT:
            _SCENARIOS.clear()
        _SCENARIOS[key] = resolve_scenario(name)[1]
    return _SCENARIOS[key]


def _campaign_changes(spec: CampaignSpec, scenario, batch: bool) -> dict:
    """What a campaign sets on the scenario's configuration besides the sample."""
    changes = {"outer_loop": nominal_outer_loop(scenario)}
    if batch:
        changes["log_period_s"] = BATCH_LOG_PERIOD_S
    else:
        changes["tipping"] = TippingParams(zmp_limit=spec.zmp_limit)
    return changes


def _sample_changes(sample: Sample, batch: bool) -> dict:
    # The batched path has no sensor noise.
    noise = 0.0 if batch else float(sample.force_noise_std_N)
    return {"force_noise_std_N": noise, "noise_seed": int(sample.noise_seed)}


def _full_config(spec: CampaignSpec, scenario, sample: Sample, batch: bool):
    cfg = scenario_to_config(scenario, closed_loop=True, params=sample.prototype)
    changes = {**_campaign_changes(spec, scenario, batch), **_sample_changes(sample, batch)}
    return dataclasses.replace(cfg, **changes)


def _base_config(spec: CampaignSpec, scenario, batch: bool):
    """The scenario's campaign configuration on the nominal prototype, or None where
    ``scenario_to_config`` reads the prototype beyond the initial posture and the reference
    (a designed schedule's regulators are built on the prototype's outer-loop limits)."""
    key = (id(scenario), spec.zmp_limit, batch)
    entry = _BASES.get(key)
    if entry is None:
        base = None
        if not is_schedule_file(scenario.controller):
            cfg = scenario_to_config(scenario, closed_loop=True, params=PrototypeParams())
            base = dataclasses.replace(cfg, **_campaign_changes(spec, scenario, batch))
        if len(_BASES) > _KEPT:
            _BASES.clear()
        # The entry holds the scenario, so that its id keys no other object.
        entry = _BASES[key] = (scenario, base)
    return entry[1]


def campaign_config(spec: CampaignSpec, scenario, sample: Sample, *, batch: bool):
    """The closed-loop :class:`~biped_zmp.simulation.cascade.CascadeConfig` of one run.

    On the batched path (``batch``) the log period is one inner-loop sample and there is no
    sensor noise; on the kernel and Drake paths the tipping monitor stops at
    ``spec.zmp_limit``.  The same configuration as ``scenario_to_config`` on the sample with
    the campaign's changes: the scenario's once, then per sample the fields the prototype
    sets there (its checks, the initial motor angles, the static reference where the
    scenario has none); ``tests/test_campaign_batch.py`` compares the two."""
    base = _base_config(spec, scenario, batch)
    if base is None:
        return _full_config(spec, scenario, sample, batch)
    p = sample.prototype
    scenario.validate(scenario.name or "scenario", p)
    g1, g2 = initial_motor_angles(scenario, p)
    zref = scenario.zmp_reference
    if zref is None:
        zref = static_zmp(p, g1, g2)
    return dataclasses.replace(
        base,
        prototype=p,
        initial_ankle_motor_rad=g1,
        initial_trunk_motor_rad=g2,
        zmp_reference=float(zref),
        **_sample_changes(sample, batch),
    )


def scenario_info(scenario, duration_s: float) -> dict:
    """The times a run's metrics read: the first event, the next one, the sinusoid's period,
    the analysis window and the duration."""
    events = [e["time_s"] for e in scenario_events(scenario)]
    d = scenario.disturbances
    freq = None
    if d.platform_sinusoids:
        freq = d.platform_sinusoids[0].frequency_hz
    elif d.ankle_sinusoid is not None:
        freq = d.ankle_sinusoid.frequency_hz
    t_event = events[0] if events else 0.0
    later = [e for e in events if e > t_event + 1e-9]
    m = scenario.metrics
    return {
        "t_event": t_event,
        "t_next": later[0] if later else None,
        "period_s": None if freq is None else 1.0 / freq,
        "analysis_start": m.analysis_start_s if m.analysis_start_s is not None else t_event,
        "analysis_end": m.analysis_end_s,
        "duration_s": duration_s,
    }


def error_outcome(message: str) -> RunOutcome:
    """The outcome of a run whose set-up failed."""
    return RunOutcome("numerical_failure", 0.0, message, "error", "")
