"""The regulators a run uses under a sensitivity calibration: divided by its gain factor k, so
that the loop on a body with k times eq. 9's gain has eq. 16's S and T (Caballero et al. 2004,
sec. 7, eqs. 9 and 16; ``docs/calibration.md``)."""

from __future__ import annotations

import dataclasses

import numpy as np

from biped_zmp.controllers.discrete_regulator import DiscreteRegulator
from biped_zmp.model.calibrations import calibration_gain_factor
from biped_zmp.simulation.cascade import CascadeConfig, default_regulator

__all__ = ["scaled_regulator", "regulators_for_calibration"]


def scaled_regulator(regulator, factor: float):
    """``factor`` times a regulator: a python-control system, or a :class:`DiscreteRegulator`
    (output rows and the integrator gain scaled, the conditioning gain by the inverse, so
    that conditioning still sets the same state for the same target)."""
    if regulator is None:
        return None
    if isinstance(regulator, DiscreteRegulator):
        return dataclasses.replace(
            regulator,
            C=np.asarray(regulator.C) * factor,
            D=float(regulator.D) * factor,
            K=np.asarray(regulator.K) / factor,
            integrator_gain=float(regulator.integrator_gain) * factor,
            continuous=regulator.continuous * factor,
        )
    return regulator * factor


def regulators_for_calibration(config: CascadeConfig, calibration: str) -> CascadeConfig:
    """``config`` with every regulator divided by :func:`calibration_gain_factor`
    (unchanged where k is 1; the default eq. 16 made explicit first)."""
    k = calibration_gain_factor(calibration)
    if k == 1.0:
        return config
    if config.regulators is not None:
        regs = tuple(scaled_regulator(r, 1.0 / k) for r in config.regulators)
        return dataclasses.replace(config, regulators=regs)
    centre = config.regulator_centre
    if centre is None and config.closed_loop:
        centre = default_regulator()
    return dataclasses.replace(
        config,
        regulator_centre=scaled_regulator(centre, 1.0 / k),
        regulator_end=scaled_regulator(config.regulator_end, 1.0 / k),
    )
