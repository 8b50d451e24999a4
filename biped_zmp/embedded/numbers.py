"""The numbers a generated controller is made of, taken from a cascade configuration exactly
as the compiled kernel takes them (Caballero et al. 2004, secs. 6-10).

:func:`controller_numbers` gathers the sliding-mode constants (eqs. 4-8, the printed gains,
the amplifier's voltage limit), the estimated model, the sensor chain, and the outer loop's
law constants and per-step matrices (eq. 17 at 0.9 ms, feedforward, regions);
:func:`export_config` builds the configuration of a named controller or a schedule file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import control as ct
import numpy as np
from scipy.linalg import expm

from biped_zmp.controllers.inner_loop import (
    EstimatedModelConstants,
    SlidingModeConstants,
    estimated_model_constants,
    sliding_mode_constants,
)
from biped_zmp.controllers.schedule import load_regulator_schedule
from biped_zmp.controllers.zmp_controller import ZmpHinfController
from biped_zmp.design.chain import design_reduced_regulator, end_regulator, paper_regulator
from biped_zmp.model.core import SensorConstants
from biped_zmp.model.prototype import resting_point
from biped_zmp.model.sensors import ForceSensorParams, sensor_constants
from biped_zmp.paper.estimated_model import EstimatedMotorModel
from biped_zmp.simulation.cascade import (
    CascadeConfig,
    default_outer_loop_params,
    outer_loop_controller,
)
from biped_zmp.util.validation import fail

__all__ = ["NAMED_CONTROLLERS", "ControllerNumbers", "controller_numbers", "export_config"]

#: ``--controller`` names: the printed eq. 16 / eq. 15, our BST-reduced design, and each with
#: an end-region regulator (sec. 10) at :data:`END_OFFSET_MOTOR_RAD`.
NAMED_CONTROLLERS = ("eq16", "eq15", "ours", "eq16+end", "ours+end")
#: Where the end regulator is designed [motor rad from the trunk centre] (the E6 scenario's).
END_OFFSET_MOTOR_RAD = 250.0


@dataclass(frozen=True)
class ControllerNumbers:
    """Everything the generated step function computes with (all floats as the kernel has
    them)."""

    description: str
    G: SlidingModeConstants
    E: EstimatedModelConstants
    S: SensorConstants
    law: str  # "outer_loop_law", any number of regions
    O: tuple  # the law's constants (OuterLoopConstants)
    regulators: int  # number of regulators
    orders: tuple  # states per regulator
    sample_period_s: float
    error_sign: float
    k_ff: float
    closed_loop: bool
    backward_difference: bool
    initial_trunk_motor_rad: float
    trunk_centre_motor_rad: float
    region_thresholds_motor_rad: tuple  # reset: the region by position (empty: unscheduled)
    hold_gain: float  # the held ZMP's discrete tracking gain 1 - exp(-T / tau)
    filter_Ad: np.ndarray  # the cell filter at T, zero-order hold (software filter)
    filter_Bd: np.ndarray
    filter_steady: np.ndarray  # filter state per newton at rest
    params: object  # the outer loop's ZmpControllerParams
    inner_gains: object  # the SlidingModeGains

    @property
    def states(self) -> int:
        """Entries of the law's state: every regulator's states, then the previous error and its flag."""
        return int(self.O.n)


def export_config(controller="eq16", *, end_offset_motor_rad: float = END_OFFSET_MOTOR_RAD):
    """A :class:`CascadeConfig` (default prototype, closed loop) running ``controller``: a
    name of :data:`NAMED_CONTROLLERS`, the path of a ``schedule.yaml``, or a python-control
    SISO controller (error -> trunk position set point, as eq. 16)."""
    config = CascadeConfig()
    if isinstance(controller, (ct.TransferFunction, ct.StateSpace)):
        return CascadeConfig(regulator_centre=controller)
    if isinstance(controller, (str, Path)) and str(controller).endswith((".yaml", ".yml")):
        schedule = load_regulator_schedule(
            controller, base_params=default_outer_loop_params(config.prototype)
        )
        return CascadeConfig(outer_loop=schedule.params, regulators=list(schedule.regulators))
    if controller not in NAMED_CONTROLLERS:
        fail(
            "controller",
            f"one of {', '.join(NAMED_CONTROLLERS)}, a schedule.yaml or a controller file",
            controller,
        )
    base = controller.split("+")[0]
    if base in ("eq16", "eq15"):
        centre = paper_regulator(base)
    else:
        centre = design_reduced_regulator(6).reduced_unscaled
    end = None
    if controller.endswith("+end"):
        end = end_regulator("ours" if base == "ours" else "eq16", end_offset_motor_rad).regulator
    return CascadeConfig(regulator_centre=centre, regulator_end=end)


def _filter_discretisation(sensors: ForceSensorParams, T: float):
    """(Ad, Bd, steady) of one cell's filter (the scaled companion form) at ``T``, exact for
    a force held over the sample (zero-order hold, scipy's matrix exponential)."""
    A, B, _ = sensors.filter_state_space()
    n = A.shape[0]
    big = np.zeros((n + 1, n + 1))
    big[:n, :n] = A * T
    big[:n, n] = B * T
    e = expm(big)
    return e[:n, :n], e[:n, n], np.linalg.solve(A, -B)


def controller_numbers(config: CascadeConfig, description: str = "") -> ControllerNumbers:
    """The numbers of ``config``'s controller, as :func:`biped_zmp.simulation.kernel.
    kernel_inputs` builds them (the same calls), for an N-region schedule too."""
    if not isinstance(config, CascadeConfig):
        fail("config", "a CascadeConfig", type(config).__name__)
    rest = resting_point(
        config.prototype, config.initial_ankle_motor_rad, config.initial_trunk_motor_rad
    )
    g0 = float(rest.trunk_motor_rad)
    outer: ZmpHinfController = outer_loop_controller(config, g0)
    p = outer.params
    if abs(p.sample_period_s - config.inner_loop.sample_period_s) > 1e-15:
        fail(
            "ZmpControllerParams.sample_period_s",
            f"the inner loop's {config.inner_loop.sample_period_s} s",
            p.sample_period_s,
        )
    sensors = (
        ForceSensorParams(foot=config.prototype.foot) if config.sensors is None else config.sensors
    )
    O = outer.law_constants()
    orders = tuple(r.order for r in outer.regulators)
    T = float(p.sample_period_s)
    Ad, Bd, steady = _filter_discretisation(sensors, T)
    scheduled = outer.region_count > 1
    return ControllerNumbers(
        description=description,
        G=sliding_mode_constants(config.inner_loop),
        E=estimated_model_constants(EstimatedMotorModel()),
        S=sensor_constants(sensors),
        law="outer_loop_law",
        O=O,
        regulators=int(O.k),
        orders=orders,
        sample_period_s=T,
        error_sign=float(p.error_sign),
        k_ff=float(p.k_ff),
        closed_loop=bool(p.zmp_loop_enabled),
        backward_difference=p.acceleration_output == "backward_difference",
        initial_trunk_motor_rad=g0,
        trunk_centre_motor_rad=float(p.trunk_centre_motor_rad),
        region_thresholds_motor_rad=(
            tuple(float(t) for t in p.region_thresholds_motor_rad) if scheduled else ()
        ),
        hold_gain=float(-math.expm1(-T / sensors.hold_time_constant_s)),
        filter_Ad=Ad,
        filter_Bd=Bd,
        filter_steady=steady,
        params=p,
        inner_gains=config.inner_loop,
    )
