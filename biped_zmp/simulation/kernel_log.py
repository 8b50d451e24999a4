"""The compiled loop's log: its columns by signal, the typed :class:`KernelLog`, and the
outcome codes the loop returns turned into a :class:`RunOutcome`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_zmp.simulation.monitors import RunOutcome

__all__ = [
    "COMPLETED",
    "TIPPED",
    "NUMERICAL",
    "KERNEL_SIGNALS",
    "LOG_COLUMNS",
    "KernelLog",
    "run_outcome",
]

# Outcome codes.
COMPLETED, TIPPED, NUMERICAL = 0, 1, 2
_CAUSES = ("", "toe_edge", "heel_edge", "lift_off", "non_finite")
_SIGNALS = (
    "",
    "biped_plant.state",
    "biped_plant.load_cell_forces",
    "force_sensor_zmp_estimator.zmp",
    "sliding_mode_controller.motor_voltage_V",
    "sliding_mode_controller.sliding_variables",
    "zmp_hinf_controller.trunk_motor_reference",
    "force_sensor_zmp_estimator.state",
    "load_cell_fault_injector.faulty_load_cell_forces",
)


#: Log rows of the compiled loop by signal name (Drake's CascadeLog names).
KERNEL_SIGNALS = {
    "zmp": slice(1, 2),
    "true_zmp": slice(2, 3),
    "state": slice(3, 11),
    "motor_voltage_V": slice(11, 13),
    "sliding_variables": slice(13, 15),
    "trunk_motor_reference": slice(15, 18),
    "active_regulator": slice(18, 19),
    "contact_valid": slice(19, 20),
    "load_cell_forces": slice(20, 22),
    "platform_motion": slice(22, 25),
    "foot_loads": slice(25, 29),
    "ankle_reference": slice(29, 32),
}
LOG_COLUMNS = 32


@dataclass
class KernelLog:
    """Logged signals of one kernel run: ``signals[name]`` has shape (components, samples)
    on the time grid ``t``, as :class:`~biped_zmp.simulation.cascade.CascadeLog`."""

    t: np.ndarray
    signals: dict
    outcome: RunOutcome = field(default_factory=RunOutcome)

    def __getitem__(self, name):
        return self.signals[name]

    @property
    def zmp(self) -> np.ndarray:
        """The measured (filtered) normalised ZMP."""
        return self.signals["zmp"][0]

    @property
    def true_zmp(self) -> np.ndarray:
        """The plant's true normalised ZMP."""
        return self.signals["true_zmp"][0]

    @property
    def motor_state(self) -> np.ndarray:
        """gamma1, gamma2, gamma1_dot, gamma2_dot [motor rad, motor rad/s]."""
        return self.signals["state"][[0, 1, 4, 5]]

    @property
    def trunk_reference(self) -> np.ndarray:
        """The outer loop's trunk set point (position, speed, acceleration)."""
        return self.signals["trunk_motor_reference"]


def run_outcome(status, t, cause, signal) -> RunOutcome:
    """The RunOutcome of the loop's (status, stop time [s], cause code, signal code), worded
    as the Drake diagram's monitors word it."""
    cause_name = _CAUSES[cause]
    if status == COMPLETED:
        return RunOutcome("completed", t)
    if status == TIPPED:
        return RunOutcome(
            "tipped",
            t,
            f"tipped: {cause_name}: the true ZMP or the normal "
            f"load left the support at t = {t:.6f} s",
            cause_name,
            "tipping_monitor",
        )
    label = _SIGNALS[signal]
    return RunOutcome(
        "numerical_failure",
        t,
        f"numerical failure: non-finite value in "
        f"{label}, produced by {label.split('.')[0]}, at t = {t:.6f} s",
        "non_finite",
        label.split(".")[0],
        label,
    )
