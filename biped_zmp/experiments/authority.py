"""The trunk's static authority over the ZMP (Caballero et al. 2004, secs. 7, 8 and 10): how far
the trunk can move the ZMP of the robot at rest, and the largest static correction that any
plant consistent with eq. 9 and eq. 10's uncertainty could make.  Each calibration's bound is
its own plant's: eq. 9's DC gain times the calibration's computed gain factor k (1 for the
calibrations to eq. 9, 6.29 for ``realistic_body``), eq. 10's set taken around that plant.

The real reach is the static ZMP at each end stop of the trunk on the exact SMART map
(:func:`biped_zmp.model.statics.static_zmp`); the linear estimate ``G_P(0) x travel`` ignores
the SMART gain falling toward the stops.  A claim whose number needs more than the
uncertainty-set bound is ``infeasible`` for every plant the paper's model admits.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from functools import lru_cache

import numpy as np

from biped_zmp.model.calibrations import (
    DEFAULT_CALIBRATION,
    calibrated_prototype,
    calibration_gain_factor,
)
from biped_zmp.model.plant import PrototypeScalars
from biped_zmp.model.statics import static_zmp
from biped_zmp.paper import equations as paper
from biped_zmp.simulation.cascade import TRUNK_SET_POINT_MARGIN_MOTOR_RAD

__all__ = ["TrunkAuthority", "trunk_authority", "correction_side"]

#: The two directions the trunk can move the ZMP.  A positive trunk motor motion lowers the
#: ZMP (eq. 9's negative DC gain), so the high end stop moves it toward the heel.
SIDES = ("toward_heel", "toward_toes")


def correction_side(correction: float) -> str:
    """The side a ZMP correction of this sign needs (negative: toward the heel)."""
    return "toward_heel" if correction < 0 else "toward_toes"


@dataclass(frozen=True)
class TrunkAuthority:
    """The trunk's static reach over the normalised ZMP at the centre posture of one
    calibration.  ``*_by_side`` are positive magnitudes keyed by :data:`SIDES`."""

    calibration: str
    trunk_centre_motor_rad: float
    end_stops_motor_rad: tuple[float, float]  # (low, high)
    static_zmp_at_centre: float
    static_reach_by_side: dict  # exact SMART map, true prototype, at the end stops
    set_point_reach_by_side: dict  # the same at the outer loop's anti-windup limits
    linear_estimate_by_side: dict  # |G_P(0)| x motor travel to the stop (eq. 9, linear)
    eq9_bound_by_side: dict  # k x eq. 9's DC gain on the exact SMART map (the nominal plant's)
    uncertainty_bound_by_side: dict  # (1 + |W_G(0)|) x the nominal bound (eq. 10)
    w_g_dc: float  # |W_G(0)| of eq. 10
    gain_factor_k: float  # the calibration's trunk static ZMP gain over eq. 9's (computed)

    @property
    def static_reach_zmp(self) -> float:
        """The smaller side of :attr:`static_reach_by_side`."""
        return min(self.static_reach_by_side.values())

    def reach(self, correction: float) -> float:
        """Static reach on the side a ZMP correction of this sign needs."""
        return self.static_reach_by_side[correction_side(correction)]

    def to_dict(self) -> dict:
        d = asdict(self)
        d["static_reach_zmp"] = self.static_reach_zmp
        return d


def _by_side(low_value: float, high_value: float) -> dict:
    # The high stop moves the ZMP toward the heel (negative), the low stop toward the toes.
    return {"toward_heel": abs(high_value), "toward_toes": abs(low_value)}


@lru_cache(maxsize=8)
def trunk_authority(calibration: str = DEFAULT_CALIBRATION) -> TrunkAuthority:
    """The trunk's authority at the SMART centres of ``calibration``."""
    p = calibrated_prototype(calibration)
    K = PrototypeScalars(p)
    g1 = p.ankle_smart.motor_angle_centre_rad
    g2 = p.trunk_smart.motor_angle_centre_rad
    lo, hi = float(K.stop_lo[1]), float(K.stop_hi[1])
    margin = TRUNK_SET_POINT_MARGIN_MOTOR_RAD
    z0 = static_zmp(p, g1, g2)

    def shift(gamma2: float) -> float:
        return static_zmp(p, g1, gamma2) - z0

    linkage = K.linkages[1]
    q_c = float(linkage.joint_angle(g2))
    dq_c = float(linkage.velocity_ratio(g2))
    # The calibration's own nominal plant: eq. 9's poles and zero, k times its DC gain (k from
    # the calibration's statics; 1 for the calibrations to eq. 9), per motor rad at the centre.
    k = calibration_gain_factor(calibration)
    gain = k * float(np.real(paper.plant_gp().dcgain()))
    w_g = abs(float(np.real(paper.uncertainty_weight_wg().dcgain())))

    def eq9(gamma2: float) -> float:
        # Eq. 9's gain holds per motor rad at the centre; on the exact map the trunk angle,
        # not the motor angle, carries the ZMP: G_P(0) (q(gamma) - q_c) / q'(gamma_c).
        return gain * (float(linkage.joint_angle(gamma2)) - q_c) / dq_c

    nominal = _by_side(eq9(lo), eq9(hi))
    return TrunkAuthority(
        calibration=calibration,
        trunk_centre_motor_rad=g2,
        end_stops_motor_rad=(lo, hi),
        static_zmp_at_centre=z0,
        static_reach_by_side=_by_side(shift(lo), shift(hi)),
        set_point_reach_by_side=_by_side(shift(lo + margin), shift(hi - margin)),
        linear_estimate_by_side=_by_side(gain * (lo - g2), gain * (hi - g2)),
        eq9_bound_by_side=nominal,
        uncertainty_bound_by_side={k: (1.0 + w_g) * v for k, v in nominal.items()},
        w_g_dc=w_g,
        gain_factor_k=k,
    )
