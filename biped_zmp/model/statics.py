"""The prototype's static ZMP and its static sensitivities to the two motors (Caballero et al.
2004, sec. 3: the ZMP of a robot at rest is its centre of mass's projection).

The rest state comes from :func:`biped_zmp.model.plant.static_equilibrium_state` (links settled
on their compliances), the ZMP from the plant's own load-cell arithmetic, so these are exact
for the simulated prototype, SMART map, compliances and foot loads included.
"""

from __future__ import annotations

import numpy as np

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import (
    PrototypeScalars,
    centre_of_mass_forward_m,
    evaluate_prototype,
    holding_voltage,
    static_equilibrium_state,
)

__all__ = ["static_zmp", "static_zmp_sensitivities", "centre_of_mass_height_m", "static_tilt_shift"]


def static_zmp(params: PrototypeParams, gamma1: float, gamma2: float) -> float:
    """Normalised ZMP of the robot at rest with the motors at (gamma1, gamma2) [motor rad]
    (level platform, no loads): the cascade's initial state."""
    x0 = static_equilibrium_state(params, gamma1, gamma2)
    K = PrototypeScalars(params)
    out = evaluate_prototype(K, x0, holding_voltage(params, x0), (0.0, 0.0, 0.0), (0.0,) * 4)
    s = out["moment_N_m"] / out["normal_N"]
    foot = params.foot
    return float((s - foot.centre_position_m) / (0.5 * foot.length_m))


def static_zmp_sensitivities(
    params: PrototypeParams | None = None, step_motor_rad: float = 5.0
) -> dict:
    """Static d(ZMP)/d(gamma) of the ankle and trunk motors at the SMART centres [ZMP units per
    motor rad] (central differences of :func:`static_zmp`), their ratio, and the feedforward
    gain that cancels an ankle motion statically, ``-dz/dg1 / dz/dg2``."""
    p = PrototypeParams() if params is None else params
    g1, g2 = p.ankle_smart.motor_angle_centre_rad, p.trunk_smart.motor_angle_centre_rad
    h = float(step_motor_rad)
    d1 = (static_zmp(p, g1 + h, g2) - static_zmp(p, g1 - h, g2)) / (2 * h)
    d2 = (static_zmp(p, g1, g2 + h) - static_zmp(p, g1, g2 - h)) / (2 * h)
    return {
        "ankle_per_motor_rad": d1,
        "trunk_per_motor_rad": d2,
        "ankle_over_trunk": d1 / d2,
        "compensating_k_ff": float(-d1 / d2) if np.isfinite(d1 / d2) else float("nan"),
    }


def centre_of_mass_height_m(params: PrototypeParams) -> float:
    """Height above the sole of the robot's centre of mass at rest, links upright [m]."""
    f, leg, trunk = params.foot, params.leg, params.trunk
    h_a = f.ankle_height_m
    moment = (
        f.mass_kg * f.com_height_m
        + leg.mass_kg * (h_a + leg.com_distance_m)
        + trunk.mass_kg * (h_a + leg.length_m + trunk.com_distance_m)
    )
    return moment / params.total_mass_kg


def static_tilt_shift(params: PrototypeParams, tilt_rad: float) -> float:
    """Static shift of the normalised ZMP when the platform tilts by ``tilt_rad`` with the
    joints held (links at rest on their compliances, as rigid): the weight moves along the
    foot by ``h_com tan(tilt)`` (:func:`centre_of_mass_height_m`), toward the heel for a
    positive (heel-down) tilt.  Computed by the plant's own geometry,
    :func:`biped_zmp.model.plant.centre_of_mass_forward_m`."""
    x = static_equilibrium_state(
        params, params.ankle_smart.motor_angle_centre_rad, params.trunk_smart.motor_angle_centre_rad
    )
    shift_m = centre_of_mass_forward_m(params, x, tilt_rad) - centre_of_mass_forward_m(params, x)
    return float(shift_m / (0.5 * params.foot.length_m))
