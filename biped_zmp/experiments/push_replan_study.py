"""The re-planning loop's impulse thresholds over push durations (Caballero et al. 2004,
sec. 4), by the impulse study's rule (a grid of peak forces, then bisection), against the
inner loop alone and the ZMP loop.  Numbers: ``docs/single_support.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from biped_zmp.design.push_force_estimator import sensor_filter_lag_s
from biped_zmp.design.single_support import (
    TRUNK_ACCELERATION_ZMP_BUDGET,
    trunk_acceleration_limit,
)
from biped_zmp.experiments.impulse_study import PUSH_DURATIONS_S
from biped_zmp.experiments.push_replan import ReplanParams, run_replanning
from biped_zmp.model.sensors import ForceSensorParams
from biped_zmp.simulation.single_support import SingleSupportConfig
from biped_zmp.simulation.single_support_fast import prepare_fast
from biped_zmp.util.validation import check_number, fail

__all__ = [
    "replan_variants",
    "REPLAN_VARIANTS",
    "CHECK_VARIANT",
    "SELECTION_DURATIONS_S",
    "HELD_OUT_DURATIONS_S",
    "ReplanThreshold",
    "replan_threshold",
    "replan_table",
    "ReplanCheck",
    "replan_check",
]


def replan_variants(sensors: ForceSensorParams | None = None) -> dict:
    """The designs the study measures, by name (``docs/single_support.md`` gives each one's
    criterion), their lead the lag of ``sensors``' filter (None: the default sensors): the
    push held at its estimate, plan from the measured state, worst margin; the same from the
    tracked reference with the final rest's margin weighted as the worst one; the estimate
    extrapolated along its slope; the held push with the worst margin kept above the
    shaper's acceleration budget (0.1) and the final rest's margin maximised, the
    acceleration limited as the shaper's; the same with the held estimate advanced along its
    slope by its filter's lag; three branches (held, growing, ended)."""
    lag_s = sensor_filter_lag_s(sensors)
    return {
        "held": ReplanParams(),
        "held_terminal": ReplanParams(terminal_weight=1.0, plan_from="reference"),
        "extrapolated": ReplanParams(predictor="linear", lag_s=lag_s, plan_from="reference"),
        "floor": ReplanParams(
            terminal_weight=1.0,
            plan_from="reference",
            margin_floor=TRUNK_ACCELERATION_ZMP_BUDGET,
            acceleration_limit_motor_rad_s2=trunk_acceleration_limit(),
        ),
        "floor_lead": ReplanParams(
            terminal_weight=1.0,
            plan_from="reference",
            margin_floor=TRUNK_ACCELERATION_ZMP_BUDGET,
            acceleration_limit_motor_rad_s2=trunk_acceleration_limit(),
            lag_s=lag_s,
        ),
        "branches": ReplanParams(
            predictor="scenarios",
            lag_s=lag_s,
            plan_from="reference",
            overload_cost_per_V=1000.0,
            near_margin=0.0,
        ),
    }


#: :func:`replan_variants` for the default force sensors (the names; a run's own variant is
#: built from its configuration's sensors).
REPLAN_VARIANTS = replan_variants()


def _variant(variant: str, base: SingleSupportConfig) -> ReplanParams:
    """``variant`` with its lead from ``base``'s own sensor filter."""
    sensors = ForceSensorParams(foot=base.params.foot) if base.sensors is None else base.sensors
    return replan_variants(sensors)[variant]


@dataclass(frozen=True)
class ReplanThreshold:
    """The largest impulse the re-planning loop takes without foot rotation."""

    variant: str
    push_duration_s: float
    largest_survived_N_s: float
    first_failing_N_s: float
    runs: int


def replan_threshold(
    variant: str,
    push_duration_s: float,
    *,
    base: SingleSupportConfig | None = None,
    peak_forces_N=(20.0, 35.0, 50.0, 65.0, 80.0),
    rel_tol: float = 0.02,
    settle_s: float = 2.0,
    fast=None,
) -> ReplanThreshold:
    """:data:`REPLAN_VARIANTS` ``variant``'s threshold for a half-sine push of
    ``push_duration_s``: the impulse study's grid (``peak_forces_N`` as ``2 F T / pi``) up
    to the first rotation, then bisection to ``rel_tol``; runs last start + duration +
    ``settle_s``."""
    if variant not in REPLAN_VARIANTS:
        fail("variant", f"one of {sorted(REPLAN_VARIANTS)}", variant)
    check_number("push_duration_s", push_duration_s, 1e-3, 10.0, unit="s")
    check_number("rel_tol", rel_tol, 0.0, 1.0, lo_open=True, hi_open=True)
    base = SingleSupportConfig(closed_loop=False) if base is None else base
    base = dataclasses.replace(
        base, closed_loop=False, push=dataclasses.replace(base.push, duration_s=push_duration_s)
    )
    fast = prepare_fast(base) if fast is None else fast
    replan = _variant(variant, base)
    run_s = base.push.start_time_s + push_duration_s + settle_s
    runs = 0

    def rotated(impulse):
        nonlocal runs
        runs += 1
        push = dataclasses.replace(base.push, impulse_N_s=float(impulse))
        return run_replanning(fast, push, run_s, replan).rotated

    lo, hi = 0.0, None
    for f in peak_forces_N:
        value = 2.0 / math.pi * f * push_duration_s
        if rotated(value):
            hi = value
            break
        lo = value
    if hi is None:
        return ReplanThreshold(variant, float(push_duration_s), lo, math.inf, runs)
    while (hi - lo) / hi > rel_tol:
        mid = 0.5 * (lo + hi)
        if rotated(mid):
            hi = mid
        else:
            lo = mid
    return ReplanThreshold(variant, float(push_duration_s), lo, hi, runs)


def replan_table(variants=tuple(REPLAN_VARIANTS), durations_s=PUSH_DURATIONS_S, **kw) -> tuple:
    """:func:`replan_threshold` for every variant and duration (one compiled set-up)."""
    base = kw.pop("base", None)
    base = SingleSupportConfig(closed_loop=False) if base is None else base
    fast = prepare_fast(dataclasses.replace(base, closed_loop=False))
    return tuple(
        replan_threshold(v, d, base=base, fast=fast, **kw) for v in variants for d in durations_s
    )


#: The variant the reproduction checks (the one that meets the re-planning loop's goal).
CHECK_VARIANT = "floor_lead"
#: The push durations the variants were compared and ``floor_lead`` chosen on [s] (the
#: impulse study's table): a check there is in-sample, not evidence for the choice.
SELECTION_DURATIONS_S = PUSH_DURATIONS_S
#: Quasi-static durations no variant was chosen on [s], which decide the re-planning claim:
#: 2 s, the geometric middle of the selection's 1 and 4 s, and 3 s, between 2 and 4 s, the
#: long end the claim's "quasi-static" is about.  Both were fixed before any check ran at 3 s
#: (the 2 s one had been run once, for the held-out figure of docs/single_support.md).
HELD_OUT_DURATIONS_S = (2.0, 3.0)


@dataclass(frozen=True)
class ReplanCheck:
    """One push under the re-planning loop at the inner loop alone's first failing impulse
    (the inner loop alone tips there by its own bisection): does the loop keep the foot
    flat where the inner loop alone does not?"""

    variant: str
    push_duration_s: float
    run_duration_s: float
    impulse_N_s: float  # the inner loop alone's first failing impulse
    inner_loop_largest_survived_N_s: float
    rotated: bool  # under the re-planning loop
    rotation_time_s: float  # nan when the foot stayed flat
    replans: int
    # The slope's lead the loop ran with: the lag of the run's own sensor filter [s].
    lead_s: float = math.nan
    # Whether the actuators did what the plan assumed: the largest planned voltage above the
    # plan's soft limit (12 V) over the re-plans [V], the fraction of the push window's
    # samples (and of the whole run's) with the trunk motor's amplifier on its rail, and the
    # run's peak |true ZMP| (of the half-foot; 1 tips).
    planned_overload_max_V: float = math.nan
    trunk_on_rail_fraction: float = math.nan
    trunk_on_rail_fraction_run: float = math.nan
    peak_true_zmp: float = math.nan
    # Where the check ran: the compiled cascade ("kernel"), whatever backend bisected.
    backend: str = "kernel"

    @property
    def survived(self) -> bool:
        return not self.rotated


def replan_check(
    open_loop_threshold,
    push_duration_s: float,
    run_duration_s: float,
    *,
    variant: str = CHECK_VARIANT,
    base: SingleSupportConfig | None = None,
    fast=None,
) -> ReplanCheck:
    """:data:`REPLAN_VARIANTS` ``variant`` on a half-sine push of ``push_duration_s`` at
    ``open_loop_threshold``'s first failing impulse (an ``ImpulseThreshold`` of the inner
    loop alone from the impulse study: finite), run for ``run_duration_s`` as that study's
    runs."""
    if variant not in REPLAN_VARIANTS:
        fail("variant", f"one of {sorted(REPLAN_VARIANTS)}", variant)
    impulse = float(open_loop_threshold.first_failing_N_s)
    if not math.isfinite(impulse):
        fail("open_loop_threshold.first_failing_N_s", "a finite impulse (the loop tipped)", impulse)
    check_number("push_duration_s", push_duration_s, 1e-3, 10.0, unit="s")
    check_number("run_duration_s", run_duration_s, 0.0, 100.0, lo_open=True, unit="s")
    base = SingleSupportConfig(closed_loop=False) if base is None else base
    base = dataclasses.replace(
        base, closed_loop=False, push=dataclasses.replace(base.push, duration_s=push_duration_s)
    )
    fast = prepare_fast(base) if fast is None else fast
    push = dataclasses.replace(base.push, impulse_N_s=impulse)
    replan = _variant(variant, base)
    run = run_replanning(fast, push, run_duration_s, replan)
    # A failed re-plan keeps the last plan and records nan: not an overload.
    overloads = [r.overload_V for r in run.records if math.isfinite(r.overload_V)]
    rail_V = base.params.motors[1].voltage_limit_V
    return ReplanCheck(
        variant,
        float(push_duration_s),
        float(run_duration_s),
        impulse,
        float(open_loop_threshold.largest_survived_N_s),
        run.rotated,
        run.rotation_time_s,
        len(run.records),
        float(replan.lag_s),
        float(max(overloads, default=0.0)),
        _trunk_on_rail_fraction(run.log, push, rail_V),
        _trunk_on_rail_fraction(run.log, None, rail_V),
        float(run.max_abs_true_zmp),
        "kernel",
    )


def _trunk_on_rail_fraction(log, push, rail_V: float) -> float:
    """The fraction of the log's samples within ``push`` (its start to its end; None: the
    whole log) where the trunk amplifier's voltage (log row 10) is at ``rail_V`` (to 1e-9 V)."""
    t = log[0]
    if push is None:
        window = np.ones(t.shape, bool)
    else:
        window = (t >= push.start_time_s) & (t <= push.start_time_s + push.duration_s)
    if not np.any(window):
        return 0.0
    return float(np.mean(np.abs(log[10, window]) >= rail_V - 1e-9))
