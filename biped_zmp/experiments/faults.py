"""Faults a scenario can inject, as configuration: a scenario file's ``faults:`` mapping
(:class:`FaultSpec`) and the helpers that turn it into a
:class:`~biped_zmp.simulation.cascade.CascadeConfig`.

Load-cell faults run through the cascade's sensor chain
(:mod:`biped_zmp.model.sensor_faults`); a weak motor amplifier and a joint on its end stop
need no extra system (they also run on the batched path).  Descriptions and measurements:
``docs/faults_and_campaigns.md``.

No ``from __future__ import annotations`` here: :class:`FaultSpec` is loadable with
``pydrake.common.yaml.yaml_load_typed``, which reads the dataclass field types.
"""

import dataclasses
from dataclasses import dataclass, field

from biped_zmp.controllers.zmp_controller import ZmpControllerParams
from biped_zmp.experiments.scenarios import outer_loop_params
from biped_zmp.model.plant import PrototypeScalars
from biped_zmp.model.sensor_faults import FAULT_RESPONSES, LoadCellFault
from biped_zmp.util.validation import check_choice, check_number, fail

__all__ = [
    "JOINTS",
    "SIDES",
    "MotorVoltageFault",
    "EndStopFault",
    "FaultSpec",
    "with_motor_voltage_limit",
    "with_joint_on_end_stop",
    "apply_fault_spec",
]

JOINTS = ("ankle", "trunk")
SIDES = ("low", "high")


@dataclass
class MotorVoltageFault:
    """A motor amplifier that saturates at ``voltage_limit_V`` instead of its 12 V."""

    motor: str = "trunk"  # "ankle" or "trunk"
    voltage_limit_V: float = 6.0

    def __post_init__(self):
        self.validate()

    def validate(self, path: str = "MotorVoltageFault") -> None:
        check_choice(f"{path}.motor", self.motor, JOINTS)
        check_number(f"{path}.voltage_limit_V", self.voltage_limit_V, 0.0, 1e3, lo_open=True)


@dataclass
class EndStopFault:
    """A joint on its mechanical end stop (see :func:`with_joint_on_end_stop`)."""

    joint: str = "ankle"  # "ankle" or "trunk"
    side: str = "high"  # "low" or "high"
    # How far into the stop it starts [motor rad], in [0, 0.05]: the stop spring (0.65 N m/rad
    # at the motor) reaches the 12 V motor's stall torque (0.06 N m) 0.09 rad in.
    penetration_motor_rad: float = 0.0

    def __post_init__(self):
        self.validate()

    def validate(self, path: str = "EndStopFault") -> None:
        check_choice(f"{path}.joint", self.joint, JOINTS)
        check_choice(f"{path}.side", self.side, SIDES)
        check_number(
            f"{path}.penetration_motor_rad",
            self.penetration_motor_rad,
            0.0,
            0.05,
            allowed="[0, 0.05] motor rad (deeper, the holding torque exceeds the "
            "motor's stall torque)",
        )


@dataclass
class FaultSpec:
    """All faults of one scenario (a ``faults:`` mapping in a scenario file).

    ``response`` is what the controller does when the plausibility monitor flags the
    readings: one of :data:`biped_zmp.model.sensor_faults.FAULT_RESPONSES`.
    """

    load_cells: list[LoadCellFault] = field(default_factory=list)
    motor_voltage: list[MotorVoltageFault] = field(default_factory=list)
    end_stop: EndStopFault | None = None
    response: str = "none"

    def __post_init__(self):
        self.validate()

    def validate(self, path: str = "FaultSpec") -> None:
        if not isinstance(self.load_cells, list):
            fail(f"{path}.load_cells", "a list of LoadCellFault", self.load_cells)
        for i, f in enumerate(self.load_cells):
            if not isinstance(f, LoadCellFault):
                fail(f"{path}.load_cells[{i}]", "a LoadCellFault", type(f).__name__)
            f.validate(f"{path}.load_cells[{i}]")
        seen = set()
        for i, f in enumerate(self.motor_voltage):
            if not isinstance(f, MotorVoltageFault):
                fail(f"{path}.motor_voltage[{i}]", "a MotorVoltageFault", type(f).__name__)
            f.validate(f"{path}.motor_voltage[{i}]")
            if f.motor in seen:
                fail(f"{path}.motor_voltage[{i}].motor", "each motor at most once", f.motor)
            seen.add(f.motor)
        if self.end_stop is not None:
            if not isinstance(self.end_stop, EndStopFault):
                fail(f"{path}.end_stop", "an EndStopFault or None", type(self.end_stop).__name__)
            self.end_stop.validate(f"{path}.end_stop")
        check_choice(f"{path}.response", self.response, FAULT_RESPONSES)


def with_motor_voltage_limit(config, motor: str, voltage_limit_V: float):
    """A copy of ``config`` whose true prototype's ``motor`` amplifier saturates at
    ``voltage_limit_V`` [V] from t = 0 (a sagging supply); the controller is unchanged and
    still assumes 12 V."""
    MotorVoltageFault(motor, voltage_limit_V)  # validates
    p = config.prototype
    name = f"{motor}_motor"
    motor_params = dataclasses.replace(getattr(p, name), voltage_limit_V=float(voltage_limit_V))
    return dataclasses.replace(config, prototype=p.replace(**{name: motor_params}))


def with_joint_on_end_stop(
    config, joint: str, side: str = "high", penetration_motor_rad: float = 0.0
):
    """A copy of ``config`` with ``joint`` on its end stop.

    * ``"ankle"``: the ankle motor starts on the stop (``penetration_motor_rad`` into it) and
      its reference is held there: the leg leans by the SMART's travel end for the whole run.
    * ``"trunk"``: the trunk starts on the stop, and the outer loop's set-point travel limits
      are (mis-)calibrated onto the stops themselves, so the controller may hold the motor
      pressed into it.  Gives the outer loop explicit parameters
      (:func:`biped_zmp.experiments.scenarios.outer_loop_params` with the limits widened) unless
      ``config.outer_loop`` is set, whose limits are then widened the same way.
    """
    EndStopFault(joint, side, penetration_motor_rad)  # validates
    K = PrototypeScalars(config.prototype)
    i = JOINTS.index(joint)
    sign = 1.0 if side == "high" else -1.0
    stop = (K.stop_hi if side == "high" else K.stop_lo)[i]
    gamma = float(stop + sign * penetration_motor_rad)
    if joint == "ankle":
        return dataclasses.replace(config, initial_ankle_motor_rad=gamma)
    outer = config.outer_loop
    if outer is None:
        outer = outer_loop_params(config.prototype, ZmpControllerParams().k_ff)
    lo = min(outer.trunk_min_motor_rad, K.stop_lo[1] - 1.0 - penetration_motor_rad)
    hi = max(outer.trunk_max_motor_rad, K.stop_hi[1] + 1.0 + penetration_motor_rad)
    outer = dataclasses.replace(
        outer, trunk_min_motor_rad=lo, trunk_max_motor_rad=hi, initial_trunk_motor_rad=gamma
    )
    return dataclasses.replace(config, initial_trunk_motor_rad=gamma, outer_loop=outer)


def apply_fault_spec(config, spec: FaultSpec):
    """A copy of ``config`` with the configuration-level faults of ``spec`` applied and its
    load-cell faults and response set (``CascadeConfig.faults`` / ``fault_response``)."""
    if not isinstance(spec, FaultSpec):
        fail("spec", "a FaultSpec", type(spec).__name__)
    spec.validate()
    for f in spec.motor_voltage:
        config = with_motor_voltage_limit(config, f.motor, f.voltage_limit_V)
    if spec.end_stop is not None:
        e = spec.end_stop
        config = with_joint_on_end_stop(config, e.joint, e.side, e.penetration_motor_rad)
    return dataclasses.replace(config, faults=list(spec.load_cells), fault_response=spec.response)
