"""One HIL run against the in-process one: the E1 claim values of both, the round trip and the
missed deadlines (Caballero et al. 2004, sec. 8.1), as a typed result for the command line and
``hil.json``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biped_zmp.embedded.check import (
    ClaimValues,
    bit_check,
    claim_values,
    open_loop_log,
    scenario_case,
)
from biped_zmp.embedded.hil import run_hil
from biped_zmp.experiments.scenarios import scenario_to_config
from biped_zmp.util.validation import fail

__all__ = ["HilComparison", "compare_hil"]


@dataclass
class HilComparison:
    """The HIL run of one case beside the in-process run (the module through ctypes, which
    equals the kernel)."""

    case: str
    duration_s: float
    realtime: bool
    fault: str | None
    fault_sample: int | None
    frames: int
    round_trip: dict  # median_us, p99_us, max_us, frames
    missed_deadlines: int
    late_frames: int  # lock step: answers after the period, applied anyway
    caught_up_frames: int
    send_lag_us: dict | None  # real time: how late the plant sent its frames
    commands_equal: bool  # every command the in-process one, bit for bit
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
) -> HilComparison:
    """Run ``case`` (``SET:CASE`` of the shipped scenarios) in process and over UDP."""
    if ":" not in case:
        fail("case", "SET:CASE, e.g. e1_load_steps:m1_front", case)
    set_name, case_name = case.split(":", 1)
    scenario = scenario_case(set_name, case_name, duration_s)
    config = scenario_to_config(scenario)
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
