"""Metrics of one run and one case of the paper's experiments (Caballero et al. 2004, secs.
8-10): the typed :class:`biped_zmp.experiments.results.LoopMetrics` of a logged run, from the
pure functions of :mod:`biped_zmp.experiments.metrics`."""

from __future__ import annotations

import math

import numpy as np

from biped_zmp.controllers.inner_loop import SlidingModeGains
from biped_zmp.experiments import metrics as M
from biped_zmp.experiments import results as R
from biped_zmp.experiments.describe import describe_case
from biped_zmp.experiments.scenarios import Scenario, scenario_events
from biped_zmp.model.calibrations import DEFAULT_CALIBRATION, calibrated_prototype

__all__ = ["SETTLING_AVERAGE_S", "STEP_KINDS", "run_metrics", "case_metrics", "limits_hit"]


# ------------------------------------------------------------------------------------------
# Metrics of one case.
# ------------------------------------------------------------------------------------------


def _zmp(log):
    return np.asarray(log["zmp"])[0]


def _event_windows(case: Scenario):
    events = scenario_events(case)
    out = []
    for i, ev in enumerate(events):
        end = events[i + 1]["time_s"] - 1e-6 if i + 1 < len(events) else case.duration_s
        out.append((ev, ev["time_s"], end))
    return out


#: Width of the centred moving average the settling times are taken on [s]: it averages the
#: relay inner loop's chatter and the ZMP wander it drives (about 1e-4, below 2 Hz), which
#: roundoff rearranges from run to run, and stays well inside the outer loop's 1 rad/s
#: crossover (docs/experiments.md, "One rule per metric": measured on a roundoff ensemble).
SETTLING_AVERAGE_S = 0.5

#: Kinds of event that end in a steady state (a settling time is taken); the others are
#: periodic disturbances, judged by mean, amplitude and margin.
STEP_KINDS = ("load_placed", "load_removed", "platform_step", "platform_profile")


def _is_periodic(kind: str) -> bool:
    return any(k not in STEP_KINDS for k in kind.split("+"))


def _placement_end_s(case: Scenario, ev: dict) -> float | None:
    """When the last mass of a placement event is fully down (None: not a placement)."""
    if "load_placed" not in ev["kind"]:
        return None
    ends = [
        ld.place_time_s + ld.placement_s
        for ld in case.disturbances.foot_loads
        if abs(ld.place_time_s - ev["time_s"]) < 1e-9 and ld.placement_shape != "step"
    ]
    return max(ends) if ends else None


def run_metrics(case: Scenario, log, zref: float, meta: dict, open_log=None) -> R.LoopMetrics:
    ms = case.metrics
    t = np.asarray(log.t)
    z = _zmp(log)
    windows = _event_windows(case)
    t_first = windows[0][1] if windows else 0.0
    a0 = ms.analysis_start_s if ms.analysis_start_s is not None else t_first
    a1 = ms.analysis_end_s if ms.analysis_end_s is not None else case.duration_s
    mean, amp = M.mean_and_amplitude(t, z, a0, a1)
    true_z = np.asarray(log["true_zmp"])[0]
    events = []
    for ev, te, tend in windows:
        pre = M.pre_event_level(t, z, te, ms.pre_event_s)
        open_step = None
        if open_log is not None:
            to, zo = np.asarray(open_log.t), _zmp(open_log)
            pre_o = M.pre_event_level(to, zo, te, ms.pre_event_s)
            end_o = float(np.mean(zo[M.window_mask(to, tend - ms.pre_event_s, tend)]))
            open_step = end_o - pre_o
        m = M.window_mask(t, te, tend)
        k_peak = int(np.argmax(np.abs(z[m] - pre)))
        periodic = _is_periodic(ev["kind"])
        band = settling = from_down = down = None
        if not periodic:
            band = ms.settling_band_min
            if open_step is not None:
                band = max(band, ms.settling_band_fraction * abs(open_step))
            settling = M.settling_time(t, z, zref, band, te, tend, SETTLING_AVERAGE_S)
            down = _placement_end_s(case, ev)
            if down is not None and down < tend:
                from_down = M.settling_time(t, z, zref, band, down, tend, SETTLING_AVERAGE_S)
        events.append(
            R.EventMetrics(
                time_s=te,
                kind=ev["kind"],
                label=ev["label"],
                window_s=(te, tend),
                periodic=periodic,
                band=band,
                settling_average_s=0.0 if periodic else SETTLING_AVERAGE_S,
                open_loop_step=open_step,
                pre_event_level=pre,
                settling_time_s=settling,
                settled_from_s=down,
                settling_from_down_s=from_down,
                peak_excursion=M.peak_excursion(t, z, te, tend, ms.pre_event_s),
                peak_time_s=float(t[m][k_peak]),
                final_deviation=float(z[m][-1] - zref),
            )
        )
    sliding_start = ms.sliding_start_for(case.duration_s)
    te_stats = M.tracking_error_stats(log, sliding_start)
    s_a = SlidingModeGains().s_a
    sl = M.sliding_band_exits(t, np.asarray(log["sliding_variables"]), s_a, sliding_start)
    volts = np.asarray(log["motor_voltage_V"])
    vmax = float(_voltage_limit_V(meta))
    rails = [M.fraction_at_rail(t, volts[i], vmax, t_start=sliding_start) for i in (0, 1)]
    tr = np.asarray(log["trunk_motor_reference"])
    op = meta.get("outer_loop_params") or {}
    lo = op.get("trunk_min_motor_rad", -math.inf)
    hi = op.get("trunk_max_motor_rad", math.inf)
    vlim = op.get("speed_limit_motor_rad_per_s")
    sw = [
        R.SwitchEvent(time_s=e["time_s"], index=e["index"], from_=e["from"], to=e["to"])
        for e in M.switching_events(t, np.asarray(log["active_regulator"])[0])
    ]
    idx = [e.index for e in sw]
    speed_jumps = []
    for k, j in zip(idx, M.set_point_jumps(t, tr[1], idx, ms.jump_window_s)):
        # A switch whose speed set point rides the limit: the limit shapes the increments.
        near = np.abs(tr[1][max(k - 1, 0) : k + 2])
        speed_jumps.append(
            R.SetPointJump(
                **j, at_speed_limit=bool(vlim is not None and np.any(near >= 0.99 * vlim))
            )
        )
    t_out = M.time_outside_support(t, z, 1.0)
    return R.LoopMetrics(
        zmp_reference=zref,
        analysis_window_s=(a0, a1),
        margin=M.stability_margin(t, z, zref, a0, a1),
        rms=M.rms(t, z, zref, a0, a1),
        mean_deviation=mean - zref,
        amplitude=amp,
        margin_true_zmp=M.stability_margin(t, true_z, zref, a0, a1),
        time_outside_support_s=t_out,
        time_contact_lost_s=float(
            np.sum(np.diff(t, append=t[-1])[np.asarray(log["contact_valid"])[0] < 0.5])
        ),
        events=tuple(events),
        tracking={k: R.TrackingStats(**v) for k, v in te_stats.items()},
        sliding=R.SlidingMetrics(
            s_a=tuple(s_a),
            ankle=R.SlidingStats(**sl[0], fraction_at_voltage_limit=rails[0]),
            trunk=R.SlidingStats(**sl[1], fraction_at_voltage_limit=rails[1]),
        ),
        trunk_set_point=R.TrunkSetPoint(
            min_motor_rad=float(tr[0].min()),
            max_motor_rad=float(tr[0].max()),
            limits_motor_rad=(lo, hi),
            time_at_limit_s=M.time_at_limits(t, tr[0], lo, hi, 1.0),
            max_abs_speed_motor_rad_per_s=float(np.max(np.abs(tr[1]))),
        ),
        limits=limits_hit(log, op, vmax, a0, a1),
        switching=tuple(sw),
        set_point_jumps=R.SetPointJumps(
            position=tuple(
                R.SetPointJump(**j) for j in M.set_point_jumps(t, tr[0], idx, ms.jump_window_s)
            ),
            speed=tuple(speed_jumps),
        ),
    )


def limits_hit(log, outer_params: dict, voltage_limit_V: float, t_start=None, t_end=None):
    """:class:`~biped_zmp.experiments.results.LimitsHit` of a logged run over the window: the
    fraction of time the trunk set point sits at its travel limit (within 1 motor rad) or its
    speed limit (>= 99 %), each amplifier at its voltage rail, and whether the true ZMP reached
    a foot edge (tipping)."""
    t = np.asarray(log.t)
    tr = np.asarray(log["trunk_motor_reference"])
    volts = np.asarray(log["motor_voltage_V"])
    op = outer_params or {}
    lo = op.get("trunk_min_motor_rad", -math.inf)
    hi = op.get("trunk_max_motor_rad", math.inf)
    vlim = op.get("speed_limit_motor_rad_per_s")
    true_z = np.asarray(log["true_zmp"])[0]
    return R.LimitsHit(
        travel_fraction=M.fraction_at_limits(t, tr[0], lo, hi, 1.0, t_start, t_end),
        speed_fraction=(
            M.fraction_at_rail(t, tr[1], vlim, 0.99, t_start, t_end) if vlim is not None else 0.0
        ),
        speed_limit_motor_rad_per_s=vlim,
        ankle_voltage_fraction=M.fraction_at_rail(
            t, volts[0], voltage_limit_V, 0.999, t_start, t_end
        ),
        trunk_voltage_fraction=M.fraction_at_rail(
            t, volts[1], voltage_limit_V, 0.999, t_start, t_end
        ),
        voltage_limit_V=voltage_limit_V,
        tipped=bool(np.max(np.abs(true_z)) >= 1.0),
        time_outside_support_s=M.time_outside_support(t, np.asarray(log["zmp"])[0], 1.0),
    )


def _voltage_limit_V(meta: dict) -> float:
    """The amplifier's voltage limit of a run [V] (its calibration's ankle motor)."""
    params = calibrated_prototype(meta.get("calibration", DEFAULT_CALIBRATION))
    return params.ankle_motor.voltage_limit_V


def case_metrics(case: Scenario, runs: dict) -> R.CaseMetrics:
    """Metrics of each run of one case (``runs``: loop -> RunRecord)."""
    out = R.CaseMetrics(description=case.description, applied=describe_case(case))
    open_rec = runs.get("open")
    for loop, rec in runs.items():
        zref = rec.metadata.get("zmp_reference", case.zmp_reference)
        lm = run_metrics(
            case, rec.log, float(zref), rec.metadata, None if open_rec is None else open_rec.log
        )
        lm.wall_s = rec.wall_s
        lm.cached = rec.cached
        out.loops[loop] = lm
    return out
