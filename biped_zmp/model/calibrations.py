"""Named calibrations of the simulated prototype: which printed numbers its parameters keep.

Both keep eq. 9's DC gain, zero and poles (Caballero et al. 2004, sec. 7.1) through the same
trunk, foot and sensor filter; they differ in the leg.  ``printed_ratio`` (the default) keeps
the ratio of the two motors' static ZMP gains that the printed estimate fixes (sec. 8,
Delta_hat); ``ankle_coefficient`` keeps the estimate's absolute ankle gravity coefficient,
20.84 N m.  Why the two cannot both hold, and why the default: ``docs/calibration.md``.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

from scipy.optimize import brentq

from biped_zmp.model.params import LinkParams, PrototypeParams, ankle_coefficient_leg
from biped_zmp.model.statics import static_zmp_sensitivities
from biped_zmp.paper.estimated_model import EstimatedMotorModel
from biped_zmp.util.validation import check_choice

__all__ = [
    "CALIBRATIONS",
    "DEFAULT_CALIBRATION",
    "calibrated_prototype",
    "printed_static_gain_ratio",
    "leg_for_static_gain_ratio",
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
}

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


@lru_cache(maxsize=4)
def calibrated_prototype(name: str = DEFAULT_CALIBRATION) -> PrototypeParams:
    """The prototype parameters of calibration ``name`` (:data:`CALIBRATIONS`)."""
    check_choice("calibration", name, tuple(CALIBRATIONS))
    if name == "ankle_coefficient":
        return PrototypeParams(leg=ankle_coefficient_leg())
    return PrototypeParams()
