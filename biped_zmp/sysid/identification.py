"""Simulated identification of the trunk-to-ZMP response (Caballero et al. 2004, sec. 7.1,
eq. 9, Figs. 13-14): the sine-sweep experiment and the nominal fit under one name.

The experiment is :mod:`biped_zmp.sysid.sine_sweep`, the fit :mod:`biped_zmp.sysid.nominal_fit`,
the FRD helpers :mod:`biped_zmp.design.frd`; see ``docs/identification.md``.
"""

from biped_zmp.design.frd import frd_response, make_frd
from biped_zmp.sysid.nominal_fit import (
    NominalFit,
    RigidFit,
    average_family,
    fit_denominator,
    fit_lag_group_delay,
    fit_nominal_model,
    fit_rigid_numerator,
)
from biped_zmp.sysid.sine_sweep import (
    DEFAULT_AMPLITUDES_MOTOR_RAD,
    DEFAULT_FREQUENCIES_RAD_S,
    HarmonicFit,
    IdentificationResult,
    SineExperimentConfig,
    SinePoint,
    build_sine_experiment,
    extract_harmonic,
    identify_lti,
    identify_prototype,
    measurement_window,
    run_prototype_sine_point,
)

__all__ = [
    "DEFAULT_FREQUENCIES_RAD_S",
    "DEFAULT_AMPLITUDES_MOTOR_RAD",
    "HarmonicFit",
    "extract_harmonic",
    "SineExperimentConfig",
    "measurement_window",
    "SinePoint",
    "build_sine_experiment",
    "run_prototype_sine_point",
    "IdentificationResult",
    "identify_prototype",
    "identify_lti",
    "RigidFit",
    "fit_rigid_numerator",
    "fit_lag_group_delay",
    "fit_denominator",
    "NominalFit",
    "fit_nominal_model",
    "average_family",
    "make_frd",
    "frd_response",
]
