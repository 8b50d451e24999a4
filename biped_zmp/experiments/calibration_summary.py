"""The ``calibrations`` section of ``metrics.json``: the claims of the paper's experiments
(Caballero et al. 2004, secs. 8-10) under each named calibration of the prototype, with the
numbers that tell the calibrations apart."""

from __future__ import annotations

from biped_zmp.experiments.authority import trunk_authority
from biped_zmp.model.calibrations import (
    CALIBRATIONS,
    DEFAULT_CALIBRATION,
    SENSITIVITY_CALIBRATIONS,
    calibrated_prototype,
    calibration_gain_factor,
)
from biped_zmp.model.statics import static_zmp_sensitivities

__all__ = ["calibration_entry"]


def calibration_entry(calibration: str, claims: list, backend: str = "drake") -> dict:
    """One calibration's entry: what it keeps, its static ZMP gains and trunk authority, and
    its claims (typed :class:`biped_zmp.experiments.results.Claim`), simulated on ``backend``."""
    p = calibrated_prototype(calibration)
    g = p.gravity_m_per_s2
    leg = p.leg
    return {
        "description": CALIBRATIONS[calibration],
        "default": calibration == DEFAULT_CALIBRATION,
        # A sensitivity body (k times eq. 9's gain, the regulators divided by k).
        "sensitivity": calibration in SENSITIVITY_CALIBRATIONS,
        "gain_factor_k": calibration_gain_factor(calibration),
        "backend": backend,
        "leg": {
            "com_distance_m": leg.com_distance_m,
            "inertia_about_com_kg_m2": leg.inertia_about_com_kg_m2,
            "ankle_gravity_coefficient_N_m": (
                leg.mass_kg * leg.com_distance_m + p.trunk.mass_kg * leg.length_m
            )
            * g,
        },
        "static_gains": static_zmp_sensitivities(p),
        "authority": trunk_authority(calibration).to_dict(),
        "claims": list(claims),
    }
