"""Parameters of the *true* simulated prototype (what the simulation runs).

The controller never reads these: it uses :mod:`biped_zmp.paper.estimated_model`, the printed
estimate (Caballero et al. 2004, sec. 8).  Every field carries its unit in its name or comment.
Link angles are positive for a backward lean, positions along the foot forward; the defaults
are calibrated so that the trunk-angle-to-ZMP response reproduces eq. 9 (the sign
conventions, the calibration and its tension with the printed estimate are in
``docs/calibration.md``).
"""

import dataclasses
from dataclasses import dataclass, field

from biped_zmp.model.foot import FootParams
from biped_zmp.model.smart import SmartLinkageParams, ankle_smart_params, trunk_smart_params
from biped_zmp.util.validation import (
    check_fields_non_negative,
    check_fields_positive,
    check_number,
    require,
)

__all__ = [
    "GRAVITY_M_PER_S2",
    "AMPLIFIER_VOLTAGE_LIMIT_V",
    "MotorParams",
    "LinkParams",
    "ankle_coefficient_leg",
    "FootParams",
    "JointComplianceParams",
    "EndStopParams",
    "PlatformParams",
    "PrototypeParams",
]

GRAVITY_M_PER_S2 = 9.81
#: Amplifier saturation |U| <= 12 V: the reading under which the printed sliding-mode gains
#: work at the 0.9 ms sample time (``docs/inner_loop.md``).
AMPLIFIER_VOLTAGE_LIMIT_V = 12.0


@dataclass(frozen=True)
class MotorParams:
    """A DC motor with gearhead, voltage-driven by a saturating amplifier (eq. 3's U).

    The defaults read the printed estimate (sec. 8): R / k_t = 200 V/(N m) for the printed
    200.25, the printed rotor + gear inertia, and k_e + (R / k_t) b = Phi_hat = 3.9e-2 V s/rad.
    The armature inductance is neglected (L/R of about 0.1 ms, against the 0.9 ms sample time);
    see ``docs/calibration.md``.
    """

    rotor_inertia_kg_m2: float = 2.6e-6  # rotor + gearhead at the motor shaft
    armature_resistance_ohm: float = 4.0
    torque_constant_N_m_per_A: float = 0.02
    # Zero is allowed for idealised (electrically open) studies such as energy conservation.
    back_emf_V_s_per_rad: float = 0.02
    viscous_friction_N_m_s_per_rad: float = 9.5e-5  # (3.9e-2 - 0.02) / 200 from Phi_hat
    # Amplifier saturation |U| <= limit (AMPLIFIER_VOLTAGE_LIMIT_V).
    voltage_limit_V: float = AMPLIFIER_VOLTAGE_LIMIT_V

    def __post_init__(self):
        check_fields_positive(
            self,
            "rotor_inertia_kg_m2",
            "armature_resistance_ohm",
            "torque_constant_N_m_per_A",
            "voltage_limit_V",
        )
        check_fields_non_negative(self, "back_emf_V_s_per_rad", "viscous_friction_N_m_s_per_rad")

    @property
    def volts_per_N_m(self) -> float:
        """R / k_t: the factor the paper prints as 200.25."""
        return self.armature_resistance_ohm / self.torque_constant_N_m_per_A


@dataclass(frozen=True)
class LinkParams:
    """A rigid link rotating about its proximal joint.

    ``com_distance_m`` is measured from the proximal joint toward the distal one; it may be
    zero or negative (the centre of mass at or below the joint): a lumped link's gravity
    moment about its joint can be small or stabilising, as the printed-ratio calibration's leg
    is (``docs/calibration.md``).
    """

    mass_kg: float
    length_m: float  # proximal joint to distal joint
    com_distance_m: float  # proximal joint to the centre of mass (toward the distal joint)
    inertia_about_com_kg_m2: float

    def __post_init__(self):
        check_fields_positive(self, "mass_kg", "length_m", "inertia_about_com_kg_m2")
        check_number(
            f"{type(self).__name__}.com_distance_m",
            self.com_distance_m,
            -self.length_m,
            self.length_m,
            unit="m",
            allowed=f"a number in [-length_m, length_m] = [{-self.length_m:g}, "
            f"{self.length_m:g}] m (within one link length of the joint)",
        )


@dataclass(frozen=True)
class JointComplianceParams:
    """Torsional compliance between the SMART rocker and the link (structural mode).

    The link angle q and the rocker angle r differ by the deflection ``q - r``; the torque on the
    link is ``k * deadzone(r - q, backlash/2) + c * (r_dot - q_dot)``.
    """

    stiffness_N_m_per_rad: float
    damping_N_m_s_per_rad: float
    backlash_rad: float = 0.0  # total free play; 0 = none

    def __post_init__(self):
        check_fields_positive(self, "stiffness_N_m_per_rad")
        check_fields_non_negative(self, "damping_N_m_s_per_rad", "backlash_rad")


@dataclass(frozen=True)
class EndStopParams:
    """Mechanical end stops on the SMART crank, inside the toggle positions."""

    crank_limit_fraction: float = 0.92  # stop at this fraction of the crank travel half-width
    stiffness_N_m_per_rad: float = 0.65  # at the motor shaft (about 500 rad/s on the rotor)
    damping_N_m_s_per_rad: float = 1.0e-3

    def __post_init__(self):
        require(
            0.0 < self.crank_limit_fraction < 1.0,
            "EndStopParams.crank_limit_fraction",
            "(0, 1): the stops must lie strictly inside the toggle positions",
            self.crank_limit_fraction,
        )
        check_fields_positive(self, "stiffness_N_m_per_rad")
        check_fields_non_negative(self, "damping_N_m_s_per_rad")


@dataclass(frozen=True)
class PlatformParams:
    """The one-degree-of-freedom tilting platform under the foot."""

    pivot_depth_m: float = 0.05  # tilt axis below the sole, under the ankle

    def __post_init__(self):
        check_fields_non_negative(self, "pivot_depth_m")


def _default_leg() -> LinkParams:
    # The printed-ratio calibration (biped_zmp.model.calibrations, docs/calibration.md): the
    # leg's gravity moment makes the static ZMP gains of the two motors stand in the ratio the
    # printed estimate fixes, (0.167 * 20.84 + 0.167 * 13.49) / (0.5 * 13.49) = 0.850
    # (Delta_hat, sec. 8).  l1 stays 0.32 m (eq. 9's zero); lc1 = -0.03481 m solves the ratio
    # on the exact SMART map (tests/test_calibrations.py re-solves it), and I1c keeps the leg's
    # inertia about the ankle of ankle_coefficient_leg(): 0.17 + 20 (0.0583^2 - 0.03481^2).
    return LinkParams(
        mass_kg=20.0, length_m=0.32, com_distance_m=-0.03481, inertia_about_com_kg_m2=0.21374
    )


def ankle_coefficient_leg() -> LinkParams:
    """The leg of the ankle-coefficient calibration: both legs of the double-support prototype
    lumped into one sagittal link, motors and gearheads low on the shank, with
    (m1 lc1 + m2 l1) g = (20 * 0.0583 + 3 * 0.32) * 9.81 = 20.86 N m, the estimate's 20.84 N m
    (Delta_hat, Caballero et al. 2004, sec. 8)."""
    return LinkParams(
        mass_kg=20.0, length_m=0.32, com_distance_m=0.0583, inertia_about_com_kg_m2=0.17
    )


def _default_trunk() -> LinkParams:
    # m2 lc2 k2/(k2 - m2 g lc2) / m_total = 0.15 * 1.1343 / 29.65 = 5.74e-3 m (eq. 9 DC gain);
    # h_a + l1 + lc2 + I2c/(m2 lc2) = 0.06 + 0.32 + 0.05 + 0.0080/0.15 = 0.4833 m (eq. 9 zeros).
    return LinkParams(
        mass_kg=3.0, length_m=0.25, com_distance_m=0.05, inertia_about_com_kg_m2=0.0080
    )


@dataclass(frozen=True)
class PrototypeParams:
    """Everything the true prototype is made of."""

    leg: LinkParams = field(default_factory=_default_leg)
    trunk: LinkParams = field(default_factory=_default_trunk)
    foot: FootParams = field(default_factory=FootParams)
    platform: PlatformParams = field(default_factory=PlatformParams)
    ankle_motor: MotorParams = field(default_factory=MotorParams)
    trunk_motor: MotorParams = field(default_factory=MotorParams)
    ankle_smart: SmartLinkageParams = field(default_factory=ankle_smart_params)
    trunk_smart: SmartLinkageParams = field(default_factory=trunk_smart_params)
    # Leg on its ankle linkage: about 12 Hz with the legs' 0.55 kg m^2 about the ankle.
    ankle_compliance: JointComplianceParams = field(
        default_factory=lambda: JointComplianceParams(3900.0, 5.2)
    )
    # Trunk on its linkage: its structural mode, about 4.2 Hz
    # (sqrt((12.4 - 1.47) / 0.0155) = 26.6 rad/s), damping ratio about 0.08.
    trunk_compliance: JointComplianceParams = field(
        default_factory=lambda: JointComplianceParams(12.4, 0.070)
    )
    end_stops: EndStopParams = field(default_factory=EndStopParams)
    gravity_m_per_s2: float = GRAVITY_M_PER_S2

    def __post_init__(self):
        check_fields_positive(self, "gravity_m_per_s2")
        for name, kind in (
            ("leg", LinkParams),
            ("trunk", LinkParams),
            ("foot", FootParams),
            ("platform", PlatformParams),
            ("ankle_motor", MotorParams),
            ("trunk_motor", MotorParams),
            ("ankle_smart", SmartLinkageParams),
            ("trunk_smart", SmartLinkageParams),
            ("ankle_compliance", JointComplianceParams),
            ("trunk_compliance", JointComplianceParams),
            ("end_stops", EndStopParams),
        ):
            value = getattr(self, name)
            require(
                isinstance(value, kind),
                f"PrototypeParams.{name}",
                f"a {kind.__name__}",
                type(value).__name__,
            )

    @property
    def total_mass_kg(self) -> float:
        """Mass carried by the load cells with no added loads."""
        return self.foot.mass_kg + self.leg.mass_kg + self.trunk.mass_kg

    def replace(self, **changes) -> "PrototypeParams":
        """A copy with ``changes`` applied (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)
