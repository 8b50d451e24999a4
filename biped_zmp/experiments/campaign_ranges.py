"""What a campaign samples: the ranges of the true prototype's parameters
(:class:`ParameterRanges`) and the default settling band.  A module of its own, importing
nothing heavy, so that ``biped-zmp campaign --help`` shows the defaults at once;
:mod:`biped_zmp.experiments.campaign_sampling` re-exports it."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from biped_zmp.util.validation import check_number

__all__ = ["DEFAULT_SETTLING_BAND", "ParameterRanges"]

#: A campaign's settling band on the ZMP error [normalised] unless its spec says otherwise.
DEFAULT_SETTLING_BAND = 0.02


@dataclass(frozen=True)
class ParameterRanges:
    """Sampling ranges of the true prototype (all uniform, independent per quantity).

    Relative ranges multiply the nominal value by ``U(1 - r, 1 + r)``.

    ==========================  ========  ======================================================
    field                       default   what
    ==========================  ========  ======================================================
    ``mass_rel``                0.10      leg, trunk and foot masses [fraction]
    ``inertia_rel``             0.20      leg, trunk, foot inertias about their centres of
                                          mass and both motors' rotor inertia [fraction]
    ``friction_rel``            0.30      both motors' viscous friction [fraction]
    ``mode_frequency_rel``      0.15      trunk (4.2 Hz) and ankle (12 Hz) structural mode
                                          frequencies [fraction]; the compliance stiffness is
                                          set so that the sampled links have that frequency
    ``mode_damping_rel``        0.50      their damping ratios (trunk 0.08) [fraction]
    ``backlash_max_rad``        2e-3      total free play of each joint compliance, U(0, max)
                                          [rad] (nominal 0)
    ``force_noise_max_N``       0.5       white noise std on each load cell, U(0, max) [N]
                                          (nominal 0; > 0: the kernel or Drake path)
    ``smart_length_tol_m``      2e-4      each of the 4 lengths of both SMART linkages +-
                                          U(-tol, tol) [m] (0.2 mm: 1.7 % of the ankle crank);
                                          resampled until the linkage passes the SMART
                                          validation (crank-rocker, Grashof), at most 20 times
    ==========================  ========  ======================================================
    """

    mass_rel: float = 0.10
    inertia_rel: float = 0.20
    friction_rel: float = 0.30
    mode_frequency_rel: float = 0.15
    mode_damping_rel: float = 0.50
    backlash_max_rad: float = 2e-3
    force_noise_max_N: float = 0.5
    smart_length_tol_m: float = 2e-4

    def __post_init__(self):
        n = "ParameterRanges."
        for name in (
            "mass_rel",
            "inertia_rel",
            "friction_rel",
            "mode_frequency_rel",
            "mode_damping_rel",
        ):
            check_number(n + name, getattr(self, name), 0.0, 1.0, hi_open=True, unit="(fraction)")
        check_number(n + "backlash_max_rad", self.backlash_max_rad, 0.0, 0.05, unit="rad")
        check_number(n + "force_noise_max_N", self.force_noise_max_N, 0.0, 50.0, unit="N")
        check_number(n + "smart_length_tol_m", self.smart_length_tol_m, 0.0, 5e-3, unit="m")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)
