"""The generated controller against the compiled kernel: the same closed loop, the C module
in the kernel's place (Caballero et al. 2004, secs. 8-10: the E1 load steps and the E6
switching runs).

:func:`bit_check` runs the kernel and the plant side closed through the compiled module and
gives the largest deviation of every controller output; :func:`claim_values` reads the E1
claim's numbers (settling time, peak against the open loop, time inside the sliding band) from
a log with the experiments' own metrics.
"""

from __future__ import annotations

import dataclasses
import tempfile
from dataclasses import dataclass, field

import numpy as np

from biped_zmp.embedded.build import CController, compile_module
from biped_zmp.embedded.codegen import generate_module
from biped_zmp.embedded.numbers import controller_numbers
from biped_zmp.embedded.plant_side import InLoopRun, PlantSide, run_in_loop
from biped_zmp.experiments.runs import RunRecord, case_metrics
from biped_zmp.experiments.scenarios import Scenario, load_scenario, scenario_to_config
from biped_zmp.simulation.cascade import default_outer_loop_params
from biped_zmp.simulation.kernel import simulate_kernel
from biped_zmp.util.validation import fail

__all__ = [
    "CONTROLLER_OUTPUTS",
    "BitCheck",
    "ClaimValues",
    "scenario_case",
    "in_process_controller",
    "module_stepper",
    "bit_check",
    "claim_values",
    "open_loop_log",
]

#: The kernel's logged controller outputs compared (signal names of its log).
CONTROLLER_OUTPUTS = (
    "zmp",
    "contact_valid",
    "motor_voltage_V",
    "sliding_variables",
    "trunk_motor_reference",
    "active_regulator",
)


def scenario_case(set_name: str, case_name: str, duration_s: float | None = None) -> Scenario:
    """One shipped case (``duration_s`` replaces its duration), logged at every sample."""
    sset = load_scenario(set_name)
    cases = [c for c in sset.cases if c.name == case_name]
    if not cases:
        fail("case_name", f"one of {[c.name for c in sset.cases]}", case_name)
    case = cases[0]
    changes = {"log_period_s": 0.0009}
    if duration_s is not None:
        changes["duration_s"] = float(duration_s)
    return dataclasses.replace(case, **changes)


def in_process_controller(config, *, float32: bool = False, sensor_filter: str = "hardware",
                          build_dir=None):  # fmt: skip
    """The module of ``config``'s controller compiled and loaded: ``(CController, module)``."""
    module = generate_module(
        controller_numbers(config, "bit check"), float32=float32, sensor_filter=sensor_filter
    )
    build = tempfile.mkdtemp(prefix="bzc_") if build_dir is None else build_dir
    return CController(compile_module(module, build), module), module


def module_stepper(c: CController):
    """``controller(k, frame) -> command`` of :func:`~biped_zmp.embedded.plant_side.
    run_in_loop` through the loaded module."""

    def step(k, f):
        c.step(f[1:3], f[3:5], f[5:7], f[7:10], f[10])
        return c.output_vector()

    return step


@dataclass
class BitCheck:
    """The largest |C - kernel| of each controller output over the run, and both logs."""

    float32: bool
    duration_s: float
    max_abs: dict  # signal -> largest absolute deviation
    max_rel: dict  # signal -> largest deviation / max(1, |kernel value|)
    switches: int  # region switches in the kernel's run
    kernel_log: object = field(repr=False, default=None)
    run: InLoopRun = field(repr=False, default=None)

    @property
    def largest(self) -> float:
        """The largest relative deviation of any output."""
        return max(self.max_rel.values())


def bit_check(config, duration_s: float, *, float32: bool = False) -> BitCheck:
    """Run ``config`` on the kernel and on the plant side through the compiled module."""
    config = dataclasses.replace(config, log_period_s=config.inner_loop.sample_period_s)
    ctl, _ = in_process_controller(config, float32=float32)
    plant = PlantSide(config)
    ctl.reset(plant.initial_trunk_motor_rad, plant.initial_cells_N)
    run = run_in_loop(config, duration_s, module_stepper(ctl), plant=plant)
    ref = simulate_kernel(config, duration_s)
    max_abs, max_rel = {}, {}
    for name in CONTROLLER_OUTPUTS:
        a, b = np.asarray(ref[name]), np.asarray(run.log[name])
        if a.shape != b.shape:
            fail(f"log[{name!r}]", f"the kernel's shape {a.shape}", b.shape)
        d = np.abs(a - b)
        max_abs[name] = float(np.max(d))
        max_rel[name] = float(np.max(d / np.maximum(1.0, np.abs(a))))
    switches = int(np.count_nonzero(np.diff(np.asarray(ref["active_regulator"])[0])))
    return BitCheck(bool(float32), float(duration_s), max_abs, max_rel, switches, ref, run)


@dataclass
class ClaimValues:
    """The E1 claim's numbers of one closed-loop log (Caballero et al. 2004, sec. 8.1):
    per event the settling time [s] and the peak excursion against the open loop's; per
    joint the fraction of samples inside the sliding band."""

    settling_time_s: list
    peak_excursion: list
    open_loop_peak_excursion: list
    inside_band_fraction: dict
    rms: float

    def relative_differences(self, other: ClaimValues) -> dict:
        """|other - self| / |self| of every number (a settling time that one of them lacks
        counts as infinite)."""
        out = {}
        pairs = [
            ("settling_time_s", self.settling_time_s, other.settling_time_s),
            ("peak_excursion", self.peak_excursion, other.peak_excursion),
        ]
        for name, mine, theirs in pairs:
            for i, (a, b) in enumerate(zip(mine, theirs)):
                if a is None or b is None:
                    out[f"{name}[{i}]"] = 0.0 if a is b else float("inf")
                else:
                    out[f"{name}[{i}]"] = abs(b - a) / abs(a)
        for joint, a in self.inside_band_fraction.items():
            out[f"inside_band_fraction[{joint}]"] = abs(other.inside_band_fraction[joint] - a) / a
        out["rms"] = abs(other.rms - self.rms) / self.rms
        return out


def claim_values(case: Scenario, closed_log, open_log) -> ClaimValues:
    """:class:`ClaimValues` of ``closed_log`` with the experiments' metrics (the open loop's
    events for the bands and the peaks)."""
    config = scenario_to_config(case)
    params = dataclasses.asdict(config.outer_loop or default_outer_loop_params(config.prototype))
    meta = {"zmp_reference": config.zmp_reference, "outer_loop_params": params}
    runs = {
        "closed": RunRecord(case.name, "closed", closed_log, meta, 0.0),
        "open": RunRecord(case.name, "open", open_log, meta, 0.0),
    }
    m = case_metrics(case, runs)
    closed, opened = m.closed, m.open
    return ClaimValues(
        settling_time_s=[e.settling_time_s for e in closed.events],
        peak_excursion=[e.peak_excursion for e in closed.events],
        open_loop_peak_excursion=[e.peak_excursion for e in opened.events],
        inside_band_fraction={
            j: 1.0 - s.fraction_outside for j, s in closed.sliding.joints().items()
        },
        rms=float(closed.rms),
    )


def open_loop_log(case: Scenario):
    """The kernel's open-loop counterpart of ``case`` (the bands and peaks of the claim)."""
    return simulate_kernel(scenario_to_config(case, closed_loop=False), case.duration_s)
