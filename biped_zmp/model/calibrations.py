"""Named calibrations of the simulated prototype: which printed numbers its parameters keep.

``printed_ratio`` (the default) and ``ankle_coefficient`` keep eq. 9's DC gain, zero and poles
(Caballero et al. 2004, sec. 7.1) through the same trunk, foot and sensor filter and differ in
the leg: the first keeps the ratio of the two motors' static ZMP gains that the printed
estimate fixes (sec. 8, Delta_hat), the second the estimate's ankle gravity coefficient,
20.84 N m.  ``realistic_body`` is a *sensitivity* calibration: a body with a real prototype's
mass distribution, whose response has eq. 9's poles and zero and k times its gain; the
regulators run divided by k (:func:`calibration_gain_factor`).  Why, and the numbers:
``docs/calibration.md``.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

from scipy.optimize import brentq

from biped_zmp.model.params import (
    JointComplianceParams,
    LinkParams,
    PrototypeParams,
    ankle_coefficient_leg,
)
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.model.statics import static_zmp_sensitivities
from biped_zmp.paper import equations as pm
from biped_zmp.paper.estimated_model import EstimatedMotorModel
from biped_zmp.util.validation import check_choice

__all__ = [
    "CALIBRATIONS",
    "DEFAULT_CALIBRATION",
    "calibrated_prototype",
    "printed_static_gain_ratio",
    "leg_for_static_gain_ratio",
    "SENSITIVITY_CALIBRATIONS",
    "realistic_body_prototype",
    "calibration_gain_factor",
    "links_mass_height_per_total_mass_m",
]

#: The calibrations and what each keeps.
CALIBRATIONS = {
    "printed_ratio": (
        "eq. 9 (DC gain, zero, poles) and the printed estimate's ankle:trunk static ZMP gain "
        "ratio 0.850; the leg's absolute gravity coefficient gives way (2.59 N m against the "
        "printed 20.84 N m)"
    ),
    "ankle_coefficient": (
        "eq. 9 (DC gain, zero, poles) and the printed estimate's ankle gravity coefficient "
        "20.84 N m; the ankle:trunk static ZMP gain ratio gives way (4.50 against the printed "
        "0.850)"
    ),
    "realistic_body": (
        "SENSITIVITY, not a calibration to eq. 9: a real prototype's mass distribution (feet "
        "and load cells 4 kg, legs 10 kg, upper body 15.65 kg at the same heights); eq. 9's "
        "poles and zero, k = 6.29 times its DC gain, every regulator divided by k so that S "
        "and T are eq. 16's; the printed ratio gives way (2.40 against 0.850)"
    ),
}

#: Calibrations that do not reproduce eq. 9's gain: reported beside the others, never the
#: default.
SENSITIVITY_CALIBRATIONS = ("realistic_body",)

#: The calibration ``PrototypeParams()`` is and the experiments run by default.
DEFAULT_CALIBRATION = "printed_ratio"


def printed_static_gain_ratio(estimate: EstimatedMotorModel | None = None) -> float:
    """(d ZMP / d gamma_1) / (d ZMP / d gamma_2) at the SMART centres by the printed estimate.

    At rest the ZMP moves with the gravity moment about the ankle, ``G1 sin theta_1 +
    G2 sin theta_2`` (20.84 and 13.49 N m); Delta_hat's rows ``[[0.167, 0.167], [0, 0.5]]``
    are each motor's share of the two link angles (sec. 8), so the ratio is
    ``(J11 G1 + J12 G2) / (J21 G1 + J22 G2)`` = 0.850.  Its sign (+) says both motors move the
    ZMP the same way.
    """
    e = EstimatedMotorModel() if estimate is None else estimate
    (j11, j12), (j21, j22) = e.gravity_jacobian
    g1, g2 = e.gravity_torque_N_m
    return (j11 * g1 + j12 * g2) / (j21 * g1 + j22 * g2)


def leg_for_static_gain_ratio(params: PrototypeParams, ratio: float) -> LinkParams:
    """The leg whose centre-of-mass distance gives the prototype the static ZMP gain ratio
    ``ratio`` (exact SMART map and compliances, :func:`static_zmp_sensitivities`), with the
    leg's mass, length and inertia about the ankle unchanged."""
    leg = params.leg
    inertia_about_ankle = leg.inertia_about_com_kg_m2 + leg.mass_kg * leg.com_distance_m**2

    def with_com(lc: float) -> LinkParams:
        return dataclasses.replace(
            leg,
            com_distance_m=lc,
            inertia_about_com_kg_m2=inertia_about_ankle - leg.mass_kg * lc**2,
        )

    def residual(lc: float) -> float:
        p = params.replace(leg=with_com(lc))
        return static_zmp_sensitivities(p)["ankle_over_trunk"] - ratio

    # The ratio is affine in lc1; I1c > 0 bounds |lc1| by the radius of gyration about the
    # ankle, which brackets every reachable ratio.
    bound = 0.99 * (inertia_about_ankle / leg.mass_kg) ** 0.5
    return with_com(brentq(residual, -bound, bound, xtol=1e-12))


def links_mass_height_per_total_mass_m(params: PrototypeParams | None = None) -> float:
    """sum(m h) of everything above the ankle per kg of the whole robot [m], as the ankle's
    static ZMP gain measures it: ``-dZMP/dgamma_1 (L/2) / (dq_1/dgamma_1)`` (compliances and
    the SMART map included).  Eq. 9's DC gain with the printed ratio fixes it at 0.0147 m for
    a 0.2 m foot, whatever the geometry."""
    p = PrototypeParams() if params is None else params
    _, dq, _ = SmartLinkage(p.ankle_smart).joint_angle_derivatives(
        p.ankle_smart.motor_angle_centre_rad
    )
    gain = static_zmp_sensitivities(p)["ankle_per_motor_rad"]
    return float(-gain * 0.5 * p.foot.length_m / dq)


#: realistic_body's mass split [kg]: the default's 29.65 kg total, distributed as a small
#: biped's (feet with their force plates and load cells about 13 %, legs with the ankle drives
#: about 34 %, the upper body with the trunk drive, electronics and battery about 53 %; a
#: human's shares are 3 %, 32 % and 65 %, Winter, Biomechanics and Motor Control of Human
#: Movement, table 4.1, with the feet made heavier by the sensors).
REALISTIC_FOOT_KG, REALISTIC_LEG_KG, REALISTIC_TRUNK_KG = 4.0, 10.0, 15.65
#: Its leg's centre of mass at mid-length, as a uniform rod; its upper body's 0.06 m above the
#: upper joint (the drive and battery low in it), its inertia then set by eq. 9's zero.
REALISTIC_LEG_COM_FRACTION, REALISTIC_TRUNK_COM_M = 0.5, 0.06


def realistic_body_prototype() -> PrototypeParams:
    """The *sensitivity* body: :data:`REALISTIC_FOOT_KG` etc. at the default's heights.

    * eq. 9's zero: the upper body's effective height ``h_a + l1 + lc2 + I2c/(m2 lc2)`` stays
      the default's 0.4833 m (``g / 20.30``), which sets ``I2c``;
    * eq. 9's poles: the same force-sensor filter;
    * the structural modes: the trunk compliance keeps the default's mode
      (``(k2 - m2 g lc2) / (I2c + m2 lc2^2)`` = 26.6^2 rad^2/s^2, the same damping ratio) and
      the ankle compliance scales with the inertia above the ankle (the same ~12 Hz);
    * the DC gain is then :func:`calibration_gain_factor` = 6.29 times eq. 9's.
    """
    base = PrototypeParams()
    g = base.gravity_m_per_s2
    foot, leg, trunk = base.foot, base.leg, base.trunk
    eff_height = (
        foot.ankle_height_m
        + leg.length_m
        + trunk.com_distance_m
        + trunk.inertia_about_com_kg_m2 / (trunk.mass_kg * trunk.com_distance_m)
    )
    m1, m2, lc2 = REALISTIC_LEG_KG, REALISTIC_TRUNK_KG, REALISTIC_TRUNK_COM_M
    l1 = leg.length_m
    new_leg = LinkParams(m1, l1, REALISTIC_LEG_COM_FRACTION * l1, m1 * l1**2 / 12.0)
    i2c = m2 * lc2 * (eff_height - foot.ankle_height_m - l1 - lc2)
    new_trunk = dataclasses.replace(
        trunk, mass_kg=m2, com_distance_m=lc2, inertia_about_com_kg_m2=i2c
    )

    def trunk_mode(t: LinkParams, c: JointComplianceParams):
        net = c.stiffness_N_m_per_rad - t.mass_kg * g * t.com_distance_m
        inertia = t.inertia_about_com_kg_m2 + t.mass_kg * t.com_distance_m**2
        return net / inertia, c.damping_N_m_s_per_rad / (2.0 * (net * inertia) ** 0.5)

    def above_ankle(lg: LinkParams, t: LinkParams) -> float:
        return (
            lg.inertia_about_com_kg_m2
            + lg.mass_kg * lg.com_distance_m**2
            + t.inertia_about_com_kg_m2
            + t.mass_kg * (lg.length_m + t.com_distance_m) ** 2
        )

    w2, zeta = trunk_mode(trunk, base.trunk_compliance)
    inertia2 = i2c + m2 * lc2**2
    k2 = w2 * inertia2 + m2 * g * lc2
    c2 = 2.0 * zeta * ((k2 - m2 * g * lc2) * inertia2) ** 0.5
    r = above_ankle(new_leg, new_trunk) / above_ankle(leg, trunk)
    ankle = base.ankle_compliance
    return base.replace(
        foot=dataclasses.replace(foot, mass_kg=REALISTIC_FOOT_KG),
        leg=new_leg,
        trunk=new_trunk,
        ankle_compliance=dataclasses.replace(
            ankle,
            stiffness_N_m_per_rad=ankle.stiffness_N_m_per_rad * r,
            damping_N_m_s_per_rad=ankle.damping_N_m_s_per_rad * r,
        ),
        trunk_compliance=dataclasses.replace(
            base.trunk_compliance, stiffness_N_m_per_rad=k2, damping_N_m_s_per_rad=c2
        ),
    )


@lru_cache(maxsize=4)
def calibration_gain_factor(name: str = DEFAULT_CALIBRATION) -> float:
    """k: the calibration's trunk static ZMP gain over eq. 9's DC gain (-144.1 / 1.185e6).

    1 for the calibrations to eq. 9 (they reproduce it within the ankle coupling, under 1 %);
    for a sensitivity calibration the measured static gain's ratio, by which the regulators
    are divided so that the loop's S and T stay eq. 16's on eq. 9.
    """
    check_choice("calibration", name, tuple(CALIBRATIONS))
    if name not in SENSITIVITY_CALIBRATIONS:
        return 1.0
    trunk = static_zmp_sensitivities(calibrated_prototype(name))["trunk_per_motor_rad"]
    return float(trunk / (pm.G_P_NUM[-1] / pm.G_P_DEN[-1]))


@lru_cache(maxsize=4)
def calibrated_prototype(name: str = DEFAULT_CALIBRATION) -> PrototypeParams:
    """The prototype parameters of calibration ``name`` (:data:`CALIBRATIONS`)."""
    check_choice("calibration", name, tuple(CALIBRATIONS))
    if name == "ankle_coefficient":
        return PrototypeParams(leg=ankle_coefficient_leg())
    if name == "realistic_body":
        return realistic_body_prototype()
    return PrototypeParams()
