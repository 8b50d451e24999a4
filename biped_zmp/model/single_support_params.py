"""Parameters of the simulated single-support robot (Caballero et al. 2004, sec. 4, Figs. 3-4).

A SILO2-sized robot (60 kg, 1.55 m; sec. 3) standing on one foot in the sagittal plane:
stance foot, stance leg, trunk and swing leg, the stance ankle, the trunk joint and the swing
hip driven by the double-support prototype's DC motors through SMART linkages.  Angles are
positive for a backward lean and positions along the foot forward, as in
:mod:`biped_zmp.model.params`.  How every number the paper does not print was chosen:
``docs/single_support.md``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from biped_zmp.model.params import (
    GRAVITY_M_PER_S2,
    EndStopParams,
    FootParams,
    LinkParams,
    MotorParams,
)
from biped_zmp.model.smart import SmartLinkageParams, ankle_smart_params, trunk_smart_params
from biped_zmp.util.validation import check_number, check_positive, require

__all__ = [
    "SingleSupportParams",
    "single_support_foot",
    "stance_leg",
    "single_support_trunk",
    "swing_leg",
    "JOINT_NAMES",
]

#: The three actuated joints, in the order of every motor vector.
JOINT_NAMES = ("stance_ankle", "trunk", "swing_hip")


def single_support_foot() -> FootParams:
    """The stance foot: 0.20 m long with the ankle above its middle, load cells at the heel
    and toe edges (the prototype's geometry), one foot's mass."""
    return FootParams(mass_kg=1.5, com_height_m=0.02, inertia_about_com_kg_m2=0.005)


def stance_leg() -> LinkParams:
    """Ankle to hip with the knee locked (shank + thigh): 11 kg, centre of mass nearer the hip."""
    return LinkParams(
        mass_kg=11.0, length_m=0.72, com_distance_m=0.42, inertia_about_com_kg_m2=0.55
    )


def single_support_trunk() -> LinkParams:
    """Hip to the top of the head (pelvis, torso, arms, head): the rest of 60 kg, 1.55 m tall."""
    return LinkParams(mass_kg=35.0, length_m=0.77, com_distance_m=0.30, inertia_about_com_kg_m2=1.6)


def swing_leg() -> LinkParams:
    """Hip to the swing sole (leg + foot), hanging below the hip."""
    return LinkParams(
        mass_kg=12.5, length_m=0.72, com_distance_m=0.40, inertia_about_com_kg_m2=0.60
    )


@dataclass(frozen=True)
class SingleSupportParams:
    """Everything the single-support robot is made of.

    ``swing`` hangs from the hip: its centre of mass is ``com_distance_m`` *below* the hip when
    its absolute angle is zero.  Joint angles: ``q1`` stance ankle (leg against foot), ``q2``
    trunk against stance leg, ``q3`` swing leg against trunk, each the SMART rocker angle of
    its motor (rigid transmission, zero at the motor-angle centre: all links upright).
    """

    foot: FootParams = field(default_factory=single_support_foot)
    leg: LinkParams = field(default_factory=stance_leg)
    trunk: LinkParams = field(default_factory=single_support_trunk)
    swing: LinkParams = field(default_factory=swing_leg)
    ankle_motor: MotorParams = field(default_factory=MotorParams)
    trunk_motor: MotorParams = field(default_factory=MotorParams)
    swing_motor: MotorParams = field(default_factory=MotorParams)
    ankle_smart: SmartLinkageParams = field(default_factory=ankle_smart_params)
    trunk_smart: SmartLinkageParams = field(default_factory=trunk_smart_params)
    # The trunk's design (q0 = 1/2 rad): SILO2's sagittal hip is a classical drive (Fig. 2).
    swing_smart: SmartLinkageParams = field(default_factory=trunk_smart_params)
    end_stops: EndStopParams = field(default_factory=EndStopParams)
    # Where an external push acts: on the trunk axis, this far above the hip (the chest).
    push_height_above_hip_m: float = 0.40
    # |foot angle| at which the robot counts as fallen (the hybrid plant stops there).
    fall_foot_angle_rad: float = 0.35
    # Normal load below which the stance foot counts as lifted off (the plant stops there).
    min_normal_load_N: float = 5.0
    gravity_m_per_s2: float = GRAVITY_M_PER_S2

    def __post_init__(self):
        for name, kind in (
            ("foot", FootParams),
            ("leg", LinkParams),
            ("trunk", LinkParams),
            ("swing", LinkParams),
            ("ankle_motor", MotorParams),
            ("trunk_motor", MotorParams),
            ("swing_motor", MotorParams),
            ("ankle_smart", SmartLinkageParams),
            ("trunk_smart", SmartLinkageParams),
            ("swing_smart", SmartLinkageParams),
            ("end_stops", EndStopParams),
        ):
            value = getattr(self, name)
            require(
                isinstance(value, kind),
                f"SingleSupportParams.{name}",
                f"a {kind.__name__}",
                type(value).__name__,
            )
        check_number(
            "SingleSupportParams.push_height_above_hip_m",
            self.push_height_above_hip_m,
            0.0,
            self.trunk.length_m,
            unit="m",
        )
        check_number(
            "SingleSupportParams.fall_foot_angle_rad",
            self.fall_foot_angle_rad,
            0.0,
            1.2,
            lo_open=True,
            unit="rad",
        )
        check_number("SingleSupportParams.min_normal_load_N", self.min_normal_load_N, 0.0, unit="N")
        check_positive("SingleSupportParams.gravity_m_per_s2", self.gravity_m_per_s2)

    @property
    def total_mass_kg(self) -> float:
        """Foot + stance leg + trunk + swing leg [kg]."""
        return self.foot.mass_kg + self.leg.mass_kg + self.trunk.mass_kg + self.swing.mass_kg

    @property
    def height_m(self) -> float:
        """Sole to the top of the upright trunk [m]."""
        return self.foot.ankle_height_m + self.leg.length_m + self.trunk.length_m

    @property
    def motors(self) -> tuple[MotorParams, MotorParams, MotorParams]:
        """(ankle, trunk, swing hip) motors."""
        return (self.ankle_motor, self.trunk_motor, self.swing_motor)

    @property
    def smarts(self) -> tuple[SmartLinkageParams, SmartLinkageParams, SmartLinkageParams]:
        """(ankle, trunk, swing hip) SMART linkages."""
        return (self.ankle_smart, self.trunk_smart, self.swing_smart)

    @property
    def motor_centres_rad(self) -> tuple[float, float, float]:
        """Motor angles of the upright posture [motor rad]."""
        return tuple(float(s.motor_angle_centre_rad) for s in self.smarts)

    def replace(self, **changes) -> SingleSupportParams:
        """A copy with ``changes`` applied (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)
