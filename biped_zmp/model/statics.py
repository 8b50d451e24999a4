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
    _Constants,
    evaluate_prototype,
    holding_voltage,
    static_equilibrium_state,
)

__all__ = ["static_zmp", "static_zmp_sensitivities"]


def static_zmp(params: PrototypeParams, gamma1: float, gamma2: float) -> float:
    """Normalised ZMP of the robot at rest with the motors at (gamma1, gamma2) [motor rad]
    (level platform, no loads): the cascade's initial state."""
    x0 = static_equilibrium_state(params, gamma1, gamma2)
    K = _Constants(params)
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
