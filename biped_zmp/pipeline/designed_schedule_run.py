"""An E6-like run on regulators designed by the measured-design chain at three trunk operating
points (Caballero et al. 2004, secs. 7.1-7.2 and 10, with three regions): the families are the
prototype linearized at 0, 125 and 250 motor rad from the SMART centre, three "amplitudes"
+-3 % apart, designed, written as ``schedule.yaml`` and read back as the outer loop."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import control as ct
import numpy as np

from biped_zmp.controllers.schedule import load_regulator_schedule
from biped_zmp.design.frd import make_frd
from biped_zmp.design.measured_config import DesignConfig
from biped_zmp.experiments.bumpless import THREE_REGION_OFFSETS_MOTOR_RAD
from biped_zmp.experiments.scenarios import static_zmp
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.model.params import PrototypeParams
from biped_zmp.pipeline.measured_design import design_operating_points
from biped_zmp.pipeline.measured_outputs import write_design_outputs
from biped_zmp.simulation.cascade import CascadeConfig, default_outer_loop_params
from biped_zmp.sysid.linearize import OperatingPoint, linearize_prototype

__all__ = ["DesignedScheduleRun", "designed_three_region_run"]

#: The families' frequency grid [rad/s] and the ankle amplitude of the linearization.
FREQUENCIES_RAD_S = tuple(np.logspace(-1, math.log10(30.0), 20))
ANKLE_AMPLITUDE_MOTOR_RAD = 50.0


@dataclasses.dataclass(frozen=True)
class DesignedScheduleRun:
    """The designs, the schedule read back, and the run's configuration."""

    designs: dict
    schedule: object  # RegulatorSchedule
    config: CascadeConfig
    duration_s: float


def designed_three_region_run(
    out_dir, params: PrototypeParams | None = None, *, log_period_s: float | None = None
) -> DesignedScheduleRun:
    """Design one regulator per operating point, write ``out_dir/design/schedule.yaml``, and
    return the E6-like run on it: the trunk starts 250 motor rad out, 1 kg at the heel (-0.08
    m) from 1 s to 5 s, 9 s.  ``log_period_s``: the run's log period (default the cascade's).
    A cover reaching 100 % above the data keeps the crossover inside the measured band
    (``docs/measured_design.md``); the default gives no stabilising controller on these data."""
    p = PrototypeParams() if params is None else params
    centre = p.trunk_smart.motor_angle_centre_rad
    omega = np.asarray(FREQUENCIES_RAD_S)
    families = {}
    for offset in THREE_REGION_OFFSETS_MOTOR_RAD:
        g = linearize_prototype(
            OperatingPoint(ANKLE_AMPLITUDE_MOTOR_RAD, centre + offset), params=p
        ).trunk_to_zmp
        r = np.asarray(ct.frequency_response(g, omega).complex).reshape(-1)
        families[centre + offset] = {
            a: make_frd(r * (1 + 0.03 * (a / 50 - 1)), omega) for a in (20.0, 50.0, 100.0)
        }
    designs = design_operating_points(families, DesignConfig(uncertainty_above_data=1.0))
    out = Path(out_dir) / "design"
    write_design_outputs(designs, out, figures=False)
    schedule = load_regulator_schedule(out / "schedule.yaml", default_outer_loop_params(p))
    start = centre + THREE_REGION_OFFSETS_MOTOR_RAD[-1]
    extra = {} if log_period_s is None else {"log_period_s": float(log_period_s)}
    config = CascadeConfig(
        prototype=p,
        outer_loop=schedule.params,
        regulators=tuple(schedule.regulators),
        zmp_reference=float(static_zmp(p, p.ankle_smart.motor_angle_centre_rad, start)),
        foot_loads=[FootLoad(1.0, -0.08, 1.0, 5.0)],
        initial_trunk_motor_rad=start,
        **extra,
    )
    return DesignedScheduleRun(designs, schedule, config, 9.0)
