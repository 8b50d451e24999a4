"""One HIL run against the in-process one: the E1 claim values of both, the round trip and the
missed deadlines (Caballero et al. 2004, sec. 8.1), as a typed result for the command line and
``hil.json``."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from biped_zmp.embedded.check import (
    ClaimValues,
    bit_check,
    claim_values,
    open_loop_log,
    scenario_case,
)
from biped_zmp.embedded.drake_plant import run_drake_hil
from biped_zmp.embedded.hil import run_hil
from biped_zmp.experiments.scenarios import scenario_to_config
from biped_zmp.simulation.cascade import build_cascade_diagram
from biped_zmp.util.validation import check_choice, fail

__all__ = ["PLANT_SIDES", "HilComparison", "compare_hil"]

#: Where the plant runs: the compiled kernel's plant, or the Drake diagram (lock step).
PLANT_SIDES = ("kernel", "drake")


@dataclass
class HilComparison:
    """The HIL run of one case beside the in-process run (the module through ctypes, which
    equals the kernel)."""

    case: str
    duration_s: float
    plant: str  # "kernel" or "drake" (PLANT_SIDES)
    realtime: bool
    fault: str | None
    fault_sample: int | None
    frames: int
    round_trip: dict  # median_us, p99_us, max_us, frames
    missed_deadlines: int
    late_frames: int  # lock step: answers after the period, applied anyway
    caught_up_frames: int
    send_lag_us: dict | None  # real time: how late the plant sent its frames
    commands_equal: bool  # every command the in-process one, bit for bit (kernel plant)
    max_true_zmp_deviation: float
    in_process: ClaimValues
    hil: ClaimValues
    relative: dict  # claim value -> |hil - in process| / |in process|


def compare_hil(
    case: str = "e1_load_steps:m1_front",
    duration_s: float = 20.0,
    *,
    realtime: bool = False,
    fault: str | None = None,
    fault_time_s: float = 2.0,
    plant: str = "kernel",
) -> HilComparison:
    """Run ``case`` (``SET:CASE`` of the shipped scenarios) in process and over UDP.

    ``plant="drake"``: the Drake diagram's plant through the UDP controller (lock step, no
    fault) against the cascade diagram's own run."""
    check_choice("plant", plant, PLANT_SIDES)
    if ":" not in case:
        fail("case", "SET:CASE, e.g. e1_load_steps:m1_front", case)
    set_name, case_name = case.split(":", 1)
    scenario = scenario_case(set_name, case_name, duration_s)
    config = scenario_to_config(scenario)
    if plant == "drake":
        return _compare_drake(case, scenario, config, duration_s, realtime, fault)
    ref = bit_check(config, duration_s)
    h = run_hil(config, duration_s, realtime=realtime, fault=fault, fault_time_s=fault_time_s)
    ol = open_loop_log(scenario)
    mine, theirs = claim_values(scenario, ref.run.log, ol), claim_values(scenario, h.run.log, ol)
    lag = None
    if h.send_lag_us.size:
        p50, p99, top = np.percentile(h.send_lag_us, [50, 99, 100])
        lag = {"median_us": float(p50), "p99_us": float(p99), "max_us": float(top)}
    dz = np.abs(h.run.log["true_zmp"][0] - ref.run.log["true_zmp"][0])
    return HilComparison(
        case=case,
        duration_s=float(duration_s),
        plant="kernel",
        realtime=bool(realtime),
        fault=fault,
        fault_sample=h.fault_sample,
        frames=int(h.run.commands.shape[1]),
        round_trip=h.round_trip_summary(),
        missed_deadlines=h.missed_deadlines,
        late_frames=h.late_frames,
        caught_up_frames=h.caught_up_frames,
        send_lag_us=lag,
        commands_equal=bool(np.array_equal(h.run.commands, ref.run.commands)),
        max_true_zmp_deviation=float(dz.max()),
        in_process=mine,
        hil=theirs,
        relative=mine.relative_differences(theirs),
    )


def _compare_drake(case, scenario, config, duration_s, realtime, fault) -> HilComparison:
    if realtime or fault:
        fail("plant", "'kernel' for --realtime or --fault (the Drake plant runs in lock step)",
             "drake")  # fmt: skip
    config = dataclasses.replace(config, log_period_s=config.inner_loop.sample_period_s)
    ref = build_cascade_diagram(config).simulate(duration_s)
    h = run_drake_hil(config, duration_s)
    ol = open_loop_log(scenario)
    mine, theirs = claim_values(scenario, ref, ol), claim_values(scenario, h.log, ol)
    r = h.round_trip_us
    equal = all(
        np.array_equal(np.asarray(ref[n]), np.asarray(h.log[n]))
        for n in ("zmp", "motor_voltage_V", "trunk_motor_reference")
    )
    dz = np.abs(np.asarray(h.log["true_zmp"])[0] - np.asarray(ref["true_zmp"])[0])
    return HilComparison(
        case=case,
        duration_s=float(duration_s),
        plant="drake",
        realtime=False,
        fault=None,
        fault_sample=None,
        frames=int(h.commands.shape[1]),
        round_trip={
            "median_us": float(np.median(r)),
            "p99_us": float(np.percentile(r, 99)),
            "max_us": float(np.max(r)),
            "frames": int(r.size),
        },
        missed_deadlines=0,
        late_frames=int(np.count_nonzero(r > 1e6 * config.inner_loop.sample_period_s)),
        caught_up_frames=0,
        send_lag_us=None,
        commands_equal=bool(equal),
        max_true_zmp_deviation=float(dz.max()),
        in_process=mine,
        hil=theirs,
        relative=mine.relative_differences(theirs),
    )
